"""Reliability, round 2: nothing overwritten, no abort, a corpus run that cannot return stale rows.

Each test here failed on the code before the fix it covers (the issue's item in brackets).
"""

from __future__ import annotations

import contextlib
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
    kwargs = {"method": METHOD, "threads": 1, "progress": False, **kwargs}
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
            " threads=1, progress=False)\n"
            "except stylewarp.StylewarpError as e:\n"
            "    print('refused:', e)\n"
        )
        done = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True, text=True, timeout=120)
        assert "refused: another align_corpus run (process" in done.stdout, done.stderr
    finally:
        lock.release(remove=True)
    _run(REFERENCE, TAKES[:1], out)  # free again
    assert not out.with_name(out.name + ".lock").exists()


@pytest.mark.parametrize(("option", "value"), [("threads", 2**40), ("chunk_size", 2.5), ("threads", 0),
                                               ("chunk_size", True)])
def test_corpus_counts_are_checked(tmp_path: Path, option: str, value: object) -> None:
    _corpus()
    with pytest.raises(stylewarp.StylewarpError, match=option):
        stylewarp.align_corpus(REFERENCE, TAKES[:1], method=METHOD, progress=False, **{option: value})


def test_the_former_workers_keyword_warns_and_still_counts(tmp_path: Path) -> None:
    _corpus()
    with pytest.warns(DeprecationWarning, match="threads"):
        table = stylewarp.align_corpus(REFERENCE, TAKES[:2], method=METHOD, workers=2, progress=False)
    assert len(table) == 2 and table["error"].isna().all()
    with pytest.raises(stylewarp.InvalidInputError, match="threads"):
        stylewarp.align_corpus(REFERENCE, TAKES[:1], method=METHOD, workers=1, threads=1, progress=False)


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


# ------------------------------------------------------------------------------- [3] no abort
_ABORT_SCRIPT = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (int(3.5 * 2**30), int(3.5 * 2**30)))
import numpy as np, stylewarp
x = np.zeros((150_000_000, 1))
try:
    stylewarp.dtw(x, x, band=0)
except stylewarp.StylewarpError as err:
    print("refused:", type(err).__name__, err)
