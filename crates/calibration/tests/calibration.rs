//! Calibration against synthetic standing-still data with known answers.
//!
//! Data: `simucap_body` forward kinematics of the T-pose / N-pose gives each sensor's bone
//! orientation `R_bone` (body frame, facing +z). A random mounting `M` (sensor → segment, as in
//! `simucap_body::SensorSite::mounting`) and a random heading ψ give the device-world readings
//! `R_sensor = R_y(ψ)^{-1} R_bone M · noise`, `a = R_y(ψ)^{-1} (offset + noise)`. The calibration
//! must recover ψ, `R_sensor_to_bone = M^{-1}` and the offsets.
//!
//! Tolerances: orientation noise is 0.5° RMS per frame and 180 frames are averaged, so the mean's
//! error is about 0.5° / sqrt(180) ≈ 0.04°; 0.5° (the brief's bound) leaves an order of magnitude.
//! Acceleration noise 0.05 m/s² per axis averages to 0.004 m/s²; the bound is 0.02 m/s².
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use simucap_body::{Body, Sensor, NUM_SENSORS};
use simucap_calibration::{
    assess_stillness, calibrate, rotation_angle, Calibration, CalibrationError, CalibrationOptions,
    CalibrationPose, HeadingSource, SensorFrame, StillnessThresholds,
};

const FRAMES: usize = 180; // 3 s at 60 Hz
const ORIENT_NOISE_DEG: f32 = 0.5;
const ACC_NOISE: f32 = 0.05;

fn random_quat(rng: &mut ChaCha8Rng) -> Quat {
    loop {
        let v = glam::Vec4::new(
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
        );
        if v.length() > 1e-3 {
            return Quat::from_vec4(v.normalize());
        }
    }
}

fn random_dir(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = Vec3::new(
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
        );
        if v.length() > 1e-3 {
            return v.normalize();
        }
    }
}

/// A rotation about a random axis by an angle ~ N(0, sigma).
fn small_rotation(rng: &mut ChaCha8Rng, sigma_deg: f32) -> Quat {
    let angle: f32 = Normal::new(0.0, sigma_deg.to_radians())
        .unwrap()
        .sample(rng);
    Quat::from_axis_angle(random_dir(rng), angle)
}

struct Truth {
    yaw: f32,
    mounting: [Quat; NUM_SENSORS],
    offset: [Vec3; NUM_SENSORS],
}

/// Random mountings; the pelvis one maps the sensor's +z (the default heading axis) to a forward
/// direction tilted up or down by up to 40°, with a random roll about it (so the heading
/// assumption holds while the mounting is otherwise arbitrary).
fn random_truth(rng: &mut ChaCha8Rng) -> Truth {
    let mut mounting = [Quat::IDENTITY; NUM_SENSORS];
    for m in mounting.iter_mut() {
        *m = random_quat(rng);
    }
    let tilt: f32 = rng.random_range(-40.0f32..40.0).to_radians();
    let roll: f32 = rng.random_range(-180.0f32..180.0).to_radians();
    let forward = Vec3::new(0.0, tilt.sin(), tilt.cos());
    mounting[Sensor::Pelvis.index()] =
        Quat::from_rotation_arc(Vec3::Z, forward) * Quat::from_axis_angle(Vec3::Z, roll);
    let mut offset = [Vec3::ZERO; NUM_SENSORS];
    for o in offset.iter_mut() {
        *o = Vec3::new(
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
        );
    }
    Truth {
        yaw: rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
        mounting,
        offset,
    }
}

fn synth(
    rng: &mut ChaCha8Rng,
    pose: CalibrationPose,
    t: &Truth,
    n: usize,
    orient_noise_deg: f32,
    acc_noise: f32,
) -> Vec<SensorFrame> {
    let bones = pose.bone_orientations(&Body::new(1.75, 70.0));
    let dev = Quat::from_rotation_y(t.yaw).inverse();
    let acc = Normal::new(0.0, acc_noise).unwrap();
    (0..n)
        .map(|_| {
            let mut f = SensorFrame {
                orientation: [Quat::IDENTITY; NUM_SENSORS],
                acceleration: [Vec3::ZERO; NUM_SENSORS],
            };
            for i in 0..NUM_SENSORS {
                f.orientation[i] =
                    (dev * bones[i] * t.mounting[i] * small_rotation(rng, orient_noise_deg))
                        .normalize();
                let noise = Vec3::new(acc.sample(rng), acc.sample(rng), acc.sample(rng));
                f.acceleration[i] = dev * (t.offset[i] + noise);
            }
            f
        })
        .collect()
}

fn yaw_error_deg(a: f32, b: f32) -> f32 {
    rotation_angle(Quat::from_rotation_y(a), Quat::from_rotation_y(b)).to_degrees()
}

