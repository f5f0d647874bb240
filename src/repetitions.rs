//! The repetition-aware method ([`crate::Method::Repetitions`], [`RepetitionParams`]): JumpDTW over the other
//! take's cycles.
//!
//! When two takes repeat a rhythmic pattern a different number of times (a walk of four strides against one
//! of six), classic DTW squeezes or stretches whole cycles. Here:
//!
//! 0. **Free rests** (as the velocity method's): only the span between each take's first and last frame
//!    whose mean joint speed reaches `rest_share` of its 95th percentile is aligned
//!    ([`crate::velocity_align::active_span`]); the idle lead-in and lead-out play at tempo 1
//!    (`rest_share = 0`: whole takes).
//! 1. **Cycles** of the other take ([`crate::cycles::find_cycles`] on a pose series of it: the eigenposture
//!    coordinates of a basis fitted on the take in Python); those inside its aligned span.
//! 2. **Features**: the velocity features of both takes ([`crate::velocity_align::motion_velocity`], or for
//!    plain series [`crate::velocity_align::series_velocity`]), `velocity_sigma` frames.
//! 3. **One exact programme** ([`StepRule::Jump`]): inside a cycle of the other take the usual steps apply
//!    (non-diagonal ones weighted by `slope_weight`); from the end of any cycle the path may jump to the
//!    start of any cycle at the cost `jump_penalty`. With fewer than two cycles it is the same programme
//!    without jumps.
//! 4. **Time map** ([`segment_time_map`]): the path cut at its jumps into monotone pieces; each piece's map
//!    ([`crate::path::time_map`]) smoothed by `map_sigma` reference frames on its own
//!    ([`crate::velocity_align::smooth_time_map`]), so the map jumps exactly where the path does.

use ndarray::{s, ArrayView2};

use crate::control::RunControl;
use crate::cycles::{find_cycles, format_g, CycleParams, Cycles};
use crate::dtw::{dtw_with, dtw_with_metric, Alignment, JumpRule, Metric, SlopeMode, StepRule};
use crate::method::RepetitionParams;
use crate::motion::Motion;
use crate::velocity_align::{
    active_span, derivative, motion_velocity, series_velocity, smooth_time_map,
};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// Frames per second a plain series is taken at by [`align_series`] (the method's periods are seconds): the
/// rate of the public motion-capture takes.
pub const SERIES_FPS: f64 = 30.0;

/// The fewest cycles the finder of the method asks for.
pub const MIN_CYCLES: usize = 2;

/// What the jump programme of one pair needs besides `jump_penalty`, `slope_weight` and `map_sigma`:
/// computed once ([`motion_inputs`], [`series_inputs`]) and reusable for every choice of those.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitionInputs {
    /// `(n, d)` velocity features of the reference.
    pub reference_features: ndarray::Array2<f64>,
    /// `(m, d)` velocity features of the other take.
    pub other_features: ndarray::Array2<f64>,
    /// The active spans `((first, last) of the reference, (first, last) of the other)`; `None` for the
    /// whole takes (`rest_share` 0).
    pub spans: Option<((usize, usize), (usize, usize))>,
    /// The other take's cycles (none found: no jumps).
    pub cycles: Cycles,
}

/// The result of the method on one pair.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitionMap {
    /// The path on the whole takes, from `(0, 0)` to `(n − 1, m − 1)`: monotone in the reference (first
    /// index), jumping in the other take between its cycles; the rests outside the spans as straight lines.
    pub path: Vec<(usize, usize)>,
    /// `(n,)` fractional frame of the other take per reference frame, in `[0, m − 1]`, monotone between the
    /// jumps.
    pub time_map: Vec<f64>,
    /// The programme's cost on the features.
    pub cost: f64,
    /// The other take's cycles (as found on the whole take).
    pub cycles: Cycles,
}

impl RepetitionMap {
    /// The path's jumps: `(reference frame entered, other frame before, other frame after)` of every step
    /// that is not `(1, 0)`, `(0, 1)` or `(1, 1)`.
    pub fn jumps(&self) -> Vec<(usize, usize, usize)> {
        path_jumps(&self.path)
    }
}

/// Whether a step from `a` to `b` is an ordinary DTW step `(1, 0)`, `(0, 1)` or `(1, 1)`.
fn ordinary(a: (usize, usize), b: (usize, usize)) -> bool {
    let (di, dj) = (b.0 as i64 - a.0 as i64, b.1 as i64 - a.1 as i64);
    (di == 1 && (dj == 0 || dj == 1)) || (di == 0 && dj == 1)
}

