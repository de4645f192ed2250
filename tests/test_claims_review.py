"""The rules changed by the third review (issue 22) on synthetic metrics: Figure 6 judged after
the first entry into the band, Figure 9 with its distance and a second tolerance, Figure 10
naming the circle forms, Figure 12's convergence time, Table 8 counting scenarios once,
Theorem 1's scenario count, the rotation sweep's paragraph, the Table 5 search's radical
reading and the distances of its escaping runs."""

from __future__ import annotations

import copy
import math

import pytest

from blfmpc.analysis import claims as cl
from blfmpc.pipeline import claim_rows as cr
from blfmpc.pipeline import report_search as rs
from blfmpc.pipeline import report as rp
from blfmpc.pipeline import table5_search as ts

from tests.test_report import TH, TRAPPED, rest, run


# --- Figure 6 ---------------------------------------------------------------------------------
def test_fig6_discounts_the_initial_error_and_judges_after_the_first_entry():
    u = run(tv_e_psiG=52.7, time_outside_eps_after_entry=0.12)
    # starts outside the band (0.04 s), never leaves it after entering: reproduced
    k = run(tv_e_psiG=9.0, time_outside_eps=0.04, time_outside_eps_after_entry=0.0)
    assert cl.v_fig6({"unconstrained": u, "constrained": k}, TH) == "reproduced"
    # leaves it after the entry, only outside the MPC branch: partly
    k2 = run(tv_e_psiG=9.0, time_outside_eps=0.5, time_outside_eps_after_entry=0.3, time_outside_eps_mpc=0.0)
    assert cl.v_fig6({"unconstrained": u, "constrained": k2}, TH) == "partly"
    # leaves it inside the MPC branch: not reproduced
    k3 = run(tv_e_psiG=9.0, time_outside_eps_after_entry=0.3, time_outside_eps_mpc=0.1)
    assert cl.v_fig6({"unconstrained": u, "constrained": k3}, TH) == "not reproduced"
    # never enters the band, or fluctuates more: not reproduced
    assert cl.v_fig6({"unconstrained": u, "constrained": run(tv_e_psiG=9.0, time_outside_eps_after_entry=None)}, TH) \
        == "not reproduced"
    assert cl.v_fig6({"unconstrained": u, "constrained": run(tv_e_psiG=60.0, time_outside_eps_after_entry=0.0)}, TH) \
        == "not reproduced"
    # metrics recorded before the key existed: judged on the whole run, as before
    assert cl.v_fig6({"unconstrained": u, "constrained": run(tv_e_psiG=9.0, time_outside_eps=0.04)}, TH) == "partly"


def test_fig6_headline_is_the_control_cycle_reading_and_the_summary_says_so():
    c = rp.load_claims()
    fig6 = next(x for x in c["claims"] if x["id"] == "fig6")
    assert "T = 0.2 s" in fig6["cases"][0]["name"] and fig6["cases"][0]["runs"]["constrained"].startswith("mpc_sampling=zoh_omega:")
    rows = [{"label": "6", "headline": fig6["headline"], "short": "s", "verdict": "reproduced",
             "cases": [("a", "reproduced", "")], "rests_on": [[]]}]
    assert f"Fig. 6: {fig6['headline']}" in cr.summary(rows, None, TH)
    assert f"Fig. 6: {fig6['headline']}" in cr.short_summary(rows, None, TH)


# --- Figure 9 ---------------------------------------------------------------------------------
def test_fig9_verdict_carries_the_distance_and_a_second_tolerance_can_change_it():
    m = rest(0.261)
    assert cl.v_fig9({"run": m}, TH) == "partly (0.261 m from P_T)"
    loose = cl.case_thresholds(TH, {"name": "x", "thresholds": {"arrive_distance": "arrive_distance_loose"}})
    assert loose["arrive_distance"] == TH["arrive_distance_loose"] and TH["arrive_distance"] == 0.1
    assert cl.v_fig9({"run": m}, loose) == "reproduced (0.261 m from P_T)"
    assert cl.v_fig9({"run": rest(TH["arrive_distance_loose"] + 0.1)}, loose).startswith("partly")
    assert cl.v_fig9({"run": TRAPPED}, loose).startswith("not reproduced")
    assert cl.v_fig9({"run": run()}, loose) == "reproduced"   # reached: no distance to report


def test_a_case_naming_an_unknown_threshold_is_a_one_line_error():
    with pytest.raises(ValueError, match=r"^conf/claims.yaml: case 'x': unknown thresholds arrive_distance: nope$"):
        cl.case_thresholds(TH, {"name": "x", "thresholds": {"arrive_distance": "nope"}})


def test_a_verdict_that_differs_only_in_its_distance_is_not_another_verdict():
    rows = [{"label": "9", "short": "nine", "verdict": "partly (0.261 m from P_T)", "rests_on": [[], []],
             "cases": [("a", "partly (0.261 m from P_T)", ""), ("b", "partly (0.115 m from P_T)", "")]}]
    assert "Another reading" not in cr.short_summary(rows, None, TH)
    assert "Where the reading decides" not in cr.summary(rows, None, TH)
    rows[0]["cases"][1] = ("b", "reproduced (0.115 m from P_T)", "")
    assert "Another reading changes the verdict on nine: reproduced (0.115 m from P_T) (b)" in cr.short_summary(rows, None, TH)


