//! Blender (PyPI `bpy`) imports the .glb: one armature with our 24 bones, one action spanning the
//! take. Skips when no Python with `bpy` is found (`$SIMUCAP_BPY_PYTHON`, else `python3`).
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use common::*;
use simucap_body::{forward_kinematics, Joint, Vec3, NUM_JOINTS};
use simucap_export::Format;
use std::path::Path;
use std::process::Command;

/// Frames at which Blender's evaluated joint positions are compared with our forward kinematics.
const FRAMES: [usize; 3] = [0, 37, 119];

fn python() -> String {
    std::env::var("SIMUCAP_BPY_PYTHON").unwrap_or_else(|_| "python3".into())
}

fn check_blender_import(ext: &str) {
    let py = python();
    let has_bpy = Command::new(&py)
        .args(["-c", "import bpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_bpy {
        eprintln!("SKIPPED: `{py}` cannot import bpy (pip install bpy into a venv, set SIMUCAP_BPY_PYTHON)");
        return;
    }
    let fps = 60.0;
    let take = sine_take(2.0, fps);
    let path = out_dir().join(format!("blender.{ext}"));
    let format = Format::from_path(&path).unwrap();
    format
        .write(&take, std::fs::File::create(&path).unwrap())
        .unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/blender_import.py");
    let out = Command::new(&py)
        .arg(script)
        .arg(&path)
        .arg(fps.to_string())
        .args(FRAMES.map(|f| f.to_string()))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap();
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    eprintln!(
        "Blender: {} armature, {} bones, {} action, frame range {}, meshes {}",
        v["armatures"], v["bones"], v["actions"], v["frame_range"], v["meshes"]
    );
    assert_eq!(v["armatures"], 1);
    assert_eq!(v["bones"].as_u64().unwrap() as usize, NUM_JOINTS);
    let names: Vec<&str> = v["bone_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    for j in Joint::ALL {
        assert!(names.contains(&j.name()), "{} missing: {names:?}", j.name());
    }
    assert!(v["actions"].as_u64().unwrap() >= 1, "{v}");
    if format == Format::Glb {
        let meshes = v["meshes"].as_array().unwrap();
        assert!(meshes.iter().any(|m| m == "body"), "{v}");
    }
    // Blender plays the animation as we mean it: its bone heads are our joint positions.
    let mut worst = 0f32;
    for f in FRAMES {
        let fk = forward_kinematics(&take.body, &take.poses[f]);
        for j in Joint::ALL {
            let h = &v["heads"][f.to_string()][j.name()];
            let c = |k: usize| {
                h[k].as_f64()
                    .unwrap_or_else(|| panic!("frame {f} {}: {h}", j.name())) as f32
            };
            let h = Vec3::new(c(0), c(1), c(2));
            worst = worst.max((h - fk.positions[j.index()]).length());
        }
    }
    eprintln!("Blender ({ext}) joint positions vs our FK: max {worst:.2e} m");
    assert!(worst < 1e-3, "{worst}");
    // With the scene at the take's rate, the action spans frames 0 ..= n - 1.
    let r = v["frame_range"].as_array().unwrap();
    let (first, last) = (r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
    let n = take.poses.len() as f64;
    assert!(
        first.abs() < 1e-3 && (last - (n - 1.0)).abs() < 1e-3,
        "frame range {r:?} vs {n} frames"
    );
}

#[test]
fn blender_imports_the_glb() {
    check_blender_import("glb");
}

#[test]
fn blender_imports_the_bvh() {
    check_blender_import("bvh");
}
