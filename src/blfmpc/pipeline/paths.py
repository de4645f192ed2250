"""Where the library finds its inputs and where its outputs go (docs/reliability.md, "Where
outputs go").

- Outputs: a relative output path (``output.results_dir``, ``output.figures_dir``,
  ``benchmark.out_dir``, the ``results/`` folders of the marine grid, the interpretation
  variants, Table 5's search and the plot data) resolves against the current working directory
  (`output_root`), as Python tools and Hydra do, whichever checkout or wheel the code was
  imported from: an editable install run from another clone or from outside any checkout
  writes there, never into the checkout it was installed from.
- Inputs of the checkout itself (conf/, the report's README.md and REPLICATION.md): `work_tree`,
  the checkout the code comes from when there is one (``src/blfmpc`` next to ``conf/`` and
  ``pyproject.toml``: an editable install or ``PYTHONPATH=src``), else the current directory.
- The maintainer tools that rewrite the checkout's own documents (``experiments.report``,
  ``experiments.bench``, ``experiments.escape_timing`` without ``--out``) run only from inside
  that checkout (`require_inside_work_tree`): run from elsewhere they would rewrite the
  installed checkout's README.md, REPLICATION.md or results/ while the user is in another one.
- Printed paths (`shown`): relative to the working directory when the file is under it, else
  absolute, so a printed path always names the file from where the user is.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]   # src/blfmpc/pipeline/paths.py -> the checkout


def work_tree() -> Path:
    """The checkout's root when there is one, else the current directory (inputs only)."""
    if is_checkout(REPO):
        return REPO
    return Path.cwd()


def is_checkout(folder: Path) -> bool:
    """``folder`` is the root of a blfmpc checkout (conf/config.yaml, pyproject.toml, src/blfmpc)."""
    return ((folder / "conf" / "config.yaml").exists() and (folder / "pyproject.toml").exists()
            and (folder / "src" / "blfmpc").is_dir())


def require_inside_work_tree(tool: str) -> None:
    """Refuse (`ConfigError`, one line) to run ``tool``, which rewrites files of the checkout the
    code comes from, when the working directory is not inside that checkout."""
    from blfmpc.errors import ConfigError

    if not is_checkout(REPO):   # a wheel: the tool works on the working directory (`work_tree`)
        return
    cwd = Path.cwd().resolve()
    if cwd != REPO and REPO not in cwd.parents:
        raise ConfigError("working directory", str(cwd), f"{tool} rewrites the files of the checkout it is installed "
                          f"from, {REPO}: run it inside that checkout")


def output_root() -> Path:
    """Where relative output paths resolve: the current working directory."""
    return Path.cwd()


def shown(path: str | os.PathLike) -> str:
    """``path`` as printed: relative to the working directory when it is under it, else absolute."""
    full = Path(os.path.normpath(Path(path).absolute()))
    try:
        return str(full.relative_to(Path.cwd())) or "."
    except ValueError:
        return str(full)
