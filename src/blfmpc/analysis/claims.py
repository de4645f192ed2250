"""The verdict rules of the replication report: pure functions of run metrics and thresholds.

Each claim of ``conf/claims.yaml`` names its rule (``verdict: fig9`` is `v_fig9`, looked up in
`VERDICTS`); the rule's text is stated once, in that file, and applied once, here. The rules read
the run states `at_rest` and `arrived`; `stable_verdict` applies a rule with every
rounding-sensitive number at either end of its stored range (issue 18), `counts` tallies the
verdicts. The Table 5 search's escape tests (`escapes`, `flow_escapes`, `agreement`) are here
too. Loading, run selection and the Markdown are ``blfmpc.pipeline.report``'s;
tests/test_report.py tests each rule on small synthetic metrics.
"""

from __future__ import annotations

VERDICT_WORDS = ("reproduced", "partly", "not reproduced", "not checkable")


# ---------------------------------------------------------------------------------------
# Run states: the primitives every rule uses
# ---------------------------------------------------------------------------------------
def at_rest(m: dict, th: dict) -> bool:
    """The run reached P_T, or came to rest (stalled) at the field's rest point next to P_T
    (within th["rest_tol"] m of it): it did all the field asks, so its S is comparable."""
    near = m.get("final_to_target_equilibrium")
    return bool(m["reached"] or (m["status"] == "stalled" and near is not None and near < th["rest_tol"]))


def arrived(m: dict, th: dict) -> bool:
    """The run reached P_T, or came to rest at the field's rest point next to P_T no farther
    than th["arrive_distance"] m from P_T."""
    return bool(m["reached"] or (at_rest(m, th) and m["final_distance"] <= th["arrive_distance"]))


def fine_step(m: dict) -> bool:
    """The run used the 0.01 s step (not Table 7's 1 s), from its own duration and step count."""
    return m["steps"] > 1 and m["duration"] / (m["steps"] - 1) <= 0.0100001


# ---------------------------------------------------------------------------------------
# Verdict rules (pure functions of metric dicts and thresholds; text in conf/claims.yaml)
# ---------------------------------------------------------------------------------------
def v_fig5(r: dict, th: dict) -> str:
    return "reproduced" if all(m["reached"] and m["settle_time_e"] is not None for m in r.values()) else "not reproduced"


def _outside_after_entry(m: dict):
    """Seconds outside the band after the error first entered it (issue 22); the whole run's for
    metrics recorded before that key existed; None if the error never entered the band."""
    return m["time_outside_eps_after_entry"] if "time_outside_eps_after_entry" in m else m["time_outside_eps"]


def v_fig6(r: dict, th: dict) -> str:
    u, k = r["unconstrained"], r["constrained"]
    less = k["tv_e_psiG"] < u["tv_e_psiG"]
    after = _outside_after_entry(k)
    if after is None or not less:
        return "not reproduced"
    if after == 0:
        return "reproduced"
    if k.get("time_outside_eps_mpc") == 0:
        return "partly"
    return "not reproduced"


def v_fig7(r: dict, th: dict) -> str:
    u, k = r["unconstrained"], r["constrained"]
    if u["time_outside_omega"] > 0 and k["time_outside_omega"] == 0:
        return "reproduced"
    if u["time_outside_omega"] > 0 and k["time_outside_omega_mpc"] == 0:
        return "partly"
    return "not reproduced"


def v_fig8(r: dict, th: dict) -> str:
    m = r["run"]
    return "reproduced" if m["reached"] and m["clearance_de"] > 0 else "not reproduced"


def v_fig9(r: dict, th: dict) -> str:
    m = r["run"]
    word = "reproduced" if arrived(m, th) else ("partly" if at_rest(m, th) else "not reproduced")
    return word if m["reached"] else f"{word} ({m['final_distance']:.3f} m from P_T)"


def _less_conservative(a: dict, b: dict) -> bool:
    return bool(a["reached"] and b["reached"] and a["path_length"] < b["path_length"]
                and a["clearance_rect_m"] < b["clearance_rect_m"])


def v_fig10(r: dict, th: dict) -> str:
    default = _less_conservative(r["ellipse"], r["circle"])
    fails = [k[7:] for k, m in r.items() if k.startswith("circle ") and not _less_conservative(r["ellipse"], m)]
    if default and not fails:
        return "reproduced"
    if default:
        return f"partly (rests on the circle's Gaussian form: not with {', '.join(fails)})"
    return "not reproduced"


