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

The period range and the threshold default to those of ``stylewarp.Repetitions()`` (the Rust
``RepetitionParams``), so that :func:`cycles` finds what the repetition-aware method uses.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d, uniform_filter1d

from stylewarp._core import InvalidInputError, Repetitions

__all__ = ["Cycles", "cycles", "cycles_of_series"]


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
    n_components: int = 8,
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
    from stylewarp.basis import EigenpostureBasis
    from stylewarp.pipeline import load_motion

    defaults = _defaults()
    cycle_threshold = _threshold(cycle_threshold, threshold, defaults.cycle_threshold)
    min_period = defaults.min_period if min_period is None else min_period
    max_period = defaults.max_period if max_period is None else max_period
    _numbers(min_period=min_period, max_period=max_period, cycle_threshold=cycle_threshold, min_cycles=min_cycles)
    motion = load_motion(motion, "motion")
    dt = float(motion.frame_time)
    if basis is None:
        if len(motion) <= n_components:
            return Cycles.not_found(f"{len(motion)} frames, not more than n_components ({n_components})", dt)
        try:
            basis = EigenpostureBasis.fit(motion, n_components=n_components, weights="uniform", whiten=False)
        except InvalidInputError:
            # Fewer distinct postures than n_components (a held pose, a few poses): the basis the take
            # holds, every eigenposture of it; a take that does not move at all has no cycles.
            try:
                basis = EigenpostureBasis.fit(motion, variance=1.0, weights="uniform", whiten=False)
            except InvalidInputError:
                return Cycles.not_found("the take does not move", dt)
    coords = basis.transform(motion)
    return cycles_of_series(
        coords, min_period / dt, max_period / dt, cycle_threshold=cycle_threshold, min_cycles=min_cycles,
        frame_time=dt,
    )


def _numbers(**given: Any) -> None:
    """Refuses arguments that are not real numbers (bools, strings, None) with an error naming them."""
    for name, value in given.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidInputError(f"{name} must be a number, got {value!r}")


def _check(min_period: float, max_period: float, cycle_threshold: float, min_cycles: int) -> None:
    _numbers(min_period=min_period, max_period=max_period, cycle_threshold=cycle_threshold, min_cycles=min_cycles)
    if not (np.isfinite(min_period) and min_period >= 2):
        raise InvalidInputError(f"min_period must be at least 2 frames, got {min_period}")
    if not (np.isfinite(max_period) and max_period > min_period):
        raise InvalidInputError(f"max_period ({max_period} frames) must be above min_period ({min_period})")
    if not 0 < cycle_threshold < 1:
        raise InvalidInputError(f"cycle_threshold must be in (0, 1), got {cycle_threshold}")
    if int(min_cycles) != min_cycles or min_cycles < 2:
        raise InvalidInputError(f"min_cycles must be an integer ≥ 2, got {min_cycles}")


def _high_pass(c: np.ndarray, lag: int) -> np.ndarray:
    """``c`` minus its Gaussian smoothing of ``lag / 2`` frames, the series point-reflected at its ends (so a
    linear drift is removed up to the ends and leaves no edge artefact)."""
    pad = min(len(c) - 1, int(1.5 * lag) + 1)
    if pad < 1:
        return c - c.mean(axis=0)
    head = 2 * c[0] - c[pad:0:-1]
    tail = 2 * c[-1] - c[-2 : -pad - 2 : -1]
    padded = np.concatenate((head, c, tail))
    return c - gaussian_filter1d(padded, lag / 2, axis=0, mode="nearest")[pad : pad + len(c)]


