//! Criterion benches of the DTW engine: full and banded classic DTW with path on 4-D series of 1k–7k frames
//! (as a wavefront on the global pool, and serially: the same call inside a one-thread pool), the full matrix
//! under the squared Euclidean cost (`Metric::SqEuclidean`, both ways too), plus the exact `max_run = 2` rule
//! on the full matrix. `STYLEWARP_SIMD=portable|avx2` picks a lesser kernel.

mod common;

use common::random_walk;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use stylewarp::{dtw, dtw_with_metric, Metric, RunControl, RunLimits, StepRule, Window};

fn bench_dtw(c: &mut Criterion) {
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("dtw");
    group.sample_size(10);
    for n in [1000usize, 3000, 7000] {
        let m = n * 85 / 100;
        let (x, y) = (random_walk(n, 1), random_walk(m, 2));
        let full = Window::full(n, m).unwrap();
        group.throughput(Throughput::Elements((n * m) as u64));
        group.bench_with_input(BenchmarkId::new("full", n), &full, |b, w| {
            b.iter(|| dtw(x.view(), y.view(), w, &StepRule::Symmetric).unwrap())
        });
        // A call on a rayon worker thread runs serially (the caller is parallel already).
        group.bench_with_input(BenchmarkId::new("full_serial", n), &full, |b, w| {
            b.iter(|| serial.install(|| dtw(x.view(), y.view(), w, &StepRule::Symmetric).unwrap()))
        });
        let squared = |w: &Window| {
            let (rule, control) = (StepRule::Symmetric, RunControl::default());
            dtw_with_metric(x.view(), y.view(), w, &rule, Metric::SqEuclidean, &control).unwrap()
        };
        group.bench_with_input(BenchmarkId::new("full_sqeuclidean", n), &full, |b, w| {
            b.iter(|| squared(w))
        });
        group.bench_with_input(
            BenchmarkId::new("full_sqeuclidean_serial", n),
            &full,
            |b, w| b.iter(|| serial.install(|| squared(w))),
        );
        let band = Window::band(n, m, n / 10).unwrap();
        group.throughput(Throughput::Elements(band.n_cells() as u64));
        group.bench_with_input(BenchmarkId::new("band_10pct", n), &band, |b, w| {
            b.iter(|| dtw(x.view(), y.view(), w, &StepRule::Symmetric).unwrap())
        });
        if n <= 3000 {
            let rule = StepRule::MaxRun(RunLimits::uniform(2, n, m));
            group.throughput(Throughput::Elements((n * m) as u64));
            group.bench_with_input(BenchmarkId::new("max_run_2_full", n), &full, |b, w| {
                b.iter(|| dtw(x.view(), y.view(), w, &rule).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_dtw);
criterion_main!(benches);
