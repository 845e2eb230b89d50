//! Building a [`Body`] from a height and a mass.
//!
//! PROVISIONAL: the offsets below are a hand-made adult template; they are replaced by offsets
//! derived from the real skeletons in `../shared/data/body/sparseposer_tpose_bvh/` (see the
//! crate docs once that lands). The inertial model follows de Leva (1996), Table 4.
use crate::{Body, Joint, Sensor, SensorSite, NUM_JOINTS, NUM_SENSORS};
use glam::{Quat, Vec3};

/// Template offsets for a 1.75 m adult (metres, parent frame, rest pose).
const TEMPLATE_HEIGHT: f32 = 1.75;
const TEMPLATE_OFFSETS: [[f32; 3]; NUM_JOINTS] = [
    [0.0, 1.0, 0.0],     // pelvis (root rest position)
    [0.09, -0.08, 0.0],  // L_hip
    [-0.09, -0.08, 0.0], // R_hip
    [0.0, 0.10, 0.0],    // spine1
    [0.0, -0.42, 0.0],   // L_knee
    [0.0, -0.42, 0.0],   // R_knee
    [0.0, 0.13, 0.0],    // spine2
    [0.0, -0.41, 0.0],   // L_ankle
    [0.0, -0.41, 0.0],   // R_ankle
    [0.0, 0.05, 0.0],    // spine3
    [0.0, -0.06, 0.12],  // L_foot
    [0.0, -0.06, 0.12],  // R_foot
    [0.0, 0.21, 0.0],    // neck
    [0.07, 0.12, 0.0],   // L_collar
    [-0.07, 0.12, 0.0],  // R_collar
    [0.0, 0.09, 0.03],   // head
    [0.11, 0.03, 0.0],   // L_shoulder
    [-0.11, 0.03, 0.0],  // R_shoulder
    [0.26, 0.0, 0.0],    // L_elbow
    [-0.26, 0.0, 0.0],   // R_elbow
    [0.25, 0.0, 0.0],    // L_wrist
    [-0.25, 0.0, 0.0],   // R_wrist
    [0.08, 0.0, 0.0],    // L_hand
    [-0.08, 0.0, 0.0],   // R_hand
];

impl Body {
    /// A body of the given standing height (m) and mass (kg), offsets scaled uniformly from the
    /// template, inertial parameters from de Leva (1996).
    pub fn new(height: f32, mass: f32) -> Body {
        let s = height / TEMPLATE_HEIGHT;
        let mut offsets = [Vec3::ZERO; NUM_JOINTS];
        for (o, t) in offsets.iter_mut().zip(TEMPLATE_OFFSETS.iter()) {
            *o = Vec3::from_array(*t) * s;
        }
        let segments = crate::inertia::segments(&offsets, mass);
        let sensors = default_sensor_sites(&offsets);
        Body { height, mass, offsets, segments, sensors }
    }
}

impl Default for Body {
    /// 1.75 m, 70 kg.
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
            Sensor::LeftLowerLeg => offsets[Joint::LAnkle.index()] * 0.5 + Vec3::new(0.0, 0.0, 0.05),
            Sensor::RightLowerLeg => offsets[Joint::RAnkle.index()] * 0.5 + Vec3::new(0.0, 0.0, 0.05),
            Sensor::Head => Vec3::new(0.0, 0.10, 0.09),
            Sensor::LeftForearm => offsets[Joint::LWrist.index()] * 0.6 + Vec3::new(0.0, 0.03, 0.0),
            Sensor::RightForearm => offsets[Joint::RWrist.index()] * 0.6 + Vec3::new(0.0, 0.03, 0.0),
        };
        SensorSite { segment: s.segment(), offset, mounting: Quat::IDENTITY }
    })
}
