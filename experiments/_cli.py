"""Shared command-line plumbing: compose the config (``blfmpc.config.compose``, Hydra's Compose
API), turn every configuration problem into one line on stderr and exit code 2, and expand
``-m`` sweeps with Hydra's own override parser and basic sweeper."""

from __future__ import annotations

import signal
import sys
from typing import Callable, Sequence

from blfmpc.config import compose
from blfmpc.errors import CompositionError

EXIT_CONFIG = 2
EXIT_INTERRUPTED = 130


class Interrupted(Exception):
    """Raised when SIGINT/SIGTERM arrives outside a simulation loop."""


def _raise_interrupt(signum, frame):  # noqa: ARG001
    raise Interrupted(signal.Signals(signum).name)


def sweep(overrides: Sequence[str]) -> list[list[str]]:
    """Expand ``a=1,2 b=x,y`` into the cartesian product of override lists (Hydra's sweeper)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
        batches = BasicSweeper.split_arguments(parsed, None)
    except Exception as exc:
        raise CompositionError(f"cannot parse the overrides: {str(exc).strip().splitlines()[0]}") from None
    return [job for batch in batches for job in batch]


def main_with(argv: Sequence[str], job: Callable[[dict, list[str], int | None], int]) -> int:
    """Parse ``[-m] overrides...``, compose each job's config and call ``job(cfg, overrides,
    index)``. Config problems print ``error: <one line>`` and give exit code 2."""
    from blfmpc.errors import ConfigError

    argv = list(argv)
    multirun = any(a in ("-m", "--multirun") for a in argv)
    overrides = [a for a in argv if a not in ("-m", "--multirun")]
    bad = [a for a in overrides if a.startswith("-")]
    if bad:
        print(f"error: unknown option {bad[0]!r} (usage: python -m experiments.run [-m] +exp=tableN key=value ...)",
              file=sys.stderr)
        return EXIT_CONFIG
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        jobs = sweep(overrides) if multirun else [overrides]
        code = 0
        for i, ov in enumerate(jobs):
            cfg = compose(ov)
            if multirun:
                print(f"[multirun {i + 1}/{len(jobs)}] {' '.join(ov)}", file=sys.stderr)
            code = max(code, job(cfg, ov, i if multirun else None))
        return code
    except (CompositionError, ConfigError) as exc:
        print(f"error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return EXIT_CONFIG
    except (KeyboardInterrupt, Interrupted):
        print("interrupted: previous results were left intact", file=sys.stderr)
        return EXIT_INTERRUPTED
