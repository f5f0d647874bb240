//! Bindings of the multi-level aligners and the batch: `_core.fastdtw`, `_core.adaptive_dtw` and
//! `_core.align_batch`, wrapped by `stylewarp.fastdtw`, `stylewarp.adaptive_dtw` and `stylewarp.align_batch`
//! (python/stylewarp/_multilevel.py). Each returns `(path, cost, distance)` tuples; the GIL is released
//! while the kernels run.

use ndarray::{Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyType;

use super::errors::to_py;
use crate::batch::{align_batch as core_batch, DtwRule, Method};
use crate::multilevel::{AdaptiveParams, Schedule};
use crate::{Alignment, SlopeMode, StylewarpError};

/// What a binding returns for one alignment: the `(K, 2)` int64 path, the cost and the plain distance.
type PyAlignment<'py> = (Bound<'py, PyArray2<i64>>, f64, f64);

fn to_tuple(py: Python<'_>, alignment: Alignment) -> PyAlignment<'_> {
    let flat: Vec<i64> = alignment
        .path
        .iter()
        .flat_map(|&(i, j)| [i as i64, j as i64])
        .collect();
    let path = Array2::from_shape_vec((alignment.path.len(), 2), flat)
        .expect("a path of K cells has 2K indices");
    (path.into_pyarray(py), alignment.cost, alignment.distance)
}

/// A non-negative count given as a Python int (negative values get a clear error instead of OverflowError).
fn count(value: i64, name: &'static str) -> Result<usize, StylewarpError> {
    usize::try_from(value).map_err(|_| StylewarpError::InvalidParameter {
        name,
        reason: format!("must be a non-negative integer, got {value}"),
    })
}

fn slope_mode(mode: &str) -> Result<SlopeMode, StylewarpError> {
    match mode {
        "local" => Ok(SlopeMode::Local),
        "accumulated" => Ok(SlopeMode::Accumulated),
        other => Err(StylewarpError::InvalidParameter {
            name: "slope_weight_mode",
            reason: format!("must be \"local\" or \"accumulated\", got {other:?}"),
        }),
    }
}

/// The adaptive parameters from the keyword arguments.
#[allow(clippy::too_many_arguments)]
fn adaptive_params(
    radius: i64,
    schedule: &str,
    max_run: i64,
    slope_weight: f64,
    slope_increment: f64,
    slope_weight_mode: &str,
    compensation_passes: i64,
    compensation_sigma: f64,
) -> Result<AdaptiveParams, StylewarpError> {
    let schedule = match schedule {
        "runs" => Schedule::runs(count(max_run, "max_run")?),
        "paper" => Schedule::PaperSlopeWeight {
            k0: slope_weight,
            increment: slope_increment,
            mode: slope_mode(slope_weight_mode)?,
        },
        other => {
            return Err(StylewarpError::InvalidParameter {
                name: "schedule",
                reason: format!("must be \"runs\" (the default) or \"paper\", got {other:?}"),
            })
        }
    };
    let params = AdaptiveParams::default()
        .radius(count(radius, "radius")?)
        .schedule(schedule)
        .compensation_passes(count(compensation_passes, "compensation_passes")?)
        .compensation_sigma(compensation_sigma);
    params.validate()?;
    Ok(params)
}

/// FastDTW of `x` (n × d) and `y` (m × d) with the given radius; returns `(path, cost, distance)`.
#[pyfunction]
#[pyo3(signature = (x, y, radius=1))]
fn fastdtw<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    radius: i64,
) -> PyResult<PyAlignment<'py>> {
    let radius = count(radius, "radius").map_err(to_py)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let alignment = py
        .detach(|| crate::fastdtw(xv, yv, radius))
        .map_err(to_py)?;
    Ok(to_tuple(py, alignment))
}

/// Adaptive DTW of `x` and `y`; returns `(path, cost, distance)`.
#[pyfunction]
#[pyo3(signature = (x, y, radius=10, schedule="runs", max_run=2, slope_weight=1.0, slope_increment=1.0,
    slope_weight_mode="accumulated", compensation_passes=2, compensation_sigma=8.0))]
#[allow(clippy::too_many_arguments)]
fn adaptive_dtw<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    y: PyReadonlyArray2<'py, f64>,
    radius: i64,
    schedule: &str,
    max_run: i64,
    slope_weight: f64,
    slope_increment: f64,
    slope_weight_mode: &str,
    compensation_passes: i64,
    compensation_sigma: f64,
) -> PyResult<PyAlignment<'py>> {
    let params = adaptive_params(
        radius,
        schedule,
        max_run,
        slope_weight,
        slope_increment,
        slope_weight_mode,
        compensation_passes,
        compensation_sigma,
    )
    .map_err(to_py)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let alignment = py
        .detach(|| crate::adaptive_dtw(xv, yv, &params))
        .map_err(to_py)?;
    Ok(to_tuple(py, alignment))
}

