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
//! L ≤ 7**, two bytes for L ≤ 127, four for L ≤ 32 767 and eight beyond (up to 53 bits). Limits are first
//! clamped to what the window allows (a row's width − 1, a column's height − 1), which changes nothing, so a
//! huge `max_run` inside a band still gets one-byte codes.
//!
//! # Row passes
//! `D` and the `V` states depend only on the previous row, and `H_r(i, j) = δ(i,j) + (δ(i,j−1) + (… +
//! (δ(i,j−r+1) + min(D, V…)(i, j−r))))` only on this row's `min(D, V…)`, so no state chains along the row
//! through a minimum: a row is two column passes that vectorise (the vertical states and their minimum, then
//! the horizontal states, the overall minimum and the codes), over rows stored state-major. A row whose
//! limits all equal a small `L` (1–3, e.g. the paper's 2) runs an exact kernel with `L` states unrolled;
//! otherwise states go in masked blocks of four (a state above its row's or column's limit is +inf). Each
//! sum is formed with the same additions in the same order as the recursion, and ties go the same way
//! (D first, then the lowest `r`; the non-V minimum when both minima are equal), so costs and paths are
//! exactly those of the cell-by-cell recursion. Rolling memory is window-relative: with `c` = the widest span
//! a row reads (`hi[i] − lo[i−1] + 1`, about the window width), `2·c·(⌈Lv/4⌉·4 + 2) + 8·c` f64 (the
//! vertical states of the previous and current rows, and row scratch), plus `m` f64 of limits; work per
//! cell is O(Lh + Lv).
//!
//! # Skewed strips
//! Rows come in strips of eight. A strip whose rows' and columns' limits are all at most 4 (the common case:
//! the paper's `max_run = 2`, and most rows of the slope-adaptive schedule) runs instead as one skewed strip
//! of module `skewed`, vectorised across its rows, which is several times faster on narrow windows; it gives
//! the same bits as the row passes, and leaves the same rolling state behind. Its buffers take
//! `17·8` bytes per column of the widest strip (at most `min(m, 8·c) + 8` columns). A strip whose rows
//! overlap too little (a steep window, where most lanes would sweep cells outside their rows) stays on the
//! row passes.

use std::marker::PhantomData;

use super::distance::SeriesPair;
use super::kept::AnyBits;
use super::kernel::{rows_one_at_a_time, Recurrence, RowSpan, Step};
use super::lanes::Backend;
use super::skew;
use crate::control::{try_vec, try_with_capacity};
use crate::window::Window;
use crate::Result;
use skewed::{RunStrip, Sweep, ALL, MAX_STATES, NON_V, ROWS};

mod skewed;

/// An unsigned integer that holds one packed traceback code.
///
/// # Safety
/// Every bit pattern must be a valid value of the type, and all-zero bytes its `Default` (the traceback
/// buffer is a fresh zeroed block or a previous programme's, see `kept`).
pub(crate) unsafe trait PackedCode: AnyBits + Default {
    /// Number of bits available.
    const BITS: u32;
    /// Packs a value that fits in `BITS` bits, given as an exactly representable integer in f64.
    fn pack(value: f64) -> Self;
    /// Packs a value that fits in `BITS` bits.
    fn from_u32(value: u32) -> Self;
    /// The packed value.
    fn unpack(self) -> u64;
}

macro_rules! packed_code {
    ($($t:ty, $via:ty);*) => {$(
        // SAFETY: an unsigned integer: every bit pattern is a value, all-zero bytes are 0, its default.
        unsafe impl PackedCode for $t {
            const BITS: u32 = <$t>::BITS;
            #[inline(always)]
            fn pack(value: f64) -> Self {
                // Through u32 for the narrow codes: the conversion the row loop vectorises.
                value as $via as $t
            }
            #[inline(always)]
            fn from_u32(value: u32) -> Self {
                value as $t
            }
            #[inline(always)]
            fn unpack(self) -> u64 {
                self as u64
            }
        }
    )*};
}
packed_code!(u8, u32; u16, u32; u32, u32; u64, u64);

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
    Horizontal(u64),
    /// State V_r (r ≥ 1).
    Vertical(u64),
}

