//! The skewed strips against the row passes, strip by strip: every cell's code and the rolling state each
//! strip leaves behind.

use super::skewed::MAX_STATES;
use super::*;
use crate::dtw::distance::{LocalCost, SeriesPair};
use crate::dtw::tests::{random_window, Rng};
use crate::dtw::{clamp_limits, RunLimits};
use crate::Ends;

/// The spans of rows `first..end` of `window`.
fn spans(window: &Window, rows: std::ops::Range<usize>) -> Vec<RowSpan> {
    rows.map(|i| {
        let (lo, hi) = window.row(i);
        RowSpan {
            i,
            lo,
            hi,
            prev: i.checked_sub(1).map(|p| window.row(p)),
        }
    })
    .collect()
}

/// Asserts that two recurrences hold the same state after a row with columns `lo..=hi`: the overall and
/// non-V minima, and `V_r` for every `r` up to each column's limit (what a later row reads).
fn assert_same_state<C: PackedCode>(
    a: &MaxRunRows<C>,
    b: &MaxRunRows<C>,
    span: RowSpan,
    what: &str,
) {
    let w = span.hi - span.lo + 1;
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(a.last_lo, b.last_lo, "{what}");
    assert_eq!(bits(&a.prev_all[..=w]), bits(&b.prev_all[..=w]), "{what}");
    assert_eq!(bits(&a.prev_non_v[..w]), bits(&b.prev_non_v[..w]), "{what}");
    for t in 0..w {
        let limit = a.vertical[span.lo + t] as usize;
        for r in 1..=limit.min(a.v_rows) {
            let at = (r - 1) * a.cap + t;
            assert_eq!(
                a.prev_v[at].to_bits(),
                b.prev_v[at].to_bits(),
                "{what}: V_{r} at column {}",
                span.lo + t
            );
        }
    }
}

/// Both kinds of strip, driven strip by strip over the same inputs, write the same code in every cell and
/// leave the same state after every strip. The cases mix strips of 2 states with and without masks, of 4
/// states and strips left to the row passes (a limit above 4, or little overlap) in one programme, one-,
/// two- and four-byte codes (some rows or columns with long limits), open begins on bands and full windows,
/// integer-valued series (ties) and every backend the CPU has; each kind of strip and each change from one
/// kind to another must occur.
#[test]
fn skewed_strips_write_the_row_passes_codes_and_state() {
    let mut rng = Rng(0x5157_2026_0001);
    let mut kinds = std::collections::HashMap::new();
    let mut changes = std::collections::HashSet::new();
    for case in 0..240 {
        let (n, m) = (8 + rng.below(50), 8 + rng.below(50));
        let d = 1 + rng.below(if case % 5 == 0 { 9 } else { 4 });
        let (mut x, mut y) = (rng.series(n, d), rng.series(m, d));
        if case % 2 == 0 {
            x.mapv_inplace(|v| (v * 3.0).round());
            y.mapv_inplace(|v| (v * 3.0).round());
        }
        let begin = case % 3 == 0;
        let window = match case % 4 {
            0 => Window::full(n, m).unwrap(),
            1 => Window::band(n, m, Window::min_connected_band(n, m) + 2 + rng.below(8)).unwrap(),
            _ => random_window(&mut rng, n, m),
        }
        .with_ends(Ends { begin, end: false });
        // Uniform 2; limits of 1–2 or of 1–4 per row and column; or blocks of 8 rows alternating between
        // limits of 1–2 and of 3–4 (strips of 2 and 4 states in turn).
        let mut limits = match case % 4 {
            0 => RunLimits::uniform(2, n, m),
            3 => RunLimits {
                horizontal: (0..n).map(|i| 1 + rng.below(2) + 2 * (i / 8 % 2)).collect(),
                vertical: (0..m).map(|_| 1 + rng.below(2)).collect(),
            },
            k => RunLimits {
                horizontal: (0..n).map(|_| 1 + rng.below(2 * k)).collect(),
                vertical: (0..m).map(|_| 1 + rng.below(2 * k)).collect(),
            },
        };
        // Long limits in a few rows and columns: those strips run on the row passes, and wider codes.
        if case % 4 == 1 {
            let long = [6, 40, 300, 70_000][rng.below(4)];
            limits.horizontal[rng.below(n)] = long;
            limits.vertical[rng.below(m)] = long;
        }
        let (h, v) = clamp_limits(&window, &limits);
        let pair = SeriesPair::new(x.view(), y.view(), LocalCost::PLAIN).unwrap();
        for backend in Backend::available() {
            let make = |strips: Option<Backend>| {
                let mut rows = MaxRunRows::<u64>::new(h.clone(), v.clone(), &window)
                    .unwrap()
                    .with_strips(&window, strips);
                rows.set_open_begin(begin);
                rows
            };
            let (mut skewed, mut passes) = (make(Some(backend)), make(None));
            let mut delta = vec![0.0; m];
            let mut last_kind = None;
            for first in (0..n).step_by(ROWS) {
                let spans = spans(&window, first..(first + ROWS).min(n));
                let kind = skewed.strip_states(&spans);
                *kinds.entry(kind).or_insert(0usize) += 1;
                if let Some(last) = last_kind {
                    changes.insert((last, kind));
                }
                last_kind = Some(kind);
                let len = spans.iter().map(|s| s.hi + 1 - s.lo).sum();
                let (mut a, mut b) = (vec![u64::MAX; len], vec![0u64; len]);
                skewed.strip(&spans, &pair, &mut delta, &mut a);
                passes.strip(&spans, &pair, &mut delta, &mut b);
                let what = format!("{n}x{m}x{d} {backend:?} rows {first}.. {kind:?} {limits:?}");
                assert_eq!(a, b, "codes: {what}");
                assert_same_state(&skewed, &passes, spans[spans.len() - 1], &what);
            }
        }
    }
    for kind in [
        Some((2, false)),
        Some((2, true)),
        Some((MAX_STATES, true)),
        None,
    ] {
        assert!(
            kinds.get(&kind).copied().unwrap_or(0) > 20,
            "{kind:?}: {kinds:?}"
        );
    }
    for change in [
        (None, Some((2, true))),
        (Some((2, true)), None),
        (Some((2, true)), Some((MAX_STATES, true))),
        (Some((MAX_STATES, true)), Some((2, true))),
    ] {
        assert!(changes.contains(&change), "{change:?} never happened");
    }
}
