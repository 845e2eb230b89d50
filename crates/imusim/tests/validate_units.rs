//! The validation's estimators on synthetic signals with known answers.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
use glam::{Quat, Vec3};
use simucap_imusim::validate::{
    allan_deviation, best_lag, boxcar, compare, heading_drift, pearson, resample, rest_mask, wahba,
};

#[test]
fn wahba_recovers_a_known_rotation() {
    let q = Quat::from_euler(glam::EulerRot::ZYX, 0.4, -0.2, 1.3);
    let a: Vec<Vec3> = (0..50)
        .map(|k| {
            let t = k as f32 * 0.37;
            Vec3::new(t.sin(), (1.3 * t).cos(), (0.7 * t).sin() * 2.0)
        })
        .collect();
    let est = wahba(a.iter().map(|v| (*v, q * *v)));
    assert!(est.angle_between(q) < 1e-4, "{est:?} vs {q:?}");
    // Non-finite pairs are skipped; a pure-noise-free fit survives small noise.
    let est = wahba(a.iter().enumerate().map(|(k, v)| {
        let b = q * *v + Vec3::splat(0.001 * ((k % 3) as f32 - 1.0));
        if k == 7 {
            (Vec3::NAN, b)
        } else {
            (*v, b)
        }
    }));
    assert!(est.angle_between(q) < 2e-3);
    // Degenerate input: identity.
    assert_eq!(wahba(std::iter::empty()), Quat::IDENTITY);
}

#[test]
fn lag_is_found() {
    let x: Vec<f32> = (0..2000)
        .map(|k| ((k as f32 * 0.05).sin() + (k as f32 * 0.013).cos()).abs())
        .collect();
    // y[k] = x[k + 7]
    let y: Vec<f32> = (0..1900).map(|k| x[k + 7]).collect();
    let (lag, r) = best_lag(&x, &y, 20);
    assert_eq!(lag, 7);
    assert!(r > 0.999);
}

#[test]
fn pearson_and_compare() {
    assert!((pearson([(1.0, 2.0), (2.0, 4.0), (3.0, 6.5)].into_iter()) - 0.9986).abs() < 1e-3);
    assert!(pearson([(1.0, 1.0)].into_iter()).is_nan());
    let s = vec![
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(0.5, -2.0, 0.0),
        Vec3::NAN,
    ];
    let m: Vec<Vec3> = s.iter().map(|v| *v + Vec3::new(0.1, 0.0, 0.0)).collect();
    let c = compare(&s, &m, &[true, true, true, true]);
    assert_eq!(c.samples, 3);
    assert!((c.rmse - 0.1).abs() < 1e-6);
    assert!((c.corr - 1.0).abs() < 1e-6);
}

#[test]
fn allan_deviation_of_white_noise() {
    // White noise of std σ at rate fs: σ_A(τ = m/fs) = σ / √m.
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let x: Vec<f32> = (0..100_000)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    for m in [1usize, 10, 100] {
        let a = allan_deviation(&x, m);
        let expect = 1.0 / (m as f64).sqrt();
        assert!((a / expect - 1.0).abs() < 0.1, "m={m}: {a} vs {expect}");
    }
    assert!(allan_deviation(&x[..5], 3).is_nan());
}

#[test]
fn boxcar_resample_and_masks() {
    let v: Vec<Vec3> = (0..100).map(|k| Vec3::splat(k as f32)).collect();
    // fs = 10 Hz, window 0.4 s centred on t = 5 s: samples 48..52 → mean 49.5.
    let b = boxcar(&v, 10.0, &[5.0, 100.0], 0.4);
    assert!((b[0].x - 49.5).abs() < 1e-4, "{:?}", b[0]);
    assert!(b[1].is_nan());
    let q: Vec<Quat> = (0..100)
        .map(|k| Quat::from_rotation_z(0.01 * k as f32))
        .collect();
    let (p, r) = resample(&v, &q, 10.0, &[2.55, 20.0]);
    assert!((p[0].x - 25.5).abs() < 1e-4);
    assert!(r[0].angle_between(Quat::from_rotation_z(0.255)) < 1e-5);
    assert!(p[1].is_nan() && !r[1].is_finite());
    let m = rest_mask(&[false, false, false, true, false, false, false, false], 1);
    assert_eq!(m, vec![true, true, false, false, false, true, true, true]);
}

#[test]
fn heading_drift_of_a_biased_gyro() {
    // Reference spins about up (z) at 1 rad/s; the gyro reads 0.01 rad/s too much about z after
    // the rest phase (its bias during rest was 0): heading error = 0.01 · T.
    let dt = 0.01f32;
    let n = 1000;
    let ori: Vec<Quat> = (0..n)
        .map(|k| {
            if k < 100 {
                Quat::IDENTITY
            } else {
                Quat::from_rotation_z((k - 100) as f32 * dt)
            }
        })
        .collect();
    let gyr: Vec<Vec3> = (0..n)
        .map(|k| {
            if k < 100 {
                Vec3::ZERO
            } else {
                Vec3::new(0.0, 0.0, 1.01)
            }
        })
        .collect();
    let mov: Vec<bool> = (0..n).map(|k| k >= 100).collect();
    let rest: Vec<bool> = (0..n).map(|k| k < 90).collect();
    let d = heading_drift(&ori, &gyr, &mov, &rest, dt);
    let expect = -0.01 * d.duration; // q_ref · q_int⁻¹ turns back by the excess
    assert!((d.heading_end - expect).abs() < 2e-3, "{d:?} vs {expect}");
}
