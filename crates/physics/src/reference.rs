//! Kinematic frames from a pose sequence (a retargeted mocap clip or the performer): what the
//! networks would ideally predict. Used by the physical tests, the bench and `simucap bench`.
//!
//! `(poses, fps) => KinematicFrame per pose`: local rotations as they are; joint velocities by
//! backward differences of the forward-kinematics joint positions, `(p_k − p_{k−1}) fps` (the
//! velocity over the step that ends at frame k, which is what the semi-implicit Euler update
//! produces); foot contact labels (0 or 1) from foot height and speed, SIMU-Cap's rule ("velocity
//! below a threshold and height within a range"; the speed default is TransPose's 8 mm per frame at
//! 60 Hz).
use crate::contact::{contact_points, Foot};
use crate::optimiser::KinematicFrame;
use glam::Vec3;
use simucap_body::{forward_kinematics, Body, Pose, NUM_JOINTS};

/// Thresholds of the contact labels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLabels {
    /// The foot's lowest contact point is at most this high above the floor, m.
    pub max_height: f32,
    /// ... and moves horizontally at most this fast, m/s.
    pub max_speed: f32,
}

impl Default for ContactLabels {
    fn default() -> Self {
        ContactLabels {
            max_height: 0.04,
            max_speed: 0.008 * 60.0,
        }
    }
}

/// World positions of the eight contact points (physics QP order) for a pose.
pub fn contact_positions(body: &Body, pose: &Pose, foot_half_width: f64) -> [Vec3; 8] {
    let g = forward_kinematics(body, pose);
    let pts = contact_points(body, foot_half_width);
    pts.map(|p| {
        let a = p.foot.ankle().index();
        g.positions[a] + g.rotations[a] * p.offset.as_vec3()
    })
}

/// Kinematic frames for `poses` at `fps` with the floor at `floor` (m).
pub fn frames_from_poses(
    body: &Body,
    poses: &[Pose],
    fps: f32,
    floor: f32,
    labels: ContactLabels,
) -> Vec<KinematicFrame> {
    let mut out = Vec::with_capacity(poses.len());
    let mut prev: Option<([Vec3; NUM_JOINTS], [Vec3; 8])> = None;
    for pose in poses {
        let g = forward_kinematics(body, pose);
        let c = contact_positions(body, pose, 0.0);
        let mut f = KinematicFrame::still(pose);
        f.contact = [0.0, 0.0];
        let (pp, pc) = prev.unwrap_or((g.positions, c));
        for j in 0..NUM_JOINTS {
            f.joint_velocity[j] = (g.positions[j] - pp[j]) * fps;
        }
        for foot in [Foot::Left, Foot::Right] {
            let idx = foot as usize * 4;
            // Lowest point of the foot and its horizontal speed.
            let (mut low, mut k) = (f32::INFINITY, idx);
            for i in idx..idx + 4 {
                if c[i].y < low {
                    low = c[i].y;
                    k = i;
                }
            }
            let d = c[k] - pc[k];
            let speed = (d.x * d.x + d.z * d.z).sqrt() * fps;
            let contact = low - floor <= labels.max_height && speed <= labels.max_speed;
            f.contact[foot as usize] = if contact { 1.0 } else { 0.0 };
        }
        prev = Some((g.positions, c));
        out.push(f);
    }
    out
}

/// Floor height of a pose sequence, m: the median over frames of the lowest contact point (in
/// walking the lowest point is a stance foot in almost every frame; the median ignores the few
/// frames where a retargeted toe dips below the others). The analogue of a floor calibration.
pub fn estimate_floor(body: &Body, poses: &[Pose]) -> f32 {
    let mut lows: Vec<f32> = poses
        .iter()
        .map(|p| {
            contact_positions(body, p, 0.0)
                .iter()
                .map(|c| c.y)
                .fold(f32::INFINITY, f32::min)
        })
        .filter(|y| y.is_finite())
        .collect();
    if lows.is_empty() {
        return 0.0;
    }
    lows.sort_by(f32::total_cmp);
    lows[lows.len() / 2]
}
