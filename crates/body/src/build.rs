//! Building a [`Body`] from a height and a mass (and optionally measured segment lengths).
//!
//! # Where the proportions come from
//!
//! [`PROPORTIONS`] holds every rest offset divided by the standing height. It was computed from the
//! nine real T-pose skeletons in `../shared/data/body/sparseposer_tpose_bvh/` (SparsePoser, MIT;
//! 4 women and 5 men, 161-184 cm; the height is in each file name):
//!
//! 1. each skeleton's rest pose (all rotations zero: an upright T-pose with that person's bone
//!    lengths; y-up, facing +z, left = +x, metres) is placed with its root at the height of the
//!    file's single frame; the file's y = 0 is the floor (the toe joints then sit 1-2 cm above it);
//! 2. its joints are mapped onto ours (mid-point of LeftHip/RightHip → pelvis, LeftHip → L_hip,
//!    Chest → spine1, Chest3 → spine2, Chest4 → spine3 (where neck and collars branch, as in SMPL),
//!    Neck → neck, Head → head, LeftCollar → L_collar, LeftShoulder/Elbow/Wrist →
//!    L_shoulder/elbow/wrist, LeftKnee/Ankle → L_knee/ankle, LeftToe → L_foot), and each of our
//!    offsets is the vector from the parent's position to the joint's, divided by the person's
//!    height (from the file name);
//! 3. the nine normalised offsets are averaged, then symmetrised (left = mean of left and mirrored
//!    right; centre-line joints get x = 0);
//! 4. the ankle height (ankle joints above the floor) is normalised and averaged the same way.
//!
//! SparsePoser has no hand joint. Ours (SMPL's `L_hand`, roughly the knuckles) lies
//! [`HAND_FOREARM_RATIO`] × the forearm length beyond the wrist: the mean, over three motion-set
//! skeletons, of their (wrist → middle-finger base) / (elbow → wrist) ratios, both sides averaged:
//! CMU 31-joint BVH (`131_01`, `lhand` → `LFingers`) 0.190, salsa 43-joint (`60_01`, `lHand` →
//! `lMid1`) 0.380, iClone (`002_01`, `CC_Base_L_Hand` → `CC_Base_L_Mid1`) 0.449. The spread is
//! large (CMU's finger joint sits mid-palm), so the hand length is the least certain constant.
//!
//! The test `crates/motion/tests/proportions.rs` recomputes all of this from the shared files and
//! checks that it matches the constants below (it skips when the data are absent).
//!
//! The foot's contact points (heel and toe tip, on the sole) follow Drillis & Contini (1966): foot
//! length [`FOOT_LENGTH_RATIO`] × height, of which [`HEEL_FRACTION`] lies behind the ankle
//! (our choice; it puts the toe tip about 2 % of the height, 3.5 cm, ahead of the toe joints).
use crate::inertia::{segments, RestGeometry, Sex};
use crate::{Body, Joint, Sensor, SensorSite, NUM_JOINTS, NUM_SENSORS, PARENTS};
use glam::{Quat, Vec3};

/// Rest proportions of our skeleton: offsets as fractions of the standing height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proportions {
    /// Rest offset of each joint from its parent divided by the height (parent frame = world axes
    /// at rest). Index 0 (the root) is unused: the root's rest position follows from the legs and
    /// [`Proportions::ankle_height`] so that the feet stand on the floor.
    pub offsets: [[f32; 3]; NUM_JOINTS],
    /// Height of the ankle joints above the floor (the sole) at rest, fraction of the height.
    pub ankle_height: f32,
}

