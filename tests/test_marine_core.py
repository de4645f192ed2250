"""The marine plant inside the core (issue 12): plant=marine through blfmpc.pipeline.config and the real
simulate, the hull's footprint in the collision rule, the safety sets enlarged by the hull's
radius, the marine metrics on a hand-made trajectory, and the new config keys' errors."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from blfmpc.pipeline.config import build, compose, inflated
from blfmpc.errors import ConfigError
from blfmpc.plants.marine import MarineInnerLoop, MarinePlant, marine_params
from blfmpc.sim.metrics import cross_track, run_metrics
from blfmpc.plants import PLANTS
from blfmpc.sim.simulate import SimResult, simulate
from blfmpc.geometry.world import Circle, World, rectangle
from blfmpc.pipeline.marine_grid import deadzone_section, grid_points, run_id
from tests.paper import paper_sim

CFG = compose(["plant=marine"])
SECTION = CFG["marine"]


def _plant(**changes):
    s = copy.deepcopy(SECTION)
    for k, v in changes.items():
        s[k] = v
    p = marine_params(s)
    return MarinePlant(p), MarineInnerLoop(p)


class _Constant:
    """A controller that commands a constant (v, omega) from the plant's (x, y, psi)."""

    measurement_names = ("x", "y", "psi")
    diagnostic_names = ()

    def __init__(self, v, omega):
        self.cmd = (v, omega)

    def reset(self):
        pass

    def step(self, t, m):  # noqa: ARG002
        assert m.shape == (3,)
        return self.cmd, ()


def test_plant_marine_composes_registers_and_builds_a_runspec():
    assert PLANTS["marine"] is MarinePlant
    # one convention: the plant group names the plant, its registry entry names its section
    assert CFG["plant"] == {"name": "marine"} and PLANTS.entry("marine").section == "marine"
    runs, _ = build(compose(["+exp=table6", "plant=marine", "marine.current.speed=0.1"]))
    plant, loop = runs[0].make_plant()
    assert isinstance(plant, MarinePlant) and isinstance(loop, MarineInnerLoop)
    assert plant.params.current.speed == 0.1   # the override of the marine section reaches the plant


def test_constant_command_is_tracked_through_simulate_and_logged():
    """Still water, no dead zone: after a 20 s transient the surge speed and yaw rate are
    within 1 % of the command (a circle of radius v/omega = 4 m); v_cmd/omega_cmd are logged."""
    plant, loop = _plant()
    world = World((0.0, 0.0, 0.0), (100.0, 100.0), ())
    res = simulate(world, plant, _Constant(0.4, 0.1), paper_sim(t_max=40.0), inner_loop=loop)
    d = res.data
    assert res.status == "timeout"
    assert {"surge", "sway", "yaw_rate", "n_port", "n_stbd", "n_port_cmd", "n_stbd_cmd", "v_cmd", "omega_cmd"} <= set(d)
    assert np.all(d["v_cmd"] == 0.4) and np.all(d["omega_cmd"] == 0.1)
    late = d["t"] >= 20.0
    assert np.max(np.abs(d["surge"][late] - 0.4)) < 0.004
    assert np.max(np.abs(d["yaw_rate"][late] - 0.1)) < 0.001
    # the turning circle: speed over ground / yaw rate ~ 4 m (sway adds a little)
    sog = np.hypot(np.gradient(d["x"], d["t"]), np.gradient(d["y"], d["t"]))[late]
    assert np.mean(sog) / 0.1 == pytest.approx(4.0, rel=0.02)


def test_collision_is_judged_with_the_hull_footprint():
    """Straight at a circle of radius 1 at x = 8: the run ends when the footprint disc touches
    it, i.e. the centre at 8 - 1 - r (within one step), with r = the configured radius."""
    world = World((0.0, 0.0, 0.0), (20.0, 0.0), (Circle((8.0, 0.0), 1.0),))
    for r in (None, 0.5):
        plant, loop = _plant(footprint_radius=r)
        res = simulate(world, plant, _Constant(0.5, 0.0), paper_sim(t_max=60.0), inner_loop=loop)
        assert res.status == "collision"
        radius = plant.footprint_radius
        assert radius == pytest.approx(0.5 * math.hypot(2.0, 1.08) if r is None else 0.5)
        gap = 8.0 - 1.0 - res.data["x"]
        assert gap[-1] <= radius < gap[-2]


