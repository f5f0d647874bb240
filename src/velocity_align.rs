//! The velocity method ([`VelocityParams`], the default of `stylewarp.align`) from two takes to the time map
//! that warps the other take onto the reference's timeline:
//!
//! 1. **Velocity features** per take ([`prepare`]): the Gaussian-derivative velocity (`velocity_sigma`
//!    frames, [`gaussian_weights`]) of the hip-relative joint positions, turned to the take's mean heading
//!    ([`motion_velocity`], [`VelocityFeatures::Positions`]), or of the take's eigenposture coordinates
//!    ([`series_velocity`], [`VelocityFeatures::Eigenpostures`]: the coordinates are given, the basis is
//!    fitted by the caller), scaled to unit mean spread; then each joint (coordinate) of both takes weighted
//!    by the reference's RMS speed of it to the power `joint_weight_power` ([`activity_weighted`]).
//! 2. **Free rests** (`rest_share`): the active span of each take ([`active_span`] of the mean joint speed at
//!    `rest_share` of its 95th percentile). Only the spans are aligned; the idle lead-in and lead-out play at
//!    tempo 1 ([`span_time_map`]). `rest_share = None` aligns the whole takes.
//! 3. **Velocity path**: classic DTW on the weighted features of the spans with the local cost `metric`.
//! 4. **Compensated refinement** (`refine_passes` times; 0 by default): the other take's coordinates get the
//!    style's gain and slow offset removed along the current path (the compensation of Adaptive DTW) and are
//!    re-aligned by exact DTW with `max_run` inside the path grown by `refine_radius` frames
//!    ([`path_window`]); the run limit is dropped for a pass where it admits no path.
//! 5. **Smoothing**: the path's time map ([`crate::path::time_map`]) smoothed by a Gaussian of `map_sigma`
//!    reference frames (point-reflected at the ends) and made monotone ([`smooth_time_map`]).
//!
//! [`velocity_align`] runs the whole pipeline on two [`Motion`]s; [`prepare`] + [`align_prepared`] split it
//! where a reference shared by many takes is prepared once; [`align_series`] runs it on two plain series
//! (their own velocities, rests where a series barely changes, refinement on the series).
//!
//! ```
//! use stylewarp::motion::Motion;
//! use stylewarp::velocity_align::velocity_align;
//! use stylewarp::VelocityParams;
//! let data = concat!(env!("CARGO_MANIFEST_DIR"), "/python/stylewarp/data");
//! let reference = Motion::read_bvh(format!("{data}/dataset-1_bye_normal_001.bvh")).unwrap();
//! let other = Motion::read_bvh(format!("{data}/dataset-1_bye_angry_001.bvh")).unwrap();
//! let map = velocity_align(&VelocityParams::default(), &reference, &other, None).unwrap();
//! assert_eq!(map.time_map.len(), reference.n_frames());
//! assert!(map.time_map.windows(2).all(|w| w[0] <= w[1]));
//! let warped = other.warped(ndarray::ArrayView1::from(&map.time_map), reference.frame_time).unwrap();
//! assert_eq!(warped.n_frames(), reference.n_frames());
//! ```

use ndarray::{s, Array1, Array2, ArrayView2, ArrayView3};

use crate::control::RunControl;
use crate::dtw::{dtw_with_metric, Alignment, Metric, StepRule};
use crate::kinematics::hip_frame;
use crate::method::{DtwRule, VelocityFeatures, VelocityParams};
use crate::motion::Motion;
use crate::multilevel::compensate;
use crate::velocity::{correlate_nearest, pairwise_sum, take_velocity};
use crate::window::Window;
use crate::{Result, StylewarpError};

/// The Gaussian kernels reach this many standard deviations (scipy's `truncate=4.0`).
pub const TRUNCATE: f64 = 4.0;
/// The percentile of a take's speed that [`active_span`]'s share is taken of.
pub const REST_PERCENTILE: f64 = 95.0;
/// Other frames per reference frame in the idle lead-in and lead-out of [`velocity_align`] (real time).
pub const REST_TEMPO: f64 = 1.0;
/// A mean facing direction whose ground projection is shorter than this is taken as vertical (no turn).
const VERTICAL_FACING: f64 = 1e-9;

/// The correlation weights of a Gaussian of `sigma` frames (`order` 0) or of its derivative (`order` 1),
/// reaching [`TRUNCATE`] standard deviations: the kernel of `scipy.ndimage.gaussian_filter1d`, reversed
/// (what [`crate::velocity::correlate_nearest`] takes). The order-0 weights sum to 1; the order-1 weights
/// `w` satisfy `Σ_k w[k] · (k − r) ≈ 1`, so that a ramp of slope 1 has velocity 1.
///
/// # Errors
/// [`StylewarpError::InvalidParameter`] for a `sigma` not in `(0, MAX_SIGMA_FRAMES]` or an order above 1.
///
/// ```
/// let w = stylewarp::velocity_align::gaussian_weights(2.0, 1).unwrap();
/// assert_eq!(w.len(), 17);
/// let slope: f64 = w.iter().enumerate().map(|(k, w)| w * (k as f64 - 8.0)).sum();
/// assert!((slope - 1.0).abs() < 1e-3);
/// ```
pub fn gaussian_weights(sigma: f64, order: u8) -> Result<Vec<f64>> {
    if !(sigma > 0.0 && sigma <= crate::method::MAX_SIGMA_FRAMES) || order > 1 {
        return Err(StylewarpError::InvalidParameter {
            name: "sigma",
            reason: format!(
                "a Gaussian of order {order} needs a width in (0, {}] frames and order 0 or 1",
                crate::method::MAX_SIGMA_FRAMES
            ),
        });
    }
    let radius = (TRUNCATE * sigma + 0.5) as i64;
    let sigma2 = sigma * sigma;
    let phi: Vec<f64> = (-radius..=radius)
        .map(|x| ((-0.5 / sigma2) * (x * x) as f64).exp())
        .collect();
    let total = pairwise_sum(&phi);
    let mut kernel: Vec<f64> = phi.iter().map(|p| p / total).collect();
    if order == 1 {
        for (w, x) in kernel.iter_mut().zip(-radius..=radius) {
            *w *= x as f64 * (-1.0 / sigma2);
        }
    }
    kernel.reverse();
    Ok(kernel)
}

