//! Consistent Overhead Byte Stuffing, SPEC §5.1 (S. Cheshire, M. Baker, "Consistent Overhead Byte
//! Stuffing", IEEE/ACM Trans. Networking 7(2), 1999).
//!
//! Written here (about 60 lines) rather than taken from the `cobs` crate so that the wire crate
//! depends on nothing beyond `core`, and so that the *canonical* encoding the spec fixes (no
//! trailing `0x01` block after a final 254-byte run) is visible in one place; the tests check it
//! against the `cobs` crate on random inputs. The encoder never writes 0x00; the delimiter is added
//! by the caller.

use crate::Error;

/// Largest encoding of `n` bytes (without the delimiter): `n + max(1, ceil(n / 254))`.
pub const fn max_encoded_len(n: usize) -> usize {
    let blocks = n.div_ceil(254);
    n + if blocks == 0 { 1 } else { blocks }
}

/// Encode `src` into `dst` (canonical COBS, SPEC §5.1); returns the number of bytes written.
/// Needs `dst.len() >= max_encoded_len(src.len())` at worst; returns `BufferTooSmall` otherwise.
pub fn encode(src: &[u8], dst: &mut [u8]) -> Result<usize, Error> {
    let mut code_pos = 0usize; // where the current block's code byte goes
    let mut out = 1usize; // next data byte position
    let mut code: u8 = 1;
    if dst.is_empty() {
        return Err(Error::BufferTooSmall);
    }
    for (i, &b) in src.iter().enumerate() {
        if b == 0 {
            *dst.get_mut(code_pos).ok_or(Error::BufferTooSmall)? = code;
            code_pos = out;
            out += 1;
            code = 1;
        } else {
            *dst.get_mut(out).ok_or(Error::BufferTooSmall)? = b;
            out += 1;
            code += 1;
            // A full block (254 data bytes) ends here; start a new one only if more bytes follow
            // (canonical form: no empty trailing block after a final full block).
            if code == 0xFF && i + 1 < src.len() {
                *dst.get_mut(code_pos).ok_or(Error::BufferTooSmall)? = code;
                code_pos = out;
                out += 1;
                code = 1;
            }
        }
    }
    *dst.get_mut(code_pos).ok_or(Error::BufferTooSmall)? = code;
    // `code_pos < out` always, and `out` is one past the last byte written: the length.
    Ok(out)
}

/// Decode `src` (one COBS-encoded frame, without its 0x00 delimiter) into `dst`; returns the
/// decoded length. Errors: `Cobs` if `src` contains 0x00 or a code byte points past the end,
/// `BufferTooSmall` if `dst` is too short.
pub fn decode(src: &[u8], dst: &mut [u8]) -> Result<usize, Error> {
    let mut i = 0usize;
    let mut o = 0usize;
    while i < src.len() {
        let code = src[i] as usize;
        if code == 0 {
            return Err(Error::Cobs);
        }
        let start = i + 1;
        let end = i + code;
        let block = src.get(start..end).ok_or(Error::Cobs)?;
        if block.contains(&0) {
            return Err(Error::Cobs);
        }
        let out = dst
            .get_mut(o..o + block.len())
            .ok_or(Error::BufferTooSmall)?;
        out.copy_from_slice(block);
        o += block.len();
        i = end;
        if code != 0xFF && i < src.len() {
            *dst.get_mut(o).ok_or(Error::BufferTooSmall)? = 0;
            o += 1;
        }
    }
    Ok(o)
}

/// Decode in place (the output is never longer than the input and never overtakes it).
pub fn decode_in_place(buf: &mut [u8]) -> Result<usize, Error> {
    let mut i = 0usize;
    let mut o = 0usize;
    let len = buf.len();
    while i < len {
        let code = buf[i] as usize;
        if code == 0 {
            return Err(Error::Cobs);
        }
        let start = i + 1;
        let end = i + code;
        if end > len {
            return Err(Error::Cobs);
        }
        if buf[start..end].contains(&0) {
            return Err(Error::Cobs);
        }
        buf.copy_within(start..end, o);
        o += code - 1;
        i = end;
        if code != 0xFF && i < len {
            buf[o] = 0;
            o += 1;
        }
    }
    Ok(o)
}
