//! Subsequence search: the `k` best non-overlapping matches of a query inside a long series.
//!
//! # Candidates
//! A candidate is a start frame `s` of the long series. Its cost is the banded DTW of the query (`n`
//! frames) against the long series from `s` on: the path starts at `(0, s)`, stays within `r` frames of the
//! diagonal (`|j − s − i| ≤ r`) and ends at the cheapest cell of the query's last row — an open end
//! ([`crate::Ends`]) — so a match spans `n − r ..= n + r` frames (the query's length ± the band). Starts
//! run over `0 ..= m − n + r`; near the end a candidate's columns are clipped to the series.
//!
//! # Rest
//! [`find_moving`] takes which frames of the long series move (a mask, for takes: the joints' speed above a
//! rest threshold) and admits only the candidates that start on a moving frame and can end on one (a moving
//! frame among the possible last columns `s + n − 1 − r ..= s + n − 1 + r`); the others are skipped
//! ([`SearchResult::skipped_rest`]) and the result is that of an exhaustive search over the admitted ones.
//! A query trimmed to its active span starts and ends moving, so a match of it does too; without the rule
//! the idle stretches of a long take, which match each other at almost no cost, hold most candidates.
//!
//! # Pruning (as the UCR suite)
//! The threshold `T` is the cost of the `k`-th pick of the greedy non-overlapping selection among the
//! candidates verified so far; it starts as that of `4k` seeds (the best mutually non-overlapping starts by
//! a sampled LB_Keogh — the first row and every 8th row of LB_Keogh, a lower bound at an eighth of the
//! work — verified). Every candidate then goes through the cheap cascade in parallel (rayon): LB_Kim, the
//! sampled LB_Keogh, then LB_Keogh (the query against the long series' envelope, abandoning early). The
//! survivors are visited best-first by LB_Keogh, in parallel batches, against the shrinking `T`: the reverse
//! LB_Keogh (the candidate against the query's envelope), then the exact banded DTW of the engine
//! (`dtw_below`, an open end), abandoned with the UCR suite's cumulative bound: as soon as every cell of a
//! row `i` plus the LB_Keogh terms of the rows after `i` (a lower bound of what the path adds after it)
//! costs more than `T`. A dropped candidate keeps its bound.
//! `T` can rise as candidates are added (a cheap newcomer may exclude two earlier picks), so after the scan
//! every dropped candidate whose bound does not exceed the final `T` is verified, until none is left
//! ([`SearchResult::rechecked`]). Then every unverified candidate costs more than the `k`-th pick, the
//! greedy selection over all candidates visits none of them, and the result is exactly that of an
//! exhaustive search ([`SearchParams::prune`] `= false` verifies every candidate).
//!
//! # Selection
//! The matches are picked greedily by cost (ties: the earlier start): a candidate is skipped when its start
//! is less than `exclusion` frames from a start already picked.

mod bounds;

use ndarray::{s, ArrayView2};
use rayon::prelude::*;

use crate::control::RunControl;
use crate::dtw::{dtw_below, Alignment};
use crate::method::DtwRule;
use crate::window::{Ends, Window};
use crate::{Result, StylewarpError};
use bounds::Bounds;

/// Parameters of [`find`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchParams {
    /// Matches to return (at least 1). Default 5.
    pub k: usize,
    /// Band half-width `r` in frames, less than the query's length; `None`: 10 % of the query's length,
    /// rounded up (at most `n − 1`). Default `None`.
    pub band: Option<usize>,
    /// Two matches' starts are at least this many frames apart (at least 1); `None`: half the query's
    /// length (at least 1). Default `None`.
    pub exclusion: Option<usize>,
    /// The step rule of the candidates' DTW (the lower bounds hold for every rule). Default classic.
    pub rule: DtwRule,
    /// Prune with the lower bounds (default `true`); `false` verifies every candidate (for checks).
    pub prune: bool,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            k: 5,
            band: None,
            exclusion: None,
            rule: DtwRule::Symmetric,
            prune: true,
        }
    }
}

impl SearchParams {
    /// The band for a query of `n` frames.
    pub fn band_for(&self, n: usize) -> usize {
        self.band.unwrap_or(n.div_ceil(10).min(n.saturating_sub(1)))
    }

