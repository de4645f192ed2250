"""Obstacles: axis-aligned ellipses (Eq. 3), circles as a = b (Remark 2), and the equivalent
shapes of a physical rectangle (Section 3.1, Figure 2).

Units: lengths in metres; ``R`` (the safety level R_o of Eq. 3), ``K`` (K_o) and ``sigma``
are dimensionless because d_e is.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Iterable, Mapping, Sequence

import numpy as np

from blfmpc.errors import ConfigError, require_finite, require_point, require_positive, short_repr
from blfmpc.registry import Entry, registry


@dataclass(frozen=True)
class Ellipse:
    """One obstacle of Eq. (3)-(4).

    center: (x_o, y_o) in m; a, b: semi-axes along x and y in m; R: safety level R_o (the
    safety set is d_e <= R, an ellipse of semi-axes a*sqrt(R), b*sqrt(R)); K: repulsive gain
    K_o; sigma: Gaussian width. All must be finite and positive.
    """

    center: tuple[float, float]
    a: float
    b: float
    R: float
    K: float
    sigma: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", require_point("center", self.center))
        for key in ("a", "b", "R", "K", "sigma"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))

    @property
    def semi_axes(self) -> tuple[float, float]:
        """Semi-axes (m) of the safety boundary d_e = R."""
        s = math.sqrt(self.R)
        return (self.a * s, self.b * s)

    @property
    def is_circle(self) -> bool:
        return self.a == self.b

    @property
    def angle(self) -> float:
        """Direction (rad) of the a axis: 0, the ellipse is axis-aligned."""
        return 0.0

    @property
    def A(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The shape matrix diag(1/a^2, 1/b^2) of the generalised Eq. (3)."""
        return ((1.0 / (self.a * self.a), 0.0), (0.0, 1.0 / (self.b * self.b)))


@dataclass(frozen=True)
class Rectangle:
    """A physical axis-aligned rectangular obstacle: centre (m) and half-sizes along x, y (m)."""

    center: tuple[float, float]
    half_width: float
    half_height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", require_point("center", self.center))
        for key in ("half_width", "half_height"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))


def equivalent_ellipse(rect: Rectangle, R: float, K: float, sigma: float) -> Ellipse:
    """Smallest-area axis-aligned ellipse containing ``rect`` (Section 3.1, Figure 2).

    Among ellipses through the corner (w, h), w^2/A^2 + h^2/B^2 = 1, the area pi*A*B is least
    at A = sqrt(2) w, B = sqrt(2) h. The obstacle's a, b are set so that its safety boundary
    d_e = R is that ellipse: a = A / sqrt(R), b = B / sqrt(R).
    """
    s = math.sqrt(2.0 / R)
    return Ellipse(rect.center, rect.half_width * s, rect.half_height * s, R=R, K=K, sigma=sigma)


def equivalent_circle(rect: Rectangle, R: float, K: float, sigma: float, form: str) -> Ellipse:
    """Smallest circle containing ``rect`` (its diagonal is the diameter; Section 3.1, Figure 2).

    The circle's radius is r = sqrt(w^2 + h^2). Two ways to put it in the field:

    * ``form="scaled"``: the proposed measure of Eq. (3) with a = b = r / sqrt(R) and the same
      R_o (Remark 2: a circle is the ellipse with a = b);
    * ``form="classic"``: the circular measure of reference [11] quoted after Eq. (4),
      d_o^2 - R_o with d_o the Euclidean distance, i.e. a = b = 1 m and R_o = r^2.
    Both have the same boundary; they differ in how steep the Gaussian is.
    """
    r = math.hypot(rect.half_width, rect.half_height)
    if form == "scaled":
        s = r / math.sqrt(R)
        return Ellipse(rect.center, s, s, R=R, K=K, sigma=sigma)
    if form == "classic":
        return Ellipse(rect.center, 1.0, 1.0, R=r * r, K=K, sigma=sigma)
    raise ConfigError("form", form, "must be one of scaled, classic")


def rectangle_of(ell: Ellipse) -> Rectangle:
    """The physical rectangle that ``ell`` is the equivalent ellipse of (inverse of
    `equivalent_ellipse`): half-sizes A / sqrt(2), B / sqrt(2) of the safety boundary."""
    A, B = ell.semi_axes
    return Rectangle(ell.center, A / math.sqrt(2.0), B / math.sqrt(2.0))


def circle_for(ell: Ellipse, source: str, form: str) -> Ellipse:
    """The equivalent circle that the circular-obstacle baseline of [11] uses for ``ell``.

    ``source="rectangle"``: the smallest circle containing the physical rectangle that ``ell``
    stands for (Figure 2's construction); ``source="ellipse"``: the smallest circle containing
    the safety ellipse itself (radius max(A, B)). ``form`` as in `equivalent_circle`.
    """
    if ell.is_circle:
        return ell
    if source == "rectangle":
        return equivalent_circle(rectangle_of(ell), R=ell.R, K=ell.K, sigma=ell.sigma, form=form)
    if source == "ellipse":
        r = max(ell.semi_axes)
        # The circle through the ellipse's far vertices is the square with half-size r / sqrt(2)'s
        # circumscribed circle; build it directly from r.
        rect = Rectangle(ell.center, r / math.sqrt(2.0), r / math.sqrt(2.0))
        return equivalent_circle(rect, R=ell.R, K=ell.K, sigma=ell.sigma, form=form)
    raise ConfigError("source", source, "must be one of rectangle, ellipse")


