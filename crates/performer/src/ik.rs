//! Two-bone leg IK used by foot locking: move a foot horizontally by a given correction while
//! keeping its global orientation (so the sole stays as flat as the activity made it).
//!
//! (pose, foot, Δ) => pose with hip and knee re-solved so the ankle reaches ankle + Δ, and the
//! ankle re-solved to the original global foot rotation. The knee angle is found by bisection on
//! the hip–ankle distance (it is monotonic in the flexion for any offsets that are nearly collinear
//! in the rest pose, which holds for our skeleton), and the hip is rotated by the shortest arc that
//! takes the current hip→ankle direction onto the wanted one (the knee keeps pointing forwards) —
//! the usual analytic two-bone solution (e.g. Kulpa & Multon, "Fast inverse kinematics and
//! kinetics solver for human-like figures", Humanoids 2005, §3).
use glam::{Quat, Vec3};
use simucap_body::{forward_kinematics, Body, Joint, Pose};

/// Largest knee flexion the IK may use, radians (~150°).
const MAX_KNEE: f32 = 2.6;

/// Returns the part of `delta` the leg could not reach (target − achieved ankle position).
pub(crate) fn place_foot(body: &Body, pose: &mut Pose, foot: usize, delta: Vec3) -> Vec3 {
    let (hip, knee, ankle) = if foot == 0 {
        (Joint::LHip, Joint::LKnee, Joint::LAnkle)
    } else {
        (Joint::RHip, Joint::RKnee, Joint::RAnkle)
    };
    let g = forward_kinematics(body, pose);
    let (hi, ki, ai) = (hip.index(), knee.index(), ankle.index());
    let parent_rot = g.rotations[Joint::Pelvis.index()];
    let foot_rot = g.rotations[ai];
    let h = g.positions[hi];
    let target = g.positions[ai] + delta;
    let want = target - h;
    let d = want.length();
    if !(d.is_finite() && d > 1e-4) {
        return Vec3::ZERO;
    }
    let k_off = body.offsets[ki];
    let a_off = body.offsets[ai];
    let reach = |flex: f32| (k_off + Quat::from_rotation_x(flex) * a_off).length();
    // Bisection: reach(flex) decreases with flexion on [0, MAX_KNEE].
    let (mut lo, mut hi_f) = (0.0f32, MAX_KNEE);
    if d >= reach(0.0) {
        hi_f = 0.0;
    } else if d <= reach(MAX_KNEE) {
        lo = MAX_KNEE;
    } else {
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi_f);
            if reach(mid) > d {
                lo = mid;
            } else {
                hi_f = mid;
            }
        }
    }
    let flex = 0.5 * (lo + hi_f);
    let q_knee = Quat::from_rotation_x(flex);
    let hip_rot = g.rotations[hi];
    let v = hip_rot * (k_off + q_knee * a_off);
    let arc = Quat::from_rotation_arc(v.normalize(), want / d);
    let new_hip = (arc * hip_rot).normalize();
    pose.local[hi] = (parent_rot.inverse() * new_hip).normalize();
    pose.local[ki] = q_knee;
    pose.local[ai] = ((new_hip * q_knee).inverse() * foot_rot).normalize();
    let achieved = h + new_hip * (k_off + q_knee * a_off);
    target - achieved
}
