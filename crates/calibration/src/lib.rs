//! simucap's calibration core (no IO): T-pose / N-pose calibration with heading alignment.
//!
//! # What it computes (FIELD.md "Calibration", as the published live demos do it)
//!
//! Input: a few seconds of a subject standing still in a known pose, as frames of per-sensor
//! orientations `R_sensor` (sensor frame → the device's world frame) and free accelerations
//! `a_sensor` (m/s², gravity removed, device world frame), both already converted to our y-up,
//! right-handed frame at the edge, in [`Sensor`] order.
//!
//! 1. **Heading** (`R_world_to_body`, a rotation about +y only, since both frames are y-up): from
//!    **the pelvis sensor's forward axis**, averaged over the still frames. The caller says which
//!    sensor-frame axis points out of the front of the body ([`HeadingSource::PelvisAxis`], default
//!    sensor +z: the axis that points forward when a sensor is mounted like its bone frame, as in our
//!    synthesised data). Its world direction `f = R_sensor,pelvis · axis` (summed over the frames,
//!    then normalised) is projected onto the horizontal plane and the yaw ψ is chosen so that
//!    `R_y(ψ) f_h = +z` (the body faces +z, `simucap_body`): `ψ = −atan2(f_x, f_z)`. Why this and not
//!    an average over all sensors: with unknown mountings the heading is not observable from a
//!    static pose (any yaw can be absorbed into the mountings), so one axis has to be known; the
//!    pelvis is the root and the most rigidly strapped sensor. [`HeadingSource::Yaw`] takes a yaw
//!    known by other means.
//! 2. **Sensor-to-bone** (FIELD.md step 2): `R_sensor_to_bone = (R_world_to_body R̄_sensor)^T R_bone`,
//!    where `R_bone` is the sensor's segment orientation in the known pose (from `simucap_body`'s
//!    forward kinematics of [`CalibrationPose::pose`]) and `R̄_sensor` the mean orientation over the
//!    frames. It is the right-hand factor of step 3, i.e. the inverse of
//!    [`simucap_body::SensorSite::mounting`] (which maps sensor → segment).
//! 3. **Acceleration offset**: the mean of `R_world_to_body a_sensor` over the frames (the subject is
//!    still, so the true free acceleration is zero), in the body frame.
//!
//! Per frame ([`Calibration::apply`]): `R_bone = R_world_to_body · R_sensor · R_sensor_to_bone`,
//! `a = R_world_to_body · a_sensor − offset`.
//!
//! [`Calibration::heading_reset`] re-estimates the yaw only (Xsens DOT-style heading drift of the
//! device world frame): with the pelvis mounting now known, the subject stands facing forward and
//! the new yaw is the one that makes the pelvis bone's own yaw zero (twist of
//! `(R̄_sensor,pelvis R_sensor_to_bone,pelvis)^{-1}` about +y, swing-twist decomposition).
//!
//! # Mean orientation
//!
//! `R̄` is the normalised chordal L2 mean of the quaternions after putting them in one hemisphere
//! (Markley, Cheng, Crassidis, Oshman, "Averaging Quaternions", J. Guidance 30(4), 2007, eq. 12 and
//! the discussion of the small-spread case): for spreads of a few degrees it equals the eigenvector
//! solution to second order, far below the 0.5° the tests require.
//!
//! # Stillness
//!
//! [`assess_stillness`] reports, per sensor, the angular spread (RMS angle of each frame's
//! orientation from the mean, degrees) and the acceleration standard deviation (RMS distance from
//! the mean, m/s²); [`StillnessThresholds`] decides whether that is "still" so a UI can say "stand
//! still". Calibration refuses frames that are not still.
#![forbid(unsafe_code)]

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};
use simucap_body::{forward_kinematics, Body, Joint, Pose, Sensor, NUM_JOINTS, NUM_SENSORS};

/// One frame of raw sensor data in [`Sensor`] order (device world frame, y-up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFrame {
    /// Sensor frame → device world frame.
    pub orientation: [Quat; NUM_SENSORS],
    /// Free acceleration (gravity removed), device world frame, m/s².
    pub acceleration: [Vec3; NUM_SENSORS],
}

