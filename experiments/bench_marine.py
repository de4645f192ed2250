"""Closed-loop speed of the marine plant (issue 12), and a preview of the paper's scenarios on it.

    python -m experiments.bench_marine            # Tables 4-6, both integrators
    python -m experiments.bench_marine --quick    # Table 4 only
    python -m experiments.bench_marine --current 0.2 1.5708 --deadzone 0.1 --integrators euler
    python -m experiments.bench_marine --quick --observer --integrators euler   # issue 21: the observer on

The library's ``blfmpc.pipeline.bench_marine`` (its module text says what each line measures),
whose ``main`` this is.
"""

from __future__ import annotations

from blfmpc.pipeline.bench_marine import STEPPERS, closed_loop, main, plant_only  # noqa: F401

if __name__ == "__main__":
    raise SystemExit(main())
