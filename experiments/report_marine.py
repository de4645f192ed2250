"""REPLICATION.md's section "With dynamics and disturbances" (issue 12) from results/marine/metrics.json
(written by ``python -m experiments.marine``): whether Table 8's four claims survive when the
paper's guidance steers the 3-DOF Otter USV (inertia, thrust limits, dead zones) in a current.

Every number is computed here from the committed grid metrics; nothing is typed in. The
comparisons are paired: a run of the proposed method is compared with the baseline run of the
same table, current speed, direction and dead zone.
"""

from __future__ import annotations

import math
import statistics
from typing import Iterable

FIG_TRAJ = "results/marine/fig_marine_traj.png"
FIG_SUCCESS = "results/marine/fig_marine_success.png"


def load_marine(root=None) -> dict | None:
    """results/marine/metrics.json, or None when the grid has not been run."""
    from experiments._cli import load_table_metrics
    from experiments.run import ROOT

    results = (ROOT if root is None else root) / "results"
    return load_table_metrics(results, "marine") if (results / "marine" / "metrics.json").exists() else None


def _f(v, spec=".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _key(m: dict) -> tuple:
    return (m["table"], m["V_c"], m["dir_deg"], m["dz"])


def pairs(runs: dict) -> list[tuple[dict, dict]]:
    """(proposed, baseline) runs of the same table, current and dead zone."""
    base = {_key(m): m for m in runs.values() if m["method"] == "baseline"}
    return [(m, base[_key(m)]) for m in runs.values() if m["method"] == "proposed" and _key(m) in base]


def _rate(sel: list) -> tuple[int, int]:
    return sum(bool(m.get("reached")) for m in sel), len(sel)


def _median(xs: Iterable):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return statistics.median(xs) if xs else None


def _verdict(good: int, total: int) -> str:
    """survives (every comparison favours the proposed method), does not survive (none does),
    survives in part (some do), not checkable (nothing to compare)."""
    if total == 0:
        return "not checkable"
    if good == total:
        return "survives"
    if good == 0:
        return "does not survive"
    return "survives in part"


def success_lines(doc: dict) -> list[str]:
    runs = doc["runs"]
    grid = doc["grid"]
    speeds = [float(v) for v in grid["current_speed"]]
    widths = [float(w) for w in grid["deadzone_width"]]
    L = ["| method | dead zone | " + " | ".join(f"V_c = {V:g} m/s" for V in speeds) + " |",
         "|---|---|" + "---|" * len(speeds)]
    for method in ("proposed", "baseline"):
        for w in widths:
            cells = []
            for V in speeds:
                a, b = _rate([m for m in runs.values() if m["method"] == method and m["dz"] == w and m["V_c"] == V])
                cells.append(f"{a}/{b}")
            L.append(f"| {method} | {100 * w:.0f} % | " + " | ".join(cells) + " |")
    return L


def marine_section(doc: dict | None) -> list[str]:
    """The report section (Markdown lines) from the marine grid's metrics document (None: the
    grid has not been run)."""
    L = ["", "## With dynamics and disturbances (issue 12)", ""]
    if not doc:
        return L + ["Not run: `python -m experiments.marine` (the `marine` stage of dvc.yaml) writes "
                    "results/marine/metrics.json.", ""]
    runs = doc["runs"]
    grid = doc["grid"]
    n = len(runs)
    still = [m for m in runs.values() if m["V_c"] == 0.0 and m["dz"] == 0.0]
    infeasible = sorted({(m["table"], m["method"]) for m in runs.values() if m["status"] == "infeasible"})
    L += [f"The Table 4, 5 and 6 scenarios on the 3-DOF Otter USV (Fossen's model, `plant=marine`; inner loop: "
          f"surge-speed and yaw-rate PI with model feed-forward and surge-priority allocation), both methods, "
          f"{n} runs: current speeds {grid['current_speed']} m/s from {len(grid['current_direction_deg'])} directions "
          f"relative to the start-target line ({', '.join(f'{d:g}' for d in grid['current_direction_deg'])} deg: "
          f"following, beam to the left, head, beam to the right; V_c = 0 once), dead zones "
          f"{', '.join(f'{100 * w:g}' for w in grid['deadzone_width'])} % of the shaft-speed command range. "
          "The obstacles' safety sets are built around the physical shapes grown by the hull's radius "
          "(marine.safety_radius, default the footprint radius 1.14 m, half the 2.0 x 1.08 m hull's diagonal), "
          "collisions are judged with that footprint against the physical shapes, t_max = 120 s. "
          f"Figures: [{FIG_TRAJ}]({FIG_TRAJ}) (paths under the strongest current), "
          f"[{FIG_SUCCESS}]({FIG_SUCCESS}) (success vs current).", "",
          "Success (reached P_T within 0.05 m / runs, over tables and directions; a run that cannot be posed "
          "counts as not reached):", ""]
    L += success_lines(doc)
    L += ["", "Still water, no dead zone:", "", "| table | method | status | t_goal (s) | final dist (m) | path (m) | "
          "clearance to the shapes (m) | max abs omega_cmd (rad/s) | time thrust-saturated (s) |", "|---|---|---|---|---|---|---|---|---|"]
    for m in sorted(still, key=lambda m: (m["table"], m["method"])):
        L.append(f"| {m['table']} | {m['method']} | {m['status']} | {_f(m.get('time_to_goal'))} | "
                 f"{_f(m.get('final_distance'), '.3f')} | {_f(m.get('path_length'))} | {_f(m.get('clearance_world_m'), '.3f')} | "
                 f"{_f(m.get('max_abs_omega'))} | {_f(m.get('time_saturated_s'), '.1f')} |")
    for table, method in infeasible:
        L.append(f"\nNot posed: {table} with {method}: the target lies inside its hull-inflated safety set "
                 "(the equivalent circle of [11] grown by the hull), so the method cannot be run there at all.")
    P = pairs(runs)
    both = [(p, b) for p, b in P if p.get("reached") and b.get("reached")]
    status_p = {s: sum(1 for p, _ in P if p["status"] == s) for s in ("reached", "timeout", "collision", "stalled", "infeasible")}
    status_b = {s: sum(1 for _, b in P if b["status"] == s) for s in status_p}
    L += ["", "Ends over the grid (proposed / baseline): " +
          ", ".join(f"{s} {status_p[s]} / {status_b[s]}" for s in status_p) + ".", ""]
    # verdicts
    L += ["### Table 8 under dynamics and current", "",
          "| Table 8 claim | measure (paired runs: same table, current, dead zone) | result | verdict |", "|---|---|---|---|"]
    # 1. less conservative ellipse
    posed = [(p, b) for p, b in P if p["status"] != "infeasible" and b["status"] != "infeasible"]
    only_p = sum(1 for p, b in P if b["status"] == "infeasible" and p["status"] != "infeasible")
    only_b = sum(1 for p, b in P if p["status"] == "infeasible" and b["status"] != "infeasible")
    sp, sb = _rate([p for p, _ in posed]), _rate([b for _, b in posed])
    shorter = sum(1 for p, b in both if p["path_length"] < b["path_length"])
    checks = [only_p > only_b, sp[0] >= sb[0], 2 * shorter > len(both)]
    L.append(f"| ellipse less conservative than the circle | (a) grid points only one method can pose (start or target "
             f"outside its hull-inflated safety set); (b) success where both can; (c) shorter path where both reach | "
             f"(a) only the ellipse {only_p}, only the circle {only_b}; (b) proposed {sp[0]}/{sp[1]}, baseline {sb[0]}/{sb[1]}; "
             f"(c) proposed shorter in {shorter}/{len(both)} pairs | {_verdict(sum(checks), len(checks))} "
             f"({sum(checks)} of 3 in its favour) |")
    # 2. input constraints
    out_p = [p.get("time_outside_omega_mpc") for p, _ in P if p.get("time_outside_omega_mpc") is not None]
    out_b = [b.get("time_outside_omega") for _, b in P if b.get("time_outside_omega") is not None]
    sat_p = _median(p.get("time_saturated_s") for p, _ in P)
    sat_b = _median(b.get("time_saturated_s") for _, b in P)
    kept = sum(1 for x in out_p if x == 0.0)
    L.append(f"| input constraints (|omega| <= omega_max in the MPC branch) | commanded omega outside the bound in "
             f"the MPC branch (proposed) / anywhere (baseline); median time the propellers are saturated | "
             f"proposed within the bound in {kept}/{len(out_p)} runs; baseline exceeds it in "
             f"{sum(1 for x in out_b if x > 0)}/{len(out_b)}; saturated {_f(sat_p, '.1f')} s / {_f(sat_b, '.1f')} s (median) | "
             f"{'survives for the command; the hull cannot follow it' if kept == len(out_p) else _verdict(kept, len(out_p))} |")
    # 3. S
    comp = [(p, b) for p, b in both if p.get("S_rest") is not None and b.get("S_rest") is not None]
    lower = sum(1 for p, b in comp if p["S_rest"] < b["S_rest"])
    L.append(f"| S small (proposed) vs big ([11]) | S at rest where both reach P_T | proposed lower in {lower}/{len(comp)} pairs "
             f"(median {_f(_median(p['S_rest'] for p, _ in comp))} vs {_f(_median(b['S_rest'] for _, b in comp))}) | "
             f"{_verdict(lower, len(comp))} |")
    # 4. smoother heading
    smooth = sum(1 for p, b in both if p["tv_omega"] < b["tv_omega"])
    L.append(f"| smoother heading | total variation of omega_cmd where both reach | proposed lower in {smooth}/{len(both)} pairs "
             f"(median {_f(_median(p['tv_omega'] for p, _ in both))} vs {_f(_median(b['tv_omega'] for _, b in both))} rad/s) | "
             f"{_verdict(smooth, len(both))} |")
    # drift
    L += ["", "Drift caused by the current (largest distance of the path from the same method's still-water path, "
          "m, median over tables, directions and dead zones; and the median largest cross-track distance from the "
          "start-target line):", "", "| method | " + " | ".join(f"V_c = {V:g}" for V in grid["current_speed"]) + " |",
          "|---|" + "---|" * len(grid["current_speed"])]
    for method in ("proposed", "baseline"):
        cells = []
        for V in grid["current_speed"]:
            sel = [m for m in runs.values() if m["method"] == method and m["V_c"] == float(V) and m["status"] != "infeasible"]
            cells.append(f"{_f(_median(m.get('drift_vs_still_m') for m in sel))} / "
                         f"{_f(_median(m.get('cross_track_max_m') for m in sel))}")
        L.append(f"| {method} | " + " | ".join(cells) + " |")
    tout = [m for m in runs.values() if m["status"] == "timeout" and m["V_c"] > 0]
    near = [m for m in tout if m.get("final_distance") is not None and m["final_distance"] <= 0.5]
    L += ["", "Reading the table: the paper's guidance commands (v, omega) for a vehicle that follows them at once. "
          f"On the hull the yaw rate saturates (largest |r| of a still-water run, median over them: {_f(_median(m.get('max_abs_yaw_rate') for m in still))} rad/s; the propellers are at a limit for a median {_f(sat_p, '.0f')} s of a run) while the "
          f"turn branches command up to {_f(max(m.get('max_abs_omega') or 0.0 for m in still))} rad/s (either method, still water), so runs that need a sharp turn "
          "near an obstacle or at the target overshoot and circle until t_max: a finding about the guidance on a "
          "real hull, not tuned away (no gain of the paper was changed). The speed law slows the vehicle as it "
          "nears P_T, so a current stronger than the commanded speed there holds the hull off the target "
          f"({len(near)} of the {len(tout)} timeouts under current end within 0.5 m of P_T, median "
          f"{_f(_median(m['final_distance'] for m in near), '.2f')} m); a following current pushes it onto the obstacle before the "
          "field turns it (collisions). The claims compare the methods on the command; only S and the heading's "
          "smoothness depend on what the hull did.", ""]
    return L


if __name__ == "__main__":
    import sys

    from experiments._help import library_module

    sys.exit(library_module(sys.argv[1:], __doc__, "experiments.report_marine"))