fn check_recovery(pose: CalibrationPose, seed: u64) -> (f32, f32, f32) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let truth = random_truth(&mut rng);
    let frames = synth(&mut rng, pose, &truth, FRAMES, ORIENT_NOISE_DEG, ACC_NOISE);
    let body = Body::new(1.75, 70.0);
    let cal = calibrate(&frames, pose, &body, &CalibrationOptions::default()).unwrap();
    let yaw_err = yaw_error_deg(cal.heading_yaw, truth.yaw);
    let mut worst_mount = 0.0f32;
    let mut worst_acc = 0.0f32;
    for i in 0..NUM_SENSORS {
        let e = rotation_angle(cal.sensor_to_bone[i], truth.mounting[i].inverse()).to_degrees();
        worst_mount = worst_mount.max(e);
        worst_acc = worst_acc.max((cal.acc_offset[i] - truth.offset[i]).length());
    }
    assert!(
        yaw_err < 0.5,
        "seed {seed} {pose:?}: heading error {yaw_err}°"
    );
    assert!(
        worst_mount < 0.5,
        "seed {seed} {pose:?}: mounting error {worst_mount}°"
    );
    assert!(
        worst_acc < 0.02,
        "seed {seed} {pose:?}: offset error {worst_acc} m/s²"
    );
    // Applying the calibration to a clean frame of the same pose gives its bones back.
    let clean = synth(&mut rng, pose, &truth, 1, 0.0, 0.0);
    let out = cal.apply(&clean[0]);
    let bones = pose.bone_orientations(&body);
    for i in 0..NUM_SENSORS {
        let e = rotation_angle(out.bone[i], bones[i]).to_degrees();
        assert!(e < 0.5, "seed {seed}: applied bone {i} off by {e}°");
        let a = out.acceleration[i].length();
        assert!(
            a < 0.02,
            "seed {seed}: applied acceleration {i} is {a} m/s² (expected 0)"
        );
    }
    (yaw_err, worst_mount, worst_acc)
}

#[test]
fn t_pose_recovers_random_mountings_heading_and_offsets() {
    let mut worst = (0.0f32, 0.0f32, 0.0f32);
    for seed in 0..20 {
        let (a, b, c) = check_recovery(CalibrationPose::TPose, seed);
        worst = (worst.0.max(a), worst.1.max(b), worst.2.max(c));
    }
    println!(
        "T-pose, 20 seeds: worst heading {:.3}°, worst mounting {:.3}°, worst offset {:.4} m/s²",
        worst.0, worst.1, worst.2
    );
}

#[test]
fn n_pose_recovers_random_mountings_heading_and_offsets() {
    let mut worst = (0.0f32, 0.0f32, 0.0f32);
    for seed in 100..120 {
        let (a, b, c) = check_recovery(CalibrationPose::NPose, seed);
        worst = (worst.0.max(a), worst.1.max(b), worst.2.max(c));
    }
    println!(
        "N-pose, 20 seeds: worst heading {:.3}°, worst mounting {:.3}°, worst offset {:.4} m/s²",
        worst.0, worst.1, worst.2
    );
}

#[test]
fn n_pose_forearms_hang_down_and_differ_from_t_pose() {
    let body = Body::new(1.75, 70.0);
    let n = CalibrationPose::NPose.bone_orientations(&body);
    let t = CalibrationPose::TPose.bone_orientations(&body);
    // Left forearm's bone axis (+x at rest) points down in the N-pose; right's (−x) too.
    assert!((n[Sensor::LeftForearm.index()] * Vec3::X - Vec3::NEG_Y).length() < 1e-5);
    assert!((n[Sensor::RightForearm.index()] * Vec3::NEG_X - Vec3::NEG_Y).length() < 1e-5);
    for s in [
        Sensor::Pelvis,
        Sensor::LeftLowerLeg,
        Sensor::RightLowerLeg,
        Sensor::Head,
    ] {
        assert!(rotation_angle(n[s.index()], t[s.index()]) < 1e-6);
    }
}

#[test]
fn calibrating_n_pose_data_as_t_pose_gets_the_forearms_wrong() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let truth = random_truth(&mut rng);
    let frames = synth(&mut rng, CalibrationPose::NPose, &truth, FRAMES, 0.5, 0.05);
    let wrong = calibrate(
        &frames,
        CalibrationPose::TPose,
        &Body::new(1.75, 70.0),
        &CalibrationOptions::default(),
    )
    .unwrap();
    let i = Sensor::LeftForearm.index();
    let e = rotation_angle(wrong.sensor_to_bone[i], truth.mounting[i].inverse()).to_degrees();
    assert!(
        (e - 90.0).abs() < 1.0,
        "expected a 90° forearm error, got {e}°"
    );
}

