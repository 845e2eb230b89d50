//! The replayed clip every `simucap bench` stage but `dynamics` runs on: a recording of six IMUs
//! as a device would send them, made by synthesising the sensors of a real motion clip.
//!
//! (clip poses at 60 Hz) => `simucap_imusim::synthesize` (orientation + free acceleration, TransPose
//! second difference) => a device view: sensor mountings (fixed, non-trivial rotations of each
//! sensor on its segment) and a device world frame turned about +y => wire bytes
//! (`simucap_wire::encode_frame`: one Hello, then 2 s of standing still in the N-pose for the
//! calibration, then one `Sample` per clip frame, orientation + free acceleration, timestamps at
//! 60 Hz).
//!
//! The calibration is the real one: the still frames are decoded and passed to
//! `simucap_calibration::calibrate`, so the per-frame "calibrate-apply" stage undoes mountings and
//! heading that are really there.
//!
//! The clip is CMU subject 131 walking (`motion/cmu_subject131_bvh/131_01.bvh` in the shared data,
//! retargeted onto the default body), else `--clip`, else the built-in performer (seed 7, its
//! scripted mix of standing, walking, turning, jogging ...).
use anyhow::{bail, Context, Result};
use glam::{Quat, Vec3};
use simucap_body::{Body, Pose, NUM_SENSORS};
use simucap_calibration::{
    calibrate, Calibration, CalibrationOptions, CalibrationPose, SensorFrame,
};
use simucap_wire::{
    encode_frame, fields, BodySite, Event, HelloRepr, Message, SampleRepr, SensorSample,
    StreamDecoder, WorldFrame, MAX_ENCODED_LEN,
};
use std::path::{Path, PathBuf};

/// Frame rate of the clip, the synthesis and the stream (the project's rate).
pub const FPS: f32 = 60.0;
/// Frames of standing still recorded before the clip, for the calibration (2 s).
pub const STILL_FRAMES: usize = 120;
/// Yaw of the device's world frame relative to the body's (a device does not know where the body
/// faces), rad.
pub const DEVICE_YAW: f32 = 0.7;

const SITES: [BodySite; NUM_SENSORS] = [
    BodySite::Pelvis,
    BodySite::LeftLowerLeg,
    BodySite::RightLowerLeg,
    BodySite::Head,
    BodySite::LeftForearm,
    BodySite::RightForearm,
];

/// How each sensor sits on its segment (sensor frame -> segment frame). The pelvis sensor is only
/// rolled about its forward (+z) axis, so the calibration's heading axis (sensor +z) stays valid.
pub fn mountings() -> [Quat; NUM_SENSORS] {
    [
        Quat::from_rotation_z(0.3),
        Quat::from_euler(glam::EulerRot::YXZ, 1.2, 0.2, -0.1),
        Quat::from_euler(glam::EulerRot::YXZ, -1.1, -0.3, 0.2),
        Quat::from_euler(glam::EulerRot::YXZ, 0.4, 0.5, 0.0),
        Quat::from_euler(glam::EulerRot::YXZ, 2.0, -0.4, 0.9),
        Quat::from_euler(glam::EulerRot::YXZ, -2.2, 0.3, -0.8),
    ]
}

/// A recording ready to replay, plus what the stages need besides its bytes.
#[derive(Debug, Clone)]
pub struct ReplayClip {
    /// Where the motion came from (for the report).
    pub source: String,
    /// The Hello frame's bytes (fed to the decoder first).
    pub hello: Vec<u8>,
    /// The clip's frames as the device sends them (timestamps and sequence numbers are set by
    /// [`ReplayClip::encode`], which loops the clip as one continuous stream).
    pub samples: Vec<SampleRepr>,
    /// Wire bytes of the still frames before the clip.
    pub still: Vec<Vec<u8>>,
    /// The clip's poses (ground truth; `samples[k]` was synthesised from `poses[k]`).
    pub poses: Vec<Pose>,
    /// Calibration computed from the decoded still frames.
    pub calibration: Calibration,
    /// Floor height the clip was recorded at (lowest sole point), m; its poses are shifted down by
    /// this so that the floor is at y = 0.
    pub floor: f32,
}

