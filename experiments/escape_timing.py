"""Per-step cost of the local-minimum remedies (issue 13): ``python -m experiments.escape_timing``.

A remedy changes only the guidance step, and its branch of the controller (MPC solve or not)
follows from the heading error it produces, so whole-run times of different arms are not
comparable step for step. Measured instead, on Table 5 (proposed, exact reading):

* ``call_us``: the whole controller call (guidance + MPC) of each arm fed the *paper's*
  trajectory, on which an episode is active only over the last 1.5 s (the trigger fires before
  the paper's stall stop) -- the same branches on ~90 % of the states, so the ratio to ``none``
  is mostly the cost of the trigger bookkeeping that every step pays;
* ``active_us``: the remedy's own work per step while an episode is active
  (``EscapeState.guide`` forced active, on the same states), and ``active_ratio`` =
  (call_us[none] + active_us) / call_us[none], the per-step cost with a remedy acting.

Minimum over ``--repeats`` interleaved passes (the least-disturbed pass); written to
results/table5_escape/timing.json. Timing on a shared machine is noisy; this is a measurement
script, not a test.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from blfmpc.pipeline.paths import require_inside_work_tree
from experiments.run import ROOT

ARMS = ("none", "vortex", "random_walk")
OUT = ROOT / "results" / "table5_escape" / "timing.json"
MAX_REPEATS = 1000   # each pass runs every arm's controller over the whole run (~1 s)


def _spec(escape: str):
    from blfmpc.pipeline.config import build, compose

    cfg = compose(["+exp=table5", "output.progress=false", f"field.escape={escape}"])
    return [s for s in build(cfg)[0] if s.run_id == "case1__proposed__exact"][0]


def _forced_active(ctl) -> None:
    es = ctl.escape
    es.active, es._t_on, es._d_on = True, 0.0, -np.inf   # never released in the pass
    es.goal = (ctl.target[0] - 3.0, ctl.target[1] - 3.0)
    es.params = type(es.params)(**{**es.params.__dict__, "max_episode": 1e9})


def main(argv=None) -> int:
    from blfmpc.guidance.field import evaluate, stable_jacobian
    from blfmpc.pipeline.io import atomic_write_json

    from experiments._cli import EXIT_CONFIG, parse_no_args, report

    def options(ap):
        ap.add_argument("--repeats", type=int, default=7, help=f"interleaved passes, 1 to {MAX_REPEATS} (7)")
        ap.add_argument("--out", default=str(OUT), help="the JSON file written (results/table5_escape/timing.json)")

    code = parse_no_args("experiments.escape_timing", __doc__, argv, extra=options)
    if code is not None:
        return code
    args = parse_no_args.namespace
    if not 1 <= args.repeats <= MAX_REPEATS:
        print(f"error: --repeats = {args.repeats}: must be an integer from 1 to {MAX_REPEATS}", file=sys.stderr)
        return EXIT_CONFIG
    try:
        if Path(args.out).resolve() == OUT.resolve():   # the committed timing file of the checkout
            require_inside_work_tree("experiments.escape_timing (without --out)")
        specs = {a: _spec(a) for a in ARMS}
    except Exception as exc:  # noqa: BLE001 -- ConfigError / CompositionError: one line; anything else re-raised
        return report(exc)
    d = specs["none"].simulate().data
    states = [(float(t), np.array([x, y, p])) for t, x, y, p in zip(d["t"], d["x"], d["y"], d["psi"])]
    call = {a: np.inf for a in ARMS}
    active = {a: np.inf for a in ARMS[1:]}
    for _ in range(args.repeats):          # arms interleaved so that machine load hits all alike
        for arm in ARMS:
            ctl = specs[arm].make_controller()
            t0 = time.perf_counter()
            for t, s in states:
                ctl.control(t, s)
            call[arm] = min(call[arm], (time.perf_counter() - t0) / len(states) * 1e6)
            if arm == "none":
                continue
            ctl = specs[arm].make_controller()
            _forced_active(ctl)
            fields = [evaluate(s[0], s[1], ctl.target, ctl.obs, ctl.field) for _, s in states[:300]]
            t0 = time.perf_counter()
            for (t, s), fs in zip(states[:300], fields):
                ctl.escape.guide(t, s, fs.g, fs.J, fs.V, fs.d_e, ctl.obs.R, stable_jacobian(fs.J))
                ctl.escape.observe_speed(0.1)
            active[arm] = min(active[arm], (time.perf_counter() - t0) / 300 * 1e6)
    ratio = {a: (call["none"] + active[a]) / call["none"] for a in active}
    for arm in ARMS:
        extra = "" if arm == "none" else (f"; remedy active {active[arm]:.1f} us/step -> "
                                          f"{ratio[arm]:.2f}x per step while acting")
        print(f"{arm:12s} controller call on the paper's trajectory {call[arm]:7.1f} us "
              f"({call[arm] / call['none']:.2f}x none){extra}", file=sys.stderr)
    doc = {"call_us": call, "active_us": active, "active_ratio": ratio, "states": len(states),
           "note": f"{len(states)} states of the paper's run, min of {args.repeats} interleaved passes; "
                   "shared 2-core machine, noisy"}
    atomic_write_json(args.out, doc)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
