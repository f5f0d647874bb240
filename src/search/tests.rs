//! [`find`] against an exhaustive search: every candidate's banded open-end DTW by a plain masked recursion
//! (independent of the engine), then the greedy non-overlapping selection.

use ndarray::{s, Array2, ArrayView2};

use super::*;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, k: usize) -> usize {
        (self.next() * k as f64) as usize
    }
}

fn dist(x: ArrayView2<f64>, y: ArrayView2<f64>, i: usize, j: usize) -> f64 {
    (&x.row(i) - &y.row(j)).mapv(|v| v * v).sum().sqrt()
}

/// Cost of the candidate at `start`: symmetric DTW from (0, start), |j − start − i| ≤ r, best last-row cell.
fn brute_cost(q: ArrayView2<f64>, y: ArrayView2<f64>, start: usize, r: usize) -> f64 {
    let g = brute_table(q, y, start, r);
    g.row(q.nrows() - 1)
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// The accumulated costs of the candidate at `start` (+inf outside its band).
fn brute_table(q: ArrayView2<f64>, y: ArrayView2<f64>, start: usize, r: usize) -> Array2<f64> {
    let (n, m) = (q.nrows(), y.nrows());
    let inf = f64::INFINITY;
    let mut g = Array2::from_elem((n, m), inf);
    for i in 0..n {
        for j in start..m {
            if (j as i64 - start as i64 - i as i64).unsigned_abs() as usize > r {
                continue;
            }
            let d = dist(q, y, i, j);
            if i == 0 && j == start {
                g[[i, j]] = d;
                continue;
            }
            let diag = if i > 0 && j > start {
                g[[i - 1, j - 1]]
            } else {
                inf
            };
            let up = if i > 0 { g[[i - 1, j]] } else { inf };
            let left = if j > start { g[[i, j - 1]] } else { inf };
            g[[i, j]] = d + diag.min(up).min(left);
        }
    }
    g
}

/// Exhaustive search: every start's cost, then greedy selection by cost (ties: earlier start).
fn exhaustive(
    q: ArrayView2<f64>,
    y: ArrayView2<f64>,
    k: usize,
    r: usize,
    excl: usize,
) -> Vec<(usize, f64)> {
    exhaustive_among(q, y, k, r, excl, &|_| true)
}

/// [`exhaustive`] over the starts that `admit` accepts.
fn exhaustive_among(
    q: ArrayView2<f64>,
    y: ArrayView2<f64>,
    k: usize,
    r: usize,
    excl: usize,
    admit: &dyn Fn(usize) -> bool,
) -> Vec<(usize, f64)> {
    let (n, m) = (q.nrows(), y.nrows());
    let mut all: Vec<(usize, f64)> = (0..=m - n + r)
        .filter(|&s| admit(s))
        .map(|s| (s, brute_cost(q, y, s, r)))
        .collect();
    all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut picks: Vec<(usize, f64)> = Vec::new();
    for c in all {
        if picks.len() < k && picks.iter().all(|p| p.0.abs_diff(c.0) >= excl) {
            picks.push(c);
        }
    }
    picks
}

/// A long random walk with copies of the query planted (noised, some stretched).
fn planted(rng: &mut Rng, n: usize, m: usize, d: usize) -> (Array2<f64>, Array2<f64>) {
    let mut long = Array2::zeros((m, d));
    let mut v = vec![0.0; d];
    for i in 0..m {
        for k in 0..d {
            v[k] += rng.next() - 0.5;
            long[[i, k]] = v[k];
        }
    }
    let start = rng.below(m - n);
    let q = long
        .slice(s![start..start + n, ..])
        .mapv(|v| v + 0.05 * (rng.next() - 0.5));
    for _ in 0..2 {
        let at = rng.below(m - n);
        for i in 0..n {
            for k in 0..d {
                long[[at + i, k]] = q[[i, k]] + 0.1 * (rng.next() - 0.5);
            }
        }
    }
    (q, long)
}

#[test]
fn find_equals_an_exhaustive_search_with_and_without_pruning() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut pruned_any = false;
    for case in 0..60 {
        let (n, d) = (2 + rng.below(14), 1 + rng.below(3));
        let m = n + rng.below(80);
        let (q, long) = if case % 2 == 0 {
            planted(&mut rng, n, m.max(n + 1), d)
        } else {
            let a = Array2::from_shape_fn((n, d), |_| rng.next());
            (a, Array2::from_shape_fn((m, d), |_| rng.next()))
        };
        let (m, k) = (long.nrows(), 1 + rng.below(4));
        let r = rng.below(n);
        let excl = 1 + rng.below(n);
        let want = exhaustive(q.view(), long.view(), k, r, excl);
        for prune in [true, false] {
            let params = SearchParams {
                k,
                band: Some(r),
                exclusion: Some(excl),
                prune,
                ..Default::default()
            };
            let got = find(q.view(), long.view(), &params, &RunControl::default()).unwrap();
            assert_eq!(got.candidates, m - n + r + 1);
            if prune {
                pruned_any |= got.verified < got.candidates;
            } else {
                assert_eq!(got.verified, got.candidates);
            }
            assert_eq!(got.matches.len(), want.len(), "case {case}");
            for (g, w) in got.matches.iter().zip(&want) {
                assert!(
                    (g.cost - w.1).abs() <= 1e-9 * (1.0 + w.1),
                    "case {case}: {} vs {}",
                    g.cost,
                    w.1
                );
                assert_eq!(g.start, w.0, "case {case} prune={prune}");
                assert_eq!(g.path[0], (0, g.start));
                assert_eq!(g.path.last().unwrap().0, n - 1);
                assert_eq!(g.path.last().unwrap().1, g.end);
                assert!(g.end + 1 >= g.start + n - r && g.end < (g.start + n + r).min(m));
                let plain: f64 = g
                    .path
                    .iter()
                    .map(|&(i, j)| dist(q.view(), long.view(), i, j))
                    .sum();
                assert!((plain - g.cost).abs() <= 1e-9 * (1.0 + g.cost));
            }
        }
    }
    assert!(pruned_any, "the bounds never pruned anything");
}

