"""Benchmark scenarios (issue 9): a seeded generator of random obstacle fields, the JSON scenario
format (read, write, validate), the start/target admissibility rule and the shortest
collision-free path L* of a point vehicle.

A scenario is plain data, exactly the JSON form::

    {"id": "s00017", "start": [x, y, psi], "target": [x, y],
     "obstacles": [{"type": "polygon", "vertices": [[x, y], ...]},
                   {"type": "circle", "center": [x, y], "radius": r}],
     "meta": {...}}                       # optional, free-form (density level, L*, ...)

with physical shapes in metres and psi in rad. An obstacle may carry its own ``K_o``, ``sigma``,
``R_o`` (else the set's ``defaults``). Geometry is done with shapely; the shortest path with
scipy.sparse.csgraph. Scenario ``i`` of a generated set is drawn from its own stream
``SeedSequence(seed, spawn_key=(i,))``, so any chunk of the set can be generated on its own and
the set does not depend on how it is split.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from blfmpc.errors import ConfigError, require_keys

OBSTACLE_GAIN_KEYS = ("K_o", "sigma", "R_o")
CIRCLE_SIDES = 32   # circles become circumscribed regular 32-gons in L* (length error <= 1/cos(pi/32) - 1 = 0.48 %)


MAX_FILE_BYTES = 256 * 2 ** 20
"""Largest scenario file read (bytes; the full 10,000-scenario set is ~70 MB): read no further
(``/dev/zero`` read until MemoryError)."""
MAX_SCENARIOS = 1_000_000
"""Most scenarios in a set (a file or a generator's ``n_scenarios``)."""
MAX_OBSTACLES = 1_000
"""Most obstacles in one scenario (a count level of the generator too)."""
MAX_GRAPH_NODES = 5_000
"""Most vertices of a scenario's obstacles, a circle counting CIRCLE_SIDES: the nodes of L*'s
visibility graph, whose n^2 / 2 candidate edges are allocated at once (10,000 circles asked
for 95 GiB)."""
ID_RULE = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}"
"""A scenario id names files (the gallery's ``<arm>__<id>.png``): 1 to 100 letters, digits,
``_``, ``.``, ``-``, the first a letter or digit (no ``/``, ``..``, NUL)."""


def graph_nodes(obstacles: Sequence[Mapping]) -> int:
    """The nodes of L*'s visibility graph: start, target and every obstacle vertex (a circle
    is a CIRCLE_SIDES-gon)."""
    return 2 + sum(len(o["vertices"]) if o["type"] == "polygon" else CIRCLE_SIDES for o in obstacles)


