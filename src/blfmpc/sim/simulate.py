"""Closed-loop simulation: (world, plant, controller, settings) -> trajectory and status.

``simulate`` owns the loop and the stop rules and nothing else. Each row k holds the state at
t_k and the inputs applied over [t_k, t_k + dt). The run ends at the first of: ``reached``
(distance to the target <= goal_tol), ``collision`` (the vehicle's position, widened by the
plant's ``footprint_radius``, touches a *physical* obstacle of the world -- the same test for
every method, whatever model it steers with), ``diverged`` (a non-finite state or input),
``stalled`` (commanded speed -- the plant's actual speed when it names a ``speed_state``, e.g. the
marine hull's surge -- < stall_speed for stall_dwell seconds away from the goal while the
controller reports ``at_rest`` -- for the guided controllers: guidance norm < stall_guidance at a
stable equilibrium of the field (Jacobian trace < 0, det > 0; a saddle, which the vehicle
leaves in time, does not count)), ``timeout`` (t >= t_max), ``interrupted`` (an optional
``should_stop()`` returned True; the CLI sets it from a signal). It never raises on those.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import isfinite
from operator import itemgetter
from typing import Callable, Optional

import numpy as np
import pandas as pd

from blfmpc.errors import ConfigError, require_choice, require_finite, require_positive
from blfmpc.guidance.controllers import check_step_output
from blfmpc.plants import INTEGRATORS, IdentityLoop, Unicycle, stepper
from blfmpc.geometry.obstacles import ObstacleSet
from blfmpc.geometry.world import Circle, World

STATUSES = ("reached", "timeout", "stalled", "collision", "diverged", "interrupted")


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


COLUMNS = ("t", "x", "y", "psi", "v", "omega", "psi_G", "e_psiG", "omega_G", "d_G", "branch", "solve",
           "slack", "V", "clearance", "d")   # the columns of a unicycle run under the guided controllers


@dataclass
class SimResult:
    """Time-major arrays (one row per step): ``data`` (numeric columns: t, the plant's states and
    inputs, v_cmd/omega_cmd when the inputs are not the command, the controller's numeric
    diagnostics, d = distance to the target), ``text`` (string diagnostics; the solver's status
    word is ``solver_status``), the end status and a one-line message; ``frame()`` is the
    pandas view. ``models``: the obstacle models the controller steered with, when it says."""

    data: dict[str, np.ndarray]
    text: dict[str, np.ndarray]
    status: str
    message: str
    world: World
    settings: SimSettings
    fallbacks: int = 0
    solves: int = 0
    reached_at: Optional[float] = None
    models: Optional[ObstacleSet] = None
    plant: object = None   # the plant that was integrated (run_metrics asks it for its own metrics)

    @property
    def reached(self) -> bool:
        return self.status == "reached"

    @property
    def solver_status(self) -> np.ndarray:
        return self.text.get("solver_status", np.full(len(self), "", dtype=object))

    def __len__(self) -> int:
        return int(self.data["t"].shape[0])

    def frame(self) -> pd.DataFrame:
        df = pd.DataFrame(dict(self.data))
        for k, v in self.text.items():
            df[k] = v
        return df


def simulate(world: World, plant, controller, settings: SimSettings, inner_loop=None,
             should_stop: Optional[Callable[[], bool]] = None) -> SimResult:
    """Run the closed loop: ``plant`` (blfmpc.plants) from ``plant.initial_state(world.start)``
    under ``controller`` (blfmpc.guidance.controllers interface), the command turned into plant inputs
    by ``inner_loop`` (identity by default), integrated by ``settings.integrator``.

    The controller is stepped every ``settings.hold_steps`` rows; on rows in between its
    command is held and its ``held(t, measurement, diagnostics)`` (if any) gives the row's
    diagnostics. Stop rules: module docstring."""
    S = settings
    step = stepper(plant, S.integrator)
    identity = inner_loop is None
    loop = IdentityLoop() if identity else inner_loop
    snames, unames = tuple(plant.state_names), tuple(plant.input_names)
    ix, iy = snames.index("x"), snames.index("y")
    midx = [snames.index(m) for m in controller.measurement_names]
    direct = midx == list(range(len(snames)))
    with_cmd = unames != ("v", "omega")
    taken = {"t", "d", *snames, *unames} | ({"v_cmd", "omega_cmd"} if with_cmd else set())
    text_names = tuple(getattr(controller, "text_diagnostics", ()))
    dnames = tuple(controller.diagnostic_names)
    n_max = int(math.floor(S.t_max / S.dt + 1e-9)) + 1
    rows_x = [None] * n_max    # the state of each row (a list of floats), stacked at the end
    rows_d = [None] * n_max    # the controller's diagnostics tuple of each row, columns taken at the end
    rows_u = [None] * n_max    # the inputs of each row when they are the command (v, omega)
    rows_dist = [0.0] * n_max  # distance to the target of each row
    U = np.full((n_max, len(unames)), np.nan) if with_cmd else None
    C = np.full((n_max, 2), np.nan)
    num = [j for j, n in enumerate(dnames) if n not in taken and n not in text_names]
    txt = [(j, np.full(n_max, "", dtype=object)) for j, n in enumerate(dnames) if n in text_names]
    held = getattr(controller, "held", None)
    at_rest = getattr(controller, "at_rest", None)
    footprint = float(getattr(plant, "footprint_radius", 0.0) or 0.0)
    # stall test on the plant's actual speed when it has one (a hull drifts after its command stops)
    ispeed = snames.index(plant.speed_state) if getattr(plant, "speed_state", None) else None
    tx, ty = world.target
    hold = S.hold_steps
    stall_steps = int(math.ceil(S.stall_dwell / S.dt))
    state = np.asarray(plant.initial_state(world.start), dtype=float)
    controller.reset()
    loop.reset()
    stalled_for = 0
    reached_at = None
    status, message = "timeout", f"t_max = {S.t_max:g} s reached"
    diag = cmd = None
    free, fx, fy = 0.0, 0.0, 0.0   # collision-free radius (m) around (fx, fy); 0 = test this row
    cx = cy = cfree = math.nan     # the last full test's point and free radius (a vehicle at rest stays there)
    n = 0  # rows written
    dt, goal_tol, stall_speed, stall_guidance = S.dt, S.goal_tol, S.stall_speed, S.stall_guidance
    for k in range(n_max):
        t = k * dt
        sl = state.tolist()
        if not all(map(isfinite, sl)):
            status, message = "diverged", f"non-finite state at t = {t:.2f} s"
            break
        x, y = sl[ix], sl[iy]
        n = k + 1
        meas = state if direct else state[midx]
        if k % hold == 0 or diag is None:
            cmd, diag = controller.step(t, meas)
            if k == 0:   # the interface, checked once before the run rather than when its columns are stacked
                check_step_output(controller, cmd, diag, dnames, text_names, skip=taken)
            for j, arr in txt:
                arr[k] = diag[j]
        elif held is not None:
            diag = held(t, meas, diag)
        rows_d[k] = diag
        v, omega = cmd
        rows_x[k] = sl
        if with_cmd:
            u = loop.inputs(t, state, cmd)
            U[k] = u
            C[k, 0] = v
            C[k, 1] = omega
        else:                 # the inputs are the command (v, omega)
            u = cmd if identity else loop.inputs(t, state, cmd)
            rows_u[k] = u
        d = math.hypot(tx - x, ty - y)
        rows_dist[k] = d
        if not (isfinite(v) and isfinite(omega)) or (with_cmd and not np.all(np.isfinite(u))):
            status, message = "diverged", f"non-finite input at t = {t:.2f} s"
            break
        if free > 0.0:   # distance guaranteed free of obstacles at the last full test, less the path since
            free -= math.hypot(x - fx, y - fy)
            fx, fy = x, y
        if free <= 0.0:
            if x == cx and y == cy:   # the point of the last full test (a vehicle at rest): its answers
                free, fx, fy = cfree, x, y
            else:
                if world.collides(x, y, footprint):
                    status, message = "collision", f"touches a physical obstacle at t = {t:.2f} s, (x, y) = ({x:.3f}, {y:.3f})"
                    break
                free, fx, fy = world.free_radius(x, y) - footprint, x, y
                cx, cy, cfree = x, y, free
        if d <= goal_tol and reached_at is None:
            reached_at = t
            status, message = "reached", f"within {S.goal_tol:g} m of the target at t = {t:.2f} s"
            if S.stop_at_goal:
                break
        if reached_at is None and abs(v if ispeed is None else state[ispeed]) < stall_speed and at_rest is not None \
                and at_rest(meas, stall_guidance):
            stalled_for += 1
            if stalled_for >= stall_steps:
                status, message = "stalled", (f"stable equilibrium of the guidance field at (x, y) = ({x:.3f}, {y:.3f}), "
                                              f"{d:.3f} m from the target, t = {t:.2f} s")
                break
        else:
            stalled_for = 0
        if should_stop is not None and should_stop():
            status, message = "interrupted", f"interrupted at t = {t:.2f} s"
            break
        if k == n_max - 1:
            break
        state = step(t, state, u, dt)
    data = {"t": np.arange(n) * dt}   # = k * dt of the loop, row by row
    X = np.array(rows_x[:n], dtype=float).reshape(n, len(snames))
    for i, name in enumerate(snames):
        data[name] = X[:, i]
    if not with_cmd:
        U = np.array(rows_u[:n], dtype=float).reshape(n, len(unames))
    for i, name in enumerate(unames):
        data[name] = U[:n, i]
    if with_cmd:
        data["v_cmd"], data["omega_cmd"] = C[:n, 0], C[:n, 1]
    if num:
        pick = itemgetter(*num) if len(num) > 1 else (lambda d, j=num[0]: (d[j],))
        D = np.array([pick(d) for d in rows_d[:n]], dtype=float).reshape(n, len(num))
        for c, j in enumerate(num):
            data[dnames[j]] = D[:, c]
    data["d"] = np.array(rows_dist[:n], dtype=float)
    text = {("solver_status" if dnames[j] == "status" else dnames[j]): arr[:n] for j, arr in txt}
    return SimResult(data, text, status, message, world, settings,
                     fallbacks=getattr(controller, "fallbacks", 0), solves=getattr(controller, "solves", 0),
                     reached_at=reached_at, models=getattr(controller, "models", None), plant=plant)