@dataclass(frozen=True)
class EllipseModel:
    """One obstacle model of Eq. (3) generalised to any orientation:
    d_e = (p - c)' A (p - c) with A a 2x2 symmetric positive-definite shape matrix (1/m^2);
    the safety set is d_e <= R. R, K, sigma as in `Ellipse`. An axis-aligned ellipse of
    semi-axes a, b has A = diag(1/a^2, 1/b^2)."""

    center: tuple[float, float]
    A: tuple[tuple[float, float], tuple[float, float]]
    R: float
    K: float
    sigma: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", require_point("center", self.center))
        try:
            A = np.asarray(self.A, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError("A", self.A, "must be a 2x2 matrix") from None
        if A.shape != (2, 2) or not np.all(np.isfinite(A)):
            raise ConfigError("A", self.A, "must be a finite 2x2 matrix")
        if abs(A[0, 1] - A[1, 0]) > 1e-12 * np.abs(A).max():
            raise ConfigError("A", self.A, "must be symmetric")
        a12 = 0.5 * (A[0, 1] + A[1, 0])
        if not (A[0, 0] > 0.0 and A[0, 0] * A[1, 1] - a12 * a12 > 0.0):
            raise ConfigError("A", self.A, "must be positive definite")
        object.__setattr__(self, "A", ((float(A[0, 0]), float(a12)), (float(a12), float(A[1, 1]))))
        for key in ("R", "K", "sigma"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))

    @classmethod
    def from_axes(cls, center, a: float, b: float, angle: float, R: float, K: float, sigma: float) -> "EllipseModel":
        """The ellipse of semi-axes a (along the direction ``angle``, rad CCW) and b in d_e units
        (the safety boundary has semi-axes a sqrt(R), b sqrt(R)): A = Q diag(1/a^2, 1/b^2) Q'."""
        a = require_positive("a", a)
        b = require_positive("b", b)
        th = require_finite("angle", angle)
        c, s = math.cos(th), math.sin(th)
        Q = np.array([[c, -s], [s, c]])
        A = Q @ np.diag([1.0 / (a * a), 1.0 / (b * b)]) @ Q.T
        return cls(center, tuple(map(tuple, A)), R=R, K=K, sigma=sigma)

    @property
    def axes(self) -> tuple[float, float, float]:
        """(a, b, angle): semi-axes in d_e units and the direction (rad) of the a axis."""
        w, V = np.linalg.eigh(np.asarray(self.A))
        return float(1.0 / math.sqrt(w[0])), float(1.0 / math.sqrt(w[1])), float(math.atan2(V[1, 0], V[0, 0]))

    @property
    def semi_axes(self) -> tuple[float, float]:
        """Semi-axes (m) of the safety boundary d_e = R."""
        a, b, _ = self.axes
        s = math.sqrt(self.R)
        return (a * s, b * s)

    @property
    def angle(self) -> float:
        return self.axes[2]

    @property
    def is_circle(self) -> bool:
        return self.A[0][1] == 0.0 and self.A[0][0] == self.A[1][1]


def _model_axes(o) -> tuple[float, float, float]:
    if isinstance(o, Ellipse):
        return o.a, o.b, 0.0
    return o.axes


@dataclass(frozen=True)
class ObstacleSet:
    """N obstacle models as arrays of shape (N,), for vectorised fields (no loop over
    obstacles): centres, shape matrices A = [[A11, A12], [A12, A22]] of Eq. (3) generalised,
    R, K, sigma; semi-axes a, b (d_e units) along the direction ``theta`` (rad)."""

    cx: np.ndarray
    cy: np.ndarray
    A11: np.ndarray
    A12: np.ndarray
    A22: np.ndarray
    R: np.ndarray
    K: np.ndarray
    sigma: np.ndarray
    a: np.ndarray
    b: np.ndarray
    theta: np.ndarray

    @classmethod
    def of(cls, obstacles: Iterable) -> "ObstacleSet":
        """From `Ellipse` (axis-aligned: A = diag(1/a^2, 1/b^2) exactly as Eq. 3) and
        `EllipseModel` objects."""
        obs = list(obstacles)
        arr = lambda f: np.array([f(o) for o in obs], dtype=float)  # noqa: E731
        axes = [_model_axes(o) for o in obs]

        def entry(o, i, j):
            if isinstance(o, Ellipse):
                return (1.0 / (o.a * o.a), 0.0, 1.0 / (o.b * o.b))[i + j]
            return o.A[i][j]
        return cls(arr(lambda o: o.center[0]), arr(lambda o: o.center[1]), arr(lambda o: entry(o, 0, 0)),
                   arr(lambda o: entry(o, 0, 1)), arr(lambda o: entry(o, 1, 1)), arr(lambda o: o.R),
                   arr(lambda o: o.K), arr(lambda o: o.sigma), np.array([x[0] for x in axes], float),
                   np.array([x[1] for x in axes], float), np.array([x[2] for x in axes], float))

    def __post_init__(self) -> None:
        # derived constants used at every field evaluation
        object.__setattr__(self, "inv_a2", self.A11)
        object.__setattr__(self, "inv_b2", self.A22)
        with np.errstate(over="ignore", divide="ignore"):   # a sigma < ~1e-308: inf, refused by config.build
            object.__setattr__(self, "inv_sigma", 1.0 / self.sigma)
        object.__setattr__(self, "axis_aligned", bool(np.all(self.A12 == 0.0)))
        # the same constants as plain floats, one tuple per obstacle, for the scalar field path
        # (blfmpc.guidance.field.evaluate_point with few obstacles: Python floats beat numpy on tiny arrays)
        object.__setattr__(self, "rows", tuple(zip(*(arr.tolist() for arr in (
            self.cx, self.cy, self.A11, self.A12, self.A22, self.R, self.K, self.inv_sigma)))))

    def __len__(self) -> int:
        return int(self.cx.shape[0])

    def row_array(self) -> np.ndarray:
        """`rows` as one contiguous (N, 8) float array, the form the numba-compiled loops take
        (blfmpc.guidance.field, .modulation, .cbf), built once per set and shared by them."""
        arr = self.__dict__.get("_row_array")
        if arr is None:
            arr = np.ascontiguousarray(np.array(self.rows, dtype=float).reshape(len(self.rows), 8))
            object.__setattr__(self, "_row_array", arr)
        return arr


