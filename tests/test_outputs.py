"""Transactional table outputs under SIGINT, SIGTERM and SIGKILL at named moments (a readiness
handshake: ``BLFMPC_PAUSE_AT`` makes the run write a marker file and wait at that point), the
manifest check of the next run and of the report, the per-table lock, and blfmpc.pipeline.io's helpers."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from blfmpc.pipeline.io import (LockBusy, OutputError, TableWriter, load_metrics, read_manifest, sha256_file, table_lock,
                       verify_outputs)

ROOT = Path(__file__).resolve().parent.parent
QUICK = ["+exp=table4", "output.progress=false"]
BEFORE_COMMIT = ["start", "parsed", "composed", "checked", "locked", "simulated", "staged"]


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


def _args(tmp: Path, t_max: float) -> list[str]:
    return [*QUICK, f"sim.t_max={t_max}", f"output.results_dir={tmp / 'results'}", f"output.figures_dir={tmp / 'figs'}"]


def _run(args, **kw):
    return subprocess.run([sys.executable, "-m", "experiments.run", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env=_env(), **kw)


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file() and p.name != ".lock"}


def _paused(args, point: str, marker: Path) -> subprocess.Popen:
    """Start a run that pauses at ``point``; return once it has written its marker."""
    proc = subprocess.Popen([sys.executable, "-m", "experiments.run", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=_env(BLFMPC_PAUSE_AT=point, BLFMPC_PAUSE_FILE=str(marker)))
    deadline = time.monotonic() + 120
    while not marker.exists():
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before reaching {point}: {proc.communicate()}")
        assert time.monotonic() < deadline, f"no marker from {point}"
        time.sleep(0.02)
    return proc


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An old table (t_max = 3 s) and the new one (t_max = 4 s) written without interruption
    (their bytes; ``"old_dir"``: the folder the old one was written to)."""
    base = tmp_path_factory.mktemp("ref")
    out = {}
    for t_max in (3.0, 4.0):
        d = base / f"t{t_max:g}"
        res = _run(_args(d, t_max))
        assert res.returncode == 0, res.stderr
        out[t_max] = _snapshot(d)
    assert out[3.0].keys() == out[4.0].keys() and out[3.0] != out[4.0]
    out["old_dir"] = base / "t3"
    return out


def _prepare_old(tmp: Path, reference) -> None:
    """The old table's outputs in ``tmp``: the reference run's folder copied (its outputs name no
    folder: the same run elsewhere writes the same bytes, tests/test_reliability.py), one run
    fewer per test than writing them again."""
    shutil.copytree(reference["old_dir"], tmp, dirs_exist_ok=True)
    assert _snapshot(tmp) == reference[3.0]


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _signal_case(tmp_path, reference, sig, point):
    _prepare_old(tmp_path, reference)
    proc = _paused(_args(tmp_path, 4.0), point, tmp_path / "marker")
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    line = _one_line(err)
    assert line.startswith("interrupted") and signal.Signals(sig).name in line, line
    snap = _snapshot(tmp_path)
    snap.pop("marker", None)
    if point in BEFORE_COMMIT:
        assert "intact" in line
        assert snap == reference[3.0], "an interrupted run changed or added files"
    else:  # the commit had begun (signals blocked) or ended: the new outputs, complete
        assert "committed" in line
        assert snap == reference[4.0], "the commit was split by a signal"
    assert verify_outputs(tmp_path / "results" / "table4") is None
    assert not (tmp_path / "results" / "table4" / ".staging").exists()


@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
@pytest.mark.parametrize("sig, point", [(signal.SIGTERM, "start"), (signal.SIGINT, "commit")])
def test_signal_at_a_named_moment(tmp_path, reference, sig, point):
    """Before the commit: exit 130, one line, previous files byte-identical. During the commit
    (SIGINT/SIGTERM blocked) or after it: exit 130, the new files complete and verified."""
    _signal_case(tmp_path, reference, sig, point)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("point", [*BEFORE_COMMIT, "commit", "committed"])
