//! The library search order and its error messages (no ONNX Runtime needed: the search only looks
//! for files; fake library files are empty files in a temp dir).
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
use simucap_nets::{LibrarySearch, LibrarySource, NetsError};
use std::ffi::OsString;
use std::path::Path;

fn fake_venv(root: &Path, name: &str) -> std::path::PathBuf {
    let capi = root.join(".venv/lib/python3.11/site-packages/onnxruntime/capi");
    std::fs::create_dir_all(&capi).unwrap();
    let lib = capi.join(name);
    std::fs::write(&lib, b"").unwrap();
    lib
}

#[test]
fn nothing_found_says_exactly_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let search = LibrarySearch {
        explicit: None,
        env_var: None,
        workspace_roots: vec![dir.path().to_path_buf()],
        python: Some(OsString::from("/nonexistent/python3")),
    };
    let err = search.find().unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, NetsError::LibraryNotFound { .. }));
    assert!(msg.contains("pip install onnxruntime==1.31.1"), "{msg}");
    assert!(msg.contains("ORT_DYLIB_PATH"), "{msg}");
    assert!(msg.contains("/nonexistent/python3"), "{msg}");
}

#[test]
fn explicit_and_env_paths_are_authoritative() {
    let dir = tempfile::tempdir().unwrap();
    let venv_lib = fake_venv(dir.path(), "libonnxruntime.so.1.31.1");
    let missing = dir.path().join("nope/libonnxruntime.so");
    let base = LibrarySearch {
        explicit: None,
        env_var: None,
        workspace_roots: vec![dir.path().to_path_buf()],
        python: None,
    };
    // Explicit path that does not exist: an error, not a silent fallback to the venv.
    let err = LibrarySearch {
        explicit: Some(missing.clone()),
        ..base.clone()
    }
    .find()
    .unwrap_err();
    assert!(matches!(err, NetsError::LibraryMissing { .. }));
    assert!(err.to_string().contains("nope/libonnxruntime.so"), "{err}");
    assert!(err.to_string().contains("explicit"), "{err}");
    let err = LibrarySearch {
        env_var: Some(missing.clone().into()),
        ..base.clone()
    }
    .find()
    .unwrap_err();
    assert!(err.to_string().contains("ORT_DYLIB_PATH"), "{err}");
    // Explicit beats the env var beats the venv.
    let other = dir.path().join("other.so");
    std::fs::write(&other, b"").unwrap();
    let found = LibrarySearch {
        explicit: Some(other.clone()),
        env_var: Some(venv_lib.clone().into()),
        ..base.clone()
    }
    .find()
    .unwrap();
    assert_eq!(
        (found.path, found.source),
        (other.clone(), LibrarySource::Explicit)
    );
    let found = LibrarySearch {
        env_var: Some(other.clone().into()),
        ..base.clone()
    }
    .find()
    .unwrap();
    assert_eq!((found.path, found.source), (other, LibrarySource::EnvVar));
    let found = base.find().unwrap();
    assert_eq!(
        (found.path, found.source),
        (venv_lib, LibrarySource::ProjectVenv)
    );
}

#[test]
fn venv_roots_are_searched_in_order() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let lib_b = fake_venv(b.path(), "libonnxruntime.so.1.31.1");
    let search = LibrarySearch {
        explicit: None,
        env_var: None,
        workspace_roots: vec![a.path().to_path_buf(), b.path().to_path_buf()],
        python: None,
    };
    assert_eq!(search.find().unwrap().path, lib_b);
    let lib_a = fake_venv(a.path(), "libonnxruntime.so");
    assert_eq!(search.find().unwrap().path, lib_a);
}

/// Step 4 with the real interpreter, when it has onnxruntime (skips otherwise; not a CI gate, the
/// project venv is).
#[test]
fn python_probe_finds_the_wheel_when_installed() {
    let venv_python = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/bin/python3");
    if !venv_python.exists() {
        eprintln!("SKIPPED python_probe_finds_the_wheel_when_installed: no .venv/bin/python3");
        return;
    }
    let search = LibrarySearch {
        explicit: None,
        env_var: None,
        workspace_roots: vec![],
        python: Some(venv_python.into()),
    };
    match search.find() {
        Ok(found) => {
            assert_eq!(found.source, LibrarySource::Python);
            assert!(found.path.to_string_lossy().contains("libonnxruntime.so"));
        }
        Err(e) if std::env::var_os("CI").is_some() => panic!("CI: {e}"),
        Err(e) => eprintln!("SKIPPED python_probe_finds_the_wheel_when_installed: {e}"),
    }
}