    /// The exclusion zone for a query of `n` frames.
    pub fn exclusion_for(&self, n: usize) -> usize {
        self.exclusion.unwrap_or(n / 2).max(1)
    }
}

/// One match of the query inside the long series.
#[derive(Debug, Clone, PartialEq)]
pub struct Match {
    /// First frame of the long series on the path.
    pub start: usize,
    /// Last frame of the long series on the path (inclusive).
    pub end: usize,
    /// The banded DTW cost (the DP objective).
    pub cost: f64,
    /// The warping path `(query frame, long frame)`, from `(0, start)` to `(n − 1, end)`.
    pub path: Vec<(usize, usize)>,
}

/// What [`find`] returns: the matches (best first) and how much the lower bounds pruned.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// At most `k` matches, by increasing cost (fewer when the series has room for fewer).
    pub matches: Vec<Match>,
    /// Candidate starts considered (`m − n + r + 1`).
    pub candidates: usize,
    /// Candidates skipped because they start at rest or cannot end on a moving frame ([`find_moving`]; 0
    /// for [`find`]).
    pub skipped_rest: usize,
    /// Candidates dropped by LB_Kim, by LB_Keogh and by the reverse LB_Keogh.
    pub pruned_kim: usize,
    /// See [`SearchResult::pruned_kim`].
    pub pruned_keogh: usize,
    /// See [`SearchResult::pruned_kim`].
    pub pruned_keogh_reverse: usize,
    /// Candidates whose exact DTW was abandoned early (every cell of a row above the threshold).
    pub abandoned: usize,
    /// Dropped candidates verified after the scan because the threshold rose above their bound (counted
    /// in `verified` too, and still in the stage that first dropped them).
    pub rechecked: usize,
    /// Candidates whose exact DTW was computed to the end.
    pub verified: usize,
    /// The band half-width used.
    pub band: usize,
    /// The exclusion zone used.
    pub exclusion: usize,
}

impl SearchResult {
    /// Share of the candidates dropped before any DTW: skipped at rest ([`SearchResult::skipped_rest`])
    /// or pruned by a lower bound (LB_Kim, LB_Keogh and the reverse LB_Keogh together); the abandoned ones
    /// are counted apart ([`SearchResult::abandoned`]).
    pub fn pruned_share(&self) -> f64 {
        if self.candidates == 0 {
            return 0.0;
        }
        (self.skipped_rest + self.pruned_kim + self.pruned_keogh + self.pruned_keogh_reverse) as f64
            / self.candidates as f64
    }
}

/// A verified candidate.
#[derive(Clone, Copy)]
struct Scored {
    start: usize,
    cost: f64,
}

/// Outcome of one candidate in the cascade.
enum Outcome {
    /// Dropped at a stage (0: LB_Kim, 1: LB_Keogh, 2: reverse LB_Keogh, 3: abandoned DTW) with a lower
    /// bound of its cost.
    Pruned(usize, f64),
    /// Its exact cost.
    Verified(f64),
}

/// The `k` best non-overlapping matches of `query` (n × d) inside `long` (m × d); see the
/// [module docs](self).
///
/// Errors: empty or non-finite series, differing feature counts, a query longer than the long series,
/// `k = 0`, `exclusion = 0`, a bad rule parameter, a band not narrower than the query (`r ≥ n`: a match
/// could then be empty); [`StylewarpError::Interrupted`] when the cancel flag is set (read between batches).
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::search::{find, SearchParams};
/// let long = Array2::from_shape_fn((400, 2), |(i, k)| ((i as f64) * 0.05 + k as f64).sin());
/// let query = long.slice(ndarray::s![120..160, ..]).to_owned();
/// let params = SearchParams { k: 1, ..Default::default() };
/// let found = find(query.view(), long.view(), &params, &Default::default()).unwrap();
/// assert_eq!((found.matches[0].start, found.matches[0].end), (120, 159));
/// ```
pub fn find(
    query: ArrayView2<f64>,
    long: ArrayView2<f64>,
    params: &SearchParams,
    control: &RunControl,
) -> Result<SearchResult> {
    search(query, long, params, None, control)
}

