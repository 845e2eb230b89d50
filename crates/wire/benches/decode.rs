//! Decode throughput of `StreamDecoder` on a realistic stream: six sensors at 100 Hz, orientation +
//! free acceleration (the normal simucap stream, SPEC §11), with a Status every second; fed in
//! 64-byte chunks (USB CDC / HID-sized reads) and in one 1 MB-ish chunk. Also the full-field stream
//! and the encoder. `cargo bench -p simucap-wire`.
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use simucap_wire::*;

#[path = "../tests/support/vectors.rs"]
mod vectors;

fn stream(frames: usize, flds: u8) -> (Vec<u8>, usize) {
    let mut rng = vectors::Lcg(42);
    let mut s = Vec::new();
    let mut out = [0u8; MAX_ENCODED_LEN];
    let mut n_frames = 0;
    for i in 0..frames {
        let m = if i % 100 == 99 {
            Message::Status(StatusRepr {
                timestamp_us: i as u64 * 10_000,
                sensor_count: 6,
                battery_pct: 80,
                ..StatusRepr::default()
            })
        } else {
            Message::Sample(vectors::sample(&mut rng, i as u64 * 10_000, 6, flds))
        };
        let n = encode_frame(i as u16, &m, &mut out).unwrap();
        s.extend_from_slice(&out[..n]);
        n_frames += 1;
    }
    (s, n_frames)
}

fn bench(c: &mut Criterion) {
    for (label, flds) in [
        ("orient_freeacc", fields::ORIENTATION | fields::FREE_ACC),
        ("full", fields::ALL),
    ] {
        let (s, n) = stream(10_000, flds);
        let mut g = c.benchmark_group(format!("decode_6_{label}"));
        g.throughput(Throughput::Bytes(s.len() as u64));
        eprintln!(
            "decode_6_{label}: {} frames, {} bytes ({:.1} B/frame)",
            n,
            s.len(),
            s.len() as f64 / n as f64
        );
        for chunk in [64usize, s.len()] {
            let name = if chunk == 64 {
                "chunks_64".to_string()
            } else {
                "one_chunk".to_string()
            };
            g.bench_function(name, |b| {
                b.iter(|| {
                    let mut d = StreamDecoder::new();
                    let mut frames = 0usize;
                    let mut acc = 0f32;
                    for ch in s.chunks(chunk) {
                        d.push(black_box(ch), |e| {
                            if let Event::Frame { message, .. } = e {
                                frames += 1;
                                if let Message::Sample(m) = message {
                                    acc += m.sensors[0].orientation[0];
                                }
                            }
                        });
                    }
                    assert_eq!(frames, n);
                    black_box(acc)
                })
            });
        }
        g.finish();
    }
    let mut rng = vectors::Lcg(7);
    let m = Message::Sample(vectors::sample(
        &mut rng,
        0,
        6,
        fields::ORIENTATION | fields::FREE_ACC,
    ));
    // Where the time of one 6-sensor frame goes: CRC, COBS, payload parse.
    let raw = vectors::raw_frame(1, &m);
    let enc = vectors::stream(&raw);
    let mut g = c.benchmark_group("parts_6_orient_freeacc");
    g.throughput(Throughput::Elements(1));
    g.bench_function("crc32c_108_bytes", |b| {
        b.iter(|| crc::crc32c(black_box(&raw[..raw.len() - 4])))
    });
    g.bench_function("cobs_decode", |b| {
        let mut out = [0u8; MAX_FRAME_LEN];
        b.iter(|| cobs::decode(black_box(&enc[..enc.len() - 1]), &mut out).unwrap())
    });
    g.bench_function("parse_sample_payload", |b| {
        let mut msg = m;
        b.iter(|| {
            msg.parse_into(msg_type::SAMPLE, black_box(&raw[4..raw.len() - 4]))
                .unwrap()
        })
    });
    g.finish();
    let mut g = c.benchmark_group("encode_6_orient_freeacc");
    g.throughput(Throughput::Elements(1));
    g.bench_function("encode_frame", |b| {
        let mut out = [0u8; MAX_ENCODED_LEN];
        b.iter(|| encode_frame(black_box(1), black_box(&m), &mut out).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
