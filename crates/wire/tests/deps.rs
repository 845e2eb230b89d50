//! Build boundaries (STYLE.md practice 11): the wire crate depends on nothing beyond `core`
//! (optional `defmt` / `serde` derives only), is `#![no_std]` without `alloc`, and forbids unsafe.
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

use std::path::Path;
use std::process::Command;

#[test]
fn no_normal_dependencies_except_optional_defmt_and_serde() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pkg = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "simucap-wire")
        .expect("simucap-wire in metadata");
    let mut normal = Vec::new();
    for d in pkg["dependencies"].as_array().unwrap() {
        // kind: null = normal, "dev", "build".
        if d["kind"].is_null() || d["kind"] == "build" {
            normal.push((
                d["name"].as_str().unwrap().to_string(),
                d["optional"].as_bool().unwrap_or(false),
            ));
        }
    }
    for (name, optional) in &normal {
        assert!(
            (name == "defmt" || name == "serde") && *optional,
            "simucap-wire must depend only on core (optional defmt/serde allowed), found {name} (optional: {optional})"
        );
    }
}

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push((
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            ));
        }
    }
}

#[test]
fn library_is_no_std_without_alloc_and_forbids_unsafe() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let attrs: Vec<&str> = lib
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("#!["))
        .collect();
    assert!(
        attrs.contains(&"#![no_std]"),
        "lib.rs must be unconditionally #![no_std]: {attrs:?}"
    );
    assert!(
        attrs.contains(&"#![forbid(unsafe_code)]"),
        "lib.rs must forbid unsafe: {attrs:?}"
    );
    let mut files = Vec::new();
    sources(&src, &mut files);
    for (path, text) in files {
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for bad in [
                "extern crate std",
                "extern crate alloc",
                "std::",
                "alloc::",
                "cfg_attr(not(test), no_std",
            ] {
                assert!(
                    !code.contains(bad),
                    "{path}:{}: `{bad}` in the no_std library: {line}",
                    i + 1
                );
            }
        }
    }
}

/// `cargo check --no-default-features` in a separate target dir (so as not to wait on the lock of
/// the running `cargo test`); with no dependencies this compiles one crate, a few seconds.
/// (The `serde` feature is checked by CI's clippy step, `defmt` needs its linker only in firmware.)
#[test]
fn builds_without_default_features() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("nostd-check");
    let out = Command::new(&cargo)
        .args([
            "check",
            "-p",
            "simucap-wire",
            "--lib",
            "--offline",
            "--quiet",
            "--no-default-features",
        ])
        .env("CARGO_TARGET_DIR", &target)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cargo check");
    assert!(
        out.status.success(),
        "cargo check --no-default-features failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
