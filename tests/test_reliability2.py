"""Reliability, round 2: nothing overwritten, no abort, a corpus run that cannot return stale rows.

Each test here failed on the code before the fix it covers (the issue's item in brackets).
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp._atomic import write_atomically

DATA = Path(__file__).parent / "data" / "corpus"
REFERENCE = DATA / "dataset-2_wave-both-hands_normal_001.bvh"
TAKES = sorted(p for p in DATA.glob("*.bvh") if p != REFERENCE)[:3]
METHOD = "fastdtw"  # fast; the storage logic is the same for every method


def _corpus() -> None:
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")


def _copy_corpus(folder: Path) -> tuple[Path, list[Path]]:
    folder.mkdir(parents=True, exist_ok=True)
    reference = Path(shutil.copy(REFERENCE, folder))
    takes = [Path(shutil.copy(t, folder)) for t in TAKES]
    return reference, takes


def _run(reference: object, takes: object, out: Path, **kwargs: object) -> object:
    kwargs = {"method": METHOD, "workers": 1, "progress": False, **kwargs}
    return stylewarp.align_corpus(reference, takes, out=out, **kwargs)


# ------------------------------------------------------------------------------- [1] inputs overwritten
@pytest.mark.parametrize("which", ["reference", "take", "take_through_folder", "maps_on_take"])
def test_align_corpus_refuses_to_overwrite_an_input(tmp_path: Path, which: str) -> None:
    _corpus()
    reference, takes = _copy_corpus(tmp_path / "c")
    before = {p: p.read_bytes() for p in [reference, *takes]}
    if which == "reference":
        out, listed = reference, takes
    elif which == "take":
        out, listed = takes[1], takes
    elif which == "take_through_folder":
        out, listed = takes[0], [tmp_path / "c"]
    else:  # the maps file beside the table would be a take
        out, listed = takes[0].with_name(takes[0].stem.replace(".maps", "") + ".parquet"), takes
        maps = stylewarp.corpus.maps_path(out)
        shutil.copy(takes[0], maps)
        before[maps] = maps.read_bytes()
        listed = [*takes, maps]
    with pytest.raises(stylewarp.InvalidInputError, match="overwrite the input"):
        _run(reference, listed, out)
    assert {p: p.read_bytes() for p in before} == before


def test_align_corpus_refuses_an_existing_file_that_is_not_parquet(tmp_path: Path) -> None:
    _corpus()
    out = tmp_path / "notes.parquet"
    out.write_text("my notes\n")
    with pytest.raises(stylewarp.InvalidInputError, match="not a Parquet table"):
        _run(REFERENCE, TAKES[:1], out)
    assert out.read_text() == "my notes\n"


def test_align_corpus_refuses_a_fifo_or_dash_as_out(tmp_path: Path) -> None:
    _corpus()
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for out in (fifo, Path("-")):
        with pytest.raises(stylewarp.InvalidInputError, match="not a regular file"):
            _run(REFERENCE, TAKES[:1], out)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


# ------------------------------------------------------------------------------- [2] non-regular outputs
def test_write_atomically_writes_a_fifo_in_place(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    write_atomically(fifo, [b"abc", b"def"])
    reader.join(10)
    assert got == [b"abcdef"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(os.listdir(tmp_path)) == ["pipe"]


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="mknod needs root")
def test_write_atomically_keeps_a_device_node(tmp_path: Path) -> None:
    null = tmp_path / "null"  # our own node with /dev/null's numbers, never /dev/null itself
    os.mknod(null, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    write_atomically(null, [b"x" * 1000])
    assert stat.S_ISCHR(os.stat(null).st_mode)
    full = tmp_path / "full"
    os.mknod(full, 0o666 | stat.S_IFCHR, os.makedev(1, 7))
    with pytest.raises(OSError):
        write_atomically(full, [b"x"])
    assert stat.S_ISCHR(os.stat(full).st_mode)
    # a BVH written to the device: nothing replaced
    stylewarp.write_bvh(stylewarp.read_bvh(REFERENCE), null)
    assert stat.S_ISCHR(os.stat(null).st_mode)


def test_dev_stdout_writes_to_the_redirected_descriptor(tmp_path: Path) -> None:
    target = tmp_path / "stdout.txt"
    target.write_bytes(b"kept: ")
    script = (
        "import sys; from stylewarp._atomic import write_atomically; "
        "write_atomically(sys.argv[1], [b'written'])"
    )
    for name in ("/dev/stdout", "-"):
        with open(target, "ab") as handle:
            subprocess.run([sys.executable, "-c", script, name], stdout=handle, check=True)
    assert target.read_bytes() == b"kept: writtenwritten"
    link = tmp_path / "link"
    link.symlink_to("/dev/stdout")
    with open(target, "ab") as handle:
        subprocess.run([sys.executable, "-c", script, str(link)], stdout=handle, check=True)
    assert target.read_bytes() == b"kept: writtenwrittenwritten"
    assert link.is_symlink()
