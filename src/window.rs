//! Search windows for the dynamic programme: an inclusive column range per row.
//!
//! Every DTW variant of the crate runs over a [`Window`]: the full matrix, the slanted band of Sakoe–Chiba
//! style (`|j − i·(m−1)/(n−1)| ≤ r`) and the windows that the multi-level algorithms project from coarser
//! paths. A valid window is **monotone** (`lo` and `hi` non-decreasing), **connected** (`lo[i+1] ≤ hi[i] + 1`)
//! and covers both corners (`lo[0] = 0`, `hi[n−1] = m−1`); these conditions guarantee that at least one
//! warping path with steps (1,0), (0,1), (1,1) lies inside it.
//!
//! A window also says where a path may start and end ([`Ends`]): at the corners (the default), or — with
//! open ends, for subsequence matching — at any cell of the first row inside the window (open begin) and at
//! any cell of the last row inside the window (open end). The first sequence (rows) is always matched
//! whole; the second one's lead-in and lead-out are free.

use crate::control::try_vec;
use crate::{Result, StylewarpError};

/// An inclusive column range `lo[i]..=hi[i]` for every row `i` of an `n × m` cost matrix.
///
/// Construction validates the window in O(n); the ranges are stored as given (two `Vec<usize>`), so the
/// multi-level code can build windows from projected paths cheaply.
///
/// ```
/// use stylewarp::Window;
/// let w = Window::band(5, 9, 1).unwrap();
/// assert_eq!(w.row(0), (0, 1));
/// assert_eq!(w.row(4), (7, 8));
/// assert_eq!(Window::full(3, 4).unwrap().n_cells(), 12);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Window {
    lo: Vec<usize>,
    hi: Vec<usize>,
    n_cols: usize,
    ends: Ends,
}

/// Where a warping path may start and end (see the [module docs](self)).
///
/// Closed ends (the default) pin the path to `(0, 0)` and `(n−1, m−1)`. With `begin` open, the path starts
/// at any cell `(0, j)` of row 0 inside the window with a fresh cost (no accumulated cost from the left);
/// with `end` open it ends at the cheapest cell `(n−1, j)` of the last row inside the window. Both open is
/// subsequence DTW: `x` matched whole inside `y`.
///
/// ```
/// use ndarray::array;
/// use stylewarp::{dtw, Ends, StepRule, Window};
/// let x = array![[1.0], [2.0]];
/// let y = array![[5.0], [1.0], [2.0], [7.0]];
/// let window = Window::full(2, 4).unwrap().with_ends(Ends::OPEN);
/// let a = dtw(x.view(), y.view(), &window, &StepRule::Symmetric).unwrap();
/// assert_eq!((a.cost, a.path), (0.0, vec![(0, 1), (1, 2)]));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Ends {
    /// The path may start at any column of row 0.
    pub begin: bool,
    /// The path may end at any column of the last row.
    pub end: bool,
}

impl Ends {
    /// Both ends pinned to the corners (the default).
    pub const CLOSED: Ends = Ends {
        begin: false,
        end: false,
    };
    /// Both ends free: subsequence DTW.
    pub const OPEN: Ends = Ends {
        begin: true,
        end: true,
    };

    /// Whether either end is open.
    pub fn any_open(self) -> bool {
        self.begin || self.end
    }
}

impl Window {
    /// The full `n × m` matrix (every cell allowed).
    ///
    /// Errors: [`StylewarpError::InvalidWindow`] when `n` or `m` is 0 (a path needs at least one cell), and
    /// [`StylewarpError::OutOfMemory`] when the `2n` bounds cannot be allocated.
    ///
    /// ```
    /// use stylewarp::Window;
    /// assert_eq!(Window::full(2, 3).unwrap().row(1), (0, 2));
    /// assert!(Window::full(0, 5).is_err());
    /// ```
    pub fn full(n: usize, m: usize) -> Result<Window> {
        if n == 0 || m == 0 {
            return Err(StylewarpError::InvalidWindow(format!(
                "a window needs at least one row and one column, got {n} × {m}"
            )));
        }
        Ok(Window {
            lo: try_vec(n, 0, "the window's lower bounds")?,
            hi: try_vec(n, m - 1, "the window's upper bounds")?,
            n_cols: m,
            ends: Ends::CLOSED,
        })
    }

