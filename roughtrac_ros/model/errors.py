"""One exception type for every bad input the model rejects."""

from __future__ import annotations

import math
from typing import Any, TypeAlias

import numpy as np

Numeric: TypeAlias = float | np.ndarray  # a number, or an array of them that broadcasts


class RoughtracError(ValueError):
    """A bad input, named in the message; the CLI prints it as one line."""


def finite_array(name: str, value: Any) -> np.ndarray:
    """Return ``value`` as a float array, or raise naming ``name`` if any entry is not finite."""
    if type(value) is float:  # the per-frame path: no array reductions for one number
        if not math.isfinite(value):
            raise RoughtracError(f"{name} must be finite, got {value!r}")
        return np.asarray(value)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise RoughtracError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise RoughtracError(f"{name} must be finite, got {value!r}")
    return arr


def positive(name: str, value: Any, unit: str = "") -> np.ndarray:
    """Check ``value`` > 0 everywhere (units for the message only)."""
    arr = finite_array(name, value)
    if (value <= 0.0) if type(value) is float else np.any(arr <= 0.0):
        raise RoughtracError(f"{name} must be > 0{(' ' + unit) if unit else ''}, got {_show(value)}")
    return arr


def in_range(name: str, value: Any, low: float, high: float, *, high_open: bool = True) -> np.ndarray:
    """Check ``low <= value < high`` (or ``<= high`` when ``high_open`` is False)."""
    arr = finite_array(name, value)
    if type(value) is float:
        bad = value < low or (value >= high if high_open else value > high)
    else:
        bad = bool(np.any(arr < low) or np.any(arr >= high if high_open else arr > high))
    if bad:
        bracket = ")" if high_open else "]"
        raise RoughtracError(f"{name} must be in [{low:g}, {high:g}{bracket}, got {_show(value)}")
    return arr


def _show(value: Any) -> str:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):g}"
    bad = arr.ravel()
    return f"{bad.min():g}..{bad.max():g}" if bad.size else "[]"


def as_scalar(value: np.ndarray) -> float | np.ndarray:
    """Unwrap 0-d arrays so scalar calls return plain floats."""
    arr = np.asarray(value)
    return float(arr) if arr.ndim == 0 else arr


__all__ = ["Numeric", "RoughtracError", "finite_array", "positive", "in_range", "as_scalar"]
