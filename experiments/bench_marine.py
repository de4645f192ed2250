"""Closed-loop speed of the marine plant (issue 12), and a preview of the paper's scenarios on it.

    python -m experiments.bench_marine            # Tables 4-6, both integrators
    python -m experiments.bench_marine --quick    # Table 4 only

Until ``simulate(world, plant, controller, settings, inner_loop)`` exists (the core branch),
this runs its own minimal loop: the paper's controller (built by ``blfmpc.config.build`` from
``+exp=tableN``) called every step on the plant's (x, y, psi), the marine inner loop turning
(v, omega) into shaft-speed commands, and one fixed step of the marine plant (inputs held over
the step). Stop rules: goal (sim.goal_tol), the controller's own clearance d_e - R_o <= 0,
t_max. The hull footprint is not yet used for collisions (the integration adds it).
Prints one line per run: status, time, steps per second (wall, this process, one core), the
minimum clearance of the controller's model and the peak shaft-speed command. Timing lives here,
never in a test; on a shared machine the rates are noisy.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from blfmpc.config import build, compose
from blfmpc.marine import build_marine


def _euler(plant, t, x, u, dt):
    return x + dt * plant.rhs(t, x, u)


def _rk4(plant, t, x, u, dt):
    k1 = plant.rhs(t, x, u)
    k2 = plant.rhs(t + dt / 2, x + dt / 2 * k1, u)
    k3 = plant.rhs(t + dt / 2, x + dt / 2 * k2, u)
    k4 = plant.rhs(t + dt, x + dt * k3, u)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


STEPPERS = {"euler": _euler, "rk4": _rk4}


def closed_loop(spec, marine_section: dict, integrator: str) -> dict:
    """One run of the paper's controller on the marine plant; returns a summary dict."""
    plant, loop = build_marine(marine_section)
    controller = spec.make_controller()
    controller.reset()
    loop.reset()
    S = spec.settings
    step = STEPPERS[integrator]
    tx, ty = controller.target
    x = plant.initial_state(spec.scenario.start)
    n_steps = int(math.floor(S.t_max / S.dt + 1e-9))
    status, clear_min, n_peak = "timeout", math.inf, 0.0
    t0 = time.perf_counter()
    k = 0
    for k in range(n_steps):
        t = k * S.dt
        if not np.all(np.isfinite(x)):
            status = "diverged"
            break
        ctl = controller.control(t, x[:3])
        clear_min = min(clear_min, ctl.clearance)
        if ctl.clearance <= 0.0:
            status = "collision"
            break
        if math.hypot(tx - x[0], ty - x[1]) <= S.goal_tol:
            status = "reached"
            break
        u = loop.inputs(t, x, (ctl.v, ctl.omega))
        n_peak = max(n_peak, float(np.max(np.abs(u))))
        x = step(plant, t, x, u, S.dt)
    wall = time.perf_counter() - t0
    return {"run": spec.run_id, "integrator": integrator, "status": status, "t": (k + 1) * S.dt,
            "steps": k + 1, "steps_per_s": (k + 1) / wall, "clearance_min": clear_min, "n_cmd_peak": n_peak}


def plant_only(marine_section: dict, integrator: str, steps: int = 20000, dt: float = 0.01) -> float:
    """Steps per second of the plant + inner loop alone under a constant command (0.5, 0.2)."""
    plant, loop = build_marine(marine_section)
    step = STEPPERS[integrator]
    x = plant.initial_state((0.0, 0.0, 0.0))
    loop.reset()
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * dt
        x = step(plant, t, x, loop.inputs(t, x, (0.5, 0.2)), dt)
    return steps / (time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="Table 4 only")
    args = ap.parse_args(argv)
    base = compose()
    marine = base["marine"]
    for integ in STEPPERS:
        print(f"plant + inner loop alone, {integ}: {plant_only(marine, integ):,.0f} steps/s")
    tables = ["table4"] if args.quick else ["table4", "table5", "table6"]
    print(f"{'run':40s} {'int':5s} {'status':9s} {'t (s)':>6s} {'steps/s':>8s} {'clr_de':>7s} {'|n|max':>7s}")
    for name in tables:
        runs, _ = build(compose([f"+exp={name}"]))
        for spec in runs:
            for integ in STEPPERS:
                r = closed_loop(spec, marine, integ)
                print(f"{r['run']:40s} {integ:5s} {r['status']:9s} {r['t']:6.2f} {r['steps_per_s']:8,.0f} "
                      f"{r['clearance_min']:7.3f} {r['n_cmd_peak']:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
