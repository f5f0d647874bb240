//! Times full classic DTW with its path on two 4-D random walks (default 7000 × 5950 frames), the workload of
//! `benches/bench_dtw.py`, for profiling the strip kernel with `perf stat` / `perf record`:
//!
//! ```text
//! cargo build --release --example dtw_timing
//! perf stat -e instructions,cycles target/release/examples/dtw_timing 7000 5950 5
//! RAYON_NUM_THREADS=1 STYLEWARP_SIMD=portable target/release/examples/dtw_timing
//! ```
//!
//! Arguments: `n m repeats` (defaults 7000, 5950, 5). Prints the best wall time and ns per cell, and (on
//! Linux) the least CPU time of the process per call, which a loaded machine disturbs less than wall time
//! (with one thread it is the kernel's own time; with more it adds up the workers', waits included).

use ndarray::Array2;
use stylewarp::{dtw, StepRule, Window};

/// A 4-D random walk of `n` frames (deterministic xorshift steps).
fn random_walk(n: usize, seed: u64) -> Array2<f64> {
    let mut state = seed;
    let mut a = Array2::zeros((n, 4));
    for i in 1..n {
        for k in 0..4 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            a[[i, k]] = a[[i - 1, k]] + (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
    }
    a
}

fn main() -> stylewarp::Result<()> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("arguments: n m repeats (whole numbers)"))
        .collect();
    let n = args.first().copied().unwrap_or(7000);
    let m = args.get(1).copied().unwrap_or(5950);
    let repeats = args.get(2).copied().unwrap_or(5).max(1);
    let (x, y) = (random_walk(n, 1), random_walk(m, 2));
    let window = Window::full(n, m)?;
    let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut cost = 0.0;
    for _ in 0..repeats {
        let (start, cpu) = (std::time::Instant::now(), cpu_seconds());
        cost = dtw(x.view(), y.view(), &window, &StepRule::Symmetric)?.cost;
        best = best.min(start.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_seconds() - cpu);
    }
    let per_cell = |s: f64| s / (n * m) as f64 * 1e9;
    println!(
        "{n} x {m} x 4: best {:.2} ms, {:.3} ns/cell wall; CPU {:.3} ns/cell (cost {cost:.3})",
        best * 1e3,
        per_cell(best),
        per_cell(best_cpu)
    );
    Ok(())
}

/// CPU time of the whole process in seconds (NaN where unavailable).
fn cpu_seconds() -> f64 {
    #[cfg(target_os = "linux")]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `clock_gettime` writes one `timespec` into the valid, exclusive `t`.
        if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) } == 0 {
            return t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9;
        }
    }
    f64::NAN
}
