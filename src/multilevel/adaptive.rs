//! Adaptive DTW: the FastDTW recursion with a step rule chosen per level, plus style compensation.

use ndarray::{ArrayView2, Zip};

use super::compensation::compensate;
use super::levels::{dtw_relaxing_runs, is_base_case, refinement_levels, solve, LevelRules};
use super::projection::{expand_cross, path_ranges};
use super::slope_limits::slope_run_limits;
use super::validate_pair;
use crate::control::RunControl;
use crate::dtw::{with_scaled_inputs, Alignment, SlopeMode, StepRule};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// How the step rule changes from the coarsest to the finest level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Schedule {
    /// The paper's literal schedule: slope weight `k = k0` at the coarsest level, `k0 + increment` at the next
    /// finer one, and so on (`k0 + level · increment`), so coarse levels move freely to resolve the global
    /// timing and fine levels are increasingly discouraged from holding or skipping.
    PaperSlopeWeight {
        /// Weight at the coarsest level (≥ 1; 1 is classic DTW). Default 1.0.
        k0: f64,
        /// Added at each finer level (≥ 0). Default 1.0.
        increment: f64,
        /// How the weight applies; default [`SlopeMode::Accumulated`], the paper's formula.
        mode: SlopeMode,
    },
    /// The default: classic DTW at the coarsest level, then at each finer level the exact `max_run` rule with
    /// per-row and per-column limits derived from the coarse path's mean slope over ±4
    /// coarse rows : runs stay ≤ `max_run` wherever the local tempo ratio is
    /// ≤ `max_run + 1` and are allowed just as long as needed where the tempo is steeper, so the problem stays
    /// feasible.
    SlopeAdaptiveRuns {
        /// The run limit where the tempo allows it. Default 2 (the paper's registration-curve limit).
        max_run: usize,
    },
}

impl Schedule {
    /// The paper schedule with its defaults: `k0 = 1`, `increment = 1`, accumulated mode.
    pub fn paper() -> Schedule {
        Schedule::PaperSlopeWeight {
            k0: 1.0,
            increment: 1.0,
            mode: SlopeMode::Accumulated,
        }
    }

    /// The slope-adaptive run schedule with the given `max_run`.
    pub fn runs(max_run: usize) -> Schedule {
        Schedule::SlopeAdaptiveRuns { max_run }
    }

    fn validate(&self) -> Result<()> {
        if let Schedule::PaperSlopeWeight { k0, increment, .. } = *self {
            if !(k0.is_finite() && k0 >= 1.0) {
                return Err(StylewarpError::InvalidParameter {
                    name: "k0",
                    reason: format!(
                        "the coarsest level's weight must be a finite number ≥ 1, got {k0}"
                    ),
                });
            }
            if !(increment.is_finite() && increment >= 0.0) {
                return Err(StylewarpError::InvalidParameter {
                    name: "increment",
                    reason: format!("must be a finite number ≥ 0, got {increment}"),
                });
            }
        }
        Ok(())
    }

    /// The slope weight of `level` (0 = coarsest) under the paper schedule.
    fn weight(k0: f64, increment: f64, level: usize) -> f64 {
        k0 + increment * level as f64
    }
}

impl LevelRules for Schedule {
    fn base(&self, _: usize, _: usize) -> StepRule {
        match *self {
            Schedule::PaperSlopeWeight { k0, mode, .. } => StepRule::SlopeWeight { k: k0, mode },
            Schedule::SlopeAdaptiveRuns { .. } => StepRule::Symmetric,
        }
    }

    fn refine(
        &self,
        level: usize,
        coarse_path: &[(usize, usize)],
        n: usize,
        m: usize,
    ) -> Result<StepRule> {
        Ok(match *self {
            Schedule::PaperSlopeWeight {
                k0,
                increment,
                mode,
            } => StepRule::SlopeWeight {
                k: Schedule::weight(k0, increment, level),
                mode,
            },
            Schedule::SlopeAdaptiveRuns { max_run } => {
                StepRule::MaxRun(slope_run_limits(coarse_path, n, m, max_run)?)
            }
        })
    }
}

/// The largest accepted [`AdaptiveParams::compensation_sigma`] (frames); wider smoothing is a constant offset.
pub const MAX_COMPENSATION_SIGMA: f64 = 1e6;

/// The largest accepted [`AdaptiveParams::compensation_passes`]: each pass costs about one finest-level
/// refinement, and the estimate has converged after a handful (the default is 2).
pub const MAX_COMPENSATION_PASSES: usize = 100;

