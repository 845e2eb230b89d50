//! BROAD validation as a test: skips without the data; otherwise asserts the bounds that the
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
//! measurements in the README support (with margin), and that `NoiseModel::default()` holds the
//! fitted values.
use simucap_imusim::validate::{self, ValidateConfig};
use simucap_imusim::NoiseModel;

#[test]
fn broad_synthesis_matches_real_sensor() {
    let data = validate::default_broad_dir();
    if !data.is_dir() {
        eprintln!(
            "SKIP broad_synthesis_matches_real_sensor: BROAD not found at {} (set SIMUCAP_DATA)",
            data.display()
        );
        return;
    }
    let tmp = std::env::temp_dir().join(format!("simucap-broad-test-{}", std::process::id()));
    let res = validate::run_broad(&data, &tmp, &ValidateConfig::default());
    let _ = std::fs::remove_dir_all(&tmp);
    let r = res.unwrap_or_else(|e| panic!("BROAD validation failed to run: {e}"));
    assert_eq!(r.trials.len(), 8, "expected the 8 BROAD trials");
    for t in &r.trials {
        // The files are pre-synchronised: we measured -1.0..-1.2 samples and ≤ 1.5° everywhere.
        assert!(t.lag.abs() < 3.0, "{}: lag {}", t.name, t.lag);
        assert!(
            t.q_sensor_from_marker
                .angle_between(glam::Quat::IDENTITY)
                .to_degrees()
                < 3.0,
            "{}",
            t.name
        );
        // Gyro: measured corr ≥ 0.992 on every trial, native and 60 Hz.
        for (n, g, _, _) in t.native.iter().chain(&t.at60) {
            assert!(g.corr > 0.98, "{} n={n}: gyro corr {}", t.name, g.corr);
            assert!(g.samples > 1000);
        }
        // At 60 Hz with n = 4 on the undisturbed trials: free-acc corr measured ≥ 0.877 (slow
        // rotation, little translation) and ≥ 0.978 on the translation trials.
        if t.name.contains("undisturbed") {
            let (_, g, _, f) = t.at60.iter().find(|r| r.0 == 4).copied().unwrap();
            assert!(f.corr > 0.85, "{}: free acc corr {}", t.name, f.corr);
            if t.name.contains("translation") {
                assert!(f.corr > 0.96, "{}: free acc corr {}", t.name, f.corr);
            }
            // Gyro RMSE / RMS measured ≤ 0.108.
            assert!(
                g.rmse / g.rms_meas < 0.15,
                "{}: gyro rel rmse {}",
                t.name,
                g.rmse / g.rms_meas
            );
        }
    }
    // The noise fit is in NoiseModel::default() (within 2 %, for rounding in the source).
    let d = NoiseModel::default();
    let n = &r.noise;
    let close = |a: f32, b: f64, what: &str| {
        assert!(
            ((a as f64) / b - 1.0).abs() < 0.02,
            "{what}: default {a} vs fitted {b}"
        )
    };
    close(d.gyro_white, n.gyro_density, "gyro_white");
    close(d.acc_white, n.acc_density, "acc_white");
    close(d.gyro_bias_init, n.gyro_bias_rms, "gyro_bias_init");
    close(d.acc_bias_init, n.acc_bias_rms, "acc_bias_init");
    close(d.gyro_bias_walk, n.gyro_bias_walk, "gyro_bias_walk");
    close(d.acc_bias_walk, n.acc_bias_walk, "acc_bias_walk");
    close(d.acc_gap_std, n.acc_gap60, "acc_gap_std");
    close(d.gyro_gap_std, n.gyro_gap60, "gyro_gap_std");
    close(
        d.acc_gap_tau,
        -1.0 / (60.0 * n.acc_gap_lag1.ln()),
        "acc_gap_tau",
    );
    close(
        d.gyro_gap_tau,
        -1.0 / (60.0 * n.gyro_gap_lag1.ln()),
        "gyro_gap_tau",
    );
    close(d.heading_walk, n.heading_walk, "heading_walk");
    println!("{}", validate::markdown(&r));
}
