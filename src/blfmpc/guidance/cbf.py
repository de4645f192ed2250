"""CBF-QP safety filter, a peer method (issue 20).

Sources (facts carried over, no code or text copied):

* A. D. Ames, X. Xu, J. W. Grizzle and P. Tabuada, "Control barrier function based quadratic
  programs for safety critical systems", IEEE Transactions on Automatic Control
  62(8):3861-3876, 2017 (AXGT17): a (zeroing) control barrier function h of a control-affine
  system xdot = f(x) + g(x) u makes the set {h >= 0} forward invariant under any locally
  Lipschitz u with L_f h + L_g h u >= -alpha(h), alpha an extended class-K function; the
  safety filter is the QP that keeps u closest to a nominal command subject to that linear
  constraint (one per barrier).
* The look-ahead point of the unicycle, p_l = p + l (cos psi, sin psi), whose velocity
  pdot_l = B(psi) (v, omega) with B = [[cos psi, -l sin psi], [sin psi, l cos psi]] (det l > 0)
  is fully actuated in (v, omega), so a barrier on p_l has relative degree one (the
  near-identity map of R. Olfati-Saber, "Near-identity diffeomorphisms and exponential
  epsilon-tracking and epsilon-stabilization of first-order nonholonomic SE(2) vehicles",
  American Control Conference 2002).
* Deadlocks: CBF-QP filters can create asymptotically stable equilibria away from the goal,
  e.g. an obstacle exactly between the start and the goal (M. F. Reis, A. P. Aguiar and
  P. Tabuada, "Control barrier function-based quadratic programs introduce undesirable
  asymptotically stable equilibria", IEEE Control Systems Letters 5(2):731-736, 2021). Such
  steps are flagged ``deadlocked`` and a run that ends in one is classified ``"deadlock"``
  (`outcome`).

Equation numbers of AXGT17 could not be checked from here, so the docstrings cite the content.

This filter, per obstacle model i: h_i(p_l) = d_e,i(p_l) - R_o,i (1 + margin) (Eq. 3's measure
of the model at the look-ahead point; the set h_i >= 0 is the model's safety set inflated by
the factor 1 + margin on d_e), linear alpha(h) = alpha h, constraint
grad h_i(p_l)' B(psi) u >= -alpha h_i. The QP

    min_u |B (u - u_nom)|^2 = (v - v_nom)^2 + l^2 (omega - omega_nom)^2
    s.t. 0 <= v <= v_max, |omega| <= omega_max, the barrier rows,

(the smallest change of the look-ahead point's velocity) is solved by DAQP (the project's
direct QP back-end, as the heading MPC uses it: a ``daqp.Model`` set up once, data updated per
step). When the box-clipped nominal command already meets every barrier row it is the QP's
solution and no solve is made. Deviation from AXGT17, stated: a row whose h_i < 0 (reached only
through the time discretisation, never in continuous time) is imposed as hdot_i >= 0 instead of
hdot_i >= -alpha h_i > 0, so u = 0 always meets every row and the QP is always feasible with
the input bounds (v >= 0: no reversing).

Nominal command: the go-to-goal direction psi_G = atan2(P_T - p) of the linear system
f = -k (p - P_T), v_nom by the speed law of Eq. (10) with d_G = |f|, omega_nom by the turn law
omega_G - K_w tanh(e_psiG) (Eq. 10's outer branch) with omega_G the rate of psi_G at v_nom.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from blfmpc.errors import (ConfigError, require_instance, require_keys, require_nonnegative, require_point,
                           require_positive)
from blfmpc.geometry.obstacles import ObstacleSet
from blfmpc.guidance.jit import compiled_once
from blfmpc.guidance.controllers import (SPEED_LAW, SpeedParams, obstacle_models, register_controller, speed_law,
                                         turn_law)

INF = 1e30            # DAQP's infinite bound
SMALL_N = 8           # up to this many models the rows are formed in a Python loop, beyond with numpy

SOLVE_NONE = 0        # the clipped nominal command met every row: no QP solve
SOLVE_OK = 1          # an accepted QP solve
SOLVE_FALLBACK = 2    # the solve failed: u = 0 (meets every row) was applied

DEADLOCK = "deadlock"  # the outcome of a run that ends (stalled or timed out) in a deadlocked step

_FIELDS = ("lookahead", "margin", "alpha", "K_w", "omega_max", "k", "deadlock_tol")


@dataclass(frozen=True)
class CBFParams:
    """The CBF-QP arm's own section.

    lookahead: l (m, > 0), distance of the look-ahead point ahead of the vehicle;
    margin: (>= 0) the barrier is h = d_e(p_l) - R_o (1 + margin); for a circle of radius r
    (d_e / R_o = (distance / r)^2), 1 + margin >= ((r + l) / r)^2 keeps the vehicle itself
    outside the model whenever p_l is outside the inflated set;
    alpha: gain (1/s, > 0) of the linear class-K function alpha(h) = alpha h;
    K_w: gain (rad/s, > 0) of the nominal turn law omega_G - K_w tanh(e_psiG);
    omega_max: |omega| bound (rad/s, > 0) of the QP (v is bounded by speed.v_max);
    k: gain (1/s, > 0) of the nominal f = -k (p - P_T) whose norm is d_G in the speed law;
    deadlock_tol: (m/s, > 0) a step is ``deadlocked`` when a barrier row binds, the look-ahead
    point's filtered speed |B u| is <= deadlock_tol and the nominal |B u_nom| is above it."""

    lookahead: float
    margin: float
    alpha: float
    K_w: float
    omega_max: float
    k: float
    deadlock_tol: float

    def __post_init__(self) -> None:
        for key in _FIELDS:
            check = require_nonnegative if key == "margin" else require_positive
            object.__setattr__(self, key, check(key, getattr(self, key)))

    @classmethod
    def from_section(cls, section: Mapping, key: str = "cbf_qp") -> "CBFParams":
        """From a config mapping with exactly the keys of this class (one-line ConfigError
        naming ``key.<name>`` otherwise)."""
        require_keys(key, section, _FIELDS, listing="expected")
        try:
            return cls(**{name: section[name] for name in _FIELDS})
        except ConfigError as exc:
            raise ConfigError(f"{key}.{exc.key}", exc.value, exc.rule) from None


