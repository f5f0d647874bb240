//! Multi-level alignment: FastDTW and the paper's Adaptive DTW, built from small pieces.
//!
//! * coarsening — halving a series (pairs averaged, odd tail kept);
//! * projection — from a coarse path to the next level's window (Salvador & Chan's block projection with
//!   diagonal connectors, grown by the radius);
//! * slope-derived run limits — per-row/per-column run limits from a coarse path's mean slope over ±4 coarse
//!   rows;
//! * compensation — per-feature gain and slow-offset compensation of one take towards the other along a path;
//! * [`fastdtw`] and [`adaptive_dtw`] — the recursions themselves, every level refined by the exact windowed
//!   engine of [`mod@crate::dtw`].
//!
//! All of it runs in O((n + m) · radius) time and memory: windows are per-row column ranges and no n × m
//! structure is ever allocated.

mod adaptive;
mod coarsen;
mod compensation;
mod fastdtw;
mod levels;
mod projection;
mod slope_limits;

use ndarray::ArrayView2;

pub use adaptive::{
    adaptive_dtw, adaptive_dtw_with, AdaptiveParams, Schedule, MAX_COMPENSATION_PASSES,
    MAX_COMPENSATION_SIGMA,
};
/// Style compensation along a path, shared by Adaptive DTW and the velocity method's refinements.
pub(crate) use compensation::compensate;
pub use fastdtw::{fastdtw, fastdtw_with};
// The building blocks, for the crate's own tests (the recursions use them through their modules).
#[cfg(test)]
pub(crate) use coarsen::coarsen;
#[cfg(test)]
pub(crate) use projection::{expand, expand_cross, path_ranges};
#[cfg(test)]
pub(crate) use slope_limits::slope_run_limits;

use crate::{Result, StylewarpError};

/// Rejects empty or non-finite series and differing feature dimensions before any coarsening.
pub(crate) fn validate_pair(x: ArrayView2<f64>, y: ArrayView2<f64>) -> Result<()> {
    for (a, what) in [(x, "x"), (y, "y")] {
        if a.is_empty() {
            return Err(StylewarpError::EmptyInput { what });
        }
        if let Some(((row, col), _)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(StylewarpError::NonFinite { what, row, col });
        }
    }
    if x.ncols() != y.ncols() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "x has {} features per frame but y has {}; both series must live in the same feature space",
            x.ncols(),
            y.ncols()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