/// The jumps of a path: `(reference frame entered, other frame before, other frame after)` of every step that
/// is not `(1, 0)`, `(0, 1)` or `(1, 1)`.
///
/// ```
/// let jumps = stylewarp::repetitions::path_jumps(&[(0, 0), (1, 1), (2, 0), (3, 1)]);
/// assert_eq!(jumps, vec![(2, 1, 0)]);
/// ```
pub fn path_jumps(path: &[(usize, usize)]) -> Vec<(usize, usize, usize)> {
    path.windows(2)
        .filter(|w| !ordinary(w[0], w[1]))
        .map(|w| (w[1].0, w[0].1, w[1].1))
        .collect()
}

/// The path cut before every jump: its monotone pieces.
pub fn path_segments(path: &[(usize, usize)]) -> Vec<&[(usize, usize)]> {
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..path.len() {
        if !ordinary(path[k - 1], path[k]) {
            out.push(&path[start..k]);
            start = k;
        }
    }
    if start < path.len() {
        out.push(&path[start..]);
    }
    out
}

/// The time map of a path with jumps over `n` reference frames and `m` frames of the other take: each
/// monotone piece's map ([`crate::path::time_map`]) smoothed by `sigma` reference frames on its own and kept
/// within the piece's columns; `(n,)` in `[0, m − 1]`.
///
/// # Errors
/// [`StylewarpError::InvalidWindow`] (from the pieces' [`crate::path::validate_path`]) for a path whose
/// pieces are not monotone paths or that does not cover the `n` reference frames once; those of
/// [`smooth_time_map`].
pub fn segment_time_map(
    path: &[(usize, usize)],
    n: usize,
    m: usize,
    sigma: f64,
) -> Result<Vec<f64>> {
    if n == 0 || m == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "a time map's takes",
        });
    }
    let mut tau = vec![f64::NAN; n];
    for seg in path_segments(path) {
        let (i0, j0) = seg[0];
        let local: Vec<(usize, usize)> = seg.iter().map(|&(i, j)| (i - i0, j - j0)).collect();
        let (ns, ms) = (local[local.len() - 1].0 + 1, local[local.len() - 1].1 + 1);
        if i0 + ns > n || j0 + ms > m {
            return Err(StylewarpError::InvalidWindow(format!(
                "a piece of the path leaves the {n} × {m} matrix"
            )));
        }
        let piece: Vec<f64> = crate::path::time_map(&local, ns, ms)?
            .into_iter()
            .map(|t| t + j0 as f64)
            .collect();
        let (lo, hi) = (j0 as f64, seg[seg.len() - 1].1 as f64);
        for (k, t) in smooth_time_map(&piece, sigma, None)?
            .into_iter()
            .enumerate()
        {
            tau[i0 + k] = t.clamp(lo, hi);
        }
    }
    if tau.iter().any(|t| t.is_nan()) {
        return Err(StylewarpError::InvalidWindow(format!(
            "the path does not cover all {n} reference frames"
        )));
    }
    Ok(tau
        .into_iter()
        .map(|t| t.clamp(0.0, (m - 1) as f64))
        .collect())
}

/// `found`'s boundaries that lie in the other take's aligned span `(first, last)`, shifted to it (none found
/// when fewer than two whole cycles remain).
fn in_span(found: &Cycles, span: (usize, usize)) -> Cycles {
    if !found.found() {
        return found.clone();
    }
    let keep: Vec<usize> = found
        .boundaries
        .iter()
        .filter(|&&b| b >= span.0 && b <= span.1 + 1)
        .map(|&b| b - span.0)
        .collect();
    if keep.len() < 3 {
        return Cycles::not_found(
            format!(
                "fewer than two of the take's {} cycles lie in its aligned span",
                found.len()
            ),
            found.period,
            found.strength,
        );
    }
    Cycles {
        boundaries: keep,
        ..found.clone()
    }
}

/// The programme of step 3 on the features `fx`, `fy`: the jump rule over `cycles`' boundaries, or the same
/// rule without jumps with fewer than two cycles (one cycle's only jump would repeat it whole).
fn jump_path(
    params: &RepetitionParams,
    fx: ArrayView2<f64>,
    fy: ArrayView2<f64>,
    cycles: &Cycles,
    control: &RunControl,
) -> Result<Alignment> {
    let (n, m) = (fx.nrows(), fy.nrows());
    let window = Window::full_with(n, m, control)?;
    if cycles.len() < 2 {
        let rule = if params.slope_weight == 1.0 {
            StepRule::Symmetric
        } else {
            StepRule::SlopeWeight {
                k: params.slope_weight,
                mode: SlopeMode::Local,
            }
        };
        return dtw_with_metric(fx, fy, &window, &rule, Metric::Euclidean, control);
    }
    let rule = StepRule::Jump(JumpRule {
        boundaries: cycles.boundaries.clone(),
        penalty: params.jump_penalty,
        slope_weight: params.slope_weight,
    });
    dtw_with(fx, fy, &window, &rule, control)
}

