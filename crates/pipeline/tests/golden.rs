#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
//! Golden-vector parity with the training code (models/training/simucap_train/golden.py): the
//! golden raw sensor frames through the Rust normalisation and the pipeline's nets give the same
//! features and every network output as torch, within 1e-4; the TSN, fed the golden features,
//! gives the golden root velocities. Fixtures: tests/fixtures/make_fixtures.sh (tiny models trained
//! on the built-in performer's dataset).
mod common;

use common::{max_abs_diff, Golden};
use simucap_body::{Body, Pose};
use simucap_nets::{Manifest, SessionOptions, TsnRunner};
use simucap_pipeline::{Config, TSN_FEATURES};

const TOL: f32 = 1e-4;
/// Tensors of a golden file that are not network outputs.
const NOT_OUTPUTS: [&str; 9] = [
    "imu_ori",
    "imu_acc",
    "init_local_rot",
    "init_pose",
    "init_vel",
    "x",
    "tsn_v_old",
    "tsn_feats",
    "root_vel",
];

fn manifest_outputs(config: Config) -> Vec<String> {
    let path = common::models_dir()
        .join(config.name())
        .join("manifest.json");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut names: Vec<String> = m["nets"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|n| n["outputs"].as_array().unwrap().iter())
        .map(|o| o["name"].as_str().unwrap().to_string())
        .collect();
    names.sort();
    names
}

fn parity(config: Config) {
    if !common::runtime_or_skip(&format!("golden parity {config}")) {
        return;
    }
    let golden = Golden::load(config.name());
    let body = Body::default();
    let mut p = common::pipeline(config, &body);
    let ilr = golden.get("init_local_rot");
    let mut initial = Pose::rest(body.offsets[0]);
    for (j, q) in initial.local.iter_mut().enumerate() {
        *q = glam::Quat::from_xyzw(ilr[4 * j], ilr[4 * j + 1], ilr[4 * j + 2], ilr[4 * j + 3]);
    }
    let init_vel: [f32; 18] = golden.get("init_vel").try_into().unwrap();
    p.reset_with(&initial, &init_vel).unwrap();
    let d = max_abs_diff(p.tensor("init_pose").unwrap(), golden.get("init_pose"));
    assert!(d <= TOL, "{config}: init_pose differs by {d}");

    let outputs: Vec<&str> = golden
        .tensors
        .iter()
        .map(|t| t.0.as_str())
        .filter(|n| !NOT_OUTPUTS.contains(n))
        .collect();
    assert_eq!(
        outputs,
        manifest_outputs(config),
        "{config}: the golden file must hold every net output of the manifest"
    );
    let mut worst_x = 0.0f32;
    let mut worst: Vec<f32> = vec![0.0; outputs.len()];
    for t in 0..golden.frames() {
        p.step(&golden.input(t)).unwrap();
        let dx = max_abs_diff(p.features(), golden.row("x", t));
        worst_x = worst_x.max(dx);
        assert!(dx <= TOL, "{config} frame {t}: x differs by {dx}");
        for (k, name) in outputs.iter().enumerate() {
            let d = max_abs_diff(p.tensor(name).unwrap(), golden.row(name, t));
            worst[k] = worst[k].max(d);
            assert!(d <= TOL, "{config} frame {t}: {name} differs by {d}");
        }
        if config.has_tsn() {
            // The accelerations part of the TSN features is the pipeline's own (the root velocity
            // part comes from physics in the pipeline, from a kinematic proxy in the golden file).
            let f = p.tsn_features();
            let d = max_abs_diff(&f[3..], &golden.row("tsn_feats", t)[3..]);
            assert!(
                d <= 1e-6,
                "{config} frame {t}: TSN acceleration features differ by {d}"
            );
        }
        let h = p.health();
        assert_eq!(h.non_finite_guards + h.held_sensor_samples + h.time_gaps, 0);
    }
    println!(
        "{config}: {} frames; max |x - golden| {worst_x:.2e}; {}",
        golden.frames(),
        outputs
            .iter()
            .zip(&worst)
            .map(|(n, d)| format!("{n} {d:.2e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

#[test]
fn golden_parity_full() {
    parity(Config::Full);
}

#[test]
fn golden_parity_kinematic() {
    parity(Config::Kinematic);
}

#[test]
fn golden_parity_old() {
    parity(Config::Old);
}

#[test]
fn golden_parity_old_tsn() {
    parity(Config::OldTsn);
}

fn tsn_parity(config: Config) {
    if !common::runtime_or_skip(&format!("TSN parity {config}")) {
        return;
    }
    let rt = simucap_nets::runtime(None).unwrap();
    let golden = Golden::load(config.name());
    let m = Manifest::load(
        &common::models_dir()
            .join(config.name())
            .join("manifest.json"),
    )
    .unwrap();
    let mut tsn = TsnRunner::from_manifest(rt, &m, SessionOptions::default()).unwrap();
    assert_eq!(tsn.features(), TSN_FEATURES);
    let mut worst = 0.0f32;
    for t in 0..golden.frames() {
        let out = tsn.push(golden.row("tsn_feats", t)).unwrap();
        let d = max_abs_diff(out, golden.row("root_vel", t));
        worst = worst.max(d);
        assert!(d <= TOL, "{config} frame {t}: TSN root_vel differs by {d}");
    }
    println!(
        "{config}: TSN over {} frames (window {}): max |root_vel - golden| {worst:.2e}",
        golden.frames(),
        tsn.window_len()
    );
}

#[test]
fn tsn_parity_full() {
    tsn_parity(Config::Full);
}

#[test]
fn tsn_parity_old_tsn() {
    tsn_parity(Config::OldTsn);
}
