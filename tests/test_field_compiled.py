"""The field's loop compiled by numba (`_compiled`) gives the interpreted loop's results bit for
bit, for axis-aligned and rotated models, both readings and the goal factor: both take each
Gaussian's exponential from the C library (blfmpc.libm), so neither depends on numpy's
CPU-dependent loops. `evaluate_point` takes the compiled loop from COMPILED_FROM obstacles on
and the interpreted loop without numba."""

from __future__ import annotations

import dataclasses
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blfmpc.geometry.obstacles import Ellipse, ObstacleSet
from blfmpc.guidance import field as F
from strategies import ellipse_model_sets

numba = pytest.importorskip("numba")
BASE = F.FieldParams(r_o=1.0, reading="exact", attractive="quadratic", escape="none", goal_factor=0.0,
                     goal_scale=None)


def bits(p: F.PointField) -> bytes:
    return np.array(p[:8], dtype=float).tobytes() + np.asarray(p.d_e, dtype=float).tobytes()


aligned_sets = st.lists(st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(0.2, 2.0),
                                  st.floats(0.2, 2.0), st.floats(0.5, 2.0), st.floats(1.0, 100.0),
                                  st.floats(0.1, 1.0)), min_size=1, max_size=F.SMALL_N).map(
    lambda items: ObstacleSet.of([Ellipse((cx, cy), a, b, R=R, K=K, sigma=sg) for cx, cy, a, b, R, K, sg in items]))
points = st.tuples(st.floats(-8.0, 8.0), st.floats(-8.0, 8.0))
targets = st.tuples(st.floats(-8.0, 8.0), st.floats(-8.0, 8.0))


@settings(max_examples=150, deadline=None)
@given(obs=st.one_of(aligned_sets, ellipse_model_sets(F.SMALL_N, 0.2)), p=points, target=targets,
       reading=st.sampled_from(F.READINGS), attractive=st.sampled_from(F.ATTRACTIVE),
       goal=st.sampled_from([0.0, 2.0, 3.0]), scale=st.sampled_from([None, 1.5]))
def test_compiled_loop_is_the_interpreted_loop_bit_for_bit(obs, p, target, reading, attractive, goal, scale):
    if not obs.axis_aligned or goal:
        reading = "exact"   # the printed reading is defined for axis-aligned models, the goal factor for exact
    params = dataclasses.replace(BASE, reading=reading, attractive=attractive, goal_factor=goal,
                                 goal_scale=scale if goal else None)
    want = F._point_scalar(p[0], p[1], target, obs, params)
    got = F._point_scalar(p[0], p[1], target, obs, params, F._compiled())
    assert bits(got) == bits(want)
    assert bits(F.evaluate_point(p[0], p[1], target, obs, params)) == bits(want)


def test_evaluate_point_dispatch_few_obstacles(monkeypatch):
    """From COMPILED_FROM obstacles: the compiled loop with numba (d_e comes back as its array),
    the interpreted loop without (a tuple); fewer obstacles: interpreted; the same numbers either way."""
    def ells(n):
        return ObstacleSet.of([Ellipse((1.0 + i, 2.0 - 0.5 * i), 0.8, 0.5, R=1.0, K=80.0, sigma=0.25) for i in range(n)])
    assert isinstance(F.evaluate_point(0.3, 0.1, (9.0, 9.0), ells(F.COMPILED_FROM - 1), BASE).d_e, tuple)
    obs = ells(F.COMPILED_FROM)
    got = F.evaluate_point(0.3, 0.1, (9.0, 9.0), obs, BASE)
    assert isinstance(got.d_e, np.ndarray)
    monkeypatch.setitem(F._COMPILED, "jit", None)   # as without numba
    plain = F.evaluate_point(0.3, 0.1, (9.0, 9.0), obs, BASE)
    assert isinstance(plain.d_e, tuple)
    assert bits(plain) == bits(got)

