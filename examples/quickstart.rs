//! The README's Rust example: exact run-limited DTW and the default Adaptive DTW on two synthetic series.

use ndarray::Array2;
use stylewarp::{adaptive_dtw, dtw, AdaptiveParams, RunLimits, StepRule, Window};

fn main() -> stylewarp::Result<()> {
    let x = Array2::from_shape_fn((300, 4), |(i, k)| (i as f64 * 0.05 + k as f64).sin());
    let y = Array2::from_shape_fn((360, 4), |(i, k)| (i as f64 * 0.042 + k as f64).sin());
    let exact = dtw(
        x.view(),
        y.view(),
        &Window::full(300, 360)?,
        &StepRule::MaxRun(RunLimits::uniform(2, 300, 360)),
    )?;
    let adaptive = adaptive_dtw(x.view(), y.view(), &AdaptiveParams::default())?;
    println!("{} {}", exact.cost, adaptive.path.len());
    Ok(())
}
