//! Ack (0x04) and Pong (0x05), device → host, SPEC §6.4–6.5 and §9.

use crate::field::{put_u16, put_u64, put_u8, u16_at, u64_at, u8_at};
use crate::Error;

/// Result code of an Ack (SPEC §6.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum AckResult {
    /// 0: done.
    #[default]
    Ok = 0,
    /// 1: the device does not implement this command.
    Unsupported = 1,
    /// 2: an argument is out of range (e.g. a rate the device cannot do).
    InvalidArgument = 2,
    /// 3: the device cannot do it now; retry later.
    Busy = 3,
    /// 4: the command was attempted and failed.
    Failed = 4,
}

impl AckResult {
    /// Decode (codes ≥ 5: `InvalidField`).
    pub const fn from_u8(v: u8) -> Result<Self, Error> {
        match v {
            0 => Ok(AckResult::Ok),
            1 => Ok(AckResult::Unsupported),
            2 => Ok(AckResult::InvalidArgument),
            3 => Ok(AckResult::Busy),
            4 => Ok(AckResult::Failed),
            _ => Err(Error::InvalidField),
        }
    }
}

/// Ack payload length.
pub const ACK_LEN: usize = 4;
/// Pong payload length.
pub const PONG_LEN: usize = 16;

/// Zero-copy view of an Ack payload.
#[derive(Debug, Clone, Copy)]
pub struct AckPacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> AckPacket<T> {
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
    /// Length ≥ 4 (`Truncated`), result ≤ 4 (`InvalidField`).
    pub fn check_len(&self) -> Result<(), Error> {
        if self.buffer.as_ref().len() < ACK_LEN {
            return Err(Error::Truncated);
        }
        AckResult::from_u8(self.result()).map(|_| ())
    }
    /// Offset 0: the type of the acknowledged command.
    pub fn cmd_type(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 0)
    }
    /// Offset 1: the seq of the acknowledged command's frame.
    pub fn cmd_seq(&self) -> u16 {
        u16_at(self.buffer.as_ref(), 1)
    }
    /// Offset 3: raw result code.
    pub fn result(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 3)
    }
}

/// Parsed Ack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AckRepr {
    /// Type of the acknowledged command (0x80..=0xFF, or an unknown type).
    pub cmd_type: u8,
    /// Seq of the acknowledged command's frame.
    pub cmd_seq: u16,
    /// Outcome.
    pub result: AckResult,
}

impl AckRepr {
    /// Parse a packet.
    pub fn parse<T: AsRef<[u8]>>(p: &AckPacket<T>) -> Result<Self, Error> {
        p.check_len()?;
        Ok(Self {
            cmd_type: p.cmd_type(),
            cmd_seq: p.cmd_seq(),
            result: AckResult::from_u8(p.result())?,
        })
    }
    /// 4.
    pub const fn buffer_len(&self) -> usize {
        ACK_LEN
    }
    /// Write the payload.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, Error> {
        let b = buf.get_mut(..ACK_LEN).ok_or(Error::BufferTooSmall)?;
        put_u8(b, 0, self.cmd_type);
        put_u16(b, 1, self.cmd_seq);
        put_u8(b, 3, self.result as u8);
        Ok(ACK_LEN)
    }
}

/// Zero-copy view of a Pong payload.
#[derive(Debug, Clone, Copy)]
pub struct PongPacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> PongPacket<T> {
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
    /// Length ≥ 16 (`Truncated`).
    pub fn check_len(&self) -> Result<(), Error> {
        if self.buffer.as_ref().len() < PONG_LEN {
            Err(Error::Truncated)
        } else {
            Ok(())
        }
    }
    /// Offset 0: echoed from the Ping.
    pub fn host_time_us(&self) -> u64 {
        u64_at(self.buffer.as_ref(), 0)
    }
    /// Offset 8: device clock when the Ping was handled.
    pub fn device_time_us(&self) -> u64 {
        u64_at(self.buffer.as_ref(), 8)
    }
}

/// Parsed Pong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PongRepr {
    /// Echoed from the Ping, host clock µs.
    pub host_time_us: u64,
    /// Device clock µs when the Ping was handled.
    pub device_time_us: u64,
}

impl PongRepr {
    /// Parse a packet.
    pub fn parse<T: AsRef<[u8]>>(p: &PongPacket<T>) -> Result<Self, Error> {
        p.check_len()?;
        Ok(Self {
            host_time_us: p.host_time_us(),
            device_time_us: p.device_time_us(),
        })
    }
    /// 16.
    pub const fn buffer_len(&self) -> usize {
        PONG_LEN
    }
    /// Write the payload.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, Error> {
        let b = buf.get_mut(..PONG_LEN).ok_or(Error::BufferTooSmall)?;
        put_u64(b, 0, self.host_time_us);
        put_u64(b, 8, self.device_time_us);
        Ok(PONG_LEN)
    }
}