/// The per-frame derivative of an `(n, d)` series: the Gaussian derivative of `sigma` frames (ends extended
/// by their values, as `gaussian_filter1d(order=1, mode="nearest")`), or for `sigma = 0` the central
/// difference (one-sided at the ends, as `numpy.gradient`).
///
/// # Errors
/// [`StylewarpError::EmptyInput`] for fewer than 2 frames; those of [`gaussian_weights`].
pub fn derivative(series: ArrayView2<f64>, sigma: f64) -> Result<Array2<f64>> {
    let (n, d) = series.dim();
    if n < 2 || d == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "a series to differentiate (it needs 2 frames)",
        });
    }
    if sigma > 0.0 {
        return correlate_nearest(series, &gaussian_weights(sigma, 1)?);
    }
    if sigma != 0.0 {
        return Err(StylewarpError::InvalidParameter {
            name: "velocity_sigma",
            reason: format!("must be ≥ 0 frames, got {sigma}"),
        });
    }
    let mut out = Array2::zeros((n, d));
    for i in 0..n {
        let (a, b, scale) = if i == 0 {
            (0, 1, 1.0)
        } else if i == n - 1 {
            (n - 2, n - 1, 1.0)
        } else {
            (i - 1, i + 1, 2.0)
        };
        for k in 0..d {
            out[[i, k]] = (series[[b, k]] - series[[a, k]]) / scale;
        }
    }
    Ok(out)
}

/// `values` divided by `sqrt(mean_t ‖v_t‖²)` (its mean spread); zeros when that is 0 and `zero_still`,
/// else unchanged.
fn unit_spread(mut values: Array2<f64>, zero_still: bool) -> Array2<f64> {
    let spread = mean_spread(&values);
    if spread > 0.0 {
        values.mapv_inplace(|v| v / spread);
    } else if zero_still {
        values.fill(0.0);
    }
    values
}

/// The root of the mean over rows of `Σ v²`: the features' mean spread.
fn mean_spread(values: &Array2<f64>) -> f64 {
    let energy: Vec<f64> = values
        .rows()
        .into_iter()
        .map(|r| row_energy(r.as_slice(), &r))
        .collect();
    (pairwise_sum(&energy) / values.nrows().max(1) as f64).sqrt()
}

/// `Σ v²` of one row (numpy's pairwise order when the row is contiguous).
fn row_energy(contiguous: Option<&[f64]>, row: &ndarray::ArrayView1<f64>) -> f64 {
    match contiguous {
        Some(values) => {
            let squares: Vec<f64> = values.iter().map(|v| v * v).collect();
            pairwise_sum(&squares)
        }
        None => row.dot(row),
    }
}

/// The velocity of an `(n, d)` series ([`derivative`]) scaled to unit mean spread (a series that does not
/// move gives zeros): the features of [`VelocityFeatures::Eigenpostures`] and of [`align_series`].
///
/// # Errors
/// Those of [`derivative`].
pub fn series_velocity(series: ArrayView2<f64>, sigma: f64) -> Result<Array2<f64>> {
    Ok(unit_spread(derivative(series, sigma)?, true))
}

/// A take's velocity features and speed ([`motion_velocity`]).
#[derive(Clone, Debug, PartialEq)]
pub struct TakeVelocity {
    /// `(n, 3J)`: the velocities of the hip-relative joint positions in the take's mean heading frame, unit
    /// mean spread.
    pub features: Array2<f64>,
    /// `(n,)`: the mean speed of the joints relative to the hips per frame (skeleton units per frame).
    pub speed: Array1<f64>,
}

/// The velocity features and joint speed of a take (`velocity_sigma` frames; 0 for central differences):
/// forward kinematics, every joint's world position minus the hips', the positions turned about the
/// vertical so that the take's mean facing direction (the hips' +Z on the ground) points along +Z, their
/// velocity scaled to unit mean spread; and the mean over joints of each joint's (unturned) speed.
///
/// # Errors
/// [`StylewarpError::EmptyInput`] for a take of fewer than 2 frames; those of
/// [`crate::kinematics::hip_frame`] and [`gaussian_weights`].
pub fn motion_velocity(motion: &Motion, sigma: f64) -> Result<TakeVelocity> {
    if motion.n_frames() < 2 {
        return Err(StylewarpError::EmptyInput {
            what: "a take to differentiate (it needs 2 frames)",
        });
    }
    let skeleton = &motion.skeleton;
    let (rel, forward) = hip_frame(
        &skeleton.parents,
        &skeleton.order()?,
        motion.quaternions.view(),
        motion.positions.view(),
        skeleton.hips(),
    )?;
    let turn = if forward[0].hypot(forward[2]) > VERTICAL_FACING {
        let yaw = forward[0].atan2(forward[2]);
        Some(((-yaw).cos(), (-yaw).sin()))
    } else {
        None
    };
    if sigma > 0.0 {
        let (features, speed) = take_velocity(rel.view(), turn, &gaussian_weights(sigma, 1)?)?;
        return Ok(TakeVelocity { features, speed });
    }
    relative_velocity(rel.view(), turn, sigma)
}

/// [`motion_velocity`] from the hip-relative positions `(n, J, 3)` with central differences.
fn relative_velocity(
    rel: ArrayView3<f64>,
    turn: Option<(f64, f64)>,
    sigma: f64,
) -> Result<TakeVelocity> {
    let (n, n_joints, _) = rel.dim();
    let flat = rel
        .as_standard_layout()
        .into_owned()
        .into_shape_with_order((n, 3 * n_joints))
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    let velocity = derivative(flat.view(), sigma)?;
    let speed = Array1::from_iter(velocity.rows().into_iter().map(|row| {
        let norms: Vec<f64> = (0..n_joints)
            .map(|j| pairwise_sum(&[0, 1, 2].map(|k| row[3 * j + k] * row[3 * j + k])).sqrt())
            .collect();
        pairwise_sum(&norms) / n_joints as f64
    }));
    let mut turned = flat;
    if let Some((c, s)) = turn {
        for mut row in turned.rows_mut() {
            for j in 0..n_joints {
                let (x, z) = (row[3 * j], row[3 * j + 2]);
                row[3 * j] = c * x + s * z;
                row[3 * j + 2] = -s * x + c * z;
            }
        }
    }
    Ok(TakeVelocity {
        features: series_velocity(turned.view(), sigma)?,
        speed,
    })
}

