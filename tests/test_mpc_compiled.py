"""The heading MPC's per-state data compiled (issue 20's speed targets): `_fill` gives the bits of
`CondensedQP.linear` and `CondensedQP.bounds` (the numpy forms), `_violation` those of numpy's
``(r - b).max()`` including its NaN, both interpreted and compiled; and a DAQP solve with numba
not importable is the same step as with it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blfmpc.guidance import mpc as M

numba = pytest.importorskip("numba")
PARAMS = M.MPCParams(p=10, c=10, T=0.2, q=30.0, r=5.0, beta=10.0, kappa_max=10.0, constrained=True,
                     eps_max=math.pi / 4, omega_max=0.5, backend="daqp", tol=1e-6, solver_tol_gap=1e-12,
                     solver_tol_feas=1e-10)
anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=64)
state = st.floats(-4.0, 4.0) | anyfloat


@pytest.mark.parametrize("pc", [(10, 10), (12, 5), (3, 1)])
@settings(max_examples=60, deadline=None)
@given(eps0=state, omega_G=state)
def test_fill_is_linear_and_bounds_bit_for_bit(pc, eps0, omega_G):
    p, c = pc
    params = M.MPCParams(**{**PARAMS.__dict__, "p": p, "c": c})
    ref, fast = M.CondensedQP(params), M.CondensedQP(params)
    f0 = ref.linear(eps0).copy()
    lo0, hi0 = (a.copy() for a in ref.bounds(eps0, omega_G))
    nlo0 = ref._nlo.copy()
    for fill in (M._fill, M._compiled()[0]):
        fill(fast._fw, fast._f, eps0, fast._lo, fast._hi, fast._nlo, c, fast.n, p, params.omega_max,
             params.eps_max, omega_G)
        for a, b in ((fast._f, f0), (fast._lo, lo0), (fast._hi, hi0), (fast._nlo, nlo0)):
            assert a.tobytes() == b.tobytes()
    f, lo, hi = fast.prepare(eps0, omega_G)
    assert (f.tobytes(), lo.tobytes(), hi.tobytes()) == (f0.tobytes(), lo0.tobytes(), hi0.tobytes())


@settings(max_examples=200, deadline=None)
@given(r=st.lists(anyfloat, min_size=1, max_size=40), data=st.data())
def test_violation_is_numpys_max_of_the_difference(r, data):
    b = data.draw(st.lists(st.floats(-1e30, 1e30), min_size=len(r), max_size=len(r)))
    r, b = np.array(r), np.array(b)
    with np.errstate(invalid="ignore", over="ignore"):
        want = float((r - b).max())
    for viol in (M._violation, M._compiled()[1]):
        got = viol(r, b)
        assert (math.isnan(got) and math.isnan(want)) or got == want


def test_daqp_step_without_numba_is_the_same(monkeypatch):
    """The steps of a sweep of states with the compiled data and with the numpy forms (as when
    numba is not installed): the same moves to the bit, the same status."""
    states = [(e, w) for e in np.linspace(-1.2, 1.2, 13) for w in (-0.7, -0.1, 0.0, 0.3, 0.9)] + [(math.nan, 0.0)]
    fast = M.HeadingMPC(PARAMS)
    assert fast.qp._fast is not None
    steps = [fast.solve(e, w) for e, w in states]
    monkeypatch.setitem(M._COMPILED, "qp", None)
    plain = M.HeadingMPC(PARAMS)
    assert plain.qp._fast is None
    for (e, w), a in zip(states, steps):
        b = plain.solve(e, w)
        assert (a.status, a.ok) == (b.status, b.ok)
        assert np.asarray(a.moves).tobytes() == np.asarray(b.moves).tobytes()
        assert M.MPCStep is type(a) and (a.slack == b.slack or (math.isnan(a.slack) and math.isnan(b.slack)))
