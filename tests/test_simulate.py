"""Tests of blfmpc.sim.simulate: the closed loop of Eq. (1) under Eq. (10), end statuses, the
Lyapunov property of Theorem 1 and the input checks of Scenario, SimSettings and Ellipse."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper import (
    sim,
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
from blfmpc.errors import ConfigError
from blfmpc.guidance.field import guidance, potential
from blfmpc.sim.metrics import run_metrics
from blfmpc.guidance.mpc import MPCParams
from blfmpc.geometry.obstacles import ObstacleSet, elliptic_measure, rectangle_of
from blfmpc.geometry.case import Scenario
from blfmpc.sim.simulate import COLUMNS, simulate

T4_OBS = (paper_ellipse((3.0, 3.0), 2.0, 1.0, R=1.0, K=80.0, sigma=0.25),)
T4 = Scenario((0.0, 0.0, 0.0), (5.0, 6.0), T4_OBS, name="table4")
SIM, MP = paper_sim(), paper_mpc()   # Table 1 / conf values: dt, goal_tol; omega_max, eps_max


def proposed(scenario: Scenario, reading: str = "exact", mpc: MPCParams | None = None,
             params: C.ProposedParams | None = None) -> C.ProposedController:
    return C.ProposedController(scenario.target, scenario.obstacles, paper_field(reading=reading),
                                paper_speed(), params or paper_proposed(), mpc or paper_mpc())


# -- Table 4 -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def t4_run():
    return sim(T4, proposed(T4), paper_sim())


def test_table4_reaches_target_without_collision(t4_run):
    res = t4_run
    d = res.data
    assert res.status == "reached", res.message
    assert res.reached and res.reached_at == pytest.approx(d["t"][-1])
    assert d["d"][-1] <= SIM.goal_tol
    assert np.all(d["clearance"] > 0.0)
    # clearance column is min_i (d_e,i - R_o,i) at the recorded positions
    de = elliptic_measure(d["x"], d["y"], ObstacleSet.of(T4_OBS))[:, 0]
    np.testing.assert_allclose(d["clearance"], de - 1.0, rtol=1e-12, atol=1e-12)
    # V column is Eq. (4) at the recorded positions
    np.testing.assert_allclose(d["V"], potential(d["x"], d["y"], T4.target, ObstacleSet.of(T4_OBS), paper_field()),
                               rtol=1e-12)
    assert d["V"][0] < 80.0  # Theorem 1's condition holds for Table 4
    assert np.all(np.diff(d["t"]) == pytest.approx(SIM.dt))
    assert set(res.frame().columns) == set(COLUMNS) | {"solver_status"}


def test_table4_trajectory_follows_euler_steps(t4_run):
    d = t4_run.data
    dt = SIM.dt
    x1 = d["x"][:-1] + dt * d["v"][:-1] * np.cos(d["psi"][:-1])
    y1 = d["y"][:-1] + dt * d["v"][:-1] * np.sin(d["psi"][:-1])
    p1 = d["psi"][:-1] + dt * d["omega"][:-1]
    np.testing.assert_allclose(d["x"][1:], x1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d["y"][1:], y1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d["psi"][1:], p1, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sampling", ["every_step", "zoh_omega"])
def test_table4_omega_bounded_in_mpc_branch(sampling):
    res = sim(T4, proposed(T4, params=paper_proposed(sampling=sampling)), paper_sim())
    d = res.data
    assert res.status == "reached", res.message
    mpc_rows = d["branch"] == C.BRANCH_MPC
    assert mpc_rows.sum() > 0.5 * len(res)
    assert np.all(np.abs(d["omega"][mpc_rows]) <= MP.omega_max + 1e-9)
    m = run_metrics(res, settle_tol=SETTLE_TOL, eps_max=MP.eps_max, omega_max=MP.omega_max)
    assert m["time_outside_omega_mpc"] == 0.0


def test_table4_zoh_dw_bounded_at_solves_only():
    """sampling="zoh_dw" holds dw and feeds the current omega_G forward, so the bound
    |dw + omega_G| <= omega_max, imposed with omega_G at the solve, holds at the solve rows but
    not in between (omega_G moves during the hold)."""
    res = sim(T4, proposed(T4, params=paper_proposed(sampling="zoh_dw")), paper_sim())
    d = res.data
    assert res.status == "reached", res.message
    solved = d["solve"] != C.SOLVE_NONE
    assert np.all(np.abs(d["omega"][solved]) <= MP.omega_max + 1e-9)
    mpc_rows = d["branch"] == C.BRANCH_MPC
    assert np.max(np.abs(d["omega"][mpc_rows])) > MP.omega_max  # documented, not a bug


def test_unconstrained_mpc_exceeds_the_omega_bound():
    """The bound test above can fail: without constraints the MPC branch asks for more."""
    res = sim(T4, proposed(T4, mpc=paper_mpc(constrained=False)), paper_sim())
    d = res.data
    mpc_rows = d["branch"] == C.BRANCH_MPC
    assert np.max(np.abs(d["omega"][mpc_rows])) > MP.omega_max + 1e-3


def test_table4_exact_reading_v_never_increases(t4_run):
    assert np.max(np.diff(t4_run.data["V"])) <= 1e-9 * t4_run.data["V"][0]


def test_table4_printed_reading_v_increases():
    """The printed Eq. (11) is not -grad V (a = 2): V then does rise, which is what the
    Theorem-1 property test below would catch."""
    res = sim(T4, proposed(T4, reading="printed"), paper_sim())
    assert res.status == "reached"
    assert np.max(np.diff(res.data["V"])) > 1e-3


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_table4_control_dt_holds_inputs(integrator):
    res = sim(T4, proposed(T4), paper_sim(integrator=integrator, control_dt=0.05))
    d = res.data
    assert res.status == "reached", res.message
    n = len(res)
    held = np.arange(n) % 5 != 0
    # inputs are constant over each 5-step hold, and no solve is recorded on held rows
    for k in np.flatnonzero(held):
        assert d["v"][k] == d["v"][k - 1] and d["omega"][k] == d["omega"][k - 1]
    assert np.all(d["solve"][held] == C.SOLVE_NONE)
    assert np.all(np.abs(d["omega"][d["branch"] == C.BRANCH_MPC]) <= MP.omega_max + 1e-9)


def test_stop_at_goal_false_runs_to_t_max():
    res = sim(T4, proposed(T4), paper_sim(t_max=40.0, stop_at_goal=False))
    assert res.status == "reached"
    assert res.data["t"][-1] == pytest.approx(40.0)
    assert res.reached_at is not None and res.reached_at < 35.0
    assert np.min(res.data["d"]) <= SIM.goal_tol


# -- Theorem 1 property ------------------------------------------------------------------------
@st.composite
def single_obstacle_scenarios(draw):
    L = draw(st.floats(4.0, 9.0))
    ang = draw(st.floats(-math.pi, math.pi))
    target = (L * math.cos(ang), L * math.sin(ang))
    s = draw(st.floats(0.3, 0.7))        # where along the start-target segment
    off = draw(st.floats(-1.5, 1.5))     # sideways offset of the centre (m)
    centre = (s * target[0] - off * math.sin(ang), s * target[1] + off * math.cos(ang))
    ell = paper_ellipse(centre, draw(st.floats(0.5, 2.5)), draw(st.floats(0.5, 2.5)), R=1.0,
                  K=draw(st.floats(40.0, 150.0)), sigma=draw(st.floats(0.15, 0.6)))
    psi0 = draw(st.floats(-math.pi, math.pi))
    return (0.0, 0.0, psi0), target, ell


# Tolerance on the step-to-step increase of V. Along the closed loop Vdot = -v d_G cos(e_psiG)
# <= 0 exactly at every sample (v = 0 in the stop-and-turn branch because p_L vanishes at
# |e| >= L = pi/4 = the switch angle, and cos(e) > 0 in the MPC branch). Forward Euler adds the
# second-order term (v dt)^2 u'Hu / 2 (H = Hessian of V), which is positive but in all ~300
# exploratory random scenarios never outweighed the first-order decrease: the largest recorded
# increase was exactly 0. So the only admissible increase is floating-point round-off in V,
# ~1e-16 relative; 1e-9 * V(0) leaves six orders of margin for that while any genuine rise
# (the printed reading gives 1e-2 per step on Table 4) is caught.
DV_TOL_REL = 1e-9


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
@settings(deadline=None, max_examples=15)
@given(sc=single_obstacle_scenarios())
def test_theorem1_no_collision_and_v_nonincreasing(sc):
    start, target, ell = sc
    obs = ObstacleSet.of([ell])
    # start and target outside the safety set, with a margin
    assume(elliptic_measure(start[0], start[1], obs)[0] > 1.05 * ell.R)
    assume(elliptic_measure(target[0], target[1], obs)[0] > 1.05 * ell.R)
    V0 = float(potential(start[0], start[1], target, obs, paper_field()))
    assume(V0 < ell.K)  # Theorem 1's condition V(0) < K_o
    scenario = Scenario(start, target, (ell,))
    res = sim(scenario, proposed(scenario), paper_sim(t_max=40.0))
    d = res.data
    assert res.status in ("reached", "stalled", "timeout"), res.message
    assert res.status != "collision"
    assert np.all(d["clearance"] > 0.0)
    assert d["V"][0] == pytest.approx(V0, rel=1e-12)
    max_dV = float(np.max(np.diff(d["V"]))) if len(res) > 1 else 0.0
    assert max_dV <= DV_TOL_REL * max(1.0, V0), (max_dV, res.message)
    assert np.all(d["V"] < ell.K)  # so d_e > R_o can never be reached


# -- statuses ----------------------------------------------------------------------------------
def test_local_minimum_stalls_well_before_t_max():
    """Target straight behind a wall-like ellipse (b > a) on the x axis, start heading along
    it: by symmetry y stays 0, and the vehicle stops at a local minimum of V in front of it
    (a minimum, not a saddle, because the wall's width makes V curve up sideways too)."""
    ell = paper_ellipse((4.0, 0.0), 1.0, 2.5)
    sc = Scenario((0.0, 0.0, 0.0), (8.0, 0.0), (ell,))
    res = sim(sc, proposed(sc), paper_sim(t_max=60.0))
    d = res.data
    assert res.status == "stalled", res.message
    assert d["t"][-1] < 20.0
    assert np.all(d["y"] == 0.0)
    x_end = d["x"][-1]
    assert 0.5 < x_end < 4.0 - 1.0  # in front of the obstacle, far from the target
    g, J = guidance(x_end, 0.0, sc.target, ObstacleSet.of([ell]), paper_field())
    assert np.hypot(*g) < 1e-2                          # a stationary point of V ...
    assert np.all(np.linalg.eigvalsh(-0.5 * (J + J.T)) > 0.0)  # ... with Hessian -J > 0
    assert d["d"][-1] > 4.0


def test_saddle_does_not_count_as_stall():
    """In front of a circular obstacle the stationary point on the axis is a saddle of V: the
    run sits there by symmetry but is not reported as stalled (it would leave it if perturbed)."""
    ell = paper_ellipse((4.0, 0.0), 1.5, 1.5)
    sc = Scenario((0.0, 0.0, 0.0), (8.0, 0.0), (ell,))
    res = sim(sc, proposed(sc), paper_sim(t_max=15.0))
    assert res.status == "timeout", res.message
    d = res.data
    g, J = guidance(d["x"][-1], d["y"][-1], sc.target, ObstacleSet.of([ell]), paper_field())
    assert np.hypot(*g) < 1e-2 and np.linalg.det(J) < 0.0  # saddle: eigenvalues of both signs


def test_tiny_t_max_times_out():
    res = sim(T4, proposed(T4), paper_sim(t_max=1.0))
    assert res.status == "timeout"
    assert len(res) == round(1.0 / SIM.dt) + 1 and res.data["t"][-1] == pytest.approx(1.0)
    assert res.reached_at is None


def test_collision_status_with_a_blind_controller():
    """A controller that ignores the obstacle drives through it: status collision."""
    class Straight(C.BaselineController):
        def control(self, t, state):
            c = super().control(t, state)
            return c._replace(v=0.5, omega=0.0)

    sc = Scenario((0.0, 3.0, 0.0), (8.0, 3.0), T4_OBS)
    ctl = Straight(sc.target, sc.obstacles, paper_field(), paper_speed(), paper_baseline())
    res = sim(sc, ctl, paper_sim(t_max=20.0))
    assert res.status == "collision"
    # judged against the physical rectangle: the run ends at the first row inside it ...
    dist = sc.world.distance(res.data["x"], res.data["y"])
    assert dist[-1] == 0.0 and np.all(dist[:-1] > 0.0)
    assert res.data["x"][-1] == pytest.approx(3.0 - 2.0 / math.sqrt(2.0), abs=0.5 * SIM.dt + 1e-9)
    # ... not when the model's safety ellipse (which contains the rectangle) was entered
    assert np.any(res.data["clearance"][:-1] <= 0.0)


def test_collision_is_judged_against_the_world_for_both_methods():
    """The same straight path collides at the same row whether the controller models the
    rectangle by its equivalent ellipse (proposed) or by its equivalent circle (baseline):
    collision is a property of the world, not of the model."""
    from blfmpc.geometry.obstacles import circle_for

    def straight(cls):
        class Straight(cls):
            def control(self, t, state):
                return super().control(t, state)._replace(v=0.5, omega=0.0)
        return Straight

    ell = T4_OBS[0]
    circ = circle_for(ell, "rectangle", "scaled")
    rows = {}
    for name, cls, model, extra in (("proposed", C.ProposedController, ell, (paper_proposed(), paper_mpc())),
                                    ("baseline", C.BaselineController, circ, (paper_baseline(),))):
        sc = Scenario((0.0, 3.3, 0.0), (8.0, 3.3), (model,), rectangles=(rectangle_of(ell),))
        ctl = straight(cls)(sc.target, sc.obstacles, paper_field(), paper_speed(), *extra)
        res = sim(sc, ctl, paper_sim(t_max=20.0))
        assert res.status == "collision", name
        first_model_violation = int(np.flatnonzero(res.data["clearance"] <= 0.0)[0])
        rows[name] = (len(res), first_model_violation)
    assert rows["proposed"][0] == rows["baseline"][0]
    assert rows["proposed"][1] != rows["baseline"][1]      # the models disagree, the world does not


def test_diverged_status_on_nonfinite_input():
    class Broken(C.BaselineController):
        def control(self, t, state):
            c = super().control(t, state)
            return c._replace(omega=math.nan) if t >= 0.5 else c

    ctl = Broken(T4.target, T4.obstacles, paper_field(), paper_speed(), paper_baseline())
    res = sim(T4, ctl, paper_sim())
    assert res.status == "diverged"
    assert res.data["t"][-1] == pytest.approx(0.5)


def test_diverged_status_on_nonfinite_state_keeps_only_written_rows():
    """Finite but huge inputs overflow the state; the run ends ``diverged`` and the table holds
    only the rows that were written (no row of NaNs at the end)."""
    class Runaway(C.BaselineController):
        def control(self, t, state):
            c = super().control(t, state)
            return c._replace(v=1.7e308, omega=0.0) if t >= 0.5 else c

    ctl = Runaway(T4.target, T4.obstacles, paper_field(), paper_speed(), paper_baseline())
    res = sim(T4, ctl, paper_sim())
    assert res.status == "diverged" and "non-finite state" in res.message
    assert np.all(np.isfinite(res.data["t"])) and len(res) == res.frame().shape[0]
    assert res.data["t"][-1] > 0.5


# -- input checks ------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, key", [
    ({"dt": 0.0}, "dt"), ({"dt": -0.01}, "dt"), ({"dt": math.nan}, "dt"),
    ({"control_dt": 0.015}, "control_dt"), ({"control_dt": 0.005}, "control_dt"),
    ({"control_dt": 0.0}, "control_dt"), ({"t_max": 0.0}, "t_max"), ({"t_max": 0.001}, "t_max"),
    ({"goal_tol": 0.0}, "goal_tol"), ({"integrator": "rk45"}, "integrator"),
    ({"stall_dwell": -1.0}, "stall_dwell"), ({"stop_at_goal": "yes"}, "stop_at_goal"),
])
def test_sim_settings_rejects(kwargs, key):
    with pytest.raises(ConfigError, match=rf"^{key} = ") as info:
        paper_sim(**kwargs)
    assert info.value.key == key