/// `(first, last)` frame where a take moves: the first and last frame whose speed reaches `share` of its
/// [`REST_PERCENTILE`]-th percentile (linear interpolation between the sorted values, as
/// `numpy.percentile`). A take that never reaches it is active throughout.
///
/// # Errors
/// [`StylewarpError::EmptyInput`] without frames; [`StylewarpError::NonFinite`] for a NaN or infinite
/// speed; [`StylewarpError::InvalidParameter`] for a share not in `[0, 1)`.
///
/// ```
/// let speed = [0.0, 0.0, 1.0, 5.0, 2.0, 0.1, 0.0];
/// assert_eq!(stylewarp::velocity_align::active_span(&speed, 0.1).unwrap(), (2, 4));
/// ```
pub fn active_span(speed: &[f64], share: f64) -> Result<(usize, usize)> {
    if speed.is_empty() {
        return Err(StylewarpError::EmptyInput { what: "speed" });
    }
    if let Some(row) = speed.iter().position(|v| !v.is_finite()) {
        return Err(StylewarpError::NonFinite {
            what: "speed",
            row,
            col: 0,
        });
    }
    if !(0.0..1.0).contains(&share) {
        return Err(StylewarpError::InvalidParameter {
            name: "rest_share",
            reason: format!("must be a fraction in [0, 1), got {share}"),
        });
    }
    let mut sorted = speed.to_vec();
    sorted.sort_by(f64::total_cmp);
    let threshold = share * percentile(&sorted, REST_PERCENTILE / 100.0);
    let first = speed.iter().position(|&v| v >= threshold);
    let last = speed.iter().rposition(|&v| v >= threshold);
    Ok(match (first, last) {
        (Some(a), Some(b)) => (a, b),
        _ => (0, speed.len() - 1),
    })
}

/// The `q`-quantile of sorted values, `numpy.percentile`'s linear method (its two-sided lerp).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let index = (sorted.len() - 1) as f64 * q;
    let below = index.floor();
    let gamma = index - below;
    let lo = below as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let (a, b) = (sorted[lo], sorted[hi]);
    let diff = b - a;
    if gamma >= 0.5 {
        b - diff * (1.0 - gamma)
    } else {
        a + diff * gamma
    }
}

/// Two takes' velocity features `(n, d)` and `(m, d)` with every group of `group` columns (a joint's x, y, z
/// for [`VelocityFeatures::Positions`]; 1 for coordinates) weighted by the *reference's* root-mean-square
/// speed of that group to the power `power` (the weights scaled to unit RMS), then each take scaled back to
/// unit mean spread, or with `common_scale` both divided by the weighted reference's spread (one factor, so a
/// stretch of `other` equal to the reference stays equal to it, as a subsequence search needs). The same
/// weights multiply both takes; `power = 0` (or a reference that does not move) leaves the features
/// unweighted (and unchanged without `common_scale`).
///
/// # Errors
/// [`StylewarpError::InvalidParameter`] for a negative or NaN `power`; [`StylewarpError::ShapeMismatch`]
/// for column counts that differ or are not a multiple of `group`.
pub fn activity_weighted(
    reference: ArrayView2<f64>,
    other: ArrayView2<f64>,
    power: f64,
    group: usize,
    common_scale: bool,
) -> Result<(Array2<f64>, Array2<f64>)> {
    if power.is_nan() || power < 0.0 {
        return Err(StylewarpError::InvalidParameter {
            name: "joint_weight_power",
            reason: format!("must be ≥ 0, got {power}"),
        });
    }
    let d = reference.ncols();
    if group == 0 || !d.is_multiple_of(group) || other.ncols() != d {
        return Err(StylewarpError::ShapeMismatch(format!(
            "features of {d} and {} columns cannot be grouped by {group}",
            other.ncols()
        )));
    }
    if power == 0.0 && !common_scale {
        return Ok((reference.to_owned(), other.to_owned()));
    }
    let (n, groups) = (reference.nrows(), d / group);
    let mut mean_square = vec![0.0; groups];
    for row in reference.rows() {
        for (g, acc) in mean_square.iter_mut().enumerate() {
            let squares: Vec<f64> = (0..group)
                .map(|k| row[g * group + k] * row[g * group + k])
                .collect();
            *acc += pairwise_sum(&squares);
        }
    }
    let mut weights: Vec<f64> = mean_square
        .iter()
        .flat_map(|&s| std::iter::repeat_n(power_of((s / n as f64).sqrt(), power), group))
        .collect();
    if !weights.iter().any(|&w| w > 0.0) {
        return Ok((reference.to_owned(), other.to_owned()));
    }
    let squares: Vec<f64> = weights.iter().map(|w| w * w).collect();
    let rms = (pairwise_sum(&squares) / d as f64).sqrt();
    weights.iter_mut().for_each(|w| *w /= rms);
    let weighted = |x: ArrayView2<f64>| {
        let mut out = x.to_owned();
        for mut row in out.rows_mut() {
            row.iter_mut().zip(&weights).for_each(|(v, w)| *v *= w);
        }
        out
    };
    let (x, y) = (weighted(reference), weighted(other));
    if common_scale {
        let spread = mean_spread(&x);
        let scale = if spread > 0.0 { spread } else { 1.0 };
        return Ok((x.mapv(|v| v / scale), y.mapv(|v| v / scale)));
    }
    Ok((unit_spread(x, false), unit_spread(y, false)))
}

/// `value` to the power `power`, with numpy's fast paths of `array ** scalar` (0.5 is a square root, 1 the
/// value, 2 its square).
fn power_of(value: f64, power: f64) -> f64 {
    if power == 0.5 {
        value.sqrt()
    } else if power == 1.0 {
        value
    } else if power == 2.0 {
        value * value
    } else {
        value.powf(power)
    }
}

