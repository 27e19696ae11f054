"""One check shared by the places that validate numbers (registry gains, recipe fields, scenario tables)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["finite_numbers"]


def finite_numbers(value, key: str, allowed: str, error: type[Exception] = ValueError) -> np.ndarray:
    """``value`` as a float array whose entries are all finite.

    Args:
        value: A number or a (nested) list of numbers; text, booleans and ``None`` are refused.
        key: The input's name, for the message (``"controller.alpha [1/s]"``).
        allowed: What is allowed, for the message (``"a finite number >= 0"``).
        error: The exception class raised.

    Raises:
        error: ``"{key} must be {allowed}; got {value!r}"``.
    """
    if type(value) is float or type(value) is int:  # a plain number (most values): the same test, without numpy's
        a = np.asarray(value, dtype=float)
        if not math.isfinite(a):
            raise error(f"{key} must be {allowed}; got {value!r}")
        return a
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise error(f"{key} must be {allowed}; got {value!r}")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{key} must be {allowed}; got {value!r}") from None
    if not np.all(np.isfinite(a)):
        raise error(f"{key} must be {allowed}; got {value!r}")
    return a
