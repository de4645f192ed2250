"""Shared command-line plumbing: compose a Hydra config with the Compose API, turn every
configuration problem into one line on stderr and exit code 2, and expand ``-m`` sweeps with
Hydra's own override parser and basic sweeper."""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Callable, Sequence

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
EXIT_CONFIG = 2
EXIT_INTERRUPTED = 130


class CLIError(Exception):
    """A command-line or composition problem, printed as one line with exit code 2."""


class Interrupted(Exception):
    """Raised when SIGINT/SIGTERM arrives outside a simulation loop."""


def _raise_interrupt(signum, frame):  # noqa: ARG001
    raise Interrupted(signal.Signals(signum).name)


def _first_line(exc: BaseException) -> str:
    """One line for a Hydra/OmegaConf error: the first message in the cause chain that names a
    ``full_key`` (as ``key: message``), else the outermost message's first line."""
    e: BaseException | None = exc
    while e is not None:
        text = str(e)
        if "full_key:" in text:
            key = text.split("full_key:", 1)[1].split()[0]
            return f"{key}: {text.strip().splitlines()[0]}"
        e = e.__cause__ or e.__context__
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def available_experiments() -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / "exp").glob("*.yaml"))


def compose(overrides: Sequence[str]):
    """Compose ``conf/config.yaml`` with ``overrides``; raises CLIError with one line on error."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from blfmpc.config import Config

    for ov in overrides:
        key, _, value = ov.lstrip("+~").partition("=")
        if key == "exp" and value not in available_experiments():
            raise CLIError(f"exp = {value!r}: unknown experiment (available: {', '.join(available_experiments())})")
    ConfigStore.instance().store(name="base_schema", node=Config)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True)
    except Exception as exc:  # Hydra and OmegaConf raise many types; all are config errors here
        raise CLIError(_first_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()


def sweep(overrides: Sequence[str]) -> list[list[str]]:
    """Expand ``a=1,2 b=x,y`` into the cartesian product of override lists (Hydra's sweeper)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
        batches = BasicSweeper.split_arguments(parsed, None)
    except Exception as exc:
        raise CLIError(_first_line(exc)) from None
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
    except (CLIError, ConfigError) as exc:
        print(f"error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return EXIT_CONFIG
    except (KeyboardInterrupt, Interrupted):
        print("interrupted: previous results were left intact", file=sys.stderr)
        return EXIT_INTERRUPTED