def test_safety_sets_are_built_around_the_hull_inflated_shapes():
    """Table 4 on the marine plant: the physical rectangle is unchanged, the proposed ellipse's
    safety semi-axes grow by sqrt(2) r (the paper ellipse of the rectangle grown by r), the
    baseline circle is the circle of that grown rectangle; the unicycle's models are untouched."""
    r = 0.5 * math.hypot(2.0, 1.08)
    uni = {m: s for m, s in ((s.method, s) for s in build(compose(["+exp=table6"]))[0])}
    sea = {m: s for m, s in ((s.method, s) for s in build(compose(["+exp=table6", "plant=marine"]))[0])}
    assert sea["proposed"].world == uni["proposed"].world
    a0, b0 = float(uni["proposed"].models.a[0]), float(uni["proposed"].models.b[0])
    assert float(sea["proposed"].models.a[0]) == pytest.approx(a0 + math.sqrt(2) * r)
    assert float(sea["proposed"].models.b[0]) == pytest.approx(b0 + math.sqrt(2) * r)
    hw, hh = a0 / math.sqrt(2) + r, b0 / math.sqrt(2) + r
    assert float(sea["baseline"].models.a[0]) == pytest.approx(math.hypot(hw, hh), rel=1e-9) or \
        float(sea["baseline"].models.a[0]) > float(uni["baseline"].models.a[0])
    off = build(compose(["+exp=table6", "plant=marine", "marine.safety_radius=0.0"]))[0]
    assert float(off[0].models.a[0]) == a0


def test_inflated_polygon_contains_the_minkowski_sum_with_edges_at_distance_r():
    tri = rectangle((0.0, 0.0), 1.0, 0.5, angle=0.4)
    grown, _ = inflated(tri, None, 0.3)
    g = Polygon(grown.vertices)
    mink = Polygon(tri.vertices).buffer(0.3, quad_segs=64)
    assert g.buffer(1e-9).contains(mink)
    for p, q in zip(grown.vertices, grown.vertices[1:] + grown.vertices[:1]):   # each edge is r from the shape
        mid = Point(0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]))
        assert Polygon(tri.vertices).distance(mid) == pytest.approx(0.3, abs=1e-9)
    c, _ = inflated(Circle((1.0, 2.0), 1.0), None, 0.3)
    assert c.radius == pytest.approx(1.3)


def test_table5_target_is_inside_the_baselines_inflated_circle_not_the_ellipse():
    """A finding, pinned: with the Otter's 1.14 m radius the Table 5 target lies inside [11]'s
    circle around obstacle 4, so the baseline cannot be posed; the ellipses can."""
    build(compose(["+exp=table5", "plant=marine", "experiment.methods=[proposed]"]))
    with pytest.raises(ConfigError, match="safety set of obstacle 3"):
        build(compose(["+exp=table5", "plant=marine", "experiment.methods=[baseline]"]))


def test_marine_metrics_on_a_hand_made_trajectory():
    """A hull moving along y = 1 (the start-target line is y = 0) with both shafts at 50 rad/s
    for 10 s, then the port command at n_max for the last 2 s: cross-track 1 m; thrust
    k 50^2 x 10 s per propeller; 2 s saturated."""
    plant, _ = _plant()
    pr = plant.params.propeller
    dt, n = 0.01, 1001
    t = np.arange(n) * dt
    data = {"t": t, "x": 0.5 * t, "y": np.ones(n), "psi": np.zeros(n), "surge": np.full(n, 0.5),
            "sway": np.where(t < 5.0, 0.1, -0.2), "yaw_rate": np.zeros(n), "n_port": np.full(n, 50.0),
            "n_stbd": np.full(n, -50.0), "n_port_cmd": np.where(t >= 8.0 - 1e-9, pr.n_max, 50.0),
            "n_stbd_cmd": np.full(n, -50.0), "v_cmd": np.full(n, 0.5), "omega_cmd": np.zeros(n),
            "d": np.hypot(10.0 - 0.5 * t, 1.0)}
    world = World((0.0, 0.0, 0.0), (10.0, 0.0), ())
    res = SimResult(data, {}, "timeout", "", world, paper_sim(t_max=10.0), plant=plant)
    m = run_metrics(res, settle_tol=0.05)
    assert m["cross_track_max_m"] == pytest.approx(1.0) and m["cross_track_mean_m"] == pytest.approx(1.0)
    assert m["thrust_port_Ns"] == pytest.approx(pr.k_forward * 2500.0 * 10.0)
    assert m["thrust_stbd_Ns"] == pytest.approx(pr.k_reverse * 2500.0 * 10.0)
    assert m["time_saturated_s"] == pytest.approx(2.0)
    assert m["max_abs_sway"] == pytest.approx(0.2) and m["max_abs_yaw_rate"] == 0.0
    uni = SimResult({k: data[k] for k in ("t", "x", "y", "psi", "d")} | {"v": data["v_cmd"], "omega": data["omega_cmd"]},
                    {}, "timeout", "", world, paper_sim(t_max=10.0))
    assert not any(k.startswith(("cross_track", "thrust")) for k in run_metrics(uni, settle_tol=0.05))


