"""Argument checks shared by the public constructors: one message format everywhere."""

from __future__ import annotations

import math
import warnings

import numpy as np


def positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float, or raise if it is not a finite number > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; allowed: a finite number > 0 {unit}".rstrip()) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number > 0 {unit}".rstrip())
    return v


def nonnegative(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float, or raise if it is not a finite number >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; allowed: a finite number >= 0 {unit}".rstrip()) from None
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number >= 0 {unit}".rstrip())
    return v


def finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not finite."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; allowed: a finite number") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number")
    return v


def positive_int(name: str, value: int) -> int:
    """Return ``value`` as int, or raise if it is not an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name}={value!r} is not allowed; allowed: an integer >= 1")
    return int(value)


def finite_array(name: str, value, shape_hint: str = "") -> np.ndarray:
    """Return ``value`` as a 1-D float array, or raise if any entry is not finite."""
    try:
        a = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not an array of numbers") from None
    if a.ndim != 1 or not np.all(np.isfinite(a)):
        raise ValueError(
            f"{name}={value!r} is not allowed; allowed: a 1-D array of finite numbers {shape_hint}".rstrip()
        )
    return a


def choice(name: str, value: str, allowed) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise naming them."""
    if value not in allowed:
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {', '.join(map(repr, allowed))}")
    return value


_warned: set[str] = set()


def warn_once(key: str, message: str) -> None:
    """Issue ``message`` as a UserWarning the first time ``key`` is seen in this process."""
    if key not in _warned:
        _warned.add(key)
        warnings.warn(message, UserWarning, stacklevel=3)
