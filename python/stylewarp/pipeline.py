"""What most users call: align two takes, or compare several styles with one reference.

:func:`align` fits the eigenposture basis on the reference take (or reuses one), projects both takes, aligns
them with a method object (the velocity method by default) and returns a :class:`MotionAlignment`, which warps
the other take onto the reference timeline when asked (:mod:`stylewarp.warp`). :func:`compare_styles` does it
for many takes at once: one basis fitted on the reference, every take aligned (in parallel by
:func:`stylewarp.align_batch` for Dtw, FastDtw and Adaptive; pair by pair for Velocity), and a report of how
each style differs from the reference in timing (duration, tempo, holds and skips) and in space (which body
parts carry the remaining difference once the timing is removed).

Each take is linearized once per call: the reference's weighted features serve the basis, its coordinates and
the residual energies; the other take's serve its coordinates; the warped take is linearized once, when its
coordinates or residual energies are first asked for.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Callable, cast

import numpy as np

from stylewarp import _core
from stylewarp._alignment import Alignment
from stylewarp._core import InvalidInputError
from stylewarp._files import file_label
from stylewarp._multilevel import BatchMethod, MethodLike, align_batch
from stylewarp._progress import ProgressBar
from stylewarp._repetitions import repetition_alignment
from stylewarp._takes import is_pathlike, load_motion
from stylewarp._velocity import reference_precomputation, velocity_alignment
from stylewarp.basis import EigenpostureBasis
from stylewarp.results import AlignmentWarning, MotionAlignment, StyleComparison
from stylewarp.skeleton import check_joint_names
from stylewarp.warp import warp_motion

__all__ = ["align", "compare_styles", "load_motion"]


def _take_name(take: Any, default: str) -> str:
    """What reports call a take: a path's file stem, else ``default``."""
    return file_label(take) if is_pathlike(take) else default


def check_same_skeleton(
    reference: Any, other: Any, what: str = "the other take", files: tuple[Any, Any] = (None, None)
) -> None:
    """Raises ``InvalidInputError`` naming both takes (``what`` is the other take, ``files`` the inputs
    ``(reference, other)`` as given: a path names its file) and the joints that differ unless ``other`` has
    the reference's joints in its order."""
    reference_file, other_file = (os.fspath(f) if is_pathlike(f) else None for f in files)
    check_joint_names(other.joint_names, reference.joint_names, what, "the reference", other_file, reference_file)


def _check_basis(basis: Any) -> EigenpostureBasis:
    if not isinstance(basis, EigenpostureBasis):
        raise InvalidInputError(
            f"basis must be a stylewarp.EigenpostureBasis (from EigenpostureBasis.fit or .load), not "
            f"{type(basis).__name__}"
        )
    return basis


#: The memory budget of a resampled take: the Rust core's default ``memory_limit`` (1 GiB).
_RESAMPLE_LIMIT = 1 << 30


def _on_reference_rate(reference: Any, other: Any) -> tuple[Any, str | None]:
    """``other`` resampled (slerp, lerp for translations) to the reference's frame rate when the two differ,
    with a note saying so; unchanged and ``None`` otherwise."""
    ref_dt, other_dt = float(reference.frame_time), float(other.frame_time)
    if abs(ref_dt - other_dt) <= 1e-9 * ref_dt:
        return other, None

    duration = (len(other) - 1) * other_dt
    frames = np.floor(duration / ref_dt + 1e-9) + 1
    # The resampled take's rotations and positions (8 bytes a number), under the default memory budget.
    needed = frames * max(1, other.n_joints) * 7 * 8 if np.isfinite(frames) else float("inf")
    if not needed <= _RESAMPLE_LIMIT:
        raise InvalidInputError(
            f"the other take ({len(other)} frames at {other_dt:g} s per frame) resampled to the reference's "
            f"{ref_dt:g} s per frame would need {frames:.3g} frames ({needed / 2**30:.3g} GiB), above the "
            f"memory limit of {_RESAMPLE_LIMIT / 2**30:g} GiB; check the frame times of both takes"
        )
    n_frames = int(frames)
    times = np.minimum(np.arange(n_frames) * (ref_dt / other_dt), len(other) - 1.0)
    resampled = warp_motion(other, times, frame_time=ref_dt)
    note = (
        f"the other take was resampled from {1 / other_dt:.4g} fps to the reference's {1 / ref_dt:.4g} fps "
        f"(slerp; {len(other)} to {n_frames} frames) before aligning"
    )
    return resampled, note