/// Our proportions (see the module docs for how they were computed).
pub const PROPORTIONS: Proportions = Proportions {
    offsets: [
        [0.00000, 0.00000, 0.00000],  // pelvis (unused: root)
        [0.05019, 0.00000, 0.00000],  // L_hip
        [-0.05019, 0.00000, 0.00000], // R_hip
        [0.00000, 0.06147, -0.00683], // spine1
        [0.00000, -0.24173, 0.00001], // L_knee
        [0.00000, -0.24173, 0.00001], // R_knee
        [0.00000, 0.12014, -0.00578], // spine2
        [0.00000, -0.24553, 0.00014], // L_ankle
        [0.00000, -0.24553, 0.00014], // R_ankle
        [0.00000, 0.05741, 0.00006],  // spine3
        [0.00000, -0.04664, 0.10172], // L_foot
        [0.00000, -0.04664, 0.10172], // R_foot
        [0.00000, 0.07876, 0.00000],  // neck
        [0.01590, 0.04411, 0.00000],  // L_collar
        [-0.01590, 0.04411, 0.00000], // R_collar
        [0.00000, 0.05019, 0.00013],  // head
        [0.07386, 0.00000, 0.00000],  // L_shoulder
        [-0.07386, 0.00000, 0.00000], // R_shoulder
        [0.16232, 0.00000, 0.00000],  // L_elbow
        [-0.16232, 0.00000, 0.00000], // R_elbow
        [0.13690, 0.00000, 0.00002],  // L_wrist
        [-0.13690, 0.00000, 0.00002], // R_wrist
        [0.04649, 0.00000, 0.00001],  // L_hand
        [-0.04649, 0.00000, 0.00001], // R_hand
    ],
    ankle_height: 0.05765,
};

/// Length of the hand (wrist → hand joint) relative to the forearm (elbow → wrist).
pub const HAND_FOREARM_RATIO: f32 = 0.3396;
/// Foot length (heel → toe tip) / standing height (Drillis & Contini 1966).
pub const FOOT_LENGTH_RATIO: f32 = 0.152;
/// Fraction of the foot length that lies behind the ankle joint.
pub const HEEL_FRACTION: f32 = 0.2;

/// The two contact points of one foot, in that foot's ankle frame (at rest the ankle frame has world
/// axes, so `y` is minus the ankle height: both points lie on the sole).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootContacts {
    /// Back of the heel, on the sole.
    pub heel: Vec3,
    /// Toe tip, on the sole.
    pub toe: Vec3,
}

/// Measured dimensions of a person; every `None` falls back to [`PROPORTIONS`] × height.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    /// Standing height, m.
    pub height: f32,
    /// Mass, kg.
    pub mass: f32,
    pub sex: Sex,
    /// Hip joint → knee joint, m.
    pub thigh: Option<f32>,
    /// Knee joint → ankle joint, m.
    pub shank: Option<f32>,
    /// Ankle joint above the floor, m.
    pub ankle_height: Option<f32>,
    /// Shoulder joint → elbow joint, m.
    pub upper_arm: Option<f32>,
    /// Elbow joint → wrist joint, m.
    pub forearm: Option<f32>,
    /// Distance between the two hip joints, m.
    pub hip_width: Option<f32>,
    /// Distance between the two shoulder joints, m.
    pub shoulder_width: Option<f32>,
    /// Heel → toe tip, m.
    pub foot_length: Option<f32>,
}

/// Why a body could not be built.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum BodyError {
    #[error("{what} must be a positive finite number, got {value}")]
    NotPositive { what: &'static str, value: f32 },
    #[error("the measured segments ({legs:.3} m of legs and ankle) do not fit under a height of {height:.3} m")]
    Inconsistent { legs: f32, height: f32 },
}

fn positive(what: &'static str, v: f32) -> Result<f32, BodyError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(BodyError::NotPositive { what, value: v })
    }
}

fn set_length(v: &mut Vec3, len: f32) {
    let l = v.length();
    if l > 1e-6 {
        *v *= len / l;
    }
}

impl Body {
    /// A male body of the given standing height (m) and mass (kg), offsets from [`PROPORTIONS`],
    /// inertial parameters from de Leva (1996). Non-positive inputs are clamped to 0.5 m / 1 kg
    /// (use [`Body::from_measurements`] for validated input).
    pub fn new(height: f32, mass: f32) -> Body {
        let h = if height.is_finite() {
            height.max(0.5)
        } else {
            1.75
        };
        let m = if mass.is_finite() {
            mass.max(1.0)
        } else {
            70.0
        };
        Body::build(
            h,
            m,
            Sex::Male,
            offsets_from(&PROPORTIONS, h),
            h * PROPORTIONS.ankle_height,
            h * FOOT_LENGTH_RATIO,
        )
    }