    /// The slanted band of cells with `|j − i·(m−1)/(n−1)| ≤ radius` (computed in exact integer arithmetic).
    ///
    /// With a single row (`n == 1`) or a single column (`m == 1`) every path is forced, so the band is the
    /// full matrix whatever the radius. When the band has gaps (a steep band with a small radius), the error
    /// names the smallest radius that connects it.
    ///
    /// ```
    /// use stylewarp::Window;
    /// // 3 rows over 9 columns: the diagonal moves 4 columns per row, so radius 1 leaves gaps.
    /// let err = Window::band(3, 9, 1).unwrap_err();
    /// assert!(err.to_string().contains("band radius of at least 2"));
    /// assert!(Window::band(3, 9, 2).is_ok());
    /// ```
    pub fn band(n: usize, m: usize, radius: usize) -> Result<Window> {
        if n == 0 || m == 0 {
            return Err(StylewarpError::InvalidWindow(format!(
                "a band needs at least one row and one column, got {n} × {m}"
            )));
        }
        if n == 1 || m == 1 {
            return Window::full(n, m);
        }
        let window = Self::band_ranges(n, m, radius);
        if window.first_gap().is_none() {
            return Ok(window);
        }
        let min_radius = Self::min_connected_band(n, m);
        Err(StylewarpError::InvalidWindow(format!(
            "a band of radius {radius} over {n} × {m} cells is not connected (the diagonal moves {:.3} columns \
             per row); use a band radius of at least {min_radius}",
            (m - 1) as f64 / (n - 1) as f64
        )))
    }

    /// The smallest radius for which [`Window::band`] over `n × m` cells is connected.
    pub fn min_connected_band(n: usize, m: usize) -> usize {
        if n <= 1 || m <= 1 {
            return 0;
        }
        // Connectedness is monotone in the radius; radius max(n, m) is the full matrix.
        let (mut lo, mut hi) = (0usize, n.max(m));
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if Self::band_ranges(n, m, mid).first_gap().is_none() {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    }

    /// Band ranges without validation (rows may be empty or disconnected for small radii).
    fn band_ranges(n: usize, m: usize, radius: usize) -> Window {
        // |j(n-1) - i(m-1)| <= r(n-1)  <=>  ceil((i(m-1) - r(n-1)) / (n-1)) <= j <= floor((i(m-1) + r(n-1)) / (n-1))
        let den = (n - 1) as u128;
        let (m1, r) = ((m - 1) as u128, radius as u128);
        let mut lo = Vec::new();
        let mut hi = Vec::new();
        for i in 0..n as u128 {
            let centre = i * m1;
            let low = centre.saturating_sub(r * den).div_ceil(den);
            let high = ((centre + r * den) / den).min(m1);
            lo.push(low as usize);
            hi.push(high as usize);
        }
        Window {
            lo,
            hi,
            n_cols: m,
            ends: Ends::CLOSED,
        }
    }

    /// First row `i` whose range is empty or does not connect to row `i − 1`.
    fn first_gap(&self) -> Option<usize> {
        (0..self.lo.len())
            .find(|&i| self.lo[i] > self.hi[i] || (i > 0 && self.lo[i] > self.hi[i - 1] + 1))
    }

    /// A window from explicit inclusive ranges `lo[i]..=hi[i]` over `n_cols` columns, validated in O(n).
    ///
    /// ```
    /// use stylewarp::Window;
    /// let w = Window::from_ranges(vec![0, 0, 2], vec![1, 3, 3], 4).unwrap();
    /// assert_eq!(w.n_cells(), 2 + 4 + 2);
    /// assert!(Window::from_ranges(vec![0, 3], vec![1, 3], 4).is_err()); // gap between rows 0 and 1
    /// ```
    pub fn from_ranges(lo: Vec<usize>, hi: Vec<usize>, n_cols: usize) -> Result<Window> {
        let bad = |msg: String| Err(StylewarpError::InvalidWindow(msg));
        let n = lo.len();
        if n == 0 || n_cols == 0 {
            return bad(format!(
                "the window needs at least one row and one column, got {n} rows over {n_cols} columns"
            ));
        }
        if hi.len() != n {
            return bad(format!(
                "lo has {n} rows but hi has {}; give one (lo, hi) pair per row",
                hi.len()
            ));
        }
        if lo[0] != 0 {
            return bad(format!(
                "row 0 starts at column {} but a path starts at (0, 0): set lo[0] = 0",
                lo[0]
            ));
        }
        if hi[n - 1] != n_cols - 1 {
            return bad(format!(
                "the last row ends at column {} but a path ends at column {}: set hi[{}] = {}",
                hi[n - 1],
                n_cols - 1,
                n - 1,
                n_cols - 1
            ));
        }
        for i in 0..n {
            if lo[i] > hi[i] {
                return bad(format!(
                    "row {i} is empty (lo = {} > hi = {}); every row needs lo ≤ hi",
                    lo[i], hi[i]
                ));
            }
            if hi[i] >= n_cols {
                return bad(format!(
                    "row {i} ends at column {} but there are only {n_cols} columns",
                    hi[i]
                ));
            }
            if i > 0 {
                if lo[i] < lo[i - 1] || hi[i] < hi[i - 1] {
                    return bad(format!(
                        "rows {} and {i} are not monotone ({}..={} then {}..={}); lo and hi must be non-decreasing",
                        i - 1,
                        lo[i - 1],
                        hi[i - 1],
                        lo[i],
                        hi[i]
                    ));
                }
                if lo[i] > hi[i - 1] + 1 {
                    return bad(format!(
                        "rows {} and {i} are not connected (row {} ends at column {}, row {i} starts at {}); \
                         need lo[i] ≤ hi[i-1] + 1",
                        i - 1,
                        i - 1,
                        hi[i - 1],
                        lo[i]
                    ));
                }
            }
        }
        Ok(Window {
            lo,
            hi,
            n_cols,
            ends: Ends::CLOSED,
        })
    }

    /// The same cells with the path's start and end as given by `ends` (see [`Ends`]).
    pub fn with_ends(mut self, ends: Ends) -> Window {
        self.ends = ends;
        self
    }

    /// Where a path inside this window may start and end (closed unless set by [`Window::with_ends`]).
    pub fn ends(&self) -> Ends {
        self.ends
    }

    /// Number of rows `n` (frames of the first sequence).
    pub fn n_rows(&self) -> usize {
        self.lo.len()
    }

    /// Number of columns `m` (frames of the second sequence).
    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// The inclusive column range `(lo, hi)` of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> (usize, usize) {
        (self.lo[i], self.hi[i])
    }