/// The cells of a monotone path from `start` to `stop` (both included) as close to the straight line as the
/// steps allow (ties rounded to even, as numpy's `round`).
fn corner_path(start: (usize, usize), stop: (usize, usize)) -> Vec<(usize, usize)> {
    let (di, dj) = (stop.0 - start.0, stop.1 - start.1);
    let steps = di.max(dj);
    if steps == 0 {
        return vec![start];
    }
    (0..=steps)
        .map(|k| {
            let t = k as f64 / steps as f64;
            (
                start.0 + (t * di as f64).round_ties_even() as usize,
                start.1 + (t * dj as f64).round_ties_even() as usize,
            )
        })
        .collect()
}

/// The cycle finder's parameters for a take of `frame_time` seconds per frame (periods of at least two
/// frames whatever the method's `min_period`), or why there are none (a period range below two frames).
fn take_cycle_params(
    params: &RepetitionParams,
    frame_time: f64,
) -> std::result::Result<CycleParams, String> {
    let (lo, hi) = (params.min_period.max(2.0 * frame_time), params.max_period);
    if hi > lo {
        Ok(CycleParams {
            min_period: lo / frame_time,
            max_period: hi / frame_time,
            threshold: params.cycle_threshold,
            min_cycles: MIN_CYCLES,
        })
    } else {
        Err(format!(
            "max_period ({} s) is not above two frames",
            format_g(hi)
        ))
    }
}

/// The cycles of a take of `frame_time` seconds per frame from its pose series `coords` (periods of the
/// method in seconds; at least two frames).
///
/// # Errors
/// Those of [`find_cycles`].
pub fn take_cycles(
    params: &RepetitionParams,
    coords: ArrayView2<f64>,
    frame_time: f64,
) -> Result<Cycles> {
    params.validate()?;
    match take_cycle_params(params, frame_time) {
        Ok(cycle_params) => find_cycles(coords, &cycle_params),
        Err(reason) => Ok(Cycles::not_found(reason, f64::NAN, f64::NAN)),
    }
}

/// Steps 0–2 for two takes of one skeleton: the velocity features, the active spans and the other take's
/// cycles, found on `other_coords` (`(m, r)`, a pose series of the other take: the eigenposture coordinates
/// of a basis fitted on it in Python; the linearized rotations, or any other series of its poses, from Rust).
///
/// # Errors
/// [`StylewarpError::ShapeMismatch`] for takes of different skeletons or coordinates of another length than
/// the other take; those of [`RepetitionParams::validate`], [`motion_velocity`], [`active_span`] and
/// [`find_cycles`].
pub fn motion_inputs(
    params: &RepetitionParams,
    reference: &Motion,
    other: &Motion,
    other_coords: ArrayView2<f64>,
) -> Result<RepetitionInputs> {
    params.validate()?;
    if reference.skeleton.parents != other.skeleton.parents {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the takes have different skeletons ({} and {} joints, or other parents)",
            reference.n_joints(),
            other.n_joints()
        )));
    }
    if other_coords.nrows() != other.n_frames() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "{} coordinate frames for a take of {} frames",
            other_coords.nrows(),
            other.n_frames()
        )));
    }
    let (reference_features, other_features, spans) = motion_features(params, reference, other)?;
    let cycles = take_cycles(params, other_coords, other.frame_time)?;
    Ok(RepetitionInputs {
        reference_features,
        other_features,
        spans,
        cycles,
    })
}

/// The velocity features of two takes and their active spans: [`RepetitionInputs`] but for the cycles.
type TakeFeatures = (
    ndarray::Array2<f64>,
    ndarray::Array2<f64>,
    Option<((usize, usize), (usize, usize))>,
);

