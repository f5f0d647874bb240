//! Local costs δ(i, j) = ‖x_i − y_j‖ (Euclidean) or ‖x_i − y_j‖² (squared Euclidean, see [`Metric`]),
//! one window row or one skewed strip step at a time.
//!
//! `y` is stored transposed (feature-major, `d × m`), so the distances of a row segment are computed by `d`
//! streaming passes of the form `acc[j] += (y_k[j] − x_ik)²` and (Euclidean) a square-root pass, all of
//! which vectorise. The metric is a compile-time constant of every distance loop (`SQ`, chosen once per row
//! or strip by [`with_local_cost`]), so the Euclidean loops are the same code as without the option.

use std::fmt;
use std::str::FromStr;

use ndarray::ArrayView2;

use super::kept::KeptBuffer;
use super::kernel::RowSpan;
use super::lanes::Simd;
use super::skew;
use crate::{Result, StylewarpError};

/// The local cost δ(i, j) between frame `i` of the first series and frame `j` of the second.
///
/// * [`Metric::Euclidean`] (the default): `‖x_i − y_j‖`, the pose distance of the paper's method.
/// * [`Metric::SqEuclidean`]: `‖x_i − y_j‖²`, the cost that tslearn's `dtw_path` and dtaidistance
///   accumulate (they return the square root of the accumulated cost; [`crate::Alignment::cost`] is the
///   accumulated cost itself, so it is their value squared).
///
/// The metric changes the DP objective ([`crate::Alignment::cost`]) and so the path; the path's
/// [`crate::Alignment::distance`] stays the plain sum of Euclidean distances for both metrics.
///
/// ```
/// use stylewarp::Metric;
/// assert_eq!("sqeuclidean".parse::<Metric>().unwrap(), Metric::SqEuclidean);
/// assert_eq!(Metric::default().name(), "euclidean");
/// assert!("cityblock".parse::<Metric>().unwrap_err().to_string().contains("\"sqeuclidean\""));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Metric {
    /// `‖x_i − y_j‖` (the default).
    #[default]
    Euclidean,
    /// `‖x_i − y_j‖²`.
    SqEuclidean,
}

impl Metric {
    /// Every metric, in the order of [`Metric::NAMES`].
    pub const ALL: [Metric; 2] = [Metric::Euclidean, Metric::SqEuclidean];
    /// The metrics' names: `"euclidean"`, `"sqeuclidean"` (scipy's `cdist` names).
    pub const NAMES: [&'static str; 2] = ["euclidean", "sqeuclidean"];

    /// The metric's name (see [`Metric::NAMES`]).
    pub fn name(self) -> &'static str {
        match self {
            Metric::Euclidean => Self::NAMES[0],
            Metric::SqEuclidean => Self::NAMES[1],
        }
    }

    /// Whether the local cost is the squared distance.
    pub(crate) fn squared(self) -> bool {
        self == Metric::SqEuclidean
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Metric {
    type Err = StylewarpError;

    /// The metric of a name of [`Metric::NAMES`]; anything else is [`StylewarpError::InvalidParameter`]
    /// naming the allowed values.
    fn from_str(name: &str) -> Result<Metric> {
        Metric::ALL
            .into_iter()
            .find(|metric| metric.name() == name)
            .ok_or_else(|| StylewarpError::InvalidParameter {
                name: "metric",
                reason: format!("must be \"euclidean\" or \"sqeuclidean\", got {name:?}"),
            })
    }
}

/// How a programme's local costs are formed from its inputs: the [`Metric`] and the power of two by which
/// the inputs are multiplied ([`super::overflow_scale`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LocalCost {
    pub metric: Metric,
    pub scale: f64,
}

impl LocalCost {
    /// Euclidean costs of unscaled inputs.
    #[cfg(test)]
    pub(crate) const PLAIN: LocalCost = LocalCost {
        metric: Metric::Euclidean,
        scale: 1.0,
    };

    /// The power of `scale` by which the input scaling multiplies every cost: 1 for the Euclidean metric,
    /// 2 for the squared one.
    pub(crate) fn cost_power(self) -> i32 {
        match self.metric {
            Metric::Euclidean => 1,
            Metric::SqEuclidean => 2,
        }
    }

    /// A cost in the units of the inputs in those of the scaled inputs: `c · scale^power`, one exact
    /// multiplication by `scale` after the other (`scale²` alone may leave the f64 range where the product
    /// does not; an infinite `c` stays infinite).
    pub(crate) fn scaled(self, c: f64) -> f64 {
        (0..self.cost_power()).fold(c, |c, _| c * self.scale)
    }

