//! Exact windowed dynamic time warping: one dynamic programme for every step rule.
//!
//! [`dtw`] aligns `x` (n × d) with `y` (m × d) under the local distance δ(i, j) = ‖x_i − y_j‖ (Euclidean),
//! inside a [`Window`] and under a [`StepRule`] ([`dtw_with_metric`] takes the squared distance
//! ‖x_i − y_j‖² instead, see [`Metric`]):
//!
//! * [`StepRule::Symmetric`] — classic DTW;
//! * [`StepRule::SlopeWeight`] — non-diagonal steps weighted by `k` in [`SlopeMode::Local`] or
//!   [`SlopeMode::Accumulated`] (the paper's literal) mode;
//! * [`StepRule::MaxRun`] — at most `L` consecutive horizontal or vertical steps, solved **exactly** by a
//!   state-augmented programme (module `max_run`);
//! * [`StepRule::Jump`] — repetition-aware JumpDTW: at the second series' cycle boundaries the path may jump
//!   to the start of any cycle, skipping or repeating whole cycles (module `jump`).
//!
//! # Memory
//! The programme keeps rolling cost rows only and one traceback code per window cell, stored row after row;
//! it never allocates an n × m f64 matrix. For the full 7000 × 7000 matrix with its path: 49 MB of direction
//! bytes (symmetric, slope rules and `max_run ≤ 7`) plus about 0.8 MB (1.2 MB for `max_run ≤ 4`) of rows and
//! copies of the inputs — about 50 MB peak. A band of radius r needs about n·(2r + 1) bytes. The estimate is
//! checked against a memory budget before anything is allocated ([`dtw_with`], [`crate::control`]; 1 GiB by
//! default), and the buffers are allocated fallibly.
//!
//! # Low memory
//! When the codes of every cell do not fit the budget, the same exact programme runs by **checkpointed
//! recomputation** (module `checkpoint`): a forward pass of costs only saves the rolling state every `K`
//! rows; the traceback then recomputes one segment of `K` rows at a time from its checkpoint, bottom to top,
//! keeping its codes only up to the column where the path enters it, and traces through it. Every cell is
//! computed by the same operations in the same order as in the full-matrix programme, so **the path (ties
//! included) and the cost bits are identical**, for every step rule. Memory is about `2·m·√(8n)` bytes with
//! one checkpoint level (180 MB at 100 000 × 100 000), about `3·m·(64n)^(1/3)` with two (56 MB), at most
//! three levels; the plan with the fewest levels that fits the budget is taken. Time: one forward pass plus
//! one pass per level over the part of the matrix left of the path: measured 0.8–2.1× the full-matrix
//! programme's time per cell (which writes a code per cell to memory; the ratio is lowest on wide rows). This was chosen over a Hirschberg split (forward and backward passes, as linmdtw): a backward
//! pass sums the costs in another order, so among equal-cost paths it cannot promise the full-matrix
//! programme's choice (nor its cost bits), and the accumulated slope rule and the state-augmented `max_run`
//! programme have no simple reversed recurrence. When even the smallest plan does not fit,
//! [`StylewarpError::MemoryLimit`] names both needs (full matrix and low memory).
//!
//! # Example
//! ```
//! use ndarray::array;
//! use stylewarp::{dtw, RunLimits, StepRule, Window};
//!
//! let x = array![[0.0], [1.0], [2.0], [3.0]];
//! let y = array![[0.0], [0.0], [0.0], [1.0], [2.0], [3.0]];
//! let classic = dtw(x.view(), y.view(), &Window::full(4, 6).unwrap(), &StepRule::Symmetric).unwrap();
//! assert_eq!(classic.cost, 0.0);
//! assert_eq!(classic.path[..3], [(0, 0), (0, 1), (0, 2)]);
//!
//! // At most one hold in a row: the two extra zeros must be absorbed elsewhere.
//! let rule = StepRule::MaxRun(RunLimits::uniform(1, 4, 6));
//! let limited = dtw(x.view(), y.view(), &Window::full(4, 6).unwrap(), &rule).unwrap();
//! assert!(limited.cost > 0.0);
//! ```

mod checkpoint;
mod distance;
mod jump;
mod kept;
pub(crate) mod kernel;
mod lanes;
mod max_run;
mod rule;
mod skew;
mod slope;

