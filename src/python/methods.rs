//! The method objects `stylewarp.Dtw`, `stylewarp.FastDtw` and `stylewarp.Adaptive`: frozen wrappers of the
//! core parameter types ([`crate::method`]), validated once when built. Every argument defaults to `None`,
//! which means the core type's `Default`, so the defaults are written in one place only (the Rust `Default`
//! impls). Each object has a `repr`, equality, `to_dict`/`from_dict` and `align(x, y)`.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyType};

use super::args::{
    opt_choice, opt_count, opt_flag, opt_real, series, short_repr, slope_mode, slope_mode_name,
    to_alignment, SLOPE_MODES,
};
use super::interrupt::interruptible;
use crate::control::{RunControl, DEFAULT_MEMORY_LIMIT};
use crate::method::{
    DtwParams, DtwRule, FastDtwParams, Method, RepetitionParams, VelocityFeatures, VelocityParams,
};
use crate::multilevel::{AdaptiveParams, Schedule};
use crate::{Metric, SlopeMode, StylewarpError};

/// Exact windowed DTW (`stylewarp.Dtw`): classic by default, or with a band, an exact run limit or a slope
/// weight.
#[pyclass(frozen, eq, module = "stylewarp", name = "Dtw")]
#[derive(Clone, PartialEq)]
pub(crate) struct PyDtw(pub(crate) DtwParams);

/// FastDTW (`stylewarp.FastDtw`) with a search radius.
#[pyclass(frozen, eq, module = "stylewarp", name = "FastDtw")]
#[derive(Clone, PartialEq)]
pub(crate) struct PyFastDtw(pub(crate) FastDtwParams);

/// Adaptive DTW (`stylewarp.Adaptive`): the multi-level recursion with a per-level step rule and style
/// compensation.
#[pyclass(frozen, eq, module = "stylewarp", name = "Adaptive")]
#[derive(Clone, PartialEq)]
pub(crate) struct PyAdaptive(pub(crate) AdaptiveParams);

/// The parameters of `Dtw`, as `to_dict` names them.
const DTW_PARAMETERS: &[&str] = &[
    "band",
    "max_run",
    "slope_weight",
    "slope_weight_mode",
    "open_begin",
    "open_end",
    "metric",
];
/// The parameters of `FastDtw`.
const FASTDTW_PARAMETERS: &[&str] = &["radius"];
/// The parameters of `Adaptive` with the runs schedule.
const ADAPTIVE_PARAMETERS: &[&str] = &[
    "schedule",
    "radius",
    "max_run",
    "compensation_passes",
    "compensation_sigma",
];
/// The parameters of `Adaptive.paper()`.
const ADAPTIVE_PAPER_PARAMETERS: &[&str] = &[
    "schedule",
    "radius",
    "k0",
    "increment",
    "mode",
    "compensation_passes",
    "compensation_sigma",
];

/// The parameters of `Velocity`.
const VELOCITY_PARAMETERS: &[&str] = &[
    "features",
    "velocity_sigma",
    "rest_share",
    "metric",
    "joint_weight_power",
    "refine_passes",
    "refine_radius",
    "max_run",
    "compensation_sigma",
    "map_sigma",
];

/// Aligns `x` and `y` (any array-likes) with `method` under a memory budget (bytes; `None`: the default),
/// the GIL released and Ctrl-C honoured; a `stylewarp.Alignment`.
fn align_with<'py>(
    method: &Method,
    x: &Bound<'py, PyAny>,
    y: &Bound<'py, PyAny>,
    memory_limit: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let py = x.py();
    let limit = memory_budget(memory_limit)?;
    let (xs, ys) = (series(x, "x")?, series(y, "y")?);
    let (xv, yv) = (xs.as_array(), ys.as_array());
    let cells = estimated_cells(method, xv.nrows(), yv.nrows());
    let alignment = interruptible(py, cells, |cancel| {
        let control = RunControl::default().memory_limit(limit).cancel(cancel);
        method.align_with(xv, yv, &control)
    })??;
    to_alignment(py, alignment)
}

/// A rough count of the DP cells `method` computes on an `n × m` pair (for [`interruptible`], which runs
/// small calls inline): the window of exact DTW; for the multi-level methods, each finest-level pass over a
/// window about `4·(radius + 1)` cells wide, the coarser levels adding as much again.
pub(crate) fn estimated_cells(method: &Method, n: usize, m: usize) -> usize {
    let multilevel = |radius: usize, passes: usize| {
        n.saturating_add(m)
            .saturating_mul(radius.saturating_add(1))
            .saturating_mul(8)
            .saturating_mul(passes)
    };
    match method {
        Method::Dtw(p) => match p.band {
            Some(b) => n.saturating_mul(b.saturating_mul(2).saturating_add(1)),
            None => n.saturating_mul(m),
        },
        Method::FastDtw(p) => multilevel(p.radius, 1),
        Method::Adaptive(p) => multilevel(p.radius, 1 + p.compensation_passes),
        Method::Velocity(p) => n
            .saturating_mul(m)
            .saturating_add(multilevel(p.refine_radius, p.refine_passes)),
        Method::Repetitions(_) => n.saturating_mul(m),
    }
}

/// The memory budget of a call: `memory_limit` in bytes, or [`DEFAULT_MEMORY_LIMIT`].
pub(crate) fn memory_budget(
    memory_limit: Option<&Bound<'_, PyAny>>,
) -> Result<usize, StylewarpError> {
    Ok(opt_count(memory_limit, "memory_limit")?.unwrap_or(DEFAULT_MEMORY_LIMIT))
}

/// The keys of `data` other than `"method"`, refusing those not in `allowed` and a `"method"` other than
/// `name`.
fn check_keys(data: &Bound<'_, PyDict>, name: &str, allowed: &[&str]) -> PyResult<()> {
    for (key, value) in data.iter() {
        let key: String = key
            .extract()
            .map_err(|_| StylewarpError::InvalidParameter {
                name: "from_dict",
                reason: format!("keys must be strings, got {}", short_repr(&key)),
            })?;
        if key == "method" {
            let given: Option<String> = value.extract().ok();
            if given.as_deref() != Some(name) {
                return Err(StylewarpError::InvalidParameter {
                    name: "method",
                    reason: format!("this dict describes {}, not {name:?}", short_repr(&value)),
                }
                .into());
            }
        } else if !allowed.contains(&key.as_str()) {
            return Err(StylewarpError::InvalidParameter {
                name: "from_dict",
                reason: format!(
                    "method {name:?} has no parameter {key:?}; it takes {}",
                    allowed.join(", ")
                ),
            }
            .into());
        }
    }
    Ok(())
}