    /// The inverse of [`LocalCost::scaled`]: `c / scale^power`, one division after the other (exact unless
    /// the result leaves the f64 range).
    pub(crate) fn unscaled(self, c: f64) -> f64 {
        (0..self.cost_power()).fold(c, |c, _| c / self.scale)
    }
}

/// Padding of the reversed copy of `y` on each side: the skewed strips reach this many columns past
/// either end (at most this many rows per strip).
pub(crate) const SKEW_PAD: usize = 8;

/// The two series in the layout the distance passes need, in buffers kept for the next programmes (see
/// [`super::kept`]).
pub(crate) struct SeriesPair {
    /// `x` row-major, `n × d`.
    x: KeptBuffer<f64>,
    /// `y` feature-major, `d × m`.
    y_t: KeptBuffer<f64>,
    /// `y` feature-major with each feature's column order reversed and [`SKEW_PAD`] zeros on either side
    /// (`d` rows of `rev_stride`): consecutive lanes of a skewed strip read consecutive values.
    y_rev: KeptBuffer<f64>,
    rev_stride: usize,
    d: usize,
    m: usize,
    metric: Metric,
}

impl SeriesPair {
    /// Copies `x` (n × d) and `y` (m × d), multiplied by `cost.scale` (a power of two, see
    /// [`super::overflow_scale`]), once into contiguous buffers (O((n + m)·d) memory, allocated fallibly);
    /// the local costs are those of `cost.metric`.
    pub(crate) fn new(
        x: ArrayView2<f64>,
        y: ArrayView2<f64>,
        cost: LocalCost,
    ) -> Result<SeriesPair> {
        let LocalCost { metric, scale } = cost;
        let (m, d) = y.dim();
        let mut xs = KeptBuffer::new(x.len(), "a copy of x")?;
        for (out, &v) in xs.iter_mut().zip(x.iter()) {
            *out = v * scale;
        }
        let mut y_t = KeptBuffer::new(m * d, "a copy of y")?;
        for (k, row) in y_t.chunks_exact_mut(m.max(1)).enumerate() {
            for (out, &v) in row.iter_mut().zip(y.column(k)) {
                *out = v * scale;
            }
        }
        let rev_stride = m + 2 * SKEW_PAD;
        let mut y_rev = KeptBuffer::new(d * rev_stride, "a reversed copy of y")?;
        for (k, row) in y_rev.chunks_exact_mut(rev_stride).enumerate() {
            row[..SKEW_PAD].fill(0.0);
            row[SKEW_PAD + m..].fill(0.0);
            let values = &mut row[SKEW_PAD..SKEW_PAD + m];
            values.copy_from_slice(&y_t[k * m..(k + 1) * m]);
            values.reverse();
        }
        Ok(SeriesPair {
            x: xs,
            y_t,
            y_rev,
            rev_stride,
            d,
            m,
            metric,
        })
    }

    /// Number of features per frame.
    pub(crate) fn dim(&self) -> usize {
        self.d
    }

    /// The metric of the local costs.
    pub(crate) fn metric(&self) -> Metric {
        self.metric
    }

    /// Frame `i` of `x`.
    pub(crate) fn x_row(&self, i: usize) -> &[f64] {
        &self.x[i * self.d..(i + 1) * self.d]
    }

    /// The features of a skewed strip's rows, lane-wise, into `xl`: `xl[k][g]` is feature `k` of lane `g`'s
    /// row. The rows `spans` (at most 8) sit in the last lanes; the phantom lanes before them repeat the
    /// first row.
    pub(crate) fn lane_features(&self, spans: &[RowSpan], xl: &mut Vec<[f64; skew::ROWS]>) {
        xl.clear();
        xl.extend(
            (0..self.d)
                .map(|k| std::array::from_fn(|g| self.x_row(skew::lane_span(spans, g).i)[k])),
        );
    }

    /// Panics unless [`SeriesPair::skewed`] may compute every step `j ≤ last` with `xl` and `D` features:
    /// its bounds, checked once by a loop over steps (at each step, the check was the loop's only branch
    /// besides its own, and its cold panic call made the compiler keep the loop's running costs in memory).
    #[inline(always)]
    pub(crate) fn check_skewed<const D: usize>(&self, xl: &[[f64; 8]], last: usize) {
        let d = if D == 0 { self.d } else { D };
        assert!(last < self.m + SKEW_PAD && d <= self.d && xl.len() >= d);
    }

