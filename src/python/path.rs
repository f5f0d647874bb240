//! Bindings of [`crate::path`]: `_core.time_map(path, n, m)` and `_core.path_statistics(path)`.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::path::{runs, time_map as core_time_map, validate_path, PathStatistics, RunKind};
use crate::StylewarpError;

/// A `(K, 2)` integer path as cells, refusing other shapes and negative indices.
pub(crate) fn cells(
    path: &PyReadonlyArray2<'_, i64>,
) -> Result<Vec<(usize, usize)>, StylewarpError> {
    let view = path.as_array();
    if view.ncols() != 2 {
        return Err(StylewarpError::InvalidParameter {
            name: "path",
            reason: format!("a warping path has shape (K, 2); got {:?}", view.shape()),
        });
    }
    view.rows()
        .into_iter()
        .enumerate()
        .map(
            |(k, row)| match (usize::try_from(row[0]), usize::try_from(row[1])) {
                (Ok(i), Ok(j)) => Ok((i, j)),
                _ => Err(StylewarpError::InvalidParameter {
                    name: "path",
                    reason: format!("cell {k} = ({}, {}) has a negative index", row[0], row[1]),
                }),
            },
        )
        .collect()
}

/// The time map of a path of an `n × m` problem: `(n,)` fractional frames of the second series.
#[pyfunction]
fn time_map<'py>(
    py: Python<'py>,
    path: PyReadonlyArray2<'py, i64>,
    n: usize,
    m: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let cells = cells(&path)?;
    Ok(core_time_map(&cells, n, m)?.into_pyarray(py))
}

/// The step counts and longest holds and skips of a path (validated against its own last cell), as a dict.
#[pyfunction]
fn path_statistics<'py>(
    py: Python<'py>,
    path: PyReadonlyArray2<'py, i64>,
) -> PyResult<Bound<'py, PyDict>> {
    let cells = cells(&path)?;
    let (n, m) = cells.last().map(|&(i, j)| (i + 1, j + 1)).unwrap_or((0, 0));
    validate_path(&cells, n, m)?;
    let s = PathStatistics::of(&cells);
    let d = PyDict::new(py);
    d.set_item("n_steps", s.n_steps)?;
    d.set_item("diagonal_steps", s.diagonal_steps)?;
    d.set_item("vertical_steps", s.vertical_steps)?;
    d.set_item("horizontal_steps", s.horizontal_steps)?;
    d.set_item("longest_hold", s.longest_hold)?;
    d.set_item("longest_skip", s.longest_skip)?;
    d.set_item("longest_run", s.longest_run())?;
    d.set_item("non_diagonal_share", s.non_diagonal_share())?;
    Ok(d)
}

/// `y` (m × d) compensated towards `x` (n × d) along `path`: the style's per-feature gain (clipped to [0.5, 2])
/// and slow offset (a Gaussian of `sigma` frames) removed — the model of Adaptive DTW's compensation, used by
/// the velocity method's refinements. The GIL is released.
#[pyfunction]
fn compensate<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    path: PyReadonlyArray2<'py, i64>,
    sigma: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cells = cells(&path)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let out = py.detach(|| crate::multilevel::compensate(xv, yv, &cells, sigma))?;
    Ok(out.into_pyarray(py))
}

/// The maximal runs of holds and skips of a path (validated against its own last cell): a `(R, 3)` int64
/// array of `(kind, first step, steps)`, kind 0 for a hold (`(1, 0)` steps) and 1 for a skip (`(0, 1)`).
#[pyfunction]
fn path_runs<'py>(
    py: Python<'py>,
    path: PyReadonlyArray2<'py, i64>,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let cells = cells(&path)?;
    let (n, m) = cells.last().map(|&(i, j)| (i + 1, j + 1)).unwrap_or((0, 0));
    validate_path(&cells, n, m)?;
    let found = runs(&cells);
    let table = ndarray::Array2::from_shape_fn((found.len(), 3), |(r, c)| {
        let run = found[r];
        match c {
            0 => i64::from(run.kind == RunKind::Skip),
            1 => run.start as i64,
            _ => run.len as i64,
        }
    });
    Ok(table.into_pyarray(py))
}

/// Adds the path functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(compensate, m)?)?;
    m.add_function(wrap_pyfunction!(path_runs, m)?)?;
    m.add_function(wrap_pyfunction!(time_map, m)?)?;
    m.add_function(wrap_pyfunction!(path_statistics, m)?)
}
