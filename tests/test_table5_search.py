"""The Table 5 search (blfmpc.pipeline.table5_search): its obstacle transforms, and two points of
the committed K_o,1 sweep recomputed (the search's own metric regression)."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from blfmpc.pipeline import table5_search as ts
from test_regression import compare

ROOT = Path(__file__).resolve().parent.parent
OBS = [{"center": [8.0, 2.0], "a": 2.0, "b": 3.0, "K_o": 100.0, "sigma": 0.25, "R_o": 1.0}]


def test_transforms():
    assert ts.TRANSFORMS["sigma_std"](copy.deepcopy(OBS), {})[0]["sigma"] == pytest.approx(2 * 0.25 ** 2)
    sw = ts.TRANSFORMS["ab_swapped"](copy.deepcopy(OBS), {})[0]
    assert (sw["a"], sw["b"]) == (3.0, 2.0)
    inv = ts.TRANSFORMS["de_inverse"](copy.deepcopy(OBS), {})[0]
    # d_e = a^2 e_x^2 + b^2 e_y^2 equals Eq. (3) with semi-axes 1/a, 1/b
    ex, ey = 0.3, -0.7
    assert ex ** 2 / inv["a"] ** 2 + ey ** 2 / inv["b"] ** 2 == pytest.approx(4.0 * ex ** 2 + 9.0 * ey ** 2)
    t1 = ts.TRANSFORMS["table1_gains"](copy.deepcopy(OBS), {"K_o": 80.0, "sigma": 0.25})[0]
    assert (t1["K_o"], t1["sigma"]) == (80.0, 0.25)
    assert ts.TRANSFORMS["none"](OBS, {}) is OBS


def test_every_alternative_names_a_transform_and_valid_overrides():
    spec = ts.load_search()
    for alt in spec["alternatives"]:
        assert alt["transform"] in ts.TRANSFORMS
        ts._base_cfg(spec, alt["overrides"])   # composes


@pytest.mark.parametrize("K", [81, 82])
def test_committed_K_o1_sweep_points_recompute(K):
    """Either side of the trap's edge, the committed search entries are what the code gives now."""
    spec = ts.load_search()
    base = ts._base_cfg(spec)
    obs = copy.deepcopy(base["experiment"]["cases"][0]["obstacles"])
    obs[spec["sweeps"]["K_o1"]["obstacle"]]["K_o"] = float(K)
    new = ts.evaluate_variant(ts._with_obstacles(base, obs), spec["flow"])
    committed = json.loads((ROOT / "results" / "table5_search" / "metrics.json").read_text())["K_o1"][str(K)]
    assert compare(new, committed) == []


def test_bad_search_config_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    import yaml

    spec = ts.load_search()
    spec["alternatives"][1]["transform"] = "upside_down"
    bad = tmp_path / "search.yaml"
    bad.write_text(yaml.safe_dump(spec))
    before = (ROOT / "results" / "table5_search" / "metrics.json").stat().st_mtime_ns
    assert ts.main([str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: alternatives[1].transform = 'upside_down': must be one of {', '.join(ts.TRANSFORMS)}"]
    assert (ROOT / "results" / "table5_search" / "metrics.json").stat().st_mtime_ns == before
    spec = ts.load_search()
    spec["sweeps"]["K_o1"]["start"] = 0
    bad.write_text(yaml.safe_dump(spec))
    assert ts.main([str(bad)]) == 2
    assert capsys.readouterr().err.startswith("error: sweeps.K_o1 = '0..110'")
