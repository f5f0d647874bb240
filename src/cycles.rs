//! Cycle detection: where a series repeats a rhythmic pattern (the steps of a walk, the strokes of a wave),
//! the cycle finder of the repetition-aware method ([`crate::repetitions`]) and of Python's `stylewarp.cycles`.
//!
//! [`find_cycles`] works on a `(n, d)` series (a take's eigenposture coordinates in Python), periods in
//! frames:
//!
//! 1. **Period.** For every lag `L` in the period range, the series high-passed at that scale,
//!    `h = c − G_{L/2} * c` ([`high_pass`]: point-reflected at the ends; a Gaussian of `L / 2` frames removes
//!    the slow drifts but keeps a period of `L`), and its normalised autocorrelation
//!    `ρ(L) = Σ_t h_t·h_{t+L} / sqrt(Σ_t |h_t|² Σ_t |h_{t+L}|²)` ([`autocorrelation`]). The period is the
//!    smallest lag at a local maximum of `ρ` within 10 % of the highest one (so that a multiple of the period
//!    is not taken for it). Below the threshold the series is not rhythmic.
//! 2. **Rhythmic stretch.** Frames `t` whose pose recurs one period later (over a period around `t`,
//!    `|h_t − h_{t+P}|²` below 0.7 of `|h_t|² + |h_{t+P}|²`) and that are not idle: the longest such run,
//!    grown by the period it compares with.
//! 3. **Boundaries.** A chain of similar poses: from an anchor frame `a` in the first period of the stretch,
//!    each next boundary is the frame within a quarter period of `previous + P` whose high-passed pose is
//!    closest to the anchor's. The anchor whose chain matches best is kept. Finally every boundary moves
//!    (within a quarter period) to the frame closest to the boundaries' median pose, and a first or last
//!    boundary clearly unlike the others (three times their median distance) is dropped.
//!
//! At least [`CycleParams::min_cycles`] cycles are needed; otherwise the result's `found` is false, with a
//! `reason` that says which step failed. Sums follow numpy's pairwise order ([`pairwise_sum`]).

use ndarray::{s, Array2, ArrayView2};

use crate::velocity::{correlate_nearest, pairwise_sum};
use crate::velocity_align::gaussian_weights;
use crate::{Result, StylewarpError};

/// Parameters of [`find_cycles`], periods in frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleParams {
    /// The shortest period searched, frames (≥ 2).
    pub min_period: f64,
    /// The longest period searched, frames (above `min_period`).
    pub max_period: f64,
    /// The smallest autocorrelation at the period that counts as rhythmic, in (0, 1).
    pub threshold: f64,
    /// The fewest cycles that count as rhythmic (≥ 2).
    pub min_cycles: usize,
}

impl CycleParams {
    /// Checks every parameter; the error names the bad one and what is allowed.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, reason: String| {
            Err(StylewarpError::InvalidParameter { name, reason })
        };
        if !(self.min_period.is_finite() && self.min_period >= 2.0) {
            return bad(
                "min_period",
                format!("must be at least 2 frames, got {}", self.min_period),
            );
        }
        if !(self.max_period.is_finite() && self.max_period > self.min_period) {
            return bad(
                "max_period",
                format!(
                    "({} frames) must be above min_period ({})",
                    self.max_period, self.min_period
                ),
            );
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return bad(
                "cycle_threshold",
                format!("must be in (0, 1), got {}", self.threshold),
            );
        }
        if self.min_cycles < 2 {
            return bad(
                "min_cycles",
                format!("must be an integer ≥ 2, got {}", self.min_cycles),
            );
        }
        Ok(())
    }
}

/// The cycles of a series ([`find_cycles`]), or the finding that it has none (`boundaries` empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Cycles {
    /// `K + 1` frames, strictly increasing: cycle `k` is the frames `boundaries[k] .. boundaries[k + 1]`;
    /// empty when no cycle was found.
    pub boundaries: Vec<usize>,
    /// The period in frames from the autocorrelation (when none was found: the best candidate, or NaN
    /// without a peak in the period range).
    pub period: f64,
    /// The autocorrelation at the period, in (0, 1] (NaN without a candidate period).
    pub strength: f64,
    /// Why no cycle was found (empty when found).
    pub reason: String,
}

