//! Unit tests of the building blocks: CRC-32C (SPEC §4.3), COBS (§5.1), quantisation (§7),
//! packet views (§6), HID (§5.3), encode/decode of single frames (§4).
#![allow(clippy::unwrap_used)] // tests, examples and benches may unwrap (workspace rule)

use proptest::prelude::*;
use simucap_wire::frame::FramePacket;
use simucap_wire::*;

#[test]
fn crc32c_check_value() {
    assert_eq!(crc::crc32c(b"123456789"), 0xE306_9283);
    assert_eq!(crc::crc32c(b"123456789"), crc::CHECK);
    assert_eq!(crc::crc32c(b""), 0);
    let mut c = crc::Crc32c::new();
    c.update(b"1234");
    c.update(b"56789");
    assert_eq!(c.finish(), 0xE306_9283);
}

#[test]
fn cobs_known_encodings() {
    // Examples from Cheshire & Baker / Wikipedia's COBS article.
    let cases: &[(&[u8], &[u8])] = &[
        (&[], &[0x01]),
        (&[0x00], &[0x01, 0x01]),
        (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
        (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
        (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
        (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
    ];
    for (raw, enc) in cases {
        let mut out = [0u8; 16];
        let n = cobs::encode(raw, &mut out).unwrap();
        assert_eq!(&out[..n], *enc, "encode {raw:02x?}");
        let mut dec = [0u8; 16];
        let m = cobs::decode(enc, &mut dec).unwrap();
        assert_eq!(&dec[..m], *raw);
    }
    // 254 non-zero bytes: FF + 254 bytes, no trailing 01 (canonical form, SPEC §5.1).
    let run: Vec<u8> = (1..=254).map(|i| i as u8).collect();
    let mut out = [0u8; 300];
    let n = cobs::encode(&run, &mut out).unwrap();
    assert_eq!(n, 255);
    assert_eq!(out[0], 0xFF);
    // The non-canonical form with a trailing 01 decodes to the same bytes.
    let mut nc = out[..n].to_vec();
    nc.push(0x01);
    let mut dec = [0u8; 300];
    assert_eq!(cobs::decode(&nc, &mut dec).unwrap(), 254);
    assert_eq!(&dec[..254], &run[..]);
    // Worst case for MAX_FRAME_LEN.
    let big = [0x55u8; MAX_FRAME_LEN];
    let mut out = [0u8; MAX_ENCODED_LEN];
    assert_eq!(cobs::encode(&big, &mut out).unwrap(), MAX_ENCODED_LEN - 1);
    assert_eq!(
        cobs::encode(&big, &mut out[..MAX_ENCODED_LEN - 2]),
        Err(Error::BufferTooSmall)
    );
}

#[test]
fn cobs_rejects_bad_input() {
    let mut d = [0u8; 16];
    assert_eq!(cobs::decode(&[0x05, 1, 2], &mut d), Err(Error::Cobs));
    assert_eq!(cobs::decode(&[0x02, 0x00], &mut d), Err(Error::Cobs));
    assert_eq!(cobs::decode(&[0x00], &mut d), Err(Error::Cobs));
    let mut b = [0x05, 1, 2];
    assert_eq!(cobs::decode_in_place(&mut b), Err(Error::Cobs));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn crc_matches_crc_crate(data in proptest::collection::vec(any::<u8>(), 0..600)) {
        let reference = ::crc::Crc::<u32>::new(&::crc::CRC_32_ISCSI);
        prop_assert_eq!(crc::crc32c(&data), reference.checksum(&data));
    }

    #[test]
    fn cobs_matches_cobs_crate_and_round_trips(data in proptest::collection::vec(prop_oneof![Just(0u8), any::<u8>(), 1u8..=255], 0..700)) {
        let mut ours = vec![0u8; cobs::max_encoded_len(data.len())];
        let n = cobs::encode(&data, &mut ours).unwrap();
        prop_assert!(n <= cobs::max_encoded_len(data.len()));
        prop_assert!(!ours[..n].contains(&0));
        let mut theirs = vec![0u8; ::cobs::max_encoding_length(data.len()) + 1];
        let m = ::cobs::encode(&data, &mut theirs);
        // The `cobs` crate encodes empty input as nothing; COBS proper (and SPEC §5.1) as `01`.
        // Frames are never empty (>= 8 bytes), so this difference never reaches the wire.
        if !data.is_empty() {
            prop_assert_eq!(&ours[..n], &theirs[..m]);
        } else {
            prop_assert_eq!((&ours[..n], m), (&[1u8][..], 0));
        }
        let mut back = vec![0u8; data.len() + 1];
        let k = cobs::decode(&ours[..n], &mut back).unwrap();
        prop_assert_eq!(&back[..k], &data[..]);
        let mut inplace = ours[..n].to_vec();
        let k = cobs::decode_in_place(&mut inplace).unwrap();
        prop_assert_eq!(&inplace[..k], &data[..]);
    }

    #[test]
    fn quantize_matches_reference_rule(x in prop_oneof![any::<f32>(), -70000.0f32..70000.0, -3.0f32..3.0], e in 0u8..=15) {
        // Reference in f64: round half away from zero, clamp (SPEC §7.1).
        let got = quantize(x, e);
        if !x.is_finite() {
            prop_assert_eq!(got, None);
        } else {
            let y = (x * (1u32 << e) as f32) as f64;
            let r = y.round().clamp(-32768.0, 32767.0) as i16;
            prop_assert_eq!(got, Some(r));
            // Dequantised value is within half an LSB unless clamped.
            let lsb = 1.0 / (1u32 << e) as f64;
            let back = dequantize(r, e) as f64;
            if y.abs() < 32767.0 {
                prop_assert!((back - x as f64).abs() <= lsb / 2.0 + 1e-12);
            }
        }
    }
}

#[test]
fn quantize_edges() {
    assert_eq!(quantize(0.5, 0), Some(1));
    assert_eq!(quantize(-0.5, 0), Some(-1));
    assert_eq!(quantize(0.49999997, 0), Some(0));
    assert_eq!(quantize(1.0, 14), Some(16384));
    assert_eq!(quantize(-2.0, 14), Some(-32768));
    assert_eq!(quantize(2.0, 14), Some(32767));
    assert_eq!(quantize(f32::MAX, 15), Some(32767));
    assert_eq!(quantize(f32::MIN, 15), Some(-32768));
    assert_eq!(quantize(f32::NAN, 3), None);
    assert_eq!(quantize(f32::NEG_INFINITY, 3), None);
    assert_eq!(dequantize(-32768, 15), -1.0);
}

#[test]
fn encode_decode_every_message() {
    let mut h = HelloRepr {
        sensor_count: 6,
        sample_rate_hz: 100,
        ..HelloRepr::default()
    };
    h.set_name(b"dev");
    let mut s = SampleRepr::new(123, 6, fields::ALL);
    s.sensors[0].orientation = [1.0, 0.0, 0.0, 0.0];
    s.sensors[0].valid = fields::ALL;
    let msgs = [
        Message::Hello(h),
        Message::Sample(s),
        Message::Status(StatusRepr {
            sensor_count: 2,
            ..StatusRepr::default()
        }),
        Message::Ack(AckRepr {
            cmd_type: 0x80,
            cmd_seq: 9,
            result: AckResult::Busy,
        }),
        Message::Pong(PongRepr {
            host_time_us: 1,
            device_time_us: 2,
        }),
        Message::Start,
        Message::Stop,
        Message::SetRate { rate_hz: 60 },
        Message::HeadingReset { sensor_mask: 0b101 },
        Message::Ping { host_time_us: 77 },
        Message::GetInfo,
    ];
    for (i, m) in msgs.iter().enumerate() {
        let mut out = [0u8; MAX_ENCODED_LEN];
        let n = encode_frame(i as u16, m, &mut out).unwrap();
        assert_eq!(out[n - 1], 0);
        assert!(!out[..n - 1].contains(&0));
        let mut raw = [0u8; MAX_FRAME_LEN];
        let k = cobs::decode(&out[..n - 1], &mut raw).unwrap();
        let (seq, back) = decode_frame(&raw[..k]).unwrap();
        assert_eq!(seq, i as u16);
        assert_eq!(&back, m);
        assert_eq!(payload_len(k), m.buffer_len());
    }
}

#[test]
fn encoder_rejects_what_the_decoder_would() {
    let mut out = [0u8; MAX_ENCODED_LEN];
    let s = SampleRepr::new(0, 16, fields::ALL); // 14 + 16*33 = 542 > 504
    assert_eq!(
        encode_frame(0, &Message::Sample(s), &mut out),
        Err(Error::Oversize)
    );
    let s = SampleRepr::new(0, 0, fields::ALL);
    assert_eq!(
        encode_frame(0, &Message::Sample(s), &mut out),
        Err(Error::InvalidField)
    );
    let mut s = SampleRepr::new(0, 1, fields::ALL);
    s.gyro_exp = 16;
    assert_eq!(
        encode_frame(0, &Message::Sample(s), &mut out),
        Err(Error::InvalidField)
    );
    assert_eq!(
        encode_frame(0, &Message::SetRate { rate_hz: 0 }, &mut out),
        Err(Error::InvalidField)
    );
    assert_eq!(
        encode_frame(0, &Message::Unknown { msg_type: 9 }, &mut out),
        Err(Error::InvalidField)
    );
    assert_eq!(
        encode_frame(0, &Message::Start, &mut out[..5]),
        Err(Error::BufferTooSmall)
    );
    let h = HelloRepr {
        sensor_count: 17,
        ..HelloRepr::default()
    };
    assert_eq!(
        encode_frame(0, &Message::Hello(h), &mut out),
        Err(Error::InvalidField)
    );
    let st = StatusRepr {
        battery_pct: 150,
        ..StatusRepr::default()
    };
    assert_eq!(
        encode_frame(0, &Message::Status(st), &mut out),
        Err(Error::InvalidField)
    );
}

#[test]
fn decode_frame_check_order() {
    assert_eq!(decode_frame(&[1, 2, 3]), Err(Error::ShortFrame));
    assert_eq!(decode_frame(&[0u8; 513]), Err(Error::Oversize));
    assert_eq!(decode_frame(&[1, 0x80, 0, 0, 0, 0, 0, 0]), Err(Error::Crc));
    let mut f = [2u8, 0x80, 0, 0, 0, 0, 0, 0];
    let c = crc::crc32c(&f[..4]);
    f[4..].copy_from_slice(&c.to_le_bytes());
    assert_eq!(decode_frame(&f), Err(Error::UnsupportedVersion));
    f[0] = 1;
    let c = crc::crc32c(&f[..4]);
    f[4..].copy_from_slice(&c.to_le_bytes());
    assert_eq!(decode_frame(&f), Ok((0, Message::Start)));
}

#[test]
fn packet_accessors_never_panic_unchecked() {
    // Views over buffers of every short length: accessors return zeros, check_len reports.
    let full = [0xFFu8; 600];
    for n in 0..600 {
        let b = &full[..n];
        let s = SamplePacket::new_unchecked(b);
        let _ = (
            s.timestamp_us(),
            s.sensor_count(),
            s.fields(),
            s.exps(),
            s.check_len(),
        );
        for i in 0..20 {
            let _ = (
                s.valid(i),
                s.orientation_raw(i),
                s.vector_raw(i, fields::MAG),
            );
        }
        let h = HelloPacket::new_unchecked(b);
        let _ = (h.device_id(), h.name(), h.site(3), h.check_len());
        let st = StatusPacket::new_unchecked(b);
        let _ = (st.dropped_samples(), st.sensor_error(15), st.check_len());
        let a = AckPacket::new_unchecked(b);
        let _ = (a.cmd_seq(), a.check_len());
        let p = PongPacket::new_unchecked(b);
        let _ = (p.device_time_us(), p.check_len());
        let f = FramePacket::new_unchecked(b);
        let _ = (
            f.seq(),
            f.payload(),
            f.crc(),
            f.computed_crc(),
            f.check_len(),
        );
    }
}

#[test]
fn sample_packet_view_matches_repr() {
    let mut s = SampleRepr::new(42, 2, fields::ORIENTATION | fields::GYRO);
    s.sensors[1].orientation = [0.5, -0.5, 0.25, 1.0];
    s.sensors[1].gyro = [1.0, -2.0, 0.001];
    s.sensors[1].valid = fields::GYRO;
    let mut buf = [0u8; 128];
    let n = s.emit(&mut buf).unwrap();
    assert_eq!(n, s.buffer_len());
    let p = SamplePacket::new_checked(&buf[..n]).unwrap();
    assert_eq!(p.orientation_raw(1), [8192, -8192, 4096, 16384]);
    assert_eq!(p.vector_raw(1, fields::GYRO), [1024, -2048, 1]);
    assert_eq!(p.vector_raw(1, fields::MAG), [0, 0, 0]);
    assert_eq!(p.valid(1), fields::GYRO);
    assert_eq!(
        SamplePacket::new_checked(&buf[..n - 1]).err(),
        Some(Error::Truncated)
    );
}

#[test]
fn hid_wrap_unwrap() {
    let data: Vec<u8> = (0..200).map(|i| (i % 251) as u8 + 1).collect();
    let mut reports = Vec::new();
    hid::wrap(&data, |r| reports.push(*r));
    assert_eq!(reports.len(), hid::report_count(data.len()));
    assert_eq!(reports.len(), 4);
    assert_eq!(reports[3][0], (200 - 3 * 63) as u8);
    let mut back = Vec::new();
    for r in &reports {
        back.extend_from_slice(hid::unwrap(r).unwrap());
    }
    assert_eq!(back, data);
    assert_eq!(hid::unwrap(&[0u8; 64]), Err(Error::HidReport));
    let mut r = [0u8; 64];
    r[0] = 64;
    assert_eq!(hid::unwrap(&r), Err(Error::HidReport));
    assert_eq!(hid::unwrap(&[5, 1, 2]), Err(Error::HidReport));
    assert_eq!(hid::unwrap(&[]), Err(Error::HidReport));
}

#[test]
fn error_display_and_tokens() {
    assert_eq!(Error::Crc.token(), "crc");
    assert_eq!(format!("{}", Error::Crc), "CRC-32C mismatch");
}
