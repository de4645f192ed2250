"""The report's verdict rules on small synthetic metrics (each rule of conf/claims.yaml, with the
cases of issue 11: a run 1 m off P_T, 0 s vs 0 s, the corrected Theorem 1 premise), and the
agreement of conf/claims.yaml, REPLICATION.md and the summaries of README.md and docs/index.md with the
committed metrics."""

from __future__ import annotations

import json
import re
import string
from pathlib import Path

import pytest

from blfmpc.analysis import claims as cl
from blfmpc.pipeline import claim_rows as cr
from blfmpc.pipeline import report_search as rs
from blfmpc.pipeline import report as rp

ROOT = Path(__file__).resolve().parent.parent
TH = rp.load_claims()["thresholds"]


def run(**kw) -> dict:
    """A synthetic run that reached P_T cleanly at the 0.01 s step; keywords change it."""
    m = {"status": "reached", "reached": True, "final_distance": 0.05, "final_to_target_equilibrium": 0.04,
         "target_equilibrium_offset": 0.0, "final_x": 0.0, "final_y": 0.0, "time_to_goal": 30.0, "duration": 30.0,
         "steps": 3001, "settle_time_e": 8.0, "final_abs_e_psiG": 0.0, "tv_e_psiG": 1.0, "tv_omega": 5.0,
         "max_abs_omega": 3.0, "max_abs_e_psiG": 0.8, "time_outside_eps": 0.0, "time_outside_eps_mpc": 0.0,
         "time_outside_omega": 0.0, "time_outside_omega_mpc": 0.0, "clearance_de": 1.0, "clearance_m": 0.5,
         "clearance_rect_m": 0.5, "path_length": 12.0, "S_final": 1.0, "S_rest": 1.0, "S_speed_rest": 0.5,
         "theorem1_condition": True, "theorem1_condition_half": True, "max_dV": 0.0, "reading": "exact",
         "mpc_fallbacks": 0, "final_d_G": 0.0}
    m.update(kw)
    return m


def rest(distance: float, **kw) -> dict:
    """Stalled at the field's rest point next to P_T, ``distance`` m from P_T."""
    return run(status="stalled", reached=False, final_distance=distance, final_to_target_equilibrium=0.001,
               time_to_goal=None, **kw)


TRAPPED = run(status="stalled", reached=False, final_distance=8.5, final_to_target_equilibrium=8.6, time_to_goal=None)


# --- arrival -------------------------------------------------------------------------------
def test_a_run_resting_1_m_off_the_target_has_not_arrived():
    m = rest(1.01)
    assert cl.at_rest(m, TH) and not cl.arrived(m, TH)
    assert cl.v_fig9({"run": m}, TH) == "partly (1.010 m from P_T)"


def test_arrival_needs_both_the_rest_point_and_the_distance():
    assert cl.arrived(run(), TH)
    assert cl.arrived(rest(TH["arrive_distance"] * 0.5), TH)
    assert cl.v_fig9({"run": rest(TH["arrive_distance"] * 0.5)}, TH) == f"reproduced ({TH['arrive_distance'] * 0.5:.3f} m from P_T)"
    far_from_rest_point = run(status="stalled", reached=False, final_distance=0.05, final_to_target_equilibrium=0.5)
    assert not cl.at_rest(far_from_rest_point, TH) and not cl.arrived(far_from_rest_point, TH)
    assert cl.v_fig9({"run": TRAPPED}, TH) == "not reproduced (8.500 m from P_T)"
    timeout = run(status="timeout", reached=False, final_distance=0.05, final_to_target_equilibrium=0.0)
    assert not cl.at_rest(timeout, TH)


# --- Table 8, state constraints --------------------------------------------------------------
def test_zero_vs_zero_seconds_outside_the_band_is_not_checkable():
    assert cl.v_t8_state([("s", run(), run())], TH) == "not checkable"
    assert cl.v_t8_state([], TH) == "not checkable"
    assert cl.v_t8_state([("s", run(), run()), ("t", run(), run(time_outside_eps=0.5))], TH) == "reproduced"
    assert cl.v_t8_state([("t", run(time_outside_eps=0.5), run())], TH) == "not reproduced"
    assert cl.v_t8_state([("a", run(), run(time_outside_eps=0.5)), ("b", run(time_outside_eps=0.5), run())], TH) == "partly"


