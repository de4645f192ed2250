"""A plugin package outside the repository (tests/plugin_pkg, copied to a temporary directory)
adds a controller with its own config section, a plant and an obstacle construction through
entry points; installed into a fresh venv next to this repository, each runs in
``experiments.run`` (a third method on Table 4, its figure included) and in
``experiments.benchmark`` (as arms), with no edit under src/ or conf/ (issue 19, items 1 and 7).

The venv sees the packages of the environment running the tests (numpy, cvxpy, Hydra, ...: a
``.pth`` file lists its site directories; ``--system-site-packages`` would give the base
interpreter's instead, which in a virtual environment has none of them); pip installs this repository (editable, ``--no-deps``: the venv's blfmpc must be this worktree)
and the plugin (editable, ``--no-deps``), building both with pip's isolated build environment
(setuptools and wheel from the package index)."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = Path(__file__).resolve().parent / "plugin_pkg"
EXTENDING = (ROOT / "docs" / "extending.md").read_text()
# pytest-xdist: every test on one worker (the module's venv is built once), never beside the wheel build
# of tests/test_reliability.py (pip writes build/ and src/blfmpc.egg-info in the checkout)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("pip_on_the_checkout")]


@pytest.fixture(scope="module")
def plugin_venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plugin")
    pkg = tmp / "pkg"
    shutil.copytree(PKG, pkg, ignore=shutil.ignore_patterns("*.egg-info", "__pycache__", "build"))
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    child_site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                capture_output=True, text=True, check=True, timeout=120).stdout.strip()
    ours = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    (Path(child_site) / "test-environment.pth").write_text("".join(f"{d}\n" for d in ours))
    inst = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "-e", str(ROOT), "-e", str(pkg)],
                          capture_output=True, text=True, timeout=900)
    assert inst.returncode == 0, inst.stderr[-2000:]
    where = subprocess.run([str(py), "-c", "import blfmpc, blfmpc_toy_plugin; print(blfmpc.__file__); "
                                           "print(blfmpc_toy_plugin.__file__)"],
                           capture_output=True, text=True, cwd=tmp, timeout=120)
    lib, plugin = where.stdout.split()
    assert lib.startswith(str(ROOT / "src")), lib          # this worktree, not another checkout
    assert plugin.startswith(str(pkg)), plugin             # the plugin lives outside the repository
    work = tmp / "work"
    work.mkdir()
    return py, tmp, work


def _run(py, cwd, *args, timeout=900):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "BLFMPC_CONF")}
    return subprocess.run([str(py), "-m", *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)


def _status(root: Path) -> str:
    return subprocess.run(["git", "status", "--porcelain", "--", "src", "conf"], capture_output=True, text=True,
                          cwd=root).stdout


def _recipe_commands(tmp: Path) -> list[list[str]]:
    """The ``python -m ...`` commands of docs/extending.md's "A plugin package" recipe, with /tmp/plugin
    (its output directory) moved under ``tmp``."""
    text = EXTENDING[EXTENDING.index("## A plugin package"):]
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1).replace("\\\n", " ")
    cmds = [shlex.split(line.replace("/tmp/plugin", str(tmp / "plugin"))) for line in block.splitlines()
            if line.startswith("python -m ")]
    assert [c[2] for c in cmds] == ["experiments.run", "experiments.run", "experiments.benchmark"]
    return [c[2:] for c in cmds]


def test_the_plugin_is_a_third_method_on_table4_with_its_section_plant_and_construction(plugin_venv):
    py, tmp, work = plugin_venv
    before = _status(ROOT)
    out = tmp / "plugin"
    first, second, _ = _recipe_commands(tmp)
    # the recipe's commands are the checkout's command-line modules (experiments/ is not installed): run
    # there; the installed entry point `python -m blfmpc` is the same command from anywhere else
    r = _run(py, ROOT, *first, "output.progress=false")
    assert r.returncode == 0, r.stderr
    elsewhere = _run(py, work, "blfmpc", *[a for a in first[1:] if not a.startswith("output.")],
                     "output.progress=false", f"output.results_dir={out}/a2",
                     f"output.figures_dir={out}/a2/figures")
    assert elsewhere.returncode == 0, elsewhere.stderr
    assert (json.loads((out / "a2" / "table4" / "metrics.json").read_text())["runs"]
            == json.loads((out / "a" / "table4" / "metrics.json").read_text())["runs"])
    doc = json.loads((out / "a" / "table4" / "metrics.json").read_text())
    assert set(doc["runs"]) == {"case1__proposed__exact", "case1__go_to_goal"}
    plug = doc["runs"]["case1__go_to_goal"]
    assert plug["label"] == "go-to-goal" and "S_final" not in plug and "clearance_m" in plug
    assert (out / "a" / "figures" / "fig08.png").stat().st_size > 0
    row = next(line for line in r.stdout.splitlines() if line.startswith("case1__go_to_goal"))
    assert re.search(r"\s-\s", row)   # the metrics it cannot have print as '-'

    # the plugin's plant and construction on the same table, with their own parameters
    r = _run(py, ROOT, *second, "output.progress=false")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "b" / "table4" / "metrics.json").read_text())
    assert doc["runs"]["case1__proposed__exact"]["label"].endswith(", bounding-box ellipse model (Eq. 11 exact)")
    cols = (out / "b" / "table4" / "runs" / "case1__go_to_goal.csv").read_text().splitlines()[0].split(",")
    assert "u" in cols and "u_cmd" in cols            # the lagged plant's state and input were integrated

    # a bad value of the plugin's section is one line, exit 2
    r = _run(py, work, "blfmpc", "+exp=table4", "experiment.methods=[go_to_goal]", "go_to_goal.gain=-1",
             f"output.results_dir={out}/c", "output.write_figures=false")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert re.fullmatch(r"error: go_to_goal\.gain = -1(\.0)?: must be > 0", lines[0]), lines
    assert _status(ROOT) == before


def test_the_plugin_runs_as_benchmark_arms(plugin_venv):
    py, tmp, work = plugin_venv
    before = _status(ROOT)
    out = tmp / "plugin" / "bench"
    *_, bench = _recipe_commands(tmp)
    r = _run(py, ROOT, *bench, "benchmark.workers=1", "benchmark.gallery.per_arm=1", "output.progress=false")
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads((out / "aggregates.json").read_text())
    assert [a["name"] for a in doc["arms"]] == ["plugin", "plugin_unicycle", "bbox_mpc"]
    assert doc["constructions"] == {"bounding_ellipse": "Section 3.1's sqrt(2) ellipse of the shape's axis-aligned "
                                                        "bounding box"}
    assert doc["n_runs"] == 6
    assert {c["factor"] for c in doc["comparisons"]} == {"overrides", "controller"}
    assert (out / "paired_differences.png").exists() and (out / "rates_vs_density.png").exists()
    rows = {p.stem for p in (out / "summary").glob("*.json")}
    assert rows == {"plugin", "plugin_unicycle", "bbox_mpc"}
    assert _status(ROOT) == before


def test_the_conformance_walk_covers_the_plugins_entries(plugin_venv):
    """tests/test_registry.py's walk over every registered entry, run in the venv where the
    plugin is installed: its controller, plant and construction are held to the same rules."""
    py, tmp, work = plugin_venv
    # in one process (-o addopts= drops the ini's -n auto: the venv may lack pytest-xdist, and its workers
    # would print "[gw0] PASSED" lines, not the "<id> PASSED" ones read below)
    r = _run(py, work, "pytest", "-v", "-p", "no:cacheprovider", "-p", "no:xdist", "-o", "addopts=",
             str(ROOT / "tests" / "test_registry.py"), "-k", "test_every_")   # the walks, not tests that register names
    assert r.returncode == 0, r.stdout[-3000:]
    for test_id in ("controller_conforms_and_takes_one_table4_step[go_to_goal]",
                    "plant_conforms_and_takes_one_integration_step[lagged_unicycle]",
                    "display_name_and_encloses_the_shape[bounding_ellipse]"):
        assert re.search(re.escape(test_id) + r" PASSED", r.stdout), test_id
