"""Thin copies of the trajectories for DVC's data plots (``dvc plots show``):
``blfmpc.pipeline.plot_data``.

    python -m experiments.plot_data table2 table3 ...
"""

from __future__ import annotations

import sys

from blfmpc.pipeline.plot_data import COLUMNS, STEP, main, thin, write  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
