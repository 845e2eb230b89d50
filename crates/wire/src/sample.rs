//! Sample (type 0x02, device → host), SPEC §6.2; fixed-point rules in SPEC §7.

use crate::field::{dequantize, i16_at, put_i16, put_u64, put_u8, quantize, u64_at, u8_at};
use crate::{Error, MAX_SENSORS};

/// Bits of `fields` (and of each sensor's `valid` byte), SPEC §6.2.
pub mod fields {
    /// Orientation quaternion, 4 × i16, Q14.
    pub const ORIENTATION: u8 = 1 << 0;
    /// Free acceleration, 3 × i16, LSB 2^-acc_exp m/s².
    pub const FREE_ACC: u8 = 1 << 1;
    /// Raw accelerometer, 3 × i16, LSB 2^-raw_acc_exp m/s².
    pub const RAW_ACC: u8 = 1 << 2;
    /// Gyroscope, 3 × i16, LSB 2^-gyro_exp rad/s.
    pub const GYRO: u8 = 1 << 3;
    /// Magnetometer, 3 × i16, LSB 2^-mag_exp µT.
    pub const MAG: u8 = 1 << 4;
    /// All defined field bits.
    pub const ALL: u8 = 0x1F;
    /// Bit 7 of a sensor's `valid` byte: the sensor reports an error.
    pub const ERROR_FLAG: u8 = 1 << 7;
}

/// Orientation LSB exponent (Q14).
pub const ORIENTATION_EXP: u8 = 14;
/// Largest allowed exponent.
pub const MAX_EXP: u8 = 15;
/// Default free-acceleration exponent (LSB 1/512 m/s², range ±64 m/s²).
pub const DEFAULT_ACC_EXP: u8 = 9;
/// Default raw-accelerometer exponent (LSB 1/256 m/s², ±128 m/s²).
pub const DEFAULT_RAW_ACC_EXP: u8 = 8;
/// Default gyroscope exponent (LSB 1/1024 rad/s, ±32 rad/s).
pub const DEFAULT_GYRO_EXP: u8 = 10;
/// Default magnetometer exponent (LSB 1/16 µT, ±2048 µT).
pub const DEFAULT_MAG_EXP: u8 = 4;

const FIXED_LEN: usize = 14;

/// Size of one sensor block for a `fields` value: 1 + 8·bit0 + 6·popcount(bits 1–4).
pub const fn block_len(fields: u8) -> usize {
    1 + 8 * (fields & 1) as usize + 6 * (fields & 0x1E).count_ones() as usize
}

/// Offset of field `bit` (one of [`fields`]) inside a block, if present.
const fn field_offset(fields: u8, bit: u8) -> Option<usize> {
    if fields & bit == 0 {
        return None;
    }
    let mut off = 1usize;
    let mut b = 1u8;
    while b < bit {
        if fields & b != 0 {
            off += if b == 1 { 8 } else { 6 };
        }
        b <<= 1;
    }
    Some(off)
}

/// Zero-copy view of a Sample payload.
#[derive(Debug, Clone, Copy)]
pub struct SamplePacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> SamplePacket<T> {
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
    /// SPEC §6.2 checks, in field order: length ≥ 14 (`Truncated`); 1 ≤ sensor_count ≤ 16, fields
    /// bits 5–7 clear, every exponent ≤ 15 (`InvalidField`); length ≥ 14 + n·block_len
    /// (`Truncated`). After this no accessor panics.
    pub fn check_len(&self) -> Result<(), Error> {
        let b = self.buffer.as_ref();
        if b.len() < FIXED_LEN {
            return Err(Error::Truncated);
        }
        let n = self.sensor_count() as usize;
        if n == 0 || n > MAX_SENSORS {
            return Err(Error::InvalidField);
        }
        if self.fields() & !fields::ALL != 0 {
            return Err(Error::InvalidField);
        }
        if (10..14).any(|o| u8_at(b, o) > MAX_EXP) {
            return Err(Error::InvalidField);
        }
        if b.len() < FIXED_LEN + n * block_len(self.fields()) {
            return Err(Error::Truncated);
        }
        Ok(())
    }
    /// Offset 0, µs.
    pub fn timestamp_us(&self) -> u64 {
        u64_at(self.buffer.as_ref(), 0)
    }
    /// Offset 8.
    pub fn sensor_count(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 8)
    }
    /// Offset 9.
    pub fn fields(&self) -> u8 {
        u8_at(self.buffer.as_ref(), 9)
    }
    /// Offsets 10–13: acc_exp, raw_acc_exp, gyro_exp, mag_exp.
    pub fn exps(&self) -> [u8; 4] {
        let b = self.buffer.as_ref();
        [u8_at(b, 10), u8_at(b, 11), u8_at(b, 12), u8_at(b, 13)]
    }
    fn block_start(&self, i: usize) -> usize {
        FIXED_LEN + i * block_len(self.fields())
    }
    /// The raw `valid` byte of sensor `i` (0 if out of range).
    pub fn valid(&self, i: usize) -> u8 {
        if i >= self.sensor_count() as usize {
            return 0;
        }
        u8_at(self.buffer.as_ref(), self.block_start(i))
    }
    /// Raw orientation of sensor `i` (w, x, y, z; Q14); zeros if absent or out of range.
    pub fn orientation_raw(&self, i: usize) -> [i16; 4] {
        let mut q = [0i16; 4];
        if i >= self.sensor_count() as usize {
            return q;
        }
        if let Some(o) = field_offset(self.fields(), fields::ORIENTATION) {
            let at = self.block_start(i) + o;
            for (k, v) in q.iter_mut().enumerate() {
                *v = i16_at(self.buffer.as_ref(), at + 2 * k);
            }
        }
        q
    }
    /// Raw 3-vector `bit` (one of FREE_ACC, RAW_ACC, GYRO, MAG) of sensor `i`; zeros if absent.
    pub fn vector_raw(&self, i: usize, bit: u8) -> [i16; 3] {
        let mut v = [0i16; 3];
        if i >= self.sensor_count() as usize || bit == fields::ORIENTATION {
            return v;
        }
        if let Some(o) = field_offset(self.fields(), bit) {
            let at = self.block_start(i) + o;
            for (k, x) in v.iter_mut().enumerate() {
                *x = i16_at(self.buffer.as_ref(), at + 2 * k);
            }
        }
        v
    }
}

