//! Small dense linear-algebra kernels on fixed-size row-major arrays, allocation-free.
//!
//! The condensation of the physics QP (see the crate docs) needs a Cholesky factorisation of a
//! 75 × 75 and an 18 × 18 symmetric positive definite matrix and triangular solves with a few dozen
//! right-hand sides. These are textbook algorithms (Golub & Van Loan, *Matrix Computations*, 4th
//! ed., 2013, §4.2.5 Cholesky, §3.1 triangular systems), written row-oriented so that the inner loop
//! is a contiguous dot product (four accumulators, which the compiler vectorises). A general crate
//! (nalgebra, faer) would add heap-allocated matrices and a large dependency for three loops.

/// Dot product of two equally long slices (four partial sums: vectorisable, deterministic).
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[2]) + (s[1] + s[3]);
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    t
}

/// `y += alpha * x` over equally long slices.
#[inline(always)]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// In-place Cholesky factorisation `A = L Lᵀ` (Cholesky-Crout, row by row). Reads the lower
/// triangle of `a` (the upper one is ignored), leaves `L` in the lower triangle (the strict upper
/// triangle is left untouched). Returns `false` (and leaves `a` partly overwritten) when a pivot is
/// not positive and finite, i.e. `A` is not numerically positive definite.
pub fn cholesky_in_place<const N: usize>(a: &mut [[f64; N]; N]) -> bool {
    for i in 0..N {
        for j in 0..=i {
            let (head, tail) = a.split_at_mut(i);
            let ri = &mut tail[0];
            let s = if j < i {
                ri[j] - dot(&ri[..j], &head[j][..j])
            } else {
                ri[i] - dot(&ri[..i], &ri[..i])
            };
            if j < i {
                ri[j] = s / head[j][j];
            } else {
                if !(s > 0.0 && s.is_finite()) {
                    return false;
                }
                ri[i] = s.sqrt();
            }
        }
    }
    true
}

/// Solve `L y = x` in place (`L` lower triangular with a non-zero diagonal, as left by
/// [`cholesky_in_place`]).
#[inline]
pub fn forward_solve<const N: usize>(l: &[[f64; N]; N], x: &mut [f64; N]) {
    for i in 0..N {
        let s = x[i] - dot(&l[i][..i], &x[..i]);
        x[i] = s / l[i][i];
    }
}

/// Solve `Lᵀ y = x` in place (column-oriented sweep over the rows of `L`).
#[inline]
pub fn backward_solve<const N: usize>(l: &[[f64; N]; N], x: &mut [f64; N]) {
    for i in (0..N).rev() {
        let xi = x[i] / l[i][i];
        x[i] = xi;
        axpy(-xi, &l[i][..i], &mut x[..i]);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    /// A deterministic SPD test matrix `B Bᵀ + n I` from a simple LCG.
    fn spd<const N: usize>(seed: u64) -> [[f64; N]; N] {
        let mut s = seed;
        let mut b = [[0.0; N]; N];
        for row in b.iter_mut() {
            for x in row.iter_mut() {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *x = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
            }
        }
        let mut a = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                a[i][j] = dot(&b[i], &b[j]) + if i == j { N as f64 * 0.1 } else { 0.0 };
            }
        }
        a
    }

    #[test]
    fn cholesky_reconstructs_and_solves() {
        const N: usize = 23;
        let a = spd::<N>(7);
        let mut l = a;
        assert!(cholesky_in_place(&mut l));
        // L Lᵀ = A (lower triangle of l only). Tolerance: entries are O(N), f64 round-off ~1e-13.
        for i in 0..N {
            for j in 0..=i {
                let s: f64 = (0..=j).map(|k| l[i][k] * l[j][k]).sum();
                assert!((s - a[i][j]).abs() < 1e-10, "({i},{j}) {s} vs {}", a[i][j]);
            }
        }
        // Solve A x = b through both triangular solves.
        let mut x = [0.0; N];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = (i as f64).sin();
        }
        let b = x;
        forward_solve(&l, &mut x);
        backward_solve(&l, &mut x);
        for i in 0..N {
            let ax = dot(&a[i], &x);
            assert!((ax - b[i]).abs() < 1e-10);
        }
    }

    #[test]
    fn cholesky_rejects_indefinite_and_nan() {
        let mut a = [[1.0, 2.0], [2.0, 1.0]];
        assert!(!cholesky_in_place(&mut a));
        let mut a = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert!(!cholesky_in_place(&mut a));
    }
}
