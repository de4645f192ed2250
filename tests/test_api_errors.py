"""The library API refuses bad arguments with a ConfigError naming the key (``key = value:
rule``), never a TypeError/AttributeError: None, a string where a number is needed, a non-bool
where a bool is required; and the meaningless-but-typed values that blfmpc.pipeline.config.build refuses,
through the command line as well (exit 2, one stderr line, nothing written)."""

from __future__ import annotations

import copy
import re
from dataclasses import replace

import pytest

from blfmpc.pipeline.config import compose
from blfmpc.errors import ConfigError
from blfmpc.guidance.escape import EscapeParams
from blfmpc.plants.marine import marine_params
from blfmpc.geometry.obstacles import Ellipse, EllipseModel
from blfmpc.geometry.world import Circle, ConvexPolygon, World, rectangle
from blfmpc.pipeline import entry as run_mod
from paper import OBSTACLE, P

G = dict(K=OBSTACLE["K_o"], sigma=OBSTACLE["sigma"], R=OBSTACLE["R_o"])
TRI = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))
CIRCLE = Circle((1.0, 2.0), 1.0)
MARINE = compose()["marine"]

NUMBER = "must be a number"
BOOL = "must be true or false"
POINT = r"must be a pair \(x, y\) in metres"
CHOICE = "must be one of"


def _paper(name):
    return lambda **kw: replace(P[name], **kw)


def _marine(group, key, value):
    s = copy.deepcopy(MARINE)
    s[group][key] = value
    return marine_params(s)


