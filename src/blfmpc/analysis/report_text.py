"""Formatting shared by the report's sections: a number or its absence (`f`), a table cell
(`cell`) and the sentence naming the rounding-sensitive runs (`sensitivity_sentence`, issue 18)."""

from __future__ import annotations


def f(v, spec=".3f") -> str:
    """Format a number, or say it is absent."""
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return format(v, spec)
    return str(v)


def cell(text: str) -> str:
    """Escape a table cell's pipes so Markdown keeps the columns."""
    return str(text).replace("|", "\\|")


SENSITIVE_WHAT = ("moves by more than 1e-6 relative when the run's initial state moves by a few ulps "
                  "(blfmpc.analysis.stability; printed as [min, max] over the perturbed runs where the two ends differ at the "
                  "printed precision)")


def _some(keys: list[str], n: int = 6) -> str:
    return ", ".join(keys[:n]) + (f" and {len(keys) - n} more" if len(keys) > n else "")


def sensitivity_sentence(runs, what: str = "this table", cap: int = 10) -> list[str]:
    """One sentence (as report lines) naming the rounding-sensitive runs of ``runs`` ((name,
    metrics) pairs) and their sensitive metrics, status flips loudly; [] when none is."""
    from blfmpc.analysis.stability import sensitive_keys

    hits = [(n, m) for n, m in runs if isinstance(m, dict) and sensitive_keys(m)]
    if not hits:
        return []
    flips = [(n, m["stability"]["flips"]) for n, m in hits if m["stability"].get("flips")]
    if len(hits) > cap:
        body = f"{len(hits)} of {len(list(runs))} runs"
    else:
        body = "; ".join(f"{n} ({_some(m['stability']['sensitive'])})" for n, m in hits
                         if m["stability"].get("sensitive"))
    text = f"Rounding-sensitive in {what} (a number that {SENSITIVE_WHAT}): {body or 'none numerically'}."
    if flips:
        text += " **Changes under the perturbation itself** (not only its digits): " + "; ".join(
            f"{n}: {', '.join(k)}" for n, k in flips) + "."
    return [text, ""]
