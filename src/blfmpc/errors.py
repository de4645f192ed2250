"""Typed errors of the library.

Every check on user input raises `ConfigError` with a one-line message of the form
``<key> = <value>: <rule>`` so that the command line can print it as is and exit with code 2.
"""

from __future__ import annotations

import math
from typing import Any


class ConfigError(ValueError):
    """A parameter or scenario is invalid. The message names the key, the value and the rule."""

    def __init__(self, key: str, value: Any, rule: str):
        self.key = key
        self.value = value
        self.rule = rule
        super().__init__(f"{key} = {short_repr(value)}: {' '.join(str(rule).split())}")

    def __reduce__(self):   # picklable as itself (a process pool sends a worker's error back)
        return (type(self), (self.key, self.value, self.rule))


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars as Python numbers, inside tuples and lists too (numpy 2's
    repr ``np.float64(3.0)`` is not what the user typed)."""
    if isinstance(value, (tuple, list)):
        return type(value)(_plain(v) for v in value)
    if hasattr(value, "dtype") and hasattr(value, "item") and getattr(value, "shape", None) == ():
        return value.item()
    return value


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters (long values are not echoed in full)."""
    text = repr(_plain(value)).replace("\n", "\\n")
    return text if len(text) <= limit else text[: limit - 3] + "..."


class CompositionError(ValueError):
    """The configuration could not be composed (unknown experiment or key, wrong type, missing
    value); the message is one line."""


def require_finite(key: str, value: float) -> float:
    """Return ``float(value)`` or raise `ConfigError` when it is not a finite number.
    ``None``, booleans and strings are not numbers here (``float("1")`` and ``float(True)``
    would silently accept them)."""
    if value is None or isinstance(value, (bool, str, bytes)) or type(value).__name__ == "bool_":
        raise ConfigError(key, value, "must be a number")
    try:
        x = float(value)
    except OverflowError:   # an integer beyond the float range (10**400)
        raise ConfigError(key, value, "must be finite") from None
    except (TypeError, ValueError):
        raise ConfigError(key, value, "must be a number") from None
    if not math.isfinite(x):
        raise ConfigError(key, value, "must be finite")
    return x


def require_positive(key: str, value: float) -> float:
    """Return ``float(value)`` or raise `ConfigError` unless it is finite and > 0."""
    x = require_finite(key, value)
    if x <= 0.0:
        raise ConfigError(key, value, "must be > 0")
    return x


def require_nonnegative(key: str, value: float) -> float:
    """Return ``float(value)`` or raise `ConfigError` unless it is finite and >= 0."""
    x = require_finite(key, value)
    if x < 0.0:
        raise ConfigError(key, value, "must be >= 0")
    return x


def require_bool(key: str, value: Any) -> bool:
    """Return ``value`` or raise `ConfigError` unless it is a real ``bool`` (not 0/1, not
    the string "true")."""
    if not isinstance(value, bool):
        raise ConfigError(key, value, "must be true or false")
    return value


def require_instance(key: str, value: Any, cls: type, optional: bool = False):
    """Return ``value`` or raise `ConfigError` unless it is a ``cls`` (or None when
    ``optional``): a parameter object passed in another's place (e.g. SpeedParams where
    FieldParams belongs) is named here, not as an AttributeError deep in the loop."""
    if (optional and value is None) or isinstance(value, cls):
        return value
    raise ConfigError(key, type(value).__name__, f"must be a {cls.__name__}" + (" or None" if optional else ""))


# A heading or angle farther than this from 0 (rad) cannot be reduced modulo 2 pi faithfully:
# the double nearest 2 pi is off by ~2.4e-16, so after N turns the wrapped angle is off by
# N * 2.4e-16 rad (1e-9 rad at ~6e5 turns, i.e. ~4e6 rad). 1e6 rad keeps that error below 1e-10.
ANGLE_LIMIT = 1e6


def require_angle(key: str, value: Any, limit: float = ANGLE_LIMIT, unit: str = "rad") -> float:
    """Return ``float(value)`` or raise `ConfigError` unless it is finite and within
    ``limit`` (in ``unit``) of 0, so that wrapping it (or adding a turn to it) stays finite and
    meaningful (1e308 passes ``isfinite`` but not this)."""
    x = require_finite(key, value)
    if abs(x) > limit:
        raise ConfigError(key, value, f"must be within +/-{limit:.6g} {unit} (farther, it cannot be wrapped "
                                      "to one turn faithfully)")
    return x


