//! Velocity features of a take for the velocity method (`stylewarp.features.take_velocity`): the
//! Gaussian-derivative velocity of the hip-relative joint positions, turned to the take's mean heading and
//! scaled to unit mean spread, and the mean joint speed per frame, in one pass.
//!
//! Every step is written in the order of the numpy/scipy computation it replaces, so the results are the same
//! bits: [`correlate_nearest`] is `scipy.ndimage.correlate1d(..., axis=0, mode="nearest")` (its symmetric and
//! antisymmetric loops), [`pairwise_sum`] is numpy's summation of a contiguous row (`np.sum`, `np.mean`,
//! `np.linalg.norm` along the last axis).

use ndarray::{Array1, Array2, ArrayView2, ArrayView3};

use crate::control::try_vec;
use crate::{Result, StylewarpError};

/// `sum(values)` as numpy sums a contiguous array: blocks of at most 128 values with eight running sums
/// combined pairwise, larger arrays split in two halves (the first a multiple of 8 long) summed recursively.
pub fn pairwise_sum(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 8 {
        let mut sum = 0.0;
        for &v in values {
            sum += v;
        }
        sum
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&values[..8]);
        let whole = n - n % 8;
        for block in values[8..whole].chunks_exact(8) {
            for (acc, &v) in r.iter_mut().zip(block) {
                *acc += v;
            }
        }
        let mut sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &v in &values[whole..] {
            sum += v;
        }
        sum
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise_sum(&values[..half]) + pairwise_sum(&values[half..])
    }
}

#[allow(clippy::neg_cmp_op_on_partial_ord)]
/// How scipy's `correlate1d` runs a kernel: with its mirror-symmetric loop, its antisymmetric loop, or the
/// plain one (decided as scipy decides it, within `f64::EPSILON`).
fn symmetry(weights: &[f64]) -> i8 {
    let size = weights.len();
    if size.is_multiple_of(2) {
        return 0;
    }
    let centre = size / 2;
    let pairs = || (1..=centre).map(|k| (weights[centre + k], weights[centre - k]));
    // `!(… > ε)` as scipy writes it (`fabs(…) > DBL_EPSILON` breaks the symmetry), NaN included.
    if pairs().all(|(right, left)| !((right - left).abs() > f64::EPSILON)) {
        1
    } else if pairs().all(|(right, left)| !((right + left).abs() > f64::EPSILON)) {
        -1
    } else {
        0
    }
}

/// `scipy.ndimage.correlate1d(values, weights, axis=0, mode="nearest")` of an `(n, d)` array: each column
/// extended by its first and last value, `out[i] = Σ_k weights[k] · column[i + k − size / 2]`, summed in
/// scipy's order (so the same bits).
///
/// # Errors
/// [`StylewarpError::EmptyInput`] without frames or weights; [`StylewarpError::OutOfMemory`].
///
/// ```
/// let values = ndarray::array![[0.0], [1.0], [4.0]];
/// let out = stylewarp::velocity::correlate_nearest(values.view(), &[-0.5, 0.0, 0.5]).unwrap();
/// assert_eq!(out.column(0).to_vec(), vec![0.5, 2.0, 1.5]);
/// ```
pub fn correlate_nearest(values: ArrayView2<f64>, weights: &[f64]) -> Result<Array2<f64>> {
    let (n, d) = values.dim();
    if n == 0 || weights.is_empty() {
        return Err(StylewarpError::EmptyInput {
            what: if n == 0 { "values" } else { "weights" },
        });
    }
    let size1 = weights.len() / 2;
    let size2 = weights.len() - size1 - 1;
    let kind = symmetry(weights);
    // The extended lines side by side: row r of `line` is frame r − size1, clamped to the take.
    let rows = n + size1 + size2;
    let mut line = try_vec(rows * d, 0.0, "the filter lines")?;
    let standard = values.as_standard_layout();
    let flat = standard.as_slice().expect("standard layout");
    for (r, row) in line.chunks_exact_mut(d.max(1)).enumerate().take(rows) {
        let frame = r.saturating_sub(size1).min(n - 1);
        row.copy_from_slice(&flat[frame * d..(frame + 1) * d]);
    }
    let mut out = try_vec(n * d, 0.0, "the filtered values")?;
    correlate_rows(&line, d, weights, kind, &mut out);
    Array2::from_shape_vec((n, d), out).map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))
}