/// Steps 0 and 2 for two takes: their velocity features ([`motion_velocity`], `velocity_sigma` frames) and,
/// with `rest_share` above 0, their active spans ([`active_span`] of the mean joint speed).
///
/// # Errors
/// Those of [`RepetitionParams::validate`], [`motion_velocity`] and [`active_span`].
pub fn motion_features(
    params: &RepetitionParams,
    reference: &Motion,
    other: &Motion,
) -> Result<TakeFeatures> {
    params.validate()?;
    let (vx, vy) = (
        motion_velocity(reference, params.velocity_sigma)?,
        motion_velocity(other, params.velocity_sigma)?,
    );
    let spans = if params.rest_share > 0.0 {
        let span = |speed: &ndarray::Array1<f64>| active_span(&speed.to_vec(), params.rest_share);
        Some((span(&vx.speed)?, span(&vy.speed)?))
    } else {
        None
    };
    Ok((vx.features, vy.features, spans))
}

/// Steps 0–2 for two plain series `x` `(n, d)` and `y` `(m, d)`, one frame per row: their own velocities,
/// the spans where the norm of the (unscaled) velocity reaches `rest_share` of its 95th percentile, and the
/// cycles of `y` itself (the method's periods in seconds at [`SERIES_FPS`] frames per second).
///
/// # Errors
/// Those of the pair check (empty, mismatched or non-finite series), [`RepetitionParams::validate`], [`derivative`],
/// [`active_span`] and [`find_cycles`].
pub fn series_inputs(
    params: &RepetitionParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
) -> Result<RepetitionInputs> {
    params.validate()?;
    crate::multilevel::validate_pair(x, y)?;
    let sigma = params.velocity_sigma;
    let (fx, fy) = (series_velocity(x, sigma)?, series_velocity(y, sigma)?);
    let (lo, hi) = (
        (params.min_period * SERIES_FPS).max(2.0),
        params.max_period * SERIES_FPS,
    );
    let cycles = if hi > lo {
        find_cycles(
            y,
            &CycleParams {
                min_period: lo,
                max_period: hi,
                threshold: params.cycle_threshold,
                min_cycles: MIN_CYCLES,
            },
        )?
    } else {
        Cycles::not_found(
            format!(
                "max_period ({} frames at {} fps) is not above two frames",
                format_g(hi),
                format_g(SERIES_FPS)
            ),
            f64::NAN,
            f64::NAN,
        )
    };
    let spans = if params.rest_share > 0.0 {
        let span = |series: ArrayView2<f64>| -> Result<(usize, usize)> {
            let speed: Vec<f64> = derivative(series, sigma)?
                .rows()
                .into_iter()
                .map(|r| {
                    let squares: Vec<f64> = r.iter().map(|v| v * v).collect();
                    crate::velocity::pairwise_sum(&squares).sqrt()
                })
                .collect();
            active_span(&speed, params.rest_share)
        };
        Some((span(x)?, span(y)?))
    } else {
        None
    };
    Ok(RepetitionInputs {
        reference_features: fx,
        other_features: fy,
        spans,
        cycles,
    })
}

/// Steps 3 and 4 on prepared inputs: the jump programme on the active spans, the rests outside them at
/// tempo 1 (skipped or held where they differ in length), the whole path and the time map.
///
/// # Errors
/// [`StylewarpError::ShapeMismatch`] for features of different widths or spans outside the takes; those of
/// [`RepetitionParams::validate`], of the DTW (memory budget, cancel flag of `control`) and of
/// [`segment_time_map`].
pub fn align_inputs(
    params: &RepetitionParams,
    inputs: &RepetitionInputs,
    control: &RunControl,
) -> Result<RepetitionMap> {
    params.validate()?;
    let (fx, fy) = (&inputs.reference_features, &inputs.other_features);
    let (n, m) = (fx.nrows(), fy.nrows());
    if n == 0 || m == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "the features of a take",
        });
    }
    if fx.ncols() != fy.ncols() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "features of {} and {} columns",
            fx.ncols(),
            fy.ncols()
        )));
    }
    let ((r0, r1), (o0, o1)) = inputs.spans.unwrap_or(((0, n - 1), (0, m - 1)));
    if r0 > r1 || r1 >= n || o0 > o1 || o1 >= m {
        return Err(StylewarpError::ShapeMismatch(format!(
            "spans {:?} and {:?} do not lie inside takes of {n} and {m} frames",
            (r0, r1),
            (o0, o1)
        )));
    }
    let inner = in_span(&inputs.cycles, (o0, o1));
    let alignment = jump_path(
        params,
        fx.slice(s![r0..=r1, ..]),
        fy.slice(s![o0..=o1, ..]),
        &inner,
        control,
    )?;
    let core = &alignment.path;
    let mid = segment_time_map(core, r1 - r0 + 1, o1 - o0 + 1, params.map_sigma)?;
    let top = (m - 1) as f64;
    let mut time_map = Vec::with_capacity(n);
    time_map.extend((0..r0).map(|i| mid[0] + o0 as f64 - (r0 - i) as f64));
    time_map.extend(mid.iter().map(|t| t + o0 as f64));
    time_map.extend((r1 + 1..n).map(|i| mid[mid.len() - 1] + o0 as f64 + (i - r1) as f64));
    for t in &mut time_map {
        *t = t.clamp(0.0, top);
    }
    let (first, last) = (core[0], core[core.len() - 1]);
    let (first, last) = ((first.0 + r0, first.1 + o0), (last.0 + r0, last.1 + o0));
    let mut path = corner_path((0, 0), first);
    path.pop();
    path.extend(core.iter().map(|&(i, j)| (i + r0, j + o0)));
    path.extend(corner_path(last, (n - 1, m - 1)).into_iter().skip(1));
    Ok(RepetitionMap {
        path,
        time_map,
        cost: alignment.cost,
        cycles: inputs.cycles.clone(),
    })
}

