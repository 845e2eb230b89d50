use glam::{Mat3, Quat, Vec3};

/// Number of joints in the skeleton.
pub const NUM_JOINTS: usize = 24;
/// Number of body-worn sensors.
pub const NUM_SENSORS: usize = 6;

/// The 24 joints, in SMPL order (index = `Joint as usize`). Every joint's parent has a lower index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Joint {
    Pelvis = 0,
    LHip = 1,
    RHip = 2,
    Spine1 = 3,
    LKnee = 4,
    RKnee = 5,
    Spine2 = 6,
    LAnkle = 7,
    RAnkle = 8,
    Spine3 = 9,
    LFoot = 10,
    RFoot = 11,
    Neck = 12,
    LCollar = 13,
    RCollar = 14,
    Head = 15,
    LShoulder = 16,
    RShoulder = 17,
    LElbow = 18,
    RElbow = 19,
    LWrist = 20,
    RWrist = 21,
    LHand = 22,
    RHand = 23,
}

impl Joint {
    /// All joints in index order.
    pub const ALL: [Joint; NUM_JOINTS] = [
        Joint::Pelvis,
        Joint::LHip,
        Joint::RHip,
        Joint::Spine1,
        Joint::LKnee,
        Joint::RKnee,
        Joint::Spine2,
        Joint::LAnkle,
        Joint::RAnkle,
        Joint::Spine3,
        Joint::LFoot,
        Joint::RFoot,
        Joint::Neck,
        Joint::LCollar,
        Joint::RCollar,
        Joint::Head,
        Joint::LShoulder,
        Joint::RShoulder,
        Joint::LElbow,
        Joint::RElbow,
        Joint::LWrist,
        Joint::RWrist,
        Joint::LHand,
        Joint::RHand,
    ];

    /// Index into per-joint arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// SMPL's joint name (used in exports: glTF node names, BVH joint names).
    pub const fn name(self) -> &'static str {
        JOINT_NAMES[self as usize]
    }

    /// Parent joint (`None` for the root).
    pub const fn parent(self) -> Option<Joint> {
        match PARENTS[self as usize] {
            Some(p) => Some(Joint::ALL[p]),
            None => None,
        }
    }

    /// Joint by name (exact SMPL name).
    pub fn from_name(name: &str) -> Option<Joint> {
        JOINT_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Joint::ALL[i])
    }
}

/// SMPL joint names, index order.
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "pelvis",
    "L_hip",
    "R_hip",
    "spine1",
    "L_knee",
    "R_knee",
    "spine2",
    "L_ankle",
    "R_ankle",
    "spine3",
    "L_foot",
    "R_foot",
    "neck",
    "L_collar",
    "R_collar",
    "head",
    "L_shoulder",
    "R_shoulder",
    "L_elbow",
    "R_elbow",
    "L_wrist",
    "R_wrist",
    "L_hand",
    "R_hand",
];

/// Parent of each joint (index order); `PARENTS[j] < j` for every non-root joint.
pub const PARENTS: [Option<usize>; NUM_JOINTS] = [
    None,
    Some(0),
    Some(0),
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(7),
    Some(8),
    Some(9),
    Some(9),
    Some(9),
    Some(12),
    Some(13),
    Some(14),
    Some(16),
    Some(17),
    Some(18),
    Some(19),
    Some(20),
    Some(21),
];

/// The six body-worn sensors, in **the project's one sensor order** (the paper's):
/// `[pelvis, left lower leg, right lower leg, head, left forearm, right forearm]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Sensor {
    Pelvis = 0,
    LeftLowerLeg = 1,
    RightLowerLeg = 2,
    Head = 3,
    LeftForearm = 4,
    RightForearm = 5,
}

impl Sensor {
    /// All sensors in the project's order.
    pub const ALL: [Sensor; NUM_SENSORS] = [
        Sensor::Pelvis,
        Sensor::LeftLowerLeg,
        Sensor::RightLowerLeg,
        Sensor::Head,
        Sensor::LeftForearm,
        Sensor::RightForearm,
    ];

    /// Index into per-sensor arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The segment (joint frame) the sensor is strapped to. Sensor orientations are the global
    /// rotations of segments 0, 4, 5, 15, 18, 19 (FIELD.md).
    pub const fn segment(self) -> Joint {
        match self {
            Sensor::Pelvis => Joint::Pelvis,
            Sensor::LeftLowerLeg => Joint::LKnee,
            Sensor::RightLowerLeg => Joint::RKnee,
            Sensor::Head => Joint::Head,
            Sensor::LeftForearm => Joint::LElbow,
            Sensor::RightForearm => Joint::RElbow,
        }
    }

