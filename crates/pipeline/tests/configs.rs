#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
//! Every configuration over a full performer take (tiny fixture models): raw sensors with mounting
//! rotations and a device heading → calibration on the opening T-pose → pipeline. Outputs finite,
//! unit rotations, contact forces physical (friction cone, only pushing, carrying the body's weight
//! on average); reset restarts the
//! take exactly; missing sensors, non-finite samples and time gaps are held, flagged and recovered.
mod common;

use glam::{Quat, Vec3};
use simucap_body::{Body, NUM_SENSORS};
use simucap_calibration::{calibrate, CalibrationOptions, CalibrationPose, SensorFrame};
use simucap_pipeline::{
    layout, standing_pose, CalibratedFrame, Config, InputFrame, Pipeline, PipelineError,
    PipelineOptions, PoseFrame,
};

const SECONDS: f32 = 20.0;
const MU: f32 = 0.6;

/// Raw device frames of a take: sensor = R_y(-yaw) · bone · mount, acc = R_y(-yaw) · a.
fn raw_frames(take: &common::Take, yaw: f32) -> Vec<SensorFrame> {
    let mounts: [Quat; NUM_SENSORS] = [
        Quat::IDENTITY,
        Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.5),
        Quat::from_euler(glam::EulerRot::XYZ, -0.4, 0.1, 1.2),
        Quat::from_rotation_z(2.0),
        Quat::from_euler(glam::EulerRot::YXZ, 1.0, 0.2, -0.3),
        Quat::from_euler(glam::EulerRot::YXZ, -1.5, -0.2, 0.3),
    ];
    let dev = Quat::from_rotation_y(-yaw);
    take.frames
        .iter()
        .map(|f| SensorFrame {
            orientation: std::array::from_fn(|i| (dev * f.bone[i] * mounts[i]).normalize()),
            acceleration: std::array::from_fn(|i| dev * f.acceleration[i]),
        })
        .collect()
}

/// The take as the pipeline sees it after calibrating on frames 10..100 (the performer's T-pose).
fn calibrated_take(body: &Body) -> (common::Take, Vec<CalibratedFrame>) {
    let take = common::performer_take(body, 1, SECONDS);
    let raw = raw_frames(&take, 0.8);
    let cal = calibrate(
        &raw[10..100],
        CalibrationPose::TPose,
        body,
        &CalibrationOptions::default(),
    )
    .unwrap();
    let frames: Vec<CalibratedFrame> = raw.iter().map(|f| cal.apply(f)).collect();
    // The calibration recovers the segment orientations.
    for (c, t) in frames.iter().zip(&take.frames).step_by(97) {
        for i in 0..NUM_SENSORS {
            assert!(c.bone[i].dot(t.bone[i]).abs() > 1.0 - 1e-5, "sensor {i}");
            assert!((c.acceleration[i] - t.acceleration[i]).length() < 1e-3);
        }
    }
    (take, frames)
}

fn check_frame(config: Config, body: &Body, f: &PoseFrame, k: usize) {
    let ctx = format!("{config} frame {k}");
    for q in f.local.iter().chain(&f.kinematic_local) {
        assert!(
            q.is_finite() && (q.length() - 1.0).abs() < 1e-3,
            "{ctx}: {q}"
        );
    }
    assert!(f.root.is_finite(), "{ctx}");
    for p in &f.joints {
        assert!(p.is_finite(), "{ctx}");
    }
    assert!(
        (f.joints[0] - f.root).length() < 1e-5,
        "{ctx}: joint 0 is the root"
    );
    let g = simucap_body::forward_kinematics(
        body,
        &simucap_body::Pose {
            local: f.local,
            root: f.root,
        },
    );
    for (a, b) in g.positions.iter().zip(&f.joints) {
        assert!(
            (*a - *b).length() < 1e-4,
            "{ctx}: joints are the FK of the pose"
        );
    }
    for c in f.contact {
        assert!((0.0..=1.0).contains(&c), "{ctx}: contact {c}");
    }
    for force in f.contact_force {
        assert!(force.is_finite(), "{ctx}");
        if !config.has_physics() {
            assert_eq!(force, Vec3::ZERO, "{ctx}: no physics, no force");
            continue;
        }
        // The floor only pushes, inside the friction cone (a sum of in-cone point forces stays in
        // the cone). No per-frame bound: the tiny models' poses jump, and the impacts are real.
        assert!(force.y >= -1e-3, "{ctx}: pulling force {force}");
        let tangential = Vec3::new(force.x, 0.0, force.z).length();
        assert!(
            tangential <= MU * force.y * 1.001 + 1e-2,
            "{ctx}: outside the cone {force}"
        );
    }
}

fn run_take(
    p: &mut Pipeline,
    frames: &[CalibratedFrame],
    config: Config,
    body: &Body,
) -> Vec<PoseFrame> {
    frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let out = p.step(&common::all_present(k, *f)).unwrap().clone();
            check_frame(config, body, &out, k);
            out
        })
        .collect()
}

