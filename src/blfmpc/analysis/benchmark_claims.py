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
benchmark by the rules in `remedy_rows` (paired, exact McNemar, when the aggregates have
``paired_outcomes``); ``peers_section``: the peer methods (issue 20). With a ``stability`` block
(issue 18) every statistic prints from its stored range (`ranged`, `num`) and every
verdict is each one reached by a draw or at either end of the ranges (`stable_text`). The command line is
``python -m experiments.benchmark_report [results/benchmark/aggregates.json]``; REPLICATION.md's
section comes from ``blfmpc.pipeline.report``.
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
    """One row per claim: the comparisons it rests on, their classes and the verdict. With a
    stability block (benchmark.stability_draws > 0), a verdict or class that is not the same
    for the nominal run, every draw and every statistic at either end of its stored range is
    every one seen, worst first, joined by "or" (`stable_text`; counted as the worst)."""
    rows = _claim_rows(doc)
    if not doc.get("stability"):
        return rows
    ends = [_claim_rows(at_end(doc, e)) for e in ("lo", "hi")]
    seen = doc["stability"].get("verdicts", {})
    for i, row in enumerate(rows):
        vs = set(seen.get("claims", {}).get(row["id"], [])) | {e[i]["verdict"] for e in ends}
        row["verdict"] = stable_text(vs, CLAIM_WORST_FIRST)
        stored = seen.get("classes", {}).get(row["id"], [[] for _ in row["classes"]])
        row["classes"] = [stable_text(set(stored[k] if k < len(stored) else []) | {e[i]["classes"][k] for e in ends},
                                      CLASS_WORST_FIRST) for k in range(len(row["classes"]))]
    return rows


CLAIM_WORST_FIRST = ("does not hold", "mixed", "inconclusive", "not checkable", "partly", "holds")
CLASS_WORST_FIRST = ("contradicts", "inconclusive", "no data", "supports")
REMEDY_WORST_FIRST = ("RAISES", "LESS often", "no clear change", "no paired change", "become timeouts", "reaches P_T more often")
ALPHA = 0.05   # the level of the paired exact McNemar tests (issue 20)


def stable_text(seen, worst_first) -> str:
    """The verdicts ``seen`` (a set) as one text: the single one, or all of them worst first
    (the first name of ``worst_first`` each contains), joined by " or "."""
    rank = lambda v: next((i for i, w in enumerate(worst_first) if w in v), len(worst_first))  # noqa: E731
    return " or ".join(sorted(set(seen), key=lambda v: (rank(v), v)))


def worst(text: str) -> str:
    """The verdict a stable text counts as: its first (the worst)."""
    return text.split(" or ")[0]


def reached_verdicts(docs) -> dict:
    """Every verdict the aggregates ``docs`` (the nominal run's and each perturbed draw's)
    reach, for the stability block: claims, the classes of each claim's comparisons, remedies."""
    claims, classes, remedies, paired = {}, {}, {}, {}
    for d in docs:
        for r in _claim_rows(d):
            claims.setdefault(r["id"], set()).add(r["verdict"])
            cl = classes.setdefault(r["id"], [set() for _ in r["classes"]])
            for k, c in enumerate(r["classes"]):
                if k < len(cl):
                    cl[k].add(c)
        for r in _remedy_rows(d):
            remedies.setdefault(f"{r['remedy']} vs {r['base']}", set()).add(r["verdict"])
        for r in paired_reach_rows({k: v for k, v in d.items() if k != "stability"}):
            paired.setdefault(f"{r['a']} vs {r['b']}", set()).add(r["reading"])
    return {"claims": {k: sorted(v) for k, v in claims.items()},
            "classes": {k: [sorted(c) for c in v] for k, v in classes.items()},
            "remedies": {k: sorted(v) for k, v in remedies.items()},
            **({"paired": {k: sorted(v) for k, v in paired.items()}} if paired else {})}


