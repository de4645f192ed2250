"""Tests of blfmpc.geometry.obstacles: the elliptic measure (Eq. 3), the equivalent ellipse and circle
of a rectangle (Section 3.1, Figure 2), signed boundary distances and overlap detection."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper import OBSTACLE, paper_ellipse
from scipy.optimize import minimize_scalar

from blfmpc.errors import ConfigError
from blfmpc.geometry.obstacles import (
    EllipseModel,
    ObstacleSet,
    Rectangle,
    boundary_distance,
    check_outside,
    circle_for,
    distance_and_gradient,
    elliptic_measure,
    equivalent_circle,
    equivalent_ellipse,
    measure_gradient,
    overlapping_pairs,
    rectangle_distance,
    rectangle_of,
)

rects = st.builds(Rectangle,
                  center=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
                  half_width=st.floats(0.05, 5.0),
                  half_height=st.floats(0.05, 5.0))
levels = st.floats(0.3, 3.0)


def _corners(rect: Rectangle):
    cx, cy = rect.center
    w, h = rect.half_width, rect.half_height
    return np.array([cx + w, cx - w, cx + w, cx - w]), np.array([cy + h, cy + h, cy - h, cy - h])


def test_elliptic_measure_hand_values():
    obs = ObstacleSet.of([paper_ellipse((3.0, 3.0), 2.0, 1.0), paper_ellipse((0.0, 1.0), 1.0, 3.0)])
    de = elliptic_measure(1.0, 2.0, obs)
    np.testing.assert_allclose(de, [4.0 / 4.0 + 1.0 / 1.0, 1.0 / 1.0 + 1.0 / 9.0], rtol=1e-15)
    xs = np.array([1.0, 3.0, 5.0])
    assert elliptic_measure(xs, xs, obs).shape == (3, 2)


@settings(deadline=None, max_examples=60)
@given(rect=rects, R=levels)
def test_equivalent_ellipse_passes_through_corners(rect, R):
    ell = equivalent_ellipse(rect, R=R, K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'])
    xs, ys = _corners(rect)
    de = elliptic_measure(xs, ys, ObstacleSet.of([ell]))[:, 0]
    np.testing.assert_allclose(de, R, rtol=1e-12)
    A, B = ell.semi_axes
    np.testing.assert_allclose([A, B], [math.sqrt(2) * rect.half_width, math.sqrt(2) * rect.half_height],
                               rtol=1e-12)
    # and contains the whole rectangle: edges sampled densely are inside the safety set
    t = np.linspace(-1.0, 1.0, 101)
    cx, cy = rect.center
    ex = np.concatenate([cx + rect.half_width * t, cx + rect.half_width * t,
                         np.full_like(t, cx - rect.half_width), np.full_like(t, cx + rect.half_width)])
    ey = np.concatenate([np.full_like(t, cy - rect.half_height), np.full_like(t, cy + rect.half_height),
                         cy + rect.half_height * t, cy + rect.half_height * t])
    assert np.all(elliptic_measure(ex, ey, ObstacleSet.of([ell]))[:, 0] <= R * (1 + 1e-12))


@pytest.mark.parametrize("w, h", [(1.0, 1.0), (2.0, 0.5), (0.3, 4.0)])
@pytest.mark.parametrize("theta", [0.2, 0.5, 0.7, 0.75, 0.82, 1.0, 1.3])
def test_equivalent_ellipse_has_least_area_among_ellipses_through_corner(w, h, theta):
    """Every axis-aligned ellipse through (w, h) is A = w / cos(theta), B = h / sin(theta);
    the equivalent ellipse (theta = pi/4) must have a strictly smaller area than the others."""
    ell = equivalent_ellipse(Rectangle((0.0, 0.0), w, h), R=OBSTACLE['R_o'], K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'])
    A, B = ell.semi_axes
    A2, B2 = w / math.cos(theta), h / math.sin(theta)
    assert (w / A2) ** 2 + (h / B2) ** 2 == pytest.approx(1.0, rel=1e-12)  # through the corner
    assert math.pi * A * B < math.pi * A2 * B2


@settings(deadline=None, max_examples=60)
@given(rect=rects, R=levels)
def test_equivalent_circle_radius_is_half_diagonal_both_forms(rect, R):
    r = math.hypot(rect.half_width, rect.half_height)
    scaled = equivalent_circle(rect, R=R, K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'], form="scaled")
    classic = equivalent_circle(rect, R=R, K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'], form="classic")
    for c in (scaled, classic):
        assert c.is_circle
        np.testing.assert_allclose(c.semi_axes, [r, r], rtol=1e-12)
        assert c.center == rect.center
    assert scaled.R == R
    assert (classic.a, classic.b) == (1.0, 1.0) and classic.R == pytest.approx(r * r, rel=1e-14)
    # same boundary: points on the circle of radius r are at level R_o of both measures
    th = np.linspace(0.0, 2 * np.pi, 17)
    px = rect.center[0] + r * np.cos(th)
    py = rect.center[1] + r * np.sin(th)
    de_s = elliptic_measure(px, py, ObstacleSet.of([scaled]))[:, 0]
    de_c = elliptic_measure(px, py, ObstacleSet.of([classic]))[:, 0]
    np.testing.assert_allclose(de_s, scaled.R, rtol=1e-9)
    np.testing.assert_allclose(de_c, classic.R, rtol=1e-9)
    # the corners are on that circle
    xs, ys = _corners(rect)
    np.testing.assert_allclose(elliptic_measure(xs, ys, ObstacleSet.of([classic]))[:, 0], classic.R, rtol=1e-12)


def test_equivalent_circle_rejects_unknown_form():
    with pytest.raises(ConfigError, match=r"^form = "):
        equivalent_circle(Rectangle((0, 0), 1, 1), R=1.0, K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'], form="round")


@settings(deadline=None, max_examples=60)
@given(rect=rects, R=levels)
def test_rectangle_of_inverts_equivalent_ellipse(rect, R):
    back = rectangle_of(equivalent_ellipse(rect, R=R, K=50.0, sigma=0.4))
    assert back.center == rect.center
    assert back.half_width == pytest.approx(rect.half_width, rel=1e-12)
    assert back.half_height == pytest.approx(rect.half_height, rel=1e-12)


def test_circle_for_sources():
    ell = equivalent_ellipse(Rectangle((1.0, 2.0), 2.0, 1.0), R=OBSTACLE['R_o'], K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'])
    c_rect = circle_for(ell, source="rectangle", form="scaled")
    assert c_rect.semi_axes[0] == pytest.approx(math.hypot(2.0, 1.0), rel=1e-12)
    c_ell = circle_for(ell, source="ellipse", form="scaled")
    assert c_ell.semi_axes[0] == pytest.approx(max(ell.semi_axes), rel=1e-12)
    circ = paper_ellipse((0, 0), 1.5, 1.5)
    assert circle_for(circ, source="rectangle", form="scaled") is circ
    with pytest.raises(ConfigError, match=r"^source = "):
        circle_for(ell, source="hull", form="scaled")


def _brute_distance(px, py, cx, cy, A, B, n=20000):
    """Distance from (px, py) to the ellipse boundary by dense sampling of the angle parameter,
    refined by a bounded scalar minimisation around the best few samples."""
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    d2 = (cx + A * np.cos(th) - px) ** 2 + (cy + B * np.sin(th) - py) ** 2
    best = math.sqrt(d2.min())
    step = 2 * np.pi / n
    for i in np.argsort(d2)[:8]:
        f = lambda t: math.hypot(cx + A * math.cos(t) - px, cy + B * math.sin(t) - py)
        r = minimize_scalar(f, bounds=(th[i] - step, th[i] + step), method="bounded",
                            options={"xatol": 1e-13})
        best = min(best, r.fun)
    return best


@settings(deadline=None, max_examples=80)
@given(cx=st.floats(-3, 3), cy=st.floats(-3, 3), a=st.floats(0.2, 4.0), b=st.floats(0.2, 4.0),
       R=st.floats(0.5, 2.0), u=st.floats(-2.5, 2.5), w=st.floats(-2.5, 2.5))
def test_boundary_distance_against_dense_sampling(cx, cy, a, b, R, u, w):
    ell = paper_ellipse((cx, cy), a, b, R=R)
    A, B = ell.semi_axes
    px, py = cx + u * A, cy + w * B  # points inside and outside, scaled to the ellipse
    got = float(boundary_distance(px, py, ObstacleSet.of([ell]))[0])
    ref = _brute_distance(px, py, cx, cy, A, B)
    if ref > 1e-12 * (A + B):  # off the boundary (on it the sign is a rounding matter)
        assert (got < 0.0) == ((u * u + w * w) < 1.0)
    assert abs(got) == pytest.approx(ref, rel=1e-7, abs=1e-8 * (A + B))


def test_boundary_distance_hand_values_and_shapes():
    ell = paper_ellipse((1.0, -1.0), 2.0, 1.0, R=4.0)  # safety ellipse semi-axes 4, 2
    obs = ObstacleSet.of([ell, paper_ellipse((10.0, 10.0), 1.0, 1.0)])
    d = boundary_distance(1.0, -1.0, obs)                    # centre: -(minor semi-axis)
    assert d[0] == pytest.approx(-2.0, rel=1e-10)
    d = boundary_distance(np.array([8.0, 1.0]), np.array([-1.0, 3.0]), obs)
    assert d.shape == (2, 2)
    np.testing.assert_allclose(d[:, 0], [3.0, 2.0], rtol=1e-10)      # on the axes
    assert d[0, 1] == pytest.approx(math.hypot(2.0, 11.0) - 1.0, rel=1e-10)  # circle of radius 1


# -- distance_and_gradient: the fast signed distance of many points and its gradient -----------
def _model(row):
    """A model as drawn: (cx, cy, a, b, theta, R) -> an axis-aligned Ellipse at theta = 0, else a
    rotated EllipseModel."""
    cx, cy, a, b, th, R = row
    if th == 0.0:
        return paper_ellipse((cx, cy), a, b, R=R)
    return EllipseModel.from_axes((cx, cy), a, b, th, R=R, K=1.0, sigma=1.0)


def _model_set(rows):
    return ObstacleSet.of([_model(row) for row in rows])


model_rows = st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.05, 5.0), st.floats(0.05, 5.0),
                                st.one_of(st.just(0.0), st.floats(-3.2, 3.2)), st.floats(0.1, 3.0)),
                      min_size=1, max_size=4)
# points as multiples of a model's axes (centre, inside, near the boundary, far outside)
point_rows = st.lists(st.tuples(st.floats(-12, 12), st.floats(-12, 12)), min_size=1, max_size=30)


@settings(deadline=None, max_examples=150)
@given(models=model_rows, pts=point_rows)
def test_distance_and_gradient_is_boundary_distance_and_its_nearest_point(models, pts):
    """Over generated models (axis ratios to 100, rotated or not) and points from the centre to
    12 axes away: the distance is `boundary_distance`'s, and p - d * grad is a point of the
    safety boundary d_e = R_o (Eq. 3) whose normal grad d_e is grad (so |grad| = 1, and d is the
    distance to that point)."""
    obs = _model_set(models)
    scale = np.max(np.maximum(obs.a, obs.b) * np.sqrt(obs.R))
    x = np.array([p[0] for p in pts]) * scale
    y = np.array([p[1] for p in pts]) * scale
    x[0], y[0] = obs.cx[0], obs.cy[0]                      # a centre: the distance's worst case
    d, g = distance_and_gradient(x, y, obs)
    assert d.shape == (len(pts), len(models)) and g.shape == (len(pts), len(models), 2)
    ref = boundary_distance(x, y, obs)
    size = np.maximum(obs.a, obs.b) * np.sqrt(obs.R) + np.hypot(x[:, None] - obs.cx, y[:, None] - obs.cy)
    np.testing.assert_array_less(np.abs(d - ref), 1e-10 * size)
    np.testing.assert_allclose(np.hypot(g[..., 0], g[..., 1]), 1.0, rtol=1e-12)
    qx, qy = x[:, None] - d * g[..., 0], y[:, None] - d * g[..., 1]
    for j in range(len(models)):
        one = _model_set([models[j]])
        de = elliptic_measure(qx[:, j], qy[:, j], one)[:, 0]
        np.testing.assert_allclose(de, obs.R[j], rtol=1e-9)
        n = measure_gradient(qx[:, j], qy[:, j], one)[:, 0]
        n = n / np.hypot(n[:, 0], n[:, 1])[:, None]
        np.testing.assert_allclose(g[:, j], n, atol=1e-7)
    # scalars: one point gives (N,) and (N, 2)
    d1, g1 = distance_and_gradient(float(x[-1]), float(y[-1]), obs)
    assert d1.shape == (len(models),) and g1.shape == (len(models), 2)
    np.testing.assert_allclose(d1, d[-1], rtol=0, atol=1e-12 * float(np.max(size)))


@settings(deadline=None, max_examples=150)
@given(model=model_rows.map(lambda rows: rows[0]), u=st.floats(-6, 6), w=st.floats(-6, 6))
def test_distance_gradient_against_finite_differences(model, u, w):
    """grad d by central differences of the distance, away from where d is not differentiable
    (inside, the segment of the major axis between the centres of curvature) and from the
    boundary (where the sign of a rounding-sized d flips)."""
    cx, cy, a, b, th, R = model
    obs = _model_set([model])
    A, B = a * math.sqrt(R), b * math.sqrt(R)
    inside = u * u + w * w < 1.0
    minor = w if A >= B else u                                   # the offset across the major axis
    assume(not inside or abs(minor) > 0.05)
    px = cx + math.cos(th) * u * A - math.sin(th) * w * B
    py = cy + math.sin(th) * u * A + math.cos(th) * w * B
    d, g = distance_and_gradient(px, py, obs)
    h = 1e-6 * min(A, B)
    assume(abs(d[0]) > 10 * h)
    dist = lambda x, y: float(distance_and_gradient(x, y, obs)[0][0])  # noqa: E731
    fd = np.array([(dist(px + h, py) - dist(px - h, py)) / (2 * h), (dist(px, py + h) - dist(px, py - h)) / (2 * h)])
    np.testing.assert_allclose(g[0], fd, atol=1e-5 * max(1.0, max(A, B) / min(A, B)))


def test_distance_and_gradient_hand_values():
    ell = paper_ellipse((1.0, -1.0), 2.0, 1.0, R=4.0)  # safety ellipse semi-axes 4, 2
    obs = ObstacleSet.of([ell, paper_ellipse((10.0, 10.0), 1.0, 1.0)])
    d, g = distance_and_gradient(np.array([8.0, 1.0, 1.0]), np.array([-1.0, 3.0, -1.0]), obs)
    np.testing.assert_allclose(d[:, 0], [3.0, 2.0, -2.0], rtol=1e-12)   # on the axes; the centre
    np.testing.assert_allclose(g[:2, 0], [[1.0, 0.0], [0.0, 1.0]], atol=1e-10)  # points on an axis are
    # moved off it by 1e-12 of the axes (`_quadrant_problem`)
    assert abs(g[2, 0, 1]) == pytest.approx(1.0)                      # centre: towards a minor vertex
    assert d[0, 1] == pytest.approx(math.hypot(2.0, 11.0) - 1.0, rel=1e-12)   # circle of radius 1
    np.testing.assert_allclose(g[0, 1], np.array([-2.0, -11.0]) / math.hypot(2.0, 11.0), rtol=1e-12)


def test_rectangle_distance():
    rect = Rectangle((0.0, 0.0), 2.0, 1.0)
    np.testing.assert_allclose(rectangle_distance(np.array([0.0, 3.0, 5.0, 1.0]),
                                                  np.array([0.0, 0.0, 5.0, 1.0]), rect),
                               [0.0, 1.0, 5.0, 0.0])


def test_overlapping_pairs_finds_intersections_and_containment():
    big = paper_ellipse((0.0, 0.0), 3.0, 2.0)
    inner = paper_ellipse((0.5, 0.2), 0.5, 0.4)             # entirely inside `big`
    crossing = paper_ellipse((3.5, 0.0), 1.0, 1.0)           # crosses big's boundary at x = 3
    far = paper_ellipse((20.0, 20.0), 1.0, 1.0)
    assert overlapping_pairs([big, inner]) == [(0, 1)]
    assert overlapping_pairs([inner, big]) == [(0, 1)]
    assert overlapping_pairs([big, crossing]) == [(0, 1)]
    assert overlapping_pairs([far, big, inner, crossing]) == [(1, 2), (1, 3)]


def test_overlapping_pairs_none_for_separated():
    # Table 5's four obstacles are pairwise separated; two ellipses 0.05 m apart too
    t5 = [paper_ellipse((8, 2), 2, 3, K=100), paper_ellipse((3, 3), 2, 1), paper_ellipse((6, 7), 1, 2, sigma=0.36),
          paper_ellipse((10, 6), 3, 2, K=50, sigma=0.49)]
    assert overlapping_pairs(t5[1:3]) == []
    near = [paper_ellipse((0.0, 0.0), 2.0, 1.0), paper_ellipse((4.05, 0.0), 2.0, 1.0)]
    assert overlapping_pairs(near) == []
    assert overlapping_pairs([paper_ellipse((0.0, 0.0), 2.0, 1.0)]) == []
    assert overlapping_pairs([]) == []
    # and the same pair pushed together overlaps
    assert overlapping_pairs([paper_ellipse((0.0, 0.0), 2.0, 1.0), paper_ellipse((3.9, 0.0), 2.0, 1.0)]) == [(0, 1)]


def test_table5_overlaps_as_given():
    """Table 5 as extracted: obstacles 1 (8,2) a=2 b=3 and 4 (10,6) a=3 b=2 do intersect
    (the point (9.2, 4.2) is inside both); the others are separated."""
    t5 = [paper_ellipse((8, 2), 2, 3, K=100), paper_ellipse((3, 3), 2, 1), paper_ellipse((6, 7), 1, 2, sigma=0.36),
          paper_ellipse((10, 6), 3, 2, K=50, sigma=0.49)]
    de = elliptic_measure(9.2, 4.2, ObstacleSet.of(t5))
    assert de[0] < 1 and de[3] < 1
    assert overlapping_pairs(t5) == [(0, 3)]


def test_check_outside():
    obs = [paper_ellipse((3.0, 3.0), 2.0, 1.0)]
    check_outside((0.0, 0.0), obs, "start")            # outside: no error
    check_outside((0.0, 0.0), [], "start")
    with pytest.raises(ConfigError, match=r"^start = .*obstacle 0") as info:
        check_outside((3.5, 3.2), obs, "start")
    assert info.value.key == "start"
    with pytest.raises(ConfigError, match=r"^start = "):  # on the boundary counts as inside
        check_outside((5.0, 3.0), obs, "start")


@pytest.mark.parametrize("kwargs, key", [
    ({"a": 0.0}, "a"), ({"a": -1.0}, "a"), ({"b": 0.0}, "b"), ({"b": float("nan")}, "b"),
    ({"R": 0.0}, "R"), ({"K": 0.0}, "K"), ({"K": -80.0}, "K"), ({"sigma": 0.0}, "sigma"),
    ({"sigma": float("inf")}, "sigma"), ({"center": (1.0,)}, "center"),
    ({"center": (float("nan"), 0.0)}, r"center\[0\]"),
])
def test_ellipse_rejects(kwargs, key):
    base = {"center": (3.0, 3.0), "a": 2.0, "b": 1.0}
    base.update(kwargs)
    with pytest.raises(ConfigError, match=rf"^{key} = "):
        paper_ellipse(**base)


@pytest.mark.parametrize("kwargs, key", [({"half_width": 0.0}, "half_width"), ({"half_height": -1.0}, "half_height")])
def test_rectangle_rejects(kwargs, key):
    base = {"center": (0.0, 0.0), "half_width": 1.0, "half_height": 1.0}
    base.update(kwargs)
    with pytest.raises(ConfigError, match=rf"^{key} = "):
        Rectangle(**base)


@pytest.mark.parametrize("theta", [0.0, 5e-324])
def test_a_model_with_its_longer_axis_along_y_and_a_diagonal_shape_matrix_is_measured_in_its_frame(theta):
    """EllipseModel.from_axes with a = 2 < b = 3 at theta ~ 0 is stored with a = 3, b = 2,
    theta = pi/2 and a diagonal shape matrix (axis_aligned): the semi-axes lie along y and x, so
    the boundary is 2 m from the centre along x and 3 m along y; `boundary_distance` and
    `distance_and_gradient` turn into that frame (they had taken a along x: 1 m at (4, 0))."""
    m = EllipseModel.from_axes((0.0, 0.0), 2.0, 3.0, theta, R=1.0, K=1.0, sigma=1.0)
    obs = ObstacleSet.of([m])
    assert obs.axis_aligned and obs.a[0] == 3.0
    pts_x, pts_y = np.array([4.0, 0.0, 0.0, -5.0]), np.array([0.0, 4.0, 0.0, 0.0])
    want = np.array([2.0, 1.0, -2.0, 3.0])   # by hand: x semi-axis 2, y semi-axis 3; the centre is 2 m inside
    np.testing.assert_allclose(boundary_distance(pts_x, pts_y, obs)[:, 0], want, atol=1e-9)
    d, g = distance_and_gradient(pts_x, pts_y, obs)
    np.testing.assert_allclose(d[:, 0], want, atol=1e-9)
    np.testing.assert_allclose(g[[0, 1, 3], 0], [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]], atol=1e-9)
