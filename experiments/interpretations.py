"""Run every interpretation variant of ``conf/interpretations.yaml`` and write
``results/interpretations/metrics.json``: ``blfmpc.pipeline.interpretations``.

    python -m experiments.interpretations
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import or Hydra
    from blfmpc.pipeline import guard as _guard

    _guard.install()

from blfmpc.pipeline.interpretations import KEEP, load_choices, main, run_all  # noqa: E402,F401

if __name__ == "__main__":
    _guard.entry(main)
