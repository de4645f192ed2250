"""A paper-style case: start, target and the paper's obstacle ellipses, with the physical
rectangles they stand for (Section 3.1 inverse). The convenience object of the library example
and the tests; the benchmark's scenarios are `blfmpc.geometry.scenarios`."""

from __future__ import annotations

from dataclasses import dataclass

from blfmpc.errors import ConfigError, require_angle
from blfmpc.geometry.obstacles import Ellipse, EllipseModel, ObstacleSet, Rectangle, check_outside, rectangle_of
from blfmpc.geometry.world import World, rectangle


@dataclass(frozen=True)
class Scenario:
    """A paper-style scenario (convenience for the library example and tests): start
    (x0, y0, psi0) in m, m, rad; target (m); obstacles: the obstacle *models* the controller
    uses (paper ellipses); rectangles: the physical obstacles, by default the rectangle each
    ellipse stands for (Section 3.1 inverse, `blfmpc.geometry.obstacles.rectangle_of`).
    ``world`` is the physical scenario that ``simulate`` judges collisions against."""

    start: tuple[float, float, float]
    target: tuple[float, float]
    obstacles: tuple[Ellipse, ...] = ()
    rectangles: tuple[Rectangle, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        from blfmpc.errors import require_point

        def seq(key, v, what):
            if v is None or isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
                raise ConfigError(key, v, f"must be {what}")
            return tuple(v)

        start = seq("start", self.start, "(x0, y0, psi0)")
        if len(start) != 3:
            raise ConfigError("start", self.start, "must be (x0, y0, psi0)")
        xy = require_point("start", start[:2])
        start = (*xy, require_angle("start[2]", start[2]))
        object.__setattr__(self, "start", start)
        target = require_point("target", self.target)
        if target == xy:   # the tables and the benchmark refuse a target within goal_tol; a Scenario has none
            raise ConfigError("target", target, f"must differ from the start {xy} (a target at the start is "
                                                "reached at t = 0; a Scenario has no goal_tol, so only a "
                                                "coincident target is refused here)")
        object.__setattr__(self, "target", target)
        obstacles = seq("obstacles", self.obstacles, "a sequence of Ellipse / EllipseModel obstacle models")
        for i, o in enumerate(obstacles):
            if not isinstance(o, (Ellipse, EllipseModel)):
                raise ConfigError(f"obstacles[{i}]", o, "must be an Ellipse or EllipseModel (an obstacle model; "
                                                        "physical shapes go in a World)")
        rects = seq("rectangles", self.rectangles, "a sequence of Rectangle shapes")
        for i, r in enumerate(rects):
            if not isinstance(r, Rectangle):
                raise ConfigError(f"rectangles[{i}]", r, "must be a Rectangle")
        if not isinstance(self.name, str):
            raise ConfigError("name", self.name, "must be a string")
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "rectangles", rects)
        check_outside(start[:2], self.obstacles, "start")
        check_outside(self.target, self.obstacles, "target")

    @property
    def world(self) -> World:
        rects = self.rectangles or tuple(rectangle_of(e) for e in self.obstacles if isinstance(e, Ellipse))
        shapes = tuple(rectangle(r.center, r.half_width, r.half_height) for r in rects)
        return World(self.start, self.target, shapes, self.name)

    @property
    def models(self) -> ObstacleSet:
        return ObstacleSet.of(self.obstacles)
