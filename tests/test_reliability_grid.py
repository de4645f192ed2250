"""Issue 23 items 13-30: inputs of the benchmark (``experiments.benchmark``) and of the marine
grid (``experiments.marine``) that were accepted, unbounded or a traceback. Each is now one line
on stderr naming key, value and rule, exit 2, before the output folder's lock or chunks/ exist."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from blfmpc.pipeline.paths import work_tree

B = ["output.progress=false", "benchmark.workers=1", "sim.t_max=2", "benchmark.figures=false",
     "benchmark.n_scenarios=2"]


def _bench(tmp_path, capsys, *extra):
    """Exit code and stderr of experiments.benchmark in-process; asserts nothing was created."""
    from experiments.benchmark import main

    out = tmp_path / "out"
    code = main([*B, f"benchmark.out_dir={out}", *extra])
    err = capsys.readouterr().err.strip()
    assert not out.exists(), f"{out} was created before the error"
    return code, err


@pytest.mark.parametrize("extra, key, rule", [
    (["benchmark.stability_draws=1000000000"], "benchmark.stability_draws = 1000000000", "0 to 64"),          # 13
    (["benchmark.time_budget={floor:inf,factor:2,v_ref:null}"], "benchmark.time_budget.floor = inf", "finite"),  # 14
    (["benchmark.time_budget={floor:1e300,factor:2,v_ref:null}"], "benchmark.time_budget.floor", "max_rows"),  # 15
    (["benchmark.time_budget={floor:1,factor:1e300,v_ref:null}"], "benchmark.time_budget.factor", "max_rows"),  # 16
    (["benchmark.time_budget={floor:1,factor:2,v_ref:1e-300}"], "benchmark.time_budget.v_ref", "max_rows"),     # 17
    (["benchmark.time_budget={floor:1,factor:2,v_ref:inf}"], "benchmark.time_budget.v_ref = inf", "finite"),   # 18
    (["sim.t_max=1000000"], "sim.t_max / sim.dt", "max_rows"),                                                  # 19
    (["benchmark.time_budget={floor:1e5,factor:2,v_ref:null}"], "benchmark.time_budget.floor", "max_rows"),    # 20
    (["benchmark.arms=[{name:a,construction:mvee,controller:proposed,overrides:['plant.name=marine']},"
      "{name:b,construction:mvee,controller:proposed}]"], "benchmark.arms[0].overrides[0]", "plant"),            # 21
    (["plant=marine", "benchmark.arms=[{name:a,construction:mvee,controller:proposed,"
      "overrides:['marine.robust.observer=maybe']},{name:b,construction:mvee,controller:proposed}]"],
     "marine.robust.observer = 'maybe'", "true or false"),                                                      # 22
    (["benchmark=hull", "plant=unicycle"], "plant.name = 'unicycle'", "marine"),                               # 23
])
def test_bad_benchmark_inputs_are_one_line_before_anything_is_created(tmp_path, capsys, extra, key, rule):
    code, err = _bench(tmp_path, capsys, *extra)
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert key in err and rule in err, err


def test_item22_the_bad_arm_value_names_the_arm(tmp_path, capsys):
    code, err = _bench(tmp_path, capsys, "plant=marine",
                       "benchmark.arms=[{name:a,construction:mvee,controller:proposed},"
                       "{name:rob,construction:mvee,controller:proposed,overrides:['marine.robust.observer=maybe']}]")
    assert code == 2 and "benchmark.arms[1](rob)" in err, err


def test_item23_the_hull_set_still_runs_on_the_hull():
    """The plant a set declares is the one it composes with (no error for plant=marine)."""
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    cfg = compose_benchmark(["benchmark=hull", "plant=marine", "benchmark.n_scenarios=2"])
    assert cfg["benchmark"]["plant"] == "marine"
    make_plan(cfg)


def test_item24_an_out_dir_with_equals_names_out_dir(tmp_path, capsys):
    from experiments.benchmark import main

    code = main([*B, f"benchmark.out_dir={tmp_path}/a=b"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: benchmark.out_dir"), err
    assert "=" in err and not (tmp_path / "a=b").exists()


def test_the_benchmark_lock_message_names_out_dir(tmp_path, capsys):
    from blfmpc.pipeline.io import table_lock
    from experiments.benchmark import main

    out = tmp_path / "out"
    with table_lock(out):
        code = main([*B, f"benchmark.out_dir={out}"])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "benchmark.out_dir" in err and "experiment.name" not in err, err


# ----------------------------------------------------------------------------------------
# the marine grid
# ----------------------------------------------------------------------------------------
def _grid_cfg(tmp_path, *extra):
    from blfmpc.pipeline.config import compose

    return compose(["+exp=marine", f"output.results_dir={tmp_path}/r", f"output.figures_dir={tmp_path}/f",
                    "experiment.grid.tables=[table4]", "experiment.grid.current_speed=[0.1]",
                    "experiment.grid.current_direction_deg=[0.0]", "experiment.grid.deadzone_width=[0.0]",
                    "experiment.grid.jobs=1", "sim.t_max=2", "output.write_figures=false", "output.progress=false",
                    *extra])


def _grid_error(tmp_path, cfg):
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.marine_grid import run

    with pytest.raises(ConfigError) as exc:
        run(cfg)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "r").exists(), "the results folder (its lock) was created before the error"
    return exc.value


@pytest.mark.parametrize("extra, key, rule", [
    (["experiment.grid.current_direction_deg=[1e300]"], "experiment.grid.current_direction_deg[0]", "360"),  # 25
    (["experiment.grid.current_speed=[1e300]"], "experiment.grid.current_speed[0]", "top speed"),            # 26
    (["experiment.grid.current_speed=[3.5]"], "experiment.grid.current_speed[0]", "top speed"),
    (["experiment.grid.tables=[nope]"], "experiment.grid.tables[0]", "conf/exp"),                          # 27
    (["experiment.grid.tables=['../x']"], "experiment.grid.tables[0]", "conf/exp"),                        # 28
])
def test_bad_grid_values_are_refused_before_the_lock(tmp_path, extra, key, rule):
    err = _grid_error(tmp_path, _grid_cfg(tmp_path, *extra))
    assert err.key == key and rule in err.rule, str(err)


@pytest.mark.parametrize("path", ["output.results_dir", "plant.name"])
def test_item29_an_arm_may_not_set_output_or_plant(tmp_path, path):
    cfg = _grid_cfg(tmp_path)
    cfg["experiment"]["grid"]["arms"] = {"x": {"method": "proposed", "set": {path: "elsewhere"}}}
    err = _grid_error(tmp_path, cfg)
    assert err.key == f"experiment.grid.arms.x.set.{path}", str(err)


def test_item30_every_arm_is_validated_before_the_lock(tmp_path):
    """A bad value of the last arm is found before any run, and names the arm's key."""
    cfg = _grid_cfg(tmp_path, "experiment.grid.current_speed=[0.0,0.1,0.2]",
                    "experiment.grid.current_direction_deg=[0.0,90.0,180.0,270.0]")
    arms = dict(cfg["experiment"]["grid"]["arms"])
    arms["zbad"] = {"method": "proposed", "set": {"mpc.omega_max": -1.0}}
    cfg["experiment"]["grid"]["arms"] = arms
    err = _grid_error(tmp_path, cfg)
    assert err.key == "experiment.grid.arms.zbad.set.mpc.omega_max" and err.value == -1.0, str(err)


@pytest.mark.slow
@pytest.mark.parametrize("argv, key", [
    (["-m", "experiments.benchmark", *B, "benchmark.time_budget={floor:1e300,factor:2,v_ref:null}"],
     "benchmark.time_budget.floor"),
    (["-m", "experiments.marine", "output.progress=false", "experiment.grid.tables=[nope]",
      "experiment.grid.jobs=1"], "experiment.grid.tables[0]"),
])
def test_the_command_lines_exit_2_with_one_line(tmp_path, argv, key):
    extra = ([f"benchmark.out_dir={tmp_path}/out"] if "experiments.benchmark" in argv else
             [f"output.results_dir={tmp_path}/out", f"output.figures_dir={tmp_path}/f"])
    p = subprocess.run([sys.executable, *argv, *extra], cwd=work_tree(), capture_output=True, text=True, timeout=300)
    err = p.stderr.strip()
    assert p.returncode == 2 and len(err.splitlines()) == 1 and key in err, err
    assert not Path(f"{tmp_path}/out").exists()
