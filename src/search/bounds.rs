//! Lower bounds of a candidate's banded DTW cost, as in the UCR suite: LB_Kim (the first cell and the best
//! possible last cell) and LB_Keogh in both directions (each row of the query against the envelope of the
//! long series, each forced column of the candidate against the envelope of the query).
//!
//! The local distance is Euclidean over `d` features, so a frame's distance to an envelope is the distance
//! to a box: `‖x − clamp(x, L, U)‖`, which is at most the distance to any frame inside the box. Every
//! warping path of a candidate starting at column `s` with band `r` visits row `i` only in columns
//! `s + i − r ..= s + i + r` and ends at a column `≥ s + n − 1 − r`, so each bound sums distances over
//! distinct cells of the path and never exceeds the cost of any path (slope weights ≥ 1 only add).

use ndarray::ArrayView2;
use rayon::prelude::*;

/// The per-feature minimum and maximum of `a` over rows `t − r ..= t + r` (clipped to the series), for
/// every row `t`: a sliding window of monotone queues, O(rows · d).
pub(crate) struct Envelope {
    /// Row-major `rows × d` minima and maxima (flat, for tight inner loops).
    lower: Vec<f64>,
    upper: Vec<f64>,
    d: usize,
}

impl Envelope {
    /// The envelope of `a` (rows × d) with radius `r`; the features in parallel, each read as a contiguous
    /// copy of its column (a column of a row-major series is strided).
    pub(crate) fn new(a: ArrayView2<f64>, r: usize) -> Envelope {
        let (rows, d) = a.dim();
        let columns: Vec<(Vec<f64>, Vec<f64>)> = (0..d)
            .into_par_iter()
            .map(|k| {
                let column = a.column(k).to_vec();
                (
                    sliding_extreme(&column, r, |u, v| u <= v),
                    sliding_extreme(&column, r, |u, v| u >= v),
                )
            })
            .collect();
        let mut lower = vec![0.0; rows * d];
        let mut upper = vec![0.0; rows * d];
        for (k, (low, high)) in columns.iter().enumerate() {
            for t in 0..rows {
                lower[t * d + k] = low[t];
                upper[t * d + k] = high[t];
            }
        }
        Envelope { lower, upper, d }
    }

    /// Euclidean distance from `x` to the envelope's box at row `t`.
    #[inline]
    pub(crate) fn distance(&self, x: &[f64], t: usize) -> f64 {
        let range = t * self.d..(t + 1) * self.d;
        let (lo, hi) = (&self.lower[range.clone()], &self.upper[range]);
        let mut sum = 0.0;
        for ((&v, &l), &h) in x.iter().zip(lo).zip(hi) {
            let e = if v < l {
                l - v
            } else if v > h {
                v - h
            } else {
                0.0
            };
            sum += e * e;
        }
        sum.sqrt()
    }
}

/// The extreme of `column` over every window `t − r ..= t + r` (clipped): a monotone queue, where
/// `better(u, v)` keeps `u` ahead of `v` (`u <= v`: the minimum; `u >= v`: the maximum).
fn sliding_extreme(column: &[f64], r: usize, better: impl Fn(f64, f64) -> bool) -> Vec<f64> {
    let rows = column.len();
    let mut out = Vec::with_capacity(rows);
    let mut queue = std::collections::VecDeque::with_capacity(2 * r + 2);
    let mut next = 0;
    for t in 0..rows {
        while next < rows && next <= t + r {
            while queue
                .back()
                .is_some_and(|&b: &usize| better(column[next], column[b]))
            {
                queue.pop_back();
            }
            queue.push_back(next);
            next += 1;
        }
        while queue.front().is_some_and(|&f| f + r < t) {
            queue.pop_front();
        }
        out.push(column[queue[0]]);
    }
    out
}

/// Euclidean distance of two frames.
#[inline]
pub(crate) fn frame_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(u, v)| (u - v) * (u - v))
        .sum::<f64>()
        .sqrt()
}

/// The query, the long series (both contiguous, one frame per row) and the two envelopes the bounds read.
pub(crate) struct Bounds<'a> {
    query: &'a [f64],
    long: &'a [f64],
    d: usize,
    n: usize,
    m: usize,
    r: usize,
    long_envelope: Envelope,
    query_envelope: Envelope,
}

