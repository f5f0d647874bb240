"""Cycle detection: where a take repeats a rhythmic pattern (steps of a walk, strokes of a wave).

:func:`cycles` finds the period of a take from the autocorrelation of its eigenposture coordinates and cuts
the rhythmic stretch into cycles whose boundaries are similar poses:

1. **Coordinates.** An :class:`stylewarp.EigenpostureBasis` fitted on the take itself (``n_components``
   eigenpostures, plain PCA scores, uniform joint weights: a wave lives in the hand and forearm, which carry
   almost no body mass and vanish from a body-mass-weighted basis).
2. **Period.** For every lag ``L`` in ``min_period .. max_period``, the coordinates high-passed at that
   scale, ``h = c − G_{L/2} * c`` (point-reflected at the ends; a Gaussian of ``L / 2`` frames removes the
   slow drifts — raising the arm before a wave, a turn — but keeps a period of ``L``), and their normalised
   autocorrelation ``ρ(L) = Σ_t h_t·h_{t+L} / sqrt(Σ_t |h_t|² Σ_t |h_{t+L}|²)``. The period is the smallest
   lag at a local maximum of ``ρ`` within 10 % of the highest one (so that a multiple of the period is not
   taken for it). Below ``cycle_threshold`` the take is not rhythmic.
3. **Rhythmic stretch.** Frames ``t`` whose pose recurs one period later (over a period around ``t``,
   ``|h_t − h_{t+P}|²`` below 0.7 of ``|h_t|² + |h_{t+P}|²``) and that are not idle: the longest such run,
   grown by the period it compares with.
4. **Boundaries.** A chain of similar poses: from an anchor frame ``a`` in the first period of the stretch,
   each next boundary is the frame within a quarter period of ``previous + P`` whose pose (the high-passed
   coordinates, free of drift) is closest to the anchor's. The anchor whose chain matches best is kept, so
   the boundaries sit where the cycles' poses agree: a repetition-aware alignment may splice the take there.
   Finally every boundary moves (within a quarter period) to the frame closest to the boundaries' median
   pose, and a first or last boundary clearly unlike the others (three times their median distance) is
   dropped.

At least ``min_cycles`` (default 2) cycles are needed; otherwise the take is not rhythmic: the result is then a
:class:`Cycles` whose ``found`` is False, with no boundaries and a ``reason`` that says which step failed.

Steps 2 to 4 run in the Rust crate (``stylewarp::cycles::find_cycles``); this module fits the basis of step 1
and wraps the result. The period range and the threshold default to those of ``stylewarp.Repetitions()`` (the
Rust ``RepetitionParams``), so that :func:`cycles` finds what the repetition-aware method uses.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError, Repetitions
from stylewarp._takes import load_motion
from stylewarp.basis import EigenpostureBasis

__all__ = ["Cycles", "cycles", "cycles_of_series", "method_cycles"]


@dataclass(frozen=True)
class Cycles:
    """The cycles of a take (see :func:`cycles`), or the finding that it has none (``found`` False).

    Attributes:
        boundaries: ``(K + 1,)`` int64 frames, strictly increasing: cycle ``k`` is the frames
            ``boundaries[k] .. boundaries[k + 1] - 1``; empty when no cycle was found.
        period: the period in frames from the autocorrelation (when no cycle was found: the best candidate
            period, or NaN when the autocorrelation had no peak in the period range).
        strength: the autocorrelation at the period, in ``(0, 1]`` (1: a perfectly periodic stretch; NaN
            without a candidate period).
        frame_time: seconds per frame of the take (1.0 for a plain series).
        reason: why no cycle was found (empty when ``found``).

    ``len(cycles)`` is the number of cycles ``K`` (0 when none was found), so a :class:`Cycles` is truthy exactly
    when ``found``.
    """

    boundaries: np.ndarray
    period: float
    strength: float
    frame_time: float = 1.0
    reason: str = ""

    def __post_init__(self) -> None:
        b = np.asarray(self.boundaries, dtype=np.int64).reshape(-1)
        if b.size == 1:
            raise InvalidInputError("boundaries must hold at least two frames (one cycle), or none")
        if b.size and np.any(np.diff(b) <= 0):
            raise InvalidInputError("boundaries must be strictly increasing")
        if b.size and self.reason:
            raise InvalidInputError("cycles that were found have no reason (reason is for no cycles found)")
        if not b.size and not self.reason:
            raise InvalidInputError("no cycles found needs a reason")
        b.setflags(write=False)
        object.__setattr__(self, "boundaries", b)

    @classmethod
    def not_found(
        cls, reason: str, frame_time: float = 1.0, period: float = float("nan"), strength: float = float("nan")
    ) -> Cycles:
        """The finding that a take has no cycles, and why (``found`` False)."""
        return cls(np.zeros(0, dtype=np.int64), float(period), float(strength), float(frame_time), reason)

    @property
    def found(self) -> bool:
        """Whether the take has cycles (at least ``min_cycles`` of them)."""
        return self.boundaries.size > 0

    def __len__(self) -> int:
        """The number of cycles ``K`` (0 when none was found)."""
        return max(0, len(self.boundaries) - 1)

    @property
    def starts(self) -> np.ndarray:
        """``(K,)`` first frame of every cycle."""
        return self.boundaries[:-1].copy()

    @property
    def ends(self) -> np.ndarray:
        """``(K,)`` last frame of every cycle."""
        return self.boundaries[1:] - 1

    @property
    def period_seconds(self) -> float:
        """The period in seconds."""
        return self.period * self.frame_time

    def cycle_of(self, frame: Any) -> np.ndarray:
        """The cycle index of each frame (``-1`` outside the cycles, everywhere when none was found), same
        shape as ``frame``."""
        f = np.asarray(frame)
        if not self.found:
            return np.full(f.shape, -1, dtype=np.int64)
        k = np.searchsorted(self.boundaries, f, side="right") - 1
        return np.where((f >= self.boundaries[0]) & (f < self.boundaries[-1]), k, -1)

    def __repr__(self) -> str:
        if not self.found:
            return f"Cycles(found=False, reason={self.reason!r})"
        return (
            f"Cycles({len(self)} cycles of about {self.period:.1f} frames, frames {int(self.boundaries[0])}.."
            f"{int(self.boundaries[-1]) - 1}, strength={self.strength:.2f})"
        )


#: Eigenpostures of the basis fitted on a take to find its cycles in (:func:`cycles`' default).
_N_COMPONENTS = 8


def _defaults() -> Repetitions:
    """The repetition-aware method's defaults (the Rust ``RepetitionParams``): the period range and threshold."""
    return Repetitions()


