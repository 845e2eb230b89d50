//! Hello / device info (type 0x01, device → host), SPEC §6.1.

use crate::field::{put_bytes, put_u16, put_u64, put_u8, u16_at, u64_at, u8_at};
use crate::{Error, MAX_SENSORS};

/// Longest device name in bytes.
pub const MAX_NAME_LEN: usize = 32;
/// Fixed part before the site list.
const FIXED_LEN: usize = 20;

/// Capability bits of [`HelloRepr::capabilities`] (SPEC §6.1).
pub mod capability {
    /// Fused orientation.
    pub const ORIENTATION: u16 = 1 << 0;
    /// Free (gravity-removed) acceleration.
    pub const FREE_ACC: u16 = 1 << 1;
    /// Raw accelerometer.
    pub const RAW_ACC: u16 = 1 << 2;
    /// Gyroscope.
    pub const GYRO: u16 = 1 << 3;
    /// Magnetometer.
    pub const MAG: u16 = 1 << 4;
    /// Sends Status messages.
    pub const STATUS: u16 = 1 << 5;
    /// Accepts Heading reset.
    pub const HEADING_RESET: u16 = 1 << 6;
    /// Accepts Set rate.
    pub const SET_RATE: u16 = 1 << 7;
}

/// Where a sensor is worn (SPEC §6.1, `sites`). Codes ≥ 7 are reserved and decode as `Other`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum BodySite {
    /// 0: not one of the six SIMU-Cap sites (or a reserved code).
    #[default]
    Other = 0,
    /// 1
    Pelvis = 1,
    /// 2
    Head = 2,
    /// 3
    LeftForearm = 3,
    /// 4
    RightForearm = 4,
    /// 5
    LeftLowerLeg = 5,
    /// 6
    RightLowerLeg = 6,
}

impl BodySite {
    /// Decode a site code (reserved codes → `Other`).
    pub const fn from_u8(v: u8) -> Self {
        match v {
            1 => BodySite::Pelvis,
            2 => BodySite::Head,
            3 => BodySite::LeftForearm,
            4 => BodySite::RightForearm,
            5 => BodySite::LeftLowerLeg,
            6 => BodySite::RightLowerLeg,
            _ => BodySite::Other,
        }
    }
}

/// The world frame orientations and free acceleration are expressed in (SPEC §6.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum WorldFrame {
    /// 0: simucap (y up, right-handed).
    #[default]
    Simucap = 0,
    /// 1: x east, y north, z up.
    Enu = 1,
    /// 2: x north, y east, z down.
    Ned = 2,
}

impl WorldFrame {
    /// Decode (codes ≥ 3: `InvalidField`).
    pub const fn from_u8(v: u8) -> Result<Self, Error> {
        match v {
            0 => Ok(WorldFrame::Simucap),
            1 => Ok(WorldFrame::Enu),
            2 => Ok(WorldFrame::Ned),
            _ => Err(Error::InvalidField),
        }
    }
}

/// Zero-copy view of a Hello payload.
#[derive(Debug, Clone, Copy)]
pub struct HelloPacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> HelloPacket<T> {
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
    /// SPEC §6.1 checks, in field order: length ≥ 20 (`Truncated`), world_frame ≤ 2 and
    /// 1 ≤ sensor_count ≤ 16 (`InvalidField`), length ≥ 21 + n (`Truncated`), name_len ≤ 32
    /// (`InvalidField`), length ≥ 21 + n + name_len (`Truncated`). After this no accessor panics.
    pub fn check_len(&self) -> Result<(), Error> {
        let b = self.buffer.as_ref();
        if b.len() < FIXED_LEN {
            return Err(Error::Truncated);
        }
        WorldFrame::from_u8(u8_at(b, 18))?;
        let n = u8_at(b, 19) as usize;
        if n == 0 || n > MAX_SENSORS {
            return Err(Error::InvalidField);
        }
        if b.len() < FIXED_LEN + n + 1 {
            return Err(Error::Truncated);
        }
        let name_len = u8_at(b, FIXED_LEN + n) as usize;
        if name_len > MAX_NAME_LEN {
            return Err(Error::InvalidField);
        }
        if b.len() < FIXED_LEN + n + 1 + name_len {
            return Err(Error::Truncated);
        }
        Ok(())
    }
    /// Offset 0.
    pub fn proto_major(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 0)
    }
    /// Offset 1.
    pub fn proto_minor(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 1)
    }
    /// Offsets 2, 3, 4–5.
    pub fn fw_version(&self) -> (u8, u8, u16) {
        let b = self.buffer.as_ref();
        (u8_at(b, 2), u8_at(b, 3), u16_at(b, 4))
    }
    /// Offset 6.
    pub fn device_id(&self) -> u64 {
        u64_at(self.buffer.as_ref(), 6)
    }
    /// Offset 14.
    pub fn sample_rate_hz(&self) -> u16 {
        u16_at(self.buffer.as_ref(), 14)
    }
    /// Offset 16.
    pub fn capabilities(&self) -> u16 {
        u16_at(self.buffer.as_ref(), 16)
    }
    /// Offset 18 (raw code).
    pub fn world_frame(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 18)
    }
    /// Offset 19.
    pub fn sensor_count(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 19)
    }
    /// Site code of sensor `i` (0 if out of range).
    pub fn site(&self, i: usize) -> u8 {
        if i < self.sensor_count() as usize {
            u8_at(self.buffer.as_ref(), FIXED_LEN + i)
        } else {
            0
        }
    }
    /// The name bytes (empty if out of range).
    pub fn name(&self) -> &[u8] {
        let b = self.buffer.as_ref();
        let n = self.sensor_count() as usize;
        let len = u8_at(b, FIXED_LEN + n) as usize;
        b.get(FIXED_LEN + n + 1..FIXED_LEN + n + 1 + len)
            .unwrap_or(&[])
    }
}

