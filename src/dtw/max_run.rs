//! The exact `max_run` rule: symmetric costs, at most `Lh[i]` consecutive horizontal steps in row `i` and at
//! most `Lv[j]` consecutive vertical steps in column `j`.
//!
//! # State-augmented programme
//! Each cell has the states `D` (entered diagonally, or the start), `H_1..H_Lh[i]` (entered by the r-th
//! consecutive horizontal step) and `V_1..V_Lv[j]` (r-th consecutive vertical step):
//!
//! ```text
//! D(i,j)   = δ + min over all states of (i−1, j−1)
//! H_1(i,j) = δ + min(D, V_1..V_Lv) of (i, j−1)        H_r(i,j) = δ + H_{r−1}(i, j−1)
//! V_1(i,j) = δ + min(D, H_1..H_Lh) of (i−1, j)        V_r(i,j) = δ + V_{r−1}(i−1, j)
//! ```
//!
//! The minimum over all states of the end cell is the optimum over every path that respects the limits —
//! exact, unlike run counters that follow the argmin predecessor.
//!
//! # Compact traceback
//! `H_r`/`V_r` for `r > 1` have a single predecessor, so a cell only stores `a` = argmin over its non-V
//! states (`0` = D, `r` = H_r; the entry of a V_1 step leaving it), `b` = argmin over its non-H states
//! (`0` = D, `r` = V_r; the entry of an H_1 step) and one bit saying which of the two is the overall argmin
//! (the entry of a diagonal step). Packed, that is `2·⌈log2(L+1)⌉ + 1` bits: **one byte per window cell for
//! L ≤ 7**, two bytes for L ≤ 127, four beyond (limits are clamped to `m − 1` and `n − 1`, which changes
//! nothing). Rolling memory: `2·m·(Lv + 2)` f64 (the vertical states of the previous and current rows) plus
//! `Lh` f64; work per cell is O(Lh + Lv).

use std::marker::PhantomData;

use super::kernel::{Recurrence, RowSpan, Step};

/// An unsigned integer that holds one packed traceback code.
pub(crate) trait PackedCode: Copy + Default {
    /// Number of bits available.
    const BITS: u32;
    /// Packs a value that fits in `BITS` bits.
    fn pack(value: u32) -> Self;
    /// The packed value.
    fn unpack(self) -> u32;
}

macro_rules! packed_code {
    ($($t:ty),*) => {$(
        impl PackedCode for $t {
            const BITS: u32 = <$t>::BITS;
            #[inline(always)]
            fn pack(value: u32) -> Self {
                value as $t
            }
            #[inline(always)]
            fn unpack(self) -> u32 {
                self as u32
            }
        }
    )*};
}
packed_code!(u8, u16, u32);

/// Bits needed to store the values `0..=max`.
pub(crate) fn bits_for(max: usize) -> u32 {
    usize::BITS - max.leading_zeros()
}

/// Where the traceback stands inside a cell.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Selector {
    /// The cell's overall argmin (entered from a diagonal step).
    Overall,
    /// The argmin over D and H states (left by a vertical step).
    NonVertical,
    /// The argmin over D and V states (left by a horizontal step).
    NonHorizontal,
    /// State H_r (r ≥ 1).
    Horizontal(u32),
    /// State V_r (r ≥ 1).
    Vertical(u32),
}

/// Rolling rows of the state-augmented programme, with codes of type `C`.
pub(crate) struct MaxRunRows<C: PackedCode> {
    horizontal: Vec<usize>,
    vertical: Vec<usize>,
    /// Vertical states per column in the row buffers (the largest vertical limit).
    stride: usize,
    bits_a: u32,
    bits_b: u32,
    prev_all: Vec<f64>,
    prev_non_v: Vec<f64>,
    prev_v: Vec<f64>,
    cur_all: Vec<f64>,
    cur_non_v: Vec<f64>,
    cur_v: Vec<f64>,
    h: Vec<f64>,
    _code: PhantomData<C>,
}

impl<C: PackedCode> MaxRunRows<C> {
    /// Rows for limits already clamped to `m − 1` (horizontal) and `n − 1` (vertical); `C` must hold
    /// [`MaxRunRows::code_bits`] bits.
    pub(crate) fn new(horizontal: Vec<usize>, vertical: Vec<usize>) -> Self {
        let m = vertical.len();
        let h_max = horizontal.iter().copied().max().unwrap_or(0);
        let stride = vertical.iter().copied().max().unwrap_or(0);
        let (bits_a, bits_b) = (bits_for(h_max), bits_for(stride));
        debug_assert!(bits_a + bits_b < C::BITS);
        let inf = f64::INFINITY;
        MaxRunRows {
            horizontal,
            vertical,
            stride,
            bits_a,
            bits_b,
            prev_all: vec![inf; m],
            prev_non_v: vec![inf; m],
            prev_v: vec![inf; m * stride],
            cur_all: vec![inf; m],
            cur_non_v: vec![inf; m],
            cur_v: vec![inf; m * stride],
            h: vec![inf; h_max],
            _code: PhantomData,
        }
    }

