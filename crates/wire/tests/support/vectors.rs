//! The shared test vectors (firmware-protocol/vectors, contract in VECTORS.md): their definition,
//! the index rows, the JSON of decoded values, and the worked examples of SPEC §12.
//!
//! Included by `examples/gen_vectors.rs` (which writes the files) and by the tests (which check
//! that the committed files are exactly what this produces, and decode them).
#![allow(dead_code, clippy::unwrap_used)]

use serde_json::{json, Value};
use simucap_wire::frame::FramePacket;
use simucap_wire::{
    cobs, crc::crc32c, emit_frame, encode_frame, fields, hid, AckRepr, AckResult, BodySite, Error,
    Event, HelloRepr, Message, PongRepr, SampleRepr, SensorSample, StatusRepr, StreamDecoder,
    WorldFrame, MAX_FRAME_LEN,
};

/// One vector.
pub struct Vector {
    pub name: String,
    pub transport: &'static str,
    pub bytes: Vec<u8>,
    pub expect: &'static str,
    pub reencode: bool,
    pub note: &'static str,
}

/// Index row values derived by decoding.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub expect: String,
    pub msg_type: Option<u8>,
    pub seq: Option<u16>,
    pub payload_len: Option<usize>,
    pub decoded: Option<Value>,
}

/// Raw (un-COBSed) frame of a message.
pub fn raw_frame(seq: u16, msg: &Message) -> Vec<u8> {
    let mut b = [0u8; MAX_FRAME_LEN];
    let n = emit_frame(seq, msg, &mut b).unwrap();
    b[..n].to_vec()
}

/// Raw frame from explicit header values and payload (for invalid / unknown frames).
pub fn raw_custom(version: u8, t: u8, seq: u16, payload: &[u8]) -> Vec<u8> {
    let mut v = vec![version, t];
    v.extend_from_slice(&seq.to_le_bytes());
    v.extend_from_slice(payload);
    let c = crc32c(&v);
    v.extend_from_slice(&c.to_le_bytes());
    v
}

/// COBS + delimiter.
pub fn stream(raw: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; cobs::max_encoded_len(raw.len()) + 1];
    let n = cobs::encode(raw, &mut out).unwrap();
    out.truncate(n);
    out.push(0);
    out
}

/// Wrap stream bytes into HID reports.
pub fn hid_wrap(s: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    hid::wrap(s, |r| out.extend_from_slice(r));
    out
}

/// Unwrap concatenated HID reports into stream bytes.
pub fn hid_unwrap(b: &[u8]) -> Result<Vec<u8>, Error> {
    let mut out = Vec::new();
    if !b.len().is_multiple_of(64) {
        return Err(Error::HidReport);
    }
    for r in b.chunks(64) {
        out.extend_from_slice(hid::unwrap(r)?);
    }
    Ok(out)
}

fn f(x: f32) -> Value {
    json!(x as f64)
}
fn fa(xs: &[f32]) -> Value {
    Value::Array(xs.iter().map(|&x| f(x)).collect())
}

