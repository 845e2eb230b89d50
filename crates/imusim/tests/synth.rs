//! Synthesis against analytic motion.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
use glam::{Quat, Vec3};
use simucap_body::{Body, Joint, Pose, Sensor};
use simucap_imusim::synth::{angular_velocity, second_difference, synthesize_track, SynthConfig};
use simucap_imusim::{synthesize, StreamingSynth, GRAVITY};

const FPS: f32 = 60.0;

/// A point on a circle of radius r at rate w: |a| = r w² at every interior frame, pointing at the
/// centre. The n = 4 stencil on a sinusoid has gain sinc²(w n dt / 2) (see synth.rs docs), so we
/// compare against that exact discrete value and, loosely, against r w².
#[test]
fn circle_centripetal_acceleration() {
    let (r, w) = (0.5f32, 2.0f32);
    let dt = 1.0 / FPS;
    let p: Vec<Vec3> = (0..240)
        .map(|k| {
            let th = w * k as f32 * dt;
            Vec3::new(r * th.cos(), 1.0, r * th.sin())
        })
        .collect();
    let a = second_difference(&p, dt, 4);
    let x = w * 4.0 * dt / 2.0;
    let gain = (x.sin() / x).powi(2);
    for t in 4..236 {
        let expect = r * w * w * gain;
        // f32 positions of magnitude 1 m: error ~ 1e-7 m / (4 dt)² ≈ 2e-5 m/s² per term.
        assert!(
            (a[t].length() - expect).abs() < 1e-3,
            "t={t} |a|={} expect {}",
            a[t].length(),
            expect
        );
        assert!((a[t].length() - r * w * w).abs() < 0.02 * r * w * w);
        // Pointing at the centre (0, 1, 0): horizontal, anti-parallel to the radius.
        let radial = Vec3::new(p[t].x, 0.0, p[t].z).normalize();
        assert!(a[t].normalize().dot(-radial) > 0.9999);
        assert!(a[t].y.abs() < 1e-3);
    }
}

#[test]
fn quadratic_motion_is_exact_and_ends_shrink() {
    // p = 0.5 c t²: the second difference is exact for any n, including the shrunk one at the ends.
    let c = Vec3::new(1.0, -2.0, 0.5);
    let dt = 1.0 / FPS;
    let p: Vec<Vec3> = (0..20).map(|k| 0.5 * c * (k as f32 * dt).powi(2)).collect();
    let a = second_difference(&p, dt, 4);
    assert_eq!(a[0], Vec3::ZERO); // n shrinks to 0 at the very ends
    assert_eq!(a[19], Vec3::ZERO);
    for t in 1..19 {
        assert!((a[t] - c).length() < 2e-2, "t={t} {:?}", a[t]);
    }
    assert_eq!(second_difference(&p[..1], dt, 4), vec![Vec3::ZERO]);
    assert!(second_difference(&[], dt, 4).is_empty());
}

#[test]
fn constant_rate_gives_gyro_in_sensor_frame() {
    // q(t) = q0 · Exp(ω t) rotates about the *body* axis ω: the gyro reads ω at every frame,
    // including the one-sided ends.
    let q0 = Quat::from_euler(glam::EulerRot::YXZ, 0.3, -0.7, 1.1);
    let omega = Vec3::new(0.5, -1.5, 2.0);
    let dt = 1.0 / FPS;
    let q: Vec<Quat> = (0..120)
        .map(|k| q0 * Quat::from_scaled_axis(omega * k as f32 * dt))
        .collect();
    for g in angular_velocity(&q, dt) {
        assert!((g - omega).length() < 2e-3, "{g:?}");
    }
    // About a *world* axis: the sensor-frame rate is q0⁻¹ Ω q0.
    let big = Vec3::new(0.0, 3.0, 0.0);
    let q: Vec<Quat> = (0..120)
        .map(|k| Quat::from_scaled_axis(big * k as f32 * dt) * q0)
        .collect();
    let expect = q0.inverse() * big;
    for g in angular_velocity(&q, dt) {
        assert!((g - expect).length() < 2e-3, "{g:?} vs {expect:?}");
    }
}

#[test]
fn static_pose_reads_gravity_along_sensor_up() {
    let body = Body::default();
    let mut pose = Pose::rest(Vec3::new(0.0, 1.0, 0.0));
    pose.local[Joint::LElbow.index()] = Quat::from_rotation_z(1.0);
    pose.local[Joint::RKnee.index()] = Quat::from_rotation_x(-0.8);
    let poses = vec![pose; 30];
    let frames = synthesize(&body, &poses, FPS);
    assert_eq!(frames.len(), 30);
    for f in &frames {
        for s in Sensor::ALL {
            let i = s.index();
            assert!(f.free_acc[i].length() < 1e-3);
            assert!(f.gyro[i].length() < 1e-4);
            // Sensor's own up axis = R^T y.
            let up_in_sensor = f.ori[i].inverse() * Vec3::Y;
            assert!(
                (f.raw_acc[i] - GRAVITY * up_in_sensor).length() < 1e-3,
                "{s:?}"
            );
            assert!((f.raw_acc[i].length() - 9.81).abs() < 1e-3);
            assert!(f.valid[i]);
        }
    }
    // Rest pose, flat sensors: +9.81 on the sensor's y.
    let frames = synthesize(&body, &[Pose::rest(Vec3::Y); 3], FPS);
    assert!((frames[1].raw_acc[0] - Vec3::new(0.0, 9.81, 0.0)).length() < 1e-4);
}

