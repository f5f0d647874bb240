//! Bindings of the DTW engine: `_core.dtw`, wrapped by `stylewarp.dtw` (python/stylewarp/_dtw.py).

use ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::{RunLimits, SlopeMode, StepRule, StylewarpError, Window};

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
        (None, None, None) => Ok(Window::full(n, m)),
        (None, _, _) => Err(StylewarpError::InvalidWindow(
            "give both lo and hi of window=(lo, hi)".to_string(),
        )),
    }
}

/// The step rule from the keyword arguments.
fn build_rule(
    n: usize,
    m: usize,
    max_run: Option<usize>,
    slope_weight: Option<f64>,
    slope_weight_mode: &str,
) -> Result<StepRule, StylewarpError> {
    let mode = match slope_weight_mode {
        "local" => SlopeMode::Local,
        "accumulated" => SlopeMode::Accumulated,
        other => {
            return Err(StylewarpError::InvalidParameter {
                name: "slope_weight_mode",
                reason: format!("must be \"local\" or \"accumulated\", got {other:?}"),
            })
        }
    };
    match (max_run, slope_weight) {
        (Some(_), Some(_)) => Err(StylewarpError::InvalidParameter {
            name: "max_run",
            reason: "max_run and slope_weight are exclusive; give one of them".to_string(),
        }),
        (Some(l), None) => Ok(StepRule::MaxRun(RunLimits::uniform(l, n, m))),
        (None, Some(k)) => Ok(StepRule::SlopeWeight { k, mode }),
        (None, None) => Ok(StepRule::Symmetric),
    }
}

/// Windowed DTW of `x` (n × d) and `y` (m × d); returns `(path, cost, distance)`.
#[pyfunction]
#[pyo3(signature = (x, y, *, band=None, lo=None, hi=None, max_run=None, slope_weight=None, slope_weight_mode="local"))]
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
) -> PyResult<(Bound<'py, PyArray2<i64>>, f64, f64)> {
    let (xv, yv) = (x.as_array(), y.as_array());
    let (n, m) = (xv.nrows(), yv.nrows());
    if n == 0 || m == 0 {
        return Err(to_py(StylewarpError::EmptyInput {
            what: if n == 0 { "x" } else { "y" },
        }));
    }
    let window = build_window(n, m, band, lo, hi).map_err(to_py)?;
    let rule = build_rule(n, m, max_run, slope_weight, slope_weight_mode).map_err(to_py)?;
    let alignment = py
        .detach(|| crate::dtw(xv, yv, &window, &rule))
        .map_err(to_py)?;
    let cells = &alignment.path;
    let path = Array2::from_shape_fn(
        (cells.len(), 2),
        |(r, c)| if c == 0 { cells[r].0 } else { cells[r].1 } as i64,
    );
    Ok((path.into_pyarray(py), alignment.cost, alignment.distance))
}

/// Adds the DTW functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dtw, m)?)
}
