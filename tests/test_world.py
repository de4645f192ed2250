"""The physical world and the obstacle models built from it: rotated-ellipse d_e, gradient and
Hessian against finite differences, the field of a rotated model against finite differences,
the constructions (MVEE vs Section 3.1 on rectangles, MVEE containment and area on random convex
polygons, smallest circle vs a brute-force search), rotation invariance of a whole closed-loop
run, a toy controller registered from this file, and the bad-input errors."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from paper import OBSTACLE, SETTLE_TOL, paper_field, paper_mpc, paper_proposed, paper_sim, paper_speed

from blfmpc.guidance import controllers as C
from blfmpc.pipeline.config import build, compose
from blfmpc.errors import ConfigError
from blfmpc.guidance.field import FieldParams, guidance, potential
from blfmpc.sim.metrics import run_metrics
from blfmpc.geometry.obstacles import (CONSTRUCTIONS, EllipseModel, ObstacleSet, boundary_distance, build_models,
                              elliptic_measure, measure_gradient, measure_hessian, min_circle)
from blfmpc.plants import Unicycle
from blfmpc.sim.simulate import simulate
from blfmpc.geometry.world import Circle, ConvexPolygon, World, rectangle

R, K, SIG = OBSTACLE["R_o"], OBSTACLE["K_o"], OBSTACLE["sigma"]
angles = st.floats(-math.pi, math.pi, allow_nan=False)
coord = st.floats(-6.0, 6.0, allow_nan=False)
axis = st.floats(0.3, 3.0, allow_nan=False)


def _rotated(a, b, th, c=(1.0, -0.5)):
    return EllipseModel.from_axes(c, a, b, th, R=R, K=K, sigma=SIG)


# -- rotated ellipse: d_e, gradient, Hessian ---------------------------------------------------
@settings(max_examples=60, deadline=None, derandomize=True)
@given(a=axis, b=axis, th=angles, x=coord, y=coord)
def test_rotated_measure_matches_its_definition_and_finite_differences(a, b, th, x, y):
    m = _rotated(a, b, th)
    obs = ObstacleSet.of([m])
    # definition: the offset in the ellipse's own axes, (u/a)^2 + (v/b)^2
    dx, dy = x - m.center[0], y - m.center[1]
    u = math.cos(th) * dx + math.sin(th) * dy
    v = -math.sin(th) * dx + math.cos(th) * dy
    assert elliptic_measure(x, y, obs)[0] == pytest.approx((u / a) ** 2 + (v / b) ** 2, rel=1e-10, abs=1e-12)
    h = 1e-6
    f = lambda px, py: float(elliptic_measure(px, py, obs)[0])  # noqa: E731
    fd = np.array([(f(x + h, y) - f(x - h, y)) / (2 * h), (f(x, y + h) - f(x, y - h)) / (2 * h)])
    np.testing.assert_allclose(measure_gradient(x, y, obs)[0], fd, rtol=1e-6, atol=1e-6)
    g = lambda px, py: measure_gradient(px, py, obs)[0]  # noqa: E731
    fdH = np.column_stack([(g(x + h, y) - g(x - h, y)) / (2 * h), (g(x, y + h) - g(x, y - h)) / (2 * h)])
    np.testing.assert_allclose(measure_hessian(x, y, obs)[0], fdH, rtol=1e-6, atol=1e-6)


def test_measure_derivatives_vectorise_over_points_and_obstacles():
    obs = ObstacleSet.of([_rotated(2.0, 1.0, 0.3), _rotated(1.0, 0.5, -1.1, c=(3.0, 2.0))])
    x, y = np.linspace(-1, 1, 7), np.linspace(0, 2, 7)
    assert measure_gradient(x, y, obs).shape == (7, 2, 2)
    assert measure_hessian(x, y, obs).shape == (7, 2, 2, 2)
    np.testing.assert_allclose(measure_gradient(x, y, obs)[3, 1], measure_gradient(x[3], y[3], obs)[1])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(a=axis, b=axis, th=angles, x=coord, y=coord)
def test_rotated_field_is_minus_grad_V_with_the_right_jacobian(a, b, th, x, y):
    obs = ObstacleSet.of([_rotated(a, b, th)])
    assume(elliptic_measure(x, y, obs)[0] > 0.3)   # the Gaussian is astronomically steep deep inside
    fp = paper_field(reading="exact")
    tgt = (5.0, 6.0)
    g, J = guidance(x, y, tgt, obs, fp)
    h = 1e-6
    V = lambda px, py: float(potential(px, py, tgt, obs, fp))  # noqa: E731
    grad = np.array([(V(x + h, y) - V(x - h, y)) / (2 * h), (V(x, y + h) - V(x, y - h)) / (2 * h)])
    scale = 1.0 + float(np.abs(g).max())
    np.testing.assert_allclose(g, -grad, atol=1e-5 * scale)
    gp = lambda px, py: guidance(px, py, tgt, obs, fp)[0]  # noqa: E731
    fdJ = np.column_stack([(gp(x + h, y) - gp(x - h, y)) / (2 * h), (gp(x, y + h) - gp(x, y - h)) / (2 * h)])
    np.testing.assert_allclose(J, fdJ, atol=1e-4 * (1.0 + float(np.abs(J).max())))


def test_rotated_model_at_angle_zero_gives_the_axis_aligned_field():
    from blfmpc.geometry.obstacles import Ellipse

    ell = Ellipse((3.0, 3.0), 2.0, 1.0, R=R, K=K, sigma=SIG)
    # a tiny non-zero A12 forces the general path; it must agree with the axis-aligned one
    rot = _rotated(2.0, 1.0, 1e-12, c=(3.0, 3.0))
    for x, y in ((0.5, 0.2), (2.0, 4.5), (5.5, 3.1)):
        g0, J0 = guidance(x, y, (5.0, 6.0), ObstacleSet.of([ell]), paper_field())
        g1, J1 = guidance(x, y, (5.0, 6.0), ObstacleSet.of([rot]), paper_field())
        np.testing.assert_allclose(g1, g0, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(J1, J0, rtol=1e-9, atol=1e-9)


def test_rotated_boundary_distance_against_shapely():
    m = _rotated(2.0, 1.0, 0.6)
    A, B = m.semi_axes
    ring = shapely.affinity.rotate(shapely.affinity.scale(shapely.Point(m.center).buffer(1.0, quad_segs=512),
                                                          A, B, origin=m.center), 0.6, origin=m.center, use_radians=True)
    pts = [(4.0, 2.0), (-2.0, 1.0), (1.5, 2.5), (1.1, -0.4)]
    d = boundary_distance(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]), ObstacleSet.of([m]))[:, 0]
    for (px, py), di in zip(pts, d):
        ref = ring.exterior.distance(shapely.Point(px, py))
        assert abs(di) == pytest.approx(ref, abs=2e-4)
        assert (di < 0) == ring.contains(shapely.Point(px, py))


def test_printed_reading_with_a_rotated_model_is_a_config_error():
    obs = ObstacleSet.of([_rotated(2.0, 1.0, 0.5)])
    with pytest.raises(ConfigError, match=r"^field\.reading = 'printed': .*axis-aligned"):
        C.BaselineController((5.0, 6.0), obs, paper_field(reading="printed"), paper_speed(), C.BaselineParams(
            law="tanh", K_w=5.0, kp=5.0, ki=0.0, kd=0.0))


# -- constructions -------------------------------------------------------------------------------
@pytest.mark.parametrize("deg", [0.0, 30.0, 60.0, 90.0, -45.0, 137.0])
def test_mvee_equals_the_papers_sqrt2_ellipse_on_rectangles(deg):
    rect = rectangle((4.0, -1.0), 1.7, 0.6, math.radians(deg))
    from blfmpc.geometry.obstacles import mvee

    c, P = mvee(rect.array)   # the conic program (the construction itself uses the closed form on rectangles)
    m = CONSTRUCTIONS["mvee"](rect, R, K, SIG)
    p = CONSTRUCTIONS["paper"](rect, R, K, SIG)
    np.testing.assert_allclose(P * R, np.asarray(p.A), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(c, p.center, atol=1e-6)
    np.testing.assert_allclose(np.asarray(m.A), np.asarray(p.A), rtol=1e-12, atol=1e-12)
    # and the paper's construction is Section 3.1's: semi-axes sqrt(2) w, sqrt(2) h at d_e = R
    assert sorted(p.semi_axes) == pytest.approx(sorted((math.sqrt(2) * 1.7, math.sqrt(2) * 0.6)), rel=1e-12)


@st.composite
def convex_polygons(draw):
    n = draw(st.integers(3, 9))
    pts = draw(st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=n, max_size=n))
    hull = shapely.MultiPoint(pts).convex_hull
    assume(hull.geom_type == "Polygon" and hull.area > 0.05)
    verts = list(hull.exterior.coords)[:-1]
    assume(len(verts) >= 3)
    return ConvexPolygon(tuple(verts))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(poly=convex_polygons())
def test_mvee_of_a_convex_polygon_contains_it_and_beats_the_circle(poly):
    m = CONSTRUCTIONS["mvee"](poly, R, K, SIG)
    v = poly.array
    de = elliptic_measure(v[:, 0], v[:, 1], ObstacleSet.of([m]))[:, 0]
    assert np.all(de <= R * (1 + 1e-6))                       # every vertex inside d_e <= R
    A, B = m.semi_axes
    _, r = min_circle(poly)
    assert math.pi * A * B <= math.pi * r * r * (1 + 1e-6)    # no larger than the enclosing circle


safety_levels = st.floats(1e-3, 1e3, allow_nan=False)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(poly=convex_polygons(), R_o=safety_levels)
def test_mvee_model_measures_R_o_on_the_enclosing_ellipse_for_any_R_o(poly, R_o):
    """The model's safety boundary d_e = R_o is the MVEE itself, whatever R_o: d_e = R_o at
    points of the ellipse {(p - c)' P (p - c) = 1} that `mvee` returns, and the polygon's
    vertices lie in d_e <= R_o with the farthest on it (the MVEE touches the hull)."""
    from blfmpc.geometry.obstacles import mvee

    m = CONSTRUCTIONS["mvee"](poly, R_o, K, SIG)
    obs = ObstacleSet.of([m])
    c, P = mvee(poly.array)
    w, V = np.linalg.eigh(P)
    th = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
    ring = c + (V @ (np.stack([np.cos(th), np.sin(th)]) / np.sqrt(w)[:, None])).T
    np.testing.assert_allclose(elliptic_measure(ring[:, 0], ring[:, 1], obs)[:, 0], R_o, rtol=1e-9)
    de = elliptic_measure(poly.array[:, 0], poly.array[:, 1], obs)[:, 0]
    assert np.all(de <= R_o * (1 + 1e-6)) and de.max() == pytest.approx(R_o, rel=1e-5)


@pytest.mark.parametrize("R_o", [0.25, 1.0, 4.0])
def test_mvee_model_of_a_triangle_keeps_its_vertices_in_the_safety_set(R_o):
    """A triangle and R_o != 1: the vertices at d_e <= R_o (a model scaled by 1 / R_o instead
    of R_o puts them at R_o^2 times their right measure, outside the safety set for R_o < 1)."""
    tri = ConvexPolygon(((4.0, -0.8), (6.0, -0.6), (5.0, 1.0)))
    m = CONSTRUCTIONS["mvee"](tri, R_o, K, SIG)
    de = elliptic_measure(tri.array[:, 0], tri.array[:, 1], ObstacleSet.of([m]))[:, 0]
    assert de.max() == pytest.approx(R_o, rel=1e-6)


def _brute_min_circle(v):
    """Smallest enclosing circle by exhaustive search over circles through 2 or 3 vertices."""
    best = (None, math.inf)
    cands = []
    for p, q in itertools.combinations(v, 2):
        cands.append(((p + q) / 2, np.linalg.norm(p - q) / 2))
    for p, q, s in itertools.combinations(v, 3):
        M = 2 * np.array([q - p, s - p])
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        c = np.linalg.solve(M, np.array([q @ q - p @ p, s @ s - p @ p]))
        cands.append((c, np.linalg.norm(p - c)))
    for c, r in cands:
        if r < best[1] and np.all(np.linalg.norm(v - c, axis=1) <= r * (1 + 1e-12) + 1e-12):
            best = (c, r)
    return best


@settings(max_examples=25, deadline=None, derandomize=True)
@given(poly=convex_polygons())
def test_min_circle_matches_a_brute_force_search(poly):
    c, r = min_circle(poly)
    bc, br = _brute_min_circle(poly.array)
    assert r == pytest.approx(br, rel=1e-7)
    np.testing.assert_allclose(c, bc, atol=1e-6 * (1 + br))
    m = CONSTRUCTIONS["min_circle"](poly, R, K, SIG)
    assert m.semi_axes[0] == pytest.approx(r, rel=1e-12) and m.is_circle


def test_constructions_of_a_circle_are_the_circle():
    circ = Circle((1.0, 2.0), 0.8)
    for name in ("paper", "mvee", "min_circle"):
        m = CONSTRUCTIONS[name](circ, R, K, SIG)
        assert m.center == (1.0, 2.0) and m.semi_axes == pytest.approx((0.8, 0.8), rel=1e-12)


def test_paper_construction_rejects_a_non_rectangle():
    tri = ConvexPolygon(((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)))
    with pytest.raises(ConfigError, match="needs a rectangle"):
        CONSTRUCTIONS["paper"](tri, R, K, SIG)


# -- world -----------------------------------------------------------------------------------
def test_world_distance_inside_and_collides():
    w = World((0.0, 0.0, 0.0), (9.0, 9.0), (rectangle((4.0, 4.0), 1.0, 0.5, math.radians(30)), Circle((7.0, 1.0), 0.5)))
    x = np.array([4.0, 7.0, 7.0, 0.0])
    y = np.array([4.0, 1.7, 1.0, 0.0])
    d = w.distance(x, y)
    assert d[0] == 0.0 and d[2] == 0.0
    assert d[1] == pytest.approx(0.2, abs=1e-12)
    assert d[3] == pytest.approx(min(w.obstacles[0].geometry.distance(shapely.Point(0, 0)), math.hypot(7, 1) - 0.5))
    assert list(w.inside(x, y)) == [True, False, True, False]
    assert w.collides(4.0, 4.0) and not w.collides(7.0, 1.7) and w.collides(7.0, 1.7, radius=0.25)
    # half-plane fast path and exact distance agree near a corner
    corner = np.asarray(w.obstacles[0].vertices[0])
    p = corner + np.array([0.05, -0.3])
    assert w.collides(*p, radius=float(w.distance(*p)[0]) + 1e-9)
    assert not w.collides(*p, radius=float(w.distance(*p)[0]) - 1e-9)


@pytest.mark.parametrize("bad, match", [
    (((0, 0), (1, 0)), "at least 3 vertices"),
    (((0, 0), (2, 0), (1, 0.2), (2, 2), (0, 2)), "convex"),
    (((0, 0), (1, 1), (2, 2)), "zero area"),
    (((0, 0), (2, 2), (2, 0), (0, 2)), "intersects itself"),
    (((0, 0), (1, 0), (0, math.inf)), "finite"),
])
def test_bad_polygons_raise_one_line_errors(bad, match):
    with pytest.raises(ConfigError, match=match) as exc:
        ConvexPolygon(bad)
    assert "\n" not in str(exc.value)


def _table6_cfg(obstacle: dict, *over):
    cfg = compose(["+exp=table6", "output.write_figures=false", *over])
    cfg["experiment"]["cases"][0]["obstacles"] = [obstacle]
    return cfg


@pytest.mark.parametrize("obstacle, key, match", [
    ({"type": "polygon", "vertices": [[0, 0], [1, 0]]}, "experiment.cases[0].obstacles[0].vertices", "at least 3"),
    ({"type": "polygon", "vertices": [[3, 3], [5, 3], [4, 3.5], [5, 5], [3, 5]]},
     "experiment.cases[0].obstacles[0].vertices", "convex"),
    ({"type": "polygon", "vertices": [[3, 3], [4, 4], [5, 5]]}, "experiment.cases[0].obstacles[0].vertices", "zero area"),
    ({"type": "rectangle", "center": [4, 4], "half_width": 1.0, "half_height": 0.5, "angle_deg": float("nan")},
     "experiment.cases[0].obstacles[0].angle_deg", "finite"),
    ({"type": "rectangle", "center": [4, 4], "half_width": 1.0, "half_height": 0.5, "angle_deg": float("inf")},
     "experiment.cases[0].obstacles[0].angle_deg", "finite"),
    ({"type": "hexagon", "center": [4, 4]}, "experiment.cases[0].obstacles[0].type", "must be one of"),
    ({"type": "circle", "center": [4, 4]}, "experiment.cases[0].obstacles[0].radius", "required"),
])
def test_bad_config_obstacles_name_their_key(obstacle, key, match):
    with pytest.raises(ConfigError, match=match) as exc:
        build(_table6_cfg(obstacle))
    assert str(exc.value).startswith(f"{key} = ") and "\n" not in str(exc.value)


def test_printed_reading_with_a_rotated_rectangle_is_a_config_error():
    cfg = _table6_cfg({"type": "rectangle", "center": [4, 4], "half_width": 1.4, "half_height": 0.7,
                       "angle_deg": 30.0}, "field.reading=printed")
    with pytest.raises(ConfigError, match=r"^field\.reading = 'printed': .*axis-aligned"):
        build(cfg)


def test_config_shapes_become_world_and_models():
    cfg = _table6_cfg({"type": "rectangle", "center": [4, 4], "half_width": 1.4, "half_height": 0.7,
                       "angle_deg": 30.0}, "proposed.construction=mvee")
    runs, _ = build(cfg)
    prop, base = runs
    assert prop.world is base.world or prop.world == base.world
    assert prop.construction == "mvee" and base.construction == "min_circle"
    assert not prop.models.axis_aligned and base.models.a[0] == base.models.b[0]
    np.testing.assert_allclose(prop.models.theta[0] % math.pi, math.radians(30.0), atol=1e-6)


# -- rotation invariance of a whole run --------------------------------------------------------
def _run_world(world: World, construction="paper"):
    models = build_models(world, construction, OBSTACLE)
    ctl = C.ProposedController(world.target, models, paper_field(reading="exact"), paper_speed(), paper_proposed(),
                               paper_mpc())
    return simulate(world, Unicycle(), ctl, paper_sim())


@pytest.mark.slow
@pytest.mark.parametrize("deg", [30.0, 60.0, 200.0])
def test_rotating_a_scenario_rotates_its_trajectory(deg):
    base = World((0.0, 0.0, 0.0), (8.0, 8.0), (rectangle((4.0, 4.0), 2 / math.sqrt(2), 1 / math.sqrt(2)),))
    th = math.radians(deg)
    r0 = _run_world(base)
    r1 = _run_world(base.rotated(th, about=(1.0, 2.0)))
    assert r0.status == r1.status == "reached" and len(r0) == len(r1)
    c, s = math.cos(th), math.sin(th)
    x0, y0 = r0.data["x"] - 1.0, r0.data["y"] - 2.0
    np.testing.assert_allclose(r1.data["x"], 1.0 + c * x0 - s * y0, atol=1e-6)
    np.testing.assert_allclose(r1.data["y"], 2.0 + s * x0 + c * y0, atol=1e-6)
    np.testing.assert_allclose(r1.data["v"], r0.data["v"], atol=1e-6)
    np.testing.assert_allclose(r1.data["omega"], r0.data["omega"], atol=1e-6)


def test_translation_and_rotation_of_a_world_move_its_shapes():
    w = World((0.0, 0.0, 0.1), (8.0, 8.0), (rectangle((4.0, 4.0), 1.0, 0.5), Circle((6.0, 1.0), 0.3)))
    t = w.translated(1.0, -2.0)
    assert t.start == (1.0, -2.0, 0.1) and t.obstacles[1].center == (7.0, -1.0)
    r = w.rotated(math.pi / 2)
    assert r.start[2] == pytest.approx(0.1 + math.pi / 2)
    assert r.obstacles[1].center == pytest.approx((-1.0, 6.0))
    assert r.obstacles[0].geometry.area == pytest.approx(2.0)


# -- a controller registered from this file --------------------------------------------------
class PursuitDiag(tuple):
    pass


@C.register_controller("toy_pure_pursuit")
class PurePursuit:
    """Steer straight at the target, ignoring obstacles: omega = k * wrap(bearing - psi)."""

    measurement_names = ("x", "y", "psi")
    diagnostic_names = ("bearing_error",)

    def __init__(self, target, gain, speed):
        self.target, self.gain, self.speed = target, gain, speed

    @classmethod
    def from_config(cls, section, target, models, lib):  # noqa: ARG003
        return cls(target, section.get("gain", 1.0), lib["speed"].v_max)

    def reset(self):
        pass

    def step(self, t, m):  # noqa: ARG002
        err = math.remainder(math.atan2(self.target[1] - m[1], self.target[0] - m[0]) - m[2], 2 * math.pi)
        d = math.hypot(self.target[0] - m[0], self.target[1] - m[1])
        return (min(self.speed, d), self.gain * err), (err,)


def test_a_toy_controller_runs_through_simulate_and_run_metrics():
    from blfmpc.pipeline.config import paper_params

    assert C.CONTROLLERS["toy_pure_pursuit"] is PurePursuit
    lib = paper_params()
    world = World((0.0, 0.0, 0.0), (3.0, 4.0), (Circle((10.0, 10.0), 1.0),))
    ctl = C.CONTROLLERS["toy_pure_pursuit"].from_config({"gain": 2.0}, world.target, None, lib)
    res = simulate(world, Unicycle(), ctl, paper_sim())
    assert res.status == "reached"
    assert set(res.data) == {"t", "x", "y", "psi", "v", "omega", "bearing_error", "d"}
    m = run_metrics(res, settle_tol=SETTLE_TOL)
    assert m["status"] == "reached" and m["clearance_world_m"] > 0.0
    # a straight line from a start already facing away by atan2(4, 3): the path is at least 5 m
    assert m["path_length"] >= 5.0 - 0.05 and "clearance_de" not in m


def test_a_toy_controller_collides_with_the_world():
    from blfmpc.pipeline.config import paper_params

    world = World((0.0, 0.0, 0.0), (6.0, 0.0), (rectangle((3.0, 0.0), 0.5, 0.5, math.radians(45)),))
    ctl = PurePursuit.from_config({}, world.target, None, paper_params())
    res = simulate(world, Unicycle(), ctl, paper_sim())
    assert res.status == "collision"
    assert res.data["x"][-1] == pytest.approx(3.0 - 0.5 * math.sqrt(2), abs=0.006)


@pytest.mark.parametrize("override, key", [
    ("experiment.cases.0.obstacles.0.angle_deg=nan", "experiment.cases[0].obstacles[0].angle_deg"),
    ("experiment.cases.0.obstacles.0.half_width=0", "experiment.cases[0].obstacles[0].half_width"),
    ("field.reading=printed", "field.reading"),
    ("proposed.construction=ellipse", "proposed.construction"),
])
def test_cli_bad_shapes_exit_2_with_one_line(override, key, tmp_path, capsys):
    from blfmpc.pipeline import entry as run_mod

    code = run_mod.main(["+exp=rotated", override, f"output.results_dir={tmp_path}", f"output.figures_dir={tmp_path}"])
    _, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"error: {key} = ")
    assert not any(tmp_path.iterdir())


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
@settings(max_examples=60, deadline=None, derandomize=True)
@given(poly=convex_polygons(), x=coord, y=coord, n=st.integers(1, 12))
def test_free_radius_is_a_lower_bound_of_the_distance(poly, x, y, n):
    """The loop skips collision tests within World.free_radius, so it must never exceed the
    true distance (with few obstacles and with many, the two code paths)."""
    shapes = tuple(poly.translated(3.0 * i, 0.0) for i in range(n)) + (Circle((0.0, 5.0), 0.7),)
    w = World((20.0, 20.0, 0.0), (21.0, 21.0), shapes)
    assert w.free_radius(x, y) <= float(w.distance(x, y)[0]) + 1e-12


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
@settings(max_examples=60, deadline=None, derandomize=True)
@given(poly=convex_polygons(), n=st.integers(1, 6), seed=st.integers(0, 2**32 - 1),
       m=st.integers(1, 400), rests=st.booleans())
def test_least_distances_equal_the_brute_force_minimum(poly, n, seed, m, rests):
    """World.least_distances measures a polygon only where its bounding circle and its
    half-planes allow the closest approach, and a repeated sample once; the result must be
    exactly the minimum of every point's shapely distance (random walks that pass near, touch
    and enter the shapes; with ``rests``, some steps of length 0: a vehicle at rest)."""
    rng = np.random.default_rng(seed)
    shapes = tuple(poly.translated(3.0 * i, 0.0) for i in range(n)) + (Circle((0.0, 5.0), 0.7),)
    w = World((20.0, 20.0, 0.0), (21.0, 21.0), shapes)
    x0, y0 = rng.uniform(-15.0, 25.0, 2)
    dx, dy = rng.normal(0.0, 0.3, m), rng.normal(0.0, 0.3, m)
    if rests:
        still = rng.random(m) < 0.5
        dx[still] = dy[still] = 0.0
    x = x0 + np.cumsum(dx)
    y = y0 + np.cumsum(dy)
    brute = np.array([float(np.min(shapely.distance(o.geometry, shapely.points(x, y))))
                      if isinstance(o, ConvexPolygon) else float(np.min(o.distance(x, y))) for o in shapes])
    np.testing.assert_array_equal(w.least_distances(x, y), brute)


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
def test_least_distances_exact_where_the_bound_is_tight():
    """Points just beyond a vertex that lies on the bounding circle: there |p - b| - r equals
    the true distance up to rounding, and the pruning must still measure them (a bound a few
    ulps too high once dropped the closest sample)."""
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(800):
        off = rng.choice([0.0, 10.0, 1e4]) * rng.normal(size=2)
        ang = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 7))))
        v = off + rng.uniform(0.3, 2.0) * np.c_[np.cos(ang), np.sin(ang)]
        try:
            P = ConvexPolygon(tuple(map(tuple, v)))
        except ConfigError:
            continue
        w = World((off[0] + 50, off[1] + 50, 0.0), (off[0] + 51, off[1] + 51), (P,))
        bx, by, _ = w._bound[0]
        va = P.array
        j = rng.integers(0, len(va), 40)
        out = va[j] - [bx, by]
        out /= np.hypot(out[:, 0], out[:, 1])[:, None]
        pts = va[j] + rng.uniform(0.01, 1.0) * out + rng.integers(-3, 4, (40, 2)) * np.spacing(np.abs(va[j]) + 1)
        brute = float(np.min(shapely.distance(P.geometry, shapely.points(pts[:, 0], pts[:, 1]))))
        assert w.least_distances(pts[:, 0], pts[:, 1])[0] == brute
        checked += 1
    assert checked > 700


def test_one_gain_rule_for_config_json_and_shapes():
    from blfmpc.geometry.world import gain_key, resolve_gains

    defaults = {"K_o": 80.0, "sigma": 0.25, "R_o": 1.0}
    assert resolve_gains({"K_o": 100.0, "sigma": None}, defaults) == {"K": 100.0, "sigma": 0.25, "R": 1.0}
    assert resolve_gains(Circle((0.0, 0.0), 1.0, R=2.0), defaults) == {"K": 80.0, "sigma": 0.25, "R": 2.0}
    assert resolve_gains(Circle((0.0, 0.0), 1.0), {}) == {"K": None, "sigma": None, "R": None}
    assert gain_key("cases[0].obstacles[1]", {"sigma": 0.1}, "sigma") == "cases[0].obstacles[1].sigma"
    assert gain_key("cases[0].obstacles[1]", {"sigma": None}, "K") == "obstacle.K_o"


def test_free_radius_near_a_polygon_is_its_edge_distance():
    """Inside a square's bounding circle but off its side, World.free_radius is the distance to
    that side (less its 1e-9 m allowance), not 0 (the bounding circle's gap), and at most the
    true distance; off a corner the edge lines bound it below the true distance."""
    sq = ConvexPolygon(((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)))
    w = World((5.0, 5.0, 0.0), (6.0, 6.0), (sq,))
    assert w.free_radius(0.0, 1.3) == pytest.approx(0.3, abs=1e-8) and w.free_radius(0.0, 1.3) < 0.3
    d = float(w.distance(1.2, 1.2)[0])   # off the corner: 0.2 sqrt 2
    assert 0.2 - 1e-8 < w.free_radius(1.2, 1.2) < d
    assert w.free_radius(0.5, 0.5) == 0.0   # inside
    assert w.free_radius(math.nan, 0.0) == 0.0 and w.free_radius(0.0, math.nan) == 0.0   # no bound for NaN
