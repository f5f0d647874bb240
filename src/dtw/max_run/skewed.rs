//! The `max_run` programme on skewed strips of eight rows, for strips whose limits are small.
//!
//! The row passes of [`super::MaxRunRows`] vectorise along a row, so a narrow window (a multi-level
//! refinement, some 20–50 columns per row) spends most of its time on per-row set-up and loop remainders.
//! Here, as in the one-state rules' kernel (`slope.rs`), lane `g` of a strip carries row `g` and lags `g`
//! columns behind lane 0, so that every step computes one cell of each of the eight rows with vector
//! operations: a cell's upper neighbour is the previous step's value of the lane before (a lane shift), its
//! diagonal neighbour the upper neighbour of the step before, and its left neighbour the lane's own previous
//! value. The states of a cell are `D`, `H_1..H_N` and `V_1..V_N` with `N` = 2 or 4 fixed per strip (every
//! limit of the strip's rows and columns at most `N`; states above a cell's own limits are +inf, as in the
//! masked row passes). Each state is formed by the same addition as in the recursion and the minima break
//! ties the same way (D first, then the lowest `r`; the non-V minimum when both are equal), so costs and codes
//! are bit for bit those of the row passes, and the two kinds of strip can follow each other: both leave the
//! same overall and non-V minima and the same `V_r` for every `r` up to the column's limit (the only ones a
//! later row reads; `V` rows above a strip's `N` keep older values).
//!
//! The strip reads the row above from [`RunStrip::above`] and leaves its last row in
//! [`RunStrip::below`] (per state, by column, see [`Edge`]); the codes of step `t` are in
//! [`RunStrip::codes`]`[t]`, lane `g` at index `g` (a strip runs only where codes fit in 31 bits).

use super::super::distance::{with_local_cost, SeriesPair};
use super::super::kernel::RowSpan;
#[cfg(target_arch = "x86_64")]
use super::super::lanes::{Avx2, Avx512};
use super::super::lanes::{Backend, Portable, Simd};
use super::super::skew;
use crate::control::{try_vec, try_with_capacity};
use crate::Result;

/// Rows of a strip (lanes).
pub(super) const ROWS: usize = skew::ROWS;

/// The most states of each kind a strip computes.
pub(super) const MAX_STATES: usize = 4;

/// Rows of an [`Edge`]: the overall minimum, the non-V minimum and `V_1..V_MAX_STATES`.
const EDGE_ROWS: usize = MAX_STATES + 2;

/// One row's states along a strip, state-major: state `k` (0 = overall minimum, 1 = non-V minimum, `1 + r` =
/// `V_r`) of position `p` at `k · stride + p`.
pub(super) struct Edge {
    values: Vec<f64>,
    stride: usize,
}

impl Edge {
    fn new(stride: usize) -> Result<Edge> {
        let len = stride.saturating_mul(EDGE_ROWS);
        Ok(Edge {
            values: try_vec(len, f64::INFINITY, "a row of a max_run strip's states")?,
            stride,
        })
    }

    /// State `k`'s positions.
    pub(super) fn state(&self, k: usize) -> &[f64] {
        &self.values[k * self.stride..(k + 1) * self.stride]
    }

    /// State `k`'s positions, to write.
    pub(super) fn state_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.values[k * self.stride..(k + 1) * self.stride]
    }
}

/// The overall-minimum state of an [`Edge`].
pub(super) const ALL: usize = 0;
/// The non-V-minimum state of an [`Edge`].
pub(super) const NON_V: usize = 1;
/// State `V_r` (`r ≥ 1`) of an [`Edge`].
pub(super) const fn vertical(r: usize) -> usize {
    1 + r
}

