//! The multi-level recursion shared by FastDTW and Adaptive DTW: coarsen both series until one of them is
//! short enough, solve the coarsest level over the full matrix, then at each finer level project the path,
//! grow it into a window and refine inside it under the level's step rule.

use ndarray::{Array2, ArrayView2};

use super::coarsen::coarsen;
use super::projection::{expand, project_path};
use crate::control::RunControl;
use crate::dtw::{dtw_with, Alignment, RunLimits, StepRule};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// The step rule of every level of the recursion.
pub(crate) trait LevelRules {
    /// The rule of the coarsest level (solved over the full matrix), of size `n × m`.
    fn base(&self, n: usize, m: usize) -> StepRule;
    /// The rule of the refinement at `level` (1 = the first level finer than the coarsest), of size `n × m`,
    /// given the path found at the level below.
    fn refine(
        &self,
        level: usize,
        coarse_path: &[(usize, usize)],
        n: usize,
        m: usize,
    ) -> Result<StepRule>;
}

/// Whether a level of `n × m` frames is a base case: either series has at most `radius + 2` frames.
pub(crate) fn is_base_case(n: usize, m: usize, radius: usize) -> bool {
    let short = radius.saturating_add(2);
    n <= short || m <= short
}

/// Number of refinement levels above the base case for an `n × m` problem.
pub(crate) fn refinement_levels(mut n: usize, mut m: usize, radius: usize) -> usize {
    let mut levels = 0;
    while !is_base_case(n, m, radius) {
        (n, m) = (n.div_ceil(2), m.div_ceil(2));
        levels += 1;
    }
    levels
}

/// Runs the recursion over already validated inputs; returns the finest level's alignment.
///
/// Memory: the coarsened copies of both series (less than one extra copy in total) and, at any time, one
/// level's window and traceback, which are O(n · radius); every level's programme is checked against
/// `control`'s budget, and its cancel flag is read between levels (and inside each level's programme).
pub(crate) fn solve(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    radius: usize,
    rules: &impl LevelRules,
    control: &RunControl,
) -> Result<Alignment> {
    // coarse[k] holds the series after k + 1 halvings.
    let mut coarse: Vec<(Array2<f64>, Array2<f64>)> = Vec::new();
    for _ in 0..refinement_levels(x.nrows(), y.nrows(), radius) {
        control.check()?;
        let next = match coarse.last() {
            Some((cx, cy)) => (coarsen(cx.view())?, coarsen(cy.view())?),
            None => (coarsen(x)?, coarsen(y)?),
        };
        coarse.push(next);
    }
    let views: Vec<(ArrayView2<f64>, ArrayView2<f64>)> = std::iter::once((x, y))
        .chain(coarse.iter().map(|(a, b)| (a.view(), b.view())))
        .collect();
    let levels = views.len() - 1;
    let (bx, by) = views[levels];
    let (bn, bm) = (bx.nrows(), by.nrows());
    let mut alignment = dtw_with(bx, by, &Window::full(bn, bm)?, &rules.base(bn, bm), control)?;
    for (level, &(fx, fy)) in views[..levels].iter().rev().enumerate() {
        control.check()?;
        let (n, m) = (fx.nrows(), fy.nrows());
        let window = expand(&project_path(&alignment.path, n, m)?, radius, m)?;
        let rule = rules.refine(level + 1, &alignment.path, n, m)?;
        alignment = dtw_relaxing_runs(fx, fy, &window, rule, control)?;
    }
    Ok(alignment)
}

/// [`dtw`], but a `max_run` rule that admits no path inside the window is relaxed instead of failing: every
/// limit `l` becomes `max(2l, 1)` until a path fits. Limits of `n − 1` (vertical) and `m − 1` (horizontal)
/// are no constraint at all, and any valid window admits a symmetric path, so this always terminates with a
/// path; the rule is only relaxed when the window and limits leave no choice.
pub(crate) fn dtw_relaxing_runs(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    mut rule: StepRule,
    control: &RunControl,
) -> Result<Alignment> {
    let (n, m) = (window.n_rows(), window.n_cols());
    loop {
        match (dtw_with(x, y, window, &rule, control), rule) {
            (Err(StylewarpError::Infeasible(reason)), StepRule::MaxRun(limits)) => {
                let unconstrained = limits.horizontal.iter().all(|&l| l >= m - 1)
                    && limits.vertical.iter().all(|&l| l >= n - 1);
                if unconstrained {
                    return Err(StylewarpError::Infeasible(reason));
                }
                let relax = |v: Vec<usize>, cap: usize| {
                    v.into_iter().map(|l| (2 * l).max(1).min(cap)).collect()
                };
                rule = StepRule::MaxRun(RunLimits {
                    horizontal: relax(limits.horizontal, m.saturating_sub(1).max(1)),
                    vertical: relax(limits.vertical, n.saturating_sub(1).max(1)),
                });
            }
            (result, _) => return result,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn base_case_and_level_count_follow_the_reference() {
        assert!(is_base_case(12, 100, 10));
        assert!(!is_base_case(13, 13, 10));
        // 13 -> 7 (base case at radius 10 after one halving).
        assert_eq!(refinement_levels(13, 40, 10), 1);
        assert_eq!(refinement_levels(7000, 7000, 10), 10);
        assert_eq!(refinement_levels(3, 3, 0), 1);
    }

    #[test]
    fn infeasible_limits_are_relaxed_until_a_path_fits() {
        // 3 rows against 12 columns needs runs of at least 3 per row; limits of 1 are relaxed to 2, then 4.
        let x = Array2::from_shape_fn((3, 1), |(i, _)| i as f64);
        let y = Array2::from_shape_fn((12, 1), |(j, _)| j as f64 / 5.0);
        let window = Window::full(3, 12).unwrap();
        let strict = StepRule::MaxRun(RunLimits::uniform(1, 3, 12));
        assert!(matches!(
            crate::dtw(x.view(), y.view(), &window, &strict),
            Err(StylewarpError::Infeasible(_))
        ));
        let a =
            dtw_relaxing_runs(x.view(), y.view(), &window, strict, &RunControl::default()).unwrap();
        assert_eq!(a.path.first(), Some(&(0, 0)));
        assert_eq!(a.path.last(), Some(&(2, 11)));
    }
}
