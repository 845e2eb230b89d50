//! The streaming decoder (SPEC §5.1, §8, §10): resynchronisation, sequence accounting, oversize,
//! empty frames, chunking.
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

#[path = "support/vectors.rs"]
mod vectors;

use simucap_wire::*;
use vectors::{raw_custom, stream, Lcg};

fn enc(seq: u16, m: &Message) -> Vec<u8> {
    let mut out = [0u8; MAX_ENCODED_LEN];
    let n = encode_frame(seq, m, &mut out).unwrap();
    out[..n].to_vec()
}

#[derive(Debug, PartialEq)]
enum Ev {
    F(u16, SeqOrder),
    D(u16),
    E(Error),
}

fn run(dec: &mut StreamDecoder, bytes: &[u8]) -> Vec<Ev> {
    let mut v = Vec::new();
    dec.push(bytes, |e| {
        v.push(match e {
            Event::Frame { seq, order, .. } => Ev::F(seq, order),
            Event::Duplicate { seq } => Ev::D(seq),
            Event::Error(e) => Ev::E(e),
            _ => unreachable!(),
        })
    });
    v
}

#[test]
fn sequence_accounting() {
    let mut d = StreamDecoder::new();
    let mut s = Vec::new();
    for seq in [10u16, 11, 14, 14, 12, 15, 30000, 60000, 65535, 0, 1, 40000] {
        s.extend(enc(seq, &Message::Start));
    }
    let ev = run(&mut d, &s);
    use SeqOrder::*;
    assert_eq!(
        ev,
        vec![
            Ev::F(10, First),
            Ev::F(11, InOrder),
            Ev::F(14, Gap { lost: 2 }),
            Ev::D(14),
            Ev::F(12, Reordered),
            Ev::F(15, InOrder),
            Ev::F(30000, Gap { lost: 30000 - 16 }),
            Ev::F(60000, Gap { lost: 29999 }),
            Ev::F(65535, Gap { lost: 5534 }),
            Ev::F(0, InOrder),
            Ev::F(1, InOrder),
            // d = 39998 >= 32768: treated as late, not as 39998 lost frames.
            Ev::F(40000, Reordered),
        ]
    );
    let st = d.stats();
    assert_eq!(
        (
            st.frames,
            st.gap_events,
            st.lost,
            st.duplicates,
            st.reordered
        ),
        (11, 4, 2 + 29984 + 29999 + 5534, 1, 2)
    );
    assert_eq!(st.bytes, s.len() as u64);
}

#[test]
fn hello_restarts_sequence_accounting() {
    let mut d = StreamDecoder::new();
    let mut s = enc(500, &Message::Start);
    s.extend(enc(0, &Message::Hello(vectors::hello6())));
    s.extend(enc(1, &Message::Start));
    let ev = run(&mut d, &s);
    assert_eq!(
        ev,
        vec![
            Ev::F(500, SeqOrder::First),
            Ev::F(0, SeqOrder::First),
            Ev::F(1, SeqOrder::InOrder)
        ]
    );
    assert_eq!(d.stats().reordered, 0);
}

#[test]
fn resynchronises_after_garbage_and_counts_errors() {
    let mut d = StreamDecoder::new();
    let good = enc(1, &Message::Ping { host_time_us: 5 });
    let mut s = vec![0x13, 0x37, 0x42]; // garbage without delimiter, then a frame
    s.extend(&good);
    s.extend([0, 0, 0]); // empty frames
    let mut bad = vectors::raw_frame(2, &Message::Ping { host_time_us: 6 });
    bad[5] ^= 1;
    s.extend(stream(&bad));
    s.extend(enc(3, &Message::Stop));
    s.extend(stream(&raw_custom(1, 0x42, 4, &[1, 2])));
    let ev = run(&mut d, &s);
    // Garbage glued to the first frame makes it one bad frame (COBS or CRC), then recovery.
    assert_eq!(ev.len(), 4, "{ev:?}");
    assert!(matches!(
        ev[0],
        Ev::E(Error::Cobs) | Ev::E(Error::Crc) | Ev::E(Error::ShortFrame)
    ));
    assert_eq!(ev[1], Ev::E(Error::Crc));
    assert_eq!(ev[2], Ev::F(3, SeqOrder::First));
    assert_eq!(ev[3], Ev::F(4, SeqOrder::InOrder));
    let st = d.stats();
    assert_eq!(st.empty_frames, 3);
    assert_eq!(st.unknown_types, 1);
    assert_eq!(st.frames, 2);
    assert_eq!(st.errors(), 2);
}