"""


def test_a_huge_banded_dtw_is_refused_not_aborted() -> None:
    done = subprocess.run([sys.executable, "-c", _ABORT_SCRIPT], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "refused: InvalidInputError" in done.stdout and "memory limit" in done.stdout, done.stdout


def test_find_with_a_huge_k_is_refused_at_once() -> None:
    rng = np.random.default_rng(0)
    long = np.cumsum(rng.normal(size=(200_000, 2)), axis=0)
    query = long[1000:1200].copy()
    with pytest.raises(stylewarp.StylewarpError, match="memory limit"):
        stylewarp.find(query, long, k=10**9, exclusion=1)


# ------------------------------------------------------------------------------- [7] frame time bounds
def _with_frame_time(tmp_path: Path, value: str) -> Path:
    text = TAKES[0].read_text()
    lines = [f"Frame Time: {value}" if line.startswith("Frame Time:") else line for line in text.splitlines()]
    path = tmp_path / f"take-{len(list(tmp_path.iterdir()))}.bvh"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("value", ["1e6", "1e300", "1e-320", "1e-7", "11"])
def test_a_frame_time_out_of_bounds_is_a_clear_error(tmp_path: Path, value: str) -> None:
    path = _with_frame_time(tmp_path, value)
    with pytest.raises(stylewarp.MalformedFileError, match="'Frame Time:' must be between"):
        stylewarp.read_bvh(path)


def test_the_resampled_take_is_under_the_memory_guard() -> None:
    take = stylewarp.read_bvh(TAKES[0])
    slow = stylewarp.Motion(
        take.joint_names, take.parents, take.offsets, take.quaternions, take.positions, take.channels,
        take.end_sites, 1e6,
    )
    with pytest.raises(stylewarp.InvalidInputError, match="memory limit"):
        stylewarp.align(REFERENCE, slow, method="fastdtw")


# ------------------------------------------------------------------------------- [8] few distinct poses
def test_repetitions_and_cycles_on_a_held_pose() -> None:
    walk = stylewarp.read_bvh(Path(__file__).parent / "data" / "dataset-1_walk_normal_001.bvh")
    held = stylewarp.Motion(
        walk.joint_names, walk.parents, walk.offsets, np.repeat(walk.quaternions[:1], 100, axis=0),
        np.repeat(walk.positions[:1], 100, axis=0), walk.channels, walk.end_sites, walk.frame_time,
    )
    still = stylewarp.cycles(held)
    assert not still.found and still.reason == "the take does not move"
    two = stylewarp.Motion(
        walk.joint_names, walk.parents, walk.offsets, np.repeat(walk.quaternions[:60:30], 50, axis=0),
        np.repeat(walk.positions[:60:30], 50, axis=0), walk.channels, walk.end_sites, walk.frame_time,
    )
    stylewarp.cycles(two)  # two poses: rank 1 or 2 < 8, no error
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = stylewarp.align(walk, held, method="repetitions")
    assert len(result.path) >= len(walk)


# ------------------------------------------------------------------------------- [9] scale invariance
def _coordinates() -> tuple[np.ndarray, np.ndarray]:
    ref, other = stylewarp.read_bvh(REFERENCE), stylewarp.read_bvh(TAKES[1])
    basis = stylewarp.EigenpostureBasis.fit(ref)
    return basis.transform(ref), basis.transform(other)


@pytest.mark.parametrize("aligner", ["adaptive", "velocity"])
def test_paths_do_not_depend_on_the_scale_of_the_input(aligner: str) -> None:
    x, y = _coordinates()

    def path(scale: float) -> np.ndarray:
        if aligner == "adaptive":
            return np.asarray(stylewarp.adaptive_dtw(x * scale, y * scale).path)
        return np.asarray(stylewarp.Velocity().align(x * scale, y * scale).path)

    base = path(1.0)
    for exponent in range(-12, 13, 2):
        assert np.array_equal(path(10.0**exponent), base), f"scale 1e{exponent}"


# ------------------------------------------------------------------------------- [10] smaller ones
def test_a_utf8_bom_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.bvh"
    path.write_bytes(b"\xef\xbb\xbf" + TAKES[0].read_bytes())
    back, plain = stylewarp.read_bvh(path), stylewarp.read_bvh(TAKES[0])
    assert np.array_equal(back.quaternions, plain.quaternions)
    assert stylewarp.bvh.parse_bvh("\ufeff" + TAKES[0].read_text()).joint_names == plain.joint_names


@pytest.mark.parametrize(
    "source",
    [REFERENCE, Path(__file__).parent / "data" / "dataset-1_walk_normal_001.bvh"],
    ids=["dataset-2", "dataset-1"],
)
def test_writing_is_idempotent(tmp_path: Path, source: Path) -> None:
    first, second = tmp_path / "first.bvh", tmp_path / "second.bvh"
    stylewarp.write_bvh(stylewarp.read_bvh(source), first)
    stylewarp.write_bvh(stylewarp.read_bvh(first), second)
    assert second.read_bytes() == first.read_bytes()
    # and from arrays that never came from a file: a warped take
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warped = stylewarp.align(REFERENCE, TAKES[0], method="fastdtw").warped
    stylewarp.write_bvh(warped, first)
    stylewarp.write_bvh(stylewarp.read_bvh(first), second)
    assert second.read_bytes() == first.read_bytes()


def test_method_from_dict_refuses_a_non_dict() -> None:
    for bad in (None, 3, "dtw", ["method", "dtw"]):
        with pytest.raises(stylewarp.StylewarpError, match="method"):
            stylewarp._core.method_from_dict(bad)


# ------------------------------------------------------------------------------- [6] one process
def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                ppid = int(handle.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
def test_a_corpus_run_on_two_threads_starts_no_process() -> None:
    """The local engine is threads of the calling process: while a 2-thread run works, the script has no
    child process, and its own thread count rises."""
    import time

    _corpus()
    script = (
        "import stylewarp\n"
        f"stylewarp.align_corpus({str(REFERENCE)!r}, {str(DATA)!r}, method='velocity', threads=2, chunk_size=1,"
        " progress=False)\n"
        "print('done')\n"
    )
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        threads_seen, children = 0, set()
        while process.poll() is None:
            children |= _descendants(process.pid)
            with contextlib.suppress(OSError):
                threads_seen = max(threads_seen, len(os.listdir(f"/proc/{process.pid}/task")))
            time.sleep(0.05)
        assert process.returncode == 0 and process.stdout is not None and "done" in process.stdout.read()
        assert children == set()
        assert threads_seen >= 3  # the main thread and two corpus threads (and Rust's pool)
    finally:
        if process.poll() is None:
            process.kill()


@pytest.mark.slow
@pytest.mark.parametrize("after", [0.0, 0.3, 1.0])
def test_ctrl_c_during_a_corpus_run_prints_one_line(tmp_path: Path, after: float) -> None:
    """SIGINT while `stylewarp corpus` runs (``after`` seconds after it took ``<out>.lock``, i.e. while it reads
    the takes, starts its threads and aligns) ends it with status 130 and one line on stderr, and leaves no
    table; the next run finishes it. (A SIGINT while Python itself still imports numpy and scipy gives Python's
    own traceback.)"""
    import signal
    import time

    _corpus()
    out = tmp_path / "t.parquet"
    lock = out.with_name(out.name + ".lock")
    command = [sys.executable, "-m", "stylewarp.cli", "corpus", str(REFERENCE), *[str(DATA)] * 8, "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not lock.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(after)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    if process.returncode == 0:
        pytest.skip(f"the run finished within {after} s of starting, before the interrupt")
    assert process.returncode == 130, stderr
    assert stderr.strip().splitlines() == ["stylewarp: interrupted"], stderr
    assert not out.exists()
    again = subprocess.run([*command, "--quiet"], capture_output=True, text=True, timeout=300)  # resumes
    assert again.returncode == 0 and "Traceback" not in again.stderr, again.stderr
    assert out.exists()