    /// The local costs of one step of a skewed strip: lane `g = LANES·v + r` of vector `v` gets
    /// δ(x_(row g), y_(j − g)), where `xl[k][g]` holds feature `k` of lane `g`'s row (`LANES · NV` = 8).
    /// Columns `j − g` may lie up to [`SKEW_PAD`] − 1 outside `0..m` (the value there is finite and
    /// meaningless). `D` is the number of features, or 0 for "read it at run time"; `SQ` whether the cost
    /// is the squared distance (it must be this pair's [`SeriesPair::metric`]: see [`with_local_cost`]).
    /// The summation order is that of [`row_distances`], so both give the same bits.
    ///
    /// # Safety
    /// [`SeriesPair::check_skewed`]`::<D>(xl, last)` has returned for this `xl` and some `last ≥ j`.
    #[inline(always)]
    pub(crate) unsafe fn skewed<S: Simd, const NV: usize, const D: usize, const SQ: bool>(
        &self,
        xl: &[[f64; 8]],
        j: usize,
    ) -> [S::V; NV] {
        debug_assert_eq!(S::LANES * NV, 8);
        debug_assert_eq!(SQ, self.metric.squared());
        let d = if D == 0 { self.d } else { D };
        debug_assert!(j < self.m + SKEW_PAD && d <= self.d && xl.len() >= d);
        // Column j − g sits at reversed position SKEW_PAD + m − 1 − (j − g).
        let q = SKEW_PAD + self.m - 1 - j;
        let y = self.y_rev.as_ptr();
        let mut acc = [S::splat(0.0); NV];
        for (k, xk) in xl[..d].iter().enumerate() {
            for v in 0..NV {
                let x = S::load(&xk[S::LANES * v..]);
                // SAFETY: feature k < d ≤ self.d has the row `k·rev_stride .. (k + 1)·rev_stride` of `y_rev`;
                // the lanes read are `q + LANES·v ..` up to `q + 8 ≤ rev_stride` (as `j ≥ 0` and
                // `rev_stride = m + 2·SKEW_PAD`), and `q ≥ 0` as `j < m + SKEW_PAD` (the caller's check).
                let ys = unsafe { S::load_ptr(y.add(k * self.rev_stride + q + S::LANES * v)) };
                let t = S::sub(ys, x);
                let t2 = S::mul(t, t);
                acc[v] = if k == 0 { t2 } else { S::add(acc[v], t2) };
            }
        }
        if SQ {
            acc
        } else {
            acc.map(S::sqrt)
        }
    }

