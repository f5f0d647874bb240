//! The one windowed dynamic programme behind every step rule.
//!
//! [`run_below`] walks the window in strips of consecutive rows ([`Recurrence::STRIP`] of them) and hands each strip
//! to the rule's [`Recurrence`], which takes the local distances from the [`SeriesPair`] (by default one row
//! at a time, `δ(i, lo..=hi)` in one vectorisable pass of [`super::distance`]), updates its rolling cost rows
//! and writes one traceback code per window cell; finally it traces the path back from the codes (stored row
//! after row, row `i` starting at `offsets[i]`). The recurrences are generic parameters, so each
//! rule gets its own monomorphised copy of this loop and no kernel is written twice.
//!
//! # Wavefront
//! Above [`PARALLEL_CELLS`] window cells, and when the rule has a wavefront form
//! ([`Recurrence::link_width`]), the strips run in parallel on the rayon pool: each worker takes the next
//! strip, and strip `s + 1` follows strip `s` a block of columns behind, reading the row above from a small
//! ring of rows ([`Link`]) as strip `s` publishes it (an atomic progress counter per ring row). Every cell is
//! computed by the same arithmetic from the same neighbours as in the serial loop, so costs, codes and paths
//! are bit-identical to it.
//!
//! On a shared machine a worker may be descheduled for a whole time slice, and the strips below it cannot
//! pass it. A worker that waits longer than [`Workers::late`] for the strip above marks that strip late; its
//! worker, once it has finished it, retires from the pass (unless it is the last one), so the others go on
//! without waiting for it again: a loaded core costs one late strip, not a stall every time slice. Which
//! worker computes which strip never changes the arithmetic, so retirements change no bit of the result.
//! A call made on a rayon worker thread (e.g. one pair of `align_batch`, which is
//! already parallel across pairs) or inside [`serially`] stays serial.

use std::cell::Cell;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use ndarray::ArrayView2;

use super::distance::{row_distances, LocalCost, SeriesPair};
use super::kept::KeptBuffer;
use super::max_run::PackedCode;
use crate::control::{try_vec, try_with_capacity, RunControl};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// One step of a warping path, seen backwards from the cell it enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Step {
    /// From `(i−1, j−1)`.
    Diagonal,
    /// From `(i−1, j)`: a vertical step (1,0), the second sequence holds.
    Vertical,
    /// From `(i, j−1)`: a horizontal step (0,1), the first sequence holds.
    Horizontal,
    /// From `(i−1, column)`: a jump of the second sequence to another of its frames (the repetition-aware
    /// rule, module `jump`).
    Jump(usize),
}

/// The column range of the row being computed and of the row before it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowSpan {
    /// Row index.
    pub i: usize,
    /// First column of the row.
    pub lo: usize,
    /// Last column of the row (inclusive).
    pub hi: usize,
    /// Column range of row `i − 1` (`None` for row 0).
    pub prev: Option<(usize, usize)>,
}

/// A step rule's recurrence: rolling cost rows plus the per-cell traceback code.
///
/// `Send`, so that the workers of a wavefront can each own one.
pub(crate) trait Recurrence: Send {
    /// Traceback information stored for every window cell (an unsigned integer; all-zero is its default).
    type Code: PackedCode;
    /// Which sub-state of a cell the traceback is in (`()` for rules with one state per cell).
    type Selector: Copy;

    /// Rows the driver hands to one [`Recurrence::strip`] call (rules that interleave rows to shorten the
    /// dependency chain take several).
    const STRIP: usize = 1;

    /// Computes row `span.i` from its local distances `delta` (`delta[j − lo]`), writing `codes[j − lo]`.
    fn row(&mut self, span: RowSpan, delta: &[f64], codes: &mut [Self::Code]);

    /// Computes the consecutive rows `spans` (at most [`Recurrence::STRIP`]), taking their local distances
    /// from `pair`; `codes` holds the rows' codes one after the other and `delta` is scratch space of the
    /// matrix's width. By default row by row, each row's distances computed into `delta` first.
    #[inline(always)]
    fn strip(
        &mut self,
        spans: &[RowSpan],
        pair: &SeriesPair,
        delta: &mut [f64],
        codes: &mut [Self::Code],
    ) {
        rows_one_at_a_time(self, spans, pair, delta, codes);
    }

    /// Values per row that a wavefront carries from one strip to the next through its [`Link`]; 0 (the
    /// default) means the rule has no wavefront form, and its strips always run one after the other.
    fn link_width(&self) -> usize {
        0
    }