class CBFControl(NamedTuple):
    """One call of the filter: the applied v (m/s) and omega (rad/s), the nominal v_nom,
    omega_nom, the nominal heading psi_G and e_psiG = psi - psi_G (rad), d_G = |f|, h_min =
    min_i h_i(p_l), active = number of barrier rows that bind at the solution, deadlocked
    (1.0 / 0.0), solve (module constants), clearance = min_i (d_e,i - R_o,i) at the vehicle
    itself, and the solver's status word ("" when no solve was made)."""

    v: float
    omega: float
    v_nom: float
    omega_nom: float
    psi_G: float
    e_psiG: float
    d_G: float
    h_min: float
    active: float
    deadlocked: float
    solve: int
    clearance: float
    status: str


def lookahead_point(x: float, y: float, psi: float, l: float) -> tuple[float, float]:
    """p_l = p + l (cos psi, sin psi)."""
    return x + l * math.cos(psi), y + l * math.sin(psi)


def _rows_loop(x, y, psi, rows, l, scale, alpha, vc, wc, out):
    """`barrier_rows` and `rhs_bounds` in one pass over the models ``rows`` (``ObstacleSet.rows``:
    float tuples, or an (N, 8) array for the compiled form, `_compiled`), written to ``out`` =
    (h, a_v, a_w, b) (four lists of length N, a (4, N) array or a tuple of four arrays), and whether the command
    (vc, wc) meets every row (a_v vc + a_w wc >= b_i). Returns (clearance at the vehicle, min h,
    meets). Plain loops and floats only, so numba compiles it unchanged (the same bits either
    way)."""
    h = out[0]
    av = out[1]
    aw = out[2]
    b = out[3]
    c = math.cos(psi)
    s = math.sin(psi)
    lx = x + l * c
    ly = y + l * s
    clear = math.inf
    h_min = math.inf
    meets = True
    i = 0
    for row in rows:
        cx, cy, A11, A12, A22, R = row[0], row[1], row[2], row[3], row[4], row[5]
        ex = lx - cx
        ey = ly - cy
        gx = 2.0 * (A11 * ex + A12 * ey)
        gy = 2.0 * (A12 * ex + A22 * ey)
        hi = 0.5 * (ex * gx + ey * gy) - R * scale
        a = gx * c + gy * s
        w = l * (gy * c - gx * s)
        bi = -alpha * hi if hi > 0.0 else 0.0
        h[i] = hi
        av[i] = a
        aw[i] = w
        b[i] = bi
        i += 1
        if hi < h_min:
            h_min = hi
        if not a * vc + w * wc >= bi:
            meets = False
        qx = x - cx
        qy = y - cy
        de = A11 * qx * qx + 2.0 * A12 * qx * qy + A22 * qy * qy
        if de - R < clear:
            clear = de - R
    return clear, h_min, meets


