//! Angle-level pose description ([`Rig`]) and its conversion to local joint rotations.
//!
//! Activities describe a pose the way a gait lab reports it — sagittal flexion angles, pelvis tilt,
//! trunk lean — in degrees, and [`Rig::local_rotations`] turns that into the body model's local rotations
//! (joint → parent, rest pose = identity, y-up, body facing +z, left = +x; see `simucap_body`).
//!
//! Sign conventions (derived from the rest frame; every activity uses only these helpers):
//! - hip flexion (thigh forward, towards +z) = rotation about x by **−θ**;
//! - knee flexion (shank backwards) = rotation about x by **+θ** (both sides);
//! - trunk forward lean = rotation about x by **+θ**;
//! - foot pitch, toes down = rotation about x by **+θ**;
//! - left hip abduction (foot outwards, +x) = rotation about z by **+θ**, right hip by **−θ**.
//!
//! The ankle is not given as an angle: the activity gives the *global* pitch of the foot relative
//! to the heading (flat in stance, toes up at heel strike, heel raised at push-off), and the ankle's
//! local rotation is solved so the chain pelvis · hip · knee · ankle reaches it. This keeps the
//! stance foot flat on the floor whatever the leg angles are, which the ground contact in
//! `lib.rs` relies on.
use glam::{EulerRot, Quat, Vec3};
use simucap_body::{Joint, NUM_JOINTS};

/// Rotation about x by `deg` degrees.
pub(crate) fn rx(deg: f32) -> Quat {
    Quat::from_rotation_x(deg.to_radians())
}
/// Rotation about y by `deg` degrees.
pub(crate) fn ry(deg: f32) -> Quat {
    Quat::from_rotation_y(deg.to_radians())
}
/// Rotation about z by `deg` degrees.
pub(crate) fn rz(deg: f32) -> Quat {
    Quat::from_rotation_z(deg.to_radians())
}

/// Yaw · pitch · roll (about y, then x, then z in the rotated frame), degrees.
pub(crate) fn ypr(yaw: f32, pitch: f32, roll: f32) -> Quat {
    Quat::from_euler(
        EulerRot::YXZ,
        yaw.to_radians(),
        pitch.to_radians(),
        roll.to_radians(),
    )
}

/// Side index: 0 = left, 1 = right.
pub(crate) const L: usize = 0;
pub(crate) const R: usize = 1;

/// Sign that mirrors a left-side lateral rotation (about y or z) to the right side.
pub(crate) fn mirror(side: usize) -> f32 {
    if side == L {
        1.0
    } else {
        -1.0
    }
}

/// Upper arm: lowered `down` degrees from the T-pose towards the side of the body, then swung
/// `flex` degrees forwards (shoulder flexion, in the parent frame).
pub(crate) fn arm(side: usize, down: f32, flex: f32) -> Quat {
    rx(-flex) * rz(-down * mirror(side))
}

/// Elbow flexion for an arm that hangs down (bends the forearm forwards), degrees.
pub(crate) fn elbow(side: usize, flex: f32) -> Quat {
    ry(-flex * mirror(side))
}

/// A pose described by angles (degrees). Arrays are indexed `[left, right]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rig {
    /// Pelvis (yaw, pitch forwards, roll towards the left side up), excluding the heading.
    pub pelvis: Vec3,
    /// Whole-trunk (yaw, forward lean, roll), spread over spine1..spine3.
    pub trunk: Vec3,
    /// Neck + head (yaw, pitch down, roll), spread over neck and head.
    pub head: Vec3,
    /// Hip (flexion, abduction, external rotation).
    pub hip: [Vec3; 2],
    /// Knee flexion.
    pub knee: [f32; 2],
    /// Foot global (pitch toes-down, yaw outwards) relative to the heading.
    pub foot: [[f32; 2]; 2],
    /// Collar elevation (shoulder shrug, positive up).
    pub collar: [f32; 2],
    /// Shoulder local rotation.
    pub shoulder: [Quat; 2],
    /// Elbow local rotation.
    pub elbow: [Quat; 2],
    /// Wrist local rotation.
    pub wrist: [Quat; 2],
}

impl Rig {
    /// Relaxed standing: arms hanging at the sides, elbows slightly bent, feet flat.
    pub(crate) fn standing() -> Rig {
        Rig {
            pelvis: Vec3::ZERO,
            trunk: Vec3::ZERO,
            head: Vec3::ZERO,
            hip: [Vec3::new(0.0, 2.0, 3.0); 2],
            knee: [2.0; 2],
            foot: [[0.0, 5.0]; 2],
            collar: [0.0; 2],
            shoulder: [arm(L, 78.0, 4.0), arm(R, 78.0, 4.0)],
            elbow: [elbow(L, 12.0), elbow(R, 12.0)],
            wrist: [Quat::IDENTITY; 2],
        }
    }