#[test]
fn find_moving_equals_an_exhaustive_search_over_the_starts_that_start_and_can_end_moving() {
    let mut rng = Rng(0x0dd_ba11);
    let mut skipped_any = false;
    for case in 0..60 {
        let (n, d) = (2 + rng.below(14), 1 + rng.below(3));
        let m = n + 1 + rng.below(80);
        let (q, long) = planted(&mut rng, n, m, d);
        // Rest in runs: each run of 1–12 frames moving or not.
        let mut moving = Vec::with_capacity(m);
        while moving.len() < m {
            let (run, state) = (1 + rng.below(12), rng.next() < 0.5);
            moving.extend(std::iter::repeat_n(state, run.min(m - moving.len())));
        }
        let (k, r, excl) = (1 + rng.below(4), rng.below(n), 1 + rng.below(n));
        // A start is admitted when it moves and one of its possible last columns (its path ends at a column
        // of s + n − 1 − r ..= s + n − 1 + r inside the series) moves.
        let admit = |s: usize| {
            moving[s] && (s..m).any(|e| e + r + 1 >= s + n && e <= s + n - 1 + r && moving[e])
        };
        let want = exhaustive_among(q.view(), long.view(), k, r, excl, &admit);
        let skipped = (0..=m - n + r).filter(|&s| !admit(s)).count();
        skipped_any |= skipped > 0;
        for prune in [true, false] {
            let params = SearchParams {
                k,
                band: Some(r),
                exclusion: Some(excl),
                prune,
                ..Default::default()
            };
            let got = find_moving(
                q.view(),
                long.view(),
                &moving,
                &params,
                &RunControl::default(),
            )
            .unwrap();
            assert_eq!(got.skipped_rest, skipped, "case {case}");
            let got: Vec<(usize, f64)> = got.matches.iter().map(|g| (g.start, g.cost)).collect();
            assert_eq!(got.len(), want.len(), "case {case}");
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g.0, w.0, "case {case} prune={prune}");
                assert!((g.1 - w.1).abs() <= 1e-9 * (1.0 + w.1), "case {case}");
            }
        }
    }
    assert!(skipped_any);
    let (q, long) = planted(&mut Rng(5), 4, 30, 1);
    let err = find_moving(
        q.view(),
        long.view(),
        &[true; 29],
        &SearchParams::default(),
        &RunControl::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("29 entries"), "{err}");
}

