//! The one windowed dynamic programme behind every step rule.
//!
//! [`run`] walks the window in strips of consecutive rows ([`Recurrence::STRIP`] of them) and hands each strip
//! to the rule's [`Recurrence`], which takes the local distances from the [`SeriesPair`] (by default one row
//! at a time, `δ(i, lo..=hi)` in one vectorisable pass of [`super::distance`]), updates its rolling cost rows
//! and writes one traceback code per window cell; finally it traces the path back from the codes (stored row
//! after row, row `i` starting at `offsets[i]`). The recurrences are generic parameters, so each
//! rule gets its own monomorphised copy of this loop and no kernel is written twice.

use ndarray::ArrayView2;

use super::distance::{row_distances, SeriesPair};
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
pub(crate) trait Recurrence {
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
        let mut offset = 0;
        for span in spans {
            let w = span.hi - span.lo + 1;
            row_distances(pair, span.i, span.lo, &mut delta[..w]);
            self.row(*span, &delta[..w], &mut codes[offset..offset + w]);
            offset += w;
        }
    }
    /// The DP objective at the last computed cell `(n−1, m−1)`; `+inf` if no path reaches it.
    fn end_cost(&self) -> f64;
    /// The selector the traceback starts with at `(n−1, m−1)`.
    fn end_selector(&self) -> Self::Selector;
    /// Given the selector of the current cell and the cell's code: the step that entered the cell and the
    /// selector of the predecessor cell.
    fn back(&self, selector: Self::Selector, code: Self::Code) -> (Step, Self::Selector);
}

/// A solved programme: the path, the DP objective and the plain sum of local distances along the path.
pub(crate) struct Solution {
    pub path: Vec<(usize, usize)>,
    pub cost: f64,
    pub distance: f64,
}

/// Runs `rec` over `window` on the inputs multiplied by `scale` (cost and distance are those of the scaled
/// inputs); `None` if no path reaches the end cell.
///
/// Inputs must already be validated (same `d`, finite, window of shape `n × m`) and the memory budget
/// checked; every buffer is allocated fallibly, and `control`'s cancel flag is read between strips.
pub(crate) fn run<R: Recurrence>(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    scale: f64,
    window: &Window,
    rec: &mut R,
    control: &RunControl,
) -> Result<Option<Solution>> {
    let pair = SeriesPair::new(x, y, scale)?;
    let n = window.n_rows();
    let mut offsets = try_with_capacity(n + 1, "the traceback's row offsets")?;
    offsets.push(0usize);
    for i in 0..n {
        let (lo, hi) = window.row(i);
        offsets.push(offsets[i] + hi - lo + 1);
    }
    let mut codes = code_buffer::<R::Code>(offsets[n])?;
    let mut delta = try_vec(window.n_cols(), 0.0, "a row of local distances")?;
    fill_rows(
        &pair, window, &offsets, &mut codes, &mut delta, rec, control,
    )?;
    let cost = rec.end_cost();
    if !cost.is_finite() {
        return Ok(None);
    }
    let path = trace_back(window, &offsets, &codes, rec)?;
    let distance = path.iter().map(|&(i, j)| pair.cell(i, j)).sum();
    Ok(Some(Solution {
        path,
        cost,
        distance,
    }))
}

/// Computes every row of the programme, writing the traceback codes.
///
/// The loop is compiled twice: for the baseline target and, selected at run time, with AVX2 enabled (wider
/// vectors for the distance and entry passes).
fn fill_rows<R: Recurrence>(
    pair: &SeriesPair,
    window: &Window,
    offsets: &[usize],
    codes: &mut [R::Code],
    delta: &mut [f64],
    rec: &mut R,
    control: &RunControl,
) -> Result<()> {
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
    control: &RunControl,
) -> Result<()> {
    fill_rows_generic(pair, window, offsets, codes, delta, rec, control)
}

