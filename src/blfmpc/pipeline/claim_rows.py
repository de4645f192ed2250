"""The rows of the replication report's claims table: for each claim of ``conf/claims.yaml``, the
runs it reads (listed by reference, `resolve`, or chosen by a rule, `select`; a scenario counts
once, `scenario_key`), its verdict (the rule of ``blfmpc.analysis.claims`` it names, applied
with the rounding-sensitive numbers at both ends of their ranges) and what we measured, in words
(`OURS`, one function per claim); then the summaries README.md, REPLICATION.md and the docs'
home page print. ``blfmpc.pipeline.report`` renders the rows.
"""

from __future__ import annotations

import json

import yaml

from blfmpc.analysis.claims import (VERDICT_WORDS, VERDICTS, agreement, at_rest, case_thresholds,
                                    converges_earlier, counts, fine_step, paper_S, stable_verdict, verdict_word)
from blfmpc.analysis.report_text import f
from blfmpc.pipeline.interpretations import load_choices
from blfmpc.pipeline.paths import work_tree
from blfmpc.pipeline.report_search import search_summary

ROOT = work_tree()   # the checkout: conf/exp/*.yaml, conf/config.yaml (the scenarios the runs ran)
TABLES = ("table2", "table3", "table4", "table5", "table6", "table7")


# ---------------------------------------------------------------------------------------
# Run selection
# ---------------------------------------------------------------------------------------
def resolve(ref: str, R: dict, I: dict) -> dict:
    """The metrics of ``[choice=variant:]table/case/method/reading``."""
    source, _, path = ref.rpartition(":")
    table, case, method, reading = path.split("/")
    rid = f"{case}__{method}__{reading}"
    if source:
        choice, variant = source.split("=", 1)
        return I[choice]["variants"][variant]["tables"][table][rid]
    return R[table]["runs"][rid]


def _source_runs(sources: list[str], R: dict, I: dict):
    """(source label, table, run id, metrics) for every run of the named sources."""
    for src in sources:
        if src == "paper":
            for t in TABLES:
                for rid, m in R[t]["runs"].items():
                    yield "", t, rid, m
        else:
            choice, variant = src.split("=", 1)
            for t, runs in I[choice]["variants"][variant]["tables"].items():
                for rid, m in runs.items():
                    yield f"{src}: ", t, rid, m


_SCENARIOS: dict = {}


def _variant_overrides(source: str) -> list[str]:
    """The Hydra overrides of an interpretation variant ``choice=variant`` ([] for the paper tables;
    a marker of its own for a source conf/interpretations.yaml does not list)."""
    if not source:
        return []
    choice, variant = source.split("=", 1)
    ch = next((c for c in load_choices() if c["key"] == choice), None)
    if ch is None or variant not in ch["variants"]:   # not a variant we know: its own scenario, never merged
        return [f"source={source}"]
    return [str(o) for o in ch["variants"][variant]]


def _step(table: str, overrides: list[str]) -> float:
    """The simulation step of ``table`` (its conf/exp file, else conf/config.yaml) after ``overrides``."""
    for o in overrides:
        if o.startswith("sim.dt="):
            return float(o.split("=", 1)[1])
    p = ROOT / "conf" / "exp" / f"{table}.yaml"
    own = (yaml.safe_load(p.read_text()).get("sim") or {}).get("dt") if p.exists() else None
    return float(own if own is not None else yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())["sim"]["dt"])