/// The whole method on two takes of one skeleton, the other take's cycles found on `other_coords` (see
/// [`motion_inputs`]).
///
/// # Errors
/// Those of [`motion_inputs`] and [`align_inputs`].
pub fn repetitions_align(
    params: &RepetitionParams,
    reference: &Motion,
    other: &Motion,
    other_coords: ArrayView2<f64>,
    control: &RunControl,
) -> Result<RepetitionMap> {
    let inputs = motion_inputs(params, reference, other, other_coords)?;
    align_inputs(params, &inputs, control)
}

/// The plain distance between `x` and `y` along `path`: the sum of the Euclidean distances of its cells.
pub fn path_distance(path: &[(usize, usize)], x: ArrayView2<f64>, y: ArrayView2<f64>) -> f64 {
    let norms: Vec<f64> = path
        .iter()
        .map(|&(i, j)| {
            let squares: Vec<f64> = x
                .row(i)
                .iter()
                .zip(y.row(j).iter())
                .map(|(a, b)| (a - b) * (a - b))
                .collect();
            crate::velocity::pairwise_sum(&squares).sqrt()
        })
        .collect();
    crate::velocity::pairwise_sum(&norms)
}

/// The method on two plain series ([`series_inputs`], [`align_inputs`]).
///
/// # Errors
/// Those of [`series_inputs`] and [`align_inputs`].
pub fn align_series(
    params: &RepetitionParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    control: &RunControl,
) -> Result<RepetitionMap> {
    align_inputs(params, &series_inputs(params, x, y)?, control)
}

/// [`align_series`] as an [`Alignment`] ([`crate::Method::Repetitions`]): the path (with its jumps), the
/// programme's cost and the plain distance between `x` and `y` along the path.
///
/// # Errors
/// Those of [`align_series`].
pub fn series_alignment(
    params: &RepetitionParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    control: &RunControl,
) -> Result<Alignment> {
    let map = align_series(params, x, y, control)?;
    let distance = path_distance(&map.path, x, y);
    Ok(Alignment {
        path: map.path,
        cost: map.cost,
        distance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corner_paths_round_half_to_even_and_keep_both_ends() {
        assert_eq!(
            corner_path((0, 0), (2, 1)),
            vec![(0, 0), (1, 0), (2, 1)] // 0.5 rounds to 0
        );
        assert_eq!(corner_path((3, 4), (3, 4)), vec![(3, 4)]);
        let p = corner_path((1, 2), (7, 4));
        assert_eq!((p[0], p[p.len() - 1], p.len()), ((1, 2), (7, 4), 7));
    }

    #[test]
    fn segments_and_jumps_of_a_path_that_repeats() {
        let path = [(0, 0), (1, 1), (2, 2), (3, 0), (4, 1), (5, 2), (5, 3)];
        assert_eq!(path_jumps(&path), vec![(3, 2, 0)]);
        let segs = path_segments(&path);
        assert_eq!(segs.len(), 2);
        assert_eq!((segs[0].len(), segs[1].len()), (3, 4));
        // unsmoothed: each piece's own map, the jump kept
        let tau = segment_time_map(&path, 6, 4, 0.0).unwrap();
        assert_eq!(tau, vec![0.0, 1.0, 2.0, 0.0, 1.0, 2.5]);
    }

    #[test]
    fn cycles_outside_the_span_are_dropped() {
        let found = Cycles {
            boundaries: vec![2, 10, 18, 26],
            period: 8.0,
            strength: 0.9,
            reason: String::new(),
        };
        assert_eq!(in_span(&found, (5, 30)).boundaries, vec![5, 13, 21]);
        assert!(!in_span(&found, (5, 20)).found());
    }
}
