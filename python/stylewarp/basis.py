"""The style-robust space: a weighted-PCA eigenposture basis fitted on a reference take.

After Heloir et al. ("Eigenposture base extraction"): the reference take is linearized about each joint's
Karcher mean rotation (:func:`stylewarp.linearize`), every joint's three feature columns are multiplied by its
weight (:mod:`stylewarp.skeleton`), and the SVD of ``M_ref`` (3J × n, weighted features as columns) gives the
eigenpostures ``U`` and singular values ``Σ``. Any take of the same skeleton is linearized about the
*reference's* means and projected: ``Vᵢᵀ = Σ_r⁺ U_rᵀ Mᵢ`` (``whiten=True``, the paper's coordinates; the
reference's own coordinates are then orthonormal columns) or ``U_rᵀ Mᵢ`` (``whiten=False``, plain PCA scores
in weighted radians).

Decisions:

* **How a weight enters.** A joint's weight ``w`` *multiplies* its three feature columns, so the joint's part
  of the pose distance is ``w × angle`` and its share of the variance is ``w²``; a weight is then in the
  units of the features (a lower-body weight of 0.5 halves the angle that counts). ``weights="uniform"`` is
  plain PCA.
* **No centring.** Linearization about the Karcher mean makes the reference's features zero-mean (the Karcher
  condition ``Σ log(μ⁻¹ q) = 0``), so the SVD of ``M_ref`` *is* PCA about the mean; nothing is subtracted, and
  other takes are expressed about the same origin (the reference's mean posture).
* **Spectrum.** ``singular_values_`` and ``explained_variance_ratio_`` hold the *full* spectrum
  (``min(3J, n)`` values, descending) so that the share of any ``r`` can be read off; ``components_`` holds
  the ``r`` eigenpostures used, as rows (``(r, 3J)``, sklearn's layout, unit vectors in weighted-feature
  space).
* **Zero weights** (possible with a user array) remove a joint from the space; :meth:`inverse_transform`
  returns that joint's mean rotation.
"""

from __future__ import annotations

import io
import os
import zipfile
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._atomic import write_atomically
from stylewarp._core import InvalidInputError, MalformedFileError
from stylewarp._files import check_input_file
from stylewarp.skeleton import SUBSTRUCTURES, check_joint_names, skeleton_weights

__all__ = ["EigenpostureBasis"]

_FORMAT = "stylewarp.EigenpostureBasis/1"
_SAVED_KEYS = (
    "format",
    "joint_names",
    "parents",
    "groups",
    "joint_weights",
    "means",
    "components",
    "singular_values",
    "explained_variance_ratio",
    "n_components",
    "whiten",
)


def _pose_input(
    data: Any, joint_names: Sequence[str] | None, parents: Sequence[int] | None, what: str
) -> tuple[np.ndarray, list[str] | None, list[int] | None]:
    """Quaternions (n, J, 4) plus the joint names and parents of a Motion (duck-typed) or a plain array."""
    if hasattr(data, "quaternions"):
        if joint_names is not None or parents is not None:
            raise InvalidInputError(
                f"{what} is a Motion, which carries its joint names and parents; do not pass them"
            )
        # A Motion validated its quaternions when it was built: no copy and no second check.
        return data.quaternions, list(data.joint_names), [int(p) for p in data.parents]
    else:
        quats = np.asarray(data, dtype=np.float64)
        joint_names = None if joint_names is None else [str(n) for n in joint_names]
        parents = None if parents is None else [int(p) for p in parents]
    if quats.ndim != 3 or quats.shape[2] != 4:
        raise InvalidInputError(
            f"{what} has shape {quats.shape}; expected quaternions of shape (n_frames, n_joints, 4), "
            "scalar last"
        )
    if quats.shape[0] == 0 or quats.shape[1] == 0:
        raise InvalidInputError(
            f"{what} is empty (shape {quats.shape}): it needs at least one frame and one joint"
        )
    if not np.all(np.isfinite(quats)):
        frame, joint = np.argwhere(~np.isfinite(quats))[0][:2]
        raise InvalidInputError(
            f"{what} contains a non-finite value (NaN or inf) at frame {frame}, joint {joint}; "
            "clean or interpolate the data first"
        )
    if joint_names is not None and len(joint_names) != quats.shape[1]:
        raise InvalidInputError(f"{what} has {quats.shape[1]} joints but {len(joint_names)} joint names")
    return quats, joint_names, parents


