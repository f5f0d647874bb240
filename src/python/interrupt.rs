//! Ctrl-C for long calls: the work runs on a scoped worker thread with the GIL released while the calling
//! thread waits in slices of [`POLL`] and, between slices, re-attaches to run `PyErr_CheckSignals`. On a
//! signal whose handler raises (SIGINT: `KeyboardInterrupt`), the core's cancel flag is set, the worker stops
//! within one strip of rows (see [`crate::control`]) and the handler's exception is returned.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::prelude::*;

/// How often the calling thread checks for signals while the work runs.
const POLL: Duration = Duration::from_millis(50);

/// Work below this many DP cells (a few milliseconds) runs on the calling thread with the GIL released and
/// without signal checks: a worker thread would cost more than the work (a spawn is tens of microseconds).
pub(crate) const INTERRUPTIBLE_CELLS: usize = 1 << 21;

/// Runs `work(cancel)` with the GIL released, interruptible by signals when `cells` (an estimate of the
/// DP cells the work computes) reaches [`INTERRUPTIBLE_CELLS`]; see the [module docs](self).
///
/// Returns `Err` with the signal handler's exception (e.g. `KeyboardInterrupt`) if one was raised while the
/// work ran (whatever the work returned after being cancelled), otherwise the work's result. A panic in the
/// work is resumed on the calling thread (PyO3 turns it into `PanicException`).
pub(crate) fn interruptible<T, F>(py: Python<'_>, cells: usize, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&AtomicBool) -> T + Send,
{
    let cancel = AtomicBool::new(false);
    if cells < INTERRUPTIBLE_CELLS {
        return Ok(py.detach(|| work(&cancel)));
    }
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let out = work(&cancel);
            let (flag, wake) = &done;
            *flag.lock().unwrap_or_else(|e| e.into_inner()) = true;
            wake.notify_all();
            out
        });
        let mut raised: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let (flag, wake) = &done;
                let guard = flag.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = wake
                    .wait_timeout_while(guard, POLL, |finished| !*finished)
                    .unwrap_or_else(|e| e.into_inner());
                *guard || worker.is_finished()
            });
            if finished {
                break;
            }
            if raised.is_none() {
                if let Err(err) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    raised = Some(err);
                }
            }
        }
        let out = py.detach(|| worker.join());
        let out = match out {
            Ok(out) => out,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        match raised {
            Some(err) => Err(err),
            None => Ok(out),
        }
    })
}