/// [`find`] among the candidates that start on a moving frame of the long series and can end on one
/// (`moving[j]`: frame `j` moves; see the [module docs](self#rest)); the result is that of an exhaustive
/// search over those candidates. Errors as [`find`], and a mask whose length is not the long series'.
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::search::{find_moving, SearchParams};
/// // Rest (zeros) for 200 frames, then a moving stretch.
/// let long = Array2::from_shape_fn((400, 1), |(i, _)| if i < 200 { 0.0 } else { ((i as f64) * 0.1).sin() });
/// let moving: Vec<bool> = (0..400).map(|i| i >= 200).collect();
/// let query = long.slice(ndarray::s![250..290, ..]).to_owned();
/// let params = SearchParams { k: 1, ..Default::default() };
/// let found = find_moving(query.view(), long.view(), &moving, &params, &Default::default()).unwrap();
/// assert_eq!(found.matches[0].start, 250);
/// assert!(found.skipped_rest >= 200 - 4); // the starts at rest (band 4: some can end moving)
/// ```
pub fn find_moving(
    query: ArrayView2<f64>,
    long: ArrayView2<f64>,
    moving: &[bool],
    params: &SearchParams,
    control: &RunControl,
) -> Result<SearchResult> {
    if moving.len() != long.nrows() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the moving-frame mask has {} entries but the long series has {} frames; give one per frame",
            moving.len(),
            long.nrows()
        )));
    }
    search(query, long, params, Some(moving), control)
}

/// Which starts are admitted: the start frame moves and a possible last column (`s + n − 1 − r ..= s + n −
/// 1 + r`, clipped to the series) moves; every start without a mask.
fn admitted_starts(moving: Option<&[bool]>, candidates: usize, n: usize, r: usize) -> Vec<bool> {
    let Some(moving) = moving else {
        return vec![true; candidates];
    };
    let m = moving.len();
    // prefix[j]: moving frames before j.
    let mut prefix = Vec::with_capacity(m + 1);
    prefix.push(0usize);
    for &v in moving {
        prefix.push(prefix.last().copied().unwrap_or(0) + usize::from(v));
    }
    (0..candidates)
        .map(|s| {
            let lo = (s + n - 1).saturating_sub(r).max(s).min(m - 1);
            let hi = (s + n - 1 + r).min(m - 1);
            moving[s] && prefix[hi + 1] > prefix[lo]
        })
        .collect()
}