# --- Figure 10 --------------------------------------------------------------------------------
def test_fig10_names_every_circle_form_it_fails_under():
    e, c = run(path_length=12.77, clearance_rect_m=0.551), run(path_length=13.06, clearance_rect_m=0.82)
    classic = run(path_length=12.71, clearance_rect_m=0.449)        # the circle both shorter and closer
    ok = run(path_length=13.2, clearance_rect_m=0.9)
    assert cl.v_fig10({"ellipse": e, "circle": c, "circle rectangle/classic": classic, "circle ellipse/scaled": ok}, TH) \
        == "partly (rests on the circle's Gaussian form: not with rectangle/classic)"
    assert cl.v_fig10({"ellipse": e, "circle": c, "circle a": classic, "circle b": classic}, TH).endswith("not with a, b)")
    assert cl.v_fig10({"ellipse": e, "circle": c, "circle ellipse/scaled": ok}, TH) == "reproduced"


# --- Figure 12 --------------------------------------------------------------------------------
def test_fig12_needs_a_faster_convergence_for_reproduced():
    b = run(tv_omega=30.0, max_abs_omega=15.0, settle_time_omega=18.93)
    assert cl.v_fig12({"proposed": run(settle_time_omega=17.0), "baseline": b}, TH) == "reproduced"
    assert cl.v_fig12({"proposed": run(settle_time_omega=19.71), "baseline": b}, TH) == "partly"     # slower
    assert cl.v_fig12({"proposed": run(settle_time_omega=None), "baseline": b}, TH) == "partly"      # never settles
    assert cl.v_fig12({"proposed": run(settle_time_omega=30.0),
                       "baseline": run(tv_omega=30.0, max_abs_omega=15.0, settle_time_omega=None)}, TH) == "reproduced"
    assert cl.v_fig12({"proposed": run(settle_time_omega=1.0), "baseline": run(tv_omega=30.0, settle_time_omega=18.9)}, TH) \
        == "not reproduced"                                                                          # peak not lower
    assert "not faster" in cr.o_fig12({"proposed": run(settle_time_omega=19.71), "baseline": b}, TH)


# --- Table 8: scenarios counted once ------------------------------------------------------------
def _tables(**runs):
    R = {t: {"runs": {}} for t in rp.TABLES}
    for key, m in runs.items():
        t, rid = key.split("__", 1)
        R[t]["runs"][rid] = m
    return R


def test_table7_case1_at_the_fine_step_is_table6s_scenario_and_counts_once():
    R = _tables(table6__case1__proposed__exact=run(), table6__case1__baseline__exact=run(time_outside_omega=0.7))
    fine = {"case1__proposed__exact": run(), "case1__baseline__exact": run(time_outside_omega=0.7),
            "case2__proposed__exact": run(), "case2__baseline__exact": run(time_outside_omega=1.2)}
    I = {"table7_step": {"variants": {"max_step_variable": {"tables": {"table7": fine}},
                                      "literal": {"tables": {"table7": copy.deepcopy(fine)}}}}}
    pairs = cr.select("both_reached", ["paper", "table7_step=max_step_variable"], R, I, TH)
    assert [p[0] for p in pairs] == ["table6 case1 (exact) = table7_step=max_step_variable: table7 case1 (exact)",
                                     "table7_step=max_step_variable: table7 case2 (exact)"]
    # at the 1 s step (the literal reading) Table 7 case 1 is a scenario of its own
    assert len(cr.select("both_reached", ["paper", "table7_step=literal"], R, I, TH)) == 3
    # a different reading is a different scenario
    assert cr.scenario_key("table6", "case1", run()) != cr.scenario_key("table6", "case1", run(reading="printed"))
    assert cr.scenario_key("table6", "case1", run()) == cr.scenario_key("table7", "case1", run(), "table7_step=max_step_variable")
    assert cr.scenario_key("table6", "case1", run()) != cr.scenario_key("table7", "case1", run())


# --- Theorem 1 ----------------------------------------------------------------------------------
def test_theorem1_counts_distinct_scenarios_and_says_when_V_never_rises():
    runs = [("table2/case1__proposed__exact", run()), ("table3/case1__proposed__exact", run()),   # one scenario
            ("table3/case1__proposed_unconstrained__exact", run()), ("table4/case1__proposed__exact", run()),
            ("table5/case1__proposed__exact", run(theorem1_condition_half=False, theorem1_condition=False))]
    text = cr.o_thm1(runs, TH)
    assert text.startswith("4 of 5 runs meet the corrected premise")
    assert "2 distinct scenarios" in text and "3 distinct scenario and controller pairs" in text
    assert "V never rises in any of them" in text
    assert "V never rises" not in cr.o_thm1([("table4/case1__proposed__exact", run(max_dV=1e-9))], TH)
    assert cl.v_thm1(runs, TH) == "partly"       # unchanged: no run collides anywhere


