"""Configuration: the structured schema that Hydra validates (types, unknown keys) and
:func:`build`, the one place where a composed config becomes library objects and where every
value is checked (a :class:`ConfigError` names the key path, the value and the rule).

Data flows one way: config -> :class:`RunSpec` (scenario + controller + settings) ->
``simulate`` -> trajectory -> metrics and figures.
"""

from __future__ import annotations

import dataclasses
import os
import typing
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any, Callable, List, Mapping, Optional, Sequence

from omegaconf import MISSING

from .controllers import (BaselineController, BaselineParams, ProposedController, ProposedParams,
                          SpeedParams)
from .escape import EscapeParams, check_escape
from .errors import CompositionError, ConfigError, require_point, require_positive
from .field import READINGS, FieldParams
from .mpc import HeadingMPC, MPCParams
from .obstacles import Ellipse, circle_for, overlapping_pairs, rectangle_of
from .simulate import Scenario, SimSettings

METHODS = ("proposed", "proposed_unconstrained", "baseline")


# ----------------------------------------------------------------------------------------
# Schema (OmegaConf structured config): key names and types only. Every value comes from
# conf/config.yaml (Table 1) and conf/exp/*.yaml; a key absent there is an error. The sections
# that configure a library dataclass mirror its fields, so the two cannot drift apart.
# ----------------------------------------------------------------------------------------
def _mirror(cls: type, name: str, extra: tuple = ()) -> type:
    """A schema dataclass with ``cls``'s field names and types and no defaults (MISSING)."""
    hints = typing.get_type_hints(cls)
    fields = [(f.name, hints[f.name], dc_field(default=MISSING)) for f in dataclasses.fields(cls)]
    return dataclasses.make_dataclass(name, fields + [(n, t, dc_field(default=MISSING)) for n, t in extra])


SpeedConf = _mirror(SpeedParams, "SpeedConf")
HeadingConf = _mirror(ProposedParams, "HeadingConf")
FieldConf = _mirror(FieldParams, "FieldConf")
MPCConf = _mirror(MPCParams, "MPCConf")
SimConf = _mirror(SimSettings, "SimConf")
EscapeConf = _mirror(EscapeParams, "EscapeConf")  # issue 13
BaselineConf = _mirror(BaselineParams, "BaselineConf", (("circle_source", str), ("circle_form", str)))


@dataclass
class VehicleConf:
    psi0: float = MISSING


@dataclass
class ObstacleDefaultsConf:
    K_o: float = MISSING
    sigma: float = MISSING
    R_o: float = MISSING


@dataclass
class MetricsConf:
    settle_tol: float = MISSING


@dataclass
class ObstacleConf:
    center: List[float] = MISSING
    a: float = MISSING
    b: float = MISSING
    K_o: Optional[float] = None   # None: the obstacle section's value
    sigma: Optional[float] = None
    R_o: Optional[float] = None


@dataclass
class CaseConf:
    name: str = MISSING
    start: List[float] = MISSING
    target: List[float] = MISSING
    obstacles: List[ObstacleConf] = dc_field(default_factory=list)


@dataclass
class ExperimentConf:
    name: str = MISSING
    title: str = MISSING
    methods: List[str] = MISSING
    readings: Optional[List[str]] = None   # None: the one reading field.reading
    escapes: Optional[List[str]] = None    # issue 13: remedies to run as arms; None: just field.escape
    escape_seeds: Optional[List[int]] = None  # issue 13: seeds of the random_walk arm; None: escape.seed
    cases: List[CaseConf] = dc_field(default_factory=list)
    figures: List[str] = dc_field(default_factory=list)


@dataclass
class OutputConf:
    results_dir: str = MISSING
    figures_dir: str = MISSING
    write_figures: bool = MISSING
    write_trajectories: bool = MISSING
    progress: bool = MISSING


@dataclass
class Config:
    vehicle: VehicleConf = dc_field(default_factory=VehicleConf)
    speed: Any = dc_field(default_factory=SpeedConf)
    heading: Any = dc_field(default_factory=HeadingConf)
    field: Any = dc_field(default_factory=FieldConf)
    obstacle: ObstacleDefaultsConf = dc_field(default_factory=ObstacleDefaultsConf)
    mpc: Any = dc_field(default_factory=MPCConf)
    sim: Any = dc_field(default_factory=SimConf)
    baseline: Any = dc_field(default_factory=BaselineConf)
    metrics: MetricsConf = dc_field(default_factory=MetricsConf)
    escape: Any = dc_field(default_factory=EscapeConf)  # issue 13
    experiment: ExperimentConf = dc_field(default_factory=ExperimentConf)
    output: OutputConf = dc_field(default_factory=OutputConf)


