"""Typed errors of the library.

Every check on user input raises :class:`ConfigError` with a one-line message of the form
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


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters (long values are not echoed in full)."""
    text = repr(value).replace("\n", "\\n")
    return text if len(text) <= limit else text[: limit - 3] + "..."


class CompositionError(ValueError):
    """The configuration could not be composed (unknown experiment or key, wrong type, missing
    value); the message is one line."""


def require_finite(key: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`ConfigError` when it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(key, value, "must be a number") from None
    if not math.isfinite(x):
        raise ConfigError(key, value, "must be finite")
    return x


def require_positive(key: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`ConfigError` unless it is finite and > 0."""
    x = require_finite(key, value)
    if x <= 0.0:
        raise ConfigError(key, value, "must be > 0")
    return x


def require_nonnegative(key: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`ConfigError` unless it is finite and >= 0."""
    x = require_finite(key, value)
    if x < 0.0:
        raise ConfigError(key, value, "must be >= 0")
    return x


def require_point(key: str, value: Any) -> tuple[float, float]:
    """Return a finite 2-tuple or raise :class:`ConfigError`."""
    try:
        seq = list(value)
    except TypeError:
        raise ConfigError(key, value, "must be a pair (x, y) in metres") from None
    if len(seq) != 2:
        raise ConfigError(key, value, "must be a pair (x, y) in metres")
    return (require_finite(f"{key}[0]", seq[0]), require_finite(f"{key}[1]", seq[1]))


def require_choice(key: str, value: Any, choices: tuple[str, ...]) -> str:
    """Return ``value`` or raise :class:`ConfigError` when it is not one of ``choices``."""
    if value not in choices:
        raise ConfigError(key, value, f"must be one of {', '.join(choices)}")
    return value
