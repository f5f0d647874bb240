//! Linearization of joint rotations (after Johnson's thesis, as Heloir et al. use it): each joint's unit
//! quaternions are mapped to rotation vectors about that joint's mean rotation, giving a Euclidean
//! `(n_frames, 3·n_joints)` feature matrix on which PCA and DTW work.
//!
//! Conventions: quaternions are `(x, y, z, w)`, scalar last, shape `(n_frames, n_joints, 4)`
//! (the layout of glam's `DQuat` and of scipy's `Rotation.as_quat()`); features are joint-major, columns
//! `3j..3j+3` holding the rotation vector (axis × full angle, as `Rotation.as_rotvec()`) of `μ_j⁻¹·q`, with `q`
//! flipped so that `⟨μ_j, q⟩ ≥ 0`. Everything is independent of the signs of the input quaternions.
//!
//! The same Karcher mean serves [`grouped_means`]: the means of many groups of rotations at once (the
//! averaging step of DTW barycenter averaging).
//!
//! ```
//! use ndarray::Array3;
//! use stylewarp::linearize::{delinearize, linearize};
//!
//! let mut q = Array3::<f64>::zeros((3, 2, 4));
//! for f in 0..3 {
//!     let half = 0.1 * f as f64;
//!     q[[f, 0, 3]] = 1.0; // joint 0: identity
//!     q[[f, 1, 2]] = half.sin(); // joint 1: rotations about z by 0, 0.2, 0.4 rad
//!     q[[f, 1, 3]] = half.cos();
//! }
//! let (features, means) = linearize(q.view(), None).unwrap();
//! assert_eq!(features.dim(), (3, 6));
//! assert!((features[[0, 5]] + 0.2).abs() < 1e-12); // the mean of joint 1 is the 0.2 rad rotation
//! let back = delinearize(features.view(), means.view()).unwrap();
//! assert!((&back - &q).iter().all(|d| d.abs() < 1e-12));
//! ```

mod grouped;
mod mean;
mod rotvec;
mod sym4;

use glam::{DQuat, DVec3};
use ndarray::{Array2, Array3, ArrayView2, ArrayView3, ArrayViewMut1, ArrayViewMut2, Axis, Zip};
use rayon::prelude::*;

pub use grouped::{grouped_means, GroupedMeans};
pub use mean::{KARCHER_MAX_ITERATIONS, KARCHER_TOLERANCE};
pub use rotvec::{exp_map, log_map};

use crate::control::try_zeros;
use crate::{Result, StylewarpError};

/// Quaternions whose norm differs from 1 by more than this are rejected; closer ones are normalised.
pub const UNIT_NORM_TOLERANCE: f64 = 1e-3;

/// Per-joint mean rotations `(n_joints, 4)` of `q` `(n_frames, n_joints, 4)`: Markley's eigenvector of
/// `Σ q qᵀ`, refined by Karcher iterations until the step is below [`KARCHER_TOLERANCE`] rad. Each mean is
/// canonicalised to `w ≥ 0`.
///
/// # Errors
/// Wrong shape, empty input, NaN or non-unit quaternions ([`StylewarpError::InvalidQuaternion`] names the
/// frame and joint), or a mean that does not converge ([`StylewarpError::NotConverged`]).
///
/// ```
/// use ndarray::array;
/// let q = array![[[0.0, 0.0, 0.0, 1.0]], [[0.0, 0.0, 0.5f64.sin(), 0.5f64.cos()]]];
/// let means = stylewarp::linearize::joint_means(q.view()).unwrap();
/// assert!((means[[0, 2]] - 0.25f64.sin()).abs() < 1e-12);
/// ```
pub fn joint_means(q: ArrayView3<f64>) -> Result<Array2<f64>> {
    linearize(q, None).map(|(_, means)| means)
}

