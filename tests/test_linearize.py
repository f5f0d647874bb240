"""stylewarp.linearize / delinearize against scipy's rotations (independent reference)."""

import numpy as np
import pytest
import stylewarp
from scipy.spatial.transform import Rotation


def random_takes(n=400, joints=6, spread=0.5, seed=0):
    """(n, joints, 4) rotations scattered around a random centre per joint, with random signs."""
    rng = np.random.default_rng(seed)
    centres = Rotation.random(joints, random_state=seed).as_quat()
    noise = Rotation.from_rotvec(rng.normal(scale=spread, size=(n * joints, 3)))
    q = (Rotation.from_quat(np.tile(centres, (n, 1))) * noise).as_quat().reshape(n, joints, 4)
    signs = rng.choice([-1.0, 1.0], size=(n, joints, 1))
    return q * signs


def scipy_features(q, means):
    """Rotation vectors of mean_j^-1 * q (scipy), joint-major."""
    n, j, _ = q.shape
    mu = Rotation.from_quat(np.broadcast_to(means, (n, j, 4)).reshape(-1, 4))
    return (mu.inv() * Rotation.from_quat(q.reshape(-1, 4))).as_rotvec().reshape(n, 3 * j)


def angle_between(a, b):
    """Rotation angle between quaternion arrays, sign-blind (scipy)."""
    return (Rotation.from_quat(a.reshape(-1, 4)).inv() * Rotation.from_quat(b.reshape(-1, 4))).magnitude()


def karcher_mean_reference(q_joint, iterations=200):
    """Karcher mean by plain gradient steps with scipy, started from scipy's Markley mean."""
    rots = Rotation.from_quat(q_joint)
    mean = rots.mean()
    for _ in range(iterations):
        step = (mean.inv() * rots).as_rotvec().mean(axis=0)
        mean = mean * Rotation.from_rotvec(step)
        if np.linalg.norm(step) < 1e-14:
            break
    return mean


def test_features_equal_scipy_rotvec_about_the_returned_means():
    q = random_takes()
    features, means = stylewarp.linearize(q)
    assert features.shape == (400, 18) and means.shape == (6, 4)
    np.testing.assert_allclose(features, scipy_features(q, means), atol=1e-12)


def test_means_are_karcher_means():
    q = random_takes(spread=0.8, seed=3)
    features, means = stylewarp.linearize(q)
    # The Karcher property: every joint's features average to zero.
    np.testing.assert_allclose(features.mean(axis=0), 0.0, atol=1e-12)
    for j in range(q.shape[1]):
        ref = karcher_mean_reference(q[:, j])
        assert (ref.inv() * Rotation.from_quat(means[j])).magnitude() < 1e-10
    assert np.all(means[:, 3] >= 0)


def test_given_means_reproduce_features_and_share_a_space():
    ref = random_takes(seed=1)
    other = random_takes(n=250, seed=2)
    _, means = stylewarp.linearize(ref)
    features, returned = stylewarp.linearize(other, means)
    np.testing.assert_array_equal(returned, means)
    np.testing.assert_allclose(features, scipy_features(other, means), atol=1e-12)


def test_round_trip_to_1e_9_rad():
    q = random_takes(spread=1.2, seed=4)
    features, means = stylewarp.linearize(q)
    back = stylewarp.delinearize(features, means)
    assert back.shape == q.shape
    assert angle_between(back, q).max() < 1e-9
    np.testing.assert_allclose(np.linalg.norm(back, axis=-1), 1.0, atol=1e-14)


def test_sign_flips_change_nothing():
    q = random_takes(seed=5)
    features, means = stylewarp.linearize(q)
    flipped_features, flipped_means = stylewarp.linearize(-q)
    np.testing.assert_allclose(flipped_features, features, atol=1e-13)
    np.testing.assert_allclose(flipped_means, means, atol=1e-13)
    with_flipped_means, _ = stylewarp.linearize(q, -means)
    np.testing.assert_allclose(with_flipped_means, features, atol=1e-13)


