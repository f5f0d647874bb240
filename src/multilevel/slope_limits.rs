//! Per-row and per-column run limits derived from a coarse path's local slope (the default Adaptive DTW
//! schedule, [`super::Schedule::SlopeAdaptiveRuns`]).
//!
//! A run limit `L` lets a path advance at most `L + 1` frames of one series per frame of the other, so a
//! uniform `max_run = L` is infeasible (or forces a distorted path) wherever the local tempo ratio exceeds
//! `L + 1`. The coarse level has already resolved the global timing, so its path tells where the tempo is
//! steep. For every coarse row `i` the coarse time map `tm[i]` is the mean column of the path cells in row `i`;
//! its slope `s = max(0, gradient(tm))` (central differences, one-sided at the ends, as `numpy.gradient`) is
//! widened by a running maximum over rows `i − 1..=i + 1`, and
//!
//! ```text
//! limit_coarse[i] = max(max_run, ⌈s[i]⌉ − 1),      horizontal limit of fine rows 2i and 2i+1 = limit_coarse[i]
//! ```
//!
//! The vertical limits come from the same rule with the roles of rows and columns swapped (the mean row of the
//! path cells in each coarse column). Runs stay ≤ `max_run` wherever the local tempo ratio is ≤ `max_run + 1`.

use crate::dtw::RunLimits;

/// Fine-level run limits (over `n × m`) from a path of the half-resolution `⌈n/2⌉ × ⌈m/2⌉` problem.
///
/// ```
/// use stylewarp::multilevel::slope_run_limits;
/// // A coarse path that advances 4 columns per row: every row may hold for ⌈4⌉ − 1 = 3 steps.
/// let coarse: Vec<(usize, usize)> = (0..3).flat_map(|i| (4 * i..4 * i + 4).map(move |j| (i, j))).collect();
/// let limits = slope_run_limits(&coarse, 6, 24, 2);
/// assert_eq!(limits.horizontal, vec![3; 6]);
/// assert_eq!(limits.vertical, vec![2; 24]);
/// ```
pub fn slope_run_limits(
    coarse: &[(usize, usize)],
    n: usize,
    m: usize,
    max_run: usize,
) -> RunLimits {
    let (nc, mc) = (n.div_ceil(2), m.div_ceil(2));
    let rows = coarse_limits(coarse.iter().map(|&(i, j)| (i, j)), nc, max_run);
    let cols = coarse_limits(coarse.iter().map(|&(i, j)| (j, i)), mc, max_run);
    RunLimits {
        horizontal: (0..n).map(|i| rows[i / 2]).collect(),
        vertical: (0..m).map(|j| cols[j / 2]).collect(),
    }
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
    let slope: Vec<f64> = (0..len)
        .map(|i| {
            let g = match (i, len) {
                (_, 1) => 0.0,
                (0, _) => tm[1] - tm[0],
                (i, len) if i == len - 1 => tm[i] - tm[i - 1],
                (i, _) => 0.5 * (tm[i + 1] - tm[i - 1]),
            };
            g.max(0.0)
        })
        .collect();
    (0..len)
        .map(|i| {
            let widened = slope[i.saturating_sub(1)..(i + 2).min(len)]
                .iter()
                .copied()
                .fold(0.0, f64::max);
            max_run.max((widened.ceil() as usize).saturating_sub(1))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_and_running_max_follow_the_documented_rule() {
        // Coarse 5 × 12 path: rows hold 1, 1, 6, 2, 2 columns -> tm = [0, 1, 4.5, 8.5, 10.5].
        let mut coarse = vec![(0, 0), (1, 1)];
        coarse.extend((2..8).map(|j| (2, j)));
        coarse.extend([(3, 8), (3, 9), (4, 10), (4, 11)]);
        // gradient = [1, 2.25, 3.75, 3, 2]; running max = [2.25, 3.75, 3.75, 3.75, 3]; ceil - 1 = [2, 3, 3, 3, 2].
        let limits = slope_run_limits(&coarse, 9, 24, 1);
        assert_eq!(limits.horizontal, vec![2, 2, 3, 3, 3, 3, 3, 3, 2]);
        // Columns: each coarse column except 2..8 sees one row; tm over columns is flat inside row 2, so the
        // vertical slope never exceeds 1 and the limit stays at max_run.
        assert_eq!(limits.vertical, vec![1; 24]);
        assert_eq!(slope_run_limits(&coarse, 9, 24, 4).horizontal, vec![4; 9]);
    }

    #[test]
    fn single_coarse_row_has_zero_slope() {
        let limits = slope_run_limits(&[(0, 0), (0, 1)], 1, 4, 2);
        assert_eq!(limits.horizontal, vec![2]);
        assert_eq!(limits.vertical, vec![2; 4]);
    }
}
