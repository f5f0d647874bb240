//! The aligners as values: one parameter type per method, each with its defaults in its `Default` impl, and
//! [`Method`], the enum that names a method and its parameters. This is the single place where the methods'
//! parameters, defaults and checks live; the Python method objects (`stylewarp.Dtw`, `stylewarp.FastDtw`,
//! `stylewarp.Adaptive`, `stylewarp.Velocity`, `stylewarp.Repetitions`) wrap these types and read their
//! defaults from here.

use ndarray::ArrayView2;

use crate::control::RunControl;
use crate::dtw::{dtw_with_metric, Alignment, Metric, RunLimits, SlopeMode, StepRule};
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

/// Parameters of exact windowed DTW ([`crate::dtw_with_metric`]): the window, the step rule, the path's ends
/// and the local cost.
///
/// The default is classic DTW over the full matrix with the Euclidean local cost, the path from `(0, 0)` to
/// `(n−1, m−1)`. [`Metric::SqEuclidean`] takes the squared distance (tslearn's and dtaidistance's cost). With
/// `open_begin` / `open_end` the first sequence is matched whole inside the second: the path may start at any
/// column of row 0 and end at any column of the last row (inside the window; see [`crate::Ends`]).
///
/// ```
/// use stylewarp::{DtwParams, DtwRule, Metric};
/// let params = DtwParams::default().band(20).rule(DtwRule::MaxRun(2));
/// assert!(params.validate().is_ok());
/// assert_eq!(DtwParams::default().rule, DtwRule::Symmetric);
/// assert_eq!(DtwParams::default().metric, Metric::Euclidean);
/// let peers = DtwParams::default().metric(Metric::SqEuclidean);
/// assert_eq!(peers.metric.name(), "sqeuclidean");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DtwParams {
    /// Half-width of the slanted Sakoe-Chiba band in frames (`None`: the full matrix, the default).
    pub band: Option<usize>,
    /// The step rule (default: classic DTW).
    pub rule: DtwRule,
    /// The path may start at any column of row 0 (default: at `(0, 0)`).
    pub open_begin: bool,
    /// The path may end at any column of the last row (default: at `(n−1, m−1)`).
    pub open_end: bool,
    /// The local cost (default: [`Metric::Euclidean`]).
    pub metric: Metric,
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

    /// Sets the local cost.
    pub fn metric(mut self, metric: Metric) -> Self {
        self.metric = metric;
        self
    }

    /// Sets which ends of the path are free (see [`crate::Ends`]).
    pub fn open_ends(mut self, begin: bool, end: bool) -> Self {
        self.open_begin = begin;
        self.open_end = end;
        self
    }

    /// The path's ends as the engine's [`crate::Ends`].
    pub fn ends(&self) -> crate::Ends {
        crate::Ends {
            begin: self.open_begin,
            end: self.open_end,
        }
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

    /// The window of an `n × m` problem: the band, or the full matrix, with the path's [`DtwParams::ends`].
    pub fn window(&self, n: usize, m: usize) -> Result<Window> {
        self.window_with(n, m, &RunControl::default())
    }

    /// [`DtwParams::window`] with its bounds counted against `control`'s memory budget.
    pub fn window_with(&self, n: usize, m: usize, control: &RunControl) -> Result<Window> {
        let window = match self.band {
            Some(radius) => Window::band_with(n, m, radius, control)?,
            None => Window::full_with(n, m, control)?,
        };
        Ok(window.with_ends(self.ends()))
    }
}

/// Parameters of [`crate::fastdtw`]: the search radius (default 1, as in Salvador & Chan's reference code).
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
    /// [`crate::fastdtw`].
    FastDtw(FastDtwParams),
    /// [`crate::adaptive_dtw`].
    Adaptive(AdaptiveParams),
    /// The velocity method ([`mod@crate::velocity_align`]). On two takes run it with
    /// [`crate::velocity_align::velocity_align`]; [`Method::align`] runs it on two series
    /// ([`crate::velocity_align::series_alignment`]).
    Velocity(VelocityParams),
    /// The repetition-aware method ([`mod@crate::repetitions`]). On two takes run it with
    /// [`crate::repetitions::repetitions_align`]; [`Method::align`] runs it on two series
    /// ([`crate::repetitions::series_alignment`]: the cycles of the second series itself).
    Repetitions(RepetitionParams),
}

