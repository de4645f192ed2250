"""The CBF filter's compiled rows (issue 20's speed targets): `_rows_loop` compiled by numba gives
the bits of the interpreted loop and of numpy's `barrier_rows` formulas (the path without numba
for many models), its bounds are `rhs_bounds` and its no-solve verdict is the direct check of
every row; the filter gives the same answers with and without the compiled loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blfmpc.guidance import cbf as CB
from strategies import ellipse_model_sets

pytest.importorskip("numba")


def params(**kw) -> CB.CBFParams:
    base = dict(lookahead=0.2, margin=0.44, alpha=1.0, K_w=5.0, omega_max=0.5, k=1.0, deadlock_tol=1e-3)
    base.update(kw)
    return CB.CBFParams(**base)


def models_strategy(max_n=14):
    return ellipse_model_sets(max_n, min_axis=0.2)


def numpy_rows(x, y, psi, obs, p):
    """`barrier_rows`' numpy formulas (its path without numba beyond SMALL_N models), written out."""
    c, s = math.cos(psi), math.sin(psi)
    ex, ey = x + p.lookahead * c - obs.cx, y + p.lookahead * s - obs.cy
    gx = 2.0 * (obs.A11 * ex + obs.A12 * ey)
    gy = 2.0 * (obs.A12 * ex + obs.A22 * ey)
    h = 0.5 * (ex * gx + ey * gy) - obs.R * (1.0 + p.margin)
    qx, qy = x - obs.cx, y - obs.cy
    de = obs.A11 * qx * qx + 2.0 * obs.A12 * qx * qy + obs.A22 * qy * qy
    return h, gx * c + gy * s, p.lookahead * (gy * c - gx * s), float((de - obs.R).min())


@settings(max_examples=100, deadline=None)
@given(obs=models_strategy(), x=st.floats(-8.0, 8.0), y=st.floats(-8.0, 8.0), psi=st.floats(-math.pi, math.pi),
       l=st.floats(0.05, 1.0), margin=st.floats(0.0, 1.0), alpha=st.floats(0.1, 5.0), vc=st.floats(0.0, 1.0),
       wc=st.floats(-1.0, 1.0))
def test_compiled_rows_are_the_interpreted_and_numpy_bits(obs, x, y, psi, l, margin, alpha, vc, wc):
    n = len(obs)
    p = params(lookahead=l, margin=margin, alpha=alpha)
    args = (x, y, psi)
    tail = (l, 1.0 + margin, alpha, vc, wc)
    comp = np.empty((4, n))
    lists = [[0.0] * n for _ in range(4)]
    rc = CB._compiled()[0](*args, obs.row_array(), *tail, comp)
    ri = CB._rows_loop(*args, obs.rows, *tail, lists)
    assert rc == ri
    for a, b in zip(comp, lists):
        assert np.array_equal(a, np.array(b))
    h, av, aw, clear = numpy_rows(x, y, psi, obs, p)
    assert np.array_equal(comp[0], h) and np.array_equal(comp[1], av) and np.array_equal(comp[2], aw)
    assert np.array_equal(comp[3], CB.rhs_bounds(h, alpha))           # b = -alpha max(h, 0) (0 for h <= 0)
    assert rc[0] == clear and rc[1] == h.min()
    assert rc[2] == bool(np.all(av * vc + aw * wc >= CB.rhs_bounds(h, alpha)))
    for got, want in zip(CB.barrier_rows(x, y, psi, obs, p), (h, av, aw, clear)):
        assert np.array_equal(got, want)


@settings(max_examples=60, deadline=None)
@given(obs=models_strategy(), x=st.floats(-8.0, 8.0), y=st.floats(-8.0, 8.0), psi=st.floats(-math.pi, math.pi),
       v_nom=st.floats(-0.2, 0.8), w_nom=st.floats(-2.0, 2.0), l=st.floats(0.05, 0.8), alpha=st.floats(0.2, 5.0))
def test_filter_is_the_same_with_and_without_the_compiled_loop(obs, x, y, psi, v_nom, w_nom, l, alpha):
    p = params(lookahead=l, alpha=alpha, margin=0.1)
    f = CB.CBFFilter(obs, p, 0.5)
    a = f.filter(x, y, psi, v_nom, w_nom)
    ha = f.h_min
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(CB._COMPILED, "rows", None)    # the path without numba: interpreted (<= 8) or numpy (> 8)
        g = CB.CBFFilter(obs, p, 0.5)
        b = g.filter(x, y, psi, v_nom, w_nom)
        hb = g.h_min
    assert a[:2] == b[:2] and a[3:5] == b[3:5] and a[6] == b[6] and ha == hb
    assert np.array_equal(a[2], b[2]) and np.array_equal(np.asarray(a[5]), np.asarray(b[5]))
    assert ha == min(np.asarray(a[5]))


@settings(max_examples=100, deadline=None)
@given(rows=st.lists(st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-3.0, 0.0),
                               st.sampled_from([0.0, 0.0, 0.5, -1e-3])), min_size=1, max_size=12),
       v=st.floats(0.0, 1.0), w=st.floats(-1.0, 1.0), exact=st.booleans())
def test_solution_check_is_the_numpy_check(rows, v, w, exact):
    """`_accept`, compiled and interpreted, is the residual check and the active-row rule written
    with numpy: r = a_v v + a_w w - b >= -1e-7 (1 + |b|); active = lam != 0 or |r| <= tol (some
    rows made to bind exactly: b = a_v v + a_w w)."""
    av, aw, b, lam = (np.array(c, dtype=float) for c in zip(*rows))
    if exact:
        b = av * v + aw * w
    lam_full = np.concatenate([[0.3, 0.0], lam])
    tol = 1e-7 * (1.0 + np.abs(b))
    resid = av * v + aw * w - b
    want_ok, want_active = bool(np.all(resid >= -tol)), (lam != 0.0) | (np.abs(resid) <= tol)
    active = np.empty(len(av), dtype=bool)
    assert CB._compiled()[1](v, w, av, aw, b, lam_full, active) == want_ok
    assert np.array_equal(active, want_active)
    flags = [False] * len(av)
    assert CB._accept(v, w, av.tolist(), aw.tolist(), b.tolist(), lam_full.tolist(), flags) == want_ok
    assert flags == want_active.tolist()