#[test]
fn heading_reset_re_estimates_only_the_yaw() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut truth = random_truth(&mut rng);
    let body = Body::new(1.75, 70.0);
    let frames = synth(&mut rng, CalibrationPose::TPose, &truth, FRAMES, 0.5, 0.05);
    let mut cal = calibrate(
        &frames,
        CalibrationPose::TPose,
        &body,
        &CalibrationOptions::default(),
    )
    .unwrap();
    let before = cal;
    // The device's world frame drifts by 37° about the vertical; the subject stands facing forward
    // (any arm pose: only the pelvis is used). Use the N-pose to show the arms do not matter.
    let drift = 37f32.to_radians();
    truth.yaw += drift;
    let later = synth(&mut rng, CalibrationPose::NPose, &truth, FRAMES, 0.5, 0.05);
    let delta = cal
        .heading_reset(&later, &StillnessThresholds::default(), 60)
        .unwrap();
    assert!(
        (delta - drift).abs().to_degrees() < 0.5,
        "delta {}°",
        delta.to_degrees()
    );
    assert!(yaw_error_deg(cal.heading_yaw, truth.yaw) < 0.5);
    assert_eq!(cal.sensor_to_bone, before.sensor_to_bone);
    assert_eq!(cal.acc_offset, before.acc_offset);
    let clean = synth(&mut rng, CalibrationPose::NPose, &truth, 1, 0.0, 0.0);
    let out = cal.apply(&clean[0]);
    let bones = CalibrationPose::NPose.bone_orientations(&body);
    for i in 0..NUM_SENSORS {
        assert!(rotation_angle(out.bone[i], bones[i]).to_degrees() < 0.5);
    }
}

#[test]
fn explicit_yaw_heading_is_used_as_given() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let truth = random_truth(&mut rng);
    let frames = synth(&mut rng, CalibrationPose::TPose, &truth, FRAMES, 0.5, 0.05);
    let opts = CalibrationOptions {
        heading: HeadingSource::Yaw(truth.yaw),
        ..Default::default()
    };
    let cal = calibrate(
        &frames,
        CalibrationPose::TPose,
        &Body::new(1.6, 55.0),
        &opts,
    )
    .unwrap();
    assert!(yaw_error_deg(cal.heading_yaw, truth.yaw) < 1e-3);
    for i in 0..NUM_SENSORS {
        assert!(
            rotation_angle(cal.sensor_to_bone[i], truth.mounting[i].inverse()).to_degrees() < 0.5
        );
    }
}

#[test]
fn stillness_quality_reports_the_noise_level() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let truth = random_truth(&mut rng);
    let frames = synth(&mut rng, CalibrationPose::TPose, &truth, FRAMES, 0.5, 0.05);
    let q = assess_stillness(&frames, &StillnessThresholds::default()).unwrap();
    assert!(q.still);
    assert_eq!(q.frames, FRAMES);
    for s in q.sensors {
        // RMS angle of N(0, 0.5°) rotations is 0.5°; acc std of 3 axes of 0.05 is 0.087.
        assert!((0.35..0.65).contains(&s.angular_spread_deg), "{s:?}");
        assert!((0.07..0.10).contains(&s.acc_std), "{s:?}");
    }
}

#[test]
fn moving_subject_is_refused_and_names_the_sensor() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let truth = random_truth(&mut rng);
    let mut frames = synth(&mut rng, CalibrationPose::TPose, &truth, FRAMES, 0.5, 0.05);
    // The left forearm turns at 30°/s for the 3 s.
    let i = Sensor::LeftForearm.index();
    for (k, f) in frames.iter_mut().enumerate() {
        let angle = (30.0f32 * k as f32 / 60.0).to_radians();
        f.orientation[i] = (Quat::from_rotation_x(angle) * f.orientation[i]).normalize();
    }
    let q = assess_stillness(&frames, &StillnessThresholds::default()).unwrap();
    assert!(!q.still);
    assert_eq!(
        q.worst(&StillnessThresholds::default()).0,
        Sensor::LeftForearm
    );
    let err = calibrate(
        &frames,
        CalibrationPose::TPose,
        &Body::new(1.75, 70.0),
        &CalibrationOptions::default(),
    )
    .unwrap_err();
    match &err {
        CalibrationError::NotStill { sensor, .. } => assert_eq!(*sensor, "left_forearm"),
        other => panic!("expected NotStill, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("not standing still") && msg.contains("left_forearm"),
        "{msg}"
    );
    println!("moving subject: {msg}");

    // Shaking (accelerations) is refused too.
    let mut shaky = synth(&mut rng, CalibrationPose::TPose, &truth, FRAMES, 0.5, 1.0);
    shaky.truncate(FRAMES);
    assert!(matches!(
        calibrate(
            &shaky,
            CalibrationPose::TPose,
            &Body::new(1.75, 70.0),
            &CalibrationOptions::default()
        ),
        Err(CalibrationError::NotStill { .. })
    ));
}