@pytest.mark.parametrize("angle", [0.0, 1e-10, 1e-6, 1.0, np.pi - 1e-7, np.pi])
def test_identity_tiny_and_near_pi_rotations(angle):
    axis = np.array([0.3, -0.8, 0.52])
    axis /= np.linalg.norm(axis)
    rot = Rotation.from_rotvec(axis * angle).as_quat()
    q = np.stack([np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)), np.tile(rot, (3, 1))], axis=1)  # (3, 2, 4)
    identity_means = np.tile([0.0, 0.0, 0.0, 1.0], (2, 1))
    features, _ = stylewarp.linearize(q, identity_means)
    assert np.all(np.isfinite(features))
    np.testing.assert_allclose(features[:, :3], 0.0, atol=0)
    expected = Rotation.from_quat(rot).as_rotvec()
    # Near pi the axis sign is ambiguous; compare rotations, and magnitudes exactly.
    np.testing.assert_allclose(np.linalg.norm(features[:, 3:], axis=1), angle, atol=1e-15 + 1e-15 * angle)
    if angle < 3.0:
        np.testing.assert_allclose(features[:, 3:], np.tile(expected, (3, 1)), rtol=1e-12, atol=1e-22)
    back = stylewarp.delinearize(features, identity_means)
    assert angle_between(back, q).max() < 1e-12
    # Fitted means: the constant joints have their rotation as mean and zero features.
    fitted, means = stylewarp.linearize(q)
    assert np.all(np.isfinite(fitted)) and np.abs(fitted).max() < 1e-12


def test_near_unit_quaternions_are_normalised():
    q = random_takes(n=50, seed=6)
    features, means = stylewarp.linearize(q)
    scaled, _ = stylewarp.linearize(q * 1.0005, means)
    np.testing.assert_allclose(scaled, features, atol=1e-13)


def test_accepts_lists_and_float32():
    q = random_takes(n=20, joints=2, seed=7)
    features, _ = stylewarp.linearize(q.tolist())
    f32, _ = stylewarp.linearize(q.astype(np.float32))
    np.testing.assert_allclose(f32, features, atol=1e-5)


def test_nan_names_frame_and_joint():
    q = random_takes(n=30, seed=8)
    q[12, 4, 2] = np.nan
    with pytest.raises(stylewarp.InvalidInputError, match=r"frame 12, joint 4 contains NaN"):
        stylewarp.linearize(q)


def test_non_unit_names_frame_and_joint():
    q = random_takes(n=30, seed=9)
    q[20, 1] *= 1.1
    with pytest.raises(ValueError, match=r"frame 20, joint 1 has norm 1\.1"):
        stylewarp.linearize(q)


@pytest.mark.parametrize(
    "shape, pattern",
    [((10, 3, 3), "shape"), ((10, 12), "shape"), ((0, 3, 4), "empty"), ((10, 0, 4), "empty")],
)
def test_wrong_shapes(shape, pattern):
    with pytest.raises(ValueError, match=pattern):
        stylewarp.linearize(np.ones(shape) * 0.5)


def test_bad_means():
    q = random_takes(n=10, joints=3, seed=10)
    _, means = stylewarp.linearize(q)
    with pytest.raises(ValueError, match=r"means must have shape \(n_joints, 4\) = \(3, 4\)"):
        stylewarp.linearize(q, means[:2])
    with pytest.raises(ValueError, match="means"):
        stylewarp.linearize(q, means[:, :3])
    with pytest.raises(ValueError, match="mean of joint 1"):
        stylewarp.linearize(q, means * np.array([[1.0], [2.0], [1.0]]))
    with pytest.raises(ValueError, match="mean of joint 0 contains NaN"):
        stylewarp.linearize(q, np.where(np.arange(3)[:, None] == 0, np.nan, means))


def test_delinearize_bad_inputs():
    q = random_takes(n=10, joints=3, seed=11)
    features, means = stylewarp.linearize(q)
    with pytest.raises(ValueError, match="3 columns per joint"):
        stylewarp.delinearize(features[:, :7], means)
    bad = features.copy()
    bad[3, 5] = np.inf
    with pytest.raises(ValueError, match="row 3, column 5"):
        stylewarp.delinearize(bad, means)
    with pytest.raises(ValueError, match="shape"):
        stylewarp.delinearize(features[0], means)
