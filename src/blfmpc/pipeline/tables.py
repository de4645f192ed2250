"""Run one paper table: ``python -m experiments.run +exp=table5 [key=value ...]``.

Writes ``results/<table>/metrics.json`` and one trajectory CSV per run under
``results/<table>/runs/``, draws the table's figures into ``paper_figures/`` (PNG and PDF) and
prints a one-screen summary. ``-m`` sweeps (``-m +exp=table5 mpc.p=10,20``) write each job under
``results/sweeps/<table>/<job>/`` instead, figures included. Every output is written atomically.
Exit codes: 0 done (whatever the runs' statuses), 2 configuration error, 130 interrupted.

The tables' runner of the single entry point (``blfmpc.pipeline.entry``, ``python -m blfmpc``):
`execute` simulates, `check` validates without simulating, `run` writes, `tables_main` is
the command line (``blfmpc.pipeline.entry.main`` hands it every ``+exp=`` of conf/exp). Heavy modules are imported
inside the functions, so the signal guard is installed before them.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

from blfmpc.pipeline.cli import EXIT_INTERRUPTED, main_with
from blfmpc.pipeline.paths import REPO as ROOT
from blfmpc.pipeline.paths import output_root, shown

NAME = re.compile(r"[A-Za-z0-9_-]+")
OWN_NAMES = ("metrics.json", "params.json", "runs", "summary")   # what a table writes in its folder
RESERVED = ("sweeps", "interpretations")  # results/sweeps/ (multirun jobs), results/interpretations/
USAGE = """usage: python -m experiments.run [-m] +exp=tableN [key=value ...]

