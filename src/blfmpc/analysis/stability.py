"""How stable is each committed number: a rounding-level probe of a run (issue 18).

A closed-loop run is rerun with its initial state (x0, y0, psi0) and its target (x_T, y_T)
moved by a few units in the last place, ``draws`` times, each draw seeded from the run's name
(so the probe itself is deterministic). The start alone is not enough: a run that contracts
forgets a perturbation of its first state, while another CPU's rounding enters at every step;
the target enters every step's guidance field (e_xT = x - x_T), so moving it does too. Per numeric metric the *spread* is ``max_k |m_k - m_0|`` and the *range*
``[min, max]`` over the nominal run and the perturbed ones. A change of that size is what a
different floating-point path (another CPU's SIMD kernels, another BLAS, another compiler)
can do to the nominal run, so a metric whose spread exceeds ``REL`` relative (and ``ABS``
absolute) is *rounding-sensitive*: it is not reproducible to more digits than its spread, on
any machine. A run is marked ``rounding_sensitive`` when one of its metrics is, or when a
categorical metric (the status, ``reached``, ...) changes under the perturbation -- the latter
is listed in ``flips`` and is the loud case.

The block stored beside a run's metrics (``metrics.json``: ``runs[<id>]["stability"]``)::

    {"perturbation": PERTURBATION text, "draws": K,
     "spread": {metric: max |m_k - m_0|, ...},          # every numeric metric
     "range": {metric: [min, max], ...},                 # the sensitive metrics only
     "sensitive": [metric, ...], "flips": [metric, ...], "rounding_sensitive": bool}

`within_spread` is the comparison the regression uses; `ranged` wraps a metrics
document so that a report prints a sensitive number from its stored range (`Ranged`),
whatever the nominal value on this machine.
"""

from __future__ import annotations

import math
import zlib
from typing import Any, Callable, Iterable

import numpy as np

REL = 1e-6        # a metric is rounding-sensitive when its spread exceeds REL x |value| ...
ABS = 1e-9        # ... and ABS (the regression's absolute floor)
DRAWS = 4         # perturbed reruns per run
ULPS = 4          # each coordinate moves by 1..ULPS ulps of max(|v|, 1), either sign
SPREAD_FACTOR = 4.0   # the regression accepts max(REL |v|, ABS, SPREAD_FACTOR x spread)
SKIP = ("message", "label", "case", "method", "reading")   # text that only describes the run
PERTURBATION = (f"initial state (x0, y0, psi0) and target (x_T, y_T): each coordinate moved by 1-{ULPS} ulps of "
                f"max(|v|, 1), random sign, in antithetic pairs of seeded draws (seed: crc32 of experiment/run)")


def _ulp(v: float) -> float:
    return float(np.spacing(max(abs(float(v)), 1.0)))


def perturbed_starts(start, name: str, draws: int = DRAWS) -> list[tuple[float, ...]]:
    """``draws`` copies of ``start`` (any tuple of numbers) with every coordinate moved by 1..ULPS ulps of
    max(|v|, 1) with a random sign, in antithetic pairs (draw 2k+1 is draw 2k mirrored: Table 6
    starts exactly on the |e| = pi/4 branch threshold, and which branch the first step takes
    depends on the sign of the perturbation); the generator is seeded from ``name`` (crc32), so
    the same run always gets the same perturbations."""
    rng = np.random.default_rng(zlib.crc32(name.encode("utf-8")))
    out = []
    k = None
    for i in range(int(draws)):
        if i % 2 == 0:
            k = rng.integers(1, ULPS + 1, size=len(start)) * rng.choice((-1, 1), size=len(start))
        else:   # antithetic: the previous draw mirrored, so a decision on one side of a threshold sees both sides
            k = -k
        out.append(tuple(float(v) + int(n) * _ulp(v) for v, n in zip(start, k)))
    return out


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def stability_block(base: dict, others: Iterable[dict], perturbation: str = PERTURBATION) -> dict:
    """The stability block of a run from its nominal metrics ``base`` and the metrics of its
    perturbed reruns ``others`` (see the module doc)."""
    others = list(others)
    spread: dict[str, float] = {}
    rng: dict[str, list[float]] = {}
    sensitive, flips = [], []
    for key in sorted(base):
        if key in SKIP or key == "stability":
            continue
        v0 = base[key]
        vals = [o.get(key) for o in others]
        if _is_num(v0) and math.isfinite(v0) and all(_is_num(v) and math.isfinite(v) for v in vals):
            s = max((abs(float(v) - float(v0)) for v in vals), default=0.0)
            spread[key] = s
            if s > max(REL * abs(float(v0)), ABS):
                sensitive.append(key)
                rng[key] = [min(float(v0), *map(float, vals)), max(float(v0), *map(float, vals))]
        elif isinstance(v0, (list, dict)):
            continue
        elif any(v != v0 for v in vals):   # a status, a flag, or a number that appears / disappears
            flips.append(key)
    return {"perturbation": perturbation, "draws": len(others), "spread": spread, "range": rng,
            "sensitive": sensitive, "flips": flips, "rounding_sensitive": bool(sensitive or flips)}


