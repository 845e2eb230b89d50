//! BVH (Biovision Hierarchy) writer.
//!
//! - Skeleton: our 24 joints with SMPL's names, nested as [`PARENTS`] says; `OFFSET`s are the rest
//!   offsets ([`simucap_body::Body::offsets`]) in **metres** (not the centimetres many BVH tools
//!   assume: scale on import if needed), axes ours (y-up, facing +z, left = +x). The root's
//!   `OFFSET` is zero and its position channels carry its world position, so readers that add the
//!   offset and readers that replace it agree. Leaves (`L_foot`, `R_foot`, `head`, `L_hand`,
//!   `R_hand`) get an `End Site`: a quarter of their own bone, continued (the head: up to the
//!   body's height).
//! - Channels: the root has `Xposition Yposition Zposition` then its rotation channels; every
//!   other joint has three rotation channels. Rotation channels compose in the listed order
//!   (`Zrotation Xrotation Yrotation` ⇒ `R = Rz · Rx · Ry`, intrinsic, the BVH convention) and map
//!   the joint's frame into its parent's, like our local rotations.
//!
//! # Gimbal lock
//!
//! A three-angle decomposition is singular when the middle angle reaches ±90°. The order is
//! therefore chosen per joint ([`channel_order`]) so that the *middle* axis is the bone's long
//! axis at rest — roughly the twist axis, whose range is small in a human — and the first and
//! last axes carry the large flexion / abduction motions, which have no singularity of their own
//! (a combined motion can still reach it: BVH cannot avoid that for every pose; the angles stay
//! exact there, only their split between the outer axes becomes arbitrary, and the continuity step
//! below keeps them from jumping):
//! twist about x (arms, collars) → `ZXY`; about y (legs, spine, neck, head) → `XYZ`; about z (the
//! feet) → `YZX` (cyclic orders). The root's heading (yaw) has an unbounded range, so it goes
//! first: `YXZ` (singular only with the trunk horizontal, pitched ±90°).
//!
//! Angles are computed in `f64` (glam `DQuat::to_euler`), then made continuous from frame to frame
//! (of the two Euler triples of a rotation, `(a, b, c)` and `(a + 180°, 180° − b, c + 180°)`, the
//! one nearest the previous frame's, each angle shifted by whole turns; so angles may leave
//! ±180°), as importers interpolate angles linearly. Written with 6 decimals (1e-6° and 1e-6 m).
use crate::{ExportError, Take};
use glam::{DQuat, EulerRot};
use simucap_body::{Joint, NUM_JOINTS, PARENTS};
use std::f64::consts::{PI, TAU};
use std::fmt::Write as _;
use std::io::Write;

/// A BVH rotation channel order (the order the channels are listed and composed in).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EulerOrder {
    Xyz,
    Yzx,
    Zxy,
    Yxz,
}

impl EulerOrder {
    /// Axis letters in channel order.
    pub const fn axes(self) -> [char; 3] {
        match self {
            EulerOrder::Xyz => ['X', 'Y', 'Z'],
            EulerOrder::Yzx => ['Y', 'Z', 'X'],
            EulerOrder::Zxy => ['Z', 'X', 'Y'],
            EulerOrder::Yxz => ['Y', 'X', 'Z'],
        }
    }

    fn glam(self) -> EulerRot {
        match self {
            EulerOrder::Xyz => EulerRot::XYZ,
            EulerOrder::Yzx => EulerRot::YZX,
            EulerOrder::Zxy => EulerRot::ZXY,
            EulerOrder::Yxz => EulerRot::YXZ,
        }
    }
}

/// The rotation channel order of a joint (see the module docs).
pub const fn channel_order(j: Joint) -> EulerOrder {
    use Joint::*;
    match j {
        Pelvis => EulerOrder::Yxz,
        LCollar | RCollar | LShoulder | RShoulder | LElbow | RElbow | LWrist | RWrist | LHand
        | RHand => EulerOrder::Zxy,
        LAnkle | RAnkle | LFoot | RFoot => EulerOrder::Yzx,
        LHip | RHip | LKnee | RKnee | Spine1 | Spine2 | Spine3 | Neck | Head => EulerOrder::Xyz,
    }
}

fn children(j: usize) -> impl Iterator<Item = usize> {
    (0..NUM_JOINTS).filter(move |&c| PARENTS[c] == Some(j))
}

fn vec3(s: &mut String, v: [f32; 3]) {
    let _ = write!(s, "{:.6} {:.6} {:.6}", v[0], v[1], v[2]);
}

/// Depth-first order of the joints as written (the order of the motion values).
fn order() -> Vec<usize> {
    fn visit(j: usize, out: &mut Vec<usize>) {
        out.push(j);
        for c in children(j) {
            visit(c, out);
        }
    }
    let mut out = Vec::with_capacity(NUM_JOINTS);
    visit(0, &mut out);
    out
}

