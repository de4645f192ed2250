"""Issue 21 item 3: the benchmark on the hull (blfmpc.pipeline.bench_run with plant=marine)
builds its models around the hull-grown shapes, as the tables do; the unicycle's stay as they were."""

from __future__ import annotations

import math

import pytest

from blfmpc.pipeline.bench_run import BenchParams, hull_models_of, models_of, simulate_one, world_of
from blfmpc.pipeline.config import compose
from paper import OBSTACLE

CIRCLE = {"type": "circle", "center": [5.0, 0.0], "radius": 1.0}
RECT = {"type": "polygon", "vertices": [[1.0, -0.5], [2.0, -0.5], [2.0, 0.5], [1.0, 0.5]]}
HULL = 0.5 * math.hypot(2.0, 1.08)   # the Otter's default footprint = safety radius (m)


def scen(obstacles):
    return {"id": "h", "start": [-3.0, 0.0, 0.0], "target": [9.0, 3.0], "obstacles": obstacles}


@pytest.mark.parametrize("plant, grow", [("unicycle", 0.0), ("marine", HULL)])
def test_benchmark_models_are_built_around_the_hull_grown_shapes(plant, grow):
    """With plant=marine a circle of radius 1 is modelled as the circle of radius 1 + r (the model
    of that circle built directly), and a 1 x 1 square by the MVEE of the square of side 1 + 2 r
    (its circumscribed circle: safety semi-axes (1 + 2 r) / sqrt 2, centre unchanged); with the
    unicycle r = 0 and the models are the physical shapes' own."""
    cfg = compose([f"plant={plant}", "sim.t_max=0.05"])
    arm = {"name": "c", "construction": "min_circle", "controller": "proposed", "overrides": []}
    params = BenchParams.for_arm(cfg, arm, OBSTACLE)
    s = scen([CIRCLE])
    _, models = simulate_one(s, arm, params)
    grown = models_of(world_of(scen([{**CIRCLE, "radius": 1.0 + grow}]), OBSTACLE), "min_circle")
    assert models.a.tolist() == pytest.approx(grown.a.tolist(), rel=1e-9)
    assert models.b.tolist() == pytest.approx(grown.b.tolist(), rel=1e-9)
    arm = {**arm, "construction": "mvee"}
    _, models = simulate_one(scen([RECT]), arm, params)
    half = (1.0 + 2.0 * grow) / math.sqrt(2.0)   # the square's circumscribed circle: the MVEE of a square
    assert models.a[0] * math.sqrt(models.R[0]) == pytest.approx(half, rel=1e-5)
    assert models.b[0] * math.sqrt(models.R[0]) == pytest.approx(half, rel=1e-5)
    assert (models.cx[0], models.cy[0]) == pytest.approx((1.5, 0.0), abs=1e-6)


def test_hull_models_equal_the_plain_models_of_grown_shapes():
    w = world_of(scen([CIRCLE, RECT]), OBSTACLE)
    a = hull_models_of(w, "min_circle", 0.3)
    b = models_of(world_of(scen([{**CIRCLE, "radius": 1.3},
                                 {"type": "polygon", "vertices": [[0.7, -0.8], [2.3, -0.8], [2.3, 0.8], [0.7, 0.8]]}]),
                           OBSTACLE), "min_circle")
    assert a.a.tolist() == pytest.approx(b.a.tolist(), rel=1e-9) and a.cx.tolist() == pytest.approx(b.cx.tolist(), abs=1e-12)
