//! Bindings of [`crate::linearize`]: `linearize(q, means=None)`, `delinearize(features, means)` and
//! `grouped_means(q, matches, n_groups, weights=None)`.

use ndarray::{ArrayViewD, Dimension, Ix2, Ix3};
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArray3, PyArrayLikeDyn};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::errors::to_py;
use crate::{linearize as core, StylewarpError};

/// Any array-like of numbers, converted to float64 by numpy.
type FloatArray<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
/// `(features, means)` as returned to Python.
type FeaturesAndMeans<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);
/// `(means, spread)` of [`grouped_means`] as returned to Python.
type MeansAndSpread<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<f64>>);

/// `view` as a `D`-dimensional array, or an error naming the expected shape.
fn with_ndim<'a, D: Dimension>(
    view: ArrayViewD<'a, f64>,
    name: &str,
    expected: &str,
) -> PyResult<ndarray::ArrayView<'a, f64, D>> {
    let shape = view.shape().to_vec();
    view.into_dimensionality::<D>().map_err(|_| {
        to_py(StylewarpError::ShapeMismatch(format!(
            "{name} must have shape {expected}; got {shape:?}"
        )))
    })
}

/// Rotation-vector features of joint rotations about each joint's mean rotation.
///
/// q: (n_frames, n_joints, 4) unit quaternions, scalar last (x, y, z, w); signs do not matter, near-unit
/// quaternions (norm within 1e-3) are normalised. means: optional (n_joints, 4) mean rotations (e.g. those
/// of a reference take) so that several takes share one space; fitted on q when omitted (Markley's mean
/// refined by Karcher iterations to 1e-12 rad). Returns (features, means): features (n_frames, 3*n_joints),
/// columns 3j..3j+2 = rotation vector of means[j]^-1 * q[:, j] (as scipy's Rotation.as_rotvec); means
/// (n_joints, 4), w >= 0. Raises InvalidInputError (a ValueError) on NaN, non-unit quaternions (naming the
/// frame and joint) or wrong shapes; NotConvergedError if a mean does not converge.
#[pyfunction]
#[pyo3(signature = (q, means = None))]
fn linearize<'py>(
    py: Python<'py>,
    q: FloatArray<'py>,
    means: Option<FloatArray<'py>>,
) -> PyResult<FeaturesAndMeans<'py>> {
    let q = with_ndim::<Ix3>(q.as_array(), "q", "(n_frames, n_joints, 4)")?;
    let means = means
        .as_ref()
        .map(|m| with_ndim::<Ix2>(m.as_array(), "means", "(n_joints, 4)"))
        .transpose()?;
    let (features, means) = py.detach(|| core::linearize(q, means)).map_err(to_py)?;
    Ok((features.into_pyarray(py), means.into_pyarray(py)))
}

/// Quaternions (n_frames, n_joints, 4), scalar last, from features (n_frames, 3*n_joints) and means
/// (n_joints, 4): q[:, j] = means[j] * exp(features[:, 3j:3j+3]), the exact inverse of linearize (up to the
/// irrelevant sign of each quaternion). Raises InvalidInputError on NaN or mismatched shapes.
#[pyfunction]
fn delinearize<'py>(
    py: Python<'py>,
    features: FloatArray<'py>,
    means: FloatArray<'py>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let features = with_ndim::<Ix2>(features.as_array(), "features", "(n_frames, 3 * n_joints)")?;
    let means = with_ndim::<Ix2>(means.as_array(), "means", "(n_joints, 4)")?;
    let q = py
        .detach(|| core::delinearize(features, means))
        .map_err(to_py)?;
    Ok(q.into_pyarray(py))
}

/// Karcher means of groups of joint rotations (the averaging step of `stylewarp.average_motion`, the pose
/// blend of `stylewarp.blend`).
///
/// q: (n_rows, n_joints, 4) unit quaternions, scalar last (signs do not matter). matches: (n_matches, 2)
/// int64 pairs (group, row), group < n_groups, row < n_rows; every group needs at least one row. weights:
/// None (equal weights) or (n_matches,) finite weights >= 0, one per match, not all 0 in a group: the
/// weighted Karcher mean. Returns (means, spread): means (n_groups, n_joints, 4), the sign-blind Karcher mean
/// of each joint over the group's rows (w >= 0); spread (n_groups, n_joints), the (weighted) mean geodesic
/// distance (radians) of those rotations to it. Groups run in parallel with the GIL released. Raises
/// InvalidInputError on bad shapes, quaternions, matches or weights (naming the match, the weight or the
/// group); NotConvergedError if a mean does not converge.
#[pyfunction]
#[pyo3(signature = (q, matches, n_groups, weights=None))]
fn grouped_means<'py>(
    py: Python<'py>,
    q: FloatArray<'py>,
    matches: PyReadonlyArray2<'py, i64>,
    n_groups: usize,
    weights: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<MeansAndSpread<'py>> {
    let q = with_ndim::<Ix3>(q.as_array(), "q", "(n_rows, n_joints, 4)")?;
    let matches = matches.as_array();
    let weights = weights.as_ref().map(|w| w.as_array());
    let (means, spread) = py
        .detach(|| core::grouped_means(q, matches, n_groups, weights))
        .map_err(to_py)?;
    Ok((means.into_pyarray(py), spread.into_pyarray(py)))
}

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(delinearize, m)?)?;
    m.add_function(wrap_pyfunction!(grouped_means, m)?)?;
    Ok(())
}
