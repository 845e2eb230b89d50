//! Forward kinematics (positions, velocities, accelerations; Featherstone 2008 §4.4 and the forward
//! pass of Table 5.1), world-aligned frame / point Jacobians (the geometric Jacobian, built column
//! by column from each supporting joint's axes in the world frame: column = `[a × (p − o); a]` for
//! a rotation axis `a` through the joint origin `o`), the `J̇ v` term (the classical
//! acceleration of a point at the current velocity with q̈ = 0) and the centre of mass with its
//! Jacobian.
//!
//! "World-aligned" (Pinocchio's `LOCAL_WORLD_ALIGNED`): the velocity of a point (or frame origin)
//! attached to a body, with components along the world axes. Jacobian rows are
//! `[linear x, y, z, angular x, y, z]` for [`frame_jacobian`]; [`point_jacobian`] gives the linear
//! rows only.
use crate::model::{idx_v, joint_placements, v3, Data, Model, NB, NQ, NV};
use crate::spatial::Motion;
use glam::DVec3;
use simucap_body::Joint;

fn fk_placements(model: &Model, data: &mut Data, q: &[f64; NQ]) {
    joint_placements(model, data, q);
    data.o_mi[0] = data.li_mi[0];
    for b in 1..NB {
        let p = model.parents[b];
        data.o_mi[b] = data.o_mi[p].compose(&data.li_mi[b]);
    }
}

/// Positions: `q [NQ] => data.li_mi, data.o_mi` (placement of every body in its parent and in the
/// world). Needed before [`frame_jacobian`], [`point_jacobian`], [`point_position`],
/// [`center_of_mass`], [`jacobian_center_of_mass`].
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64; NQ]) {
    fk_placements(model, data, q);
}

/// Positions and velocities; the accelerations left in `data.a` are the velocity-product (bias)
/// accelerations with q̈ = 0, so [`frame_classical_acceleration`] then gives `J̇ v`:
/// `(q [NQ], v [NV]) => data.o_mi, data.v, data.a`.
pub fn forward_kinematics_v(model: &Model, data: &mut Data, q: &[f64; NQ], v: &[f64; NV]) {
    forward_kinematics_va(model, data, q, v, &[0.0; NV]);
}

/// Positions, velocities and accelerations (without gravity), body frame:
/// `(q [NQ], v [NV], a [NV]) => data.o_mi, data.v, data.a`.
pub fn forward_kinematics_va(
    model: &Model,
    data: &mut Data,
    q: &[f64; NQ],
    v: &[f64; NV],
    a: &[f64; NV],
) {
    fk_placements(model, data, q);
    data.v[0] = Motion {
        lin: v3(v, 0),
        ang: v3(v, 3),
    };
    data.a[0] = Motion {
        lin: v3(a, 0),
        ang: v3(a, 3),
    };
    for b in 1..NB {
        let p = model.parents[b];
        let x = data.li_mi[b];
        let w = v3(v, idx_v(b));
        let vb = x.inv_act_motion(data.v[p])
            + Motion {
                ang: w,
                lin: DVec3::ZERO,
            };
        let mut ab = x.inv_act_motion(data.a[p]) + vb.cross_ang(w);
        ab.ang += v3(a, idx_v(b));
        data.v[b] = vb;
        data.a[b] = ab;
    }
}

/// World position of the point at `offset` (body frame, m) on `body`. After [`forward_kinematics`].
pub fn point_position(data: &Data, body: Joint, offset: DVec3) -> DVec3 {
    data.o_mi[body.index()].act_point(offset)
}

/// World-aligned velocity of the point at `offset` on `body`: angular (world axes, rad/s) and the
/// point's linear velocity (m/s). After [`forward_kinematics_v`] or [`forward_kinematics_va`].
pub fn frame_velocity(data: &Data, body: Joint, offset: DVec3) -> Motion {
    let b = body.index();
    let vb = data.v[b];
    let r = data.o_mi[b].rot;
    Motion {
        ang: r * vb.ang,
        lin: r * (vb.lin + vb.ang.cross(offset)),
    }
}

/// World-aligned *classical* acceleration of the point at `offset` on `body`: angular acceleration
/// (rad/s²) and the point's linear acceleration `d²p/dt²` (m/s²), i.e. `J a + J̇ v`. After
/// [`forward_kinematics_v`] (then it is `J̇ v`, the term a contact constraint `J q̈ + J̇ v = 0`
/// needs) or [`forward_kinematics_va`].
///
/// From the spatial acceleration `(ω̇, a_o)` and velocity `(ω, v_o)` of the body at its origin: the
/// body-fixed point at `r` has `p̈ = a_o + ω̇ × r + ω × (v_o + ω × r)` (Featherstone §2.11).
pub fn frame_classical_acceleration(data: &Data, body: Joint, offset: DVec3) -> Motion {
    let b = body.index();
    let (vb, ab) = (data.v[b], data.a[b]);
    let r = data.o_mi[b].rot;
    let vp = vb.lin + vb.ang.cross(offset);
    let lin = ab.lin + ab.ang.cross(offset) + vb.ang.cross(vp);
    Motion {
        ang: r * ab.ang,
        lin: r * lin,
    }
}

