//! Exact DTW with its path in low memory: checkpointed recomputation.
//!
//! The full-matrix programme ([`super::kernel::run`]) stores one traceback code per window cell: 10 GB for a
//! 100 000 × 100 000 matrix. When that exceeds the memory budget, [`super::dtw_with`] runs this module
//! instead, with a [`Plan`] of *checkpoint levels* chosen from the budget:
//!
//! 1. **Forward pass, costs only.** The rule's [`Recurrence`] runs over every row exactly as in the
//!    full-matrix programme, its codes written to a scratch strip and discarded. Every `K₁` rows the rolling
//!    state (the row's costs; for `max_run` also its run states) is saved ([`Recurrence::save_state`]). The end
//!    cell's cost is the DP objective.
//! 2. **Segments, last to first.** The traceback walks the segments of `K₁` rows from the bottom up. For each,
//!    the checkpoint before it is restored ([`Recurrence::restore_state`]) and its rows are recomputed by the
//!    same kernel, now keeping their codes, and the path is traced back through them until it leaves the
//!    segment at the top. Only the columns up to the one where the path entered the segment from below are
//!    recomputed: a forward value at `(i, j)` depends on cells `(≤ i, ≤ j)` only, so cutting the rows there
//!    changes nothing.
//! 3. **More levels** when one is not enough: a segment whose codes do not fit is itself recomputed costs-only
//!    with checkpoints every `K₂ < K₁` rows, and so on (at most [`MAX_LEVELS`] levels).
//!
//! Every cell is computed by the same operations in the same order as in the full-matrix programme, so the
//! codes, the path (ties included) and the cost bits are identical, for every step rule. Memory with one
//! level is about `(n / K)·s + K·c` for rows of `s` state bytes and `c` code bytes (8·m and m for the
//! symmetric rule at full width), smallest at `K ≈ √(n·s / c)`: 180 MB at 100 000 × 100 000; with two levels
//! `(n / K₁)·s + (K₁ / K₂)·s + K₂·c`, 56 MB. The work is one full forward pass plus, per level, one pass over
//! the part of the matrix left of the path (about half of it for a near-diagonal path). [`plan`] takes the
//! plan with the fewest levels that fits the budget it is given, each level's stride chosen to minimise the
//! memory (the caller gives it an eighth of the memory limit first, see `super::memory_plan`).
//!
//! # Why not Hirschberg
//! A forward-backward split at the middle row (Hirschberg, as in linmdtw) sums forward and backward costs in a
//! different order than the forward programme, so among paths of equal cost it cannot promise the same
//! choice (nor the same cost bits), and it needs a reversed recurrence per rule, which the accumulated slope
//! weighting and the state-augmented `max_run` programme do not have in a simple form. Checkpointing reuses
//! each rule's forward recurrence unchanged and needs no more cell evaluations (Hirschberg: about twice the
//! matrix, forward and backward halves, plus the recursion; here one pass plus the part left of the path
//! per level).

use std::ops::Range;
use std::sync::{Mutex, PoisonError};

use ndarray::ArrayView2;

use super::distance::{LocalCost, SeriesPair};
use super::kernel::{
    self, end_cell, step_back, AfterStrip, CodeSink, Recurrence, RowSpan, Solution,
};
use crate::control::{sat_mul, try_vec, try_with_capacity, RunControl};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// The deepest plan: checkpoint levels (each adds at most one pass over the matrix).
pub(crate) const MAX_LEVELS: usize = 3;

/// Bytes of bookkeeping per checkpoint (its row range).
const ENTRY_BYTES: usize = 24;

/// How the low-memory programme splits the rows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Plan {
    /// Rows per segment at each checkpoint level, decreasing; each a multiple of the next and of the rule's
    /// strip, so the segments start where the full-matrix programme's strips start.
    pub strides: Vec<usize>,
    /// Bytes of the plan's buffers: checkpoints, one segment's codes, a strip of scratch codes.
    pub bytes: usize,
}

