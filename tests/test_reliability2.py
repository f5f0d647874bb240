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
    # an input named as out is refused, for its extension (.bvh) before anything else, or as an input
    with pytest.raises(stylewarp.InvalidInputError, match=r"overwrite the input|end it with \.parquet or \.csv"):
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
    fifo = tmp_path / "pipe.parquet"
    os.mkfifo(fifo)
    with pytest.raises(stylewarp.InvalidInputError, match="not a regular file"):
        _run(REFERENCE, TAKES[:1], fifo)
    with pytest.raises(stylewarp.InvalidInputError, match=r"end it with \.parquet or \.csv"):  # no extension
        _run(REFERENCE, TAKES[:1], Path("-"))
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


# ------------------------------------------------------------------------------- [4] stale rows on resume
def test_a_changed_take_is_recomputed_on_resume(tmp_path: Path) -> None:
    _corpus()
    reference, takes = _copy_corpus(tmp_path / "c")
    out = tmp_path / "t.parquet"
    first = _run(reference, takes, out)
    shutil.copy(TAKES[2], takes[0])  # the content of take 0 changes, its path stays
    second = _run(reference, takes, out)
    assert second.attrs == {"computed": 1, "resumed": 2}
    fresh = _run(reference, takes, tmp_path / "fresh.parquet")
    assert second["cost"].tolist() == fresh["cost"].tolist()
    assert second["frames"].tolist() == fresh["frames"].tolist()
    assert second["cost"][0] != first["cost"][0]


def test_another_list_of_motions_does_not_get_the_first_lists_rows(tmp_path: Path) -> None:
    _corpus()
    out = tmp_path / "t.parquet"
    motions = [stylewarp.read_bvh(t) for t in TAKES]
    _run(REFERENCE, motions[:2], out)
    other = _run(REFERENCE, motions[1:], out)
    # unnamed Motions are named by their place (take_1, take_2): the rows of the first list do not fit
    assert other.attrs == {"computed": 2, "resumed": 0}
    fresh = _run(REFERENCE, motions[1:], tmp_path / "fresh.parquet")
    assert other["cost"].tolist() == fresh["cost"].tolist()


def test_a_path_listed_twice(tmp_path: Path) -> None:
    _corpus()
    out = tmp_path / "t.parquet"
    table = _run(REFERENCE, [TAKES[0], TAKES[0], TAKES[1]], out)
    assert table["cost"][0] == table["cost"][1]
    for row in range(3):
        time_map, path = stylewarp.corpus.read_maps(out, row)
        assert len(path) > 0 and len(time_map) > 0
    again = _run(REFERENCE, [TAKES[0], TAKES[0], TAKES[1]], out)
    assert again.attrs["resumed"] == 3 and again["cost"].tolist() == table["cost"].tolist()


# ------------------------------------------------------------------------------- [5] damaged state
def _interrupted_run(tmp_path: Path) -> tuple[Path, Path]:
    """A partial folder as a killed run leaves it: parts for the first takes, no table."""
    out = tmp_path / "t.parquet"
    _run(REFERENCE, TAKES, out, chunk_size=1)
    partial = out.with_name(out.name + ".partial")
    # rebuild the partial state a killed run leaves: run again into a copy, stopping before the table
    import stylewarp.corpus as corpus

    original = corpus._Store.finish
    corpus._Store.finish = lambda self, keys, rows: (_ for _ in ()).throw(KeyboardInterrupt)  # type: ignore
    try:
        with pytest.raises(KeyboardInterrupt):
            _run(REFERENCE, TAKES, tmp_path / "k.parquet", chunk_size=1)
    finally:
        corpus._Store.finish = original  # type: ignore[method-assign]
    assert not partial.exists()
    return out, tmp_path / "k.parquet.partial"


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "tamper", "state"])
def test_a_damaged_part_is_recomputed_with_one_warning(tmp_path: Path, damage: str) -> None:
    _corpus()
    clean, partial = _interrupted_run(tmp_path)
    parts = sorted(partial.glob("part-*.npz"))
    assert len(parts) == len(TAKES)
    victim = parts[0]
    data = victim.read_bytes()
    if damage == "truncate":
        victim.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        victim.write_bytes(b"\x80\x04garbage" * 50)
    elif damage == "empty":
        victim.write_bytes(b"")
    elif damage == "tamper":
        victim.write_bytes(data.replace(b'"cost": ', b'"cost": 1', 1))
    else:
        (partial / "run.json").write_text("{not json")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = _run(REFERENCE, TAKES, tmp_path / "k.parquet", chunk_size=1)
    lines = [str(w.message) for w in caught if "align_corpus" in str(w.message)]
    assert len(lines) == 1, lines
    assert table.attrs["computed"] == (0 if damage == "state" else 1)
    expected = _run(REFERENCE, TAKES, tmp_path / "fresh.parquet", chunk_size=1)
    assert table.drop(columns="path").equals(expected.drop(columns="path"))


@pytest.mark.parametrize("damage", ["table", "maps"])
def test_a_damaged_finished_table_is_recomputed(tmp_path: Path, damage: str) -> None:
    _corpus()
    out = tmp_path / "t.parquet"
    first = _run(REFERENCE, TAKES, out)
    target = out if damage == "table" else stylewarp.corpus.maps_path(out)
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = _run(REFERENCE, TAKES, out)
    assert len([w for w in caught if "align_corpus" in str(w.message)]) == 1
    assert again.attrs["computed"] == len(TAKES)
    assert again.equals(first)
    stylewarp.corpus.read_maps(out, 0)


def test_a_second_run_on_the_same_out_is_refused(tmp_path: Path) -> None:
    _corpus()
    out = tmp_path / "t.parquet"
    lock = stylewarp.corpus._Lock(out)  # as a running process holds it
    try:
        with pytest.raises(stylewarp.InvalidInputError, match="another align_corpus run"):
            _run(REFERENCE, TAKES[:1], out)
        script = (
            "import sys, stylewarp\n"
            "try:\n"
            f"    stylewarp.align_corpus({str(REFERENCE)!r}, [{str(TAKES[0])!r}], method='fastdtw', out=sys.argv[1],"
            " workers=1, progress=False)\n"
            "except stylewarp.StylewarpError as e:\n"
            "    print('refused:', e)\n"
        )
        done = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True, text=True, timeout=120)
        assert "refused: another align_corpus run (process" in done.stdout, done.stderr
    finally:
        lock.release(remove=True)
    _run(REFERENCE, TAKES[:1], out)  # free again
    assert not out.with_name(out.name + ".lock").exists()


@pytest.mark.parametrize(("option", "value"), [("workers", 2**40), ("chunk_size", 2.5), ("workers", 0),
                                               ("chunk_size", True)])
def test_corpus_counts_are_checked(tmp_path: Path, option: str, value: object) -> None:
    _corpus()
    with pytest.raises(stylewarp.StylewarpError, match=option):
        stylewarp.align_corpus(REFERENCE, TAKES[:1], method=METHOD, progress=False, **{option: value})


def test_corpus_with_a_file_name_that_is_not_utf8(tmp_path: Path) -> None:
    _corpus()
    folder = tmp_path / "c"
    folder.mkdir()
    name = os.fsdecode(b"take-\xff\xfe.bvh")
    shutil.copy(TAKES[0], folder / name)
    out = tmp_path / "t.parquet"
    table = _run(REFERENCE, folder, out)
    assert table["error"].isna().all()
    assert table["name"][0] == "take-\\xff\\xfe"