/// Front padding (inf or 0) of the row-local scratch rows, so shifted reads `t − k` never go below index 0.
/// At least the largest block of states.
const PAD: usize = BLOCK;

/// States per block in the general (masked) path.
const BLOCK: usize = 4;

/// Rolling rows of the state-augmented programme, with codes of type `C`.
///
/// The rolling rows of the previous and the current row are window-relative: column `j` of a row starting at
/// `lo` sits at `t = j − lo`, so every buffer holds [`MaxRunRows::capacity`] entries, not `m`. The vertical
/// states are stored state-major (`V_r` at `(r − 1)·capacity + t`) so that a pass over a row's columns reads
/// and writes contiguous memory. Scratch rows with shifted reads carry [`PAD`] entries in front.
pub(crate) struct MaxRunRows<C: PackedCode> {
    horizontal: Vec<usize>,
    /// Vertical limits as f64, for branch-free comparisons against a state number.
    vertical: Vec<f64>,
    /// Vertical limits capped at 255, for a quick maximum over a strip's columns.
    vertical_class: Vec<u8>,
    /// Entries of every rolling row (see [`MaxRunRows::capacity`]).
    cap: usize,
    /// First column of the last computed row.
    last_lo: usize,
    /// Whether row 0 starts afresh at every column (open begin).
    open_begin: bool,
    bits_a: u32,
    bits_b: u32,
    /// Vertical state rows allocated (the largest vertical limit rounded up to a whole [`BLOCK`]).
    v_rows: usize,
    /// `2^bits_a` and `2^(bits_a + bits_b)`: where `b` and the overall bit go in a packed code.
    scale_b: f64,
    scale_flag: f64,
    /// Overall minimum of column `lo + t` at index `t + 1` (index 0 is column `lo − 1`, +inf but for the
    /// virtual start of row 0).
    prev_all: Vec<f64>,
    cur_all: Vec<f64>,
    prev_non_v: Vec<f64>,
    cur_non_v: Vec<f64>,
    prev_v: Vec<f64>,
    cur_v: Vec<f64>,
    /// The row's local distances, `PAD` zeros in front.
    delta: Vec<f64>,
    /// The row's minimum over D and V states (`PAD` infinities in front) and its argmin `b`.
    non_h: Vec<f64>,
    arg_b: Vec<f64>,
    /// Running minimum over D and H states and its argmin `a` while several blocks of H states are added.
    non_v: Vec<f64>,
    arg_a: Vec<f64>,
    /// The last H state of a block, the base of the next one (`PAD` infinities in front), ping-ponged.
    h_base: [Vec<f64>; 2],
    /// The buffers of the skewed strips; `None` runs every row through the row passes (no vertical states,
    /// codes of more than 31 bits, or forced by a test).
    skewed: Option<RunStrip>,
    _code: PhantomData<C>,
}

