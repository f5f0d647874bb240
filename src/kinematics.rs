//! Forward kinematics: world rotations and positions of a skeleton's joints from their local rotations and
//! translations, frames in parallel (BVH conventions, as `stylewarp.kinematics` documents them):
//! `R_world[j] = R_world[p] · R_local[j]` and `x_world[j] = x_world[p] + R_world[p] · t[j]`, a root keeping its
//! local rotation and translation.
//!
//! The products are written out term by term in the order of the Python reference
//! (`stylewarp._quaternion.multiply` and `rotate`, numpy's cross product), so the results are the same bits.

use ndarray::{Array3, ArrayView3};
use rayon::prelude::*;

use crate::control::try_vec;
use crate::{Result, StylewarpError};

/// Frames below which the work stays on the calling thread (a take of a few hundred frames).
const PARALLEL_MIN_FRAMES: usize = 1024;

/// World positions `(n, J, 3)` and rotations `(n, J, 4)` (scalar last) of the joints whose local unit
/// rotations are `local_q` `(n, J, 4)` and local translations `local_t` `(n, J, 3)`, with parent indices
/// `parents` (`-1` for a root), computed joint by joint in `order` (every joint once, each after its parent).
///
/// # Errors
/// [`StylewarpError::ShapeMismatch`] for arrays that do not fit together; [`StylewarpError::InvalidParameter`]
/// for a parent index out of range or an `order` that is not a permutation placing parents first.
///
/// ```
/// use ndarray::Array3;
/// let h = std::f64::consts::FRAC_1_SQRT_2;
/// // A root turned 90° about z, its child 1 along x: the child ends up at (0, 1, 0).
/// let q = Array3::from_shape_vec((1, 2, 4), vec![0.0, 0.0, h, h, 0.0, 0.0, 0.0, 1.0]).unwrap();
/// let t = Array3::from_shape_vec((1, 2, 3), vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0]).unwrap();
/// let (x, _) = stylewarp::kinematics::forward_kinematics(&[-1, 0], &[0, 1], q.view(), t.view()).unwrap();
/// assert!((x[[0, 1, 1]] - 1.0).abs() < 1e-15 && x[[0, 1, 0]].abs() < 1e-15);
/// ```
pub fn forward_kinematics(
    parents: &[i64],
    order: &[usize],
    local_q: ArrayView3<f64>,
    local_t: ArrayView3<f64>,
) -> Result<(Array3<f64>, Array3<f64>)> {
    let (n, n_joints, four) = local_q.dim();
    if four != 4 || local_t.dim() != (n, n_joints, 3) || parents.len() != n_joints {
        return Err(StylewarpError::ShapeMismatch(format!(
            "local rotations {:?}, translations {:?} and {} parents do not fit (n, J, 4), (n, J, 3), J",
            local_q.shape(),
            local_t.shape(),
            parents.len()
        )));
    }
    let mut placed = vec![false; n_joints];
    for &j in order {
        let parent_ok = match parents.get(j) {
            Some(&-1) => true,
            Some(&p) => usize::try_from(p).is_ok_and(|p| p < n_joints && placed[p]),
            None => false,
        };
        if !parent_ok || placed[j] {
            return Err(StylewarpError::InvalidParameter {
                name: "order",
                reason: format!("joint {j} is out of range, repeated or placed before its parent"),
            });
        }
        placed[j] = true;
    }
    if placed.iter().any(|&p| !p) {
        return Err(StylewarpError::InvalidParameter {
            name: "order",
            reason: "order must list every joint".into(),
        });
    }
    let q = local_q.as_standard_layout();
    let t = local_t.as_standard_layout();
    let (q, t) = (
        q.as_slice().expect("standard layout"),
        t.as_slice().expect("standard layout"),
    );
    let mut world_q = try_vec(n * n_joints * 4, 0.0, "the world rotations")?;
    let mut world_x = try_vec(n * n_joints * 3, 0.0, "the world positions")?;
    let frame = |((wq, wx), (lq, lt)): (WorldFrame, LocalFrame)| {
        for &j in order {
            let (a, b) = (4 * j, 3 * j);
            match usize::try_from(parents[j]) {
                Err(_) => {
                    wq[a..a + 4].copy_from_slice(&lq[a..a + 4]);
                    wx[b..b + 3].copy_from_slice(&lt[b..b + 3]);
                }
                Ok(p) => {
                    let parent: [f64; 4] = wq[4 * p..4 * p + 4].try_into().expect("4 values");
                    let product = multiply(parent, lq[a..a + 4].try_into().expect("4 values"));
                    wq[a..a + 4].copy_from_slice(&product);
                    let moved = rotate(parent, lt[b..b + 3].try_into().expect("3 values"));
                    for k in 0..3 {
                        wx[b + k] = wx[3 * p + k] + moved[k];
                    }
                }
            }
        }
    };
    let (sq, sx) = (4 * n_joints.max(1), 3 * n_joints.max(1));
    if n < PARALLEL_MIN_FRAMES {
        world_q
            .chunks_mut(sq)
            .zip(world_x.chunks_mut(sx))
            .zip(q.chunks(sq).zip(t.chunks(sx)))
            .for_each(frame);
    } else {
        world_q
            .par_chunks_mut(sq)
            .zip(world_x.par_chunks_mut(sx))
            .zip(q.par_chunks(sq).zip(t.par_chunks(sx)))
            .for_each(frame);
    }
    let shape = |k| (n, n_joints, k);
    Ok((
        Array3::from_shape_vec(shape(3), world_x)
            .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?,
        Array3::from_shape_vec(shape(4), world_q)
            .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?,
    ))
}

