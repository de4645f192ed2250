"""The potential-energy index S (Section 4.2.2) and the run metrics."""

from __future__ import annotations

import math

import numpy as np

from blfmpc.guidance.controllers import BRANCH_MPC, SOLVE_FALLBACK, SOLVE_OK
from blfmpc.guidance.field import FieldParams, equilibrium_near
from blfmpc.geometry.obstacles import ObstacleSet, boundary_distance, elliptic_measure
from blfmpc.sim.simulate import SimResult
from blfmpc.geometry.world import ConvexPolygon, rectangle_params
from blfmpc.libm import log


def s_index(t: np.ndarray, e_psiG: np.ndarray, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Section 4.2.2, the potential-energy index as a running value:

        S(t_k) = ln( sum_{j<k} (e_psiG_j^2 / 2 + v_j^2 / 2 + omega_j^2 / 2) (t_{j+1} - t_j) ),

    the left-rectangle quadrature of int_0^t (e^2/2 + v^2/2 + omega^2/2) dt that matches the
    forward-Euler simulation (row j's inputs act over [t_j, t_{j+1})). e_psiG is wrapped to
    [-pi, pi]. S(0) = ln 0 = -inf; the scalar S of the paper is the last value, i.e. the
    integral over the whole run (which ends at the goal tolerance or t_max).
    Units are mixed (rad^2 s + m^2/s + rad^2/s), as in the paper."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(e_psiG, dtype=float)
    e = np.where(np.abs(e) > np.pi, np.remainder(e + np.pi, 2.0 * np.pi) - np.pi, e)  # exact inside
    w = 0.5 * (e ** 2 + np.asarray(v) ** 2 + np.asarray(omega) ** 2)
    integral = np.concatenate([[0.0], np.cumsum(w[:-1] * np.diff(t))])
    return log(integral)   # the C library's log (blfmpc.libm): the same bits on any CPU; ln 0 = -inf


def _time_outside(mask: np.ndarray, dt: float) -> float:
    """Seconds during which ``mask`` holds, counting each row's input interval [t_j, t_j + dt);
    the last row's input is never applied, so it does not count."""
    return float(np.count_nonzero(mask[:-1]) * dt)


def s_instant(e_psiG: np.ndarray, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """The alternative reading of Section 4.2.2's S as an instantaneous value,
    ln(e_psiG^2/2 + v^2/2 + omega^2/2): the only form of S that can "fluctuate" as the paper
    says [11]'s does in Figure 14 (the running integral cannot decrease)."""
    w = 0.5 * (np.asarray(e_psiG) ** 2 + np.asarray(v) ** 2 + np.asarray(omega) ** 2)
    return log(w)


def settle_time(t: np.ndarray, x: np.ndarray, tol: float) -> float | None:
    """First time after which |x| <= tol holds to the end of the run (None if never)."""
    bad = np.flatnonzero(np.abs(x) > tol)
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == len(t) - 1:
        return None
    return float(t[bad[-1] + 1])


def total_variation(x: np.ndarray) -> float:
    """sum_k |x_{k+1} - x_k|: how much a signal moves (fluctuation measure for Figs. 11-12)."""
    return float(np.sum(np.abs(np.diff(x)))) if len(x) > 1 else 0.0


def _s_at_rest(res: SimResult, S: np.ndarray) -> float | None:
    """S when the vehicle came to rest: at the end of a reached run, at the start of the stall
    dwell of a stalled one (so the dwell, a detection setting, does not add to S); None for
    runs that never came to rest."""
    if res.status == "reached":
        k = len(S) - 1 if res.reached_at is None else int(round(res.reached_at / res.settings.dt))
    elif res.status == "stalled":
        k = len(S) - 1 - int(math.ceil(res.settings.stall_dwell / res.settings.dt))
    else:
        return None
    return float(S[k]) if 0 < k < len(S) and math.isfinite(S[k]) else None


def cross_track(x: np.ndarray, y: np.ndarray, start, target) -> tuple[np.ndarray, np.ndarray]:
    """Signed cross-track distance (m, positive to the left of the direction of travel) of the
    points (x, y) from the straight line from ``start`` to ``target``, and their along-track
    coordinate (m from the start). Beyond the paper (issue 12): the line is the path the
    guidance would take without obstacles, so for one case the change of this distance with the
    current is what the current does to the path (the obstacle detour is the same at every V_c)."""
    sx, sy = float(start[0]), float(start[1])
    dx, dy = float(target[0]) - sx, float(target[1]) - sy
    L = math.hypot(dx, dy)
    ex, ey = np.asarray(x, float) - sx, np.asarray(y, float) - sy
    if L == 0.0:
        return np.hypot(ex, ey), np.zeros_like(ex)
    return (dx * ey - dy * ex) / L, (dx * ex + dy * ey) / L


def _plant_metrics(res: SimResult) -> dict:
    """What a plant with dynamics adds (issue 12; a plant without ``usage_metrics`` adds nothing):
    cross_track_max_m / cross_track_mean_m, the largest and the time-mean |cross-track distance|
    from the start-target line (`cross_track`), and the plant's own actuator usage
    (e.g. the marine plant's thrust integrals and saturated time)."""
    plant = res.plant
    if plant is None or not hasattr(plant, "usage_metrics"):
        return {}
    d = res.data
    ct, _ = cross_track(d["x"], d["y"], res.world.start[:2], res.world.target)
    a = np.abs(ct)
    out = {"cross_track_max_m": float(np.max(a)),
           "cross_track_mean_m": float(np.mean(a[:-1])) if len(a) > 1 else float(a[0])}
    out.update(plant.usage_metrics(d, res.settings.dt))
    return out


FIELD_METRICS = ("max_dV", "V0", "min_K_o", "theorem1_condition", "theorem1_condition_half",
                 "target_equilibrium_offset", "target_equilibrium_stable", "final_to_target_equilibrium")
"""The metrics of the paper's field (V of Eq. 4, Theorem 1's condition on K_o, the rest point
of Eq. 11 next to P_T): `run_metrics` writes them only when given the run's ``field``, which
the tables give a controller that steers by Eq. (11) (its registration's ``reads_eq11``); for
any other (DS modulation, the CBF-QP filter, a plugin's) they would describe a field it does
not follow."""


def run_metrics(res: SimResult, *, settle_tol: float, eps_max: float | None = None,
                omega_max: float | None = None, field: FieldParams | None = None,
                models: ObstacleSet | None = None) -> dict:
    """Scalar metrics of one run, all finite floats, ints, bools or strings (JSON-ready).

    clearance_de: min over time and obstacles of d_e,i - R_o,i (dimensionless, > 0 is safe);
    clearance_m: min Euclidean distance (m) to the safety boundaries d_e = R_o (signed);
    clearance_rect_m: min distance (m) to the physical rectangles, when the scenario has any;
    time_outside_eps / time_outside_omega: seconds with |e_psiG| > eps_max / |omega| > omega_max
    (any branch); *_mpc: the same restricted to rows in the MPC branch; settle_time_e: first
    time after which |e_psiG| <= settle_tol (rad) to the end; tv_*: total variation;
    S_rest: S when the vehicle came to rest (see _s_at_rest); S_inst_median: median over the
    run of `s_instant`.
    With ``field`` (the FieldParams of the paper's field the run steered by; None for a
    controller without it), the `FIELD_METRICS`: max_dV, largest step-to-step increase of V
    (Theorem 1 needs <= 0 up to integration error), V0 = V(0), min_K_o, theorem1_condition:
    V(0) < min K_o (as the proof writes it), theorem1_condition_half: V(0) < min K_o / 2 (the
    value of V's barrier term at a collision with the 1/2 of Eq. 4), target_equilibrium_offset,
    the distance (m) from P_T to the field's equilibrium found by Newton from P_T,
    target_equilibrium_stable, and final_to_target_equilibrium, from the final position to it.
    clearance_world_m: min Euclidean distance (m) to the world's physical obstacles (the same
    shapes for every method; 0 = touching), when the world has any.
    clearance_de, clearance_m and the Theorem 1 keys are measured against the obstacle models
    the run steered with (``models``, else ``res.models``: circles for the baseline);
    clearance_rect_m against the world's rectangles.
    S_speed_rest / S_speed_final: the speed term of S alone, ln of the integral of v^2 / 2 dt
    (to rest, as S_rest, / over the run): a lower bound on S from the run's own speed profile.
    A plant with dynamics (``res.plant.usage_metrics``, issue 12) adds `_plant_metrics`.

    Each group needs only the trajectory columns it reads, so any controller gets every metric
    its diagnostics allow (the S index and the e_psiG keys need ``e_psiG``, the MPC counts
    ``solve``, the *_mpc variants ``branch``, the Theorem 1 keys ``V``; the model clearances are
    measured from the models when the controller records no ``clearance``); a key a run cannot
    have is absent, and the tables print it as ``-``."""
    d = res.data
    dt = res.settings.dt
    t = d["t"]
    x, y = d["x"], d["y"]
    n = len(t)
    steps = np.hypot(np.diff(x), np.diff(y))
    obs = models if models is not None else res.models
    if obs is None:
        obs = ObstacleSet.of(())
    world = res.world
    # the speed and turn rate of S and the bounds: the command when the plant's inputs differ
    v = d["v_cmd"] if "v_cmd" in d else d["v"]
    omega = d["omega_cmd"] if "omega_cmd" in d else d["omega"]
    out: dict = {
        "status": res.status,
        "reached": bool(res.reached),
        "final_distance": float(d["d"][-1]),
        "final_x": float(x[-1]),
        "final_y": float(y[-1]),
        "time_to_goal": res.reached_at,
        "duration": float(t[-1]),
        # a diverged run's last rows grow without bound (1e60 m and more): no path length to report
        "path_length": None if res.status == "diverged" else float(steps.sum()),
        "max_abs_omega": float(np.nanmax(np.abs(omega))),
        "max_v": float(np.nanmax(v)),
        "tv_omega": total_variation(omega),
        "steps": int(n),
    }
    # each group of metrics needs only the diagnostics it reads (a controller records what it
    # declares, blfmpc.guidance.controllers.register_controller): a missing one drops the group
    def has(*keys):
        return all(k in d for k in keys)
    if has("d_G"):
        out["final_d_G"] = float(d["d_G"][-1])
    if has("e_psiG"):
        S = s_index(t, d["e_psiG"], v, omega)
        S_v = s_index(t, np.zeros(n), v, np.zeros(n))   # speed term of S alone
        out.update({
            "max_abs_e_psiG": float(np.nanmax(np.abs(d["e_psiG"]))),
            "final_abs_e_psiG": float(abs(d["e_psiG"][-1])),
            "settle_time_e": settle_time(t, d["e_psiG"], settle_tol),
            "tv_e_psiG": total_variation(d["e_psiG"]),
            "S_final": float(S[-1]) if n > 1 else None,
            "S_rest": _s_at_rest(res, S),
            "S_speed_rest": _s_at_rest(res, S_v),
            "S_speed_final": float(S_v[-1]) if n > 1 and np.isfinite(S_v[-1]) else None,
            "S_inst_median": float(np.median(s_instant(d["e_psiG"][:-1], v[:-1], omega[:-1]))) if n > 1 else None,
        })
    if has("slack"):
        out["total_slack"] = float(np.nansum(d["slack"]))
        out["max_slack"] = float(np.nanmax(d["slack"]))
    if has("solve"):
        out["mpc_solves"] = int(np.count_nonzero((d["solve"] == SOLVE_OK) | (d["solve"] == SOLVE_FALLBACK)))
        out["mpc_fallbacks"] = int(np.count_nonzero(d["solve"] == SOLVE_FALLBACK))
    in_mpc = (d["branch"] == BRANCH_MPC) if has("branch") else None
    if in_mpc is not None:
        out["time_in_mpc_branch"] = _time_outside(in_mpc, dt)
    if has("V") and field is not None:
        out["max_dV"] = float(np.max(np.diff(d["V"]))) if n > 1 else 0.0
        out["V0"] = float(d["V"][0])
    if len(obs):
        # the model clearance: the controller's own record, else measured from the models
        de = d["clearance"] if has("clearance") else elliptic_measure(x, y, obs) - np.asarray(obs.R)[None, :]
        out["clearance_de"] = float(np.min(de))
        out["clearance_m"] = float(np.min(boundary_distance(x, y, obs)))
    if len(obs) and field is not None:
        out["min_K_o"] = float(np.min(obs.K))
        if has("V"):
            out["theorem1_condition"] = bool(d["V"][0] < np.min(obs.K))
            out["theorem1_condition_half"] = bool(d["V"][0] < 0.5 * np.min(obs.K))
    if field is not None:
        tx, ty = world.target
        ex, ey, stable, ok = equilibrium_near(tx, ty, world.target, obs, field)
        out["target_equilibrium_offset"] = float(math.hypot(ex - tx, ey - ty)) if ok else None
        out["target_equilibrium_stable"] = bool(stable and ok)
        out["final_to_target_equilibrium"] = float(math.hypot(x[-1] - ex, y[-1] - ey)) if ok else None
    if world.obstacles:
        least = world.least_distances(x, y)
        rects = [d for o, d in zip(world.obstacles, least)
                 if isinstance(o, ConvexPolygon) and rectangle_params(o) is not None]
        if rects:
            out["clearance_rect_m"] = float(min(rects))
        out["clearance_world_m"] = float(np.min(least))
    if eps_max is not None and has("e_psiG"):
        big = np.abs(d["e_psiG"]) > eps_max
        out["time_outside_eps"] = _time_outside(big, dt)
        if in_mpc is not None:
            out["time_outside_eps_mpc"] = _time_outside(big & in_mpc, dt)
    if omega_max is not None:
        big = np.abs(omega) > omega_max + 1e-12
        out["time_outside_omega"] = _time_outside(big, dt)
        if in_mpc is not None:
            out["time_outside_omega_mpc"] = _time_outside(big & in_mpc, dt)
    out.update(_plant_metrics(res))
    return {k: (round(v, 12) if isinstance(v, float) and math.isfinite(v) else v) for k, v in out.items()}


def arrival_metrics(t, x, y, target, obs, field, radius: float) -> dict:
    """How a run arrives, the same for every arm of an escape experiment (with or without a
    remedy): ``time_to_rest``, the first time (s) within ``radius`` m of the field's stable rest
    point next to P_T (Newton on Eq. 11 from P_T; None if never there or there is none), and
    ``final_to_rest``, the final distance (m) to it."""
    ex, ey, stable, ok = equilibrium_near(target[0], target[1], target, obs, field)
    if not (ok and stable):
        return {"time_to_rest": None, "final_to_rest": None}
    dist = np.hypot(np.asarray(x) - ex, np.asarray(y) - ey)
    near = np.flatnonzero(dist <= radius)
    return {"time_to_rest": float(t[near[0]]) if near.size else None, "final_to_rest": float(dist[-1])}
