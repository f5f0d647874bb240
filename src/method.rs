//! The aligners as values: one parameter type per method, each with its defaults in its `Default` impl, and
//! [`Method`], the enum that names a method and its parameters. This is the single place where the methods'
//! parameters, defaults and checks live; the Python method objects (`stylewarp.Dtw`, `stylewarp.FastDtw`,
//! `stylewarp.Adaptive`) wrap these types and read their defaults from here.

use ndarray::ArrayView2;

use crate::control::RunControl;
use crate::dtw::{dtw_with, Alignment, RunLimits, SlopeMode, StepRule};
use crate::multilevel::{adaptive_dtw_with, fastdtw_with, validate_pair, AdaptiveParams};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// The step rule of [`DtwParams`], independent of the pair sizes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DtwRule {
    /// Classic DTW (the default).
    #[default]
    Symmetric,
    /// Non-diagonal steps weighted by `k` (see [`SlopeMode`]).
    SlopeWeight {
        /// The weight, finite and ≥ 1.
        k: f64,
        /// Local or accumulated weighting.
        mode: SlopeMode,
    },
    /// Exact `max_run`: at most this many consecutive holds or skips.
    MaxRun(usize),
}

impl DtwRule {
    /// The engine's rule for an `n × m` problem. A run limit above `max(n, m)` can never bind, so it is
    /// capped there (the engine's run counters then stay within the problem's size).
    pub fn for_size(&self, n: usize, m: usize) -> StepRule {
        match *self {
            DtwRule::Symmetric => StepRule::Symmetric,
            DtwRule::SlopeWeight { k, mode } => StepRule::SlopeWeight { k, mode },
            DtwRule::MaxRun(l) => StepRule::MaxRun(RunLimits::uniform(l.min(n.max(m)), n, m)),
        }
    }
}

/// Parameters of exact windowed DTW ([`crate::dtw`]): the window and the step rule.
///
/// The default is classic DTW over the full matrix.
///
/// ```
/// use stylewarp::{DtwParams, DtwRule};
/// let params = DtwParams::default().band(20).rule(DtwRule::MaxRun(2));
/// assert!(params.validate().is_ok());
/// assert_eq!(DtwParams::default().rule, DtwRule::Symmetric);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DtwParams {
    /// Half-width of the slanted Sakoe-Chiba band in frames (`None`: the full matrix, the default).
    pub band: Option<usize>,
    /// The step rule (default: classic DTW).
    pub rule: DtwRule,
}

impl DtwParams {
    /// Sets the band half-width.
    pub fn band(mut self, band: usize) -> Self {
        self.band = Some(band);
        self
    }

    /// Sets the step rule.
    pub fn rule(mut self, rule: DtwRule) -> Self {
        self.rule = rule;
        self
    }

    /// Checks every parameter; the error names the bad one and what is allowed.
    pub fn validate(&self) -> Result<()> {
        if let DtwRule::SlopeWeight { k, .. } = self.rule {
            if !(k.is_finite() && k >= 1.0) {
                return Err(StylewarpError::InvalidParameter {
                    name: "slope_weight",
                    reason: format!("must be a finite number ≥ 1 (1 is classic DTW), got {k}"),
                });
            }
        }
        Ok(())
    }

    /// The window of an `n × m` problem: the band, or the full matrix.
    pub fn window(&self, n: usize, m: usize) -> Result<Window> {
        match self.band {
            Some(radius) => Window::band(n, m, radius),
            None => Window::full(n, m),
        }
    }
}

/// Parameters of [`fastdtw`]: the search radius (default 1, as in Salvador & Chan's reference code).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastDtwParams {
    /// Search radius around the projected path at every level.
    pub radius: usize,
}

impl Default for FastDtwParams {
    fn default() -> Self {
        FastDtwParams { radius: 1 }
    }
}

/// An alignment method and its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// Exact windowed DTW.
    Dtw(DtwParams),
    /// [`fastdtw`].
    FastDtw(FastDtwParams),
    /// [`adaptive_dtw`].
    Adaptive(AdaptiveParams),
}

impl Default for Method {
    /// The default method: Adaptive DTW with its default parameters.
    fn default() -> Self {
        Method::Adaptive(AdaptiveParams::default())
    }
}

impl Method {
    /// The method's name: `"dtw"`, `"fastdtw"` or `"adaptive"`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Dtw(_) => "dtw",
            Method::FastDtw(_) => "fastdtw",
            Method::Adaptive(_) => "adaptive",
        }
    }

    /// The method called `name` with its default parameters.
    pub fn named(name: &str) -> Result<Method> {
        match name {
            "dtw" => Ok(Method::Dtw(DtwParams::default())),
            "fastdtw" => Ok(Method::FastDtw(FastDtwParams::default())),
            "adaptive" => Ok(Method::Adaptive(AdaptiveParams::default())),
            other => Err(StylewarpError::InvalidParameter {
                name: "method",
                reason: format!("must be \"adaptive\", \"fastdtw\" or \"dtw\", got {other:?}"),
            }),
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            Method::Dtw(params) => params.validate(),
            Method::FastDtw(_) => Ok(()),
            Method::Adaptive(params) => params.validate(),
        }
    }

    /// Aligns one pair under [`RunControl::default`] (the default memory budget, no cancel flag).
    pub fn align(&self, x: ArrayView2<f64>, y: ArrayView2<f64>) -> Result<Alignment> {
        self.align_with(x, y, &RunControl::default())
    }

    /// Aligns one pair under a memory budget and a cancel flag (see [`crate::control`]).
    pub fn align_with(
        &self,
        x: ArrayView2<f64>,
        y: ArrayView2<f64>,
        control: &RunControl,
    ) -> Result<Alignment> {
        self.validate()?;
        match self {
            Method::Dtw(params) => {
                validate_pair(x, y)?;
                let (n, m) = (x.nrows(), y.nrows());
                dtw_with(
                    x,
                    y,
                    &params.window(n, m)?,
                    &params.rule.for_size(n, m),
                    control,
                )
            }
            Method::FastDtw(params) => fastdtw_with(x, y, params.radius, control),
            Method::Adaptive(params) => adaptive_dtw_with(x, y, params, control),
        }
    }
}
