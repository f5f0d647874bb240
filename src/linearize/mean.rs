//! Mean rotation of one joint: Markley's eigenvector of `Σ q qᵀ` as the start, then Karcher (Riemannian
//! centre of mass) iterations `μ ← μ·exp(step)` until the step is below [`KARCHER_TOLERANCE`].
//!
//! The step is the Riemannian Newton step `H⁻¹ Σ log(μ⁻¹ q)` (converges quadratically, usually in 2–3
//! passes), with the plain Karcher step `mean log(μ⁻¹ q)` as the fallback whenever the Hessian is poorly
//! conditioned (widely spread rotations); both have the same fixed point, the Karcher mean.

use glam::{DQuat, DVec3};

use super::rotvec::{exp_map, log_scale};
use super::sym4::{top_eigenvector, Mat4};
use crate::{Result, StylewarpError};

/// Karcher iterations stop once the step is shorter than this (radians).
pub const KARCHER_TOLERANCE: f64 = 1e-12;
/// Upper bound on Karcher iterations; reaching it raises [`StylewarpError::NotConverged`].
pub const KARCHER_MAX_ITERATIONS: usize = 200;
/// Newton steps are used while the Hessian (divided by n) has all Cholesky pivots above this value.
const NEWTON_MIN_PIVOT: f64 = 0.05;
/// Newton steps longer than this (radians) are replaced by the plain Karcher step.
const NEWTON_MAX_STEP: f64 = 0.5;
/// Below this `|v|` the Hessian weight `(1 − c)/s²` uses its series `1/3 + 2s²/15`.
const HESSIAN_SERIES_BELOW: f64 = 1e-3;

/// The weight of rotation `k`: `weights[k]`, or 1 without weights.
fn weight_of(weights: Option<&[f64]>, k: usize) -> f64 {
    weights.map_or(1.0, |w| w[k])
}

/// Markley's mean: the unit eigenvector of `Σ wₖ qₖ qₖᵀ` (`wₖ = 1` without weights) with the largest
/// eigenvalue, canonicalised to `w ≥ 0`.
pub(crate) fn markley_mean(quats: &[DQuat], weights: Option<&[f64]>) -> DQuat {
    let mut m: Mat4 = [[0.0; 4]; 4];
    for (k, q) in quats.iter().enumerate() {
        let c = q.to_array();
        let weight = weight_of(weights, k);
        for (row, &cr) in m.iter_mut().zip(&c) {
            for (cell, &ck) in row.iter_mut().zip(&c) {
                *cell += weight * cr * ck;
            }
        }
    }
    canonical(DQuat::from_array(top_eigenvector(m)).normalize())
}

/// `q` or `-q`, whichever has `w ≥ 0`.
pub(crate) fn canonical(q: DQuat) -> DQuat {
    if q.w < 0.0 {
        -q
    } else {
        q
    }
}

/// Rotation vectors of `mean⁻¹·q` (each flipped to the hemisphere of `mean`) written into `out`; returns
/// their weighted sum and the weighted Riemannian Hessian `Σ wₖ [û ûᵀ + c (I − û ûᵀ)]`,
/// `c = (θ/2)·cot(θ/2)`, as 6 upper entries (xx, xy, xz, yy, yz, zz); `wₖ = 1` without weights.
fn logs_about(
    mean: DQuat,
    quats: &[DQuat],
    weights: Option<&[f64]>,
    out: &mut [DVec3],
    with_hessian: bool,
) -> (DVec3, [f64; 6]) {
    let inv = mean.conjugate();
    let mut sum = DVec3::ZERO;
    let mut h = [0.0; 6];
    for (k, (q, r)) in quats.iter().zip(out.iter_mut()).enumerate() {
        let p = canonical(inv * *q);
        let v = DVec3::new(p.x, p.y, p.z);
        let s = v.length();
        let scale = log_scale(s, p.w);
        *r = v * scale;
        let weight = weight_of(weights, k);
        sum += *r * weight;
        if with_hessian {
            // c = h·cot(h) with h = θ/2 = scale·s/2 and cot(h) = w/s.
            let c = 0.5 * scale * p.w;
            let radial = if s < HESSIAN_SERIES_BELOW {
                1.0 / 3.0 + 2.0 * s * s / 15.0
            } else {
                (1.0 - c) / (s * s)
            };
            h[0] += weight * (c + radial * v.x * v.x);
            h[1] += weight * radial * v.x * v.y;
            h[2] += weight * radial * v.x * v.z;
            h[3] += weight * (c + radial * v.y * v.y);
            h[4] += weight * radial * v.y * v.z;
            h[5] += weight * (c + radial * v.z * v.z);
        }
    }
    (sum, h)
}

