//! # stylewarp
//!
//! Time alignment of motion-capture takes of one gesture sequence performed in different styles, after
//! Heloir, Courty, Gibet & Multon: quaternion log-map linearization, a weighted-PCA "eigenposture" space and an
//! Adaptive DTW (FastDTW whose slope constraint adapts at each resolution level).
//!
//! This crate is the numeric core and is usable from Rust with no Python at all; the `python` feature adds the
//! PyO3 bindings that the `stylewarp` Python package is built on.

#![warn(missing_docs)]

pub mod batch;
pub mod bvh_motion;
pub mod dtw;
pub mod error;
pub mod euler;
pub mod linearize;
pub mod multilevel;
pub mod table;
pub mod window;

pub use batch::{align_batch, DtwRule, Method};
pub use dtw::{dtw, dtw_band, dtw_full, Alignment, RunLimits, SlopeMode, StepRule};
pub use error::{Result, StylewarpError};
pub use multilevel::{adaptive_dtw, fastdtw, AdaptiveParams, Schedule};
pub use window::Window;

#[cfg(feature = "python")]
mod python;
