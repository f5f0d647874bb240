//! # stylewarp
//!
//! Time alignment of motion-capture takes of one gesture sequence performed in different styles, after
//! Heloir, Courty, Gibet & Multon: quaternion log-map linearization, a weighted-PCA "eigenposture" space and an
//! Adaptive DTW (FastDTW whose slope constraint adapts at each resolution level).
//!
//! This crate is the numeric core and is usable from Rust with no Python at all; the `python` feature adds the
//! PyO3 bindings that the `stylewarp` Python package is built on.

#![warn(missing_docs)]
#![warn(unreachable_pub)]

pub mod batch;
pub mod bvh_header;
pub mod bvh_motion;
pub mod bvh_read;
pub mod control;
pub mod cycles;
pub mod dtw;
pub mod error;
pub mod euler;
mod euler_frames;
pub mod kinematics;
pub mod linearize;
pub mod method;
pub mod motion;
pub mod multilevel;
pub mod path;
pub mod repetitions;
pub mod search;
pub mod table;
pub mod velocity;
pub mod velocity_align;
pub mod warp;
pub mod window;

pub use batch::{align_batch, align_batch_with};
pub use control::RunControl;
pub use dtw::{
    dtw, dtw_band, dtw_full, dtw_with, dtw_with_metric, Alignment, JumpRule, Metric, RunLimits,
    SlopeMode, StepRule,
};
pub use error::{Result, StylewarpError};
pub use method::{DtwParams, DtwRule, FastDtwParams, Method, RepetitionParams, VelocityParams};
pub use motion::{Motion, Skeleton};
pub use multilevel::{
    adaptive_dtw, adaptive_dtw_with, fastdtw, fastdtw_with, AdaptiveParams, Schedule,
};
pub use velocity_align::{velocity_align, VelocityMap};
pub use window::{Ends, Window};

#[cfg(feature = "python")]
mod python;
