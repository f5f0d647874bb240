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

use crate::control::{sat_mul, try_vec, try_with_capacity};
use crate::{Result, RunControl, StylewarpError};

/// A radius beyond `m` columns widens nothing (every row is then the whole row): clamp it, so that
/// `r · (n − 1)` cannot overflow `u128` for any `usize` radius.
fn m1_bound(m: usize) -> u128 {
    m as u128
}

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
        Window::full_with(n, m, &RunControl::default())
    }

    /// [`Window::full`] with the bounds' `16 n` bytes counted against `control`'s memory budget
    /// ([`StylewarpError::MemoryLimit`] above it, nothing allocated).
    pub fn full_with(n: usize, m: usize, control: &RunControl) -> Result<Window> {
        if n == 0 || m == 0 {
            return Err(StylewarpError::InvalidWindow(format!(
                "a window needs at least one row and one column, got {n} × {m}"
            )));
        }
        Self::reserve_bounds(n, control)?;
        Ok(Window {
            lo: try_vec(n, 0, "the window's lower bounds")?,
            hi: try_vec(n, m - 1, "the window's upper bounds")?,
            n_cols: m,
            ends: Ends::CLOSED,
        })
    }

    /// `Err(MemoryLimit)` when the `2n` bounds of an `n`-row window exceed `control`'s budget.
    fn reserve_bounds(n: usize, control: &RunControl) -> Result<()> {
        control.reserve(sat_mul(n, 2 * std::mem::size_of::<usize>()), || {
            format!("the column bounds of a window of {n} rows")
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
        Window::band_with(n, m, radius, &RunControl::default())
    }

    /// [`Window::band`] with the bounds' `16 n` bytes counted against `control`'s memory budget
    /// ([`StylewarpError::MemoryLimit`] above it, nothing allocated; [`StylewarpError::OutOfMemory`] when
    /// the system refuses them).
    ///
    /// ```
    /// use stylewarp::{RunControl, StylewarpError, Window};
    /// let err = Window::band(400_000_000, 400_000_000, 0).unwrap_err(); // 6 GiB of bounds > 1 GiB
    /// assert!(matches!(err, StylewarpError::MemoryLimit { .. }));
    /// let small = RunControl::default().memory_limit(1000);
    /// assert!(Window::band_with(100, 100, 3, &small).is_err());
    /// ```
    pub fn band_with(n: usize, m: usize, radius: usize, control: &RunControl) -> Result<Window> {
        if n == 0 || m == 0 {
            return Err(StylewarpError::InvalidWindow(format!(
                "a band needs at least one row and one column, got {n} × {m}"
            )));
        }
        if n == 1 || m == 1 {
            return Window::full_with(n, m, control);
        }
        let min_radius = Self::min_connected_band(n, m);
        if radius < min_radius {
            return Err(StylewarpError::InvalidWindow(format!(
                "a band of radius {radius} over {n} × {m} cells is not connected (the diagonal moves {:.3} \
                 columns per row); use a band radius of at least {min_radius}",
                (m - 1) as f64 / (n - 1) as f64
            )));
        }
        Self::reserve_bounds(n, control)?;
        let window = Self::band_ranges(n, m, radius)?;
        debug_assert!(window.first_gap().is_none());
        Ok(window)
    }

    /// The smallest radius for which [`Window::band`] over `n × m` cells is connected, in O(1) and without
    /// allocating.
    ///
    /// With `d = n − 1` and `m − 1 = Q·d + R`, consecutive rows `i`, `i + 1` of the radius-`r` band connect
    /// when `2r ≥ ⌈((i+1)(m−1))/d⌉ − ⌊i(m−1)/d⌋ − 1`. Over all rows the largest right side is `Q + c − 1`,
    /// with `c = 0` when `R = 0`, `1` when `R` divides `d` and `2` otherwise (the residues `i(m−1) mod d`
    /// are the multiples of `gcd(R, d)` below `d`). Rows are empty at radius 0 unless `R = 0`. Checked against
    /// the row-by-row definition for every `n, m` below 80 in the tests.
    ///
    /// ```
    /// use stylewarp::Window;
    /// assert_eq!(Window::min_connected_band(3, 9), 2);
    /// assert_eq!(Window::min_connected_band(usize::MAX, 3), 1);
    /// ```
    pub fn min_connected_band(n: usize, m: usize) -> usize {
        if n <= 1 || m <= 1 {
            return 0;
        }
        let (d, m1) = (n - 1, m - 1);
        let (q, r) = (m1 / d, m1 % d);
        let c = match r {
            0 => 0,
            _ if d % r == 0 => 1,
            _ => 2,
        };
        let widest = q + c; // ≤ m1 / d + 2: no overflow
        (widest / 2).max(usize::from(r != 0))
    }

    /// Band ranges without validation (rows may be empty or disconnected for small radii); the bounds are
    /// allocated fallibly.
    fn band_ranges(n: usize, m: usize, radius: usize) -> Result<Window> {
        // |j(n-1) - i(m-1)| <= r(n-1)  <=>  ceil((i(m-1) - r(n-1)) / (n-1)) <= j <= floor((i(m-1) + r(n-1)) / (n-1))
        let den = (n - 1) as u128;
        let (m1, r) = ((m - 1) as u128, (radius as u128).min(m1_bound(m)));
        let mut lo = try_with_capacity(n, "the window's lower bounds")?;
        let mut hi = try_with_capacity(n, "the window's upper bounds")?;
        for i in 0..n as u128 {
            let centre = i * m1;
            let low = centre.saturating_sub(r * den).div_ceil(den);
            let high = ((centre + r * den) / den).min(m1);
            lo.push(low as usize);
            hi.push(high as usize);
        }
        Ok(Window {
            lo,
            hi,
            n_cols: m,
            ends: Ends::CLOSED,
        })
    }

    /// First row `i` whose range is empty or does not connect to row `i − 1`.
    fn first_gap(&self) -> Option<usize> {
        (0..self.lo.len()).find(|&i| {
            self.lo[i] > self.hi[i] || (i > 0 && self.lo[i] > self.hi[i - 1].saturating_add(1))
        })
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
                if lo[i] > hi[i - 1].saturating_add(1) {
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

    /// Number of cells inside the window (saturated at `usize::MAX`, so that a memory estimate of an
    /// absurd window is refused rather than overflowing).
    pub fn n_cells(&self) -> usize {
        self.lo.iter().zip(&self.hi).fold(0usize, |sum, (l, h)| {
            sum.saturating_add((h - l).saturating_add(1))
        })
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

    /// The closed form of `min_connected_band` against the row-by-row definition.
    #[test]
    fn min_connected_band_is_the_smallest_connected_radius() {
        for n in 2..80 {
            for m in 2..80 {
                let need = Window::min_connected_band(n, m);
                assert!(
                    Window::band_ranges(n, m, need)
                        .unwrap()
                        .first_gap()
                        .is_none(),
                    "{n} {m} {need}"
                );
                if need > 0 {
                    let below = Window::band_ranges(n, m, need - 1).unwrap();
                    assert!(below.first_gap().is_some(), "{n} {m} {need}");
                }
            }
        }
    }

    #[test]
    fn huge_windows_are_errors_not_aborts() {
        let err = Window::band(400_000_000, 400_000_000, 0).unwrap_err();
        assert!(matches!(err, StylewarpError::MemoryLimit { .. }), "{err}");
        assert!(Window::full(usize::MAX, 3).is_err());
        assert!(Window::band(usize::MAX, 3, 1).is_err());
        assert!(Window::band(3, usize::MAX, usize::MAX).is_ok_and(|w| w.n_rows() == 3));
        assert_eq!(Window::min_connected_band(usize::MAX, 3), 1);
        assert_eq!(
            Window::min_connected_band(3, usize::MAX),
            (usize::MAX - 1) / 4
        );
        let w = Window::from_ranges(vec![0, 0], vec![usize::MAX - 1, usize::MAX - 1], usize::MAX)
            .unwrap();
        assert_eq!(w.n_cells(), usize::MAX);
        let tight = RunControl::default().memory_limit(100);
        let err = Window::full_with(100, 100, &tight).unwrap_err();
        assert!(matches!(err, StylewarpError::MemoryLimit { .. }), "{err}");
    }
}
