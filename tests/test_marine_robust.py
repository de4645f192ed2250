"""Issue 21's robust variant on the marine plant (blfmpc.plants.marine: CurrentObserver,
dead_zone_inverse, the course mode of MarinePlant / MarineInnerLoop) and issue 23 item 2's
refusals of the marine grid (blfmpc.pipeline.marine_grid, ``python -m experiments.marine``).

What is checked against what:
- the observer's current estimate on a straight run against the hand-derived error dynamics
  e2(t)/V_c = e^{-l t} + l (e^{-a t} - e^{-l t}) / (l - a), a = -X_u / m11, and the time by which
  it is within 2 % of the current;
- the dead-zone inverse composed with the dead zone: the identity (hypothesis, any break points
  and slopes), and DZ^-1(DZ(n)) = n outside the zone;
- with every robust option off, a marine run gives the committed grid's numbers within their stored
  spread (statuses and step counts exactly);
- the grid refuses plant=unicycle and a NaN current speed with exit 2, writing nothing.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from blfmpc.analysis.stability import compare_docs
from blfmpc.pipeline.config import compose
from blfmpc.plants.marine import DeadZone, MarineInnerLoop, MarinePlant, dead_zone, dead_zone_inverse, marine_params

SECTION = compose()["marine"]
ROOT = Path(__file__).resolve().parents[1]


def _params(**robust):
    s = copy.deepcopy(SECTION)
    s["robust"].update(robust)
    return marine_params(s)


def test_observer_converges_to_a_constant_current_at_the_hand_derived_rate():
    """Straight run along x (command v = 0.5 m/s, omega = 0) in a following current V_c = 0.2 m/s:
    the surge channel is linear (X_uu = 0, r = 0, no sway), so the estimate's error follows
    e2(t)/V_c = e^{-l t} + l (e^{-a t} - e^{-l t})/(l - a) with a = 77.55443/85.5 = 0.90707 1/s,
    l = 1 1/s (forward Euler at dt = 0.01 s: within 3e-3 m/s of it). That bound reaches 2 % at
    t_2 = 6.14 s (by hand: e^{-6.14} + 10.761 (e^{-5.569} - e^{-6.14}) = 0.020; bisection below as the check), and from then
    on the estimate stays within 2 % + the Euler tolerance."""
    p = _params(observer=True)
    V = 0.2
    s = copy.deepcopy(SECTION)
    s["robust"]["observer"] = True
    s["current"].update(speed=V, direction=0.0)
    p = marine_params(s)
    plant, loop = MarinePlant(p), MarineInnerLoop(p)
    assert plant.state_names[2:4] == ("psi", "heading")
    a = -p.hull.X_u / p.hull.mass_entries[0]
    lg = p.robust.observer_gain
    assert a == pytest.approx(0.90707, abs=1e-5) and lg == 1.0

    def e2(t):
        return math.exp(-lg * t) + lg * (math.exp(-a * t) - math.exp(-lg * t)) / (lg - a)

    lo, hi = 0.1, 30.0   # e2 falls monotonically after its start: the 2 % time by bisection
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if e2(mid) > 0.02 else (lo, mid)
    assert hi == pytest.approx(6.14, abs=0.01)
    dt = 0.01
    x = plant.initial_state((0.0, 0.0, 0.0))
    loop.reset()
    worst_after, worst_fit = 0.0, 0.0
    for k in range(int(12.0 / dt)):
        t = k * dt
        u = loop.inputs(t, x, (0.5, 0.0))
        cx, cy = loop.observer.c_x, loop.observer.c_y
        assert abs(cy) < 1e-9 and abs(x[6]) < 1e-9    # no sway estimate, no turn: the linear channel alone
        worst_fit = max(worst_fit, abs((V - cx) - V * e2(t)))
        if t >= hi:
            worst_after = max(worst_after, abs(V - cx) / V)
        x = x + dt * plant.rhs(t, x, u)
    assert worst_fit < 3e-3
    assert worst_after < 0.02 + 3e-3 / V


@given(st.floats(-60.0, 0.0), st.floats(0.0, 60.0), st.floats(0.2, 5.0), st.floats(0.2, 5.0),
       st.floats(-100.0, 100.0))
def test_dead_zone_inverse_composed_with_the_dead_zone_is_the_identity(b_l, b_r, m_l, m_r, n):
    dz = DeadZone(b_left=b_l, b_right=b_r, m_left=m_l, m_right=m_r)
    assert dead_zone(dead_zone_inverse(n, dz), dz) == pytest.approx(n, rel=1e-12, abs=1e-12)
    if n > b_r or n < b_l:   # outside the zone the inverse undoes the dead zone as well
        assert dead_zone_inverse(dead_zone(n, dz), dz) == pytest.approx(n, rel=1e-12, abs=1e-9)


def test_robust_options_are_off_by_default_and_off_gives_the_committed_numbers():
    """Every robust part off (the config's defaults) gives the committed marine grid's run: each number
    within the tolerance of its stored stability spread (another CPU's floating-point path moves the
    last digits), the status and step count exactly."""
    assert SECTION["robust"] == {"observer": False, "observer_gain": 1.0, "heading_gain": 1.0, "deadzone_inverse": False,
                                 "reverse_hold": False}
    from blfmpc.pipeline.marine_grid import point_config, grid_points, run_task

    doc = json.loads((ROOT / "results" / "marine" / "metrics.json").read_text())
    ref = doc["runs"]["table6__proposed__Vc0.2_dir090__dz10"]
    cfg = compose(["+exp=marine", "output.stability_draws=0"])
    case = compose(["+exp=table6"])["experiment"]["cases"][0]
    pt = next(p for p in grid_points(cfg["experiment"]["grid"]) if p["V_c"] == 0.2 and p["dir_deg"] == 90.0 and p["dz"] == 0.1)
    m = run_task(point_config(cfg, "table6", case, "proposed", pt))["metrics"]
    keys = ("status", "steps", "final_x", "final_y", "path_length", "tv_omega", "thrust_port_Ns", "time_saturated_s")
    assert compare_docs({k: m[k] for k in keys}, {**{k: ref[k] for k in keys}, "stability": ref["stability"]}) == []


@pytest.mark.parametrize("override, key", [("plant=unicycle", "plant.name"), ("marine.current.speed=nan", "marine.current.speed"),
                                            ("marine.deadzone.m_left=-1", "marine.deadzone.m_left")])
def test_grid_refuses_another_plant_and_bad_overwritten_values_writing_nothing(tmp_path, monkeypatch, capsys, override, key):
    import blfmpc.pipeline.marine_grid as em

    monkeypatch.chdir(ROOT)
    out = "tmp_refusal_test"
    rc = em.main([override, f"output.results_dir={out}"])
    err = capsys.readouterr().err
    assert rc == 2
    assert key in err and len(err.strip().splitlines()) == 1
    assert not (ROOT / out).exists()


@pytest.mark.slow   # a few seconds: two short runs and the two figures
def test_grid_with_arms_runs_end_to_end_and_records_each_arm(monkeypatch):
    """A one-point grid with an arm that sets the goal factor and the observer: both runs are
    recorded under their names, the arm's keys reached its run (the rest point is P_T), and the
    figures' world is built without the arm's options (a goal_scale left over once goal_factor
    is reset was refused there)."""
    import shutil

    import blfmpc.pipeline.marine_grid as em

    monkeypatch.chdir(ROOT)
    out = ROOT / "tmp_arms_test"
    shutil.rmtree(out, ignore_errors=True)
    cfg = compose(["+exp=marine", "experiment.grid.tables=[table6]", "experiment.grid.current_speed=[0.0]",
                   "experiment.grid.deadzone_width=[0.0]", "experiment.methods=[proposed]", "experiment.grid.jobs=1",
                   "sim.t_max=0.5", "output.progress=false", f"output.results_dir={out.name}"])
    cfg["experiment"]["grid"]["arms"] = {"r": {"method": "proposed", "set": {"field.goal_factor": 2.0, "field.goal_scale": 1.0,
                                                                            "marine.robust.observer": True}}}
    try:
        doc = em.run(cfg)
        runs = doc["runs"]
        assert set(runs) == {"table6__proposed__Vc0.0__dz00", "table6__r__Vc0.0__dz00"}
        assert runs["table6__r__Vc0.0__dz00"]["target_equilibrium_offset"] < 1e-6 < runs["table6__proposed__Vc0.0__dz00"]["target_equilibrium_offset"]
        assert (out / "marine" / "fig_marine_success.png").exists()
    finally:
        shutil.rmtree(out, ignore_errors=True)


def test_recorded_view_leaves_out_marine_robust_only_while_its_switches_are_off():
    """marine.robust (issue 21) is absent from the recorded view (params.json, the benchmark's
    results id) while observer and dead-zone inverse are off, so adding it left every committed
    results id valid; one switch on and the whole group is recorded."""
    from blfmpc.pipeline.config import compose, recorded_view

    off = recorded_view(compose([]), ("experiment", "output"))
    assert "robust" not in off["marine"] and "deadzone" in off["marine"]
    assert "robust" not in recorded_view(compose(["marine.robust.observer_gain=3"]))["marine"]   # unread while off
    for key in ("observer", "deadzone_inverse"):
        on = recorded_view(compose([f"marine.robust.{key}=true"]))
        assert on["marine"]["robust"][key] is True and "observer_gain" in on["marine"]["robust"]