/// JSON of every decoded field of a message.
pub fn message_json(m: &Message) -> Value {
    match m {
        Message::Hello(h) => json!({
            "kind": "hello", "proto_major": h.proto_major, "proto_minor": h.proto_minor,
            "fw_major": h.fw_major, "fw_minor": h.fw_minor, "fw_patch": h.fw_patch,
            "device_id": h.device_id, "sample_rate_hz": h.sample_rate_hz, "capabilities": h.capabilities,
            "world_frame": h.world_frame as u8, "sensor_count": h.sensor_count,
            "sites": h.sites().iter().map(|s| *s as u8).collect::<Vec<_>>(),
            "name_len": h.name_len, "name_hex": hex(h.name_bytes()),
            "name": String::from_utf8_lossy(h.name_bytes()),
        }),
        Message::Sample(s) => json!({
            "kind": "sample", "timestamp_us": s.timestamp_us, "sensor_count": s.sensor_count,
            "fields": s.fields, "acc_exp": s.acc_exp, "raw_acc_exp": s.raw_acc_exp,
            "gyro_exp": s.gyro_exp, "mag_exp": s.mag_exp,
            "sensors": s.sensors().iter().map(|x| json!({
                "valid": x.valid, "error": x.error, "orientation": fa(&x.orientation),
                "free_acc": fa(&x.free_acc), "raw_acc": fa(&x.raw_acc), "gyro": fa(&x.gyro), "mag": fa(&x.mag),
            })).collect::<Vec<_>>(),
        }),
        Message::Status(s) => json!({
            "kind": "status", "timestamp_us": s.timestamp_us, "battery_pct": s.battery_pct,
            "battery_mv": s.battery_mv, "temperature_cdeg": s.temperature_cdeg,
            "dropped_samples": s.dropped_samples, "sensor_count": s.sensor_count,
            "sensor_errors": &s.sensor_errors[..s.sensor_count as usize],
        }),
        Message::Ack(a) => {
            json!({"kind": "ack", "cmd_type": a.cmd_type, "cmd_seq": a.cmd_seq, "result": a.result as u8})
        }
        Message::Pong(p) => {
            json!({"kind": "pong", "host_time_us": p.host_time_us, "device_time_us": p.device_time_us})
        }
        Message::Start => json!({"kind": "start"}),
        Message::Stop => json!({"kind": "stop"}),
        Message::SetRate { rate_hz } => json!({"kind": "set_rate", "rate_hz": rate_hz}),
        Message::HeadingReset { sensor_mask } => {
            json!({"kind": "heading_reset", "sensor_mask": sensor_mask})
        }
        Message::Ping { host_time_us } => json!({"kind": "ping", "host_time_us": host_time_us}),
        Message::GetInfo => json!({"kind": "get_info"}),
        Message::Unknown { msg_type } => json!({"kind": "unknown", "msg_type": msg_type}),
        _ => json!({"kind": "?"}),
    }
}

pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Decode a vector's bytes the way a host does; returns the row and the decoded message.
pub fn decode_vector(transport: &str, bytes: &[u8]) -> (Row, Option<(u16, Message)>) {
    let s = if transport == "hid" {
        match hid_unwrap(bytes) {
            Ok(s) => s,
            Err(e) => panic!("bad hid vector: {e}"),
        }
    } else {
        bytes.to_vec()
    };
    let mut dec = StreamDecoder::new();
    let mut frames = Vec::new();
    let mut errors = Vec::new();
    dec.push(&s, |ev| match ev {
        Event::Frame {
            seq,
            message,
            raw_len,
            ..
        } => frames.push((seq, *message, raw_len)),
        Event::Error(e) => errors.push(e),
        Event::Duplicate { .. } => panic!("duplicate in a single-frame vector"),
        _ => panic!("unexpected event"),
    });
    assert_eq!(
        frames.len() + errors.len(),
        1,
        "vector must hold exactly one frame: {frames:?} {errors:?}"
    );
    // Header values, where the frame's CRC (and so its header) can be trusted.
    let header = |s: &[u8]| -> Option<(u8, u16, usize)> {
        let body = s.strip_suffix(&[0])?;
        let mut buf = vec![0u8; body.len()];
        let n = cobs::decode(body, &mut buf).ok()?;
        let p = FramePacket::new_checked(&buf[..n]).ok()?;
        (p.computed_crc() == p.crc()).then(|| (p.msg_type(), p.seq(), p.payload().len()))
    };
    if let Some((seq, m, raw_len)) = frames.first() {
        let expect = if matches!(m, Message::Unknown { .. }) {
            "unknown"
        } else {
            "ok"
        };
        let row = Row {
            expect: expect.into(),
            msg_type: Some(m.msg_type()),
            seq: Some(*seq),
            payload_len: Some(simucap_wire::payload_len(*raw_len)),
            decoded: Some(message_json(m)),
        };
        return (row, Some((*seq, *m)));
    }
    let e = errors[0];
    let h = match e {
        Error::UnsupportedVersion | Error::Truncated | Error::InvalidField => header(&s),
        _ => None,
    };
    let row = Row {
        expect: e.token().into(),
        msg_type: h.map(|h| h.0),
        seq: h.map(|h| h.1),
        payload_len: h.map(|h| h.2),
        decoded: None,
    };
    (row, None)
}

/// Deterministic pseudo-random numbers (a 64-bit LCG; Knuth MMIX constants).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }
    /// Uniform in [-a, a).
    pub fn sym(&mut self, a: f32) -> f32 {
        (self.next_f32() * 2.0 - 1.0) * a
    }
}

