"""The per-run function of the benchmark (issue 9) behind a small adapter.

``run_one(scenario, arm, params) -> dict`` simulates one arm (an obstacle-model construction and
a heading law) on one scenario of the JSON form (``blfmpc.scenarios``) and returns its metrics,
judged against the *physical* obstacles with shapely.

MERGE NOTE (for the lead, after branch i8): this module builds the models and runs the loop
with the library as it is before i8. Two stand-ins are to be replaced:

1. ``_CONSTRUCTIONS`` -> ``blfmpc.obstacles.CONSTRUCTIONS`` (``"mvee"``, ``"min_circle"``) and
   ``build_models(world, construction, defaults)``; today ``"mvee"`` is a stand-in, the
   axis-aligned equivalent ellipse of the polygon's bounding box (Section 3.1's sqrt(2)
   construction, ``obstacles.equivalent_ellipse``), which encloses the polygon but is not the
   minimum-volume ellipse of a rotated or irregular one.
   The physical obstacle i8's constructions take is a ``blfmpc.world`` shape: a JSON obstacle
   maps 1:1 (``{"type": "polygon", "vertices": v, "K_o": k, ...}`` ->
   ``ConvexPolygon(vertices=tuple(map(tuple, v)), K=k, sigma=..., R=...)``, a circle ->
   ``Circle(center=tuple(c), radius=r, ...)``). ``safety_predicate`` then evaluates the
   model's own d_e = (p - c)' A (p - c) <= R_o.
2. ``simulate_one`` -> ``blfmpc.simulate.simulate(world, plant, controller, settings)`` with
   ``World(start, target, obstacles, name=id)`` from the scenario and the controller from the
   ``CONTROLLERS`` registry; today the loop stops when the vehicle enters a *model's* safety set
   (d_e <= R_o), so a run that does so without touching the physical shape gets the status
   ``safety_breach`` (it cannot go on); after i8 the loop stops on contact with the world and
   this status disappears. ``world_clearance`` may then use ``World.distance`` (it samples the
   points; this one measures the polyline between them).
Everything else (metrics against the physical shapes, statuses, the arm registry) stays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from .errors import ConfigError
from .obstacles import Ellipse, Rectangle, equivalent_ellipse
from .scenarios import min_circle_of, obstacle_distance

STATUSES = ("reached", "collision", "stalled", "timeout", "diverged", "safety_breach")
"""Benchmark statuses. ``safety_breach``: the pre-i8 loop stopped at a model's safety set
without physical contact (see the module's MERGE NOTE)."""

METRIC_KEYS = ("status", "time_to_goal", "path_length", "path_ratio", "clearance_world_m", "max_abs_omega",
               "tv_omega", "time_outside_omega", "S_final", "S_rest", "mpc_fallbacks", "mpc_solves", "steps",
               "duration", "final_distance")


# ----------------------------------------------------------------------------------------
# Obstacle models (stand-ins until i8's CONSTRUCTIONS)
# ----------------------------------------------------------------------------------------
def _gains(o: Mapping, defaults: Mapping) -> tuple[float, float, float]:
    return tuple(float(o.get(k, defaults[k])) for k in ("R_o", "K_o", "sigma"))  # type: ignore[return-value]


def bbox_ellipse(o: Mapping, R: float, K: float, sigma: float) -> Ellipse:
    """Stand-in for the MVEE: the axis-aligned equivalent ellipse (Section 3.1) of the polygon's
    bounding box; a circle stays itself. Its safety boundary d_e = R_o encloses the shape."""
    if o["type"] == "circle":
        return min_circle(o, R, K, sigma)
    x0, y0, x1, y1 = shapely.bounds(shapely.Polygon(o["vertices"]))
    rect = Rectangle(((x0 + x1) / 2, (y0 + y1) / 2), max((x1 - x0) / 2, 1e-9), max((y1 - y0) / 2, 1e-9))
    return equivalent_ellipse(rect, R=R, K=K, sigma=sigma)


def min_circle(o: Mapping, R: float, K: float, sigma: float) -> Ellipse:
    """The smallest enclosing circle (shapely ``minimum_bounding_circle``; exact for a circle) as
    the measure of Eq. (3) with a = b = r / sqrt(R_o) (Remark 2), so its boundary d_e = R_o is
    the circle."""
    c, r = min_circle_of(o)
    s = r / math.sqrt(R)
    return Ellipse(c, s, s, R=R, K=K, sigma=sigma)


_CONSTRUCTIONS: dict[str, Callable[..., Ellipse]] = {
    "mvee": bbox_ellipse,          # STAND-IN: replace by blfmpc.obstacles.CONSTRUCTIONS["mvee"] at merge
    "min_circle": min_circle,      # replace by blfmpc.obstacles.CONSTRUCTIONS["min_circle"] at merge
    "bbox_ellipse": bbox_ellipse,
}
CONSTRUCTION_NOTES = {"mvee": "stand-in: axis-aligned sqrt(2) ellipse of the bounding box (until i8's MVEE)",
                      "min_circle": "shapely minimum_bounding_circle, a = b = r / sqrt(R_o)",
                      "bbox_ellipse": "axis-aligned sqrt(2) ellipse of the bounding box"}
CONTROLLER_NAMES = ("proposed", "baseline")
"""``proposed``: Eq. (10) with the heading MPC (heading law ``mpc``); ``baseline``: the same
guidance and speed law with the baseline heading law of conf ``baseline`` (``tanh``)."""


def models(scenario: Mapping, construction: str, defaults: Mapping) -> list[Ellipse]:
    """The obstacle models a method built by ``construction`` sees."""
    fn = _CONSTRUCTIONS[construction]
    return [fn(o, *_gains(o, defaults)) for o in scenario["obstacles"]]


def safety_predicate(construction: str, defaults: Mapping):
    """``pred(obstacle, point)``: the point lies in the safety set d_e <= R_o of the obstacle's
    model under ``construction`` (the generator's and the loader's rejection rule)."""
    fn = _CONSTRUCTIONS[construction]

    def pred(o: Mapping, p: Sequence[float]) -> bool:
        e = fn(o, *_gains(o, defaults))
        de = ((p[0] - e.center[0]) / e.a) ** 2 + ((p[1] - e.center[1]) / e.b) ** 2
        return de <= e.R
    return pred


def validate_arms(arms: Any, key: str = "benchmark.arms") -> list[dict]:
    """A non-empty list of {name, construction, controller}, names unique; one-line errors."""
    if not isinstance(arms, (list, tuple)) or not arms:
        raise ConfigError(key, arms, "must be a non-empty list of {name, construction, controller}")
    out, names = [], set()
    for i, a in enumerate(arms):
        k = f"{key}[{i}]"
        if not isinstance(a, Mapping):
            raise ConfigError(k, a, "must be {name, construction, controller}")
        for f in a:
            if f not in ("name", "construction", "controller"):
                raise ConfigError(f"{k}.{f}", a[f], "unknown key (allowed: construction, controller, name)")
        name = a.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{k}.name", name, "must be a non-empty string")
        if name in names:
            raise ConfigError(f"{k}.name", name, "duplicate arm name")
        names.add(name)
        if a.get("construction") not in _CONSTRUCTIONS:
            raise ConfigError(f"{k}.construction", a.get("construction"), f"unknown construction (available: {', '.join(_CONSTRUCTIONS)})")
        if a.get("controller") not in CONTROLLER_NAMES:
            raise ConfigError(f"{k}.controller", a.get("controller"), f"unknown controller (available: {', '.join(CONTROLLER_NAMES)})")
        out.append({"name": name, "construction": a["construction"], "controller": a["controller"]})
    return out


# ----------------------------------------------------------------------------------------
# One run
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BenchParams:
    """What every run of a benchmark shares: ``lib`` (``blfmpc.config.library_params``: field,
    speed, proposed, mpc, baseline, sim) and the set's obstacle ``defaults`` (K_o, sigma, R_o)."""

    lib: dict
    defaults: dict


def _controller(arm: Mapping, target, obs: Sequence[Ellipse], params: BenchParams):
    from .controllers import BaselineController, ProposedController
    from .mpc import HeadingMPC

    L = params.lib
    if arm["controller"] == "proposed":
        return ProposedController(target, obs, L["field"], L["speed"], L["proposed"], L["mpc"], HeadingMPC(L["mpc"]))
    return BaselineController(target, obs, L["field"], L["speed"], L["baseline"])


def simulate_one(scenario: Mapping, arm: Mapping, params: BenchParams):
    """(SimResult, models) of one arm on one scenario (pre-i8 loop; see MERGE NOTE 2)."""
    from .simulate import Scenario, simulate

    obs = models(scenario, arm["construction"], params.defaults)
    sc = Scenario(tuple(scenario["start"]), tuple(scenario["target"]), tuple(obs), (), scenario["id"])
    ctl = _controller(arm, sc.target, obs, params)
    return simulate(sc, ctl, params.lib["sim"]), obs


def world_clearance(scenario: Mapping, x: np.ndarray, y: np.ndarray) -> float:
    """Least distance (m) from the path (the polyline through the samples, so a crossing between
    samples counts) to the physical obstacles; 0 on contact; inf without obstacles."""
    if not scenario["obstacles"]:
        return math.inf
    geom = LineString(np.c_[x, y]) if len(x) > 1 else Point(x[0], y[0])
    return min(obstacle_distance(o, geom) for o in scenario["obstacles"])


def run_metrics_world(res, scenario: Mapping, params: BenchParams) -> dict:
    """The benchmark's per-run metrics (``METRIC_KEYS``), judged against the physical obstacles.

    status: ``collision`` when the path touches a physical obstacle, else the loop's status
    (``collision`` from the pre-i8 loop without contact becomes ``safety_breach``);
    time_to_goal (s) of a reached run; path_length (m); path_ratio: path length / L* for a
    reached run whose scenario has a path; clearance_world_m: :func:`world_clearance`;
    max_abs_omega (rad/s), tv_omega (total variation of omega, rad/s), time_outside_omega: seconds
    with |omega| > mpc.omega_max (any branch); S_final, S_rest: the index S of Section 4.2.2 over
    the run and at rest; mpc_solves, mpc_fallbacks. The same definitions as
    ``blfmpc.metrics.run_metrics`` (its functions are called), without the model-based
    clearances the benchmark does not use (they cost a bisection per sample and obstacle)."""
    from .controllers import SOLVE_FALLBACK, SOLVE_OK
    from .metrics import _s_at_rest, _time_outside, s_index, total_variation

    L = params.lib
    d = res.data
    x, y, n = d["x"], d["y"], len(d["t"])
    S = s_index(d["t"], d["e_psiG"], d["v"], d["omega"])
    clear = world_clearance(scenario, x, y)
    status = res.status
    if clear <= 0.0:
        status = "collision"
    elif status == "collision":
        status = "safety_breach"
    length = float(np.hypot(np.diff(x), np.diff(y)).sum())
    lstar = scenario.get("meta", {}).get("L_star")
    wmax = L["mpc"].omega_max
    out = {
        "status": status,
        "time_to_goal": res.reached_at if status == "reached" else None,
        "path_length": length,
        "path_ratio": length / lstar if status == "reached" and lstar else None,
        "clearance_world_m": clear if math.isfinite(clear) else None,
        "max_abs_omega": float(np.nanmax(np.abs(d["omega"]))),
        "tv_omega": total_variation(d["omega"]),
        "time_outside_omega": _time_outside(np.abs(d["omega"]) > wmax + 1e-12, res.settings.dt),
        "S_final": float(S[-1]) if n > 1 else None,
        "S_rest": _s_at_rest(res, S),
        "mpc_fallbacks": int(np.count_nonzero(d["solve"] == SOLVE_FALLBACK)),
        "mpc_solves": int(np.count_nonzero((d["solve"] == SOLVE_OK) | (d["solve"] == SOLVE_FALLBACK))),
        "steps": int(n),
        "duration": float(d["t"][-1]),
        "final_distance": float(d["d"][-1]),
    }
    return {k: (round(v, 12) if isinstance(v, float) and math.isfinite(v) else v) for k, v in out.items()}


def run_one(scenario: Mapping, arm: Mapping, params: BenchParams) -> dict:
    """Simulate ``arm`` on ``scenario`` and return its metrics (:func:`run_metrics_world`).
    ``scenario["meta"]["L_star"]`` (m) is used for the path ratio when present.
    Raises RuntimeError when the run was interrupted by a signal (nothing is to be recorded)."""
    res, _ = simulate_one(scenario, arm, params)
    if res.status == "interrupted":
        raise RuntimeError(f"run {scenario['id']} / {arm['name']} interrupted")
    return run_metrics_world(res, scenario, params)
