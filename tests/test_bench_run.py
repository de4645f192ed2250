"""The benchmark's per-run adapter: models enclose the physical shapes, metrics are judged
against the physical obstacles (clearance by hand, status mapping), a free run is straight."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from blfmpc.bench_run import (BenchParams, bbox_ellipse, min_circle, models, run_metrics_world, run_one,
                              safety_predicate, validate_arms, world_clearance)
from blfmpc.errors import ConfigError
from blfmpc.simulate import Scenario
from paper import OBSTACLE, P

RECT = {"type": "polygon", "vertices": [[1.0, -0.5], [2.0, -0.5], [2.0, 0.5], [1.0, 0.5]]}
TILTED = {"type": "polygon", "vertices": [[3.128808, 2.68052], [5.578299, 4.094734], [4.871192, 5.31948], [2.421701, 3.905266]]}
CIRCLE = {"type": "circle", "center": [5.0, 0.0], "radius": 1.0}
G = (1.0, 80.0, 0.25)  # R, K, sigma


def d_e(e, p):
    return ((p[0] - e.center[0]) / e.a) ** 2 + ((p[1] - e.center[1]) / e.b) ** 2


def test_models_enclose_the_physical_shape():
    for o in (RECT, TILTED):
        for make in (bbox_ellipse, min_circle):
            e = make(o, *G)
            assert all(d_e(e, v) <= e.R + 1e-9 for v in o["vertices"])
    # hand values: the 1 x 1 square's min circle has radius sqrt(0.5); its sqrt(2) ellipse passes the corners
    c = min_circle(RECT, *G)
    assert c.center == pytest.approx((1.5, 0.0)) and c.a == pytest.approx(math.sqrt(0.5))
    e = bbox_ellipse(RECT, *G)
    assert (e.a, e.b) == pytest.approx((math.sqrt(2) * 0.5, math.sqrt(2) * 0.5))
    assert d_e(e, (2.0, 0.5)) == pytest.approx(1.0)
    assert min_circle(CIRCLE, *G).a == pytest.approx(1.0) and bbox_ellipse(CIRCLE, *G).a == pytest.approx(1.0)


def test_safety_predicate_agrees_with_the_loops_own_check():
    pred = safety_predicate("min_circle", OBSTACLE)
    rng = np.random.default_rng(0)
    for p in rng.uniform(-1.0, 4.0, (200, 2)):
        obs = models({"obstacles": [RECT]}, "min_circle", OBSTACLE)
        if pred(RECT, p):
            with pytest.raises(ConfigError):
                Scenario((p[0], p[1], 0.0), (9.0, 9.0), tuple(obs))
        else:
            Scenario((p[0], p[1], 0.0), (9.0, 9.0), tuple(obs))


def test_world_clearance_by_hand():
    x = np.linspace(0.0, 6.0, 7)
    scen = {"obstacles": [RECT, CIRCLE]}
    assert world_clearance(scen, x, np.full(7, 1.5)) == pytest.approx(0.5)      # the circle is 1.5 - 1 = 0.5 away too
    assert world_clearance({"obstacles": [CIRCLE]}, x, np.full(7, 2.5)) == pytest.approx(1.5)
    # a segment crossing the rectangle between two samples counts as contact
    assert world_clearance({"obstacles": [RECT]}, np.array([0.0, 3.0]), np.array([0.0, 0.0])) == 0.0
    assert math.isinf(world_clearance({"obstacles": []}, x, x))


def _fake(x, y, status, reached_at=None):
    n = len(x)
    data = {"t": np.arange(n) * 0.01, "x": np.asarray(x, float), "y": np.asarray(y, float), "e_psiG": np.zeros(n),
            "v": np.full(n, 0.5), "omega": np.r_[0.0, 1.0, np.zeros(n - 2)], "solve": np.zeros(n), "d": np.ones(n)}
    return SimpleNamespace(data=data, status=status, reached_at=reached_at, settings=P["sim"])


def test_status_is_judged_against_the_physical_obstacles():
    params = BenchParams(P, OBSTACLE)
    scen = {"id": "t", "obstacles": [RECT], "meta": {"L_star": 2.0}}
    # the pre-i8 loop stopped at the model's safety set, the path never touched the rectangle
    m = run_metrics_world(_fake([0.0, 0.5, 0.8], [0.0, 0.0, 0.0], "collision"), scen, params)
    assert m["status"] == "safety_breach" and m["clearance_world_m"] == pytest.approx(0.2)
    # a path through the rectangle is a collision whatever the loop said
    m = run_metrics_world(_fake([0.0, 1.5, 3.0], [0.0, 0.0, 0.0], "reached", 0.02), scen, params)
    assert m["status"] == "collision" and m["time_to_goal"] is None and m["path_ratio"] is None
    m = run_metrics_world(_fake([0.0, 1.0, 3.0], [1.0, 1.0, 1.0], "reached", 0.02), scen, params)
    assert m["status"] == "reached" and m["path_ratio"] == pytest.approx(3.0 / 2.0) and m["time_to_goal"] == 0.02
    assert m["tv_omega"] == 2.0 and m["max_abs_omega"] == 1.0
    assert m["time_outside_omega"] == pytest.approx(0.01 if P["mpc"].omega_max < 1.0 else 0.0)


@pytest.mark.parametrize("controller", ["proposed", "baseline"])
def test_free_run_is_nearly_straight(controller):
    scen = {"id": "free", "start": [0.0, 0.0, math.atan2(3.0, 4.0)], "target": [4.0, 3.0], "obstacles": [],
            "meta": {"L_star": 5.0}}
    m = run_one(scen, {"name": "a", "construction": "mvee", "controller": controller}, BenchParams(P, OBSTACLE))
    assert m["status"] == "reached" and 1.0 - 0.02 <= m["path_ratio"] <= 1.01 and m["clearance_world_m"] is None


def test_arms_validation():
    ok = validate_arms([{"name": "a", "construction": "mvee", "controller": "proposed"}])
    assert ok[0]["construction"] == "mvee"
    with pytest.raises(ConfigError, match=r"^benchmark.arms\[1\].name = 'a': duplicate"):
        validate_arms([{"name": "a", "construction": "mvee", "controller": "proposed"},
                       {"name": "a", "construction": "min_circle", "controller": "proposed"}])
    with pytest.raises(ConfigError, match=r"^benchmark.arms = \[\]: must be a non-empty list"):
        validate_arms([])
