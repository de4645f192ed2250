"""Print the report section "Escaping local minima" (issue 13) alone:
``python -m experiments.report_escape``. The section and its verdict rules are the library's
``blfmpc.analysis.escape_report``; reading results/table5_escape/ is
``blfmpc.pipeline.report.escape_main``."""

from __future__ import annotations

import sys

from blfmpc.analysis.escape_report import arrives, escape_section, guarantee_failures  # noqa: F401
from blfmpc.pipeline.report import escape_main as main

if __name__ == "__main__":
    sys.exit(main())