    /// Lower column bounds, one per row.
    pub fn lo(&self) -> &[usize] {
        &self.lo
    }

    /// Upper column bounds (inclusive), one per row.
    pub fn hi(&self) -> &[usize] {
        &self.hi
    }

    /// Number of cells inside the window.
    pub fn n_cells(&self) -> usize {
        self.lo.iter().zip(&self.hi).map(|(l, h)| h - l + 1).sum()
    }

    /// Whether cell `(i, j)` lies inside the window.
    pub fn contains(&self, i: usize, j: usize) -> bool {
        i < self.n_rows() && self.lo[i] <= j && j <= self.hi[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_matches_definition() {
        for (n, m, r) in [(5, 9, 2), (9, 5, 1), (7, 7, 0), (10, 31, 3), (31, 10, 1)] {
            let w = Window::band(n, m, r).unwrap();
            for i in 0..n {
                for j in 0..m {
                    let dist = (j as f64 - i as f64 * (m - 1) as f64 / (n - 1) as f64).abs();
                    assert_eq!(
                        w.contains(i, j),
                        dist <= r as f64 + 1e-9,
                        "n={n} m={m} r={r} cell ({i},{j})"
                    );
                }
            }
        }
    }

    #[test]
    fn band_names_smallest_connecting_radius() {
        let need = Window::min_connected_band(4, 20);
        assert!(Window::band(4, 20, need).is_ok());
        let err = Window::band(4, 20, need - 1).unwrap_err().to_string();
        assert!(err.contains(&format!("at least {need}")), "{err}");
        assert_eq!(Window::band(1, 5, 0).unwrap(), Window::full(1, 5).unwrap());
        assert_eq!(Window::band(5, 1, 0).unwrap(), Window::full(5, 1).unwrap());
    }

    #[test]
    fn from_ranges_rejects_each_defect() {
        let cases: [(Vec<usize>, Vec<usize>, &str); 6] = [
            (vec![1, 1], vec![2, 3], "set lo[0] = 0"),
            (vec![0, 1], vec![1, 2], "set hi[1] = 3"),
            (vec![0, 3], vec![1, 3], "not connected"),
            (vec![0, 2, 1], vec![2, 3, 3], "not monotone"),
            (vec![0, 2, 2], vec![3, 1, 3], "empty"),
            (vec![0, 0], vec![3, 4], "set hi[1] = 3"),
        ];
        for (lo, hi, needle) in cases {
            let err = Window::from_ranges(lo.clone(), hi.clone(), 4)
                .unwrap_err()
                .to_string();
            assert!(err.contains(needle), "{lo:?} {hi:?}: {err}");
        }
        assert!(Window::from_ranges(vec![0], vec![0, 1], 2).is_err());
        let w = Window::from_ranges(vec![0, 0, 2], vec![1, 3, 3], 4).unwrap();
        assert_eq!((w.n_rows(), w.n_cols(), w.n_cells()), (3, 4, 8));
    }
}
