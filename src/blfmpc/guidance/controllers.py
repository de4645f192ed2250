"""Control laws: the proposed controller (Eq. 10 with the MPC of Eqs. 5-9) and the
circular-BLF baseline of reference [11].

Both share the same guidance (Eq. 11) and speed law (Eq. 10, first line); they differ in the
heading law and in the obstacle models they are given (the baseline is handed equivalent
circles by the scenario builder).

The controller interface (what ``blfmpc.sim.simulate`` calls): a class registered in
`CONTROLLERS` with `register_controller` (its name, parameter dataclass, config
section, display name, whether it reads Eq. 11, its diagnostics and metrics) has

* ``from_config(section, target, models, lib) -> controller`` (``section``: its validated
  parameters, the registered dataclass built from its own config section -- ``{}`` for a
  controller registered without one, the variant's overrides for a paper variant such as
  ``proposed_unconstrained``; ``models``: the scenario's
  `blfmpc.geometry.obstacles.ModelSet`; ``lib``: the validated library parameters of
  `blfmpc.pipeline.config.library_params`);
* ``measurement_names`` (the plant states it reads, in order) and ``diagnostic_names``;
* ``reset()`` and ``step(t, measurement) -> ((v, omega), diagnostics)``, diagnostics a
  tuple (a NamedTuple, say) with one value per name of ``diagnostic_names``, each a trajectory
  column: a number, or a string for the names of ``text_diagnostics`` (``text`` columns; the
  text diagnostic ``status`` is the solver's status word, the column ``solver_status``). The
  names are checked at registration (`check_diagnostic_names`), the values at the first step
  (`check_step_output`): a string where a number belongs is refused before the run, not when
  its columns are stacked at the end;
* optionally ``held(t, measurement, diagnostics)`` (the diagnostics to record on rows where
  the command is held, ``sim.control_dt`` > dt) and ``at_rest(measurement, tol) -> bool``
  (the stall rule: the field that steers it is at a stable equilibrium, |guidance| < tol).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, NamedTuple, Optional, Sequence

import numpy as np

from blfmpc.errors import (ConfigError, require_bool, require_choice, require_instance, require_nonnegative,
                           require_point, require_positive)
from blfmpc.guidance.escape import EscapeParams, EscapeState
from blfmpc.guidance.field import (FieldParams, equilibrium_near, evaluate_point, guidance_heading_xy, heading_rate_xy,
                    stable_jacobian)
from blfmpc.guidance.mpc import HeadingMPC, MPCParams
from blfmpc.guidance.field import check_reading, stable_jacobian
from blfmpc.geometry.obstacles import Ellipse, EllipseModel, ObstacleSet
from blfmpc.registry import Entry, registry

CONTROLLERS = registry("controllers")
"""name -> controller class (a `blfmpc.registry.Registry`; ``CONTROLLERS.entry(name)``
gives the registration: parameters, section, display name, what it reads and records)."""


RESERVED_COLUMNS = ("t", "d", "x", "y", "psi", "v_cmd", "omega_cmd", "solver_status")
"""Trajectory columns a diagnostic may not be named: time, the distance to the target, the states
every plant has, the command columns of a plant whose inputs are not (v, omega), and the column
the text diagnostic ``status`` is recorded as (a diagnostic of such a name would be dropped or
would overwrite the column)."""


def check_diagnostic_names(name: str, diagnostics: Sequence[str], text: Sequence[str]) -> None:
    """The diagnostics controller ``name`` declares: distinct identifiers, none of
    `RESERVED_COLUMNS`; ``text`` (the string-valued ones) among them; ``status``, the solver's
    status word recorded as ``solver_status``, only as text. ConfigError naming the first wrong one."""
    key = f"controller {name}: diagnostic_names"
    for i, d in enumerate(diagnostics):
        if not isinstance(d, str) or not d.isidentifier():
            raise ConfigError(f"{key}[{i}]", d, "must be an identifier (it names a trajectory column)")
        if d in diagnostics[:i]:
            raise ConfigError(f"{key}[{i}]", d, "is named twice (one column per name)")
        if d in RESERVED_COLUMNS:
            raise ConfigError(f"{key}[{i}]", d, f"is a column every run has ({', '.join(RESERVED_COLUMNS)}): rename it")
    for d in text:
        if d not in diagnostics:
            raise ConfigError(f"controller {name}: text_diagnostics", d, f"is not one of diagnostic_names "
                                                                         f"({', '.join(diagnostics) or 'none'})")
    if "status" in diagnostics and "status" not in text:
        raise ConfigError(f"{key}", "status", "is the solver's status word, recorded as the text column solver_status: "
                                              "add it to text_diagnostics, or give a number another name")


def _real(value) -> bool:
    """A value a float column holds: a number, a bool or None (NaN)."""
    return value is None or isinstance(value, (int, float, np.integer, np.floating, np.bool_))


def check_step_output(controller, command, diagnostics, names: Sequence[str], text: Sequence[str],
                      skip: Sequence[str] = ()) -> None:
    """What ``controller.step`` returned at the first step, against its interface: ``command`` a
    pair (v, omega) of numbers, ``diagnostics`` one value per name of ``names``, a string for
    those of ``text`` and for the others a number (a bool; None, recorded as NaN); those of
    ``skip`` are not recorded.
    ConfigError naming the controller, the diagnostic and the rule."""
    cname = getattr(controller, "registered_name", type(controller).__name__)
    try:
        pair = tuple(command)
    except TypeError:
        pair = ()
    if len(pair) != 2 or not all(c is not None and _real(c) for c in pair):
        raise ConfigError(f"controller {cname}: command", command, "must be a pair (v, omega) of numbers")
    try:
        values = tuple(diagnostics)
    except TypeError:
        raise ConfigError(f"controller {cname}: diagnostics", diagnostics,
                          f"must be a tuple of {len(names)} values, one per name of diagnostic_names") from None
    if len(values) != len(names):
        raise ConfigError(f"controller {cname}: diagnostics", diagnostics,
                          f"has {len(values)} values for the {len(names)} names of diagnostic_names "
                          f"({', '.join(names) or 'none'})")
    for n, v in zip(names, values):
        if n in skip:
            continue
        if n in text and not isinstance(v, str):
            raise ConfigError(f"controller {cname}: diagnostic {n}", v,
                              "is declared in text_diagnostics, so must be a string")
        if n not in text and not _real(v):
            rule = (f"is text, not a number: name it in text_diagnostics (register_controller(..., "
                    f"text_diagnostics=({n!r},)))" if isinstance(v, str) else
                    "must be a number, or a string named in text_diagnostics")
            raise ConfigError(f"controller {cname}: diagnostic {n}", v, rule)


SHARED_SECTIONS = ("field", "speed", "escape")
"""The config sections any controller may read beside its own: the guidance field of Eq. (11),
the speed law of Eq. (10) and the local-minimum remedy. A controller declares what it reads of
them (``register_controller(..., reads=...)``) and a setting it does not read is refused when
it differs from conf/config.yaml (`blfmpc.pipeline.config.refuse_unread`): ignored, it would give
the plain run's result under another name. (mpc's bounds are not among them: every run's
metrics read mpc.eps_max and mpc.omega_max; a controller's own section is its own.)"""

