//! Recurrence of the rules with one state per cell: symmetric and slope-weighted (local or accumulated).
//!
//! Every such rule has the form `γ(i,j) = min(E(γ↘, γ↓, δ), W(γ→, δ))`: an *entry* term from the previous row
//! (diagonal and vertical predecessors) and a *left* term along the row. Rows are computed
//! [`STRIP_ROWS`] at a time in a skewed strip ([`SkewedStrip`]): row `g` of the strip lags `g` columns behind
//! its first row, so one step computes one cell of every row with vector operations, local distances
//! included (one square root instruction per [`LANES`] cells), and the rows' serial dependency chains
//! (one lane shift, one add and two minima per step) overlap. Memory: two rolling cost rows of `m + 16` f64,
//! one strip of codes (one `u64` per step, `8·(m + 8)` bytes, transposed into rows when the strip is done)
//! and one byte of direction per window cell.

use super::distance::{with_local_cost, SeriesPair};
use super::kernel::{Link, Recurrence, RowSpan, Step};
#[cfg(target_arch = "x86_64")]
use super::lanes::{Avx2, Avx512};
use super::lanes::{Backend, Portable, Simd};
use super::skew;
use crate::control::try_vec;
use crate::Result;

/// Direction code bits stored per cell (0 = diagonal); the horizontal bit overrides the vertical one.
const VERTICAL: u8 = 1;
const HORIZONTAL: u8 = 2;

/// Rows computed together by one skewed strip of [`SlopeRows`]: two vectors of four lanes (portable, AVX2)
/// or one of eight (AVX-512).
const STRIP_ROWS: usize = skew::ROWS;
/// Offset of column 0 in the rolling cost rows: a strip reads and writes up to `STRIP_ROWS` columns past
/// either end of its range (column −1 is the virtual start cell).
const OFF: usize = STRIP_ROWS;

/// The cost terms of a one-state rule, lane-wise.
pub(crate) trait Weighting: Copy + Send + Sync {
    /// The entry term from the diagonal and vertical predecessors, and whether the diagonal won (ties go
    /// to the diagonal).
    fn entry<S: Simd>(self, diag: S::V, up: S::V, delta: S::V) -> (S::V, S::M);
    /// The term of a horizontal step from the left neighbour.
    fn left<S: Simd>(self, left: S::V, delta: S::V) -> S::V;
    /// The cell's cost, `min(left term, entry term)` (the left term only where it is strictly smaller), given
    /// the neighbours and both terms; a rule may compute the same value along a shorter dependency chain.
    #[inline(always)]
    fn value<S: Simd>(
        self,
        _diag: S::V,
        _up: S::V,
        _left: S::V,
        _delta: S::V,
        entry: S::V,
        left_term: S::V,
    ) -> S::V {
        S::min(left_term, entry)
    }
}

/// Classic DTW: `δ + min(γ↘, γ↓, γ→)`.
#[derive(Clone, Copy)]
pub(crate) struct Symmetric;

impl Weighting for Symmetric {
    #[inline(always)]
    fn entry<S: Simd>(self, diag: S::V, up: S::V, delta: S::V) -> (S::V, S::M) {
        let diag_wins = S::le(diag, up);
        (S::add(delta, S::select(diag_wins, diag, up)), diag_wins)
    }
    #[inline(always)]
    fn left<S: Simd>(self, left: S::V, delta: S::V) -> S::V {
        S::add(left, delta)
    }
    /// `δ + min(γ→, γ↘, γ↓)`: rounding is monotone, so `min(γ→ + δ, δ + min(γ↘, γ↓))` equals it bit for bit,
    /// and the minimum over the neighbours known a step earlier (γ→, γ↘) leaves one minimum and one addition
    /// on the chain from the upper neighbour.
    #[inline(always)]
    fn value<S: Simd>(
        self,
        diag: S::V,
        up: S::V,
        left: S::V,
        delta: S::V,
        _: S::V,
        _: S::V,
    ) -> S::V {
        S::add(S::min(S::min(left, diag), up), delta)
    }
}

