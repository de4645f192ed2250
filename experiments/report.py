"""Write ``REPLICATION.md`` from ``results/*/metrics.json`` and
``results/interpretations/metrics.json``: every number of ours in the report comes from those
files (the paper's numbers are quoted from its text). ``python -m experiments.report``.

Verdict rules are stated next to each claim and applied in code here, never by hand.
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import
    from blfmpc import guard as _guard

    _guard.install()

import sys

from experiments.interpretations import load_choices
from experiments.run import ROOT

TABLES = ("table2", "table3", "table4", "table5", "table6", "table7")


def _load(name: str) -> dict:
    from experiments._cli import load_table_metrics

    return load_table_metrics(ROOT / "results", name)


def f(v, spec=".3f") -> str:
    """Format a number, or say it is absent."""
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return format(v, spec)
    return str(v)


def _cell(text: str) -> str:
    """Escape a table cell's pipes so Markdown keeps the columns."""
    return str(text).replace("|", "\\|")


def _st(m: dict) -> str:
    if m["status"] == "reached":
        return f"reached in {m['time_to_goal']:.1f} s"
    return f"**{m['status']}** at {m['duration']:.1f} s, {m['final_distance']:.2f} m from P_T"


def arrived(m: dict) -> bool:
    """A run arrives if it reaches P_T within the goal tolerance, or comes to rest at the
    field's equilibrium next to P_T (within 1 cm of it): the repulsive terms displace that
    point from P_T, so no controller of this field can do better."""
    near = m.get("final_to_target_equilibrium")
    return bool(m["reached"] or (m["status"] == "stalled" and near is not None and near < 0.01))


def _arr(m: dict) -> str:
    if m["reached"]:
        return "reached"
    return "at rest next to P_T" if arrived(m) else f"{m['status']} {m['final_distance']:.2f} m from P_T"