# --- Theorem 1 -------------------------------------------------------------------------------
def test_theorem1_uses_the_corrected_premise_and_needs_a_check_that_can_fail():
    # a collision of a run meeting only the printed premise V(0) < min K_o is not a counterexample
    printed_only = run(status="collision", reached=False, theorem1_condition=True, theorem1_condition_half=False)
    safe = run()
    assert cl.v_thm1([("a", printed_only), ("b", safe)], TH) == "reproduced"
    assert cl.v_thm1([("a", printed_only)], TH) == "not checkable"
    # a collision under the corrected premise V(0) < min K_o / 2 is
    assert cl.v_thm1([("a", run(status="collision", reached=False))], TH) == "not reproduced"
    # no run collides anywhere: the no-collision half cannot fail
    assert cl.v_thm1([("b", safe)], TH) == "partly"
    # V rising under the exact reading at the 0.01 s step fails it; at a 1 s step or printed it does not count
    assert cl.v_thm1([("b", run(max_dV=1e-3))], TH) == "not reproduced"
    assert cl.v_thm1([("b", run(max_dV=1e-3, reading="printed"))], TH) == "partly"
    assert cl.v_thm1([("b", run(max_dV=1e-3, duration=200.0, steps=201))], TH) == "partly"


def test_theorem3_needs_every_fine_step_run_at_the_target_and_a_field_zero_there():
    assert cl.v_thm3([("a", run()), ("b", run(duration=200.0, steps=201, reached=False, status="timeout"))], TH) == "reproduced"
    assert cl.v_thm3([("a", run()), ("b", TRAPPED)], TH) == "not reproduced"
    assert cl.v_thm3([("a", run(target_equilibrium_offset=0.1))], TH) == "not reproduced"
    assert cl.v_thm3([("a", run(target_equilibrium_offset=0.1, reading="printed"))], TH) == "reproduced"


# --- S (Figures 13, 14; Table 8) -------------------------------------------------------------
def test_fig13_magnitude_and_comparability():
    p, b = TH["paper_S_fig13_proposed"], TH["paper_S_fig13_baseline"]
    good = {"proposed": run(S_rest=p, S_speed_rest=p - 0.5), "baseline": run(S_rest=b, S_speed_rest=b - 0.5)}
    assert cl.v_fig13(good, TH) == "reproduced"
    # both at rest, S comparable, direction as Table 8 but magnitude out (the printed Table 5 runs)
    assert cl.v_fig13({"proposed": rest(0.26, S_rest=1.91, S_speed_rest=1.47),
                       "baseline": rest(1.01, S_rest=2.48, S_speed_rest=1.34)}, TH) == "not reproduced (magnitude)"
    # the speed term alone out of reach is enough
    assert cl.v_fig13({"proposed": run(S_rest=p, S_speed_rest=p + TH["S_tol"] + 0.01),
                       "baseline": TRAPPED}, TH) == "not reproduced (magnitude)"
    # a trapped run and nothing to compare
    assert cl.v_fig13({"proposed": TRAPPED, "baseline": dict(TRAPPED)}, TH) == "not checkable"
    assert cl.v_fig13({"proposed": TRAPPED, "baseline": run(S_rest=b)}, TH) == "not checkable"


def test_fig14_rule():
    r = lambda a, b: {"case1 proposed": run(S_final=a), "case1 baseline": run(S_final=b),  # noqa: E731
                      "case2 proposed": run(S_final=a), "case2 baseline": run(S_final=b)}
    assert cl.v_fig14(r(1.1, 3.5), TH) == "reproduced"
    assert cl.v_fig14(r(1.5, 2.5), TH) == "partly"
    assert cl.v_fig14(r(8.0, 8.0), TH) == "not reproduced"


