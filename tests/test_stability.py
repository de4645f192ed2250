"""The rounding-level stability probe (issue 18): blocks, ranges in the report, the comparison
of benchmark aggregates, and the regression under a changed floating-point path."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blfmpc.analysis import stability
from blfmpc.analysis.stability import Ranged, RangedInt, Reads, perturbed_starts, ranged, stability_block

ROOT = Path(__file__).resolve().parent.parent


def _load(name):
    return json.loads((ROOT / "results" / name / "metrics.json").read_text())


# -- the probe ------------------------------------------------------------------------------------

def test_perturbed_starts_are_seeded_by_name_and_a_few_ulps_away():
    start = (1.5, -20.0, 0.0)
    a, b = perturbed_starts(start, "t/case1"), perturbed_starts(start, "t/case1")
    assert a == b and perturbed_starts(start, "t/case2") != a and len(a) == stability.DRAWS
    for s in a:
        for v0, v in zip(start, s):
            n = abs(v - v0) / np.spacing(max(abs(v0), 1.0))
            assert 1 - 1e-9 <= n <= stability.ULPS + 1e-9   # moved, by 1..ULPS ulps of max(|v|, 1)
    for d0, d1 in zip(a[::2], a[1::2]):   # antithetic pairs: the second draw mirrors the first
        assert [x - v for x, v in zip(d0, start)] == [-(x - v) for x, v in zip(d1, start)]


def test_block_spread_range_sensitive_and_flips():
    base = {"tv": 10.0, "path": 5.0, "fb": 3, "status": "reached", "S_rest": 1.0, "message": "reached at 3.2 s",
            "reached": True}
    others = [{**base, "tv": 10.5, "path": 5.0 + 1e-12, "message": "reached at 3.3 s"},
              {**base, "tv": 9.0, "fb": 4, "S_rest": None}]
    st = stability_block(base, others)
    assert st["spread"]["tv"] == 1.0 and st["range"]["tv"] == [9.0, 10.5]
    assert st["spread"]["path"] == pytest.approx(1e-12) and "path" not in st["sensitive"]   # below 1e-6 relative
    assert st["sensitive"] == ["fb", "tv"] and st["flips"] == ["S_rest"]                  # S_rest vanished once
    assert st["rounding_sensitive"] and "message" not in st["flips"]   # descriptive text does not count
    calm = stability_block(base, [dict(base)])
    assert not calm["rounding_sensitive"] and calm["sensitive"] == [] and calm["flips"] == []
    flip = stability_block(base, [{**base, "status": "stalled", "reached": False}])
    assert flip["flips"] == ["reached", "status"] and flip["rounding_sensitive"]


def test_execute_probes_a_run_and_the_nominal_metrics_are_unchanged():
    from blfmpc.pipeline.config import compose
    from blfmpc.pipeline.tables import execute

    cfg = compose(["+exp=table4", "sim.t_max=5", "output.write_figures=false", "output.progress=false"])
    plain, probed = execute(cfg, probe=0), execute(cfg, probe=2)
    (rid,) = plain["metrics"]
    st = probed["metrics"][rid].pop("stability")
    assert probed["metrics"][rid] == plain["metrics"][rid] and "stability" not in plain["metrics"][rid]
    assert st["draws"] == 2 and set(st["spread"]) >= {"path_length", "tv_omega"}


def test_perturbed_spec_moves_start_heading_and_target_of_that_run_only():
    from blfmpc.pipeline.config import build, compose
    from blfmpc.pipeline.tables import perturbed_spec

    cfg = compose(["+exp=table5", "output.write_figures=false", "output.progress=false"])
    spec = build(cfg)[0][2]
    (values,) = perturbed_starts((*spec.world.start, *spec.world.target), "x", 1)
    p = perturbed_spec(cfg, spec, values)
    assert p.run_id == spec.run_id and p.world.start == values[:3] and p.world.target == values[3:]
    assert p.world.start != spec.world.start and p.world.target != spec.world.target
    assert cfg["experiment"]["cases"][0]["target"] == list(spec.world.target)   # the config is not changed


def test_bad_stability_draws_is_a_one_line_config_error():
    from blfmpc.pipeline.config import compose
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.tables import stability_draws

    with pytest.raises(ConfigError, match="output.stability_draws"):
        stability_draws(compose(["+exp=table4", "output.stability_draws=-1"]))


def test_every_committed_run_carries_a_stability_block():
    """Each run of the paper tables, the interpretation variants, rotated and table5_escape, the
    probed closed loops of table5_search, and every feasible run of the marine grid."""
    for name in ("table2", "table3", "table4", "table5", "table6", "table7", "rotated", "table5_escape"):
        runs = _load(name)["runs"]
        assert runs and all("stability" in m for m in runs.values()), name
    inter = _load("interpretations")
    runs = [m for ch in inter.values() for v in ch["variants"].values() for t in v["tables"].values() for m in t.values()]
    assert runs and all("stability" in m for m in runs)
    marine = _load("marine")["runs"]
    assert all(("stability" in m) == (m["status"] != "infeasible") for m in marine.values())
    search = _load("table5_search")
    assert search["stability_probe"]["draws"] > 0
    assert all("stability" in e["closed"] for a in search["alternatives"].values() for e in a["readings"].values())


# -- reports print the stable digits ----------------------------------------------------------------

def test_ranged_formats_its_range_and_keeps_its_value_for_comparisons():
    x = Ranged(52.67, 52.1, 54.67)
    assert f"{x:.2f}" == "[52.10, 54.67]" and f"{x:.0e}" == "5e+01" and x < 53 and float(x) == 52.67
    assert f"{Ranged(4.3461, 4.3460, 4.3462):.3f}" == "4.346"           # stable at the printed precision
    d = x - Ranged(8.9, 8.6, 9.1)
    assert (d.lo, d.hi) == pytest.approx((52.1 - 9.1, 54.67 - 8.6))
    n = sum([RangedInt(5833, 5833, 5835), 2, RangedInt(1, 1, 1)])
    assert isinstance(n, RangedInt) and f"{n}" == "[5836, 5838]" and f"{RangedInt(3, 3, 3)}" == "3"


def test_ranged_wraps_only_the_sensitive_metrics_of_a_document():
    doc = {"runs": {"r": {"tv": 10.0, "fb": 3, "ok": 1.0,
                          "stability": {"spread": {"tv": 1.0, "fb": 1, "ok": 0.0}, "range": {"tv": [9.0, 10.5], "fb": [3, 4]},
                                        "sensitive": ["fb", "tv"], "flips": [], "rounding_sensitive": True}}}}
    w = ranged(doc)["runs"]["r"]
    assert isinstance(w["tv"], Ranged) and isinstance(w["fb"], RangedInt) and type(w["ok"]) is float
    assert type(doc["runs"]["r"]["tv"]) is float   # the input is not changed


def _move_within_spread(doc, where: float):
    """``doc`` with every rounding-sensitive metric moved to ``where`` (0 = lo, 1 = hi) of its
    stored range, and every other metric with a nonzero spread moved by half its spread."""
    doc = copy.deepcopy(doc)
    moved = 0
    for _, m, st in stability.iter_blocks(doc):
        for key, s in st["spread"].items():
            v = m.get(key)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                continue
            if key in st["range"]:
                lo, hi = st["range"][key]
                m[key] = type(v)(round(lo + where * (hi - lo))) if isinstance(v, int) else lo + where * (hi - lo)
                moved += 1
            elif s and isinstance(v, float):
                m[key] = v + 0.5 * s
    return doc, moved


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
def test_report_and_readme_summary_do_not_change_when_numbers_move_within_their_spread():
    """REPLICATION.md and the README summary rendered from the committed metrics, and again with
    every rounding-sensitive number moved to either end of its stored range (and every other
    number by half its spread): the text is identical."""
    from blfmpc.pipeline.report import TABLES, readme_summary, render

    R = {t: _load(t) for t in TABLES}
    I, S = _load("interpretations"), _load("table5_search")
    text, summ = render(R, I, S), readme_summary(R, I, S)
    assert text == (ROOT / "REPLICATION.md").read_text()
    total = 0
    for where in (0.0, 1.0):
        R2 = {}
        for t in TABLES:
            R2[t], n = _move_within_spread(R[t], where)
            total += n
        I2, n1 = _move_within_spread(I, where)
        S2, n2 = _move_within_spread(S, where)
        total += n1 + n2
        assert render(R2, I2, S2) == text
        assert readme_summary(R2, I2, S2) == summ
    assert total > 0   # the committed results do hold rounding-sensitive numbers (else this proves nothing)
    # and the same move without the stability blocks does change the text: the ranges are what holds it
    bare = {t: json.loads(json.dumps(R2[t]).replace('"stability"', '"stability_removed"')) for t in TABLES}
    I3 = json.loads(json.dumps(I2).replace('"stability"', '"stability_removed"'))
    assert render(bare, I3, S2) != text


def test_a_verdict_that_reads_a_sensitive_number_says_so():
    from blfmpc.pipeline.report import _verdict_cell, evaluate_claims, load_claims

    R = {t: _load(t) for t in ("table2", "table3", "table4", "table5", "table6", "table7")}
    I = _load("interpretations")
    C = load_claims()
    R = {t: ranged(d) for t, d in R.items()}
    run = R["table3"]["runs"]["case1__proposed__exact"]
    run["stability"] = {**run["stability"], "sensitive": ["tv_e_psiG"], "range": {"tv_e_psiG": [8.0, 9.5]}}
    rows = {r["label"]: r for r in evaluate_claims(C, ranged(R), ranged(I))}
    fig6 = next(r for label, r in rows.items() if r["figure"] == "fig06")
    assert "table3/case1/proposed/exact.tv_e_psiG" in _verdict_cell(fig6)
    fig8 = next(r for label, r in rows.items() if r["figure"] == "fig08")
    assert "tv_e_psiG" not in _verdict_cell(fig8)   # Figure 8's rule does not read it


def test_reads_records_what_a_rule_reads():
    m = Reads({"a": 1, "b": 2, "stability": {"sensitive": ["a", "b"], "flips": []}})
    _ = m["a"] + (m.get("c") or 0)
    assert stability.sensitive_reads([("r", m)]) == ["r.a"]


def test_most_sensitive_ranks_by_relative_spread():
    doc = {"x": {"v": 10.0, "stability": {"spread": {"v": 1.0}, "range": {"v": [9, 11]}, "sensitive": ["v"], "flips": []}},
           "y": {"v": 100.0, "stability": {"spread": {"v": 1.0}, "range": {"v": [99, 101]}, "sensitive": ["v"], "flips": []}},
           "w": {"v": 0.0, "stability": {"spread": {"v": 4.0}, "range": {"v": [0, 4]}, "sensitive": ["v"], "flips": []}},
           "z": {"v": 1.0, "stability": {"spread": {"v": 0.0}, "range": {}, "sensitive": [], "flips": []}}}
    assert [p for p, *_ in stability.most_sensitive(doc, keys=None)] == ["w", "x", "y"]   # 0 -> 4 counts as 1
    assert stability.most_sensitive(doc, n=1, keys=None) == [("w", "v", 0.0, 4.0)]
    assert stability.most_sensitive(doc) == []   # "v" is not a headline metric


# -- figures are byte-identical ------------------------------------------------------------------

def test_figure_bytes_are_identical_across_renders_and_carry_no_date_or_producer():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from blfmpc.pipeline.io import _figure_bytes

    def render():
        fig, ax = plt.subplots()
        ax.plot([0, 1, 2], [0, 1, 4], label="x")
        ax.legend()
        out = dict(_figure_bytes(fig, ("png", "pdf"), 80))
        plt.close(fig)
        return out

    a, b = render(), render()
    assert a == b
    assert b"CreationDate" not in a["pdf"] and b"Producer" not in a["pdf"] and b"Software" not in a["png"]


# -- benchmark aggregates -------------------------------------------------------------------------

def test_aggregates_compare_rates_exactly_and_statistics_at_their_stable_level():
    from experiments.check_outputs import compare_aggregates

    old = json.loads((ROOT / "results" / "benchmark_remedy" / "aggregates.json").read_text())
    assert compare_aggregates(old, old) == []
    new = copy.deepcopy(old)
    new["results_id"] = "0" * 12                                   # a digest of the bytes: not compared
    new["steps_total"] = int(old["steps_total"] * (1 + 1e-4))
    c = next(x for x in new["comparisons"] if x.get("wilcoxon_p") and 1e-10 < x["wilcoxon_p"] < 0.01)
    c["wilcoxon_p"] *= 1.0066                                      # the 7.888e-05 -> 7.940e-05
    assert compare_aggregates(new, old) == []
    bad = copy.deepcopy(new)
    bad["rates"][0]["stalled"]["count"] += 1
    assert any("rates" in line for line in compare_aggregates(bad, old))
    bad = copy.deepcopy(new)
    w = next(x for x in bad["comparisons"] if x["ci"][1] > x["ci"][0])
    w["median_diff"] += (w["ci"][1] - w["ci"][0])                  # a whole interval: beyond the stable level
    assert any("median" in line for line in compare_aggregates(bad, old))
    bad = copy.deepcopy(new)
    next(x for x in bad["comparisons"] if x.get("wilcoxon_p") and x["wilcoxon_p"] < 0.01)["wilcoxon_p"] = 0.2
    assert any(" p " in line for line in compare_aggregates(bad, old))


def test_check_outputs_accepts_a_clean_tree():
    from experiments.check_outputs import main

    if subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True).returncode != 0:
        pytest.skip("the checkout is not a git repository")
    assert main(["no-such-revision-xyz"]) == 2


# -- machine independence on one machine (item 3) ---------------------------------------------------

_PROBE = """
import json
from blfmpc.pipeline.config import compose
from blfmpc.pipeline.marine_grid import grid_points, point_config, run_task
from blfmpc.pipeline.tables import execute
cfg = compose(["+exp=table3", "heading.sampling=zoh_omega", "output.write_figures=false", "output.progress=false"])
out = {r: m["tv_e_psiG"] for r, m in execute(cfg, probe=0)["metrics"].items()}
grid = compose(["+exp=marine", "output.stability_draws=0"])
case = compose(["+exp=table6"])["experiment"]["cases"][0]
pt = next(p for p in grid_points(grid["experiment"]["grid"]) if p["V_c"] == 0.2 and p["dir_deg"] == 90.0 and p["dz"] == 0.1)
out["marine"] = run_task(point_config(grid, "table6", case, "proposed", pt))["metrics"]["thrust_port_Ns"]
print(json.dumps(out))
"""


def _child(env_extra: dict, *args) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), **env_extra}
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)


def other_floating_point_path() -> dict[str, str]:
    """Environment switches that put this machine on another CPU's floating-point path:
    OpenBLAS's SSE3 kernels (``OPENBLAS_CORETYPE=Prescott``) and numpy's loops at its compiled
    baseline, every SIMD target it would dispatch to on this CPU switched off
    (``NPY_DISABLE_CPU_FEATURES``: e.g. AVX2/FMA3 and the AVX-512 groups; on an AVX-512 host
    these loops give the transcendental functions other last bits)."""
    env = {"OPENBLAS_CORETYPE": "Prescott"}
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:   # another numpy layout: OpenBLAS's switch alone
        return env
    found = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    if found:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(found)
    return env


@pytest.mark.slow   # ~1.5 min: the regression of every table and the marine check in a subprocess
def test_regression_passes_under_another_floating_point_path():
    """The regression (tests/test_regression.py's tables and the rotated cases) and the marine
    grid's committed-run check (tests/test_marine_robust.py) rerun on another floating-point path
    of this machine (`other_floating_point_path`), as another CPU would take. The switch is shown
    to change a result first (OpenBLAS's kernels move the constrained ZOH run of Table 3), so the
    pass is not vacuous. numpy's switch no longer moves a run (the simulation path takes its
    exponentials and logarithms from the C library, blfmpc.libm; tests/test_libm.py), but it
    stays in the mix so that any numpy loop that comes onto that path is covered."""
    other = other_floating_point_path()
    here, there = (_child(extra, "-c", _PROBE) for extra in ({}, other))
    assert here.returncode == 0 and there.returncode == 0, (here.stderr[-2000:], there.stderr[-2000:])
    assert json.loads(here.stdout) != json.loads(there.stdout), f"{other} changed nothing: the test proves nothing"
    res = _child(other, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o", "addopts=", "-m", "",
                 "tests/test_regression.py", "tests/test_marine_robust.py", "-k", "match_baseline or committed_numbers")
    assert res.returncode == 0, res.stdout[-4000:]
    assert " passed" in res.stdout and " failed" not in res.stdout, res.stdout[-2000:]


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
def test_regression_passes_from_initial_states_perturbed_by_ulps():
    """The paper tables rerun with initial state and target moved by a few ulps, in draws the probe
    did not use (seeded from another name): every metric within its stored spread tolerance."""
    from blfmpc.pipeline.config import build, compose
    from blfmpc.analysis.stability import compare_docs, perturbed_starts
    from blfmpc.pipeline.tables import _measure, perturbed_spec

    problems = []
    for table in ("table2", "table3", "table4", "table5", "table6", "table7"):
        cfg = compose([f"+exp={table}", "output.write_figures=false", "output.progress=false"])
        committed = _load(table)
        runs, _ = build(cfg)
        for spec in runs:
            (values,) = perturbed_starts((*spec.world.start, *spec.world.target), f"machine-independence/{spec.run_id}", 1)
            _, m, _ = _measure(cfg, perturbed_spec(cfg, spec, values))
            problems += [f"{table}/{spec.run_id}{p}" for p in compare_docs(m, committed["runs"][spec.run_id])
                         if not p.startswith((".case", ".method", ".reading", ".label", ".message"))]
    assert not problems, "\n".join(problems[:20])
