//! Every message of protocol 1.0 (SPEC §6) and the frame-level codec (SPEC §4, §5).

use crate::field::{put_u16, put_u64, u16_at, u64_at};
use crate::frame::{FramePacket, CRC_LEN, HEADER_LEN};
use crate::{
    cobs, AckPacket, AckRepr, Error, HelloPacket, HelloRepr, PongPacket, PongRepr, SamplePacket,
    SampleRepr, StatusPacket, StatusRepr, MAX_FRAME_LEN, MAX_PAYLOAD,
};

/// Message type codes (SPEC §6, table 6-1). 0x00–0x7F device → host, 0x80–0xFF host → device.
pub mod msg_type {
    /// Hello / device info.
    pub const HELLO: u8 = 0x01;
    /// Sample.
    pub const SAMPLE: u8 = 0x02;
    /// Status.
    pub const STATUS: u8 = 0x03;
    /// Ack.
    pub const ACK: u8 = 0x04;
    /// Pong.
    pub const PONG: u8 = 0x05;
    /// Start streaming.
    pub const START: u8 = 0x80;
    /// Stop streaming.
    pub const STOP: u8 = 0x81;
    /// Set rate.
    pub const SET_RATE: u8 = 0x82;
    /// Heading reset.
    pub const HEADING_RESET: u8 = 0x83;
    /// Ping.
    pub const PING: u8 = 0x84;
    /// Get info.
    pub const GET_INFO: u8 = 0x85;

    /// Whether `t` is a type this version defines.
    pub const fn is_known(t: u8) -> bool {
        matches!(t, 0x01..=0x05 | 0x80..=0x85)
    }
}

/// One decoded message (any direction).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
#[allow(clippy::large_enum_variant)] // one value lives in the decoder and is reused; no boxing in no_std
pub enum Message {
    /// 0x01, SPEC §6.1.
    Hello(HelloRepr),
    /// 0x02, SPEC §6.2.
    Sample(SampleRepr),
    /// 0x03, SPEC §6.3.
    Status(StatusRepr),
    /// 0x04, SPEC §6.4.
    Ack(AckRepr),
    /// 0x05, SPEC §6.5.
    Pong(PongRepr),
    /// 0x80, SPEC §6.6.
    Start,
    /// 0x81.
    Stop,
    /// 0x82: rate_hz 1..=65535 (0: `InvalidField`).
    SetRate {
        /// Requested output rate, Hz.
        rate_hz: u16,
    },
    /// 0x83: bit i = sensor i; 0xFFFF all.
    HeadingReset {
        /// Sensors to reset.
        sensor_mask: u16,
    },
    /// 0x84: answered by Pong.
    Ping {
        /// Host clock, µs (echoed in Pong).
        host_time_us: u64,
    },
    /// 0x85: answered by Hello.
    GetInfo,
    /// A type this version does not define: skipped, not an error (SPEC §2.3). Only produced by
    /// decoders; encoding it gives `InvalidField`.
    Unknown {
        /// The type byte.
        msg_type: u8,
    },
}

impl Message {
    /// The type byte of this message.
    pub const fn msg_type(&self) -> u8 {
        match self {
            Message::Hello(_) => msg_type::HELLO,
            Message::Sample(_) => msg_type::SAMPLE,
            Message::Status(_) => msg_type::STATUS,
            Message::Ack(_) => msg_type::ACK,
            Message::Pong(_) => msg_type::PONG,
            Message::Start => msg_type::START,
            Message::Stop => msg_type::STOP,
            Message::SetRate { .. } => msg_type::SET_RATE,
            Message::HeadingReset { .. } => msg_type::HEADING_RESET,
            Message::Ping { .. } => msg_type::PING,
            Message::GetInfo => msg_type::GET_INFO,
            Message::Unknown { msg_type } => *msg_type,
        }
    }

    /// Payload length of [`Self::emit_payload`].
    pub fn buffer_len(&self) -> usize {
        match self {
            Message::Hello(r) => r.buffer_len(),
            Message::Sample(r) => r.buffer_len(),
            Message::Status(r) => r.buffer_len(),
            Message::Ack(r) => r.buffer_len(),
            Message::Pong(r) => r.buffer_len(),
            Message::Start | Message::Stop | Message::GetInfo | Message::Unknown { .. } => 0,
            Message::SetRate { .. } | Message::HeadingReset { .. } => 2,
            Message::Ping { .. } => 8,
        }
    }

