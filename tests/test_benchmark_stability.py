"""The benchmark's rounding-level probe (issue 18): ``benchmark.stability_draws`` reruns every
run from ulp-perturbed starts and targets, the aggregates store the ranges, and the sections
rendered from them (summary.md, REPLICATION.md's benchmark sections) do not move when each
statistic moves within its stored range."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from blfmpc.analysis.benchmark_claims import (CLAIM_WORST_FIRST, claim_rows, remedy_rows, remedy_section, section,
                                              stable_text, worst)
from blfmpc.analysis.stats import wilson_interval
from blfmpc.pipeline.benchmark.aggregate import doc_ranges, summary_md
from blfmpc.pipeline.benchmark.runner import perturbed_scenario

ROOT = Path(__file__).resolve().parent.parent


def _committed(folder):
    return json.loads((ROOT / "results" / folder / "aggregates.json").read_text())


def _drawn(doc: dict, k: int) -> dict:
    """A made-up perturbed draw of the aggregates ``doc``: one run of every arm moves from its
    first non-empty status to the next (counts, rates and Wilson intervals recomputed), every
    median and interval end moves by a fifth of the interval's width (sign by draw), every
    p-value by a factor 1.5 up or down, every win share by one pair."""
    d = copy.deepcopy(doc)
    sign = 1 if k % 2 == 0 else -1
    moved = {}
    for r in d["rates"]:
        if r["level"] != "all" or r["n"] == 0:
            continue
        have = [s for s in d["statuses"] if r[s]["count"] > 0]
        if len(have) < 1:
            continue
        a, b = have[0], next(s for s in d["statuses"] if s != have[0])
        if sign < 0:
            a, b = (b, a) if r[b]["count"] > 0 else (a, b)
        moved[r["arm"]] = (a, b)
    for r in d["rates"]:
        if r["arm"] not in moved:
            continue
        a, b = moved[r["arm"]]
        if r[a]["count"] == 0:
            continue
        for s, dk in ((a, -1), (b, 1)):
            r[s]["count"] += dk
            r[s]["rate"] = r[s]["count"] / r["n"]
            r[s]["ci"] = list(wilson_interval(r[s]["count"], r["n"]))
    for c in d["comparisons"]:
        if not c["n"]:
            continue
        w = (c["ci"][1] - c["ci"][0]) or 1e-3
        c["median_diff"] += sign * 0.2 * w
        c["ci"] = [c["ci"][0] + sign * 0.2 * w, c["ci"][1] + sign * 0.2 * w]
        c["wilcoxon_p"] = min(1.0, c["wilcoxon_p"] * 1.5 ** sign)
        for key in ("a_wins", "b_wins"):
            c[key] = min(1.0, max(0.0, c[key] + sign / c["n"]))
    d["steps_total"] += 17 * sign
    from blfmpc.analysis.stats import mcnemar_exact

    for f in d.get("failures", []):
        f["classes"]["local_minimum"] = max(0, f["classes"]["local_minimum"] + sign)
    for c in d.get("paired_outcomes", []):
        c["a_only"] = max(0, c["a_only"] + sign)
        c["mcnemar_p"] = mcnemar_exact(c["a_only"], c["b_only"])
    return d


def _with_new_fields(doc: dict) -> dict:
    """The committed aggregates (written before the paired outcomes and the failure classes)
    with both made up from their rates, as a rerun now writes them."""
    from blfmpc.analysis.failures import CLASSES
    from blfmpc.analysis.stats import factor_pairs, mcnemar_exact

    d = copy.deepcopy(doc)
    rates = {r["arm"]: r for r in d["rates"] if r["level"] == "all"}
    if "failures" not in d:
        d["failures"] = []
        for arm, r in rates.items():
            cl = {c: 0 for c in CLASSES}
            cl["local_minimum"], cl["oscillating"], cl["collision"] = (r["stalled"]["count"], r["timeout"]["count"],
                                                                       r["collision"]["count"])
            d["failures"].append({"arm": arm, "n": r["n"], "failed": r["n"] - r["reached"]["count"], "classes": cl})
    if "paired_outcomes" not in d:
        d["paired_outcomes"] = []
        for a, b, factor in factor_pairs(d["arms"]):
            for o in ("reached", "stalled", "collision"):
                ka, kb = rates[a][o]["count"], rates[b][o]["count"]
                both = max(0, min(ka, kb) - 5)
                d["paired_outcomes"].append({"a": a, "b": b, "factor": factor, "outcome": o, "n": rates[a]["n"],
                                             "both": both, "a_only": ka - both, "b_only": kb - both,
                                             "neither": rates[a]["n"] - ka - kb + both,
                                             "mcnemar_p": mcnemar_exact(ka - both, kb - both)})
    return d


def _with_block(doc: dict) -> dict:
    doc = _with_new_fields(doc)
    out = copy.deepcopy(doc)
    out["stability"] = doc_ranges([doc, _drawn(doc, 0), _drawn(doc, 1)])
    out["stability"]["flips"] = {r["arm"]: 1 for r in doc["rates"] if r["level"] == "all"}
    return out


def _move(doc: dict, where: float) -> tuple[dict, int]:
    """``doc`` with every statistic that has a stored range at ``lo + where (hi - lo)``
    (integers rounded), written out here independently of the code's own at_end."""
    d = copy.deepcopy(doc)
    st = d["stability"]
    n = 0

    def put(cont, key, rng):
        nonlocal n
        if rng is None or cont.get(key) is None if isinstance(cont, dict) else rng is None:
            return
        lo, hi = rng
        v = lo + where * (hi - lo)
        cont[key] = int(round(v)) if isinstance(lo, int) and not isinstance(lo, bool) else v
        n += lo != hi

    rates = {(r["arm"], r["level"]): r for r in st["rates"]}
    for r in d["rates"]:
        s = rates[(r["arm"], r["level"])]
        for status in d["statuses"]:
            put(r[status], "count", s[status]["count"])
            put(r[status], "rate", s[status]["rate"])
            for i in (0, 1):
                if s[status]["ci"][i] is not None:
                    lo, hi = s[status]["ci"][i]
                    r[status]["ci"][i] = lo + where * (hi - lo)
                    n += lo != hi
    fails = {f["arm"]: f for f in st.get("failures", [])}
    for f in d.get("failures", []):
        put(f, "failed", fails[f["arm"]]["failed"])
        for c, rng in fails[f["arm"]]["classes"].items():
            put(f["classes"], c, rng)
    pos = {(c["factor"], c["a"], c["b"], c["outcome"]): c for c in st.get("paired_outcomes", [])}
    for c in d.get("paired_outcomes", []):
        sp = pos[(c["factor"], c["a"], c["b"], c["outcome"])]
        for key in ("both", "a_only", "b_only", "neither", "mcnemar_p"):
            put(c, key, sp[key])
    comps = {(c["factor"], c["a"], c["b"], c["metric"]): c for c in st["comparisons"]}
    for c in d["comparisons"]:
        s = comps[(c["factor"], c["a"], c["b"], c["metric"])]
        for key in ("n", "median_diff", "wilcoxon_p", "a_wins", "b_wins", "ties"):
            if s[key] is not None and c.get(key) is not None:
                put(c, key, s[key])
        for i in (0, 1):
            if s["ci"][i] is not None and c["ci"][i] is not None:
                lo, hi = s["ci"][i]
                c["ci"][i] = lo + where * (hi - lo)
                n += lo != hi
    return d, n


