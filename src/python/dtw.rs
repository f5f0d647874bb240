//! Bindings of the DTW engine: `_core.dtw`, wrapped by `stylewarp.dtw` (python/stylewarp/_dtw.py).

use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::args::{dtw_rule, slope_mode, to_tuple, PyAlignment};
use super::errors::to_py;
use super::interrupt::interruptible;
use crate::control::{RunControl, DEFAULT_MEMORY_LIMIT};
use crate::{StylewarpError, Window};

/// The window from the keyword arguments: a band, explicit ranges, or the full matrix.
fn build_window(
    n: usize,
    m: usize,
    band: Option<usize>,
    lo: Option<PyReadonlyArray1<'_, i64>>,
    hi: Option<PyReadonlyArray1<'_, i64>>,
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
    match (band, lo, hi) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => Err(StylewarpError::InvalidParameter {
            name: "band",
            reason: "band and window are exclusive; give one of them".to_string(),
        }),
        (Some(radius), None, None) => Window::band(n, m, radius),
        (None, Some(lo), Some(hi)) => {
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
        (None, None, None) => Window::full(n, m),
        (None, _, _) => Err(StylewarpError::InvalidWindow(
            "give both lo and hi of window=(lo, hi)".to_string(),
        )),
    }
}

/// Windowed DTW of `x` (n × d) and `y` (m × d); returns `(path, cost, distance)`.
#[pyfunction]
#[pyo3(signature = (x, y, *, band=None, lo=None, hi=None, max_run=None, slope_weight=None, slope_weight_mode="local", memory_limit=None))]
#[allow(clippy::too_many_arguments)]
fn dtw<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    band: Option<usize>,
    lo: Option<PyReadonlyArray1<'py, i64>>,
    hi: Option<PyReadonlyArray1<'py, i64>>,
    max_run: Option<usize>,
    slope_weight: Option<f64>,
    slope_weight_mode: &str,
    memory_limit: Option<usize>,
) -> PyResult<PyAlignment<'py>> {
    let (xv, yv) = (x.as_array(), y.as_array());
    let (n, m) = (xv.nrows(), yv.nrows());
    if n == 0 || m == 0 {
        return Err(to_py(StylewarpError::EmptyInput {
            what: if n == 0 { "x" } else { "y" },
        }));
    }
    let window = build_window(n, m, band, lo, hi).map_err(to_py)?;
    let rule = slope_mode(slope_weight_mode)
        .and_then(|mode| dtw_rule(max_run, slope_weight, mode))
        .map_err(to_py)?
        .for_size(n, m);
    let limit = memory_limit.unwrap_or(DEFAULT_MEMORY_LIMIT);
    let alignment = interruptible(py, window.n_cells(), |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        crate::dtw_with(xv, yv, &window, &rule, &control)
    })?
    .map_err(to_py)?;
    Ok(to_tuple(py, alignment))
}

/// Adds the DTW functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dtw, m)?)
}