impl<C: PackedCode> MaxRunRows<C> {
    /// Rows for limits already clamped to the window (see `clamp_limits` in `dtw/mod.rs`); `C` must hold
    /// [`MaxRunRows::code_bits`] bits. Allocated fallibly, [`MaxRunRows::row_bytes`] bytes.
    pub(crate) fn new(
        horizontal: Vec<usize>,
        vertical: Vec<usize>,
        window: &Window,
    ) -> Result<Self> {
        let cap = Self::capacity(window);
        let h_max = horizontal.iter().copied().max().unwrap_or(0);
        let v_max = vertical.iter().copied().max().unwrap_or(0);
        let (bits_a, bits_b) = (bits_for(h_max), bits_for(v_max));
        debug_assert!(bits_a + bits_b < C::BITS);
        let v_rows = v_max.div_ceil(BLOCK) * BLOCK;
        let inf = f64::INFINITY;
        let row =
            |len: usize, value: f64| try_vec(len, value, "a rolling row of the max_run states");
        let states = cap.saturating_mul(v_rows);
        let mut limits = try_with_capacity(vertical.len(), "the vertical run limits")?;
        limits.extend(vertical.iter().map(|&l| l as f64));
        let mut classes = try_with_capacity(vertical.len(), "the vertical run limits")?;
        classes.extend(vertical.iter().map(|&l| l.min(255) as u8));
        Ok(MaxRunRows {
            horizontal,
            vertical: limits,
            vertical_class: classes,
            cap,
            last_lo: 0,
            open_begin: false,
            bits_a,
            bits_b,
            v_rows,
            scale_b: (1u64 << bits_a) as f64,
            scale_flag: (1u64 << (bits_a + bits_b)) as f64,
            prev_all: row(cap + 1, inf)?,
            cur_all: row(cap + 1, inf)?,
            prev_non_v: row(cap, inf)?,
            cur_non_v: row(cap, inf)?,
            prev_v: row(states, inf)?,
            cur_v: row(states, inf)?,
            delta: row(PAD + cap, 0.0)?,
            non_h: row(PAD + cap, inf)?,
            arg_b: row(cap, 0.0)?,
            non_v: row(cap, inf)?,
            arg_a: row(cap, 0.0)?,
            h_base: [row(PAD + cap, inf)?, row(PAD + cap, inf)?],
            skewed: if Self::strips_possible(v_rows, bits_a, bits_b) {
                Some(RunStrip::new(
                    Self::strip_capacity(window),
                    Backend::selected(),
                )?)
            } else {
                None
            },
            _code: PhantomData,
        })
    }

    /// Whether skewed strips can run: they need vertical states (`v_rows ≥ MAX_STATES`) and codes of at most
    /// 31 bits.
    fn strips_possible(v_rows: usize, bits_a: u32, bits_b: u32) -> bool {
        v_rows >= MAX_STATES && bits_a + bits_b < 31
    }

    /// The same rows with skewed strips on `backend` (one of [`Backend::available`]) where they can run, or
    /// with the row passes only (`None`): the tests compare them.
    #[cfg(test)]
    pub(crate) fn with_strips(mut self, window: &Window, backend: Option<Backend>) -> Self {
        let possible = Self::strips_possible(self.v_rows, self.bits_a, self.bits_b);
        self.skewed = backend
            .filter(|_| possible)
            .map(|b| RunStrip::new(Self::strip_capacity(window), b).unwrap());
        self
    }

    /// Most steps of a skewed strip in `window`: its columns (at most `min(m, 8·c)`, `c` =
    /// [`MaxRunRows::capacity`]) plus `ROWS − 1` (one more is allowed).
    fn strip_capacity(window: &Window) -> usize {
        let widest = Self::capacity(window).saturating_mul(ROWS);
        widest.min(window.n_cols()).saturating_add(ROWS)
    }

    /// Bytes [`MaxRunRows::new`] allocates for a window, the largest (clamped) vertical limit `v_max` and
    /// frames of `d` features, saturated at `usize::MAX`.
    pub(crate) fn row_bytes(window: &Window, v_max: usize, d: usize) -> usize {
        let cap = Self::capacity(window);
        let v_rows = v_max.div_ceil(BLOCK).saturating_mul(BLOCK);
        let per_entry = v_rows.saturating_mul(2).saturating_add(12);
        let strips = if v_rows >= MAX_STATES {
            // (An upper bound: strips may still be off for codes of more than 31 bits.)
            RunStrip::bytes(Self::strip_capacity(window), d)
        } else {
            0
        };
        // The rows and scratch, the limits as f64, and the limits as bytes.
        cap.saturating_mul(per_entry)
            .saturating_add(8 * PAD + 16)
            .saturating_add(window.n_cols())
            .saturating_mul(8)
            .saturating_add(window.n_cols())
            .saturating_add(strips)
    }

    /// f64 values of the checkpointed state after a row of `w` cells with `v_rows` vertical state rows
    /// ([`Recurrence::state_len`]): `w + 1` overall minima, `w` non-V minima and `v_rows · w` vertical states.
    pub(crate) fn state_values(w: usize, v_rows: usize) -> usize {
        v_rows.saturating_add(2).saturating_mul(w).saturating_add(1)
    }

