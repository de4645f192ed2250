"""Issue 20 (beyond the paper): the goal factor of blfmpc.guidance.field, V = V_att + f(d_T) V_rep
after Ge & Cui (2000), in every code path (interpreted loop, compiled loop, numpy).

* off (goal_factor = 0): every path gives bit for bit what the unmodified formulas give (a
  frozen copy of them below, as of the commit before issue 20);
* on: g = -grad V and J = dg/dp against finite differences, the paths equal to each other, and
  P_T is the field's rest point where the paper's field rests off it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper import paper_ellipse, paper_field

from blfmpc.errors import ConfigError
from blfmpc.geometry.obstacles import Ellipse, EllipseModel, ObstacleSet, elliptic_measure
from blfmpc.guidance import field as F
from blfmpc.guidance.field import (_attraction, _compiled, _gaussians, _point_scalar, _point_vectorised, _potential,
                                   _weights, equilibrium_near, evaluate_point, potential)

ROOT = Path(__file__).resolve().parents[1]

coord = st.floats(-6.0, 6.0, allow_nan=False)
points = st.tuples(coord, coord)
r_os = st.floats(0.2, 3.0)
ellipses = st.builds(Ellipse, center=st.tuples(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0)),
                     a=st.floats(0.4, 3.0), b=st.floats(0.4, 3.0), R=st.floats(0.5, 2.0),
                     K=st.floats(1.0, 150.0), sigma=st.floats(0.1, 1.0))


@st.composite
def rotated(draw):
    a, b, th = draw(st.floats(0.5, 3.0)), draw(st.floats(0.5, 3.0)), draw(st.floats(-math.pi, math.pi))
    c, s = math.cos(th), math.sin(th)
    A = ((c * c / a**2 + s * s / b**2, c * s * (1 / a**2 - 1 / b**2)),
         (c * s * (1 / a**2 - 1 / b**2), s * s / a**2 + c * c / b**2))
    return EllipseModel(draw(st.tuples(coord, coord)), A, R=draw(st.floats(0.5, 1.5)),
                        K=draw(st.floats(1.0, 100.0)), sigma=draw(st.floats(0.1, 1.0)))


# the goal factors tried: Ge & Cui's d_T^n (scale None) and the bounded variant (scale c)
goal_factors = st.tuples(st.sampled_from([2.0, 3.0, 4.0, 2.5]), st.sampled_from([None, 0.5, 1.0, 3.0]))

# the loop paths: interpreted and, with numba installed, compiled
LOOPS = {"interpreted": lambda x, y, t, o, p: _point_scalar(x, y, t, o, p)}
if _compiled() is not None:
    LOOPS["compiled"] = lambda x, y, t, o, p: _point_scalar(x, y, t, o, p, _compiled())
PATHS = {**LOOPS, "numpy": _point_vectorised}


def _bits(values) -> bytes:
    return np.array(values, dtype=np.float64).tobytes()


# ---------------------------------------------------------------------------------------------
# The unmodified formulas, frozen: field.py's _guidance and the tail of _point_scalar as they
# were before issue 20 (commit a4229e9), so "off" is held to them and not to itself.
# ---------------------------------------------------------------------------------------------
def _frozen_guidance(exT, eyT, ex, ey, E, obs, params):
    gx, gy, jxx, jxy, jyy = _attraction(exT, eyT, params.r_o, params.attractive)
    jyx = jxy
    if E is not None and obs.axis_aligned:
        wx, wy = _weights(obs, params.reading)
        kx = obs.K * wx * E
        ky = obs.K * wy * E
        dEx = (2.0 * obs.inv_a2 * obs.inv_sigma) * ex
        dEy = (2.0 * obs.inv_b2 * obs.inv_sigma) * ey
        kxex = kx * ex
        kyey = ky * ey
        gx -= float(kxex.sum())
        gy -= float(kyey.sum())
        jxx += float(kx.sum() - kxex @ dEx)
        jxy -= float(kxex @ dEy)
        jyx -= float(kyey @ dEx)
        jyy += float(ky.sum() - kyey @ dEy)
    elif E is not None:
        ux = obs.A11 * ex + obs.A12 * ey
        uy = obs.A12 * ex + obs.A22 * ey
        w = obs.K * obs.inv_sigma * E
        w2 = 2.0 * w * obs.inv_sigma
        wux, wuy = w2 * ux, w2 * uy
        gx -= float(w @ ux)
        gy -= float(w @ uy)
        jxx += float(w @ obs.A11 - wux @ ux)
        jxy += float(w @ obs.A12 - wux @ uy)
        jyx = jxy
        jyy += float(w @ obs.A22 - wuy @ uy)
    return gx, gy, jxx, jxy, jyx, jyy


def _frozen_vectorised(x, y, target, obs, params):
    exT, eyT = target[0] - x, target[1] - y
    if len(obs):
        ex, ey = obs.cx - x, obs.cy - y
        de, E = _gaussians(ex, ey, obs)
        clear = float((de - obs.R).min())
    else:
        ex = ey = E = None
        clear = math.inf
    V = float(_potential(exT * exT + eyT * eyT, E, obs, params.r_o, params.attractive))
    return (*_frozen_guidance(exT, eyT, ex, ey, E, obs, params), V, clear)


def _frozen_loop(x, y, target, obs, params, compiled):
    exT, eyT = target[0] - x, target[1] - y
    gx, gy, jxx, jxy, jyy = _attraction(exT, eyT, params.r_o, params.attractive)
    jyx = jxy
    d2 = exT * exT + eyT * eyT
    V = 0.5 * params.r_o * d2 if params.attractive == "quadratic" else params.r_o * math.sqrt(d2)
    n = len(obs.rows)
    if not n:
        return gx, gy, jxx, jxy, jyx, jyy, V, math.inf
    if compiled is None:
        des, sums = [0.0] * n, (F._sums_aligned, F._sums_shaped)
        rows = F._aligned_rows(obs, params.reading) if obs.axis_aligned else obs.rows
    else:
        des, sums, rows = np.empty(n), compiled, F._row_array(obs, params.reading)
    if obs.axis_aligned:
        s_gx, s_gy, s_kx, s_ky, s_xx, s_xy, s_yx, s_yy, sEK, clear = sums[0](x, y, rows, des)
        gx -= s_gx
        gy -= s_gy
        jxx += s_kx - s_xx
        jxy -= s_xy
        jyx -= s_yx
        jyy += s_ky - s_yy
    else:
        s_gx, s_gy, s_w11, s_w12, s_w22, s_xx, s_xy, s_yy, sEK, clear = sums[1](x, y, rows, des)
        gx -= s_gx
        gy -= s_gy
        jxx += s_w11 - s_xx
        jxy += s_w12 - s_xy
        jyx = jxy
        jyy += s_w22 - s_yy
    return gx, gy, jxx, jxy, jyx, jyy, V + 0.5 * sEK, clear


@pytest.mark.parametrize("reading, rotated_models", [("exact", False), ("printed", False), ("exact", True)])
@settings(deadline=None, max_examples=80)
@given(data=st.data(), p=points, target=points, r_o=r_os, attractive=st.sampled_from(["quadratic", "conic"]))
def test_goal_factor_off_is_bit_for_bit_the_unmodified_formulas(reading, rotated_models, data, p, target, r_o,
                                                                  attractive):
    """goal_factor = 0 (the config default): every path, and potential(), give exactly the bits
    of the formulas before issue 20 (including signed zeros), for 0 to 12 obstacles."""
    ells = data.draw(st.lists(rotated() if rotated_models else ellipses, min_size=0, max_size=12))
    obs = ObstacleSet.of(ells)
    params = paper_field(r_o=r_o, reading=reading, attractive=attractive)
    assert params.goal_factor == 0.0 and params.goal_scale is None   # the paper's config
    x, y = p
    ref = _frozen_vectorised(x, y, target, obs, params)
    assert _bits(_point_vectorised(x, y, target, obs, params)[:8]) == _bits(ref)
    assert _bits(_point_scalar(x, y, target, obs, params)[:8]) == _bits(_frozen_loop(x, y, target, obs, params, None))
    if _compiled() is not None:
        got = _point_scalar(x, y, target, obs, params, _compiled())
        assert _bits(got[:8]) == _bits(_frozen_loop(x, y, target, obs, params, _compiled()))
    E = _gaussians(obs.cx - np.array(x)[..., None], obs.cy - np.array(y)[..., None], obs)[1] if len(obs) else None
    d2 = (target[0] - np.array(x)) ** 2 + (target[1] - np.array(y)) ** 2
    assert _bits(potential(x, y, target, obs, params)) == _bits(_potential(d2, E, obs, r_o, attractive))


def test_goal_factor_off_keeps_the_committed_rest_points_of_table_5():
    """Off, Newton from P_T still lands on the committed rest points next to P_T of Table 5's
    proposed runs (results/table5/metrics.json: exact 0.1145 m, printed 0.2612 m from P_T)."""
    from blfmpc.analysis.stability import within_spread
    from blfmpc.pipeline.config import build, compose

    committed = json.loads((ROOT / "results" / "table5" / "metrics.json").read_text())["runs"]
    runs, _ = build(compose(["+exp=table5", "output.progress=false"]))
    seen = 0
    for spec in runs:
        if spec.method != "proposed":
            continue
        fp = spec.metric_args["field"]
        assert fp.goal_factor == 0.0
        T = spec.world.target
        x, y, stable, ok = equilibrium_near(T[0], T[1], T, spec.models, fp)
        assert ok and stable
        ref = committed[spec.run_id]
        assert within_spread(math.hypot(x - T[0], y - T[1]), ref["target_equilibrium_offset"],
                             ref["stability"]["spread"]["target_equilibrium_offset"])
        seen += 1
    assert seen == 2


# ---------------------------------------------------------------------------------------------
# On: derivatives, path equality, the rest point
# ---------------------------------------------------------------------------------------------
H = 1e-6


def _goal_params(r_o, n, c, attractive="quadratic"):
    return paper_field(r_o=r_o, reading="exact", attractive=attractive, goal_factor=n, goal_scale=c)


def _not_deep(x, y, obs):
    return bool(np.all(elliptic_measure(x, y, obs) - obs.R > -3.0 * obs.sigma)) if len(obs) else True


@pytest.mark.parametrize("path", list(PATHS))
@pytest.mark.parametrize("rotated_models", [False, True])
@settings(deadline=None, max_examples=60)
@given(data=st.data(), p=points, target=points, r_o=r_os, gf=goal_factors)
def test_goal_factor_guidance_and_jacobian_match_finite_differences(path, rotated_models, data, p, target, r_o, gf):
    """g = -grad V of the modified potential (V from the same path and from potential()), and J
    the derivative of g, by central differences, for n = 2, 3, 4, 2.5 and scales None (Ge & Cui),
    0.5, 1, 3 m, axis-aligned and rotated models (at least 1 m from P_T for n = 2.5, whose
    Hessian is only Hoelder-continuous at P_T)."""
    ells = data.draw(st.lists(rotated() if rotated_models else ellipses, min_size=1, max_size=4))
    obs = ObstacleSet.of(ells)
    n, c = gf
    x, y = p
    d_T = math.hypot(target[0] - x, target[1] - y)
    assume(d_T > (1.0 if n == 2.5 else 0.05))
    assume(_not_deep(x, y, obs))
    params = _goal_params(r_o, n, c)
    ev = PATHS[path]
    a = ev(x, y, target, obs, params)
    xp, xm = ev(x + H, y, target, obs, params), ev(x - H, y, target, obs, params)
    yp, ym = ev(x, y + H, target, obs, params), ev(x, y - H, target, obs, params)
    g = np.array([a.gx, a.gy])
    J = np.array([[a.jxx, a.jxy], [a.jyx, a.jyy]])
    g_fd = -np.array([(xp.V - xm.V) / (2 * H), (yp.V - ym.V) / (2 * H)])
    J_fd = np.array([[(xp.gx - xm.gx) / (2 * H), (yp.gx - ym.gx) / (2 * H)],
                     [(xp.gy - xm.gy) / (2 * H), (yp.gy - ym.gy) / (2 * H)]])
    np.testing.assert_allclose(g, g_fd, rtol=1e-6, atol=1e-6 * (1.0 + abs(a.V) + np.abs(g).max()))
    np.testing.assert_allclose(J, J_fd, rtol=1e-5, atol=1e-5 * (1.0 + np.abs(J).max() + np.abs(g).max()))
    assert a.V == pytest.approx(float(potential(x, y, target, obs, params)), rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(J, J.T, rtol=1e-10, atol=1e-10 * (1.0 + np.abs(J).max()))   # J = -Hess V


@pytest.mark.parametrize("rotated_models", [False, True])
@settings(deadline=None, max_examples=60)
@given(data=st.data(), p=points, target=points, r_o=r_os, gf=goal_factors,
       attractive=st.sampled_from(["quadratic", "conic"]))
def test_goal_factor_paths_agree(rotated_models, data, p, target, r_o, gf, attractive):
    """The interpreted loop, the compiled loop and the numpy path give the same V, g, J (1e-12 of
    the largest magnitude), for 0 to 12 obstacles (above SMALL_N evaluate_point dispatches)."""
    ells = data.draw(st.lists(rotated() if rotated_models else ellipses, min_size=0, max_size=12))
    obs = ObstacleSet.of(ells)
    params = _goal_params(r_o, *gf, attractive=attractive)
    x, y = p
    ref = np.array(_point_vectorised(x, y, target, obs, params)[:8])
    fin = ref[np.isfinite(ref)]
    scale = 1e-12 * (1.0 + (np.abs(fin).max() if fin.size else 0.0))
    for name in LOOPS:
        np.testing.assert_allclose(np.array(LOOPS[name](x, y, target, obs, params)[:8]), ref, rtol=1e-12, atol=scale,
                                   err_msg=name)
    np.testing.assert_allclose(np.array(evaluate_point(x, y, target, obs, params)[:8]), ref, rtol=1e-12, atol=scale)


def test_goal_factor_hand_values_one_obstacle():
    """One circle, n = 2 (Ge & Cui): V, g and J written out by hand from the product rule."""
    e = paper_ellipse((0.0, 2.0), 1.0, 1.0, R=1.0, K=10.0, sigma=0.5)
    obs = ObstacleSet.of([e])
    x, y, T = 1.0, 0.5, (2.0, 1.0)
    exT, eyT = T[0] - x, T[1] - y
    s = exT**2 + eyT**2                      # f = s, f1 = 1, f2 = 0
    ex, ey = 0.0 - x, 2.0 - y
    E = math.exp(-((ex**2 + ey**2) - 1.0) / 0.5)
    Vr = 0.5 * 10.0 * E
    grx, gry = -10.0 * E * ex / 0.5, -10.0 * E * ey / 0.5     # -grad V_rep
    gx = exT + s * grx + 2.0 * Vr * exT
    gy = eyT + s * gry + 2.0 * Vr * eyT
    a = _point_scalar(x, y, T, obs, _goal_params(1.0, 2.0, None))
    assert a.V == pytest.approx(0.5 * s + s * Vr, rel=1e-14)
    assert (a.gx, a.gy) == pytest.approx((gx, gy), rel=1e-13)
    # J_rep = -Hess V_rep = (K E / sigma) (I - (2 / sigma) e e')  for a unit circle
    w = 10.0 * E / 0.5
    Jr = np.array([[w * (1 - 2 * ex * ex / 0.5), -w * 2 * ex * ey / 0.5], [-w * 2 * ex * ey / 0.5, w * (1 - 2 * ey * ey / 0.5)]])
    eT, gr = np.array([exT, eyT]), np.array([grx, gry])
    J = -np.eye(2) + s * Jr - 2.0 * (np.outer(gr, eT) + np.outer(eT, gr)) - 2.0 * Vr * np.eye(2)
    np.testing.assert_allclose([[a.jxx, a.jxy], [a.jyx, a.jyy]], J, rtol=1e-12)


def _table5(n: float, c):
    from blfmpc.pipeline.config import build, compose

    ov = ["+exp=table5", "output.progress=false", "experiment.readings=[exact]", f"field.goal_factor={n}",
          f"field.goal_scale={'null' if c is None else c}"]
    runs, _ = build(compose(ov))
    spec = next(r for r in runs if r.method == "proposed")
    return spec.world.target, spec.models, spec.metric_args["field"]


@pytest.mark.parametrize("n, c", [(2.0, None), (3.0, None), (2.0, 1.0), (4.0, 0.5)])
def test_goal_factor_moves_table5_rest_point_onto_the_target(n, c):
    """Table 5's obstacles (conf/exp/table5.yaml, the config's own build): with the goal factor
    Newton from P_T returns P_T (1e-9) as a stable rest point, Newton from the paper field's
    displaced rest point (0.11 m off) converges to P_T too, and that old point is no rest point."""
    T, models, fp = _table5(n, c)
    assert fp.goal_factor == n and fp.goal_scale == c
    x, y, stable, ok = equilibrium_near(T[0], T[1], T, models, fp)
    assert ok and stable and math.hypot(x - T[0], y - T[1]) < 1e-9
    old = equilibrium_near(T[0], T[1], T, models, paper_field())   # the paper's field: 0.11 m off
    assert 0.1 < math.hypot(old[0] - T[0], old[1] - T[1]) < 0.13
    x, y, stable, ok = equilibrium_near(old[0], old[1], T, models, fp)
    assert ok and stable and math.hypot(x - T[0], y - T[1]) < 1e-9
    g = evaluate_point(old[0], old[1], T, models, fp)
    assert math.hypot(g.gx, g.gy) > 1e-3


@pytest.mark.parametrize("n, c", [(2.0, None), (3.0, None), (2.0, 1.0), (3.0, 2.0)])
def test_goal_factor_rest_point_with_an_obstacle_next_to_the_target(n, c):
    """An obstacle whose safety ellipse ends 0.2 m from P_T: the paper's field rests 0.3 m and more
    away (test_field's case); with the goal factor P_T is the stable rest point, reached by
    Newton from P_T and from a point 0.3 m off, and V(P_T) = 0 is below V on a ring around P_T."""
    obs = ObstacleSet.of([paper_ellipse((5.0, 4.8), 2.0, 1.0)])
    T = (5.0, 6.0)
    old = equilibrium_near(T[0], T[1], T, obs, paper_field())
    assert old[1] - T[1] > 0.1
    fp = paper_field(goal_factor=n, goal_scale=c)
    for start in (T, (5.3, 6.1), (old[0], old[1])):
        x, y, stable, ok = equilibrium_near(start[0], start[1], T, obs, fp)
        assert ok and stable and math.hypot(x - T[0], y - T[1]) < 1e-9, start
    th = np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
    for r in (0.01, 0.1, 0.5):
        assert np.all(potential(T[0] + r * np.cos(th), T[1] + r * np.sin(th), T, obs, fp) > 0.0)
    assert float(potential(T[0], T[1], T, obs, fp)) == 0.0


def test_goal_factor_bounded_variant_with_a_small_scale_keeps_a_rest_point_off_the_target():
    """The bounded variant's limit: with c below the paper field's offset (0.46 m here) the
    factor is ~1 where the paper's field rests, so a stable rest point off P_T survives beside
    the new one at P_T (c = 0.5 m: at 0.37 m; c = 1 m removes it, previous test)."""
    obs = ObstacleSet.of([paper_ellipse((5.0, 4.8), 2.0, 1.0)])
    T = (5.0, 6.0)
    fp = paper_field(goal_factor=2.0, goal_scale=0.5)
    x, y, stable, ok = equilibrium_near(T[0], T[1], T, obs, fp)
    assert ok and stable and math.hypot(x - T[0], y - T[1]) < 1e-9
    x, y, stable, ok = equilibrium_near(5.0, 6.46, T, obs, fp)
    assert ok and stable and abs(x - 5.0) < 1e-9 and 0.3 < y - T[1] < 0.45


def test_goal_factor_bounded_variant_approaches_the_paper_far_from_the_target():
    """f = d^n / (d^n + c^n) -> 1 away from P_T: at d_T >= 50 c the bounded field is within 1e-6
    (relative) of the paper's; Ge & Cui's d_T^n is not (it scales the barrier by d_T^n)."""
    obs = ObstacleSet.of([paper_ellipse((3.0, 3.0), 2.0, 1.0)])
    T = (60.0, 60.0)
    off = evaluate_point(0.5, 3.0, T, obs, paper_field())
    bounded = evaluate_point(0.5, 3.0, T, obs, paper_field(goal_factor=4.0, goal_scale=1.0))
    np.testing.assert_allclose(np.array(bounded[:7]), np.array(off[:7]), rtol=1e-6,
                               atol=1e-6 * np.abs(np.array(off[:7])).max())
    power = evaluate_point(0.5, 3.0, T, obs, paper_field(goal_factor=2.0, goal_scale=None))
    assert abs(power.gx - off.gx) > 1.0


@pytest.mark.parametrize("kwargs, key, rule", [
    ({"goal_factor": 1.0}, "goal_factor", "must be 0"),
    ({"goal_factor": -2.0}, "goal_factor", "must be 0"),
    ({"goal_factor": math.nan}, "goal_factor", "must be finite"),
    ({"goal_factor": True}, "goal_factor", "must be a number"),
    ({"goal_factor": 2.0, "goal_scale": 0.0}, "goal_scale", "must be > 0"),
    ({"goal_factor": 0.0, "goal_scale": 1.0}, "goal_scale", "is used only with"),
    ({"goal_factor": 2.0, "reading": "printed"}, "goal_factor", "is defined for the exact reading"),
    ({"goal_factor": 2.0, "escape": "random_walk"}, "goal_factor", "is not combined with escape random_walk"),
])
def test_goal_factor_rejects(kwargs, key, rule):
    with pytest.raises(ConfigError, match=rf"^{key} = .*: {rule}") as exc:
        paper_field(**kwargs)
    assert "\n" not in str(exc.value)


def test_goal_factor_config_keys():
    """field.goal_factor / field.goal_scale come from conf/config.yaml (off), are checked with the
    key path, and an experiment that runs the printed reading with the factor on is refused."""
    from blfmpc.pipeline.config import build, compose, library_params

    lib = library_params(compose([]))
    assert lib["field"].goal_factor == 0.0 and lib["field"].goal_scale is None
    assert library_params(compose(["field.goal_factor=2", "field.goal_scale=1.5"]))["field"].goal_scale == 1.5
    with pytest.raises(ConfigError, match=r"^field\.goal_factor = 1\.5: must be 0"):
        library_params(compose(["field.goal_factor=1.5"]))
    with pytest.raises(ConfigError, match=r"^experiment\.readings\[1\] = 'printed': field\.goal_factor = 2 "):
        build(compose(["+exp=table5", "field.goal_factor=2"]))
    with pytest.raises(ConfigError, match=r"^experiment\.escapes\[2\] = 'random_walk': field\.goal_factor = 2 "):
        build(compose(["+exp=table5_escape", "field.goal_factor=2", "experiment.readings=[exact]"]))
    with pytest.raises(ConfigError, match=r"^field\.goal_factor = 2\.0: is not combined with escape random_walk"):
        library_params(compose(["field.goal_factor=2", "field.escape=random_walk"]))
    runs, _ = build(compose(["+exp=table5_escape", "field.goal_factor=2", "experiment.readings=[exact]",
                             "experiment.escapes=[none,vortex]"]))
    assert len(runs) == 4 and all(r.metric_args["field"].goal_factor == 2.0 for r in runs)


def test_recorded_view_leaves_out_the_goal_factor_only_while_off():
    """A config's recorded view (params.json, the benchmark's results id) has no goal_factor /
    goal_scale while they are off, so the committed results stay valid; on, both appear."""
    from blfmpc.pipeline.config import compose, recorded_view

    off = recorded_view(compose([]), ("experiment", "output"))
    assert "goal_factor" not in off["field"] and "goal_scale" not in off["field"] and "r_o" in off["field"]
    assert "experiment" not in off
    assert json.loads((ROOT / "results" / "table1" / "params.json").read_text()) == off   # exact: config values
    on = recorded_view(compose(["field.goal_factor=2"]), ())
    assert on["field"]["goal_factor"] == 2.0 and on["field"]["goal_scale"] is None
    cfg = compose([])
    recorded_view(cfg)
    assert "goal_factor" in cfg["field"]   # the config itself is untouched


def test_escape_rest_point_is_the_target_with_the_goal_factor():
    """The vortex remedy's trigger ignores stalls at the field's rest point next to P_T; with the
    goal factor on that point is P_T itself."""
    from blfmpc.guidance.controllers import _escape_state
    from blfmpc.pipeline.config import paper_params

    T, models, fp = _table5(2.0, None)
    state = _escape_state(T, models, paper_field(goal_factor=2.0, escape="vortex"), paper_params()["escape"])
    assert state.rest_point is not None and math.hypot(state.rest_point[0] - T[0], state.rest_point[1] - T[1]) < 1e-9
