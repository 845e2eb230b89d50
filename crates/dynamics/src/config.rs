//! Configuration-space operations on the manifold `R³ × S³ × (S³)²³`, Pinocchio-compatible:
//! `integrate(q, v) = q ⊕ v` and `difference(q0, q1) = q1 ⊖ q0` (so that
//! `integrate(q0, difference(q0, q1)) == q1`).
//!
//! - Spherical joint: `quat1 = quat0 · exp(ω)` with `ω` in the joint (child) frame (right
//!   multiplication: a body-frame increment); `difference` is `log(quat0⁻¹ quat1)`, angle in [0, π].
//! - Free-flyer: the SE(3) exponential of the local twist, `M1 = M0 · exp6(v)` (Murray, Li and
//!   Sastry 1994, §2.4, eq. 2.36: `p = V(ω) v`, `V = I + (1 − cos θ)/θ² [ω]× + (θ − sin θ)/θ³ [ω]×²`),
//!   which is what Pinocchio's `integrate` does for `JointModelFreeFlyer`; `difference` is `log6`.
//!
//! Quaternions are renormalised after integration (a semi-implicit Euler step `q ⊕ v dt` would
//! otherwise drift off the unit sphere).
use crate::model::{idx_q, idx_v, joint_quat, v3, NB, NQ, NV};
use glam::{DMat3, DQuat, DVec3};

/// `exp` of a rotation vector as a unit quaternion.
#[inline]
fn quat_exp(w: DVec3) -> DQuat {
    let t2 = w.length_squared();
    let t = t2.sqrt();
    // sin(θ/2)/θ with its Taylor series near zero (error < 1e-17 for θ < 1e-4).
    let (s, c) = if t < 1e-4 {
        (0.5 - t2 / 48.0, 1.0 - t2 / 8.0)
    } else {
        ((0.5 * t).sin() / t, (0.5 * t).cos())
    };
    DQuat::from_xyzw(w.x * s, w.y * s, w.z * s, c)
}

/// `log` of a unit quaternion as a rotation vector with angle in [0, π].
#[inline]
fn quat_log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let xyz = DVec3::new(q.x, q.y, q.z);
    let s = xyz.length();
    // θ = 2 atan2(s, w); ω = xyz θ / s, with θ/s → 2/w (1 − s²/(3 w²)) as s → 0.
    let k = if s < 1e-8 {
        2.0 / q.w * (1.0 - s * s / (3.0 * q.w * q.w))
    } else {
        2.0 * s.atan2(q.w) / s
    };
    xyz * k
}

/// `[a]× b` twice: `a × (a × b)`.
#[inline]
fn cross2(a: DVec3, b: DVec3) -> DVec3 {
    a.cross(a.cross(b))
}

/// `V(ω) v` of the SE(3) exponential.
fn se3_v(w: DVec3, v: DVec3) -> DVec3 {
    let t2 = w.length_squared();
    let t = t2.sqrt();
    // Taylor series below θ = 0.01 (the closed forms cancel catastrophically there; the series'
    // next terms are below 1e-17).
    let (a, b) = if t < 1e-2 {
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
        )
    } else {
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    v + w.cross(v) * a + cross2(w, v) * b
}

/// `V(ω)⁻¹ p` (the inverse of [`se3_v`]): `V⁻¹ = I − ½ [ω]× + (1/θ²)(1 − θ sin θ / (2 (1 − cos θ))) [ω]×²`.
fn se3_v_inv(w: DVec3, p: DVec3) -> DVec3 {
    let t2 = w.length_squared();
    let t = t2.sqrt();
    let c = if t < 1e-2 {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        (1.0 - t * t.sin() / (2.0 * (1.0 - t.cos()))) / t2
    };
    p - w.cross(p) * 0.5 + cross2(w, p) * c
}

fn put_quat(q: &mut [f64; NQ], b: usize, r: DQuat) {
    let i = idx_q(b) + if b == 0 { 3 } else { 0 };
    q[i] = r.x;
    q[i + 1] = r.y;
    q[i + 2] = r.z;
    q[i + 3] = r.w;
}

/// `q ⊕ v`: the configuration reached from `q` by following the constant tangent vector `v` for
/// unit time (`v` is typically `q̇ dt`): `(q [NQ], v [NV]) => out [NQ]`.
pub fn integrate(q: &[f64; NQ], v: &[f64; NV], out: &mut [f64; NQ]) {
    // Root: M1 = M0 exp6(v_lin, v_ang).
    let r0 = joint_quat(q, 0);
    let (lin, ang) = (v3(v, 0), v3(v, 3));
    let p = se3_v(ang, lin);
    let p1 = DVec3::new(q[0], q[1], q[2]) + DMat3::from_quat(r0) * p;
    out[0] = p1.x;
    out[1] = p1.y;
    out[2] = p1.z;
    put_quat(out, 0, (r0 * quat_exp(ang)).normalize());
    for b in 1..NB {
        let r = joint_quat(q, b) * quat_exp(v3(v, idx_v(b)));
        put_quat(out, b, r.normalize());
    }
}

/// `q1 ⊖ q0`: the tangent vector `v` with `integrate(q0, v) == q1`:
/// `(q0 [NQ], q1 [NQ]) => out [NV]`.
pub fn difference(q0: &[f64; NQ], q1: &[f64; NQ], out: &mut [f64; NV]) {
    let r0 = joint_quat(q0, 0);
    let r1 = joint_quat(q1, 0);
    let dr = r0.conjugate() * r1;
    let w = quat_log(dr);
    let dp = DMat3::from_quat(r0).transpose()
        * (DVec3::new(q1[0], q1[1], q1[2]) - DVec3::new(q0[0], q0[1], q0[2]));
    let lin = se3_v_inv(w, dp);
    out[0..3].copy_from_slice(&lin.to_array());
    out[3..6].copy_from_slice(&w.to_array());
    for b in 1..NB {
        let w = quat_log(joint_quat(q0, b).conjugate() * joint_quat(q1, b));
        let i = idx_v(b);
        out[i..i + 3].copy_from_slice(&w.to_array());
    }
}

/// Renormalise every quaternion of `q` in place (positions untouched).
pub fn normalize(q: &mut [f64; NQ]) {
    for b in 0..NB {
        let r = joint_quat(q, b).normalize();
        put_quat(q, b, r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_log_round_trip_including_small_angles() {
        for w in [
            DVec3::new(0.3, -1.2, 2.0),
            DVec3::new(1e-7, 2e-7, -1e-7),
            DVec3::new(1e-3, 0.0, 0.0),
            DVec3::ZERO,
        ] {
            let back = quat_log(quat_exp(w));
            assert!(
                (back - w).length() < 1e-14 * (1.0 + w.length()),
                "{w} -> {back}"
            );
            let p = DVec3::new(0.5, -0.2, 0.9);
            assert!((se3_v_inv(w, se3_v(w, p)) - p).length() < 1e-13);
        }
    }
}
