"""The optional dependencies (pyproject.toml's extras) and the one-line error when one is
missing: the numerical core (geometry, guidance, plants, sim, analysis) needs none of them.

=============  ======================================================================
``pipeline``   what ``dvc repro`` needs: dvc, pyarrow (the benchmark's Parquet chunks),
               joblib (process pools), tqdm (progress bars)
``cluster``    submitit (``benchmark.executor = slurm``)
``fast``       numba (the field's obstacle loop compiled; numpy without it)
=============  ======================================================================
"""

from __future__ import annotations

import importlib.util

from blfmpc.errors import ConfigError

EXTRAS = {"dvc": "pipeline", "pyarrow": "pipeline", "joblib": "pipeline", "tqdm": "pipeline",
          "submitit": "cluster", "numba": "fast"}


def available(module: str) -> bool:
    """Whether ``module`` can be imported (found on the path; not imported here)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(module: str, key: str, value, what: str = "") -> None:
    """ConfigError ``key = value: needs <module>[ what] (pip install blfmpc[<extra>])`` unless
    ``module`` is installed."""
    if not available(module):
        raise ConfigError(key, value, f"needs {module}{' ' + what if what else ''} (pip install blfmpc[{EXTRAS[module]}])")


def pool_size(requested: int, tasks: int) -> int:
    """The workers a process pool asked for ``requested`` gets for ``tasks`` tasks: at most one
    per task and one per core (``os.cpu_count()``), at least 1. More only queue on the cores
    (experiment.grid.jobs = 100000 pushed the load average to 75) and each one costs a process."""
    import os

    return max(1, min(int(requested), int(tasks), os.cpu_count() or 1))


def require_slurm(key: str, value, cluster: str) -> None:
    """ConfigError unless submitit is installed and, for ``cluster = slurm``, SLURM's ``sbatch``
    is on PATH (submitit's own check is a RuntimeError at the first submission)."""
    import shutil

    require("submitit", key, value)
    if cluster == "slurm" and shutil.which("sbatch") is None:
        raise ConfigError(key, value, "needs SLURM (sbatch is not on PATH): run on a SLURM login node, or set "
                                      "benchmark.executor=local (or benchmark.slurm.cluster=local to try the path)")
