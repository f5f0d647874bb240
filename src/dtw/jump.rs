//! The repetition-aware rule ([`StepRule::Jump`]): JumpDTW (Fremerey, Müller & Clausen, ISMIR 2010) in the
//! one windowed programme of [`super::kernel`].
//!
//! The first series (the reference, rows) advances monotonically; the second series (columns) is cut into
//! cycles by boundaries `b_0 < b_1 < … < b_K` (cycle `k` holds the columns `b_k ..= b_{k+1} − 1`). Inside a
//! cycle the smooth rule applies: the steps (1,1), (1,0), (0,1), the non-diagonal ones weighted by `k ≥ 1`
//! ([`super::SlopeMode::Local`]; `k = 1` is classic DTW). At cycle boundaries the column may also *jump*: the
//! cell `(i, b_s)` at the start of any cycle `s` may be entered from `(i − 1, b_{t+1} − 1)`, the end of any
//! cycle `t`, at the extra cost `penalty`:
//!
//! ```text
//! γ(i, j) = min( γ(i−1, j−1) + δ, γ(i−1, j) + k·δ, γ(i, j−1) + k·δ,
//!                [j = b_s]  min_t γ(i−1, b_{t+1} − 1) + penalty + δ )
//! ```
//!
//! A forward jump (`s > t + 1`) skips the cycles `t + 1 .. s − 1` of the second series, a backward jump
//! (`s ≤ t`) repeats cycles `s ..= t`; `s = t + 1` is the ordinary diagonal step, which wins the tie. The
//! minimum over the cycle ends of row `i − 1` is the same for every cycle start of row `i`, so it is taken once
//! per row: the programme stays O(n·m) time (plus O(n·K)) and one traceback byte per cell, and the row's
//! chosen cycle end is kept (one `u32` per row) for the traceback.

use super::kernel::{Recurrence, RowSpan, Step};
use crate::control::{try_vec, try_with_capacity};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// Parameters of the repetition-aware rule [`StepRule::Jump`](super::StepRule::Jump).
#[derive(Debug, Clone, PartialEq)]
pub struct JumpRule {
    /// Cycle boundaries of the second series (columns), strictly increasing, at least two, the last at most
    /// `m` (the column after the last cycle). Cycle `k` is the columns `boundaries[k] .. boundaries[k+1]`.
    pub boundaries: Vec<usize>,
    /// Extra cost of a jump (finite, ≥ 0), in the units of the local distance.
    pub penalty: f64,
    /// Weight `k ≥ 1` of the non-diagonal steps inside a cycle (local mode; 1 is classic DTW).
    pub slope_weight: f64,
}

impl JumpRule {
    /// Checks the rule against an `n × m` problem, naming the bad parameter.
    pub(crate) fn validate(&self, m: usize) -> Result<()> {
        let bad =
            |name: &'static str, reason: String| StylewarpError::InvalidParameter { name, reason };
        let b = &self.boundaries;
        if b.len() < 2 {
            return Err(bad(
                "boundaries",
                format!(
                    "a jump rule needs at least one cycle (two boundaries), got {}",
                    b.len()
                ),
            ));
        }
        if let Some(k) = (1..b.len()).find(|&k| b[k] <= b[k - 1]) {
            return Err(bad(
                "boundaries",
                format!(
                    "cycle boundaries must be strictly increasing, but boundary {k} ({}) follows {}",
                    b[k],
                    b[k - 1]
                ),
            ));
        }
        if b[b.len() - 1] > m {
            return Err(bad(
                "boundaries",
                format!(
                    "the last cycle boundary ({}) lies beyond the second series' {m} frames",
                    b[b.len() - 1]
                ),
            ));
        }
        if !(self.penalty.is_finite() && self.penalty >= 0.0) {
            return Err(bad(
                "jump_penalty",
                format!("must be a finite number ≥ 0, got {}", self.penalty),
            ));
        }
        if !(self.slope_weight.is_finite() && self.slope_weight >= 1.0) {
            return Err(bad(
                "slope_weight",
                format!(
                    "must be a finite number ≥ 1 (1 is classic DTW), got {}",
                    self.slope_weight
                ),
            ));
        }
        Ok(())
    }

    /// Bytes [`JumpRows`] allocates for an `n × m` problem.
    pub(crate) fn row_bytes(&self, n: usize, m: usize) -> usize {
        m.saturating_add(1)
            .saturating_mul(16)
            .saturating_add(n.saturating_mul(4))
            .saturating_add(self.boundaries.len().saturating_mul(16))
    }
}

/// Traceback codes of one cell.
const DIAGONAL: u8 = 0;
const VERTICAL: u8 = 1;
const HORIZONTAL: u8 = 2;
const JUMP: u8 = 3;

