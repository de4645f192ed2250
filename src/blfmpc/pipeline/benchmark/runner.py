"""One benchmark end to end (issue 9): plan, run the pending chunks on the chosen executor,
aggregate, write ``aggregates.json``, ``summary.md``, the rows per arm, the set and the
figures, prune the chunk files of the configuration whose aggregates it replaces, print the summary."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from blfmpc.pipeline.benchmark.aggregate import aggregate, stability_of, summary_md, write_rows
from blfmpc.pipeline.benchmark.executors import run_local, run_slurm
from blfmpc.pipeline.benchmark.gallery import gallery
from blfmpc.pipeline.benchmark.plan import jobs_of, make_plan
from blfmpc.pipeline.benchmark.store import chunk_done, prune_stale, ran_scenarios, read_results, replaced_config


def perturbed_scenario(scenario: dict, k: int, draws: int) -> dict:
    """Scenario (JSON form) with its start (x0, y0, psi0) and target moved by a few ulps: draw
    ``k`` of `blfmpc.analysis.stability.perturbed_starts` seeded from
    ``benchmark/<scenario id>`` (so every arm and every benchmark of the same set reruns the
    same perturbed scenario; draws come in antithetic pairs)."""
    import copy

    from blfmpc.analysis.stability import perturbed_starts

    n = len(scenario["start"])
    v = perturbed_starts(tuple(scenario["start"]) + tuple(scenario["target"]), f"benchmark/{scenario['id']}", draws)[k]
    out = copy.deepcopy(scenario)
    out["start"], out["target"] = list(v[:n]), list(v[n:])
    return out


def draw_plan(plan, k: int):
    """The plan of perturbed draw ``k`` (1-based): the same chunks and config hash, its files in
    ``<out_dir>/chunks/draw-<k>/`` (inside the chunk folder, the stage's persistent output)."""
    import dataclasses

    return dataclasses.replace(plan, out_dir=plan.out_dir / "chunks" / f"draw-{k}")


def run_draws(plan, jobs, log, progress: bool, replaced: str | None = None) -> list:
    """Rerun every chunk ``benchmark.stability_draws`` times from its scenarios (as the
    nominal chunks ran them) perturbed by `perturbed_scenario`, on the same executor,
    resuming like the nominal chunks; returns [(aggregates, runs)] per draw. The draws' chunk
    files of the configuration ``replaced`` are removed as the nominal ones (`prune_stale`)."""
    import dataclasses

    spec = plan.spec
    K = spec.stability_draws
    nominal = list(ran_scenarios(plan))
    plans = [draw_plan(plan, k) for k in range(1, K + 1)]
    todo = []
    for k, dp in enumerate(plans):
        for j in jobs:
            dj = dataclasses.replace(j, path=str(dp.chunk_path(j.index)),
                                     scenarios=tuple(perturbed_scenario(nominal[i], k, K) for i in j.indices))
            if not chunk_done(Path(dj.path), plan.config_hash):
                todo.append(dj)
    for dp in plans:
        (dp.out_dir / "chunks").mkdir(parents=True, exist_ok=True)
    log(f"stability probe: {K} perturbed reruns of {len(jobs)} chunks; {len(jobs) * K - len(todo)} done, {len(todo)} to run")
    if todo:
        if spec.executor == "local":
            run_local(todo, spec.workers, progress)
        else:
            run_slurm(todo, spec, plan.out_dir / "submitit", progress)
    out = []
    for dp in plans:
        ddf = read_results(dp)
        out.append((aggregate(dp, ddf), ddf))
        prune_stale(dp, replaced)
    return out


class bench_lock:
    """``with bench_lock(out_dir):`` the table lock (``blfmpc.pipeline.io.table_lock``) on
    ``<out_dir>/.lock``, its busy message naming ``benchmark.out_dir`` (the table's names
    experiment.name, which the benchmark does not read)."""

    def __init__(self, out_dir):
        from blfmpc.pipeline.io import table_lock

        self._lock = table_lock(out_dir)

    def __enter__(self):
        from blfmpc.pipeline.io import LockBusy

        try:
            self._lock.__enter__()
        except LockBusy as exc:
            msg = str(exc).replace("another run of this table", "another run of this benchmark").replace(
                "set another experiment.name", "set another benchmark.out_dir")
            raise LockBusy(msg) from None
        return self

    def __exit__(self, *exc):
        return self._lock.__exit__(*exc)


def run(cfg: dict, log=None) -> dict:
    """Plan, run the pending chunks, aggregate and write. Returns the aggregates document
    (plus ``"skipped"``/``"ran"`` chunk counts). Raises ConfigError on bad input (before
    writing anything)."""
    from blfmpc.pipeline.io import atomic_write_json, atomic_write_text, save_figure
    from blfmpc.pipeline.io import write_set
    from blfmpc.pipeline.paths import shown

    progress = bool(cfg.get("output", {}).get("progress", True))
    log = log or ((lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda *_: None))
    plan = make_plan(cfg)
    spec = plan.spec
    replaced = replaced_config(plan.out_dir)   # read before this run's manifest replaces it
    jobs = jobs_of(plan)
    pending = [j for j in jobs if not chunk_done(Path(j.path), plan.config_hash)]
    log(f"benchmark {spec.name}: {plan.n} scenarios x {len(spec.arms)} arms in {len(jobs)} chunks "
        f"(config {plan.config_hash}); {len(jobs) - len(pending)} done, {len(pending)} to run on {spec.executor}")
    (plan.out_dir / "chunks").mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if pending:
        if spec.executor == "local":
            run_local(pending, spec.workers, progress)
        else:
            run_slurm(pending, spec, plan.out_dir / "submitit", progress)
    wall = time.perf_counter() - t0
    df = read_results(plan)
    doc = aggregate(plan, df)
    draw_wall = None
    if spec.stability_draws:
        t1 = time.perf_counter()
        doc["stability"] = stability_of(doc, df, run_draws(plan, jobs, log, progress, replaced))
        draw_wall = time.perf_counter() - t1
    atomic_write_json(plan.out_dir / "aggregates.json", doc)
    write_rows(plan.out_dir / "summary", df)
    atomic_write_text(plan.out_dir / "summary.md", summary_md(doc))
    if spec.write_set and plan.gen is not None:
        write_set(plan.out_dir / "scenarios.json", plan.defaults, ran_scenarios(plan))
    if spec.figures:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from blfmpc.analysis.benchmark_figures import fig_budget, fig_paired, fig_rates

        fig = fig_rates(doc)
        save_figure(fig, plan.out_dir / "rates_vs_density", formats=("png",))
        plt.close(fig)
        fig = fig_paired(df, doc)
        save_figure(fig, plan.out_dir / "paired_differences", formats=("png",))
        plt.close(fig)
        fig = fig_budget(doc)
        save_figure(fig, plan.out_dir / "reached_by_budget", formats=("png",))
        plt.close(fig)
        gallery(plan, df, plan.out_dir, log)
    pruned, kept = prune_stale(plan, replaced)
    if pruned:
        log(f"removed {pruned} chunk files of the configuration {replaced} whose aggregates this run replaces")
    if kept:
        log(f"kept the chunk files of {len(kept)} other configuration(s) ({', '.join(sorted(kept))}) in "
            f"{shown(plan.out_dir / 'chunks')}: a run of one resumes from them (delete chunk-*-<hash>.* to drop one)")
    steps = int(df["steps"].sum())
    timed = df["wall_s"].notna()
    run_wall = float(df.loc[timed, "wall_s"].sum())
    rate = float(df.loc[timed, "steps"].sum()) / run_wall if run_wall > 0 else math.nan
    print(summary_md(doc), end="")
    print(f"  chunks: {len(jobs) - len(pending)} skipped, {len(pending)} run in {wall:.1f} s wall; "
          f"{steps} simulated steps, {rate:.0f} steps/s per worker (runs timed on this machine)")
    if draw_wall is not None:
        print(f"  stability probe: {spec.stability_draws} perturbed reruns of every run in {draw_wall:.1f} s wall")
    print(f"  wrote {shown(plan.out_dir / 'aggregates.json')}, summary.md" + (", figures" if spec.figures else ""))
    return {**doc, "ran": len(pending), "skipped": len(jobs) - len(pending)}
