"""Determinism of the outputs (interruption: tests/test_outputs.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _run(args, **kw):
    return subprocess.run([sys.executable, "-m", "experiments.run", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, **kw)


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.mark.slow   # default run near 90 s: runs in CI's -m slow pass
def test_same_config_gives_identical_bytes(tmp_path):
    """Two runs of one config: byte-identical metrics.json, trajectories and figures."""
    outs = []
    for name in ("a", "b"):
        res = _run(["+exp=table3", f"output.results_dir={tmp_path / name}", f"output.figures_dir={tmp_path / name / 'figs'}"])
        assert res.returncode == 0, res.stderr
        outs.append(_snapshot(tmp_path / name))
    assert outs[0].keys() == outs[1].keys()
    assert "table3/metrics.json" in outs[0] and "figs/fig06.png" in outs[0] and "figs/fig07.pdf" in outs[0]
    for key in outs[0]:
        assert outs[0][key] == outs[1][key], f"{key} differs between two identical runs"


def _index_reachable(py: Path) -> str | None:
    """None when ``py``'s pip reaches its package index (PyPI or the configured mirror), else why not."""
    probe = subprocess.run([str(py), "-m", "pip", "download", "--no-deps", "-q", "-d",
                            str(py.parent.parent / "probe"), "six"], capture_output=True, text=True, timeout=300)
    return None if probe.returncode == 0 else (probe.stderr.strip().splitlines() or ["pip download failed"])[-1]


@pytest.mark.slow
@pytest.mark.xdist_group("pip_on_the_checkout")   # pip writes build/ and src/blfmpc.egg-info here: one at a time
def test_wheel_install_runs_a_table_from_another_directory(tmp_path):
    """Build the wheel, install it with its dependencies from the package index into a fresh venv
    WITHOUT the system site-packages (so nothing this machine happens to have is used; pip's cache
    makes a rerun fast) and run one table from an empty directory: the config ships as package
    data, the outputs land under that directory with a verified manifest. Skipped, saying why,
    only when the index cannot be reached."""
    import os
    import shutil

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    isolated = subprocess.run([str(py), "-c", "import json, site; print(json.dumps(site.getsitepackages()))"],
                              capture_output=True, text=True, timeout=60)
    import json

    assert isolated.returncode == 0 and all(p.startswith(str(venv)) for p in json.loads(isolated.stdout)), isolated.stdout
    why = _index_reachable(py)
    if why is not None:
        pytest.skip(f"the package index is unreachable, so the wheel's dependencies cannot be installed: {why}")
    wheels = tmp_path / "wheels"
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(wheels)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    shutil.rmtree(ROOT / "build", ignore_errors=True)
    (wheel,) = wheels.glob("blfmpc-*.whl")
    inst = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)], capture_output=True,
                          text=True, timeout=1800)
    assert inst.returncode == 0, inst.stderr[-3000:]
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "BLFMPC_CONF")}
    where = subprocess.run([str(py), "-c", "import blfmpc.pipeline.config as c; print(c.conf_dir())"], cwd=work, env=env,
                           capture_output=True, text=True, timeout=120)
    assert where.returncode == 0 and where.stdout.strip().startswith(str(venv)), (where.stdout, where.stderr)

    def cli(*args, timeout=120):   # the installed console script, from the other directory
        return subprocess.run([str(venv / "bin" / "blfmpc"), *args], cwd=work, env=env, capture_output=True, text=True,
                              timeout=timeout)

    res = cli("+exp=table4", "sim.t_max=3", "output.progress=false", timeout=600)
    assert res.returncode == 0, res.stderr
    from blfmpc.pipeline.io import load_metrics

    doc = load_metrics(work / "results" / "table4" / "metrics.json")  # manifest verified
    assert doc["experiment"] == "table4" and (work / "paper_figures" / "fig08.png").exists()
    # the wheel ships the package blfmpc alone: the command-line logic is the library's
    assert not any(n.startswith("experiments") for n in wheel_files(wheel)), wheel_files(wheel)
    gone = subprocess.run([str(py), "-c", "import experiments"], cwd=work, env=env, capture_output=True, text=True,
                          timeout=60)
    assert gone.returncode != 0 and "No module named 'experiments'" in gone.stderr, gone.stderr
    search = cli("+exp=table5_search", "--help")
    assert search.returncode == 0 and search.stdout.startswith("usage: python -m experiments.run +exp=table5_search"), \
        search.stderr
    marine = cli("+exp=marine", "--help")   # the grid's runner is the library's
    assert marine.returncode == 0 and marine.stdout.startswith("usage: python -m experiments.marine"), marine
    bad = cli("+exp=marine", "plant=unicycle", timeout=300)
    assert bad.returncode == 2 and bad.stderr.startswith("error: plant.name = 'unicycle': must be marine"), bad
    assert not (work / "results" / "marine").exists()
    bench = cli("+exp=benchmark", "--help")   # the benchmark's command line is the library's
    assert bench.returncode == 0 and bench.stdout.startswith("usage: python -m experiments.benchmark"), bench
    bad = cli("+exp=benchmark", "benchmark.n_scenarios=0", timeout=300)
    assert bad.returncode == 2 and bad.stderr.startswith("error: benchmark.n_scenarios = 0"), bad
    assert not (work / "results" / "benchmark").exists()   # refused before anything is created


def wheel_files(wheel) -> list:
    """The top-level names inside a wheel (zip) file."""
    import zipfile
    from pathlib import PurePosixPath

    with zipfile.ZipFile(wheel) as z:
        return sorted({PurePosixPath(n).parts[0] for n in z.namelist()}, key=str)
