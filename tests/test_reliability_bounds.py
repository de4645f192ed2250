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
    (["+exp=table4", "plant=marine", "marine.safety_radius=1e300"], "marine.safety_radius = 1e+300", "at most 1e+06 m"),
    (["+exp=table4", "plant=marine", "marine.current.speed=1e300"], "marine.current.speed = 1e+300", "top speed"),
    (["+exp=table4", "plant=marine", "marine.current.speed=3.5"], "marine.current.speed = 3.5", "top speed"),
    (["+exp=table4", "plant=marine", "marine.current.direction=1e300"], "marine.current.direction = 1e+300", "+/-1e+06"),
    (["+exp=table4", "experiment.methods=[modulation]", "modulation.k=1e308"], "modulation.k = 1e+308", "at most 1e+06"),
    (["+exp=table4", "experiment.methods=[modulation]", "modulation.rho=1e-300"], "modulation.rho = 1e-300",
     "0.01 to 100"),
    (["+exp=table4", "experiment.cases.0.obstacles.0.R_o=1e300"], "obstacles[0].R_o = 1e+300", "safety semi-axis"),
    (["+exp=table4", "experiment.cases.0.obstacles.0.R_o=1e-300"], "obstacles[0].R_o = 1e-300", "safety semi-axis"),
    (["+exp=table4", "experiment.cases.0.obstacles.0.a=1e300"], "obstacles[0].a = 1e+300", "safety semi-axis"),
    (["+exp=table4", "experiment.cases.0.obstacles.0.a=1e-300"], "obstacles[0].a = 1e-300", "safety semi-axis"),
    (["+exp=table4", "experiment.cases.0.obstacles=[{type:polygon,vertices:[[3,3],[5,3],[4,5]]}]"],
     "error: proposed.construction = 'paper'", "needs a rectangle"),
    (["+exp=table4", "experiment.methods=[proposed,proposed]"], "experiment.methods[1] = 'proposed'", "repeats"),
    (["+exp=table4", "plant=marine", "marine.footprint_radius=50"], "marine.footprint_radius = 50.0",
     "footprint at the start"),
    (["+exp=table5_escape", "experiment.escapes=[vortex,vortex]"], "experiment.escapes[1] = 'vortex'", "repeats"),
])
def test_table_values_beyond_their_bound_are_one_line(argv, key, rule, capsys, tmp_path):
    code = run_mod.main([*argv, f"output.results_dir={tmp_path}", f"output.figures_dir={tmp_path}/f"])
    line = _one_line(code, capsys.readouterr().err)
    assert key in line and rule in line, line
    assert not any(tmp_path.iterdir()), "a refused config wrote something"


def test_error_values_print_as_typed_not_as_numpy_reprs():
    import numpy as np

    from blfmpc.errors import ConfigError

    msg = str(ConfigError("vertices", ((np.float64(3.0), np.float64(2.5)),), "x"))
    assert msg == "vertices = ((3.0, 2.5),): x", msg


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
    (["benchmark.time_budget={floor:0.001,factor:2,v_ref:null}"], "benchmark.time_budget.floor = 0.001",
     "must be >= sim.dt"),
    (["benchmark=hull", "plant=marine", "marine.footprint_radius=50"], "marine.footprint_radius = 50.0",
     "benchmark.generator.safety_margin = 1.4 m"),
])
def test_benchmark_sizes_beyond_their_bound_are_one_line(extra, key, rule, capsys, tmp_path):
    from experiments.benchmark import main

    out = tmp_path / "out"
    line = _one_line(main([*BENCH, f"benchmark.out_dir={out}", *extra]), capsys.readouterr().err)
    assert key in line and rule in line, line
    assert not out.exists()


def test_a_scenario_files_start_under_the_footprint_is_refused_as_in_the_tables(tmp_path, capsys):
    """The tables' rule for a file set: a footprint touching an obstacle at a scenario's start."""
    from experiments.benchmark import main

    path = tmp_path / "set.json"
    path.write_text(json.dumps({"scenarios": [{"id": "s1", "start": [0.0, 0.0, 0.0], "target": [9.0, 0.0],
                                               "obstacles": [{"type": "circle", "center": [0.0, 3.0], "radius": 1.0}]}]}))
    out = tmp_path / "out"
    line = _one_line(main(["output.progress=false", "benchmark.workers=1", "sim.t_max=2", "benchmark.figures=false",
                           "benchmark=hull", "plant=marine", "benchmark.n_scenarios=1", f"benchmark.scenarios={path}",
                           "marine.footprint_radius=2.5", "marine.safety_radius=0.1", f"benchmark.out_dir={out}"]),
                     capsys.readouterr().err)
    assert "marine.footprint_radius = 2.5" in line and "scenarios[0](id=s1)" in line, line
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


