//! Status (type 0x03, device → host), SPEC §6.3.

use crate::field::{
    i16_at, put_bytes, put_i16, put_u16, put_u32, put_u64, put_u8, u16_at, u32_at, u64_at, u8_at,
};
use crate::{Error, MAX_SENSORS};

const FIXED_LEN: usize = 18;

/// Bits of a sensor's error byte (SPEC §6.3).
pub mod sensor_error {
    /// Not responding.
    pub const NOT_RESPONDING: u8 = 1 << 0;
    /// Saturated.
    pub const SATURATED: u8 = 1 << 1;
    /// Orientation not converged.
    pub const NOT_CONVERGED: u8 = 1 << 2;
    /// Magnetic disturbance.
    pub const MAG_DISTURBANCE: u8 = 1 << 3;
}

/// `battery_pct` value meaning unknown.
pub const BATTERY_PCT_UNKNOWN: u8 = 255;
/// `temperature_cdeg` value meaning unknown.
pub const TEMPERATURE_UNKNOWN: i16 = i16::MIN;

/// Zero-copy view of a Status payload.
#[derive(Debug, Clone, Copy)]
pub struct StatusPacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> StatusPacket<T> {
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
    /// SPEC §6.3 checks, in field order: length ≥ 18 (`Truncated`); battery_pct ≤ 100 or 255,
    /// sensor_count ≤ 16 (`InvalidField`); length ≥ 18 + n (`Truncated`).
    pub fn check_len(&self) -> Result<(), Error> {
        let b = self.buffer.as_ref();
        if b.len() < FIXED_LEN {
            return Err(Error::Truncated);
        }
        let pct = self.battery_pct();
        if pct > 100 && pct != BATTERY_PCT_UNKNOWN {
            return Err(Error::InvalidField);
        }
        let n = self.sensor_count() as usize;
        if n > MAX_SENSORS {
            return Err(Error::InvalidField);
        }
        if b.len() < FIXED_LEN + n {
            return Err(Error::Truncated);
        }
        Ok(())
    }
    /// Offset 0, µs.
    pub fn timestamp_us(&self) -> u64 {
        u64_at(self.buffer.as_ref(), 0)
    }
    /// Offset 8.
    pub fn battery_pct(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 8)
    }
    /// Offset 9, mV.
    pub fn battery_mv(&self) -> u16 {
        u16_at(self.buffer.as_ref(), 9)
    }
    /// Offset 11, 0.01 °C.
    pub fn temperature_cdeg(&self) -> i16 {
        i16_at(self.buffer.as_ref(), 11)
    }
    /// Offset 13.
    pub fn dropped_samples(&self) -> u32 {
        u32_at(self.buffer.as_ref(), 13)
    }
    /// Offset 17.
    pub fn sensor_count(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 17)
    }
    /// Error bits of sensor `i` (0 if out of range).
    pub fn sensor_error(&self, i: usize) -> u8 {
        if i < self.sensor_count() as usize {
            u8_at(self.buffer.as_ref(), FIXED_LEN + i)
        } else {
            0
        }
    }
}

/// Parsed Status (SPEC §6.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StatusRepr {
    /// Device clock, µs.
    pub timestamp_us: u64,
    /// 0..=100, 255 unknown.
    pub battery_pct: u8,
    /// mV, 0 unknown.
    pub battery_mv: u16,
    /// 0.01 °C, -32768 unknown.
    pub temperature_cdeg: i16,
    /// Cumulative samples the device could not send, since power-on.
    pub dropped_samples: u32,
    /// 0..=16.
    pub sensor_count: u8,
    /// [`sensor_error`] bits per sensor, `[..sensor_count]`; the rest zero.
    pub sensor_errors: [u8; MAX_SENSORS],
}

impl Default for StatusRepr {
    fn default() -> Self {
        Self {
            timestamp_us: 0,
            battery_pct: BATTERY_PCT_UNKNOWN,
            battery_mv: 0,
            temperature_cdeg: TEMPERATURE_UNKNOWN,
            dropped_samples: 0,
            sensor_count: 0,
            sensor_errors: [0; MAX_SENSORS],
        }
    }
}

impl StatusRepr {
    /// Parse a packet.
    pub fn parse<T: AsRef<[u8]>>(p: &StatusPacket<T>) -> Result<Self, Error> {
        p.check_len()?;
        let mut sensor_errors = [0u8; MAX_SENSORS];
        for (i, e) in sensor_errors.iter_mut().enumerate() {
            *e = p.sensor_error(i);
        }
        Ok(Self {
            timestamp_us: p.timestamp_us(),
            battery_pct: p.battery_pct(),
            battery_mv: p.battery_mv(),
            temperature_cdeg: p.temperature_cdeg(),
            dropped_samples: p.dropped_samples(),
            sensor_count: p.sensor_count(),
            sensor_errors,
        })
    }

    /// Payload length: 18 + n.
    pub fn buffer_len(&self) -> usize {
        FIXED_LEN + self.sensor_count as usize
    }

    /// Write the payload; `InvalidField` if battery_pct is 101..=254 or sensor_count > 16.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, Error> {
        let n = self.sensor_count as usize;
        if n > MAX_SENSORS || (self.battery_pct > 100 && self.battery_pct != BATTERY_PCT_UNKNOWN) {
            return Err(Error::InvalidField);
        }
        let len = self.buffer_len();
        let b = buf.get_mut(..len).ok_or(Error::BufferTooSmall)?;
        put_u64(b, 0, self.timestamp_us);
        put_u8(b, 8, self.battery_pct);
        put_u16(b, 9, self.battery_mv);
        put_i16(b, 11, self.temperature_cdeg);
        put_u32(b, 13, self.dropped_samples);
        put_u8(b, 17, self.sensor_count);
        put_bytes(b, FIXED_LEN, self.sensor_errors.get(..n).unwrap_or(&[]));
        Ok(len)
    }
}
