//! The low-memory programme against the full-matrix one: the same path (ties included) and the same cost
//! bits, for every rule, window and plan depth; and the planner's choices.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use ndarray::Array2;

use super::{plan, Footprint, MAX_LEVELS};
use crate::dtw::kernel::{with_wavefront, Workers};
use crate::dtw::{align, dtw_with, dtw_with_metric, Metric, RunLimits, SlopeMode, StepRule};
use crate::{Ends, RunControl, StylewarpError, Window};

/// Deterministic xorshift generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, k: usize) -> usize {
        (self.next() % k as u64) as usize
    }
    /// Small integers: many equal distances, so many paths of equal cost (ties in every minimum).
    fn integers(&mut self, n: usize, d: usize) -> Array2<f64> {
        Array2::from_shape_fn((n, d), |_| self.below(3) as f64)
    }
    fn reals(&mut self, n: usize, d: usize) -> Array2<f64> {
        Array2::from_shape_fn((n, d), |_| (self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Series of `n` and `m` frames: 2-D small integers (ties) or 3-D reals.
    fn pair(&mut self, n: usize, m: usize, integers: bool) -> (Array2<f64>, Array2<f64>) {
        if integers {
            (self.integers(n, 2), self.integers(m, 2))
        } else {
            (self.reals(n, 3), self.reals(m, 3))
        }
    }
}

/// A random monotone connected window covering both corners.
fn random_window(rng: &mut Rng, n: usize, m: usize) -> Window {
    let band = Window::band(n, m, Window::min_connected_band(n, m) + rng.below(4)).unwrap();
    let lo: Vec<usize> = band
        .lo()
        .iter()
        .map(|&l| l.saturating_sub(rng.below(3)))
        .collect();
    let mut lo_mono = lo.clone();
    for i in 1..n {
        lo_mono[i] = lo_mono[i].max(lo_mono[i - 1]);
    }
    lo_mono[0] = 0;
    let mut hi: Vec<usize> = band
        .hi()
        .iter()
        .map(|&h| (h + rng.below(3)).min(m - 1))
        .collect();
    for i in 1..n {
        hi[i] = hi[i].max(hi[i - 1]);
    }
    hi[n - 1] = m - 1;
    Window::from_ranges(lo_mono, hi, m).unwrap()
}

/// Per-row and per-column run limits of 1–4 (a zero would often make the problem infeasible).
fn mixed_limits(rng: &mut Rng, n: usize, m: usize) -> RunLimits {
    RunLimits {
        horizontal: (0..n).map(|_| 1 + rng.below(4)).collect(),
        vertical: (0..m).map(|_| 1 + rng.below(4)).collect(),
    }
}

fn rules(rng: &mut Rng, n: usize, m: usize) -> Vec<StepRule> {
    vec![
        StepRule::Symmetric,
        StepRule::SlopeWeight {
            k: 2.0,
            mode: SlopeMode::Local,
        },
        StepRule::SlopeWeight {
            k: 1.5,
            mode: SlopeMode::Accumulated,
        },
        StepRule::MaxRun(RunLimits::uniform(2, n, m)),
        StepRule::MaxRun(RunLimits::uniform(5, n, m)),
        StepRule::MaxRun(mixed_limits(rng, n, m)),
    ]
}

/// The full-matrix result against the low-memory one with each plan: path equal, cost and distance bits
/// equal (or both infeasible).
fn assert_same(
    x: &Array2<f64>,
    y: &Array2<f64>,
    window: &Window,
    rule: &StepRule,
    plans: &[&[usize]],
) {
    assert_same_on(x, y, window, rule, plans, None);
}

/// [`assert_same`] with every pass of the low-memory programme run as a wavefront of `workers` when given
/// (the full-matrix programme stays serial).
fn assert_same_on(
    x: &Array2<f64>,
    y: &Array2<f64>,
    window: &Window,
    rule: &StepRule,
    plans: &[&[usize]],
    workers: Option<Workers>,
) {
    let control = RunControl::default();
    for metric in Metric::ALL {
        assert_same_metric(x, y, window, (rule, metric), plans, workers, &control);
    }
}

/// [`assert_same_on`] under one metric.
fn assert_same_metric(
    x: &Array2<f64>,
    y: &Array2<f64>,
    window: &Window,
    (rule, metric): (&StepRule, Metric),
    plans: &[&[usize]],
    workers: Option<Workers>,
    control: &RunControl,
) {
    let full = dtw_with_metric(x.view(), y.view(), window, rule, metric, control);
    for strides in plans {
        let run = || {
            align(
                x.view(),
                y.view(),
                window,
                (rule, metric),
                control,
                Some(strides),
            )
        };
        let low = match workers {
            Some(workers) => with_wavefront(workers, run),
            None => run(),
        };
        match (&full, &low) {
            (Ok(a), Ok(b)) => {
                assert_eq!(
                    a.path,
                    b.path,
                    "{rule:?} {metric} {strides:?} {}×{}",
                    x.nrows(),
                    y.nrows()
                );
                assert_eq!(
                    a.cost.to_bits(),
                    b.cost.to_bits(),
                    "{rule:?} {metric} {strides:?}"
                );
                assert_eq!(
                    a.distance.to_bits(),
                    b.distance.to_bits(),
                    "{rule:?} {metric} {strides:?}"
                );
            }
            (Err(StylewarpError::Infeasible(_)), Err(StylewarpError::Infeasible(_))) => {}
            _ => panic!("{rule:?} {metric} {strides:?}: {full:?} vs {low:?}"),
        }
    }
}

/// Plans of one, two and three levels, strides that divide the rows and that do not, and a stride of one
/// strip (segments narrower than the kernel's strips are impossible: strides are multiples of it).
const PLANS: [&[usize]; 6] = [&[8], &[16], &[24], &[32, 8], &[48, 16], &[64, 32, 8]];

#[test]
fn every_rule_gives_the_full_matrix_path_and_cost_bits() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    // Odd sizes, squares, one row or column short of a strip, and more rows than columns.
    for &(n, m) in &[
        (37, 53),
        (53, 37),
        (64, 64),
        (65, 63),
        (9, 120),
        (120, 9),
        (101, 77),
    ] {
        for inputs in 0..2 {
            let (x, y) = rng.pair(n, m, inputs == 0);
            let open = |begin, end| Window::full(n, m).unwrap().with_ends(Ends { begin, end });
            let windows = [
                Window::full(n, m).unwrap(),
                Window::band(n, m, 3.max(Window::min_connected_band(n, m))).unwrap(),
                random_window(&mut rng, n, m),
                open(true, false),
                open(false, true),
                open(true, true),
            ];
            for window in &windows {
                for rule in rules(&mut rng, n, m) {
                    assert_same(&x, &y, window, &rule, &PLANS);
                }
            }
        }
    }
}

#[test]
fn parallel_passes_give_the_serial_solution() {
    // Every pass as a wavefront of 2 or 3 workers handing over every few columns (a real pass is parallel
    // only above `PARALLEL_CELLS`): restored checkpoints seed the first strip, the checkpoints are saved by
    // whichever worker ends a strip, and the traceback's segments are written by several workers.
    let mut rng = Rng(0x5eed_1234);
    let patient = Duration::from_micros(200);
    let pools = [
        Workers {
            count: 2,
            block: 1,
            late: patient,
        },
        Workers {
            count: 2,
            block: 7,
            late: patient,
        },
        Workers {
            count: 3,
            block: 40,
            late: patient,
        },
        // No patience: workers retire whenever a hand-over takes longer than the spin rounds.
        Workers {
            count: 3,
            block: 3,
            late: Duration::ZERO,
        },
    ];
    for &(n, m) in &[(37, 53), (64, 64), (101, 77), (120, 9), (9, 120)] {
        for inputs in 0..2 {
            let (x, y) = rng.pair(n, m, inputs == 0);
            let open = |begin, end| Window::full(n, m).unwrap().with_ends(Ends { begin, end });
            let windows = [
                Window::full(n, m).unwrap(),
                random_window(&mut rng, n, m),
                open(true, false),
                open(true, true),
            ];
            for window in &windows {
                for rule in rules(&mut rng, n, m).iter().take(3) {
                    for workers in pools {
                        assert_same_on(&x, &y, window, rule, &PLANS, Some(workers));
                    }
                }
            }
        }
    }
}

#[test]
fn ties_go_the_same_way_on_constant_and_repeated_inputs() {
    // Every path has the same cost on equal series of zeros; on a repeated pattern many do.
    let zeros = Array2::<f64>::zeros((45, 1));
    let zeros_y = Array2::<f64>::zeros((70, 1));
    let pattern = Array2::from_shape_fn((90, 1), |(i, _)| (i % 3) as f64);
    let pattern_y = Array2::from_shape_fn((75, 1), |(i, _)| (i % 5 % 3) as f64);
    for (x, y) in [(&zeros, &zeros_y), (&pattern, &pattern_y)] {
        let (n, m) = (x.nrows(), y.nrows());
        let mut rng = Rng(5);
        for window in [Window::full(n, m).unwrap(), Window::band(n, m, 6).unwrap()] {
            for rule in rules(&mut rng, n, m) {
                assert_same(x, y, &window, &rule, &PLANS);
            }
        }
    }
}

#[test]
fn a_window_narrower_than_the_segments() {
    // Band radius 1 (3 cells a row) under segments of 64 and 40 rows.
    let mut rng = Rng(11);
    let (x, y) = (rng.integers(301, 2), rng.integers(299, 2));
    let window = Window::band(301, 299, 1).unwrap();
    for rule in rules(&mut rng, 301, 299) {
        assert_same(&x, &y, &window, &rule, &[&[64], &[40], &[120, 40, 8]]);
    }
}

#[test]
fn a_small_memory_limit_switches_to_the_low_memory_programme() {
    let mut rng = Rng(3);
    let (n, m) = (1000, 990);
    let (x, y) = (rng.integers(n, 3), rng.integers(m, 3));
    let window = Window::full(n, m).unwrap();
    for rule in rules(&mut rng, n, m) {
        // Far below the smallest plan: refused, naming both needs.
        let tiny = RunControl::default().memory_limit(20_000);
        let err = dtw_with(x.view(), y.view(), &window, &rule, &tiny).unwrap_err();
        let StylewarpError::MemoryLimit { needed, limit, .. } = &err else {
            panic!("{err}")
        };
        assert_eq!(*limit, 20_000);
        // The full traceback needs at least a byte per cell (plus the rows); the low-memory programme less.
        assert!(*needed > 20_000 && *needed < n * m, "{needed}");
        let message = err.to_string();
        assert!(message.contains("in low memory"), "{message}");
        assert!(
            message.contains("the full-matrix traceback would need"),
            "{message}"
        );
        // Exactly the smallest plan's bytes: it runs, and gives the full-matrix solution.
        let low = dtw_with(
            x.view(),
            y.view(),
            &window,
            &rule,
            &RunControl::default().memory_limit(*needed),
        )
        .unwrap();
        let full = dtw_with(x.view(), y.view(), &window, &rule, &RunControl::default()).unwrap();
        assert_eq!(full.path, low.path, "{rule:?}");
        assert_eq!(full.cost.to_bits(), low.cost.to_bits(), "{rule:?}");
    }
}

#[test]
fn the_low_memory_programme_reads_the_cancel_flag() {
    use std::sync::atomic::Ordering;
    let mut rng = Rng(9);
    // Long enough that the flag is set mid-run in either profile: 9 M cells (seconds in a debug build),
    // 144 M in a release build (about a second), neither fitting its budget, so the low-memory programme runs.
    let (n, limit) = if cfg!(debug_assertions) {
        (3000, 2 << 20)
    } else {
        (12_000, 32 << 20)
    };
    let (x, y) = (rng.reals(n, 3), rng.reals(n, 3));
    let window = Window::full(n, n).unwrap();
    let flag = AtomicBool::new(false);
    let control = RunControl::default().memory_limit(limit).cancel(&flag);
    let start = std::time::Instant::now();
    let (result, stopped) = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            flag.store(true, Ordering::Relaxed);
        });
        let r = dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, &control);
        (r, start.elapsed())
    });
    assert_eq!(result.unwrap_err(), StylewarpError::Interrupted);
    assert!(stopped.as_secs_f64() < 0.5, "{stopped:?}");
}