/// `min(γ↘ + δ, γ↓ + kδ, γ→ + kδ)`.
#[derive(Clone, Copy)]
pub(crate) struct LocalSlope {
    pub k: f64,
}

impl Weighting for LocalSlope {
    #[inline(always)]
    fn entry<S: Simd>(self, diag: S::V, up: S::V, delta: S::V) -> (S::V, S::M) {
        let d = S::add(diag, delta);
        let v = S::add(up, S::mul(S::splat(self.k), delta));
        let diag_wins = S::le(d, v);
        (S::select(diag_wins, d, v), diag_wins)
    }
    #[inline(always)]
    fn left<S: Simd>(self, left: S::V, delta: S::V) -> S::V {
        S::add(left, S::mul(S::splat(self.k), delta))
    }
}

/// The paper's `δ + min(γ↘, kγ↓, kγ→)`.
#[derive(Clone, Copy)]
pub(crate) struct AccumulatedSlope {
    pub k: f64,
}

impl Weighting for AccumulatedSlope {
    #[inline(always)]
    fn entry<S: Simd>(self, diag: S::V, up: S::V, delta: S::V) -> (S::V, S::M) {
        let v = S::mul(S::splat(self.k), up);
        let diag_wins = S::le(diag, v);
        (S::add(delta, S::select(diag_wins, diag, v)), diag_wins)
    }
    #[inline(always)]
    fn left<S: Simd>(self, left: S::V, delta: S::V) -> S::V {
        S::add(S::mul(S::splat(self.k), left), delta)
    }
}

/// Where a skewed strip's local distances come from: `at(j)` gives one step's, lane 0 at column `j` and
/// lane `g` at column `j − g`, for the steps that `check` has allowed.
trait StepDistances<S: Simd, const NV: usize> {
    /// Panics unless `at(j)` may be called for every step `j ≤ last`.
    fn check(&self, last: usize);
    /// Step `j`'s distances.
    ///
    /// # Safety
    /// `check(last)` has returned for some `last ≥ j`.
    unsafe fn at(&self, j: usize) -> [S::V; NV];
}

/// Computed from the series, `D` features (0: read at run time), squared distances if `SQ`; `xl[k][g]`
/// holds feature `k` of lane `g`'s row.
struct FromPair<'a, const D: usize, const SQ: bool> {
    pair: &'a SeriesPair,
    xl: &'a [[f64; STRIP_ROWS]],
}

impl<S: Simd, const NV: usize, const D: usize, const SQ: bool> StepDistances<S, NV>
    for FromPair<'_, D, SQ>
{
    #[inline(always)]
    fn check(&self, last: usize) {
        self.pair.check_skewed::<D>(self.xl, last);
    }
    #[inline(always)]
    unsafe fn at(&self, j: usize) -> [S::V; NV] {
        // SAFETY: `check_skewed` passed for `last ≥ j` (this method's contract).
        unsafe { self.pair.skewed::<S, NV, D, SQ>(self.xl, j) }
    }
}

/// One given row in the last lane (the other lanes are phantoms): `delta[j − lo]`.
struct GivenRow<'a> {
    delta: &'a [f64],
    lo: usize,
}

impl<S: Simd, const NV: usize> StepDistances<S, NV> for GivenRow<'_> {
    /// Every step may be asked: a column outside the row reads 0.
    #[inline(always)]
    fn check(&self, _last: usize) {}
    #[inline(always)]
    unsafe fn at(&self, j: usize) -> [S::V; NV] {
        let last = STRIP_ROWS - 1;
        let value = j
            .checked_sub(last + self.lo)
            .and_then(|t| self.delta.get(t));
        let mut lanes = [0.0; STRIP_ROWS];
        lanes[last] = value.copied().unwrap_or(0.0);
        std::array::from_fn(|v| S::load(&lanes[S::LANES * v..]))
    }
}