impl Plan {
    /// The plan with the given strides (decreasing, each a multiple of the next and of the strip).
    pub(crate) fn with_strides(footprint: Footprint, strides: &[usize]) -> Plan {
        debug_assert!(strides.windows(2).all(|p| p[0] % p[1] == 0));
        debug_assert!(strides.iter().all(|&k| k > 0 && k % footprint.strip == 0));
        Plan {
            strides: strides.to_vec(),
            bytes: footprint.bytes(strides),
        }
    }
}

/// What a plan's memory depends on: the window's rows and the bytes of one (widest) row.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Footprint {
    /// Rows of the window.
    pub rows: usize,
    /// Bytes of one checkpointed state (a row of the widest width).
    pub state_row: usize,
    /// Bytes of one row of traceback codes (the widest width).
    pub code_row: usize,
    /// Rows per strip of the rule's kernel ([`Recurrence::STRIP`]).
    pub strip: usize,
}

impl Footprint {
    /// Bytes of the plan with the given strides (saturated).
    fn bytes(&self, strides: &[usize]) -> usize {
        let mut checkpoints = self.rows.div_ceil(strides[0]) - 1;
        for pair in strides.windows(2) {
            checkpoints += pair[0] / pair[1] - 1;
        }
        let last = strides[strides.len() - 1];
        sat_mul(checkpoints, self.state_row.saturating_add(ENTRY_BYTES))
            .saturating_add(sat_mul(last, self.code_row.saturating_add(8)))
            .saturating_add(sat_mul(self.strip, self.code_row))
            .saturating_add(8)
    }

    /// Strides of segments tried by [`plan`]: multiples of the strip, in geometric steps, below the rows.
    fn candidates(&self, from: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut k = from.max(1);
        while k < self.rows {
            out.push(k.next_multiple_of(self.strip));
            k = (k + self.strip).max(k + k / 16);
        }
        out.dedup();
        out
    }
}

/// The plan with the fewest levels whose buffers fit in `budget` bytes (the smallest such at that depth);
/// otherwise `Err` with the bytes of the smallest plan of any depth (`None` when the window has too few rows
/// to be split).
pub(crate) fn plan(
    footprint: Footprint,
    budget: usize,
) -> std::result::Result<Plan, Option<usize>> {
    let mut smallest: Option<usize> = None;
    let leaves = footprint.candidates(footprint.strip);
    for levels in 1..=MAX_LEVELS {
        let mut best: Option<Plan> = None;
        for &leaf in &leaves {
            // Inner levels split each segment into `q` pieces (the same at every level).
            let qs: Vec<usize> = if levels == 1 {
                vec![1]
            } else {
                let reach = (footprint.rows / leaf) as f64;
                let top = reach.powf(1.0 / levels as f64).ceil() as usize + 2;
                (2..=top.max(2)).collect()
            };
            for q in qs {
                let mut strides = vec![leaf];
                while strides.len() < levels {
                    strides.push(strides[strides.len() - 1].saturating_mul(q));
                }
                strides.reverse();
                if strides[0] >= footprint.rows {
                    continue;
                }
                let bytes = footprint.bytes(&strides);
                if best.as_ref().is_none_or(|b| bytes < b.bytes) {
                    best = Some(Plan { strides, bytes });
                }
            }
        }
        if let Some(best) = best {
            if best.bytes <= budget {
                return Ok(best);
            }
            smallest = Some(smallest.map_or(best.bytes, |s| s.min(best.bytes)));
        }
    }
    Err(smallest)
}

