//! Eigen-decomposition of 4×4 symmetric matrices by cyclic Jacobi rotations: small, exact to rounding, and
//! robust to repeated eigenvalues (Markley's mean quaternion is the top eigenvector of `Σ q qᵀ`).

/// A 4×4 matrix, row-major.
pub(crate) type Mat4 = [[f64; 4]; 4];

/// Sweeps beyond which Jacobi is stopped (it converges quadratically; 4×4 needs ≤ 6 in practice).
const MAX_SWEEPS: usize = 64;

/// Unit eigenvector of the largest eigenvalue of the symmetric matrix `a` (sign unspecified).
pub(crate) fn top_eigenvector(a: Mat4) -> [f64; 4] {
    let (values, vectors) = jacobi_eigen(a);
    let mut best = 0;
    for k in 1..4 {
        if values[k] > values[best] {
            best = k;
        }
    }
    [
        vectors[0][best],
        vectors[1][best],
        vectors[2][best],
        vectors[3][best],
    ]
}

/// Eigenvalues and eigenvectors (as the columns of the second matrix) of the symmetric matrix `a`.
pub(crate) fn jacobi_eigen(mut a: Mat4) -> ([f64; 4], Mat4) {
    let mut v = [[0.0; 4]; 4];
    for (k, row) in v.iter_mut().enumerate() {
        row[k] = 1.0;
    }
    for _ in 0..MAX_SWEEPS {
        let total: f64 = a.iter().flatten().map(|x| x * x).sum();
        let off: f64 = (0..4)
            .flat_map(|p| (p + 1..4).map(move |q| (p, q)))
            .map(|(p, q)| a[p][q] * a[p][q])
            .sum();
        if off <= f64::EPSILON * f64::EPSILON * total * 1e-4 || total == 0.0 {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q] != 0.0 {
                    rotate(&mut a, &mut v, p, q);
                }
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2], a[3][3]], v)
}

/// One Jacobi rotation `a ← Jᵀ a J`, `v ← v J` that zeroes `a[p][q]`.
fn rotate(a: &mut Mat4, v: &mut Mat4, p: usize, q: usize) {
    let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
    let t = if theta.abs() > 1e150 {
        0.5 / theta
    } else {
        let sign = if theta < 0.0 { -1.0 } else { 1.0 };
        sign / (theta.abs() + (theta * theta + 1.0).sqrt())
    };
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    for row in a.iter_mut() {
        let (akp, akq) = (row[p], row[q]);
        row[p] = c * akp - s * akq;
        row[q] = s * akp + c * akq;
    }
    let (head, tail) = a.split_at_mut(q);
    for (apk, aqk) in head[p].iter_mut().zip(tail[0].iter_mut()) {
        let (x, y) = (*apk, *aqk);
        *apk = c * x - s * y;
        *aqk = s * x + c * y;
    }
    a[p][q] = 0.0;
    a[q][p] = 0.0;
    for row in v.iter_mut() {
        let (vp, vq) = (row[p], row[q]);
        row[p] = c * vp - s * vq;
        row[q] = s * vp + c * vq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An orthonormal basis built from a rotation (columns of a quaternion's left-multiplication matrix).
    fn orthonormal_basis() -> Mat4 {
        let (x, y, z, w) = (0.1_f64, -0.5, 0.3, 0.8);
        let n = (x * x + y * y + z * z + w * w).sqrt();
        let (x, y, z, w) = (x / n, y / n, z / n, w / n);
        [[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]]
    }

    fn reconstruct(basis: &Mat4, values: [f64; 4]) -> Mat4 {
        let mut a = [[0.0; 4]; 4];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, cell) in row.iter_mut().enumerate() {
                *cell = (0..4).map(|k| basis[r][k] * values[k] * basis[c][k]).sum();
            }
        }
        a
    }

    #[test]
    fn recovers_known_eigenpairs() {
        let basis = orthonormal_basis();
        let values = [0.3, 7.0, -1.0, 2.0];
        let a = reconstruct(&basis, values);
        let top = top_eigenvector(a);
        let dot: f64 = (0..4).map(|r| top[r] * basis[r][1]).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-14, "{top:?}");
        let (found, _) = jacobi_eigen(a);
        let mut found = found.to_vec();
        found.sort_by(f64::total_cmp);
        for (f, e) in found.iter().zip([-1.0, 0.3, 2.0, 7.0]) {
            assert!((f - e).abs() < 1e-13, "{found:?}");
        }
    }

    #[test]
    fn diagonal_and_zero_matrices() {
        let mut d = [[0.0; 4]; 4];
        d[2][2] = 5.0;
        d[0][0] = 1.0;
        assert_eq!(top_eigenvector(d), [0.0, 0.0, 1.0, 0.0]);
        let top = top_eigenvector([[0.0; 4]; 4]);
        assert!(top.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn repeated_eigenvalues_still_give_an_eigenvector() {
        let basis = orthonormal_basis();
        let a = reconstruct(&basis, [4.0, 4.0, 1.0, 0.0]);
        let top = top_eigenvector(a);
        let av: Vec<f64> = (0..4)
            .map(|r| (0..4).map(|c| a[r][c] * top[c]).sum())
            .collect();
        for r in 0..4 {
            assert!((av[r] - 4.0 * top[r]).abs() < 1e-13);
        }
    }
}
