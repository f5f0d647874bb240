//! Kernel tests against independent naive references (full-matrix DP, path enumeration).

use std::collections::BTreeSet;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ndarray::Array2;

use super::distance::SeriesPair;
use super::*;

/// Deterministic xorshift generator (no test dependency needed; the jump rule's tests use it too).
pub(super) struct Rng(pub(super) u64);

impl Rng {
    pub(super) fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn series(&mut self, n: usize, d: usize) -> Array2<f64> {
        Array2::from_shape_fn((n, d), |_| self.next() * 2.0 - 1.0)
    }
    pub(super) fn below(&mut self, k: usize) -> usize {
        (self.next() * k as f64) as usize
    }
}

/// δ(i, j), the squares summed feature after feature (the textbook order, which the kernel keeps).
fn delta(x: &Array2<f64>, y: &Array2<f64>) -> Array2<f64> {
    delta_of(x, y, Metric::Euclidean)
}

/// The local costs of `metric`: [`delta`], or the sums of squares without the root.
fn delta_of(x: &Array2<f64>, y: &Array2<f64>, metric: Metric) -> Array2<f64> {
    Array2::from_shape_fn((x.nrows(), y.nrows()), |(i, j)| {
        let squares = (&x.row(i) - &y.row(j))
            .iter()
            .fold(0.0, |acc, v| acc + v * v);
        match metric {
            Metric::SqEuclidean => squares,
            _ => squares.sqrt(),
        }
    })
}

/// Full-matrix DP of the one-state rules, cells outside the window at +inf.
pub(super) fn naive(x: &Array2<f64>, y: &Array2<f64>, window: &Window, rule: &StepRule) -> f64 {
    naive_of(x, y, window, rule, Metric::Euclidean)
}

/// [`naive`] under `metric`.
fn naive_of(
    x: &Array2<f64>,
    y: &Array2<f64>,
    window: &Window,
    rule: &StepRule,
    metric: Metric,
) -> f64 {
    let dl = delta_of(x, y, metric);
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
                StepRule::MaxRun(_) | StepRule::Jump(_) => unreachable!(),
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

pub(super) fn random_window(rng: &mut Rng, n: usize, m: usize) -> Window {
    if rng.below(3) == 0 {
        return Window::full(n, m).unwrap();
    }
    let r = Window::min_connected_band(n, m) + rng.below(3);
    Window::band(n, m, r).unwrap()
}

/// The one-state rules with slope weight `k`.
fn one_state_rules(k: f64) -> [StepRule; 3] {
    [
        StepRule::Symmetric,
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Local,
        },
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Accumulated,
        },
    ]
}

/// The engine's DTW of a one-state rule, checked against the naive DP's cost and for a valid path.
fn dtw_against_naive(
    x: &Array2<f64>,
    y: &Array2<f64>,
    window: &Window,
    rule: &StepRule,
) -> Alignment {
    let a = dtw(x.view(), y.view(), window, rule).unwrap();
    let want = naive(x, y, window, rule);
    assert!(
        (a.cost - want).abs() <= 1e-9 * want.max(1.0),
        "{rule:?} {}x{}x{}: {} vs {want}",
        x.nrows(),
        y.nrows(),
        x.ncols(),
        a.cost
    );
    check_path(&a, window);
    a
}