def test_cross_track_is_signed_left_positive_and_rotation_invariant():
    ct, along = cross_track(np.array([1.0, 1.0]), np.array([2.0, 0.0]), (0.0, 0.0), (2.0, 2.0))
    assert ct == pytest.approx([1 / math.sqrt(2), -1 / math.sqrt(2)])
    assert along == pytest.approx([3 / math.sqrt(2), 1 / math.sqrt(2)])


def test_dead_zone_width_keeps_the_full_range_and_the_grid_expands():
    dz = deadzone_section(0.2, -100.0, 110.0)
    assert dz["b_left"] == -20.0 and dz["b_right"] == 22.0
    assert dz["m_right"] * (110.0 - 22.0) == pytest.approx(110.0)
    assert dz["m_left"] * (-100.0 + 20.0) == pytest.approx(-100.0)
    pts = grid_points({"tables": ["table4"], "current_speed": [0.0, 0.1], "current_direction_deg": [0.0, 90.0],
                       "deadzone_width": [0.0, 0.1], "jobs": 1})
    assert len(pts) == 2 * (1 + 2)
    assert run_id("table4", "proposed", pts[1]) == "table4__proposed__Vc0.1_dir000__dz00"


@pytest.mark.parametrize("override,key,rule", [
    ("marine.safety_radius=-0.5", "marine.safety_radius", "must be >= 0"),
    ("marine.hull.mass=-1.0", "marine.hull.mass", "must be > 0"),
    ("marine.current.speed=.nan", "marine.current.speed", "must be a number"),   # Any section: Hydra passes text
])
def test_bad_marine_values_are_config_errors_at_build(override, key, rule):
    with pytest.raises(ConfigError) as err:
        build(compose(["+exp=table4", "plant=marine", override]))
    assert err.value.key == key and rule in str(err.value)


@pytest.mark.parametrize("grid,key", [
    ({"current_speed": [-0.1]}, "experiment.grid.current_speed[0]"),
    ({"deadzone_width": [1.0]}, "experiment.grid.deadzone_width[0]"),
    ({"current_direction_deg": []}, "experiment.grid.current_direction_deg"),
    ({"jobs": 0}, "experiment.grid.jobs"),
    ({"colour": 1}, "experiment.grid.colour"),
])
def test_bad_grid_values_name_their_key(grid, key):
    base = {"tables": ["table4"], "current_speed": [0.0], "current_direction_deg": [0.0], "deadzone_width": [0.0],
            "jobs": 1}
    with pytest.raises(ConfigError) as err:
        grid_points({**base, **grid})
    assert err.value.key == key


def test_run_py_refuses_the_grid_experiment():
    from blfmpc.pipeline.tables import check

    with pytest.raises(ConfigError) as err:
        check(compose(["+exp=marine"]), overrides=["+exp=marine"])
    assert err.value.key == "experiment.grid"


def _row(table, method, V, d, status, **kw):
    m = {"table": table, "method": method, "V_c": V, "dir_deg": d, "dz": 0.0, "status": status,
         "reached": status == "reached", "final_distance": 0.05 if status == "reached" else 0.3, "path_length": 10.0,
         "tv_omega": 5.0, "S_rest": 1.0, "time_outside_omega_mpc": 0.0, "time_outside_omega": 1.0,
         "time_saturated_s": 2.0, "max_abs_omega": 3.0, "max_abs_yaw_rate": 0.3, "drift_vs_still_m": 0.0,
         "cross_track_max_m": 1.0}
    m.update(kw)
    return m


def test_marine_section_verdicts_on_a_hand_made_grid():
    """Two reached pairs where the proposed method has the shorter path, lower S and smoother
    omega, and one grid point only the ellipse can pose: every Table 8 row is decided from
    these numbers."""
    from blfmpc.pipeline.report_marine import marine_section

    runs = {"a": _row("t", "proposed", 0.0, None, "reached", path_length=9.0, S_rest=0.5, tv_omega=2.0),
            "b": _row("t", "baseline", 0.0, None, "reached"),
            "c": _row("t", "proposed", 0.1, 0.0, "reached", path_length=9.0, S_rest=0.5, tv_omega=2.0),
            "d": _row("t", "baseline", 0.1, 0.0, "reached"),
            "e": _row("u", "proposed", 0.0, None, "timeout"),
            "f": {"table": "u", "method": "baseline", "V_c": 0.0, "dir_deg": None, "dz": 0.0, "status": "infeasible",
                  "reached": False}}
    doc = {"grid": {"current_speed": [0.0, 0.1], "current_direction_deg": [0.0], "deadzone_width": [0.0]}, "runs": runs}
    text = "\n".join(marine_section(doc))
    assert "(a) only the ellipse 1, only the circle 0; (b) proposed 2/2, baseline 2/2; (c) proposed shorter in 2/2" in text
    assert "survives (3 of 3 in its favour)" in text
    assert "proposed lower in 2/2 pairs (median 0.50 vs 1.00)" in text
    assert "| proposed | 0 % | 1/2 | 1/1 |" in text and "| baseline | 0 % | 1/2 | 1/1 |" in text
    assert "Not posed: u with baseline" in text
    assert marine_section(None)[-2].startswith("Not run")


