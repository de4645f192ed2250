"""Closed-loop simulation: (scenario, controller, settings) -> trajectory and status.

Each row k holds the state at t_k and the inputs applied over [t_k, t_k + dt). The run ends at
the first of: ``reached`` (distance to target <= goal_tol), ``collision`` (some d_e,i <= R_o,i
of the controller's own obstacles), ``diverged`` (a non-finite state or input), ``stalled``
(speed < stall_speed and d_G < stall_guidance for stall_dwell seconds away from the goal, at a
point where the guidance field's equilibrium is stable -- its Jacobian has trace < 0 and
determinant > 0, which for the exact reading of Eq. 11 is a local minimum of V; a saddle, which
the vehicle leaves in time, does not count), ``timeout`` (t >= t_max). It never raises on those.
"""

from __future__ import annotations

import math
import signal
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pandas as pd

from .errors import ConfigError, require_choice, require_finite, require_positive
from .field import evaluate, stable_jacobian
from .model import INTEGRATORS, integrator
from .obstacles import Ellipse, ObstacleSet, Rectangle, check_outside

STATUSES = ("reached", "timeout", "stalled", "collision", "diverged", "interrupted")


@dataclass(frozen=True)
class Scenario:
    """start: (x0, y0, psi0) in m, m, rad; target (m); obstacles: what the controller's field
    uses (checked for collision); rectangles: physical obstacles (for metrics and plots)."""

    start: tuple[float, float, float]
    target: tuple[float, float]
    obstacles: tuple[Ellipse, ...] = ()
    rectangles: tuple[Rectangle, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        if len(self.start) != 3:
            raise ConfigError("start", self.start, "must be (x0, y0, psi0)")
        start = tuple(require_finite(f"start[{i}]", v) for i, v in enumerate(self.start))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "target", tuple(require_finite(f"target[{i}]", v)
                                                 for i, v in enumerate(self.target)))
        if len(self.target) != 2:
            raise ConfigError("target", self.target, "must be (x, y)")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "rectangles", tuple(self.rectangles))
        check_outside(start[:2], self.obstacles, "start")
        check_outside(self.target, self.obstacles, "target")


@dataclass(frozen=True)
class SimSettings:
    """dt: integration step (s); integrator: ``"euler"`` or ``"rk4"``; t_max (s); goal_tol (m);
    control_dt: controller sample period (s), None = every step (must be a multiple of dt);
    stall_speed (m/s), stall_guidance, stall_dwell (s): the stall test; stop_at_goal: end the
    run at the goal tolerance (False: run to t_max, status still ``reached`` if it got there)."""

    dt: float
    integrator: str
    t_max: float
    goal_tol: float
    control_dt: Optional[float]
    stall_speed: float
    stall_guidance: float
    stall_dwell: float
    stop_at_goal: bool

    def __post_init__(self) -> None:
        if not isinstance(self.stop_at_goal, bool):
            raise ConfigError("stop_at_goal", self.stop_at_goal, "must be true or false")
        for key in ("dt", "t_max", "goal_tol", "stall_speed", "stall_guidance", "stall_dwell"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))
        require_choice("integrator", self.integrator, INTEGRATORS)
        if self.t_max < self.dt:
            raise ConfigError("t_max", self.t_max, f"must be >= dt = {self.dt}")
        if self.control_dt is not None:
            cdt = require_positive("control_dt", self.control_dt)
            m = cdt / self.dt
            if abs(m - round(m)) > 1e-9 or round(m) < 1:
                raise ConfigError("control_dt", self.control_dt, f"must be a whole multiple of dt = {self.dt}")
            object.__setattr__(self, "control_dt", cdt)

    @property
    def hold_steps(self) -> int:
        return 1 if self.control_dt is None else int(round(self.control_dt / self.dt))


COLUMNS = ("t", "x", "y", "psi", "psi_G", "e_psiG", "v", "omega", "omega_G", "d_G", "d", "V",
           "clearance", "slack", "branch", "solve")


@dataclass
class SimResult:
    """Time-major arrays (one row per step, ``COLUMNS``), the MPC solver status words, the end
    status and a one-line message; ``frame()`` is the pandas view."""

    data: dict[str, np.ndarray]
    solver_status: np.ndarray
    status: str
    message: str
    scenario: Scenario
    settings: SimSettings
    fallbacks: int = 0
    solves: int = 0
    reached_at: Optional[float] = None

    @property
    def reached(self) -> bool:
        return self.status == "reached"

    def __len__(self) -> int:
        return int(self.data["t"].shape[0])

    def frame(self) -> pd.DataFrame:
        df = pd.DataFrame({k: self.data[k] for k in COLUMNS})
        df["solver_status"] = self.solver_status
        return df


