//! The one error type of the crate. Every fallible public function returns [`Result`]; the Python bindings
//! map each variant to a `ValueError` subclass (see `python/errors.rs`), so no panic or blanket
//! `RuntimeError` ever reaches Python.

use thiserror::Error;

/// Everything that can go wrong in stylewarp, each variant naming the problem and, where there is one, the fix.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum StylewarpError {
    /// An input holds no frames (or no features).
    #[error("{what} is empty: it needs at least one frame and one feature")]
    EmptyInput {
        /// Which input (e.g. "x", "quaternions").
        what: &'static str,
    },
    /// An input holds NaN or infinity.
    #[error("{what} contains a non-finite value (NaN or inf) at row {row}, column {col}; clean or interpolate the data first")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Row (frame) of the first bad value.
        row: usize,
        /// Column of the first bad value.
        col: usize,
    },
    /// Array shapes do not fit together.
    #[error("shape mismatch: {0}")]
    ShapeMismatch(String),
    /// A parameter is out of its allowed range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name as the user spells it.
        name: &'static str,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// A window is malformed (not monotone, not connected, does not cover both corners, out of range).
    #[error("invalid window: {0}")]
    InvalidWindow(String),
    /// A quaternion is NaN/inf or not of unit norm (beyond the tolerance, 1e-3).
    #[error("{what}: the quaternion at frame {frame}, joint {joint} {problem}; rotations must be unit quaternions (x, y, z, w), scalar last")]
    InvalidQuaternion {
        /// Which input.
        what: &'static str,
        /// Frame of the first bad quaternion.
        frame: usize,
        /// Joint of the first bad quaternion.
        joint: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// An iterative estimate (e.g. a Karcher mean) did not converge.
    #[error("{what} did not converge after {iterations} iterations (last step {last_step:e}); the data are too spread out for a mean, pass one explicitly")]
    NotConverged {
        /// What was being estimated.
        what: String,
        /// Iterations done.
        iterations: usize,
        /// Size of the last step.
        last_step: f64,
    },
    /// A text file (a BVH file's header or MOTION block, ...) does not follow its format.
    #[error("line {line}: {problem}")]
    MalformedFile {
        /// 1-based line number in the file.
        line: usize,
        /// What is wrong there.
        problem: String,
    },
    /// A file that cannot be read or written.
    #[error("{path}: {problem}")]
    Io {
        /// The file.
        path: String,
        /// What the system reported.
        problem: String,
    },
    /// A value that a file's layout cannot hold, e.g. a rotation about an axis a BVH joint has no rotation
    /// channel for, beyond the writer's tolerance.
    #[error("joint '{joint}', frame {frame}: {problem}")]
    Unrepresentable {
        /// The joint's name.
        joint: String,
        /// The first frame that cannot be written.
        frame: usize,
        /// What cannot be held, by how much, and the tolerance.
        problem: String,
    },
    /// The window and step rule admit no warping path at all.
    #[error("no warping path fits: {0}")]
    Infeasible(String),
    /// A buffer would exceed the memory budget ([`crate::RunControl::memory_limit`], default
    /// [`crate::control::DEFAULT_MEMORY_LIMIT`]); nothing was allocated.
    #[error(
        "{what} needs {} ({needed} bytes), above the memory limit of {} ({limit} bytes); align inside a band \
         (band=, e.g. a radius of a few percent of the length), use fastdtw or adaptive_dtw (linear memory), or \
         raise memory_limit",
        human_bytes(*needed),
        human_bytes(*limit)
    )]
    MemoryLimit {
        /// What the memory is for (e.g. "the traceback of a 200000 × 200000 window").
        what: String,
        /// Bytes the buffers would take (saturated at `usize::MAX`).
        needed: usize,
        /// The budget in bytes.
        limit: usize,
    },
    /// The system refused an allocation that was within the memory budget (e.g. under `ulimit -v`).
    #[error(
        "the system could not allocate {} ({needed} bytes) for {what}; free memory, align inside a band \
         (band=), or use fastdtw or adaptive_dtw (linear memory)",
        human_bytes(*needed)
    )]
    OutOfMemory {
        /// What the memory was for.
        what: String,
        /// Bytes requested.
        needed: usize,
    },
    /// The call was cancelled through [`crate::RunControl::cancel`] (in Python: Ctrl-C).
    #[error("interrupted: the computation was cancelled before it finished")]
    Interrupted,
    /// A value exceeds the range of f64 inside the computation (e.g. a cost beyond 1.8e308).
    #[error("numeric overflow: {0}")]
    Overflow(String),
}

/// `bytes` in binary units with three significant digits, e.g. `37.3 GiB`.
pub(crate) fn human_bytes(bytes: usize) -> String {
    const UNITS: [&str; 7] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} bytes")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// Shorthand for results whose error is [`StylewarpError`].
pub type Result<T> = std::result::Result<T, StylewarpError>;
