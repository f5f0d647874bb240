//! Kernel tests against independent naive references (full-matrix DP, path enumeration).

use ndarray::Array2;

use super::*;

/// Deterministic xorshift generator (no test dependency needed).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn series(&mut self, n: usize, d: usize) -> Array2<f64> {
        Array2::from_shape_fn((n, d), |_| self.next() * 2.0 - 1.0)
    }
    fn below(&mut self, k: usize) -> usize {
        (self.next() * k as f64) as usize
    }
}

fn delta(x: &Array2<f64>, y: &Array2<f64>) -> Array2<f64> {
    Array2::from_shape_fn((x.nrows(), y.nrows()), |(i, j)| {
        (&x.row(i) - &y.row(j)).mapv(|v| v * v).sum().sqrt()
    })
}

/// Full-matrix DP of the one-state rules, cells outside the window at +inf.
fn naive(x: &Array2<f64>, y: &Array2<f64>, window: &Window, rule: &StepRule) -> f64 {
    let dl = delta(x, y);
    let (n, m) = dl.dim();
    let mut g = Array2::from_elem((n, m), f64::INFINITY);
    for i in 0..n {
        for j in 0..m {
            if !window.contains(i, j) {
                continue;
            }
            let d = dl[[i, j]];
            if i == 0 && j == 0 {
                g[[0, 0]] = d;
                continue;
            }
            let diag = if i > 0 && j > 0 {
                g[[i - 1, j - 1]]
            } else {
                f64::INFINITY
            };
            let up = if i > 0 { g[[i - 1, j]] } else { f64::INFINITY };
            let left = if j > 0 { g[[i, j - 1]] } else { f64::INFINITY };
            g[[i, j]] = match rule {
                StepRule::Symmetric => d + diag.min(up).min(left),
                StepRule::SlopeWeight {
                    k,
                    mode: SlopeMode::Local,
                } => (diag + d).min(up + k * d).min(left + k * d),
                StepRule::SlopeWeight {
                    k,
                    mode: SlopeMode::Accumulated,
                } => d + diag.min(k * up).min(k * left),
                StepRule::MaxRun(_) => unreachable!(),
            };
        }
    }
    g[[n - 1, m - 1]]
}

/// Minimum cost over every monotone path with runs ≤ the uniform limit, by depth-first enumeration.
fn enumerate_max_run(dl: &Array2<f64>, l: usize, window: &Window) -> f64 {
    #[allow(clippy::too_many_arguments)]
    fn go(
        dl: &Array2<f64>,
        l: usize,
        w: &Window,
        i: usize,
        j: usize,
        last: u8,
        run: usize,
        acc: f64,
    ) -> f64 {
        let (n, m) = dl.dim();
        if (i, j) == (n - 1, m - 1) {
            return acc;
        }
        let mut best = f64::INFINITY;
        for (kind, di, dj) in [(0u8, 1, 1), (1u8, 1, 0), (2u8, 0, 1)] {
            let (pi, pj) = (i + di, j + dj);
            if pi >= n || pj >= m || !w.contains(pi, pj) {
                continue;
            }
            let r = if kind == 0 {
                0
            } else if kind == last {
                run + 1
            } else {
                1
            };
            if r > l {
                continue;
            }
            best = best.min(go(dl, l, w, pi, pj, kind, r, acc + dl[[pi, pj]]));
        }
        best
    }
    go(dl, l, window, 0, 0, 0, 0, dl[[0, 0]])
}

fn check_path(a: &Alignment, window: &Window) {
    let (n, m) = (window.n_rows(), window.n_cols());
    assert_eq!(a.path[0], (0, 0));
    assert_eq!(*a.path.last().unwrap(), (n - 1, m - 1));
    for w in a.path.windows(2) {
        let (di, dj) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        assert!(
            matches!((di, dj), (1, 1) | (1, 0) | (0, 1)),
            "bad step {w:?}"
        );
    }
    assert!(a.path.iter().all(|&(i, j)| window.contains(i, j)));
}

