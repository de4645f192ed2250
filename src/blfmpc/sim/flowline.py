"""Analysis of the guidance field itself, independent of any controller.

`flow_line` follows the direction of the guidance vector of Eq. (11) from a start point,
dp/ds = g(p) / |g(p)| in arc length s: the path of an ideal heading tracker that always points
along g at constant speed (for the exact reading, a normalised steepest descent of V, Eq. 4).
Where it ends -- at P_T, at a rest point of the field, or nowhere within a length budget -- is
a property of the field, not of the heading controller. Integration by
``scipy.integrate.solve_ivp`` with terminal events; only ``field.evaluate`` is called.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from blfmpc.guidance.field import FieldParams, evaluate
from blfmpc.geometry.obstacles import ObstacleSet


class FlowLine(NamedTuple):
    """s: arc length (m) of each point; x, y: the line (m); status: ``"target"`` (came within
    ``goal_tol`` of P_T), ``"rest"`` (|g| fell below ``g_tol``: a rest point of the field),
    ``"collision"`` (entered a safety set, some d_e,i <= R_o,i), or ``"length"`` (the budget
    ``s_max`` ran out); end_distance: final distance to P_T (m); end_g: |g| at the end."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    status: str
    end_distance: float
    end_g: float


def flow_line(start, target, obs: ObstacleSet, params: FieldParams, *, goal_tol: float,
              g_tol: float, s_max: float, max_step: float = 0.05) -> FlowLine:
    """Integrate dp/ds = g / |g| (Eq. 11's guidance direction) from ``start`` (m) until P_T is
    within ``goal_tol`` (m), |g| < ``g_tol`` (a rest point), a safety set is entered, or the
    arc length reaches ``s_max`` (m). ``max_step`` (m) bounds the solver's step so that a
    narrow basin is not stepped over. RK45 with rtol 1e-8, atol 1e-10."""
    tx, ty = float(target[0]), float(target[1])

    def rhs(_s, p):
        g = evaluate(p[0], p[1], target, obs, params).g
        n = math.hypot(g[0], g[1])
        return [0.0, 0.0] if n == 0.0 else [g[0] / n, g[1] / n]

    def at_target(_s, p):
        return math.hypot(p[0] - tx, p[1] - ty) - goal_tol

    def at_rest(_s, p):
        g = evaluate(p[0], p[1], target, obs, params).g
        return math.hypot(g[0], g[1]) - g_tol

    def inside(_s, p):
        st = evaluate(p[0], p[1], target, obs, params)
        return float(np.min(st.d_e - obs.R)) if len(obs) else 1.0

    events = [at_target, at_rest, inside]
    for ev in events:
        ev.terminal = True
        ev.direction = -1
    sol = solve_ivp(rhs, (0.0, float(s_max)), [float(start[0]), float(start[1])], method="RK45",
                    events=events, max_step=max_step, rtol=1e-8, atol=1e-10)
    status = "length"
    for name, te in zip(("target", "rest", "collision"), sol.t_events):
        if len(te):
            status = name
            break
    x, y = sol.y
    g = evaluate(x[-1], y[-1], target, obs, params).g
    return FlowLine(sol.t, x, y, status, float(math.hypot(x[-1] - tx, y[-1] - ty)), float(math.hypot(g[0], g[1])))
