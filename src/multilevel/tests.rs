//! End-to-end properties of the recursions against the exact engine.

use ndarray::Array2;

use super::*;
use crate::dtw::{dtw, dtw_full, RunLimits, StepRule};
use crate::window::Window;

/// Smooth pseudo-random d-dimensional series: sums of sines with seed-dependent frequencies.
fn smooth(n: usize, d: usize, seed: u64, speed: f64) -> Array2<f64> {
    Array2::from_shape_fn((n, d), |(i, k)| {
        let f = 0.05 + 0.03 * ((seed * 7 + k as u64 * 3) % 5) as f64;
        (i as f64 * speed * f + k as f64).sin()
            + 0.5 * (i as f64 * speed * f * 2.3 + seed as f64).cos()
    })
}

#[test]
fn fastdtw_is_an_upper_bound_and_exact_with_a_covering_radius() {
    for (n, m, radius) in [(61, 47, 1), (40, 40, 0), (33, 75, 3), (101, 99, 10)] {
        let (x, y) = (smooth(n, 3, 1, 1.0), smooth(m, 3, 2, 1.2));
        let exact = dtw_full(x.view(), y.view()).unwrap();
        let fast = fastdtw(x.view(), y.view(), radius).unwrap();
        assert!(fast.cost >= exact.cost - 1e-9, "n={n} m={m} r={radius}");
        let covering = fastdtw(x.view(), y.view(), n.min(m)).unwrap();
        assert!((covering.cost - exact.cost).abs() < 1e-9);
    }
}

#[test]
fn adaptive_runs_equal_exact_max_run_when_the_window_covers_the_matrix() {
    // 25 × 23 with radius 20: one refinement level (13 × 12 is the base case) whose window is the full matrix;
    // the series have a tempo ratio near 1, so every slope-derived limit equals max_run = 2.
    let (x, y) = (smooth(25, 2, 3, 1.0), smooth(23, 2, 3, 1.08));
    let params = AdaptiveParams::default().radius(20).compensation_passes(0);
    let adaptive = adaptive_dtw(x.view(), y.view(), &params).unwrap();
    let coarse = fastdtw(
        coarsen(x.view()).unwrap().view(),
        coarsen(y.view()).unwrap().view(),
        20,
    )
    .unwrap();
    let limits = slope_run_limits(&coarse.path, 25, 23, 2).unwrap();
    assert!(
        limits
            .horizontal
            .iter()
            .chain(&limits.vertical)
            .all(|&l| l == 2),
        "{limits:?}"
    );
    let exact = dtw(
        x.view(),
        y.view(),
        &Window::full(25, 23).unwrap(),
        &StepRule::MaxRun(RunLimits::uniform(2, 25, 23)),
    );
    assert!((adaptive.cost - exact.unwrap().cost).abs() < 1e-9);
}

#[test]
fn adaptive_stays_feasible_on_steep_tempo() {
    // 200 frames against 40: a ratio of 5 that max_run = 2 alone cannot absorb.
    let (x, y) = (smooth(200, 2, 4, 0.2), smooth(40, 2, 4, 1.0));
    assert!(dtw(
        x.view(),
        y.view(),
        &Window::full(200, 40).unwrap(),
        &StepRule::MaxRun(RunLimits::uniform(2, 200, 40))
    )
    .is_err());
    let a = adaptive_dtw(x.view(), y.view(), &AdaptiveParams::default().radius(2)).unwrap();
    assert_eq!(a.path.last(), Some(&(199, 39)));
    let exact = dtw_full(x.view(), y.view()).unwrap();
    assert!(a.distance >= exact.cost - 1e-9);
}

#[test]
fn bad_inputs_are_rejected_before_coarsening() {
    let x = smooth(10, 2, 1, 1.0);
    let mut bad = x.clone();
    bad[[3, 1]] = f64::NAN;
    let err = fastdtw(x.view(), bad.view(), 1).unwrap_err().to_string();
    assert!(err.contains("row 3, column 1"), "{err}");
    let narrow = smooth(10, 3, 1, 1.0);
    assert!(adaptive_dtw(x.view(), narrow.view(), &AdaptiveParams::default()).is_err());
    let empty = Array2::<f64>::zeros((0, 2));
    assert!(fastdtw(empty.view(), x.view(), 1)
        .unwrap_err()
        .to_string()
        .contains("x is empty"));
}

