//! What the alignment bindings share: keyword arguments turned into core parameters (counts, slope modes,
//! the DTW step rule, the adaptive parameters) and a core [`Alignment`] turned into the tuple they return.

use ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::batch::DtwRule;
use crate::multilevel::{AdaptiveParams, Schedule};
use crate::{Alignment, SlopeMode, StylewarpError};

/// What a binding returns for one alignment: the `(K, 2)` int64 path, the cost and the plain distance.
pub(crate) type PyAlignment<'py> = (Bound<'py, PyArray2<i64>>, f64, f64);

/// The `(path, cost, distance)` tuple of an alignment; column 0 of the path indexes the first series.
pub(crate) fn to_tuple(py: Python<'_>, alignment: Alignment) -> PyAlignment<'_> {
    let cells = &alignment.path;
    let path = Array2::from_shape_fn(
        (cells.len(), 2),
        |(r, c)| if c == 0 { cells[r].0 } else { cells[r].1 } as i64,
    );
    (path.into_pyarray(py), alignment.cost, alignment.distance)
}

/// A non-negative count given as a Python int (negative values get a clear error instead of OverflowError).
pub(crate) fn count(value: i64, name: &'static str) -> Result<usize, StylewarpError> {
    usize::try_from(value).map_err(|_| StylewarpError::InvalidParameter {
        name,
        reason: format!("must be a non-negative integer, got {value}"),
    })
}

/// `slope_weight_mode`: `"local"` or `"accumulated"`.
pub(crate) fn slope_mode(mode: &str) -> Result<SlopeMode, StylewarpError> {
    match mode {
        "local" => Ok(SlopeMode::Local),
        "accumulated" => Ok(SlopeMode::Accumulated),
        other => Err(StylewarpError::InvalidParameter {
            name: "slope_weight_mode",
            reason: format!("must be \"local\" or \"accumulated\", got {other:?}"),
        }),
    }
}

/// The DTW step rule from `max_run` / `slope_weight` (exclusive; neither gives classic DTW).
pub(crate) fn dtw_rule(
    max_run: Option<usize>,
    slope_weight: Option<f64>,
    mode: SlopeMode,
) -> Result<DtwRule, StylewarpError> {
    match (max_run, slope_weight) {
        (Some(_), Some(_)) => Err(StylewarpError::InvalidParameter {
            name: "max_run",
            reason: "max_run and slope_weight are exclusive; give one of them".to_string(),
        }),
        (Some(l), None) => Ok(DtwRule::MaxRun(l)),
        (None, Some(k)) => Ok(DtwRule::SlopeWeight { k, mode }),
        (None, None) => Ok(DtwRule::Symmetric),
    }
}

/// The keyword arguments of the adaptive aligner, as `adaptive_dtw` and `align_batch(method="adaptive")`
/// take them (with the defaults already applied).
pub(crate) struct AdaptiveArgs<'a> {
    /// Window growth per level.
    pub radius: i64,
    /// `"runs"` (the default) or `"paper"`.
    pub schedule: &'a str,
    /// The run limit of the `"runs"` schedule.
    pub max_run: i64,
    /// The coarsest level's slope weight of the `"paper"` schedule.
    pub slope_weight: f64,
    /// The slope weight added per finer level of the `"paper"` schedule.
    pub slope_increment: f64,
    /// The slope weighting of the `"paper"` schedule.
    pub slope_weight_mode: &'a str,
    /// Style-compensation passes (0 disables them).
    pub compensation_passes: i64,
    /// Gaussian width, in frames, of the compensation's slow offset.
    pub compensation_sigma: f64,
}

impl AdaptiveArgs<'_> {
    /// The validated core parameters.
    pub(crate) fn params(&self) -> Result<AdaptiveParams, StylewarpError> {
        let schedule = match self.schedule {
            "runs" => Schedule::runs(count(self.max_run, "max_run")?),
            "paper" => Schedule::PaperSlopeWeight {
                k0: self.slope_weight,
                increment: self.slope_increment,
                mode: slope_mode(self.slope_weight_mode)?,
            },
            other => {
                return Err(StylewarpError::InvalidParameter {
                    name: "schedule",
                    reason: format!("must be \"runs\" (the default) or \"paper\", got {other:?}"),
                })
            }
        };
        let params = AdaptiveParams::default()
            .radius(count(self.radius, "radius")?)
            .schedule(schedule)
            .compensation_passes(count(self.compensation_passes, "compensation_passes")?)
            .compensation_sigma(self.compensation_sigma);
        params.validate()?;
        Ok(params)
    }
}