#[test]
fn one_state_rules_match_naive_dp() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for _ in 0..300 {
        let (n, m, d) = (1 + rng.below(12), 1 + rng.below(12), 1 + rng.below(4));
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let window = random_window(&mut rng, n, m);
        let k = 1.0 + 2.0 * rng.next();
        for rule in one_state_rules(k) {
            let a = dtw_against_naive(&x, &y, &window, &rule);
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

/// Kept buffers hold whatever their last user wrote (see `kept`): a programme must write its copies of the
/// series whole, pads included, before reading them. Blocks of exactly the sizes a programme's copies need,
/// filled with NaN, are put into the pool before each call (other tests may take some of them first, which
/// only weakens a round), and every rule must still give the naive DP's cost. `y` is long enough for its
/// copies to be kept (at least 64 KiB); `x` is short, so the naive DP stays quick. Every rule reads the same
/// copies (`SeriesPair`), so the rules that the naive DP covers stand for all.
#[test]
fn stale_kept_buffers_never_show() {
    let mut rng = Rng(0x51ed_270b_2f6c_9a13);
    for round in 0..12 {
        let (n, m, d) = (20 + rng.below(30), 2100 + rng.below(300), 4 + rng.below(3));
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let window = if round % 2 == 0 {
            Window::full(n, m).unwrap()
        } else {
            random_window(&mut rng, n, m)
        };
        // (The accumulated slope weight compounds over the long runs that m ≫ n needs: left out.)
        let rules = one_state_rules(1.0 + rng.next())
            .into_iter()
            .filter(|rule| {
                !matches!(
                    rule,
                    StepRule::SlopeWeight {
                        mode: SlopeMode::Accumulated,
                        ..
                    }
                )
            });
        for rule in rules {
            let poison: Vec<kept::KeptBuffer<f64>> =
                [n * d, m * d, d * (m + 2 * distance::SKEW_PAD)]
                    .into_iter()
                    .map(|len| {
                        let mut block = kept::KeptBuffer::new(len, "poison").unwrap();
                        block.fill(f64::NAN);
                        block
                    })
                    .collect();
            drop(poison);
            dtw_against_naive(&x, &y, &window, &rule);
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
        let window = Window::full(n, m).unwrap();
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
        &Window::full(3, 10).unwrap(),
        &StepRule::MaxRun(RunLimits::uniform(2, 3, 10)),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("max_run ≥ 3"), "{err}");
    assert!(dtw(
        x.view(),
        y.view(),
        &Window::full(3, 10).unwrap(),
        &StepRule::MaxRun(RunLimits::uniform(3, 3, 10))
    )
    .is_ok());
}

#[test]
fn bad_inputs_are_named() {
    let x = Array2::<f64>::zeros((3, 2));
    let mut y = Array2::<f64>::zeros((4, 2));
    let w = Window::full(3, 4).unwrap();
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
            &Window::full(3, 5).unwrap(),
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

#[test]
fn a_full_matrix_beyond_the_memory_limit_is_refused_at_once() {
    // 200 000 × 200 000 classic DTW: 40 GB of traceback codes, and even the low-memory programme needs more
    // than 10 MiB. Refused before any allocation, in well under a second (the window itself is 3.2 MB).
    let x = Array2::<f64>::zeros((200_000, 3));
    let window = Window::full(200_000, 200_000).unwrap();
    let control = RunControl::default().memory_limit(10 << 20);
    let start = std::time::Instant::now();
    let err = dtw_with(x.view(), x.view(), &window, &StepRule::Symmetric, &control).unwrap_err();
    assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
    let StylewarpError::MemoryLimit { needed, limit, .. } = &err else {
        panic!("{err}")
    };
    assert_eq!(*limit, 10 << 20);
    // The smallest low-memory plan (three checkpoint levels), not the 37 GiB of the full matrix.
    assert!(*needed > 10 << 20 && *needed < 200 << 20, "{needed}");
    let message = err.to_string();
    for needle in [
        "in low memory",
        "the full-matrix traceback would need 37.",
        "GiB",
        "band=",
        "fastdtw",
        "adaptive_dtw",
        "memory_limit",
        "10.0 MiB",
    ] {
        assert!(message.contains(needle), "{needle:?} not in {message}");
    }
    // The max_run and slope rules are guarded too.
    for rule in [
        StepRule::MaxRun(RunLimits::uniform(2, 200_000, 200_000)),
        StepRule::SlopeWeight {
            k: 2.0,
            mode: SlopeMode::Local,
        },
    ] {
        assert!(matches!(
            dtw_with(x.view(), x.view(), &window, &rule, &control),
            Err(StylewarpError::MemoryLimit { .. })
        ));
    }
}

#[test]
fn the_memory_limit_is_settable_per_call() {
    let mut rng = Rng(77);
    let (x, y) = (rng.series(300, 2), rng.series(200, 2));
    let window = Window::full(300, 200).unwrap();
    // 60 000 one-byte codes plus rows and copies: about 80 KB. Below the copies and rows alone: refused.
    let tiny = RunControl::default().memory_limit(20_000);
    let err = dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &tiny).unwrap_err();
    assert!(
        matches!(err, StylewarpError::MemoryLimit { limit: 20_000, .. }),
        "{err}"
    );
    let enough = RunControl::default().memory_limit(200_000);
    let a = dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &enough).unwrap();
    let want = naive(&x, &y, &window, &StepRule::Symmetric);
    assert!((a.cost - want).abs() <= 1e-9 * want);
    // 50 KB: too small for the codes of every cell, enough for the low-memory programme, same solution.
    let small = RunControl::default().memory_limit(50_000);
    let low = dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &small).unwrap();
    assert_eq!((low.path, low.cost.to_bits()), (a.path, a.cost.to_bits()));
    // A band of radius 5 fits the small budget.
    let band = Window::band(300, 200, 5).unwrap();
    let b = dtw_with(x.view(), y.view(), &band, &StepRule::Symmetric, &small).unwrap();
    assert!((b.cost - naive(&x, &y, &band, &StepRule::Symmetric)).abs() <= 1e-9 * b.cost);
}

#[test]
fn a_set_cancel_flag_interrupts() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let mut rng = Rng(5);
    let (x, y) = (rng.series(50, 2), rng.series(40, 2));
    let window = Window::full(50, 40).unwrap();
    let flag = AtomicBool::new(true);
    let control = RunControl::default().cancel(&flag);
    for rule in [
        StepRule::Symmetric,
        StepRule::MaxRun(RunLimits::uniform(2, 50, 40)),
    ] {
        assert_eq!(
            dtw_with(x.view(), y.view(), &window, &rule, &control),
            Err(StylewarpError::Interrupted)
        );
    }
    flag.store(false, Ordering::Relaxed);
    assert!(dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &control).is_ok());
    // Set from another thread while a large programme runs: it stops within a strip of rows.
    let (x, y) = (rng.series(4000, 3), rng.series(4000, 3));
    let window = Window::full(4000, 4000).unwrap();
    let start = std::time::Instant::now();
    let (result, stopped) = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(5));
            flag.store(true, Ordering::Relaxed);
        });
        let r = dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &control);
        (r, start.elapsed())
    });
    // A debug build needs seconds for the whole matrix; the flag is seen within a few rows of it.
    if let Err(e) = result {
        assert_eq!(e, StylewarpError::Interrupted);
        assert!(stopped.as_secs_f64() < 0.2, "{stopped:?}");
    }
}

