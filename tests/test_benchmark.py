"""The benchmark command (issue 9): bad input exits 2 with one line and writes nothing; the
same seed gives the same aggregates whatever the workers or chunks; a run killed midway resumes
to the same aggregates; the submitit path (local executor); a given JSON set runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from blfmpc.pipeline.benchmark.plan import chunk_scenarios, jobs_of, make_plan
from blfmpc.pipeline.benchmark.runner import run
from blfmpc.pipeline.benchmark.spec import BenchSpec, available_benchmarks, compose_benchmark
from blfmpc.pipeline.benchmark.store import read_results
from experiments.benchmark import main as benchmark_main   # the command line

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data"

# a tiny, fast set: 4 scenarios on 8 x 8 m, 0-2 obstacles, 2 s runs
TINY = ["benchmark.n_scenarios=4", "benchmark.generator.field=[8.0,8.0]", "benchmark.generator.level_kind=count",
        "benchmark.generator.levels=[0,1,2]", "sim.t_max=2.0", "benchmark.figures=false", "output.progress=false",
        "benchmark.bootstrap_resamples=200", "benchmark.workers=1",
        # the 2 x 2 factorial only (conf/benchmark/ci.yaml adds the remedy arms), so counts stay small
        "benchmark.arms=[{name:ellipse_mpc,construction:mvee,controller:proposed},"
        "{name:circle_mpc,construction:min_circle,controller:proposed},"
        "{name:ellipse_tanh,construction:mvee,controller:baseline},"
        "{name:circle_tanh,construction:min_circle,controller:baseline}]"]


def run_in(tmp, *extra):
    cfg = compose_benchmark([*TINY, f"benchmark.out_dir={tmp}", *extra])
    return run(cfg)


def aggregates(d: Path) -> dict:
    return json.loads((d / "aggregates.json").read_text())


def test_configs_compose():
    specs = {}
    for name in available_benchmarks():
        cfg = compose_benchmark([f"benchmark={name}"])
        spec = specs[name] = BenchSpec.from_config(cfg["benchmark"])
        spec.generator_spec()
        # remedy arms (field.escape), the goal-factor arm of the peers' benchmark, a peer's own gains
        # and the hull benchmark's robust variant (issue 21: marine.robust, the turn limit, the goal factor,
        # the escape's settings)
        robust = ("marine.robust.", "heading.clip_turn=", "mpc.omega_max=", "field.goal_scale=",
                  "escape.", "speed.turn_limit=") if name in ("hull", "tune_hull") else ()   # robust_all_escape: the trap
        # trigger and episode length; robust_all_guard: the turn-feasible speed
        assert all(o.startswith(("field.escape=", "field.goal_factor=", f"{a['controller']}.") + robust)
                   for a in spec.arms for o in a.get("overrides") or [])
        field = lambda a: [o for o in a.get("overrides") or [] if o.startswith("field.")]  # noqa: E731
        bases = {(a["construction"], a["controller"]) for a in spec.arms if not field(a)}
        assert all((a["construction"], a["controller"]) in bases for a in spec.arms)   # each remedy has its base
    full, ci, remedy = specs["full"], specs["ci"], specs["ci_remedy"]
    for s in (ci, full):   # the 2 x 2 factorial
        assert {(a["construction"], a["controller"]) for a in s.arms} == {
            (c, h) for c in ("mvee", "min_circle") for h in ("proposed", "baseline")} and len(s.arms) == 4
    assert (ci.n_scenarios, full.n_scenarios) == (200, 10000) and full.generator["levels"] == ci.generator["levels"]
    # the remedy benchmark draws the CI set: the same generator, seed and model rejection
    assert (remedy.seed, remedy.n_scenarios, remedy.generator, remedy.constructions) == (
        ci.seed, ci.n_scenarios, ci.generator, ci.constructions)
    assert [a["name"] for a in remedy.arms] == ["ellipse_mpc", "ellipse_mpc_vortex", "ellipse_mpc_walk"]
    peers, tune = specs["ci_peers"], specs["tune_peers"]
    assert (peers.seed, peers.n_scenarios, peers.generator, peers.constructions) == (
        ci.seed, ci.n_scenarios, ci.generator, ci.constructions)          # the CI set
    assert peers.arms[:4] == ci.arms                                     # beside the factorial
    assert {(a["construction"], a["controller"]) for a in peers.arms if a["controller"] in ("modulation", "cbf_qp")} == {
        (c, m) for c in ("mvee", "min_circle") for m in ("modulation", "cbf_qp")}   # each peer with both models
    assert tune.seed != ci.seed and tune.arms == peers.arms              # tuned on another set, never on ci


def test_the_remedy_benchmark_draws_the_ci_scenarios():
    """benchmark=ci_remedy has only MVEE arms; admissible_for: [min_circle] keeps the circle
    models in the rejection rule, so its scenarios are the CI set's, one by one."""
    plans = [make_plan(compose_benchmark([f"benchmark={n}", "benchmark.n_scenarios=6", "benchmark.chunk_size=6"]))
             for n in ("ci", "ci_remedy")]
    a, b = (chunk_scenarios(jobs_of(p)[0]) for p in plans)
    assert a == b and len(a) == 6
    alone = make_plan(compose_benchmark(["benchmark=ci_remedy", "benchmark.n_scenarios=6", "benchmark.chunk_size=6",
                                               "benchmark.admissible_for=[]"]))
    assert alone.spec.constructions == ["mvee"] and alone.config_hash != plans[1].config_hash


