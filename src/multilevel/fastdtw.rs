//! FastDTW (Salvador & Chan 2007), following their reference Java implementation.

use ndarray::ArrayView2;

use super::levels::{solve, LevelRules};
use super::validate_pair;
use crate::control::RunControl;
use crate::dtw::{with_scaled_inputs, Alignment, StepRule};
use crate::Result;

/// Classic DTW at every level.
struct SymmetricEverywhere;

impl LevelRules for SymmetricEverywhere {
    fn base(&self, _: usize, _: usize) -> StepRule {
        StepRule::Symmetric
    }
    fn refine(&self, _: usize, _: &[(usize, usize)], _: usize, _: usize) -> Result<StepRule> {
        Ok(StepRule::Symmetric)
    }
}

/// FastDTW of `x` (n × d) and `y` (m × d) with the given search `radius`, Euclidean local distance.
///
/// As in Salvador & Chan's reference code: when either series has at most `radius + 2` frames the problem is
/// solved exactly over the full matrix; otherwise both series are halved (pairs averaged, an odd last frame
/// kept), solved recursively, and the coarse path is projected onto the fine matrix (2 × 2 blocks plus
/// diagonal connectors), grown by `radius` cells and refined with exact windowed DTW. Unlike the PyPI
/// `fastdtw` package, odd tails are not dropped, the radius is not doubled and the metric is Euclidean.
///
/// The result is an upper bound of the exact DTW cost, equal to it when the radius covers the whole matrix
/// (`radius + 2 ≥ min(n, m)`). Time and memory are O((n + m) · radius).
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::{dtw_full, multilevel::fastdtw};
/// let x = Array2::from_shape_fn((300, 2), |(i, k)| (i as f64 * 0.05 + k as f64).sin());
/// let y = Array2::from_shape_fn((250, 2), |(i, k)| (i as f64 * 0.06 + k as f64).sin());
/// let fast = fastdtw(x.view(), y.view(), 5).unwrap();
/// let exact = dtw_full(x.view(), y.view()).unwrap();
/// assert!(fast.cost >= exact.cost - 1e-9);
/// assert!(fast.cost <= 1.05 * exact.cost);
/// ```
pub fn fastdtw(x: ArrayView2<f64>, y: ArrayView2<f64>, radius: usize) -> Result<Alignment> {
    fastdtw_with(x, y, radius, &RunControl::default())
}

/// [`fastdtw`] under a memory budget (per level) and a cancel flag, see [`crate::control`]. Inputs whose
/// magnitudes would overflow inside are scaled by a power of two first (see [`crate::dtw::dtw_with`]).
pub fn fastdtw_with(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    radius: usize,
    control: &RunControl,
) -> Result<Alignment> {
    validate_pair(x, y)?;
    with_scaled_inputs(x, y, |x, y| {
        solve(x, y, radius, &SymmetricEverywhere, control)
    })
}