# ----------------------------------------------------------------------------------------
# issue 21: the diagnosis of where a run ended
# ----------------------------------------------------------------------------------------
SP = {"v_max": 0.5, "K_u": 1.0, "r_o": 1.0, "goal_tol": 0.05}


@pytest.mark.parametrize("V_c, expected", [(0.1, 0.2027326), (0.2, 0.4236489), (0.3, 0.6931472)])
def test_standoff_distance_is_where_the_speed_law_equals_the_current(V_c, expected):
    """d* from the hand-evaluated atanh (atanh(0.2) = 0.2027326, atanh(0.6) = ln 2 = 0.6931472), and
    Eq. (10)'s command at d* (p_L = 1, d_G = r_o d) equals the current: an independent forward check."""
    from blfmpc.guidance.controllers import SpeedParams, speed_law
    from blfmpc.pipeline.report_marine import standoff_distance

    d = standoff_distance(V_c, **{k: SP[k] for k in ("v_max", "K_u", "r_o")})
    assert d == pytest.approx(expected, abs=1e-7)
    assert speed_law(0.0, SP["r_o"] * d, SpeedParams(K_u=1.0, v_max=0.5, n=2.0, L=math.pi / 4)) == pytest.approx(V_c, rel=1e-12)
    assert standoff_distance(0.5, 0.5, 1.0, 1.0) == math.inf and standoff_distance(0.0, 0.5, 1.0, 1.0) == 0.0


@pytest.mark.parametrize("m, cause", [
    ({"status": "reached", "reached": True, "V_c": 0.3}, "reached"),
    ({"status": "infeasible", "reached": False, "V_c": 0.0}, "not posed"),
    ({"status": "collision", "reached": False, "V_c": 0.3, "final_to_target_equilibrium": 0.0}, "collision"),
    # Table 4 still water: the hull parks 0.05 m from a rest point 0.72 m off P_T
    ({"status": "timeout", "reached": False, "V_c": 0.0, "final_to_target_equilibrium": 0.05,
      "target_equilibrium_offset": 0.72}, "displaced equilibrium"),
    # Table 6 under 0.1 m/s: rest point on P_T, the hull held 0.1 m off (< d* = 0.203 + 0.15)
    ({"status": "timeout", "reached": False, "V_c": 0.1, "final_to_target_equilibrium": 0.1,
      "target_equilibrium_offset": 0.02}, "current stand-off"),
    ({"status": "timeout", "reached": False, "V_c": 0.1, "final_to_target_equilibrium": 0.36,
      "target_equilibrium_offset": 0.02}, "trap or elsewhere"),
    # Table 5: stalled 13 m from the rest point
    ({"status": "stalled", "reached": False, "V_c": 0.0, "final_to_target_equilibrium": 13.4,
      "target_equilibrium_offset": 1.81}, "trap or elsewhere"),
])
def test_diagnose_hand_made_runs(m, cause):
    from blfmpc.pipeline.report_marine import diagnose

    assert diagnose(m, SP) == cause


def test_arm_lines_count_reach_collisions_and_the_target_on_a_hand_made_grid():
    """Two arms on two tables: rates over the posed runs only, collisions counted, the >= 90 %,
    0-collision target judged, and the per-table cells."""
    from blfmpc.pipeline.report_marine import arm_lines

    def run(method, table, status, t=120.0):
        return {"method": method, "table": table, "status": status, "reached": status == "reached", "V_c": 0.3,
                "dir_deg": 0.0, "dz": 0.0, "duration": t, "final_to_target_equilibrium": 5.0, "target_equilibrium_offset": 0.0}
    runs = {f"r{i}": run("robust_all", "table6", "reached") for i in range(9)}
    runs["x"] = run("robust_all", "table4", "infeasible")
    runs["y"] = run("robust_all", "table4", "reached")
    runs.update({f"p{i}": run("proposed", "table6", "reached") for i in range(9)})
    runs["c"] = run("proposed", "table4", "collision", 6.5)
    L = arm_lines(runs, SP)
    rows = [line for line in L if line.startswith("| robust_all |")]
    assert "| 11 | 1 | 10/10 (100 %) | 0 | yes |" in rows[0]
    prow = [line for line in L if line.startswith("| proposed |")][0]
    assert "| 10 | 0 | 9/10 (90 %) | 1 | no |" in prow
    assert "| robust_all | 1/1 | 9/9 |" in rows[1]
    assert not any(line.startswith("Collisions of the robust arms") for line in L)   # the paper's method's collision is not one