#[test]
fn huge_max_run_at_32769_frames_equals_classic_dtw() {
    // max_run ≥ n is no constraint: the optimum is classic DTW's. Past 32 768 frames the unclamped limit
    // needed 33-bit codes (an "internal traceback error"); clamped to the band's width it needs a byte.
    for n in [32_767, 32_768, 32_769] {
        let mut rng = Rng(n as u64);
        let (x, y) = (rng.series(n, 1), rng.series(n, 1));
        let window = Window::band(n, n, 2).unwrap();
        let classic = dtw(x.view(), y.view(), &window, &StepRule::Symmetric).unwrap();
        let limited = dtw(
            x.view(),
            y.view(),
            &window,
            &StepRule::MaxRun(RunLimits::uniform(1_000_000, n, n)),
        )
        .unwrap();
        assert!(
            (limited.cost - classic.cost).abs() <= 1e-9 * classic.cost,
            "n={n}: {} vs {}",
            limited.cost,
            classic.cost
        );
        check_path(&limited, &window);
    }
    // Full windows whose clamped limits need 2- and 4-byte codes, against the naive classic DP.
    for (n, m) in [(3, 300), (300, 260)] {
        let mut rng = Rng((n * m) as u64);
        let (x, y) = (rng.series(n, 2), rng.series(m, 2));
        let window = Window::full(n, m).unwrap();
        let rule = StepRule::MaxRun(RunLimits::uniform(usize::MAX, n, m));
        let a = dtw(x.view(), y.view(), &window, &rule).unwrap();
        let want = naive(&x, &y, &window, &StepRule::Symmetric);
        assert!((a.cost - want).abs() <= 1e-9 * want, "{n}x{m}");
        check_path(&a, &window);
    }
}

#[test]
fn every_code_width_gives_the_same_programme() {
    // The 8-byte codes (33 to 53 bits) only arise for runs past 65 535 frames both ways; the same packing
    // on a small problem must give the one-byte programme's exact result.
    assert_eq!(
        [8, 9, 16, 17, 32, 33, 53, 54].map(code_width),
        [
            Some(1),
            Some(2),
            Some(2),
            Some(4),
            Some(4),
            Some(8),
            Some(8),
            None
        ]
    );
    let mut rng = Rng(99);
    let (x, y) = (rng.series(30, 2), rng.series(41, 2));
    let window = Window::band(30, 41, 4).unwrap();
    let limits = RunLimits::uniform(2, 30, 41);
    let (h, v) = clamp_limits(&window, &limits);
    let control = RunControl::default();
    let mut narrow = MaxRunRows::<u8>::new(h.clone(), v.clone(), &window).unwrap();
    let mut wide = MaxRunRows::<u64>::new(h, v, &window).unwrap();
    let a = run_below(
        x.view(),
        y.view(),
        LocalCost::PLAIN,
        &window,
        &mut narrow,
        &control,
        f64::INFINITY,
    )
    .unwrap()
    .unwrap();
    let b = run_below(
        x.view(),
        y.view(),
        LocalCost::PLAIN,
        &window,
        &mut wide,
        &control,
        f64::INFINITY,
    )
    .unwrap()
    .unwrap();
    assert_eq!((a.path, a.cost), (b.path, b.cost));
}

#[test]
#[allow(clippy::needless_range_loop)] // rows and columns indexed the plain way, as the definition reads
fn clamped_vertical_limits_follow_the_column_heights() {
    let mut rng = Rng(3);
    for _ in 0..200 {
        let (n, m) = (1 + rng.below(12), 1 + rng.below(12));
        let window = random_window(&mut rng, n, m);
        let (h, v) = clamp_limits(&window, &RunLimits::uniform(usize::MAX, n, m));
        for i in 0..n {
            let (lo, hi) = window.row(i);
            assert_eq!(h[i], hi - lo);
        }
        for j in 0..m {
            let height = (0..n).filter(|&i| window.contains(i, j)).count();
            assert_eq!(v[j], height - 1, "{window:?} column {j}");
        }
    }
}

#[test]
fn magnitudes_that_overflow_inside_are_computed_exactly() {
    let mut rng = Rng(11);
    let (x, y) = (rng.series(60, 3), rng.series(45, 3));
    let window = Window::band(60, 45, 6).unwrap();
    for rule in [
        StepRule::Symmetric,
        StepRule::MaxRun(RunLimits::uniform(2, 60, 45)),
        StepRule::SlopeWeight {
            k: 1.5,
            mode: SlopeMode::Local,
        },
    ] {
        let want = dtw(x.view(), y.view(), &window, &rule).unwrap();
        for factor in [1e160, 1e300, 1e-200, 1e-310] {
            let (xs, ys) = (x.mapv(|v| v * factor), y.mapv(|v| v * factor));
            let got = dtw(xs.view(), ys.view(), &window, &rule).unwrap();
            assert_eq!(got.path, want.path, "{factor:e} {rule:?}");
            let rel = (got.cost / factor - want.cost).abs() / want.cost;
            assert!(
                rel < 1e-12,
                "{factor:e} {rule:?}: {} vs {}",
                got.cost,
                want.cost
            );
        }
    }
    // A cost beyond the f64 range is named, not returned as inf.
    let x = ndarray::array![[1.7e308], [-1.7e308], [1.7e308]];
    let y = ndarray::array![[-1.7e308], [1.7e308]];
    let err = dtw(
        x.view(),
        y.view(),
        &Window::full(3, 2).unwrap(),
        &StepRule::Symmetric,
    )
    .unwrap_err();
    assert!(matches!(err, StylewarpError::Overflow(_)), "{err}");
    assert!(err.to_string().contains("largest f64"), "{err}");
}

#[test]
fn an_accumulated_weight_that_overflows_is_named() {
    // 3 frames against 2000: every path holds ~1997 times, and k = 10 compounds to 10^1997.
    let (x, y) = (Array2::<f64>::ones((3, 1)), Array2::<f64>::zeros((2000, 1)));
    let rule = StepRule::SlopeWeight {
        k: 10.0,
        mode: SlopeMode::Accumulated,
    };
    let err = dtw(x.view(), y.view(), &Window::full(3, 2000).unwrap(), &rule).unwrap_err();
    assert!(matches!(err, StylewarpError::Overflow(_)), "{err}");
    assert!(
        err.to_string().contains("slope_weight_mode=\"local\""),
        "{err}"
    );
}

