//! Bindings of the DTW engine with an explicit window: `_core.dtw_window`, used by `stylewarp.dtw(...,
//! window=(lo, hi))`. Every other alignment goes through a method object's `align`
//! ([`super::methods`]).

use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::args::to_alignment;
use super::interrupt::interruptible;
use super::methods::{memory_budget, PyDtw};
use crate::control::RunControl;
use crate::{StylewarpError, Window};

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

/// DTW of `x` (n × d) and `y` (m × d) inside the window `lo[i]..=hi[i]`, under `method`'s step rule (its
/// band must be unset); a `stylewarp.Alignment`. The GIL is released while the kernel runs.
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
    let (n, m) = (xv.nrows(), yv.nrows());
    if n == 0 || m == 0 {
        return Err(StylewarpError::EmptyInput {
            what: if n == 0 { "x" } else { "y" },
        }
        .into());
    }
    let window = explicit_window(n, m, lo, hi)?.with_ends(params.ends());
    let rule = params.rule.for_size(n, m);
    let cells = window.n_cells();
    let alignment = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        crate::dtw_with(xv, yv, &window, &rule, &control)
    })??;
    to_alignment(py, alignment)
}

/// Adds the DTW functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dtw_window, m)?)
}
