"""Atomic file output: write to a temporary file in the target's folder, then rename it over the target.

A failure while writing (an exception, a full disk, a file-size limit, Ctrl-C) leaves no truncated file
behind and the previous file, if any, untouched. The rename is atomic on POSIX and Windows (``os.replace``).
There is no ``fsync``: this protects against failures of the writing process, not against power loss.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Iterable


def check_output_path(path: str | os.PathLike) -> str:
    """The file that writing `path` replaces (symlinks resolved); IsADirectoryError if it is a directory,
    FileNotFoundError if its folder does not exist."""
    target = os.fspath(path)
    if os.path.isdir(target):
        raise IsADirectoryError(errno.EISDIR, "is a directory, not a file: give a file name to write", target)
    if os.path.islink(target):
        target = os.path.realpath(target)
    folder = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(folder):
        raise FileNotFoundError(errno.ENOENT, "the folder to write into does not exist", folder)
    return target


def write_atomically(path: str | os.PathLike, chunks: Iterable[bytes]) -> None:
    """Writes the concatenation of `chunks` to `path` atomically (see the module docstring).

    A new file gets the usual permissions (0o666 less the umask); a replaced one keeps its permission bits.
    """
    target = check_output_path(path)
    folder = os.path.dirname(os.path.abspath(target))
    base = os.path.basename(target)[:200]
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = None
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        temporary = os.path.join(folder, f".{base}.{secrets.token_hex(6)}.tmp")
        try:
            fd = os.open(temporary, flags, 0o666)
            break
        except FileExistsError:
            continue
    try:
        with os.fdopen(fd, "wb") as handle:
            for chunk in chunks:
                handle.write(chunk)
        if mode is not None:
            os.chmod(temporary, mode)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