use ndarray::ArrayView2;

pub use distance::Metric;
pub use rule::{JumpRule, RunLimits, SlopeMode, StepRule};

use distance::LocalCost;

use crate::control::{sat_mul, RunControl};
use crate::error::human_bytes;
use crate::window::Window;
use crate::{Result, StylewarpError};
use jump::JumpRows;
pub(crate) use kernel::serially;
use kernel::{run_below, run_below_rest, Recurrence, Solution};
use max_run::MaxRunRows;
use slope::{AccumulatedSlope, LocalSlope, SlopeRows, Symmetric};

/// The result of an alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// The warping path `(i, j)`, from `(0, 0)` to `(n−1, m−1)`, steps (1,0), (0,1), (1,1) (and, under
    /// [`StepRule::Jump`], jumps `(i−1, cycle end) → (i, cycle start)`).
    pub path: Vec<(usize, usize)>,
    /// The DP objective at the end cell: the sum of the local costs along the path (under
    /// [`Metric::SqEuclidean`] the sum of squared distances), for weighted rules including the weights.
    pub cost: f64,
    /// The plain sum of Euclidean distances ‖x_i − y_j‖ along the path, whatever the [`Metric`] (equal to
    /// `cost` for unweighted rules under [`Metric::Euclidean`]).
    pub distance: f64,
}

impl Alignment {
    /// Longest run of consecutive identical non-diagonal steps (a hold or a skip); 0 for a pure diagonal.
    ///
    /// ```
    /// let a = stylewarp::Alignment { path: vec![(0, 0), (1, 0), (2, 0), (2, 1), (3, 2)], cost: 0.0, distance: 0.0 };
    /// assert_eq!(a.longest_run(), 2);
    /// ```
    pub fn longest_run(&self) -> usize {
        self.statistics().longest_run()
    }

    /// Step counts, longest hold and longest skip of the path ([`crate::path::PathStatistics`]).
    pub fn statistics(&self) -> crate::path::PathStatistics {
        crate::path::PathStatistics::of(&self.path)
    }
}

/// Aligns `x` (n × d) with `y` (m × d) inside `window` under `rule`; see the [module docs](self).
///
/// Errors: empty or non-finite input, differing feature dimensions, a window that is not `n × m`, a slope
/// weight that is not a finite number ≥ 1, run limits of the wrong length, and [`StylewarpError::Infeasible`]
/// when the `max_run` limits admit no path inside the window (the message says what to change). Runs under
/// [`RunControl::default`] (1 GiB budget): a window whose traceback does not fit runs in low memory, and one
/// for which even that does not fit is [`StylewarpError::MemoryLimit`]; see [`dtw_with`].
pub fn dtw(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    rule: &StepRule,
) -> Result<Alignment> {
    dtw_with(x, y, window, rule, &RunControl::default())
}

/// [`dtw`] under a memory budget and a cancel flag (see [`crate::control`]).
///
/// Before allocating, the bytes of the traceback codes (one per window cell: 1 byte for the one-state rules
/// and `max_run ≤ 7`, 2, 4 or 8 beyond), the rolling rows and the copies of the inputs are estimated; above
/// `control.memory_limit` the low-memory programme runs instead (the same path and cost; see the
/// [module docs](self#low-memory)), and when even that does not fit the call returns
/// [`StylewarpError::MemoryLimit`] at once. The cancel flag is read between strips of rows of every pass
/// ([`StylewarpError::Interrupted`]).
///
/// Inputs whose magnitudes would overflow (or underflow) the squared distances or the accumulated cost are
/// scaled by a power of two before the programme and the cost rescaled after it (exact for normal numbers);
/// a cost beyond the f64 range is [`StylewarpError::Overflow`], never inf or NaN.
pub fn dtw_with(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    rule: &StepRule,
    control: &RunControl,
) -> Result<Alignment> {
    dtw_with_metric(x, y, window, rule, Metric::Euclidean, control)
}