/// One skewed strip of `LANES · NV` (= [`STRIP_ROWS`]) rows being swept.
///
/// Lane `g` (vector `g / LANES`, lane `g % LANES`) holds row `g` of the strip, lagging `g` columns behind
/// lane 0: at step `t` lane 0 computes column `base + t` and lane `g` column `base + t − g`. A cell's upper
/// neighbour is then the previous step's value of the lane before (one lane shift), its diagonal neighbour
/// is the upper neighbour of the step before, and its left neighbour the lane's own previous value, so every
/// step computes `LANES · NV` cells with vector operations and the rows' dependency chains overlap. The
/// strip's first `phantom` lanes carry no row (a strip at the bottom with fewer rows): they pass the
/// previous row through unchanged, so the real rows always end in the last lane.
struct SkewedStrip<W: Weighting, S: Simd, const NV: usize> {
    weighting: W,
    /// Column of lane 0 at step 0.
    base: usize,
    /// Per lane: first and last column of the lane's row (as f64, for masking).
    lo: [S::V; NV],
    hi: [S::V; NV],
    /// Per lane: its offset `g`, as f64.
    lag: [S::V; NV],
    /// Per lane: whether it carries no row.
    phantom: [S::M; NV],
    /// Per vector: the values of the last step (left neighbours) and the upper neighbours of the last step
    /// (diagonal neighbours).
    value: [S::V; NV],
    upper: [S::V; NV],
}

impl<W: Weighting, S: Simd, const NV: usize> SkewedStrip<W, S, NV> {
    /// Runs steps `from..to`, reading the row above from `prev` and writing the strip's last row to `cur`
    /// (rolling rows, column `j` at index `j + OFF`) and step `t`'s codes to `codes[t]` (lane `g`'s code in
    /// byte `g`), taking the step's local distances from `delta`; with `MASK`, cells outside their row's
    /// range become +inf and phantom lanes pass the row above through (only needed near the strip's ends
    /// and in strips with phantom lanes). The slices are cut to the steps once, so the loop has no bounds
    /// checks of its own.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // `v` indexes several parallel per-vector arrays
    fn steps<const MASK: bool>(
        &mut self,
        (from, to): (usize, usize),
        prev: &[f64],
        cur: &mut [f64],
        codes: &mut [u64],
        delta: &impl StepDistances<S, NV>,
    ) {
        if from >= to {
            return;
        }
        let weighting = self.weighting;
        let (j0, j1) = (self.base + from, self.base + to);
        let above = &prev[j0 + OFF..j1 + OFF];
        let out = &mut cur[j0 + OFF + 1 - STRIP_ROWS..j1 + OFF + 1 - STRIP_ROWS];
        let codes = &mut codes[from..to];
        // The loop-carried vectors live in locals, not in `self`, so they stay in registers (a store and
        // reload through memory would sit on the step's dependency chain).
        let (mut values, mut uppers) = (self.value, self.upper);
        delta.check(j1 - 1);
        for (((j, &above), out), slot) in (j0..j1).zip(above).zip(out).zip(codes) {
            // SAFETY: j < j1, checked just above.
            let d = unsafe { delta.at(j) };
            let mut upper = [S::splat(0.0); NV];
            upper[0] = S::shift_in(values[0], above);
            for v in 1..NV {
                upper[v] = S::shift_in(values[v], S::last(values[v - 1]));
            }
            let column = S::splat(j as f64);
            let mut word = 0u64;
            for v in 0..NV {
                let (entry, diag_wins) = weighting.entry::<S>(uppers[v], upper[v], d[v]);
                let left = weighting.left::<S>(values[v], d[v]);
                let horizontal = S::lt(left, entry);
                let mut value =
                    weighting.value::<S>(uppers[v], upper[v], values[v], d[v], entry, left);
                if MASK {
                    let col = S::sub(column, self.lag[v]);
                    let outside = S::or(S::lt(col, self.lo[v]), S::lt(self.hi[v], col));
                    value = S::select(outside, S::splat(f64::INFINITY), value);
                    value = S::select(self.phantom[v], upper[v], value);
                }
                word |= S::codes(diag_wins, horizontal) << (8 * S::LANES * v);
                values[v] = value;
            }
            *slot = word;
            uppers = upper;
            *out = S::last(values[NV - 1]);
        }
        (self.value, self.upper) = (values, uppers);
    }
}

