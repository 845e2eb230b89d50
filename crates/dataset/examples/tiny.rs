//! Build a tiny dataset from the built-in performer (no external data) into DIR:
//! `cargo run -p simucap-dataset --example tiny -- DIR`. The Python parity test
//! (`models/training/tests/test_dataset_parity.py`) runs this and reads the result.
use simucap_dataset::{build, BuildOptions, PerformerSource};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).ok_or("usage: tiny DIR")?);
    let source = PerformerSource {
        clips: vec![(1, 12.0, 1.75), (2, 8.0, 1.62), (3, 6.0, 1.88)],
    };
    let report = build(
        &source,
        &out,
        &BuildOptions {
            noise_seed: 42,
            ..BuildOptions::default()
        },
        &|_| {},
    )?;
    if !report.failures.is_empty() {
        return Err(format!("failures: {:?}", report.failures).into());
    }
    println!(
        "wrote {} sequences to {}",
        report.index.sequences.len(),
        out.display()
    );
    Ok(())
}
