"""The command line: every table composes and runs; configuration problems exit 2 with one
line naming the key; hypothesis over generated valid and invalid overrides."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from blfmpc.pipeline.config import available_experiments, compose
from blfmpc.pipeline import entry as run_mod

FAST = ["sim.t_max=3.0", "output.write_figures=false", "output.progress=false"]


def _main(argv, capsys):
    code = run_mod.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_every_table_has_a_config_and_composes():
    assert [n for n in available_experiments() if n[5:].isdigit()] == [f"table{i}" for i in range(1, 8)]
    assert {"rotated", "table5_escape"} <= set(available_experiments())   # beyond the paper (issues 8, 13)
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
    import yaml

    from blfmpc.pipeline.config import recorded_view

    table1 = yaml.safe_load((Path(__file__).resolve().parent.parent / "conf" / "config.yaml").read_text())
    table1 = recorded_view(table1)   # less the switches added later while they are off (issue 20)
    assert "goal_factor" not in table1["field"]
    for section in ("vehicle", "speed", "heading", "field", "obstacle", "mpc", "sim", "baseline", "metrics"):
        assert params[section] == table1[section], section  # the printed values are conf/config.yaml's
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
@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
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


# ---- messages: key = value: rule, one line, config names, truncation --------------------------
@pytest.mark.parametrize("argv, start", [
    (["+exp=table4", "mpc.p=[1,"], "error: mpc.p = '[1,': cannot parse"),
    (["+exp=table4", "foo"], "error: foo = None:"),
    (["+exp=table4", "+foo=1"], "error: foo = '1': unknown key"),
    (["+exp=table4", "+output.extra=1"], "error: output.extra = '1': unknown key"),
    (["+exp=table4", "++mpc.p=12"], "error: mpc.p = '12': unknown key"),
    (["+exp=table4", "mpc.nonsense=1"], "error: mpc.nonsense = '1':"),
    (["+exp=table4", "mpc.p=abc"], "error: mpc.p = 'abc':"),
    (["+exp=table4", "experiment.cases.0.obstacles.0.R_o=-1"], "error: experiment.cases[0].obstacles[0].R_o = -1.0: must be > 0"),
    (["+exp=table4", "experiment.cases.0.obstacles.0.K_o=-1"], "error: experiment.cases[0].obstacles[0].K_o = -1.0:"),
    (["+exp=table4", "experiment.name=../outside"], "error: experiment.name = '../outside': must be a name"),
    (["+exp=table4", "experiment.name="], "error: experiment.name = "),
    (["+exp=table4", "experiment.name=table5"], "error: experiment.name = 'table5': is the name of"),
    (["+exp=table4", "experiment.name=interpretations"], "error: experiment.name = 'interpretations': is reserved"),
    (["+exp=table4", "experiment.cases.0.name=a/b"], "error: experiment.cases[0].name = 'a/b': must be a name"),
    (["+exp=table4", "experiment.methods=[]"], "error: experiment.methods = []: must name at least one method"),
    (["+exp=table4", "experiment.readings=[]"], "error: experiment.readings = []: must name at least one reading"),
    (["+exp=table4", "experiment.figures=[fig05]"], "error: experiment.figures[0] = 'fig05': paper_figures/fig05 belongs to table2"),
    (["+exp=table4", "output.results_dir=../../elsewhere"], "error: output.results_dir = '../../elsewhere': a relative path must stay inside"),
    (["+exp=table4", "sim.t_max=1e7"], "error: sim.t_max / sim.dt = '1e+07 / 0.01':"),
    (["+exp=table4", "mpc.p=100000000"], "error: mpc.p, mpc.c = (100000000, 10):"),
    (["+exp=table5", "experiment.cases.0.start=[3.0,4.3]"],  # outside ellipse 1, inside its circle
     "error: experiment.cases[0].start = (3.0, 4.3): lies inside the safety set of obstacle 1"),
    (["+exp=table4", "output.max_rows=0"], "error: output.max_rows = 0: must be a positive integer"),
    (["+exp=table4", "hydra/launcher=joblib"], "error: hydra/launcher = 'joblib': Hydra's own settings"),
    (["-m", "+exp=table4", "mpc.p=10,5"], "error: mpc.c = 10:"),
])
def test_messages_are_key_value_rule(argv, start, capsys, tmp_path):
    """Every failure is one line ``error: <config key path> = <value>: <rule>`` (config names
    R_o/K_o, not the library's R/K), exit 2, nothing written, also for a sweep with a bad job."""
    extra = [] if any(a.startswith("output.results_dir") for a in argv) else [f"output.results_dir={tmp_path}"]
    code, out, err = _main([*argv, *extra], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith(start), lines[0]
    assert not any(tmp_path.iterdir())


def test_a_start_inside_only_the_baselines_circle_says_so(capsys, tmp_path):
    code, _, err = _main(["+exp=table5", "experiment.cases.0.start=[3.0,4.3]", f"output.results_dir={tmp_path}"], capsys)
    assert code == 2 and "equivalent circle of the baseline" in err
    code, _, err = _main(["+exp=table5", "experiment.cases.0.start=[3.0,3.3]", f"output.results_dir={tmp_path}"], capsys)
    assert code == 2 and "obstacle 1" in err and "circle" not in err  # inside the ellipse itself


def test_long_values_are_cut_to_80_characters(capsys, tmp_path):
    code, _, err = _main(["+exp=table4", f"experiment.name={'x' * 500}/", f"output.results_dir={tmp_path}"], capsys)
    line = err.strip()
    assert code == 2 and "\n" not in line
    value = line.split(" = ", 1)[1].split(": must", 1)[0]
    assert len(value) == 80 and value.endswith("...")


def test_help_and_unknown_options(capsys):
    code, out, err = _main(["--help"], capsys)
    assert code == 0 and "usage: python -m experiments.run" in out and "Exit codes" in out
    code, out, err = _main(["+exp=table4", "--bogus"], capsys)
    assert code == 2 and err.count("\n") == 1 and "unknown option" in err
    code, out, err = _main(["+exp=table4", "mpc.p=12", "--cfg", "job"], capsys)  # Hydra's --cfg job
    import yaml

    assert code == 0 and yaml.safe_load(out)["mpc"]["p"] == 12 and yaml.safe_load(out)["experiment"]["name"] == "table4"


@pytest.mark.parametrize("module", ["experiments.report", "experiments.interpretations", "experiments.bench",
                                    "experiments.benchmark", "experiments.benchmark_report"])
def test_other_entry_points_parse_their_arguments(module):
    """--help exits 0 with a usage; an unknown argument is one line, exit 2, nothing run."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    ok = subprocess.run([sys.executable, "-m", module, "--help"], cwd=root, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and "usage:" in ok.stdout, ok.stderr
    bad = subprocess.run([sys.executable, "-m", module, "--bogus", "x"], cwd=root, capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--bogus" in bad.stderr, bad.stderr
    assert "Traceback" not in bad.stderr


def test_report_names_a_corrupt_metrics_file(tmp_path, monkeypatch, capsys):
    """A truncated metrics.json read by the report (blfmpc.pipeline.report, ``python -m
    experiments.report``): one line naming the file, exit 2."""
    import shutil

    from blfmpc.pipeline import report

    root = Path(__file__).resolve().parent.parent
    shutil.copytree(root / "results", tmp_path / "results", ignore=shutil.ignore_patterns("runs"))
    path = tmp_path / "results" / "table5" / "metrics.json"
    path.write_text(path.read_text()[:100])
    monkeypatch.setattr(report, "ROOT", tmp_path)
    code = report.main([])
    err = capsys.readouterr().err
    # the table's manifest (sha256) notices the change first; without one, the JSON parse does
    assert code == 2 and err.count("\n") == 1 and "table5/metrics.json" in err and "does not match" in err
    (tmp_path / "results" / "table5" / "manifest.json").unlink()
    code = report.main([])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "table5/metrics.json" in err and "corrupt or truncated" in err
    assert not (tmp_path / "REPLICATION.md").exists()


@pytest.mark.slow
def test_multirun_uses_hydras_launcher_joblib_in_parallel(tmp_path):
    """hydra/launcher=joblib: both jobs are inside their run at the same time (each waits at a
    checkpoint until released), each writes its own sweep directory."""
    import os
    import subprocess
    import sys
    import time

    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": str(root / "src"), "BLFMPC_PAUSE_AT": "locked",
           "BLFMPC_PAUSE_FILE": str(tmp_path / "marker-{pid}"), "BLFMPC_PAUSE_RELEASE": str(tmp_path / "go")}
    proc = subprocess.Popen([sys.executable, "-m", "experiments.run", "-m", "+exp=table4", "mpc.p=10,12", *FAST,
                             f"output.results_dir={tmp_path / 'r'}", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
                            cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    while len(list(tmp_path.glob("marker-*"))) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the two jobs never ran at the same time"
        time.sleep(0.05)
    pids = {p.read_text().split()[0] for p in tmp_path.glob("marker-*")}
    assert len(pids) == 2 and str(proc.pid) not in pids  # two worker processes, not the launcher's
    (tmp_path / "go").touch()
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    jobs = sorted(p.name for p in (tmp_path / "r" / "sweeps" / "table4").iterdir())
    assert jobs == ["000_mpc.p=10_sim.t_max=3.0", "001_mpc.p=12_sim.t_max=3.0"]


# ---- hostile command lines ------------------------------------------------------------------
HOSTILE = st.sampled_from([
    "experiment.name=../../escape", "experiment.name=", "experiment.name=table5", "experiment.name=a/b",
    "experiment.name=ok_name-2", "experiment.cases.0.name=..", "experiment.methods=[]", "experiment.readings=[]",
    "experiment.figures=[fig05]", "experiment.figures=[nope]", "+foo=1", "+output.extra=1", "++mpc.p=3", "~mpc.p",
    "mpc.p=[1,", "mpc.p=", "mpc.p=1e400", "mpc.p=100000000", "sim.t_max=1e12", "sim.dt=1e-12", "sim.dt=nan",
    "output.max_rows=-1", "output.max_rows=true", "output.results_dir=../../..", "output.figures_dir=..",
    "hydra/launcher=joblib", "mpc.q=${oc.env:NOPE}", "sim.goal_tol=1e9", "vehicle.psi0=inf", "obstacle.R_o=0",
    "experiment.cases.0.obstacles.0.K_o=-1", "experiment.cases.0.start=[1e308,1e308]", "field.reading=Ω",
    "mpc.backend=" + "x" * 300, "=1", "a..b=1", "--bogus", "-x", "speed.v_max=0.3", "mpc.p=12",
    "output.write_trajectories=false", "output.write_figures=maybe",
])


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(extra=st.lists(HOSTILE, max_size=3), multirun=st.booleans())
@example(extra=["output.write_figures=maybe"], multirun=True)   # invalid, then replaced by FAST's value: Hydra refused it
def test_hostile_command_lines(extra, multirun, capsys, tmp_path_factory):
    """Exit 0, 2 or 130; a non-zero exit prints at most one line and never a traceback; the
    results directory (holding a committed table) is untouched or fully replaced per manifest."""
    from blfmpc.pipeline.io import verify_outputs

    tmp = tmp_path_factory.mktemp("hostile")
    fixed = [*FAST, "sim.t_max=1.0", f"output.results_dir={tmp / 'r'}", f"output.figures_dir={tmp / 'f'}"]
    assert _main(["+exp=table4", *fixed], capsys)[0] == 0
    before = {p: p.read_bytes() for p in sorted((tmp / "r").rglob("*")) if p.is_file()}
    code, out, err = _main([*(["-m"] if multirun else []), "+exp=table4", *extra, *fixed], capsys)
    assert code in (0, 2, 130), (extra, code, err)
    assert "Traceback" not in err
    if code != 0:
        assert len([ln for ln in err.splitlines() if ln.strip()]) <= 1, (extra, err)
        after = {p: p.read_bytes() for p in sorted((tmp / "r").rglob("*")) if p.is_file()}
        assert after == before, (extra, "a failed run changed the results")
    for table in [p.parent for p in (tmp / "r").rglob("metrics.json")]:
        assert verify_outputs(table) is None, (extra, table)
    assert not list((tmp / "r").rglob(".staging"))


def test_unwritable_output_is_one_line_exit_1_and_changes_nothing(capsys, tmp_path):
    """A figures directory that cannot be created (under /proc) fails before the commit: one
    line naming it, exit 1, the previous table byte-identical, no staging or pending file left."""
    from blfmpc.pipeline.io import verify_outputs

    args = ["+exp=table4", *FAST, "sim.t_max=1.0", f"output.results_dir={tmp_path}", f"output.figures_dir={tmp_path / 'f'}"]
    assert _main(args, capsys)[0] == 0
    before = {p: p.read_bytes() for p in sorted(tmp_path.rglob("*")) if p.is_file()}
    code, out, err = _main([*args[:-1], "output.figures_dir=/proc/blfmpc-cannot-exist/figs", "output.write_figures=true"],
                           capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1 and "/proc/blfmpc-cannot-exist" in err, err
    assert {p: p.read_bytes() for p in sorted(tmp_path.rglob("*")) if p.is_file()} == before
    assert verify_outputs(tmp_path / "table4") is None
