"""Write ``REPLICATION.md``, README's short summary list and the summary paragraph of the docs'
home page (``docs/index.md``): ``python -m experiments.report``.

The verdict rules are ``blfmpc.analysis.claims``; the claims table's rows (the runs each claim
reads, the verdicts, what we measured in words) ``blfmpc.pipeline.claim_rows``; loading the
metrics and the Markdown ``blfmpc.pipeline.report``, whose ``main`` this is.
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import
    from blfmpc.pipeline import guard as _guard

    _guard.install()

from blfmpc.pipeline.report import TABLES, main, readme_summary, render  # noqa: E402,F401

if __name__ == "__main__":
    _guard.entry(main)