#[test]
fn the_lower_bounds_never_exceed_the_candidate_cost() {
    let mut rng = Rng(99);
    for _ in 0..40 {
        let (n, d) = (2 + rng.below(20), 1 + rng.below(4));
        let m = n + rng.below(60);
        let q = Array2::from_shape_fn((n, d), |_| rng.next());
        let y = Array2::from_shape_fn((m, d), |_| rng.next());
        let r = rng.below(n);
        let (qc, yc) = (q.as_standard_layout(), y.as_standard_layout());
        let b = Bounds::new(
            qc.as_slice().unwrap(),
            yc.as_slice().unwrap(),
            d,
            r,
            q.view(),
            y.view(),
        );
        for s in 0..=m - n + r {
            let cost = brute_cost(q.view(), y.view(), s, r);
            let tol = 1e-12 * (1.0 + cost);
            assert!(b.kim(s) <= cost + tol);
            assert!(b.keogh(s, f64::INFINITY) <= cost + tol);
            assert!(b.keogh_reverse(s, f64::INFINITY) <= cost + tol);
            for stride in [1, 3, 8] {
                assert!(b.keogh_sampled(s, stride) <= cost + tol);
            }
            // The cumulative bound: the cheapest accumulated cost of row i plus the bound of the rows after
            // it never exceeds the candidate's cost (every path leaves row i at some cell of it).
            let table = brute_table(q.view(), y.view(), s, r);
            for (i, rest) in b.keogh_rest(s).into_iter().enumerate() {
                let cheapest = table.row(i).iter().copied().fold(f64::INFINITY, f64::min);
                assert!(cheapest + rest <= cost + tol, "s={s} i={i}");
            }
        }
    }
}

#[test]
fn bad_inputs_are_named() {
    let q = Array2::from_shape_fn((10, 2), |(i, k)| (i + k) as f64);
    let y = Array2::from_shape_fn((30, 2), |(i, k)| (i * k) as f64);
    let run = |q: ArrayView2<f64>, y: ArrayView2<f64>, p: SearchParams| {
        find(q, y, &p, &RunControl::default())
            .unwrap_err()
            .to_string()
    };
    let p = SearchParams::default();
    assert!(run(y.view(), q.view(), p).contains("more than the 10"));
    assert!(run(q.view(), y.view(), SearchParams { k: 0, ..p }).contains("k"));
    assert!(run(
        q.view(),
        y.view(),
        SearchParams {
            band: Some(10),
            ..p
        }
    )
    .contains("band"));
    assert!(run(
        q.view(),
        y.view(),
        SearchParams {
            exclusion: Some(0),
            ..p
        }
    )
    .contains("exclusion"));
    let y3 = Array2::zeros((30, 3));
    assert!(run(q.view(), y3.view(), p).contains("features"));
    let mut bad = y.clone();
    bad[[4, 1]] = f64::NAN;
    assert!(run(q.view(), bad.view(), p).contains("long"));
    let bad_rule = SearchParams {
        rule: DtwRule::SlopeWeight {
            k: 0.5,
            mode: crate::SlopeMode::Local,
        },
        ..p
    };
    assert!(run(q.view(), y.view(), bad_rule).contains("slope_weight"));
    let tight = RunControl::default().memory_limit(1000);
    let err = find(q.view(), y.view(), &p, &tight).unwrap_err();
    assert!(matches!(err, StylewarpError::MemoryLimit { .. }), "{err}");
}