def _threshold(cycle_threshold: float | None, threshold: float | None, default: float) -> float:
    """``cycle_threshold``, or the deprecated ``threshold`` keyword (with a DeprecationWarning), or ``default``."""
    if threshold is not None:
        if cycle_threshold is not None:
            raise InvalidInputError("give cycle_threshold only (threshold is its deprecated name)")
        warnings.warn(
            "the threshold keyword of cycles is now cycle_threshold (as on stylewarp.Repetitions); threshold "
            "goes in the next release",
            DeprecationWarning,
            stacklevel=3,
        )
        return threshold
    return default if cycle_threshold is None else cycle_threshold


def cycles(
    motion: Any,
    n_components: int = _N_COMPONENTS,
    min_period: float | None = None,
    max_period: float | None = None,
    cycle_threshold: float | None = None,
    min_cycles: int = 2,
    basis: Any = None,
    *,
    threshold: float | None = None,
) -> Cycles:
    """The cycles of a rhythmic take (module docs); ``found`` is False when it is not rhythmic.

    Args:
        motion: a :class:`stylewarp.Motion` (or the path of a BVH file).
        n_components: eigenpostures of the basis fitted on the take.
        min_period: the shortest period searched, in seconds (``None``: ``Repetitions().min_period``).
        max_period: the longest period searched, in seconds (``None``: ``Repetitions().max_period``).
        cycle_threshold: the smallest autocorrelation at the period that counts as rhythmic, in ``(0, 1)``
            (``None``: ``Repetitions().cycle_threshold``).
        min_cycles: the fewest cycles that count as rhythmic (≥ 2).
        basis: an :class:`stylewarp.EigenpostureBasis` to project with instead of one fitted on the take.
        threshold: the deprecated name of ``cycle_threshold`` (a DeprecationWarning; removed in the next
            release).

    Returns:
        :class:`Cycles` (``boundaries``, ``period``, ``strength``); when the take is not rhythmic (also when it
        does not move or has no more frames than ``n_components``) one whose ``found`` is False, with the
        ``reason``. A take with fewer independent postures than ``n_components`` uses the ones it has.

    Raises:
        InvalidInputError: bad parameters or input.

    Example:
        >>> import stylewarp
        >>> c = stylewarp.cycles("tests/data/bandai/dataset-2_wave-right-hand_normal_001.bvh")
        >>> c.found, len(c) >= 2
        (True, True)
    """
    defaults = _defaults()
    cycle_threshold = _threshold(cycle_threshold, threshold, defaults.cycle_threshold)
    min_period = defaults.min_period if min_period is None else min_period
    max_period = defaults.max_period if max_period is None else max_period
    _numbers(min_period=min_period, max_period=max_period, cycle_threshold=cycle_threshold, min_cycles=min_cycles)
    motion = load_motion(motion, "motion")
    dt = float(motion.frame_time)
    coords = _coordinates(motion, n_components, basis)
    if isinstance(coords, str):
        return Cycles.not_found(coords, dt)
    return cycles_of_series(
        coords, min_period / dt, max_period / dt, cycle_threshold=cycle_threshold, min_cycles=min_cycles,
        frame_time=dt,
    )


