"""The API reference (docs/api.md, mkdocstrings) renders the docstrings of src/blfmpc as Markdown,
where a Sphinx role (``:func:`x```) prints literally: no docstring may contain one (plain
backticks, `` `x` ``, are code). .ci/strip_sphinx_roles.py converts them."""

from __future__ import annotations

import ast
import re
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src" / "blfmpc"
ROLE = re.compile(r":(?:py:)?[a-z]+:`[^`]*`")


def roles_in_docstrings(source: str, name: str = "<source>") -> list[str]:
    """``name:line: text`` of every Sphinx role in a string statement of ``source`` (module, class
    and function docstrings, and the attribute docstrings mkdocstrings renders too)."""
    hits = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            hits += [f"{name}:{node.lineno}: {m.group(0)}" for m in ROLE.finditer(node.value.value)]
    return hits


def test_the_check_finds_roles_in_every_kind_of_docstring():
    source = ('"""Module :mod:`x`."""\n'
              'class A:\n    """:class:`~a.B`."""\n    x: int = 1\n    """Attribute, see :data:`X`."""\n'
              '    def f(self):\n        """:py:meth:`A.f` and :func:`g`."""\n'
              'def g():\n    """Plain `g` and ``code`` are fine."""\n'
              '# a comment with :func:`g` is not rendered\n'
              'MESSAGE = "a string value :func:`g` is not a docstring"\n')
    assert [h.split(": ", 1)[1] for h in roles_in_docstrings(source)] == [
        ":mod:`x`", ":class:`~a.B`", ":data:`X`", ":py:meth:`A.f`", ":func:`g`"]


def test_no_docstring_of_the_library_contains_a_sphinx_role():
    files = sorted(SRC.rglob("*.py"))
    assert len(files) > 40
    hits = [h for path in files for h in roles_in_docstrings(path.read_text(), str(path.relative_to(SRC.parent)))]
    assert not hits, "Sphinx roles print literally in the API reference (run .ci/strip_sphinx_roles.py):\n" + "\n".join(hits)