/// A plausible sensor reading (unit quaternion, accelerations, rates, field).
pub fn sensor(rng: &mut Lcg, valid: u8) -> SensorSample {
    let mut q = [rng.sym(1.0), rng.sym(1.0), rng.sym(1.0), rng.sym(1.0)];
    let n = q.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-3);
    for x in &mut q {
        *x /= n;
    }
    SensorSample {
        valid,
        error: false,
        orientation: q,
        free_acc: [rng.sym(8.0), rng.sym(8.0), rng.sym(8.0)],
        raw_acc: [rng.sym(3.0), 9.81 + rng.sym(3.0), rng.sym(3.0)],
        gyro: [rng.sym(6.0), rng.sym(6.0), rng.sym(6.0)],
        mag: [
            25.0 + rng.sym(10.0),
            -40.0 + rng.sym(10.0),
            5.0 + rng.sym(10.0),
        ],
    }
}

/// A sample message with `n` plausible sensors.
pub fn sample(rng: &mut Lcg, ts: u64, n: u8, flds: u8) -> SampleRepr {
    let mut s = SampleRepr::new(ts, n, flds);
    for i in 0..n as usize {
        s.sensors[i] = sensor(rng, flds);
    }
    s
}

pub const SITES6: [BodySite; 6] = [
    BodySite::Pelvis,
    BodySite::LeftLowerLeg,
    BodySite::RightLowerLeg,
    BodySite::Head,
    BodySite::LeftForearm,
    BodySite::RightForearm,
];

/// The Hello of a six-sensor simucap device.
pub fn hello6() -> HelloRepr {
    let mut h = HelloRepr {
        fw_major: 1,
        fw_minor: 2,
        fw_patch: 3,
        device_id: 0x0123_4567_89AB_CDEF,
        sample_rate_hz: 100,
        capabilities: 0x00FF,
        world_frame: WorldFrame::Simucap,
        sensor_count: 6,
        ..HelloRepr::default()
    };
    h.sites[..6].copy_from_slice(&SITES6);
    h.set_name(b"simucap-devkit");
    h
}

fn v(
    name: &str,
    transport: &'static str,
    bytes: Vec<u8>,
    expect: &'static str,
    reencode: bool,
    note: &'static str,
) -> Vector {
    Vector {
        name: format!("{name}.bin"),
        transport,
        bytes,
        expect,
        reencode,
        note,
    }
}

fn ok(name: &str, seq: u16, m: Message, note: &'static str) -> Vector {
    let mut out = [0u8; simucap_wire::MAX_ENCODED_LEN];
    let n = encode_frame(seq, &m, &mut out).unwrap();
    v(name, "stream", out[..n].to_vec(), "ok", true, note)
}

