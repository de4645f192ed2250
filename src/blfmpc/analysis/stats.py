"""Statistics of the benchmark (issue 9): outcome rates with Wilson intervals and paired
comparisons of two arms on the same scenarios.

The input is a per-run table (pandas DataFrame) with at least the columns ``scenario``,
``arm``, ``level`` and ``status``, plus the metric columns compared. Everything here is a pure
function of that table (and a seed for the bootstrap), so the result does not depend on how the
runs were chunked or ordered: rows are sorted by (scenario, arm) first.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
import pandas as pd


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (scipy.stats.binomtest
    ``proportion_ci(method="wilson")``); (nan, nan) when n = 0."""
    from scipy.stats import binomtest

    if n == 0:
        return (math.nan, math.nan)
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def _sorted(df: pd.DataFrame) -> pd.DataFrame:
    return df.sort_values(["scenario", "arm"], kind="mergesort").reset_index(drop=True)


def rates(df: pd.DataFrame, statuses: Sequence[str], by: Sequence[str] = ("arm", "level"),
          confidence: float = 0.95) -> list[dict]:
    """Per group of ``by`` (default arm x density level, plus every arm over all levels with
    level ``"all"``): n and, for each status, its count, rate and Wilson interval."""
    df = _sorted(df)
    out = []
    groups = [(keys if isinstance(keys, tuple) else (keys,), g) for keys, g in df.groupby(list(by), sort=True)]
    if "level" in by:
        others = [b for b in by if b != "level"]
        for keys, g in df.groupby(others, sort=True):
            keys = keys if isinstance(keys, tuple) else (keys,)
            d = dict(zip(others, keys))
            groups.append((tuple(d.get(b, "all") for b in by), g))
    for keys, g in groups:
        n = len(g)
        row: dict = dict(zip(by, keys))
        row["n"] = n
        counts = g["status"].value_counts()
        for s in statuses:
            k = int(counts.get(s, 0))
            lo, hi = wilson_interval(k, n, confidence)
            row[s] = {"count": k, "rate": k / n if n else math.nan, "ci": [lo, hi]}
        out.append(row)
    return sorted(out, key=lambda r: tuple(_level_key(r[b]) if b == "level" else (0, 0.0, str(r[b])) for b in by))


def _level_key(v) -> tuple:
    """Numeric levels in numeric order ("2" before "10"), then other labels, "all" last."""
    if v == "all":
        return (2, 0.0, "")
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


def _wins(d: np.ndarray, better: str) -> tuple[float, float, float]:
    """Shares of pairs where the first arm is better, the second is, and ties."""
    if better not in ("lower", "higher"):
        raise ValueError(f"better = {better!r}: must be lower or higher")
    a_better = (d < 0) if better == "lower" else (d > 0)
    b_better = (d > 0) if better == "lower" else (d < 0)
    n = len(d)
    return (float(a_better.sum() / n), float(b_better.sum() / n), float((d == 0).sum() / n))


def paired(df: pd.DataFrame, arm_a: str, arm_b: str, metric: str, better: str, *, seed: int,
           n_resamples: int = 2000, confidence: float = 0.95) -> dict:
    """Paired comparison of ``metric`` between two arms on the scenarios where both have a
    finite value: differences d = a - b; median of d with a bootstrap interval
    (scipy.stats.bootstrap, percentile method, seeded; the percentile method because BCa fails
    on the many tied differences a median has); Wilcoxon signed-rank p (scipy.stats.wilcoxon,
    zero differences dropped -- ``zero_method="wilcox"``; 1.0 when every difference is 0); the
    share of scenarios each arm wins (``better``: lower or higher is better) and ties."""
    from scipy.stats import bootstrap, wilcoxon

    df = _sorted(df)
    a = df[df["arm"] == arm_a].set_index("scenario")[metric]
    b = df[df["arm"] == arm_b].set_index("scenario")[metric]
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1, join="inner").astype(float).dropna()
    both = both[np.isfinite(both["a"]) & np.isfinite(both["b"])].sort_index()
    d = (both["a"] - both["b"]).to_numpy()
    out: dict = {"a": arm_a, "b": arm_b, "metric": metric, "better": better, "n": int(len(d))}
    if len(d) == 0:
        out.update(median_diff=None, ci=[None, None], wilcoxon_p=None, a_wins=None, b_wins=None, ties=None)
        return out
    med = float(np.median(d))
    if len(d) >= 2 and np.ptp(d) > 0:
        res = bootstrap((d,), np.median, confidence_level=confidence, n_resamples=n_resamples,
                        method="percentile", rng=np.random.default_rng(seed), vectorized=True, axis=-1)
        ci = [float(res.confidence_interval.low), float(res.confidence_interval.high)]
    else:
        ci = [med, med]
    nz = d[d != 0]
    p = float(wilcoxon(nz, zero_method="wilcox").pvalue) if len(nz) else 1.0
    aw, bw, ties = _wins(d, better)
    out.update(median_diff=med, ci=ci, wilcoxon_p=p, a_wins=aw, b_wins=bw, ties=ties)
    return out