SPEED_LAW = ("speed.K_u", "speed.v_max", "speed.n", "speed.L")
"""The keys of Eq. (10)'s speed law without the turn-feasible cut (speed.turn_limit), which
bounds the field's psidot_G of Eqs. (12)-(13) and so is read only by the field controllers."""


def check_reads(name: str, reads: Sequence[str]) -> tuple[str, ...]:
    """``reads`` as a tuple: each a section of `SHARED_SECTIONS` (all its keys) or
    ``section.key`` with a key of that section's parameters; ConfigError naming the first that is not."""
    if isinstance(reads, str):
        raise ConfigError(f"controller {name}: reads", reads, 'must be a list of sections or "section.key" names')
    keys = {"field": FieldParams, "speed": SpeedParams, "escape": EscapeParams}
    for r in reads:
        section, _, key = str(r).partition(".")
        if section not in SHARED_SECTIONS or (key and key not in keys[section].__dataclass_fields__):
            raise ConfigError(f"controller {name}: reads", r, f"must be one of {', '.join(SHARED_SECTIONS)} or "
                                                              "section.key with a key of that section")
    return tuple(reads)


def register_controller(name: str, *, params: type | None = None, section: str | None = None,
                        display_name: str | None = None, reads_eq11: bool = False,
                        reads: Sequence[str] = (),
                        diagnostics: Sequence[str] | None = None, text_diagnostics: Sequence[str] | None = None,
                        metrics: Sequence[str] = (), models: str = "proposed"):
    """Class decorator: make a controller available as an experiment method and benchmark
    controller ``name``.

    params: its parameter dataclass (frozen, each field named in its docstring, defaults for
    every field: a plugin's section needs no entry in conf/config.yaml); section: the config key
    they live under (default: ``name``); the validated parameters reach ``from_config`` as its
    ``section`` argument and ``lib["controllers"][name]``; display_name: its name in tables and
    figure legends; reads_eq11: it steers by the guidance vector of Eq. (11), so an experiment's
    ``readings`` axis multiplies its runs (a method that does not read Eq. 11 runs once) and
    its runs get the metrics of the paper's field (``blfmpc.sim.metrics.FIELD_METRICS``: V,
    Theorem 1's condition, K_o, the rest point next to P_T);
    reads: what it reads of `SHARED_SECTIONS` (a section, all its keys, or ``section.key``;
    default: nothing), checked by `check_reads`: a setting of those sections it does not read
    is refused when it differs from conf/config.yaml; diagnostics: the trajectory columns it
    records (default: the class's ``diagnostic_names``); text_diagnostics: those of them whose
    values are strings (default: the class's ``text_diagnostics``, else none), both checked by
    `check_diagnostic_names`;
    metrics: the metric names it adds beyond those its diagnostics give;
    models: whose obstacle models it steers with on a paper table (``proposed``: the configured
    ``proposed.construction``, the paper ellipses; ``baseline``: the baseline's circles)."""
    if params is not None and section is None:
        section = name

    def deco(cls):
        diag = tuple(diagnostics if diagnostics is not None else getattr(cls, "diagnostic_names", ()))
        text = tuple(text_diagnostics if text_diagnostics is not None else getattr(cls, "text_diagnostics", ()))
        check_diagnostic_names(name, diag, text)
        CONTROLLERS.add(Entry(name, cls, params_cls=params, section=section, display_name=display_name or name,
                              notes=(cls.__doc__ or "").strip().split("\n")[0],
                              extra={"reads_eq11": bool(reads_eq11), "reads": check_reads(name, reads),
                                     "diagnostics": diag, "text_diagnostics": text,
                                     "metrics": tuple(metrics), "models": models}))
        cls.registered_name = name
        cls.text_diagnostics = text   # what blfmpc.sim.simulate reads from the controller
        return cls
    return deco