/// One sensor's values in SI units (SPEC §6.2). Fields not carried by the frame are zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SensorSample {
    /// Valid bits ([`fields`] bits 0–4): set = the value is valid this sample. On decode, masked
    /// with the frame's `fields`; on encode, also cleared for fields with a NaN/inf component.
    pub valid: u8,
    /// The sensor reports an error (bit 7 of the `valid` byte).
    pub error: bool,
    /// Orientation quaternion (w, x, y, z), sensor frame → world frame, Hamilton.
    pub orientation: [f32; 4],
    /// Free acceleration, world frame, gravity removed, m/s².
    pub free_acc: [f32; 3],
    /// Raw accelerometer, sensor frame, includes gravity, m/s².
    pub raw_acc: [f32; 3],
    /// Angular velocity, sensor frame, rad/s.
    pub gyro: [f32; 3],
    /// Magnetic field, sensor frame, µT.
    pub mag: [f32; 3],
}

/// Parsed Sample (SPEC §6.2).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SampleRepr {
    /// Device clock, µs, monotonic.
    pub timestamp_us: u64,
    /// 1..=16, same order as Hello's sites.
    pub sensor_count: u8,
    /// Which fields each block carries ([`fields`] bits 0–4).
    pub fields: u8,
    /// Free acc LSB = 2^-acc_exp m/s², 0..=15.
    pub acc_exp: u8,
    /// Raw acc LSB = 2^-raw_acc_exp m/s², 0..=15.
    pub raw_acc_exp: u8,
    /// Gyro LSB = 2^-gyro_exp rad/s, 0..=15.
    pub gyro_exp: u8,
    /// Mag LSB = 2^-mag_exp µT, 0..=15.
    pub mag_exp: u8,
    /// `sensors[..sensor_count]` are meaningful; the rest are zero after a decode.
    pub sensors: [SensorSample; MAX_SENSORS],
}

impl Default for SampleRepr {
    fn default() -> Self {
        Self::new(0, 1, fields::ORIENTATION | fields::FREE_ACC)
    }
}

impl SampleRepr {
    /// A sample with the default exponents and zeroed sensors.
    pub fn new(timestamp_us: u64, sensor_count: u8, fields: u8) -> Self {
        Self {
            timestamp_us,
            sensor_count,
            fields,
            acc_exp: DEFAULT_ACC_EXP,
            raw_acc_exp: DEFAULT_RAW_ACC_EXP,
            gyro_exp: DEFAULT_GYRO_EXP,
            mag_exp: DEFAULT_MAG_EXP,
            sensors: [SensorSample::default(); MAX_SENSORS],
        }
    }

    /// The `sensor_count` meaningful sensors.
    pub fn sensors(&self) -> &[SensorSample] {
        self.sensors
            .get(..self.sensor_count as usize)
            .unwrap_or(&self.sensors)
    }

    /// Parse a packet.
    pub fn parse<T: AsRef<[u8]>>(p: &SamplePacket<T>) -> Result<Self, Error> {
        let mut r = Self::new(0, 1, 0);
        r.parse_into(p)?;
        Ok(r)
    }

