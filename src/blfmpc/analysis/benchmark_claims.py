"""The "Beyond the paper's scenarios" section of REPLICATION.md (issue 9), generated from the
benchmark's ``aggregates.json``: each Table 8 claim that the benchmark can test, the paired
comparisons that bear on it, and a verdict in general.

Claims are data (``CLAIMS``); `verdict` is a pure function of the comparisons. A
comparison *supports* a claim when its bootstrap 95 % interval of the median difference lies
entirely on the claimed side of 0, *contradicts* it when the interval lies entirely on the
other side, and is *inconclusive* otherwise (or when no scenario has both values). Verdict:
``holds`` if every comparison supports the claim, ``partly`` if some do and none contradict,
``does not hold`` if some contradict and none support, ``mixed`` if both happen, ``inconclusive``
if none is decided, ``not checkable`` without data.

``remedy_rows`` / ``remedy_section``: the local-minimum remedies (issue 13) judged on the
benchmark by the rules in `remedy_rows`. The command line is
``python -m experiments.benchmark_report [results/benchmark/aggregates.json]``; REPLICATION.md's
section comes from ``experiments/report.py``.
"""

from __future__ import annotations

CLAIMS = (
    {"id": "conservatism", "claim": "Table 8: the ellipse is less conservative than the circle (closer approach).",
     "factor": "construction", "metric": "clearance_world_m", "sign": -1},
    {"id": "path", "claim": "Consequence of weaker conservatism: the ellipse gives shorter paths (path length / L*).",
     "factor": "construction", "metric": "path_ratio", "sign": -1},
    {"id": "smooth_omega", "claim": "Section 4 / Figs. 11-12: the MPC heading makes omega fluctuate less (total variation).",
     "factor": "controller", "metric": "tv_omega", "sign": -1},
    {"id": "S", "claim": "Table 8: the potential-energy index S is smaller for the MPC heading (S at rest).",
     "factor": "controller", "metric": "S_rest", "sign": -1},
    {"id": "omega_bound", "claim": "Table 8: the MPC heading keeps \\|omega\\| within its bound (time outside it).",
     "factor": "controller", "metric": "time_outside_omega", "sign": -1},
)


def classify(comp: dict, sign: int) -> str:
    """supports / contradicts / inconclusive for one comparison (a - b, claimed sign of a - b)."""
    if not comp.get("n") or comp.get("ci") is None or comp["ci"][0] is None:
        return "no data"
    lo, hi = comp["ci"]
    if (sign < 0 and hi < 0) or (sign > 0 and lo > 0):
        return "supports"
    if (sign < 0 and lo > 0) or (sign > 0 and hi < 0):
        return "contradicts"
    return "inconclusive"


def verdict(classes: list[str]) -> str:
    decided = [c for c in classes if c != "no data"]
    if not decided:
        return "not checkable"
    sup, con = decided.count("supports"), decided.count("contradicts")
    if sup == len(decided):
        return "holds"
    if sup and con:
        return "mixed"
    if sup:
        return "partly"
    if con:
        return "does not hold"
    return "inconclusive"


def claim_rows(doc: dict) -> list[dict]:
    """One row per claim: the comparisons it rests on, their classes and the verdict."""
    rows = []
    for c in CLAIMS:
        comps = [x for x in doc["comparisons"] if x.get("factor") == c["factor"] and x["metric"] == c["metric"]]
        classes = [classify(x, c["sign"]) for x in comps]
        rows.append({**c, "comparisons": comps, "classes": classes, "verdict": verdict(classes)})
    return rows


def _cmp_text(x: dict, cls: str) -> str:
    if not x["n"]:
        return f"{x['a']} vs {x['b']}: no scenario with both values"
    return (f"{x['a']} - {x['b']}: median {x['median_diff']:.3g} [{x['ci'][0]:.3g}, {x['ci'][1]:.3g}], "
            f"n = {x['n']}, p = {x['wilcoxon_p']:.2g} ({cls})")


def section(doc: dict) -> str:
    """The Markdown section (rates per arm, then the claims table)."""
    lines = ["## Beyond the paper's scenarios", "",
             f"{doc['n_scenarios']} scenarios ({doc['set']}; {doc['scenarios_with_path']} with a collision-free path "
             f"for a point vehicle), every arm on each, judged against the physical obstacles. Obstacle models: "
             + "; ".join(f"`{k}`: {v}" for k, v in doc["constructions"].items()) + "."
             + (f" Admissible scenarios: {doc['rejection']}." if doc.get("rejection") else ""),
             "", "Arms: " + "; ".join(f"`{a['name']}` = {a['construction']} model + {a['controller']} controller"
                                       + (f" with {', '.join(a['overrides'])}" if a.get("overrides") else "")
                                       for a in doc.get("arms", [])) + ". Rates over all density levels, Wilson 95 % intervals:",
             "",
             "| arm | reached | collision | stalled | timeout |", "|---|---|---|---|---|"]
    for r in doc["rates"]:
        if r["level"] == "all":
            cell = lambda s: f"{100 * r[s]['rate']:.1f} % [{100 * r[s]['ci'][0]:.1f}, {100 * r[s]['ci'][1]:.1f}]"  # noqa: E731
            lines.append(f"| {r['arm']} | " + " | ".join(cell(s) for s in ("reached", "collision", "stalled", "timeout")) + " |")
    lines += ["", "| claim | paired comparisons (median of a - b, bootstrap 95 % CI) | verdict in general |", "|---|---|---|"]
    for row in claim_rows(doc):
        body = "; ".join(_cmp_text(x, k) for x, k in zip(row["comparisons"], row["classes"])) or "not in the benchmark's comparisons"
        lines.append(f"| {row['claim']} | {body} | **{row['verdict']}** |")
    lines += ["", "A comparison is paired on the scenarios where both arms have the metric (the path ratio: both reached); "
              "p is the Wilcoxon signed-rank test. It supports a claim when its bootstrap interval lies entirely on the "
              "claimed side of 0; 'holds' needs every comparison (each level of the other factor) to support it. "
              "Rates by density level, the paired distributions and the worst cases per arm: results/benchmark/ "
              "(summary.md, rates_vs_density.png, paired_differences.png, gallery/)."]
    extra = remedy_section(doc)
    return "\n".join(lines) + "\n" + ("\n" + extra if extra else "")