BRANCH_TURN = 0      # |e_psiG| >= switch angle: stop-and-turn branch of Eq. (10)
BRANCH_MPC = 1       # |e_psiG| <  switch angle: MPC branch of Eq. (10)
BRANCH_BASELINE = 2  # baseline heading law of [11], all angles

SAMPLINGS = ("every_step", "zoh_omega", "zoh_dw")

SOLVE_NONE = 0       # no MPC solve at this step (held, or not in the MPC branch)
SOLVE_OK = 1         # an accepted MPC solve
SOLVE_FALLBACK = 2   # the solve failed; the fallback law was used


@dataclass(frozen=True)
class SpeedParams:
    """Eq. (10), first line, and Remark 4: K_u (gain on d_G, Table 1: 1), v_max (m/s, 0.5),
    n (exponent of p_L, 2), L (rad, the angle at which p_L reaches 0; Remark 4: pi/4).
    turn_limit (rad/s, None = off; issue 21, beyond the paper): `turn_feasible_speed`."""

    K_u: float
    v_max: float
    n: float
    L: float
    turn_limit: Optional[float] = None

    def __post_init__(self) -> None:
        for key in ("K_u", "v_max", "n", "L"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))
        if self.turn_limit is not None:
            object.__setattr__(self, "turn_limit", require_positive("turn_limit", self.turn_limit))