    /// The Euclidean distance ‖x_i − y_j‖ of one cell, whatever the metric (the path's plain distance).
    pub(crate) fn cell(&self, i: usize, j: usize) -> f64 {
        let xi = &self.x[i * self.d..(i + 1) * self.d];
        xi.iter()
            .enumerate()
            .map(|(k, &v)| {
                let t = self.y_t[k * self.m + j] - v;
                t * t
            })
            .sum::<f64>()
            .sqrt()
    }
}

/// Evaluates `$body` with the constant `$D` set to the number of features `$d` where it is small (1–8), else
/// to 0 ("read at run time"), so that a skewed strip's distance loop ([`SeriesPair::skewed`]) unrolls.
macro_rules! with_feature_count {
    ($d:expr, $D:ident => $body:expr) => {
        match $d {
            1 => {
                const $D: usize = 1;
                $body
            }
            2 => {
                const $D: usize = 2;
                $body
            }
            3 => {
                const $D: usize = 3;
                $body
            }
            4 => {
                const $D: usize = 4;
                $body
            }
            5 => {
                const $D: usize = 5;
                $body
            }
            6 => {
                const $D: usize = 6;
                $body
            }
            7 => {
                const $D: usize = 7;
                $body
            }
            8 => {
                const $D: usize = 8;
                $body
            }
            _ => {
                const $D: usize = 0;
                $body
            }
        }
    };
}

/// Evaluates `$body` with the constants `$D` (as [`with_feature_count`]) and `$SQ` (whether the local cost
/// is squared) set from the [`SeriesPair`] `$pair`: one branch per strip or row, none in the distance loops.
macro_rules! with_local_cost {
    ($pair:expr, $D:ident, $SQ:ident => $body:expr) => {{
        let pair: &$crate::dtw::distance::SeriesPair = $pair;
        if pair.metric() == $crate::dtw::distance::Metric::SqEuclidean {
            const $SQ: bool = true;
            $crate::dtw::distance::with_feature_count!(pair.dim(), $D => $body)
        } else {
            const $SQ: bool = false;
            $crate::dtw::distance::with_feature_count!(pair.dim(), $D => $body)
        }
    }};
}
pub(crate) use with_feature_count;
pub(crate) use with_local_cost;

/// δ(i, lo + t) into `out[t]` for every `t < out.len()`.
#[inline(always)]
pub(crate) fn row_distances(pair: &SeriesPair, i: usize, lo: usize, out: &mut [f64]) {
    if pair.metric.squared() {
        row_costs::<true>(pair, i, lo, out)
    } else {
        row_costs::<false>(pair, i, lo, out)
    }
}

/// [`row_distances`] with the metric as a constant.
#[inline(always)]
fn row_costs<const SQ: bool>(pair: &SeriesPair, i: usize, lo: usize, out: &mut [f64]) {
    let xi = &pair.x[i * pair.d..(i + 1) * pair.d];
    match pair.d {
        1 => fused::<1, SQ>(pair, xi, lo, out),
        2 => fused::<2, SQ>(pair, xi, lo, out),
        3 => fused::<3, SQ>(pair, xi, lo, out),
        4 => fused::<4, SQ>(pair, xi, lo, out),
        5 => fused::<5, SQ>(pair, xi, lo, out),
        6 => fused::<6, SQ>(pair, xi, lo, out),
        7 => fused::<7, SQ>(pair, xi, lo, out),
        8 => fused::<8, SQ>(pair, xi, lo, out),
        _ => passes::<SQ>(pair, xi, lo, out),
    }
}

/// Small fixed `D`: one pass over the row, reading the `D` feature streams of `y` side by side.
#[inline(always)]
fn fused<const D: usize, const SQ: bool>(
    pair: &SeriesPair,
    xi: &[f64],
    lo: usize,
    out: &mut [f64],
) {
    let w = out.len();
    let streams: [&[f64]; D] =
        std::array::from_fn(|k| &pair.y_t[k * pair.m + lo..k * pair.m + lo + w]);
    let xk: [f64; D] = std::array::from_fn(|k| xi[k]);
    assert!(streams.iter().all(|s| s.len() == w)); // lets the compiler drop the bounds checks below
    for (j, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for k in 0..D {
            let t = streams[k][j] - xk[k];
            acc += t * t;
        }
        *o = if SQ { acc } else { acc.sqrt() };
    }
}

/// Any `d`: one accumulation pass per feature, then (Euclidean) the square roots.
#[inline(always)]
fn passes<const SQ: bool>(pair: &SeriesPair, xi: &[f64], lo: usize, out: &mut [f64]) {
    let w = out.len();
    out.fill(0.0);
    for (k, &xk) in xi.iter().enumerate() {
        let col = &pair.y_t[k * pair.m + lo..k * pair.m + lo + w];
        for (o, &v) in out.iter_mut().zip(col) {
            let t = v - xk;
            *o += t * t;
        }
    }
    if !SQ {
        for o in out.iter_mut() {
            *o = o.sqrt();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dtw::lanes::Portable;

    #[test]
    fn skewed_steps_are_checked_up_to_the_padding_and_match_the_plain_distances() {
        let x = ndarray::Array2::from_shape_fn((8, 3), |(i, k)| (i * 3 + k) as f64 * 0.25);
        let y = ndarray::Array2::from_shape_fn((5, 3), |(j, k)| (j as f64 - k as f64) * 0.5);
        let pair = SeriesPair::new(x.view(), y.view(), LocalCost::PLAIN).unwrap();
        let xl: Vec<[f64; 8]> = (0..3).map(|k| std::array::from_fn(|g| x[[g, k]])).collect();
        let last = 5 + SKEW_PAD - 1;
        pair.check_skewed::<3>(&xl, last);
        for j in 0..=last {
            // SAFETY: checked just above for every j ≤ last.
            let lanes = unsafe { pair.skewed::<Portable, 2, 3, false>(&xl, j) };
            for g in 0..8 {
                let Some(column) = j.checked_sub(g).filter(|&c| c < 5) else {
                    continue;
                };
                let want = (0..3)
                    .map(|k| (y[[column, k]] - x[[g, k]]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let got = lanes[g / 4][g % 4];
                assert!(
                    (got - want).abs() <= 1e-12,
                    "step {j}, lane {g}: {got} vs {want}"
                );
            }
        }
        let beyond = std::panic::catch_unwind(|| pair.check_skewed::<3>(&xl, last + 1));
        assert!(beyond.is_err(), "a step past the padding must be refused");
        let short = std::panic::catch_unwind(|| pair.check_skewed::<3>(&xl[..2], 0));
        assert!(short.is_err(), "fewer lane features than D must be refused");
    }
}
