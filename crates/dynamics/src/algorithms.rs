//! The dynamics algorithms: RNEA (Featherstone 2008, ch. 5, Table 5.1), CRBA (ch. 6, Table 6.2)
//! and ABA (ch. 7, Table 7.1), all in body-local coordinates (each body's quantities in its own
//! joint frame, Featherstone's formulation, as in Pinocchio's `LOCAL` convention).
//!
//! Joint models (ch. 4, Table 4.1): the free-flyer's motion subspace is the identity (its velocity
//! is already a spatial velocity in the root frame) and a spherical joint's is `S = [I₃; 0]`
//! (angular velocity in the child frame). Both have `Ṡ = 0` in the body frame, so the joint bias
//! `c_J` vanishes and the joint velocity `v_J = S q̇` is read straight from `v`. The code exploits
//! `S` analytically: no 6×3 products.
//!
//! Gravity enters, as in Featherstone §5.3, by giving the world a fictitious acceleration `−g`.
use crate::model::{idx_v, joint_placements, set3, v3, Data, Model, NB, NQ, NV};
use crate::spatial::{ArticulatedInertia, Force, Motion, Transform};
use glam::{DMat3, DVec3};

const ZERO_V: [f64; NV] = [0.0; NV];

/// Root joint velocity (or acceleration) from a tangent vector: linear `v[0..3]`, angular `v[3..6]`.
#[inline(always)]
fn root_motion(v: &[f64; NV]) -> Motion {
    Motion {
        lin: v3(v, 0),
        ang: v3(v, 3),
    }
}

/// Inverse dynamics, recursive Newton-Euler (Featherstone Table 5.1):
/// `(q [NQ], v [NV], a [NV]) => τ [NV] = M(q) a + h(q, v)`, left in `data.tau` (also returned).
/// Also leaves body velocities in `data.v`, accelerations with gravity in `data.a_gf`, joint forces
/// in `data.f`.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64; NQ],
    v: &[f64; NV],
    a: &[f64; NV],
) -> &'d [f64; NV] {
    joint_placements(model, data, q);
    // Forward pass: velocities, accelerations and net body forces (Table 5.1, lines 3-9).
    let gravity_acc = Motion {
        ang: DVec3::ZERO,
        lin: -model.gravity,
    };
    let x0 = data.li_mi[0];
    let v0 = root_motion(v);
    data.v[0] = v0;
    data.a_gf[0] = x0.inv_act_motion(gravity_acc) + root_motion(a);
    let i0 = &model.inertias[0];
    data.f[0] = i0.mul_motion(data.a_gf[0]) + v0.cross_force(i0.mul_motion(v0));
    for b in 1..NB {
        let p = model.parents[b];
        let x = data.li_mi[b];
        let w = v3(v, idx_v(b));
        let vb = x.inv_act_motion(data.v[p])
            + Motion {
                ang: w,
                lin: DVec3::ZERO,
            };
        let mut ab = x.inv_act_motion(data.a_gf[p]) + vb.cross_ang(w);
        ab.ang += v3(a, idx_v(b));
        let ib = &model.inertias[b];
        data.v[b] = vb;
        data.a_gf[b] = ab;
        data.f[b] = ib.mul_motion(ab) + vb.cross_force(ib.mul_motion(vb));
    }
    // Backward pass: τ_i = S_iᵀ f_i, f_λ(i) += λX*_i f_i (lines 10-14).
    for b in (1..NB).rev() {
        let fb = data.f[b];
        set3(&mut data.tau, idx_v(b), fb.ang);
        let p = model.parents[b];
        let fp = data.li_mi[b].act_force(fb);
        data.f[p] += fp;
    }
    let f0 = data.f[0];
    set3(&mut data.tau, 0, f0.lin);
    set3(&mut data.tau, 3, f0.ang);
    &data.tau
}

/// Bias forces `h(q, v) = rnea(q, v, 0)` (Coriolis, centrifugal and gravity): `(q, v) => h [NV]`,
/// left in `data.nle` (also returned). Overwrites `data.tau` with the same values.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64; NQ],
    v: &[f64; NV],
) -> &'d [f64; NV] {
    rnea(model, data, q, v, &ZERO_V);
    data.nle = data.tau;
    &data.nle
}