def _autocorrelation(c: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """The normalised autocorrelation at every lag of ``c`` (n, d) high-passed at that lag's scale."""
    out = np.empty(len(lags))
    for k, lag in enumerate(lags):
        h = _high_pass(c, int(lag))
        a, b = h[: len(h) - lag], h[lag:]
        denom = np.sqrt(np.sum(a * a) * np.sum(b * b))
        out[k] = np.sum(a * b) / denom if denom > 0 else 0.0
    return out


def _period(rho: np.ndarray, lags: np.ndarray) -> int | None:
    """The index into ``lags`` of the period: the smallest local maximum within 10 % of the highest."""
    inner = (rho[1:-1] >= rho[:-2]) & (rho[1:-1] >= rho[2:])
    peaks = np.flatnonzero(inner) + 1
    if peaks.size == 0:
        return None
    best = rho[peaks].max()
    if best <= 0:
        return None
    return int(peaks[np.flatnonzero(rho[peaks] >= 0.9 * best)[0]])


def _stretch(h: np.ndarray, period: int) -> tuple[int, int] | None:
    """The longest run of frames whose high-passed pose recurs one period later, grown by the period.

    Frame ``t`` recurs when, averaged over a period, ``|h_t − h_{t+P}|²`` is below 0.7 of
    ``|h_t|² + |h_{t+P}|²`` (0 for a periodic stretch, 1 for uncorrelated poses) and the motion there is not idle
    (``|h|²`` at least a fifth of its mean over the take).
    """
    n = len(h)
    if n <= period:
        return None
    energy = np.sum(h * h, axis=1)
    mean = float(np.mean(energy))
    if mean == 0:
        return None
    num = uniform_filter1d(np.sum((h[period:] - h[:-period]) ** 2, axis=1), period, mode="nearest")
    den = uniform_filter1d(energy[period:] + energy[:-period], period, mode="nearest")
    good = (num < 0.7 * den) & (den > 0.4 * mean)
    good = np.concatenate(([False], good, [False]))
    edges = np.flatnonzero(np.diff(good.astype(np.int8)))
    if edges.size == 0:
        return None
    runs = edges.reshape(-1, 2)
    first, stop = runs[np.argmax(runs[:, 1] - runs[:, 0])]
    return int(first), int(min(stop - 1 + period, n - 1))


def _chain(c: np.ndarray, anchor: int, period: int, last: int) -> tuple[list[int], float]:
    """Boundaries from ``anchor``: each next one the frame within a quarter period of ``previous + period``
    (which must not lie after ``last + 1``) whose pose is closest to the anchor's; and their mean distance.
    A last boundary that matches clearly worse than the others (its search window cut by the end of the
    stretch) is dropped."""
    reach = max(1, period // 4)
    end = min(last + 1, len(c) - 1)
    bounds, dists = [anchor], []
    while bounds[-1] + period <= end:
        b = bounds[-1]
        cand = np.arange(b + period - reach, min(b + period + reach, end) + 1)
        d = np.linalg.norm(c[cand] - c[anchor], axis=1)
        k = int(np.argmin(d))
        bounds.append(int(cand[k]))
        dists.append(float(d[k]))
    if len(dists) >= 3 and dists[-1] > 3 * np.median(dists[:-1]) + 1e-9 * np.abs(c).max():
        bounds.pop()
        dists.pop()
    return bounds, (float(np.mean(dists)) if dists else np.inf)


def _settle(c: np.ndarray, bounds: list[int], period: int) -> list[int]:
    """Each boundary moved, within a quarter period, to the frame closest to the boundaries' median pose
    (twice): an anchor distorted at the take's edge no longer sets the phase of every boundary."""
    reach = max(1, period // 4)
    out = list(bounds)
    for _ in range(2):
        template = np.median(c[out], axis=0)
        for k, b in enumerate(out):
            lo = max(b - reach, out[k - 1] + 1 if k else 0)
            hi = min(b + reach, (out[k + 1] - 1) if k + 1 < len(out) else len(c) - 1)
            cand = np.arange(lo, hi + 1)
            out[k] = int(cand[np.argmin(np.linalg.norm(c[cand] - template, axis=1))])
    # an end boundary clearly unlike the others (cut by the edge of the take) ends no cycle
    d = np.linalg.norm(c[out] - np.median(c[out], axis=0), axis=1)
    tol = 3 * np.median(d) + 0.1 * float(np.sqrt(np.mean(np.sum(c * c, axis=1))))
    while len(out) > 3 and d[-1] > tol:
        out, d = out[:-1], d[:-1]
    while len(out) > 3 and d[0] > tol:
        out, d = out[1:], d[1:]
    return out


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
    _check(min_period, max_period, cycle_threshold, min_cycles)
    c = np.asarray(coords, dtype=np.float64)
    if c.ndim == 1:
        c = c[:, None]
    if c.ndim != 2 or c.shape[0] == 0:
        raise InvalidInputError(f"coords must be a non-empty (n, d) series, got shape {np.shape(coords)}")
    if not np.all(np.isfinite(c)):
        raise InvalidInputError("coords contain a non-finite value (NaN or inf)")
    n, dt = len(c), float(frame_time)
    lo, hi = int(np.ceil(min_period)), int(min(np.floor(max_period), n // min_cycles))
    if hi - lo < 2:
        return Cycles.not_found(
            f"{n} frames are too few for {min_cycles} cycles of at least {min_period:g} frames", dt
        )
    lags = np.arange(lo - 1, hi + 2)
    lags = lags[(lags >= 1) & (lags < n)]
    rho = _autocorrelation(c, lags)
    k = _period(rho, lags)
    if k is None or not lo <= lags[k] <= hi:
        return Cycles.not_found(f"the autocorrelation has no peak between {lo} and {hi} frames", dt)
    period, strength = int(lags[k]), float(rho[k])
    if strength < cycle_threshold:
        return Cycles.not_found(
            f"the autocorrelation at the period ({strength:.2f}) is below cycle_threshold ({cycle_threshold:g})",
            dt, period, strength,
        )
    h = _high_pass(c, period)
    stretch = _stretch(h, period)
    if stretch is None:
        return Cycles.not_found("no stretch of the take recurs one period later", dt, period, strength)
    first, last = stretch
    best: tuple[float, list[int]] = (np.inf, [])
    for anchor in range(first, min(first + period, last + 1)):
        bounds, score = _chain(h, anchor, period, last)
        if len(bounds) - 1 > len(best[1]) - 1 or (len(bounds) == len(best[1]) and score < best[0]):
            best = (score, bounds)
    bounds = _settle(h, best[1], period)
    if len(bounds) - 1 < min_cycles:
        return Cycles.not_found(
            f"{len(bounds) - 1} cycle(s) of {period} frames, fewer than min_cycles ({min_cycles})",
            dt, period, strength,
        )
    return Cycles(np.asarray(bounds, dtype=np.int64), float(period), strength, dt)
