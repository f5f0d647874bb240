//! From a path to the search window of the next (finer) level: FastDTW's projection and expansion.
//!
//! [`project_path`] marks, for every cell `(i, j)` of a coarse path, its 2 × 2 block of fine cells
//! `{2i, 2i+1} × {2j, 2j+1}` (clipped at odd tails) and, where the coarse path moves diagonally from `(i, j)` to
//! `(i+1, j+1)`, the two connector cells `(2i+1, 2j+2)` and `(2i+2, 2j+1)`, so that consecutive blocks share an
//! edge rather than a corner (Salvador & Chan's `ExpandedResWindow`). Because a warping path is monotone, the
//! marked cells of every fine row form one contiguous column range, so the projection is stored as per-row
//! ranges ([`Ranges`]) in O(n) memory. [`expand`] then grows the marked set by `radius` cells in every direction
//! (the Minkowski sum with a square of side `2·radius + 1`, the reference code's `expandWindow`) and returns
//! it as a validated [`Window`]. Everything is O(n + m) time and memory; no n × m structure is ever built.

use super::coarsen::block_len;
use crate::window::Window;
use crate::{Result, StylewarpError};

/// Inclusive column ranges `lo[i]..=hi[i]`, one per row, of a monotone connected set of cells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Ranges {
    /// First marked column of each row.
    pub lo: Vec<usize>,
    /// Last marked column of each row (inclusive).
    pub hi: Vec<usize>,
}

impl Ranges {
    /// `n` rows with no cell marked yet (every `lo` above every `hi`).
    fn unmarked(n: usize) -> Ranges {
        Ranges {
            lo: vec![usize::MAX; n],
            hi: vec![0; n],
        }
    }

    /// Marks cell `(i, j)`.
    fn mark(&mut self, i: usize, j: usize) {
        self.lo[i] = self.lo[i].min(j);
        self.hi[i] = self.hi[i].max(j);
    }

    /// Whether cell `(i, j)` is marked (for the tests).
    #[cfg(test)]
    pub(crate) fn contains(&self, i: usize, j: usize) -> bool {
        i < self.lo.len() && self.lo[i] <= j && j <= self.hi[i]
    }
}

/// The cells of `path` itself as per-row ranges over `n` rows (each row's first and last path column).
///
/// Errors: [`StylewarpError::InvalidWindow`] when a cell lies beyond row `n − 1` or a row holds no cell
/// (the path must be a warping path of an `n`-row problem, which visits every row).
///
/// ```ignore
/// use stylewarp::multilevel::path_ranges;
/// assert_eq!(path_ranges(&[(0, 0), (0, 1), (1, 2)], 2).unwrap().hi, vec![1, 2]);
/// assert!(path_ranges(&[(0, 0), (5, 1)], 2).is_err());
/// ```
pub(crate) fn path_ranges(path: &[(usize, usize)], n: usize) -> Result<Ranges> {
    let mut ranges = Ranges::unmarked(n);
    for &(i, j) in path {
        if i >= n {
            return Err(StylewarpError::InvalidWindow(format!(
                "path cell ({i}, {j}) lies beyond the last row {}; give a path of the {n}-row problem",
                n.saturating_sub(1)
            )));
        }
        ranges.mark(i, j);
    }
    if let Some(row) = (0..n).find(|&i| ranges.lo[i] > ranges.hi[i]) {
        return Err(StylewarpError::InvalidWindow(format!(
            "the path has no cell in row {row}; a warping path visits every row"
        )));
    }
    Ok(ranges)
}

