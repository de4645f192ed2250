"""Tests of blfmpc.sim.metrics: the potential-energy index S (Section 4.2.2) and run_metrics."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from paper import (
    sim,
    OBSTACLE,
    SETTLE_TOL,
    paper_baseline,
    paper_ellipse,
    paper_field,
    paper_mpc,
    paper_proposed,
    paper_sim,
    paper_speed,
)

from blfmpc.guidance import controllers as C
from blfmpc.sim.metrics import FIELD_METRICS, run_metrics, s_index, settle_time, total_variation
from blfmpc.geometry.obstacles import Rectangle, equivalent_ellipse
from blfmpc.geometry.case import Scenario
from blfmpc.sim.simulate import COLUMNS, SimResult, simulate


def test_s_index_hand_computed():
    t = np.array([0.0, 0.5, 1.5, 2.0])
    e = np.array([0.2, -0.4, 0.1, 9.9])       # the last row's values never enter (left rule)
    v = np.array([0.0, 0.5, 0.3, 9.9])
    w = np.array([1.0, 0.0, -2.0, 9.9])
    # left rectangles: 0.5 * (e^2 + v^2 + w^2) at row j times (t_{j+1} - t_j)
    r0 = 0.5 * (0.04 + 0.0 + 1.0) * 0.5        # 0.26
    r1 = 0.5 * (0.16 + 0.25 + 0.0) * 1.0       # 0.205
    r2 = 0.5 * (0.01 + 0.09 + 4.0) * 0.5       # 1.025
    S = s_index(t, e, v, w)
    assert S[0] == -math.inf
    np.testing.assert_allclose(S[1:], np.log([r0, r0 + r1, r0 + r1 + r2]), rtol=1e-14)


def test_s_index_wraps_heading_error():
    t = np.array([0.0, 1.0, 2.0])
    v = np.zeros(3)
    w = np.zeros(3)
    S_wrapped = s_index(t, np.array([0.3, -0.2, 0.0]), v, w)
    S_raw = s_index(t, np.array([0.3 + 2 * math.pi, -0.2 - 4 * math.pi, 0.0]), v, w)
    np.testing.assert_allclose(S_raw, S_wrapped, rtol=1e-12)


@settings(deadline=None, max_examples=60)
@given(n=st.integers(2, 40), data=st.data())
def test_s_index_non_decreasing(n, data):
    dts = np.array(data.draw(st.lists(st.floats(1e-3, 1.0), min_size=n - 1, max_size=n - 1)))
    t = np.concatenate([[0.0], np.cumsum(dts)])
    vals = st.lists(st.floats(-8.0, 8.0), min_size=n, max_size=n)  # |e| > pi exercises the wrap
    e, v, w = (np.array(data.draw(vals)) for _ in range(3))
    S = s_index(t, e, v, w)
    assert S.shape == (n,)
    assert S[0] == -math.inf
    assert np.all(S[1:] >= S[:-1])  # (-inf >= -inf holds while the integral is still 0)
    # its exponential is the running integral, cross-checked with an explicit loop
    acc, ref = 0.0, [0.0]
    for j in range(n - 1):
        ee = e[j] if abs(e[j]) <= math.pi else math.remainder(e[j], 2 * math.pi)
        acc += 0.5 * (ee * ee + v[j] ** 2 + w[j] ** 2) * (t[j + 1] - t[j])
        ref.append(acc)
    np.testing.assert_allclose(np.exp(S), ref, rtol=1e-10, atol=1e-300)


def test_settle_time_and_total_variation():
    t = np.arange(6) * 0.5
    x = np.array([1.0, 0.2, 0.01, 0.3, 0.02, 0.0])
    assert settle_time(t, x, 0.05) == pytest.approx(2.0)
    assert settle_time(t, np.zeros(6), 0.05) == 0.0
    assert settle_time(t, np.ones(6), 0.05) is None
    assert total_variation(x) == pytest.approx(0.8 + 0.19 + 0.29 + 0.28 + 0.02)
    assert total_variation(np.array([3.0])) == 0.0


def _synthetic_result(n=5, dt=0.5):
    """A hand-made SimResult: a right-angle path (0,0) -> (1.5, 0) -> (1.5, 2)."""
    data = {k: np.zeros(n) for k in COLUMNS}
    data["t"] = np.arange(n) * dt
    data["x"] = np.array([0.0, 1.0, 1.5, 1.5, 1.5])
    data["y"] = np.array([0.0, 0.0, 0.0, 1.0, 2.0])
    data["d"] = np.hypot(3.0 - data["x"], 4.0 - data["y"])
    data["e_psiG"] = np.array([0.9, 0.5, -0.1, 0.0, 0.0])
    data["v"] = np.array([0.0, 0.5, 0.5, 0.5, 0.0])
    data["omega"] = np.array([0.6, 0.4, -0.2, 0.0, 0.0])
    data["V"] = np.array([12.0, 10.0, 10.5, 8.0, 7.0])
    data["branch"] = np.array([C.BRANCH_TURN, C.BRANCH_MPC, C.BRANCH_MPC, C.BRANCH_MPC, C.BRANCH_MPC], float)
    data["solve"] = np.array([C.SOLVE_NONE, C.SOLVE_OK, C.SOLVE_FALLBACK, C.SOLVE_OK, C.SOLVE_NONE], float)
    data["slack"] = np.array([0.0, 0.1, 0.0, 0.2, 0.0])
    data["clearance"] = np.array([3.0, 2.0, 1.5, 1.0, 2.0])
    obs = (paper_ellipse((5.0, 0.0), 1.0, 1.0),)
    sc = Scenario((0.0, 0.0, 0.0), (3.0, 4.0), obs)
    status = np.array(["", "optimal", "fallback:x", "optimal", ""], dtype=object)
    return SimResult(data, {"solver_status": status}, "timeout", "t_max", sc.world, paper_sim(dt=dt, t_max=2.0),
                     fallbacks=1, solves=3, models=sc.models)


def test_run_metrics_on_synthetic_result():
    res = _synthetic_result()
    m = run_metrics(res, settle_tol=SETTLE_TOL, eps_max=0.4, omega_max=0.5, field=paper_field())
    assert m["path_length"] == pytest.approx(1.0 + 0.5 + 1.0 + 1.0)
    assert m["duration"] == 2.0 and m["steps"] == 5
    assert m["status"] == "timeout" and m["reached"] is False and m["time_to_goal"] is None
    assert m["max_dV"] == pytest.approx(0.5)
    assert m["V0"] == 12.0
    assert m["mpc_solves"] == 2 + 1 and m["mpc_fallbacks"] == 1
    assert m["time_in_mpc_branch"] == pytest.approx(3 * 0.5)    # rows 1-3; the last row's input is never applied
    assert m["total_slack"] == pytest.approx(0.3) and m["max_slack"] == pytest.approx(0.2)
    assert m["time_outside_eps"] == pytest.approx(2 * 0.5)      # rows 0 and 1
    assert m["time_outside_eps_mpc"] == pytest.approx(0.5)      # row 1 only
    assert m["time_outside_omega"] == pytest.approx(0.5)        # row 0
    assert m["time_outside_omega_mpc"] == 0.0
    assert m["clearance_de"] == 1.0
    # the nearest recorded point to the unit circle at (5, 0) is (1.5, 0): 2.5 m from its boundary
    assert m["clearance_m"] == pytest.approx(2.5, rel=1e-9)
    # the world holds the square the unit circle stands for (half-side 1 / sqrt 2): from (1.5, 0)
    assert m["clearance_world_m"] == pytest.approx(5.0 - 1.0 / math.sqrt(2.0) - 1.5, rel=1e-12)


def test_time_outside_ignores_the_last_row():
    """A bound violated only on the final row (whose input never acts) costs no time."""
    res = _synthetic_result()
    res.data["omega"] = np.array([0.0, 0.0, 0.0, 0.0, 9.0])
    m = run_metrics(res, settle_tol=SETTLE_TOL, omega_max=0.5)
    assert m["time_outside_omega"] == 0.0 and m["max_abs_omega"] == 9.0


def test_run_metrics_theorem1_flag():
    m = run_metrics(_synthetic_result(), settle_tol=SETTLE_TOL, field=paper_field())
    assert m["min_K_o"] == OBSTACLE["K_o"]   # the synthetic result's one obstacle has the config's K_o
    assert OBSTACLE["K_o"] > 12.0
    assert m["theorem1_condition"] is True  # V0 = 12 < K_o


def test_the_field_metrics_need_the_field_and_nothing_else_does():
    """The same recorded run (V, e_psiG, the models) with and without the paper's field: the
    field adds exactly `FIELD_METRICS` and leaves every other metric as it was."""
    res = _synthetic_result()
    with_field = run_metrics(res, settle_tol=SETTLE_TOL, eps_max=0.4, omega_max=0.5, field=paper_field())
    without = run_metrics(res, settle_tol=SETTLE_TOL, eps_max=0.4, omega_max=0.5)
    assert set(with_field) - set(without) == set(FIELD_METRICS)
    assert without == {k: v for k, v in with_field.items() if k not in FIELD_METRICS}


MP = paper_mpc()   # the constraint bounds eps_max, omega_max of Section 4.1.2 (conf/config.yaml)


def _assert_json_ready(m: dict):
    text = json.dumps(m, allow_nan=False)  # raises on NaN/inf
    back = json.loads(text)
    assert back == m
    for k, v in m.items():
        assert v is None or isinstance(v, (bool, int, float, str)), (k, type(v))
        if isinstance(v, float):
            assert math.isfinite(v), k


@pytest.fixture(scope="module")
def t6_runs():
    rect = Rectangle((4.0, 4.0), 2.0 / math.sqrt(2), 1.0 / math.sqrt(2))
    ell = equivalent_ellipse(rect, R=OBSTACLE['R_o'], K=OBSTACLE['K_o'], sigma=OBSTACLE['sigma'])
    sc = Scenario((0.0, 0.0, 0.0), (8.0, 8.0), (ell,), rectangles=(rect,))
    out = {}
    ctl = C.ProposedController(sc.target, sc.obstacles, paper_field(), paper_speed(), paper_proposed(), paper_mpc())
    out["proposed"] = sim(sc, ctl, paper_sim())
    base = C.BaselineController(sc.target, sc.obstacles, paper_field(), paper_speed(), paper_baseline())
    out["baseline"] = sim(sc, base, paper_sim())
    return out


@pytest.mark.parametrize("which", ["proposed", "baseline"])
def test_run_metrics_json_serialisable_and_path_length(t6_runs, which):
    res = t6_runs[which]
    m = run_metrics(res, settle_tol=SETTLE_TOL, eps_max=MP.eps_max, omega_max=MP.omega_max)
    _assert_json_ready(m)
    x, y = res.data["x"], res.data["y"]
    seg = sum(math.hypot(x[k + 1] - x[k], y[k + 1] - y[k]) for k in range(len(x) - 1))
    assert m["path_length"] == pytest.approx(seg, rel=1e-10)
    # a path is at least as long as the straight line it replaces
    assert m["path_length"] >= math.hypot(x[-1] - x[0], y[-1] - y[0]) - 1e-12
    assert m["status"] == res.status and m["steps"] == len(res)
    # S (Section 4.2.2) written out: log of the left-rectangle integral of (e^2 + v^2 + omega^2)/2
    d = res.data
    e = np.array([math.remainder(a, 2 * math.pi) for a in d["e_psiG"]])
    integral = float(np.sum(0.5 * (e[:-1] ** 2 + d["v"][:-1] ** 2 + d["omega"][:-1] ** 2) * np.diff(d["t"])))
    assert m["S_final"] == pytest.approx(math.log(integral), rel=1e-10)
    assert "clearance_rect_m" in m and m["clearance_rect_m"] > 0.0
    # the world is the physical rectangle, whatever model the method steered with
    world = res.world
    assert m["clearance_world_m"] == pytest.approx(float(np.min(world.distance(x, y))), rel=1e-12)
    assert m["clearance_world_m"] == pytest.approx(m["clearance_rect_m"], rel=1e-12)
    assert m["mpc_fallbacks"] == res.fallbacks


def test_run_metrics_single_row_run():
    """A run that ends at its first row (start within goal_tol) still gives JSON-ready metrics."""
    sc = Scenario((5.0, 6.0, 0.0), (5.0, 6.02), ())
    ctl = C.ProposedController(sc.target, (), paper_field(), paper_speed(), paper_proposed(), paper_mpc())
    res = sim(sc, ctl, paper_sim())
    assert res.status == "reached" and len(res) == 1
    m = run_metrics(res, settle_tol=SETTLE_TOL, eps_max=MP.eps_max, omega_max=MP.omega_max, field=paper_field())
    _assert_json_ready(m)
    assert m["path_length"] == 0.0 and m["S_final"] is None and m["max_dV"] == 0.0