def test_t8_S_and_input_rules():
    assert cl.v_t8_S([("a", run(S_rest=1.0), run(S_rest=2.0))], TH) == "reproduced"
    assert cl.v_t8_S([("a", run(S_rest=1.0), run(S_rest=2.0)), ("b", run(S_rest=2.0), run(S_rest=1.0))], TH) == "partly"
    assert cl.v_t8_S([("a", run(S_rest=2.0), run(S_rest=1.0))], TH) == "not reproduced"
    assert cl.v_t8_S([], TH) == "not checkable"
    assert cl.v_t8_input([("a", run(), run(time_outside_omega=0.7))], TH) == "reproduced"
    assert cl.v_t8_input([("a", run(time_outside_omega=0.01), run(time_outside_omega=0.7))], TH) == "partly"
    assert cl.v_t8_input([("a", run(time_outside_omega=0.01, time_outside_omega_mpc=0.01), run(time_outside_omega=0.7))],
                         TH) == "not reproduced"
    assert cl.v_t8_input([("a", run(), run())], TH) == "not reproduced"


def test_pair_selection_takes_every_scenario_where_both_reach():
    R = {t: {"runs": {}} for t in rp.TABLES}
    R["table6"]["runs"] = {"case1__proposed__exact": run(), "case1__baseline__exact": run()}
    R["table5"]["runs"] = {"case1__proposed__exact": TRAPPED, "case1__baseline__exact": run(),
                           "case1__proposed__printed": rest(0.26), "case1__baseline__printed": rest(1.01)}
    I = {"v": {"variants": {"x": {"tables": {"table7": {"case2__proposed__exact": run(), "case2__baseline__exact": run(),
                                                        "case2__proposed_unconstrained__exact": run()}}}}}}
    reached = cr.select("both_reached", ["paper", "v=x"], R, I, TH)
    assert sorted(n for n, _, _ in reached) == ["table6 case1 (exact)", "v=x: table7 case2 (exact)"]
    at_rest = cr.select("both_at_rest", ["paper"], R, I, TH)
    assert sorted(n for n, _, _ in at_rest) == ["table5 case1 (printed)", "table6 case1 (exact)"]
    prop = cr.select("proposed", ["paper"], R, I, TH)
    assert sorted(n for n, _ in prop) == ["table5/case1__proposed__exact", "table5/case1__proposed__printed",
                                          "table6/case1__proposed__exact"]


# --- the other figure rules --------------------------------------------------------------------
def test_figure_rules_5_to_12():
    assert cl.v_fig5({"a": run(), "b": run()}, TH) == "reproduced"
    assert cl.v_fig5({"a": run(), "b": run(settle_time_e=None)}, TH) == "not reproduced"
    u = run(tv_e_psiG=50.0, time_outside_omega=1.0, time_outside_omega_mpc=1.0)
    assert cl.v_fig6({"unconstrained": u, "constrained": run(tv_e_psiG=9.0)}, TH) == "reproduced"
    assert cl.v_fig6({"unconstrained": u, "constrained": run(tv_e_psiG=9.0, time_outside_eps=0.04)}, TH) == "partly"
    assert cl.v_fig6({"unconstrained": run(tv_e_psiG=0.96), "constrained": run(tv_e_psiG=2.45)}, TH) == "not reproduced"
    assert cl.v_fig7({"unconstrained": u, "constrained": run()}, TH) == "reproduced"
    assert cl.v_fig7({"unconstrained": u, "constrained": run(time_outside_omega=0.04)}, TH) == "partly"
    assert cl.v_fig7({"unconstrained": run(), "constrained": run()}, TH) == "not reproduced"
    assert cl.v_fig8({"run": run()}, TH) == "reproduced"
    assert cl.v_fig8({"run": run(clearance_de=-0.1)}, TH) == "not reproduced"
    e, c = run(path_length=12.7, clearance_rect_m=0.55), run(path_length=13.1, clearance_rect_m=0.82)
    assert cl.v_fig10({"ellipse": e, "circle": c, "circle x": c}, TH) == "reproduced"
    assert cl.v_fig10({"ellipse": e, "circle": c, "circle x": run(path_length=12.6, clearance_rect_m=0.45)}, TH) \
        == "partly (rests on the circle's Gaussian form: not with x)"
    assert cl.v_fig10({"ellipse": e, "circle": e}, TH) == "not reproduced"
    assert cl.v_fig11({"proposed": run(tv_e_psiG=1.0, settle_time_e=12.0), "baseline": run(tv_e_psiG=2.0, settle_time_e=7.0)}, TH) == "reproduced"
    assert cl.v_fig11({"proposed": run(tv_e_psiG=1.0, settle_time_e=5.0), "baseline": run(tv_e_psiG=2.0, settle_time_e=7.0)}, TH) == "partly"
    assert cl.v_fig11({"proposed": run(tv_e_psiG=2.3), "baseline": run(tv_e_psiG=1.1)}, TH) == "not reproduced"
    # gentler, convergence not recorded: only partly (tests/test_claims_review.py: the convergence half)
    assert cl.v_fig12({"proposed": run(), "baseline": run(tv_omega=30.0, max_abs_omega=15.0)}, TH) == "partly"
    assert cl.v_fig12({"proposed": run(), "baseline": run(tv_omega=30.0)}, TH) == "not reproduced"


