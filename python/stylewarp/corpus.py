"""Corpus scale: align every take of a corpus to one reference, locally or on a Dask cluster, into a table.

:func:`align_corpus` reads the reference once, fits the eigenposture basis on it once, and aligns every take
to it in chunks: on the local cores (threads of this process; each reads its own takes) or, given a
``dask.distributed.Client``, on the cluster's workers (``client.map`` over the same chunks, the reference and
the basis scattered once). Both engines run the same chunk function (:func:`_run_chunk`) on the same chunks,
so the table is bit-identical whichever engine computed it, row order included.

One row per take (columns in :data:`COLUMNS`); a take that cannot be read or aligned is a row whose ``error``
names the problem, never the end of the run. With ``out``, every finished chunk is written at once to a
folder beside the table (``<out>.partial/``), so a run that is interrupted and started again with the same
``out`` skips the takes already done; at the end the table is written to ``out`` (Parquet or CSV, by its
extension: :func:`table_format`) and the per-take time maps and warping paths into one ``.npz`` file beside it
(:func:`maps_path`, entries ``<row>.time_map`` and ``<row>.path``), and the partial folder is removed.
Nothing but the rows is held in memory: motions and arrays stream through the chunks to disk.
"""

from __future__ import annotations

import collections
import contextlib
import glob
import hashlib
import io
import json
import os
import re
import shutil
import sys
import warnings
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any, cast

import numpy as np

from stylewarp import _core
from stylewarp._atomic import check_output_path, is_in_place, write_atomically
from stylewarp._core import InvalidInputError
from stylewarp._files import file_label, readable_text
from stylewarp._multilevel import BatchMethod, MethodLike, align_batch
from stylewarp._takes import load_motion
from stylewarp._velocity import reference_precomputation
from stylewarp.basis import EigenpostureBasis
from stylewarp.motion import Motion
from stylewarp.pipeline import _align_pair, _check_basis, _on_reference_rate, check_same_skeleton
from stylewarp.results import MotionAlignment
from stylewarp.skeleton import SUBSTRUCTURES

__all__ = [
    "COLUMNS",
    "MOTION_SUFFIXES",
    "TABLE_FORMATS",
    "align_corpus",
    "maps_path",
    "parse_take_name",
    "read_maps",
    "style_summary",
    "table_format",
]

#: The file endings a folder of takes is searched for (recursively): BVH and AMASS ``.npz``.
MOTION_SUFFIXES = (".bvh", ".npz")

#: The table formats of ``out``, by file ending.
TABLE_FORMATS = {".parquet": "parquet", ".csv": "csv"}

#: Bandai-style file names: ``dataset-N_<gesture>_<style>_<take>`` (the gesture may hold hyphens).
_NAME = re.compile(r"^dataset-(?P<dataset>\d+)_(?P<gesture>.+)_(?P<style>[^_]+)_(?P<take>\d+)$")

#: The table's columns and their Arrow types (``"string"``, ``"int64"``, ``"float64"``); every column may be
#: null (an error row has only ``path``, ``name``, the parsed name fields and ``error``).
COLUMNS: tuple[tuple[str, str], ...] = (
    ("path", "string"),
    ("name", "string"),
    ("dataset", "int64"),
    ("gesture", "string"),
    ("style", "string"),
    ("take", "int64"),
    ("frames", "int64"),
    ("reference_frames", "int64"),
    ("duration_ratio", "float64"),
    ("cost", "float64"),
    ("distance", "float64"),
    ("longest_run", "int64"),
    ("longest_hold", "int64"),
    ("longest_skip", "int64"),
    ("non_diagonal_share", "float64"),
    ("tempo_mean", "float64"),
    ("tempo_min", "float64"),
    ("tempo_max", "float64"),
    ("tempo_std", "float64"),
    ("residual_energy", "float64"),
    *((f"residual_{group}", "float64") for group in SUBSTRUCTURES),
    ("n_warnings", "int64"),
    ("warnings", "string"),
    ("error", "string"),
)

_STATE = "run.json"


def parse_take_name(name: str) -> dict[str, Any]:
    """``{"dataset", "gesture", "style", "take"}`` parsed from a file stem of the form
    ``dataset-N_<gesture>_<style>_<take>`` (the Bandai Namco corpus's), all ``None`` otherwise.

    Example:
        >>> parse_take_name("dataset-2_wave-both-hands_active_007")
        {'dataset': 2, 'gesture': 'wave-both-hands', 'style': 'active', 'take': 7}
        >>> parse_take_name("my_take")["style"] is None
        True
    """
    match = _NAME.match(name)
    if match is None:
        return {"dataset": None, "gesture": None, "style": None, "take": None}
    return {
        "dataset": int(match["dataset"]),
        "gesture": match["gesture"],
        "style": match["style"],
        "take": int(match["take"]),
    }