impl Cycles {
    /// The finding that a series has no cycles, and why.
    pub fn not_found(reason: impl Into<String>, period: f64, strength: f64) -> Cycles {
        Cycles {
            boundaries: Vec::new(),
            period,
            strength,
            reason: reason.into(),
        }
    }

    /// Whether cycles were found.
    pub fn found(&self) -> bool {
        !self.boundaries.is_empty()
    }

    /// The number of cycles (0 when none was found).
    pub fn len(&self) -> usize {
        self.boundaries.len().saturating_sub(1)
    }

    /// Whether there is no cycle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A number as Python's `format(x, "g")` writes it (six significant digits, no trailing zeros): the
/// numbers in the reasons and messages read as the Python package has always written them.
pub(crate) fn format_g(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let sci = format!("{x:.5e}");
    let exp: i32 = sci[sci.find('e').expect("exponent") + 1..]
        .parse()
        .expect("an integer exponent");
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (-4..6).contains(&exp) {
        trim(format!("{x:.*}", (5 - exp) as usize))
    } else {
        let (mantissa, _) = sci.split_at(sci.find('e').expect("exponent"));
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", trim(mantissa.to_string()), exp.abs())
    }
}

/// `Σ v²` of a row in numpy's pairwise order.
fn squared_norm(values: impl Iterator<Item = f64>) -> f64 {
    let squares: Vec<f64> = values.map(|v| v * v).collect();
    pairwise_sum(&squares)
}

/// The median of `values` (the mean of the two middle ones for an even count), as `numpy.median`.
fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let k = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[k]
    } else {
        (sorted[k - 1] + sorted[k]) / 2.0
    }
}

/// The mean of each column of `rows` of `c` taken at `frames`: their median pose.
fn median_pose(c: ArrayView2<f64>, frames: &[usize]) -> Vec<f64> {
    (0..c.ncols())
        .map(|k| median(&frames.iter().map(|&f| c[[f, k]]).collect::<Vec<_>>()))
        .collect()
}

/// The distance between frame `t` of `c` and `pose`.
fn distance_to(c: ArrayView2<f64>, t: usize, pose: &[f64]) -> f64 {
    squared_norm(c.row(t).iter().zip(pose).map(|(a, b)| a - b)).sqrt()
}

/// The moving average of `values` over `size` frames centred as `scipy.ndimage.uniform_filter1d(values,
/// size, mode="nearest")` (frames `t − size/2 ..` of the end-extended series), by scipy's running sum.
///
/// ```
/// let out = stylewarp::cycles::uniform_filter(&[1.0, 2.0, 6.0], 2);
/// assert_eq!(out, vec![1.0, 1.5, 4.0]);
/// ```
pub fn uniform_filter(values: &[f64], size: usize) -> Vec<f64> {
    let n = values.len();
    if n == 0 || size == 0 {
        return values.to_vec();
    }
    let before = size / 2;
    let at = |r: usize| values[r.saturating_sub(before).min(n - 1)];
    let width = size as f64;
    let mut total = (0..size).map(at).sum::<f64>() / width;
    let mut out = Vec::with_capacity(n);
    out.push(total);
    for t in 1..n {
        total += (at(t - 1 + size) - at(t - 1)) / width;
        out.push(total);
    }
    out
}

/// `c` minus its Gaussian smoothing of `lag / 2` frames (`gaussian_filter1d(mode="nearest")`), the series
/// first point-reflected about its end values over `1.5 · lag` frames, so that a linear drift is removed up
/// to the ends and leaves no edge artefact; a series of one frame minus its mean.
///
/// # Errors
/// [`StylewarpError::EmptyInput`] for an empty series; those of [`gaussian_weights`] (a lag of 0).
pub fn high_pass(c: ArrayView2<f64>, lag: usize) -> Result<Array2<f64>> {
    let (n, d) = c.dim();
    if n == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "a series to high-pass",
        });
    }
    let pad = (n - 1).min((1.5 * lag as f64) as usize + 1);
    if pad < 1 {
        let mean = c.mean_axis(ndarray::Axis(0)).expect("a frame");
        return Ok(&c - &mean);
    }
    let mut padded = Array2::zeros((n + 2 * pad, d));
    for k in 0..pad {
        for j in 0..d {
            padded[[k, j]] = 2.0 * c[[0, j]] - c[[pad - k, j]];
            padded[[pad + n + k, j]] = 2.0 * c[[n - 1, j]] - c[[n - 2 - k, j]];
        }
    }
    padded.slice_mut(s![pad..pad + n, ..]).assign(&c);
    let smooth = correlate_nearest(padded.view(), &gaussian_weights(lag as f64 / 2.0, 0)?)?;
    Ok(&c - &smooth.slice(s![pad..pad + n, ..]))
}