def test_sim_settings_accepts_multiples():
    assert paper_sim(dt=0.01, control_dt=0.2).hold_steps == 20
    assert paper_sim(dt=0.1, control_dt=0.3).hold_steps == 3
    assert paper_sim().hold_steps == 1


@pytest.mark.parametrize("start, target, key", [
    ((3.0, 3.0, 0.0), (5.0, 6.0), "start"),
    ((4.9, 3.0, 1.0), (5.0, 6.0), "start"),
    ((0.0, 0.0, 0.0), (3.5, 3.5), "target"),
    ((0.0, 0.0, 0.0), (5.0, 3.0), "target"),   # on the boundary d_e = R_o
])
def test_scenario_rejects_points_inside_an_obstacle(start, target, key):
    with pytest.raises(ConfigError, match=rf"^{key} = .*inside the safety set"):
        Scenario(start, target, T4_OBS)


@pytest.mark.parametrize("start, target, key", [
    ((0.0, 0.0), (5.0, 6.0), "start"), ((0.0, 0.0, math.inf), (5.0, 6.0), r"start\[2\]"),
    ((0.0, 0.0, 0.0), (5.0,), "target"), ((0.0, 0.0, 0.0), (5.0, math.nan), r"target\[1\]"),
])
def test_scenario_rejects_malformed_points(start, target, key):
    with pytest.raises(ConfigError, match=rf"^{key} = "):
        Scenario(start, target, ())