/// `values` extended by `pad` values on each side by point reflection about the end values
/// (`numpy.pad(mode="reflect", reflect_type="odd")`, repeated as numpy repeats it when `pad` exceeds the
/// length).
fn pad_odd_reflect(values: &[f64], pad: usize) -> Vec<f64> {
    let n = values.len();
    let mut out = vec![0.0; n + 2 * pad];
    out[pad..pad + n].copy_from_slice(values);
    let (mut left, mut right) = (pad, pad);
    let total = out.len();
    while left > 0 || right > 0 {
        let current = total - left - right;
        let old_length = (current - 1) / (n - 1) * (n - 1);
        if left > 0 {
            let chunk = old_length.min(left);
            let edge = out[left];
            for k in 0..chunk {
                // padded[left - 1 - k] = 2·edge − padded[left + 1 + k]
                out[left - 1 - k] = 2.0 * edge - out[left + 1 + k];
            }
            left -= chunk;
        }
        if right > 0 {
            let chunk = old_length.min(right);
            let edge_at = total - right - 1;
            let edge = out[edge_at];
            for k in 0..chunk {
                out[edge_at + 1 + k] = 2.0 * edge - out[edge_at - 1 - k];
            }
            right -= chunk;
        }
    }
    out
}

/// A time map smoothed by a Gaussian of `sigma` reference frames, made monotone (running maximum) and
/// clipped to `[0, m − 1]` (`None`: no upper clip). The map is extended past each end by point reflection
/// (`τ(−k) = 2τ(0) − τ(k)`) before filtering, so the end values are kept and a straight map (constant
/// tempo) comes back unchanged. `sigma = 0` only makes it monotone and clips it.
///
/// # Errors
/// [`StylewarpError::EmptyInput`] for an empty map; [`StylewarpError::NonFinite`] for a NaN or infinite
/// value; [`StylewarpError::InvalidParameter`] for a `sigma` that is negative or too wide.
///
/// ```
/// use stylewarp::velocity_align::smooth_time_map;
/// let straight: Vec<f64> = (0..50).map(|i| 0.5 * i as f64).collect();
/// let out = smooth_time_map(&straight, 6.0, None).unwrap();
/// assert!(out.iter().zip(&straight).all(|(a, b)| (a - b).abs() < 1e-9));
/// ```
pub fn smooth_time_map(time_map: &[f64], sigma: f64, m: Option<usize>) -> Result<Vec<f64>> {
    if time_map.is_empty() {
        return Err(StylewarpError::EmptyInput { what: "time_map" });
    }
    if let Some(row) = time_map.iter().position(|v| !v.is_finite()) {
        return Err(StylewarpError::NonFinite {
            what: "time_map",
            row,
            col: 0,
        });
    }
    if !(0.0..=crate::method::MAX_SIGMA_FRAMES).contains(&sigma) {
        return Err(StylewarpError::InvalidParameter {
            name: "map_sigma",
            reason: format!(
                "must be a number of frames in [0, {}], got {sigma}",
                crate::method::MAX_SIGMA_FRAMES
            ),
        });
    }
    let n = time_map.len();
    let mut out = time_map.to_vec();
    if sigma > 0.0 && n > 1 {
        let pad = (TRUNCATE * sigma).ceil() as usize + 1;
        let extended = pad_odd_reflect(time_map, pad);
        let column = ArrayView2::from_shape((extended.len(), 1), &extended)
            .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
        let smoothed = correlate_nearest(column, &gaussian_weights(sigma, 0)?)?;
        out.copy_from_slice(&smoothed.as_slice().expect("standard layout")[pad..pad + n]);
    }
    let top = m.map_or(f64::INFINITY, |m| m as f64 - 1.0);
    let mut running = f64::NEG_INFINITY;
    for v in &mut out {
        running = running.max(*v);
        *v = running.clamp(0.0, top.max(0.0));
    }
    Ok(out)
}

/// The full `(n,)` time map from the map of the active spans: `active_map` holds fractional frames *of the
/// whole other take* for the reference frames `a..=b` (`reference_span`); it is smoothed on its own
/// ([`smooth_time_map`], `sigma`), and the idle lead-in and lead-out play at `rest_tempo` other frames per
/// reference frame (the other's rest skipped where it is longer, its first / last frame held where it is
/// shorter), or with `None` the other's rests are stretched linearly onto the reference's. Monotone, in
/// `[0, m − 1]`.
///
/// # Errors
/// Those of [`smooth_time_map`]; [`StylewarpError::ShapeMismatch`] when the map and the span differ in
/// length or the span is not inside `n` frames; [`StylewarpError::InvalidParameter`] for a negative or NaN
/// `rest_tempo`.
pub fn span_time_map(
    active_map: &[f64],
    reference_span: (usize, usize),
    n: usize,
    m: usize,
    sigma: f64,
    rest_tempo: Option<f64>,
) -> Result<Vec<f64>> {
    let (a, b) = reference_span;
    if a > b || b >= n || active_map.len() != b - a + 1 || m == 0 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "an active map of {} frames does not fit the reference span {a}..={b} of {n} frames (other take: {m})",
            active_map.len()
        )));
    }
    if let Some(tempo) = rest_tempo {
        if tempo.is_nan() || tempo < 0.0 {
            return Err(StylewarpError::InvalidParameter {
                name: "rest_tempo",
                reason: format!(
                    "must be ≥ 0 other frames per reference frame, or None; got {tempo}"
                ),
            });
        }
    }
    let core = smooth_time_map(active_map, sigma, Some(m))?;
    let (first, last) = (core[0], core[core.len() - 1]);
    let top = m as f64 - 1.0;
    let mut tau = vec![0.0; n];
    tau[a..=b].copy_from_slice(&core);
    match rest_tempo {
        None => {
            for (i, t) in tau[..=a].iter_mut().enumerate() {
                *t = linspace(0.0, first, a + 1, i);
            }
            for (k, t) in tau[b..].iter_mut().enumerate() {
                *t = linspace(last, top, n - b, k);
            }
        }
        Some(tempo) => {
            for (i, t) in tau[..a].iter_mut().enumerate() {
                *t = first - tempo * (a - i) as f64;
            }
            for (k, t) in tau[b + 1..].iter_mut().enumerate() {
                *t = last + tempo * (k + 1) as f64;
            }
        }
    }
    let mut running = f64::NEG_INFINITY;
    for t in &mut tau {
        running = running.max(*t);
        *t = running.clamp(0.0, top);
    }
    Ok(tau)
}

/// Value `k` of `numpy.linspace(start, stop, count)`.
fn linspace(start: f64, stop: f64, count: usize, k: usize) -> f64 {
    if count <= 1 {
        return start;
    }
    if k == count - 1 {
        return stop;
    }
    let step = (stop - start) / (count - 1) as f64;
    start + k as f64 * step
}

