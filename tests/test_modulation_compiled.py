"""The compiled modulation loop (issue 20's speed targets): `_field_loop` compiled by numba gives
the same bits as interpreted (it replaces math.hypot and math.remainder by replicas, held here to
the originals bit for bit), both agree with the independent matrix form of the method (E D E^-1
per model with `weights` and the directional mean), the analytic Jacobian of both matches central
finite differences, and with numba not importable the interpreted loop is what runs."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from blfmpc.geometry.obstacles import EllipseModel, ObstacleSet
from blfmpc.guidance import modulation as Mo
from strategies import ellipse_model_sets

numba = pytest.importorskip("numba")
ROOT = Path(__file__).resolve().parents[1]
JIT = numba.njit
HYPOT_C = JIT(Mo.rebound(Mo._cpython_hypot, _two_square=JIT(Mo._two_square)))
REM_C = JIT(Mo._ieee_remainder)


def same_bits(a, b) -> bool:
    return all((p == q and math.copysign(1.0, p) == math.copysign(1.0, q)) or (p != p and q != q)
               for p, q in zip(a, b))


# -- the replicas of math.hypot and math.remainder ------------------------------------------------
coord = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)


@settings(max_examples=200, deadline=None)
@given(x=coord, y=coord)
def test_hypot_replica_is_math_hypot_bit_for_bit(x, y):
    want = math.hypot(x, y)
    assert Mo._cpython_hypot(x, y) == want
    assert HYPOT_C(x, y) == want


def test_hypot_replica_hand_cases():
    """Special values as math.hypot, subnormals, and pairs where libm's hypot (numba's own
    math.hypot) and CPython's differ in the last bit (found by search, checked here)."""
    for x, y in ((0.0, 0.0), (-0.0, 0.0), (3.0, 4.0), (math.inf, math.nan), (math.nan, -math.inf), (5e-324, 0.0),
                 (1e-310, 3e-312), (-2.2250738585072014e-308, 1e-320), (1.0, 1e-300), (1e300, 1e300)):
        assert same_bits([HYPOT_C(x, y), Mo._cpython_hypot(x, y)], [math.hypot(x, y)] * 2)
    assert math.isnan(HYPOT_C(math.nan, 1.0))
    rng = np.random.default_rng(5)
    libm = JIT(lambda a, b: math.hypot(a, b))
    pairs = rng.uniform(-10.0, 10.0, (20000, 2)) * 10.0 ** rng.uniform(-4, 4, (20000, 2))
    differ = [(a, b) for a, b in pairs if libm(a, b) != math.hypot(a, b)]
    assert differ, "libm's hypot agreed everywhere: this check would prove nothing"
    assert all(HYPOT_C(a, b) == math.hypot(a, b) for a, b in differ)


@settings(max_examples=200, deadline=None)
@given(x=st.one_of(st.floats(-50.0, 50.0), coord, st.sampled_from([math.pi, -math.pi, 3 * math.pi, 0.0, -0.0])),
       y=st.one_of(st.just(Mo.TWO_PI), st.floats(1e-3, 1e3)))
def test_remainder_replica_is_math_remainder_bit_for_bit(x, y):
    want = math.remainder(x, y)
    assert same_bits([float(Mo._ieee_remainder(x, y)), REM_C(x, y)], [want, want])


def test_remainder_ties_go_to_the_even_multiple():
    for x, y in ((1.0, 2.0), (3.0, 2.0), (5.0, 2.0), (-3.0, 2.0), (0.5 * Mo.TWO_PI, Mo.TWO_PI), (1.5 * Mo.TWO_PI, Mo.TWO_PI)):
        assert REM_C(x, y) == math.remainder(x, y)
    assert math.isnan(REM_C(math.inf, 1.0)) and math.isnan(REM_C(math.nan, 1.0))


# -- the field ------------------------------------------------------------------------------------
def models_strategy(max_n=6):
    """1..max_n ellipse models of any orientation and size; they may overlap (the loops must agree
    there too) unless ``disjoint``."""
    return ellipse_model_sets(max_n, min_axis=0.3)