def test_every_signal_at_every_moment(tmp_path, reference, sig, point):
    _signal_case(tmp_path, reference, sig, point)


@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
def test_sigkill_during_commit_is_detected_and_repaired(tmp_path, reference):
    """SIGKILL after the first file of the commit: the mix is reported, naming a file, by
    verify_outputs, by load_metrics (what experiments.report reads) and by the next run, which
    replaces it with a complete, verified table."""
    _prepare_old(tmp_path, reference)
    proc = _paused(_args(tmp_path, 4.0), "commit", tmp_path / "marker")
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    (tmp_path / "marker").unlink()
    table = tmp_path / "results" / "table4"
    snap = _snapshot(tmp_path)
    assert snap != reference[3.0] and snap.keys() >= reference[3.0].keys()  # a mix: some new, some old
    problem = verify_outputs(table)
    assert problem and "killed" in problem and str(tmp_path.name) in problem or "table4" in problem
    with pytest.raises(OutputError, match="killed"):
        load_metrics(table / "metrics.json")
    res = _run(_args(tmp_path, 4.0))
    assert res.returncode == 0, res.stderr
    assert "note:" in res.stderr and "killed" in res.stderr
    assert _snapshot(tmp_path) == reference[4.0]
    assert verify_outputs(table) is None


def test_report_loader_rejects_a_mix_and_a_corrupt_file(tmp_path):
    """A file changed after the commit, a truncated metrics.json, and a non-metrics JSON are
    one-line OutputErrors naming the file."""
    table = tmp_path / "t"
    with TableWriter(table, {"experiment": "t"}) as w:
        w.add_json(table / "metrics.json", {"runs": {"a": {"x": 1.0}}})
        w.add_text(table / "runs" / "a.csv", "t,x\n0,1\n")
        w.commit()
    assert load_metrics(table / "metrics.json") == {"runs": {"a": {"x": 1.0}}}
    (table / "runs" / "a.csv").write_text("t,x\n0,2\n")
    with pytest.raises(OutputError, match=r"a\.csv.*does not match"):
        load_metrics(table / "metrics.json")
    (table / "runs" / "a.csv").unlink()  # a trajectory not pulled from the DVC cache is allowed
    assert verify_outputs(table) is None
    (table / "runs" / "b.csv").write_text("t\n")
    assert "b.csv" in verify_outputs(table) and "not listed" in verify_outputs(table)
    (table / "runs" / "b.csv").unlink()
    text = (table / "metrics.json").read_text()
    (table / "metrics.json").write_text(text[: len(text) // 2])
    with pytest.raises(OutputError, match="metrics.json"):
        load_metrics(table / "metrics.json")
    (table / "manifest.json").unlink()  # outputs written before manifests: only the JSON is checked
    with pytest.raises(OutputError, match="corrupt or truncated"):
        load_metrics(table / "metrics.json")
    (table / "metrics.json").write_text("[1, 2]")
    with pytest.raises(OutputError, match="not a metrics file"):
        load_metrics(table / "metrics.json")
    with pytest.raises(OutputError, match="missing"):
        load_metrics(tmp_path / "nowhere" / "metrics.json")


def test_table_writer_commit_replaces_stale_files_and_hashes_every_file(tmp_path):
    table = tmp_path / "t"
    for names in (("a", "b"), ("b", "c")):
        with TableWriter(table, {"experiment": "t"}) as w:
            for n in names:
                w.add_text(table / "runs" / f"{n}.csv", n)
            w.add_text(tmp_path / "figs" / "f.png", "".join(names))
            w.commit()
    assert sorted(p.name for p in (table / "runs").iterdir()) == ["b.csv", "c.csv"]
    files = read_manifest(table)["files"]
    assert sorted(files) == ["../figs/f.png", "runs/b.csv", "runs/c.csv"]
    for rel, digest in files.items():
        assert sha256_file(table / rel) == digest
    assert not (table / ".staging").exists() and not (table / ".commit-pending").exists()
    (tmp_path / "figs" / "f.png").unlink()  # removed by a tool (dvc removes a stage's outputs first): not a mix
    assert verify_outputs(table) is None


def test_table_writer_discards_on_error(tmp_path):
    table = tmp_path / "t"
    with pytest.raises(RuntimeError):
        with TableWriter(table, {}) as w:
            w.add_text(table / "metrics.json", "{}")
            raise RuntimeError("boom")
    assert not (table / "metrics.json").exists() and not (table / ".staging").exists()


def test_lock_is_exclusive_and_released(tmp_path):
    with table_lock(tmp_path):
        with pytest.raises(LockBusy, match=r"\.lock.*another run"):
            with table_lock(tmp_path):
                pass
    with table_lock(tmp_path):  # released on exit
        pass


@pytest.mark.slow   # a few seconds; CI runs it (-m slow)
def test_concurrent_run_of_a_locked_table_fails_fast(tmp_path):
    """A second run of a table whose first run holds the lock exits 1 with one line; the first
    completes and its outputs verify."""
    args = ["+exp=table1", f"output.results_dir={tmp_path}"]  # no simulation: quick
    first = _paused(args, "locked", tmp_path / "marker")
    try:
        second = _run(args)
        assert second.returncode == 1, second.stderr
        assert "another run" in _one_line(second.stderr) and ".lock" in second.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=60)
    assert first.returncode == 130
    res = _run(args)
    assert res.returncode == 0 and verify_outputs(tmp_path / "table1") is None


@pytest.fixture
def installed_guard():
    from blfmpc.pipeline import guard

    old = {s: signal.getsignal(s) for s in guard.SIGNALS}
    hook, state = sys.excepthook, dict(guard._state)
    guard.install()
    yield guard
    for s, h in old.items():
        signal.signal(s, h)
    sys.excepthook = hook
    guard._state.clear()
    guard._state.update(state)


@pytest.mark.parametrize("ctx", ["signals_blocked", "deferred"])
def test_guard_defers_a_signal_to_the_end_of_the_block(installed_guard, ctx):
    """Inside the block a SIGTERM neither raises nor is lost: the block finishes, then
    Interrupted is raised; stop_requested() sees it meanwhile (what a polling loop reads)."""
    guard = installed_guard
    done = []
    with pytest.raises(guard.Interrupted, match="SIGTERM"):
        with getattr(guard, ctx)():
            signal.pthread_kill(threading.get_ident(), signal.SIGTERM)  # at this thread: another thread (a pool's) may not block it
            for _ in range(1000):  # let the interpreter run the handler (it may have landed on another thread)
                if guard.stop_requested() or ctx == "signals_blocked":
                    break
                time.sleep(0.001)
            done.append("rest of the block")
    assert done == ["rest of the block"]
    assert guard.interrupted() == "SIGTERM" and "SIGTERM" in guard.interrupt_message()


def test_guard_raises_outside_a_block(installed_guard):
    with pytest.raises(installed_guard.Interrupted):
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)
        for _ in range(1000):
            time.sleep(0.001)