/// Parameters of [`adaptive_dtw`], built with chained setters from [`AdaptiveParams::default`].
///
/// The defaults (radius 10, [`Schedule::SlopeAdaptiveRuns`] with `max_run = 2`, two compensation passes,
/// `sigma = 8` frames) are the ones the known-warp evaluation chose (`benches/eval_known_warps.py`; the
/// numbers are on the documentation's evaluation page). A narrower compensation window (radius/2 or ¾·radius around the
/// previous path) measured worse.
///
/// ```
/// use stylewarp::multilevel::{AdaptiveParams, Schedule};
/// let params = AdaptiveParams::default().radius(5).schedule(Schedule::paper()).compensation_passes(0);
/// assert_eq!(params.radius, 5);
/// assert_eq!(AdaptiveParams::default().schedule, Schedule::runs(2));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveParams {
    /// Search radius of every refinement (as FastDTW's). Default 10.
    pub radius: usize,
    /// Step rule per level. Default [`Schedule::runs`]`(2)`.
    pub schedule: Schedule,
    /// Style-compensation passes after the multi-level pass (0 disables compensation), at most
    /// [`MAX_COMPENSATION_PASSES`]. Default 2.
    pub compensation_passes: usize,
    /// Width in frames of the Gaussian that extracts the slow offset during compensation. Default 8.0.
    pub compensation_sigma: f64,
}

impl Default for AdaptiveParams {
    fn default() -> Self {
        AdaptiveParams {
            radius: 10,
            schedule: Schedule::runs(2),
            compensation_passes: 2,
            compensation_sigma: 8.0,
        }
    }
}

impl AdaptiveParams {
    /// Sets the search radius.
    pub fn radius(mut self, radius: usize) -> Self {
        self.radius = radius;
        self
    }

    /// Sets the per-level schedule.
    pub fn schedule(mut self, schedule: Schedule) -> Self {
        self.schedule = schedule;
        self
    }

    /// Sets the number of compensation passes (0 disables compensation).
    pub fn compensation_passes(mut self, passes: usize) -> Self {
        self.compensation_passes = passes;
        self
    }

    /// Sets the Gaussian width (in frames) of the compensation offset.
    pub fn compensation_sigma(mut self, sigma: f64) -> Self {
        self.compensation_sigma = sigma;
        self
    }

    /// Checks every parameter; the error names the bad one and what is allowed.
    pub fn validate(&self) -> Result<()> {
        self.schedule.validate()?;
        if self.compensation_passes > MAX_COMPENSATION_PASSES {
            return Err(StylewarpError::InvalidParameter {
                name: "compensation_passes",
                reason: format!(
                    "must be at most {MAX_COMPENSATION_PASSES} (each pass re-aligns the finest level; 2 is the \
                     default), got {}",
                    self.compensation_passes
                ),
            });
        }
        // The Gaussian's support is 4σ frames each side: bound σ so that it stays a sane allocation.
        if !(self.compensation_sigma > 0.0 && self.compensation_sigma <= MAX_COMPENSATION_SIGMA) {
            return Err(StylewarpError::InvalidParameter {
                name: "compensation_sigma",
                reason: format!(
                    "must be a number of frames in (0, {MAX_COMPENSATION_SIGMA}], got {}",
                    self.compensation_sigma
                ),
            });
        }
        Ok(())
    }
}

/// Adaptive DTW of `x` (n × d) and `y` (m × d): the paper's FastDTW with a step rule adapted per level,
/// followed by style compensation.
///
/// 1. **Multi-level pass.** The FastDTW recursion ([`super::fastdtw`]) with the rule of each level given by
///    `params.schedule` (see [`Schedule`]); if a run-limited refinement admits no path inside its window (rare:
///    the window is narrower than the tempo needs), its limits are doubled until one fits.
/// 2. **Compensation** (`params.compensation_passes` times): `y` is compensated towards `x` along the current
///    path (per-feature gain and slow offset) and `x` is re-aligned with the compensated
///    series. For speed, a pass does not redo the hierarchy: it refines at the finest level inside the previous
///    path grown by `radius` frames along each axis, under the finest level's rule of
///    the schedule, derived from the previous path
///    (coarsened by halving its indices) — the slope-adaptive limits, or the paper's finest weight.
///
/// `cost` is the DP objective of the final pass (after compensation, on the compensated `y`); `distance` is
/// always the plain sum of Euclidean distances between the **original** `x` and `y` along the final path.
///
/// With `compensation_passes = 0` and a radius covering the whole matrix (`radius + 2 ≥ min(n, m)`), the
/// result is the exact optimum of the coarsest level's rule (classic DTW for the runs schedule, slope weight
/// `k0` for the paper schedule); with one refinement level whose window covers the matrix it is the exact
/// optimum of that level's rule. Time and memory are O((n + m) · radius).
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::multilevel::{adaptive_dtw, AdaptiveParams};
/// let x = Array2::from_shape_fn((400, 2), |(i, k)| (i as f64 * 0.05 + k as f64).sin());
/// let y = Array2::from_shape_fn((300, 2), |(j, k)| 1.2 * (j as f64 * 0.0667 + k as f64).sin() + 0.1);
/// let a = adaptive_dtw(x.view(), y.view(), &AdaptiveParams::default()).unwrap();
/// assert_eq!((a.path[0], *a.path.last().unwrap()), ((0, 0), (399, 299)));
/// ```
pub fn adaptive_dtw(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    params: &AdaptiveParams,
) -> Result<Alignment> {
    adaptive_dtw_with(x, y, params, &RunControl::default())
}