/// `data[key]`, or `None` when absent.
fn item<'py>(data: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    data.get_item(key)
}

impl PyDtw {
    fn build(
        band: Option<&Bound<'_, PyAny>>,
        max_run: Option<&Bound<'_, PyAny>>,
        slope_weight: Option<&Bound<'_, PyAny>>,
        slope_weight_mode: Option<&Bound<'_, PyAny>>,
        open_begin: Option<&Bound<'_, PyAny>>,
        open_end: Option<&Bound<'_, PyAny>>,
        metric: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self, StylewarpError> {
        let mut params = DtwParams {
            band: opt_count(band, "band")?,
            open_begin: opt_flag(open_begin, "open_begin")?,
            open_end: opt_flag(open_end, "open_end")?,
            ..Default::default()
        };
        if let Some(name) = opt_choice(metric, "metric", &Metric::NAMES)? {
            params.metric = name.parse()?;
        }
        let max_run = opt_count(max_run, "max_run")?;
        let k = opt_real(slope_weight, "slope_weight")?;
        let mode = opt_choice(slope_weight_mode, "slope_weight_mode", SLOPE_MODES)?;
        params.rule = match (max_run, k, mode) {
            (Some(_), Some(_), _) => {
                return Err(StylewarpError::InvalidParameter {
                    name: "max_run",
                    reason: "max_run and slope_weight are exclusive; give one of them".into(),
                })
            }
            (_, None, Some(_)) => {
                return Err(StylewarpError::InvalidParameter {
                    name: "slope_weight_mode",
                    reason: "applies only together with slope_weight".into(),
                })
            }
            (Some(l), None, None) => DtwRule::MaxRun(l),
            (None, Some(k), mode) => DtwRule::SlopeWeight {
                k,
                mode: mode.map(slope_mode).unwrap_or(SlopeMode::Local),
            },
            (None, None, None) => params.rule,
        };
        params.validate()?;
        Ok(PyDtw(params))
    }
}

#[pymethods]
impl PyDtw {
    /// `Dtw(*, band=None, max_run=None, slope_weight=None, slope_weight_mode=None)`: exact DTW over the full
    /// matrix (or a slanted band of half-width `band` frames) with the classic symmetric step rule, at most
    /// `max_run` consecutive holds or skips (solved exactly), or non-diagonal steps weighted by
    /// `slope_weight` ≥ 1 in `slope_weight_mode` `"local"` (the default, `min(g↘ + d, g↓ + k·d, g→ + k·d)`)
    /// or `"accumulated"` (the paper's formula `d + min(g↘, k·g↓, k·g→)`). `max_run` and `slope_weight`
    /// are exclusive. `open_begin` / `open_end` (default `False`) free the path's start / end: it may start at
    /// any frame of `y` matched to `x`'s first frame and end at any frame of `y` matched to `x`'s last one
    /// (inside the band), so `x` is matched whole inside `y` (subsequence DTW). `metric` is the local cost:
    /// `"euclidean"` (the default, `‖x_i − y_j‖`) or `"sqeuclidean"` (`‖x_i − y_j‖²`, the cost of tslearn's
    /// `dtw_path` and dtaidistance; `cost` is then the sum of squared distances, their value squared, and
    /// `distance` stays the sum of Euclidean distances along the path).
    #[new]
    #[pyo3(signature = (*, band=None, max_run=None, slope_weight=None, slope_weight_mode=None,
                        open_begin=None, open_end=None, metric=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        band: Option<&Bound<'_, PyAny>>,
        max_run: Option<&Bound<'_, PyAny>>,
        slope_weight: Option<&Bound<'_, PyAny>>,
        slope_weight_mode: Option<&Bound<'_, PyAny>>,
        open_begin: Option<&Bound<'_, PyAny>>,
        open_end: Option<&Bound<'_, PyAny>>,
        metric: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self::build(
            band,
            max_run,
            slope_weight,
            slope_weight_mode,
            open_begin,
            open_end,
            metric,
        )?)
    }

    /// The names of the parameters (the keys of `to_dict` besides `"method"`).
    #[classattr]
    fn parameters() -> Vec<&'static str> {
        DTW_PARAMETERS.to_vec()
    }

    /// `"dtw"`.
    #[getter]
    fn name(&self) -> &'static str {
        "dtw"
    }

    /// Half-width of the slanted band in frames, or `None` for the full matrix.
    #[getter]
    fn band(&self) -> Option<usize> {
        self.0.band
    }

    /// The run limit, or `None`.
    #[getter]
    fn max_run(&self) -> Option<usize> {
        match self.0.rule {
            DtwRule::MaxRun(l) => Some(l),
            _ => None,
        }
    }

    /// The slope weight `k`, or `None`.
    #[getter]
    fn slope_weight(&self) -> Option<f64> {
        match self.0.rule {
            DtwRule::SlopeWeight { k, .. } => Some(k),
            _ => None,
        }
    }

    /// `"local"` or `"accumulated"` with a slope weight, else `None`.
    #[getter]
    fn slope_weight_mode(&self) -> Option<&'static str> {
        match self.0.rule {
            DtwRule::SlopeWeight { mode, .. } => Some(slope_mode_name(mode)),
            _ => None,
        }
    }

    /// Whether the path may start at any frame of `y`.
    #[getter]
    fn open_begin(&self) -> bool {
        self.0.open_begin
    }

    /// Whether the path may end at any frame of `y`.
    #[getter]
    fn open_end(&self) -> bool {
        self.0.open_end
    }

    /// The local cost: `"euclidean"` or `"sqeuclidean"`.
    #[getter]
    fn metric(&self) -> &'static str {
        self.0.metric.name()
    }

    /// The parameters as a dict of plain values (``"method": "dtw"`` plus the parameters that are set).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("method", "dtw")?;
        d.set_item("band", self.0.band)?;
        d.set_item("max_run", self.max_run())?;
        d.set_item("slope_weight", self.slope_weight())?;
        d.set_item("slope_weight_mode", self.slope_weight_mode())?;
        d.set_item("open_begin", self.0.open_begin)?;
        d.set_item("open_end", self.0.open_end)?;
        d.set_item("metric", self.metric())?;
        Ok(d)
    }

    /// The method that :meth:`to_dict` describes.
    #[classmethod]
    fn from_dict(_cls: &Bound<'_, PyType>, data: &Bound<'_, PyDict>) -> PyResult<Self> {
        check_keys(data, "dtw", DTW_PARAMETERS)?;
        Ok(Self::build(
            item(data, "band")?.as_ref(),
            item(data, "max_run")?.as_ref(),
            item(data, "slope_weight")?.as_ref(),
            item(data, "slope_weight_mode")?.as_ref(),
            item(data, "open_begin")?.as_ref(),
            item(data, "open_end")?.as_ref(),
            item(data, "metric")?.as_ref(),
        )?)
    }

    /// `align(x, y, *, memory_limit=None)`: aligns `x` (n × d) and `y` (m × d); a `stylewarp.Alignment`.
    /// `memory_limit` bounds the bytes the programme may allocate (default 1 GiB); above the full-matrix
    /// traceback's need the same programme runs in low memory (the same path and cost), and when even that
    /// does not fit the call fails at once, naming both sizes. The GIL is released while it runs, and Ctrl-C
    /// stops it.
    #[pyo3(signature = (x, y, *, memory_limit=None))]
    fn align<'py>(
        &self,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        memory_limit: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        align_with(&Method::Dtw(self.0), x, y, memory_limit)
    }

    fn __repr__(&self) -> String {
        let mut parts = Vec::new();
        if let Some(b) = self.0.band {
            parts.push(format!("band={b}"));
        }
        match self.0.rule {
            DtwRule::Symmetric => {}
            DtwRule::MaxRun(l) => parts.push(format!("max_run={l}")),
            DtwRule::SlopeWeight { k, mode } => {
                parts.push(format!("slope_weight={}", float_repr(k)));
                parts.push(format!("slope_weight_mode='{}'", slope_mode_name(mode)));
            }
        }
        if self.0.open_begin {
            parts.push("open_begin=True".into());
        }
        if self.0.open_end {
            parts.push("open_end=True".into());
        }
        if self.0.metric != Metric::default() {
            parts.push(format!("metric='{}'", self.0.metric));
        }
        format!("Dtw({})", parts.join(", "))
    }
}

