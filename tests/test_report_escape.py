"""The "Escaping local minima" report section: verdicts and guarantee checks from a
hand-made metrics document (rules applied in code, not by hand)."""

from __future__ import annotations

from blfmpc.analysis.escape_report import arrives, escape_section, guarantee_failures


def _m(status="stalled", final_to_rest=5.0, reached=False, **extra):
    m = {"status": status, "reached": reached, "final_to_rest": final_to_rest, "time_to_rest": None,
         "duration": 20.0, "path_length": 6.0, "S_rest": 1.0, "S_final": 1.2, "clearance_de": 0.8,
         "clearance_m": 0.4, "max_abs_omega": 3.0, "final_x": 5.0, "final_y": 2.0,
         "method": "proposed", "reading": "exact"}
    m.update(extra)
    return m


def _vortex(**kw):
    base = dict(escape="vortex", escape_activations=1, escape_switches=2, escape_switch_bound=10,
                escape_active_time=20.0, escape_vortex_max_cos=1e-16, escape_events=[])
    base.update(kw)
    return base


def test_arrival_rule():
    assert arrives(_m(status="reached", reached=True))
    assert arrives(_m(final_to_rest=0.005))
    assert not arrives(_m(final_to_rest=0.02))
    assert not arrives(_m(final_to_rest=None))


def test_section_verdicts_and_checks():
    doc = {"runs": {
        "case1__proposed__exact__none": _m(),
        "case1__proposed__exact__vortex": _m(final_to_rest=0.001, time_to_rest=58.0, path_length=25.0, **_vortex()),
    }}
    text = "\n".join(escape_section(doc))
    assert "## Escaping local minima" in text
    assert "**vortex** (proposed, exact): arrives in 1/1 run(s) where the paper's run ends stalled" in text
    assert "Guarantee checks on every run: all hold." in text
    doc["runs"]["case1__proposed__exact__vortex"].update(escape_switches=12, escape_vortex_max_cos=0.5, clearance_de=-0.1)
    fails = guarantee_failures("r", doc["runs"]["case1__proposed__exact__vortex"])
    assert len(fails) == 3
    assert "**3 failed**" in "\n".join(escape_section(doc))


def test_section_says_when_no_episode_fired():
    doc = {"runs": {"case1__baseline__exact__none": _m(method="baseline", final_to_rest=0.001),
                    "case1__baseline__exact__vortex": _m(method="baseline", final_to_rest=0.001,
                                                         **_vortex(escape_activations=0, escape_switches=0))}}
    text = "\n".join(escape_section(doc))
    assert "no episode switched on in any arm" in text and "identical to the paper's run" in text
    doc["runs"]["case1__baseline__exact__vortex"]["path_length"] = 7.0
    assert "DIFFERS" in "\n".join(escape_section(doc))