/// One calibrated frame: bone orientations and accelerations in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibratedFrame {
    /// Global orientation of each sensor's segment (segment frame → body world frame).
    pub bone: [Quat; NUM_SENSORS],
    /// Free acceleration, body world frame, offset removed, m/s².
    pub acceleration: [Vec3; NUM_SENSORS],
}

/// The known pose the subject holds during calibration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationPose {
    /// Arms straight out to the sides (our rest pose: every local rotation identity).
    TPose,
    /// Arms hanging down at the sides, palms in (shoulders rotated 90° about the forward axis).
    NPose,
}

impl CalibrationPose {
    /// The pose as local joint rotations (root at the origin; only rotations matter here).
    ///
    /// N-pose: the left upper arm points +x at rest; `R_z(−90°)` takes +x to −y. The right one
    /// points −x; `R_z(+90°)` takes −x to −y. Elbows and wrists stay straight.
    pub fn pose(self) -> Pose {
        let mut pose = Pose::rest(Vec3::ZERO);
        if self == CalibrationPose::NPose {
            pose.local[Joint::LShoulder.index()] =
                Quat::from_rotation_z(-std::f32::consts::FRAC_PI_2);
            pose.local[Joint::RShoulder.index()] =
                Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        }
        pose
    }

    /// Global orientation of each sensor's segment in this pose, body facing +z ([`Sensor`] order).
    /// Rotations do not depend on the body's proportions; `body` is only the FK's skeleton.
    pub fn bone_orientations(self, body: &Body) -> [Quat; NUM_SENSORS] {
        let g = forward_kinematics(body, &self.pose());
        let mut out = [Quat::IDENTITY; NUM_SENSORS];
        for s in Sensor::ALL {
            let j = s.segment().index();
            out[s.index()] = if j < NUM_JOINTS {
                g.rotations[j]
            } else {
                Quat::IDENTITY
            };
        }
        out
    }

    /// Stable name (files, logs).
    pub const fn name(self) -> &'static str {
        match self {
            CalibrationPose::TPose => "t_pose",
            CalibrationPose::NPose => "n_pose",
        }
    }
}

/// Where the heading (world-to-body yaw) comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeadingSource {
    /// The pelvis sensor's axis (in the sensor's own frame) that points out of the front of the
    /// body, averaged over the frames. Must not be near vertical in the world.
    PelvisAxis(Vec3),
    /// A yaw known by other means, radians: `R_world_to_body = R_y(yaw)`.
    Yaw(f32),
}

impl Default for HeadingSource {
    fn default() -> Self {
        HeadingSource::PelvisAxis(Vec3::Z)
    }
}

/// When a slice of frames counts as "standing still".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StillnessThresholds {
    /// Largest allowed per-sensor angular spread (RMS angle from the mean orientation), degrees.
    pub max_angular_spread_deg: f32,
    /// Largest allowed per-sensor acceleration standard deviation, m/s².
    pub max_acc_std: f32,
}

impl Default for StillnessThresholds {
    /// 2° and 0.3 m/s²: a person trying to stand still sways well under 1° at the pelvis and under
    /// 0.1 m/s²; a slow arm movement (10°/s for a second) already exceeds 2°.
    fn default() -> Self {
        StillnessThresholds {
            max_angular_spread_deg: 2.0,
            max_acc_std: 0.3,
        }
    }
}

/// Calibration options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationOptions {
    pub heading: HeadingSource,
    pub stillness: StillnessThresholds,
    /// Fewest frames accepted (default 60: one second at 60 Hz; two to three seconds are better).
    pub min_frames: usize,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        CalibrationOptions {
            heading: HeadingSource::default(),
            stillness: StillnessThresholds::default(),
            min_frames: 60,
        }
    }
}

/// Stillness of one sensor over a slice of frames.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorQuality {
    /// RMS angle between each frame's orientation and the mean, degrees.
    pub angular_spread_deg: f32,
    /// RMS distance of each frame's acceleration from the mean, m/s².
    pub acc_std: f32,
}