def scenario_key(table: str, case: str, m: dict, source: str = "") -> tuple:
    """What makes two runs the same simulation for a pair of methods (issue 22, item 6): the
    case's start, target and obstacles (conf/exp/<table>.yaml, unset obstacle keys from
    conf/config.yaml), the Eq. 11 reading, the simulation step and any other override of the
    interpretation variant ``source``; Table 7 case 1 at a 0.01 s step is then Table 6's scenario."""
    over = _variant_overrides(source.rstrip(": "))
    if table not in _SCENARIOS:
        p = ROOT / "conf" / "exp" / f"{table}.yaml"
        cases = yaml.safe_load(p.read_text())["experiment"]["cases"] if p.exists() else []
        defaults = yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())["obstacle"]   # what an obstacle leaves unset
        _SCENARIOS[table] = {c["name"]: json.dumps([c.get("start"), c.get("target"),
                                                    [{**defaults, **o} for o in c.get("obstacles") or []]], sort_keys=True)
                             for c in cases}
    geo = _SCENARIOS[table].get(case, f"{table}/{case}")
    return geo, m.get("reading"), _step(table, over), tuple(sorted(o for o in over if not o.startswith("sim.dt=")))


def select(kind: str, sources: list[str], R: dict, I: dict, th: dict):
    """Run sets chosen by a rule rather than listed: pairs (label, proposed, [11]) of one
    scenario where both ``both_reached`` / ``both_at_rest``; or (label, metrics) for ``all``
    runs / the ``proposed`` method's runs."""
    rows = list(_source_runs(sources, R, I))
    if kind in ("all", "proposed"):
        keep = [(f"{s}{t}/{rid}", m) for s, t, rid, m in rows
                if kind == "all" or rid.split("__")[1] in ("proposed", "proposed_unconstrained")]
        return keep
    test = {"both_reached": lambda m: m["reached"], "both_at_rest": lambda m: at_rest(m, th)}[kind]
    by = {(s, t, rid.split("__")[0], rid.split("__")[2]): {} for s, t, rid, _ in rows}
    for s, t, rid, m in rows:
        case, method, reading = rid.split("__")
        by[(s, t, case, reading)][method] = m
    out, seen = [], {}   # scenario key -> index in out: a scenario counts once (issue 22, item 6)
    for (s, t, case, reading), ms in by.items():
        a, b = ms.get("proposed"), ms.get("baseline")
        if a is not None and b is not None and test(a) and test(b):
            label = f"{s}{t} {case} ({reading})"
            key = scenario_key(t, case, a, s)
            if key in seen:
                i = seen[key]
                out[i] = (f"{out[i][0]} = {label}", *out[i][1:])
                continue
            seen[key] = len(out)
            out.append((label, a, b))
    return out


# ---------------------------------------------------------------------------------------
# What we measured, in words (one function per claim)
# ---------------------------------------------------------------------------------------
def _st(m: dict) -> str:
    if m["status"] == "reached":
        return f"reached in {m['time_to_goal']:.1f} s"
    return f"**{m['status']}** at {m['duration']:.1f} s, {m['final_distance']:.2f} m from P_T"


def _end(m: dict, th: dict) -> str:
    if m["reached"]:
        return "reached P_T"
    if at_rest(m, th):
        return f"at the field's rest point, {m['final_distance']:.2f} m from P_T"
    return f"{m['status']} {m['final_distance']:.2f} m from P_T"


def o_fig5(r, th):
    return "; ".join(f"{k}: {_st(m)}, |e| <= 0.05 rad from t = {f(m['settle_time_e'], '.1f')} s, final |e| = "
                     f"{f(m['final_abs_e_psiG'], '.4f')} rad" for k, m in r.items())


def o_fig6(r, th):
    u, k = r["unconstrained"], r["constrained"]
    return (f"total variation of e {f(u['tv_e_psiG'], '.2f')} rad without vs {f(k['tv_e_psiG'], '.2f')} rad with constraints; "
            f"time with |e| > pi/4 {f(u['time_outside_eps'], '.2f')} vs {f(k['time_outside_eps'], '.2f')} s (in the MPC branch "
            f"{f(u.get('time_outside_eps_mpc'), '.2f')} vs {f(k.get('time_outside_eps_mpc'), '.2f')} s; max |e| "
            f"{f(k['max_abs_e_psiG'])} rad is the initial error)"
            + (f"; after the error first enters the band (at {f(u.get('first_entry_eps'), '.2f')} vs "
               f"{f(k.get('first_entry_eps'), '.2f')} s) {f(u['time_outside_eps_after_entry'], '.2f')} vs "
               f"{f(k['time_outside_eps_after_entry'], '.2f')} s outside it"
               if "time_outside_eps_after_entry" in k and "time_outside_eps_after_entry" in u else
               "; the time outside the band after the first entry is not recorded in these metrics"))


