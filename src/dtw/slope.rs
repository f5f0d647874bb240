//! Recurrence of the rules with one state per cell: symmetric and slope-weighted (local or accumulated).
//!
//! Every such rule has the form `γ(i,j) = min(E(γ↘, γ↓, δ), W(γ→, δ))`: an *entry* term from the previous row
//! (diagonal and vertical predecessors) and a *left* term along the row. The row is computed in two passes:
//! the entry terms (and whether the diagonal or the vertical predecessor won) in a vectorisable pass, then
//! the serial left-to-right minimum, whose dependency chain is one add (a multiply and an add for the accumulated
//! mode) and one min per cell. Memory: two rolling cost rows of `m + 1` f64, one entry row, and one byte of direction per window cell.

use super::kernel::{Recurrence, RowSpan, Step};

/// Direction code bits stored per cell (0 = diagonal); the horizontal bit overrides the vertical one.
const VERTICAL: u8 = 1;
const HORIZONTAL: u8 = 2;

/// Rows computed together by [`SlopeRows`]' interleaved strips.
const STRIP_ROWS: usize = 4;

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

/// The state of one interleaved strip while its columns are swept.
struct StripKernel<'a, W: Weighting, const R: usize> {
    weighting: W,
    bounds: [(usize, usize); R],
    rows: [&'a [f64]; R],
    prev: &'a [f64],
    cur: &'a mut [f64],
    codes: [&'a mut [u8]; R],
    left: &'a mut [f64; R],
    base: usize,
}

impl<W: Weighting, const R: usize> StripKernel<'_, W, R> {
    /// Sweeps the strip's columns `base + from .. base + to`; with `MASK`, cells outside a row's range are
    /// set to +inf (only needed near the strip's ragged ends).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // `r` indexes five parallel per-row arrays
    fn columns<const MASK: bool>(&mut self, from: usize, to: usize) {
        let weighting = self.weighting;
        let left = &mut *self.left;
        for t in from..to {
            let j = self.base + t;
            let (mut diag, mut up) = (self.prev[t], self.prev[t + 1]);
            for r in 0..R {
                let d = self.rows[r][t];
                let (e, diag_wins) = weighting.entry(diag, up, d);
                let l = weighting.left(left[r], d);
                let horizontal = l < e;
                let mut c = if horizontal { l } else { e };
                if MASK && (j < self.bounds[r].0 || j > self.bounds[r].1) {
                    c = f64::INFINITY;
                }
                self.codes[r][t] = (!diag_wins) as u8 | ((horizontal as u8) << 1);
                diag = left[r];
                up = c;
                left[r] = c;
            }
            self.cur[t] = left[R - 1];
        }
    }
}

/// Rolling rows of a one-state rule. Buffers are indexed by column + 1; index 0 is the virtual column −1.
pub(crate) struct SlopeRows<W: Weighting> {
    weighting: W,
    prev: Vec<f64>,
    cur: Vec<f64>,
    /// Codes of one strip over its column range, row after row.
    scratch: Vec<u8>,
}

impl<W: Weighting> SlopeRows<W> {
    /// Masks the stale columns of the previous row (or seeds the virtual start for row 0) before rows that
    /// read columns `lo − 1 ..= hi` of it.
    #[inline(always)]
    fn prepare_prev(&mut self, lo: usize, hi: usize, prev: Option<(usize, usize)>) {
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
    }

    /// `R` rows interleaved column by column: row `r + 1` reads row `r`'s fresh values from registers, so the
    /// `R` serial chains (one add and one min per cell each) overlap in the pipeline.
    #[inline(always)]
    fn interleaved<const R: usize>(
        &mut self,
        spans: &[RowSpan],
        delta: &[f64],
        stride: usize,
        codes: &mut [u8],
    ) {
        let inf = f64::INFINITY;
        let (base, top) = (spans[0].lo, spans[R - 1].hi);
        self.prepare_prev(base, top, spans[0].prev);
        let bounds: [(usize, usize); R] = std::array::from_fn(|r| (spans[r].lo, spans[r].hi));
        let rows: [&[f64]; R] = std::array::from_fn(|r| &delta[r * stride..r * stride + stride]);
        let weighting = self.weighting;
        let mut left = [inf; R];
        debug_assert!(spans.len() == R);
        {
            let (scratch, prev, cur) = (&mut self.scratch[..R * stride], &self.prev, &mut self.cur);
            let (prev, cur) = (&prev[base..=top + 1], &mut cur[base + 1..=top + 1]);
            let codes_rows: [&mut [u8]; R] = {
                let mut rest = scratch;
                std::array::from_fn(|_| {
                    let (head, tail) = std::mem::take(&mut rest).split_at_mut(stride);
                    rest = tail;
                    head
                })
            };
            // Columns where every row of the strip is inside its range need no masking.
            let inner_lo = bounds[R - 1].0.max(base) - base;
            let inner_hi = (bounds[0].1 + 1).min(top + 1).max(inner_lo + base) - base;
            let mut kernel = StripKernel {
                weighting,
                bounds,
                rows,
                prev,
                cur,
                codes: codes_rows,
                left: &mut left,
                base,
            };
            kernel.columns::<true>(0, inner_lo);
            kernel.columns::<false>(inner_lo, inner_hi);
            kernel.columns::<true>(inner_hi, stride);
        }
        let mut offset = 0;
        for (r, &(lo, hi)) in bounds.iter().enumerate() {
            let w = hi - lo + 1;
            let start = r * stride + lo - base;
            codes[offset..offset + w].copy_from_slice(&self.scratch[start..start + w]);
            offset += w;
        }
        if spans[0].prev.is_none() {
            self.prev[0] = inf;
        }
        std::mem::swap(&mut self.prev, &mut self.cur);
    }

    /// Rows for problems with `m` columns.
    pub(crate) fn new(weighting: W, m: usize) -> Self {
        SlopeRows {
            weighting,
            prev: vec![f64::INFINITY; m + 1],
            cur: vec![f64::INFINITY; m + 1],
            scratch: vec![0; STRIP_ROWS * m],
        }
    }
}

impl<W: Weighting> Recurrence for SlopeRows<W> {
    type Code = u8;
    type Selector = ();
    const STRIP: usize = STRIP_ROWS;

    #[inline(always)]
    fn strip(&mut self, spans: &[RowSpan], delta: &[f64], stride: usize, codes: &mut [u8]) {
        match spans.len() {
            4 => self.interleaved::<4>(spans, delta, stride, codes),
            3 => self.interleaved::<3>(spans, delta, stride, codes),
            2 => self.interleaved::<2>(spans, delta, stride, codes),
            _ => self.interleaved::<1>(spans, delta, stride, codes),
        }
    }

    #[inline(always)]
    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [u8]) {
        self.interleaved::<1>(&[span], delta, span.hi - span.lo + 1, codes);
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