    /// Another worker's recurrence for a wavefront: the same rule with rolling rows of its own (only called
    /// when [`Recurrence::link_width`] is not 0).
    fn fork(&self) -> Result<Self>
    where
        Self: Sized,
    {
        unreachable!("fork of a recurrence without a wavefront form")
    }

    /// [`Recurrence::strip`] inside a wavefront: the row above `spans[0]` is not the last row this
    /// recurrence computed but the previous strip's, read from `link` ([`Link::fetch`]) as it becomes
    /// final, and the strip's last row is published to it ([`Link::publish`], then [`Link::finish`]).
    /// `Err(Interrupted)` when the wavefront is stopped (cancel flag or another worker's failure).
    fn strip_linked(
        &mut self,
        _spans: &[RowSpan],
        _pair: &SeriesPair,
        _codes: &mut [Self::Code],
        _link: &Link,
    ) -> Result<()> {
        unreachable!("strip_linked of a recurrence without a wavefront form")
    }

    /// Takes the last row of the programme from the link of the last strip ([`Link::read_published`]), so
    /// that [`Recurrence::final_cost`] and the traceback work as after a serial run.
    fn adopt_last_row(&mut self, _link: &Link) {
        unreachable!("adopt_last_row of a recurrence without a wavefront form")
    }

    /// Hands the last row this recurrence computed or restored to a wavefront that starts after it: publishes
    /// it whole to `link` (the strip before the wavefront's first) and finishes that strip.
    fn seed_link(&self, _link: &Link) -> Result<()> {
        unreachable!("seed_link of a recurrence without a wavefront form")
    }

    /// Makes row 0 a fresh start at every column (open begin: no accumulated cost from the left), or only
    /// at column 0 (the default). Called before the first row; a wavefront's forks inherit it.
    fn set_open_begin(&mut self, open: bool);
    /// The DP objective at cell `(n−1, j)` of the last computed row (`j` inside its range); `+inf` if no
    /// path reaches it.
    fn final_cost(&self, j: usize) -> f64;
    /// The smallest cost of the last computed row, whose range is `span` (the early-abandoning test of
    /// [`run_below`]: costs never decrease along a path, so the end costs at least this much).
    fn row_min(&self, span: RowSpan) -> f64;
    /// The selector the traceback starts with at the end cell.
    fn end_selector(&self) -> Self::Selector;
    /// Given the selector of the current cell and the cell's code: the step that entered the cell and the
    /// selector of the predecessor cell.
    fn back(&self, selector: Self::Selector, code: Self::Code) -> (Step, Self::Selector);

    /// Number of f64 values that describe the rolling state after a row of `w` cells: the next row is computed
    /// from them alone (the checkpoints of [`super::checkpoint`]).
    fn state_len(&self, w: usize) -> usize;
    /// Writes the state after the last computed row, whose columns were `lo..=hi`, into `out`
    /// ([`Recurrence::state_len`] values).
    fn save_state(&self, lo: usize, hi: usize, out: &mut [f64]);
    /// Restores a state written by [`Recurrence::save_state`] after a row with columns `lo..=hi`
    /// (`Some((lo, hi, values))`), or the state before row 0 (`None`), so that the following rows compute
    /// exactly what they computed after that row the first time.
    fn restore_state(&mut self, saved: Option<(usize, usize, &[f64])>);
}

/// The rows `spans` one after the other through [`Recurrence::row`], each row's local distances computed into
/// `delta` first (the default [`Recurrence::strip`]).
#[inline(always)]
pub(crate) fn rows_one_at_a_time<R: Recurrence + ?Sized>(
    rec: &mut R,
    spans: &[RowSpan],
    pair: &SeriesPair,
    delta: &mut [f64],
    codes: &mut [R::Code],
) {
    let mut offset = 0;
    for span in spans {
        let w = span.hi - span.lo + 1;
        row_distances(pair, span.i, span.lo, &mut delta[..w]);
        rec.row(*span, &delta[..w], &mut codes[offset..offset + w]);
        offset += w;
    }
}

/// A solved programme: the path, the DP objective and the plain sum of Euclidean distances along the path.
pub(crate) struct Solution {
    pub path: Vec<(usize, usize)>,
    pub cost: f64,
    pub distance: f64,
}