/// Runs `rec` over `window` under `plan` on the inputs multiplied by `cost.scale`, local costs of
/// `cost.metric`: the same [`Solution`] as
/// [`super::kernel::run`], bit for bit, in the plan's memory. `None` if no path reaches the end cell.
///
/// Inputs must already be validated and the budget checked; buffers are allocated fallibly and the cancel
/// flag is read before every strip of rows of every pass.
pub(crate) fn run<R: Recurrence>(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    cost: LocalCost,
    window: &Window,
    rec: &mut R,
    plan: &Plan,
    control: &RunControl,
) -> Result<Option<Solution>> {
    let pair = SeriesPair::new(x, y, cost)?;
    let (n, m) = (window.n_rows(), window.n_cols());
    let width = (0..n)
        .map(|i| window.row(i).1 + 1 - window.row(i).0)
        .max()
        .unwrap_or(1);
    let slot = rec.state_len(width);
    let mut stores = Vec::with_capacity(plan.strides.len());
    for (level, &k) in plan.strides.iter().enumerate() {
        let parent = if level == 0 {
            n
        } else {
            plan.strides[level - 1]
        };
        let count = parent.div_ceil(k) - 1;
        stores.push(Store {
            stride: k,
            slot,
            values: try_vec(count * slot, 0.0, "the checkpointed cost rows")?,
            rows: try_with_capacity(count, "the checkpoints' row ranges")?,
        });
    }
    let leaf = plan.strides[plan.strides.len() - 1];
    let mut ctx = Context {
        pair: &pair,
        window,
        control,
        codes: try_vec(
            leaf * width,
            R::Code::default(),
            "the traceback codes of one segment",
        )?,
        offsets: try_with_capacity(leaf + 1, "the segment's row offsets")?,
        scratch: try_vec(
            R::STRIP * width,
            R::Code::default(),
            "a strip of traceback codes",
        )?,
        delta: try_vec(m, 0.0, "a row of local distances")?,
        path: try_with_capacity(n + m, "the warping path")?,
        cursor: (n - 1, m - 1),
        selector: None,
    };
    rec.set_open_begin(window.ends().begin);
    rec.restore_state(None);
    let Some(cost) = ctx.segment(rec, &mut stores, 0, n - 1, None)? else {
        return Ok(None);
    };
    if ctx.cursor.0 != 0 || (ctx.cursor.1 != 0 && !window.ends().begin) {
        let (i, j) = ctx.cursor;
        return Err(StylewarpError::Infeasible(format!(
            "internal traceback error at cell ({i}, {j}); please report this with the inputs"
        )));
    }
    ctx.path.reverse();
    let distance = ctx.path.iter().map(|&(i, j)| pair.cell(i, j)).sum();
    Ok(Some(Solution {
        path: ctx.path,
        cost,
        distance,
    }))
}

/// The checkpoints of one level: state `t`, saved after the row `rows[t]`, is in slot `t` of `values`.
struct Store {
    /// Rows per segment of this level.
    stride: usize,
    /// f64 values per saved state.
    slot: usize,
    values: Vec<f64>,
    /// Per saved state: the row's columns and the number of values.
    rows: Vec<(usize, usize, usize)>,
}

impl Store {
    /// Saved state `t`: the row's column range and its values.
    fn get(&self, t: usize) -> (usize, usize, &[f64]) {
        let (lo, hi, len) = self.rows[t];
        (lo, hi, &self.values[t * self.slot..t * self.slot + len])
    }
}

/// The buffers of one low-memory run and the traceback's position.
struct Context<'a, R: Recurrence> {
    pair: &'a SeriesPair,
    window: &'a Window,
    control: &'a RunControl<'a>,
    /// Codes of the segment being traced, row after row (`offsets[i − s]` for row `i` of a segment from `s`).
    codes: Vec<R::Code>,
    offsets: Vec<usize>,
    /// Codes of one strip of a costs-only pass (discarded).
    scratch: Vec<R::Code>,
    delta: Vec<f64>,
    /// The path so far, from the end cell backwards.
    path: Vec<(usize, usize)>,
    /// The last cell of `path` and its selector (`None` before the forward pass has set it).
    cursor: (usize, usize),
    selector: Option<R::Selector>,
}

