//! Fault injection: middleware that drops, corrupts, duplicates, reorders and delays frames.
//!
//! Modelled on smoltcp's `phy::FaultInjector`: a wrapper around any [`Sink`] ([`FaultySink`]) or
//! [`Source`] ([`FaultySource`]) with one probability per fault. The unit of a fault is one *frame*:
//! the bytes up to and including a 0x00 delimiter (SPEC: every frame on every link is COBS-encoded and
//! delimited), so a drop loses exactly one sequence number and a corruption damages exactly one frame.
//! A sink is normally sent one frame per call (the simulated device does that); a source's chunks are
//! re-split at delimiters first.
//!
//! Per frame, in this order:
//! - **drop** with probability `drop`: the frame disappears (nothing else applies);
//! - **corrupt** with probability `corrupt`: one bit of one byte other than the delimiter is flipped,
//!   never producing a 0x00 (so the frame stays one frame and the receiver sees a CRC or COBS error,
//!   not two frames);
//! - **duplicate** with probability `duplicate`: the frame is emitted twice;
//! - **reorder** with probability `reorder`: the frame is held back and emitted right after the next
//!   frame (the receiver counts a one-frame gap, then a late frame);
//! - **delay** with probability `delay`: the frame (and, since a byte stream is FIFO, everything queued
//!   behind it) is released `delay_us` later: a link stall, as seen on USB or Bluetooth serial bridges.
//!
//! Every frame consumes the same seven draws from a ChaCha8 generator seeded with `seed`, so the same
//! seed and input give the same output, and changing one probability does not reshuffle the decisions
//! of the others.
use std::collections::VecDeque;
use std::time::Duration;

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::{Chunk, Clock, Error, Poll, Sink, Source};

/// Which faults to inject, with what probability (each in `0.0..=1.0`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultConfig {
    /// Probability that a frame is dropped.
    pub drop: f64,
    /// Probability that one bit of a frame is flipped.
    pub corrupt: f64,
    /// Probability that a frame is sent twice.
    pub duplicate: f64,
    /// Probability that a frame is swapped with the next one.
    pub reorder: f64,
    /// Probability that a frame is delayed by `delay_us`.
    pub delay: f64,
    /// The delay, microseconds.
    pub delay_us: u64,
    /// Seed of the random generator.
    pub seed: u64,
}

impl FaultConfig {
    /// True when no fault can happen (the wrapper is then a pass-through).
    pub fn is_clean(&self) -> bool {
        self.drop <= 0.0
            && self.corrupt <= 0.0
            && self.duplicate <= 0.0
            && self.reorder <= 0.0
            && (self.delay <= 0.0 || self.delay_us == 0)
    }

    /// Checks that every probability is a number in `0..=1`.
    pub fn validate(&self) -> Result<(), Error> {
        for (name, p) in [
            ("drop", self.drop),
            ("corrupt", self.corrupt),
            ("duplicate", self.duplicate),
            ("reorder", self.reorder),
            ("delay", self.delay),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::InvalidArgument(format!(
                    "{name} probability must be between 0 and 1, got {p}"
                )));
            }
        }
        Ok(())
    }
}

/// What a [`FaultInjector`] did so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultStats {
    /// Frames given to the injector.
    pub frames_in: u64,
    /// Frames released (including duplicates).
    pub frames_out: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Frames with a flipped bit.
    pub corrupted: u64,
    /// Frames sent twice.
    pub duplicated: u64,
    /// Frames held back behind the next one.
    pub reordered: u64,
    /// Frames delayed.
    pub delayed: u64,
}