fn whole_take(config: Config) {
    if !common::runtime_or_skip(&format!("whole take {config}")) {
        return;
    }
    let body = Body::default();
    let (_take, frames) = calibrated_take(&body);
    let mut p = common::pipeline(config, &body);
    assert_eq!(p.config(), config);
    assert!(
        p.manifest_version().contains(config.name()),
        "{}",
        p.manifest_version()
    );
    p.reset(&standing_pose(&body, CalibrationPose::TPose));
    let outs = run_take(&mut p, &frames, config, &body);
    let h = *p.health();
    assert_eq!(h.frames, frames.len() as u64);
    assert_eq!(
        h.held_sensor_samples + h.time_gaps + h.non_finite_guards + h.net_resets,
        0,
        "{h:?}"
    );
    let weight = body.mass * 9.81;
    let mean_fy: f32 = outs
        .iter()
        .map(|o| o.contact_force[0].y + o.contact_force[1].y)
        .sum::<f32>()
        / outs.len() as f32;
    let heights: Vec<f32> = outs.iter().map(|o| o.root.y).collect();
    let (lo, hi) = heights
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    let travelled = (outs.last().unwrap().root - outs[0].root).length();
    let mean_ms =
        outs.iter().map(|o| o.timings.total_ns as f64).sum::<f64>() / outs.len() as f64 / 1e6;
    println!(
        "{config}: {} frames; root height {lo:.3}..{hi:.3} m; end-to-start {travelled:.2} m; mean vertical contact force {:.2} body weights; physics fallbacks {}; mean step {mean_ms:.2} ms (test profile)",
        outs.len(),
        mean_fy / weight,
        h.physics_fallbacks
    );
    if config.has_physics() {
        // Vertical momentum balance: averaged over a take that starts and ends on the ground,
        // the floor carries the body's weight (the rest is the penalised root residual).
        assert!(
            (0.7..1.5).contains(&(mean_fy / weight)),
            "{config}: mean vertical contact force {mean_fy} N, body weight {weight} N"
        );
    } else {
        // The floor constraint of the kinematic translation.
        let soles = body.foot_contact_points();
        for (k, o) in outs.iter().enumerate() {
            let g = simucap_body::forward_kinematics(
                &body,
                &simucap_body::Pose {
                    local: o.local,
                    root: o.root,
                },
            );
            let mut lowest = f32::INFINITY;
            for (s, j) in soles
                .iter()
                .zip([simucap_body::Joint::LAnkle, simucap_body::Joint::RAnkle])
            {
                for p in [s.heel, s.toe] {
                    lowest = lowest.min((g.positions[j.index()] + g.rotations[j.index()] * p).y);
                }
            }
            assert!(
                lowest > -1e-4,
                "frame {k}: a foot is {lowest} m below the floor"
            );
        }
    }
    assert!(lo.is_finite() && hi.is_finite());
}

#[test]
fn whole_take_kinematic() {
    whole_take(Config::Kinematic);
}

#[test]
fn whole_take_old() {
    whole_take(Config::Old);
}

#[test]
fn whole_take_old_tsn() {
    whole_take(Config::OldTsn);
}

#[test]
fn whole_take_full() {
    whole_take(Config::Full);
}

/// After `reset` the same frames give the same outputs (state fully restarted: nets, physics, TSN,
/// translation, counters).
fn reset_restarts(config: Config) {
    if !common::runtime_or_skip(&format!("reset {config}")) {
        return;
    }
    let body = Body::default();
    let (_take, frames) = calibrated_take(&body);
    let frames = &frames[..240];
    let start = standing_pose(&body, CalibrationPose::TPose);
    let mut p = common::pipeline(config, &body);
    let a = run_take(&mut p, frames, config, &body);
    // Something else in between: a different stretch of the take.
    let _ = run_take(&mut p, &frames[100..], config, &body);
    p.reset(&start);
    assert_eq!(p.health().frames, 0);
    assert_eq!(p.output().root, start.root);
    let b = run_take(&mut p, frames, config, &body);
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x.local, y.local, "{config} frame {k}");
        assert_eq!(x.root, y.root, "{config} frame {k}");
        assert_eq!(x.contact, y.contact, "{config} frame {k}");
        assert_eq!(x.contact_force, y.contact_force, "{config} frame {k}");
    }
    assert_eq!(p.health().frames, frames.len() as u64);
}

#[test]
fn reset_restarts_the_take_full() {
    reset_restarts(Config::Full);
}

#[test]
fn reset_restarts_the_take_kinematic() {
    reset_restarts(Config::Kinematic);
}