impl<'a, R: Recurrence> Context<'a, R> {
    /// A pass over rows `rows` cut at column `j_max`.
    fn pass(&self, rows: Range<usize>, j_max: usize) -> Pass<'a> {
        Pass {
            pair: self.pair,
            window: self.window,
            control: self.control,
            rows,
            j_max,
        }
    }

    /// Solves rows `s..=e` from the state `rec` holds (that after row `s − 1`, or before row 0), the traceback
    /// entering at `self.cursor` (in row `e`; columns up to the cursor's are computed). The first level
    /// (`s = 0`, no selector yet) sweeps every row and returns the end cell's cost (`None` if infinite);
    /// deeper levels return `Some(+inf)` ignored by the caller.
    fn segment(
        &mut self,
        rec: &mut R,
        stores: &mut [Store],
        s: usize,
        e: usize,
        before: Option<(usize, usize, &[f64])>,
    ) -> Result<Option<f64>> {
        let j_max = self.cursor.1;
        let Some((store, deeper)) = stores.split_first_mut() else {
            self.leaf(rec, s, e, j_max)?;
            return Ok(Some(f64::INFINITY));
        };
        let top = self.selector.is_none();
        let k = store.stride;
        let pieces = (e - s) / k + 1;
        let last_start = s + (pieces - 1) * k;
        store.rows.clear();
        store.rows.resize(pieces - 1, (0, 0, 0));
        // Costs only: through the end at the first level (for the objective), else up to the last piece.
        let sweep_end = if top { e + 1 } else { last_start };
        let pass = self.pass(s..sweep_end, j_max);
        let out = Buffers {
            codes: &mut self.scratch,
            offsets: None,
            delta: &mut self.delta,
        };
        // The strips of a parallel pass end on any worker, in any order: each checkpoint has its slot.
        let saved = Mutex::new(&mut *store);
        fill(&pass, rec, out, &|rec: &R, last, (lo, hi)| {
            if (last + 1 - s).is_multiple_of(k) && last < last_start {
                let mut store = saved.lock().unwrap_or_else(PoisonError::into_inner);
                let t = (last + 1 - s) / k - 1;
                let (slot, len) = (store.slot, rec.state_len(hi - lo + 1));
                rec.save_state(lo, hi, &mut store.values[t * slot..t * slot + len]);
                store.rows[t] = (lo, hi, len);
            }
        })?;
        let mut cost = f64::INFINITY;
        if top {
            let end;
            (end, cost) = end_cell(self.window, rec);
            if !cost.is_finite() {
                return Ok(None);
            }
            self.cursor = (self.window.n_rows() - 1, end);
            self.selector = Some(rec.end_selector());
            self.path.push(self.cursor);
        }
        for t in (0..pieces).rev() {
            let from = s + t * k;
            let to = (from + k - 1).min(e);
            let state = if t == 0 {
                before
            } else {
                Some(store.get(t - 1))
            };
            rec.restore_state(state);
            self.segment(rec, deeper, from, to, state)?;
        }
        Ok(Some(cost))
    }

    /// Recomputes rows `s..=e` (columns up to `j_max`) with their codes from the state `rec` holds and traces
    /// the path back through them until it leaves row `s` (or reaches `(0, 0)`).
    fn leaf(&mut self, rec: &mut R, s: usize, e: usize, j_max: usize) -> Result<()> {
        let window = self.window;
        self.offsets.clear();
        self.offsets.push(0);
        for i in s..=e {
            let (lo, hi) = window.row(i);
            let w = hi.min(j_max) + 1 - lo;
            self.offsets.push(self.offsets[i - s] + w);
        }
        let pass = self.pass(s..e + 1, j_max);
        let out = Buffers {
            codes: &mut self.codes,
            offsets: Some(&self.offsets),
            delta: &mut self.delta,
        };
        fill(&pass, rec, out, &|_: &R, _, _| {})?;
        let mut selector = self.selector.expect("the forward pass sets the selector");
        let (mut i, mut j) = self.cursor;
        let open_begin = window.ends().begin;
        while (i > 0 || (j > 0 && !open_begin)) && i >= s {
            let code = self.codes[self.offsets[i - s] + j - window.row(i).0];
            let (step, next) = rec.back(selector, code);
            (i, j) = step_back(window, (i, j), step)?;
            selector = next;
            self.path.push((i, j));
        }
        self.cursor = (i, j);
        self.selector = Some(selector);
        Ok(())
    }
}