/// What one strip needs besides the buffers of [`RunStrip`].
pub(super) struct Sweep<'a> {
    /// The strip's rows (at most [`ROWS`]), in the last lanes.
    pub spans: &'a [RowSpan],
    pub pair: &'a SeriesPair,
    /// Per lane: the horizontal limit of its row.
    pub horizontal: [f64; ROWS],
    /// Steps of the strip: its column range plus `ROWS − 1`.
    pub steps: usize,
    /// Whether some limit of the strip's rows or columns may be below its number of states (else no state is
    /// ever masked, and the masks are skipped; strips of 4 states always mask).
    pub limited: bool,
    /// Where `b` and the overall bit go in a packed code (`2^bits_a`, `2^(bits_a + bits_b)`).
    pub scale_b: f64,
    pub scale_flag: f64,
}

/// The buffers of the skewed strips of one programme, sized for its widest strip.
pub(super) struct RunStrip {
    backend: Backend,
    /// Most steps of a strip.
    capacity: usize,
    /// The row above the strip: position `p` is column `base − 1 + p` (`base` = the strip's first column).
    pub above: Edge,
    /// The strip's last row: position `t` is the column its lane computes at step `t`, `base + t − 7`.
    pub below: Edge,
    /// Per step, per lane: the cell's packed code (below 2^31).
    pub codes: Vec<[u32; ROWS]>,
    /// Vertical limits, reversed: position `p` holds the limit of column `base + steps − 1 − p` (0 outside
    /// the strip's columns), so that one step's lanes read consecutive values.
    pub vertical: Vec<f64>,
    /// Features of the strip's rows, lane-wise ([`SeriesPair::lane_features`]).
    xl: Vec<[f64; ROWS]>,
}

impl RunStrip {
    /// Buffers for strips of up to `capacity` steps on `backend`, [`RunStrip::bytes`] bytes.
    pub(super) fn new(capacity: usize, backend: Backend) -> Result<RunStrip> {
        // The dispatch on the backend runs its instructions: it must be one this CPU has.
        assert!(
            Backend::available().contains(&backend),
            "{backend:?} is not available on this CPU"
        );
        let mut codes = try_with_capacity(capacity, "the codes of a max_run strip")?;
        codes.resize(capacity, [0; ROWS]);
        Ok(RunStrip {
            backend,
            capacity,
            above: Edge::new(capacity + 1)?,
            below: Edge::new(capacity + 1)?,
            codes,
            vertical: try_vec(capacity + ROWS, 0.0, "the column limits of a max_run strip")?,
            xl: Vec::new(),
        })
    }

    /// Bytes of the buffers of [`RunStrip::new`] and of the lane-wise features of `d`-dimensional frames
    /// (saturated): per step the two edges (`EDGE_ROWS` f64 each), the codes (8 u32) and a column limit.
    pub(super) fn bytes(capacity: usize, d: usize) -> usize {
        let per_step = 8 * (2 * EDGE_ROWS + 1) + 4 * ROWS;
        capacity
            .saturating_add(ROWS)
            .saturating_mul(per_step)
            .saturating_add(d.saturating_mul(8 * ROWS))
    }

    /// Most steps of a strip.
    pub(super) fn capacity(&self) -> usize {
        self.capacity
    }

    /// Runs one strip with `n_states` (2 or [`MAX_STATES`]) states of each kind, reading [`RunStrip::above`]
    /// and [`RunStrip::vertical`] (filled by the caller for this strip), writing [`RunStrip::below`] and
    /// [`RunStrip::codes`].
    pub(super) fn run(&mut self, sweep: &Sweep, n_states: usize) {
        debug_assert!(sweep.steps <= self.capacity && (n_states == 2 || n_states == MAX_STATES));
        let mut xl = std::mem::take(&mut self.xl);
        sweep.pair.lane_features(sweep.spans, &mut xl);
        with_local_cost!(sweep.pair, D, SQ => {
            match (n_states, sweep.limited) {
                (2, false) => self.sweep_on_backend::<2, false, D, SQ>(sweep, &xl),
                (2, true) => self.sweep_on_backend::<2, true, D, SQ>(sweep, &xl),
                _ => self.sweep_on_backend::<MAX_STATES, true, D, SQ>(sweep, &xl),
            }
        });
        self.xl = xl;
    }