def _render(ci: dict, rem: dict) -> str:
    return summary_md(ci) + summary_md(rem) + section(ci) + remedy_section(rem, "results/benchmark_remedy/", ci)


def test_sections_do_not_move_when_each_statistic_moves_to_either_end_of_its_range():
    """summary.md of both benchmarks and REPLICATION.md's benchmark sections, rendered from the
    committed aggregates with a stability block (two made-up draws around them), and again
    with every statistic at the low and at the high end of its stored range: byte-identical.
    The same moves without the block do change the text (the ranges are what holds it)."""
    ci, rem = (_with_block(_committed(f)) for f in ("benchmark", "benchmark_remedy"))
    text = _render(ci, rem)
    assert "[" in text and " or " in text   # some numbers print as ranges, some verdict as 'X or Y'
    assert text.count("Rounding sensitivity:") == 4   # once per section
    assert "local minimum far from P_T" in text and "McNemar p" in text
    total = 0
    for where in (0.0, 1.0):
        (ci2, n1), (rem2, n2) = _move(ci, where), _move(rem, where)
        total += n1 + n2
        assert _render(ci2, rem2) == text
        bare = {k: v for k, v in ci2.items() if k != "stability"}, {k: v for k, v in rem2.items() if k != "stability"}
        assert _render(*bare) != _render({k: v for k, v in ci.items() if k != "stability"},
                                         {k: v for k, v in rem.items() if k != "stability"})
    assert total > 100


