//! Bindings of the repetition-aware method ([`mod@crate::repetitions`]) and of the cycle finder
//! ([`mod@crate::cycles`]): each is one call into the crate with the GIL released; the Python package
//! (`stylewarp.cycles`, `stylewarp._repetitions`) fits the eigenposture basis the cycles are found in, and
//! wraps the results.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::args::path_array;
use super::errors::to_py;
use super::interrupt::interruptible;
use super::methods::{memory_budget, PyRepetitions};
use super::velocity::motion_of;
use crate::control::RunControl;
use crate::cycles::{find_cycles as core_find_cycles, CycleParams, Cycles};
use crate::repetitions::{self as reps, RepetitionInputs};
use crate::StylewarpError;

/// Cycles as returned to Python: boundaries `(K + 1,)` (empty when none was found), period, strength,
/// reason.
type CycleTuple<'py> = (Bound<'py, PyArray1<i64>>, f64, f64, String);

/// A core [`Cycles`] as its Python tuple.
fn cycle_tuple(py: Python<'_>, found: Cycles) -> CycleTuple<'_> {
    let boundaries: Vec<i64> = found.boundaries.iter().map(|&b| b as i64).collect();
    (
        boundaries.into_pyarray(py),
        found.period,
        found.strength,
        found.reason,
    )
}

/// `find_cycles(coords, min_period, max_period, cycle_threshold, min_cycles)`: the cycles of an (n, d)
/// series, periods in frames: `(boundaries, period, strength, reason)`.
#[pyfunction]
fn find_cycles<'py>(
    py: Python<'py>,
    coords: PyReadonlyArray2<'py, f64>,
    min_period: f64,
    max_period: f64,
    cycle_threshold: f64,
    min_cycles: usize,
) -> PyResult<CycleTuple<'py>> {
    let c = coords.as_array();
    let params = CycleParams {
        min_period,
        max_period,
        threshold: cycle_threshold,
        min_cycles,
    };
    let found = py.detach(|| core_find_cycles(c, &params)).map_err(to_py)?;
    Ok(cycle_tuple(py, found))
}

/// `repetition_cycles(method, coords, frame_time)`: the cycles `method` (a `stylewarp.Repetitions`) uses
/// for a take of `frame_time` seconds per frame whose pose series (eigenposture coordinates) is `coords`.
#[pyfunction]
fn repetition_cycles<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyRepetitions>,
    coords: PyReadonlyArray2<'py, f64>,
    frame_time: f64,
) -> PyResult<CycleTuple<'py>> {
    let params = method.get().0;
    let c = coords.as_array();
    let found = py
        .detach(|| reps::take_cycles(&params, c, frame_time))
        .map_err(to_py)?;
    Ok(cycle_tuple(py, found))
}

/// Features of both takes and their spans (`None`: whole takes), as returned to Python.
type Features<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Option<((usize, usize), (usize, usize))>,
);

/// `repetition_features(method, reference, other)`: the velocity features of two `stylewarp.Motion`s and
/// their active spans (`None` for `rest_share` 0).
#[pyfunction]
fn repetition_features<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyRepetitions>,
    reference: &Bound<'py, PyAny>,
    other: &Bound<'py, PyAny>,
) -> PyResult<Features<'py>> {
    let params = method.get().0;
    let (a, b) = (motion_of(reference)?, motion_of(other)?);
    let (fx, fy, spans) = py
        .detach(|| reps::motion_features(&params, &a, &b))
        .map_err(to_py)?;
    Ok((fx.into_pyarray(py), fy.into_pyarray(py), spans))
}

/// An alignment as returned to Python: path (K, 2), cost, distance, time map (n,).
type MapTuple<'py> = (
    Bound<'py, PyArray2<i64>>,
    f64,
    f64,
    Bound<'py, PyArray1<f64>>,
);

/// `repetition_map(method, fx, fy, spans, boundaries, x, y, memory_limit=None)`: steps 3 and 4 of the
/// method on the features `fx`, `fy` (spans `None`: whole takes) and the other take's cycle boundaries
/// (empty: none): the path on the whole takes, the programme's cost, the plain distance of `x` and `y`
/// along the path and the time map. Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (method, fx, fy, spans, boundaries, x, y, memory_limit=None))]
#[allow(clippy::too_many_arguments)]
fn repetition_map<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyRepetitions>,
    fx: PyReadonlyArray2<'py, f64>,
    fy: PyReadonlyArray2<'py, f64>,
    spans: Option<((usize, usize), (usize, usize))>,
    boundaries: PyReadonlyArray1<'py, i64>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<MapTuple<'py>> {
    let params = method.get().0;
    let limit = memory_budget(memory_limit)?;
    let boundaries = super::args::boundary_frames(boundaries.as_array())?;
    let inputs = RepetitionInputs {
        reference_features: fx.as_array().to_owned(),
        other_features: fy.as_array().to_owned(),
        spans,
        cycles: Cycles {
            reason: if boundaries.is_empty() {
                "no cycles given".into()
            } else {
                String::new()
            },
            boundaries,
            period: f64::NAN,
            strength: f64::NAN,
        },
    };
    let (xv, yv) = (x.as_array(), y.as_array());
    let cells = xv.nrows().saturating_mul(yv.nrows());
    let (map, distance) = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        let map = reps::align_inputs(&params, &inputs, &control)?;
        if map
            .path
            .iter()
            .any(|&(i, j)| i >= xv.nrows() || j >= yv.nrows())
        {
            return Err(StylewarpError::ShapeMismatch(format!(
                "coordinates of {} and {} frames for features of {} and {} frames",
                xv.nrows(),
                yv.nrows(),
                inputs.reference_features.nrows(),
                inputs.other_features.nrows()
            )));
        }
        let distance = reps::path_distance(&map.path, xv, yv);
        Ok::<_, StylewarpError>((map, distance))
    })??;
    Ok((
        path_array(&map.path).into_pyarray(py),
        map.cost,
        distance,
        map.time_map.into_pyarray(py),
    ))
}

