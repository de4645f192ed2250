"""The benchmark's time budget (issue 20, item 2): t_max = max(floor, factor x L* / v_ref) per
scenario, recorded per run, off by default; the reached-by-budget curve per arm."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from blfmpc.analysis.stats import reached_by_budget
from blfmpc.errors import ConfigError
from blfmpc.pipeline.benchmark.plan import make_plan
from blfmpc.pipeline.benchmark.spec import BenchSpec, budget_t_max, compose_benchmark


def test_budget_on_hand_values():
    b = {"floor": 30.0, "factor": 3.0, "v_ref": None}
    assert budget_t_max(b, 8.0, 0.5) == 48.0          # 3 x 8 / 0.5
    assert budget_t_max(b, 4.0, 0.5) == 30.0          # 24 < the floor
    assert budget_t_max(b, None, 0.5) == 30.0         # no path: the floor
    assert budget_t_max({**b, "v_ref": 0.25}, 4.0, 0.5) == 48.0   # v_ref given: not the arm's v_max


@pytest.mark.parametrize("value, key, rule", [
    ({"floor": -1.0, "factor": 3.0, "v_ref": None}, "benchmark.time_budget.floor", "must be a number > 0"),
    ({"floor": 10.0, "factor": "x", "v_ref": None}, "benchmark.time_budget.factor", "must be a number > 0"),
    ({"floor": 10.0, "factor": 3.0, "v_ref": 0}, "benchmark.time_budget.v_ref", "null (the arm's speed.v_max)"),
    ({"floor": 10.0, "factor": 3.0}, "benchmark.time_budget", "must be null or {floor, factor, v_ref}"),
])
def test_bad_budget_is_one_config_error(value, key, rule):
    cfg = compose_benchmark(["benchmark=ci"])
    with pytest.raises(ConfigError) as e:
        BenchSpec.from_config({**cfg["benchmark"], "time_budget": value})
    assert e.value.key == key and rule in e.value.rule


def test_off_by_default_and_part_of_the_hash_when_set():
    plain = make_plan(compose_benchmark(["benchmark=ci"]))
    assert plain.spec.time_budget is None
    on = make_plan(compose_benchmark(["benchmark=ci", "benchmark.time_budget={floor:30.0,factor:3.0,v_ref:null}"]))
    assert on.spec.time_budget == {"floor": 30.0, "factor": 3.0, "v_ref": None}
    assert on.config_hash != plain.config_hash and on.results_id != plain.results_id


def test_reached_by_budget_on_a_hand_made_table():
    # L* = 5 m at 0.5 m/s: L*/v = 10 s. Times to goal 12, 25, 50 s; one stalled; t_max 60 s (x up to 6)
    df = pd.DataFrame({"arm": ["a"] * 4 + ["b"], "status": ["reached", "reached", "reached", "stalled", "reached"],
                       "time_to_goal": [12.0, 25.0, 50.0, None, 9.0], "L_star": [5.0] * 4 + [None],
                       "t_max": [60.0] * 5})
    (a, b) = reached_by_budget(df, ["a", "b"], 0.5, grid=(1.0, 1.2, 2.5, 5.0, 8.0))
    assert a["share"] == [0.0, 0.25, 0.5, 0.75, 0.75] and a["valid_to"] == 6.0 and a["n"] == 4
    assert b["n"] == 0 and b["share"] == [None] * 5   # no scenario with a path


def test_a_tiny_run_records_each_runs_budget(tmp_path):
    from blfmpc.pipeline.benchmark.store import read_results
    from tests.test_benchmark import TINY, run_in

    extra = ["benchmark.time_budget={floor:1.0,factor:0.3,v_ref:null}", "benchmark.n_scenarios=3",
             "benchmark.arms=[{name:e,construction:mvee,controller:proposed}]"]
    doc = run_in(tmp_path, *extra)
    df = read_results(make_plan(compose_benchmark([*TINY, f"benchmark.out_dir={tmp_path}", *extra])))
    want = [max(1.0, 0.3 * L / 0.5) if L == L and L is not None else 1.0 for L in df["L_star"]]
    assert np.allclose(df["t_max"], want) and len(set(np.round(want, 9))) > 1   # the budgets differ per scenario
    assert all(d <= t + 1e-9 for d, t in zip(df["duration"], df["t_max"]))
    assert doc["time_budget"] == {"floor": 1.0, "factor": 0.3, "v_ref": None}
    share = doc["reached_by_budget"]["arms"][0]["share"]
    assert all(x <= y for x, y in zip(share, share[1:])) and not math.isnan(share[0])
