"""Metric regression: recompute every paper table and the interpretation variants and compare
with the committed metrics (the baseline). A change beyond tolerance fails unless the same
commit updates results/*/metrics.json (``dvc repro``) -- and then REPLICATION.md must follow.

Tolerance (issue 18): each number within max(relative 1e-6, absolute 1e-9, 4 x its measured
spread), the spread being what the committed run's ``stability`` block says the metric moves
when the initial state moves by a few ulps (blfmpc.analysis.stability). Statuses, strings, booleans and
missing values are compared exactly, unless the stability block lists the key under ``flips``
(it changes under the perturbation itself). The stability blocks are not compared: the
recomputation does not probe (``probe=0``), and a spread is itself machine-dependent. On one
machine runs are deterministic and agree to the last bit; the spreads absorb what another
machine's floating-point path (SIMD kernels, BLAS) does to a chaotic run.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from blfmpc.pipeline.config import compose
from blfmpc.analysis.stability import REL, SPREAD_FACTOR, compare_docs
from blfmpc.pipeline.interpretations import load_choices, run_all
from blfmpc.pipeline.report import TABLES, render
from blfmpc.pipeline.tables import execute

ROOT = Path(__file__).resolve().parent.parent


def _load(name):
    return json.loads((ROOT / "results" / name / "metrics.json").read_text())


def compare(new, old) -> list[str]:
    """Differences beyond tolerance between two metric documents, one line each (see the module doc)."""
    return compare_docs(new, old)


def test_compare_detects_a_perturbed_metric():
    base = {"runs": {"r": {"path_length": 10.0, "status": "reached", "S_final": None}}}
    assert compare(base, base) == []
    assert compare({"runs": {"r": {"path_length": 10.0 * (1 + 2 * REL), "status": "reached", "S_final": None}}}, base)
    assert compare({"runs": {"r": {"path_length": 10.0, "status": "stalled", "S_final": None}}}, base)
    assert compare({"runs": {"r": {"path_length": 10.0, "status": "reached"}}}, base)
    assert compare({"runs": {"r": {"path_length": 10.0 * (1 + REL / 10), "status": "reached", "S_final": None}}}, base) == []


def test_compare_accepts_a_metric_within_its_spread_and_nothing_else():
    st = {"spread": {"tv_e_psiG": 2.0, "path_length": 0.0, "mpc_fallbacks": 1}, "flips": ["S_rest"],
          "range": {"tv_e_psiG": [52.0, 54.0]}, "sensitive": ["tv_e_psiG", "mpc_fallbacks"], "rounding_sensitive": True}
    base = {"runs": {"r": {"tv_e_psiG": 53.0, "path_length": 10.0, "mpc_fallbacks": 3, "status": "reached",
                           "S_rest": None, "stability": st}}}
    def run(**kw):
        return {"runs": {"r": {"tv_e_psiG": 53.0, "path_length": 10.0, "mpc_fallbacks": 3, "status": "reached",
                               "S_rest": None} | kw}}
    assert compare(run(), base) == []                                   # no stability block in the new run: fine
    assert compare(run(tv_e_psiG=53.0 + SPREAD_FACTOR * 2.0 * 0.99), base) == []
    assert compare(run(tv_e_psiG=53.0 + SPREAD_FACTOR * 2.0 * 1.01), base)
    assert compare(run(mpc_fallbacks=5), base) == []                     # a count within 4 x its spread of 1
    assert compare(run(mpc_fallbacks=8), base)
    assert compare(run(path_length=10.0 * (1 + 2 * REL)), base)          # spread 0: the plain 1e-6
    assert compare(run(status="stalled"), base)                          # statuses exactly
    assert compare(run(S_rest=4.2), base) == []                          # listed under flips


@pytest.mark.parametrize("table", TABLES)
def test_table_metrics_match_baseline(table):
    cfg = compose([f"+exp={table}", "output.write_figures=false", "output.progress=false"])
    out = execute(cfg, probe=0)
    committed = _load(table)
    new = {"experiment": table, "title": cfg["experiment"]["title"], "runs": out["metrics"], "notes": out["notes"]}
    problems = compare(new, committed)
    assert not problems, f"{table} regressed beyond tolerance (rerun `dvc repro` if intended):\n" + "\n".join(problems[:30])


@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
def test_interpretation_metrics_match_baseline():
    new = run_all(load_choices(), log=lambda *_: None, probe=0)
    problems = compare(new, _load("interpretations"))
    assert not problems, "interpretations regressed:\n" + "\n".join(problems[:30])


def test_report_matches_committed_metrics():
    """REPLICATION.md is what the committed metrics say (the report stage was rerun)."""
    R = {t: _load(t) for t in TABLES}
    assert (ROOT / "REPLICATION.md").read_text() == render(R, _load("interpretations"))


def test_rotated_experiment_matches_baseline():
    """Beyond the paper: ``+exp=rotated`` (Table 6's rectangle turned by 30 and 60 degrees)."""
    cfg = compose(["+exp=rotated", "output.write_figures=false", "output.progress=false"])
    out = execute(cfg, probe=0)
    new = {"experiment": "rotated", "title": cfg["experiment"]["title"], "runs": out["metrics"], "notes": out["notes"]}
    problems = compare(new, _load("rotated"))
    assert not problems, "rotated regressed (rerun `dvc repro rotated` if intended):\n" + "\n".join(problems[:30])


@pytest.mark.slow   # 26 runs
def test_rotation_sweep_matches_baseline():
    """Beyond the paper (issue 22, item 8): ``+exp=rotation_sweep`` (Table 6's rectangle turned
    by -90..90 degrees every 15). Skipped until its metrics are committed (`dvc repro rotation_sweep`)."""
    if not (ROOT / "results" / "rotation_sweep" / "metrics.json").exists():
        pytest.skip("results/rotation_sweep/metrics.json not committed yet")
    cfg = compose(["+exp=rotation_sweep", "output.write_figures=false", "output.progress=false"])
    out = execute(cfg, probe=0)
    new = {"experiment": "rotation_sweep", "title": cfg["experiment"]["title"], "runs": out["metrics"],
           "notes": out["notes"]}
    problems = compare(new, _load("rotation_sweep"))
    assert not problems, "rotation_sweep regressed (rerun `dvc repro rotation_sweep` if intended):\n" + "\n".join(problems[:30])