/// The hip-relative world positions `(n, J, 3)` of a take and its mean facing direction `(3,)`, as
/// `stylewarp.features` computes them: the local rotations `quaternions` `(n, J, 4)` normalised (`q / ‖q‖`),
/// [`forward_kinematics`] with the local `translations` `(n, J, 3)`, every joint's world position minus that
/// of joint `hips`, and the mean over the frames of the hips' world rotation applied to `(0, 0, 1)` (summed
/// frame after frame, then divided by `n`, as numpy's `mean(axis=0)` does).
///
/// # Errors
/// Those of [`forward_kinematics`] ([`StylewarpError::ShapeMismatch`] for rotations not `(n, J, 4)` too);
/// [`StylewarpError::InvalidParameter`] for `hips` out of range; [`StylewarpError::EmptyInput`] without
/// frames.
pub fn hip_frame(
    parents: &[i64],
    order: &[usize],
    quaternions: ArrayView3<f64>,
    translations: ArrayView3<f64>,
    hips: usize,
) -> Result<(Array3<f64>, [f64; 3])> {
    let (n, n_joints, four) = quaternions.dim();
    if four != 4 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "local rotations must be (n, J, 4); got {:?}",
            quaternions.shape()
        )));
    }
    if hips >= n_joints {
        return Err(StylewarpError::InvalidParameter {
            name: "hips",
            reason: format!("joint {hips} is not one of the {n_joints} joints"),
        });
    }
    if n == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "quaternions",
        });
    }
    let mut unit = quaternions.to_owned();
    for mut q in unit.rows_mut() {
        let squares = [q[0] * q[0], q[1] * q[1], q[2] * q[2], q[3] * q[3]];
        let norm = crate::velocity::pairwise_sum(&squares).sqrt();
        q.mapv_inplace(|v| v / norm);
    }
    let (mut world_x, world_q) = forward_kinematics(parents, order, unit.view(), translations)?;
    let mut forward = [0.0; 3];
    for (f, (mut x, r)) in world_x
        .outer_iter_mut()
        .zip(world_q.outer_iter())
        .enumerate()
    {
        let hip = [x[[hips, 0]], x[[hips, 1]], x[[hips, 2]]];
        for mut joint in x.rows_mut() {
            for k in 0..3 {
                joint[k] -= hip[k];
            }
        }
        let facing = rotate(
            [r[[hips, 0]], r[[hips, 1]], r[[hips, 2]], r[[hips, 3]]],
            [0.0, 0.0, 1.0],
        );
        for k in 0..3 {
            forward[k] = if f == 0 {
                facing[k]
            } else {
                forward[k] + facing[k]
            };
        }
    }
    Ok((world_x, forward.map(|v| v / n as f64)))
}

/// One frame's world rotations and positions (outputs).
type WorldFrame<'a> = (&'a mut [f64], &'a mut [f64]);
/// One frame's local rotations and translations (inputs).
type LocalFrame<'a> = (&'a [f64], &'a [f64]);

