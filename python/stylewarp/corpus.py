"""Corpus scale: align every take of a corpus to one reference, locally or on a Dask cluster, into a table.

:func:`align_corpus` reads the reference once, fits the eigenposture basis on it once, and aligns every take
to it in chunks: on the local cores (a process pool; each worker reads its own takes) or, given a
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

import glob
import hashlib
import io
import json
import os
import re
import shutil
import sys
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError
from stylewarp._multilevel import BatchMethod, MethodLike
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
    from stylewarp.motion import Motion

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


def _take_key(take: Any, index: int) -> str:
    """What identifies a take across runs (for resuming): its absolute path, or a Motion's name and index."""
    if isinstance(take, str):
        return os.path.abspath(take)
    return f"motion:{index}:{getattr(take, 'name', None) or ''}"


def _base_row(take: Any, index: int) -> dict[str, Any]:
    row: dict[str, Any] = {column: None for column, _ in COLUMNS}
    if isinstance(take, str):
        row["path"] = take
        row["name"] = Path(take).stem
    else:
        row["name"] = str(getattr(take, "name", None) or f"take_{index + 1}")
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
            from stylewarp._velocity import reference_precomputation

            self.precomputed = reference_precomputation(method, reference, basis)


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split()) or type(exc).__name__}"


def _run_chunk(context: _Context, chunk: Sequence[tuple[int, Any]]) -> list[tuple[int, dict[str, Any], Any]]:
    """Reads, aligns and summarises the takes ``[(index, path or Motion)]`` of one chunk; returns
    ``[(index, row, (time_map, path) or None)]`` in the chunk's order. Runs on a worker (a local process or a
    Dask worker): the same code on the same chunk gives the same bits everywhere."""
    from stylewarp._multilevel import align_batch
    from stylewarp.pipeline import _align_pair, _on_reference_rate, check_same_skeleton, load_motion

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
    from stylewarp.results import MotionAlignment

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


def _local_engine(context: _Context, chunks: list[Any], workers: int) -> Iterator[list[Any]]:
    """Chunk results as they finish, on ``workers`` local cores: this process and ``workers - 1`` worker
    processes. This process aligns chunks itself while the workers start and between their results, so a
    run is never slower than one core for the cost of starting processes."""
    if workers <= 1 or len(chunks) <= 1:
        for chunk in chunks:
            yield _run_chunk(context, chunk)
        return
    import collections
    import multiprocessing
    import threading
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # Not "fork": a fork of a process whose Rust thread pool has started would wait forever for its threads.
    # The fork server imports stylewarp once, and every worker is forked from it ready to run.
    context_mp: Any
    if "forkserver" in multiprocessing.get_all_start_methods():
        context_mp = multiprocessing.get_context("forkserver")
        context_mp.set_forkserver_preload(["stylewarp.corpus"])
    else:
        context_mp = multiprocessing.get_context("spawn")
    queue = collections.deque(chunks)
    helpers = workers - 1
    with ProcessPoolExecutor(max_workers=helpers, mp_context=context_mp) as pool:
        pending: set[Any] = set()

        def top_up() -> None:  # at most two chunks per worker in flight: the corpus is never all in memory
            while queue and len(pending) < 2 * helpers:
                pending.add(pool.submit(_run_chunk, context, queue.popleft()))

        # starting the workers blocks until the fork server has imported stylewarp: do it on a thread while
        # this process aligns the first chunks
        starter = threading.Thread(target=lambda: pool.submit(int).result(), daemon=True)
        starter.start()
        while queue and starter.is_alive():
            yield _run_chunk(context, queue.popleft())
        starter.join()
        top_up()
        while queue or pending:
            finished = {future for future in pending if future.done()}
            if not queue and not finished:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                pending.discard(future)
                yield future.result()
            top_up()
            if queue:
                yield _run_chunk(context, queue.popleft())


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


