"""Local-minimum remedies (blfmpc.guidance.escape, issue 13): Jacobians against finite differences, the
vortex term's orthogonality to the repulsive part, the trigger's hands-off property on runs
that do not stall (Tables 4 and 6), determinism, bounded switching and the Table 5 escape."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blfmpc.pipeline.config import build, compose, library_params
from blfmpc.errors import ConfigError
from blfmpc.guidance.escape import EscapeState, split, subgoal, vortex, vortex_sense
from blfmpc.sim.metrics import arrival_metrics
from blfmpc.guidance.field import evaluate
from blfmpc.geometry.obstacles import ObstacleSet
from paper import P, paper_ellipse, paper_field

TARGET = (9.0, 10.0)
OBS = ObstacleSet.of([paper_ellipse((8.0, 2.0), 2.0, 3.0, K=100.0), paper_ellipse((3.0, 3.0), 2.0, 1.0),
                      paper_ellipse((6.0, 7.0), 1.0, 2.0, sigma=0.36)])


def _remedied(x, y, fp, kind, sense=1, goal=(2.0, -1.0), gain=1.7):
    fs = evaluate(x, y, TARGET, OBS, fp)
    parts = split(fs.g, fs.J, TARGET, (x, y), fp.r_o)
    if kind == "vortex":
        return vortex(*parts, sense, gain)
    return subgoal(*parts, TARGET, goal, fp.r_o)


@pytest.mark.parametrize("reading", ["exact", "printed"])
@pytest.mark.parametrize("kind,sense", [("vortex", 1), ("vortex", -1), ("random_walk", 1)])
def test_remedy_jacobian_matches_finite_differences(reading, kind, sense):
    fp = paper_field(reading=reading)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(20):
        x, y = rng.uniform(0.0, 11.0), rng.uniform(0.0, 11.0)
        g, J = _remedied(x, y, fp, kind, sense)
        num = np.column_stack([(_remedied(x + h, y, fp, kind, sense)[0] - _remedied(x - h, y, fp, kind, sense)[0]) / (2 * h),
                               (_remedied(x, y + h, fp, kind, sense)[0] - _remedied(x, y - h, fp, kind, sense)[0]) / (2 * h)])
        assert np.allclose(J, num, rtol=1e-5, atol=1e-5 * (1.0 + np.abs(J).max()))


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.floats(-2.0, 12.0), st.floats(-2.0, 12.0), st.sampled_from([1, -1]), st.floats(0.1, 5.0))
def test_vortex_term_is_tangent_to_the_level_sets_of_V_rep(x, y, sense, gain):
    """g_rep . g' = g_rep . g: the added term is orthogonal to the repulsive part (for the
    exact reading -grad V_rep), i.e. tangent to V_rep's level sets. This is a property of the
    vector only: the vehicle follows the normalised g', so V_rep and V along the path can still
    rise during an episode (issue 22; claim metrics vortex_V*)."""
    fp = paper_field(reading="exact")
    fs = evaluate(x, y, TARGET, OBS, fp)
    g_att, J_att, g_rep, J_rep = split(fs.g, fs.J, TARGET, (x, y), fp.r_o)
    g2, _ = vortex(g_att, J_att, g_rep, J_rep, sense, gain)
    scale = (1.0 + np.hypot(*fs.g)) * (1.0 + np.hypot(*g_rep))   # rounding of g = g_att + g_rep
    assert abs(g_rep @ (g2 - fs.g)) <= 1e-12 * scale
    assert math.isclose(np.hypot(*(g2 - fs.g)), gain * np.hypot(*g_rep), rel_tol=1e-9, abs_tol=1e-12 * scale)


def test_split_attractive_part_is_the_obstacle_free_field():
    fp = paper_field()
    fs = evaluate(1.0, 2.0, TARGET, ObstacleSet.of([]), fp)
    g_att, J_att, g_rep, J_rep = split(fs.g, fs.J, TARGET, (1.0, 2.0), fp.r_o)
    assert np.allclose(g_att, fs.g) and np.allclose(J_att, fs.J)
    assert np.allclose(g_rep, 0.0) and np.allclose(J_rep, 0.0)


def test_vortex_sense_takes_the_shorter_way_round():
    c = (0.0, 0.0)
    assert vortex_sense((1.0, 0.0), (0.0, 1.0), c) == 1     # target a quarter turn CCW
    assert vortex_sense((1.0, 0.0), (0.0, -1.0), c) == -1   # a quarter turn CW
    assert vortex_sense((1.0, 0.0), (-1.0, 0.1), c) == 1
    assert vortex_sense((1.0, 0.0), (-1.0, -0.1), c) == -1


def _runs(table, *overrides):
    cfg = compose([f"+exp={table}", "output.progress=false", *overrides])
    return build(cfg)[0]


@functools.lru_cache(maxsize=None)
def _paper_results(table):
    return [(spec.run_id, spec.simulate()) for spec in _runs(table)]


ROADMAP = ("escape.plan_margin=0.6", "escape.plan_lookahead=3.0")   # issue 21's roadmap needs its two settings


@pytest.mark.parametrize("table", ["table4", "table6"])
@pytest.mark.parametrize("kind", ["vortex", "random_walk", "roadmap"])
def test_remedy_leaves_runs_that_do_not_stall_unchanged(table, kind):
    extra = ROADMAP if kind == "roadmap" else ()
    for (rid, a), spec in zip(_paper_results(table), _runs(table, f"field.escape={kind}", *extra)):
        assert rid == spec.run_id
        ctl = spec.make_controller()
        b = spec.simulate(controller=ctl)
        assert a.status == b.status == "reached"
        assert ctl.escape is not None and ctl.escape.activations == 0
        for col in ("x", "y", "psi", "v", "omega"):
            assert len(a.data[col]) == len(b.data[col])
            assert np.max(np.abs(a.data[col] - b.data[col])) <= 1e-12


def _table5(kind, seed=None, reading="exact", t_max=120, extra=()):
    ov = [f"field.escape={kind}", f"sim.t_max={t_max}"] + ([f"escape.seed={seed}"] if seed is not None else [])
    ov += (list(ROADMAP) if kind == "roadmap" else []) + list(extra)
    spec = [s for s in _runs("table5", *ov) if s.run_id == f"case1__proposed__{reading}"][0]
    ctl = spec.make_controller()
    res = spec.simulate(controller=ctl)
    m = ctl.escape.metrics(res.data["t"], res.data["clearance"])
    m.update(arrival_metrics(res.data["t"], res.data["x"], res.data["y"], TARGET, ctl.obs, ctl.field, P["escape"].rest_radius))
    return res, m


def test_vortex_escapes_the_table5_local_minimum_without_collision():
    spec = [s for s in _runs("table5") if s.run_id == "case1__proposed__exact"][0]
    ref = spec.simulate()
    assert ref.status == "stalled" and math.hypot(ref.data["x"][-1] - TARGET[0], ref.data["y"][-1] - TARGET[1]) > 5.0
    res, m = _table5("vortex")
    # the trigger fires while the paper's run is still going (before its stall stop) ...
    assert m["escape_events"][0][0] < ref.data["t"][-1]
    # ... and until then the run is the paper's run
    k = int(round(m["escape_events"][0][0] / ref.settings.dt))
    assert np.array_equal(res.data["x"][:k], ref.data["x"][:k])
    assert res.status in ("stalled", "reached")
    assert m["time_to_rest"] is not None and m["final_to_rest"] < 0.01   # at rest next to P_T
    assert math.hypot(res.data["x"][-1] - TARGET[0], res.data["y"][-1] - TARGET[1]) < 0.5
    assert float(np.min(res.data["clearance"])) > 0.0
    assert 1 <= m["escape_activations"] and m["escape_switches"] <= m["escape_switch_bound"]
    assert m["escape_vortex_max_cos"] < 1e-12


def test_roadmap_escapes_the_table5_local_minimum_without_collision():
    """Issue 21: the route planned round Table 5's two models at the stall takes the vehicle to P_T."""
    spec = [s for s in _runs("table5") if s.run_id == "case1__proposed__exact"][0]
    ref = spec.simulate()
    res, m = _table5("roadmap", extra=("escape.max_episode=60.0",))   # the route is about 17 m long
    k = int(round(m["escape_events"][0][0] / ref.settings.dt))
    assert np.array_equal(res.data["x"][:k], ref.data["x"][:k])   # the paper's run until the trigger
    assert m["escape_plans"] >= 1 and m["escape_plan_failures"] == 0
    assert math.hypot(res.data["x"][-1] - TARGET[0], res.data["y"][-1] - TARGET[1]) < 0.5
    assert float(np.min(res.data["clearance"])) > 0.0
    assert m["escape_switches"] <= m["escape_switch_bound"]


