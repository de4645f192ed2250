"""blfmpc.libm: the exponential and logarithm of the simulation path come from the C library, so
a run gives the same bits whichever SIMD loops numpy picks for the CPU.

- `exp` and `log` on arrays are the C library's element by element, with numpy's values where
  ``math`` raises (overflow, log of 0 or of a negative number), shapes kept (hypothesis);
- no module of the simulation path (geometry, guidance, plants, sim) calls numpy's exp, log,
  arctan2, tanh or power, the ufuncs whose float64 loops differ between CPU kinds (a syntax-tree
  walk: the rule can fail);
- a closed loop gives identical bits with numpy's SIMD dispatch on and with every target it
  picks on this CPU switched off (``NPY_DISABLE_CPU_FEATURES``), two runs in this test: Table 3's
  constrained ZOH run with its perturbed draws (chaotic: one differing bit of an exponential
  moved its draws' total variation from [8.45, 8.99] to [8.82, 9.05] rad on an AVX-512 CPU) and
  a marine grid run.
"""

from __future__ import annotations

import ast
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from blfmpc import libm

ROOT = Path(__file__).resolve().parent.parent
SIM_PATH = ("geometry", "guidance", "plants", "sim")
# numpy's float64 ufuncs whose loops differ between CPU kinds (measured against math with numpy's
# dispatch on and off on an AVX-512 host: exp, log, arctan2, tan, arctan, arcsin, arccos, sinh,
# cosh, cbrt, power; tanh on AVX2), and their relatives dispatched alike
CPU_DEPENDENT = {"exp", "log", "arctan2", "tanh", "power", "float_power", "expm1", "log1p", "exp2", "log2", "log10",
                 "tan", "arctan", "arcsin", "arccos", "sinh", "cosh", "cbrt", "arcsinh", "arccosh", "arctanh"}


def _math_exp(v):
    try:
        return math.exp(v)
    except OverflowError:
        return math.inf


def _math_log(v):
    return math.log(v) if v > 0 else (-math.inf if v == 0 else math.nan)


@given(arrays(float, st.tuples(st.integers(0, 4), st.integers(1, 3)),
              elements=st.floats(allow_nan=True, allow_infinity=True, width=64)))
def test_exp_and_log_are_the_c_librarys_element_by_element_with_numpys_edge_values(a):
    for f, ref in ((libm.exp, _math_exp), (libm.log, _math_log)):
        got = f(a)
        assert got.shape == a.shape and got.dtype == float
        want = np.array([ref(v) for v in a.ravel().tolist()]).reshape(a.shape)
        np.testing.assert_array_equal(got, want)
        with np.errstate(all="ignore"):   # the values numpy gives where math raises
            np.testing.assert_array_equal(np.isnan(got), np.isnan(np.exp(a) if f is libm.exp else np.log(a)))
            np.testing.assert_array_equal(np.isinf(got), np.isinf(np.exp(a) if f is libm.exp else np.log(a)))
        for v in a.ravel().tolist()[:3]:   # a scalar: a float, the same value
            s = f(v)
            assert isinstance(s, float) and (s == ref(v) or (math.isnan(s) and math.isnan(ref(v))))


def test_exp_overflows_to_inf_at_the_same_argument_as_numpy():
    with np.errstate(over="ignore"):
        for v in (libm.EXP_MAX, np.nextafter(libm.EXP_MAX, np.inf), 710.0, 1e300):
            assert (libm.exp1(v) == math.inf) == bool(np.isinf(np.exp(v)))
    assert math.isnan(libm.exp1(math.nan)) and libm.exp1(-math.inf) == 0.0


def _numpy_calls(tree: ast.AST) -> list[tuple[int, str]]:
    """Each use of one of numpy's CPU-dependent ufuncs: ``np.exp`` (called or passed on) and
    ``from numpy import exp``. Array operators (``a ** b`` on arrays is ``np.power``) are not
    seen; the simulation path raises Python floats to powers (C's pow)."""
    found = [(n.lineno, n.attr) for n in ast.walk(tree)
             if isinstance(n, ast.Attribute) and n.attr in CPU_DEPENDENT
             and isinstance(n.value, ast.Name) and n.value.id in ("np", "numpy")]
    found += [(n.lineno, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "numpy"
              for a in n.names if a.name in CPU_DEPENDENT]
    return sorted(found)


def test_the_simulation_path_calls_no_cpu_dependent_numpy_ufunc():
    found = [f"{p.relative_to(ROOT)}:{line}: np.{name}" for sub in SIM_PATH
             for p in sorted((ROOT / "src" / "blfmpc" / sub).rglob("*.py"))
             for line, name in _numpy_calls(ast.parse(p.read_text()))]
    assert not found, "use blfmpc.libm (or math) on the simulation path:\n" + "\n".join(found)
    assert _numpy_calls(ast.parse("import numpy as np\ny = np.exp(x) + np.sin(x)\nf = np.arcsin\n"
                                  "from numpy import cbrt, cos")) == [(2, "exp"), (3, "arcsin"), (4, "cbrt")]


_RUNS = """
import json
from blfmpc.pipeline.config import compose
from blfmpc.pipeline.marine_grid import grid_points, point_config, run_task
from blfmpc.pipeline.tables import execute
cfg = compose(["+exp=table3", "heading.sampling=zoh_omega", "output.write_figures=false", "output.progress=false",
               "experiment.methods=[proposed]"])
m = execute(cfg, probe=4)["metrics"]["case1__proposed__exact"]
out = {"table3": [m["tv_e_psiG"], m["S_final"], m["stability"]["range"]]}
grid = compose(["+exp=marine", "output.stability_draws=0"])
case = compose(["+exp=table6"])["experiment"]["cases"][0]
pt = next(p for p in grid_points(grid["experiment"]["grid"]) if p["V_c"] == 0.2 and p["dir_deg"] == 90.0 and p["dz"] == 0.1)
r = run_task(point_config(grid, "table6", case, "proposed", pt))["metrics"]
out["marine"] = [r["thrust_port_Ns"], r["thrust_stbd_Ns"], r["S_final"], r["final_x"]]
print(json.dumps(out))
"""


@pytest.mark.slow   # two ~15 s runs in subprocesses
def test_a_run_has_the_same_bits_whichever_simd_loops_numpy_picks():
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    found = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    if not found:
        pytest.skip("numpy dispatches to no SIMD target on this CPU")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    runs = [subprocess.run([sys.executable, "-c", _RUNS], cwd=ROOT, capture_output=True, text=True, timeout=600,
                           env={**env, **extra}) for extra in ({}, {"NPY_DISABLE_CPU_FEATURES": " ".join(found)})]
    assert all(r.returncode == 0 for r in runs), [r.stderr[-2000:] for r in runs]
    here, there = (json.loads(r.stdout) for r in runs)
    assert here == there, f"numpy's loops for {found} moved a run"
