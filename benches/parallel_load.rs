//! The parallel DP on a shared machine, as ratios (issue 27 §2): full DTW with its path on two 4-D random walks
//! of `n` frames (7000 by default) on all cores against the same call on one core (a one-thread pool), on a quiet
//! machine and with one busy-loop process pinned to the last core (`taskset -c <last> sh -c 'while :; do :; done'`,
//! started and stopped by this bench around each loaded measurement), and the checkpointed low-memory programme
//! (one level, a 16 MiB budget) per cell against the full-matrix kernel on all cores.
//!
//! Rounds are interleaved (quiet one-core, quiet all cores, quiet low memory, then the same under the busy loop),
//! and each line prints the best and the spread (min–max) over the rounds. Targets: all cores ≤ 0.55× one core
//! quiet, ≤ 1.1× under the busy loop; low memory ≤ 3× the full matrix's per-cell time.
//!
//! Run: `cargo bench --bench parallel_load -- [--n 7000] [--rounds 5] [--no-busy]`.

mod common;

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use common::random_walk;
use stylewarp::{dtw, dtw_with, RunControl, StepRule, Window};

/// A busy-loop shell pinned to CPU `cpu`, killed when dropped.
struct BusyLoop(Child);

impl BusyLoop {
    fn start(cpu: usize) -> BusyLoop {
        let child = Command::new("taskset")
            .args(["-c", &cpu.to_string(), "sh", "-c", "while :; do :; done"])
            .spawn()
            .expect("taskset and sh are needed for the loaded measurement");
        // Let the scheduler place it before timing.
        std::thread::sleep(Duration::from_millis(50));
        BusyLoop(child)
    }
}

impl Drop for BusyLoop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn seconds(f: impl FnOnce()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64()
}

/// The smallest and the largest of `values`.
fn spread(values: &[f64]) -> (f64, f64) {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(0.0, f64::max);
    (lo, hi)
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str, default: usize| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|p| args.get(p + 1))
            .map_or(default, |v| v.parse().expect("a whole number"))
    };
    let (n, rounds) = (value("--n", 7000), value("--rounds", 5));
    let busy = !args.iter().any(|a| a == "--no-busy");
    let cpus = std::thread::available_parallelism().map_or(1, |c| c.get());
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (x, y) = (random_walk(n, 1), random_walk(n, 2));
    let window = Window::full(n, n).unwrap();
    let rule = StepRule::Symmetric;
    let low = RunControl::default().memory_limit(16 << 20);
    let one_core = || {
        serial.install(|| dtw(x.view(), y.view(), &window, &rule).unwrap());
    };
    let all_cores = || {
        dtw(x.view(), y.view(), &window, &rule).unwrap();
    };
    let low_memory = || {
        dtw_with(x.view(), y.view(), &window, &rule, &low).unwrap();
    };
    all_cores();
    one_core();
    low_memory();
    let mut quiet = [vec![], vec![], vec![]];
    let mut loaded = [vec![], vec![]];
    println!(
        "parallel_load: {n}x{n}x4, {cpus} cpus, {rounds} interleaved rounds, load average before {}",
        load_average()
    );
    for _ in 0..rounds {
        quiet[0].push(seconds(one_core));
        quiet[1].push(seconds(all_cores));
        quiet[2].push(seconds(low_memory));
        if busy {
            let _busy = BusyLoop::start(cpus - 1);
            loaded[0].push(seconds(one_core));
            loaded[1].push(seconds(all_cores));
        }
    }
    let show = |name: &str, times: &[f64]| {
        let (best, worst) = spread(times);
        println!(
            "  {name:<40} best {:7.1} ms (spread {:.1}-{:.1} ms)",
            best * 1e3,
            best * 1e3,
            worst * 1e3
        );
        best
    };
    let q1 = show("quiet, one core", &quiet[0]);
    let qa = show("quiet, all cores", &quiet[1]);
    let ql = show("quiet, low memory (1 level), all cores", &quiet[2]);
    let ratios = |a: &[f64], b: &[f64]| {
        let r: Vec<f64> = a.iter().zip(b).map(|(a, b)| a / b).collect();
        let (lo, hi) = spread(&r);
        format!("{lo:.2}-{hi:.2}x")
    };
    println!(
        "  quiet: all cores / one core = {:.2}x (best over best; per round {}); target <= 0.55x",
        qa / q1,
        ratios(&quiet[1], &quiet[0])
    );
    println!(
        "  low memory / full matrix, per cell, all cores = {:.2}x (per round {}); target <= 3x",
        ql / qa,
        ratios(&quiet[2], &quiet[1])
    );
    if busy {
        let l1 = show("busy loop on one cpu, one core", &loaded[0]);
        let la = show("busy loop on one cpu, all cores", &loaded[1]);
        println!(
            "  busy loop: all cores / one core = {:.2}x (best over best; per round {}); target <= 1.1x",
            la / l1,
            ratios(&loaded[1], &loaded[0])
        );
    }
    println!("  load average after {}", load_average());
}
