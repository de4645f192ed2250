"""The documentation pages (docs/, built by mkdocs.yml): every page is in the site's navigation,
the performance page quotes the committed timings and is what ``experiments.bench --readme``
writes, the three extension recipes of docs/extending.md run as printed and print what the
page says, and (slow) ``mkdocs build --strict`` passes, rendering every module docs/api.md names."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def _nav_pages() -> list[str]:
    return [page for entry in yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"] for page in entry.values()]


def test_every_docs_page_is_in_the_navigation_and_every_entry_exists():
    pages = _nav_pages()
    assert len(pages) == len(set(pages))
    assert set(pages) == {p.name for p in DOCS.glob("*.md")}


# -- the performance page ----------------------------------------------------------------------

def test_performance_page_quotes_the_committed_benchmark():
    from experiments.bench import readme_block

    bench = json.loads((ROOT / "results" / "bench.json").read_text())
    assert readme_block(bench) in (DOCS / "performance.md").read_text()


def test_bench_block_is_rewritten_between_the_markers_only(tmp_path):
    from experiments.bench import PERFORMANCE_PAGE, readme_block, update_readme

    assert PERFORMANCE_PAGE == DOCS / "performance.md"
    bench = json.loads((ROOT / "results" / "bench.json").read_text())
    page = tmp_path / "performance.md"
    page.write_text("# P\n\nbefore\n<!-- bench:start -->\nstale\n<!-- bench:end -->\nafter\n")
    update_readme(bench, page)
    assert page.read_text() == f"# P\n\nbefore\n<!-- bench:start -->\n{readme_block(bench)}\n<!-- bench:end -->\nafter\n"  # exact: both sides are text made from the committed file


def test_bench_readme_without_markers_is_one_line_exit_2_before_measuring(tmp_path, monkeypatch, capsys):
    import experiments.bench as bench

    page = tmp_path / "performance.md"
    page.write_text("# P\n\n<!-- bench:end --> then <!-- bench:start -->\n")
    monkeypatch.setattr(bench, "PERFORMANCE_PAGE", page)
    monkeypatch.setattr(bench, "bench_mpc", lambda reps: pytest.fail("measured before checking the page"))
    assert bench.main(["--readme", "--quick"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "bench markers" in err[0]
    assert page.read_text() == "# P\n\n<!-- bench:end --> then <!-- bench:start -->\n"


# -- the extension recipes -----------------------------------------------------------------------

def _extending() -> dict[str, str]:
    """docs/extending.md's recipes: title -> text."""
    parts = re.split(r"^## (.*)$", (DOCS / "extending.md").read_text(), flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def _recipes():
    out = []
    for name, text in _extending().items():
        for k, m in enumerate(re.finditer(r"```python\n(.*?)```\n\nprints `([^`]+)`", text, re.S)):
            out.append((name if k == 0 else f"{name} ({k + 1})", m.group(1), m.group(2)))
    return out


def test_extending_page_has_the_recipes():
    assert list(_extending()) == ["An obstacle shape", "A controller", "A plant", "A plugin package"]
    assert [name for name, _, _ in _recipes()] == ["An obstacle shape", "A controller", "A controller (2)", "A plant"]


def test_the_plugin_package_recipe_is_the_package_the_slow_test_installs():
    """The recipe's pyproject.toml and module are tests/plugin_pkg's files, which
    tests/test_plugin_package.py installs into a fresh venv, running the recipe's commands."""
    text = _extending()["A plugin package"]
    pkg = Path(__file__).resolve().parent / "plugin_pkg"
    assert re.search(r"```toml\n(.*?)```", text, re.S).group(1) == (pkg / "pyproject.toml").read_text()
    assert re.search(r"```python\n(.*?)```", text, re.S).group(1) == (pkg / "blfmpc_toy_plugin.py").read_text()


@pytest.mark.parametrize("index", range(4))
def test_extending_recipe_runs_and_prints_what_the_page_says(index):
    from blfmpc.guidance.controllers import CONTROLLERS
    from blfmpc.geometry.obstacles import CONSTRUCTIONS
    from blfmpc.plants import PLANTS

    name, code, expected = _recipes()[index]
    saved = [(reg, reg.snapshot()) for reg in (CONTROLLERS, CONSTRUCTIONS, PLANTS)]
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            exec(compile(code, f"docs/extending.md ({name})", "exec"), {})
    finally:   # the recipes register names; leave the registries as they were
        for reg, old in saved:
            reg.restore(old)
    assert buf.getvalue().strip() == expected


# -- the site ------------------------------------------------------------------------------------

@pytest.mark.slow
def test_mkdocs_build_strict_renders_every_page_and_api_module(tmp_path):
    pytest.importorskip("mkdocs", reason='mkdocs is not installed (python -m pip install -e ".[docs]")')
    site = tmp_path / "site"
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(site)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert run.returncode == 0, run.stderr[-3000:]
    for page in _nav_pages():
        assert (site / ("index.html" if page == "index.md" else f"{page[:-3]}/index.html")).is_file(), page
    modules = re.findall(r"^::: ([\w.]+)", (DOCS / "api.md").read_text(), re.M)
    assert modules
    api = (site / "api" / "index.html").read_text()
    for module in modules:
        assert f'id="{module}"' in api, module
    assert not re.search(r":(func|class|mod|data|meth|attr|exc):`", api)   # no Sphinx role printed literally
