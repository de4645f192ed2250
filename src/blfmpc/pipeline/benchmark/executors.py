"""The benchmark's executors (issue 9): one chunk run and written (`run_chunk`, the
picklable job), the pending chunks on a joblib process pool (``benchmark.executor = local``) or
as a SLURM job array through submitit (``executor = slurm``)."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Sequence

from blfmpc.pipeline.benchmark.plan import ChunkJob, chunk_scenarios
from blfmpc.pipeline.benchmark.spec import BenchSpec, budget_t_max
from blfmpc.pipeline.benchmark.store import parquet_bytes, sidecar, timing_path, write_parquet_bytes


_WATCH: dict = {}


def _orphaned(parent_pid: int) -> bool:
    import os

    return bool(parent_pid) and os.getpid() != parent_pid and os.getppid() != parent_pid


def _watch_parent(parent_pid: int) -> None:
    """In a pool worker: a daemon thread that ends the process (exit 1) within 0.2 s of its
    parent's death (a SIGKILLed benchmark left its loky workers writing chunks)."""
    import os
    import threading

    if not parent_pid or os.getpid() == parent_pid or _WATCH.get("pid") == parent_pid:
        return
    if _orphaned(parent_pid):
        os._exit(1)

    def loop():
        while True:
            time.sleep(0.2)
            if _orphaned(parent_pid):
                os._exit(1)
    threading.Thread(target=loop, name="blfmpc-parent-watch", daemon=True).start()
    _WATCH["pid"] = parent_pid


def run_chunk(job: ChunkJob) -> str:
    """Run every arm on every scenario of the chunk and write its Parquet file (atomically,
    with the config hash in the file's metadata). Returns the path. A worker of the local pool
    (``job.parent_pid``) stops as soon as its parent is gone, and writes nothing then."""
    import os

    import pandas as pd

    _watch_parent(job.parent_pid)
    from blfmpc.pipeline.bench_run import METRIC_KEYS, BenchParams, run_one

    params = {a["name"]: BenchParams.for_arm(job.cfg, a, job.defaults) for a in job.arms}
    budget = (job.cfg.get("benchmark") or {}).get("time_budget")   # issue 20: t_max per scenario, recorded per run
    rows, walls = [], []
    scen = chunk_scenarios(job)
    for s in scen:
        meta = s.get("meta", {})
        base = {"scenario": s["id"], "index": int(meta.get("index", -1)), "level": meta.get("level", "set"),
                "coverage": meta.get("coverage"), "n_obstacles": len(s["obstacles"]),
                "path_exists": bool(meta.get("path_exists")), "L_star": meta.get("L_star")}
        for arm in job.arms:
            p, extra = params[arm["name"]], {}
            if budget:
                extra["t_max"] = budget_t_max(budget, base["L_star"], p.lib["speed"].v_max)
                p = dataclasses.replace(p, lib={**p.lib, "sim": dataclasses.replace(p.lib["sim"], t_max=extra["t_max"])})
            t0 = time.perf_counter()
            m = run_one(s, arm, p)
            rows.append({**base, "arm": arm["name"], "construction": arm["construction"], "controller": arm["controller"],
                         **{k: m[k] for k in METRIC_KEYS}, **extra})
            walls.append(time.perf_counter() - t0)
    df = pd.DataFrame(rows)
    df["level"] = df["level"].astype(str)
    from blfmpc.pipeline.io import atomic_write_json

    data = parquet_bytes(df, job.config_hash)   # serialised before the last check, so that only the
    if _orphaned(job.parent_pid):                 # file writes (about a ms) can follow a parent's death
        os._exit(1)
    atomic_write_json(sidecar(Path(job.path)), scen)   # first: a chunk with a Parquet file has its scenarios
    write_parquet_bytes(Path(job.path), data)
    atomic_write_json(timing_path(Path(job.path)), {"wall_s": walls})   # outside the results: not deterministic
    return job.path


def run_local(jobs: Sequence[ChunkJob], workers: int, progress: bool) -> None:
    """joblib process pool (loky) of at most one worker per chunk and per core (`pool_size`), results as they finish, a
    tqdm bar with an ETA; each worker watches this process and ends with it."""
    import dataclasses
    import os

    from joblib import Parallel, delayed
    from tqdm import tqdm

    from blfmpc.pipeline.extras import pool_size

    workers = pool_size(workers, len(jobs))
    if workers > 1:
        jobs = [dataclasses.replace(j, parent_pid=os.getpid()) for j in jobs]
    bar = tqdm(total=len(jobs), unit="chunk", desc="benchmark", disable=not progress, file=sys.stderr)
    try:
        if workers == 1:
            for j in jobs:
                run_chunk(j)
                bar.update(1)
        else:
            for _ in Parallel(n_jobs=workers, return_as="generator_unordered")(delayed(run_chunk)(j) for j in jobs):
                bar.update(1)
    finally:
        bar.close()


def run_slurm(jobs: Sequence[ChunkJob], spec: BenchSpec, folder: Path, progress: bool) -> None:
    """A SLURM job array through submitit (``executor.map_array``); ``slurm.cluster=local`` or
    ``debug`` runs the same path with submitit's local or debug executor."""
    import submitit
    from tqdm import tqdm

    sl = spec.slurm
    ex = submitit.AutoExecutor(folder=str(folder), cluster=sl["cluster"])
    params = {"timeout_min": int(sl["time_min"]), "mem_gb": float(sl["mem_gb"]), "cpus_per_task": 1,
              "slurm_array_parallelism": int(sl["array_parallelism"]), "name": f"blfmpc-bench-{spec.name}"}
    if sl["partition"]:
        params["slurm_partition"] = sl["partition"]
    ex.update_parameters(**params)
    handles = ex.map_array(run_chunk, list(jobs))
    bar = tqdm(total=len(handles), unit="chunk", desc="benchmark (submitit)", disable=not progress, file=sys.stderr)
    try:
        pending = list(handles)
        while pending:
            still = []
            for h in pending:
                if h.done():
                    h.result()     # raises the job's exception here
                    bar.update(1)
                else:
                    still.append(h)
            pending = still
            if pending:
                time.sleep(0.5)
    finally:
        bar.close()
