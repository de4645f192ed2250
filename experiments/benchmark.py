"""The Monte Carlo benchmark's command line: ``python -m experiments.benchmark [benchmark=ci] key=value ...``
(the same as ``python -m experiments.run +exp=benchmark`` and ``blfmpc +exp=benchmark``). Its
text and logic are the library's ``blfmpc.pipeline.benchmark_cli`` (``--help`` prints it)."""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import
    from blfmpc.pipeline import guard as _guard

    _guard.install()

import sys  # noqa: E402

from blfmpc.pipeline.benchmark_cli import STALE, USAGE, main  # noqa: E402,F401

if __name__ == "__main__":
    sys.exit(main())