def restrict(block: dict | None, keys) -> dict | None:
    """``block`` with only the metrics in ``keys`` (a file that keeps a subset of the metrics
    keeps the same subset of their stability); ``rounding_sensitive`` recomputed from them."""
    if block is None:
        return None
    keys = set(keys)
    out = dict(block)
    out["spread"] = {k: v for k, v in block["spread"].items() if k in keys}
    out["range"] = {k: v for k, v in block["range"].items() if k in keys}
    out["sensitive"] = [k for k in block["sensitive"] if k in keys]
    out["flips"] = [k for k in block["flips"] if k in keys]
    out["rounding_sensitive"] = bool(out["sensitive"] or out["flips"])
    return out


def probe(name: str, start, measure: Callable[[tuple], dict], base: dict, draws: int = DRAWS,
          perturbation: str = PERTURBATION) -> dict:
    """Rerun ``measure(start')`` (the metrics of the run from the perturbed values ``start'``,
    e.g. (x0, y0, psi0, x_T, y_T)) for each of `perturbed_starts` and return
    `stability_block` against ``base``."""
    return stability_block(base, [measure(s) for s in perturbed_starts(start, name, draws)], perturbation)


# ----------------------------------------------------------------------------------------
# comparing within spread
# ----------------------------------------------------------------------------------------
def tolerance(old: float, spread: float | None, rel: float = REL, abs_: float = ABS,
              factor: float = SPREAD_FACTOR) -> float:
    """What the regression accepts between a recomputed metric and its baseline ``old``."""
    return max(rel * abs(float(old)), abs_, factor * float(spread or 0.0))


def within_spread(new, old, spread: float | None) -> bool:
    return _is_num(new) and _is_num(old) and abs(float(new) - float(old)) <= tolerance(old, spread)


def _diff(path: str, new, old, out: list[str], spread=None, flips=()) -> None:
    if isinstance(old, dict) and isinstance(new, dict):
        st = old.get("stability") if isinstance(old.get("stability"), dict) else None
        sp, fl = (st.get("spread", {}), st.get("flips", ())) if st else ({}, ())
        for k in sorted((set(old) | set(new)) - {"stability"}):
            if k not in new or k not in old:
                if k not in fl:
                    out.append(f"{path}.{k}: only in {'baseline' if k in old else 'new run'}")
            else:
                _diff(f"{path}.{k}", new[k], old[k], out, sp.get(k), fl if k in fl else ())
    elif flips:   # a value that the perturbation itself changes (listed in the baseline's flips)
        return
    elif (isinstance(old, float) or isinstance(new, float) or spread) and not isinstance(old, bool):
        if not (_is_num(new) and _is_num(old) and within_spread(new, old, spread)):
            out.append(f"{path}: {new!r} vs baseline {old!r}" + (f" (spread {spread:.3g})" if spread else ""))
    elif isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(new, old)):
            _diff(f"{path}[{i}]", a, b, out)
    elif new != old:
        out.append(f"{path}: {new!r} vs baseline {old!r}")


def compare_docs(new, old) -> list[str]:
    """Differences beyond tolerance between a recomputed metrics document ``new`` and the
    baseline ``old``, one line each: every number within `tolerance` of the baseline (its
    spread from the baseline's stability block of the run it belongs to), statuses, strings,
    booleans and missing values exactly unless the baseline's block lists the key under
    ``flips``. Stability blocks themselves are not compared (a spread is machine-dependent)."""
    import json

    out: list[str] = []
    _diff("", json.loads(json.dumps(new)), old, out)
    return out


