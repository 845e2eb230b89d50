#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
//! Shared test helpers: the fixture directory and the runtime-or-skip rule.
#![allow(dead_code)]
use simucap_nets::Runtime;
use std::path::PathBuf;

pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// The ONNX Runtime, or `None` (test skipped, with a message) when the library cannot be found.
/// With env `CI` set a missing library FAILS the test instead.
pub fn runtime_or_skip(test: &str) -> Option<&'static Runtime> {
    match simucap_nets::runtime(None) {
        Ok(rt) => Some(rt),
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("{test}: CI is set but ONNX Runtime is not available: {e}")
        }
        Err(e) => {
            eprintln!("SKIPPED {test}: ONNX Runtime not available: {e}");
            None
        }
    }
}

pub fn json(name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(fixtures().join(name)).unwrap();
    serde_json::from_str(&text).unwrap()
}

pub fn floats(v: &serde_json::Value, key: &str) -> Vec<f32> {
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}

pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
