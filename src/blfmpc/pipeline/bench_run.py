"""The per-run function of the benchmark (issue 9) on the core's seams.

``run_one(scenario, arm, params) -> dict`` simulates one arm on one scenario of the JSON form
(``blfmpc.geometry.scenarios``) and returns its metrics:

* the JSON obstacles become the physical shapes `blfmpc.geometry.world.ConvexPolygon` /
  `blfmpc.geometry.world.Circle` (gains K_o, sigma, R_o: the obstacle's own, else the set's
  defaults) in a `blfmpc.geometry.world.World`;
* the arm's ``construction`` (a name of `blfmpc.geometry.obstacles.CONSTRUCTIONS`, ``mvee`` for the
  ellipse arms, ``min_circle`` for the circle arms) builds the models the controller steers with
  (`blfmpc.geometry.obstacles.build_models`);
* the arm's ``controller`` is a name of `blfmpc.guidance.controllers.CONTROLLERS` (``proposed``:
  Eq. 10 with the heading MPC; ``baseline``: the tanh heading law of [11]; a plugin's), built
  by its ``from_config`` with its own validated config section, from Table 1
  (conf/config.yaml) plus the arm's ``overrides`` (Hydra-style ``key=value`` strings applied to
  the composed config, e.g. ``field.escape=vortex``, ``plant.name=...``, ``<section>.<key>=...``);
* `blfmpc.sim.simulate.simulate` runs the loop with the configured plant (the unicycle by
  default) and judges collisions against the world (the physical shapes);
* `blfmpc.sim.metrics.run_metrics` gives the per-run metrics, plus the benchmark's own
  (path ratio to L*).

A start or target is inadmissible when it lies in some model's safety set with a margin:
d_e <= R_o (1 + start_margin) for the model built by any construction in use
(`safety_predicate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Mapping, Sequence

import numpy as np

from blfmpc.errors import ConfigError

STATUSES = ("reached", "collision", "stalled", "timeout", "diverged")
"""Benchmark statuses: those of ``blfmpc.sim.simulate`` (collision = contact with a physical
obstacle), without ``interrupted`` (an interrupted run is not recorded)."""

METRIC_KEYS = ("status", "time_to_goal", "path_length", "path_ratio", "clearance_world_m", "max_abs_omega",
               "tv_omega", "time_outside_omega", "S_final", "S_rest", "mpc_fallbacks", "mpc_solves", "steps",
               "duration", "final_distance")

def construction_notes(names) -> dict[str, str]:
    """name -> the registered construction's notes (``CONSTRUCTIONS.entry(name).notes``), for
    the aggregates document; a construction registered without notes gets its display name."""
    from blfmpc.geometry.obstacles import CONSTRUCTIONS

    out = {}
    for c in sorted(names):
        e = CONSTRUCTIONS.entry(c)
        out[c] = e.notes or e.display_name or c
    return out


ARM_KEYS = ("name", "construction", "controller", "overrides")
FORBIDDEN_OVERRIDES = ("benchmark", "experiment", "output", "obstacle")
"""Config sections an arm may not override: the benchmark itself, the paper's experiments, the
output settings and the obstacle defaults (the set's, shared by every arm and by the rejection
rule). An arm may switch to another point-vehicle plant (a plugin's, docs/extending.md), but not
to the hull (`plant.name=marine`): the set's margins and the hull-grown models are built for the
benchmark's plant, so the hull is chosen for the whole benchmark (`plant=marine`; issue 23)."""


# ----------------------------------------------------------------------------------------
# JSON scenario -> world -> models
# ----------------------------------------------------------------------------------------
def _gains(o: Mapping, defaults: Mapping) -> dict:
    from blfmpc.geometry.world import resolve_gains

    return {k: float(v) for k, v in resolve_gains(o, defaults).items()}


def shape_of(o: Mapping, defaults: Mapping):
    """A (validated) JSON obstacle as its physical shape, gains its own or the set's defaults,
    by the one obstacle parser (`blfmpc.geometry.obstacles.parse_obstacle`).
    Cached by the obstacle's values: the generator's rejection test asks about one obstacle at
    every draw and every arm builds the world again, and a polygon's checks (convex, simple)
    cost more than a run's step."""
    g = _gains(o, defaults)
    geom = (tuple((float(x), float(y)) for x, y in o["vertices"]) if o["type"] == "polygon" else
            ((float(o["center"][0]), float(o["center"][1])), float(o["radius"])))
    return _shape(o["type"], geom, g["K"], g["sigma"], g["R"])


@lru_cache(maxsize=8192)
def _shape(kind: str, geom: tuple, K: float, sigma: float, R: float):
    from blfmpc.geometry.obstacles import parse_obstacle

    o = ({"type": "polygon", "vertices": geom} if kind == "polygon" else
         {"type": kind, "center": geom[0] if kind == "circle" else None, "radius": geom[1] if kind == "circle" else None})
    o.update({"K_o": K, "sigma": sigma, "R_o": R})
    return parse_obstacle("obstacle", o, None, kinds=("polygon", "circle"))[0]


def world_of(scenario: Mapping, defaults: Mapping):
    """The scenario's `blfmpc.geometry.world.World` (start (x, y, psi), target, physical shapes)."""
    from blfmpc.geometry.world import World

    return World(tuple(float(v) for v in scenario["start"]), tuple(float(v) for v in scenario["target"]),
                 tuple(shape_of(o, defaults) for o in scenario["obstacles"]), str(scenario.get("id", "")))


@lru_cache(maxsize=8192)
def _model(shape, construction: str):
    """One shape's model (cached: the generator's rejection test and every arm with the same
    construction reuse it; the MVEE is a conic program)."""
    from blfmpc.geometry.obstacles import build_model

    return build_model(shape, construction, {})   # every shape carries its own gains (shape_of)


def models_of(world, construction: str):
    """The `blfmpc.geometry.obstacles.ModelSet` of the world's shapes by ``construction``
    (what ``blfmpc.geometry.obstacles.build_models(world, construction, defaults)`` gives, cached per shape)."""
    from blfmpc.geometry.obstacles import ModelSet

    return ModelSet.of([_model(o, construction) for o in world.obstacles])


def hull_models_of(world, construction: str, radius: float):
    """Issue 21: the models of the world's shapes grown by the hull's ``radius`` (m) first, as the
    tables build them for ``plant=marine`` (``blfmpc.pipeline.config.inflated``: a circle grows to
    radius + r, a polygon is offset outward with mitred corners, so a rectangle's sqrt 2 ellipse
    is the one the tables grow); collisions are still judged against the physical shapes."""
    from blfmpc.geometry.obstacles import ModelSet
    from blfmpc.pipeline.config import inflated

    return ModelSet.of([_model(inflated(o, None, radius)[0], construction) for o in world.obstacles])


def safety_predicate(construction: str, defaults: Mapping, margin: float = 0.0):
    """``pred(obstacle, point)``: the point lies in the model's safety set grown by ``margin``,
    d_e <= R_o (1 + margin), d_e the model's own measure (``blfmpc.geometry.obstacles.elliptic_measure``)
    of the model ``construction`` builds for the JSON ``obstacle``.

    Points far from the shape skip the model (no conic program): every construction here gives
    an ellipse E inside c + 2 (K - c) (John's theorem in the plane for the MVEE; the enclosing
    circle's radius is at most the diameter), so d_e <= s R_o needs |p - c| <= 2 sqrt(s) diam(K),
    s = 1 + margin, with the centre c within diam(K) of any vertex."""
    from blfmpc.geometry.obstacles import ModelSet, elliptic_measure

    s = 1.0 + float(margin)

    def pred(o: Mapping, p: Sequence[float]) -> bool:
        if o["type"] == "polygon":
            v = np.asarray(o["vertices"], float)
            diam = float(np.max(np.hypot(*(v[:, None, :] - v[None, :, :]).transpose(2, 0, 1))))
            if float(np.min(np.hypot(v[:, 0] - p[0], v[:, 1] - p[1]))) > (2.0 * math.sqrt(s) + 1.0) * diam:
                return False
        m = _model(shape_of(o, defaults), construction)
        de = float(elliptic_measure(float(p[0]), float(p[1]), ModelSet.of([m]))[0])
        return de <= m.R * s
    return pred


# ----------------------------------------------------------------------------------------
# Arms
# ----------------------------------------------------------------------------------------
def _parse_overrides(key: str, ov: Any) -> list[tuple[str, Any]]:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if ov is None:
        return []
    if not isinstance(ov, (list, tuple)) or any(not isinstance(o, str) for o in ov):
        raise ConfigError(key, ov, "must be a list of key=value strings")
    out = []
    parser = OverridesParser.create()
    for j, s in enumerate(ov):
        try:
            (o,) = parser.parse_overrides([s])
        except Exception as exc:  # Hydra's grammar errors
            raise ConfigError(f"{key}[{j}]", s, f"not a key=value override ({str(exc).splitlines()[0]})") from None
        if o.is_add() or o.is_delete() or o.is_force_add() or o.is_sweep_override() or "." not in o.key_or_group:
            raise ConfigError(f"{key}[{j}]", s, "must change an existing section.key (no +, ~, sweeps or groups)")
        if o.key_or_group.split(".")[0] in FORBIDDEN_OVERRIDES:
            raise ConfigError(f"{key}[{j}]", s, f"an arm may not override {', '.join(FORBIDDEN_OVERRIDES)}")
        if o.key_or_group == "plant.name" and o.value() == "marine":
            raise ConfigError(f"{key}[{j}]", s, "an arm may not switch to the hull (the set's margins and models are "
                                                "built for the benchmark's plant: run the whole benchmark with plant=marine)")
        out.append((o.key_or_group, o.value()))
    return out


def validate_arms(arms: Any, key: str = "benchmark.arms") -> list[dict]:
    """A non-empty list of {name, construction, controller, overrides (optional list of
    key=value)}, names unique, constructions of ``obstacles.CONSTRUCTIONS``, controllers of
    ``controllers.CONTROLLERS``; one-line errors."""
    from blfmpc.guidance.controllers import CONTROLLERS
    from blfmpc.geometry.obstacles import CONSTRUCTIONS

    if not isinstance(arms, (list, tuple)) or not arms:
        raise ConfigError(key, arms, "must be a non-empty list of {name, construction, controller, overrides}")
    out, names = [], set()
    for i, a in enumerate(arms):
        k = f"{key}[{i}]"
        if not isinstance(a, Mapping):
            raise ConfigError(k, a, "must be {name, construction, controller, overrides}")
        for f in a:
            if f not in ARM_KEYS:
                raise ConfigError(f"{k}.{f}", a[f], f"unknown key (allowed: {', '.join(sorted(ARM_KEYS))})")
        name = a.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{k}.name", name, "must be a non-empty string")
        if name in names:
            raise ConfigError(f"{k}.name", name, "duplicate arm name")
        names.add(name)
        if a.get("construction") not in CONSTRUCTIONS:
            raise ConfigError(f"{k}.construction", a.get("construction"), f"unknown construction (available: {', '.join(CONSTRUCTIONS)})")
        if a.get("controller") not in CONTROLLERS:
            raise ConfigError(f"{k}.controller", a.get("controller"), f"unknown controller (available: {', '.join(sorted(CONTROLLERS))})")
        ov = a.get("overrides")
        _parse_overrides(f"{k}.overrides", ov)
        ov = list(ov or [])
        out.append({"name": name, "construction": a["construction"], "controller": a["controller"], "overrides": ov})
    return out


def arm_config(cfg: Mapping, arm: Mapping, key: str = "benchmark.arms") -> dict:
    """The composed config ``cfg`` with the arm's overrides applied (each must name an existing
    key; ConfigError naming the override otherwise)."""
    from omegaconf import OmegaConf

    if not arm.get("overrides"):
        return dict(cfg)
    c = OmegaConf.create({k: v for k, v in cfg.items()})
    for j, (k, v) in enumerate(_parse_overrides(f"{key}({arm['name']}).overrides", arm["overrides"])):
        if OmegaConf.select(c, k, default="__missing__") == "__missing__":
            raise ConfigError(f"{key}({arm['name']}).overrides[{j}]", arm["overrides"][j], "no such config key")
        OmegaConf.update(c, k, v, merge=False)
    return OmegaConf.to_container(c, resolve=True)


# ----------------------------------------------------------------------------------------
# One run
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BenchParams:
    """What one arm's runs share: ``lib`` (``blfmpc.pipeline.config.library_params`` of the config with
    the arm's overrides) and the set's obstacle ``defaults`` (K_o, sigma, R_o)."""

    lib: dict
    defaults: dict

    @classmethod
    def for_arm(cls, cfg: Mapping, arm: Mapping, defaults: Mapping) -> "BenchParams":
        from blfmpc.pipeline.config import library_params

        return cls(library_params(arm_config(cfg, arm)), dict(defaults))


def simulate_one(scenario: Mapping, arm: Mapping, params: BenchParams):
    """(SimResult, models) of one arm on one scenario."""
    from blfmpc.pipeline.config import plant_factory
    from blfmpc.guidance.controllers import CONTROLLERS
    from blfmpc.sim.simulate import simulate

    world = world_of(scenario, params.defaults)
    plant, loop = plant_factory(params.lib)()
    grow = float(getattr(plant, "safety_radius", 0.0) or 0.0)   # issue 21: the hull (0 for the unicycle)
    models = models_of(world, arm["construction"]) if grow <= 0.0 else hull_models_of(world, arm["construction"], grow)
    own = params.lib.get("controllers", {}).get(arm["controller"])   # its own validated section
    ctl = CONTROLLERS[arm["controller"]].from_config({} if own is None else own, world.target, models, params.lib)
    return simulate(world, plant, ctl, params.lib["sim"], inner_loop=loop), models


def run_metrics_world(res, scenario: Mapping, params: BenchParams) -> dict:
    """The benchmark's per-run metrics (``METRIC_KEYS``) from ``blfmpc.sim.metrics.run_metrics``
    (status from the loop, collisions judged against the physical shapes; clearance_world_m:
    least distance (m) of the samples to the physical obstacles, None without obstacles;
    time_outside_omega: seconds with |omega| > mpc.omega_max, any branch; S_final, S_rest: the
    index S of Section 4.2.2), plus path_ratio = path length / L* for a reached run of a
    scenario with a path (``scenario["meta"]["L_star"]``), and time_to_goal only when reached.
    The model-based clearances of run_metrics are not computed (an empty model set is passed:
    they cost a bisection per sample and obstacle and the benchmark judges the world)."""
    from blfmpc.sim.metrics import run_metrics
    from blfmpc.geometry.obstacles import ModelSet

    L = params.lib
    m = run_metrics(res, settle_tol=L["settle_tol"], eps_max=L["mpc"].eps_max, omega_max=L["mpc"].omega_max,
                    models=ModelSet.of(()))
    status = m["status"]
    lstar = scenario.get("meta", {}).get("L_star")
    out = {k: m.get(k) for k in METRIC_KEYS}
    out["time_to_goal"] = m["time_to_goal"] if status == "reached" else None
    out["path_ratio"] = round(m["path_length"] / lstar, 12) if status == "reached" and lstar else None
    for k in ("mpc_fallbacks", "mpc_solves"):
        out[k] = int(out[k] or 0)
    return out


def run_one(scenario: Mapping, arm: Mapping, params: BenchParams) -> dict:
    """Simulate ``arm`` on ``scenario`` and return its metrics (`run_metrics_world`).
    Raises RuntimeError when the run was interrupted by a signal (nothing is to be recorded)."""
    res, _ = simulate_one(scenario, arm, params)
    if res.status == "interrupted":
        raise RuntimeError(f"run {scenario['id']} / {arm['name']} interrupted")
    return run_metrics_world(res, scenario, params)