/// Every vector, in index order.
pub fn all() -> Vec<Vector> {
    use fields::*;
    let mut rng = Lcg(0x5EED_0001);
    let mut out = Vec::new();

    // --- Hello
    out.push(ok(
        "hello_6",
        0,
        Message::Hello(hello6()),
        "six SIMU-Cap sensors, 14-byte name",
    ));
    let mut h = HelloRepr {
        sensor_count: 1,
        ..HelloRepr::default()
    };
    h.sites[0] = BodySite::Pelvis;
    out.push(ok(
        "hello_1_noname",
        1,
        Message::Hello(h),
        "one sensor, name_len 0, all numbers zero",
    ));
    let mut h = hello6();
    h.sensor_count = 16;
    for i in 0..16 {
        h.sites[i] = BodySite::from_u8((i % 7) as u8);
    }
    h.set_name(b"0123456789abcdefghijklmnopqrstuv");
    h.fw_major = 255;
    h.fw_minor = 255;
    h.fw_patch = 65535;
    h.device_id = u64::MAX;
    h.sample_rate_hz = 65535;
    h.capabilities = 0xFFFF;
    h.world_frame = WorldFrame::Ned;
    out.push(ok(
        "hello_16_maxname",
        65535,
        Message::Hello(h),
        "16 sensors, 32-byte name, max values, NED",
    ));
    let mut h = hello6();
    h.world_frame = WorldFrame::Enu;
    h.set_name("Gerät ü".as_bytes());
    out.push(ok(
        "hello_enu_utf8",
        7,
        Message::Hello(h),
        "ENU world frame, non-ASCII UTF-8 name",
    ));

    // --- Sample
    out.push(ok(
        "sample_6_orient_freeacc",
        100,
        Message::Sample(sample(&mut rng, 1_000_000, 6, ORIENTATION | FREE_ACC)),
        "the normal stream: 6 sensors, orientation + free acc",
    ));
    out.push(ok(
        "sample_6_full",
        101,
        Message::Sample(sample(&mut rng, 1_010_000, 6, ALL)),
        "6 sensors, every field",
    ));
    out.push(ok(
        "sample_1_orient",
        102,
        Message::Sample(sample(&mut rng, 5, 1, ORIENTATION)),
        "1 sensor, orientation only",
    ));
    out.push(ok(
        "sample_16_imu",
        103,
        Message::Sample(sample(&mut rng, 2_000_000, 16, ALL & !MAG)),
        "16 sensors, all but mag (16 x full does not fit in 504 bytes)",
    ));
    out.push(ok(
        "sample_14_full",
        104,
        Message::Sample(sample(&mut rng, 3_000_000, 14, ALL)),
        "14 sensors x all fields: the largest full sample (476-byte payload)",
    ));
    out.push(ok(
        "sample_6_fields0",
        105,
        Message::Sample(sample(&mut rng, 4_000_000, 6, 0)),
        "fields = 0: valid bytes only (heartbeat)",
    ));
    out.push(ok(
        "sample_6_raw_only",
        106,
        Message::Sample(sample(&mut rng, 4_000_001, 6, RAW_ACC | GYRO | MAG)),
        "raw acc + gyro + mag, no fusion",
    ));
    let mut s = sample(&mut rng, u64::MAX, 2, ALL);
    s.acc_exp = 0;
    s.raw_acc_exp = 15;
    s.gyro_exp = 0;
    s.mag_exp = 15;
    s.sensors[0].orientation = [1.0, -1.0, 1.99997, -2.0];
    s.sensors[0].free_acc = [32767.0, -32768.0, 0.5];
    s.sensors[0].raw_acc = [0.9999695, -1.0, 1e-6];
    s.sensors[0].gyro = [-0.5, 1.5, -2.5];
    s.sensors[0].mag = [3e9, -3e9, 0.0];
    s.sensors[1].orientation = [5.0, -5.0, 0.0, 0.0];
    s.sensors[1].free_acc = [1e6, -1e6, -0.49];
    out.push(ok(
        "sample_edge_values",
        65535,
        Message::Sample(s),
        "exps 0 and 15, max timestamp, clamping, halves rounded away from zero",
    ));
    let mut s = sample(&mut rng, 7_000_000, 6, ORIENTATION | FREE_ACC);
    s.sensors[1].valid = 0;
    s.sensors[2].valid = ORIENTATION;
    s.sensors[3].error = true;
    s.sensors[4].valid = 0;
    s.sensors[4].error = true;
    out.push(ok(
        "sample_invalid_flags",
        200,
        Message::Sample(s),
        "sensors with valid bits cleared and error flags set",
    ));
    let mut s = sample(&mut rng, 7_010_000, 2, ORIENTATION | FREE_ACC);
    s.sensors[0].orientation[2] = f32::NAN;
    s.sensors[1].free_acc[0] = f32::INFINITY;
    out.push(ok(
        "sample_nan_input",
        201,
        Message::Sample(s),
        "NaN / inf inputs: encoded as 0 with the field's valid bit cleared",
    ));

    // --- Status
    let mut st = StatusRepr {
        timestamp_us: 10_000_000,
        battery_pct: 87,
        battery_mv: 3987,
        temperature_cdeg: 3125,
        dropped_samples: 3,
        sensor_count: 6,
        ..StatusRepr::default()
    };
    st.sensor_errors[2] = 0x04;
    st.sensor_errors[5] = 0x09;
    out.push(ok(
        "status_6",
        300,
        Message::Status(st),
        "battery, temperature, per-sensor error bits",
    ));
    out.push(ok(
        "status_unknown_0",
        301,
        Message::Status(StatusRepr::default()),
        "all unknown values, 0 sensors",
    ));
    let mut st = StatusRepr {
        timestamp_us: 1,
        battery_pct: 100,
        battery_mv: 65535,
        temperature_cdeg: 32767,
        dropped_samples: u32::MAX,
        sensor_count: 16,
        ..StatusRepr::default()
    };
    st.sensor_errors = [0xFF; 16];
    out.push(ok(
        "status_16_max",
        302,
        Message::Status(st),
        "max values, 16 sensors",
    ));

    // --- Ack, Pong
    for (name, r) in [
        ("ack_ok", AckResult::Ok),
        ("ack_unsupported", AckResult::Unsupported),
        ("ack_invalid_argument", AckResult::InvalidArgument),
        ("ack_busy", AckResult::Busy),
        ("ack_failed", AckResult::Failed),
    ] {
        out.push(ok(
            name,
            400 + r as u16,
            Message::Ack(AckRepr {
                cmd_type: 0x82,
                cmd_seq: 17,
                result: r,
            }),
            "Ack of a Set rate",
        ));
    }
    out.push(ok(
        "pong",
        500,
        Message::Pong(PongRepr {
            host_time_us: 1_700_000_000_000_000,
            device_time_us: 123_456_789,
        }),
        "answer to a Ping",
    ));

    // --- Host -> device commands
    out.push(ok("cmd_start", 0, Message::Start, "empty payload"));
    out.push(ok("cmd_stop", 1, Message::Stop, "empty payload"));
    out.push(ok(
        "cmd_set_rate_100",
        2,
        Message::SetRate { rate_hz: 100 },
        "100 Hz",
    ));
    out.push(ok(
        "cmd_set_rate_max",
        3,
        Message::SetRate { rate_hz: 65535 },
        "max rate value",
    ));
    out.push(ok(
        "cmd_heading_reset_all",
        4,
        Message::HeadingReset {
            sensor_mask: 0xFFFF,
        },
        "all sensors",
    ));
    out.push(ok(
        "cmd_heading_reset_none",
        5,
        Message::HeadingReset { sensor_mask: 0 },
        "mask 0 (no-op, acknowledged)",
    ));
    out.push(ok(
        "cmd_ping",
        6,
        Message::Ping {
            host_time_us: 1_700_000_000_000_000,
        },
        "host clock",
    ));
    out.push(ok("cmd_get_info", 7, Message::GetInfo, "empty payload"));

    // --- Forward compatibility: ok but not canonical
    let base = raw_frame(
        600,
        &Message::Sample(sample(&mut rng, 8_000_000, 6, ORIENTATION | FREE_ACC)),
    );
    let payload = &base[4..base.len() - 4];
    let mut p = payload.to_vec();
    p.extend_from_slice(&[0xAA, 0xBB, 0x00, 0xCC]);
    out.push(v(
        "sample_trailing_ext",
        "stream",
        stream(&raw_custom(1, 0x02, 600, &p)),
        "ok",
        false,
        "4 extension bytes after the last block: ignored",
    ));
    let hp = &raw_frame(601, &Message::Hello(hello6()));
    let mut p = hp[4..hp.len() - 4].to_vec();
    p.extend_from_slice(&[1, 2, 3]);
    out.push(v(
        "hello_trailing_ext",
        "stream",
        stream(&raw_custom(1, 0x01, 601, &p)),
        "ok",
        false,
        "3 extension bytes after the name",
    ));
    out.push(v(
        "cmd_start_trailing_ext",
        "stream",
        stream(&raw_custom(1, 0x80, 602, &[9, 9])),
        "ok",
        false,
        "Start with 2 extension bytes",
    ));
    let mut p = payload.to_vec();
    p[14] |= 0x60; // reserved valid bits 5-6 of sensor 0
    p[14 + 15] |= 0x1C; // valid bits of fields not carried (sensor 1)
    out.push(v(
        "sample_reserved_valid_bits",
        "stream",
        stream(&raw_custom(1, 0x02, 603, &p)),
        "ok",
        false,
        "reserved / absent-field valid bits set: ignored",
    ));
    let mut p = hp[4..hp.len() - 4].to_vec();
    p[20] = 7;
    p[21] = 200;
    out.push(v(
        "hello_reserved_site",
        "stream",
        stream(&raw_custom(1, 0x01, 604, &p)),
        "ok",
        false,
        "site codes 7 and 200 decode as other (0)",
    ));

    // --- Unknown types (skipped, not errors)
    out.push(v(
        "unknown_type_0x10",
        "stream",
        stream(&raw_custom(1, 0x10, 700, &[1, 2, 3, 4, 5])),
        "unknown",
        false,
        "future device->host type with a payload",
    ));
    out.push(v(
        "unknown_type_0x00",
        "stream",
        stream(&raw_custom(1, 0x00, 701, &[])),
        "unknown",
        false,
        "type 0, empty payload",
    ));
    out.push(v(
        "unknown_type_0xff",
        "stream",
        stream(&raw_custom(1, 0xFF, 702, &[0; 40])),
        "unknown",
        false,
        "future host->device type",
    ));

    // --- Corrupted frames
    let good = raw_frame(
        800,
        &Message::Sample(sample(&mut rng, 9_000_000, 6, ORIENTATION | FREE_ACC)),
    );
    let mut c = good.clone();
    c[20] ^= 0x10;
    out.push(v(
        "err_crc_payload_bit",
        "stream",
        stream(&c),
        "crc",
        false,
        "one payload bit flipped",
    ));
    let mut c = good.clone();
    c[1] ^= 0x01;
    out.push(v(
        "err_crc_header_bit",
        "stream",
        stream(&c),
        "crc",
        false,
        "one header (type) bit flipped",
    ));
    let mut c = good.clone();
    let l = c.len();
    c[l - 1] ^= 0x80;
    out.push(v(
        "err_crc_crc_bit",
        "stream",
        stream(&c),
        "crc",
        false,
        "one CRC bit flipped",
    ));
    let mut t = good.clone();
    t.truncate(good.len() - 10);
    out.push(v(
        "err_crc_cut",
        "stream",
        stream(&t),
        "crc",
        false,
        "frame cut short (10 bytes missing): CRC fails",
    ));
    let mut s = stream(&good);
    s[0] = 0xFE; // code byte pointing past the end
    out.push(v(
        "err_cobs_overrun",
        "stream",
        s,
        "cobs",
        false,
        "first COBS code byte points past the frame end",
    ));
    out.push(v(
        "err_short_3",
        "stream",
        stream(&[0x01, 0x02, 0x03]),
        "short",
        false,
        "3-byte frame",
    ));
    out.push(v(
        "err_short_7",
        "stream",
        stream(&good[..7]),
        "short",
        false,
        "7-byte frame (one short of header + CRC)",
    ));
    out.push(v(
        "err_short_single",
        "stream",
        vec![0x01, 0x00],
        "short",
        false,
        "COBS of an empty frame is 01: decodes to 0 bytes",
    ));
    let big = raw_custom(1, 0x10, 900, &vec![0x55; 600]);
    out.push(v(
        "err_oversize_600",
        "stream",
        stream(&big),
        "oversize",
        false,
        "608-byte frame",
    ));
    let big = raw_custom(1, 0x10, 901, &vec![0x55; 505]);
    out.push(v(
        "err_oversize_513",
        "stream",
        stream(&big),
        "oversize",
        false,
        "513-byte frame: one over MAX_FRAME_LEN",
    ));
    out.push(v(
        "err_version_2",
        "stream",
        stream(&raw_custom(2, 0x02, 800, &good[4..good.len() - 4])),
        "version",
        false,
        "version byte 2, good CRC",
    ));
    out.push(v(
        "err_version_0",
        "stream",
        stream(&raw_custom(0, 0x80, 5, &[])),
        "version",
        false,
        "version byte 0, good CRC",
    ));
    out.push(v(
        "err_trunc_sample_fixed",
        "stream",
        stream(&raw_custom(1, 0x02, 810, &good[4..4 + 10])),
        "truncated",
        false,
        "Sample payload of 10 bytes (< 14)",
    ));
    out.push(v(
        "err_trunc_sample_blocks",
        "stream",
        stream(&raw_custom(1, 0x02, 811, &good[4..good.len() - 4 - 1])),
        "truncated",
        false,
        "Sample whose last block is one byte short",
    ));
    let hp2 = raw_frame(0, &Message::Hello(hello6()));
    out.push(v(
        "err_trunc_hello_name",
        "stream",
        stream(&raw_custom(1, 0x01, 812, &hp2[4..hp2.len() - 4 - 3])),
        "truncated",
        false,
        "Hello name 3 bytes short",
    ));
    out.push(v(
        "err_trunc_ack",
        "stream",
        stream(&raw_custom(1, 0x04, 813, &[0x82, 1, 0])),
        "truncated",
        false,
        "Ack of 3 bytes",
    ));
    out.push(v(
        "err_trunc_ping",
        "stream",
        stream(&raw_custom(1, 0x84, 814, &[1, 2, 3, 4, 5, 6, 7])),
        "truncated",
        false,
        "Ping of 7 bytes",
    ));
    out.push(v(
        "err_trunc_set_rate",
        "stream",
        stream(&raw_custom(1, 0x82, 815, &[100])),
        "truncated",
        false,
        "Set rate of 1 byte",
    ));
    out.push(v(
        "err_trunc_status",
        "stream",
        stream(&raw_custom(1, 0x03, 816, &[0; 17])),
        "truncated",
        false,
        "Status of 17 bytes",
    ));
    let mut p = good[4..good.len() - 4].to_vec();
    p[8] = 0;
    out.push(v(
        "err_invalid_sensor_count_0",
        "stream",
        stream(&raw_custom(1, 0x02, 820, &p)),
        "invalid",
        false,
        "Sample sensor_count 0",
    ));
    let mut p = good[4..good.len() - 4].to_vec();
    p[8] = 17;
    out.push(v(
        "err_invalid_sensor_count_17",
        "stream",
        stream(&raw_custom(1, 0x02, 821, &p)),
        "invalid",
        false,
        "Sample sensor_count 17",
    ));
    let mut p = good[4..good.len() - 4].to_vec();
    p[9] |= 0x20;
    out.push(v(
        "err_invalid_fields_reserved",
        "stream",
        stream(&raw_custom(1, 0x02, 822, &p)),
        "invalid",
        false,
        "Sample fields bit 5 set",
    ));
    let mut p = good[4..good.len() - 4].to_vec();
    p[12] = 16;
    out.push(v(
        "err_invalid_exp_16",
        "stream",
        stream(&raw_custom(1, 0x02, 823, &p)),
        "invalid",
        false,
        "gyro_exp 16",
    ));
    let mut p = hp2[4..hp2.len() - 4].to_vec();
    p[26] = 33; // name_len (20 + 6)
    p.extend_from_slice(&[b'x'; 19]);
    out.push(v(
        "err_invalid_name_len_33",
        "stream",
        stream(&raw_custom(1, 0x01, 824, &p)),
        "invalid",
        false,
        "Hello name_len 33",
    ));
    let mut p = hp2[4..hp2.len() - 4].to_vec();
    p[18] = 3;
    out.push(v(
        "err_invalid_world_frame",
        "stream",
        stream(&raw_custom(1, 0x01, 825, &p)),
        "invalid",
        false,
        "Hello world_frame 3",
    ));
    let mut p = hp2[4..hp2.len() - 4].to_vec();
    p[19] = 0;
    out.push(v(
        "err_invalid_hello_sensors_0",
        "stream",
        stream(&raw_custom(1, 0x01, 826, &p)),
        "invalid",
        false,
        "Hello sensor_count 0",
    ));
    out.push(v(
        "err_invalid_ack_result",
        "stream",
        stream(&raw_custom(1, 0x04, 827, &[0x82, 1, 0, 5])),
        "invalid",
        false,
        "Ack result 5",
    ));
    let mut sp = raw_frame(0, &Message::Status(StatusRepr::default()));
    let l = sp.len();
    sp.truncate(l - 4);
    sp[4 + 8] = 101;
    out.push(v(
        "err_invalid_battery_pct",
        "stream",
        stream(&raw_custom(1, 0x03, 828, &sp[4..])),
        "invalid",
        false,
        "Status battery_pct 101",
    ));
    out.push(v(
        "err_invalid_set_rate_0",
        "stream",
        stream(&raw_custom(1, 0x82, 829, &[0, 0])),
        "invalid",
        false,
        "Set rate 0 Hz",
    ));

    // --- HID-wrapped
    let s6 = Message::Sample(sample(&mut rng, 11_000_000, 6, ORIENTATION | FREE_ACC));
    let mut e = [0u8; 516];
    let n = encode_frame(1000, &s6, &mut e).unwrap();
    out.push(v(
        "hid_sample_6",
        "hid",
        hid_wrap(&e[..n]),
        "ok",
        true,
        "normal sample over HID: 2 reports",
    ));
    let n = encode_frame(1001, &Message::Hello(hello6()), &mut e).unwrap();
    out.push(v(
        "hid_hello_6",
        "hid",
        hid_wrap(&e[..n]),
        "ok",
        true,
        "Hello over HID",
    ));
    let n = encode_frame(
        1002,
        &Message::Sample(sample(&mut rng, 11_010_000, 14, ALL)),
        &mut e,
    )
    .unwrap();
    out.push(v(
        "hid_sample_14_full",
        "hid",
        hid_wrap(&e[..n]),
        "ok",
        true,
        "largest full sample over HID: 8 reports",
    ));
    let n = encode_frame(
        1003,
        &Message::Ack(AckRepr {
            cmd_type: 0x80,
            cmd_seq: 3,
            result: AckResult::Ok,
        }),
        &mut e,
    )
    .unwrap();
    out.push(v(
        "hid_ack",
        "hid",
        hid_wrap(&e[..n]),
        "ok",
        true,
        "a short frame in one report",
    ));
    let mut c = raw_frame(1004, &s6);
    c[30] ^= 0x01;
    out.push(v(
        "hid_err_crc",
        "hid",
        hid_wrap(&stream(&c)),
        "crc",
        false,
        "bit flip inside a HID-carried frame",
    ));
    out
}