    /// Vertical state rows kept for the largest (clamped) vertical limit `v_max`.
    pub(crate) fn vertical_rows(v_max: usize) -> usize {
        v_max.div_ceil(BLOCK).saturating_mul(BLOCK)
    }

    /// Entries of a rolling row: row `i` reads row `i − 1` over columns `lo[i−1] ..= hi[i]`.
    fn capacity(window: &Window) -> usize {
        (0..window.n_rows())
            .map(|i| {
                let start = if i == 0 { 0 } else { window.row(i - 1).0 };
                window.row(i).1 + 1 - start
            })
            .max()
            .unwrap_or(1)
    }

    /// Bits of one packed code for the given largest horizontal and vertical limits.
    pub(crate) fn code_bits(h_max: usize, v_max: usize) -> u32 {
        bits_for(h_max) + bits_for(v_max) + 1
    }

    /// Masks the entries of the previous row (starting at `plo`) that lie right of its range but are read by
    /// row `lo..=hi` (stale costs of older rows), for the first `v_states` vertical states; returns the offset
    /// `lo − plo` of this row in the previous row's buffers.
    fn mask_previous(
        &mut self,
        lo: usize,
        hi: usize,
        prev: Option<(usize, usize)>,
        v_states: usize,
    ) -> usize {
        let inf = f64::INFINITY;
        let Some((plo, phi)) = prev else {
            // Row 0 (lo = 0): (0, 0) is entered diagonally from a virtual start of cost 0; nothing is above.
            // With an open begin every cell of row 0 is (the virtual row is 0 left of each of its cells).
            let seeded = if self.open_begin { hi - lo + 1 } else { 1 };
            self.prev_all[..seeded].fill(0.0);
            return 0;
        };
        if hi > phi {
            let (top, end) = (phi - plo, hi - plo);
            self.prev_all[top + 2..=end].fill(inf);
            self.prev_non_v[top + 1..=end].fill(inf);
            for r in 0..v_states.min(self.v_rows) {
                self.prev_v[r * self.cap + top + 1..=r * self.cap + end].fill(inf);
            }
        }
        lo - plo
    }

    /// Vertical states `first .. first + N` of columns `lo .. lo + w` (and, with `FIRST`, the D state): the
    /// running minimum over D and V states goes to `non_h`/`arg_b`. With `MASKED`, states above a column's
    /// limit are +inf; without, every column's limit must be exactly `first + N − 1`.
    #[inline(always)]
    fn vertical_block<const N: usize, const MASKED: bool, const FIRST: bool>(
        &mut self,
        first: usize,
        cols: Cols,
    ) {
        let Cols { lo, off, w } = cols;
        let cap = self.cap;
        let inf = f64::INFINITY;
        let delta = &self.delta[PAD..PAD + w];
        let diag = &self.prev_all[off..off + w];
        let limits = &self.vertical[lo..lo + w];
        // V_1 extends the non-V minimum of the cell above, V_r (r > 1) the cell above's V_{r−1}.
        let sources: [&[f64]; N] = std::array::from_fn(|k| match first + k {
            1 => &self.prev_non_v[off..off + w],
            r => &self.prev_v[(r - 2) * cap + off..(r - 2) * cap + off + w],
        });
        let mut rest = &mut self.cur_v[(first - 1) * cap..(first - 1 + N) * cap];
        let targets: [&mut [f64]; N] = std::array::from_fn(|_| {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(cap);
            rest = tail;
            &mut head[..w]
        });
        let (non_h, arg_b) = (&mut self.non_h[PAD..PAD + w], &mut self.arg_b[..w]);
        for t in 0..w {
            let d = delta[t];
            let (mut best, mut b) = if FIRST {
                (d + diag[t], 0.0)
            } else {
                (non_h[t], arg_b[t])
            };
            for k in 0..N {
                let r = (first + k) as f64;
                let mut v = d + sources[k][t];
                if MASKED && r > limits[t] {
                    v = inf;
                }
                targets[k][t] = v;
                if v < best {
                    best = v;
                    b = r;
                }
            }
            non_h[t] = best;
            arg_b[t] = b;
        }
    }

