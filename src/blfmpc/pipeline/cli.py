"""Shared command-line plumbing of the entry points.

- `main_with` parses ``[-m] overrides...`` (``--help``; unknown options rejected), checks
  each override with Hydra's own parser (a parse error, a ``+`` that would add a key, names the
  key), composes each job's config (``blfmpc.pipeline.config.compose``) and calls the job.
- Every failure is one line on stderr: ``error: <config key path> = <value>: <rule>`` (values
  cut to 80 characters; the library raises with config key names, e.g. ``R_o``) and exit 2;
  I/O problems ``error: <file>: <what>`` and exit 1; an interruption exit 130 (the line is
  printed by ``blfmpc.pipeline.guard.run_main``).
- Heavy modules (Hydra, the library) are imported inside the functions, so an entry point can
  install ``blfmpc.pipeline.guard`` before any of them is loaded.
"""

from __future__ import annotations

import re
import sys
from typing import Callable, Sequence

EXIT_OK = 0
EXIT_IO = 1
EXIT_CONFIG = 2
EXIT_INTERRUPTED = 130
VALUE_CHARS = 80

# Overrides that may add a key with "+": only the experiment group.
ADDABLE = ("exp",)


def short(value, limit: int = VALUE_CHARS) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters."""
    from blfmpc.errors import short_repr

    return short_repr(value, limit)


def one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_error(key: str, value, rule: str) -> str:
    return f"error: {key} = {short(value)}: {one_line(rule)}"


class Override:
    """One command-line override as text: key (without ``+``/``~``), value text, prefix."""

    def __init__(self, text: str):
        self.text = text
        prefix = re.match(r"^(\+\+|\+|~)?", text).group(0)
        key, eq, value = text[len(prefix):].partition("=")
        self.prefix, self.key, self.value = prefix, key, (value if eq else None)


def check_overrides(overrides: Sequence[str]) -> None:
    """Parse each override with Hydra's parser; raise ConfigError naming the key for a parse
    error, a missing ``=``, a non-identifier key, or a ``+``/``++`` that would add a key."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from blfmpc.errors import ConfigError

    parser = OverridesParser.create()
    for text in overrides:
        ov = Override(text)
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*([./][A-Za-z0-9_]+)*(@[A-Za-z0-9_.]+)?", ov.key or ""):
            raise ConfigError(ov.key or "<override>", text, "not a config key path (expected key.sub=value)")
        if ov.value is None and ov.prefix != "~":
            raise ConfigError(ov.key, None, f"override {short(text)} has no '=value'")
        if ov.prefix in ("+", "++") and ov.key not in ADDABLE:
            raise ConfigError(ov.key, ov.value, f"unknown key: '{ov.prefix}' would add it, and only "
                                                f"+{'/+'.join(ADDABLE)}=... may be added (set existing keys as key=value)")
        try:
            parser.parse_override(text)
        except Exception as exc:  # noqa: BLE001 -- Hydra's parser raises HydraException and friends
            raise ConfigError(ov.key, ov.value, f"cannot parse the value ({one_line(str(exc).splitlines()[0])})") from None


def composition_error(message: str, overrides: Sequence[str]) -> str:
    """Turn ``blfmpc.pipeline.config.compose``'s one-line message (``key: text`` or free text) into
    ``error: key = value: rule``, the value taken from the override that set the key."""
    if re.match(r"^[\w.\[\]]+ = ", message):
        key, _, rest = message.partition(" = ")
        return f"error: {key} = {one_line(rest)}"[: 80 + 200]
    m = re.match(r"^([\w.\[\]]+): (.*)$", message)
    if m:
        key, rule = m.group(1), m.group(2)
        value = None
        for text in overrides:
            ov = Override(text)
            if ov.key == key or key.startswith(ov.key + ".") or ov.key.endswith("." + key) or ov.key == key.split(".")[-1]:
                value = ov.value
        for text in overrides:  # the override that names the key's last segment
            ov = Override(text)
            if value is None and ov.key.split(".")[-1] == key.split(".")[-1]:
                value, key = ov.value, ov.key
        rule = re.sub(r"\s*full_key:.*$", "", rule)
        return format_error(key, value, rule)
    joined = " ".join(overrides)
    return format_error("overrides", joined, message)


