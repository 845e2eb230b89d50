//! Noise model: seeding, magnitudes, consistency of the derived quantities, dropouts.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
use glam::{Quat, Vec3};
use simucap_body::{Body, Joint, Pose};
use simucap_imusim::{synthesize, ImuFrame, NoiseModel, GRAVITY};

const FPS: f32 = 60.0;

fn clean(len: usize) -> Vec<ImuFrame> {
    let body = Body::default();
    let poses: Vec<Pose> = (0..len)
        .map(|k| {
            let t = k as f32 / FPS;
            let mut p = Pose::rest(Vec3::new(0.2 * t, 1.0, 0.0));
            p.local[0] = Quat::from_rotation_y(0.5 * t);
            p.local[Joint::LElbow.index()] = Quat::from_rotation_z(0.8 * (2.0 * t).sin());
            p
        })
        .collect();
    synthesize(&body, &poses, FPS)
}

fn still(len: usize) -> Vec<ImuFrame> {
    synthesize(&Body::default(), &vec![Pose::rest(Vec3::Y); len], FPS)
}

#[test]
fn seeded_and_deterministic() {
    let c = clean(200);
    let m = NoiseModel::default();
    let a = m.apply(&c, FPS, 7);
    let b = m.apply(&c, FPS, 7);
    assert_eq!(a, b);
    let d = m.apply(&c, FPS, 8);
    assert_ne!(a, d);
    // Streaming form = batch form.
    let mut st = m.start(FPS, 7);
    let s: Vec<ImuFrame> = c.iter().map(|f| st.apply_frame(f)).collect();
    assert_eq!(s, a);
}

#[test]
fn none_is_identity() {
    let c = clean(100);
    let n = NoiseModel::none().apply(&c, FPS, 1);
    for (a, b) in c.iter().zip(&n) {
        for i in 0..6 {
            assert!(a.ori[i].angle_between(b.ori[i]) < 1e-3);
            assert!((a.free_acc[i] - b.free_acc[i]).length() < 1e-3);
            assert!((a.raw_acc[i] - b.raw_acc[i]).length() < 1e-5);
            assert_eq!(a.gyro[i], b.gyro[i]);
            assert!(b.valid[i]);
        }
    }
}

fn std_per_axis(v: &[Vec3]) -> f32 {
    let n = v.len() as f32;
    let mean = v.iter().copied().sum::<Vec3>() / n;
    (v.iter().map(|x| (*x - mean).length_squared()).sum::<f32>() / (3.0 * n)).sqrt()
}

#[test]
fn white_noise_has_the_documented_size() {
    // Only white noise: per-sample std = density · √fps.
    let m = NoiseModel {
        acc_white: 0.01,
        gyro_white: 0.002,
        ..NoiseModel::none()
    };
    let c = still(6000);
    let n = m.apply(&c, FPS, 3);
    let g: Vec<Vec3> = n.iter().map(|f| f.gyro[2]).collect();
    let a: Vec<Vec3> = n.iter().map(|f| f.raw_acc[2]).collect();
    // 18000 samples: the std estimate is within ~1.5 % (3 sigma); allow 5 %.
    assert!((std_per_axis(&g) / (0.002 * FPS.sqrt()) - 1.0).abs() < 0.05);
    assert!((std_per_axis(&a) / (0.01 * FPS.sqrt()) - 1.0).abs() < 0.05);
}

#[test]
fn bias_random_walk_grows_like_sqrt_time() {
    // Var(b(T)) = σ² T. Over 64 seeds × 6 sensors × 3 axes the RMS at T = 100 s is σ √100
    // within ~7 % (1152 samples); allow 15 %.
    let sigma = 1e-3;
    let m = NoiseModel {
        gyro_bias_walk: sigma,
        ..NoiseModel::none()
    };
    let c = still(6000);
    let mut ss = 0f64;
    let mut k = 0;
    for seed in 0..64 {
        let n = m.apply(&c, FPS, seed);
        let last = n.last().unwrap();
        for i in 0..6 {
            ss += last.gyro[i].length_squared() as f64;
            k += 3;
        }
    }
    let rms = (ss / k as f64).sqrt();
    let expect = sigma as f64 * 100f64.sqrt();
    assert!((rms / expect - 1.0).abs() < 0.15, "{rms} vs {expect}");
}

#[test]
fn mounting_error_rotates_sensor_frame_consistently() {
    let m = NoiseModel {
        mounting_std: 0.3,
        ..NoiseModel::none()
    };
    let c = clean(50);
    let st = m.start(FPS, 11);
    let n = m.apply(&c, FPS, 11);
    for i in 0..6 {
        let q_m = st.mounting(i).unwrap();
        assert!(q_m.angle_between(Quat::IDENTITY) > 1e-4);
        for (a, b) in c.iter().zip(&n) {
            assert!(b.ori[i].angle_between(a.ori[i] * q_m) < 1e-3);
            // The world-frame specific force is unchanged by the mounting rotation...
            assert!((b.ori[i] * b.raw_acc[i] - a.ori[i] * a.raw_acc[i]).length() < 1e-3);
            // ... so is the free acceleration, and the gyro is the same rate in the new frame.
            assert!((b.free_acc[i] - a.free_acc[i]).length() < 1e-3);
            assert!((q_m * b.gyro[i] - a.gyro[i]).length() < 1e-4);
        }
    }
}