    /// Short stable name (file formats, logs).
    pub const fn name(self) -> &'static str {
        match self {
            Sensor::Pelvis => "pelvis",
            Sensor::LeftLowerLeg => "left_lower_leg",
            Sensor::RightLowerLeg => "right_lower_leg",
            Sensor::Head => "head",
            Sensor::LeftForearm => "left_forearm",
            Sensor::RightForearm => "right_forearm",
        }
    }
}

/// Where a sensor sits: on a segment, at an offset in that segment's frame, with a mounting
/// rotation (sensor frame → segment frame; identity for an ideally mounted sensor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSite {
    pub segment: Joint,
    pub offset: Vec3,
    pub mounting: Quat,
}

/// Inertial parameters of the rigid segment attached to one joint frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Mass, kg.
    pub mass: f32,
    /// Centre of mass in the joint's frame, metres.
    pub com: Vec3,
    /// Inertia tensor about the centre of mass, expressed in the joint's frame, kg·m²: a full
    /// symmetric 3×3 matrix (`glam::Mat3`, column-major; `inertia.col(i)[k] == inertia.col(k)[i]`).
    /// Its principal axes are the segment's longitudinal axis (joint → distal end at rest) and the
    /// two anatomical axes perpendicular to it (see `inertia.rs` for the construction from de Leva's
    /// radii of gyration). Positive definite for every segment (leaf segments carry a small
    /// regularising mass, see `inertia.rs`).
    pub inertia: Mat3,
}

/// One person's body: skeleton offsets, inertial parameters and sensor sites.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Standing height, metres.
    pub height: f32,
    /// Total mass, kg.
    pub mass: f32,
    /// de Leva column used for the inertial parameters.
    pub sex: crate::Sex,
    /// Foot length (heel → toe tip), m; see [`Body::foot_contact_points`].
    pub foot_length: f32,
    /// Rest offset of each joint from its parent, in the parent's frame (= world axes in the rest
    /// pose), metres. `offsets[0]` is the root joint's rest position with the feet on the floor
    /// (y = 0).
    pub offsets: [Vec3; NUM_JOINTS],
    /// Inertial parameters per joint frame.
    pub segments: [Segment; NUM_JOINTS],
    /// Sensor sites in [`Sensor`] order.
    pub sensors: [SensorSite; NUM_SENSORS],
}

/// A pose: local joint rotations plus the root joint's global position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Local rotation of each joint (joint frame → parent frame; the root's is global).
    pub local: [Quat; NUM_JOINTS],
    /// Global position of the root joint, metres.
    pub root: Vec3,
}

impl Pose {
    /// The rest pose (all rotations identity) with the root at `root`.
    pub fn rest(root: Vec3) -> Self {
        Pose {
            local: [Quat::IDENTITY; NUM_JOINTS],
            root,
        }
    }
}

/// Result of forward kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlobalPose {
    /// Global rotation of each joint frame.
    pub rotations: [Quat; NUM_JOINTS],
    /// Global position of each joint, metres.
    pub positions: [Vec3; NUM_JOINTS],
}

/// Forward kinematics: (local rotations, root position) => (global rotations, joint positions).
pub fn forward_kinematics(body: &Body, pose: &Pose) -> GlobalPose {
    let mut rotations = [Quat::IDENTITY; NUM_JOINTS];
    let mut positions = [Vec3::ZERO; NUM_JOINTS];
    rotations[0] = pose.local[0];
    positions[0] = pose.root;
    for j in 1..NUM_JOINTS {
        // PARENTS[j] is always Some for j > 0 (checked by a test).
        let p = PARENTS[j].unwrap_or(0);
        rotations[j] = rotations[p] * pose.local[j];
        positions[j] = positions[p] + rotations[p] * body.offsets[j];
    }
    GlobalPose {
        rotations,
        positions,
    }
}

impl GlobalPose {
    /// Global position of a sensor site.
    pub fn sensor_position(&self, site: &SensorSite) -> Vec3 {
        let j = site.segment.index();
        self.positions[j] + self.rotations[j] * site.offset
    }

    /// Global orientation of a sensor (sensor frame → world).
    pub fn sensor_orientation(&self, site: &SensorSite) -> Quat {
        self.rotations[site.segment.index()] * site.mounting
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_precede_children() {
        assert!(PARENTS[0].is_none());
        for (j, p) in PARENTS.iter().enumerate().skip(1) {
            let p = p.expect("non-root joint has a parent");
            assert!(p < j, "joint {j} has parent {p}");
        }
        for j in Joint::ALL {
            assert_eq!(Joint::from_name(j.name()), Some(j));
        }
    }
}
