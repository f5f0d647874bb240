"""What most users touch: align two takes, warp one onto the other's timeline, compare several styles.

:func:`align` fits the eigenposture basis on the reference take (or reuses one), projects both takes, aligns
the coordinates (Adaptive DTW by default) and warps the other take onto the reference timeline
(:mod:`stylewarp.warp`). :func:`compare_styles` does it for many takes at once: one basis fitted on the
reference, every take aligned in parallel by :func:`stylewarp.align_batch`, and a report of how each style
differs from the reference in timing (duration, tempo, holds and skips) and in space (which body parts carry
the remaining difference once the timing is removed).

Residual energy per substructure: after alignment the warped take has the reference's frame count, so the two
can be compared frame by frame in the basis's *weighted* linearized features (rotation vectors about the
reference's mean rotations, each joint's columns multiplied by its body-mass weight, see
:mod:`stylewarp.basis`). The residual energy of a substructure (left_hand, right_hand, upper_body, lower_body)
is the mean over frames of the squared difference summed over its joints' columns
(:meth:`EigenpostureBasis.energy_by_group`); the report gives the total (in weighted rad², per frame) and each
substructure's share of it (the shares sum to 1; all zero when the warped take equals the reference).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Callable

import numpy as np

from stylewarp.basis import EigenpostureBasis
from stylewarp.skeleton import SUBSTRUCTURES, check_joint_names
from stylewarp.warp import path_statistics, tempo_curve, time_map_from_path, warp_motion

__all__ = ["METHODS", "MotionAlignment", "StyleComparison", "align", "compare_styles"]

#: The alignment methods :func:`align` and :func:`compare_styles` accept, in the order of the CLI's choices.
METHODS: tuple[str, ...] = ("adaptive", "fastdtw", "dtw")

#: Smoothing of the tempo curves, seconds of the reference (see :func:`stylewarp.warp.tempo_curve`).
TEMPO_SIGMA = 0.1


# ---------------------------------------------------------------------------------------------- inputs
def _is_pathlike(value: Any) -> bool:
    return isinstance(value, (str, os.PathLike))


def load_motion(value: Any, what: str) -> Any:
    """A :class:`stylewarp.Motion` from a Motion (returned as is) or the path of a BVH file (read).

    Raises:
        FileNotFoundError: the path does not exist.
        ValueError: anything else than a Motion or a path, or a malformed BVH file (from :func:`read_bvh`).
    """
    from stylewarp import read_bvh

    if _is_pathlike(value):
        path = Path(value)
        if not path.is_file():
            raise FileNotFoundError(f"{what}: no such file: {os.fspath(path)}")
        return read_bvh(path)
    if hasattr(value, "quaternions") and hasattr(value, "joint_names"):
        return value
    raise ValueError(
        f"{what} must be a stylewarp.Motion or the path of a BVH file, not {type(value).__name__}"
    )


def check_same_skeleton(reference: Any, other: Any, what: str = "other") -> None:
    """Raises ``ValueError`` naming the joints unless ``other`` has the reference's joints in its order."""
    check_joint_names(other.joint_names, reference.joint_names, what, "the reference")


#: The public function behind each method name.
_FUNCTIONS = {"adaptive": "adaptive_dtw", "fastdtw": "fastdtw", "dtw": "dtw"}


def _method_function(method: str) -> Callable[..., Any]:
    import stylewarp

    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    return getattr(stylewarp, _FUNCTIONS[method])


def _run_method(method: str, run: Callable[[], Any], params: Mapping[str, Any]) -> Any:
    """Calls ``run`` and turns a wrong keyword into a ValueError that names the method's parameters."""
    try:
        return run()
    except TypeError as exc:
        if "argument" not in str(exc):
            raise
        raise ValueError(
            f"method {method!r} does not accept the parameters {sorted(params)} ({exc}); see "
            f"help(stylewarp.{_FUNCTIONS[method]})"
        ) from None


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
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


