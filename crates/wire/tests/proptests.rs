//! Property tests (proptest; a few seconds in CI): random bytes never panic, chunking never
//! changes the decoded frames, every single-bit flip of a vector is caught (CRC or framing), and
//! encode → decode of random Reprs is the identity after quantisation (SPEC §7.1).
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

#[path = "support/vectors.rs"]
mod vectors;

use proptest::prelude::*;
use simucap_wire::*;

fn decode_all(bytes: &[u8], chunks: &[usize]) -> (Vec<(u16, Message)>, StreamStats) {
    let mut d = StreamDecoder::new();
    let mut v = Vec::new();
    let mut rest = bytes;
    let mut i = 0;
    while !rest.is_empty() {
        let n = chunks
            .get(i % chunks.len().max(1))
            .copied()
            .unwrap_or(rest.len())
            .clamp(1, rest.len());
        let (c, r) = rest.split_at(n);
        d.push(c, |e| {
            if let Event::Frame { seq, message, .. } = e {
                v.push((seq, *message))
            }
        });
        rest = r;
        i += 1;
    }
    (v, *d.stats())
}

fn arb_f32(range: f32) -> impl Strategy<Value = f32> {
    prop_oneof![8 => -range..range, 1 => any::<f32>(), 1 => Just(f32::NAN)]
}

prop_compose! {
    fn arb_sensor()(valid in 0u8..32, error in any::<bool>(),
        o in proptest::array::uniform4(arb_f32(2.5)), a in proptest::array::uniform3(arb_f32(80.0)),
        r in proptest::array::uniform3(arb_f32(200.0)), g in proptest::array::uniform3(arb_f32(40.0)),
        m in proptest::array::uniform3(arb_f32(3000.0))) -> SensorSample {
        SensorSample { valid, error, orientation: o, free_acc: a, raw_acc: r, gyro: g, mag: m }
    }
}

prop_compose! {
    fn arb_sample()(n in 1u8..=16, flds in 0u8..32, ts in any::<u64>(), exps in proptest::array::uniform4(0u8..=15),
        sensors in proptest::collection::vec(arb_sensor(), 16)) -> SampleRepr {
        let mut s = SampleRepr::new(ts, n, flds);
        s.acc_exp = exps[0]; s.raw_acc_exp = exps[1]; s.gyro_exp = exps[2]; s.mag_exp = exps[3];
        s.sensors.copy_from_slice(&sensors);
        s
    }
}

