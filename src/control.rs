//! Run control: the memory budget and the cancel flag of one call.
//!
//! Every aligner has a `*_with` form that takes a [`RunControl`] ([`crate::dtw::dtw_with`],
//! [`crate::multilevel::fastdtw_with`], [`crate::multilevel::adaptive_dtw_with`],
//! [`crate::batch::align_batch_with`], [`crate::Method::align_with`]); the plain forms use
//! [`RunControl::default`]: a budget of [`DEFAULT_MEMORY_LIMIT`] (1 GiB) and no cancel flag.
//!
//! * **Memory.** Before allocating the buffers of one dynamic programme (the traceback codes, one per window
//!   cell, and the rolling rows), the engine estimates their bytes. Above `memory_limit`, an exact DTW
//!   ([`crate::dtw::dtw_with`]) runs its low-memory programme instead (checkpointed recomputation: the same
//!   path and cost in far less memory, about twice the time; see [`mod@crate::dtw`]); when even that does not
//!   fit, it returns [`StylewarpError::MemoryLimit`] without allocating, naming both needs. The budget applies to each programme separately:
//!   one level of a multi-level call, one pair of a batch (pairs running in parallel each get the budget).
//!   Buffers proportional to the input are allocated fallibly, so a refusal by the system (e.g. under
//!   `ulimit -v`) is [`StylewarpError::OutOfMemory`], never an abort.
//! * **Cancel.** The flag is read (a relaxed atomic load) between strips of rows of every programme, between
//!   levels, compensation passes and batch pairs; once it is set the call returns
//!   [`StylewarpError::Interrupted`] within one strip (a few rows) of work.
//!
//! ```
//! use std::sync::atomic::AtomicBool;
//! use ndarray::Array2;
//! use stylewarp::{dtw_with, RunControl, StepRule, StylewarpError, Window};
//!
//! let x = Array2::<f64>::zeros((200_000, 3));
//! // 200 000 × 200 000 codes are 37 GiB, and even the low-memory programme needs more than 10 MiB:
//! // refused at once, nothing allocated.
//! let err = dtw_with(x.view(), x.view(), &Window::full(200_000, 200_000).unwrap(), &StepRule::Symmetric,
//!                    &RunControl::default().memory_limit(10 << 20)).unwrap_err();
//! assert!(matches!(err, StylewarpError::MemoryLimit { .. }));
//!
//! let cancel = AtomicBool::new(true); // already cancelled
//! let small = Array2::<f64>::zeros((50, 3));
//! let control = RunControl::default().memory_limit(1 << 20).cancel(&cancel);
//! let err = dtw_with(small.view(), small.view(), &Window::full(50, 50).unwrap(), &StepRule::Symmetric,
//!                    &control).unwrap_err();
//! assert_eq!(err, StylewarpError::Interrupted);
//! ```

use std::sync::atomic::{AtomicBool, Ordering};

use crate::{Result, StylewarpError};

/// The default memory budget of one dynamic programme: 1 GiB.
pub const DEFAULT_MEMORY_LIMIT: usize = 1 << 30;

/// The memory budget and cancel flag of one call (see the [module docs](self)).
#[derive(Debug, Clone, Copy)]
pub struct RunControl<'a> {
    /// Bytes one dynamic programme may allocate (estimated before allocating). Default
    /// [`DEFAULT_MEMORY_LIMIT`].
    pub memory_limit: usize,
    /// When set (by another thread, e.g. a signal handler), the call stops with
    /// [`StylewarpError::Interrupted`]. Default `None`.
    pub cancel: Option<&'a AtomicBool>,
}

impl Default for RunControl<'_> {
    fn default() -> Self {
        RunControl {
            memory_limit: DEFAULT_MEMORY_LIMIT,
            cancel: None,
        }
    }
}

impl<'a> RunControl<'a> {
    /// Sets the memory budget in bytes.
    pub fn memory_limit(mut self, bytes: usize) -> Self {
        self.memory_limit = bytes;
        self
    }

    /// Sets the cancel flag.
    pub fn cancel(mut self, flag: &'a AtomicBool) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// `Err(Interrupted)` once the cancel flag is set.
    #[inline]
    pub fn check(&self) -> Result<()> {
        match self.cancel {
            Some(flag) if flag.load(Ordering::Relaxed) => Err(StylewarpError::Interrupted),
            _ => Ok(()),
        }
    }

    /// Whether the cancel flag is set.
    #[inline]
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|flag| flag.load(Ordering::Relaxed))
    }

    /// `Err(MemoryLimit)` when `bytes` exceeds the budget; `what` says what the memory is for.
    pub fn reserve(&self, bytes: usize, what: impl FnOnce() -> String) -> Result<()> {
        if bytes > self.memory_limit {
            return Err(StylewarpError::MemoryLimit {
                what: what(),
                needed: bytes,
                limit: self.memory_limit,
            });
        }
        Ok(())
    }
}

/// A vector of `len` copies of `value`, allocated fallibly: a refusal is [`StylewarpError::OutOfMemory`].
pub(crate) fn try_vec<T: Clone>(len: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut v = try_with_capacity(len, what)?;
    v.resize(len, value);
    Ok(v)
}

/// An empty vector with room for exactly `len` elements, allocated fallibly.
pub(crate) fn try_with_capacity<T>(len: usize, what: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len)
        .map_err(|_| StylewarpError::OutOfMemory {
            what: what.to_string(),
            needed: len.saturating_mul(std::mem::size_of::<T>()),
        })?;
    Ok(v)
}

/// A zero-filled `shape` array, allocated fallibly (an element count beyond `usize` is refused too).
pub(crate) fn try_zeros<D: ndarray::Dimension>(
    shape: D,
    what: &str,
) -> Result<ndarray::Array<f64, D>> {
    let len = shape
        .slice()
        .iter()
        .try_fold(1usize, |acc, &k| acc.checked_mul(k))
        .ok_or_else(|| StylewarpError::OutOfMemory {
            what: what.to_string(),
            needed: usize::MAX,
        })?;
    let data = try_vec(len, 0.0, what)?;
    Ok(ndarray::Array::from_shape_vec(shape, data).expect("the length is the shape's product"))
}

/// `a · b` saturated at `usize::MAX` (for byte estimates).
#[inline]
pub(crate) fn sat_mul(a: usize, b: usize) -> usize {
    a.saturating_mul(b)
}
