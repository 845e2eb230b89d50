//! Criterion benches of the per-frame stages, on the replayed clip `simucap bench` uses
//! (`simucap_cli::cmd::bench::replay`: CMU 131_01 walking with synthesised IMUs, else the built-in
//! performer): wire decode of one frame, calibrate-apply, the physics step alone (on the clip's own
//! poses), the TSN step alone, the pipeline step with the nets only (`kinematic`) and the whole
//! configuration (`full`), and decode -> calibrate -> step end to end.
//!
//! `cargo bench --bench pipeline` (set `CARGO_TARGET_DIR`). Decode and end to end time each frame
//! with `Instant` around the decode (the frame's encoding, with its continuous sequence number, is
//! outside the timed part), so they include the timer's ~20-40 ns. Models: `$SIMUCAP_MODELS`, else the
//! repository's `models/` when it holds `full/manifest.json`, else the tiny test fixtures
//! (`crates/pipeline/tests/fixtures/models`: real graph shapes, tiny widths; said in the output).
//! Single thread (one intra-op thread per session). Per-frame percentiles: `simucap bench`.
#![allow(clippy::unwrap_used, clippy::expect_used)] // benches may unwrap (workspace rule)

use criterion::{criterion_group, criterion_main, Criterion};
use simucap_body::Body;
use simucap_cli::cmd::bench::replay::{self, ReplayClip};
use simucap_pipeline::{Config, InputFrame, Pipeline, PipelineOptions};
use simucap_wire::{StreamDecoder, MAX_ENCODED_LEN};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn models_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("SIMUCAP_MODELS").filter(|p| !p.is_empty()) {
        return p.into();
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let repo = root.join("models");
    if repo.join("full/manifest.json").is_file() {
        return repo;
    }
    println!(
        "note: no trained models in {}, benchmarking the tiny test fixtures",
        repo.display()
    );
    root.join("crates/pipeline/tests/fixtures/models")
}

/// Decoded, calibrated inputs of one pass over the clip (time increasing).
fn inputs(clip: &ReplayClip) -> Vec<InputFrame> {
    let mut dec = StreamDecoder::new();
    dec.push(&clip.hello, |_| {});
    let mut buf = [0u8; MAX_ENCODED_LEN];
    (0..clip.len())
        .map(|k| {
            let n = clip.encode(k, &mut buf).expect("replay frame encodes");
            let mut got = None;
            dec.push(&buf[..n], |e| {
                if let Some(x) = replay::sample_of(&e) {
                    got = Some(x);
                }
            });
            let (time_us, raw, present) = got.expect("replay frame decodes");
            InputFrame {
                time_us,
                frame: clip.calibration.apply(&raw),
                present,
            }
        })
        .collect()
}

fn pipeline(dir: &Path, config: Config, body: &Body) -> Option<Pipeline> {
    let opts = PipelineOptions {
        models_dir: dir.to_path_buf(),
        config,
        ort_library: None,
        threads: 1,
    };
    match Pipeline::new(&opts, body) {
        Ok(p) => Some(p),
        Err(e) => {
            println!("note: skipping the {config} pipeline benches: {e}");
            None
        }
    }
}

