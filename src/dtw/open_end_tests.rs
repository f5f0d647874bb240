//! Open-begin / open-end DTW against brute force: the minimum of closed DTW over every sub-range of `y`
//! (all suffixes, prefixes or sub-ranges), each closed DTW computed by a plain full-matrix recursion (or by
//! path enumeration for `max_run`), and the returned path re-costed step by step.

use ndarray::{s, Array2, ArrayView2};

use super::tests::Rng;
use super::*;
use crate::window::Ends;

fn dist(x: ArrayView2<f64>, y: ArrayView2<f64>, i: usize, j: usize) -> f64 {
    (&x.row(i) - &y.row(j)).mapv(|v| v * v).sum().sqrt()
}

/// Closed DTW from (0, 0) to (n−1, m−1) over the full matrix: the plain recursion of the engine's tests.
fn closed(x: ArrayView2<f64>, y: ArrayView2<f64>, rule: &StepRule) -> f64 {
    let (n, m) = (x.nrows(), y.nrows());
    if let StepRule::MaxRun(limits) = rule {
        return closed_max_run(x, y, limits.horizontal[0]);
    }
    let window = Window::full(n, m).expect("a non-empty matrix");
    super::tests::naive(&x.to_owned(), &y.to_owned(), &window, rule)
}

/// Closed DTW with at most `l` consecutive holds or skips, by enumerating every path.
fn closed_max_run(x: ArrayView2<f64>, y: ArrayView2<f64>, l: usize) -> f64 {
    fn go(x: ArrayView2<f64>, y: ArrayView2<f64>, l: usize, at: (usize, usize, u8, usize)) -> f64 {
        let (i, j, last, run) = at;
        let (n, m) = (x.nrows(), y.nrows());
        if (i, j) == (n - 1, m - 1) {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for (kind, di, dj) in [(0u8, 1, 1), (1u8, 1, 0), (2u8, 0, 1)] {
            let (pi, pj) = (i + di, j + dj);
            let r = match kind {
                0 => 0,
                _ if kind == last => run + 1,
                _ => 1,
            };
            if pi < n && pj < m && r <= l {
                best = best.min(dist(x, y, pi, pj) + go(x, y, l, (pi, pj, kind, r)));
            }
        }
        best
    }
    dist(x, y, 0, 0) + go(x, y, l, (0, 0, 0, 0))
}

/// The cost of `path` under `rule`, recomputed step by step (`None` if it breaks the rule's run limit).
fn path_cost(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    path: &[(usize, usize)],
    rule: &StepRule,
) -> Option<f64> {
    let (i0, j0) = path[0];
    let mut cost = dist(x, y, i0, j0);
    let (mut last, mut run) = ((0, 0), 0);
    for w in path.windows(2) {
        let step = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        let d = dist(x, y, w[1].0, w[1].1);
        let diagonal = step == (1, 1);
        run = if diagonal {
            0
        } else if step == last {
            run + 1
        } else {
            1
        };
        last = step;
        cost = match *rule {
            StepRule::Symmetric => cost + d,
            StepRule::SlopeWeight {
                k,
                mode: SlopeMode::Local,
            } => cost + if diagonal { d } else { k * d },
            StepRule::SlopeWeight {
                k,
                mode: SlopeMode::Accumulated,
            } => d + if diagonal { cost } else { k * cost },
            StepRule::MaxRun(ref limits) => {
                if run > limits.horizontal[0] {
                    return None;
                }
                cost + d
            }
            StepRule::Jump(_) => unreachable!("the jump rule is checked in its own module"),
        };
    }
    Some(cost)
}

fn check_steps(path: &[(usize, usize)], n: usize, m: usize, ends: Ends) {
    assert_eq!(path[0].0, 0);
    assert_eq!(path.last().unwrap().0, n - 1);
    if !ends.begin {
        assert_eq!(path[0].1, 0);
    }
    if !ends.end {
        assert_eq!(path.last().unwrap().1, m - 1);
    }
    assert!(path.iter().all(|&(_, j)| j < m));
    for w in path.windows(2) {
        let step = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        assert!(matches!(step, (1, 1) | (1, 0) | (0, 1)), "bad step {w:?}");
    }
    // An open begin starts afresh in row 0: the path has exactly one cell there.
    if ends.begin {
        assert!(path.iter().filter(|c| c.0 == 0).count() == 1, "{path:?}");
    }
}

#[test]
fn open_ends_equal_the_best_closed_dtw_over_every_sub_range() {
    let mut rng = Rng(0x51ed_2701_f00d_beef);
    let all_ends = [
        Ends {
            begin: true,
            end: false,
        },
        Ends {
            begin: false,
            end: true,
        },
        Ends::OPEN,
    ];
    for case in 0..240 {
        let (n, m, d) = (1 + rng.below(5), 1 + rng.below(9), 1 + rng.below(3));
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let k = 1.0 + 2.0 * rng.next();
        let rule = match case % 4 {
            0 => StepRule::Symmetric,
            1 => StepRule::SlopeWeight {
                k,
                mode: SlopeMode::Local,
            },
            2 => StepRule::SlopeWeight {
                k,
                mode: SlopeMode::Accumulated,
            },
            _ => StepRule::MaxRun(RunLimits::uniform(1 + rng.below(2), n, m)),
        };
        for ends in all_ends {
            let window = Window::full(n, m).unwrap().with_ends(ends);
            let got = dtw(x.view(), y.view(), &window, &rule);
            // Brute force: the best closed DTW of x against y[j0..=j1] over the free ends.
            let starts = if ends.begin { 0..m } else { 0..1 };
            let mut best = f64::INFINITY;
            for j0 in starts {
                let ends_at = if ends.end { j0..m } else { m - 1..m };
                for j1 in ends_at.filter(|&j1| j1 >= j0) {
                    let sub = y.slice(s![j0..=j1, ..]);
                    let sub_rule = match &rule {
                        StepRule::MaxRun(l) => {
                            StepRule::MaxRun(RunLimits::uniform(l.horizontal[0], n, j1 - j0 + 1))
                        }
                        other => other.clone(),
                    };
                    best = best.min(closed(x.view(), sub, &sub_rule));
                }
            }
            let Ok(a) = got else {
                assert!(
                    best.is_infinite(),
                    "{ends:?} {rule:?}: engine refused, brute force {best}"
                );
                continue;
            };
            let tol = 1e-9 * (1.0 + best.abs());
            assert!(
                (a.cost - best).abs() <= tol,
                "{ends:?} {rule:?} n={n} m={m}: {} vs {best}",
                a.cost
            );
            check_steps(&a.path, n, m, ends);
            let recost =
                path_cost(x.view(), y.view(), &a.path, &rule).expect("path breaks the run limit");
            assert!(
                (recost - best).abs() <= tol,
                "{ends:?} {rule:?}: path costs {recost}, optimum {best}"
            );
            let plain: f64 = a
                .path
                .iter()
                .map(|&(i, j)| dist(x.view(), y.view(), i, j))
                .sum();
            assert!((a.distance - plain).abs() <= tol);
        }
    }
}

#[test]
fn open_ends_inside_a_window_stay_inside_it_and_match_a_masked_recursion() {
    let mut rng = Rng(0x0ddb_a11c_afe5_1234);
    for _ in 0..120 {
        let (n, m, d) = (2 + rng.below(40), 2 + rng.below(60), 1 + rng.below(3));
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let r = Window::min_connected_band(n, m) + rng.below(4);
        let cells = if rng.below(3) == 0 {
            Window::full(n, m).unwrap()
        } else {
            Window::band(n, m, r).unwrap()
        };
        let window = cells.with_ends(Ends::OPEN);
        let a = dtw(x.view(), y.view(), &window, &StepRule::Symmetric).unwrap();
        // Masked recursion with a fresh start on every window cell of row 0, best window cell of the last row.
        let mut g = Array2::from_elem((n, m), f64::INFINITY);
        for i in 0..n {
            for j in 0..m {
                if !window.contains(i, j) {
                    continue;
                }
                let dl = dist(x.view(), y.view(), i, j);
                g[[i, j]] = if i == 0 {
                    dl
                } else {
                    let diag = if j > 0 {
                        g[[i - 1, j - 1]]
                    } else {
                        f64::INFINITY
                    };
                    let left = if j > 0 { g[[i, j - 1]] } else { f64::INFINITY };
                    dl + diag.min(g[[i - 1, j]]).min(left)
                };
            }
        }
        let best = g.row(n - 1).iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            (a.cost - best).abs() <= 1e-9 * (1.0 + best),
            "{} vs {best}",
            a.cost
        );
        assert!(a.path.iter().all(|&(i, j)| window.contains(i, j)));
        check_steps(&a.path, n, m, Ends::OPEN);
        let plain: f64 = a
            .path
            .iter()
            .map(|&(i, j)| dist(x.view(), y.view(), i, j))
            .sum();
        assert!((plain - best).abs() <= 1e-9 * (1.0 + best));
    }
}

