"""Hypothesis strategies shared by the tests."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from blfmpc.geometry.obstacles import EllipseModel, ObstacleSet


def ellipse_model_sets(max_n: int, min_axis: float):
    """An ObstacleSet of 1..max_n ellipse models of any orientation: centres in [-6, 6]^2, semi-axes
    in [min_axis, 1.5] m, R_o in [0.5, 2], K = sigma = 1; they may overlap."""
    one = st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0), st.floats(min_axis, 1.5), st.floats(min_axis, 1.5),
                    st.floats(-math.pi, math.pi), st.floats(0.5, 2.0))
    return st.lists(one, min_size=1, max_size=max_n).map(
        lambda items: ObstacleSet.of([EllipseModel.from_axes((cx, cy), a, b, ang, R=R, K=1.0, sigma=1.0)
                                      for cx, cy, a, b, ang, R in items]))