    /// Horizontal states `first .. first + N` of the row (limit `lh`), each recomputed from the block's base
    /// row (`non_h` for the first block, else the previous block's last state) as
    /// `H_{first−1+k}[t] = δ[t] + (δ[t−1] + (… + (δ[t−k+1] + base[t−k])))` — the same additions, in the same
    /// order, as the recursion `H_r(i, j) = δ + H_{r−1}(i, j−1)`. With `LAST` the row is finished: overall
    /// minimum, non-V minimum and packed codes.
    #[inline(always)]
    fn horizontal_block<const N: usize, const MASKED: bool, const FIRST: bool, const LAST: bool>(
        &mut self,
        first: usize,
        cols: Cols,
        lh: usize,
        base: usize,
        codes: &mut [C],
    ) {
        let Cols { off, w, .. } = cols;
        let inf = f64::INFINITY;
        let (scale_b, scale_flag) = (self.scale_b, self.scale_flag);
        let delta = &self.delta[..PAD + w];
        let diag = &self.prev_all[off..off + w];
        let non_h = &self.non_h[..PAD + w];
        let arg_b = &self.arg_b[..w];
        let [h0, h1] = &mut self.h_base;
        let (base_row, next_row) = if base == 0 { (&*h0, h1) } else { (&*h1, h0) };
        let base_row = if FIRST { non_h } else { &base_row[..PAD + w] };
        let next_row = &mut next_row[PAD..PAD + w];
        let (non_v, arg_a) = (&mut self.non_v[..w], &mut self.arg_a[..w]);
        let all = &mut self.cur_all[1..1 + w];
        let non_v_out = &mut self.cur_non_v[..w];
        let codes = &mut codes[..w];
        for t in 0..w {
            let (mut best, mut a) = if FIRST {
                (delta[PAD + t] + diag[t], 0.0)
            } else {
                (non_v[t], arg_a[t])
            };
            let mut last = inf;
            for k in 0..N {
                let mut h = base_row[PAD + t - k - 1];
                for q in (0..=k).rev() {
                    h += delta[PAD + t - q];
                }
                let r = first + k;
                if MASKED && r > lh {
                    h = inf;
                }
                if h < best {
                    best = h;
                    a = r as f64;
                }
                last = h;
            }
            if LAST {
                let nh = non_h[PAD + t];
                let overall_is_non_h = nh < best;
                all[t] = if overall_is_non_h { nh } else { best };
                non_v_out[t] = best;
                let flag = if overall_is_non_h { scale_flag } else { 0.0 };
                codes[t] = C::pack(a + arg_b[t] * scale_b + flag);
            } else {
                non_v[t] = best;
                arg_a[t] = a;
                next_row[t] = last;
            }
        }
    }

    /// Every vertical state of the row: one exact block of `L` states, or masked blocks of [`BLOCK`].
    #[inline(always)]
    fn vertical_states<const L: usize>(&mut self, cols: Cols, v_states: usize) {
        if L > 0 {
            return self.vertical_block::<L, false, true>(1, cols);
        }
        if v_states == 0 {
            return self.vertical_block::<0, false, true>(1, cols);
        }
        self.vertical_block::<BLOCK, true, true>(1, cols);
        for first in (1 + BLOCK..=v_states).step_by(BLOCK) {
            self.vertical_block::<BLOCK, true, false>(first, cols);
        }
    }