/// Features `(n_frames, 3·n_joints)` of `q` `(n_frames, n_joints, 4)` and the means they are taken about.
///
/// With `means = None` the means are fitted on `q` ([`joint_means`]), so the features of every joint have
/// zero mean (to 1e-12 rad). With `means = Some(m)` (`(n_joints, 4)`, e.g. a reference take's means) they are
/// used as given (normalised), so that several takes share one feature space.
///
/// # Errors
/// As [`joint_means`]; means of the wrong shape, NaN or non-unit means.
pub fn linearize(
    q: ArrayView3<f64>,
    means: Option<ArrayView2<f64>>,
) -> Result<(Array2<f64>, Array2<f64>)> {
    let (n_frames, n_joints, width) = q.dim();
    if width != 4 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "quaternions must have shape (n_frames, n_joints, 4) with (x, y, z, w) last; got ({n_frames}, {n_joints}, {width})"
        )));
    }
    if n_frames == 0 || n_joints == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "quaternions",
        });
    }
    let fixed_means = means.map(|m| validate_means(m, n_joints)).transpose()?;
    let q = q.as_standard_layout();
    let flat = q.as_slice().expect("a standard-layout array is contiguous");
    validate_quaternions(flat, n_joints)?;

    let mut features = try_zeros(ndarray::Dim([n_frames, 3 * n_joints]), "the features")?;
    let mut out_means = Array2::<f64>::zeros((n_joints, 4));
    let per_joint = |(joint, (mut columns, mut mean_row)): (
        usize,
        (ArrayViewMut2<f64>, ArrayViewMut1<f64>),
    )| {
        let quats = joint_quaternions(flat, n_joints, joint);
        let (mean, logs) = match &fixed_means {
            Some(given) => (given[joint], mean::features_about(given[joint], &quats)),
            None => mean::karcher_mean(&quats, None, joint)?,
        };
        for (mut row, r) in columns.rows_mut().into_iter().zip(&logs) {
            row[0] = r.x;
            row[1] = r.y;
            row[2] = r.z;
        }
        mean_row.assign(&ndarray::aview1(&mean.to_array()));
        Ok(())
    };
    if n_frames * n_joints < PARALLEL_MIN_QUATERNIONS {
        features
            .axis_chunks_iter_mut(Axis(1), 3)
            .zip(out_means.axis_iter_mut(Axis(0)))
            .enumerate()
            .map(per_joint)
            .collect::<Result<Vec<()>>>()?;
    } else {
        features
            .axis_chunks_iter_mut(Axis(1), 3)
            .into_par_iter()
            .zip(out_means.axis_iter_mut(Axis(0)).into_par_iter())
            .enumerate()
            .map(per_joint)
            .collect::<Result<Vec<()>>>()?;
    }
    Ok((features, out_means))
}

/// Takes of fewer quaternions (a few hundred frames: well under a millisecond of work) are linearized on the
/// calling thread: handing them to the thread pool costs more than it saves, and on a busy machine waking a
/// worker can take milliseconds.
const PARALLEL_MIN_QUATERNIONS: usize = 1 << 14;

/// Quaternions `(n_frames, n_joints, 4)` from features `(n_frames, 3·n_joints)` and means `(n_joints, 4)`:
/// `q = μ_j · exp(r)`, the exact inverse of [`linearize`] up to the (irrelevant) sign of each quaternion.
///
/// # Errors
/// Empty or non-finite features, a column count that is not `3 · n_joints`, NaN or non-unit means.
pub fn delinearize(features: ArrayView2<f64>, means: ArrayView2<f64>) -> Result<Array3<f64>> {
    let (n_frames, n_cols) = features.dim();
    if n_frames == 0 || n_cols == 0 {
        return Err(StylewarpError::EmptyInput { what: "features" });
    }
    let n_joints = means.nrows();
    if n_cols != 3 * n_joints {
        return Err(StylewarpError::ShapeMismatch(format!(
            "features have {n_cols} columns but means have {n_joints} rows; features need 3 columns per joint \
             (3 × {n_joints} = {})",
            3 * n_joints
        )));
    }
    let means = validate_means(means, n_joints)?;
    if let Some(((row, col), _)) = features.indexed_iter().find(|(_, x)| !x.is_finite()) {
        return Err(StylewarpError::NonFinite {
            what: "features",
            row,
            col,
        });
    }
    let mut q = try_zeros(ndarray::Dim([n_frames, n_joints, 4]), "the quaternions")?;
    Zip::from(q.outer_iter_mut())
        .and(features.rows())
        .par_for_each(|mut frame, f| {
            for (joint, mean) in means.iter().enumerate() {
                let r = DVec3::new(f[3 * joint], f[3 * joint + 1], f[3 * joint + 2]);
                let out = (*mean * exp_map(r)).to_array();
                frame.row_mut(joint).assign(&ndarray::aview1(&out));
            }
        });
    Ok(q)
}

/// Checks every quaternion of the contiguous `(n_frames, n_joints, 4)` data, frame by frame, reporting the
/// first bad one.
fn validate_quaternions(flat: &[f64], n_joints: usize) -> Result<()> {
    for (k, c) in flat.chunks_exact(4).enumerate() {
        let norm_sq = c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3];
        // Written so that NaN fails the test.
        let is_unit = (norm_sq.sqrt() - 1.0).abs() <= UNIT_NORM_TOLERANCE;
        if !is_unit {
            return Err(StylewarpError::InvalidQuaternion {
                what: "quaternions",
                frame: k / n_joints,
                joint: k % n_joints,
                problem: describe_norm(c),
            });
        }
    }
    Ok(())
}

/// Why a quaternion fails the unit test, for the error message.
fn describe_norm(c: &[f64]) -> String {
    if c.iter().any(|x| !x.is_finite()) {
        format!("contains NaN or inf ({c:?})")
    } else {
        let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        format!("has norm {norm:.6} (allowed 1 ± {UNIT_NORM_TOLERANCE:e}; check the (x, y, z, w) order and units)")
    }
}

