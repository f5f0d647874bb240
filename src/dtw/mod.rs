//! Exact windowed dynamic time warping: one dynamic programme for every step rule.
//!
//! [`dtw`] aligns `x` (n × d) with `y` (m × d) under the local distance δ(i, j) = ‖x_i − y_j‖ (Euclidean),
//! inside a [`Window`] and under a [`StepRule`]:
//!
//! * [`StepRule::Symmetric`] — classic DTW;
//! * [`StepRule::SlopeWeight`] — non-diagonal steps weighted by `k` in [`SlopeMode::Local`] or
//!   [`SlopeMode::Accumulated`] (the paper's literal) mode;
//! * [`StepRule::MaxRun`] — at most `L` consecutive horizontal or vertical steps, solved **exactly** by a
//!   state-augmented programme (module `max_run`).
//!
//! # Memory
//! The programme keeps rolling cost rows only and one traceback code per window cell, stored row after row;
//! it never allocates an n × m f64 matrix. For the full 7000 × 7000 matrix with its path: 49 MB of direction
//! bytes (symmetric, slope rules and `max_run ≤ 7`) plus about 0.8 MB (1.2 MB for `max_run ≤ 4`) of rows and
//! copies of the inputs — about 50 MB peak. A band of radius r needs about n·(2r + 1) bytes.
//!
//! # Example
//! ```
//! use ndarray::array;
//! use stylewarp::{dtw, RunLimits, StepRule, Window};
//!
//! let x = array![[0.0], [1.0], [2.0], [3.0]];
//! let y = array![[0.0], [0.0], [0.0], [1.0], [2.0], [3.0]];
//! let classic = dtw(x.view(), y.view(), &Window::full(4, 6), &StepRule::Symmetric).unwrap();
//! assert_eq!(classic.cost, 0.0);
//! assert_eq!(classic.path[..3], [(0, 0), (0, 1), (0, 2)]);
//!
//! // At most one hold in a row: the two extra zeros must be absorbed elsewhere.
//! let rule = StepRule::MaxRun(RunLimits::uniform(1, 4, 6));
//! let limited = dtw(x.view(), y.view(), &Window::full(4, 6), &rule).unwrap();
//! assert!(limited.cost > 0.0);
//! ```

mod distance;
mod kernel;
mod lanes;
mod max_run;
mod rule;
mod slope;

use ndarray::ArrayView2;

pub use rule::{RunLimits, SlopeMode, StepRule};

use crate::window::Window;
use crate::{Result, StylewarpError};
use kernel::{run, Solution};
use max_run::MaxRunRows;
use slope::{AccumulatedSlope, LocalSlope, SlopeRows, Symmetric};

/// The result of an alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// The warping path `(i, j)`, from `(0, 0)` to `(n−1, m−1)`, steps (1,0), (0,1), (1,1).
    pub path: Vec<(usize, usize)>,
    /// The DP objective at the end cell (for weighted rules it includes the weights).
    pub cost: f64,
    /// The plain sum of Euclidean distances δ(i, j) along the path (equal to `cost` for unweighted rules).
    pub distance: f64,
}

impl Alignment {
    /// Longest run of consecutive identical non-diagonal steps (a hold or a skip); 0 for a pure diagonal.
    ///
    /// ```
    /// let a = stylewarp::Alignment { path: vec![(0, 0), (1, 0), (2, 0), (2, 1), (3, 2)], cost: 0.0, distance: 0.0 };
    /// assert_eq!(a.longest_run(), 2);
    /// ```
    pub fn longest_run(&self) -> usize {
        self.statistics().longest_run()
    }

    /// Step counts, longest hold and longest skip of the path ([`crate::path::PathStatistics`]).
    pub fn statistics(&self) -> crate::path::PathStatistics {
        crate::path::PathStatistics::of(&self.path)
    }
}

/// Aligns `x` (n × d) with `y` (m × d) inside `window` under `rule`; see the [module docs](self).
///
/// Errors: empty or non-finite input, differing feature dimensions, a window that is not `n × m`, a slope
/// weight that is not a finite number ≥ 1, run limits of the wrong length, and [`StylewarpError::Infeasible`]
/// when the `max_run` limits admit no path inside the window (the message says what to change).
pub fn dtw(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    rule: &StepRule,
) -> Result<Alignment> {
    check_series(x, "x")?;
    check_series(y, "y")?;
    let ((n, d), (m, dy)) = (x.dim(), y.dim());
    if d != dy {
        return Err(StylewarpError::ShapeMismatch(format!(
            "x has {d} features per frame but y has {dy}; both series must live in the same feature space"
        )));
    }
    if window.n_rows() != n || window.n_cols() != m {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the window covers {} × {} cells but x has {n} frames and y has {m}; build it for {n} × {m}",
            window.n_rows(),
            window.n_cols()
        )));
    }
    rule.validate(n, m)?;
    let solution = match rule {
        StepRule::Symmetric => run(x, y, window, &mut SlopeRows::new(Symmetric, m))?,
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Local,
        } => run(x, y, window, &mut SlopeRows::new(LocalSlope { k: *k }, m))?,
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Accumulated,
        } => run(
            x,
            y,
            window,
            &mut SlopeRows::new(AccumulatedSlope { k: *k }, m),
        )?,
        StepRule::MaxRun(limits) => run_max_run(x, y, window, limits)?,
    };
    match solution {
        Some(Solution {
            path,
            cost,
            distance,
        }) => Ok(Alignment {
            path,
            cost,
            distance,
        }),
        None => Err(infeasible(window, rule)),
    }
}

