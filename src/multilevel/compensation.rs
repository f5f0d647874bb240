//! Style compensation: removing the amplitude and slow-offset differences between two takes that mislead the
//! alignment, given a current path.
//!
//! A style changes *how much* a pose deviates from the mean (gain) and adds slow drifts (offset) on top of the
//! timing change. Distances between differently-styled frames then favour the wrong matches. Given a path,
//! every frame `j` of `y` has a matched frame of `x`, `xm[j]` = mean of `x[i]` over the path cells `(i, j)`.
//! Per feature column `c` a least-squares gain `g_c = Σ_j xm[j,c]·y[j,c] / Σ_j xm[j,c]²` (clipped to
//! [`GAIN_RANGE`], 1 when the denominator is ~0) and the residual `r = y − g·xm` are computed; the offset is
//! `r` smoothed along the frames by a Gaussian of `sigma` frames (as `scipy.ndimage.gaussian_filter1d` with
//! `mode="nearest"`, `truncate=4`), so only slow drifts are removed and the fast detail that carries timing
//! stays. The compensated series is `y' = (y − offset) / g`, which looks like `x` in amplitude and drift.

use ndarray::{Array1, Array2, ArrayView2, Axis};

use super::adaptive::MAX_COMPENSATION_SIGMA;
use crate::control::{try_vec, try_zeros};
use crate::{Result, StylewarpError};

/// Gains are clipped to this range: a style does not scale a motion by more than a factor of two.
pub(crate) const GAIN_RANGE: (f64, f64) = (0.5, 2.0);

/// `y` compensated towards `x` along `path` (a warping path of `x` × `y`).
///
/// Each frame `j` of `y` is matched with `xm[j]`, the mean of the `x[i]` over the path cells `(i, j)`; per
/// feature column `c` the gain is `g_c = Σ_j xm[j,c]·y[j,c] / Σ_j xm[j,c]²` (clipped to [`GAIN_RANGE`], 1
/// when the denominator is ~0), the offset is the residual `y − g·xm` smoothed by [`gaussian_smooth`] with
/// `sigma` frames, and the result is `(y − offset) / g`.
///
/// ```ignore
/// use ndarray::Array2;
/// use stylewarp::multilevel::compensate;
/// let x = Array2::from_shape_fn((50, 1), |(i, _)| (i as f64 * 0.3).sin());
/// let y = x.mapv(|v| 1.5 * v + 0.2);
/// let path: Vec<(usize, usize)> = (0..50).map(|i| (i, i)).collect();
/// let yc = compensate(x.view(), y.view(), &path, 8.0).unwrap();
/// assert!((&yc - &x).iter().all(|d| d.abs() < 0.05));
/// ```
///
/// Errors: a path cell outside `x` × `y`, differing feature counts, or a `sigma` that
/// [`gaussian_smooth`] refuses.
pub(crate) fn compensate(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    path: &[(usize, usize)],
    sigma: f64,
) -> Result<Array2<f64>> {
    let (m, d) = y.dim();
    if x.ncols() != d {
        return Err(StylewarpError::ShapeMismatch(format!(
            "x has {} features per frame but y has {d}",
            x.ncols()
        )));
    }
    if let Some(&(i, j)) = path.iter().find(|&&(i, j)| i >= x.nrows() || j >= m) {
        return Err(StylewarpError::InvalidWindow(format!(
            "path cell ({i}, {j}) lies outside the {} × {m} matrix",
            x.nrows()
        )));
    }
    let mut matched = try_zeros(ndarray::Dim([m, d]), "the compensation's matched frames")?;
    let mut count = try_vec(m, 0usize, "the compensation's counts")?;
    for &(i, j) in path {
        matched.row_mut(j).zip_mut_with(&x.row(i), |a, &b| *a += b);
        count[j] += 1;
    }
    for (mut row, &k) in matched.axis_iter_mut(Axis(0)).zip(&count) {
        row /= k.max(1) as f64;
    }
    let gains: Array1<f64> = (0..d)
        .map(|c| {
            let (xm, yc) = (matched.column(c), y.column(c));
            let num = xm.dot(&yc);
            let den = xm.dot(&xm);
            // Relative to the data (no absolute floor), so that the gain is the same at every scale.
            if !den.is_normal() || den <= 1e-12 * yc.dot(&yc) {
                1.0
            } else {
                (num / den).clamp(GAIN_RANGE.0, GAIN_RANGE.1)
            }
        })
        .collect();
    let mut out = try_zeros(ndarray::Dim([m, d]), "the compensated series")?;
    out.assign(&y);
    for c in 0..d {
        let residual: Vec<f64> = (0..m)
            .map(|j| y[[j, c]] - gains[c] * matched[[j, c]])
            .collect();
        let offset = gaussian_smooth(&residual, sigma)?;
        for j in 0..m {
            out[[j, c]] = (y[[j, c]] - offset[j]) / gains[c];
        }
    }
    Ok(out)
}