def assistance(phi: float, n: float, L: float) -> float:
    """Remark 4, direction-error assistance function p_L(n, phi) = (L^n - sat_L(phi^n)) / L^n
    with sat_L(phi^n) = min(|phi|^n, L^n): 1 at phi = 0, 0 once |phi| >= L."""
    Ln = L ** n
    return (Ln - min(abs(phi) ** n, Ln)) / Ln


def speed_law(e_psiG: float, d_G: float, sp: SpeedParams) -> float:
    """Eq. (10), first line: v = v_max tanh(K_u p_L(n, e_psiG) d_G)."""
    return sp.v_max * math.tanh(sp.K_u * assistance(e_psiG, sp.n, sp.L) * d_G)


def turn_feasible_speed(v: float, omega_G: float, limit: float) -> tuple[float, float]:
    """Issue 21, beyond the paper: the speed cut so that the guidance direction turns no faster
    than ``limit`` (rad/s). psidot_G of Eqs. (12)-(13) is linear in v (J [v cos psi, v sin psi]),
    so v' = v min(1, limit / |psidot_G|) gives |psidot_G'| = min(|psidot_G|, limit): the
    kinematic relation r = kappa U of path following (the turn rate a path asks for is its
    curvature times the speed; Breivik & Fossen 2008, "Guidance laws for planar motion control",
    IEEE CDC) read as a speed bound for a vehicle whose turn rate is bounded.
    Returns (v', psidot_G')."""
    a = abs(omega_G)
    if a <= limit:
        return v, omega_G
    s = limit / a
    return v * s, omega_G * s


def turn_law(e_psiG: float, omega_G: float, K_w: float) -> float:
    """Eq. (10), outer branch (stop-and-turn; the law of [11]): omega = omega_G - K_w tanh(e_psiG)."""
    return omega_G - K_w * math.tanh(e_psiG)


class Control(NamedTuple):
    """What a controller returns at one call: v (m/s), omega (rad/s), psi_G and e_psiG (rad),
    omega_G = psidot_G (rad/s), d_G (norm of Eq. 11's vector), branch and solve flags (module
    constants), MPC slack kappa, the solver's status word ("" when no solve was made), and
    the field's V (Eq. 4) and clearance min_i (d_e,i - R_o,i) at the state."""

    v: float
    omega: float
    psi_G: float
    e_psiG: float
    omega_G: float
    d_G: float
    branch: int
    solve: int
    slack: float
    status: str
    V: float
    clearance: float


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


DIAGNOSTICS = tuple(f for f in Control._fields if f not in ("v", "omega"))

GUIDED_METRICS = ("final_d_G", "max_abs_e_psiG", "settle_time_e", "tv_e_psiG", "S_final", "S_rest", "total_slack",
                  "mpc_solves", "mpc_fallbacks", "time_in_mpc_branch", "max_dV", "V0", "time_outside_eps")
"""The metrics ``blfmpc.sim.metrics.run_metrics`` computes from the guided controllers'
diagnostics (Control's fields): both paper methods declare them."""


