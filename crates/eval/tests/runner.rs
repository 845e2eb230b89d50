#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
//! The runner with the real pipeline and the tiny fixture models of crates/pipeline
//! (`crates/pipeline/tests/fixtures/models/<config>`, trained on the built-in performer only).
use simucap_body::Body;
use simucap_eval::source::synthesise;
use simucap_eval::{evaluate, EvalError, EvalSequence, Imu, RunOptions};
use simucap_pipeline::Config;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

fn models_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../pipeline/tests/fixtures/models");
    assert!(
        d.join("full/manifest.json").is_file(),
        "the pipeline's fixture models are missing: {} (crates/pipeline/tests/fixtures/make_fixtures.sh)",
        d.display()
    );
    d
}

/// Whether ONNX Runtime is available; with env `CI` set a missing library FAILS the test.
fn runtime_or_skip(test: &str) -> bool {
    match simucap_nets::runtime(None) {
        Ok(_) => true,
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("{test}: CI is set but ONNX Runtime is not available: {e}")
        }
        Err(e) => {
            eprintln!("SKIPPED {test}: ONNX Runtime not available: {e}");
            false
        }
    }
}

fn performer(seed: u64, seconds: f32, height: f32) -> EvalSequence {
    let body = Body::new(height, 23.0 * height * height);
    let poses = simucap_performer::generate(&body, seed, seconds, 60.0);
    synthesise(
        &format!("performer/seed{seed}"),
        "performer",
        "mixed",
        "permissive",
        &body,
        &poses,
        seed,
        Imu::Noisy,
    )
    .unwrap()
}

fn options(config: Config, workers: usize) -> RunOptions {
    RunOptions {
        models_dir: models_dir(),
        config,
        ort_library: None,
        workers,
    }
}

#[test]
fn every_config_runs_and_pools_consistently() {
    if !runtime_or_skip("every_config_runs_and_pools_consistently") {
        return;
    }
    // Two sequences on one body (the worker reuses its pipeline after a reset), one on another.
    let seqs = vec![
        performer(31, 4.0, 1.70),
        performer(32, 3.0, 1.70),
        performer(33, 2.5, 1.85),
    ];
    let total: usize = seqs.iter().map(EvalSequence::frames).sum();
    for config in Config::ALL {
        let seen = AtomicU64::new(0);
        let r = evaluate(&options(config, 2), &seqs, &|n| {
            seen.fetch_add(n, Ordering::Relaxed);
        })
        .unwrap();
        assert_eq!(r.config, config.name());
        assert_eq!(r.frames as usize, total);
        assert_eq!(seen.load(Ordering::Relaxed) as usize, total);
        assert_eq!(r.failed_sequences, 0);
        assert!(
            r.models_version.contains(config.name()),
            "{}",
            r.models_version
        );
        assert!(r.frames_per_s > 0.0 && r.mean_step_us > 0.0);
        // Results come back in input order, one per sequence, every frame scored.
        for (s, q) in r.sequences.iter().zip(&seqs) {
            assert_eq!(s.name, q.name);
            assert_eq!(s.frames, q.frames());
            assert_eq!(s.mpjpe_over_time_mm.len(), q.frames());
            assert!(s.error.is_none(), "{:?}", s.error);
        }
        let o = r.overall;
        for (name, v) in [
            ("mpjpe", o.mpjpe_mm),
            ("pa", o.pa_mpjpe_mm),
            ("jitter", o.jitter),
            ("sip", o.sip_deg),
            ("angular", o.angular_deg),
            ("root-aligned", o.root_aligned_cm),
            ("skating", o.skating_cm),
            ("penetration", o.penetration_fraction),
        ] {
            let v = v.unwrap_or_else(|| panic!("{config}: {name} missing"));
            assert!(v.is_finite() && v >= 0.0, "{config}: {name} = {v}");
        }
        // A real (tiny, untrained-on-this) model is not perfect.
        assert!(o.mpjpe_mm.unwrap() > 1.0 && o.angular_deg.unwrap() > 0.1);
        assert!(o.pa_mpjpe_mm.unwrap() <= o.mpjpe_mm.unwrap());
        // Pooled = frame-weighted mean of the sequences (every frame has 24 joints).
        let weighted: f64 = r
            .sequences
            .iter()
            .map(|s| s.metrics.mpjpe_mm.unwrap() * s.frames as f64)
            .sum::<f64>()
            / total as f64;
        assert!((weighted - o.mpjpe_mm.unwrap()).abs() < 1e-6 * weighted.max(1.0));
        // The pooled per-frame series average to the same number.
        let series: f64 = r
            .sequences
            .iter()
            .flat_map(|s| s.mpjpe_over_time_mm.iter().map(|v| f64::from(*v)))
            .sum::<f64>()
            / total as f64;
        assert!((series - o.mpjpe_mm.unwrap()).abs() < 1e-3 * weighted.max(1.0));
    }
}

#[test]
fn one_worker_and_two_workers_agree() {
    if !runtime_or_skip("one_worker_and_two_workers_agree") {
        return;
    }
    // With one worker the pipeline is reset between sequences (and rebuilt for the other body);
    // with two each worker starts fresh in another order. Every sequence must score the same.
    let seqs = vec![
        performer(41, 3.0, 1.75),
        performer(42, 2.0, 1.75),
        performer(43, 2.5, 1.60),
    ];
    for config in [Config::Kinematic, Config::Full] {
        let a = evaluate(&options(config, 1), &seqs, &|_| {}).unwrap();
        let b = evaluate(&options(config, 2), &seqs, &|_| {}).unwrap();
        assert_eq!(a.workers, 1);
        assert_eq!(b.workers, 2);
        for (x, y) in a.sequences.iter().zip(&b.sequences) {
            assert_eq!(x.name, y.name);
            let (mx, my) = (x.metrics.mpjpe_mm.unwrap(), y.metrics.mpjpe_mm.unwrap());
            assert!(
                (mx - my).abs() < 1e-6 * mx.max(1.0),
                "{config} {}: {mx} vs {my}",
                x.name
            );
            assert_eq!(x.metrics.sip_deg, y.metrics.sip_deg, "{config} {}", x.name);
        }
    }
}

#[test]
fn missing_models_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let seqs = vec![performer(51, 1.0, 1.70)];
    let opts = RunOptions {
        models_dir: dir.path().to_path_buf(),
        config: Config::Old,
        ort_library: None,
        workers: 2,
    };
    match evaluate(&opts, &seqs, &|_| {}) {
        Err(EvalError::Pipeline { config, message }) => {
            assert_eq!(config, "old");
            assert!(message.contains("manifest.json"), "{message}");
        }
        other => panic!(
            "expected a pipeline error, got {:?}",
            other.map(|r| r.frames)
        ),
    }
    // No sequences is an error too, not an empty result.
    assert!(evaluate(&options(Config::Kinematic, 1), &[], &|_| {}).is_err());
}
