//! The layering of the workspace, enforced by the build (rerun-style): a crate may depend only on
//! crates of its own or a lower layer, core crates depend on nothing of ours and on no IO/UI/network
//! crates, only the viewer and the binary may pull in UI crates, and ARCHITECTURE.md lists exactly the
//! crates in `crates/`.
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// Layer of every workspace package. A new crate must be added here (and to ARCHITECTURE.md).
const LAYERS: &[(&str, u8)] = &[
    // 0: ground — depend on nothing of ours.
    ("simucap-wire", 0),
    ("simucap-body", 0),
    ("simucap-nets", 0),
    // 1: sources of bytes, motion, synthesis, dynamics.
    ("simucap-transport", 1),
    ("simucap-motion", 1),
    ("simucap-imusim", 1),
    ("simucap-performer", 1),
    ("simucap-dynamics", 1),
    ("simucap-calibration", 1),
    // 2: built on layer 1.
    ("simucap-physics", 2),
    ("simucap-dataset", 2),
    ("simucap-export", 2),
    // 3: the per-frame pipeline.
    ("simucap-pipeline", 3),
    // 4: the viewer and the evaluation.
    ("simucap-viewer", 4),
    ("simucap-eval", 4),
    // 5: the command line and the binary.
    ("simucap-cli", 5),
    ("simucap", 5),
];

/// Crates that must stay free of IO, UI and network dependencies.
const CORE: &[&str] = &[
    "simucap-wire",
    "simucap-body",
    "simucap-dynamics",
    "simucap-physics",
    "simucap-imusim",
    "simucap-calibration",
    "simucap-performer",
];
const IO_UI_NET: &[&str] = &[
    "ort",
    "egui",
    "eframe",
    "egui_kittest",
    "serialport",
    "hidapi",
    "tokio",
    "reqwest",
    "nix",
    "rustix",
    "indicatif",
];
const UI: &[&str] = &["egui", "eframe", "egui_kittest", "egui_glow", "winit"];
const UI_ALLOWED: &[&str] = &["simucap-viewer", "simucap-cli", "simucap"];

fn metadata() -> serde_json::Value {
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
    serde_json::from_slice(&out.stdout).expect("parse cargo metadata")
}

/// (package name → list of (dependency name, kind)) for workspace packages.
fn packages() -> BTreeMap<String, Vec<(String, String)>> {
    let meta = metadata();
    let mut map = BTreeMap::new();
    for p in meta["packages"].as_array().expect("packages") {
        let name = p["name"].as_str().expect("name").to_string();
        let deps = p["dependencies"]
            .as_array()
            .expect("deps")
            .iter()
            .map(|d| {
                (
                    d["name"].as_str().expect("dep name").to_string(),
                    d["kind"].as_str().unwrap_or("normal").to_string(),
                )
            })
            .collect();
        map.insert(name, deps);
    }
    map
}

fn layer(name: &str) -> Option<u8> {
    LAYERS.iter().find(|(n, _)| *n == name).map(|(_, l)| *l)
}

#[test]
fn every_crate_has_a_layer_and_no_crate_depends_upwards() {
    let pkgs = packages();
    for (name, deps) in &pkgs {
        let l =
            layer(name).unwrap_or_else(|| panic!("{name} has no layer in tests/architecture.rs"));
        for (dep, kind) in deps {
            if kind == "dev" {
                continue; // tests may use anything below the binary
            }
            if let Some(dl) = layer(dep) {
                if pkgs.contains_key(dep) {
                    assert!(
                        dl <= l,
                        "{name} (layer {l}) depends on {dep} (layer {dl}): upwards"
                    );
                    assert!(l > 0, "{name} is a ground crate but depends on {dep}");
                }
            }
        }
    }
}

#[test]
fn core_crates_have_no_io_ui_or_network_dependencies() {
    let pkgs = packages();
    for core in CORE {
        let Some(deps) = pkgs.get(*core) else {
            continue;
        };
        for (dep, kind) in deps {
            if kind == "dev" {
                continue;
            }
            assert!(
                !IO_UI_NET.contains(&dep.as_str()),
                "core crate {core} depends on {dep}"
            );
        }
    }
}

#[test]
fn only_the_viewer_and_binary_use_ui_crates() {
    for (name, deps) in packages() {
        if UI_ALLOWED.contains(&name.as_str()) {
            continue;
        }
        for (dep, kind) in deps {
            if kind != "dev" {
                assert!(
                    !UI.contains(&dep.as_str()),
                    "{name} depends on UI crate {dep}"
                );
            }
        }
    }
}

#[test]
fn architecture_md_lists_exactly_the_crates() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).expect("read ARCHITECTURE.md");
    let mut dirs: Vec<String> = std::fs::read_dir(root.join("crates"))
        .expect("read crates/")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("Cargo.toml").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    dirs.sort();
    for d in &dirs {
        assert!(
            doc.contains(&format!("`crates/{d}`")),
            "ARCHITECTURE.md does not describe crates/{d}"
        );
    }
    // Every crate the document names must exist.
    for piece in doc.split("`crates/").skip(1) {
        let name: String = piece
            .chars()
            .take_while(|c| *c != '`' && *c != '/')
            .collect();
        if name.is_empty() {
            continue; // "`crates/`" itself
        }
        assert!(
            dirs.contains(&name),
            "ARCHITECTURE.md names crates/{name}, which does not exist"
        );
    }
}
