//! Halving a series' resolution, as FastDTW's reference code does it: the mean of each pair of consecutive
//! frames, with an odd last frame kept on its own (so `n` frames become `⌈n/2⌉`).

use ndarray::{Array2, ArrayView2, Axis};

use crate::control::try_zeros;
use crate::Result;

/// The series `x` (n × d) at half resolution: row `i` is the mean of rows `2i` and `2i + 1` of `x`; when `n`
/// is odd the last row is row `n − 1` of `x` unchanged. The result has `⌈n/2⌉` rows.
///
/// ```ignore
/// use ndarray::array;
/// use stylewarp::multilevel::coarsen;
/// let x = array![[0.0, 1.0], [2.0, 3.0], [10.0, 20.0]];
/// assert_eq!(coarsen(x.view()).unwrap(), array![[1.0, 2.0], [10.0, 20.0]]);
/// ```
pub(crate) fn coarsen(x: ArrayView2<f64>) -> Result<Array2<f64>> {
    let (n, d) = x.dim();
    let mut out = try_zeros(ndarray::Dim([n.div_ceil(2), d]), "a coarsened series")?;
    for (i, mut row) in out.axis_iter_mut(Axis(0)).enumerate() {
        let first = x.row(2 * i);
        if 2 * i + 1 < n {
            let second = x.row(2 * i + 1);
            row.iter_mut()
                .zip(first.iter().zip(second))
                // Halves first: `0.5 · (a + b)` would overflow for |a|, |b| near the f64 maximum.
                .for_each(|(o, (a, b))| *o = 0.5 * a + 0.5 * b);
        } else {
            row.assign(&first);
        }
    }
    Ok(out)
}

/// How many fine frames the coarse frame `i` stands for: 2, or 1 for the odd tail of a series of `n` frames.
pub(crate) fn block_len(i: usize, n: usize) -> usize {
    if 2 * i + 1 < n {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn pairs_are_averaged_and_odd_tail_kept() {
        let x = array![[1.0], [3.0], [5.0], [9.0], [-4.0]];
        assert_eq!(coarsen(x.view()).unwrap(), array![[2.0], [7.0], [-4.0]]);
        let even = array![[1.0, 0.0], [3.0, 2.0]];
        assert_eq!(coarsen(even.view()).unwrap(), array![[2.0, 1.0]]);
        let single = array![[7.0, 8.0]];
        assert_eq!(coarsen(single.view()).unwrap(), single);
        assert_eq!(
            (block_len(2, 5), block_len(1, 5), block_len(0, 2)),
            (1, 2, 2)
        );
    }

    #[test]
    fn non_contiguous_views_are_read_correctly() {
        let x = Array2::from_shape_fn((7, 3), |(i, k)| (i * 10 + k) as f64);
        let strided = x.slice(ndarray::s![.., ..;2]);
        let c = coarsen(strided).unwrap();
        assert_eq!(c.dim(), (4, 2));
        assert_eq!(c.row(1).to_vec(), vec![25.0, 27.0]);
        assert_eq!(c.row(3).to_vec(), vec![60.0, 62.0]);
    }
}