/// The TSV index.
pub fn index_tsv(vs: &[Vector], rows: &[Row]) -> String {
    let mut s = String::from("name\ttransport\texpect\ttype\tseq\tpayload_len\treencode\n");
    let d = |x: Option<String>| x.unwrap_or_else(|| "-".into());
    for (v, r) in vs.iter().zip(rows) {
        s += &format!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\n",
            v.name,
            v.transport,
            r.expect,
            d(r.msg_type.map(|x| x.to_string())),
            d(r.seq.map(|x| x.to_string())),
            d(r.payload_len.map(|x| x.to_string())),
            u8::from(v.reencode)
        );
    }
    s
}

/// The JSON index.
pub fn index_json(vs: &[Vector], rows: &[Row]) -> String {
    let arr: Vec<Value> = vs
        .iter()
        .zip(rows)
        .map(|(v, r)| {
            json!({
                "name": v.name, "transport": v.transport, "expect": r.expect,
                "type": r.msg_type, "seq": r.seq, "payload_len": r.payload_len,
                "reencode": u8::from(v.reencode), "note": v.note, "len": v.bytes.len(), "hex": hex(&v.bytes),
                "decoded": r.decoded,
            })
        })
        .collect();
    let doc = json!({
        "generator": "cargo run -p simucap-wire --example gen_vectors -- firmware-protocol/vectors",
        "spec": "firmware-protocol/SPEC.md §13",
        "vectors": arr,
    });
    serde_json::to_string_pretty(&doc).unwrap() + "\n"
}

