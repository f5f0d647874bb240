//! Step rules: which moves a warping path may make and what they cost.

pub use super::jump::JumpRule;
use crate::{Result, StylewarpError};

/// How a slope weight `k ≥ 1` penalises the non-diagonal steps (1,0) and (0,1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlopeMode {
    /// The weight multiplies the local distance of a non-diagonal step:
    /// `γ(i,j) = min(γ(i−1,j−1) + δ, γ(i−1,j) + k·δ, γ(i,j−1) + k·δ)`.
    Local,
    /// The paper's literal formula, `γ(i,j) = δ + min(γ(i−1,j−1), k·γ(i−1,j), k·γ(i,j−1))`: the weight
    /// multiplies the accumulated cost, so the penalty compounds along a run of non-diagonal steps.
    Accumulated,
}

/// Run limits of the exact `max_run` rule.
///
/// `horizontal[i]` bounds the number of consecutive horizontal steps (0,1) inside row `i` (the first sequence
/// holds while the second advances), `vertical[j]` the number of consecutive vertical steps (1,0) inside
/// column `j`. A limit of 0 forbids the step in that row or column. The uniform case is
/// [`RunLimits::uniform`]; per-row/per-column limits let adaptive schemes derive local limits from a coarse
/// path's local slope.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunLimits {
    /// Maximum run of horizontal steps (0,1) in each row (length n).
    pub horizontal: Vec<usize>,
    /// Maximum run of vertical steps (1,0) in each column (length m).
    pub vertical: Vec<usize>,
}

impl RunLimits {
    /// The same limit `max_run` in every row and every column of an `n × m` problem.
    ///
    /// ```
    /// use stylewarp::RunLimits;
    /// let limits = RunLimits::uniform(2, 3, 4);
    /// assert_eq!(limits.horizontal, vec![2; 3]);
    /// assert_eq!(limits.vertical, vec![2; 4]);
    /// ```
    pub fn uniform(max_run: usize, n: usize, m: usize) -> RunLimits {
        RunLimits {
            horizontal: vec![max_run; n],
            vertical: vec![max_run; m],
        }
    }
}

/// The step rule of the dynamic programme. Every rule allows the steps (1,1), (1,0) and (0,1).
#[derive(Debug, Clone, PartialEq)]
pub enum StepRule {
    /// Classic DTW: `γ(i,j) = δ(i,j) + min(γ(i−1,j−1), γ(i−1,j), γ(i,j−1))`.
    Symmetric,
    /// Non-diagonal steps are penalised by a factor `k ≥ 1` (see [`SlopeMode`]); `k = 1` is [`StepRule::Symmetric`].
    SlopeWeight {
        /// The weight, finite and ≥ 1.
        k: f64,
        /// Whether `k` multiplies the local distance or the accumulated cost.
        mode: SlopeMode,
    },
    /// Symmetric costs, but no more than the given number of consecutive horizontal or vertical steps;
    /// solved exactly by a state-augmented programme (see [`mod@crate::dtw`]).
    MaxRun(RunLimits),
    /// Repetition-aware (JumpDTW): inside the second series' cycles the steps of
    /// [`SlopeMode::Local`]; at cycle boundaries the column may also jump from the end of one cycle to the
    /// start of any cycle (skipping or repeating whole cycles). The path is then monotone in the first
    /// coordinate only. See [`JumpRule`].
    Jump(JumpRule),
}

impl StepRule {
    /// Checks the rule's parameters against an `n × m` problem.
    pub(crate) fn validate(&self, n: usize, m: usize) -> Result<()> {
        match self {
            StepRule::Symmetric => Ok(()),
            StepRule::SlopeWeight { k, .. } => {
                if k.is_finite() && *k >= 1.0 {
                    Ok(())
                } else {
                    Err(StylewarpError::InvalidParameter {
                        name: "slope_weight",
                        reason: format!("must be a finite number ≥ 1 (1 is classic DTW), got {k}"),
                    })
                }
            }
            StepRule::MaxRun(limits) => {
                if limits.horizontal.len() != n || limits.vertical.len() != m {
                    return Err(StylewarpError::InvalidParameter {
                        name: "max_run",
                        reason: format!(
                            "run limits must have one entry per row ({n}) and per column ({m}), got {} and {}",
                            limits.horizontal.len(),
                            limits.vertical.len()
                        ),
                    });
                }
                Ok(())
            }
            StepRule::Jump(rule) => rule.validate(m),
        }
    }
}