def matrix_form(x, y, target, obs, params):
    """HBS19 written independently: xdot_o = M_o f with M_o = E D E^-1 (`modulation_matrix`), the
    weights of `weights`, the weighted magnitude and f's direction turned by the weighted mean
    of the angles from f to xdot_o (tail effect kept: the matrix has no switch)."""
    f = np.array(Mo.nominal_ds(x, y, target, params.k))
    G = Mo.gamma(x, y, obs)
    w = Mo.weights(G)
    xd = [Mo.modulation_matrix(x, y, obs, i, params.rho) @ f for i in range(len(obs))]
    phi = math.atan2(f[1], f[0])
    m = sum(wi * np.linalg.norm(v) for wi, v in zip(w, xd))
    theta = sum(wi * math.remainder(math.atan2(v[1], v[0]) - phi, 2 * math.pi) for wi, v in zip(w, xd))
    return m * np.array([math.cos(phi + theta), math.sin(phi + theta)]), G


@settings(max_examples=100, deadline=None)
@given(obs=models_strategy(), x=st.floats(-8.0, 8.0), y=st.floats(-8.0, 8.0), tx=st.floats(-9.0, 9.0),
       ty=st.floats(-9.0, 9.0), k=st.floats(0.2, 3.0), rho=st.floats(0.3, 5.0), tail=st.booleans())
def test_compiled_loop_gives_the_interpreted_bits(obs, x, y, tx, ty, k, rho, tail):
    P = Mo.ModulationParams(k, rho, tail)
    a = Mo.modulated_point(x, y, (tx, ty), obs, P, compiled=False)
    b = Mo.modulated_point(x, y, (tx, ty), obs, P, compiled=True)
    assert same_bits(a, b), (a, b)
    assert same_bits(a, Mo.modulated_point(x, y, (tx, ty), obs, P))   # the default picks the compiled loop


@settings(max_examples=60, deadline=None)
@given(obs=models_strategy(), x=st.floats(-8.0, 8.0), y=st.floats(-8.0, 8.0), tx=st.floats(-9.0, 9.0),
       ty=st.floats(-9.0, 9.0), k=st.floats(0.2, 3.0), rho=st.floats(0.3, 5.0), compiled=st.booleans())