/// Runs a one-state rule under `metric` on `backend` under `schedule` straight through the kernel.
#[allow(clippy::too_many_arguments)]
fn one_state(
    x: &Array2<f64>,
    y: &Array2<f64>,
    window: &Window,
    (rule, metric): (&StepRule, Metric),
    backend: lanes::Backend,
    schedule: kernel::Schedule,
    control: &RunControl,
) -> Result<Option<Solution>> {
    fn go<W: slope::Weighting>(
        weighting: W,
        (x, y, metric): (&Array2<f64>, &Array2<f64>, Metric),
        window: &Window,
        backend: lanes::Backend,
        schedule: kernel::Schedule,
        control: &RunControl,
    ) -> Result<Option<Solution>> {
        let mut rec = SlopeRows::on_backend(weighting, y.nrows(), backend)?;
        let cost = LocalCost { metric, scale: 1.0 };
        kernel::run_scheduled(
            x.view(),
            y.view(),
            cost,
            window,
            &mut rec,
            control,
            schedule,
            f64::INFINITY,
        )
    }
    let xy = (x, y, metric);
    match *rule {
        StepRule::Symmetric => go(Symmetric, xy, window, backend, schedule, control),
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Local,
        } => go(LocalSlope { k }, xy, window, backend, schedule, control),
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Accumulated,
        } => go(
            AccumulatedSlope { k },
            xy,
            window,
            backend,
            schedule,
            control,
        ),
        StepRule::MaxRun(_) | StepRule::Jump(_) => unreachable!(),
    }
}

/// Under both metrics, every backend the CPU has (portable, AVX2, AVX-512 on this kind of machine) and every schedule (serial,
/// wavefronts of 2 and 3 workers synchronising every 1 to 40 columns or every 256) give the same path and the same cost and distance bits, and the cost is
/// exactly the naive full-matrix DP's (the kernel adds and compares in the same order). Inputs include
/// integer-valued series (many exact ties, so the tie rules are exercised), strips of fewer than 8 rows,
/// odd sizes, full, banded and irregular windows.
#[test]
fn every_backend_and_schedule_gives_the_same_bits() {
    use kernel::Schedule;
    let backends = lanes::Backend::available();
    assert_eq!(backends[0], lanes::Backend::Portable);
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let control = RunControl::default();
    for case in 0..160 {
        let (n, m) = if case % 4 == 0 {
            (1 + rng.below(9), 1 + rng.below(40))
        } else {
            (1 + rng.below(70), 1 + rng.below(70))
        };
        let d = 1 + rng.below(if case % 5 == 0 { 11 } else { 4 });
        let (mut x, mut y) = (rng.series(n, d), rng.series(m, d));
        if case % 2 == 0 {
            x.mapv_inplace(|v| (v * 3.0).round());
            y.mapv_inplace(|v| (v * 3.0).round());
        }
        let window = match case % 3 {
            // Open ends on some full windows: row 0 seeded everywhere, whichever worker takes strip 0.
            0 => Window::full(n, m).unwrap().with_ends(crate::Ends {
                begin: case % 4 == 0,
                end: case % 8 == 0,
            }),
            1 => Window::band(n, m, Window::min_connected_band(n, m) + rng.below(6)).unwrap(),
            _ => random_window(&mut rng, n, m),
        };
        let k = if case % 2 == 0 {
            2.0
        } else {
            1.0 + 2.0 * rng.next()
        };
        let rules = one_state_rules(k);
        for (rule, metric) in rules
            .iter()
            .flat_map(|r| Metric::ALL.map(|m| (r.clone(), m)))
        {
            let reference = one_state(
                &x,
                &y,
                &window,
                (&rule, metric),
                backends[0],
                Schedule::Serial,
                &control,
            )
            .unwrap()
            .unwrap();
            // (Open ends are checked against brute force in `open_end_tests`; here they only have to agree
            // across backends and schedules.)
            if window.ends() == crate::Ends::default() {
                let want = naive_of(&x, &y, &window, &rule, metric);
                assert_eq!(
                    reference.cost.to_bits(),
                    want.to_bits(),
                    "{rule:?} {metric} {n}x{m}x{d} vs naive"
                );
                check_path(
                    &Alignment {
                        path: reference.path.clone(),
                        cost: reference.cost,
                        distance: reference.distance,
                    },
                    &window,
                );
            }
            for &backend in &backends {
                for schedule in [
                    Schedule::Serial,
                    Schedule::Wavefront {
                        workers: 2,
                        block: 1 + rng.below(12),
                    },
                    Schedule::Wavefront {
                        workers: 3,
                        block: 1 + rng.below(40),
                    },
                    Schedule::Wavefront {
                        workers: 2,
                        block: 256,
                    },
                    Schedule::Impatient {
                        workers: 3,
                        block: 1 + rng.below(8),
                    },
                ] {
                    let got = one_state(
                        &x,
                        &y,
                        &window,
                        (&rule, metric),
                        backend,
                        schedule,
                        &control,
                    )
                    .unwrap()
                    .unwrap();
                    let what = format!("{rule:?} {metric} {n}x{m}x{d} {backend:?} {schedule:?}");
                    assert_eq!(got.path, reference.path, "{what}");
                    assert_eq!(got.cost.to_bits(), reference.cost.to_bits(), "{what}");
                    assert_eq!(
                        got.distance.to_bits(),
                        reference.distance.to_bits(),
                        "{what}"
                    );
                }
            }
        }
    }
}