/// Rows of all vectors (asserting that decoding gives the intended expect token).
pub fn rows(vs: &[Vector]) -> Vec<Row> {
    vs.iter()
        .map(|v| {
            let (row, _) = decode_vector(v.transport, &v.bytes);
            assert_eq!(
                row.expect, v.expect,
                "vector {}: decoder says {}, intended {}",
                v.name, row.expect, v.expect
            );
            row
        })
        .collect()
}

fn hexdump(b: &[u8]) -> String {
    let mut s = String::new();
    for (i, line) in b.chunks(16).enumerate() {
        s += &format!("{:04x}  ", i * 16);
        s += &line
            .iter()
            .map(|x| format!("{x:02x}"))
            .collect::<Vec<_>>()
            .join(" ");
        s += "\n";
    }
    s
}

/// The worked examples of SPEC §12 (markdown), generated from the vectors.
pub fn examples_md() -> String {
    let vs = all();
    let pick = [
        "cmd_start",
        "cmd_set_rate_100",
        "ack_ok",
        "hello_6",
        "sample_1_orient",
        "sample_6_orient_freeacc",
        "hid_ack",
    ];
    let mut s = String::new();
    for name in pick {
        let v = vs.iter().find(|v| v.name == format!("{name}.bin")).unwrap();
        let (_, dec) = decode_vector(v.transport, &v.bytes);
        let (seq, m) = dec.unwrap();
        let raw = raw_frame(seq, &m);
        s += &format!("#### `{}` ({})\n\n", v.name, v.note);
        s += &format!(
            "Frame ({} bytes: header, payload {} bytes, CRC-32C 0x{:08x}):\n\n```\n{}```\n\n",
            raw.len(),
            raw.len() - 8,
            crc32c(&raw[..raw.len() - 4]),
            hexdump(&raw)
        );
        s += &format!(
            "On the wire ({}, {} bytes):\n\n```\n{}```\n\n",
            v.transport,
            v.bytes.len(),
            hexdump(&v.bytes)
        );
        let j = message_json(&m);
        let mut js = serde_json::to_string(&j).unwrap();
        if js.len() > 600 {
            js.truncate(600);
            js += " …";
        }
        s += &format!("Decoded: `{js}`\n\n");
    }
    s
}
