"""Why a benchmark run did not reach P_T (issue 20, item 3): every non-reached run gets one
class from its status and its per-run metrics (the chunk files' columns, so old chunks classify
as new ones do).

==========================  =====================================================================
class                       rule (in this order)
==========================  =====================================================================
``collision``               status ``collision`` (contact with a physical obstacle)
``diverged``                status ``diverged`` (a non-finite state or input)
``cbf_deadlock``            a ``cbf_qp`` arm that ended ``stalled`` or ``timeout``: the filter's
                            equilibrium away from the goal (Reis, Aguiar & Tabuada 2021, IEEE
                            L-CSS 5(2); blfmpc.guidance.cbf.outcome flags it per step, which the
                            chunk files do not keep)
``displaced_rest_point``    ``stalled`` within ``NEAR_M`` of P_T: the field's rest point moved off
                            P_T by the repulsive terms (Ge & Cui 2000's "goal non-reachable with
                            obstacles nearby")
``local_minimum``           ``stalled`` farther than ``NEAR_M`` from P_T: a stable equilibrium of
                            the field (the simulator's stall test, blfmpc.sim.simulate)
``out_of_time``             ``timeout`` with a path efficiency (d0 - d_final) / path length of at
                            least ``PROGRESS``: most of the distance driven went toward P_T
``oscillating``             ``timeout`` below it: oscillating or circling (the path is long, the
                            progress toward P_T small)
==========================  =====================================================================

d0 is the start's distance to P_T, d_final the run's ``final_distance``. The thresholds are
our choice (not from a source): ``NEAR_M`` = 0.5 m is the grouping of issue 20's count ("8
within 0.5 m"); ``PROGRESS`` = 0.5 allows a detour of twice the straight line. The efficiency
uses the whole run, not its last seconds (the chunk files keep no trajectory), so a run that
circled and then made progress counts as progressing.
"""

from __future__ import annotations

import math
from typing import Mapping, Optional, Sequence

CLASSES = ("local_minimum", "displaced_rest_point", "oscillating", "out_of_time", "cbf_deadlock", "collision",
           "diverged")
LABELS = {"local_minimum": "local minimum far from P_T", "displaced_rest_point": "rest point displaced near P_T",
          "oscillating": "oscillating or circling", "out_of_time": "progressing but out of time",
          "cbf_deadlock": "CBF deadlock", "collision": "collision", "diverged": "diverged"}
NEAR_M = 0.5
PROGRESS = 0.5
DEADLOCK_CONTROLLERS = ("cbf_qp",)


def _num(v) -> Optional[float]:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def classify(status: str, controller: str, final_distance, path_length, d0) -> Optional[str]:
    """The class of one run (the module's table), None for a reached run."""
    if status == "reached":
        return None
    if status in ("collision", "diverged"):
        return status
    if controller in DEADLOCK_CONTROLLERS and status in ("stalled", "timeout"):
        return "cbf_deadlock"
    d = _num(final_distance)
    if status == "stalled":
        return "displaced_rest_point" if d is not None and d <= NEAR_M else "local_minimum"
    if status == "timeout":
        L, d0 = _num(path_length), _num(d0)
        eff = (d0 - d) / L if None not in (L, d0, d) and L > 0 else 0.0
        return "out_of_time" if eff >= PROGRESS else "oscillating"
    raise ValueError(f"status {status!r}: not a benchmark status")


def failure_table(df, d0: Mapping[str, float], arms: Sequence[str]) -> list[dict]:
    """Per arm (in ``arms`` order): n runs, the number not reached and the count per class
    (every class listed, 0 when none); ``df`` is the per-run table (columns scenario, arm,
    controller, status, final_distance, path_length), ``d0`` the start's distance to P_T per
    scenario id."""
    out = []
    for arm in arms:
        g = df[df["arm"] == arm]
        counts = {c: 0 for c in CLASSES}
        for s, ctl, fd, pl, sc in zip(g["status"], g["controller"], g["final_distance"], g["path_length"], g["scenario"]):
            c = classify(s, ctl, fd, pl, d0.get(sc))
            if c is not None:
                counts[c] += 1
        out.append({"arm": arm, "n": int(len(g)), "failed": int(sum(counts.values())), "classes": counts})
    return out
