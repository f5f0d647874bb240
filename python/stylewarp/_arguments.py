"""Conversion of the series the aligners take: once, to the contiguous float64 ``(n, d)`` arrays the kernels
read, refusing what would otherwise be silently changed (complex parts, masks) with an
:class:`InvalidInputError` that names the argument.

Method parameters are checked by the method objects themselves (``stylewarp.Dtw`` and friends, in Rust).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stylewarp._core import InvalidInputError


def as_series(a: Any, name: str) -> np.ndarray:
    """``a`` as a C-contiguous float64 ``(n, d)`` array; a 1-D array is a univariate series ``(n, 1)``.

    Raises:
        InvalidInputError: not numeric, complex, masked, or not 1-D / 2-D.
    """
    if isinstance(a, np.ma.MaskedArray):
        raise InvalidInputError(
            f"{name} is a masked array; fill or interpolate the masked frames first (np.ma.filled), its mask "
            "would otherwise be ignored"
        )
    try:
        raw = np.asarray(a)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a numeric array of shape (n_frames, n_features): {exc}") from None
    if np.iscomplexobj(raw):
        raise InvalidInputError(f"{name} is complex; give real numbers (its imaginary part would be dropped)")
    if raw.dtype.kind not in "biuf":
        try:
            raw = raw.astype(np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"{name} must be a numeric array of shape (n_frames, n_features), got dtype {raw.dtype}: {exc}"
            ) from None
    arr = raw.astype(np.float64, copy=False)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise InvalidInputError(
            f"{name} must have shape (n_frames, n_features) (or (n_frames,) for one feature), got "
            f"ndim={arr.ndim} with shape {arr.shape}; reshape it, e.g. motion features to (n_frames, -1)"
        )
    return np.ascontiguousarray(arr)


def as_series_pair(x: Any, y: Any, method: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`as_series` of both, each with at least 2 frames and finite, of one feature dimension (the
    checks of a velocity-based method's ``align(x, y)``; ``method`` names it in the messages)."""
    xs, ys = as_series(x, "x"), as_series(y, "y")
    for name, s in (("x", xs), ("y", ys)):
        if len(s) < 2:
            raise InvalidInputError(f"{name} has {len(s)} frame(s); the {method} method needs at least 2")
        if not np.all(np.isfinite(s)):
            raise InvalidInputError(f"{name} contains a non-finite value (NaN or inf); clean the data first")
    if xs.shape[1] != ys.shape[1]:
        raise InvalidInputError(f"x has {xs.shape[1]} features per frame but y has {ys.shape[1]}")
    return xs, ys