/// Projects a coarse warping path onto the `n × m` fine matrix (the coarse matrix is `⌈n/2⌉ × ⌈m/2⌉`): each
/// coarse cell `(i, j)`'s 2 × 2 block `{2i, 2i+1} × {2j, 2j+1}` (clipped at odd tails) plus, after a diagonal
/// coarse step from `(i − 1, j − 1)`, the connector cells `(2i − 1, 2j)` and `(2i, 2j − 1)`.
///
/// ```ignore
/// use stylewarp::multilevel::project_path;
/// // Coarse 2 × 2 diagonal path onto a 3 × 4 matrix (odd number of rows: the last block is one row high).
/// let r = project_path(&[(0, 0), (1, 1)], 3, 4).unwrap();
/// assert_eq!((r.lo, r.hi), (vec![0, 0, 1], vec![1, 2, 3]));
/// assert!(project_path(&[(0, 0), (2, 1)], 3, 4).is_err()); // row 2 is beyond the 2 coarse rows
/// ```
///
/// Errors: [`StylewarpError::InvalidWindow`] when a cell lies outside the `⌈n/2⌉ × ⌈m/2⌉` coarse matrix.
pub(crate) fn project_path(coarse: &[(usize, usize)], n: usize, m: usize) -> Result<Ranges> {
    let (nc, mc) = (n.div_ceil(2), m.div_ceil(2));
    if let Some(&(i, j)) = coarse.iter().find(|&&(i, j)| i >= nc || j >= mc) {
        return Err(StylewarpError::InvalidWindow(format!(
            "coarse path cell ({i}, {j}) lies outside the {nc} × {mc} coarse matrix of a {n} × {m} problem"
        )));
    }
    let mut ranges = Ranges::unmarked(n);
    let mut previous: Option<(usize, usize)> = None;
    for &(i, j) in coarse {
        let (fi, fj) = (2 * i, 2 * j);
        let (rows, cols) = (block_len(i, n), block_len(j, m));
        for r in fi..fi + rows {
            ranges.mark(r, fj);
            ranges.mark(r, fj + cols - 1);
        }
        if let Some((pi, pj)) = previous {
            if i == pi + 1 && j == pj + 1 {
                // Connectors between the blocks of (pi, pj) and (i, j): (2pi+1, 2pj+2) and (2pi+2, 2pj+1).
                ranges.mark(fi - 1, fj);
                ranges.mark(fi, fj - 1);
            }
        }
        previous = Some((i, j));
    }
    Ok(ranges)
}

/// Grows `ranges` (over `m` columns) by `radius` cells in every direction, including diagonally, and returns
/// the result as a [`Window`].
///
/// The ranges must be monotone (non-decreasing `lo` and `hi`) and connected, as projections and paths are;
/// then the row `i` of the grown set is `lo[i − radius] − radius ..= hi[i + radius] + radius` (indices and
/// columns clipped to the matrix), which [`Window::from_ranges`] validates.
///
/// ```ignore
/// use stylewarp::multilevel::{expand, path_ranges};
/// let path = [(0, 0), (1, 1), (2, 2), (3, 3)];
/// let w = expand(&path_ranges(&path, 4).unwrap(), 1, 4).unwrap();
/// assert_eq!((w.lo(), w.hi()), (&[0, 0, 0, 1][..], &[2, 3, 3, 3][..]));
/// ```
pub(crate) fn expand(ranges: &Ranges, radius: usize, m: usize) -> Result<Window> {
    grow(
        ranges,
        m,
        |lo, i| lo[i.saturating_sub(radius)].saturating_sub(radius),
        |hi, i, last| hi[i.saturating_add(radius).min(last)].saturating_add(radius),
    )
}

/// Grows `ranges` (over `m` columns) by `radius` cells along each axis separately — the union of the set
/// shifted by up to `radius` rows and of the set shifted by up to `radius` columns (a Minkowski sum with a
/// cross instead of a square) — and returns it as a [`Window`].
///
/// Around a path of slope `s` this holds about `2·radius·max(1, s)` cells per row instead of the
/// `2·radius·(1 + s)` of [`expand`]: the compensation passes of Adaptive DTW, which only re-refine an already
/// full-resolution path, use it. Row `i` is `min(lo[i − radius], lo[i] − radius) ..= max(hi[i + radius],
/// hi[i] + radius)`; the input must be monotone and connected, as for [`expand`].
///
/// ```ignore
/// use stylewarp::multilevel::{expand_cross, path_ranges};
/// let path = [(0, 0), (1, 1), (2, 2), (3, 3), (4, 4)];
/// let w = expand_cross(&path_ranges(&path, 5).unwrap(), 1, 5).unwrap();
/// assert_eq!((w.lo(), w.hi()), (&[0, 0, 1, 2, 3][..], &[1, 2, 3, 4, 4][..]));
/// ```
pub(crate) fn expand_cross(ranges: &Ranges, radius: usize, m: usize) -> Result<Window> {
    grow(
        ranges,
        m,
        |lo, i| lo[i.saturating_sub(radius)].min(lo[i].saturating_sub(radius)),
        |hi, i, last| hi[i.saturating_add(radius).min(last)].max(hi[i].saturating_add(radius)),
    )
}

