"""EigenpostureBasis on real takes, checked against numpy SVDs of scipy-linearized references."""

from __future__ import annotations

import numpy as np
import pytest
from _basis_reference import (
    OTHER_GESTURE,
    OTHER_STYLE,
    REFERENCE,
    SAME_STYLE,
    karcher_means,
    reference_features,
    rotation_angle_deg,
)
from scipy.spatial.transform import Rotation

from stylewarp import EigenpostureBasis, Motion, read_bvh


def take(path):
    return read_bvh(path)


@pytest.fixture(scope="module")
def reference():
    return take(REFERENCE)


@pytest.fixture(scope="module")
def scipy_features(reference):
    """The reference linearized independently (scipy Markley + Karcher), (n, 3J)."""
    means = karcher_means(reference.quaternions)
    return reference_features(reference.quaternions, means), np.stack([m.as_quat() for m in means])


def test_means_and_features_match_scipy_and_are_centred(reference, scipy_features):
    features, means = scipy_features
    basis = EigenpostureBasis.fit(reference, weights="uniform")
    same_sign = np.sign(np.sum(basis.means_ * means, axis=1))[:, None]
    np.testing.assert_allclose(basis.means_ * same_sign, means, atol=1e-9)
    np.testing.assert_allclose(basis._weighted_features(reference), features, atol=1e-9)
    # Linearizing about the Karcher mean centres the reference: no mean to subtract before the SVD.
    np.testing.assert_allclose(features.mean(axis=0), 0.0, atol=1e-10)