def test_without_a_stability_block_nothing_changes():
    """The committed aggregates (no block) render exactly the committed summaries."""
    for f in ("benchmark", "benchmark_remedy"):
        assert summary_md(_committed(f)) == (ROOT / "results" / f / "summary.md").read_text()


def test_a_verdict_reached_by_one_draw_only_prints_as_x_or_y_counted_as_the_worse():
    c = lambda lo, hi: {"a": "ellipse_mpc", "b": "circle_mpc", "factor": "construction", "metric": "path_ratio",  # noqa: E731
                        "n": 40, "median_diff": (lo + hi) / 2, "ci": [lo, hi], "wilcoxon_p": 0.04,
                        "a_wins": 0.5, "b_wins": 0.5, "ties": 0.0}
    nominal = {"rates": [], "statuses": [], "comparisons": [c(-0.3, -0.01)], "steps_total": 1}
    draw = {**nominal, "comparisons": [c(-0.29, 0.001)]}   # the interval now touches 0: inconclusive
    doc = {**nominal, "stability": doc_ranges([nominal, draw])}
    (row,) = [r for r in claim_rows(doc) if r["id"] == "path"]
    assert row["verdict"] == "inconclusive or holds" and worst(row["verdict"]) == "inconclusive"
    assert row["classes"] == ["inconclusive or supports"]
    assert [r["verdict"] for r in claim_rows(nominal) if r["id"] == "path"] == ["holds"]
    # a range that straddles 0 only at its ends (no draw is inconclusive): the ends are tried too
    lo_end = {**nominal, "comparisons": [c(-0.3, -0.05)]}
    doc = {**nominal, "stability": doc_ranges([nominal, lo_end])}
    doc["stability"]["comparisons"][0]["ci"][1] = [-0.05, 0.002]
    assert [r["verdict"] for r in claim_rows(doc) if r["id"] == "path"] == ["inconclusive or holds"]
    assert stable_text({"holds", "partly", "does not hold"}, CLAIM_WORST_FIRST) == "does not hold or partly or holds"


def test_remedy_verdict_reached_at_one_end_of_the_counts():
    from tests.test_benchmark_remedy import _doc

    base = _doc(57, 0)
    base["statuses"], base["steps_total"] = ["reached", "collision", "stalled", "timeout", "diverged"], 1
    raised = copy.deepcopy(base)   # a draw with 5 collisions: beyond the base's Wilson upper bound
    r = raised["rates"][1]
    r["collision"] = {"count": 5, "rate": 5 / 200, "ci": list(wilson_interval(5, 200))}
    doc = {**base, "stability": doc_ranges([base, raised])}
    (row,) = remedy_rows(doc)
    assert row["verdict"].startswith("lowers the stall rate but RAISES the collision rate") and " or " in row["verdict"]
    assert "[0.0, 2.5] %" in remedy_section(doc)


def test_perturbed_scenario_moves_start_and_target_by_a_few_ulps_in_antithetic_pairs():
    s = {"id": "s00007", "start": [0.75, -3.2, 1.1], "target": [11.0, 5.5], "obstacles": [{"type": "circle"}],
         "meta": {"L_star": 12.0}}
    a, b = perturbed_scenario(s, 0, 2), perturbed_scenario(s, 1, 2)
    assert a == perturbed_scenario(s, 0, 2) and a["obstacles"] == s["obstacles"] and a["meta"] == s["meta"]
    nom = np.array(s["start"] + s["target"])
    da, db = np.array(a["start"] + a["target"]) - nom, np.array(b["start"] + b["target"]) - nom
    ulp = np.spacing(np.maximum(np.abs(nom), 1.0))
    ka, kb = da / ulp, db / ulp
    assert np.all(np.abs(ka) >= 1) and np.all(np.abs(ka) <= 4) and np.allclose(ka, np.round(ka))
    assert np.array_equal(kb, -ka)   # draw 1 mirrors draw 0
    assert s["start"] == [0.75, -3.2, 1.1]   # the input is not changed
    other = perturbed_scenario({**s, "id": "s00008"}, 0, 2)
    assert other["start"] != a["start"] or other["target"] != a["target"]   # seeded by the scenario id