/// Rotation vectors of `mean⁻¹·q` for every `q` (hemisphere-flipped), the features about a fixed mean.
pub(crate) fn features_about(mean: DQuat, quats: &[DQuat]) -> Vec<DVec3> {
    let mut out = vec![DVec3::ZERO; quats.len()];
    logs_about(mean, quats, None, &mut out, false);
    out
}

/// Solves `H x = b` for the symmetric 3×3 `H` (6 upper entries) by Cholesky; `None` if a pivot of `H` is
/// below `min_pivot`.
fn cholesky_solve(h: [f64; 6], b: DVec3, min_pivot: f64) -> Option<DVec3> {
    let [a00, a01, a02, a11, a12, a22] = h;
    let l00 = a00;
    if l00.is_nan() || l00 <= min_pivot {
        return None;
    }
    let l00 = l00.sqrt();
    let l10 = a01 / l00;
    let l20 = a02 / l00;
    let d1 = a11 - l10 * l10;
    if d1.is_nan() || d1 <= min_pivot {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (a12 - l20 * l10) / l11;
    let d2 = a22 - l20 * l20 - l21 * l21;
    if d2.is_nan() || d2 <= min_pivot {
        return None;
    }
    let l22 = d2.sqrt();
    let y0 = b.x / l00;
    let y1 = (b.y - l10 * y0) / l11;
    let y2 = (b.z - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    Some(DVec3::new(x0, x1, x2))
}

/// Karcher mean of `quats` (sign-blind, canonicalised to `w ≥ 0`) and the features about it: the rotation
/// minimising `Σ wₖ θ(μ, qₖ)²`, with `weights` `wₖ ≥ 0` (one per rotation, positive sum) or equal weights.
///
/// The features are those of the final pass, computed at the returned mean, so their weighted mean is the
/// last (sub-tolerance) Karcher step: below 1e-12 rad. `joint` only names the joint in the error.
pub(crate) fn karcher_mean(
    quats: &[DQuat],
    weights: Option<&[f64]>,
    joint: usize,
) -> Result<(DQuat, Vec<DVec3>)> {
    let n = weights.map_or(quats.len() as f64, |w| w.iter().sum());
    let mut mean = markley_mean(quats, weights);
    let mut logs = vec![DVec3::ZERO; quats.len()];
    let mut last_step = f64::INFINITY;
    for _ in 0..KARCHER_MAX_ITERATIONS {
        let (sum, h) = logs_about(mean, quats, weights, &mut logs, true);
        let gradient_step = sum / n;
        let h_mean = h.map(|x| x / n);
        let step = match cholesky_solve(h_mean, gradient_step, NEWTON_MIN_PIVOT) {
            Some(newton) if newton.length() <= NEWTON_MAX_STEP => newton,
            _ => gradient_step,
        };
        last_step = step.length();
        if last_step < KARCHER_TOLERANCE && gradient_step.length() < KARCHER_TOLERANCE {
            return Ok((mean, logs));
        }
        mean = canonical((mean * exp_map(step)).normalize());
    }
    Err(StylewarpError::NotConverged {
        what: format!("the mean rotation of joint {joint}"),
        iterations: KARCHER_MAX_ITERATIONS,
        last_step,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spread_sample(centre: DQuat, spread: f64, n: usize) -> Vec<DQuat> {
        // Deterministic, asymmetric cloud of rotations about `centre`.
        (0..n)
            .map(|i| {
                let t = i as f64;
                let r = DVec3::new(
                    (0.7 * t).sin(),
                    (1.3 * t + 0.2).cos(),
                    (0.37 * t).sin() * (0.11 * t).cos(),
                );
                centre * exp_map(r * spread + DVec3::new(0.05, 0.0, 0.0) * spread * (t / n as f64))
            })
            .collect()
    }

    #[test]
    fn karcher_mean_zeroes_the_mean_log() {
        for spread in [0.0, 1e-8, 0.1, 0.6, 1.2] {
            let quats = spread_sample(
                DQuat::from_rotation_y(2.0) * DQuat::from_rotation_x(-0.4),
                spread,
                301,
            );
            let (mean, logs) = karcher_mean(&quats, None, 0).unwrap();
            let avg = logs.iter().copied().sum::<DVec3>() / logs.len() as f64;
            assert!(avg.length() < 1e-12, "spread {spread}: {avg}");
            // Gradient check made independently of the stored logs.
            let fresh =
                features_about(mean, &quats).into_iter().sum::<DVec3>() / quats.len() as f64;
            assert!(fresh.length() < 1e-12);
            assert!(mean.w >= 0.0 && (mean.length() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn mean_is_sign_blind() {
        let quats = spread_sample(DQuat::from_rotation_z(-1.0), 0.4, 100);
        let flipped: Vec<DQuat> = quats
            .iter()
            .enumerate()
            .map(|(i, q)| if i % 3 == 0 { -*q } else { *q })
            .collect();
        let (a, fa) = karcher_mean(&quats, None, 0).unwrap();
        let (b, fb) = karcher_mean(&flipped, None, 0).unwrap();
        assert!((a - b).length() < 1e-14);
        for (x, y) in fa.iter().zip(&fb) {
            assert!((*x - *y).length() < 1e-13);
        }
    }

    #[test]
    fn weighted_mean_about_one_axis_is_the_weighted_mean_angle() {
        // Rotations about one axis: the weighted Karcher mean is the weighted mean angle (no wrap below π).
        let angles = [0.1, 0.9, -0.4, 1.3];
        let weights = [0.1, 0.4, 0.2, 0.3];
        let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
        let quats: Vec<DQuat> = angles
            .iter()
            .map(|&a| DQuat::from_axis_angle(axis, a))
            .collect();
        let (mean, _) = karcher_mean(&quats, Some(&weights), 0).unwrap();
        let expected: f64 = angles.iter().zip(&weights).map(|(a, w)| a * w).sum();
        assert!((mean - DQuat::from_axis_angle(axis, expected)).length() < 1e-12);
        // A rotation of weight 0 changes nothing; weights need not sum to 1.
        let (alone, _) = karcher_mean(&quats[..2], Some(&[0.0, 2.0]), 0).unwrap();
        assert!((alone - canonical(quats[1])).length() < 1e-14);
        // Equal weights are the unweighted mean.
        let (equal, _) = karcher_mean(&quats, Some(&[0.5; 4]), 0).unwrap();
        let (plain, _) = karcher_mean(&quats, None, 0).unwrap();
        assert!((equal - plain).length() < 1e-14);
    }

    #[test]
    fn markley_mean_of_one_rotation_is_itself() {
        let q = DQuat::from_rotation_x(0.9);
        let m = markley_mean(&[q, -q], None);
        assert!((m - q).length() < 1e-14);
    }

    #[test]
    fn cholesky_solves_and_rejects() {
        let h = [4.0, 1.0, 0.5, 3.0, 0.2, 2.0];
        let x = DVec3::new(0.3, -1.0, 2.0);
        let b = DVec3::new(
            h[0] * x.x + h[1] * x.y + h[2] * x.z,
            h[1] * x.x + h[3] * x.y + h[4] * x.z,
            h[2] * x.x + h[4] * x.y + h[5] * x.z,
        );
        assert!((cholesky_solve(h, b, 0.0).unwrap() - x).length() < 1e-14);
        assert!(cholesky_solve([1.0, 0.0, 0.0, 1.0, 0.0, 0.0], b, 0.05).is_none());
    }
}
