//! Fixtures shared by the snapshot tests and the screenshot example: real motion from the
//! built-in performer, contact labels from its sole heights, and fixed host status / timings for
//! the panels (test data, not measurements).
#![allow(dead_code)] // each user takes what it needs

use glam::{Quat, Vec3};
use simucap_body::{Body, Pose, Sensor, NUM_SENSORS};
use simucap_calibration::{CalibrationPose, SensorFrame};
use simucap_performer::{generate_labelled, sole_positions, Activity};
use simucap_viewer::{Health, HostStatus, RawFrame, SensorStatus, StageTimings, ViewFrame};

/// Sole points lower than this count as touching the floor, metres.
pub const CONTACT_HEIGHT: f32 = 0.02;

pub fn body() -> Body {
    Body::new(1.75, 70.0)
}

/// Contact labels `[left, right]` of a pose: 1 when the foot's heel or toe is on the floor.
pub fn contacts(body: &Body, pose: &Pose) -> [f32; 2] {
    let s = sole_positions(body, pose); // left heel, left toe, right heel, right toe
    let on = |a: Vec3, b: Vec3| {
        if a.y.min(b.y) < CONTACT_HEIGHT {
            1.0
        } else {
            0.0
        }
    };
    [on(s[0], s[1]), on(s[2], s[3])]
}

/// `seconds` of the performer (seed `seed`) at 60 Hz as view frames with contact labels, and the
/// index of the frame 1.5 s into its first walk (`None` if it never walks).
pub fn performer_take(seed: u64, seconds: f32) -> (Vec<ViewFrame>, Option<usize>) {
    let body = body();
    let take = generate_labelled(&body, seed, seconds, 60.0);
    let first_walk = take.iter().position(|(_, a)| *a == Activity::Walk);
    let frames = take
        .iter()
        .enumerate()
        .map(|(i, (pose, _))| {
            let mut f = ViewFrame::from_pose(&body, i as u64 * 16_667, pose);
            f.contact = contacts(&body, pose);
            f
        })
        .collect();
    (frames, first_walk.map(|i| i + 90))
}

/// The T-pose standing on the floor.
pub fn t_pose_frame() -> ViewFrame {
    let body = body();
    let mut f = ViewFrame::from_pose(&body, 5_000_000, &Pose::rest(body.offsets[0]));
    f.contact = [1.0, 1.0];
    f
}

/// Fixed per-stage timings for panel snapshots (fixture values, not a measurement).
pub fn fixture_timings(i: u64) -> StageTimings {
    StageTimings {
        normalise_ns: 2_000 + i % 7 * 100,
        nets_ns: 250_000 + i % 11 * 1_000,
        physics_ns: 120_000 + i % 5 * 2_000,
        tsn_ns: 60_000,
        total_ns: 440_000 + i % 13 * 3_000,
    }
}

/// Fixed health counters for panel snapshots.
pub fn fixture_health(frames: u64) -> Health {
    Health {
        frames,
        held_sensor_samples: 3,
        sensors_missing_now: 0,
        time_gaps: 1,
        physics_fallbacks: 0,
        non_finite_guards: 0,
    }
}

/// A host status with six sensors (fixture values).
pub fn fixture_status() -> HostStatus {
    HostStatus {
        sensors: Sensor::ALL
            .iter()
            .enumerate()
            .map(|(i, s)| SensorStatus {
                site: s.name().to_string(),
                rate_hz: 60.0 - 0.1 * i as f32,
                loss: 0.004 * i as f32,
                battery: Some(0.9 - 0.1 * i as f32),
                last_error: (i == 4).then(|| "CRC x2".to_string()),
            })
            .collect(),
        config: "full".into(),
        details: vec![
            ("source".into(), "simulated device (pty)".into()),
            ("rate".into(), "60 Hz".into()),
        ],
        recording: None,
        message: None,
        calibration: None,
    }
}

/// Raw sensor frames of a subject standing in `pose` (sensors mounted like their bones, device
/// heading 0) with a sway of `sway_deg`, at 60 Hz from `t0_us`.
pub fn standing_raw(pose: CalibrationPose, sway_deg: f32, n: usize, t0_us: u64) -> Vec<RawFrame> {
    let bones = pose.bone_orientations(&body());
    (0..n)
        .map(|i| {
            let sway = Quat::from_rotation_x(sway_deg.to_radians() * (i as f32 * 0.3).sin());
            let mut orientation = [Quat::IDENTITY; NUM_SENSORS];
            for s in 0..NUM_SENSORS {
                orientation[s] = (sway * bones[s]).normalize();
            }
            RawFrame {
                time_us: t0_us + i as u64 * 16_667,
                frame: SensorFrame {
                    orientation,
                    acceleration: [Vec3::ZERO; NUM_SENSORS],
                },
            }
        })
        .collect()
}