/// The warping path that a monotone time map follows: reference frame `i` on the other take's frame
/// `round(τ(i))` (half to even), consecutive cells joined by horizontal steps where the map advances more
/// than one frame, a vertical step where it stays on a frame, and from `(0, 0)` and to `(n − 1, m − 1)` by
/// horizontal steps. The path of a smoothed map has the holds and skips the warped take shows.
///
/// # Errors
/// [`StylewarpError::InvalidParameter`] for an empty, non-finite or decreasing map, `m = 0`, or a map
/// outside `[0, m − 1]`.
///
/// ```
/// let path = stylewarp::velocity_align::path_of_time_map(&[0.0, 0.4, 2.0], 4).unwrap();
/// assert_eq!(path, vec![(0, 0), (1, 0), (1, 1), (2, 2), (2, 3)]);
/// ```
pub fn path_of_time_map(time_map: &[f64], m: usize) -> Result<Vec<(usize, usize)>> {
    let bad = |reason: String| StylewarpError::InvalidParameter {
        name: "time_map",
        reason,
    };
    if time_map.is_empty()
        || time_map.iter().any(|v| !v.is_finite())
        || time_map.windows(2).any(|w| w[1] < w[0])
    {
        return Err(bad(
            "must be a non-empty, non-decreasing series of finite frames".into(),
        ));
    }
    if m == 0 || time_map[0] < 0.0 || time_map[time_map.len() - 1] > m as f64 - 1.0 + 1e-9 {
        return Err(bad(format!(
            "must lie in [0, m − 1] for m = {m} frames of the other take"
        )));
    }
    // the running maximum of the rounded map, then the first cell moved to column 0
    let mut cols = Vec::with_capacity(time_map.len());
    let mut running = 0usize;
    for &t in time_map {
        running = running.max((t.round_ties_even() as usize).min(m - 1));
        cols.push(running);
    }
    cols[0] = 0;
    let mut path = Vec::with_capacity(time_map.len() + m);
    for (i, &col) in cols.iter().enumerate() {
        let stop = match cols.get(i + 1) {
            Some(&next) => col.max(next.saturating_sub(1)),
            None => m - 1,
        };
        path.extend((col..=stop).map(|j| (i, j)));
    }
    Ok(path)
}

/// The window of the columns a path visits in each of the `n` rows, grown by `radius` on each side and
/// clipped to `[0, m − 1]` (monotone, connected, covering both corners for a warping path).
///
/// # Errors
/// Those of [`crate::window::Window::from_ranges`] (a path that misses a row gives an invalid window).
pub fn path_window(path: &[(usize, usize)], n: usize, m: usize, radius: usize) -> Result<Window> {
    let mut lo = vec![usize::MAX; n];
    let mut hi = vec![0usize; n];
    for &(i, j) in path {
        if i >= n || j >= m {
            return Err(StylewarpError::InvalidWindow(format!(
                "path cell ({i}, {j}) lies outside the {n} × {m} matrix"
            )));
        }
        lo[i] = lo[i].min(j);
        hi[i] = hi[i].max(j);
    }
    if lo.contains(&usize::MAX) {
        return Err(StylewarpError::InvalidWindow(
            "the path misses a row of the reference".into(),
        ));
    }
    let lo = lo.into_iter().map(|l| l.saturating_sub(radius)).collect();
    let hi = hi.into_iter().map(|h| (h + radius).min(m - 1)).collect();
    Window::from_ranges(lo, hi, m)
}

/// What the pipeline needs of one take ([`prepare`]): its velocity features and active span.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedTake {
    /// `(n, d)` velocity features, unit mean spread (not yet weighted: the weights are the reference's).
    pub features: Array2<f64>,
    /// `(first, last)` frame aligned (the whole take when `rest_share` is `None`).
    pub span: (usize, usize),
    /// Columns per joint of the features (3 for joint positions, 1 for coordinates): the groups that
    /// [`activity_weighted`] weights.
    pub group: usize,
}

/// Step 1 and 2 of the pipeline for one take: its velocity features (`params.features`: joint positions,
/// or the velocities of `coords`, the take's eigenposture coordinates `(n, r)`) and its active span.
///
/// # Errors
/// [`StylewarpError::InvalidParameter`] (`features`) for eigenposture features without `coords` or for
/// joint-position features of a skeleton without bone lengths (every OFFSET zero, as in AMASS files: its
/// joint positions do not move; use [`VelocityFeatures::Eigenpostures`]); [`StylewarpError::ShapeMismatch`]
/// for coordinates of another length than the take; those of [`VelocityParams::validate`] and
/// [`motion_velocity`].
pub fn prepare(
    params: &VelocityParams,
    motion: &Motion,
    coords: Option<ArrayView2<f64>>,
) -> Result<PreparedTake> {
    params.validate()?;
    let sigma = params.velocity_sigma;
    let needs_speed = params.rest_share.is_some();
    let (features, speed, group) = match params.features {
        VelocityFeatures::Positions => {
            if motion.skeleton.has_no_bone_lengths() {
                return Err(StylewarpError::InvalidParameter {
                    name: "features",
                    reason: "the skeleton has no bone lengths (every offset is zero, as in AMASS files), so its \
                             joint positions do not move: align the eigenposture coordinates' velocities \
                             (features=\"eigenpostures\") instead"
                        .into(),
                });
            }
            let v = motion_velocity(motion, sigma)?;
            (v.features, Some(v.speed), 3)
        }
        VelocityFeatures::Eigenpostures => {
            let coords = coords.ok_or_else(|| StylewarpError::InvalidParameter {
                name: "features",
                reason: "\"eigenpostures\" needs the take's eigenposture coordinates (the basis is fitted by \
                         the caller, e.g. stylewarp.EigenpostureBasis in Python)"
                    .into(),
            })?;
            if coords.nrows() != motion.n_frames() {
                return Err(StylewarpError::ShapeMismatch(format!(
                    "{} coordinate frames for a take of {} frames",
                    coords.nrows(),
                    motion.n_frames()
                )));
            }
            let speed = if needs_speed {
                Some(motion_velocity(motion, sigma)?.speed)
            } else {
                None
            };
            (series_velocity(coords, sigma)?, speed, 1)
        }
    };
    let span = match (params.rest_share, speed) {
        (Some(share), Some(speed)) => active_span(speed.as_slice().expect("contiguous"), share)?,
        _ => (0, features.nrows() - 1),
    };
    Ok(PreparedTake {
        features,
        span,
        group,
    })
}