# ----------------------------------------------------------------------------------------
# Where outputs go (docs/reliability.md): relative output paths resolve against the working
# directory, never against the checkout the code was imported from; refused folders; no-argument
# runs, empty case lists and the plot data write nothing they should not.
# ----------------------------------------------------------------------------------------
SMALL = ["+exp=table4", "sim.t_max=0.5", "output.progress=false", "output.write_figures=false",
         "output.write_trajectories=false"]


def _checkout_results():
    """Every file under results/ of the checkout the library is imported from, with its bytes."""
    from blfmpc.pipeline.paths import REPO

    return {str(p.relative_to(REPO)): p.read_bytes() for p in sorted((REPO / "results").glob("table[14]/**/*"))
            if p.is_file()}


def _entry(argv, capsys):
    from blfmpc.pipeline.entry import main

    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_outputs_go_under_the_working_directory_outside_any_checkout(tmp_path, monkeypatch, capsys):
    """Run from a folder outside any checkout: the table is written there and the printed path
    names it from there; the checkout the code comes from is untouched."""
    before = _checkout_results()
    work = tmp_path / "elsewhere"
    work.mkdir()
    monkeypatch.chdir(work)
    code, out, err = _entry(SMALL, capsys)
    assert code == 0, err
    assert load_metrics(work / "results" / "table4" / "metrics.json")["experiment"] == "table4"
    assert "wrote results/table4/metrics.json" in out, out
    assert _checkout_results() == before