/// A float as Python prints it (`8.0`, not `8`).
fn float_repr(v: f64) -> String {
    if v.is_finite() && v == v.trunc() && v.abs() < 1e16 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

impl PyFastDtw {
    fn build(radius: Option<&Bound<'_, PyAny>>) -> Result<Self, StylewarpError> {
        let mut params = FastDtwParams::default();
        if let Some(r) = opt_count(radius, "radius")? {
            params.radius = r;
        }
        Ok(PyFastDtw(params))
    }
}

#[pymethods]
impl PyFastDtw {
    /// `FastDtw(*, radius=None)`: FastDTW (Salvador & Chan) as their reference code does it (pairs averaged,
    /// odd tails kept, Euclidean distances), searching `radius` cells around the projected path at every
    /// level; `None` gives the default radius (1).
    #[new]
    #[pyo3(signature = (*, radius=None))]
    fn new(radius: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(Self::build(radius)?)
    }

    /// The names of the parameters (the keys of `to_dict` besides `"method"`).
    #[classattr]
    fn parameters() -> Vec<&'static str> {
        FASTDTW_PARAMETERS.to_vec()
    }

    /// `"fastdtw"`.
    #[getter]
    fn name(&self) -> &'static str {
        "fastdtw"
    }

    /// The search radius.
    #[getter]
    fn radius(&self) -> usize {
        self.0.radius
    }

    /// The parameters as a dict (``"method": "fastdtw"``, ``"radius"``).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("method", "fastdtw")?;
        d.set_item("radius", self.0.radius)?;
        Ok(d)
    }

    /// The method that :meth:`to_dict` describes.
    #[classmethod]
    fn from_dict(_cls: &Bound<'_, PyType>, data: &Bound<'_, PyDict>) -> PyResult<Self> {
        check_keys(data, "fastdtw", FASTDTW_PARAMETERS)?;
        Ok(Self::build(item(data, "radius")?.as_ref())?)
    }

    /// `align(x, y, *, memory_limit=None)`: aligns `x` (n × d) and `y` (m × d); a `stylewarp.Alignment`.
    /// `memory_limit` bounds the bytes the programme may allocate (default 1 GiB); above it the call fails
    /// at once, naming the size. The GIL is released while it runs, and Ctrl-C stops it.
    #[pyo3(signature = (x, y, *, memory_limit=None))]
    fn align<'py>(
        &self,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        memory_limit: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        align_with(&Method::FastDtw(self.0), x, y, memory_limit)
    }

    fn __repr__(&self) -> String {
        format!("FastDtw(radius={})", self.0.radius)
    }
}

/// The parameters the two Adaptive schedules share.
struct AdaptiveCommon<'a, 'py> {
    radius: Option<&'a Bound<'py, PyAny>>,
    compensation_passes: Option<&'a Bound<'py, PyAny>>,
    compensation_sigma: Option<&'a Bound<'py, PyAny>>,
}

impl AdaptiveCommon<'_, '_> {
    /// The default parameters with `schedule` and the given common ones, validated.
    fn params(&self, schedule: Schedule) -> Result<PyAdaptive, StylewarpError> {
        let mut params = AdaptiveParams::default().schedule(schedule);
        if let Some(r) = opt_count(self.radius, "radius")? {
            params.radius = r;
        }
        if let Some(p) = opt_count(self.compensation_passes, "compensation_passes")? {
            params.compensation_passes = p;
        }
        if let Some(s) = opt_real(self.compensation_sigma, "compensation_sigma")? {
            params.compensation_sigma = s;
        }
        params.validate()?;
        Ok(PyAdaptive(params))
    }
}

/// The paper schedule from its optional arguments, defaults from [`Schedule::paper`].
fn paper_schedule(
    k0: Option<&Bound<'_, PyAny>>,
    increment: Option<&Bound<'_, PyAny>>,
    mode: Option<&Bound<'_, PyAny>>,
) -> Result<Schedule, StylewarpError> {
    let Schedule::PaperSlopeWeight {
        k0: default_k0,
        increment: default_increment,
        mode: default_mode,
    } = Schedule::paper()
    else {
        unreachable!("Schedule::paper() is the paper schedule")
    };
    Ok(Schedule::PaperSlopeWeight {
        k0: opt_real(k0, "k0")?.unwrap_or(default_k0),
        increment: opt_real(increment, "increment")?.unwrap_or(default_increment),
        mode: opt_choice(mode, "mode", SLOPE_MODES)?
            .map(slope_mode)
            .unwrap_or(default_mode),
    })
}