# ----------------------------------------------------------------------------------------
# compose: conf/ -> a plain, validated mapping
# ----------------------------------------------------------------------------------------
def conf_dir() -> Path:
    """The Hydra config directory: $BLFMPC_CONF, else the repository's conf/."""
    return Path(os.environ.get("BLFMPC_CONF", Path(__file__).resolve().parents[2] / "conf"))


def available_experiments() -> list[str]:
    return sorted(p.stem for p in (conf_dir() / "exp").glob("*.yaml"))


def _first_line(exc: BaseException) -> str:
    """One line for a Hydra/OmegaConf error: the first message in the cause chain that names a
    ``full_key`` (as ``key: message``), else the outermost message's first line."""
    e: BaseException | None = exc
    while e is not None:
        text = str(e)
        if "full_key:" in text:
            key = text.split("full_key:", 1)[1].split()[0]
            return f"{key}: {text.strip().splitlines()[0]}"
        e = e.__cause__ or e.__context__
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def compose(overrides: Sequence[str] = ()) -> dict:
    """Compose ``conf/config.yaml`` (Table 1) with Hydra overrides such as ``+exp=table5`` or
    ``mpc.p=20``, validated against :class:`Config`; raises :class:`CompositionError` with one
    line (unknown experiment, unknown key, wrong type, missing value)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    for ov in overrides:
        key, _, value = ov.lstrip("+~").partition("=")
        if key == "exp" and value not in available_experiments():
            raise CompositionError(f"exp = {value!r}: unknown experiment (available: {', '.join(available_experiments())})")
    ConfigStore.instance().store(name="base_schema", node=Config)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    except Exception as exc:  # Hydra and OmegaConf raise many types; all are config errors here
        raise CompositionError(_first_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()


def paper_params(overrides: Sequence[str] = ()) -> dict:
    """The library parameter objects of conf/config.yaml (Table 1), with optional overrides:
    ``field``, ``speed``, ``proposed``, ``mpc``, ``sim``, ``baseline`` (dataclasses), the
    ``obstacle`` defaults (dict K_o, sigma, R_o), ``settle_tol`` and the baseline's circle
    construction (``circle_source``, ``circle_form``)."""
    cfg = compose(overrides)
    lib = library_params(cfg)
    lib["obstacle"] = dict(cfg["obstacle"])
    return lib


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
    proposed, mpc, baseline, sim, settle_tol and the baseline's circle construction.
    Raises ConfigError naming the key."""
    sections = {"vehicle": VehicleConf, "speed": SpeedConf, "heading": HeadingConf, "field": FieldConf,
                "obstacle": ObstacleDefaultsConf, "mpc": MPCConf, "sim": SimConf, "baseline": BaselineConf,
                "metrics": MetricsConf, "escape": EscapeConf}
    for name, schema in sections.items():
        _strict_keys(name, _section(cfg, name), schema)
    f, s, h, m, sim, bl = (_section(cfg, k) for k in ("field", "speed", "heading", "mpc", "sim", "baseline"))
    for key, val in (("heading.clip_turn", h.get("clip_turn")), ("mpc.constrained", m.get("constrained")),
                     ("sim.stop_at_goal", sim.get("stop_at_goal"))):
        if not isinstance(val, bool):
            raise ConfigError(key, val, "must be true or false")
    out = {
        "field": _scoped("field", FieldParams, **f),
        "speed": _scoped("speed", SpeedParams, **s),
        "proposed": _scoped("heading", ProposedParams, **h),
        "mpc": _scoped("mpc", MPCParams, **m),
        "sim": _scoped("sim", SimSettings, **sim),
        "escape": _scoped("escape", EscapeParams, **_section(cfg, "escape")),  # issue 13
    }
    if out["field"].escape != "none" and out["escape"].dwell >= out["sim"].stall_dwell:  # issue 13
        raise ConfigError("escape.dwell", out["escape"].dwell,
                          f"must be < sim.stall_dwell = {out['sim'].stall_dwell} so the remedy fires before the stall stop")
    bl = dict(bl)
    source, form = bl.pop("circle_source", None), bl.pop("circle_form", None)
    if source not in ("rectangle", "ellipse"):
        raise ConfigError("baseline.circle_source", source, "must be one of rectangle, ellipse")
    if form not in ("scaled", "classic"):
        raise ConfigError("baseline.circle_form", form, "must be one of scaled, classic")
    out["baseline"] = _scoped("baseline", BaselineParams, **bl)
    out["settle_tol"] = _scoped("metrics", require_positive, "settle_tol", _section(cfg, "metrics").get("settle_tol"))
    out["circle_source"], out["circle_form"] = source, form
    return out


