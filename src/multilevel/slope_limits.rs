//! Per-row and per-column run limits derived from a coarse path's local slope (the default Adaptive DTW
//! schedule, [`super::Schedule::SlopeAdaptiveRuns`]).
//!
//! A run limit `L` lets a path advance at most `L + 1` frames of one series per frame of the other, so a
//! uniform `max_run = L` is infeasible (or forces a distorted path) wherever the local tempo ratio exceeds
//! `L + 1`. The coarse level has already resolved the global timing, so its path tells where the tempo is
//! steep. For every coarse row `i` the coarse time map `tm[i]` is the mean column of the path cells in row `i`;
//! local slope `s[i] = max(0, (tm[b] − tm[a]) / (b − a))` with `a = i − SLOPE_SPAN`, `b = i + SLOPE_SPAN` clamped to
//! the rows (a mean over 2·SLOPE_SPAN + 1 coarse rows: a sustained steep tempo raises the limit, a single steep
//! coarse step does not — on real style pairs the latter only licensed needless long holds), and
//!
//! ```text
//! limit_coarse[i] = max(max_run, ⌈s[i]⌉ − 1),      horizontal limit of fine rows 2i and 2i+1 = limit_coarse[i]
//! ```
//!
//! The vertical limits come from the same rule with the roles of rows and columns swapped (the mean row of the
//! path cells in each coarse column). Runs stay ≤ `max_run` wherever the local tempo ratio is ≤ `max_run + 1`.

use crate::dtw::RunLimits;
use crate::{Result, StylewarpError};

/// Half-width, in coarse rows, of the span over which the local slope is measured.
pub(crate) const SLOPE_SPAN: usize = 4;

/// Fine-level run limits (over `n × m`) from a path of the half-resolution `⌈n/2⌉ × ⌈m/2⌉` problem.
///
/// The coarse time map `tm[i]` is the mean column of the path cells in coarse row `i`; its local slope is the
/// **mean slope over ±[`SLOPE_SPAN`] coarse rows**, `s[i] = max(0, (tm[b] − tm[a]) / (b − a))` with
/// `a = i − SLOPE_SPAN`, `b = i + SLOPE_SPAN` clamped to the rows (0 for a single coarse row). Fine rows `2i`
/// and `2i + 1` may then hold for `max(max_run, ⌈s[i]⌉ − 1)` steps; the vertical limits follow from the same
/// rule with rows and columns swapped. A sustained steep tempo raises a limit, a single steep coarse step does
/// not, and runs stay ≤ `max_run` wherever the local tempo ratio is ≤ `max_run + 1`.
///
/// ```ignore
/// use stylewarp::multilevel::slope_run_limits;
/// // A coarse path that advances 4 columns per row: every row may hold for ⌈4⌉ − 1 = 3 steps.
/// let coarse: Vec<(usize, usize)> = (0..3).flat_map(|i| (4 * i..4 * i + 4).map(move |j| (i, j))).collect();
/// let limits = slope_run_limits(&coarse, 6, 24, 2).unwrap();
/// assert_eq!(limits.horizontal, vec![3; 6]);
/// assert_eq!(limits.vertical, vec![2; 24]);
/// assert!(slope_run_limits(&[(0, 0), (3, 0)], 6, 24, 2).is_err()); // coarse row 3 of 3
/// ```
///
/// Errors: [`StylewarpError::InvalidWindow`] when a cell lies outside the `⌈n/2⌉ × ⌈m/2⌉` coarse matrix.
pub(crate) fn slope_run_limits(
    coarse: &[(usize, usize)],
    n: usize,
    m: usize,
    max_run: usize,
) -> Result<RunLimits> {
    let (nc, mc) = (n.div_ceil(2), m.div_ceil(2));
    if let Some(&(i, j)) = coarse.iter().find(|&&(i, j)| i >= nc || j >= mc) {
        return Err(StylewarpError::InvalidWindow(format!(
            "coarse path cell ({i}, {j}) lies outside the {nc} × {mc} coarse matrix of a {n} × {m} problem"
        )));
    }
    let rows = coarse_limits(coarse.iter().map(|&(i, j)| (i, j)), nc, max_run);
    let cols = coarse_limits(coarse.iter().map(|&(i, j)| (j, i)), mc, max_run);
    Ok(RunLimits {
        horizontal: (0..n).map(|i| rows[i / 2]).collect(),
        vertical: (0..m).map(|j| cols[j / 2]).collect(),
    })
}

/// Limits per coarse "row" for cells given as `(row, column)` over `len` rows; see the [module docs](self).
fn coarse_limits(
    cells: impl Iterator<Item = (usize, usize)>,
    len: usize,
    max_run: usize,
) -> Vec<usize> {
    let mut sum = vec![0.0f64; len];
    let mut count = vec![0usize; len];
    for (r, c) in cells {
        sum[r] += c as f64;
        count[r] += 1;
    }
    let tm: Vec<f64> = sum
        .iter()
        .zip(&count)
        .map(|(s, &k)| s / k.max(1) as f64)
        .collect();
    (0..len)
        .map(|i| {
            // The mean slope over rows i − SPAN..=i + SPAN (clamped at the ends): a sustained tempo, not one step.
            let (a, b) = (i.saturating_sub(SLOPE_SPAN), (i + SLOPE_SPAN).min(len - 1));
            let slope = if b > a {
                ((tm[b] - tm[a]) / (b - a) as f64).max(0.0)
            } else {
                0.0
            };
            max_run.max((slope.ceil() as usize).saturating_sub(1))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_slope_over_the_span_follows_the_documented_rule() {
        // Coarse 5 × 12 path: rows hold 1, 1, 6, 2, 2 columns -> tm = [0, 1, 4.5, 8.5, 10.5].
        let mut coarse = vec![(0, 0), (1, 1)];
        coarse.extend((2..8).map(|j| (2, j)));
        coarse.extend([(3, 8), (3, 9), (4, 10), (4, 11)]);
        // SPAN = 4 covers all rows: every slope is (10.5 − 0) / 4 = 2.625 -> ceil − 1 = 2.
        let limits = slope_run_limits(&coarse, 9, 24, 1).unwrap();
        assert_eq!(limits.horizontal, vec![2; 9]);
        // Columns: tm over columns is flat inside row 2, so the vertical slope stays below 1.
        assert_eq!(limits.vertical, vec![1; 24]);
        assert_eq!(
            slope_run_limits(&coarse, 9, 24, 4).unwrap().horizontal,
            vec![4; 9]
        );
    }

    #[test]
    fn a_single_steep_step_in_a_long_path_does_not_raise_the_limit() {
        // 20 diagonal coarse rows with one row holding 6 columns in the middle.
        let mut coarse = Vec::new();
        let mut j = 0;
        for i in 0..20 {
            let width = if i == 10 { 6 } else { 1 };
            coarse.extend((j..j + width).map(|c| (i, c)));
            j += width;
        }
        let limits = slope_run_limits(&coarse, 40, 2 * j, 2).unwrap();
        assert!(
            limits.horizontal.iter().all(|&l| l == 2),
            "{:?}",
            limits.horizontal
        );
    }

    #[test]
    fn single_coarse_row_has_zero_slope() {
        let limits = slope_run_limits(&[(0, 0), (0, 1)], 1, 4, 2).unwrap();
        assert_eq!(limits.horizontal, vec![2]);
        assert_eq!(limits.vertical, vec![2; 4]);
    }
}
