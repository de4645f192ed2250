"""Reliability round 3 (issue 23): the benchmark and the obstacle geometry get the guarantees
the tables have, and no input gives a silently wrong answer. One test (or more) per numbered
item of the issue; hypothesis where the input space is large (polygons with repeated and
collinear vertices in any order against shapely's answer; hostile JSON scenario documents)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from blfmpc.errors import ConfigError
from blfmpc.geometry.world import ConvexPolygon, World

ROOT = Path(__file__).resolve().parent.parent
OBSTACLE = {"K_o": 80.0, "sigma": 0.25, "R_o": 1.0}
SQUARE = [[3.0, 3.0], [4.0, 3.0], [4.0, 4.0], [3.0, 4.0]]
TWO_ARMS = ("benchmark.arms=[{name:ellipse_mpc,construction:mvee,controller:proposed},"
            "{name:circle_tanh,construction:min_circle,controller:baseline}]")
TINY = ["benchmark.n_scenarios=2", "benchmark.generator.field=[8.0,8.0]", "benchmark.generator.level_kind=count",
        "benchmark.generator.levels=[1]", "sim.t_max=2.0", "benchmark.figures=false", "output.progress=false",
        "benchmark.bootstrap_resamples=100", "benchmark.workers=1", "benchmark.chunk_size=1", TWO_ARMS]


def one_line(exc: BaseException) -> str:
    msg = str(exc)
    assert "\n" not in msg, msg
    return msg


# ----------------------------------------------------------------------------------------
# Item 1: repeated / collinear vertices, vertex order
# ----------------------------------------------------------------------------------------
def test_item1_a_repeated_first_vertex_does_not_hide_the_obstacle():
    """The issue's case: the first two vertices coincide; the point (3.5, 3.5) is inside."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # no NaN normal (RuntimeWarning) either
        w = World((0, 0, 0), (8, 8), (ConvexPolygon(((3, 3), (3, 3), (4, 3), (4, 4), (3, 4))),))
        assert w.collides(3.5, 3.5)
    assert len(w.obstacles[0].vertices) == 4


def _hull(points) -> Polygon:
    return shapely.convex_hull(shapely.multipoints(points))


def _noisy_ring(hull: Polygon, data) -> list:
    """The hull's vertices with repeats and points on its edges inserted, rotated, maybe reversed."""
    ring = [tuple(map(float, p)) for p in list(hull.exterior.coords)[:-1]]
    out = []
    for i, p in enumerate(ring):
        out.append(p)
        q = ring[(i + 1) % len(ring)]
        for _ in range(data.draw(st.integers(0, 2), label="repeats")):
            out.append(p)
        for t in sorted(data.draw(st.lists(st.sampled_from([0.25, 0.5, 0.75]), max_size=2, unique=True), label="on edge")):
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    k = data.draw(st.integers(0, len(out) - 1), label="rotation")
    out = out[k:] + out[:k]
    if data.draw(st.booleans(), label="reversed"):
        out = out[::-1]
    if data.draw(st.booleans(), label="closed"):
        out = out + [out[0]]
    return out


@settings(max_examples=100)
@given(pts=st.lists(st.tuples(st.integers(-20, 20), st.integers(-20, 20)), min_size=3, max_size=9), data=st.data())
def test_item1_repeated_and_collinear_vertices_in_any_order_match_shapely(pts, data):
    """A convex polygon given with repeated vertices, points on its edges, any start vertex and
    either orientation is the polygon shapely's convex hull gives: the same area, the same
    inside / outside answer of the collision test and the same distances."""
    hull = _hull(pts)
    assume(isinstance(hull, Polygon) and hull.area > 0)
    noisy = _noisy_ring(hull, data)
    poly = ConvexPolygon(noisy)
    assert math.isclose(poly.geometry.area, hull.area, rel_tol=1e-12)
    assert len(poly.vertices) == len(hull.exterior.coords) - 1   # every redundant vertex removed
    w = World((100.0, 100.0, 0.0), (120.0, 100.0), (poly,))
    probes = data.draw(st.lists(st.tuples(st.floats(-25, 25), st.floats(-25, 25)), min_size=1, max_size=8), label="probes")
    for x, y in probes:
        d = float(hull.distance(Point(x, y)))
        if float(hull.exterior.distance(Point(x, y))) < 1e-9:
            continue   # on the boundary, or within rounding of it on either side ((5e-324, -2) on y = -x - 2)
        assert w.collides(x, y) == bool(hull.intersects(Point(x, y))), (x, y)
        assert math.isclose(float(w.distance(x, y)[0]), d, rel_tol=1e-9, abs_tol=1e-12)