def _accept(v, w, av, aw, b, lam, active):
    """The check of a QP solution (v, w) against the barrier rows: every residual
    r_i = a_v,i v + a_w,i w - b_i >= -tol_i with tol_i = 1e-7 (1 + |b_i|); ``active[i]`` (written)
    = the row binds: its multiplier ``lam[2 + i]`` (DAQP's, after the two simple bounds) is
    nonzero or |r_i| <= tol_i. Returns whether every row is met. Plain loops and floats only, so
    numba compiles it unchanged (the same bits either way)."""
    ok = True
    for i in range(len(av)):
        tol = 1e-7 * (1.0 + abs(b[i]))
        r = av[i] * v + aw[i] * w - b[i]
        if not r >= -tol:
            ok = False
        active[i] = lam[2 + i] != 0.0 or abs(r) <= tol
    return ok


_COMPILED: dict = {}


def _compiled():
    """(`_rows_loop`, `_accept`) compiled by numba (``nopython``, cached on disk), or None when
    numba is not installed (then the rows are formed interpreted for few models and by numpy for
    many, and `_accept` runs interpreted on lists)."""
    return compiled_once(_COMPILED, "rows", lambda jit: (jit(_rows_loop), jit(_accept)))


def barrier_rows(x: float, y: float, psi: float, obs: ObstacleSet, params: CBFParams):
    """For every model: h_i = d_e,i(p_l) - R_o,i (1 + margin), and the row (a_v, a_w) with
    hdot_i = a_v v + a_w omega = grad h_i(p_l)' B(psi) (v, omega), grad h_i = 2 A_i (p_l - c_i).
    Returns (h, a_v, a_w, clearance) with h, a_v, a_w arrays (N,) and clearance = min_i
    (d_e,i(p) - R_o,i) at the vehicle (inf without models)."""
    l = params.lookahead
    scale = 1.0 + params.margin
    n = len(obs.rows)
    loop = (_compiled() or (None,))[0]
    if loop is not None or n <= SMALL_N:
        out = np.empty((4, n))
        clear = (loop or _rows_loop)(x, y, psi, obs.row_array() if loop else obs.rows, l, scale, 1.0, 0.0, 0.0, out)[0]
        return out[0], out[1], out[2], clear
    c, s = math.cos(psi), math.sin(psi)
    ex, ey = x + l * c - obs.cx, y + l * s - obs.cy
    gx = 2.0 * (obs.A11 * ex + obs.A12 * ey)
    gy = 2.0 * (obs.A12 * ex + obs.A22 * ey)
    h = 0.5 * (ex * gx + ey * gy) - obs.R * scale
    qx, qy = x - obs.cx, y - obs.cy
    de = obs.A11 * qx * qx + 2.0 * obs.A12 * qx * qy + obs.A22 * qy * qy
    return h, gx * c + gy * s, l * (gy * c - gx * s), float((de - obs.R).min())


def rhs_bounds(h: np.ndarray, alpha: float) -> np.ndarray:
    """The rows' lower sides b_i = -alpha h_i for h_i >= 0 and 0 for h_i < 0 (module docstring)."""
    return -alpha * np.maximum(h, 0.0)


def nominal(x: float, y: float, psi: float, target: Sequence[float], params: CBFParams,
            speed: SpeedParams) -> tuple[float, float, float, float, float]:
    """(v_nom, omega_nom, psi_G, e_psiG, d_G) of the go-to-goal law (module docstring)."""
    dx, dy = target[0] - x, target[1] - y
    d = math.hypot(dx, dy)
    d_G = params.k * d
    psi_G = math.atan2(dy, dx)
    e = math.remainder(psi - psi_G, 2.0 * math.pi)
    v = speed_law(e, d_G, speed)
    omega_G = v * math.sin(psi_G - psi) / d if d > 0.0 else 0.0
    return v, turn_law(e, omega_G, params.K_w), psi_G, e, d_G


def outcome(status: str, deadlocked_last: bool) -> str:
    """A run's outcome with deadlocks as their own class: ``"deadlock"`` when the run ended
    without reaching the goal (``stalled`` or ``timeout``) on a deadlocked step, else its
    status."""
    return DEADLOCK if status in ("stalled", "timeout") and bool(deadlocked_last) else status