/// The automatic schedule runs a large programme as a wavefront (on the global pool) and it equals the
/// serial portable run; inside `serially` and on a rayon worker thread it stays serial (and equal).
#[test]
fn a_large_programme_runs_as_a_wavefront_with_the_serial_result() {
    use kernel::Schedule;
    let mut rng = Rng(77);
    let (n, m) = (611, 529);
    assert!(n * m >= kernel::PARALLEL_CELLS);
    let (x, y) = (rng.series(n, 3), rng.series(m, 3));
    let control = RunControl::default();
    for window in [
        Window::full(n, m).unwrap(),
        Window::band(n, m, 200).unwrap(),
    ] {
        let serial = one_state(
            &x,
            &y,
            &window,
            (&StepRule::Symmetric, Metric::Euclidean),
            lanes::Backend::Portable,
            Schedule::Serial,
            &control,
        )
        .unwrap()
        .unwrap();
        let auto = dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &control).unwrap();
        assert_eq!(auto.path, serial.path);
        assert_eq!(auto.cost.to_bits(), serial.cost.to_bits());
        let in_serially =
            serially(|| dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &control))
                .unwrap();
        assert_eq!(in_serially, auto);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let nested = pool
            .install(|| dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &control))
            .unwrap();
        assert_eq!(nested, auto);
    }
}

/// A one-state recurrence that logs which worker computed each strip (by its first row) and holds the strip
/// starting at row `hold.0` back for `hold.1` before computing it (a descheduled worker, made on purpose).
struct Observed<W: slope::Weighting> {
    inner: SlopeRows<W>,
    worker: usize,
    workers: Arc<AtomicUsize>,
    log: Arc<Mutex<Vec<(usize, usize)>>>,
    hold: (usize, Duration),
}

impl<W: slope::Weighting> kernel::Recurrence for Observed<W> {
    type Code = u8;
    type Selector = ();
    const STRIP: usize = <SlopeRows<W> as kernel::Recurrence>::STRIP;
    fn row(&mut self, span: kernel::RowSpan, delta: &[f64], codes: &mut [u8]) {
        self.inner.row(span, delta, codes)
    }
    fn strip(
        &mut self,
        spans: &[kernel::RowSpan],
        pair: &SeriesPair,
        delta: &mut [f64],
        codes: &mut [u8],
    ) {
        self.inner.strip(spans, pair, delta, codes)
    }
    fn link_width(&self) -> usize {
        self.inner.link_width()
    }
    fn fork(&self) -> Result<Self> {
        Ok(Observed {
            inner: self.inner.fork()?,
            worker: self.workers.fetch_add(1, Ordering::Relaxed),
            workers: self.workers.clone(),
            log: self.log.clone(),
            hold: self.hold,
        })
    }
    fn strip_linked(
        &mut self,
        spans: &[kernel::RowSpan],
        pair: &SeriesPair,
        codes: &mut [u8],
        link: &kernel::Link,
    ) -> Result<()> {
        if spans[0].i == self.hold.0 {
            std::thread::sleep(self.hold.1);
        }
        self.log.lock().unwrap().push((spans[0].i, self.worker));
        self.inner.strip_linked(spans, pair, codes, link)
    }
    fn adopt_last_row(&mut self, link: &kernel::Link) {
        self.inner.adopt_last_row(link)
    }
    fn seed_link(&self, link: &kernel::Link) -> Result<()> {
        self.inner.seed_link(link)
    }
    fn set_open_begin(&mut self, open: bool) {
        self.inner.set_open_begin(open)
    }
    fn final_cost(&self, j: usize) -> f64 {
        self.inner.final_cost(j)
    }
    fn row_min(&self, span: kernel::RowSpan) -> f64 {
        self.inner.row_min(span)
    }
    fn end_selector(&self) {}
    fn back(&self, selector: (), code: u8) -> (kernel::Step, ()) {
        self.inner.back(selector, code)
    }
    fn state_len(&self, w: usize) -> usize {
        self.inner.state_len(w)
    }
    fn save_state(&self, lo: usize, hi: usize, out: &mut [f64]) {
        self.inner.save_state(lo, hi, out)
    }
    fn restore_state(&mut self, saved: Option<(usize, usize, &[f64])>) {
        self.inner.restore_state(saved)
    }
}