# --- the rotation sweep -------------------------------------------------------------------------
def _sweep(lengths: dict, circle: float = 13.06) -> dict:
    runs = {}
    for a, L in lengths.items():
        runs[f"rot{a}__proposed__exact"] = run(path_length=L, clearance_world_m=0.5)
        runs[f"rot{a}__baseline__exact"] = run(path_length=circle, clearance_world_m=0.6)
    return {"runs": runs}


def test_rotation_paragraph_says_where_the_ellipse_is_longer():
    doc = _sweep({-90: 13.0, -45: 13.9, -30: 13.5, 0: 12.8, 45: 12.0, 90: 13.0})
    B = {"comparisons": [{"factor": "construction", "metric": "path_ratio", "n": 50, "ci": [-0.01, 0.01],
                          "a": "ellipse_mpc", "b": "circle_mpc"}]}
    text = "\n".join(rp.rotation_section(doc, B, TH))
    assert "longer than the circle's at -45 to -30 deg (2 of 6 angles)" in text
    assert "shorter at -90 deg, 0 to 90 deg" in text
    assert "from -1.06 m at 45 deg to +0.84 m at -45 deg" in text
    assert "*inconclusive*" in text and "| -45 | reaches P_T | 13.90 |" in text
    assert rp.rotation_section(None, B, TH) == []
    with pytest.raises(ValueError, match="does not name its angle"):
        rp.rotation_section({"runs": {"tilted__proposed__exact": run(), "tilted__baseline__exact": run()}}, None, TH)


def test_angle_ranges_groups_consecutive_sweep_points():
    assert rp._angle_ranges([-30.0, -15.0, 0.0, 15.0], [True, True, False, True]) == "-30 to -15 deg, 15 deg"
    assert rp._angle_ranges([0.0, 15.0], [False, False]) == "none"


# --- the Table 5 search -------------------------------------------------------------------------
def test_radical_transform_takes_square_roots_of_the_listed_cells_only():
    obs = [{"a": 2.0, "b": 3.0, "sigma": 0.25}, {"a": 2.0, "b": 1.0, "sigma": 0.25},
           {"a": 1.0, "b": 2.0, "sigma": 0.36}, {"a": 3.0, "b": 2.0, "sigma": 0.49}]
    out = ts.radicals(obs, {"a": [1, 2, 4], "b": [1, 2, 4]})
    assert [o["a"] for o in out] == pytest.approx([math.sqrt(2), math.sqrt(2), 1.0, math.sqrt(3)])
    assert [o["b"] for o in out] == pytest.approx([math.sqrt(3), 1.0, 2.0, math.sqrt(2)])
    assert [o["sigma"] for o in out] == [0.25, 0.25, 0.36, 0.49] and obs[0]["a"] == 2.0   # input untouched
    spec = ts.load_search()
    rad = {a["key"]: a for a in spec["alternatives"] if a["transform"] == "radicals"}
    assert set(rad) == {"radicals_ab", "radicals_ab_sigma", "radicals_a", "radicals_b"}
    assert rad["radicals_ab_sigma"]["radicals"]["sigma"] == [1, 2, 3]


def test_a_bad_radicals_map_is_a_one_line_config_error(tmp_path, capsys):
    import yaml

    spec = yaml.safe_load(ts.CONFIG.read_text())
    i = next(j for j, a in enumerate(spec["alternatives"]) if a["transform"] == "radicals")
    spec["alternatives"][i]["radicals"] = {"c": [1]}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(spec))
    assert ts.main([str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: alternatives[{i}].radicals = ")


def _entry(closed: dict, flow_status="rest", end=0.0) -> dict:
    return {"closed": closed, "flow": {"status": flow_status, "end_distance": end, "end_to_target_equilibrium": 0.001}}


def test_escape_distances_state_each_tolerance():
    Kd = {"80": {"exact": _entry(rest(0.115))}, "81": {"exact": _entry(rest(0.115))},
          "82": {"exact": _entry(TRAPPED, end=8.5)}, "83": {"exact": _entry(run())}}
    text = "\n".join(rs._escape_distances(Kd, TH))
    assert "(2 values of K_o,1) it rests 0.115 m from P_T" in text
    assert f"within {TH['arrive_distance']} m for 0 of them and within {TH['arrive_distance_loose']} m for 2" in text


def test_radical_paragraph_names_the_reading_and_its_knife_edges():
    closed = {**run(), "target_equilibrium_offset": 6.5e-5}
    trapped = {**TRAPPED, "target_equilibrium_offset": 7e-5}
    alt = lambda name: {"name": name, "what": "w", "why": "y", "contradicts_text": False,   # noqa: E731
                        "readings": {"exact": _entry(closed if name == "radicals on a and b" else trapped)}}
    S = {"alternatives": {"radicals_ab": alt("radicals on a and b"), "radicals_b": alt("radicals on b only")}}
    text = "\n".join(rs._radical_paragraph(S, TH))
    assert "**The radical reading** (radicals on a and b" in text and "exact: closed loop reaches P_T" in text
    assert "6.5e-05 m from it" in text and "*radicals on b only*: exact: closed loop stalled" in text
    assert rs._radical_paragraph({"alternatives": {}}, TH) == []
