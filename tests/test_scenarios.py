"""Scenario sets (issue 9): the JSON format and its one-line errors, the generator's
determinism and rejection rules, and L* against cases with known answers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from blfmpc.errors import ConfigError
from blfmpc.geometry.scenarios import (CIRCLE_SIDES, GeneratorSpec, admissible, generate, generate_scenario, inflated_physical,
                              load_set, min_circle_safety, parse_set, shortest_path, validate_scenario)
from blfmpc.pipeline.io import write_set
from paper import OBSTACLE

DATA = Path(__file__).parent / "data"

GEN = dict(seed=7, n_scenarios=8, field=[12.0, 12.0], level_kind="coverage", levels=[0.05, 0.10, 0.15, 0.20],
           size=[0.4, 1.0], p_rectangle=0.5, aspect=[1.0, 4.0], polygon_vertices=[5, 8], min_gap=0.4, margin=0.5,
           start_strip=1.5, heading="uniform", heading_jitter=0.0, safety_margin=0.2, model_margin=0.0, max_attempts=2000, max_redraws=5)


def square(cx, cy, h):
    return {"type": "polygon", "vertices": [[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]]}


# ---------------------------------------------------------------- JSON format
def test_example_set_loads_as_it_is():
    s = load_set(DATA / "example.json", OBSTACLE)
    assert [x["id"] for x in s.scenarios] == ["table6-rectangle", "rotated-30", "mixed"]
    assert s.defaults == {"K_o": 80.0, "sigma": 0.25, "R_o": 1.0}
    mixed = s.scenarios[2]
    assert [o["type"] for o in mixed["obstacles"]] == ["polygon", "circle", "polygon"]
    assert mixed["obstacles"][1]["radius"] == 0.8


def test_bare_list_takes_table1_defaults(tmp_path):
    doc = [{"id": "a", "start": [0, 0, 0], "target": [5, 0], "obstacles": [square(2.5, 0.0, 0.5)]}]
    s = parse_set(doc, OBSTACLE)
    assert s.defaults == {k: float(OBSTACLE[k]) for k in ("K_o", "sigma", "R_o")}
    assert s.scenarios[0]["obstacles"][0]["vertices"][0] == [2.0, -0.5]


def test_write_then_load_round_trip(tmp_path):
    spec = GeneratorSpec.from_config(GEN)
    scen = list(generate(spec, range(3)))
    write_set(tmp_path / "set.json", OBSTACLE, scen)
    back = load_set(tmp_path / "set.json", OBSTACLE)
    assert list(back.scenarios) == scen


BASE = {"id": "foo", "start": [0.0, 0.0, 0.0], "target": [8.0, 0.0], "obstacles": [square(4.0, 2.0, 0.5)]}


def _with(**kw):
    s = json.loads(json.dumps(BASE))
    s.update(kw)
    return s


@pytest.mark.parametrize("scenario, key, rule", [
    (_with(obstacles=[square(4, 2, 0.5), {"type": "polygon", "vertices": [[0, 5], [2, 5], [1, 6], [2, 7], [0, 7]]}]),
     "scenarios[1](id=foo).obstacles[1].vertices", "not convex"),
    # the one obstacle parser (issue 19) words these as the library and the config do: a bow tie
    # "intersects itself" (was "not simple"), three points on a line "zero area" (was "not
    # simple" here, "zero area" in the config for the same polygon)
    (_with(obstacles=[{"type": "polygon", "vertices": [[0, 5], [2, 7], [2, 5], [0, 7]]}]),
     "scenarios[1](id=foo).obstacles[0].vertices", "intersects itself"),
    (_with(obstacles=[{"type": "polygon", "vertices": [[0, 5], [1, 5], [2, 5]]}]),
     "scenarios[1](id=foo).obstacles[0].vertices", "zero area"),
    (_with(start=[4.0, 2.0, 0.0]), "scenarios[1](id=foo).start", "inside obstacles[0]"),
    (_with(target=[4.2, 2.1]), "scenarios[1](id=foo).target", "inside obstacles[0]"),
    (_with(obstacles=[{"type": "circle", "center": [1, 1], "radius": 2.0}]), "scenarios[1](id=foo).start", "inside obstacles[0]"),
    ({k: v for k, v in BASE.items() if k != "target"}, "scenarios[1](id=foo).target", "missing"),
    (_with(obstacles=[{"type": "circle", "center": [1, 5]}]), "scenarios[1](id=foo).obstacles[0].radius", "missing"),
    (_with(obstacles=[{"type": "circle", "center": [1, 5], "radius": -1}]), "scenarios[1](id=foo).obstacles[0].radius", "> 0"),
    (_with(obstacles=[{"type": "ellipse", "center": [1, 5]}]), "scenarios[1](id=foo).obstacles[0].type", "polygon, circle"),
    (_with(start=[0, 0]), "scenarios[1](id=foo).start", "[x, y, psi]"),
    (_with(start=[0, "a", 0]), "scenarios[1](id=foo).start[1]", "number"),
    (_with(colour="red"), "scenarios[1](id=foo).colour", "unknown key"),
    (_with(id=3), "scenarios[1].id", "non-empty string"),
    (_with(id="ok0"), "scenarios[1].id", "duplicate"),
])
def test_bad_scenarios_give_one_line_naming_id_and_field(scenario, key, rule):
    good = json.loads(json.dumps(BASE))
    good["id"] = "ok0"
    with pytest.raises(ConfigError) as exc:
        parse_set({"scenarios": [good, scenario]}, OBSTACLE)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"{key} = "), msg
    assert rule in msg, msg


def test_bad_documents(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text("{not json")
    with pytest.raises(ConfigError, match=r"^benchmark.scenarios = .*bad.json': is not JSON"):
        load_set(p, OBSTACLE)
    with pytest.raises(ConfigError, match=r"^benchmark.scenarios = .*: does not exist"):
        load_set(tmp_path / "missing.json", OBSTACLE)
    with pytest.raises(ConfigError, match=r"^defaults.sigma = 0: must be > 0"):
        parse_set({"defaults": {"sigma": 0}, "scenarios": []}, OBSTACLE)
    with pytest.raises(ConfigError, match=r"^scenarios = None: missing"):
        parse_set({"defaults": {}}, OBSTACLE)
    with pytest.raises(ConfigError, match=r"^<document> = 'str': must be"):
        parse_set("x", OBSTACLE)


# ---------------------------------------------------------------- L*
def test_lstar_no_obstacle_is_the_straight_line():
    ok, length, path = shortest_path((0.0, 0.0), (3.0, 4.0), [])
    assert ok and length == pytest.approx(5.0, rel=1e-12) and path == [(0.0, 0.0), (3.0, 4.0)]
    # an obstacle off the line does not change it
    ok, length, _ = shortest_path((0.0, 0.0), (3.0, 4.0), [square(3.0, 0.0, 0.5)])
    assert ok and length == pytest.approx(5.0, rel=1e-12)


def test_lstar_square_between_start_and_target():
    # start (-3, 0), target (3, 0), square [-1, 1]^2: over two corners, sqrt(5) + 2 + sqrt(5)
    ok, length, path = shortest_path((-3.0, 0.0), (3.0, 0.0), [square(0.0, 0.0, 1.0)])
    assert ok and length == pytest.approx(2.0 + 2.0 * math.sqrt(5.0), rel=1e-12)
    assert len(path) == 4 and {p[0] for p in path[1:3]} == {-1.0, 1.0} and abs(path[1][1]) == 1.0


def test_lstar_rigid_motion_invariant():
    obs = [square(0.0, 0.3, 1.0), square(2.5, -0.5, 0.6)]
    ok0, l0, _ = shortest_path((-3.0, 0.0), (5.0, 0.0), obs)
    th, dx, dy = 0.7, 3.0, -2.0
    c, s = math.cos(th), math.sin(th)
    f = lambda p: [c * p[0] - s * p[1] + dx, s * p[0] + c * p[1] + dy]  # noqa: E731
    moved = [{"type": "polygon", "vertices": [f(v) for v in o["vertices"]]} for o in obs]
    ok1, l1, _ = shortest_path(f((-3.0, 0.0)), f((5.0, 0.0)), moved)
    assert ok0 and ok1 and l1 == pytest.approx(l0, rel=1e-9) and l0 > 8.0


def test_lstar_circle_within_the_polygon_bound():
    # analytic: 2 sqrt(d^2 - r^2) + r (pi - 2 arccos(r / d)) for start (-d, 0), target (d, 0)
    d, r = 4.0, 1.5
    exact = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    ok, length, _ = shortest_path((-d, 0.0), (d, 0.0), [{"type": "circle", "center": [0.0, 0.0], "radius": r}])
    assert ok and exact <= length <= exact / math.cos(math.pi / CIRCLE_SIDES)


def test_lstar_blocked_target_has_no_path():
    # four overlapping walls around the target
    walls = [[[-2, -2], [2, -2], [2, -1.5], [-2, -1.5]], [[-2, 1.5], [2, 1.5], [2, 2], [-2, 2]],
             [[-2, -2.2], [-1.5, -2.2], [-1.5, 2.2], [-2, 2.2]], [[1.5, -2.2], [2, -2.2], [2, 2.2], [1.5, 2.2]]]
    obs = [{"type": "polygon", "vertices": w} for w in walls]
    ok, length, path = shortest_path((-5.0, 0.0), (0.0, 0.0), obs)
    assert not ok and math.isinf(length) and path == []
    # open one wall (drop it): a path appears
    ok, length, _ = shortest_path((-5.0, 0.0), (0.0, 0.0), obs[:3])
    assert ok and length > 5.0


def test_lstar_path_avoids_every_interior():
    spec = GeneratorSpec.from_config(GEN)
    s = generate_scenario(spec, 3)  # 20 % coverage
    ok, length, path = shortest_path(s["start"][:2], s["target"], s["obstacles"])
    assert ok and length == pytest.approx(s["meta"]["L_star"], abs=1e-5)
    line = shapely.LineString(path)
    for o in s["obstacles"]:
        P = Polygon(o["vertices"])
        assert line.intersection(P).length < 1e-9 or P.buffer(-1e-7).intersection(line).is_empty
    assert length >= math.dist(s["start"][:2], s["target"]) - 1e-12


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 9), circles=st.integers(0, 2))
def test_reduced_visibility_graph_gives_the_full_graphs_length(seed, n, circles):
    """The supporting-edge pruning keeps every edge a shortest path can use: on random,
    possibly overlapping, convex polygons and circles, L* equals the full graph's (and both
    agree on whether a path exists)."""
    rng = np.random.default_rng(seed)
    obs = []
    for _ in range(n):
        c, r = rng.uniform(-4.0, 4.0, 2), rng.uniform(0.3, 1.5)
        pts = c + r * rng.uniform(-1.0, 1.0, (int(rng.integers(3, 9)), 2))
        hull = shapely.MultiPoint(pts.tolist()).convex_hull
        if hull.geom_type == "Polygon" and hull.area > 1e-3:
            obs.append({"type": "polygon", "vertices": [list(v) for v in list(hull.exterior.coords)[:-1]]})
    obs += [{"type": "circle", "center": rng.uniform(-4.0, 4.0, 2).tolist(), "radius": float(rng.uniform(0.3, 1.0))}
            for _ in range(circles)]
    start, target = (-7.0, float(rng.uniform(-3, 3))), (7.0, float(rng.uniform(-3, 3)))
    full = shortest_path(start, target, obs, reduced=False)
    red = shortest_path(start, target, obs)
    assert red[0] == full[0]
    if full[0]:
        assert red[1] == pytest.approx(full[1], rel=1e-12, abs=1e-12)


# ---------------------------------------------------------------- generator
def test_generator_is_deterministic_and_chunk_independent():
    spec = GeneratorSpec.from_config(GEN)
    all_ = list(generate(spec))
    again = list(generate(spec))
    assert all_ == again
    # scenario 5 alone equals scenario 5 of the whole set
    assert list(generate(spec, [5])) == [all_[5]]
    other = list(generate(GeneratorSpec.from_config({**GEN, "seed": 8}), [5]))
    assert other != [all_[5]]


def test_generator_meets_levels_gaps_field_and_rejection():
    spec = GeneratorSpec.from_config(GEN)
    for s in generate(spec):
        validate_scenario("s", s)       # a valid scenario of the JSON form (convex, start outside)
        m = s["meta"]
        assert m["level"] == GEN["levels"][m["index"] % 4]
        area = sum(Polygon(o["vertices"]).area for o in s["obstacles"]) / 144.0
        assert area == pytest.approx(m["coverage"], abs=1e-5)
        assert m["level"] <= m["coverage"] < m["level"] + math.pi * 1.0 / 144.0 + 1e-9
        geoms = [Polygon(o["vertices"]) for o in s["obstacles"]]
        box = shapely.box(0, 0, 12, 12)
        for i, g in enumerate(geoms):
            assert box.buffer(1e-6).contains(g)
            for h in geoms[i + 1:]:
                assert g.distance(h) >= GEN["min_gap"] - 1e-5
        assert admissible(s, [inflated_physical(0.2 - 1e-5), min_circle_safety(1.0 - 1e-6)]) is None
        assert 0.5 <= s["start"][0] <= 2.0 and 10.0 <= s["target"][0] <= 11.5


def test_generator_uses_the_given_predicates():
    # a predicate that forbids any obstacle within 3 m of start or target
    far = lambda o, p: Polygon(o["vertices"]).distance(Point(p)) < 3.0  # noqa: E731
    spec = GeneratorSpec.from_config({**GEN, "levels": [0.05]})
    s = generate_scenario(spec, 0, [far])
    for o in s["obstacles"]:
        for p in (s["start"][:2], s["target"]):
            assert Polygon(o["vertices"]).distance(Point(p)) >= 3.0
    assert admissible(s, [far]) is None
    assert admissible({**s, "start": s["obstacles"][0]["vertices"][0] + [0.0]}, [far]).startswith("start")


def test_count_levels_and_heading_toward_target():
    spec = GeneratorSpec.from_config({**GEN, "level_kind": "count", "levels": [0, 3], "heading": "toward_target"})
    a, b = generate(spec, [0, 1])
    assert len(a["obstacles"]) == 0 and len(b["obstacles"]) == 3
    assert a["meta"]["L_star"] == pytest.approx(math.dist(a["start"][:2], a["target"]), abs=2e-6)
    psi = math.atan2(a["target"][1] - a["start"][1], a["target"][0] - a["start"][0])
    assert a["start"][2] == pytest.approx(psi, abs=1e-6)


@pytest.mark.parametrize("change, key, rule", [
    ({"seed": "abc"}, "benchmark.generator.seed", "integer"),
    ({"seed": 1.5}, "benchmark.generator.seed", "integer"),
    ({"seed": True}, "benchmark.generator.seed", "integer"),
    ({"levels": [0.05, 0.9]}, "benchmark.generator.levels[1]", "[0, 0.6)"),
    ({"aspect": [0.5, 2.0]}, "benchmark.generator.aspect", ">= 1"),
    ({"size": [1.0, 0.5]}, "benchmark.generator.size", "min <= max"),
    ({"heading": "north"}, "benchmark.generator.heading", "uniform, toward_target"),
    ({"polygon_vertices": [2, 5]}, "benchmark.generator.polygon_vertices", "3 <= min"),
    ({"bogus": 1}, "benchmark.generator.bogus", "unknown key"),
])
def test_generator_config_errors(change, key, rule):
    with pytest.raises(ConfigError) as exc:
        GeneratorSpec.from_config({**GEN, **change})
    assert str(exc.value).startswith(f"{key} = ") and rule in str(exc.value)


def test_unreachable_level_is_a_config_error():
    spec = GeneratorSpec.from_config({**GEN, "levels": [0.5], "min_gap": 2.0, "max_attempts": 50, "max_redraws": 1})
    with pytest.raises(ConfigError, match=r"^benchmark.generator.levels = 0.5: scenario 0: cannot be met"):
        generate_scenario(spec, 0)
