"""Unicycle kinematics of the ASV, Eq. (1), and fixed-step integrators."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

INTEGRATORS = ("euler", "rk4")


def unicycle_rhs(state: np.ndarray, v: float, omega: float) -> np.ndarray:
    """Eq. (1): (xdot, ydot, psidot) = (v cos psi, v sin psi, omega); state = (x, y, psi)."""
    psi = state[2]
    return np.array([v * math.cos(psi), v * math.sin(psi), omega])


def step_euler(state: np.ndarray, v: float, omega: float, dt: float) -> np.ndarray:
    """One forward-Euler step of Eq. (1) with the inputs held over ``dt`` (s)."""
    psi = state[2]
    return np.array([state[0] + dt * v * math.cos(psi), state[1] + dt * v * math.sin(psi),
                     psi + dt * omega])


def step_rk4(state: np.ndarray, v: float, omega: float, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of Eq. (1) with (v, omega) held over ``dt`` (s)."""
    k1 = unicycle_rhs(state, v, omega)
    k2 = unicycle_rhs(state + 0.5 * dt * k1, v, omega)
    k3 = unicycle_rhs(state + 0.5 * dt * k2, v, omega)
    k4 = unicycle_rhs(state + dt * k3, v, omega)
    return state + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrator(name: str) -> Callable[[np.ndarray, float, float, float], np.ndarray]:
    """The step function registered under ``name`` (``"euler"`` or ``"rk4"``)."""
    return {"euler": step_euler, "rk4": step_rk4}[name]