/// A worker held back on one strip (far longer than the patience) is found late by the worker waiting for
/// it, retires after that strip, and the other worker computes every later strip alone; the result keeps
/// the serial run's bits. Also with three workers (one retires, two go on) and on a banded window.
#[test]
fn a_late_worker_retires_and_the_others_finish_with_the_serial_result() {
    let mut rng = Rng(0x1a7e);
    let (n, m) = (203, 157);
    let (x, y) = (rng.series(n, 4), rng.series(m, 4));
    let cost = LocalCost {
        metric: Metric::Euclidean,
        scale: 1.0,
    };
    let control = RunControl::default();
    let held_row = 8 * 9;
    for (count, window) in [
        (2, Window::full(n, m).unwrap()),
        (3, Window::full(n, m).unwrap()),
        (2, Window::band(n, m, 30).unwrap()),
    ] {
        let mut plain = SlopeRows::on_backend(Symmetric, m, lanes::Backend::selected()).unwrap();
        let serial = kernel::run_scheduled(
            x.view(),
            y.view(),
            cost,
            &window,
            &mut plain,
            &control,
            kernel::Schedule::Serial,
            f64::INFINITY,
        )
        .unwrap()
        .unwrap();
        let log = Arc::new(Mutex::new(Vec::new()));
        let mut rec = Observed {
            inner: SlopeRows::on_backend(Symmetric, m, lanes::Backend::selected()).unwrap(),
            worker: 0,
            workers: Arc::new(AtomicUsize::new(1)),
            log: log.clone(),
            hold: (held_row, Duration::from_millis(300)),
        };
        let workers = kernel::Workers {
            count,
            block: 16,
            late: Duration::from_millis(20),
        };
        let got = kernel::with_wavefront(workers, || {
            kernel::run_below(
                x.view(),
                y.view(),
                cost,
                &window,
                &mut rec,
                &control,
                f64::INFINITY,
            )
        })
        .unwrap()
        .unwrap();
        assert_eq!(got.path, serial.path);
        assert_eq!(got.cost.to_bits(), serial.cost.to_bits());
        assert_eq!(got.distance.to_bits(), serial.distance.to_bits());
        let log = log.lock().unwrap();
        let mut strips: Vec<usize> = log.iter().map(|&(row, _)| row).collect();
        strips.sort_unstable();
        assert_eq!(
            strips,
            (0..n).step_by(8).collect::<Vec<_>>(),
            "{count} workers"
        );
        let holder = log.iter().find(|&&(row, _)| row == held_row).unwrap().1;
        let after: Vec<usize> = log
            .iter()
            .filter(|&&(row, _)| row > held_row)
            .map(|&(_, w)| w)
            .collect();
        assert!(!after.contains(&holder), "{count} workers: {log:?}");
        let others: BTreeSet<usize> = after.into_iter().collect();
        assert_eq!(others.len(), count - 1, "{count} workers: {log:?}");
    }
}

/// A wavefront whose cancel flag is set stops with `Interrupted`, whichever worker sees it first.
#[test]
fn a_cancelled_wavefront_is_interrupted() {
    use std::sync::atomic::AtomicBool;
    let mut rng = Rng(9);
    let (x, y) = (rng.series(300, 2), rng.series(200, 2));
    let window = Window::full(300, 200).unwrap();
    let flag = AtomicBool::new(true);
    let control = RunControl::default().cancel(&flag);
    for workers in [2, 3] {
        let got = one_state(
            &x,
            &y,
            &window,
            (&StepRule::Symmetric, Metric::Euclidean),
            lanes::Backend::selected(),
            kernel::Schedule::Wavefront { workers, block: 16 },
            &control,
        );
        assert!(matches!(got, Err(StylewarpError::Interrupted)));
    }
}

#[test]
fn overflow_scale_picks_the_power_of_two_of_the_largest_magnitude() {
    // The reference: the plain maximum of |v| and the documented rule.
    let reference = |values: &[f64]| {
        let max_abs = values.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let exponent = if max_abs == 0.0 {
            0
        } else {
            max_abs.log2().floor() as i32
        };
        if exponent > 400 {
            2f64.powi(400 - exponent)
        } else if exponent < -400 {
            2f64.powi(-400 - exponent)
        } else {
            1.0
        }
    };
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    for case in 0..2000 {
        let values: Vec<f64> = (0..7)
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let v = f64::from_bits(seed & !(0x7ff << 52) | ((seed % 2047) << 52));
                if case % 5 == 0 {
                    v * 1e-300 * 1e-20
                } else {
                    v
                }
            })
            .collect();
        let x = ndarray::Array2::from_shape_vec((3, 1), values[..3].to_vec()).unwrap();
        let y = ndarray::Array2::from_shape_vec(
            (2, 2),
            values[3..].iter().copied().chain([0.0]).take(4).collect(),
        )
        .unwrap();
        let all: Vec<f64> = x.iter().chain(y.iter()).copied().collect();
        assert_eq!(
            crate::dtw::overflow_scale(x.view(), y.view()),
            reference(&all),
            "{all:?}"
        );
    }
    let tiny = ndarray::array![[5e-324, -1e-320]];
    assert_eq!(
        crate::dtw::overflow_scale(tiny.view(), tiny.view()),
        reference(&[1e-320])
    );
}