def table_format(out: str | os.PathLike[str]) -> str:
    """``"parquet"`` or ``"csv"``: the format of a corpus table written to ``out``, from its extension
    (:data:`TABLE_FORMATS`, case-insensitive).

    Raises:
        InvalidInputError: any other extension (the message names the ones accepted).
    """
    suffix = Path(out).suffix.lower()
    if suffix not in TABLE_FORMATS:
        what = f"the extension {suffix!r}" if suffix else "no extension"
        raise InvalidInputError(
            f"{os.fspath(out)}: a corpus table is written as Parquet or CSV, chosen by the extension, and this "
            f"has {what}; end it with .parquet or .csv"
        )
    return TABLE_FORMATS[suffix]


def maps_path(out: str | os.PathLike[str]) -> Path:
    """The file beside the table ``out`` that holds the per-take time maps and paths
    (``table.parquet`` → ``table.maps.npz``)."""
    out = Path(out)
    return out.with_name(out.stem + ".maps.npz")


def read_maps(out: str | os.PathLike[str], row: int) -> tuple[np.ndarray, np.ndarray]:
    """``(time_map, path)`` of row ``row`` of the table written to ``out`` by :func:`align_corpus`
    (``KeyError`` for a row without them, e.g. an error row)."""
    with np.load(maps_path(out)) as maps:
        return maps[f"{row}.time_map"], maps[f"{row}.path"]


# ------------------------------------------------------------------------------------------------ takes
def _resolve_takes(takes: Any) -> list[Any]:
    """A list of Motions and path strings from paths, a directory (every BVH and AMASS ``.npz`` file below it,
    recursively, sorted by path), a glob pattern (sorted matches; ``**`` matches any depth of folders) or Motion
    objects."""
    if isinstance(takes, (str, os.PathLike)) or isinstance(takes, Motion):
        takes = [takes]
    if not isinstance(takes, Iterable):
        raise InvalidInputError("takes must be paths, a directory, a glob pattern or stylewarp.Motion objects")
    out: list[Any] = []
    for take in takes:
        if isinstance(take, Motion):
            out.append(take)
        elif isinstance(take, (str, os.PathLike)):
            text = os.fspath(take)
            if os.path.isdir(text):
                found = (p for p in Path(text).rglob("*") if p.suffix.lower() in MOTION_SUFFIXES and p.is_file())
                files = sorted(str(p) for p in found)
                if not files:
                    raise FileNotFoundError(f"the folder {text} holds no take (no .bvh or .npz file below it)")
                out.extend(files)
            elif not os.path.exists(text) and glob.has_magic(text):
                matches = sorted(m for m in glob.glob(text, recursive=True) if os.path.isfile(m))
                if not matches:
                    raise FileNotFoundError(f"no file matches the pattern {text!r}")
                out.extend(matches)
            else:
                out.append(text)  # a missing file is an error row, like a malformed one
        else:
            raise InvalidInputError(
                f"a take must be a path or a stylewarp.Motion, not {type(take).__name__}"
            )
    if not out:
        raise InvalidInputError("takes is empty: give at least one take (paths, a directory or a glob pattern)")
    return out


def _motion_digest(motion: Any) -> str:
    """SHA-256 of everything a Motion aligns with: its arrays (dtype, shape and bytes), joint names,
    channels and frame time."""
    digest = hashlib.sha256(b"motion\0")
    for array in (motion.quaternions, motion.positions, motion.offsets, motion.parents):
        if array is None:
            digest.update(b"none\0")
            continue
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}\0".encode())
        digest.update(array.tobytes())
    extra = [list(motion.joint_names), [list(c) for c in motion.channels], repr(float(motion.frame_time))]
    digest.update(json.dumps(extra).encode())
    return digest.hexdigest()


def _file_digest(path: str) -> str:
    """SHA-256 of a file's bytes (``missing``/``unreadable`` for a file that cannot be read: its error row is
    recomputed once the file is there)."""
    digest = hashlib.sha256(b"file\0")
    try:
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    except OSError as exc:
        return f"unreadable:{exc.errno}"
    return digest.hexdigest()


def _take_key(take: Any, index: int, signature_digest: str) -> str:
    """What identifies a finished take across runs (for resuming): the digest of its content (the file's
    bytes, or the Motion's arrays), its path and name as the row shows them, and the run's signature (method,
    basis, reference, version). A changed take, another Motion at the same index or another method gives
    another key, so a resumed run never returns a stale row."""
    row = _base_row(take, index)
    if isinstance(take, str):
        content = _file_digest(take)
        where: list[str | None] = [take, os.path.abspath(take)]
    else:
        content = _motion_digest(take)
        where = [None, None]
    text = json.dumps([signature_digest, where, row["name"], content])
    return hashlib.sha256(text.encode()).hexdigest()


def _base_row(take: Any, index: int) -> dict[str, Any]:
    row: dict[str, Any] = {column: None for column, _ in COLUMNS}
    if isinstance(take, str):
        row["path"] = readable_text(take)
        row["name"] = file_label(take)
    else:
        row["name"] = readable_text(str(getattr(take, "name", None) or f"take_{index + 1}"))
    row.update(parse_take_name(row["name"]))
    return row