impl ReplayClip {
    /// Frames in one pass over the clip.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether the clip has no frames (never, once built).
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Wire bytes of stream frame `k` after the still frames (the clip looped: frame `k % len`),
    /// with the timestamp and sequence number a device streaming continuously would give it.
    /// Returns the number of bytes written into `out`.
    pub fn encode(&self, k: usize, out: &mut [u8; MAX_ENCODED_LEN]) -> Result<usize> {
        let mut s = self.samples[k % self.samples.len()];
        let n = STILL_FRAMES + k;
        s.timestamp_us = frame_time_us(n);
        let seq = ((1 + n) % 65536) as u16;
        encode_frame(seq, &Message::Sample(s), out)
            .map_err(|e| anyhow::anyhow!("encoding frame {k}: {e}"))
    }
}

fn frame_time_us(n: usize) -> u64 {
    (n as f64 * 1e6 / f64::from(FPS)).round() as u64
}

/// The clip's poses: `clip`, else CMU 131_01 from the shared data, else the built-in performer.
pub fn clip_poses(
    clip: Option<&Path>,
    body: &Body,
    performer_frames: usize,
) -> Result<(Vec<Pose>, String)> {
    let path: Option<PathBuf> = match clip {
        Some(p) => Some(p.to_path_buf()),
        None => {
            let p = simucap_motion::default_data_dir().join("motion/cmu_subject131_bvh/131_01.bvh");
            p.exists().then_some(p)
        }
    };
    if let Some(path) = path {
        let src = simucap_motion::import(&path)
            .with_context(|| format!("importing {}", path.display()))?;
        let c = simucap_motion::retarget(&src, body, FPS)
            .with_context(|| format!("retargeting {}", path.display()))?;
        if c.poses.len() < 16 {
            bail!(
                "{}: only {} frames at 60 Hz; the bench needs at least 16",
                path.display(),
                c.poses.len()
            );
        }
        return Ok((c.poses, path.display().to_string()));
    }
    let n = performer_frames.max(16);
    let poses = simucap_performer::generate(body, 7, n as f32 / FPS, FPS);
    Ok((
        poses,
        "built-in performer, seed 7 (shared data not found: CMU 131_01 absent)".to_string(),
    ))
}