/// The rows of [`correlate_nearest`] from the extended lines `line` (`d` values a row): compiled twice, like
/// the DTW kernel, for the baseline target and, picked at run time, with AVX2 (four lanes instead of two; the
/// same operations in the same order, so the same bits: no fused multiply-add).
fn correlate_rows(line: &[f64], d: usize, weights: &[f64], kind: i8, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { correlate_rows_avx2(line, d, weights, kind, out) };
    }
    correlate_rows_generic(line, d, weights, kind, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn correlate_rows_avx2(line: &[f64], d: usize, weights: &[f64], kind: i8, out: &mut [f64]) {
    correlate_rows_generic(line, d, weights, kind, out)
}

/// The row loop of [`correlate_rows`].
#[inline(always)]
fn correlate_rows_generic(line: &[f64], d: usize, weights: &[f64], kind: i8, out: &mut [f64]) {
    let size1 = weights.len() / 2;
    let size2 = weights.len() - size1 - 1;
    let n = out.len() / d.max(1);
    let at = |r: usize| &line[r * d..(r + 1) * d];
    // Every column is its own sum in scipy's order; the columns are computed side by side.
    for (i, acc) in out.chunks_exact_mut(d.max(1)).enumerate().take(n) {
        let centre = i + size1;
        match kind {
            1 | -1 => {
                for (a, &v) in acc.iter_mut().zip(at(centre)) {
                    *a = v * weights[size1];
                }
                for k in (1..=size1).rev() {
                    let (w, left, right) = (weights[size1 - k], at(centre - k), at(centre + k));
                    if kind > 0 {
                        for ((a, &l), &r) in acc.iter_mut().zip(left).zip(right) {
                            *a += (l + r) * w;
                        }
                    } else {
                        for ((a, &l), &r) in acc.iter_mut().zip(left).zip(right) {
                            *a += (l - r) * w;
                        }
                    }
                }
            }
            _ => {
                let last = weights[size1 + size2];
                for (a, &v) in acc.iter_mut().zip(at(centre + size2)) {
                    *a = v * last;
                }
                for (k, &w) in weights[..size1 + size2].iter().enumerate() {
                    for (a, &v) in acc.iter_mut().zip(at(i + k)) {
                        *a += v * w;
                    }
                }
            }
        }
    }
}

/// A take's velocity features `(n, 3J)` and mean joint speed `(n,)` from its hip-relative joint positions
/// `rel` `(n, J, 3)` and the correlation weights of the Gaussian derivative (`gaussian_filter1d(order=1)`'s,
/// reversed):
///
/// * features: `rel` turned about the vertical by `turn = (cos, sin)` (`x' = c·x + s·z`, `z' = −s·x + c·z`;
///   `None` leaves it as it is), filtered, divided by `sqrt(mean_t ‖v_t‖²)` (zeros when that is 0) —
///   `stylewarp.features.gaussian_velocity` of the turned positions;
/// * speed: the norm of each joint's filtered (unturned) velocity, averaged over the joints —
///   `stylewarp.features.joint_speed`.
///
/// # Errors
/// [`StylewarpError::EmptyInput`] without frames, joints or weights; [`StylewarpError::ShapeMismatch`] for
/// positions not `(n, J, 3)`; [`StylewarpError::OutOfMemory`].
pub fn take_velocity(
    rel: ArrayView3<f64>,
    turn: Option<(f64, f64)>,
    weights: &[f64],
) -> Result<(Array2<f64>, Array1<f64>)> {
    let (n, n_joints, three) = rel.dim();
    if three != 3 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the hip-relative positions must be (n, J, 3); got {:?}",
            rel.shape()
        )));
    }
    if n == 0 || n_joints == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "the hip-relative positions",
        });
    }
    let flat = rel
        .as_standard_layout()
        .into_owned()
        .into_shape_with_order((n, 3 * n_joints))
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    let velocity = correlate_nearest(flat.view(), weights)?;
    let mut speed = try_vec(n, 0.0, "the joint speeds")?;
    let mut norms = vec![0.0; n_joints];
    for (row, s) in velocity.rows().into_iter().zip(speed.iter_mut()) {
        for (j, norm) in norms.iter_mut().enumerate() {
            let squares = [0, 1, 2].map(|k| row[3 * j + k] * row[3 * j + k]);
            *norm = pairwise_sum(&squares).sqrt();
        }
        *s = pairwise_sum(&norms) / n_joints as f64;
    }
    let turned = match turn {
        None => flat,
        Some((c, s)) => {
            let mut turned = flat;
            for mut row in turned.rows_mut() {
                for j in 0..n_joints {
                    let (x, z) = (row[3 * j], row[3 * j + 2]);
                    row[3 * j] = c * x + s * z;
                    row[3 * j + 2] = -s * x + c * z;
                }
            }
            turned
        }
    };
    let mut features = correlate_nearest(turned.view(), weights)?;
    let mut energy = try_vec(n, 0.0, "the velocity energies")?;
    let mut squares = vec![0.0; 3 * n_joints];
    for (row, e) in features.rows().into_iter().zip(energy.iter_mut()) {
        for (sq, &v) in squares.iter_mut().zip(row.iter()) {
            *sq = v * v;
        }
        *e = pairwise_sum(&squares);
    }
    let spread = (pairwise_sum(&energy) / n as f64).sqrt();
    if spread > 0.0 {
        features.mapv_inplace(|v| v / spread);
    } else {
        features.fill(0.0);
    }
    Ok((features, Array1::from_vec(speed)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array3};

    #[test]
    fn pairwise_sum_is_exact_on_integers_and_splits_long_rows() {
        for n in [0usize, 1, 7, 8, 9, 64, 128, 129, 300, 1000] {
            let values: Vec<f64> = (0..n).map(|k| k as f64).collect();
            assert_eq!(pairwise_sum(&values), (n * n.saturating_sub(1) / 2) as f64);
        }
        // the order shows where rounding happens: eight running sums, not one
        let mut values = vec![1.0; 16];
        values[0] = 1e16;
        let sequential = values.iter().fold(0.0, |s, v| s + v);
        assert_eq!(sequential, 1e16);
        assert_eq!(pairwise_sum(&values), 1e16 + 14.0); // numpy.sum gives the same
    }

    #[test]
    fn correlation_extends_columns_by_their_end_values() {
        let values = array![[1.0, 10.0], [2.0, 20.0], [4.0, 40.0], [8.0, 80.0]];
        for weights in [
            vec![0.25, 0.5, 0.25],
            vec![-1.0, 0.0, 1.0],
            vec![1.0, 2.0, 4.0],
            vec![1.0, 3.0],
        ] {
            let out = correlate_nearest(values.view(), &weights).unwrap();
            let size1 = weights.len() / 2;
            for c in 0..2 {
                for i in 0..4 {
                    let want: f64 = weights
                        .iter()
                        .enumerate()
                        .map(|(k, w)| {
                            let at = (i + k).saturating_sub(size1).min(3);
                            w * values[[at, c]]
                        })
                        .sum();
                    assert!((out[[i, c]] - want).abs() < 1e-12, "{weights:?} {i} {c}");
                }
            }
        }
        assert!(correlate_nearest(values.view(), &[]).is_err());
        assert!(correlate_nearest(Array2::<f64>::zeros((0, 2)).view(), &[1.0]).is_err());
    }

    #[test]
    fn a_take_moving_at_constant_velocity_has_unit_features_and_its_speed() {
        // Joint j moves along x at j + 1 units per frame: the derivative kernel (Σ k·w = 1) returns the
        // velocity inside the take; a quarter turn moves it to −z.
        let (n, n_joints) = (40, 2);
        let rel = Array3::from_shape_fn((n, n_joints, 3), |(t, j, k)| {
            if k == 0 {
                (j + 1) as f64 * t as f64
            } else {
                0.0
            }
        });
        let weights = [-0.5, 0.0, 0.5];
        let (features, speed) = take_velocity(rel.view(), Some((0.0, 1.0)), &weights).unwrap();
        assert!((speed[10] - 1.5).abs() < 1e-12);
        let spread =
            (features.rows().into_iter().map(|r| r.dot(&r)).sum::<f64>() / n as f64).sqrt();
        assert!((spread - 1.0).abs() < 1e-12);
        assert!(features[[10, 0]].abs() < 1e-12 && features[[10, 2]] < 0.0);
        assert!((features[[10, 5]] / features[[10, 2]] - 2.0).abs() < 1e-12);
        let still = Array3::zeros((5, 1, 3));
        let (features, speed) = take_velocity(still.view(), None, &weights).unwrap();
        assert!(features.iter().all(|&v| v == 0.0) && speed.iter().all(|&v| v == 0.0));
        assert!(take_velocity(Array3::zeros((0, 1, 3)).view(), None, &weights).is_err());
    }
}
