"""Failure classes of non-reached benchmark runs (issue 20, item 3) on hand-made runs: each
rule of blfmpc.analysis.failures, and the table per arm the summary prints."""

from __future__ import annotations

import pandas as pd
import pytest

from blfmpc.analysis.failures import CLASSES, NEAR_M, PROGRESS, classify, failure_table


@pytest.mark.parametrize("status, controller, d_final, path, d0, expected", [
    ("reached", "proposed", 0.05, 12.0, 10.0, None),
    ("collision", "proposed", 3.0, 4.0, 10.0, "collision"),
    ("collision", "cbf_qp", 3.0, 4.0, 10.0, "collision"),             # a collision is one whatever the method
    ("diverged", "proposed", None, None, 10.0, "diverged"),
    ("stalled", "cbf_qp", 4.0, 6.0, 10.0, "cbf_deadlock"),
    ("timeout", "cbf_qp", 4.0, 30.0, 10.0, "cbf_deadlock"),
    ("stalled", "proposed", NEAR_M, 11.0, 10.0, "displaced_rest_point"),   # the boundary counts as near
    ("stalled", "proposed", 0.17, 11.0, 10.0, "displaced_rest_point"),     # issue 20's s00013 example
    ("stalled", "baseline", NEAR_M + 1e-9, 11.0, 10.0, "local_minimum"),
    ("stalled", "modulation", 5.2, 6.0, 10.0, "local_minimum"),
    # timeouts: (d0 - d_final) / path against PROGRESS = 0.5
    ("timeout", "proposed", 2.0, 16.0, 10.0, "out_of_time"),       # 8 / 16 = 0.5
    ("timeout", "proposed", 2.0, 16.1, 10.0, "oscillating"),       # just below
    ("timeout", "proposed", 9.0, 60.0, 10.0, "oscillating"),       # circled in place
    ("timeout", "proposed", 12.0, 30.0, 10.0, "oscillating"),      # moved away
])
def test_each_rule(status, controller, d_final, path, d0, expected):
    assert PROGRESS == 0.5
    assert classify(status, controller, d_final, path, d0) == expected


def test_an_unknown_status_is_an_error():
    with pytest.raises(ValueError, match="interrupted"):
        classify("interrupted", "proposed", 1.0, 1.0, 1.0)


def test_table_per_arm_counts_every_non_reached_run_once():
    df = pd.DataFrame({"scenario": ["s1", "s2", "s3", "s1", "s2", "s3"],
                       "arm": ["e", "e", "e", "c", "c", "c"], "controller": ["proposed"] * 3 + ["cbf_qp"] * 3,
                       "status": ["reached", "stalled", "timeout", "stalled", "collision", "reached"],
                       "final_distance": [0.0, 0.3, 1.0, 3.0, 2.0, 0.0], "path_length": [10.0, 9.0, 40.0, 5.0, 4.0, 10.0]})
    d0 = {"s1": 10.0, "s2": 9.0, "s3": 11.0}
    e, c = failure_table(df, d0, ["e", "c"])
    assert (e["arm"], e["n"], e["failed"]) == ("e", 3, 2) and (c["failed"]) == 2
    assert {k: v for k, v in e["classes"].items() if v} == {"displaced_rest_point": 1, "oscillating": 1}
    assert {k: v for k, v in c["classes"].items() if v} == {"cbf_deadlock": 1, "collision": 1}
    assert list(e["classes"]) == list(CLASSES)