/// Stillness of all sensors over a slice of frames ([`assess_stillness`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// Per sensor, [`Sensor`] order.
    pub sensors: [SensorQuality; NUM_SENSORS],
    /// Frames assessed.
    pub frames: usize,
    /// Whether every sensor is within the thresholds used.
    pub still: bool,
}

impl Quality {
    /// The sensor that moved most relative to the thresholds, with its ratio to them (> 1 = not
    /// still); for a UI message like "left forearm is moving".
    pub fn worst(&self, t: &StillnessThresholds) -> (Sensor, f32) {
        let mut worst = (Sensor::Pelvis, f32::NEG_INFINITY);
        for s in Sensor::ALL {
            let q = &self.sensors[s.index()];
            let r =
                (q.angular_spread_deg / t.max_angular_spread_deg).max(q.acc_std / t.max_acc_std);
            if r > worst.1 {
                worst = (s, r);
            }
        }
        worst
    }
}

/// What can go wrong (bad input is an error, never a panic).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    #[error("calibration needs at least {min} frames of standing still, got {got}")]
    TooFewFrames { got: usize, min: usize },
    #[error("frame {frame}, sensor {sensor}: {what} is not finite")]
    NonFinite {
        frame: usize,
        sensor: &'static str,
        what: &'static str,
    },
    #[error("frame {frame}, sensor {sensor}: orientation quaternion has norm {norm}, expected 1")]
    NotUnit {
        frame: usize,
        sensor: &'static str,
        norm: f32,
    },
    #[error(
        "the subject is not standing still: sensor {sensor} has angular spread {angular_spread_deg:.2}° \
         (limit {max_angular_spread_deg}°) and acceleration std {acc_std:.3} m/s² (limit {max_acc_std})"
    )]
    NotStill {
        sensor: &'static str,
        angular_spread_deg: f32,
        acc_std: f32,
        max_angular_spread_deg: f32,
        max_acc_std: f32,
    },
    #[error("the pelvis forward axis points (nearly) vertically ({vertical_deg:.1}° from vertical); cannot get a heading from it")]
    HeadingAxisVertical { vertical_deg: f32 },
    #[error("calibration file: {0}")]
    File(String),
}

/// A calibration: everything needed to map raw sensor frames into the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// The pose it was recorded in.
    pub pose: CalibrationPose,
    /// Heading: `R_world_to_body = R_y(heading_yaw)`, radians.
    pub heading_yaw: f32,
    /// Per sensor: the right-hand factor of `R_bone = R_world_to_body R_sensor R_sensor_to_bone`.
    pub sensor_to_bone: [Quat; NUM_SENSORS],
    /// Per sensor: acceleration offset in the body frame, m/s².
    pub acc_offset: [Vec3; NUM_SENSORS],
    /// Stillness of the frames it was computed from.
    pub quality: Quality,
}

fn check_frames(frames: &[SensorFrame], min: usize) -> Result<(), CalibrationError> {
    if frames.len() < min.max(1) {
        return Err(CalibrationError::TooFewFrames {
            got: frames.len(),
            min: min.max(1),
        });
    }
    for (i, f) in frames.iter().enumerate() {
        for s in Sensor::ALL {
            let q = f.orientation[s.index()];
            if !q.is_finite() {
                return Err(CalibrationError::NonFinite {
                    frame: i,
                    sensor: s.name(),
                    what: "orientation",
                });
            }
            if !f.acceleration[s.index()].is_finite() {
                return Err(CalibrationError::NonFinite {
                    frame: i,
                    sensor: s.name(),
                    what: "acceleration",
                });
            }
            let norm = q.length();
            if (norm - 1.0).abs() > 0.01 {
                return Err(CalibrationError::NotUnit {
                    frame: i,
                    sensor: s.name(),
                    norm,
                });
            }
        }
    }
    Ok(())
}