/// The runs schedule from its optional `max_run`, default from [`AdaptiveParams::default`].
fn runs_schedule(max_run: Option<&Bound<'_, PyAny>>) -> Result<Schedule, StylewarpError> {
    Ok(match opt_count(max_run, "max_run")? {
        Some(l) => Schedule::runs(l),
        None => AdaptiveParams::default().schedule,
    })
}

#[pymethods]
impl PyAdaptive {
    /// `Adaptive(*, radius=None, max_run=None, compensation_passes=None, compensation_sigma=None)`: the
    /// default schedule. Classic DTW at the coarsest level; at each finer level the exact run-limited rule,
    /// at most `max_run` consecutive holds or skips wherever the coarse path's local slope allows it (the
    /// limits grow only where the local tempo ratio exceeds `max_run + 1`); the window grows by `radius` per
    /// level. Then `compensation_passes` style-compensation passes: a per-feature gain and a slow offset
    /// (Gaussian of `compensation_sigma` frames) between the takes are removed along the path and the finest
    /// level is refined again. `None` keeps a parameter's default (see `repr(Adaptive())`).
    #[new]
    #[pyo3(signature = (*, radius=None, max_run=None, compensation_passes=None, compensation_sigma=None))]
    fn new(
        radius: Option<&Bound<'_, PyAny>>,
        max_run: Option<&Bound<'_, PyAny>>,
        compensation_passes: Option<&Bound<'_, PyAny>>,
        compensation_sigma: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let common = AdaptiveCommon {
            radius,
            compensation_passes,
            compensation_sigma,
        };
        Ok(common.params(runs_schedule(max_run)?)?)
    }

    /// `Adaptive.paper(*, k0=None, increment=None, mode=None, radius=None, compensation_passes=None,
    /// compensation_sigma=None)`: the paper's literal schedule, slope weight `k0` (default 1) at the coarsest
    /// level and `increment` (default 1) more at each finer one, in `mode` (default `"accumulated"`, the
    /// paper's formula; the weight compounds along a run, which pins the path to the diagonal).
    #[staticmethod]
    #[pyo3(signature = (*, k0=None, increment=None, mode=None, radius=None, compensation_passes=None,
        compensation_sigma=None))]
    fn paper(
        k0: Option<&Bound<'_, PyAny>>,
        increment: Option<&Bound<'_, PyAny>>,
        mode: Option<&Bound<'_, PyAny>>,
        radius: Option<&Bound<'_, PyAny>>,
        compensation_passes: Option<&Bound<'_, PyAny>>,
        compensation_sigma: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let common = AdaptiveCommon {
            radius,
            compensation_passes,
            compensation_sigma,
        };
        Ok(common.params(paper_schedule(k0, increment, mode)?)?)
    }

    /// The names of the parameters of either schedule (the keys `to_dict` may hold besides `"method"`).
    #[classattr]
    fn parameters() -> Vec<&'static str> {
        let mut all = ADAPTIVE_PARAMETERS.to_vec();
        all.extend(
            ADAPTIVE_PAPER_PARAMETERS
                .iter()
                .filter(|p| !ADAPTIVE_PARAMETERS.contains(p)),
        );
        all
    }

    /// `"adaptive"`.
    #[getter]
    fn name(&self) -> &'static str {
        "adaptive"
    }

    /// `"runs"` (the default schedule) or `"paper"`.
    #[getter]
    fn schedule(&self) -> &'static str {
        match self.0.schedule {
            Schedule::SlopeAdaptiveRuns { .. } => "runs",
            Schedule::PaperSlopeWeight { .. } => "paper",
        }
    }

    /// Window growth per level.
    #[getter]
    fn radius(&self) -> usize {
        self.0.radius
    }

    /// The run limit of the runs schedule (`None` for the paper schedule).
    #[getter]
    fn max_run(&self) -> Option<usize> {
        match self.0.schedule {
            Schedule::SlopeAdaptiveRuns { max_run } => Some(max_run),
            Schedule::PaperSlopeWeight { .. } => None,
        }
    }

    /// The paper schedule's coarsest weight (`None` for the runs schedule).
    #[getter]
    fn k0(&self) -> Option<f64> {
        match self.0.schedule {
            Schedule::PaperSlopeWeight { k0, .. } => Some(k0),
            Schedule::SlopeAdaptiveRuns { .. } => None,
        }
    }

    /// The paper schedule's weight increment per level (`None` for the runs schedule).
    #[getter]
    fn increment(&self) -> Option<f64> {
        match self.0.schedule {
            Schedule::PaperSlopeWeight { increment, .. } => Some(increment),
            Schedule::SlopeAdaptiveRuns { .. } => None,
        }
    }

    /// The paper schedule's slope mode (`None` for the runs schedule).
    #[getter]
    fn mode(&self) -> Option<&'static str> {
        match self.0.schedule {
            Schedule::PaperSlopeWeight { mode, .. } => Some(slope_mode_name(mode)),
            Schedule::SlopeAdaptiveRuns { .. } => None,
        }
    }

    /// Style-compensation passes (0: none).
    #[getter]
    fn compensation_passes(&self) -> usize {
        self.0.compensation_passes
    }

    /// Width in frames of the compensation's slow offset.
    #[getter]
    fn compensation_sigma(&self) -> f64 {
        self.0.compensation_sigma
    }

    /// The parameters as a dict (``"method": "adaptive"``, ``"schedule"`` and that schedule's parameters).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("method", "adaptive")?;
        d.set_item("schedule", self.schedule())?;
        d.set_item("radius", self.0.radius)?;
        match self.0.schedule {
            Schedule::SlopeAdaptiveRuns { max_run } => d.set_item("max_run", max_run)?,
            Schedule::PaperSlopeWeight {
                k0,
                increment,
                mode,
            } => {
                d.set_item("k0", k0)?;
                d.set_item("increment", increment)?;
                d.set_item("mode", slope_mode_name(mode))?;
            }
        }
        d.set_item("compensation_passes", self.0.compensation_passes)?;
        d.set_item("compensation_sigma", self.0.compensation_sigma)?;
        Ok(d)
    }

    /// The method that :meth:`to_dict` describes.
    #[classmethod]
    fn from_dict(_cls: &Bound<'_, PyType>, data: &Bound<'_, PyDict>) -> PyResult<Self> {
        let schedule = opt_choice(
            item(data, "schedule")?.as_ref(),
            "schedule",
            &["runs", "paper"],
        )?;
        let common = (
            item(data, "radius")?,
            item(data, "compensation_passes")?,
            item(data, "compensation_sigma")?,
        );
        let common_args = AdaptiveCommon {
            radius: common.0.as_ref(),
            compensation_passes: common.1.as_ref(),
            compensation_sigma: common.2.as_ref(),
        };
        if schedule == Some("paper") {
            check_keys(data, "adaptive", ADAPTIVE_PAPER_PARAMETERS)?;
            let schedule = paper_schedule(
                item(data, "k0")?.as_ref(),
                item(data, "increment")?.as_ref(),
                item(data, "mode")?.as_ref(),
            )?;
            Ok(common_args.params(schedule)?)
        } else {
            check_keys(data, "adaptive", ADAPTIVE_PARAMETERS)?;
            let schedule = runs_schedule(item(data, "max_run")?.as_ref())?;
            Ok(common_args.params(schedule)?)
        }
    }

    /// `align(x, y, *, memory_limit=None)`: aligns `x` (n × d) and `y` (m × d); a `stylewarp.Alignment`.
    /// `memory_limit` bounds the bytes the programme may allocate (default 1 GiB); above it the call fails
    /// at once, naming the size. The GIL is released while it runs, and Ctrl-C stops it.
    #[pyo3(signature = (x, y, *, memory_limit=None))]
    fn align<'py>(
        &self,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        memory_limit: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        align_with(&Method::Adaptive(self.0), x, y, memory_limit)
    }

    fn __repr__(&self) -> String {
        let p = &self.0;
        let common = format!(
            "radius={}, compensation_passes={}, compensation_sigma={}",
            p.radius,
            p.compensation_passes,
            float_repr(p.compensation_sigma)
        );
        match p.schedule {
            Schedule::SlopeAdaptiveRuns { max_run } => {
                format!("Adaptive(max_run={max_run}, {common})")
            }
            Schedule::PaperSlopeWeight {
                k0,
                increment,
                mode,
            } => format!(
                "Adaptive.paper(k0={}, increment={}, mode='{}', {common})",
                float_repr(k0),
                float_repr(increment),
                slope_mode_name(mode)
            ),
        }
    }
}

