"""The physical world of a scenario: start, target and the obstacles' true shapes.

A method never steers with these shapes directly: it steers with a *model* of each obstacle
(an equivalent ellipse or circle, `blfmpc.geometry.obstacles`) built by a named construction.
Collision and clearance are judged here, against the physical shapes, the same for every method.

Shapes: `Circle` (centre, radius) and `ConvexPolygon` (vertices); rectangles,
axis-aligned or rotated, are convex polygons (`rectangle`). Lengths in metres, angles in
radians (counter-clockwise). Every shape carries a shapely geometry for drawing and set
operations; distances to circles are computed exactly, to polygons by shapely.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Mapping, Optional, Sequence, Union

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from blfmpc.errors import ConfigError, require_finite, require_point, require_positive


GAIN_NAMES = (("K", "K_o"), ("sigma", "sigma"), ("R", "R_o"))
"""The obstacle gains: (library attribute of a shape or model, config / JSON key)."""


def resolve_gains(own, defaults) -> dict:
    """The one own-or-default rule of the obstacle gains: ``{"K", "sigma", "R"}`` of one obstacle,
    each its own value where it sets one, else ``defaults`` (a mapping with K_o, sigma, R_o; a
    missing default gives None). ``own``: a shape (attributes K, sigma, R; None = not set) or a
    config / JSON obstacle mapping (keys K_o, sigma, R_o)."""
    out = {}
    for attr, key in GAIN_NAMES:
        v = own.get(key) if isinstance(own, Mapping) else getattr(own, attr, None)
        out[attr] = v if v is not None else (defaults.get(key) if defaults is not None else None)
    return out


def gain_key(path: str, own: Mapping, attr: str) -> str:
    """The config key that set gain ``attr`` (K, sigma or R) of the obstacle at ``path``: its
    own key when it sets one, else the ``obstacle`` section's default."""
    key = dict(GAIN_NAMES)[attr]
    return f"{path}.{key}" if own.get(key) is not None else f"obstacle.{key}"


def _gains(obj) -> None:
    for key in ("K", "sigma", "R"):
        val = getattr(obj, key)
        if val is not None:
            object.__setattr__(obj, key, require_positive(key, val))


