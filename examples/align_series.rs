//! Aligns two synthetic 4-D series (the second a non-uniformly time-warped, slightly noisy copy of the first)
//! with classic DTW, a band and the exact `max_run = 2` rule, and prints cost and longest run of each.
//!
//! Run with `cargo run --release --no-default-features --example align_series`.

use ndarray::Array2;
use stylewarp::{dtw, RunLimits, StepRule, Window};

/// A smooth 4-D curve sampled at the (fractional) times `t`.
fn curve(t: &[f64]) -> Array2<f64> {
    Array2::from_shape_fn((t.len(), 4), |(i, k)| {
        let s = t[i] * 0.02;
        (s * (k as f64 + 1.0) + k as f64).sin() + 0.3 * (3.1 * s + 0.5 * k as f64).cos()
    })
}

fn main() -> stylewarp::Result<()> {
    let n = 2000;
    let reference: Vec<f64> = (0..n).map(|i| i as f64).collect();
    // The other take: 1700 frames whose clock runs slow, then fast, with a hold (a pause) in the middle.
    let m = 1700;
    let warped: Vec<f64> = (0..m)
        .map(|j| {
            let v = j as f64 / (m - 1) as f64;
            // Frames 45 %..55 % of the take hold one pose; the remaining time is stretched to fill the take.
            let u = if v < 0.45 {
                v / 0.9
            } else if v < 0.55 {
                0.5
            } else {
                (v - 0.1) / 0.9
            };
            (n - 1) as f64 * (u + 0.08 * (std::f64::consts::PI * 2.0 * u).sin())
        })
        .collect();
    let x = curve(&reference);
    let mut y = curve(&warped);
    y.iter_mut()
        .enumerate()
        .for_each(|(k, v)| *v += 0.01 * ((k * 7919) % 101) as f64 / 101.0);

    let full = Window::full(n, m)?;
    let band = Window::band(n, m, 150)?;
    let runs = StepRule::MaxRun(RunLimits::uniform(2, n, m));
    for (name, window, rule) in [
        ("classic DTW, full matrix", &full, &StepRule::Symmetric),
        ("classic DTW, band 150", &band, &StepRule::Symmetric),
        ("exact max_run = 2, full", &full, &runs),
    ] {
        let start = std::time::Instant::now();
        let a = dtw(x.view(), y.view(), window, rule)?;
        println!(
            "{name:<26} cost {:>9.3}  distance {:>9.3}  longest run {:>3}  path {} cells  ({:.1} ms)",
            a.cost,
            a.distance,
            a.longest_run(),
            a.path.len(),
            start.elapsed().as_secs_f64() * 1e3
        );
    }
    Ok(())
}