/// One pass of the kernel: rows `rows` of the window, cut at column `j_max`.
struct Pass<'a> {
    pair: &'a SeriesPair,
    window: &'a Window,
    control: &'a RunControl<'a>,
    rows: Range<usize>,
    j_max: usize,
}

impl Pass<'_> {
    /// Row `i` cut at the pass's column, and the row before it cut the same way.
    fn span(&self, i: usize) -> RowSpan {
        let cut = |i: usize| {
            let (lo, hi) = self.window.row(i);
            (lo, hi.min(self.j_max))
        };
        let (lo, hi) = cut(i);
        RowSpan {
            i,
            lo,
            hi,
            prev: (i > 0).then(|| cut(i - 1)),
        }
    }
}

/// Where a pass writes: with `offsets` the codes go to `codes` row after row (`offsets[i − rows.start]`),
/// without them every strip overwrites the start of `codes`; `delta` is scratch of the matrix's width.
struct Buffers<'b, C> {
    codes: &'b mut [C],
    offsets: Option<&'b [usize]>,
    delta: &'b mut [f64],
}

/// Computes the rows of `pass` from the state `rec` holds, strip by strip as the full-matrix programme does;
/// `after(rec, last, (lo, hi))` runs after each strip (its last row and that row's columns) on the
/// recurrence that computed it. A pass large enough runs as the full-matrix programme's wavefront
/// ([`kernel::wavefront`], both cores on one pass); otherwise the loop is compiled for the baseline target
/// and, selected at run time, with AVX2 enabled, like the full-matrix driver.
fn fill<R: Recurrence>(
    pass: &Pass,
    rec: &mut R,
    out: Buffers<R::Code>,
    after: &AfterStrip<'_, R>,
) -> Result<()> {
    let cells = pass
        .rows
        .clone()
        .map(|i| pass.span(i))
        .map(|span| span.hi + 1 - span.lo)
        .sum();
    if let Some(workers) = kernel::wavefront_workers(cells, pass.rows.len(), rec) {
        let sink = match out.offsets {
            Some(offsets) => CodeSink::Rows {
                codes: out.codes,
                offsets,
            },
            None => CodeSink::Discard {
                len: out.codes.len(),
            },
        };
        let span = |i: usize| pass.span(i);
        return kernel::wavefront(
            pass.pair,
            pass.rows.clone(),
            &span,
            sink,
            rec,
            pass.control,
            workers,
            after,
        );
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { fill_avx2(pass, rec, out, after) };
    }
    fill_generic(pass, rec, out, after)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fill_avx2<R: Recurrence>(
    pass: &Pass,
    rec: &mut R,
    out: Buffers<R::Code>,
    after: &AfterStrip<'_, R>,
) -> Result<()> {
    fill_generic(pass, rec, out, after)
}

/// The strip loop of [`fill`]; the cancel flag is read before every strip.
#[inline(always)]
fn fill_generic<R: Recurrence>(
    pass: &Pass,
    rec: &mut R,
    out: Buffers<R::Code>,
    after: &AfterStrip<'_, R>,
) -> Result<()> {
    let Buffers {
        codes,
        offsets,
        delta,
    } = out;
    let rows = &pass.rows;
    let mut spans = Vec::with_capacity(R::STRIP);
    for first in rows.clone().step_by(R::STRIP) {
        if pass.control.cancelled() {
            return Err(StylewarpError::Interrupted);
        }
        let last = (first + R::STRIP).min(rows.end) - 1;
        spans.clear();
        spans.extend((first..=last).map(|i| pass.span(i)));
        let strip = match offsets {
            Some(offsets) => {
                &mut codes[offsets[first - rows.start]..offsets[last + 1 - rows.start]]
            }
            None => {
                let len = spans.iter().map(|s| s.hi + 1 - s.lo).sum();
                &mut codes[..len]
            }
        };
        rec.strip(&spans, pass.pair, delta, strip);
        let end = spans[spans.len() - 1];
        after(rec, last, (end.lo, end.hi));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
