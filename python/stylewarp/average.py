"""The fundamental motion of several takes: DTW barycenter averaging (DBA) with Karcher means on rotations.

:func:`average_motion` looks for one motion whose timing the takes share. It works on one eigenposture basis
fitted on all the takes pooled (fixed for the whole run, so that costs of successive averages compare):

1. **Start** from ``reference`` or from the *medoid* take, the one with the least total alignment cost to the
   others (every ordered pair is aligned once).
2. **Align** every take to the current average with the method (``align``'s method objects or names).
3. **Update**: for every frame ``i`` of the average and every joint, the new rotation is the Karcher mean
   (Riemannian centre of mass on SO(3), sign-blind; computed in Rust, all frames in parallel) of the rotations
   of all take frames the alignments match to ``i``; the root translation (and any other position channel) is
   their arithmetic mean. The average keeps its frame count and frame time.
4. **Accept or stop**: the takes are aligned to the candidate and its total cost (below) is compared with the
   current one. When it is not lower, the candidates half and a quarter of the way (slerp per joint) are tried
   in turn (:data:`STEP_SIZES`). The first lower one becomes the average; if none is lower, the run stops and
   returns the previous average (``stopped="converged"`` when the shortest step's cost is within ``tol`` of
   it, a fixed point, else ``"no improvement"``). It also stops once an accepted update lowers the cost by less
   than ``tol`` (relative, ``"converged"``) and after ``iterations`` updates. The accepted costs therefore
   never rise, by construction and whatever the method.

**The cost** of an average ``A`` is DBA's objective (Petitjean et al., 2011): the sum over the takes of the
squared distances of the frames their alignments match, in the basis,
``Σ_k Σ_{(i, j) ∈ path_k} ‖x_i − y_{k, j}‖²`` (``x``: the coordinates of ``A``, ``y_k``: those of take ``k``;
:func:`squared_path_cost`). Squared, because a mean minimises squared distances: with the plain sum of
distances (what DTW minimises) every motion between two takes costs the same for fixed matches, so that
criterion cannot prefer their average to either take. Neither step is exact for it — the engine's DTW
minimises the sum of unsquared distances, and the Karcher step minimises squared geodesic distances per joint
rather than distances of the projected coordinates — which is why step 4 checks the cost rather than assuming
that it falls.

**The spread** of a frame of the average is the mean geodesic distance (the angle of ``μ⁻¹·q``) of the
rotations matched to it to their mean, per joint (:attr:`AverageMotion.spread_by_joint`) and averaged over the
joints that have rotation channels (:attr:`AverageMotion.spread`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError
from stylewarp._multilevel import align_batch
from stylewarp._quaternion import slerp
from stylewarp._takes import load_motion
from stylewarp._velocity import reference_precomputation
from stylewarp.basis import EigenpostureBasis
from stylewarp.motion import POSITION_CHANNELS, ROTATION_CHANNELS
from stylewarp.pipeline import _align_pair, _name_takes, _on_reference_rate, check_same_skeleton
from stylewarp.plots import _figure, _finish
from stylewarp.results import MotionAlignment, describe_method, jsonable

__all__ = ["DEFAULT_ITERATIONS", "DEFAULT_TOL", "AverageMotion", "average_motion", "squared_path_cost"]

#: Most updates of the average (step 3 of the module docs).
DEFAULT_ITERATIONS = 10
#: The step sizes tried in turn towards each update, until one lowers the total cost (module docs, step 4).
STEP_SIZES = (1.0, 0.5, 0.25)
#: The run stops once an update lowers the total cost by less than this share of it.
DEFAULT_TOL = 1e-3


def squared_path_cost(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> float:
    """The cost of one alignment (module docs): ``Σ_{(i, j) ∈ path} ‖x_i − y_j‖²``."""
    path = np.asarray(path)
    return float(np.sum((x[path[:, 0]] - y[path[:, 1]]) ** 2))


class AverageMotion:
    """The result of :func:`average_motion`.

    Attributes:
        motion: the average :class:`stylewarp.Motion` (the start take's skeleton, frame count and frame time).
        alignments: ``{name: MotionAlignment}``, every take aligned to the average (``reference`` = the
            average, ``other`` = the take; ``.warped`` is the take on the average's timeline).
        costs: the total cost (module docs) of the start and of each accepted update, never rising.
        iterates: the averages those costs belong to (``iterates[-1] is motion``).
        steps: the step size of each accepted update (1.0 for the full update, less after backtracking).
        start: the name of the take the run started from (the medoid), or ``"reference"``.
        stopped: why the run stopped: ``"converged"`` (the cost changed by less than ``tol``, relative),
            ``"no improvement"`` (no step towards the update lowered it; the update was discarded),
            ``"iterations"`` (the limit).
        rejected_cost: the cost of the last discarded candidate (its shortest step), ``None`` if none was.
        basis: the :class:`stylewarp.EigenpostureBasis` fitted on all the takes pooled.
        method: the method object that aligned the takes.
        tol, max_iterations: the stopping rule's settings.
    """

    def __init__(
        self,
        iterates: list[Any],
        alignments: dict[str, MotionAlignment],
        spread_by_joint: np.ndarray,
        costs: list[float],
        steps: list[float],
        start: str,
        stopped: str,
        rejected_cost: float | None,
        basis: EigenpostureBasis,
        method: Any,
        tol: float,
        max_iterations: int,
    ) -> None:
        """Stores what :func:`average_motion` computed (use that function)."""
        self.iterates = iterates
        self.motion = iterates[-1]
        self.alignments = alignments
        spread_by_joint.setflags(write=False)
        self._spread_by_joint = spread_by_joint
        self.costs = costs
        self.steps = steps
        self.start = start
        self.stopped = stopped
        self.rejected_cost = rejected_cost
        self.basis = basis
        self.method = method
        self.tol = tol
        self.max_iterations = max_iterations

    @property
    def iterations(self) -> int:
        """The number of accepted updates (``len(costs) - 1``)."""
        return len(self.costs) - 1

    @property
    def cost(self) -> float:
        """The total cost of the returned average (``costs[-1]``)."""
        return self.costs[-1]

    @property
    def spread_by_joint(self) -> np.ndarray:
        """``(n_frames, n_joints)`` mean geodesic distance (radians) of the rotations matched to each frame of
        the average by its alignments (:attr:`alignments`), per joint, to their Karcher mean (the rotation the
        next update would give that frame; the average's own rotation once the iteration has converged)."""
        return self._spread_by_joint

    @cached_property
    def spread(self) -> np.ndarray:
        """``(n_frames,)`` :attr:`spread_by_joint` averaged over the joints with rotation channels, radians."""
        rotating = [j for j, c in enumerate(self.motion.channels) if set(c) & set(ROTATION_CHANNELS)]
        columns = self._spread_by_joint[:, rotating] if rotating else self._spread_by_joint
        out = columns.mean(axis=1)
        out.setflags(write=False)
        return out

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary: frames, costs, stopping reason, spread (degrees) per frame, and per take its
        cost, duration ratio and time map (frames of the take for each frame of the average)."""
        takes = {}
        for name, result in self.alignments.items():
            path = result.path
            takes[name] = {
                "frames": len(result.other),
                "cost": squared_path_cost(result.reference_coords, result.other_coords, path),
                "duration_ratio": result.duration_ratio,
                "time_map": result.time_map,
            }
        return jsonable(
            {
                "frames": len(self.motion),
                "frame_time": self.motion.frame_time,
                "method": self.method.to_dict(),
                "start": self.start,
                "iterations": self.iterations,
                "costs": self.costs,
                "steps": self.steps,
                "stopped": self.stopped,
                "rejected_cost": self.rejected_cost,
                "tol": self.tol,
                "spread_degrees": np.degrees(self.spread),
                "takes": takes,
            }
        )

    def plot(self, path: Any = None) -> Any:
        """A figure of the spread per frame (degrees, mean over joints, with the range over joints shaded) and
        of the cost per iteration; written to ``path`` when given (format from the extension). Returns the
        matplotlib Figure."""
        fig = _figure(9.0, 3.6)
        left, right = fig.subplots(1, 2, width_ratios=(3, 1))
        seconds = np.arange(len(self.motion)) * self.motion.frame_time
        by_joint = np.degrees(self._spread_by_joint)
        left.fill_between(seconds, by_joint.min(axis=1), by_joint.max(axis=1), color="tab:blue", alpha=0.2,
                          label="range over joints")
        left.plot(seconds, np.degrees(self.spread), color="tab:blue", label="mean over joints")
        left.set_xlabel("time of the average (s)")
        left.set_ylabel("spread of the matched rotations (°)")
        left.set_title(f"average of {len(self.alignments)} takes ({describe_method(self.method)})", fontsize=9)
        left.legend(fontsize=8)
        right.plot(range(len(self.costs)), self.costs, "o-", color="black")
        right.set_xlabel("iteration")
        right.set_ylabel("total cost")
        right.set_title(f"stopped: {self.stopped}", fontsize=9)
        return _finish(fig, path)

    def __repr__(self) -> str:
        change = f"{self.costs[0]:.6g} → {self.cost:.6g}" if self.iterations else f"{self.cost:.6g}"
        return (
            f"AverageMotion({len(self.motion)} frames, {len(self.alignments)} takes, start {self.start!r}, "
            f"{self.iterations} iteration(s), cost {change}, stopped: {self.stopped}, mean spread "
            f"{np.degrees(self.spread.mean()):.2f}°)"
        )


# ---------------------------------------------------------------------------------------------- the steps
def _aligner(method: Any, basis: EigenpostureBasis, threads: int | None) -> Any:
    """``align(average, x, ys, takes) -> [Alignment]``: every take aligned to the average with the method."""
    def align(average: Any, x: np.ndarray, ys: list[np.ndarray], takes: list[Any]) -> list[Any]:
        if method.name == "velocity":
            precomputed = reference_precomputation(method, average, basis)
            return [_align_pair(method, average, take, basis, x, y, **precomputed) for take, y in zip(takes, ys)]
        return align_batch([x] * len(ys), ys, method=method, threads=threads)

    return align


def _update(average: Any, takes: list[Any], paths: list[np.ndarray]) -> tuple[Any, np.ndarray]:
    """The DBA update (module docs, step 3): the new average and its spread ``(n, J)``."""
    n = len(average)
    stacked = np.concatenate([take.quaternions for take in takes])
    offsets = np.cumsum([0] + [len(take) for take in takes[:-1]])
    matches = np.concatenate(
        [np.stack([p[:, 0], p[:, 1] + off], axis=1) for p, off in zip(paths, offsets)]
    ).astype(np.int64)
    means, spread = _core.grouped_means(stacked, np.ascontiguousarray(matches), n)
    positions = np.concatenate([take.positions for take in takes])
    counts = np.bincount(matches[:, 0], minlength=n).astype(np.float64)
    sums = np.zeros((n, *positions.shape[1:]))
    np.add.at(sums, matches[:, 0], positions[matches[:, 1]])
    mean_positions = np.array(average.positions)
    for j, channels in enumerate(average.channels):
        for axis, channel in enumerate(POSITION_CHANNELS):
            if channel in channels:
                mean_positions[:, j, axis] = sums[:, j, axis] / counts
    return average.with_quaternions(means, positions=mean_positions), spread


def _towards(average: Any, target: Any, step: float) -> Any:
    """The motion a share ``step`` of the way from ``average`` to ``target`` (same frames): every joint
    rotation by slerp along the shorter arc, every translation by linear interpolation."""
    u = np.full(average.quaternions.shape[:2], step)
    q = slerp(average.quaternions, target.quaternions, u)
    positions = (1.0 - step) * average.positions + step * target.positions
    return average.with_quaternions(q, positions=positions)


def _named_takes(takes: Any) -> list[tuple[str, Any]]:
    if isinstance(takes, (Mapping, Sequence)) and not isinstance(takes, (str, bytes)) and len(takes) < 2:
        raise InvalidInputError(
            f"average_motion needs at least 2 takes to average; got {len(takes)}"
            + (" (the average of one take is that take)" if len(takes) == 1 else "")
        )
    return _name_takes(takes)


def average_motion(
    takes: Any,
    *,
    reference: Any = None,
    method: Any = "dtw",
    iterations: int = DEFAULT_ITERATIONS,
    tol: float = DEFAULT_TOL,
    n_components: int = 4,
    whiten: bool = False,
    threads: int | None = None,
) -> AverageMotion:
    """The fundamental motion of several takes of one gesture: DTW barycenter averaging with Karcher means of
    the joint rotations (module docs for the iteration, the cost and the stopping rule).

    Args:
        takes: at least 2 takes, ``{name: Motion or path}`` or a list of Motions or BVH paths (a path is named
            by its file stem), all with the same joints. A take at another frame rate than the start's is
            resampled to it first (slerp), which its alignment's ``warnings`` say.
        reference: the start of the iteration (a Motion or a path, same joints; it fixes the average's frame
            count and frame time); default: the medoid take.
        method: a method object or name as for :func:`stylewarp.align`. The default, ``"dtw"`` (exact
            ``Dtw()``), matches each frame by the optimal path in the same space the cost is measured in; on
            the public normal takes it reaches a fixed point in 2-5 full updates with the lowest costs, where
            ``Adaptive()`` and ``Velocity()`` (whose paths are not optimal for the eigenposture distances)
            needed shorter steps and stopped higher (docs/methods.md, "The fundamental motion").
        iterations: most updates (``0``: only the start and its alignments).
        tol: the run stops once an update lowers the total cost by less than this share of it (``>= 0``).
        n_components: eigenpostures of the basis fitted on the pooled takes (as for :func:`stylewarp.align`).
        whiten: whiten that basis's coordinates (as for :func:`stylewarp.align`).
        threads: worker threads of :func:`stylewarp.align_batch` (Dtw, FastDtw, Adaptive).

    Returns:
        an :class:`AverageMotion` (``.motion``, ``.alignments``, ``.spread``, ``.costs``, ``.plot()``).

    Raises:
        InvalidInputError: fewer than 2 takes, takes (or the reference) with other joints, a bad method or
            parameter. FileNotFoundError, MalformedFileError: a path that does not exist or a malformed file.

    Example:
        >>> import stylewarp
        >>> data = "tests/data/bandai/dataset-2_raise-up-left-hand_normal_00"
        >>> result = stylewarp.average_motion([data + "1.bvh", data + "2.bvh", data + "3.bvh"])
        >>> result.iterations >= 1 and result.costs[-1] < result.costs[0]
        True
    """
    method = _core.as_method(method)
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 0:
        raise InvalidInputError(f"iterations={iterations!r} must be a whole number >= 0")
    if not (isinstance(tol, (int, float, np.floating)) and np.isfinite(tol) and tol >= 0):
        raise InvalidInputError(f"tol={tol!r} must be a finite number >= 0 (a relative decrease of the cost)")
    named = [(name, load_motion(take, f"take {name!r}")) for name, take in _named_takes(takes)]
    start_motion = None if reference is None else load_motion(reference, "reference")
    first = start_motion if start_motion is not None else named[0][1]
    for name, take in named:
        check_same_skeleton(first, take, f"take {name!r}")
    names = [name for name, _ in named]
    resampled = [_on_reference_rate(first, take) for _, take in named]
    motions = [take for take, _ in resampled]

    pool = motions + ([start_motion] if start_motion is not None else [])
    basis = EigenpostureBasis.fit(
        np.concatenate([m.quaternions for m in pool]),
        n_components=n_components,
        whiten=whiten,
        joint_names=first.joint_names,
        parents=list(first.parents),
    )
    ys = [basis.transform(m) for m in motions]
    align = _aligner(method, basis, threads)

    def total(x: np.ndarray, alignments: list[Any]) -> float:
        return float(sum(squared_path_cost(x, y, a.path) for y, a in zip(ys, alignments)))

    if start_motion is None:  # the medoid: every take aligned to every other once
        candidates = [align(m, ys[k], ys, motions) for k, m in enumerate(motions)]
        totals = [total(ys[k], found) for k, found in enumerate(candidates)]
        best = int(np.argmin(totals))
        average, x, current, start = motions[best], ys[best], candidates[best], names[best]
    else:
        average, start = start_motion, "reference"
        x = basis.transform(average)
        current = align(average, x, ys, motions)
    costs = [total(x, current)]
    iterates = [average]
    stopped, rejected, steps = "iterations", None, []
    for _ in range(int(iterations)):
        target, _ = _update(average, motions, [a.path for a in current])
        previous = costs[-1]
        for step in STEP_SIZES:  # backtracking: the full update first, then shorter steps towards it
            candidate = target if step == 1.0 else _towards(average, target, step)
            cx = basis.transform(candidate)
            found = align(candidate, cx, ys, motions)
            cost = total(cx, found)
            if cost < previous:
                break
        if not cost < previous:  # discarded: a fixed point (within tol) or no step that helps
            stopped = "converged" if cost - previous <= tol * previous else "no improvement"
            rejected = cost
            break
        average, x, current = candidate, cx, found
        costs.append(cost)
        iterates.append(candidate)
        steps.append(step)
        if previous - cost < tol * previous:
            stopped = "converged"
            break
    # the spread of the rotations matched to the returned average's frames (its alignments are `current`)
    _, spread = _update(average, motions, [a.path for a in current])
    alignments = {}
    for name, take, a, y, (_, note) in zip(names, motions, current, ys, resampled):
        alignments[name] = MotionAlignment(average, take, a, basis, method, x, y)
        if note:
            alignments[name]._notes.append(note)
    return AverageMotion(iterates, alignments, spread, costs, steps, start, stopped, rejected, basis, method,
                         float(tol), int(iterations))
