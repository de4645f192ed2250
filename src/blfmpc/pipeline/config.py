"""Configuration: the structured schema that Hydra validates (types, unknown keys) and
`build`, the one place where a composed config becomes library objects and where every
value is checked (a `ConfigError` names the key path, the value and the rule).

Data flows one way: config -> `RunSpec` (world + each method's obstacle models +
controller + plant + settings) -> ``simulate`` -> trajectory -> metrics and figures.

Obstacles in a case: ``{center, a, b}`` is a *paper ellipse* (Tables 2-7): its physical shape
is the rectangle it stands for (Section 3.1 inverse), the proposed method's model is the ellipse
itself, the baseline's the circle of ``baseline.circle_source`` / ``circle_form``.
``{type: polygon, vertices}``, ``{type: rectangle, center, half_width, half_height, angle_deg}``
and ``{type: circle, center, radius}`` are physical shapes; each method's model comes from the
construction it names (``proposed.construction``, ``baseline.construction``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import typing
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any, Callable, List, Mapping, Optional, Sequence

import numpy as np
from omegaconf import MISSING

from blfmpc.guidance.controllers import CONTROLLERS, SHARED_SECTIONS, BaselineParams, ProposedParams, SpeedParams
from blfmpc.guidance.escape import EscapeParams, check_escape
from blfmpc.errors import (ANGLE_LIMIT, CompositionError, ConfigError, require_angle, require_bool, require_point,
                     require_positive)
from blfmpc.guidance.field import READINGS, FieldParams
from blfmpc.guidance.mpc import MPCParams
import blfmpc.guidance.cbf  # noqa: F401  (registers the peer method cbf_qp, issue 20)
import blfmpc.guidance.modulation  # noqa: F401  (registers the peer method modulation, issue 20)
from blfmpc.geometry.obstacles import (CONSTRUCTIONS, Ellipse, ObstacleSet, build_model, check_outside, circle_for,
                        min_circle_construction, overlapping_pairs, rectangle_of)
from blfmpc.plants import PLANTS
from blfmpc.registry import defaults_of, load_plugins
from blfmpc.sim.simulate import SimSettings
from blfmpc.geometry.world import GAIN_NAMES, Circle, ConvexPolygon, World, gain_key, rectangle, resolve_gains

# experiment method -> (registered controller, its config section's overrides, whose construction)
METHODS = {"proposed": ("proposed", {}, "proposed"),
           "proposed_unconstrained": ("proposed", {"constrained": False}, "proposed"),
           "baseline": ("baseline", {}, "baseline")}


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
BaselineConf = _mirror(BaselineParams, "BaselineConf", (("circle_source", str), ("circle_form", str),
                                                        ("construction", str)))


@dataclass
class ProposedConf:
    construction: str = MISSING   # paper | mvee | min_circle: the proposed method's obstacle model


EscapeConf = _mirror(EscapeParams, "EscapeConf")  # issue 13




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
    type: Optional[str] = None    # None: a paper ellipse {center, a, b}; polygon | rectangle | circle
    center: Optional[List[float]] = None
    a: Optional[float] = None
    b: Optional[float] = None
    vertices: Optional[List[Any]] = None   # judged by the obstacle parser (OmegaConf's merge of an override refuses
    # an int in a List[List[float]]: 'Value 3 (int) is incompatible with type hint float', issue 23)
    half_width: Optional[float] = None
    half_height: Optional[float] = None
    angle_deg: Optional[float] = None
    radius: Optional[float] = None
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
    grid: Any = None   # a grid experiment (conf/exp/marine.yaml), expanded by experiments/marine.py; build() ignores it


@dataclass
class OutputConf:
    results_dir: str = MISSING
    figures_dir: str = MISSING
    write_figures: bool = MISSING
    write_trajectories: bool = MISSING
    progress: bool = MISSING
    max_rows: int = MISSING
    stability_draws: int = 0   # issue 18: perturbed reruns per run (experiments.run.execute)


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
    proposed: ProposedConf = dc_field(default_factory=ProposedConf)
    plant: Any = dc_field(default_factory=dict)   # config group conf/plant/: name + the plant's own keys
    metrics: MetricsConf = dc_field(default_factory=MetricsConf)
    escape: Any = dc_field(default_factory=EscapeConf)  # issue 13
    experiment: ExperimentConf = dc_field(default_factory=ExperimentConf)
    output: OutputConf = dc_field(default_factory=OutputConf)
    modulation: Any = None   # issue 20: peer method, validated by its registry entry (ModulationParams)
    cbf_qp: Any = None       # issue 20: peer method, validated by its registry entry (CBFParams)
    marine: Any = None   # issue 12: checked by plants.marine.marine_params in every run (read only by plant=marine)


BUILTIN_SECTIONS = frozenset(Config.__dataclass_fields__)
"""The sections conf/config.yaml holds; a registered controller or plant whose ``section`` is
none of them (a plugin's) gets one in `config_schema`, filled with its dataclass defaults."""


def _plugin_sections() -> dict:
    """section -> (registry entry) of every registered controller and plant whose section is
    not in conf/config.yaml."""
    load_plugins()
    out: dict = {}
    for entry in [*CONTROLLERS.entries(), *PLANTS.entries()]:
        if entry.section and entry.section not in BUILTIN_SECTIONS:
            out.setdefault(entry.section, entry)
    return out


def _section_schema(entry) -> tuple[Any, Callable[[], Any]]:
    """(type, default factory) of a plugin's section: a structured mirror of its parameter
    dataclass with the dataclass's defaults (so OmegaConf checks the types and
    ``<section>.<key>=value`` needs no '+'), else a plain mapping of the defaults."""
    from omegaconf import OmegaConf

    cls = entry.params_cls
    if cls is None or not dataclasses.is_dataclass(cls):
        return Any, dict
    defaults = defaults_of(cls)
    try:
        hints = typing.get_type_hints(cls)
        fields = [(f.name, hints[f.name], dc_field(default=defaults.get(f.name, MISSING)))
                  for f in dataclasses.fields(cls)]
        mirror = dataclasses.make_dataclass(f"{cls.__name__}Conf", fields)
        OmegaConf.structured(mirror)
        return mirror, mirror
    except Exception:  # noqa: BLE001 -- a type OmegaConf cannot hold: the section is a plain mapping
        return Any, lambda: dict(defaults)


def config_schema() -> type:
    """The Hydra schema: `Config` plus one section per registered plugin controller or
    plant (loaded from the entry points), so ``python -m experiments.run go_to_goal.gain=2``
    works for a package that only registered ``go_to_goal``."""
    extra = _plugin_sections()
    if not extra:
        return Config
    fields = []
    for sec, entry in extra.items():
        typ, factory = _section_schema(entry)
        fields.append((sec, typ, dc_field(default_factory=factory)))
    return dataclasses.make_dataclass("Config", fields, bases=(Config,))


# ----------------------------------------------------------------------------------------
# compose: conf/ -> a plain, validated mapping
# ----------------------------------------------------------------------------------------
def conf_dir() -> Path:
    """The Hydra config directory: $BLFMPC_CONF, else the repository's conf/, else the copy a
    wheel ships as package data (blfmpc/conf)."""
    if "BLFMPC_CONF" in os.environ:
        return Path(os.environ["BLFMPC_CONF"])
    package = Path(__file__).resolve().parents[1]   # src/blfmpc (or site-packages/blfmpc)
    repo = package.parents[1] / "conf"
    return repo if (repo / "config.yaml").exists() else package / "conf"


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
    ``mpc.p=20``, validated against `Config`; raises `CompositionError` with one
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
    ConfigStore.instance().store(name="base_schema", node=config_schema())
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    except Exception as exc:  # Hydra and OmegaConf raise many types; all are config errors here
        _refuse_broken_section(overrides)
        raise CompositionError(_first_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()


def _refuse_broken_section(overrides: Sequence[str]) -> None:
    """An override of a section named after a plugin that did not load (``go_to_goal.gain=2``
    when go_to_goal's import failed): raise that plugin's PluginError, not 'unknown key'."""
    for ov in overrides:
        head = ov.lstrip("+~").partition("=")[0].split(".")[0]
        for reg in (CONTROLLERS, PLANTS):
            if head in reg.broken:
                raise reg.broken[head]


# Groups of keys added after the committed results were recorded, each under its section's
# path: while every key of a group holds its off value the group is left out of a config's
# recorded view (a table's params.json, the benchmark's results id), so that adding it changed
# no recorded output; when any of them is set, the whole group appears.
UNRECORDED_WHEN_OFF = ((("field",), {"goal_factor": 0.0, "goal_scale": None}),   # the goal factor
                       (("escape",), {"trap_radius": None}),   # the escape trigger's trap test
                       (("speed",), {"turn_limit": None}),     # the turn-feasible speed
                       (("escape",), {"progress_window": None}),   # the escape trigger's progress test
                       (("marine", "robust"), {"reverse_hold": False}),   # a later part of marine.robust
                       (("escape",), {"plan_margin": None, "plan_lookahead": None}),   # the roadmap remedy
                       (("baseline",), {"omega_limit": None}))   # [11] read as a saturation controller
# Subsections left out as a whole while their switches are off (their other values, e.g. the
# observer's gains, are then unread): the robust variant's observer and dead-zone inverse.
UNRECORDED_SUBSECTIONS_WHEN_OFF = (("marine", "robust", ("observer", "deadzone_inverse")),)


def _is_off(value, off) -> bool:
    """``value`` is the off value ``off``: the same bool for a switch; otherwise equal and not a
    bool (0.0 == False, but a switch set to false is not a gain of 0)."""
    return value is off if isinstance(off, bool) else (type(value) is not bool and value == off)


def _without_off_group(d: Mapping, path: Sequence[str], offs: Mapping) -> Mapping:
    """``d`` (not changed) without the keys ``offs`` of its section at ``path`` while all are off;
    the sections along the path are copied, the rest shared."""
    sec = d.get(path[0]) if isinstance(d, Mapping) else None
    if not isinstance(sec, Mapping):
        return d
    if len(path) > 1:
        inner = _without_off_group(sec, path[1:], offs)
        return d if inner is sec else {**d, path[0]: inner}
    if all(k in sec and _is_off(sec[k], v) for k, v in offs.items()):
        return {**d, path[0]: {k: v for k, v in sec.items() if k not in offs}}
    return d


def recorded_view(cfg: Mapping, drop: Sequence[str] = ()) -> dict:
    """``cfg`` without the top-level sections ``drop`` and without the groups of
    `UNRECORDED_WHEN_OFF` and `UNRECORDED_SUBSECTIONS_WHEN_OFF` that are off (``cfg`` itself is
    not changed)."""
    out = {k: v for k, v in cfg.items() if k not in drop}
    for path, offs in UNRECORDED_WHEN_OFF:
        out = _without_off_group(out, path, offs)
    for section, sub, switches in UNRECORDED_SUBSECTIONS_WHEN_OFF:
        sec = out.get(section)
        grp = sec.get(sub) if isinstance(sec, Mapping) else None
        if isinstance(grp, Mapping) and all(grp.get(k) is False for k in switches):
            out = {**out, section: {k: v for k, v in sec.items() if k != sub}}
    return out


@functools.lru_cache(maxsize=4)
def _conf_defaults(conf: str) -> dict:
    """section -> its keys' values in ``<conf>/config.yaml`` for the sections of `SHARED_SECTIONS`."""
    from omegaconf import OmegaConf

    raw = OmegaConf.to_container(OmegaConf.load(Path(conf) / "config.yaml"))
    return {s: dict(raw.get(s) or {}) for s in SHARED_SECTIONS}


def refuse_unread(controller: str, cfg: Mapping) -> None:
    """Refuse a setting of `SHARED_SECTIONS` that ``controller`` does not read (its registry
    entry's ``reads``) when it differs from conf/config.yaml's: such a run would be the plain
    run under another name (``field.escape=vortex`` for modulation, ``speed.turn_limit`` for
    cbf_qp). ConfigError naming the key, its value and the controllers that read it."""
    reads = CONTROLLERS.entry(controller).extra.get("reads", ())
    defaults = _conf_defaults(str(conf_dir()))
    for section in SHARED_SECTIONS:
        if section in reads:
            continue
        for key, value in _section(cfg, section).items():
            default = defaults[section].get(key)
            if f"{section}.{key}" in reads or _is_off(value, default):
                continue
            readers = sorted(e.name for e in CONTROLLERS.entries()
                             if section in e.extra.get("reads", ()) or f"{section}.{key}" in e.extra.get("reads", ()))
            raise ConfigError(f"{section}.{key}", value,
                              f"is read only by {', '.join(readers) or 'no controller'}; controller {controller} "
                              f"ignores it (leave it at {'null' if default is None else repr(default)} for {controller})")


def paper_params(overrides: Sequence[str] = ()) -> dict:
    """The library parameter objects of conf/config.yaml (Table 1), with optional overrides:
    ``field``, ``speed``, ``proposed``, ``mpc``, ``sim``, ``baseline`` (dataclasses), the
    ``obstacle`` defaults (dict K_o, sigma, R_o), ``settle_tol`` and the baseline's circle
    construction (``circle_source``, ``circle_form``). ``overrides``: a list of ``key=value``
    strings (one string alone is refused: it would be read as its characters)."""
    if isinstance(overrides, (str, bytes)) or not all(isinstance(o, str) for o in overrides):
        raise ConfigError("overrides", overrides, 'must be a list of "key=value" strings, e.g. ["mpc.p=20"]')
    cfg = compose(overrides)
    lib = library_params(cfg)
    lib["obstacle"] = dict(cfg["obstacle"])
    return lib


# ----------------------------------------------------------------------------------------
# build: config -> run specifications
# ----------------------------------------------------------------------------------------
@dataclass
class RunSpec:
    """One closed-loop run: ids, the physical world, the obstacle models its controller steers
    with, the controller and plant factories and the settings; ``metric_args`` = keyword
    arguments of ``metrics.run_metrics`` (constraint bounds and the settle tolerance);
    ``construction``: the name of the models' construction (``paper-ellipse``/``paper-circle``
    for a paper ellipse's own model and its baseline circle)."""

    run_id: str
    case: str
    method: str
    reading: str
    world: World
    models: ObstacleSet
    make_controller: Callable[[], Any]
    make_plant: Callable[[], Any]   # () -> (plant, inner loop or None)
    settings: SimSettings
    metric_args: dict
    label: str
    construction: str = ""

    def simulate(self, should_stop=None, controller=None):
        """Run this spec's closed loop (``blfmpc.sim.simulate.simulate``) with a new controller, or
        with ``controller`` (one from ``make_controller``, kept by a caller that reads its state
        afterwards)."""
        from blfmpc.sim.simulate import simulate

        plant, loop = self.make_plant()
        res = simulate(self.world, plant, self.make_controller() if controller is None else controller,
                       self.settings, inner_loop=loop, should_stop=should_stop)
        if res.models is None:   # a controller that does not say: the models this spec gave it
            res.models = self.models
        return res


def _scoped(path: str, fn: Callable, *args, **kwargs):
    """Call ``fn`` and re-raise a ConfigError with its key prefixed by the config path (a key
    that is the path's last part, ``construction`` under ``proposed.construction``, is the path)."""
    try:
        return fn(*args, **kwargs)
    except ConfigError as exc:
        key = f"{path}.{exc.key}" if exc.key and exc.key != path.rsplit(".", 1)[-1] else path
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
                "metrics": MetricsConf, "proposed": ProposedConf, "escape": EscapeConf}
    for name, schema in sections.items():
        _strict_keys(name, _section(cfg, name), schema)
    f, s, h, m, sim, bl = (_section(cfg, k) for k in ("field", "speed", "heading", "mpc", "sim", "baseline"))
    for key, val in (("heading.clip_turn", h.get("clip_turn")), ("mpc.constrained", m.get("constrained")),
                     ("sim.stop_at_goal", sim.get("stop_at_goal"))):
        require_bool(key, val)   # ProposedParams does not check clip_turn itself (controllers.py)
    out = {
        "field": _scoped("field", FieldParams, **f),
        "speed": _scoped("speed", SpeedParams, **s),
        "proposed": _scoped("heading", ProposedParams, **h),
        "mpc": _scoped("mpc", MPCParams, **m),
        "sim": _scoped("sim", SimSettings, **sim),
        "escape": _scoped("escape", EscapeParams, **_section(cfg, "escape")),  # issue 13
    }
    st = out["sim"]
    if st.stall_dwell < st.dt:   # accepted by SimSettings, but the stall test could never wait that long
        raise ConfigError("sim.stall_dwell", st.stall_dwell, f"must be >= sim.dt = {st.dt} (a dwell shorter "
                                                             "than one step cannot be measured)")
    out["escape"].check_remedy(out["field"].escape)   # issue 21: keys one remedy reads, refused elsewhere, not ignored
    if out["field"].escape != "none" and out["escape"].dwell >= out["sim"].stall_dwell:  # issue 13
        raise ConfigError("escape.dwell", out["escape"].dwell,
                          f"must be < sim.stall_dwell = {out['sim'].stall_dwell} so the remedy fires before the stall stop")
    bl = dict(bl)
    source, form = bl.pop("circle_source", None), bl.pop("circle_form", None)
    constructions = {"baseline": bl.pop("construction", None),
                     "proposed": _section(cfg, "proposed").get("construction")}
    for who, c in constructions.items():
        if c not in CONSTRUCTIONS:
            raise ConfigError(f"{who}.construction", c, f"must be one of {', '.join(CONSTRUCTIONS)}")
    plant_section = dict(_section(cfg, "plant"))
    plant = plant_section.get("name")
    if plant not in PLANTS:
        raise ConfigError("plant.name", plant, f"must be one of {', '.join(PLANTS)}")
    pentry = PLANTS.entry(plant)
    for k in plant_section:
        if k != "name":
            raise ConfigError(f"plant.{k}", plant_section[k],
                              "unknown key (the plant group sets only name; a plant's parameters live in its own "
                              f"section{' ' + pentry.section if pentry.section else ''})")
    if source not in ("rectangle", "ellipse"):
        raise ConfigError("baseline.circle_source", source, "must be one of rectangle, ellipse")
    if form not in ("scaled", "classic"):
        raise ConfigError("baseline.circle_form", form, "must be one of scaled, classic")
    out["baseline"] = _scoped("baseline", BaselineParams, **bl)
    out["settle_tol"] = _scoped("metrics", require_positive, "settle_tol", _section(cfg, "metrics").get("settle_tol"))
    out["circle_source"], out["circle_form"] = source, form
    out["construction"] = constructions
    out["plant"] = plant
    out["plant_params"] = pentry.params(_section(cfg, pentry.section)) if pentry.section else None
    for other in PLANTS.entries():   # issue 23: another plant's section is checked too (marine.robust.observer=maybe
        # in a unicycle table was accepted); its parameters are not used, so no number moves
        if other.section and other.section != pentry.section and cfg.get(other.section) is not None:
            other.params(_section(cfg, other.section))
    out["controllers"] = _controller_params(cfg, out)
    return out


def _controller_params(cfg: Mapping, lib: dict) -> dict:
    """name -> the validated parameters of every registered controller: the paper's two are
    ``lib["proposed"]`` (section heading) and ``lib["baseline"]``; any other is its entry's
    dataclass from its own section (absent keys: the dataclass defaults), None without one."""
    out = {}
    for entry in CONTROLLERS.entries():
        if entry.name in ("proposed", "baseline") and entry.section in ("heading", "baseline"):
            out[entry.name] = lib[entry.name]
        elif entry.params_cls is None and entry.parse is None:
            out[entry.name] = None
        else:
            out[entry.name] = entry.params(_section(cfg, entry.section))
    return out


def plant_factory(lib: dict):
    """``() -> (plant, inner_loop or None)`` for the configured plant (``PLANTS.entry(plant.name)``):
    a class with ``from_config(params)`` gets its validated section (``lib["plant_params"]``,
    None for a plant without one), otherwise it is built without arguments; a plant class with
    ``inner_loop(params)`` provides its inner loop (else the identity)."""
    cls = PLANTS[lib["plant"]]
    params = lib.get("plant_params")

    def make():
        plant = cls.from_config(params) if hasattr(cls, "from_config") else cls()
        loop = cls.inner_loop(params) if hasattr(cls, "inner_loop") else None
        return plant, loop
    return make


def plant_radii(make_plant) -> tuple[float, float]:
    """(safety radius, footprint radius) of the plant, in m, both 0 for a point vehicle (the
    paper): ``safety_radius``, by which the obstacles' shapes are enlarged before the models are
    built (the hull), and ``footprint_radius``, the collision radius."""
    plant, _ = make_plant()
    return (float(getattr(plant, "safety_radius", 0.0) or 0.0), float(getattr(plant, "footprint_radius", 0.0) or 0.0))


def check_footprint(lib: dict, footprint: float, world: World, where: str) -> None:
    """ConfigError naming ``<plant>.footprint_radius`` when the vehicle's footprint at the
    start or the target of ``world`` touches a physical obstacle: the run would be a collision
    at t = 0 (or on arrival). The one rule of the tables (each case) and of the benchmark (each
    scenario of a file; a generated set by its safety margin, `check_footprint_margin`)."""
    if footprint <= 0.0:
        return
    for name, pt in (("start", world.start[:2]), ("target", world.target)):
        if world.collides(pt[0], pt[1], footprint):
            raise ConfigError(f"{lib['plant']}.footprint_radius", footprint,
                              f"the vehicle's footprint at the {name} {tuple(map(float, pt))} of {where} touches an "
                              "obstacle (a collision at t = 0): use a smaller footprint or another scenario")


def check_footprint_margin(lib: dict, footprint: float, safety_margin: float, key: str) -> None:
    """The generated benchmark sets' form of `check_footprint`: their starts and targets are
    only ``safety_margin`` (m) from the physical shapes, so a larger footprint can touch one at
    t = 0."""
    if footprint > safety_margin:
        raise ConfigError(f"{lib['plant']}.footprint_radius", footprint,
                          f"must be at most {key} = {safety_margin:g} m (a generated start or target is only that "
                          "far from the physical shapes: the vehicle could touch one at t = 0)")


def inflated(shape, ell, r: float):
    """(shape, paper ellipse) enlarged by a disc of radius ``r`` (m) for building the models of
    a vehicle with that radius (issue 12). The configuration-space obstacle of a disc vehicle is
    the Minkowski sum shape (+) disc(r): the vehicle's centre stays out of it iff the disc stays
    out of the shape. A circle grows to radius + r (exact); a convex polygon is offset outward
    by r with mitred corners (shapely ``buffer``, join_style mitre), the smallest polygon with
    the same edge directions that contains the Minkowski sum; a paper ellipse's rectangle
    (half-sides A/sqrt 2, B/sqrt 2 of its safety boundary) becomes (A/sqrt 2 + r, B/sqrt 2 + r),
    i.e. safety semi-axes A + sqrt(2) r, B + sqrt(2) r, and the method's model is then built
    from it as in the paper. The alternative, enlarging R_o, scales both axes by one factor:
    it adds more margin along the long axis than along the short one and is dimensionless, so
    no single R_o gives the distance r in every direction."""
    if r <= 0.0:
        return shape, ell
    from shapely.geometry import Polygon

    if isinstance(shape, Circle):
        grown = dataclasses.replace(shape, radius=shape.radius + r)
    else:
        poly = Polygon(shape.vertices).buffer(r, join_style="mitre", mitre_limit=1e6)
        pts = tuple(tuple(map(float, p)) for p in list(poly.exterior.coords)[:-1])
        grown = dataclasses.replace(shape, vertices=pts)
    if ell is None:
        return grown, None
    s = math.sqrt(ell.R)
    return grown, dataclasses.replace(ell, a=ell.a + math.sqrt(2.0) * r / s, b=ell.b + math.sqrt(2.0) * r / s)


GAINS = tuple(key for _, key in GAIN_NAMES)   # config names of the obstacle gains (library: K, sigma, R)


def _obstacle(p: str, o: Mapping, defaults: Mapping):
    """One config obstacle -> (physical shape, the paper ellipse when it is one, else None), by
    the one obstacle parser `blfmpc.geometry.obstacles.parse_obstacle`."""
    from blfmpc.geometry.obstacles import parse_obstacle

    _strict_keys(p, o, ObstacleConf)
    return parse_obstacle(p, o, defaults, kinds=("polygon", "rectangle", "circle", None), default_key="obstacle")


def method_model(shape, ell, who: str, lib: dict, defaults: Mapping):
    """The obstacle model that ``who`` (proposed | baseline) steers with for one obstacle:
    a paper ellipse keeps its own ellipse (proposed, construction paper) and the baseline's
    circle of circle_source/circle_form (construction min_circle), exactly as the paper's
    tables mean them; any other shape (or construction) by `CONSTRUCTIONS`."""
    name = lib["construction"][who]
    if ell is not None and name == "paper":
        return ell, "paper"
    if ell is not None and name == "min_circle":
        return _scoped(who, circle_for, ell, lib["circle_source"], lib["circle_form"]), "min_circle"
    if name == "min_circle":
        g = resolve_gains(shape, defaults)
        return _scoped(f"{who}.construction", min_circle_construction, shape, g["R"], g["K"], g["sigma"],
                       lib["circle_form"]), name
    return _scoped(f"{who}.construction", build_model, shape, name, defaults), name


def build(cfg: Mapping) -> tuple[list[RunSpec], dict]:
    """Turn a composed config (a plain mapping, e.g. ``OmegaConf.to_container(cfg)``) into the
    list of runs of its experiment and a dict of warnings/notes.

    Runs are cases x methods x readings, in that order; ``experiment.readings`` null means the
    single reading ``field.reading``. Each case is a `World` (physical shapes); each
    method's obstacle models come from `method_model`.
    Raises `ConfigError` on any invalid value, naming its key path."""
    lib = library_params(cfg)
    exp = _section(cfg, "experiment")
    _strict_keys("experiment", exp, ExperimentConf)
    psi0 = require_angle("vehicle.psi0", _section(cfg, "vehicle").get("psi0"))
    defaults = _section(cfg, "obstacle")
    methods = list(exp.get("methods") or [])
    readings = exp.get("readings")
    readings = [lib["field"].reading] if readings is None else list(readings)
    for key in ("methods", "readings", "escapes", "escape_seeds"):
        _unique(f"experiment.{key}", exp.get(key))
    for i, m in enumerate(methods):
        if m not in METHODS and m not in CONTROLLERS:
            raise ConfigError(f"experiment.methods[{i}]", m,
                              f"must be one of {', '.join(sorted(set(METHODS) | set(CONTROLLERS)))}")
        refuse_unread(METHODS[m][0] if m in METHODS else m, cfg)
    for i, r in enumerate(readings):
        if r not in READINGS:
            raise ConfigError(f"experiment.readings[{i}]", r, f"must be one of {', '.join(READINGS)}")
        if r != "exact" and lib["field"].goal_factor:   # issue 20: FieldParams refuses it per run
            raise ConfigError(f"experiment.readings[{i}]", r, f"field.goal_factor = {lib['field'].goal_factor:g} "
                                                              "is defined for the exact reading only: set "
                                                              "experiment.readings=[exact]")
    notes: dict = {"overlaps": {}}
    runs: list[RunSpec] = []
    inflate, footprint = plant_radii(plant_factory(lib)) if lib["plant"] != "unicycle" else (0.0, 0.0)
    cases = list(exp.get("cases") or [])
    names = [c.get("name") for c in cases]
    if len(set(names)) != len(names):
        raise ConfigError("experiment.cases", names, "case names must be unique")
    for ci, case in enumerate(cases):
        path = f"experiment.cases[{ci}]"
        _strict_keys(path, case, CaseConf)
        cname = str(case.get("name"))
        items = [_obstacle(f"{path}.obstacles[{i}]", o, defaults) for i, o in enumerate(case.get("obstacles") or [])]
        start = (*_scoped(path, require_point, "start", case.get("start")), psi0)
        target = _scoped(path, require_point, "target", case.get("target"))
        world = _scoped(path, World, start, target, tuple(s for s, _ in items), cname)
        dist = math.hypot(target[0] - start[0], target[1] - start[1])
        if lib["sim"].goal_tol >= dist:
            raise ConfigError("sim.goal_tol", lib["sim"].goal_tol,
                              f"must be < the start-target distance {dist:.6g} m of {path} ({cname}); "
                              "the run would end at t = 0")
        check_footprint(lib, footprint, world, f"{path} ({cname})")
        if inflate > 0.0:   # the models are built around the hull's configuration-space obstacles
            items = [inflated(sh, ell, inflate) for sh, ell in items]
        models_of: dict = {}

        def models_for(who):
            if who not in models_of:
                built = [method_model(sh, ell, who, lib, defaults) for sh, ell in items]
                models_of[who] = ([m for m, _ in built], built[0][1] if built else "")
            return models_of[who]
        pairs = overlapping_pairs(models_for("proposed")[0])   # the proposed models (paper ellipses)
        if pairs:
            notes["overlaps"][cname] = pairs
        for method in methods:
            entry = CONTROLLERS.entry(METHODS[method][0] if method in METHODS else method)
            who = METHODS[method][2] if method in METHODS else entry.models
            models, cons = models_for(who)
            for key, pt in (("start", start[:2]), ("target", target)):
                _scoped(path, check_outside, pt, models, key)
            _check_start_field(path, case, defaults, start, target, models, lib["field"], readings)
            mset = ObstacleSet.of(models)
            # the reading axis (and the remedy arms, which act on Eq. 11's vector) multiply only
            # the methods that steer by Eq. 11; any other runs once, under the run id case__method
            axis = readings if entry.reads_eq11 else [None]
            arms = _escape_arms(exp, lib) if entry.reads_eq11 else [(lib["field"].escape, lib["escape"], "")]
            for reading in axis:
                for esc, eparams, tag in arms:
                    fparams = dataclasses.replace(lib["field"], reading=reading or readings[0], escape=esc)
                    runs.append(_make_run(cname, method, reading, world, mset, fparams, {**lib, "escape": eparams},
                                          cons, paper=all(e is not None for _, e in items), tag=tag))
    return runs, notes


def _check_start_field(path: str, case: Mapping, defaults: Mapping, start, target, models, fparams,
                       readings) -> None:
    """Each obstacle's term of Eqs. (4) and (11) (the Gaussian exp(-(d_e - R_o) / sigma) times
    K_o / sigma and its derivatives) must be finite at the start: a sigma so small that 1/sigma
    overflows, or a K_o so large that K_o / sigma does, gives inf/nan in the very first step.
    Checked with the library's own `blfmpc.guidance.field.evaluate`, one obstacle at a time, so the
    message names the obstacle's config key."""
    from blfmpc.guidance.field import evaluate

    confs = list(case.get("obstacles") or [])
    for i, model in enumerate(models):
        one = ObstacleSet.of([model])
        for reading in readings:
            with np.errstate(all="ignore"):
                fs = evaluate(start[0], start[1], target, one, dataclasses.replace(fparams, reading=reading))
            if all(np.all(np.isfinite(v)) for v in (fs.g, fs.J, fs.V)):
                continue
            o = confs[i] if i < len(confs) else {}
            p = f"{path}.obstacles[{i}]"
            if model.sigma ** 2 == 0.0 or not math.isfinite(1.0 / model.sigma ** 2):
                key, val, what = gain_key(p, o, "sigma"), model.sigma, "sigma is too small"
            else:
                key, val, what = gain_key(p, o, "K"), model.K, "K_o is too large for this sigma"
            raise ConfigError(key, val, f"{what}: the barrier term K_o/sigma exp(-(d_e - R_o)/sigma) of Eq. (4) "
                                        "and its derivatives are not finite at the start")


def _unique(key: str, items) -> None:
    """ConfigError naming the second of two equal entries of the list ``key`` (None: nothing to
    check): a method, reading, remedy or seed named twice would simulate its runs twice and then
    write one file twice."""
    seen: dict = {}
    for j, item in enumerate(items or []):
        mark = repr(item)
        if mark in seen:
            raise ConfigError(f"{key}[{j}]", item, f"repeats {key}[{seen[mark]}] (its runs would be written twice)")
        seen[mark] = j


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
        if esc == "roadmap":   # issue 21: its settings are read only with field.escape=roadmap (config refuses them otherwise)
            raise ConfigError(f"experiment.escapes[{i}]", esc, "is not an experiment.escapes arm: drop it from experiment.escapes "
                                                               "and set field.escape=roadmap with escape.plan_margin and "
                                                               "escape.plan_lookahead instead")
        if esc == "random_walk" and lib["field"].goal_factor:   # issue 20: FieldParams refuses it per run
            raise ConfigError(f"experiment.escapes[{i}]", esc, f"field.goal_factor = {lib['field'].goal_factor:g} "
                                                               "is not combined with random_walk: drop it from "
                                                               "experiment.escapes")
        if esc == "random_walk" and seeds is not None:
            for seed in seeds:
                arms.append((esc, _scoped("experiment.escape_seeds", dataclasses.replace, lib["escape"], seed=seed),
                             f"__{esc}_s{seed}"))
        else:
            arms.append((esc, lib["escape"], f"__{esc}"))
    return arms


def _make_run(case: str, method: str, reading: str | None, world: World, models: ObstacleSet,
              fparams: FieldParams, lib: dict, construction: str, paper: bool, tag: str = "") -> RunSpec:
    """One run of ``method`` (a name of `METHODS` or of the controller registry) on a case;
    ``reading`` None for a method that does not read Eq. (11) (run id ``case__method``)."""
    name, overrides, _ = METHODS.get(method, (method, {}, "proposed"))
    entry = CONTROLLERS.entry(name)
    cls = entry.obj
    mp: MPCParams = lib["mpc"]
    if overrides.get("constrained") is not None:
        mp = MPCParams(**{**mp.__dict__, "constrained": overrides["constrained"]})
    run_lib = {**lib, "field": fparams}
    if len(models) and entry.reads_eq11:
        from blfmpc.guidance.field import check_reading

        check_reading(models, fparams)   # ConfigError with key field.reading
    own = lib.get("controllers", {}).get(name)
    # the controller's own validated section; a paper variant (METHODS) passes its overrides
    section = dict(overrides) if overrides else ({} if own is None else own)

    def make():
        return cls.from_config(section, world.target, models, run_lib)
    if name == "baseline":
        label = f"[11] circle BLF + {lib['baseline'].law} heading"
    elif name == "proposed":
        label = "proposed, MPC " + ("with constraints" if mp.constrained else "without constraints")
    else:
        label = entry.display_name or name
    if construction and (not paper or construction not in ("paper", "min_circle")):
        # the construction's display name, as every legend prints it; a paper ellipse under
        # another construction says so too
        label += f", {CONSTRUCTIONS.display_name(construction)} model"
    run_id = f"{case}__{method}__{reading}{tag}" if reading is not None else f"{case}__{method}{tag}"
    # the paper field's metrics (blfmpc.sim.metrics.FIELD_METRICS) only for a controller that steers by it
    margs = {"eps_max": mp.eps_max, "omega_max": mp.omega_max, "settle_tol": lib["settle_tol"],
             "field": fparams if entry.reads_eq11 else None}
    if fparams.escape != "none" or tag:  # issue 13
        label += f", escape {tag.lstrip('_') or fparams.escape}"
    if reading is not None:
        label += f" (Eq. 11 {reading})"
    return RunSpec(run_id, case, method, reading or "", world, models, make, plant_factory(lib), lib["sim"], margs,
                   label, construction)
