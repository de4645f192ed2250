"""numba for the guidance's hot loops (issue 20, beyond the paper): each module's loops are
compiled on their first use, once per process (cached on disk), and a module without numba
takes its interpreted or numpy path, which the tests hold to the same bits."""

from __future__ import annotations

import types
from typing import Any, Callable


def rebound(fn, **names):
    """``fn`` with some of its module globals replaced (for numba, which reads them)."""
    g = dict(fn.__globals__)
    g.update(names)
    out = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    out.__qualname__, out.__module__, out.__doc__ = fn.__qualname__, fn.__module__, fn.__doc__
    return out


def compiled_once(cache: dict, key: str, build: Callable[[Callable], Any]) -> Any:
    """``cache[key]``: on the first call ``build(jit)`` with jit = ``numba.njit(cache=True,
    nogil=True)``, or None when numba is not installed (the caller's cache, so a test can set
    or clear the entry)."""
    if key not in cache:
        try:
            import numba
        except ImportError:
            cache[key] = None
        else:
            cache[key] = build(numba.njit(cache=True, nogil=True))
    return cache[key]