/// The window over `m` columns whose row `i` is `row_lo(lo, i) ..= row_hi(hi, i, n − 1)`, the latter clipped
/// to the last column: the shared frame of [`expand`] and [`expand_cross`].
fn grow(
    ranges: &Ranges,
    m: usize,
    row_lo: impl Fn(&[usize], usize) -> usize,
    row_hi: impl Fn(&[usize], usize, usize) -> usize,
) -> Result<Window> {
    let n = ranges.lo.len();
    if ranges.hi.len() != n {
        return Err(StylewarpError::InvalidWindow(format!(
            "the ranges have {n} lower but {} upper bounds; give one (lo, hi) pair per row",
            ranges.hi.len()
        )));
    }
    let lo = (0..n).map(|i| row_lo(&ranges.lo, i)).collect();
    // With m = 0 every row clips to column 0 and `Window::from_ranges` names the missing columns.
    let hi = (0..n)
        .map(|i| row_hi(&ranges.hi, i, n - 1).min(m.saturating_sub(1)))
        .collect();
    Window::from_ranges(lo, hi, m)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // the brute-force references index cells the plain way
mod tests {
    use super::*;

    /// Brute force: the set of fine cells the reference code marks, and its square dilation.
    fn marked_cells(coarse: &[(usize, usize)], n: usize, m: usize) -> Vec<Vec<bool>> {
        let mut cells = vec![vec![false; m]; n];
        for (w, &(i, j)) in coarse.iter().enumerate() {
            for r in 2 * i..(2 * i + 2).min(n) {
                for c in 2 * j..(2 * j + 2).min(m) {
                    cells[r][c] = true;
                }
            }
            if w > 0 && coarse[w - 1] == (i.wrapping_sub(1), j.wrapping_sub(1)) {
                cells[2 * i - 1][2 * j] = true;
                cells[2 * i][2 * j - 1] = true;
            }
        }
        cells
    }

    fn dilate(cells: &[Vec<bool>], radius: usize) -> Vec<Vec<bool>> {
        let (n, m) = (cells.len(), cells[0].len());
        let mut out = vec![vec![false; m]; n];
        for i in 0..n {
            for j in 0..m {
                if cells[i][j] {
                    for r in i.saturating_sub(radius)..(i + radius + 1).min(n) {
                        for c in j.saturating_sub(radius)..(j + radius + 1).min(m) {
                            out[r][c] = true;
                        }
                    }
                }
            }
        }
        out
    }

    /// Asserts that `window` holds exactly the `true` cells of `cells`.
    fn assert_window_is(window: &Window, cells: &[Vec<bool>], context: &str) {
        for (i, row) in cells.iter().enumerate() {
            for (j, &inside) in row.iter().enumerate() {
                assert_eq!(window.contains(i, j), inside, "{context} cell ({i},{j})");
            }
        }
    }

    /// A deterministic pseudo-random warping path over `n × m`.
    fn some_path(n: usize, m: usize, seed: u64) -> Vec<(usize, usize)> {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let (mut i, mut j) = (0, 0);
        let mut path = vec![(0, 0)];
        while (i, j) != (n - 1, m - 1) {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let step = (state >> 33) % 3;
            if i == n - 1 || (step == 1 && j < m - 1) {
                j += 1;
            } else if j == m - 1 || step == 2 {
                i += 1;
            } else {
                i += 1;
                j += 1;
            }
            path.push((i, j));
        }
        path
    }

    #[test]
    fn projection_matches_reference_marking_including_odd_tails() {
        for (n, m, seed) in [
            (7usize, 9usize, 1),
            (8, 8, 2),
            (9, 4, 3),
            (5, 13, 4),
            (2, 3, 5),
            (12, 7, 6),
        ] {
            let (nc, mc) = (n.div_ceil(2), m.div_ceil(2));
            let coarse = some_path(nc, mc, seed);
            let ranges = project_path(&coarse, n, m).unwrap();
            let cells = marked_cells(&coarse, n, m);
            for (i, row) in cells.iter().enumerate() {
                for (j, &marked) in row.iter().enumerate() {
                    assert_eq!(
                        ranges.contains(i, j),
                        marked,
                        "n={n} m={m} seed={seed} cell ({i},{j})"
                    );
                }
            }
            // The projection contains the coarse path's cells, scaled.
            for &(i, j) in &coarse {
                assert!(ranges.contains(2 * i, 2 * j));
            }
        }
    }

    #[test]
    fn expansion_is_the_square_dilation_and_a_valid_window() {
        for (n, m, seed, radius) in [
            (7usize, 9usize, 1, 1),
            (8, 8, 2, 0),
            (9, 4, 3, 2),
            (15, 13, 4, 3),
            (12, 7, 6, 30),
        ] {
            let coarse = some_path(n.div_ceil(2), m.div_ceil(2), seed);
            let window = expand(&project_path(&coarse, n, m).unwrap(), radius, m).unwrap();
            let dilated = dilate(&marked_cells(&coarse, n, m), radius);
            assert_window_is(&window, &dilated, &format!("n={n} m={m} r={radius}"));
        }
    }

    #[test]
    fn cross_expansion_is_the_union_of_row_and_column_shifts() {
        for (n, m, seed, radius) in [
            (20usize, 11usize, 9, 2),
            (13, 30, 3, 4),
            (25, 25, 5, 0),
            (9, 9, 1, 20),
        ] {
            let path = some_path(n, m, seed);
            let window = expand_cross(&path_ranges(&path, n).unwrap(), radius, m).unwrap();
            let mut cells = vec![vec![false; m]; n];
            for &(i, j) in &path {
                for r in i.saturating_sub(radius)..(i + radius + 1).min(n) {
                    cells[r][j] = true;
                }
                for c in j.saturating_sub(radius)..(j + radius + 1).min(m) {
                    cells[i][c] = true;
                }
            }
            assert_window_is(&window, &cells, &format!("n={n} m={m} r={radius}"));
        }
    }

    #[test]
    fn malformed_ranges_are_errors_not_panics() {
        let ranges = Ranges {
            lo: vec![0, 0, 1],
            hi: vec![1, 2],
        };
        for grown in [expand(&ranges, 1, 3), expand_cross(&ranges, 1, 3)] {
            let err = grown.unwrap_err().to_string();
            assert!(err.contains("3 lower but 2 upper bounds"), "{err}");
        }
        let path = path_ranges(&[(0, 0), (1, 0)], 2).unwrap();
        assert!(expand(&path, 1, 0)
            .unwrap_err()
            .to_string()
            .contains("at least one row and one column"));
    }

    #[test]
    fn out_of_range_cells_are_errors_not_panics() {
        let err = path_ranges(&[(0, 0), (7, 1)], 3).unwrap_err().to_string();
        assert!(
            err.contains("(7, 1)") && err.contains("last row 2"),
            "{err}"
        );
        let err = path_ranges(&[(0, 0), (2, 1)], 3).unwrap_err().to_string();
        assert!(err.contains("no cell in row 1"), "{err}");
        // 5 × 4 fine matrix: the coarse one is 3 × 2.
        for cell in [(3, 0), (0, 2), (usize::MAX, 0)] {
            let err = project_path(&[(0, 0), cell], 5, 4).unwrap_err().to_string();
            assert!(err.contains("outside the 3 × 2 coarse matrix"), "{err}");
            let err = crate::multilevel::slope_run_limits(&[(0, 0), cell], 5, 4, 2)
                .unwrap_err()
                .to_string();
            assert!(err.contains("outside the 3 × 2 coarse matrix"), "{err}");
        }
    }

    #[test]
    fn window_from_a_fine_path_contains_the_path() {
        let path = some_path(20, 11, 9);
        let window = expand(&path_ranges(&path, 20).unwrap(), 2, 11).unwrap();
        assert!(path.iter().all(|&(i, j)| window.contains(i, j)));
        let exact = expand(&path_ranges(&path, 20).unwrap(), 0, 11).unwrap();
        assert_eq!(exact.n_cells(), path.len());
    }
}
