"""File output: atomic for regular files, in place for everything else.

A regular file (or a new path) is written to a temporary file in the target's folder, then renamed over the
target: a failure while writing (an exception, a full disk, a file-size limit, Ctrl-C) leaves no truncated
file behind and the previous file, if any, untouched. The rename is atomic on POSIX and Windows
(``os.replace``). There is no ``fsync``: this protects against failures of the writing process, not against
power loss.

Anything else is written in place, never replaced: ``-`` is standard output; ``/dev/stdout``,
``/dev/stderr``, ``/dev/fd/N`` and ``/proc/self/fd/N`` (or a symlink to them) write to that open descriptor,
wherever it was redirected; a device or a FIFO is opened and written (a FIFO waits for its reader). A socket
or another special file is refused.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat
import sys
from collections.abc import Iterable

#: Paths that name an open file descriptor of this process.
_FD_PATH = re.compile(r"^/(?:dev/fd|proc/self/fd|proc/(\d+)/fd)/(\d+)$")
_STD_PATHS = {"/dev/stdout": 1, "/dev/stderr": 2}


def _descriptor(path: str) -> int | None:
    """The file descriptor that `path` names (``-``, ``/dev/stdout``, ``/dev/fd/N``, ..., or a chain of
    symlinks through one of them), or ``None`` for an ordinary path."""
    if path == "-":
        return 1
    current = os.path.abspath(path)
    for _ in range(40):  # the kernel's own limit on symlink hops
        if current in _STD_PATHS:
            return _STD_PATHS[current]
        match = _FD_PATH.match(current)
        if match and (match[1] is None or int(match[1]) == os.getpid()):
            return int(match[2])
        if not os.path.islink(current):
            return None
        current = os.path.normpath(os.path.join(os.path.dirname(current), os.readlink(current)))
    return None


def is_in_place(path: str | os.PathLike) -> bool:
    """Whether writing `path` writes an existing non-regular file in place (a descriptor path such as ``-`` or
    ``/dev/stdout``, a device, a FIFO) rather than atomically replacing a regular file."""
    target = os.fspath(path)
    if _descriptor(target) is not None:
        return True
    try:
        mode = os.stat(target).st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def check_output_path(path: str | os.PathLike) -> str:
    """The file that writing `path` writes (symlinks resolved, a descriptor path such as ``-`` or
    ``/dev/stdout`` as given); IsADirectoryError if it is a directory, FileNotFoundError if its folder does
    not exist, OSError (EINVAL) for a socket or another file that cannot be written."""
    target = os.fspath(path)
    if _descriptor(target) is not None:
        return target
    if os.path.isdir(target):
        raise IsADirectoryError(errno.EISDIR, "is a directory, not a file: give a file name to write", target)
    if os.path.islink(target):
        target = os.path.realpath(target)
    try:
        mode = os.stat(target).st_mode
    except OSError:
        mode = None
    if mode is not None and not (stat.S_ISREG(mode) or stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                                 or stat.S_ISFIFO(mode)):
        raise OSError(errno.EINVAL, "is neither a regular file, a device nor a FIFO: give a file name", target)
    folder = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(folder):
        raise FileNotFoundError(errno.ENOENT, "the folder to write into does not exist", folder)
    return target


def _write_fd(fd: int, chunks: Iterable[bytes]) -> None:
    for chunk in chunks:
        view = memoryview(chunk)
        while view:
            written = os.write(fd, view)
            view = view[written:]


def write_atomically(path: str | os.PathLike, chunks: Iterable[bytes]) -> None:
    """Writes the concatenation of `chunks` to `path`: atomically for a regular file or a new path, in place
    for a descriptor path, a device or a FIFO (see the module docstring).

    A new file gets the usual permissions (0o666 less the umask); a replaced one keeps its permission bits.
    """
    target = check_output_path(path)
    fd_number = _descriptor(target)
    if fd_number is not None:
        if fd_number in (1, 2):
            stream = sys.stdout if fd_number == 1 else sys.stderr
            with contextlib.suppress(Exception):
                stream.flush()
        _write_fd(fd_number, chunks)
        return
    try:
        info = os.stat(target)
    except FileNotFoundError:
        info = None
    if info is not None and not stat.S_ISREG(info.st_mode):
        fd = os.open(target, os.O_WRONLY | getattr(os, "O_BINARY", 0))  # never O_CREAT, never a rename
        try:
            _write_fd(fd, chunks)
        finally:
            os.close(fd)
        return
    mode = None if info is None else stat.S_IMODE(info.st_mode)
    folder = os.path.dirname(os.path.abspath(target))
    base = os.path.basename(target)[:200]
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
