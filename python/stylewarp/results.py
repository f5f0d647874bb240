"""The result and report types of the workflows: :class:`MotionAlignment` (one pair) and
:class:`StyleComparison` (many takes against one reference). They store what the pipeline
(:mod:`stylewarp.pipeline`) computed; everything derived (time map, tempo, warped take, residual energies) is
computed on first use and cached.

Residual energy per substructure: after alignment the warped take has the reference's frame count, so the two
can be compared frame by frame in the basis's *weighted* linearized features (rotation vectors about the
reference's mean rotations, each joint's columns multiplied by its body-mass weight, see
:mod:`stylewarp.basis`). The residual energy of a substructure (left_hand, right_hand, upper_body, lower_body)
is the mean over frames of the squared difference summed over its joints' columns
(:meth:`EigenpostureBasis.energy_by_group`); the report gives the total (in weighted rad², per frame) and each
substructure's share of it (the shares sum to 1; all zero when the warped take equals the reference).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from functools import cached_property
from typing import Any
from urllib.parse import quote

import numpy as np

from stylewarp import _core
from stylewarp._table import ROW_COLUMNS, format_cell, markdown_text
from stylewarp.annotations import transfer_intervals
from stylewarp.basis import EigenpostureBasis
from stylewarp.features import (
    MID_GESTURE_OFFSET,
    SAME_GESTURE_SIMILARITY,
    activity_similarity,
    end_pose_offsets,
    joint_activity,
)
from stylewarp.plots import plot_alignment, plot_poses, plot_tempo
from stylewarp.skeleton import SUBSTRUCTURES
from stylewarp.viewer import alignment_html, comparison_html, write_html
from stylewarp.warp import inverse_time_map, retime, tempo_curve, warp_motion

__all__ = ["TEMPO_SIGMA", "AlignmentWarning", "MotionAlignment", "StyleComparison", "jsonable", "markdown_text"]

#: Smoothing of the tempo curves, seconds of the reference (see :func:`stylewarp.warp.tempo_curve`).
TEMPO_SIGMA = 0.1

#: A hold, a skip or a stretch at the method's tempo limit longer than this (seconds) is reported.
SATURATION_SECONDS = 0.5
#: Below this share of diagonal steps a pair is reported as implausible (style pairs of one gesture measured
#: 0.39-0.95 with the default method, takes of different gestures 0.29-0.58).
MIN_DIAGONAL_SHARE = 0.25


class AlignmentWarning(UserWarning):
    """A result that may be doubtful: long holds or skips, a path at its tempo limit, an implausible pair, or
    a take resampled to the reference's frame rate. The same one-line texts are in
    :attr:`MotionAlignment.warnings`."""


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop)]`` of the maximal runs of ``True`` in a 1-D boolean array (``stop`` exclusive); the runs
    of holds and skips of a path come from Rust (``_core.path_runs``)."""
    edges = np.flatnonzero(np.diff(np.concatenate(([False], mask, [False])).astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def _run_limit(method: Any) -> int | None:
    """The run limit a method imposes on the finest path (``None`` when it imposes none; the velocity
    method's limit is relaxed wherever it admits no path, and its map is smoothed, so it is no hard limit)."""
    if method.name == "velocity":
        return None
    limit = getattr(method, "max_run", None)
    return int(limit) if isinstance(limit, (int, np.integer)) else None


def doubtful_result_warnings(result: MotionAlignment) -> list[str]:
    """The one-line warnings of an alignment: holds or skips and stretches at the method's tempo limit that
    last longer than :data:`SATURATION_SECONDS` (and where), and an implausible pair (a tiny share of
    diagonal steps). The cost per frame is not used: on the public takes it did not separate takes of other
    gestures (up to 2.8× the reference's spread) from style pairs of one gesture (up to 4.1×)."""
    out: list[str] = []
    ref_dt, other_dt = float(result.reference.frame_time), float(result.other.frame_time)
    # a repetition-aware path is monotone between its jumps: the runs of each piece
    pieces = result.alignment.segments() if hasattr(result.alignment, "segments") else [result.path]
    runs = [
        (piece, run) for piece in pieces for run in _core.path_runs(np.ascontiguousarray(piece - piece[0])).tolist()
    ]
    for piece, (kind, start, steps) in runs:
        what, dt = ("skips", other_dt) if kind == 1 else ("holds a frame of the other take", ref_dt)
        if steps * dt > SATURATION_SECONDS:
            i0, j0 = piece[start]
            # a skip from the first cell or into the last one is a cut: that part of the other take is not shown
            at_start = piece is pieces[0] and start == 0
            at_end = piece is pieces[-1] and start + steps == len(piece) - 1
            if kind == 1 and (at_start or at_end):
                out.append(
                    f"the warped take leaves out the other take's {'first' if at_start else 'last'} "
                    f"{steps * dt:.2f} s: it idles or moves longer there than the reference does"
                )
                continue
            out.append(
                f"the path {what} for {steps * dt:.2f} s at {i0 * ref_dt:.2f} s of the reference "
                f"({j0 * other_dt:.2f} s of the other take)"
            )
    limit = _run_limit(result.method)
    if limit is not None and len(result.time_map) > 2:
        slope = np.gradient(result.time_map)
        window = max(1, int(round(SATURATION_SECONDS / ref_dt)))
        mean_slope = np.convolve(slope, np.ones(3) / 3, mode="same")
        at_limit = ((mean_slope >= 0.95 * (limit + 1), "fastest"), (mean_slope <= 1.05 / (limit + 1), "slowest"))
        for mask, which in at_limit:
            for start, stop in _runs(mask):
                if stop - start > window:
                    out.append(
                        f"the path runs at its {which} allowed tempo (max_run={limit}) for "
                        f"{(stop - start) * ref_dt:.2f} s from {start * ref_dt:.2f} s of the reference; a larger "
                        "max_run may follow the timing better"
                    )
    similarity = activity_similarity(joint_activity(result.reference), joint_activity(result.other))
    if similarity < SAME_GESTURE_SIMILARITY:
        out.append(
            f"the takes move different parts of the body (activity similarity {similarity:.2f} < "
            f"{SAME_GESTURE_SIMILARITY}): they are unlikely to show the same gesture"
        )
    start, end = end_pose_offsets(result.reference, result.other)
    far = [(what, pose, value) for what, pose, value in (("starts", "first", start), ("ends", "last", end))
           if value > MID_GESTURE_OFFSET]
    if far:
        amounts = " and ".join(f"{what} {value:.1f}×" for what, _, value in far)
        poses = " and ".join(pose for _, pose, _ in far)
        out.append(
            f"the other take {amounts} the reference's range of motion away from the reference's {poses} "
            f"pose{'s' if len(far) > 1 else ''}: it may begin or end in the middle of the gesture (a hand "
            "already raised, say), where there is nothing to align it to"
        )
    diagonal = result.alignment.statistics()["diagonal_steps"] / max(1, len(result.path) - 1)
    if len(result.path) > 10 and diagonal < MIN_DIAGONAL_SHARE:
        out.append(f"only {diagonal:.0%} of the path's steps are diagonal: the two takes may not show the same gesture")
    return out


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays, tuples and paths turned into plain JSON types."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def describe_method(method: Any) -> str:
    """``"adaptive (radius=10, max_run=2, ...)"``: a method object's name and parameters, for reports (switches
    left at their default, such as ``open_begin=False``, are not named)."""
    defaults = type(method)().to_dict()
    params = {
        k: v
        for k, v in method.to_dict().items()
        if k != "method" and v is not None and not (isinstance(v, bool) and defaults.get(k) == v)
    }
    return method.name + (" (" + ", ".join(f"{k}={v}" for k, v in params.items()) + ")" if params else "")


class MotionAlignment:
    """The result of :func:`stylewarp.align`: a path between a reference take and another take, and the other
    take warped onto the reference timeline.

    Attributes:
        reference, other: the two :class:`stylewarp.Motion` takes.
        alignment: the engine's :class:`stylewarp.Alignment` (path, cost, distance).
        basis: the :class:`stylewarp.EigenpostureBasis` both takes were projected into.
        method: the method object that aligned them (``stylewarp.Adaptive(...)``, ...).
        reference_coords, other_coords: ``(n, r)`` and ``(m, r)`` eigenposture coordinates that were aligned.
    """

    def __init__(
        self,
        reference: Any,
        other: Any,
        alignment: Any,
        basis: EigenpostureBasis,
        method: Any,
        reference_coords: np.ndarray,
        other_coords: np.ndarray,
        reference_features: np.ndarray | None = None,
    ) -> None:
        """Stores the pipeline's results (use :func:`stylewarp.align`). ``reference_features``: the
        reference's weighted features when the pipeline has them, so that they are not computed again."""
        self.reference = reference
        self.other = other
        self.alignment = alignment
        self.basis = basis
        self.method = method
        self.reference_coords = reference_coords
        self.other_coords = other_coords
        self._reference_features = reference_features
        self._notes: list[str] = []
        #: ``(j0, j1)``: with ``align(..., open_begin=True/open_end=True)`` the frames of the original other
        #: take that matched the reference (``other`` is then that span); ``None`` for closed ends.
        self.other_span: tuple[int, int] | None = None
        #: ``(reference name, other name)``: what the figures' titles and legends call the two takes (the
        #: file stems when :func:`stylewarp.align` read them from files, the take's name in a
        #: :class:`StyleComparison`); ``None`` for generic words. Assign it to name takes given as Motions.
        self.names: tuple[str, str] | None = None

    @cached_property
    def warnings(self) -> list[str]:
        """One line per reason to doubt this result (see :class:`AlignmentWarning`); empty when there is
        none."""
        return [*self._notes, *doubtful_result_warnings(self)]

    # ------------------------------------------------------------------ timing
    @cached_property
    def time_map(self) -> np.ndarray:
        """``(n,)`` fractional frame of ``other`` for every reference frame: the map the warped take uses
        (:attr:`stylewarp.Alignment.time_map`; monotone but where a repetition-aware path jumps)."""
        tau = self.alignment.time_map
        tau.setflags(write=False)
        return tau

    @cached_property
    def tempo(self) -> np.ndarray:
        """``(n,)`` smoothed local time-scale, seconds of ``other`` per reference second
        (:func:`stylewarp.warp.tempo_curve`, ``sigma`` = :data:`TEMPO_SIGMA`; a repetition-aware map piece by
        piece between its jumps, which are splices, not tempo)."""
        jumps = getattr(self.alignment, "jumps", None)
        cuts = [] if jumps is None else sorted(int(r) for r in jumps[:, 0])
        pieces = np.split(np.asarray(self.time_map), cuts)
        return np.concatenate([
            tempo_curve(
                piece,
                sigma=TEMPO_SIGMA,
                reference_frame_time=float(self.reference.frame_time),
                other_frame_time=float(self.other.frame_time),
            )
            for piece in pieces
        ])

    @cached_property
    def warped(self) -> Any:
        """``other`` resampled at :attr:`time_map`: the reference's frame count and frame time, the other's
        skeleton (a method whose path jumps between cycles continues the root trajectory across its jumps:
        ``stylewarp.RepetitionAlignment.warp_motion``)."""
        if hasattr(self.alignment, "warp_motion"):
            return self.alignment.warp_motion(self.other, frame_time=float(self.reference.frame_time))
        return warp_motion(self.other, self.time_map, frame_time=float(self.reference.frame_time))

    @cached_property
    def retimed(self) -> Any:
        """``reference`` played with the other take's timing: the other take's frame count and frame time,
        the reference's poses and skeleton, resampled at the inverse of :attr:`time_map`
        (:func:`stylewarp.warp.inverse_time_map`; a hold of the map plays the middle of its reference frames)
        by :func:`stylewarp.retime`. Neutral poses with angry timing, say; :attr:`warped` is the converse.

        Raises:
            InvalidInputError: a repetition-aware map that jumps back between cycles (no inverse).
        """
        frames = np.arange(len(self.other), dtype=np.float64)
        return retime(self.reference, inverse_time_map(np.asarray(self.time_map), frames),
                      frame_time=float(self.other.frame_time))

    def transfer(self, intervals: Iterable[Any], inverse: bool = False) -> list[tuple[float, float, str]]:
        """Intervals on the reference's timeline carried onto the other take's through :attr:`time_map`
        (:func:`stylewarp.annotations.transfer_intervals`); with ``inverse`` the other take's intervals carried
        onto the reference's.

        Args:
            intervals: ``(start_s, end_s, label)`` tuples, seconds from the take's first frame (the other
                take's as given to :func:`stylewarp.align`, also when open ends matched only a part of it).
            inverse: map from the other take onto the reference.

        Returns:
            the ``(start_s, end_s, label)`` tuples on the other timeline, in the order given.

        Raises:
            InvalidInputError: a bad interval or one outside its take; with a repetition-aware path, an
                interval across a jump back, or ``inverse`` (its map is not invertible).

        Example:
            >>> import stylewarp
            >>> take = "python/stylewarp/data/dataset-1_bye_normal_001.bvh"
            >>> [(round(s, 6), round(e, 6), label) for s, e, label in
            ...  stylewarp.align(take, take).transfer([(0.5, 1.25, "stroke")])]
            [(0.5, 1.25, 'stroke')]
        """
        offset = 0 if self.other_span is None else self.other_span[0]
        return transfer_intervals(
            intervals,
            np.asarray(self.time_map),
            reference_frame_time=float(self.reference.frame_time),
            other_frame_time=float(self.other.frame_time),
            other_frames=len(self.other),
            inverse=inverse,
            other_offset=offset * float(self.other.frame_time),
        )

    @cached_property
    def warped_features(self) -> np.ndarray:
        """The warped take's weighted linearized features ``(n, 3J)`` in the basis (linearized once)."""
        return self.basis._weighted_features(self.warped)

    @cached_property
    def warped_coords(self) -> np.ndarray:
        """The warped take's eigenposture coordinates ``(n, r)``."""
        return self.basis._project(self.warped_features)

    @property
    def path(self) -> np.ndarray:
        """The ``(K, 2)`` int64 warping path; column 0 indexes the reference, column 1 the other take."""
        return self.alignment.path

    @property
    def cost(self) -> float:
        """The DP objective at the end cell (see :class:`stylewarp.Alignment`)."""
        return float(self.alignment.cost)

    @property
    def distance(self) -> float:
        """The plain sum of Euclidean distances between matched coordinates along the path."""
        return float(self.alignment.distance)

    @property
    def longest_run(self) -> int:
        """Longest run of consecutive vertical or horizontal steps (holds or skips)."""
        return int(self.alignment.longest_run)

    @property
    def non_diagonal_share(self) -> float:
        """Share of the path's steps that are not diagonal."""
        return float(self.alignment.non_diagonal_share)

    @property
    def duration_ratio(self) -> float:
        """Duration of the other take over the reference's (seconds, ``len × frame_time``)."""
        return (len(self.other_coords) * float(self.other.frame_time)) / (
            len(self.reference_coords) * float(self.reference.frame_time)
        )

    def path_statistics(self) -> dict[str, Any]:
        """Step counts, longest hold and skip (:meth:`stylewarp.Alignment.statistics`)."""
        return self.alignment.statistics()

    def tempo_statistics(self) -> dict[str, float]:
        """``mean``, ``min``, ``max`` and ``std`` of :attr:`tempo`."""
        t = self.tempo
        return {"mean": float(t.mean()), "min": float(t.min()), "max": float(t.max()), "std": float(t.std())}

    @cached_property
    def _residual_energy(self) -> dict[str, float]:
        if self._reference_features is None:
            self._reference_features = self.basis._weighted_features(self.reference)
        return self.basis.energy_by_group(self.warped_features - self._reference_features)

    def residual_energy(self) -> dict[str, float]:
        """Mean squared weighted-feature difference per frame between the warped take and the reference, per
        substructure (module docs)."""
        return dict(self._residual_energy)

    def to_dict(self, arrays: bool = True) -> dict[str, Any]:
        """A JSON-ready summary (plain Python types only); with ``arrays`` also the path, time map and tempo
        curve."""
        energy = self.residual_energy()
        total = sum(energy.values())
        out: dict[str, Any] = {
            "method": self.method.to_dict(),
            "n_components": int(self.basis.n_components_),
            "reference_frames": len(self.reference_coords),
            "other_frames": len(self.other_coords),
            "reference_frame_time": float(self.reference.frame_time),
            "other_frame_time": float(self.other.frame_time),
            "duration_ratio": self.duration_ratio,
            "cost": self.cost,
            "distance": self.distance,
            "longest_run": self.longest_run,
            "non_diagonal_share": self.non_diagonal_share,
            "path_statistics": self.path_statistics(),
            "tempo": self.tempo_statistics(),
            "residual_energy": total,
            "residual_shares": {g: (e / total if total > 0 else 0.0) for g, e in energy.items()},
            "warnings": list(self.warnings),
        }
        if hasattr(self.alignment, "cycle_report"):  # stylewarp.Repetitions: which cycles were matched
            found = self.alignment.cycles
            out["cycle_detection"] = {
                "found": found.found,
                "period_seconds": found.period_seconds,
                "strength": found.strength,
                "reason": found.reason,
            }
            out["cycles"] = jsonable(self.alignment.cycle_report())
            out["jumps"] = self.alignment.jumps.tolist()
        if arrays:
            out["path"] = self.path.tolist()
            out["time_map"] = self.time_map.tolist()
            out["tempo_curve"] = self.tempo.tolist()
        return jsonable(out)

    def plot(self, path: str | os.PathLike[str] | None = None, component: int = 0) -> Any:
        """The paper's Fig. 3 for this pair (:func:`stylewarp.plots.plot_alignment`), saved if ``path`` is
        given."""
        return plot_alignment(self, path=path, component=component)

    def to_html(self, path: str | os.PathLike[str] | None = None, names: tuple[str, str] | None = None) -> str:
        """A self-contained HTML page that animates the reference, the other take and the warped take in
        sync, with the tempo curve and the path (:func:`stylewarp.viewer.alignment_html`); written
        atomically to ``path`` if given. ``names``: the two takes' names on the page. Returns the page."""
        page = alignment_html(self, names=names)
        if path is not None:
            write_html(path, page)
        return page

    def plot_poses(self, path: str | os.PathLike[str] | None = None, n_poses: int = 6) -> Any:
        """The paper's Fig. 4 for this pair (:func:`stylewarp.plots.plot_poses`), saved if ``path`` is
        given."""
        return plot_poses(self, path=path, n_poses=n_poses)

    def __repr__(self) -> str:
        """A one-line summary."""
        return (
            f"MotionAlignment({self.method.name}, {len(self.reference_coords)}×{len(self.other_coords)} frames, "
            f"cost={self.cost:.4g}, longest_run={self.longest_run}, duration_ratio={self.duration_ratio:.3f})"
        )


def _markdown_link(target: str | os.PathLike[str]) -> str:
    """A relative link target for Markdown: ``/`` separators, anything but unreserved characters
    percent-encoded (spaces and parentheses included)."""
    return quote(os.fspath(target).replace(os.sep, "/"), safe="/-_.~")


class StyleComparison:
    """The result of :func:`stylewarp.compare_styles`: every take aligned to one reference on one basis.

    Attributes:
        reference: the reference :class:`stylewarp.Motion`; reference_name: its name.
        basis: the :class:`stylewarp.EigenpostureBasis` fitted on the reference.
        alignments: ``{take name: MotionAlignment}`` in the order the takes were given.
        method: the method object that aligned them.
    """

    def __init__(
        self,
        reference: Any,
        reference_name: str,
        basis: EigenpostureBasis,
        alignments: Mapping[str, MotionAlignment],
        method: Any,
        reference_path: str | None = None,
        take_paths: Mapping[str, str | None] | None = None,
    ) -> None:
        """Stores the alignments (use :func:`stylewarp.compare_styles`); ``reference_path`` and
        ``take_paths`` (``{name: path}``, ``None`` for a take given as a Motion) are the inputs' files."""
        self.reference_path = reference_path
        self.take_paths = dict(take_paths or {})
        self.reference = reference
        self.reference_name = reference_name
        self.basis = basis
        self.alignments = dict(alignments)
        self.method = method
        for name, alignment in self.alignments.items():
            alignment.names = (reference_name, name)

    def rows(self) -> list[dict[str, Any]]:
        """One JSON-ready dict per take: frames, duration ratio, cost, distance, longest run / hold / skip,
        non-diagonal share, tempo mean/min/max/std, residual energy and its shares per substructure."""
        out = []
        for name, result in self.alignments.items():
            summary = result.to_dict(arrays=False)
            stats = summary["path_statistics"]
            out.append(
                {
                    "take": name,
                    "path": self.take_paths.get(name),
                    "frames": summary["other_frames"],
                    "duration_ratio": summary["duration_ratio"],
                    "cost": summary["cost"],
                    "distance": summary["distance"],
                    "longest_run": summary["longest_run"],
                    "longest_hold": stats["longest_hold"],
                    "longest_skip": stats["longest_skip"],
                    "non_diagonal_share": summary["non_diagonal_share"],
                    **{f"tempo_{k}": v for k, v in summary["tempo"].items()},
                    "residual_energy": summary["residual_energy"],
                    "residual_shares": summary["residual_shares"],
                    "warnings": summary["warnings"],
                }
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """The report as plain JSON types: the stylewarp version, reference (name, path, ...), method
        (``method.to_dict()``, read back by :func:`stylewarp.method_from_dict`), basis summary, one row per
        take (with its input path), and per take the tempo curve and the time map (``tempo_curves[name]``,
        ``time_maps[name]``, on the reference timeline)."""
        return jsonable(
            {
                "stylewarp_version": _core.__version__,
                "reference": {
                    "name": self.reference_name,
                    "path": self.reference_path,
                    "frames": int(self.reference.quaternions.shape[0]),
                    "frame_time": float(self.reference.frame_time),
                    "joints": list(self.reference.joint_names),
                },
                "method": self.method.to_dict(),
                "n_components": int(self.basis.n_components_),
                "explained_variance": self._explained_variance(),
                "takes": self.rows(),
                "tempo_curves": {name: a.tempo.tolist() for name, a in self.alignments.items()},
                "time_maps": {name: a.time_map.tolist() for name, a in self.alignments.items()},
            }
        )

    def to_csv(self) -> str:
        """The per-take rows (:meth:`rows`) as CSV text: the residual shares as ``share_<body part>``
        columns, the warnings joined by `` | ``."""
        buffer = io.StringIO()
        writer = None
        for row in self.rows():
            flat = {k: v for k, v in row.items() if k not in ("residual_shares", "warnings")}
            flat.update({f"share_{g}": row["residual_shares"][g] for g in SUBSTRUCTURES})
            flat["warnings"] = " | ".join(row["warnings"])
            if writer is None:
                writer = csv.DictWriter(buffer, fieldnames=list(flat), lineterminator="\n")
                writer.writeheader()
            writer.writerow({k: "" if v is None else v for k, v in flat.items()})
        return buffer.getvalue()

    def _explained_variance(self) -> float:
        return float(self.basis.explained_variance_ratio_[: self.basis.n_components_].sum())

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` serialised to a JSON string."""
        return json.dumps(self.to_dict(), indent=indent)

    def to_markdown(
        self,
        tempo_figure: str | os.PathLike[str] | None = None,
        take_figures: Mapping[str, Sequence[tuple[str, str | os.PathLike[str]]]] | None = None,
    ) -> str:
        """A Markdown report: a timing table (one row per take) and a table of residual-energy shares; take
        names are escaped (:func:`stylewarp._table.markdown_text`), so that any name keeps the tables whole.

        Args:
            tempo_figure: the tempo curves' image (:meth:`plot`), relative to the report's folder: embedded
                under the timing table.
            take_figures: ``{take name: [(caption, image path relative to the report), ...]}``: embedded at
                the end, a section per take (``stylewarp compare`` passes its Fig. 3 and Fig. 4 files).
        """
        rows = self.rows()
        ref_frames = int(self.reference.quaternions.shape[0])
        unknown = sorted(set(take_figures or {}) - set(self.alignments))
        if unknown:
            raise _core.InvalidInputError(f"take_figures names takes that are not in the comparison: {unknown}")
        lines = [
            f"# Style comparison against {markdown_text(self.reference_name)}",
            "",
            f"Reference: {ref_frames} frames at {1.0 / float(self.reference.frame_time):.4g} fps. Method: "
            f"`{describe_method(self.method)}`; basis of {self.basis.n_components_} "
            f"eigenpostures (explained variance {self._explained_variance():.1%}).",
            "",
            "## Timing",
            "",
            "Duration ratio = take / reference. Tempo = seconds of the take per reference second along the "
            "alignment (smoothed); > 1 where the take is slower. Longest run = most consecutive holds or "
            "skips.",
            "",
            "| " + " | ".join(title for title, _ in ROW_COLUMNS) + " |",
            "|" + "|".join("---" if key == "take" else "---:" for _, key in ROW_COLUMNS) + "|",
        ]
        for row in rows:
            lines.append("| " + " | ".join(format_cell(key, row[key]) for _, key in ROW_COLUMNS) + " |")
        if tempo_figure is not None:
            lines += ["", f"![Tempo curves of every take]({_markdown_link(tempo_figure)})"]
        lines += [
            "",
            "## Which body parts carry the style",
            "",
            "Residual energy after alignment (mean squared weighted-feature difference per frame between the "
            "warped take and the reference) and each substructure's share of it.",
            "",
            "| take | residual energy | " + " | ".join(SUBSTRUCTURES) + " |",
            "|---|---:|" + "---:|" * len(SUBSTRUCTURES),
        ]
        for row in rows:
            shares = " | ".join(f"{row['residual_shares'][g]:.1%}" for g in SUBSTRUCTURES)
            lines.append(f"| {markdown_text(row['take'])} | {row['residual_energy']:.4g} | {shares} |")
        notes = [(row["take"], line) for row in rows for line in row["warnings"]]
        if notes:
            lines += ["", "## Notes", "", "What may make an alignment doubtful (the lines of its warnings):", ""]
            lines += [f"- **{markdown_text(take)}**: {markdown_text(line)}" for take, line in notes]
        if take_figures:
            lines += ["", "## Figures per take"]
            for name in self.alignments:
                figures = take_figures.get(name, ())
                if figures:
                    lines += ["", f"### {markdown_text(name)}"]
                    for caption, target in figures:
                        lines += ["", f"![{markdown_text(caption)}]({_markdown_link(target)})"]
        return "\n".join(lines) + "\n"

    def to_html(self, path: str | os.PathLike[str] | None = None) -> str:
        """A self-contained HTML page with one animated row per take (reference, take, take warped, tempo and
        path) and the timing table beside them (:func:`stylewarp.viewer.comparison_html`); written atomically
        to ``path`` if given. Returns the page."""
        page = comparison_html(self)
        if path is not None:
            write_html(path, page)
        return page

    def plot(self, path: str | os.PathLike[str] | None = None) -> Any:
        """Tempo curves of every take on the reference timeline (:func:`stylewarp.plots.plot_tempo`)."""
        return plot_tempo(self, path=path)

    def __repr__(self) -> str:
        """A one-line summary."""
        return f"StyleComparison({self.reference_name!r}, {len(self.alignments)} takes, method={self.method.name!r})"