# ---------------------------------------------------------------------------------------------- one pair
class MotionAlignment:
    """The result of :func:`align`: a path between a reference take and another take, and the other take
    warped onto the reference timeline.

    Attributes:
        reference, other: the two :class:`stylewarp.Motion` takes.
        alignment: the engine's :class:`stylewarp.Alignment` (path, cost, distance).
        basis: the :class:`stylewarp.EigenpostureBasis` both takes were projected into.
        method: ``"adaptive"``, ``"fastdtw"`` or ``"dtw"``; params: the parameters passed to it.
        reference_coords, other_coords: ``(n, r)`` and ``(m, r)`` eigenposture coordinates that were aligned.
        time_map: ``(n,)`` fractional frame of ``other`` for every reference frame (monotone, see
            :func:`stylewarp.warp.time_map_from_path`).
        tempo: ``(n,)`` smoothed local time-scale, seconds of ``other`` per reference second
            (:func:`stylewarp.warp.tempo_curve`, ``sigma`` = :data:`TEMPO_SIGMA`).
        warped: ``other`` resampled at ``time_map``: the reference's frame count and frame time, the other's
            skeleton.
    """

    def __init__(
        self,
        reference: Any,
        other: Any,
        alignment: Any,
        basis: EigenpostureBasis,
        method: str,
        params: Mapping[str, Any],
        reference_coords: np.ndarray,
        other_coords: np.ndarray,
        reference_features: np.ndarray | None = None,
    ) -> None:
        """Derives the time map, tempo and warped take from an engine alignment (use :func:`align`).

        ``reference_features``: the reference's :meth:`EigenpostureBasis.weighted_features`, when the caller
        already has them (otherwise computed on first use by :meth:`residual_energy`).
        """
        self.reference = reference
        self.other = other
        self.alignment = alignment
        self.basis = basis
        self.method = method
        self.params = dict(params)
        self.reference_coords = reference_coords
        self.other_coords = other_coords
        n, m = len(reference_coords), len(other_coords)
        self.time_map = time_map_from_path(alignment.path, n, m)
        self.tempo = tempo_curve(
            self.time_map,
            sigma=TEMPO_SIGMA,
            reference_frame_time=float(reference.frame_time),
            other_frame_time=float(other.frame_time),
        )
        self.warped = warp_motion(other, self.time_map, frame_time=float(reference.frame_time))
        self._reference_features = reference_features
        self._residual_energy: dict[str, float] | None = None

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
        """Step counts, longest hold and skip (:func:`stylewarp.warp.path_statistics`)."""
        return path_statistics(self.path)

    def tempo_statistics(self) -> dict[str, float]:
        """``mean``, ``min``, ``max`` and ``std`` of :attr:`tempo`."""
        t = self.tempo
        return {"mean": float(t.mean()), "min": float(t.min()), "max": float(t.max()), "std": float(t.std())}

    def residual_energy(self) -> dict[str, float]:
        """Mean squared weighted-feature difference per frame between the warped take and the reference, per
        substructure (module docs); computed on the first call."""
        if self._residual_energy is None:
            if self._reference_features is None:
                self._reference_features = self.basis.weighted_features(self.reference)
            diff = self.basis.weighted_features(self.warped) - self._reference_features
            self._residual_energy = self.basis.energy_by_group(diff)
        return dict(self._residual_energy)

    def to_dict(self, arrays: bool = True) -> dict[str, Any]:
        """A JSON-ready summary (plain Python types only); with ``arrays`` also the path, time map and tempo
        curve."""
        energy = self.residual_energy()
        total = sum(energy.values())
        out: dict[str, Any] = {
            "method": self.method,
            "params": jsonable(self.params),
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
        }
        if arrays:
            out["path"] = self.path.tolist()
            out["time_map"] = self.time_map.tolist()
            out["tempo_curve"] = self.tempo.tolist()
        return jsonable(out)

    def plot(self, path: str | os.PathLike[str] | None = None, component: int = 0) -> Any:
        """The paper's Fig. 3 for this pair (:func:`stylewarp.plots.plot_alignment`), saved if ``path`` is
        given."""
        from stylewarp.plots import plot_alignment

        return plot_alignment(self, path=path, component=component)

    def plot_poses(self, path: str | os.PathLike[str] | None = None, n_poses: int = 6) -> Any:
        """The paper's Fig. 4 for this pair (:func:`stylewarp.plots.plot_poses`), saved if ``path`` is
        given."""
        from stylewarp.plots import plot_poses

        return plot_poses(self, path=path, n_poses=n_poses)

    def __repr__(self) -> str:
        """A one-line summary."""
        return (
            f"MotionAlignment({self.method}, {len(self.reference_coords)}×{len(self.other_coords)} frames, "
            f"cost={self.cost:.4g}, longest_run={self.longest_run}, duration_ratio={self.duration_ratio:.3f})"
        )