def o_fig7(r, th):
    u, k = r["unconstrained"], r["constrained"]
    return (f"max |omega| {f(u['max_abs_omega'], '.2f')} without vs {f(k['max_abs_omega'], '.2f')} rad/s with constraints; "
            f"time with |omega| > 0.5: {f(u['time_outside_omega'], '.2f')} vs {f(k['time_outside_omega'], '.2f')} s "
            f"(in the MPC branch: {f(u['time_outside_omega_mpc'], '.2f')} vs {f(k['time_outside_omega_mpc'], '.2f')} s)")


def o_fig8(r, th):
    m = r["run"]
    return (f"{_st(m)}; min d_e - R_o = {f(m['clearance_de'])}, {f(m['clearance_m'])} m from the safety ellipse; "
            f"path {f(m['path_length'], '.2f')} m")


def o_fig9(r, th):
    m = r["run"]
    return (f"{_st(m)}; {m['final_to_target_equilibrium']:.3f} m from the field's rest point next to P_T, which is "
            f"{f(m['target_equilibrium_offset'])} m from P_T")


def o_fig10(r, th):
    e, c = r["ellipse"], r["circle"]
    alts = "; ".join(f"{k[7:]}: path {f(m['path_length'], '.2f')} m, rectangle {f(m['clearance_rect_m'], '.2f')} m"
                     for k, m in r.items() if k.startswith("circle "))
    return (f"path {f(e['path_length'], '.2f')} m (ellipse) vs {f(c['path_length'], '.2f')} m (circle, [11]); closest approach "
            f"to the rectangle {f(e['clearance_rect_m'], '.2f')} vs {f(c['clearance_rect_m'], '.2f')} m; {_st(e)} / {_st(c)}. "
            f"Other circle constructions for [11]: {alts}")


def o_fig11(r, th):
    p, b = r["proposed"], r["baseline"]
    ds = None if None in (p["settle_time_e"], b["settle_time_e"]) else p["settle_time_e"] - b["settle_time_e"]
    return (f"|e| <= 0.05 rad from {f(p['settle_time_e'], '.1f')} s (proposed) vs {f(b['settle_time_e'], '.1f')} s ([11]), "
            f"difference {f(ds, '+.1f')} s; total variation of e {f(p['tv_e_psiG'], '.2f')} vs {f(b['tv_e_psiG'], '.2f')} rad")


def o_fig12(r, th):
    p, b = r["proposed"], r["baseline"]
    conv = (f"; |omega| <= 0.05 rad/s from {f(p['settle_time_omega'], '.2f')} s (proposed) vs "
            f"{f(b['settle_time_omega'], '.2f')} s ([11]): "
            + ("faster" if converges_earlier(p, b) else "not faster") + " convergence"
            if "settle_time_omega" in p and "settle_time_omega" in b else "; convergence time not recorded in these metrics")
    return (f"max |omega| {f(p['max_abs_omega'], '.2f')} vs {f(b['max_abs_omega'], '.2f')} rad/s; total variation "
            f"{f(p['tv_omega'], '.1f')} vs {f(b['tv_omega'], '.1f')} rad/s" + conv)


def o_fig13(r, th):
    p, b = r["proposed"], r["baseline"]
    parts = [f"{who}: S at rest {f(m['S_rest'], '.2f')} (paper {paper_S(role, th)}), speed term alone "
             f"{f(m.get('S_speed_rest'), '.2f')} over {m['path_length']:.1f} m ({_end(m, th)})"
             for role, who, m in (("proposed", "proposed", p), ("baseline", "[11]", b))]
    if at_rest(p, th) and at_rest(b, th):
        parts.append("lower for the proposed method, as Table 8 says and Figure 13's numbers do not"
                     if p["S_rest"] < b["S_rest"] else "higher for the proposed method, as Figure 13's numbers say")
    else:
        parts.append("not comparable (the proposed run is not at rest next to P_T)" if not at_rest(p, th)
                     else "not comparable ([11] is not at rest next to P_T)")
    return "; ".join(parts)