    /// The strip on this programme's backend. Every combination of constants is a function of its own (the
    /// target-feature wrappers are generic), so that no stack frame holds them all: in a debug build, where
    /// nothing is optimised away, one frame for all of them would overflow a thread's stack.
    fn sweep_on_backend<const N: usize, const LIMITED: bool, const D: usize, const SQ: bool>(
        &mut self,
        sweep: &Sweep,
        xl: &[[f64; ROWS]],
    ) {
        match self.backend {
            // SAFETY: a `Backend` other than `Portable` is only produced once the CPU was found to have
            // its instructions (`Backend::available`), and `self.backend` is one of those.
            #[cfg(target_arch = "x86_64")]
            Backend::Avx512 => unsafe { self.sweep_avx512::<N, LIMITED, D, SQ>(sweep, xl) },
            // SAFETY: as above, for AVX2.
            #[cfg(target_arch = "x86_64")]
            Backend::Avx2 => unsafe { self.sweep_avx2::<N, LIMITED, D, SQ>(sweep, xl) },
            Backend::Portable => self.sweep::<Portable, 2, N, LIMITED, D, SQ>(sweep, xl),
        }
    }

    /// [`RunStrip::sweep`] compiled with AVX2 enabled, on the AVX2 backend.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sweep_avx2<const N: usize, const LIMITED: bool, const D: usize, const SQ: bool>(
        &mut self,
        sweep: &Sweep,
        xl: &[[f64; ROWS]],
    ) {
        self.sweep::<Avx2, 2, N, LIMITED, D, SQ>(sweep, xl)
    }

    /// [`RunStrip::sweep`] compiled with AVX-512 F/VL/DQ enabled, on the AVX-512 backend.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, VL and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq")]
    unsafe fn sweep_avx512<const N: usize, const LIMITED: bool, const D: usize, const SQ: bool>(
        &mut self,
        sweep: &Sweep,
        xl: &[[f64; ROWS]],
    ) {
        self.sweep::<Avx512, 1, N, LIMITED, D, SQ>(sweep, xl)
    }

    /// The strip: steps where a lane lies outside its row (or carries no row) are masked, the others not.
    #[inline(always)]
    fn sweep<
        S: Simd,
        const NV: usize,
        const N: usize,
        const LIMITED: bool,
        const D: usize,
        const SQ: bool,
    >(
        &mut self,
        sweep: &Sweep,
        xl: &[[f64; ROWS]],
    ) {
        let inf = f64::INFINITY;
        let spans = sweep.spans;
        let phantom = ROWS - spans.len();
        let base = spans[0].lo;
        let steps = sweep.steps;
        let span_of = |g: usize| skew::lane_span(spans, g);
        let lane = |f: &dyn Fn(usize) -> f64| -> [S::V; NV] {
            let values: [f64; ROWS] = std::array::from_fn(f);
            std::array::from_fn(|v| S::load(&values[S::LANES * v..]))
        };
        let (inner_lo, inner_hi) = skew::unmasked_steps(spans, steps);
        // Lane 0 starts from column base − 1 of the row above: a phantom lane 0 passes it at step −1.
        let above = &self.above;
        let start = |k: usize| {
            let first = above.state(k)[0];
            lane(&|g| if g == 0 && phantom > 0 { first } else { inf })
        };
        let mut lanes = Lanes::<S, NV, N> {
            all: start(ALL),
            non_v: start(NON_V),
            non_h: [S::splat(inf); NV],
            horizontal: [[S::splat(inf); NV]; N],
            vertical: std::array::from_fn(|r| {
                if r + 1 < N {
                    start(vertical(r + 1))
                } else {
                    [S::splat(inf); NV]
                }
            }),
            upper_all: lane(&|g| if g == 0 { above.state(ALL)[0] } else { inf }),
        };
        let shape = Shape::<S, NV, N> {
            base,
            lo: lane(&|g| span_of(g).lo as f64),
            hi: lane(&|g| span_of(g).hi as f64),
            lag: lane(&|g| g as f64),
            phantom: std::array::from_fn(|v| S::mask(((1u32 << phantom) - 1) >> (S::LANES * v))),
            over_horizontal: std::array::from_fn(|r| {
                lane(&|g| sweep.horizontal[g]).map(|l| S::lt(l, S::splat((r + 1) as f64)))
            }),
            code_a: std::array::from_fn(|r| S::splat((r + 1) as f64)),
            code_b: std::array::from_fn(|r| S::splat((r + 1) as f64 * sweep.scale_b)),
            code_flag: S::splat(sweep.scale_flag),
        };
        let mut out = Out {
            below: &mut self.below,
            codes: &mut self.codes,
            above: &self.above,
            vertical: &self.vertical,
            steps,
            pair: sweep.pair,
            xl,
        };
        if phantom > 0 {
            lanes.steps::<true, true, LIMITED, D, SQ>(&shape, (0, steps), &mut out);
        } else {
            lanes.steps::<true, false, LIMITED, D, SQ>(&shape, (0, inner_lo), &mut out);
            lanes.steps::<false, false, LIMITED, D, SQ>(&shape, (inner_lo, inner_hi), &mut out);
            lanes.steps::<true, false, LIMITED, D, SQ>(&shape, (inner_hi, steps), &mut out);
        }
    }
}

