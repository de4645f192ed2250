"""No test compares a number it computes with a committed one bit for bit.

The committed outputs (``results/``) were made on one machine; another CPU's floating-point
path (numpy's AVX-512 loops, another BLAS, numba compiled for another host) moves a chaotic
run's last digits. A test that recomputes a committed number must compare it within the
number's stored stability spread (``blfmpc.analysis.stability.compare_docs`` /
``within_spread``) or a stated tolerance (``pytest.approx``); exact identity is for two
computations made in the same test (compiled vs interpreted, resume vs fresh).

This module reads every test file's syntax tree and finds ``==`` / ``!=`` comparisons with a
value read from the checkout's committed results on one side and a value the test computed on
the other. A comparison that is exact by nature (key names, statuses, config values that no
arithmetic touched) says so on its line with a comment ``# exact: <why>``.

How a value counts as committed: it comes from an expression that names the checkout (``ROOT``
or ``__file__``) together with a ``"results"`` path part (or the generated ``REPLICATION.md`` /
``README.md``), from a call of a test-module function
whose body reads such a path (or a module-level name bound to one), or from a value derived
from one of these (assignments, loops, subscripts). A path under a test's own temporary
directory is not committed. Besides ``==`` / ``!=`` it checks numpy.testing's exact asserts.

What it cannot see, so a reviewer still looks for it: a value the test computes from a committed
input counts as committed (``new = run(ref["config"])``), the binding of a name is not followed
in statement order, and a path the test builds without naming the checkout
(``Path("results/t/metrics.json")``, a path from a fixture's argument) is not recognised.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

TESTS = Path(__file__).resolve().parent
MARKER = "# exact:"
COMMITTED_PARTS = {"results", "REPLICATION.md", "README.md"}   # the generated outputs of the checkout
EXACT_ASSERTS = {"assert_array_equal", "assert_equal"}   # numpy.testing's exact comparisons
TOLERANT_CALLS = {"approx", "isclose", "allclose", "within_spread", "compare_docs", "compare", "compare_aggregates"}


def _names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _reads_committed_path(node: ast.AST) -> bool:
    """An expression that names the checkout and a ``results`` path part."""
    consts = [n.value for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    names = _names(node)
    anchored = bool(names & {"ROOT", "__file__"}) or any(isinstance(n, ast.Attribute) and n.attr == "ROOT"
                                                          for n in ast.walk(node))
    return anchored and any(c in COMMITTED_PARTS or c.startswith("results/") for c in consts)


def _callee(node: ast.Call) -> str:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def _called(node: ast.AST) -> set[str]:
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Call):
            f = n.func
            out.add(f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else "")
    return out


def _walk_scope(node: ast.AST):
    """The nodes of ``node``'s own scope: like ast.walk, but not into the functions and classes it defines."""
    todo = [node]
    while todo:
        n = todo.pop()
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        yield n
        todo.extend(ast.iter_child_nodes(n))


