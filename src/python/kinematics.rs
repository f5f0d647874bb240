//! Binding of [`crate::kinematics::forward_kinematics`].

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

/// Adds the function to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(forward_kinematics_world, m)?)
}