/// [`dtw_with`] under a given local cost [`Metric`]; `dtw_with` is this with [`Metric::Euclidean`].
///
/// Every step rule, window, open end, the memory budget (with its low-memory programme) and the parallel
/// programme work alike for both metrics. Under [`Metric::SqEuclidean`] the local cost is ‖x_i − y_j‖² and
/// [`Alignment::cost`] the sum of squared distances along the path: classic DTW over the full matrix then
/// gives tslearn's `dtw_path` (its path, and its distance squared: tslearn returns the square root).
/// [`Alignment::distance`] stays the sum of Euclidean distances along the path. A jump penalty
/// ([`StepRule::Jump`]) is in the units of the cost (squared distances).
///
/// Among equal-cost predecessors the path takes the diagonal, then the vertical step `(i−1, j)`, then the
/// horizontal one `(i, j−1)` — the order of tslearn's traceback. The comparisons are made on the candidate
/// costs `γ + δ` as the programme forms them, tslearn's on the accumulated costs `γ` of the neighbours: the
/// two differ only where neighbours differing by less than a rounding of `γ + δ` make equal sums (never on
/// inputs whose costs are computed exactly, e.g. small integers); the cost is the same either way.
///
/// ```
/// use ndarray::array;
/// use stylewarp::{dtw_with_metric, Metric, RunControl, StepRule, Window};
///
/// let x = array![[0.0], [1.0], [3.0]];
/// let y = array![[0.0], [3.0]];
/// let window = Window::full(3, 2).unwrap();
/// let run = |metric| {
///     dtw_with_metric(x.view(), y.view(), &window, &StepRule::Symmetric, metric, &RunControl::default())
///         .unwrap()
/// };
/// let (euclidean, squared) = (run(Metric::Euclidean), run(Metric::SqEuclidean));
/// // 1 goes with 0 (distance 1) or with 3 (distance 2): a cost of 1 or 1² = 1 against 2 or 2² = 4.
/// assert_eq!(euclidean.path, squared.path);
/// assert_eq!((euclidean.cost, squared.cost), (1.0, 1.0));
/// assert_eq!(squared.distance, 1.0);
/// ```
pub fn dtw_with_metric(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    rule: &StepRule,
    metric: Metric,
    control: &RunControl,
) -> Result<Alignment> {
    solve_rule(
        x,
        y,
        window,
        rule,
        metric,
        (f64::INFINITY, &[]),
        control,
        None,
    )?
    .ok_or_else(|| infeasible(window, rule))
}

/// [`dtw_with`] with early abandoning: `Ok(None)` as soon as the cost is certain to exceed `limit` (every
/// cell of a row costs more; costs never decrease along a path), and when no path fits the window. The
/// subsequence search's exact check of a candidate.
///
/// `rest[i]` (empty: none) is a lower bound of the cost any path adds after row `i` in the inputs' units
/// (for the search, the suffix sums of the candidate's LB_Keogh terms): the programme is then abandoned as
/// soon as a row's cheapest cell plus `rest` of that row exceeds `limit`.
pub(crate) fn dtw_below(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    rule: &StepRule,
    (limit, rest): (f64, &[f64]),
    control: &RunControl,
) -> Result<Option<Alignment>> {
    solve_rule(
        x,
        y,
        window,
        rule,
        Metric::Euclidean,
        (limit, rest),
        control,
        None,
    )
}

/// [`dtw_with_metric`] with the low-memory programme forced to run with the checkpoint `strides` whatever
/// the budget (the tests' way to exercise every depth).
#[cfg(test)]
fn align(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    (rule, metric): (&StepRule, Metric),
    control: &RunControl,
    strides: Option<&[usize]>,
) -> Result<Alignment> {
    solve_rule(
        x,
        y,
        window,
        rule,
        metric,
        (f64::INFINITY, &[]),
        control,
        strides,
    )?
    .ok_or_else(|| infeasible(window, rule))
}

