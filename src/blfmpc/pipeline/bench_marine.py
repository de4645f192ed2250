"""Closed-loop speed of the marine plant (issue 12), and a preview of the paper's scenarios on it.

    python -m experiments.bench_marine            # Tables 4-6, both integrators
    python -m experiments.bench_marine --quick    # Table 4 only
    python -m experiments.bench_marine --current 0.2 1.5708 --deadzone 0.1 --integrators euler
    python -m experiments.bench_marine --quick --observer --integrators euler   # issue 21: the observer on

Each run is the project's closed loop (``blfmpc.pipeline.config.build`` of ``+exp=tableN
plant=marine sim.t_max=120``, then ``RunSpec.simulate``: hull-grown models, footprint
collisions, the marine inner loop). Prints one line per run: status, time, steps per second
(wall, this process, one core), the peak shaft-speed command and the microseconds per step.
Timing lives here, never in a test; on a shared machine the rates are noisy.
experiments/bench_marine.py is its command-line wrapper (`main`).
"""

from __future__ import annotations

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


def closed_loop(spec, integrator: str) -> dict:
    """One run of a RunSpec built with ``plant=marine`` through the project's closed loop
    (``RunSpec.simulate``: hull-grown models, footprint collisions, the marine inner loop);
    returns a summary dict with the wall-clock steps per second."""
    pc = time.perf_counter
    t0 = pc()
    res = spec.simulate()
    wall = pc() - t0
    n = len(res.data["t"])
    d = res.data
    n_peak = max(float(np.max(np.abs(d["n_port_cmd"]))), float(np.max(np.abs(d["n_stbd_cmd"]))))
    return {"run": spec.run_id, "integrator": integrator, "status": res.status, "t": float(d["t"][-1]),
            "steps": n, "steps_per_s": n / wall, "n_cmd_peak": n_peak, "us_step": 1e6 * wall / n}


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
    """``python -m experiments.bench_marine [--quick] [--current V_C BETA_C] [--deadzone W]
    [--observer] [--integrators ...]``: print the rates (the module text); returns 0."""
    from blfmpc.pipeline.cli import parse_no_args, report

    code = parse_no_args("experiments.bench_marine", __doc__, argv, extra=_options)
    if code is not None:
        return code
    try:
        return _run(parse_no_args.namespace)
    except Exception as exc:  # noqa: BLE001 -- ConfigError and the like: one line; anything else re-raised
        return report(exc)


def _options(ap) -> None:
    ap.add_argument("--quick", action="store_true", help="Table 4 only")
    ap.add_argument("--current", nargs=2, type=float, metavar=("V_C", "BETA_C"), default=None,
                    help="constant current speed (m/s) and direction (rad)")
    ap.add_argument("--deadzone", type=float, default=0.0, metavar="W",
                    help="dead-zone width as a fraction of each side's range: b = W n_max, W n_min")
    ap.add_argument("--observer", action="store_true",
                    help="issue 21: marine.robust.observer = true (current observer, guidance on the course)")
    ap.add_argument("--integrators", nargs="+", choices=sorted(STEPPERS), default=sorted(STEPPERS))


def _run(args) -> int:
    from blfmpc.errors import ConfigError
    from blfmpc.plants.marine import marine_params

    base = compose()
    marine = base["marine"]
    if not 0.0 <= args.deadzone < 1.0:   # also NaN
        raise ConfigError("--deadzone", args.deadzone, "must be a fraction from 0 to below 1 of each side's command range")
    if args.current is not None:
        marine["current"].update(speed=args.current[0], direction=args.current[1])
    if args.observer:
        marine["robust"]["observer"] = True
    if args.deadzone:
        pr = marine["propeller"]
        marine["deadzone"].update(b_left=args.deadzone * pr["n_min"], b_right=args.deadzone * pr["n_max"])
    try:   # the options' values against the plant's own rules, before any run, named by the option
        marine_params(marine)
    except ConfigError as exc:
        if not exc.key.startswith(("marine.current.", "marine.deadzone.")):
            raise
        opt = "--current" if exc.key.startswith("marine.current.") else "--deadzone"
        raise ConfigError(opt, args.current if opt == "--current" else args.deadzone,
                          f"gives {exc.key} = {exc.value!r}, which {exc.rule}") from None
    print(f"current {marine['current']['speed']} m/s towards {marine['current']['direction']} rad, "
          f"dead zone [{marine['deadzone']['b_left']:.2f}, {marine['deadzone']['b_right']:.2f}] rad/s")
    for integ in args.integrators:
        print(f"plant + inner loop alone, {integ}: {plant_only(marine, integ):,.0f} steps/s")
    tables = ["table4"] if args.quick else ["table4", "table5", "table6"]
    over = [f"marine.current.speed={marine['current']['speed']!r}", f"marine.current.direction={marine['current']['direction']!r}",
            *(f"marine.deadzone.{k}={v!r}" for k, v in marine["deadzone"].items()),
            f"marine.robust.observer={'true' if args.observer else 'false'}"]
    print(f"{'run':40s} {'int':5s} {'status':9s} {'t (s)':>6s} {'steps/s':>8s} {'|n|max':>7s} {'us/step':>8s}")
    for name in tables:
        for integ in args.integrators:
            runs, _ = build(compose([f"+exp={name}", "plant=marine", "sim.t_max=120", f"sim.integrator={integ}",
                                         "experiment.methods=[proposed]", *over]))
            for spec in runs:
                r = closed_loop(spec, integ)
                print(f"{r['run']:40s} {integ:5s} {r['status']:9s} {r['t']:6.2f} {r['steps_per_s']:8,.0f} "
                      f"{r['n_cmd_peak']:7.1f} {r['us_step']:8.1f}")
    return 0

