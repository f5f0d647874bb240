//! Bindings of the multi-level aligners and the batch: `_core.fastdtw`, `_core.adaptive_dtw` and
//! `_core.align_batch`, wrapped by `stylewarp.fastdtw`, `stylewarp.adaptive_dtw` and `stylewarp.align_batch`
//! (python/stylewarp/_multilevel.py). Each returns `(path, cost, distance)` tuples; the GIL is released
//! while the kernels run.

use ndarray::ArrayView2;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyType;

use super::args::{count, dtw_rule, slope_mode, to_tuple, AdaptiveArgs, PyAlignment};
use super::errors::to_py;
use super::interrupt::interruptible;
use crate::batch::{align_batch_with as core_batch, Method};
use crate::control::{RunControl, DEFAULT_MEMORY_LIMIT};
use crate::StylewarpError;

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
    let cells = multilevel_cells(xv.nrows(), yv.nrows(), radius, 1);
    let alignment = interruptible(py, cells, |cancel| {
        crate::fastdtw_with(xv, yv, radius, &RunControl::default().cancel(cancel))
    })?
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
    let params = AdaptiveArgs {
        radius,
        schedule,
        max_run,
        slope_weight,
        slope_increment,
        slope_weight_mode,
        compensation_passes,
        compensation_sigma,
    }
    .params()
    .map_err(to_py)?;
    let (xv, yv) = (x.as_array(), y.as_array());
    let cells = multilevel_cells(
        xv.nrows(),
        yv.nrows(),
        params.radius,
        params.compensation_passes + 1,
    );
    let alignment = interruptible(py, cells, |cancel| {
        crate::adaptive_dtw_with(xv, yv, &params, &RunControl::default().cancel(cancel))
    })?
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
    compensation_sigma=8.0, memory_limit=None))]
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
    memory_limit: Option<usize>,
) -> PyResult<Vec<PyAlignment<'py>>> {
    let method = BatchArgs {
        radius,
        band,
        schedule,
        max_run,
        slope_weight,
        slope_increment,
        slope_weight_mode,
        compensation_passes,
        compensation_sigma,
    }
    .method(method)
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
    let limit = memory_limit.unwrap_or(DEFAULT_MEMORY_LIMIT);
    // One worker for the whole batch: always interruptible.
    let results = interruptible(py, usize::MAX, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        core_batch(&pairs, &method, threads, &control)
    })?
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

/// A rough count of the DP cells of a multi-level alignment (`passes` finest-level refinements of a window
/// about `4·(radius + 1)` cells wide, the coarser levels adding as much again), for [`interruptible`].
fn multilevel_cells(n: usize, m: usize, radius: usize, passes: usize) -> usize {
    n.saturating_add(m)
        .saturating_mul(radius.saturating_add(1))
        .saturating_mul(8)
        .saturating_mul(passes)
}

/// The error of pair `k`, as the same exception class with the pair index in front of the message.
fn with_pair_index(py: Python<'_>, k: usize, err: StylewarpError) -> PyErr {
    let message = format!("pair {k}: {err}");
    let class: Bound<'_, PyType> = to_py(err).get_type(py);
    PyErr::from_type(class, message)
}

/// The keyword arguments of `align_batch`: those of every method, `None` where the method's own default
/// applies (`max_run`, `slope_weight` and `slope_weight_mode` mean different things for `"dtw"` and
/// `"adaptive"`).
struct BatchArgs<'a> {
    radius: Option<i64>,
    band: Option<i64>,
    schedule: &'a str,
    max_run: Option<i64>,
    slope_weight: Option<f64>,
    slope_increment: f64,
    slope_weight_mode: Option<&'a str>,
    compensation_passes: i64,
    compensation_sigma: f64,
}

impl BatchArgs<'_> {
    /// The batch method named `method`, refusing the arguments that do not apply to it.
    fn method(&self, method: &str) -> Result<Method, StylewarpError> {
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
                unused("radius", self.radius.is_some())?;
                // The mode is checked even without a slope weight, as `stylewarp.dtw` does.
                let mode = slope_mode(self.slope_weight_mode.unwrap_or("local"))?;
                let max_run = self.max_run.map(|l| count(l, "max_run")).transpose()?;
                let rule = dtw_rule(max_run, self.slope_weight, mode)?;
                let band = self.band.map(|b| count(b, "band")).transpose()?;
                Ok(Method::Dtw { band, rule })
            }
            "fastdtw" => {
                unused("band", self.band.is_some())?;
                unused("max_run", self.max_run.is_some())?;
                unused("slope_weight", self.slope_weight.is_some())?;
                Ok(Method::FastDtw {
                    radius: count(self.radius.unwrap_or(1), "radius")?,
                })
            }
            "adaptive" => {
                unused("band", self.band.is_some())?;
                let args = AdaptiveArgs {
                    radius: self.radius.unwrap_or(10),
                    schedule: self.schedule,
                    max_run: self.max_run.unwrap_or(2),
                    slope_weight: self.slope_weight.unwrap_or(1.0),
                    slope_increment: self.slope_increment,
                    slope_weight_mode: self.slope_weight_mode.unwrap_or("accumulated"),
                    compensation_passes: self.compensation_passes,
                    compensation_sigma: self.compensation_sigma,
                };
                Ok(Method::Adaptive(args.params()?))
            }
            other => Err(StylewarpError::InvalidParameter {
                name: "method",
                reason: format!("must be \"dtw\", \"fastdtw\" or \"adaptive\", got {other:?}"),
            }),
        }
    }
}

/// Adds the multi-level functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fastdtw, m)?)?;
    m.add_function(wrap_pyfunction!(adaptive_dtw, m)?)?;
    m.add_function(wrap_pyfunction!(align_batch, m)?)
}