/// `repetition_series(method, x, y, memory_limit=None)`: the method on two series (n, d), (m, d) (the
/// cycles of `y` itself): `(path, cost, distance, time_map, cycles)`. Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (method, x, y, memory_limit=None))]
fn repetition_series<'py>(
    py: Python<'py>,
    method: &Bound<'py, PyRepetitions>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<(MapTuple<'py>, CycleTuple<'py>)> {
    let params = method.get().0;
    let limit = memory_budget(memory_limit)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let cells = xv.nrows().saturating_mul(yv.nrows());
    let (map, distance) = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        let map = reps::align_series(&params, xv, yv, &control)?;
        let distance = reps::path_distance(&map.path, xv, yv);
        Ok::<_, StylewarpError>((map, distance))
    })??;
    let cycles = cycle_tuple(py, map.cycles);
    Ok((
        (
            path_array(&map.path).into_pyarray(py),
            map.cost,
            distance,
            map.time_map.into_pyarray(py),
        ),
        cycles,
    ))
}

/// The cut indices (K,) and jumps (J, 3) of a path, as returned to Python.
type CutsAndJumps<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<i64>>);

/// `path_jumps(path)`: `(cuts, jumps)` of a (K, 2) path: the indices of the cells after every jump (where
/// the path is cut into monotone pieces) and `(J, 3)` `(reference frame entered, other frame before, other
/// frame after)` of every jump.
#[pyfunction]
fn path_jumps<'py>(
    py: Python<'py>,
    path: PyReadonlyArray2<'py, i64>,
) -> PyResult<CutsAndJumps<'py>> {
    let cells = super::path::cells(&path)?;
    let mut cuts = Vec::new();
    let mut start = 0;
    for piece in reps::path_segments(&cells) {
        if start > 0 {
            cuts.push(start as i64);
        }
        start += piece.len();
    }
    let jumps = reps::path_jumps(&cells);
    let table = ndarray::Array2::from_shape_fn((jumps.len(), 3), |(r, c)| {
        let (i, a, b) = jumps[r];
        [i, a, b][c] as i64
    });
    Ok((cuts.into_pyarray(py), table.into_pyarray(py)))
}

/// `cycle_high_pass(c, lag)`: the cycle finder's high-pass of an (n, d) series at the scale of `lag` frames
/// ([`crate::cycles::high_pass`]).
#[pyfunction]
fn cycle_high_pass<'py>(
    py: Python<'py>,
    c: PyReadonlyArray2<'py, f64>,
    lag: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v = c.as_array();
    let out = py
        .detach(|| crate::cycles::high_pass(v, lag))
        .map_err(to_py)?;
    Ok(out.into_pyarray(py))
}

/// `cycle_autocorrelation(c, lags)`: the cycle finder's normalised autocorrelation of an (n, d) series at
/// every lag, high-passed at that lag's scale ([`crate::cycles::autocorrelation`]).
#[pyfunction]
fn cycle_autocorrelation<'py>(
    py: Python<'py>,
    c: PyReadonlyArray2<'py, f64>,
    lags: Vec<usize>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let v = c.as_array();
    let out = py
        .detach(|| crate::cycles::autocorrelation(v, &lags))
        .map_err(to_py)?;
    Ok(out.into_pyarray(py))
}

/// `uniform_filter(values, size)`: `scipy.ndimage.uniform_filter1d(values, size, mode="nearest")` of a 1-D
/// array ([`crate::cycles::uniform_filter`]).
#[pyfunction]
fn uniform_filter<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
    size: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let v = values.as_array().to_vec();
    Ok(crate::cycles::uniform_filter(&v, size).into_pyarray(py))
}

/// Adds the repetition functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(find_cycles, m)?)?;
    m.add_function(wrap_pyfunction!(repetition_cycles, m)?)?;
    m.add_function(wrap_pyfunction!(repetition_features, m)?)?;
    m.add_function(wrap_pyfunction!(repetition_map, m)?)?;
    m.add_function(wrap_pyfunction!(repetition_series, m)?)?;
    m.add_function(wrap_pyfunction!(cycle_high_pass, m)?)?;
    m.add_function(wrap_pyfunction!(cycle_autocorrelation, m)?)?;
    m.add_function(wrap_pyfunction!(uniform_filter, m)?)?;
    m.add_function(wrap_pyfunction!(path_jumps, m)?)
}