def v_fig11(r: dict, th: dict) -> str:
    p, b = r["proposed"], r["baseline"]
    smoother = p["tv_e_psiG"] < b["tv_e_psiG"]
    slower = None not in (p["settle_time_e"], b["settle_time_e"]) and p["settle_time_e"] > b["settle_time_e"]
    return "reproduced" if smoother and slower else ("partly" if smoother else "not reproduced")


def converges_earlier(p: dict, b: dict) -> bool | None:
    """The proposed omega settles (|omega| <= settle_tol to the end) before [11]'s; None if not recorded."""
    if "settle_time_omega" not in p or "settle_time_omega" not in b:
        return None
    tp, tb = p["settle_time_omega"], b["settle_time_omega"]
    return tp is not None and (tb is None or tp < tb)


def v_fig12(r: dict, th: dict) -> str:
    p, b = r["proposed"], r["baseline"]
    gentler = p["tv_omega"] < b["tv_omega"] and p["max_abs_omega"] < b["max_abs_omega"]
    if not gentler:
        return "not reproduced"
    return "reproduced" if converges_earlier(p, b) else "partly"


def paper_S(role: str, th: dict) -> float:
    return th[f"paper_S_fig13_{role}"]


def v_fig13(r: dict, th: dict) -> str:
    tol = th["S_tol"]
    rest = {role: at_rest(m, th) and m.get("S_rest") is not None for role, m in r.items()}
    off = [role for role, m in r.items() if rest[role] and (abs(m["S_rest"] - paper_S(role, th)) > tol or
                                                            (m.get("S_speed_rest") or float("-inf")) > paper_S(role, th) + tol)]
    if off:
        return "not reproduced (magnitude)"
    return "reproduced" if all(rest.values()) else "not checkable"


def v_fig14(r: dict, th: dict) -> str:
    cases = sorted({k.split()[0] for k in r})
    pairs = [(r[f"{c} proposed"], r[f"{c} baseline"]) for c in cases]
    close = all(abs(a["S_final"] - th["fig14_proposed"]) <= th["S_tol"]
                and th["fig14_baseline_low"] <= b["S_final"] <= th["fig14_baseline_high"] for a, b in pairs)
    lower = all(a["S_final"] < b["S_final"] - th["fig14_margin"] for a, b in pairs)
    return "reproduced" if close else ("partly" if lower else "not reproduced")


def v_t8_input(pairs: list, th: dict) -> str:
    if not pairs:
        return "not checkable"
    if all(a["time_outside_omega"] == 0 and b["time_outside_omega"] > 0 for _, a, b in pairs):
        return "reproduced"
    if all(a["time_outside_omega_mpc"] == 0 and b["time_outside_omega"] > 0 for _, a, b in pairs):
        return "partly"
    return "not reproduced"


def v_t8_state(pairs: list, th: dict) -> str:
    differ = [(a, b) for _, a, b in pairs if not (a["time_outside_eps"] == 0 and b["time_outside_eps"] == 0)]
    if not differ:
        return "not checkable"
    less = [a["time_outside_eps"] < b["time_outside_eps"] for a, b in differ]
    return "reproduced" if all(less) else ("partly" if any(less) else "not reproduced")


def v_t8_S(pairs: list, th: dict) -> str:
    if not pairs:
        return "not checkable"
    lower = [a["S_rest"] < b["S_rest"] for _, a, b in pairs]
    return "reproduced" if all(lower) else ("partly" if any(lower) else "not reproduced")


def v_thm1(runs: list, th: dict) -> str:
    premise = [m for _, m in runs if m.get("theorem1_condition_half")]
    if not premise:
        return "not checkable"
    collided = any(m["status"] == "collision" for m in premise)
    rises = [m["max_dV"] for m in premise if m["reading"] == "exact" and fine_step(m)]
    if collided or (rises and max(rises) > th["dV_tol"]):
        return "not reproduced"
    return "reproduced" if any(m["status"] == "collision" for _, m in runs) else "partly"


def v_thm3(runs: list, th: dict) -> str:
    runs = [(n, m) for n, m in runs if fine_step(m)]
    ok = all(m["reached"] for _, m in runs) and all(
        m.get("target_equilibrium_offset") is not None and m["target_equilibrium_offset"] < th["equilibrium_tol"]
        for _, m in runs if m["reading"] == "exact")
    return "reproduced" if ok else "not reproduced"


VERDICTS = {name[2:]: fn for name, fn in globals().items() if name.startswith("v_") and callable(fn)}