@settings(max_examples=200)
@given(pts=st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=7))
def test_item1_any_vertex_list_is_accepted_iff_shapely_sees_a_convex_polygon(pts):
    """On a small integer grid (many repeats, collinear triples, bow ties and spikes): the
    polygon is accepted exactly when shapely calls the ring a valid polygon of positive area
    equal to its convex hull's, and then it is that hull."""
    P = Polygon(pts)
    convex = P.is_valid and P.area > 0 and math.isclose(P.convex_hull.area, P.area, rel_tol=1e-12)
    try:
        poly = ConvexPolygon(pts)
    except ConfigError as exc:
        one_line(exc)
        assert not convex, (pts, str(exc))
        return
    assert convex, pts
    assert poly.geometry.equals(P.convex_hull)


def test_item1_one_parser_one_message_for_every_path():
    """Issue 19: the same bad polygon gets the same rule through the config, a JSON scenario
    and the library (it was "not simple" in one, "zero area" in another)."""
    from blfmpc.geometry.obstacles import parse_obstacle
    from blfmpc.geometry.scenarios import validate_obstacle
    from blfmpc.pipeline.config import _obstacle, compose

    defaults = dict(compose(["+exp=table6"])["obstacle"])
    for verts, rule in (([[0, 5], [1, 5], [2, 5]], "zero area"), ([[0, 5], [2, 7], [2, 5], [0, 7]], "intersects itself"),
                        ([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], "not convex")):
        o = {"type": "polygon", "vertices": verts}
        full = {k: None for k in ("center", "a", "b", "half_width", "half_height", "angle_deg", "radius", "K_o",
                                  "sigma", "R_o")} | o
        rules = []
        for call in (lambda: validate_obstacle("k", o), lambda: _obstacle("k", full, defaults),
                     lambda: parse_obstacle("k", o), lambda: ConvexPolygon(verts)):
            with pytest.raises(ConfigError) as exc:
                call()
            rules.append(exc.value.rule.split(" (")[0])
        assert len(set(rules)) == 1 and rule in rules[0], rules


# ----------------------------------------------------------------------------------------
# Items 3, 10, 11: scenario files
# ----------------------------------------------------------------------------------------
def _scenario(**kw):
    s = {"id": "s1", "start": [0.0, 0.0, 0.0], "target": [8.0, 0.0],
         "obstacles": [{"type": "polygon", "vertices": SQUARE}]}
    s.update(kw)
    return s