# ------------------------------------------------------------------------------------------------ chunks
class _Context:
    """What every chunk needs, built once and shipped once (scattered on Dask): the reference, the basis, its
    coordinates and weighted features of the reference, and the method (as its dict)."""

    def __init__(self, reference: Any, basis: Any, method: Any) -> None:
        self.reference = reference
        self.basis = basis
        self.method_dict = method.to_dict()
        self.reference_features = basis._weighted_features(reference)
        self.x = basis._project(self.reference_features)
        self.precomputed: dict[str, Any] = {}
        if method.name == "velocity":
            self.precomputed = reference_precomputation(method, reference, basis)


def _error_text(exc: BaseException) -> str:
    return readable_text(f"{type(exc).__name__}: {' '.join(str(exc).split()) or type(exc).__name__}")


def _run_chunk(context: _Context, chunk: Sequence[tuple[int, Any]]) -> list[tuple[int, dict[str, Any], Any]]:
    """Reads, aligns and summarises the takes ``[(index, path or Motion)]`` of one chunk; returns
    ``[(index, row, (time_map, path) or None)]`` in the chunk's order. Runs on a worker (a local process or a
    Dask worker): the same code on the same chunk gives the same bits everywhere."""
    method = _core.method_from_dict(context.method_dict)
    reference, basis, x = context.reference, context.basis, context.x
    rows: list[dict[str, Any]] = []
    prepared: list[tuple[int, Any, Any, str | None] | None] = []
    for index, take in chunk:
        row = _base_row(take, index)
        rows.append(row)
        try:
            motion = load_motion(take, f"take {row['name']!r}")
            check_same_skeleton(reference, motion, f"take {row['name']!r}")
            motion, note = _on_reference_rate(reference, motion)
            prepared.append((index, motion, basis.transform(motion), note))
        except Exception as exc:
            row["error"] = _error_text(exc)
            prepared.append(None)

    alignments: list[Any] = [None] * len(chunk)
    batch = [k for k, p in enumerate(prepared) if p is not None]
    if method.name != "velocity" and len(batch) > 1:
        try:
            ys = [prepared[k][2] for k in batch]  # type: ignore[index]
            results = align_batch([x] * len(batch), ys, method=cast(BatchMethod, method), threads=1)
            for k, batched in zip(batch, results):
                alignments[k] = batched
        except Exception:
            pass  # one pair failed: align them one by one below, so that only that take is an error row
    out: list[tuple[int, dict[str, Any], Any]] = []

    for k, (row, item) in enumerate(zip(rows, prepared)):
        arrays = None
        if item is not None:
            index, motion, y, note = item
            try:
                alignment = alignments[k]
                if alignment is None:
                    alignment = _align_pair(method, reference, motion, basis, x, y, **context.precomputed)
                result = MotionAlignment(reference, motion, alignment, basis, method, x, y, context.reference_features)
                if note:
                    result._notes.append(note)
                row.update(_statistics(result))
                arrays = (np.asarray(result.time_map, dtype=np.float64), np.asarray(result.path, dtype=np.int64))
            except Exception as exc:
                row["error"] = _error_text(exc)
        out.append((chunk[k][0], row, arrays))
    return out


def _statistics(result: Any) -> dict[str, Any]:
    summary = result.to_dict(arrays=False)
    stats = summary["path_statistics"]
    energy = result.residual_energy()
    warnings = list(summary["warnings"])
    return {
        "frames": int(summary["other_frames"]),
        "reference_frames": int(summary["reference_frames"]),
        "duration_ratio": float(summary["duration_ratio"]),
        "cost": float(result.cost),
        "distance": float(result.distance),
        "longest_run": int(summary["longest_run"]),
        "longest_hold": int(stats["longest_hold"]),
        "longest_skip": int(stats["longest_skip"]),
        "non_diagonal_share": float(summary["non_diagonal_share"]),
        **{f"tempo_{k}": float(v) for k, v in result.tempo_statistics().items()},
        "residual_energy": float(sum(energy.values())),
        **{f"residual_{group}": float(energy[group]) for group in SUBSTRUCTURES},
        "n_warnings": len(warnings),
        "warnings": "\n".join(warnings),
    }


# ------------------------------------------------------------------------------------------------ engines
def _chunks(items: list[tuple[int, Any]], size: int) -> list[list[tuple[int, Any]]]:
    return [items[k : k + size] for k in range(0, len(items), size)]


