//! What a warping path says about the timing: its step counts and longest holds and skips
//! ([`PathStatistics`]), and the monotone time map that the warped motion uses ([`time_map`]). These are the
//! only definitions of both; the Python package calls them.
//!
//! A path pairs frame `i` of a reference (first coordinate, `n` frames) with frame `j` of another series
//! (second coordinate, `m` frames); it starts at `(0, 0)`, ends at `(n - 1, m - 1)` and moves by `(1, 0)`,
//! `(0, 1)` or `(1, 1)`.

use crate::{Result, StylewarpError};

/// Checks that `path` is a warping path of an `n × m` problem, naming the first violation.
pub fn validate_path(path: &[(usize, usize)], n: usize, m: usize) -> Result<()> {
    let bad = |reason: String| StylewarpError::InvalidParameter {
        name: "path",
        reason,
    };
    let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
        return Err(bad("a warping path holds at least one cell".to_string()));
    };
    if first != (0, 0) {
        return Err(bad(format!(
            "a warping path starts at (0, 0); this one starts at {first:?}"
        )));
    }
    for (k, pair) in path.windows(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        let step = (b.0.wrapping_sub(a.0), b.1.wrapping_sub(a.1));
        if !matches!(step, (1, 0) | (0, 1) | (1, 1)) {
            return Err(bad(format!(
                "step {k} goes from {a:?} to {b:?}; only (1, 0), (0, 1) and (1, 1) steps are allowed"
            )));
        }
    }
    if n == 0 || m == 0 || last != (n - 1, m - 1) {
        return Err(bad(format!(
            "the path ends at {last:?}, not at the last frame pair ({}, {})",
            n as i128 - 1,
            m as i128 - 1
        )));
    }
    Ok(())
}

/// Which way a run of non-diagonal steps goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    /// `(1, 0)` steps: the reference advances while the other series holds a frame (a *hold*).
    Hold,
    /// `(0, 1)` steps: several frames of the other series on one reference frame (a *skip* when warped).
    Skip,
}

/// A maximal run of identical non-diagonal steps of a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Hold or skip.
    pub kind: RunKind,
    /// Index of the run's first step (the step from cell `start` to cell `start + 1`).
    pub start: usize,
    /// Number of steps in the run.
    pub len: usize,
}

/// The maximal runs of holds and skips of `path`, in order (steps other than the three allowed count as
/// diagonal, so validate first where that matters).
///
/// ```
/// use stylewarp::path::{runs, Run, RunKind};
/// let r = runs(&[(0, 0), (1, 0), (2, 0), (3, 1), (3, 2)]);
/// assert_eq!(r, vec![Run { kind: RunKind::Hold, start: 0, len: 2 }, Run { kind: RunKind::Skip, start: 3, len: 1 }]);
/// ```
pub fn runs(path: &[(usize, usize)]) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for (k, pair) in path.windows(2).enumerate() {
        let kind = match (pair[1].0 != pair[0].0, pair[1].1 != pair[0].1) {
            (true, false) => RunKind::Hold,
            (false, true) => RunKind::Skip,
            _ => continue,
        };
        match out.last_mut() {
            Some(last) if last.kind == kind && last.start + last.len == k => last.len += 1,
            _ => out.push(Run {
                kind,
                start: k,
                len: 1,
            }),
        }
    }
    out
}

/// Step counts of a path and its longest holds and skips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PathStatistics {
    /// Steps in all (cells − 1).
    pub n_steps: usize,
    /// `(1, 1)` steps.
    pub diagonal_steps: usize,
    /// `(1, 0)` steps: the reference advances while the other series holds a frame (a *hold* of the other).
    pub vertical_steps: usize,
    /// `(0, 1)` steps: several frames of the other series on one reference frame (a *skip* when warped).
    pub horizontal_steps: usize,
    /// Longest run of consecutive vertical steps.
    pub longest_hold: usize,
    /// Longest run of consecutive horizontal steps.
    pub longest_skip: usize,
}

impl PathStatistics {
    /// The statistics of `path` (any sequence of cells; steps other than the three allowed are counted as
    /// diagonal, so validate first where that matters).
    ///
    /// ```
    /// use stylewarp::path::PathStatistics;
    /// let s = PathStatistics::of(&[(0, 0), (1, 0), (2, 0), (3, 1), (3, 2)]);
    /// assert_eq!((s.vertical_steps, s.longest_hold, s.longest_skip, s.longest_run()), (2, 2, 1, 2));
    /// ```
    pub fn of(path: &[(usize, usize)]) -> PathStatistics {
        let mut stats = PathStatistics {
            n_steps: path.len().saturating_sub(1),
            ..PathStatistics::default()
        };
        for run in runs(path) {
            let (steps, longest) = match run.kind {
                RunKind::Hold => (&mut stats.vertical_steps, &mut stats.longest_hold),
                RunKind::Skip => (&mut stats.horizontal_steps, &mut stats.longest_skip),
            };
            *steps += run.len;
            *longest = (*longest).max(run.len);
        }
        stats.diagonal_steps = stats.n_steps - stats.vertical_steps - stats.horizontal_steps;
        stats
    }