def test_counts_put_magnitude_with_not_reproduced():
    rows = [{"verdict": v} for v in ("reproduced", "partly", "not reproduced (magnitude)", "not reproduced", "not checkable")]
    assert cl.counts(rows) == {"reproduced": 1, "partly": 1, "not reproduced": 2, "not checkable": 1}


def test_intervals_text():
    assert rs._intervals([60, 61, 62, 63], [True, True, False, False]) == "60-61 escapes, 62-63 trapped"
    assert rs._intervals([1], [False]) == "1 trapped"


# --- the claims file and the committed outputs -----------------------------------------------
def _committed():
    R = {t: json.loads((ROOT / "results" / t / "metrics.json").read_text()) for t in rp.TABLES}
    I = json.loads((ROOT / "results" / "interpretations" / "metrics.json").read_text())
    S = json.loads((ROOT / "results" / "table5_search" / "metrics.json").read_text())
    return R, I, S


def test_every_claim_names_a_rule_and_its_runs_exist():
    C = rp.load_claims()
    R, I, _ = _committed()
    for c in C["claims"]:
        assert c["verdict"] in cl.VERDICTS, c["id"]
        assert c["id"] in cr.OURS or c["verdict"] in cr.OURS, c["id"]
        names = {f for _, f, _, _ in string.Formatter().parse(c["rule"]) if f}
        assert names <= set(C["thresholds"]), (c["id"], names)
        for case in c.get("cases", []):
            for ref in case["runs"].values():
                cr.resolve(ref, R, I)   # KeyError if a run is missing
    rows = cr.evaluate_claims(C, R, I)
    assert all(any(r["verdict"].startswith(v) for v in cl.VERDICT_WORDS) for r in rows)


def _summary_block(path: Path) -> str:
    text = path.read_text()
    return re.search(re.escape(rp.SUMMARY_START) + r"\n(.*?)\n" + re.escape(rp.SUMMARY_END), text, re.S).group(1)


def test_readme_summary_matches_the_report():
    """README's block is the short list: the counts per verdict, then one line per claim not reproduced."""
    R, I, S = _committed()
    block = _summary_block(ROOT / "README.md")
    assert block == rp.readme_summary(R, I, S)
    from blfmpc.analysis.stability import ranged

    rows = cr.evaluate_claims(rp.load_claims(), ranged(R), ranged(I))   # as the report reads them (issue 18)
    n = cl.counts(rows)
    lines = block.splitlines()
    assert all(line.startswith("- ") for line in lines) and len(lines) <= 20
    assert lines[0].startswith(f"- {len(rows)} claims,") and (
        f"{n['reproduced']} reproduced, {n['partly']} partly, {n['not reproduced']} not reproduced, "
        f"{n['not checkable']} not checkable.") in lines[0]
    assert [line for line in lines if line.startswith("- Not reproduced: ")] == [
        f"- Not reproduced: {r['short']}." for r in rows if cl.verdict_word(r["verdict"]) == "not reproduced"]
    assert n["not reproduced"] > 0   # the committed claims have some: the lines above are not vacuous


