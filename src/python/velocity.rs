//! Bindings of the velocity method's per-take steps and of the warp: [`crate::kinematics::hip_frame`],
//! [`crate::velocity::take_velocity`], [`crate::warp::bracket_dots`] and [`crate::warp::warp_frames`].

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::{kinematics, velocity, warp};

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

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(hip_frame, m)?)?;
    m.add_function(wrap_pyfunction!(take_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(bracket_dots, m)?)?;
    m.add_function(wrap_pyfunction!(warp_frames, m)?)
}
