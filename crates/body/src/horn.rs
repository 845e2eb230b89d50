//! Horn's closed-form best rotation between two point (or vector) sets.
//!
//! Given `S[r][c] = Σ_j a_j[r] · b_j[c]` (the correlation of centred points `a_j` and `b_j`), the
//! unit quaternion `q` maximising `Σ_j b_j · (q a_j q*)` — equivalently minimising
//! `Σ_j ‖b_j − q a_j q*‖²`, Wahba's problem — is the eigenvector of the largest eigenvalue of the
//! symmetric 4×4 matrix `N(S)` (B. K. P. Horn, "Closed-form solution of absolute orientation using
//! unit quaternions", JOSA A 4(4), 1987, sec. 4). Here its eigenvectors come from cyclic Jacobi
//! rotations (Golub & Van Loan, *Matrix Computations*, 4th ed., sec. 8.5), which converge for any
//! symmetric matrix in a handful of sweeps at this size.
//!
//! Shared by the evaluation's Procrustes alignment (`simucap_eval::metrics`) and the IMU
//! synthesis validation (`simucap_imusim::validate`).
use glam::DQuat;

/// The rotation of Horn's method for the correlation matrix `s` (module docs), as a unit
/// quaternion. Degenerate `s` (all zeros) gives the identity; of equal largest eigenvalues the
/// first (in `w, x, y, z` order) is taken.
pub fn horn_rotation(s: [[f64; 3]; 3]) -> DQuat {
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    // Horn's vector is (w, x, y, z).
    let v = largest_eigenvector4(n);
    let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
    let l = q.length();
    if l.is_finite() && l > 1e-12 {
        q / l
    } else {
        DQuat::IDENTITY
    }
}

/// Eigenvector of the largest eigenvalue of a symmetric 4×4 matrix (cyclic Jacobi rotations).
pub fn largest_eigenvector4(mut a: [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[0.0f64; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..4)
            .flat_map(|p| ((p + 1)..4).map(move |q| (p, q)))
            .map(|(p, q)| a[p][q] * a[p][q])
            .sum();
        let scale: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
        if off <= 1e-30 * scale.max(1e-300) {
            break;
        }
        for p in 0..4 {
            for q in (p + 1)..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    // The first of equal largest eigenvalues (a zero matrix gives e0: the identity quaternion).
    let mut best = 0;
    for i in 1..4 {
        if a[i][i] > a[best][best] {
            best = i;
        }
    }
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn recovers_a_known_rotation() {
        let r = DQuat::from_euler(glam::EulerRot::YXZ, 1.1, -0.4, 2.5);
        let pts = [
            DVec3::new(1.0, 0.2, -0.3),
            DVec3::new(-0.5, 1.0, 0.4),
            DVec3::new(0.3, -0.7, 1.0),
            DVec3::new(-0.2, -0.1, -0.9),
        ];
        let mut s = [[0.0; 3]; 3];
        for a in pts {
            let b = r * a;
            for (i, row) in s.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += a[i] * b[j];
                }
            }
        }
        let q = horn_rotation(s);
        assert!(q.dot(r).abs() > 1.0 - 1e-12, "{q:?} vs {r:?}");
        assert_eq!(horn_rotation([[0.0; 3]; 3]), DQuat::IDENTITY);
    }

    #[test]
    fn eigenvector_of_a_diagonal_and_a_rotated_matrix() {
        let d = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 4.0, 0.0, 0.0],
            [0.0, 0.0, -2.0, 0.0],
            [0.0, 0.0, 0.0, 3.0],
        ];
        let v = largest_eigenvector4(d);
        assert!((v[1].abs() - 1.0).abs() < 1e-12, "{v:?}");
        // A = u uᵀ * 5 + I: largest eigenvector u.
        let u = [0.5, -0.5, 0.5, 0.5];
        let a: [[f64; 4]; 4] = std::array::from_fn(|i| {
            std::array::from_fn(|j| 5.0 * u[i] * u[j] + f64::from(u8::from(i == j)))
        });
        let v = largest_eigenvector4(a);
        let dot: f64 = (0..4).map(|i| v[i] * u[i]).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-12, "{v:?}");
    }
}