/// [`prepare`] for a plain series `(n, d)` (one frame per row): its own velocities (group 1) and, with
/// `rest_share`, the span where the norm of its (unscaled) velocity reaches that share of its 95th
/// percentile.
///
/// # Errors
/// Those of [`VelocityParams::validate`] and [`derivative`].
pub fn prepare_series(params: &VelocityParams, series: ArrayView2<f64>) -> Result<PreparedTake> {
    params.validate()?;
    let velocity = derivative(series, params.velocity_sigma)?;
    let span = match params.rest_share {
        Some(share) => {
            let speed: Vec<f64> = velocity
                .rows()
                .into_iter()
                .map(|r| row_energy(r.as_slice(), &r).sqrt())
                .collect();
            active_span(&speed, share)?
        }
        None => (0, series.nrows() - 1),
    };
    Ok(PreparedTake {
        features: unit_spread(velocity, true),
        span,
        group: 1,
    })
}

/// The result of the pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityMap {
    /// `(n,)` fractional frame of the other take per reference frame (monotone, in `[0, m − 1]`): what the
    /// warped take uses ([`Motion::warped`]).
    pub time_map: Vec<f64>,
    /// The same before smoothing (rests at the rest tempo).
    pub raw_time_map: Vec<f64>,
    /// The velocity DTW's path (after the refinements) on the whole takes' frame indices, from the spans'
    /// first frames to their last frames.
    pub path: Vec<(usize, usize)>,
    /// `(first, last)` reference frames aligned.
    pub reference_span: (usize, usize),
    /// `(first, last)` frames of the other take aligned.
    pub other_span: (usize, usize),
    /// The DTW cost of the velocity path (step 3) on the weighted features.
    pub cost: f64,
}

impl VelocityMap {
    /// The warping path the smoothed time map follows ([`path_of_time_map`]) for an other take of `m`
    /// frames: the holds and skips the warped take shows.
    ///
    /// # Errors
    /// Those of [`path_of_time_map`].
    pub fn smoothed_path(&self, m: usize) -> Result<Vec<(usize, usize)>> {
        path_of_time_map(&self.time_map, m)
    }
}

/// One compensated refinement: the path of `x` against `y` with the style compensated along `path`, by
/// exact DTW inside `path` grown by `params.refine_radius`, at most `params.max_run` holds or skips (the
/// limit dropped when it admits no path in the window).
fn refine(
    params: &VelocityParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    path: &[(usize, usize)],
    control: &RunControl,
) -> Result<Vec<(usize, usize)>> {
    let (n, m) = (x.nrows(), y.nrows());
    let compensated = compensate(x, y, path, params.compensation_sigma)?;
    let window = path_window(path, n, m, params.refine_radius)?;
    if let Some(limit) = params.max_run {
        let rule = DtwRule::MaxRun(limit).for_size(n, m);
        match dtw_with_metric(
            x,
            compensated.view(),
            &window,
            &rule,
            Metric::Euclidean,
            control,
        ) {
            Ok(alignment) => return Ok(alignment.path),
            Err(StylewarpError::Infeasible(_)) => {}
            Err(other) => return Err(other),
        }
    }
    let alignment = dtw_with_metric(
        x,
        compensated.view(),
        &window,
        &StepRule::Symmetric,
        Metric::Euclidean,
        control,
    )?;
    Ok(alignment.path)
}

/// Steps 1 (the weights) and 3–5 of the pipeline on two prepared takes of `n` and `m` frames; `coords`
/// are the two takes' series that the refinements compensate (eigenposture coordinates; needed only with
/// `refine_passes > 0`); `rest_tempo` as in [`span_time_map`] ([`REST_TEMPO`] in [`velocity_align`]).
///
/// # Errors
/// [`StylewarpError::InvalidParameter`] for refinements without `coords`; [`StylewarpError::ShapeMismatch`]
/// for takes whose features do not match or coordinates of other lengths; those of the DTW (memory budget,
/// cancel flag of `control`), of [`VelocityParams::validate`] and of [`span_time_map`].
pub fn align_prepared(
    params: &VelocityParams,
    reference: &PreparedTake,
    other: &PreparedTake,
    coords: Option<(ArrayView2<f64>, ArrayView2<f64>)>,
    rest_tempo: Option<f64>,
    control: &RunControl,
) -> Result<VelocityMap> {
    params.validate()?;
    let (n, m) = (reference.features.nrows(), other.features.nrows());
    if reference.group != other.group {
        return Err(StylewarpError::ShapeMismatch(
            "the two takes' features are of different kinds (joint positions and coordinates)"
                .into(),
        ));
    }
    let (ra, oa) = (reference.span, other.span);
    if ra.0 > ra.1 || ra.1 >= n || oa.0 > oa.1 || oa.1 >= m {
        return Err(StylewarpError::ShapeMismatch(format!(
            "spans {ra:?} and {oa:?} do not lie inside takes of {n} and {m} frames"
        )));
    }
    let (fx, fy) = activity_weighted(
        reference.features.view(),
        other.features.view(),
        params.joint_weight_power,
        reference.group,
        false,
    )?;
    let (xs, ys) = (fx.slice(s![ra.0..=ra.1, ..]), fy.slice(s![oa.0..=oa.1, ..]));
    let (na, ma) = (xs.nrows(), ys.nrows());
    let window = Window::full_with(na, ma, control)?;
    let Alignment { mut path, cost, .. } = dtw_with_metric(
        xs,
        ys,
        &window,
        &StepRule::Symmetric,
        params.metric,
        control,
    )?;
    if params.refine_passes > 0 {
        let (x, y) = coords.ok_or_else(|| StylewarpError::InvalidParameter {
            name: "refine_passes",
            reason: "the compensated refinements need the two takes' eigenposture coordinates (fitted by the \
                     caller, e.g. stylewarp.EigenpostureBasis in Python); pass them or set refine_passes to 0"
                .into(),
        })?;
        if x.nrows() != n || y.nrows() != m {
            return Err(StylewarpError::ShapeMismatch(format!(
                "coordinates of {} and {} frames for takes of {n} and {m} frames",
                x.nrows(),
                y.nrows()
            )));
        }
        let (xc, yc) = (x.slice(s![ra.0..=ra.1, ..]), y.slice(s![oa.0..=oa.1, ..]));
        for _ in 0..params.refine_passes {
            path = refine(params, xc, yc, &path, control)?;
        }
    }
    let raw_core: Vec<f64> = crate::path::time_map(&path, na, ma)?
        .into_iter()
        .map(|t| t + oa.0 as f64)
        .collect();
    let time_map = span_time_map(&raw_core, ra, n, m, params.map_sigma, rest_tempo)?;
    let raw_time_map = span_time_map(&raw_core, ra, n, m, 0.0, rest_tempo)?;
    Ok(VelocityMap {
        time_map,
        raw_time_map,
        path: path
            .into_iter()
            .map(|(i, j)| (i + ra.0, j + oa.0))
            .collect(),
        reference_span: ra,
        other_span: oa,
        cost,
    })
}