/// [`dtw_below`] under any metric, the low-memory programme's strides optionally forced (see [`align`]).
#[allow(clippy::too_many_arguments)]
fn solve_rule(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    window: &Window,
    rule: &StepRule,
    metric: Metric,
    (limit, rest): (f64, &[f64]),
    control: &RunControl,
    strides: Option<&[usize]>,
) -> Result<Option<Alignment>> {
    check_series(x, "x")?;
    check_series(y, "y")?;
    let ((n, d), (m, dy)) = (x.dim(), y.dim());
    if d != dy {
        return Err(StylewarpError::ShapeMismatch(format!(
            "x has {d} features per frame but y has {dy}; both series must live in the same feature space"
        )));
    }
    if window.n_rows() != n || window.n_cols() != m {
        return Err(StylewarpError::ShapeMismatch(format!(
            "the window covers {} × {} cells but x has {n} frames and y has {m}; build it for {n} × {m}",
            window.n_rows(),
            window.n_cols()
        )));
    }
    rule.validate(n, m)?;
    control.check()?;
    let cost = LocalCost {
        metric,
        scale: overflow_scale(x, y),
    };
    let width = widest_row(window);
    let plan = |code_bytes: usize, row_bytes: usize, state_values: usize, strip: usize| {
        let footprint = checkpoint::Footprint {
            rows: n,
            state_row: sat_mul(8, state_values),
            code_row: sat_mul(code_bytes, width),
            strip,
        };
        match strides {
            Some(strides) => Ok(Memory::Low(checkpoint::Plan::with_strides(
                footprint, strides,
            ))),
            None => memory_plan(window, d, control, (code_bytes, row_bytes), footprint),
        }
    };
    // Rolling rows of the one-state rules; a programme large enough for a wavefront may have one set per
    // pool thread plus the ring of rows they hand on.
    let one_set = sat_mul(8, m.saturating_add(64).saturating_mul(3));
    let slope_rows = if window.n_cells() >= kernel::PARALLEL_CELLS {
        // Per worker its rows and (in a low-memory pass) a strip of scratch codes, and the ring.
        let workers = rayon::current_num_threads().max(1);
        let strip = sat_mul(<SlopeRows<Symmetric> as Recurrence>::STRIP, width);
        one_set
            .saturating_add(strip)
            .saturating_mul(workers)
            .saturating_add(sat_mul(8, m.saturating_add(16)).saturating_mul(workers + 1))
    } else {
        one_set
    };
    let limit = cost.scaled(limit);
    let rest: Vec<f64> = rest.iter().map(|&b| cost.scaled(b)).collect();
    let rest = rest.as_slice();
    let slope_plan = || {
        plan(
            1,
            slope_rows,
            width,
            <SlopeRows<Symmetric> as Recurrence>::STRIP,
        )
    };
    let solution = match rule {
        StepRule::Symmetric => {
            let memory = slope_plan()?;
            let mut rows = SlopeRows::new(Symmetric, m)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )?
        }
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Local,
        } => {
            let memory = slope_plan()?;
            let mut rows = SlopeRows::new(LocalSlope { k: *k }, m)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )?
        }
        StepRule::SlopeWeight {
            k,
            mode: SlopeMode::Accumulated,
        } => {
            let memory = slope_plan()?;
            let mut rows = SlopeRows::new(AccumulatedSlope { k: *k }, m)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )?
        }
        StepRule::MaxRun(limits) => {
            let plan = |code_bytes, row_bytes, v_max| {
                let values =
                    MaxRunRows::<u8>::state_values(width, MaxRunRows::<u8>::vertical_rows(v_max));
                plan(
                    code_bytes,
                    row_bytes,
                    values,
                    <MaxRunRows<u8> as Recurrence>::STRIP,
                )
            };
            run_max_run(x, y, cost, window, limits, control, plan, (limit, rest))?
        }
        StepRule::Jump(jump) => {
            // Jumps reach back across columns, so the checkpointed programme's column cut does not apply.
            control.reserve(
                common_bytes(window, d, 1).saturating_add(jump.row_bytes(n, m)),
                || {
                    format!(
                        "repetition-aware DTW over {n} × {m} frames ({} window cells; its jumps go back \
                         across columns, so it has no low-memory form: shorten the takes or raise the limit)",
                        window.n_cells()
                    )
                },
            )?;
            let mut rows = JumpRows::new(jump, window, cost.scaled(jump.penalty))?;
            run_below(x, y, cost, window, &mut rows, control, limit)?
        }
    };
    match solution {
        Some(Solution {
            path,
            cost: total,
            distance,
        }) => rescale(
            Alignment {
                path,
                cost: total,
                distance,
            },
            cost,
        )
        .map(Some),
        None => Ok(None),
    }
}