def _align_pair(
    method: Any, reference: Any, other: Any, basis: EigenpostureBasis, x: Any, y: Any, **precomputed: Any
) -> Any:
    """The alignment of two takes whose coordinates are ``x``, ``y``: the velocity method works on the takes
    themselves (forward kinematics), every other method on the coordinates. ``precomputed``: the velocity
    method's :func:`stylewarp._velocity.reference_precomputation`, for many pairs with one reference."""
    if method.name == "velocity":
        return velocity_alignment(method, reference, other, basis, x, y, **precomputed)
    if method.name == "repetitions":
        return repetition_alignment(method, reference, other, basis, x, y)
    return method.align(x, y)


def _with_open_ends(method: Any, open_begin: bool, open_end: bool) -> Any:
    """``method`` with free ends for :func:`align` (a Dtw with ``open_begin``/``open_end`` set); the other
    methods cannot honour them and are refused by name."""
    for name, value in (("open_begin", open_begin), ("open_end", open_end)):
        if not isinstance(value, (bool, np.bool_)):
            raise InvalidInputError(f"{name} must be True or False, got {value!r}")
    if not (open_begin or open_end):
        return method
    if method.name != "dtw":
        reason = (
            "it already plays idle lead-in and lead-out in real time, but its velocity DTW and refinements are "
            "closed-ended"
            if method.name == "velocity"
            else "its multi-level recursion projects closed-ended paths"
        )
        raise InvalidInputError(
            f"open_begin/open_end need the Dtw method; the {method.name!r} method cannot honour them ({reason}). "
            "Use method=stylewarp.Dtw(band=...) or stylewarp.find to locate the gesture first"
        )
    data = method.to_dict()
    data["open_begin"] = bool(open_begin or data.get("open_begin"))
    data["open_end"] = bool(open_end or data.get("open_end"))
    return _core.method_from_dict(data)


def _cropped_to_match(
    other: Any, y: np.ndarray, alignment: Any
) -> tuple[Any, np.ndarray, Any, tuple[int, int] | None]:
    """With open ends the path covers frames ``j0..j1`` of the other take only: that span of the take and of
    its coordinates, the path shifted to start at ``(0, 0)``, and ``(j0, j1)`` (``None`` for the whole take)."""
    j0, j1 = alignment.span
    if (j0, j1) == (0, len(y) - 1):
        return other, y, alignment, None
    shifted = Alignment(alignment.path - np.array([0, j0]), alignment.cost, alignment.distance)
    return other[j0 : j1 + 1], y[j0 : j1 + 1], shifted, (j0, j1)


def _emit(result: MotionAlignment) -> MotionAlignment:
    for line in result.warnings:
        warnings.warn(line, AlignmentWarning, stacklevel=3)
    return result