    /// A body of the given height and mass and de Leva column `sex`.
    pub fn with_sex(height: f32, mass: f32, sex: Sex) -> Result<Body, BodyError> {
        Body::from_measurements(&Measurements {
            height,
            mass,
            sex,
            ..Default::default()
        })
    }

    /// A body from measured dimensions: the proportions are scaled by the height, then every
    /// measured length replaces the corresponding offset's length (its direction kept, both sides
    /// alike); the root height is recomputed so that the feet stand on the floor.
    pub fn from_measurements(m: &Measurements) -> Result<Body, BodyError> {
        let h = positive("height", m.height)?;
        let mass = positive("mass", m.mass)?;
        let mut o = offsets_from(&PROPORTIONS, h);
        let pairs = |a: Joint, b: Joint| [a.index(), b.index()];
        if let Some(v) = m.thigh {
            let v = positive("thigh", v)?;
            for j in pairs(Joint::LKnee, Joint::RKnee) {
                set_length(&mut o[j], v);
            }
        }
        if let Some(v) = m.shank {
            let v = positive("shank", v)?;
            for j in pairs(Joint::LAnkle, Joint::RAnkle) {
                set_length(&mut o[j], v);
            }
        }
        if let Some(v) = m.upper_arm {
            let v = positive("upper_arm", v)?;
            for j in pairs(Joint::LElbow, Joint::RElbow) {
                set_length(&mut o[j], v);
            }
        }
        if let Some(v) = m.forearm {
            let v = positive("forearm", v)?;
            for j in pairs(Joint::LWrist, Joint::RWrist) {
                set_length(&mut o[j], v);
            }
            for j in pairs(Joint::LHand, Joint::RHand) {
                set_length(&mut o[j], v * HAND_FOREARM_RATIO);
            }
        }
        if let Some(v) = m.hip_width {
            let v = positive("hip_width", v)?;
            for j in pairs(Joint::LHip, Joint::RHip) {
                o[j].x = o[j].x.signum() * 0.5 * v;
            }
        }
        if let Some(v) = m.shoulder_width {
            // Shoulder joints' x = collar x + shoulder x: scale the collar → shoulder part.
            let v = positive("shoulder_width", v)?;
            let collar = o[Joint::LCollar.index()].x;
            let part = (0.5 * v - collar).max(0.01);
            for j in pairs(Joint::LShoulder, Joint::RShoulder) {
                o[j].x = o[j].x.signum() * part;
            }
        }
        let ankle = match m.ankle_height {
            Some(v) => positive("ankle_height", v)?,
            None => h * PROPORTIONS.ankle_height,
        };
        let foot = match m.foot_length {
            Some(v) => positive("foot_length", v)?,
            None => h * FOOT_LENGTH_RATIO,
        };
        let legs = ankle - (o[1].y + o[4].y + o[7].y);
        if legs >= h * 0.8 {
            return Err(BodyError::Inconsistent { legs, height: h });
        }
        Ok(Body::build(h, mass, m.sex, o, ankle, foot))
    }

    fn build(
        height: f32,
        mass: f32,
        sex: Sex,
        mut offsets: [Vec3; NUM_JOINTS],
        ankle: f32,
        foot_length: f32,
    ) -> Body {
        // Root rest height: feet on the floor.
        offsets[0] = Vec3::new(
            0.0,
            ankle - (offsets[1].y + offsets[4].y + offsets[7].y),
            0.0,
        );
        let joints = rest_positions(&offsets);
        let contacts = contacts_for(ankle, foot_length);
        let a = [joints[Joint::LAnkle.index()], joints[Joint::RAnkle.index()]];
        let geom = RestGeometry {
            joints,
            vertex: Vec3::new(0.0, height, joints[Joint::Head.index()].z),
            heel: [a[0] + contacts.heel, a[1] + contacts.heel],
            toe: [a[0] + contacts.toe, a[1] + contacts.toe],
        };
        let segments = segments(&geom, mass, sex);
        let sensors = default_sensor_sites(&offsets);
        Body {
            height,
            mass,
            sex,
            foot_length,
            offsets,
            segments,
            sensors,
        }
    }