/// Gaussian smoothing with `scipy.ndimage.gaussian_filter1d(v, sigma, mode="nearest", truncate=4.0)`
/// semantics: kernel radius `⌊4σ + 0.5⌋`, normalised weights, edges extended with the end values. An empty
/// `v` gives an empty result, and `sigma = 0` (the limit of an ever narrower Gaussian) returns `v` unchanged.
///
/// Errors: [`StylewarpError::InvalidParameter`] for a `sigma` that is negative, NaN or above
/// [`MAX_COMPENSATION_SIGMA`] (the kernel's support would not be a sane allocation).
///
/// ```ignore
/// use stylewarp::multilevel::gaussian_smooth;
/// assert_eq!(gaussian_smooth(&[1.0, 5.0], 0.0).unwrap(), vec![1.0, 5.0]);
/// assert!(gaussian_smooth(&[1.0], 1e300).is_err());
/// ```
pub(crate) fn gaussian_smooth(v: &[f64], sigma: f64) -> Result<Vec<f64>> {
    if !(0.0..=MAX_COMPENSATION_SIGMA).contains(&sigma) {
        return Err(StylewarpError::InvalidParameter {
            name: "sigma",
            reason: format!(
                "the Gaussian's width must be a number of frames in [0, {MAX_COMPENSATION_SIGMA}], got {sigma}"
            ),
        });
    }
    if v.is_empty() {
        return Ok(Vec::new());
    }
    let radius = (4.0 * sigma + 0.5) as usize;
    if radius == 0 {
        // One tap of weight 1 (also what keeps σ² from underflowing to 0 in the weights below).
        return Ok(v.to_vec());
    }
    let weights: Vec<f64> = (0..=2 * radius)
        .map(|k| {
            let t = k as f64 - radius as f64;
            (-0.5 * t * t / (sigma * sigma)).exp()
        })
        .collect();
    let total: f64 = weights.iter().sum();
    // Edge-extended copy ("nearest" mode), so the convolution below is a plain sliding dot product.
    let (first, last) = (v[0], v[v.len() - 1]);
    let padded: Vec<f64> = std::iter::repeat_n(first, radius)
        .chain(v.iter().copied())
        .chain(std::iter::repeat_n(last, radius))
        .collect();
    // Blocks of output frames accumulate every tap in registers (one vector load per tap and block, no
    // stores until the block is done), the taps in kernel order as a plain sliding dot product would.
    let weights: Vec<f64> = weights.iter().map(|w| w / total).collect();
    let mut out = vec![0.0; v.len()];
    let done = smooth_blocks(&weights, &padded, &mut out);
    for (t, o) in out.iter_mut().enumerate().skip(done) {
        *o = weights.iter().zip(&padded[t..]).map(|(w, p)| w * p).sum();
    }
    Ok(out)
}

