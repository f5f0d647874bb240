//! Recurrence of the rules with one state per cell: symmetric and slope-weighted (local or accumulated).
//!
//! Every such rule has the form `γ(i,j) = min(E(γ↘, γ↓, δ), W(γ→, δ))`: an *entry* term from the previous row
//! (diagonal and vertical predecessors) and a *left* term along the row. The row is computed in two passes:
//! the entry terms (and whether the diagonal or the vertical predecessor won) in a vectorisable pass, then
//! the serial left-to-right minimum, whose dependency chain is one add (a multiply and an add for the accumulated
//! mode) and one min per cell. Memory: two rolling cost rows of `m + 1` f64, one entry row, and one byte of direction per window cell.

use super::kernel::{Recurrence, RowSpan, Step};

/// Direction codes stored per cell; the horizontal bit (2) overrides the other two.
const DIAGONAL: u8 = 0;
const VERTICAL: u8 = 1;
const HORIZONTAL: u8 = 2;

/// The cost terms of a one-state rule.
pub(crate) trait Weighting: Copy {
    /// The entry term from the diagonal and vertical predecessors, and whether the diagonal won (ties go
    /// to the diagonal).
    fn entry(self, diag: f64, up: f64, delta: f64) -> (f64, bool);
    /// The term of a horizontal step from the left neighbour.
    fn left(self, left: f64, delta: f64) -> f64;
}

/// Classic DTW: `δ + min(γ↘, γ↓, γ→)`.
#[derive(Clone, Copy)]
pub(crate) struct Symmetric;

impl Weighting for Symmetric {
    #[inline(always)]
    fn entry(self, diag: f64, up: f64, delta: f64) -> (f64, bool) {
        let diag_wins = diag <= up;
        (delta + if diag_wins { diag } else { up }, diag_wins)
    }
    #[inline(always)]
    fn left(self, left: f64, delta: f64) -> f64 {
        left + delta
    }
}

/// `min(γ↘ + δ, γ↓ + kδ, γ→ + kδ)`.
#[derive(Clone, Copy)]
pub(crate) struct LocalSlope {
    pub k: f64,
}

impl Weighting for LocalSlope {
    #[inline(always)]
    fn entry(self, diag: f64, up: f64, delta: f64) -> (f64, bool) {
        let d = diag + delta;
        let v = up + self.k * delta;
        let diag_wins = d <= v;
        (if diag_wins { d } else { v }, diag_wins)
    }
    #[inline(always)]
    fn left(self, left: f64, delta: f64) -> f64 {
        left + self.k * delta
    }
}

/// The paper's `δ + min(γ↘, kγ↓, kγ→)`.
#[derive(Clone, Copy)]
pub(crate) struct AccumulatedSlope {
    pub k: f64,
}

impl Weighting for AccumulatedSlope {
    #[inline(always)]
    fn entry(self, diag: f64, up: f64, delta: f64) -> (f64, bool) {
        let v = self.k * up;
        let diag_wins = diag <= v;
        (delta + if diag_wins { diag } else { v }, diag_wins)
    }
    #[inline(always)]
    fn left(self, left: f64, delta: f64) -> f64 {
        self.k * left + delta
    }
}

/// Rolling rows of a one-state rule. Buffers are indexed by column + 1; index 0 is the virtual column −1.
pub(crate) struct SlopeRows<W: Weighting> {
    weighting: W,
    prev: Vec<f64>,
    cur: Vec<f64>,
    entry: Vec<f64>,
}

impl<W: Weighting> SlopeRows<W> {
    /// Rows for problems with `m` columns.
    pub(crate) fn new(weighting: W, m: usize) -> Self {
        SlopeRows {
            weighting,
            prev: vec![f64::INFINITY; m + 1],
            cur: vec![f64::INFINITY; m + 1],
            entry: vec![0.0; m],
        }
    }
}

impl<W: Weighting> Recurrence for SlopeRows<W> {
    type Code = u8;
    type Selector = ();

    #[inline(always)]
    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [u8]) {
        let RowSpan { lo, hi, prev, .. } = span;
        let w = hi - lo + 1;
        match prev {
            // Row 0: the path starts at (0, 0) as if entered diagonally from a virtual cell of cost 0.
            None => self.prev[0] = 0.0,
            // Columns of the previous row outside its range hold stale costs from older rows: mask them.
            Some((plo, phi)) => {
                if hi > phi {
                    self.prev[phi + 2..=hi + 1].fill(f64::INFINITY);
                }
                if lo == plo && lo > 0 {
                    self.prev[lo] = f64::INFINITY;
                }
            }
        }
        let weighting = self.weighting;
        let diag = &self.prev[lo..lo + w];
        let up = &self.prev[lo + 1..lo + 1 + w];
        let entry = &mut self.entry[..w];
        let codes = &mut codes[..w];
        let delta = &delta[..w];
        for j in 0..w {
            let (e, diag_wins) = weighting.entry(diag[j], up[j], delta[j]);
            entry[j] = e;
            codes[j] = if diag_wins { DIAGONAL } else { VERTICAL };
        }
        let cur = &mut self.cur[lo + 1..lo + 1 + w];
        let mut left = f64::INFINITY;
        for j in 0..w {
            let l = weighting.left(left, delta[j]);
            let e = entry[j];
            // Branch-free: the horizontal bit overrides the diagonal/vertical code (ties keep the entry).
            let horizontal = l < e;
            codes[j] |= (horizontal as u8) << 1;
            // `if` rather than `f64::min`: one `minsd`, no NaN handling on the dependency chain.
            left = if horizontal { l } else { e };
            cur[j] = left;
        }
        if prev.is_none() {
            self.prev[0] = f64::INFINITY;
        }
        std::mem::swap(&mut self.prev, &mut self.cur);
    }

    fn end_cost(&self) -> f64 {
        self.prev[self.prev.len() - 1]
    }

    fn end_selector(&self) {}

    #[inline]
    fn back(&self, _: (), code: u8) -> (Step, ()) {
        let step = if code & HORIZONTAL != 0 {
            Step::Horizontal
        } else if code == VERTICAL {
            Step::Vertical
        } else {
            Step::Diagonal
        };
        (step, ())
    }
}