def o_fig14(r, th):
    cases = sorted({k.split()[0] for k in r})
    return "; ".join(f"{c}: S = {f(r[c + ' proposed']['S_final'], '.2f')} (proposed, {_st(r[c + ' proposed'])}) vs "
                     f"{f(r[c + ' baseline']['S_final'], '.2f')} ([11], {_st(r[c + ' baseline'])})" for c in cases)


def o_t8_input(pairs, th):
    return "; ".join(f"{n}: time with |omega| > 0.5 rad/s {f(a['time_outside_omega'], '.2f')} s (proposed; "
                     f"{f(a['time_outside_omega_mpc'], '.2f')} s in the MPC branch) vs {f(b['time_outside_omega'], '.2f')} s "
                     f"([11]), max |omega| {f(a['max_abs_omega'], '.2f')} vs {f(b['max_abs_omega'], '.2f')} rad/s"
                     for n, a, b in pairs) or "no scenario where both reach P_T"


def o_t8_state(pairs, th):
    return "; ".join(f"{n}: time with |e| > pi/4 {f(a['time_outside_eps'], '.2f')} s (proposed) vs "
                     f"{f(b['time_outside_eps'], '.2f')} s ([11])" for n, a, b in pairs) or "no scenario where both reach P_T"


def o_t8_S(pairs, th):
    return "; ".join(f"{n}: S at rest {f(a['S_rest'], '.2f')} vs {f(b['S_rest'], '.2f')}" for n, a, b in pairs) \
        or "no scenario where both come to rest"


def o_t8_conservatism(r, th):
    return (f"see the Figure 10 row: closest approach to the rectangle {f(r['ellipse']['clearance_rect_m'], '.2f')} vs "
            f"{f(r['circle']['clearance_rect_m'], '.2f')} m")


def o_thm1(runs, th):
    full = [n for n, m in runs if m.get("theorem1_condition")]
    half = [(n, m) for n, m in runs if m.get("theorem1_condition_half")]
    coll = [n for n, m in half if m["status"] == "collision"]
    rises = [m["max_dV"] for _, m in half if m["reading"] == "exact" and fine_step(m)]
    anycoll = [n for n, m in runs if m["status"] == "collision"]
    printed = [m["max_dV"] for _, m in runs if m["reading"] == "printed"]
    scen, pairs = set(), set()
    for n, m in half:
        t, rid = n.split("/", 1)
        key = scenario_key(t, rid.split("__")[0], m)
        scen.add(key)
        pairs.add((key, rid.split("__")[1]))
    each = ", ".join(f"{n} {f(m['max_dV'], '.2e')}" for n, m in half)
    return (f"{len(half)} of {len(runs)} runs meet the corrected premise V(0) < min K_o / 2 ({len(full)} meet our "
            f"reconstruction V(0) < min K_o): {len(scen)} distinct scenarios (start, target, obstacles, reading, step), "
            f"{len(pairs)} distinct scenario and controller pairs; largest one-step rise of V per run: {each or 'none'}"
            + (" (V never rises in any of them: the monotonicity check is met with no margin used, and no run comes near "
               "failing it)" if half and all(m["max_dV"] <= 0 for _, m in half) else "") + f"; collisions among them: {', '.join(coll) or 'none'}; largest one-step rise of V among them "
            f"(exact reading, 0.01 s step): {f(max(rises) if rises else None, '.2e')}; smallest d_e - R_o among them "
            f"{f(min((m['clearance_de'] for _, m in half), default=None), '.3f')}. Collisions in any run: {', '.join(anycoll) or 'none'}, "
            f"so no run tests the no-collision half. With the printed reading (not a gradient field) V rises by up to "
            f"{f(max(printed) if printed else None, '.2e')} per step")