/// Joint-space inertia matrix, composite-rigid-body algorithm (Featherstone Table 6.2 and §6.2,
/// evaluated in world coordinates as in Pinocchio's `WORLD` convention): `q => M(q)` (NV × NV,
/// symmetric, both triangles), left in `data.m` (also returned). Also leaves the body placements
/// relative to the root in `data.r_mi` and the composite inertias (root frame) in `data.ycrb`.
///
/// In world coordinates the composite inertias add without transforms (`I^c_λ += I^c_i`), and each
/// block `M_ij = S_iᵀ I^c_j S_j` (i an ancestor of j) is a product of world-frame columns: with
/// `F = I^c_j S_j` and joint i's axes `a_k` (columns of its rotation) through its origin `o_i`,
/// `M_ij[k] = a_k · (F.ang − o_i × F.lin)`. Every block is independent of the others (no
/// ancestor-to-ancestor chain of transforms as in the body-frame form of Table 6.2), which is what
/// makes this form faster.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &[f64; NQ]) -> &'d [[f64; NV]; NV] {
    joint_placements(model, data, q);
    // M does not depend on the root's placement (v_root is in the root frame), so "world" here is
    // the root frame: the root's own rows then need no transform.
    data.r_mi[0] = Transform::IDENTITY;
    data.ycrb[0] = model.inertias[0];
    for b in 1..NB {
        let x = data.r_mi[model.parents[b]].compose(&data.li_mi[b]);
        data.r_mi[b] = x;
        data.ycrb[b] = model.inertias[b].act(&x);
    }
    let m = &mut *data.m;
    for b in (1..NB).rev() {
        let ic = data.ycrb[b];
        let ib = idx_v(b);
        let xb = &data.r_mi[b];
        // F = I^c S in root coordinates: S's columns are the joint's axes through its origin.
        let f = [0, 1, 2].map(|k| {
            let axis = xb.rot.col(k);
            ic.mul_motion(Motion {
                ang: axis,
                lin: xb.trans.cross(axis),
            })
        });
        // Blocks with every supporting joint j (b itself first): Sⱼᵀ F, written with its transpose.
        let mut j = b;
        while j > 0 {
            let xj = &data.r_mi[j];
            let ij = idx_v(j);
            let rt = xj.rot.transpose();
            for k in 0..3 {
                // Moment about joint j's origin, in joint j's axes.
                let g = (rt * (f[k].ang - xj.trans.cross(f[k].lin))).to_array();
                m[ib + k][ij..ij + 3].copy_from_slice(&g);
                for r in 0..3 {
                    m[ij + r][ib + k] = g[r];
                }
            }
            j = model.parents[j];
        }
        // Root (free-flyer, S = I in the root frame): rows (force, moment) = F itself.
        for k in 0..3 {
            let (l, n) = (f[k].lin.to_array(), f[k].ang.to_array());
            m[ib + k][0..3].copy_from_slice(&l);
            m[ib + k][3..6].copy_from_slice(&n);
            for r in 0..3 {
                m[r][ib + k] = l[r];
                m[3 + r][ib + k] = n[r];
            }
        }
        let p = model.parents[b];
        data.ycrb[p] += ic;
    }
    // Root block: I^c_0 in (lin, ang) order: [[m I, −[h]×], [[h]×, Io]].
    let ic = data.ycrb[0];
    let hx = crate::spatial::skew(ic.h);
    for r in 0..3 {
        for c in 0..3 {
            m[r][c] = if r == c { ic.mass } else { 0.0 };
            m[r][3 + c] = -hx.col(c)[r];
            m[3 + r][c] = hx.col(c)[r];
            m[3 + r][3 + c] = ic.io.col(c)[r];
        }
    }
    &data.m
}