def _obstacles(path: str, items, defaults: Mapping) -> list[Ellipse]:
    obs = []
    for i, o in enumerate(items):
        p = f"{path}[{i}]"
        _strict_keys(p, o, ObstacleConf)
        own = {k: o.get(k) for k in ("K_o", "sigma", "R_o")}
        K, sig, R = (own[k] if own[k] is not None else defaults.get(k) for k in ("K_o", "sigma", "R_o"))
        obs.append(_scoped(p, Ellipse, tuple(o.get("center") or ()), o.get("a"), o.get("b"),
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
    psi0 = _section(cfg, "vehicle").get("psi0")
    defaults = _section(cfg, "obstacle")
    methods = list(exp.get("methods") or [])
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
    cases = list(exp.get("cases") or [])
    names = [c.get("name") for c in cases]
    if len(set(names)) != len(names):
        raise ConfigError("experiment.cases", names, "case names must be unique")
    for ci, case in enumerate(cases):
        path = f"experiment.cases[{ci}]"
        _strict_keys(path, case, CaseConf)
        cname = str(case.get("name"))
        ellipses = _obstacles(f"{path}.obstacles", case.get("obstacles") or [], defaults)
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
                for esc, eparams, tag in _escape_arms(exp, lib):
                    fparams = dataclasses.replace(lib["field"], reading=reading, escape=esc)
                    runs.append(_make_run(cname, method, reading, scen, fparams, {**lib, "escape": eparams}, tag))
    return runs, notes


def _escape_arms(exp: Mapping, lib: dict) -> list:
    """issue 13: (field.escape, EscapeParams, run-id suffix) for each remedy arm of the experiment;
    one arm with no suffix (field.escape as configured) when ``experiment.escapes`` is null."""
    escapes = exp.get("escapes")
    if escapes is None:
        return [(lib["field"].escape, lib["escape"], "")]
    seeds = exp.get("escape_seeds")
    arms = []
    for i, esc in enumerate(escapes):
        _scoped(f"experiment.escapes[{i}]", check_escape, esc)
        if esc == "random_walk" and seeds is not None:
            for seed in seeds:
                arms.append((esc, _scoped("experiment.escape_seeds", dataclasses.replace, lib["escape"], seed=seed),
                             f"__{esc}_s{seed}"))
        else:
            arms.append((esc, lib["escape"], f"__{esc}"))
    return arms


def _make_run(case: str, method: str, reading: str, scen: Scenario, fparams: FieldParams, lib: dict,
              tag: str = "") -> RunSpec:
    mp: MPCParams = lib["mpc"]
    if method == "proposed_unconstrained":
        mp = MPCParams(**{**mp.__dict__, "constrained": False})
    speed, sim = lib["speed"], lib["sim"]
    if method == "baseline":
        bp = lib["baseline"]

        def make():
            return BaselineController(scen.target, scen.obstacles, fparams, speed, bp, escape=lib["escape"])
        label = f"[11] circle BLF + {bp.law} heading"
    else:
        pp = lib["proposed"]

        def make(mp=mp):
            return ProposedController(scen.target, scen.obstacles, fparams, speed, pp, mp, HeadingMPC(mp),
                                      escape=lib["escape"])
        label = "proposed, MPC " + ("with constraints" if mp.constrained else "without constraints")
    run_id = f"{case}__{method}__{reading}{tag}"
    margs = {"eps_max": mp.eps_max, "omega_max": mp.omega_max, "settle_tol": lib["settle_tol"], "field": fparams}
    if fparams.escape != "none" or tag:  # issue 13
        label += f", escape {tag.lstrip('_') or fparams.escape}"
    return RunSpec(run_id, case, method, reading, scen, make, sim, margs, f"{label} (Eq. 11 {reading})")
