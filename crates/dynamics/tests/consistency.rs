//! The algorithms against each other (Pinocchio's practice): `M a + h = rnea(q, v, a)`,
//! `aba(q, v, rnea(q, v, a)) = a`, M symmetric positive definite, Jacobians against finite
//! differences of forward kinematics, `J̇ v` against finite differences of `J v`, `integrate` /
//! `difference` round trips, and physical invariants (free fall, statics, kinetic energy).
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
mod common;

use common::{rel_err, Rng};
use glam::{DMat3, DQuat, DVec3};
use simucap_body::Body;
use simucap_dynamics::*;

const DRAWS: usize = 50;

fn setup() -> (Model, Data, Rng) {
    let model = Model::from_body(&Body::default());
    let data = Data::new(&model);
    (model, data, Rng(0xC0FFEE))
}

fn mat_vec(m: &[[f64; NV]; NV], x: &[f64; NV]) -> [f64; NV] {
    let mut y = [0.0; NV];
    for r in 0..NV {
        y[r] = (0..NV).map(|c| m[r][c] * x[c]).sum();
    }
    y
}

#[test]
fn mass_matrix_times_a_plus_bias_is_rnea() {
    let (model, mut data, mut rng) = setup();
    let mut worst = 0.0f64;
    for _ in 0..DRAWS {
        let (q, v, a) = (rng.q(), rng.v(2.0), rng.v(5.0));
        let tau = *rnea(&model, &mut data, &q, &v, &a);
        let h = *nonlinear_effects(&model, &mut data, &q, &v);
        let ma = mat_vec(crba(&model, &mut data, &q), &a);
        let ma_h: Vec<f64> = ma.iter().zip(h).map(|(x, y)| x + y).collect();
        worst = worst.max(rel_err(&ma_h, &tau, 0.0));
    }
    println!("max rel |M a + h - rnea| = {worst:.2e}");
    // The same f64 quantities by two routes (sums of ≤ 75 products of O(1e3)): rounding gives
    // ~1e-15; 1e-12 is ~1e4 ulps, far above rounding and far below any algebra slip (≥ 1e-6).
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn aba_inverts_rnea() {
    let (model, mut data, mut rng) = setup();
    let (mut worst, mut worst_residual) = (0.0f64, 0.0f64);
    for _ in 0..DRAWS {
        let (q, v, a) = (rng.q(), rng.v(2.0), rng.v(5.0));
        let tau = *rnea(&model, &mut data, &q, &v, &a);
        let ddq = *aba(&model, &mut data, &q, &v, &tau);
        worst = worst.max(rel_err(&ddq, &a, 0.0));
        // Backward error: M q̈ + h − τ.
        let h = *nonlinear_effects(&model, &mut data, &q, &v);
        let m_ddq = mat_vec(crba(&model, &mut data, &q), &ddq);
        let res: Vec<f64> = m_ddq.iter().zip(h).map(|(x, y)| x + y).collect();
        worst_residual = worst_residual.max(rel_err(&res, &tau, 0.0));
    }
    println!("max rel |aba(rnea(a)) - a| = {worst:.2e}, residual {worst_residual:.2e}");
    // Forward error ≤ cond(M) · backward error: the 1 g leaf segments (hands, toes) make
    // cond(M) ~ 1e8, so q̈ can carry ~1e-16 · 1e8 = 1e-8 relative error in the worst case
    // (measured ~1e-10); the backward error is cond-free and must be at rounding level.
    assert!(worst < 1e-8, "{worst}");
    assert!(worst_residual < 1e-12, "{worst_residual}");
}

/// Cholesky factorisation succeeds iff the matrix is (numerically) positive definite; returns the
/// smallest pivot.
fn cholesky_min_pivot(m: &[[f64; NV]; NV]) -> f64 {
    let mut l = [[0.0; NV]; NV];
    let mut min = f64::INFINITY;
    for j in 0..NV {
        let d = m[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        min = min.min(d);
        if d <= 0.0 {
            return d;
        }
        l[j][j] = d.sqrt();
        for i in j + 1..NV {
            l[i][j] = (m[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    min
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_gives_kinetic_energy() {
    let (model, mut data, mut rng) = setup();
    for _ in 0..DRAWS {
        let (q, v) = (rng.q(), rng.v(2.0));
        let m = *crba(&model, &mut data, &q);
        for r in 0..NV {
            for c in 0..NV {
                assert_eq!(m[r][c], m[c][r], "M not symmetric at ({r}, {c})");
            }
        }
        let pivot = cholesky_min_pivot(&m);
        assert!(pivot > 0.0, "M not positive definite (pivot {pivot})");
        // ½ vᵀ M v = Σ_b ½ v_bᵀ I_b v_b (body velocities from forward kinematics).
        let ke_m = 0.5
            * mat_vec(&m, &v)
                .iter()
                .zip(v)
                .map(|(x, y)| x * y)
                .sum::<f64>();
        forward_kinematics_v(&model, &mut data, &q, &v);
        let ke_b: f64 = (0..NB)
            .map(|b| 0.5 * model.inertias[b].mul_motion(data.v[b]).dot(data.v[b]))
            .sum();
        // Two sums of positive O(10-1e3) terms: 1e-12 relative is ~1e4 ulps.
        assert!((ke_m - ke_b).abs() < 1e-12 * ke_b, "{ke_m} vs {ke_b}");
    }
}

#[test]
fn free_fall_and_statics() {
    let (model, mut data, mut rng) = setup();
    let g = model.gravity;
    for _ in 0..DRAWS {
        let q = rng.q();
        let r0 = DMat3::from_quat(joint_quat(&q, 0));
        // Holding the body still takes its whole weight at the root (τ_root is in the root frame).
        let tau = *rnea(&model, &mut data, &q, &[0.0; NV], &[0.0; NV]);
        let f_world = r0 * DVec3::new(tau[0], tau[1], tau[2]);
        assert!(
            (f_world + g * model.total_mass).length() < 1e-12 * model.total_mass * 9.81,
            "{f_world}"
        );
        // Without torques, at rest, every body falls with g: no joint accelerates, the root's
        // classical acceleration is g (its spatial linear acceleration is R⁰ᵀ g at v = 0).
        let ddq = *aba(&model, &mut data, &q, &[0.0; NV], &[0.0; NV]);
        let root_acc = r0 * DVec3::new(ddq[0], ddq[1], ddq[2]);
        assert!((root_acc - g).length() < 1e-9, "{root_acc}");
        // Joint accelerations: rounding amplified by cond(M) ~ 1e8 (see aba_inverts_rnea).
        assert!(ddq[3..].iter().all(|x| x.abs() < 1e-6), "{:?}", &ddq[3..]);
    }
}

/// Unit tangent vector along coordinate `k`, scaled.
fn e(k: usize, s: f64) -> [f64; NV] {
    let mut v = [0.0; NV];
    v[k] = s;
    v
}

fn rot_log(r: DMat3) -> DVec3 {
    let q = DQuat::from_mat3(&r);
    let q = if q.w < 0.0 { -q } else { q };
    q.to_scaled_axis()
}

#[test]
fn jacobians_match_finite_differences_of_forward_kinematics() {
    let (model, mut data, mut rng) = setup();
    let points = [
        (Joint::LFoot, DVec3::new(0.1, -0.05, 0.1)),
        (Joint::RHand, DVec3::new(-0.05, 0.01, 0.0)),
        (Joint::Pelvis, DVec3::ZERO),
    ];
    let eps = 1e-6;
    let mut jac = [[0.0; NV]; 6];
    let mut jcom = [[0.0; NV]; 3];
    let mut worst = 0.0f64;
    for _ in 0..10 {
        let q = rng.q();
        forward_kinematics(&model, &mut data, &q);
        jacobian_center_of_mass(&model, &mut data, &mut jcom);
        let jcom0 = jcom;
        for &(body, off) in &points {
            forward_kinematics(&model, &mut data, &q);
            frame_jacobian(&model, &data, body, off, &mut jac);
            for k in 0..NV {
                let (mut qp, mut qm) = ([0.0; NQ], [0.0; NQ]);
                integrate(&q, &e(k, eps), &mut qp);
                integrate(&q, &e(k, -eps), &mut qm);
                forward_kinematics(&model, &mut data, &qp);
                let (pp, rp) = (
                    point_position(&data, body, off),
                    data.o_mi[body.index()].rot,
                );
                let cp = center_of_mass(&model, &mut data);
                forward_kinematics(&model, &mut data, &qm);
                let (pm, rm) = (
                    point_position(&data, body, off),
                    data.o_mi[body.index()].rot,
                );
                let cm = center_of_mass(&model, &mut data);
                let dp = (pp - pm) / (2.0 * eps);
                let dw = rot_log(rp * rm.transpose()) / (2.0 * eps);
                let dc = (cp - cm) / (2.0 * eps);
                for r in 0..3 {
                    worst = worst.max((jac[r][k] - dp[r]).abs());
                    worst = worst.max((jac[3 + r][k] - dw[r]).abs());
                    worst = worst.max((jcom0[r][k] - dc[r]).abs());
                }
            }
        }
    }
    println!("max |J - finite difference| = {worst:.2e}");
    // Central differences: truncation O(ε² · |p'''|) ~ 1e-12 plus rounding ~ 1e-16 / ε ~ 1e-10
    // (positions O(1) m); Jacobian entries are O(1) m/rad, so 1e-8 absolute is a tight check.
    assert!(worst < 1e-8, "{worst}");
}

#[test]
fn jdot_v_matches_finite_differences_of_j_v() {
    let (model, mut data, mut rng) = setup();
    let eps = 1e-6;
    let off = DVec3::new(0.1, -0.05, 0.1);
    let mut jac = [[0.0; NV]; 6];
    let mut worst = 0.0f64;
    let jv =
        |model: &Model, data: &mut Data, q: &[f64; NQ], v: &[f64; NV], jac: &mut [[f64; NV]; 6]| {
            forward_kinematics(model, data, q);
            frame_jacobian(model, data, Joint::LFoot, off, jac);
            let mut out = [0.0; 6];
            for r in 0..6 {
                out[r] = (0..NV).map(|c| jac[r][c] * v[c]).sum();
            }
            out
        };
    for _ in 0..DRAWS {
        let (q, v) = (rng.q(), rng.v(1.0));
        forward_kinematics_v(&model, &mut data, &q, &v);
        let acc = frame_classical_acceleration(&data, Joint::LFoot, off);
        // The velocity from forward kinematics equals J v.
        let vel = frame_velocity(&data, Joint::LFoot, off);
        let j_v = jv(&model, &mut data, &q, &v, &mut jac);
        assert!(
            rel_err(
                &[vel.lin.to_array(), vel.ang.to_array()].concat(),
                &j_v,
                1.0
            ) < 1e-13
        );
        // d/dt (J(q(t)) v) along q(t) = q ⊕ t v is J̇ v.
        let (mut qp, mut qm) = ([0.0; NQ], [0.0; NQ]);
        integrate(&q, &v.map(|x| x * eps), &mut qp);
        integrate(&q, &v.map(|x| x * -eps), &mut qm);
        let (jp, jm) = (
            jv(&model, &mut data, &qp, &v, &mut jac),
            jv(&model, &mut data, &qm, &v, &mut jac),
        );
        let fd: Vec<f64> = (0..6).map(|r| (jp[r] - jm[r]) / (2.0 * eps)).collect();
        worst = worst.max(rel_err(
            &[acc.lin.to_array(), acc.ang.to_array()].concat(),
            &fd,
            1.0,
        ));
    }
    println!("max rel |J̇v - finite difference| = {worst:.2e}");
    // Central differences of O(10) m/s velocities: rounding 1e-15 · 10 / 1e-6 ~ 1e-8 relative.
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn integrate_and_difference_are_inverse() {
    let mut rng = Rng(7);
    for _ in 0..DRAWS {
        let q = rng.q();
        // |v_k| ≤ 1 per axis keeps every rotation angle below π (|ω| ≤ √3).
        let v = rng.v(1.0);
        let mut q1 = [0.0; NQ];
        integrate(&q, &v, &mut q1);
        let mut d = [0.0; NV];
        difference(&q, &q1, &mut d);
        // exp/log round trip in f64: a few ulps of O(1) numbers.
        assert!(rel_err(&d, &v, 1.0) < 1e-12, "{}", rel_err(&d, &v, 1.0));
        let mut q2 = [0.0; NQ];
        integrate(&q, &d, &mut q2);
        assert!(rel_err(&q2, &q1, 1.0) < 1e-12);
    }
}