# A coordinate farther than this from the origin (m) is refused: the geometry (squared
# distances, polygon areas, the Gaussian's exponent) overflows or loses every digit of a
# metre-scale obstacle long before 1e308 (a vertex of 1e308 made shapely's area an
# OverflowError); 1e6 m (1000 km) keeps float64 at ~1e-10 m resolution.
COORD_LIMIT = 1e6


def require_coordinate(key: str, value: Any, limit: float = COORD_LIMIT) -> float:
    """Return ``float(value)`` or raise `ConfigError` unless it is finite and within
    ``limit`` metres of 0."""
    x = require_finite(key, value)
    if abs(x) > limit:
        raise ConfigError(key, value, f"must be within +/-{limit:.6g} m (farther, squared distances lose "
                                      "the precision of a metre-scale obstacle)")
    return x


def require_length(key: str, value: Any, limit: float = COORD_LIMIT, zero: bool = False) -> float:
    """Return ``float(value)`` or raise `ConfigError` unless it is a finite length in metres,
    > 0 (>= 0 when ``zero``) and at most ``limit`` (`COORD_LIMIT`: a margin, radius or scale
    longer than the coordinate box reaches beyond every point a world can hold, and geometry of
    it, e.g. shapely's buffer of 1e300 m, fails or overflows)."""
    x = require_nonnegative(key, value) if zero else require_positive(key, value)
    if x > limit:
        raise ConfigError(key, value, f"must be at most {limit:.6g} m (the coordinate bound: a longer length "
                                      "reaches beyond every point of a world)")
    return x


def require_between(key: str, value: Any, low: float, high: float, why: str) -> float:
    """Return ``float(value)`` or raise `ConfigError` unless it is finite and in [low, high];
    ``why`` says what the bound protects (it ends the one-line message)."""
    x = require_finite(key, value)
    if not low <= x <= high:
        raise ConfigError(key, value, f"must be from {low:.6g} to {high:.6g} ({why})")
    return x


def require_point(key: str, value: Any) -> tuple[float, float]:
    """Return a finite 2-tuple (each coordinate within +/- `COORD_LIMIT` m) or raise
    `ConfigError`."""
    if value is None or isinstance(value, (str, bytes)):
        raise ConfigError(key, value, "must be a pair (x, y) in metres")
    try:
        seq = list(value)
    except TypeError:
        raise ConfigError(key, value, "must be a pair (x, y) in metres") from None
    if len(seq) != 2:
        raise ConfigError(key, value, "must be a pair (x, y) in metres")
    return (require_coordinate(f"{key}[0]", seq[0]), require_coordinate(f"{key}[1]", seq[1]))


def require_choice(key: str, value: Any, choices: tuple[str, ...]) -> str:
    """Return ``value`` or raise `ConfigError` when it is not one of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(key, value, f"must be one of {', '.join(choices)}")
    return value


def require_keys(key: str, section, names, listing: str = "allowed") -> None:
    """Raise `ConfigError` unless the mapping ``section`` has exactly the keys ``names``:
    an unknown key is ``<key>.<name> = <value>: unknown key (<listing>: ...)`` (``allowed``
    lists the names sorted, ``expected`` in their order), a missing one ``<key>.<name> = None:
    missing``."""
    names = list(names)
    rule = (f"unknown key (allowed: {', '.join(sorted(names))})" if listing == "allowed"
            else f"unknown key (expected {', '.join(names)})")
    for name in section:
        if name not in names:
            raise ConfigError(f"{key}.{name}", section[name], rule)
    for name in names:
        if name not in section:
            raise ConfigError(f"{key}.{name}", None, "missing")


def require_regular_file(key: str, path: Any, max_bytes: int | None = None):
    """Return ``pathlib.Path(path)`` or raise `ConfigError` unless it names an existing regular
    file (of at most ``max_bytes`` bytes when given). Checked with ``os.stat`` before any
    ``open``: a FIFO blocks ``open`` until a writer comes, a device such as /dev/zero never ends
    (reading it grew to 7 GB), a directory is an IsADirectoryError."""
    import os
    import stat
    from pathlib import Path

    if not isinstance(path, (str, os.PathLike)) or isinstance(os.fspath(path), bytes) or not str(path):
        raise ConfigError(key, path, "must be the path of a file (a string)")
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ConfigError(key, str(path), "does not exist") from None
    except OSError as exc:
        raise ConfigError(key, str(path), f"cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(key, str(path), "is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(key, str(path), "is not a regular file (a FIFO, socket or device is not read: it may "
                                          "block or never end)")
    if max_bytes is not None and st.st_size > max_bytes:
        raise ConfigError(key, str(path), f"is larger than {max_bytes / 2 ** 20:g} MiB")
    return p
