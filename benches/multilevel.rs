//! Criterion benches of the multi-level aligners on smooth 4-D series of 1k and 7k frames, the second a known
//! warp of the first with a style-like gain: FastDTW (radius 10) and Adaptive DTW (defaults, and without
//! compensation), plus a 16-pair batch. Ratios against PyPI fastdtw are in benches/bench_multilevel.py.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ndarray::Array2;
use stylewarp::{adaptive_dtw, align_batch, fastdtw, AdaptiveParams, Method};

/// Smooth deterministic signals: sums of sines of different frequencies per feature.
fn smooth(n: usize, phase: f64) -> Array2<f64> {
    Array2::from_shape_fn((n, 4), |(i, k)| {
        let t = i as f64;
        (t * 0.011 * (k + 1) as f64 + phase).sin()
            + 0.5 * (t * 0.037 + k as f64 * 1.7 + phase).cos()
    })
}

/// `x` resampled at `τ(j) = (n−1)·(j/(m−1))^1.1`, scaled by 1.25 (a slow-down towards the end plus a gain).
fn warped(x: &Array2<f64>, m: usize) -> Array2<f64> {
    let n = x.nrows();
    Array2::from_shape_fn((m, 4), |(j, k)| {
        let tau = (n - 1) as f64 * (j as f64 / (m - 1) as f64).powf(1.1);
        let (i, f) = (tau.floor() as usize, tau.fract());
        let next = (i + 1).min(n - 1);
        1.25 * ((1.0 - f) * x[[i, k]] + f * x[[next, k]])
    })
}

fn bench_multilevel(c: &mut Criterion) {
    let mut group = c.benchmark_group("multilevel");
    group.sample_size(10);
    for n in [1000usize, 7000] {
        let x = smooth(n, 0.3);
        let y = warped(&x, n * 85 / 100);
        group.bench_with_input(BenchmarkId::new("fastdtw_r10", n), &n, |b, _| {
            b.iter(|| fastdtw(x.view(), y.view(), 10).unwrap())
        });
        let params = AdaptiveParams::default();
        group.bench_with_input(BenchmarkId::new("adaptive_default", n), &n, |b, _| {
            b.iter(|| adaptive_dtw(x.view(), y.view(), &params).unwrap())
        });
        let plain = params.compensation_passes(0);
        group.bench_with_input(
            BenchmarkId::new("adaptive_no_compensation", n),
            &n,
            |b, _| b.iter(|| adaptive_dtw(x.view(), y.view(), &plain).unwrap()),
        );
    }
    let series: Vec<Array2<f64>> = (0..16).map(|s| smooth(1000, s as f64 * 0.4)).collect();
    let targets: Vec<Array2<f64>> = series.iter().map(|x| warped(x, 900)).collect();
    let pairs: Vec<_> = series
        .iter()
        .zip(&targets)
        .map(|(x, y)| (x.view(), y.view()))
        .collect();
    let method = Method::Adaptive(AdaptiveParams::default());
    for threads in [Some(1), None] {
        let label = threads.map_or("all".to_string(), |t| t.to_string());
        group.bench_with_input(
            BenchmarkId::new("batch16_adaptive_1k_threads", label),
            &threads,
            |b, &t| b.iter(|| align_batch(&pairs, &method, t).unwrap()),
        );
    }
    group.finish();
}

criterion_group!(benches, bench_multilevel);
criterion_main!(benches);
