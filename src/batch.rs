//! Aligning many pairs at once, in parallel across pairs with rayon.

use ndarray::ArrayView2;
use rayon::prelude::*;

use crate::control::RunControl;
use crate::dtw::Alignment;
use crate::method::{Method, VelocityParams};
use crate::velocity_align::{align_series, series_alignment_of, VelocityMap};
use crate::{Result, StylewarpError};

/// Aligns every pair `(x, y)` of `pairs` with `method`, in parallel across pairs.
///
/// `threads = None` uses rayon's global pool (one thread per core), `Some(1)` runs serially on the calling
/// thread and `Some(k)` a local pool of `k` threads. Each pair is solved by the same deterministic code
/// whatever the thread count, so the results are identical for any `threads`. The outer `Result` fails only
/// for `threads = Some(0)` or when the pool cannot be built; each pair gets its own `Result`, so one bad pair
/// does not hide the others.
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::{align_batch, FastDtwParams, Method};
/// let a = Array2::from_shape_fn((80, 2), |(i, k)| (i as f64 * 0.1 + k as f64).sin());
/// let b = Array2::from_shape_fn((70, 2), |(i, k)| (i as f64 * 0.11 + k as f64).sin());
/// let pairs = vec![(a.view(), b.view()), (b.view(), a.view())];
/// let parallel = align_batch(&pairs, &Method::FastDtw(FastDtwParams { radius: 2 }), None).unwrap();
/// let serial = align_batch(&pairs, &Method::FastDtw(FastDtwParams { radius: 2 }), Some(1)).unwrap();
/// assert_eq!(parallel, serial);
/// ```
pub fn align_batch(
    pairs: &[(ArrayView2<f64>, ArrayView2<f64>)],
    method: &Method,
    threads: Option<usize>,
) -> Result<Vec<Result<Alignment>>> {
    align_batch_with(pairs, method, threads, &RunControl::default())
}

/// [`align_batch`] under a memory budget (per pair; pairs running in parallel each get it) and a cancel
/// flag (see [`crate::control`]). Once the flag is set the call returns `Err(Interrupted)` as a whole
/// (pairs not started are skipped, running ones stop within a strip of rows).
pub fn align_batch_with(
    pairs: &[(ArrayView2<f64>, ArrayView2<f64>)],
    method: &Method,
    threads: Option<usize>,
    control: &RunControl,
) -> Result<Vec<Result<Alignment>>> {
    let results = batch_results(pairs, method, threads, control)?;
    control.check()?;
    Ok(results)
}

/// Every pair's result, in order; a pair not started before the cancel flag was set is `Err(Interrupted)`.
fn batch_results(
    pairs: &[(ArrayView2<f64>, ArrayView2<f64>)],
    method: &Method,
    threads: Option<usize>,
    control: &RunControl,
) -> Result<Vec<Result<Alignment>>> {
    map_pairs(pairs, threads, control, |x, y| {
        method.align_with(x, y, control)
    })
}

/// The velocity method ([`crate::VelocityParams`]) on every pair of series, in parallel across pairs as
/// [`align_batch_with`]: each pair's [`Alignment`] (as [`Method::Velocity`] gives it) together with its
/// smoothed [`VelocityMap`], whose `time_map` is the timing the method reports (the alignment's path only
/// follows it). Each pair is `crate::velocity_align::align_series` of that pair, so the results are those
/// of one call per pair for any `threads`.
///
/// ```
/// use ndarray::Array2;
/// use stylewarp::batch::velocity_batch_with;
/// use stylewarp::control::RunControl;
/// use stylewarp::VelocityParams;
/// let a = Array2::from_shape_fn((90, 2), |(i, k)| (i as f64 * 0.1 + k as f64).sin());
/// let b = Array2::from_shape_fn((70, 2), |(i, k)| (i as f64 * 0.13 + k as f64).sin());
/// let out = velocity_batch_with(&[(a.view(), b.view())], &VelocityParams::default(), Some(2), &RunControl::default())
///     .unwrap();
/// let (alignment, map) = out[0].as_ref().unwrap();
/// assert_eq!(map.time_map.len(), 90);
/// assert_eq!(alignment.path.last(), Some(&(89, 69)));
/// ```
pub fn velocity_batch_with(
    pairs: &[(ArrayView2<f64>, ArrayView2<f64>)],
    params: &VelocityParams,
    threads: Option<usize>,
    control: &RunControl,
) -> Result<Vec<Result<(Alignment, VelocityMap)>>> {
    params.validate()?;
    let results = map_pairs(pairs, threads, control, |x, y| {
        let map = align_series(params, x, y, control)?;
        let alignment = series_alignment_of(&map, x, y)?;
        Ok((alignment, map))
    })?;
    control.check()?;
    Ok(results)
}