def _local_engine(context: _Context, chunks: list[Any], threads: int) -> Iterator[list[Any]]:
    """Chunk results as they finish, on ``threads`` threads of this process (at most two chunks per thread in
    flight, so the corpus is never all in memory). The alignments' heavy steps run in Rust with the GIL
    released, so the threads share the cores without worker processes: nothing to start, no ``__main__``
    guard, and an interrupt stops the run after the chunks in flight."""
    if threads <= 1 or len(chunks) <= 1:
        for chunk in chunks:
            yield _run_chunk(context, chunk)
        return
    queue = collections.deque(chunks)
    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="stylewarp-corpus") as pool:
        pending: set[Future[list[Any]]] = set()
        try:
            while queue or pending:
                while queue and len(pending) < 2 * threads:
                    pending.add(pool.submit(_run_chunk, context, queue.popleft()))
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield future.result()
        finally:  # an interrupt or an error: the chunks not started are dropped, the running ones finish
            queue.clear()
            for future in pending:
                future.cancel()


def _dask_engine(context: _Context, chunks: list[Any], client: Any) -> Iterator[list[Any]]:
    """Chunk results as they finish, on the workers of a ``dask.distributed.Client``: the context scattered
    once to every worker, ``client.map`` over the chunks, results gathered as they complete."""
    from distributed import as_completed

    shared = client.scatter(context, broadcast=True)
    futures = client.map(_run_chunk, [shared] * len(chunks), chunks, pure=False)
    try:
        for future in as_completed(futures):
            yield future.result()
            future.release()
    finally:
        client.cancel(futures)


# ------------------------------------------------------------------------------------------------ storage
def _signature(context: _Context, reference_key: str, n_components: int, whiten: bool) -> dict[str, Any]:
    digest = hashlib.sha256(np.ascontiguousarray(context.x).tobytes()).hexdigest()
    return {
        "reference": reference_key,
        "method": context.method_dict,
        "n_components": int(context.basis.n_components_),
        "whiten": bool(whiten),
        "reference_coordinates_sha256": digest,
        "stylewarp": _core.__version__,
    }


