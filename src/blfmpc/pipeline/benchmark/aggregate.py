"""The benchmark's aggregate step (issue 9): from the runs of every chunk
(`blfmpc.pipeline.benchmark.store.read_results`), the aggregates document (rates per arm
and level with Wilson intervals, paired comparisons with a seeded bootstrap; deterministic: no
wall times), its Markdown summary and the compact rows per arm for ``dvc metrics show``."""

from __future__ import annotations

import hashlib
import math
import re
from collections import Counter
from pathlib import Path

from blfmpc.pipeline.benchmark.plan import Plan
from blfmpc.pipeline.benchmark.store import ran_scenarios


def set_digest(scenarios) -> str:
    """The scenarios (id, start, target, obstacles of each, in order; an iterable, hashed as it
    streams) as a short SHA-256: two benchmarks with the same digest ran the same set."""
    from blfmpc.pipeline.io import dumps_json

    h = hashlib.sha256()
    for s in scenarios:
        h.update(dumps_json({k: s.get(k) for k in ("id", "start", "target", "obstacles")}).encode())
    return h.hexdigest()[:12]


def aggregate(plan: Plan, df) -> dict:
    """The aggregates document (deterministic: no wall times)."""
    from blfmpc.pipeline.bench_run import STATUSES, construction_notes
    from blfmpc.analysis.stats import comparisons, factor_pairs, paired_outcomes, rates, remedy_cost

    from blfmpc.analysis.failures import failure_table

    spec = plan.spec
    d0: dict = {}

    def note_d0(scenarios):   # the start's distance to P_T per scenario, as the digest streams the set
        for sc in scenarios:
            d0[sc["id"]] = math.hypot(float(sc["start"][0]) - float(sc["target"][0]),
                                      float(sc["start"][1]) - float(sc["target"][1]))
            yield sc
    digest = set_digest(note_d0(ran_scenarios(plan)))
    levels = sorted(df["level"].unique(), key=lambda v: (not _is_num(v), float(v) if _is_num(v) else 0.0, v))
    doc = {
        "benchmark": spec.name,
        "set_id": digest,
        "results_id": plan.results_id,
        "set": plan.set_note if plan.gen is None else f"generated, seed {spec.seed}",
        "n_scenarios": int(df["scenario"].nunique()),
        "n_runs": int(len(df)),
        "levels": levels,
        "scenarios_with_path": int(df.drop_duplicates("scenario")["path_exists"].sum()),
        "arms": spec.arms,
        "constructions": construction_notes({a["construction"] for a in spec.arms}),
        "statuses": list(STATUSES),
        "rates": rates(df, STATUSES),
        "comparisons": comparisons(df, spec.arms, spec.compare, seed=spec.seed, n_resamples=spec.bootstrap_resamples),
        "steps_total": int(df["steps"].sum()),
        "paired_outcomes": paired_outcomes(df, spec.arms),   # exact McNemar per factor pair (issue 20)
        "failures": failure_table(df, d0, [a["name"] for a in spec.arms]),   # why a run did not reach P_T (issue 20)
    }
    from blfmpc.analysis.stats import reached_by_budget

    v_ref = (spec.time_budget or {}).get("v_ref") or float(plan.cfg["speed"]["v_max"])
    runs = df if "t_max" in df.columns else df.assign(t_max=float(plan.cfg["sim"]["t_max"]))
    doc["reached_by_budget"] = {"v_ref": v_ref, "arms": reached_by_budget(runs, [a["name"] for a in spec.arms], v_ref)}
    if spec.time_budget is not None:
        doc["time_budget"] = dict(spec.time_budget)
    costs = [remedy_cost(df, a, b) for a, b, f in factor_pairs(spec.arms) if f == "overrides"]
    if costs:   # where a remedy arm acts (issue 20, item 5)
        doc["remedy_costs"] = costs
    if plan.gen is not None:
        g = plan.gen
        doc["rejection"] = (f"start and target at least {g.safety_margin:g} m from every physical shape, outside its "
                            f"smallest enclosing circle and outside every arm's model with d_e > R_o (1 + {g.model_margin:g})"
                            + (f", and so too for the models of {', '.join(spec.admissible_for)}" if spec.admissible_for else ""))
        doc["generator"] = {"field_m": list(g.field), "level_kind": g.level_kind, "levels": list(g.levels),
                            "heading": g.heading, "min_gap_m": g.min_gap, "model_margin": g.model_margin}
    else:
        doc["rejection"] = ("a given set: a start or target inside some arm's model safety set d_e <= R_o is an error"
                            + (f" (and inside a model of {', '.join(spec.admissible_for)})" if spec.admissible_for else ""))
    return doc