/// Forward dynamics, articulated-body algorithm (Featherstone Table 7.1):
/// `(q [NQ], v [NV], τ [NV]) => q̈ [NV]`, left in `data.ddq` (also returned). Leaves body
/// velocities in `data.v`, accelerations with gravity in `data.a_gf`, articulated inertias in
/// `data.ia`.
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64; NQ],
    v: &[f64; NV],
    tau: &[f64; NV],
) -> &'d [f64; NV] {
    joint_placements(model, data, q);
    // Pass 1: velocities, velocity-product accelerations c, rigid inertias and bias forces.
    let v0 = root_motion(v);
    data.v[0] = v0;
    data.c[0] = Motion::ZERO;
    let i0 = &model.inertias[0];
    data.ia[0] = ArticulatedInertia::from_rigid(i0);
    data.pa[0] = v0.cross_force(i0.mul_motion(v0));
    for b in 1..NB {
        let p = model.parents[b];
        let w = v3(v, idx_v(b));
        let vb = data.li_mi[b].inv_act_motion(data.v[p])
            + Motion {
                ang: w,
                lin: DVec3::ZERO,
            };
        data.v[b] = vb;
        data.c[b] = vb.cross_ang(w);
        let ib = &model.inertias[b];
        data.ia[b] = ArticulatedInertia::from_rigid(ib);
        data.pa[b] = vb.cross_force(ib.mul_motion(vb));
    }
    // Pass 2 (leaves to root): with S = [I; 0], U = I^A S = [a; bᵀ], D = a, u = τ − pA.ang, and
    // I^a = I^A − U D⁻¹ Uᵀ keeps only its linear block c − bᵀ a⁻¹ b (eqs. 7.34-7.40).
    for b in (1..NB).rev() {
        let ia = data.ia[b];
        let pa = data.pa[b];
        let dinv = ia.a.inverse();
        let u = v3(tau, idx_v(b)) - pa.ang;
        let bt = ia.b.transpose();
        // U D⁻¹ = [I; bᵀ a⁻¹]
        let btd = bt * dinv;
        let c_art = ia.c - btd * ia.b;
        // pa' = pA + I^a c + U D⁻¹ u
        let cb = data.c[b];
        let ia_c = Force {
            ang: DVec3::ZERO,
            lin: c_art * cb.lin,
        };
        let udu = Force {
            ang: u,
            lin: btd * u,
        };
        let pa_art = pa + ia_c + udu;
        data.dinv[b] = dinv;
        data.u[b] = u;
        let p = model.parents[b];
        let x = data.li_mi[b];
        let moved = ArticulatedInertia::act_linear_block(&c_art, &x);
        data.ia[p] += moved;
        data.pa[p] += x.act_force(pa_art);
    }
    // Root (free-flyer, S = I): a_0 = (I^A_0)⁻¹ (τ_0 − pA_0) with the world accelerating at −g.
    let tau0 = Force {
        lin: v3(tau, 0),
        ang: v3(tau, 3),
    };
    let rhs = tau0 - data.pa[0];
    let a0 = solve6(&data.ia[0], rhs);
    let x0 = data.li_mi[0];
    let a0_world = x0.inv_act_motion(Motion {
        ang: DVec3::ZERO,
        lin: -model.gravity,
    });
    data.a_gf[0] = a0;
    let ddq0 = a0 - a0_world;
    set3(&mut data.ddq, 0, ddq0.lin);
    set3(&mut data.ddq, 3, ddq0.ang);
    // Pass 3 (root to leaves): a' = X a_λ + c, q̈ = D⁻¹ (u − Uᵀ a'), a = a' + S q̈.
    for b in 1..NB {
        let p = model.parents[b];
        let ap = data.li_mi[b].inv_act_motion(data.a_gf[p]) + data.c[b];
        let ia = &data.ia[b];
        let ut_a = ia.a * ap.ang + ia.b * ap.lin;
        let qdd = data.dinv[b] * (data.u[b] - ut_a);
        set3(&mut data.ddq, idx_v(b), qdd);
        data.a_gf[b] = Motion {
            ang: ap.ang + qdd,
            lin: ap.lin,
        };
    }
    &data.ddq
}

/// Solve `I a = f` for a symmetric positive definite 6×6 articulated inertia by block elimination
/// (Schur complement on the angular block; both blocks are SPD for a body with mass).
#[inline]
fn solve6(i: &ArticulatedInertia, f: Force) -> Motion {
    // [a b; bᵀ c] [ω; v] = [n; f]  =>  (c − bᵀ a⁻¹ b) v = f − bᵀ a⁻¹ n,  ω = a⁻¹ (n − b v).
    let ainv = i.a.inverse();
    let bt = i.b.transpose();
    let s: DMat3 = i.c - bt * ainv * i.b;
    let lin = s.inverse() * (f.lin - bt * (ainv * f.ang));
    let ang = ainv * (f.ang - i.b * lin);
    Motion { ang, lin }
}