/// Builds the recording and its calibration (see the module docs). `performer_frames`: length of
/// the performer clip when there is no real one.
pub fn build(clip: Option<&Path>, body: &Body, performer_frames: usize) -> Result<ReplayClip> {
    let (mut poses, source) = clip_poses(clip, body, performer_frames)?;
    // Put the clip's floor at y = 0, where the pipeline's physics has it (a calibrated setup's
    // floor); translations do not change what the sensors measure.
    let floor = simucap_physics::reference::estimate_floor(body, &poses);
    for p in poses.iter_mut() {
        p.root.y -= floor;
    }
    let imu = simucap_imusim::synthesize(body, &poses, FPS);
    if imu.len() != poses.len() {
        bail!(
            "synthesis returned {} frames for {} poses",
            imu.len(),
            poses.len()
        );
    }
    // Standing still in the N-pose where the clip starts.
    let mut still_pose = CalibrationPose::NPose.pose();
    still_pose.root = poses[0].root;
    still_pose.local[0] = Quat::IDENTITY;
    let still_imu = simucap_imusim::synthesize(body, &vec![still_pose; STILL_FRAMES], FPS);

    let mount = mountings();
    let world = Quat::from_rotation_y(DEVICE_YAW);
    let device = |f: &simucap_imusim::ImuFrame| -> ([Quat; NUM_SENSORS], [Vec3; NUM_SENSORS]) {
        let mut o = [Quat::IDENTITY; NUM_SENSORS];
        let mut a = [Vec3::ZERO; NUM_SENSORS];
        for i in 0..NUM_SENSORS {
            o[i] = (world * f.ori[i] * mount[i]).normalize();
            a[i] = world * f.free_acc[i];
        }
        (o, a)
    };

    let mut out = [0u8; MAX_ENCODED_LEN];
    let mut hello = HelloRepr {
        fw_major: 0,
        fw_minor: 1,
        device_id: 0xbe_4c,
        sample_rate_hz: FPS as u16,
        capabilities: simucap_wire::capability::ORIENTATION | simucap_wire::capability::FREE_ACC,
        world_frame: WorldFrame::Simucap,
        sensor_count: NUM_SENSORS as u8,
        ..HelloRepr::default()
    };
    hello.sites[..NUM_SENSORS].copy_from_slice(&SITES);
    hello.set_name(b"simucap bench replay");
    let n = encode_frame(0, &Message::Hello(hello), &mut out).context("encoding the Hello")?;
    let hello_bytes = out[..n].to_vec();

    let sample = |k: usize, f: &simucap_imusim::ImuFrame| -> SampleRepr {
        let (o, a) = device(f);
        let flds = fields::ORIENTATION | fields::FREE_ACC;
        let mut s = SampleRepr::new(frame_time_us(k), NUM_SENSORS as u8, flds);
        for i in 0..NUM_SENSORS {
            s.sensors[i] = SensorSample {
                valid: flds,
                error: false,
                orientation: [o[i].w, o[i].x, o[i].y, o[i].z],
                free_acc: a[i].to_array(),
                ..SensorSample::default()
            };
        }
        s
    };
    let mut still = Vec::with_capacity(STILL_FRAMES);
    for (k, f) in still_imu.iter().enumerate() {
        let n = encode_frame((1 + k) as u16, &Message::Sample(sample(k, f)), &mut out)
            .map_err(|e| anyhow::anyhow!("encoding still frame {k}: {e}"))?;
        still.push(out[..n].to_vec());
    }
    let samples: Vec<SampleRepr> = imu
        .iter()
        .enumerate()
        .map(|(k, f)| sample(STILL_FRAMES + k, f))
        .collect();

    // Calibrate from the decoded still frames, as `simucap calibrate` would.
    let mut dec = StreamDecoder::new();
    let mut still_frames = Vec::with_capacity(STILL_FRAMES);
    dec.push(&hello_bytes, |_| {});
    for b in &still {
        dec.push(b, |e| {
            if let Some(f) = sensor_frame(&e) {
                still_frames.push(f);
            }
        });
    }
    if still_frames.len() != STILL_FRAMES {
        bail!(
            "decoded {} of {} calibration frames from the replay",
            still_frames.len(),
            STILL_FRAMES
        );
    }
    let calibration = calibrate(
        &still_frames,
        CalibrationPose::NPose,
        body,
        &CalibrationOptions::default(),
    )
    .context("calibrating from the replay's still frames")?;
    Ok(ReplayClip {
        source,
        hello: hello_bytes,
        samples,
        still,
        poses,
        calibration,
        floor,
    })
}

/// A decoded `Sample` event as a calibration input frame (orientation w, x, y, z on the wire),
/// with its timestamp and which sensors are valid; `None` for any other event.
pub fn sample_of(e: &Event<'_>) -> Option<(u64, SensorFrame, [bool; NUM_SENSORS])> {
    let Event::Frame {
        message: Message::Sample(s),
        ..
    } = e
    else {
        return None;
    };
    let mut f = SensorFrame {
        orientation: [Quat::IDENTITY; NUM_SENSORS],
        acceleration: [Vec3::ZERO; NUM_SENSORS],
    };
    let mut present = [false; NUM_SENSORS];
    for i in 0..NUM_SENSORS.min(usize::from(s.sensor_count)) {
        let x = &s.sensors[i];
        let [w, qx, qy, qz] = x.orientation;
        f.orientation[i] = Quat::from_xyzw(qx, qy, qz, w).normalize();
        f.acceleration[i] = Vec3::from_array(x.free_acc);
        present[i] = x.valid & (fields::ORIENTATION | fields::FREE_ACC)
            == fields::ORIENTATION | fields::FREE_ACC
            && !x.error;
    }
    Some((s.timestamp_us, f, present))
}

fn sensor_frame(e: &Event<'_>) -> Option<SensorFrame> {
    sample_of(e).map(|(_, f, _)| f)
}