ModelSet = ObstacleSet


def measure_aligned(ex, ey, inv_a2, inv_b2):
    """Eq. (3) for axis-aligned models: d_e = e_x^2 / a^2 + e_y^2 / b^2 from the offsets (floats
    or arrays; plain arithmetic, so the field's numba loops compile it too)."""
    return ex * ex * inv_a2 + ey * ey * inv_b2


def measure_shaped(ex, ey, A11, A12, A22):
    """Eq. (3) for a model with any shape matrix A: the quadratic form e' A e =
    A11 e_x^2 + A22 e_y^2 + 2 A12 e_x e_y (floats or arrays, as `measure_aligned`)."""
    return ex * ex * A11 + ey * ey * A22 + 2.0 * A12 * ex * ey


def measure_from_offsets(ex: np.ndarray, ey: np.ndarray, obs: ObstacleSet) -> np.ndarray:
    """Eq. (3): d_e,i = e_xOi^2 / a_i^2 + e_yOi^2 / b_i^2 (dimensionless; = R_o,i on the safety
    boundary), from the offsets e_xOi = x_o,i - x, e_yOi = y_o,i - y (`measure_aligned`); for a
    rotated model the quadratic form e' A e (`measure_shaped`)."""
    if obs.axis_aligned:
        return measure_aligned(ex, ey, obs.inv_a2, obs.inv_b2)
    return measure_shaped(ex, ey, obs.inv_a2, obs.A12, obs.inv_b2)


def elliptic_measure(x: np.ndarray | float, y: np.ndarray | float, obs: ObstacleSet) -> np.ndarray:
    """Eq. (3) at points: ``x``, ``y`` broadcast against the obstacle axis, scalars give shape
    (N,), arrays of shape (T,) give (T, N)."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    return measure_from_offsets(obs.cx - x, obs.cy - y, obs)


def measure_gradient(x, y, obs: ObstacleSet) -> np.ndarray:
    """Gradient of Eq. (3) with respect to the point p = (x, y): grad d_e = 2 A (p - c);
    shape (..., N, 2) for points of shape (...)."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    px, py = x - obs.cx, y - obs.cy
    return np.stack([2.0 * (obs.A11 * px + obs.A12 * py), 2.0 * (obs.A12 * px + obs.A22 * py)], axis=-1)


def measure_hessian(x, y, obs: ObstacleSet) -> np.ndarray:
    """Hessian of Eq. (3) in p: 2 A, the same at every point; shape (..., N, 2, 2)."""
    shape = np.broadcast_shapes(np.shape(x), np.shape(y))
    H = 2.0 * np.stack([np.stack([obs.A11, obs.A12], -1), np.stack([obs.A12, obs.A22], -1)], -2)
    return np.broadcast_to(H, shape + H.shape).copy()


def _quadrant_problem(y0, y1, e0, e1):
    """The closest-point problem of a point (y0, y1) >= 0 and the ellipse x0^2/e0^2 + x1^2/e1^2 = 1
    in Eberly's form ("Distance from a point to an ellipse"), with the ellipse swapped so that
    e0 >= e1: the closest point is x0 = r0 y0 / (t + rm), x1 = y1 / t where t > 0 is the root of
    the secular function F(t) = (n0 / (t + rm))^2 + (z1 / t)^2 - 1 (`_quadrant_secular`),
    convex and decreasing for t > 0. t = s + 1 for Eberly's multiplier s: for points inside
    near the major axis the root is s ~ -1 + y1 / x1, and x1 = y1 / (s + 1) loses all relative
    precision when s + 1 is formed by cancellation (errors of ~1e-5 relative at the centre); t
    keeps it. Returns (swap, y0, y1, r0, rm, n0, z1, lo, hi) with the root in [lo, hi]."""
    swap = e0 < e1
    y0, y1 = np.where(swap, y1, y0), np.where(swap, y0, y1)
    e0, e1 = np.where(swap, e1, e0), np.where(swap, e0, e1)
    tiny = 1e-12 * (e0 + e1)
    y0 = np.maximum(y0, tiny)
    y1 = np.maximum(y1, tiny)
    z0 = y0 / e0
    z1 = y1 / e1
    g = z0 * z0 + z1 * z1 - 1.0
    r0 = (e0 / e1) ** 2
    rm = (e0 - e1) * (e0 + e1) / (e1 * e1)  # r0 - 1 without cancellation
    n0 = r0 * z0
    # F(z1) >= 0; F(1) <= 0 inside (g < 0), F(hypot(n0, z1)) <= 0 outside
    hi = np.where(g < 0.0, 1.0, np.hypot(n0, z1))
    return swap, y0, y1, r0, rm, n0, z1, z1, hi