/// Runs `rec` over `window` on the inputs multiplied by `cost.scale`, local costs of `cost.metric` (cost and
/// distance are those of the scaled inputs); `None` if no path reaches the end cell. The window's [`crate::Ends`] decide the start (row 0
/// seeded at column 0 or at every column) and the end (`(n−1, m−1)` or the cheapest cell of the last row,
/// the leftmost on ties); the traceback stops at `(0, 0)`, or at row 0 with an open begin.
///
/// Inputs must already be validated (same `d`, finite, window of shape `n × m`) and the memory budget
/// checked; every buffer is allocated fallibly, and `control`'s cancel flag is read between strips.
///
/// With a finite `limit` (in the scaled inputs' units) the programme is
/// abandoned (`None`) as soon as every cell of a strip's last row costs more, since the end would then cost
/// more too (the subsequence search's exact checks). A finite limit runs serially (the search is parallel
/// across candidates already).
pub(crate) fn run_below<R: Recurrence>(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    cost: LocalCost,
    window: &Window,
    rec: &mut R,
    control: &RunControl,
    limit: f64,
) -> Result<Option<Solution>> {
    run_below_rest(x, y, cost, window, rec, control, limit, &[])
}

/// [`run_below`] with a bound of the rest of the path: `rest[i]` (scaled units, as `limit`) is at most
/// the cost that any path adds after row `i` (the cumulative lower bound of the UCR suite), so the programme
/// is abandoned as soon as a strip's last row `i` costs more than `limit − rest[i]` everywhere; an empty
/// `rest` is a bound of 0.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_below_rest<R: Recurrence>(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    cost: LocalCost,
    window: &Window,
    rec: &mut R,
    control: &RunControl,
    limit: f64,
    rest: &[f64],
) -> Result<Option<Solution>> {
    let pair = SeriesPair::new(x, y, cost)?;
    let n = window.n_rows();
    let mut offsets = try_with_capacity(n + 1, "the traceback's row offsets")?;
    offsets.push(0usize);
    for i in 0..n {
        let (lo, hi) = window.row(i);
        offsets.push(offsets[i] + hi - lo + 1);
    }
    let mut codes = KeptBuffer::<R::Code>::new(offsets[n], "the traceback codes")?;
    let mut delta = try_vec(window.n_cols(), 0.0, "a row of local distances")?;
    rec.set_open_begin(window.ends().begin);
    let workers = if limit < f64::INFINITY {
        None
    } else {
        wavefront_workers(window.n_cells(), window.n_rows(), rec)
    };
    let steps = Steps {
        control,
        limit,
        rest,
    };
    if !fill_rows(
        &pair, window, &offsets, &mut codes, &mut delta, rec, &steps, workers,
    )? {
        return Ok(None);
    }
    let (end, cost) = end_cell(window, rec);
    if !cost.is_finite() {
        return Ok(None);
    }
    let path = trace_back(window, &offsets, &codes, rec, end)?;
    let distance = path.iter().map(|&(i, j)| pair.cell(i, j)).sum();
    Ok(Some(Solution {
        path,
        cost,
        distance,
    }))
}