    /// Every horizontal state of the row and its codes: one exact block of `L` states, or masked blocks.
    #[inline(always)]
    fn horizontal_states<const L: usize>(&mut self, cols: Cols, lh: usize, codes: &mut [C]) {
        if L > 0 {
            return self.horizontal_block::<L, false, true, true>(1, cols, L, 0, codes);
        }
        // States above w − 1 cannot be reached inside the row.
        let states = lh.min(cols.w - 1);
        if states == 0 {
            return self.horizontal_block::<0, false, true, true>(1, cols, 0, 0, codes);
        }
        if states <= BLOCK {
            return self.horizontal_block::<BLOCK, true, true, true>(1, cols, lh, 0, codes);
        }
        self.horizontal_block::<BLOCK, true, true, false>(1, cols, lh, 0, codes);
        let mut first = 1 + BLOCK;
        while first + BLOCK <= states {
            let base = first / BLOCK % 2;
            self.horizontal_block::<BLOCK, true, false, false>(first, cols, lh, base, codes);
            first += BLOCK;
        }
        let base = first / BLOCK % 2;
        self.horizontal_block::<BLOCK, true, false, true>(first, cols, lh, base, codes);
    }

    /// The whole row with `L` horizontal and vertical states (`L = 0`: any limits, in blocks).
    #[inline(always)]
    fn states<const L: usize>(&mut self, cols: Cols, lh: usize, v_states: usize, codes: &mut [C]) {
        self.vertical_states::<L>(cols, v_states);
        self.horizontal_states::<L>(cols, lh, codes);
    }
}

impl<C: PackedCode> MaxRunRows<C> {
    /// The states of each kind a skewed strip of `spans` needs (2 or [`MAX_STATES`]) and whether some limit
    /// of its rows or columns is below that (see [`Sweep::limited`]), or `None` if a limit is larger, the
    /// strip is wider than its buffers, or its rows overlap so little that fewer than 3 in 8 of the lanes'
    /// steps would be cells of their rows (a steep window, where the row passes are faster).
    pub(super) fn strip_states(&self, spans: &[RowSpan]) -> Option<(usize, bool)> {
        let strip = self.skewed.as_ref()?;
        let (base, top) = (spans[0].lo, spans[spans.len() - 1].hi);
        let steps = top - base + ROWS;
        let cells: usize = spans.iter().map(|s| s.hi + 1 - s.lo).sum();
        if steps > strip.capacity() || 3 * steps > cells {
            return None;
        }
        let rows = spans.iter().map(|s| self.horizontal[s.i].min(255) as u8);
        let columns = self.vertical_class[base..=top].iter().copied();
        let (h_min, h_max) = rows.fold((u8::MAX, 0), |(a, b), l| (a.min(l), b.max(l)));
        let (v_min, v_max) = columns.fold((u8::MAX, 0), |(a, b), l| (a.min(l), b.max(l)));
        let n_states = match h_max.max(v_max) {
            0..=2 => 2,
            3..=4 => MAX_STATES,
            _ => return None,
        };
        Some((n_states, usize::from(h_min.min(v_min)) < n_states))
    }