/// Aligns `xs[k]` with `ys[k]` for every k, in parallel; returns a list of `(path, cost, distance)`.
///
/// `max_run`/`slope_weight` apply to `method="dtw"` when given; for `"adaptive"` `max_run` and
/// `slope_weight` are the schedule's parameters (defaults 2 and 1.0 when not given).
#[pyfunction]
#[pyo3(signature = (xs, ys, method="adaptive", threads=None, *, radius=None, band=None, schedule="runs",
    max_run=None, slope_weight=None, slope_increment=1.0, slope_weight_mode=None, compensation_passes=2,
    compensation_sigma=8.0))]
#[allow(clippy::too_many_arguments)]
fn align_batch<'py>(
    py: Python<'py>,
    xs: Vec<PyReadonlyArray2<'py, f64>>,
    ys: Vec<PyReadonlyArray2<'py, f64>>,
    method: &str,
    threads: Option<i64>,
    radius: Option<i64>,
    band: Option<i64>,
    schedule: &str,
    max_run: Option<i64>,
    slope_weight: Option<f64>,
    slope_increment: f64,
    slope_weight_mode: Option<&str>,
    compensation_passes: i64,
    compensation_sigma: f64,
) -> PyResult<Vec<PyAlignment<'py>>> {
    let method = batch_method(
        method,
        radius,
        band,
        schedule,
        max_run,
        slope_weight,
        slope_increment,
        slope_weight_mode,
        compensation_passes,
        compensation_sigma,
    )
    .map_err(to_py)?;
    if xs.len() != ys.len() {
        return Err(to_py(StylewarpError::ShapeMismatch(format!(
            "xs has {} series but ys has {}; give one y per x",
            xs.len(),
            ys.len()
        ))));
    }
    let threads = threads
        .map(|t| count(t, "threads"))
        .transpose()
        .map_err(to_py)?;
    let pairs: Vec<(ArrayView2<f64>, ArrayView2<f64>)> = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x.as_array(), y.as_array()))
        .collect();
    let results = py
        .detach(|| core_batch(&pairs, &method, threads))
        .map_err(to_py)?;
    results
        .into_iter()
        .enumerate()
        .map(|(k, result)| match result {
            Ok(alignment) => Ok(to_tuple(py, alignment)),
            Err(err) => Err(with_pair_index(py, k, err)),
        })
        .collect()
}

/// The error of pair `k`, as the same exception class with the pair index in front of the message.
fn with_pair_index(py: Python<'_>, k: usize, err: StylewarpError) -> PyErr {
    let message = format!("pair {k}: {err}");
    let class: Bound<'_, PyType> = to_py(err).get_type(py);
    PyErr::from_type(class, message)
}

/// The batch method from the keyword arguments.
#[allow(clippy::too_many_arguments)]
fn batch_method(
    method: &str,
    radius: Option<i64>,
    band: Option<i64>,
    schedule: &str,
    max_run: Option<i64>,
    slope_weight: Option<f64>,
    slope_increment: f64,
    slope_weight_mode: Option<&str>,
    compensation_passes: i64,
    compensation_sigma: f64,
) -> Result<Method, StylewarpError> {
    let unused = |name: &'static str, given: bool| -> Result<(), StylewarpError> {
        if given {
            return Err(StylewarpError::InvalidParameter {
                name,
                reason: format!("does not apply to method={method:?}"),
            });
        }
        Ok(())
    };
    match method {
        "dtw" => {
            unused("radius", radius.is_some())?;
            let rule = match (max_run, slope_weight) {
                (Some(_), Some(_)) => {
                    return Err(StylewarpError::InvalidParameter {
                        name: "max_run",
                        reason: "max_run and slope_weight are exclusive; give one of them"
                            .to_string(),
                    })
                }
                (Some(l), None) => DtwRule::MaxRun(count(l, "max_run")?),
                (None, Some(k)) => DtwRule::SlopeWeight {
                    k,
                    mode: slope_mode(slope_weight_mode.unwrap_or("local"))?,
                },
                (None, None) => DtwRule::Symmetric,
            };
            let band = band.map(|b| count(b, "band")).transpose()?;
            Ok(Method::Dtw { band, rule })
        }
        "fastdtw" => {
            unused("band", band.is_some())?;
            unused("max_run", max_run.is_some())?;
            unused("slope_weight", slope_weight.is_some())?;
            Ok(Method::FastDtw {
                radius: count(radius.unwrap_or(1), "radius")?,
            })
        }
        "adaptive" => {
            unused("band", band.is_some())?;
            Ok(Method::Adaptive(adaptive_params(
                radius.unwrap_or(10),
                schedule,
                max_run.unwrap_or(2),
                slope_weight.unwrap_or(1.0),
                slope_increment,
                slope_weight_mode.unwrap_or("accumulated"),
                compensation_passes,
                compensation_sigma,
            )?))
        }
        other => Err(StylewarpError::InvalidParameter {
            name: "method",
            reason: format!("must be \"dtw\", \"fastdtw\" or \"adaptive\", got {other:?}"),
        }),
    }
}

/// Adds the multi-level functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fastdtw, m)?)?;
    m.add_function(wrap_pyfunction!(adaptive_dtw, m)?)?;
    m.add_function(wrap_pyfunction!(align_batch, m)?)
}