impl<'a> Bounds<'a> {
    /// Bounds for a query of `n` frames and a long series of `m` frames (row-major, `d` features), band `r`.
    pub(crate) fn new(
        query: &'a [f64],
        long: &'a [f64],
        d: usize,
        r: usize,
        query_view: ArrayView2<f64>,
        long_view: ArrayView2<f64>,
    ) -> Bounds<'a> {
        Bounds {
            query,
            long,
            d,
            n: query.len() / d,
            m: long.len() / d,
            r,
            long_envelope: Envelope::new(long_view, r),
            query_envelope: Envelope::new(query_view, r),
        }
    }

    fn q(&self, i: usize) -> &[f64] {
        &self.query[i * self.d..(i + 1) * self.d]
    }

    fn y(&self, j: usize) -> &[f64] {
        &self.long[j * self.d..(j + 1) * self.d]
    }

    /// LB_Kim of the candidate starting at `s`: the forced first cell `(0, s)` plus the last row's best
    /// possible cell (the query's last frame against the envelope around `s + n − 1`).
    pub(crate) fn kim(&self, s: usize) -> f64 {
        let first = frame_distance(self.q(0), self.y(s));
        if self.n == 1 {
            return first;
        }
        let last = (s + self.n - 1).min(self.m - 1);
        first + self.long_envelope.distance(self.q(self.n - 1), last)
    }

    /// LB_Keogh (query rows against the long series' envelope) of the candidate at `s`, the first row by its
    /// forced cell; stops early once above `limit` (the partial sum is returned).
    pub(crate) fn keogh(&self, s: usize, limit: f64) -> f64 {
        let mut sum = frame_distance(self.q(0), self.y(s));
        for i in 1..self.n {
            if sum > limit {
                return sum;
            }
            sum += self
                .long_envelope
                .distance(self.q(i), (s + i).min(self.m - 1));
        }
        sum
    }

    /// LB_Keogh over a sample of the rows (the first by its forced cell, then every `stride`-th row against
    /// the long series' envelope): a lower bound too (the terms left out are ≥ 0) at `1 / stride` of the
    /// work, which orders the candidates for the seeds and drops the clearly worse ones.
    pub(crate) fn keogh_sampled(&self, s: usize, stride: usize) -> f64 {
        let mut sum = frame_distance(self.q(0), self.y(s));
        for i in (stride..self.n).step_by(stride.max(1)) {
            sum += self
                .long_envelope
                .distance(self.q(i), (s + i).min(self.m - 1));
        }
        sum
    }

    /// The cumulative bound of the candidate at `s` (the UCR suite's early abandoning): `rest[i]` is the
    /// sum of the LB_Keogh terms of rows `i + 1 .. n`, at most what any path adds after it leaves row `i`
    /// (it visits every later row in the band, each cell at least its box distance); `rest[n − 1] = 0`.
    pub(crate) fn keogh_rest(&self, s: usize) -> Vec<f64> {
        let mut rest = vec![0.0; self.n];
        for i in (0..self.n - 1).rev() {
            rest[i] = rest[i + 1]
                + self
                    .long_envelope
                    .distance(self.q(i + 1), (s + i + 1).min(self.m - 1));
        }
        rest
    }

    /// The reverse LB_Keogh of the candidate at `s`: every column `s + t` the path must visit (`t ≤ n − 1 −
    /// r`, as the path ends at a column `≥ s + n − 1 − r`) against the query's envelope around row `t`, the
    /// first column by its forced cell; stops early once above `limit`.
    pub(crate) fn keogh_reverse(&self, s: usize, limit: f64) -> f64 {
        let mut sum = frame_distance(self.q(0), self.y(s));
        let columns = (self.n - 1).saturating_sub(self.r).min(self.m - 1 - s);
        for t in 1..=columns {
            if sum > limit {
                return sum;
            }
            sum += self.query_envelope.distance(self.y(s + t), t);
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn the_envelope_is_the_windowed_minimum_and_maximum() {
        let a = Array2::from_shape_fn((37, 2), |(i, k)| {
            ((i * 7 + k * 3) % 11) as f64 - (i % 5) as f64
        });
        for r in [0, 1, 3, 40] {
            let env = Envelope::new(a.view(), r);
            for t in 0..37usize {
                let (lo, hi) = (t.saturating_sub(r), (t + r).min(36));
                for k in 0..2 {
                    let w = a.column(k);
                    let window = (lo..=hi).map(|j| w[j]);
                    let min = window.clone().fold(f64::INFINITY, f64::min);
                    let max = window.fold(f64::NEG_INFINITY, f64::max);
                    assert_eq!(
                        (env.lower[t * 2 + k], env.upper[t * 2 + k]),
                        (min, max),
                        "r={r} t={t}"
                    );
                }
            }
        }
    }
}