    /// The longer of the longest hold and the longest skip.
    pub fn longest_run(&self) -> usize {
        self.longest_hold.max(self.longest_skip)
    }

    /// Share of the steps that are not diagonal (0 for a single-cell path).
    pub fn non_diagonal_share(&self) -> f64 {
        if self.n_steps == 0 {
            0.0
        } else {
            (self.vertical_steps + self.horizontal_steps) as f64 / self.n_steps as f64
        }
    }
}

/// For each of the `n` reference frames, the fractional frame of the other series: monotone, strictly
/// increasing except where the path begins or ends with a hold, within `[0, m − 1]`.
///
/// 1. `τ₀(i)` = the mean of the `j` matched to `i`: a run of horizontal steps becomes its midpoint.
/// 2. A run of vertical steps (one other frame held over several reference frames) makes a plateau of `τ₀`;
///    each plateau is collapsed to one anchor at its centre (the mean `i` of the run, value `j`), and `τ`
///    interpolates the anchors linearly (constant before the first and after the last anchor). So a warped
///    motion glides through a hold instead of freezing and then jumping.
///
/// ```
/// use stylewarp::path::time_map;
/// // Reference frames 0..=2 all on frame 0, then one diagonal step.
/// let tau = time_map(&[(0, 0), (1, 0), (2, 0), (3, 1)], 4, 2).unwrap();
/// assert_eq!(tau, vec![0.0, 0.0, 0.5, 1.0]);
/// ```
pub fn time_map(path: &[(usize, usize)], n: usize, m: usize) -> Result<Vec<f64>> {
    validate_path(path, n, m)?;
    let mut sums = vec![0.0f64; n];
    let mut counts = vec![0usize; n];
    for &(i, j) in path {
        sums[i] += j as f64;
        counts[i] += 1;
    }
    let mean_j: Vec<f64> = sums
        .iter()
        .zip(&counts)
        .map(|(s, &c)| s / c as f64)
        .collect();
    // Anchors: one per maximal run of equal mean_j, at the run's centre.
    let mut anchors: Vec<(f64, f64)> = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || mean_j[i] != mean_j[start] {
            anchors.push(((start + i - 1) as f64 / 2.0, mean_j[start]));
            start = i;
        }
    }
    let top = (m - 1) as f64;
    let mut tau = Vec::with_capacity(n);
    let mut k = 0;
    for i in 0..n {
        let x = i as f64;
        while k + 1 < anchors.len() && anchors[k + 1].0 <= x {
            k += 1;
        }
        let (x0, y0) = anchors[k];
        let value = if x <= x0 || k + 1 == anchors.len() {
            y0
        } else {
            let (x1, y1) = anchors[k + 1];
            y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        };
        tau.push(value.clamp(0.0, top));
    }
    Ok(tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_diagonal_path_maps_every_frame_to_itself() {
        let path: Vec<_> = (0..5).map(|i| (i, i)).collect();
        assert_eq!(
            time_map(&path, 5, 5).unwrap(),
            vec![0.0, 1.0, 2.0, 3.0, 4.0]
        );
        let s = PathStatistics::of(&path);
        assert_eq!((s.n_steps, s.diagonal_steps, s.longest_run()), (4, 4, 0));
    }

    #[test]
    fn a_horizontal_run_becomes_its_midpoint() {
        // Row 1 matches columns 1..=3.
        let path = [(0, 0), (1, 1), (1, 2), (1, 3), (2, 4)];
        assert_eq!(time_map(&path, 3, 5).unwrap(), vec![0.0, 2.0, 4.0]);
        assert_eq!(PathStatistics::of(&path).longest_skip, 2);
    }

    #[test]
    fn a_hold_inside_the_path_is_interpolated_through() {
        // Column 1 held over rows 1..=3 (anchor at row 2), then rows 4 → column 2.
        let path = [(0, 0), (1, 1), (2, 1), (3, 1), (4, 2)];
        assert_eq!(
            time_map(&path, 5, 3).unwrap(),
            vec![0.0, 0.5, 1.0, 1.5, 2.0]
        );
    }

    #[test]
    fn bad_paths_are_refused() {
        assert!(time_map(&[], 1, 1).is_err());
        assert!(time_map(&[(0, 1)], 1, 2).is_err());
        assert!(time_map(&[(0, 0), (2, 1)], 3, 2).is_err());
        assert!(time_map(&[(0, 0), (1, 1)], 3, 2).is_err());
        assert!(time_map(&[(0, 0)], 0, 0).is_err());
    }
}