def obstacle_models(obstacles) -> tuple[tuple, ObstacleSet]:
    """(the models as a tuple, their `ObstacleSet`) of a controller's ``obstacles`` argument: an
    ObstacleSet (as is; the tuple is empty) or a sequence of `Ellipse` / `EllipseModel`
    objects; anything else (None, a bare model, a tuple of numbers) is a ConfigError naming
    ``obstacles`` or ``obstacles[i]``, not an AttributeError inside the field."""
    if isinstance(obstacles, ObstacleSet):
        return (), obstacles
    rule = "must be an ObstacleSet or a sequence of obstacle models (Ellipse / EllipseModel)"
    if obstacles is None or isinstance(obstacles, (str, bytes, dict, Ellipse, EllipseModel)):
        raise ConfigError("obstacles", obstacles, rule)
    try:
        models = tuple(obstacles)
    except TypeError:
        raise ConfigError("obstacles", obstacles, rule) from None
    for i, o in enumerate(models):
        if not isinstance(o, (Ellipse, EllipseModel)):
            raise ConfigError(f"obstacles[{i}]", o, "must be an obstacle model (Ellipse / EllipseModel; physical "
                                                    "shapes go in a World)")
    return models, ObstacleSet.of(models)


class _GuidedController:
    """Shared part: guidance (Eq. 11), heading rate (Eqs. 12-13) and the speed law.
    ``obstacles``: a ModelSet or a sequence of obstacle models."""

    measurement_names = ("x", "y", "psi")
    diagnostic_names = Control._fields
    text_diagnostics = ("status",)

    def __init__(self, target: Sequence[float], obstacles, field: FieldParams, speed: SpeedParams,
                 escape: EscapeParams | None = None):
        require_instance("field", field, FieldParams)
        require_instance("speed", speed, SpeedParams)
        require_instance("escape", escape, EscapeParams, optional=True)
        self.target = require_point("target", target)
        self.obstacles, self.obs = obstacle_models(obstacles)
        check_reading(self.obs, field)
        self.field = field
        self.speed = speed
        self._fs = None
        self._d_G = math.inf
        self.escape = _escape_state(self.target, self.obs, field, escape)  # issue 13

    @property
    def models(self) -> ObstacleSet:
        return self.obs

    def step(self, t: float, measurement: np.ndarray):
        """The controller interface: ((v, omega), diagnostics) at time t."""
        c = self.control(t, measurement)
        return (c.v, c.omega), c

    def held(self, t: float, measurement: np.ndarray, last: Control) -> Control:  # noqa: ARG002
        """Diagnostics on a row where ``last``'s command is held: the field at the true state,
        e_psiG against the held psi_G, no slack and no solve."""
        x, y = float(measurement[0]), float(measurement[1])
        fs = evaluate_point(x, y, self.target, self.obs, self.field)
        self._fs = (x, y, fs)
        return last._replace(e_psiG=math.remainder(measurement[2] - last.psi_G, 2.0 * math.pi),
                             slack=0.0, solve=SOLVE_NONE, status="", V=fs.V, clearance=fs.clearance)

    def at_rest(self, measurement: np.ndarray, tol: float) -> bool:
        """Stall test: the norm d_G of the guidance vector at the last controller call below
        ``tol``, at a stable equilibrium of the guidance field at ``measurement`` (Jacobian
        trace < 0, determinant > 0; for the exact reading a local minimum of V)."""
        if self._d_G >= tol:
            return False
        x, y = float(measurement[0]), float(measurement[1])
        fs = self._fs[2] if self._fs is not None and self._fs[0] == x and self._fs[1] == y else \
            evaluate_point(x, y, self.target, self.obs, self.field)
        return stable_jacobian(((fs.jxx, fs.jxy), (fs.jyx, fs.jyy)))

    def _guide(self, state: np.ndarray, t: float = 0.0):
        """Field evaluation (Eqs. 3, 4, 11 in plain floats), then the escape hook (issue 13),
        then the heading psi_G, its rate (Eqs. 12-13) and the speed law (Eq. 10)."""
        x, y, psi = float(state[0]), float(state[1]), float(state[2])
        fs = evaluate_point(x, y, self.target, self.obs, self.field)
        self._fs = (x, y, fs)
        gx, gy, jxx, jxy, jyx, jyy = fs.gx, fs.gy, fs.jxx, fs.jxy, fs.jyx, fs.jyy
        if self.escape is not None:  # issue 13: local-minimum remedy (blfmpc.guidance.escape), on arrays
            J = np.array([[jxx, jxy], [jyx, jyy]])
            g, J = self.escape.guide(t, state, np.array([gx, gy]), J, fs.V, np.asarray(fs.d_e, dtype=float),
                                     self.obs.R, stable_jacobian(J))
            gx, gy, jxx, jxy, jyx, jyy = (float(g[0]), float(g[1]), float(J[0, 0]), float(J[0, 1]),
                                          float(J[1, 0]), float(J[1, 1]))
        d_G, psi_G = guidance_heading_xy(gx, gy)
        self._d_G = d_G
        e = _wrap(psi - psi_G)
        v = speed_law(e, d_G, self.speed)
        omega_G = heading_rate_xy(gx, gy, jxx, jxy, jyx, jyy, v, psi)
        if self.speed.turn_limit is not None:   # issue 21: the guidance turns no faster than the vehicle can
            v, omega_G = turn_feasible_speed(v, omega_G, self.speed.turn_limit)
        if self.escape is not None:
            self.escape.observe_speed(v)
        return v, psi_G, e, omega_G, d_G, fs.V, fs.clearance

    def reset(self) -> None:
        """Clear any internal state before a new run."""
        if self.escape is not None:
            self.escape.reset()