impl Default for Method {
    /// The default method, the same as `stylewarp.align`'s and `stylewarp.align_batch`'s: the velocity
    /// method with its default parameters.
    fn default() -> Self {
        Method::Velocity(VelocityParams::default())
    }
}

impl Method {
    /// The method's name: `"dtw"`, `"fastdtw"`, `"adaptive"`, `"velocity"` or `"repetitions"`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Dtw(_) => "dtw",
            Method::FastDtw(_) => "fastdtw",
            Method::Adaptive(_) => "adaptive",
            Method::Velocity(_) => "velocity",
            Method::Repetitions(_) => "repetitions",
        }
    }

    /// The method called `name` with its default parameters.
    pub fn named(name: &str) -> Result<Method> {
        match name {
            "dtw" => Ok(Method::Dtw(DtwParams::default())),
            "fastdtw" => Ok(Method::FastDtw(FastDtwParams::default())),
            "adaptive" => Ok(Method::Adaptive(AdaptiveParams::default())),
            "velocity" => Ok(Method::Velocity(VelocityParams::default())),
            "repetitions" => Ok(Method::Repetitions(RepetitionParams::default())),
            other => Err(StylewarpError::InvalidParameter {
                name: "method",
                reason: format!(
                    "must be \"adaptive\", \"fastdtw\", \"dtw\", \"velocity\" or \"repetitions\", got \
                     {other:?}"
                ),
            }),
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            Method::Dtw(params) => params.validate(),
            Method::FastDtw(_) => Ok(()),
            Method::Adaptive(params) => params.validate(),
            Method::Velocity(params) => params.validate(),
            Method::Repetitions(params) => params.validate(),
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
                dtw_with_metric(
                    x,
                    y,
                    &params.window_with(n, m, control)?,
                    &params.rule.for_size(n, m),
                    params.metric,
                    control,
                )
            }
            Method::FastDtw(params) => fastdtw_with(x, y, params.radius, control),
            Method::Adaptive(params) => adaptive_dtw_with(x, y, params, control),
            Method::Velocity(params) => {
                crate::velocity_align::series_alignment(params, x, y, control)
            }
            Method::Repetitions(params) => {
                crate::repetitions::series_alignment(params, x, y, control)
            }
        }
    }
}

/// Which per-frame series the [`VelocityParams`] method differentiates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocityFeatures {
    /// Joint positions relative to the hips, from forward kinematics, in the take's mean facing direction
    /// (the default).
    #[default]
    Positions,
    /// The eigenposture coordinates of the take.
    Eigenpostures,
}

/// The largest accepted refinement passes of [`VelocityParams`] (each pass is one windowed DTW).
pub const MAX_REFINE_PASSES: usize = 100;
/// The largest accepted [`VelocityParams::joint_weight_power`].
pub const MAX_JOINT_WEIGHT_POWER: f64 = 4.0;
/// The largest accepted Gaussian width in frames of [`VelocityParams`] (wider is a constant).
pub const MAX_SIGMA_FRAMES: f64 = 1e4;