#[test]
fn the_largest_radius_means_the_whole_matrix() {
    // `radius + 2` and `hi + radius` must not overflow: usize::MAX covers every matrix, so the result is exact.
    let (x, y) = (smooth(30, 2, 5, 1.0), smooth(26, 2, 6, 1.1));
    let exact = dtw_full(x.view(), y.view()).unwrap();
    let fast = fastdtw(x.view(), y.view(), usize::MAX).unwrap();
    assert!((fast.cost - exact.cost).abs() < 1e-9);
    let params = AdaptiveParams::default().radius(usize::MAX);
    assert!(adaptive_dtw(x.view(), y.view(), &params).is_ok());
    let path: Vec<(usize, usize)> = (0..5).map(|i| (i, i)).collect();
    let grown = expand(&path_ranges(&path, 5).unwrap(), usize::MAX, 5).unwrap();
    let crossed = expand_cross(&path_ranges(&path, 5).unwrap(), usize::MAX, 5).unwrap();
    assert_eq!((grown.n_cells(), crossed.n_cells()), (25, 25));
}

#[test]
fn multilevel_aligners_scale_overflowing_magnitudes() {
    let (x, y) = (smooth(90, 2, 4, 1.0), smooth(70, 2, 5, 1.3));
    let params = AdaptiveParams::default().radius(3);
    let fast = fastdtw(x.view(), y.view(), 2).unwrap();
    let adaptive = adaptive_dtw(x.view(), y.view(), &params).unwrap();
    for factor in [1e160, 1e300] {
        let (xs, ys) = (x.mapv(|v| v * factor), y.mapv(|v| v * factor));
        let f = fastdtw(xs.view(), ys.view(), 2).unwrap();
        assert_eq!(f.path, fast.path);
        assert!((f.cost / factor - fast.cost).abs() < 1e-12 * fast.cost);
        let a = adaptive_dtw(xs.view(), ys.view(), &params).unwrap();
        assert_eq!(a.path, adaptive.path);
        assert!((a.distance / factor - adaptive.distance).abs() < 1e-12 * adaptive.distance);
    }
    // ±1.7e308: coarsening no longer overflows (it reported non-finite input); the cost itself exceeds
    // f64, which is named.
    let big = Array2::from_shape_fn(
        (40, 1),
        |(i, _)| if i % 2 == 0 { 1.7e308 } else { -1.7e308 },
    );
    let err = fastdtw(big.view(), big.slice(ndarray::s![1.., ..]), 1).unwrap_err();
    assert!(matches!(err, StylewarpError::Overflow(_)), "{err}");
    assert_eq!(
        coarsen(ndarray::array![[1.7e308], [1.7e308]].view()).unwrap(),
        ndarray::array![[1.7e308]]
    );
}

#[test]
fn compensation_passes_are_bounded() {
    let x = smooth(20, 1, 1, 1.0);
    let bad = AdaptiveParams::default().compensation_passes(MAX_COMPENSATION_PASSES + 1);
    let err = adaptive_dtw(x.view(), x.view(), &bad)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("compensation_passes") && err.contains("at most 100"),
        "{err}"
    );
    let ok = AdaptiveParams::default().compensation_passes(MAX_COMPENSATION_PASSES);
    assert!(adaptive_dtw(x.view(), x.view(), &ok).is_ok());
}

#[test]
fn a_cancel_flag_stops_every_multilevel_call() {
    use crate::batch::align_batch_with;
    use crate::control::RunControl;
    use crate::method::{FastDtwParams, Method};
    use std::sync::atomic::{AtomicBool, Ordering};
    let (x, y) = (smooth(300, 2, 1, 1.0), smooth(280, 2, 2, 1.1));
    let flag = AtomicBool::new(true);
    let control = RunControl::default().cancel(&flag);
    let interrupted = Err(StylewarpError::Interrupted);
    assert_eq!(fastdtw_with(x.view(), y.view(), 2, &control), interrupted);
    let params = AdaptiveParams::default();
    assert_eq!(
        adaptive_dtw_with(x.view(), y.view(), &params, &control),
        interrupted
    );
    let pairs = vec![(x.view(), y.view()); 4];
    for threads in [Some(1), Some(2)] {
        let out = align_batch_with(
            &pairs,
            &Method::FastDtw(FastDtwParams { radius: 1 }),
            threads,
            &control,
        );
        assert_eq!(out, Err(StylewarpError::Interrupted));
    }
    // Set while the compensation passes run (100 of them): the call stops early.
    flag.store(false, Ordering::Relaxed);
    let many = AdaptiveParams::default().compensation_passes(MAX_COMPENSATION_PASSES);
    let (x, y) = (smooth(3000, 2, 1, 1.0), smooth(2800, 2, 2, 1.1));
    let start = std::time::Instant::now();
    let (result, stopped) = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            flag.store(true, Ordering::Relaxed);
        });
        let r = adaptive_dtw_with(x.view(), y.view(), &many, &control);
        (r, start.elapsed())
    });
    assert_eq!(result, interrupted);
    assert!(stopped.as_secs_f64() < 0.5, "{stopped:?}");
}
