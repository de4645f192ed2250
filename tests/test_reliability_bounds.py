"""Hostile inputs of the new surfaces: every size a user can set is bounded (a one-line refusal
naming the key and the bound, exit 2, before anything is allocated or written), process pools
get no more workers than runs and cores, user files are read only when they are regular files,
and the entry points answer bad arguments and malformed inputs with one line, never a traceback.
docs/reliability.md ("Which sizes are bounded") lists the bounds and why."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from blfmpc.pipeline import entry as run_mod

ROOT = Path(__file__).resolve().parent.parent
BENCH = ["output.progress=false", "benchmark.workers=1", "sim.t_max=2", "benchmark.figures=false",
         "benchmark.n_scenarios=2"]


def _one_line(code, err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (code, err)
    return lines[0]


# ---- tables (experiments.run): the key, its value and the bound ------------------------------------
@pytest.mark.parametrize("argv, key, rule", [
    (["+exp=table5", "field.goal_factor=400"], "field.goal_factor = 400.0", "at most 12"),
    (["+exp=table5", "field.goal_factor=1e300"], "field.goal_factor = 1e+300", "at most 12"),
    (["+exp=table5", "field.goal_factor=2", "field.goal_scale=1e-300"], "field.goal_scale = 1e-300", "0.001 to 1000"),
    (["+exp=table5", "field.goal_factor=2", "field.goal_scale=1e300"], "field.goal_scale = 1e+300", "0.001 to 1000"),
    (["+exp=table5", "field.escape=roadmap", "escape.plan_margin=1e300", "escape.plan_lookahead=1"],
     "escape.plan_margin = 1e+300", "at most 1e+06 m"),
    (["+exp=table5", "field.escape=roadmap", "escape.plan_margin=0.1", "escape.plan_lookahead=1e300"],
     "escape.plan_lookahead = 1e+300", "at most 1e+06 m"),
    (["+exp=table4", "plant=marine", "marine.crossflow.strips=1000000000"], "marine.crossflow.strips = 1000000000",
     "at most 1000"),
])
def test_table_values_beyond_their_bound_are_one_line(argv, key, rule, capsys, tmp_path):
    code = run_mod.main([*argv, f"output.results_dir={tmp_path}", f"output.figures_dir={tmp_path}/f"])
    line = _one_line(code, capsys.readouterr().err)
    assert key in line and rule in line, line
    assert not any(tmp_path.iterdir()), "a refused config wrote something"


def test_goal_factor_at_its_bound_still_builds():
    from blfmpc.pipeline.config import build, compose

    build(compose(["+exp=table5", "field.goal_factor=12", "field.goal_scale=0.001", "experiment.readings=[exact]"]))


# ---- the benchmark's sizes --------------------------------------------------------------------------
@pytest.mark.parametrize("extra, key, rule", [
    (["benchmark.gallery.dpi=100000"], "benchmark.gallery.dpi = 100000", "from 10 to 200"),
    (["benchmark.gallery.frames=1000000000"], "benchmark.gallery.frames = 1000000000", "from 2 to 400"),
    (["benchmark.bootstrap_resamples=1000000000"], "benchmark.bootstrap_resamples = 1000000000", "100 to 100000"),
    (["benchmark.bootstrap_resamples=90000", "benchmark.n_scenarios=10000"], "benchmark.bootstrap_resamples = 90000",
     "at most 2e+08"),
])
def test_benchmark_sizes_beyond_their_bound_are_one_line(extra, key, rule, capsys, tmp_path):
    from experiments.benchmark import main

    out = tmp_path / "out"
    line = _one_line(main([*BENCH, f"benchmark.out_dir={out}", *extra]), capsys.readouterr().err)
    assert key in line and rule in line, line
    assert not out.exists()


def test_slurm_executor_without_slurm_is_one_line(capsys, tmp_path, monkeypatch):
    import shutil

    pytest.importorskip("submitit")
    from experiments.benchmark import main

    real = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None if name == "sbatch" else real(name, *a, **k))
    out = tmp_path / "out"
    line = _one_line(main([*BENCH, f"benchmark.out_dir={out}", "benchmark.executor=slurm"]), capsys.readouterr().err)
    assert "benchmark.executor = 'slurm'" in line and "sbatch" in line, line
    assert not out.exists()


# ---- process pools: no more workers than runs and cores ---------------------------------------------
def test_pool_size_is_capped_at_the_tasks_and_the_cores(monkeypatch):
    from blfmpc.pipeline.extras import pool_size

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert pool_size(100_000, 9) == 2 and pool_size(30, 1) == 1 and pool_size(1, 9) == 1


class _FakePool:
    seen: dict = {}

    def __init__(self, n_jobs, **kw):
        _FakePool.seen["n_jobs"] = n_jobs

    def __call__(self, gen):
        return [{"metrics": {"status": "reached"}} for _ in gen]


def test_benchmark_pool_is_capped_at_the_cores(monkeypatch):
    import dataclasses

    import joblib

    from blfmpc.pipeline.benchmark import executors

    monkeypatch.setattr(joblib, "Parallel", _FakePool)
    monkeypatch.setattr(executors, "run_chunk", lambda j: j)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)

    @dataclasses.dataclass(frozen=True)
    class J:
        parent_pid: int = 0

    executors.run_local([J()] * 5, 100_000, False)
    assert _FakePool.seen["n_jobs"] == 2


def test_marine_grid_pool_is_capped_at_the_runs_and_the_cores(monkeypatch, tmp_path):
    """experiment.grid.jobs = 100000 for 3 runs on 2 cores: a pool of 2 workers."""
    import joblib

    from blfmpc.pipeline.config import compose
    from blfmpc.pipeline.marine_grid import execute

    monkeypatch.setattr(joblib, "Parallel", _FakePool)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    cfg = compose(["+exp=marine", f"output.results_dir={tmp_path}/r", "experiment.grid.tables=[table4]",
                   "experiment.grid.current_speed=[0.0,0.1,0.2]", "experiment.grid.current_direction_deg=[0.0]",
                   "experiment.grid.deadzone_width=[0.0]", "experiment.grid.jobs=100000", "sim.t_max=2",
                   "output.progress=false"])
    out = execute(cfg, lambda m: None)
    assert _FakePool.seen["n_jobs"] == 2 and out["interrupted"] is None
