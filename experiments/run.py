"""Run one paper table: ``python -m experiments.run +exp=table5 [key=value ...]``.

Writes ``results/<table>/metrics.json`` and one trajectory CSV per run under
``results/<table>/runs/``, draws the table's figures into ``paper_figures/`` (PNG and PDF) and
prints a one-screen summary. ``-m`` sweeps (``-m +exp=table5 mpc.p=10,20``) write each job under
``results/sweeps/<table>/<job>/`` instead, figures included. Every output is written atomically.
Exit codes: 0 done (whatever the runs' statuses), 2 configuration error, 130 interrupted.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

from experiments._cli import EXIT_INTERRUPTED, main_with

ROOT = Path(__file__).resolve().parent.parent


def _rel(path: Path) -> str:
    """``path`` relative to the repository when it is inside it, else as given."""
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


def _params_view(cfg: dict) -> dict:
    return {k: v for k, v in cfg.items() if k not in ("experiment", "output")}


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def summary_table(name: str, title: str, metrics: dict) -> str:
    """The one-screen summary printed at the end of a run."""
    head = (f"{'run':44s} {'status':9s} {'t_goal':>7s} {'path':>6s} {'clr_de':>7s} {'clr_m':>6s} "
            f"{'max|e|':>6s} {'max|w|':>6s} {'S':>6s} {'fb':>3s}")
    lines = [f"== {name}: {title}", head, "-" * len(head)]
    for rid, m in metrics.items():
        lines.append(f"{rid:44s} {m['status']:9s} {_fmt(m['time_to_goal'], '7.2f')} {m['path_length']:6.2f} "
                     f"{_fmt(m.get('clearance_de'), '7.3f')} {_fmt(m.get('clearance_m'), '6.3f')} "
                     f"{m['max_abs_e_psiG']:6.3f} {m['max_abs_omega']:6.3f} {_fmt(m['S_final'], '6.3f')} "
                     f"{m['mpc_fallbacks']:3d}")
    bad = {rid: m for rid, m in metrics.items() if m["status"] != "reached"}
    for rid, m in bad.items():
        lines.append(f"  note: {rid} ended {m['status'].upper()}: {m['message']}")
    return "\n".join(lines)


def execute(cfg: dict, log=None) -> dict:
    """Build the runs of ``cfg``'s experiment, simulate them and return
    ``{"records": [...], "metrics": {run_id: {...}}, "notes": {...}, "interrupted": msg|None}``
    without writing anything (``run`` does the writing)."""
    from blfmpc.config import build
    from blfmpc.metrics import run_metrics
    from blfmpc.plotting import Record
    from blfmpc.simulate import simulate

    log = log or (lambda *_: None)
    runs, notes = build(cfg)
    records, metrics = [], {}
    for i, spec in enumerate(runs):
        t0 = time.perf_counter()
        controller = spec.make_controller()
        res = simulate(spec.scenario, controller, spec.settings)
        wall = time.perf_counter() - t0
        if res.status == "interrupted":
            return {"records": records, "metrics": metrics, "notes": notes,
                    "interrupted": f"run {i + 1}/{len(runs)} ({spec.run_id}): {res.message}"}
        m = run_metrics(res, **spec.metric_args)
        if getattr(controller, "escape", None) is not None:  # issue 13: the remedy's checks
            m.update(controller.escape.metrics(res.data["t"], res.data["clearance"]))
        if cfg["experiment"].get("escapes") is not None:  # issue 13: arrival, alike for every arm
            from blfmpc.escape import arrival_metrics
            m.update(arrival_metrics(res.data["t"], res.data["x"], res.data["y"], spec.scenario.target, controller.obs,
                                     controller.field, cfg["escape"]["rest_radius"]))
        m.update({"case": spec.case, "method": spec.method, "reading": spec.reading, "label": spec.label,
                  "message": res.message})
        metrics[spec.run_id] = m
        records.append(Record(spec.run_id, spec.case, spec.method, spec.reading, spec.label, res, m,
                              {k: spec.metric_args[k] for k in ("eps_max", "omega_max")}))
        log(f"[{i + 1}/{len(runs)}] {spec.run_id}: {res.status} at t = {res.data['t'][-1]:.2f} s "
            f"({len(res)} steps, {wall:.2f} s wall)")
    return {"records": records, "metrics": metrics, "notes": notes, "interrupted": None}


def _write(cfg: dict, out: dict, results_dir: Path, figures_dir: Path, log) -> None:
    from blfmpc.io import atomic_write_json, atomic_write_text, save_figure
    from blfmpc.plotting import FIGURES

    exp, opt = cfg["experiment"], cfg["output"]
    runs_dir = results_dir / "runs"
    if opt["write_trajectories"]:
        keep = set()
        for rec in out["records"]:
            path = runs_dir / f"{rec.run_id}.csv"
            atomic_write_text(path, rec.result.frame().to_csv(index=False, float_format="%.10g"))
            keep.add(path.name)
        for stale in runs_dir.glob("*.csv") if runs_dir.exists() else []:
            if stale.name not in keep:
                stale.unlink()
    if opt["write_figures"]:
        import matplotlib.pyplot as plt

        for name in exp["figures"]:
            fig = FIGURES[name](out["records"])
            save_figure(fig, figures_dir / name)
            plt.close(fig)
            log(f"figure {figures_dir / name}.png")
    doc = {"experiment": exp["name"], "title": exp["title"], "runs": out["metrics"], "notes": out["notes"]}
    atomic_write_json(results_dir / "metrics.json", doc)


def run(cfg: dict, sweep_index: int | None = None, overrides=()) -> dict:
    """Run ``cfg``'s experiment and write its outputs; returns the metrics document.
    Raises ConfigError on invalid input; returns ``{"interrupted": msg}`` when stopped."""
    from blfmpc.config import library_params
    from blfmpc.errors import ConfigError
    from blfmpc.io import atomic_write_json, dumps_json
    from blfmpc.plotting import FIGURES

    exp, opt = cfg["experiment"], cfg["output"]
    for i, name in enumerate(exp["figures"]):
        if name not in FIGURES:
            raise ConfigError(f"experiment.figures[{i}]", name, f"must be one of {', '.join(FIGURES)}")
    results_dir = ROOT / opt["results_dir"] / exp["name"]
    figures_dir = ROOT / opt["figures_dir"]
    if sweep_index is not None:
        varied = [o for o in overrides if not o.lstrip("+~").startswith(("exp=", "output."))]
        slug = re.sub(r"[^A-Za-z0-9_.=-]+", "_", "_".join(varied))[:80]
        results_dir = ROOT / opt["results_dir"] / "sweeps" / exp["name"] / f"{sweep_index:03d}_{slug or 'base'}"
        figures_dir = results_dir / "figures"
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if opt["progress"] else (lambda *_: None)
    if not exp["cases"]:
        library_params(cfg)  # validate
        params = _params_view(cfg)
        print(dumps_json(params), end="")
        atomic_write_json(results_dir / "params.json", params)
        return {"experiment": exp["name"], "runs": {}}
    out = execute(cfg, log=log)
    if out["interrupted"]:
        print(f"interrupted at {out['interrupted']}; nothing was written, previous results in "
              f"{results_dir} are intact", file=sys.stderr)
        return {"interrupted": out["interrupted"]}
    _write(cfg, out, results_dir, figures_dir, log)
    print(summary_table(exp["name"], exp["title"], out["metrics"]))
    if out["notes"].get("overlaps"):
        print(f"  note: overlapping obstacle safety sets: {out['notes']['overlaps']}")
    print(f"  wrote {_rel(results_dir)}/metrics.json" +
          (f" and {len(exp['figures'])} figure(s) in {_rel(figures_dir)}/" if opt["write_figures"] and exp["figures"] else ""))
    return {"experiment": exp["name"], "runs": out["metrics"]}


def _job(cfg: dict, overrides, index) -> int:
    res = run(cfg, index, overrides)
    return EXIT_INTERRUPTED if "interrupted" in res else 0


def main(argv=None) -> int:
    return main_with(sys.argv[1:] if argv is None else argv, _job)


if __name__ == "__main__":
    sys.exit(main())