def _escape_state(target, obs: ObstacleSet, field: FieldParams, params: EscapeParams | None):
    """issue 13: the controller's EscapeState for ``field.escape`` (None for ``"none"``); the
    trigger ignores stalls at the field's rest point next to P_T (Newton from P_T)."""
    if field.escape == "none":
        return None
    if params is None:
        raise ConfigError("field.escape", field.escape, "needs the escape parameters (config section escape)")
    if field.attractive != "quadratic":  # blfmpc.guidance.escape.split takes g_att = r_o (P_T - p)
        raise ConfigError("field.escape", field.escape, "is defined for the paper's quadratic attractive term "
                                                        "(field.attractive=quadratic)")
    ex, ey, stable, ok = equilibrium_near(target[0], target[1], target, obs, field)
    rest = (ex, ey) if ok and stable else None
    centers = np.column_stack([obs.cx, obs.cy]) if len(obs) else np.empty((0, 2))
    min_K = float(np.min(obs.K)) if len(obs) else math.inf
    return EscapeState(field.escape, params, target, field.r_o, centers, min_K, rest, models=obs)


@dataclass(frozen=True)
class ProposedParams:
    """K_w: gain of the stop-and-turn branch (Table 1: 5); switch: |e_psiG| at which Eq. (10)
    changes branch (rad, pi/4); sampling: when the MPC is solved,
    ``"every_step"``: at every controller call (every integration step unless sim.control_dt
    says otherwise), T being only the step of the prediction model (Eq. 9);
    ``"zoh_omega"``: every T seconds, omega(k) = omega_G(k) + dw(k) held until the next solve
    (Eq. 6 read as a sampled-data law);
    ``"zoh_dw"``: every T seconds, dw(k) held while omega_G is fed forward at every call
    (the MPC's model eps(k+1) = eps(k) + T dw(k) is then exact);
    clip_turn: also clip the stop-and-turn branch's omega to the MPC's |omega| bound when the
    MPC is constrained (Eq. 10 as printed does not: False).
    """

    K_w: float
    switch: float
    sampling: str
    clip_turn: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "K_w", require_positive("K_w", self.K_w))
        object.__setattr__(self, "switch", require_positive("switch", self.switch))
        require_choice("sampling", self.sampling, SAMPLINGS)
        require_bool("clip_turn", self.clip_turn)