# ----------------------------------------------------------------------------------------
# Validation of the JSON form
# ----------------------------------------------------------------------------------------
def _num(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(key, v, "must be a number")
    try:
        x = float(v)
    except OverflowError:   # an integer beyond the float range
        raise ConfigError(key, v, "must be finite") from None
    if not math.isfinite(x):
        raise ConfigError(key, v, "must be finite")
    return x


def _vec(key: str, v: Any, n: int, what: str) -> list[float]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ConfigError(key, v, f"must be a list {what}")
    return [_num(f"{key}[{i}]", x) for i, x in enumerate(v)]


def _positive(key: str, v: Any) -> float:
    x = _num(key, v)
    if x <= 0.0:
        raise ConfigError(key, v, "must be > 0")
    return x


def validate_polygon(key: str, vertices: Any) -> list[list[float]]:
    """A convex, simple polygon with at least 3 vertices and positive area, repeated and
    collinear vertices removed (`blfmpc.geometry.world.clean_polygon`, the rule of every
    obstacle path), in the given orientation. Raises ConfigError naming ``key``."""
    from blfmpc.geometry.world import clean_polygon

    return [[x, y] for x, y in clean_polygon(key, vertices)]


def validate_obstacle(key: str, o: Any) -> dict:
    """One obstacle of the JSON form, checked by the one obstacle parser
    (`blfmpc.geometry.obstacles.parse_obstacle`); returns a normalised copy (floats,
    lists; a polygon's vertices cleaned, in the given orientation)."""
    from blfmpc.geometry.obstacles import parse_obstacle
    from blfmpc.geometry.world import _signed_area

    shape, _ = parse_obstacle(key, o, None, kinds=("polygon", "circle"))
    out: dict = {"type": o["type"]}
    if o["type"] == "polygon":
        ccw = [[x, y] for x, y in shape.vertices]
        given = [[float(x), float(y)] for x, y in o["vertices"]]
        out["vertices"] = ccw if _signed_area(given) > 0.0 else ccw[::-1]
    else:
        out["center"] = [shape.center[0], shape.center[1]]
        out["radius"] = shape.radius
    for k, attr in zip(OBSTACLE_GAIN_KEYS, ("K", "sigma", "R")):
        if getattr(shape, attr) is not None:
            out[k] = getattr(shape, attr)
    return out


def geometry(o: Mapping) -> shapely.Geometry:
    """The physical shape of a (validated) obstacle as a shapely geometry. A circle is a buffered
    point (64 segments per quarter); use `obstacle_distance` for exact distances."""
    if o["type"] == "polygon":
        return Polygon(o["vertices"])
    return Point(o["center"]).buffer(o["radius"], quad_segs=64)


def obstacle_distance(o: Mapping, geom: shapely.Geometry) -> float:
    """Euclidean distance (m) from a shapely geometry (points, a path) to the physical obstacle
    ``o``, 0 on or inside it; exact for circles (distance to the centre minus the radius)."""
    if o["type"] == "circle":
        return max(0.0, float(shapely.distance(geom, Point(o["center"]))) - o["radius"])
    return float(shapely.distance(geom, Polygon(o["vertices"])))


def _inside_physical(o: Mapping, p: Sequence[float]) -> bool:
    if o["type"] == "circle":
        return math.hypot(p[0] - o["center"][0], p[1] - o["center"][1]) <= o["radius"]
    return bool(shapely.intersects(Polygon(o["vertices"]), Point(p[0], p[1])))


def validate_scenario(key: str, s: Any, goal_tol: float | None = None) -> dict:
    """One scenario of the JSON form; errors name ``key(id=...)`` and the field. The id follows
    `ID_RULE`; psi0 is within +/-1e6 rad (the tables' rule, ``errors.require_angle``);
    at most `MAX_OBSTACLES` obstacles and `MAX_GRAPH_NODES` graph nodes; with
    ``goal_tol`` (m, ``sim.goal_tol``) the target must lie farther than it from the start (else
    the run is ``reached`` at t = 0); a ``meta.L_star`` given must be null or a finite number
    at least the straight-line distance (less 1 um, the JSON's rounding) and ``meta.path_exists``
    a boolean (`check_l_star` compares it with the recomputed one)."""
    import re

    from blfmpc.errors import require_angle

    if not isinstance(s, Mapping):
        raise ConfigError(key, s, "must be an object with id, start, target, obstacles")
    sid = s.get("id")
    if not isinstance(sid, str) or not sid:
        raise ConfigError(f"{key}.id", sid, "must be a non-empty string")
    if not re.fullmatch(ID_RULE, sid):
        raise ConfigError(f"{key}.id", sid, "must be 1 to 100 letters, digits, '_', '.', '-', the first a letter or "
                                           "digit (it names output files)")
    k = f"{key}(id={sid})"
    allowed = ("id", "start", "target", "obstacles", "meta")
    for name in s:
        if name not in allowed:
            raise ConfigError(f"{k}.{name}", s[name], f"unknown key (allowed: {', '.join(allowed)})")
    for name in ("start", "target", "obstacles"):
        if name not in s:
            raise ConfigError(f"{k}.{name}", None, "missing")
    start = _vec(f"{k}.start", s["start"], 3, "[x, y, psi] (m, m, rad)")
    target = _vec(f"{k}.target", s["target"], 2, "[x, y] in metres")
    from blfmpc.errors import require_coordinate

    for name, v in (("start", start[:2]), ("target", target)):
        for j, x in enumerate(v):
            require_coordinate(f"{k}.{name}[{j}]", x)
    require_angle(f"{k}.start[2]", start[2])
    if goal_tol is not None and math.hypot(target[0] - start[0], target[1] - start[1]) <= goal_tol:
        raise ConfigError(f"{k}.target", s["target"], f"lies within sim.goal_tol = {goal_tol:g} m of the start: "
                                                      "the run would be 'reached' at t = 0")
    if not isinstance(s["obstacles"], (list, tuple)):
        raise ConfigError(f"{k}.obstacles", s["obstacles"], "must be a list")
    if len(s["obstacles"]) > MAX_OBSTACLES:
        raise ConfigError(f"{k}.obstacles", f"<{len(s['obstacles'])} obstacles>", f"at most {MAX_OBSTACLES} per scenario")
    obstacles = [validate_obstacle(f"{k}.obstacles[{i}]", o) for i, o in enumerate(s["obstacles"])]
    if graph_nodes(obstacles) > MAX_GRAPH_NODES:
        raise ConfigError(f"{k}.obstacles", f"<{graph_nodes(obstacles)} vertices>",
                          f"at most {MAX_GRAPH_NODES} vertices per scenario (a circle counts {CIRCLE_SIDES}): "
                          "the shortest-path graph L* grows as their square")
    for i, o in enumerate(obstacles):
        for name, p in (("start", start), ("target", target)):
            if _inside_physical(o, p):
                raise ConfigError(f"{k}.{name}", s[name], f"lies inside obstacles[{i}]")
    meta = s.get("meta", {})
    if not isinstance(meta, Mapping):
        raise ConfigError(f"{k}.meta", meta, "must be an object")
    if "path_exists" in meta and not isinstance(meta["path_exists"], bool):
        raise ConfigError(f"{k}.meta.path_exists", meta["path_exists"], "must be true or false")
    if meta.get("L_star") is not None:
        L = _num(f"{k}.meta.L_star", meta["L_star"])
        straight = math.hypot(target[0] - start[0], target[1] - start[1])
        if L < straight - 1e-6:
            raise ConfigError(f"{k}.meta.L_star", meta["L_star"], f"is shorter than the straight line from start to "
                                                                  f"target ({straight:.6g} m)")
        if meta.get("path_exists") is False:
            raise ConfigError(f"{k}.meta.L_star", meta["L_star"], "must be null when meta.path_exists is false")
    return {"id": sid, "start": start, "target": target, "obstacles": obstacles, "meta": dict(meta)}


def validate_defaults(d: Any, fallback: Mapping) -> dict:
    """The set's obstacle defaults K_o, sigma, R_o; missing ones come from ``fallback``
    (Table 1, conf/config.yaml's ``obstacle`` section)."""
    if d is None:
        return {k: float(fallback[k]) for k in OBSTACLE_GAIN_KEYS}
    if not isinstance(d, Mapping):
        raise ConfigError("defaults", d, "must be an object with K_o, sigma, R_o")
    for k in d:
        if k not in OBSTACLE_GAIN_KEYS:
            raise ConfigError(f"defaults.{k}", d[k], f"unknown key (allowed: {', '.join(OBSTACLE_GAIN_KEYS)})")
    return {k: _positive(f"defaults.{k}", d[k]) if k in d else float(fallback[k]) for k in OBSTACLE_GAIN_KEYS}


@dataclass(frozen=True)
class ScenarioSet:
    """A validated set: obstacle defaults (K_o, sigma, R_o) and the scenarios (plain dicts)."""

    defaults: dict
    scenarios: tuple


def parse_set(doc: Any, fallback_defaults: Mapping, goal_tol: float | None = None) -> ScenarioSet:
    """Validate a decoded JSON document: ``{"defaults": {...}, "scenarios": [...]}`` or a bare
    list, at most `MAX_SCENARIOS` scenarios (``goal_tol``: see `validate_scenario`)."""
    if isinstance(doc, list):
        defaults, items = validate_defaults(None, fallback_defaults), doc
    elif isinstance(doc, Mapping):
        for k in doc:
            if k not in ("defaults", "scenarios"):
                raise ConfigError(k, doc[k], "unknown key (allowed: defaults, scenarios)")
        if "scenarios" not in doc:
            raise ConfigError("scenarios", None, "missing")
        defaults, items = validate_defaults(doc.get("defaults"), fallback_defaults), doc["scenarios"]
        if not isinstance(items, list):
            raise ConfigError("scenarios", items, "must be a list")
    else:
        raise ConfigError("<document>", type(doc).__name__, "must be an object {defaults, scenarios} or a list of scenarios")
    if len(items) > MAX_SCENARIOS:
        raise ConfigError("scenarios", f"<{len(items)} scenarios>", f"at most {MAX_SCENARIOS} in a set")
    scen = tuple(validate_scenario(f"scenarios[{i}]", s, goal_tol) for i, s in enumerate(items))
    seen: dict[str, int] = {}
    for i, s in enumerate(scen):
        if s["id"] in seen:
            raise ConfigError(f"scenarios[{i}].id", s["id"], f"duplicate of scenarios[{seen[s['id']]}]")
        seen[s["id"]] = i
    return ScenarioSet(defaults, scen)


def load_set(path: str | Path, fallback_defaults: Mapping, goal_tol: float | None = None) -> ScenarioSet:
    """Read and validate a JSON scenario file; ConfigError (key ``benchmark.scenarios``) when it
    is not a regular file (a FIFO would block, a device never end), cannot be read, is larger
    than `MAX_FILE_BYTES`, is not UTF-8 text, is not JSON, repeats a key in one object or is
    nested too deeply."""
    from blfmpc.errors import require_regular_file

    key = "benchmark.scenarios"
    if not isinstance(path, (str, os.PathLike)) or isinstance(os.fspath(path), bytes) or not str(path):
        raise ConfigError(key, path, "must be the path of a JSON scenario file (a string)")
    p = require_regular_file(key, path)
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(key, str(path), f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError(key, str(path), f"is larger than {MAX_FILE_BYTES // 2 ** 20} MiB")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(key, str(path), f"is not UTF-8 text (byte {exc.start}: {data[exc.start:exc.start + 1]!r}; "
                                          "save it as UTF-8)") from None
    if text.startswith("\ufeff"):
        raise ConfigError(key, str(path), "starts with a byte-order mark; save it as UTF-8 without one")
    def unique_keys(pairs):   # json.loads keeps the last of a repeated key silently
        obj = {}
        for name, value in pairs:
            if name in obj:
                raise ConfigError(key, str(path), f"has the key {name!r} twice in one object (JSON keeps only the "
                                                  "last: remove one)")
            obj[name] = value
        return obj

    try:
        doc = json.loads(text, object_pairs_hook=unique_keys)
    except ConfigError:
        raise
    except json.JSONDecodeError as exc:
        raise ConfigError(key, str(path), f"is not JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except RecursionError:
        raise ConfigError(key, str(path), "is nested too deeply to be a scenario set") from None
    except ValueError as exc:   # an integer literal of more than sys.get_int_max_str_digits() digits
        raise ConfigError(key, str(path), f"is not JSON that can be read ({str(exc).split(';')[0]})") from None
    return parse_set(doc, fallback_defaults, goal_tol)


def check_l_star(key: str, scenario: Mapping) -> tuple[bool, float | None]:
    """(path exists, L* in m rounded to 1 um) recomputed (`shortest_path`); a
    ``meta.L_star`` / ``meta.path_exists`` the scenario gives must agree with it to 1e-6 m
    (plus 1e-9 relative), else ConfigError naming ``key.meta.L_star``: a file's L* is never
    trusted (0.001 gave a path ratio of 2950)."""
    ok, length, _ = shortest_path(scenario["start"][:2], scenario["target"], scenario["obstacles"])
    L = round(length, 6) if ok else None
    meta = scenario.get("meta", {})
    if "path_exists" in meta and bool(meta["path_exists"]) != bool(ok):
        raise ConfigError(f"{key}.meta.path_exists", meta["path_exists"], f"disagrees with the shortest path ({bool(ok)})")
    if "L_star" in meta:
        given = meta["L_star"]
        if (given is None) != (L is None) or (L is not None and abs(given - L) > 1e-6 + 1e-9 * L):
            raise ConfigError(f"{key}.meta.L_star", given, f"disagrees with the shortest path recomputed "
                                                           f"({L if L is None else f'{L:.6f} m'})")
    return bool(ok), L


def set_document(defaults: Mapping, scenarios: Iterable[Mapping]) -> dict:
    """The JSON document of a set (what `load_set` reads back)."""
    return {"defaults": dict(defaults), "scenarios": [dict(s) for s in scenarios]}


# ----------------------------------------------------------------------------------------
# Admissibility: start and target outside every model's safety set
# ----------------------------------------------------------------------------------------
SafetyPredicate = Callable[[Mapping, Sequence[float]], bool]
"""``pred(obstacle, point) -> True`` when ``point`` lies in the safety set that some method's
model of the physical ``obstacle`` has."""


def inflated_physical(margin: float) -> SafetyPredicate:
    """The physical shape grown by ``margin`` metres."""
    def pred(o: Mapping, p: Sequence[float]) -> bool:
        return obstacle_distance(o, Point(p[0], p[1])) <= margin
    return pred


def min_circle_of(o: Mapping) -> tuple[tuple[float, float], float]:
    """Centre and radius (m) of the smallest circle enclosing the physical obstacle (shapely
    ``minimum_bounding_circle`` / exact for a circle)."""
    if o["type"] == "circle":
        return (float(o["center"][0]), float(o["center"][1])), float(o["radius"])
    poly = Polygon(o["vertices"])
    c = shapely.minimum_bounding_circle(poly).centroid
    r = float(shapely.minimum_bounding_radius(poly))
    return (float(c.x), float(c.y)), r


def min_circle_safety(scale: float = 1.0) -> SafetyPredicate:
    """Inside the smallest enclosing circle scaled by ``scale`` (= sqrt(R_o / R_boundary); 1 when
    the model's boundary d_e = R_o is the enclosing circle itself, as in every construction here)."""
    def pred(o: Mapping, p: Sequence[float]) -> bool:
        c, r = min_circle_of(o)
        return math.hypot(p[0] - c[0], p[1] - c[1]) <= r * scale
    return pred


def admissible(scenario: Mapping, predicates: Sequence[SafetyPredicate]) -> str | None:
    """None when start and target lie outside every predicate's safety set of every obstacle,
    else a one-line reason ("start in obstacles[2] under predicate 1")."""
    for name, p in (("start", scenario["start"]), ("target", scenario["target"])):
        for i, o in enumerate(scenario["obstacles"]):
            for j, pred in enumerate(predicates):
                if pred(o, p):
                    return f"{name} lies in the safety set of obstacles[{i}] under predicate {j}"
    return None


# ----------------------------------------------------------------------------------------
# L*: shortest collision-free path of a point vehicle (visibility graph)
# ----------------------------------------------------------------------------------------
def _blocking_polygon(o: Mapping) -> Polygon:
    """The polygon L* avoids: the polygon itself, or for a circle the circumscribed regular
    CIRCLE_SIDES-gon (it contains the circle, so L* is an upper bound of the true length around
    a circle, by at most a factor 1 / cos(pi / CIRCLE_SIDES))."""
    if o["type"] == "polygon":
        return Polygon(o["vertices"])
    n = CIRCLE_SIDES
    R = o["radius"] / math.cos(math.pi / n)
    th = 2.0 * math.pi * np.arange(n) / n
    return Polygon(np.c_[o["center"][0] + R * np.cos(th), o["center"][1] + R * np.sin(th)])


def _supporting(pts: np.ndarray, a: np.ndarray, b: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """For segments pts[a] -> pts[b]: whether the segment's line supports the polygon at each end
    that is a polygon vertex (``prev``/``nxt``: the indices of its two neighbours on the polygon,
    -1 for start and target): both neighbours lie on one side of the line (or on it)."""
    d = pts[b] - pts[a]
    ok = np.ones(len(a), dtype=bool)
    for end in (a, b):
        has = prev[end] >= 0
        u = pts[end[has]]
        dd = d[has]
        c1 = dd[:, 0] * (pts[prev[end[has]], 1] - u[:, 1]) - dd[:, 1] * (pts[prev[end[has]], 0] - u[:, 0])
        c2 = dd[:, 0] * (pts[nxt[end[has]], 1] - u[:, 1]) - dd[:, 1] * (pts[nxt[end[has]], 0] - u[:, 0])
        tol = 1e-12 * np.hypot(dd[:, 0], dd[:, 1])
        ok[has] &= ~(((c1 > tol) & (c2 < -tol)) | ((c1 < -tol) & (c2 > tol)))
    return ok


def shortest_path(start: Sequence[float], target: Sequence[float], obstacles: Sequence[Mapping],
                  reduced: bool = True) -> tuple[bool, float, list]:
    """L*: (path exists, length in m, waypoints) of the shortest path from ``start`` to
    ``target`` (x, y) for a point that may touch but not enter the physical obstacles.

    Visibility graph: nodes are start, target and every obstacle vertex not strictly inside
    another obstacle; an edge joins two nodes when the segment between them meets no obstacle's
    interior (shapely: it intersects the polygon only where it ``touches`` it); Dijkstra
    (scipy.sparse.csgraph) on Euclidean lengths. The shortest path among polygons runs through
    their vertices (Lozano-Perez & Wesley 1979), so this is exact for polygons. The path is not
    confined to a field: the vehicle is not either.

    ``reduced`` (default) keeps only the edges whose line supports the polygon at each polygon
    vertex it ends in (the reduced visibility graph, LaValle, Planning Algorithms, 2006, Sec.
    6.2.4): a shortest path bends only around obstacle corners it wraps, so every edge it uses
    has that property and the length is the same; the shapely test runs on far fewer segments.
    ``reduced=False`` is the full graph (the tests compare the two)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    s = (float(start[0]), float(start[1]))
    g = (float(target[0]), float(target[1]))
    if graph_nodes(obstacles) > MAX_GRAPH_NODES:
        raise ConfigError("obstacles", f"<{graph_nodes(obstacles)} vertices>",
                          f"at most {MAX_GRAPH_NODES} vertices for L* (a circle counts {CIRCLE_SIDES})")
    polys = [_blocking_polygon(o) for o in obstacles]
    if not polys:
        return True, math.hypot(g[0] - s[0], g[1] - s[1]), [s, g]
    pts = [s, g]
    prev, nxt = [-1, -1], [-1, -1]
    for P in polys:
        ring = list(P.exterior.coords)[:-1]
        k0, m = len(pts), len(ring)
        pts.extend(ring)
        prev.extend(k0 + (j - 1) % m for j in range(m))
        nxt.extend(k0 + (j + 1) % m for j in range(m))
    pts = np.asarray(pts, dtype=float)
    prev, nxt = np.asarray(prev), np.asarray(nxt)
    tree = shapely.STRtree(polys)
    # drop vertices strictly inside some obstacle (overlapping obstacles)
    inside = tree.query(shapely.points(pts), predicate="contains_properly")
    keep = np.ones(len(pts), dtype=bool)
    keep[inside[0]] = False
    if not keep[0] or not keep[1]:
        return False, math.inf, []
    idx = np.flatnonzero(keep)
    ii, jj = np.triu_indices(len(idx), k=1)
    a, b = idx[ii], idx[jj]
    if reduced:
        keep_edge = _supporting(pts, a, b, prev, nxt)
        a, b = a[keep_edge], b[keep_edge]
    segs = shapely.linestrings(np.stack([pts[a], pts[b]], axis=1))
    seg_i, poly_j = tree.query(segs, predicate="intersects")
    blocked = np.zeros(len(segs), dtype=bool)
    if len(seg_i):
        polys_arr = np.asarray(polys, dtype=object)
        hit = ~shapely.touches(segs[seg_i], polys_arr[poly_j])
        blocked[seg_i[hit]] = True
    ok = ~blocked
    w = np.hypot(*(pts[b[ok]] - pts[a[ok]]).T)
    n = len(pts)
    graph = csr_matrix((np.r_[w, w], (np.r_[a[ok], b[ok]], np.r_[b[ok], a[ok]])), shape=(n, n))
    dist, pred = dijkstra(graph, directed=True, indices=0, return_predecessors=True)
    if not math.isfinite(dist[1]):
        return False, math.inf, []
    path, k = [], 1
    while k >= 0:
        path.append((float(pts[k, 0]), float(pts[k, 1])))
        k = pred[k]
    return True, float(dist[1]), path[::-1]


# ----------------------------------------------------------------------------------------
# Generator
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GeneratorSpec:
    """What a generated set looks like (the ``benchmark.generator`` config section).

    seed: integer; n_scenarios; field: (width, height) m, the obstacles lie inside it;
    levels: target coverage fractions of the field (``level_kind="coverage"``) or numbers of
    obstacles (``"count"``), scenario i gets level i mod len(levels); size: (min, max) of an
    obstacle's area-equivalent radius sqrt(area / pi) (m); p_rectangle: probability that an
    obstacle is a rectangle (else a random convex polygon); aspect: (min, max) rectangle aspect
    ratio (log-uniform); polygon_vertices: (min, max) number of points whose convex hull makes a
    random polygon; min_gap: least distance between two obstacles (m); margin: start and target
    lie at least this far from the field's edge (m); start_strip: width (m) of the strips along
    the left (start) and right (target) edges where they are drawn; heading: ``uniform`` (psi0 in
    (-pi, pi]) or ``toward_target`` (plus a uniform jitter in [-heading_jitter, heading_jitter]
    rad); safety_margin: the physical shape grown by this much (m) is one safety predicate;
    model_margin: start and target must also satisfy d_e > R_o (1 + model_margin) for every
    model of every construction in use (blfmpc.pipeline.benchmark passes those predicates; a start
    just outside a safety boundary sits where the barrier's push is steepest);
    max_attempts: obstacle draws per scenario before it is redrawn; max_redraws.
    """

    seed: int
    n_scenarios: int
    field: tuple
    level_kind: str
    levels: tuple
    size: tuple
    p_rectangle: float
    aspect: tuple
    polygon_vertices: tuple
    min_gap: float
    margin: float
    start_strip: float
    heading: str
    heading_jitter: float
    safety_margin: float
    model_margin: float
    max_attempts: int
    max_redraws: int

    @classmethod
    def from_config(cls, section: Mapping, key: str = "benchmark.generator") -> "GeneratorSpec":
        require_keys(key, section, cls.__dataclass_fields__)
        g = dict(section)

        def integer(name, lo):
            v = g[name]
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(f"{key}.{name}", v, "must be an integer")
            if v < lo:
                raise ConfigError(f"{key}.{name}", v, f"must be >= {lo}")
            return v

        def bounded(name, lo, hi):
            v = integer(name, lo)
            if v > hi:
                raise ConfigError(f"{key}.{name}", v, f"must be <= {hi}")
            return v

        def pair(name, positive=True, lo_le_hi=True):
            v = g[name]
            vals = _vec(f"{key}.{name}", v, 2, "[min, max]")
            if positive and min(vals) <= 0:
                raise ConfigError(f"{key}.{name}", v, "must be > 0")
            if lo_le_hi and vals[0] > vals[1]:
                raise ConfigError(f"{key}.{name}", v, "needs min <= max")
            return tuple(vals)

        seed = integer("seed", 0)
        n = integer("n_scenarios", 1)
        if n > MAX_SCENARIOS:
            raise ConfigError(f"{key}.n_scenarios", n, f"must be <= {MAX_SCENARIOS}")
        fld = pair("field", lo_le_hi=False)
        if g["level_kind"] not in ("coverage", "count"):
            raise ConfigError(f"{key}.level_kind", g["level_kind"], "must be one of coverage, count")
        levels = g["levels"]
        if not isinstance(levels, (list, tuple)) or not levels:
            raise ConfigError(f"{key}.levels", levels, "must be a non-empty list")
        lv = []
        for i, v in enumerate(levels):
            if g["level_kind"] == "coverage":
                x = _num(f"{key}.levels[{i}]", v)
                if not 0.0 <= x < 0.6:
                    raise ConfigError(f"{key}.levels[{i}]", v, "a coverage fraction must be in [0, 0.6)")
            else:
                if isinstance(v, bool) or not isinstance(v, int) or v < 0 or v > MAX_OBSTACLES:
                    raise ConfigError(f"{key}.levels[{i}]", v, f"an obstacle count must be an integer in [0, {MAX_OBSTACLES}]")
                x = v
            lv.append(x)
        size = pair("size")
        p_rect = _num(f"{key}.p_rectangle", g["p_rectangle"])
        if not 0.0 <= p_rect <= 1.0:
            raise ConfigError(f"{key}.p_rectangle", g["p_rectangle"], "must be in [0, 1]")
        aspect = pair("aspect")
        if aspect[0] < 1.0:
            raise ConfigError(f"{key}.aspect", g["aspect"], "must be >= 1")
        pv = g["polygon_vertices"]
        if (not isinstance(pv, (list, tuple)) or len(pv) != 2 or any(isinstance(v, bool) or not isinstance(v, int) for v in pv)
                or pv[0] < 3 or pv[0] > pv[1] or pv[1] > 100):
            raise ConfigError(f"{key}.polygon_vertices", pv, "must be [min, max] integers with 3 <= min <= max <= 100")
        gap = _num(f"{key}.min_gap", g["min_gap"])
        margin = _num(f"{key}.margin", g["margin"])
        strip = _positive(f"{key}.start_strip", g["start_strip"])
        if gap < 0 or margin < 0:
            raise ConfigError(f"{key}.min_gap" if gap < 0 else f"{key}.margin", min(gap, margin), "must be >= 0")
        if 2 * (margin + strip) >= fld[0] or 2 * margin >= fld[1]:
            raise ConfigError(f"{key}.field", g["field"], "too small for the margin and start strips")
        if g["heading"] not in ("uniform", "toward_target"):
            raise ConfigError(f"{key}.heading", g["heading"], "must be one of uniform, toward_target")
        jit = _num(f"{key}.heading_jitter", g["heading_jitter"])
        if jit < 0:
            raise ConfigError(f"{key}.heading_jitter", jit, "must be >= 0")
        sm = _num(f"{key}.safety_margin", g["safety_margin"])
        if sm < 0:
            raise ConfigError(f"{key}.safety_margin", sm, "must be >= 0")
        mm = _num(f"{key}.model_margin", g["model_margin"])
        if mm < 0:
            raise ConfigError(f"{key}.model_margin", mm, "must be >= 0")
        return cls(seed, n, fld, g["level_kind"], tuple(lv), size, p_rect, aspect, tuple(pv), gap, margin, strip,
                   g["heading"], jit, sm, mm, bounded("max_attempts", 1, 10 ** 6), bounded("max_redraws", 0, 10 ** 4))


def scenario_rng(seed: int, index: int) -> np.random.Generator:
    """The random stream of scenario ``index`` of the set seeded ``seed`` (independent of chunking)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def random_rectangle(rng: np.random.Generator, center, area: float, aspect_range) -> list[list[float]]:
    """A rectangle of the given area, a log-uniform aspect ratio and a uniform rotation in [0, pi)."""
    ar = math.exp(rng.uniform(math.log(aspect_range[0]), math.log(aspect_range[1])))
    w = math.sqrt(area * ar)   # long side
    h = area / w
    th = rng.uniform(0.0, math.pi)
    c, s = math.cos(th), math.sin(th)
    corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    return [[center[0] + c * x - s * y, center[1] + s * x + c * y] for x, y in corners]


def random_convex_polygon(rng: np.random.Generator, center, area: float, n_range) -> list[list[float]]:
    """The convex hull of n points (n uniform in n_range) at uniform angles on a random ellipse
    (axis ratio in [1, 2], random rotation) with radial jitter, scaled to ``area``."""
    n = int(rng.integers(n_range[0], n_range[1] + 1))
    for _ in range(100):
        ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        rad = rng.uniform(0.6, 1.0, n)
        q = rng.uniform(1.0, 2.0)
        pts = np.c_[q * rad * np.cos(ang), rad * np.sin(ang)]
        hull = shapely.convex_hull(shapely.multipoints(pts))
        if isinstance(hull, Polygon) and hull.area > 1e-6 and len(hull.exterior.coords) >= 4:
            break
    else:  # pragma: no cover - astronomically unlikely
        hull = Polygon([(1, 0), (0, 1), (-1, 0)])
    th = rng.uniform(0.0, math.pi)
    k = math.sqrt(area / hull.area)
    c, s = math.cos(th), math.sin(th)
    xy = np.asarray(hull.exterior.coords)[:-1] * k
    return [[center[0] + c * x - s * y, center[1] + s * x + c * y] for x, y in xy]


def default_predicates(safety_margin: float) -> list[SafetyPredicate]:
    """The model-free safety sets of the rejection rule: the physical shape grown by
    ``safety_margin`` and the smallest enclosing circle. blfmpc.pipeline.benchmark adds one
    predicate per construction in use (the models' own d_e, bench_run.safety_predicate)."""
    return [inflated_physical(safety_margin), min_circle_safety()]


def generate_scenario(spec: GeneratorSpec, index: int, predicates: Sequence[SafetyPredicate] | None = None) -> dict:
    """Scenario ``index`` of the set ``spec`` (deterministic in (spec, index)).

    Start in the left strip, target in the right strip; obstacles drawn one at a time (centre
    uniform in the field, area-equivalent radius uniform in ``size``, rectangle or convex
    polygon) and kept when inside the field, at least ``min_gap`` from the others and with
    start and target outside their safety sets (``predicates``); drawing stops when the
    coverage (sum of areas / field area) reaches the level or the count is met. After
    ``max_attempts`` draws without reaching it the scenario is redrawn from start; after
    ``max_redraws`` redraws it is a ConfigError (the level cannot be met)."""
    preds = default_predicates(spec.safety_margin) if predicates is None else list(predicates)
    rng = scenario_rng(spec.seed, index)
    level = spec.levels[index % len(spec.levels)]
    W, H = spec.field
    box = shapely.box(0.0, 0.0, W, H)
    m, strip = spec.margin, spec.start_strip
    for _redraw in range(spec.max_redraws + 1):
        start = [rng.uniform(m, m + strip), rng.uniform(m, H - m)]
        target = [rng.uniform(W - m - strip, W - m), rng.uniform(m, H - m)]
        if spec.heading == "uniform":
            psi = rng.uniform(-math.pi, math.pi)
        else:
            psi = math.atan2(target[1] - start[1], target[0] - start[0]) + rng.uniform(-spec.heading_jitter, spec.heading_jitter)
            psi = math.remainder(psi, 2.0 * math.pi)
        obstacles: list[dict] = []
        geoms: list = []
        covered = 0.0

        def done() -> bool:
            return covered >= level * W * H if spec.level_kind == "coverage" else len(obstacles) >= level

        attempts = 0
        while not done() and attempts < spec.max_attempts:
            attempts += 1
            r_eq = rng.uniform(*spec.size)
            area = math.pi * r_eq * r_eq
            center = (rng.uniform(0.0, W), rng.uniform(0.0, H))
            if rng.uniform() < spec.p_rectangle:
                o = {"type": "polygon", "vertices": random_rectangle(rng, center, area, spec.aspect)}
            else:
                o = {"type": "polygon", "vertices": random_convex_polygon(rng, center, area, spec.polygon_vertices)}
            g = Polygon(o["vertices"])
            if not box.contains(g):
                continue
            if geoms and float(np.min(shapely.distance(np.asarray(geoms, dtype=object), g))) < spec.min_gap:
                continue
            if any(pred(o, p) for pred in preds for p in (start, target)):
                continue
            obstacles.append(o)
            geoms.append(g)
            covered += g.area
            if len(obstacles) >= MAX_OBSTACLES and not done():
                raise ConfigError("benchmark.generator.levels", level, f"scenario {index}: needs more than "
                                  f"{MAX_OBSTACLES} obstacles (raise benchmark.generator.size)")
        if done():
            break
    else:
        raise ConfigError("benchmark.generator.levels", level,
                          f"scenario {index}: cannot be met in {spec.max_attempts} draws x {spec.max_redraws + 1} redraws "
                          f"(field {W:g} x {H:g} m, min_gap {spec.min_gap:g} m)")
    exists, length, _ = shortest_path(start, target, obstacles)
    r6 = lambda v: round(float(v), 6)  # noqa: E731 - 1 um: what the JSON keeps
    scen = {"id": f"s{index:05d}", "start": [r6(start[0]), r6(start[1]), r6(psi)], "target": [r6(target[0]), r6(target[1])],
            "obstacles": [{"type": "polygon", "vertices": [[r6(x), r6(y)] for x, y in o["vertices"]]} for o in obstacles],
            "meta": {"index": index, "level": level, "level_kind": spec.level_kind,
                     "coverage": r6(covered / (W * H)), "path_exists": bool(exists),
                     "L_star": r6(length) if exists else None}}
    return scen


def generate(spec: GeneratorSpec, indices: Iterable[int] | None = None,
             predicates: Sequence[SafetyPredicate] | None = None) -> Iterator[dict]:
    """Scenarios ``indices`` (default all) of the set, one at a time (memory flat)."""
    for i in (range(spec.n_scenarios) if indices is None else indices):
        yield generate_scenario(spec, i, predicates)
