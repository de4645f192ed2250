"""The escape trigger's trap test (escape.trap_radius, issue 21): |J^-1 g| is the distance to the
equilibrium of a linear field exactly and of the paper's field to second order; with it the
trigger fires for a vehicle turning in place a few mm from a stiff local minimum, where |g| stays
far above stall_guidance and the default trigger never fires; trap_radius=null is the |g| test."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blfmpc.errors import ConfigError
from blfmpc.guidance.escape import EscapeParams, EscapeState, newton_distance
from blfmpc.guidance.field import equilibrium_near, evaluate, stable_jacobian
from blfmpc.geometry.obstacles import ObstacleSet
from paper import P, paper_ellipse, paper_field

TARGET = (9.0, 10.0)
OBS = ObstacleSet.of([paper_ellipse((8.0, 2.0), 2.0, 3.0, K=100.0), paper_ellipse((3.0, 3.0), 2.0, 1.0),
                      paper_ellipse((6.0, 7.0), 1.0, 2.0, sigma=0.36)])
finite = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(finite, finite, finite, finite, finite, finite)
def test_newton_distance_is_the_distance_to_a_linear_fields_zero(a, b, c, d, sx, sy):
    J = np.array([[a, b], [c, d]])
    if abs(np.linalg.det(J)) < 1e-3:
        J = J + 2.0 * np.eye(2) * (1.0 if np.trace(J) >= 0 else -1.0) + np.array([[0.0, 1.0], [-1.0, 0.0]])
    s = np.array([sx, sy])        # p - p*, the field g(p) = J (p - p*)
    assert math.isclose(newton_distance(J @ s, J), math.hypot(sx, sy), rel_tol=1e-9, abs_tol=1e-12)


def test_newton_distance_of_a_singular_jacobian_is_infinite():
    assert newton_distance((1.0, 0.0), [[1.0, 2.0], [2.0, 4.0]]) == math.inf


def test_newton_distance_converges_quadratically_to_the_distance_to_the_table5_trap():
    fp = paper_field(reading="exact")
    ex, ey, stable, ok = equilibrium_near(3.5, -0.5, TARGET, OBS, fp)   # the trap below obstacle 2
    assert ok and stable
    errs = []
    for h in (0.1, 0.05, 0.025):
        x, y = ex + 0.6 * h, ey - 0.8 * h
        fs = evaluate(x, y, TARGET, OBS, fp)
        errs.append(abs(newton_distance(fs.g, fs.J) - h))
    assert errs[0] > errs[1] > errs[2] and errs[2] / errs[1] < 0.35   # second-order error (ratio -> 1/4)


def _state(trap_radius):
    params = replace(P["escape"], trap_radius=trap_radius)
    return EscapeState("vortex", params, TARGET, 1.0, np.array([[3.0, 3.0]]), 80.0, rest_point=TARGET)


def _spin(state, steps=100, dt=0.01):
    """A vehicle turning in place 5 mm from a stiff minimum at the origin (J = -diag(15, 34) 1/s,
    Table 5's hull trap): |g| = 0.08-0.17, ten times stall_guidance, speed command 0."""
    J = np.diag([-15.0, -34.0])
    for i in range(steps):
        th = 0.28 * i * dt
        p = np.array([0.005 * math.cos(th), 0.005 * math.sin(th)])
        g = J @ p                       # g = J (p - p*) with p* = 0
        out = state.guide(i * dt, p, g, J, 40.0, np.array([2.0]), np.array([1.0]), stable_jacobian(J))
        state.observe_speed(0.0)
        assert np.hypot(*g) > 5 * P["escape"].stall_guidance
    return out


def test_trap_radius_fires_where_the_guidance_norm_test_does_not():
    off, on = _state(None), _state(0.05)
    _spin(off)
    _spin(on)
    assert off.activations == 0 and not off.active              # |g| >= stall_guidance throughout
    assert on.activations == 1 and on.active                    # within 5 mm < 0.05 m of the minimum
    assert 0.5 - 0.02 <= on.events[0][0] <= 0.5 + 0.02          # after the dwell (0.5 s), not before


def test_trap_radius_does_not_fire_farther_than_the_radius():
    far = _state(0.004)     # the vehicle circles 5 mm from the minimum
    _spin(far)
    assert far.activations == 0


def test_trap_radius_must_be_positive_or_null():
    for bad in (0.0, -1.0, float("nan")):
        try:
            EscapeParams(**{**P["escape"].__dict__, "trap_radius": bad})
        except ConfigError as exc:
            assert exc.key == "trap_radius"
        else:
            raise AssertionError(bad)
    assert P["escape"].trap_radius is None    # conf/config.yaml: off by default


@pytest.mark.slow
def test_the_hull_leaves_table5s_trap_only_with_the_trap_trigger():
    """conf/exp/marine.yaml's robust_all_escape on Table 5 in still water reaches P_T without a
    collision; the same arm with the |g| trigger (trap_radius=null) stays in the trap."""
    from blfmpc.pipeline import marine_grid as mg
    from blfmpc.pipeline.config import compose

    cfg = compose(["+exp=marine"])
    arm = cfg["experiment"]["grid"]["arms"]["robust_all_escape"]
    out = {}
    for trap in (0.05, None):
        cfg["experiment"]["methods"] = []
        cfg["experiment"]["grid"]["arms"] = {"a": {"method": arm["method"], "set": {**arm["set"], "escape.trap_radius": trap}}}
        task = next(t for t in mg.tasks(cfg) if t[0] == "table5__a__Vc0.0__dz00")
        out[trap] = mg.run_task(task[4])["metrics"]
    assert out[0.05]["status"] == "reached" and out[0.05]["clearance_world_m"] > 0.0
    assert out[None]["status"] != "reached" and out[None]["final_distance"] > 10.0    # still in the trap


def test_recorded_view_leaves_out_trap_radius_only_while_off():
    """params.json and the benchmark's results id do not change while escape.trap_radius is off
    (the committed results stay valid); set, it is recorded."""
    from blfmpc.pipeline.config import compose, recorded_view

    assert "trap_radius" not in recorded_view(compose([]))["escape"]
    assert recorded_view(compose(["escape.trap_radius=0.05"]))["escape"]["trap_radius"] == 0.05
