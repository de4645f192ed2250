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
    from blfmpc.analysis.stats import comparisons, rates

    spec = plan.spec
    levels = sorted(df["level"].unique(), key=lambda v: (not _is_num(v), float(v) if _is_num(v) else 0.0, v))
    doc = {
        "benchmark": spec.name,
        "set_id": set_digest(ran_scenarios(plan)),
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
    }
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
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"


def summary_md(doc: dict) -> str:
    """A compact Markdown summary of the aggregates."""
    lines = [f"# Benchmark `{doc['benchmark']}` ({doc['set']}, results id {doc['results_id']})", "",
             f"{doc['n_scenarios']} scenarios ({doc['scenarios_with_path']} with a collision-free path), "
             f"{doc['n_runs']} runs. Constructions: " + "; ".join(f"{k}: {v}" for k, v in doc["constructions"].items()) + ".", "",
             "| arm | n | " + " | ".join(f"{s} % [95 % CI]" for s in doc["statuses"]) + " |",
             "|---|---|" + "---|" * len(doc["statuses"])]
    for r in doc["rates"]:
        if r["level"] != "all":
            continue
        cells = [f"{_pct(r[s]['rate'])} [{_pct(r[s]['ci'][0])}, {_pct(r[s]['ci'][1])}]" for s in doc["statuses"]]
        lines.append(f"| {r['arm']} | {r['n']} | " + " | ".join(cells) + " |")
    lines += ["", "| a vs b | metric | n | median(a - b) [95 % CI] | Wilcoxon p | a wins | b wins |", "|---|---|---|---|---|---|---|"]
    for c in doc["comparisons"]:
        if c["n"] == 0:
            lines.append(f"| {c['a']} vs {c['b']} | {c['metric']} | 0 | - | - | - | - |")
            continue
        lines.append(f"| {c['a']} vs {c['b']} | {c['metric']} ({c['better']} better) | {c['n']} | "
                     f"{c['median_diff']:.4g} [{c['ci'][0]:.4g}, {c['ci'][1]:.4g}] | {c['wilcoxon_p']:.3g} | "
                     f"{_pct(c['a_wins'])} % | {_pct(c['b_wins'])} % |")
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
