//! The one error type of the wire crate (SPEC §4.6, §10).
//!
//! Flat, `Copy`, no payload: every decoder and encoder error is one of these. The streaming decoder
//! counts each kind separately in [`crate::StreamStats`].

use core::fmt;

/// Everything that can go wrong while decoding or encoding a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Error {
    /// The decoded frame is shorter than header + CRC (8 bytes) (SPEC §4.1).
    ShortFrame,
    /// The CRC-32C of the frame does not match (SPEC §4.3).
    Crc,
    /// The COBS encoding is malformed: a code byte points past the end of the frame (SPEC §5.1).
    Cobs,
    /// The frame is longer than [`crate::MAX_FRAME_LEN`] (or its encoding longer than
    /// [`crate::MAX_ENCODED_LEN`]); on encode: the payload does not fit in [`crate::MAX_PAYLOAD`].
    Oversize,
    /// The version byte of the header is not [`crate::PROTOCOL_VERSION`] (SPEC §4.2).
    UnsupportedVersion,
    /// A known message type whose payload is shorter than its fixed part (SPEC §6).
    Truncated,
    /// A field is out of its range (SPEC §6; e.g. sensor_count 0 or > 16, exponent > 15, reserved
    /// bits set in `fields`).
    InvalidField,
    /// The output buffer given to an encoder is too small.
    BufferTooSmall,
    /// A HID report whose length byte is 0 or > 63, or that is shorter than its length byte says
    /// (SPEC §5.3).
    HidReport,
}

impl Error {
    /// The short token used for this error in `firmware-protocol/vectors/index.tsv`.
    pub const fn token(self) -> &'static str {
        match self {
            Error::ShortFrame => "short",
            Error::Crc => "crc",
            Error::Cobs => "cobs",
            Error::Oversize => "oversize",
            Error::UnsupportedVersion => "version",
            Error::Truncated => "truncated",
            Error::InvalidField => "invalid",
            Error::BufferTooSmall => "buffer",
            Error::HidReport => "hid",
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Error::ShortFrame => "frame shorter than header + CRC",
            Error::Crc => "CRC-32C mismatch",
            Error::Cobs => "malformed COBS encoding",
            Error::Oversize => "frame longer than the maximum frame length",
            Error::UnsupportedVersion => "unsupported protocol version",
            Error::Truncated => "payload shorter than the message's fixed part",
            Error::InvalidField => "field out of range",
            Error::BufferTooSmall => "output buffer too small",
            Error::HidReport => "malformed HID report",
        };
        f.write_str(s)
    }
}

impl core::error::Error for Error {}