/// The loop-carried states of a strip's lanes: each cell's value after the previous step (its left
/// neighbour's, for the next step).
#[derive(Clone, Copy)]
struct Lanes<S: Simd, const NV: usize, const N: usize> {
    all: [S::V; NV],
    non_v: [S::V; NV],
    non_h: [S::V; NV],
    /// `H_1..H_{N−1}` (`H_N` extends no state; its slot stays +inf).
    horizontal: [[S::V; NV]; N],
    /// `V_1..V_N`.
    vertical: [[S::V; NV]; N],
    /// The overall minima of the row above at the previous step's columns (this step's diagonal neighbours).
    upper_all: [S::V; NV],
}

/// What stays fixed along a strip.
struct Shape<S: Simd, const NV: usize, const N: usize> {
    base: usize,
    /// Per lane: first and last column of its row, and its lag `g`, as f64.
    lo: [S::V; NV],
    hi: [S::V; NV],
    lag: [S::V; NV],
    /// Per lane: whether it carries no row.
    phantom: [S::M; NV],
    /// Per state `H_{r+1}`, per lane: whether `r + 1` exceeds the row's horizontal limit.
    over_horizontal: [[S::M; NV]; N],
    /// `r + 1` and `(r + 1) · 2^bits_a` per state: the `a` and `b` parts of a packed code.
    code_a: [S::V; N],
    code_b: [S::V; N],
    /// `2^(bits_a + bits_b)`: the overall bit of a packed code.
    code_flag: S::V,
}

/// Where the steps read the row above and the limits, and write the last row and the codes.
struct Out<'a> {
    below: &'a mut Edge,
    codes: &'a mut [[u32; ROWS]],
    above: &'a Edge,
    vertical: &'a [f64],
    steps: usize,
    pair: &'a SeriesPair,
    xl: &'a [[f64; ROWS]],
}

/// The lanes moved up by one across the strip's vectors, `first` entering lane 0: each lane's value for the
/// lane after it (a plain function, not a closure, so that it inlines with the caller's target features).
#[inline(always)]
fn shifted<S: Simd, const NV: usize>(values: &[S::V; NV], first: f64) -> [S::V; NV] {
    let mut up = *values;
    up[0] = S::shift_in(values[0], first);
    for v in 1..NV {
        up[v] = S::shift_in(values[v], S::last(values[v - 1]));
    }
    up
}

