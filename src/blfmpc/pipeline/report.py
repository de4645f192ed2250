"""Write ``REPLICATION.md``, README's short summary list and the summary paragraph of the docs'
home page (``docs/index.md``) from the claims data file
``conf/claims.yaml`` and the committed metrics (``results/*/metrics.json``,
``results/interpretations/metrics.json``, ``results/table5_search/metrics.json``).
``python -m experiments.report``.

Every number of ours in the report comes from those files (the paper's are in the claims
file, paraphrased). Each verdict rule is stated once, as text in the claims file, and applied
once, by the pure function of ``blfmpc.analysis.claims.VERDICTS`` that the claim names; this
module loads the metrics, selects the runs each claim reads, says in words what we measured
(`OURS`, one function per claim) and renders the Markdown. tests/test_report.py tests each
rule on small synthetic metrics.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import yaml

from blfmpc.analysis.claims import (VERDICT_WORDS, VERDICTS, agreement, arrived, at_rest, case_thresholds,
                                    converges_earlier, counts, escapes, fine_step, flow_escapes, paper_S,
                                    stable_verdict, verdict_word)
from blfmpc.pipeline.interpretations import load_choices
from blfmpc.pipeline.paths import work_tree

ROOT = work_tree()   # the checkout: results/, conf/, README.md, docs/index.md, REPLICATION.md
TABLES = ("table2", "table3", "table4", "table5", "table6", "table7")
CLAIMS = ROOT / "conf" / "claims.yaml"
README = ROOT / "README.md"
DOCS_INDEX = ROOT / "docs" / "index.md"   # the long summary (REPLICATION.md's), between the same markers
SUMMARY_START, SUMMARY_END = "<!-- summary:start -->", "<!-- summary:end -->"


def _load(name: str) -> dict:
    from blfmpc.pipeline.cli import load_table_metrics

    return load_table_metrics(ROOT / "results", name)


def load_claims(path: Path = CLAIMS) -> dict:
    with open(path) as fh:
        return yaml.safe_load(fh)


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
            head = f"**{_cell(a['name'])}**: {_cell(a['what'])} | {_cell(a['why'])} | {f(a['contradicts_text'])}" if i == 0 else " | | "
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


# ---------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------
def findings(R: dict, I: dict, th: dict, search: dict | None = None) -> list[str]:
    """Observations the claims table does not carry, each stated from the metrics."""
    L = ["## Findings behind the verdicts", ""]
    allruns = [(t, rid, m) for t in TABLES for rid, m in R[t]["runs"].items()]
    for t, rid, m in allruns:
        if m["status"] == "stalled":
            field_word = "V" if m["reading"] == "exact" else "the printed guidance field (not a gradient of V)"
            if at_rest(m, th):
                verdict = "arrives" if arrived(m, th) else f"does not count as arriving (more than {th['arrive_distance']} m)"
                L.append(f"- {t}/{rid} comes to rest at the field's rest point next to P_T, ({m['final_x']:.2f}, "
                         f"{m['final_y']:.2f}) m, {m['final_distance']:.2f} m from P_T, and {verdict}: the repulsive terms "
                         f"do not vanish at P_T, so the minimum of {field_word} sits off the target.")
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
    bounds = [(f"{t}/{rid}", m) for t, rid, m in allruns if m.get("S_speed_rest") is not None]
    L.append("- The speed term of S alone, ln of the integral of v^2/2 dt to rest, is a lower bound on S whatever the "
             "heading controller: " + ", ".join(f"{n} {m['S_speed_rest']:.2f} ({m['path_length']:.1f} m)" for n, m in bounds)
             + ". Under Eq. 10's speed law v stays near v_max most of the way, so the bound is about "
             "ln((v_max/2) x path length)" + _straight_line_bound(search, th) + ".")
    L.append("")
    return L


def _straight_line_bound(search: dict | None, th: dict) -> str:
    """ln((v_max / 2) x |P P_T|) for Table 5's straight line, v_max from conf/config.yaml."""
    if not search:
        return ""
    import math

    from blfmpc.pipeline.config import paper_params

    vmax = paper_params()["speed"].v_max
    (x0, y0), (x1, y1) = search["scenario"]["start"], search["scenario"]["target"]
    L = math.hypot(x1 - x0, y1 - y0)
    b = math.log(vmax / 2 * L)
    return (f": ln({vmax / 2:g} x {L:.1f}) = {b:.2f} even for Table 5's straight line from P to P_T, above "
            f"Figure 13's {th['paper_S_fig13_proposed']} and {th['paper_S_fig13_baseline']}")