    /// Rows `spans` as one skewed strip with `n_states` states of each kind (module `skewed`): the row above
    /// and the column limits go into the strip's buffers, its codes and last row come back into `codes` and
    /// the rolling rows, as the row passes would have left them.
    fn skewed_strip(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        codes: &mut [C],
        (n_states, limited): (usize, bool),
    ) {
        let Some(mut strip) = self.skewed.take() else {
            unreachable!("a skewed strip without its buffers")
        };
        let (base, top) = (spans[0].lo, spans[spans.len() - 1].hi);
        let steps = top - base + ROWS;
        self.fill_above(&mut strip, spans[0], steps, n_states);
        // Position p: column base + steps − 1 − p, so columns top down to base sit at positions
        // steps − 1 − top + base ..= steps − 1 (the positions around them are no column of the strip: 0).
        let first = steps - 1 - (top - base);
        let limits = &mut strip.vertical[..steps + ROWS - 1];
        limits[..first].fill(0.0);
        for (limit, &column) in limits[first..steps]
            .iter_mut()
            .zip(self.vertical[base..=top].iter().rev())
        {
            *limit = column;
        }
        limits[steps..].fill(0.0);
        let phantom = ROWS - spans.len();
        let sweep = Sweep {
            spans,
            pair,
            horizontal: std::array::from_fn(|g| {
                self.horizontal[spans[g.saturating_sub(phantom)].i] as f64
            }),
            steps,
            limited,
            scale_b: self.scale_b,
            scale_flag: self.scale_flag,
        };
        strip.run(&sweep, n_states);
        skew::transpose(spans, &strip.codes, codes, |step, g| C::from_u32(step[g]));
        // The last row (lane ROWS − 1) into the rolling rows, window-relative.
        let last = spans[spans.len() - 1];
        let (w, start) = (last.hi - last.lo + 1, last.lo - base + ROWS - 1);
        let at = start..start + w;
        self.cur_all[1..=w].copy_from_slice(&strip.below.state(ALL)[at.clone()]);
        self.cur_non_v[..w].copy_from_slice(&strip.below.state(NON_V)[at.clone()]);
        for r in 1..=n_states {
            let row = &mut self.cur_v[(r - 1) * self.cap..(r - 1) * self.cap + w];
            row.copy_from_slice(&strip.below.state(skewed::vertical(r))[at.clone()]);
        }
        self.skewed = Some(strip);
        self.last_lo = last.lo;
        std::mem::swap(&mut self.prev_all, &mut self.cur_all);
        std::mem::swap(&mut self.prev_non_v, &mut self.cur_non_v);
        std::mem::swap(&mut self.prev_v, &mut self.cur_v);
    }

    /// The row above a skewed strip whose first row is `first`, positions `0..=steps` (column `base − 1 + p`,
    /// `base = first.lo`): the overall minima, non-V minima and `V_1..V_{n_states − 1}` of the last computed
    /// row inside its range, +inf outside; before row 0 the virtual start (0 left of column 0, or left of
    /// every column of row 0 with an open begin).
    fn fill_above(&self, strip: &mut RunStrip, first: RowSpan, steps: usize, n_states: usize) {
        let inf = f64::INFINITY;
        let above = &mut strip.above;
        let Some((plo, phi)) = first.prev else {
            let seeded = if self.open_begin { first.hi + 1 } else { 1 };
            let all = &mut above.state_mut(ALL)[..=steps];
            all.fill(inf);
            all[..seeded.min(steps + 1)].fill(0.0);
            above.state_mut(NON_V)[..=steps].fill(inf);
            for r in 1..n_states {
                above.state_mut(skewed::vertical(r))[..=steps].fill(inf);
            }
            return;
        };
        // Position p is column base − 1 + p; the previous row's buffers hold column c at c − plo (+ 1 for the
        // overall minima, whose index 0 is column plo − 1, +inf).
        let off = first.lo - plo;
        let valid = (phi + 2 - first.lo).min(steps + 1);
        let all = above.state_mut(ALL);
        all[..valid].copy_from_slice(&self.prev_all[off..off + valid]);
        all[valid..=steps].fill(inf);
        // Column plo − 1 (position 0 when the strip starts at plo) lies outside the previous row.
        let skip = usize::from(off == 0);
        let mut copy = |k: usize, source: &[f64]| {
            let row = above.state_mut(k);
            row[..skip].fill(inf);
            row[skip..valid].copy_from_slice(&source[off + skip - 1..off + valid - 1]);
            row[valid..=steps].fill(inf);
        };
        copy(NON_V, &self.prev_non_v);
        for r in 1..n_states {
            copy(
                skewed::vertical(r),
                &self.prev_v[(r - 1) * self.cap..r * self.cap],
            );
        }
    }
}

/// The columns of the row being computed: `lo .. lo + w`, at offset `off` in the previous row's buffers.
#[derive(Clone, Copy)]
struct Cols {
    lo: usize,
    off: usize,
    w: usize,
}

impl<C: PackedCode> Recurrence for MaxRunRows<C> {
    type Code = C;
    type Selector = Selector;
    const STRIP: usize = ROWS;