class CBFFilter:
    """The QP of the module docstring for a fixed set of N models: a DAQP model set up once
    (H = 2 diag(1, l^2), the simple bounds, N rows), then per state ``filter(x, y, psi, u_nom)``
    -> (v, omega, active_rows (bool array), solve flag, status, h (a sequence of N floats),
    clearance); ``h_min`` is min_i h_i of the last call (inf without models). The rows come from
    `_rows_loop` (compiled by numba when it is installed; interpreted for up to `SMALL_N` models
    and numpy's `barrier_rows` beyond without numba: the same numbers)."""

    def __init__(self, obs: ObstacleSet, params: CBFParams, v_max: float):
        import daqp

        self.obs, self.params, self.v_max = obs, params, float(v_max)
        n = len(obs)
        self.n = n
        l2 = params.lookahead ** 2
        self._w = l2
        self.H = np.diag([2.0, 2.0 * l2])
        self._f = np.zeros(2)
        self._A = np.zeros((max(n, 1), 2))
        self._bu = np.concatenate([[self.v_max, params.omega_max], np.full(max(n, 1), INF)])
        self._bl = np.concatenate([[0.0, -params.omega_max], np.full(max(n, 1), -INF)])
        self._none = np.zeros(n, bool)       # no active row (read-only, shared by the no-solve steps)
        self._none.flags.writeable = False
        self._none_h = np.zeros(0)
        self.model = None
        self.h_min = math.inf
        self._out = np.empty((4, n))            # the compiled loop's rows (h, a_v, a_w, b) ...
        self._rows = obs.row_array()
        self._fast = _compiled()                # (rows loop, accept) compiled, or None: read once
        if n:
            self.model = daqp.Model()
            flag, _ = self.model.setup(self.H, self._f.copy(), self._A.copy(), self._bu.copy(), self._bl.copy())
            if flag < 0:
                raise RuntimeError(f"DAQP could not set up the CBF filter's QP (exit flag {flag})")
        # ... written by the compiled loop straight into the QP's data: a_v, a_w as the columns of A
        # and b as the rows' lower sides (views), so a solve copies nothing
        self._qp_out = (self._out[0], self._A[:n, 0], self._A[:n, 1], self._bl[2:2 + n])

    def filter(self, x: float, y: float, psi: float, v_nom: float, omega_nom: float):
        P = self.params
        vc = min(max(v_nom, 0.0), self.v_max)
        wc = min(max(omega_nom, -P.omega_max), P.omega_max)
        if not self.n:
            self.h_min = math.inf
            return vc, wc, self._none, SOLVE_NONE, "", self._none_h, math.inf
        alpha, l, scale, n = P.alpha, P.lookahead, 1.0 + P.margin, self.n
        compiled = self._fast
        loop = compiled[0] if compiled is not None else None
        if loop is not None or n <= SMALL_N:   # one pass: the rows, their bounds and the check of (vc, wc)
            if loop is not None:
                out = self._qp_out    # h reused (only a copy leaves this call); a_v, a_w, b in the QP's A and bounds
                clear, h_min, meets = loop(x, y, psi, self._rows, l, scale, alpha, vc, wc, out)
                h, av, aw, b = out[0].copy(), out[1], out[2], out[3]
            else:
                lists = ([0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n)
                clear, h_min, meets = _rows_loop(x, y, psi, self.obs.rows, l, scale, alpha, vc, wc, lists)
                h = lists[0]
            self.h_min = h_min
            if meets:
                return vc, wc, self._none, SOLVE_NONE, "", h, clear
            if loop is None:
                h, av, aw, b = (np.array(v) for v in lists)
        else:
            h, av, aw, clear = barrier_rows(x, y, psi, self.obs, P)
            b = rhs_bounds(h, alpha)
            self.h_min = float(h.min())
            if bool(np.all(av * vc + aw * wc >= b)):
                return vc, wc, self._none, SOLVE_NONE, "", h, clear
        self._f[0] = -2.0 * v_nom
        self._f[1] = -2.0 * self._w * omega_nom
        A = self._A
        if av is not self._qp_out[1]:   # the compiled loop wrote them in place already
            A[:, 0] = av
            A[:, 1] = aw
            self._bl[2:] = b
        self.model.update(f=self._f, A=A, blower=self._bl)
        u, _, flag, info = self.model.solve()
        ok = flag == 1 and u is not None and math.isfinite(u[0]) and math.isfinite(u[1])
        if ok:
            v, w = float(u[0]), float(u[1])
            active = np.empty(n, dtype=bool)
            if compiled is not None:
                rows_ok = compiled[1](v, w, av, aw, b, np.asarray(info["lam"], dtype=float), active)
            else:
                flags = [False] * n
                rows_ok = _accept(v, w, av.tolist(), aw.tolist(), b.tolist(), np.asarray(info["lam"]).tolist(), flags)
                active[:] = flags
            ok = rows_ok and -1e-9 <= v <= self.v_max + 1e-9 and abs(w) <= P.omega_max + 1e-9
        if not ok:   # u = 0 meets every row (b <= 0) and the bounds
            return 0.0, 0.0, self._none, SOLVE_FALLBACK, f"fallback:daqp_exitflag_{flag}", h, clear
        return min(max(v, 0.0), self.v_max), min(max(w, -P.omega_max), P.omega_max), active, SOLVE_OK, \
            "optimal", h, clear


@register_controller("cbf_qp", params=CBFParams, section="cbf_qp", display_name="CBF-QP filter", reads=SPEED_LAW)
class CBFController:
    """The CBF-QP safety filter as a controller (interface of blfmpc.guidance.controllers):
    the go-to-goal nominal command (`nominal`) filtered by `CBFFilter` with one
    barrier per obstacle model. ``at_rest`` is true on a deadlocked step (the filter holds the
    vehicle at an equilibrium of the closed loop away from the goal), so the simulation's stall
    rule ends such a run as ``stalled``; `outcome` then classifies it ``"deadlock"``."""

    display_name = "CBF-QP safety filter (Ames et al. 2017)"
    measurement_names = ("x", "y", "psi")
    diagnostic_names = CBFControl._fields
    text_diagnostics = ("status",)

    def __init__(self, target, obstacles, speed: SpeedParams, params: CBFParams):
        require_instance("speed", speed, SpeedParams)
        require_instance("params", params, CBFParams)
        self.target = require_point("target", target)
        self.obs = obstacle_models(obstacles)[1]
        self.speed = speed
        self.params = params
        self.qp = CBFFilter(self.obs, params, speed.v_max)
        self.reset()

    @classmethod
    def from_config(cls, section, target, models, lib: dict) -> "CBFController":
        """``section``: the keys of `CBFParams`; or, when it is empty, a CBFParams under
        ``lib["cbf_qp"]``. The speed law is lib["speed"]."""
        params = section if isinstance(section, CBFParams) else (lib.get("cbf_qp") if not section else None)
        if not isinstance(params, CBFParams):
            params = CBFParams.from_section(section or {})
        return cls(target, models, lib["speed"], params)

    @property
    def models(self) -> ObstacleSet:
        return self.obs

    def reset(self) -> None:
        self._deadlocked = False
        self._speed = math.inf
        self.solves = 0
        self.fallbacks = 0
        self.deadlocked_steps = 0

    def step(self, t: float, measurement: np.ndarray):  # noqa: ARG002
        """((v, omega), CBFControl) at time t."""
        x, y, psi = float(measurement[0]), float(measurement[1]), float(measurement[2])
        P = self.params
        v_nom, w_nom, psi_G, e, d_G = nominal(x, y, psi, self.target, P, self.speed)
        v, w, active, flag, status, h, clear = self.qp.filter(x, y, psi, v_nom, w_nom)
        if flag != SOLVE_NONE:
            self.solves += 1
            self.fallbacks += flag == SOLVE_FALLBACK
        l2 = P.lookahead * P.lookahead
        speed = math.sqrt(v * v + l2 * w * w)           # |B u|: B'B = diag(1, l^2)
        speed_nom = math.sqrt(v_nom * v_nom + l2 * w_nom * w_nom)
        n_active = int(np.count_nonzero(active)) if flag == SOLVE_OK else 0
        dead = n_active > 0 and speed <= P.deadlock_tol < speed_nom
        self._deadlocked, self._speed = dead, speed
        self.deadlocked_steps += dead
        h_min = self.qp.h_min   # min_i h_i of that call
        return (v, w), CBFControl(v, w, v_nom, w_nom, psi_G, e, d_G, h_min, float(n_active), float(dead),
                                  flag, clear, status)

    def at_rest(self, measurement: np.ndarray, tol: float) -> bool:  # noqa: ARG002
        """True when the last call was deadlocked and its |B u| < ``tol``."""
        return self._deadlocked and self._speed < tol