def _save_npz(arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def _signature_digest(signature: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(signature, sort_keys=True).encode()).hexdigest()


_PARQUET_MAGIC = b"PAR1"
#: ``part-<first key>-<sha256 of the file's bytes>.npz``: the name carries the checksum of the content.
_PART = re.compile(r"^part-[0-9a-f]{16}-(?P<sha>[0-9a-f]{64})\.npz$")


def _damaged(what: str) -> None:
    warnings.warn(f"align_corpus: {what}", UserWarning, stacklevel=4)


def _starts_with(path: Path, magics: tuple[bytes, ...]) -> bool:
    """Whether the file starts with one of ``magics`` (a damaged table or maps file of ours still does)."""
    try:
        with open(path, "rb") as handle:
            return handle.read(4) in magics
    except OSError:
        return False


def _is_parquet(path: Path) -> bool:
    return _starts_with(path, (_PARQUET_MAGIC,))


class _Lock:
    """An exclusive lock on ``<out>.lock`` (``fcntl.flock``, released when the process dies): a second run on
    the same ``out`` is refused with a message instead of redoing the work and racing the first. No-op where
    ``fcntl`` does not exist."""

    def __init__(self, out: Path) -> None:
        self.path = out.with_name(out.name + ".lock")
        self.fd: int | None = None
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return
        for _ in range(100):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                owner = ""
                with contextlib.suppress(OSError, ValueError):
                    owner = f" (process {int(self.path.read_text().split()[0])})"
                raise InvalidInputError(
                    f"another align_corpus run{owner} is writing {out}; wait for it to finish, or give another "
                    f"out (if no run is active, remove {self.path})"
                ) from None
            try:  # the file may have been removed by the run that held it: lock the one at the path
                if os.fstat(fd).st_ino == os.stat(self.path).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        else:  # pragma: no cover
            raise InvalidInputError(f"could not lock {self.path}")
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd = fd

    def release(self, remove: bool) -> None:
        if self.fd is None:
            return
        if remove:
            with contextlib.suppress(OSError):
                os.unlink(self.path)
        os.close(self.fd)
        self.fd = None


class _Store:
    """The partial results of a run with ``out``: ``<out>.partial/run.json`` (what the run computes) and one
    ``part-<key>-<sha256>.npz`` per finished chunk (its rows as JSON, its time maps and paths; no pickle),
    each written atomically, so that a killed run leaves only complete chunks. The part's name carries the
    SHA-256 of its bytes: a truncated, garbage or tampered part is ignored with one warning and its takes are
    recomputed. Rows are keyed by content (:func:`_take_key`), so a changed take is never resumed. Only the
    rows are kept in memory; the arrays stay in the files until :meth:`finish` copies them, one at a time,
    into the maps file. ``<out>.lock`` keeps a second run off the same ``out``."""

    def __init__(self, out: Path, signature: dict[str, Any]) -> None:
        self.out = out
        self.format = table_format(out)
        self.folder = out.with_name(out.name + ".partial")
        self.signature = signature
        self.done: dict[str, dict[str, Any]] = {}
        #: ``(file, {entry prefix: key})``: where the arrays of finished takes are
        self.sources: list[tuple[Path, dict[str, str]]] = []
        self.lock = _Lock(out)
        try:
            self._open()
        except BaseException:
            self.lock.release(remove=False)
            raise

    def _open(self) -> None:
        state = self.folder / _STATE
        if self.out.exists():
            self._load_finished()
        if self.folder.is_dir():
            previous = None
            if state.exists():
                try:
                    previous = json.loads(state.read_text(encoding="utf-8"))
                    if not isinstance(previous, dict):
                        raise ValueError("not an object")
                except (OSError, ValueError) as exc:
                    _damaged(f"{state} is damaged ({type(exc).__name__}); its parts are checked one by one")
                    previous = None
            if previous is not None:
                self._check(previous, state)
            damaged = []
            for part in sorted(self.folder.glob("part-*.npz")):
                if not self._load_part(part):
                    damaged.append(part.name)
                    with contextlib.suppress(OSError):
                        part.unlink()
            if damaged:
                _damaged(
                    f"{len(damaged)} damaged part file(s) in {self.folder} ignored ({', '.join(damaged[:3])}"
                    f"{', ...' if len(damaged) > 3 else ''}); their takes are recomputed"
                )
        elif self.folder.exists():
            raise InvalidInputError(f"{self.folder} exists and is not a folder; remove it or give another out")
        self.folder.mkdir(exist_ok=True)
        write_atomically(state, [json.dumps(self.signature, indent=1).encode()])

    def _check(self, previous: dict[str, Any], where: Any) -> None:
        if previous != self.signature:
            changed = sorted(k for k in set(previous) | set(self.signature) if previous.get(k) != self.signature.get(k))
            raise InvalidInputError(
                f"{where} holds a run with another {', '.join(changed)}; give another out or remove it to "
                "start over"
            )

    def _load_finished(self) -> None:
        """The rows of a finished table at ``out`` (a rerun of a complete run recomputes nothing). A damaged
        table or maps file is recomputed with a warning. A Parquet table carries its run record (signature,
        keys, the maps file's SHA-256) in its metadata; a CSV table, which has none, has it in the ``run`` entry
        of the maps file (with the rows as JSON, exact where CSV text is not, and the CSV's SHA-256)."""
        import pyarrow.parquet as pq

        maps = maps_path(self.out)
        try:
            if self.format == "csv":
                info = _csv_record(maps)
                rows = info.get("rows", []) if isinstance(info, dict) else []
            else:
                table = pq.read_table(self.out)
                meta = (table.schema.metadata or {}).get(b"stylewarp")
                info = None if meta is None else json.loads(meta)
                rows = table.to_pylist()
        except Exception as exc:
            _damaged(f"{self.out} is damaged ({_error_text(exc)}); it is recomputed")
            return
        if not isinstance(info, dict) or "signature" not in info:
            raise InvalidInputError(f"{self.out} exists and was not written by align_corpus; give another out")
        self._check(info["signature"], self.out)
        if self.format == "csv":
            if info.get("table_sha256") != _sha256_of(self.out):
                _damaged(f"{self.out} was changed since it was written; it is recomputed")
                return
        else:
            expected = info.get("maps_sha256")
            if expected is None or not maps.exists() or _sha256_of(maps) != expected:
                _damaged(f"{maps} is missing or damaged; the table {self.out} is recomputed")
                return
        keys = info.get("keys", [])
        for key, row in zip(keys, rows):
            self.done[key] = row
        self.sources.append((maps, {str(n): key for n, key in enumerate(keys)}))

    def _load_part(self, part: Path) -> bool:
        """Loads one part file; ``False`` (nothing loaded) when it is damaged."""
        match = _PART.match(part.name)
        try:
            data = part.read_bytes()
            if match is None or hashlib.sha256(data).hexdigest() != match["sha"]:
                return False
            with np.load(io.BytesIO(data), allow_pickle=False) as arrays:
                entries = json.loads(bytes(arrays["rows"]).decode())
        except Exception:
            return False
        names = {}
        for n, (key, row) in enumerate(entries):
            self.done[key] = row
            names[str(n)] = key
        self.sources.append((part, names))
        return True

    def save_chunk(self, results: list[tuple[str, dict[str, Any], Any]]) -> None:
        """Writes one finished chunk ``[(key, row, (time_map, path) or None)]`` to its part file."""
        arrays: dict[str, np.ndarray] = {}
        for n, (_, _, pair) in enumerate(results):
            if pair is not None:
                arrays[f"{n}.time_map"], arrays[f"{n}.path"] = pair
        rows = [[key, row] for key, row, _ in results]
        arrays["rows"] = np.frombuffer(json.dumps(rows).encode(), dtype=np.uint8)
        data = _save_npz(arrays)
        part = self.folder / f"part-{results[0][0][:16]}-{hashlib.sha256(data).hexdigest()}.npz"
        write_atomically(part, [data])
        self.sources.append((part, {str(n): key for n, (key, _, _) in enumerate(results)}))

    def finish(self, keys: list[str], rows: list[dict[str, Any]]) -> None:
        """Writes the maps file (entries ``<row>.time_map``, ``<row>.path``; for a CSV table also ``run``, its
        run record), then the table as Parquet or CSV (its presence marks a complete run; a Parquet table's
        metadata holds the maps file's SHA-256), then removes the partial folder."""
        import pyarrow.parquet as pq

        csv_text = _to_pandas(_arrow_table(rows)).to_csv(index=False).encode() if self.format == "csv" else b""
        rows_of: dict[str, list[int]] = {}
        for n, key in enumerate(keys):
            rows_of.setdefault(key, []).append(n)
        written: set[str] = set()
        maps = maps_path(self.out)
        temporary = maps.with_name(f".{maps.name}.{os.getpid()}.tmp")
        try:
            with zipfile.ZipFile(temporary, "w", allowZip64=True) as archive:
                for source, names in reversed(self.sources):  # the newest first: it wins
                    with np.load(source, allow_pickle=False) as data:
                        for prefix, key in names.items():
                            if key not in rows_of or key in written or f"{prefix}.time_map" not in data.files:
                                continue
                            written.add(key)
                            for what in ("time_map", "path"):
                                array = data[f"{prefix}.{what}"]
                                for n in rows_of[key]:  # a take listed twice: the same arrays on each row
                                    with archive.open(f"{n}.{what}.npy", "w", force_zip64=True) as handle:
                                        np.lib.format.write_array(handle, array, allow_pickle=False)
                if self.format == "csv":
                    record = {"signature": self.signature, "keys": keys, "rows": rows,
                              "table_sha256": hashlib.sha256(csv_text).hexdigest()}
                    with archive.open(f"{_CSV_RECORD}.npy", "w", force_zip64=True) as handle:
                        encoded = np.frombuffer(json.dumps(record).encode(), dtype=np.uint8)
                        np.lib.format.write_array(handle, encoded, allow_pickle=False)
            os.replace(temporary, maps)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise
        if self.format == "csv":
            data = csv_text
        else:
            metadata = {"signature": self.signature, "keys": keys, "maps_sha256": _sha256_of(maps)}
            buffer = io.BytesIO()
            pq.write_table(_arrow_table(rows, metadata), buffer)
            data = buffer.getvalue()
        write_atomically(self.out, [data])
        shutil.rmtree(self.folder, ignore_errors=True)

    def close(self, finished: bool) -> None:
        self.lock.release(remove=finished)


#: The entry of a CSV table's maps file that holds its run record (what the Parquet metadata holds).
_CSV_RECORD = "run"


def _csv_record(maps: Path) -> Any:
    """The run record of a CSV table, from its maps file (``None`` without one: not ours)."""
    if not maps.exists():
        return None
    with np.load(maps, allow_pickle=False) as data:
        if _CSV_RECORD not in data.files:
            return None
        return json.loads(bytes(data[_CSV_RECORD]).decode())


def _is_ours(out: Path) -> bool:
    """Whether an existing ``out`` is a table align_corpus may overwrite: a Parquet file, or a CSV file whose
    maps file holds a run record."""
    if table_format(out) == "parquet":
        return _is_parquet(out)
    try:
        return _csv_record(maps_path(out)) is not None
    except Exception:
        return False


def _sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _arrow_table(rows: list[dict[str, Any]], metadata: dict[str, Any] | None = None) -> Any:
    import pyarrow as pa

    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64()}
    schema = pa.schema([(name, types[kind]) for name, kind in COLUMNS])
    if metadata is not None:
        schema = schema.with_metadata({"stylewarp": json.dumps(metadata)})
    return pa.Table.from_pylist([{name: row.get(name) for name, _ in COLUMNS} for row in rows], schema=schema)