/// The velocity method (`stylewarp.Velocity`), the default of `stylewarp.align`: DTW on motion velocities,
/// free rests, style-compensated refinement and a smoothed time map. Its pipeline runs in the Rust crate
/// (module `velocity_align`; Python adds the basis and the notes, `stylewarp._velocity`); its parameters and
/// defaults are [`VelocityParams`].
#[pyclass(frozen, eq, module = "stylewarp", name = "Velocity")]
#[derive(Clone, PartialEq)]
pub(crate) struct PyVelocity(pub(crate) VelocityParams);

/// Whether a Python argument was given as something other than `None`.
fn is_given(value: Option<&Bound<'_, PyAny>>) -> bool {
    value.is_some_and(|v| !v.is_none())
}

impl PyVelocity {
    /// The method from its optional arguments; `rest_share` and `max_run` also take `False` for "none"
    /// (`None` keeps the default).
    #[allow(clippy::too_many_arguments)]
    fn build(
        features: Option<&Bound<'_, PyAny>>,
        velocity_sigma: Option<&Bound<'_, PyAny>>,
        rest_share: Option<&Bound<'_, PyAny>>,
        metric: Option<&Bound<'_, PyAny>>,
        joint_weight_power: Option<&Bound<'_, PyAny>>,
        refine_passes: Option<&Bound<'_, PyAny>>,
        refine_radius: Option<&Bound<'_, PyAny>>,
        max_run: Option<&Bound<'_, PyAny>>,
        compensation_sigma: Option<&Bound<'_, PyAny>>,
        map_sigma: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self, StylewarpError> {
        let mut p = VelocityParams::default();
        if let Some(name) = opt_choice(metric, "metric", &Metric::NAMES)? {
            p.metric = name.parse()?;
        }
        if let Some(v) = opt_real(joint_weight_power, "joint_weight_power")? {
            p.joint_weight_power = v;
        }
        if let Some(f) = opt_choice(features, "features", &["positions", "eigenpostures"])? {
            p.features = if f == "positions" {
                VelocityFeatures::Positions
            } else {
                VelocityFeatures::Eigenpostures
            };
        }
        let is_false = |v: Option<&Bound<'_, PyAny>>| {
            v.is_some_and(|v| {
                v.is_instance_of::<pyo3::types::PyBool>() && !v.is_truthy().unwrap_or(true)
            })
        };
        if is_false(rest_share) {
            p.rest_share = None;
        } else if is_given(rest_share) {
            p.rest_share = opt_real(rest_share, "rest_share")?;
        }
        if is_false(max_run) {
            p.max_run = None;
        } else if is_given(max_run) {
            p.max_run = opt_count(max_run, "max_run")?;
        }
        if let Some(v) = opt_real(velocity_sigma, "velocity_sigma")? {
            p.velocity_sigma = v;
        }
        if let Some(v) = opt_count(refine_passes, "refine_passes")? {
            p.refine_passes = v;
        }
        if let Some(v) = opt_count(refine_radius, "refine_radius")? {
            p.refine_radius = v;
        }
        if let Some(v) = opt_real(compensation_sigma, "compensation_sigma")? {
            p.compensation_sigma = v;
        }
        if let Some(v) = opt_real(map_sigma, "map_sigma")? {
            p.map_sigma = v;
        }
        p.validate()?;
        Ok(PyVelocity(p))
    }
}

