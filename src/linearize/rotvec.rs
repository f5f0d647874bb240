//! Rotation vectors (axis × full angle, as scipy's `Rotation.as_rotvec`) ↔ unit quaternions: the log and exp
//! maps of SO(3), with series expansions where the closed forms divide by a vanishing angle.

use glam::{DQuat, DVec3};

/// Below this ratio `|v| / w` the log map uses the Taylor series of `atan(x) / x` (next term below 1e-24).
const LOG_SERIES_BELOW: f64 = 1e-4;
/// Below this angle (rad) the exp map uses the Taylor series of `sin(θ/2) / θ` (next term below 1e-27).
const EXP_SERIES_BELOW: f64 = 1e-4;

/// Rotation vector of the unit quaternion `q` (axis × angle, angle in `[0, π]`).
///
/// `q` and `-q` give the same result: the quaternion is first flipped to `w ≥ 0`. The angle is
/// `θ = 2·atan2(|v|, w)`, which stays accurate for tiny and near-π rotations.
///
/// ```
/// use glam::{DQuat, DVec3};
/// let r = stylewarp::linearize::log_map(DQuat::from_rotation_z(0.5));
/// assert!((r - DVec3::new(0.0, 0.0, 0.5)).length() < 1e-15);
/// ```
#[inline]
pub fn log_map(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    v * log_scale(v.length(), q.w)
}

/// `θ / |v|` for a unit quaternion with vector part of length `s` and scalar part `w ≥ 0`.
#[inline]
pub(crate) fn log_scale(s: f64, w: f64) -> f64 {
    if s < LOG_SERIES_BELOW * w {
        // θ/s = 2·atan(x)/(x·w) with x = s/w: atan(x)/x = 1 − x²/3 + x⁴/5 − …
        let x2 = (s / w) * (s / w);
        2.0 / w * (1.0 - x2 / 3.0 + x2 * x2 / 5.0)
    } else {
        2.0 * s.atan2(w) / s
    }
}

/// Unit quaternion of the rotation vector `r` (the inverse of [`log_map`] up to sign).
///
/// ```
/// use glam::DVec3;
/// let q = stylewarp::linearize::exp_map(DVec3::new(0.0, 0.0, 0.5));
/// assert!((q.z - 0.25f64.sin()).abs() < 1e-15 && (q.w - 0.25f64.cos()).abs() < 1e-15);
/// ```
#[inline]
pub fn exp_map(r: DVec3) -> DQuat {
    let theta = r.length();
    if theta.is_infinite() && r.is_finite() {
        return exp_map_huge(r);
    }
    let half = 0.5 * theta;
    let (sin_half, cos_half) = half.sin_cos();
    let scale = if theta < EXP_SERIES_BELOW {
        // sin(θ/2)/θ = 1/2 − θ²/48 + θ⁴/3840 − …
        let t2 = theta * theta;
        0.5 - t2 / 48.0 + t2 * t2 / 3840.0
    } else {
        sin_half / theta
    };
    let v = r * scale;
    DQuat::from_xyzw(v.x, v.y, v.z, cos_half)
}

/// [`exp_map`] of a finite rotation vector whose length overflows f64 (components near 1e154 or more): the
/// length is taken of `r / max|r_k|` and the half angle formed as `(max|r_k| / 2) · |r / max|r_k||`, which
/// stays finite; `sin_cos` reduces the (exactly represented) half angle modulo 2π.
#[cold]
fn exp_map_huge(r: DVec3) -> DQuat {
    let s = r.abs().max_element();
    let u = r / s;
    let len = u.length();
    let half = (0.5 * s) * len;
    let (sin_half, cos_half) = half.sin_cos();
    let v = u * (sin_half / len);
    DQuat::from_xyzw(v.x, v.y, v.z, cos_half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_rotation_vectors_give_unit_quaternions() {
        for r in [
            DVec3::new(1e300, 0.0, 0.0),
            DVec3::new(1e300, -1e300, 3e299),
            DVec3::splat(f64::MAX),
        ] {
            let q = exp_map(r);
            assert!(
                q.is_finite() && (q.length() - 1.0).abs() < 1e-12,
                "{r}: {q}"
            );
            // The axis is kept: the vector part is parallel to r.
            let v = DVec3::new(q.x, q.y, q.z);
            assert!(
                v.cross(r / r.abs().max_element()).length() < 1e-12,
                "{r}: {q}"
            );
        }
        // Along x the angle is exactly 1e300 rad: the half angle's sine and cosine (libm reduces modulo 2π).
        let q = exp_map(DVec3::new(1e300, 0.0, 0.0));
        let (s, c) = (5e299f64).sin_cos();
        assert!((q.x - s).abs() < 1e-15 && (q.w - c).abs() < 1e-15, "{q}");
    }

    #[test]
    fn log_of_identity_is_zero() {
        assert_eq!(log_map(DQuat::IDENTITY), DVec3::ZERO);
        assert_eq!(log_map(-DQuat::IDENTITY), DVec3::ZERO);
        assert_eq!(exp_map(DVec3::ZERO), DQuat::IDENTITY);
    }

    #[test]
    fn log_matches_axis_angle_over_the_whole_range() {
        let axis = DVec3::new(1.0, -2.0, 0.5).normalize();
        for &angle in &[
            1e-12,
            1e-9,
            1e-5,
            1e-4,
            2e-4,
            0.3,
            1.0,
            2.5,
            3.0,
            std::f64::consts::PI - 1e-9,
        ] {
            let q = DQuat::from_axis_angle(axis, angle);
            for q in [q, -q] {
                let r = log_map(q);
                assert!(
                    (r - axis * angle).length() <= 1e-15 * angle.max(1.0),
                    "angle {angle}: {r}"
                );
                let back = exp_map(r);
                assert!(back.dot(q).abs() > 1.0 - 1e-15, "angle {angle}");
            }
        }
    }

    #[test]
    fn series_and_closed_forms_agree_at_the_switch() {
        for &theta in &[0.99e-4, 1.01e-4] {
            let r = DVec3::new(0.0, theta, 0.0);
            let q = exp_map(r);
            assert!((q.y - (0.5 * theta).sin()).abs() < 1e-15 * theta);
            assert!((log_map(q) - r).length() < 1e-15 * theta);
        }
    }
}