/// [`adaptive_dtw`] under a memory budget (per programme) and a cancel flag (also read between compensation
/// passes), see [`crate::control`]. Inputs whose magnitudes would overflow inside are scaled by a power of
/// two first (see [`crate::dtw::dtw_with`]).
pub fn adaptive_dtw_with(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    params: &AdaptiveParams,
    control: &RunControl,
) -> Result<Alignment> {
    validate_pair(x, y)?;
    params.validate()?;
    with_scaled_inputs(x, y, |x, y| {
        let mut alignment = solve(x, y, params.radius, &params.schedule, control)?;
        if params.compensation_passes == 0 {
            return Ok(alignment);
        }
        for _ in 0..params.compensation_passes {
            control.check()?;
            let compensated = compensate(x, y, &alignment.path, params.compensation_sigma)?;
            alignment = refine_finest(x, compensated.view(), &alignment.path, params, control)?;
        }
        alignment.distance = path_distance(x, y, &alignment.path);
        Ok(alignment)
    })
}

/// One refinement at full resolution inside `previous` grown by the radius along each axis, under the
/// schedule's finest rule.
fn refine_finest(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    previous: &[(usize, usize)],
    params: &AdaptiveParams,
    control: &RunControl,
) -> Result<Alignment> {
    let (n, m) = (x.nrows(), y.nrows());
    let schedule = &params.schedule;
    if is_base_case(n, m, params.radius) {
        return dtw_relaxing_runs(x, y, &Window::full(n, m)?, schedule.base(n, m), control);
    }
    let window = expand_cross(&path_ranges(previous, n)?, params.radius, m)?;
    let rule = schedule.refine(
        refinement_levels(n, m, params.radius),
        &halve_path(previous),
        n,
        m,
    )?;
    dtw_relaxing_runs(x, y, &window, rule, control)
}

/// A path of the `⌈n/2⌉ × ⌈m/2⌉` problem from a path of the `n × m` one: indices halved, repeats dropped.
fn halve_path(path: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(path.len() / 2 + 1);
    for &(i, j) in path {
        let cell = (i / 2, j / 2);
        if out.last() != Some(&cell) {
            out.push(cell);
        }
    }
    out
}

/// The plain sum of Euclidean distances between `x[i]` and `y[j]` along `path`.
fn path_distance(x: ArrayView2<f64>, y: ArrayView2<f64>, path: &[(usize, usize)]) -> f64 {
    path.iter()
        .map(|&(i, j)| {
            Zip::from(x.row(i))
                .and(y.row(j))
                .fold(0.0, |acc, a, b| acc + (a - b) * (a - b))
                .sqrt()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn halving_a_path_gives_a_valid_coarse_path() {
        let path = [(0, 0), (0, 1), (1, 2), (2, 2), (3, 3), (4, 3), (4, 4)];
        assert_eq!(
            halve_path(&path),
            vec![(0, 0), (0, 1), (1, 1), (2, 1), (2, 2)]
        );
    }

    #[test]
    fn paper_weights_grow_per_level() {
        let s = Schedule::PaperSlopeWeight {
            k0: 1.5,
            increment: 0.5,
            mode: SlopeMode::Local,
        };
        assert_eq!(
            s.base(3, 3),
            StepRule::SlopeWeight {
                k: 1.5,
                mode: SlopeMode::Local
            }
        );
        assert_eq!(
            s.refine(2, &[], 3, 3).unwrap(),
            StepRule::SlopeWeight {
                k: 2.5,
                mode: SlopeMode::Local
            }
        );
    }

    #[test]
    fn bad_parameters_are_named() {
        let x = Array2::<f64>::zeros((5, 1));
        let bad = AdaptiveParams::default().compensation_sigma(0.0);
        let err = adaptive_dtw(x.view(), x.view(), &bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("compensation_sigma"), "{err}");
        let paper = AdaptiveParams::default().schedule(Schedule::PaperSlopeWeight {
            k0: 0.5,
            increment: 1.0,
            mode: SlopeMode::Local,
        });
        assert!(adaptive_dtw(x.view(), x.view(), &paper)
            .unwrap_err()
            .to_string()
            .contains("k0"));
    }
}
