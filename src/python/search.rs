//! Bindings of the subsequence search ([`crate::search::find`]): `_core.find_subsequence`, used by
//! `stylewarp.find`.

use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::args::{opt_count, opt_flag, path_array};
use super::interrupt::interruptible;
use super::methods::{memory_budget, PyDtw};
use crate::control::RunControl;
use crate::search::{find, find_moving, SearchParams};
use crate::StylewarpError;

/// The `k` best non-overlapping matches of `query` (n × d) inside `long` (m × d) under `method`'s step
/// rule (its band and open ends must be unset: the search sets both); a dict with `matches` (a list of
/// `(start, end, cost, path)`), the candidate and pruning counts, `band` and `exclusion`. With `moving`
/// (one bool per frame of `long`) only the candidates that start and can end on a moving frame are
/// searched ([`find_moving`]). The GIL is released while it runs and Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (query, long, k, band=None, exclusion=None, method=None, prune=None, memory_limit=None, moving=None))]
#[allow(clippy::too_many_arguments)]
fn find_subsequence<'py>(
    py: Python<'py>,
    query: PyReadonlyArray2<'py, f64>,
    long: PyReadonlyArray2<'py, f64>,
    k: &Bound<'py, PyAny>,
    band: Option<&Bound<'py, PyAny>>,
    exclusion: Option<&Bound<'py, PyAny>>,
    method: Option<&Bound<'py, PyDtw>>,
    prune: Option<&Bound<'py, PyAny>>,
    memory_limit: Option<&Bound<'py, PyAny>>,
    moving: Option<PyReadonlyArray1<'py, bool>>,
) -> PyResult<Bound<'py, PyDict>> {
    let limit = memory_budget(memory_limit)?;
    let k = opt_count(Some(k), "k")?.unwrap_or(0);
    let mut params = SearchParams {
        k,
        band: opt_count(band, "band")?,
        exclusion: opt_count(exclusion, "exclusion")?,
        prune: prune.is_none_or(|p| p.is_none()) || opt_flag(prune, "prune")?,
        ..Default::default()
    };
    if let Some(method) = method {
        let dtw = method.get().0;
        if dtw.open_begin || dtw.open_end {
            return Err(StylewarpError::InvalidParameter {
                name: "method",
                reason: "find sets the ends itself; give a Dtw without open_begin/open_end".into(),
            }
            .into());
        }
        params.rule = dtw.rule;
        if params.band.is_none() {
            params.band = dtw.band;
        }
    }
    let (q, l) = (query.as_array(), long.as_array());
    let moving: Option<Vec<bool>> = moving.map(|v| v.as_array().to_vec());
    let cells = l.nrows().saturating_mul(q.nrows());
    let result = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        match &moving {
            Some(mask) => find_moving(q, l, mask, &params, &control),
            None => find(q, l, &params, &control),
        }
    })??;
    let out = PyDict::new(py);
    let mut matches = Vec::with_capacity(result.matches.len());
    for m in &result.matches {
        matches.push((m.start, m.end, m.cost, path_array(&m.path).into_pyarray(py)));
    }
    out.set_item("matches", matches)?;
    out.set_item("candidates", result.candidates)?;
    out.set_item("skipped_rest", result.skipped_rest)?;
    out.set_item("pruned_kim", result.pruned_kim)?;
    out.set_item("pruned_keogh", result.pruned_keogh)?;
    out.set_item("pruned_keogh_reverse", result.pruned_keogh_reverse)?;
    out.set_item("abandoned", result.abandoned)?;
    out.set_item("rechecked", result.rechecked)?;
    out.set_item("verified", result.verified)?;
    out.set_item("band", result.band)?;
    out.set_item("exclusion", result.exclusion)?;
    Ok(out)
}

/// Adds the search functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(find_subsequence, m)?)
}