fn random_window(rng: &mut Rng, n: usize, m: usize) -> Window {
    if rng.below(3) == 0 {
        return Window::full(n, m);
    }
    let r = Window::min_connected_band(n, m) + rng.below(3);
    Window::band(n, m, r).unwrap()
}

#[test]
fn one_state_rules_match_naive_dp() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for _ in 0..300 {
        let (n, m, d) = (1 + rng.below(12), 1 + rng.below(12), 1 + rng.below(4));
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let window = random_window(&mut rng, n, m);
        let k = 1.0 + 2.0 * rng.next();
        for rule in [
            StepRule::Symmetric,
            StepRule::SlopeWeight {
                k,
                mode: SlopeMode::Local,
            },
            StepRule::SlopeWeight {
                k,
                mode: SlopeMode::Accumulated,
            },
        ] {
            let a = dtw(x.view(), y.view(), &window, &rule).unwrap();
            let want = naive(&x, &y, &window, &rule);
            assert!(
                (a.cost - want).abs() <= 1e-9 * want.max(1.0),
                "{rule:?} {n}x{m}: {} vs {want}",
                a.cost
            );
            check_path(&a, &window);
            // The path's own objective must reproduce the cost (the traceback follows the argmins).
            let dl = delta(&x, &y);
            let plain: f64 = a.path.iter().map(|&(i, j)| dl[[i, j]]).sum();
            assert!((a.distance - plain).abs() <= 1e-9 * plain.max(1.0));
            if rule == StepRule::Symmetric {
                assert!((a.cost - a.distance).abs() <= 1e-9 * plain.max(1.0));
            }
        }
    }
}

