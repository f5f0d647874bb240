//! Karcher means of many groups of joint rotations at once: the averaging step of DTW barycenter averaging
//! (`stylewarp.average_motion`), where group `g` holds every frame of every take that the alignments match to
//! frame `g` of the average.
//!
//! The rotations of all takes are given stacked, `(n_rows, n_joints, 4)`, with a list of `(group, row)`
//! matches (a row may appear in several groups, a group holds any number of rows). Each joint of each group
//! gets the sign-blind Karcher mean of its rotations ([`super::mean::karcher_mean`], as [`super::joint_means`])
//! and the spread of those rotations about it: their mean geodesic distance (the angle of `μ⁻¹·q`, radians).
//! Groups run in parallel (rayon).

use glam::DQuat;
use ndarray::{Array2, Array3, ArrayView1, ArrayView2, ArrayView3, Axis};
use rayon::prelude::*;

use super::{mean, validate_quaternions};
use crate::{Result, StylewarpError};

/// Per-group mean rotations `(n_groups, n_joints, 4)` (each `w ≥ 0`) and spreads `(n_groups, n_joints)`.
pub type GroupedMeans = (Array3<f64>, Array2<f64>);

/// The Karcher mean rotation of every joint over the rows matched to each group, and the mean geodesic
/// distance (radians) of those rotations to it.
///
/// `q`: `(n_rows, n_joints, 4)` unit quaternions, scalar last (signs do not matter; near-unit ones are
/// normalised). `matches`: `(n_matches, 2)` pairs `(group, row)`, `group < n_groups`, `row < n_rows`; every
/// group needs at least one match. `weights`: one finite weight `≥ 0` per match (a group's weights must not
/// all be 0), or `None` for equal weights; a group's mean is then the weighted Karcher mean (the rotation
/// minimising `Σ wₖ θ²`) and its spread the weighted mean distance. A row matched twice to one group counts
/// twice.
///
/// # Errors
/// Wrong shapes, empty input, bad quaternions ([`StylewarpError::InvalidQuaternion`]), a match out of range or
/// a group with no match ([`StylewarpError::InvalidParameter`] named `matches`), a mean that does not converge
/// ([`StylewarpError::NotConverged`], naming the group and the joint).
///
/// ```
/// use ndarray::{array, Array3};
/// use stylewarp::linearize::grouped_means;
///
/// // One joint; rows: identity, 0.4 rad about z, 0.2 rad about z.
/// let mut q = Array3::<f64>::zeros((3, 1, 4));
/// for (row, angle) in [0.0f64, 0.4, 0.2].into_iter().enumerate() {
///     q[[row, 0, 2]] = (angle / 2.0).sin();
///     q[[row, 0, 3]] = (angle / 2.0).cos();
/// }
/// // Group 0 = rows 0 and 1, group 1 = row 2.
/// let matches = array![[0i64, 0], [0, 1], [1, 2]];
/// let (means, spread) = grouped_means(q.view(), matches.view(), 2, None).unwrap();
/// assert!((means[[0, 0, 2]] - 0.1f64.sin()).abs() < 1e-12); // 0.2 rad about z
/// assert!((spread[[0, 0]] - 0.2).abs() < 1e-12 && spread[[1, 0]].abs() < 1e-12);
/// // Weights 3 : 1 on rows 0 and 1: 0.1 rad about z.
/// let weights = array![3.0, 1.0, 1.0];
/// let (means, _) = grouped_means(q.view(), matches.view(), 2, Some(weights.view())).unwrap();
/// assert!((means[[0, 0, 2]] - 0.05f64.sin()).abs() < 1e-12);
/// ```
pub fn grouped_means(
    q: ArrayView3<f64>,
    matches: ArrayView2<i64>,
    n_groups: usize,
    weights: Option<ArrayView1<f64>>,
) -> Result<GroupedMeans> {
    let (n_rows, n_joints, width) = q.dim();
    if width != 4 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "quaternions must have shape (n_rows, n_joints, 4) with (x, y, z, w) last; got ({n_rows}, {n_joints}, {width})"
        )));
    }
    if n_rows == 0 || n_joints == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "quaternions",
        });
    }
    if n_groups == 0 {
        return Err(StylewarpError::InvalidParameter {
            name: "n_groups",
            reason: "needs at least one group".into(),
        });
    }
    if matches.ncols() != 2 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "matches must have shape (n_matches, 2), pairs (group, row); got {:?}",
            matches.shape()
        )));
    }
    // Every group needs a match: more groups than matches is refused before anything is allocated for them.
    if n_groups > matches.nrows() {
        return Err(StylewarpError::InvalidParameter {
            name: "n_groups",
            reason: format!(
                "{n_groups} groups but only {} matches; every group needs at least one matched row",
                matches.nrows()
            ),
        });
    }
    let q = q.as_standard_layout();
    let flat = q.as_slice().expect("a standard-layout array is contiguous");
    validate_quaternions(flat, n_joints)?;
    let members = group_rows(matches, n_groups, n_rows)?;
    let member_weights = match weights {
        Some(w) => Some(group_weights(matches, w, n_groups)?),
        None => None,
    };

    let mut means = Array3::<f64>::zeros((n_groups, n_joints, 4));
    let mut spread = Array2::<f64>::zeros((n_groups, n_joints));
    means
        .axis_iter_mut(Axis(0))
        .into_par_iter()
        .zip(spread.axis_iter_mut(Axis(0)).into_par_iter())
        .zip(members.par_iter())
        .enumerate()
        .map(|(group, ((mut mean_rows, mut spread_row), rows))| {
            let weights = member_weights.as_ref().map(|w| w[group].as_slice());
            let mut quats = Vec::with_capacity(rows.len());
            for joint in 0..n_joints {
                quats.clear();
                quats.extend(rows.iter().map(|&row| {
                    let c = &flat[4 * (row * n_joints + joint)..][..4];
                    let q = DQuat::from_xyzw(c[0], c[1], c[2], c[3]);
                    q * (1.0 / q.length())
                }));
                let (mu, logs) =
                    mean::karcher_mean(&quats, weights, joint).map_err(|err| match err {
                        StylewarpError::NotConverged {
                            what,
                            iterations,
                            last_step,
                        } => StylewarpError::NotConverged {
                            what: format!("{what} in group {group}"),
                            iterations,
                            last_step,
                        },
                        other => other,
                    })?;
                mean_rows
                    .row_mut(joint)
                    .assign(&ndarray::aview1(&mu.to_array()));
                spread_row[joint] = match weights {
                    Some(w) => {
                        logs.iter().zip(w).map(|(r, w)| w * r.length()).sum::<f64>()
                            / w.iter().sum::<f64>()
                    }
                    None => logs.iter().map(|r| r.length()).sum::<f64>() / logs.len() as f64,
                };
            }
            Ok(())
        })
        .collect::<Result<Vec<()>>>()?;
    Ok((means, spread))
}