def test_uniform_weights_give_the_plain_svd(reference, scipy_features):
    features, _ = scipy_features
    expected = np.linalg.svd(features.T, compute_uv=False)
    basis = EigenpostureBasis.fit(reference, weights="uniform")
    np.testing.assert_allclose(basis.singular_values_, expected, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(basis.explained_variance_ratio_, expected**2 / np.sum(expected**2), atol=1e-12)
    assert basis.components_.shape == (4, 66) and basis.n_components_ == 4


def test_body_mass_weights_scale_the_feature_columns(reference, scipy_features):
    features, _ = scipy_features
    basis = EigenpostureBasis.fit(reference)
    weighted = features * np.repeat(basis.joint_weights_, 3)
    np.testing.assert_allclose(
        basis.singular_values_, np.linalg.svd(weighted, compute_uv=False), rtol=1e-8, atol=1e-10
    )
    # Plain-PCA scores (whiten=False) are the weighted features on U_r: their Gram matrix is diag(σ²).
    scores = EigenpostureBasis.fit(reference, whiten=False).transform(reference)
    np.testing.assert_allclose(scores.T @ scores, np.diag(basis.singular_values_[:4] ** 2), atol=1e-8)


def test_whitened_reference_coordinates_are_orthonormal(reference):
    for weights in ("body-mass", "uniform"):
        coords = EigenpostureBasis.fit(reference, n_components=6, weights=weights, whiten=True).transform(reference)
        assert coords.shape == (reference.quaternions.shape[0], 6)
        np.testing.assert_allclose(coords.T @ coords, np.eye(6), atol=1e-9)


def test_plain_array_input_equals_motion_input(reference):
    basis = EigenpostureBasis.fit(reference)
    from_array = EigenpostureBasis.fit(
        reference.quaternions, joint_names=reference.joint_names, parents=reference.parents
    )
    np.testing.assert_array_equal(basis.joint_weights_, from_array.joint_weights_)
    np.testing.assert_allclose(
        basis.transform(reference), from_array.transform(reference.quaternions), atol=1e-12
    )


def test_variance_picks_the_smallest_r(reference, scipy_features):
    features, _ = scipy_features
    basis = EigenpostureBasis.fit(reference, weights="uniform", n_components=None, variance=0.999)
    share = np.cumsum(np.linalg.svd(features, compute_uv=False) ** 2)
    share /= share[-1]
    expected = int(np.argmax(share >= 0.999)) + 1
    assert basis.n_components_ == expected
    assert share[expected - 2] < 0.999 <= share[expected - 1]


def test_reconstruction_error_falls_as_r_grows(reference):
    same_style = take(SAME_STYLE)
    errors = {}
    for r in (1, 2, 4, 8, 16, 32):
        basis = EigenpostureBasis.fit(reference, n_components=r, weights="uniform")
        errors[r] = (
            basis.reconstruction_error(reference).mean(),
            basis.reconstruction_error(same_style).mean(),
        )
    own = [e[0] for e in errors.values()]
    assert all(a > b for a, b in zip(own, own[1:])), errors
    assert errors[2][1] > errors[8][1] > errors[32][1], errors


def test_full_rank_reconstruction_is_exact_and_matches_scipy_angles(reference, scipy_features):
    features, _ = scipy_features
    spectrum = np.linalg.svd(features, compute_uv=False)
    rank = int(np.sum(spectrum > spectrum[0] * 1e-10))
    basis = EigenpostureBasis.fit(reference, n_components=rank, weights="uniform")
    rebuilt = basis.inverse_transform(basis.transform(reference))
    assert rebuilt.shape == reference.quaternions.shape
    assert rotation_angle_deg(reference.quaternions, rebuilt).max() < 1e-6
    small = EigenpostureBasis.fit(reference, n_components=3)
    rebuilt = small.inverse_transform(small.transform(reference))
    np.testing.assert_allclose(
        small.reconstruction_error(reference),
        rotation_angle_deg(reference.quaternions, rebuilt).mean(axis=0),
        atol=1e-9,
    )


def test_out_of_sample_reconstruction_matches_numpy_scipy(reference, scipy_features):
    """Another style's take, rebuilt from 4 eigenpostures, against the same pipeline in numpy + scipy."""
    features, means = scipy_features
    basis = EigenpostureBasis.fit(reference, n_components=4)
    column_weights = np.repeat(basis.joint_weights_, 3)
    _, _, vt = np.linalg.svd(features * column_weights, full_matrices=False)
    other = take(OTHER_STYLE)
    rotations = [Rotation.from_quat(m) for m in means]
    weighted = reference_features(other.quaternions, rotations) * column_weights
    projected = (weighted @ vt[:4].T @ vt[:4]) / column_weights
    expected = np.stack(
        [(rotations[j] * Rotation.from_rotvec(projected[:, 3 * j : 3 * j + 3])).as_quat() for j in range(22)],
        axis=1,
    )
    rebuilt = basis.inverse_transform(basis.transform(other))
    assert rotation_angle_deg(expected, rebuilt).max() < 1e-6
    np.testing.assert_allclose(
        basis.reconstruction_error(other),
        rotation_angle_deg(other.quaternions, expected).mean(axis=0),
        atol=1e-6,
    )


def test_zero_weight_joints_reconstruct_to_their_mean(reference):
    weights = np.ones(22)
    legs = [reference.joint_names.index(n) for n in ("UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L")]
    weights[legs] = 0.0
    basis = EigenpostureBasis.fit(reference, n_components=4, weights=weights)
    rebuilt = basis.inverse_transform(basis.transform(reference))
    assert np.all(np.isfinite(rebuilt))
    angles = rotation_angle_deg(np.broadcast_to(basis.means_[legs], rebuilt[:, legs].shape), rebuilt[:, legs])
    assert angles.max() < 1e-9


def test_other_style_projects_finite_and_near_the_reference_range(reference):
    basis = EigenpostureBasis.fit(reference, whiten=True)
    own = basis.transform(reference)
    for path in (SAME_STYLE, OTHER_STYLE):
        coords = basis.transform(take(path))
        assert np.all(np.isfinite(coords))
        # Same scale as the reference's own (orthonormal) coordinates: within a few times its range.
        assert np.abs(coords).max(axis=0).max() < 5 * np.abs(own).max()
        rms = np.sqrt(np.mean(coords**2, axis=0))
        assert np.all(rms < 5 / np.sqrt(own.shape[0])), rms


def test_residual_energy_by_group_sums_to_the_discarded_spectrum(reference):
    basis = EigenpostureBasis.fit(reference, n_components=4)
    energy = basis.residual_energy_by_group(reference)
    assert list(energy) == ["left_hand", "right_hand", "upper_body", "lower_body"]
    n = reference.quaternions.shape[0]
    assert sum(energy.values()) == pytest.approx(np.sum(basis.singular_values_[4:] ** 2) / n, rel=1e-8)
    total = basis.energy_by_group(basis._weighted_features(reference))
    assert sum(total.values()) == pytest.approx(np.sum(basis.singular_values_**2) / n, rel=1e-10)


def test_save_load_round_trip_is_exact(reference, tmp_path):
    basis = EigenpostureBasis.fit(reference, n_components=5, whiten=False)
    path = tmp_path / "wave-basis"  # no suffix: the file is written under exactly this name
    basis.save(path)
    assert path.exists()
    loaded = EigenpostureBasis.load(path)
    for attribute in ("joint_names_", "parents_", "groups_", "n_components_", "whiten"):
        assert getattr(loaded, attribute) == getattr(basis, attribute), attribute
    for attribute in (
        "joint_weights_",
        "means_",
        "components_",
        "singular_values_",
        "explained_variance_ratio_",
    ):
        np.testing.assert_array_equal(getattr(loaded, attribute), getattr(basis, attribute))
    np.testing.assert_array_equal(loaded.transform(reference), basis.transform(reference))
    with np.load(path, allow_pickle=False) as archive:
        assert archive["joint_names"].dtype.kind == "U"
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a saved EigenpostureBasis"):
        EigenpostureBasis.load(tmp_path / "other.npz")


def test_skeleton_mismatch_names_the_joints(reference):
    basis = EigenpostureBasis.fit(reference)
    renamed = list(reference.joint_names)
    renamed[renamed.index("Hand_R")] = "RightHand"
    other = Motion.from_arrays(reference.quaternions, renamed, reference.parents)
    with pytest.raises(ValueError, match=r"another skeleton.*Hand_R.*RightHand"):
        basis.transform(other)
    order = list(reversed(range(22)))
    swapped = Motion.from_arrays(
        reference.quaternions[:, order], [reference.joint_names[k] for k in order], [-1] + [0] * 21
    )
    with pytest.raises(ValueError, match="another order"):
        basis.transform(swapped)
    with pytest.raises(ValueError, match="21 joints"):
        basis.transform(reference.quaternions[:, :21])
    with pytest.raises(ValueError, match="another skeleton"):
        basis.reconstruction_error(reference.quaternions, joint_names=renamed)


def test_bad_inputs_raise_clear_errors(reference):
    short = reference[:3]
    with pytest.raises(ValueError, match="at most 3"):
        EigenpostureBasis.fit(short, n_components=4)
    one_joint = np.zeros(22)
    one_joint[reference.joint_names.index("LowerArm_R")] = 1.0  # 3 feature columns: rank <= 3
    with pytest.raises(ValueError, match="rank 3"):
        EigenpostureBasis.fit(reference, n_components=4, weights=one_joint)
    with pytest.raises(ValueError, match="not both"):
        EigenpostureBasis.fit(reference, n_components=4, variance=0.9)
    with pytest.raises(ValueError, match="either|give n_components"):
        EigenpostureBasis.fit(reference, n_components=None)
    for variance in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match=r"\(0, 1\]"):
            EigenpostureBasis.fit(reference, n_components=None, variance=variance)
    with pytest.raises(ValueError, match="positive integer"):
        EigenpostureBasis.fit(reference, n_components=2.5)
    broken = reference.quaternions.copy()
    broken[10, 3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite.*frame 10, joint 3"):
        EigenpostureBasis.fit(broken, joint_names=reference.joint_names, parents=reference.parents)
    with pytest.raises(ValueError, match="unit quaternions"):
        EigenpostureBasis.fit(2 * reference.quaternions, joint_names=reference.joint_names, weights="uniform")
    with pytest.raises(ValueError, match="joint_names"):
        EigenpostureBasis.fit(reference.quaternions)
    with pytest.raises(ValueError, match="shape"):
        EigenpostureBasis.fit(reference.quaternions[..., :3], joint_names=reference.joint_names)
    basis = EigenpostureBasis.fit(reference)
    with pytest.raises(ValueError, match=r"\(n_frames, 4\)"):
        basis.inverse_transform(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="NaN"):
        basis.inverse_transform(np.full((5, 4), np.nan))


def test_another_gesture_of_the_same_skeleton_projects(reference):
    basis = EigenpostureBasis.fit(reference)
    error = basis.reconstruction_error(take(OTHER_GESTURE))
    assert error.shape == (22,) and np.all(np.isfinite(error)) and np.all(error >= 0)
