//! Foot contact points: heel and toe of each foot ([`simucap_body::Body::foot_contact_points`], in
//! the ankle frame), each widened into a medial and a lateral point by
//! [`crate::PhysicsConfig::foot_half_width`] along the ankle frame's x axis (the body's left).
use crate::qp::{NP, NP_FOOT};
use glam::DVec3;
use simucap_body::{Body, Joint};

/// Which foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Foot {
    Left = 0,
    Right = 1,
}

impl Foot {
    /// The joint whose frame carries the foot's contact points.
    pub const fn ankle(self) -> Joint {
        match self {
            Foot::Left => Joint::LAnkle,
            Foot::Right => Joint::RAnkle,
        }
    }
}

/// One contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPoint {
    pub foot: Foot,
    /// Offset in the ankle frame, m.
    pub offset: DVec3,
    /// Human-readable name (logs, plots).
    pub name: &'static str,
}

/// The eight contact points in QP order: per foot (left, then right) heel medial, heel lateral,
/// toe medial, toe lateral. Point `i` is on foot `i / 4`.
pub fn contact_points(body: &Body, half_width: f64) -> [ContactPoint; NP] {
    const NAMES: [&str; NP] = [
        "left heel medial",
        "left heel lateral",
        "left toe medial",
        "left toe lateral",
        "right heel medial",
        "right heel lateral",
        "right toe medial",
        "right toe lateral",
    ];
    let fc = body.foot_contact_points();
    let mut out = [ContactPoint {
        foot: Foot::Left,
        offset: DVec3::ZERO,
        name: "",
    }; NP];
    for (i, p) in out.iter_mut().enumerate() {
        let foot = if i < NP_FOOT { Foot::Left } else { Foot::Right };
        let k = i % NP_FOOT;
        let c = fc[foot as usize];
        let base = if k < 2 { c.heel } else { c.toe }.as_dvec3();
        // Lateral is +x (the body's left) for the left foot, −x for the right foot.
        let lateral_sign = if foot == Foot::Left { 1.0 } else { -1.0 };
        let side = if k.is_multiple_of(2) {
            -lateral_sign
        } else {
            lateral_sign
        };
        *p = ContactPoint {
            foot,
            offset: base + DVec3::X * (side * half_width),
            name: NAMES[i],
        };
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use simucap_body::{forward_kinematics, Pose};

    #[test]
    fn points_lie_on_the_floor_at_rest() {
        let body = Body::default();
        let pts = contact_points(&body, 0.04);
        let g = forward_kinematics(&body, &Pose::rest(body.offsets[0]));
        for p in &pts {
            let a = p.foot.ankle().index();
            let w = g.positions[a] + g.rotations[a] * p.offset.as_vec3();
            assert!(w.y.abs() < 1e-4, "{} at height {}", p.name, w.y);
        }
        // Medial points are closer to the midline than lateral ones.
        let x = |i: usize| {
            let a = pts[i].foot.ankle().index();
            (g.positions[a] + pts[i].offset.as_vec3()).x.abs()
        };
        assert!(x(0) < x(1) && x(2) < x(3) && x(4) < x(5) && x(6) < x(7));
    }
}