/// The symmetric rule's footprint at full width `m`: 8 bytes of state and 1 byte of code per column.
fn symmetric(n: usize, m: usize) -> Footprint {
    Footprint {
        rows: n,
        state_row: 8 * m,
        code_row: m,
        strip: 8,
    }
}

#[test]
fn the_planner_takes_the_fewest_levels_that_fit() {
    let fp = symmetric(100_000, 100_000);
    // One level: about 2·m·√(8n) = 179 MB, the segments about √(8n) ≈ 894 rows.
    let one = plan(fp, 1 << 30).unwrap();
    assert_eq!(one.strides.len(), 1, "{one:?}");
    assert!(
        one.bytes < 185_000_000 && one.bytes > 170_000_000,
        "{one:?}"
    );
    assert!((800..1000).contains(&one.strides[0]), "{one:?}");
    // Below that: two levels, about 3·m·(64n)^(1/3) = 56 MB.
    let two = plan(fp, 150_000_000).unwrap();
    assert_eq!(two.strides.len(), 2, "{two:?}");
    assert!(two.bytes < 70_000_000, "{two:?}");
    // Valid strides: decreasing, multiples of the strip and of each other, below the rows.
    for p in [&one, &two, &plan(fp, 40_000_000).unwrap()] {
        assert!(p.strides[0] < fp.rows);
        assert!(p.strides.iter().all(|&k| k % 8 == 0));
        assert!(p
            .strides
            .windows(2)
            .all(|w| w[0] > w[1] && w[0] % w[1] == 0));
        assert_eq!(p.bytes, fp.bytes(&p.strides));
    }
    // Nothing fits 1 MB: the error carries the smallest plan's bytes (three levels).
    let smallest = plan(fp, 1 << 20).unwrap_err().unwrap();
    assert!(smallest > 1 << 20 && smallest < 40_000_000, "{smallest}");
    assert_eq!(plan(fp, smallest).unwrap().strides.len(), MAX_LEVELS);
    // A window of fewer rows than a strip cannot be split.
    assert_eq!(plan(symmetric(8, 1_000_000), 1 << 20), Err(None));
}