/// Computes every row of the programme, writing the traceback codes: as a wavefront of `workers`, or strip
/// after strip.
///
/// The serial loop is compiled twice: for the baseline target and, selected at run time, with AVX2 enabled
/// (wider vectors for the distance and entry passes of row-wise recurrences).
#[allow(clippy::too_many_arguments)]
fn fill_rows<R: Recurrence>(
    pair: &SeriesPair,
    window: &Window,
    offsets: &[usize],
    codes: &mut [R::Code],
    delta: &mut [f64],
    rec: &mut R,
    control: &Steps,
    workers: Option<Workers>,
) -> Result<bool> {
    if let Some(workers) = workers {
        let span = |i: usize| row_span(window, i);
        let sink = CodeSink::Rows { codes, offsets };
        wavefront(
            pair,
            0..window.n_rows(),
            &span,
            sink,
            rec,
            control.control,
            workers,
            &|_, _, _| {},
        )?;
        return Ok(true);
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { fill_rows_avx2(pair, window, offsets, codes, delta, rec, control) };
    }
    fill_rows_generic(pair, window, offsets, codes, delta, rec, control)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fill_rows_avx2<R: Recurrence>(
    pair: &SeriesPair,
    window: &Window,
    offsets: &[usize],
    codes: &mut [R::Code],
    delta: &mut [f64],
    rec: &mut R,
    control: &Steps,
) -> Result<bool> {
    fill_rows_generic(pair, window, offsets, codes, delta, rec, control)
}

/// What the strip loop checks between strips: the cancel flag and the abandoning limit.
struct Steps<'a, 'b> {
    control: &'a RunControl<'b>,
    limit: f64,
    /// Per row a lower bound of the cost the path adds after it (empty: none); see [`run_below_rest`].
    rest: &'a [f64],
}

impl Steps<'_, '_> {
    fn cancelled(&self) -> bool {
        self.control.cancelled()
    }

    /// Whether the row just computed (range `span`) plus the bound of the rest of the path already costs
    /// more than the limit everywhere.
    #[inline]
    fn abandon<R: Recurrence>(&self, rec: &R, span: RowSpan) -> bool {
        self.limit < f64::INFINITY
            && rec.row_min(span) + self.rest.get(span.i).copied().unwrap_or(0.0) > self.limit
    }
}

/// The strip loop; the cancel flag is read before every strip (one relaxed atomic load per
/// [`Recurrence::STRIP`] rows); `false` when abandoned (see [`run_below`]).
#[inline(always)]
fn fill_rows_generic<R: Recurrence>(
    pair: &SeriesPair,
    window: &Window,
    offsets: &[usize],
    codes: &mut [R::Code],
    delta: &mut [f64],
    rec: &mut R,
    control: &Steps,
) -> Result<bool> {
    let n = window.n_rows();
    let mut spans = Vec::with_capacity(R::STRIP);
    for first in (0..n).step_by(R::STRIP) {
        if control.cancelled() {
            return Err(StylewarpError::Interrupted);
        }
        let last = (first + R::STRIP).min(n) - 1;
        spans_of(window, first, last, &mut spans);
        rec.strip(
            &spans,
            pair,
            delta,
            &mut codes[offsets[first]..offsets[last + 1]],
        );
        if control.abandon(rec, spans[spans.len() - 1]) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The spans of rows `first ..= last`.
fn spans_of(window: &Window, first: usize, last: usize, spans: &mut Vec<RowSpan>) {
    spans.clear();
    spans.extend((first..=last).map(|i| row_span(window, i)));
}

/// Row `i` of the window as the recurrences see it.
fn row_span(window: &Window, i: usize) -> RowSpan {
    let (lo, hi) = window.row(i);
    RowSpan {
        i,
        lo,
        hi,
        prev: (i > 0).then(|| window.row(i - 1)),
    }
}

/// Window cells from which a programme runs as a wavefront (when the rule has one and the pool has more
/// than one thread): below it the fork of the workers' rolling rows and the start of the rayon jobs cost
/// more than the second core brings.
pub(crate) const PARALLEL_CELLS: usize = 1 << 18;

/// Columns a wavefront's strip computes between two synchronisations with its neighbours ([`Link::block`]):
/// small enough for the next strip to start early, large enough that the atomic handshakes cost nothing.
const WAVEFRONT_BLOCK: usize = 256;

/// How long a worker waits for the strip above before it marks that strip late ([`Workers::late`]): a normal
/// wait lasts about one block of the strip above (microseconds), a descheduled worker is away for a scheduler
/// time slice (milliseconds).
const LATE_WAIT: Duration = Duration::from_micros(200);

thread_local! {
    /// Set inside [`serially`].
    static SERIAL: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` with every programme it solves on this thread computed serially, without a wavefront (e.g.
/// `align_batch(threads=1)`, whose contract is one thread).
pub(crate) fn serially<T>(f: impl FnOnce() -> T) -> T {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            SERIAL.set(self.0);
        }
    }
    let _restore = Restore(SERIAL.replace(true));
    f()
}

/// The wavefront for a pass of `rec` over `rows` rows and `cells` window cells (a whole programme, or a pass
/// of the low-memory one), or `None` to run serially: serial below [`PARALLEL_CELLS`] cells or four strips of
/// rows, for rules without a wavefront form, in a one-thread pool, on a rayon worker thread (the caller is
/// parallel already) and inside [`serially`].
pub(crate) fn wavefront_workers<R: Recurrence>(
    cells: usize,
    rows: usize,
    rec: &R,
) -> Option<Workers> {
    #[cfg(test)]
    if let Some(forced) = FORCED.get() {
        return (rec.link_width() > 0).then_some(forced);
    }
    let threads = rayon::current_num_threads();
    let width = rec.link_width();
    let worth = cells >= PARALLEL_CELLS && rows >= 4 * R::STRIP;
    let possible = width > 0 && width < Link::COMPLETE as usize && threads > 1;
    let nested = rayon::current_thread_index().is_some() || SERIAL.get();
    (worth && possible && !nested).then_some(Workers {
        count: threads,
        block: WAVEFRONT_BLOCK,
        late: LATE_WAIT,
    })
}

/// How many workers a wavefront has, how many columns a strip computes between synchronisations, and how
/// long a wait for the strip above may last before that strip's worker is asked to retire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Workers {
    pub count: usize,
    pub block: usize,
    pub late: Duration,
}

#[cfg(test)]
thread_local! {
    /// Set inside [`with_wavefront`].
    static FORCED: Cell<Option<Workers>> = const { Cell::new(None) };
}

/// Runs `f` with every pass it makes on this thread of a rule that has a wavefront form run as a wavefront
/// of `workers`, whatever its size (the tests of the wavefront, full-matrix and low-memory).
#[cfg(test)]
pub(crate) fn with_wavefront<T>(workers: Workers, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Workers>);
    impl Drop for Restore {
        fn drop(&mut self) {
            FORCED.set(self.0);
        }
    }
    let _restore = Restore(FORCED.replace(Some(workers)));
    f()
}

/// How the tests order a programme's strips.
#[cfg(test)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Schedule {
    /// Strip after strip on the calling thread ([`serially`]).
    Serial,
    /// A wavefront of `workers` workers whatever the size (the rule must have a wavefront form), strips
    /// synchronising every `block` columns ([`with_wavefront`]), the default patience ([`LATE_WAIT`]).
    Wavefront { workers: usize, block: usize },
    /// The same with no patience at all: a wait longer than the spin rounds marks the strip above late, so
    /// workers retire early and often (the retirement path of the scheduling).
    Impatient { workers: usize, block: usize },
}

/// [`run_below`] under a given [`Schedule`].
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_scheduled<R: Recurrence>(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    cost: LocalCost,
    window: &Window,
    rec: &mut R,
    control: &RunControl,
    schedule: Schedule,
    limit: f64,
) -> Result<Option<Solution>> {
    let run = || run_below(x, y, cost, window, rec, control, limit);
    match schedule {
        Schedule::Serial => serially(run),
        Schedule::Wavefront { workers, block } => with_wavefront(
            Workers {
                count: workers,
                block,
                late: LATE_WAIT,
            },
            run,
        ),
        Schedule::Impatient { workers, block } => with_wavefront(
            Workers {
                count: workers,
                block,
                late: Duration::ZERO,
            },
            run,
        ),
    }
}

/// Busy-wait rounds (`spin_loop` hints) of a waiting worker before it yields its core: a wait normally lasts
/// about one block of the strip above (microseconds), and a yield on a busy machine can cost a whole
/// scheduler time slice (milliseconds).
const SPINS: u32 = 1 << 6;

/// An atomic progress counter alone on its cache line, with the mark of a waiter that found the strip late.
#[repr(align(128))]
struct Progress {
    /// `(s + 1) << 32 | done`, see [`Ring::progress`].
    done: AtomicU64,
    /// `s + 1` once a worker waited longer than [`Workers::late`] for strip `s` (0: never); a stale mark of an
    /// older strip of the same ring row is told apart by its number.
    late: AtomicU64,
}

/// The rows a wavefront's strips hand on: row `s % K` holds strip `s`'s last row (bit patterns of f64).
///
/// With `K` = workers + 1 a row is never rewritten while its reader may still read it: strips finish in
/// order ([`Link::finish`] waits for the strip above), so when a worker starts strip `s` at most `K − 1`
/// strips are unfinished and strips `s − K` (the row's last writer) and `s − K + 1` (its reader) are done.
struct Ring {
    rows: Vec<Vec<AtomicU64>>,
    /// Per ring row: `(s + 1) << 32 | done` once strip `s` has published its positions `< done`.
    progress: Vec<Progress>,
    /// Set when a worker stops (cancel flag, error or panic): waiting workers give up.
    stop: AtomicBool,
    /// Columns between synchronisations.
    block: usize,
    /// The longest wait for the strip above before it is marked late.
    late: Duration,
    /// Workers still taking strips (a late worker retires only while another one is left).
    active: AtomicUsize,
}

impl Ring {
    /// `k` rows of `width` values for `workers`, allocated fallibly.
    fn new(k: usize, width: usize, workers: Workers) -> Result<Ring> {
        let mut rows = try_with_capacity(k, "the wavefront's ring of rows")?;
        for _ in 0..k {
            let mut row = try_with_capacity(width, "a row of the wavefront's ring")?;
            row.extend((0..width).map(|_| AtomicU64::new(f64::INFINITY.to_bits())));
            rows.push(row);
        }
        Ok(Ring {
            rows,
            progress: (0..k)
                .map(|_| Progress {
                    done: AtomicU64::new(0),
                    late: AtomicU64::new(0),
                })
                .collect(),
            stop: AtomicBool::new(false),
            block: workers.block.max(1),
            late: workers.late,
            active: AtomicUsize::new(workers.count),
        })
    }

    /// Whether the worker that has just finished strip `s` (ring numbering) should retire: a waiter marked
    /// the strip late and another worker is still taking strips (then this one is no longer counted).
    fn retire_after(&self, s: usize) -> bool {
        let k = self.rows.len();
        if self.progress[s % k].late.load(Ordering::Relaxed) != s as u64 + 1 {
            return false;
        }
        self.active
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |a| {
                (a > 1).then(|| a - 1)
            })
            .is_ok()
    }
}

/// One strip's view of a wavefront's ring: reads the previous strip's last row, publishes its own.
pub(crate) struct Link<'a> {
    ring: &'a Ring,
    /// This strip's index.
    strip: usize,
    control: &'a RunControl<'a>,
}

impl Link<'_> {
    /// The `done` of a finished strip (every position final).
    const COMPLETE: u64 = u32::MAX as u64;

    /// The progress stamp of strip `strip` with its positions `< done` published.
    fn stamp(strip: usize, done: u64) -> u64 {
        ((strip as u64 + 1) << 32) | done
    }

    fn slot(&self, strip: usize) -> (&[AtomicU64], &Progress) {
        let k = self.ring.rows.len();
        (&self.ring.rows[strip % k], &self.ring.progress[strip % k])
    }

    /// Steps (columns) a strip computes between two calls of [`Link::fetch`] and [`Link::publish`].
    pub(crate) fn block(&self) -> usize {
        self.ring.block
    }

    /// Waits until the previous strip has published its positions `< done`; `Err(Interrupted)` if the
    /// wavefront stops or the cancel flag is set meanwhile. Spins ([`SPINS`] rounds), then yields the core;
    /// once the wait has lasted [`Workers::late`] it marks the previous strip late (see [`Ring::retire_after`]).
    fn wait(&self, done: u64) -> Result<()> {
        let (_, progress) = self.slot(self.strip - 1);
        let target = Self::stamp(self.strip - 1, done);
        let mut spins = 0u32;
        let (mut clock, mut marked): (Option<Instant>, bool) = (None, false);
        while progress.done.load(Ordering::Acquire) < target {
            if self.ring.stop.load(Ordering::Relaxed) || self.control.cancelled() {
                self.ring.stop.store(true, Ordering::Relaxed);
                return Err(StylewarpError::Interrupted);
            }
            if spins < SPINS {
                spins += 1;
                std::hint::spin_loop();
                continue;
            }
            // The clock starts when the spinning ends (a wait that short is the normal hand-over).
            match clock {
                None => clock = Some(Instant::now()),
                Some(start) if !marked && start.elapsed() >= self.ring.late => {
                    // Strip `self.strip − 1` is late: the mark is its number plus one.
                    progress.late.store(self.strip as u64, Ordering::Relaxed);
                    marked = true;
                }
                Some(_) => {}
            }
            std::thread::yield_now();
        }
        Ok(())
    }

    /// Copies the previous strip's last row at positions `from..to` into `out[from..to]`, waiting until
    /// they are published. Not for the first strip (it has no row above).
    pub(crate) fn fetch(&self, from: usize, to: usize, out: &mut [f64]) -> Result<()> {
        self.wait(to as u64)?;
        let (row, _) = self.slot(self.strip - 1);
        for (o, v) in out[from..to].iter_mut().zip(&row[from..to]) {
            *o = f64::from_bits(v.load(Ordering::Relaxed));
        }
        Ok(())
    }

    /// Publishes this strip's last row at positions `from..to` from `row[from..to]`, declaring every
    /// position `< to` that the next strip will read final.
    pub(crate) fn publish(&self, from: usize, to: usize, row: &[f64]) {
        let (slot, progress) = self.slot(self.strip);
        for (s, v) in slot[from..to].iter().zip(&row[from..to]) {
            s.store(v.to_bits(), Ordering::Relaxed);
        }
        progress
            .done
            .store(Self::stamp(self.strip, to as u64), Ordering::Release);
    }

    /// Declares the strip finished, after the previous one (strips finish in order, see [`Ring`]).
    pub(crate) fn finish(&self) -> Result<()> {
        if self.strip > 0 {
            self.wait(Self::COMPLETE)?;
        }
        let (_, progress) = self.slot(self.strip);
        progress
            .done
            .store(Self::stamp(self.strip, Self::COMPLETE), Ordering::Release);
        Ok(())
    }

    /// The row this link's strip published (its unpublished positions hold older rows' values), into
    /// `out` (after the wavefront has ended).
    pub(crate) fn read_published(&self, out: &mut [f64]) {
        let (row, _) = self.slot(self.strip);
        for (o, v) in out.iter_mut().zip(row) {
            *o = f64::from_bits(v.load(Ordering::Relaxed));
        }
    }
}

/// What runs after each strip of a [`wavefront`]: `after(worker, last, (lo, hi))`, on the recurrence that
/// computed the strip, with the strip's last row and that row's columns.
pub(crate) type AfterStrip<'a, R> = dyn Fn(&R, usize, (usize, usize)) + Sync + 'a;

/// Where the strips of a [`wavefront`] write their codes.
pub(crate) enum CodeSink<'c, C> {
    /// Row `i` of the pass at `codes[offsets[i − start]..]`, `start` being the pass's first row: every
    /// strip writes its own rows, kept for the traceback.
    Rows {
        codes: &'c mut [C],
        offsets: &'c [usize],
    },
    /// Each worker writes every strip it computes over the start of a scratch buffer of its own of `len`
    /// codes (enough for the widest strip), discarded (the low-memory programme's costs-only passes).
    Discard { len: usize },
}

/// Computes rows `rows` of a programme as a wavefront of `workers` on the current rayon pool: `rec` and
/// `workers.count − 1` forks of it take the strips in order, each strip synchronising with its neighbours
/// every `workers.block` columns; `span(i)` gives row `i`'s columns and those of the row before. The rows
/// before `rows.start` are the state `rec` holds (the low-memory programme's restored checkpoints): it hands
/// its last row to the first strip ([`Recurrence::seed_link`]). After each strip, `after(worker, last, (lo,
/// hi))` runs on the worker that computed it, with the strip's last row and that row's columns; at the end
/// `rec` holds the state after the pass's last row, as after a serial run. The cancel flag is read before
/// every strip and while a worker waits for the strip above. A worker whose strip was late retires after it
/// (see the module's notes).
#[allow(clippy::too_many_arguments)]
pub(crate) fn wavefront<R: Recurrence>(
    pair: &SeriesPair,
    rows: Range<usize>,
    span: &(dyn Fn(usize) -> RowSpan + Sync),
    codes: CodeSink<R::Code>,
    rec: &mut R,
    control: &RunControl,
    workers: Workers,
    after: &AfterStrip<'_, R>,
) -> Result<()> {
    let strips = rows.len().div_ceil(R::STRIP);
    let strip_rows = |s: usize| {
        let first = rows.start + s * R::STRIP;
        first..(first + R::STRIP).min(rows.end)
    };
    // Strip s of the pass is the ring's strip s + 1; strip 0 is the rows before the pass.
    let ring = Ring::new(workers.count + 1, rec.link_width(), workers)?;
    let seed = Link {
        ring: &ring,
        strip: 0,
        control,
    };
    if rows.start > 0 {
        rec.seed_link(&seed)?;
    } else {
        seed.finish()?;
    }
    let mut forks = try_with_capacity(workers.count - 1, "the wavefront's workers")?;
    for _ in 1..workers.count {
        forks.push(rec.fork()?);
    }
    let mut chunks = try_with_capacity(strips, "the wavefront's strips")?;
    let scratch_len = match codes {
        CodeSink::Rows { codes, offsets } => {
            let mut rest = codes;
            for s in 0..strips {
                let here = strip_rows(s);
                let len = offsets[here.end - rows.start] - offsets[here.start - rows.start];
                let (chunk, tail) = rest.split_at_mut(len);
                chunks.push(Mutex::new(chunk));
                rest = tail;
            }
            0
        }
        CodeSink::Discard { len } => len,
    };
    // Every worker's scratch strip is allocated here, so that a refusal is this call's error.
    let mut scratches = try_with_capacity(workers.count, "the wavefront's scratch strips")?;
    for _ in 0..workers.count {
        scratches.push(try_vec(
            scratch_len,
            R::Code::default(),
            "a strip of traceback codes",
        )?);
    }
    let next = AtomicUsize::new(0);
    let failure = Mutex::new(None);
    let work = |rec: &mut R, scratch: &mut Vec<R::Code>| {
        // Stops the other workers if this one panics (the panic then propagates out of the scope).
        struct StopOnPanic<'a>(&'a AtomicBool);
        impl Drop for StopOnPanic<'_> {
            fn drop(&mut self) {
                if std::thread::panicking() {
                    self.0.store(true, Ordering::Relaxed);
                }
            }
        }
        let _guard = StopOnPanic(&ring.stop);
        let mut spans = Vec::with_capacity(R::STRIP);
        let mut outcome = Ok(());
        while outcome.is_ok() {
            let s = next.fetch_add(1, Ordering::Relaxed);
            if s >= strips {
                return;
            }
            outcome = if control.cancelled() || ring.stop.load(Ordering::Relaxed) {
                Err(StylewarpError::Interrupted)
            } else {
                spans.clear();
                spans.extend(strip_rows(s).map(span));
                let link = Link {
                    ring: &ring,
                    strip: s + 1,
                    control,
                };
                let done = if scratch_len > 0 {
                    rec.strip_linked(&spans, pair, scratch, &link)
                } else {
                    let mut chunk = chunks[s].lock().unwrap_or_else(PoisonError::into_inner);
                    rec.strip_linked(&spans, pair, &mut chunk, &link)
                };
                let last = spans[spans.len() - 1];
                done.map(|()| after(rec, last.i, (last.lo, last.hi)))
            };
            if outcome.is_ok() && ring.retire_after(s + 1) {
                return;
            }
        }
        if let Err(error) = outcome {
            // Recorded before the others are stopped, so that their `Interrupted` cannot take its place (an
            // `Interrupted` recorded first, by a cancel, gives way to a real error).
            let mut first = failure.lock().unwrap_or_else(PoisonError::into_inner);
            if matches!(*first, None | Some(StylewarpError::Interrupted)) {
                *first = Some(error);
            }
            drop(first);
            ring.stop.store(true, Ordering::Relaxed);
        }
    };
    let (own, others) = scratches.split_at_mut(1);
    rayon::scope(|scope| {
        for (fork, scratch) in forks.iter_mut().zip(others) {
            let work = &work;
            scope.spawn(move |_| work(fork, scratch));
        }
        work(rec, &mut own[0]);
    });
    if let Some(error) = failure.into_inner().unwrap_or_else(PoisonError::into_inner) {
        return Err(error);
    }
    rec.adopt_last_row(&Link {
        ring: &ring,
        strip: strips,
        control,
    });
    Ok(())
}

/// The end column of the path and its cost: `m − 1`, or with an open end the cheapest column of the last
/// row (the leftmost on ties).
pub(crate) fn end_cell<R: Recurrence>(window: &Window, rec: &R) -> (usize, f64) {
    let m = window.n_cols();
    if !window.ends().end {
        return (m - 1, rec.final_cost(m - 1));
    }
    let (lo, hi) = window.row(window.n_rows() - 1);
    (lo..=hi).fold((hi, f64::INFINITY), |(best_j, best), j| {
        let cost = rec.final_cost(j);
        if cost < best {
            (j, cost)
        } else {
            (best_j, best)
        }
    })
}

/// Follows the codes from `(n−1, end)` back to `(0, 0)`, or to row 0 with an open begin.
fn trace_back<R: Recurrence>(
    window: &Window,
    offsets: &[usize],
    codes: &[R::Code],
    rec: &R,
    end: usize,
) -> Result<Vec<(usize, usize)>> {
    let (mut i, mut j) = (window.n_rows() - 1, end);
    let open_begin = window.ends().begin;
    let mut selector = rec.end_selector();
    let mut path = try_with_capacity(window.n_rows() + window.n_cols(), "the warping path")?;
    path.push((i, j));
    while i > 0 || (j > 0 && !open_begin) {
        let code = codes[offsets[i] + j - window.row(i).0];
        let (step, next) = rec.back(selector, code);
        (i, j) = step_back(window, (i, j), step)?;
        selector = next;
        path.push((i, j));
    }
    path.reverse();
    Ok(path)
}

/// The cell that `step` leads back to from `(i, j)`; an error (a bug) if it leaves the window.
pub(crate) fn step_back(
    window: &Window,
    (i, j): (usize, usize),
    step: Step,
) -> Result<(usize, usize)> {
    let moved = match step {
        Step::Diagonal => i.checked_sub(1).zip(j.checked_sub(1)),
        Step::Vertical => i.checked_sub(1).map(|i| (i, j)),
        Step::Horizontal => j.checked_sub(1).map(|j| (i, j)),
        Step::Jump(column) => i.checked_sub(1).map(|i| (i, column)),
    };
    match moved {
        Some((pi, pj)) if window.contains(pi, pj) => Ok((pi, pj)),
        _ => Err(StylewarpError::Infeasible(format!(
            "internal traceback error at cell ({i}, {j}); please report this with the inputs"
        ))),
    }
}
