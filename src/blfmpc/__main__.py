"""``python -m blfmpc +exp=NAME [key=value ...]`` (and the ``blfmpc`` console script a wheel
installs): the one entry point for every experiment, ``python -m experiments.run`` under the
package's own name (the paper tables, rotated, table5_escape, marine, table5_search and the
benchmarks; ``--help`` lists them). It is ``blfmpc.pipeline.entry.main``: the command-line
logic lives in the library, so a wheel ships only the package ``blfmpc`` (its configs as the
package data ``blfmpc/conf``); the marine grid's and the benchmark's runners included.
"""

from __future__ import annotations


def main() -> None:
    """Install the signal guard first, then run ``blfmpc.pipeline.entry.main`` on ``sys.argv``
    (exit code as ``python -m experiments.run``)."""
    from blfmpc.pipeline import guard

    guard.install()
    guard.checkpoint("start")
    from blfmpc.pipeline.entry import main as run_main   # the single entry point (issue 19, item 4)

    guard.entry(run_main)


if __name__ == "__main__":
    main()