/// The power of two by which the inputs are multiplied before the programme: 1 unless their largest
/// magnitude is above 2^400 (squared distances and sums of them would overflow) or below 2^−400 (squares
/// would underflow), in which case it brings the largest magnitude to about 2^400 or 2^−400. Scaling by a
/// power of two is exact for normal numbers, so paths and (rescaled) costs are those of exact arithmetic.
pub(crate) fn overflow_scale(x: ArrayView2<f64>, y: ArrayView2<f64>) -> f64 {
    const BOUND: i32 = 400;
    // Only floor(log2(largest magnitude)) matters, and the upper 32 bits of |v| hold the exponent and the
    // leading mantissa bits, in the same order as |v| (inputs are finite; a NaN would rank above infinity
    // and end, like it, in no scaling): their maximum, an integer one that vectorises where a float
    // comparison chain does not, gives the same power of two. Only magnitudes below 2^-1042 (all in the
    // lower word) need the full scan.
    let high = |v: &f64| ((v.to_bits() >> 32) as i32) & i32::MAX;
    let largest_high = |a: ArrayView2<f64>| match a.as_slice_memory_order() {
        Some(values) => values.iter().map(high).fold(0, i32::max),
        None => a.iter().map(high).fold(0, i32::max),
    };
    let top = largest_high(x).max(largest_high(y));
    let max_abs = if top > 0 {
        f64::from_bits((top as u64) << 32)
    } else {
        x.iter()
            .chain(y.iter())
            .fold(0.0f64, |acc, v| if v.abs() > acc { v.abs() } else { acc })
    };
    if max_abs == 0.0 || !max_abs.is_finite() {
        return 1.0;
    }
    let exponent = max_abs.log2().floor() as i32;
    if exponent > BOUND {
        2f64.powi(BOUND - exponent)
    } else if exponent < -BOUND {
        2f64.powi(-BOUND - exponent)
    } else {
        1.0
    }
}

/// Runs `align` on `x` and `y` multiplied by their [`overflow_scale`] (on the inputs themselves when it is 1)
/// and undoes the scaling on the result: the multi-level aligners' guard against overflow in their own
/// arithmetic (coarsening, compensation) as well as in the programmes.
pub(crate) fn with_scaled_inputs(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    align: impl FnOnce(ArrayView2<f64>, ArrayView2<f64>) -> Result<Alignment>,
) -> Result<Alignment> {
    let scale = overflow_scale(x, y);
    if scale == 1.0 {
        return align(x, y);
    }
    let (xs, ys) = (x.mapv(|v| v * scale), y.mapv(|v| v * scale));
    let cost = LocalCost {
        metric: Metric::Euclidean,
        scale,
    };
    rescale(align(xs.view(), ys.view())?, cost)
}

/// Undoes [`overflow_scale`] on the cost ([`LocalCost::unscaled`]: divided by the scale, or by its square
/// for squared costs) and the Euclidean distance (divided by the scale) of `alignment`; a result beyond the
/// f64 range is [`StylewarpError::Overflow`].
fn rescale(mut alignment: Alignment, cost: LocalCost) -> Result<Alignment> {
    let scaled = (alignment.cost, alignment.distance);
    if cost.scale != 1.0 {
        alignment.cost = cost.unscaled(alignment.cost);
        alignment.distance /= cost.scale;
    }
    if !(alignment.cost.is_finite() && alignment.distance.is_finite()) {
        // The value in the scaled units and the power of two that undoes the scaling.
        let (value, power) = if alignment.cost.is_finite() {
            (scaled.1, 1)
        } else {
            (scaled.0, cost.cost_power())
        };
        return Err(StylewarpError::Overflow(format!(
            "the alignment cost ({value:e} × 2^{}) is beyond the largest f64 (1.8e308); divide both series \
             by a common factor (e.g. their largest magnitude) before aligning",
            -(cost.scale.log2() as i64) * i64::from(power)
        )));
    }
    Ok(alignment)
}

/// The low-memory programme aims at `1 / LOW_MEMORY_SHARE` of the budget (128 MiB of the default 1 GiB), so
/// that 100 000² frames run in about 60 MB (two checkpoint levels) rather than 190 MB (one level, about 1.3×
/// faster); see [`memory_plan`].
const LOW_MEMORY_SHARE: usize = 8;

