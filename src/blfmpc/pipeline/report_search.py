"""The report section "Table 5's trap: robust or not" and the search's summary sentence, from
results/table5_search/metrics.json (``blfmpc.pipeline.table5_search``). Whether a closed loop
or a flow line escapes is ``blfmpc.analysis.claims``'s rule; this module words and tabulates it.
"""

from __future__ import annotations

import yaml

from blfmpc.analysis.claims import agreement, arrived, at_rest, escapes, flow_escapes
from blfmpc.analysis.report_text import cell, f, sensitivity_sentence
from blfmpc.pipeline.paths import work_tree

ROOT = work_tree()   # the checkout: conf/table5_search.yaml (the order of the alternatives)


# ---------------------------------------------------------------------------------------
# The Table 5 search
# ---------------------------------------------------------------------------------------
def _outcome(m: dict, th: dict) -> str:
    if m["reached"]:
        return "reaches P_T"
    if at_rest(m, th):
        return f"rests {m['final_distance']:.2f} m from P_T" + (" (arrives)" if arrived(m, th) else "")
    return f"{m['status']} at ({m['final_x']:.2f}, {m['final_y']:.2f}), {m['final_distance']:.2f} m from P_T"


def _flow_outcome(fl: dict, th: dict) -> str:
    if fl["status"] == "target":
        return "reaches P_T"
    near = fl.get("end_to_target_equilibrium")
    if fl["status"] == "rest" and near is not None and near < th["rest_tol"]:
        return f"ends at the field's rest point next to P_T, {fl['end_distance']:.2f} m from it"
    what = {"rest": "a rest point of the field", "collision": "a safety set", "length": "the end of its length budget"}
    return f"ends at {what.get(fl['status'], fl['status'])}, ({fl['end_x']:.2f}, {fl['end_y']:.2f}), {fl['end_distance']:.2f} m from P_T"


def _brief(m: dict, th: dict) -> str:
    """A closed-loop run's end in a few words (sweep tables)."""
    if m["reached"]:
        return "reaches P_T"
    return f"{'rests' if at_rest(m, th) else m['status']} {m['final_distance']:.2f} m off"


def _brief_flow(fl: dict, th: dict) -> str:
    if fl["status"] == "target":
        return "reaches P_T"
    near = fl.get("end_to_target_equilibrium")
    word = "rests" if flow_escapes(fl, th) else {"rest": "stalled"}.get(fl["status"], fl["status"])
    return f"{word} {fl['end_distance']:.2f} m off"


def _intervals(values: list[float], flags: list[bool]) -> str:
    """'60-81 escape, 82-110 trapped' style run-length text."""
    out, start = [], 0
    for i in range(1, len(values) + 1):
        if i == len(values) or flags[i] != flags[start]:
            lo, hi = values[start], values[i - 1]
            rng = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
            out.append(f"{rng} {'escapes' if flags[start] else 'trapped'}")
            start = i
    return ", ".join(out)


def _num_items(d: dict) -> list:
    """A sweep's (key, value) pairs in numeric key order (JSON keys are strings, sorted as text)."""
    return sorted(d.items(), key=lambda kv: float(kv[0]))


def _alternatives(S: dict) -> list:
    """The search's alternatives in the order of conf/table5_search.yaml (JSON sorts the keys)."""
    order = [a["key"] for a in yaml.safe_load((ROOT / "conf" / "table5_search.yaml").read_text())["alternatives"]]
    return sorted(S["alternatives"].items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))


def search_summary(S: dict, th: dict) -> str:
    alt = S["alternatives"]["as_printed"]["readings"]
    Kd = dict(_num_items(S["K_o1"]))
    K = [float(k) for k in Kd]
    parts = []
    for rd in alt:
        fl = alt[rd]["flow"]
        parts.append(f"under the {rd} reading the field's flow line from P {_flow_outcome(fl, th)}, and K_o,1 "
                     f"(Table 5: {S['scenario']['obstacles'][0]['K_o']:g}) gives "
                     + _intervals(K, [escapes(v[rd], th) for v in Kd.values()]))
    alts = [a for k, a in _alternatives(S) if k != "as_printed"]
    both = [a["name"] + (" (contradicts the text)" if a["contradicts_text"] else "") for a in alts
            if all(escapes(v, th) for v in a["readings"].values())]
    one = [a["name"] + (" (contradicts the text)" if a["contradicts_text"] else "") + " under "
           + " and ".join(rd for rd, v in a["readings"].items() if escapes(v, th)) for a in alts
           if 0 < sum(escapes(v, th) for v in a["readings"].values()) < len(a["readings"])]
    agree = "; ".join(f"{rd}: {n - len(dis)} of {n}" for rd, (n, dis) in agreement(S, th).items())
    return ("Table 5's trap is a property of the field, not of the controller (a closed-loop run escapes if it reaches "
            "P_T or rests at the field's rest point next to it): " + "; ".join(parts) +
            f". Over every variant of the search the closed loop escapes exactly when the field's flow line does in "
            f"({agree}); the printed field is not a gradient of V, and there the closed loop's heading dynamics can change the outcome" +
            ". Of the other readings a reader may suspect, the closed loop escapes under both readings of Eq. 11 with "
            + ("; ".join(both) if both else "none") + "; under one only with " + ("; ".join(one) if one else "none") + ".")