def _coordinates(motion: Any, n_components: int, basis: Any = None) -> np.ndarray | str:
    """The coordinates the cycles of ``motion`` are found in (those of ``basis``, or of a plain-PCA basis of
    ``n_components`` eigenpostures fitted on the take), or why there are none."""
    if basis is None:
        if len(motion) <= n_components:
            return f"{len(motion)} frames, not more than n_components ({n_components})"
        try:
            basis = EigenpostureBasis.fit(motion, n_components=n_components, weights="uniform", whiten=False)
        except InvalidInputError:
            # Fewer distinct postures than n_components (a held pose, a few poses): the basis the take
            # holds, every eigenposture of it; a take that does not move at all has no cycles.
            try:
                basis = EigenpostureBasis.fit(motion, variance=1.0, weights="uniform", whiten=False)
            except InvalidInputError:
                return "the take does not move"
    return np.ascontiguousarray(basis.transform(motion), dtype=np.float64)


def method_cycles(method: Repetitions, motion: Any) -> Cycles:
    """The cycles ``method`` (a ``stylewarp.Repetitions``) uses for ``motion``: found in the coordinates of a
    basis fitted on the take (:func:`cycles`' default), the method's period range (at least two frames) and
    ``cycle_threshold`` (the Rust ``stylewarp::repetitions::take_cycles``)."""
    dt = float(motion.frame_time)
    coords = _coordinates(motion, _N_COMPONENTS)
    if isinstance(coords, str):
        return Cycles.not_found(coords, dt)
    return _from_core(_core.repetition_cycles(method, coords, dt), dt)


def _from_core(found: tuple[Any, float, float, str], frame_time: float) -> Cycles:
    """A :class:`Cycles` from the core's ``(boundaries, period, strength, reason)``."""
    boundaries, period, strength, reason = found
    if reason:
        return Cycles.not_found(reason, frame_time, period, strength)
    return Cycles(np.asarray(boundaries, dtype=np.int64), float(period), float(strength), frame_time)


def _numbers(**given: Any) -> None:
    """Refuses arguments that are not real numbers (bools, strings, None) with an error naming them."""
    for name, value in given.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidInputError(f"{name} must be a number, got {value!r}")


def cycles_of_series(
    coords: Any,
    min_period: float,
    max_period: float,
    cycle_threshold: float | None = None,
    min_cycles: int = 2,
    frame_time: float = 1.0,
    *,
    threshold: float | None = None,
) -> Cycles:
    """:func:`cycles` on a plain series ``(n, d)`` (e.g. eigenposture coordinates), periods in frames
    (``cycle_threshold`` ``None``: ``Repetitions().cycle_threshold``; ``threshold`` its deprecated name)."""
    cycle_threshold = _threshold(cycle_threshold, threshold, _defaults().cycle_threshold)
    _numbers(min_period=min_period, max_period=max_period, cycle_threshold=cycle_threshold, min_cycles=min_cycles)
    if int(min_cycles) != min_cycles or min_cycles < 2:
        raise InvalidInputError(f"min_cycles must be an integer ≥ 2, got {min_cycles}")
    c = np.asarray(coords, dtype=np.float64)
    if c.ndim == 1:
        c = c[:, None]
    if c.ndim != 2 or c.shape[0] == 0:
        raise InvalidInputError(f"coords must be a non-empty (n, d) series, got shape {np.shape(coords)}")
    found = _core.find_cycles(
        np.ascontiguousarray(c), float(min_period), float(max_period), float(cycle_threshold), int(min_cycles)
    )
    return _from_core(found, float(frame_time))