def align(
    reference: Any,
    other: Any,
    method: MethodLike = "velocity",
    n_components: int = 4,
    basis: EigenpostureBasis | None = None,
    whiten: bool = False,
    open_begin: bool = False,
    open_end: bool = False,
) -> MotionAlignment:
    """Aligns ``other`` to ``reference`` in the eigenposture space and warps it onto the reference timeline.

    Args:
        reference: a :class:`stylewarp.Motion` take or the path of a BVH file.
        other: the same for the take to align, with the reference's joints.
        method: a method object (``stylewarp.Velocity()``, the default with its default parameters: it
            follows the timing of real style pairs best, see the phase-event evaluation in docs/evaluation.md;
            ``stylewarp.Adaptive()``, ``stylewarp.FastDtw(radius=10)``, ``stylewarp.Dtw(max_run=2)``,
            ``stylewarp.Adaptive.paper()``, ``stylewarp.Repetitions()`` for takes that repeat a rhythmic pattern
            a different number of times) or the name of one (``"velocity"``, ``"adaptive"``, ``"fastdtw"``,
            ``"dtw"``, ``"repetitions"``).
        n_components: ``r``, eigenpostures of the basis fitted on the reference (ignored when ``basis``
            is given).
        basis: a basis to reuse (e.g. fitted once for many takes); it must have the reference's joints.
        whiten: whiten the coordinates (the paper's ``Σ⁺Uᵀ M``) or use plain PCA scores (``Uᵀ M``, the
            default: whitening amplifies the low-variance eigenpostures, where the style change and the noise
            live, and every method lands further from the true timing; docs/evaluation.md has the
            numbers). Ignored when ``basis`` is given.
        open_begin: the reference's gesture is a part of the other take, which may have extra frames before
            it: the reference is matched whole inside the other take, whose unmatched lead-in is dropped (the
            result's ``other`` is the matched span, ``other_span`` its first and last frame in the take given).
            Exact DTW only (``"dtw"`` or a ``stylewarp.Dtw``); the other methods raise
            :class:`InvalidInputError` (Velocity already plays idle lead-in and lead-out in real time, but not a
            different gesture before or after). To align a reference that is the longer take, swap the two.
        open_end: the same for extra frames after the gesture (an unmatched lead-out is dropped).

    Returns:
        a :class:`MotionAlignment` (path, cost, time_map, tempo, warped, ...).

    Raises:
        InvalidInputError: different skeletons (naming the joints), a bad method or basis, bad input.
        MalformedFileError: a malformed BVH file. FileNotFoundError: a path that does not exist.

    Example:
        >>> import stylewarp
        >>> data = "python/stylewarp/data/dataset-1_bye_"
        >>> result = stylewarp.align(data + "normal_001.bvh", data + "tired_001.bvh")
        >>> len(result.warped) == len(result.reference)
        True
        >>> result.method.name, result.duration_ratio > 1.8
        ('velocity', True)
    """
    method = _with_open_ends(_core.as_method(method), open_begin, open_end)
    names = (_take_name(reference, "reference"), _take_name(other, "other take"))
    files = (reference, other)
    reference = load_motion(reference, "reference")
    other = load_motion(other, "other")
    check_same_skeleton(reference, other, files=files)
    other, note = _on_reference_rate(reference, other)
    if basis is None:
        basis, reference_features = EigenpostureBasis._fit_weighted(reference, n_components=n_components, whiten=whiten)
    else:
        reference_features = _check_basis(basis)._weighted_features(reference)
    x = basis._project(reference_features)
    y = basis.transform(other)
    alignment = _align_pair(method, reference, other, basis, x, y)
    other, y, alignment, span = _cropped_to_match(other, y, alignment)
    result = MotionAlignment(reference, other, alignment, basis, method, x, y, reference_features)
    result.other_span = span
    result.names = names
    if note:
        result._notes.append(note)
    return _emit(result)


def _name_takes(takes: Any) -> list[tuple[str, Any]]:
    """``[(name, Motion or path)]`` from a dict or a sequence (paths named by file stem)."""
    if isinstance(takes, Mapping):
        named = [(str(k), v) for k, v in takes.items()]
    elif isinstance(takes, Sequence) and not isinstance(takes, (str, bytes)):
        named = []
        for k, take in enumerate(takes):
            if is_pathlike(take):
                named.append((file_label(take), take))
            else:
                named.append((str(getattr(take, "name", None) or f"take_{k + 1}"), take))
    else:
        raise InvalidInputError("takes must be a dict {name: Motion or path} or a list of Motions or BVH paths")
    if not named:
        raise InvalidInputError("takes is empty: give at least one take to compare with the reference")
    seen: set[str] = set()
    for name, _ in named:
        if name in seen:
            raise InvalidInputError(f"two takes are named {name!r}; pass a dict {{name: take}} with distinct names")
        seen.add(name)
    return named