def s_section(R: dict) -> list[str]:
    """The S definition choice, measured on every run of the paper tables."""
    L = ["## The potential-energy index S: three readings", "",
         "Section 4.2.2 defines S as ln of the integral of (e^2 + v^2 + omega^2)/2 from 0 to infinity. We plot the "
         "running value S(t) (Figures 13, 14) and report S_final (over the whole run) and S at rest (when the "
         "vehicle reaches P_T or comes to rest next to it, so that when a stalled run is cut does not count). The "
         "paper also says [11]'s S 'fluctuates within 3-4'; a running log-integral only rises, so that phrase fits it "
         "at most loosely (a curve climbing through 3-4), while an instantaneous ln((e^2 + v^2 + omega^2)/2) does "
         "fluctuate: its median over the run is the last column.",
         "", "| table | run | status | S_final | S at rest | speed term to rest | median of instantaneous S |",
         "|---|---|---|---|---|---|---|"]
    for t in ("table5", "table6", "table7"):
        for rid, m in R[t]["runs"].items():
            L.append(f"| {t} | {rid} | {m['status']} | {f(m['S_final'])} | {f(m.get('S_rest'))} | "
                     f"{f(m.get('S_speed_rest'))} | {f(m.get('S_inst_median'))} |")
    L.append("")
    L += sensitivity_sentence([(f"{t}/{rid}", m) for t in ("table5", "table6", "table7") for rid, m in R[t]["runs"].items()])
    return L