#[test]
fn missing_sensors_and_gaps_are_held_flagged_and_recovered() {
    if !common::runtime_or_skip("missing sensors") {
        return;
    }
    let body = Body::default();
    let (_take, frames) = calibrated_take(&body);
    let frames = &frames[..700];
    let mut p = common::pipeline(Config::Full, &body);
    let mut time = 0u64;
    for (k, f) in frames.iter().enumerate() {
        let mut input = InputFrame::all_present(time, *f);
        time += 16_667;
        if (300..360).contains(&k) {
            // The left forearm drops out (its slot holds garbage).
            input.present[4] = false;
            input.frame.bone[4] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 0.0);
            input.frame.acceleration[4] = Vec3::splat(f32::INFINITY);
        }
        if k == 400 {
            // Present but not finite: guarded like a dropout.
            input.frame.acceleration[2] = Vec3::new(f32::NAN, 0.0, 0.0);
        }
        if k == 450 {
            // A zero quaternion (a decoder's "no data").
            input.frame.bone[1] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        }
        if (500..530).contains(&k) {
            input.present = [false; NUM_SENSORS];
        }
        if k == 600 {
            time += 250_000; // a quarter-second gap
        }
        let out = p.step(&input).unwrap().clone();
        check_frame(Config::Full, &body, &out, k);
        let h = out.health;
        match k {
            300..=359 => assert_eq!(h.sensors_missing_now, 1, "frame {k}"),
            400 | 450 => assert_eq!(h.sensors_missing_now, 1, "frame {k}"),
            500..=529 => assert_eq!(h.sensors_missing_now, 6, "frame {k}"),
            _ => assert_eq!(h.sensors_missing_now, 0, "frame {k}"),
        }
        if k == 360 || k == 530 || k == 610 {
            // Recovered: the input is this frame's own, normalised afresh.
            let mut x = [0.0f32; layout::INPUT_DIM];
            layout::normalise_imu(
                &f.bone.map(|q| q.normalize()),
                &f.acceleration,
                30.0,
                &mut x,
            );
            assert!(common::max_abs_diff(p.features(), &x) < 1e-6, "frame {k}");
        }
        if k == 359 {
            // Held: sensor 4's rotation block is still frame 299's.
            let mut x = [0.0f32; layout::INPUT_DIM];
            let mut bone = f.bone;
            let mut acc = f.acceleration;
            bone[4] = frames[299].bone[4];
            acc[4] = frames[299].acceleration[4];
            layout::normalise_imu(&bone.map(|q| q.normalize()), &acc, 30.0, &mut x);
            assert!(common::max_abs_diff(p.features(), &x) < 1e-6, "frame {k}");
        }
    }
    let h = *p.health();
    assert_eq!(h.held_sensor_samples, 60 + 1 + 1 + 30 * 6, "{h:?}");
    assert_eq!(
        h.non_finite_guards, 2,
        "present but not finite: frames 400 and 450; {h:?}"
    );
    assert_eq!(h.time_gaps, 1, "{h:?}");
    assert_eq!(h.frames, frames.len() as u64);
}

#[test]
fn missing_or_mismatched_models_are_clear_errors() {
    let body = Body::default();
    let dir = std::env::temp_dir().join(format!("simucap-pipeline-test-{}", std::process::id()));
    let opts = |config| PipelineOptions {
        models_dir: dir.clone(),
        config,
        ort_library: None,
        threads: 1,
    };
    let e = Pipeline::new(&opts(Config::Full), &body).unwrap_err();
    assert!(matches!(e, PipelineError::ModelsMissing { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("full/manifest.json") && msg.contains("simucap_train"),
        "{msg}"
    );

    // A manifest of another configuration, and one with another normalisation.
    let text = std::fs::read_to_string(common::models_dir().join("old/manifest.json")).unwrap();
    std::fs::create_dir_all(dir.join("old_tsn")).unwrap();
    std::fs::write(dir.join("old_tsn/manifest.json"), &text).unwrap();
    let e = Pipeline::new(&opts(Config::OldTsn), &body).unwrap_err();
    assert!(
        e.to_string().contains("is for configuration \"old\""),
        "{e}"
    );
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["layout"]["input"]["acc_scale"] = serde_json::json!(-1.0);
    std::fs::create_dir_all(dir.join("old")).unwrap();
    std::fs::write(dir.join("old/manifest.json"), m.to_string()).unwrap();
    let e = Pipeline::new(&opts(Config::Old), &body).unwrap_err();
    assert!(e.to_string().contains("acc_scale"), "{e}");
    m["layout"]["input"]["acc_scale"] = serde_json::json!(30.0);
    m["layout"]["pose"]["joints"] = serde_json::json!([1, 2, 3]);
    std::fs::write(dir.join("old/manifest.json"), m.to_string()).unwrap();
    let e = Pipeline::new(&opts(Config::Old), &body).unwrap_err();
    assert!(e.to_string().contains("pose.joints"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
