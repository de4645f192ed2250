"""Table 5's trap, made robust or not (issue 11, item 6): ``python -m experiments.table5_search``
(also ``python -m experiments.run +exp=table5_search``): ``blfmpc.pipeline.table5_search``, whose
module text describes the search, its outputs and exit codes."""

from __future__ import annotations

import sys

from blfmpc.pipeline.table5_search import CONFIG, OUT, load_search, main, run_search  # noqa: F401

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