# ----------------------------------------------------------------------------------------
# the stored ranges (issue 18): statistics at either end, and as ranges to print
# ----------------------------------------------------------------------------------------
def _pairs(doc: dict):
    """(nominal entry, stability entry) of every rate row and comparison that has both."""
    st = doc.get("stability") or {}
    key_r = lambda r: (r["arm"], r["level"])  # noqa: E731
    key_c = lambda c: (c.get("factor"), c["a"], c["b"], c["metric"])  # noqa: E731
    key_o = lambda c: (c.get("factor"), c["a"], c["b"], c["outcome"])  # noqa: E731
    key_f = lambda c: c["arm"]  # noqa: E731
    key_m = lambda c: (c["base"], c["remedy"])  # noqa: E731
    for part, key in (("rates", key_r), ("comparisons", key_c), ("paired_outcomes", key_o), ("failures", key_f),
                      ("remedy_costs", key_m)):
        ranges = {key(x): x for x in st.get(part, [])}
        for x in doc.get(part, []):
            if key(x) in ranges:
                yield part, x, ranges[key(x)]


_NAMES = ("arm", "level", "a", "b", "metric", "factor", "outcome", "base", "remedy")   # what names an entry (not a statistic)


def _ranged_fields(nominal: dict, rng: dict):
    """(container, key, [lo, hi]) of every number of ``nominal`` with a stored range in ``rng``."""
    for k, r in rng.items():
        if k not in nominal:
            continue
        v = nominal[k]
        if isinstance(v, dict) and isinstance(r, dict):
            yield from _ranged_fields(v, r)
        elif k == "ci" and isinstance(v, list) and isinstance(r, list):
            for i, ri in enumerate(r):
                if ri is not None and i < len(v) and v[i] is not None:
                    yield v, i, ri
        elif isinstance(r, list) and len(r) == 2 and v is not None and not isinstance(r[0], list):
            yield nominal, k, r


def at_end(doc: dict, end: str) -> dict:
    """A copy of the aggregates ``doc`` with every statistic that has a stored range (its
    ``stability`` block) at the ``lo`` or ``hi`` end of it."""
    import copy

    out = copy.deepcopy(doc)
    i = 0 if end == "lo" else 1
    for _, x, r in _pairs(out):
        for cont, k, rng in list(_ranged_fields(x, {kk: vv for kk, vv in r.items() if kk not in _NAMES})):
            cont[k] = rng[i]
    return out


def ranged(doc: dict) -> dict:
    """A copy of the aggregates ``doc`` in which every statistic with a stored range is a
    `blfmpc.analysis.stability.Ranged` (an integer: ``RangedInt``) over it: it prints as
    one number when both ends print alike, else as [lo, hi]."""
    import copy

    from blfmpc.analysis.stability import Ranged, RangedInt

    out = copy.deepcopy(doc)
    for _, x, r in _pairs(out):
        for cont, k, (lo, hi) in list(_ranged_fields(x, {kk: vv for kk, vv in r.items() if kk not in _NAMES})):
            v = cont[k]
            cont[k] = RangedInt(v, lo, hi) if isinstance(v, int) and not isinstance(v, bool) else Ranged(v, lo, hi)
    return out


def num(x, spec: str, scale: float = 1.0) -> str:
    """``x`` (a number or a Ranged one) times ``scale`` in the format ``spec``; a range whose
    ends print alike prints once, else as [lo, hi]; '-0' prints as 0."""
    from blfmpc.analysis.stability import Ranged, RangedInt

    def f(v):
        v = v if scale == 1.0 else scale * v
        return format(v + 0.0 if isinstance(v, float) else v, spec)

    if isinstance(x, (Ranged, RangedInt)):
        lo, hi = (int(x.lo), int(x.hi)) if isinstance(x, RangedInt) else (float(x.lo), float(x.hi))
        a, b = (f(lo), f(hi)) if scale >= 0 else (f(hi), f(lo))
        return a if a == b else f"[{a}, {b}]"
    return f(x)


def ci_text(lo, hi, spec: str, scale: float = 1.0) -> str:
    """An interval ``[lo, hi]`` whose ends may be Ranged: the widest over their ranges (the
    lower end's minimum, the upper end's maximum), in the format ``spec``."""
    a = lo.lo if hasattr(lo, "lo") else lo
    b = hi.hi if hasattr(hi, "hi") else hi
    return f"[{num(a, spec, scale)}, {num(b, spec, scale)}]"


