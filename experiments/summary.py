"""Compact summaries for ``dvc metrics show``: one small JSON file per row of the table DVC prints.

``dvc metrics show`` prints one row per metrics *file* and one column per flattened key, taking
the union of the keys of all files. A file holding every run of a table would give one row with
(fields x runs) columns (28 for Table 5, 49 over all tables, the 2,800-column row of issue 14
when every metric of every run was declared). So each run gets its own file with the same seven
keys, and DVC prints one row per run with seven columns:

    results/<table>/summary/<run_id>.json
    results/interpretations/summary/<choice>/<variant>/<table>.json
    results/benchmark/summary/<arm>.json        (the Monte Carlo benchmark, one row per arm:
                                                blfmpc.pipeline.benchmark.aggregate.benchmark_rows)

The full per-run metrics stay in ``results/<table>/metrics.json`` (the report and the regression
test read them); these files only repeat a few of their values.

Columns (units in the name):
    status      the run's end (reached, stalled, collision, timeout, diverged)
    t_goal_s    time to goal (s); missing when the run did not reach it
    path_m      path length (m)
    clear_m     minimum distance to the physical obstacles (m)
    max_omega   max |omega| (rad/s)
    S_rest      the integral S of the heading error when the run came to rest
    fallbacks   MPC solves that fell back to the outer branch of Eq. (10)

An interpretation variant's file summarises the runs of one table under that variant with the
worst case over its runs (longest time to goal and path, smallest clearance, largest |omega|
and S, all fallbacks), so a one-run table shows that run's values; its status counts the
runs, e.g. ``reached 2/2`` or ``reached 3/4, stalled 1/4``. A benchmark arm's file counts the
statuses over its runs the same way and gives the *median* over its runs of the other columns
(time to goal and path over the reached runs), the fallbacks summed.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

COLUMNS = ("status", "t_goal_s", "path_m", "clear_m", "max_omega", "S_rest", "fallbacks")


def _clearance(m: dict):
    """Distance to the physical obstacles: the core's ``clearance_world_m`` (SEAMS.md) when it is
    there, else the rectangle clearance the metrics have today."""
    return m.get("clearance_world_m", m.get("clearance_rect_m"))


def run_row(m: dict) -> dict:
    """The compact row of one run's metrics (``blfmpc.sim.metrics.run_metrics`` output)."""
    return {"status": m["status"], "t_goal_s": m.get("time_to_goal"), "path_m": m.get("path_length"),
            "clear_m": _clearance(m), "max_omega": m.get("max_abs_omega"), "S_rest": m.get("S_rest"),
            "fallbacks": m.get("mpc_fallbacks")}


def _worst(values, pick):
    vals = [v for v in values if v is not None]
    return pick(vals) if vals else None


def table_row(runs: dict) -> dict:
    """One row for all runs of a table (interpretation variants): the worst case over the runs."""
    rows = [run_row(m) for m in runs.values()]
    n = len(rows)
    status = ", ".join(f"{k} {v}/{n}" for k, v in sorted(Counter(r["status"] for r in rows).items()))
    return {"status": status,
            "t_goal_s": _worst((r["t_goal_s"] for r in rows), max),
            "path_m": _worst((r["path_m"] for r in rows), max),
            "clear_m": _worst((r["clear_m"] for r in rows), min),
            "max_omega": _worst((r["max_omega"] for r in rows), max),
            "S_rest": _worst((r["S_rest"] for r in rows), max),
            "fallbacks": _worst((r["fallbacks"] for r in rows), sum)}


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "-", str(name)).strip("-") or "_"


def table_rows(metrics: dict) -> dict[str, dict]:
    """``<run_id>`` -> its row, for ``results/<table>/summary/<run_id>.json`` (run_id -> metrics)."""
    return {_slug(rid): run_row(m) for rid, m in metrics.items()}


def interpretation_rows(doc: dict) -> dict[str, dict]:
    """``<choice>/<variant>/<table>`` -> its row, for ``results/interpretations/summary/``."""
    rows = {}
    for key, entry in doc.items():
        for variant, v in entry["variants"].items():
            for table, runs in v["tables"].items():
                rows[f"{_slug(key)}/{_slug(variant)}/{_slug(table)}"] = table_row(runs)
    return rows


def stage_rows(writer, rows: dict[str, dict]) -> None:
    """Stage every row as ``<table dir>/summary/<rel>.json`` in a :class:`blfmpc.pipeline.io.TableWriter`
    (committed with the table's other outputs; rows of runs that are gone are removed by the
    commit, see ``STALE``)."""
    for rel, row in rows.items():
        writer.add_json(writer.table_dir / "summary" / f"{rel}.json", row)


STALE = ("runs/*.csv", "summary/**/*.json")   # TableWriter stale_globs of a table with rows


if __name__ == "__main__":
    import sys

    from experiments._help import library_module

    sys.exit(library_module(sys.argv[1:], __doc__, "experiments.summary"))
