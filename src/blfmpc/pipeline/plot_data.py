"""Thin copies of the trajectories for DVC's data plots (``dvc plots show``):

    python -m experiments.plot_data table2 table3 ...

reads every ``results/<table>/runs/<run_id>.csv`` and writes ``results/plots/<table>/<run_id>.csv``
(both under the working directory) with the columns t, x, y, omega, one row per ``STEP`` seconds of simulated time (the first row at
or after each multiple of it) and the last row. DVC embeds every row and column of a plotted file
in its HTML page, so the full trajectories (17 columns every 0.01 s, 39,000 rows) would make a
page of tens of megabytes; these files are small enough to commit, so the data plots work in a
fresh clone before ``dvc repro`` has rebuilt the cached trajectories. The paper figures stay the
exact record (image plots).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from blfmpc.pipeline.paths import output_root, shown

STEP = 0.05  # s
COLUMNS = ("t", "x", "y", "omega")
HEADER = ",".join(COLUMNS)   # the first line of every file this module writes


def thin(frame):
    """Rows of ``frame`` (a trajectory with column t) kept for plotting: the first at or after each
    multiple of STEP, and the last."""
    t = frame["t"].to_numpy()
    keep = np.r_[True, np.diff(np.floor(t / STEP + 1e-9)) > 0]
    keep[-1] = True
    return frame.loc[keep, list(COLUMNS)]


def written_here(path: Path) -> bool:
    """``path`` is a thinned trajectory (its first line is `HEADER`): a file this module wrote."""
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            return fh.readline().rstrip("\r\n") == HEADER
    except OSError:
        return False


def write(tables: list[str], root: Path | None = None) -> list[Path]:
    """Write the thinned trajectories of ``tables`` (names of folders under ``<root>/results``;
    root: the working directory) to ``<root>/results/plots/<table>/``; delete the thinned files
    there of runs that are gone, never a file this module did not write (`written_here`)."""
    import pandas as pd

    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.benchmark.spec import NAME_RULE
    from blfmpc.pipeline.io import atomic_write_text

    root = output_root() if root is None else Path(root)
    sources = {}
    for table in tables:  # check every table before writing anything
        if not re.fullmatch(NAME_RULE, table) or table == "plots":
            raise ConfigError("table", table, "must be a table's name (a folder of results/ other than plots: "
                                              "letters, digits, '_', '.', '-'), not a path")
        src = root / "results" / table / "runs"
        sources[table] = sorted(src.glob("*.csv"))
        if not sources[table]:
            raise ConfigError("table", table, f"has no trajectories in {shown(src)} (run `dvc repro` first)")
    written = []
    for table, files in sources.items():
        dst = root / "results" / "plots" / table
        for path in files:
            out = dst / path.name
            atomic_write_text(out, thin(pd.read_csv(path)).to_csv(index=False, float_format="%.6g"))
            written.append(out)
        for stale in dst.glob("*.csv"):
            if stale not in written and written_here(stale):
                stale.unlink()
    return written


def main(argv=None) -> int:
    from blfmpc.pipeline.helptext import answer_help

    if answer_help(argv, __doc__, "usage: python -m experiments.plot_data [TABLE ...]"):
        return 0
    from blfmpc.errors import ConfigError

    tables = sys.argv[1:] if argv is None else list(argv)
    try:
        written = write(tables)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {len(written)} thinned trajectories under {shown(output_root() / 'results' / 'plots')}/")
    return 0