def _is_num(v) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def _pct(x):
    from blfmpc.analysis.benchmark_claims import num

    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else num(x, ".1f", 100)


def _end(x, end: str):
    """An interval end that may be Ranged at its ``lo`` or ``hi`` end (the widest interval)."""
    return getattr(x, end) if hasattr(x, end) else x


def summary_md(doc: dict) -> str:
    """A compact Markdown summary of the aggregates; with a stability block, every statistic
    whose stored range prints differently at its two ends as [min, max], and a sentence on the
    probe (`blfmpc.analysis.benchmark_claims.sensitivity_note`)."""
    from blfmpc.analysis.benchmark_claims import (budget_lines, ci_text, failure_lines, num, paired_reach_lines, ranged,
                                                  sensitivity_note)

    note = sensitivity_note(doc)
    raw, doc = doc, ranged(doc)
    lines = [f"# Benchmark `{doc['benchmark']}` ({doc['set']}, results id {doc['results_id']})", "",
             f"{doc['n_scenarios']} scenarios ({doc['scenarios_with_path']} with a collision-free path), "
             f"{doc['n_runs']} runs. Constructions: " + "; ".join(f"{k}: {v}" for k, v in doc["constructions"].items()) + ".", "",
             "| arm | n | " + " | ".join(f"{s} % [95 % CI]" for s in doc["statuses"]) + " |",
             "|---|---|" + "---|" * len(doc["statuses"])]
    for r in doc["rates"]:
        if r["level"] != "all":
            continue
        cells = [f"{_pct(r[s]['rate'])} [{_pct(_end(r[s]['ci'][0], 'lo'))}, {_pct(_end(r[s]['ci'][1], 'hi'))}]"
                 for s in doc["statuses"]]
        lines.append(f"| {r['arm']} | {r['n']} | " + " | ".join(cells) + " |")
    lines += ["", "| a vs b | metric | n | median(a - b) [95 % CI] | Wilcoxon p | a wins | b wins |", "|---|---|---|---|---|---|---|"]
    for c in doc["comparisons"]:
        if c["n"] == 0:
            lines.append(f"| {c['a']} vs {c['b']} | {c['metric']} | 0 | - | - | - | - |")
            continue
        lines.append(f"| {c['a']} vs {c['b']} | {c['metric']} ({c['better']} better) | {num(c['n'], 'd')} | "
                     f"{num(c['median_diff'], '.4g')} {ci_text(c['ci'][0], c['ci'][1], '.4g')} | "
                     f"{num(c['wilcoxon_p'], '.3g')} | {_pct(c['a_wins'])} % | {_pct(c['b_wins'])} % |")
    lines += paired_reach_lines(raw)
    lines += failure_lines(doc)
    lines += budget_lines(raw)
    if note:
        lines += ["", note]
    return "\n".join(lines) + "\n"


def _median(values):
    import statistics

    vals = [float(v) for v in values if v is not None and v == v]
    return statistics.median(vals) if vals else None


def _slug(name: str) -> str:   # as experiments.summary names a row's file
    return re.sub(r"[^A-Za-z0-9_.=-]+", "-", str(name)).strip("-") or "_"


