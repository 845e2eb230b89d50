//! An evaluation sequence: the ground-truth motion on its subject's body, the synthesised sensor
//! readings the pipeline receives, and the truth's foot contacts.
//!
//! # Calibration
//!
//! The sensors are synthesised **already calibrated**: each orientation is the global rotation of
//! the sensor's segment (segment → world, the project's y-up world is the body world) and each
//! acceleration is the free acceleration in that world frame, exactly the `CalibratedFrame` a
//! perfect T-pose calibration would produce. With [`Imu::Noisy`] (the default) the dataset's noise
//! model adds what a real calibration leaves behind: a mounting error per sensor, a calibration
//! heading and tilt error, heading drift, sensor noise, bias and dropouts
//! (`simucap_imusim::NoiseModel::default()`); the pipeline receives those readings as calibrated
//! frames without a further calibration step, as the networks were trained.
use crate::metrics::{Joints, Rotations};
use crate::EvalError;
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};
use simucap_body::{default_sensor_sites, forward_kinematics, Body, Pose, NUM_JOINTS, NUM_SENSORS};
use simucap_dataset::Sequence;

/// Which copy of the synthesised sensor readings the pipeline receives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Imu {
    /// Ideal sensors: exact segment orientations and free accelerations.
    Clean,
    /// As a real device reports them (the dataset's `*_noisy` tensors).
    Noisy,
}

impl Imu {
    pub fn name(self) -> &'static str {
        match self {
            Imu::Clean => "clean",
            Imu::Noisy => "noisy",
        }
    }
}

impl std::str::FromStr for Imu {
    type Err = String;
    fn from_str(s: &str) -> Result<Imu, String> {
        match s {
            "clean" => Ok(Imu::Clean),
            "noisy" => Ok(Imu::Noisy),
            other => Err(format!("`{other}` is not `clean` or `noisy`")),
        }
    }
}

/// One frame of calibrated sensor readings (the pipeline's `InputFrame` without its time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFrame {
    /// Segment → world orientation per sensor (`simucap_body::Sensor` order).
    pub bone: [Quat; NUM_SENSORS],
    /// Free acceleration, world frame, m/s².
    pub acceleration: [Vec3; NUM_SENSORS],
    /// Whether each sensor delivered this frame (a dropout repeats the last valid sample).
    pub present: [bool; NUM_SENSORS],
}

/// A sequence to evaluate.
#[derive(Clone, Debug)]
pub struct EvalSequence {
    /// Where it comes from: the clip's path relative to the data folder, or the motion file.
    pub name: String,
    /// Data set (`cmu_li2018_expmap`, `bandai_namco`, ..., `file` for `--motion`).
    pub source: String,
    pub activity: String,
    /// `permissive` or `non-commercial`.
    pub licence_class: String,
    /// The subject's body (the truth's skeleton; the pipeline is built for it).
    pub body: Body,
    /// Frame rate, Hz.
    pub fps: f32,
    /// Ground-truth poses.
    pub poses: Vec<Pose>,
    /// Ground-truth global joint positions (forward kinematics of `poses`).
    pub joints: Vec<Joints>,
    /// Ground-truth global joint rotations.
    pub rotations: Vec<Rotations>,
    /// Sensor readings, one per frame.
    pub sensors: Vec<SensorFrame>,
    /// Ground-truth foot contacts `[left, right]`.
    pub contact: Vec<[bool; 2]>,
}