class _Finder:
    def __init__(self, tree: ast.Module, lines: list[str]):
        self.lines = lines
        self.readers: set[str] = set()
        self.found: list[tuple[int, str]] = []
        module_taint = self._scan(tree.body, set())
        self.found = []   # the module's own comparisons are checked again below, with the readers known
        # a function reads committed results when an expression of it names the checkout's results
        # or a module-level name bound to them (RESULTS = ROOT / "results"); fixtures likewise
        self.readers = {f.name for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and any(_reads_committed_path(n) or (_names(n) & module_taint)
                                for n in ast.walk(f) if isinstance(n, ast.expr))}
        module_taint = self._scan(tree.body, set())
        for f in ast.walk(tree):
            if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)):
                self._scan(f.body, set(module_taint))

    def committed(self, node: ast.AST, taint: set[str]) -> bool:
        return bool(_names(node) & taint) or _reads_committed_path(node) or bool(_called(node) & self.readers)

    def _bind(self, target: ast.AST, taint: set[str]) -> None:
        taint.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))

    def _scan(self, body: list[ast.stmt], taint: set[str]) -> set[str]:
        """Bind the names of ``body`` (not of the functions it defines) and check its comparisons."""
        for stmt in body:
            for node in _walk_scope(stmt):
                if isinstance(node, ast.Assign) and self.committed(node.value, taint):
                    for t in node.targets:
                        self._bind(t, taint)
                elif isinstance(node, (ast.AnnAssign, ast.AugAssign, ast.NamedExpr)) and node.value is not None \
                        and self.committed(node.value, taint):
                    self._bind(node.target, taint)
                elif isinstance(node, (ast.For, ast.comprehension)) and self.committed(node.iter, taint):
                    self._bind(node.target, taint)
                elif isinstance(node, ast.withitem) and node.optional_vars is not None \
                        and self.committed(node.context_expr, taint):
                    self._bind(node.optional_vars, taint)
            for node in _walk_scope(stmt):
                if isinstance(node, ast.Compare):
                    self._check(node, taint)
                elif isinstance(node, ast.Call) and _callee(node) in EXACT_ASSERTS:
                    self._check_sides(node, [*node.args[:2]], taint)
        return taint

    def _check(self, node: ast.Compare, taint: set[str]) -> None:
        if not any(isinstance(op, (ast.Eq, ast.NotEq)) for op in node.ops):
            return
        self._check_sides(node, [node.left, *node.comparators], taint)

    def _check_sides(self, node: ast.AST, sides: list[ast.AST], taint: set[str]) -> None:
        if any(_called(s) & TOLERANT_CALLS for s in sides):
            return
        committed = [self.committed(s, taint) for s in sides]
        computed = [not c and bool(_names(s) | _called(s)) for s, c in zip(sides, committed)]
        if any(committed) and any(computed):
            rows = self.lines[node.lineno - 1:node.end_lineno]
            if not any(MARKER in r for r in rows):
                self.found.append((node.lineno, rows[0].strip()))


def exact_comparisons(source: str) -> list[tuple[int, str]]:
    """(line, text) of every ``==`` / ``!=`` between a committed and a computed value in ``source``."""
    return _Finder(ast.parse(source), source.splitlines()).found


def test_no_test_compares_a_computed_number_with_a_committed_one_exactly():
    found = [f"{p.name}:{line}: {text}" for p in sorted(TESTS.glob("test_*.py"))
             for line, text in exact_comparisons(p.read_text())]
    assert not found, ("compare within the stored spread (compare_docs / within_spread) or pytest.approx, "
                       f"or mark an exact-by-nature comparison '{MARKER} <why>':\n" + "\n".join(found))


def test_the_finder_flags_a_recomputed_number_and_accepts_a_tolerance_or_a_marker():
    bad = textwrap.dedent('''
        def _load(name):
            return json.loads((ROOT / "results" / name / "metrics.json").read_text())

        def test_a():
            ref = _load("marine")["runs"]["r"]
            m = run()
            for key in ("x", "y"):
                assert m[key] == ref[key], key

        def test_b():
            committed = json.loads((ROOT / "results" / "t" / "metrics.json").read_text())["runs"]
            assert round(hypot(x, y), 12) == committed["r"]["offset"]
    ''')
    assert [line for line, _ in exact_comparisons(bad)] == [9, 13]
    more = textwrap.dedent('''
        RESULTS = ROOT / "results"

        def committed(name):
            return json.loads((RESULTS / name / "metrics.json").read_text())

        def test_d():
            new = run()
            np.testing.assert_array_equal(new["x"], committed("t")["runs"]["r"]["x"])
            assert new["y"] == committed("t")["runs"]["r"]["y"]
    ''')
    assert [line for line, _ in exact_comparisons(more)] == [9, 10]
    good = textwrap.dedent('''
        def test_c(tmp_path):
            doc = json.loads((ROOT / "results" / "t" / "metrics.json").read_text())
            new = run()
            assert doc["runs"]["r"]["status"] == "reached"
            assert compare_docs(new, doc) == []
            assert new["x"] == pytest.approx(doc["runs"]["r"]["x"], rel=1e-9)
            assert set(new) == set(doc["runs"])   # exact: key names
            out = json.loads((tmp_path / "results" / "m.json").read_text())
            assert out == new
    ''')
    assert exact_comparisons(good) == []