Run one paper table (conf/exp/tableN.yaml over conf/config.yaml) and write results/<table>/
(metrics.json, runs/*.csv, manifest.json) and its figures, all committed together.
  -m, --multirun   sweep comma-separated values (mpc.p=10,20) through Hydra's launcher;
                   each job writes results/sweeps/<table>/<job>/
  -h, --help       this text
+exp=marine, +exp=table5_search and +exp=benchmark [benchmark=ci|ci_remedy|full] run
their own runners (experiments/_dispatch.py); +exp=NAME --help shows theirs.
Without arguments this text is printed and nothing runs (exit 2).
Exit codes: 0 done, 1 I/O error or the table is locked by another run, 2 configuration
error (one line: error: <key> = <value>: <rule>) or no arguments, 130 interrupted."""


def _params_view(cfg: dict) -> dict:
    from blfmpc.pipeline.config import recorded_view

    return recorded_view(cfg, ("experiment", "output"))


def _fmt(v, spec):
    """``v`` formatted by ``spec``; a missing value is ``-``, right-aligned to the column."""
    if v is None:
        width = re.match(r"\d*", spec).group(0)
        return "-".rjust(int(width) if width else 1)
    return format(v, spec)


def summary_table(name: str, title: str, metrics: dict) -> str:
    """The one-screen summary printed at the end of a run; a metric a run does not have (a
    controller without heading error, S or MPC solves) prints as ``-``."""
    head = (f"{'run':44s} {'status':9s} {'t_goal':>7s} {'path':>6s} {'clr_de':>7s} {'clr_m':>6s} "
            f"{'max|e|':>6s} {'max|w|':>6s} {'S':>6s} {'fb':>3s}")
    lines = [f"== {name}: {title}", head, "-" * len(head)]
    for rid, m in metrics.items():
        lines.append(f"{rid:44s} {m['status']:9s} {_fmt(m.get('time_to_goal'), '7.2f')} "
                     f"{_fmt(m.get('path_length'), '6.2f')} "
                     f"{_fmt(m.get('clearance_de'), '7.3f')} {_fmt(m.get('clearance_m'), '6.3f')} "
                     f"{_fmt(m.get('max_abs_e_psiG'), '6.3f')} {_fmt(m.get('max_abs_omega'), '6.3f')} "
                     f"{_fmt(m.get('S_final'), '6.3f')} {_fmt(m.get('mpc_fallbacks'), '3d')}")
    bad = {rid: m for rid, m in metrics.items() if m["status"] != "reached"}
    for rid, m in bad.items():
        lines.append(f"  note: {rid} ended {m['status'].upper()}: {m.get('message', '')}")
    return "\n".join(lines)


def _measure(cfg: dict, spec, should_stop=None):
    """Simulate one run and compute its metrics: (result, metrics without the descriptive
    fields, controller)."""
    from blfmpc.sim.metrics import run_metrics

    controller = spec.make_controller()
    res = spec.simulate(should_stop=should_stop, controller=controller)
    if res.status == "interrupted":
        return res, None, controller
    m = run_metrics(res, **spec.metric_args)
    if "e_psiG" in res.data:  # issue 22: the few numbers single claims read (blfmpc.sim.claim_metrics)
        from blfmpc.sim.claim_metrics import claim_metrics

        m.update(claim_metrics(res.data, settle_tol=spec.metric_args["settle_tol"],
                               eps_max=spec.metric_args.get("eps_max")))
    if getattr(controller, "escape", None) is not None:  # issue 13: the remedy's checks
        m.update(controller.escape.metrics(res.data["t"], res.data["clearance"]))
        if controller.escape.kind == "vortex":  # issue 22, item 9: V and V_rep during the episodes
            from blfmpc.sim.claim_metrics import vortex_energy

            fp = controller.field
            m.update(vortex_energy(res.data, controller.escape.events, fp.r_o, fp.attractive))
    if cfg["experiment"].get("escapes") is not None and spec.metric_args["field"] is not None:
        # arrival at the paper field's rest point, alike for every arm of a method that steers by it
        from blfmpc.sim.metrics import arrival_metrics
        m.update(arrival_metrics(res.data["t"], res.data["x"], res.data["y"], spec.world.target, spec.models,
                                 spec.metric_args["field"], cfg["escape"]["rest_radius"]))
    return res, m, controller


def stability_draws(cfg: dict) -> int:
    """``output.stability_draws`` (0: no probe), checked: raises ConfigError."""
    from blfmpc.errors import ConfigError

    k = cfg.get("output", {}).get("stability_draws", 0)
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= 64:
        raise ConfigError("output.stability_draws", k, "must be an integer from 0 to 64")
    return k


def perturbed_spec(cfg: dict, spec, values):
    """``spec`` rebuilt with its case's start (x0, y0), ``vehicle.psi0`` and target (x_T, y_T)
    replaced by ``values`` = (x0, y0, psi0, x_T, y_T): the controller, its field and the goal test
    all see the moved target, so the perturbation enters every step, not only the first."""
    import copy

    from blfmpc.pipeline.config import build

    c = copy.deepcopy(cfg)
    case = next(k for k in c["experiment"]["cases"] if str(k.get("name")) == spec.case)
    case["start"], case["target"] = [values[0], values[1]], [values[3], values[4]]
    c["vehicle"]["psi0"] = values[2]
    c["experiment"]["cases"] = [case]
    runs, _ = build(c)
    return next(r for r in runs if r.run_id == spec.run_id)


def probe_run(cfg: dict, spec, base: dict, draws: int, should_stop=None) -> dict | None:
    """issue 18: ``spec`` rerun ``draws`` times with its initial state and its target moved by
    a few ulps (blfmpc.analysis.stability); the stability block against the nominal metrics ``base``, or
    None when a rerun was interrupted."""
    from blfmpc.analysis import stability

    class _Stop(Exception):
        pass

    def measure(values):
        _, m, _ = _measure(cfg, perturbed_spec(cfg, spec, values), should_stop)
        if m is None:
            raise _Stop
        return m

    try:
        return stability.probe(f"{cfg['experiment']['name']}/{spec.run_id}", (*spec.world.start, *spec.world.target),
                               measure, base, draws)
    except _Stop:
        return None


def execute(cfg: dict, log=None, probe: int | None = None) -> dict:
    """Build the runs of ``cfg``'s experiment, simulate them and return
    ``{"records": [...], "metrics": {run_id: {...}}, "notes": {...}, "interrupted": msg|None}``
    without writing anything (``run`` does the writing). ``probe``: perturbed reruns per run
    for its ``stability`` block (issue 18; None: ``output.stability_draws``, 0: none)."""
    from blfmpc.pipeline import guard
    from blfmpc.pipeline.config import build
    from blfmpc.analysis.plotting import Record

    log = log or (lambda *_: None)
    draws = stability_draws(cfg) if probe is None else int(probe)
    runs, notes = build(cfg)
    records, metrics = [], {}
    for i, spec in enumerate(runs):
        t0 = time.perf_counter()
        with guard.deferred():  # a signal ends the loop (status interrupted), then is raised here
            res, m, controller = _measure(cfg, spec, guard.stop_requested)
            st = probe_run(cfg, spec, m, draws, guard.stop_requested) if m is not None and draws else None
        wall = time.perf_counter() - t0
        if res.status == "interrupted" or (draws and st is None):
            return {"records": records, "metrics": metrics, "notes": notes,
                    "interrupted": f"run {i + 1}/{len(runs)} ({spec.run_id}): {res.message if m is None else 'interrupted'}"}
        m.update({"case": spec.case, "method": spec.method, "reading": spec.reading, "label": spec.label,
                  "message": res.message})
        if st is not None:
            m["stability"] = st
        metrics[spec.run_id] = m
        records.append(Record(spec.run_id, spec.case, spec.method, spec.reading, spec.label, res, m,
                              {k: spec.metric_args[k] for k in ("eps_max", "omega_max")}, spec.construction))
        log(f"[{i + 1}/{len(runs)}] {spec.run_id}: {res.status} at t = {res.data['t'][-1]:.2f} s "
            f"({len(res)} steps, {wall:.2f} s wall" + (f", {draws} perturbed reruns" if draws else "") +
            (", ROUNDING-SENSITIVE" + (f" (flips: {', '.join(st['flips'])})" if st["flips"] else "")
             if st and st["rounding_sensitive"] else "") + ")")
    return {"records": records, "metrics": metrics, "notes": notes, "interrupted": None}


def _stage(cfg: dict, out: dict, writer, figures_dir: Path, log) -> None:
    """Stage every output of ``out`` in ``writer`` (nothing outside its staging directory is
    touched until ``writer.commit()``)."""
    from blfmpc.analysis.plotting import FIGURES
    from blfmpc.pipeline.summary import stage_rows, table_rows

    exp, opt = cfg["experiment"], cfg["output"]
    if opt["write_trajectories"]:
        for rec in out["records"]:
            writer.add_text(writer.table_dir / "runs" / f"{rec.run_id}.csv",
                            rec.result.frame().to_csv(index=False, float_format="%.10g"))
    if opt["write_figures"]:
        import matplotlib.pyplot as plt

        for name in exp["figures"]:
            fig = FIGURES[name](out["records"])
            writer.add_figure(fig, figures_dir / name)
            plt.close(fig)
            log(f"figure {figures_dir / name}.png")
    doc = {"experiment": exp["name"], "title": exp["title"], "runs": out["metrics"], "notes": out["notes"]}
    writer.add_json(writer.table_dir / "metrics.json", doc)
    stage_rows(writer, table_rows(out["metrics"]))  # one row per run for `dvc metrics show`


def exp_choice(overrides) -> str | None:
    """The ``exp=`` group chosen on the command line (``+exp=table4`` -> ``table4``)."""
    for ov in overrides:
        key, _, value = ov.lstrip("+~").partition("=")
        if key == "exp":
            return value
    return None


def figure_owners() -> dict[str, str]:
    """figure name -> the experiment whose conf/exp file lists it."""
    import yaml

    from blfmpc.pipeline.config import conf_dir

    owners = {}
    for path in sorted((conf_dir() / "exp").glob("*.yaml")):
        exp = (yaml.safe_load(path.read_text()) or {}).get("experiment", {}) or {}
        for fig in exp.get("figures") or []:
            owners.setdefault(str(fig), str(exp.get("name", path.stem)))
    return owners


def _inside(base: Path, key: str, value) -> Path:
    """``value`` as a directory: absolute as given, relative resolved under ``base`` and required
    to stay inside it."""
    from blfmpc.errors import ConfigError

    if not isinstance(value, str) or not value.strip() or "\0" in value:
        raise ConfigError(key, value, "must be a non-empty directory path")
    path = Path(value)
    if path.is_absolute():
        return path
    full = (base / path).resolve()
    if full != base.resolve() and base.resolve() not in full.parents:
        raise ConfigError(key, value, f"a relative path must stay inside {base} (use an absolute path to write elsewhere)")
    return base / path


def output_dirs(cfg: dict, sweep_index=None, overrides=()) -> tuple[Path, Path, Path]:
    """(results root, this table's directory, figures directory) after the containment rules:
    relative paths resolve against the working directory (``blfmpc.pipeline.paths``) and stay
    inside it; no folder is the file system root or a checkout's sources; the table's directory
    is new, empty or this table's own (``blfmpc.pipeline.io.claim_output_folder``)."""
    from blfmpc.pipeline.io import claim_output_folder, refuse_checkout_folder, refuse_writer_folder

    exp, opt = cfg["experiment"], cfg["output"]
    base = output_root()
    results_root = _inside(base, "output.results_dir", opt["results_dir"])
    figures_dir = _inside(base, "output.figures_dir", opt["figures_dir"])
    refuse_checkout_folder("output.results_dir", opt["results_dir"], results_root)
    table_dir = results_root / exp["name"]
    if sweep_index is not None:
        varied = [o for o in overrides if not o.lstrip("+~").startswith(("exp=", "output."))]
        slug = re.sub(r"[^A-Za-z0-9_.=-]+", "_", "_".join(varied))[:80]
        table_dir = results_root / "sweeps" / exp["name"] / f"{sweep_index:03d}_{slug or 'base'}"
        figures_dir = table_dir / "figures"
    else:
        refuse_writer_folder("output.figures_dir", opt["figures_dir"], figures_dir, {"experiment": exp["name"]})
    claim_output_folder("output.results_dir", opt["results_dir"], table_dir, {"experiment": exp["name"]},
                        own_names=OWN_NAMES)
    return results_root, table_dir, figures_dir


def check(cfg: dict, sweep_index=None, overrides=()) -> tuple[list, dict]:
    """Every check that needs no simulation, in order: names are identifiers, the selection is
    not empty, figures exist and belong to this experiment, output paths are contained, the size
    is within ``output.max_rows``; then ``blfmpc.pipeline.config.build``. Returns build's runs and notes;
    raises ConfigError (nothing is written)."""
    from blfmpc.pipeline.config import available_experiments, build
    from blfmpc.errors import ConfigError
    from blfmpc.analysis.plotting import FIGURES

    exp, opt = cfg["experiment"], cfg["output"]
    if not isinstance(exp.get("name"), str) or not NAME.fullmatch(exp["name"]):
        raise ConfigError("experiment.name", exp.get("name"), "must be a name of letters, digits, '_' or '-'")
    if exp["name"] in RESERVED:
        raise ConfigError("experiment.name", exp["name"], f"is reserved (results/{exp['name']}/ holds other outputs)")
    if exp.get("grid") is not None:
        raise ConfigError("experiment.grid", exp["name"], "a grid experiment: run it with python -m experiments.marine")
    chosen = exp_choice(overrides) or "table1"  # conf/config.yaml's own experiment is table1
    if overrides and exp["name"] in available_experiments() and exp["name"] != chosen:
        raise ConfigError("experiment.name", exp["name"], f"is the name of conf/exp/{exp['name']}.yaml's table; "
                                                          f"a variant of {chosen} needs a name of its own")
    for i, case in enumerate(exp.get("cases") or []):
        name = case.get("name") if isinstance(case, dict) else None
        if not isinstance(name, str) or not NAME.fullmatch(name):
            raise ConfigError(f"experiment.cases[{i}].name", name, "must be a name of letters, digits, '_' or '-'")
    if not exp.get("cases") and _own_cases(chosen):
        raise ConfigError("experiment.cases", exp.get("cases"), f"must name at least one case: {chosen} is a scenario "
                                                                f"table (only Table 1, the parameters, runs none)")
    if exp.get("cases"):
        if not exp.get("methods"):
            raise ConfigError("experiment.methods", exp.get("methods"), "must name at least one method")
        if exp.get("readings") is not None and not exp["readings"]:
            raise ConfigError("experiment.readings", exp["readings"], "must name at least one reading (or be null)")
    owners = figure_owners()
    for i, name in enumerate(exp["figures"]):
        if name not in FIGURES:
            raise ConfigError(f"experiment.figures[{i}]", name, f"must be one of {', '.join(FIGURES)}")
        owner = owners.get(name)
        if (opt["write_figures"] and sweep_index is None and owner not in (None, exp["name"])
                and opt["figures_dir"] == _default_figures_dir()):
            raise ConfigError(f"experiment.figures[{i}]", name,
                              f"{opt['figures_dir']}/{name} belongs to {owner}; set output.figures_dir to a "
                              f"directory of this experiment's own or output.write_figures=false")
    output_dirs(cfg, sweep_index, overrides)
    try:
        runs, notes = build(cfg)
    except ConfigError as exc:
        raise _which_model(cfg, exc) from None
    check_size(cfg, runs)
    return runs, notes


def _own_cases(name: str) -> bool:
    """conf/exp/<name>.yaml lists scenario cases of its own (Table 1's file has none)."""
    import yaml

    from blfmpc.pipeline.config import conf_dir

    path = conf_dir() / "exp" / f"{name}.yaml"
    if not path.is_file():
        return False
    return bool(((yaml.safe_load(path.read_text()) or {}).get("experiment") or {}).get("cases"))


def _which_model(cfg: dict, exc):
    """A start/target inside an obstacle's safety set: say when it is only the baseline's
    equivalent circle (not the ellipse) that contains it."""
    from blfmpc.pipeline.config import build
    from blfmpc.errors import ConfigError

    methods = cfg["experiment"].get("methods") or []
    if "safety set of obstacle" not in str(exc.rule) or "baseline" not in methods or methods == ["baseline"]:
        return exc
    try:
        build({**cfg, "experiment": {**cfg["experiment"], "methods": [m for m in methods if m != "baseline"]}})
    except ConfigError:
        return exc
    return ConfigError(exc.key, exc.value, f"{exc.rule}, the equivalent circle of the baseline method [11] "
                                           f"(baseline.circle_source, baseline.circle_form), not the ellipse")


def _default_figures_dir() -> str:
    import yaml

    from blfmpc.pipeline.config import conf_dir

    return str((yaml.safe_load((conf_dir() / "config.yaml").read_text()) or {}).get("output", {}).get("figures_dir"))


ROW_BYTES = 8 * 48  # an upper estimate of a trajectory row (states, inputs, diagnostics) in bytes


def check_size(cfg: dict, runs: list) -> None:
    """Refuse, before allocating, a run set whose trajectories exceed ``output.max_rows`` rows
    (rows = (sim.t_max / sim.dt + 1) x runs) or whose MPC matrices exceed the same memory
    (about (8 mpc.p + 3 mpc.c) x mpc.c numbers per controller)."""
    import math

    from blfmpc.errors import ConfigError

    limit = cfg["output"].get("max_rows")
    if not isinstance(limit, int) or isinstance(limit, bool) or limit <= 0:
        raise ConfigError("output.max_rows", limit, "must be a positive integer")
    if not runs:
        return
    sim = runs[0].settings
    per_run = math.ceil(sim.t_max / sim.dt) + 1
    rows = per_run * len(runs)
    if rows > limit:
        raise ConfigError("sim.t_max / sim.dt", f"{sim.t_max:g} / {sim.dt:g}",
                          f"{rows:,} trajectory rows ({per_run:,} per run x {len(runs)} runs, about "
                          f"{rows * ROW_BYTES / 2**30:.1f} GiB) exceed output.max_rows = {limit:,}")
    p, c = cfg["mpc"]["p"], cfg["mpc"]["c"]
    numbers = (8 * p + 3 * c) * c + p * p
    if numbers * 8 > limit * ROW_BYTES:
        raise ConfigError("mpc.p, mpc.c", (p, c), f"MPC matrices of about {numbers * 8 / 2**30:.1f} GiB exceed the "
                                                  f"memory that output.max_rows = {limit:,} allows")


def _note(msg: str) -> None:
    print(f"note: {msg}", file=sys.stderr, flush=True)


def run(cfg: dict, sweep_index: int | None = None, overrides=()) -> dict:
    """Run ``cfg``'s experiment and write its outputs; returns the metrics document.
    Raises ConfigError on invalid input; returns ``{"interrupted": msg}`` when stopped.
    The table's files are staged and committed together under a lock (see blfmpc.pipeline.io)."""
    from blfmpc.pipeline import guard
    from blfmpc.pipeline.config import library_params
    from blfmpc.pipeline.io import TableWriter, dumps_json, table_lock, verify_outputs
    from blfmpc.pipeline.summary import STALE

    exp, opt = cfg["experiment"], cfg["output"]
    check(cfg, sweep_index, overrides)
    guard.checkpoint("checked")
    _, results_dir, figures_dir = output_dirs(cfg, sweep_index, overrides)
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if opt["progress"] else (lambda *_: None)
    meta = {"experiment": exp["name"], "exp": exp_choice(overrides)}
    with table_lock(results_dir):
        guard.checkpoint("locked")
        problem = verify_outputs(results_dir)
        if problem:
            _note(f"{problem}; this run replaces the table's outputs")
        if not exp["cases"]:
            library_params(cfg)  # validate
            params = _params_view(cfg)
            with TableWriter(results_dir, meta) as w:
                w.add_json(results_dir / "params.json", params)
                guard.checkpoint("staged")
                w.commit()
            print(dumps_json(params), end="")
            return {"experiment": exp["name"], "runs": {}}

        def progress(msg):
            log(msg)
            guard.checkpoint("simulated")

        out = execute(cfg, log=progress)
        if out["interrupted"]:
            guard.note_interrupted(out["interrupted"])
            return {"interrupted": out["interrupted"]}
        with TableWriter(results_dir, meta, stale_globs=STALE) as w:
            _stage(cfg, out, w, figures_dir, log)
            guard.checkpoint("staged")
            w.commit()
        guard.checkpoint("committed")
    print(summary_table(exp["name"], exp["title"], out["metrics"]))
    if out["notes"].get("overlaps"):
        print(f"  note: overlapping obstacle safety sets: {out['notes']['overlaps']}")
    print(f"  wrote {shown(results_dir / 'metrics.json')}" +
          (f" and {len(exp['figures'])} figure(s) in {shown(figures_dir)}/" if opt["write_figures"] and exp["figures"] else ""))
    return {"experiment": exp["name"], "runs": out["metrics"]}


def _job(cfg: dict, overrides, index) -> int:
    res = run(cfg, index, overrides)
    return EXIT_INTERRUPTED if "interrupted" in res else 0


def _prepare(cfg: dict, overrides, index) -> None:
    check(cfg, index, overrides)


def tables_main(argv) -> int:
    """The paper tables' runner alone (no dispatch): compose, check, run, one line per failure.
    Without arguments it prints `USAGE` on stderr and exits 2, writing nothing; overrides
    without ``+exp=NAME`` are one line and exit 2 (options, ``--help`` too, go to main_with)."""
    from blfmpc.pipeline.cli import EXIT_CONFIG

    argv = list(argv)
    if not argv:
        print(USAGE, file=sys.stderr)
        return EXIT_CONFIG
    options = [a for a in argv if a.startswith("-") and a not in ("-m", "--multirun")]
    if exp_choice(argv) is None and not options:   # --help, --cfg job and unknown options: main_with's
        print("error: exp = None: no experiment chosen; add +exp=NAME (+exp=table1 writes Table 1's parameters; "
              "--help lists the rest)", file=sys.stderr)
        return EXIT_CONFIG
    return main_with(argv, _job, USAGE, prepare=_prepare)