fn bench(c: &mut Criterion) {
    let body = Body::default();
    let clip = replay::build(None, &body, 1200).expect("building the replay clip");
    println!("clip: {} ({} frames)", clip.source, clip.len());
    let n = clip.len();

    // Each frame is encoded with the next sequence number and timestamp (untimed), then decoded
    // (timed): the stream a device streaming continuously would send.
    c.bench_function("decode (one frame, 6 sensors)", |b| {
        let mut dec = StreamDecoder::new();
        dec.push(&clip.hello, |_| {});
        let mut buf = [0u8; MAX_ENCODED_LEN];
        let mut k = 0;
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let nb = clip.encode(k, &mut buf).expect("replay frame encodes");
                k += 1;
                let t = Instant::now();
                let mut got = None;
                dec.push(black_box(&buf[..nb]), |e| {
                    if let Some(x) = replay::sample_of(&e) {
                        got = Some(x);
                    }
                });
                black_box(got);
                total += t.elapsed();
            }
            total
        })
    });

    let inp = inputs(&clip);
    let mut dec = StreamDecoder::new();
    dec.push(&clip.hello, |_| {});
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let raw: Vec<_> = (0..n)
        .filter_map(|k| {
            let nb = clip.encode(k, &mut buf).ok()?;
            let mut got = None;
            dec.push(&buf[..nb], |e| got = replay::sample_of(&e).map(|x| x.1));
            got
        })
        .collect();
    c.bench_function("calibrate_apply", |b| {
        let mut k = 0;
        b.iter(|| {
            k += 1;
            black_box(clip.calibration.apply(black_box(&raw[k % raw.len()])))
        })
    });

    {
        use simucap_physics::reference::{frames_from_poses, ContactLabels};
        let kin = frames_from_poses(
            &body,
            &clip.poses,
            replay::FPS,
            0.0,
            ContactLabels::default(),
        );
        let mut opt = simucap_physics::PhysicsOptimiser::new(
            &body,
            simucap_physics::PhysicsConfig::default(),
        )
        .expect("physics optimiser");
        c.bench_function("physics step (clip poses as reference)", |b| {
            let mut k = 1;
            opt.reset(&clip.poses[0], kin[1].joint_velocity[0]);
            b.iter(|| {
                if k == kin.len() {
                    opt.reset(&clip.poses[0], kin[1].joint_velocity[0]);
                    k = 1;
                }
                k += 1;
                black_box(opt.step(&kin[k - 1]).pose.root)
            })
        });
    }

    let dir = models_dir();
    let manifest = dir.join("full/manifest.json");
    match simucap_nets::Manifest::load(&manifest).and_then(|m| {
        let rt = simucap_nets::runtime(None)?;
        simucap_nets::TsnRunner::from_manifest(rt, &m, simucap_nets::SessionOptions::default())
    }) {
        Ok(mut tsn) => {
            let feat: Vec<f32> = (0..tsn.features())
                .map(|i| (i as f32 * 0.37).sin())
                .collect();
            c.bench_function("tsn (one frame, key/value cache)", |b| {
                b.iter(|| black_box(tsn.push(black_box(&feat)).map(|o| o[0]).ok()))
            });
        }
        Err(e) => println!("note: skipping the TSN bench: {e}"),
    }

    for config in [Config::Kinematic, Config::Full] {
        let Some(mut p) = pipeline(&dir, config, &body) else {
            continue;
        };
        println!("{config}: {}", p.manifest_version());
        let dur = (n as f64 * 1e6 / f64::from(replay::FPS)).round() as u64;
        p.reset(&clip.poses[0]);
        let mut k = 0usize;
        c.bench_function(&format!("pipeline step ({config})"), |b| {
            b.iter(|| {
                let mut f = inp[k % n];
                f.time_us += (k / n) as u64 * dur;
                k += 1;
                black_box(p.step(black_box(&f)).map(|o| o.root).ok())
            })
        });
        if config == Config::Full {
            let mut dec = StreamDecoder::new();
            dec.push(&clip.hello, |_| {});
            p.reset(&clip.poses[0]);
            let mut k = 0usize;
            let mut buf = [0u8; MAX_ENCODED_LEN];
            c.bench_function("end to end (decode, calibrate, full step)", |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let nb = clip.encode(k, &mut buf).expect("replay frame encodes");
                        k += 1;
                        let t = Instant::now();
                        let mut got = None;
                        dec.push(black_box(&buf[..nb]), |e| {
                            if let Some(x) = replay::sample_of(&e) {
                                got = Some(x);
                            }
                        });
                        let (time_us, raw, present) = got.expect("replay frame decodes");
                        let f = InputFrame {
                            time_us,
                            frame: clip.calibration.apply(&raw),
                            present,
                        };
                        black_box(p.step(&f).map(|o| o.root).ok());
                        total += t.elapsed();
                    }
                    total
                })
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
