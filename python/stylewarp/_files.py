"""The check every reader makes of its input path (an existing file, not a directory; outputs are written by
:mod:`stylewarp._atomic`), and the text a file name becomes in tables, reports and pages."""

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


def readable_text(name: str) -> str:
    """``name`` as UTF-8 text: a file name that is not UTF-8 (decoded by Python with surrogate escapes) has its
    undecodable bytes shown as ``\\xNN``, so that tables (Arrow and Parquet are UTF-8), reports and pages can
    hold it."""
    try:
        name.encode("utf-8")
        return name
    except UnicodeEncodeError:
        return name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def file_label(path: Any) -> str:
    """What reports call the take in a file: its stem, as :func:`readable_text`."""
    return readable_text(Path(os.fspath(path)).stem)
