//! `simucap eval --motion` end to end: a take of the built-in performer written as BVH by the
//! export crate, evaluated by the binary with the pipeline's tiny fixture models
//! (crates/pipeline/tests/fixtures/models). Skips when ONNX Runtime is missing (fails with CI set).
#![allow(clippy::unwrap_used)] // tests may unwrap

use simucap_body::Body;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/pipeline/tests/fixtures/models")
}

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

fn simucap(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_simucap"))
        .args(args)
        .output()
        .expect("run simucap");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn performer_bvh(dir: &Path, seconds: f32) -> PathBuf {
    let body = Body::new(1.72, 68.0);
    let poses = simucap_performer::generate(&body, 5, seconds, 60.0);
    let take = simucap_export::Take::new(body, 60.0, poses);
    let path = dir.join("performer.bvh");
    simucap_export::write_bvh(&take, std::fs::File::create(&path).unwrap()).unwrap();
    path
}

#[test]
fn eval_motion_file_prints_table_json_and_writes_report() {
    if !runtime_or_skip("eval_motion_file_prints_table_json_and_writes_report") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("simucap-eval-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bvh = performer_bvh(&dir, 6.0);
    let models = fixtures();
    let report = dir.join("report");
    let (models_s, bvh_s, report_s) = (
        models.display().to_string(),
        bvh.display().to_string(),
        report.display().to_string(),
    );

    // Table mode, two configurations, a report folder.
    let (code, out, err) = simucap(&[
        "eval",
        "--motion",
        &bvh_s,
        "--models",
        &models_s,
        "--config",
        "kinematic,full",
        "--noise",
        "3",
        "--report",
        &report_s,
    ]);
    assert_eq!(code, 0, "stdout: {out}\nstderr: {err}");
    let lines: Vec<&str> = out.lines().collect();
    assert!(
        lines[0].starts_with("config") && lines[0].contains("MPJPE mm"),
        "{out}"
    );
    assert!(lines.iter().any(|l| l.starts_with("kinematic")), "{out}");
    assert!(lines.iter().any(|l| l.starts_with("full")), "{out}");
    assert!(err.contains("frames/s"), "{err}");
    for f in [
        "report.md",
        "report.json",
        "per_joint_root_aligned.png",
        "per_joint_angular.png",
        "per_joint_global.png",
        "error_over_time.png",
    ] {
        let p = report.join(f);
        assert!(
            p.is_file() && std::fs::metadata(&p).unwrap().len() > 100,
            "{f}"
        );
    }

    // JSON mode: one sequence of about 6 s, both configurations, finite metrics.
    let (code, out, err) = simucap(&[
        "eval",
        "--motion",
        &bvh_s,
        "--models",
        &models_s,
        "--config",
        "kinematic,full",
        "--noise",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let js: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(js["data"]["kind"], "motion-files");
    assert_eq!(js["data"]["sequences"], 1);
    let frames = js["data"]["frames"].as_u64().unwrap();
    assert!((350..=370).contains(&frames), "{frames}");
    let configs = js["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 2);
    for c in configs {
        assert_eq!(c["frames"].as_u64(), Some(frames));
        for key in [
            "mpjpe_mm",
            "pa_mpjpe_mm",
            "jitter",
            "sip_deg",
            "angular_deg",
            "root_aligned_cm",
        ] {
            let v = c["overall"][key].as_f64().unwrap_or(f64::NAN);
            assert!(v.is_finite() && v > 0.0, "{} {key} = {v}", c["config"]);
        }
        assert!(c["frames_per_s"].as_f64().unwrap() > 0.0);
    }
    // The same seed gives the same numbers (the table run above and this one).
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    let mpjpe = configs[0]["overall"]["mpjpe_mm"].as_f64().unwrap();
    let shown = if mpjpe >= 100.0 {
        format!("{mpjpe:.1}")
    } else {
        format!("{mpjpe:.2}")
    };
    assert!(md.contains(&shown), "{shown} not in report.md");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn eval_errors_are_one_line() {
    let dir = std::env::temp_dir().join(format!("simucap-eval-cli-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("missing.bvh").display().to_string();
    let (code, _, err) = simucap(&["eval", "--motion", &missing]);
    assert_ne!(code, 0);
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert!(err.contains("missing.bvh"), "{err}");
    let (code, _, err) = simucap(&["eval", "--motion", &missing, "--config", "bogus"]);
    assert_ne!(code, 0);
    assert!(err.contains("bogus"), "{err}");
    let empty = dir.join("empty-models").display().to_string();
    std::fs::create_dir_all(&empty).unwrap();
    let bvh = performer_bvh(&dir, 1.0).display().to_string();
    let (code, _, err) = simucap(&[
        "eval", "--motion", &bvh, "--models", &empty, "--config", "full",
    ]);
    assert_ne!(code, 0);
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert!(
        errors.len() == 1 && errors[0].contains("manifest.json"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
