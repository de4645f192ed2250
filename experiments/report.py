"""Write ``REPLICATION.md``, README's short summary list and the summary paragraph of the docs'
home page (``docs/index.md``): ``python -m experiments.report``.

The verdict rules are ``blfmpc.analysis.claims``; loading the metrics, selecting the runs, the
words and the Markdown are ``blfmpc.pipeline.report``, whose ``main`` this is.
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import
    from blfmpc.pipeline import guard as _guard

    _guard.install()

from blfmpc.pipeline.report import TABLES, main, readme_summary, render  # noqa: E402,F401

if __name__ == "__main__":
    _guard.entry(main)