/// Normalised chordal mean of unit quaternions, signs aligned with the first (Markley et al. 2007).
fn mean_quat(qs: impl Iterator<Item = Quat>) -> Quat {
    let mut sum = glam::Vec4::ZERO;
    let mut first: Option<glam::Vec4> = None;
    for q in qs {
        let v = glam::Vec4::from(q.normalize());
        let r = *first.get_or_insert(v);
        sum += if v.dot(r) < 0.0 { -v } else { v };
    }
    if sum.length_squared() > 0.0 {
        Quat::from_vec4(sum.normalize())
    } else {
        Quat::IDENTITY
    }
}

/// Angle between two rotations, radians (in [0, π]).
/// Uses `2 atan2(|v|, |w|)` of `a^{-1} b` (accurate for small angles, where `acos` of the dot
/// product loses everything below about 0.02° in f32).
pub fn rotation_angle(a: Quat, b: Quat) -> f32 {
    let d = a.normalize().inverse() * b.normalize();
    2.0 * d.xyz().length().atan2(d.w.abs())
}

/// Twist of `q` about +y (swing-twist decomposition), as a yaw angle in radians.
fn yaw_of(q: Quat) -> f32 {
    2.0 * q.y.atan2(q.w)
}

fn wrap(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let r = (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI;
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// Per-sensor stillness of `frames` (checked for NaN and unit norm first).
pub fn assess_stillness(
    frames: &[SensorFrame],
    thresholds: &StillnessThresholds,
) -> Result<Quality, CalibrationError> {
    check_frames(frames, 1)?;
    let n = frames.len() as f32;
    let mut sensors = [SensorQuality {
        angular_spread_deg: 0.0,
        acc_std: 0.0,
    }; NUM_SENSORS];
    let mut still = true;
    for s in Sensor::ALL {
        let i = s.index();
        let mean = mean_quat(frames.iter().map(|f| f.orientation[i]));
        let ang2: f32 = frames
            .iter()
            .map(|f| rotation_angle(f.orientation[i], mean).powi(2))
            .sum();
        let acc_mean: Vec3 = frames.iter().map(|f| f.acceleration[i]).sum::<Vec3>() / n;
        let acc2: f32 = frames
            .iter()
            .map(|f| (f.acceleration[i] - acc_mean).length_squared())
            .sum();
        let q = SensorQuality {
            angular_spread_deg: (ang2 / n).sqrt().to_degrees(),
            acc_std: (acc2 / n).sqrt(),
        };
        still &= q.angular_spread_deg <= thresholds.max_angular_spread_deg
            && q.acc_std <= thresholds.max_acc_std;
        sensors[i] = q;
    }
    Ok(Quality {
        sensors,
        frames: frames.len(),
        still,
    })
}

fn require_still(q: &Quality, t: &StillnessThresholds) -> Result<(), CalibrationError> {
    if q.still {
        return Ok(());
    }
    let (s, _) = q.worst(t);
    let sq = q.sensors[s.index()];
    Err(CalibrationError::NotStill {
        sensor: s.name(),
        angular_spread_deg: sq.angular_spread_deg,
        acc_std: sq.acc_std,
        max_angular_spread_deg: t.max_angular_spread_deg,
        max_acc_std: t.max_acc_std,
    })
}

/// Yaw ψ with `R_y(ψ) f_h = +z` for the pelvis axis averaged over the frames.
fn heading_from_axis(frames: &[SensorFrame], axis: Vec3) -> Result<f32, CalibrationError> {
    let axis = axis.normalize_or_zero();
    if axis == Vec3::ZERO {
        return Err(CalibrationError::HeadingAxisVertical { vertical_deg: 0.0 });
    }
    let p = Sensor::Pelvis.index();
    let f = frames
        .iter()
        .map(|fr| fr.orientation[p].normalize() * axis)
        .sum::<Vec3>()
        .normalize_or_zero();
    let horizontal = (f.x * f.x + f.z * f.z).sqrt();
    let vertical_deg = horizontal.atan2(f.y.abs()).to_degrees();
    // Below 20° from vertical the projection's direction is dominated by tilt noise.
    if vertical_deg < 20.0 {
        return Err(CalibrationError::HeadingAxisVertical { vertical_deg });
    }
    Ok(-f.x.atan2(f.z))
}

/// Calibrates from frames of standing still in `pose` (see the crate docs for the maths).
pub fn calibrate(
    frames: &[SensorFrame],
    pose: CalibrationPose,
    body: &Body,
    options: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    check_frames(frames, options.min_frames)?;
    let quality = assess_stillness(frames, &options.stillness)?;
    require_still(&quality, &options.stillness)?;
    let heading_yaw = match options.heading {
        HeadingSource::PelvisAxis(axis) => heading_from_axis(frames, axis)?,
        HeadingSource::Yaw(y) if y.is_finite() => wrap(y),
        HeadingSource::Yaw(_) => {
            return Err(CalibrationError::NonFinite {
                frame: 0,
                sensor: "heading option",
                what: "yaw",
            })
        }
    };
    let w2b = Quat::from_rotation_y(heading_yaw);
    let bones = pose.bone_orientations(body);
    let n = frames.len() as f32;
    let mut sensor_to_bone = [Quat::IDENTITY; NUM_SENSORS];
    let mut acc_offset = [Vec3::ZERO; NUM_SENSORS];
    for s in Sensor::ALL {
        let i = s.index();
        let mean = mean_quat(frames.iter().map(|f| f.orientation[i]));
        sensor_to_bone[i] = ((w2b * mean).inverse() * bones[i]).normalize();
        acc_offset[i] = frames.iter().map(|f| w2b * f.acceleration[i]).sum::<Vec3>() / n;
    }
    Ok(Calibration {
        pose,
        heading_yaw,
        sensor_to_bone,
        acc_offset,
        quality,
    })
}

impl Calibration {
    /// `R_world_to_body`.
    pub fn world_to_body(&self) -> Quat {
        Quat::from_rotation_y(self.heading_yaw)
    }

    /// Maps one raw frame into the body frame (per frame; no allocation, never fails).
    pub fn apply(&self, frame: &SensorFrame) -> CalibratedFrame {
        let w2b = self.world_to_body();
        let mut bone = [Quat::IDENTITY; NUM_SENSORS];
        let mut acceleration = [Vec3::ZERO; NUM_SENSORS];
        for i in 0..NUM_SENSORS {
            bone[i] = (w2b * frame.orientation[i] * self.sensor_to_bone[i]).normalize();
            acceleration[i] = w2b * frame.acceleration[i] - self.acc_offset[i];
        }
        CalibratedFrame { bone, acceleration }
    }

    /// Re-estimates the heading only (see the crate docs), from frames of standing still facing
    /// forward. Returns the change of yaw in radians (new − old, wrapped to (−π, π]).
    pub fn heading_reset(
        &mut self,
        frames: &[SensorFrame],
        thresholds: &StillnessThresholds,
        min_frames: usize,
    ) -> Result<f32, CalibrationError> {
        check_frames(frames, min_frames)?;
        let q = assess_stillness(frames, thresholds)?;
        require_still(&q, thresholds)?;
        let p = Sensor::Pelvis.index();
        let mean = mean_quat(frames.iter().map(|f| f.orientation[p]));
        // Pelvis bone in the device world frame; the new heading cancels its yaw.
        let bone_world = mean * self.sensor_to_bone[p];
        let new = wrap(-yaw_of(bone_world.normalize()));
        let delta = wrap(new - self.heading_yaw);
        self.heading_yaw = new;
        Ok(delta)
    }

    /// Serialises to the JSON calibration file format (see [`CalibrationFile`]).
    pub fn to_json(&self) -> String {
        // Serialising plain numbers and strings cannot fail; fall back to "{}" rather than panic.
        serde_json_string(&CalibrationFile::from(self))
    }

    /// Reads a calibration file (checks format, version, sensor order, finite values, unit
    /// quaternions).
    pub fn from_json(text: &str) -> Result<Calibration, CalibrationError> {
        let f: CalibrationFile =
            serde_json::from_str(text).map_err(|e| CalibrationError::File(e.to_string()))?;
        Calibration::try_from(f)
    }
}

fn serde_json_string(f: &CalibrationFile) -> String {
    serde_json::to_string_pretty(f).unwrap_or_else(|_| "{}".to_string())
}

/// File format name of [`CalibrationFile`].
pub const CALIBRATION_FORMAT: &str = "simucap-calibration";
/// File format version.
pub const CALIBRATION_VERSION: u32 = 1;

/// The JSON form of a [`Calibration`]. Quaternions are `[x, y, z, w]` (stated in the file as
/// `quaternion_order`), vectors `[x, y, z]`, sensors listed by name in [`Sensor`] order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFile {
    pub format: String,
    pub version: u32,
    pub quaternion_order: String,
    pub pose: CalibrationPose,
    /// `R_world_to_body = R_y(heading_yaw_rad)`.
    pub heading_yaw_rad: f32,
    pub sensors: Vec<SensorCalibration>,
    pub quality: Quality,
}

/// One sensor's entry in a [`CalibrationFile`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorCalibration {
    pub sensor: String,
    pub sensor_to_bone: [f32; 4],
    pub acc_offset: [f32; 3],
}