# (id, constructor call, key printed, value printed, rule regex)
CASES = [
    # world shapes
    ("circle-center-none", lambda: Circle(None, 1.0), "center", "None", POINT),
    ("circle-center-str", lambda: Circle("ab", 1.0), "center", "'ab'", POINT),
    ("circle-radius-none", lambda: Circle((0.0, 0.0), None), "radius", "None", NUMBER),
    ("circle-radius-str", lambda: Circle((0.0, 0.0), "1.0"), "radius", "'1.0'", NUMBER),
    ("circle-radius-bool", lambda: Circle((0.0, 0.0), True), "radius", "True", NUMBER),
    ("circle-K-str", lambda: Circle((0.0, 0.0), 1.0, K="2"), "K", "'2'", NUMBER),
    ("polygon-vertices-none", lambda: ConvexPolygon(None), "vertices", "None", "must be a list"),
    ("polygon-vertex-str", lambda: ConvexPolygon(((0, 0), (1, 0), ("0", 1))), r"vertices\[2\]\[0\]", "'0'", NUMBER),
    ("polygon-sigma-str", lambda: ConvexPolygon(TRI, sigma="x"), "sigma", "'x'", NUMBER),
    ("rectangle-center-none", lambda: rectangle(None, 1.0, 1.0), "center", "None", POINT),
    ("rectangle-half_width-str", lambda: rectangle((0, 0), "1", 1.0), "half_width", "'1'", NUMBER),
    ("rectangle-angle-none", lambda: rectangle((0, 0), 1.0, 1.0, None), "angle", "None", NUMBER),
    ("world-start-none", lambda: World(None, (1.0, 1.0)), "start", "None", r"must be \(x0, y0, psi0\)"),
    ("world-psi0-str", lambda: World((0, 0, "0"), (1.0, 1.0)), r"start\[2\]", "'0'", NUMBER),
    ("world-target-none", lambda: World((0, 0, 0), None), "target", "None", POINT),
    ("world-obstacles-none", lambda: World((0, 0, 0), (1, 1), None), "obstacles", "None", "must be a sequence"),
    ("world-obstacle-not-shape", lambda: World((0, 0, 0), (1, 1), (None,)), r"obstacles\[0\]", "None",
     "must be a Circle or a ConvexPolygon"),
    ("world-name-none", lambda: World((0, 0, 0), (1, 1), (CIRCLE,), None), "name", "None", "must be a string"),
    # obstacle models
    ("ellipse-a-none", lambda: Ellipse((0, 0), None, 1.0, **G), "a", "None", NUMBER),
    ("ellipse-R-str", lambda: Ellipse((0, 0), 1.0, 1.0, **{**G, "R": "1"}), "R", "'1'", NUMBER),
    ("ellipse-sigma-none", lambda: Ellipse((0, 0), 1.0, 1.0, **{**G, "sigma": None}), "sigma", "None", NUMBER),
    ("ellipse-center-none", lambda: Ellipse(None, 1.0, 1.0, **G), "center", "None", POINT),
    ("model-A-none", lambda: EllipseModel((0, 0), None, **G), "A", "None", "must be a finite 2x2 matrix"),
    ("model-K-none", lambda: EllipseModel((0, 0), ((1, 0), (0, 1)), **{**G, "K": None}), "K", "None", NUMBER),
    ("model-from_axes-angle-str", lambda: EllipseModel.from_axes((0, 0), 1.0, 1.0, "0", **G), "angle", "'0'", NUMBER),
    # parameters
    ("field-r_o-none", lambda: _paper("field")(r_o=None), "r_o", "None", NUMBER),
    ("field-reading-none", lambda: _paper("field")(reading=None), "reading", "None", CHOICE),
    ("field-attractive-int", lambda: _paper("field")(attractive=1), "attractive", "1", CHOICE),
    ("field-escape-none", lambda: _paper("field")(escape=None), "escape", "None", CHOICE),
    ("speed-v_max-str", lambda: _paper("speed")(v_max="0.5"), "v_max", "'0.5'", NUMBER),
    ("speed-L-none", lambda: _paper("speed")(L=None), "L", "None", NUMBER),
    ("proposed-K_w-none", lambda: _paper("proposed")(K_w=None), "K_w", "None", NUMBER),
    ("proposed-sampling-none", lambda: _paper("proposed")(sampling=None), "sampling", "None", CHOICE),
    ("proposed-clip_turn-str", lambda: _paper("proposed")(clip_turn="yes"), "clip_turn", "'yes'", BOOL),
    ("baseline-law-none", lambda: _paper("baseline")(law=None), "law", "None", CHOICE),
    ("baseline-ki-str", lambda: _paper("baseline")(ki="0"), "ki", "'0'", NUMBER),
    ("mpc-p-none", lambda: _paper("mpc")(p=None), "p", "None", "must be an integer >= 1"),
    ("mpc-p-str", lambda: _paper("mpc")(p="20"), "p", "'20'", "must be an integer >= 1"),
    ("mpc-T-none", lambda: _paper("mpc")(T=None), "T", "None", NUMBER),
    ("mpc-kappa_max-str", lambda: _paper("mpc")(kappa_max="10"), "kappa_max", "'10'", NUMBER),
    ("mpc-constrained-str", lambda: _paper("mpc")(constrained="false"), "constrained", "'false'", BOOL),
    ("mpc-constrained-int", lambda: _paper("mpc")(constrained=1), "constrained", "1", BOOL),
    ("mpc-constrained-none", lambda: _paper("mpc")(constrained=None), "constrained", "None", BOOL),
    ("mpc-backend-none", lambda: _paper("mpc")(backend=None), "backend", "None", CHOICE),
    ("sim-dt-none", lambda: _paper("sim")(dt=None), "dt", "None", NUMBER),
    ("sim-goal_tol-str", lambda: _paper("sim")(goal_tol="0.05"), "goal_tol", "'0.05'", NUMBER),
    ("sim-integrator-none", lambda: _paper("sim")(integrator=None), "integrator", "None", CHOICE),
    ("sim-control_dt-str", lambda: _paper("sim")(control_dt="0.1"), "control_dt", "'0.1'", NUMBER),
    ("sim-stop_at_goal-int", lambda: _paper("sim")(stop_at_goal=1), "stop_at_goal", "1", BOOL),
    ("sim-stop_at_goal-str", lambda: _paper("sim")(stop_at_goal="true"), "stop_at_goal", "'true'", BOOL),
    ("sim-t_max-below-dt", lambda: _paper("sim")(t_max=P["sim"].dt / 2), "t_max", re.escape(repr(P["sim"].dt / 2)),
     "must be >= dt"),
    ("escape-dwell-none", lambda: EscapeParams(**{**P["escape"].__dict__, "dwell": None}), "dwell", "None", NUMBER),
    ("escape-seed-str", lambda: EscapeParams(**{**P["escape"].__dict__, "seed": "1"}), "seed", "'1'",
     "must be an integer >= 0"),
    ("escape-seed-bool", lambda: EscapeParams(**{**P["escape"].__dict__, "seed": True}), "seed", "True",
     "must be an integer >= 0"),
    ("marine-section-none", lambda: marine_params(None), "marine", "None", "must be a mapping"),
    ("marine-mass-none", lambda: _marine("hull", "mass", None), r"marine\.hull\.mass", "None", NUMBER),
    ("marine-mass-str", lambda: _marine("hull", "mass", "1"), r"marine\.hull\.mass", "'1'", NUMBER),
    ("marine-anti_windup-int", lambda: _marine("inner_loop", "anti_windup", 1), r"marine\.inner_loop\.anti_windup",
     "1", BOOL),
]


