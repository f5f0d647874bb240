//! Resampling a take at fractional frames (`stylewarp.warp.warp_motion`): per joint, the slerp of the two
//! rotations bracketing each time (shorter arc) and the linear interpolation of the translations.
//!
//! The formulas are those of `stylewarp._quaternion` (`interpolation_brackets`, `slerp`, `normalize`,
//! `lerp_at`) and of `stylewarp.motion.normalized_quaternions`, term by term, so the results are the same
//! bits — with one exception kept outside: the angle `θ = arccos(|dot|)` is computed by the caller with
//! numpy's `arccos` (whose vectorised implementation differs from the C library's in the last bit), between
//! [`bracket_dots`] and [`warp_frames`].

use ndarray::{Array2, Array3, ArrayView1, ArrayView2, ArrayView3};

use crate::control::try_vec;
use crate::velocity::pairwise_sum;
use crate::{Result, StylewarpError};

/// Below this angle (radians on the unit 4-sphere) slerp is a normalised lerp (`_quaternion._SMALL_ANGLE`).
const SMALL_ANGLE: f64 = 1e-6;

/// The rescaling threshold of `normalized_quaternions`: norms further than this from 1 are divided out.
const RESCALE_ABOVE: f64 = 4.0 * f64::EPSILON;

/// The lower frame `k`, the upper frame and the fraction `u = t − k` of each time, as
/// `interpolation_brackets` (`k = ⌊t⌋` clipped to `[0, m − 2]`; one frame gives `k = 0`, `u = 0`).
fn brackets(times: ArrayView1<f64>, m: usize) -> Result<Vec<(usize, usize, f64)>> {
    if m == 0 {
        return Err(StylewarpError::EmptyInput { what: "the take" });
    }
    let last = (m - 1) as f64;
    times
        .iter()
        .map(|&t| {
            if !(t >= 0.0 && t <= last) {
                return Err(StylewarpError::InvalidParameter {
                    name: "times",
                    reason: format!("{t} is not a fractional frame in [0, {last}]"),
                });
            }
            if m == 1 {
                return Ok((0, 0, 0.0));
            }
            let k = (t.floor() as usize).min(m - 2);
            Ok((k, (k + 1).min(m - 1), t - k as f64))
        })
        .collect()
}

/// The 4-vector at `q[frame, joint]`.
#[inline]
fn quat(q: &ArrayView3<f64>, frame: usize, joint: usize) -> [f64; 4] {
    [0, 1, 2, 3].map(|c| q[[frame, joint, c]])
}

/// `Σ a·b` of two 4-vectors as numpy sums the last axis (`np.sum(q0 * q1, axis=-1)`).
#[inline]
fn dot4(a: [f64; 4], b: [f64; 4]) -> f64 {
    pairwise_sum(&[a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]])
}

/// The dot products `(n, J)` of the rotations bracketing each of the `times` `(n,)` (fractional frames of
/// the take whose rotations are `quaternions` `(m, J, 4)`): what the caller takes `θ = arccos(|dot|)` of.
///
/// # Errors
/// [`StylewarpError::EmptyInput`] for a take without frames; [`StylewarpError::InvalidParameter`] for a
/// time outside `[0, m − 1]` or not finite; [`StylewarpError::ShapeMismatch`] for rotations not `(m, J, 4)`.
pub fn bracket_dots(quaternions: ArrayView3<f64>, times: ArrayView1<f64>) -> Result<Array2<f64>> {
    let (m, n_joints, four) = quaternions.dim();
    if four != 4 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "quaternions must be (m, J, 4); got {:?}",
            quaternions.shape()
        )));
    }
    let cells = brackets(times, m)?;
    let mut dots = try_vec(cells.len() * n_joints, 0.0, "the bracket dot products")?;
    for (row, &(k, upper, _)) in dots.chunks_mut(n_joints.max(1)).zip(&cells) {
        for (j, d) in row.iter_mut().enumerate() {
            *d = dot4(quat(&quaternions, k, j), quat(&quaternions, upper, j));
        }
    }
    Array2::from_shape_vec((cells.len(), n_joints), dots)
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))
}

