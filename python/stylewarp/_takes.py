"""Takes as the workflows accept them: a :class:`stylewarp.Motion`, or the path of a BVH or AMASS file."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from stylewarp._core import InvalidInputError
from stylewarp.amass import read_amass
from stylewarp.bvh import read_bvh
from stylewarp.motion import Motion

__all__ = ["is_pathlike", "load_motion"]


def is_pathlike(value: Any) -> bool:
    """Whether ``value`` names a file (a ``str`` or an ``os.PathLike``)."""
    return isinstance(value, (str, os.PathLike))


def load_motion(value: Any, what: str) -> Any:
    """A :class:`stylewarp.Motion` from a Motion (returned as is) or the path of a file: an AMASS ``.npz``
    (:func:`stylewarp.read_amass`) or BVH (:func:`stylewarp.read_bvh`, any other extension).

    Raises:
        FileNotFoundError: the path does not exist.
        InvalidInputError: a directory, or anything else than a Motion or a path.
        MalformedFileError: a malformed file (from the reader).
    """
    if is_pathlike(value):
        return read_amass(value) if Path(value).suffix.lower() == ".npz" else read_bvh(value)
    if isinstance(value, Motion):
        return value
    raise InvalidInputError(f"{what} must be a stylewarp.Motion or the path of a BVH file, not {type(value).__name__}")
