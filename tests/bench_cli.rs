//! `simucap bench`: every stage runs on the tiny test models (crates/pipeline/tests/fixtures) and
//! reports sane numbers; a missing models folder is one clear error; and a short memory soak
//! (the short version of `scripts/soak.sh`) keeps the resident set flat.
#![allow(clippy::unwrap_used)] // tests may unwrap

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/pipeline/tests/fixtures/models")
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

fn bench(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_simucap"))
        .arg("bench")
        .args(args)
        .output()
        .expect("run simucap");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn bench_json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let (ok, stdout, stderr) = bench(&a);
    assert!(ok, "simucap bench {args:?} failed: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

fn rows(v: &Value) -> Vec<(String, Value)> {
    v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["name"].as_str().unwrap().to_string(), r.clone()))
        .collect()
}

/// Percentiles ordered, positive, finite; frames counted.
fn check_row(name: &str, r: &Value, frames: u64) {
    let f = |k: &str| {
        r[k].as_f64()
            .unwrap_or_else(|| panic!("{name}: no {k} in {r}"))
    };
    let (p50, p90, p99, max) = (f("p50_us"), f("p90_us"), f("p99_us"), f("max_us"));
    assert!(
        p50 > 0.0 && p50 <= p90 && p90 <= p99 && p99 <= max,
        "{name}: {r}"
    );
    assert!(f("fps").is_finite() && f("fps") > 0.0, "{name}: {r}");
    assert_eq!(r["n"].as_u64(), Some(frames), "{name}: {r}");
}

#[test]
fn stage_all_on_tiny_models_reports_every_stage() {
    if !runtime_or_skip("bench --stage all") {
        return;
    }
    let dir = fixtures();
    let v = bench_json(&[
        "--stage",
        "all",
        "--frames",
        "120",
        "--warmup",
        "5",
        "--config",
        "full",
        "--models",
        dir.to_str().unwrap(),
    ]);
    let names: Vec<String> = rows(&v).into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        names,
        [
            "decode",
            "calibrate_apply",
            "normalise",
            "nets",
            "physics",
            "tsn",
            "pipeline_step",
            "end_to_end"
        ]
    );
    for (name, r) in rows(&v) {
        check_row(&name, &r, 120);
    }
    let mean = |n: &str| {
        rows(&v)
            .into_iter()
            .find(|(k, _)| k == n)
            .map(|(_, r)| r["mean_us"].as_f64().unwrap())
            .unwrap()
    };
    // The pipeline's stages are disjoint parts of its step, and the step is part of the end-to-end
    // time, frame by frame; so are their means.
    let parts = mean("normalise") + mean("nets") + mean("physics") + mean("tsn");
    assert!(parts <= mean("pipeline_step") * (1.0 + 1e-9), "{v}");
    assert!(mean("pipeline_step") <= mean("end_to_end"), "{v}");
    assert!(
        v["cpu_us_per_frame"].as_f64().is_some() || !cfg!(target_os = "linux"),
        "{v}"
    );
    assert_eq!(v["health"]["frames"].as_u64(), Some(125), "{v}");
    assert_eq!(v["config"], "full");
    assert!(
        v["manifest_version"].as_str().unwrap().contains("full"),
        "{v}"
    );
    if cfg!(target_os = "linux") {
        let peak = v["peak_rss_mb"].as_f64().unwrap();
        assert!(peak > 1.0 && peak < 2000.0, "peak RSS {peak} MB");
    }
}

#[test]
fn single_stages_print_their_rows() {
    if !runtime_or_skip("bench single stages") {
        return;
    }
    let dir = fixtures();
    let d = dir.to_str().unwrap();
    for (stage, config, want) in [
        ("nets", "kinematic", "nets"),
        ("physics", "old", "physics"),
        ("tsn", "old_tsn", "tsn"),
    ] {
        let v = bench_json(&[
            "--stage", stage, "--frames", "40", "--warmup", "2", "--config", config, "--models", d,
        ]);
        let r = rows(&v);
        assert_eq!(r[0].0, want, "{stage}: {v}");
        assert_eq!(r.last().unwrap().0, "end_to_end");
        for (name, row) in &r {
            check_row(name, row, 40);
        }
    }
    // A stage the configuration does not have is a clear error.
    let (ok, _, err) = bench(&["--stage", "tsn", "--config", "kinematic", "--models", d]);
    assert!(
        !ok && err.contains("needs a configuration with a TSN"),
        "{err}"
    );
}

#[test]
fn decode_and_dynamics_need_no_models() {
    let v = bench_json(&["--stage", "decode", "--frames", "500", "--warmup", "10"]);
    let r = rows(&v);
    assert_eq!(r[0].0, "decode");
    check_row("decode", &r[0].1, 500);
    let bpf = v["bytes_per_frame"].as_f64().unwrap();
    // 6 sensors x (orientation 8 + free acc 6) + header, CRC, COBS: a bit over 90 bytes.
    assert!((90.0..130.0).contains(&bpf), "bytes per frame {bpf}");
    // The existing dynamics stage still works (table form).
    let (ok, out, err) = bench(&["--stage", "dynamics", "--frames", "20", "--passes", "1"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("rnea") && out.contains("physics_step"),
        "{out}"
    );
}

#[test]
fn missing_models_is_one_clear_error() {
    let missing = std::env::temp_dir().join(format!("simucap-no-models-{}", std::process::id()));
    let (ok, _, err) = bench(&["--stage", "all", "--models", missing.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.starts_with("error: ")
            && err.contains(missing.to_str().unwrap())
            && err.lines().count() == 1,
        "{err}"
    );
}

/// The short memory soak: RSS after the warm-up vs after 20,000 frames (full configuration, tiny
/// models: the nets' and the physics' memory behaviour does not depend on the widths).
#[test]
fn rss_stays_flat_over_20k_frames() {
    if !runtime_or_skip("bench rss soak") {
        return;
    }
    if !cfg!(target_os = "linux") {
        eprintln!("SKIPPED rss soak: needs /proc/self/status");
        return;
    }
    let dir = fixtures();
    let v = bench_json(&[
        "--stage",
        "all",
        "--frames",
        "20000",
        "--warmup",
        "500",
        "--rss-every",
        "2000",
        "--models",
        dir.to_str().unwrap(),
    ]);
    let samples: Vec<(u64, f64)> = v["rss_samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s[0].as_u64().unwrap(), s[1].as_f64().unwrap()))
        .collect();
    assert_eq!(samples.len(), 10, "{v}");
    let first = v["rss_after_warmup_mb"].as_f64().unwrap();
    let last = samples.last().unwrap().1;
    eprintln!("rss after warm-up {first:.1} MB, samples {samples:?}");
    assert!(
        last - first < 4.0,
        "RSS grew {:.1} MB over 20,000 frames: {samples:?}",
        last - first
    );
}