#[test]
fn tilt_calibration_error_leaks_gravity_into_free_acc() {
    let tilt = 2f32.to_radians();
    // A fixed tilt (std tiny → use a large std and measure the realised one instead).
    let m = NoiseModel {
        cal_tilt_std: tilt,
        ..NoiseModel::none()
    };
    let n = m.apply(&still(10), FPS, 5);
    for i in 0..6 {
        // At rest: |free| = 2 g sin(θ/2) for a tilt θ of the reported orientation.
        let theta = n[5].ori[i].angle_between(still(10)[5].ori[i]);
        let expect = 2.0 * GRAVITY * (theta / 2.0).sin();
        assert!(
            (n[5].free_acc[i].length() - expect).abs() < 1e-3,
            "{} vs {expect}",
            n[5].free_acc[i].length()
        );
    }
}

#[test]
fn heading_drift_and_calibration_keep_gravity_out() {
    // Heading errors rotate about up: gravity stays removed from the free acceleration at rest.
    let m = NoiseModel {
        heading_walk: 0.05,
        cal_heading_std: 0.2,
        ..NoiseModel::none()
    };
    let n = m.apply(&still(600), FPS, 9);
    let mut moved = 0.0f32;
    for f in &n {
        for i in 0..6 {
            assert!(f.free_acc[i].length() < 1e-3);
            moved = moved.max(f.ori[i].angle_between(Quat::IDENTITY));
        }
    }
    assert!(moved > 0.01);
}

#[test]
fn dropouts_happen_at_the_set_rate_and_hold_the_last_sample() {
    let m = NoiseModel {
        dropout_rate: 1.0,
        dropout_max_frames: 6,
        acc_white: 0.01,
        ..NoiseModel::none()
    };
    let c = still(60 * 300);
    let n = m.apply(&c, FPS, 2);
    let mut bursts = 0;
    let mut invalid = 0;
    for i in 0..6 {
        for k in 1..n.len() {
            if !n[k].valid[i] {
                invalid += 1;
                assert_eq!(n[k].raw_acc[i], n[k - 1].raw_acc[i], "held sample");
                if n[k - 1].valid[i] {
                    bursts += 1;
                }
            }
        }
    }
    // Expected bursts: rate × time × sensors = 1 × 300 × 6 = 1800 (minus time spent inside
    // bursts, ~6 %); mean length 3.5 frames.
    assert!((1500..2000).contains(&bursts), "{bursts}");
    let mean_len = invalid as f32 / bursts as f32;
    assert!((3.0..4.0).contains(&mean_len), "{mean_len}");
    // Default: dropouts exist but are rare.
    let d = NoiseModel::default().apply(&c, FPS, 2);
    let frac =
        d.iter().flat_map(|f| f.valid).filter(|v| !v).count() as f32 / (6.0 * d.len() as f32);
    assert!(frac > 0.0 && frac < 0.01, "{frac}");
}

#[test]
fn default_is_finite_and_close_to_clean() {
    let c = clean(600);
    let n = NoiseModel::default().apply(&c, FPS, 4);
    let mut se = 0.0f32;
    for (a, b) in c.iter().zip(&n) {
        for i in 0..6 {
            assert!(b.raw_acc[i].is_finite() && b.gyro[i].is_finite() && b.ori[i].is_finite());
            se += (a.raw_acc[i] - b.raw_acc[i]).length_squared();
        }
    }
    // Dominated by the gap term (0.89 m/s² per axis) plus mounting error on 9.81 m/s².
    let rms = (se / (6.0 * 600.0)).sqrt();
    assert!(rms > 0.5 && rms < 3.0, "{rms}");
}

#[test]
fn gap_term_has_the_fitted_std_and_correlation_time() {
    // The gap is a Gauss–Markov process: stationary std σ, lag-1 autocorrelation exp(-dt/τ) at
    // any frame rate; the BROAD fit measured exactly these two statistics at 60 Hz.
    let d = NoiseModel::default();
    let m = NoiseModel {
        acc_gap_std: d.acc_gap_std,
        acc_gap_tau: d.acc_gap_tau,
        ..NoiseModel::none()
    };
    for fps in [60.0f32, 120.0] {
        let c = synthesize(&Body::default(), &vec![Pose::rest(Vec3::Y); 20_000], fps);
        let n = m.apply(&c, fps, 21);
        let e: Vec<f32> = c
            .iter()
            .zip(&n)
            .map(|(a, b)| (b.raw_acc[1] - a.raw_acc[1]).x)
            .collect();
        let sd = (e.iter().map(|x| x * x).sum::<f32>() / e.len() as f32).sqrt();
        let r1 =
            e.windows(2).map(|w| w[0] * w[1]).sum::<f32>() / e.iter().map(|x| x * x).sum::<f32>();
        let expect = (-1.0 / (fps * d.acc_gap_tau)).exp();
        // 20000 samples over ≥ 167 s with τ = 42 ms: thousands of independent stretches, so the
        // std is within ~2 % and r1 within ~0.02 (3 sigma); the bounds leave a margin.
        assert!(
            (sd / d.acc_gap_std - 1.0).abs() < 0.08,
            "fps {fps}: sd {sd}"
        );
        assert!((r1 - expect).abs() < 0.04, "fps {fps}: r1 {r1} vs {expect}");
    }
}
