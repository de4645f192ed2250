"""Exponential and logarithm by the C library, the same bits on every CPU the project runs on.

numpy picks some float64 loops for the CPU at run time. On a CPU with AVX-512, ``np.exp``,
``np.log`` and ``np.arctan2`` run numpy's own AVX-512 implementations, which differ from the C
library's result in the last bit for a few per cent of arguments (measured here: exp 4.6 %,
log 0.07 %, arctan2 5 % of uniform draws), and so do tan, arctan, arcsin, arccos, sinh, cosh,
cbrt and array powers (0.1 to 46 %); ``np.tanh`` runs a SIMD loop on AVX2 that differs from the
C library's on a CPU without AVX2. Without those targets these ufuncs call the C library, and
``np.sin`` and ``np.cos`` do on every x86-64 target. A chaotic closed loop turns one such bit
into a different trajectory, so the simulation path computes its exponentials and logarithms
here: Python's ``math`` module, and numba's compiled ``math.exp`` / ``math.log``, call the C
library (glibc picks one implementation for every CPU with FMA, which both the AVX2 and the
AVX-512 machines have), so a run gives the same bits on either, and the same as numpy's on a
CPU without AVX-512, where the committed outputs were made.

Scalars go straight to ``math``; arrays element by element (a few microseconds for the tens of
obstacles of a field, about 0.1 us an element for a trajectory's S(t)).
"""

from __future__ import annotations

import math
import sys

import numpy as np


EXP_MAX = math.log(sys.float_info.max)   # ~709.78: e**x overflows beyond


def exp1(v: float) -> float:
    """e**v for one float by the C library's exp, inf beyond `EXP_MAX` as numpy gives (``math``
    raises there), nan for nan. Plain arithmetic, so numba compiles it unchanged."""
    return math.inf if v > EXP_MAX else math.exp(v)


def _elementwise(f1, x):
    """``f1`` (a function of one float) of ``x``: a float for a scalar, an array of ``x``'s shape otherwise."""
    if isinstance(x, float):
        return f1(x)
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return f1(float(a))
    return np.fromiter(map(f1, a.ravel().tolist()), float, a.size).reshape(a.shape)


def exp(x):
    """e**x by the C library's exp (`exp1`): a float for a scalar, an array of ``x``'s shape otherwise."""
    return _elementwise(exp1, x)


def _log1(v: float) -> float:
    if v > 0.0:
        return math.log(v)
    return -math.inf if v == 0.0 else math.nan   # numpy's log: -inf at 0, nan below (and for nan)


def log(x):
    """The natural logarithm by the C library's log, with numpy's values where ``math`` raises
    (-inf at 0, nan below 0): a float for a scalar, an array of ``x``'s shape otherwise."""
    return _elementwise(_log1, x)