impl From<&Calibration> for CalibrationFile {
    fn from(c: &Calibration) -> Self {
        CalibrationFile {
            format: CALIBRATION_FORMAT.to_string(),
            version: CALIBRATION_VERSION,
            quaternion_order: "xyzw".to_string(),
            pose: c.pose,
            heading_yaw_rad: c.heading_yaw,
            sensors: Sensor::ALL
                .iter()
                .map(|s| SensorCalibration {
                    sensor: s.name().to_string(),
                    sensor_to_bone: c.sensor_to_bone[s.index()].to_array(),
                    acc_offset: c.acc_offset[s.index()].to_array(),
                })
                .collect(),
            quality: c.quality,
        }
    }
}

impl TryFrom<CalibrationFile> for Calibration {
    type Error = CalibrationError;

    fn try_from(f: CalibrationFile) -> Result<Self, Self::Error> {
        let bad = |m: String| CalibrationError::File(m);
        if f.format != CALIBRATION_FORMAT {
            return Err(bad(format!(
                "format is {:?}, expected {CALIBRATION_FORMAT:?}",
                f.format
            )));
        }
        if f.version != CALIBRATION_VERSION {
            return Err(bad(format!(
                "version {} is not supported (this build reads {CALIBRATION_VERSION})",
                f.version
            )));
        }
        if f.quaternion_order != "xyzw" {
            return Err(bad(format!(
                "quaternion_order {:?} is not supported (expected \"xyzw\")",
                f.quaternion_order
            )));
        }
        if !f.heading_yaw_rad.is_finite() {
            return Err(bad("heading_yaw_rad is not finite".into()));
        }
        if f.sensors.len() != NUM_SENSORS {
            return Err(bad(format!(
                "{} sensors listed, expected {NUM_SENSORS}",
                f.sensors.len()
            )));
        }
        let mut sensor_to_bone = [Quat::IDENTITY; NUM_SENSORS];
        let mut acc_offset = [Vec3::ZERO; NUM_SENSORS];
        for (s, e) in Sensor::ALL.iter().zip(&f.sensors) {
            if e.sensor != s.name() {
                return Err(bad(format!(
                    "sensor {} is {:?}, expected {:?} (order: {:?})",
                    s.index(),
                    e.sensor,
                    s.name(),
                    Sensor::ALL.map(Sensor::name)
                )));
            }
            let q = Quat::from_array(e.sensor_to_bone);
            let a = Vec3::from_array(e.acc_offset);
            if !q.is_finite() || !a.is_finite() {
                return Err(bad(format!("sensor {} has non-finite values", e.sensor)));
            }
            if (q.length() - 1.0).abs() > 1e-3 {
                return Err(bad(format!(
                    "sensor {}: sensor_to_bone has norm {}, expected 1",
                    e.sensor,
                    q.length()
                )));
            }
            sensor_to_bone[s.index()] = q.normalize();
            acc_offset[s.index()] = a;
        }
        Ok(Calibration {
            pose: f.pose,
            heading_yaw: f.heading_yaw_rad,
            sensor_to_bone,
            acc_offset,
            quality: f.quality,
        })
    }
}
