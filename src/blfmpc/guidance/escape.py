"""Beyond the paper: remedies for the local minima of the Gaussian BLF guidance field (issue 13).

The paper's guidance vector (Eq. 11) is g = g_att + g_rep with the attractive part
g_att = r_o (P_T - p) (Jacobian -r_o I) and the repulsive part g_rep = g - g_att (for the exact
reading, -grad of the barrier energy V_rep = sum_i (K_o,i / 2) E_i of Eq. 4). Where
g_att + g_rep = 0 away from P_T at a stable point the vehicle stops (Table 5). A remedy replaces
(g, J) by a modified vector and its Jacobian (for Eqs. 12-13) while an *episode* is active; an
episode is switched on only by a stall test that fires before the simulation's own stall stop,
so a run that never stalls is the paper's method bit for bit.

Remedies (``field.escape``):

* ``"vortex"``: g' = g + s lambda Rot(+90 deg) g_rep, a tangential (vortex) term built from the
  repulsive term, after the vortex fields of De Luca & Oriolo (1994), "Local incremental planning
  for nonholonomic mobile robots", Proc. IEEE ICRA; the sense s = +-1 is the shorter way around
  the nearest obstacle towards P_T. The added term is orthogonal to g_rep, i.e. tangent to the
  level sets of V_rep (exact reading): g_rep . g' = g_rep . g, so the guidance vector's component
  along grad V_rep is unchanged. That is all it guarantees: the vehicle moves along the
  normalised g', whose direction (and so the heading and speed that follow it) the term changes,
  so the total V and V_rep along the path can rise during an episode (on Table 5 V ends above
  min K_o; claim metrics vortex_V_*), and no Theorem 1 bound covers an episode. An episode ends when the vehicle is ``release``
  metres closer to P_T than where it stalled (the leave rule of the Bug algorithms, Lumelsky &
  Stepanov (1987), "Path-planning strategies for a point mobile automaton moving amidst unknown
  obstacles of arbitrary shape", Algorithmica 2) or after ``max_episode`` s.
* ``"random_walk"``: the attractive part is pointed at a random sub-goal Q = p_stall + rho u,
  u uniform on the circle from a seeded generator, g' = r_o (Q - p) + g_rep (same Jacobian),
  after the random walks that the randomized path planner uses to leave local minima
  (Barraquand & Latombe (1991), "Robot motion planning: a distributed representation
  approach", Int. J. Robotics Research 10(6)). Theirs are discrete random walks on a grid
  potential with backtracking; ours is one continuous, guided move (the paper's field pointed at
  Q, walk_radius = 6 m away by default) per episode, with no grid and no backtracking. During a walk the field is the paper's field for
  the target Q, so for the exact reading Theorem 1 holds for V_Q = (r_o/2)|Q - p|^2 + V_rep:
  V_Q never increases, and V_Q(p_stall) < min_i K_o,i / 2 certifies no collision in the walk.
* ``"roadmap"`` (issue 21): the attractive part is pointed at a sub-goal Q that moves along a
  route planned, at the episode's start, from p to P_T around the models' safety sets: the
  shortest path of the visibility graph (``blfmpc.geometry.scenarios.shortest_path``) of each
  model's safety ellipse d_e <= R_o as its circumscribed ROADMAP_SIDES-gon, offset outward by
  ``plan_margin`` m. Q lies ``plan_lookahead`` m of route ahead of the vehicle's projection on
  the route (`route_lookahead`), the look-ahead point of line-of-sight path following (Fossen
  (2011), Handbook of Marine Craft Hydrodynamics and Motion Control, Wiley, Sec. 10.3.2; adapted:
  the distance is arc length along the whole route, with no circle of acceptance), and
  g' = r_o (Q - p) + g_rep as for the walk: the repulsive part, the barrier, is kept. A global
  planner that hands sub-goals to a local potential field is the hybrid of Krogh & Thorpe (1986),
  "Integrated path planning and dynamic steering control for autonomous vehicles", Proc. IEEE
  ICRA. The episode ends when Q reaches P_T (the last leg is the paper's field again), when the
  remedied field stalls, or after ``max_episode`` s. The planner reads only the models (what the
  method believes), never the world's shapes. When no route exists in the models (their safety
  sets close every way), or the route is no longer than the look-ahead (its sub-goal would be P_T
  at once, the paper's field that stalled), the episode is the vortex one (counted in
  ``escape_plan_failures``).
  This remedy makes the method a global one: it needs the whole map of models at the stall, and
  no Theorem 1 bound covers an episode.

Switching is bounded by construction: at most ``max_activations`` episodes, each at least one
dwell apart, so at most 2 * max_activations switches per run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from blfmpc.errors import ConfigError, require_choice, require_length, require_nonnegative, require_positive

ESCAPES = ("none", "vortex", "random_walk", "roadmap")
ROADMAP_SIDES = 32  # a safety ellipse becomes a circumscribed 32-gon (tangents at equally spaced eccentric angles) for the route planner

WALK_CERT_FRACTION = 0.99  # a walk's radius stays below the no-collision certificate's bound by 1 %


@dataclass(frozen=True)
class EscapeParams:
    """Parameters of the stall trigger and the remedies (conf/config.yaml, section ``escape``).

    stall_speed (m/s), stall_guidance (|g| of Eq. 11), dwell (s): the trigger, the simulation's
    stall test with a shorter dwell (must be < sim.stall_dwell to fire first); rest_radius (m):
    no trigger within this distance of the field's rest point next to P_T (the intended
    equilibrium); max_activations: episodes per run; max_episode (s): longest episode;
    vortex_gain (lambda), release (m): the vortex term's gain and the progress towards P_T that
    ends a vortex episode; walk_radius (rho, m), walk_reach (m): the random sub-goal's distance
    and how close to it a walk ends; seed: the random walk's generator seed.

    trap_radius (m, None = off, issue 21): the trigger's guidance test becomes |J^-1 g| <
    trap_radius, the Newton estimate of the distance to the field's equilibrium (`newton_distance`),
    instead of |g| < stall_guidance. A hull that stops and turns in place at a local minimum stays
    a few mm from it, where the stiff field (Jacobian eigenvalues -15 and -34 1/s at Table 5's
    trap) keeps |g| ten times above stall_guidance, so the |g| test never fires; a distance in
    metres does not depend on the field's stiffness.

    progress_window (s, None = off, issue 21): a second trigger, for a vehicle that does not stall
    in a trap but circles or oscillates in it (the hull under a current, docs/marine.md): an
    episode starts when the best distance to P_T reached so far has improved by less than
    ``release`` over the last ``progress_window`` seconds (since the run's start or the last
    episode's end), unless the vehicle is within ``release`` of the rest point next to P_T
    (`progress_stalled`). The trap-situation test of potential-field navigation (Koren &
    Borenstein 1991, "Potential field methods and their inherent limitations for mobile robot
    navigation", IEEE ICRA) read as the Bug algorithms' progress measure, the best distance to
    the target (Lumelsky & Stepanov 1987, Algorithmica 2).

    plan_margin (m), plan_lookahead (m) (None = unset; both needed by ``"roadmap"`` only, issue
    21): how far outside the models' safety sets the planned route keeps, and how far along the
    route ahead of the vehicle the moving sub-goal lies (module docstring)."""

    stall_speed: float
    stall_guidance: float
    dwell: float
    rest_radius: float
    max_activations: int
    max_episode: float
    vortex_gain: float
    release: float
    walk_radius: float
    walk_reach: float
    seed: int
    trap_radius: Optional[float] = None
    progress_window: Optional[float] = None
    plan_margin: Optional[float] = None
    plan_lookahead: Optional[float] = None

    def __post_init__(self) -> None:
        for key in ("stall_speed", "stall_guidance", "dwell", "max_episode", "vortex_gain", "release",
                    "walk_radius", "walk_reach"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))
        object.__setattr__(self, "rest_radius", require_nonnegative("rest_radius", self.rest_radius))
        for key in ("max_activations", "seed"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, int) or val < 0:
                raise ConfigError(key, val, "must be an integer >= 0")
        if self.trap_radius is not None:
            object.__setattr__(self, "trap_radius", require_positive("trap_radius", self.trap_radius))
        if self.progress_window is not None:
            object.__setattr__(self, "progress_window", require_positive("progress_window", self.progress_window))
        if self.plan_margin is not None:
            object.__setattr__(self, "plan_margin", require_length("plan_margin", self.plan_margin, zero=True))
        if self.plan_lookahead is not None:
            object.__setattr__(self, "plan_lookahead", require_length("plan_lookahead", self.plan_lookahead))

    def check_remedy(self, kind: str) -> None:
        """The settings that only one remedy reads, against the remedy ``kind`` (``field.escape``):
        issue 21's triggers (trap_radius, progress_window) are refused without a remedy, the
        roadmap's plan_margin and plan_lookahead are refused with any other remedy and required
        by it (ConfigError naming the key, its value and the rule)."""
        if kind == "none":
            for key in ("trap_radius", "progress_window"):
                if getattr(self, key) is not None:
                    raise ConfigError(f"escape.{key}", getattr(self, key),
                                      "needs field.escape other than none (it is a trigger of the escape remedy)")
        for key in ("plan_margin", "plan_lookahead"):
            val = getattr(self, key)
            if kind != "roadmap" and val is not None:
                raise ConfigError(f"escape.{key}", val, "is read only by field.escape=roadmap (the route planner's setting)")
            if kind == "roadmap" and val is None:
                raise ConfigError(f"escape.{key}", None, "must be set (m) for field.escape=roadmap")


def check_escape(name: str) -> str:
    """``field.escape`` must name a remedy (or ``"none"``, the paper's method)."""
    require_choice("escape", name, ESCAPES)
    return name


# ----------------------------------------------------------------------------------------
# Pure functions: pieces of the field in, modified guidance vector and Jacobian out
# ----------------------------------------------------------------------------------------
def split(g: np.ndarray, J: np.ndarray, target, p, r_o: float):
    """Eq. (11) split into its attractive part g_att = r_o (P_T - p), J_att = -r_o I, and the
    repulsive rest g_rep = g - g_att, J_rep = J - J_att. Returns (g_att, J_att, g_rep, J_rep)."""
    ax, ay = r_o * (float(target[0]) - float(p[0])), r_o * (float(target[1]) - float(p[1]))
    (j00, j01), (j10, j11) = J.tolist()
    gx, gy = g.tolist()
    return (np.array([ax, ay]), np.array([[-r_o, 0.0], [0.0, -r_o]]),
            np.array([gx - ax, gy - ay]), np.array([[j00 + r_o, j01], [j10, j11 + r_o]]))


def newton_distance(g, J) -> float:
    """|J^-1 g| (m): the length of one Newton step from p towards the field's equilibrium, i.e.
    the distance to it in the linearisation g(p + s) = g(p) + J s = 0 (inf where J is singular).
    The trigger's guidance test with ``trap_radius`` set (issue 21)."""
    (a, b), (c, d) = np.asarray(J, dtype=float).tolist()
    gx, gy = float(g[0]), float(g[1])
    det = a * d - b * c
    if det == 0.0 or not math.isfinite(det):
        return math.inf
    return math.hypot((d * gx - b * gy) / det, (a * gy - c * gx) / det)


def progress_stalled(history, t: float, window: float, need: float) -> bool:
    """True when ``history`` (the (time, best distance to P_T so far) samples of a run, oldest
    first, the newest at t) spans at least ``window`` s and the best distance fell by less than
    ``need`` m over the last ``window`` s: best(t - window) - best(t) < need, where best(t -
    window) is the last sample at or before t - window (issue 21, EscapeParams.progress_window)."""
    if not history or t - history[0][0] < window - 1e-9:
        return False
    ref = history[0][1]
    for ts, b in history:
        if ts > t - window + 1e-9:
            break
        ref = b
    return ref - history[-1][1] < need


def vortex(g_att, J_att, g_rep, J_rep, sense: int, gain: float):
    """The vortex remedy (De Luca & Oriolo 1994): g' = g_att + g_rep + s lambda Rot90 g_rep with
    J' = J_att + J_rep + s lambda Rot90 J_rep (Rot90 = [[0, -1], [1, 0]] is constant).
    Returns (g', J')."""
    k = float(sense) * gain
    (ax, ay), (rx, ry) = g_att.tolist(), g_rep.tolist()
    (a00, a01), (a10, a11) = J_att.tolist()
    (r00, r01), (r10, r11) = J_rep.tolist()
    g2 = np.array([ax + rx - k * ry, ay + ry + k * rx])
    J2 = np.array([[a00 + r00 - k * r10, a01 + r01 - k * r11], [a10 + r10 + k * r00, a11 + r11 + k * r01]])
    return g2, J2


def vortex_sense(p, target, center) -> int:
    """+1 (counter-clockwise) when P_T lies counter-clockwise of p as seen from the obstacle
    centre, -1 when clockwise: the shorter way round towards the target (+1 on a tie)."""
    ux, uy = p[0] - center[0], p[1] - center[1]
    wx, wy = target[0] - center[0], target[1] - center[1]
    return -1 if ux * wy - uy * wx < 0.0 else 1


def subgoal(g_att, J_att, g_rep, J_rep, target, goal, r_o: float):
    """The random-walk remedy (Barraquand & Latombe 1991) and the roadmap's moving sub-goal: the
    attractive part pointed at the sub-goal Q, g' = r_o (Q - p) + g_rep = g_att + r_o (Q - P_T) + g_rep; the Jacobian is
    unchanged (J_att = -r_o I for any target). Returns (g', J')."""
    (ax, ay), (rx, ry) = g_att.tolist(), g_rep.tolist()
    g2 = np.array([ax + rx + r_o * (float(goal[0]) - float(target[0])),
                   ay + ry + r_o * (float(goal[1]) - float(target[1]))])
    return g2, J_att + J_rep


def safety_polygons(obs, margin: float, sides: int = ROADMAP_SIDES) -> list:
    """The roadmap's obstacles: each model's safety set d_e <= R_o (an ellipse of semi-axes
    a sqrt(R_o), b sqrt(R_o) along ``theta``) as the polygon of ``sides`` tangents at equally
    spaced eccentric angles (it contains the ellipse: the affine image of the circumscribed
    regular polygon of the unit circle), offset outward by ``margin`` m with mitred corners
    (shapely ``buffer``; every point within ``margin`` of the set is inside). Returns shapely
    Polygons, one per model."""
    import shapely

    k = 1.0 / math.cos(math.pi / sides)
    u = 2.0 * math.pi * (np.arange(sides) + 0.5) / sides
    out = []
    for i in range(len(obs)):
        s = math.sqrt(float(obs.R[i]))
        a, b, th = float(obs.a[i]) * s * k, float(obs.b[i]) * s * k, float(obs.theta[i])
        x, y = a * np.cos(u), b * np.sin(u)
        c, sn = math.cos(th), math.sin(th)
        poly = shapely.Polygon(np.c_[float(obs.cx[i]) + c * x - sn * y, float(obs.cy[i]) + sn * x + c * y])
        out.append(poly.buffer(margin, join_style="mitre", mitre_limit=10.0) if margin > 0.0 else poly)
    return out


def _outside(q, union):
    """q itself when it lies outside ``union`` (a shapely geometry of the sets); else (inside or
    on its outline) the nearest point of the outline of the union with its holes filled, grown by 1e-6 m
    (a round buffer, so the point is outside every set, also where two outlines cross, and is not
    in an enclosed hole of the union, from which no route leads out)."""
    import shapely
    from shapely.ops import nearest_points

    pt = shapely.Point(float(q[0]), float(q[1]))
    if not union.intersects(pt):   # on an outline counts as inside: at a crossing the sets may hold it by rounding
        return (float(q[0]), float(q[1]))
    parts = getattr(union, "geoms", [union])
    filled = shapely.union_all([shapely.Polygon(g.exterior) for g in parts if g.geom_type == "Polygon"])
    b = nearest_points(filled.buffer(1e-6, quad_segs=16).boundary, pt)[0]
    return (b.x, b.y)


def plan_route(p, target, obs, margin: float):
    """The roadmap remedy's route from p to P_T: (waypoints, cumulative lengths) of the shortest
    visibility-graph path around `safety_polygons` (``blfmpc.geometry.scenarios.shortest_path``),
    or None when the models leave no way. A p or P_T inside the union of the sets is first
    joined to the nearest point outside it by a straight leg (`_outside`): a vehicle stalled in
    a trap lies inside the grown sets of the obstacles that form it, and the way out of the trap
    is the nearest way out of their union (Table 5: back out of the pocket); a target inside a
    hull-grown set is reached by the last leg, where the field's goal factor lowers the barrier."""
    import shapely
    from blfmpc.geometry.scenarios import shortest_path

    polys = safety_polygons(obs, margin)
    union = shapely.union_all(polys)
    s0, t0 = _outside(p, union), _outside(target, union)
    obstacles = [{"type": "polygon", "vertices": [list(c) for c in P.exterior.coords[:-1]]} for P in polys]
    ok, _, path = shortest_path(s0, t0, obstacles)
    if not ok:
        return None
    path = list(path)
    if s0 != (float(p[0]), float(p[1])):
        path.insert(0, (float(p[0]), float(p[1])))
    if t0 != (float(target[0]), float(target[1])):
        path.append((float(target[0]), float(target[1])))
    pts = np.asarray(path, dtype=float)
    cum = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    return pts, cum


def route_lookahead(pts: np.ndarray, cum: np.ndarray, p, s_prev: float, ahead: float):
    """Line-of-sight look-ahead on a polyline route (Fossen 2011, Sec. 10.3.2): the arc length s
    of p's projection on the route, searched only in [s_prev - ahead, s_prev + 2 ahead] so the
    projection neither jumps to a later leg that passes nearby nor runs back, never below
    s_prev; and the point Q at arc length min(s + ahead, route length). Returns (s, Q, at_end)
    with at_end when Q is the route's last point (P_T)."""
    px, py = float(p[0]), float(p[1])
    best, s_best = math.inf, s_prev
    lo, hi = s_prev - ahead, s_prev + 2.0 * ahead
    for k in range(len(pts) - 1):
        if cum[k + 1] < lo or cum[k] > hi:
            continue
        ax, ay = float(pts[k, 0]), float(pts[k, 1])
        dx, dy = float(pts[k + 1, 0]) - ax, float(pts[k + 1, 1]) - ay
        L2 = dx * dx + dy * dy
        leg = float(cum[k + 1]) - float(cum[k])
        # the part of the leg inside the window, then p's projection on that part
        w_lo = 0.0 if leg == 0.0 else max(0.0, (lo - float(cum[k])) / leg)
        w_hi = 1.0 if leg == 0.0 else min(1.0, (hi - float(cum[k])) / leg)
        w = w_lo if L2 == 0.0 else min(max(((px - ax) * dx + (py - ay) * dy) / L2, w_lo), w_hi)
        sk = float(cum[k]) + w * leg
        dist = math.hypot(ax + w * dx - px, ay + w * dy - py)
        if dist < best:
            best, s_best = dist, sk
    s = max(s_best, s_prev)
    total = float(cum[-1])
    sq = s + ahead
    if sq >= total:
        return s, (float(pts[-1, 0]), float(pts[-1, 1])), True
    k = int(np.searchsorted(cum, sq, side="right")) - 1
    w = (sq - float(cum[k])) / (float(cum[k + 1]) - float(cum[k]))
    return s, (float(pts[k, 0]) + w * (float(pts[k + 1, 0]) - float(pts[k, 0])),
               float(pts[k, 1]) + w * (float(pts[k + 1, 1]) - float(pts[k, 1]))), False


# ----------------------------------------------------------------------------------------
# The controller-owned state: trigger with dwell, episodes, bounded switching, checks
# ----------------------------------------------------------------------------------------
class EscapeState:
    """Switch-on/off logic and per-run checks for one remedy; the controller owns one and calls
    `guide` after ``field.evaluate`` and `observe_speed` with its speed command.

    ``kind`` in ESCAPES (not ``"none"``); ``rest_point``: the field's equilibrium next to P_T
    (``field.equilibrium_near`` from P_T) or None; ``centers``: (N, 2) obstacle centres (for the
    vortex sense); ``min_K``: min_i K_o,i (for the walk certificate)."""

    def __init__(self, kind: str, params: EscapeParams, target, r_o: float, centers, min_K: float,
                 rest_point=None, models=None):
        if kind not in ESCAPES or kind == "none":
            raise ConfigError("escape", kind, f"must be one of {', '.join(ESCAPES[1:])}")
        if kind == "roadmap":
            params.check_remedy(kind)
            if models is None:
                raise ConfigError("escape", kind, "needs the obstacle models to plan its route")
            from blfmpc.geometry.scenarios import MAX_GRAPH_NODES
            if 2 + ROADMAP_SIDES * len(models) > MAX_GRAPH_NODES:
                raise ConfigError("field.escape", kind, f"plans around at most {(MAX_GRAPH_NODES - 2) // ROADMAP_SIDES} "
                                                        f"models ({len(models)} given)")
        self.models = models
        self.kind = kind
        self.params = params
        self.target = (float(target[0]), float(target[1]))
        self.r_o = float(r_o)
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        self.min_K = float(min_K)
        self.rest_point = rest_point
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.params.seed)
        self.active = False
        self.activations = 0
        self.events: list[list[float]] = []     # [t, x, y, 1 on / 0 off]
        self._t_stall = None                    # first time of the current stall candidate
        self._v_prev = math.inf
        self._t_on = 0.0
        self._d_on = math.inf
        self.sense = 1
        self.goal = None
        self.max_cos = 0.0                      # vortex: max |cos(added term, g_rep)| while active
        self.walk_V0: list[float] = []          # walk: V_Q at each walk's start
        self.walk_max_dVQ = -math.inf           # walk: largest step increase of V_Q within a walk
        self._VQ_prev = None
        self._progress: list[list[float]] = []  # issue 21: [t, best distance to P_T] since the start or the last episode
        self.route = None                       # roadmap: (waypoints, cumulative lengths) of this episode, None = vortex
        self._s = 0.0                           # roadmap: arc length of the vehicle's projection on the route
        self.plans = 0                          # roadmap: routes planned
        self.plan_failures = 0                  # roadmap: vortex episodes in a route's place (no route, or one no longer than the look-ahead)
        self.route_lengths: list[float] = []

    def observe_speed(self, v: float) -> None:
        """The speed command of this step (the trigger reads the previous step's)."""
        self._v_prev = float(v)

    def _stalled(self, t: float, p, g, J, stable: bool) -> bool:
        P = self.params
        near_rest = (self.rest_point is not None and
                     math.hypot(p[0] - self.rest_point[0], p[1] - self.rest_point[1]) <= P.rest_radius)
        if P.trap_radius is None:
            close = math.hypot(float(g[0]), float(g[1])) < P.stall_guidance
        else:   # issue 21: distance to the equilibrium, not |g| (EscapeParams)
            close = newton_distance(g, J) < P.trap_radius
        if abs(self._v_prev) < P.stall_speed and close and stable and not near_rest:
            if self._t_stall is None:
                self._t_stall = t
            return t - self._t_stall >= P.dwell - 1e-9
        self._t_stall = None
        return False

    def _no_progress(self, t: float, p) -> bool:
        """Issue 21: the progress trigger (EscapeParams.progress_window); records this step."""
        P = self.params
        if P.progress_window is None:
            return False
        d = math.hypot(self.target[0] - p[0], self.target[1] - p[1])
        h = self._progress
        h.append([t, min(d, h[-1][1]) if h else d])
        while len(h) > 1 and h[1][0] <= t - P.progress_window + 1e-9:
            h.pop(0)
        if self.rest_point is not None and \
                math.hypot(p[0] - self.rest_point[0], p[1] - self.rest_point[1]) <= P.release:
            return False
        return progress_stalled(h, t, P.progress_window, P.release)

    def _switch(self, t, p, on: bool) -> None:
        self.active = on
        self._progress = []
        self.events.append([float(t), float(p[0]), float(p[1]), 1.0 if on else 0.0])
        self._t_stall = None
        self._VQ_prev = None

    def _start(self, t, p, d_e, R, V: float) -> None:
        self.activations += 1
        self._t_on = t
        self._d_on = math.hypot(self.target[0] - p[0], self.target[1] - p[1])
        if self.kind == "roadmap":
            self.route = plan_route(p, self.target, self.models, self.params.plan_margin)
            self._s = 0.0
            if self.route is not None:
                self.plans += 1
                self.route_lengths.append(float(self.route[1][-1]))
                if self._advance(p):   # no longer than the look-ahead: the sub-goal is P_T, the paper's field
                    self.route = None
            if self.route is None:
                self.plan_failures += 1
        if self.kind == "vortex" or (self.kind == "roadmap" and self.route is None):
            if len(self.centers):
                i = int(np.argmin(np.asarray(d_e) - np.asarray(R)))
                self.sense = vortex_sense(p, self.target, self.centers[i])
        elif self.kind == "random_walk":
            theta = float(self.rng.uniform(0.0, 2.0 * math.pi))
            V_rep = V - 0.5 * self.r_o * self._d_on ** 2
            # the largest rho with V_Q(p) = r_o rho^2 / 2 + V_rep < min K_o / 2 (the certificate)
            rho_cert = math.sqrt(max(self.min_K - 2.0 * V_rep, 0.0) / self.r_o)
            rho = min(self.params.walk_radius, WALK_CERT_FRACTION * rho_cert)
            self.goal = (p[0] + rho * math.cos(theta), p[1] + rho * math.sin(theta))
            self.walk_V0.append(float(V_rep + 0.5 * self.r_o * rho * rho))
        self._switch(t, p, True)

    def guide(self, t: float, p, g: np.ndarray, J: np.ndarray, V: float, d_e, R, stable: bool):
        """The guidance vector and Jacobian to steer with at time t and position p, given the
        paper's field there (g, J, V of Eqs. 4 and 11, d_e of Eq. 3, the obstacles' R_o, and
        whether J is a stable equilibrium's Jacobian). Returns (g, J) unchanged when inactive."""
        P = self.params
        out = None
        if self.active:
            at_end = self._advance(p) if self._follows_route else False
            out = self._apply(p, g, J)
            d = math.hypot(self.target[0] - p[0], self.target[1] - p[1])
            done = t - self._t_on >= P.max_episode
            if self._vortex_episode:
                done = done or d <= self._d_on - P.release
            elif self.kind == "roadmap":
                done = done or at_end
            else:
                done = done or math.hypot(self.goal[0] - p[0], self.goal[1] - p[1]) <= P.walk_reach
            if done:
                self._switch(t, p, False)
            elif self._stalled(t, p, out[0], out[1], True):
                # the remedied field stalls too: the vortex turns the other way, a walk or a
                # route ends (the paper's field resumes; a new stall starts a new episode)
                if self._vortex_episode:
                    self.sense = -self.sense
                    self._t_stall = None
                    out = self._apply(p, g, J)
                else:
                    self._switch(t, p, False)
        if not self.active and self.activations < P.max_activations \
                and (self._stalled(t, p, g, J, stable) or self._no_progress(t, p)):
            self._start(t, p, d_e, R, V)
            out = self._apply(p, g, J)
        if not self.active:
            return g, J
        self._check(p, g, out[0], V)
        return out

    @property
    def _follows_route(self) -> bool:
        return self.kind == "roadmap" and self.route is not None

    @property
    def _vortex_episode(self) -> bool:
        return self.kind == "vortex" or (self.kind == "roadmap" and self.route is None)

    def _advance(self, p) -> bool:
        """Roadmap: move the sub-goal along the route (`route_lookahead`); True once it is P_T."""
        self._s, self.goal, at_end = route_lookahead(self.route[0], self.route[1], p, self._s,
                                                     self.params.plan_lookahead)
        return at_end

    def _apply(self, p, g, J):
        parts = split(g, J, self.target, p, self.r_o)
        if self._vortex_episode:
            return vortex(*parts, self.sense, self.params.vortex_gain)
        return subgoal(*parts, self.target, self.goal, self.r_o)

    def _check(self, p, g, g2, V) -> None:
        """Record the remedy's guarantee quantities at an active step."""
        ex, ey = self.target[0] - p[0], self.target[1] - p[1]
        if self._follows_route:
            return
        if self._vortex_episode:
            rx, ry = float(g[0]) - self.r_o * ex, float(g[1]) - self.r_o * ey      # g_rep
            ax, ay = float(g2[0]) - float(g[0]), float(g2[1]) - float(g[1])        # added term
            na, nr = math.hypot(ax, ay), math.hypot(rx, ry)
            if na > 0.0 and nr > 0.0:
                self.max_cos = max(self.max_cos, abs(ax * rx + ay * ry) / (na * nr))
        else:
            qx, qy = self.goal[0] - p[0], self.goal[1] - p[1]
            VQ = V - 0.5 * self.r_o * (ex * ex + ey * ey) + 0.5 * self.r_o * (qx * qx + qy * qy)
            if self._VQ_prev is not None:
                self.walk_max_dVQ = max(self.walk_max_dVQ, VQ - self._VQ_prev)
            self._VQ_prev = VQ

    def metrics(self, t: np.ndarray, clearance: np.ndarray) -> dict:
        """Per-run checks (JSON-ready): activations, switches, active time (s), the events, the
        minimum clearance min_i (d_e,i - R_o,i) while active, and the remedy's guarantee:
        vortex -- max |cos| between the added term and g_rep (0 up to rounding); random walk --
        whether every walk started with V_Q < min K_o / 2 (no-collision certificate, exact
        reading) and the largest step increase of V_Q during a walk; roadmap -- routes planned,
        vortex episodes in their place (``escape_plan_failures``: no route, or one no longer than
        the look-ahead), the longest route (m), and the vortex's |cos| over those episodes."""
        t = np.asarray(t, dtype=float)
        active = np.zeros(len(t), dtype=bool)
        on = None
        for ev in self.events + [[math.inf, 0.0, 0.0, 0.0]]:
            if ev[3] == 1.0:
                on = ev[0]
            elif on is not None:
                active |= (t >= on - 1e-9) & (t < ev[0] - 1e-9)
                on = None
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
        clr = np.asarray(clearance, dtype=float)[active]
        out = {
            "escape": self.kind,
            "escape_activations": int(self.activations),
            "escape_switches": int(len(self.events)),
            "escape_switch_bound": int(2 * self.params.max_activations),
            "escape_active_time": float(np.count_nonzero(active[:-1]) * dt),
            "escape_clearance_active": float(clr.min()) if clr.size else None,
            "escape_events": [[round(v, 12) for v in ev] for ev in self.events],
        }
        if self.kind in ("vortex", "roadmap"):
            out["escape_vortex_max_cos"] = float(self.max_cos)
        if self.kind == "roadmap":
            out["escape_plans"] = int(self.plans)
            out["escape_plan_failures"] = int(self.plan_failures)
            out["escape_route_length_max"] = float(max(self.route_lengths)) if self.route_lengths else None
        elif self.kind == "random_walk":
            out["escape_walk_V0_max"] = float(max(self.walk_V0)) if self.walk_V0 else None
            out["escape_walk_certified"] = bool(all(v < 0.5 * self.min_K for v in self.walk_V0))
            out["escape_walk_max_dVQ"] = float(self.walk_max_dVQ) if math.isfinite(self.walk_max_dVQ) else None
        return out