class _Interrupt:
    """Turns SIGINT/SIGTERM into a flag the loop checks, so a run ends with status
    ``interrupted`` and the caller decides what to write (installed only in the main thread)."""

    def __init__(self) -> None:
        self.flag = False
        self._old: dict = {}

    def __enter__(self):
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):  # noqa: ARG002
        self.flag = True

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


def simulate(scenario: Scenario, controller, settings: SimSettings) -> SimResult:
    """Run the closed loop of Eq. (1) under ``controller`` from ``scenario.start``.

    ``controller`` has ``control(t, state) -> Control`` (controllers module), ``reset()``, and the
    attributes ``target``, ``obs`` (ObstacleSet) and ``field`` (FieldParams) it steers with.
    Rows where the controller was called record its view (psi_G, e_psiG, V, clearance); rows
    where its inputs are held (``control_dt`` > dt) record the field at the true state and
    e_psiG against the held psi_G."""
    S = settings
    step = integrator(S.integrator)
    n_max = int(math.floor(S.t_max / S.dt + 1e-9)) + 1
    cols = {k: np.full(n_max, np.nan) for k in COLUMNS}
    status_words = np.full(n_max, "", dtype=object)
    obs: ObstacleSet = controller.obs
    target = controller.target
    fparams = controller.field
    has_obs = len(obs) > 0
    hold = S.hold_steps
    stall_steps = int(math.ceil(S.stall_dwell / S.dt))
    state = np.array(scenario.start, dtype=float)
    controller.reset()
    stalled_for = 0
    reached_at = None
    status, message = "timeout", f"t_max = {S.t_max:g} s reached"
    ctl = None
    n = 0  # rows written
    with _Interrupt() as intr:
        for k in range(n_max):
            t = k * S.dt
            x, y = state[0], state[1]
            if not np.all(np.isfinite(state)):
                status, message = "diverged", f"non-finite state at t = {t:.2f} s"
                break
            n = k + 1
            if k % hold == 0 or ctl is None:
                ctl = controller.control(t, state)
                V, clear = ctl.V, ctl.clearance
                cols["e_psiG"][k] = ctl.e_psiG
                cols["slack"][k] = ctl.slack
                cols["solve"][k] = ctl.solve
                status_words[k] = ctl.status
            else:
                # inputs held between controller samples: record the field at the true state
                fs = evaluate(x, y, target, obs, fparams)
                V = fs.V
                clear = float((fs.d_e - obs.R).min()) if has_obs else math.inf
                cols["e_psiG"][k] = math.remainder(state[2] - ctl.psi_G, 2.0 * math.pi)
                cols["slack"][k] = 0.0
                cols["solve"][k] = 0
            cols["psi_G"][k] = ctl.psi_G
            cols["omega_G"][k] = ctl.omega_G
            cols["d_G"][k] = ctl.d_G
            cols["branch"][k] = ctl.branch
            v, omega = ctl.v, ctl.omega
            cols["t"][k] = t
            cols["x"][k] = x
            cols["y"][k] = y
            cols["psi"][k] = state[2]
            cols["v"][k] = v
            cols["omega"][k] = omega
            d = math.hypot(target[0] - x, target[1] - y)
            cols["d"][k] = d
            cols["V"][k] = V
            cols["clearance"][k] = clear
            if not (math.isfinite(v) and math.isfinite(omega)):
                status, message = "diverged", f"non-finite input at t = {t:.2f} s"
                break
            if clear <= 0.0:
                status, message = "collision", f"d_e <= R_o at t = {t:.2f} s, (x, y) = ({x:.3f}, {y:.3f})"
                break
            if d <= S.goal_tol and reached_at is None:
                reached_at = t
                status, message = "reached", f"within {S.goal_tol:g} m of the target at t = {t:.2f} s"
                if S.stop_at_goal:
                    break
            if reached_at is None and abs(v) < S.stall_speed and ctl.d_G < S.stall_guidance \
                    and stable_jacobian(evaluate(x, y, target, obs, fparams).J):
                stalled_for += 1
                if stalled_for >= stall_steps:
                    status, message = "stalled", (f"stable equilibrium of the guidance field at (x, y) = ({x:.3f}, {y:.3f}), "
                                                  f"{d:.3f} m from the target, t = {t:.2f} s")
                    break
            else:
                stalled_for = 0
            if intr.flag:
                status, message = "interrupted", f"interrupted by a signal at t = {t:.2f} s"
                break
            if k == n_max - 1:
                break
            state = step(state, v, omega, S.dt)
    data = {c: a[:n] for c, a in cols.items()}
    return SimResult(data, status_words[:n], status, message, scenario, settings,
                     fallbacks=getattr(controller, "fallbacks", 0), solves=getattr(controller, "solves", 0),
                     reached_at=reached_at)
