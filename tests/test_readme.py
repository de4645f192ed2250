"""README.md: its first lines are the two set-up commands, its library example runs as printed
and prints what README says, it stays under 8 KB, and every docs page it links to exists."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
LINK = re.compile(r"\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """The anchor of a Markdown heading (Python-Markdown's toc and GitHub agree on these headings)."""
    return re.sub(r"[-\s]+", "-", re.sub(r"[^\w\s-]", "", heading).strip().lower())


def test_readme_example_prints_what_readme_says():
    code = re.search(r"## Library example\n\n```python\n(.*?)```", README, re.S).group(1)
    expected = re.search(r"prints `([^`]+)`", README).group(1)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(code, "README.md", "exec"), {})
    assert buf.getvalue().strip() == expected   # exact: the printed digits (Table 4's run: stored spread 0)


def test_readme_starts_with_the_two_setup_commands():
    lines = README.splitlines()
    assert lines[0].startswith("# ") and lines[1] == "" and lines[2] == "```bash" and lines[5] == "```"
    block = re.search(r"```bash\n(.*?)```", README, re.S).group(1).strip().splitlines()
    assert block == lines[3:5]
    assert block[0].startswith('python -m pip install -e ".[pipeline]" && dvc repro --force ')
    assert block[1].startswith('python -m pip install -e ".[test]" && python -m pytest -q ')
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'python -m pip install -q -e ".[test]"' in ci and "python -m pytest -q" in ci


def test_readme_is_under_8_kb():
    assert len((ROOT / "README.md").read_bytes()) <= 8192


def test_readme_links_to_every_docs_page_and_each_exists():
    import yaml

    targets = [t for t in LINK.findall(README) if not re.match(r"[a-z]+://", t)]
    docs = [t for t in targets if t.startswith("docs/")]
    assert docs, "README links to no docs page"
    for target in targets:
        path, _, anchor = target.partition("#")
        assert (ROOT / path).is_file(), target
        if anchor:
            headings = re.findall(r"^#+ (.*)$", (ROOT / path).read_text(), re.M)
            assert anchor in {slug(h) for h in headings}, target
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]
    pages = {f"docs/{page}" for entry in nav for page in entry.values()}
    assert pages <= {t.partition("#")[0] for t in docs}, "a page of the site that README does not link to"