/// Rolling rows of a one-state rule. Buffers are indexed by column + [`OFF`]; index `OFF − 1` is the virtual
/// column −1.
pub(crate) struct SlopeRows<W: Weighting> {
    weighting: W,
    /// The vector backend (one the CPU has, see [`Backend`]).
    backend: Backend,
    prev: Vec<f64>,
    cur: Vec<f64>,
    /// Codes of one strip, one word per step (see [`SkewedStrip`]).
    scratch: Vec<u64>,
    /// Features of the strip's rows, lane-wise (`xl[k][g]`).
    xl: Vec<[f64; STRIP_ROWS]>,
    /// Whether row 0 starts afresh at every column (open begin).
    open_begin: bool,
}

impl<W: Weighting> SlopeRows<W> {
    /// Masks the stale columns of the previous row (or seeds the virtual start for row 0) before rows that
    /// read columns `lo − 1 ..= hi` of it.
    #[inline(always)]
    fn prepare_prev(&mut self, lo: usize, hi: usize, prev: Option<(usize, usize)>) {
        match prev {
            // Row 0: the path starts at (0, 0) as if entered diagonally from a virtual cell of cost 0; with
            // an open begin every cell of row 0 is (the virtual row above is 0 left of each of its cells).
            None if self.open_begin => self.prev[OFF - 1..OFF + hi].fill(0.0),
            None => self.prev[OFF - 1] = 0.0,
            // Columns of the previous row outside its range hold stale costs from older rows: mask them.
            Some((plo, phi)) => {
                if hi > phi {
                    self.prev[phi + 1 + OFF..=hi + OFF].fill(f64::INFINITY);
                }
                if lo == plo && lo > 0 {
                    self.prev[lo - 1 + OFF] = f64::INFINITY;
                }
            }
        }
    }

    /// Computes the rows `spans` (at most [`STRIP_ROWS`]) as one [`SkewedStrip`], their local distances
    /// from `delta(j)` (see [`SkewedStrip::steps`]).
    ///
    /// With a `link` (a wavefront, see [`Link`]) the row above is not the one this recurrence computed last
    /// but the previous strip's, taken from the link block by block as its columns become final (only
    /// its range `lo − 1 ..= hi` is needed, the rest is masked as in the serial case), and the strip's last
    /// row is published block by block; the arithmetic is the same, so are the results.
    #[inline(always)]
    fn skewed<S: Simd, const NV: usize>(
        &mut self,
        spans: &[RowSpan],
        codes: &mut [u8],
        delta: &impl StepDistances<S, NV>,
        link: Option<&Link>,
    ) -> Result<()> {
        let inf = f64::INFINITY;
        let rows = spans.len();
        let phantom = STRIP_ROWS - rows;
        let (base, top) = (spans[0].lo, spans[rows - 1].hi);
        let stride = top - base + 1;
        let steps = stride + STRIP_ROWS - 1;
        // The wavefront's reads of the row above: positions `fetched..` are still to come, up to `end`.
        let above = link.zip(spans[0].prev);
        let mut fetched = base + OFF - 1;
        let mut fetch = |prev: &mut [f64], t1: usize| -> Result<()> {
            if let Some((link, (_, phi))) = above {
                let to = (base + t1 + OFF).min(phi + 1 + OFF);
                if to > fetched {
                    link.fetch(fetched, to, prev)?;
                    fetched = to;
                }
            }
            Ok(())
        };
        let block = link.map_or(steps, Link::block);
        fetch(&mut self.prev, block.min(steps))?;
        self.prepare_prev(base, top, spans[0].prev);
        let span_of = |g: usize| skew::lane_span(spans, g);
        let lane = |f: &dyn Fn(usize) -> f64| -> [S::V; NV] {
            let values: [f64; STRIP_ROWS] = std::array::from_fn(f);
            std::array::from_fn(|v| S::load(&values[S::LANES * v..]))
        };
        let (inner_lo, inner_hi) = skew::unmasked_steps(spans, steps);
        let first = self.prev[base + OFF - 1];
        // A phantom lane 0 passes column base − 1 of the row above at step −1.
        let first_value = if phantom > 0 { first } else { inf };
        let mut strip = SkewedStrip::<W, S, NV> {
            weighting: self.weighting,
            base,
            lo: lane(&|g| span_of(g).lo as f64),
            hi: lane(&|g| span_of(g).hi as f64),
            lag: lane(&|g| g as f64),
            phantom: std::array::from_fn(|v| S::mask(((1u32 << phantom) - 1) >> (S::LANES * v))),
            value: lane(&|g| if g == 0 { first_value } else { inf }),
            upper: lane(&|g| if g == 0 { first } else { inf }),
        };
        let scratch = &mut self.scratch[..steps];
        let mut published = base + OFF - 1;
        let mut t0 = 0;
        while t0 < steps {
            let t1 = (t0 + block).min(steps);
            fetch(&mut self.prev, t1)?;
            let (prev, cur) = (&self.prev[..], &mut self.cur[..]);
            strip.steps::<true>((t0, t1.min(inner_lo)), prev, cur, scratch, delta);
            strip.steps::<false>(
                (t0.max(inner_lo), t1.min(inner_hi)),
                prev,
                cur,
                scratch,
                delta,
            );
            strip.steps::<true>((t0.max(inner_hi), t1), prev, cur, scratch, delta);
            if let Some(link) = link {
                // Column base + t − 7 of the last row is written at step t.
                let done = base + t1 + OFF + 1 - STRIP_ROWS;
                if done > published {
                    link.publish(published, done, cur);
                    published = done;
                }
            }
            t0 = t1;
        }
        if let Some(link) = link {
            link.finish()?;
        }
        // Lane g's code of a step is byte g of its word.
        skew::transpose(spans, scratch, codes, |&word, g| (word >> (8 * g)) as u8);
        if spans[0].prev.is_none() {
            // Undo the seeding of `prepare_prev` (columns −1 .. top − 1 with an open begin).
            let seeded = if self.open_begin { top } else { 0 };
            self.prev[OFF - 1..OFF + seeded].fill(inf);
        }
        std::mem::swap(&mut self.prev, &mut self.cur);
        Ok(())
    }