/// The take resampled at `times` `(n,)`: rotations `(n, J, 4)` slerped between the bracketing frames of
/// `quaternions` `(m, J, 4)` along the shorter arc and normalised (then divided by their norm once more where
/// it is still further than 4 ε from 1, as a Motion's check does), translations `(n, J, 3)` interpolated
/// linearly between those of `positions` `(m, J, 3)`. `dots` are [`bracket_dots`], `theta` `(n, J)` their
/// `arccos(min(|dot|, 1))`.
///
/// # Errors
/// Those of [`bracket_dots`]; [`StylewarpError::ShapeMismatch`] when the arrays do not fit together;
/// [`StylewarpError::InvalidQuaternion`] where a slerp is not finite (non-finite input).
pub fn warp_frames(
    quaternions: ArrayView3<f64>,
    positions: ArrayView3<f64>,
    times: ArrayView1<f64>,
    dots: ArrayView2<f64>,
    theta: ArrayView2<f64>,
) -> Result<(Array3<f64>, Array3<f64>)> {
    let (m, n_joints, four) = quaternions.dim();
    let n = times.len();
    if four != 4
        || positions.dim() != (m, n_joints, 3)
        || dots.dim() != (n, n_joints)
        || theta.dim() != (n, n_joints)
    {
        return Err(StylewarpError::ShapeMismatch(format!(
            "quaternions {:?}, positions {:?}, {n} times, dots {:?} and angles {:?} do not fit (m, J, 4), \
             (m, J, 3), (n, J), (n, J)",
            quaternions.shape(),
            positions.shape(),
            dots.shape(),
            theta.shape()
        )));
    }
    let cells = brackets(times, m)?;
    let mut out_q = try_vec(n * n_joints * 4, 0.0, "the warped rotations")?;
    let mut out_p = try_vec(n * n_joints * 3, 0.0, "the warped translations")?;
    for (i, &(k, upper, u)) in cells.iter().enumerate() {
        for j in 0..n_joints {
            let q0 = quat(&quaternions, k, j);
            let mut q1 = quat(&quaternions, upper, j);
            if dots[[i, j]] < 0.0 {
                q1 = q1.map(|v| -v);
            }
            let angle = theta[[i, j]];
            let (w0, w1) = if angle < SMALL_ANGLE {
                (1.0 - u, u)
            } else {
                let sin_theta = angle.sin();
                (
                    ((1.0 - u) * angle).sin() / sin_theta,
                    (u * angle).sin() / sin_theta,
                )
            };
            let mixed = [0, 1, 2, 3].map(|c| w0 * q0[c] + w1 * q1[c]);
            let norm = dot4(mixed, mixed).sqrt();
            let mut unit = mixed.map(|v| v / norm);
            let again = dot4(unit, unit).sqrt();
            if (again - 1.0).abs().is_nan() || (again - 1.0).abs() > 1e-3 {
                // only from non-finite input (a take's rotations are unit): a Motion would refuse it
                return Err(StylewarpError::InvalidQuaternion {
                    what: "the warped rotations",
                    frame: i,
                    joint: j,
                    problem: format!("has norm {again} after the slerp (non-finite input?)"),
                });
            }
            if (again - 1.0).abs() > RESCALE_ABOVE {
                unit = unit.map(|v| v / again);
            }
            out_q[(i * n_joints + j) * 4..][..4].copy_from_slice(&unit);
            for c in 0..3 {
                out_p[(i * n_joints + j) * 3 + c] =
                    (1.0 - u) * positions[[k, j, c]] + u * positions[[upper, j, c]];
            }
        }
    }
    let shape = |c| (n, n_joints, c);
    Ok((
        Array3::from_shape_vec(shape(4), out_q)
            .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?,
        Array3::from_shape_vec(shape(3), out_p)
            .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array1};

    /// The rotation by `angle` about z, scalar last.
    fn about_z(angle: f64) -> [f64; 4] {
        [0.0, 0.0, (angle / 2.0).sin(), (angle / 2.0).cos()]
    }

    #[test]
    fn slerp_halfway_between_two_turns_is_the_middle_turn_and_translations_are_lerped() {
        let q = Array3::from_shape_fn((3, 1, 4), |(f, _, c)| about_z(0.4 * f as f64)[c]);
        let p = Array3::from_shape_fn((3, 1, 3), |(f, _, c)| (f * 10 + c) as f64);
        let times = array![0.0, 0.5, 1.25, 2.0];
        let dots = bracket_dots(q.view(), times.view()).unwrap();
        let theta = dots.mapv(|d| d.abs().min(1.0).acos());
        let (wq, wp) =
            warp_frames(q.view(), p.view(), times.view(), dots.view(), theta.view()).unwrap();
        for (i, &t) in times.iter().enumerate() {
            let want = about_z(0.4 * t);
            for c in 0..4 {
                assert!((wq[[i, 0, c]] - want[c]).abs() < 1e-12, "{t} {c}");
            }
            assert!((wp[[i, 0, 1]] - (10.0 * t + 1.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn the_shorter_arc_is_taken_and_bad_times_are_refused() {
        // -q is the same rotation: the slerp does not swing the long way round
        let q = Array3::from_shape_fn((2, 1, 4), |(f, _, c)| {
            let r = about_z(0.2 * f as f64)[c];
            if f == 1 {
                -r
            } else {
                r
            }
        });
        let p = Array3::zeros((2, 1, 3));
        let times = array![0.5];
        let dots = bracket_dots(q.view(), times.view()).unwrap();
        assert!(dots[[0, 0]] < 0.0);
        let theta = dots.mapv(|d| d.abs().min(1.0).acos());
        let (wq, _) =
            warp_frames(q.view(), p.view(), times.view(), dots.view(), theta.view()).unwrap();
        let want = about_z(0.1);
        let sign = wq[[0, 0, 3]].signum();
        for c in 0..4 {
            assert!((sign * wq[[0, 0, c]] - want[c]).abs() < 1e-12);
        }
        for bad in [-0.1, 1.5, f64::NAN] {
            assert!(bracket_dots(q.view(), Array1::from(vec![bad]).view()).is_err());
        }
        assert!(bracket_dots(Array3::zeros((0, 1, 4)).view(), times.view()).is_err());
        let one = Array3::from_shape_fn((1, 1, 4), |(_, _, c)| about_z(0.3)[c]);
        let zero = array![0.0];
        let dots = bracket_dots(one.view(), zero.view()).unwrap();
        let theta = dots.mapv(|d| d.abs().min(1.0).acos());
        let (wq, _) = warp_frames(
            one.view(),
            Array3::zeros((1, 1, 3)).view(),
            zero.view(),
            dots.view(),
            theta.view(),
        )
        .unwrap();
        assert!((wq[[0, 0, 2]] - about_z(0.3)[2]).abs() < 1e-15);
        assert!(warp_frames(q.view(), p.view(), times.view(), dots.view(), theta.view()).is_ok());
        let wrong = Array2::zeros((2, 1));
        assert!(warp_frames(q.view(), p.view(), times.view(), wrong.view(), theta.view()).is_err());
    }
}
