"""Checks and writes shared by every reader and writer: an input path must be an existing file, and an output
is written atomically (a temporary file in the same folder, renamed over the target only once complete), so
that a failed write never leaves a truncated file or destroys the previous one."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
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


@contextlib.contextmanager
def atomic_output(path: Any, mode: str = "w", **open_args: Any) -> Iterator[Any]:
    """Opens a temporary file beside ``path`` for writing; on success it replaces ``path`` (keeping the
    permissions a new file would get), on any error it is removed and ``path`` is left as it was."""
    target = Path(os.fspath(path))
    if target.is_dir():
        raise InvalidInputError(f"{os.fspath(path)} is a directory; give the path of a file to write")
    folder = target.parent if str(target.parent) else Path(".")
    fd, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, mode, **open_args) as handle:
            yield handle
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
