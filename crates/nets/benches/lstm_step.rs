//! One step of the fixture LSTM (`tests/fixtures/lstm_step.onnx`: 1 layer, input 4, hidden 8,
//! output 3) through `RecurrentNet::step`, one intra-op thread. For the record of the fixed cost
//! of a run; real models come later.
//!
//! `cargo bench -p simucap-nets --bench lstm_step`. Skips (prints why) without ONNX Runtime.
use criterion::{criterion_group, criterion_main, Criterion};
use simucap_nets::{Manifest, RecurrentNet, SessionOptions};
use std::hint::black_box;
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let rt = match simucap_nets::runtime(None) {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("SKIPPED lstm_step bench: {e}");
            return;
        }
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let m = match Manifest::load(&dir.join("manifest.json")) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("SKIPPED lstm_step bench: {e}");
            return;
        }
    };
    let mut net = match RecurrentNet::from_manifest(rt, &m, "pose", SessionOptions::default()) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("SKIPPED lstm_step bench: {e}");
            return;
        }
    };
    let x = [0.1f32, -0.2, 0.3, 0.05];
    c.bench_function("fixture_lstm_step_1x8", |b| {
        b.iter(|| {
            if net.step(&[black_box(&x)]).is_err() {
                net.reset();
            }
            black_box(net.output(0).first().copied());
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