RADICAL_KEYS = ("radicals_ab", "radicals_ab_sigma", "radicals_a", "radicals_b")


def _radical_paragraph(S: dict, th: dict) -> list[str]:
    """issue 22, item 7: the reading with radicals lost in Table 5's extraction and its knife
    edges, from the search's alternatives (nothing when the search predates them)."""
    alts = S["alternatives"]
    if "radicals_ab" not in alts:
        return []
    a = alts["radicals_ab"]

    def ends(key):
        return "; ".join(f"{rd}: closed loop {_outcome(v['closed'], th)}, rest point next to P_T "
                         f"{f(v['closed'].get('target_equilibrium_offset'), '.1e')} m from it"
                         for rd, v in alts[key]["readings"].items())

    edges = [k for k in RADICAL_KEYS[1:] if k in alts]
    return ["", f"**The radical reading** ({a['name']}: {a['what']}). {a['why']} Under it, {ends('radicals_ab')}. "
            "Its knife edges: " + "; ".join(f"*{alts[k]['name']}*: {ends(k)}" for k in edges) +
            ". It changes no verdict of the claims table: which cells carry radicals is for the PDF to settle.", ""]


def _span(values: list[float], spec: str = ".3f") -> str:
    """'a-b', or 'a' when both ends print the same."""
    lo, hi = format(min(values), spec), format(max(values), spec)
    return lo if lo == hi else f"{lo}-{hi}"


def _escape_distances(Kd: dict, th: dict) -> list[str]:
    """Figure 9's distance (issue 22, item 2): where the K_o,1 sweep's closed loop escapes, how far
    from P_T it ends, and whether it arrives at each stated tolerance."""
    L = []
    for rd in next(iter(Kd.values()), {}):
        esc = [(k, v[rd]["closed"]) for k, v in Kd.items() if escapes(v[rd], th) and not v[rd]["closed"]["reached"]]
        if not esc:
            continue
        d = [m["final_distance"] for _, m in esc]
        near = [k for k, m in esc if m["final_distance"] <= th["arrive_distance"]]
        loose = [k for k, m in esc if m["final_distance"] <= th["arrive_distance_loose"]]
        L.append(f"- Eq. 11 {rd}: where the closed loop escapes without reaching P_T ({len(esc)} values of K_o,1) it "
                 f"rests {_span(d)} m from P_T; it arrives within {th['arrive_distance']} m for "
                 f"{len(near)} of them and within {th['arrive_distance_loose']} m for {len(loose)}.")
    return ([""] + L) if L else []