/// How one programme runs within the memory budget.
enum Memory {
    /// One traceback code per window cell, traced back at the end ([`kernel::run`]).
    Full,
    /// Checkpointed recomputation ([`checkpoint`]), when the codes of every cell do not fit.
    Low(checkpoint::Plan),
}

/// The full-matrix programme if its bytes (`code_bytes` per window cell, `row_bytes` of rolling rows and the
/// [`common_bytes`]) fit in the budget, else the smallest-depth low-memory plan that fits; otherwise
/// [`StylewarpError::MemoryLimit`] naming both needs. Nothing is allocated.
fn memory_plan(
    window: &Window,
    d: usize,
    control: &RunControl,
    (code_bytes, row_bytes): (usize, usize),
    footprint: checkpoint::Footprint,
) -> Result<Memory> {
    let full = common_bytes(window, d, code_bytes).saturating_add(row_bytes);
    if full <= control.memory_limit {
        return Ok(Memory::Full);
    }
    let base = common_bytes(window, d, 0).saturating_add(row_bytes);
    let (n, m) = (window.n_rows(), window.n_cols());
    let budget = control.memory_limit.saturating_sub(base);
    // A programme too large for the budget is one where memory matters: its plan keeps to a
    // [`LOW_MEMORY_SHARE`] of the budget when some plan can (one more level costs about one more pass),
    // and only otherwise takes the whole budget.
    if let Ok(plan) = checkpoint::plan(footprint, budget / LOW_MEMORY_SHARE) {
        return Ok(Memory::Low(plan));
    }
    let smallest = match checkpoint::plan(footprint, budget) {
        Ok(plan) => return Ok(Memory::Low(plan)),
        Err(smallest) => smallest,
    };
    let cells = window.n_cells();
    let full_text = human_bytes(full);
    let (what, needed) = match smallest {
        Some(bytes) => (
            format!(
                "exact DTW with its path over {n} × {m} frames ({cells} window cells) in low memory \
                 (checkpointed recomputation; the full-matrix traceback would need {full_text})"
            ),
            bytes.saturating_add(base),
        ),
        None => (
            format!(
                "exact DTW with its path over {n} × {m} frames ({cells} window cells; a low-memory run \
                 cannot split only {n} rows)"
            ),
            full,
        ),
    };
    Err(StylewarpError::MemoryLimit {
        what,
        needed,
        limit: control.memory_limit,
    })
}

/// Runs `rec` as `memory` says: the full-matrix programme or the checkpointed one (the same solution);
/// `limit` and `rest` as in [`dtw_below`] (the checkpointed programme does not abandon early, but a cost above the
/// limit is `None` all the same).
#[allow(clippy::too_many_arguments)]
fn solve<R: Recurrence>(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    cost: LocalCost,
    window: &Window,
    rec: &mut R,
    memory: &Memory,
    control: &RunControl,
    (limit, rest): (f64, &[f64]),
) -> Result<Option<Solution>> {
    match memory {
        Memory::Full => run_below_rest(x, y, cost, window, rec, control, limit, rest),
        Memory::Low(plan) => Ok(checkpoint::run(x, y, cost, window, rec, plan, control)?
            .filter(|solution| solution.cost <= limit)),
    }
}

/// Cells of the window's widest row.
fn widest_row(window: &Window) -> usize {
    window
        .lo()
        .iter()
        .zip(window.hi())
        .map(|(l, h)| h + 1 - l)
        .max()
        .unwrap_or(1)
}

/// Bytes of everything a programme allocates besides the recurrence's rolling rows: the copies of the
/// inputs, the row offsets, one code of `code_bytes` per window cell, the path and a row of distances.
fn common_bytes(window: &Window, d: usize, code_bytes: usize) -> usize {
    let (n, m) = (window.n_rows(), window.n_cols());
    let series = sat_mul(
        8,
        n.saturating_add(m.saturating_mul(2))
            .saturating_add(32)
            .saturating_mul(d),
    );
    let cells = window
        .lo()
        .iter()
        .zip(window.hi())
        .fold(0usize, |acc, (l, h)| acc.saturating_add(h - l + 1));
    series
        .saturating_add(sat_mul(8, n.saturating_add(1)))
        .saturating_add(sat_mul(cells, code_bytes))
        .saturating_add(sat_mul(16, n.saturating_add(m)))
        .saturating_add(sat_mul(8, m))
}