def test_both_loops_agree_with_the_matrix_form(obs, x, y, tx, ty, k, rho, compiled):
    assume(math.hypot(x - tx, y - ty) > 1e-3)
    P = Mo.ModulationParams(k, rho, True)
    g, G = matrix_form(x, y, (tx, ty), obs, P)
    assume(np.all(G > 1.0 + 1e-6))   # outside the models, off their boundaries (where the weights switch form)
    p = Mo.modulated_point(x, y, (tx, ty), obs, P, compiled=compiled)
    scale = 1e-9 * (1.0 + k * math.hypot(x - tx, y - ty))
    assert abs(p.gx - g[0]) <= scale and abs(p.gy - g[1]) <= scale
    assert p.gamma_min == pytest.approx(G.min(), rel=1e-12)
    assert p.clearance == pytest.approx((G * obs.R - obs.R).min(), rel=1e-9, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(obs=models_strategy(4), x=st.floats(-8.0, 8.0), y=st.floats(-8.0, 8.0), tx=st.floats(-9.0, 9.0),
       ty=st.floats(-9.0, 9.0), rho=st.floats(0.5, 3.0), k=st.floats(0.3, 3.0), compiled=st.booleans())
def test_jacobian_of_both_loops_matches_finite_differences(obs, x, y, tx, ty, rho, k, compiled):
    G = Mo.gamma(x, y, obs)
    assume(np.all(G > 1.02) and math.hypot(x - tx, y - ty) > 0.2)
    P = Mo.ModulationParams(k, rho, True)
    pt = lambda u, v: Mo.modulated_point(u, v, (tx, ty), obs, P, compiled=compiled)  # noqa: E731
    p = pt(x, y)
    assume(p.d_G > 1e-3)
    h = 1e-6
    cols = [(np.array(pt(x + h, y)[:2]) - pt(x - h, y)[:2]) / (2 * h),
            (np.array(pt(x, y + h)[:2]) - pt(x, y - h)[:2]) / (2 * h)]
    J = np.column_stack(cols)
    dpsi = np.array([math.remainder(pt(x + h, y).psi_G - pt(x - h, y).psi_G, 2 * math.pi),
                     math.remainder(pt(x, y + h).psi_G - pt(x, y - h).psi_G, 2 * math.pi)]) / (2 * h)
    assert np.abs(np.array([[p.jxx, p.jxy], [p.jyx, p.jyy]]) - J).max() <= 1e-5 * (1.0 + np.abs(J).max())
    assert np.abs(np.array([p.dpsi_x, p.dpsi_y]) - dpsi).max() <= 1e-5 * (1.0 + np.abs(dpsi).max())


def test_special_points_take_the_same_branches():
    """At a model's centre (no direction: that model gives 0), on a boundary (Gamma = 1: the
    boundary's weight 1), at P_T and without models, both loops give the same bits."""
    obs = ObstacleSet.of([EllipseModel.from_axes((0.0, 0.0), 1.0, 0.5, 0.3, R=1.0, K=1.0, sigma=1.0),
                          EllipseModel.from_axes((3.0, 0.0), 0.6, 0.6, 0.0, R=1.0, K=1.0, sigma=1.0)])
    P = Mo.ModulationParams(1.0, 2.0, True)
    for x, y in ((0.0, 0.0), (3.6, 0.0), (5.0, 5.0), (-2.0, 0.1)):
        a = Mo.modulated_point(x, y, (5.0, 5.0), obs, P, compiled=False)
        assert same_bits(a, Mo.modulated_point(x, y, (5.0, 5.0), obs, P, compiled=True))
    on = Mo.modulated_point(3.6, 0.0, (8.0, 0.5), obs, P)
    assert on.gamma_min == pytest.approx(1.0)
    empty = ObstacleSet.of([])
    assert same_bits(Mo.modulated_point(1.0, 2.0, (5.0, 5.0), empty, P, compiled=False),
                     Mo.modulated_point(1.0, 2.0, (5.0, 5.0), empty, P, compiled=True))


@pytest.mark.slow
def test_without_numba_the_interpreted_loops_run():
    """numba made unimportable: both peers' kernels report None, the modulated field and the CBF
    filter run interpreted, with the bits of this (numba) process."""
    code = textwrap.dedent('''
        import sys
        sys.modules["numba"] = None          # import numba raises ImportError
        from blfmpc.geometry.obstacles import EllipseModel, ObstacleSet
        from blfmpc.guidance import cbf as CB, modulation as Mo
        assert Mo._compiled() is None and CB._compiled() is None
        obs = ObstacleSet.of([EllipseModel.from_axes((float(i), 0.5 * i), 0.4, 0.3, 0.2 * i, R=1.0, K=1.0, sigma=1.0)
                              for i in range(12)])
        p = Mo.modulated_point(-1.0, 2.0, (14.0, 3.0), obs, Mo.ModulationParams(1.0, 2.0, True))
        f = CB.CBFFilter(obs, CB.CBFParams(0.2, 0.44, 1.0, 5.0, 0.5, 1.0, 1e-3), 0.5)
        print(repr(tuple(p)), repr(f.filter(-1.0, 2.0, 0.3, 0.4, 0.1)[:2]))
    ''')
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    from blfmpc.guidance import cbf as CB

    obs = ObstacleSet.of([EllipseModel.from_axes((float(i), 0.5 * i), 0.4, 0.3, 0.2 * i, R=1.0, K=1.0, sigma=1.0)
                          for i in range(12)])
    p = Mo.modulated_point(-1.0, 2.0, (14.0, 3.0), obs, Mo.ModulationParams(1.0, 2.0, True), compiled=True)
    f = CB.CBFFilter(obs, CB.CBFParams(0.2, 0.44, 1.0, 5.0, 0.5, 1.0, 1e-3), 0.5)
    assert out.stdout.strip() == f"{tuple(p)!r} {f.filter(-1.0, 2.0, 0.3, 0.4, 0.1)[:2]!r}"
