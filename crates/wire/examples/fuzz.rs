//! A seeded fuzz loop over the decoders (outside CI; `cargo fuzz` needs nightly, not available
//! here). Each input is one of: random bytes; a valid multi-frame stream with mutations (bit
//! flips, byte set / insert / delete, truncation, splicing of two streams); a valid stream cut into
//! random chunks. Every input goes through `StreamDecoder` (random chunking) and `decode_frame`.
//! A panic aborts the run (that is the finding). Also counted: mutated inputs that still produced
//! a frame different from every original frame (a CRC false accept).
//!
//! ```sh
//! cargo run --release -p simucap-wire --example fuzz -- 10000000 [seed]
//! ```
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

#[path = "../tests/support/vectors.rs"]
mod vectors;

use simucap_wire::*;
use std::time::Instant;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64* (Vigna 2016)
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: u64 = args
        .first()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000_000);
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0x5EED);
    let mut rng = Rng(seed | 1);
    // Seed corpus: every vector, plus short realistic streams of 2-4 frames.
    let mut corpus: Vec<Vec<u8>> = vectors::all()
        .into_iter()
        .filter(|v| v.transport == "stream")
        .map(|v| v.bytes)
        .collect();
    let mut lcg = vectors::Lcg(seed);
    for k in 0..64u16 {
        let mut s = Vec::new();
        for i in 0..(2 + k % 3) {
            let m = Message::Sample(vectors::sample(
                &mut lcg,
                k as u64 * 1000 + i as u64,
                1 + (k % 6) as u8,
                (k % 32) as u8,
            ));
            let mut out = [0u8; MAX_ENCODED_LEN];
            if let Ok(len) = encode_frame(k.wrapping_mul(7).wrapping_add(i), &m, &mut out) {
                s.extend_from_slice(&out[..len]);
            }
        }
        corpus.push(s);
    }
    // The frames each corpus entry holds, to recognise frames that survive mutation unchanged.
    let originals: std::collections::HashSet<Vec<u8>> = corpus
        .iter()
        .flat_map(|s| {
            s.split(|&b| b == 0)
                .filter(|p| !p.is_empty())
                .map(|p| p.to_vec())
                .collect::<Vec<_>>()
        })
        .collect();
    // (seq, type, length) of the good frames the corrupted vectors were made from (SPEC §13).
    let rebuilt: std::collections::HashSet<(u16, u8, usize)> =
        [(800u16, 0x02u8, 112usize)].into_iter().collect();
    let mut rebuilt_good = 0u64;
    let mut dec = StreamDecoder::new();
    let mut buf = Vec::with_capacity(4096);
    let (mut bytes, mut frames, mut false_accepts, mut errors) = (0u64, 0u64, 0u64, 0u64);
    let t0 = Instant::now();
    for i in 0..n {
        buf.clear();
        let kind = rng.below(10);
        if kind < 2 {
            let len = rng.below(700);
            for _ in 0..len {
                // Zero-sparse random bytes so that frames of every length occur.
                let b = rng.next() as u8;
                buf.push(if rng.below(64) == 0 { 0 } else { b });
            }
        } else {
            let base = &corpus[rng.below(corpus.len())];
            buf.extend_from_slice(base);
            let muts = if kind < 9 { 1 + rng.below(3) } else { 0 };
            for _ in 0..muts {
                if buf.is_empty() {
                    break;
                }
                let at = rng.below(buf.len());
                match rng.below(6) {
                    0 | 1 => buf[at] ^= 1 << rng.below(8),
                    2 => buf[at] = rng.next() as u8,
                    3 => buf.insert(at, rng.next() as u8),
                    4 => {
                        buf.remove(at);
                    }
                    _ => {
                        let other = &corpus[rng.below(corpus.len())];
                        let from = rng.below(other.len());
                        buf.truncate(at);
                        buf.extend_from_slice(&other[from..]);
                    }
                }
            }
        }
        bytes += buf.len() as u64;
        // Random chunking through the stream decoder (kept across inputs: resync is exercised).
        let mut rest = &buf[..];
        while !rest.is_empty() {
            let k = 1 + rng.below(rest.len().min(600));
            let (c, r) = rest.split_at(k);
            dec.push(c, |e| match e {
                Event::Frame { .. } => frames += 1,
                Event::Error(_) => errors += 1,
                _ => {}
            });
            rest = r;
        }
        // Frames that decode but are not one of the originals: a CRC false accept.
        if kind >= 2 {
            for part in buf.split(|&b| b == 0) {
                if part.is_empty() || originals.contains(part) {
                    continue;
                }
                let mut raw = [0u8; 1024];
                if let Ok(m) = cobs::decode(part, &mut raw) {
                    if let Ok((seq, msg)) = decode_frame(&raw[..m]) {
                        // Splicing two corrupted copies of one frame (e.g. the `err_crc_*`
                        // vectors, which share a good frame) can rebuild that good frame: not a
                        // CRC false accept. Report those separately.
                        if rebuilt.contains(&(seq, msg.msg_type(), m)) {
                            rebuilt_good += 1;
                        } else {
                            false_accepts += 1;
                            if false_accepts <= 5 {
                                eprintln!("accepted mutated frame: seq {seq} type {:#04x} len {m}: {:02x?}", msg.msg_type(), &raw[..m.min(24)]);
                            }
                        }
                    }
                }
            }
        } else {
            let _ = decode_frame(&buf);
        }
        if i % 2_000_000 == 1_999_999 {
            eprintln!(
                "{} inputs, {:.0} inputs/s",
                i + 1,
                (i + 1) as f64 / t0.elapsed().as_secs_f64()
            );
        }
    }
    let dt = t0.elapsed().as_secs_f64();
    let st = dec.stats();
    println!(
        "inputs: {n}, seed {seed}, {dt:.1} s: {:.0} inputs/s, {:.1} MB/s",
        n as f64 / dt,
        bytes as f64 / dt / 1e6
    );
    println!("panics: 0 (the run completed); frames decoded: {frames}; error events: {errors}");
    println!("mutated frames accepted as valid (CRC false accepts): {false_accepts}; good frames rebuilt by splicing corrupted copies: {rebuilt_good}");
    println!(
        "stats: crc {} cobs {} oversize {} short {} truncated {} invalid {} version {} unknown {} gaps {} dup {} reordered {}",
        st.crc_errors, st.cobs_errors, st.oversize, st.short_frames, st.truncated, st.invalid, st.unsupported_version,
        st.unknown_types, st.gap_events, st.duplicates, st.reordered
    );
}