impl EvalSequence {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.poses.len()
    }

    /// Keeps only the first `frames` frames (every per-frame field alike).
    pub fn truncate(&mut self, frames: usize) {
        self.poses.truncate(frames);
        self.joints.truncate(frames);
        self.rotations.truncate(frames);
        self.sensors.truncate(frames);
        self.contact.truncate(frames);
    }

    /// Timestamp of frame `k`, µs.
    pub fn time_us(&self, k: usize) -> u64 {
        (k as f64 * 1e6 / f64::from(self.fps)).round() as u64
    }

    /// Build from a dataset sequence (`simucap_dataset::Sequence`, read from a file or made in
    /// memory by `sequence_from_poses`). `height` is the subject height stated in the index; the
    /// body is rebuilt from it, and the stored offsets replace the rebuilt ones if they differ.
    pub fn from_dataset(
        name: &str,
        source: &str,
        activity: &str,
        licence_class: &str,
        height: f32,
        seq: &Sequence,
        imu: Imu,
        fps: f32,
    ) -> Result<EvalSequence, EvalError> {
        seq.validate()
            .map_err(|e| EvalError::Sequence(name.to_string(), e))?;
        if seq.frames < 4 {
            return Err(EvalError::Sequence(
                name.to_string(),
                format!("only {} frames (at least 4 needed)", seq.frames),
            ));
        }
        if !(height.is_finite() && height > 0.5 && height < 3.0) {
            return Err(EvalError::Sequence(
                name.to_string(),
                format!("implausible subject height {height} m"),
            ));
        }
        let mut body = Body::new(height, 23.0 * height * height);
        let offsets = seq.offsets();
        if offsets
            .iter()
            .zip(body.offsets.iter())
            .any(|(a, b)| a.distance(*b) > 1e-5)
        {
            body.offsets = offsets;
            body.sensors = default_sensor_sites(&offsets);
        }
        let poses = seq.poses();
        let (ori, acc) = match imu {
            Imu::Clean => (&seq.imu_ori, &seq.imu_acc),
            Imu::Noisy => (&seq.imu_ori_noisy, &seq.imu_acc_noisy),
        };
        let sensors = (0..seq.frames)
            .map(|t| {
                let b = t * NUM_SENSORS;
                SensorFrame {
                    bone: std::array::from_fn(|s| {
                        let q = &ori[(b + s) * 4..(b + s) * 4 + 4];
                        Quat::from_xyzw(q[0], q[1], q[2], q[3]).normalize()
                    }),
                    acceleration: std::array::from_fn(|s| {
                        Vec3::from_slice(&acc[(b + s) * 3..(b + s) * 3 + 3])
                    }),
                    present: std::array::from_fn(|s| match imu {
                        Imu::Clean => true,
                        Imu::Noisy => seq.imu_valid_noisy[b + s] > 0.5,
                    }),
                }
            })
            .collect();
        let contact = (0..seq.frames)
            .map(|t| [seq.contact[2 * t] > 0.5, seq.contact[2 * t + 1] > 0.5])
            .collect();
        Ok(EvalSequence::assemble(
            name,
            source,
            activity,
            licence_class,
            body,
            fps,
            poses,
            sensors,
            contact,
        ))
    }

    fn assemble(
        name: &str,
        source: &str,
        activity: &str,
        licence_class: &str,
        body: Body,
        fps: f32,
        poses: Vec<Pose>,
        sensors: Vec<SensorFrame>,
        contact: Vec<[bool; 2]>,
    ) -> EvalSequence {
        let (mut joints, mut rotations) = (
            Vec::with_capacity(poses.len()),
            Vec::with_capacity(poses.len()),
        );
        for p in &poses {
            let g = forward_kinematics(&body, p);
            joints.push(g.positions);
            rotations.push(g.rotations);
        }
        EvalSequence {
            name: name.to_string(),
            source: source.to_string(),
            activity: activity.to_string(),
            licence_class: licence_class.to_string(),
            body,
            fps,
            poses,
            joints,
            rotations,
            sensors,
            contact,
        }
    }
}

/// Global rotations from local ones (forward kinematics of the rotation chain only).
pub fn global_rotations(local: &[Quat; NUM_JOINTS]) -> Rotations {
    let mut g = [Quat::IDENTITY; NUM_JOINTS];
    g[0] = local[0];
    for j in 1..NUM_JOINTS {
        let p = simucap_body::PARENTS[j].unwrap_or(0);
        g[j] = g[p] * local[j];
    }
    g
}