def interpretation_section(I: dict) -> list[str]:
    lines = ["## Interpretation choices and their measured effect", "",
             "Each choice below is one where the paper is open. The default is what the figures above use; every "
             "alternative was run on the listed tables (`python -m experiments.interpretations`, variants in "
             "`conf/interpretations.yaml`). Columns: status, time to goal (s), path (m), closest approach to the "
             "physical rectangle (m), max abs(omega) (rad/s), time with abs(omega) > 0.5 (s), S, total variation of "
             "omega (rad/s), total variation of the heading error e_psiG (rad), MPC solves replaced by the fallback.", ""]
    order = [c["key"] for c in load_choices()]
    for key in sorted(I, key=lambda k: order.index(k) if k in order else len(order)):
        ch = I[key]
        lines += [f"### {ch['question']}", "", f"Default: **{ch['default']}**. Why: {ch['why']}", "",
                  "| variant | table / run | status | t_goal | path | rect clr | max abs w | t(abs w>0.5) | S | TV(w) | TV(e) | fallbacks |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, var in ch["variants"].items():
            tag = f"**{name}**" if str(name) == str(ch["default"]) else str(name)
            for table, runs in var["tables"].items():
                for rid, m in runs.items():
                    lines.append(f"| {tag} | {table} / {rid} | {m['status']} | {f(m.get('time_to_goal'), '.2f')} | "
                                 f"{f(m.get('path_length'), '.2f')} | {f(m.get('clearance_rect_m'), '.2f')} | "
                                 f"{f(m.get('max_abs_omega'), '.2f')} | {f(m.get('time_outside_omega'), '.2f')} | "
                                 f"{f(m.get('S_final'), '.3f')} | {f(m.get('tv_omega'), '.1f')} | {f(m.get('tv_e_psiG'), '.2f')} | "
                                 f"{f(m.get('mpc_fallbacks'), 'd')} |")
        lines.append("")
        lines += sensitivity_sentence([(f"{name}: {table}/{rid}", m) for name, var in ch["variants"].items()
                                       for table, runs in var["tables"].items() for rid, m in runs.items()])
    return lines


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


def load_benchmark(folder: str = "benchmark") -> dict | None:
    """A benchmark's aggregates (results/<folder>/aggregates.json: ``benchmark`` for
    benchmark=ci, ``benchmark_remedy`` for benchmark=ci_remedy), None when not run."""
    p = ROOT / "results" / folder / "aggregates.json"
    return json.loads(p.read_text()) if p.exists() else None


def render(R: dict, I: dict, search: dict | None = None, C: dict | None = None, B: dict | None = None,
           BR: dict | None = None, RS: dict | None = None) -> str:
    """REPLICATION.md from the table metrics ``R``, the interpretation metrics ``I``, the Table 5
    search (read from results/ when None), the claims (conf/claims.yaml when None) and the
    benchmark's aggregates ``B`` (results/benchmark/aggregates.json when None; the section
    "Beyond the paper's scenarios" is left out when the benchmark has not been run) and the
    remedy benchmark's ``BR`` (results/benchmark_remedy/aggregates.json when None) and the rotation
    sweep ``RS`` (results/rotation_sweep/metrics.json when None; its section is left out when not run)."""
    from blfmpc.analysis.benchmark_claims import remedy_section
    from blfmpc.analysis.benchmark_claims import section as benchmark_section

    from blfmpc.analysis.stability import ranged

    B = load_benchmark() if B is None else B
    BR = load_benchmark("benchmark_remedy") if BR is None else BR
    C = load_claims() if C is None else C
    search = ranged(_load("table5_search") if search is None else search)
    R, I = ranged(R), ranged(I)   # issue 18: a rounding-sensitive number prints as its stored range
    th = C["thresholds"]
    rows = evaluate_claims(C, R, I)
    n = counts(rows)
    L = ["# Replication report: Zhang, Ding, Du (2024), elliptical Gaussian BLF + MPC heading control", "",
         "<!-- Generated by `python -m experiments.report` (the `report` stage of dvc.yaml) from conf/claims.yaml and "
         "results/*/metrics.json. Do not edit by hand. -->",
         "",
         f"Claims checked: {len(rows)}; under our default readings reproduced {n['reproduced']}, partly {n['partly']}, "
         f"not reproduced {n['not reproduced']}, not checkable {n['not checkable']}. "
         "Our numbers come from the committed metrics; the paper's are paraphrased from its text (it gives few). "
         "Unless a row says otherwise: Eq. (11) exact, forward Euler at 0.01 s, MPC solved at every step, goal "
         f"tolerance 0.05 m. A run *arrives* if it reaches P_T or rests at the field's rest point next to it no farther "
         f"than {th['arrive_distance']} m from P_T. Where a claim depends on a reading, every reading's verdict is "
         "given, the default first (in bold).",
         "", "## Summary", "", summary(rows, search, th), "",
         "| # | Claim (our words) | Paper | Ours | Verdict | Figure |", "|---|---|---|---|---|---|"]
    for r in rows:
        figlink = f"[{r['figure']}](paper_figures/{r['figure']}.png)" if r["figure"] else "-"
        L.append(f"| {r['label']} | {_cell(r['claim'])} | {_cell(r['paper'])} | {_cell(_ours_cell(r))} | "
                 f"{_cell(_verdict_cell(r))} | {figlink} |")
    L.append("")
    L += sensitivity_sentence(_claim_runs(C, R, I, th), "the runs this table's verdicts read")[:1] or [
        "No number that a verdict of this table reads is rounding-sensitive."]
    L += ["", "### Verdict rules (conf/claims.yaml)", ""]
    L += [f"- {r['label']} ({r['short']}): {r['rule']}." for r in rows]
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
    L += sensitivity_sentence([(f"{t}/{rid}", m) for t in TABLES for rid, m in R[t]["runs"].items()])
    L += ["Clearances (min d_e - R_o and the metric distance) are measured against each run's own obstacles: "
          "the ellipses for the proposed method, the equivalent circles for [11]; the physical rectangles are "
          "common to both (see the Figure 10 row). Trajectories are DVC outputs (results/tableN/runs/, cached, "
          "not committed): `dvc repro` rebuilds them.", ""]
    L += findings(R, I, th, search)
    L += search_section(search, th)
    L += s_section(R)
    L += interpretation_section(I)
    L += beyond_sections()
    if B:
        L += ["", benchmark_section(B).rstrip("\n")]
    L += rotation_section(ranged(load_rotation_sweep() if RS is None else RS), B, th)
    if BR and remedy_section(BR):
        L += ["", remedy_section(BR, "results/benchmark_remedy/", B).rstrip("\n")]
    return "\n".join(L) + "\n"


def load_rotation_sweep() -> dict | None:
    """results/rotation_sweep/metrics.json (``+exp=rotation_sweep``), None when not run."""
    p = ROOT / "results" / "rotation_sweep" / "metrics.json"
    return json.loads(p.read_text()) if p.exists() else None


def rotation_rows(doc: dict) -> list[tuple]:
    """(angle in deg, proposed metrics, [11] metrics) per case of the rotation sweep, by angle."""
    from blfmpc.analysis.plotting import rotation_angle

    by: dict = {}
    for rid, m in doc["runs"].items():
        case, method, _reading = rid.split("__")
        a = rotation_angle(case)
        if a is None:
            raise ValueError(f"results/rotation_sweep: case {case!r} does not name its angle (rot<deg>)")
        by.setdefault(a, {})[method] = m
    return [(a, ms["proposed"], ms["baseline"]) for a, ms in sorted(by.items()) if "proposed" in ms and "baseline" in ms]


def _angle_ranges(angles: list[float], flags: list[bool]) -> str:
    """The angles where ``flags`` holds, as runs of consecutive sweep points ('-75 to -15 deg')."""
    out, run = [], []
    for a, fl in zip(angles + [None], flags + [False]):
        if fl:
            run.append(a)
        elif run:
            out.append(f"{run[0]:g} deg" if len(run) == 1 else f"{run[0]:g} to {run[-1]:g} deg")
            run = []
    return ", ".join(out) or "none"


def rotation_section(doc: dict | None, B: dict | None, th: dict) -> list[str]:
    """issue 22, item 8: path length and clearance against the rectangle's turn, both methods,
    from results/rotation_sweep/metrics.json, related to the benchmark's shorter-paths verdict."""
    if not doc:
        return []
    rows = rotation_rows(doc)
    ang = [a for a, _, _ in rows]
    both = [p["reached"] and b["reached"] for _, p, b in rows]
    longer = [ok and p["path_length"] > b["path_length"] for ok, (_, p, b) in zip(both, rows)]
    closer = [ok and p["clearance_world_m"] < b["clearance_world_m"] for ok, (_, p, b) in zip(both, rows)]
    L = ["## The ellipse's orientation: where it is less conservative (beyond the paper)", "",
         "Generated from results/rotation_sweep/metrics.json (`python -m experiments.run +exp=rotation_sweep`; "
         "figure results/rotation_sweep/fig_rotation_sweep.png). Table 6's rectangle turned about its centre "
         f"from {min(ang):g} to {max(ang):g} deg; the proposed method models it by its minimum-volume enclosing "
         "ellipse, [11] by its smallest enclosing circle (the same at every angle); clearance is to the physical "
         "rectangle. The path P -> P_T runs at +45 deg. (`+exp=rotated` is this sweep's +30 and +60 deg.)", "",
         "![Path length and clearance against the rectangle's turn](results/rotation_sweep/fig_rotation_sweep.png)", "",
         "| turn (deg) | proposed: end | proposed: path (m) | proposed: clearance (m) | [11]: end | [11]: path (m) | [11]: clearance (m) |",
         "|---|---|---|---|---|---|---|"]
    for a, p, b in rows:
        L.append(f"| {a:g} | {_brief(p, th)} | {f(p['path_length'], '.2f')} | "
                 f"{f(p.get('clearance_world_m'), '.3f')} | {_brief(b, th)} | "
                 f"{f(b['path_length'], '.2f')} | {f(b.get('clearance_world_m'), '.3f')} |")
    diff = [(p["path_length"] - b["path_length"], a) for ok, (a, p, b) in zip(both, rows) if ok]
    text = (f"Where both reach P_T, the ellipse's path is longer than the circle's at {_angle_ranges(ang, longer)} "
            f"({sum(longer)} of {len(rows)} angles) and shorter at {_angle_ranges(ang, [ok and not lg for ok, lg in zip(both, longer)])}"
            + (f"; the difference (ellipse - circle) runs from {min(diff)[0]:+.2f} m at {min(diff)[1]:g} deg to "
               f"{max(diff)[0]:+.2f} m at {max(diff)[1]:g} deg" if diff else "")
            + f". The ellipse passes closer to the rectangle at {_angle_ranges(ang, closer)} ({sum(closer)} of {len(rows)}). "
            "With the path at +45 deg, the rectangle's long axis lies along the path at +45 deg and across it at -45 deg: "
            "Table 6 (0 deg) and `+exp=rotated` (+30, +60 deg) sample only one side of the half turn, and "
            "\"less conservative\" in the sense of a shorter path holds only where the sweep says so.")
    if B:
        from blfmpc.analysis.benchmark_claims import claim_rows

        path = next((r for r in claim_rows(B) if r["id"] == "path"), None)
        if path is not None:
            text += (f" This is consistent with the benchmark's verdict on shorter paths for the ellipse, "
                     f"*{path['verdict']}* ({', '.join(path['classes']) or 'no comparison'}): its random rectangles are "
                     "turned uniformly over the half turn (blfmpc.geometry.scenarios.random_rectangle), so its "
                     "scenarios sample both the orientations where the ellipse's path is longer and those where it "
                     "is shorter.")
    L += ["", text, ""]
    L += sensitivity_sentence(list(doc["runs"].items()), "this sweep")
    return L


def beyond_sections() -> list[str]:
    """The sections beyond the paper, each generated from its own experiment's committed results:
    the local-minimum remedies (issue 13, blfmpc.analysis.escape_report), the marine plant under
    current and dead zones (issue 12, experiments/report_marine.py)."""
    from blfmpc.pipeline.io import load_json
    from blfmpc.analysis.escape_report import escape_section

    timing = ROOT / "results" / "table5_escape" / "timing.json"
    from blfmpc.analysis.stability import ranged

    esc = ranged(_load("table5_escape"))
    L = [""] + escape_section(esc, load_json(timing, "timing") if timing.exists() else None)
    L += sensitivity_sentence(list(esc["runs"].items()), "this section")
    import importlib

    # issue 12: dynamics and disturbances. The marine section is still the checkout's command-line module
    # experiments/report_marine.py (the marine work's, to move into the library): named, not imported, here
    marine_report = importlib.import_module("experiments.report_marine")
    load_marine, marine_section = marine_report.load_marine, marine_report.marine_section
    marine = load_marine()
    marine = ranged(marine) if marine else marine
    L += marine_section(marine)
    if marine:
        L += sensitivity_sentence(list(marine["runs"].items()), "the marine grid (2 perturbed reruns per run)")
    return L


def readme_with_summary(readme: str, text: str, name: str = "README.md") -> str:
    """``readme`` (the text of the file ``name``) with the block between the summary markers replaced by ``text``."""
    from blfmpc.pipeline.io import OutputError

    block = f"{SUMMARY_START}\n{text}\n{SUMMARY_END}"
    pat = re.compile(re.escape(SUMMARY_START) + r".*?" + re.escape(SUMMARY_END), re.S)
    if not pat.search(readme):
        raise OutputError(f"{name}: no summary markers ({SUMMARY_START} ... {SUMMARY_END}) to write the summary between")
    return pat.sub(lambda _: block, readme)


def readme_summary(R: dict, I: dict, search: dict | None = None, C: dict | None = None) -> str:
    """README.md's summary: the short list of `short_summary`."""
    from blfmpc.analysis.stability import ranged

    C = load_claims() if C is None else C
    search = ranged(_load("table5_search") if search is None else search)
    return short_summary(evaluate_claims(C, ranged(R), ranged(I)), search, C["thresholds"])


def docs_summary(R: dict, I: dict, search: dict | None = None, C: dict | None = None) -> str:
    """docs/index.md's summary: the paragraph of `summary`, as in REPLICATION.md."""
    from blfmpc.analysis.stability import ranged

    C = load_claims() if C is None else C
    search = ranged(_load("table5_search") if search is None else search)
    return summary(evaluate_claims(C, ranged(R), ranged(I)), search, C["thresholds"])


def main(argv=None) -> int:
    from blfmpc.pipeline.io import atomic_write_text
    from blfmpc.pipeline.cli import EXIT_CONFIG, parse_no_args, report

    if (code := parse_no_args("experiments.report", __doc__, argv)) is not None:
        return code
    from blfmpc.pipeline.io import OutputError

    try:
        R = {t: _load(t) for t in TABLES}
        I = _load("interpretations")
        S = _load("table5_search")
        C = load_claims()
        text = render(R, I, S, C)
        readme = readme_with_summary(README.read_text(), readme_summary(R, I, S, C))
        docs = readme_with_summary(DOCS_INDEX.read_text(), docs_summary(R, I, S, C), "docs/index.md")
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
        atomic_write_text(README, readme)
        atomic_write_text(DOCS_INDEX, docs)
    except OSError as exc:
        return report(exc)
    print("wrote REPLICATION.md and the summaries of README.md and docs/index.md")
    return 0



def escape_main(argv=None) -> int:
    """``python -m experiments.report_escape``: print the section "Escaping local minima" alone
    (``blfmpc.analysis.escape_report.escape_section``) from results/table5_escape/."""
    from blfmpc.analysis.escape_report import escape_section

    path = ROOT / "results" / "table5_escape" / "metrics.json"
    if not path.exists():
        print(f"error: {path.relative_to(ROOT)}: missing: run python -m experiments.run +exp=table5_escape", file=sys.stderr)
        return 2
    tpath = path.with_name("timing.json")
    timing = json.loads(tpath.read_text()) if tpath.exists() else None
    print("\n".join(escape_section(json.loads(path.read_text()), timing)))
    return 0