def sweep(overrides: Sequence[str]) -> list[list[str]]:
    """Expand ``a=1,2 b=x,y`` into the cartesian product of override lists (Hydra's sweeper)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from blfmpc.errors import CompositionError

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
        batches = BasicSweeper.split_arguments(parsed, None)
    except Exception as exc:  # noqa: BLE001
        raise CompositionError(f"cannot parse the overrides: {str(exc).strip().splitlines()[0]}") from None
    return [job for batch in batches for job in batch]


HYDRA_QUIET = ["hydra/job_logging=disabled", "hydra/hydra_logging=disabled", "hydra.output_subdir=null"]


class _Task:
    """The task function Hydra's launcher calls for each job (picklable, so joblib and submitit
    launchers can ship it): the job's plain config, its overrides and number go to ``job``;
    every failure becomes a printed line and an exit code, never an exception."""

    def __init__(self, job, total: int):
        self.job, self.total = job, total

    def __call__(self, cfg) -> int:
        from hydra.core.hydra_config import HydraConfig
        from omegaconf import OmegaConf

        hc = HydraConfig.get()
        overrides = [o for o in hc.overrides.task if not o.startswith("hydra")]
        index = int(hc.job.num)
        plain = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
        if plain.get("output", {}).get("progress"):
            print(f"[multirun {index + 1}/{self.total}] {' '.join(overrides)}", file=sys.stderr, flush=True)
        try:
            return self.job(plain, overrides, index)
        except KeyboardInterrupt:
            return EXIT_INTERRUPTED
        except Exception as exc:  # noqa: BLE001 -- one line per failed job, the sweep goes on
            try:
                return report(exc, overrides)
            except Exception:  # noqa: BLE001
                print(f"error: job {index}: {type(exc).__name__}: {one_line(str(exc))}", file=sys.stderr)
                return EXIT_CONFIG


def launch(overrides: Sequence[str], job, total: int) -> int:
    """Run a sweep through Hydra's own sweeper and launcher (``hydra/launcher=joblib`` runs the
    jobs in parallel, ``submitit_local``/``submitit_slurm`` as batch jobs); Hydra's own output
    directory is a temporary one (each job writes results/sweeps/<table>/<job>/ itself).
    Returns the largest exit code of the jobs."""
    import shutil
    import tempfile

    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_config_search_path
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    from blfmpc.pipeline.config import conf_dir, config_schema

    ConfigStore.instance().store(name="base_schema", node=config_schema())
    GlobalHydra.instance().clear()
    scratch = tempfile.mkdtemp(prefix="blfmpc-hydra-")
    try:
        hydra = Hydra.create_main_hydra2("blfmpc", create_config_search_path(str(conf_dir())))
        returns = hydra.multirun("config", _Task(job, total),
                                 [*overrides, *HYDRA_QUIET, f"hydra.sweep.dir={scratch}"],
                                 with_log_configuration=False)
    finally:
        GlobalHydra.instance().clear()
        shutil.rmtree(scratch, ignore_errors=True)
    codes = []
    for batch in returns or []:
        for ret in batch:
            value = getattr(ret, "_return_value", None)
            codes.append(value if isinstance(value, int) else EXIT_CONFIG)
    return max(codes, default=EXIT_OK)


def quiet_warnings() -> None:
    """Hydra's deprecation notes would add lines to stderr; the entry points print none."""
    import warnings

    warnings.filterwarnings("ignore", message=".*version_base.*")
    warnings.filterwarnings("ignore", message=".*already registered.*")
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    warnings.filterwarnings("ignore", module="hydra")