/// Parameters of the velocity method, the default of the Python `align`: classic DTW with the squared
/// Euclidean cost on Gaussian-derivative velocities of the takes (joint positions by default, each joint
/// weighted by how much the reference moves it), restricted to the spans where both takes move (idle lead-in
/// and lead-out play in real time), with the resulting time map smoothed. Style-compensated run-limited
/// refinements near that path are available and off by default. The pipeline is [`mod@crate::velocity_align`] ([`Method::Velocity`]). The defaults were chosen out of sample
/// (each gesture, and each dataset, left out of the choice) on the phase-event evaluation of real style pairs
/// (`benches/eval_out_of_sample.py`; the numbers in the README, the ablation on the documentation's evaluation
/// page).
///
/// ```
/// use stylewarp::method::VelocityParams;
/// use stylewarp::Metric;
/// let params = VelocityParams::default();
/// assert_eq!((params.velocity_sigma, params.map_sigma, params.refine_passes), (2.0, 6.5, 0));
/// assert_eq!((params.metric, params.joint_weight_power), (Metric::SqEuclidean, 0.5));
/// assert!(params.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityParams {
    /// What is differentiated. Default [`VelocityFeatures::Positions`].
    pub features: VelocityFeatures,
    /// Standard deviation in frames of the Gaussian derivative. Default 2.
    pub velocity_sigma: f64,
    /// A take rests where its mean joint speed is below this share of its 95th percentile; only the span
    /// between its first and last moving frame is aligned. `None` aligns the whole takes. Default 0.1.
    pub rest_share: Option<f64>,
    /// Local cost of the velocity path. Default [`Metric::SqEuclidean`]: a frame where one take moves
    /// fast and the other does not costs more than several frames of small differences, so the path keeps
    /// the onsets and stops together (out of sample it was the better cost on both datasets).
    pub metric: Metric,
    /// Each joint's velocity (each coordinate's, for [`VelocityFeatures::Eigenpostures`]) is weighted by the
    /// reference's root-mean-square speed of that joint to this power, the same weights for both takes
    /// (0: all joints alike). Default 0.5: the joints that carry the gesture decide the path, the idle sway
    /// of the others does not.
    pub joint_weight_power: f64,
    /// Style-compensated refinements of the velocity path. Default 0 (out of sample, every pass helped one
    /// dataset and hurt the other).
    pub refine_passes: usize,
    /// Window of each refinement: the current path grown by this many frames. Default 20.
    pub refine_radius: usize,
    /// Run limit of the refinements (relaxed where it admits no path in the window); `None` for none.
    /// Default 3.
    pub max_run: Option<usize>,
    /// Width in frames of the slow offset of the style compensation. Default 8.
    pub compensation_sigma: f64,
    /// Standard deviation in reference frames of the smoothing of the time map (0: none). Default 6.5.
    pub map_sigma: f64,
}

impl Default for VelocityParams {
    fn default() -> Self {
        VelocityParams {
            features: VelocityFeatures::Positions,
            velocity_sigma: 2.0,
            rest_share: Some(0.1),
            metric: Metric::SqEuclidean,
            joint_weight_power: 0.5,
            refine_passes: 0,
            refine_radius: 20,
            max_run: Some(3),
            compensation_sigma: 8.0,
            map_sigma: 6.5,
        }
    }
}

impl VelocityParams {
    /// Checks every parameter; the error names the bad one and what is allowed.
    pub fn validate(&self) -> Result<()> {
        let sigma = |name: &'static str, value: f64, zero_ok: bool| {
            let low_ok = if zero_ok { value >= 0.0 } else { value > 0.0 };
            if low_ok && value <= MAX_SIGMA_FRAMES {
                Ok(())
            } else {
                Err(StylewarpError::InvalidParameter {
                    name,
                    reason: format!(
                        "must be a number of frames in {}0, {MAX_SIGMA_FRAMES}], got {value}",
                        if zero_ok { "[" } else { "(" }
                    ),
                })
            }
        };
        sigma("velocity_sigma", self.velocity_sigma, true)?;
        sigma("compensation_sigma", self.compensation_sigma, false)?;
        sigma("map_sigma", self.map_sigma, true)?;
        if !(0.0..=MAX_JOINT_WEIGHT_POWER).contains(&self.joint_weight_power) {
            return Err(StylewarpError::InvalidParameter {
                name: "joint_weight_power",
                reason: format!(
                    "must be a power in [0, {MAX_JOINT_WEIGHT_POWER}] (0: all joints alike), got {}",
                    self.joint_weight_power
                ),
            });
        }
        if let Some(share) = self.rest_share {
            if !(share > 0.0 && share < 1.0) {
                return Err(StylewarpError::InvalidParameter {
                    name: "rest_share",
                    reason: format!(
                        "must be a fraction in (0, 1) (or None to align whole takes), got {share}"
                    ),
                });
            }
        }
        if self.refine_passes > MAX_REFINE_PASSES {
            return Err(StylewarpError::InvalidParameter {
                name: "refine_passes",
                reason: format!(
                    "must be at most {MAX_REFINE_PASSES}, got {}",
                    self.refine_passes
                ),
            });
        }
        if self.max_run == Some(0) {
            return Err(StylewarpError::InvalidParameter {
                name: "max_run",
                reason: "must be at least 1 (or None for no run limit)".into(),
            });
        }
        Ok(())
    }
}

