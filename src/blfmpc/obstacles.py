"""Obstacles: axis-aligned ellipses (Eq. 3), circles as a = b (Remark 2), and the equivalent
shapes of a physical rectangle (Section 3.1, Figure 2).

Units: lengths in metres; ``R`` (the safety level R_o of Eq. 3), ``K`` (K_o) and ``sigma``
are dimensionless because d_e is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from .errors import ConfigError, require_point, require_positive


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
    :func:`equivalent_ellipse`): half-sizes A / sqrt(2), B / sqrt(2) of the safety boundary."""
    A, B = ell.semi_axes
    return Rectangle(ell.center, A / math.sqrt(2.0), B / math.sqrt(2.0))


def circle_for(ell: Ellipse, source: str, form: str) -> Ellipse:
    """The equivalent circle that the circular-obstacle baseline of [11] uses for ``ell``.

    ``source="rectangle"``: the smallest circle containing the physical rectangle that ``ell``
    stands for (Figure 2's construction); ``source="ellipse"``: the smallest circle containing
    the safety ellipse itself (radius max(A, B)). ``form`` as in :func:`equivalent_circle`.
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
class ObstacleSet:
    """N obstacles as arrays of shape (N,), for vectorised fields (no loop over obstacles)."""

    cx: np.ndarray
    cy: np.ndarray
    a: np.ndarray
    b: np.ndarray
    R: np.ndarray
    K: np.ndarray
    sigma: np.ndarray

    @classmethod
    def of(cls, obstacles: Iterable[Ellipse]) -> "ObstacleSet":
        obs = list(obstacles)
        arr = lambda f: np.array([f(o) for o in obs], dtype=float)  # noqa: E731
        return cls(arr(lambda o: o.center[0]), arr(lambda o: o.center[1]), arr(lambda o: o.a),
                   arr(lambda o: o.b), arr(lambda o: o.R), arr(lambda o: o.K), arr(lambda o: o.sigma))

    def __post_init__(self) -> None:
        # derived constants used at every field evaluation
        object.__setattr__(self, "inv_a2", 1.0 / (self.a * self.a))
        object.__setattr__(self, "inv_b2", 1.0 / (self.b * self.b))
        object.__setattr__(self, "inv_sigma", 1.0 / self.sigma)

    def __len__(self) -> int:
        return int(self.cx.shape[0])


def measure_from_offsets(ex: np.ndarray, ey: np.ndarray, obs: ObstacleSet) -> np.ndarray:
    """Eq. (3): d_e,i = e_xOi^2 / a_i^2 + e_yOi^2 / b_i^2 (dimensionless; = R_o,i on the safety
    boundary), from the offsets e_xOi = x_o,i - x, e_yOi = y_o,i - y."""
    return ex * ex * obs.inv_a2 + ey * ey * obs.inv_b2


def elliptic_measure(x: np.ndarray | float, y: np.ndarray | float, obs: ObstacleSet) -> np.ndarray:
    """Eq. (3) at points: ``x``, ``y`` broadcast against the obstacle axis, scalars give shape
    (N,), arrays of shape (T,) give (T, N)."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    return measure_from_offsets(obs.cx - x, obs.cy - y, obs)


def _ellipse_distance_quadrant(y0: np.ndarray, y1: np.ndarray, e0: np.ndarray, e1: np.ndarray,
                               iterations: int = 80) -> np.ndarray:
    """Euclidean distance from points (y0, y1) >= 0 to the ellipse x0^2/e0^2 + x1^2/e1^2 = 1.

    Robust bisection on the Lagrange multiplier (D. Eberly, "Distance from a point to an
    ellipse"), vectorised; the ellipse is swapped so that e0 >= e1. The bisection runs on
    t = s + 1 rather than on Eberly's s: for points inside near the major axis the root is
    s ~ -1 + y1 / x1, and x1 = y1 / (s + 1) loses all relative precision when s + 1 is formed
    by cancellation (errors of ~1e-5 relative at the centre); t keeps it.
    """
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
    t0 = z1                                  # t = s + 1, s in [z1 - 1, s1]
    t1 = np.where(g < 0.0, 1.0, np.hypot(n0, z1))
    for _ in range(iterations):
        t = 0.5 * (t0 + t1)
        gs = (n0 / (t + rm)) ** 2 + (z1 / t) ** 2 - 1.0
        t0 = np.where(gs > 0.0, t, t0)
        t1 = np.where(gs > 0.0, t1, t)
    t = 0.5 * (t0 + t1)
    x0 = r0 * y0 / (t + rm)
    x1 = y1 / t
    return np.hypot(x0 - y0, x1 - y1)


def boundary_distance(x: np.ndarray | float, y: np.ndarray | float, obs: ObstacleSet) -> np.ndarray:
    """Signed Euclidean distance (m) from points to each obstacle's safety boundary d_e = R_o:
    positive outside, negative inside. Shapes as in :func:`elliptic_measure`."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    sr = np.sqrt(obs.R)
    e0 = np.broadcast_to(obs.a * sr, np.broadcast_shapes(x.shape, obs.a.shape))
    e1 = np.broadcast_to(obs.b * sr, e0.shape)
    u = np.abs(x - obs.cx)
    v = np.abs(y - obs.cy)
    dist = _ellipse_distance_quadrant(u, v, e0, e1)
    inside = (u / e0) ** 2 + (v / e1) ** 2 < 1.0
    return np.where(inside, -dist, dist)


def rectangle_distance(x: np.ndarray | float, y: np.ndarray | float, rect: Rectangle) -> np.ndarray:
    """Euclidean distance (m) from points to a physical rectangle; 0 on or inside it."""
    dx = np.maximum(np.abs(np.asarray(x, dtype=float) - rect.center[0]) - rect.half_width, 0.0)
    dy = np.maximum(np.abs(np.asarray(y, dtype=float) - rect.center[1]) - rect.half_height, 0.0)
    return np.hypot(dx, dy)


def check_outside(point: Sequence[float], obstacles: Sequence[Ellipse], key: str) -> None:
    """Raise :class:`ConfigError` when ``point`` lies in an obstacle's safety set d_e <= R_o."""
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
        px = o.center[0] + A * np.cos(th)
        py = o.center[1] + B * np.sin(th)
        inside = elliptic_measure(px, py, obs) <= obs.R
        for j in range(len(obstacles)):
            if j != i and inside[:, j].any():
                pairs.add((min(i, j), max(i, j)))
    return sorted(pairs)