/// Rolling rows of the jump programme.
pub(crate) struct JumpRows {
    /// Cycle ends `b_1 − 1 .. b_K − 1`, ascending.
    ends: Vec<usize>,
    /// `is_start[j]`: column `j` starts a cycle.
    is_start: Vec<bool>,
    penalty: f64,
    k: f64,
    /// Costs of the previous row and of the row being computed, indexed by column (+inf outside its span).
    prev: Vec<f64>,
    cur: Vec<f64>,
    /// Span of the previous row.
    prev_span: Option<(usize, usize)>,
    /// Per row: the column of the cycle end a jump into that row comes from (`u32::MAX`: none).
    from: Vec<u32>,
    /// Whether row 0 starts afresh at every column (open begin).
    open_begin: bool,
}

impl JumpRows {
    /// Rows for a validated `rule` over `window` whose costs are scaled with the inputs: a jump costs
    /// `penalty`, the rule's penalty in the scaled units ([`super::distance::LocalCost::scaled`]).
    /// Allocated fallibly.
    pub(crate) fn new(rule: &JumpRule, window: &Window, penalty: f64) -> Result<Self> {
        let (n, m) = (window.n_rows(), window.n_cols());
        let b = &rule.boundaries;
        let mut ends = try_with_capacity(b.len(), "the cycle ends")?;
        ends.extend(b[1..].iter().map(|&e| e - 1));
        let mut is_start = try_vec(m, false, "the cycle-start flags")?;
        for &s in &b[..b.len() - 1] {
            is_start[s] = true;
        }
        Ok(JumpRows {
            ends,
            is_start,
            penalty,
            k: rule.slope_weight,
            prev: try_vec(m, f64::INFINITY, "a rolling row of the jump programme")?,
            cur: try_vec(m, f64::INFINITY, "a rolling row of the jump programme")?,
            prev_span: None,
            from: try_vec(n, u32::MAX, "the jump sources")?,
            open_begin: false,
        })
    }

    /// The cheapest cycle end of the previous row (cost, column), if any is inside its span and finite.
    fn best_end(&self) -> Option<(f64, usize)> {
        let (plo, phi) = self.prev_span?;
        let mut best: Option<(f64, usize)> = None;
        for &e in &self.ends {
            if e < plo || e > phi {
                continue;
            }
            let g = self.prev[e];
            if g.is_finite() && best.is_none_or(|(b, _)| g < b) {
                best = Some((g, e));
            }
        }
        best
    }
}

impl Recurrence for JumpRows {
    type Code = u8;
    /// The row of the current cell (the traceback needs it to find the row's jump source).
    type Selector = usize;

    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [u8]) {
        let RowSpan { i, lo, hi, prev } = span;
        let inf = f64::INFINITY;
        let k = self.k;
        let jump = self.best_end().map(|(g, e)| (g + self.penalty, e));
        if let Some((_, e)) = jump {
            self.from[i] = e as u32;
        }
        let (plo, phi) = prev.unwrap_or((1, 0));
        let above = |j: usize, prev: &[f64]| {
            if j >= plo && j <= phi {
                prev[j]
            } else {
                inf
            }
        };
        let mut left = inf;
        for j in lo..=hi {
            let d = delta[j - lo];
            // Row 0 starts at column 0, or afresh at every column with an open begin.
            let (mut best, mut code) = if i == 0 && (j == 0 || self.open_begin) {
                (d, DIAGONAL)
            } else {
                let diag = if j > 0 { above(j - 1, &self.prev) } else { inf };
                (diag + d, DIAGONAL)
            };
            let up = above(j, &self.prev) + k * d;
            if up < best {
                (best, code) = (up, VERTICAL);
            }
            let side = left + k * d;
            if side < best {
                (best, code) = (side, HORIZONTAL);
            }
            if self.is_start[j] {
                if let Some((g, _)) = jump {
                    let v = g + d;
                    if v < best {
                        (best, code) = (v, JUMP);
                    }
                }
            }
            self.cur[j] = best;
            codes[j - lo] = code;
            left = best;
        }
        // Entries outside a row's span are stale; they are never read (`above` and `best_end` check spans).
        std::mem::swap(&mut self.prev, &mut self.cur);
        self.prev_span = Some((lo, hi));
    }

    fn set_open_begin(&mut self, open: bool) {
        self.open_begin = open;
    }

    fn final_cost(&self, j: usize) -> f64 {
        self.prev[j]
    }

    fn row_min(&self, span: RowSpan) -> f64 {
        self.prev[span.lo..=span.hi]
            .iter()
            .fold(f64::INFINITY, |a, &b| if b < a { b } else { a })
    }

    /// The costs of the row (its span is the caller's).
    fn state_len(&self, w: usize) -> usize {
        w
    }

    fn save_state(&self, lo: usize, hi: usize, out: &mut [f64]) {
        out.copy_from_slice(&self.prev[lo..=hi]);
    }

    fn restore_state(&mut self, saved: Option<(usize, usize, &[f64])>) {
        match saved {
            None => {
                self.prev.fill(f64::INFINITY);
                self.prev_span = None;
            }
            Some((lo, hi, values)) => {
                self.prev[lo..=hi].copy_from_slice(values);
                self.prev_span = Some((lo, hi));
            }
        }
    }

    fn end_selector(&self) -> usize {
        self.from.len() - 1
    }

    fn back(&self, row: usize, code: u8) -> (Step, usize) {
        match code {
            VERTICAL => (Step::Vertical, row.saturating_sub(1)),
            HORIZONTAL => (Step::Horizontal, row),
            JUMP => (Step::Jump(self.from[row] as usize), row.saturating_sub(1)),
            _ => (Step::Diagonal, row.saturating_sub(1)),
        }
    }
}