def test_outputs_go_into_the_checkout_the_user_is_in(tmp_path, monkeypatch, capsys):
    """Run from the root of another checkout (conf/, pyproject.toml, src/blfmpc): its results/
    are written, not those of the checkout the editable install serves."""
    from blfmpc.pipeline.paths import REPO, is_checkout

    other = tmp_path / "clone"
    shutil.copytree(REPO / "conf", other / "conf")
    shutil.copy(REPO / "pyproject.toml", other / "pyproject.toml")
    (other / "src" / "blfmpc").mkdir(parents=True)
    assert is_checkout(other)
    before = _checkout_results()
    monkeypatch.chdir(other)
    code, out, err = _entry(["+exp=table1", "output.progress=false"], capsys)
    assert code == 0, err
    assert json.loads((other / "results" / "table1" / "manifest.json").read_text())["exp"] == "table1"
    assert _checkout_results() == before


def test_printed_paths_are_relative_under_the_working_directory_else_absolute(tmp_path, monkeypatch):
    from blfmpc.pipeline.paths import shown

    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    assert shown(tmp_path / "here" / "results" / "t") == "results/t" and shown("results/t") == "results/t"
    assert shown(tmp_path / "there" / "t") == str(tmp_path / "there" / "t")
    assert shown("../there/t") == str(tmp_path / "there" / "t")   # never a path relative to somewhere else


def test_a_path_outside_the_working_directory_is_printed_absolute(tmp_path, monkeypatch, capsys):
    work, target = tmp_path / "here", tmp_path / "there"
    work.mkdir()
    monkeypatch.chdir(work)
    code, out, err = _entry([*SMALL, f"output.results_dir={target}"], capsys)
    assert code == 0, err
    assert f"wrote {target / 'table4' / 'metrics.json'}" in out, out
    assert not (work / "results").exists()


