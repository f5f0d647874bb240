//! Bindings of the DTW engine with an explicit window: `_core.dtw_window`, used by `stylewarp.dtw(...,
//! window=(lo, hi))`, and of the repetition-aware rule: `_core.jump_dtw`, used by `stylewarp.Repetitions`
//! (`stylewarp._repetitions`). Every other alignment goes through a method object's `align`
//! ([`super::methods`]).

use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::args::to_alignment;
use super::interrupt::interruptible;
use super::methods::{memory_budget, PyDtw};
use crate::control::RunControl;
use crate::{JumpRule, StepRule, StylewarpError, Window};

/// The frame counts `(n, m)` of `x` and `y`; an empty series is refused (before a window is built for it).
fn frames(n: usize, m: usize) -> Result<(usize, usize), StylewarpError> {
    if n == 0 || m == 0 {
        return Err(StylewarpError::EmptyInput {
            what: if n == 0 { "x" } else { "y" },
        });
    }
    Ok((n, m))
}

/// The window of explicit per-row column ranges `lo[i]..=hi[i]`.
fn explicit_window(
    n: usize,
    m: usize,
    lo: PyReadonlyArray1<'_, i64>,
    hi: PyReadonlyArray1<'_, i64>,
) -> Result<Window, StylewarpError> {
    let to_columns =
        |a: PyReadonlyArray1<'_, i64>, name: &str| -> Result<Vec<usize>, StylewarpError> {
            a.as_array()
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    usize::try_from(v).map_err(|_| {
                        StylewarpError::InvalidWindow(format!(
                            "{name}[{i}] = {v} is negative; columns start at 0"
                        ))
                    })
                })
                .collect()
        };
    let (lo, hi) = (to_columns(lo, "lo")?, to_columns(hi, "hi")?);
    if lo.len() != n || hi.len() != n {
        return Err(StylewarpError::InvalidWindow(format!(
            "window=(lo, hi) needs one entry per frame of x ({n}), got {} and {}",
            lo.len(),
            hi.len()
        )));
    }
    Window::from_ranges(lo, hi, m)
}

/// DTW of `x` (n × d) and `y` (m × d) inside the window `lo[i]..=hi[i]`, under `method`'s step rule, ends
/// and metric (its band must be unset); a `stylewarp.Alignment`. The GIL is released while the kernel runs.
#[pyfunction]
#[pyo3(signature = (x, y, lo, hi, method, memory_limit=None))]
fn dtw_window<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    lo: PyReadonlyArray1<'py, i64>,
    hi: PyReadonlyArray1<'py, i64>,
    method: &Bound<'py, PyDtw>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let limit = memory_budget(memory_limit)?;
    let params = method.get().0;
    if params.band.is_some() {
        return Err(StylewarpError::InvalidParameter {
            name: "band",
            reason: "band and window are exclusive; give one of them".to_string(),
        }
        .into());
    }
    let (xv, yv) = (x.as_array(), y.as_array());
    let (n, m) = frames(xv.nrows(), yv.nrows())?;
    let window = explicit_window(n, m, lo, hi)?.with_ends(params.ends());
    let rule = params.rule.for_size(n, m);
    let cells = window.n_cells();
    let alignment = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        crate::dtw_with_metric(xv, yv, &window, &rule, params.metric, &control)
    })??;
    to_alignment(py, alignment)
}

/// Repetition-aware DTW ([`StepRule::Jump`]) of `x` (n × d) and `y` (m × d) over the full matrix: `y`'s cycles
/// are `boundaries[k] .. boundaries[k+1]`; a jump costs `penalty`; non-diagonal steps inside a cycle are
/// weighted by `slope_weight`. A `stylewarp.Alignment` whose path may jump in its second column. The GIL is
/// released while the kernel runs (Ctrl-C stops it).
#[pyfunction]
#[pyo3(signature = (x, y, boundaries, penalty, slope_weight, memory_limit=None))]
fn jump_dtw<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    boundaries: PyReadonlyArray1<'py, i64>,
    penalty: f64,
    slope_weight: f64,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let limit = memory_budget(memory_limit)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let (n, m) = frames(xv.nrows(), yv.nrows())?;
    let boundaries = super::args::boundary_frames(boundaries.as_array())?;
    let rule = StepRule::Jump(JumpRule {
        boundaries,
        penalty,
        slope_weight,
    });
    let window = Window::full(n, m)?;
    let alignment = interruptible(py, n.saturating_mul(m), |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        crate::dtw_with(xv, yv, &window, &rule, &control)
    })??;
    to_alignment(py, alignment)
}

/// Adds the DTW functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dtw_window, m)?)?;
    m.add_function(wrap_pyfunction!(jump_dtw, m)?)
}
