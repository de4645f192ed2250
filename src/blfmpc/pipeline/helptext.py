"""``-h`` / ``--help`` for every entry point (issue 23 item 12), standard library only so that
it answers before any heavy import (``experiments/_help.py`` re-exports it for the checkout's wrappers)."""

from __future__ import annotations

import sys
from typing import Sequence


def answer_help(argv: Sequence[str] | None, doc: str | None, usage: str = "") -> bool:
    """When ``argv`` (default ``sys.argv[1:]``) holds ``-h`` or ``--help``: print ``usage`` and
    the module's ``doc`` to stdout and return True (the caller exits 0); else False."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not any(a in ("-h", "--help") for a in args):
        return False
    text = (doc or "").strip()
    print(f"{usage}\n\n{text}" if usage else text)
    return True


def library_module(argv: Sequence[str] | None, doc: str | None, name: str) -> int:
    """The ``python -m`` of a module without a command line of its own: ``--help`` prints its
    text (exit 0), anything else says so (exit 2)."""
    if answer_help(argv, doc, f"{name}: a helper module of the reports (no command line of its own)"):
        return 0
    print(f"error: {name} has no command line (python -m {name} --help)", file=sys.stderr)
    return 2