def _quadrant_secular(t, n0, z1, rm, derivative: bool = False):
    """Eberly's secular function F(t) = (n0 / (t + rm))^2 + (z1 / t)^2 - 1 (`_quadrant_problem`);
    with ``derivative``, (F(t), F'(t))."""
    u = n0 / (t + rm)
    w = z1 / t
    f = u * u + w * w - 1.0
    return (f, -2.0 * (u * u / (t + rm) + w * w / t)) if derivative else f


def _quadrant_point(t, swap, y0, y1, r0, rm):
    """The closest point (x0, x1) of `_quadrant_problem` at the root t, the unswapped point
    (p0, p1) and the closest point in the caller's axes (q0, q1)."""
    x0 = r0 * y0 / (t + rm)
    x1 = y1 / t
    return x0, x1, np.where(swap, y1, y0), np.where(swap, y0, y1), np.where(swap, x1, x0), np.where(swap, x0, x1)


def _ellipse_distance_quadrant(y0: np.ndarray, y1: np.ndarray, e0: np.ndarray, e1: np.ndarray,
                               iterations: int = 80) -> np.ndarray:
    """Euclidean distance from points (y0, y1) >= 0 to the ellipse x0^2/e0^2 + x1^2/e1^2 = 1:
    `_quadrant_problem` with its root found by robust bisection (vectorised, a fixed number of
    halvings of the bracket). `_ellipse_point_newton` finds the same root in a few Newton steps."""
    swap, y0, y1, r0, rm, n0, z1, t0, t1 = _quadrant_problem(y0, y1, e0, e1)
    for _ in range(iterations):
        t = 0.5 * (t0 + t1)
        gs = _quadrant_secular(t, n0, z1, rm)
        t0 = np.where(gs > 0.0, t, t0)
        t1 = np.where(gs > 0.0, t1, t)
    t = 0.5 * (t0 + t1)
    x0, x1 = _quadrant_point(t, swap, y0, y1, r0, rm)[:2]
    return np.hypot(x0 - y0, x1 - y1)


