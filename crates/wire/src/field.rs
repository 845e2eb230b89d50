//! Little-endian field access that cannot panic (SPEC §3), and the fixed-point quantisation rule
//! (SPEC §7).
//!
//! Readers return 0 for bytes outside the buffer, writers ignore them: the packet views call
//! `check_len` first, so in practice every access is in range, but even an unchecked view never
//! panics.

#[inline]
pub(crate) fn u8_at(b: &[u8], off: usize) -> u8 {
    b.get(off).copied().unwrap_or(0)
}

#[inline]
pub(crate) fn u16_at(b: &[u8], off: usize) -> u16 {
    match b.get(off..off + 2) {
        Some(&[a, c]) => u16::from_le_bytes([a, c]),
        _ => 0,
    }
}

#[inline]
pub(crate) fn i16_at(b: &[u8], off: usize) -> i16 {
    u16_at(b, off) as i16
}

#[inline]
pub(crate) fn u32_at(b: &[u8], off: usize) -> u32 {
    match b.get(off..off + 4) {
        Some(&[a, c, d, e]) => u32::from_le_bytes([a, c, d, e]),
        _ => 0,
    }
}

#[inline]
pub(crate) fn u64_at(b: &[u8], off: usize) -> u64 {
    let lo = u32_at(b, off) as u64;
    let hi = u32_at(b, off + 4) as u64;
    lo | (hi << 32)
}

#[inline]
pub(crate) fn put_u8(b: &mut [u8], off: usize, v: u8) {
    if let Some(x) = b.get_mut(off) {
        *x = v;
    }
}

#[inline]
pub(crate) fn put_bytes(b: &mut [u8], off: usize, v: &[u8]) {
    if let Some(x) = b.get_mut(off..off + v.len()) {
        x.copy_from_slice(v);
    }
}

#[inline]
pub(crate) fn put_u16(b: &mut [u8], off: usize, v: u16) {
    put_bytes(b, off, &v.to_le_bytes());
}

#[inline]
pub(crate) fn put_i16(b: &mut [u8], off: usize, v: i16) {
    put_bytes(b, off, &v.to_le_bytes());
}

#[inline]
pub(crate) fn put_u32(b: &mut [u8], off: usize, v: u32) {
    put_bytes(b, off, &v.to_le_bytes());
}

#[inline]
pub(crate) fn put_u64(b: &mut [u8], off: usize, v: u64) {
    put_bytes(b, off, &v.to_le_bytes());
}

/// 2^e as f32, exact for 0 <= e <= 127.
#[inline]
pub(crate) fn pow2(e: u8) -> f32 {
    f32::from_bits(((127 + e as u32) & 0xFF) << 23)
}

/// 2^-e as f32, exact for 0 <= e <= 126.
#[inline]
pub(crate) fn pow2_neg(e: u8) -> f32 {
    f32::from_bits(((127u32.saturating_sub(e as u32)) & 0xFF) << 23)
}

/// Quantise `x` with LSB 2^-e (SPEC §7.1): `clamp(round_half_away_from_zero(x · 2^e), -32768,
/// 32767)`, the product computed in binary32 (exact: a power of two). `None` for NaN and ±inf
/// (the encoder then writes 0 and clears the field's valid bit).
pub fn quantize(x: f32, e: u8) -> Option<i16> {
    if !x.is_finite() {
        return None;
    }
    let y = x * pow2(e);
    // |y| < 2^24 converts to f64 and adds 0.5 exactly; larger values clamp below anyway. The
    // `as i64` cast truncates toward zero (saturating), which is floor for a >= 0.
    let neg = y < 0.0;
    let a = if neg { -(y as f64) } else { y as f64 };
    let t = (a + 0.5) as i64;
    let q = if neg { -t } else { t };
    Some(q.clamp(i16::MIN as i64, i16::MAX as i64) as i16)
}

/// The value of a quantised field: `q · 2^-e` (exact in f32).
#[inline]
pub fn dequantize(q: i16, e: u8) -> f32 {
    q as f32 * pow2_neg(e)
}
