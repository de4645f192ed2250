"""Configuration: the structured schema that Hydra validates (types, unknown keys) and
:func:`build`, the one place where a composed config becomes library objects and where every
value is checked (a :class:`ConfigError` names the key path, the value and the rule).

Data flows one way: config -> :class:`RunSpec` (scenario + controller + settings) ->
``simulate`` -> trajectory -> metrics and figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any, Callable, List, Mapping, Optional

from .controllers import (BaselineController, BaselineParams, ProposedController, ProposedParams,
                          SpeedParams)
from .errors import ConfigError, require_point, require_positive
from .field import READINGS, FieldParams
from .mpc import HeadingMPC, MPCParams
from .obstacles import Ellipse, circle_for, overlapping_pairs, rectangle_of
from .simulate import Scenario, SimSettings

METHODS = ("proposed", "proposed_unconstrained", "baseline")


# ----------------------------------------------------------------------------------------
# Schema (OmegaConf structured config). Types and key names only; values are checked in build.
# ----------------------------------------------------------------------------------------
@dataclass
class VehicleConf:
    psi0: float = 0.0


@dataclass
class SpeedConf:
    K_u: float = 1.0
    v_max: float = 0.5
    n: float = 2.0
    L: float = math.pi / 4


@dataclass
class HeadingConf:
    K_w: float = 5.0
    switch: float = math.pi / 4
    sampling: str = "every_step"
    clip_turn: bool = False


@dataclass
class FieldConf:
    r_o: float = 1.0
    reading: str = "exact"


@dataclass
class ObstacleDefaultsConf:
    K_o: float = 80.0
    sigma: float = 0.25
    R_o: float = 1.0


@dataclass
class MPCConf:
    p: int = 10
    c: int = 10
    T: float = 0.2
    q: float = 30.0
    r: float = 5.0
    beta: float = 10.0
    kappa_max: Optional[float] = 10.0
    constrained: bool = True
    eps_max: float = math.pi / 4
    omega_max: float = 0.5
    backend: str = "daqp"


@dataclass
class SimConf:
    dt: float = 0.01
    integrator: str = "euler"
    t_max: float = 60.0
    goal_tol: float = 0.05
    control_dt: Optional[float] = None
    stall_speed: float = 1e-3
    stall_guidance: float = 1e-2
    stall_dwell: float = 2.0
    stop_at_goal: bool = True


@dataclass
class MetricsConf:
    settle_tol: float = 0.05


@dataclass
class BaselineConf:
    law: str = "tanh"
    K_w: float = 5.0
    kp: float = 5.0
    ki: float = 0.0
    kd: float = 0.0
    circle_source: str = "rectangle"
    circle_form: str = "scaled"


@dataclass
class ObstacleConf:
    center: List[float] = dc_field(default_factory=lambda: [0.0, 0.0])
    a: float = 1.0
    b: float = 1.0
    K_o: Optional[float] = None
    sigma: Optional[float] = None
    R_o: Optional[float] = None


@dataclass
class CaseConf:
    name: str = "case"
    start: List[float] = dc_field(default_factory=lambda: [0.0, 0.0])
    target: List[float] = dc_field(default_factory=lambda: [1.0, 1.0])
    obstacles: List[ObstacleConf] = dc_field(default_factory=list)


@dataclass
class ExperimentConf:
    name: str = "table1"
    title: str = "Table 1: base parameters"
    methods: List[str] = dc_field(default_factory=lambda: ["proposed"])
    readings: Optional[List[str]] = None   # None: the one reading field.reading
    cases: List[CaseConf] = dc_field(default_factory=list)
    figures: List[str] = dc_field(default_factory=list)


@dataclass
class OutputConf:
    results_dir: str = "results"
    figures_dir: str = "paper_figures"
    write_figures: bool = True
    write_trajectories: bool = True
    progress: bool = True


@dataclass
class Config:
    vehicle: VehicleConf = dc_field(default_factory=VehicleConf)
    speed: SpeedConf = dc_field(default_factory=SpeedConf)
    heading: HeadingConf = dc_field(default_factory=HeadingConf)
    field: FieldConf = dc_field(default_factory=FieldConf)
    obstacle: ObstacleDefaultsConf = dc_field(default_factory=ObstacleDefaultsConf)
    mpc: MPCConf = dc_field(default_factory=MPCConf)
    sim: SimConf = dc_field(default_factory=SimConf)
    baseline: BaselineConf = dc_field(default_factory=BaselineConf)
    metrics: MetricsConf = dc_field(default_factory=MetricsConf)
    experiment: ExperimentConf = dc_field(default_factory=ExperimentConf)
    output: OutputConf = dc_field(default_factory=OutputConf)


# ----------------------------------------------------------------------------------------
# build: config -> run specifications
# ----------------------------------------------------------------------------------------
@dataclass
class RunSpec:
    """One closed-loop run: ids, the scenario its controller sees, the controller factory and the
    settings; ``metric_args`` = keyword arguments of ``metrics.run_metrics`` (constraint bounds
    and the settle tolerance)."""

    run_id: str
    case: str
    method: str
    reading: str
    scenario: Scenario
    make_controller: Callable[[], Any]
    settings: SimSettings
    metric_args: dict
    label: str


def _scoped(path: str, fn: Callable, *args, **kwargs):
    """Call ``fn`` and re-raise a ConfigError with its key prefixed by the config path."""
    try:
        return fn(*args, **kwargs)
    except ConfigError as exc:
        key = f"{path}.{exc.key}" if exc.key else path
        raise ConfigError(key, exc.value, exc.rule) from None
    except TypeError as exc:  # a wrong argument type reaching a dataclass
        raise ConfigError(path, None, str(exc)) from None


def _section(cfg: Mapping, key: str) -> Mapping:
    val = cfg.get(key, {})
    if not isinstance(val, Mapping):
        raise ConfigError(key, val, "must be a mapping")
    return val


def _strict_keys(path: str, given: Mapping, allowed: type) -> None:
    names = set(allowed.__dataclass_fields__)
    for k in given:
        if k not in names:
            raise ConfigError(f"{path}.{k}", given[k], f"unknown key (allowed: {', '.join(sorted(names))})")


def library_params(cfg: Mapping) -> dict:
    """The validated library parameter objects of a config (no scenario): field, speed,
    proposed, mpc, baseline, sim. Raises ConfigError naming the key."""
    sections = {"vehicle": VehicleConf, "speed": SpeedConf, "heading": HeadingConf, "field": FieldConf,
                "obstacle": ObstacleDefaultsConf, "mpc": MPCConf, "sim": SimConf, "baseline": BaselineConf,
                "metrics": MetricsConf}
    for name, schema in sections.items():
        _strict_keys(name, _section(cfg, name), schema)
    f, s, h, m, sim, bl = (_section(cfg, k) for k in ("field", "speed", "heading", "mpc", "sim", "baseline"))
    for key, val in (("heading.clip_turn", h.get("clip_turn", False)), ("mpc.constrained", m.get("constrained", True))):
        if not isinstance(val, bool):
            raise ConfigError(key, val, "must be true or false")
    out = {
        "field": _scoped("field", FieldParams, **f),
        "speed": _scoped("speed", SpeedParams, **s),
        "proposed": _scoped("heading", ProposedParams, **h),
        "mpc": _scoped("mpc", MPCParams, **m),
        "sim": _scoped("sim", SimSettings, **sim),
    }
    bl = dict(bl)
    source = bl.pop("circle_source", "rectangle")
    form = bl.pop("circle_form", "scaled")
    if source not in ("rectangle", "ellipse"):
        raise ConfigError("baseline.circle_source", source, "must be one of rectangle, ellipse")
    if form not in ("scaled", "classic"):
        raise ConfigError("baseline.circle_form", form, "must be one of scaled, classic")
    out["baseline"] = _scoped("baseline", BaselineParams, **bl)
    out["settle_tol"] = _scoped("metrics", require_positive, "settle_tol",
                                _section(cfg, "metrics").get("settle_tol", 0.05))
    out["circle_source"], out["circle_form"] = source, form
    return out


def _obstacles(path: str, items, defaults: Mapping) -> list[Ellipse]:
    obs = []
    for i, o in enumerate(items):
        p = f"{path}[{i}]"
        _strict_keys(p, o, ObstacleConf)
        K = o.get("K_o") if o.get("K_o") is not None else defaults.get("K_o", 80.0)
        sig = o.get("sigma") if o.get("sigma") is not None else defaults.get("sigma", 0.25)
        R = o.get("R_o") if o.get("R_o") is not None else defaults.get("R_o", 1.0)
        obs.append(_scoped(p, Ellipse, tuple(o.get("center", ())), o.get("a"), o.get("b"),
                           R=R, K=K, sigma=sig))
    return obs


def build(cfg: Mapping) -> tuple[list[RunSpec], dict]:
    """Turn a composed config (a plain mapping, e.g. ``OmegaConf.to_container(cfg)``) into the
    list of runs of its experiment and a dict of warnings/notes.

    Runs are cases x methods x readings, in that order; ``experiment.readings`` null means the
    single reading ``field.reading``. The baseline's obstacles are the
    equivalent circles of each case's ellipses (``baseline.circle_source``/``circle_form``).
    Raises :class:`ConfigError` on any invalid value, naming its key path."""
    lib = library_params(cfg)
    exp = _section(cfg, "experiment")
    _strict_keys("experiment", exp, ExperimentConf)
    veh = _section(cfg, "vehicle")
    psi0 = veh.get("psi0", 0.0)
    defaults = _section(cfg, "obstacle")
    methods = list(exp.get("methods", ["proposed"]))
    readings = exp.get("readings")
    readings = [lib["field"].reading] if readings is None else list(readings)
    for i, m in enumerate(methods):
        if m not in METHODS:
            raise ConfigError(f"experiment.methods[{i}]", m, f"must be one of {', '.join(METHODS)}")
    for i, r in enumerate(readings):
        if r not in READINGS:
            raise ConfigError(f"experiment.readings[{i}]", r, f"must be one of {', '.join(READINGS)}")
    notes: dict = {"overlaps": {}}
    runs: list[RunSpec] = []
    cases = list(exp.get("cases", []))
    names = [c.get("name", f"case{i}") for i, c in enumerate(cases)]
    if len(set(names)) != len(names):
        raise ConfigError("experiment.cases", names, "case names must be unique")
    for ci, case in enumerate(cases):
        path = f"experiment.cases[{ci}]"
        _strict_keys(path, case, CaseConf)
        cname = str(case.get("name", f"case{ci}"))
        ellipses = _obstacles(f"{path}.obstacles", case.get("obstacles", []), defaults)
        pairs = overlapping_pairs(ellipses)
        if pairs:
            notes["overlaps"][cname] = pairs
        rects = tuple(rectangle_of(e) for e in ellipses)
        start = (*_scoped(path, require_point, "start", case.get("start")), psi0)
        target = _scoped(path, require_point, "target", case.get("target"))
        for method in methods:
            if method == "baseline":
                obs = [_scoped("baseline", circle_for, e, lib["circle_source"], lib["circle_form"]) for e in ellipses]
            else:
                obs = ellipses
            scen = _scoped(path, Scenario, start, target, tuple(obs), rects, cname)
            for reading in readings:
                fparams = FieldParams(lib["field"].r_o, reading)
                runs.append(_make_run(cname, method, reading, scen, fparams, lib))
    return runs, notes


def _make_run(case: str, method: str, reading: str, scen: Scenario, fparams: FieldParams, lib: dict) -> RunSpec:
    mp: MPCParams = lib["mpc"]
    if method == "proposed_unconstrained":
        mp = MPCParams(**{**mp.__dict__, "constrained": False})
    speed, sim = lib["speed"], lib["sim"]
    if method == "baseline":
        bp = lib["baseline"]

        def make():
            return BaselineController(scen.target, scen.obstacles, fparams, speed, bp)
        label = f"[11] circle BLF + {bp.law} heading"
    else:
        pp = lib["proposed"]

        def make(mp=mp):
            return ProposedController(scen.target, scen.obstacles, fparams, speed, pp, mp, HeadingMPC(mp))
        label = "proposed, MPC " + ("with constraints" if mp.constrained else "without constraints")
    run_id = f"{case}__{method}__{reading}"
    margs = {"eps_max": mp.eps_max, "omega_max": mp.omega_max, "settle_tol": lib["settle_tol"]}
    return RunSpec(run_id, case, method, reading, scen, make, sim, margs, f"{label} (Eq. 11 {reading})")