def factor_pairs(arms: Sequence[Mapping]) -> list[tuple[str, str, str]]:
    """The paired comparisons of a factorial set of arms: every two arms that differ in exactly
    one of (construction, controller, overrides), as (arm_a, arm_b, factor); arm_a is the earlier
    one in the list (so list the ellipse before the circle, MPC before tanh, the paper's method
    before a variant of it). An arm's overrides (e.g. ``field.escape=vortex``) are a factor of
    their own, so a remedy arm is paired with the arm it modifies and with nothing else; an
    override of the arm's own controller section (``modulation.rho=2`` on a ``modulation`` arm:
    its gains) belongs to its controller level instead."""
    def own(arm: Mapping, o: str) -> bool:   # a change of the arm's own controller section: part of its method
        return o.startswith(f"{arm['controller']}.")

    def level(arm: Mapping, f: str):
        if f == "overrides":
            return tuple(sorted(o for o in arm.get("overrides") or () if not own(arm, o)))
        if f == "controller":
            return (arm["controller"], tuple(sorted(o for o in arm.get("overrides") or () if own(arm, o))))
        return arm[f]

    out = []
    for i, a in enumerate(arms):
        for b in arms[i + 1:]:
            diff = [f for f in ("construction", "controller", "overrides") if level(a, f) != level(b, f)]
            if len(diff) == 1:
                out.append((a["name"], b["name"], diff[0]))
    return out


def comparisons(df: pd.DataFrame, arms: Sequence[Mapping], metrics: Mapping[str, str], *, seed: int,
                n_resamples: int = 2000) -> list[dict]:
    """`paired` for every factor pair of ``arms`` and every ``metric -> better``; the
    bootstrap of comparison j uses seed (seed, j) so each is reproducible on its own."""
    out = []
    j = 0
    for a, b, factor in factor_pairs(arms):
        for metric, better in metrics.items():
            ss = int(np.random.SeedSequence([seed, j]).generate_state(1)[0])
            r = paired(df, a, b, metric, better, seed=ss, n_resamples=n_resamples)
            r["factor"] = factor
            out.append(r)
            j += 1
    return out


def mcnemar_exact(a_only: int, b_only: int) -> float:
    """Exact McNemar test of paired binary outcomes (e.g. reached or not, per scenario, for two
    arms): two-sided p of the binomial test of the discordant pairs, ``a_only`` scenarios where
    only arm a succeeded among n = a_only + b_only, against p = 1/2 (scipy.stats.binomtest;
    concordant pairs carry no information). 1.0 when there is no discordant pair. Example:
    22 against 0 gives p = 2 * 0.5**22."""
    from scipy.stats import binomtest

    counts = []
    for name, k in (("a_only", a_only), ("b_only", b_only)):
        if isinstance(k, bool) or not float(k).is_integer() or k < 0:
            raise ValueError(f"{name} = {k!r}: must be a count (an integer >= 0)")
        counts.append(int(k))
    n = counts[0] + counts[1]
    if n == 0:
        return 1.0
    return float(binomtest(counts[0], n, 0.5, alternative="two-sided").pvalue)