def neg(x):
    """-x, a Ranged one's range mirrored."""
    from blfmpc.analysis.stability import Ranged

    if isinstance(x, Ranged):
        return Ranged(0.0 - float(x) + 0.0, -x.hi + 0.0, -x.lo + 0.0)
    return 0.0 - x + 0.0


def sensitivity_note(doc: dict) -> str:
    """One sentence on what the stability block found (empty without one): the probe, how many
    runs flip status per arm, that ranges print as [min, max] and 'X or Y' verdicts count as X."""
    st = doc.get("stability")
    if not st:
        return ""
    flips = st.get("flips", {})
    n_flip = sum(flips.values())
    fl = (", ".join(f"`{a}` {n}" for a, n in sorted(flips.items()) if n) or "none")
    wide = sum(1 for _, x, r in _pairs(doc) for _c, _k, (lo, hi) in
               _ranged_fields(x, {k: v for k, v in r.items() if k not in _NAMES})
               if lo != hi)
    return (f"Rounding sensitivity: every run was rerun {st['draws']} times with its start and target moved by 1-4 ulps "
            f"and each rerun aggregated alone; {n_flip} runs change status under it ({fl}), and {wide} of the statistics "
            "move. A number printed as [min, max] is one whose ends print differently at the precision shown (an "
            "interval is printed the widest over the draws), a "
            "verdict printed as 'X or Y' is reached by some draw or at either end of those ranges and counts as X, "
            "the worse.")


def _claim_rows(doc: dict) -> list[dict]:
    rows = []
    for c in CLAIMS:
        comps = [x for x in doc["comparisons"] if x.get("factor") == c["factor"] and x["metric"] == c["metric"]]
        classes = [classify(x, c["sign"]) for x in comps]
        rows.append({**c, "comparisons": comps, "classes": classes, "verdict": verdict(classes)})
    return rows


def _cmp_text(x: dict, cls: str) -> str:
    if not x["n"]:
        return f"{x['a']} vs {x['b']}: no scenario with both values"
    return (f"{x['a']} - {x['b']}: median {num(x['median_diff'], '.3g')} "
            f"{ci_text(x['ci'][0], x['ci'][1], '.3g')}, n = {num(x['n'], 'd')}, p = {num(x['wilcoxon_p'], '.2g')} ({cls})")


def section(doc: dict) -> str:
    """The Markdown section (rates per arm, then the claims table); with a stability block, its
    ranges and every verdict reached (`claim_rows`, `sensitivity_note`)."""
    rows = claim_rows(doc)
    raw, doc = doc, ranged(doc)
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
            cell = lambda s: f"{num(r[s]['rate'], '.1f', 100)} % {ci_text(r[s]['ci'][0], r[s]['ci'][1], '.1f', 100)}"  # noqa: E731
            lines.append(f"| {r['arm']} | " + " | ".join(cell(s) for s in ("reached", "collision", "stalled", "timeout")) + " |")
    lines += paired_reach_lines(raw)
    lines += failure_lines(doc)
    lines += ["", "| claim | paired comparisons (median of a - b, bootstrap 95 % CI) | verdict in general |", "|---|---|---|"]
    comps = {(x.get("factor"), x["a"], x["b"], x["metric"]): x for x in doc["comparisons"]}
    for row in rows:
        body = "; ".join(_cmp_text(comps[(x.get("factor"), x["a"], x["b"], x["metric"])], k)
                         for x, k in zip(row["comparisons"], row["classes"])) or "not in the benchmark's comparisons"
        lines.append(f"| {row['claim']} | {body} | **{row['verdict']}** |")
    lines += ["", "A comparison is paired on the scenarios where both arms have the metric (the path ratio: both reached); "
              "p is the Wilcoxon signed-rank test. It supports a claim when its bootstrap interval lies entirely on the "
              "claimed side of 0; 'holds' needs every comparison (each level of the other factor) to support it. "
              "Rates by density level, the paired distributions and the worst cases per arm: results/benchmark/ "
              "(summary.md, rates_vs_density.png, paired_differences.png, reached_by_budget.png, gallery/)."]
    note = sensitivity_note(raw)
    if note:
        lines += ["", note]
    extra = remedy_section(raw)
    return "\n".join(lines) + "\n" + ("\n" + extra if extra else "")


