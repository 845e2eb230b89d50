//! Shared test helpers: a procedural take and the external-tool runners.
#![allow(dead_code, clippy::unwrap_used)]

use simucap_body::{Body, Pose, Quat, Vec3, NUM_JOINTS};
use simucap_export::Take;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A procedural take: every joint swings sinusoidally about its own axis (different frequency and
/// phase per joint, amplitudes up to 70°), the root walks forward along +z while turning a full
/// circle and bobbing. Deterministic; no dependence on the performer crate.
pub fn sine_take(seconds: f32, fps: f32) -> Take {
    let body = Body::new(1.75, 70.0);
    let n = (seconds * fps).round() as usize;
    let rest_root = body.offsets[0];
    let poses = (0..n)
        .map(|f| {
            let t = f as f32 / fps;
            let mut local = [Quat::IDENTITY; NUM_JOINTS];
            for (j, q) in local.iter_mut().enumerate() {
                let jf = j as f32;
                let axis = Vec3::new(
                    (jf * 1.3).sin(),
                    (jf * 0.7).cos(),
                    0.5 + 0.3 * (jf * 2.1).sin(),
                )
                .normalize();
                let amp = 70f32.to_radians() * (0.3 + 0.7 * ((jf * 0.37).sin() * 0.5 + 0.5));
                let angle = amp * (std::f32::consts::TAU * (0.3 + 0.07 * jf) * t + jf).sin();
                *q = Quat::from_axis_angle(axis, angle);
            }
            // The root turns about y (heading) through a full circle over the take.
            local[0] =
                Quat::from_rotation_y(std::f32::consts::TAU * t / seconds.max(1e-3)) * local[0];
            let root = rest_root + Vec3::new(0.0, 0.03 * (6.0 * t).sin(), 1.2 * t);
            Pose { local, root }
        })
        .collect();
    Take::new(body, fps, poses)
}

/// A small fixed take for the JSON snapshot (exact, platform-independent inputs).
pub fn fixed_take() -> Take {
    let body = Body::new(1.80, 75.0);
    let mut poses = Vec::new();
    for f in 0..3 {
        let mut p = Pose::rest(body.offsets[0] + Vec3::new(0.0, 0.0, 0.1 * f as f32));
        p.local[simucap_body::Joint::LKnee.index()] = Quat::from_rotation_x(0.25 * f as f32);
        poses.push(p);
    }
    Take::new(body, 30.0, poses)
}

/// Directory for files the tests write.
pub fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("simucap-export");
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty())
}

/// The validator script and its package folder.
fn validator_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests")
}

/// Why the validator cannot run here, if it cannot.
pub fn validator_missing() -> Option<String> {
    let node = Command::new("node").arg("--version").output();
    if !node.is_ok_and(|o| o.status.success()) {
        return Some("`node` is not on PATH".into());
    }
    let pkg = validator_dir().join("node_modules/gltf-validator/package.json");
    if !pkg.is_file() {
        return Some(format!(
            "{} is missing (run `npm ci --no-audit --no-fund` in crates/export/tests)",
            pkg.display()
        ));
    }
    None
}

/// Skip (return true) when the tool is missing, or fail when running in CI.
pub fn skip_unless_available(what: &str, missing: Option<String>) -> bool {
    match missing {
        None => false,
        Some(why) if in_ci() => panic!("{what} is required in CI (CI is set) but {why}"),
        Some(why) => {
            eprintln!("SKIPPED: {what} is not available: {why}");
            true
        }
    }
}

/// The validator's report summary.
#[derive(Debug)]
pub struct Report {
    pub errors: u64,
    pub warnings: u64,
    pub infos: u64,
    pub hints: u64,
    pub json: serde_json::Value,
}

/// Run the Khronos glTF-Validator on a file.
pub fn validate(file: &Path) -> Report {
    let out = Command::new("node")
        .arg(validator_dir().join("validate.mjs"))
        .arg(file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "validate.mjs failed ({}): {}{}",
        out.status,
        stdout,
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let n = |k: &str| json[k].as_u64().unwrap();
    Report {
        errors: n("errors"),
        warnings: n("warnings"),
        infos: n("infos"),
        hints: n("hints"),
        json,
    }
}
