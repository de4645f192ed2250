"""Small per-run metrics that single claims of the replication report read (issue 22).

Kept apart from `blfmpc.sim.metrics.run_metrics` so that the report's rules can ask for a
number without touching the general metric set; ``experiments/run.py`` merges
`claim_metrics` (and, for a vortex remedy, `vortex_energy`) into every run's metrics.

Keys (JSON-ready; None where the quantity does not exist in the run):

* ``time_outside_eps_after_entry`` (s): time with |e_psiG| > eps_max after the heading error
  first enters the band |e_psiG| < eps_max (Figure 6's band, judged after the initial transient);
  None if it never enters (or no band is set);
* ``first_entry_eps`` (s): when |e_psiG| first falls below eps_max;
* ``settle_time_omega`` (s): first time after which |omega| <= ``settle_tol`` (rad/s) to the end
  of the run (Figure 12's "convergence speed");
* ``vortex_V_start``, ``vortex_V_max``, ``vortex_Vrep_start``, ``vortex_Vrep_max``: the field's
  total energy V (Eq. 4) and its barrier part V_rep = V - V_att at the first vortex episode's
  start and the largest over every episode (only for runs with the vortex remedy).
"""

from __future__ import annotations

import math

import numpy as np


def _time_where(mask: np.ndarray, dt: float) -> float:
    """Seconds during which ``mask`` holds, counting each row's input interval (the last row's
    input is never applied), as `blfmpc.sim.metrics` does."""
    return float(np.count_nonzero(mask[:-1]) * dt)


def first_entry(t: np.ndarray, e: np.ndarray, eps: float) -> float | None:
    """The first time |e| < eps, None if never."""
    inside = np.flatnonzero(np.abs(np.asarray(e, dtype=float)) < eps)
    return float(np.asarray(t)[inside[0]]) if inside.size else None


def time_outside_after_entry(t: np.ndarray, e: np.ndarray, eps: float) -> float | None:
    """Seconds with |e| > eps after the first entry into |e| < eps; None if it never enters."""
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(e, dtype=float))
    inside = np.flatnonzero(e < eps)
    if not inside.size or len(t) < 2:
        return None
    dt = float(t[1] - t[0])
    mask = e > eps
    mask[: inside[0]] = False
    return _time_where(mask, dt)


def settle_time_abs(t: np.ndarray, x: np.ndarray, tol: float) -> float | None:
    """First time after which |x| <= tol holds to the end of the run (None if the last value is outside)."""
    bad = np.flatnonzero(np.abs(np.asarray(x, dtype=float)) > tol)
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == len(t) - 1:
        return None
    return float(t[bad[-1] + 1])


def claim_metrics(data: dict, *, settle_tol: float, eps_max: float | None = None) -> dict:
    """The claim metrics of one run from its time-major columns ``data`` (t, e_psiG, and the turn
    rate: the command omega_cmd when the plant's inputs differ from it, as run_metrics takes it)."""
    t, e = data["t"], data["e_psiG"]
    w = data["omega_cmd"] if "omega_cmd" in data else data["omega"]
    n = len(t)
    w_ok = np.where(np.isfinite(w), w, 0.0)
    return {
        "first_entry_eps": first_entry(t, e, eps_max) if eps_max is not None else None,
        "time_outside_eps_after_entry": time_outside_after_entry(t, e, eps_max) if eps_max is not None else None,
        # the last row's omega is never applied (often NaN), as for the other omega metrics
        "settle_time_omega": settle_time_abs(t[:-1], w_ok[:-1], settle_tol) if n > 1 else None,
    }


def episode_mask(t: np.ndarray, events: list) -> np.ndarray:
    """Rows inside a remedy's episodes from its events [[t, ..., ..., on(1)/off(0)], ...], as
    `blfmpc.guidance.escape.Escape.metrics` reads them."""
    t = np.asarray(t, dtype=float)
    active = np.zeros(len(t), dtype=bool)
    on = None
    for ev in list(events) + [[math.inf, 0.0, 0.0, 0.0]]:
        if ev[3] == 1.0:
            on = ev[0]
        elif on is not None:
            active |= (t >= on - 1e-9) & (t < ev[0] - 1e-9)
            on = None
    return active


def vortex_energy(data: dict, events: list, r_o: float, attractive: str = "quadratic") -> dict:
    """V and V_rep = V - V_att (V_att = r_o d^2 / 2, or r_o d for the conic form) at the start of
    the first episode and their largest values over all episodes; all None without an episode."""
    active = episode_mask(data["t"], events)
    keys = ("vortex_V_start", "vortex_V_max", "vortex_Vrep_start", "vortex_Vrep_max")
    if not active.any():
        return dict.fromkeys(keys)
    V = np.asarray(data["V"], dtype=float)
    d = np.asarray(data["d"], dtype=float)
    V_att = r_o * d if attractive == "conic" else 0.5 * r_o * d ** 2
    V_rep = V - V_att
    i0 = int(np.flatnonzero(active)[0])
    return {"vortex_V_start": float(V[i0]), "vortex_V_max": float(np.max(V[active])),
            "vortex_Vrep_start": float(V_rep[i0]), "vortex_Vrep_max": float(np.max(V_rep[active]))}