/// The fault-injection state machine, independent of any link: frames in, frames out at release times.
#[derive(Debug)]
pub struct FaultInjector {
    config: FaultConfig,
    rng: ChaCha8Rng,
    /// A frame waiting for the next one (reorder).
    held: Option<Vec<u8>>,
    /// Frames ready to go, with their release times (non-decreasing).
    queue: VecDeque<(u64, Vec<u8>)>,
    last_release_us: u64,
    stats: FaultStats,
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    // 53 random bits → [0, 1).
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl FaultInjector {
    /// A new injector; fails if a probability is out of range.
    pub fn new(config: FaultConfig) -> Result<Self, Error> {
        config.validate()?;
        Ok(FaultInjector {
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            held: None,
            queue: VecDeque::new(),
            last_release_us: 0,
            stats: FaultStats::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FaultConfig {
        &self.config
    }

    /// What happened so far.
    pub fn stats(&self) -> &FaultStats {
        &self.stats
    }

    /// Offers one frame at host time `now_us`.
    pub fn push(&mut self, frame: &[u8], now_us: u64) {
        self.stats.frames_in += 1;
        let c = self.config;
        // Always seven draws per frame (see the module docs).
        let u_drop = uniform(&mut self.rng);
        let u_corrupt = uniform(&mut self.rng);
        let u_dup = uniform(&mut self.rng);
        let u_reorder = uniform(&mut self.rng);
        let u_delay = uniform(&mut self.rng);
        let pos_draw = self.rng.next_u64();
        let bit_draw = self.rng.next_u64();

        if u_drop < c.drop {
            self.stats.dropped += 1;
            return;
        }
        let mut frame = frame.to_vec();
        if u_corrupt < c.corrupt && corrupt_one_bit(&mut frame, pos_draw, bit_draw) {
            self.stats.corrupted += 1;
        }
        let mut release = now_us;
        if c.delay_us > 0 && u_delay < c.delay {
            self.stats.delayed += 1;
            release = now_us.saturating_add(c.delay_us);
        }
        let copies = if u_dup < c.duplicate {
            self.stats.duplicated += 1;
            2
        } else {
            1
        };
        if u_reorder < c.reorder && self.held.is_none() {
            // Hold this frame; it goes out right after the next one.
            self.stats.reordered += 1;
            for _ in 1..copies {
                self.enqueue(release, frame.clone());
            }
            self.held = Some(frame);
            return;
        }
        for _ in 0..copies {
            self.enqueue(release, frame.clone());
        }
        if let Some(held) = self.held.take() {
            self.enqueue(release, held);
        }
    }

    fn enqueue(&mut self, release_us: u64, frame: Vec<u8>) {
        // A byte stream is FIFO: nothing overtakes a delayed frame.
        let release = release_us.max(self.last_release_us);
        self.last_release_us = release;
        self.queue.push_back((release, frame));
    }

    /// The next frame whose release time is `<= now_us`, with that release time.
    pub fn pop_ready(&mut self, now_us: u64) -> Option<(u64, Vec<u8>)> {
        match self.queue.front() {
            Some((t, _)) if *t <= now_us => {
                self.stats.frames_out += 1;
                self.queue.pop_front()
            }
            _ => None,
        }
    }

    /// When the next queued frame is due, if any.
    pub fn next_release_us(&self) -> Option<u64> {
        self.queue.front().map(|(t, _)| *t)
    }

    /// Releases everything, including a frame held for reordering (end of stream).
    pub fn drain(&mut self) -> Vec<(u64, Vec<u8>)> {
        if let Some(held) = self.held.take() {
            self.enqueue(self.last_release_us, held);
        }
        self.stats.frames_out += self.queue.len() as u64;
        self.queue.drain(..).collect()
    }
}

/// Flips one bit of one non-delimiter byte, never producing 0x00. False if the frame has no such byte.
fn corrupt_one_bit(frame: &mut [u8], pos_draw: u64, bit_draw: u64) -> bool {
    let body_len = match frame.last() {
        Some(0) => frame.len() - 1,
        _ => frame.len(),
    };
    if body_len == 0 {
        return false;
    }
    let pos = (pos_draw % body_len as u64) as usize;
    let Some(byte) = frame.get_mut(pos) else {
        return false;
    };
    let mut bit = (bit_draw % 8) as u32;
    if *byte ^ (1u8 << bit) == 0 {
        // `byte` has exactly this bit set: flip the next bit instead so it does not become a delimiter.
        bit = (bit + 1) % 8;
    }
    *byte ^= 1u8 << bit;
    true
}

/// A [`Sink`] that injects faults into what it is sent, one call = one frame.
#[derive(Debug)]
pub struct FaultySink<K> {
    inner: K,
    faults: FaultInjector,
}

impl<K: Sink> FaultySink<K> {
    /// Wraps `inner`.
    pub fn new(inner: K, config: FaultConfig) -> Result<Self, Error> {
        Ok(FaultySink {
            inner,
            faults: FaultInjector::new(config)?,
        })
    }
    /// What was injected so far.
    pub fn stats(&self) -> &FaultStats {
        self.faults.stats()
    }
    /// The wrapped sink.
    pub fn inner(&self) -> &K {
        &self.inner
    }
    /// The wrapped sink, mutably (e.g. to read a device's back channel).
    pub fn inner_mut(&mut self) -> &mut K {
        &mut self.inner
    }
    /// When held-back bytes are next due (so a caller can sleep until then).
    pub fn next_release_us(&self) -> Option<u64> {
        self.faults.next_release_us()
    }
    /// Unwraps (bytes still held back are lost; call [`Sink::finish`] first).
    pub fn into_inner(self) -> K {
        self.inner
    }
}

impl<K: Sink> Sink for FaultySink<K> {
    fn send(&mut self, bytes: &[u8], now_us: u64) -> Result<(), Error> {
        self.faults.push(bytes, now_us);
        self.tick(now_us)
    }
    fn tick(&mut self, now_us: u64) -> Result<(), Error> {
        while let Some((_, frame)) = self.faults.pop_ready(now_us) {
            self.inner.send(&frame, now_us)?;
        }
        self.inner.tick(now_us)
    }
    fn finish(&mut self) -> Result<(), Error> {
        for (t, frame) in self.faults.drain() {
            self.inner.send(&frame, t)?;
        }
        self.inner.finish()
    }
}

/// A [`Source`] that injects faults into the frames it yields. Chunks are split at 0x00 delimiters
/// and each frame is released as its own chunk, stamped with its release time.
#[derive(Debug)]
pub struct FaultySource<S> {
    inner: S,
    faults: FaultInjector,
    /// Bytes after the last delimiter seen (a frame still arriving).
    partial: Vec<u8>,
    ended: bool,
}

impl<S: Source> FaultySource<S> {
    /// Wraps `inner`.
    pub fn new(inner: S, config: FaultConfig) -> Result<Self, Error> {
        Ok(FaultySource {
            inner,
            faults: FaultInjector::new(config)?,
            partial: Vec::new(),
            ended: false,
        })
    }
    /// What was injected so far.
    pub fn stats(&self) -> &FaultStats {
        self.faults.stats()
    }
    /// The wrapped source.
    pub fn inner(&self) -> &S {
        &self.inner
    }
}

impl<S: Source> Source for FaultySource<S> {
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error> {
        let now = clock.now_us();
        if let Some((t, bytes)) = self.faults.pop_ready(now) {
            return Ok(Poll::Data(Chunk {
                t_us: t.max(now),
                bytes,
            }));
        }
        if self.ended {
            if self.faults.next_release_us().is_some() {
                // End of stream: let the held-back frames out without waiting for their time.
                let mut all = self.faults.drain().into_iter();
                if let Some((t, mut bytes)) = all.next() {
                    for (_, more) in all {
                        bytes.extend_from_slice(&more);
                    }
                    return Ok(Poll::Data(Chunk {
                        t_us: t.max(now),
                        bytes,
                    }));
                }
            }
            return Ok(Poll::End);
        }
        // Do not sleep past the next release.
        let wait = match self.faults.next_release_us() {
            Some(t) => timeout.min(Duration::from_micros(t.saturating_sub(now))),
            None => timeout,
        };
        match self.inner.poll(clock, wait)? {
            Poll::Data(chunk) => {
                for &b in &chunk.bytes {
                    self.partial.push(b);
                    if b == 0 {
                        let frame = std::mem::take(&mut self.partial);
                        self.faults.push(&frame, chunk.t_us);
                    }
                }
            }
            Poll::Idle => {}
            Poll::End => {
                self.ended = true;
                if !self.partial.is_empty() {
                    let frame = std::mem::take(&mut self.partial);
                    self.faults.push(&frame, now);
                }
                let _ = self.faults.drain_held_into_queue();
            }
        }
        match self.faults.pop_ready(clock.now_us()) {
            Some((t, bytes)) => Ok(Poll::Data(Chunk { t_us: t, bytes })),
            None if self.ended => self.poll(clock, Duration::ZERO),
            None => Ok(Poll::Idle),
        }
    }
}

impl FaultInjector {
    /// Moves a frame held for reordering into the queue (it has no successor to wait for).
    fn drain_held_into_queue(&mut self) -> bool {
        match self.held.take() {
            Some(held) => {
                self.enqueue(self.last_release_us, held);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;

    fn frames(n: usize) -> Vec<Vec<u8>> {
        (0..n).map(|i| vec![1 + (i % 250) as u8, 7, 9, 0]).collect()
    }

    fn run(config: FaultConfig, input: &[Vec<u8>]) -> (Vec<Vec<u8>>, FaultStats) {
        let mut f = FaultInjector::new(config).unwrap();
        let mut out = Vec::new();
        for (i, fr) in input.iter().enumerate() {
            f.push(fr, i as u64 * 1000);
            while let Some((_, b)) = f.pop_ready(i as u64 * 1000) {
                out.push(b);
            }
        }
        out.extend(f.drain().into_iter().map(|(_, b)| b));
        (out, *f.stats())
    }

    #[test]
    fn clean_config_is_a_pass_through() {
        let input = frames(100);
        let (out, stats) = run(FaultConfig::default(), &input);
        assert_eq!(out, input);
        assert_eq!(stats.frames_in, 100);
        assert_eq!(stats.frames_out, 100);
    }

    #[test]
    fn same_seed_same_output_other_seed_differs() {
        let input = frames(2000);
        let cfg = FaultConfig {
            drop: 0.1,
            corrupt: 0.1,
            duplicate: 0.1,
            reorder: 0.1,
            delay: 0.1,
            delay_us: 3000,
            seed: 42,
        };
        let (a, sa) = run(cfg, &input);
        let (b, sb) = run(cfg, &input);
        assert_eq!(a, b);
        assert_eq!(sa, sb);
        let (c, _) = run(FaultConfig { seed: 43, ..cfg }, &input);
        assert_ne!(a, c);
    }

    #[test]
    fn drop_rate_is_binomial() {
        let n = 20_000;
        let p = 0.1;
        let (out, stats) = run(
            FaultConfig {
                drop: p,
                seed: 7,
                ..Default::default()
            },
            &frames(n),
        );
        let mean = n as f64 * p;
        let sd = (n as f64 * p * (1.0 - p)).sqrt();
        assert!(
            (stats.dropped as f64 - mean).abs() < 5.0 * sd,
            "dropped {}",
            stats.dropped
        );
        assert_eq!(out.len() as u64, n as u64 - stats.dropped);
    }

    #[test]
    fn corruption_flips_one_bit_and_never_makes_a_delimiter() {
        let input: Vec<Vec<u8>> = (0..5000).map(|i| vec![1u8 << (i % 8), 0x80, 0]).collect();
        let (out, stats) = run(
            FaultConfig {
                corrupt: 1.0,
                seed: 3,
                ..Default::default()
            },
            &input,
        );
        assert_eq!(stats.corrupted, 5000);
        for (o, i) in out.iter().zip(&input) {
            let flipped: u32 = o.iter().zip(i).map(|(a, b)| (a ^ b).count_ones()).sum();
            assert_eq!(flipped, 1);
            assert_eq!(o.iter().filter(|&&b| b == 0).count(), 1, "{o:?}");
            assert_eq!(o.last(), Some(&0));
        }
    }

    #[test]
    fn duplicate_and_reorder() {
        let input = frames(3);
        let (out, _) = run(
            FaultConfig {
                duplicate: 1.0,
                ..Default::default()
            },
            &input,
        );
        assert_eq!(out.len(), 6);
        assert_eq!(out[0], out[1]);
        // reorder = 1: frame 0 is held, frame 1 passes and releases 0; frame 2 is held until drain.
        let (out, stats) = run(
            FaultConfig {
                reorder: 1.0,
                ..Default::default()
            },
            &input,
        );
        assert_eq!(
            out,
            vec![input[1].clone(), input[0].clone(), input[2].clone()]
        );
        assert_eq!(stats.reordered, 2);
    }

    #[test]
    fn delay_holds_frames_fifo() {
        let mut f = FaultInjector::new(FaultConfig {
            delay: 1.0,
            delay_us: 5000,
            ..Default::default()
        })
        .unwrap();
        f.push(&[1, 0], 0);
        f.push(&[2, 0], 1000);
        assert_eq!(f.pop_ready(4999), None);
        assert_eq!(f.next_release_us(), Some(5000));
        assert_eq!(f.pop_ready(5000), Some((5000, vec![1, 0])));
        assert_eq!(f.pop_ready(5999), None);
        assert_eq!(f.pop_ready(6000), Some((6000, vec![2, 0])));
    }

    #[test]
    fn bad_probability_is_an_error() {
        assert!(FaultInjector::new(FaultConfig {
            drop: 1.5,
            ..Default::default()
        })
        .is_err());
        assert!(FaultInjector::new(FaultConfig {
            corrupt: f64::NAN,
            ..Default::default()
        })
        .is_err());
    }

    struct Chunks(Vec<Chunk>);
    impl Source for Chunks {
        fn poll(&mut self, _: &dyn Clock, _: Duration) -> Result<Poll, Error> {
            if self.0.is_empty() {
                Ok(Poll::End)
            } else {
                Ok(Poll::Data(self.0.remove(0)))
            }
        }
    }

    #[test]
    fn faulty_source_resplits_and_drops_whole_frames() {
        // Three frames split awkwardly across two chunks.
        let src = Chunks(vec![
            Chunk {
                t_us: 10,
                bytes: vec![1, 2, 0, 3],
            },
            Chunk {
                t_us: 20,
                bytes: vec![4, 0, 5, 6, 0],
            },
        ]);
        let clock = crate::ManualClock { now_us: 100 };
        let mut s = FaultySource::new(src, FaultConfig::default()).unwrap();
        let mut got = Vec::new();
        loop {
            match s.poll(&clock, Duration::ZERO).unwrap() {
                Poll::Data(c) => got.push(c.bytes),
                Poll::Idle => {}
                Poll::End => break,
            }
        }
        assert_eq!(got, vec![vec![1, 2, 0], vec![3, 4, 0], vec![5, 6, 0]]);

        let src = Chunks(vec![Chunk {
            t_us: 10,
            bytes: vec![1, 0, 2, 0, 3, 0],
        }]);
        let mut s = FaultySource::new(
            src,
            FaultConfig {
                drop: 1.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(s.poll(&clock, Duration::ZERO).unwrap(), Poll::Idle);
        assert_eq!(s.poll(&clock, Duration::ZERO).unwrap(), Poll::End);
        assert_eq!(s.stats().dropped, 3);
    }
}