/// The whole pipeline on two takes of one skeleton: the time map that warps `other` onto `reference`'s
/// timeline. `coords`: the two takes' eigenposture coordinates, needed for
/// [`VelocityFeatures::Eigenpostures`] and `refine_passes > 0` (the default needs neither).
///
/// # Errors
/// [`StylewarpError::ShapeMismatch`] for takes of different skeletons; those of [`prepare`] and
/// [`align_prepared`].
pub fn velocity_align(
    params: &VelocityParams,
    reference: &Motion,
    other: &Motion,
    coords: Option<(ArrayView2<f64>, ArrayView2<f64>)>,
) -> Result<VelocityMap> {
    velocity_align_with(params, reference, other, coords, &RunControl::default())
}

/// [`velocity_align`] under a memory budget and a cancel flag (see [`crate::control`]).
///
/// # Errors
/// Those of [`velocity_align`].
pub fn velocity_align_with(
    params: &VelocityParams,
    reference: &Motion,
    other: &Motion,
    coords: Option<(ArrayView2<f64>, ArrayView2<f64>)>,
    control: &RunControl,
) -> Result<VelocityMap> {
    if reference.skeleton.parents != other.skeleton.parents {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the takes have different skeletons ({} and {} joints, or other parents)",
            reference.n_joints(),
            other.n_joints()
        )));
    }
    let prepared_reference = prepare(params, reference, coords.map(|c| c.0))?;
    let prepared_other = prepare(params, other, coords.map(|c| c.1))?;
    align_prepared(
        params,
        &prepared_reference,
        &prepared_other,
        coords,
        Some(REST_TEMPO),
        control,
    )
}

/// The pipeline on two plain series `x` `(n, d)` and `y` `(m, d)`: their own velocities
/// ([`prepare_series`]), refinements on the series themselves.
///
/// # Errors
/// Those of [`prepare_series`] and [`align_prepared`].
pub fn align_series(
    params: &VelocityParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    control: &RunControl,
) -> Result<VelocityMap> {
    crate::multilevel::validate_pair(x, y)?;
    let (px, py) = (prepare_series(params, x)?, prepare_series(params, y)?);
    align_prepared(params, &px, &py, Some((x, y)), Some(REST_TEMPO), control)
}

/// [`align_series`] as an [`Alignment`] ([`crate::Method::Velocity`]): the path the smoothed time map
/// follows, the velocity DTW's cost, and the plain distance between `x` and `y` along that path.
///
/// # Errors
/// Those of [`align_series`].
pub fn series_alignment(
    params: &VelocityParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    control: &RunControl,
) -> Result<Alignment> {
    series_alignment_of(&align_series(params, x, y, control)?, x, y)
}