def o_thm3(runs, th):
    runs = [(n, m) for n, m in runs if fine_step(m)]
    stopped = [f"{n} {m['status']} {m['final_distance']:.2f} m from P_T" for n, m in runs if not m["reached"]]
    offs = [f"{n.split('/')[0]}/{n.split('/')[1].split('__')[0]} {f(m['target_equilibrium_offset'], '.3f')} m"
            for n, m in runs if m["reading"] == "exact" and m.get("target_equilibrium_offset") is not None
            and "unconstrained" not in n]
    return (("runs that do not reach P_T: " + "; ".join(stopped) + ". ") if stopped else "every run reached P_T. ") + \
        "Distance from P_T to the field's rest point next to it (exact reading; d -> 0 needs 0): " + ", ".join(offs)


OURS = {name[2:]: fn for name, fn in globals().items() if name.startswith("o_") and callable(fn)}


# ---------------------------------------------------------------------------------------
# Claims -> rows
# ---------------------------------------------------------------------------------------


def evaluate_claims(C: dict, R: dict, I: dict) -> list[dict]:
    """One row per claim: label, figure, claim, paper, short, rule, cases [(name, verdict, ours)],
    verdict (the first case's: our default readings)."""
    from blfmpc.analysis.stability import Reads, sensitive_reads

    th = C["thresholds"]
    rows = []
    for c in C["claims"]:
        vfn, ofn = VERDICTS[c["verdict"]], OURS.get(c["id"], OURS.get(c["verdict"]))
        rests = []   # per case: the rounding-sensitive numbers its verdict read (issue 18)
        if "select" in c:
            runs = select(c["select"], c["sources"], R, I, th)
            tracked = [(t[0], *(Reads(m) for m in t[1:])) for t in runs]
            cases = [("default", stable_verdict(vfn, tracked, runs, th), ofn(runs, th))]
            rests.append(sensitive_reads((t[0] + ("" if len(t) == 2 else f" {'proposed' if i == 1 else '[11]'}"), m)
                                         for t in tracked for i, m in enumerate(t[1:], 1)))
        else:
            cases = []
            for case in c["cases"]:
                refs = case["runs"]
                runs = {role: resolve(ref, R, I) for role, ref in refs.items()}
                tracked = {role: Reads(m) for role, m in runs.items()}
                cth = case_thresholds(th, case)
                cases.append((str(case["name"]).format(**th), stable_verdict(vfn, tracked, runs, cth), ofn(runs, cth)))
                rests.append(sensitive_reads((refs[role], m) for role, m in tracked.items()))
        rows.append({"label": c["label"], "figure": c.get("figure"), "claim": c["claim"], "paper": c["paper"],
                     "short": c["short"], "rule": c["rule"].format(**th), "cases": cases, "verdict": cases[0][1],
                     "rests_on": rests, "headline": c.get("headline")})
    return rows


def _claim_runs(C: dict, R: dict, I: dict, th: dict) -> list:
    """(name, metrics) of every run a claim resolves or selects, once each."""
    seen: dict = {}   # id of the run's metrics -> (its first name, metrics)
    for c in C["claims"]:
        if "select" in c:
            for t in select(c["select"], c["sources"], R, I, th):
                for i, m in enumerate(t[1:], 1):
                    seen.setdefault(id(m), (t[0] + ("" if len(t) == 2 else f" {'proposed' if i == 1 else '[11]'}"), m))
        else:
            for case in c["cases"]:
                for ref in case["runs"].values():
                    m = resolve(ref, R, I)
                    seen.setdefault(id(m), (ref, m))
    return list(seen.values())


def _rests(names: list[str]) -> str:
    return f" (rests on rounding-sensitive numbers: {', '.join(names)})" if names else ""


def _verdict_cell(row: dict) -> str:
    rests = row.get("rests_on") or [[] for _ in row["cases"]]
    if len(row["cases"]) == 1:
        return f"**{row['cases'][0][1]}**" + _rests(rests[0])
    return "; ".join((f"**{v}** ({n})" if i == 0 else f"{v} ({n})") + _rests(r)
                     for i, ((n, v, _), r) in enumerate(zip(row["cases"], rests)))


