"""The repetition-aware method ``stylewarp.Repetitions``: JumpDTW over the other take's cycles.

When two takes repeat a rhythmic pattern a different number of times (a walk of four strides against one of
six, a wave of three strokes against five), classic DTW squeezes or stretches whole cycles and a run-limited
path cannot absorb them at all. Here:

0. **Free rests** (as the default's): only the span between each take's first and last frame whose mean
   joint speed reaches ``rest_share`` of its 95th percentile is aligned; the idle lead-in and lead-out play at
   tempo 1 (``rest_share=0``: whole takes).
1. **Cycles** of the other take: :func:`stylewarp.cycles` (boundaries at similar poses; those inside its
   aligned span).
2. **Features**: the velocity features of both takes (:func:`stylewarp._velocity.velocity_features`,
   joint positions relative to the hips, ``velocity_sigma`` frames), as the default method's first step.
3. **One exact programme** (the Rust ``StepRule::Jump``): the reference's frames advance monotonically;
   inside a cycle of the other take the usual steps apply (non-diagonal ones weighted by ``slope_weight``),
   and from the end of any cycle the path may jump to the start of any cycle, at the cost
   ``jump_penalty``: forward it skips whole cycles of the other take, backward it repeats them. Without
   cycles it is the same programme without jumps.
4. **Time map**: the path cut at its jumps into monotone pieces; each piece's map
   (:func:`stylewarp.warp.time_map_from_path`) smoothed by ``map_sigma`` reference frames on its own
   (:func:`stylewarp._smoothing.smooth_time_map`), so the map jumps exactly where the path does.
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
from stylewarp.cycles import Cycles, cycles, cycles_of_series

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
        from stylewarp._quaternion import lerp_at, slerp, slerp_at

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
    d = np.diff(path, axis=0)
    ordinary = ((d[:, 0] == 1) & ((d[:, 1] == 0) | (d[:, 1] == 1))) | ((d[:, 0] == 0) & (d[:, 1] == 1))
    k = np.flatnonzero(~ordinary)
    return np.stack((path[k + 1, 0], path[k, 1], path[k + 1, 1]), axis=1).astype(np.int64).reshape(-1, 3)


def _segments(path: np.ndarray) -> list[np.ndarray]:
    """The path cut before every jump."""
    d = np.diff(path, axis=0)
    ordinary = ((d[:, 0] == 1) & ((d[:, 1] == 0) | (d[:, 1] == 1))) | ((d[:, 0] == 0) & (d[:, 1] == 1))
    cuts = np.flatnonzero(~ordinary) + 1
    return np.split(path, cuts)


def segment_time_map(path: np.ndarray, n: int, m: int, sigma: float) -> np.ndarray:
    """The time map of a path with jumps: each monotone piece's map (rows of the piece → fractional frames
    of its columns), smoothed by ``sigma`` reference frames on its own; ``(n,)`` in ``[0, m - 1]``."""
    from stylewarp._smoothing import smooth_time_map

    tau = np.empty(n, dtype=np.float64)
    for seg in _segments(np.asarray(path, dtype=np.int64)):
        base = seg[0]
        local = np.ascontiguousarray(seg - base)
        ns, ms = int(local[-1, 0]) + 1, int(local[-1, 1]) + 1
        piece = _core.time_map(local, ns, ms) + float(base[1])
        lo, hi = float(base[1]), float(seg[-1, 1])
        tau[base[0] : base[0] + ns] = np.clip(smooth_time_map(piece, sigma), lo, hi)
    return np.clip(tau, 0.0, m - 1.0)


def _jump_path(method: Any, fx: np.ndarray, fy: np.ndarray, found: Cycles, memory_limit: Any) -> Any:
    """The engine's alignment of the features: the jump programme over ``found``'s boundaries, or the same
    rule without jumps when there are fewer than two cycles (one cycle's only jump would repeat it whole)."""
    if len(found) < 2:
        return _plain(method, fx, fy, memory_limit)
    return _core.jump_dtw(
        np.ascontiguousarray(fx),
        np.ascontiguousarray(fy),
        np.ascontiguousarray(found.boundaries, dtype=np.int64),
        float(method.jump_penalty),
        float(method.slope_weight),
        memory_limit,
    )


def _plain(method: Any, fx: np.ndarray, fy: np.ndarray, memory_limit: Any) -> Any:
    """DTW with ``method``'s slope weight and no jumps."""
    import stylewarp

    k = float(method.slope_weight)
    if k == 1.0:
        return stylewarp.dtw(fx, fy, memory_limit=memory_limit)
    return stylewarp.dtw(fx, fy, slope_weight=k, memory_limit=memory_limit)


def _in_span(found: Cycles, span: tuple[int, int]) -> Cycles:
    """``found``'s boundaries that lie in the other take's aligned span ``(first, last)``, shifted to it
    (``found`` False when fewer than two whole cycles remain)."""
    if not found.found:
        return found
    b = found.boundaries
    keep = b[(b >= span[0]) & (b <= span[1] + 1)] - span[0]
    if len(keep) < 3:
        return Cycles.not_found(
            f"fewer than two of the take's {len(found)} cycles lie in its aligned span", found.frame_time,
            found.period, found.strength,
        )
    return Cycles(keep.astype(np.int64), found.period, found.strength, found.frame_time)


def _corner_path(start: tuple[int, int], stop: tuple[int, int]) -> np.ndarray:
    """The cells of a monotone path from ``start`` to ``stop`` (both included) as close to the straight line
    as the steps allow."""
    (i0, j0), (i1, j1) = start, stop
    di, dj = i1 - i0, j1 - j0
    steps = max(di, dj)
    if steps == 0:
        return np.array([start], dtype=np.int64)
    t = np.arange(steps + 1) / steps
    return np.stack((i0 + np.round(t * di), j0 + np.round(t * dj)), axis=1).astype(np.int64)


def _full_path(core: np.ndarray, n: int, m: int) -> np.ndarray:
    """``core`` (a path between two inner cells) extended by straight rests to ``(0, 0)`` and ``(n-1, m-1)``."""
    head = _corner_path((0, 0), (int(core[0, 0]), int(core[0, 1])))
    tail = _corner_path((int(core[-1, 0]), int(core[-1, 1])), (n - 1, m - 1))
    return np.concatenate((head[:-1], core, tail[1:]))


def _result(
    method: Any,
    fx: np.ndarray,
    fy: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    found: Cycles,
    memory_limit: Any = None,
    spans: tuple[tuple[int, int], tuple[int, int]] | None = None,
) -> RepetitionAlignment:
    """The alignment of the features of the spans ``(reference span, other span)`` (default: the whole takes),
    the rests outside them at tempo 1 (skipped or held where they differ in length), as the default's."""
    n, m = len(fx), len(fy)
    (r0, r1), (o0, o1) = spans if spans is not None else ((0, n - 1), (0, m - 1))
    inner = _in_span(found, (o0, o1))
    a = _jump_path(method, fx[r0 : r1 + 1], fy[o0 : o1 + 1], inner, memory_limit)
    core = np.asarray(a.path, dtype=np.int64)
    tau = np.empty(n)
    mid = segment_time_map(core, r1 - r0 + 1, o1 - o0 + 1, float(method.map_sigma)) + o0
    tau[r0 : r1 + 1] = mid
    tau[:r0] = mid[0] - np.arange(r0, 0, -1)
    tau[r1 + 1 :] = mid[-1] + np.arange(1, n - r1)
    tau = np.clip(tau, 0.0, m - 1.0)
    path = _full_path(core + np.array([r0, o0]), n, m)
    distance = float(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum())
    return RepetitionAlignment(path, float(a.cost), distance, tau, found, float(method.splice_blend))


def _spans(method: Any, speed_x: np.ndarray, speed_y: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """The active spans of the two takes (``None``: whole takes, ``rest_share`` 0)."""
    from stylewarp.features import active_span

    share = float(method.rest_share)
    if share == 0:
        return None
    return active_span(speed_x, share), active_span(speed_y, share)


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
    ``stylewarp.Repetitions``) on two takes (steps 0 to 2 of the module docs)."""
    from stylewarp.features import joint_speed, motion_kinematics, position_velocity_features

    sigma = float(method.velocity_sigma)
    kx, ky = motion_kinematics(reference), motion_kinematics(other)
    fx = position_velocity_features(reference, sigma, kinematics=kx)
    fy = position_velocity_features(other, sigma, kinematics=ky)
    spans = _spans(method, joint_speed(reference, sigma, kinematics=kx), joint_speed(other, sigma, kinematics=ky))
    # A cycle has at least 2 frames whatever the method's min_period (as for plain series below).
    lo, hi = max(float(method.min_period), 2.0 * float(other.frame_time)), float(method.max_period)
    if hi > lo:
        found = cycles(other, min_period=lo, max_period=hi, cycle_threshold=float(method.cycle_threshold))
    else:
        found = Cycles.not_found(f"max_period ({hi:g} s) is not above two frames", float(other.frame_time))
    return RepetitionInputs(fx, fy, spans, found, input_key(method))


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
    return _result(
        method, inputs.reference_features, inputs.other_features, x, y, inputs.cycles, spans=inputs.spans
    )


#: Frames per second a plain series is taken at by :func:`align_series` (the method's periods are seconds):
#: the rate of the public motion-capture takes.
SERIES_FPS = 30.0


def align_series(method: Any, x: Any, y: Any, memory_limit: int | None = None) -> Any:
    """``method`` (a ``stylewarp.Repetitions``) on two series, one frame per row: the cycles of ``y`` from the
    series itself (:func:`stylewarp.cycles.cycles_of_series`; the method's periods in seconds at
    :data:`SERIES_FPS` frames per second), the velocities of the series, the jump programme."""
    from stylewarp._arguments import as_series_pair
    from stylewarp.features import gaussian_velocity

    xs, ys = as_series_pair(x, y, "repetitions")
    sigma = float(method.velocity_sigma)
    fx, fy = gaussian_velocity(xs, sigma), gaussian_velocity(ys, sigma)
    lo, hi = max(2.0, float(method.min_period) * SERIES_FPS), float(method.max_period) * SERIES_FPS
    if hi > lo:
        found = cycles_of_series(ys, lo, hi, cycle_threshold=float(method.cycle_threshold))
    else:
        found = Cycles.not_found(f"max_period ({hi:g} frames at {SERIES_FPS:g} fps) is not above two frames")
    speed = [np.linalg.norm(gaussian_velocity(s, sigma, normalize=False), axis=1) for s in (xs, ys)]
    return _result(method, fx, fy, xs, ys, found, memory_limit, _spans(method, speed[0], speed[1]))
