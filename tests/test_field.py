"""Tests of blfmpc.guidance.field: the potential V of Eq. (4), the guidance vector of Eq. (11) and its
Jacobian, and the desired-heading rate of Eqs. (12)-(13)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper import paper_ellipse, paper_field

from blfmpc.errors import ConfigError
from blfmpc.guidance.field import (
    evaluate,
    guidance,
    guidance_heading,
    heading_rate,
    potential,
)
from blfmpc.geometry.obstacles import Ellipse, ObstacleSet, elliptic_measure

READINGS = ("exact", "printed")

coord = st.floats(-6.0, 6.0, allow_nan=False)
ellipses = st.builds(
    Ellipse,
    center=st.tuples(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0)),
    a=st.floats(0.4, 3.0),
    b=st.floats(0.4, 3.0),
    R=st.floats(0.5, 2.0),
    K=st.floats(1.0, 150.0),
    sigma=st.floats(0.1, 1.0),
)
obstacle_lists = st.lists(ellipses, min_size=1, max_size=4)
points = st.tuples(coord, coord)
targets = st.tuples(coord, coord)
r_os = st.floats(0.2, 3.0)


def _not_deep(x, y, obs: ObstacleSet) -> bool:
    """Keep points where every exp(-(d_e - R)/sigma) <= e^3 (no astronomically large terms)."""
    de = elliptic_measure(x, y, obs)
    return bool(np.all(de - obs.R > -3.0 * obs.sigma))


def _attractive(x, y, target, r_o):
    g = np.array([r_o * (target[0] - x), r_o * (target[1] - y)])
    return g, np.array([[-r_o, 0.0], [0.0, -r_o]])


def _scales(x, y, target, ells, params):
    """Magnitude scales for g and J: the sum of the absolute values of every term
    (attractive part plus each obstacle's repulsive part, computed one obstacle at a time)."""
    ga, Ja = _attractive(x, y, target, params.r_o)
    sg = np.abs(ga).sum()
    sJ = np.abs(Ja).sum()
    for e in ells:
        g1, J1 = guidance(x, y, target, ObstacleSet.of([e]), params)
        sg += np.abs(g1 - ga).sum()
        sJ += np.abs(J1 - Ja).sum()
    return sg, sJ


H_FD = 1e-6  # central-difference step (m); truncation ~ h^2, round-off ~ 1e-16 / h, both << tolerances


@settings(deadline=None, max_examples=60)
@given(ells=obstacle_lists, p=points, target=targets, r_o=r_os)
def test_exact_guidance_is_minus_gradient_of_potential(ells, p, target, r_o):
    obs = ObstacleSet.of(ells)
    x, y = p
    assume(_not_deep(x, y, obs))
    params = paper_field(r_o=r_o, reading="exact")
    g, _ = guidance(x, y, target, obs, params)
    h = H_FD
    dVdx = (potential(x + h, y, target, obs, params) - potential(x - h, y, target, obs, params)) / (2 * h)
    dVdy = (potential(x, y + h, target, obs, params) - potential(x, y - h, target, obs, params)) / (2 * h)
    sg, _ = _scales(x, y, target, ells, params)
    np.testing.assert_allclose(g, -np.array([dVdx, dVdy]), rtol=1e-6, atol=1e-6 * (1.0 + sg))


@pytest.mark.parametrize("reading", READINGS)
@settings(deadline=None, max_examples=60)
@given(ells=obstacle_lists, p=points, target=targets, r_o=r_os)
def test_jacobian_matches_finite_differences(reading, ells, p, target, r_o):
    obs = ObstacleSet.of(ells)
    x, y = p
    assume(_not_deep(x, y, obs))
    params = paper_field(r_o=r_o, reading=reading)
    _, J = guidance(x, y, target, obs, params)
    h = H_FD
    gxp, _ = guidance(x + h, y, target, obs, params)
    gxm, _ = guidance(x - h, y, target, obs, params)
    gyp, _ = guidance(x, y + h, target, obs, params)
    gym, _ = guidance(x, y - h, target, obs, params)
    J_fd = np.column_stack([(gxp - gxm) / (2 * h), (gyp - gym) / (2 * h)])
    _, sJ = _scales(x, y, target, ells, params)
    np.testing.assert_allclose(J, J_fd, rtol=1e-5, atol=1e-6 * (1.0 + sJ))


def test_exact_guidance_on_a_hand_computed_point():
    # Table 4 obstacle, point on the x semi-axis at d_e = 1.21: E = exp(-0.21 / 0.25)
    obs = ObstacleSet.of([paper_ellipse((3.0, 3.0), 2.0, 1.0, R=1.0, K=80.0, sigma=0.25)])
    x, y, target = 3.0 - 2.2, 3.0, (5.0, 6.0)
    E = math.exp(-0.21 / 0.25)
    g, _ = guidance(x, y, target, obs, paper_field(r_o=1.0, reading="exact"))
    gx = (5.0 - x) - 80.0 * 2.2 * E / (4.0 * 0.25)
    gy = 6.0 - y
    np.testing.assert_allclose(g, [gx, gy], rtol=1e-13)
    g_pr, _ = guidance(x, y, target, obs, paper_field(r_o=1.0, reading="printed"))
    np.testing.assert_allclose(g_pr, [(5.0 - x) - 80.0 * 2.2 * E / 0.25, gy], rtol=1e-13)


@settings(deadline=None, max_examples=60)
@given(ells=obstacle_lists, p=points, target=targets, r_o=r_os)
def test_printed_reading_scales_repulsion_by_squared_semi_axes(ells, p, target, r_o):
    """printed repulsive x part = a^2 * exact, y part = b^2 * exact, obstacle by obstacle."""
    x, y = p
    assume(_not_deep(x, y, ObstacleSet.of(ells)))
    ga, _ = _attractive(x, y, target, r_o)
    for e in ells:
        obs = ObstacleSet.of([e])
        g_ex, _ = guidance(x, y, target, obs, paper_field(r_o=r_o, reading="exact"))
        g_pr, _ = guidance(x, y, target, obs, paper_field(r_o=r_o, reading="printed"))
        rep_ex, rep_pr = g_ex - ga, g_pr - ga
        scale = 1e-12 * (1.0 + np.abs(ga).sum() + e.a**2 * abs(rep_ex[0]) + e.b**2 * abs(rep_ex[1]))
        np.testing.assert_allclose(rep_pr, [e.a**2 * rep_ex[0], e.b**2 * rep_ex[1]], rtol=1e-10, atol=scale)


def test_printed_differs_from_exact_when_a_is_not_one():
    obs = ObstacleSet.of([paper_ellipse((3.0, 3.0), 2.0, 1.0, R=1.0, K=80.0, sigma=0.25)])
    for (x, y) in [(0.8, 3.0), (3.5, 1.8), (5.0, 3.6)]:
        g_ex, J_ex = guidance(x, y, (5.0, 6.0), obs, paper_field(reading="exact"))
        g_pr, J_pr = guidance(x, y, (5.0, 6.0), obs, paper_field(reading="printed"))
        assert abs(g_pr[0] - g_ex[0]) > 1e-3 * (1.0 + abs(g_ex[0]))
        assert not np.allclose(J_pr, J_ex, rtol=1e-3)
        V_dir_ex = guidance_heading(g_ex)[1]
        V_dir_pr = guidance_heading(g_pr)[1]
        assert abs(V_dir_ex - V_dir_pr) > 1e-3


@settings(deadline=None, max_examples=40)
@given(centers=st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)), min_size=1, max_size=4),
       p=points, target=targets, K=st.floats(1.0, 150.0), sigma=st.floats(0.1, 1.0), R=st.floats(0.5, 2.0))