def paired_outcome(df: pd.DataFrame, arm_a: str, arm_b: str, outcome: str) -> dict:
    """Paired binary outcome (status == ``outcome``) of two arms on the scenarios both ran: the
    2 x 2 table (``both``, ``a_only``, ``b_only``, ``neither``) and the exact McNemar p of its
    discordant pairs (`mcnemar_exact`)."""
    df = _sorted(df)
    a = df[df["arm"] == arm_a].set_index("scenario")["status"] == outcome
    b = df[df["arm"] == arm_b].set_index("scenario")["status"] == outcome
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1, join="inner").sort_index()
    ka, kb = both["a"].to_numpy(bool), both["b"].to_numpy(bool)
    a_only, b_only = int(np.sum(ka & ~kb)), int(np.sum(~ka & kb))
    return {"a": arm_a, "b": arm_b, "outcome": outcome, "n": int(len(both)), "both": int(np.sum(ka & kb)),
            "a_only": a_only, "b_only": b_only, "neither": int(np.sum(~ka & ~kb)), "mcnemar_p": mcnemar_exact(a_only, b_only)}


def paired_outcomes(df: pd.DataFrame, arms: Sequence[Mapping], outcomes: Sequence[str] = ("reached", "stalled", "collision")) -> list[dict]:
    """`paired_outcome` for every factor pair of ``arms`` (`factor_pairs`) and every
    outcome, each with its ``factor``."""
    out = []
    for a, b, factor in factor_pairs(arms):
        for o in outcomes:
            out.append({**paired_outcome(df, a, b, o), "factor": factor})
    return out


def remedy_cost(df: pd.DataFrame, base: str, remedy: str) -> dict:
    """Where a remedy arm acts (issue 20, item 5). On the scenarios both arms reach, the remedy
    acts only where its run differs from the base's: ``acted_where_both`` counts those (path
    ratio different by more than 1e-9; 0 means the paired costs there are 0 by construction).
    Its own cost is where it changes the outcome: on the scenarios it reaches and the base does
    not (``rescued``), the median path ratio (path / L*) and S_rest of the remedy's runs, beside
    the base arm's medians over the scenarios the base reaches."""
    df = _sorted(df)
    a = df[df["arm"] == base].set_index("scenario")
    b = df[df["arm"] == remedy].set_index("scenario")
    j = a.add_suffix("_a").join(b.add_suffix("_b"), how="inner")
    ra, rb = j["status_a"] == "reached", j["status_b"] == "reached"
    both = j[ra & rb]
    pa, pb = both["path_ratio_a"].astype(float), both["path_ratio_b"].astype(float)
    acted = int(((pa - pb).abs() > 1e-9).sum() + (pa.isna() != pb.isna()).sum())
    resc = j[rb & ~ra]

    def med(s):
        s = s.astype(float)
        s = s[np.isfinite(s)]
        return float(np.median(s)) if len(s) else None
    return {"base": base, "remedy": remedy, "both_reached": int(len(both)), "acted_where_both": acted,
            "rescued": int(len(resc)), "rescued_path_ratio": med(resc["path_ratio_b"]),
            "rescued_S_rest": med(resc["S_rest_b"]), "base_path_ratio": med(j.loc[ra, "path_ratio_a"]),
            "base_S_rest": med(j.loc[ra, "S_rest_a"])}


BUDGET_GRID = (0.5, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0)
"""Budgets of the reached-by-budget curve, in units of the scenario's L* / v_ref."""


def reached_by_budget(df: pd.DataFrame, arms: Sequence[str], v_ref: float, grid: Sequence[float] = BUDGET_GRID) -> list[dict]:
    """Per arm, the share of its runs that reached P_T within x L* / v_ref for each x of
    ``grid`` (issue 20: a slow arm's curve keeps rising, a stuck arm's flattens). Columns used:
    arm, status, time_to_goal, L_star and t_max (the run's budget; a scenario without L* is
    left out). ``valid_to``: the largest x every run of the arm had the time for (min of
    t_max / (L* / v_ref)); beyond it the curve is a lower bound (runs were cut off)."""
    out = []
    for arm in arms:
        g = df[(df["arm"] == arm) & df["L_star"].notna()]
        ref = g["L_star"].astype(float).to_numpy() / float(v_ref)
        t = np.where(g["status"].to_numpy() == "reached", g["time_to_goal"].astype(float).to_numpy(), np.inf)
        t = np.where(np.isnan(t), np.inf, t)
        share = [float(np.mean(t <= x * ref)) if len(g) else None for x in grid]
        valid = float(np.min(g["t_max"].astype(float).to_numpy() / ref)) if len(g) else None
        out.append({"arm": arm, "n": int(len(g)), "x": list(grid), "share": share, "valid_to": valid})
    return out