    /// Bits of one packed code for the given largest horizontal and vertical limits.
    pub(crate) fn code_bits(h_max: usize, v_max: usize) -> u32 {
        bits_for(h_max) + bits_for(v_max) + 1
    }
}

impl<C: PackedCode> Recurrence for MaxRunRows<C> {
    type Code = C;
    type Selector = Selector;

    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [C]) {
        let RowSpan { i, lo, hi, prev } = span;
        let inf = f64::INFINITY;
        let lh = self.horizontal[i];
        let stride = self.stride;
        let mut left_non_h = inf;
        for j in lo..=hi {
            let d = delta[j - lo];
            let (up_ok, diag) = match prev {
                None => (false, if j == 0 { 0.0 } else { inf }),
                Some((plo, phi)) => {
                    let diag_ok = j > plo && j - 1 <= phi;
                    (j <= phi, if diag_ok { self.prev_all[j - 1] } else { inf })
                }
            };
            let dstate = diag + d;
            // Vertical states of this column, V_r at index r − 1.
            let lv = self.vertical[j];
            let (pv, cv) = (
                &self.prev_v[j * stride..j * stride + lv],
                &mut self.cur_v[j * stride..j * stride + lv],
            );
            let (mut non_h, mut b) = (dstate, 0u32);
            if lv > 0 {
                cv[0] = if up_ok { self.prev_non_v[j] + d } else { inf };
                for r in 1..lv {
                    cv[r] = if up_ok { pv[r - 1] + d } else { inf };
                }
                for (r, &v) in cv.iter().enumerate() {
                    if v < non_h {
                        non_h = v;
                        b = r as u32 + 1;
                    }
                }
            }
            // Horizontal states of this row, H_r at index r − 1, updated in place from the left neighbour.
            let h = &mut self.h[..lh];
            let (mut non_v, mut a) = (dstate, 0u32);
            if lh > 0 {
                if j > lo {
                    for r in (1..lh).rev() {
                        h[r] = h[r - 1] + d;
                    }
                    h[0] = left_non_h + d;
                } else {
                    h.fill(inf);
                }
                for (r, &v) in h.iter().enumerate() {
                    if v < non_v {
                        non_v = v;
                        a = r as u32 + 1;
                    }
                }
            }
            let overall_is_non_h = non_h < non_v;
            self.cur_all[j] = if overall_is_non_h { non_h } else { non_v };
            self.cur_non_v[j] = non_v;
            left_non_h = non_h;
            let packed =
                a | (b << self.bits_a) | ((overall_is_non_h as u32) << (self.bits_a + self.bits_b));
            codes[j - lo] = C::pack(packed);
        }
        std::mem::swap(&mut self.prev_all, &mut self.cur_all);
        std::mem::swap(&mut self.prev_non_v, &mut self.cur_non_v);
        std::mem::swap(&mut self.prev_v, &mut self.cur_v);
    }

    fn end_cost(&self) -> f64 {
        self.prev_all[self.prev_all.len() - 1]
    }

    fn end_selector(&self) -> Selector {
        Selector::Overall
    }

    fn back(&self, selector: Selector, code: C) -> (Step, Selector) {
        let code = code.unpack();
        let a = code & ((1 << self.bits_a) - 1);
        let b = (code >> self.bits_a) & ((1 << self.bits_b) - 1);
        let overall_is_non_h = (code >> (self.bits_a + self.bits_b)) & 1 == 1;
        let resolved = match selector {
            Selector::Overall if overall_is_non_h => Selector::NonHorizontal,
            Selector::Overall => Selector::NonVertical,
            other => other,
        };
        let state = match resolved {
            Selector::NonVertical if a > 0 => Selector::Horizontal(a),
            Selector::NonHorizontal if b > 0 => Selector::Vertical(b),
            Selector::NonVertical | Selector::NonHorizontal => Selector::Overall, // state D
            other => other,
        };
        match state {
            Selector::Horizontal(1) => (Step::Horizontal, Selector::NonHorizontal),
            Selector::Horizontal(r) => (Step::Horizontal, Selector::Horizontal(r - 1)),
            Selector::Vertical(1) => (Step::Vertical, Selector::NonVertical),
            Selector::Vertical(r) => (Step::Vertical, Selector::Vertical(r - 1)),
            _ => (Step::Diagonal, Selector::Overall),
        }
    }
}
