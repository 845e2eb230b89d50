//! # simucap-wire: the device wire protocol
//!
//! The Rust implementation of `firmware-protocol/SPEC.md` (protocol 1.0). Section numbers in
//! these docs ("SPEC §4.3") refer to that file; the C reference in `firmware-protocol/c` implements
//! the same spec, and both are tested against the shared vectors in `firmware-protocol/vectors`.
//!
//! - `#![no_std]`, no `alloc`, `#![forbid(unsafe_code)]`, no dependencies (optional `defmt` and
//!   `serde` derives only): it builds for firmware as well as hosts. `tests/deps.rs` enforces it.
//! - Per message, a zero-copy view `XxxPacket<T: AsRef<[u8]>>` (smoltcp style: `new_checked` runs
//!   `check_len`, after which no accessor panics; none panics even unchecked) and a parsed
//!   `XxxRepr` with `parse` / `emit` / `buffer_len`.
//! - [`encode_frame`] / [`decode_frame`] for single frames; [`StreamDecoder`] for byte streams
//!   over any chunking (postcard-accumulator style: [`StreamDecoder::feed`] returns what happened
//!   and the unconsumed rest), with resynchronisation and loss accounting (SPEC §8, §10).
//! - COBS ([`cobs`]) and CRC-32C ([`crc`]) are written here (short, and zero dependencies); the
//!   tests cross-check them against the `cobs` and `crc` crates.
//!
//! Nothing here reads a clock or does IO: timestamps are fields, transports live in
//! `simucap-transport`.

#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod cobs;
pub mod crc;
mod error;
mod field;
pub mod frame;
pub mod hello;
pub mod hid;
mod message;
pub mod reply;
pub mod sample;
pub mod status;
mod stream;

pub use error::Error;
pub use field::{dequantize, quantize};
pub use frame::FramePacket;
pub use hello::{capability, BodySite, HelloPacket, HelloRepr, WorldFrame, MAX_NAME_LEN};
pub use message::{decode_frame, emit_frame, encode_frame, msg_type, Message};
pub use reply::{AckPacket, AckRepr, AckResult, PongPacket, PongRepr};
pub use sample::{fields, SamplePacket, SampleRepr, SensorSample};
pub use status::{StatusPacket, StatusRepr};
pub use stream::{payload_len, Event, PushSummary, SeqOrder, StreamDecoder, StreamStats};

/// Protocol major version: the header's version byte (SPEC §2, §4.2).
pub const PROTOCOL_VERSION: u8 = 1;
/// Protocol minor version this crate implements (Hello's proto_minor, SPEC §2).
pub const PROTOCOL_MINOR: u8 = 0;
/// Longest frame: header + payload + CRC (SPEC §4.4).
pub const MAX_FRAME_LEN: usize = 512;
/// Longest payload: MAX_FRAME_LEN - 8.
pub const MAX_PAYLOAD: usize = MAX_FRAME_LEN - frame::HEADER_LEN - frame::CRC_LEN;
/// Longest stream encoding of one frame: COBS (512 + 3) + the 0x00 delimiter (SPEC §5.1).
pub const MAX_ENCODED_LEN: usize = cobs::max_encoded_len(MAX_FRAME_LEN) + 1;
/// Most sensors in one Hello / Sample / Status.
pub const MAX_SENSORS: usize = 16;
/// HID report length (SPEC §5.3).
pub const HID_REPORT_LEN: usize = 64;

const _: () = assert!(MAX_ENCODED_LEN == 516);
const _: () = assert!(MAX_PAYLOAD == 504);