def search_section(S: dict, th: dict) -> list[str]:
    L = ["## Table 5's trap: robust or not", "",
         "Generated from results/table5_search/metrics.json (`python -m experiments.table5_search`, settings in "
         "conf/table5_search.yaml; figures paper_figures/table5_search_flow.png and table5_search_sweep.png). The "
         "proposed method on Table 5's scenario, under both readings of Eq. (11), changed in one respect at a time. "
         "The flow line follows the guidance direction itself, dp/ds = g/|g| (an ideal heading tracker, "
         f"scipy solve_ivp, ended at |g| < {S['flow_settings']['g_tol']:g} or within "
         f"{S['flow_settings']['goal_tol']:g} m of P_T): where it ends is a property of the field. A closed-loop run "
         f"escapes if it reaches P_T or rests at the field's rest point next to P_T (within {th['rest_tol']} m of it).",
         "", "![Flow lines and closed loops per reading](paper_figures/table5_search_flow.png)", "",
         "![Final distance to P_T over the sweeps](paper_figures/table5_search_sweep.png)", "",
         "### Where the field itself leads", "",
         "| reading | flow line from P | length (m) | closed loop |", "|---|---|---|---|"]
    for rd, v in S["alternatives"]["as_printed"]["readings"].items():
        L.append(f"| {rd} | {_flow_outcome(v['flow'], th)} | {v['flow']['length']:.2f} | {_outcome(v['closed'], th)} |")
    L += ["", "Closed loop and flow line agree on escaping in " + "; ".join(
        f"{n - len(dis)} of {n} variants under the {rd} reading" + (f" (not in: {', '.join(dis)})" if dis else "")
        for rd, (n, dis) in agreement(S, th).items()) + ".", "",
          "### Other readings a reader may suspect", "",
          "| reading | why (not) defensible | contradicts the text | Eq. 11 | flow line | closed loop |",
          "|---|---|---|---|---|---|"]
    for key, a in _alternatives(S):
        for i, (rd, v) in enumerate(a["readings"].items()):
            head = f"**{cell(a['name'])}**: {cell(a['what'])} | {cell(a['why'])} | {f(a['contradicts_text'])}" if i == 0 else " | | "
            L.append(f"| {head} | {rd} | {_flow_outcome(v['flow'], th)} | {_outcome(v['closed'], th)} |")
    L += _radical_paragraph(S, th)
    Kd = dict(_num_items(S["K_o1"]))
    K = [float(k) for k in Kd]
    L += ["", "### Sweep of K_o,1 (obstacle 1's gain; Table 5: "
          f"{S['scenario']['obstacles'][0]['K_o']:g})", ""]
    for rd in S["alternatives"]["as_printed"]["readings"]:
        L.append(f"- Eq. 11 {rd}, closed loop: " + _intervals(K, [escapes(v[rd], th) for v in Kd.values()])
                 + "; flow line: " + _intervals(K, [v[rd]["flow"]["status"] == "target" or
                                                   (v[rd]["flow"].get("end_to_target_equilibrium") or 1.0) < th["rest_tol"]
                                                   for v in Kd.values()]) + ".")
    L += _escape_distances(Kd, th)
    L += ["", "Cells: how the run ends and its distance to P_T; *rests* = at the field's rest point next to P_T "
          "(an escape), *stalled* = at another rest point (trapped).", "",
          "| K_o,1 | " + " | ".join(f"{rd}: closed loop | {rd}: flow line" for rd in S["alternatives"]["as_printed"]["readings"]) + " |",
          "|---|" + "---|---|" * len(S["alternatives"]["as_printed"]["readings"])]
    for k, v in Kd.items():
        L.append(f"| {k} | " + " | ".join(f"{_brief(e['closed'], th)} | {_brief_flow(e['flow'], th)}" for e in v.values()) + " |")
    L += ["", "### Sweep of each sigma_i (Table 5's value times a factor, the others as Table 5)", "",
          "| obstacle | sigma_i | " + " | ".join(f"{rd}: closed loop | {rd}: flow line" for rd in S["alternatives"]["as_printed"]["readings"]) + " |",
          "|---|---|" + "---|---|" * len(S["alternatives"]["as_printed"]["readings"])]
    for j, sw in S["sigma"].items():
        for fac, e in _num_items(sw):
            L.append(f"| {j} | {e['sigma']:.4g} (x {fac}) | " + " | ".join(
                f"{_brief(x['closed'], th)} | {_brief_flow(x['flow'], th)}" for x in e["readings"].values()) + " |")
    L.append("")
    L += _search_stability(S)
    return L


def _search_stability(S: dict) -> list[str]:
    """issue 18: which closed loops of the search were probed, and which are rounding-sensitive."""
    plan = S.get("stability_probe")
    if not plan or not plan.get("draws"):
        return []
    runs = [(f"{a['name']} ({rd})", e["closed"]) for _, a in _alternatives(S) for rd, e in a["readings"].items()]
    runs += [(f"K_o,1 = {k} ({rd})", e["closed"]) for k, v in _num_items(S["K_o1"]) for rd, e in v.items()]
    runs += [(f"sigma_{j} x {fac} ({rd})", x["closed"]) for j, sw in S["sigma"].items() for fac, e in _num_items(sw)
             for rd, x in e["readings"].items()]
    probed = [r for r in runs if "stability" in r[1]]
    L = [f"Stability probe: {len(probed)} of {len(runs)} closed loops ({plan['draws']} perturbed reruns each: every "
         f"alternative, K_o,1 in {{{', '.join(f'{k:g}' for k in plan['K_o1'])}}}, sigma factors "
         f"{{{', '.join(f'{x:g}' for x in plan['sigma_factors'])}}}); {plan['note']}.", ""]
    return L + sensitivity_sentence(probed, "this search")