def report(exc: BaseException, overrides: Sequence[str] = ()) -> int:
    """Print the one line for ``exc`` and return its exit code."""
    from blfmpc.errors import CompositionError, ConfigError
    from blfmpc.pipeline.io import LockBusy, OutputError

    if isinstance(exc, LockBusy):
        print(f"error: {one_line(str(exc), 400)}", file=sys.stderr)
        return EXIT_IO
    if isinstance(exc, ConfigError):
        print(format_error(exc.key, exc.value, exc.rule), file=sys.stderr)
        return EXIT_CONFIG
    if isinstance(exc, CompositionError):
        print(composition_error(str(exc).strip().splitlines()[0] if str(exc).strip() else "cannot compose",
                                overrides), file=sys.stderr)
        return EXIT_CONFIG
    if isinstance(exc, OutputError):
        print(f"error: {one_line(str(exc), 400)}", file=sys.stderr)
        return EXIT_CONFIG
    if isinstance(exc, MemoryError):
        print("error: out of memory (lower sim.t_max, raise sim.dt or shorten mpc.p; output.max_rows bounds "
              "the size)", file=sys.stderr)
        return EXIT_CONFIG
    if isinstance(exc, OSError):
        where = exc.filename if getattr(exc, "filename", None) else "output"
        print(f"error: {where}: cannot write or read ({exc.strerror or type(exc).__name__})", file=sys.stderr)
        return EXIT_IO
    raise exc


def main_with(argv: Sequence[str], job: Callable[[dict, list[str], int | None], int], usage: str = "",
              prepare: Callable[[dict, list[str], int | None], None] | None = None) -> int:
    """Parse ``[-m] overrides...``, compose each job's config and call ``job(cfg, overrides,
    index)``; every failure is one line on stderr (see the module doc). In a sweep every job is
    composed and ``prepare``d (validated) before the first one runs."""
    from blfmpc.pipeline import guard
    from blfmpc.errors import CompositionError, ConfigError
    from blfmpc.pipeline.io import LockBusy, OutputError

    argv = list(argv)
    if any(a in ("-h", "--help") for a in argv):
        print(usage or __doc__)
        return EXIT_OK
    show_cfg = None
    if "--cfg" in argv or "-c" in argv:  # Hydra's --cfg job: print the composed job config, run nothing
        i = argv.index("--cfg") if "--cfg" in argv else argv.index("-c")
        show_cfg = argv[i + 1] if i + 1 < len(argv) else None
        if show_cfg != "job":
            print(f"error: --cfg = {short(show_cfg)}: must be job (the composed job config)", file=sys.stderr)
            return EXIT_CONFIG
        del argv[i:i + 2]
    multirun = any(a in ("-m", "--multirun") for a in argv)
    overrides = [a for a in argv if a not in ("-m", "--multirun")]
    bad = [a for a in overrides if a.startswith("-")]
    if bad:
        print(f"error: {short(bad[0])}: unknown option (usage: python -m experiments.run [-m] +exp=tableN "
              f"key=value ...; --help)", file=sys.stderr)
        return EXIT_CONFIG
    quiet_warnings()
    hydra_ovs = [a for a in overrides if Override(a).key.split("/")[0].split(".")[0] == "hydra"]
    overrides = [a for a in overrides if a not in hydra_ovs]
    ov_now: list[str] = overrides
    try:
        if hydra_ovs and not multirun:
            raise ConfigError(Override(hydra_ovs[0]).key, Override(hydra_ovs[0]).value,
                              "Hydra's own settings (launcher, sweeper) apply to -m sweeps only")
        check_overrides(overrides)
        guard.checkpoint("parsed")
        from blfmpc.pipeline.config import compose

        if show_cfg:
            import yaml

            for ov in (sweep(overrides) if multirun else [overrides]):
                print(yaml.safe_dump(compose(ov), sort_keys=False), end="")
            return EXIT_OK
        jobs = sweep(overrides) if multirun else [overrides]
        if multirun:
            for i, ov in enumerate(jobs):  # every job is checked before any runs: one line for a bad sweep
                ov_now = ov
                cfg = compose(ov)
                if prepare is not None:
                    prepare(cfg, ov, i)
        if multirun:
            try:
                return launch([*overrides, *hydra_ovs], job, len(jobs))
            except Exception as exc:   # Hydra's own composition of the sweep, before any job runs
                from hydra.errors import HydraException
                from omegaconf.errors import OmegaConfBaseException

                if not isinstance(exc, (HydraException, OmegaConfBaseException)):
                    raise
                from blfmpc.errors import CompositionError

                # Hydra validates each override as it merges it, so an invalid value that a later
                # override of the same key replaces (which compose accepts) still stops the sweep
                raise CompositionError(f"{one_line(str(exc).splitlines()[0])} (Hydra checks every override of a -m "
                                       "sweep in turn, also one that a later override of the key replaces)") from None
        cfg = compose(overrides)
        guard.checkpoint("composed")
        return job(cfg, overrides, None)
    except LockBusy as exc:
        print(f"error: {one_line(str(exc), 400)}", file=sys.stderr)
        return EXIT_IO
    except (CompositionError, ConfigError, OutputError, OSError, MemoryError) as exc:
        if guard.interrupted():
            return EXIT_INTERRUPTED
        return report(exc, ov_now)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