class EigenpostureBasis:
    """A weighted-PCA eigenposture basis fitted on a reference take (build it with :meth:`fit` or
    :meth:`load`).

    Attributes:
        joint_names_: joint names of the reference skeleton (tuple of str).
        parents_: parent index per joint, or ``None`` when the reference came without a hierarchy.
        groups_: substructure per joint (tuple of :data:`stylewarp.skeleton.SUBSTRUCTURES` entries).
        joint_weights_: weight per joint, shape ``(J,)``; multiplies the joint's three feature columns.
        means_: the reference's per-joint Karcher mean rotations, ``(J, 4)`` scalar last; every take is
            linearized about them.
        components_: the ``r`` eigenpostures as rows, ``(r, 3J)``: ``U_r`` transposed, in weighted-feature
            space.
        singular_values_: full spectrum of ``M_ref``, ``(min(3J, n),)``, descending.
        explained_variance_ratio_: ``singular_values_² / Σ singular_values_²``, full spectrum, descending.
        n_components_: ``r``, the number of eigenpostures used by :meth:`transform`.
        whiten: whether coordinates are divided by the singular values (the paper's ``Σ_r⁺``).

    Example:
        >>> import stylewarp
        >>> reference = stylewarp.read_bvh("tests/data/bandai/dataset-2_wave-right-hand_normal_001.bvh")
        >>> basis = stylewarp.EigenpostureBasis.fit(reference, n_components=4)
        >>> basis.transform(reference).shape
        (187, 4)
    """

    def __init__(
        self,
        *,
        joint_names: Sequence[str],
        parents: Sequence[int] | None,
        groups: Sequence[str],
        joint_weights: np.ndarray,
        means: np.ndarray,
        components: np.ndarray,
        singular_values: np.ndarray,
        n_components: int,
        whiten: bool,
    ) -> None:
        """Assembles a basis from its fitted state; use :meth:`fit` or :meth:`load` rather than this."""
        self.joint_names_ = tuple(str(n) for n in joint_names)
        self.parents_ = None if parents is None else tuple(int(p) for p in parents)
        self.groups_ = tuple(str(g) for g in groups)
        self.joint_weights_ = np.asarray(joint_weights, dtype=np.float64)
        self.means_ = np.asarray(means, dtype=np.float64)
        self.components_ = np.asarray(components, dtype=np.float64)
        self.singular_values_ = np.asarray(singular_values, dtype=np.float64)
        energy = self.singular_values_**2
        self.explained_variance_ratio_ = energy / energy.sum()
        self.n_components_ = int(n_components)
        self.whiten = bool(whiten)
        self._column_weights = np.repeat(self.joint_weights_, 3)

    # ------------------------------------------------------------------ fitting
    @classmethod
    def fit(
        cls,
        reference: Any,
        n_components: int | None = 4,
        weights: str | Sequence[float] | np.ndarray = "body-mass",
        whiten: bool = False,
        variance: float | None = None,
        groups: Mapping[str, str] | None = None,
        *,
        joint_names: Sequence[str] | None = None,
        parents: Sequence[int] | None = None,
    ) -> EigenpostureBasis:
        """Fits the eigenposture basis on a reference take.

        Args:
            reference: a :class:`stylewarp.Motion` (anything with ``quaternions``, ``joint_names``,
                ``parents``) or a quaternion array ``(n_frames, J, 4)``, scalar last, with ``joint_names``
                (and ``parents`` for body-mass weights) given separately.
            n_components: ``r``, the number of eigenpostures (the paper's 4); ``None`` to pick it by
                ``variance``.
            weights: ``"body-mass"`` (the paper's weighted PCA), ``"uniform"`` (plain PCA) or ``J`` weights.
            whiten: divide coordinates by the singular values (the paper's ``Σ_r⁺``); ``False``, the default
                everywhere in stylewarp (``align``, ``compare_styles``, ``average_motion``, the CLI), gives plain
                PCA scores, which aligned closer to the phase-event truth than whitened coordinates (the
                documentation's evaluation page).
            variance: with ``n_components=None``, the smallest ``r`` whose explained-variance share reaches
                this fraction, in ``(0, 1]``.
            groups: ``{joint_name: substructure}`` overrides of the name-based classification.
            joint_names: joint names of a plain array (a Motion carries its own).
            parents: parent index per joint of a plain array (-1 for a root).

        Raises:
            InvalidInputError (a ValueError): bad shapes, NaN, non-unit quaternions, unknown weights,
                ``n_components`` above the rank of the reference, both or neither of ``n_components`` and
                ``variance``, ``variance`` outside ``(0, 1]``.
        """
        basis, _ = cls._fit_weighted(
            reference, n_components, weights, whiten, variance, groups, joint_names=joint_names, parents=parents
        )
        return basis

    @classmethod
    def fit_transform(
        cls,
        reference: Any,
        n_components: int | None = 4,
        weights: str | Sequence[float] | np.ndarray = "body-mass",
        whiten: bool = False,
        variance: float | None = None,
        groups: Mapping[str, str] | None = None,
        *,
        joint_names: Sequence[str] | None = None,
        parents: Sequence[int] | None = None,
    ) -> tuple[EigenpostureBasis, np.ndarray]:
        """:meth:`fit` and the reference's own coordinates ``(n_frames, r)``, linearizing the reference once:
        ``(basis, coords)``, with ``coords`` equal to ``basis.transform(reference)``. Same arguments as
        :meth:`fit`."""
        basis, weighted = cls._fit_weighted(
            reference, n_components, weights, whiten, variance, groups, joint_names=joint_names, parents=parents
        )
        return basis, basis._project(weighted)

    @classmethod
    def _fit_weighted(
        cls,
        reference: Any,
        n_components: int | None = 4,
        weights: str | Sequence[float] | np.ndarray = "body-mass",
        whiten: bool = False,
        variance: float | None = None,
        groups: Mapping[str, str] | None = None,
        *,
        joint_names: Sequence[str] | None = None,
        parents: Sequence[int] | None = None,
    ) -> tuple[EigenpostureBasis, np.ndarray]:
        """The fitted basis and the reference's weighted features ``(n, 3J)`` (see :meth:`fit`)."""
        quats, names, tree = _pose_input(reference, joint_names, parents, "reference")
        if names is None:
            raise InvalidInputError(
                "a plain quaternion array needs joint_names= (and parents= for body-mass weights), "
                "or pass a Motion"
            )
        if n_components is not None and variance is not None:
            raise InvalidInputError("give either n_components or variance, not both (set n_components=None)")
        if n_components is None and variance is None:
            raise InvalidInputError("give n_components (the paper uses 4) or variance (e.g. 0.95)")
        if variance is not None and not (0.0 < float(variance) <= 1.0):
            raise InvalidInputError(f"variance={variance} must be a fraction in (0, 1], e.g. 0.95")
        if n_components is not None and (
            isinstance(n_components, bool)
            or not isinstance(n_components, (int, np.integer))
            or n_components < 1
        ):
            raise InvalidInputError(f"n_components={n_components!r} must be a positive integer")

        analysis, weight = skeleton_weights(names, tree, groups, weights)
        features, means = _core.linearize(quats)
        weighted = features * np.repeat(weight, 3)
        # M_ref is 3J x n (frames as columns); the SVD of its transpose (n x 3J) gives the same U and Σ.
        _, singular, vt = np.linalg.svd(weighted, full_matrices=False)
        n_frames, n_features = weighted.shape
        tolerance = (
            singular[0] * max(n_frames, n_features) * np.finfo(np.float64).eps if singular.size else 0.0
        )
        rank = int(np.sum(singular > tolerance))
        if rank == 0:
            raise InvalidInputError(
                "the reference does not move (every weighted feature is zero): nothing to fit"
            )
        if n_components is None:
            assert variance is not None  # checked above: exactly one of the two is given
            share = np.cumsum(singular**2) / np.sum(singular**2)
            r = int(np.searchsorted(share, float(variance) - 1e-12) + 1)
            r = min(r, rank)
        else:
            r = int(n_components)
            if r > min(n_frames, n_features):
                raise InvalidInputError(
                    f"n_components={r} exceeds what the reference holds: {n_frames} frames and {n_features} "
                    f"features allow at most {min(n_frames, n_features)}"
                )
            if r > rank:
                raise InvalidInputError(
                    f"n_components={r} exceeds the rank {rank} of the weighted reference (too few "
                    "independent "
                    f"postures or zero-weight joints); use n_components <= {rank}"
                )
        basis = cls(
            joint_names=names,
            parents=tree,
            groups=analysis.groups,
            joint_weights=weight,
            means=means,
            components=vt[:r],
            singular_values=singular,
            n_components=r,
            whiten=whiten,
        )
        return basis, weighted

    # ------------------------------------------------------------------ projection
    def _check_skeleton(self, names: list[str] | None, n_joints: int, what: str) -> None:
        if names is None:
            if n_joints != len(self.joint_names_):
                raise InvalidInputError(
                    f"{what} has {n_joints} joints but the basis was fitted on {len(self.joint_names_)} "
                    f"({', '.join(self.joint_names_)}); project takes of the reference's skeleton"
                )
            return
        check_joint_names(names, self.joint_names_, what, "the basis")

    def _weighted_features(self, data: Any, joint_names: Sequence[str] | None = None) -> np.ndarray:
        """The weighted linearized features of a take, ``(n, 3J)``: ``Mᵢᵀ`` (about the reference's means).

        ``data`` is a Motion or a quaternion array of the reference's skeleton; ``joint_names`` (optional,
        for a plain array) are checked against the basis.
        """
        quats, names, _ = _pose_input(data, joint_names, None, "motion")
        self._check_skeleton(names, quats.shape[1], "motion")
        features, _ = _core.linearize(quats, self.means_)
        return features * self._column_weights

    def transform(self, data: Any, joint_names: Sequence[str] | None = None) -> np.ndarray:
        """Coordinates of a take in the eigenposture space, ``(n_frames, r)``.

        With ``whiten=True`` these are the paper's ``Vᵢ`` (``Vᵢᵀ = Σ_r⁺ U_rᵀ Mᵢ``; for the reference itself
        the columns are orthonormal); with ``whiten=False`` the PCA scores ``U_rᵀ Mᵢ``.
        """
        return self._project(self._weighted_features(data, joint_names))

    def _project(self, weighted: np.ndarray) -> np.ndarray:
        """:meth:`transform` of weighted features ``(n, 3J)`` already computed by :meth:`_weighted_features`
        (so that a take is linearized once when both its features and its coordinates are needed)."""
        scores = np.asarray(weighted, dtype=np.float64) @ self.components_.T
        if self.whiten:
            scores = scores / self.singular_values_[: self.n_components_]
        return scores

    def inverse_transform(self, coords: np.ndarray) -> np.ndarray:
        """Quaternions ``(n_frames, J, 4)`` reconstructed from ``r`` eigenposture coordinates
        ``(n_frames, r)``.

        Undoes the whitening, maps back through ``U_r``, divides out the joint weights (a zero-weight joint
        gets its mean rotation) and delinearizes about the reference's means.
        """
        coords = np.asarray(coords, dtype=np.float64)
        if coords.ndim != 2 or coords.shape[1] != self.n_components_ or coords.shape[0] == 0:
            raise InvalidInputError(
                f"coords has shape {coords.shape}; expected (n_frames, {self.n_components_}) "
                "as from transform"
            )
        if not np.all(np.isfinite(coords)):
            raise InvalidInputError("coords contains NaN or inf")
        scores = coords * self.singular_values_[: self.n_components_] if self.whiten else coords
        weighted = scores @ self.components_
        features = np.zeros_like(weighted)
        counted = self._column_weights > 0
        features[:, counted] = weighted[:, counted] / self._column_weights[counted]
        return _core.delinearize(features, self.means_)

    def reconstruction_error(self, data: Any, joint_names: Sequence[str] | None = None) -> np.ndarray:
        """Mean angle in degrees, per joint ``(J,)``, between a take's rotations and their reconstruction from
        the ``r`` eigenpostures (``inverse_transform(transform(take))``)."""
        quats, _, _ = _pose_input(data, joint_names, None, "motion")
        rebuilt = self.inverse_transform(self.transform(data, joint_names))
        unit = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
        sign = np.where(np.sum(unit * rebuilt, axis=-1, keepdims=True) < 0, -1.0, 1.0)
        diff = np.linalg.norm(unit - sign * rebuilt, axis=-1)
        summ = np.linalg.norm(unit + sign * rebuilt, axis=-1)
        # Unit quaternions: |q - p| = 2 sin(θ/4), |q + p| = 2 cos(θ/4); atan2 of both is stable at any angle.
        return np.degrees(4.0 * np.arctan2(diff, summ)).mean(axis=0)

    # ------------------------------------------------------------------ energies per substructure
    def energy_by_group(self, weighted: np.ndarray) -> dict[str, float]:
        """Mean squared norm per frame of weighted features ``(n, 3J)`` split by substructure (keys in
        :data:`stylewarp.skeleton.SUBSTRUCTURES` order; a substructure without joints gets 0.0).

        Use it on any difference of weighted features (e.g. a warped take minus the reference) to see
        which body parts carry it.
        """
        weighted = np.asarray(weighted, dtype=np.float64)
        if weighted.ndim != 2 or weighted.shape[1] != 3 * len(self.joint_names_):
            raise InvalidInputError(
                f"weighted features have shape {weighted.shape}; "
                f"expected (n_frames, {3 * len(self.joint_names_)})"
            )
        per_joint = np.sum(weighted.reshape(weighted.shape[0], -1, 3) ** 2, axis=(0, 2)) / max(
            weighted.shape[0], 1
        )
        groups = np.asarray(self.groups_)
        return {g: float(per_joint[groups == g].sum()) for g in SUBSTRUCTURES}

    def residual_energy_by_group(
        self, data: Any, joint_names: Sequence[str] | None = None
    ) -> dict[str, float]:
        """:meth:`energy_by_group` of what the ``r`` eigenpostures do not capture of a take (the weighted
        features minus their projection onto ``U_r``)."""
        weighted = self._weighted_features(data, joint_names)
        residual = weighted - (weighted @ self.components_.T) @ self.components_
        return self.energy_by_group(residual)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes the basis to ``path`` (exactly that name) as an ``.npz`` archive readable without pickle."""
        arrays = {
            "format": np.array(_FORMAT),
            "joint_names": np.array(self.joint_names_, dtype=np.str_),
            "parents": np.array(self.parents_ if self.parents_ is not None else [], dtype=np.int64),
            "groups": np.array(self.groups_, dtype=np.str_),
            "joint_weights": self.joint_weights_,
            "means": self.means_,
            "components": self.components_,
            "singular_values": self.singular_values_,
            "explained_variance_ratio": self.explained_variance_ratio_,
            "n_components": np.array(self.n_components_, dtype=np.int64),
            "whiten": np.array(self.whiten),
        }

        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        write_atomically(path, [buffer.getvalue()])

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> EigenpostureBasis:
        """Reads a basis written by :meth:`save` (``allow_pickle=False``)."""
        check_input_file(path, "saved basis")
        try:
            archive = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
            raise MalformedFileError(f"{os.fspath(path)} is not a saved EigenpostureBasis ({err})") from None
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise MalformedFileError(f"{os.fspath(path)} is not a saved EigenpostureBasis (a single array)")
        with archive:
            missing = [k for k in _SAVED_KEYS if k not in archive.files]
            if missing or str(archive["format"]) != _FORMAT:
                raise InvalidInputError(
                    f"{os.fspath(path)} is not a saved EigenpostureBasis ({_FORMAT}); "
                    f"missing entries {missing}"
                )
            data = {k: archive[k] for k in _SAVED_KEYS}
        names = [str(n) for n in data["joint_names"]]
        parents = data["parents"].tolist() if data["parents"].size else None
        basis = cls(
            joint_names=names,
            parents=parents,
            groups=[str(g) for g in data["groups"]],
            joint_weights=data["joint_weights"],
            means=data["means"],
            components=data["components"],
            singular_values=data["singular_values"],
            n_components=int(data["n_components"]),
            whiten=bool(data["whiten"]),
        )
        basis.explained_variance_ratio_ = data["explained_variance_ratio"]
        return basis

    def __repr__(self) -> str:
        """A one-line summary: skeleton size, r, whitening and the variance share the r eigenpostures keep."""
        kept = float(self.explained_variance_ratio_[: self.n_components_].sum())
        return (
            f"EigenpostureBasis(joints={len(self.joint_names_)}, n_components={self.n_components_}, "
            f"whiten={self.whiten}, explained_variance={kept:.3f})"
        )