#[test]
fn max_run_is_exact_against_path_enumeration() {
    let mut rng = Rng(12345);
    let mut feasible = 0;
    for _ in 0..250 {
        let (n, m) = (1 + rng.below(7), 1 + rng.below(7));
        let (x, y) = (rng.series(n, 2), rng.series(m, 2));
        let window = random_window(&mut rng, n, m);
        let l = rng.below(4);
        let want = enumerate_max_run(&delta(&x, &y), l, &window);
        let got = dtw(
            x.view(),
            y.view(),
            &window,
            &StepRule::MaxRun(RunLimits::uniform(l, n, m)),
        );
        match got {
            Ok(a) => {
                feasible += 1;
                assert!(
                    (a.cost - want).abs() <= 1e-9 * want.max(1.0),
                    "L={l} {n}x{m}: {} vs {want}",
                    a.cost
                );
                check_path(&a, &window);
                assert!(runs_ok(&a.path, &RunLimits::uniform(l, n, m)));
                assert!((a.cost - a.distance).abs() <= 1e-9 * want.max(1.0));
            }
            Err(StylewarpError::Infeasible(msg)) => {
                assert!(
                    want.is_infinite(),
                    "reported infeasible but a path of cost {want} exists: {msg}"
                )
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert!(feasible > 100);
}

#[test]
fn per_row_and_column_limits_are_respected() {
    let mut rng = Rng(777);
    for _ in 0..100 {
        let (n, m) = (2 + rng.below(5), 2 + rng.below(5));
        let (x, y) = (rng.series(n, 1), rng.series(m, 1));
        let limits = RunLimits {
            horizontal: (0..n).map(|_| rng.below(4)).collect(),
            vertical: (0..m).map(|_| rng.below(4)).collect(),
        };
        let window = Window::full(n, m);
        let got = dtw(
            x.view(),
            y.view(),
            &window,
            &StepRule::MaxRun(limits.clone()),
        );
        // Reference: enumerate all paths and check the per-row / per-column limits.
        let dl = delta(&x, &y);
        let mut best = f64::INFINITY;
        let mut stack = vec![(vec![(0usize, 0usize)], dl[[0, 0]])];
        while let Some((path, acc)) = stack.pop() {
            let &(i, j) = path.last().unwrap();
            if (i, j) == (n - 1, m - 1) {
                best = best.min(acc);
                continue;
            }
            for (di, dj) in [(1, 1), (1, 0), (0, 1)] {
                let (pi, pj) = (i + di, j + dj);
                if pi < n && pj < m {
                    let mut p = path.clone();
                    p.push((pi, pj));
                    if runs_ok(&p, &limits) {
                        stack.push((p, acc + dl[[pi, pj]]));
                    }
                }
            }
        }
        match got {
            Ok(a) => {
                assert!((a.cost - best).abs() <= 1e-9, "{} vs {best}", a.cost);
                assert!(runs_ok(&a.path, &limits));
            }
            Err(StylewarpError::Infeasible(_)) => assert!(best.is_infinite()),
            Err(e) => panic!("{e}"),
        }
    }
}

fn runs_ok(path: &[(usize, usize)], limits: &RunLimits) -> bool {
    let (mut run, mut last) = (0, (1, 1));
    for w in path.windows(2) {
        let step = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        run = if step == (1, 1) {
            0
        } else if step == last {
            run + 1
        } else {
            1
        };
        last = step;
        let limit = if step == (0, 1) {
            limits.horizontal[w[1].0]
        } else {
            limits.vertical[w[1].1]
        };
        if step != (1, 1) && run > limit {
            return false;
        }
    }
    true
}

#[test]
fn infeasible_max_run_explains_the_ratio() {
    let x = Array2::zeros((3, 1));
    let y = Array2::zeros((10, 1));
    let err = dtw(
        x.view(),
        y.view(),
        &Window::full(3, 10),
        &StepRule::MaxRun(RunLimits::uniform(2, 3, 10)),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("max_run ≥ 3"), "{err}");
    assert!(dtw(
        x.view(),
        y.view(),
        &Window::full(3, 10),
        &StepRule::MaxRun(RunLimits::uniform(3, 3, 10))
    )
    .is_ok());
}

#[test]
fn bad_inputs_are_named() {
    let x = Array2::<f64>::zeros((3, 2));
    let mut y = Array2::<f64>::zeros((4, 2));
    let w = Window::full(3, 4);
    let empty = Array2::<f64>::zeros((0, 2));
    assert!(matches!(
        dtw(empty.view(), y.view(), &w, &StepRule::Symmetric),
        Err(StylewarpError::EmptyInput { what: "x" })
    ));
    let y3 = Array2::<f64>::zeros((4, 3));
    assert!(matches!(
        dtw(x.view(), y3.view(), &w, &StepRule::Symmetric),
        Err(StylewarpError::ShapeMismatch(_))
    ));
    assert!(matches!(
        dtw(
            x.view(),
            y.view(),
            &Window::full(3, 5),
            &StepRule::Symmetric
        ),
        Err(StylewarpError::ShapeMismatch(_))
    ));
    let bad_k = StepRule::SlopeWeight {
        k: 0.5,
        mode: SlopeMode::Local,
    };
    assert!(matches!(
        dtw(x.view(), y.view(), &w, &bad_k),
        Err(StylewarpError::InvalidParameter { .. })
    ));
    y[[2, 1]] = f64::NAN;
    assert_eq!(
        dtw(x.view(), y.view(), &w, &StepRule::Symmetric),
        Err(StylewarpError::NonFinite {
            what: "y",
            row: 2,
            col: 1
        })
    );
}

#[test]
fn strided_views_give_the_same_result() {
    let mut rng = Rng(99);
    let x = rng.series(20, 3);
    let y = rng.series(30, 6);
    let ys = y.slice(ndarray::s![.., ..;2]);
    let owned = ys.to_owned();
    let a = dtw_full(x.view(), ys).unwrap();
    let b = dtw_full(x.view(), owned.view()).unwrap();
    assert_eq!(a, b);
}

/// Optimum under per-row/per-column run limits by forward relaxation over (cell, last step, run length),
/// cells in row-major order (every step moves to a later cell); +inf if no path fits.
fn forward_max_run(dl: &Array2<f64>, limits: &RunLimits, window: &Window) -> f64 {
    let (n, m) = dl.dim();
    let runs = 1 + limits
        .horizontal
        .iter()
        .chain(&limits.vertical)
        .max()
        .copied()
        .unwrap_or(0);
    // best[i][j][kind][run]: kind 0 = diagonal (or start), 1 = vertical, 2 = horizontal.
    let idx = |i: usize, j: usize, kind: usize, run: usize| ((i * m + j) * 3 + kind) * runs + run;
    let mut best = vec![f64::INFINITY; n * m * 3 * runs];
    best[idx(0, 0, 0, 0)] = dl[[0, 0]];
    for i in 0..n {
        for j in 0..m {
            for kind in 0..3 {
                for run in 0..runs {
                    let cost = best[idx(i, j, kind, run)];
                    if cost.is_infinite() {
                        continue;
                    }
                    let mut relax = |pi: usize, pj: usize, k: usize, r: usize| {
                        if pi < n && pj < m && window.contains(pi, pj) {
                            let slot = &mut best[idx(pi, pj, k, r)];
                            *slot = slot.min(cost + dl[[pi, pj]]);
                        }
                    };
                    relax(i + 1, j + 1, 0, 0);
                    let v_run = if kind == 1 { run + 1 } else { 1 };
                    if j < m && v_run <= limits.vertical[j] {
                        relax(i + 1, j, 1, v_run);
                    }
                    let h_run = if kind == 2 { run + 1 } else { 1 };
                    if h_run <= limits.horizontal[i] {
                        relax(i, j + 1, 2, h_run);
                    }
                }
            }
        }
    }
    (0..3 * runs)
        .map(|s| best[idx(n - 1, m - 1, s / runs, s % runs)])
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn long_and_mixed_run_limits_are_exact() {
    // Limits up to 11 with steep shapes: the kernel's general path (several blocks of states per row, limits
    // that differ between neighbouring columns), checked against a forward DP over explicit run states.
    let mut rng = Rng(4242);
    let mut feasible = 0;
    for _ in 0..600 {
        // Half the shapes are steep (up to 12 frames of one series per frame of the other), which forces runs
        // of up to 11 steps and so every block of states.
        let (short, long) = (2 + rng.below(4), 2 + rng.below(14));
        let long = if rng.below(2) == 0 {
            long
        } else {
            short * (2 + rng.below(11))
        };
        let (n, m) = if rng.below(2) == 0 {
            (short, long)
        } else {
            (long, short)
        };
        let (x, y) = (rng.series(n, 2), rng.series(m, 2));
        // Random limits below 2, 5 or 13, or one uniform limit near the steepest ratio.
        let tight = n.max(m).div_ceil(n.min(m)).saturating_sub(1) + rng.below(2);
        let limits = match rng.below(4) {
            3 => RunLimits::uniform(tight, n, m),
            k => {
                let spread = [2, 5, 13][k];
                RunLimits {
                    horizontal: (0..n).map(|_| rng.below(spread)).collect(),
                    vertical: (0..m).map(|_| rng.below(spread)).collect(),
                }
            }
        };
        let window = random_window(&mut rng, n, m);
        let want = forward_max_run(&delta(&x, &y), &limits, &window);
        match dtw(
            x.view(),
            y.view(),
            &window,
            &StepRule::MaxRun(limits.clone()),
        ) {
            Ok(a) => {
                feasible += 1;
                assert!(
                    (a.cost - want).abs() <= 1e-9 * want.max(1.0),
                    "{n}x{m} {limits:?}: {} vs {want}",
                    a.cost
                );
                check_path(&a, &window);
                assert!(runs_ok(&a.path, &limits), "{:?} {limits:?}", a.path);
                assert!((a.cost - a.distance).abs() <= 1e-9 * want.max(1.0));
            }
            Err(StylewarpError::Infeasible(_)) => assert!(want.is_infinite(), "{n}x{m}: {want}"),
            Err(e) => panic!("{e}"),
        }
    }
    assert!(feasible > 100, "{feasible}");
}