@dataclass(frozen=True)
class Circle:
    """A circular obstacle: ``center`` (m), ``radius`` (m) > 0; optional per-obstacle gains
    ``K`` (K_o), ``sigma``, ``R`` (R_o); None means the configured defaults."""

    center: tuple[float, float]
    radius: float
    K: Optional[float] = None
    sigma: Optional[float] = None
    R: Optional[float] = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", require_point("center", self.center))
        object.__setattr__(self, "radius", require_positive("radius", self.radius))
        if self.radius < MIN_SIZE:
            raise ConfigError("radius", self.radius, f"must be >= {MIN_SIZE:g} m")
        _gains(self)

    @property
    def geometry(self) -> Polygon:
        """A 256-gon of the circle, for drawing and overlap tests only."""
        return Point(self.center).buffer(self.radius, quad_segs=64)

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Euclidean distance (m) from points to the disc (0 on or inside it), exact."""
        return np.maximum(np.hypot(np.asarray(x, float) - self.center[0],
                                   np.asarray(y, float) - self.center[1]) - self.radius, 0.0)

    def rotated(self, angle: float, about=(0.0, 0.0)) -> "Circle":
        return replace(self, center=tuple(_rotate(np.array([self.center]), angle, about)[0]))

    def translated(self, dx: float, dy: float) -> "Circle":
        return replace(self, center=(self.center[0] + dx, self.center[1] + dy))


@dataclass(frozen=True)
class ConvexPolygon:
    """A convex polygonal obstacle: ``vertices`` ((x, y), ...) in metres, either orientation
    (stored counter-clockwise); at least 3 vertices, convex, not self-intersecting, with area > 0.
    Optional per-obstacle gains as for `Circle`."""

    vertices: tuple[tuple[float, float], ...]
    K: Optional[float] = None
    sigma: Optional[float] = None
    R: Optional[float] = None

    def __post_init__(self) -> None:
        pts = clean_polygon("vertices", self.vertices)
        if _signed_area(pts) < 0.0:
            pts = pts[::-1]
        object.__setattr__(self, "vertices", tuple(pts))
        _gains(self)

    @cached_property
    def geometry(self) -> Polygon:
        """The shapely Polygon (made once per shape)."""
        return Polygon(self.vertices)

    @property
    def array(self) -> np.ndarray:
        """Vertices as an (n, 2) array, counter-clockwise."""
        return np.asarray(self.vertices, dtype=float)

    def halfplanes(self) -> tuple[np.ndarray, np.ndarray]:
        """Outward unit normals (n, 2) and offsets (n,): the polygon is {p : normals @ p <= h}."""
        v = self.array
        e = np.roll(v, -1, axis=0) - v
        nrm = np.column_stack([e[:, 1], -e[:, 0]])
        nrm /= np.hypot(nrm[:, 0], nrm[:, 1])[:, None]
        return nrm, np.einsum("ij,ij->i", nrm, v)

    def distance(self, x: np.ndarray, y: np.ndarray, points=None) -> np.ndarray:
        """Euclidean distance (m) from points to the polygon (0 on or inside it), by shapely;
        ``points``: the same points as shapely Points already (made once for many shapes)."""
        if points is None:
            x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
            points = shapely.points(x, y)
        return shapely.distance(self.geometry, points)

    def rotated(self, angle: float, about=(0.0, 0.0)) -> "ConvexPolygon":
        return replace(self, vertices=tuple(map(tuple, _rotate(self.array, angle, about))))

    def translated(self, dx: float, dy: float) -> "ConvexPolygon":
        return replace(self, vertices=tuple((x + dx, y + dy) for x, y in self.vertices))


def _has_reflex(pts: Sequence[tuple[float, float]]) -> bool:
    """True when consecutive edges turn both ways (a non-convex or collinear-folded ring)."""
    v = np.asarray(pts, float)
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    scale = np.max(np.abs(cross)) if cross.size else 0.0
    return bool(np.any(cross > 1e-12 * scale) and np.any(cross < -1e-12 * scale))


MAX_VERTICES = 10_000
"""Most vertices a polygon may have (a bound on the work of every check and of L*)."""
MIN_SIZE = 1e-6
"""Least size (m) of an obstacle (a circle's radius, a polygon's extent): 1 micrometre, what
the JSON scenarios keep; below it the models' 1 / a^2 overflow (a radius of 1e-300 was a
ZeroDivisionError)."""


def _signed_area(pts) -> float:
    v = np.asarray(pts, float)
    c = v - v.mean(axis=0)
    return 0.5 * float(np.sum(c[:, 0] * np.roll(c[:, 1], -1) - np.roll(c[:, 0], -1) * c[:, 1]))


def clean_polygon(key: str, vertices) -> list[tuple[float, float]]:
    """The one polygon rule of every obstacle path (a config obstacle, a JSON scenario, a
    library `ConvexPolygon`): the vertices of a convex, simple polygon of positive area,
    in the given orientation, with repeated vertices (consecutive, the ring closed or not) and
    collinear ones (on a straight edge) removed, since each would give an edge without a
    direction (a NaN normal that hid the obstacle from `World.collides`) or a
    redundant one. A vertex is repeated when it lies within 1e-12 of the polygon's size of the
    previous one, collinear when the turn there has |sin| <= 1e-12 and goes straight on;
    a turn back (a zero-width spike) is refused. What is left must have >= 3 vertices and
    area > 0, be simple and turn one way only. Raises `ConfigError` naming ``key``."""
    if vertices is None or isinstance(vertices, (str, bytes)) or isinstance(vertices, dict):
        raise ConfigError(key, vertices, "must be a list of [x, y] points with at least 3 vertices")
    try:
        raw = list(vertices)
    except TypeError:
        raise ConfigError(key, vertices, "must be a list of [x, y] points with at least 3 vertices") from None
    if len(raw) > MAX_VERTICES:
        raise ConfigError(key, f"<{len(raw)} vertices>", f"a polygon may have at most {MAX_VERTICES} vertices")
    pts = [require_point(f"{key}[{i}]", p) for i, p in enumerate(raw)]
    if len(pts) < 3:
        raise ConfigError(key, vertices, "must be a list of [x, y] points with at least 3 vertices")
    v = np.asarray(pts, float)
    size = float(np.max(np.ptp(v, axis=0)))
    if size < MIN_SIZE:
        raise ConfigError(key, vertices, f"the polygon is smaller than {MIN_SIZE:g} m")
    tol = 1e-12 * size
    # repeated vertices (including a closing copy of the first)
    keep: list[int] = []
    for i in range(len(v)):
        if not keep or np.hypot(*(v[i] - v[keep[-1]])) > tol:
            keep.append(i)
    while len(keep) > 1 and np.hypot(*(v[keep[-1]] - v[keep[0]])) <= tol:
        keep.pop()
    # collinear vertices, until none is left (removing one can make its neighbour collinear)
    changed = True
    while changed and len(keep) >= 3:
        changed = False
        for j in range(len(keep)):
            a, b, c = v[keep[j - 1]], v[keep[j]], v[keep[(j + 1) % len(keep)]]
            e1, e2 = b - a, c - b
            n1, n2 = math.hypot(*e1), math.hypot(*e2)
            cross = e1[0] * e2[1] - e1[1] * e2[0]
            if abs(cross) <= 1e-12 * n1 * n2:
                if float(e1 @ e2) < 0.0 and len(keep) > 3:
                    raise ConfigError(key, vertices, f"vertex {keep[j]} turns straight back (a zero-width spike): "
                                                     "the polygon intersects itself")
                del keep[j]
                changed = True
                break
    if len(keep) < 3:
        raise ConfigError(key, vertices, "the polygon has zero area (its vertices lie on one line)")
    out = [pts[i] for i in keep]
    poly = Polygon(out)
    if not poly.is_valid:
        raise ConfigError(key, vertices, f"the polygon intersects itself ({shapely.is_valid_reason(poly)})")
    if not abs(_signed_area(out)) > 1e-12 * size * size:
        raise ConfigError(key, vertices, "the polygon has zero area")
    if _has_reflex(out) or not poly.convex_hull.equals(poly):
        raise ConfigError(key, vertices, "the polygon is not convex")
    return out


Shape = Union[Circle, ConvexPolygon]


def _rotate(p: np.ndarray, angle: float, about) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    q = p - np.asarray(about, float)
    return np.column_stack([c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1]]) + np.asarray(about, float)


def rectangle(center, half_width: float, half_height: float, angle: float = 0.0, **gains) -> ConvexPolygon:
    """The rectangle of half-sizes ``half_width`` (along its own x axis) and ``half_height``,
    centred at ``center`` and turned counter-clockwise by ``angle`` (rad), as a ConvexPolygon."""
    c = require_point("center", center)
    w = require_positive("half_width", half_width)
    h = require_positive("half_height", half_height)
    a = require_finite("angle", angle)
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) + np.asarray(c)
    return ConvexPolygon(tuple(map(tuple, _rotate(corners, a, c))), **gains)


def rectangle_params(poly: ConvexPolygon, tol: float = 1e-9):
    """(center, half_width, half_height, angle) when ``poly`` is a rectangle, else None.
    The angle is that of the first edge, in (-pi/2, pi/2]."""
    v = poly.array
    if v.shape[0] != 4:
        return None
    e = np.roll(v, -1, axis=0) - v
    scale = float(np.max(np.hypot(e[:, 0], e[:, 1])))
    for i in range(4):
        if abs(float(e[i] @ e[(i + 1) % 4])) > tol * scale * scale:
            return None
    center = v.mean(axis=0)
    w = 0.5 * math.hypot(*e[0])
    h = 0.5 * math.hypot(*e[1])
    ang = math.atan2(e[0, 1], e[0, 0])
    if ang > math.pi / 2:
        ang -= math.pi
    elif ang <= -math.pi / 2:
        ang += math.pi
    return (float(center[0]), float(center[1])), w, h, ang


@dataclass(frozen=True)
class World:
    """start (x0, y0, psi0) in m, m, rad; target (m); obstacles: physical shapes."""

    start: tuple[float, float, float]
    target: tuple[float, float]
    obstacles: tuple[Shape, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        try:
            start = list(self.start)
        except TypeError:
            raise ConfigError("start", self.start, "must be (x0, y0, psi0)") from None
        if len(start) != 3:
            raise ConfigError("start", self.start, "must be (x0, y0, psi0)")
        object.__setattr__(self, "start", tuple(require_finite(f"start[{i}]", v) for i, v in enumerate(start)))
        object.__setattr__(self, "target", require_point("target", self.target))
        if self.obstacles is None or isinstance(self.obstacles, (str, bytes)) or not hasattr(self.obstacles, "__iter__"):
            raise ConfigError("obstacles", self.obstacles, "must be a sequence of Circle / ConvexPolygon shapes")
        if not isinstance(self.name, str):
            raise ConfigError("name", self.name, "must be a string")
        obs = tuple(self.obstacles)
        for i, o in enumerate(obs):
            if not isinstance(o, (Circle, ConvexPolygon)):
                raise ConfigError(f"obstacles[{i}]", o, "must be a Circle or a ConvexPolygon")
        object.__setattr__(self, "obstacles", obs)
        # collision fast path: each shape's bounding circle, then (near it) its half-planes
        bx, by, br, detail = [], [], [], []
        for o in obs:
            if isinstance(o, Circle):
                bx.append(o.center[0]); by.append(o.center[1]); br.append(o.radius)  # noqa: E702
                detail.append(None)
            else:
                v = o.array
                c = v.mean(axis=0)
                bx.append(float(c[0])); by.append(float(c[1]))  # noqa: E702
                br.append(float(np.max(np.hypot(v[:, 0] - c[0], v[:, 1] - c[1]))))
                nrm, h = o.halfplanes()
                detail.append(tuple(zip(nrm[:, 0].tolist(), nrm[:, 1].tolist(), h.tolist())))
        object.__setattr__(self, "_bound", tuple(zip(bx, by, br)))
        object.__setattr__(self, "_bx", np.array(bx))
        object.__setattr__(self, "_by", np.array(by))
        object.__setattr__(self, "_br", np.array(br))
        object.__setattr__(self, "_detail", tuple(detail))
        object.__setattr__(self, "_hmax", tuple(0.0 if d is None else max(abs(h) for _, _, h in d) for d in detail))

    def distance(self, x, y) -> np.ndarray:
        """Euclidean distance (m) from each point to the nearest physical obstacle (0 on or
        inside one; +inf without obstacles); ``x``, ``y`` of one shape, result (T,) flattened."""
        x = np.atleast_1d(np.asarray(x, float)).ravel()
        out = np.full(x.shape, np.inf)
        for d in self.distances(x, y):
            out = np.minimum(out, d)
        return out

    def distances(self, x, y) -> list[np.ndarray]:
        """Per obstacle, in order, the Euclidean distance (m) from each point to it (0 on or
        inside; `ConvexPolygon.distance`, `Circle.distance`), the points made into
        shapely Points once for all polygons."""
        x = np.atleast_1d(np.asarray(x, float)).ravel()
        y = np.atleast_1d(np.asarray(y, float)).ravel()
        pts = shapely.points(x, y) if any(isinstance(o, ConvexPolygon) for o in self.obstacles) else None
        return [o.distance(x, y, points=pts) if isinstance(o, ConvexPolygon) else o.distance(x, y)
                for o in self.obstacles]

    def least_distances(self, x, y) -> np.ndarray:
        """Per obstacle, in order, the least Euclidean distance (m) from the points to it (0 if
        one lies on or inside it): exactly ``[d.min() for d in distances(x, y)]``, but a
        polygon is measured only at the points that can come closest. With (b, r) its bounding
        circle, |p - b| - r is a lower bound of the distance from p; the exact distance u at the
        point where that bound is least caps the answer, so only points with a bound below u
        (less a rounding allowance) are measured (a path of thousands of samples passes near an
        obstacle at few); of those, only the ones whose half-plane bound max_j (n_j . p - h_j)
        (the distance beyond the farthest edge line, at most the distance to the polygon) is also
        below u: shapely makes a Point per measured sample, the dearest part of the metrics."""
        x = np.atleast_1d(np.asarray(x, float)).ravel()
        y = np.atleast_1d(np.asarray(y, float)).ravel()
        out = np.empty(len(self.obstacles))
        for i, (o, (bx, by, br)) in enumerate(zip(self.obstacles, self._bound)):
            if isinstance(o, Circle):
                out[i] = float(np.min(o.distance(x, y)))
                continue
            centre = np.hypot(x - bx, y - by)
            lower = centre - br
            k = int(np.argmin(lower))
            cap = float(o.distance(x[k], y[k]))
            # the bound as computed can exceed the true distance by a few ulps of |p - b| + r
            near = np.flatnonzero(lower - 1e-12 * (centre + br) <= cap)
            if near.size > 1:   # the half-planes' bound max_j (n_j . p - h_j) <= distance, tighter near the shape
                hp = np.asarray(self._detail[i])
                xn, yn = x[near], y[near]
                edge = (xn[:, None] * hp[:, 0] + yn[:, None] * hp[:, 1] - hp[:, 2]).max(axis=1)
                # (rounding: a few ulps of |x| + |y| + |h|, and the unit normals' own)
                near = near[edge - 1e-12 * (1.0 + np.abs(xn) + np.abs(yn) + self._hmax[i]) <= cap]
                if near.size > 1:   # a sample equal to the one before it (a vehicle at rest) has its distance
                    xn, yn = x[near], y[near]
                    near = near[np.r_[True, (xn[1:] != xn[:-1]) | (yn[1:] != yn[:-1])]]
            out[i] = min(cap, float(np.min(o.distance(x[near], y[near])))) if near.size else cap
        return out

    def inside(self, x, y) -> np.ndarray:
        """Whether each point lies in (or on) some physical obstacle."""
        return self.distance(x, y) <= 0.0

    def collides(self, x: float, y: float, radius: float = 0.0) -> bool:
        """Whether a disc of ``radius`` (m) at (x, y) touches an obstacle (the per-step check):
        each shape's bounding circle first, then a polygon's half-planes (inside iff every
        n . p <= h; outside, max(n . p - h) is a lower bound of the distance), the exact
        distance only when that bound is within ``radius``."""
        if len(self._bound) <= 8:
            near = [i for i, (cx, cy, r) in enumerate(self._bound) if math.hypot(cx - x, cy - y) <= r + radius]
        else:
            dx = self._bx - x
            dy = self._by - y
            rr = self._br + radius
            hit = dx * dx + dy * dy <= rr * rr
            if not hit.any():
                return False
            near = np.flatnonzero(hit).tolist()
        for i in near:
            hp = self._detail[i]
            if hp is None:        # a circle: its bounding circle is exact
                return True
            worst = max(nx * x + ny * y - h for nx, ny, h in hp)
            if worst <= 0.0 or (radius > 0.0 and worst <= radius
                                and float(self.obstacles[i].distance(x, y)) <= radius):
                return True
        return False

    def free_radius(self, x: float, y: float) -> float:
        """A lower bound (m) of the distance from (x, y) to every obstacle: per shape the gap to
        its bounding circle, for a polygon closer than its bounding radius the larger of that and
        its half-planes' bound max_j (n_j . p - h_j) (the distance beyond its farthest edge line)
        less a rounding allowance of 1e-9 (1 + |x| + |y| + max |h|) m; the least over the shapes
        (0 inside one; +inf without obstacles). The loop skips the collision test while the
        vehicle has moved less than this (minus its footprint)."""
        if not self._bound:
            return math.inf
        if x != x or y != y:   # NaN: no bound can be given (every comparison below would be False)
            return 0.0
        if len(self._bound) <= 8:
            gaps = [math.hypot(cx - x, cy - y) - r for cx, cy, r in self._bound]
        else:
            gaps = (np.hypot(self._bx - x, self._by - y) - self._br).tolist()
        best = math.inf
        for i, g in enumerate(gaps):
            if g < best:
                hp = self._detail[i]
                if hp is not None and g < self._bound[i][2]:   # near a polygon: its edge lines bound tighter
                    edge = max(nx * x + ny * y - h for nx, ny, h in hp) - 1e-9 * (1.0 + abs(x) + abs(y) + self._hmax[i])
                    if edge > g:
                        g = edge
                if g < best:
                    best = g
        return max(0.0, best)

    def rotated(self, angle: float, about=(0.0, 0.0)) -> "World":
        """The world turned by ``angle`` (rad, CCW) about ``about``; headings turn by ``angle``."""
        s = _rotate(np.array([self.start[:2]]), angle, about)[0]
        t = _rotate(np.array([self.target]), angle, about)[0]
        return World((float(s[0]), float(s[1]), self.start[2] + angle), (float(t[0]), float(t[1])),
                     tuple(o.rotated(angle, about) for o in self.obstacles), self.name)

    def translated(self, dx: float, dy: float) -> "World":
        return World((self.start[0] + dx, self.start[1] + dy, self.start[2]),
                     (self.target[0] + dx, self.target[1] + dy),
                     tuple(o.translated(dx, dy) for o in self.obstacles), self.name)