    /// A strip whose local distances come from `pair`, with the metric and (where it is small) the number of
    /// features as constants (see [`with_local_cost`]).
    #[inline(always)]
    fn strip_with<S: Simd, const NV: usize>(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        codes: &mut [u8],
        link: Option<&Link>,
    ) -> Result<()> {
        let mut xl = std::mem::take(&mut self.xl);
        pair.lane_features(spans, &mut xl);
        let done = with_local_cost!(pair, D, SQ => {
            self.skewed::<S, NV>(spans, codes, &FromPair::<D, SQ> { pair, xl: &xl }, link)
        });
        self.xl = xl;
        done
    }

    /// [`Self::strip_with`] compiled with AVX2 enabled, on the AVX2 backend.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn strip_avx2(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        codes: &mut [u8],
        link: Option<&Link>,
    ) -> Result<()> {
        self.strip_with::<Avx2, 2>(spans, pair, codes, link)
    }

    /// [`Self::strip_with`] compiled with AVX-512 F/VL/DQ enabled, on the AVX-512 backend.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, VL and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq")]
    unsafe fn strip_avx512(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        codes: &mut [u8],
        link: Option<&Link>,
    ) -> Result<()> {
        self.strip_with::<Avx512, 1>(spans, pair, codes, link)
    }

    /// A strip on this recurrence's backend.
    #[inline(always)]
    fn strip_on_backend(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        codes: &mut [u8],
        link: Option<&Link>,
    ) -> Result<()> {
        match self.backend {
            // SAFETY: a `Backend` other than `Portable` is only produced once the CPU was found to have
            // its instructions (`Backend::available`), and `self.backend` is one of those.
            #[cfg(target_arch = "x86_64")]
            Backend::Avx512 => unsafe { self.strip_avx512(spans, pair, codes, link) },
            // SAFETY: as above, for AVX2.
            #[cfg(target_arch = "x86_64")]
            Backend::Avx2 => unsafe { self.strip_avx2(spans, pair, codes, link) },
            Backend::Portable => self.strip_with::<Portable, 2>(spans, pair, codes, link),
        }
    }

    /// Rows for problems with `m` columns on the [selected](Backend::selected) backend (allocated fallibly;
    /// at most `8·(3m + 64)` bytes).
    pub(crate) fn new(weighting: W, m: usize) -> Result<Self> {
        Self::on_backend(weighting, m, Backend::selected())
    }

    /// [`SlopeRows::new`] on a given backend, one of [`Backend::available`] (the tests compare them all).
    pub(crate) fn on_backend(weighting: W, m: usize, backend: Backend) -> Result<Self> {
        assert!(
            Backend::available().contains(&backend),
            "{backend:?} is not available on this CPU"
        );
        Ok(SlopeRows {
            weighting,
            backend,
            prev: try_vec(m + 2 * OFF, f64::INFINITY, "a rolling cost row")?,
            cur: try_vec(m + 2 * OFF, f64::INFINITY, "a rolling cost row")?,
            scratch: try_vec(m + STRIP_ROWS, 0, "a strip of traceback codes")?,
            xl: Vec::new(),
            open_begin: false,
        })
    }
}