def benchmark_rows(runs) -> dict[str, dict]:
    """``<arm>`` -> its row, for ``results/benchmark/summary/`` (``runs``: the benchmark's
    per-run DataFrame, columns of ``blfmpc.pipeline.bench_run.METRIC_KEYS`` and ``arm``): the
    seven columns of the tables' rows (experiments/summary.py), the statuses counted over the
    arm's runs, the median of the others (time to goal and path over the reached runs), the
    fallbacks summed."""
    rows = {}
    for arm, g in runs.groupby("arm", sort=True):
        n = len(g)
        ok = g[g["status"] == "reached"]
        status = ", ".join(f"{k} {v}/{n}" for k, v in sorted(Counter(g["status"]).items()))
        nz = lambda v: None if v is None else round(v, 6)  # noqa: E731
        rows[_slug(arm)] = {"status": status, "t_goal_s": nz(_median(ok["time_to_goal"])),
                            "path_m": nz(_median(ok["path_length"])), "clear_m": nz(_median(g["clearance_world_m"])),
                            "max_omega": nz(_median(g["max_abs_omega"])), "S_rest": nz(_median(g["S_rest"])),
                            "fallbacks": int(g["mpc_fallbacks"].sum())}
    return rows


def write_rows(folder: Path, df) -> None:
    """One compact row per arm (`benchmark_rows`) for ``dvc metrics show``; rows of arms
    that are gone are removed."""
    from blfmpc.pipeline.io import atomic_write_json

    rows = benchmark_rows(df)
    folder.mkdir(parents=True, exist_ok=True)
    for name, row in rows.items():
        atomic_write_json(folder / f"{name}.json", row)
    for p in folder.glob("*.json"):
        if p.stem not in rows:
            p.unlink()


# ----------------------------------------------------------------------------------------
# the rounding-level probe of the benchmark (issue 18)
# ----------------------------------------------------------------------------------------
def _span(values) -> list:
    """[min, max] of the values that are numbers (None when none is)."""
    vals = [float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool) and v == v]
    if not vals:
        return None
    lo, hi = min(vals), max(vals)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values if v is not None):
        return [int(lo), int(hi)]
    return [lo, hi]


def stability_of(doc: dict, df, draws: list) -> dict:
    """The ``stability`` block of the aggregates ``doc`` (runs ``df``) from the aggregates and
    runs of its perturbed reruns ``draws`` (a list of (doc_k, df_k), each aggregated by
    `aggregate` from the same scenarios with start and target moved by a few ulps,
    `blfmpc.pipeline.benchmark.runner.perturbed_scenario`):

    * ``rates``: per arm and level, each status's ``count``, ``rate`` and Wilson ``ci`` ends as
      [min, max] over the nominal run and the draws, and ``flips``: the runs (scenarios of the
      arm at the level) whose status is that status in some but not all of them;
    * ``flips``: per arm, the scenarios whose status is not the same in all of them;
    * ``comparisons``: per paired comparison, ``n``, ``median_diff``, the ``ci`` ends,
      ``wilcoxon_p`` and the win shares as [min, max];
    * ``steps_total`` [min, max] and ``verdicts``: every verdict of
      `blfmpc.analysis.benchmark_claims` (claims, their comparisons' classes, remedies)
      reached by the nominal run or a draw.

    The ranges are what a report prints (`blfmpc.analysis.benchmark_claims.ranged`) and
    what ``experiments.check_outputs`` compares within."""
    docs = [doc] + [d for d, _ in draws]
    frames = [df] + [f for _, f in draws]
    st_of = [f.set_index(["arm", "scenario"])["status"] for f in frames]
    status = st_of[0].to_frame("s0")
    for i, s in enumerate(st_of[1:], 1):
        status[f"s{i}"] = s.reindex(status.index)
    cols = list(status.columns)
    varies = status[cols].nunique(axis=1, dropna=False) > 1
    level = df.set_index(["arm", "scenario"])["level"].reindex(status.index)
    out = doc_ranges(docs)
    for r in out["rates"]:
        sel = varies & (status.index.get_level_values("arm") == r["arm"])
        if r["level"] != "all":
            sel &= level == r["level"]
        sub = status[sel]
        for s in doc["statuses"]:
            has = (sub[cols] == s)
            r[s]["flips"] = int((has.any(axis=1) & ~has.all(axis=1)).sum())
    out["flips"] = {str(a): int(v) for a, v in varies.groupby(level=0).sum().items()}
    return out


