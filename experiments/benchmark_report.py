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

USAGE = "usage: python -m experiments.benchmark_report [path/to/aggregates.json]"


def main(argv=None) -> int:
    """Read the aggregates document (default: results/benchmark/aggregates.json) and print
    :func:`blfmpc.analysis.benchmark_claims.section` of it (and ``peers_section`` when it has
    peer arms)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        print(f"{USAGE}\n\n{__doc__.strip()}")
        return 0
    extra = [a for a in argv if a.startswith("-")] or argv[1:]
    if extra:
        print(f"error: {extra[0]!r}: {'unknown option' if extra[0].startswith('-') else 'unexpected argument'} ({USAGE})",
              file=sys.stderr)
        return 2
    path = Path(argv[0] if argv else Path(__file__).resolve().parent.parent / "results" / "benchmark" / "aggregates.json")
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        print(f"error: aggregates = {str(path)!r}: cannot be read as JSON ({exc})", file=sys.stderr)
        return 2
    print(section(doc), end="")
    peers = peers_section(doc)
    if peers:
        print("\n" + peers, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