/// Parameters of the repetition-aware method (`stylewarp.Repetitions`), for takes that repeat a rhythmic
/// pattern a different number of times (steps of a walk, strokes of a wave): the other take's cycles are
/// detected (`stylewarp.cycles`), and one exact programme ([`StepRule::Jump`]) aligns the velocity features
/// of the two takes (as [`VelocityParams`]' first step), letting the path skip whole cycles of the other
/// take or repeat them at cycle boundaries, where the poses match. The time map is smoothed between the
/// jumps. The pipeline is [`mod@crate::repetitions`] ([`Method::Repetitions`]); `stylewarp.cycles` takes its
/// period range and threshold from these defaults too. The
/// defaults were chosen on the gait benchmark (`benches/eval_gait.py`); the leave-one-dataset-out study
/// (`benches/eval_repetitions_out_of_sample.py`) found no grid point that meets its targets out of sample.
///
/// ```
/// use stylewarp::method::RepetitionParams;
/// let params = RepetitionParams::default();
/// assert!(params.validate().is_ok());
/// assert!(RepetitionParams { jump_penalty: -1.0, ..params }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepetitionParams {
    /// Standard deviation in frames of the Gaussian derivative of the velocity features. Default 2.
    pub velocity_sigma: f64,
    /// Cost of one jump, in units of the features' mean frame distance (the features have unit mean
    /// spread). Default 8.
    pub jump_penalty: f64,
    /// Weight `k ≥ 1` of the non-diagonal steps inside a cycle (1: classic DTW). Default 1.
    pub slope_weight: f64,
    /// Standard deviation in reference frames of the smoothing of the time map between jumps. Default 3.
    pub map_sigma: f64,
    /// Shortest and longest cycle searched, seconds. Default 0.2 and 2.5.
    pub min_period: f64,
    /// See `min_period`.
    pub max_period: f64,
    /// Smallest autocorrelation at the period that counts as rhythmic, in (0, 1). Default 0.3.
    pub cycle_threshold: f64,
    /// Free rests as [`VelocityParams::rest_share`]: only the span between each take's first and last frame
    /// whose mean joint speed reaches this share of its 95th percentile is aligned, the idle lead-in and
    /// lead-out play in real time; 0 aligns the whole takes. Default 0.1.
    pub rest_share: f64,
    /// Reference frames on each side of a jump over which the warped take cross-fades the two pieces (0:
    /// a cut). Default 4.
    pub splice_blend: f64,
}

impl Default for RepetitionParams {
    fn default() -> Self {
        RepetitionParams {
            velocity_sigma: 2.0,
            jump_penalty: 8.0,
            slope_weight: 1.0,
            map_sigma: 3.0,
            min_period: 0.2,
            max_period: 2.5,
            cycle_threshold: 0.3,
            rest_share: 0.1,
            splice_blend: 4.0,
        }
    }
}

impl RepetitionParams {
    /// Checks every parameter; the error names the bad one and what is allowed.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, reason: String| {
            Err(StylewarpError::InvalidParameter { name, reason })
        };
        for (name, value) in [
            ("velocity_sigma", self.velocity_sigma),
            ("map_sigma", self.map_sigma),
            ("splice_blend", self.splice_blend),
        ] {
            if !(0.0..=MAX_SIGMA_FRAMES).contains(&value) {
                return bad(
                    name,
                    format!("must be a number of frames in [0, {MAX_SIGMA_FRAMES}], got {value}"),
                );
            }
        }
        if !(self.jump_penalty.is_finite() && self.jump_penalty >= 0.0) {
            return bad(
                "jump_penalty",
                format!("must be a finite number ≥ 0, got {}", self.jump_penalty),
            );
        }
        if !(self.slope_weight.is_finite() && self.slope_weight >= 1.0) {
            return bad(
                "slope_weight",
                format!(
                    "must be a finite number ≥ 1 (1 is classic DTW), got {}",
                    self.slope_weight
                ),
            );
        }
        if !(self.min_period.is_finite() && self.min_period > 0.0) {
            return bad(
                "min_period",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.min_period
                ),
            );
        }
        if !(self.max_period.is_finite() && self.max_period > self.min_period) {
            return bad(
                "max_period",
                format!(
                    "must be a number of seconds above min_period ({}), got {}",
                    self.min_period, self.max_period
                ),
            );
        }
        if !(0.0..1.0).contains(&self.rest_share) {
            return bad(
                "rest_share",
                format!(
                    "must be a fraction in [0, 1) (0 aligns whole takes), got {}",
                    self.rest_share
                ),
            );
        }
        if !(self.cycle_threshold > 0.0 && self.cycle_threshold < 1.0) {
            return bad(
                "cycle_threshold",
                format!("must be in (0, 1), got {}", self.cycle_threshold),
            );
        }
        Ok(())
    }
}
