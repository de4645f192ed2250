"""Tests of blfmpc.guidance.controllers: Eq. (10) (speed law with the assistance function of Remark 4,
stop-and-turn and MPC branches), the solver-failure fallback and the baseline of [11]."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper import (
    sim,
    SETTLE_TOL,
    paper_baseline,
    paper_ellipse,
    paper_field,
    paper_mpc,
    paper_proposed,
    paper_sim,
    paper_speed,
)

from blfmpc.guidance import controllers as C
from blfmpc.errors import ConfigError
from blfmpc.guidance.field import guidance, guidance_heading, heading_rate
from blfmpc.sim.metrics import run_metrics
from blfmpc.guidance.mpc import HeadingMPC, MPCParams, MPCStep
from blfmpc.geometry.obstacles import ObstacleSet, elliptic_measure
from blfmpc.geometry.case import Scenario
from blfmpc.sim.simulate import simulate

T4_OBS = (paper_ellipse((3.0, 3.0), 2.0, 1.0, R=1.0, K=80.0, sigma=0.25),)
T4_TARGET = (5.0, 6.0)
MP, HP = paper_mpc(), paper_proposed()   # Table 1 values used below: omega_max, eps_max, p, T, kappa_max; K_w, switch


def proposed(mpc_params: MPCParams | None = None, params: C.ProposedParams | None = None,
             mpc_object=None, obstacles=T4_OBS, target=T4_TARGET) -> C.ProposedController:
    return C.ProposedController(target, obstacles, paper_field(), paper_speed(),
                                params or paper_proposed(), mpc_params or paper_mpc(),
                                mpc_object=mpc_object)


def field_view(x, y, psi, target=T4_TARGET, obstacles=T4_OBS):
    """psi_G, e_psiG, v, omega_G, d_G computed here from the field functions."""
    sp = paper_speed()
    g, J = guidance(x, y, target, ObstacleSet.of(obstacles), paper_field())
    d_G, psi_G = guidance_heading(g)
    e = math.remainder(psi - psi_G, 2 * math.pi)
    v = C.speed_law(e, d_G, sp)
    return psi_G, e, v, heading_rate(g, J, v, psi), d_G


# -- Remark 4 and Eq. (10), first line --------------------------------------------------------
@pytest.mark.parametrize("n, L", [(2.0, math.pi / 4), (1.0, 0.5), (3.0, 1.0)])
def test_assistance_endpoints_and_monotone(n, L):
    assert C.assistance(0.0, n, L) == 1.0
    for phi in (L, -L, 1.0001 * L, -2 * L, math.pi, 10.0):
        assert C.assistance(phi, n, L) == 0.0
    phis = np.linspace(0.0, 1.5 * L, 301)
    vals = np.array([C.assistance(p, n, L) for p in phis])
    assert np.all(np.diff(vals) <= 0.0)            # non-increasing in |phi|
    assert np.all(np.diff(vals[phis < L]) < 0.0)   # strictly inside (0, L)
    assert np.all((vals >= 0.0) & (vals <= 1.0))
    for p in phis:                                  # even in phi
        assert C.assistance(-p, n, L) == C.assistance(p, n, L)
    # the formula (L^n - |phi|^n) / L^n inside
    assert C.assistance(0.5 * L, n, L) == pytest.approx(1.0 - 0.5**n, rel=1e-12)


@settings(deadline=None, max_examples=100)
@given(e=st.floats(-math.pi, math.pi), d_G=st.floats(0.0, 1e6), K_u=st.floats(0.01, 10.0),
       v_max=st.floats(0.01, 5.0))
def test_speed_law_bounded(e, d_G, K_u, v_max):
    """0 <= v <= v_max, v = 0 once |e| >= L (Remark 4), and the assistance only rescales d_G:
    v(e, d_G) = v(0, p_L(e) d_G) (Eq. 10 composes tanh with the product)."""
    sp = paper_speed(K_u=K_u, v_max=v_max)
    v = C.speed_law(e, d_G, sp)
    assert 0.0 <= v <= v_max
    if abs(e) >= sp.L:
        assert v == 0.0
    assert v == pytest.approx(C.speed_law(0.0, C.assistance(e, sp.n, sp.L) * d_G, sp), rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("K_u, v_max", [(1.0, 0.5), (2.0, 1.5)])
def test_speed_law_hand_values(K_u, v_max):
    """Closed forms: tanh(atanh(1/2)) = 1/2, so with e = 0 and d_G = atanh(1/2)/K_u, v = v_max/2;
    with n = 2 and e = L/2, p_L = 1 - 1/4 = 3/4, so d_G = atanh(1/2)/(0.75 K_u) also gives v_max/2;
    d_G = 0 gives 0 (at the goal) whatever e."""
    sp = paper_speed(K_u=K_u, v_max=v_max, n=2.0, L=math.pi / 4)
    half = 0.5493061443340548   # atanh(1/2) = ln(3)/2
    assert C.speed_law(0.0, half / K_u, sp) == pytest.approx(v_max / 2, rel=1e-14)
    assert C.speed_law(math.pi / 8, half / (0.75 * K_u), sp) == pytest.approx(v_max / 2, rel=1e-14)
    assert C.speed_law(0.3, 0.0, sp) == 0.0


def test_turn_law():
    assert C.turn_law(0.0, 0.3, 5.0) == 0.3
    assert C.turn_law(1.0, 0.0, 5.0) == pytest.approx(-5.0 * math.tanh(1.0))
    assert C.turn_law(-2.0, 0.1, 2.0) == pytest.approx(0.1 + 2.0 * math.tanh(2.0))


# -- branches of the proposed controller -------------------------------------------------------
@pytest.mark.parametrize("delta", [0.0, 0.3, -0.5, 0.78, -0.78, 0.80, -0.9, 1.5, -2.5, 3.1])
def test_proposed_branch_by_heading_error(delta):
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    psi = psi_G + delta
    ctl = proposed()
    out = ctl.control(0.0, np.array([x, y, psi]))
    _, e, v, omega_G, _ = field_view(x, y, psi)
    assert out.e_psiG == pytest.approx(e, abs=1e-12)
    assert out.psi_G == pytest.approx(psi_G, abs=1e-12)
    assert out.omega_G == pytest.approx(omega_G, rel=1e-12, abs=1e-15)
    assert out.v == pytest.approx(v, rel=1e-12, abs=1e-15)
    if abs(e) >= HP.switch:
        assert out.branch == C.BRANCH_TURN and out.solve == C.SOLVE_NONE
        assert out.v == 0.0
        assert out.omega == pytest.approx(omega_G - HP.K_w * math.tanh(e), rel=1e-12)
        assert ctl.solves == 0
    else:
        assert out.branch == C.BRANCH_MPC and out.solve == C.SOLVE_OK and out.status == "optimal"
        ref = HeadingMPC(paper_mpc()).solve(e, omega_G)
        assert out.omega == pytest.approx(omega_G + ref.dw, rel=1e-9, abs=1e-12)
        assert ctl.solves == 1


def test_switch_angle_is_a_parameter():
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    state = np.array([x, y, psi_G + 0.5])
    assert proposed().control(0.0, state).branch == C.BRANCH_MPC
    assert proposed(params=paper_proposed(switch=0.4)).control(0.0, state).branch == C.BRANCH_TURN


def test_default_sampling_solves_at_every_call():
    ctl = proposed()
    assert ctl.params.sampling == "every_step"
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    for k, t in enumerate((0.0, 0.01, 0.02)):
        assert ctl.control(t, np.array([x, y, psi_G + 0.3 - 0.1 * k])).solve == C.SOLVE_OK
    assert ctl.solves == 3


def test_zoh_omega_holds_omega_between_solves():
    ctl = proposed(params=paper_proposed(sampling="zoh_omega"))
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    s0 = ctl.control(0.0, np.array([x, y, psi_G + 0.3]))
    s1 = ctl.control(0.1, np.array([x + 0.05, y, psi_G + 0.1]))
    assert s0.solve == C.SOLVE_OK and s1.solve == C.SOLVE_NONE
    assert s1.omega == s0.omega and s1.branch == C.BRANCH_MPC
    s2 = ctl.control(0.2, np.array([x, y, psi_G + 0.1]))
    assert s2.solve == C.SOLVE_OK and ctl.solves == 2
    # leaving the MPC branch and coming back forces a new solve before T has passed
    ctl.control(0.25, np.array([x, y, psi_G + 1.5]))
    assert ctl.control(0.26, np.array([x, y, psi_G + 0.1])).solve == C.SOLVE_OK


def test_zoh_dw_holds_the_move_and_feeds_omega_G_forward():
    ctl = proposed(params=paper_proposed(sampling="zoh_dw"))
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    s0 = ctl.control(0.0, np.array([x, y, psi_G + 0.3]))
    dw = s0.omega - s0.omega_G
    state = np.array([x + 0.3, y + 0.1, psi_G + 0.2])
    s1 = ctl.control(0.1, state)
    _, _, _, omega_G1, _ = field_view(*state)
    assert s1.solve == C.SOLVE_NONE
    assert abs(omega_G1 - s0.omega_G) > 1e-6          # omega_G did change between the calls
    assert s1.omega == pytest.approx(omega_G1 + dw, rel=1e-12, abs=1e-15)


@settings(deadline=None, max_examples=80)
@given(x=st.floats(-1.0, 7.0), y=st.floats(-1.0, 7.0), e=st.floats(-0.78, 0.78))
def test_constrained_omega_bounded_in_mpc_branch(x, y, e):
    assume(elliptic_measure(x, y, ObstacleSet.of(T4_OBS))[0] > 1.0)
    psi = field_view(x, y, 0.0)[0] + e   # a heading error inside the MPC branch's |e| <= pi/4 (few rejections)
    ctl = proposed()
    out = ctl.control(0.0, np.array([x, y, psi]))
    assume(out.branch == C.BRANCH_MPC)
    assert abs(out.omega) <= MP.omega_max + 1e-9
    assert out.solve in (C.SOLVE_OK, C.SOLVE_FALLBACK)


def test_turn_branch_unclipped_by_default_and_clipped_on_request():
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    state = np.array([x, y, psi_G + 1.5])
    assert abs(proposed().control(0.0, state).omega) > MP.omega_max    # Eq. (10) as printed
    clipped = proposed(params=paper_proposed(clip_turn=True)).control(0.0, state)
    assert clipped.branch == C.BRANCH_TURN and clipped.omega == pytest.approx(-MP.omega_max)


# -- forced solver failures -> fallback --------------------------------------------------------
class FailingMPC:
    """Wraps a HeadingMPC; the solves whose call index is in ``fail`` return a failed step."""

    def __init__(self, inner: HeadingMPC, fail):
        self.inner = inner
        self.params = inner.params
        self.fail = set(fail)
        self.calls = 0

    def solve(self, eps0, omega_G):
        i = self.calls
        self.calls += 1
        if i in self.fail:
            return MPCStep(float("nan"), np.full(self.params.c, np.nan), float("nan"), "forced_failure", False)
        return self.inner.solve(eps0, omega_G)


def _t4_scenario():
    return Scenario((0.0, 0.0, 0.0), T4_TARGET, T4_OBS, name="table4")


def _check_fallback_rows(res, rows, fb_status_prefix="fallback:"):
    d = res.data
    for k in rows:
        assert d["solve"][k] == C.SOLVE_FALLBACK
        assert str(res.solver_status[k]).startswith(fb_status_prefix)
        assert d["branch"][k] == C.BRANCH_MPC
        # the fallback law: omega = omega_G + clip(-K_w tanh(e), -omega_max - omega_G, omega_max - omega_G)
        e, wG = d["e_psiG"][k], d["omega_G"][k]
        dw = min(max(-HP.K_w * math.tanh(e), -MP.omega_max - wG), MP.omega_max - wG)
        assert d["omega"][k] == pytest.approx(wG + dw, rel=1e-12, abs=1e-15)
        assert abs(d["omega"][k]) <= MP.omega_max + 1e-12
        assert d["slack"][k] == 0.0


@pytest.mark.parametrize("sampling", ["every_step", "zoh_omega"])
@pytest.mark.parametrize("fail", [{0, 3, 7, 20, 50}, set(range(0, 4000, 2))])
def test_forced_solver_failure_uses_fallback(sampling, fail):
    mp = paper_mpc()
    wrapper = FailingMPC(HeadingMPC(mp), fail)
    ctl = proposed(mp, params=paper_proposed(sampling=sampling), mpc_object=wrapper)
    res = sim(_t4_scenario(), ctl, paper_sim())
    d = res.data
    assert res.status == "reached", res.message
    solve_rows = np.flatnonzero(d["solve"] != C.SOLVE_NONE)
    assert len(solve_rows) == wrapper.calls == res.solves
    forced = sorted(i for i in fail if i < wrapper.calls)
    assert len(forced) >= 5
    forced_rows = solve_rows[forced]
    _check_fallback_rows(res, forced_rows)
    assert all(s == "fallback:forced_failure" for s in res.solver_status[forced_rows])
    # the other solves are the real solver's: accepted, or a genuine failure also on the fallback
    other = np.setdiff1d(solve_rows, forced_rows)
    genuine = other[d["solve"][other] == C.SOLVE_FALLBACK]
    assert np.all(d["solve"][other] != C.SOLVE_NONE)
    assert all(s == "optimal" for s in res.solver_status[other[d["solve"][other] == C.SOLVE_OK]])
    _check_fallback_rows(res, genuine)
    assert not any(s == "fallback:forced_failure" for s in res.solver_status[genuine])
    n_fb = len(forced) + len(genuine)
    assert res.fallbacks == ctl.fallbacks == n_fb
    assert np.count_nonzero(d["solve"] == C.SOLVE_FALLBACK) == n_fb
    m = run_metrics(res, settle_tol=SETTLE_TOL)
    assert m["mpc_fallbacks"] == n_fb
    assert m["mpc_solves"] == wrapper.calls


def test_genuine_infeasibility_on_table4_goes_to_fallback():
    """With every-step solves, Table 4 meets omega_G ~ -5.7 rad/s near the obstacle; then
    dw >= 5.2 rad/s and the heading error needs a slack above kappa_max = 10 within the horizon,
    so the QP is infeasible and DAQP says so (exit flag -1): the fallback takes those steps."""
    res = sim(_t4_scenario(), proposed(), paper_sim())
    assert res.status == "reached"
    d = res.data
    rows = np.flatnonzero(d["solve"] == C.SOLVE_FALLBACK)
    assert len(rows) >= 1 and res.fallbacks == len(rows)
    assert all(s == "fallback:daqp_exitflag_-1" for s in res.solver_status[rows])
    _check_fallback_rows(res, rows)
    for k in rows:
        # infeasible indeed: |omega_G| > omega_max fixes the sign of every move, and even the
        # most favourable moves (all at the bound nearest 0) leave |E(p)| - eps_max > kappa_max
        e, wG = d["e_psiG"][k], d["omega_G"][k]
        lo, hi = -MP.omega_max - wG, MP.omega_max - wG
        assert lo > 0 or hi < 0
        E_p = e + MP.p * MP.T * (lo if lo > 0 else hi)
        assert abs(E_p) - MP.eps_max > MP.kappa_max
    # and with the slack unbounded the same run needs no fallback
    res2 = sim(_t4_scenario(), proposed(paper_mpc(kappa_max=None)), paper_sim())
    assert res2.status == "reached" and res2.fallbacks == 0


def test_fallback_when_solve_is_monkeypatched(monkeypatch):
    ctl = proposed(params=paper_proposed(sampling="zoh_omega"))
    real = ctl.mpc.solve
    calls = {"n": 0, "forced": 0}

    def flaky(eps0, omega_G):
        calls["n"] += 1
        if calls["n"] % 5 == 0:
            calls["forced"] += 1
            return MPCStep(float("nan"), np.full(10, np.nan), float("nan"), "forced_failure", False)
        return real(eps0, omega_G)

    monkeypatch.setattr(ctl.mpc, "solve", flaky)
    res = sim(_t4_scenario(), ctl, paper_sim())
    assert res.status == "reached"
    n_forced = sum(1 for s in res.solver_status if s == "fallback:forced_failure")
    assert n_forced == calls["forced"] > 0
    assert res.fallbacks == np.count_nonzero(res.data["solve"] == C.SOLVE_FALLBACK) >= n_forced


# -- baseline ----------------------------------------------------------------------------------
def _baseline(params: C.BaselineParams):
    return C.BaselineController(T4_TARGET, T4_OBS, paper_field(), paper_speed(), params)


@pytest.mark.parametrize("delta", [0.0, 0.4, -1.2, 2.8])
def test_baseline_tanh_at_every_angle(delta):
    x, y = 0.5, 0.2
    psi_G, _, _, _, _ = field_view(x, y, 0.0)
    out = _baseline(paper_baseline(law="tanh", K_w=3.0)).control(0.0, np.array([x, y, psi_G + delta]))
    _, e, v, omega_G, _ = field_view(x, y, psi_G + delta)
    assert out.branch == C.BRANCH_BASELINE and out.solve == C.SOLVE_NONE
    assert out.omega == pytest.approx(omega_G - 3.0 * math.tanh(e), rel=1e-12, abs=1e-15)
    assert out.v == pytest.approx(v, rel=1e-12, abs=1e-15)


def test_baseline_pid():
    kp, ki, kd = 2.0, 0.5, 0.1
    ctl = _baseline(paper_baseline(law="pid", kp=kp, ki=ki, kd=kd))
    states = [np.array([0.5, 0.2, 0.9]), np.array([0.51, 0.21, 0.8]), np.array([0.52, 0.22, 0.75])]
    times = [0.0, 0.01, 0.03]
    integral, prev = 0.0, None
    for t, s in zip(times, states):
        out = ctl.control(t, s)
        _, e, _, omega_G, _ = field_view(*s)
        deriv = 0.0
        if prev is not None:
            h = t - prev[0]
            integral += e * h
            deriv = (e - prev[1]) / h
        prev = (t, e)
        assert out.omega == pytest.approx(omega_G - (kp * e + ki * integral + kd * deriv), rel=1e-10)
        assert out.branch == C.BRANCH_BASELINE
    ctl.reset()  # integral and derivative memory cleared
    out = ctl.control(0.0, states[2])
    _, e, _, omega_G, _ = field_view(*states[2])
    assert out.omega == pytest.approx(omega_G - kp * e, rel=1e-12)


@pytest.mark.parametrize("law", ["tanh", "pid"])
def test_baseline_reaches_table4_target(law):
    ctl = _baseline(paper_baseline(law=law))
    res = sim(_t4_scenario(), ctl, paper_sim())
    assert res.status == "reached", res.message
    assert np.all(res.data["branch"] == C.BRANCH_BASELINE)
    assert res.fallbacks == 0 and res.solves == 0


# -- parameter checks --------------------------------------------------------------------------
@pytest.mark.parametrize("make, kwargs, key", [
    (paper_speed, {"K_u": 0.0}, "K_u"), (paper_speed, {"v_max": -0.5}, "v_max"),
    (paper_speed, {"n": 0.0}, "n"), (paper_speed, {"L": 0.0}, "L"),
    (paper_proposed, {"K_w": 0.0}, "K_w"), (paper_proposed, {"switch": -1.0}, "switch"),
    (paper_proposed, {"sampling": "sometimes"}, "sampling"),
    (paper_baseline, {"law": "lqr"}, "law"), (paper_baseline, {"kp": 0.0}, "kp"),
    (paper_baseline, {"ki": -1.0}, "ki"), (paper_baseline, {"kd": -0.1}, "kd"),
])
def test_params_reject(make, kwargs, key):
    """Each dataclass rejects a bad value with a message that starts with its key."""
    with pytest.raises(ConfigError, match=rf"^{key} = "):
        make(**kwargs)


def test_baseline_saturation_reading_on_table6_by_hand():
    """[11] read as a saturation controller (baseline.omega_limit = Table 1's 0.5 rad/s) on Table 6:
    the first command is the tanh law's omega_G - K_w tanh(e) computed here from the field
    functions, clipped to +0.5 (unclipped it is +3.28: Table 6 starts at e = -pi/4), Euler turns the heading by dt x that, and
    no later command leaves the bound; without the limit the same first step is unclipped."""
    from blfmpc.pipeline.config import build, compose

    def run(*extra):
        spec = build(compose(["+exp=table6", "experiment.methods=[baseline]", "sim.t_max=10.0", *extra]))[0][0]
        return spec, spec.simulate().data

    spec, d = run("baseline.omega_limit=0.5")
    x0, y0, psi0 = spec.world.start
    fp = spec.metric_args["field"]
    g, J = guidance(x0, y0, spec.world.target, spec.models, fp)
    _, psi_G = guidance_heading(g)
    e = math.remainder(psi0 - psi_G, 2 * math.pi)
    v = C.speed_law(e, math.hypot(*g), paper_speed())
    omega_free = heading_rate(g, J, v, psi0) - 5.0 * math.tanh(e)   # K_w = 5 (Table 1)
    assert omega_free > 3.0                                           # far beyond the vehicle's bound
    assert d["omega"][0] == pytest.approx(0.5, abs=1e-15)
    assert d["psi"][1] == pytest.approx(psi0 + 0.01 * 0.5, abs=1e-15)
    assert np.max(np.abs(d["omega"])) <= 0.5
    _, free = run()
    assert free["omega"][0] == pytest.approx(omega_free, rel=1e-12)
    with pytest.raises(ConfigError, match=r"omega_limit"):
        build(compose(["+exp=table6", "experiment.methods=[baseline]", "baseline.omega_limit=-1"]))