# ---------------------------------------------------------------------------------------
# Applying the rules
# ---------------------------------------------------------------------------------------
def case_thresholds(th: dict, case: dict) -> dict:
    """The thresholds a case is judged at: ``th`` with the case's ``thresholds`` ({name: name of
    another threshold}) applied, e.g. {arrive_distance: arrive_distance_loose}."""
    over = case.get("thresholds") or {}
    bad = [f"{k}: {v}" for k, v in over.items() if k not in th or v not in th]
    if bad:
        raise ValueError(f"conf/claims.yaml: case {case.get('name')!r}: unknown thresholds {', '.join(bad)}")
    return {**th, **{k: th[v] for k, v in over.items()}}


WORST_FIRST = ("not reproduced", "not checkable", "partly", "reproduced")


def _at_end(runs, end: str):
    """``runs`` (a role -> metrics mapping, or a list of (label, metrics...) tuples) with every
    rounding-sensitive number at the ``lo`` or ``hi`` end of its stored range."""
    from blfmpc.analysis.stability import Ranged, RangedInt, Reads

    def one(m):
        return Reads({k: (getattr(v, end) if isinstance(v, (Ranged, RangedInt)) else v) for k, v in m.items()})
    if isinstance(runs, dict):
        return {role: one(m) for role, m in runs.items()}
    return [(t[0], *(one(m) for m in t[1:])) for t in runs]


def stable_verdict(vfn, tracked, runs, th) -> str:
    """The rule's verdict; when it differs with the rounding-sensitive numbers at either end of
    their stored ranges, every verdict seen there, worst first, joined by "or" (counted as the
    worst), so the text does not depend on where in its range this machine's value fell."""
    nominal = vfn(tracked, th)
    ends = set()
    for end in ("lo", "hi"):
        moved = _at_end(runs, end)
        ends.add(vfn(moved, th))
        # what the rule read at either end counts too: the metrics it reads must not depend on where the values fell
        pairs = zip(tracked.values(), moved.values()) if isinstance(tracked, dict) else (
            (a, b) for ta, tb in zip(tracked, moved) for a, b in zip(ta[1:], tb[1:]))
        for a, b in pairs:
            a.read |= b.read
    if len(ends) == 1 and nominal in ends:
        return nominal
    seen = ends if len(ends) > 1 else ends | {nominal}
    rank = lambda v: next((i for i, w in enumerate(WORST_FIRST) if v.startswith(w)), len(WORST_FIRST))  # noqa: E731
    return " or ".join(sorted(seen, key=lambda v: (rank(v), v)))


def verdict_word(verdict: str) -> str:
    """The verdict's word of `VERDICT_WORDS` ('not reproduced (magnitude)' is 'not reproduced')."""
    return next(v for v in reversed(VERDICT_WORDS) if verdict.startswith(v))


def counts(rows: list[dict]) -> dict:
    """Claims per verdict under our default readings ('not reproduced (magnitude)' is 'not
    reproduced'; a rounding-sensitive 'partly or reproduced' counts as its first, the worst)."""
    out = {v: 0 for v in VERDICT_WORDS}
    for r in rows:
        out[verdict_word(r["verdict"])] += 1
    return out


# ---------------------------------------------------------------------------------------
# The Table 5 search: escaping the trap
# ---------------------------------------------------------------------------------------
def escapes(entry: dict, th: dict) -> bool:
    """A closed-loop run that is not trapped: it reaches P_T or rests at the field's rest point next to it."""
    return at_rest(entry["closed"], th)


def flow_escapes(fl: dict, th: dict) -> bool:
    """The flow line reaches P_T or ends at the field's rest point next to it."""
    near = fl.get("end_to_target_equilibrium")
    return fl["status"] == "target" or (fl["status"] == "rest" and near is not None and near < th["rest_tol"])


def agreement(S: dict, th: dict) -> dict:
    """Per reading: (variants, those where the closed loop and the flow line disagree on escaping)."""
    entries = [(f"K_o,1 = {k}", e) for k, v in S["K_o1"].items() for e in v.items()]
    entries += [(f"sigma_{j} x {fac}", e) for j, sw in S["sigma"].items() for fac, x in sw.items() for e in x["readings"].items()]
    entries += [(a["name"], e) for _, a in S["alternatives"].items() for e in a["readings"].items()]
    out: dict = {}
    for name, (rd, e) in entries:
        n, dis = out.setdefault(rd, [0, []])
        out[rd][0] += 1
        if escapes(e, th) != flow_escapes(e["flow"], th):
            dis.append(name)
    return out