/// The whole blocks of [`SMOOTH_BLOCK`] outputs of [`gaussian_smooth`] (`out[t] = Σ_k weights[k] ·
/// padded[t + k]`, the taps in kernel order); returns how many outputs it wrote (the rest is left to the
/// caller). Compiled twice, like the DTW kernel: for the baseline target and, picked at run time, with AVX2
/// (four lanes instead of two; the same operations in the same order, so the same bits: no fused multiply-add).
fn smooth_blocks(weights: &[f64], padded: &[f64], out: &mut [f64]) -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { smooth_blocks_avx2(weights, padded, out) };
    }
    smooth_blocks_generic(weights, padded, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn smooth_blocks_avx2(weights: &[f64], padded: &[f64], out: &mut [f64]) -> usize {
    smooth_blocks_generic(weights, padded, out)
}

/// The block loop of [`smooth_blocks`].
#[inline(always)]
fn smooth_blocks_generic(weights: &[f64], padded: &[f64], out: &mut [f64]) -> usize {
    let mut blocks = out.chunks_exact_mut(SMOOTH_BLOCK);
    for (b, block) in blocks.by_ref().enumerate() {
        let mut acc = [0.0; SMOOTH_BLOCK];
        for (k, &w) in weights.iter().enumerate() {
            let window = &padded[b * SMOOTH_BLOCK + k..b * SMOOTH_BLOCK + k + SMOOTH_BLOCK];
            for (a, &p) in acc.iter_mut().zip(window) {
                *a += w * p;
            }
        }
        block.copy_from_slice(&acc);
    }
    let remainder = blocks.into_remainder().len();
    out.len() - remainder
}

/// Output frames per register block in [`gaussian_smooth`]: enough independent sums to hide the add latency.
const SMOOTH_BLOCK: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vector_block_loop_gives_the_bits_of_the_baseline_loop() {
        let weights: Vec<f64> = (0..65)
            .map(|k| ((k as f64 - 32.0) / 8.0).powi(2))
            .map(|t| (-0.5 * t).exp() / 20.0)
            .collect();
        let padded: Vec<f64> = (0..700)
            .map(|t| (t as f64 * 0.37).sin() * 1e3 + (t as f64 * 0.011).cos())
            .collect();
        let mut baseline = vec![0.0; padded.len() - 64];
        let mut dispatched = baseline.clone();
        let done = smooth_blocks_generic(&weights, &padded, &mut baseline);
        assert_eq!(smooth_blocks(&weights, &padded, &mut dispatched), done);
        assert_eq!(done, baseline.len() / SMOOTH_BLOCK * SMOOTH_BLOCK);
        for (a, b) in baseline.iter().zip(&dispatched) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        // And both are the plain sliding dot product.
        for t in (0..done).step_by(37) {
            let direct = weights
                .iter()
                .zip(&padded[t..])
                .fold(0.0, |acc, (w, p)| acc + w * p);
            assert_eq!(direct.to_bits(), baseline[t].to_bits(), "t = {t}");
        }
    }

    #[test]
    fn gaussian_matches_scipy_reference_values() {
        // scipy.ndimage.gaussian_filter1d(v, sigma, mode="nearest") for two sigmas (values from scipy 1.x).
        let v = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 5.0, 1.0, 2.0];
        let cases: [(f64, &[f64]); 2] = [
            (
                1.0,
                &[
                    0.05399113, 0.24197145, 0.39961262, 0.26479991, 0.34677523, 1.50707319,
                    3.4974925,
                ],
            ),
            (
                2.5,
                &[
                    0.16633965, 0.27309047, 0.42977696, 0.65000846, 0.93163742, 1.24415082,
                    1.53538056, 1.75815456, 1.89524702,
                ],
            ),
        ];
        for (sigma, expected) in cases {
            let input = &v[..expected.len()];
            let got = gaussian_smooth(input, sigma).unwrap();
            for (g, e) in got.iter().zip(expected) {
                assert!((g - e).abs() < 1e-7, "sigma={sigma}: {got:?}");
            }
        }
    }

    #[test]
    fn empty_input_smooths_to_empty() {
        assert!(gaussian_smooth(&[], 2.0).unwrap().is_empty());
    }

    #[test]
    fn gain_is_clipped_and_zero_columns_keep_unit_gain() {
        let x = Array2::from_shape_fn(
            (40, 2),
            |(i, c)| if c == 0 { (i as f64 * 0.4).sin() } else { 0.0 },
        );
        let y = Array2::from_shape_fn((40, 2), |(i, c)| {
            if c == 0 {
                5.0 * (i as f64 * 0.4).sin()
            } else {
                0.3
            }
        });
        let path: Vec<(usize, usize)> = (0..40).map(|i| (i, i)).collect();
        let yc = compensate(x.view(), y.view(), &path, 4.0).unwrap();
        // Gain 5 clipped to 2: the compensated column is 2.5 × x (the residual 3·x is fast, barely smoothed away).
        let ratio = yc[[10, 0]] / x[[10, 0]];
        assert!(ratio > 2.0 && ratio < 3.0, "{ratio}");
        // Column of zeros in x: gain 1, the constant offset 0.3 is removed entirely.
        assert!(yc.column(1).iter().all(|v| v.abs() < 1e-12));
    }
}