def doc_ranges(docs: list) -> dict:
    """The ranges part of `stability_of` from the aggregates of the nominal run (first)
    and of each draw: the same entries (rates per arm and level, comparisons), each statistic
    as [min, max], and every verdict reached; no status flips (those need the runs)."""
    from blfmpc.analysis.benchmark_claims import reached_verdicts
    from blfmpc.analysis.stability import PERTURBATION

    doc = docs[0]
    rates = []
    for j, r in enumerate(doc["rates"]):
        rows = [d["rates"][j] for d in docs]
        if any((x["arm"], x["level"]) != (r["arm"], r["level"]) for x in rows):
            raise ValueError(f"draws disagree on the rate rows at {j}: {r['arm']}, {r['level']}")
        out = {"arm": r["arm"], "level": r["level"], "n": _span([x["n"] for x in rows])}
        for s in doc["statuses"]:
            out[s] = {"count": _span([x[s]["count"] for x in rows]), "rate": _span([x[s]["rate"] for x in rows]),
                      "ci": [_span([x[s]["ci"][0] for x in rows]), _span([x[s]["ci"][1] for x in rows])]}
        rates.append(out)
    comps = []
    for j, c in enumerate(doc["comparisons"]):
        cs = [d["comparisons"][j] for d in docs]
        comps.append({"factor": c.get("factor"), "a": c["a"], "b": c["b"], "metric": c["metric"],
                      "n": _span([x["n"] for x in cs]), "median_diff": _span([x["median_diff"] for x in cs]),
                      "ci": [_span([(x["ci"] or [None, None])[0] for x in cs]), _span([(x["ci"] or [None, None])[1] for x in cs])],
                      "wilcoxon_p": _span([x["wilcoxon_p"] for x in cs]),
                      **{w: _span([x.get(w) for x in cs]) for w in ("a_wins", "b_wins", "ties")}})
    po = []
    for j, c in enumerate(doc.get("paired_outcomes", [])):
        cs = [d["paired_outcomes"][j] for d in docs]
        po.append({"factor": c.get("factor"), "a": c["a"], "b": c["b"], "outcome": c["outcome"],
                   **{k: _span([x[k] for x in cs]) for k in ("n", "both", "a_only", "b_only", "neither", "mcnemar_p")}})
    fails = []
    for j, f in enumerate(doc.get("failures", [])):
        fs = [d["failures"][j] for d in docs]
        fails.append({"arm": f["arm"], "n": _span([x["n"] for x in fs]), "failed": _span([x["failed"] for x in fs]),
                      "classes": {c: _span([x["classes"][c] for x in fs]) for c in f["classes"]}})
    rb = []
    for j, c in enumerate((doc.get("reached_by_budget") or {}).get("arms", [])):
        cs = [d["reached_by_budget"]["arms"][j] for d in docs]
        rb.append({"arm": c["arm"], "share": [_span([x["share"][i] for x in cs]) for i in range(len(c["share"]))]})
    rc = []
    for j, c in enumerate(doc.get("remedy_costs", [])):
        cs = [d["remedy_costs"][j] for d in docs]
        rc.append({"base": c["base"], "remedy": c["remedy"],
                   **{k: _span([x[k] for x in cs]) for k in c if k not in ("base", "remedy")}})
    return {"perturbation": PERTURBATION.replace("experiment/run", "benchmark/scenario id") +
            "; one draw per scenario and rerun of every arm, each aggregated alone",
            "draws": len(docs) - 1, "rates": rates, "flips": {}, "comparisons": comps,
            "steps_total": _span([d["steps_total"] for d in docs]), "verdicts": reached_verdicts(docs),
            **({"paired_outcomes": po} if po else {}), **({"failures": fails} if fails else {}),
            **({"remedy_costs": rc} if rc else {}), **({"reached_by_budget": rb} if rb else {})}
