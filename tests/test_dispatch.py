"""One entry point for every experiment (issue 19, item 4): ``python -m experiments.run
+exp=NAME`` runs the tables itself and hands marine, table5_search and the benchmarks to their
own runners (blfmpc.pipeline.entry, experiments/_dispatch.py); an unknown name is one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from blfmpc.pipeline import entry as run_cli

ROOT = Path(__file__).resolve().parent.parent
TINY = ["benchmark.n_scenarios=2", "benchmark.generator.field=[8.0,8.0]", "benchmark.generator.level_kind=count",
        "benchmark.generator.levels=[0,1]", "sim.t_max=1.0", "benchmark.figures=false", "output.progress=false",
        "benchmark.bootstrap_resamples=100", "benchmark.workers=1",
        "benchmark.arms=[{name:e,construction:mvee,controller:proposed},{name:c,construction:min_circle,controller:proposed}]"]


@pytest.mark.parametrize("name, usage", [("marine", "usage: python -m experiments.marine"),
                                         ("table5_search", "usage: python -m experiments.run +exp=table5_search"),
                                         ("benchmark", "usage: python -m experiments.benchmark"),
                                         ("interpretations", "usage: python -m experiments.interpretations"),
                                         ("table4", "usage: python -m experiments.run")])
def test_every_experiment_name_reaches_its_runner(name, usage, capsys):
    assert run_cli.main([f"+exp={name}", "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(usage), out[:200]


def test_unknown_name_is_one_line_listing_every_experiment(capsys):
    assert run_cli.main(["+exp=nope", "mpc.p=10"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: exp = 'nope': unknown experiment (available: ")
    assert all(n in err for n in ("benchmark", "marine", "table5_search", "table5_escape", "rotated", "table7"))


def test_table5_search_takes_no_overrides(capsys):
    assert run_cli.main(["+exp=table5_search", "sim.t_max=3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'sim.t_max=3'" in err


@pytest.mark.slow   # a subprocess or a timed kill: the default run stays short; CI's -m slow runs it
def test_benchmark_through_the_single_entry_point_is_the_benchmark_command(tmp_path):
    """Same overrides, same files: +exp=benchmark only chooses the runner (one subprocess each,
    as a user runs them; a bad value is the benchmark's own one-line error)."""
    outs = {}
    for via, cmd in (("run", ["experiments.run", "+exp=benchmark"]), ("benchmark", ["experiments.benchmark"])):
        out = tmp_path / via
        p = subprocess.run([sys.executable, "-m", *cmd, *TINY, f"benchmark.out_dir={out}"], cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        outs[via] = ((out / "aggregates.json").read_text(), (out / "summary.md").read_text())
    assert outs["run"] == outs["benchmark"] and json.loads(outs["run"][0])["n_runs"] == 4
    bad = subprocess.run([sys.executable, "-m", "experiments.run", "+exp=benchmark", "benchmark.seed=abc",
                          f"benchmark.out_dir={tmp_path / 'bad'}"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stderr == "error: benchmark.seed = 'abc': must be an integer\n", bad.stderr
    assert not (tmp_path / "bad").exists()


def test_python_m_blfmpc_is_the_same_entry_point():
    """``python -m blfmpc`` (the wheel's ``blfmpc`` console script) is experiments.run's main."""
    for args, usage in ((["--help"], "usage: python -m experiments.run"),
                        (["+exp=benchmark", "--help"], "usage: python -m experiments.benchmark")):
        p = subprocess.run([sys.executable, "-m", "blfmpc", *args], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert p.returncode == 0 and p.stdout.startswith(usage), p.stderr
    p = subprocess.run([sys.executable, "-m", "blfmpc", "+exp=nope"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "unknown experiment" in p.stderr, p.stderr