    /// Local joint rotations (index = `Joint as usize`); the root's entry is the pelvis tilt
    /// *without* the heading (the performer multiplies the heading on).
    pub(crate) fn local_rotations(&self) -> [Quat; NUM_JOINTS] {
        let mut q = [Quat::IDENTITY; NUM_JOINTS];
        let pelvis = ypr(self.pelvis.x, self.pelvis.y, self.pelvis.z);
        q[Joint::Pelvis.index()] = pelvis;
        for (j, frac) in [
            (Joint::Spine1, 0.4),
            (Joint::Spine2, 0.3),
            (Joint::Spine3, 0.3),
        ] {
            q[j.index()] = ypr(
                self.trunk.x * frac,
                self.trunk.y * frac,
                self.trunk.z * frac,
            );
        }
        for j in [Joint::Neck, Joint::Head] {
            q[j.index()] = ypr(self.head.x * 0.5, self.head.y * 0.5, self.head.z * 0.5);
        }
        let legs = [
            (Joint::LHip, Joint::LKnee, Joint::LAnkle),
            (Joint::RHip, Joint::RKnee, Joint::RAnkle),
        ];
        for (side, (hip, knee, ankle)) in legs.into_iter().enumerate() {
            let h = self.hip[side];
            let m = mirror(side);
            let qh = ry(h.z * m) * rz(h.y * m) * rx(-h.x);
            let qk = rx(self.knee[side].max(0.0));
            let [pitch, yaw] = self.foot[side];
            let foot_global = ry(yaw * m) * rx(pitch);
            // Solve the ankle so pelvis · hip · knee · ankle = foot_global (heading excluded).
            let chain = pelvis * qh * qk;
            q[hip.index()] = qh;
            q[knee.index()] = qk;
            q[ankle.index()] = (chain.inverse() * foot_global).normalize();
        }
        let arms = [
            (
                Joint::LCollar,
                Joint::LShoulder,
                Joint::LElbow,
                Joint::LWrist,
            ),
            (
                Joint::RCollar,
                Joint::RShoulder,
                Joint::RElbow,
                Joint::RWrist,
            ),
        ];
        for (side, (collar, shoulder, elb, wrist)) in arms.into_iter().enumerate() {
            q[collar.index()] = rz(self.collar[side] * mirror(side));
            q[shoulder.index()] = self.shoulder[side];
            q[elb.index()] = self.elbow[side];
            q[wrist.index()] = self.wrist[side];
        }
        q
    }
}

/// A periodic curve through keyframes `(phase, value)`, phases in `[0, 1)` ascending: cubic
/// Hermite interpolation with Catmull-Rom (finite-difference) tangents, wrapping at 1.
pub(crate) fn periodic(keys: &[(f32, f32)], phase: f32) -> f32 {
    let n = keys.len();
    if n == 0 {
        return 0.0;
    }
    if n == 1 {
        return keys[0].1;
    }
    let p = phase.rem_euclid(1.0);
    // Segment i: keys[i] .. keys[i+1] (wrapping); find the last key with phase <= p.
    let i = keys.iter().rposition(|k| k.0 <= p).unwrap_or(n - 1);
    let key = |k: isize| -> (f32, f32) {
        let w = k.rem_euclid(n as isize) as usize;
        let turns = k.div_euclid(n as isize) as f32;
        (keys[w].0 + turns, keys[w].1)
    };
    let i = i as isize;
    let (t0, v0) = key(i);
    let (t1, v1) = key(i + 1);
    let (tm, vm) = key(i - 1);
    let (t2, v2) = key(i + 2);
    let p = if p < t0 { p + 1.0 } else { p };
    let h = (t1 - t0).max(1e-6);
    let m0 = (v1 - vm) / (t1 - tm).max(1e-6) * h;
    let m1 = (v2 - v0) / (t2 - t0).max(1e-6) * h;
    let s = ((p - t0) / h).clamp(0.0, 1.0);
    let s2 = s * s;
    let s3 = s2 * s;
    (2.0 * s3 - 3.0 * s2 + 1.0) * v0
        + (s3 - 2.0 * s2 + s) * m0
        + (-2.0 * s3 + 3.0 * s2) * v1
        + (s3 - s2) * m1
}

/// Smoothstep 3s² − 2s³ on `[0, 1]` (clamped).
pub(crate) fn smooth(s: f32) -> f32 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_hits_keys_and_wraps() {
        let keys = [(0.0, 1.0), (0.3, 5.0), (0.7, -2.0)];
        for (t, v) in keys {
            assert!((periodic(&keys, t) - v).abs() < 1e-5);
        }
        assert!((periodic(&keys, 1.0) - 1.0).abs() < 1e-5);
        assert!((periodic(&keys, 0.999) - periodic(&keys, -0.001)).abs() < 1e-4);
        // Continuous across the wrap.
        assert!((periodic(&keys, 0.9999) - 1.0).abs() < 1e-2);
    }

    #[test]
    fn sign_conventions() {
        // Hip flexion moves the knee forwards (+z).
        let thigh = rx(-30.0) * Vec3::NEG_Y;
        assert!(thigh.z > 0.4);
        // Left arm lowered hangs down.
        let a = arm(L, 90.0, 0.0) * Vec3::X;
        assert!((a - Vec3::NEG_Y).length() < 1e-5);
        let a = arm(R, 90.0, 0.0) * Vec3::NEG_X;
        assert!((a - Vec3::NEG_Y).length() < 1e-5);
        // Elbow flexion of a hanging arm brings the forearm forwards.
        let f = arm(L, 90.0, 0.0) * elbow(L, 90.0) * Vec3::X;
        assert!((f - Vec3::Z).length() < 1e-5);
        let f = arm(R, 90.0, 0.0) * elbow(R, 90.0) * Vec3::NEG_X;
        assert!((f - Vec3::Z).length() < 1e-5);
        // Trunk lean moves the head forwards.
        assert!((rx(10.0) * Vec3::Y).z > 0.1);
    }
}