    /// Parse into `self` without building a new value (what the stream decoder uses). On error
    /// `self` is unspecified but valid.
    pub fn parse_into<T: AsRef<[u8]>>(&mut self, p: &SamplePacket<T>) -> Result<(), Error> {
        p.check_len()?;
        let [acc_exp, raw_acc_exp, gyro_exp, mag_exp] = p.exps();
        self.timestamp_us = p.timestamp_us();
        self.sensor_count = p.sensor_count();
        self.fields = p.fields();
        self.acc_exp = acc_exp;
        self.raw_acc_exp = raw_acc_exp;
        self.gyro_exp = gyro_exp;
        self.mag_exp = mag_exp;
        let f = self.fields;
        let bl = block_len(f);
        let o_acc = field_offset(f, fields::FREE_ACC);
        let o_raw = field_offset(f, fields::RAW_ACC);
        let o_gyro = field_offset(f, fields::GYRO);
        let o_mag = field_offset(f, fields::MAG);
        let b = p.buffer.as_ref();
        let n = self.sensor_count as usize;
        let vec3 = |at: Option<usize>, e: u8| -> [f32; 3] {
            match at {
                Some(at) => [
                    dequantize(i16_at(b, at), e),
                    dequantize(i16_at(b, at + 2), e),
                    dequantize(i16_at(b, at + 4), e),
                ],
                None => [0.0; 3],
            }
        };
        for (i, s) in self.sensors.iter_mut().enumerate() {
            if i >= n {
                *s = SensorSample::default();
                continue;
            }
            let base = FIXED_LEN + i * bl;
            let v = u8_at(b, base);
            s.valid = v & f & fields::ALL;
            s.error = v & fields::ERROR_FLAG != 0;
            s.orientation = if f & fields::ORIENTATION != 0 {
                let at = base + 1;
                [
                    dequantize(i16_at(b, at), ORIENTATION_EXP),
                    dequantize(i16_at(b, at + 2), ORIENTATION_EXP),
                    dequantize(i16_at(b, at + 4), ORIENTATION_EXP),
                    dequantize(i16_at(b, at + 6), ORIENTATION_EXP),
                ]
            } else {
                [0.0; 4]
            };
            s.free_acc = vec3(o_acc.map(|o| base + o), acc_exp);
            s.raw_acc = vec3(o_raw.map(|o| base + o), raw_acc_exp);
            s.gyro = vec3(o_gyro.map(|o| base + o), gyro_exp);
            s.mag = vec3(o_mag.map(|o| base + o), mag_exp);
        }
        Ok(())
    }

    /// Payload length of [`Self::emit`]: 14 + n · block_len(fields).
    pub fn buffer_len(&self) -> usize {
        FIXED_LEN + self.sensor_count as usize * block_len(self.fields)
    }

    /// Quantise (SPEC §7.1) and write the payload into `buf[..buffer_len()]`; returns the
    /// length. `InvalidField` if sensor_count is not 1..=16, `fields` has bits 5–7 set or an
    /// exponent is > 15; `BufferTooSmall` if `buf` is short.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, Error> {
        let n = self.sensor_count as usize;
        let f = self.fields;
        if n == 0 || n > MAX_SENSORS || f & !fields::ALL != 0 {
            return Err(Error::InvalidField);
        }
        let exps = [self.acc_exp, self.raw_acc_exp, self.gyro_exp, self.mag_exp];
        if exps.iter().any(|&e| e > MAX_EXP) {
            return Err(Error::InvalidField);
        }
        let len = self.buffer_len();
        let b = buf.get_mut(..len).ok_or(Error::BufferTooSmall)?;
        put_u64(b, 0, self.timestamp_us);
        put_u8(b, 8, self.sensor_count);
        put_u8(b, 9, f);
        for (k, e) in exps.iter().enumerate() {
            put_u8(b, 10 + k, *e);
        }
        let bl = block_len(f);
        for (i, s) in self.sensors.iter().enumerate().take(n) {
            let base = FIXED_LEN + i * bl;
            let mut valid = s.valid & f & fields::ALL;
            let mut at = base + 1;
            let mut put = |bit: u8, xs: &[f32], e: u8, valid: &mut u8, at: &mut usize| {
                for &x in xs {
                    let q = match quantize(x, e) {
                        Some(q) => q,
                        None => {
                            *valid &= !bit;
                            0
                        }
                    };
                    put_i16(b, *at, q);
                    *at += 2;
                }
            };
            if f & fields::ORIENTATION != 0 {
                put(
                    fields::ORIENTATION,
                    &s.orientation,
                    ORIENTATION_EXP,
                    &mut valid,
                    &mut at,
                );
            }
            if f & fields::FREE_ACC != 0 {
                put(
                    fields::FREE_ACC,
                    &s.free_acc,
                    self.acc_exp,
                    &mut valid,
                    &mut at,
                );
            }
            if f & fields::RAW_ACC != 0 {
                put(
                    fields::RAW_ACC,
                    &s.raw_acc,
                    self.raw_acc_exp,
                    &mut valid,
                    &mut at,
                );
            }
            if f & fields::GYRO != 0 {
                put(fields::GYRO, &s.gyro, self.gyro_exp, &mut valid, &mut at);
            }
            if f & fields::MAG != 0 {
                put(fields::MAG, &s.mag, self.mag_exp, &mut valid, &mut at);
            }
            if s.error {
                valid |= fields::ERROR_FLAG;
            }
            put_u8(b, base, valid);
        }
        Ok(len)
    }
}
