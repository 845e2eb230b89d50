//! In-process pipelines: simulated device → fault injection → (recording | UDP loopback | HID
//! reports) → monitor, checked against what was injected.
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)

use std::time::Duration;

use proptest::prelude::*;
use simucap_transport::recording::{RecordingHeader, RecordingReader, RecordingWriter};
use simucap_transport::udp::UdpLink;
use simucap_transport::{
    Chunk, DemoModel, FaultConfig, FaultInjector, FaultySink, ManualClock, Monitor, Poll,
    ReplaySource, SimDevice, Sink, Source, VecSink,
};

/// `seconds` of a 100 Hz device through a faulty sink; returns the chunks and the fault counters.
fn faulty_session(
    config: FaultConfig,
    seconds: u64,
) -> (Vec<Chunk>, simucap_transport::FaultStats, u64) {
    let mut dev = SimDevice::new(DemoModel::default(), 100).unwrap();
    let mut sink = FaultySink::new(VecSink::default(), config).unwrap();
    dev.power_on(0);
    let mut t = 0;
    while t < seconds * 1_000_000 {
        let mut frames = Vec::new();
        dev.poll(t, |f| frames.push(f.to_vec())).unwrap();
        for f in frames {
            sink.send(&f, t).unwrap();
        }
        sink.tick(t).unwrap();
        t += 1000;
    }
    sink.finish().unwrap();
    let stats = *sink.stats();
    let frames = dev.stats().frames;
    (sink.into_inner().sent, stats, frames)
}

fn monitor(chunks: &[Chunk]) -> simucap_transport::Summary {
    let mut m = Monitor::new(None);
    for c in chunks {
        m.push(c);
    }
    m.summary()
}

#[test]
fn recording_then_replay_reproduces_the_live_statistics_exactly() {
    let cfg = FaultConfig {
        drop: 0.05,
        corrupt: 0.05,
        duplicate: 0.05,
        reorder: 0.05,
        seed: 9,
        ..Default::default()
    };
    let (chunks, faults, _) = faulty_session(cfg, 5);
    let live = monitor(&chunks);
    assert!(live.stream.crc_errors + live.stream.cobs_errors > 0);
    assert!(live.stream.lost > 0 && live.stream.duplicates > 0 && live.stream.reordered > 0);
    // A duplicated frame that was also corrupted (or reordered) is counted as that instead.
    assert!(
        live.stream.duplicates <= faults.duplicated && live.stream.duplicates > 0,
        "{faults:?}"
    );

    let mut w = RecordingWriter::new(Vec::new(), &RecordingHeader::new(1, "source=test")).unwrap();
    for c in &chunks {
        w.push_chunk(c, 0).unwrap();
    }
    let file = w.finish().unwrap();
    let mut replay = ReplaySource::new(&file[..]).unwrap();
    let clock = ManualClock::default();
    let mut m = Monitor::new(None);
    while let Poll::Data(c) = replay.poll(&clock, Duration::ZERO).unwrap() {
        m.push(&c);
    }
    let replayed = m.summary();
    assert_eq!(replayed.stream, live.stream);
    assert_eq!(replayed.frames, live.frames);
    assert_eq!(replayed.rate_hz, live.rate_hz);
    assert!(replay.torn_tail().is_none());
    assert_eq!(
        RecordingReader::new(&file[..])
            .unwrap()
            .read_all()
            .unwrap()
            .len() as u64,
        replay.records()
    );
}

#[test]
fn drops_become_exactly_the_lost_count() {
    let (chunks, faults, sent) = faulty_session(
        FaultConfig {
            drop: 0.1,
            seed: 21,
            ..Default::default()
        },
        10,
    );
    let s = monitor(&chunks);
    // Dropped frames that are not the first (Hello) or at the very end show as lost sequence numbers.
    assert!(
        s.stream.lost <= faults.dropped && s.stream.lost + 2 >= faults.dropped,
        "{s:?} {faults:?}"
    );
    assert_eq!(s.frames_total, sent - faults.dropped);
    let n = sent as f64;
    assert!((faults.dropped as f64 - 0.1 * n).abs() < 5.0 * (n * 0.09).sqrt());
}

#[test]
fn udp_loopback_carries_a_session() {
    let mut host = UdpLink::bind("127.0.0.1:0").unwrap();
    let addr = host.local_addr().unwrap().to_string();
    let mut link = UdpLink::connect(&addr).unwrap();
    let mut dev = SimDevice::new(DemoModel::default(), 200).unwrap();
    dev.power_on(0);
    let clock = ManualClock::default();
    let mut m = Monitor::new(None);
    for step in 0..=100u64 {
        let t = step * 10_000; // 1 s of device time in 10 ms steps
        let mut frames = Vec::new();
        dev.poll(t, |f| frames.push(f.to_vec())).unwrap();
        for f in frames {
            link.send(&f, t).unwrap();
        }
        while let Poll::Data(c) = host.poll(&clock, Duration::from_millis(1)).unwrap() {
            m.push(&c);
        }
    }
    while let Poll::Data(c) = host.poll(&clock, Duration::from_millis(50)).unwrap() {
        m.push(&c);
    }
    let s = m.summary();
    assert_eq!(s.frames, dev.stats().samples);
    assert_eq!(s.stream.errors(), 0);
    assert_eq!(s.stream.lost, 0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn fault_injection_is_deterministic_and_accounts_for_every_frame(
        seed in any::<u64>(),
        drop in 0.0..=1.0f64,
        corrupt in 0.0..=1.0f64,
        duplicate in 0.0..=1.0f64,
        reorder in 0.0..=1.0f64,
        lens in proptest::collection::vec(1usize..40, 1..200),
    ) {
        let cfg = FaultConfig { drop, corrupt, duplicate, reorder, seed, ..Default::default() };
        let frames: Vec<Vec<u8>> = lens
            .iter()
            .enumerate()
            .map(|(i, &n)| { let mut f: Vec<u8> = (0..n).map(|k| 1 + ((i * 7 + k) % 255) as u8).collect(); f.push(0); f })
            .collect();
        let run = || {
            let mut f = FaultInjector::new(cfg).unwrap();
            let mut out = Vec::new();
            for (i, fr) in frames.iter().enumerate() {
                f.push(fr, i as u64);
                while let Some((_, b)) = f.pop_ready(i as u64) { out.push(b); }
            }
            out.extend(f.drain().into_iter().map(|(_, b)| b));
            (out, *f.stats())
        };
        let (a, sa) = run();
        let (b, sb) = run();
        prop_assert_eq!(&a, &b);
        prop_assert_eq!(sa, sb);
        prop_assert_eq!(sa.frames_in, frames.len() as u64);
        prop_assert_eq!(a.len() as u64, sa.frames_in - sa.dropped + sa.duplicated);
        prop_assert_eq!(sa.frames_out, a.len() as u64);
        // Every output is an input frame, or one with exactly one bit flipped, still one frame.
        for o in &a {
            prop_assert_eq!(o.iter().filter(|&&x| x == 0).count(), 1);
            prop_assert!(frames.iter().any(|f| f.len() == o.len()
                && f.iter().zip(o).map(|(x, y)| (x ^ y).count_ones()).sum::<u32>() <= 1));
        }
    }
}