def test_printed_equals_exact_for_unit_circles(centers, p, target, K, sigma, R):
    ells = [paper_ellipse(c, 1.0, 1.0, R=R, K=K, sigma=sigma) for c in centers]
    obs = ObstacleSet.of(ells)
    g_ex, J_ex = guidance(p[0], p[1], target, obs, paper_field(reading="exact"))
    g_pr, J_pr = guidance(p[0], p[1], target, obs, paper_field(reading="printed"))
    np.testing.assert_allclose(g_pr, g_ex, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(J_pr, J_ex, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("reading", READINGS)
@settings(deadline=None, max_examples=60)
@given(ells=obstacle_lists, p=points, target=targets, r_o=r_os,
       v=st.floats(0.05, 1.0), psi=st.floats(-math.pi, math.pi))
def test_heading_rate_is_time_derivative_of_psi_G(reading, ells, p, target, r_o, v, psi):
    obs = ObstacleSet.of(ells)
    x, y = p
    assume(_not_deep(x, y, obs))
    params = paper_field(r_o=r_o, reading=reading)
    g, J = guidance(x, y, target, obs, params)
    sg, sJ = _scales(x, y, target, ells, params)
    d_G = math.hypot(g[0], g[1])
    assume(d_G > 1e-2 * (1.0 + sg))  # psi_G is ill-conditioned where the guidance vanishes
    rate = heading_rate(g, J, v, psi)
    c, s = math.cos(psi), math.sin(psi)

    def central(dt):
        gp, _ = guidance(x + dt * v * c, y + dt * v * s, target, obs, params)
        gm, _ = guidance(x - dt * v * c, y - dt * v * s, target, obs, params)
        return math.remainder(guidance_heading(gp)[1] - guidance_heading(gm)[1], 2 * math.pi) / (2 * dt)
    # Richardson's extrapolation of two central differences cancels their dt^2 term, which near a
    # model's centre (psi_G turning at 5e4 rad/s, a large third derivative) exceeded 1e-5 relative
    rate_fd = (4.0 * central(5e-8) - central(1e-7)) / 3.0
    # |rate| <= v |J| / d_G, which sets the absolute scale of the error
    np.testing.assert_allclose(rate, rate_fd, rtol=1e-5, atol=1e-6 * (1.0 + v * sJ / d_G))


def test_heading_rate_zero_when_guidance_vanishes():
    assert heading_rate(np.zeros(2), np.eye(2), 0.5, 0.3) == 0.0


def test_heading_rate_straight_line_no_obstacles():
    # moving straight toward the target with no obstacle: psi_G is constant
    obs = ObstacleSet.of([])
    g, J = guidance(0.0, 0.0, (3.0, 4.0), obs, paper_field())
    psi = math.atan2(4.0, 3.0)
    assert abs(heading_rate(g, J, 0.5, psi)) < 1e-15
    # moving perpendicular: psidot_G = v / d
    rate = heading_rate(g, J, 0.5, psi + math.pi / 2)
    assert rate == pytest.approx(-0.5 / 5.0, rel=1e-12)


@pytest.mark.parametrize("reading", READINGS)
@settings(deadline=None, max_examples=60)
@given(ells=st.lists(ellipses, min_size=2, max_size=4), p=points, target=targets, r_o=r_os)
def test_vectorised_guidance_is_sum_of_single_obstacles(reading, ells, p, target, r_o):
    x, y = p
    params = paper_field(r_o=r_o, reading=reading)
    g, J = guidance(x, y, target, ObstacleSet.of(ells), params)
    ga, Ja = _attractive(x, y, target, r_o)
    g_sum, J_sum = ga.copy(), Ja.copy()
    for e in ells:
        g1, J1 = guidance(x, y, target, ObstacleSet.of([e]), params)
        g_sum += g1 - ga
        J_sum += J1 - Ja
    sg, sJ = _scales(x, y, target, ells, params)
    np.testing.assert_allclose(g, g_sum, rtol=1e-12, atol=1e-12 * (1.0 + sg))
    np.testing.assert_allclose(J, J_sum, rtol=1e-12, atol=1e-12 * (1.0 + sJ))
    # and the potential is the attractive part plus the sum of the Gaussian bumps
    V = potential(x, y, target, ObstacleSet.of(ells), params)
    V0 = potential(x, y, target, ObstacleSet.of([]), params)
    bumps = sum(potential(x, y, target, ObstacleSet.of([e]), params) - V0 for e in ells)
    assert V == pytest.approx(V0 + bumps, rel=1e-12, abs=1e-12)


def test_potential_vectorised_over_points():
    ells = [paper_ellipse((3.0, 3.0), 2.0, 1.0), paper_ellipse((6.0, 7.0), 1.0, 2.0, sigma=0.36)]
    obs = ObstacleSet.of(ells)
    xs = np.linspace(-1.0, 8.0, 7)
    ys = np.linspace(0.5, 9.0, 7)
    params = paper_field()
    V = potential(xs, ys, (9.0, 10.0), obs, params)
    assert V.shape == xs.shape
    for xi, yi, Vi in zip(xs, ys, V):
        de = [((e.center[0] - xi) / e.a) ** 2 + ((e.center[1] - yi) / e.b) ** 2 for e in ells]
        hand = 0.5 * params.r_o * ((9 - xi) ** 2 + (10 - yi) ** 2) + sum(
            0.5 * e.K * math.exp(-(d - e.R) / e.sigma) for e, d in zip(ells, de))
        assert Vi == pytest.approx(hand, rel=1e-13)


@settings(deadline=None, max_examples=40)
@given(ells=st.lists(ellipses, min_size=0, max_size=4), p=points, target=targets, r_o=r_os)
def test_evaluate_V_and_d_e_match_eqs_3_and_4_written_out(ells, p, target, r_o):
    """evaluate()'s V and d_e against Eqs. (3)-(4) written out here term by term (its g and J
    are checked against finite differences of V above, through guidance(), which calls it)."""
    x, y = p
    fs = evaluate(x, y, target, ObstacleSet.of(ells), paper_field(r_o=r_o, reading="exact"))
    de = [((e.center[0] - x) / e.a) ** 2 + ((e.center[1] - y) / e.b) ** 2 for e in ells]
    V = 0.5 * r_o * ((target[0] - x) ** 2 + (target[1] - y) ** 2) + sum(
        0.5 * e.K * math.exp(-(d - e.R) / e.sigma) for e, d in zip(ells, de))
    assert fs.d_e.shape == (len(ells),)
    np.testing.assert_allclose(fs.d_e, de, rtol=1e-12, atol=1e-300)
    assert fs.V == pytest.approx(V, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("g, d_G, psi_G", [((1.0, 1.0), math.sqrt(2.0), math.pi / 4), ((-2.0, 0.0), 2.0, math.pi),
                                           ((0.0, -3.0), 3.0, -math.pi / 2), ((3.0, 4.0), 5.0, 0.9272952180016122)])
def test_guidance_heading_hand_values(g, d_G, psi_G):
    """d_G and psi_G of hand-picked vectors (0.927... = acos(3/5))."""
    got = guidance_heading(np.array(g))
    assert got == pytest.approx((d_G, psi_G), rel=1e-15, abs=1e-15)


@pytest.mark.parametrize("kwargs, key", [({"r_o": 0.0}, "r_o"), ({"r_o": -1.0}, "r_o"),
                                         ({"reading": "typeset"}, "reading")])
def test_field_params_rejects(kwargs, key):
    with pytest.raises(ConfigError, match=rf"^{key} = "):
        paper_field(**kwargs)


def test_equilibrium_near_target_is_where_the_field_vanishes():
    """Without obstacles the rest point is P_T itself; with one, Newton from P_T lands on a
    stable zero of the guidance vector that the repulsion has pushed away from P_T."""
    from blfmpc.guidance.field import equilibrium_near

    none = ObstacleSet.of([])
    assert equilibrium_near(5.0, 6.0, (5.0, 6.0), none, paper_field()) == (5.0, 6.0, True, True)
    obs = ObstacleSet.of([paper_ellipse((5.0, 4.8), 2.0, 1.0)])  # safety ellipse reaches y = 5.8
    x, y, stable, ok = equilibrium_near(5.0, 6.0, (5.0, 6.0), obs, paper_field())
    assert ok and stable
    g, _ = guidance(x, y, (5.0, 6.0), obs, paper_field())
    assert np.hypot(*g) < 1e-9
    assert y > 6.0 and abs(x - 5.0) < 1e-9   # pushed straight away from the obstacle below


# -- the two point paths: plain floats for few obstacles (_point_scalar) and numpy arrays
# (_point_vectorised); evaluate_point picks by N, so each is held to the other and to
# finite differences here over the same inputs (axis-aligned and rotated models).
from blfmpc.guidance.field import _compiled, _point_scalar, _point_vectorised  # noqa: E402
from blfmpc.geometry.obstacles import EllipseModel  # noqa: E402

# the loop paths: interpreted (N <= SMALL_N) and, with numba installed, compiled (N > SMALL_N)
PATHS = (_point_scalar,) + (
    (lambda x, y, target, obs, params: _point_scalar(x, y, target, obs, params, _compiled()),)
    if _compiled() is not None else ())


@st.composite
def _rotated(draw):
    a = draw(st.floats(0.5, 3.0))
    b = draw(st.floats(0.5, 3.0))
    th = draw(st.floats(-math.pi, math.pi))
    c, s = math.cos(th), math.sin(th)
    A = ((c * c / a**2 + s * s / b**2, c * s * (1 / a**2 - 1 / b**2)),
         (c * s * (1 / a**2 - 1 / b**2), s * s / a**2 + c * c / b**2))
    return EllipseModel(draw(st.tuples(coord, coord)), A, R=draw(st.floats(0.5, 1.5)),
                        K=draw(st.floats(1.0, 100.0)), sigma=draw(st.floats(0.1, 1.0)))


@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("rotated", [False, True])
@settings(deadline=None, max_examples=60)
@given(data=st.data(), p=points, target=targets, r_o=r_os,
       attractive=st.sampled_from(["quadratic", "conic"]))
def test_scalar_and_vectorised_point_paths_agree_and_match_finite_differences(
        reading, rotated, data, p, target, r_o, attractive):
    ells = data.draw(st.lists(_rotated() if rotated else ellipses, min_size=0, max_size=12))
    obs = ObstacleSet.of(ells)
    x, y = p
    params = paper_field(r_o=r_o, reading="exact" if rotated else reading, attractive=attractive)
    b = _point_vectorised(x, y, target, obs, params)
    fb = np.array(b[:8])
    scale = 1e-12 * (1.0 + np.abs(fb[np.isfinite(fb)]).max())
    for path in PATHS:   # each loop path against the numpy one (an independent formulation)
        a = path(x, y, target, obs, params)
        np.testing.assert_allclose(np.array(a[:8]), fb, rtol=1e-12, atol=scale)
        np.testing.assert_allclose(np.asarray(a.d_e, float), b.d_e, rtol=1e-13)
    if attractive == "conic" and math.hypot(target[0] - x, target[1] - y) < 1e-3:
        return   # the conic pull has a kink at P_T
    assume(_not_deep(x, y, obs) if ells else True)
    h = H_FD
    for path in PATHS + (_point_vectorised,):
        a = path(x, y, target, obs, params)
        xp, xm = path(x + h, y, target, obs, params), path(x - h, y, target, obs, params)
        yp, ym = path(x, y + h, target, obs, params), path(x, y - h, target, obs, params)
        J = np.array([[a.jxx, a.jxy], [a.jyx, a.jyy]])
        J_fd = np.array([[(xp.gx - xm.gx) / (2 * h), (yp.gx - ym.gx) / (2 * h)],
                         [(xp.gy - xm.gy) / (2 * h), (yp.gy - ym.gy) / (2 * h)]])
        np.testing.assert_allclose(J, J_fd, rtol=1e-5, atol=1e-5 * (1.0 + np.abs(J).max()))
        if params.reading == "exact":
            g_fd = -np.array([(xp.V - xm.V) / (2 * h), (yp.V - ym.V) / (2 * h)])
            g = np.array([a.gx, a.gy])
            np.testing.assert_allclose(g, g_fd, rtol=1e-6, atol=1e-6 * (1.0 + np.abs(g).max()))


def test_evaluate_point_dispatch_many_obstacles_with_and_without_numba(monkeypatch):
    """Above SMALL_N obstacles evaluate_point takes the compiled loop when numba is there and the
    numpy path when it is not; both give the field of every obstacle (checked against the
    interpreted loop, which any N accepts)."""
    from blfmpc.guidance import field as F
    from blfmpc.geometry.obstacles import Ellipse

    rng = np.random.default_rng(3)
    obs = ObstacleSet.of([Ellipse((float(rng.uniform(0, 12)), float(rng.uniform(0, 12))), float(rng.uniform(0.5, 2)),
                                  float(rng.uniform(0.5, 2)), R=1.0, K=80.0, sigma=0.25) for _ in range(F.SMALL_N + 7)])
    params = paper_field()
    ref = np.array(F._point_scalar(3.0, 4.0, (10.0, 10.0), obs, params)[:8])
    with monkeypatch.context() as m:
        m.setitem(F._COMPILED, "jit", None)   # as without numba
        plain = F.evaluate_point(3.0, 4.0, (10.0, 10.0), obs, params)
    assert isinstance(plain.d_e, np.ndarray) and plain.d_e.shape == (len(obs),)
    np.testing.assert_allclose(np.array(plain[:8]), ref, rtol=1e-12)
    if F._compiled() is not None:
        got = F.evaluate_point(3.0, 4.0, (10.0, 10.0), obs, params)
        assert isinstance(got.d_e, np.ndarray) and got.d_e.shape == (len(obs),)
        np.testing.assert_allclose(np.array(got[:8]), ref, rtol=1e-12)