/// Hamilton product `a · b` (scalar last), the terms in the order of `stylewarp._quaternion.multiply`.
#[inline]
fn multiply(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// The cross product `a × b` as numpy computes it.
#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `v` rotated by the unit quaternion `q`: `v + w·t + u × t` with `t = 2·(u × v)`, as
/// `stylewarp._quaternion.rotate`.
#[inline]
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let u = [q[0], q[1], q[2]];
    let c = cross(u, v);
    let t = [2.0 * c[0], 2.0 * c[1], 2.0 * c[2]];
    let second = cross(u, t);
    [
        v[0] + q[3] * t[0] + second[0],
        v[1] + q[3] * t[1] + second[1],
        v[2] + q[3] * t[2] + second[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    #[test]
    fn hip_frame_subtracts_the_hips_and_averages_their_facing() {
        // Two frames of a root turned 0 and 90 degrees about y with a child 1 along x: the child is at
        // (1, 0, 0) then (0, 0, -1) from the hips, which face +Z then +X (mean (0.5, 0, 0.5)).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = Array3::from_shape_vec(
            (2, 2, 4),
            vec![
                0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0, h, 0.0, h, 0.0, 0.0, 0.0, 1.0,
            ],
        )
        .unwrap();
        let t = Array3::from_shape_vec(
            (2, 2, 3),
            vec![5.0, 6.0, 7.0, 1.0, 0.0, 0.0, 5.0, 6.0, 7.0, 1.0, 0.0, 0.0],
        )
        .unwrap();
        let (rel, forward) = hip_frame(&[-1, 0], &[0, 1], q.view(), t.view(), 0).unwrap();
        let want = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]];
        for (f, w) in want.iter().enumerate() {
            for c in 0..3 {
                assert!(rel[[f, 0, c]] == 0.0 && (rel[[f, 1, c]] - w[c]).abs() < 1e-12);
            }
        }
        assert!((forward[0] - 0.5).abs() < 1e-12 && forward[1].abs() < 1e-12);
        assert!((forward[2] - 0.5).abs() < 1e-12);
        assert!(hip_frame(&[-1, 0], &[0, 1], q.view(), t.view(), 2).is_err());
        let three = Array3::zeros((2, 2, 3));
        assert!(hip_frame(&[-1, 0], &[0, 1], three.view(), t.view(), 0).is_err());
        let none = Array3::zeros((0, 2, 4));
        assert!(hip_frame(
            &[-1, 0],
            &[0, 1],
            none.view(),
            Array3::zeros((0, 2, 3)).view(),
            0
        )
        .is_err());
    }

    #[test]
    fn a_chain_matches_glam_composition() {
        // Three joints in a chain plus a second root; checked against glam's quaternion algebra.
        let parents = [-1, 0, 1, -1];
        let rot = |k: f64| DQuat::from_euler(glam::EulerRot::ZXY, 0.3 * k, -0.2 * k, 0.7 + k);
        let offsets = [
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.5, 0.0, -1.0),
            DVec3::new(-4.0, 0.0, 0.0),
        ];
        let n = 3;
        let q = Array3::from_shape_fn((n, 4, 4), |(f, j, c)| rot((f * 4 + j) as f64).to_array()[c]);
        let t = Array3::from_shape_fn((n, 4, 3), |(f, j, c)| {
            (offsets[j] * (1.0 + f as f64)).to_array()[c]
        });
        let (x, r) = forward_kinematics(&parents, &[0, 3, 1, 2], q.view(), t.view()).unwrap();
        for f in 0..n {
            let local = |j: usize| DQuat::from_slice(&q.slice(ndarray::s![f, j, ..]).to_vec());
            let trans = |j: usize| DVec3::from_slice(&t.slice(ndarray::s![f, j, ..]).to_vec());
            let r1 = local(0) * local(1);
            let x1 = trans(0) + local(0) * trans(1);
            let x2 = x1 + r1 * trans(2);
            for (joint, want) in [(1, x1), (2, x2), (3, trans(3))] {
                for c in 0..3 {
                    assert!((x[[f, joint, c]] - want[c]).abs() < 1e-12);
                }
            }
            let want = (r1 * local(2)).to_array();
            for c in 0..4 {
                assert!((r[[f, 2, c]] - want[c]).abs() < 1e-12);
            }
        }
        assert!(forward_kinematics(&parents, &[1, 0, 2, 3], q.view(), t.view()).is_err());
        assert!(forward_kinematics(&parents, &[0, 1, 2], q.view(), t.view()).is_err());
        assert!(forward_kinematics(&[-1, 7, 1, -1], &[0, 1, 2, 3], q.view(), t.view()).is_err());
    }
}