def _to_pandas(table: Any) -> Any:
    import pandas as pd
    import pyarrow as pa

    mapping = {pa.int64(): pd.Int64Dtype(), pa.string(): pd.StringDtype()}
    frame = table.to_pandas(types_mapper=mapping.get)
    frame.attrs = {}
    return frame


# ------------------------------------------------------------------------------------------------ public
def _progress_bar(total: int, initial: int, progress: Any) -> Any:
    """A tqdm bar on stderr when it is a terminal (``progress=None``) or when asked (``True``); ``None``
    otherwise or without tqdm."""
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, unit="take", desc="aligning", file=sys.stderr)


def _require_table_packages() -> None:
    try:
        import pandas  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            f"align_corpus needs pandas and pyarrow ({exc}); install them with: pip install 'stylewarp[corpus]'"
        ) from None


def _count_option(value: Any, name: str) -> int | None:
    """``None`` or a positive int (``threads``, ``chunk_size``); anything else is an InvalidInputError."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= int(value) <= 1 << 20:
        raise InvalidInputError(f"{name} must be a whole number from 1 to {1 << 20}, not {value!r}")
    return int(value)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except (OSError, RuntimeError, ValueError):
        return False


def _check_out(out: Path, inputs: Sequence[Any]) -> None:
    """Refuses an ``out`` that would destroy something: an input file (the reference, a take, also one
    reached through a folder or a pattern) as the table or its maps file, an existing file that is not a
    table of ours (:func:`_is_ours`), or a path that is not a regular file (a device, a FIFO, ``-``)."""
    if os.fspath(out) == "-" or is_in_place(out):
        raise InvalidInputError(
            f"out={os.fspath(out)!r} is not a regular file; give the path of a .parquet or .csv file"
        )
    try:
        check_output_path(out)
    except OSError as exc:
        raise InvalidInputError(f"out={os.fspath(out)!r}: {exc.strerror or exc}") from None
    paths = [Path(os.fspath(p)) for p in inputs if isinstance(p, (str, os.PathLike))]
    for written in (out, maps_path(out)):
        for source in paths:
            if _same_file(written, source):
                raise InvalidInputError(
                    f"out={os.fspath(out)!r} would overwrite the input {os.fspath(source)!r}; give another out"
                )
    if out.exists() and out.stat().st_size > 0 and not _is_ours(out):  # an empty file holds nothing
        kind = "a Parquet table" if table_format(out) == "parquet" else "a CSV table written by align_corpus"
        raise InvalidInputError(
            f"out={os.fspath(out)!r} exists and is not {kind}; give another out (it is not overwritten)"
        )
    maps = maps_path(out)
    if (maps.exists() and maps.stat().st_size > 0 and not _starts_with(maps, (b"PK\x03\x04", b"PK\x05\x06"))
            and not (out.exists() and _is_ours(out))):  # an empty file holds nothing; beside our table, it is ours
        raise InvalidInputError(
            f"{os.fspath(maps)!r} (the maps file of out) exists and is not an .npz file; give another out"
        )


def align_corpus(
    reference: Any,
    takes: Any,
    method: MethodLike = "velocity",
    *,
    basis: Any = None,
    client: Any = None,
    out: str | os.PathLike[str] | None = None,
    n_components: int = 4,
    whiten: bool = False,
    threads: int | None = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
    workers: int | None = None,
) -> Any:
    """Aligns every take of a corpus to one reference and returns a table with one row per take.

    The reference is read once and the basis fitted on it once; the takes are aligned in chunks, on all local
    cores (threads of this process, each reading its own takes) or, with ``client``, on a Dask cluster. A take
    that cannot be read or aligned is a row with its ``error``, never the end of the run.

    Args:
        reference: the reference :class:`stylewarp.Motion` or the path of a BVH file.
        takes: paths of BVH or AMASS ``.npz`` files, a directory (every ``.bvh`` and ``.npz`` file below it,
            recursively, sorted by path), a glob pattern (sorted matches; ``**`` spans folders, as in
            ``"takes/**/*.bvh"``), or :class:`stylewarp.Motion` objects; the table's rows follow this order.
        method: a method object or its name (see :func:`stylewarp.align`); ``"velocity"`` by default.
        basis: an :class:`stylewarp.EigenpostureBasis` to reuse; default: fitted on the reference
            (``n_components``, ``whiten``, as :func:`stylewarp.align` does).
        client: a ``dask.distributed.Client``; its workers align the chunks (they must see the takes' paths).
            Dask (``pip install 'stylewarp[dask]'``) is imported only then.
        out: write the table to this path, as Parquet (``.parquet``) or CSV (``.csv``, :func:`table_format`;
            any other extension is refused), the time maps and paths to :func:`maps_path` beside it,
            and every finished chunk to ``<out>.partial/`` as it finishes: a run started again with the same
            ``out`` (and the same reference, method and basis) skips the takes already done. Finished takes
            are keyed by their content (the file's bytes or the Motion's arrays), so a take changed since
            is aligned again; a damaged part file or table is recomputed with one warning; ``<out>.lock``
            keeps a second run off the same ``out``. ``out`` must be a regular file path that is not one of
            the inputs; an existing non-empty file there must be a table align_corpus wrote.
        threads: threads of this process that align chunks (default: one per core); the alignments release
            the GIL in Rust, so no worker processes are started and a script needs no ``__main__`` guard. Ignored with
            ``client``.
        chunk_size: takes per task (default: about four tasks per worker, at most 16 takes each).
        progress: a tqdm progress bar on stderr: ``None`` (default) when stderr is a terminal, ``True``, or
            ``False``.
        workers: the former name of ``threads`` (a DeprecationWarning; giving both is an error).

    Returns:
        a pandas DataFrame with the columns of :data:`COLUMNS` (nullable ``Int64`` and ``string`` dtypes):
        ``path``, ``name``, ``dataset``/``gesture``/``style``/``take`` parsed from ``dataset-N_<gesture>_
        <style>_<take>.bvh`` names (null otherwise), ``frames``, ``duration_ratio``, ``cost``, ``distance``,
        ``longest_run``/``_hold``/``_skip``, ``non_diagonal_share``, ``tempo_mean``/``_min``/``_max``/``_std``,
        ``residual_energy`` and ``residual_<body part>``, ``n_warnings`` and ``warnings`` (the alignment's
        warnings, one per line), and ``error`` (null for a take that was aligned). ``frame.attrs`` has
        ``computed`` and ``resumed``: how many takes this call aligned and how many it took from ``out``.

    Raises:
        InvalidInputError: a bad reference, method or basis, no takes, ``threads`` or ``chunk_size`` not a
            positive whole number, or an ``out`` whose extension is neither ``.parquet`` nor ``.csv``, that
            holds another run, is an input file (also one reached through a folder), exists and is not a table
            written by align_corpus, is not a regular file, or is being written by another run
            (``<out>.lock``).
        FileNotFoundError: a missing reference, a glob pattern with no match, or a folder with no take.
        ImportError: pandas or pyarrow (``stylewarp[corpus]``), or Dask with ``client``, is not installed.
    """
    _require_table_packages()
    if out is not None:
        table_format(out)  # a table format it cannot write is refused before any work

    if workers is not None:
        if threads is not None:
            raise InvalidInputError("give threads= only (workers= is its former name)")
        warnings.warn("align_corpus(workers=) is now threads=", DeprecationWarning, stacklevel=2)
        threads = workers
    n_threads_given = _count_option(threads, "threads")
    size_given = _count_option(chunk_size, "chunk_size")
    method = _core.as_method(method)
    reference_key = os.path.abspath(reference) if isinstance(reference, (str, os.PathLike)) else "motion"
    resolved = _resolve_takes(takes)
    if out is not None:
        _check_out(Path(out), [reference, *resolved])
    reference = load_motion(reference, "reference")
    if basis is None:
        basis, _ = EigenpostureBasis._fit_weighted(reference, n_components=n_components, whiten=whiten)
    else:
        _check_basis(basis)._check_skeleton(list(reference.joint_names), reference.n_joints, "the reference")
    items = list(enumerate(resolved))
    context = _Context(reference, basis, method)
    signature = _signature(context, reference_key, n_components, whiten)
    signature_digest = _signature_digest(signature)
    keys = [_take_key(take, index, signature_digest) for index, take in items]

    store = None
    if out is not None:
        store = _Store(Path(out), signature)
    finished = False
    try:
        rows: list[dict[str, Any] | None] = [None] * len(items)
        todo = []
        for (index, take), key in zip(items, keys):
            if store is not None and key in store.done:
                rows[index] = store.done[key]
            else:
                todo.append((index, take))
        resumed = len(items) - len(todo)

        if client is None:
            n_workers = max(1, min(n_threads_given or os.cpu_count() or 1, 1024, max(1, len(todo))))
        else:
            import distributed  # noqa: F401  (the optional extra: a clear ImportError if it is missing)

            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
        size = size_given or max(1, min(16, -(-len(todo) // (4 * n_workers))))
        chunks = _chunks(todo, size)
        engine = (
            _dask_engine(context, chunks, client) if client is not None else _local_engine(context, chunks, n_workers)
        )
        bar = _progress_bar(len(items), resumed, progress)
        try:
            for results in engine:
                if store is not None:
                    store.save_chunk([(keys[index], row, pair) for index, row, pair in results])
                for index, row, _ in results:
                    rows[index] = row
                if bar is not None:
                    bar.update(len(results))
        finally:
            if bar is not None:
                bar.close()
        complete = [row for row in rows if row is not None]
        if len(complete) != len(rows):  # an engine that lost a chunk: a bug, never silently a short table
            raise RuntimeError(f"align_corpus: {len(rows) - len(complete)} takes have no row")
        if store is not None:
            store.finish(keys, complete)
        finished = True
    finally:
        if store is not None:
            store.close(finished)
    frame = _to_pandas(_arrow_table(complete))
    frame.attrs = {"computed": len(todo), "resumed": resumed}
    return frame


def style_summary(table: Any) -> Any:
    """Per style of a corpus table (rows without a parsed style are grouped as ``"-"``): takes, failures,
    median duration ratio, tempo range (lowest ``tempo_min``, highest ``tempo_max``) and the longest run."""
    import pandas as pd

    styles = table["style"].fillna("-")
    ok = table["error"].isna()
    out = []
    for style in pd.unique(styles):
        mine = styles == style
        good = table[mine & ok]
        out.append(
            {
                "style": style,
                "takes": int(mine.sum()),
                "failed": int((mine & ~ok).sum()),
                "median_duration_ratio": float(good["duration_ratio"].median()) if len(good) else float("nan"),
                "tempo_min": float(good["tempo_min"].min()) if len(good) else float("nan"),
                "tempo_max": float(good["tempo_max"].max()) if len(good) else float("nan"),
                "longest_run": int(good["longest_run"].max()) if len(good) else 0,
            }
        )
    return pd.DataFrame(out)
