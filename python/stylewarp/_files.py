"""The check every reader makes of its input path: an existing file, not a directory (outputs are written by
:mod:`stylewarp._atomic`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from stylewarp._core import InvalidInputError


def check_input_file(path: Any, what: str) -> None:
    """Raises ``FileNotFoundError`` for a missing path and ``InvalidInputError`` for a directory."""
    target = Path(os.fspath(path))
    if target.is_dir():
        raise InvalidInputError(f"{os.fspath(path)} is a directory, not a {what}; give the path of a file")
    if not target.exists():
        raise FileNotFoundError(2, f"no such {what}", os.fspath(path))