def _id(case):
    return case.values[0] if hasattr(case, "values") else case[0]


@pytest.mark.parametrize("name, call, key, value, rule", CASES, ids=[_id(c) for c in CASES])
def test_bad_argument_raises_config_error_naming_the_key(name, call, key, value, rule):
    with pytest.raises(ConfigError, match=rf"^{key} = {value}: {rule}"):
        call()


def test_the_paper_values_are_accepted():
    """The table above changes one argument of a valid call: the unchanged calls pass."""
    Circle((1.0, 2.0), 1.0, **G)
    ConvexPolygon(TRI, **G)
    rectangle((0, 0), 1.0, 2.0, 0.5, **G)
    World((0, 0, 0), (1, 1), (CIRCLE,), "w")
    Ellipse((0, 0), 1.0, 2.0, **G)
    EllipseModel.from_axes((0, 0), 1.0, 2.0, 0.3, **G)
    for name in ("field", "speed", "proposed", "baseline", "mpc", "sim"):
        replace(P[name])
    EscapeParams(**P["escape"].__dict__)
    marine_params(copy.deepcopy(MARINE))


# ---- values accepted by type but meaningless, refused by blfmpc.pipeline.config.build -----------------
@pytest.mark.parametrize("override, line", [
    ("sim.goal_tol=100", r"error: sim\.goal_tol = 100\.0: must be < the start-target distance 7\.81025 m of "
                         r"experiment\.cases\[0\] \(case1\)"),
    ("sim.t_max=0.001", r"error: sim\.t_max = 0\.001: must be >= dt = 0\.01$"),
    ("sim.stall_dwell=0.001", r"error: sim\.stall_dwell = 0\.001: must be >= sim\.dt = 0\.01"),
    ("vehicle.psi0=1e308", r"error: vehicle\.psi0 = 1e\+308: must be within \+/-1e\+06 rad"),
    ("obstacle.sigma=1e-310", r"error: obstacle\.sigma = 1e-310: sigma is too small: the barrier term .* not finite "
                              r"at the start$"),
    ("experiment.cases.0.obstacles.0.sigma=1e-310",
     r"error: experiment\.cases\[0\]\.obstacles\[0\]\.sigma = 1e-310: sigma is too small"),
    ("obstacle.K_o=1e308", r"error: obstacle\.K_o = 1e\+308: K_o is too large for this sigma"),
    ("experiment.cases.0.obstacles.0.R_o=0", r"error: experiment\.cases\[0\]\.obstacles\[0\]\.R_o = 0\.0: must be > 0$"),
])
def test_meaningless_value_exits_2_with_one_line(override, line, capsys, tmp_path):
    code = run_mod.main(["+exp=table4", override, f"output.results_dir={tmp_path}"])
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert re.match(line, lines[0]), lines[0]
    assert not any(tmp_path.iterdir()), "a rejected config must not write anything"


def test_rotated_angle_beyond_wrapping_range_is_refused(capsys, tmp_path):
    code = run_mod.main(["+exp=rotated", "experiment.cases.0.obstacles.0.angle_deg=1e300",
                         f"output.results_dir={tmp_path}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert err.startswith("error: experiment.cases[0].obstacles[0].angle_deg = 1e+300: must be within"), err
    assert not any(tmp_path.iterdir())


def test_goal_tol_just_below_the_distance_is_accepted():
    """The goal_tol check is a strict bound at the case's own distance (hand-computed: case1 of
    Table 4 runs (0, 0) -> (5, 6), |P_T - P| = sqrt(61) = 7.8102 m)."""
    from blfmpc.pipeline.config import build

    cfg = compose(["+exp=table4", "sim.goal_tol=7.81"])
    runs, _ = build(cfg)
    assert runs
    with pytest.raises(ConfigError, match=r"^sim\.goal_tol = 7\.82: must be < the start-target distance 7\.81025"):
        build(compose(["+exp=table4", "sim.goal_tol=7.82"]))