def test_random_walk_is_deterministic_certified_and_bounded():
    a, ma = _table5("random_walk", seed=1, t_max=30)
    b, mb = _table5("random_walk", seed=1, t_max=30)
    c, mc = _table5("random_walk", seed=2, t_max=30)
    for col in ("x", "y", "psi"):
        assert np.array_equal(a.data[col], b.data[col])
    assert ma == mb
    assert ma["escape_events"] != mc["escape_events"]
    for m, r in ((ma, a), (mc, c)):
        assert m["escape_walk_certified"] and m["escape_walk_max_dVQ"] <= 1e-9   # V_Q never rises in a walk
        assert m["escape_switches"] <= m["escape_switch_bound"]
        assert float(np.min(r.data["clearance"])) > 0.0


def test_escape_config_errors():
    cfg = compose(["field.escape=vortex"])
    cfg["escape"]["dwell"] = cfg["sim"]["stall_dwell"]
    with pytest.raises(ConfigError, match="escape.dwell"):
        library_params(cfg)
    cfg = compose([])
    cfg["field"]["escape"] = "magic"
    with pytest.raises(ConfigError, match="escape"):
        library_params(cfg)
    cfg = compose([])
    cfg["escape"]["max_activations"] = -1
    with pytest.raises(ConfigError, match="max_activations"):
        library_params(cfg)


def test_escape_state_rejects_none_and_resets():
    with pytest.raises(ConfigError):
        EscapeState("none", P["escape"], TARGET, 1.0, np.empty((0, 2)), math.inf)
    s = EscapeState("random_walk", replace(P["escape"], seed=7), TARGET, 1.0, np.empty((0, 2)), math.inf)
    first = s.rng.uniform()
    s.reset()
    assert s.rng.uniform() == first and s.activations == 0 and s.events == []


def test_controller_with_a_remedy_needs_its_parameters():
    from blfmpc.guidance.controllers import BaselineController

    with pytest.raises(ConfigError, match="field.escape"):
        BaselineController(TARGET, (), paper_field(escape="vortex"), P["speed"], P["baseline"])