/// The rows of each group (counting sort of the matches), checking ranges and that no group is empty.
fn group_rows(matches: ArrayView2<i64>, n_groups: usize, n_rows: usize) -> Result<Vec<Vec<usize>>> {
    let mut members = vec![Vec::new(); n_groups];
    for (k, pair) in matches.rows().into_iter().enumerate() {
        let (group, row) = (pair[0], pair[1]);
        let in_range =
            |value: i64, limit: usize| usize::try_from(value).ok().filter(|&v| v < limit);
        match (in_range(group, n_groups), in_range(row, n_rows)) {
            (Some(g), Some(r)) => members[g].push(r),
            _ => {
                return Err(StylewarpError::InvalidParameter {
                    name: "matches",
                    reason: format!(
                        "match {k} is (group {group}, row {row}); groups must be in 0..{n_groups} and rows in 0..{n_rows}"
                    ),
                })
            }
        }
    }
    if let Some(empty) = members.iter().position(Vec::is_empty) {
        return Err(StylewarpError::InvalidParameter {
            name: "matches",
            reason: format!("group {empty} has no matched row; every group needs at least one"),
        });
    }
    Ok(members)
}

/// The weights of each group's matches, in the order of [`group_rows`]' rows, checking that there is one
/// finite weight `≥ 0` per match and that no group's weights are all 0.
fn group_weights(
    matches: ArrayView2<i64>,
    weights: ArrayView1<f64>,
    n_groups: usize,
) -> Result<Vec<Vec<f64>>> {
    if weights.len() != matches.nrows() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "weights must have one entry per match: {} matches, {} weights",
            matches.nrows(),
            weights.len()
        )));
    }
    let mut members = vec![Vec::new(); n_groups];
    for (k, (pair, &w)) in matches.rows().into_iter().zip(weights.iter()).enumerate() {
        if !(w.is_finite() && w >= 0.0) {
            return Err(StylewarpError::InvalidParameter {
                name: "weights",
                reason: format!("weight {k} is {w}; weights must be finite and >= 0"),
            });
        }
        members[pair[0] as usize].push(w); // in range: group_rows checked every match
    }
    if let Some(zero) = members.iter().position(|w| w.iter().sum::<f64>() <= 0.0) {
        return Err(StylewarpError::InvalidParameter {
            name: "weights",
            reason: format!(
                "the weights of group {zero} are all 0; every group needs a positive weight"
            ),
        });
    }
    Ok(members)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linearize::{exp_map, joint_means};
    use glam::DVec3;
    use ndarray::{array, s, Array2};

    fn rotations(n: usize, joints: usize) -> Array3<f64> {
        let mut q = Array3::zeros((n, joints, 4));
        for f in 0..n {
            for j in 0..joints {
                let t = f as f64 * 0.7 + j as f64;
                let r = DVec3::new(t.sin(), (0.3 * t).cos(), 0.5 * (1.7 * t).sin()) * 0.6;
                let mut quat = DQuat::from_rotation_x(3.0) * exp_map(r);
                if f % 3 == 1 {
                    quat = -quat;
                }
                q.slice_mut(s![f, j, ..])
                    .assign(&ndarray::aview1(&quat.to_array()));
            }
        }
        q
    }

    #[test]
    fn each_group_equals_joint_means_of_its_rows() {
        let q = rotations(12, 3);
        // Groups: {0..5}, {4..12} (rows 4 and 5 shared), {7} and {7, 7, 2} (a row twice).
        let mut matches: Vec<[i64; 2]> = (0..5).map(|r| [0, r]).collect();
        matches.extend((4..12).map(|r| [1, r]));
        matches.extend([[2, 7], [3, 7], [3, 7], [3, 2]]);
        let flat: Vec<i64> = matches.iter().flatten().copied().collect();
        let matches = Array2::from_shape_vec((flat.len() / 2, 2), flat).unwrap();
        let (means, spread) = grouped_means(q.view(), matches.view(), 4, None).unwrap();
        let groups: [Vec<usize>; 4] = [(0..5).collect(), (4..12).collect(), vec![7], vec![7, 7, 2]];
        for (g, rows) in groups.iter().enumerate() {
            let sub = q.select(Axis(0), rows);
            let expected = joint_means(sub.view()).unwrap();
            for j in 0..3 {
                let a = DQuat::from_slice(means.slice(s![g, j, ..]).as_slice().unwrap());
                let b = DQuat::from_slice(expected.row(j).as_slice().unwrap());
                assert!(a.dot(b).abs() > 1.0 - 1e-14, "group {g} joint {j}");
                let angles: f64 = rows
                    .iter()
                    .map(|&r| {
                        let qr = DQuat::from_slice(q.slice(s![r, j, ..]).as_slice().unwrap());
                        crate::linearize::log_map(b.conjugate() * qr).length()
                    })
                    .sum();
                assert!((spread[[g, j]] - angles / rows.len() as f64).abs() < 1e-12);
            }
        }
        assert!(spread[[2, 0]].abs() < 1e-12);
    }

    #[test]
    fn bad_matches_are_named() {
        let q = rotations(4, 2);
        let cases = [
            (array![[0i64, 0], [1, 4]], "(group 1, row 4)"),
            (array![[0i64, 0], [-1, 1]], "(group -1, row 1)"),
            (array![[0i64, 0], [0, 1]], "group 1 has no matched row"),
        ];
        for (matches, needle) in cases {
            let err = grouped_means(q.view(), matches.view(), 2, None).unwrap_err();
            assert!(
                matches!(
                    err,
                    StylewarpError::InvalidParameter {
                        name: "matches",
                        ..
                    }
                ) && err.to_string().contains(needle),
                "{err}"
            );
        }
        let weighted = array![[0i64, 0], [1, 1], [1, 2]];
        for (weights, needle) in [
            (array![1.0, 1.0], "one entry per match"),
            (array![1.0, -0.5, 1.0], "weight 1 is -0.5"),
            (array![1.0, f64::NAN, 1.0], "weight 1 is NaN"),
            (array![1.0, 0.0, 0.0], "the weights of group 1 are all 0"),
        ] {
            let err =
                grouped_means(q.view(), weighted.view(), 2, Some(weights.view())).unwrap_err();
            assert!(err.to_string().contains(needle), "{err}");
        }
        let three = Array2::<i64>::zeros((2, 3));
        assert!(grouped_means(q.view(), three.view(), 1, None).is_err());
        assert!(grouped_means(q.view(), array![[0i64, 0]].view(), 0, None).is_err());
        let mut bad = q.clone();
        bad[[2, 1, 0]] = f64::NAN;
        assert!(matches!(
            grouped_means(bad.view(), array![[0i64, 2]].view(), 1, None),
            Err(StylewarpError::InvalidQuaternion {
                frame: 2,
                joint: 1,
                ..
            })
        ));
    }
}
