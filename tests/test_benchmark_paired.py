"""Paired reach outcomes (issue 20, item 4): the 2 x 2 table per factor pair from a hand-made
run table, the exact McNemar p against hand values, and the remedy verdict that uses it."""

from __future__ import annotations

import pandas as pd
import pytest

from blfmpc.analysis.benchmark_claims import paired_reach_rows, remedy_rows, remedy_section, section
from blfmpc.analysis.stats import paired_outcome, paired_outcomes
from blfmpc.analysis.stats import wilson_interval
from tests.test_benchmark_remedy import _doc


def test_paired_table_from_a_hand_made_run_table():
    # scenario: s1 both reach, s2 a only, s3 a only, s4 b only, s5 neither; s6 only a ran (not paired)
    st = {"a": ["reached", "reached", "reached", "stalled", "timeout", "reached"],
          "b": ["reached", "stalled", "collision", "reached", "stalled"]}
    rows = [{"scenario": f"s{i + 1}", "arm": arm, "status": s} for arm, ss in st.items() for i, s in enumerate(ss)]
    df = pd.DataFrame(rows).sample(frac=1.0, random_state=3)   # order does not matter
    c = paired_outcome(df, "a", "b", "reached")
    assert (c["n"], c["both"], c["a_only"], c["b_only"], c["neither"]) == (5, 1, 2, 1, 1)
    assert c["mcnemar_p"] == 1.0   # binomial(2 of 3, 1/2), two-sided: 2 * (3/8 + 1/8) = 1
    s = paired_outcome(df, "a", "b", "stalled")
    assert (s["a_only"], s["b_only"]) == (1, 2)
    arms = [{"name": "a", "construction": "mvee", "controller": "proposed", "overrides": []},
            {"name": "b", "construction": "min_circle", "controller": "proposed", "overrides": []}]
    out = paired_outcomes(df, arms)
    assert [(o["outcome"], o["factor"]) for o in out] == [("reached", "construction"), ("stalled", "construction"),
                                                          ("collision", "construction")]


def _paired(doc, reached, stalled, collision=(0, 0)):
    """Add the paired outcomes base (a = e) vs remedy (b = e_vortex): (a_only, b_only) each."""
    from blfmpc.analysis.stats import mcnemar_exact

    doc["paired_outcomes"] = [{"a": "e", "b": "e_vortex", "factor": "overrides", "outcome": o, "n": 200, "both": 0,
                               "a_only": ab[0], "b_only": ab[1], "neither": 200 - sum(ab), "mcnemar_p": mcnemar_exact(*ab)}
                              for o, ab in (("reached", reached), ("stalled", stalled), ("collision", collision))]
    return doc


def test_the_paired_test_sees_what_overlapping_intervals_miss():
    """The issue's case: the vortex reaches P_T where the base does not in 22 scenarios and the
    reverse in 0. Unpaired, 108/200 vs 86/200 reached overlap (54.0 % [47.1, 60.8] vs 43.0 %
    [36.3, 49.9]); paired, p = 2 * 0.5**22 = 4.8e-07: reaches P_T more often."""
    doc = _doc(57, 0)
    doc["rates"][1]["reached"] = {"count": 108, "rate": 0.54, "ci": list(wilson_interval(108, 200))}
    doc["rates"][0]["reached"] = {"count": 86, "rate": 0.43, "ci": list(wilson_interval(86, 200))}
    (row,) = remedy_rows(doc)
    assert not row["more_reached"]   # the Wilson rule
    (row,) = remedy_rows(_paired(doc, reached=(0, 22), stalled=(60, 3)))
    assert row["more_reached"] and row["lower_stall"] and row["collision_ok"]
    assert row["verdict"] == "lowers the stall rate, collisions within the interval; reaches P_T more often (paired)"
    text = remedy_section(doc)
    assert "22 / 0 (4.8e-07)" in text and "60 / 3 (" in text and "exact McNemar" in text
    # 5 discordant collisions, none the other way: p = 0.0625, not significant, but the rate 2.5 % exceeds the
    # base's Wilson upper bound 1.9 % (0/200): still flagged
    doc["rates"][1]["collision"] = {"count": 5, "rate": 0.025, "ci": list(wilson_interval(5, 200))}
    (row,) = remedy_rows(_paired(doc, reached=(0, 22), stalled=(60, 3), collision=(0, 5)))
    assert not row["collision_ok"] and "RAISES" in row["verdict"]
    # reached by the base only in 19 scenarios, by the remedy only in 3 (p = 0.00086): it reaches P_T less often
    (row,) = remedy_rows(_paired(_doc(57, 0), reached=(19, 3), stalled=(1, 0)))
    assert row["verdict"] == "no paired change in the stall rate; reaches P_T LESS often (paired)"
    # 8 stalls with the base only vs 2 with the remedy only: p = 0.109, no paired change
    (row,) = remedy_rows(_paired(_doc(57, 0), reached=(0, 3), stalled=(8, 2)))
    assert not row["lower_stall"] and not row["more_reached"] and "no paired change" in row["verdict"]