/// What a decoder must give back for `s`: quantised values, masked valid bits, zeroed absent fields.
fn expected(s: &SampleRepr) -> SampleRepr {
    let mut e = *s;
    let f = s.fields;
    let qd = |x: f32, exp: u8| dequantize(quantize(x, exp).unwrap_or(0), exp);
    for (i, x) in e.sensors.iter_mut().enumerate() {
        if i >= s.sensor_count as usize {
            *x = SensorSample::default();
            continue;
        }
        let mut valid = x.valid & f;
        let mut field = |bit: u8, xs: &mut [f32], exp: u8| {
            if f & bit == 0 {
                xs.iter_mut().for_each(|v| *v = 0.0);
                return;
            }
            if xs.iter().any(|v| !v.is_finite()) {
                valid &= !bit;
            }
            xs.iter_mut().for_each(|v| *v = qd(*v, exp));
        };
        field(fields::ORIENTATION, &mut x.orientation, 14);
        field(fields::FREE_ACC, &mut x.free_acc, s.acc_exp);
        field(fields::RAW_ACC, &mut x.raw_acc, s.raw_acc_exp);
        field(fields::GYRO, &mut x.gyro, s.gyro_exp);
        field(fields::MAG, &mut x.mag, s.mag_exp);
        x.valid = valid;
    }
    e
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..3000),
                                chunks in proptest::collection::vec(1usize..700, 1..8)) {
        let (_, st) = decode_all(&bytes, &chunks);
        prop_assert_eq!(st.bytes, bytes.len() as u64);
        // And single-frame decoding of the same bytes.
        let _ = decode_frame(&bytes);
    }

    #[test]
    fn random_zero_sparse_bytes_never_panic(bytes in proptest::collection::vec(prop_oneof![4 => any::<u8>(), 1 => Just(0u8)], 0..3000)) {
        let _ = decode_all(&bytes, &[5, 100, 1]);
    }

    #[test]
    fn chunking_never_changes_frames(samples in proptest::collection::vec(arb_sample(), 1..6),
                                     garbage in proptest::collection::vec(any::<u8>(), 0..40),
                                     chunks in proptest::collection::vec(1usize..200, 1..10)) {
        let mut s = garbage.clone();
        s.push(0);
        let mut n_ok = 0;
        for (i, smp) in samples.iter().enumerate() {
            let mut out = [0u8; MAX_ENCODED_LEN];
            if let Ok(n) = encode_frame(i as u16, &Message::Sample(*smp), &mut out) {
                s.extend_from_slice(&out[..n]);
                n_ok += 1;
            }
        }
        let (whole, st_whole) = decode_all(&s, &[s.len()]);
        let (split, st_split) = decode_all(&s, &chunks);
        prop_assert!(whole.len() >= n_ok);
        prop_assert_eq!(&whole, &split);
        prop_assert_eq!(st_whole, st_split);
    }

    #[test]
    fn sample_round_trip_after_quantisation(s in arb_sample(), seq in any::<u16>()) {
        let mut out = [0u8; MAX_ENCODED_LEN];
        match encode_frame(seq, &Message::Sample(s), &mut out) {
            Ok(n) => {
                let mut d = StreamDecoder::new();
                let mut got = None;
                d.push(&out[..n], |e| if let Event::Frame { seq, message: Message::Sample(m), .. } = e { got = Some((seq, *m)) });
                let (gseq, m) = got.expect("decoded");
                prop_assert_eq!(gseq, seq);
                prop_assert_eq!(m, expected(&s));
                // Re-encoding the decoded value is byte-identical (canonical).
                let mut again = [0u8; MAX_ENCODED_LEN];
                let k = encode_frame(seq, &Message::Sample(m), &mut again).unwrap();
                prop_assert_eq!(&out[..n], &again[..k]);
            }
            Err(e) => {
                prop_assert_eq!(e, Error::Oversize);
                prop_assert!(s.buffer_len() > MAX_PAYLOAD);
            }
        }
    }

    #[test]
    fn hello_and_status_round_trip(n in 1u8..=16, name in proptest::collection::vec(any::<u8>(), 0..=32),
                                   sites in proptest::array::uniform16(0u8..7), id in any::<u64>(), rate in any::<u16>(),
                                   caps in any::<u16>(), wf in 0u8..3, pct in prop_oneof![0u8..=100, Just(255u8)],
                                   errs in proptest::array::uniform16(any::<u8>()), sc in 0u8..=16, dropped in any::<u32>(),
                                   temp in any::<i16>(), mv in any::<u16>()) {
        let mut h = HelloRepr { device_id: id, sample_rate_hz: rate, capabilities: caps,
            world_frame: WorldFrame::from_u8(wf).unwrap(), sensor_count: n, ..HelloRepr::default() };
        for i in 0..n as usize { h.sites[i] = BodySite::from_u8(sites[i]); }
        h.set_name(&name);
        let mut st = StatusRepr { battery_pct: pct, battery_mv: mv, temperature_cdeg: temp, dropped_samples: dropped,
            sensor_count: sc, ..StatusRepr::default() };
        st.sensor_errors[..sc as usize].copy_from_slice(&errs[..sc as usize]);
        for m in [Message::Hello(h), Message::Status(st)] {
            let raw = vectors::raw_frame(7, &m);
            prop_assert_eq!(decode_frame(&raw), Ok((7, m)));
        }
    }
}

/// Every single-bit flip of every canonical vector is detected (CRC, COBS, framing) or, if it hits
/// a delimiter/code byte, splits the frame into pieces that fail; never a different good frame.
#[test]
fn every_bit_flip_of_every_vector_is_detected() {
    let mut flips = 0u64;
    for v in vectors::all()
        .iter()
        .filter(|v| v.expect == "ok" && v.transport == "stream")
    {
        let (orig, _) = decode_all(&v.bytes, &[v.bytes.len()]);
        assert_eq!(orig.len(), 1);
        for byte in 0..v.bytes.len() {
            for bit in 0..8 {
                let mut m = v.bytes.clone();
                m[byte] ^= 1 << bit;
                let (frames, st) = decode_all(&m, &[m.len()]);
                assert!(
                    frames.is_empty(),
                    "{}: flip at {byte}.{bit} accepted: {frames:?}",
                    v.name
                );
                assert!(
                    st.errors() >= 1 || st.empty_frames >= 1 || byte == v.bytes.len() - 1,
                    "{}: {byte}.{bit}",
                    v.name
                );
                flips += 1;
            }
        }
    }
    assert!(flips > 10_000);
}