def test_docs_summary_is_replications_summary_paragraph():
    R, I, S = _committed()
    block = _summary_block(ROOT / "docs" / "index.md")
    assert block == rp.docs_summary(R, I, S)   # exact: text rendered from the committed metrics, both sides
    assert f"## Summary\n\n{block}\n" in (ROOT / "REPLICATION.md").read_text()


def test_summary_markers_missing_is_one_line_error():
    from blfmpc.pipeline.io import OutputError

    with pytest.raises(OutputError, match=r"^docs/index.md: no summary markers"):
        rp.readme_with_summary("# no markers\n", "text", "docs/index.md")
    assert rp.readme_with_summary(f"a\n{rp.SUMMARY_START}\nold\n{rp.SUMMARY_END}\nb\n", "new") == \
        f"a\n{rp.SUMMARY_START}\nnew\n{rp.SUMMARY_END}\nb\n"


def test_replication_md_is_rendered_from_the_committed_metrics():
    R, I, S = _committed()
    assert (ROOT / "REPLICATION.md").read_text() == rp.render(R, I, S)


# --- the metric the Figure 13 rule needs -------------------------------------------------------
def test_speed_term_of_S_is_a_lower_bound_computed_from_the_speed_profile():
    """S_speed_rest = ln(sum_j v_j^2 / 2 dt) over the rows before rest, and never above S_rest."""
    import math

    import numpy as np

    from blfmpc.guidance.controllers import ProposedController
    from blfmpc.sim.metrics import run_metrics
    from blfmpc.plants import Unicycle
    from blfmpc.geometry.case import Scenario
    from blfmpc.sim.simulate import simulate
    from paper import P, paper_ellipse

    scen = Scenario(start=(0.0, 0.0, 0.0), target=(5.0, 6.0), obstacles=(paper_ellipse((3.0, 3.0), 2.0, 1.0),))
    res = simulate(scen.world, Unicycle(), ProposedController(scen.target, scen.obstacles, P["field"], P["speed"], P["proposed"], P["mpc"]),
                   P["sim"])
    m = run_metrics(res, settle_tol=P["settle_tol"])
    v, dt = res.data["v"], res.settings.dt
    k = int(round(res.reached_at / dt))
    assert m["S_speed_rest"] == pytest.approx(math.log(float(np.sum(v[:k] ** 2) * dt / 2)), rel=1e-9)
    assert m["S_speed_rest"] < m["S_rest"]
    # with v about v_max over the path, the bound is about ln(v_max / 2 x path length)
    assert m["S_speed_rest"] == pytest.approx(math.log(P["speed"].v_max / 2 * m["path_length"]), abs=0.3)
    for t in rp.TABLES:
        for rm in json.loads((ROOT / "results" / t / "metrics.json").read_text())["runs"].values():
            if rm["S_rest"] is not None:
                assert rm["S_speed_rest"] <= rm["S_rest"] + 1e-12


def test_search_agreement_counts_closed_loop_vs_flow_line():
    flow_rest = {"status": "rest", "end_to_target_equilibrium": 0.001, "end_distance": 0.26}
    flow_trap = {"status": "rest", "end_to_target_equilibrium": 8.6, "end_distance": 8.5}
    assert cl.flow_escapes(flow_rest, TH) and not cl.flow_escapes(flow_trap, TH)
    assert cl.flow_escapes({"status": "target", "end_to_target_equilibrium": None}, TH)
    S = {"K_o1": {"81": {"exact": {"closed": rest(0.11), "flow": flow_rest}},
                  "82": {"exact": {"closed": TRAPPED, "flow": flow_rest}}},
         "sigma": {"1": {"1": {"readings": {"exact": {"closed": TRAPPED, "flow": flow_trap}}}}},
         "alternatives": {"x": {"name": "x", "readings": {"exact": {"closed": run(), "flow": flow_trap}}}}}
    assert cl.agreement(S, TH) == {"exact": [4, ["K_o,1 = 82", "x"]]}