impl<W: Weighting> Recurrence for SlopeRows<W> {
    type Code = u8;
    type Selector = ();
    const STRIP: usize = STRIP_ROWS;

    #[inline(always)]
    fn strip(&mut self, spans: &[RowSpan], pair: &SeriesPair, _: &mut [f64], codes: &mut [u8]) {
        let serial = self.strip_on_backend(spans, pair, codes, None);
        debug_assert!(serial.is_ok(), "only a link can interrupt a strip");
    }

    /// One row from given local distances (`delta[j − lo]`), in the last lane of a strip of phantoms.
    #[inline(always)]
    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [u8]) {
        let serial =
            self.skewed::<Portable, 2>(&[span], codes, &GivenRow { delta, lo: span.lo }, None);
        debug_assert!(serial.is_ok(), "only a link can interrupt a strip");
    }

    fn link_width(&self) -> usize {
        self.prev.len()
    }

    fn fork(&self) -> Result<Self> {
        let mut fork = Self::on_backend(self.weighting, self.prev.len() - 2 * OFF, self.backend)?;
        // Any worker may take the first strip.
        fork.open_begin = self.open_begin;
        Ok(fork)
    }

    fn strip_linked(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        codes: &mut [u8],
        link: &Link,
    ) -> Result<()> {
        self.strip_on_backend(spans, pair, codes, Some(link))
    }

    fn adopt_last_row(&mut self, link: &Link) {
        let width = self.prev.len();
        link.read_published(&mut self.prev[..width]);
    }

    fn seed_link(&self, link: &Link) -> Result<()> {
        link.publish(0, self.prev.len(), &self.prev);
        link.finish()
    }

    fn set_open_begin(&mut self, open: bool) {
        self.open_begin = open;
    }

    fn final_cost(&self, j: usize) -> f64 {
        self.prev[j + OFF]
    }

    fn row_min(&self, span: RowSpan) -> f64 {
        self.prev[span.lo + OFF..=span.hi + OFF]
            .iter()
            .fold(f64::INFINITY, |a, &b| if b < a { b } else { a })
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

    /// The costs of the row (the next strip reads columns `lo − 1 ..= hi` of it and masks the others).
    fn state_len(&self, w: usize) -> usize {
        w
    }

    fn save_state(&self, lo: usize, hi: usize, out: &mut [f64]) {
        out.copy_from_slice(&self.prev[lo + OFF..=hi + OFF]);
    }

    fn restore_state(&mut self, saved: Option<(usize, usize, &[f64])>) {
        match saved {
            // Before row 0 every cost above it is +inf (a fresh row).
            None => self.prev.fill(f64::INFINITY),
            // Columns outside `lo..=hi` are masked by the next strip, as after any row; column lo − 1 is +inf
            // as the strip that computed the row left it.
            Some((lo, hi, values)) => {
                self.prev[lo + OFF..=hi + OFF].copy_from_slice(values);
                self.prev[lo + OFF - 1] = f64::INFINITY;
            }
        }
    }
}