impl<S: Simd, const NV: usize, const N: usize> Lanes<S, NV, N> {
    /// Steps `from..to`. With `OUTSIDE`, cells outside their row get δ = +inf, which makes every state of
    /// theirs +inf (as the row passes' masking does); with `PHANTOM` as well, phantom lanes pass the row above
    /// through; with `LIMITED`, states above a cell's limits are +inf. The loop uses no closures, which would
    /// not inherit the caller's target features.
    ///
    /// Each minimum is formed as `δ + min(sources)`, which equals `min(δ + source)` bit for bit (rounding is
    /// monotone), with the source that depends on the previous step last, so that the chain from one step to
    /// the next is one shift, one minimum and one addition. An argmin is the first state (D, then `r = 1, 2,
    /// …`) whose sum equals the minimum, which is the row passes' strict-`<` scan; the last state needs no
    /// comparison, as one of them is the minimum.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // `v` and `r` index several parallel arrays
    fn steps<
        const OUTSIDE: bool,
        const PHANTOM: bool,
        const LIMITED: bool,
        const D: usize,
        const SQ: bool,
    >(
        &mut self,
        shape: &Shape<S, NV, N>,
        (from, to): (usize, usize),
        out: &mut Out,
    ) {
        if from >= to {
            return;
        }
        let len = to - from;
        let inf = S::splat(f64::INFINITY);
        let zero = S::splat(0.0);
        // The row above at lane 0's column of each step (position t + 1), per state.
        let range = from + 1..to + 1;
        let above_all = &out.above.state(ALL)[range.clone()];
        let above_non_v = &out.above.state(NON_V)[range.clone()];
        let mut above_v: [&[f64]; N] = [above_all; N];
        for r in 0..N {
            above_v[r] = &out.above.state(vertical((r + 1).min(MAX_STATES)))[range.clone()];
        }
        // Lane g's column at step t is base + t − g: its limit sits at reversed position steps − 1 − t + g.
        let limits_row = &out.vertical[out.steps - to..out.steps - from + ROWS - 1];
        let codes = &mut out.codes[from..to];
        let (xl, pair) = (out.xl, out.pair);
        // The strip's last row, per state, at this range's steps.
        let mut below = out.below.values.chunks_exact_mut(out.below.stride);
        let mut next_row = || &mut below.next().expect("an edge has a row per state")[from..to];
        let (below_all, below_non_v) = (next_row(), next_row());
        let below_v: [&mut [f64]; N] = std::array::from_fn(|_| next_row());
        assert!(
            above_all.len() == len
                && above_non_v.len() == len
                && above_v.iter().all(|a| a.len() == len)
                && codes.len() == len
                && below_all.len() == len
                && below_non_v.len() == len
                && below_v.iter().all(|b| b.len() == len)
                && limits_row.len() == len + ROWS - 1
        );
        // The loop-carried vectors live in locals, not behind `self`, so that they stay in registers.
        let Lanes {
            mut all,
            non_v: mut carried_non_v,
            mut non_h,
            mut horizontal,
            vertical: mut carried_v,
            mut upper_all,
        } = *self;
        for s in 0..len {
            let t = from + s;
            let j = shape.base + t;
            // Checked at every step: hoisted out of this loop, as the one-state kernel's is, the check
            // measured no faster here (adaptive_dtw within 1–3 %, either way, in interleaved runs).
            pair.check_skewed::<D>(xl, j);
            // SAFETY: checked just above.
            let mut d = unsafe { pair.skewed::<S, NV, D, SQ>(xl, j) };
            if OUTSIDE {
                let column = S::splat(j as f64);
                for v in 0..NV {
                    let col = S::sub(column, shape.lag[v]);
                    let outside = S::or(S::lt(col, shape.lo[v]), S::lt(shape.hi[v], col));
                    d[v] = S::select(outside, inf, d[v]);
                }
            }
            // This step's upper neighbours: the previous step's values of the lane before.
            let up_all = shifted::<S, NV>(&all, above_all[s]);
            let up_non_v = shifted::<S, NV>(&carried_non_v, above_non_v[s]);
            // V_{r+1} extends V_r of the cell above; only V_1..V_{N−1} are read.
            let mut up_v = [[inf; NV]; N];
            for r in 0..N - 1 {
                up_v[r] = shifted::<S, NV>(&carried_v[r], above_v[r][s]);
            }
            let limit_at = len - 1 - s;
            for v in 0..NV {
                let delta = d[v];
                let diag = upper_all[v];
                // Sources of V_r and H_r, +inf above the cell's limits.
                let mut from_above = [inf; N];
                let mut from_left = [inf; N];
                let limits = if LIMITED {
                    S::load(&limits_row[limit_at + S::LANES * v..])
                } else {
                    zero
                };
                for r in 0..N {
                    let up = if r == 0 { up_non_v[v] } else { up_v[r - 1][v] };
                    let left = if r == 0 {
                        non_h[v]
                    } else {
                        horizontal[r - 1][v]
                    };
                    from_above[r] = up;
                    from_left[r] = left;
                    if LIMITED {
                        from_above[r] = S::select(S::lt(limits, shape.code_a[r]), inf, up);
                        from_left[r] = S::select(shape.over_horizontal[r][v], inf, left);
                    }
                }
                // The minima: sources known a step earlier first, the previous step's value last.
                let (mut early_h, mut early_v) = (diag, diag);
                for r in 1..N {
                    early_h = S::min(early_h, from_above[r]);
                    early_v = S::min(early_v, from_left[r]);
                }
                let cell_non_h = S::add(delta, S::min(early_h, from_above[0]));
                let cell_non_v = S::add(delta, S::min(early_v, from_left[0]));
                // The states, and which one is each minimum (the first whose sum equals it).
                let entry = S::add(delta, diag);
                let mut new_v = [inf; N];
                let mut new_h = [inf; N];
                let (mut a, mut b) = (shape.code_a[N - 1], shape.code_b[N - 1]);
                new_v[N - 1] = S::add(delta, from_above[N - 1]);
                for r in (0..N - 1).rev() {
                    new_v[r] = S::add(delta, from_above[r]);
                    new_h[r] = S::add(delta, from_left[r]);
                    b = S::select(S::le(new_v[r], cell_non_h), shape.code_b[r], b);
                    a = S::select(S::le(new_h[r], cell_non_v), shape.code_a[r], a);
                }
                b = S::select(S::le(entry, cell_non_h), zero, b);
                a = S::select(S::le(entry, cell_non_v), zero, a);
                let overall_is_non_h = S::lt(cell_non_h, cell_non_v);
                let mut cell_all = S::min(cell_non_h, cell_non_v);
                let flag = S::select(overall_is_non_h, shape.code_flag, zero);
                S::store_u32(S::add(S::add(a, b), flag), &mut codes[s][S::LANES * v..]);
                let mut cell_non_v = cell_non_v;
                if PHANTOM {
                    // A phantom lane is the row above, so the lane after it reads that row.
                    let phantom = shape.phantom[v];
                    cell_all = S::select(phantom, up_all[v], cell_all);
                    cell_non_v = S::select(phantom, up_non_v[v], cell_non_v);
                    for r in 0..N {
                        new_v[r] = S::select(phantom, up_v[r][v], new_v[r]);
                    }
                }
                all[v] = cell_all;
                carried_non_v[v] = cell_non_v;
                non_h[v] = cell_non_h;
                for r in 0..N {
                    carried_v[r][v] = new_v[r];
                }
                for r in 0..N - 1 {
                    horizontal[r][v] = new_h[r];
                }
            }
            upper_all = up_all;
            below_all[s] = S::last(all[NV - 1]);
            below_non_v[s] = S::last(carried_non_v[NV - 1]);
            for r in 0..N {
                below_v[r][s] = S::last(carried_v[r][NV - 1]);
            }
        }
        *self = Lanes {
            all,
            non_v: carried_non_v,
            non_h,
            horizontal,
            vertical: carried_v,
            upper_all,
        };
    }
}