def compare_styles(
    reference: Any,
    takes: Any,
    method: MethodLike = "velocity",
    n_components: int = 4,
    whiten: bool = False,
    threads: int | None = None,
    progress: bool | Callable[[int, int], None] = False,
) -> StyleComparison:
    """Aligns every take to one reference on one basis and reports how the styles differ.

    Args:
        reference: the reference :class:`stylewarp.Motion` or the path of a BVH file.
        takes: ``{name: Motion or path}``, or a list of Motions or paths (a path is named by its file stem).
        method: a method object or its name (see :func:`align`).
        n_components: ``r``, eigenpostures of the basis fitted on the reference.
        whiten: whitened coordinates or plain PCA scores (the default); see :func:`align`.
        threads: worker threads of :func:`stylewarp.align_batch` (default: all cores); Dtw, FastDtw and
            Adaptive only (Velocity aligns pair by pair).
        progress: ``True`` for a bar on stderr (when it is a terminal), or a callable ``(done, total)``; the
            takes are then aligned in chunks of a few per thread so that the progress can advance.

    Returns:
        a :class:`StyleComparison` (``.alignments``, ``.to_markdown()``, ``.to_json()``, ``.plot()``).

    Raises:
        InvalidInputError: a take with another skeleton (naming the take and the joints), duplicate names, a
            bad method. FileNotFoundError: a path that does not exist.
    """
    method = _core.as_method(method)
    reference_path = os.fspath(reference) if is_pathlike(reference) else None
    if is_pathlike(reference):
        reference_name = file_label(reference)
    else:
        reference_name = str(getattr(reference, "name", None) or "reference")
    reference = load_motion(reference, "reference")
    given = _name_takes(takes)
    take_paths = {name: (os.fspath(take) if is_pathlike(take) else None) for name, take in given}
    named = [(name, load_motion(take, f"take {name!r}")) for name, take in given]
    for name, take in named:
        check_same_skeleton(reference, take, f"take {name!r}", files=(reference_path, take_paths[name]))
    resampled = [_on_reference_rate(reference, take) for _, take in named]
    named = [(name, take) for (name, _), (take, _) in zip(named, resampled)]
    basis, reference_features = EigenpostureBasis._fit_weighted(reference, n_components=n_components, whiten=whiten)
    x = basis._project(reference_features)
    ys = [basis.transform(take) for _, take in named]

    precomputed: dict[str, Any] = {}
    if method.name == "velocity":  # the reference's features and active span, once for all takes

        precomputed = reference_precomputation(method, reference, basis)
    total = len(named)
    bar = ProgressBar(total, "aligning", enabled=progress is True)
    report = progress if callable(progress) else None
    chunk = total if not progress else max(1, 2 * (threads or os.cpu_count() or 1))
    results: list[Any] = []
    try:
        for start in range(0, total, chunk):
            part = ys[start : start + chunk]
            if method.name in ("velocity", "repetitions"):  # per pair, on the takes themselves
                takes = [take for _, take in named[start : start + chunk]]
                results.extend(
                    _align_pair(method, reference, t, basis, x, y, **precomputed) for t, y in zip(takes, part)
                )
            else:
                batch_method = cast(BatchMethod, method)  # a series method (the takes ran above)
                results.extend(align_batch([x] * len(part), part, method=batch_method, threads=threads))
            bar.update(len(results), named[min(len(results), total) - 1][0])
            if report is not None:
                report(len(results), total)
    finally:
        bar.close()
    alignments = {}
    for (name, take), result, y, (_, note) in zip(named, results, ys, resampled):
        alignment = MotionAlignment(reference, take, result, basis, method, x, y, reference_features)
        if note:
            alignment._notes.append(note)
        for line in alignment.warnings:
            warnings.warn(f"take {name!r}: {line}", AlignmentWarning, stacklevel=2)
        alignments[name] = alignment
    return StyleComparison(reference, reference_name, basis, alignments, method, reference_path, take_paths)