def parse_no_args(prog: str, doc: str, argv=None, extra: Callable | None = None):
    """argparse for an entry point with ``--help`` and (unless ``extra`` adds some) no
    arguments: returns None to go on, or the exit code (0 after --help, 2 for an unknown
    argument, printed as one line)."""
    import argparse

    class Parser(argparse.ArgumentParser):
        def error(self, message):
            raise _ArgError(message)

    ap = Parser(prog=f"python -m {prog}", description=" ".join(doc.strip().split("\n\n")[0].split()),
                epilog="Exit codes: 0 done, 1 I/O error, 2 bad input (one line naming the key or file), "
                       "130 interrupted.")
    if extra is not None:
        extra(ap)
    try:
        ns = ap.parse_args(sys.argv[1:] if argv is None else list(argv))
    except _ArgError as exc:
        print(f"error: {one_line(str(exc))} (see --help)", file=sys.stderr)
        return EXIT_CONFIG
    except SystemExit as exc:  # --help
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    if extra is not None:
        parse_no_args.namespace = ns
    return None


class _ArgError(Exception):
    pass


def path_argument(argv: Sequence[str], usage: str) -> tuple[str | None, int | None]:
    """The one optional path argument of an entry point (``usage`` names it): ``(path or None,
    None)``, or ``(None, EXIT_CONFIG)`` after printing one line for an option or a second
    argument."""
    bad = [a for a in argv if a.startswith("-")] or list(argv[1:])
    if bad:
        print(f"error: {bad[0]!r}: {'unknown option' if bad[0].startswith('-') else 'unexpected argument'} "
              f"({usage})", file=sys.stderr)
        return None, EXIT_CONFIG
    return (argv[0] if argv else None), None


def load_table_metrics(results_root, name: str) -> dict:
    """``<results_root>/<name>/metrics.json`` read by ``blfmpc.pipeline.io.load_metrics`` (manifest
    verified, corrupt or truncated JSON as one line); OutputError names the file and the fix."""
    from pathlib import Path

    from blfmpc.pipeline.io import OutputError, load_metrics
    from blfmpc.pipeline.paths import shown

    path = Path(results_root) / name / "metrics.json"
    if not path.exists():
        raise OutputError(f"{shown(path)} is missing: run `dvc repro` (or python -m experiments.run +exp={name})")
    return load_metrics(path)