/// The [`Alignment`] of a velocity map of `x` against `y`: the path the smoothed time map follows, the
/// velocity DTW's cost, and the plain distance between `x` and `y` along that path.
///
/// # Errors
/// Those of [`path_of_time_map`].
pub fn series_alignment_of(
    map: &VelocityMap,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
) -> Result<Alignment> {
    let path = map.smoothed_path(y.nrows())?;
    let distance = path
        .iter()
        .map(|&(i, j)| {
            let d = &x.row(i) - &y.row(j);
            d.dot(&d).sqrt()
        })
        .sum();
    Ok(Alignment {
        path,
        cost: map.cost,
        distance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    /// The Gaussian (derivative) filter as a brute-force sum over the kernel's support, with the ends
    /// extended by their values.
    fn brute_filter(values: &[f64], sigma: f64, order: u8) -> Vec<f64> {
        let radius = (4.0 * sigma + 0.5) as i64;
        let g = |x: f64| (-0.5 * x * x / (sigma * sigma)).exp();
        let total: f64 = (-radius..=radius).map(|x| g(x as f64)).sum();
        let n = values.len() as i64;
        (0..n)
            .map(|i| {
                (-radius..=radius)
                    .map(|x| {
                        let at = (i - x).clamp(0, n - 1) as usize;
                        let w = g(x as f64) / total;
                        let w = if order == 1 {
                            -(x as f64) / (sigma * sigma) * w
                        } else {
                            w
                        };
                        w * values[at]
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn the_filters_match_a_brute_force_gaussian() {
        let values: Vec<f64> = (0..40)
            .map(|i| ((i as f64) * 0.37).sin() * 3.0 + i as f64 * 0.1)
            .collect();
        let column = Array2::from_shape_vec((40, 1), values.clone()).unwrap();
        for sigma in [0.7, 2.0, 6.5] {
            for order in [0u8, 1] {
                let out =
                    correlate_nearest(column.view(), &gaussian_weights(sigma, order).unwrap())
                        .unwrap();
                for (a, b) in out.iter().zip(brute_filter(&values, sigma, order)) {
                    assert!((a - b).abs() < 1e-12, "σ {sigma} order {order}: {a} {b}");
                }
            }
        }
        assert!(gaussian_weights(0.0, 1).is_err() && gaussian_weights(1.0, 2).is_err());
    }

    #[test]
    fn central_differences_at_sigma_zero() {
        let x = ndarray::array![[0.0], [1.0], [4.0], [9.0]];
        assert_eq!(
            derivative(x.view(), 0.0).unwrap().column(0).to_vec(),
            vec![1.0, 2.0, 4.0, 5.0]
        );
        assert!(derivative(ndarray::array![[1.0]].view(), 1.0).is_err());
    }

    #[test]
    fn the_span_is_where_the_speed_reaches_its_share_of_the_percentile() {
        // brute force: the percentile by its definition on sorted values
        let speed: Vec<f64> = (0..60)
            .map(|i| {
                if (12..=41).contains(&i) {
                    1.0 + (i % 5) as f64
                } else {
                    0.01
                }
            })
            .collect();
        assert_eq!(active_span(&speed, 0.1).unwrap(), (12, 41));
        assert_eq!(active_span(&[0.0; 5], 0.1).unwrap(), (0, 4));
        let sorted = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert!((percentile(&sorted, 0.95) - (4.0 + 0.8 * 6.0)).abs() < 1e-12);
        assert!(active_span(&[], 0.1).is_err() && active_span(&[f64::NAN], 0.1).is_err());
    }

    #[test]
    fn odd_reflection_extends_a_line_and_repeats_on_short_maps() {
        assert_eq!(
            pad_odd_reflect(&[1.0, 2.0, 4.0], 2),
            vec![-2.0, 0.0, 1.0, 2.0, 4.0, 6.0, 7.0]
        );
        // longer than the map: numpy reflects the reflection again, a line stays a line
        let out = pad_odd_reflect(&[0.0, 1.0], 5);
        assert_eq!(out, (-5..=6).map(f64::from).collect::<Vec<_>>());
    }

    #[test]
    fn a_staircase_is_smoothed_monotone_and_clipped() {
        let stairs: Vec<f64> = (0..40).map(|i| (i / 4 * 4) as f64 / 2.0).collect();
        let out = smooth_time_map(&stairs, 4.0, Some(20)).unwrap();
        assert!(out.windows(2).all(|w| w[0] <= w[1]));
        assert!(out.iter().all(|&v| (0.0..=19.0).contains(&v)));
        assert!((out[20] - stairs[20]).abs() < 1.5);
        assert!(smooth_time_map(&[f64::NAN], 1.0, None).is_err());
    }

    #[test]
    fn rests_play_in_real_time_or_stretch() {
        let core: Vec<f64> = (0..20).map(|k| 15.0 + k as f64).collect();
        let tau = span_time_map(&core, (10, 29), 40, 60, 0.0, Some(1.0)).unwrap();
        assert_eq!(tau[0], 5.0);
        assert_eq!(tau[10], 15.0);
        assert_eq!(tau[39], 44.0);
        let stretched = span_time_map(&core, (10, 29), 40, 60, 0.0, None).unwrap();
        assert_eq!(
            (stretched[0], stretched[5], stretched[39]),
            (0.0, 7.5, 59.0)
        );
        assert!(span_time_map(&core, (10, 28), 40, 60, 0.0, None).is_err());
    }

    #[test]
    fn the_path_of_a_map_holds_and_skips_as_the_map_does() {
        let path = path_of_time_map(&[0.0, 0.2, 0.4, 3.0, 3.0], 5).unwrap();
        assert_eq!(
            path,
            vec![
                (0, 0),
                (1, 0),
                (2, 0),
                (2, 1),
                (2, 2),
                (3, 3),
                (4, 3),
                (4, 4)
            ]
        );
        assert!(path_of_time_map(&[1.0, 0.0], 3).is_err());
        assert!(path_of_time_map(&[0.0, 5.0], 3).is_err());
    }

    #[test]
    fn the_window_grows_the_path_by_the_radius() {
        let path = [(0, 0), (1, 1), (1, 2), (2, 3), (3, 4), (3, 5)];
        let window = path_window(&path, 4, 6, 1).unwrap();
        assert_eq!(window.lo(), &[0, 0, 2, 3]);
        assert_eq!(window.hi(), &[1, 3, 4, 5]);
        assert!(path_window(&[(0, 0), (2, 1)], 3, 2, 1).is_err()); // row 1 missed
    }

    #[test]
    fn a_known_warp_of_a_series_is_recovered() {
        // y(t) = x(t / 1.5): the other series is x slowed down 1.5×, so τ(i) ≈ 1.5 i
        let f = |t: f64| [(t * 0.11).sin(), (t * 0.07).cos() * 2.0];
        let x = Array2::from_shape_fn((120, 2), |(i, k)| f(i as f64)[k]);
        let y = Array2::from_shape_fn((179, 2), |(j, k)| f(j as f64 / 1.5)[k]);
        let params = VelocityParams {
            rest_share: None,
            ..VelocityParams::default()
        };
        let map = align_series(&params, x.view(), y.view(), &RunControl::default()).unwrap();
        let worst = map
            .time_map
            .iter()
            .enumerate()
            .skip(10)
            .take(100)
            .map(|(i, t)| (t - 1.5 * i as f64).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2.0, "worst {worst}");
        let refined = VelocityParams {
            refine_passes: 2,
            ..params
        };
        let again = align_series(&refined, x.view(), y.view(), &RunControl::default()).unwrap();
        assert_eq!(again.time_map.len(), 120);
        let alignment =
            series_alignment(&params, x.view(), y.view(), &RunControl::default()).unwrap();
        assert_eq!(alignment.path.last(), Some(&(119, 178)));
    }

    #[test]
    fn missing_coordinates_are_named() {
        let data = concat!(env!("CARGO_MANIFEST_DIR"), "/python/stylewarp/data");
        let take = Motion::read_bvh(format!("{data}/dataset-1_bye_normal_001.bvh")).unwrap();
        let eigen = VelocityParams {
            features: VelocityFeatures::Eigenpostures,
            ..VelocityParams::default()
        };
        let err = velocity_align(&eigen, &take, &take, None).unwrap_err();
        assert!(err.to_string().contains("features"), "{err}");
        let refine = VelocityParams {
            refine_passes: 1,
            ..VelocityParams::default()
        };
        let err = velocity_align(&refine, &take, &take, None).unwrap_err();
        assert!(err.to_string().contains("refine_passes"), "{err}");
        // a take against itself: the identity
        let map = velocity_align(&VelocityParams::default(), &take, &take, None).unwrap();
        assert!(map
            .time_map
            .iter()
            .enumerate()
            .all(|(i, t)| (t - i as f64).abs() < 1e-9));
    }
}