#[test]
fn an_embedded_copy_is_found_at_zero_cost() {
    let mut rng = Rng(7);
    let y = rng.series(300, 3);
    for (start, len) in [(0, 40), (123, 57), (260, 40), (17, 1)] {
        let x = y.slice(s![start..start + len, ..]).to_owned();
        for rule in [
            StepRule::Symmetric,
            StepRule::MaxRun(RunLimits::uniform(2, len, 300)),
        ] {
            let window = Window::full(len, 300).unwrap().with_ends(Ends::OPEN);
            let a = dtw(x.view(), y.view(), &window, &rule).unwrap();
            assert_eq!(a.cost, 0.0);
            assert_eq!(a.path[0], (0, start));
            assert_eq!(*a.path.last().unwrap(), (len - 1, start + len - 1));
        }
    }
}

#[test]
fn early_abandoning_only_drops_programmes_that_cost_more_than_the_limit() {
    let mut rng = Rng(0xabad_cafe);
    for case in 0..80 {
        let (n, m, d) = (1 + rng.below(30), 1 + rng.below(30), 1 + rng.below(3));
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let rule = if case % 2 == 0 {
            StepRule::Symmetric
        } else {
            StepRule::MaxRun(RunLimits::uniform(2, n, m))
        };
        let window = Window::full(n, m).unwrap().with_ends(Ends {
            begin: false,
            end: case % 3 == 0,
        });
        let control = RunControl::default();
        let Ok(full) = dtw_with(x.view(), y.view(), &window, &rule, &control) else {
            continue;
        };
        let limit = full.cost * (0.2 + 1.6 * rng.next());
        match dtw_below(x.view(), y.view(), &window, &rule, (limit, &[]), &control).unwrap() {
            Some(a) => assert_eq!(a, full),
            None => assert!(
                full.cost > limit,
                "abandoned at {limit} but costs {}",
                full.cost
            ),
        }
        // Never abandoned at or above its own cost.
        let at = dtw_below(
            x.view(),
            y.view(),
            &window,
            &rule,
            (full.cost, &[]),
            &control,
        )
        .unwrap();
        assert_eq!(at, Some(full));
    }
}
