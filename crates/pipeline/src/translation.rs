//! Root translation without physics (the `kinematic` configuration), TransPose-style (Yi et al.
//! 2021, sec. 3.3 "translation estimation"): two estimates of the root's displacement per frame,
//! blended by the contact confidence.
//!
//! 1. **Foot lock**: the foot with the higher contact probability is assumed planted, so the root
//!    moves by minus that foot's displacement relative to the root (positions from forward kinematics
//!    of the predicted pose with the root at the origin): `d_foot = p_f(t−1) − p_f(t)`.
//! 2. **Velocity**: the VEN's root velocity (joint 0 of `jvel`, rotated to the world) over one frame:
//!    `d_vel = v_root / fps`.
//!
//! `d = w d_foot + (1 − w) d_vel` with `w = clamp((max(c) − 0.5) / (0.9 − 0.5), 0, 1)`
//! (TransPose's contact-probability thresholds 0.5 and 0.9). Feet are SMPL joints 10 and 11
//! (L_foot, R_foot), as in TransPose.
use glam::Vec3;
use simucap_body::Joint;

/// Contact probability below which the foot lock has no weight.
pub const LOCK_LOW: f32 = 0.5;
/// Contact probability from which the foot lock has full weight.
pub const LOCK_HIGH: f32 = 0.9;
/// The joints whose positions are locked, `[left, right]`.
pub const FEET: [Joint; 2] = [Joint::LFoot, Joint::RFoot];

/// State of the foot-lock integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootLock {
    /// Root position, world, m.
    pub root: Vec3,
    /// Root-relative foot positions of the previous frame (world orientation).
    prev_feet: [Vec3; 2],
}

impl FootLock {
    /// Starts at `root` with the feet at `feet` (root-relative).
    pub fn new(root: Vec3, feet: [Vec3; 2]) -> FootLock {
        FootLock {
            root,
            prev_feet: feet,
        }
    }

    /// Weight of the foot lock for contact probabilities `c`.
    pub fn weight(c: [f32; 2]) -> f32 {
        let m = c[0].max(c[1]);
        if !m.is_finite() {
            return 0.0;
        }
        ((m - LOCK_LOW) / (LOCK_HIGH - LOCK_LOW)).clamp(0.0, 1.0)
    }

    /// One frame: root-relative foot positions now, contact probabilities, the root velocity
    /// estimate (world, m/s) and the frame time `dt` (s). Returns the new root position.
    pub fn step(
        &mut self,
        feet: [Vec3; 2],
        contact: [f32; 2],
        root_velocity: Vec3,
        dt: f32,
    ) -> Vec3 {
        let foot = if contact[1] > contact[0] { 1 } else { 0 };
        let d_foot = self.prev_feet[foot] - feet[foot];
        let d_vel = if root_velocity.is_finite() {
            root_velocity * dt
        } else {
            Vec3::ZERO
        };
        let w = Self::weight(contact);
        let d = d_foot * w + d_vel * (1.0 - w);
        if d.is_finite() {
            self.root += d;
        }
        if feet[0].is_finite() && feet[1].is_finite() {
            self.prev_feet = feet;
        }
        self.root
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planted_foot_moves_the_root_by_its_relative_displacement() {
        let mut t = FootLock::new(
            Vec3::ZERO,
            [Vec3::new(0.1, -0.9, 0.0), Vec3::new(-0.1, -0.9, 0.0)],
        );
        // Left foot planted, relative position moves back by 5 cm: the root moves forward 5 cm,
        // whatever the velocity estimate says.
        let r = t.step(
            [Vec3::new(0.1, -0.9, -0.05), Vec3::new(-0.1, -0.9, 0.2)],
            [1.0, 0.0],
            Vec3::new(0.0, 0.0, 100.0),
            1.0 / 60.0,
        );
        assert!((r - Vec3::new(0.0, 0.0, 0.05)).length() < 1e-6, "{r}");
    }

    #[test]
    fn no_contact_integrates_the_velocity() {
        let mut t = FootLock::new(Vec3::ONE, [Vec3::ZERO; 2]);
        let r = t.step([Vec3::X; 2], [0.2, 0.3], Vec3::new(0.6, 0.0, 0.0), 0.5);
        assert!((r - Vec3::new(1.3, 1.0, 1.0)).length() < 1e-6, "{r}");
        assert_eq!(FootLock::weight([0.7, 0.1]), 0.5);
        assert_eq!(FootLock::weight([f32::NAN, f32::NAN]), 0.0);
    }
}