def _ellipse_point_newton(y0: np.ndarray, y1: np.ndarray, e0: np.ndarray, e1: np.ndarray,
                          max_steps: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """The closest point (q0, q1) of the ellipse x0^2/e0^2 + x1^2/e1^2 = 1 to points
    (y0, y1) >= 0: `_quadrant_problem` solved by Newton's method from the left end of the bracket
    (or the tighter lower bound hypot(n0, z1) - rm, where F >= 0 too). F is convex and
    decreasing, so the steps increase monotonically to the root without overshoot; each is
    clipped to the bracket against rounding, and the loop ends when no step moves t by more
    than 1e-15 relative (3 steps typically, 15 at most over points from the centre to 10 axes
    away and axis ratios to 100)."""
    swap, y0, y1, r0, rm, n0, z1, lo, hi = _quadrant_problem(y0, y1, e0, e1)
    t = np.maximum(lo, np.minimum(np.hypot(n0, z1) - rm, hi))
    for _ in range(max_steps):
        f, fp = _quadrant_secular(t, n0, z1, rm, derivative=True)
        step = np.maximum(np.minimum(t - f / fp, hi), t)
        done = np.all(step - t <= 1e-15 * t)
        t = step
        if done:
            break
    return _quadrant_point(t, swap, y0, y1, r0, rm)[4:]


def _principal_offsets(x, y, obs: ObstacleSet):
    """Offsets p - c of points from each model's centre in its principal frame (turned by
    -theta), and the semi-axes (m) of the safety boundary d_e = R_o along them; shapes (..., N)."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    sr = np.sqrt(obs.R)
    e0 = np.broadcast_to(obs.a * sr, np.broadcast_shapes(x.shape, obs.a.shape))
    e1 = np.broadcast_to(obs.b * sr, e0.shape)
    dx, dy = x - obs.cx, y - obs.cy
    if _turned(obs):
        c, s = np.cos(obs.theta), np.sin(obs.theta)
        dx, dy = c * dx + s * dy, -s * dx + c * dy
    return dx, dy, e0, e1


def _turned(obs: ObstacleSet) -> bool:
    """Some model's principal frame is turned (theta != 0). Not ``not obs.axis_aligned``, which
    says the shape matrices are diagonal: a model given with its longer axis along y (a < b,
    theta ~ 0) is stored with theta = pi/2 and a diagonal matrix, and its a, b lie along y, x."""
    return bool(np.any(obs.theta != 0.0))


def boundary_distance(x: np.ndarray | float, y: np.ndarray | float, obs: ObstacleSet) -> np.ndarray:
    """Signed Euclidean distance (m) from points to each obstacle's safety boundary d_e = R_o:
    positive outside, negative inside. Shapes as in `elliptic_measure`. A rotated model
    is handled in its principal frame (offsets turned by -theta). Robust bisection (80 halvings):
    about 1 ms a call for one point, 1 us a point-model pair for many (``experiments/bench.py``,
    key ``distance``); `distance_and_gradient` gives the same distance (within 1e-10 of the size)
    several times faster, and its gradient."""
    dx, dy, e0, e1 = _principal_offsets(x, y, obs)
    u = np.abs(dx)
    v = np.abs(dy)
    dist = _ellipse_distance_quadrant(u, v, e0, e1)
    inside = (u / e0) ** 2 + (v / e1) ** 2 < 1.0
    return np.where(inside, -dist, dist)


def distance_and_gradient(x: np.ndarray | float, y: np.ndarray | float,
                          obs: ObstacleSet) -> tuple[np.ndarray, np.ndarray]:
    """The signed Euclidean distance (m) from points to each model's safety boundary d_e = R_o
    (positive outside, negative inside, a few 1e-12 m on it: the root finder starts a hair off
    the axes; the same quantity as `boundary_distance`) and
    its gradient in the point (x, y): the boundary's outward unit normal at the closest point.

    For many points at once: ``x``, ``y`` broadcast against the model axis as in
    `elliptic_measure` (scalars give (N,) and (N, 2); arrays of shape (T,) give (T, N) and
    (T, N, 2)). Vectorised numpy, Newton's method on Eberly's secular equation
    (`_ellipse_point_newton`), 3 steps typically. Cost measured by ``experiments/bench.py
    --distance`` (``results/bench.json``, key ``distance``) on 2 shared cores: 0.14-0.2 ms a call
    for one point and 3 or 30 models (`boundary_distance`: 1 ms, 5-7 times more), 0.26 us a
    point-model pair for 10 000 points and 3 models (`boundary_distance`: 1 us); a call's cost is
    mostly numpy's per-operation overhead, so ask for all the points of a step in one call.
    The distance is not differentiable where the closest point is not unique (inside, on the
    segment of the major axis between the centres of curvature; the centre of a circle): there
    the gradient is the normal at one of the closest points."""
    dx, dy, e0, e1 = _principal_offsets(x, y, obs)
    u, v = np.abs(dx), np.abs(dy)
    q0, q1 = _ellipse_point_newton(u, v, e0, e1)
    inside = (u / e0) ** 2 + (v / e1) ** 2 < 1.0
    dist = np.hypot(q0 - u, q1 - v)
    # outward normal grad of x0^2/e0^2 + x1^2/e1^2 at q, back to the point's quadrant and frame
    n0 = np.copysign(q0 / (e0 * e0), dx)
    n1 = np.copysign(q1 / (e1 * e1), dy)
    norm = np.hypot(n0, n1)
    n0, n1 = n0 / norm, n1 / norm
    if _turned(obs):
        c, s = np.cos(obs.theta), np.sin(obs.theta)
        n0, n1 = c * n0 - s * n1, s * n0 + c * n1
    return np.where(inside, -dist, dist), np.stack([n0, n1], axis=-1)


def rectangle_distance(x: np.ndarray | float, y: np.ndarray | float, rect: Rectangle) -> np.ndarray:
    """Euclidean distance (m) from points to a physical rectangle; 0 on or inside it."""
    dx = np.maximum(np.abs(np.asarray(x, dtype=float) - rect.center[0]) - rect.half_width, 0.0)
    dy = np.maximum(np.abs(np.asarray(y, dtype=float) - rect.center[1]) - rect.half_height, 0.0)
    return np.hypot(dx, dy)


def check_outside(point: Sequence[float], obstacles: Sequence[Ellipse], key: str) -> None:
    """Raise `ConfigError` when ``point`` lies in an obstacle's safety set d_e <= R_o."""
    if not obstacles:
        return
    d_e = elliptic_measure(point[0], point[1], ObstacleSet.of(obstacles))
    for i, (de, o) in enumerate(zip(d_e, obstacles)):
        if de <= o.R:
            raise ConfigError(key, tuple(point),
                              f"lies inside the safety set of obstacle {i} (d_e = {de:.3g} <= R_o = {o.R:g})")


def overlapping_pairs(obstacles: Sequence[Ellipse], samples: int = 256) -> list[tuple[int, int]]:
    """Pairs (i, j) of obstacles whose safety sets intersect (sampled on each boundary)."""
    pairs: set[tuple[int, int]] = set()
    if len(obstacles) < 2:
        return []
    th = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    obs = ObstacleSet.of(obstacles)
    for i, o in enumerate(obstacles):
        A, B = o.semi_axes
        ca, sa = math.cos(o.angle), math.sin(o.angle)
        px = o.center[0] + A * np.cos(th) * ca - B * np.sin(th) * sa
        py = o.center[1] + A * np.cos(th) * sa + B * np.sin(th) * ca
        inside = elliptic_measure(px, py, obs) <= obs.R
        for j in range(len(obstacles)):
            if j != i and inside[:, j].any():
                pairs.add((min(i, j), max(i, j)))
    return sorted(pairs)


# ----------------------------------------------------------------------------------------
# Constructions: physical shape (blfmpc.geometry.world) -> the model a method steers with
# ----------------------------------------------------------------------------------------
def _circle_model(center, r: float, R: float, K: float, sigma: float, form: str = "scaled") -> Ellipse:
    """A circle of radius r (m) as an obstacle model: ``scaled`` a = b = r / sqrt(R) (Remark 2),
    ``classic`` a = b = 1 m with R_o = r^2 (the measure of [11]); see `equivalent_circle`."""
    if form == "scaled":
        s = r / math.sqrt(R)
        return Ellipse(center, s, s, R=R, K=K, sigma=sigma)
    if form == "classic":
        return Ellipse(center, 1.0, 1.0, R=r * r, K=K, sigma=sigma)
    raise ConfigError("form", form, "must be one of scaled, classic")


def paper_construction(shape, R: float, K: float, sigma: float):
    """Section 3.1 (Figure 2) generalised to a rotated rectangle: the ellipse with the
    rectangle's centre and axes and semi-axes sqrt(2) times its half-sides (the least-area
    ellipse through the four corners), scaled so that d_e = R is that ellipse. A circle is
    its own model. Any other polygon: ConfigError (use ``mvee``)."""
    from blfmpc.geometry.world import Circle, rectangle_params

    if isinstance(shape, Circle):
        return _circle_model(shape.center, shape.radius, R, K, sigma)
    rp = rectangle_params(shape)
    if rp is None:
        raise ConfigError("construction", "paper", "the paper's construction needs a rectangle (use mvee)")
    c, w, h, ang = rp
    s = math.sqrt(2.0 / R)
    if ang == 0.0:
        return Ellipse(c, w * s, h * s, R=R, K=K, sigma=sigma)
    return EllipseModel.from_axes(c, w * s, h * s, ang, R=R, K=K, sigma=sigma)


@lru_cache(maxsize=64)
def _mvee_problem(n: int):
    """The MVEE program of `mvee` for n points, the points a cvxpy Parameter (the problem
    is DPP: M @ q_i is a variable times a parameter), so cvxpy canonicalises it once per n and
    each later solve only refills the data (about 5x faster; the solution is bit-identical)."""
    import cvxpy as cp

    M = cp.Variable((2, 2), PSD=True)
    d = cp.Variable(2)
    Q = cp.Parameter((n, 2))
    cons = [cp.norm(M @ Q[i] + d, 2) <= 1.0 for i in range(n)]
    return cp.Problem(cp.Maximize(cp.log_det(M)), cons), M, d, Q


def mvee(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-volume enclosing ellipse of a point set (Boyd & Vandenberghe, Convex Optimization,
    Sec. 8.4.1): maximise log det M subject to ||M p_i + d|| <= 1, solved with cvxpy and Clarabel
    in centred, unit-scaled coordinates. Returns (center c, matrix P) with the ellipse
    {p : (p - c)' P (p - c) <= 1}."""
    import cvxpy as cp

    pts = np.asarray(points, dtype=float)
    mid = pts.mean(axis=0)
    scale = float(np.max(np.abs(pts - mid)))
    q = (pts - mid) / scale
    prob, M, d, Q = _mvee_problem(len(q))
    Q.value = q
    with warnings.catch_warnings():   # "optimal_inaccurate" at these tight tolerances is ~1e-7 off
        warnings.simplefilter("ignore", UserWarning)
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12,
                   tol_ktratio=1e-10, max_iter=500)
    if prob.status not in ("optimal", "optimal_inaccurate") or M.value is None:
        raise ConfigError("construction", "mvee", f"the enclosing-ellipse problem failed ({prob.status})")
    Mv = 0.5 * (M.value + M.value.T)
    c = -np.linalg.solve(Mv, d.value)
    P = Mv.T @ Mv
    # containment exactly: scale by the largest vertex measure when the solver is a hair off
    off = q - c
    worst = float(np.max(np.einsum("ij,jk,ik->i", off, P, off)))
    P = P / max(1.0, worst)
    return c * scale + mid, P / (scale * scale)


def mvee_construction(shape, R: float, K: float, sigma: float):
    """The minimum-volume ellipse enclosing a convex polygon (`mvee` of its vertices),
    scaled so that d_e = R is that ellipse: with the MVEE {p : (p - c)' P (p - c) <= 1},
    d_e = (p - c)' A (p - c) equals R on it when A = R P. On a rectangle it is Section 3.1's
    ellipse (the least-area ellipse through the corners, by symmetry: the MVEE of a centrally
    symmetric body is centred and aligned with its symmetry axes), returned in that closed form
    (`paper_construction`; no conic program; test_world checks it against `mvee`).
    A circle is its own model."""
    from blfmpc.geometry.world import Circle, rectangle_params

    if isinstance(shape, Circle):
        return _circle_model(shape.center, shape.radius, R, K, sigma)
    if rectangle_params(shape) is not None:
        return paper_construction(shape, R, K, sigma)
    c, P = mvee(shape.array)
    return EllipseModel(tuple(c), tuple(map(tuple, P * R)), R=R, K=K, sigma=sigma)


def min_circle(shape) -> tuple[tuple[float, float], float]:
    """Smallest enclosing circle (centre, radius) of a shape: exact for a circle, shapely's
    ``minimum_bounding_circle`` / ``minimum_bounding_radius`` (GEOS) for a polygon."""
    import shapely

    from blfmpc.geometry.world import Circle

    if isinstance(shape, Circle):
        return shape.center, shape.radius
    g = shape.geometry
    c = shapely.minimum_bounding_circle(g).centroid
    return (float(c.x), float(c.y)), float(shapely.minimum_bounding_radius(g))


def min_circle_construction(shape, R: float, K: float, sigma: float, form: str = "scaled") -> Ellipse:
    """The smallest circle enclosing the shape (Figure 2's equivalent circle of a rectangle),
    as a model of ``form`` scaled (a = b = r / sqrt(R)) or classic (see `_circle_model`)."""
    c, r = min_circle(shape)
    return _circle_model(c, r, R, K, sigma, form)


CONSTRUCTIONS = registry("constructions")
"""name -> construction ``(shape, R, K, sigma) -> model`` (a `blfmpc.registry.Registry`;
``CONSTRUCTIONS.entry(name)`` gives its display name and notes, which the benchmark's
aggregates and the figures' legends print)."""


def register_construction(name: str, *, display_name: str, notes: str):
    """Decorator: make the construction ``fn(shape, R, K, sigma) -> model`` available by
    ``name`` (``proposed.construction``, ``baseline.construction``, a benchmark arm's
    ``construction``); ``display_name``: how legends name the model ("MVEE ellipse");
    ``notes``: one sentence on what it builds (the benchmark's aggregates list it)."""
    def deco(fn):
        CONSTRUCTIONS.add(Entry(name, fn, display_name=display_name, notes=notes))
        return fn
    return deco


def _min_circle_classic(shape, R: float, K: float, sigma: float) -> Ellipse:
    return min_circle_construction(shape, R, K, sigma, "classic")


register_construction("paper", display_name="Section 3.1 ellipse",
                      notes="Section 3.1's sqrt(2) ellipse of a rectangle (rectangles only)")(paper_construction)
register_construction("mvee", display_name="MVEE ellipse",
                      notes="minimum-volume enclosing ellipse (cvxpy log_det + Clarabel), d_e = R_o on it")(mvee_construction)
register_construction("min_circle", display_name="enclosing circle",
                      notes="smallest enclosing circle (shapely minimum_bounding_circle), "
                            "a = b = r / sqrt(R_o)")(min_circle_construction)
register_construction("min_circle_classic", display_name="enclosing circle (classic)",
                      notes="smallest enclosing circle as a = b = 1 m, R_o = r^2 ([11]'s measure)")(_min_circle_classic)


def build_model(shape, construction: str, defaults) -> "Ellipse | EllipseModel":
    """One shape's model by the named construction; the shape's own K, sigma, R override
    ``defaults`` (a mapping with K_o, sigma, R_o). What the construction returns must be a
    model (`Ellipse` or `EllipseModel`: a centre, a shape matrix, R, K and sigma, each checked
    when it is made); anything else (None, a number, a bare matrix) is a ConfigError naming the
    construction, not an AttributeError where the field first reads it."""
    if construction not in CONSTRUCTIONS:
        raise ConfigError("construction", construction, f"must be one of {', '.join(CONSTRUCTIONS)}")
    from blfmpc.geometry.world import resolve_gains

    g = resolve_gains(shape, defaults)
    model = CONSTRUCTIONS[construction](shape, g["R"], g["K"], g["sigma"])
    if not isinstance(model, (Ellipse, EllipseModel)):
        raise ConfigError("construction", construction,
                          f"returned {short_repr(model, 40)} ({type(model).__name__}) for a {type(shape).__name__}: "
                          "a construction must return an obstacle model, an Ellipse or an EllipseModel "
                          "(centre, shape matrix A, R, K, sigma)")
    return model


def build_models(world, construction: str, defaults) -> ObstacleSet:
    """The `ModelSet` of every physical obstacle of ``world`` by one construction."""
    return ObstacleSet.of([build_model(o, construction, defaults) for o in world.obstacles])


# ----------------------------------------------------------------------------------------
# The one obstacle parser: a config obstacle and a JSON scenario obstacle -> physical shape
# ----------------------------------------------------------------------------------------
OBSTACLE_GAIN_KEYS = ("K_o", "sigma", "R_o")
OBSTACLE_KEYS = {"polygon": ("vertices",), "circle": ("center", "radius"),
                 "rectangle": ("center", "half_width", "half_height", "angle_deg"), None: ("center", "a", "b")}
"""The keys of each obstacle type (None: a paper ellipse, the config's obstacle without a type);
``angle_deg`` of a rectangle is optional (0)."""


def _kind_name(kind) -> str:
    return kind or "paper ellipse"


SAFETY_AXIS_RANGE = (1e-6, 1e6)
"""Semi-axes a sqrt(R_o), b sqrt(R_o) (m) of a paper ellipse's safety boundary: from the
smallest polygon size (blfmpc.geometry.world) to the coordinate bound (blfmpc.errors.COORD_LIMIT);
the rectangle the ellipse stands for has half-sides of these over sqrt 2."""


def _check_safety_axes(key: str, o: Mapping, ell: "Ellipse", r_key: str) -> None:
    """ConfigError unless the safety semi-axes of the paper ellipse ``ell`` lie in
    `SAFETY_AXIS_RANGE`, naming R_o when it is the extreme factor (outside [1e-12, 1e12]), else
    the axis (R_o = 1e300 had been reported as a rectangle vertex of -1.4e150)."""
    lo, hi = SAFETY_AXIS_RANGE
    for name, semi in zip(("a", "b"), ell.semi_axes):
        if not lo <= semi <= hi:
            extreme_R = not 1e-12 <= ell.R <= 1e12
            k = (f"{key}.R_o" if r_key == "R_o" else r_key) if extreme_R else f"{key}.{name}"
            raise ConfigError(k, ell.R if extreme_R else o[name],
                              f"gives the safety semi-axis {name} sqrt(R_o) = {semi:.3g} m, which must be from "
                              f"{lo:g} to {hi:g} m (the smallest polygon to the coordinate bound)")


def parse_obstacle(key: str, o, defaults=None, kinds=("polygon", "circle"), default_key: str = "defaults"):
    """One obstacle mapping -> ``(shape, paper_ellipse)``: the physical shape
    (`blfmpc.geometry.world.ConvexPolygon` / `blfmpc.geometry.world.Circle`,
    a rectangle as a polygon) and, for the config's paper ellipse (no type), its
    `Ellipse` (else None). The one parser of every path: a config obstacle
    (``experiment.cases[i].obstacles[j]``, ``kinds`` with ``rectangle`` and None), a JSON
    scenario's (`blfmpc.geometry.scenarios.validate_obstacle`) and the benchmark's
    (``blfmpc.pipeline.bench_run.shape_of``). Keys whose value is None are absent. Gains: the
    obstacle's own ``K_o``, ``sigma``, ``R_o``, else ``defaults`` (a mapping; a missing
    default stays None on the shape); each checked under the key that set it
    (``<default_key>.<name>`` for a default). Polygons: `blfmpc.geometry.world.clean_polygon`.
    Raises `ConfigError` naming ``key`` and the field."""
    from blfmpc.errors import ANGLE_LIMIT, require_angle
    from blfmpc.geometry.world import Circle, ConvexPolygon, rectangle

    if not isinstance(o, Mapping):
        raise ConfigError(key, o, "must be an object with a type")
    kind = o.get("type")
    if kind not in kinds or (kind is not None and not isinstance(kind, str)):
        names = ", ".join(k for k in kinds if k is not None)
        raise ConfigError(f"{key}.type", kind, f"must be one of {names}" + (" (or absent: a paper ellipse)" if None in kinds else ""))
    known = {"type", *OBSTACLE_GAIN_KEYS, *(k for ks in OBSTACLE_KEYS.values() for k in ks)}
    allowed = {"type", *OBSTACLE_GAIN_KEYS, *OBSTACLE_KEYS[kind]}
    for k in o:
        if k not in allowed and (k not in known or o[k] is not None):
            raise ConfigError(f"{key}.{k}", o[k], f"unknown key for a {_kind_name(kind)} obstacle "
                                                   f"(allowed: {', '.join(sorted(allowed - {'type'} if kind is None else allowed))})")
    for k in OBSTACLE_KEYS[kind]:
        if o.get(k) is None and k != "angle_deg":
            raise ConfigError(f"{key}.{k}", None, f"missing (required for a {_kind_name(kind)} obstacle)")
    gains = {}
    for attr, name in (("K", "K_o"), ("sigma", "sigma"), ("R", "R_o")):
        if o.get(name) is not None:
            gains[attr] = require_positive(f"{key}.{name}", o[name])
        elif defaults is not None and defaults.get(name) is not None:
            gains[attr] = require_positive(f"{default_key}.{name}", defaults[name])
        else:
            gains[attr] = None

    def scoped(fn, *args, **kw):
        try:
            return fn(*args, **kw)
        except ConfigError as exc:
            raise ConfigError(f"{key}.{exc.key}" if exc.key else key, exc.value, exc.rule) from None

    if kind == "polygon":
        from blfmpc.geometry.world import clean_polygon

        return ConvexPolygon(tuple(clean_polygon(f"{key}.vertices", o["vertices"])), **gains), None
    if kind == "circle":
        return scoped(Circle, o["center"], o["radius"], **gains), None
    if kind == "rectangle":
        ang = o.get("angle_deg")
        ang = 0.0 if ang is None else require_angle(f"{key}.angle_deg", ang, limit=math.degrees(ANGLE_LIMIT), unit="deg")
        return scoped(rectangle, o["center"], o["half_width"], o["half_height"], math.radians(ang), **gains), None
    ell = scoped(Ellipse, o["center"], o["a"], o["b"], R=gains["R"], K=gains["K"], sigma=gains["sigma"])
    _check_safety_axes(key, o, ell, "R_o" if o.get("R_o") is not None else f"{default_key}.R_o")
    r = rectangle_of(ell)
    return scoped(rectangle, r.center, r.half_width, r.half_height, 0.0, **gains), ell