@pytest.mark.parametrize("kwargs, key", [
    ({"a": 0.0}, "a"), ({"a": -2.0}, "a"),
    ({"b": 0.0}, "b"), ({"b": -1.0}, "b"),
    ({"sigma": 0.0}, "sigma"), ({"sigma": -0.25}, "sigma"),
    ({"K": 0.0}, "K"), ({"K": -80.0}, "K"),
    ({"R": 0.0}, "R"), ({"R": -1.0}, "R"),
    ({"a": "two"}, "a"), ({"K": math.inf}, "K"),
])
def test_bad_ellipse_parameters(kwargs, key):
    base = {"center": (3.0, 3.0), "a": 2.0, "b": 1.0, "R": 1.0, "K": 80.0, "sigma": 0.25}
    base.update(kwargs)
    with pytest.raises(ConfigError, match=rf"^{key} = ") as info:
        paper_ellipse(**base)
    assert info.value.key == key



def test_a_vehicle_at_rest_is_tested_for_collision_once(monkeypatch):
    """A vehicle that stops (v = 0) where its free radius is used up keeps its position bit for
    bit: the loop tests it against the world once there, not at every row, and then drives on
    into the obstacle, where the full test stops it (status collision) at the row a loop testing
    every row would. The hull (footprint 0.203 m) rests off a square's corner at (0.2, 0.05) from
    it, 0.206 m away, where the edge lines and the bounding circle bound the distance by 0.2 m:
    its free radius is used up."""
    from blfmpc.geometry.world import ConvexPolygon, World
    from blfmpc.plants import Unicycle

    calls = []
    real = World.collides
    monkeypatch.setattr(World, "collides", lambda self, x, y, r=0.0: calls.append((x, y)) or real(self, x, y, r))

    class Hull(Unicycle):
        footprint_radius = 0.203

    class RestThenGo(C.BaselineController):
        def control(self, t, state):
            return super().control(t, state)._replace(v=0.0 if t < 1.0 - 1e-9 else 0.5, omega=0.0)

    world = World((1.2, 1.05, math.atan2(-0.05, -0.2)), (8.0, 8.0),
                  (ConvexPolygon(((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))),))
    assert world.free_radius(1.2, 1.05) - Hull.footprint_radius <= 0.0 < float(world.distance(1.2, 1.05)[0]) - 0.203
    ctl = RestThenGo(world.target, (), paper_field(), paper_speed(), paper_baseline())
    res = simulate(world, Hull(), ctl, paper_sim(t_max=5.0))
    assert res.status == "collision"
    x, y = res.data["x"], res.data["y"]
    rest = res.data["t"] < 1.0 - 1e-9
    assert rest.sum() == 100 and len(set(zip(x[rest], y[rest]))) == 1
    assert calls.count((float(x[0]), float(y[0]))) == 1
    dist = world.distance(x, y)
    assert dist[-1] <= 0.203 and np.all(dist[:-1] > 0.203)   # stopped at the first row within the footprint