@register_controller("proposed", params=ProposedParams, section="heading", display_name="proposed",
                     reads_eq11=True, reads=SHARED_SECTIONS, metrics=GUIDED_METRICS)
class ProposedController(_GuidedController):
    """Eq. (10): speed law with p_L, stop-and-turn branch for |e_psiG| >= switch, else
    omega = omega_G + dw from the heading MPC (Eq. 6).

    A failed or inaccurate QP solve is replaced by the documented fallback: the outer-branch
    law's correction -K_w tanh(e_psiG), clipped to the MPC's input bounds when they are on;
    every such step is counted in ``fallbacks`` and marked ``SOLVE_FALLBACK``.
    """

    def __init__(self, target, obstacles, field: FieldParams, speed: SpeedParams,
                 params: ProposedParams, mpc: MPCParams, mpc_object: HeadingMPC | None = None,
                 escape: EscapeParams | None = None):
        require_instance("params", params, ProposedParams)
        require_instance("mpc", mpc, MPCParams)
        super().__init__(target, obstacles, field, speed, escape)
        self.params = params
        self.mpc_params = mpc
        self.mpc = mpc_object if mpc_object is not None else HeadingMPC(mpc)
        self.reset()

    @classmethod
    def from_config(cls, section, target, models, lib: dict) -> "ProposedController":
        """``section``: the validated ``heading`` section (`ProposedParams`; else
        ``lib["proposed"]``), or a mapping that may set ``constrained`` (bool) to override
        mpc.constrained."""
        mp: MPCParams = lib["mpc"]
        params = section if isinstance(section, ProposedParams) else lib["proposed"]
        if isinstance(section, Mapping) and section.get("constrained") is not None:
            mp = MPCParams(**{**mp.__dict__, "constrained": bool(section["constrained"])})
        return cls(target, models, lib["field"], lib["speed"], params, mp, HeadingMPC(mp),
                   escape=lib.get("escape"))

    def reset(self) -> None:
        super().reset()
        self._held_dw = 0.0
        self._held_omega = 0.0
        self._next_solve = -math.inf
        self._last_branch = BRANCH_TURN
        self.fallbacks = 0
        self.solves = 0

    def control(self, t: float, state: np.ndarray) -> Control:
        v, psi_G, e, omega_G, d_G, V, clear = self._guide(state, t)
        P = self.params
        if abs(e) >= P.switch:
            self._last_branch = BRANCH_TURN
            omega = turn_law(e, omega_G, P.K_w)
            if P.clip_turn and self.mpc_params.constrained:
                wmax = self.mpc_params.omega_max
                omega = min(max(omega, -wmax), wmax)
            return Control(v, omega, psi_G, e, omega_G, d_G, BRANCH_TURN, SOLVE_NONE, 0.0, "", V, clear)
        due = (P.sampling == "every_step" or self._last_branch != BRANCH_MPC
               or t >= self._next_solve - 1e-9)
        self._last_branch = BRANCH_MPC
        if not due:
            omega = omega_G + self._held_dw if P.sampling == "zoh_dw" else self._held_omega
            return Control(v, omega, psi_G, e, omega_G, d_G, BRANCH_MPC, SOLVE_NONE, 0.0, "", V, clear)
        self._next_solve = t + self.mpc_params.T
        self.solves += 1
        step = self.mpc.solve(e, omega_G)
        if step.ok:
            dw, flag, slack, status = step.dw, SOLVE_OK, step.slack, step.status
        else:
            self.fallbacks += 1
            dw = -P.K_w * math.tanh(e)
            if self.mpc_params.constrained:
                wmax = self.mpc_params.omega_max
                dw = min(max(dw, -wmax - omega_G), wmax - omega_G)
            flag, slack, status = SOLVE_FALLBACK, 0.0, f"fallback:{step.status}"
        self._held_dw = dw
        self._held_omega = omega_G + dw
        return Control(v, self._held_omega, psi_G, e, omega_G, d_G, BRANCH_MPC, flag, slack, status, V, clear)


