"""Issue 21: the roadmap remedy (``field.escape=roadmap``, blfmpc.guidance.escape): a route planned
around the models' safety sets and a sub-goal that moves along it.

- `safety_polygons` contains every point within ``margin`` of each safety ellipse d_e <= R_o
  (boundary samples of Eq. (3) at d_e = R_o, over generated ellipses), and is no bigger than the
  circumscribed polygon's factor allows;
- `plan_route` around one circle gives the analytic tangent-arc-tangent length of the grown
  circle (within the polygon's factor), crosses no planning polygon's interior, moves with a
  translation of the whole scene, joins a start or target inside the sets to the nearest point
  outside their union, and returns None when the sets close every way;
- `route_lookahead`: on a straight route Q is the projection plus the look-ahead; the projection
  never runs back and does not jump to a later leg that passes close by; at the end Q is P_T;
- the state machine: an episode follows its route and ends when the sub-goal reaches P_T; with no
  route it is a vortex episode (counted); the config keys are refused where they are unread and
  required where they are read, and are out of the recorded view while unset.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from blfmpc.errors import ConfigError
from blfmpc.geometry.obstacles import EllipseModel, ObstacleSet, elliptic_measure
from blfmpc.guidance.escape import (ROADMAP_SIDES, EscapeState, _outside, plan_route, route_lookahead,
                                    safety_polygons)
from blfmpc.pipeline.config import compose, library_params, recorded_view
from paper import P

ESC = replace(P["escape"], plan_margin=0.3, plan_lookahead=2.0)


def _circle(c, r, R=1.0):
    return EllipseModel(c, ((1.0 / r ** 2, 0.0), (0.0, 1.0 / r ** 2)), R=R, K=1.0, sigma=1.0)


# ----------------------------------------------------------------------------------------
# safety_polygons
# ----------------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(a=st.floats(0.3, 4.0), b=st.floats(0.3, 4.0), angle=st.floats(-3.2, 3.2), R=st.floats(0.5, 2.0),
       margin=st.sampled_from([0.0, 0.25, 1.0]))
def test_safety_polygon_holds_every_point_within_margin_of_the_safety_set(a, b, angle, R, margin):
    m = EllipseModel.from_axes((1.5, -2.0), a, b, angle, R=R, K=1.0, sigma=1.0)
    obs = ObstacleSet.of([m])
    poly = safety_polygons(obs, margin)[0]
    # boundary points of d_e = R_o (Eq. 3), from the shape matrix, not from the polygon's own axes
    w, V = np.linalg.eigh(np.asarray(m.A))
    u = np.linspace(0.0, 2.0 * math.pi, 721)
    pts = (V @ np.vstack([np.cos(u) * math.sqrt(R / w[0]), np.sin(u) * math.sqrt(R / w[1])])).T + m.center
    assert np.allclose(elliptic_measure(pts[:, 0], pts[:, 1], obs)[:, 0], R, rtol=1e-9)
    inner = shapely.points(pts)
    assert float(np.max(shapely.distance(poly, inner))) <= 1e-9   # inside or on the outline (tangent points)
    # every boundary point keeps at least `margin` from the polygon's outline
    assert float(np.min(shapely.distance(poly.exterior, inner))) >= margin - 1e-9
    # and the polygon is not much bigger than the true offset set (the ellipse, densely sampled,
    # grown by a round buffer): within 3 % in area for a 32-gon (2.3 % at a/b = 13)
    true = shapely.Polygon(pts).buffer(margin, quad_segs=64) if margin > 0.0 else shapely.Polygon(pts)
    assert poly.area <= 1.03 * true.area


# ----------------------------------------------------------------------------------------
# plan_route
# ----------------------------------------------------------------------------------------
def _around_circle(d: float, rho: float) -> float:
    """Shortest path between two points at distance d on opposite sides of a disc of radius rho
    centred on their midpoint: two tangents and the arc between their touching points."""
    h = d / 2.0
    tangent = math.sqrt(h * h - rho * rho)
    arc = math.pi - 2.0 * math.acos(rho / h)
    return 2.0 * tangent + rho * arc


@pytest.mark.parametrize("shift", [(0.0, 0.0), (37.5, -12.25)])
def test_route_round_one_circle_is_the_tangent_arc_tangent_length(shift):
    sx, sy = shift
    r, margin = 1.5, 0.3
    obs = ObstacleSet.of([_circle((sx, sy), r)])
    start, target = (sx - 5.0, sy), (sx + 5.0, sy)
    pts, cum = plan_route(start, target, obs, margin)
    L = float(cum[-1])
    exact = _around_circle(10.0, r + margin)
    k = 1.0 / math.cos(math.pi / ROADMAP_SIDES)
    assert exact - 1e-9 <= L <= _around_circle(10.0, (r + margin) * k) + 1e-9
    assert tuple(pts[0]) == start and tuple(pts[-1]) == target
    poly = safety_polygons(obs, margin)[0]
    line = shapely.LineString(pts)
    assert line.intersection(poly.buffer(-1e-7)).length == 0.0   # along edges at most, never inside
    assert float(line.distance(shapely.Point(sx, sy))) >= r + margin - 1e-9
    if shift != (0.0, 0.0):   # translation: the same route, moved
        p0, c0 = plan_route((-5.0, 0.0), (5.0, 0.0), ObstacleSet.of([_circle((0.0, 0.0), r)]), margin)
        assert np.allclose(pts - np.array(shift), p0, atol=1e-9) and np.allclose(cum, c0, atol=1e-9)


def test_a_start_or_target_inside_the_sets_is_joined_to_the_nearest_point_outside():
    obs = ObstacleSet.of([_circle((0.0, 0.0), 1.0), _circle((4.0, 0.0), 1.0)])
    margin = 0.3
    polys = safety_polygons(obs, margin)
    union = shapely.union_all(polys)
    start, target = (0.2, 0.1), (8.0, 0.0)
    pts, cum = plan_route(start, target, obs, margin)
    assert tuple(pts[0]) == start
    exit_ = shapely.Point(pts[1])
    # the first leg ends on the union's outline, at the distance of the nearest outline point
    assert float(union.boundary.distance(exit_)) <= 2e-6 and not union.contains_properly(exit_)
    assert float(cum[1]) == pytest.approx(float(union.boundary.distance(shapely.Point(start))), abs=2e-6)
    # from there on the route enters no set, and it bends round the right circle
    rest = shapely.LineString(pts[1:])
    assert all(rest.intersection(P.buffer(-1e-5)).length == 0.0 for P in polys)
    assert float(cum[-1]) > float(cum[1]) + 6.0
    # a target inside a set: the route ends with the leg in from the nearest outside point
    pts, cum = plan_route((-8.0, 0.0), (4.3, 0.2), obs, margin)
    assert tuple(pts[-1]) == (4.3, 0.2) and not union.contains_properly(shapely.Point(pts[-2]))
    assert float(cum[-1] - cum[-2]) == pytest.approx(
        float(union.boundary.distance(shapely.Point(4.3, 0.2))), abs=2e-6)


@settings(max_examples=60, deadline=None)
@given(angle=st.floats(0.2, 2.9), dx=st.floats(1.0, 5.0), dy=st.floats(-2.0, 2.0),
       u=st.floats(0.0, 1.0), v=st.floats(-1.0, 1.0))
def test_exit_point_of_overlapping_sets_is_outside_every_set(angle, dx, dy, u, v):
    """Two long crossing sets (the review's case: where their outlines cross, a step along q -> the
    nearest outline point can lead into the other set): the exit point lies outside both, at the
    distance of the union's outline from q (at least 1e-6 m further, at most 1e-5), and a route
    starts there."""
    m1 = EllipseModel.from_axes((0.0, 0.0), 4.0, 0.8, 0.0, R=1.0, K=1.0, sigma=1.0)
    m2 = EllipseModel.from_axes((dx, dy), 4.0, 0.8, angle, R=1.0, K=1.0, sigma=1.0)
    obs = ObstacleSet.of([m1, m2])
    polys = safety_polygons(obs, 0.6)
    union = shapely.union_all(polys)
    q = (4.0 * u, 0.8 * v)   # inside the first set (or on it)
    e = shapely.Point(_outside(q, union))
    assert not any(P.contains_properly(e) for P in polys)
    if union.contains_properly(shapely.Point(q)) and union.geom_type == "Polygon" and not union.interiors:
        d = union.boundary.distance(shapely.Point(q))   # at a crossing (a reflex corner) the grown outline is a bit farther
        assert d + 1e-6 - 1e-9 <= e.distance(shapely.Point(q)) <= d + 1e-5
    assert plan_route(q, (-20.0, 15.0), obs, 0.6) is not None   # far outside, reachable round the pair


def test_review_case_the_crossing_of_two_outlines():
    m1 = EllipseModel.from_axes((0.0, 0.0), 4.0, 0.8, 0.0, R=1.0, K=1.0, sigma=1.0)
    m2 = EllipseModel.from_axes((4.5, 1.5), 4.0, 0.8, math.radians(60.0), R=1.0, K=1.0, sigma=1.0)
    assert plan_route((1.8, -0.6), (-8.0, 5.0), ObstacleSet.of([m1, m2]), 0.6) is not None
    # the second review's case: q on the union's vertex where the outlines cross, which the union
    # does not hold properly but both polygons do by rounding (shortest_path would drop it)
    polys = safety_polygons(ObstacleSet.of([m1, m2]), 0.6)
    q = (2.7412172101396455, 1.195009749501681)
    e = shapely.Point(_outside(q, shapely.union_all(polys)))
    assert not any(P.contains_properly(e) for P in polys)
    assert plan_route(q, (-8.0, 5.0), ObstacleSet.of([m1, m2]), 0.6) is not None


def test_route_is_none_when_the_sets_close_every_way():
    # a ring of overlapping circles round the target: the target is in a hole of their union
    ring = [_circle((3.0 * math.cos(t), 3.0 * math.sin(t)), 1.5) for t in np.linspace(0, 2 * math.pi, 9)[:-1]]
    assert plan_route((10.0, 0.0), (0.0, 0.0), ObstacleSet.of(ring), 0.3) is None


# ----------------------------------------------------------------------------------------
# route_lookahead
# ----------------------------------------------------------------------------------------
@settings(max_examples=50, deadline=None)
@given(x=st.floats(0.0, 10.0), y=st.floats(-1.0, 1.0), ahead=st.floats(0.1, 3.0))
def test_lookahead_on_a_straight_route_is_the_projection_plus_the_distance(x, y, ahead):
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [10.0, 0.0]])
    cum = np.array([0.0, 4.0, 10.0])
    s, Q, at_end = route_lookahead(pts, cum, (x, y), max(x - ahead, 0.0), ahead)
    assert s == pytest.approx(x, abs=1e-12)
    assert at_end == (x + ahead >= 10.0)
    assert Q == pytest.approx((min(x + ahead, 10.0), 0.0), abs=1e-12)


def test_lookahead_never_runs_back_nor_jumps_to_a_nearby_later_leg():
    # a U: out along y = 0, back along y = 1.0 (length 10 + 1 + 10)
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 1.0], [0.0, 1.0]])
    cum = np.array([0.0, 10.0, 11.0, 21.0])
    # near x = 2, between the legs but nearer the return leg: still on the first leg
    s, Q, _ = route_lookahead(pts, cum, (2.0, 0.7), 1.5, 1.0)
    assert s == pytest.approx(2.0) and Q == pytest.approx((3.0, 0.0))
    # a vehicle pushed back keeps the progress it had
    s2, Q2, _ = route_lookahead(pts, cum, (1.0, 0.0), s, 1.0)
    assert s2 == s and Q2 == Q
    # round the corner the sub-goal follows the route
    s3, Q3, _ = route_lookahead(pts, cum, (10.2, 0.5), 9.8, 1.0)
    assert s3 == pytest.approx(10.5) and Q3 == pytest.approx((9.5, 1.0))
    s4, Q4, end = route_lookahead(pts, cum, (0.5, 1.0), 20.0, 1.0)
    assert end and Q4 == (0.0, 1.0) and s4 == pytest.approx(20.5)
    # the review's case: the return leg enters the window (s up to 11.5) and passes nearer p than
    # the first leg; the projection is taken on the part inside the window (here the corner leg)
    s5, Q5, _ = route_lookahead(pts, cum, (8.5, 0.8), 8.5, 1.5)
    assert s5 <= 11.0 and Q5[0] >= 9.5


# ----------------------------------------------------------------------------------------
# the state machine and the config
# ----------------------------------------------------------------------------------------
def _state(obs, target):
    centers = np.column_stack([obs.cx, obs.cy])
    return EscapeState("roadmap", replace(ESC, max_episode=100.0), target, 1.0, centers, 1.0, None, models=obs)


def test_an_episode_follows_its_route_and_ends_when_the_subgoal_is_the_target():
    obs = ObstacleSet.of([_circle((0.0, 0.0), 1.0)])
    target = (5.0, 0.0)
    s = _state(obs, target)
    g0, J0 = np.array([1.0, 0.0]), -np.eye(2)
    s._start(0.0, (-5.0, 0.0), np.array([25.0]), obs.R, 0.0)
    assert s.active and s.plans == 1 and s.plan_failures == 0
    g, _ = s.guide(0.01, (-5.0, 0.0), g0, J0, 0.0, np.array([25.0]), obs.R, True)
    # the attractive part points at the sub-goal 2 m along the route (off the axis, round the circle)
    Q = s.goal
    assert math.hypot(Q[0] + 5.0, Q[1]) == pytest.approx(2.0, abs=1e-9) and abs(Q[1]) > 0.1
    assert g == pytest.approx(g0 + 1.0 * (np.array(Q) - np.array(target)), abs=1e-12)
    # a vehicle on the route: the episode lasts until the sub-goal is P_T, then the field is the paper's
    pts, cum = s.route
    t, ends = 0.01, []
    for sk in np.arange(0.5, float(cum[-1]), 0.5):
        k = int(np.searchsorted(cum, sk, side="right")) - 1
        w = (sk - cum[k]) / (cum[k + 1] - cum[k])
        p = pts[k] + w * (pts[k + 1] - pts[k])
        t += 0.01
        g, _ = s.guide(t, p, g0, J0, 0.0, np.array([9.0]), obs.R, True)
        ends.append((sk, s.active))
        if not s.active:
            break
    assert not s.active and np.array_equal(g, g0)
    assert ends[-1][0] >= float(cum[-1]) - 2.0 and all(on for _, on in ends[:-1])
    m = s.metrics(np.array([0.0, 0.01, 0.02]), np.ones(3))
    assert m["escape_plans"] == 1 and m["escape_plan_failures"] == 0
    assert m["escape_route_length_max"] > 10.0


def test_with_no_route_the_episode_is_the_vortex_one():
    ring = ObstacleSet.of([_circle((3.0 * math.cos(t), 3.0 * math.sin(t)), 1.5)
                           for t in np.linspace(0, 2 * math.pi, 9)[:-1]])
    s = _state(ring, (0.0, 0.0))
    d_e = elliptic_measure(10.0, 0.0, ring)
    s._start(0.0, (10.0, 0.0), d_e, ring.R, 0.0)
    assert s.active and s.route is None and s.plan_failures == 1 and s.sense in (1, -1)
    g, J = np.array([0.3, -0.2]), -np.eye(2)
    g2, _ = s.guide(0.01, (10.0, 0.0), g, J, 0.0, d_e, ring.R, True)
    rep = g - 1.0 * (np.array([0.0, 0.0]) - np.array([10.0, 0.0]))
    assert float(np.dot(g2 - g, rep)) == pytest.approx(0.0, abs=1e-12)   # the vortex term is normal to g_rep


def test_roadmap_config_keys_are_required_where_read_and_refused_elsewhere():
    with pytest.raises(ConfigError, match=r"escape\.plan_margin = None: must be set \(m\) for field\.escape=roadmap"):
        library_params(compose(["field.escape=roadmap", "escape.plan_lookahead=2.0"]))
    with pytest.raises(ConfigError, match=r"escape\.plan_lookahead = 2\.0: is read only by field\.escape=roadmap"):
        library_params(compose(["field.escape=vortex", "escape.plan_lookahead=2.0"]))
    with pytest.raises(ConfigError, match=r"escape\.plan_margin = -0\.1: "):
        library_params(compose(["field.escape=roadmap", "escape.plan_margin=-0.1", "escape.plan_lookahead=2.0"]))
    lib = library_params(compose(["field.escape=roadmap", "escape.plan_margin=0.5", "escape.plan_lookahead=2.0"]))
    assert lib["escape"].plan_margin == 0.5
    off = recorded_view(compose())["escape"]
    assert "plan_margin" not in off and "plan_lookahead" not in off
    on = recorded_view(compose(["field.escape=roadmap", "escape.plan_margin=0.5", "escape.plan_lookahead=2.0"]))
    assert on["escape"]["plan_margin"] == 0.5 and on["escape"]["plan_lookahead"] == 2.0


def test_state_refuses_missing_settings_and_models_and_resets_the_route():
    obs = ObstacleSet.of([_circle((0.0, 0.0), 1.0)])
    c = np.zeros((1, 2))
    with pytest.raises(ConfigError, match=r"escape\.plan_lookahead = None: must be set"):
        EscapeState("roadmap", replace(ESC, plan_lookahead=None), (5.0, 0.0), 1.0, c, 1.0, None, models=obs)
    with pytest.raises(ConfigError, match="needs the obstacle models"):
        EscapeState("roadmap", ESC, (5.0, 0.0), 1.0, c, 1.0, None)
    s = _state(obs, (5.0, 0.0))
    s._start(0.0, (-5.0, 0.0), np.array([25.0]), obs.R, 0.0)
    assert s.route is not None and s.goal is not None
    s.reset()
    assert s.route is None and s.plans == 0 and s.plan_failures == 0 and s.route_lengths == [] and not s.active


def test_a_route_no_longer_than_the_lookahead_gives_a_vortex_episode():
    """Its sub-goal would be P_T at once: the paper's field, which stalled (the review's case)."""
    obs = ObstacleSet.of([_circle((1.0, 3.0), 1.0)])
    s = _state(obs, (2.0, 0.0))     # 2 m to P_T, look-ahead 2 m
    d_e = elliptic_measure(0.0, 0.0, obs)
    s._start(0.0, (0.0, 0.0), d_e, obs.R, 0.0)
    assert s.active and s.route is None and s.plans == 1 and s.plan_failures == 1
    g = np.array([2.0, -0.5])
    g2, _ = s.guide(0.01, (0.0, 0.0), g, -np.eye(2), 0.0, d_e, obs.R, True)
    assert s.active and not np.array_equal(g2, g)


def test_roadmap_is_not_an_experiment_escapes_arm():
    with pytest.raises(ConfigError, match=r"experiment\.escapes\[1\] = 'roadmap': is not an experiment\.escapes arm"):
        from blfmpc.pipeline.config import build
        build(compose(["+exp=table5_escape", "experiment.escapes=[vortex,roadmap]"]))
