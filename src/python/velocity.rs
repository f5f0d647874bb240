//! Bindings of the velocity method ([`mod@crate::velocity_align`]): the per-take preparation, the alignment of
//! two prepared takes, the series variant, and its stages that stay public in Python (the Gaussian filter,
//! active spans, joint weights, time-map smoothing, the path of a time map). Each is one call into the
//! crate with the GIL released; the Python package only forwards arguments and wraps the results.

use ndarray::Array1;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use pyo3::prelude::*;

use super::args::path_array;
use super::errors::to_py;
use super::interrupt::interruptible;
use super::methods::{memory_budget, PyVelocity};
use crate::bvh_motion::Channel;
use crate::control::RunControl;
use crate::motion::{Motion, Skeleton};
use crate::velocity::correlate_nearest;
use crate::velocity_align::{self as va, PreparedTake};
use crate::StylewarpError;

/// A `stylewarp.Motion`'s skeleton and arrays as a crate [`Motion`] (the channels and End Sites, which the
/// alignment does not use, left out).
pub(crate) fn motion_of(take: &Bound<'_, PyAny>) -> PyResult<Motion> {
    let parents: Vec<i64> = take.getattr("parents")?.call_method0("tolist")?.extract()?;
    let names: Vec<String> = take.getattr("joint_names")?.extract()?;
    let offsets: PyReadonlyArray2<'_, f64> = take.getattr("offsets")?.extract()?;
    let quaternions: PyReadonlyArray3<'_, f64> = take.getattr("quaternions")?.extract()?;
    let positions: PyReadonlyArray3<'_, f64> = take.getattr("positions")?.extract()?;
    let frame_time: f64 = take.getattr("frame_time")?.extract()?;
    let n = names.len();
    let skeleton = Skeleton {
        names,
        parents,
        offsets: offsets.as_array().to_owned(),
        channels: vec![Vec::<Channel>::new(); n],
        end_sites: Vec::new(),
    };
    Ok(Motion::new(
        skeleton,
        quaternions.as_array().to_owned(),
        positions.as_array().to_owned(),
        frame_time,
    )?)
}

/// A prepared take as returned to Python: features (n, d), span (first, last), columns per joint.
type Prepared<'py> = (Bound<'py, PyArray2<f64>>, (usize, usize), usize);

/// `velocity_prepare(method, take, coords=None)`: the velocity features (n, d) of a `stylewarp.Motion` under
/// `method` (a `stylewarp.Velocity`), its active span (first, last) and the columns per joint (3 for joint
/// positions, 1 for coordinates); `coords` (n, r): its eigenposture coordinates, for
/// `features="eigenpostures"`.
#[pyfunction]
#[pyo3(signature = (method, take, coords=None))]
fn velocity_prepare<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyVelocity>,
    take: &Bound<'py, PyAny>,
    coords: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Prepared<'py>> {
    let params = method.get().0;
    let motion = motion_of(take)?;
    let coords = coords.as_ref().map(|c| c.as_array());
    let prepared = py
        .detach(|| va::prepare(&params, &motion, coords))
        .map_err(to_py)?;
    Ok((
        prepared.features.into_pyarray(py),
        prepared.span,
        prepared.group,
    ))
}

/// A velocity map as returned to Python: time map (n,), raw time map (n,), path (K, 2), cost.
type MapArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<i64>>,
    f64,
);

