"""One entry point for every experiment (issue 19, item 4): ``python -m experiments.run
+exp=NAME [...]`` runs the paper tables, ``rotated`` and ``table5_escape`` itself (conf/exp/
NAME.yaml through Hydra) and hands the experiments that have a runner of their own to it, with
the other arguments unchanged:

| argument | what | runner |
|---|---|---|
| ``+exp=marine`` | conf/exp/marine.yaml's grid (Tables 4-6 on the Otter USV) | ``blfmpc.pipeline.marine_grid`` |
| ``+exp=table5_search`` | Table 5's trap searched (conf/table5_search.yaml) | ``blfmpc.pipeline.table5_search`` |
| ``+exp=benchmark`` | the Monte Carlo benchmark; ``benchmark=ci`` (default), ``ci_remedy`` or ``full`` picks conf/benchmark/NAME.yaml | ``blfmpc.pipeline.benchmark_cli`` |
| ``+exp=interpretations`` | every interpretation variant (conf/interpretations.yaml) | ``blfmpc.pipeline.interpretations`` |

so ``python -m experiments.run +exp=benchmark benchmark=ci_remedy`` is
``python -m experiments.benchmark benchmark=ci_remedy`` (the module entry points stay, as
aliases). An unknown name is one line naming the available ones (exit 2).

`main` is ``python -m experiments.run``, ``python -m blfmpc`` and the ``blfmpc`` console script.
The runners are named by module in `RUNNERS`, every one a module of the library, so an installed
wheel runs each; a runner that cannot be imported is one line saying so (exit 2).
"""

from __future__ import annotations

import sys
from typing import Sequence

from blfmpc.pipeline.cli import EXIT_CONFIG

# name -> (module, keep the +exp=NAME argument: the runner composes conf/exp/NAME.yaml itself)
RUNNERS = {"marine": ("blfmpc.pipeline.marine_grid", True),
           "table5_search": ("blfmpc.pipeline.table5_search", False),
           "benchmark": ("blfmpc.pipeline.benchmark_cli", False),
           "interpretations": ("blfmpc.pipeline.interpretations", False)}


def _exp_args(argv: Sequence[str]) -> list[int]:
    return [i for i, a in enumerate(argv) if a.lstrip("+~").partition("=")[0] == "exp"]


def _likely_table(name: str) -> bool:
    """``conf/exp/<name>.yaml`` exists where blfmpc.pipeline.config.conf_dir usually finds it,
    looked up without importing it (that import is what a table's run does next, after its
    'parsed' checkpoint); a miss is settled by `available`."""
    import importlib.util
    import os
    from pathlib import Path

    if "BLFMPC_CONF" in os.environ or not name or "/" in name:
        return False
    spec = importlib.util.find_spec("blfmpc")
    for where in spec.submodule_search_locations or () if spec else ():
        package = Path(where)
        if (package.parents[1] / "conf" / "exp" / f"{name}.yaml").exists() or (package / "conf" / "exp" / f"{name}.yaml").exists():
            return True
    return False


def available() -> list[str]:
    """Every NAME that ``+exp=NAME`` runs: conf/exp/*.yaml and the runners above."""
    from blfmpc.pipeline.config import available_experiments

    return sorted(set(available_experiments()) | set(RUNNERS))


def dispatch(argv: Sequence[str]) -> int | None:
    """The exit code of the runner that ``argv``'s ``exp=NAME`` names, or None when
    experiments.run runs it (a conf/exp table, or no exp= at all); an unknown NAME is one line
    on stderr and exit 2."""
    import importlib

    argv = list(argv)
    where = _exp_args(argv)
    if not where:
        return None
    name = argv[where[-1]].partition("=")[2]
    if name not in RUNNERS:
        if _likely_table(name) or name in available():   # the first test spares the heavy import
            return None
        print(f"error: exp = {name!r}: unknown experiment (available: {', '.join(available())})", file=sys.stderr)
        return EXIT_CONFIG
    module, keep = RUNNERS[name]
    rest = argv if keep else [a for i, a in enumerate(argv) if i not in where]
    try:
        runner = importlib.import_module(module)   # by name: the library imports no experiments/ module
    except ModuleNotFoundError as exc:
        if exc.name is None or not module.startswith(exc.name):
            raise
        print(f"error: exp = {name!r}: its runner {module} is a module of the repository's experiments/, not "
              f"of the installed package (run it from a checkout)", file=sys.stderr)
        return EXIT_CONFIG
    if name == "table5_search":   # its settings are conf/table5_search.yaml (or a file given as the argument)
        if any(a in ("-h", "--help") for a in rest):
            print(f"usage: python -m experiments.run +exp=table5_search [path/to/search.yaml]\n\n{runner.__doc__.strip()}")
            return 0
        bad = [a for a in rest if a.startswith("-") or "=" in a] or rest[1:]
        if bad:
            print(f"error: {bad[0]!r}: unknown argument (+exp=table5_search takes at most a search file; its "
                  f"settings are conf/table5_search.yaml)", file=sys.stderr)
            return EXIT_CONFIG
    return runner.main(rest)


def main(argv=None) -> int:
    """Every experiment's command line: the runner that ``+exp=NAME`` names (`dispatch`), else
    the paper tables' (``blfmpc.pipeline.tables.tables_main``). Returns the exit code."""
    from blfmpc.pipeline.tables import tables_main

    argv = sys.argv[1:] if argv is None else argv
    code = dispatch(argv)   # +exp=marine | table5_search | benchmark: their own runners (issue 19, item 4)
    if code is not None:
        return code
    return tables_main(argv)