def remedy_cost_lines(doc: dict) -> list[str]:
    """Where each remedy acts (``remedy_costs``; none without them): on the scenarios both arms
    reach, how many runs the remedy changed at all (0: the paired costs above are 0 by
    construction), and its path ratio and S_rest on the scenarios only it reaches."""
    rows = doc.get("remedy_costs")
    if not rows:
        return []
    f = lambda v: "-" if v is None else num(v, ".3g")  # noqa: E731
    lines = ["", "Where the remedy acts: the paired costs are taken on the scenarios both reach, where a remedy "
                 "changes a run only if it acted there; its own cost shows on the scenarios it reaches and the base "
                 "does not (rescued), against the base arm's medians over the scenarios the base reaches:", "",
             "| remedy vs base | both reach | runs changed there | rescued | path ratio (rescued / base) | "
             "S_rest (rescued / base) |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| `{r['remedy']}` vs `{r['base']}` | {num(r['both_reached'], 'd')} | {num(r['acted_where_both'], 'd')} | "
                     f"{num(r['rescued'], 'd')} | {f(r['rescued_path_ratio'])} / {f(r['base_path_ratio'])} | "
                     f"{f(r['rescued_S_rest'])} / {f(r['base_S_rest'])} |")
    return lines


def budget_lines(doc: dict) -> list[str]:
    """Markdown lines of the reached-by-budget curve per arm (``reached_by_budget``; none
    without it): the share of runs that reached P_T within x L* / v_ref, x in columns; a share
    beyond an arm's ``valid_to`` (some runs were cut off earlier) is marked with '>='. With a
    stability block, a share whose range prints differently prints as [min, max]."""
    rb = doc.get("reached_by_budget")
    if not rb or not rb.get("arms"):
        return []
    from blfmpc.analysis.stability import Ranged

    st = {r["arm"]: r for r in (doc.get("stability") or {}).get("reached_by_budget", [])}
    xs = rb["arms"][0]["x"]
    lines = ["", f"Reached by budget: the share of runs at P_T within x L* / v_ref (v_ref = {rb['v_ref']:g} m/s; "
                 + (f"t_max = max({doc['time_budget']['floor']:g} s, {doc['time_budget']['factor']:g} L* / v_ref) per scenario"
                    if doc.get("time_budget") else "every run's t_max the same")
                 + "; '>=' where some runs had less time than that):", "",
             "| arm | " + " | ".join(f"x = {x:g}" for x in xs) + " |", "|---|" + "---|" * len(xs)]
    for r in rb["arms"]:
        rng = st.get(r["arm"], {}).get("share") or [None] * len(xs)
        cells = []
        for i, (x, v) in enumerate(zip(xs, r["share"])):
            if v is None:
                cells.append("-")
                continue
            v = Ranged(v, *rng[i]) if rng[i] else v
            cells.append((">= " if r["valid_to"] is not None and x > r["valid_to"] + 1e-12 else "") + num(v, ".1f", 100) + " %")
        lines.append(f"| {r['arm']} | " + " | ".join(cells) + " |")
    return lines


def failure_lines(doc: dict) -> list[str]:
    """Markdown lines of the failure classes per arm (`blfmpc.analysis.failures`; none
    when the aggregates have no ``failures``); ``doc`` may be `ranged` or not."""
    from blfmpc.analysis.failures import CLASSES, LABELS, NEAR_M, PROGRESS

    rows = doc.get("failures")
    if not rows:
        return []
    used = [c for c in CLASSES if any((getattr(r["classes"][c], "hi", r["classes"][c])) for r in rows)]
    lines = ["", f"Why runs did not reach P_T (blfmpc.analysis.failures: stalled within {NEAR_M:g} m of P_T is a "
                 f"displaced rest point, farther a local minimum; a timeout is progressing when at least "
                 f"{100 * PROGRESS:.0f} % of its path went toward P_T, else oscillating or circling):", "",
             "| arm | not reached | " + " | ".join(LABELS[c] for c in used) + " |",
             "|---|---|" + "---|" * len(used)]
    for r in rows:
        lines.append(f"| {r['arm']} | {num(r['failed'], 'd')} of {num(r['n'], 'd')} | "
                     + " | ".join(num(r["classes"][c], "d") for c in used) + " |")
    return lines