#[pymethods]
impl PyVelocity {
    /// `Velocity(*, features=None, velocity_sigma=None, rest_share=None, metric=None, joint_weight_power=None,
    /// refine_passes=None, refine_radius=None, max_run=None, compensation_sigma=None, map_sigma=None)`: the
    /// default method of `stylewarp.align`. (1) Velocities: the Gaussian derivative (`velocity_sigma` frames)
    /// of each take's joint positions relative to the hips (`features="positions"`, from forward kinematics)
    /// or of its eigenposture coordinates (`"eigenpostures"`), scaled to unit mean spread, each joint weighted
    /// by the reference's RMS speed of that joint to the power `joint_weight_power` (0: all joints alike).
    /// (2) Free rests: only the spans where each take moves (mean joint speed above `rest_share` of its 95th
    /// percentile; `False` aligns whole takes) are aligned, the idle lead-in and lead-out play in real time.
    /// (3) Classic DTW on the velocities with the local cost `metric` (`"sqeuclidean"` or `"euclidean"`).
    /// (4) `refine_passes` refinements (none by default): the style's gain and slow offset
    /// (`compensation_sigma` frames) are removed from the other take's eigenposture coordinates along the
    /// path, and DTW with at most `max_run` holds or skips (`False`: no limit; relaxed where it admits no
    /// path) runs inside the path grown by `refine_radius` frames. (5) The time map is smoothed by a
    /// Gaussian of `map_sigma` reference frames and kept monotone. `None` keeps a parameter's default (see
    /// `repr(Velocity())`).
    #[new]
    #[pyo3(signature = (*, features=None, velocity_sigma=None, rest_share=None, metric=None,
        joint_weight_power=None, refine_passes=None, refine_radius=None, max_run=None, compensation_sigma=None,
        map_sigma=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        features: Option<&Bound<'_, PyAny>>,
        velocity_sigma: Option<&Bound<'_, PyAny>>,
        rest_share: Option<&Bound<'_, PyAny>>,
        metric: Option<&Bound<'_, PyAny>>,
        joint_weight_power: Option<&Bound<'_, PyAny>>,
        refine_passes: Option<&Bound<'_, PyAny>>,
        refine_radius: Option<&Bound<'_, PyAny>>,
        max_run: Option<&Bound<'_, PyAny>>,
        compensation_sigma: Option<&Bound<'_, PyAny>>,
        map_sigma: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self::build(
            features,
            velocity_sigma,
            rest_share,
            metric,
            joint_weight_power,
            refine_passes,
            refine_radius,
            max_run,
            compensation_sigma,
            map_sigma,
        )?)
    }

    /// The names of the parameters (the keys of `to_dict` besides `"method"`).
    #[classattr]
    fn parameters() -> Vec<&'static str> {
        VELOCITY_PARAMETERS.to_vec()
    }

    /// `"velocity"`.
    #[getter]
    fn name(&self) -> &'static str {
        "velocity"
    }

    /// `"positions"` or `"eigenpostures"`.
    #[getter]
    fn features(&self) -> &'static str {
        match self.0.features {
            VelocityFeatures::Positions => "positions",
            VelocityFeatures::Eigenpostures => "eigenpostures",
        }
    }

    /// Gaussian-derivative width in frames.
    #[getter]
    fn velocity_sigma(&self) -> f64 {
        self.0.velocity_sigma
    }

    /// The rest threshold (share of the 95th-percentile speed), or `None` when whole takes are aligned.
    #[getter]
    fn rest_share(&self) -> Option<f64> {
        self.0.rest_share
    }

    /// The local cost of the velocity path: `"sqeuclidean"` or `"euclidean"`.
    #[getter]
    fn metric(&self) -> &'static str {
        self.0.metric.name()
    }

    /// The power of the reference's per-joint RMS speed that weights each joint (0: all joints alike).
    #[getter]
    fn joint_weight_power(&self) -> f64 {
        self.0.joint_weight_power
    }

    /// Style-compensated refinement passes.
    #[getter]
    fn refine_passes(&self) -> usize {
        self.0.refine_passes
    }

    /// Window growth of each refinement, frames.
    #[getter]
    fn refine_radius(&self) -> usize {
        self.0.refine_radius
    }

    /// The refinements' run limit, or `None`.
    #[getter]
    fn max_run(&self) -> Option<usize> {
        self.0.max_run
    }

    /// Width in frames of the compensation's slow offset.
    #[getter]
    fn compensation_sigma(&self) -> f64 {
        self.0.compensation_sigma
    }

    /// Smoothing of the time map, reference frames.
    #[getter]
    fn map_sigma(&self) -> f64 {
        self.0.map_sigma
    }

    /// The parameters as a dict (``"method": "velocity"`` and every parameter; `False` for "none").
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("method", "velocity")?;
        d.set_item("features", self.features())?;
        d.set_item("velocity_sigma", self.0.velocity_sigma)?;
        match self.0.rest_share {
            Some(share) => d.set_item("rest_share", share)?,
            None => d.set_item("rest_share", false)?,
        }
        d.set_item("metric", self.metric())?;
        d.set_item("joint_weight_power", self.0.joint_weight_power)?;
        d.set_item("refine_passes", self.0.refine_passes)?;
        d.set_item("refine_radius", self.0.refine_radius)?;
        match self.0.max_run {
            Some(l) => d.set_item("max_run", l)?,
            None => d.set_item("max_run", false)?,
        }
        d.set_item("compensation_sigma", self.0.compensation_sigma)?;
        d.set_item("map_sigma", self.0.map_sigma)?;
        Ok(d)
    }

    /// The method that :meth:`to_dict` describes.
    #[classmethod]
    fn from_dict(_cls: &Bound<'_, PyType>, data: &Bound<'_, PyDict>) -> PyResult<Self> {
        check_keys(data, "velocity", VELOCITY_PARAMETERS)?;
        Ok(Self::build(
            item(data, "features")?.as_ref(),
            item(data, "velocity_sigma")?.as_ref(),
            item(data, "rest_share")?.as_ref(),
            item(data, "metric")?.as_ref(),
            item(data, "joint_weight_power")?.as_ref(),
            item(data, "refine_passes")?.as_ref(),
            item(data, "refine_radius")?.as_ref(),
            item(data, "max_run")?.as_ref(),
            item(data, "compensation_sigma")?.as_ref(),
            item(data, "map_sigma")?.as_ref(),
        )?)
    }

    /// `align(x, y, *, memory_limit=None)`: the method on two series (one frame per row): velocities of the
    /// series themselves, rests where they barely change, refinement on the series; a `stylewarp.Alignment`
    /// whose `time_map` is the smoothed map. On two takes, `stylewarp.align` uses joint positions.
    #[pyo3(signature = (x, y, *, memory_limit=None))]
    fn align<'py>(
        slf: &Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        memory_limit: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        memory_budget(memory_limit)?;
        slf.py()
            .import("stylewarp._velocity")?
            .getattr("align_series")?
            .call1((slf, x, y, memory_limit))
    }

    fn __repr__(&self) -> String {
        let p = &self.0;
        let none_or = |v: Option<String>| v.unwrap_or_else(|| "False".into());
        format!(
            "Velocity(features='{}', velocity_sigma={}, rest_share={}, metric='{}', joint_weight_power={}, \
             refine_passes={}, refine_radius={}, max_run={}, compensation_sigma={}, map_sigma={})",
            self.features(),
            float_repr(p.velocity_sigma),
            none_or(p.rest_share.map(float_repr)),
            self.metric(),
            float_repr(p.joint_weight_power),
            p.refine_passes,
            p.refine_radius,
            none_or(p.max_run.map(|l| l.to_string())),
            float_repr(p.compensation_sigma),
            float_repr(p.map_sigma)
        )
    }
}

