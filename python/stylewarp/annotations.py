"""Annotations carried through an alignment: time intervals, ELAN ``.eaf`` files and CSV tables.

An *interval* is a ``(start_s, end_s, label)`` tuple: seconds from the first frame of a take and a text label
(a gesture phase such as ``"stroke"``, a gloss). *Tiers* are ``{tier name: [interval, ...]}``, the shape of an
ELAN annotation document (ELAN is the annotation tool of gesture and sign-language research).

:func:`transfer_intervals` maps intervals from the reference's timeline onto the other take's through an
alignment's time map (:meth:`stylewarp.MotionAlignment.transfer` calls it): a time ``t`` is the reference's
fractional frame ``t / dt``, the time map gives the other take's fractional frame, and that frame times the
other take's ``dt`` is the time on the other take. The map is extended by one frame at its end (the end of the
reference's last frame is the end of the other take's last frame), so that an annotation may end at the end
of the take. The inverse (``inverse=True``) maps the other take's times back; where the map holds (the same
frame of the other take for several reference frames) the inverse takes the middle of the hold, and times of
the other take before or after the part the map covers land on the reference's first or last frame.

:func:`read_eaf` and :func:`write_eaf` go through ``pympi-ling`` (the ``annotations`` extra: ``pip install
'stylewarp[annotations]'``); :func:`read_annotations_csv` and :func:`write_annotations_csv` need nothing (one
row per interval: ``tier,start_s,end_s,label``). ELAN stores whole milliseconds, so times written to an ``.eaf``
are rounded to the millisecond; CSV keeps every digit.
"""

from __future__ import annotations

import csv
import io
import math
import os
import xml.etree.ElementTree as etree
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Union

import numpy as np

from stylewarp._atomic import write_atomically
from stylewarp._core import InvalidInputError, MalformedFileError, StylewarpError
from stylewarp._files import check_input_file
from stylewarp.warp import inverse_time_map

__all__ = [
    "CSV_COLUMNS",
    "Interval",
    "check_eaf_times",
    "MissingExtraError",
    "read_annotations",
    "read_annotations_csv",
    "read_eaf",
    "transfer_intervals",
    "write_annotations",
    "write_annotations_csv",
    "write_eaf",
]

#: ``(start_s, end_s, label)``: an annotation's start and end in seconds and its text.
Interval = tuple[float, float, str]
#: ``{tier name: [interval, ...]}``.
Tiers = dict[str, list[Interval]]
_PathLike = Union[str, "os.PathLike[str]"]

#: The header of an annotation CSV file, one row per interval.
CSV_COLUMNS = ("tier", "start_s", "end_s", "label")

#: ELAN's MIME type of a media file it does not know (a BVH take, say).
_UNKNOWN_MIME = "unknown"
_MIME_TYPES = {".wav": "audio/x-wav", ".mpg": "video/mpeg", ".mpeg": "video/mpeg", ".mp4": "video/mp4",
               ".xml": "text/xml"}


class MissingExtraError(StylewarpError, ImportError):
    """An optional dependency is not installed; the message names the extra that brings it."""


def _pympi() -> Any:
    """``pympi.Elan``, or :class:`MissingExtraError` naming the ``annotations`` extra."""
    try:
        from pympi import Elan
    except ImportError as exc:
        raise MissingExtraError(
            f"reading and writing ELAN .eaf files needs pympi-ling ({exc}); install it with: "
            "pip install 'stylewarp[annotations]'"
        ) from None
    return Elan