#[test]
fn bad_input_gives_clear_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let truth = random_truth(&mut rng);
    let body = Body::new(1.75, 70.0);
    let opts = CalibrationOptions::default();
    let frames = synth(&mut rng, CalibrationPose::TPose, &truth, FRAMES, 0.5, 0.05);

    let err = calibrate(&frames[..30], CalibrationPose::TPose, &body, &opts).unwrap_err();
    assert_eq!(err, CalibrationError::TooFewFrames { got: 30, min: 60 });
    assert!(err.to_string().contains("at least 60 frames"));
    assert!(matches!(
        calibrate(&[], CalibrationPose::TPose, &body, &opts),
        Err(CalibrationError::TooFewFrames { got: 0, .. })
    ));

    let mut nan = frames.clone();
    nan[7].orientation[Sensor::Head.index()].x = f32::NAN;
    let err = calibrate(&nan, CalibrationPose::TPose, &body, &opts).unwrap_err();
    assert_eq!(
        err,
        CalibrationError::NonFinite {
            frame: 7,
            sensor: "head",
            what: "orientation"
        }
    );
    println!("NaN: {err}");

    let mut nan = frames.clone();
    nan[12].acceleration[Sensor::RightLowerLeg.index()].y = f32::INFINITY;
    assert_eq!(
        calibrate(&nan, CalibrationPose::TPose, &body, &opts).unwrap_err(),
        CalibrationError::NonFinite {
            frame: 12,
            sensor: "right_lower_leg",
            what: "acceleration"
        }
    );

    let mut scaled = frames.clone();
    scaled[3].orientation[0] *= 2.0;
    assert!(matches!(
        calibrate(&scaled, CalibrationPose::TPose, &body, &opts),
        Err(CalibrationError::NotUnit {
            frame: 3,
            sensor: "pelvis",
            ..
        })
    ));

    // Heading axis that points vertically in the world (sensor +y on an upright pelvis mounting).
    let vertical = CalibrationOptions {
        heading: HeadingSource::PelvisAxis(truth.mounting[0].inverse() * Vec3::Y),
        ..Default::default()
    };
    assert!(matches!(
        calibrate(&frames, CalibrationPose::TPose, &body, &vertical),
        Err(CalibrationError::HeadingAxisVertical { .. })
    ));

    let nan_yaw = CalibrationOptions {
        heading: HeadingSource::Yaw(f32::NAN),
        ..Default::default()
    };
    assert!(calibrate(&frames, CalibrationPose::TPose, &body, &nan_yaw).is_err());

    let mut cal = calibrate(&frames, CalibrationPose::TPose, &body, &opts).unwrap();
    assert!(matches!(
        cal.heading_reset(&frames[..10], &StillnessThresholds::default(), 60),
        Err(CalibrationError::TooFewFrames { .. })
    ));
}

#[test]
fn json_round_trip_and_bad_files() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let truth = random_truth(&mut rng);
    let frames = synth(&mut rng, CalibrationPose::NPose, &truth, FRAMES, 0.5, 0.05);
    let cal = calibrate(
        &frames,
        CalibrationPose::NPose,
        &Body::new(1.75, 70.0),
        &CalibrationOptions::default(),
    )
    .unwrap();
    let text = cal.to_json();
    assert!(text.contains("\"format\": \"simucap-calibration\""));
    assert!(text.contains("\"quaternion_order\": \"xyzw\""));
    assert!(text.contains("\"pose\": \"n_pose\""));
    let back = Calibration::from_json(&text).unwrap();
    assert_eq!(back, cal);

    let swap = text.replacen("\"pelvis\"", "\"head_x\"", 1);
    let err = Calibration::from_json(&swap).unwrap_err();
    assert!(err.to_string().contains("expected \"pelvis\""), "{err}");
    let fmt = text.replacen("simucap-calibration", "something-else", 1);
    assert!(Calibration::from_json(&fmt).is_err());
    let ver = text.replacen("\"version\": 1", "\"version\": 99", 1);
    assert!(Calibration::from_json(&ver)
        .unwrap_err()
        .to_string()
        .contains("version 99"));
    assert!(Calibration::from_json("{ not json").is_err());
    assert!(Calibration::from_json("").is_err());
    // A non-unit quaternion.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["sensors"][2]["sensor_to_bone"] = serde_json::json!([1.0, 1.0, 0.0, 0.0]);
    let err = Calibration::from_json(&v.to_string()).unwrap_err();
    assert!(err.to_string().contains("norm"), "{err}");
}