#[cfg(test)]
mod tests {
    use ndarray::Array2;

    use super::super::tests::Rng;
    use super::super::{dtw, StepRule};
    use super::*;

    fn delta(x: &Array2<f64>, y: &Array2<f64>, i: usize, j: usize) -> f64 {
        (&x.row(i) - &y.row(j)).mapv(|v| v * v).sum().sqrt()
    }

    /// The cost of one step into `(i, j)` from `from` under `rule`, or `None` if the rule has no such step.
    fn step_cost(rule: &JumpRule, from: (usize, usize), to: (usize, usize), d: f64) -> Option<f64> {
        let b = &rule.boundaries;
        let is_end = b[1..].iter().any(|&e| e - 1 == from.1);
        let is_start = b[..b.len() - 1].contains(&to.1);
        let smooth = match (to.0 - from.0, to.1 as i64 - from.1 as i64) {
            (1, 1) => Some(d),
            (1, 0) | (0, 1) => Some(rule.slope_weight * d),
            _ => None,
        };
        let jump = (to.0 == from.0 + 1 && is_end && is_start).then_some(rule.penalty + d);
        match (smooth, jump) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Minimum over every path from (0, 0) to (n−1, m−1) by depth-first enumeration of all its steps:
    /// (1,1), (1,0), (0,1) and every jump from a cycle end to a cycle start of the next row.
    fn brute_force(x: &Array2<f64>, y: &Array2<f64>, rule: &JumpRule) -> f64 {
        let (n, m) = (x.nrows(), y.nrows());
        fn walk(
            x: &Array2<f64>,
            y: &Array2<f64>,
            rule: &JumpRule,
            at: (usize, usize),
            cost: f64,
            best: &mut f64,
        ) {
            let (n, m) = (x.nrows(), y.nrows());
            if at == (n - 1, m - 1) {
                *best = best.min(cost);
            }
            let mut next = vec![(at.0, at.1 + 1)];
            if at.0 + 1 < n {
                next.extend((0..m).map(|j| (at.0 + 1, j)));
            }
            for to in next {
                if to.1 >= m {
                    continue;
                }
                if let Some(c) = step_cost(rule, at, to, delta(x, y, to.0, to.1)) {
                    walk(x, y, rule, to, cost + c, best);
                }
            }
        }
        let mut best = f64::INFINITY;
        walk(x, y, rule, (0, 0), delta(x, y, 0, 0), &mut best);
        assert!(n > 0 && m > 0);
        best
    }

    /// The cost of a returned path under the rule (panics on a step the rule does not allow).
    fn path_cost(
        x: &Array2<f64>,
        y: &Array2<f64>,
        rule: &JumpRule,
        path: &[(usize, usize)],
    ) -> f64 {
        let mut cost = delta(x, y, 0, 0);
        assert_eq!(path[0], (0, 0));
        for w in path.windows(2) {
            cost += step_cost(rule, w[0], w[1], delta(x, y, w[1].0, w[1].1))
                .unwrap_or_else(|| panic!("step {:?} -> {:?} is not allowed", w[0], w[1]));
        }
        cost
    }

    #[test]
    fn jump_programme_matches_brute_force_on_small_inputs() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut jumped = 0;
        for case in 0..60 {
            let n = 2 + case % 4;
            let m = 3 + (case / 4) % 4;
            let x = Array2::from_shape_fn((n, 2), |_| rng.next());
            let y = Array2::from_shape_fn((m, 2), |_| rng.next());
            // Random boundaries: a sorted subset of 0..=m with at least two entries.
            let mut boundaries: Vec<usize> = (0..=m).filter(|_| rng.next() < 0.6).collect();
            while boundaries.len() < 2 {
                boundaries = vec![0, m];
            }
            let rule = JumpRule {
                boundaries,
                penalty: [0.0, 0.05, 0.3][case % 3],
                slope_weight: [1.0, 1.5][case % 2],
            };
            let window = Window::full(n, m).unwrap();
            let a = dtw(x.view(), y.view(), &window, &StepRule::Jump(rule.clone())).unwrap();
            let expected = brute_force(&x, &y, &rule);
            assert!(
                (a.cost - expected).abs() <= 1e-12 * expected.max(1.0),
                "case {case}: {} vs brute force {expected} ({rule:?})",
                a.cost
            );
            assert_eq!(*a.path.last().unwrap(), (n - 1, m - 1));
            let recomputed = path_cost(&x, &y, &rule, &a.path);
            assert!((recomputed - a.cost).abs() <= 1e-12 * a.cost.max(1.0));
            let plain: f64 = a.path.iter().map(|&(i, j)| delta(&x, &y, i, j)).sum();
            assert!((plain - a.distance).abs() <= 1e-12 * plain.max(1.0));
            jumped += a
                .path
                .windows(2)
                .any(|w| w[1].1 < w[0].1 || w[1].1 > w[0].1 + 1) as usize;
        }
        // The cases exercise jumps, not only the smooth steps.
        assert!(jumped >= 5, "only {jumped} of the paths jump");
    }