def _set_file(tmp_path, *scenarios, name="set.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps({"defaults": OBSTACLE, "scenarios": list(scenarios)}))
    return p


def _plan_error(tmp_path, path, *extra) -> ConfigError:
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    cfg = compose_benchmark([*TINY[2:], f"benchmark.scenarios={path}", f"benchmark.out_dir={tmp_path / 'out'}", *extra])
    cfg["benchmark"]["scenarios"] = str(path)
    with pytest.raises(ConfigError) as exc:
        make_plan(cfg)
    one_line(exc.value)
    assert not (tmp_path / "out").exists()
    return exc.value


@pytest.mark.parametrize("scenario, key, rule", [
    (_scenario(target=[0.0, 0.0]), "target", "goal_tol"),
    (_scenario(target=[0.03, 0.0]), "target", "goal_tol"),
    (_scenario(meta={"L_star": 0.001}), "meta.L_star", "straight line"),
    (_scenario(meta={"L_star": -3}), "meta.L_star", "straight line"),
    (_scenario(meta={"L_star": "abc"}), "meta.L_star", "number"),
    (_scenario(meta={"L_star": 1e6}), "meta.L_star", "recomputed"),
    (_scenario(meta={"L_star": 8.0, "path_exists": "yes"}), "meta.path_exists", "true or false"),
    (_scenario(start=[0.0, 0.0, 1e300]), "start[2]", "1e+06"),
])
def test_item3_meaningless_scenarios_are_refused(tmp_path, scenario, key, rule):
    """A target within goal_tol of the start ('reached' at t = 0), a file's L* that is not the
    shortest path (path ratios of 2950 or -0.98, a traceback for a string) and psi = 1e300."""
    err = _plan_error(tmp_path, _set_file(tmp_path, scenario))
    assert err.key == f"scenarios[0](id=s1).{key}" and rule in err.rule, str(err)


def test_item3_a_correct_l_star_is_accepted(tmp_path):
    from blfmpc.geometry.scenarios import check_l_star, shortest_path

    s = _scenario()
    _, L, _ = shortest_path(s["start"][:2], s["target"], s["obstacles"])
    assert check_l_star("k", {**s, "meta": {"L_star": round(L, 6), "path_exists": True}}) == (True, round(L, 6))


def test_item2_n_scenarios_with_a_file_is_refused(tmp_path):
    """benchmark.n_scenarios=1 with a scenario file ran all of them."""
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    path = _set_file(tmp_path, _scenario(), _scenario(id="s2"))
    with pytest.raises(ConfigError, match="benchmark.n_scenarios = 1: is below the 2 scenarios of benchmark.scenarios"):
        compose_benchmark([f"benchmark.scenarios={path}", "benchmark.n_scenarios=1"])
    assert compose_benchmark([f"benchmark.scenarios={path}", "benchmark.n_scenarios=2"])["benchmark"]["n_scenarios"] == 2


def test_item10_sizes_are_bounded_before_allocating(tmp_path):
    """10,000 circles (L* asked for 95 GiB), /dev/zero (read until MemoryError), 10^8 scenarios
    (2.7 GB): one line naming the key, at once."""
    from blfmpc.geometry.scenarios import load_set
    from blfmpc.pipeline.benchmark.spec import BenchSpec, compose_benchmark

    circles = [{"type": "circle", "center": [10.0 + 3 * (i % 100), 3.0 * (i // 100) - 150], "radius": 0.5}
               for i in range(10_000)]
    err = _plan_error(tmp_path, _set_file(tmp_path, _scenario(obstacles=circles)))
    assert err.key == "scenarios[0](id=s1).obstacles" and "at most 1000" in err.rule
    with pytest.raises(ConfigError, match=r"obstacles = '<800 vertices>'|obstacles = '<\d+ vertices>': at most 5000"):
        load_set(_set_file(tmp_path, _scenario(obstacles=circles[:200])), OBSTACLE)
    if Path("/dev/zero").exists():
        with pytest.raises(ConfigError, match="benchmark.scenarios = '/dev/zero': is not a regular file"):
            load_set("/dev/zero", OBSTACLE)
    cfg = compose_benchmark(["benchmark.n_scenarios=100000000"])
    with pytest.raises(ConfigError, match=r"^benchmark.n_scenarios = 100000000: must be <= 1000000"):
        BenchSpec.from_config(cfg["benchmark"])
    cfg = compose_benchmark(["benchmark.generator.level_kind=count", "benchmark.generator.levels=[100000]"])
    with pytest.raises(ConfigError, match=r"^benchmark.generator.levels\[0\] = 100000"):
        BenchSpec.from_config(cfg["benchmark"]).generator_spec()


@pytest.mark.parametrize("content, rule", [
    ("\u00e9".encode("latin-1") + b'{"scenarios": []}', "not UTF-8"),
    ('{"scenarios": []}'.encode("utf-16"), "not UTF-8"),
    (b"\xef\xbb\xbf{}", "byte-order mark"),
    (b"[" * 5000 + b"]" * 5000, "nested too deeply"),
], ids=["latin-1", "utf-16", "bom", "nested-5000"])
def test_item11_undecodable_files_are_one_line(tmp_path, content, rule):
    from blfmpc.geometry.scenarios import load_set

    p = tmp_path / "bad.json"
    p.write_bytes(content)
    with pytest.raises(ConfigError) as exc:
        load_set(p, OBSTACLE)
    assert exc.value.key == "benchmark.scenarios" and rule in one_line(exc.value)


@pytest.mark.parametrize("scenario, key, rule", [
    (_scenario(obstacles=[{"type": "polygon", "vertices": [[3, 3], [1e308, 3], [4, 4]]}]), "obstacles[0].vertices[1][0]",
     "within +/-1e+06 m"),
    (_scenario(obstacles=[{"type": "circle", "center": [4, 4], "radius": 1e-300}]), "obstacles[0].radius", ">= 1e-06"),
    (_scenario(id="a\x00b"), None, "letters, digits"),
    (_scenario(id="x" * 300), None, "letters, digits"),
    (_scenario(id="../../../../X"), None, "letters, digits"),
])
def test_item11_hostile_values_are_one_line(scenario, key, rule):
    from blfmpc.geometry.scenarios import parse_set

    with pytest.raises(ConfigError) as exc:
        parse_set({"scenarios": [scenario]}, OBSTACLE)
    msg = one_line(exc.value)
    assert rule in msg and (key is None or exc.value.key.endswith(key)), msg


_KEYS = st.sampled_from(["id", "start", "target", "obstacles", "meta", "type", "vertices", "center", "radius",
                         "K_o", "sigma", "R_o", "L_star", "path_exists", "defaults", "scenarios", "polygon", "circle"])
_ATOMS = (st.none() | st.booleans() | st.integers(-10 ** 20, 10 ** 20) | st.floats(allow_nan=True, allow_infinity=True)
          | st.sampled_from(["polygon", "circle", "s1", "", "../x", "\x00", "1e308"]) | st.text(max_size=5))
_JSON = st.recursive(_ATOMS, lambda c: st.lists(c, max_size=5) | st.dictionaries(_KEYS | st.text(max_size=3), c, max_size=6),
                     max_leaves=40)


@st.composite
def _near_valid(draw):
    """A valid scenario with one field replaced by hostile JSON."""
    s = _scenario(obstacles=[{"type": "polygon", "vertices": SQUARE}, {"type": "circle", "center": [6.0, 6.0], "radius": 0.5}])
    path = draw(st.sampled_from(["id", "start", "target", "obstacles", "meta", "o0", "o0.vertices", "o1.center", "o1.radius",
                                 "o0.type", "o1.K_o", "v0"]))
    value = draw(_JSON)
    if path.startswith("o0."):
        s["obstacles"][0][path[3:]] = value
    elif path.startswith("o1."):
        s["obstacles"][1][path[3:]] = value
    elif path == "o0":
        s["obstacles"][0] = value
    elif path == "v0":
        s["obstacles"][0]["vertices"][0] = value
    else:
        s[path] = value
    return {"defaults": draw(st.sampled_from([OBSTACLE, {}, {"sigma": value}])), "scenarios": [s]}


@settings(max_examples=100)   # ~3 s; the hostile pass of issue 23 ran far more
@given(doc=_JSON | _near_valid())
def test_item11_hostile_json_documents_give_a_set_or_one_line(doc, tmp_path_factory):
    """Any JSON document, written to a file and loaded: a validated set or a one-line
    ConfigError, never another exception or a warning."""
    from blfmpc.geometry.scenarios import load_set

    p = tmp_path_factory.mktemp("h") / "doc.json"
    p.write_text(json.dumps(doc, allow_nan=True))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            load_set(p, OBSTACLE, goal_tol=0.05)
        except ConfigError as exc:
            one_line(exc)


# ----------------------------------------------------------------------------------------
# Item 4: chunk checksums
# ----------------------------------------------------------------------------------------
def test_item4_a_flipped_byte_in_a_chunk_redoes_it(tmp_path):
    import pandas as pd

    from blfmpc.pipeline.benchmark.store import chunk_done, sidecar, write_parquet

    p = tmp_path / "chunks" / "chunk-00000-abc.parquet"
    p.parent.mkdir()
    sidecar(p).write_text("[]")
    df = pd.DataFrame({"scenario": [f"s{i}" for i in range(5000)], "path_length": np.sin(np.arange(5000.0))})
    write_parquet(p, df, "abc")
    assert chunk_done(p, "abc")
    data = bytearray(p.read_bytes())
    data[len(data) // 4] ^= 0x01   # inside the data pages, far from the footer
    p.write_bytes(bytes(data))
    import pyarrow.parquet as pq

    assert pq.read_schema(p).metadata[b"blfmpc_config_hash"] == b"abc"   # the footer check alone passes
    assert not chunk_done(p, "abc")
    write_parquet(p, df, "abc")
    sidecar(p).write_text('[{"id": "x"}]')   # the scenarios are covered too
    assert not chunk_done(p, "abc")


# ----------------------------------------------------------------------------------------
# Items 5-8: outputs of the benchmark
# ----------------------------------------------------------------------------------------
def _main(tmp_path, *extra, out=None):
    from experiments.benchmark import main

    return main([*TINY, f"benchmark.out_dir={out or tmp_path / 'out'}", *extra])


def test_item5_a_second_run_on_one_out_dir_fails_fast(tmp_path, capsys):
    from blfmpc.pipeline.io import table_lock

    with table_lock(tmp_path / "out"):
        assert _main(tmp_path) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "another run" in err, err
    assert not (tmp_path / "out" / "chunks").exists()


@pytest.mark.slow   # three small benchmarks
def test_item6_aggregation_is_all_or_nothing_and_removes_stale_files(tmp_path, monkeypatch, capsys):
    """An interruption during aggregation (after aggregates.json was written in the old code)
    leaves the previous outputs byte-identical and verified by the manifest; a later run with
    a smaller gallery removes the gallery files of the earlier config."""
    import blfmpc.pipeline.benchmark.runner as runner
    from blfmpc.pipeline.io import verify_outputs

    out = tmp_path / "out"
    assert _main(tmp_path, "benchmark.figures=true", "benchmark.gallery.per_arm=1", "benchmark.gallery.frames=2") == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and "chunks" not in p.parts
              and "timings" not in p.parts and p.name != ".lock"}
    assert Path("manifest.json") in before and any(p.parts[0] == "gallery" for p in before)
    real = runner.summary_md
    monkeypatch.setattr(runner, "summary_md", lambda doc: (_ for _ in ()).throw(KeyboardInterrupt("SIGTERM")))
    assert _main(tmp_path, "sim.t_max=1.5") == 130
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and "chunks" not in p.parts
             and "timings" not in p.parts and p.name != ".lock"}
    assert after == before
    assert verify_outputs(out) is None
    monkeypatch.setattr(runner, "summary_md", real)
    assert _main(tmp_path, "benchmark.figures=true", "benchmark.gallery.per_arm=0") == 0
    assert not list((out / "gallery").glob("*")), list((out / "gallery").glob("*"))
    assert verify_outputs(out) is None


def test_item6_a_failed_write_leaves_the_previous_outputs(tmp_path):
    """A full disk (here: the commit's write raising ENOSPC) discards the staging directory."""
    from blfmpc.pipeline import io

    out = tmp_path / "out"
    out.mkdir()
    (out / "aggregates.json").write_text("old\n")
    with pytest.raises(OSError):
        with io.staged_outputs(out, {"benchmark": "t"}):
            io.atomic_write_text(out / "aggregates.json", "new\n")
            assert (out / "aggregates.json").read_text() == "old\n"   # staged, not in place
            io.atomic_write_text(out / "chunks" / "c.parquet", "chunk")   # chunks are written as they finish
            raise OSError(28, "No space left on device")
    assert (out / "aggregates.json").read_text() == "old\n" and not (out / ".staging").exists()
    assert (out / "chunks" / "c.parquet").read_text() == "chunk"


@pytest.mark.parametrize("extra, key, rule", [
    (["benchmark.out_dir=../outside"], "benchmark.out_dir", "inside the working directory"),
    (["benchmark.out_dir=results/table4"], "benchmark.out_dir", "table"),
    (["benchmark.out_dir=results"], "benchmark.out_dir", "table"),
    (["benchmark.out_dir=."], "benchmark.out_dir", "working directory"),
    (["benchmark.arms=[{name:'../../../A',construction:mvee,controller:proposed},"
      "{name:b,construction:mvee,controller:baseline}]"], "benchmark.arms[0].name", "letters"),
    (["benchmark.arms=[{name:a,construction:mvee,controller:proposed}]", "benchmark.figures=true"],
     "benchmark.figures", "at least 2 arms"),
])
def test_item7_paths_are_confined(extra, key, rule):
    from blfmpc.pipeline.benchmark.spec import BenchSpec, compose_benchmark

    cfg = compose_benchmark(extra)
    with pytest.raises(ConfigError) as exc:
        BenchSpec.from_config(cfg["benchmark"])
    assert exc.value.key == key and rule in one_line(exc.value), str(exc.value)


def test_item11_out_dir_under_a_plain_file(tmp_path):
    from blfmpc.pipeline.benchmark.spec import resolve_out_dir

    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match="which is a file"):
        resolve_out_dir(str(tmp_path / "f" / "out"))


def test_item8_no_more_workers_than_chunks(monkeypatch):
    import joblib

    from blfmpc.pipeline.benchmark import executors

    seen = {}

    class Fake:
        def __init__(self, n_jobs, **kw):
            seen["n_jobs"] = n_jobs

        def __call__(self, gen):
            return [j for j in gen]

    monkeypatch.setattr(joblib, "Parallel", Fake)
    monkeypatch.setattr(executors, "run_chunk", lambda j: j)
    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class J:
        parent_pid: int = 0

    executors.run_local([J(), J()], 8, False)
    assert seen["n_jobs"] == 2


@pytest.mark.slow   # a subprocess pool, killed
def test_item8_workers_die_with_a_killed_parent(tmp_path):
    """SIGKILL the benchmark while its two workers run: no chunk is written afterwards and the
    workers are gone (they wrote 4 more chunks)."""
    import signal
    import time

    out = tmp_path / "out"
    args = [sys.executable, "-m", "experiments.benchmark", *[a for a in TINY if "workers" not in a and "n_scenarios" not in a],
            "benchmark.workers=2", "benchmark.n_scenarios=12", "sim.t_max=20", f"benchmark.out_dir={out}"]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(600):   # until the first chunk exists
            if list((out / "chunks").glob("*.parquet")) if (out / "chunks").exists() else []:
                break
            time.sleep(0.1)
        kids = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        n = len(list((out / "chunks").glob("*.parquet")))
        for _ in range(50):
            alive = [k for k in kids if Path(f"/proc/{k}").exists() and "Z" not in Path(f"/proc/{k}/stat").read_text().split()[2]]
            if not alive:
                break
            time.sleep(0.1)
        assert not alive, alive
        assert len(list((out / "chunks").glob("*.parquet"))) == n
    finally:
        if proc.poll() is None:
            proc.kill()


# ----------------------------------------------------------------------------------------
# Item 12: --help of every entry point
# ----------------------------------------------------------------------------------------
ENTRY_POINTS = ["benchmark", "table5_search", "report_escape", "plot_data", "benchmark_report", "run", "marine",
                "report", "interpretations", "summary", "report_marine", "bench", "check_outputs"]


@pytest.mark.slow   # one interpreter per entry point
@pytest.mark.parametrize("module", ENTRY_POINTS)
def test_item12_every_entry_point_answers_help(module, tmp_path):
    before = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout
    res = subprocess.run([sys.executable, "-m", f"experiments.{module}", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() and "Traceback" not in res.stderr, (res.stdout[:300], res.stderr[-500:])
    assert "usage" in res.stdout.lower() or module in res.stdout, res.stdout[:300]
    assert subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout == before


# ----------------------------------------------------------------------------------------
# Item 13: the library API
# ----------------------------------------------------------------------------------------
def test_item13_library_api_raises_config_errors():
    from blfmpc.geometry.case import Scenario
    from blfmpc.geometry.obstacles import Ellipse
    from blfmpc.pipeline.config import paper_params

    for kw, key in (({"obstacles": None}, "obstacles"), ({"obstacles": ((3.0, 3.0, 2.0, 1.0),)}, "obstacles[0]"),
                    ({"start": None}, "start"), ({"target": "ab"}, "target"),
                    ({"obstacles": (Ellipse((3.0, 3.0), 2.0, 1.0, 1.0, 80.0, 0.25), "x")}, "obstacles[1]")):
        args = {"start": (0.0, 0.0, 0.0), "target": (5.0, 6.0), **kw}
        with pytest.raises(ConfigError) as exc:
            Scenario(**args)
        assert exc.value.key == key, str(exc.value)
    with pytest.raises(ConfigError, match="must be a list of"):
        paper_params("mpc.p=20")


# ----------------------------------------------------------------------------------------
# Item 14: no warnings on stderr for refused input
# ----------------------------------------------------------------------------------------
@pytest.mark.slow   # a subprocess
def test_item14_a_huge_target_is_one_line_without_warnings():
    res = subprocess.run([sys.executable, "-m", "experiments.run", "+exp=table4", "experiment.cases.0.target=[1e300,0]"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "within +/-1e+06 m" in res.stderr, res.stderr


# ----------------------------------------------------------------------------------------
# Existing scenario files still run unchanged
# ----------------------------------------------------------------------------------------
EXAMPLE = Path("/work/shared/scenarios/example.json")


def test_existing_scenario_file_format_still_loads_and_plans(tmp_path):
    """A file in the format of /work/shared/scenarios/example.json (made elsewhere) loads with
    the same normalised scenarios and plans; the copy in tests/data is used when the shared one
    is absent."""
    from blfmpc.geometry.scenarios import load_set
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    src = EXAMPLE if EXAMPLE.exists() else ROOT / "tests" / "data" / "example.json"
    if not src.exists():
        pytest.skip("no example scenario file")
    doc = json.loads(src.read_text())
    sset = load_set(src, OBSTACLE)
    assert [s["id"] for s in sset.scenarios] == [s["id"] for s in doc["scenarios"]]
    for s, raw in zip(sset.scenarios, doc["scenarios"]):
        for o, r in zip(s["obstacles"], raw["obstacles"]):
            assert o.get("vertices", o.get("center")) == r.get("vertices", r.get("center"))
    cfg = compose_benchmark([*[a for a in TINY if "n_scenarios" not in a], f"benchmark.out_dir={tmp_path / 'o'}"])
    cfg["benchmark"]["scenarios"] = str(src)
    assert make_plan(cfg).n == len(doc["scenarios"])


def test_item3_goal_tol_beyond_a_generated_sets_distances_is_refused(tmp_path):
    """Found by the hostile pass: sim.goal_tol = 1e9 made every generated run 'reached' at t = 0."""
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    cfg = compose_benchmark([*TINY, "sim.goal_tol=1e9", f"benchmark.out_dir={tmp_path / 'o'}"])
    with pytest.raises(ConfigError, match=r"^sim.goal_tol = 1000000000.0: must be below the least start-target distance"):
        make_plan(cfg)


def test_the_committed_benchmarks_keep_their_results_id():
    """The plan's digest of the set and config (what names the results) is unchanged by the
    one obstacle parser and the new checks: the committed aggregates' results_id."""
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    for name in ("benchmark", "benchmark_remedy"):
        doc = json.loads((ROOT / "results" / name / "aggregates.json").read_text())
        cfg = compose_benchmark([f"benchmark={'ci' if name == 'benchmark' else 'ci_remedy'}"])
        assert make_plan(cfg).results_id == doc["results_id"], name   # exact: a digest of config and set, no arithmetic


def test_item11_huge_integers_are_one_line(tmp_path):
    """Found by the hostile pass: a 5,001-digit integer literal (Python's int-string limit) and
    an integer beyond the float range."""
    from blfmpc.errors import require_finite
    from blfmpc.geometry.scenarios import load_set, parse_set

    p = tmp_path / "big.json"
    p.write_text('[{"id": "a", "start": [0, 0, 0], "target": [1' + "0" * 5000 + ', 1], "obstacles": []}]')
    with pytest.raises(ConfigError, match="benchmark.scenarios = .*: is not JSON that can be read"):
        load_set(p, OBSTACLE)
    with pytest.raises(ConfigError, match=r"target\[0\] = .*: must be finite"):
        parse_set([{"id": "a", "start": [0, 0, 0], "target": [10 ** 400, 1], "obstacles": []}], OBSTACLE)
    with pytest.raises(ConfigError, match="must be finite"):
        require_finite("k", 10 ** 400)


# ----------------------------------------------------------------------------------------
# Items 11, 13 and 14 in guidance, plants and metrics
# ----------------------------------------------------------------------------------------
def test_item11_crossflow_of_a_non_finite_state_is_nan_not_a_traceback():
    """A hull state that left the floats (rk4 at sim.dt = 1 s on the marine Table 6 did) gives
    NaN forces, which the loop reports as `diverged`; a finite state is unaffected."""
    from blfmpc.pipeline.config import compose
    from blfmpc.plants.marine import crossflow_drag, marine_params

    cf = marine_params(compose(["plant=marine"])["marine"]).crossflow
    for v_r, r in ((math.nan, 0.1), (0.1, math.nan), (math.inf, -math.inf)):
        Y, N = crossflow_drag(v_r, r, 2.0, cf)
        assert math.isnan(Y) and math.isnan(N)
    Y, N = crossflow_drag(0.3, -0.2, 2.0, cf)
    assert math.isfinite(Y) and math.isfinite(N) and Y < 0.0   # drag opposes the sway


@pytest.mark.slow   # a marine Table 6 through the command line
def test_item11_marine_rk4_at_a_1s_step_is_diverged_not_a_traceback(tmp_path):
    res = subprocess.run([sys.executable, "-m", "experiments.run", "+exp=table6", "plant=marine", "sim.dt=1.0",
                          "sim.integrator=rk4", "output.progress=false", f"output.results_dir={tmp_path}/out",
                          f"output.figures_dir={tmp_path}/fig"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    assert res.returncode == 0 and "diverged" in res.stdout.lower() + res.stderr.lower()


def test_item13_swapped_parameter_objects_name_their_argument():
    """Parameter objects passed in each other's place: a ConfigError naming the argument, not an
    AttributeError from inside the first step."""
    from blfmpc.guidance.controllers import BaselineController, ProposedController
    from blfmpc.pipeline.config import paper_params

    p = paper_params()
    good = dict(field=p["field"], speed=p["speed"], params=p["proposed"], mpc=p["mpc"])
    for key, wrong in (("field", p["speed"]), ("speed", p["field"]), ("params", p["mpc"]), ("mpc", p["proposed"])):
        with pytest.raises(ConfigError) as exc:
            ProposedController((5.0, 5.0), (), **{**good, key: wrong})
        assert exc.value.key == key and type(wrong).__name__ in str(exc.value)
    with pytest.raises(ConfigError) as exc:
        BaselineController((5.0, 5.0), (), p["field"], p["speed"], p["proposed"])
    assert exc.value.key == "params"
    with pytest.raises(ConfigError) as exc:
        ProposedController((5.0, 5.0), (), **good, escape=p["field"])
    assert exc.value.key == "escape"
    ProposedController((5.0, 5.0), (), **good)   # the right objects still build


def test_item14_a_diverged_run_reports_no_path_length():
    """A diverged run's last rows grow without bound (the marine rk4 run above reported 9.7e62 m):
    its path length is None (printed as -), a finite run's is the polyline's length."""
    import dataclasses

    from blfmpc.pipeline.config import paper_params
    from blfmpc.sim.metrics import run_metrics
    from blfmpc.sim.simulate import SimResult

    settings = dataclasses.replace(paper_params()["sim"], dt=0.1)

    def result(status, x):
        n = len(x)
        data = {"t": np.arange(n) * 0.1, "x": np.asarray(x, float), "y": np.zeros(n), "d": np.ones(n),
                "v": np.ones(n), "omega": np.zeros(n)}
        return SimResult(data=data, text={}, status=status, message="", world=World((0.0, 0.0, 0.0), (8.0, 8.0), ()),
                         settings=settings)
    assert run_metrics(result("diverged", [0.0, 1.0, 1e125]), settle_tol=0.05)["path_length"] is None
    assert run_metrics(result("timeout", [0.0, 1.0, 3.0]), settle_tol=0.05)["path_length"] == 3.0


# ----------------------------------------------------------------------------------------
# Where the benchmark writes (docs/reliability.md, "Where outputs go"): only into a folder of
# its own, and a run keeps the chunks of every configuration but the one it replaces.
# ----------------------------------------------------------------------------------------
def _tree(d: Path) -> dict:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_the_benchmark_refuses_a_folder_that_is_not_a_benchmarks(tmp_path, capsys):
    from experiments.benchmark import main

    user = tmp_path / "user"
    (user / "gallery").mkdir(parents=True)
    (user / "gallery" / "photo.png").write_bytes(b"\x89PNG mine")
    (user / "summary.md").write_text("my notes\n")
    before = _tree(user)
    code = main([*TINY, f"benchmark.out_dir={user}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"error: benchmark.out_dir = {str(user)!r}: holds files this run did not write"), err
    assert _tree(user) == before and not (user / ".lock").exists()


@pytest.mark.parametrize("folder", ["src", "tests", "conf", ".git", "paper_figures", "src/blfmpc/out",
                                    "paper_figures/bench", "results/table4", "results/marine/x"])
def test_the_benchmark_refuses_a_checkouts_own_folders(folder, monkeypatch):
    from blfmpc.pipeline.benchmark.spec import resolve_out_dir

    monkeypatch.chdir(ROOT)
    with pytest.raises(ConfigError) as exc:
        resolve_out_dir(folder)
    assert exc.value.key == "benchmark.out_dir" and exc.value.value == folder, str(exc.value)
    assert (ROOT / folder).exists() == (folder in ("src", "tests", "conf", ".git", "paper_figures", "results/table4"))


def test_a_relative_out_dir_resolves_against_the_working_directory(tmp_path, monkeypatch):
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark, resolve_out_dir

    monkeypatch.chdir(tmp_path)
    assert resolve_out_dir("results/bench") == tmp_path.resolve() / "results" / "bench"
    plan = make_plan(compose_benchmark([*TINY, "benchmark.out_dir=results/bench"]))
    assert plan.out_dir.resolve() == tmp_path.resolve() / "results" / "bench" and not (tmp_path / "results").exists()


def test_a_benchmark_folder_and_an_interrupted_first_run_are_accepted(tmp_path):
    from blfmpc.pipeline.benchmark.spec import resolve_out_dir
    from blfmpc.pipeline.io import TableWriter

    first = tmp_path / "first"
    (first / "chunks").mkdir(parents=True)
    (first / ".lock").write_text("")
    assert resolve_out_dir(str(first)) == first.resolve()
    done = tmp_path / "done"
    with TableWriter(done, {"benchmark": "other", "results_id": "x"}) as w:
        w.add_text(done / "summary.md", "x\n")
        w.commit()
    assert resolve_out_dir(str(done)) == done.resolve()


def _plant_chunks(folder: Path, config_hash: str, n: int = 2) -> list[Path]:
    files = []
    for c in range(n):
        for suffix in (".parquet", ".scenarios.json", ".sha256.json"):
            files.append(folder / "chunks" / f"chunk-{c:05d}-{config_hash}{suffix}")
        files.append(folder / "timings" / f"chunk-{c:05d}-{config_hash}.json")
    for f in files:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("x")
    return files


def test_pruning_removes_only_the_replaced_configurations_chunks(tmp_path):
    """Config A interrupted, config B finished (its aggregates replace those of P): P's chunk
    files go, A's stay for A to resume, the current config's are untouched."""
    import dataclasses

    from blfmpc.pipeline.benchmark.store import prune_stale

    @dataclasses.dataclass
    class Stub:
        out_dir: Path
        config_hash: str

    a, p, cur = (_plant_chunks(tmp_path, h) for h in ("aaaaaaaaaaaa", "pppppppppppp", "cccccccccccc"))
    removed, kept = prune_stale(Stub(tmp_path, "cccccccccccc"), "pppppppppppp")
    assert removed == len(p) and kept == {"aaaaaaaaaaaa"}
    assert all(f.exists() for f in a + cur) and not any(f.exists() for f in p)
    assert prune_stale(Stub(tmp_path, "cccccccccccc"), None) == (0, {"aaaaaaaaaaaa"})   # no record: keep all


@pytest.mark.slow
def test_an_interrupted_configuration_resumes_after_another_ran(tmp_path, capsys):
    """Chunks of an unfinished configuration survive a complete run of another on the same
    out_dir; the chunks of the configuration a run replaces are removed."""
    import json as _json

    from experiments.benchmark import main

    out = tmp_path / "out"
    unfinished = _plant_chunks(out, "aaaaaaaaaaaa", 1)
    assert main([*TINY, f"benchmark.out_dir={out}"]) == 0
    first = _json.loads((out / "manifest.json").read_text())["config_hash"]
    assert all(f.exists() for f in unfinished)
    assert main([*TINY, "sim.t_max=1.5", f"benchmark.out_dir={out}"]) == 0
    second = _json.loads((out / "manifest.json").read_text())["config_hash"]
    capsys.readouterr()
    assert second != first and all(f.exists() for f in unfinished)
    assert not list((out / "chunks").glob(f"chunk-*-{first}.*")) and not list((out / "timings").glob(f"*-{first}.*"))
    assert list((out / "chunks").glob(f"chunk-*-{second}.parquet"))
