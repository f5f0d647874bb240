"""A property-based test of align_corpus's resumable state (hypothesis state machine): runs killed after a
random number of chunks, damaged part files, takes changed between runs, a second writer holding the lock.
Whatever happened before, a run that completes returns the table of a clean run on the same inputs."""

from __future__ import annotations

import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("pandas")
pytest.importorskip("pyarrow")
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule  # noqa: E402

import stylewarp  # noqa: E402
import stylewarp.corpus as corpus  # noqa: E402

DATA = Path(__file__).parent / "data" / "corpus"
REFERENCE = DATA / "dataset-2_wave-both-hands_normal_001.bvh"
SOURCES = sorted(p for p in DATA.glob("*.bvh") if p != REFERENCE)[:4]
COMPARED = ["name", "frames", "cost", "distance", "longest_run", "tempo_max", "error"]
_clean: dict[tuple[int, ...], Any] = {}


class _Killed(BaseException):
    pass


def _align(takes: list[Path], out: Path, kill_after: int | None = None) -> Any:
    original = corpus._Store.save_chunk
    saved = [0]

    def save(self: Any, results: Any) -> None:
        if kill_after is not None and saved[0] >= kill_after:
            raise _Killed
        saved[0] += 1
        original(self, results)

    corpus._Store.save_chunk = save  # type: ignore[method-assign]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return stylewarp.align_corpus(
                REFERENCE, takes, method="fastdtw", out=out, threads=1, chunk_size=1, progress=False
            )
    finally:
        corpus._Store.save_chunk = original  # type: ignore[method-assign]


class CorpusRuns(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.folder = Path(tempfile.mkdtemp(prefix="corpus-state-"))
        self.takes = [self.folder / f"take_{k}.bvh" for k in range(3)]
        self.content = [0, 1, 2]  # which source each take holds
        for take, source in zip(self.takes, self.content):
            shutil.copy(SOURCES[source], take)
        self.out = self.folder / "table.parquet"
        self.last: Any = None

    def teardown(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)

    def _expected(self) -> Any:
        key = tuple(self.content)
        if key not in _clean:
            fresh = Path(tempfile.mkdtemp(prefix="corpus-clean-"))
            try:
                takes = []
                for k, source in enumerate(self.content):  # the same names, in a folder of their own
                    takes.append(Path(shutil.copy(SOURCES[source], fresh / self.takes[k].name)))
                _clean[key] = _align(takes, fresh / "table.parquet")[COMPARED]
            finally:
                shutil.rmtree(fresh, ignore_errors=True)
        return _clean[key]

    @rule()
    def run(self) -> None:
        self.last = _align(self.takes, self.out)[COMPARED]
        assert self.last.equals(self._expected())

    @rule(after=st.integers(0, 2))
    def killed_run(self, after: int) -> None:
        try:  # killed after `after` saved chunks (a run with nothing left to compute finishes)
            _align(self.takes, self.out, kill_after=after)
        except _Killed:
            pass
        self.last = None

    @rule(which=st.integers(0, 2), how=st.sampled_from(["truncate", "garbage", "empty", "tamper"]))
    def damage_a_part(self, which: int, how: str) -> None:
        partial = self.out.with_name(self.out.name + ".partial")
        parts = sorted(partial.glob("part-*.npz")) if partial.is_dir() else []
        targets = parts or [p for p in (self.out, corpus.maps_path(self.out)) if p.exists()]
        if not targets:
            return
        victim = targets[which % len(targets)]
        data = victim.read_bytes()
        victim.write_bytes(
            {"truncate": data[: len(data) // 2], "garbage": b"\x80\x04garbage" * 20, "empty": b"",
             "tamper": data.replace(b'"cost": ', b'"cost": 9', 1) if b'"cost": ' in data
             else data[:-8] + b"tampered"}[how]
        )
        if victim == self.out and how == "garbage":
            # no longer a Parquet table: never overwritten, the run is refused until the user removes it
            with pytest.raises(stylewarp.InvalidInputError, match="not a Parquet table"):
                _align(self.takes, self.out)
            victim.unlink()
        elif victim == corpus.maps_path(self.out) and how == "garbage" and not self.out.exists():
            # a maps file that is not an .npz, with no table of ours beside it: not ours to overwrite either
            with pytest.raises(stylewarp.InvalidInputError, match="not an .npz file"):
                _align(self.takes, self.out)
            victim.unlink()

    @rule(which=st.integers(0, 2), source=st.integers(0, len(SOURCES) - 1))
    def change_a_take(self, which: int, source: int) -> None:
        shutil.copy(SOURCES[source], self.takes[which])
        self.content[which] = source

    @rule()
    def second_writer_is_refused(self) -> None:
        lock = corpus._Lock(self.out)
        try:
            with pytest.raises(stylewarp.InvalidInputError, match="another align_corpus run"):
                _align(self.takes, self.out)
        finally:
            lock.release(remove=False)

    @invariant()
    def nothing_but_our_files(self) -> None:
        names = {p.name for p in self.folder.iterdir()}
        assert names <= {*(t.name for t in self.takes), "table.parquet", "table.maps.npz", "table.parquet.partial",
                         "table.parquet.lock"}, names


TestCorpusRuns = CorpusRuns.TestCase
# derandomized: the same 30 runs every time, so that CI does not fail on a case it happens to find (a random
# campaign: set derandomize=False and raise max_examples)
TestCorpusRuns.settings = settings(max_examples=30, stateful_step_count=6, deadline=None, derandomize=True)
