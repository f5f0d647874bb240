//! Binding of the batch: `_core.align_batch`, wrapped by `stylewarp.align_batch`
//! (python/stylewarp/_multilevel.py). The GIL is released while the pairs are aligned in parallel.

use ndarray::ArrayView2;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyType;

use super::args::{opt_count, to_alignment, to_alignment_with_map};
use super::interrupt::interruptible;
use super::methods::{extract_method, memory_budget};
use crate::batch::{align_batch_with as core_batch, velocity_batch_with};
use crate::control::RunControl;
use crate::method::Method;
use crate::StylewarpError;

/// Aligns `xs[k]` with `ys[k]` for every k with `method` (a method object or name), in parallel; a list of
/// `stylewarp.Alignment` (with the smoothed time map for `stylewarp.Velocity`, as `Velocity().align`
/// gives it). An error names the first bad pair.
#[pyfunction]
#[pyo3(signature = (xs, ys, method, threads=None, memory_limit=None))]
fn align_batch<'py>(
    py: Python<'py>,
    xs: Vec<PyReadonlyArray2<'py, f64>>,
    ys: Vec<PyReadonlyArray2<'py, f64>>,
    method: &Bound<'py, PyAny>,
    threads: Option<&Bound<'py, PyAny>>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let limit = memory_budget(memory_limit)?;
    let method = extract_method(method)?;
    method.validate()?;
    if xs.len() != ys.len() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "xs has {} series but ys has {}; give one y per x",
            xs.len(),
            ys.len()
        ))
        .into());
    }
    let threads = opt_count(threads, "threads")?;
    let pairs: Vec<(ArrayView2<f64>, ArrayView2<f64>)> = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x.as_array(), y.as_array()))
        .collect();
    // One worker for the whole batch: always interruptible.
    if let Method::Velocity(params) = method {
        let results = interruptible(py, usize::MAX, |cancel| {
            let control = RunControl::default().memory_limit(limit).cancel(cancel);
            velocity_batch_with(&pairs, &params, threads, &control)
        })??;
        return results
            .into_iter()
            .enumerate()
            .map(|(k, result)| match result {
                Ok((alignment, map)) => to_alignment_with_map(py, alignment, map.time_map),
                Err(err) => Err(with_pair_index(py, k, err)),
            })
            .collect();
    }
    let results = interruptible(py, usize::MAX, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        core_batch(&pairs, &method, threads, &control)
    })??;
    results
        .into_iter()
        .enumerate()
        .map(|(k, result)| match result {
            Ok(alignment) => to_alignment(py, alignment),
            Err(err) => Err(with_pair_index(py, k, err)),
        })
        .collect()
}

/// The error of pair `k`, as the same exception class with the pair index in front of the message.
fn with_pair_index(py: Python<'_>, k: usize, err: StylewarpError) -> PyErr {
    let message = format!("pair {k}: {err}");
    let class: Bound<'_, PyType> = PyErr::from(err).get_type(py);
    PyErr::from_type(class, message)
}

/// Adds the batch function to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(align_batch, m)?)
}