def claims(R: dict, I: dict) -> list[dict]:
    """One dict per claim: claim, paper, ours, verdict, rule, figure."""
    out = []
    t2, t3, t4, t5, t6, t7 = (R[t]["runs"] for t in TABLES)

    # Figure 5
    c = [t2["case1__proposed__exact"], t2["case2__proposed__exact"]]
    ok = all(m["reached"] and m["settle_time_e"] is not None for m in c)
    out.append(dict(
        fig="5", claim="Under the MPC the heading tracks the desired heading and the error tends to zero (Table 2, both cases).",
        paper="error converges to zero in both cases (no number given)",
        ours="; ".join(f"case {i + 1}: {_st(m)}, |e| <= 0.05 rad from t = {f(m['settle_time_e'], '.1f')} s, final |e| = {f(m['final_abs_e_psiG'], '.4f')} rad"
                       for i, m in enumerate(c)),
        verdict="reproduced" if ok else "not reproduced",
        rule="reproduced if both cases reach P_T and |e_psiG| settles within the 0.05 rad band before the end"))

    # Figures 6 and 7
    u, k = t3["case1__proposed_unconstrained__exact"], t3["case1__proposed__exact"]
    v6 = ("reproduced" if k["time_outside_eps"] == 0 and k["tv_e_psiG"] < u["tv_e_psiG"] else
          "partly" if k["time_outside_eps_mpc"] == 0 and k["tv_e_psiG"] < u["tv_e_psiG"] else "not reproduced")
    out.append(dict(
        fig="6", claim="With the constraints the heading error stays inside the |eps| < pi/4 band and fluctuates less than without.",
        paper="6a fluctuates, 6b stays inside the band (no number given)",
        ours=(f"time with |e| > pi/4: {f(u['time_outside_eps'], '.2f')} s without, {f(k['time_outside_eps'], '.2f')} s with constraints "
              f"(in the MPC branch: {f(u['time_outside_eps_mpc'], '.2f')} / {f(k['time_outside_eps_mpc'], '.2f')} s); "
              f"total variation of e: {f(u['tv_e_psiG'], '.2f')} vs {f(k['tv_e_psiG'], '.2f')} rad; "
              f"max |e| {f(u['max_abs_e_psiG'])} vs {f(k['max_abs_e_psiG'])} rad (the initial error)"),
        verdict=v6,
        rule="reproduced if |e| never leaves the band with constraints and fluctuates less; partly if it leaves it only outside the MPC branch (e.g. the initial error)"))
    v7 = ("reproduced" if k["time_outside_omega"] == 0 and u["time_outside_omega"] > 0 else
          "partly" if k["time_outside_omega_mpc"] == 0 and u["time_outside_omega"] > 0 else "not reproduced")
    out.append(dict(
        fig="7", claim="With the constraints |omega| stays within 0.5 rad/s; without them it takes excessive values.",
        paper="7b limited to the band, 7a not (no number given)",
        ours=(f"max |omega| {f(u['max_abs_omega'], '.2f')} without vs {f(k['max_abs_omega'], '.2f')} rad/s with constraints; "
              f"time with |omega| > 0.5: {f(u['time_outside_omega'], '.2f')} vs {f(k['time_outside_omega'], '.2f')} s "
              f"(in the MPC branch: {f(u['time_outside_omega_mpc'], '.2f')} vs {f(k['time_outside_omega_mpc'], '.2f')} s)"),
        verdict=v7,
        rule="reproduced if |omega| <= 0.5 throughout with constraints; partly if only in the MPC branch (the stop-and-turn branch of Eq. 10 is not bounded)"))

    m = t4["case1__proposed__exact"]
    out.append(dict(
        fig="8", claim="A single elliptical obstacle is avoided and the target reached.",
        paper="collision-free, smooth, reaches P_T",
        ours=f"{_st(m)}; min d_e - R_o = {f(m['clearance_de'])}, {f(m['clearance_m'])} m from the safety ellipse; path {f(m['path_length'], '.2f')} m",
        verdict="reproduced" if m["reached"] and m["clearance_de"] > 0 else "not reproduced",
        rule="reproduced if P_T is reached with d_e > R_o throughout"))

    e, p = t5["case1__proposed__exact"], t5["case1__proposed__printed"]
    out.append(dict(
        fig="9", claim="Among the four obstacles of Table 5 the vehicle reaches the target along a smooth path.",
        paper="reaches P_T = (9, 10)",
        ours=(f"Eq. 11 exact: {_st(e)}; printed: {_st(p)}. The field's resting point next to P_T is "
              f"{f(e['target_equilibrium_offset'])} m (exact) / {f(p['target_equilibrium_offset'])} m (printed) from P_T"),
        verdict="reproduced" if arrived(e) else ("partly" if arrived(p) else "not reproduced"),
        rule="reproduced if the run arrives (reaches P_T within the goal tolerance, or comes to rest at the field's "
             "equilibrium next to P_T, which the repulsive terms displace from it) under our default reading (exact); "
             "partly if only under the printed one"))

    pr, bl = t6["case1__proposed__exact"], t6["case1__baseline__exact"]
    circ = I["equivalent_circle"]["variants"]
    alt = {name: var["tables"]["table6"] for name, var in circ.items()}

    def less_conservative(runs):
        a, b = runs["case1__proposed__exact"], runs["case1__baseline__exact"]
        return (a["reached"] and b["reached"] and a["path_length"] < b["path_length"]
                and a["clearance_rect_m"] < b["clearance_rect_m"])

    holds = {name: less_conservative(runs) for name, runs in alt.items()}
    default_ok = less_conservative({"case1__proposed__exact": pr, "case1__baseline__exact": bl})
    alt_text = "; ".join(
        f"{name}: path {f(runs['case1__baseline__exact']['path_length'], '.2f')} m, rectangle "
        f"{f(runs['case1__baseline__exact']['clearance_rect_m'], '.2f')} m" for name, runs in alt.items()
        if str(name) != str(I["equivalent_circle"]["default"]))
    conservatism = "reproduced" if default_ok and all(holds.values()) else ("partly" if default_ok else "not reproduced")
    out.append(dict(
        fig="10", claim="The equivalent ellipse is less conservative than the equivalent circle around the same rectangle.",
        paper="ellipse path hugs the rectangle more closely (no number given)",
        ours=(f"path {f(pr['path_length'], '.2f')} m (ellipse) vs {f(bl['path_length'], '.2f')} m (circle, [11]); closest approach to the "
              f"rectangle {f(pr['clearance_rect_m'], '.2f')} m vs {f(bl['clearance_rect_m'], '.2f')} m; {_st(pr)} / {_st(bl)}. "
              f"Other circle constructions for [11]: {alt_text}"),
        verdict=conservatism,
        rule="reproduced if both reach P_T and the ellipse run is both shorter and closer to the rectangle, under the "
             "default circle construction and every alternative of the interpretation section; partly if only under the default"))

    ds = (pr["settle_time_e"] - bl["settle_time_e"]) if None not in (pr["settle_time_e"], bl["settle_time_e"]) else None
    slower = ds is not None and ds > 0
    smoother = pr["tv_e_psiG"] < bl["tv_e_psiG"]
    out.append(dict(
        fig="11", claim="The proposed heading error converges about 5 s later than [11]'s but fluctuates much less.",
        paper="about 5 s slower, smaller fluctuation",
        ours=(f"|e| <= 0.05 rad from {f(pr['settle_time_e'], '.1f')} s (proposed) vs {f(bl['settle_time_e'], '.1f')} s ([11]), difference "
              f"{f(ds, '+.1f')} s; total variation of e {f(pr['tv_e_psiG'], '.2f')} vs {f(bl['tv_e_psiG'], '.2f')} rad"),
        verdict="reproduced" if slower and smoother else ("partly" if smoother else "not reproduced"),
        rule="the claimed benefit is the smaller fluctuation: reproduced if the proposed error has the smaller total "
             "variation and settles later, partly if only the smaller variation holds, not reproduced if it does not"))
    gentle = pr["tv_omega"] < bl["tv_omega"] and pr["max_abs_omega"] < bl["max_abs_omega"]
    out.append(dict(
        fig="12", claim="The proposed angular velocity is gentler, without the sharp spikes of [11].",
        paper="no sharp fluctuations (no number given)",
        ours=f"max |omega| {f(pr['max_abs_omega'], '.2f')} vs {f(bl['max_abs_omega'], '.2f')} rad/s; total variation {f(pr['tv_omega'], '.1f')} vs {f(bl['tv_omega'], '.1f')} rad/s",
        verdict="reproduced" if gentle else "not reproduced",
        rule="reproduced if both the peak and the total variation of omega are lower for the proposed method"))

    rows = [(rd, t5[f"case1__proposed__{rd}"], t5[f"case1__baseline__{rd}"]) for rd in ("exact", "printed")]
    _, a, b = rows[0]
    if arrived(a) and arrived(b):
        v13 = ("reproduced" if a["S_rest"] < b["S_rest"] and abs(a["S_rest"] - 0.85) <= 0.3 else
               "partly" if a["S_rest"] < b["S_rest"] else "not reproduced")
    else:
        v13 = "not checkable"
    out.append(dict(
        fig="13", claim="The potential-energy index S of the proposed method is lower than [11]'s (Table 5), which the paper reads as superiority.",
        paper="S about 0.8 (proposed) vs about 0.7 ([11]); conclusion: about 0.9. The paper's own numbers put the proposed method higher.",
        ours="; ".join(f"Eq. 11 {rd}: S at rest = {f(x['S_rest'], '.2f')} (proposed, {_arr(x)}) vs {f(y['S_rest'], '.2f')} ([11], {_arr(y)})"
                       for rd, x, y in rows),
        verdict=v13,
        rule="S is compared when each vehicle comes to rest (at P_T or at the field's equilibrium next to it), so that "
             "where a run is cut does not decide it; reproduced if under the default reading both arrive, S is lower "
             "for the proposed method and within 0.3 of the paper's 0.85; partly if only lower; not checkable if a run "
             "does not arrive"))

    cases = [(c, t7[f"{c}__proposed__exact"], t7[f"{c}__baseline__exact"]) for c in ("case1", "case2")]
    close = all(abs(a["S_final"] - 1.0) <= 0.3 and 3.0 <= b["S_final"] <= 4.0 for _, a, b in cases)
    lower = all(a["S_final"] < b["S_final"] - 0.5 for _, a, b in cases)
    out.append(dict(
        fig="14", claim="At a 1 s simulation step, S stays about 1 for the proposed method and 3-4 for [11] (Table 7, two cases).",
        paper="about 1 vs 3-4 ('fluctuating', which a running log-integral cannot do)",
        ours="; ".join(f"{c}: S = {f(a['S_final'], '.2f')} (proposed, {_st(a)}) vs {f(b['S_final'], '.2f')} ([11], {_st(b)})" for c, a, b in cases),
        verdict="reproduced" if close else ("partly" if lower else "not reproduced"),
        rule="both methods run the same 200 s, so S is comparable: reproduced if every proposed S is within 0.3 of 1 and "
             "every [11] S in [3, 4]; partly if proposed is lower by more than 0.5 in both cases; other readings of the "
             "1 s step and of S are in the interpretation section"))

    fine = I["table7_step"]["variants"]["max_step_variable"]["tables"]["table7"]
    # Table 7 case 1 is Table 6's scenario, so only case 2 adds a comparison
    omega_cmp = [("Table 6", pr, bl), ("Table 7 case2 at 0.01 s", fine["case2__proposed__exact"], fine["case2__baseline__exact"])]
    holds_all = all(a["time_outside_omega"] == 0 and b["time_outside_omega"] > 0 for _, a, b in omega_cmp)
    holds_mpc = all(a["time_outside_omega_mpc"] == 0 and b["time_outside_omega"] > 0 for _, a, b in omega_cmp)
    out.append(dict(
        fig="Table 8", claim="Input constraints: the proposed method has them, [11] does not.",
        paper="yes / no",
        ours="; ".join(f"{name}: time with |omega| > 0.5 rad/s {f(a['time_outside_omega'], '.2f')} s (proposed; "
                       f"{f(a['time_outside_omega_mpc'], '.2f')} s in the MPC branch) vs {f(b['time_outside_omega'], '.2f')} s ([11]), "
                       f"max |omega| {f(a['max_abs_omega'], '.2f')} vs {f(b['max_abs_omega'], '.2f')} rad/s" for name, a, b in omega_cmp),
        verdict="reproduced" if holds_all else ("partly" if holds_mpc else "not reproduced"),
        rule="on every scenario where both methods reach P_T: reproduced if the proposed method never exceeds the bound and "
             "[11] does; partly if the proposed method exceeds it only outside the MPC branch (the stop-and-turn branch) and [11] exceeds it"))
    out.append(dict(
        fig="Table 8", claim="State (heading-error) constraints: the proposed method has them, [11] does not.",
        paper="yes / no",
        ours=f"Table 6: time with |e| > pi/4 {f(pr['time_outside_eps'], '.2f')} s (proposed) vs {f(bl['time_outside_eps'], '.2f')} s ([11])",
        verdict="reproduced" if pr["time_outside_eps"] < bl["time_outside_eps"] else "not reproduced",
        rule="reproduced if the proposed method spends less time outside the band than [11]; both switch to turning "
             "outside it (Eq. 10's gate is shared), so the difference can only come from the MPC"))
    s_cmp = [("Table 5 printed", t5["case1__proposed__printed"], t5["case1__baseline__printed"]),
             ("Table 5 exact", t5["case1__proposed__exact"], t5["case1__baseline__exact"]),
             ("Table 6 (= Table 7 case 1 at 0.01 s)", pr, bl),
             ("Table 7 case2 at 0.01 s", fine["case2__proposed__exact"], fine["case2__baseline__exact"])]
    s_cmp = [(n, a, b) for n, a, b in s_cmp if arrived(a) and arrived(b)]
    lower = [a["S_rest"] < b["S_rest"] for _, a, b in s_cmp]
    out.append(dict(
        fig="Table 8", claim="Potential energy S: small for the proposed method, big for [11].",
        paper="small / big",
        ours="; ".join(f"{n}: S at rest {f(a['S_rest'], '.2f')} vs {f(b['S_rest'], '.2f')}" for n, a, b in s_cmp),
        verdict="not checkable" if not s_cmp else ("reproduced" if all(lower) else ("partly" if any(lower) else "not reproduced")),
        rule="over every scenario where both methods arrive (the Table 5 and 7 scenarios on which the paper measures S, "
             "and Table 6): reproduced if S is lower for the proposed method in all, partly if in some"))
    out.append(dict(
        fig="Table 8", claim="Obstacle conservatism: weak for the ellipse, strong for the circle.",
        paper="weak / strong",
        ours=f"see the Figure 10 row: closest approach to the rectangle {f(pr['clearance_rect_m'], '.2f')} vs {f(bl['clearance_rect_m'], '.2f')} m",
        verdict=conservatism,
        rule="as for Figure 10"))

    allruns = [(t, rid, m) for t in TABLES for rid, m in R[t]["runs"].items()]
    premise = [(t, rid, m) for t, rid, m in allruns if m.get("theorem1_condition")]
    half = [(t, rid, m) for t, rid, m in premise if m.get("theorem1_condition_half")]
    coll = [f"{t}/{rid}" for t, rid, m in premise if m["status"] == "collision"]
    fine_step = [m for t, rid, m in premise if m["reading"] == "exact" and t != "table7"]
    dv_exact = max((m["max_dV"] for m in fine_step), default=None)
    printed = [m for t, rid, m in allruns if m["reading"] == "printed"]
    printed += [m for runs in I["eq11_reading"]["variants"]["printed"]["tables"].values() for m in runs.values()]
    dv_printed = max((m["max_dV"] for m in printed), default=None)
    uncovered = [f"{t}/{rid}" for t, rid, m in allruns if not m.get("theorem1_condition")]
    out.append(dict(
        fig="Thm. 1", claim="With V non-increasing and V(0) < min K_o, no collision occurs.",
        paper="proof",
        ours=(f"{len(premise)} of {len(allruns)} runs meet V(0) < min K_o ({len(half)} also V(0) < min K_o / 2, the bound "
              f"with Eq. 4's 1/2); collisions among them: {', '.join(coll) if coll else 'none'}; largest step increase of V "
              f"among them at the 0.01 s step: {f(dv_exact, '.2e')} (Eq. 11 exact); with the printed reading (not a "
              f"gradient field) V rises by up to {f(dv_printed, '.2e')} per step. Runs outside the premise (no guarantee; "
              f"none collides either): {', '.join(uncovered)}"),
        verdict=("not checkable" if not premise else
                 "reproduced" if not coll and dv_exact is not None and dv_exact <= 1e-6 else "not reproduced"),
        rule="checked only on runs that meet the theorem's premise V(0) < min K_o: reproduced if none collides and V "
             "never rises by more than 1e-6 in one step under the exact reading"))
    near = [(t, rid, m) for t, rid, m in allruns if m["status"] == "stalled"]
    offsets = [(f"{t}/{m['case']} {'[11]' if m['method'] == 'baseline' else 'proposed'}", m["target_equilibrium_offset"])
               for t, rid, m in allruns if m["reading"] == "exact" and m["method"] != "proposed_unconstrained"
               and m.get("target_equilibrium_offset") is not None]
    out.append(dict(
        fig="Thm. 3", claim="d -> 0: the vehicle reaches the target from any admissible start.",
        paper="proof (with e_xT/e_yT != e_xO/e_yO to exclude local minima)",
        ours=(("runs that stall: " + "; ".join(f"{t}/{rid} at {m['final_distance']:.2f} m" for t, rid, m in near) + ". ")
              if near else "every run reached P_T. ")
             + "Distance from P_T to the field's equilibrium next to it (exact reading; d -> 0 needs 0): "
             + ", ".join(f"{t} {f(o, '.3f')} m" for t, o in offsets),
        verdict="reproduced" if not near and all(o < 1e-6 for _, o in offsets) else "not reproduced",
        rule="reproduced if no run stalls and the field vanishes at P_T itself; a stall is a stable equilibrium of the "
             "guidance field away from P_T"))
    return out


