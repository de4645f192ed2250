"""The improved Gaussian BLF (Eq. 4), its guidance vector (Eq. 11) and the desired-heading
rate (Eqs. 12-13), vectorised over N obstacles (no Python loop over obstacles).

Two readings of Eq. (11) (see REPLICATION.md):

* ``"exact"``: (x_G, y_G) = -grad V, the repulsive terms divided by a_i^2 sigma_i and
  b_i^2 sigma_i. This is what the paper's own derivatives x_s, y_s (after Eq. 12) and its
  Lyapunov argument Vdot = -v d_G cos(e_psiG) need.
* ``"printed"``: the repulsive terms divided by sigma_i only, as Eq. (11) is typeset. This is
  not a gradient field when a_i, b_i != 1, so Theorem 1's Vdot <= 0 no longer follows.

`evaluate_point` computes the shared pieces once per point and returns V, the guidance
vector, its Jacobian, the obstacle measures and the clearance together as plain floats (what a
controller step needs): in one loop over the obstacles (`_point_scalar`), for fewer than
`COMPILED_FROM` obstacles interpreted, from there on compiled by numba (`_compiled`), or with
numpy (`_point_vectorised`) beyond `SMALL_N` when numba is not installed. Every path takes its
Gaussians' exponentials from the C library (`blfmpc.libm`: Python's math, numba's compiled
math.exp), so the interpreted and compiled loops agree to the last bit, and a run gives the same
bits on a CPU with AVX-512 (where numpy's own exp differs in the last bit) as on one without;
tests hold the paths to each other and to finite differences.
`evaluate` is the same as arrays;
`potential` and `guidance` are the same formulas for callers that need one.

Beyond the paper (issue 20): ``FieldParams.goal_factor`` multiplies the barrier part of Eq. (4)
by a goal factor f(d_T) that vanishes at P_T (Ge & Cui 2000; `_goal_weight`), applied by
`_with_goal` to the pieces every path already computes; with goal_factor = 0 (the
default) every path gives the bits it gave before (tests/test_goal_factor.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

from blfmpc.errors import ConfigError, require_between, require_choice, require_finite, require_positive
from blfmpc.guidance.escape import check_escape
from blfmpc.guidance.jit import compiled_once, rebound
from blfmpc.geometry.obstacles import ObstacleSet, measure_aligned, measure_from_offsets, measure_shaped
from blfmpc.libm import exp, exp1

READINGS = ("exact", "printed")
ATTRACTIVE = ("quadratic", "conic")


# Bounds of the goal factor f(d_T) (`_goal_weight`): its pieces are powers d_T^n and c^n, and
# the bounded form's derivatives divide by (d_T^n + c^n)^3. With d_T up to the diagonal of the
# coordinate box (2.8e6 m, blfmpc.errors.COORD_LIMIT) and n <= 12, d_T^n <= 1e78 and its cube
# stays below 1e308; with c in [1e-3, 1e3] m, c^(3n) stays within 1e+-108. Beyond, Python's
# float power raises OverflowError (goal_factor = 400 at Table 5's start, d_T^400 ~ 1e451)
# or the cube is 0 and the derivative divides by it (goal_scale = 1e-300). Ge & Cui use n = 2.
GOAL_FACTOR_MAX = 12.0
GOAL_SCALE_RANGE = (1e-3, 1e3)


@dataclass(frozen=True)
class FieldParams:
    """r_o: attractive gain of Eq. (4) (Table 1: r_o = 1); reading: which form of Eq. (11)
    gives the guidance vector, ``"exact"`` or ``"printed"`` (module docstring); attractive:
    ``"quadratic"`` (Eq. 4 as printed, r_o d^2 / 2) or ``"conic"`` (r_o d, a reader's
    alternative that Eq. 4 does not print; see `_attraction`); escape: the local-minimum
    remedy applied by the controller (``blfmpc.guidance.escape``; ``"none"``: the paper);
    goal_factor, goal_scale (issue 20, beyond the paper): a goal factor f(d_T) multiplies the
    barrier part of Eq. (4), V = V_att + f(d_T) V_rep, so that the repulsion vanishes at P_T and
    P_T is the field's rest point (after Ge & Cui 2000; formulas at `_goal_weight`):
    goal_factor = n, 0 = off (the paper's field, bit for bit) or a number >= 2; goal_scale = c
    (m), None = Ge & Cui's f = d_T^n, c > 0 the bounded f = d_T^n / (d_T^n + c^n). Defined for
    the exact reading only (``ConfigError`` with the printed one) and not combined with the
    random-walk remedy, whose certificate assumes the unscaled barrier (the vortex is fine: it
    rotates whatever repulsive part the field has)."""

    r_o: float
    reading: str
    attractive: str
    escape: str  # issue 13
    goal_factor: float  # issue 20: n of the goal factor f (see _goal_weight); 0 = off (the paper)
    goal_scale: Optional[float]  # issue 20: c (m) of the bounded goal factor; None = Ge & Cui's d_T^n

    def __post_init__(self) -> None:
        object.__setattr__(self, "r_o", require_positive("r_o", self.r_o))
        require_choice("reading", self.reading, READINGS)
        require_choice("attractive", self.attractive, ATTRACTIVE)
        check_escape(self.escape)  # issue 13
        n = require_finite("goal_factor", self.goal_factor)   # issue 20
        if n > GOAL_FACTOR_MAX:
            raise ConfigError("goal_factor", self.goal_factor,
                              f"must be at most {GOAL_FACTOR_MAX:g} (d_T^n of a larger n overflows double "
                              "precision within the coordinate bound)")
        if n != 0.0 and n < 2.0:
            raise ConfigError("goal_factor", self.goal_factor,
                              "must be 0 (off: the paper's field) or >= 2 (below 2 the Hessian of d_T^n, "
                              "which the Jacobian of Eqs. 12-13 needs, is unbounded at P_T)")
        object.__setattr__(self, "goal_factor", n)
        if self.goal_scale is not None:
            object.__setattr__(self, "goal_scale", require_between(
                "goal_scale", require_positive("goal_scale", self.goal_scale), *GOAL_SCALE_RANGE,
                "m; c^n of a scale outside it under- or overflows double precision in the factor's derivatives"))
            if n == 0.0:
                raise ConfigError("goal_scale", self.goal_scale,
                                  "is used only with goal_factor >= 2 (goal_factor = 0 is off): set it to null")
        if n != 0.0 and self.escape == "random_walk":
            raise ConfigError("goal_factor", self.goal_factor,
                              "is not combined with escape random_walk: the walk's no-collision certificate "
                              "(V_Q < min K_o / 2) assumes Eq. 4's unscaled barrier K_o / 2")
        if n != 0.0 and self.reading != "exact":
            raise ConfigError("goal_factor", self.goal_factor,
                              "is defined for the exact reading of Eq. 11 only (the printed one is not the "
                              "gradient of a potential to multiply): use field.reading=exact")


class FieldState(NamedTuple):
    """The field at one point: g = (x_G, y_G), J its Jacobian, V (Eq. 4), d_e (Eq. 3, (N,))."""

    g: np.ndarray
    J: np.ndarray
    V: float
    d_e: np.ndarray


def _gaussians(ex: np.ndarray, ey: np.ndarray, obs: ObstacleSet):
    """d_e,i (Eq. 3) and E_i = exp(-(d_e,i - R_o,i) / sigma_i), the Gaussian of Eq. (4)."""
    de = measure_from_offsets(ex, ey, obs)
    return de, exp(-(de - obs.R) * obs.inv_sigma)


def _attraction(exT: float, eyT: float, r_o: float, attractive: str):
    """The attractive part of Eq. (11) and its Jacobian: -grad of Eq. (4)'s r_o d^2 / 2 is
    r_o (e_xT, e_yT) with Jacobian -r_o I (``"quadratic"``, the paper). ``"conic"`` is a reader's
    alternative, not the paper's: V_att = r_o d (the conic attractive potential of the
    potential-field literature, e.g. Choset et al., Principles of Robot Motion, MIT Press 2005,
    Ch. 4), whose pull r_o e_T / d has length r_o everywhere but at P_T; its Jacobian is (r_o / d^3) [[-e_yT^2, e_xT e_yT],
    [e_xT e_yT, -e_xT^2]] = (r_o / d) [[-u_y^2, u_x u_y], [u_x u_y, -u_x^2]] with u = e_T / d; at d = 0
    both are taken as 0."""
    if attractive == "quadratic":
        return r_o * exT, r_o * eyT, -r_o, 0.0, -r_o
    d = math.hypot(exT, eyT)
    k = r_o / d if d > 0.0 else math.inf
    if not math.isfinite(k):   # at P_T (or so close that r_o / d overflows)
        return 0.0, 0.0, 0.0, 0.0, 0.0
    ux, uy = exT / d, eyT / d   # the unit vector to P_T: r_o / d^3 would underflow for tiny d
    return r_o * ux, r_o * uy, -k * uy * uy, k * ux * uy, -k * ux * ux


def _potential(d2, E: np.ndarray | None, obs: ObstacleSet, r_o: float, attractive: str = "quadratic"):
    """Eq. (4): V = (r_o / 2) d^2 + sum_i (K_o,i / 2) exp(-(d_e,i - R_o,i) / sigma_i),
    from d^2 = e_xT^2 + e_yT^2 and the Gaussians E_i (last axis = obstacles); with
    ``attractive="conic"`` the first term is r_o d instead (see `_attraction`)."""
    V = 0.5 * r_o * d2 if attractive == "quadratic" else r_o * np.sqrt(d2)
    if E is None:
        return V
    return V + 0.5 * (E @ obs.K)


def _weights(obs: ObstacleSet, reading: str):
    """The factors that multiply K_o,i e_xOi E_i and K_o,i e_yOi E_i in Eq. (11) (axis-aligned)."""
    if reading == "exact":
        return obs.inv_a2 * obs.inv_sigma, obs.inv_b2 * obs.inv_sigma
    return obs.inv_sigma, obs.inv_sigma


def check_reading(obs: ObstacleSet, params: FieldParams) -> None:
    """The printed reading of Eq. (11) divides by sigma only, a form written for axis-aligned
    ellipses; with a rotated model it has no defined meaning, so asking for it is an error."""
    if params.reading == "printed" and len(obs) and not obs.axis_aligned:
        raise ConfigError("field.reading", "printed",
                          "the printed reading of Eq. 11 is defined for axis-aligned ellipses only (use exact)")


def _repulsion(ex, ey, E, obs: ObstacleSet, params: FieldParams):
    """The obstacle sums of Eq. (11) and of its Jacobian (`_guidance`'s formulas without the
    attractive part), as floats (rgx, rgy, rjxx, rjxy, rjyx, rjyy); for the exact reading
    (rgx, rgy) = -grad V_rep and the J part = -Hess V_rep, V_rep = sum_i (K_o,i / 2) E_i."""
    if obs.axis_aligned:
        wx, wy = _weights(obs, params.reading)
        kx = obs.K * wx * E
        ky = obs.K * wy * E
        dEx = (2.0 * obs.inv_a2 * obs.inv_sigma) * ex   # (dE/dx) / E
        dEy = (2.0 * obs.inv_b2 * obs.inv_sigma) * ey   # (dE/dy) / E
        kxex = kx * ex
        kyey = ky * ey
        return (-float(kxex.sum()), -float(kyey.sum()), float(kx.sum() - kxex @ dEx), -float(kxex @ dEy),
                -float(kyey @ dEx), float(ky.sum() - kyey @ dEy))
    if params.reading != "exact":
        check_reading(obs, params)
    ux = obs.A11 * ex + obs.A12 * ey
    uy = obs.A12 * ex + obs.A22 * ey
    w = obs.K * obs.inv_sigma * E
    w2 = 2.0 * w * obs.inv_sigma
    wux, wuy = w2 * ux, w2 * uy
    rjxy = float(w @ obs.A12 - wux @ uy)
    return (-float(w @ ux), -float(w @ uy), float(w @ obs.A11 - wux @ ux), rjxy, rjxy,
            float(w @ obs.A22 - wuy @ uy))


def _guidance(exT: float, eyT: float, ex, ey, E, obs: ObstacleSet, params: FieldParams):
    """Eq. (11) and its Jacobian (used by Eqs. 12-13).

    x_G = r_o e_xT - sum_i K_o,i w_x,i e_xOi E_i,  y_G = r_o e_yT - sum_i K_o,i w_y,i e_yOi E_i,
    with (w_x, w_y) = (1/(a^2 sigma), 1/(b^2 sigma)) for ``reading="exact"`` (then
    (x_G, y_G) = -grad V) and (1/sigma, 1/sigma) for ``"printed"``.
    Using dE/dx = 2 E e_xO / (a^2 sigma) and dE/dy = 2 E e_yO / (b^2 sigma):

        dx_G/dx = -r_o + sum K w_x (E - e_xO dE/dx),   dx_G/dy = -sum K w_x e_xO dE/dy,
        dy_G/dx = -sum K w_y e_yO dE/dx,                dy_G/dy = -r_o + sum K w_y (E - e_yO dE/dy),

    which for the exact reading are the paper's printed x_s, y_s coefficients.

    Rotated models (shape matrix A, d_e = e' A e with e = c - p; exact reading only): with
    u_i = A_i e_i and w_i = K_o,i E_i / sigma_i, g = -grad V = r_o e_T - sum_i w_i u_i and
    J = -r_o I + sum_i w_i (A_i - (2 / sigma_i) u_i u_i'), which reduce to the lines above
    when A_i is diagonal (that path is kept as is so the paper's numbers do not move).
    The attractive part (`_attraction`) plus the obstacle sums (`_repulsion`):
    a - b and a + (-b) are the same IEEE operation, so splitting the two moved no bit.
    Returns (g, J) as float tuples: g = (x_G, y_G); J = ((dx_G/dx, dx_G/dy), (dy_G/dx, dy_G/dy))."""
    gx, gy, jxx, jxy, jyy = _attraction(exT, eyT, params.r_o, params.attractive)
    if E is None:
        return (gx, gy), ((jxx, jxy), (jxy, jyy))
    rgx, rgy, rjxx, rjxy, rjyx, rjyy = _repulsion(ex, ey, E, obs, params)
    return (gx + rgx, gy + rgy), ((jxx + rjxx, jxy + rjxy), (jxy + rjyx, jyy + rjyy))


def _goal_weight(s, n: float, c):
    """The goal factor of issue 20 (beyond the paper) as a function of s = d_T^2 (floats or
    arrays): returns (f, f1, f2s) = (f, df/ds, s d^2f/ds^2).

    After S. S. Ge and Y. J. Cui, "New potential functions for mobile robot path planning",
    IEEE Trans. Robotics and Automation 16(5), 615-620, 2000: their new repulsive potential
    (Sec. III) multiplies the classic one by rho^n(q, q_goal), the distance to the goal to a
    power n > 0, and splits its force into a part along the obstacle-to-robot direction (their
    F_rep1) and a part along the robot-to-goal direction (F_rep2), the latter from the gradient
    of the factor. (Equation numbers are not cited: they could not be checked against the
    printed paper here; the form was checked against its introduction and an independent
    implementation.) Here the factor multiplies the Gaussian barrier of Eq. (4):

        V = V_att + f(d_T) V_rep,  V_rep = sum_i (K_o,i / 2) E_i  (E_i as in Eq. 4).

    ``c is None``: Ge & Cui's form, f = d_T^n = s^m with m = n / 2:
        f1 = m s^(m-1),  f2s = m (m - 1) s^(m-1).
    ``c > 0``: a bounded variant (ours, not Ge & Cui's), f = t / (t + C), t = s^m, C = c^n:
        f1 = m s^(m-1) C / (t + C)^2,  f2s = m C s^(m-1) ((m - 1) C - (m + 1) t) / (t + C)^3.

    Both vanish at P_T with f1 finite for n >= 2 (f1(0) = 1 at n = 2 in Ge & Cui's form, 1/c^2
    in the bounded one, 0 beyond), so V is twice differentiable there and the Jacobian of
    Eqs. 12-13 exists; hence goal_factor must be 0 or >= 2. Ge & Cui's f grows without bound
    far from P_T (at Table 5's start, d_T = 13.45 m and n = 2: f = 181), so it scales the
    barrier everywhere and Theorem 1's K_o no longer measures it; and d_T^n depends on the
    unit of length (metres here), an unstated scale c = 1 m. The bounded variant names that
    scale: f -> 1 for d_T >> c, so away from P_T the field is the paper's (at d_T = 5 c and
    n = 2, f = 0.96) and Theorem 1's bound K_o holds where f ~ 1, while within ~c of P_T the
    barrier is lowered to f K_o (a collision with obstacle i needs V >= V_att + f(d_T) K_o,i / 2
    there). That is the variant I would defend for a vehicle whose target lies next to
    obstacles, with c no smaller than the paper field's offset of its rest point from P_T: where
    f ~ 1 at that point the displaced rest point survives beside the new one at P_T (an obstacle
    0.2 m from P_T, offset 0.46 m, n = 2: c = 0.5 m keeps a stable one 0.37 m off, c = 1 m none;
    tests/test_goal_factor.py). Ge & Cui's form is implemented as they give it, for comparison."""
    m = 0.5 * n
    p = s ** (m - 1.0)   # 0 ** 0 = 1 (n = 2)
    if c is None:
        return p * s, m * p, m * (m - 1.0) * p
    C = c ** n
    t = p * s
    D = t + C
    return t / D, m * p * C / (D * D), m * C * p * ((m - 1.0) * C - (m + 1.0) * t) / (D * D * D)


def _with_goal(exT: float, eyT: float, att, rep, V_att: float, V_rep: float, params: FieldParams):
    """The field of V = V_att + f(d_T) V_rep (issue 20, `_goal_weight`) from the attractive
    part ``att`` = (gx, gy, jxx, jxy, jyx, jyy), the obstacle sums ``rep`` (g_rep = -grad V_rep,
    J_rep = -Hess V_rep, the same six) and the two potentials, as plain floats. With
    e_T = P_T - p, s = |e_T|^2, grad s = -2 e_T, Hess s = 2 I, grad f = -2 f1 e_T and
    Hess f = 2 f1 I + 4 f2 e_T e_T', the product rule grad(f V_rep) = f grad V_rep + V_rep grad f
    and its derivative give

        g = g_att + f g_rep + 2 f1 V_rep e_T,
        J = J_att + f J_rep - 2 f1 (g_rep e_T' + e_T g_rep') - 2 f1 V_rep I - 4 f2 V_rep e_T e_T',

    (f2 e_T e_T' = f2s u u' with u = e_T / d_T, which stays finite as d_T -> 0). At P_T, g = g_att
    = 0 and J = J_att - 2 f1(0) V_rep I: P_T is a rest point of the field and V(P_T) = 0 its
    global minimum. Returns (gx, gy, jxx, jxy, jyx, jyy, V)."""
    agx, agy, ajxx, ajxy, ajyx, ajyy = att
    rgx, rgy, rjxx, rjxy, rjyx, rjyy = rep
    s = exT * exT + eyT * eyT
    f, f1, f2s = _goal_weight(s, params.goal_factor, params.goal_scale)
    k = 2.0 * f1 * V_rep          # 2 f1 V_rep
    c1 = 2.0 * f1
    if s > 0.0:
        w = 4.0 * V_rep * f2s
        uxx, uxy, uyy = w * (exT * exT / s), w * (exT * eyT / s), w * (eyT * eyT / s)
    else:
        uxx = uxy = uyy = 0.0
    cross = c1 * (rgx * eyT + exT * rgy)
    return (agx + f * rgx + k * exT,
            agy + f * rgy + k * eyT,
            ajxx + f * rjxx - c1 * (2.0 * rgx * exT) - k - uxx,
            ajxy + f * rjxy - cross - uxy,
            ajyx + f * rjyx - cross - uxy,
            ajyy + f * rjyy - c1 * (2.0 * rgy * eyT) - k - uyy,
            V_att + f * V_rep)


SMALL_N = 8   # up to this many obstacles a point is evaluated with Python floats (_point_scalar)
COMPILED_FROM = 4   # from this many obstacles that loop runs compiled (`_compiled`): a compiled call costs a few us
                    # whatever N, the interpreted loop ~2.7 us with one obstacle and ~7.6 us with eight
                    # (measured); below, it stays interpreted (no numba import)


class PointField(NamedTuple):
    """The field at one point as plain floats: g = (gx, gy) (Eq. 11), J = [[jxx, jxy], [jyx, jyy]],
    V (Eq. 4), clearance = min_i (d_e,i - R_o,i) (inf without obstacles), d_e (Eq. 3, a tuple or
    an (N,) array)."""

    gx: float
    gy: float
    jxx: float
    jxy: float
    jyx: float
    jyy: float
    V: float
    clearance: float
    d_e: object


def _aligned_rows(obs: ObstacleSet, reading: str):
    """Per obstacle (cx, cy, 1/a^2, 1/b^2, R, K, 1/sigma, K w_x, K w_y, 2/(a^2 sigma), 2/(b^2 sigma))
    as floats, w_x, w_y of `_weights` (the same products as `_guidance` forms), cached
    on the obstacle set per reading."""
    key = "_aligned_rows_" + reading
    rows = obs.__dict__.get(key)
    if rows is None:
        rows = tuple((cx, cy, a2, b2, R, K, isg,
                      K * (a2 * isg) if reading == "exact" else K * isg,
                      K * (b2 * isg) if reading == "exact" else K * isg,
                      2.0 * a2 * isg, 2.0 * b2 * isg)
                     for cx, cy, a2, _, b2, R, K, isg in obs.rows)
        object.__setattr__(obs, key, rows)
    return rows


def _sums_aligned(x, y, rows, des):
    """The obstacle sums of Eqs. (3), (4), (11) for axis-aligned models at (x, y), one pass over
    ``rows`` (`_aligned_rows`; a tuple of float tuples, or the same as an (N, 11) array for
    the compiled form, `_compiled`), d_e,i written to ``des[i]``. Returns (sum K w_x e_x E,
    sum K w_y e_y E, sum K w_x E, sum K w_y E, the four e dE products of `_guidance`,
    sum K E, min (d_e - R_o)). Plain loops and floats only, so numba can compile it unchanged."""
    s_gx = s_gy = s_kx = s_ky = s_xx = s_xy = s_yx = s_yy = 0.0
    sEK = 0.0
    clear = math.inf
    i = 0
    for cx, cy, a2, b2, R, K, isg, Kwx, Kwy, ca, cb in rows:
        ex = cx - x
        ey = cy - y
        de = measure_aligned(ex, ey, a2, b2)
        E = exp1(-(de - R) * isg)   # the C library's exp, as every path (blfmpc.libm)
        des[i] = de
        i += 1
        c = de - R
        if c < clear or c != c:   # a NaN propagates, as numpy's min does
            clear = c
        sEK += E * K
        kx = Kwx * E
        ky = Kwy * E
        dEx = ca * ex
        dEy = cb * ey
        kxex = kx * ex
        kyey = ky * ey
        s_gx += kxex
        s_gy += kyey
        s_kx += kx
        s_ky += ky
        s_xx += kxex * dEx
        s_xy += kxex * dEy
        s_yx += kyey * dEx
        s_yy += kyey * dEy
    return s_gx, s_gy, s_kx, s_ky, s_xx, s_xy, s_yx, s_yy, sEK, clear


def _sums_shaped(x, y, rows, des):
    """The obstacle sums of Eqs. (3), (4), (11) for models with any shape matrix A (exact reading;
    `_guidance`'s rotated lines) at (x, y), one pass over ``rows`` (``ObstacleSet.rows``:
    (cx, cy, A11, A12, A22, R, K, 1/sigma) per obstacle, tuples or an (N, 8) array), d_e,i
    written to ``des[i]``. Returns (sum w u_x, sum w u_y, sum w A11, sum w A12, sum w A22, the
    three w2 u u products, sum K E, min (d_e - R_o)). Numba-compilable as `_sums_aligned`."""
    s_gx = s_gy = s_w11 = s_w12 = s_w22 = s_xx = s_xy = s_yy = 0.0
    sEK = 0.0
    clear = math.inf
    i = 0
    for cx, cy, A11, A12, A22, R, K, isg in rows:
        ex = cx - x
        ey = cy - y
        de = measure_shaped(ex, ey, A11, A12, A22)
        E = exp1(-(de - R) * isg)
        des[i] = de
        i += 1
        c = de - R
        if c < clear or c != c:   # a NaN propagates, as numpy's min does
            clear = c
        sEK += E * K
        ux = A11 * ex + A12 * ey
        uy = A12 * ex + A22 * ey
        w = K * isg * E
        w2 = 2.0 * w * isg
        wux = w2 * ux
        s_gx += w * ux
        s_gy += w * uy
        s_w11 += w * A11
        s_w12 += w * A12
        s_w22 += w * A22
        s_xx += wux * ux
        s_xy += wux * uy
        s_yy += (w2 * uy) * uy
    return s_gx, s_gy, s_w11, s_w12, s_w22, s_xx, s_xy, s_yy, sEK, clear


_COMPILED: dict = {}


def _jitted():
    """The numba-compiled (``nopython``, cached on disk) `_sums_aligned` and `_sums_shaped`
    (with the Eq. (3) helpers and the C library's exp), or None when numba is not installed."""
    def build(jit):
        helpers = {"measure_aligned": jit(measure_aligned), "measure_shaped": jit(measure_shaped), "exp1": jit(exp1)}
        return jit(rebound(_sums_aligned, **helpers)), jit(rebound(_sums_shaped, **helpers))
    return compiled_once(_COMPILED, "jit", build)


def _compiled():
    """(`_sums_aligned`, `_sums_shaped`) compiled by numba, or None when numba is not installed.
    Each Gaussian comes from the compiled math.exp, the C library's, as in the interpreted loop,
    so both give the same bits (tests/test_field_compiled.py)."""
    return _jitted()


def _row_array(obs: ObstacleSet, reading: str) -> np.ndarray:
    """The rows of `_sums_aligned` (axis-aligned, per reading) or `_sums_shaped` (the set's
    `ObstacleSet.row_array`) as one float array for the compiled loops, cached on the set."""
    if not obs.axis_aligned:
        return obs.row_array()
    key = "_row_array_" + reading
    arr = obs.__dict__.get(key)
    if arr is None:
        rows = _aligned_rows(obs, reading)
        arr = np.ascontiguousarray(np.array(rows, dtype=float).reshape(len(rows), -1))
        object.__setattr__(obs, key, arr)
    return arr


def _point_scalar(x: float, y: float, target, obs: ObstacleSet, params: FieldParams,
                  compiled=None) -> PointField:
    """Eqs. (3), (4), (11) at one point with one loop over the obstacles in plain floats
    (`_sums_aligned`, `_sums_shaped`): the same formulas and the same order of
    operations as `_gaussians`, `_guidance` and `_potential` (so with one
    obstacle the results agree to the last bit). Interpreted (``compiled=None``) it is several times faster
    than numpy for few obstacles; ``compiled`` = `_compiled`'s pair runs the same loops as
    machine code for many. Tests hold the paths together (hypothesis) and against finite
    differences."""
    exT, eyT = target[0] - x, target[1] - y
    gx, gy, jxx, jxy, jyy = _attraction(exT, eyT, params.r_o, params.attractive)
    jyx = jxy
    d2 = exT * exT + eyT * eyT
    V = 0.5 * params.r_o * d2 if params.attractive == "quadratic" else params.r_o * math.sqrt(d2)
    n = len(obs.rows)
    if not n:
        return PointField(gx, gy, jxx, jxy, jyx, jyy, V, math.inf, ())
    if compiled is None:
        des = [0.0] * n
        rows = _aligned_rows(obs, params.reading) if obs.axis_aligned else obs.rows
        sums = (_sums_aligned, _sums_shaped)
    else:
        des = np.empty(n)
        rows = _row_array(obs, params.reading)
        sums = compiled
    if obs.axis_aligned:
        s_gx, s_gy, s_kx, s_ky, s_xx, s_xy, s_yx, s_yy, sEK, clear = sums[0](x, y, rows, des)
        if params.goal_factor:   # issue 20 (off: the lines below, untouched)
            return _goal_point(exT, eyT, (gx, gy, jxx, jxy, jyx, jyy),
                               (-s_gx, -s_gy, s_kx - s_xx, -s_xy, -s_yx, s_ky - s_yy), V, sEK, clear, des,
                               compiled, params)
        gx -= s_gx
        gy -= s_gy
        jxx += s_kx - s_xx
        jxy -= s_xy
        jyx -= s_yx
        jyy += s_ky - s_yy
    else:
        if params.reading != "exact":
            check_reading(obs, params)
        s_gx, s_gy, s_w11, s_w12, s_w22, s_xx, s_xy, s_yy, sEK, clear = sums[1](x, y, rows, des)
        if params.goal_factor:   # issue 20
            rjxy = s_w12 - s_xy
            return _goal_point(exT, eyT, (gx, gy, jxx, jxy, jyx, jyy),
                               (-s_gx, -s_gy, s_w11 - s_xx, rjxy, rjxy, s_w22 - s_yy), V, sEK, clear, des,
                               compiled, params)
        gx -= s_gx
        gy -= s_gy
        jxx += s_w11 - s_xx
        jxy += s_w12 - s_xy
        jyx = jxy
        jyy += s_w22 - s_yy
    return PointField(gx, gy, jxx, jxy, jyx, jyy, V + 0.5 * sEK, clear,
                      tuple(des) if compiled is None else des)


def _goal_point(exT, eyT, att, rep, V_att, sEK, clear, des, compiled, params) -> PointField:
    """`_point_scalar`'s result with the goal factor (issue 20, `_with_goal`)."""
    gx, gy, jxx, jxy, jyx, jyy, V = _with_goal(exT, eyT, att, rep, V_att, 0.5 * sEK, params)
    return PointField(gx, gy, jxx, jxy, jyx, jyy, V, clear, tuple(des) if compiled is None else des)


def _point_vectorised(x: float, y: float, target, obs: ObstacleSet, params: FieldParams) -> PointField:
    """The same as `_point_scalar` on numpy arrays of length N (many obstacles)."""
    exT, eyT = target[0] - x, target[1] - y
    if len(obs):
        ex, ey = obs.cx - x, obs.cy - y
        de, E = _gaussians(ex, ey, obs)
        clear = float((de - obs.R).min())
    else:
        ex = ey = E = None
        de = np.empty(0)
        clear = math.inf
    if params.goal_factor and E is not None:   # issue 20
        gx, gy, jxx, jxy, jyy = _attraction(exT, eyT, params.r_o, params.attractive)
        V_att = float(_potential(exT * exT + eyT * eyT, None, obs, params.r_o, params.attractive))
        gx, gy, jxx, jxy, jyx, jyy, V = _with_goal(exT, eyT, (gx, gy, jxx, jxy, jxy, jyy),
                                                   _repulsion(ex, ey, E, obs, params), V_att,
                                                   0.5 * float(E @ obs.K), params)
        return PointField(gx, gy, jxx, jxy, jyx, jyy, V, clear, de)
    (gx, gy), ((jxx, jxy), (jyx, jyy)) = _guidance(exT, eyT, ex, ey, E, obs, params)
    V = float(_potential(exT * exT + eyT * eyT, E, obs, params.r_o, params.attractive))
    return PointField(gx, gy, jxx, jxy, jyx, jyy, V, clear, de)


def evaluate_point(x: float, y: float, target, obs: ObstacleSet, params: FieldParams) -> PointField:
    """V (Eq. 4), the guidance vector and Jacobian (Eq. 11), d_e (Eq. 3) and the clearance at
    one point, as plain floats (what a controller step needs): for fewer than `COMPILED_FROM`
    obstacles the interpreted loop, from there on the same loop compiled (`_compiled`, the same
    bits); without numba the interpreted loop up to `SMALL_N` obstacles, numpy's vectorised path
    beyond."""
    n = len(obs.rows)
    compiled = _compiled() if n >= COMPILED_FROM else None
    if compiled is not None or n <= SMALL_N:
        return _point_scalar(float(x), float(y), target, obs, params, compiled)
    return _point_vectorised(float(x), float(y), target, obs, params)


def evaluate(x: float, y: float, target, obs: ObstacleSet, params: FieldParams) -> FieldState:
    """V (Eq. 4), the guidance vector and Jacobian (Eq. 11) and d_e (Eq. 3) at one point,
    sharing the obstacle offsets and Gaussians (`evaluate_point` as arrays)."""
    p = evaluate_point(x, y, target, obs, params)
    return FieldState(np.array([p.gx, p.gy]), np.array([[p.jxx, p.jxy], [p.jyx, p.jyy]]), p.V,
                      np.asarray(p.d_e, dtype=float))


def potential(x, y, target, obs: ObstacleSet, params: FieldParams) -> np.ndarray:
    """Eq. (4) at points: ``x``, ``y`` scalars or arrays of one shape; returns V of that shape."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    d2 = (target[0] - x) ** 2 + (target[1] - y) ** 2
    if len(obs) == 0:
        return _potential(d2, None, obs, params.r_o, params.attractive)
    _, E = _gaussians(obs.cx - x[..., None], obs.cy - y[..., None], obs)
    if params.goal_factor:   # issue 20: V_att + f(d_T) V_rep (_goal_weight)
        f = _goal_weight(d2, params.goal_factor, params.goal_scale)[0]
        return _potential(d2, None, obs, params.r_o, params.attractive) + f * (0.5 * (E @ obs.K))
    return _potential(d2, E, obs, params.r_o, params.attractive)


def guidance(x: float, y: float, target, obs: ObstacleSet, params: FieldParams):
    """Eq. (11) at one point: (g, J) as in `_guidance`."""
    s = evaluate(x, y, target, obs, params)
    return s.g, s.J


def guidance_heading_xy(gx: float, gy: float) -> tuple[float, float]:
    """d_G = sqrt(x_G^2 + y_G^2) and psi_G = atan2(y_G, x_G) (after Eq. 11), plain floats."""
    return math.hypot(gx, gy), math.atan2(gy, gx)


def guidance_heading(g) -> tuple[float, float]:
    """`guidance_heading_xy` for g = (x_G, y_G) (an array or a pair)."""
    return guidance_heading_xy(float(g[0]), float(g[1]))


def heading_rate_xy(gx: float, gy: float, jxx: float, jxy: float, jyx: float, jyy: float,
                    v: float, psi: float) -> float:
    """Eqs. (12)-(13): psidot_G = (ydot_G x_G - y_G xdot_G) / (x_G^2 + y_G^2) with
    [xdot_G, ydot_G] = J [v cos psi, v sin psi] (the paper's v x_s, v y_s). Zero where d_G = 0.
    Plain floats (g = (gx, gy), J = [[jxx, jxy], [jyx, jyy]]); `heading_rate` takes arrays."""
    d2 = gx * gx + gy * gy
    if d2 == 0.0:
        return 0.0
    c, s = math.cos(psi), math.sin(psi)
    gdx = v * (jxx * c + jxy * s)
    gdy = v * (jyx * c + jyy * s)
    return (gdy * gx - gy * gdx) / d2


def heading_rate(g: np.ndarray, J: np.ndarray, v: float, psi: float) -> float:
    """Eqs. (12)-(13) for g (2,) and J (2, 2): `heading_rate_xy`."""
    return float(heading_rate_xy(float(g[0]), float(g[1]), float(J[0, 0]), float(J[0, 1]),
                                 float(J[1, 0]), float(J[1, 1]), float(v), float(psi)))


def stable_jacobian(J: np.ndarray) -> bool:
    """An equilibrium of pdot = g(p) with Jacobian J is asymptotically stable iff trace J < 0
    and det J > 0 (2x2)."""
    (jxx, jxy), (jyx, jyy) = J   # a (2, 2) array or nested pairs
    return bool(jxx + jyy < 0.0 and jxx * jyy - jxy * jyx > 0.0)


def equilibrium_near(x0: float, y0: float, target, obs: ObstacleSet, params: FieldParams,
                     iterations: int = 60, tol: float = 1e-12):
    """The zero of the guidance vector (Eq. 11) reached by Newton's method from (x0, y0):
    p <- p - J^{-1} g. Returns (x, y, stable, converged); stable means the field's Jacobian
    there has trace < 0 and determinant > 0 (for the exact reading, a local minimum of V).
    Started at P_T it finds where the vehicle actually comes to rest next to the target: the
    repulsive terms do not vanish at P_T, so that point is offset from it -- unless
    ``params.goal_factor`` is on (issue 20), which makes P_T itself the rest point."""
    p = np.array([x0, y0], dtype=float)
    converged = False
    for _ in range(iterations):
        s = evaluate(p[0], p[1], target, obs, params)
        try:
            dp = np.linalg.solve(s.J, s.g)
        except np.linalg.LinAlgError:
            break
        p = p - dp
        if not np.all(np.isfinite(p)):
            break
        if float(np.hypot(dp[0], dp[1])) < tol:
            converged = True
            break
    return float(p[0]), float(p[1]), stable_jacobian(evaluate(p[0], p[1], target, obs, params).J), converged
