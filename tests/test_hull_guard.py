"""Issue 21's guard parts of the robust variant on the hull (arm ``robust_all_guard``), each a
config option that is off by default:

- ``marine.robust.reverse_hold`` (blfmpc.plants.marine.hold_heading): the hand table of the two
  alignments, and a hull told to stop in a following current (the Table 5/6 collisions of
  docs/marine.md) that with it stays aligned with the current and drifts a few cm, against more
  than a metre sideways without it;
- ``speed.turn_limit`` (blfmpc.guidance.controllers.turn_feasible_speed): the cut speed gives a
  guidance turn rate of exactly the limit by Eqs. (12)-(13) evaluated again at that speed, and a
  controller with it never asks for a faster one;
- ``escape.progress_window`` (blfmpc.guidance.escape.progress_stalled): an episode starts exactly
  when a window passes without ``release`` m of progress (a vehicle circling in a trap), never
  for a vehicle that approaches P_T, nor within ``release`` of the rest point;
- off, each key is left out of the recorded view (params.json, the benchmark's results id).
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import pytest

from blfmpc.errors import ConfigError
from blfmpc.guidance.controllers import ProposedController, SpeedParams, turn_feasible_speed
from blfmpc.guidance.escape import EscapeParams, EscapeState, progress_stalled
from blfmpc.guidance.field import heading_rate_xy
from blfmpc.pipeline.config import build, compose, library_params, recorded_view
from blfmpc.plants.marine import MarineInnerLoop, MarinePlant, hold_heading, marine_params
from paper import P, paper_ellipse

SECTION = compose()["marine"]


# ----------------------------------------------------------------------------------------
# reverse_hold
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("psi_w, psi, expected", [
    (0.0, 0.3, 0.0),                    # bow first: 0.3 rad away, stern first 2.84
    (0.0, 2.0, math.pi),                # stern first: 1.14 rad away, bow first 2.0
    (-2.36, 0.37, 0.78159265),          # Table 6's stop: the bow 2.73 rad from into-the-current, the stern 0.42
    (1.0, 1.0 + 0.5 * math.pi, 1.0),    # a tie: bow first
    (3.0, -3.0, 3.0),                   # across the +-pi cut: 0.28 rad, bow first
])
def test_hold_heading_is_the_nearer_alignment(psi_w, psi, expected):
    assert hold_heading(psi_w, psi) == pytest.approx(expected, abs=1e-8)


def _stop_in_current(reverse_hold: bool, T: float = 10.0, dt: float = 0.01, psi0: float = 0.4):
    """The hull heading psi0 = 0.4 rad off a 0.3 m/s current along x (Table 6's stop: 0.42 rad),
    drifting with the water (nu_r = 0), the observer already at the current, told v = 0,
    omega = 0 (the stop of the stop-and-turn branch): RK4 of the plant, the inner loop called
    every step. Returns (largest distance from the start (m), largest |heading - psi0| (rad))."""
    s = copy.deepcopy(SECTION)
    s["robust"].update(observer=True, reverse_hold=reverse_hold)
    s["current"].update(speed=0.3, direction=0.0)
    p = marine_params(s)
    plant, loop = MarinePlant(p), MarineInnerLoop(p)
    x = plant.initial_state((0.0, 0.0, psi0))
    x[4], x[5] = 0.3 * math.cos(psi0), -0.3 * math.sin(psi0)   # surge, sway over ground = the current's
    loop.observer.c_x = 0.3
    drift = turn = 0.0
    for i in range(int(round(T / dt))):
        t = i * dt
        u = loop.inputs(t, x, (0.0, 0.0))
        k1 = plant.rhs(t, x, u)
        k2 = plant.rhs(t + dt / 2, x + dt / 2 * k1, u)
        k3 = plant.rhs(t + dt / 2, x + dt / 2 * k2, u)
        k4 = plant.rhs(t + dt, x + dt * k3, u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        drift = max(drift, math.hypot(x[0], x[1]))
        turn = max(turn, abs(math.remainder(x[3] - psi0, 2 * math.pi)))
    return drift, turn


def test_reverse_hold_keeps_a_stopped_hull_aligned_with_a_following_current():
    """Without reverse_hold the hull turns its bow into the current (pi - 0.4 = 2.74 rad at the
    yaw-rate limit, about 10 s) while the current carries it off; with it the hull turns its
    stern into the current (0.4 rad) and backs against it."""
    drift_off, turn_off = _stop_in_current(False)
    drift_on, turn_on = _stop_in_current(True)
    assert turn_off > 2.5 and turn_on < 0.45        # measured: 2.66 and 0.40 rad
    assert drift_off > 1.5 and drift_on < 0.35      # measured: 1.96 and 0.28 m


def test_reverse_hold_must_be_a_bool():
    s = copy.deepcopy(SECTION)
    s["robust"]["reverse_hold"] = 1
    with pytest.raises(ConfigError, match="reverse_hold"):
        marine_params(s)


def test_reverse_hold_without_the_observer_is_refused():
    """reverse_hold picks its end from the observer's through-water command: without the observer
    it would be silently inert, so the section is refused with a one-line rule naming both keys."""
    s = copy.deepcopy(SECTION)
    s["robust"]["reverse_hold"], s["robust"]["observer"] = True, False
    with pytest.raises(ConfigError, match=r"marine\.robust\.reverse_hold = True: needs marine\.robust\.observer = true"):
        marine_params(s)
    s["robust"]["observer"] = True
    assert marine_params(s).robust.reverse_hold is True


# ----------------------------------------------------------------------------------------
# turn_limit
# ----------------------------------------------------------------------------------------
def test_turn_feasible_speed_gives_the_limit_by_eqs_12_13_again():
    rng = np.random.default_rng(3)
    for _ in range(200):
        gx, gy, jxx, jxy, jyx, jyy = rng.normal(size=6) * 3.0
        psi, v, lim = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.5), rng.uniform(0.05, 0.5)
        w = heading_rate_xy(gx, gy, jxx, jxy, jyx, jyy, v, psi)
        v2, w2 = turn_feasible_speed(v, w, lim)
        again = heading_rate_xy(gx, gy, jxx, jxy, jyx, jyy, v2, psi)    # Eqs. (12)-(13) at the cut speed
        assert again == pytest.approx(w2, rel=1e-12, abs=1e-15)
        if abs(w) <= lim:
            assert (v2, w2) == (v, w)
        else:
            assert abs(w2) == pytest.approx(lim, rel=1e-12) and 0.0 <= v2 < v


def test_a_controller_with_turn_limit_never_asks_for_a_faster_guidance_turn():
    obs = [paper_ellipse((4.0, 4.0), 2.0, 1.0)]
    sp = replace(P["speed"], turn_limit=0.2)
    off = ProposedController((9.0, 9.0), obs, P["field"], P["speed"], P["proposed"], P["mpc"])
    on = ProposedController((9.0, 9.0), obs, P["field"], sp, P["proposed"], P["mpc"])
    cut = 0
    for x in np.linspace(1.0, 7.0, 7):
        for y in np.linspace(1.5, 6.5, 6):
            psi = off.control(0.0, np.array([x, y, 0.0])).psi_G + 0.1   # heading near the guidance: v > 0
            a, b = off.control(0.0, np.array([x, y, psi])), on.control(0.0, np.array([x, y, psi]))
            assert abs(b.omega_G) <= 0.2 + 1e-12 and b.v <= a.v
            if abs(a.omega_G) > 0.2:
                cut += 1
                assert b.v == pytest.approx(a.v * 0.2 / abs(a.omega_G), rel=1e-12)
            else:
                assert (b.v, b.omega_G) == (a.v, a.omega_G)
    assert cut >= 3


def test_turn_limit_must_be_positive():
    with pytest.raises(ConfigError, match="turn_limit"):
        SpeedParams(1.0, 0.5, 2.0, 0.785, turn_limit=0.0)


# ----------------------------------------------------------------------------------------
# progress_window
# ----------------------------------------------------------------------------------------
def test_progress_stalled_hand_table():
    h = [[0.0, 5.0], [5.0, 4.5], [10.0, 4.2], [20.0, 4.1]]
    assert not progress_stalled(h, 20.0, 25.0, 1.0)      # the history spans 20 s < 25 s
    assert progress_stalled(h, 20.0, 20.0, 1.0)          # best(0) - best(20) = 0.9 < 1
    assert not progress_stalled(h, 20.0, 20.0, 0.8)      # 0.9 >= 0.8
    assert progress_stalled(h, 20.0, 15.0, 0.5)          # best(5) - best(20) = 0.4: the last sample at or before t - W,
    assert not progress_stalled(h, 20.0, 15.0, 0.3)      # not best(0) = 5.0 (0.9) nor best(10) = 4.2 (0.1)
    assert not progress_stalled([], 0.0, 1.0, 1.0)


TARGET = (9.0, 10.0)


def _state(window):
    params = replace(P["escape"], progress_window=window, release=1.0)
    return EscapeState("vortex", params, TARGET, 1.0, np.array([[3.0, 3.0]]), 80.0, rest_point=TARGET)


def _drive(state, path, T, dt=0.01):
    """Feed ``path(t) -> (x, y)`` to the trigger with a field far from any equilibrium (|g| = 1,
    speed command 0.5): only the progress test can fire. Returns the times of the events."""
    J = -np.eye(2)
    for i in range(int(round(T / dt))):
        t = i * dt
        p = np.array(path(t))
        state.guide(t, p, np.array([1.0, 0.0]), J, 40.0, np.array([2.0]), np.array([1.0]), True)
        state.observe_speed(0.5)
    return [ev[0] for ev in state.events if ev[3] == 1.0]


def test_progress_window_starts_an_episode_exactly_after_a_window_of_circling():
    """A vehicle circling (radius 1 m, 0.5 rad/s) round a centre 8 m from P_T, from the far side
    (9 m): its best distance falls to 7 m by t = 2 pi and no further. The window of 20 s has
    less than 1 m of progress from the first t with best(t - 20) < 8 m, i.e. d(s) = 8 m with
    d^2 = 65 + 16 cos(s / 2): s = 2 acos(-1/16) = 3.267 s, so the episode starts at t = 23.27 s
    (the first step at or after it); with the option off nothing fires."""
    c = (TARGET[0] - 8.0, TARGET[1])
    circle = lambda t: (c[0] - math.cos(0.5 * t), c[1] + math.sin(0.5 * t))   # starts on the far side
    assert _drive(_state(None), circle, 40.0) == []
    on = _drive(_state(20.0), circle, 40.0)
    assert len(on) == 1 and 0.0 <= on[0] - (20.0 + 2.0 * math.acos(-1.0 / 16.0)) <= 0.0100001


def test_progress_window_does_not_fire_on_an_approach_nor_near_the_rest_point():
    start = (TARGET[0] - 10.0, TARGET[1])
    approach = lambda t: (start[0] + min(0.1 * t, 9.5), start[1])   # 0.1 m/s: 2 m per 20 s window, then parks 0.5 m off
    assert _drive(_state(20.0), approach, 140.0) == []


def test_progress_window_must_be_positive():
    with pytest.raises(ConfigError, match="progress_window"):
        replace(P["escape"], progress_window=-1.0)


# ----------------------------------------------------------------------------------------
# off by default: out of the recorded view
# ----------------------------------------------------------------------------------------
def test_new_keys_are_out_of_the_recorded_view_while_off():
    cfg = compose()
    v = recorded_view(cfg)
    assert "turn_limit" not in v["speed"] and "progress_window" not in v["escape"] and "robust" not in v["marine"]
    arm = compose(["marine.robust.observer=true", "escape.trap_radius=0.05"])
    v = recorded_view(arm)
    assert "reverse_hold" not in v["marine"]["robust"] and "progress_window" not in v["escape"]
    assert v["escape"]["trap_radius"] == 0.05 and "turn_limit" not in v["speed"]
    on = recorded_view(compose(["marine.robust.observer=true", "marine.robust.reverse_hold=true",
                                "speed.turn_limit=0.2", "escape.progress_window=20.0"]))
    assert on["marine"]["robust"]["reverse_hold"] is True and on["speed"]["turn_limit"] == 0.2
    assert on["escape"]["progress_window"] == 20.0
    assert "reverse_hold" in cfg["marine"]["robust"]   # the view left the config itself alone


# ----------------------------------------------------------------------------------------
# the guards are refused where they would be inert
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["modulation", "cbf_qp"])
def test_turn_limit_is_refused_by_a_controller_that_ignores_it(method):
    """speed.turn_limit bounds Eqs. (12)-(13)'s psidot_G, which only the field controllers
    steer by; the peers would ignore it silently, so building them with it is a one-line error."""
    with pytest.raises(ConfigError, match=rf"speed\.turn_limit = 0\.2: .*controller {method} ignores it \(leave it at null for {method}\)$"):
        build(compose(["+exp=table4", f"experiment.methods=[{method}]", "speed.turn_limit=0.2"]))
    runs, _ = build(compose(["+exp=table4", "experiment.methods=[proposed]", "speed.turn_limit=0.2"]))
    assert runs[0].make_controller().speed.turn_limit == 0.2


@pytest.mark.parametrize("key, value", [("progress_window", 10.0), ("trap_radius", 0.05)])
def test_escape_triggers_need_a_remedy(key, value):
    with pytest.raises(ConfigError, match=rf"escape\.{key} = {value}: needs field\.escape other than none"):
        library_params(compose([f"escape.{key}={value}"]))
    assert getattr(library_params(compose([f"escape.{key}={value}", "field.escape=vortex"]))["escape"], key) == value
