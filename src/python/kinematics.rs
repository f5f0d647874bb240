//! Bindings of [`crate::kinematics::forward_kinematics`] and [`crate::kinematics::hip_frame`].

use numpy::{IntoPyArray, PyArray3, PyReadonlyArray3};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::kinematics;

/// World positions and rotations (n, J, 3) and (n, J, 4), as returned to Python.
type WorldArrays<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray3<f64>>);

/// World positions (n, J, 3) and rotations (n, J, 4) of joints with parents `parents` (-1 for a root) from
/// their local unit rotations (n, J, 4) and translations (n, J, 3), joint by joint in `order` (parents
/// first). The same bits as the numpy formulas of `stylewarp._quaternion`. The GIL is released.
#[pyfunction]
fn forward_kinematics_world<'py>(
    py: Python<'py>,
    parents: Vec<i64>,
    order: Vec<usize>,
    local_q: PyReadonlyArray3<'py, f64>,
    local_t: PyReadonlyArray3<'py, f64>,
) -> PyResult<WorldArrays<'py>> {
    let (q, t) = (local_q.as_array(), local_t.as_array());
    let (x, r) = py
        .detach(|| kinematics::forward_kinematics(&parents, &order, q, t))
        .map_err(to_py)?;
    Ok((x.into_pyarray(py), r.into_pyarray(py)))
}

/// Hip-relative world positions (n, J, 3) and the mean facing direction (3,), as returned to Python.
type HipFrame<'py> = (Bound<'py, PyArray3<f64>>, [f64; 3]);

/// The hip-relative world positions (n, J, 3) of a take and its mean facing direction (3,): the local
/// rotations (n, J, 4) normalised, forward kinematics with the local translations (n, J, 3), joint by joint
/// in `order` (parents first), minus joint `hips`'s position; the mean of the hips' world rotation applied
/// to +Z. The same bits as `stylewarp.features.hip_relative_positions`'s numpy steps. The GIL is released.
#[pyfunction]
fn hip_frame<'py>(
    py: Python<'py>,
    parents: Vec<i64>,
    order: Vec<usize>,
    quaternions: PyReadonlyArray3<'py, f64>,
    translations: PyReadonlyArray3<'py, f64>,
    hips: usize,
) -> PyResult<HipFrame<'py>> {
    let (q, t) = (quaternions.as_array(), translations.as_array());
    let (rel, forward) = py
        .detach(|| kinematics::hip_frame(&parents, &order, q, t, hips))
        .map_err(to_py)?;
    Ok((rel.into_pyarray(py), forward))
}

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(forward_kinematics_world, m)?)?;
    m.add_function(wrap_pyfunction!(hip_frame, m)?)
}