    #[test]
    fn one_cycle_is_the_slope_rule() {
        let mut rng = Rng(7);
        let x = Array2::from_shape_fn((9, 3), |_| rng.next());
        let y = Array2::from_shape_fn((12, 3), |_| rng.next());
        let window = Window::full(9, 12).unwrap();
        let jump = StepRule::Jump(JumpRule {
            boundaries: vec![0, 12],
            penalty: 0.0,
            slope_weight: 1.0,
        });
        let a = dtw(x.view(), y.view(), &window, &jump).unwrap();
        let b = dtw(x.view(), y.view(), &window, &StepRule::Symmetric).unwrap();
        assert_eq!(a.cost, b.cost);
        assert_eq!(a.path, b.path);
    }

    #[test]
    fn repeats_the_cycle_of_a_shorter_series() {
        // y holds one cycle 0,1,2,3; x the same cycle three times: the path repeats y's cycle twice.
        let cycle = [0.0, 1.0, 2.0, 3.0];
        let x = Array2::from_shape_fn((12, 1), |(i, _)| cycle[i % 4]);
        let y = Array2::from_shape_fn((4, 1), |(j, _)| cycle[j]);
        let rule = StepRule::Jump(JumpRule {
            boundaries: vec![0, 4],
            penalty: 0.01,
            slope_weight: 1.0,
        });
        let a = dtw(x.view(), y.view(), &Window::full(12, 4).unwrap(), &rule).unwrap();
        assert!((a.cost - 0.02).abs() < 1e-12, "cost {}", a.cost);
        let expected: Vec<(usize, usize)> = (0..12).map(|i| (i, i % 4)).collect();
        assert_eq!(a.path, expected);
    }

    #[test]
    fn bad_rules_are_named() {
        let x = Array2::<f64>::zeros((3, 1));
        let window = Window::full(3, 3).unwrap();
        for (boundaries, penalty, k, name) in [
            (vec![0], 0.0, 1.0, "boundaries"),
            (vec![0, 2, 2], 0.0, 1.0, "boundaries"),
            (vec![0, 4], 0.0, 1.0, "boundaries"),
            (vec![0, 3], -1.0, 1.0, "jump_penalty"),
            (vec![0, 3], f64::NAN, 1.0, "jump_penalty"),
            (vec![0, 3], 0.0, 0.5, "slope_weight"),
        ] {
            let rule = StepRule::Jump(JumpRule {
                boundaries,
                penalty,
                slope_weight: k,
            });
            match dtw(x.view(), x.view(), &window, &rule) {
                Err(StylewarpError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
                other => panic!("expected an error naming {name}, got {other:?}"),
            }
        }
    }

    #[test]
    fn respects_the_memory_budget_and_the_cancel_flag() {
        use crate::control::RunControl;
        use std::sync::atomic::AtomicBool;
        let x = Array2::from_shape_fn((300, 2), |(i, k)| (i * (k + 1)) as f64 * 0.01);
        let window = Window::full(300, 300).unwrap();
        let rule = StepRule::Jump(JumpRule {
            boundaries: vec![0, 100, 200, 300],
            penalty: 0.0,
            slope_weight: 1.0,
        });
        let small = RunControl {
            memory_limit: 10_000,
            ..RunControl::default()
        };
        assert!(matches!(
            super::super::dtw_with(x.view(), x.view(), &window, &rule, &small),
            Err(StylewarpError::MemoryLimit { .. })
        ));
        let flag = AtomicBool::new(true);
        let cancelled = RunControl {
            cancel: Some(&flag),
            ..RunControl::default()
        };
        assert!(matches!(
            super::super::dtw_with(x.view(), x.view(), &window, &rule, &cancelled),
            Err(StylewarpError::Interrupted)
        ));
    }
}