def paired_reach_rows(doc: dict) -> list[dict]:
    """Reach outcomes paired per scenario for every factor pair other than a remedy's (the
    model and heading factors): the discordant counts, the exact McNemar p and the reading
    ('a reaches P_T more often', 'b ...', 'no paired difference' at the 5 % level); with a
    stability block, every reading reached, worst first."""
    def rows_of(d):
        out = []
        for c in d.get("paired_outcomes", []):
            if c["outcome"] != "reached" or c.get("factor") == "overrides":
                continue
            more = c["mcnemar_p"] < ALPHA and c["a_only"] != c["b_only"]
            who = c["a"] if c["a_only"] > c["b_only"] else c["b"]
            out.append({**c, "reading": f"`{who}` reaches P_T more often" if more else "no paired difference"})
        return out
    rows = rows_of(doc)
    if doc.get("stability"):
        ends = [rows_of(at_end(doc, e)) for e in ("lo", "hi")]
        seen = doc["stability"].get("verdicts", {}).get("paired", {})
        for i, r in enumerate(rows):
            vs = set(seen.get(f"{r['a']} vs {r['b']}", [])) | {e[i]["reading"] for e in ends}
            r["reading"] = stable_text(vs, ("no paired difference",))
    return rows


def paired_reach_lines(doc: dict) -> list[str]:
    """Markdown lines of `paired_reach_rows` (none without paired outcomes)."""
    rows = paired_reach_rows(doc)
    if not rows:
        return []
    rg = {(c["a"], c["b"], c["outcome"]): c for c in ranged(doc).get("paired_outcomes", [])}
    lines = ["", "Reach outcomes paired per scenario (exact McNemar test of the discordant scenarios, "
                 "scipy.stats.binomtest; beside the unpaired Wilson intervals above):", "",
             "| a vs b | factor | both reach | a only | b only | neither | McNemar p | reading |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = rg[(r["a"], r["b"], "reached")]
        lines.append(f"| `{r['a']}` vs `{r['b']}` | {r['factor']} | {num(c['both'], 'd')} | {num(c['a_only'], 'd')} | "
                     f"{num(c['b_only'], 'd')} | {num(c['neither'], 'd')} | {num(c['mcnemar_p'], '.2g')} | {r['reading']} |")
    return lines


def remedy_rows(doc: dict) -> list[dict]:
    """`_remedy_rows`; with a stability block, a verdict that is not the same for the
    nominal run, every draw and every statistic at either end of its range is every one seen,
    worst first, joined by "or" (counted as the worst)."""
    rows = _remedy_rows(doc)
    if not doc.get("stability"):
        return rows
    ends = [_remedy_rows(at_end(doc, e)) for e in ("lo", "hi")]
    seen = doc["stability"].get("verdicts", {}).get("remedies", {})
    for i, row in enumerate(rows):
        vs = set(seen.get(f"{row['remedy']} vs {row['base']}", [])) | {e[i]["verdict"] for e in ends}
        row["verdict"] = stable_text(vs, REMEDY_WORST_FIRST)
    return rows


def _remedy_rows(doc: dict) -> list[dict]:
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
        po = {c["outcome"]: c for c in doc.get("paired_outcomes", []) if (c["a"], c["b"]) == (x["a"], x["b"])}
        po = po if all(o in po for o in ("reached", "stalled", "collision")) else {}
        if po:   # paired (issue 20): exact McNemar on the discordant scenarios (a = base, b = remedy)
            sig = lambda o, more: po[o]["mcnemar_p"] < ALPHA and (po[o]["b_only"] > po[o]["a_only"]) == more  # noqa: E731
            lower_stall = sig("stalled", False)
            collision_ok = rem["collision"]["rate"] <= base["collision"]["ci"][1] and not sig("collision", True)
            more_reached = sig("reached", True)
        else:    # aggregates written before the paired outcomes: the Wilson intervals alone
            lower_stall = rem["stalled"]["ci"][1] < base["stalled"]["ci"][0]
            collision_ok = rem["collision"]["rate"] <= base["collision"]["ci"][1]
            more_reached = rem["reached"]["ci"][0] > base["reached"]["ci"][1]
        verdict = ("lowers the stall rate, collisions within the interval" if lower_stall and collision_ok else
                   "lowers the stall rate but RAISES the collision rate" if lower_stall else
                   "no clear change in the stall rate" + ("" if collision_ok else "; RAISES the collision rate"))
        if po:
            verdict = verdict.replace("no clear change in the stall rate", "no paired change in the stall rate")
            verdict += ("; reaches P_T more often (paired)" if more_reached else
                        "; reaches P_T LESS often (paired)" if sig("reached", False) else
                        "; reaches P_T no more often (paired; the stalls become timeouts)" if lower_stall else "")
        else:
            verdict += ("; reaches P_T more often beyond the intervals" if more_reached else
                        "; the reached rate is not higher beyond the intervals (the stalls become timeouts)"
                        if lower_stall else "")
        rows.append({"base": x["a"], "remedy": x["b"], "base_rates": base, "remedy_rates": rem, "costs": costs, "paired": po,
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
    note = sensitivity_note(doc)
    rg = ranged(doc)
    rates = {r["arm"]: r for r in rg["rates"] if r["level"] == "all"}
    comps = {(c.get("factor"), c["a"], c["b"], c["metric"]): c for c in rg["comparisons"]}
    for r in rows:   # the printed statistics from their ranges; the verdicts are remedy_rows'
        r["base_rates"], r["remedy_rates"] = rates[r["base"]], rates[r["remedy"]]
        r["costs"] = {m: comps[(c.get("factor"), c["a"], c["b"], c["metric"])] for m, c in r["costs"].items()}
    pct = lambda r, s: f"{num(r[s]['rate'], '.1f', 100)} % {ci_text(r[s]['ci'][0], r[s]['ci'][1], '.1f', 100)}"  # noqa: E731
    source = ""
    if "benchmark" in doc:   # which run, and on which set
        same = other is not None and doc.get("set_id") is not None and doc.get("set_id") == other.get("set_id")
        source = (f"Benchmark `{doc['benchmark']}`: {doc['n_scenarios']} scenarios ({doc['set']}"
                  + (f"; the same scenarios as `{other['benchmark']}` above" if same else "")
                  + ")" + (f", {folder}" if folder else "") + ". ")
    paired = all(r["paired"] for r in rows)
    rule = ("Rule (paired on the scenarios, exact McNemar test of the discordant ones at the 5 % level): it lowers "
            "the stall rate when significantly more scenarios stall with the base arm only than with the remedy only; "
            "it reaches P_T more often when significantly more scenarios are reached by the remedy only; its collision "
            "rate must not exceed the base arm's Wilson upper bound nor be significantly higher (paired). "
            if paired else
            "Rule: it lowers the stall rate when its Wilson interval lies entirely below the base arm's; its collision "
            "rate must not exceed the base arm's Wilson upper bound; it reaches P_T more often when its reached-rate "
            "interval lies entirely above the base arm's. ")
    lines = ["### Escaping local minima on the benchmark", "",
             source + "Each remedy arm is the arm it modifies plus its overrides, run on the same scenarios. " + rule
             + "Costs: paired medians (remedy - base) on the scenarios both reach.", "",
             "| remedy vs base | stalled | timeout | collision | reached | "
             + ("paired: reached by remedy only / base only (p) | stalled with base only / remedy only (p) | " if paired else "")
             + "path ratio cost | S_rest cost | verdict |",
             "|---|---|---|---|---|---|---|" + ("---|---|" if paired else "") + "---|"]
    po = {(c["a"], c["b"], c["outcome"]): c for c in rg.get("paired_outcomes", [])}

    def disc(r, o, first, second):
        c = po[(r["base"], r["remedy"], o)]
        return f"{num(c[first], 'd')} / {num(c[second], 'd')} ({num(c['mcnemar_p'], '.2g')})"
    for r in rows:
        cost = lambda m: (f"{num(neg(r['costs'][m]['median_diff']), '.3g')} "  # noqa: E731
                          f"{ci_text(neg(r['costs'][m]['ci'][1]), neg(r['costs'][m]['ci'][0]), '.3g')}, "
                          f"n = {num(r['costs'][m]['n'], 'd')}") \
            if m in r["costs"] and r["costs"][m]["n"] else "no pair"
        b, m = r["base_rates"], r["remedy_rates"]
        lines.append(f"| `{r['remedy']}` vs `{r['base']}` | {pct(m, 'stalled')} vs {pct(b, 'stalled')} | "
                     f"{pct(m, 'timeout')} vs {pct(b, 'timeout')} | "
                     f"{pct(m, 'collision')} vs {pct(b, 'collision')} | {pct(m, 'reached')} vs {pct(b, 'reached')} | "
                     + (f"{disc(r, 'reached', 'b_only', 'a_only')} | {disc(r, 'stalled', 'a_only', 'b_only')} | " if paired else "")
                     + f"{cost('path_ratio')} | {cost('S_rest')} | **{r['verdict']}** |")
    lines += remedy_cost_lines(rg)
    lines += failure_lines(rg)
    if note:
        lines += ["", note]
    return "\n".join(lines) + "\n"


def peers_section(doc: dict, folder: str | None = None, other: dict | None = None) -> str:
    """Markdown for a benchmark with peer methods (issue 20; ``benchmark=ci_peers``): every
    arm's outcome rates (Wilson 95 %), whether some arm reaches P_T in at least 95 % of the
    scenarios at every density level with no collision (the issue's target) or why none does
    (the failure classes), the paired reach outcomes (exact McNemar) and the reached-by-budget
    curve. Empty when the benchmark has no arm with a controller other than the paper's two."""
    arms = doc.get("arms", [])
    if not any(a["controller"] not in ("proposed", "baseline") for a in arms):
        return ""
    rg = ranged(doc)
    same = other is not None and doc.get("set_id") is not None and doc.get("set_id") == other.get("set_id")
    lines = ["### Peer methods on the benchmark", "",
             f"Benchmark `{doc['benchmark']}`: {doc['n_scenarios']} scenarios ({doc['set']}"
             + (f"; the same scenarios as `{other['benchmark']}` above" if same else "") + ")"
             + (f", {folder}" if folder else "") + ". Arms: "
             + "; ".join(f"`{a['name']}` = {a['construction']} model + {a['controller']}"
                         + (f" with {', '.join(a['overrides'])}" if a.get("overrides") else "") for a in arms)
             + ". Rates over all density levels, Wilson 95 % intervals:", "",
             "| arm | reached | collision | stalled | timeout | reached at the worst level |", "|---|---|---|---|---|---|"]
    pct = lambda r, s: f"{num(r[s]['rate'], '.1f', 100)} % {ci_text(r[s]['ci'][0], r[s]['ci'][1], '.1f', 100)}"  # noqa: E731
    by_arm: dict = {}
    for r in rg["rates"]:
        by_arm.setdefault(r["arm"], {})[r["level"]] = r
    target = []
    for a in arms:
        levels = by_arm.get(a["name"], {})
        r = levels.get("all")
        if r is None:
            continue
        per = [(lv, x) for lv, x in levels.items() if lv != "all"]
        worst_lv, worst = min(per, key=lambda t: getattr(t[1]["reached"]["rate"], "lo", t[1]["reached"]["rate"])) if per else ("all", r)
        lo = lambda x: getattr(x, "lo", x)  # noqa: E731
        hi = lambda x: getattr(x, "hi", x)  # noqa: E731
        if all(lo(x["reached"]["rate"]) >= 0.95 for _, x in per) and hi(r["collision"]["count"]) == 0:
            target.append(a["name"])
        lines.append(f"| {a['name']} | {pct(r, 'reached')} | {pct(r, 'collision')} | {pct(r, 'stalled')} | "
                     f"{pct(r, 'timeout')} | {num(worst['reached']['rate'], '.1f', 100)} % (level {worst_lv}) |")
    lines += ["", ("Arms that reach P_T in at least 95 % of the scenarios at every density level with no collision: "
                   + ", ".join(f"`{t}`" for t in target) + ".") if target else
              "No arm reaches P_T in at least 95 % of the scenarios at every density level with no collision; the "
              "classes below say why each falls short."]
    lines += paired_reach_lines(doc)
    lines += failure_lines(rg)
    lines += budget_lines(doc)
    note = sensitivity_note(doc)
    if note:
        lines += ["", note]
    return "\n".join(lines) + "\n"