def _bad_set(tmp, obstacles=None, start=(0.0, 0.0, 0.0), text=None):
    p = tmp / "set.json"
    if text is not None:
        p.write_text(text)
    else:
        p.write_text(json.dumps({"scenarios": [
            {"id": "good", "start": [0, 0, 0], "target": [6, 0], "obstacles": []},
            {"id": "foo", "start": list(start), "target": [6, 0], "obstacles": obstacles or []}]}))
    return p


@pytest.mark.parametrize("make, key", [
    (lambda t: [f"benchmark.scenarios={_bad_set(t, text='[{oops')}"], "benchmark.scenarios"),
    (lambda t: [f"benchmark.scenarios={_bad_set(t, [{'type': 'polygon', 'vertices': [[2, -1], [4, -1], [3, 0], [4, 1], [2, 1]]}])}"],
     "scenarios[1](id=foo).obstacles[0].vertices"),
    (lambda t: [f"benchmark.scenarios={_bad_set(t, [{'type': 'polygon', 'vertices': [[2, -1], [4, 1], [4, -1], [2, 1]]}])}"],
     "scenarios[1](id=foo).obstacles[0].vertices"),
    (lambda t: [f"benchmark.scenarios={_bad_set(t, [{'type': 'circle', 'center': [3, 0], 'radius': 1}], start=(3.2, 0.1, 0))}"],
     "scenarios[1](id=foo).start"),
    # outside the physical circle but inside the min-circle model's safety set of a long rectangle
    (lambda t: [f"benchmark.scenarios={_bad_set(t, [{'type': 'polygon', 'vertices': [[1, 0.5], [5, 0.5], [5, 0.9], [1, 0.9]]}], start=(3.0, 0.3, 0))}"],
     "scenarios[1](id=foo).start"),
    (lambda t: ["benchmark.arms=[{name:a,construction:paper_ellipse,controller:proposed}]"], "benchmark.arms[0].construction"),
    (lambda t: ["benchmark.admissible_for=[ellipse]"], "benchmark.admissible_for"),
    (lambda t: ["benchmark.admissible_for=[[mvee]]"], "benchmark.admissible_for"),
    # Section 3.1's construction models rectangles only: refused for a set with other polygons
    (lambda t: ["benchmark.arms=[{name:a,construction:paper,controller:proposed}]"], "benchmark.arms[0].construction"),
    (lambda t: ["benchmark.admissible_for=[paper]"], "benchmark.admissible_for"),
    (lambda t: ["benchmark.arms=[{name:a,construction:mvee,controller:escape}]"], "benchmark.arms[0].controller"),
    (lambda t: ["benchmark.arms=[{name:a,construction:mvee,controller:proposed,overrides:['sim.tmax=1']}]"],
     "benchmark.arms(a).overrides[0]"),
    (lambda t: ["benchmark.arms=[{name:a,construction:mvee,controller:proposed,overrides:['sim.t_max=-1']}]"],
     "benchmark.arms[0](a): sim.t_max"),
    (lambda t: ["benchmark.arms=[{name:a,construction:mvee,controller:proposed,overrides:['obstacle.R_o=2']}]"],
     "benchmark.arms[0].overrides[0]"),
    (lambda t: ["benchmark.seed=abc"], "benchmark.seed"),
    (lambda t: ["benchmark.seed=1.5"], "benchmark.seed"),
    (lambda t: ["benchmark=huge"], "benchmark"),
    (lambda t: ["benchmark.executor=cloud"], "benchmark.executor"),
    (lambda t: ["benchmark.bogus=1"], "bogus"),
    (lambda t: ["benchmark.generator.level_kind=coverage", "benchmark.generator.levels=[0.05,0.9]"], "benchmark.generator.levels[1]"),
])
def test_bad_input_exits_2_one_line_nothing_written(make, key, tmp_path, capsys):
    inputs = tmp_path / "in"
    inputs.mkdir()
    out = tmp_path / "out"
    code = benchmark_main([*TINY, *make(inputs), f"benchmark.out_dir={out}"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: ") and key in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.slow   # a subprocess or a timed kill: the default run stays short; CI's -m slow runs it
def test_same_seed_same_aggregates_whatever_workers_or_chunks(tmp_path):
    a = run_in(tmp_path / "a", "benchmark.chunk_size=1")
    b = run_in(tmp_path / "b", "benchmark.chunk_size=3", "benchmark.workers=2")
    assert a["ran"] == 4 and b["ran"] == 2
    assert aggregates(tmp_path / "a") == aggregates(tmp_path / "b")
    doc = aggregates(tmp_path / "a")
    assert doc["n_scenarios"] == 4 and doc["n_runs"] == 16 and doc["levels"] == ["0", "1", "2"]
    assert len(doc["comparisons"]) == 4 * 5   # 4 factor pairs x 5 compared metrics
    # rerun: every chunk skipped, same document
    again = run_in(tmp_path / "a", "benchmark.chunk_size=1")
    assert again["skipped"] == 4 and again["ran"] == 0 and aggregates(tmp_path / "a") == doc
    written = json.loads((tmp_path / "a" / "scenarios.json").read_text())
    assert [s["id"] for s in written["scenarios"]] == [f"s{i:05d}" for i in range(4)]
    # another seed is another set (another results id and chunk files)
    plan = lambda *o: make_plan(compose_benchmark([*TINY, f"benchmark.out_dir={tmp_path / 'c'}", *o]))  # noqa: E731
    assert plan("benchmark.seed=1").results_id != doc["results_id"] == plan("benchmark.chunk_size=2").results_id
    assert plan("benchmark.chunk_size=2").config_hash != plan("benchmark.chunk_size=1").config_hash


def test_changed_config_reruns_every_chunk(tmp_path):
    run_in(tmp_path, "benchmark.chunk_size=3")
    res = run_in(tmp_path, "benchmark.chunk_size=3", "sim.t_max=1.5")
    assert res["ran"] == 2 and res["skipped"] == 0


def test_arm_list_and_per_arm_overrides_from_the_command_line(tmp_path):
    """Arms are config: the list is overridable and an arm's overrides reach its runs only (an
    escape remedy plugs in the same way, ``overrides: [field.escape=vortex]``)."""
    arms = ("benchmark.arms=[{name:e,construction:mvee,controller:proposed},"
            "{name:e_short,construction:mvee,controller:proposed,overrides:['sim.t_max=0.5']}]")
    cfg = compose_benchmark([*TINY, f"benchmark.out_dir={tmp_path}", arms, "benchmark.compare={path_ratio: lower}"])
    doc = run(cfg)
    assert [a["name"] for a in doc["arms"]] == ["e", "e_short"] and doc["n_runs"] == 8
    df = read_results(make_plan(cfg))
    short, full = df[df["arm"] == "e_short"], df[df["arm"] == "e"]
    assert (short["duration"] <= 0.5 + 1e-9).all() and (full["duration"] > 0.5).any()
    assert set(short["status"]) <= {"timeout", "stalled", "collision", "reached"}
    # the arms are part of the config hash: another override is another result set
    other = make_plan(compose_benchmark([*TINY, f"benchmark.out_dir={tmp_path}", arms.replace("0.5", "0.6"),
                                               "benchmark.compare={path_ratio: lower}"]))
    assert other.results_id != make_plan(cfg).results_id


@pytest.mark.slow   # a subprocess or a timed kill: the default run stays short; CI's -m slow runs it
def test_killed_run_resumes_to_the_same_aggregates(tmp_path):
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": f"{ROOT / 'src'}{os.pathsep}{ROOT}"}
    cmd = [sys.executable, "-m", "experiments.benchmark", *TINY, "benchmark.chunk_size=1", f"benchmark.out_dir={out}"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while not list((out / "chunks").glob("chunk-*.parquet")):   # readiness: the first chunk is on disk
            assert proc.poll() is None, "the run ended before writing a chunk"
            assert time.monotonic() < deadline, "no chunk written in 300 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = list((out / "chunks").glob("chunk-*.parquet"))
    assert 1 <= len(done) < 4, "the kill must land midway"
    assert not (out / "aggregates.json").exists()
    res = run_in(out, "benchmark.chunk_size=1")
    assert res["skipped"] == len(done) and res["ran"] == 4 - len(done)
    run_in(tmp_path / "fresh", "benchmark.chunk_size=1")
    assert aggregates(out) == aggregates(tmp_path / "fresh")


@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
def test_submitit_local_executor_path(tmp_path):
    res = run_in(tmp_path / "s", "benchmark.executor=slurm", "benchmark.slurm.cluster=local", "benchmark.chunk_size=2")
    assert res["ran"] == 2
    assert list((tmp_path / "s" / "submitit").iterdir())
    run_in(tmp_path / "l", "benchmark.chunk_size=2")
    assert aggregates(tmp_path / "s") == aggregates(tmp_path / "l")


@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
def test_given_json_set_runs_with_figures(tmp_path):
    res = run_in(tmp_path, f"benchmark.scenarios={DATA / 'example.json'}", "benchmark.figures=true",
                 "benchmark.gallery.per_arm=1", "benchmark.gallery.frames=5")
    assert res["n_scenarios"] == 3 and res["levels"] == ["set"]
    for f in ("aggregates.json", "summary.md", "rates_vs_density.png", "paired_differences.png", "reached_by_budget.png"):
        assert (tmp_path / f).exists()
    gifs = list((tmp_path / "gallery").glob("*.gif"))
    assert len(gifs) == 4 and all(g.stat().st_size < 200_000 for g in gifs)
    assert not (tmp_path / "scenarios.json").exists()   # a given set is not rewritten


def test_generated_set_passes_the_loaders_rules(tmp_path):
    """A generated set written out loads back as a given set: convex polygons, starts and
    targets outside every arm's model safety set (the generator rejects with the same rule)."""
    from blfmpc.pipeline.io import write_set

    cfg = compose_benchmark([*TINY, "benchmark.generator.level_kind=coverage", "benchmark.generator.levels=[0.2]",
                                "benchmark.n_scenarios=3", f"benchmark.out_dir={tmp_path}"])
    plan = make_plan(cfg)
    scen = [s for j in jobs_of(plan) for s in chunk_scenarios(j)]
    assert all(len(s["obstacles"]) >= 3 for s in scen)
    write_set(tmp_path / "gen.json", plan.defaults, scen)
    again = make_plan(compose_benchmark([*TINY, f"benchmark.scenarios={tmp_path / 'gen.json'}",
                                         f"benchmark.out_dir={tmp_path / 'out'}"]))   # not the folder holding gen.json
    assert [s["id"] for s in again.loaded] == [s["id"] for s in scen]


def test_claim_verdicts_on_hand_made_comparisons():
    from blfmpc.analysis.benchmark_claims import classify, claim_rows, section, verdict

    c = lambda a, b, factor, metric, lo, hi, n=10: {"a": a, "b": b, "factor": factor, "metric": metric, "n": n,  # noqa: E731
                                                    "median_diff": (lo + hi) / 2, "ci": [lo, hi], "wilcoxon_p": 0.01}
    assert classify(c("e", "c", "construction", "clearance_world_m", -0.3, -0.1), -1) == "supports"
    assert classify(c("e", "c", "construction", "clearance_world_m", 0.1, 0.3), -1) == "contradicts"
    assert classify(c("e", "c", "construction", "clearance_world_m", -0.1, 0.3), -1) == "inconclusive"
    assert classify({"n": 0, "ci": [None, None]}, -1) == "no data"
    assert verdict(["supports", "supports"]) == "holds"
    assert verdict(["supports", "inconclusive"]) == "partly"
    assert verdict(["supports", "contradicts"]) == "mixed"
    assert verdict(["contradicts", "inconclusive"]) == "does not hold"
    assert verdict(["inconclusive"]) == "inconclusive" and verdict(["no data"]) == "not checkable"
    doc = {"n_scenarios": 10, "set": "generated, seed 1", "scenarios_with_path": 9, "constructions": {"mvee": "x"},
           "rates": [], "comparisons": [
               c("ellipse_mpc", "circle_mpc", "construction", "clearance_world_m", -0.3, -0.1),
               c("ellipse_tanh", "circle_tanh", "construction", "clearance_world_m", -0.2, 0.1),
               c("ellipse_mpc", "ellipse_tanh", "controller", "tv_omega", -9.0, -2.0),
               c("circle_mpc", "circle_tanh", "controller", "tv_omega", -8.0, -1.0)]}
    v = {r["id"]: r["verdict"] for r in claim_rows(doc)}
    assert v == {"conservatism": "partly", "path": "not checkable", "smooth_omega": "holds", "S": "not checkable",
                 "omega_bound": "not checkable"}
    assert "## Beyond the paper's scenarios" in section(doc) and "**holds**" in section(doc)


def test_command_line_stderr_is_one_line_on_bad_input(tmp_path):
    env = {**os.environ, "PYTHONPATH": f"{ROOT / 'src'}{os.pathsep}{ROOT}"}
    p = subprocess.run([sys.executable, "-m", "experiments.benchmark", "benchmark.seed=abc", f"benchmark.out_dir={tmp_path / 'o'}"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and p.stderr == "error: benchmark.seed = 'abc': must be an integer\n", p.stderr
    assert not (tmp_path / "o").exists()


def test_benchmark_rows_on_a_hand_made_table():
    """One dvc-metrics row per arm with the same seven columns as the table rows: statuses
    counted, medians of the others (time and path over the reached runs), fallbacks summed."""
    import pandas as pd

    from blfmpc.pipeline.benchmark.aggregate import benchmark_rows
    from blfmpc.pipeline.summary import COLUMNS

    df = pd.DataFrame({"arm": ["a", "a", "a", "b"], "status": ["reached", "stalled", "reached", "collision"],
                       "time_to_goal": [10.0, None, 20.0, None], "path_length": [5.0, 1.0, 7.0, 2.0],
                       "clearance_world_m": [0.3, 0.1, 0.2, 0.0], "max_abs_omega": [1.0, 2.0, 4.0, 0.5],
                       "S_rest": [1.0, None, 3.0, None], "mpc_fallbacks": [1, 0, 2, 0]})
    rows = benchmark_rows(df)
    assert rows["a"] == {"status": "reached 2/3, stalled 1/3", "t_goal_s": 15.0, "path_m": 6.0, "clear_m": 0.2,
                         "max_omega": 2.0, "S_rest": 2.0, "fallbacks": 3}
    assert rows["b"]["status"] == "collision 1/1" and rows["b"]["t_goal_s"] is None and set(rows["b"]) == set(COLUMNS)


def test_a_config_error_survives_the_process_pool():
    """A worker's ConfigError is pickled back to the main process: it must arrive as itself
    (key, value, rule, message), so the command line still prints one line and exits 2."""
    import pickle

    from blfmpc.errors import ConfigError

    e = pickle.loads(pickle.dumps(ConfigError("construction", "paper", "needs a rectangle")))
    assert type(e) is ConfigError and (e.key, e.value, e.rule) == ("construction", "paper", "needs a rectangle")
    assert str(e) == "construction = 'paper': needs a rectangle"