#[test]
fn oversize_reported_once_then_recovers() {
    let mut d = StreamDecoder::new();
    let junk = vec![0x55u8; 5000];
    let mut ev = Vec::new();
    for c in junk.chunks(7) {
        ev.extend(run(&mut d, c));
    }
    assert_eq!(ev, vec![Ev::E(Error::Oversize)]);
    let mut s = vec![0u8];
    s.extend(enc(9, &Message::GetInfo));
    assert_eq!(run(&mut d, &s), vec![Ev::F(9, SeqOrder::First)]);
    assert_eq!(d.stats().oversize, 1);
    // Exactly at the limits: a 512-byte frame passes, in one chunk and split.
    let big = raw_custom(1, 0x20, 10, &[0x11; MAX_PAYLOAD]);
    let s = stream(&big);
    assert!(s.len() >= MAX_ENCODED_LEN - 4 && s.len() <= MAX_ENCODED_LEN);
    assert_eq!(run(&mut d, &s), vec![Ev::F(10, SeqOrder::InOrder)]);
    let (a, b) = s.split_at(300);
    let mut ev = run(&mut d, a);
    ev.extend(run(&mut d, b));
    assert_eq!(ev, vec![Ev::D(10)]);
    let over = stream(&raw_custom(1, 0x20, 11, &[0x11; MAX_PAYLOAD + 1]));
    let (a, b) = over.split_at(100);
    let mut ev = run(&mut d, a);
    ev.extend(run(&mut d, b));
    assert_eq!(ev, vec![Ev::E(Error::Oversize)]);
}

#[test]
fn feed_returns_rest_and_push_summarises() {
    let mut d = StreamDecoder::new();
    let mut s = enc(1, &Message::Start);
    let first = s.len();
    s.extend(enc(2, &Message::Stop));
    let (ev, rest) = d.feed(&s);
    assert!(matches!(
        ev,
        Some(Event::Frame {
            seq: 1,
            message: Message::Start,
            raw_len: 8,
            ..
        })
    ));
    assert_eq!(rest.len(), s.len() - first);
    let (ev, rest) = d.feed(&rest[..2]);
    assert!(ev.is_none() && rest.is_empty());
    let mut d = StreamDecoder::new();
    let mut bad = s.clone();
    bad.extend([7, 7, 0]);
    let sum = d.push(&bad, |_| {});
    assert_eq!(
        sum,
        PushSummary {
            frames: 2,
            errors: 1,
            duplicates: 0
        }
    );
    d.reset();
    assert_eq!(*d.stats(), StreamStats::default());
}

#[test]
fn chunking_does_not_change_frames() {
    let mut rng = Lcg(3);
    let mut s = Vec::new();
    for i in 0..50u16 {
        s.extend(enc(
            i,
            &Message::Sample(vectors::sample(
                &mut rng,
                i as u64 * 10_000,
                6,
                fields::ORIENTATION | fields::FREE_ACC,
            )),
        ));
    }
    let mut whole = StreamDecoder::new();
    let mut a = Vec::new();
    whole.push(&s, |e| {
        if let Event::Frame { message, .. } = e {
            a.push(*message)
        }
    });
    for step in [1, 2, 3, 63, 64, 100, 515, 516, 517] {
        let mut d = StreamDecoder::new();
        let mut b = Vec::new();
        for c in s.chunks(step) {
            d.push(c, |e| {
                if let Event::Frame { message, .. } = e {
                    b.push(*message)
                }
            });
        }
        assert_eq!(a, b, "chunk size {step}");
        assert_eq!(d.stats(), whole.stats());
    }
    assert_eq!(a.len(), 50);
}