/// The normalised autocorrelation of `c` at every lag in `lags` (each in `1 .. n`), `c` high-passed at
/// that lag's scale ([`high_pass`]); 0 where a side has no energy.
///
/// # Errors
/// [`StylewarpError::InvalidParameter`] for a lag of 0 or not below the series' length; those of
/// [`high_pass`].
pub fn autocorrelation(c: ArrayView2<f64>, lags: &[usize]) -> Result<Vec<f64>> {
    let n = c.nrows();
    lags.iter()
        .map(|&lag| {
            if lag == 0 || lag >= n {
                return Err(StylewarpError::InvalidParameter {
                    name: "lag",
                    reason: format!("must be in 1..{n} for a series of {n} frames, got {lag}"),
                });
            }
            let h = high_pass(c, lag)?;
            let (a, b) = (h.slice(s![..n - lag, ..]), h.slice(s![lag.., ..]));
            let products = |p: &dyn Fn(f64, f64) -> f64| -> f64 {
                let v: Vec<f64> = a.iter().zip(b.iter()).map(|(&x, &y)| p(x, y)).collect();
                pairwise_sum(&v)
            };
            let denom = (products(&|x, _| x * x) * products(&|_, y| y * y)).sqrt();
            Ok(if denom > 0.0 {
                products(&|x, y| x * y) / denom
            } else {
                0.0
            })
        })
        .collect()
}

/// The index into `rho` of the period: the smallest inner local maximum within 10 % of the highest one
/// (`None` without a positive one).
fn period_index(rho: &[f64]) -> Option<usize> {
    let peaks: Vec<usize> = (1..rho.len().saturating_sub(1))
        .filter(|&k| rho[k] >= rho[k - 1] && rho[k] >= rho[k + 1])
        .collect();
    let best = peaks
        .iter()
        .map(|&k| rho[k])
        .fold(f64::NEG_INFINITY, f64::max);
    if peaks.is_empty() || best <= 0.0 {
        return None;
    }
    peaks.into_iter().find(|&k| rho[k] >= 0.9 * best)
}

/// The longest run of frames whose high-passed pose recurs one period later, grown by the period (module
/// docs, step 2): frame `t` recurs when, averaged over a period, `|h_t − h_{t+P}|²` is below 0.7 of
/// `|h_t|² + |h_{t+P}|²` and that sum is above 0.4 of the mean energy (not idle).
fn stretch(h: ArrayView2<f64>, period: usize) -> Option<(usize, usize)> {
    let n = h.nrows();
    if n <= period {
        return None;
    }
    let energy: Vec<f64> = h
        .rows()
        .into_iter()
        .map(|r| squared_norm(r.iter().copied()))
        .collect();
    let mean = pairwise_sum(&energy) / n as f64;
    if mean == 0.0 {
        return None;
    }
    let change: Vec<f64> = (0..n - period)
        .map(|t| {
            squared_norm(
                h.row(t + period)
                    .iter()
                    .zip(h.row(t).iter())
                    .map(|(a, b)| a - b),
            )
        })
        .collect();
    let both: Vec<f64> = (0..n - period)
        .map(|t| energy[t + period] + energy[t])
        .collect();
    let (num, den) = (
        uniform_filter(&change, period),
        uniform_filter(&both, period),
    );
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for t in 0..=num.len() {
        let good = t < num.len() && num[t] < 0.7 * den[t] && den[t] > 0.4 * mean;
        match (good, start) {
            (true, None) => start = Some(t),
            (false, Some(first)) => {
                if best.is_none_or(|(a, b)| t - first > b - a) {
                    best = Some((first, t));
                }
                start = None;
            }
            _ => {}
        }
    }
    best.map(|(first, stop)| (first, (stop - 1 + period).min(n - 1)))
}

