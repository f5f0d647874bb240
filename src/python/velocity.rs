//! Binding of the velocity method's per-take features, [`crate::velocity::take_velocity`].

use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray3};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::velocity;

/// Velocity features (n, 3J) and mean joint speed (n,), as returned to Python.
type VelocityArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// A take's velocity features (n, 3J) and mean joint speed (n,) from its hip-relative joint positions
/// `rel` (n, J, 3): the features are the Gaussian-derivative velocity (correlation `weights`, mode
/// "nearest") of `rel` turned by `turn` = (cos, sin) about the vertical (None: not turned), scaled to unit
/// mean spread; the speed is the mean norm of the joints' velocities of `rel` itself. The same bits as
/// `stylewarp.features.gaussian_velocity` and `joint_speed` with scipy's filter. The GIL is released.
#[pyfunction]
#[pyo3(signature = (rel, turn, weights))]
fn take_velocity<'py>(
    py: Python<'py>,
    rel: PyReadonlyArray3<'py, f64>,
    turn: Option<(f64, f64)>,
    weights: PyReadonlyArray1<'py, f64>,
) -> PyResult<VelocityArrays<'py>> {
    let rel = rel.as_array();
    let weights = weights.as_array().to_vec();
    let (features, speed) = py
        .detach(|| velocity::take_velocity(rel, turn, &weights))
        .map_err(to_py)?;
    Ok((features.into_pyarray(py), speed.into_pyarray(py)))
}

/// Adds the function to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(take_velocity, m)?)
}