def align(
    reference: Any,
    other: Any,
    method: str = "adaptive",
    n_components: int = 4,
    basis: EigenpostureBasis | None = None,
    whiten: bool = False,
    **params: Any,
) -> MotionAlignment:
    """Aligns ``other`` to ``reference`` in the eigenposture space and warps it onto the reference timeline.

    Args:
        reference, other: :class:`stylewarp.Motion` takes or paths of BVH files, with the same joints.
        method: ``"adaptive"`` (:func:`stylewarp.adaptive_dtw`, the default), ``"fastdtw"``
            (:func:`stylewarp.fastdtw`) or ``"dtw"`` (:func:`stylewarp.dtw`).
        n_components: ``r``, eigenpostures of the basis fitted on the reference (ignored when ``basis``
            is given).
        basis: a basis to reuse (e.g. fitted once for many takes); it must have the reference's joints.
        whiten: whiten the coordinates (the paper's ``Σ⁺Uᵀ M``) or use plain PCA scores (``Uᵀ M``, the default:
            in the known-warp evaluation plain scores land closer to the true warp for every method — adaptive
            31.0 ms against 40.9 ms whitened at r = 4, classic DTW 53.7 against 81.5 — because whitening
            amplifies the low-variance eigenpostures, where the style change and the noise live). Ignored when
            ``basis`` is given.
        **params: passed to the method (e.g. ``radius=10``, ``max_run=2``, ``band=20``).

    Returns:
        a :class:`MotionAlignment` (path, cost, time_map, tempo, warped, ...).

    Raises:
        ValueError: different skeletons (naming the joints), an unknown method or parameter, bad input.
        FileNotFoundError: a path that does not exist.

    Example:
        >>> import stylewarp
        >>> result = stylewarp.align("normal.bvh", "tired.bvh")          # doctest: +SKIP
        >>> result.warped.n_frames == result.reference.n_frames           # doctest: +SKIP
        True
    """
    fn = _method_function(method)
    reference = load_motion(reference, "reference")
    other = load_motion(other, "other")
    check_same_skeleton(reference, other)
    if basis is None:
        basis = EigenpostureBasis.fit(reference, n_components=n_components, whiten=whiten)
    reference_features = basis.weighted_features(reference)
    x = basis.transform_weighted(reference_features)
    y = basis.transform(other)
    alignment = _run_method(method, lambda: fn(x, y, **params), params)
    return MotionAlignment(reference, other, alignment, basis, method, params, x, y, reference_features)


# ---------------------------------------------------------------------------------------------- many takes
_ROW_COLUMNS = (
    ("take", "take"),
    ("frames", "frames"),
    ("duration ratio", "duration_ratio"),
    ("cost", "cost"),
    ("distance", "distance"),
    ("longest run", "longest_run"),
    ("non-diagonal", "non_diagonal_share"),
    ("tempo mean", "tempo_mean"),
    ("tempo min", "tempo_min"),
    ("tempo max", "tempo_max"),
    ("tempo std", "tempo_std"),
)


