"""The improved Gaussian BLF (Eq. 4), its guidance vector (Eq. 11) and the desired-heading
rate (Eqs. 12-13), vectorised over N obstacles.

Two readings of Eq. (11) (see ``docs``/``REPLICATION.md``):

* ``"exact"``: (x_G, y_G) = -grad V, the repulsive terms divided by a_i^2 sigma_i and
  b_i^2 sigma_i. This is what the paper's own derivatives x_s, y_s (after Eq. 12) and its
  Lyapunov argument Vdot = -v d_G cos(e_psiG) need.
* ``"printed"``: the repulsive terms divided by sigma_i only, as Eq. (11) is typeset. This is
  not a gradient field when a_i, b_i != 1, so Theorem 1's Vdot <= 0 no longer follows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import require_choice, require_positive
from .obstacles import ObstacleSet

READINGS = ("exact", "printed")


@dataclass(frozen=True)
class FieldParams:
    """r_o: attractive gain of Eq. (4) (Table 1: r_o = 1); reading: which form of Eq. (11)
    gives the guidance vector, ``"exact"`` or ``"printed"`` (module docstring)."""

    r_o: float = 1.0
    reading: str = "exact"

    def __post_init__(self) -> None:
        object.__setattr__(self, "r_o", require_positive("r_o", self.r_o))
        require_choice("reading", self.reading, READINGS)


def _gaussians(x, y, obs: ObstacleSet):
    """Shared pieces: e_xOi, e_yOi and E_i = exp(-(d_e,i - R_o,i) / sigma_i) (Eq. 4)."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    ex = obs.cx - x
    ey = obs.cy - y
    de = ex * ex / (obs.a * obs.a) + ey * ey / (obs.b * obs.b)
    E = np.exp(-(de - obs.R) / obs.sigma)
    return ex, ey, de, E


def potential(x, y, target, obs: ObstacleSet, params: FieldParams) -> np.ndarray:
    """Eq. (4): V = (r_o / 2) d^2 + sum_i (K_o,i / 2) exp(-(d_e,i - R_o,i) / sigma_i).

    ``x``, ``y`` scalars or arrays of the same shape; returns V of that shape."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    d2 = (target[0] - x) ** 2 + (target[1] - y) ** 2
    attract = 0.5 * params.r_o * d2
    if len(obs) == 0:
        return attract
    _, _, _, E = _gaussians(x, y, obs)
    return attract + 0.5 * np.sum(obs.K * E, axis=-1)


def _weights(obs: ObstacleSet, reading: str):
    """The factors that multiply K_o,i e_xOi E_i and K_o,i e_yOi E_i in Eq. (11)."""
    if reading == "exact":
        return 1.0 / (obs.a * obs.a * obs.sigma), 1.0 / (obs.b * obs.b * obs.sigma)
    return 1.0 / obs.sigma, 1.0 / obs.sigma


def guidance(x: float, y: float, target, obs: ObstacleSet, params: FieldParams):
    """Eq. (11) and its Jacobian (used by Eqs. 12-13).

    x_G = r_o e_xT - sum_i K_o,i w_x,i e_xOi E_i,  y_G = r_o e_yT - sum_i K_o,i w_y,i e_yOi E_i,
    with (w_x, w_y) = (1/(a^2 sigma), 1/(b^2 sigma)) for ``reading="exact"`` (then
    (x_G, y_G) = -grad V) and (1/sigma, 1/sigma) for ``"printed"``.
    Using dE/dx = 2 E e_xO / (a^2 sigma) and dE/dy = 2 E e_yO / (b^2 sigma):

        dx_G/dx = -r_o + sum K w_x (E - e_xO dE/dx),   dx_G/dy = -sum K w_x e_xO dE/dy,
        dy_G/dx = -sum K w_y e_yO dE/dx,                dy_G/dy = -r_o + sum K w_y (E - e_yO dE/dy),

    which for the exact reading are the paper's printed x_s, y_s coefficients.

    Returns (g, J): g = array([x_G, y_G]); J = 2x2 array [[dx_G/dx, dx_G/dy], [dy_G/dx, dy_G/dy]].
    """
    r_o = params.r_o
    gx = r_o * (target[0] - x)
    gy = r_o * (target[1] - y)
    jxx = -r_o
    jyy = -r_o
    jxy = 0.0
    jyx = 0.0
    if len(obs):
        ex, ey, _, E = _gaussians(x, y, obs)
        wx, wy = _weights(obs, params.reading)
        kx = obs.K * wx * E
        ky = obs.K * wy * E
        dEx = 2.0 * ex / (obs.a * obs.a * obs.sigma)  # (dE/dx) / E
        dEy = 2.0 * ey / (obs.b * obs.b * obs.sigma)  # (dE/dy) / E
        gx -= float(kx @ ex)
        gy -= float(ky @ ey)
        jxx += float(kx @ (1.0 - ex * dEx))
        jxy -= float(kx @ (ex * dEy))
        jyx -= float(ky @ (ey * dEx))
        jyy += float(ky @ (1.0 - ey * dEy))
    return np.array([gx, gy]), np.array([[jxx, jxy], [jyx, jyy]])


def guidance_heading(g: np.ndarray) -> tuple[float, float]:
    """d_G = sqrt(x_G^2 + y_G^2) and psi_G = atan2(y_G, x_G) (after Eq. 11)."""
    return float(np.hypot(g[0], g[1])), float(np.arctan2(g[1], g[0]))


def heading_rate(g: np.ndarray, J: np.ndarray, v: float, psi: float) -> float:
    """Eqs. (12)-(13): psidot_G = (ydot_G x_G - y_G xdot_G) / (x_G^2 + y_G^2) with
    [xdot_G, ydot_G] = J [v cos psi, v sin psi] (the paper's v x_s, v y_s). Zero where d_G = 0."""
    d2 = g[0] * g[0] + g[1] * g[1]
    if d2 == 0.0:
        return 0.0
    c, s = np.cos(psi), np.sin(psi)
    gdx = v * (J[0, 0] * c + J[0, 1] * s)
    gdy = v * (J[1, 0] * c + J[1, 1] * s)
    return float((gdy * g[0] - g[1] * gdx) / d2)


def wrap_angle(a):
    """Wrap an angle (rad) to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