def iter_blocks(doc: Any, path: str = "") -> Iterable[tuple[str, dict, dict]]:
    """(path, run metrics, stability block) for every run of a metrics document that has one."""
    if isinstance(doc, dict):
        st = doc.get("stability")
        if isinstance(st, dict) and "spread" in st:
            yield path, doc, st
        for k, v in doc.items():
            if k != "stability":
                yield from iter_blocks(v, f"{path}/{k}" if path else str(k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from iter_blocks(v, f"{path}[{i}]")


HEADLINE = ("tv_e_psiG", "tv_omega", "S_final", "S_rest", "path_length", "max_abs_omega", "final_distance",
            "time_to_goal", "clearance_de", "clearance_rect_m", "time_outside_omega", "settle_time_e", "mpc_fallbacks")


def most_sensitive(doc: dict, n: int = 5, keys=HEADLINE) -> list[tuple[str, str, float, float]]:
    """The ``n`` runs whose headline metric (``keys``) moves most, as (run path, metric, value,
    spread), one per run (its worst metric); ranked by the spread relative to the largest
    magnitude in the metric's range (a metric at 0 that moves to 4 counts as 1, not infinity)."""
    return [(p, k, v, s) for _, p, k, v, s in sensitive_runs(doc, keys)[:n]]


def sensitive_runs(doc: dict, keys=HEADLINE) -> list[tuple[float, str, str, float, float]]:
    """(score, run path, metric, value, spread) of every rounding-sensitive run, worst first
    (see `most_sensitive`)."""
    worst = []
    for path, m, st in iter_blocks(doc):
        best = None
        for key in st.get("sensitive", []):
            v, s = m.get(key), st["spread"].get(key, 0.0)
            if (keys and key not in keys) or not _is_num(v) or not s:
                continue
            lo, hi = st.get("range", {}).get(key, (v, v))
            r = s / max(abs(float(v)), abs(lo), abs(hi), ABS)
            if best is None or r > best[0]:
                best = (r, key, float(v), float(s))
        if best:
            worst.append((best[0], path, best[1], best[2], best[3]))
    worst.sort(key=lambda t: (-t[0], t[1]))
    return worst


# ----------------------------------------------------------------------------------------
# reports: print a sensitive number from its stored range
# ----------------------------------------------------------------------------------------
class _FormatsAsRange:
    """Formatting shared by `Ranged` and `RangedInt`: one number when both ends of
    the stored range print alike at the requested precision, else ``[lo, hi]``."""

    def __format__(self, spec):
        a, b = format(self.lo, spec), format(self.hi, spec)
        return a if a == b else f"[{a}, {b}]"

    def __str__(self):
        return format(self, "")

    __repr__ = __str__


class Ranged(_FormatsAsRange, float):
    """A float that formats as its range ``[lo, hi]`` (each end in the format asked for), or as
    one number when both ends print the same: the nominal value is used for comparisons only,
    so the text does not move when the value moves within its range."""

    lo: float
    hi: float

    def __new__(cls, value, lo, hi):
        obj = super().__new__(cls, value)
        obj.lo, obj.hi = float(lo), float(hi)
        return obj

    # interval arithmetic for the sums and differences a report prints
    def __add__(self, o):
        if not _is_num(o):
            return NotImplemented
        (a, b), (c, d) = _lohi(self), _lohi(o)
        return Ranged(float(self) + float(o), a + c, b + d)

    __radd__ = __add__

    def __sub__(self, o):
        if not _is_num(o):
            return NotImplemented
        (a, b), (c, d) = _lohi(self), _lohi(o)
        return Ranged(float(self) - float(o), a - d, b - c)

    def __rsub__(self, o):
        if not _is_num(o):
            return NotImplemented
        (a, b), (c, d) = _lohi(o), _lohi(self)
        return Ranged(float(o) - float(self), a - d, b - c)


def _lohi(o) -> tuple[float, float]:
    return (o.lo, o.hi) if isinstance(o, (Ranged, RangedInt)) else (float(o), float(o))


class RangedInt(_FormatsAsRange, int):
    """An integer metric (a count) that formats as its range; sums stay ranges."""

    lo: int
    hi: int

    def __new__(cls, value, lo, hi):
        obj = super().__new__(cls, value)
        obj.lo, obj.hi = int(round(lo)), int(round(hi))
        return obj

    def __add__(self, o):
        if isinstance(o, RangedInt):
            return RangedInt(int(self) + int(o), self.lo + o.lo, self.hi + o.hi)
        if isinstance(o, int) and not isinstance(o, bool):
            return RangedInt(int(self) + o, self.lo + o, self.hi + o)
        return NotImplemented

    __radd__ = __add__


def ranged(doc: Any) -> Any:
    """A copy of a metrics document in which every rounding-sensitive metric (a run's
    ``stability.sensitive``) is a `Ranged` / `RangedInt` over its stored range."""
    if isinstance(doc, list):
        return [ranged(v) for v in doc]
    if not isinstance(doc, dict):
        return doc
    out = {k: (v if k == "stability" else ranged(v)) for k, v in doc.items()}
    st = doc.get("stability")
    if isinstance(st, dict):
        for key, (lo, hi) in (st.get("range") or {}).items():
            v = out.get(key)
            if isinstance(v, int) and not isinstance(v, bool):
                out[key] = RangedInt(v, lo, hi)
            elif _is_num(v):
                out[key] = Ranged(v, lo, hi)
    return out


def sensitive_keys(m: dict) -> list[str]:
    """The rounding-sensitive metrics of a run (its stability block's), flips first."""
    st = m.get("stability") if isinstance(m, dict) else None
    if not isinstance(st, dict):
        return []
    return list(st.get("flips", [])) + list(st.get("sensitive", []))


class Reads(dict):
    """A run's metrics that records which keys a verdict rule reads (``.read``)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.read: set[str] = set()

    def __getitem__(self, k):
        self.read.add(k)
        return super().__getitem__(k)

    def get(self, k, default=None):
        self.read.add(k)
        return super().get(k, default)


def sensitive_reads(runs: Iterable[tuple[str, "Reads"]]) -> list[str]:
    """``name.metric`` for every sensitive metric (or flipping one) a rule read."""
    out = []
    for name, m in runs:
        keys = set(sensitive_keys(m))
        out += [f"{name}.{k}" for k in sorted(m.read & keys)]
    return out