/// The `max_run` programme on skewed strips (every backend the CPU has) gives the row passes' path, cost and
/// distance bits: limits of 0–4 (uniform, per row and column, below and at the strip's state count), limits
/// above 4 in some rows (strips of either kind one after the other), integer-valued series (exact ties),
/// open ends, strips of fewer than 8 rows, full, banded and irregular windows, 1 to 10 features.
#[test]
fn skewed_max_run_strips_give_the_row_passes_bits() {
    let control = RunControl::default();
    let mut rng = Rng(0x0dd_5eed_2026);
    let mut skewed_strips = 0;
    for case in 0..300 {
        let (n, m) = (1 + rng.below(60), 1 + rng.below(60));
        let d = 1 + rng.below(if case % 5 == 0 { 10 } else { 4 });
        let (mut x, mut y) = (rng.series(n, d), rng.series(m, d));
        if case % 2 == 0 {
            x.mapv_inplace(|v| (v * 3.0).round());
            y.mapv_inplace(|v| (v * 3.0).round());
        }
        let window = match case % 4 {
            0 => Window::full(n, m).unwrap().with_ends(crate::Ends {
                begin: case % 8 == 0,
                end: case % 12 == 0,
            }),
            1 => Window::band(n, m, Window::min_connected_band(n, m) + rng.below(6)).unwrap(),
            _ => random_window(&mut rng, n, m),
        };
        let spread = [3, 5, 3, 8][case % 4];
        let limits = if case % 3 == 0 {
            RunLimits::uniform(1 + rng.below(4), n, m)
        } else {
            RunLimits {
                horizontal: (0..n).map(|_| rng.below(spread)).collect(),
                vertical: (0..m).map(|_| rng.below(spread)).collect(),
            }
        };
        let (h, v) = clamp_limits(&window, &limits);
        let run = |backend: Option<lanes::Backend>| {
            let mut rows = MaxRunRows::<u8>::new(h.clone(), v.clone(), &window)
                .unwrap()
                .with_strips(&window, backend);
            run_below(
                x.view(),
                y.view(),
                LocalCost::PLAIN,
                &window,
                &mut rows,
                &control,
                f64::INFINITY,
            )
            .unwrap()
        };
        let reference = run(None);
        for backend in lanes::Backend::available() {
            let got = run(Some(backend));
            let what = format!("{n}x{m}x{d} {backend:?} {limits:?}");
            match (&got, &reference) {
                (Some(got), Some(want)) => {
                    assert_eq!(got.path, want.path, "{what}");
                    assert_eq!(got.cost.to_bits(), want.cost.to_bits(), "{what}");
                    assert_eq!(got.distance.to_bits(), want.distance.to_bits(), "{what}");
                }
                (None, None) => {}
                _ => panic!("feasibility differs: {what}"),
            }
        }
        // How many of this case's strips the skewed kernel takes.
        let rows = MaxRunRows::<u8>::new(h.clone(), v.clone(), &window).unwrap();
        skewed_strips += (0..n)
            .step_by(8)
            .filter(|&first| {
                let spans: Vec<_> = (first..(first + 8).min(n))
                    .map(|i| kernel::RowSpan {
                        i,
                        lo: window.row(i).0,
                        hi: window.row(i).1,
                        prev: i.checked_sub(1).map(|p| window.row(p)),
                    })
                    .collect();
                rows.strip_states(&spans).is_some()
            })
            .count();
    }
    assert!(skewed_strips > 200, "{skewed_strips}");
}

/// Under the squared metric every rule gives the naive references' cost (the full-matrix DP, bit for bit,
/// for the one-state rules; path enumeration for `max_run`); the cost is the sum of the squared distances
/// along the path and the distance the sum of the Euclidean ones.
#[test]
fn sqeuclidean_matches_the_naive_references_for_every_rule() {
    let mut rng = Rng(0x5a5a_0f0f_1234_8765);
    let control = RunControl::default();
    let sq = Metric::SqEuclidean;
    for case in 0..300 {
        let (n, m, d) = (1 + rng.below(12), 1 + rng.below(12), 1 + rng.below(10));
        let (mut x, mut y) = (rng.series(n, d), rng.series(m, d));
        if case % 2 == 0 {
            x.mapv_inplace(|v| (v * 3.0).round());
            y.mapv_inplace(|v| (v * 3.0).round());
        }
        let window = random_window(&mut rng, n, m);
        let (euclidean, squared) = (delta(&x, &y), delta_of(&x, &y, sq));
        for rule in one_state_rules(1.0 + rng.next()) {
            let a = dtw_with_metric(x.view(), y.view(), &window, &rule, sq, &control).unwrap();
            let want = naive_of(&x, &y, &window, &rule, sq);
            assert_eq!(a.cost.to_bits(), want.to_bits(), "{rule:?} {n}x{m}x{d}");
            check_path(&a, &window);
            let plain: f64 = a.path.iter().map(|&(i, j)| euclidean[[i, j]]).sum();
            assert!((a.distance - plain).abs() <= 1e-12 * plain.max(1.0));
            if rule == StepRule::Symmetric {
                let along: f64 = a.path.iter().map(|&(i, j)| squared[[i, j]]).sum();
                assert!((a.cost - along).abs() <= 1e-12 * along.max(1.0));
            }
        }
        if n <= 7 && m <= 7 {
            let l = rng.below(4);
            let rule = StepRule::MaxRun(RunLimits::uniform(l, n, m));
            let want = enumerate_max_run(&squared, l, &window);
            match dtw_with_metric(x.view(), y.view(), &window, &rule, sq, &control) {
                Ok(a) => {
                    assert!((a.cost - want).abs() <= 1e-12 * want.max(1.0), "L={l}");
                    check_path(&a, &window);
                    assert!(a.longest_run() <= l);
                }
                Err(StylewarpError::Infeasible(_)) => assert!(want.is_infinite()),
                Err(e) => panic!("{e}"),
            }
        }
    }
}

/// tslearn's `dtw_path` traceback over the full matrix: from `(n−1, m−1)`, the first minimum of the
/// accumulated costs of the diagonal, upper and left neighbours (along row 0 or column 0, the only one).
fn tslearn_path(x: &Array2<f64>, y: &Array2<f64>) -> Vec<(usize, usize)> {
    let dl = delta_of(x, y, Metric::SqEuclidean);
    let (n, m) = dl.dim();
    let mut g = Array2::from_elem((n + 1, m + 1), f64::INFINITY);
    g[[0, 0]] = 0.0;
    for i in 0..n {
        for j in 0..m {
            g[[i + 1, j + 1]] = dl[[i, j]] + g[[i, j + 1]].min(g[[i + 1, j]]).min(g[[i, j]]);
        }
    }
    let (mut i, mut j) = (n - 1, m - 1);
    let mut path = vec![(i, j)];
    while (i, j) != (0, 0) {
        (i, j) = if i == 0 {
            (0, j - 1)
        } else if j == 0 {
            (i - 1, 0)
        } else {
            let (diag, up, left) = (g[[i, j]], g[[i, j + 1]], g[[i + 1, j]]);
            if diag <= up && diag <= left {
                (i - 1, j - 1)
            } else if up <= left {
                (i - 1, j)
            } else {
                (i, j - 1)
            }
        };
        path.push((i, j));
    }
    path.reverse();
    path
}