def findings(R: dict, I: dict) -> list[str]:
    """Observations the claims table does not carry, each stated from the metrics."""
    L = ["## Findings behind the verdicts", ""]
    allruns = [(t, rid, m) for t in TABLES for rid, m in R[t]["runs"].items()]
    for t, rid, m in allruns:
        if m["status"] == "stalled":
            field_word = "V" if m["reading"] == "exact" else "the printed guidance field (not a gradient of V)"
            if arrived(m):
                L.append(f"- {t}/{rid} comes to rest at the field's equilibrium next to P_T, ({m['final_x']:.2f}, "
                         f"{m['final_y']:.2f}) m, {m['final_distance']:.2f} m from P_T: the repulsive terms do not vanish "
                         f"at P_T, so the minimum of {field_word} sits off the target.")
            else:
                what = ("a local minimum of V between obstacles" if m["reading"] == "exact" else
                        "a stable equilibrium of the printed guidance field (not a gradient of V)")
                L.append(f"- {t}/{rid} is trapped at ({m['final_x']:.2f}, {m['final_y']:.2f}) m, {m['final_distance']:.2f} m "
                         f"from P_T, where the guidance vector has shrunk to d_G = {m['final_d_G']:.1e}: {what}, "
                         f"away from the target.")
    fb = sum(m["mpc_fallbacks"] for _, _, m in allruns)
    sb = I["slack_bound"]["variants"]
    fb_unb = sum(m.get("mpc_fallbacks", 0) for runs in sb["unbounded"]["tables"].values() for m in runs.values())
    fb_10 = sum(m.get("mpc_fallbacks", 0) for runs in sb["10"]["tables"].values() for m in runs.values())
    L.append(f"- With the slack bounded by kappa_max = 10 the QP is infeasible at some steps (when omega_G is large "
             f"the bound on omega cannot keep the predicted error inside pi/4 + 10): {fb} solves fell back to the "
             f"outer-branch correction over all paper tables; on the slack-bound variant tables {fb_10} with the bound "
             f"and {fb_unb} without it.")
    c1p, c1b = R["table7"]["runs"]["case1__proposed__exact"], R["table7"]["runs"]["case1__baseline__exact"]
    L.append(f"- Table 7 at a 1 s step: in case 1 the proposed method covers {c1p['path_length']:.2f} m and [11] "
             f"{c1b['path_length']:.2f} m in {c1p['duration']:.0f} s; both stay in the stop-and-turn branch, where "
             f"omega = omega_G - K_w tanh(e) with K_w = 5 over 1 s overshoots the heading error every step, so "
             f"their S ({c1p['S_final']:.2f} and {c1b['S_final']:.2f}) measures spinning in place, not the controllers' merit.")
    mx = I["table7_step"]["variants"]["max_step_variable"]["tables"]["table7"]
    L.append("- Read as the maximum step of a variable-step solver (a 0.01 s step), Table 7 gives " + "; ".join(
        f"{c}: S = {mx[f'{c}__proposed__exact']['S_final']:.2f} (proposed) vs {mx[f'{c}__baseline__exact']['S_final']:.2f} ([11])"
        for c in ("case1", "case2")) + ".")
    L.append("")
    return L