def remedy_rows(doc: dict) -> list[dict]:
    """Issue 13 on the benchmark: for every arm that differs from another arm by its overrides
    only (a remedy such as ``field.escape=vortex``), the stall, collision and reached rates of
    both over all levels (Wilson 95 %), the paired path-ratio and S costs on the scenarios both
    reach, and the verdict. Rules: the remedy *lowers the stall rate* when its Wilson interval
    lies entirely below the base arm's; it must not *raise the collision rate beyond its
    interval*: the remedy's collision rate must not exceed the base arm's Wilson upper bound; it
    *reaches P_T more often* when its reached-rate interval lies entirely above the base's."""
    rates = {r["arm"]: r for r in doc["rates"] if r["level"] == "all"}
    rows = []
    for x in doc["comparisons"]:
        if x.get("factor") != "overrides" or x["metric"] != "path_ratio":
            continue
        base, rem = rates.get(x["a"]), rates.get(x["b"])
        if base is None or rem is None:
            continue
        costs = {c["metric"]: c for c in doc["comparisons"]
                 if c.get("factor") == "overrides" and c["a"] == x["a"] and c["b"] == x["b"]}
        lower_stall = rem["stalled"]["ci"][1] < base["stalled"]["ci"][0]
        collision_ok = rem["collision"]["rate"] <= base["collision"]["ci"][1]
        more_reached = rem["reached"]["ci"][0] > base["reached"]["ci"][1]
        verdict = ("lowers the stall rate, collisions within the interval" if lower_stall and collision_ok else
                   "lowers the stall rate but RAISES the collision rate" if lower_stall else
                   "no clear change in the stall rate" + ("" if collision_ok else "; RAISES the collision rate"))
        verdict += ("; reaches P_T more often beyond the intervals" if more_reached else
                    "; the reached rate is not higher beyond the intervals (the stalls become timeouts)"
                    if lower_stall else "")
        rows.append({"base": x["a"], "remedy": x["b"], "base_rates": base, "remedy_rates": rem, "costs": costs,
                     "lower_stall": lower_stall, "collision_ok": collision_ok, "more_reached": more_reached,
                     "verdict": verdict})
    return rows


def remedy_section(doc: dict, folder: str | None = None, other: dict | None = None) -> str:
    """Markdown for `remedy_rows` (empty when the benchmark has no remedy arm). ``folder``:
    where its results are (named in the text); ``other``: the aggregates of the benchmark shown
    above it, to say whether both ran the same scenarios (their ``set_id``)."""
    rows = remedy_rows(doc)
    if not rows:
        return ""
    pct = lambda r, s: f"{100 * r[s]['rate']:.1f} % [{100 * r[s]['ci'][0]:.1f}, {100 * r[s]['ci'][1]:.1f}]"  # noqa: E731
    source = ""
    if "benchmark" in doc:   # which run, and on which set
        same = other is not None and doc.get("set_id") is not None and doc.get("set_id") == other.get("set_id")
        source = (f"Benchmark `{doc['benchmark']}`: {doc['n_scenarios']} scenarios ({doc['set']}"
                  + (f"; the same scenarios as `{other['benchmark']}` above" if same else "")
                  + ")" + (f", {folder}" if folder else "") + ". ")
    lines = ["### Escaping local minima on the benchmark", "",
             source + "Each remedy arm is the arm it modifies plus its overrides, run on the same scenarios. Rule: it lowers "
             "the stall rate when its Wilson interval lies entirely below the base arm's; its collision rate must "
             "not exceed the base arm's Wilson upper bound; it reaches P_T more often when its reached-rate interval "
             "lies entirely above the base arm's. Costs: paired medians (remedy - base) on the scenarios "
             "both reach.", "",
             "| remedy vs base | stalled | timeout | collision | reached | path ratio cost | S_rest cost | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        neg = lambda v: 0.0 - v + 0.0  # noqa: E731  (remedy - base; + 0.0 prints no '-0')
        cost = lambda m: (f"{neg(r['costs'][m]['median_diff']):.3g} [{neg(r['costs'][m]['ci'][1]):.3g}, "  # noqa: E731
                          f"{neg(r['costs'][m]['ci'][0]):.3g}], n = {r['costs'][m]['n']}") \
            if m in r["costs"] and r["costs"][m]["n"] else "no pair"
        b, m = r["base_rates"], r["remedy_rates"]
        lines.append(f"| `{r['remedy']}` vs `{r['base']}` | {pct(m, 'stalled')} vs {pct(b, 'stalled')} | "
                     f"{pct(m, 'timeout')} vs {pct(b, 'timeout')} | "
                     f"{pct(m, 'collision')} vs {pct(b, 'collision')} | {pct(m, 'reached')} vs {pct(b, 'reached')} | "
                     f"{cost('path_ratio')} | {cost('S_rest')} | **{r['verdict']}** |")
    return "\n".join(lines) + "\n"
