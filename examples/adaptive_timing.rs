//! Times `adaptive_dtw` (defaults, and without compensation) against `fastdtw(radius = 10)` on smooth 4-D
//! series, the second a warp of the first with a style-like gain, the workload of
//! `benches/bench_multilevel.py`, for profiling the multi-level aligners with `perf record`:
//!
//! ```text
//! cargo build --release --example adaptive_timing
//! RAYON_NUM_THREADS=1 perf record -e cpu-clock target/release/examples/adaptive_timing 7000 400
//! ```
//!
//! Arguments: `n repeats [only]` (defaults 7000, 5; use a few hundred repeats under perf). Prints the best
//! time of each aligner and the ratio; `only` = `fastdtw`, `adaptive` or `plain` (no compensation) runs that
//! aligner alone, for a profile of it.

use ndarray::Array2;
use stylewarp::{adaptive_dtw, fastdtw, AdaptiveParams};

/// Smooth deterministic signals: sums of sines of different frequencies per feature.
fn smooth(n: usize) -> Array2<f64> {
    Array2::from_shape_fn((n, 4), |(i, k)| {
        let t = i as f64;
        (t * 0.011 * (k + 1) as f64 + 0.3).sin() + 0.5 * (t * 0.037 + k as f64 * 1.7).cos()
    })
}

/// `x` resampled with a local speed of `1.1 + 0.5·sin(…)` (0.6–1.6) at 85 % of its length, times 1.25.
fn warped(x: &Array2<f64>) -> Array2<f64> {
    let n = x.nrows();
    let m = n * 85 / 100;
    let speed: Vec<f64> = (0..m)
        .map(|j| 1.1 + 0.5 * (8.0 * j as f64 / (m - 1) as f64 + 1.0).sin())
        .collect();
    let mut tau: Vec<f64> = speed
        .iter()
        .scan(0.0, |acc, s| {
            *acc += s;
            Some(*acc)
        })
        .collect();
    let (first, last) = (tau[0], tau[m - 1]);
    for t in &mut tau {
        *t = (*t - first) / (last - first) * (n - 1) as f64;
    }
    Array2::from_shape_fn((m, 4), |(j, k)| {
        let (i, f) = (tau[j].floor() as usize, tau[j].fract());
        let next = (i + 1).min(n - 1);
        1.25 * ((1.0 - f) * x[[i, k]] + f * x[[next, k]])
    })
}

/// Best wall time in seconds of `repeats` calls.
fn best(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            let start = std::time::Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> stylewarp::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |k: usize, default: usize| {
        args.get(k).map_or(default, |a| {
            a.parse()
                .expect("arguments: n repeats (whole numbers) [only]")
        })
    };
    let n = number(0, 7000).max(20);
    let repeats = number(1, 5).max(1);
    let x = smooth(n);
    let y = warped(&x);
    let params = AdaptiveParams::default();
    let plain = params.compensation_passes(0);
    if let Some(only) = args.get(2) {
        let run = || match only.as_str() {
            "fastdtw" => fastdtw(x.view(), y.view(), 10).map(drop),
            "adaptive" => adaptive_dtw(x.view(), y.view(), &params).map(drop),
            "plain" => adaptive_dtw(x.view(), y.view(), &plain).map(drop),
            other => panic!("unknown aligner {other:?}: fastdtw, adaptive or plain"),
        };
        let time = best(repeats, || run().unwrap());
        println!("{n} frames: {only} {:.3} ms", time * 1e3);
        return Ok(());
    }
    let fast = best(repeats, || drop(fastdtw(x.view(), y.view(), 10).unwrap()));
    let adaptive = best(repeats, || {
        drop(adaptive_dtw(x.view(), y.view(), &params).unwrap())
    });
    let no_comp = best(repeats, || {
        drop(adaptive_dtw(x.view(), y.view(), &plain).unwrap())
    });
    println!(
        "{n} frames: fastdtw(10) {:.3} ms, adaptive {:.3} ms ({:.2}x), without compensation {:.3} ms ({:.2}x)",
        fast * 1e3,
        adaptive * 1e3,
        adaptive / fast,
        no_comp * 1e3,
        no_comp / fast
    );
    Ok(())
}
