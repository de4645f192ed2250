"""Determinism of the outputs (interruption: tests/test_outputs.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