/// Parsed Hello (SPEC §6.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HelloRepr {
    /// Protocol major version the device speaks (1).
    pub proto_major: u8,
    /// Protocol minor version (0).
    pub proto_minor: u8,
    /// Firmware version, major.
    pub fw_major: u8,
    /// Firmware version, minor.
    pub fw_minor: u8,
    /// Firmware version, patch.
    pub fw_patch: u16,
    /// Unique per device.
    pub device_id: u64,
    /// Current output rate, Hz.
    pub sample_rate_hz: u16,
    /// [`capability`] bits.
    pub capabilities: u16,
    /// Frame of orientations and free acceleration.
    pub world_frame: WorldFrame,
    /// Number of sensors, 1..=16.
    pub sensor_count: u8,
    /// Site of sensor i, for i < sensor_count (the rest are `Other`).
    pub sites: [BodySite; MAX_SENSORS],
    /// Device name bytes (UTF-8 expected), `name[..name_len]`; the rest zero.
    pub name: [u8; MAX_NAME_LEN],
    /// 0..=32.
    pub name_len: u8,
}

impl Default for HelloRepr {
    fn default() -> Self {
        Self {
            proto_major: crate::PROTOCOL_VERSION,
            proto_minor: crate::PROTOCOL_MINOR,
            fw_major: 0,
            fw_minor: 0,
            fw_patch: 0,
            device_id: 0,
            sample_rate_hz: 0,
            capabilities: 0,
            world_frame: WorldFrame::Simucap,
            sensor_count: 1,
            sites: [BodySite::Other; MAX_SENSORS],
            name: [0; MAX_NAME_LEN],
            name_len: 0,
        }
    }
}

impl HelloRepr {
    /// The name bytes.
    pub fn name_bytes(&self) -> &[u8] {
        self.name
            .get(..self.name_len as usize)
            .unwrap_or(&self.name)
    }

    /// The name as UTF-8 (hosts with `alloc` may use `String::from_utf8_lossy` on
    /// [`Self::name_bytes`] instead, SPEC §6.1).
    pub fn name_str(&self) -> Result<&str, core::str::Utf8Error> {
        core::str::from_utf8(self.name_bytes())
    }

    /// Set the name (truncated to 32 bytes).
    pub fn set_name(&mut self, name: &[u8]) {
        let n = name.len().min(MAX_NAME_LEN);
        self.name = [0; MAX_NAME_LEN];
        put_bytes(&mut self.name, 0, name.get(..n).unwrap_or(&[]));
        self.name_len = n as u8;
    }

    /// The sites of the `sensor_count` sensors.
    pub fn sites(&self) -> &[BodySite] {
        self.sites
            .get(..self.sensor_count as usize)
            .unwrap_or(&self.sites)
    }

    /// Parse a checked packet.
    pub fn parse<T: AsRef<[u8]>>(p: &HelloPacket<T>) -> Result<Self, Error> {
        p.check_len()?;
        let (fw_major, fw_minor, fw_patch) = p.fw_version();
        let n = p.sensor_count();
        let mut sites = [BodySite::Other; MAX_SENSORS];
        for (i, s) in sites.iter_mut().enumerate().take(n as usize) {
            *s = BodySite::from_u8(p.site(i));
        }
        let mut r = Self {
            proto_major: p.proto_major(),
            proto_minor: p.proto_minor(),
            fw_major,
            fw_minor,
            fw_patch,
            device_id: p.device_id(),
            sample_rate_hz: p.sample_rate_hz(),
            capabilities: p.capabilities(),
            world_frame: WorldFrame::from_u8(p.world_frame())?,
            sensor_count: n,
            sites,
            name: [0; MAX_NAME_LEN],
            name_len: 0,
        };
        r.set_name(p.name());
        Ok(r)
    }

    /// Payload length of [`Self::emit`]: 21 + n + name_len.
    pub fn buffer_len(&self) -> usize {
        FIXED_LEN + self.sensor_count as usize + 1 + self.name_len as usize
    }

    /// Write the payload into `buf[..buffer_len()]`; returns the length. `InvalidField` if
    /// sensor_count is not 1..=16 or name_len > 32, `BufferTooSmall` if `buf` is short.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, Error> {
        let n = self.sensor_count as usize;
        if n == 0 || n > MAX_SENSORS || self.name_len as usize > MAX_NAME_LEN {
            return Err(Error::InvalidField);
        }
        let len = self.buffer_len();
        let b = buf.get_mut(..len).ok_or(Error::BufferTooSmall)?;
        put_u8(b, 0, self.proto_major);
        put_u8(b, 1, self.proto_minor);
        put_u8(b, 2, self.fw_major);
        put_u8(b, 3, self.fw_minor);
        put_u16(b, 4, self.fw_patch);
        put_u64(b, 6, self.device_id);
        put_u16(b, 14, self.sample_rate_hz);
        put_u16(b, 16, self.capabilities);
        put_u8(b, 18, self.world_frame as u8);
        put_u8(b, 19, self.sensor_count);
        for (i, s) in self.sites.iter().enumerate().take(n) {
            put_u8(b, FIXED_LEN + i, *s as u8);
        }
        put_u8(b, FIXED_LEN + n, self.name_len);
        put_bytes(b, FIXED_LEN + n + 1, self.name_bytes());
        Ok(len)
    }
}