/// The search of [`find`] and [`find_moving`].
fn search(
    query: ArrayView2<f64>,
    long: ArrayView2<f64>,
    params: &SearchParams,
    moving: Option<&[bool]>,
    control: &RunControl,
) -> Result<SearchResult> {
    let (n, d) = query.dim();
    let (m, dl) = long.dim();
    check(query, "query")?;
    check(long, "long")?;
    if d != dl {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the query has {d} features per frame but the long series has {dl}; both must live in the same \
             feature space"
        )));
    }
    if n > m {
        return Err(StylewarpError::InvalidParameter {
            name: "query",
            reason: format!(
                "the query has {n} frames, more than the {m} of the series searched; search a longer series"
            ),
        });
    }
    let invalid =
        |name: &'static str, reason: String| StylewarpError::InvalidParameter { name, reason };
    if params.k == 0 {
        return Err(invalid("k", "must be at least 1".into()));
    }
    if params.exclusion == Some(0) {
        return Err(invalid("exclusion", "must be at least 1 frame".into()));
    }
    let r = params.band_for(n);
    if r >= n {
        return Err(invalid(
            "band",
            format!(
                "must be less than the query's {n} frames (a match spans n ± band frames), got {r}"
            ),
        ));
    }
    crate::method::DtwParams::default()
        .rule(params.rule)
        .validate()?;
    control.check()?;
    // The search's own tables: per candidate its bounds, state and order (about 72 bytes), and the
    // contiguous copies and envelopes of both series (with the envelopes' per-feature columns while they
    // are built: 8 values per frame and feature).
    let candidates = m - n + r + 1;
    let table_bytes = crate::control::sat_mul(candidates, 72)
        .saturating_add(crate::control::sat_mul((n + m).saturating_mul(d), 8 * 8));
    control.reserve(table_bytes, || {
        format!("the subsequence search over {candidates} candidates")
    })?;
    let exclusion = params.exclusion_for(n);
    // The results: at most one match per `exclusion` frames, each with a path of at most n + (n + r) cells
    // (16 bytes each) and its record; a huge `k` is refused here, before any candidate is verified.
    let most_matches = params.k.min(candidates.div_ceil(exclusion.max(1)));
    let result_bytes = crate::control::sat_mul(
        most_matches,
        (2 * n + r).saturating_mul(16).saturating_add(64),
    );
    control.reserve(result_bytes, || {
        format!(
            "{most_matches} matches of a {n}-frame query (k = {})",
            params.k
        )
    })?;
    let (query_c, long_c) = (query.as_standard_layout(), long.as_standard_layout());
    let (qs, ls) = (
        query_c.as_slice().expect("standard layout"),
        long_c.as_slice().expect("standard layout"),
    );
    let bounds = Bounds::new(qs, ls, d, r, query_c.view(), long_c.view());
    // A candidate's exact cost, `None` when certainly above `limit`; a finite limit abandons with the
    // cumulative bound (the row's cheapest cell plus the LB_Keogh terms of the rows after it).
    let verify = |s: usize, limit: f64| -> Result<Option<f64>> {
        let rest = if limit < f64::INFINITY {
            bounds.keogh_rest(s)
        } else {
            Vec::new()
        };
        let a = candidate_alignment(
            query_c.view(),
            long_c.view(),
            s,
            r,
            params.rule,
            (limit, &rest),
            control,
        )?;
        Ok(a.map(|a| a.cost))
    };
    let mut scored: Vec<Scored> = Vec::new();
    // Per candidate: the lower bound it was dropped at (+inf once verified), and whether the cost is known
    // to be strictly above it (an abandoned DTW) rather than at least it (a lower bound, up to rounding).
    let mut dropped = vec![f64::INFINITY; candidates];
    let mut strict = vec![false; candidates];
    let mut counts = [0usize; 4]; // LB_Kim, LB_Keogh, reverse LB_Keogh, abandoned DTW
    let admitted = admitted_starts(moving, candidates, n, r);
    let skipped_rest = admitted.iter().filter(|&&a| !a).count();
    let kim: Vec<f64> = (0..candidates)
        .into_par_iter()
        .map(|s| {
            if admitted[s] {
                bounds.kim(s)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    // The sampled LB_Keogh of every admitted candidate (a lower bound at 1 / SAMPLE_STRIDE of LB_Keogh's
    // work).
    let sampled: Vec<f64> = if params.prune {
        (0..candidates)
            .into_par_iter()
            .map(|s| {
                if admitted[s] {
                    bounds.keogh_sampled(s, SAMPLE_STRIDE)
                } else {
                    f64::INFINITY
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    // Seeds: the SEEDS_PER_MATCH · k best starts by the sampled LB_Keogh that are mutually non-overlapping,
    // verified; the k-th pick's cost among them is the first threshold.
    let mut threshold = f64::INFINITY;
    if params.prune {
        let mut by_bound: Vec<usize> = (0..candidates).filter(|&s| admitted[s]).collect();
        by_bound.par_sort_unstable_by(|&a, &b| sampled[a].total_cmp(&sampled[b]).then(a.cmp(&b)));
        let wanted = params.k.saturating_mul(SEEDS_PER_MATCH);
        let mut seeds: Vec<usize> = Vec::with_capacity(wanted.min(candidates));
        for &s in &by_bound {
            if seeds.len() == wanted {
                break;
            }
            if seeds.iter().all(|p| p.abs_diff(s) >= exclusion) {
                seeds.push(s);
            }
        }
        let costs: Vec<Option<f64>> = seeds
            .par_iter()
            .map(|&s| verify(s, f64::INFINITY))
            .collect::<Result<_>>()?;
        for (&start, cost) in seeds.iter().zip(costs) {
            scored.push(Scored {
                start,
                cost: cost.unwrap_or(f64::INFINITY),
            });
        }
        threshold = kth_cost(&mut scored, params.k, exclusion);
    }
    control.check()?;
    // The cheap cascade for every candidate against the seeds' threshold: LB_Kim, the sampled LB_Keogh,
    // then LB_Keogh (kept as the visiting order of the survivors).
    let seeded: Vec<bool> = {
        let mut v = vec![false; candidates];
        scored.iter().for_each(|c| v[c.start] = true);
        v
    };
    let first: Vec<(usize, usize, f64)> = (0..candidates)
        .into_par_iter()
        .filter(|&s| admitted[s] && !seeded[s])
        .map(|s| {
            if !params.prune {
                return (s, 9, 0.0);
            }
            if exceeds(kim[s], threshold) {
                return (s, 0, kim[s]);
            }
            if exceeds(sampled[s], threshold) {
                return (s, 1, sampled[s]);
            }
            let keogh = bounds.keogh(s, slack(threshold));
            (s, if exceeds(keogh, threshold) { 1 } else { 9 }, keogh)
        })
        .collect();
    let mut order: Vec<(f64, usize)> = Vec::with_capacity(first.len());
    for (s, stage, bound) in first {
        if stage < 4 {
            counts[stage] += 1;
            dropped[s] = bound;
        } else {
            order.push((bound, s));
        }
    }
    order.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    // The survivors best-first by LB_Keogh, in parallel batches, against the shrinking threshold: the
    // reverse LB_Keogh, then the exact DTW, abandoned above the threshold.
    let batch = 16 * rayon::current_num_threads().max(1);
    let mut next = 0;
    while next < order.len() {
        control.check()?;
        if params.prune && exceeds(order[next].0, threshold) {
            for &(keogh, s) in &order[next..] {
                dropped[s] = keogh;
            }
            counts[1] += order.len() - next;
            break;
        }
        let chunk = &order[next..(next + batch).min(order.len())];
        next += chunk.len();
        let limit = if params.prune {
            threshold
        } else {
            f64::INFINITY
        };
        let outcomes: Vec<(usize, Outcome)> = chunk
            .par_iter()
            .map(|&(keogh, s)| -> Result<(usize, Outcome)> {
                if params.prune {
                    if exceeds(keogh, limit) {
                        return Ok((s, Outcome::Pruned(1, keogh)));
                    }
                    let reverse = bounds.keogh_reverse(s, slack(limit));
                    if exceeds(reverse, limit) {
                        return Ok((s, Outcome::Pruned(2, reverse)));
                    }
                }
                Ok((
                    s,
                    match verify(s, slack(limit))? {
                        Some(cost) => Outcome::Verified(cost),
                        // Abandoned: its cost is above slack(limit) ≥ limit.
                        None => Outcome::Pruned(3, limit),
                    },
                ))
            })
            .collect::<Result<_>>()?;
        for (start, outcome) in outcomes {
            match outcome {
                Outcome::Pruned(stage, bound) => {
                    counts[stage] += 1;
                    dropped[start] = bound;
                    strict[start] = stage == 3;
                }
                Outcome::Verified(cost) => scored.push(Scored { start, cost }),
            }
        }
        if params.prune {
            threshold = kth_cost(&mut scored, params.k, exclusion);
        }
    }
    // The threshold may have risen (a cheap newcomer can exclude two earlier picks): verify, without
    // abandoning, every dropped candidate whose bound does not exceed the final k-th pick's cost, until
    // none is left. Then every unverified candidate costs more than the k-th pick, the greedy selection over
    // all candidates visits none of them, and the result is that of an exhaustive search.
    let mut rechecked = 0;
    loop {
        let threshold = kth_cost(&mut scored, params.k, exclusion);
        let safe = |s: usize| {
            if strict[s] {
                dropped[s] >= threshold
            } else {
                exceeds(dropped[s], threshold)
            }
        };
        let recheck: Vec<usize> = (0..dropped.len())
            .filter(|&s| dropped[s] < f64::INFINITY && !safe(s))
            .collect();
        if recheck.is_empty() {
            break;
        }
        rechecked += recheck.len();
        let costs: Vec<Option<f64>> = recheck
            .par_iter()
            .map(|&s| verify(s, f64::INFINITY))
            .collect::<Result<_>>()?;
        for (&start, cost) in recheck.iter().zip(costs) {
            dropped[start] = f64::INFINITY;
            scored.push(Scored {
                start,
                cost: cost.unwrap_or(f64::INFINITY),
            });
        }
    }
    let [pruned_kim, pruned_keogh, pruned_reverse, abandoned] = counts;
    let verified = scored.len();
    let picks = select(&mut scored, params.k, exclusion);
    let mut matches = Vec::with_capacity(picks.len());
    for pick in picks {
        let a = candidate_alignment(
            query_c.view(),
            long_c.view(),
            pick.start,
            r,
            params.rule,
            (f64::INFINITY, &[]),
            control,
        )?
        .ok_or_else(|| {
            StylewarpError::Infeasible(format!("no path fits the candidate at {}", pick.start))
        })?;
        let path: Vec<(usize, usize)> = a.path.iter().map(|&(i, j)| (i, j + pick.start)).collect();
        matches.push(Match {
            start: pick.start,
            end: path.last().map_or(pick.start, |c| c.1),
            cost: a.cost,
            path,
        });
    }
    Ok(SearchResult {
        matches,
        candidates,
        skipped_rest,
        pruned_kim,
        pruned_keogh,
        pruned_keogh_reverse: pruned_reverse,
        abandoned,
        rechecked,
        verified,
        band: r,
        exclusion,
    })
}

/// Rows of the query per term of the sampled LB_Keogh (its first row and every 8th).
const SAMPLE_STRIDE: usize = 8;

/// Seeds verified per match asked for: more seeds give a threshold nearer the final one before the cascade
/// (so LB_Keogh abandons early), at a few exact DTWs each.
const SEEDS_PER_MATCH: usize = 4;

/// The threshold with a relative slack for rounding (a bound equal to a cost in exact arithmetic may come
/// out a few ulps above it).
#[inline]
fn slack(threshold: f64) -> f64 {
    threshold * (1.0 + 1e-12) + 1e-300
}

/// Whether a lower bound `bound` exceeds the threshold (with [`slack`]).
#[inline]
fn exceeds(bound: f64, threshold: f64) -> bool {
    bound > slack(threshold)
}

/// The cost of the `k`-th greedy pick among `scored` (+inf when there are fewer than `k` picks).
fn kth_cost(scored: &mut [Scored], k: usize, exclusion: usize) -> f64 {
    let picks = select(scored, k, exclusion);
    if picks.len() == k {
        picks[k - 1].cost
    } else {
        f64::INFINITY
    }
}

/// The greedy non-overlapping selection of at most `count` candidates by cost (ties: the earlier start),
/// leaving out candidates without a path (infinite cost); sorts `scored`.
fn select(scored: &mut [Scored], count: usize, exclusion: usize) -> Vec<Scored> {
    scored.sort_unstable_by(|a, b| a.cost.total_cmp(&b.cost).then(a.start.cmp(&b.start)));
    let mut picks: Vec<Scored> = Vec::with_capacity(count.min(scored.len()));
    for c in scored.iter() {
        if picks.len() == count || !c.cost.is_finite() {
            break;
        }
        if picks.iter().all(|p| p.start.abs_diff(c.start) >= exclusion) {
            picks.push(*c);
        }
    }
    picks
}

/// The banded open-end DTW of the query against the long series from `start` on (path in the candidate's
/// own columns, 0 at `start`); `None` when its cost certainly exceeds `limit` (abandoned, with the bound of the
/// rest of the path as [`dtw_below`] takes it) or no path fits.
fn candidate_alignment(
    query: ArrayView2<f64>,
    long: ArrayView2<f64>,
    start: usize,
    r: usize,
    rule: DtwRule,
    limit: (f64, &[f64]),
    control: &RunControl,
) -> Result<Option<Alignment>> {
    let n = query.nrows();
    let width = (n + r).min(long.nrows() - start);
    let lo = (0..n).map(|i| i.saturating_sub(r)).collect();
    let hi = (0..n).map(|i| (i + r).min(width - 1)).collect();
    let window = Window::from_ranges(lo, hi, width)?.with_ends(Ends {
        begin: false,
        end: true,
    });
    let candidate = long.slice(s![start..start + width, ..]);
    dtw_below(
        query,
        candidate,
        &window,
        &rule.for_size(n, width),
        limit,
        control,
    )
}

/// Rejects empty and non-finite series.
fn check(a: ArrayView2<f64>, what: &'static str) -> Result<()> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Err(StylewarpError::EmptyInput { what });
    }
    match a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        Some(((row, col), _)) => Err(StylewarpError::NonFinite { what, row, col }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;
