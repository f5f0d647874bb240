"""Argument checks shared by the aligners (:mod:`stylewarp._dtw`, :mod:`stylewarp._multilevel`).

Python only checks types and converts, so that a wrong type gets an :class:`InvalidInputError` naming the
argument instead of PyO3's ``TypeError``; the values themselves (ranges, feasibility) are checked in Rust.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from stylewarp._core import InvalidInputError

# The type of each keyword parameter of the aligners, by name.
_COUNTS = frozenset({"band", "radius", "max_run", "compensation_passes", "memory_limit"})
_REALS = frozenset({"slope_weight", "slope_increment", "compensation_sigma"})
_CHOICES = {"slope_weight_mode": ("local", "accumulated"), "schedule": ("runs", "paper")}


def as_series(a: Any, name: str) -> np.ndarray:
    """Converts once to a C-contiguous float64 (n, d) array; a 1-D array is a univariate series (n, 1)."""
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be a numeric array of shape (n_frames, n_features): {exc}"
        ) from None
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise InvalidInputError(
            f"{name} must have shape (n_frames, n_features) (or (n_frames,) for one feature), got "
            f"ndim={arr.ndim} with shape {arr.shape}; reshape it, e.g. motion features to (n_frames, -1)"
        )
    return np.ascontiguousarray(arr)


def as_count(value: Any, name: str) -> int | None:
    """``value`` as a non-negative int (``None`` stays ``None``); bools and floats are refused."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise InvalidInputError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def required_count(value: Any, name: str) -> int:
    """:func:`as_count` where ``None`` is refused too."""
    count = as_count(value, name)
    if count is None:
        raise InvalidInputError(f"{name} must be a non-negative integer, got None")
    return count


def as_real(value: Any, name: str) -> float:
    """``value`` as a float; bools and non-numbers are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(f"{name} must be a number, got {value!r}")
    return float(value)


def checked_params(**given: Any) -> dict[str, Any]:
    """Type-checks and converts the aligners' keyword parameters by name; ``None`` means "not given" and is
    left out of the result."""
    out: dict[str, Any] = {}
    for name, value in given.items():
        if value is None:
            continue
        if name in _COUNTS:
            out[name] = required_count(value, name)
        elif name in _REALS:
            out[name] = as_real(value, name)
        elif name in _CHOICES:
            if not isinstance(value, str):
                choices = " or ".join(f'"{c}"' for c in _CHOICES[name])
                raise InvalidInputError(f"{name} must be {choices}, got {value!r}")
            out[name] = value
        else:
            raise TypeError(f"unknown aligner parameter {name!r}")  # a bug in the caller, not bad input
    return out
