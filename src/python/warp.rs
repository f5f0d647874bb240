//! Bindings of the warp of a take onto another timeline: [`crate::warp::bracket_dots`] and
//! [`crate::warp::warp_frames`].

use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::warp;

/// The dot products (n, J) of the rotations (m, J, 4) bracketing each fractional frame of `times` (n,)
/// (`warp_frames` takes them and their arccos). The GIL is released.
#[pyfunction]
fn bracket_dots<'py>(
    py: Python<'py>,
    quaternions: PyReadonlyArray3<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (q, t) = (quaternions.as_array(), times.as_array());
    let dots = py.detach(|| warp::bracket_dots(q, t)).map_err(to_py)?;
    Ok(dots.into_pyarray(py))
}

/// Rotations (n, J, 4) and translations (n, J, 3), as returned to Python.
type Frames<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray3<f64>>);

/// A take (rotations (m, J, 4), translations (m, J, 3)) resampled at `times` (n,): slerp (shorter arc,
/// normalised as a Motion's check leaves it) and lerp, given `bracket_dots` and their `theta` =
/// arccos(clip(|dots|)). The same bits as `stylewarp._quaternion.slerp_at` and `lerp_at`. The GIL is
/// released.
#[pyfunction]
fn warp_frames<'py>(
    py: Python<'py>,
    quaternions: PyReadonlyArray3<'py, f64>,
    positions: PyReadonlyArray3<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
    dots: PyReadonlyArray2<'py, f64>,
    theta: PyReadonlyArray2<'py, f64>,
) -> PyResult<Frames<'py>> {
    let (q, p, t) = (
        quaternions.as_array(),
        positions.as_array(),
        times.as_array(),
    );
    let (d, a) = (dots.as_array(), theta.as_array());
    let (wq, wp) = py
        .detach(|| warp::warp_frames(q, p, t, d, a))
        .map_err(to_py)?;
    Ok((wq.into_pyarray(py), wp.into_pyarray(py)))
}

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(bracket_dots, m)?)?;
    m.add_function(wrap_pyfunction!(warp_frames, m)?)
}