/// The parameter names of `Repetitions`.
const REPETITION_PARAMETERS: &[&str] = &[
    "velocity_sigma",
    "jump_penalty",
    "slope_weight",
    "map_sigma",
    "min_period",
    "max_period",
    "cycle_threshold",
    "rest_share",
    "splice_blend",
];

/// The repetition-aware method (`stylewarp.Repetitions`): JumpDTW over the other take's detected cycles.
/// Its pipeline runs in the Rust crate (module `repetitions`; Python adds the basis of the cycle search and
/// the result object, `stylewarp._repetitions`); its parameters and defaults are [`RepetitionParams`].
#[pyclass(frozen, eq, module = "stylewarp", name = "Repetitions")]
#[derive(Clone, PartialEq)]
pub(crate) struct PyRepetitions(pub(crate) RepetitionParams);

impl PyRepetitions {
    /// The method from its optional arguments (`None` keeps the default), in [`REPETITION_PARAMETERS`] order.
    fn build(values: [Option<&Bound<'_, PyAny>>; 9]) -> Result<Self, StylewarpError> {
        let mut p = RepetitionParams::default();
        let fields: [(&'static str, &mut f64); 9] = [
            ("velocity_sigma", &mut p.velocity_sigma),
            ("jump_penalty", &mut p.jump_penalty),
            ("slope_weight", &mut p.slope_weight),
            ("map_sigma", &mut p.map_sigma),
            ("min_period", &mut p.min_period),
            ("max_period", &mut p.max_period),
            ("cycle_threshold", &mut p.cycle_threshold),
            ("rest_share", &mut p.rest_share),
            ("splice_blend", &mut p.splice_blend),
        ];
        for ((name, field), value) in fields.into_iter().zip(values) {
            if let Some(v) = opt_real(value, name)? {
                *field = v;
            }
        }
        p.validate()?;
        Ok(PyRepetitions(p))
    }

    /// The parameters in [`REPETITION_PARAMETERS`] order.
    fn values(&self) -> [f64; 9] {
        let p = &self.0;
        [
            p.velocity_sigma,
            p.jump_penalty,
            p.slope_weight,
            p.map_sigma,
            p.min_period,
            p.max_period,
            p.cycle_threshold,
            p.rest_share,
            p.splice_blend,
        ]
    }
}

#[pymethods]
impl PyRepetitions {
    /// `Repetitions(*, velocity_sigma=None, jump_penalty=None, slope_weight=None, map_sigma=None,
    /// min_period=None, max_period=None, cycle_threshold=None, rest_share=None, splice_blend=None)`: for
    /// takes that repeat a
    /// rhythmic pattern a different number of times. (0) Free rests as `Velocity`'s: only the spans where
    /// each take moves (`rest_share`; 0 aligns whole takes) are aligned. (1) The other take's cycles (`stylewarp.cycles` with `min_period`,
    /// `max_period` seconds and `cycle_threshold`). (2) The velocity features of both takes (as
    /// `Velocity`'s, `velocity_sigma` frames). (3) One exact programme (JumpDTW): inside a cycle the steps of
    /// DTW, non-diagonal ones weighted by `slope_weight`; at a cycle boundary the path may jump from the end
    /// of one cycle of the other take to the start of any cycle, at the cost `jump_penalty` — skipping
    /// cycles, or repeating them. (4) The time map smoothed by `map_sigma` reference frames between jumps.
    /// (5) The warped take cross-fades the two sides of a jump over `splice_blend` frames each.
    /// A take without cycles is aligned by the same programme without jumps. `None` keeps a parameter's
    /// default (see `repr(Repetitions())`).
    #[new]
    #[pyo3(signature = (*, velocity_sigma=None, jump_penalty=None, slope_weight=None, map_sigma=None,
        min_period=None, max_period=None, cycle_threshold=None, rest_share=None, splice_blend=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        velocity_sigma: Option<&Bound<'_, PyAny>>,
        jump_penalty: Option<&Bound<'_, PyAny>>,
        slope_weight: Option<&Bound<'_, PyAny>>,
        map_sigma: Option<&Bound<'_, PyAny>>,
        min_period: Option<&Bound<'_, PyAny>>,
        max_period: Option<&Bound<'_, PyAny>>,
        cycle_threshold: Option<&Bound<'_, PyAny>>,
        rest_share: Option<&Bound<'_, PyAny>>,
        splice_blend: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self::build([
            velocity_sigma,
            jump_penalty,
            slope_weight,
            map_sigma,
            min_period,
            max_period,
            cycle_threshold,
            rest_share,
            splice_blend,
        ])?)
    }

    /// The names of the parameters (the keys of `to_dict` besides `"method"`).
    #[classattr]
    fn parameters() -> Vec<&'static str> {
        REPETITION_PARAMETERS.to_vec()
    }

    /// `"repetitions"`.
    #[getter]
    fn name(&self) -> &'static str {
        "repetitions"
    }

    /// Gaussian-derivative width of the velocity features, frames.
    #[getter]
    fn velocity_sigma(&self) -> f64 {
        self.0.velocity_sigma
    }

    /// Cost of one jump (units of the features' mean frame distance).
    #[getter]
    fn jump_penalty(&self) -> f64 {
        self.0.jump_penalty
    }

    /// Weight of the non-diagonal steps inside a cycle.
    #[getter]
    fn slope_weight(&self) -> f64 {
        self.0.slope_weight
    }

    /// Smoothing of the time map between jumps, reference frames.
    #[getter]
    fn map_sigma(&self) -> f64 {
        self.0.map_sigma
    }

    /// Shortest cycle searched, seconds.
    #[getter]
    fn min_period(&self) -> f64 {
        self.0.min_period
    }

    /// Longest cycle searched, seconds.
    #[getter]
    fn max_period(&self) -> f64 {
        self.0.max_period
    }

    /// Smallest autocorrelation at the period that counts as rhythmic.
    #[getter]
    fn cycle_threshold(&self) -> f64 {
        self.0.cycle_threshold
    }

    /// The rest threshold (share of the 95th-percentile speed; 0: whole takes are aligned).
    #[getter]
    fn rest_share(&self) -> f64 {
        self.0.rest_share
    }

    /// Cross-fade of the warped take at a jump, reference frames on each side.
    #[getter]
    fn splice_blend(&self) -> f64 {
        self.0.splice_blend
    }

    /// The parameters as a dict (``"method": "repetitions"`` and every parameter).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("method", "repetitions")?;
        for (name, value) in REPETITION_PARAMETERS.iter().zip(self.values()) {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// The method that :meth:`to_dict` describes.
    #[classmethod]
    fn from_dict(_cls: &Bound<'_, PyType>, data: &Bound<'_, PyDict>) -> PyResult<Self> {
        check_keys(data, "repetitions", REPETITION_PARAMETERS)?;
        let mut values = Vec::with_capacity(REPETITION_PARAMETERS.len());
        for name in REPETITION_PARAMETERS {
            values.push(item(data, name)?);
        }
        let refs: Vec<Option<&Bound<'_, PyAny>>> = values.iter().map(Option::as_ref).collect();
        Ok(Self::build([
            refs[0], refs[1], refs[2], refs[3], refs[4], refs[5], refs[6], refs[7], refs[8],
        ])?)
    }

    /// `align(x, y, *, memory_limit=None)`: the method on two series (one frame per row): cycles of `y`
    /// from the series itself, velocities of the series; a `stylewarp.Alignment` (a
    /// `stylewarp.RepetitionAlignment`) whose path may jump between `y`'s cycles.
    #[pyo3(signature = (x, y, *, memory_limit=None))]
    fn align<'py>(
        slf: &Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        memory_limit: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        memory_budget(memory_limit)?;
        slf.py()
            .import("stylewarp._repetitions")?
            .getattr("align_series")?
            .call1((slf, x, y, memory_limit))
    }

    fn __repr__(&self) -> String {
        let fields: Vec<String> = REPETITION_PARAMETERS
            .iter()
            .zip(self.values())
            .map(|(name, value)| format!("{name}={}", float_repr(value)))
            .collect();
        format!("Repetitions({})", fields.join(", "))
    }
}

