"""Atomic outputs under interruption, and determinism of the outputs."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _run(args, **kw):
    return subprocess.run([sys.executable, "-m", "experiments.run", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, **kw)


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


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


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_leaves_previous_results_intact(tmp_path, sig):
    res_dir, fig_dir = tmp_path / "results", tmp_path / "figs"
    base = [f"output.results_dir={res_dir}", f"output.figures_dir={fig_dir}"]
    good = _run(["+exp=table4", *base])
    assert good.returncode == 0, good.stderr
    before = _snapshot(tmp_path)
    # a long run of the same table (slow back-end, long horizon) that we stop midway
    proc = subprocess.Popen([sys.executable, "-m", "experiments.run", "+exp=table4", "mpc.backend=cvxpy",
                             "sim.t_max=400", "experiment.cases.0.target=[40.0,60.0]", *base],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # composing and building takes ~1.5 s; the simulation then runs for minutes
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "interrupted" in err and "intact" in err
    assert "Traceback" not in err
    assert _snapshot(tmp_path) == before, "an interrupted run changed or added files"
    assert not list(tmp_path.rglob("*.tmp"))
