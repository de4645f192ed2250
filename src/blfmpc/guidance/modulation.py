"""Dynamical-system modulation, a peer guidance method (issue 20).

Sources (facts carried over, no code or text copied):

* S. M. Khansari-Zadeh and A. Billard, "A dynamical system approach to realtime obstacle
  avoidance", Autonomous Robots 32(4):433-454, 2012 (KZB12): the modulated system
  xdot = M(p) f(p) with M = E D E^-1; the ellipsoid distance function
  Gamma(p) = sum_i (p~_i / a_i)^(2 p_i) (p~ = p - centre in the obstacle frame), which for
  p_i = 1 is d_e / R_o of Eq. (3) here; the eigenvalues 1 -/+ 1 / |Gamma|^(1/rho) with the
  reactivity rho; the tail effect (no modulation along the first direction once the flow
  moves away from the obstacle); Gamma clamped to 1 inside an obstacle.
* L. Huber, A. Billard and J.-J. Slotine, "Avoidance of convex and concave obstacles with
  convergence ensured through contraction", IEEE Robotics and Automation Letters
  4(2):1462-1469, 2019 (HBS19): the first column of E is the *reference direction*
  r = (p - p_r) / |p - p_r| from a reference point p_r inside the obstacle (here its centre),
  the others an orthonormal basis of the tangent plane of the level set of Gamma (normal
  n = grad Gamma); D = diag(lambda_r, lambda_e) with lambda_r = 1 - 1/Gamma^(1/rho),
  lambda_e = 1 + 1/Gamma^(1/rho); several obstacles: each one modulates f on its own
  (xdot_o = M_o f), the results are combined by weights
  w_o = prod_{i != o} (Gamma_i - 1) / sum_k prod_{i != k} (Gamma_i - 1), a weighted mean of the
  magnitudes |xdot_o| and a weighted mean of the directions taken in the "kappa space" of
  directions relative to f (the directional weighted mean). In the plane that space is the
  signed angle from f to xdot_o, so the mean direction is f's direction turned by
  sum_o w_o angle(f, xdot_o). The same weight formula is in LASA's C++ implementation of
  HBS19 (github.com/epfl-lasa/obstacleAvoidance_Cpp, ObstacleAvoidance.cpp, ``weights``,
  method 1, "method described in the paper") and, in the equivalent normalised 1/(Gamma - 1)
  form used here, in the authors' Python library (github.com/hubernikus/
  dynamic_obstacle_avoidance, ``utils.compute_weights``).

Equation numbers of HBS19 could not be checked against the published text from here (only
the preprint's opening and the authors' code were available), so the docstrings cite the
content, not numbers. Properties used by the tests: at Gamma = 1 lambda_r = 0, so xdot is
tangent to the boundary (n . xdot = 0: impenetrability); with one obstacle w = 1 and far away
(Gamma -> inf) xdot -> f; with several, at Gamma_o = 1 w_o = 1 and the others 0.

Choices of this implementation (not in the papers, stated where they matter):

* Gamma_i = d_e,i / R_o,i (Eq. 3 over the model's safety level): 1 on the model's safety
  boundary, > 1 outside, 0 at the centre; it is KZB12's Gamma with p = 1, and for an ellipse
  the square of HBS19's radial ratio |p - c| / |b(p) - c| (b the boundary point on the ray), so
  rho = 2 here gives the decay of HBS19's rho = 1 on that ratio.
* several obstacles are combined as in HBS19 (weights, weighted magnitude, directional mean),
  not by KZB12's product of the obstacles' matrices with weighted eigenvalues.
* static obstacles only: the papers' relative-velocity terms for moving obstacles are absent.
* inside a model (Gamma < 1, reachable only by a vehicle that follows g imperfectly) Gamma is
  clamped to 1: lambda_r = 0, the flow runs along the level set and does not push outwards
  (the authors' code has an optional repulsive term there; it is not used).
* the weights are evaluated as w_o = (1 / (Gamma_o - 1)) / sum_k 1 / (Gamma_k - 1), the same
  number as the product form divided through by prod_i (Gamma_i - 1), which does not under- or
  overflow with many obstacles; at or inside a boundary (Gamma_o <= 1) the weights are equal
  over the obstacles there and 0 elsewhere (the product form's limit with one such obstacle).
* the nominal system is the linear f(p) = -k (p - P_T) (HBS19's and KZB12's examples use
  linear attractors), so |f| = k |p - P_T| plays the part of d_G in the speed law (Eq. 10).
* the Jacobian of the modulated field is analytic (`modulated_point`); the tests hold it
  to central finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from blfmpc.errors import (ConfigError, require_between, require_bool, require_instance, require_keys, require_point,
                           require_positive)
from blfmpc.geometry.obstacles import ObstacleSet
from blfmpc.guidance.controllers import (SOLVE_NONE, SPEED_LAW, Control, ProposedController, ProposedParams,
                                         SpeedParams, obstacle_models, register_controller, speed_law)
from blfmpc.guidance.field import stable_jacobian
from blfmpc.guidance.jit import compiled_once, rebound
from blfmpc.guidance.mpc import HeadingMPC, MPCParams

TWO_PI = 2.0 * math.pi


# Bounds of the modulation's own settings: f = -k (p - P_T) is squared (|f| for the speed law),
# so with |p - P_T| up to the coordinate box's diagonal (2.8e6 m) k <= 1e6 1/s keeps |f|^2 below
# 1e25 (k = 1e308 gave RuntimeWarnings and exit 0); Gamma^(-1/rho) with Gamma up to ~1e25 stays a
# normal float for rho in [0.01, 100] (the papers use 1; the peer benchmark 2 and 4).
K_MAX = 1e6
RHO_RANGE = (0.01, 100.0)


@dataclass(frozen=True)
class ModulationParams:
    """The modulation arm's own section.

    k: gain (1/s) of the nominal linear system f(p) = -k (p - P_T); |f| is the d_G of the
    speed law (Eq. 10), so k = r_o (Table 1: 1) gives the proposed method's pull far from
    obstacles. rho: reactivity (KZB12, HBS19; > 0): the eigenvalues are
    1 -/+ Gamma^(-1/rho), so a larger rho reacts farther from the obstacle (rho = 1 is the
    papers' default; with this Gamma = d_e / R_o, rho = 2 matches HBS19's rho = 1 on the
    radial distance ratio). tail_effect: True keeps the modulation behind the obstacle as
    the plain M = E D E^-1 does; False removes it (KZB12's tail-effect option, also in the
    authors' code): lambda_r = 1 once f points away from the obstacle (n . f > 0)."""

    k: float
    rho: float
    tail_effect: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", require_positive("k", self.k))
        if self.k > K_MAX:
            raise ConfigError("k", self.k, f"must be at most {K_MAX:g} 1/s (|f|^2 = k^2 |p - P_T|^2 overflows double "
                                           "precision within the coordinate bound beyond)")
        object.__setattr__(self, "rho", require_between("rho", require_positive("rho", self.rho), *RHO_RANGE,
                                                        "Gamma^(-1/rho) under- or overflows beyond"))
        require_bool("tail_effect", self.tail_effect)

    @classmethod
    def from_section(cls, section: Mapping, key: str = "modulation") -> "ModulationParams":
        """From a config mapping with exactly the keys k, rho, tail_effect (one-line ConfigError
        naming ``key.<name>`` otherwise)."""
        require_keys(key, section, ("k", "rho", "tail_effect"), listing="expected")
        try:
            return cls(**{name: section[name] for name in ("k", "rho", "tail_effect")})
        except ConfigError as exc:
            raise ConfigError(f"{key}.{exc.key}", exc.value, exc.rule) from None


# ----------------------------------------------------------------------------------------
# The pieces, one obstacle at a time (readable; the tests use them as the reference)
# ----------------------------------------------------------------------------------------
def gamma(x: float, y: float, obs: ObstacleSet) -> np.ndarray:
    """Gamma_i(p) = d_e,i(p) / R_o,i for every model (shape (N,)): 1 on the safety boundary,
    > 1 outside, 0 at the centre (KZB12's ellipsoid Gamma with p = 1)."""
    ex, ey = x - obs.cx, y - obs.cy
    return (obs.A11 * ex * ex + 2.0 * obs.A12 * ex * ey + obs.A22 * ey * ey) / obs.R


def nominal_ds(x: float, y: float, target: Sequence[float], k: float) -> tuple[float, float]:
    """The nominal linear system f(p) = -k (p - P_T)."""
    return (-k * (x - target[0]), -k * (y - target[1]))


def eigenvalues(G: float, rho: float) -> tuple[float, float]:
    """(lambda_r, lambda_e) = (1 - 1/Gamma^(1/rho), 1 + 1/Gamma^(1/rho)) (KZB12, HBS19), with
    Gamma clamped to 1 inside the obstacle (lambda_r = 0, lambda_e = 2 there, as KZB12's
    weights and the authors' code treat Gamma < 1)."""
    d = 1.0 if G <= 1.0 else G ** (-1.0 / rho)
    return 1.0 - d, 1.0 + d


def basis(x: float, y: float, obs: ObstacleSet, i: int) -> np.ndarray:
    """E = [r, t] of model i at p: r = (p - c_i) / |p - c_i| the reference direction (centre as
    reference point, HBS19), t the unit tangent of the level set of Gamma_i, n / |n| turned by
    +90 degrees, n = grad Gamma_i = 2 A_i (p - c_i) / R_o,i. Columns r and t."""
    ex, ey = x - obs.cx[i], y - obs.cy[i]
    nx = obs.A11[i] * ex + obs.A12[i] * ey
    ny = obs.A12[i] * ex + obs.A22[i] * ey
    nn = math.hypot(nx, ny)
    ne = math.hypot(ex, ey)
    return np.array([[ex / ne, -ny / nn], [ey / ne, nx / nn]])


def modulation_matrix(x: float, y: float, obs: ObstacleSet, i: int, rho: float) -> np.ndarray:
    """M_i = E D E^-1 (KZB12, with HBS19's reference-direction basis), D = diag(lambda_r,
    lambda_e) of `eigenvalues` at Gamma_i(p). Without the tail-effect switch."""
    E = basis(x, y, obs, i)
    lr, le = eigenvalues(float(gamma(x, y, obs)[i]), rho)
    return E @ np.diag([lr, le]) @ np.linalg.inv(E)


def weights(G: np.ndarray) -> np.ndarray:
    """HBS19's weights w_o = prod_{i != o} (Gamma_i - 1) / sum_k prod_{i != k} (Gamma_i - 1),
    evaluated as the normalised 1 / (Gamma_o - 1) (the same numbers, see the module docstring);
    obstacles at or inside their boundary share the weight equally."""
    s = np.asarray(G, dtype=float) - 1.0
    crit = s <= 0.0
    if crit.any():
        return crit / float(crit.sum())
    u = 1.0 / s
    return u / u.sum()


# ----------------------------------------------------------------------------------------
# The field at one point with its Jacobian, in plain floats (what a controller step needs)
# ----------------------------------------------------------------------------------------
class ModPoint(NamedTuple):
    """The modulated field at one point: g = (gx, gy), its direction psi_G (rad) and norm d_G,
    the gradient (dpsi_x, dpsi_y) of psi_G, the Jacobian J = [[jxx, jxy], [jyx, jyy]] of g,
    gamma_min = min_i Gamma_i and clearance = min_i (d_e,i - R_o,i) (inf without models)."""

    gx: float
    gy: float
    psi_G: float
    d_G: float
    dpsi_x: float
    dpsi_y: float
    jxx: float
    jxy: float
    jyx: float
    jyy: float
    gamma_min: float
    clearance: float


def _one(x, y, fx, fy, k, row, rho, tail_effect):
    """One model's modulated velocity xdot_o = lambda_r alpha r + lambda_e beta t (f = alpha r +
    beta t) and its Jacobian, in floats. Returns (xdot_x, xdot_y, J rows, Gamma, grad Gamma,
    d_e - R). Derivatives: J_r = (I - r r') / |e|, J_nhat = (I - nhat nhat') H / |n| with
    H = 2 A / R, t = Rot90 nhat, grad (a x b) = J_a' (b_y, -b_x) + J_b' (-a_y, a_x) with
    a x b = a_x b_y - a_y b_x, alpha = (f x t) / Delta, beta = (r x f) / Delta, Delta = r x t."""
    cx, cy, A11, A12, A22, R = row[0], row[1], row[2], row[3], row[4], row[5]
    ex = x - cx
    ey = y - cy
    Aex = A11 * ex + A12 * ey
    Aey = A12 * ex + A22 * ey
    de = ex * Aex + ey * Aey
    G = de / R
    gGx = 2.0 * Aex / R                      # n = grad Gamma
    gGy = 2.0 * Aey / R
    ne = _hypot(ex, ey)
    nn = _hypot(gGx, gGy)
    if ne == 0.0 or nn == 0.0:                # at the reference point: no direction is defined
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, G, gGx, gGy, de - R
    rx, ry = ex / ne, ey / ne
    hx, hy = gGx / nn, gGy / nn               # nhat
    tx, ty = -hy, hx                          # t = Rot90 nhat
    # J_r (symmetric)
    inv_e = 1.0 / ne
    r11, r12, r22 = (1.0 - rx * rx) * inv_e, -rx * ry * inv_e, (1.0 - ry * ry) * inv_e
    # J_nhat = (I - h h') H / |n|, H = 2 A / R
    s = 2.0 / (R * nn)
    P11, P12, P22 = 1.0 - hx * hx, -hx * hy, 1.0 - hy * hy
    n11 = s * (P11 * A11 + P12 * A12)
    n12 = s * (P11 * A12 + P12 * A22)
    n21 = s * (P12 * A11 + P22 * A12)
    n22 = s * (P12 * A12 + P22 * A22)
    # J_t: t_x = -h_y, t_y = h_x
    t11, t12, t21, t22 = -n21, -n22, n11, n12
    delta = rx * ty - ry * tx                 # r x t = r . nhat > 0 for a convex model
    ft = fx * ty - fy * tx                    # f x t
    rf = rx * fy - ry * fx                    # r x f
    alpha = ft / delta
    beta = rf / delta
    # gradients of the three cross products (J_f = -k I)
    d_ft_x = -k * ty + (t11 * -fy + t21 * fx)
    d_ft_y = k * tx + (t12 * -fy + t22 * fx)
    d_rf_x = (r11 * fy + r12 * -fx) + k * ry
    d_rf_y = (r12 * fy + r22 * -fx) - k * rx
    d_dl_x = (r11 * ty + r12 * -tx) + (t11 * -ry + t21 * rx)
    d_dl_y = (r12 * ty + r22 * -tx) + (t12 * -ry + t22 * rx)
    d_al_x = (d_ft_x - alpha * d_dl_x) / delta
    d_al_y = (d_ft_y - alpha * d_dl_y) / delta
    d_be_x = (d_rf_x - beta * d_dl_x) / delta
    d_be_y = (d_rf_y - beta * d_dl_y) / delta
    # eigenvalues and their gradients
    if G > 1.0:
        dl = G ** (-1.0 / rho)
        c = -dl / (rho * G)
        d_dl_gx, d_dl_gy = c * gGx, c * gGy   # grad of Gamma^(-1/rho)
    else:
        dl, d_dl_gx, d_dl_gy = 1.0, 0.0, 0.0
    lam_r, lam_e = 1.0 - dl, 1.0 + dl
    if not tail_effect and alpha > 0.0:       # moving away from the obstacle: no radial modulation
        lam_r, g_lr_x, g_lr_y = 1.0, 0.0, 0.0
    else:
        g_lr_x, g_lr_y = -d_dl_gx, -d_dl_gy
    ar = lam_r * alpha
    at = lam_e * beta
    g_ar_x = alpha * g_lr_x + lam_r * d_al_x
    g_ar_y = alpha * g_lr_y + lam_r * d_al_y
    g_at_x = beta * d_dl_gx + lam_e * d_be_x
    g_at_y = beta * d_dl_gy + lam_e * d_be_y
    ux = ar * rx + at * tx
    uy = ar * ry + at * ty
    # J = r grad(ar)' + ar J_r + t grad(at)' + at J_t
    j11 = rx * g_ar_x + ar * r11 + tx * g_at_x + at * t11
    j12 = rx * g_ar_y + ar * r12 + tx * g_at_y + at * t12
    j21 = ry * g_ar_x + ar * r12 + ty * g_at_x + at * t21
    j22 = ry * g_ar_y + ar * r22 + ty * g_at_y + at * t22
    return ux, uy, j11, j12, j21, j22, G, gGx, gGy, de - R


def _field_loop(x, y, fx, fy, k, rows, rho, tail_effect):
    """The fields of `ModPoint` at p for models ``rows`` (at least one; ``ObstacleSet.rows`` as
    float tuples, or the same as an (N, 8) array for the compiled form, `_compiled`) and a
    nominal f = (fx, fy) != 0: `_one` per model, then the weights, the weighted magnitude and
    the directional mean of `modulated_point` in one pass each. Plain loops and floats only, so
    numba compiles it unchanged; ``_hypot`` and ``_remainder`` are math.hypot and
    math.remainder interpreted and their bit-for-bit replicas (`_cpython_hypot`,
    `_ieee_remainder`) compiled, so both forms give the same bits."""
    phi_f = math.atan2(fy, fx)
    n = len(rows)
    if n == 1:
        ux, uy, j11, j12, j21, j22, G, _, _, clear = _one(x, y, fx, fy, k, rows[0], rho, tail_effect)
        m = _hypot(ux, uy)
        m2 = m * m
        if m2 == 0.0:   # no direction (m = 0, or its square underflows)
            return 0.0, 0.0, phi_f, 0.0, 0.0, 0.0, j11, j12, j21, j22, G, clear
        psi = math.atan2(uy, ux)
        return ux, uy, psi, m, (ux * j21 - uy * j11) / m2, (ux * j22 - uy * j12) / m2, j11, j12, j21, j22, G, clear
    parts = [_one(x, y, fx, fy, k, row, rho, tail_effect) for row in rows]
    n_crit = 0
    for p in parts:
        if p[6] - 1.0 <= 0.0:
            n_crit += 1
    w = [0.0] * n
    gwx = [0.0] * n
    gwy = [0.0] * n
    if n_crit:   # at or inside a boundary: equal weights there, 0 elsewhere, constant
        for i in range(n):
            if parts[i][6] - 1.0 <= 0.0:
                w[i] = 1.0 / n_crit
    else:        # w_o = u_o / S, u_o = 1 / (Gamma_o - 1), S = sum u; grad u_o = -grad Gamma_o u_o^2
        u = [1.0 / (p[6] - 1.0) for p in parts]
        S = 0.0
        for ui in u:
            S += ui
        sgx = 0.0
        sgy = 0.0
        for i in range(n):
            w[i] = u[i] / S
            gwx[i] = -parts[i][7] * u[i] * u[i]
            gwy[i] = -parts[i][8] * u[i] * u[i]
            sgx += gwx[i]
            sgy += gwy[i]
        for i in range(n):
            gwx[i] = (gwx[i] - w[i] * sgx) / S
            gwy[i] = (gwy[i] - w[i] * sgy) / S
    m = 0.0
    theta = 0.0
    gpx = 0.0
    gpy = 0.0
    gmx = 0.0
    gmy = 0.0
    gmin = math.inf
    clear = math.inf
    for i in range(n):
        ux, uy, j11, j12, j21, j22, G, _, _, c = parts[i]
        wi = w[i]
        if G < gmin:
            gmin = G
        if c < clear:
            clear = c
        mi = _hypot(ux, uy)
        mi2 = mi * mi
        if mi2 == 0.0:   # no direction (mi = 0, or so small that its square underflows: a ZeroDivisionError)
            th, gax, gay, gmix, gmiy = 0.0, 0.0, 0.0, 0.0, 0.0
        else:
            th = _remainder(math.atan2(uy, ux) - phi_f, TWO_PI)
            gax, gay = (ux * j21 - uy * j11) / mi2, (ux * j22 - uy * j12) / mi2
            gmix, gmiy = (ux * j11 + uy * j21) / mi, (ux * j12 + uy * j22) / mi
        m += wi * mi
        theta += wi * th
        gpx += wi * gax + th * gwx[i]
        gpy += wi * gay + th * gwy[i]
        gmx += wi * gmix + mi * gwx[i]
        gmy += wi * gmiy + mi * gwy[i]
    psi = phi_f + theta
    c = math.cos(psi)
    sn = math.sin(psi)
    # J = ghat grad m' + m ghat_perp grad psi'
    return (m * c, m * sn, _remainder(psi, TWO_PI), m, gpx, gpy, c * gmx - m * sn * gpx, c * gmy - m * sn * gpy,
            sn * gmx + m * c * gpx, sn * gmy + m * c * gpy, gmin, clear)


# ----------------------------------------------------------------------------------------
# math.hypot and math.remainder, bit for bit, in code numba compiles
# ----------------------------------------------------------------------------------------
_SPLIT = 134217729.0   # 2^27 + 1: Veltkamp's splitting constant for doubles


def _two_square(a):
    """(a^2 rounded, its exact rounding error) by Veltkamp's split and Dekker's product
    (T. J. Dekker, "A floating-point technique for extending the available precision",
    Numerische Mathematik 18, 1971), for |a| < 1."""
    p = a * a
    t = _SPLIT * a
    hi = t - (t - a)
    lo = a - hi
    return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo


def _cpython_hypot(x, y):
    """math.hypot(x, y) to the last bit: CPython (3.10 and later) does not call libm's hypot
    (numba's math.hypot does, which differs by an ulp at times) but scales by a power of two,
    squares exactly, sums with compensation and corrects the square root once by a Newton
    step (R. Hettinger's vector_norm in CPython's Modules/mathmodule.c); the same steps here.
    NaN and infinity as math.hypot (an infinity wins over a NaN)."""
    ax = abs(x)
    ay = abs(y)
    mx = 0.0
    if ax > mx:
        mx = ax
    if ay > mx:
        mx = ay
    if mx == math.inf:
        return mx
    if x != x or y != y:
        return math.nan
    if mx == 0.0:
        return mx
    _, e = math.frexp(mx)
    post = 1.0
    if e < -1023:   # subnormal: make the coordinates normal first, as CPython does
        post = 2.2250738585072014e-308
        ax, ay, mx = ax / post, ay / post, mx / post
        _, e = math.frexp(mx)
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for v in (ax, ay):
        p, lo = _two_square(v * scale)
        s = csum + p
        frac2 += (csum - s) + p
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    p, lo = _two_square(h)      # (-h) h = -(h h), its error -(the error of h h)
    s = csum + -p
    frac2 += (csum - s) + -p
    csum = s
    frac1 += -lo
    d = csum - 1.0 + (frac1 + frac2)
    h += d / (2.0 * h)
    return post * (h / scale)


def _ieee_remainder(x, y):
    """math.remainder(x, y) for a finite y > 0 (IEEE 754's remainder, exact: x - n y with n the
    integer nearest x / y, ties to even), from the exact fmod of |x| by y; NaN for a NaN or
    infinite x (math.remainder raises ValueError on an infinite x)."""
    if x != x or abs(x) == math.inf:
        return math.nan
    ax = abs(x)
    m = np.fmod(ax, y)
    c = y - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:   # a tie: m = y / 2; keep the even multiple
        r = m - 2.0 * np.fmod(0.5 * (ax - m), y)
    return math.copysign(1.0, x) * r


_hypot = math.hypot            # the interpreted forms (rebound to the replicas in `_compiled`)
_remainder = math.remainder
_COMPILED: dict = {}


def _compiled():
    """`_field_loop` compiled by numba (``nopython``, cached on disk) with `_one`, `_cpython_hypot`
    and `_ieee_remainder`, or None when numba is not installed (then `modulated_point` runs the
    loop interpreted; the same bits either way, tests/test_modulation_compiled.py)."""
    def build(jit):
        hyp = jit(rebound(_cpython_hypot, _two_square=jit(_two_square)))
        one = jit(rebound(_one, _hypot=hyp))
        return jit(rebound(_field_loop, _one=one, _hypot=hyp, _remainder=jit(_ieee_remainder)))
    return compiled_once(_COMPILED, "loop", build)


def modulated_point(x: float, y: float, target: Sequence[float], obs: ObstacleSet,
                    params: ModulationParams, compiled: bool | None = None) -> ModPoint:
    """The modulated field g(p) of HBS19 at one point with psi_G = atan2(g), d_G = |g|, the
    gradient of psi_G (for the heading rate) and the Jacobian of g, all analytic.

    Each model o gives xdot_o = M_o f (`_one`); with weights w_o (`weights`),
    m = sum w_o |xdot_o|, theta_o = the signed angle from f to xdot_o (|theta_o| < pi: lambda_r
    >= 0 and lambda_e > 0 keep xdot_o in f's quadrant of the (r, t) basis), and
    psi_G = atan2(f) + sum w_o theta_o, g = m (cos psi_G, sin psi_G). Gradients:
    grad psi_G = sum w_o grad angle(xdot_o) + sum theta_o grad w_o (sum w_o = 1),
    grad m = sum w_o grad |xdot_o| + sum |xdot_o| grad w_o, and
    J = ghat grad m' + m ghat_perp grad psi_G'. Where f = 0 (at P_T) g = 0 and its heading is
    taken as 0 with zero gradient. The loop over the models is `_field_loop`, compiled by numba
    when it is installed (``compiled=None``; False forces the interpreted loop, True the
    compiled one)."""
    k = params.k
    x, y = float(x), float(y)
    fx, fy = nominal_ds(x, y, target, k)
    rows = obs.rows
    n = len(rows)
    if n == 0:   # the plain attractor: grad psi = (f_x grad f_y - f_y grad f_x) / |f|^2, J = -k I
        d2 = fx * fx + fy * fy
        if d2 == 0.0:
            return ModPoint(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -k, 0.0, 0.0, -k, math.inf, math.inf)
        return ModPoint(fx, fy, math.atan2(fy, fx), math.sqrt(d2), k * fy / d2, -k * fx / d2,
                        -k, 0.0, 0.0, -k, math.inf, math.inf)
    if fx == 0.0 and fy == 0.0:   # at P_T: g = 0; J taken as -k I (P_T is the stable rest point)
        G = gamma(x, y, obs)
        return ModPoint(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -k, 0.0, 0.0, -k, float(G.min()),
                        float((G * obs.R - obs.R).min()))
    loop = _compiled() if compiled is not False else None
    if compiled and loop is None:
        raise RuntimeError("modulated_point(compiled=True) needs numba, which is not installed")
    if loop is None:
        return ModPoint(*_field_loop(x, y, fx, fy, k, rows, params.rho, params.tail_effect))
    return ModPoint(*loop(x, y, fx, fy, k, obs.row_array(), params.rho, bool(params.tail_effect)))


def modulated_velocity(x: float, y: float, target: Sequence[float], obs: ObstacleSet,
                       params: ModulationParams) -> np.ndarray:
    """g(p) of `modulated_point` as an array (2,)."""
    p = modulated_point(x, y, target, obs, params)
    return np.array([p.gx, p.gy])


# ----------------------------------------------------------------------------------------
# The controller
# ----------------------------------------------------------------------------------------
@register_controller("modulation", params=ModulationParams, section="modulation", display_name="DS modulation",
                     reads=SPEED_LAW)
class ModulationController(ProposedController):
    """The modulated direction followed by the proposed method's heading law and speed law:
    psi_G = the direction of g (`modulated_point`), d_G = |g|, omega_G = grad psi_G .
    (v cos psi, v sin psi) (the heading rate of Eqs. 12-13 for this field), then Eq. (10)
    exactly as `ProposedController` (stop-and-turn for |e_psiG| >= switch, else the
    heading MPC of Eqs. 5-9 with its fallback), so a comparison with it isolates the guidance
    field. ``params`` are the heading law's (ProposedParams), ``modulation`` this method's own.

    Diagnostics are the proposed controller's (`Control`); V (Eq. 4) does not exist for
    this field and is NaN; clearance is min_i (d_e,i - R_o,i) as for the proposed field.
    The guarantee of the method (impenetrability, convergence from almost every start for
    non-intersecting convex models) is for a point that follows g; the unicycle follows it only
    up to its heading error."""

    display_name = "DS modulation (Huber et al. 2019)"

    def __init__(self, target, obstacles, speed: SpeedParams, heading: ProposedParams, mpc: MPCParams,
                 params: ModulationParams, mpc_object: HeadingMPC | None = None):
        require_instance("speed", speed, SpeedParams)
        require_instance("heading", heading, ProposedParams)
        require_instance("mpc", mpc, MPCParams)
        require_instance("params", params, ModulationParams)
        require_instance("mpc_object", mpc_object, HeadingMPC, optional=True)
        # the state ProposedController.control and reset read, set here without the BLF field
        self.target = require_point("target", target)
        self.obstacles, self.obs = obstacle_models(obstacles)
        self.field = None
        self.escape = None
        self.speed = speed
        self.modulation = params
        self.params = heading
        self.mpc_params = mpc
        self.mpc = mpc_object if mpc_object is not None else HeadingMPC(mpc)
        self._pt = None
        self._d_G = math.inf
        self.reset()

    @classmethod
    def from_config(cls, section, target, models, lib: dict) -> "ModulationController":
        """``section``: k, rho, tail_effect (`ModulationParams`); or, when it is empty, a
        ModulationParams under ``lib["modulation"]``. The heading law, MPC and speed law are
        the proposed method's (lib["proposed"], lib["mpc"], lib["speed"])."""
        params = section if isinstance(section, ModulationParams) else (lib.get("modulation") if not section else None)
        if not isinstance(params, ModulationParams):
            params = ModulationParams.from_section(section or {})
        mp: MPCParams = lib["mpc"]
        return cls(target, models, lib["speed"], lib["proposed"], mp, params, HeadingMPC(mp))

    def point(self, x: float, y: float) -> ModPoint:
        """The modulated field at (x, y), remembered for `at_rest` at the same point."""
        if self._pt is not None and self._pt[0] == x and self._pt[1] == y:
            return self._pt[2]
        p = modulated_point(x, y, self.target, self.obs, self.modulation)
        self._pt = (x, y, p)
        return p

    def _guide(self, state: np.ndarray, t: float = 0.0):
        """(v, psi_G, e_psiG, omega_G, d_G, V = NaN, clearance) for ProposedController.control."""
        x, y, psi = float(state[0]), float(state[1]), float(state[2])
        p = self.point(x, y)
        self._d_G = p.d_G
        e = math.remainder(psi - p.psi_G, TWO_PI)
        v = speed_law(e, p.d_G, self.speed)
        omega_G = v * (p.dpsi_x * math.cos(psi) + p.dpsi_y * math.sin(psi))
        return v, p.psi_G, e, omega_G, p.d_G, math.nan, p.clearance

    def held(self, t: float, measurement: np.ndarray, last: Control) -> Control:  # noqa: ARG002
        """Diagnostics on a held row: e_psiG against the held psi_G, clearance at the true state."""
        p = self.point(float(measurement[0]), float(measurement[1]))
        return last._replace(e_psiG=math.remainder(measurement[2] - last.psi_G, TWO_PI), slack=0.0,
                             solve=SOLVE_NONE, status="", clearance=p.clearance)

    def at_rest(self, measurement: np.ndarray, tol: float) -> bool:
        """|g| at the last call below ``tol`` at a stable equilibrium of g (trace J < 0,
        det J > 0); the boundary saddles of the modulated field do not count."""
        if self._d_G >= tol:
            return False
        p = self.point(float(measurement[0]), float(measurement[1]))
        return stable_jacobian(((p.jxx, p.jxy), (p.jyx, p.jyy)))