/// The core method of a method object or a method name (`"velocity"`, `"adaptive"`, `"fastdtw"`, `"dtw"`,
/// each with its defaults).
pub(crate) fn extract_method(value: &Bound<'_, PyAny>) -> PyResult<Method> {
    if let Ok(m) = value.cast::<PyDtw>() {
        return Ok(Method::Dtw(m.get().0));
    }
    if let Ok(m) = value.cast::<PyFastDtw>() {
        return Ok(Method::FastDtw(m.get().0));
    }
    if let Ok(m) = value.cast::<PyAdaptive>() {
        return Ok(Method::Adaptive(m.get().0));
    }
    if value.cast::<PyRepetitions>().is_ok()
        || value.extract::<String>().ok().as_deref() == Some("repetitions")
    {
        return Err(StylewarpError::InvalidParameter {
            name: "method",
            reason: "Repetitions runs on motions (stylewarp.align, stylewarp.compare_styles) or one pair at a \
                     time (Repetitions().align(x, y)), not in the parallel engine"
                .into(),
        }
        .into());
    }
    if let Ok(m) = value.cast::<PyVelocity>() {
        return Ok(Method::Velocity(m.get().0));
    }
    if let Ok(name) = value.cast::<PyString>() {
        return Ok(Method::named(&name.to_cow()?)?);
    }
    Err(StylewarpError::InvalidParameter {
        name: "method",
        reason: format!(
            "must be a method object (stylewarp.Velocity(), stylewarp.Adaptive(), stylewarp.FastDtw(), \
             stylewarp.Dtw(), stylewarp.Repetitions()) or one of \"velocity\", \"adaptive\", \"fastdtw\", \
             \"dtw\", \"repetitions\"; got {}",
            short_repr(value)
        ),
    }
    .into())
}

/// The method object of a core method.
pub(crate) fn method_object<'py>(py: Python<'py>, method: Method) -> PyResult<Bound<'py, PyAny>> {
    Ok(match method {
        Method::Dtw(p) => Bound::new(py, PyDtw(p))?.into_any(),
        Method::FastDtw(p) => Bound::new(py, PyFastDtw(p))?.into_any(),
        Method::Adaptive(p) => Bound::new(py, PyAdaptive(p))?.into_any(),
        Method::Velocity(p) => Bound::new(py, PyVelocity(p))?.into_any(),
        Method::Repetitions(p) => Bound::new(py, PyRepetitions(p))?.into_any(),
    })
}

/// `as_method(value)`: the method object of a method object (itself) or of a method name (its defaults).
#[pyfunction]
fn as_method<'py>(value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    if value.cast::<PyVelocity>().is_ok()
        || value.cast::<PyRepetitions>().is_ok()
        || (value.cast::<PyString>().is_err() && extract_method(value).is_ok())
    {
        return Ok(value.clone());
    }
    if value.extract::<String>().ok().as_deref() == Some("repetitions") {
        return Ok(Bound::new(value.py(), PyRepetitions(RepetitionParams::default()))?.into_any());
    }
    if value.extract::<String>().ok().as_deref() == Some("velocity") {
        return Ok(Bound::new(value.py(), PyVelocity(VelocityParams::default()))?.into_any());
    }
    method_object(value.py(), extract_method(value)?)
}

/// `method_from_dict(data)`: the method object that `data` (a method's `to_dict()`) describes.
#[pyfunction]
fn method_from_dict<'py>(data: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let py = data.py();
    let Ok(dict) = data.cast::<PyDict>() else {
        return Err(StylewarpError::InvalidParameter {
            name: "method",
            reason: format!(
                "method_from_dict takes the dict of Method.to_dict(), e.g. {{\"method\": \"dtw\"}}; got {}",
                short_repr(data)
            ),
        }
        .into());
    };
    let name: Option<String> = dict
        .get_item("method")?
        .and_then(|v| v.extract::<String>().ok());
    let class = match name.as_deref() {
        Some("dtw") => py.get_type::<PyDtw>(),
        Some("fastdtw") => py.get_type::<PyFastDtw>(),
        Some("adaptive") => py.get_type::<PyAdaptive>(),
        Some("velocity") => py.get_type::<PyVelocity>(),
        Some("repetitions") => py.get_type::<PyRepetitions>(),
        _ => {
            return Err(StylewarpError::InvalidParameter {
                name: "method",
                reason: format!(
                    "a method dict names its method as \"velocity\", \"adaptive\", \"fastdtw\", \"dtw\" or \
                     \"repetitions\" \
                     under the key \"method\"; got {}",
                    short_repr(data)
                ),
            }
            .into())
        }
    };
    class.call_method1("from_dict", (dict,))
}

/// Adds the method classes and functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDtw>()?;
    m.add_class::<PyFastDtw>()?;
    m.add_class::<PyAdaptive>()?;
    m.add_class::<PyVelocity>()?;
    m.add_class::<PyRepetitions>()?;
    m.add_function(wrap_pyfunction!(as_method, m)?)?;
    m.add_function(wrap_pyfunction!(method_from_dict, m)?)?;
    Ok(())
}
