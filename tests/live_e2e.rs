//! End-to-end tests of live capture, export and the demo through the `simucap` binary, with the
//! pipeline's tiny fixture models (crates/pipeline/tests/fixtures/models; no trained models
//! needed):
//!
//! - `live --sim` writes valid JSON lines (one pose per line);
//! - simulated device → pty → `live --serial --record` → `export` → glTF-Validator: 0 errors, 0
//!   warnings, and the export replays exactly the poses live produced;
//! - `demo --headless --seconds 3 --out x.glb` writes a valid .glb;
//! - Blender (`bpy`) imports the exported .glb with 24 joints over the take's frame range (skips
//!   when bpy is absent);
//! - `--view` without a display is one clear error.
//!
//! The validator is crates/export's (`node crates/export/tests/validate.mjs`, npm package in
//! crates/export/tests/node_modules): the tests skip with a message when node or the package is
//! missing, and fail when `CI` is set.
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_simucap");

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn models() -> PathBuf {
    root().join("crates/pipeline/tests/fixtures/models")
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("simucap-live-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The simucap command with the fixture models and no display.
fn simucap(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("SIMUCAP_MODELS");
    c
}

fn run_ok(mut c: Command, what: &str) -> Output {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Kills the child when dropped (a failing test leaves no process behind).
struct Guard(Child);
impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty())
}

fn validator_dir() -> PathBuf {
    root().join("crates/export/tests")
}

/// Why the glTF validator cannot run here, if it cannot (panics in CI).
fn validator_missing() -> Option<String> {
    let node = Command::new("node").arg("--version").output();
    let why = if !node.is_ok_and(|o| o.status.success()) {
        Some("`node` is not on PATH".to_string())
    } else if !validator_dir()
        .join("node_modules/gltf-validator/package.json")
        .is_file()
    {
        Some(
            "gltf-validator is not installed (npm ci --no-audit --no-fund in crates/export/tests)"
                .into(),
        )
    } else {
        None
    };
    if let Some(w) = &why {
        assert!(!in_ci(), "the glTF validator is required in CI: {w}");
        eprintln!("SKIPPED validation: {w}");
    }
    why
}

/// Runs the Khronos glTF-Validator; returns (errors, warnings, report).
fn validate(file: &Path) -> (u64, u64, Value) {
    let out = Command::new("node")
        .arg(validator_dir().join("validate.mjs"))
        .arg(file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "validate.mjs failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    (
        v["errors"].as_u64().unwrap(),
        v["warnings"].as_u64().unwrap(),
        v,
    )
}

fn assert_valid_glb(file: &Path) {
    let bytes = std::fs::read(file).unwrap();
    assert_eq!(&bytes[..4], b"glTF", "{} is not a .glb", file.display());
    if validator_missing().is_some() {
        return;
    }
    let (errors, warnings, report) = validate(file);
    assert_eq!((errors, warnings), (0, 0), "{}: {report}", file.display());
}

/// Parses and checks every JSON line of a pose stream; returns them.
fn check_pose_lines(text: &str) -> Vec<Value> {
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON line {l:?}: {e}")))
        .collect();
    let mut last_t = None;
    for (i, v) in lines.iter().enumerate() {
        assert_eq!(v["frame"].as_u64(), Some(i as u64), "{v}");
        let t = v["time_us"].as_u64().unwrap();
        if let Some(p) = last_t {
            assert!(t > p, "time_us not increasing at line {i}: {p} then {t}");
        }
        last_t = Some(t);
        let local = v["local"].as_array().unwrap();
        assert_eq!(local.len(), 24);
        for q in local {
            let q: Vec<f64> = q
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(q.len(), 4);
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((n - 1.0).abs() < 1e-3, "line {i}: quaternion norm {n}");
        }
        let joints = v["joints"].as_array().unwrap();
        assert_eq!(joints.len(), 24);
        for j in joints {
            assert!(j
                .as_array()
                .unwrap()
                .iter()
                .all(|x| x.as_f64().unwrap().is_finite()));
        }
        assert_eq!(v["root"].as_array().unwrap().len(), 3);
        let c = v["contact"].as_array().unwrap();
        assert!(c.iter().all(|x| (0.0..=1.0).contains(&x.as_f64().unwrap())));
        assert_eq!(v["present"].as_array().unwrap().len(), 6);
        assert!(v["latency_us"].as_u64().is_some());
        assert!(v["timings_ns"]["total"].as_u64().is_some());
    }
    // Consecutive frames are one 60 Hz period apart (the simulated device has no losses).
    for w in lines.windows(2) {
        let dt = w[1]["time_us"].as_u64().unwrap() - w[0]["time_us"].as_u64().unwrap();
        assert!((16_000..=17_400).contains(&dt), "frame period {dt} µs");
    }
    lines
}

#[test]
fn live_sim_writes_json_lines() {
    let dir = tmp_dir("sim");
    let out = dir.join("poses.jsonl");
    let o = run_ok(
        {
            let mut c = simucap(&["live", "--sim", "--seconds", "2", "--out"]);
            c.arg(&out).arg("--models").arg(models());
            c
        },
        "live --sim",
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    eprintln!("{stderr}");
    assert!(stderr.contains("calibrated at"), "{stderr}");
    let lines = check_pose_lines(&std::fs::read_to_string(&out).unwrap());
    // 2 s of streaming, the first second calibrates: about 60 poses at 60 Hz.
    assert!(
        (30..=75).contains(&lines.len()),
        "{} poses in 2 s: {stderr}",
        lines.len()
    );
    // The root joint's global position is the root translation (the tiny fixture models say
    // nothing about how plausible the pose is; only the format and its consistency are checked).
    for v in &lines {
        for k in 0..3 {
            let (a, b) = (
                v["joints"][0][k].as_f64().unwrap(),
                v["root"][k].as_f64().unwrap(),
            );
            assert!((a - b).abs() < 1e-4, "joint 0 {a} vs root {b}: {v}");
        }
    }

    // Stdout is the default output: the same format.
    let o = run_ok(
        {
            let mut c = simucap(&["live", "--sim", "--seconds", "1.5", "--config", "kinematic"]);
            c.arg("--models").arg(models());
            c
        },
        "live --sim to stdout",
    );
    let lines = check_pose_lines(&String::from_utf8_lossy(&o.stdout));
    assert!(!lines.is_empty());
}

#[test]
fn simulated_pty_live_record_export_validates() {
    let dir = tmp_dir("e2e");
    let rec = dir.join("session.simucap");
    let poses = dir.join("poses.jsonl");
    let glb = dir.join("take.glb");
    let bvh = dir.join("take.bvh");
    // The device streams at 100 Hz: live resamples to the models' 60 Hz.
    let mut sim = Guard(
        simucap(&["simulate", "--pty", "--rate", "100", "--seconds", "30"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut reader = BufReader::new(sim.0.stdout.take().unwrap());
    let mut pty = String::new();
    reader.read_line(&mut pty).unwrap();
    let pty = pty.trim().to_string();
    assert!(pty.starts_with("/dev/"), "simulate printed {pty:?}");

    let start = Instant::now();
    let o = run_ok(
        {
            let mut c = simucap(&["live", "--serial", &pty, "--seconds", "3.5", "--record"]);
            c.arg(&rec)
                .arg("--out")
                .arg(&poses)
                .arg("--models")
                .arg(models());
            c
        },
        "live --serial",
    );
    assert!(start.elapsed() < Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&o.stderr);
    eprintln!("{stderr}");
    drop(sim);
    let lines = check_pose_lines(&std::fs::read_to_string(&poses).unwrap());
    assert!(lines.len() >= 60, "{} poses: {stderr}", lines.len());

    let o = run_ok(
        {
            let mut c = simucap(&["export"]);
            c.arg(&rec)
                .arg("--out")
                .arg(&glb)
                .arg("--models")
                .arg(models());
            c
        },
        "export .glb",
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    eprintln!("{stderr}");
    // The recording holds every byte live decoded: the export runs the same frames through the
    // same pipeline, so it produces exactly as many poses.
    let frames: usize = stderr
        .split("export: ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no frame count in {stderr}"));
    assert_eq!(frames, lines.len(), "{stderr}");
    assert_valid_glb(&glb);
    blender_check(&glb, frames);

    run_ok(
        {
            let mut c = simucap(&["export"]);
            c.arg(&rec)
                .arg("--out")
                .arg(&bvh)
                .arg("--models")
                .arg(models());
            c
        },
        "export .bvh",
    );
    let text = std::fs::read_to_string(&bvh).unwrap();
    assert!(
        text.starts_with("HIERARCHY"),
        "{}",
        &text[..40.min(text.len())]
    );
    assert!(
        text.contains(&format!("Frames: {frames}")),
        "BVH frame count"
    );
}

#[test]
fn demo_headless_writes_a_valid_glb() {
    let dir = tmp_dir("demo");
    let glb = dir.join("x.glb");
    let o = run_ok(
        {
            let mut c = simucap(&["demo", "--headless", "--seconds", "3", "--out"]);
            c.arg(&glb).arg("--models").arg(models());
            c
        },
        "demo --headless",
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    eprintln!("{stderr}{stdout}");
    // Once a second: rate and latency.
    assert!(
        stderr.contains("poses/s") && stderr.contains("latency p50"),
        "{stderr}"
    );
    assert!(stdout.contains("demo: wrote"), "{stdout}");
    assert_valid_glb(&glb);
}

#[test]
fn view_without_a_display_is_a_clear_error() {
    let mut c = simucap(&["live", "--sim", "--view", "--seconds", "1"]);
    c.arg("--models").arg(models());
    let o = c.output().unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("no display"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

#[test]
fn export_of_garbage_is_a_clear_error() {
    let dir = tmp_dir("garbage");
    let f = dir.join("noise.simucap");
    std::fs::write(&f, b"SIMUCREC\x01\x00 this is not a recording").unwrap();
    let mut c = simucap(&["export"]);
    c.arg(&f)
        .arg("--out")
        .arg(dir.join("x.glb"))
        .arg("--models")
        .arg(models());
    let o = c.output().unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.starts_with("error: "), "{stderr}");
    let mut c = simucap(&["export"]);
    c.arg(&f).arg("--out").arg(dir.join("x.txt"));
    let o = c.output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && stderr.contains(".glb or .bvh"),
        "{stderr}"
    );
}

/// Blender (PyPI `bpy`) imports the take: one armature with 24 bones, an action over the take's
/// frames. Skips when no Python with bpy is found (`$SIMUCAP_BPY_PYTHON`, else `python3`).
fn blender_check(glb: &Path, frames: usize) {
    let py = std::env::var("SIMUCAP_BPY_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_bpy = Command::new(&py)
        .args(["-c", "import bpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_bpy {
        eprintln!(
            "SKIPPED Blender import: `{py}` cannot import bpy (pip install bpy into a venv, set SIMUCAP_BPY_PYTHON)"
        );
        return;
    }
    let mut child = Command::new(&py)
        .arg(validator_dir().join("blender_import.py"))
        .arg(glb)
        .arg("60")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "blender_import.py failed: {stdout}");
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap();
    let v: Value = serde_json::from_str(line).unwrap();
    eprintln!(
        "Blender: {} armature, {} bones, frame range {}",
        v["armatures"], v["bones"], v["frame_range"]
    );
    assert_eq!(v["armatures"], 1, "{v}");
    assert_eq!(v["bones"], 24, "{v}");
    let range: Vec<f64> = v["frame_range"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(range[0], 0.0, "{v}");
    assert!(
        (range[1] - (frames as f64 - 1.0)).abs() < 1.01,
        "frame range {range:?} for {frames} frames"
    );
}
