//! The frame: `header (4) | payload | crc32c (4)`, SPEC §4.
//!
//! [`FramePacket`] is a zero-copy view in the smoltcp style: [`FramePacket::new_checked`] runs
//! [`FramePacket::check_len`]; after it no accessor panics (and even before it none does: readers
//! return 0 out of range).

use crate::crc::crc32c;
use crate::field::{put_u16, put_u32, put_u8, u16_at, u32_at, u8_at};
use crate::{Error, MAX_FRAME_LEN, PROTOCOL_VERSION};

/// Header length in bytes (SPEC §4.2).
pub const HEADER_LEN: usize = 4;
/// CRC length in bytes (SPEC §4.3).
pub const CRC_LEN: usize = 4;
/// Shortest valid frame: header + CRC, empty payload.
pub const MIN_FRAME_LEN: usize = HEADER_LEN + CRC_LEN;

mod off {
    pub const VERSION: usize = 0;
    pub const TYPE: usize = 1;
    pub const SEQ: usize = 2;
    pub const PAYLOAD: usize = 4;
}

/// A view of one decoded (un-COBSed) frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FramePacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> FramePacket<T> {
    /// Wrap without checks.
    pub const fn new_unchecked(buffer: T) -> Self {
        Self { buffer }
    }

    /// Wrap and run [`Self::check_len`].
    pub fn new_checked(buffer: T) -> Result<Self, Error> {
        let p = Self::new_unchecked(buffer);
        p.check_len()?;
        Ok(p)
    }

    /// SPEC §4.5 steps 1–2: `ShortFrame` below 8 bytes, `Oversize` above [`MAX_FRAME_LEN`].
    /// After this, no accessor panics.
    pub fn check_len(&self) -> Result<(), Error> {
        let n = self.buffer.as_ref().len();
        if n < crate::frame::MIN_FRAME_LEN {
            Err(Error::ShortFrame)
        } else if n > MAX_FRAME_LEN {
            Err(Error::Oversize)
        } else {
            Ok(())
        }
    }

    /// SPEC §4.5 steps 3–4: `Crc` if the trailing CRC-32C does not match, then
    /// `UnsupportedVersion` if the version byte is not 1. Call after [`Self::check_len`].
    pub fn check_crc_and_version(&self) -> Result<(), Error> {
        if self.computed_crc() != self.crc() {
            return Err(Error::Crc);
        }
        if self.version() != PROTOCOL_VERSION {
            return Err(Error::UnsupportedVersion);
        }
        Ok(())
    }

    /// Consume the view.
    pub fn into_inner(self) -> T {
        self.buffer
    }

    /// The whole frame.
    pub fn as_bytes(&self) -> &[u8] {
        self.buffer.as_ref()
    }

    /// Header byte 0: protocol major version.
    pub fn version(&self) -> u8 {
        u8_at(self.buffer.as_ref(), off::VERSION)
    }

    /// Header byte 1: message type (SPEC §6).
    pub fn msg_type(&self) -> u8 {
        u8_at(self.buffer.as_ref(), off::TYPE)
    }

    /// Header bytes 2–3: sequence number (SPEC §8).
    pub fn seq(&self) -> u16 {
        u16_at(self.buffer.as_ref(), off::SEQ)
    }

    /// The payload (between header and CRC); empty if the frame is too short.
    pub fn payload(&self) -> &[u8] {
        let b = self.buffer.as_ref();
        let end = b.len().saturating_sub(CRC_LEN);
        b.get(off::PAYLOAD..end).unwrap_or(&[])
    }

    /// The CRC stored in the last four bytes (little-endian).
    pub fn crc(&self) -> u32 {
        let b = self.buffer.as_ref();
        u32_at(b, b.len().saturating_sub(CRC_LEN))
    }

    /// The CRC-32C computed over header + payload.
    pub fn computed_crc(&self) -> u32 {
        let b = self.buffer.as_ref();
        crc32c(b.get(..b.len().saturating_sub(CRC_LEN)).unwrap_or(&[]))
    }
}

impl<T: AsRef<[u8]> + AsMut<[u8]>> FramePacket<T> {
    /// Write the header (version 1, `msg_type`, `seq`).
    pub fn set_header(&mut self, msg_type: u8, seq: u16) {
        let b = self.buffer.as_mut();
        put_u8(b, off::VERSION, PROTOCOL_VERSION);
        put_u8(b, off::TYPE, msg_type);
        put_u16(b, off::SEQ, seq);
    }

    /// The payload, mutable.
    pub fn payload_mut(&mut self) -> &mut [u8] {
        let b = self.buffer.as_mut();
        let end = b.len().saturating_sub(CRC_LEN);
        b.get_mut(off::PAYLOAD..end).unwrap_or(&mut [])
    }

    /// Compute the CRC over header + payload and store it in the last four bytes.
    pub fn fill_crc(&mut self) {
        let c = self.computed_crc();
        let b = self.buffer.as_mut();
        let at = b.len().saturating_sub(CRC_LEN);
        put_u32(b, at, c);
    }
}
