"""The command line: every table composes and runs; configuration problems exit 2 with one
line naming the key; hypothesis over generated valid and invalid overrides."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blfmpc.config import available_experiments, compose
from experiments import run as run_mod

FAST = ["sim.t_max=3.0", "output.write_figures=false", "output.progress=false"]


def _main(argv, capsys):
    code = run_mod.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_every_table_has_a_config_and_composes():
    assert [n for n in available_experiments() if n[5:].isdigit()] == [f"table{i}" for i in range(1, 8)]
    assert "table5_escape" in available_experiments()   # beyond the paper (issue 13)
    for name in available_experiments():
        cfg = compose([f"+exp={name}"])
        assert cfg["experiment"]["name"] == name


@pytest.mark.parametrize("argv, key", [
    (["+exp=table9"], "exp"),
    (["+exp=table4", "mpc.nonsense=1"], "nonsense"),
    (["+exp=table4", "mpc.p=abc"], "mpc.p"),
    (["+exp=table4", "mpc.c=20"], "mpc.c"),
    (["+exp=table4", "sim.dt=0"], "sim.dt"),
    (["+exp=table4", "sim.dt=-0.01"], "sim.dt"),
    (["+exp=table4", "obstacle.sigma=0"], "sigma"),
    (["+exp=table4", "speed.v_max=nan"], "speed.v_max"),
    (["+exp=table4", "field.reading=typeset"], "field.reading"),
    (["+exp=table4", "experiment.cases.0.start=[3.0,3.0]"], "start"),
    (["+exp=table4", "experiment.cases.0.target=[3.5,3.0]"], "target"),
    (["+exp=table4", "experiment.methods=[mpc]"], "experiment.methods"),
    (["--bogus"], "--bogus"),
])
def test_bad_input_exits_2_with_one_line(argv, key, capsys, tmp_path):
    code, out, err = _main([*argv, f"output.results_dir={tmp_path}"] if argv[0] != "--bogus" else argv, capsys)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error:") and key in lines[0], lines[0]
    assert "Traceback" not in err
    assert not any(tmp_path.iterdir()), "a rejected config must not write anything"


def test_table1_prints_resolved_parameters(capsys, tmp_path):
    code, out, err = _main(["+exp=table1", f"output.results_dir={tmp_path}"], capsys)
    assert code == 0
    params = json.loads(out)
    assert params["mpc"]["p"] == 10 and params["speed"]["v_max"] == 0.5 and params["sim"]["dt"] == 0.01
    assert json.loads((tmp_path / "table1" / "params.json").read_text()) == params


def test_override_and_multirun_write_each_job(capsys, tmp_path):
    code, out, err = _main(["-m", "+exp=table4", "mpc.p=10,12", *FAST, f"output.results_dir={tmp_path}"], capsys)
    assert code == 0, err
    jobs = sorted((tmp_path / "sweeps" / "table4").iterdir())
    assert [j.name for j in jobs] == ["000_mpc.p=10_sim.t_max=3.0", "001_mpc.p=12_sim.t_max=3.0"]
    a, b = (json.loads((j / "metrics.json").read_text())["runs"]["case1__proposed__exact"] for j in jobs)
    assert a["path_length"] != b["path_length"]  # the override reached the controller


# ---- property test over generated configurations ------------------------------------------
VALID = {
    "mpc.p": st.integers(10, 15).map(str),  # c = 10 <= p
    "mpc.T": st.floats(0.05, 0.5).map(lambda x: f"{x:.3f}"),
    "mpc.q": st.floats(1.0, 50.0).map(lambda x: f"{x:.2f}"),
    "speed.v_max": st.floats(0.1, 1.0).map(lambda x: f"{x:.3f}"),
    "heading.K_w": st.floats(0.5, 8.0).map(lambda x: f"{x:.2f}"),
    "field.reading": st.sampled_from(["exact", "printed"]),
    "mpc.backend": st.sampled_from(["daqp", "clarabel"]),
    "sim.integrator": st.sampled_from(["euler", "rk4"]),
}
INVALID = st.one_of(
    st.tuples(st.sampled_from(["mpc.T", "speed.v_max", "heading.K_w", "sim.dt", "obstacle.K_o", "mpc.beta",
                               "sim.goal_tol", "obstacle.sigma", "speed.K_u"]),
              st.sampled_from(["0", "-1.5", "nan", "inf", "-inf", "abc", "[1,2]"])),
    st.tuples(st.sampled_from(["mpc.p", "mpc.c"]), st.sampled_from(["0", "-3", "2.5", "x", "true"])),
    st.tuples(st.sampled_from(["field.reading", "mpc.backend", "sim.integrator", "heading.sampling",
                               "baseline.law", "baseline.circle_form"]), st.sampled_from(["nope", "1", "EXACT"])),
    st.tuples(st.sampled_from(["mpc.bogus", "sim.speed", "fieldx.r_o"]), st.just("1")),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(valid=st.dictionaries(st.sampled_from(sorted(VALID)), st.none(), max_size=3).flatmap(
           lambda d: st.fixed_dictionaries({k: VALID[k] for k in d})),
       invalid=st.none() | INVALID)
def test_cli_succeeds_or_exits_2_naming_a_key(valid, invalid, capsys):
    overrides = [f"{k}={v}" for k, v in valid.items()]
    if invalid is not None:
        overrides.append(f"{invalid[0]}={invalid[1]}")
    with tempfile.TemporaryDirectory() as tmp:
        code, out, err = _main(["+exp=table4", *overrides, *FAST, f"output.results_dir={tmp}"], capsys)
        assert "Traceback" not in err
        if code == 0:
            assert invalid is None, (overrides, out)
            m = json.loads((Path(tmp) / "table4" / "metrics.json").read_text())
            reading = valid.get("field.reading", "exact")
            assert m["runs"][f"case1__proposed__{reading}"]["status"] in ("reached", "timeout", "stalled")
        else:
            assert code == 2, (overrides, err)
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("error:"), err
            assert invalid is not None, (overrides, err)
            leaf = invalid[0].split(".")[-1]
            assert leaf in lines[0] or invalid[0].split(".")[0] in lines[0], (overrides, lines[0])
            assert not (Path(tmp) / "table4").exists()


def test_invalid_p_below_c_is_rejected(capsys, tmp_path):
    """p = 5 < c = 10 is invalid (c <= p); the message names c and the rule."""
    code, _, err = _main(["+exp=table4", "mpc.p=5", f"output.results_dir={tmp_path}"], capsys)
    assert code == 2 and "mpc.c" in err and "<=" in err
