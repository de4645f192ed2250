"""The optional dependencies (issue 19, extras): with dvc, submitit, numba, pyarrow, joblib and
tqdm made unimportable, the numerical core imports and simulates (numpy instead of numba), a
paper table runs, and what needs an extra says which one in one line (exit 2, nothing written)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXTRA_PACKAGES = ("dvc", "submitit", "numba", "pyarrow", "joblib", "tqdm")

BLOCKER = textwrap.dedent('''
    import sys

    class Blocked:
        """A meta-path finder that refuses the extras' packages (as if not installed)."""

        def __init__(self, names):
            self.names = set(names)

        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in self.names:
                raise ModuleNotFoundError(f"No module named {name!r} (blocked by the test)")
            return None

    sys.meta_path.insert(0, Blocked(sys.argv.pop(1).split(",")))
''')


def _python(tmp_path, body: str, block=EXTRA_PACKAGES, args=()):
    script = tmp_path / "blocked.py"
    script.write_text(BLOCKER + textwrap.dedent(body))
    # A script's own folder, not the working directory, heads sys.path: the checkout's experiments/
    # (not in the installed package) is put there as `python -m experiments.X` from the root would.
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, str(script), ",".join(block), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600, env=env)


def test_the_core_imports_and_simulates_without_the_extras(tmp_path):
    p = _python(tmp_path, '''
        import importlib, pkgutil
        import blfmpc

        for pkg in ("geometry", "guidance", "plants", "sim", "analysis"):
            mod = importlib.import_module(f"blfmpc.{pkg}")
            for info in pkgutil.walk_packages(mod.__path__, f"blfmpc.{pkg}."):
                importlib.import_module(info.name)
        from blfmpc.guidance import field
        assert field._compiled() is None          # numba blocked: the numpy path
        from blfmpc.pipeline.config import paper_params
        from blfmpc.geometry.obstacles import Ellipse
        from blfmpc.geometry.case import Scenario
        from blfmpc.guidance.controllers import ProposedController
        from blfmpc.plants import Unicycle
        from blfmpc.sim.simulate import simulate

        P = paper_params(["sim.t_max=2"])
        s = Scenario(start=(0.0, 0.0, 0.0), target=(5.0, 6.0),
                     obstacles=(Ellipse(center=(3.0, 3.0), a=2.0, b=1.0, R=1.0, K=80.0, sigma=0.25),))
        c = ProposedController(s.target, s.obstacles, P["field"], P["speed"], P["proposed"], P["mpc"])
        r = simulate(s.world, Unicycle(), c, P["sim"])
        leaked = sorted(m for m in sys.modules if m.split(".")[0] in {"dvc", "submitit", "numba", "pyarrow", "joblib", "tqdm"})
        print("ok", r.status, len(r), leaked)
    ''')
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("ok ") and p.stdout.strip().endswith("[]"), p.stdout


def test_a_paper_table_runs_without_the_extras(tmp_path):
    out = tmp_path / "out"
    p = _python(tmp_path, '''
        import runpy
        sys.argv[0] = "blfmpc"
        runpy.run_module("blfmpc", run_name="__main__")   # the installed package's entry point
    ''', args=("+exp=table4", "sim.t_max=1", "output.progress=false", "output.write_figures=false",
               f"output.results_dir={out}"))
    assert p.returncode == 0, p.stderr
    assert (out / "table4" / "metrics.json").exists()


@pytest.mark.slow   # a subprocess or a timed kill: the default run stays short; CI's -m slow runs it
def test_what_needs_an_extra_says_which_in_one_line(tmp_path):
    run = '''
        import runpy
        runpy.run_module("experiments.benchmark", run_name="__main__")
    '''
    out = tmp_path / "o"
    p = _python(tmp_path, run, args=("benchmark.n_scenarios=2", f"benchmark.out_dir={out}"))
    assert p.returncode == 2 and p.stderr == ("error: benchmark = 'ci': needs pyarrow for its chunk files (Parquet) "
                                              "(pip install blfmpc[pipeline])\n"), p.stderr
    p = _python(tmp_path, run, block=("submitit",), args=("benchmark.executor=slurm", f"benchmark.out_dir={out}"))
    assert p.returncode == 2 and p.stderr == "error: benchmark.executor = 'slurm': needs submitit (pip install blfmpc[cluster])\n", p.stderr
    p = _python(tmp_path, run, block=("joblib",), args=("benchmark.workers=2", f"benchmark.out_dir={out}"))
    assert p.returncode == 2 and p.stderr == ("error: benchmark.workers = 2: needs joblib for its process pool "
                                              "(pip install blfmpc[pipeline])\n"), p.stderr
    assert not (out / "marine" / "metrics.json").exists()   # (the grid is checked under the table's lock file)
    p = _python(tmp_path, '''
        import runpy
        runpy.run_module("experiments.marine", run_name="__main__")
    ''', block=("joblib",), args=("experiment.grid.jobs=2", f"output.results_dir={out}"))
    assert p.returncode == 2 and p.stderr == ("error: experiment.grid.jobs = 2: needs joblib for its process pool "
                                              "(pip install blfmpc[pipeline])\n"), p.stderr
    assert not (out / "marine" / "metrics.json").exists()   # (the grid is checked under the table's lock file)
