"""Closed-loop speed of the marine plant (issue 12), and a preview of the paper's scenarios on it.

    python -m experiments.bench_marine            # Tables 4-6, both integrators
    python -m experiments.bench_marine --quick    # Table 4 only
    python -m experiments.bench_marine --current 0.2 1.5708 --deadzone 0.1 --integrators euler
    python -m experiments.bench_marine --quick --observer --integrators euler   # issue 21: the observer on

Until ``simulate(world, plant, controller, settings, inner_loop)`` exists (the core branch),
this runs its own minimal loop: the paper's controller (built by ``blfmpc.pipeline.config.build`` from
``+exp=tableN``) called every step on the plant's (x, y, psi), the marine inner loop turning
(v, omega) into shaft-speed commands, and one fixed step of the marine plant (inputs held over
the step). Stop rules: goal (sim.goal_tol), the controller's own clearance d_e - R_o <= 0,
t_max. The hull footprint is not yet used for collisions (the integration adds it).
Prints one line per run: status, time, steps per second (wall, this process, one core), the
minimum clearance of the controller's model, the peak shaft-speed command and the microseconds
per step spent in the controller, the inner loop and the plant step. Timing lives here,
never in a test; on a shared machine the rates are noisy.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from blfmpc.pipeline.config import build, compose
from blfmpc.plants.marine import build_marine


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
    x = plant.initial_state(spec.world.start)
    n_steps = int(math.floor(S.t_max / S.dt + 1e-9))
    status, clear_min, n_peak = "timeout", math.inf, 0.0
    t_ctl = t_loop = t_plant = 0.0
    pc = time.perf_counter
    t0 = pc()
    k = 0
    for k in range(n_steps):
        t = k * S.dt
        if not np.all(np.isfinite(x)):
            status = "diverged"
            break
        a = pc()
        ctl = controller.control(t, x[:3])
        b = pc()
        t_ctl += b - a
        clear_min = min(clear_min, ctl.clearance)
        if ctl.clearance <= 0.0:
            status = "collision"
            break
        if math.hypot(tx - x[0], ty - x[1]) <= S.goal_tol:
            status = "reached"
            break
        u = loop.inputs(t, x, (ctl.v, ctl.omega))
        c = pc()
        x = step(plant, t, x, u, S.dt)
        t_loop += c - b
        t_plant += pc() - c
        n_peak = max(n_peak, float(np.max(np.abs(u))))
    wall = pc() - t0
    n = k + 1
    return {"run": spec.run_id, "integrator": integrator, "status": status, "t": n * S.dt,
            "steps": n, "steps_per_s": n / wall, "clearance_min": clear_min, "n_cmd_peak": n_peak,
            "us_controller": 1e6 * t_ctl / n, "us_inner_loop": 1e6 * t_loop / n, "us_plant": 1e6 * t_plant / n}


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
    ap.add_argument("--current", nargs=2, type=float, metavar=("V_C", "BETA_C"), default=None,
                    help="constant current speed (m/s) and direction (rad)")
    ap.add_argument("--deadzone", type=float, default=0.0, metavar="W",
                    help="dead-zone width as a fraction of each side's range: b = W n_max, W n_min")
    ap.add_argument("--observer", action="store_true",
                    help="issue 21: marine.robust.observer = true (current observer, guidance on the course)")
    ap.add_argument("--integrators", nargs="+", choices=sorted(STEPPERS), default=sorted(STEPPERS))
    args = ap.parse_args(argv)
    base = compose()
    marine = base["marine"]
    if args.current is not None:
        marine["current"].update(speed=args.current[0], direction=args.current[1])
    if args.observer:
        marine["robust"]["observer"] = True
    if args.deadzone:
        pr = marine["propeller"]
        marine["deadzone"].update(b_left=args.deadzone * pr["n_min"], b_right=args.deadzone * pr["n_max"])
    print(f"current {marine['current']['speed']} m/s towards {marine['current']['direction']} rad, "
          f"dead zone [{marine['deadzone']['b_left']:.2f}, {marine['deadzone']['b_right']:.2f}] rad/s")
    for integ in args.integrators:
        print(f"plant + inner loop alone, {integ}: {plant_only(marine, integ):,.0f} steps/s")
    tables = ["table4"] if args.quick else ["table4", "table5", "table6"]
    print(f"{'run':40s} {'int':5s} {'status':9s} {'t (s)':>6s} {'steps/s':>8s} {'clr_de':>7s} {'|n|max':>7s} "
          f"{'us ctl':>7s} {'us loop':>7s} {'us plant':>8s}")
    for name in tables:
        runs, _ = build(compose([f"+exp={name}"]))
        for spec in runs:
            for integ in args.integrators:
                r = closed_loop(spec, marine, integ)
                print(f"{r['run']:40s} {integ:5s} {r['status']:9s} {r['t']:6.2f} {r['steps_per_s']:8,.0f} "
                      f"{r['clearance_min']:7.3f} {r['n_cmd_peak']:7.1f} {r['us_controller']:7.1f} "
                      f"{r['us_inner_loop']:7.1f} {r['us_plant']:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