/// `velocity_map(method, reference, other, x=None, y=None, rest_tempo=1.0, memory_limit=None)`: the
/// alignment of two prepared takes (`velocity_prepare`'s tuples): the smoothed time map, the raw one, the
/// velocity DTW's path on the whole takes and its cost. `x`, `y`: the takes' eigenposture coordinates, for
/// the refinements; `rest_tempo=None` stretches the rests. Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (method, reference, other, x=None, y=None, rest_tempo=Some(1.0), memory_limit=None))]
#[allow(clippy::too_many_arguments)]
fn velocity_map<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyVelocity>,
    reference: (PyReadonlyArray2<'py, f64>, (usize, usize), usize),
    other: (PyReadonlyArray2<'py, f64>, (usize, usize), usize),
    x: Option<PyReadonlyArray2<'py, f64>>,
    y: Option<PyReadonlyArray2<'py, f64>>,
    rest_tempo: Option<f64>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<MapArrays<'py>> {
    let params = method.get().0;
    let limit = memory_budget(memory_limit)?;
    let take = |(features, span, group): &(PyReadonlyArray2<'py, f64>, (usize, usize), usize)| {
        PreparedTake {
            features: features.as_array().to_owned(),
            span: *span,
            group: *group,
        }
    };
    let (a, b) = (take(&reference), take(&other));
    let coords = match (&x, &y) {
        (Some(x), Some(y)) => Some((x.as_array(), y.as_array())),
        (None, None) => None,
        _ => {
            return Err(to_py(StylewarpError::InvalidParameter {
                name: "x",
                reason: "give the coordinates of both takes or of neither".into(),
            }))
        }
    };
    let cells = a.features.nrows().saturating_mul(b.features.nrows());
    let map = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        va::align_prepared(&params, &a, &b, coords, rest_tempo, &control)
    })??;
    Ok((
        map.time_map.into_pyarray(py),
        map.raw_time_map.into_pyarray(py),
        path_array(&map.path).into_pyarray(py),
        map.cost,
    ))
}

/// A series alignment as returned to Python: time map (n,), the path it follows (K, 2), cost, distance.
type SeriesArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<i64>>,
    f64,
    f64,
);

/// `velocity_series(method, x, y, memory_limit=None)`: the velocity method on two series (n, d), (m, d):
/// the smoothed time map, the path it follows, the velocity DTW's cost and the plain distance between `x`
/// and `y` along that path. Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (method, x, y, memory_limit=None))]
fn velocity_series<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyVelocity>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<SeriesArrays<'py>> {
    let params = method.get().0;
    let limit = memory_budget(memory_limit)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let cells = xv.nrows().saturating_mul(yv.nrows());
    let (map, alignment) = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        let map = va::align_series(&params, xv, yv, &control)?;
        let alignment = va::series_alignment_of(&map, xv, yv)?;
        Ok::<_, StylewarpError>((map, alignment))
    })??;
    Ok((
        map.time_map.into_pyarray(py),
        path_array(&alignment.path).into_pyarray(py),
        alignment.cost,
        alignment.distance,
    ))
}

/// Velocity features (n, 3J) and mean joint speed (n,), as returned to Python.
type FeaturesAndSpeed<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// `motion_velocity(take, sigma)`: a `stylewarp.Motion`'s velocity features (n, 3J) (hip-relative joint
/// positions in its mean heading, Gaussian derivative of `sigma` frames, unit mean spread) and mean joint
/// speed (n,).
#[pyfunction]
fn motion_velocity<'py>(
    py: Python<'py>,
    take: &Bound<'py, PyAny>,
    sigma: f64,
) -> PyResult<FeaturesAndSpeed<'py>> {
    let motion = motion_of(take)?;
    let v = py
        .detach(|| va::motion_velocity(&motion, sigma))
        .map_err(to_py)?;
    Ok((v.features.into_pyarray(py), v.speed.into_pyarray(py)))
}

/// `gaussian_filter(values, sigma, order)`: `scipy.ndimage.gaussian_filter1d(values, sigma, axis=0,
/// order=order, mode="nearest")` of an (n, d) array (order 0 or 1; `sigma > 0`).
#[pyfunction]
fn gaussian_filter<'py>(
    py: Python<'py>,
    values: PyReadonlyArray2<'py, f64>,
    sigma: f64,
    order: u8,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v = values.as_array();
    let out = py
        .detach(|| correlate_nearest(v, &va::gaussian_weights(sigma, order)?))
        .map_err(to_py)?;
    Ok(out.into_pyarray(py))
}

/// `series_velocity(series, sigma)`: the velocity of an (n, d) series (Gaussian derivative of `sigma`
/// frames; central differences for 0) scaled to unit mean spread.
#[pyfunction]
fn series_velocity<'py>(
    py: Python<'py>,
    series: PyReadonlyArray2<'py, f64>,
    sigma: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let s = series.as_array();
    let out = py.detach(|| va::series_velocity(s, sigma)).map_err(to_py)?;
    Ok(out.into_pyarray(py))
}