# ---- user files: regular files only, one line for anything else ------------------------------------
def _fifo(tmp_path) -> Path:
    path = tmp_path / "fifo"
    os.mkfifo(path)
    return path


def _returns_within(fn, seconds=20.0):
    """fn() in a daemon thread: (True, its result, its exception or None) when it returned in
    time, else (False, None, None): a FIFO blocks open() until a writer comes, which a test must
    not wait for."""
    import threading

    box = {}

    def target():
        try:
            box["result"] = fn()
        except BaseException as exc:  # noqa: BLE001
            box["exc"] = exc
    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(seconds)
    return (not th.is_alive()), box.get("result"), box.get("exc")


def test_a_fifo_as_the_scenario_set_is_refused_without_blocking(tmp_path):
    from blfmpc.errors import ConfigError
    from blfmpc.geometry.scenarios import load_set

    path = _fifo(tmp_path)
    done, _, exc = _returns_within(lambda: load_set(path, {"K_o": 1.0, "sigma": 1.0, "R_o": 1.0}))
    assert done, "load_set blocked in open() on a FIFO"
    assert isinstance(exc, ConfigError) and exc.key == "benchmark.scenarios" and "regular file" in exc.rule, exc


def test_a_repeated_key_in_a_scenario_file_is_refused(tmp_path):
    from blfmpc.errors import ConfigError
    from blfmpc.geometry.scenarios import load_set

    path = tmp_path / "set.json"
    path.write_text('{"scenarios": [{"id": "a", "start": [0, 0, 0], "start": [1, 1, 0], "target": [5, 5], '
                    '"obstacles": []}]}')
    with pytest.raises(ConfigError) as exc:
        load_set(path, {"K_o": 1.0, "sigma": 1.0, "R_o": 1.0})
    assert exc.value.key == "benchmark.scenarios" and "'start' twice" in exc.value.rule, str(exc.value)


