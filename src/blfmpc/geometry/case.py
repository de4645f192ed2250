"""A paper-style case: start, target and the paper's obstacle ellipses, with the physical
rectangles they stand for (Section 3.1 inverse). The convenience object of the library example
and the tests; the benchmark's scenarios are `blfmpc.geometry.scenarios`."""

from __future__ import annotations

from dataclasses import dataclass

from blfmpc.errors import ConfigError, require_finite
from blfmpc.geometry.obstacles import Ellipse, ObstacleSet, Rectangle, check_outside, rectangle_of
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
        if len(self.start) != 3:
            raise ConfigError("start", self.start, "must be (x0, y0, psi0)")
        start = tuple(require_finite(f"start[{i}]", v) for i, v in enumerate(self.start))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "target", tuple(require_finite(f"target[{i}]", v)
                                                 for i, v in enumerate(self.target)))
        if len(self.target) != 2:
            raise ConfigError("target", self.target, "must be (x, y)")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "rectangles", tuple(self.rectangles))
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