/// Validated, normalised means `(n_joints, 4)`.
fn validate_means(means: ArrayView2<f64>, n_joints: usize) -> Result<Vec<DQuat>> {
    if means.dim() != (n_joints, 4) {
        return Err(StylewarpError::ShapeMismatch(format!(
            "means must have shape (n_joints, 4) = ({n_joints}, 4) to match the data; got {:?}",
            means.shape()
        )));
    }
    means
        .rows()
        .into_iter()
        .enumerate()
        .map(|(joint, row)| {
            let c = [row[0], row[1], row[2], row[3]];
            let q = DQuat::from_array(c);
            let is_unit = (q.length() - 1.0).abs() <= UNIT_NORM_TOLERANCE;
            if !is_unit {
                return Err(StylewarpError::InvalidParameter {
                    name: "means",
                    reason: format!("the mean of joint {joint} {}", describe_norm(&c)),
                });
            }
            Ok(q.normalize())
        })
        .collect()
}

/// The normalised quaternions of one joint over all frames (already validated).
fn joint_quaternions(flat: &[f64], n_joints: usize, joint: usize) -> Vec<DQuat> {
    flat.chunks_exact(4 * n_joints)
        .map(|frame| {
            let c = &frame[4 * joint..4 * joint + 4];
            let q = DQuat::from_xyzw(c[0], c[1], c[2], c[3]);
            q * (1.0 / q.length())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    fn sample(n: usize, joints: usize) -> Array3<f64> {
        let mut q = Array3::zeros((n, joints, 4));
        for f in 0..n {
            for j in 0..joints {
                let t = f as f64 * 0.05 + j as f64;
                let r = DVec3::new(t.sin(), (0.5 * t).cos() - 0.3, 0.2 * j as f64)
                    * (0.2 + 0.1 * j as f64);
                let mut quat = DQuat::from_rotation_y(j as f64) * exp_map(r);
                if (f + j) % 2 == 1 {
                    quat = -quat;
                }
                q.slice_mut(ndarray::s![f, j, ..])
                    .assign(&ndarray::aview1(&quat.to_array()));
            }
        }
        q
    }

    #[test]
    fn round_trip_and_zero_mean_features() {
        let q = sample(200, 5);
        let (features, means) = linearize(q.view(), None).unwrap();
        let col_means = features.mean_axis(Axis(0)).unwrap();
        assert!(col_means.iter().all(|m| m.abs() < 1e-12), "{col_means}");
        let back = delinearize(features.view(), means.view()).unwrap();
        for (a, b) in back.outer_iter().zip(q.outer_iter()) {
            for (x, y) in a.rows().into_iter().zip(b.rows()) {
                assert!((x.dot(&y).abs() - 1.0).abs() < 1e-14);
            }
        }
        let (again, _) = linearize(q.view(), Some(means.view())).unwrap();
        assert!((&again - &features).iter().all(|d| d.abs() < 1e-15));
    }

    #[test]
    fn non_contiguous_input_is_handled() {
        let q = sample(50, 4);
        let reversed = q.slice(ndarray::s![..;-1, .., ..]);
        let (f1, _) = linearize(reversed, None).unwrap();
        let (f2, _) = linearize(reversed.to_owned().view(), None).unwrap();
        assert_eq!(f1, f2);
    }

    #[test]
    fn bad_inputs_are_named() {
        let mut q = sample(10, 3);
        q[[4, 2, 1]] = f64::NAN;
        match linearize(q.view(), None) {
            Err(StylewarpError::InvalidQuaternion {
                frame: 4, joint: 2, ..
            }) => {}
            other => panic!("{other:?}"),
        }
        let mut q = sample(10, 3);
        q[[7, 1, 3]] *= 1.01;
        let err = linearize(q.view(), None).unwrap_err();
        assert!(
            matches!(
                err,
                StylewarpError::InvalidQuaternion {
                    frame: 7,
                    joint: 1,
                    ..
                }
            ),
            "{err}"
        );
        let q = sample(10, 3);
        let bad_means = Array2::<f64>::zeros((2, 4));
        assert!(matches!(
            linearize(q.view(), Some(bad_means.view())),
            Err(StylewarpError::ShapeMismatch(_))
        ));
        let zero_means = Array2::<f64>::zeros((3, 4));
        assert!(matches!(
            linearize(q.view(), Some(zero_means.view())),
            Err(StylewarpError::InvalidParameter { name: "means", .. })
        ));
        assert!(linearize(Array3::<f64>::zeros((0, 3, 4)).view(), None).is_err());
        assert!(linearize(Array3::<f64>::zeros((2, 3, 3)).view(), None).is_err());
        let features = Array2::<f64>::zeros((4, 7));
        assert!(delinearize(features.view(), Array2::<f64>::zeros((2, 4)).view()).is_err());
    }
}
