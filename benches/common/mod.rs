//! Inputs shared by the criterion benches.

use ndarray::Array2;

/// A 4-D random walk of `n` frames (deterministic).
pub fn random_walk(n: usize, seed: u64) -> Array2<f64> {
    let mut state = seed;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut a = Array2::zeros((n, 4));
    for i in 1..n {
        for k in 0..4 {
            a[[i, k]] = a[[i - 1, k]] + next();
        }
    }
    a
}