@pytest.mark.slow
def test_probe_on_a_tiny_benchmark_stores_ranges_around_the_nominal_aggregates(tmp_path):
    """A tiny benchmark with 2 draws: the nominal aggregates are those of the same run without
    draws (the block is the only new key), every stored range contains the nominal value, the
    draws' chunk files sit inside the chunk folder; a rerun resumes every draw."""
    from tests.test_benchmark import run_in

    extra = ["benchmark.n_scenarios=6", "sim.t_max=12.0"]
    plain = run_in(tmp_path / "a", *extra)
    probed = run_in(tmp_path / "b", *extra, "benchmark.stability_draws=2")
    st = probed.pop("stability")
    strip = lambda d: {k: v for k, v in d.items() if k not in ("ran", "skipped")}  # noqa: E731
    assert strip(probed) == strip(plain)
    assert st["draws"] == 2 and set(st["flips"]) == {a["name"] for a in probed["arms"]}
    for r, s in zip(probed["rates"], st["rates"]):
        for status in probed["statuses"]:
            lo, hi = s[status]["count"]
            assert lo <= r[status]["count"] <= hi and s[status]["flips"] <= r["n"]
    for c, s in zip(probed["comparisons"], st["comparisons"]):
        if c["median_diff"] is not None:
            assert s["median_diff"][0] <= c["median_diff"] <= s["median_diff"][1]
            assert s["wilcoxon_p"][0] <= c["wilcoxon_p"] <= s["wilcoxon_p"][1]
    for k in (1, 2):
        assert len(list((tmp_path / "b" / "chunks" / f"draw-{k}" / "chunks").glob("chunk-*.parquet"))) == 2
    again = run_in(tmp_path / "b", *extra, "benchmark.stability_draws=2")
    assert again["ran"] == 0 and again["stability"] == st
    assert json.loads((tmp_path / "b" / "aggregates.json").read_text())["stability"] == json.loads(json.dumps(st))
    assert all(math.isfinite(v) for s in st["comparisons"] for v in (s["wilcoxon_p"] or []))


def test_check_outputs_compares_within_the_stored_ranges():
    """experiments.check_outputs with a baseline that has a stability block: itself and a draw
    inside the stored ranges pass; a count beyond its range, a median beyond 4 x its range
    (and the floor), a p beyond its log10 range and a verdict that changes are reported."""
    from experiments.check_outputs import STORED_FLOOR_CI, compare_aggregates

    old = _with_block(_committed("benchmark"))
    assert compare_aggregates(old, old) == []
    inside, _ = _move(old, 1.0)
    assert compare_aggregates(inside, old) == []
    bad = copy.deepcopy(old)   # a status that no draw flipped moves
    r = next(r for r in bad["rates"] if r["arm"] == "ellipse_mpc" and r["level"] == "all")
    lo, hi = next(s for s in old["stability"]["rates"] if s["arm"] == "ellipse_mpc" and s["level"] == "all")["stalled"]["count"]
    r["stalled"]["count"] = hi + 1
    assert any("stalled" in line for line in compare_aggregates(bad, old))
    bad = copy.deepcopy(old)
    c = next(c for c in bad["comparisons"] if c["metric"] == "tv_omega" and c["a"] == "ellipse_mpc" and c["b"] == "ellipse_tanh")
    s = next(x for x in old["stability"]["comparisons"] if (x["a"], x["b"], x["metric"]) == (c["a"], c["b"], c["metric"]))
    width = s["median_diff"][1] - s["median_diff"][0]
    c["median_diff"] += 4.0 * width * 1.01 + STORED_FLOOR_CI * (c["ci"][1] - c["ci"][0])
    assert any("median" in line for line in compare_aggregates(bad, old))
    bad = copy.deepcopy(old)
    c = next(c for c in bad["comparisons"] if c["metric"] == "tv_omega" and c["a"] == "ellipse_tanh")   # p 1.7e-4
    c["wilcoxon_p"] *= 10.0   # the stored range spans a factor 1.5 ** 2 (0.35 in log10): 4 x that is 1.4 > 1
    assert not any(" p " in line for line in compare_aggregates(bad, old))
    c["wilcoxon_p"] *= 1e2
    assert any(" p " in line for line in compare_aggregates(bad, old))
    bad = copy.deepcopy(old)   # a rerun whose own draws reach another verdict (its block says so)
    bad["stability"]["verdicts"]["claims"]["path"] = ["does not hold"]
    assert any("benchmark verdicts" in line for line in compare_aggregates(bad, old))