class StyleComparison:
    """The result of :func:`compare_styles`: every take aligned to one reference on one basis.

    Attributes:
        reference: the reference :class:`stylewarp.Motion`; reference_name: its name.
        basis: the :class:`stylewarp.EigenpostureBasis` fitted on the reference.
        alignments: ``{take name: MotionAlignment}`` in the order the takes were given.
        method, params: the alignment method and its parameters.
    """

    def __init__(
        self,
        reference: Any,
        reference_name: str,
        basis: EigenpostureBasis,
        alignments: Mapping[str, MotionAlignment],
        method: str,
        params: Mapping[str, Any],
    ) -> None:
        """Collects the alignments (use :func:`compare_styles`)."""
        self.reference = reference
        self.reference_name = reference_name
        self.basis = basis
        self.alignments = dict(alignments)
        self.method = method
        self.params = dict(params)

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
                }
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """The report as plain JSON types: reference, method, params, basis summary, one row per take and the
        tempo curves (``tempo_curves[name]``, on the reference timeline)."""
        return jsonable(
            {
                "reference": {
                    "name": self.reference_name,
                    "frames": int(self.reference.quaternions.shape[0]),
                    "frame_time": float(self.reference.frame_time),
                    "joints": list(self.reference.joint_names),
                },
                "method": self.method,
                "params": self.params,
                "n_components": int(self.basis.n_components_),
                "explained_variance": self._explained_variance(),
                "takes": self.rows(),
                "tempo_curves": {name: a.tempo.tolist() for name, a in self.alignments.items()},
            }
        )

    def _explained_variance(self) -> float:
        return float(self.basis.explained_variance_ratio_[: self.basis.n_components_].sum())

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` serialised to a JSON string."""
        return json.dumps(self.to_dict(), indent=indent)

    def to_markdown(self) -> str:
        """A Markdown report: a timing table (one row per take) and a table of residual-energy shares."""
        rows = self.rows()
        ref_frames = int(self.reference.quaternions.shape[0])
        lines = [
            f"# Style comparison against `{self.reference_name}`",
            "",
            f"Reference: {ref_frames} frames at {1.0 / float(self.reference.frame_time):.4g} fps. Method: "
            f"`{self.method}`{format_params(self.params)}; basis of {self.basis.n_components_} "
            f"eigenpostures (explained variance {self._explained_variance():.1%}).",
            "",
            "## Timing",
            "",
            "Duration ratio = take / reference. Tempo = seconds of the take per reference second along the "
            "alignment (smoothed); > 1 where the take is slower. Longest run = most consecutive holds or "
            "skips.",
            "",
            "| " + " | ".join(title for title, _ in _ROW_COLUMNS) + " |",
            "|" + "|".join("---" if key == "take" else "---:" for _, key in _ROW_COLUMNS) + "|",
        ]
        for row in rows:
            lines.append("| " + " | ".join(_format_cell(key, row[key]) for _, key in _ROW_COLUMNS) + " |")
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
            lines.append(f"| {row['take']} | {row['residual_energy']:.4g} | {shares} |")
        return "\n".join(lines) + "\n"

    def plot(self, path: str | os.PathLike[str] | None = None) -> Any:
        """Tempo curves of every take on the reference timeline (:func:`stylewarp.plots.plot_tempo`)."""
        from stylewarp.plots import plot_tempo

        return plot_tempo(self, path=path)

    def __repr__(self) -> str:
        """A one-line summary."""
        return (
            f"StyleComparison({self.reference_name!r}, {len(self.alignments)} takes, method={self.method!r})"
        )


def format_params(params: Mapping[str, Any]) -> str:
    """``" (radius=10, max_run=2)"`` for the given method parameters, ``""`` for none."""
    return " (" + ", ".join(f"{k}={v}" for k, v in params.items()) + ")" if params else ""


def _format_cell(key: str, value: Any) -> str:
    if key == "take":
        return str(value)
    if key == "non_diagonal_share":
        return f"{value:.1%}"
    if isinstance(value, int):
        return str(value)
    return f"{value:.3g}" if key in ("cost", "distance") else f"{value:.2f}"


def _name_takes(takes: Any) -> list[tuple[str, Any]]:
    """``[(name, Motion or path)]`` from a dict or a sequence (paths named by file stem)."""
    if isinstance(takes, Mapping):
        named = [(str(k), v) for k, v in takes.items()]
    elif isinstance(takes, Sequence) and not isinstance(takes, (str, bytes)):
        named = []
        for k, take in enumerate(takes):
            if _is_pathlike(take):
                named.append((Path(take).stem, take))
            else:
                named.append((str(getattr(take, "name", None) or f"take_{k + 1}"), take))
    else:
        raise ValueError("takes must be a dict {name: Motion or path} or a list of Motions or BVH paths")
    if not named:
        raise ValueError("takes is empty: give at least one take to compare with the reference")
    seen: set[str] = set()
    for name, _ in named:
        if name in seen:
            raise ValueError(f"two takes are named {name!r}; pass a dict {{name: take}} with distinct names")
        seen.add(name)
    return named


def compare_styles(
    reference: Any,
    takes: Any,
    method: str = "adaptive",
    n_components: int = 4,
    whiten: bool = False,
    threads: int | None = None,
    progress: bool | Callable[[int, int], None] = False,
    **params: Any,
) -> StyleComparison:
    """Aligns every take to one reference on one basis (in parallel) and reports how the styles differ.

    Args:
        reference: the reference :class:`stylewarp.Motion` or the path of a BVH file.
        takes: ``{name: Motion or path}``, or a list of Motions or paths (a path is named by its file stem).
        method: ``"adaptive"``, ``"fastdtw"`` or ``"dtw"`` (see :func:`align`); params: passed to it.
        n_components: ``r``, eigenpostures of the basis fitted on the reference.
        whiten: whitened coordinates or plain PCA scores (the default); see :func:`align`.
        threads: worker threads of :func:`stylewarp.align_batch` (default: all cores).
        progress: ``True`` for a bar on stderr (when it is a terminal), or a callable ``(done, total)``; the
            takes are then aligned in chunks of a few per thread so that the progress can advance.

    Returns:
        a :class:`StyleComparison` (``.alignments``, ``.to_markdown()``, ``.to_json()``, ``.plot()``).

    Raises:
        ValueError: a take with another skeleton (naming the take and the joints), duplicate names, an unknown
            method or parameter. FileNotFoundError: a path that does not exist.
    """
    from stylewarp import align_batch
    from stylewarp._progress import ProgressBar

    _method_function(method)
    if _is_pathlike(reference):
        reference_name = Path(reference).stem
    else:
        reference_name = str(getattr(reference, "name", None) or "reference")
    reference = load_motion(reference, "reference")
    named = [(name, load_motion(take, f"take {name!r}")) for name, take in _name_takes(takes)]
    for name, take in named:
        check_same_skeleton(reference, take, f"take {name!r}")
    basis = EigenpostureBasis.fit(reference, n_components=n_components, whiten=whiten)
    reference_features = basis.weighted_features(reference)
    x = basis.transform_weighted(reference_features)
    ys = [basis.transform(take) for _, take in named]

    total = len(named)
    bar = ProgressBar(total, "aligning", enabled=progress is True)
    report = progress if callable(progress) else None
    chunk = total if not progress else max(1, 2 * (threads or os.cpu_count() or 1))
    results: list[Any] = []
    try:
        for start in range(0, total, chunk):
            part = ys[start : start + chunk]
            batch = _run_method(
                method,
                lambda part=part: align_batch(
                    [x] * len(part), part, method=method, threads=threads, **params
                ),
                params,
            )
            results.extend(batch)
            bar.update(len(results), named[min(len(results), total) - 1][0])
            if report is not None:
                report(len(results), total)
    finally:
        bar.close()
    alignments = {
        name: MotionAlignment(reference, take, result, basis, method, params, x, y, reference_features)
        for (name, take), result, y in zip(named, results, ys)
    }
    return StyleComparison(reference, reference_name, basis, alignments, method, params)