    /// Write the payload into `buf`; returns its length.
    pub fn emit_payload(&self, buf: &mut [u8]) -> Result<usize, Error> {
        match self {
            Message::Hello(r) => r.emit(buf),
            Message::Sample(r) => r.emit(buf),
            Message::Status(r) => r.emit(buf),
            Message::Ack(r) => r.emit(buf),
            Message::Pong(r) => r.emit(buf),
            Message::Start | Message::Stop | Message::GetInfo => Ok(0),
            Message::SetRate { rate_hz } => {
                if *rate_hz == 0 {
                    return Err(Error::InvalidField);
                }
                let b = buf.get_mut(..2).ok_or(Error::BufferTooSmall)?;
                put_u16(b, 0, *rate_hz);
                Ok(2)
            }
            Message::HeadingReset { sensor_mask } => {
                let b = buf.get_mut(..2).ok_or(Error::BufferTooSmall)?;
                put_u16(b, 0, *sensor_mask);
                Ok(2)
            }
            Message::Ping { host_time_us } => {
                let b = buf.get_mut(..8).ok_or(Error::BufferTooSmall)?;
                put_u64(b, 0, *host_time_us);
                Ok(8)
            }
            Message::Unknown { .. } => Err(Error::InvalidField),
        }
    }

    /// Parse a payload of type `msg_type` (SPEC §6); unknown types give `Message::Unknown`.
    pub fn parse(msg_type: u8, payload: &[u8]) -> Result<Self, Error> {
        let mut m = Message::Unknown { msg_type };
        m.parse_into(msg_type, payload)?;
        Ok(m)
    }

    /// Parse into `self`, reusing a `Sample` value in place (no 1 KiB copy per frame). On error
    /// `self` is unspecified but valid.
    pub fn parse_into(&mut self, t: u8, payload: &[u8]) -> Result<(), Error> {
        let short = |n: usize| {
            if payload.len() < n {
                Err(Error::Truncated)
            } else {
                Ok(())
            }
        };
        match t {
            msg_type::SAMPLE => {
                let p = SamplePacket::new_unchecked(payload);
                if let Message::Sample(r) = self {
                    return r.parse_into(&p);
                }
                *self = Message::Sample(SampleRepr::parse(&p)?);
            }
            msg_type::HELLO => {
                *self = Message::Hello(HelloRepr::parse(&HelloPacket::new_unchecked(payload))?)
            }
            msg_type::STATUS => {
                *self = Message::Status(StatusRepr::parse(&StatusPacket::new_unchecked(payload))?)
            }
            msg_type::ACK => {
                *self = Message::Ack(AckRepr::parse(&AckPacket::new_unchecked(payload))?)
            }
            msg_type::PONG => {
                *self = Message::Pong(PongRepr::parse(&PongPacket::new_unchecked(payload))?)
            }
            msg_type::START => *self = Message::Start,
            msg_type::STOP => *self = Message::Stop,
            msg_type::GET_INFO => *self = Message::GetInfo,
            msg_type::SET_RATE => {
                short(2)?;
                let rate_hz = u16_at(payload, 0);
                if rate_hz == 0 {
                    return Err(Error::InvalidField);
                }
                *self = Message::SetRate { rate_hz };
            }
            msg_type::HEADING_RESET => {
                short(2)?;
                *self = Message::HeadingReset {
                    sensor_mask: u16_at(payload, 0),
                };
            }
            msg_type::PING => {
                short(8)?;
                *self = Message::Ping {
                    host_time_us: u64_at(payload, 0),
                };
            }
            _ => *self = Message::Unknown { msg_type: t },
        }
        Ok(())
    }
}

/// Write one un-COBSed frame (header, payload, CRC-32C; SPEC §4) into `out`; returns its length.
/// `Oversize` if the payload exceeds [`MAX_PAYLOAD`].
pub fn emit_frame(seq: u16, msg: &Message, out: &mut [u8]) -> Result<usize, Error> {
    let plen = msg.buffer_len();
    if plen > MAX_PAYLOAD {
        return Err(Error::Oversize);
    }
    let len = HEADER_LEN + plen + CRC_LEN;
    let buf = out.get_mut(..len).ok_or(Error::BufferTooSmall)?;
    let mut p = FramePacket::new_unchecked(buf);
    p.set_header(msg.msg_type(), seq);
    msg.emit_payload(p.payload_mut())?;
    p.fill_crc();
    Ok(len)
}

/// Encode one frame for a byte stream (SPEC §5.1): header, payload, CRC-32C, COBS, trailing 0x00,
/// into `out`; returns the bytes written (at most [`crate::MAX_ENCODED_LEN`]).
pub fn encode_frame(seq: u16, msg: &Message, out: &mut [u8]) -> Result<usize, Error> {
    let mut raw = [0u8; MAX_FRAME_LEN];
    let n = emit_frame(seq, msg, &mut raw)?;
    let m = cobs::encode(raw.get(..n).unwrap_or(&[]), out)?;
    *out.get_mut(m).ok_or(Error::BufferTooSmall)? = 0;
    Ok(m + 1)
}

/// Decode one un-COBSed frame (header + payload + CRC), SPEC §4.5: returns `(seq, message)`.
/// Unknown types give `Ok((seq, Message::Unknown { .. }))`.
pub fn decode_frame(raw: &[u8]) -> Result<(u16, Message), Error> {
    let p = FramePacket::new_checked(raw)?;
    p.check_crc_and_version()?;
    Ok((p.seq(), Message::parse(p.msg_type(), p.payload())?))
}