def _ours_cell(row: dict) -> str:
    if len(row["cases"]) == 1:
        return row["cases"][0][2]
    return " ".join(f"*{n}*: {o}." for n, _, o in row["cases"])


def _headlines(rows: list[dict]) -> str:
    """'; Fig. 6: ...' for the claims whose headline reading differs from the defaults."""
    return "".join(f"; {r['label'] if r['label'][0].isalpha() else 'Fig. ' + r['label']}: {r['headline']}"
                   for r in rows if r.get("headline"))


def short_summary(rows: list[dict], search: dict | None, th: dict) -> str:
    """README's summary, a short list: the counts per verdict, the claims reproduced, one line per claim
    not reproduced, one per other reading that changes a verdict, and the Table 5 search in one line."""
    n = counts(rows)
    L = [f"- {len(rows)} claims, under our default readings (Eq. 11 exact, MPC solved at every 0.01 s step{_headlines(rows)}): "
         f"{n['reproduced']} reproduced, {n['partly']} partly, {n['not reproduced']} not reproduced, "
         f"{n['not checkable']} not checkable."]
    done = [r["short"] for r in rows if verdict_word(r["verdict"]) == "reproduced"]
    if done:
        L.append(f"- Reproduced: {'; '.join(done)}.")
    L += [f"- Not reproduced: {r['short']}." for r in rows if verdict_word(r["verdict"]) == "not reproduced"]
    for r in rows:
        default = verdict_word(r["cases"][0][1])
        other = [f"{v} ({name})" for name, v, _ in r["cases"][1:] if verdict_word(v) != default]
        if other:
            L.append(f"- Another reading changes the verdict on {r['short']}: {', '.join(other)}.")
    if search:
        agree = ", ".join(f"{n_ - len(dis)} of {n_} under the {rd} reading"
                          for rd, (n_, dis) in agreement(search, th).items())
        L.append("- Table 5's trap is a property of the field: the closed loop and the field's flow line agree on "
                 f"escaping in the search's variants, {agree}.")
    return "\n".join(L)


def summary(rows: list[dict], search: dict | None, th: dict) -> str:
    """The summary paragraph of REPLICATION.md and the docs' home page: what holds, under which reading."""
    n = counts(rows)
    groups = []
    for v in VERDICT_WORDS:
        names = [r["short"] for r in rows if r["verdict"].startswith(v)]
        if names:
            groups.append(f"{v}: {'; '.join(names)}")
    dep = [r for r in rows if len({verdict_word(v) for _, v, _ in r["cases"]}) > 1]
    text = (f"Of {len(rows)} claims, under our default readings (Eq. 11 exact, MPC solved at every 0.01 s step{_headlines(rows)}) "
            f"{n['reproduced']} are reproduced, {n['partly']} partly, {n['not reproduced']} not reproduced and "
            f"{n['not checkable']} not checkable. " + ". ".join(g[0].upper() + g[1:] for g in groups) + ".")
    if dep:
        text += " Where the reading decides: " + "; ".join(
            f"{r['short']} is " + ", ".join(f"{v} ({n_})" for n_, v, _ in r["cases"]) for r in dep) + "."
    flip = [f"{r['short']} ({r['verdict']})" for r in rows if " or " in r["verdict"]]
    if flip:
        text += (" Within the rounding-level ranges of their numbers these verdicts change, so both are given and the "
                 "worse is counted: " + "; ".join(flip) + ".")
    shaky = [r["short"] for r in rows if (r.get("rests_on") or [[]])[0]]
    if shaky:
        text += (" The default verdicts on " + "; ".join(shaky) + " rest on numbers that move by more than 1e-6 "
                 "relative when the initial state moves by a few ulps (rounding-sensitive; REPLICATION.md prints them "
                 "as ranges).")
    if search:
        text += " " + search_summary(search, th)
    return text
