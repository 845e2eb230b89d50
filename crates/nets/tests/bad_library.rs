//! A file that exists but is not ONNX Runtime is a clear `LibraryLoad` error, not a panic; and a
//! failed initialisation is not cached (a later call with a good library succeeds). Its own test
//! binary: initialisation is once per process.
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod common;

use simucap_nets::NetsError;

#[test]
fn not_a_library_is_an_error_then_a_good_one_works() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("libonnxruntime.so.1.31.1");
    std::fs::write(&fake, b"not an ELF file").unwrap();
    let err = simucap_nets::runtime(Some(&fake)).unwrap_err();
    println!("{err}");
    assert!(matches!(err, NetsError::LibraryLoad { .. }), "{err:?}");
    assert!(
        err.to_string().contains("libonnxruntime.so.1.31.1"),
        "{err}"
    );
    // Retry with the default search.
    if let Some(rt) = common::runtime_or_skip("not_a_library_is_an_error_then_a_good_one_works") {
        assert!(rt.library().path.exists());
    }
}