/// Boundaries from `anchor` (module docs, step 3) and their mean distance to the anchor's pose (infinite
/// without a second boundary). A last boundary that matches clearly worse than the others is dropped.
fn chain(c: ArrayView2<f64>, anchor: usize, period: usize, last: usize) -> (Vec<usize>, f64) {
    let reach = (period / 4).max(1);
    let end = (last + 1).min(c.nrows() - 1);
    let pose: Vec<f64> = c.row(anchor).to_vec();
    let (mut bounds, mut dists) = (vec![anchor], Vec::new());
    while bounds[bounds.len() - 1] + period <= end {
        let b = bounds[bounds.len() - 1];
        let (mut at, mut closest) = (b + period - reach, f64::INFINITY);
        for t in b + period - reach..=(b + period + reach).min(end) {
            let d = distance_to(c, t, &pose);
            if d < closest {
                (at, closest) = (t, d);
            }
        }
        bounds.push(at);
        dists.push(closest);
    }
    let largest = c.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if dists.len() >= 3
        && dists[dists.len() - 1] > 3.0 * median(&dists[..dists.len() - 1]) + 1e-9 * largest
    {
        bounds.pop();
        dists.pop();
    }
    let score = if dists.is_empty() {
        f64::INFINITY
    } else {
        pairwise_sum(&dists) / dists.len() as f64
    };
    (bounds, score)
}

/// Each boundary moved, within a quarter period, to the frame closest to the boundaries' median pose
/// (twice); then an end boundary clearly unlike the others (cut by the edge of the take) is dropped.
fn settle(c: ArrayView2<f64>, bounds: &[usize], period: usize) -> Vec<usize> {
    let reach = (period / 4).max(1);
    let n = c.nrows();
    let mut out = bounds.to_vec();
    for _ in 0..2 {
        let template = median_pose(c, &out);
        for k in 0..out.len() {
            let b = out[k];
            let lo = b
                .saturating_sub(reach)
                .max(if k > 0 { out[k - 1] + 1 } else { 0 });
            let hi = (b + reach).min(if k + 1 < out.len() {
                out[k + 1] - 1
            } else {
                n - 1
            });
            let (mut at, mut closest) = (lo, f64::INFINITY);
            for t in lo..=hi {
                let d = distance_to(c, t, &template);
                if d < closest {
                    (at, closest) = (t, d);
                }
            }
            out[k] = at;
        }
    }
    let template = median_pose(c, &out);
    let mut d: Vec<f64> = out.iter().map(|&t| distance_to(c, t, &template)).collect();
    let energy: Vec<f64> = c
        .rows()
        .into_iter()
        .map(|r| squared_norm(r.iter().copied()))
        .collect();
    let tol = 3.0 * median(&d) + 0.1 * (pairwise_sum(&energy) / n as f64).sqrt();
    while out.len() > 3 && d[d.len() - 1] > tol {
        out.pop();
        d.pop();
    }
    while out.len() > 3 && d[0] > tol {
        out.remove(0);
        d.remove(0);
    }
    out
}