/// Classic DTW over the full matrix: `dtw(x, y, &Window::full(n, m)?, &StepRule::Symmetric)`.
///
/// ```
/// use ndarray::array;
/// let a = stylewarp::dtw_full(array![[0.0], [2.0]].view(), array![[0.0], [1.0], [2.0]].view()).unwrap();
/// assert_eq!((a.cost, a.path.len()), (1.0, 3));
/// ```
pub fn dtw_full(x: ArrayView2<f64>, y: ArrayView2<f64>) -> Result<Alignment> {
    check_series(x, "x")?;
    check_series(y, "y")?;
    dtw(
        x,
        y,
        &Window::full(x.nrows(), y.nrows())?,
        &StepRule::Symmetric,
    )
}

/// DTW under `rule` inside the slanted band of the given radius (see [`Window::band`]).
///
/// ```
/// use ndarray::Array2;
/// let x = Array2::from_shape_fn((50, 2), |(i, k)| (i as f64 * 0.1 + k as f64).sin());
/// let y = Array2::from_shape_fn((60, 2), |(i, k)| (i as f64 * 0.085 + k as f64).sin());
/// let banded = stylewarp::dtw_band(x.view(), y.view(), 5, &stylewarp::StepRule::Symmetric).unwrap();
/// let full = stylewarp::dtw_full(x.view(), y.view()).unwrap();
/// assert!(banded.cost >= full.cost);
/// ```
pub fn dtw_band(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    radius: usize,
    rule: &StepRule,
) -> Result<Alignment> {
    check_series(x, "x")?;
    check_series(y, "y")?;
    dtw(x, y, &Window::band(x.nrows(), y.nrows(), radius)?, rule)
}

/// Rejects empty and non-finite series.
fn check_series(a: ArrayView2<f64>, what: &'static str) -> Result<()> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Err(StylewarpError::EmptyInput { what });
    }
    // A vectorisable pass first; the position is only searched for when something is not finite.
    if a.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Ok(());
    }
    match a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        Some(((row, col), _)) => Err(StylewarpError::NonFinite { what, row, col }),
        None => Ok(()),
    }
}

/// The `max_run` programme with the narrowest code type that holds its traceback codes; `plan(code bytes,
/// rolling-row bytes, largest vertical limit)` plans the memory before anything is allocated.
#[allow(clippy::too_many_arguments)]
fn run_max_run(
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    cost: LocalCost,
    window: &Window,
    limits: &RunLimits,
    control: &RunControl,
    plan: impl Fn(usize, usize, usize) -> Result<Memory>,
    (limit, rest): (f64, &[f64]),
) -> Result<Option<Solution>> {
    let (horizontal, vertical) = clamp_limits(window, limits);
    let h_max = horizontal.iter().copied().max().unwrap_or(0);
    let v_max = vertical.iter().copied().max().unwrap_or(0);
    let bits = MaxRunRows::<u8>::code_bits(h_max, v_max);
    let code_bytes = code_width(bits).ok_or_else(|| StylewarpError::InvalidParameter {
        name: "max_run",
        reason: format!(
            "runs of {h_max} columns and {v_max} rows inside this window need {bits}-bit traceback codes, \
             more than the 53 the engine supports; use a smaller max_run or a narrower window"
        ),
    })?;
    let memory = plan(
        code_bytes,
        MaxRunRows::<u8>::row_bytes(window, v_max, x.ncols()),
        v_max,
    )?;
    let (h, v) = (horizontal, vertical);
    match code_bytes {
        1 => {
            let mut rows = MaxRunRows::<u8>::new(h, v, window)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )
        }
        2 => {
            let mut rows = MaxRunRows::<u16>::new(h, v, window)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )
        }
        4 => {
            let mut rows = MaxRunRows::<u32>::new(h, v, window)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )
        }
        _ => {
            let mut rows = MaxRunRows::<u64>::new(h, v, window)?;
            solve(
                x,
                y,
                cost,
                window,
                &mut rows,
                &memory,
                control,
                (limit, rest),
            )
        }
    }
}

