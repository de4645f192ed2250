"""The package builds without a deprecation from its build backend, and its metadata names the
licence as an SPDX expression (PEP 639; setuptools removes the TOML-table form after 2027-02-18)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
@pytest.mark.xdist_group("pip_on_the_checkout")   # pip writes build/ and src/blfmpc.egg-info here: one at a time
def test_the_wheel_builds_without_deprecations_and_names_its_licence_in_spdx(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-v", "-w", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    shutil.rmtree(ROOT / "build", ignore_errors=True)
    assert out.returncode == 0, out.stderr[-3000:]
    log = out.stdout + out.stderr
    assert "DeprecationWarning" not in log, [line for line in log.splitlines() if "Deprecation" in line][:5]
    (wheel,) = tmp_path.glob("blfmpc-*.whl")
    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    assert "License-Expression: MIT" in meta.splitlines()
