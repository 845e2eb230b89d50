//! CRC-32C (Castagnoli), SPEC §4.3.
//!
//! Parameters (Rocksoft model, "CRC-32/ISCSI" in the CRC catalogue): width 32, poly 0x1EDC6F41,
//! reflected in and out (so the shift register uses 0x82F63B78), init 0xFFFFFFFF,
//! xorout 0xFFFFFFFF; check value over ASCII `123456789` = 0xE3069283.
//!
//! Hand-written (slice-by-8 tables built at compile time) rather than the
//! `crc` crate so that the wire crate has no dependency at all beyond `core` (the test
//! `tests/deps.rs` enforces that); the tests cross-check this implementation against `crc`'s
//! `CRC_32_ISCSI` on random inputs. Firmware on MCUs with a CRC unit (STM32 with a programmable
//! polynomial, nRF52/RP2040 via table, ARMv8-A/x86 `crc32c` instructions) can use the hardware.

/// The reflected polynomial.
pub const POLY_REFLECTED: u32 = 0x82F6_3B78;
/// CRC-32C of ASCII `123456789`.
pub const CHECK: u32 = 0xE306_9283;

const fn make_tables() -> [[u32; 256]; 8] {
    let mut t = [[0u32; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ POLY_REFLECTED
            } else {
                c >> 1
            };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    // Slice-by-8 (Kounavis & Berry, "A systematic approach to building high performance
    // software-based CRC generators", ISCC 2005): t[k][i] is the CRC of byte i followed by k zeros.
    let mut k = 1;
    while k < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[k - 1][i];
            t[k][i] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            i += 1;
        }
        k += 1;
    }
    t
}

/// 8 KiB of tables in flash/rodata; about 4x faster than one table step per byte. (The C reference
/// uses a 64-byte nibble table instead, for small MCUs.)
static TABLES: [[u32; 256]; 8] = make_tables();

/// Incremental CRC-32C.
#[derive(Debug, Clone, Copy)]
pub struct Crc32c {
    state: u32,
}

impl Default for Crc32c {
    fn default() -> Self {
        Self::new()
    }
}

impl Crc32c {
    /// A fresh CRC (state = init 0xFFFFFFFF).
    pub const fn new() -> Self {
        Self { state: 0xFFFF_FFFF }
    }

    /// Feed bytes.
    pub fn update(&mut self, data: &[u8]) {
        let t = &TABLES;
        let mut c = self.state;
        let mut chunks = data.chunks_exact(8);
        for b in &mut chunks {
            let lo = c ^ u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            let hi = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
            c = t[7][(lo & 0xFF) as usize]
                ^ t[6][((lo >> 8) & 0xFF) as usize]
                ^ t[5][((lo >> 16) & 0xFF) as usize]
                ^ t[4][(lo >> 24) as usize]
                ^ t[3][(hi & 0xFF) as usize]
                ^ t[2][((hi >> 8) & 0xFF) as usize]
                ^ t[1][((hi >> 16) & 0xFF) as usize]
                ^ t[0][(hi >> 24) as usize];
        }
        for &b in chunks.remainder() {
            c = t[0][((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
        }
        self.state = c;
    }

    /// The CRC of everything fed so far (state xor 0xFFFFFFFF).
    pub const fn finish(&self) -> u32 {
        self.state ^ 0xFFFF_FFFF
    }
}

/// CRC-32C of `data` in one call.
pub fn crc32c(data: &[u8]) -> u32 {
    let mut c = Crc32c::new();
    c.update(data);
    c.finish()
}