def _checked_interval(interval: Any, where: str) -> Interval:
    """``interval`` as ``(float, float, str)`` after checking it (finite times, start <= end, a text label)."""
    if isinstance(interval, (str, bytes)) or not isinstance(interval, Sequence) or len(interval) != 3:
        raise InvalidInputError(f"{where}: an interval is a (start_s, end_s, label) tuple, got {interval!r}")
    start, end, label = interval
    times = []
    for name, value in (("start", start), ("end", end)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidInputError(f"{where}: the {name} of {interval!r} is not a number of seconds")
        if not math.isfinite(float(value)):
            raise InvalidInputError(f"{where}: the {name} of {interval!r} is not finite")
        times.append(float(value))
    if times[0] > times[1]:
        raise InvalidInputError(f"{where}: {interval!r} ends before it starts")
    if not isinstance(label, str):
        raise InvalidInputError(f"{where}: the label of {interval!r} is not text")
    return times[0], times[1], label


def check_intervals(intervals: Iterable[Any], where: str = "intervals") -> list[Interval]:
    """The intervals as ``(float, float, str)`` tuples, each checked (:class:`InvalidInputError` naming the
    first bad one)."""
    if isinstance(intervals, (str, bytes, Mapping)):
        raise InvalidInputError(
            f"{where} must be a list of (start_s, end_s, label) tuples, got {type(intervals).__name__}"
        )
    return [_checked_interval(interval, f"{where}[{k}]") for k, interval in enumerate(intervals)]


def check_tiers(tiers: Any) -> Tiers:
    """``{tier: intervals}`` checked: text tier names (not empty), every interval checked."""
    if not isinstance(tiers, Mapping):
        raise InvalidInputError(f"tiers must be a dict {{tier name: [(start_s, end_s, label), ...]}}, got "
                                f"{type(tiers).__name__}")
    out: Tiers = {}
    for name, intervals in tiers.items():
        if not isinstance(name, str) or not name:
            raise InvalidInputError(f"a tier name must be non-empty text, got {name!r}")
        out[name] = check_intervals(intervals, f"tier {name!r}")
    return out


# ---------------------------------------------------------------------------------------------- transfer
def _extended_map(time_map: Any) -> np.ndarray:
    """The time map with one more point, ``τ(n) = τ(n − 1) + 1``: the end of the last frame."""
    tau = np.asarray(time_map, dtype=np.float64)
    if tau.ndim != 1 or tau.size == 0 or not np.all(np.isfinite(tau)):
        raise InvalidInputError("the time map must be a non-empty 1-D array of finite fractional frames")
    return np.append(tau, tau[-1] + 1.0)


def transfer_intervals(
    intervals: Iterable[Any],
    time_map: Any,
    reference_frame_time: float,
    other_frame_time: float,
    other_frames: int,
    inverse: bool = False,
    other_offset: float = 0.0,
) -> list[Interval]:
    """Intervals on the reference's timeline mapped onto the other take's (``inverse``: the other way).

    Args:
        intervals: ``(start_s, end_s, label)`` tuples, seconds of the reference (of the other take with
            ``inverse``).
        time_map: ``(n,)`` fractional frame of the other take per reference frame.
        reference_frame_time: seconds per frame of the reference.
        other_frame_time: seconds per frame of the other take.
        other_frames: frames of the other take the map indexes.
        inverse: map the other take's times onto the reference's.
        other_offset: seconds of the other take's timeline before its frame 0 (an alignment with open ends
            starts at the matched span's first frame).

    Returns:
        a list of ``(start_s, end_s, label)``, in the order given.

    Raises:
        InvalidInputError: a bad interval, one outside the take it is on, or a map that jumps back
            (repetitions) where an interval would come out reversed (forward) or cannot be inverted
            (``inverse``).
    """
    checked = check_intervals(intervals)
    tau = _extended_map(time_map)
    n = tau.size - 1
    if inverse:
        source_dt, target_dt, source_frames, offset_in, offset_out = (
            other_frame_time, reference_frame_time, other_frames, other_offset, 0.0)
    else:
        source_dt, target_dt, source_frames, offset_in, offset_out = (
            reference_frame_time, other_frame_time, n, 0.0, other_offset)
    duration = source_frames * source_dt
    out: list[Interval] = []
    for k, (start, end, label) in enumerate(checked):
        frames = (np.array([start, end]) - offset_in) / source_dt
        if frames[0] < -1e-9 or frames[1] > source_frames + 1e-9:
            take = "other take" if inverse else "reference"
            raise InvalidInputError(
                f"intervals[{k}] {(start, end, label)!r} lies outside the {take} (from {offset_in:g} s to "
                f"{offset_in + duration:g} s)"
            )
        if inverse:
            mapped = inverse_time_map(tau, frames) * target_dt + offset_out
        else:
            mapped = np.interp(frames, np.arange(n + 1, dtype=np.float64), tau) * target_dt + offset_out
        if mapped[1] < mapped[0]:
            raise InvalidInputError(
                f"intervals[{k}] {(start, end, label)!r} comes out reversed: the time map jumps back inside it "
                "(a repetition-aware alignment); transfer its parts between the jumps"
            )
        out.append((float(mapped[0]), float(mapped[1]), label))
    return out


# ---------------------------------------------------------------------------------------------- ELAN
def read_eaf(path: _PathLike) -> Tiers:
    """The tiers of an ELAN ``.eaf`` file: ``{tier: [(start_s, end_s, label), ...]}``, each tier's intervals
    in time order (through ``pympi-ling``, the ``annotations`` extra).

    A reference tier (whose annotations refer to a parent annotation instead of having times of their own)
    gives its annotations the times of their parent.

    Raises:
        MissingExtraError: pympi-ling is not installed.
        FileNotFoundError: no such file.
        MalformedFileError: not an ELAN file, or an annotation whose time slot has no time (a subdivision ELAN
            has not aligned).
    """
    elan = _pympi()
    check_input_file(path, "ELAN file")
    try:
        eaf = elan.Eaf(os.fspath(path), suppress_version_warning=True)
    except Exception as exc:  # pympi raises bare Exceptions (and KeyErrors) for what it cannot parse
        raise MalformedFileError(
            f"{os.fspath(path)}: not a readable ELAN .eaf file ({type(exc).__name__}: {exc})"
        ) from None
    tiers: Tiers = {}
    for name in eaf.get_tier_names():
        intervals = []
        for data in eaf.get_annotation_data_for_tier(name):
            start, end, label = data[0], data[1], data[2]
            if start is None or end is None:
                raise MalformedFileError(
                    f"{os.fspath(path)}: tier {name!r} has the annotation {label!r} without a time; align it in "
                    "ELAN first"
                )
            intervals.append((start / 1000.0, end / 1000.0, label if label is not None else ""))
        tiers[name] = sorted(intervals, key=lambda interval: (interval[0], interval[1]))
    return tiers


def _milliseconds(interval: Interval, where: str) -> tuple[int, int]:
    """The interval's start and end in whole milliseconds, as ELAN stores them (InvalidInputError for one
    before 0 s or shorter than a millisecond once rounded)."""
    start, end = round(interval[0] * 1000.0), round(interval[1] * 1000.0)
    if start < 0:
        raise InvalidInputError(f"{where}: {interval!r} starts before 0 s, which ELAN cannot store")
    if end <= start:
        raise InvalidInputError(
            f"{where}: {interval!r} is shorter than the millisecond ELAN stores (an annotation of ELAN lasts at "
            "least 1 ms)"
        )
    return start, end


def check_eaf_times(tiers: Mapping[str, Iterable[Any]]) -> None:
    """Raises :class:`InvalidInputError` for a tier or interval :func:`write_eaf` would refuse (before any
    file is written)."""
    for name, intervals in check_tiers(tiers).items():
        for k, interval in enumerate(intervals):
            _milliseconds(interval, f"tier {name!r}[{k}]")


def write_eaf(path: _PathLike, tiers: Mapping[str, Iterable[Any]], media: _PathLike | None = None) -> None:
    """Writes ``{tier: [(start_s, end_s, label), ...]}`` as an ELAN ``.eaf`` file (through ``pympi-ling``),
    times rounded to the millisecond, atomically (a failure leaves any previous file untouched).

    Args:
        path: the file to write.
        tiers: the tiers, in the order ELAN shows them.
        media: the take the annotations belong to, linked as the document's media (absolute and relative to
            the file's folder).

    Raises:
        MissingExtraError: pympi-ling is not installed.
        InvalidInputError: a bad tier or interval, or one that ELAN cannot store (before 0 s, or shorter than
            a millisecond once rounded).
    """
    elan = _pympi()
    checked = check_tiers(tiers)
    eaf = elan.Eaf(author="stylewarp")
    eaf.remove_tier("default")
    for name, intervals in checked.items():
        eaf.add_tier(name)
        for k, interval in enumerate(intervals):
            start, end = _milliseconds(interval, f"tier {name!r}[{k}]")
            eaf.add_annotation(name, start, end, interval[2])
    if media is not None:
        target = Path(os.fspath(media)).resolve()
        folder = Path(os.fspath(path)).resolve().parent
        relative = os.path.relpath(target, folder)
        eaf.add_linked_file(
            target.as_uri(), relpath=Path(relative).as_posix(), mimetype=_MIME_TYPES.get(target.suffix.lower(),
                                                                                         _UNKNOWN_MIME)
        )

    buffer = io.BytesIO()
    etree.ElementTree(elan.to_adocument(eaf, True)).write(buffer, xml_declaration=True, encoding="UTF-8")
    write_atomically(path, [buffer.getvalue()])


# ---------------------------------------------------------------------------------------------- CSV
def read_annotations_csv(path: _PathLike) -> Tiers:
    """The tiers of an annotation CSV file (header ``tier,start_s,end_s,label``, one row per interval), in
    the order the tiers first appear, each tier's intervals in time order.

    Raises:
        FileNotFoundError: no such file.
        MalformedFileError: another header, or a row without a tier or with times that are not numbers (the
            message names the line).
    """
    check_input_file(path, "annotation CSV file")
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header is None or tuple(cell.strip() for cell in header) != CSV_COLUMNS:
            raise MalformedFileError(
                f"{os.fspath(path)}: an annotation CSV file starts with the header {','.join(CSV_COLUMNS)}; got "
                f"{header!r}"
            )
        tiers: Tiers = {}
        for row in reader:
            line = reader.line_num
            if not row:
                continue
            if len(row) != len(CSV_COLUMNS) or not row[0]:
                raise MalformedFileError(f"{os.fspath(path)}, line {line}: expected a tier, start_s, end_s and label; "
                                         f"got {row!r}")
            try:
                start, end = float(row[1]), float(row[2])
            except ValueError:
                raise MalformedFileError(f"{os.fspath(path)}, line {line}: the times {row[1]!r}, {row[2]!r} are not "
                                         "numbers of seconds") from None
            try:
                interval = _checked_interval((start, end, row[3]), f"{os.fspath(path)}, line {line}")
            except InvalidInputError as exc:
                raise MalformedFileError(str(exc)) from None
            tiers.setdefault(row[0], []).append(interval)
    return {name: sorted(intervals, key=lambda i: (i[0], i[1])) for name, intervals in tiers.items()}


def write_annotations_csv(path: _PathLike, tiers: Mapping[str, Iterable[Any]]) -> None:
    """Writes ``{tier: [(start_s, end_s, label), ...]}`` as CSV (header ``tier,start_s,end_s,label``, every
    digit of the times kept), atomically."""
    checked = check_tiers(tiers)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for name, intervals in checked.items():
        for start, end, label in intervals:
            writer.writerow([name, repr(start), repr(end), label])
    write_atomically(path, [buffer.getvalue().encode("utf-8")])


# ---------------------------------------------------------------------------------------------- by extension
def read_annotations(path: _PathLike) -> Tiers:
    """:func:`read_eaf` for a ``.eaf`` file, :func:`read_annotations_csv` for a ``.csv`` one.

    Raises:
        InvalidInputError: any other extension.
    """
    suffix = Path(os.fspath(path)).suffix.lower()
    if suffix == ".eaf":
        return read_eaf(path)
    if suffix == ".csv":
        return read_annotations_csv(path)
    raise InvalidInputError(
        f"{os.fspath(path)}: annotations are read from ELAN .eaf or .csv files, not "
        f"{suffix or 'a file without extension'}"
    )


def write_annotations(path: _PathLike, tiers: Mapping[str, Iterable[Any]], media: _PathLike | None = None) -> None:
    """:func:`write_eaf` for a ``.eaf`` path (``media`` linked), :func:`write_annotations_csv` for ``.csv``.

    Raises:
        InvalidInputError: any other extension.
    """
    suffix = Path(os.fspath(path)).suffix.lower()
    if suffix == ".eaf":
        write_eaf(path, tiers, media=media)
    elif suffix == ".csv":
        write_annotations_csv(path, tiers)
    else:
        raise InvalidInputError(f"{os.fspath(path)}: annotations are written as ELAN .eaf or .csv files, not "
                                f"{suffix or 'a file without extension'}")