/// `derivative(series, sigma)`: the velocity of an (n, d) series without scaling.
#[pyfunction]
fn derivative<'py>(
    py: Python<'py>,
    series: PyReadonlyArray2<'py, f64>,
    sigma: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let s = series.as_array();
    let out = py.detach(|| va::derivative(s, sigma)).map_err(to_py)?;
    Ok(out.into_pyarray(py))
}

/// `active_span(speed, share)`: the first and last frame whose speed reaches `share` of its 95th
/// percentile.
#[pyfunction]
fn active_span(speed: PyReadonlyArray1<'_, f64>, share: f64) -> PyResult<(usize, usize)> {
    let s = speed.as_array().to_vec();
    Ok(va::active_span(&s, share)?)
}

/// Two weighted feature arrays, as returned to Python.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// `activity_weighted(reference, other, power, group, common_scale=False)`: both takes' features with each
/// group of columns weighted by the reference's RMS speed of it to `power`, each scaled back to unit mean
/// spread (with `common_scale`, both divided by the weighted reference's spread).
#[pyfunction]
#[pyo3(signature = (reference, other, power, group, common_scale=false))]
fn activity_weighted<'py>(
    py: Python<'py>,
    reference: PyReadonlyArray2<'py, f64>,
    other: PyReadonlyArray2<'py, f64>,
    power: f64,
    group: usize,
    common_scale: bool,
) -> PyResult<Pair<'py>> {
    let (a, b) = va::activity_weighted(
        reference.as_array(),
        other.as_array(),
        power,
        group,
        common_scale,
    )?;
    Ok((a.into_pyarray(py), b.into_pyarray(py)))
}

/// `smooth_time_map(time_map, sigma, m=None)`: the map smoothed by a Gaussian of `sigma` frames (point
/// reflection at the ends), monotone, clipped to [0, m − 1].
#[pyfunction]
#[pyo3(signature = (time_map, sigma, m=None))]
fn smooth_time_map<'py>(
    py: Python<'py>,
    time_map: PyReadonlyArray1<'py, f64>,
    sigma: f64,
    m: Option<usize>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let t = time_map.as_array().to_vec();
    Ok(Array1::from(va::smooth_time_map(&t, sigma, m)?).into_pyarray(py))
}

/// `span_time_map(active_map, span, n, m, sigma, rest_tempo)`: the full map from the active spans' map.
#[pyfunction]
fn span_time_map<'py>(
    py: Python<'py>,
    active_map: PyReadonlyArray1<'py, f64>,
    span: (usize, usize),
    n: usize,
    m: usize,
    sigma: f64,
    rest_tempo: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let t = active_map.as_array().to_vec();
    Ok(Array1::from(va::span_time_map(&t, span, n, m, sigma, rest_tempo)?).into_pyarray(py))
}

/// `path_of_time_map(time_map, m)`: the warping path (K, 2) a monotone time map follows.
#[pyfunction]
fn path_of_time_map<'py>(
    py: Python<'py>,
    time_map: PyReadonlyArray1<'py, f64>,
    m: usize,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let t = time_map.as_array().to_vec();
    let path = va::path_of_time_map(&t, m)?;
    Ok(path_array(&path).into_pyarray(py))
}

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MAX_SIGMA_FRAMES", crate::method::MAX_SIGMA_FRAMES)?;
    m.add_function(wrap_pyfunction!(velocity_prepare, m)?)?;
    m.add_function(wrap_pyfunction!(velocity_map, m)?)?;
    m.add_function(wrap_pyfunction!(velocity_series, m)?)?;
    m.add_function(wrap_pyfunction!(motion_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(gaussian_filter, m)?)?;
    m.add_function(wrap_pyfunction!(series_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(derivative, m)?)?;
    m.add_function(wrap_pyfunction!(active_span, m)?)?;
    m.add_function(wrap_pyfunction!(activity_weighted, m)?)?;
    m.add_function(wrap_pyfunction!(smooth_time_map, m)?)?;
    m.add_function(wrap_pyfunction!(span_time_map, m)?)?;
    m.add_function(wrap_pyfunction!(path_of_time_map, m)?)
}