def s_section(R: dict) -> list[str]:
    """The S definition choice, measured on every run of the paper tables."""
    L = ["## The potential-energy index S: three readings", "",
         "Section 4.2.2 defines S as ln of the integral of (e^2 + v^2 + omega^2)/2 from 0 to infinity. We plot the "
         "running value S(t) (Figures 13, 14) and report S_final (over the whole run) and S at rest (when the "
         "vehicle reaches P_T or comes to rest next to it, so that when a stalled run is cut does not count). The "
         "paper also says [11]'s S 'fluctuates within 3-4', which a running log-integral cannot do; the only "
         "reading that can is an instantaneous ln((e^2 + v^2 + omega^2)/2), whose median over the run is the last column.",
         "", "| table | run | status | S_final | S at rest | median of instantaneous S |", "|---|---|---|---|---|---|"]
    for t in ("table5", "table6", "table7"):
        for rid, m in R[t]["runs"].items():
            L.append(f"| {t} | {rid} | {m['status']} | {f(m['S_final'])} | {f(m.get('S_rest'))} | {f(m.get('S_inst_median'))} |")
    L.append("")
    return L


def interpretation_section(I: dict) -> list[str]:
    lines = ["## Interpretation choices and their measured effect", "",
             "Each choice below is one where the paper is open. The default is what the figures above use; every "
             "alternative was run on the listed tables (`python -m experiments.interpretations`, variants in "
             "`conf/interpretations.yaml`). Columns: status, time to goal (s), path (m), closest approach to the "
             "physical rectangle (m), max abs(omega) (rad/s), time with abs(omega) > 0.5 (s), S, total variation of "
             "omega (rad/s), MPC solves replaced by the fallback.", ""]
    order = [c["key"] for c in load_choices()]
    for key in sorted(I, key=lambda k: order.index(k) if k in order else len(order)):
        ch = I[key]
        lines += [f"### {ch['question']}", "", f"Default: **{ch['default']}**. Why: {ch['why']}", "",
                  "| variant | table / run | status | t_goal | path | rect clr | max abs w | t(abs w>0.5) | S | TV(w) | fallbacks |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, var in ch["variants"].items():
            tag = f"**{name}**" if str(name) == str(ch["default"]) else str(name)
            for table, runs in var["tables"].items():
                for rid, m in runs.items():
                    lines.append(f"| {tag} | {table} / {rid} | {m['status']} | {f(m.get('time_to_goal'), '.2f')} | "
                                 f"{f(m.get('path_length'), '.2f')} | {f(m.get('clearance_rect_m'), '.2f')} | "
                                 f"{f(m.get('max_abs_omega'), '.2f')} | {f(m.get('time_outside_omega'), '.2f')} | "
                                 f"{f(m.get('S_final'), '.3f')} | {f(m.get('tv_omega'), '.1f')} | {f(m.get('mpc_fallbacks'), 'd')} |")
        lines.append("")
    return lines


def render(R: dict, I: dict) -> str:
    cl = claims(R, I)
    counts = {v: sum(c["verdict"] == v for c in cl) for v in ("reproduced", "partly", "not reproduced", "not checkable")}
    L = ["# Replication report: Zhang, Ding, Du (2024), elliptical Gaussian BLF + MPC heading control", "",
         "<!-- Generated by `python -m experiments.report` (the `report` stage of dvc.yaml) from results/*/metrics.json. Do not edit by hand. -->",
         "",
         f"Claims checked: {len(cl)}; reproduced {counts['reproduced']}, partly {counts['partly']}, not reproduced "
         f"{counts['not reproduced']}, not checkable {counts['not checkable']}. "
         "Our numbers come from the committed metrics; the paper's are quoted from its text (it gives few). "
         "Unless a row says otherwise: Eq. (11) exact, forward Euler at 0.01 s, MPC solved at every step, goal tolerance 0.05 m.",
         "",
         "| # | Claim (our words) | Paper | Ours | Verdict | Figure |", "|---|---|---|---|---|---|"]
    for c in cl:
        figlink = f"[fig{int(c['fig']):02d}](paper_figures/fig{int(c['fig']):02d}.png)" if c["fig"].isdigit() else "-"
        cells = [_cell(c[k]) for k in ("claim", "paper", "ours")]
        L.append(f"| {c['fig']} | {' | '.join(cells)} | **{c['verdict']}** | {figlink} |")
    L += ["", "### Verdict rules", ""]
    L += [f"- {c['fig']}: {c['rule']}." for c in cl]
    L += ["", "## All runs of the paper tables", "",
          "| table | run | status | t_goal (s) | final dist (m) | path (m) | min d_e - R_o | clearance (m) | max abs e (rad) | max abs w (rad/s) | S | MPC fallbacks |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for t in TABLES:
        for rid, m in R[t]["runs"].items():
            L.append(f"| {t} | {rid} | {m['status']} | {f(m['time_to_goal'], '.2f')} | {f(m['final_distance'], '.3f')} | "
                     f"{f(m['path_length'], '.2f')} | {f(m.get('clearance_de'))} | {f(m.get('clearance_m'))} | "
                     f"{f(m['max_abs_e_psiG'])} | {f(m['max_abs_omega'], '.2f')} | {f(m['S_final'])} | {m['mpc_fallbacks']} |")
        for case, pairs in R[t].get("notes", {}).get("overlaps", {}).items():
            L.append(f"| {t} | note | obstacles {pairs} of {case} overlap | | | | | | | | | |")
    L.append("")
    L += ["Clearances (min d_e - R_o and the metric distance) are measured against each run's own obstacles: "
          "the ellipses for the proposed method, the equivalent circles for [11]; the physical rectangles are "
          "common to both (see the Figure 10 row).", ""]
    L += findings(R, I)
    L += s_section(R)
    L += interpretation_section(I)
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    from blfmpc.io import atomic_write_text
    from experiments._cli import EXIT_CONFIG, parse_no_args, report

    if (code := parse_no_args("experiments.report", __doc__, argv)) is not None:
        return code
    from blfmpc.io import OutputError

    try:
        R = {t: _load(t) for t in TABLES}
        I = _load("interpretations")
        text = render(R, I)
    except OutputError as exc:
        return report(exc)
    except (KeyError, TypeError, ValueError) as exc:  # a metrics file that loads but lacks what the report reads
        print(f"error: results/*/metrics.json: missing or malformed entry ({type(exc).__name__}: {exc}); "
              f"rerun `dvc repro`", file=sys.stderr)
        return EXIT_CONFIG
    except OSError as exc:
        return report(exc)
    try:
        atomic_write_text(ROOT / "REPLICATION.md", text)
    except OSError as exc:
        return report(exc)
    print("wrote REPLICATION.md")
    return 0


if __name__ == "__main__":
    _guard.entry(main)
