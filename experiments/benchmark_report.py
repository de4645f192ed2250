"""Print the "Beyond the paper's scenarios" section of REPLICATION.md (issue 9) from a
benchmark's ``aggregates.json``; the claims and verdict rules are the library's
:mod:`blfmpc.analysis.benchmark_claims`.

    python -m experiments.benchmark_report [results/benchmark/aggregates.json]   # prints the section
    python -m experiments.benchmark_report results/benchmark_peers/aggregates.json  # the peer methods' section

Exit codes: 0 printed, 2 the file cannot be read as JSON (one line).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from blfmpc.analysis.benchmark_claims import peers_section, section

from blfmpc.errors import ConfigError, require_regular_file
from experiments._cli import path_argument, report

USAGE = "usage: python -m experiments.benchmark_report [path/to/aggregates.json]"
AGGREGATE_KEYS = ("n_scenarios", "set", "scenarios_with_path", "constructions", "arms", "rates", "comparisons")
MAX_BYTES = 64 * 2 ** 20   # the committed aggregates are < 1 MiB; /dev/zero read as text grew to 7 GB


def main(argv=None) -> int:
    """Read the aggregates document (default: results/benchmark/aggregates.json) and print
    :func:`blfmpc.analysis.benchmark_claims.section` of it (and ``peers_section`` when it has
    peer arms)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        print(f"{USAGE}\n\n{__doc__.strip()}")
        return 0
    given, code = path_argument(argv, USAGE)
    if code is not None:
        return code
    path = Path(given or Path(__file__).resolve().parent.parent / "results" / "benchmark" / "aggregates.json")
    try:
        doc = json.loads(require_regular_file("aggregates", path, max_bytes=MAX_BYTES).read_text())
    except ConfigError as exc:
        return report(exc)
    except (OSError, UnicodeDecodeError, ValueError) as exc:   # JSONDecodeError is a ValueError
        print(f"error: aggregates = {str(path)!r}: cannot be read as JSON ({exc})", file=sys.stderr)
        return 2
    missing = [k for k in AGGREGATE_KEYS if k not in doc] if isinstance(doc, dict) else list(AGGREGATE_KEYS)
    if missing:
        print(f"error: aggregates = {str(path)!r}: not a benchmark's aggregates.json (lacks {', '.join(missing)}; "
              "python -m experiments.benchmark writes it)", file=sys.stderr)
        return 2
    try:
        text = section(doc)
        peers = peers_section(doc)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        print(f"error: aggregates = {str(path)!r}: malformed entry ({type(exc).__name__}: {exc}); rerun "
              "python -m experiments.benchmark", file=sys.stderr)
        return 2
    print(text, end="")
    if peers:
        print("\n" + peers, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
