"""Run one paper table: ``python -m experiments.run +exp=table5 [key=value ...]``.

The single entry point of every experiment (``+exp=marine``, ``+exp=table5_search`` and
``+exp=benchmark`` go to their own runners): ``blfmpc.pipeline.entry.main``, the same command
as ``python -m blfmpc`` and the ``blfmpc`` console script. The tables' runner is
``blfmpc.pipeline.tables`` (re-exported here for the other modules of experiments/).
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import or Hydra
    from blfmpc.pipeline import guard as _guard

    _guard.install()
    _guard.checkpoint("start")

from blfmpc.pipeline.entry import main  # noqa: E402,F401
from blfmpc.pipeline.tables import (ROOT, USAGE, check, execute, figure_owners, output_dirs,  # noqa: E402,F401
                                    perturbed_spec, probe_run, run, stability_draws, summary_table)

if __name__ == "__main__":
    _guard.entry(main)
