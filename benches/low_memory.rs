//! Criterion benches of exact DTW with its path in low memory (checkpointed recomputation) against the
//! full-matrix programme, on the same 7000 × 5950 4-D series as `benches/dtw.rs` (throughput in cells).
//!
//! The full traceback of 41.7 M cells needs about 43 MB; a budget of 16 MiB forces the one-level plan
//! (about 3.9 MB), 3 MB the two-level plan (about 2.4 MB).

mod common;

use common::random_walk;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use stylewarp::{dtw_with, RunControl, RunLimits, StepRule, Window};

fn bench_low_memory(c: &mut Criterion) {
    let mut group = c.benchmark_group("dtw_memory");
    group.sample_size(10);
    let (n, m) = (7000usize, 5950usize);
    let (x, y) = (random_walk(n, 1), random_walk(m, 2));
    let window = Window::full(n, m).unwrap();
    group.throughput(Throughput::Elements((n * m) as u64));
    let budgets = [
        ("full", RunControl::default()),
        ("low_1_level", RunControl::default().memory_limit(16 << 20)),
        ("low_2_levels", RunControl::default().memory_limit(3 << 20)),
    ];
    for (name, control) in &budgets {
        group.bench_with_input(BenchmarkId::new(*name, n), control, |b, control| {
            b.iter(|| dtw_with(x.view(), y.view(), &window, &StepRule::Symmetric, control).unwrap())
        });
    }
    // max_run = 2 on a third of the size (its per-cell work is larger).
    let (n, m) = (3000usize, 2550usize);
    let (x, y) = (random_walk(n, 1), random_walk(m, 2));
    let window = Window::full(n, m).unwrap();
    let rule = StepRule::MaxRun(RunLimits::uniform(2, n, m));
    group.throughput(Throughput::Elements((n * m) as u64));
    for (name, control) in [
        ("max_run_2_full", RunControl::default()),
        ("max_run_2_low", RunControl::default().memory_limit(4 << 20)),
    ] {
        group.bench_with_input(BenchmarkId::new(name, n), &control, |b, control| {
            b.iter(|| dtw_with(x.view(), y.view(), &window, &rule, control).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench_low_memory);
criterion_main!(benches);