/// The cycles of a `(n, d)` series (module docs), periods in frames: [`Cycles`] whose boundaries are empty
/// (with the `reason`) when it is not rhythmic.
///
/// # Errors
/// Those of [`CycleParams::validate`]; [`StylewarpError::EmptyInput`] for an empty series;
/// [`StylewarpError::NonFinite`] for a NaN or infinite value.
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::cycles::{find_cycles, CycleParams};
/// let series = Array2::from_shape_fn((200, 1), |(t, _)| (t as f64 * std::f64::consts::TAU / 20.0).sin());
/// let params = CycleParams { min_period: 5.0, max_period: 60.0, threshold: 0.3, min_cycles: 2 };
/// let found = find_cycles(series.view(), &params).unwrap();
/// assert_eq!(found.period, 20.0);
/// assert!(found.len() >= 8);
/// ```
pub fn find_cycles(c: ArrayView2<f64>, params: &CycleParams) -> Result<Cycles> {
    params.validate()?;
    let n = c.nrows();
    if n == 0 || c.ncols() == 0 {
        return Err(StylewarpError::EmptyInput {
            what: "a non-empty (n, d) series to find cycles in",
        });
    }
    if let Some(((row, col), _)) = c.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(StylewarpError::NonFinite {
            what: "the series to find cycles in",
            row,
            col,
        });
    }
    let nan = f64::NAN;
    let lo = params.min_period.ceil() as usize;
    let hi = (params.max_period.floor() as usize).min(n / params.min_cycles);
    if hi < lo + 2 {
        return Ok(Cycles::not_found(
            format!(
                "{n} frames are too few for {} cycles of at least {} frames",
                params.min_cycles,
                format_g(params.min_period)
            ),
            nan,
            nan,
        ));
    }
    let lags: Vec<usize> = (lo - 1..=hi + 1).filter(|&l| l >= 1 && l < n).collect();
    let rho = autocorrelation(c, &lags)?;
    let Some(k) = period_index(&rho).filter(|&k| (lo..=hi).contains(&lags[k])) else {
        return Ok(Cycles::not_found(
            format!("the autocorrelation has no peak between {lo} and {hi} frames"),
            nan,
            nan,
        ));
    };
    let (period, strength) = (lags[k], rho[k]);
    if strength < params.threshold {
        return Ok(Cycles::not_found(
            format!(
                "the autocorrelation at the period ({strength:.2}) is below cycle_threshold ({})",
                format_g(params.threshold)
            ),
            period as f64,
            strength,
        ));
    }
    let h = high_pass(c, period)?;
    let Some((first, last)) = stretch(h.view(), period) else {
        return Ok(Cycles::not_found(
            "no stretch of the take recurs one period later",
            period as f64,
            strength,
        ));
    };
    let mut best: (f64, Vec<usize>) = (f64::INFINITY, Vec::new());
    for anchor in first..(first + period).min(last + 1) {
        let (bounds, score) = chain(h.view(), anchor, period, last);
        if bounds.len() > best.1.len() || (bounds.len() == best.1.len() && score < best.0) {
            best = (score, bounds);
        }
    }
    let bounds = settle(h.view(), &best.1, period);
    if bounds.len() - 1 < params.min_cycles {
        return Ok(Cycles::not_found(
            format!(
                "{} cycle(s) of {period} frames, fewer than min_cycles ({})",
                bounds.len() - 1,
                params.min_cycles
            ),
            period as f64,
            strength,
        ));
    }
    Ok(Cycles {
        boundaries: bounds,
        period: period as f64,
        strength,
        reason: String::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn format_g_writes_as_python() {
        for (x, text) in [
            (0.3, "0.3"),
            (6.0, "6"),
            (6.666666666, "6.66667"),
            (1e-5, "1e-05"),
            (1234567.0, "1.23457e+06"),
            (75.0, "75"),
            (0.0001, "0.0001"),
        ] {
            assert_eq!(format_g(x), text);
        }
    }

    #[test]
    fn the_median_of_even_and_odd_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn a_sine_has_its_period_and_boundaries_one_period_apart() {
        let series = Array2::from_shape_fn((300, 2), |(t, k)| {
            (t as f64 * std::f64::consts::TAU / 25.0 + k as f64).sin()
        });
        let params = CycleParams {
            min_period: 5.0,
            max_period: 60.0,
            threshold: 0.3,
            min_cycles: 2,
        };
        let found = find_cycles(series.view(), &params).unwrap();
        assert_eq!(found.period, 25.0);
        assert!(found.len() >= 10);
        for w in found.boundaries.windows(2) {
            assert_eq!(w[1] - w[0], 25);
        }
    }

    #[test]
    fn noise_and_short_series_have_no_cycles_and_bad_input_is_named() {
        let params = CycleParams {
            min_period: 5.0,
            max_period: 60.0,
            threshold: 0.3,
            min_cycles: 2,
        };
        // white noise (a linear congruential generator) has no period
        let mut state = 12345u64;
        let noise = Array2::from_shape_fn((300, 3), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        assert!(!find_cycles(noise.view(), &params).unwrap().found());
        let flat = Array2::<f64>::ones((100, 3));
        let short = Array2::<f64>::zeros((8, 1));
        let none = find_cycles(short.view(), &params).unwrap();
        assert!(none.reason.contains("too few"));
        let mut bad = Array2::<f64>::zeros((50, 1));
        bad[[3, 0]] = f64::NAN;
        assert!(matches!(
            find_cycles(bad.view(), &params),
            Err(StylewarpError::NonFinite { .. })
        ));
        for wrong in [
            CycleParams {
                min_period: 1.0,
                ..params
            },
            CycleParams {
                max_period: 4.0,
                ..params
            },
            CycleParams {
                threshold: 1.5,
                ..params
            },
            CycleParams {
                min_cycles: 1,
                ..params
            },
        ] {
            assert!(matches!(
                find_cycles(flat.view(), &wrong),
                Err(StylewarpError::InvalidParameter { .. })
            ));
        }
    }
}