/// `align(x, y)` of every pair, in order, on `threads` (see [`align_batch`]); a pair not started before
/// `control`'s cancel flag was set is `Err(Interrupted)`.
fn map_pairs<T, F>(
    pairs: &[(ArrayView2<f64>, ArrayView2<f64>)],
    threads: Option<usize>,
    control: &RunControl,
    align: F,
) -> Result<Vec<Result<T>>>
where
    T: Send,
    F: Fn(ArrayView2<f64>, ArrayView2<f64>) -> Result<T> + Sync,
{
    let align = |&(x, y): &(ArrayView2<f64>, ArrayView2<f64>)| {
        control.check()?;
        align(x, y)
    };
    match threads {
        Some(0) => Err(StylewarpError::InvalidParameter {
            name: "threads",
            reason: "must be at least 1 (or None for one thread per core)".to_string(),
        }),
        // One thread: each programme runs serially too (no wavefront, see `crate::dtw`).
        Some(1) => Ok(crate::dtw::serially(|| pairs.iter().map(align).collect())),
        None => Ok(pairs.par_iter().map(align).collect()),
        Some(k) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .map_err(|e| StylewarpError::InvalidParameter {
                    name: "threads",
                    reason: format!("cannot start {k} threads: {e}"),
                })?;
            Ok(pool.install(|| pairs.par_iter().map(align).collect()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::{DtwParams, DtwRule, FastDtwParams};
    use crate::multilevel::AdaptiveParams;
    use ndarray::Array2;

    #[test]
    fn every_thread_count_gives_the_single_call_results() {
        let series: Vec<Array2<f64>> = (0..5)
            .map(|s| {
                Array2::from_shape_fn((40 + 7 * s, 2), |(i, k)| {
                    (i as f64 * (0.1 + 0.01 * s as f64) + k as f64).sin()
                })
            })
            .collect();
        let pairs: Vec<_> = (0..5)
            .map(|s| (series[s].view(), series[(s + 1) % 5].view()))
            .collect();
        for method in [
            Method::Dtw(DtwParams::default().rule(DtwRule::MaxRun(3))),
            Method::Dtw(DtwParams::default().metric(crate::Metric::SqEuclidean)),
            Method::FastDtw(FastDtwParams { radius: 1 }),
            Method::Adaptive(AdaptiveParams::default().radius(3)),
            Method::Velocity(crate::VelocityParams::default()),
        ] {
            let single: Vec<_> = pairs.iter().map(|&(x, y)| method.align(x, y)).collect();
            for threads in [None, Some(1), Some(2), Some(3)] {
                assert_eq!(
                    align_batch(&pairs, &method, threads).unwrap(),
                    single,
                    "{method:?} {threads:?}"
                );
            }
        }
        assert!(align_batch(
            &pairs,
            &Method::FastDtw(FastDtwParams { radius: 1 }),
            Some(0)
        )
        .is_err());
    }

    #[test]
    fn a_bad_pair_fails_alone() {
        let good = Array2::from_shape_fn((20, 1), |(i, _)| i as f64);
        let bad = Array2::from_elem((20, 1), f64::NAN);
        let out = align_batch(
            &[(good.view(), good.view()), (good.view(), bad.view())],
            &Method::FastDtw(FastDtwParams { radius: 1 }),
            Some(2),
        )
        .unwrap();
        assert!(out[0].is_ok());
        assert!(matches!(
            out[1],
            Err(StylewarpError::NonFinite { what: "y", .. })
        ));
    }
}