@dataclass(frozen=True)
class BaselineParams:
    """Heading law of the baseline [11] (not reproduced in the paper; our reading):
    ``law="tanh"``: omega = omega_G - K_w tanh(e_psiG) at every angle (the outer branch of
    Eq. 10, which the paper says is [11]'s controller); ``law="pid"``:
    omega = omega_G - (kp e + ki int e dt + kd de/dt). No state constraints.

    ``omega_limit``: None (the default) applies the law's omega as it comes, the reading of
    Eq. (10) the tables use; a value saturates it to |omega| <= omega_limit rad/s, the reading
    under which [11] is a saturation controller, as the paper's introduction and Section 4.2.2
    call it (Table 1's omega_max = 0.5 rad/s is the vehicle's bound)."""

    law: str
    K_w: float
    kp: float
    ki: float
    kd: float
    omega_limit: Optional[float] = None

    def __post_init__(self) -> None:
        require_choice("law", self.law, ("tanh", "pid"))
        object.__setattr__(self, "K_w", require_positive("K_w", self.K_w))
        object.__setattr__(self, "kp", require_positive("kp", self.kp))
        for key in ("ki", "kd"):
            object.__setattr__(self, key, require_nonnegative(key, getattr(self, key)))
        if self.omega_limit is not None:
            object.__setattr__(self, "omega_limit", require_positive("omega_limit", self.omega_limit))


@register_controller("baseline", params=BaselineParams, section="baseline", display_name="[11]",
                     reads_eq11=True, reads=SHARED_SECTIONS, metrics=GUIDED_METRICS, models="baseline")
class BaselineController(_GuidedController):
    """The circular-BLF controller of [11] as the paper describes it: the same guidance and
    speed law, equivalent circles for obstacles, heading by `BaselineParams`'s law."""

    def __init__(self, target, obstacles, field: FieldParams, speed: SpeedParams, params: BaselineParams,
                 escape: EscapeParams | None = None):
        require_instance("params", params, BaselineParams)
        super().__init__(target, obstacles, field, speed, escape)
        self.params = params
        self.reset()

    @classmethod
    def from_config(cls, section, target, models, lib: dict) -> "BaselineController":
        """``section``: the validated ``baseline`` section (`BaselineParams`; else ``lib["baseline"]``)."""
        params = section if isinstance(section, BaselineParams) else lib["baseline"]
        return cls(target, models, lib["field"], lib["speed"], params, escape=lib.get("escape"))

    def reset(self) -> None:
        super().reset()
        self._integral = 0.0
        self._prev: tuple[float, float] | None = None
        self.fallbacks = 0
        self.solves = 0

    def control(self, t: float, state: np.ndarray) -> Control:
        v, psi_G, e, omega_G, d_G, V, clear = self._guide(state, t)
        P = self.params
        if P.law == "tanh":
            omega = turn_law(e, omega_G, P.K_w)
        else:
            deriv = 0.0
            if self._prev is not None and t > self._prev[0]:
                h = t - self._prev[0]
                self._integral += e * h
                deriv = _wrap(e - self._prev[1]) / h
            self._prev = (t, e)
            omega = omega_G - (P.kp * e + P.ki * self._integral + P.kd * deriv)
        if P.omega_limit is not None:   # [11] read as a saturation controller
            omega = min(max(omega, -P.omega_limit), P.omega_limit)
        return Control(v, omega, psi_G, e, omega_G, d_G, BRANCH_BASELINE, SOLVE_NONE, 0.0, "", V, clear)