def _entry(module: str, *args, timeout=120):
    res = subprocess.run([sys.executable, "-m", module, *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                         timeout=timeout)
    return res.returncode, res.stderr


def _aggregates_like(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("make, rule", [
    (lambda t: _aggregates_like(t, "empty.json", "{}"), "not a benchmark's aggregates.json"),
    (lambda t: _aggregates_like(t, "list.json", "[]"), "not a benchmark's aggregates.json"),
    (lambda t: ROOT / "results" / "table4" / "metrics.json", "not a benchmark's aggregates.json"),
    (lambda t: Path("/dev/zero"), "not a regular file"),
    (_fifo, "not a regular file"),
    (lambda t: t, "is a directory"),
])
def test_benchmark_report_refuses_what_is_not_an_aggregates_file(make, rule, tmp_path, capsys):
    from experiments.benchmark_report import main

    path = make(tmp_path)
    done, code, exc = _returns_within(lambda: main([str(path)]))
    assert done and exc is None, f"benchmark_report blocked, kept reading or raised: {exc!r}"
    line = _one_line(code, capsys.readouterr().err)
    assert line.startswith(f"error: aggregates = {str(path)[:40]!r}"[:-1]) and rule in line, line


# ---- entry points: command line -> the one line (exit 2) ---------------------------------------------
ENTRY_CASES = [
    ("blfmpc.pipeline.table5_search", ["/nonexistent/search.yaml"], "search = '/nonexistent/search.yaml': does not exist"),
    ("blfmpc.pipeline.table5_search", ["--bogus"], "'--bogus': unknown option"),
    ("blfmpc.pipeline.table5_search", ["/tmp"], "search = '/tmp': is a directory"),
    ("blfmpc.pipeline.table5_search", ["a.yaml", "b.yaml"], "'b.yaml': unexpected argument"),
    ("blfmpc.pipeline.bench_marine", ["--current", "nan", "0"], "--current = [nan, 0.0]: gives marine.current.speed = nan"),
    ("blfmpc.pipeline.bench_marine", ["--current", "1e300", "0"], "top speed"),
    ("blfmpc.pipeline.bench_marine", ["--current", "0.1", "1e300"], "marine.current.direction = 1e+300"),
    ("blfmpc.pipeline.bench_marine", ["--deadzone", "5"], "--deadzone = 5.0"),
    ("blfmpc.pipeline.bench_marine", ["--deadzone", "-1"], "--deadzone = -1.0"),
    ("blfmpc.pipeline.bench_marine", ["--bogus"], "unrecognized arguments: --bogus"),
    ("experiments.escape_timing", ["--repeats", "0"], "--repeats = 0"),
    ("experiments.escape_timing", ["--bogus"], "unrecognized"),
    ("experiments.report_escape", ["garbage", "--x"], "garbage"),
    ("experiments.check_outputs", ["--sensitive", "-3"], "--sensitive = '-3': must be one number of runs >= 1"),
    ("experiments.check_outputs", ["--sensitive", "0"], "--sensitive = '0'"),
    ("experiments.check_outputs", ["--sensitive", "x"], "--sensitive = 'x'"),
    ("experiments.check_outputs", ["--sensitive", "2", "extra"], "--sensitive = '2 extra'"),
]


@pytest.mark.parametrize("module, args, key", ENTRY_CASES)
def test_entry_point_bad_arguments_are_one_line(module, args, key, capsys):
    import importlib

    line = _one_line(importlib.import_module(module).main(args), capsys.readouterr().err)
    assert key in line, line


@pytest.mark.parametrize("text, rule", [
    ("alternatives: [", "cannot be read as YAML"),
    ("[]", "not a search spec"),
    ("alternatives: []\n", "not a search spec"),
])
def test_table5_search_malformed_spec_is_one_line(text, rule, tmp_path, capsys):
    from blfmpc.pipeline.table5_search import main

    path = tmp_path / "search.yaml"
    path.write_text(text)
    line = _one_line(main([str(path)]), capsys.readouterr().err)
    assert line.startswith("error: search = '") and rule in line, line   # the path, cut at 80 characters


@pytest.mark.parametrize("args, key", [
    (["--benchmark", "--benchmark-scenarios", "0"], "--benchmark-scenarios = 0"),
    (["--benchmark", "--benchmark-scenarios", "-5"], "--benchmark-scenarios = -5"),
    (["--benchmark", "--benchmark-scenarios", "10000000"], "--benchmark-scenarios = 10000000"),
    (["--benchmark", "--benchmark-speedup-scenarios", "0"], "--benchmark-speedup-scenarios = 0"),
])
def test_bench_scenario_counts_are_bounded(args, key, capsys, monkeypatch):
    import experiments.bench as bench

    monkeypatch.setattr(bench, "bench_benchmark", lambda *a: pytest.fail("the benchmark ran"))
    line = _one_line(bench.main(args), capsys.readouterr().err)
    assert key in line and "from 1 to 10000" in line, line


@pytest.mark.slow   # three arms' controllers over Table 5's run (~10 s)
def test_escape_timing_runs_and_writes_its_file(tmp_path):
    out = tmp_path / "timing.json"
    code, err = _entry("experiments.escape_timing", "--repeats", "1", "--out", out, timeout=600)
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert set(doc["call_us"]) == {"none", "vortex", "random_walk"} and doc["states"] > 1000


@pytest.mark.parametrize("text, rule", [
    ("thresholds: {a: 1\n", "cannot be read as YAML"),
    ("[]", "exactly the keys thresholds, claims"),
    ("thresholds: {a: x}\nclaims: []\n", "must map names to numbers"),
    ("thresholds: {a: 1}\nclaims: [{id: x}]\n", "lacks label"),
])
def test_report_with_a_malformed_claims_file_is_one_line(text, rule, tmp_path, capsys, monkeypatch):
    from blfmpc.pipeline import report as rp

    path = tmp_path / "claims.yaml"
    path.write_text(text)
    monkeypatch.setattr(rp, "CLAIMS", path)
    monkeypatch.setattr(rp, "atomic_write_text", lambda *a: pytest.fail("the report wrote a file"), raising=False)
    import blfmpc.pipeline.io as io

    monkeypatch.setattr(io, "atomic_write_text", lambda *a: pytest.fail("the report wrote a file"))
    line = _one_line(rp.main([]), capsys.readouterr().err)
    assert rule in line, line


def test_check_outputs_with_an_emptied_aggregates_file_is_one_line(tmp_path, capsys, monkeypatch):
    """A working tree whose results/benchmark/aggregates.json is {} against its committed
    version (a throw-away git repository, not this checkout)."""
    import experiments.check_outputs as co

    agg = tmp_path / "results" / "benchmark" / "aggregates.json"
    agg.parent.mkdir(parents=True)
    agg.write_text((ROOT / "results" / "benchmark" / "aggregates.json").read_text())
    git = lambda *a: subprocess.run(["git", "-c", "user.email=t@t", "-c", "user.name=t", *a], cwd=tmp_path,  # noqa: E731
                                    check=True, capture_output=True)
    git("init", "-q")
    git("add", "-A")
    git("commit", "-qm", "x")
    agg.write_text("{}")
    monkeypatch.setattr(co, "ROOT", tmp_path)
    line = _one_line(co.main([]), capsys.readouterr().err)
    assert "results/benchmark/aggregates.json" in line and "cannot be compared" in line, line
