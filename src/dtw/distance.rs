//! Local distances δ(i, j) = ‖x_i − y_j‖ (Euclidean), one window row at a time.
//!
//! `y` is stored transposed (feature-major, `d × m`), so the distances of a row segment are computed by `d`
//! streaming passes of the form `acc[j] += (y_k[j] − x_ik)²` and a square-root pass, all of which vectorise.

use ndarray::ArrayView2;

use super::kept::KeptBuffer;
use super::kernel::RowSpan;
use super::lanes::Simd;
use super::skew;
use crate::Result;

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
}

impl SeriesPair {
    /// Copies `x` (n × d) and `y` (m × d), multiplied by `scale` (a power of two, see
    /// [`super::overflow_scale`]), once into contiguous buffers (O((n + m)·d) memory, allocated fallibly).
    pub(crate) fn new(x: ArrayView2<f64>, y: ArrayView2<f64>, scale: f64) -> Result<SeriesPair> {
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
        })
    }

    /// Number of features per frame.
    pub(crate) fn dim(&self) -> usize {
        self.d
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

    /// The local distances of one step of a skewed strip: lane `g = LANES·v + r` of vector `v` gets
    /// δ(x_(row g), y_(j − g)), where `xl[k][g]` holds feature `k` of lane `g`'s row (`LANES · NV` = 8).
    /// Columns `j − g` may lie up to [`SKEW_PAD`] − 1 outside `0..m` (the value there is finite and
    /// meaningless). `D` is the number of features, or 0 for "read it at run time". The summation order is
    /// that of [`row_distances`], so both give the same bits.
    ///
    /// # Safety
    /// [`SeriesPair::check_skewed`]`::<D>(xl, last)` has returned for this `xl` and some `last ≥ j`.
    #[inline(always)]
    pub(crate) unsafe fn skewed<S: Simd, const NV: usize, const D: usize>(
        &self,
        xl: &[[f64; 8]],
        j: usize,
    ) -> [S::V; NV] {
        debug_assert_eq!(S::LANES * NV, 8);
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
        acc.map(S::sqrt)
    }

    /// δ(i, j) for one cell (used for the path's plain distance).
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
pub(crate) use with_feature_count;

/// δ(i, lo + t) into `out[t]` for every `t < out.len()`.
#[inline(always)]
pub(crate) fn row_distances(pair: &SeriesPair, i: usize, lo: usize, out: &mut [f64]) {
    let xi = &pair.x[i * pair.d..(i + 1) * pair.d];
    match pair.d {
        1 => fused::<1>(pair, xi, lo, out),
        2 => fused::<2>(pair, xi, lo, out),
        3 => fused::<3>(pair, xi, lo, out),
        4 => fused::<4>(pair, xi, lo, out),
        5 => fused::<5>(pair, xi, lo, out),
        6 => fused::<6>(pair, xi, lo, out),
        7 => fused::<7>(pair, xi, lo, out),
        8 => fused::<8>(pair, xi, lo, out),
        _ => passes(pair, xi, lo, out),
    }
}

/// Small fixed `D`: one pass over the row, reading the `D` feature streams of `y` side by side.
#[inline(always)]
fn fused<const D: usize>(pair: &SeriesPair, xi: &[f64], lo: usize, out: &mut [f64]) {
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
        *o = acc.sqrt();
    }
}

/// Any `d`: one accumulation pass per feature, then the square roots.
#[inline(always)]
fn passes(pair: &SeriesPair, xi: &[f64], lo: usize, out: &mut [f64]) {
    let w = out.len();
    out.fill(0.0);
    for (k, &xk) in xi.iter().enumerate() {
        let col = &pair.y_t[k * pair.m + lo..k * pair.m + lo + w];
        for (o, &v) in out.iter_mut().zip(col) {
            let t = v - xk;
            *o += t * t;
        }
    }
    for o in out.iter_mut() {
        *o = o.sqrt();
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
        let pair = SeriesPair::new(x.view(), y.view(), 1.0).unwrap();
        let xl: Vec<[f64; 8]> = (0..3).map(|k| std::array::from_fn(|g| x[[g, k]])).collect();
        let last = 5 + SKEW_PAD - 1;
        pair.check_skewed::<3>(&xl, last);
        for j in 0..=last {
            // SAFETY: checked just above for every j ≤ last.
            let lanes = unsafe { pair.skewed::<Portable, 2, 3>(&xl, j) };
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
