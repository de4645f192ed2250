"""Issue 23, library API round 3: inputs a hostile pass found mishandled by the guided
controllers, the peer controllers (DS modulation, CBF-QP), the library `Scenario`,
``load_set``, the ``marine.robust`` section and the structured schema of an obstacle's
vertices. Each must be a one-line ConfigError naming key, value and rule (``key = value:
rule``), never a traceback and never silently accepted; valid neighbours of each input must
still be accepted."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import pytest
from hypothesis import given, strategies as st

from blfmpc.errors import ConfigError
from blfmpc.geometry.case import Scenario
from blfmpc.geometry.obstacles import Ellipse
from blfmpc.geometry.scenarios import load_set
from blfmpc.guidance.cbf import CBFController, CBFParams
from blfmpc.guidance.controllers import BaselineController, ProposedController
from blfmpc.guidance.modulation import ModulationController, ModulationParams
from blfmpc.pipeline import entry as run_mod
from blfmpc.pipeline.config import build, compose, paper_params
from paper import P

E = Ellipse((3.0, 3.0), 2.0, 1.0, K=1.0, sigma=1.0, R=1.0)
MOD = P["controllers"]["modulation"]
CBF = P["controllers"]["cbf_qp"]


def _proposed(target=(5.0, 6.0), obstacles=(E,)):
    return ProposedController(target, obstacles, P["field"], P["speed"], P["proposed"], P["mpc"])


def _modulation(target=(5.0, 6.0), obstacles=(E,), speed=None, heading=None, mpc=None, params=None):
    return ModulationController(target, obstacles, speed or P["speed"], heading or P["proposed"], mpc or P["mpc"],
                                params or MOD)


def _cbf(target=(5.0, 6.0), obstacles=(E,), speed=None, params=None):
    return CBFController(target, obstacles, speed or P["speed"], params or CBF)


def _refused(call, key, rule):
    with pytest.raises(ConfigError) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg
    assert info.value.key == key, msg
    assert re.search(rule, msg), msg
    return info.value


# ---- 1-3: the guided controllers' target and obstacles (_GuidedController.__init__) ----------
GUIDED = [pytest.param(_proposed, id="proposed"), pytest.param(_modulation, id="modulation"),
          pytest.param(_cbf, id="cbf_qp")]


@pytest.mark.parametrize("make", GUIDED)
def test_obstacle_given_as_a_tuple_names_obstacles(make):
    err = _refused(lambda: make(obstacles=((3, 3, 2, 1),)), "obstacles[0]", "must be an obstacle model")
    assert err.value == (3, 3, 2, 1)


@pytest.mark.parametrize("make", GUIDED)
@pytest.mark.parametrize("obstacles", [None, 5, "ab", E])
def test_obstacles_not_a_sequence_names_obstacles(make, obstacles):
    _refused(lambda: make(obstacles=obstacles), "obstacles", "ObstacleSet or a sequence of obstacle models")


@pytest.mark.parametrize("make", GUIDED)
@pytest.mark.parametrize("target", ["ab", None, (1.0,), 3.0])
def test_target_not_a_point_names_target(make, target):
    _refused(lambda: make(target=target), "target", r"must be a pair \(x, y\)")


@pytest.mark.parametrize("make", GUIDED)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_target_is_refused(make, bad):
    _refused(lambda: make(target=(bad, 0.0)), "target[0]", "must be finite")
    _refused(lambda: make(target=(0.0, bad)), "target[1]", "must be finite")


def test_baseline_controller_checks_its_target_too():
    with pytest.raises(ConfigError, match=r"^target\[0\] = nan: must be finite"):
        BaselineController((math.nan, 0.0), (E,), P["field"], P["speed"], P["baseline"])


@pytest.mark.parametrize("make", GUIDED)
def test_valid_controllers_still_build(make):
    c = make(target=[5, 6])   # a list of ints is a point
    assert c.target == (5.0, 6.0)
    assert len(c.models) == 1
    assert len(make(obstacles=c.models).models) == 1   # an ObstacleSet as is
    assert len(make(obstacles=[]).models) == 0


# ---- 4-6: ModulationController's parameter objects ---------------------------------------------
@pytest.mark.parametrize("kw, key, cls", [
    (dict(speed=P["field"]), "speed", "SpeedParams"),
    (dict(params=CBF), "params", "ModulationParams"),
    (dict(heading=P["baseline"]), "heading", "ProposedParams"),
    (dict(mpc=P["speed"]), "mpc", "MPCParams"),
])
def test_modulation_swapped_parameter_objects(kw, key, cls):
    _refused(lambda: _modulation(**kw), key, f"must be a {cls}")


# ---- 7-9: CBFController's parameter objects and obstacles ---------------------------------------
@pytest.mark.parametrize("kw, key, rule", [
    (dict(params=MOD), "params", "must be a CBFParams"),
    (dict(speed=P["mpc"]), "speed", "must be a SpeedParams"),
    (dict(obstacles=None), "obstacles", "ObstacleSet or a sequence"),
])
def test_cbf_swapped_parameter_objects_and_no_obstacles(kw, key, rule):
    _refused(lambda: _cbf(**kw), key, rule)


# ---- 10: load_set's path ---------------------------------------------------------------------
@pytest.mark.parametrize("path", [None, 3, b"x.json", ["a.json"]])
def test_load_set_path_not_a_path(path):
    _refused(lambda: load_set(path, {"K_o": 1.0, "sigma": 1.0, "R_o": 1.0}), "benchmark.scenarios",
             "must be the path of a JSON scenario file")


# ---- 11: Scenario's target at its start -------------------------------------------------------
@given(x=st.floats(-100, 100), y=st.floats(-100, 100), psi=st.floats(-3.0, 3.0))
def test_scenario_target_at_start_is_refused(x, y, psi):
    far = Ellipse((x + 50.0, y + 50.0), 2.0, 1.0, K=1.0, sigma=1.0, R=1.0)
    with pytest.raises(ConfigError, match=r"^target = .*: must differ from the start"):
        Scenario(start=(x, y, psi), target=(x, y), obstacles=(far,))
    Scenario(start=(x, y, psi), target=(x + 1e-3, y), obstacles=(far,))   # 1 mm away is a scenario


def test_scenario_target_at_start_example():
    with pytest.raises(ConfigError, match=r"^target = \(0\.0, 0\.0\): must differ from the start"):
        Scenario(start=(0, 0, 0), target=(0, 0), obstacles=(E,))


# ---- 12, 32: the marine.robust section is validated where the config is built ------------------
ROBUST_BAD = [
    ("marine.robust.observer=maybe", r"^marine\.robust\.observer = 'maybe': must be true or false"),
    ("marine.robust.deadzone_inverse=1", r"^marine\.robust\.deadzone_inverse = 1: must be true or false"),
    ("marine.robust.observer_gain=-1", r"^marine\.robust\.observer_gain = -1(\.0)?: must be > 0"),
    ("marine.robust.heading_gain=nan", r"^marine\.robust\.heading_gain = nan: must be finite"),
    ("marine.current.speed=nan", r"^marine\.current\.speed = nan: must be finite"),
]


@pytest.mark.parametrize("override, rule", ROBUST_BAD)
def test_paper_params_refuses_bad_marine_values(override, rule):
    with pytest.raises(ConfigError, match=rule):
        paper_params([override])
    with pytest.raises(ConfigError, match=rule):   # the marine plant itself as well
        paper_params(["plant=marine", override])


def test_paper_params_accepts_good_robust_values():
    lib = paper_params(["plant=marine", "marine.robust.observer=true", "marine.robust.observer_gain=2.5"])
    assert lib["plant_params"].robust.observer is True
    assert lib["plant_params"].robust.observer_gain == 2.5


@pytest.mark.parametrize("override, rule", ROBUST_BAD[:2])
def test_table_run_refuses_bad_marine_robust_value(override, rule, capsys, tmp_path):
    code = run_mod.main(["+exp=table4", override, "output.progress=false", f"output.results_dir={tmp_path}/r",
                         f"output.figures_dir={tmp_path}/f"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(err) == 1, err
    assert re.match("error: " + rule[1:], err[0]), err[0]
    assert not any(tmp_path.iterdir()), "a rejected config must not write anything"


# ---- 31: integer vertex coordinates in the structured schema ----------------------------------
POLY = ["+exp=table6", "experiment.cases.0.obstacles.0.type=polygon", "experiment.cases.0.obstacles.0.center=null",
        "experiment.cases.0.obstacles.0.a=null", "experiment.cases.0.obstacles.0.b=null"]


def test_integer_polygon_vertices_are_numbers():
    cfg = compose(POLY + ["experiment.cases.0.obstacles.0.vertices=[[3,3],[5,3],[4,5]]", "proposed.construction=mvee",
                         "baseline.construction=mvee"])
    specs, _ = build(cfg)
    shape = specs[0].world.obstacles[0]
    assert sorted(shape.vertices) == [(3.0, 3.0), (4.0, 5.0), (5.0, 3.0)]
    assert all(type(c) is float for v in shape.vertices for c in v)


def test_degenerate_integer_polygon_is_judged_by_the_parser(capsys, tmp_path):
    code = run_mod.main(POLY + ["experiment.cases.0.obstacles.0.vertices=[[3,3],[3,3],[5,3]]",
                                "output.progress=false", f"output.results_dir={tmp_path}/r",
                                f"output.figures_dir={tmp_path}/f"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(err) == 1, err
    assert "incompatible with type hint" not in err[0] and "= None" not in err[0], err[0]
    assert re.match(r"error: experiment\.cases\[0\]\.obstacles\[0\]\.vertices = \[\[3, 3\], \[3, 3\], \[5, 3\]\]: ",
                    err[0]), err[0]
    assert not any(tmp_path.iterdir())


def test_non_number_vertex_names_its_real_value():
    with pytest.raises(ConfigError, match=r"vertices\[2\]\[0\] = 'a': must be a number"):
        build(compose(POLY + ["experiment.cases.0.obstacles.0.vertices=[[3,3],[5,3],[a,5]]"]))


@pytest.mark.parametrize("vertices, key, rule", [
    ("[3,3]", r"vertices\[0\]", r"3: must be a pair"),
    ("[[3,3],[5,3],[4,true]]", r"vertices\[2\]\[1\]", r"True: must be a number"),
    ("[[3,3],[5,3],[4,nan]]", r"vertices\[2\]\[1\]", r"nan: must be finite"),
    ("[[3,3],[5,3],{a:1}]", r"vertices\[2\]", r"\{'a': 1\}: must be a pair"),
])
def test_hostile_vertices_name_the_real_value(vertices, key, rule):
    """With the schema's vertices untyped, every malformed vertex still reaches the parser's
    one-line error with the value as given."""
    with pytest.raises(ConfigError, match=r"^experiment\.cases\[0\]\.obstacles\[0\]\." + key + " = " + rule):
        build(compose(POLY + ["proposed.construction=mvee", "baseline.construction=mvee",
                              "experiment.cases.0.obstacles.0.vertices=" + vertices]))