class _Store:
    """The partial results of a run with ``out``: ``<out>.partial/run.json`` (what the run computes) and one
    ``part-<hash>.npz`` per finished chunk (its rows as JSON, its time maps and paths), each written
    atomically, so that a killed run leaves only complete chunks. Only the rows are kept in memory; the arrays
    stay in the files until :meth:`finish` copies them, one at a time, into the maps file."""

    def __init__(self, out: Path, signature: dict[str, Any]) -> None:
        from stylewarp._atomic import check_output_path, write_atomically

        check_output_path(out)
        self.out = out
        self.format = table_format(out)
        self.folder = out.with_name(out.name + ".partial")
        self.signature = signature
        self.done: dict[str, dict[str, Any]] = {}
        #: ``(file, {entry prefix: key})``: where the arrays of finished takes are
        self.sources: list[tuple[Path, dict[str, str]]] = []
        state = self.folder / _STATE
        if out.exists() and maps_path(out).exists():
            self._load_finished()
        if state.exists():
            self._check(json.loads(state.read_text()), state)
            for part in sorted(self.folder.glob("part-*.npz")):
                self._load_part(part)
        self.folder.mkdir(exist_ok=True)
        write_atomically(state, [json.dumps(signature, indent=1).encode()])

    def _check(self, previous: dict[str, Any], where: Any) -> None:
        if previous != self.signature:
            changed = sorted(k for k in set(previous) | set(self.signature) if previous.get(k) != self.signature.get(k))
            raise InvalidInputError(
                f"{where} holds a run with another {', '.join(changed)}; give another out or remove it to "
                "start over"
            )

    def _load_finished(self) -> None:
        """The rows of a finished table at ``out`` (a rerun of a complete run recomputes nothing): from the
        Parquet table's metadata and rows, or for a CSV table from the ``run`` entry of the maps file (the
        rows as JSON, exact where CSV text is not)."""
        not_ours = InvalidInputError(f"{self.out} exists and was not written by align_corpus; give another out")
        if self.format == "csv":
            with np.load(maps_path(self.out)) as maps:
                if "run" not in maps.files:
                    raise not_ours
                info = json.loads(bytes(maps["run"]).decode())
            rows = info["rows"]
        else:
            import pyarrow.parquet as pq

            table = pq.read_table(self.out)
            meta = (table.schema.metadata or {}).get(b"stylewarp")
            if meta is None:
                raise not_ours
            info = json.loads(meta)
            rows = table.to_pylist()
        self._check(info["signature"], self.out)
        for key, row in zip(info["keys"], rows):
            self.done[key] = row
        self.sources.append((maps_path(self.out), {str(n): key for n, key in enumerate(info["keys"])}))

    def _load_part(self, part: Path) -> None:
        with np.load(part) as data:
            entries = json.loads(bytes(data["rows"]).decode())
        names = {}
        for n, (key, row) in enumerate(entries):
            self.done[key] = row
            names[str(n)] = key
        self.sources.append((part, names))

    def save_chunk(self, results: list[tuple[str, dict[str, Any], Any]]) -> None:
        """Writes one finished chunk ``[(key, row, (time_map, path) or None)]`` to its part file."""
        from stylewarp._atomic import write_atomically

        arrays: dict[str, np.ndarray] = {}
        for n, (_, _, pair) in enumerate(results):
            if pair is not None:
                arrays[f"{n}.time_map"], arrays[f"{n}.path"] = pair
        rows = [[key, row] for key, row, _ in results]
        arrays["rows"] = np.frombuffer(json.dumps(rows).encode(), dtype=np.uint8)
        part = self.folder / f"part-{hashlib.sha256(results[0][0].encode()).hexdigest()[:16]}.npz"
        write_atomically(part, [_save_npz(arrays)])
        self.sources.append((part, {str(n): key for n, (key, _, _) in enumerate(results)}))

    def finish(self, keys: list[str], rows: list[dict[str, Any]]) -> None:
        """Writes the maps file (entries ``<row>.time_map``, ``<row>.path``; for a CSV table also ``run``,
        what a rerun needs), then the table as Parquet or CSV (its presence marks a complete run), then
        removes the partial folder."""
        import pyarrow.parquet as pq

        from stylewarp._atomic import write_atomically

        row_of = {key: n for n, key in enumerate(keys)}
        written: set[int] = set()
        maps = maps_path(self.out)
        temporary = maps.with_name(f".{maps.name}.{os.getpid()}.tmp")
        try:
            with zipfile.ZipFile(temporary, "w", allowZip64=True) as archive:
                for source, names in reversed(self.sources):  # the newest first: it wins
                    with np.load(source) as data:
                        for prefix, key in names.items():
                            n = row_of.get(key)
                            if n is None or n in written or f"{prefix}.time_map" not in data.files:
                                continue
                            written.add(n)
                            for what in ("time_map", "path"):
                                with archive.open(f"{n}.{what}.npy", "w", force_zip64=True) as handle:
                                    np.lib.format.write_array(handle, data[f"{prefix}.{what}"], allow_pickle=False)
                if self.format == "csv":
                    run = json.dumps({"signature": self.signature, "keys": keys, "rows": rows}).encode()
                    with archive.open("run.npy", "w", force_zip64=True) as handle:
                        np.lib.format.write_array(handle, np.frombuffer(run, dtype=np.uint8), allow_pickle=False)
            os.replace(temporary, maps)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise
        table = _arrow_table(rows, {"signature": self.signature, "keys": keys})
        if self.format == "csv":
            data = _to_pandas(table).to_csv(index=False).encode("utf-8")
        else:
            buffer = io.BytesIO()
            pq.write_table(table, buffer)
            data = buffer.getvalue()
        write_atomically(self.out, [data])
        shutil.rmtree(self.folder, ignore_errors=True)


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
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
) -> Any:
    """Aligns every take of a corpus to one reference and returns a table with one row per take.

    The reference is read once and the basis fitted on it once; the takes are aligned in chunks, on all local
    cores (each worker process reads its own takes) or, with ``client``, on a Dask cluster. A take that cannot
    be read or aligned is a row with its ``error``, never the end of the run.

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
            ``out`` (and the same reference, method and basis) skips the takes already done.
        workers: local cores to use (default: all): this process and ``workers - 1`` worker processes
            (started from a fork server, so a script that calls this needs the usual
            ``if __name__ == "__main__":`` guard on platforms without ``fork``); ignored with ``client``.
        chunk_size: takes per task (default: about four tasks per worker, at most 16 takes each).
        progress: a tqdm progress bar on stderr: ``None`` (default) when stderr is a terminal, ``True``, or
            ``False``.

    Returns:
        a pandas DataFrame with the columns of :data:`COLUMNS` (nullable ``Int64`` and ``string`` dtypes):
        ``path``, ``name``, ``dataset``/``gesture``/``style``/``take`` parsed from ``dataset-N_<gesture>_
        <style>_<take>.bvh`` names (null otherwise), ``frames``, ``duration_ratio``, ``cost``, ``distance``,
        ``longest_run``/``_hold``/``_skip``, ``non_diagonal_share``, ``tempo_mean``/``_min``/``_max``/``_std``,
        ``residual_energy`` and ``residual_<body part>``, ``n_warnings`` and ``warnings`` (the alignment's
        warnings, one per line), and ``error`` (null for a take that was aligned). ``frame.attrs`` has
        ``computed`` and ``resumed``: how many takes this call aligned and how many it took from ``out``.

    Raises:
        InvalidInputError: a bad reference, method or basis, no takes, an ``out`` that holds another run or
            whose extension is neither ``.parquet`` nor ``.csv``.
        FileNotFoundError: a missing reference, a glob pattern with no match, or a folder with no take.
        ImportError: pandas or pyarrow (``stylewarp[corpus]``), or Dask with ``client``, is not installed.
    """
    _require_table_packages()
    if out is not None:
        table_format(out)  # a table format it cannot write is refused before any work
    from stylewarp.basis import EigenpostureBasis
    from stylewarp.pipeline import _check_basis, load_motion

    method = _core.as_method(method)
    reference_key = os.path.abspath(reference) if isinstance(reference, (str, os.PathLike)) else "motion"
    reference = load_motion(reference, "reference")
    if basis is None:
        basis, _ = EigenpostureBasis._fit_weighted(reference, n_components=n_components, whiten=whiten)
    else:
        _check_basis(basis)._check_skeleton(list(reference.joint_names), reference.n_joints, "the reference")
    items = list(enumerate(_resolve_takes(takes)))
    keys = [_take_key(take, index) for index, take in items]
    context = _Context(reference, basis, method)

    store = None
    if out is not None:
        store = _Store(Path(out), _signature(context, reference_key, n_components, whiten))
    rows: list[dict[str, Any] | None] = [None] * len(items)
    todo = []
    for (index, take), key in zip(items, keys):
        if store is not None and key in store.done:
            rows[index] = store.done[key]
        else:
            todo.append((index, take))
    resumed = len(items) - len(todo)

    if client is None:
        n_workers = max(1, workers or os.cpu_count() or 1)
    else:
        import distributed  # noqa: F401  (the optional extra: a clear ImportError if it is missing)

        n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
    size = chunk_size or max(1, min(16, -(-len(todo) // (4 * n_workers))))
    if size < 1:
        raise InvalidInputError(f"chunk_size must be at least 1, not {chunk_size}")
    chunks = _chunks(todo, size)
    engine = _dask_engine(context, chunks, client) if client is not None else _local_engine(context, chunks, n_workers)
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