/// Columns of the world-aligned Jacobian of the point `p` (world) moved by the joint of body `j`,
/// written into `out` rows (3 linear, then 3 angular if `out` has 6 rows).
#[inline(always)]
fn write_columns<const R: usize>(data: &Data, j: usize, p: DVec3, out: &mut [[f64; NV]; R]) {
    let x = &data.o_mi[j];
    let d = p - x.trans;
    let iv = idx_v(j);
    if j == 0 {
        // Free-flyer: local linear velocity moves the point along the root's axes; local angular
        // velocity about the root's axes through the root origin.
        for k in 0..3 {
            let axis = x.rot.col(k);
            let lin_ang = axis.cross(d);
            for r in 0..3 {
                out[r][k] = axis[r];
                out[r][3 + k] = lin_ang[r];
            }
            if R == 6 {
                for r in 0..3 {
                    out[3 + r][k] = 0.0;
                    out[3 + r][3 + k] = axis[r];
                }
            }
        }
    } else {
        // Spherical: angular velocity about the joint frame's axes through its origin.
        for k in 0..3 {
            let axis = x.rot.col(k);
            let lin = axis.cross(d);
            for r in 0..3 {
                out[r][iv + k] = lin[r];
            }
            if R == 6 {
                for r in 0..3 {
                    out[3 + r][iv + k] = axis[r];
                }
            }
        }
    }
}

fn jacobian_rows<const R: usize>(
    model: &Model,
    data: &Data,
    body: Joint,
    offset: DVec3,
    out: &mut [[f64; NV]; R],
) {
    for row in out.iter_mut() {
        row.fill(0.0);
    }
    let b = body.index();
    let p = data.o_mi[b].act_point(offset);
    let mut j = b;
    loop {
        write_columns(data, j, p, out);
        if j == 0 {
            break;
        }
        j = model.parents[j];
    }
}

/// World-aligned Jacobian of the frame at `offset` (body frame, m; axes parallel to the body's) on
/// `body`: `out` (6 × NV, row-major) maps `v` to `[point linear velocity; angular velocity]`, both
/// in world axes. Columns of joints that do not support `body` are zero. After
/// [`forward_kinematics`].
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    body: Joint,
    offset: DVec3,
    out: &mut [[f64; NV]; 6],
) {
    jacobian_rows(model, data, body, offset, out);
}

/// World-aligned linear Jacobian of the point at `offset` on `body`: `out` (3 × NV) maps `v` to the
/// point's world velocity (a foot contact point's Jacobian). After [`forward_kinematics`].
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    body: Joint,
    offset: DVec3,
    out: &mut [[f64; NV]; 3],
) {
    jacobian_rows(model, data, body, offset, out);
}

/// Centre of mass of the whole body in the world, m: `data.o_mi => data.com` (also returned), and
/// the subtree masses and first moments. After [`forward_kinematics`].
pub fn center_of_mass(model: &Model, data: &mut Data) -> DVec3 {
    for b in 0..NB {
        let i = &model.inertias[b];
        data.subtree_mass[b] = i.mass;
        data.subtree_mc[b] = data.o_mi[b].act_point(i.com()) * i.mass;
    }
    for b in (1..NB).rev() {
        let p = model.parents[b];
        data.subtree_mass[p] += data.subtree_mass[b];
        let mc = data.subtree_mc[b];
        data.subtree_mc[p] += mc;
    }
    data.com = data.subtree_mc[0] / data.subtree_mass[0].max(f64::MIN_POSITIVE);
    data.com
}

/// Jacobian of the centre of mass (3 × NV, world): `out · v` is the CoM velocity. Each joint's
/// column is its axis crossed with the lever to its subtree's centre of mass, weighted by the
/// subtree's share of the mass. Also computes [`center_of_mass`]. After [`forward_kinematics`].
pub fn jacobian_center_of_mass(model: &Model, data: &mut Data, out: &mut [[f64; NV]; 3]) -> DVec3 {
    let com = center_of_mass(model, data);
    let total = data.subtree_mass[0].max(f64::MIN_POSITIVE);
    for j in 0..NB {
        let x = &data.o_mi[j];
        let share = data.subtree_mass[j] / total;
        let lever = data.subtree_mc[j] / data.subtree_mass[j].max(f64::MIN_POSITIVE) - x.trans;
        let iv = idx_v(j);
        for k in 0..3 {
            let axis = x.rot.col(k);
            let lin = axis.cross(lever) * share;
            if j == 0 {
                for r in 0..3 {
                    out[r][k] = axis[r];
                    out[r][3 + k] = lin[r];
                }
            } else {
                for r in 0..3 {
                    out[r][iv + k] = lin[r];
                }
            }
        }
    }
    com
}
