"""Turn the Sphinx roles of src/blfmpc (``:func:`x```, ``:class:`~a.b.C```, ``:mod:`.io```...) into
plain Markdown code (`` `x` ``, `` `a.b.C` ``, `` `.io` ``): mkdocstrings renders the docstrings as
Markdown, where a role prints literally. Only docstrings and comments change: the script checks that
every file's syntax tree without its docstrings is the same before and after, and leaves the file
alone otherwise. tests/test_docstrings.py fails on any role left in a docstring.

    python .ci/strip_sphinx_roles.py [paths...]     # default: src/blfmpc
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

ROLE = re.compile(r":(?:py:)?(?:func|class|mod|data|meth|attr|exc|obj|const|ref|term|doc):`~?([^`]+)`")


def _without_docstrings(source: str) -> str:
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list):
            node.body = [s for s in body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant)
                                                 and isinstance(s.value.value, str))] or [ast.Pass()]
    return ast.dump(tree)


def convert(source: str) -> str:
    """``source`` with every role replaced by its target in single backticks."""
    return ROLE.sub(lambda m: f"`{m.group(1)}`", source)


def main(argv: list[str]) -> int:
    root = Path(__file__).resolve().parent.parent
    files = [p for a in (argv or [str(root / "src" / "blfmpc")]) for p in
             (sorted(Path(a).rglob("*.py")) if Path(a).is_dir() else [Path(a)])]
    changed = 0
    for path in files:
        old = path.read_text()
        new = convert(old)
        if new == old:
            continue
        if _without_docstrings(new) != _without_docstrings(old):
            print(f"{path}: a role outside a docstring or comment; left unchanged", file=sys.stderr)
            continue
        path.write_text(new)
        changed += 1
    print(f"converted the roles of {changed} file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