    #[inline(always)]
    fn strip(&mut self, spans: &[RowSpan], pair: &SeriesPair, delta: &mut [f64], codes: &mut [C]) {
        match self.strip_states(spans) {
            Some(shape) => self.skewed_strip(spans, pair, codes, shape),
            None => rows_one_at_a_time(self, spans, pair, delta, codes),
        }
    }

    #[inline(always)]
    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [C]) {
        let RowSpan { i, lo, hi, prev } = span;
        let w = hi - lo + 1;
        let lh = self.horizontal[i];
        // The row's vertical limits: the largest decides how many states to compute; if all equal the
        // horizontal limit and are small, an exact unmasked kernel runs.
        // (Selects rather than f64::min/max, so the fold vectorises.)
        let (v_min, v_max) = self.vertical[lo..=hi]
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &l| {
                (if l < a { l } else { a }, if l > b { l } else { b })
            });
        let v_states = v_max as usize;
        let off = self.mask_previous(lo, hi, prev, v_states);
        self.delta[PAD..PAD + w].copy_from_slice(delta);
        let cols = Cols { lo, off, w };
        let uniform = v_min == v_max && v_states == lh;
        match lh {
            1 if uniform => self.states::<1>(cols, lh, v_states, codes),
            2 if uniform => self.states::<2>(cols, lh, v_states, codes),
            3 if uniform => self.states::<3>(cols, lh, v_states, codes),
            _ => self.states::<0>(cols, lh, v_states, codes),
        }
        self.last_lo = lo;
        if prev.is_none() {
            let seeded = if self.open_begin { w } else { 1 };
            self.prev_all[..seeded].fill(f64::INFINITY);
        }
        std::mem::swap(&mut self.prev_all, &mut self.cur_all);
        std::mem::swap(&mut self.prev_non_v, &mut self.cur_non_v);
        std::mem::swap(&mut self.prev_v, &mut self.cur_v);
    }

    fn set_open_begin(&mut self, open: bool) {
        self.open_begin = open;
    }

    fn final_cost(&self, j: usize) -> f64 {
        self.prev_all[j - self.last_lo + 1]
    }

    fn row_min(&self, span: RowSpan) -> f64 {
        self.prev_all[1..=span.hi - span.lo + 1]
            .iter()
            .fold(f64::INFINITY, |a, &b| if b < a { b } else { a })
    }

    fn state_len(&self, w: usize) -> usize {
        Self::state_values(w, self.v_rows)
    }

    /// The overall minima (and the +inf of column `lo − 1`), the non-V minima and every vertical state of the
    /// row, window-relative.
    fn save_state(&self, lo: usize, hi: usize, out: &mut [f64]) {
        let w = hi - lo + 1;
        debug_assert_eq!(lo, self.last_lo);
        let (all, rest) = out.split_at_mut(w + 1);
        all.copy_from_slice(&self.prev_all[..=w]);
        let (non_v, v) = rest.split_at_mut(w);
        non_v.copy_from_slice(&self.prev_non_v[..w]);
        for (r, chunk) in v.chunks_exact_mut(w).enumerate() {
            chunk.copy_from_slice(&self.prev_v[r * self.cap..r * self.cap + w]);
        }
    }

    fn restore_state(&mut self, saved: Option<(usize, usize, &[f64])>) {
        let inf = f64::INFINITY;
        let Some((lo, hi, values)) = saved else {
            // Before row 0 every state above it is +inf (fresh rows).
            self.prev_all.fill(inf);
            self.prev_non_v.fill(inf);
            self.prev_v.fill(inf);
            self.last_lo = 0;
            return;
        };
        // Entries right of the row are masked by the next row (`mask_previous`), as after any row.
        let w = hi - lo + 1;
        let (all, rest) = values.split_at(w + 1);
        self.prev_all[..=w].copy_from_slice(all);
        let (non_v, v) = rest.split_at(w);
        self.prev_non_v[..w].copy_from_slice(non_v);
        for (r, chunk) in v.chunks_exact(w).enumerate() {
            self.prev_v[r * self.cap..r * self.cap + w].copy_from_slice(chunk);
        }
        self.last_lo = lo;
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

#[cfg(test)]
mod tests;