def test_model_pairs_get_a_paired_reach_reading_in_the_section():
    doc = {"n_scenarios": 200, "set": "generated, seed 1", "scenarios_with_path": 200, "constructions": {"mvee": "x"},
           "rates": [], "comparisons": [],
           "paired_outcomes": [{"a": "ellipse_mpc", "b": "circle_mpc", "factor": "construction", "outcome": "reached",
                                "n": 200, "both": 60, "a_only": 25, "b_only": 10, "neither": 105, "mcnemar_p": 0.0167},
                               {"a": "ellipse_mpc", "b": "ellipse_tanh", "factor": "controller", "outcome": "reached",
                                "n": 200, "both": 80, "a_only": 5, "b_only": 5, "neither": 110, "mcnemar_p": 1.0}]}
    rows = paired_reach_rows(doc)
    assert [r["reading"] for r in rows] == ["`ellipse_mpc` reaches P_T more often", "no paired difference"]
    assert "| `ellipse_mpc` vs `circle_mpc` | construction | 60 | 25 | 10 | 105 | 0.017 |" in section(doc)


def test_remedy_cost_where_the_remedy_acts():
    """s1, s2: both reach, the remedy changed s2 only; s3: the remedy rescues a stall (its path
    ratio 1.6, S_rest 0.2); s4: both stall. The base's medians are over s1, s2."""
    from blfmpc.analysis.stats import remedy_cost

    rows = [("s1", "e", "reached", 1.10, 0.0), ("s1", "v", "reached", 1.10, 0.0),
            ("s2", "e", "reached", 1.20, 0.1), ("s2", "v", "reached", 1.25, 0.1),
            ("s3", "e", "stalled", None, 0.9), ("s3", "v", "reached", 1.60, 0.2),
            ("s4", "e", "stalled", None, 0.8), ("s4", "v", "timeout", None, 0.7)]
    df = pd.DataFrame(rows, columns=["scenario", "arm", "status", "path_ratio", "S_rest"])
    c = remedy_cost(df, "e", "v")
    assert (c["both_reached"], c["acted_where_both"], c["rescued"]) == (2, 1, 1)
    assert (c["rescued_path_ratio"], c["rescued_S_rest"]) == (1.6, 0.2)
    assert c["base_path_ratio"] == pytest.approx(1.15) and c["base_S_rest"] == pytest.approx(0.05)
    doc = _doc(57, 0)
    doc["remedy_costs"] = [{**c, "base": "e", "remedy": "e_vortex"}]
    assert "| `e_vortex` vs `e` | 2 | 1 | 1 | 1.6 / 1.15 | 0.2 / 0.05 |" in remedy_section(doc)


def test_a_peers_own_gains_belong_to_its_method_not_to_the_overrides_factor():
    """A modulation arm tuned by an override of its own section (modulation.rho) still pairs with
    the MPC arm of the same model (controller factor) and with its other-model twin; a field
    override (a remedy) stays a factor of its own."""
    from blfmpc.analysis.stats import factor_pairs

    arm = lambda n, c, ctl, ov=(): {"name": n, "construction": c, "controller": ctl, "overrides": list(ov)}  # noqa: E731
    arms = [arm("e", "mvee", "proposed"), arm("c", "min_circle", "proposed"),
            arm("em", "mvee", "modulation", ["modulation.rho=2.0"]), arm("cm", "min_circle", "modulation", ["modulation.rho=2.0"]),
            arm("cm1", "min_circle", "modulation", ["modulation.rho=1.0"]), arm("ev", "mvee", "proposed", ["field.escape=vortex"])]
    pairs = factor_pairs(arms)
    assert ("e", "em", "controller") in pairs and ("em", "cm", "construction") in pairs
    assert ("cm", "cm1", "controller") in pairs          # other gains: another level of the method
    assert ("em", "cm1", "construction") not in pairs    # differs in model and gains
    assert [p for p in pairs if "ev" in p] == [("e", "ev", "overrides")]


def test_peers_section_names_the_arms_that_meet_the_target_or_says_none_does():
    from blfmpc.analysis.benchmark_claims import peers_section

    def rates(arm, level, n, reached, collision=0):
        r = {"arm": arm, "level": level, "n": n}
        for s, k in (("reached", reached), ("collision", collision), ("stalled", n - reached - collision),
                     ("timeout", 0), ("diverged", 0)):
            r[s] = {"count": k, "rate": k / n, "ci": list(wilson_interval(k, n))}
        return r
    arms = [{"name": "e", "construction": "mvee", "controller": "proposed", "overrides": []},
            {"name": "m", "construction": "mvee", "controller": "modulation", "overrides": []}]
    doc = {"benchmark": "p", "n_scenarios": 40, "set": "generated, seed 1", "arms": arms, "comparisons": [],
           "rates": [rates("e", "0.05", 20, 15), rates("e", "0.2", 20, 5), rates("e", "all", 40, 20),
                     rates("m", "0.05", 20, 20), rates("m", "0.2", 20, 19), rates("m", "all", 40, 39)]}
    text = peers_section(doc)
    assert "at every density level with no collision: `m`." in text
    assert "| e | 50.0 % [35.2, 64.8] | 0.0 % [0.0, 8.8] | 50.0 % [35.2, 64.8] | 0.0 % [0.0, 8.8] | 25.0 % (level 0.2) |" in text
    doc["rates"][4] = rates("m", "0.2", 20, 18, collision=1)   # 90 % at the densest level and a collision
    doc["rates"][5] = rates("m", "all", 40, 38, collision=1)
    assert "No arm reaches P_T in at least 95 %" in peers_section(doc)
    assert peers_section({**doc, "arms": arms[:1]}) == ""   # the paper's arms only: no section