/// Classic DTW over the full matrix: `dtw(x, y, &Window::full(n, m), &StepRule::Symmetric)`.
///
/// ```
/// use ndarray::array;
/// let a = stylewarp::dtw_full(array![[0.0], [2.0]].view(), array![[0.0], [1.0], [2.0]].view()).unwrap();
/// assert_eq!((a.cost, a.path.len()), (1.0, 3));
/// ```
pub fn dtw_full(x: ArrayView2<f64>, y: ArrayView2<f64>) -> Result<Alignment> {
    check_series(x, "x")?;
    check_series(y, "y")?;
    dtw(
        x,
        y,
        &Window::full(x.nrows(), y.nrows()),
        &StepRule::Symmetric,
    )
}

/// DTW under `rule` inside the slanted band of the given radius (see [`Window::band`]).
///
/// ```
/// use ndarray::Array2;
/// let x = Array2::from_shape_fn((50, 2), |(i, k)| (i as f64 * 0.1 + k as f64).sin());
/// let y = Array2::from_shape_fn((60, 2), |(i, k)| (i as f64 * 0.085 + k as f64).sin());
/// let banded = stylewarp::dtw_band(x.view(), y.view(), 5, &stylewarp::StepRule::Symmetric).unwrap();
/// let full = stylewarp::dtw_full(x.view(), y.view()).unwrap();
/// assert!(banded.cost >= full.cost);
/// ```
pub fn dtw_band(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    radius: usize,
    rule: &StepRule,
) -> Result<Alignment> {
    check_series(x, "x")?;
    check_series(y, "y")?;
    dtw(x, y, &Window::band(x.nrows(), y.nrows(), radius)?, rule)
}

/// Rejects empty and non-finite series.
fn check_series(a: ArrayView2<f64>, what: &'static str) -> Result<()> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Err(StylewarpError::EmptyInput { what });
    }
    // A vectorisable pass first; the position is only searched for when something is not finite.
    if a.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Ok(());
    }
    match a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        Some(((row, col), _)) => Err(StylewarpError::NonFinite { what, row, col }),
        None => Ok(()),
    }
}

/// The `max_run` programme with the narrowest code type that holds its traceback codes.
fn run_max_run(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    limits: &RunLimits,
) -> Result<Option<Solution>> {
    let (n, m) = (window.n_rows(), window.n_cols());
    // A run inside a row has at most m − 1 steps, inside a column n − 1: clamping changes nothing.
    let horizontal: Vec<usize> = limits.horizontal.iter().map(|&l| l.min(m - 1)).collect();
    let vertical: Vec<usize> = limits.vertical.iter().map(|&l| l.min(n - 1)).collect();
    let h_max = horizontal.iter().copied().max().unwrap_or(0);
    let v_max = vertical.iter().copied().max().unwrap_or(0);
    match MaxRunRows::<u8>::code_bits(h_max, v_max) {
        0..=8 => run(
            x,
            y,
            window,
            &mut MaxRunRows::<u8>::new(horizontal, vertical, window),
        ),
        9..=16 => run(
            x,
            y,
            window,
            &mut MaxRunRows::<u16>::new(horizontal, vertical, window),
        ),
        _ => run(
            x,
            y,
            window,
            &mut MaxRunRows::<u32>::new(horizontal, vertical, window),
        ),
    }
}

/// Explains why no path fits (only `max_run` rules can be infeasible inside a valid window).
fn infeasible(window: &Window, rule: &StepRule) -> StylewarpError {
    let (n, m) = (window.n_rows(), window.n_cols());
    let StepRule::MaxRun(limits) = rule else {
        return StylewarpError::Infeasible(format!(
            "no path reaches cell ({}, {}) inside the window",
            n - 1,
            m - 1
        ));
    };
    let uniform = limits
        .horizontal
        .iter()
        .chain(&limits.vertical)
        .all(|&l| l == limits.horizontal[0]);
    // Every row contributes at most Lh[i] horizontal steps plus one diagonal, every column likewise.
    let h_capacity: usize = limits.horizontal.iter().map(|&l| l.min(m)).sum::<usize>() + n;
    let v_capacity: usize = limits.vertical.iter().map(|&l| l.min(n)).sum::<usize>() + m;
    let (long, short, name_long) = if m > n { (m, n, "y") } else { (n, m, "x") };
    if uniform {
        let l = limits.horizontal[0];
        let needed = (long - short).div_ceil(short);
        if m > h_capacity || n > v_capacity {
            return StylewarpError::Infeasible(format!(
                "with max_run={l} a path covers at most {} frames of one series per frame of the other, but {name_long} \
                 has {long} frames against {short} (ratio {:.3}); use max_run ≥ {needed} or resample the series",
                l + 1,
                long as f64 / short as f64
            ));
        }
        return StylewarpError::Infeasible(format!(
            "the window is too narrow for max_run={l}: no path with at most {l} consecutive holds or skips fits \
             inside it; widen the band or window, or raise max_run"
        ));
    }
    if m > h_capacity || n > v_capacity {
        return StylewarpError::Infeasible(format!(
            "the per-row/per-column run limits allow at most {h_capacity} columns and {v_capacity} rows, but the \
             problem is {n} × {m}; raise the limits"
        ));
    }
    StylewarpError::Infeasible(
        "the per-row/per-column run limits admit no path inside the window; raise the limits where the path \
         must be steep or widen the window"
            .to_string(),
    )
}

#[cfg(test)]
mod tests;