@pytest.mark.slow
def test_the_console_command_writes_under_the_working_directory(tmp_path):
    """``python -m blfmpc`` (the console script's module) from a folder outside any checkout."""
    before = _checkout_results()
    env = {k: v for k, v in os.environ.items() if k != "BLFMPC_CONF"}
    res = subprocess.run([sys.executable, "-m", "blfmpc", *SMALL], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    assert "wrote results/table4/metrics.json" in res.stdout
    assert load_metrics(tmp_path / "results" / "table4" / "metrics.json")["experiment"] == "table4"
    assert _checkout_results() == before


@pytest.mark.parametrize("argv", [[], ["output.progress=false"]])
def test_no_experiment_prints_the_usage_and_writes_nothing(argv, tmp_path, monkeypatch, capsys):
    """``blfmpc`` / ``python -m blfmpc`` / ``python -m experiments.run`` without arguments print
    the usage and exit 2; overrides without +exp=NAME are one line; nothing is written."""
    before = _checkout_results()
    monkeypatch.chdir(tmp_path)
    code, out, err = _entry(argv, capsys)
    assert code == 2
    assert err.startswith("usage: python -m experiments.run") if not argv else \
        (len(err.splitlines()) == 1 and err.startswith("error: exp = None")), err
    assert list(tmp_path.iterdir()) == [] and _checkout_results() == before


def test_the_table1_stage_still_passes_its_experiment(tmp_path, monkeypatch, capsys):
    import shlex

    import yaml

    cmd = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["table1"]["cmd"]
    args = shlex.split(cmd)
    args = args[args.index("experiments.run") + 1:]
    assert "+exp=table1" in args
    monkeypatch.chdir(tmp_path)
    code, out, err = _entry(args, capsys)
    assert code == 0, err
    assert json.loads((tmp_path / "results" / "table1" / "manifest.json").read_text())["exp"] == "table1"


def test_an_empty_case_list_is_refused_and_the_table_kept(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    table = tmp_path / "results" / "table4"
    with TableWriter(table, {"experiment": "table4", "exp": "table4"}) as w:
        w.add_text(table / "metrics.json", "{}\n")
        w.add_text(table / "summary" / "row.json", "{}\n")
        w.commit()
    before = _snapshot(table)
    code, out, err = _entry(["+exp=table4", "experiment.cases=[]", "output.progress=false"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith("error: experiment.cases = []: must name at least one case"), err
    assert _snapshot(table) == before


@pytest.mark.parametrize("results_dir, rule", [("/", "file system root"), ("src", "checkout's own folder")])
def test_a_table_refuses_the_root_and_a_checkouts_sources(results_dir, rule, tmp_path, monkeypatch, capsys):
    from blfmpc.pipeline.paths import REPO

    monkeypatch.chdir(REPO if results_dir == "src" else tmp_path)
    before = sorted(p.name for p in (REPO / "src").iterdir())
    code, out, err = _entry([*SMALL, f"output.results_dir={results_dir}"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and rule in err, err
    assert err.startswith(f"error: output.results_dir = {results_dir!r}"), err
    assert not Path("/table4").exists() and sorted(p.name for p in (REPO / "src").iterdir()) == before


def test_a_table_refuses_a_folder_it_did_not_write(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    mine = tmp_path / "results" / "table4"
    mine.mkdir(parents=True)
    (mine / "important.csv").write_text("keep me\n")
    code, out, err = _entry(SMALL, capsys)
    assert code == 2 and "holds files this run did not write (important.csv)" in err, err
    assert sorted(p.name for p in mine.iterdir()) == ["important.csv"]


@pytest.mark.parametrize("override, rule", [
    ("output.figures_dir=results/table2", "lies in the output folder of the experiment 'table2'"),
    ("output.figures_dir=afile", "is a file, not a folder"),
    ("output.results_dir=afile", "is a file, not a folder"),
    ("output.figures_dir=afile/sub", "is a file, not a folder")])
def test_a_figures_folder_of_another_writer_or_a_file_as_a_folder_is_refused_before_the_run(
        tmp_path, monkeypatch, capsys, override, rule):
    """The figures folder, which several tables share and none claims, may not lie in another
    table's output folder; an output path that is (or lies under) an existing file is refused
    before anything runs, not after the run at the first write (exit 1, a half-committed table)."""
    monkeypatch.chdir(tmp_path)
    other = tmp_path / "results" / "table2"
    other.mkdir(parents=True)
    (other / "manifest.json").write_text(json.dumps({"experiment": "table2", "files": {}}))
    (tmp_path / "afile").write_text("a file\n")
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    code, out, err = _entry([*SMALL, override], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and rule in err, err
    assert err.startswith(f"error: {override.split('=')[0]} = "), err
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before


def test_plot_data_refuses_a_path_and_deletes_only_what_it_wrote(tmp_path, capsys):
    from blfmpc.pipeline import plot_data

    runs = tmp_path / "results" / "t" / "runs"
    runs.mkdir(parents=True)
    (runs / "a.csv").write_text("t,x,y,omega,psi\n0,0,0,0,0\n0.1,1,1,0,0\n")
    plots = tmp_path / "results" / "plots" / "t"
    plots.mkdir(parents=True)
    (plots / "important.csv").write_text("name,value\nx,1\n")
    (plots / "gone.csv").write_text("t,x,y,omega\n0,0,0,0\n")   # a thinned run that no longer exists
    written = plot_data.write(["t"], root=tmp_path)
    assert written == [plots / "a.csv"]
    assert sorted(p.name for p in plots.iterdir()) == ["a.csv", "important.csv"]
    user = tmp_path / "mine"
    (user / "runs").mkdir(parents=True)
    (user / "runs" / "a.csv").write_text("t,x,y,omega\n0,0,0,0\n")
    (user / "important.csv").write_text("keep me\n")
    assert plot_data.main([str(user)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"error: table = {str(user)!r}"), err
    assert sorted(p.name for p in user.iterdir()) == ["important.csv", "runs"]


def test_a_marine_sweep_writes_each_job_under_sweeps(tmp_path, monkeypatch, capsys):
    """``-m +exp=marine sim.t_max=10,20``: each job locks and writes results/sweeps/marine/<job>/,
    never results/marine/ (the grid's simulation is replaced by a stub that stops at once)."""
    from blfmpc.pipeline import marine_grid

    seen = []

    def stub(cfg, log):
        seen.append(cfg["sim"]["t_max"])
        return {"results": [], "interrupted": "stub"}

    monkeypatch.setattr(marine_grid, "execute", stub)
    monkeypatch.chdir(tmp_path)
    code = marine_grid.main(["-m", "sim.t_max=10,20", "output.progress=false"])
    capsys.readouterr()
    assert seen == [10, 20] and code == 130
    jobs = sorted(p.name for p in (tmp_path / "results" / "sweeps" / "marine").iterdir())
    assert jobs == ["000_sim.t_max=10", "001_sim.t_max=20"], jobs
    assert not (tmp_path / "results" / "marine").exists()


@pytest.mark.parametrize("tool", [["experiments.report"], ["experiments.bench", "--quick"], ["experiments.escape_timing"]])
def test_a_tool_that_rewrites_the_checkouts_documents_refuses_another_working_directory(tmp_path, tool):
    """experiments.report (README.md, REPLICATION.md, docs/index.md), experiments.bench
    (results/bench.json, docs/performance.md) and escape_timing without --out
    (results/table5_escape/timing.json) maintain the checkout the code comes from: run from
    another directory (here: outside any checkout, the tools importable from this one), each is
    refused in one line, exit 2, before it reads or writes anything of the checkout."""
    watched = [ROOT / "README.md", ROOT / "REPLICATION.md", ROOT / "docs" / "index.md", ROOT / "docs" / "performance.md",
               ROOT / "results" / "bench.json", ROOT / "results" / "table5_escape" / "timing.json"]
    before = {p: p.stat().st_mtime_ns for p in watched if p.exists()}
    res = subprocess.run([sys.executable, "-m", *tool], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": f"{ROOT / 'src'}{os.pathsep}{ROOT}"})
    assert res.returncode == 2, (res.stdout[-500:], res.stderr[-1000:])
    assert res.stderr.strip().startswith(f"error: working directory = '{tmp_path.resolve()}': {tool[0]}")
    assert len(res.stderr.strip().splitlines()) == 1
    assert {p: p.stat().st_mtime_ns for p in before} == before
    assert list(tmp_path.iterdir()) == []


def test_a_checkout_inside_another_checkouts_dvc_folder_decides_for_itself(tmp_path):
    """`dvc exp run --temp` runs the stages in a copy of the checkout under .dvc/tmp/exps/: the
    nearest checkout decides what is protected, so that copy's results/ are writable while the
    outer checkout's .dvc/ itself stays refused."""
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.io import refuse_checkout_folder

    def checkout(d):
        (d / "conf").mkdir(parents=True)
        (d / "conf" / "config.yaml").write_text("{}\n")
        (d / "pyproject.toml").write_text("")
        (d / "src" / "blfmpc").mkdir(parents=True)
        return d

    outer = checkout(tmp_path / "clone")
    inner = checkout(outer / ".dvc" / "tmp" / "exps" / "run" / "tmpabc")
    assert refuse_checkout_folder("output.results_dir", "results", inner / "results" / "table2") == inner / "results" / "table2"
    with pytest.raises(ConfigError, match=r"a checkout's own folder"):
        refuse_checkout_folder("output.results_dir", "x", outer / ".dvc" / "x")
    with pytest.raises(ConfigError, match=r"a checkout's own folder"):
        refuse_checkout_folder("output.results_dir", "x", inner / "src" / "x")