/// The strip loop; the cancel flag is read before every strip (one relaxed atomic load per
/// [`Recurrence::STRIP`] rows).
#[inline(always)]
fn fill_rows_generic<R: Recurrence>(
    pair: &SeriesPair,
    window: &Window,
    offsets: &[usize],
    codes: &mut [R::Code],
    delta: &mut [f64],
    rec: &mut R,
    control: &RunControl,
) -> Result<()> {
    let n = window.n_rows();
    let mut spans = Vec::with_capacity(R::STRIP);
    for first in (0..n).step_by(R::STRIP) {
        if control.cancelled() {
            return Err(StylewarpError::Interrupted);
        }
        let last = (first + R::STRIP).min(n) - 1;
        spans.clear();
        spans.extend((first..=last).map(|i| {
            let (lo, hi) = window.row(i);
            RowSpan {
                i,
                lo,
                hi,
                prev: (i > 0).then(|| window.row(i - 1)),
            }
        }));
        rec.strip(
            &spans,
            pair,
            delta,
            &mut codes[offsets[first]..offsets[last + 1]],
        );
    }
    Ok(())
}

/// Follows the codes from `(n−1, m−1)` back to `(0, 0)`.
fn trace_back<R: Recurrence>(
    window: &Window,
    offsets: &[usize],
    codes: &[R::Code],
    rec: &R,
) -> Result<Vec<(usize, usize)>> {
    let (mut i, mut j) = (window.n_rows() - 1, window.n_cols() - 1);
    let mut selector = rec.end_selector();
    let mut path = try_with_capacity(window.n_rows() + window.n_cols(), "the warping path")?;
    path.push((i, j));
    while (i, j) != (0, 0) {
        let code = codes[offsets[i] + j - window.row(i).0];
        let (step, next) = rec.back(selector, code);
        let moved = match step {
            Step::Diagonal => i.checked_sub(1).zip(j.checked_sub(1)),
            Step::Vertical => i.checked_sub(1).map(|i| (i, j)),
            Step::Horizontal => j.checked_sub(1).map(|j| (i, j)),
            Step::Jump(column) => i.checked_sub(1).map(|i| (i, column)),
        };
        match moved {
            Some((pi, pj)) if window.contains(pi, pj) => (i, j) = (pi, pj),
            _ => {
                return Err(StylewarpError::Infeasible(format!(
                "internal traceback error at cell ({i}, {j}); please report this with the inputs"
            )))
            }
        }
        selector = next;
        path.push((i, j));
    }
    path.reverse();
    Ok(path)
}

/// A buffer of `len` zero codes, allocated fallibly and zeroed lazily by the system (`alloc_zeroed` of a
/// large block maps fresh zero pages), so the pages are faulted in by the strips that write them, which read
/// the cancel flag, rather than by an uninterruptible fill of the whole buffer up front. On Linux a large
/// buffer is also advised to be backed by transparent huge pages: every code is written exactly once, and
/// faulting tens of megabytes in one 4 KiB page at a time costs about a quarter of a full-matrix run.
fn code_buffer<C: PackedCode>(len: usize) -> Result<Vec<C>> {
    let refused = || StylewarpError::OutOfMemory {
        what: "the traceback codes".to_string(),
        needed: len.saturating_mul(std::mem::size_of::<C>()),
    };
    let layout = std::alloc::Layout::array::<C>(len).map_err(|_| refused())?;
    if layout.size() == 0 {
        return Ok(Vec::new());
    }
    // SAFETY: the layout has a non-zero size (checked above).
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) }.cast::<C>();
    if ptr.is_null() {
        return Err(refused());
    }
    #[cfg(target_os = "linux")]
    advise_huge_pages(ptr.cast::<u8>(), layout.size());
    // SAFETY: `ptr` was allocated by the global allocator with the layout of `len` values of `C` (so
    // capacity `len`), and all-zero bytes are a valid `C` (`PackedCode`'s contract), so all `len` are
    // initialised.
    Ok(unsafe { Vec::from_raw_parts(ptr, len, len) })
}

/// Asks the kernel to back the whole 2 MiB pages inside `bytes` bytes from `start` with huge pages.
#[cfg(target_os = "linux")]
fn advise_huge_pages(start: *mut u8, bytes: usize) {
    const HUGE: usize = 2 << 20;
    let from = (start as usize).next_multiple_of(HUGE);
    let to = (start as usize + bytes) / HUGE * HUGE;
    if to > from {
        // SAFETY: `madvise` only advises the kernel about pages of the allocation just made (`from..to` lies
        // inside its capacity); it changes neither contents nor mappings, and a failure is harmless.
        unsafe { libc::madvise(from as *mut libc::c_void, to - from, libc::MADV_HUGEPAGE) };
    }
}