/// Ties: on small integers (sums computed exactly, many equal-cost paths) the squared metric's path is
/// tslearn's, whose traceback prefers the diagonal, then the vertical step, then the horizontal one.
#[test]
fn sqeuclidean_ties_are_broken_as_tslearn_does() {
    let mut rng = Rng(0x7165_0000_aaaa_5555);
    let mut differing = 0;
    for case in 0..400 {
        let (n, m, d) = (1 + rng.below(30), 1 + rng.below(30), 1 + rng.below(3));
        let levels = if case % 2 == 0 { 1.0 } else { 3.0 };
        let (x, y) = (rng.series(n, d), rng.series(m, d));
        let (x, y) = (
            x.mapv(|v| (v * levels).round()),
            y.mapv(|v| (v * levels).round()),
        );
        let window = Window::full(n, m).unwrap();
        let a = dtw_with_metric(
            x.view(),
            y.view(),
            &window,
            &StepRule::Symmetric,
            Metric::SqEuclidean,
            &RunControl::default(),
        )
        .unwrap();
        let want = tslearn_path(&x, &y);
        assert_eq!(a.path, want, "{n}x{m}x{d}");
        // (The Euclidean path often differs: its roots are inexact and its objective is another.)
        let e = dtw(x.view(), y.view(), &window, &StepRule::Symmetric).unwrap();
        differing += usize::from(e.path != want);
    }
    assert!(differing > 0, "the metrics should not always agree");
}

/// Inputs scaled against overflow: squared costs are rescaled by the square of the power of two (exactly,
/// jump penalty included), distances by the power itself; a squared cost beyond the f64 range is an error.
#[test]
fn sqeuclidean_costs_are_rescaled_by_the_square_of_the_scale() {
    let mut rng = Rng(31);
    let (x, y) = (rng.series(40, 3), rng.series(33, 3));
    let window = Window::full(40, 33).unwrap();
    let control = RunControl::default();
    let jump = StepRule::Jump(JumpRule {
        boundaries: vec![0, 11, 22, 33],
        penalty: 0.75,
        slope_weight: 1.0,
    });
    for rule in [StepRule::Symmetric, jump] {
        let run = |x: &Array2<f64>, y: &Array2<f64>, rule: &StepRule| {
            dtw_with_metric(
                x.view(),
                y.view(),
                &window,
                rule,
                Metric::SqEuclidean,
                &control,
            )
        };
        let plain = run(&x, &y, &rule).unwrap();
        for power in [450, -450] {
            let f = 2f64.powi(power);
            let scaled_rule = match &rule {
                StepRule::Jump(j) => StepRule::Jump(JumpRule {
                    penalty: j.penalty * f * f,
                    ..j.clone()
                }),
                other => other.clone(),
            };
            let big = run(&x.mapv(|v| v * f), &y.mapv(|v| v * f), &scaled_rule).unwrap();
            assert_eq!(big.path, plain.path, "2^{power} {rule:?}");
            assert_eq!(big.cost, plain.cost * f * f, "2^{power} {rule:?}");
            assert_eq!(big.distance, plain.distance * f, "2^{power} {rule:?}");
        }
    }
    // Magnitudes whose scale squared leaves the f64 range, in both memory plans: the squared cost of
    // 2^950-sized inputs is an overflow named as such, that of 2^-950-sized ones rounds to 0 (the path and
    // the Euclidean distance are exact).
    let plain = dtw_with_metric(
        x.view(),
        y.view(),
        &window,
        &StepRule::Symmetric,
        Metric::SqEuclidean,
        &control,
    )
    .unwrap();
    let sq = (&StepRule::Symmetric, Metric::SqEuclidean);
    for strides in [None, Some(&[8usize][..])] {
        let f = 2f64.powi(950);
        let (xb, yb) = (x.mapv(|v| v * f), y.mapv(|v| v * f));
        let err = align(xb.view(), yb.view(), &window, sq, &control, strides).unwrap_err();
        assert!(matches!(err, StylewarpError::Overflow(_)), "{err}");
        assert!(err.to_string().contains("divide both series"), "{err}");
        let f = 2f64.powi(-950);
        let (xt, yt) = (x.mapv(|v| v * f), y.mapv(|v| v * f));
        let tiny = align(xt.view(), yt.view(), &window, sq, &control, strides).unwrap();
        assert_eq!(tiny.path, plain.path);
        assert_eq!(tiny.cost, 0.0);
        assert_eq!(tiny.distance, plain.distance * f);
    }
    let f = 2f64.powi(515);
    let err = run_overflowing(&x.mapv(|v| v * f), &y.mapv(|v| v * f));
    assert!(matches!(err, StylewarpError::Overflow(_)), "{err}");
    // The Euclidean cost of the same inputs is finite.
    assert!(dtw(
        x.mapv(|v| v * f).view(),
        y.mapv(|v| v * f).view(),
        &window,
        &StepRule::Symmetric
    )
    .is_ok());

    fn run_overflowing(x: &Array2<f64>, y: &Array2<f64>) -> StylewarpError {
        let window = Window::full(x.nrows(), y.nrows()).unwrap();
        let (rule, control) = (StepRule::Symmetric, RunControl::default());
        dtw_with_metric(
            x.view(),
            y.view(),
            &window,
            &rule,
            Metric::SqEuclidean,
            &control,
        )
        .unwrap_err()
    }
}