fn hierarchy(take: &Take, s: &mut String) {
    fn joint(take: &Take, j: usize, depth: usize, s: &mut String) {
        let ind = "\t".repeat(depth);
        let name = Joint::ALL[j].name();
        let axes = channel_order(Joint::ALL[j]).axes();
        let rot = format!(
            "{}rotation {}rotation {}rotation",
            axes[0], axes[1], axes[2]
        );
        if j == 0 {
            let _ = writeln!(s, "ROOT {name}\n{{");
            let _ = writeln!(s, "\tOFFSET 0.000000 0.000000 0.000000");
            let _ = writeln!(s, "\tCHANNELS 6 Xposition Yposition Zposition {rot}");
        } else {
            let _ = writeln!(s, "{ind}JOINT {name}\n{ind}{{");
            let _ = write!(s, "{ind}\tOFFSET ");
            vec3(s, take.body.offsets[j].to_array());
            let _ = writeln!(s, "\n{ind}\tCHANNELS 3 {rot}");
        }
        let mut leaf = true;
        for c in children(j) {
            leaf = false;
            joint(take, c, depth + 1, s);
        }
        if leaf {
            let end = if Joint::ALL[j] == Joint::Head {
                let head = take.body.rest_positions()[j];
                glam::Vec3::new(0.0, (take.body.height - head.y).max(0.01), 0.0)
            } else {
                take.body.offsets[j] * 0.25
            };
            let _ = write!(s, "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET ");
            vec3(s, end.to_array());
            let _ = writeln!(s, "\n{ind}\t}}");
        }
        let _ = writeln!(s, "{ind}}}");
    }
    s.push_str("HIERARCHY\n");
    joint(take, 0, 0, s);
}

/// Shift `x` by whole turns to lie within half a turn of `near`.
fn unwrap(x: f64, near: f64) -> f64 {
    x + TAU * ((near - x) / TAU).round()
}

/// Euler angles (radians, channel order) of `q`, continuous with `prev`.
fn euler(q: DQuat, order: EulerOrder, prev: Option<[f64; 3]>) -> [f64; 3] {
    let (a, b, c) = q.to_euler(order.glam());
    let Some(p) = prev else {
        return [a, b, c];
    };
    let cands = [[a, b, c], [a + PI, PI - b, c + PI]];
    let mut best = [a, b, c];
    let mut best_d = f64::INFINITY;
    for cand in cands {
        let u = [
            unwrap(cand[0], p[0]),
            unwrap(cand[1], p[1]),
            unwrap(cand[2], p[2]),
        ];
        let d = (0..3).map(|k| (u[k] - p[k]).abs()).sum::<f64>();
        if d < best_d {
            best_d = d;
            best = u;
        }
    }
    best
}

/// The take as BVH text.
pub fn to_bvh(take: &Take) -> Result<String, ExportError> {
    take.check()?;
    let order = order();
    let n = take.poses.len();
    let mut s = String::with_capacity(2048 + n * (order.len() * 3 + 3) * 12);
    hierarchy(take, &mut s);
    let _ = writeln!(
        s,
        "MOTION\nFrames: {n}\nFrame Time: {:.9}",
        1.0 / take.fps as f64
    );
    let mut prev: [Option<[f64; 3]>; NUM_JOINTS] = [None; NUM_JOINTS];
    for p in &take.poses {
        let mut first = true;
        let mut put = |s: &mut String, x: f64| {
            if !first {
                s.push(' ');
            }
            first = false;
            let _ = write!(s, "{x:.6}");
        };
        for x in p.root.to_array() {
            put(&mut s, x as f64);
        }
        for &j in &order {
            let q = p.local[j].as_dquat().normalize();
            let e = euler(q, channel_order(Joint::ALL[j]), prev[j]);
            prev[j] = Some(e);
            for x in e {
                put(&mut s, x.to_degrees());
            }
        }
        s.push('\n');
    }
    Ok(s)
}

/// Write the take as a BVH file.
pub fn write_bvh(take: &Take, mut out: impl Write) -> Result<(), ExportError> {
    let text = to_bvh(take)?;
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    #[test]
    fn glam_euler_is_bvh_composition() {
        // glam's intrinsic orders compose like BVH channels: XYZ = Rx · Ry · Rz.
        let (a, b, c) = (0.3f64, -1.1, 2.0);
        for o in [
            EulerOrder::Xyz,
            EulerOrder::Yzx,
            EulerOrder::Zxy,
            EulerOrder::Yxz,
        ] {
            let axis = |ch: char| match ch {
                'X' => glam::DVec3::X,
                'Y' => glam::DVec3::Y,
                _ => glam::DVec3::Z,
            };
            let ax = o.axes();
            let want = DQuat::from_axis_angle(axis(ax[0]), a)
                * DQuat::from_axis_angle(axis(ax[1]), b)
                * DQuat::from_axis_angle(axis(ax[2]), c);
            let got = DQuat::from_euler(o.glam(), a, b, c);
            assert!(want.dot(got).abs() > 1.0 - 1e-12, "{o:?}");
        }
    }

    #[test]
    fn alternative_triple_is_the_same_rotation_and_continuity_picks_it() {
        let q = DQuat::from_euler(EulerRot::ZXY, 0.5, 1.2, -0.4);
        // Previous frame near the alternative solution.
        let prev = [0.5 + PI, PI - 1.2 + 0.01, -0.4 + PI];
        let e = euler(q, EulerOrder::Zxy, Some(prev));
        assert!((e[1] - (PI - 1.2)).abs() < 1e-9, "{e:?}");
        let back = DQuat::from_euler(EulerRot::ZXY, e[0], e[1], e[2]);
        assert!(back.dot(q).abs() > 1.0 - 1e-12);
    }
}
