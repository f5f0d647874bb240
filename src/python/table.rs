//! Bindings of the BVH helpers: [`crate::table::parse_number_table`] (the MOTION-block reader) and
//! [`crate::euler::intrinsic_euler_to_quaternions`].

use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::{euler, table};

/// Parses whitespace-separated numbers into an (n_rows, n_cols) float64 array: one row per non-blank line,
/// exact counts, finite values. `first_line` is the 1-based file line number of the text's first line, used
/// in MalformedFileError messages. The GIL is released.
#[pyfunction]
fn parse_number_table<'py>(
    py: Python<'py>,
    text: &str,
    first_line: usize,
    n_rows: usize,
    n_cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let parsed = py
        .detach(|| table::parse_number_table(text, first_line, n_rows, n_cols))
        .map_err(to_py)?;
    Ok(parsed.into_pyarray(py))
}

/// Quaternions (m, 4), scalar last, of intrinsic Euler angles (m, len(order)) in degrees; `order` is 1 to 3
/// upper-case axes, e.g. "ZXY" (as scipy's `Rotation.from_euler(order, angles, degrees=True)`). The GIL is
/// released.
#[pyfunction]
fn intrinsic_euler_to_quaternions<'py>(
    py: Python<'py>,
    angles: PyReadonlyArray2<'py, f64>,
    order: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let angles = angles.as_array();
    let q = py
        .detach(|| euler::intrinsic_euler_to_quaternions(angles, order))
        .map_err(to_py)?;
    Ok(q.into_pyarray(py))
}

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(parse_number_table, m)?)?;
    m.add_function(wrap_pyfunction!(intrinsic_euler_to_quaternions, m)?)
}
