"""Did a rerun move any committed number beyond what is stable? ``python -m experiments.check_outputs [REV]``.

Compares the working tree's committed outputs with those at ``REV`` (default HEAD, read with
``git show``), file by file among those ``git status`` reports as changed (issue 18):

* ``results/*/metrics.json``: every number within its stored spread (blfmpc.analysis.stability.compare_docs:
  max(rel 1e-6, abs 1e-9, 4 x the spread of the baseline's stability block), statuses exactly);
* ``results/benchmark*/aggregates.json``: :func:`compare_aggregates` (rates, counts, statuses
  and verdicts exactly; medians, bootstrap intervals and p-values at the level that is stable:
  within the baseline's stored ranges when it has a stability block, benchmark.stability_draws);
* ``REPLICATION.md`` and ``README.md`` must not change at all;
* every other changed file (figures, manifests, summary rows, thinned trajectories) is derived
  from a table's runs: accepted when that table's metrics file is within spread, else reported.

Prints one line per changed file (``ok`` / ``MOVED``) and exits 0 when every change is within
spread, 1 otherwise, 2 on bad input (not a git checkout, unknown revision).
``python -m experiments.check_outputs --sensitive [N]`` lists the N (5) most rounding-sensitive runs.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from experiments.run import ROOT

# The stable level of the benchmark's statistics: a rounding-level change of one chaotic run
# moves a paired median by one run's difference, a bootstrap end by as much, a p-value in its
# 2nd-3rd digit and a win fraction by a pair or two; rates and counts are what a status decides.
MEDIAN_CI_FRACTION = 0.25   # median and CI ends within this fraction of the baseline CI's width
P_LOG10 = 0.05              # |log10 p_new - log10 p_old| (p 7.888e-05 -> 7.940e-05 is 0.003)
ALPHA = 0.05                # and on the same side of the 5 % level
WIN_PAIRS = 2               # a_wins / b_wins / ties within 2 pairs of n
STEPS_REL = 1e-3            # steps_total: the summed durations of 800 runs
NOT_COMPARED = ("results_id",)   # a digest of the chunk files' bytes: changes with any last bit


def _close(a, b, tol) -> bool:
    return isinstance(a, (int, float)) and isinstance(b, (int, float)) and abs(a - b) <= tol


def compare_aggregates(new: dict, old: dict) -> list[str]:
    """Differences between two benchmark aggregates documents beyond the stable level, one line
    each. When the baseline ``old`` has a stability block (benchmark.stability_draws > 0):
    :func:`compare_within_stored`. Without one, the module constants: rates, counts, n,
    statuses, arms, levels and every verdict of experiments.benchmark_report exactly (the Wilson
    intervals, functions of the counts, to 1e-9)."""
    if old.get("stability"):
        return compare_within_stored(new, old)
    return _compare_fixed(new, old)


# With a stored stability block: each median, bootstrap end and win share within
# max(floor, SPREAD_FACTOR x its stored range's width) of the baseline; p in log10 the same way.
# The floors cover what a rerun moves when no draw moved it (the stored range is a point):
STORED_FLOOR_CI = 0.05      # medians and CI ends: 5 % of the baseline CI's width
STORED_FLOOR_P_LOG10 = 0.01  # p-values: 0.01 in log10 (2.3 %)
SPREAD_FACTOR = 4.0         # as blfmpc.analysis.stability.SPREAD_FACTOR for the tables


def _in_range(v, rng, slack: float) -> bool:
    return isinstance(v, (int, float)) and rng is not None and rng[0] - slack <= v <= rng[1] + slack


def compare_within_stored(new: dict, old: dict) -> list[str]:
    """Differences beyond the baseline's stored ranges (its ``stability`` block): rates, counts,
    n and Wilson ends exactly where the stored range is one value, within it where the draws
    moved it (a status that flips under an ulp); every verdict (the stable 'X or Y' texts of
    blfmpc.analysis.benchmark_claims) exactly; medians, CI ends and win shares within
    max(STORED_FLOOR_CI x the baseline CI's width, SPREAD_FACTOR x the stored range's width) of
    the baseline; p within max(STORED_FLOOR_P_LOG10, SPREAD_FACTOR x the range's width) in log10
    and on the same side of ALPHA unless the stored range straddles it. The stability blocks
    themselves are not compared (a spread is machine-dependent)."""
    st = old["stability"]
    ranged_parts = ("stability", "failures", "paired_outcomes")
    out = _compare_fixed({k: v for k, v in new.items() if k not in ranged_parts},
                         {k: v for k, v in old.items() if k not in ranged_parts}, counts=False, stats=False, verdicts=False)
    # counts of the failure classes and of the paired outcomes (p is a function of them): within the stored ranges
    for part, key, fields in (("failures", lambda f: f["arm"], None),
                              ("paired_outcomes", lambda c: (c.get("factor"), c["a"], c["b"], c["outcome"]),
                               ("n", "both", "a_only", "b_only", "neither"))):
        if part not in old:
            continue
        stored = {key(x): x for x in st.get(part, [])}
        got = {key(x): x for x in new.get(part, [])}
        if set(got) != {key(x) for x in old[part]}:
            out.append(f"{part}: entries {sorted(map(str, set(got) ^ {key(x) for x in old[part]}))} in one only")
        for x in old[part]:
            k, y, sx = key(x), got.get(key(x)), stored.get(key(x), {})
            if y is None:
                continue
            pairs = ([(c, y["classes"].get(c), v, (sx.get("classes") or {}).get(c)) for c, v in x["classes"].items()]
                     + [("failed", y.get("failed"), x["failed"], sx.get("failed"))]) if fields is None else [
                (f, y.get(f), x[f], sx.get(f)) for f in fields]
            for name, a, b, rng in pairs:
                if not _in_range(a, rng or [b, b], 0):
                    out.append(f"{part} {k} {name}: {a} vs {b} (stored {rng})")
    srates = {(r["arm"], r["level"]): r for r in st.get("rates", [])}
    rn = {(r["arm"], r["level"]): r for r in new.get("rates", [])}
    for r in old.get("rates", []):
        k = (r["arm"], r["level"])
        w, s = rn.get(k), srates.get(k, {})
        if w is None:
            continue
        if not _in_range(w["n"], s.get("n") or [r["n"], r["n"]], 0):
            out.append(f"rates {k} n: {w['n']} vs {r['n']} (stored {s.get('n')})")
        for status, v in r.items():
            if not isinstance(v, dict):
                continue
            x, sr = w.get(status) or {}, s.get(status) or {}
            rng = sr.get("count") or [v["count"], v["count"]]
            ok = _in_range(x.get("count"), rng, 0) and all(
                _in_range(a, (sr.get("ci") or [None, None])[i] or [b, b], 1e-9) for i, (a, b) in enumerate(zip(x.get("ci", []), v["ci"])))
            if not ok:
                out.append(f"rates {k} {status}: count {x.get('count')} vs {v['count']} (stored {rng})")
    scomps = {(c.get("factor"), c["a"], c["b"], c["metric"]): c for c in st.get("comparisons", [])}
    cn = {(c.get("factor"), c["a"], c["b"], c["metric"]): c for c in new.get("comparisons", [])}
    for b in old.get("comparisons", []):
        k = (b.get("factor"), b["a"], b["b"], b["metric"])
        a, s = cn.get(k), scomps.get(k, {})
        if a is None:
            continue
        if not _in_range(a["n"], s.get("n") or [b["n"], b["n"]], 0):
            out.append(f"comparison {k}: n {a['n']} vs {b['n']} (stored {s.get('n')})")
            continue
        if b.get("median_diff") is None:
            if a.get("median_diff") is not None and not s.get("median_diff"):
                out.append(f"comparison {k}: median {a.get('median_diff')} vs None")
            continue
        width = (b["ci"][1] - b["ci"][0]) if b.get("ci") and None not in b["ci"] else 0.0
        floor = max(STORED_FLOOR_CI * width, 1e-6 * abs(b["median_diff"]), 1e-9)

        def tol(rng):
            return max(floor, SPREAD_FACTOR * ((rng[1] - rng[0]) if rng else 0.0))
        pairs = [("median", a.get("median_diff"), b["median_diff"], s.get("median_diff"))]
        pairs += [(f"ci[{i}]", (a.get("ci") or [None, None])[i], b["ci"][i], (s.get("ci") or [None, None])[i]) for i in (0, 1)]
        for name, x, y, rng in pairs:
            if not _close(x, y, tol(rng)):
                out.append(f"comparison {k}: {name} {x} vs {y} (tolerance {tol(rng):.3g}, stored {rng})")
        for w in ("a_wins", "b_wins", "ties"):
            rng = s.get(w)
            t = max(1.0 / max(b["n"], 1) + 1e-12, SPREAD_FACTOR * ((rng[1] - rng[0]) if rng else 0.0))
            if b.get(w) is not None and not _close(a.get(w), b[w], t):
                out.append(f"comparison {k}: {w} {a.get(w)} vs {b[w]} (tolerance {t:.3g})")
        p, q, rng = a.get("wilcoxon_p"), b.get("wilcoxon_p"), s.get("wilcoxon_p")
        if q is None:
            continue
        lw = (math.log10(rng[1]) - math.log10(rng[0])) if rng and rng[0] > 0 else 0.0
        t = max(STORED_FLOOR_P_LOG10, SPREAD_FACTOR * lw)
        straddles = bool(rng) and rng[0] < ALPHA <= rng[1]
        if p is None or (not straddles and (p < ALPHA) != (q < ALPHA)) or (
                min(p, q) > 1e-12 and abs(math.log10(p) - math.log10(q)) > t):
            out.append(f"comparison {k}: p {p} vs {q} (log10 tolerance {t:.3g}, stored {rng})")
    return out + _verdict_diffs(new, old)


def _verdict_diffs(new: dict, old: dict) -> list[str]:
    """The benchmark's claim verdicts and remedy verdicts of ``new`` against ``old`` (exactly)."""
    from blfmpc.analysis.benchmark_claims import claim_rows, remedy_rows

    out: list[str] = []
    vn = [(r["id"], r["verdict"], r["classes"]) for r in claim_rows(new)]
    vo = [(r["id"], r["verdict"], r["classes"]) for r in claim_rows(old)]
    if vn != vo:
        out.append(f"benchmark verdicts: {vn} vs {vo}")
    rn_, ro_ = ([(r["base"], r["remedy"], r["verdict"]) for r in remedy_rows(d)] for d in (new, old))
    if rn_ != ro_:
        out.append(f"remedy verdicts: {rn_} vs {ro_}")
    return out


def _compare_fixed(new: dict, old: dict, counts: bool = True, stats: bool = True, verdicts: bool = True) -> list[str]:
    """:func:`compare_aggregates` without a stored stability block (``counts``, ``stats``,
    ``verdicts``: which parts to compare besides the top-level keys)."""
    out: list[str] = []
    for key in sorted((set(new) | set(old)) - {"rates", "comparisons", "stability", *NOT_COMPARED}):
        a, b = new.get(key), old.get(key)
        if key == "steps_total":
            if not _close(a, b, STEPS_REL * abs(b or 0)):
                out.append(f"steps_total: {a} vs {b}")
        elif a != b:
            out.append(f"{key}: {a!r} vs {b!r}")
    rates = lambda d: {(r["arm"], r["level"]): r for r in d.get("rates", [])}  # noqa: E731
    rn, ro = rates(new), rates(old)
    if set(rn) != set(ro):
        out.append(f"rates: arms x levels {sorted(set(rn) ^ set(ro))} in one only")
    for k in sorted(set(rn) & set(ro)) if counts else ():
        for st, v in ro[k].items():
            w = rn[k].get(st)
            if isinstance(v, dict):
                if w is None or w.get("count") != v["count"] or w.get("rate") != v["rate"] or not all(
                        _close(x, y, 1e-9) for x, y in zip(w.get("ci", []), v["ci"])):
                    out.append(f"rates {k} {st}: {w} vs {v}")
            elif w != v:
                out.append(f"rates {k} {st}: {w!r} vs {v!r}")
    comps = lambda d: {(c.get("factor"), c["a"], c["b"], c["metric"]): c for c in d.get("comparisons", [])}  # noqa: E731
    cn, co = comps(new), comps(old)
    if set(cn) != set(co):
        out.append(f"comparisons: {sorted(set(cn) ^ set(co))} in one only")
    for k in sorted(set(cn) & set(co), key=str) if stats else ():
        a, b = cn[k], co[k]
        if a["n"] != b["n"] or a.get("better") != b.get("better"):
            out.append(f"comparison {k}: n / better {a['n']}, {a.get('better')} vs {b['n']}, {b.get('better')}")
            continue
        width = (b["ci"][1] - b["ci"][0]) if b.get("ci") and None not in b["ci"] else 0.0
        tol = max(MEDIAN_CI_FRACTION * width, 1e-6 * abs(b.get("median_diff") or 0.0), 1e-9)
        if b.get("median_diff") is not None and not _close(a.get("median_diff"), b["median_diff"], tol):
            out.append(f"comparison {k}: median {a.get('median_diff')} vs {b['median_diff']} (tolerance {tol:.3g})")
        if b.get("ci") and None not in b["ci"] and not all(_close(x, y, tol) for x, y in zip(a.get("ci") or [], b["ci"])):
            out.append(f"comparison {k}: ci {a.get('ci')} vs {b['ci']} (tolerance {tol:.3g})")
        p, q = a.get("wilcoxon_p"), b.get("wilcoxon_p")
        if q is not None and (p is None or (p < ALPHA) != (q < ALPHA) or
                              (min(p, q) > 1e-12 and abs(math.log10(p) - math.log10(q)) > P_LOG10)):
            out.append(f"comparison {k}: p {p} vs {q}")
        for w in ("a_wins", "b_wins", "ties"):
            if b.get(w) is not None and not _close(a.get(w), b[w], WIN_PAIRS / max(b["n"], 1) + 1e-12):
                out.append(f"comparison {k}: {w} {a.get(w)} vs {b[w]}")
    if not verdicts:
        return out
    return out + _verdict_diffs(new, old)


def _git(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)


def changed_files() -> list[str]:
    """Tracked files that differ from the index/HEAD in the working tree (``git status``)."""
    res = _git("status", "--porcelain", "--untracked-files=no")
    if res.returncode != 0:
        raise ValueError(f"git status: {res.stderr.strip() or 'not a git checkout'}")
    return sorted(line[3:] for line in res.stdout.splitlines() if line.strip())


def _owner(path: str) -> str | None:
    """The metrics file a derived output belongs to (results/<t>/..., paper figures by stage)."""
    parts = Path(path).parts
    if parts[0] == "results" and len(parts) > 2:
        if parts[1] == "plots" and len(parts) > 3:
            return f"results/{parts[2]}/metrics.json"
        agg = f"results/{parts[1]}/aggregates.json"
        return agg if (ROOT / agg).exists() else f"results/{parts[1]}/metrics.json"
    if parts[0] == "paper_figures":
        from experiments.run import figure_owners

        stem = Path(path).stem
        if stem.startswith("table5_search"):
            return "results/table5_search/metrics.json"
        if stem == "fig_escape":
            return "results/table5_escape/metrics.json"
        owner = figure_owners().get(stem)
        return f"results/{owner}/metrics.json" if owner else None
    return None


def check(rev: str = "HEAD") -> list[tuple[str, bool, str]]:
    """(file, within spread, why) for every changed committed file."""
    from blfmpc.analysis.stability import compare_docs

    if _git("rev-parse", "--verify", "-q", rev).returncode != 0:
        raise ValueError(f"{rev}: not a revision of this repository")
    verdicts: dict[str, tuple[bool, str]] = {}

    def judge(path: str) -> tuple[bool, str]:
        if path in verdicts:
            return verdicts[path]
        if _git("cat-file", "-e", f"{rev}:{path}").returncode != 0 or not (ROOT / path).exists():
            res = (False, "added or removed")
        elif path.endswith("metrics.json") or path.endswith("aggregates.json"):
            new = json.loads((ROOT / path).read_text())
            base = json.loads(_git("show", f"{rev}:{path}").stdout)   # text: only the JSON files (figures are binary)
            try:
                diffs = compare_aggregates(new, base) if path.endswith("aggregates.json") else compare_docs(new, base)
            except (KeyError, TypeError, IndexError, AttributeError) as exc:   # ValueError: main's one line, exit 2
                raise ValueError(f"{path}: not a document of the committed kind, so it cannot be compared "
                                 f"({type(exc).__name__}: {exc}); restore it (git checkout -- {path}) or rerun "
                                 "its stage") from None
            res = (not diffs, "within the stored spreads" if not diffs else f"{len(diffs)} beyond: {diffs[0]}")
        elif path in ("REPLICATION.md", "README.md"):
            res = (False, "the report must not change when numbers move within their spreads")
        else:
            owner = _owner(path)
            if owner is None:
                res = (False, "not an output of a metrics file")
            else:
                ok, _ = judge(owner) if owner in changed else (True, "")
                res = (ok, f"derived from {owner}" + ("" if ok else ", which moved beyond spread"))
        verdicts[path] = res
        return res

    changed = set(changed_files())
    return [(p, *judge(p)) for p in sorted(changed)]


def most_sensitive(n: int = 5) -> list[tuple[str, str, float, float]]:
    """The ``n`` most rounding-sensitive runs over every committed metrics file (blfmpc.analysis.stability.most_sensitive)."""
    from blfmpc.analysis.stability import sensitive_runs

    rows = []
    for path in sorted((ROOT / "results").glob("*/metrics.json")):
        rows += [(r, f"{path.parent.name}:{p}", k, v, s) for r, p, k, v, s in sensitive_runs(json.loads(path.read_text()))]
    return [(p, k, v, s) for _, p, k, v, s in sorted(rows, key=lambda t: (-t[0], t[1]))[:n]]


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0
    if argv and argv[0] == "--sensitive":
        try:
            n = int(argv[1]) if len(argv) > 1 else 5
        except ValueError:
            n = 0
        if n < 1 or len(argv) > 2:
            print(f"error: --sensitive = {' '.join(argv[1:])!r}: must be one number of runs >= 1 "
                  "(usage: python -m experiments.check_outputs --sensitive [N])", file=sys.stderr)
            return 2
        for run, key, v, spread in most_sensitive(n):
            print(f"{run}: {key} = {v:.6g}, spread {spread:.3g}")
        return 0
    if len(argv) > 1:
        print("error: usage: python -m experiments.check_outputs [REV]", file=sys.stderr)
        return 2
    try:
        rows = check(argv[0] if argv else "HEAD")
    except (ValueError, OSError, json.JSONDecodeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path, ok, why in rows:
        print(f"{'ok   ' if ok else 'MOVED'} {path}: {why}")
    bad = sum(not ok for _, ok, _ in rows)
    print(f"{len(rows)} changed file(s), {bad} beyond their stored spreads" if rows else "no committed output changed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