#[test]
fn body_turning_on_the_spot_matches_analytic_rates() {
    // The whole body spins about world up at w: the pelvis sensor (10 cm behind the root) moves on
    // a circle of radius 0.10 m, so |a| ≈ 0.10 w², and every sensor's gyro is w about its own y.
    let body = Body::default();
    let w = 3.0f32;
    let poses: Vec<Pose> = (0..120)
        .map(|k| {
            let mut p = Pose::rest(Vec3::new(0.0, 1.0, 0.0));
            p.local[0] = Quat::from_rotation_y(w * k as f32 / FPS);
            p
        })
        .collect();
    let frames = synthesize(&body, &poses, FPS);
    let r = body.sensors[Sensor::Pelvis.index()].offset.length();
    let x = w * 4.0 / FPS / 2.0;
    let gain = (x.sin() / x).powi(2);
    for f in &frames[4..116] {
        let a = f.free_acc[Sensor::Pelvis.index()].length();
        assert!((a - r * w * w * gain).abs() < 2e-3, "{a} vs {}", r * w * w);
        for i in 0..6 {
            assert!((f.gyro[i] - Vec3::new(0.0, w, 0.0)).length() < 1e-3);
        }
    }
}

#[test]
fn mounting_rotation_is_applied() {
    let mut body = Body::default();
    let m = Quat::from_rotation_x(0.5);
    body.sensors[Sensor::Head.index()].mounting = m;
    let frames = synthesize(&body, &[Pose::rest(Vec3::Y); 5], FPS);
    assert!(frames[2].ori[Sensor::Head.index()].angle_between(m) < 1e-5);
    let expect = m.inverse() * Vec3::new(0.0, 9.81, 0.0);
    assert!((frames[2].raw_acc[Sensor::Head.index()] - expect).length() < 1e-4);
}

fn wiggle(k: usize) -> Pose {
    let t = k as f32 / FPS;
    let mut p = Pose::rest(Vec3::new(
        0.3 * t,
        1.0 + 0.05 * (5.0 * t).sin(),
        0.1 * t * t,
    ));
    p.local[0] = Quat::from_rotation_y(0.8 * t) * Quat::from_rotation_x(0.2 * (3.0 * t).sin());
    p.local[Joint::LKnee.index()] = Quat::from_rotation_x(-0.6 * (4.0 * t).sin().abs());
    p.local[Joint::RElbow.index()] = Quat::from_rotation_z(0.9 * (2.0 * t).cos());
    p.local[Joint::Neck.index()] = Quat::from_rotation_y(0.4 * (1.5 * t).sin());
    p
}

#[test]
fn streaming_equals_batch() {
    let body = Body::default();
    for len in [1usize, 2, 5, 9, 10, 50] {
        let poses: Vec<Pose> = (0..len).map(wiggle).collect();
        let batch = synthesize(&body, &poses, FPS);
        let mut s = StreamingSynth::new(body.clone(), FPS);
        assert_eq!(s.delay(), 4);
        let mut out = Vec::new();
        for (k, p) in poses.iter().enumerate() {
            if let Some(f) = s.push(p) {
                // Frame k - n comes out when pose k arrives.
                assert_eq!(out.len() + 4, k);
                out.push(f);
            }
        }
        out.extend(s.finish());
        assert_eq!(out.len(), batch.len(), "len {len}");
        for (t, (a, b)) in out.iter().zip(&batch).enumerate() {
            assert_eq!(a, b, "len {len} frame {t}");
        }
    }
}

#[test]
fn track_and_body_paths_agree() {
    // synthesize() and synthesize_track() are the same maths (the BROAD validation uses the
    // latter): check on the right forearm of a moving body.
    let body = Body::default();
    let poses: Vec<Pose> = (0..40).map(wiggle).collect();
    let frames = synthesize(&body, &poses, FPS);
    let (ori, pos) = simucap_imusim::synth::sensor_tracks(&body, &poses);
    let i = Sensor::RightForearm.index();
    let o: Vec<Quat> = ori.iter().map(|q| q[i]).collect();
    let p: Vec<Vec3> = pos.iter().map(|q| q[i]).collect();
    let tr = synthesize_track(&o, &p, 1.0 / FPS, &SynthConfig::for_fps(FPS));
    for (f, s) in frames.iter().zip(&tr) {
        assert_eq!(f.free_acc[i], s.free_acc);
        assert_eq!(f.raw_acc[i], s.raw_acc);
        assert_eq!(f.gyro[i], s.gyro);
    }
}

#[test]
fn n_scales_with_frame_rate() {
    use simucap_imusim::synth::default_n;
    assert_eq!(default_n(60.0), 4);
    assert_eq!(default_n(120.0), 8);
    assert_eq!(default_n(30.0), 2);
    assert_eq!(default_n(285.714), 19);
    assert_eq!(default_n(1.0), 1);
    assert_eq!(default_n(f32::NAN), 1);
}
