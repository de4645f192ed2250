"""Issue 12's grid: ``python -m experiments.marine [key=value ...]`` (``+exp=marine`` is implied).

The same command as ``python -m experiments.run +exp=marine`` and ``python -m blfmpc +exp=marine``:
the grid's runner is ``blfmpc.pipeline.marine_grid`` (its module text says what the grid runs and
writes), whose ``main`` this is; its names are re-exported here for the other modules of
experiments/.
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import or Hydra
    from blfmpc.pipeline import guard as _guard

    _guard.install()
    _guard.checkpoint("start")

from blfmpc.pipeline.marine_grid import (DIRECTION_NAMES, THIN, USAGE, apply_set, check_grid_config,  # noqa: E402,F401
                                         deadzone_section, execute, fig_success, fig_traj, grid_arms, grid_points,
                                         main, point_config, run, run_id, run_task, still_distance, success_table,
                                         success_text, summarise, summary_rows, tasks)

if __name__ == "__main__":
    _guard.entry(main)