/// Bytes of a packed traceback code of `bits` bits (1, 2, 4 or 8); `None` beyond 53 bits (codes are
/// assembled exactly in f64 arithmetic).
pub(crate) fn code_width(bits: u32) -> Option<usize> {
    match bits {
        0..=8 => Some(1),
        9..=16 => Some(2),
        17..=32 => Some(4),
        33..=53 => Some(8),
        _ => None,
    }
}

/// The run limits clamped to what the window allows, which changes no result: a horizontal run inside row
/// `i` has at most `hi[i] − lo[i]` steps, a vertical run inside column `j` at most (rows of the window that
/// contain `j`) − 1 steps (a monotone window's rows containing `j` are consecutive).
fn clamp_limits(window: &Window, limits: &RunLimits) -> (Vec<usize>, Vec<usize>) {
    let (n, m) = (window.n_rows(), window.n_cols());
    let (lo, hi) = (window.lo(), window.hi());
    let horizontal = (0..n)
        .map(|i| limits.horizontal[i].min(hi[i] - lo[i]))
        .collect();
    // first[j] = the first row whose range reaches column j (hi ≥ j), last = the last row starting at or
    // before j (lo ≤ j); both are non-decreasing in j.
    let (mut first, mut last) = (0usize, 0usize);
    let vertical = (0..m)
        .map(|j| {
            while hi[first] < j {
                first += 1;
            }
            while last + 1 < n && lo[last + 1] <= j {
                last += 1;
            }
            limits.vertical[j].min(last - first)
        })
        .collect();
    (horizontal, vertical)
}

/// Explains why no path fits (only `max_run` rules can be infeasible inside a valid window).
fn infeasible(window: &Window, rule: &StepRule) -> StylewarpError {
    let (n, m) = (window.n_rows(), window.n_cols());
    let StepRule::MaxRun(limits) = rule else {
        // A valid window always holds a path under the one-state rules: an infinite end cost is an overflow
        // (the accumulated slope weight compounds along runs of non-diagonal steps).
        return StylewarpError::Overflow(format!(
            "the accumulated cost of every path to cell ({}, {}) exceeds the largest f64 (1.8e308); with the \
             accumulated slope weighting k^(run length) compounds: use slope_weight_mode=\"local\", a smaller \
             slope_weight, or a band",
            n - 1,
            m - 1
        ));
    };
    let uniform = limits
        .horizontal
        .iter()
        .chain(&limits.vertical)
        .all(|&l| l == limits.horizontal[0]);
    // Every row contributes at most Lh[i] horizontal steps plus one diagonal, every column likewise.
    let h_capacity: usize = limits.horizontal.iter().map(|&l| l.min(m)).sum::<usize>() + n;
    let v_capacity: usize = limits.vertical.iter().map(|&l| l.min(n)).sum::<usize>() + m;
    let (long, short, name_long) = if m > n { (m, n, "y") } else { (n, m, "x") };
    if uniform {
        let l = limits.horizontal[0];
        let needed = (long - short).div_ceil(short);
        if m > h_capacity || n > v_capacity {
            return StylewarpError::Infeasible(format!(
                "with max_run={l} a path covers at most {} frames of one series per frame of the other, but {name_long} \
                 has {long} frames against {short} (ratio {:.3}); use max_run ≥ {needed} or resample the series",
                l + 1,
                long as f64 / short as f64
            ));
        }
        return StylewarpError::Infeasible(format!(
            "the window is too narrow for max_run={l}: no path with at most {l} consecutive holds or skips fits \
             inside it; widen the band or window, or raise max_run"
        ));
    }
    if m > h_capacity || n > v_capacity {
        return StylewarpError::Infeasible(format!(
            "the per-row/per-column run limits allow at most {h_capacity} columns and {v_capacity} rows, but the \
             problem is {n} × {m}; raise the limits"
        ));
    }
    StylewarpError::Infeasible(
        "the per-row/per-column run limits admit no path inside the window; raise the limits where the path \
         must be steep or widen the window"
            .to_string(),
    )
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod open_end_tests;
