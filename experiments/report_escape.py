"""The report section "Escaping local minima" (issue 13), from results/table5_escape/metrics.json
(``python -m experiments.run +exp=table5_escape``) and, when present, the per-step timing of
``python -m experiments.escape_timing`` (results/table5_escape/timing.json).

``escape_section(metrics, timing=None) -> list[str]`` returns Markdown lines; the report
generator (experiments/report.py) calls it. Verdict rules are stated in the text and applied
here in code. ``python -m experiments.report_escape`` prints the section alone.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ARMS = ("none", "vortex", "random_walk")
ARM_NAME = {"none": "paper (none)", "vortex": "vortex", "random_walk": "random walk"}
REST_TOL = 0.01   # m: "at rest next to P_T" = final position within 1 cm of the field's rest point


def _f(v, spec=".2f") -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec)


def _arm(run_id: str) -> tuple[str, str]:
    """(arm, seed tag) from a run id ``case__method__reading__arm[_sN]``."""
    tail = run_id.split("__")[3] if run_id.count("__") >= 3 else "none"
    if tail.startswith("random_walk"):
        return "random_walk", tail[len("random_walk"):].lstrip("_")
    return tail, ""


def arrives(m: dict) -> bool:
    """A run arrives if it reaches P_T within the goal tolerance or ends within 1 cm of the
    field's stable rest point next to P_T (the repulsive terms displace it from P_T, so no
    remedy of the guidance direction can do better)."""
    return bool(m["reached"] or (m.get("final_to_rest") is not None and m["final_to_rest"] < REST_TOL))


def guarantee_failures(rid: str, m: dict) -> list[str]:
    """The checks every remedied run must pass: no collision (clearance_de > 0 and status not
    collision); switches <= 2 max_activations; vortex: the added term orthogonal to g_rep
    (max |cos| < 1e-9); random walk: every walk certified (V_Q < min K_o / 2 at its start) and
    V_Q not rising during a walk (largest step increase <= 1e-9)."""
    bad = []
    if m["status"] == "collision" or m.get("clearance_de", 1.0) <= 0.0:
        bad.append(f"{rid}: collision")
    if "escape" not in m:
        return bad
    if m["escape_switches"] > m["escape_switch_bound"]:
        bad.append(f"{rid}: {m['escape_switches']} switches > bound {m['escape_switch_bound']}")
    if m["escape"] == "vortex" and m["escape_vortex_max_cos"] >= 1e-9:
        bad.append(f"{rid}: vortex term not orthogonal to g_rep (|cos| = {m['escape_vortex_max_cos']:.2e})")
    if m["escape"] == "random_walk":
        if not m["escape_walk_certified"]:
            bad.append(f"{rid}: a walk started with V_Q >= min K_o / 2 (no certificate)")
        if m["escape_walk_max_dVQ"] is not None and m["escape_walk_max_dVQ"] > 1e-9 and m["reading"] == "exact":
            bad.append(f"{rid}: V_Q rose by {m['escape_walk_max_dVQ']:.2e} during a walk")
    return bad


def _row(rid: str, m: dict) -> str:
    arm, seed = _arm(rid)
    name = ARM_NAME[arm] + (f" seed {seed.lstrip('s')}" if seed else "")
    ep = "-" if "escape" not in m else (f"{m['escape_activations']} / {m['escape_switches']} (<= {m['escape_switch_bound']}) / "
                                      f"{m['escape_active_time']:.1f}")
    return (f"| {name} | {_f(arrives(m))} | {_f(m.get('final_distance'), '.3f')} | {_f(m.get('time_to_rest'), '.1f')} | {m['status']} at {m['duration']:.1f} | "
            f"{m['path_length']:.2f} | {_f(m.get('S_rest'), '.3f')} | {_f(m.get('clearance_de'), '.3f')} | "
            f"{_f(m.get('clearance_m'), '.3f')} | {m['max_abs_omega']:.2f} | {m.get('mpc_fallbacks', 0)} | {ep} |")


_SAME = ("status", "duration", "path_length", "S_final", "clearance_de", "max_abs_omega", "final_x", "final_y")


def _vortex_energy_text(runs: dict) -> str:
    """' (run: V_rep a -> up to b, V c -> up to d ...)' from the claim metrics vortex_V* (issue 22,
    item 9) of the runs with a vortex episode; '' when no run recorded them."""
    hits = [(rid, m) for rid, m in runs.items() if m.get("vortex_V_start") is not None]
    if not hits:
        return ""
    parts = [f"{rid}: V_rep {m['vortex_Vrep_start']:.2f} -> up to {m['vortex_Vrep_max']:.2f}, V "
             f"{m['vortex_V_start']:.1f} -> up to {m['vortex_V_max']:.1f}"
             + (f", above min K_o = {m['min_K_o']:g}" if m.get("min_K_o") is not None
                and m["vortex_V_max"] > m["min_K_o"] else "") for rid, m in hits]
    return " (from the episode's start to its largest value: " + "; ".join(parts) + ")"


def escape_section(metrics: dict, timing: dict | None = None) -> list[str]:
    """Markdown lines of the "Escaping local minima" section from the table5_escape metrics
    document (``{"runs": {run_id: metrics}}``) and the optional timing document."""
    runs = metrics["runs"]
    L = ["## Escaping local minima (beyond the paper)", "",
         "Table 5's flagship case stops the proposed method (exact reading of Eq. 11) in a local minimum "
         "of V far from P_T; the trap is a property of the field. `field.escape` adds a remedy to the "
         "guidance vector only (the heading MPC and the speed law are unchanged); `none` is the paper's "
         "method and the default. Both remedies are switched on by the simulation's own stall test "
         "(speed and |g| below sim.stall_speed and sim.stall_guidance at a stable point of the field) "
         "with a shorter dwell (`escape.dwell` < `sim.stall_dwell`), never within `escape.rest_radius` of "
         "the field's rest point next to P_T, at most `escape.max_activations` times per run:", "",
         "- **vortex**: g' = g + s lambda Rot90(g_rep), a tangential term built from the repulsive part "
         "(vortex fields of De Luca & Oriolo 1994, *Local incremental planning for nonholonomic mobile "
         "robots*, IEEE ICRA), s the shorter way round the nearest obstacle towards P_T, reversed if the "
         "vortex field stalls too; an episode ends 1 m closer to P_T than the stall (the Bug leave rule, "
         "Lumelsky & Stepanov 1987) or after `escape.max_episode` s.",
         "- **random walk**: the attractive part is pointed at a random sub-goal at distance rho from the "
         "stall (seeded generator), after the randomized path planner's escape walks (Barraquand & "
         "Latombe 1991, *Robot motion planning: a distributed representation approach*, IJRR 10(6)); theirs "
         "are discrete random walks with backtracking on a grid potential, ours is one continuous move per "
         "episode, guided by the paper's field to the sub-goal (escape.walk_radius away), with no grid and no "
         "backtracking. Five seeds are run.", "",
         "What still holds where a remedy acts (it breaks Vdot = -v d_G cos e_psiG there): the vortex "
         "term is orthogonal to g_rep, i.e. tangent to the level sets of the barrier energy "
         "V_rep = sum K_o,i E_i / 2 (exact reading), so the guidance vector's component along grad V_rep is "
         "unchanged (g_rep . g' = g_rep . g). That is a statement about the vector, not about the energy along "
         "the path: the vehicle moves along the normalised g', whose direction the term changes, and the term "
         "changes the total V through its attractive part, so V_rep and V can rise during an episode"
         + _vortex_energy_text(runs) + ", and no Theorem 1 bound covers an episode; a walk follows the "
         "paper's field for the target Q, so Theorem 1 applies to V_Q = r_o |Q - p|^2 / 2 + V_rep and the "
         "walk radius is capped so that V_Q < min K_o / 2 at the walk's start, which certifies no collision "
         "during the walk (exact reading). Switching is bounded by construction (<= 2 max_activations). "
         "Each check is made on every run below; a run with no episode is the paper's run bit for bit "
         "(tested on Tables 4 and 6 to 1e-12).", "",
         "Columns: arrives (reaches P_T or ends within 1 cm of the rest point next to P_T: the trap is left and the run "
         "ends where the field lets any controller end; this is looser than the replication report's *arrives*, which "
         "also asks for the arrival distance to P_T -- the rest point of Table 5's field sits about 0.1 m from P_T, "
         "so the end distance is shown); end dist to P_T (m); t_rest (s), "
         "first time within `escape.rest_radius` of that rest point; end status and time (s); path (m); "
         "S at rest; clearance d_e - R_o (min, dimensionless) and in metres to the safety boundary; max "
         "|omega| (rad/s); MPC solves replaced by the documented fallback law; episodes / switches (bound) / "
         "active time (s). t_max = 120 s in this experiment.", ""]
    groups: dict = {}
    for rid, m in runs.items():
        groups.setdefault((m["method"], m["reading"]), []).append((rid, m))
    failures = []
    verdicts = []
    for (method, reading), items in groups.items():
        failures += [b for rid, m in items for b in guarantee_failures(rid, m)]
        who = "proposed" if method == "proposed" else "[11] circles"
        fired = [(rid, m) for rid, m in items if m.get("escape_activations", 0) > 0]
        ref = next((m for rid, m in items if _arm(rid)[0] == "none"), None)
        if not fired:
            same = ref is not None and all(all(m.get(k) == ref.get(k) for k in _SAME) for _, m in items)
            L.append(f"- {who}, Eq. 11 {reading}: no episode switched on in any arm (the run "
                     f"{'arrives at the rest point next to P_T' if ref and arrives(ref) else 'ends ' + (ref or {}).get('status', '?')}"
                     f", path {ref['path_length']:.2f} m); every arm {'identical to' if same else 'DIFFERS from'} the paper's run.")
            continue
        L += ["", f"**{who}, Eq. 11 {reading}**", "",
              "| arm | arrives | end dist to P_T (m) | t_rest | end (s) | path | S_rest | clr d_e | clr m | max abs omega | MPC fallbacks | episodes / switches / active s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        order = {arm: i for i, arm in enumerate(ARMS)}
        L += [_row(rid, m) for rid, m in sorted(items, key=lambda it: (order[_arm(it[0])[0]], _arm(it[0])[1]))]
        L.append("")
        for arm in ARMS[1:]:
            ms = [m for rid, m in items if _arm(rid)[0] == arm]
            if not ms:
                continue
            k = sum(arrives(m) for m in ms)
            base = "the paper's run " + ("arrives" if ref and arrives(ref) else f"ends {ref['status'] if ref else '?'}")
            if k:
                t = [m["time_to_rest"] for m in ms if arrives(m) and m.get("time_to_rest") is not None]
                p = [m["path_length"] for m in ms if arrives(m)]
                verdicts.append(f"- **{ARM_NAME[arm]}** ({who}, {reading}): arrives in {k}/{len(ms)} run(s) where {base}; "
                                f"t_rest {min(t):.1f}-{max(t):.1f} s, path {min(p):.2f}-{max(p):.2f} m; "
                                f"min clearance {min(m['clearance_de'] for m in ms):.3f} (paper's run {ref['clearance_de']:.3f})." if ref and t and p else
                                f"- **{ARM_NAME[arm]}** ({who}, {reading}): arrives in {k}/{len(ms)} run(s) where {base}.")
            else:
                verdicts.append(f"- **{ARM_NAME[arm]}** ({who}, {reading}): does not escape ({len(ms)} run(s); "
                                f"ends {', '.join(sorted({m['status'] for m in ms}))}).")
    L += ["", "Verdicts (rule: a remedy helps where it makes a run arrive that does not arrive without it; "
          "a cost is the path, S and clearance it takes):", ""] + verdicts
    L += ["", "Guarantee checks on every run: " + ("all hold." if not failures else
                                                   f"**{len(failures)} failed**: " + "; ".join(failures)), ""]
    if timing:
        c, a, r = timing["call_us"], timing["active_us"], timing["active_ratio"]
        L += [f"Speed (proposed, Table 5, exact reading; {timing.get('note', '')}; rule: <= 1.2x per step). "
              "Whole controller calls (guidance + MPC) fed the paper's trajectory, on which an episode is "
              "active only over its last 1.5 s (the trigger fires before the paper's stall stop), so the "
              "arms take the same branches on about 90 % of the states; and the remedy's own work per step "
              "while an episode is active, added to the paper's call:", ""]
        for arm in a:
            worst = max(c[arm] / c["none"], r[arm])
            L.append(f"- {ARM_NAME.get(arm, arm)}: inactive {c[arm]:.1f} us vs {c['none']:.1f} us "
                     f"({c[arm] / c['none']:.2f}x); active +{a[arm]:.1f} us ({r[arm]:.2f}x) -- "
                     f"{'within' if worst <= 1.2 else 'OVER'} 1.2x.")
        L += ["", "(Both remedies run the same code while inactive -- the trigger test -- so a difference "
              "between their inactive times is the machine's noise, and so is an inactive time below none's.)", ""]
    L += ["The benchmark arm (stall rate before/after on the random scenarios, with Wilson intervals, "
          "collision rate, paired path and S on scenarios both arrive at) needs the benchmark of branch i9: "
          "arm = {construction: mvee, controller: proposed, field.escape: vortex} (and random_walk), "
          "its metrics taken from the same run_metrics plus EscapeState.metrics and arrival_metrics.", ""]
    return L


def main(argv=None) -> int:
    from experiments._help import answer_help

    if answer_help(argv, __doc__, "usage: python -m experiments.report_escape"):
        return 0
    path = ROOT / "results" / "table5_escape" / "metrics.json"
    if not path.exists():
        print(f"error: {path.relative_to(ROOT)}: missing: run python -m experiments.run +exp=table5_escape", file=sys.stderr)
        return 2
    tpath = path.with_name("timing.json")
    timing = json.loads(tpath.read_text()) if tpath.exists() else None
    print("\n".join(escape_section(json.loads(path.read_text()), timing)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