    /// Rest (T-pose) world position of every joint (feet on the floor, facing +z).
    pub fn rest_positions(&self) -> [Vec3; NUM_JOINTS] {
        rest_positions(&self.offsets)
    }

    /// Height of the ankle joints above the floor at rest, m.
    pub fn ankle_height(&self) -> f32 {
        rest_positions(&self.offsets)[Joint::LAnkle.index()].y
    }

    /// Height of the soles at rest: 0 (the floor). The soles are the plane through the two
    /// [`Body::foot_contact_points`]; the toe joints (`L_foot`, `R_foot`) sit slightly above it.
    pub fn sole_height(&self) -> f32 {
        0.0
    }

    /// Heel and toe-tip contact points of the left (index 0) and right (1) foot, each in its
    /// ankle's frame (`L_ankle` / `R_ankle`); at rest both lie on the floor.
    pub fn foot_contact_points(&self) -> [FootContacts; 2] {
        let c = contacts_for(self.ankle_height(), self.foot_length);
        [c, c]
    }

    /// Length of a leg from the hip joint to the floor at rest (hip → knee → ankle + ankle height),
    /// m: the scale used to retarget root translations.
    pub fn leg_length(&self) -> f32 {
        self.offsets[Joint::LKnee.index()].length()
            + self.offsets[Joint::LAnkle.index()].length()
            + self.ankle_height()
    }
}

fn contacts_for(ankle: f32, foot_length: f32) -> FootContacts {
    FootContacts {
        heel: Vec3::new(0.0, -ankle, -HEEL_FRACTION * foot_length),
        toe: Vec3::new(0.0, -ankle, (1.0 - HEEL_FRACTION) * foot_length),
    }
}

fn offsets_from(p: &Proportions, height: f32) -> [Vec3; NUM_JOINTS] {
    let mut o = [Vec3::ZERO; NUM_JOINTS];
    for (v, f) in o.iter_mut().zip(p.offsets.iter()) {
        *v = Vec3::from_array(*f) * height;
    }
    o
}

fn rest_positions(offsets: &[Vec3; NUM_JOINTS]) -> [Vec3; NUM_JOINTS] {
    let mut pos = [Vec3::ZERO; NUM_JOINTS];
    pos[0] = offsets[0];
    for j in 1..NUM_JOINTS {
        let p = PARENTS[j].unwrap_or(0);
        pos[j] = pos[p] + offsets[j];
    }
    pos
}

impl Default for Body {
    /// 1.75 m, 70 kg, male.
    fn default() -> Self {
        Body::new(1.75, 70.0)
    }
}

/// Sensors strapped halfway along their segment (forearm, lower leg), on the back of the pelvis and
/// on the forehead, ideally mounted (identity rotation).
pub fn default_sensor_sites(offsets: &[Vec3; NUM_JOINTS]) -> [SensorSite; NUM_SENSORS] {
    Sensor::ALL.map(|s| {
        let offset = match s {
            Sensor::Pelvis => Vec3::new(0.0, 0.0, -0.10),
            Sensor::LeftLowerLeg => {
                offsets[Joint::LAnkle.index()] * 0.5 + Vec3::new(0.0, 0.0, 0.05)
            }
            Sensor::RightLowerLeg => {
                offsets[Joint::RAnkle.index()] * 0.5 + Vec3::new(0.0, 0.0, 0.05)
            }
            Sensor::Head => Vec3::new(0.0, 0.10, 0.09),
            Sensor::LeftForearm => offsets[Joint::LWrist.index()] * 0.6 + Vec3::new(0.0, 0.03, 0.0),
            Sensor::RightForearm => {
                offsets[Joint::RWrist.index()] * 0.6 + Vec3::new(0.0, 0.03, 0.0)
            }
        };
        SensorSite {
            segment: s.segment(),
            offset,
            mounting: Quat::IDENTITY,
        }
    })
}
