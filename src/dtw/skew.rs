//! The geometry of a skewed strip, shared by the one-state rules' kernel (`slope`) and the `max_run` one
//! (`max_run::skewed`): lane `g` of a strip of [`ROWS`] rows lags `g` columns behind lane 0, so lane 0
//! computes column `base + t` at step `t` and lane `g` column `base + t − g` (`base` = the first row's first
//! column); a strip of fewer rows puts them in the last lanes, after phantom lanes that carry none.

use super::kernel::RowSpan;

/// Rows of a skewed strip.
pub(crate) const ROWS: usize = 8;

/// The row lane `g` carries: the strip's rows sit in the last lanes, and the phantom lanes before them are
/// given the first row (they compute nothing of their own).
pub(crate) fn lane_span(spans: &[RowSpan], g: usize) -> RowSpan {
    spans[g.saturating_sub(ROWS - spans.len())]
}

/// The steps `lo..hi` of a strip of `steps` steps at which every lane carries a row and lies inside it, so
/// that they need no masking (none if the strip has phantom lanes).
pub(crate) fn unmasked_steps(spans: &[RowSpan], steps: usize) -> (usize, usize) {
    if spans.len() < ROWS {
        return (steps, steps);
    }
    let base = spans[0].lo;
    let (mut lo, mut hi) = (0, steps);
    for (g, s) in spans.iter().enumerate() {
        lo = lo.max(s.lo + g - base);
        hi = hi.min(s.hi + g + 1 - base);
    }
    (lo, hi.max(lo))
}

/// Writes a strip's codes into `codes`, row after row (each row's columns in order): row `g`'s column `j` was
/// computed at step `j − base + g`, and `code(&steps[t], g)` takes lane `g`'s code out of step `t`'s record.
#[inline(always)]
pub(crate) fn transpose<T, C>(
    spans: &[RowSpan],
    steps: &[T],
    codes: &mut [C],
    code: impl Fn(&T, usize) -> C,
) {
    let (base, phantom) = (spans[0].lo, ROWS - spans.len());
    let mut offset = 0;
    for (r, span) in spans.iter().enumerate() {
        let g = r + phantom;
        let w = span.hi - span.lo + 1;
        let start = span.lo - base + g;
        let row = &mut codes[offset..offset + w];
        for (out, step) in row.iter_mut().zip(&steps[start..start + w]) {
            *out = code(step, g);
        }
        offset += w;
    }
}
