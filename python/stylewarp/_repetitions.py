"""The repetition-aware method ``stylewarp.Repetitions``: JumpDTW over the other take's cycles.

When two takes repeat a rhythmic pattern a different number of times (a walk of four strides against one of
six, a wave of three strokes against five), classic DTW squeezes or stretches whole cycles and a run-limited
path cannot absorb them at all. Here:

0. **Free rests** (as the default's): only the span between each take's first and last frame whose mean
   joint speed reaches ``rest_share`` of its 95th percentile is aligned; the idle lead-in and lead-out play at
   tempo 1 (``rest_share=0``: whole takes).
1. **Cycles** of the other take: :func:`stylewarp.cycles` (boundaries at similar poses; those inside its
   aligned span).
2. **Features**: the velocity features of both takes (joint positions relative to the hips,
   ``velocity_sigma`` frames), as the default method's first step.
3. **One exact programme** (the Rust ``StepRule::Jump``): the reference's frames advance monotonically;
   inside a cycle of the other take the usual steps apply (non-diagonal ones weighted by ``slope_weight``),
   and from the end of any cycle the path may jump to the start of any cycle, at the cost
   ``jump_penalty``: forward it skips whole cycles of the other take, backward it repeats them. Without
   cycles it is the same programme without jumps.
4. **Time map**: the path cut at its jumps into monotone pieces; each piece's map
   (:func:`stylewarp.warp.time_map_from_path`) smoothed by ``map_sigma`` reference frames on its own
   (:func:`stylewarp._smoothing.smooth_time_map`), so the map jumps exactly where the path does.

Steps 0 and 2 to 4 run in the Rust crate (``stylewarp::repetitions``: ``_core.repetition_features``,
``_core.repetition_map``, ``_core.repetition_series``), and so does the cycle finder of step 1
(:func:`stylewarp.cycles.method_cycles` fits the take's basis and calls it); this module holds the result
object, its reports and the splice of the warped take (step 5).
5. **Warped take** (:meth:`RepetitionAlignment.warp_motion`): the other take sampled at the map; after each
   jump the root's horizontal trajectory is shifted so that it continues where it was (a repeated stride
   walks on instead of stepping back), and the two sides are cross-faded over ``splice_blend`` frames
   on each side of the jump.

:class:`RepetitionAlignment` reports which cycles of the other take were matched, skipped or repeated
(:meth:`RepetitionAlignment.cycle_report`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._alignment import Alignment
from stylewarp._arguments import as_series_pair
from stylewarp._quaternion import lerp_at, slerp, slerp_at
from stylewarp.cycles import Cycles, _from_core, method_cycles

__all__ = ["RepetitionAlignment", "RepetitionInputs", "align_series", "repetition_alignment", "repetition_inputs"]


class RepetitionAlignment(Alignment):
    """The :class:`stylewarp.Alignment` of ``stylewarp.Repetitions``: a path that is monotone in the reference
    (column 0) and may jump in the other take (column 1) between its cycles.

    Attributes (besides :class:`stylewarp.Alignment`'s):
        cycles: the other take's :class:`stylewarp.Cycles` (``found`` False when it has none: then no jumps).
        jumps: ``(J, 3)`` int64 ``(reference frame, from frame, to frame)``: the reference frame the jump
            enters, the other take's frame before it (the end of a cycle) and after it (the start of one).
    """

    __slots__ = ("_cycles", "_jumps", "_blend")

    def __init__(
        self,
        path: np.ndarray,
        cost: float,
        distance: float,
        time_map: np.ndarray,
        found: Cycles,
        splice_blend: float = 0.0,
    ) -> None:
        super().__init__(path, cost, distance, time_map=time_map)
        self._cycles = found
        self._jumps = _jumps(self.path)
        self._blend = float(splice_blend)

    @property
    def cycles(self) -> Cycles:
        """The other take's cycles (``found`` False when it has none)."""
        return self._cycles

    @property
    def jumps(self) -> np.ndarray:
        """``(J, 3)`` ``(reference frame, from frame, to frame)`` of every jump (a copy)."""
        return self._jumps.copy()

    def segments(self) -> list[np.ndarray]:
        """The path cut at its jumps: monotone pieces, each a ``(K_s, 2)`` array of cells."""
        return _segments(self.path)

    def cycle_visits(self) -> np.ndarray:
        """``(K,)`` how many times the path traverses each cycle of the other take (0: skipped, 1: matched, 2+:
        repeated); empty without cycles."""
        if not self._cycles.found:
            return np.zeros(0, dtype=np.int64)
        return np.array([len(v) for v in self._visits()], dtype=np.int64)

    def _visits(self) -> list[list[tuple[int, int]]]:
        """Per cycle, the reference frames ``(first, last)`` of each traversal (the cells of one monotone piece
        whose column lies in the cycle, when the piece covers the whole cycle)."""
        b = self._cycles.boundaries
        out: list[list[tuple[int, int]]] = [[] for _ in range(len(b) - 1)]
        for seg in self.segments():
            j0, j1 = int(seg[0, 1]), int(seg[-1, 1])
            for k in range(len(b) - 1):
                if j0 <= b[k] and b[k + 1] - 1 <= j1:
                    rows = seg[(seg[:, 1] >= b[k]) & (seg[:, 1] < b[k + 1]), 0]
                    out[k].append((int(rows.min()), int(rows.max())))
        return out

    def cycle_report(self) -> list[dict[str, Any]]:
        """One dict per cycle of the other take: ``cycle`` (index), ``frames`` (first, last frame of the other
        take), ``status`` (``"matched"``, ``"skipped"`` or ``"repeated"``), ``visits`` and
        ``reference_frames`` (the reference frames ``(first, last)`` of each traversal)."""
        if not self._cycles.found:
            return []
        b = self._cycles.boundaries
        report = []
        for k, visits in enumerate(self._visits()):
            status = "skipped" if not visits else "matched" if len(visits) == 1 else "repeated"
            report.append(
                {
                    "cycle": k,
                    "frames": (int(b[k]), int(b[k + 1]) - 1),
                    "status": status,
                    "visits": len(visits),
                    "reference_frames": visits,
                }
            )
        return report

    def statistics(self) -> dict[str, Any]:
        """:meth:`stylewarp.Alignment.statistics` summed over the monotone pieces, plus ``jump_steps`` (the
        number of jumps, also counted in ``n_steps``)."""
        if self._statistics is None:
            total = {"n_steps": 0, "diagonal_steps": 0, "vertical_steps": 0, "horizontal_steps": 0}
            longest = {"longest_hold": 0, "longest_skip": 0, "longest_run": 0}
            for seg in self.segments():
                s = dict(_core.path_statistics(np.ascontiguousarray(seg - seg[0])))
                for key in total:
                    total[key] += int(s[key])
                for key in longest:
                    longest[key] = max(longest[key], int(s[key]))
            jumps = len(self._jumps)
            total["n_steps"] += jumps
            non_diagonal = total["vertical_steps"] + total["horizontal_steps"]
            self._statistics = {
                **total,
                **longest,
                "jump_steps": jumps,
                "non_diagonal_share": non_diagonal / total["n_steps"] if total["n_steps"] else 0.0,
            }
        return dict(self._statistics)

    def warp_motion(self, other: Any, frame_time: float | None = None, blend: float | None = None) -> Any:
        """``other`` sampled at :attr:`time_map` (:func:`stylewarp.warp_motion`), spliced at every jump.

        * The root's horizontal trajectory continues across a jump from frame ``f`` to frame ``g``: the root
          translations after it are shifted by ``p(f + 1) − p(g)`` in the ground plane (the BVH's X and Z), so
          a repeated or skipped cycle neither steps back nor leaps ahead.
        * The two sides are cross-faded over ``blend`` reference frames before and after the jump (at most
          half the way to the next jump): the piece before it, continued at its own tempo, and the piece
          after it, extended backwards, are mixed by slerp (rotations) and lerp (translations) with a weight
          ramping from 0 to 1, so the boundary poses' residual difference is spread over ``2 · blend``
          frames instead of showing in one. ``blend=None`` takes the method's ``splice_blend``; 0 cuts.
        """
        tau = self.time_map
        q_src = np.asarray(other.quaternions, dtype=np.float64)
        p_src = np.asarray(other.positions, dtype=np.float64)
        m, n = len(q_src), len(tau)
        quaternions = slerp_at(q_src, tau)
        positions = lerp_at(p_src, tau)
        movers = _translated_joints(other)
        rows = [int(r) for r in self._jumps[:, 0]]
        offsets = [np.zeros((len(movers), 3))]
        for _, frm, to in self._jumps.tolist():
            step = p_src[min(frm + 1, m - 1), movers] - p_src[to, movers]
            step[:, 1] = 0.0  # heights are not shifted
            offsets.append(offsets[-1] + step)
        bounds = [0, *rows, n]
        for k in range(len(bounds) - 1):
            positions[bounds[k] : bounds[k + 1], movers] += offsets[k]
        width = int(round(self._blend if blend is None else blend))
        for k, r in enumerate(rows):
            b = min(width, (r - bounds[k]) // 2, (bounds[k + 2] - r) // 2)
            if b < 1:
                continue
            win = np.arange(r - b, r + b)
            before = tau[r - 1] - tau[r - 2] if r >= 2 and bounds[k] <= r - 2 else 1.0
            after = tau[r + 1] - tau[r] if r + 1 < bounds[k + 2] else 1.0
            t_a = np.where(win < r, tau[win], tau[r - 1] + (win - r + 1) * before).clip(0, m - 1)
            t_b = np.where(win >= r, tau[win], tau[r] - (r - win) * after).clip(0, m - 1)
            w = ((win - (r - b) + 0.5) / (2 * b))[:, None]
            q_a, q_b = slerp_at(q_src, t_a), slerp_at(q_src, t_b)
            p_a, p_b = lerp_at(p_src, t_a), lerp_at(p_src, t_b)
            p_a[:, movers] += offsets[k]
            p_b[:, movers] += offsets[k + 1]
            quaternions[win] = slerp(q_a, q_b, w)
            positions[win] = (1 - w[:, :, None]) * p_a + w[:, :, None] * p_b
        return other.with_quaternions(
            quaternions,
            positions=positions,
            frame_time=float(other.frame_time if frame_time is None else frame_time),
        )


def _translated_joints(motion: Any) -> list[int]:
    """The joints whose translation changes over the take and whose ancestors' does not (the root trajectory:
    the root's or the hips' position channels)."""
    pos = np.asarray(motion.positions, dtype=np.float64)
    moving = np.ptp(pos, axis=0).max(axis=1) > 0
    parents = list(motion.parents)
    out = []
    for j in np.flatnonzero(moving).tolist():
        p, covered = parents[j], False
        while p != -1:
            covered = covered or bool(moving[p])
            p = parents[p]
        if not covered:
            out.append(j)
    return out


def _jumps(path: np.ndarray) -> np.ndarray:
    """``(J, 3)`` ``(row entered, from column, to column)`` of the steps that are not (1,0), (0,1), (1,1)."""
    return _core.path_jumps(np.ascontiguousarray(path, dtype=np.int64))[1]


def _segments(path: np.ndarray) -> list[np.ndarray]:
    """The path cut before every jump."""
    return np.split(path, _core.path_jumps(np.ascontiguousarray(path, dtype=np.int64))[0])


def _result(
    method: Any,
    inputs: RepetitionInputs,
    x: np.ndarray,
    y: np.ndarray,
    memory_limit: Any = None,
) -> RepetitionAlignment:
    """The alignment of the inputs' features (the Rust ``stylewarp::repetitions::align_inputs``); its
    ``distance`` is the plain distance of ``x`` and ``y`` along the path."""
    path, cost, distance, tau = _core.repetition_map(
        method,
        np.ascontiguousarray(inputs.reference_features),
        np.ascontiguousarray(inputs.other_features),
        inputs.spans,
        np.ascontiguousarray(inputs.cycles.boundaries, dtype=np.int64),
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        memory_limit,
    )
    return RepetitionAlignment(path, cost, distance, tau, inputs.cycles, float(method.splice_blend))


@dataclass(frozen=True)
class RepetitionInputs:
    """What the jump programme of one pair needs besides its own parameters (``jump_penalty``,
    ``slope_weight``, ``map_sigma``): computed once by :func:`repetition_inputs`, reusable for every choice of
    those (a parameter study aligns each pair many times).

    Attributes:
        reference_features: ``(n, d)`` velocity features of the reference.
        other_features: ``(m, d)`` velocity features of the other take.
        spans: the active spans ``((first, last) of the reference, (first, last) of the other)``, ``None`` for
            whole takes (``rest_share`` 0).
        cycles: the other take's :class:`stylewarp.Cycles` (``found`` False when it has none).
        key: the parameters the inputs depend on (``velocity_sigma``, ``rest_share``, ``min_period``,
            ``max_period``, ``cycle_threshold``).
    """

    reference_features: np.ndarray
    other_features: np.ndarray
    spans: tuple[tuple[int, int], tuple[int, int]] | None
    cycles: Cycles
    key: tuple[float, ...]


def input_key(method: Any) -> tuple[float, ...]:
    """The parameters of ``method`` (a ``stylewarp.Repetitions``) that :class:`RepetitionInputs` depend on."""
    return tuple(float(getattr(method, name)) for name in _INPUT_PARAMETERS)


_INPUT_PARAMETERS = ("velocity_sigma", "rest_share", "min_period", "max_period", "cycle_threshold")


def repetition_inputs(method: Any, reference: Any, other: Any) -> RepetitionInputs:
    """The velocity features, active spans and the other take's cycles for ``method`` (a
    ``stylewarp.Repetitions``) on two takes (steps 0 to 2 of the module docs; the Rust
    ``stylewarp::repetitions::motion_inputs``)."""
    fx, fy, spans = _core.repetition_features(method, reference, other)
    return RepetitionInputs(fx, fy, spans, method_cycles(method, other), input_key(method))


def repetition_alignment(
    method: Any,
    reference: Any,
    other: Any,
    basis: Any,
    x: np.ndarray,
    y: np.ndarray,
    inputs: RepetitionInputs | None = None,
) -> Any:
    """``method`` (a ``stylewarp.Repetitions``) on two takes whose eigenposture coordinates in ``basis`` are
    ``x`` and ``y``: a :class:`RepetitionAlignment` (its ``distance`` is the plain distance of ``x`` and
    ``y`` along the path). ``inputs``: the pair's :func:`repetition_inputs` for the same ``velocity_sigma``,
    ``rest_share`` and cycle parameters (computed here when ``None``)."""
    if inputs is None:
        inputs = repetition_inputs(method, reference, other)
    elif inputs.key != input_key(method):
        raise _core.InvalidInputError(
            f"the inputs were computed for {dict(zip(_INPUT_PARAMETERS, inputs.key))}, not for the method's "
            f"{dict(zip(_INPUT_PARAMETERS, input_key(method)))}"
        )
    return _result(method, inputs, x, y)


def align_series(method: Any, x: Any, y: Any, memory_limit: int | None = None) -> Any:
    """``method`` (a ``stylewarp.Repetitions``) on two series, one frame per row: the cycles of ``y`` from the
    series itself (the method's periods in seconds at 30 frames per second, ``stylewarp::repetitions::
    SERIES_FPS``), the velocities of the series, the jump programme (``stylewarp::repetitions::align_series``)."""
    xs, ys = as_series_pair(x, y, "repetitions")
    (path, cost, distance, tau), found = _core.repetition_series(
        method, np.ascontiguousarray(xs), np.ascontiguousarray(ys), memory_limit
    )
    return RepetitionAlignment(path, cost, distance, tau, _from_core(found, 1.0), float(method.splice_blend))
