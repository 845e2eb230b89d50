//! Foot-contact labels: `(body, poses, fps) => [left, right]` per frame.
//!
//! A foot is in contact when **both** hold:
//!
//! 1. **Speed**: the foot joint (`L_foot` / `R_foot`, the ball of the foot) moves slower than
//!    `speed_max`. TransPose (Yi et al. 2021, §3.3 / code) labels a foot as in contact when it moves
//!    less than 0.008 m between frames at 60 Hz; we state that threshold as a speed,
//!    0.008 m × 60 Hz = **0.48 m/s**, so it means the same at any frame rate. The speed is the
//!    backward difference `|p(t) − p(t−1)| · fps` (forward at frame 0), as TransPose does.
//! 2. **Height** (SIMU-Cap's addition): the foot joint is at most `height_max` above the floor.
//!    A slow foot is not necessarily on the ground: a leg held up, the top of a slow knee raise,
//!    a foot resting on the other knee while sitting, or both feet during the flight phase at the
//!    apex of a jump move slowly but carry no load; the physics stage must not pin them. The
//!    default 0.10 m above the foot joint's standing height allows for heel-first landing, toe-off
//!    and mocap floor error of a few centimetres while rejecting a lifted foot.
//!
//! The floor level is, by default, estimated per sequence as the 2nd percentile of the lower of the
//! two foot-joint heights (so clips whose floor is not at y = 0 still work, and a few bad frames do
//! not move it); heights are measured from that level. Supply [`Floor::Fixed`] when it is known.
//! Caveat: a sequence in which the feet never touch the ground (all flight) has no floor to find;
//! use [`Floor::Fixed`] there.
use glam::Vec3;
use simucap_body::{forward_kinematics, Body, Joint, Pose};

/// Where the floor is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Floor {
    /// Estimated per sequence: 2nd percentile of the lower foot joint's height (robust to a few
    /// bad frames).
    Auto,
    /// The foot joint's height when standing on the floor (world y), metres.
    Fixed(f32),
}

/// Contact thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactConfig {
    /// Speed threshold, m/s (TransPose: 0.008 m/frame at 60 Hz = 0.48 m/s).
    pub speed_max: f32,
    /// Height window above the floor level, m.
    pub height_max: f32,
    pub floor: Floor,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            speed_max: 0.008 * 60.0,
            height_max: 0.10,
            floor: Floor::Auto,
        }
    }
}

/// Contact labels `[left, right]` with the default thresholds.
pub fn contact_labels(body: &Body, poses: &[Pose], fps: f32) -> Vec<[bool; 2]> {
    contact_labels_with(body, poses, fps, &ContactConfig::default())
}

/// Contact labels with explicit thresholds.
pub fn contact_labels_with(
    body: &Body,
    poses: &[Pose],
    fps: f32,
    cfg: &ContactConfig,
) -> Vec<[bool; 2]> {
    let feet: Vec<[Vec3; 2]> = poses
        .iter()
        .map(|p| {
            let g = forward_kinematics(body, p);
            [
                g.positions[Joint::LFoot.index()],
                g.positions[Joint::RFoot.index()],
            ]
        })
        .collect();
    contacts_from_positions(&feet, fps, cfg, 1)
}

/// Contact labels from foot positions (`[left, right]` per frame); `up` is the index of the up
/// axis (1 for the project's y-up world).
pub fn contacts_from_positions(
    feet: &[[Vec3; 2]],
    fps: f32,
    cfg: &ContactConfig,
    up: usize,
) -> Vec<[bool; 2]> {
    let up = up.min(2);
    let floor = match cfg.floor {
        Floor::Fixed(y) => y,
        Floor::Auto => estimate_floor(feet, up),
    };
    (0..feet.len())
        .map(|t| {
            let (a, b) = if t == 0 {
                (0, 1.min(feet.len() - 1))
            } else {
                (t - 1, t)
            };
            std::array::from_fn(|s| {
                let speed = (feet[b][s] - feet[a][s]).length() * fps;
                let h = feet[t][s][up] - floor;
                speed < cfg.speed_max && h <= cfg.height_max
            })
        })
        .collect()
}

fn estimate_floor(feet: &[[Vec3; 2]], up: usize) -> f32 {
    let mut lows: Vec<f32> = feet
        .iter()
        .map(|f| f[0][up].min(f[1][up]))
        .filter(|h| h.is_finite())
        .collect();
    if lows.is_empty() {
        return 0.0;
    }
    lows.sort_by(f32::total_cmp);
    lows[(lows.len() - 1) * 2 / 100]
}
