/*
 * simucap_common.c -- pieces both the encoder and the decoder need:
 * CRC-32C (SPEC §4.3) and the Sample block size (SPEC §6.2.1).
 *
 * CRC-32C (Castagnoli): reflected, polynomial 0x1EDC6F41
 * (0x82F63B78 reflected), init and xorout 0xFFFFFFFF, check("123456789") =
 * 0xE3069283. Reference: G. Castagnoli, S. Braeuer, M. Herrmann, "Optimization
 * of cyclic redundancy-check codes with 24 and 32 parity bits", IEEE Trans.
 * Commun. 41(6), 1993; the algorithm is the textbook reflected shift register
 * (R. N. Williams, "A painless guide to CRC error detection algorithms", 1993,
 * sections 9-11), processed four bits per table lookup.
 *
 * Why a 16-entry ("nibble") table: a 256-entry table costs 1 KiB of flash,
 * half the encoder's whole 2 KiB budget; the bitwise loop is the smallest
 * but runs 8 shift/xor rounds per byte. The nibble table is 64 bytes of
 * .rodata and needs 2 lookups per byte, about 4x fewer loop rounds than
 * bitwise. Build with -DSIMUCAP_CRC_BITWISE for the smallest code (both
 * variants are tested by `make test`; `make size` prints both sizes).
 * Cortex-M4 has no CRC instruction; fixed-polynomial CRC units (STM32F1/F2/F4)
 * compute CRC-32/MPEG-2 only. Where a programmable unit exists (STM32
 * F0/F3/F7/L4/G4/H7, SPEC Appendix A.1) it can replace this function.
 */
#include "simucap_wire.h"

#ifndef SIMUCAP_CRC_BITWISE
static const uint32_t crc32c_nibble[16] = {
    0x00000000u, 0x105EC76Fu, 0x20BD8EDEu, 0x30E349B1u, 0x417B1DBCu, 0x5125DAD3u,
    0x61C69362u, 0x7198540Du, 0x82F63B78u, 0x92A8FC17u, 0xA24BB5A6u, 0xB21572C9u,
    0xC38D26C4u, 0xD3D3E1ABu, 0xE330A81Au, 0xF36E6F75u};
#endif

uint32_t simucap_crc32c_update(uint32_t crc, const uint8_t *data, size_t len)
{
    size_t i;
    crc = ~crc;
    for (i = 0; i < len; i++) {
        crc ^= data[i];
#ifdef SIMUCAP_CRC_BITWISE
        {
            unsigned k;
            for (k = 0; k < 8; k++) {
                crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
            }
        }
#else
        crc = (crc >> 4) ^ crc32c_nibble[crc & 15u];
        crc = (crc >> 4) ^ crc32c_nibble[crc & 15u];
#endif
    }
    return ~crc;
}

uint32_t simucap_crc32c(const uint8_t *data, size_t len)
{
    return simucap_crc32c_update(0, data, len);
}

size_t simucap_sample_block_len(uint8_t fields)
{
    size_t n = 1;
    unsigned bit;
    if (fields & SIMUCAP_F_ORIENTATION) {
        n += 8;
    }
    for (bit = SIMUCAP_F_FREE_ACC; bit <= SIMUCAP_F_MAG; bit <<= 1) {
        if (fields & bit) {
            n += 6;
        }
    }
    return n;
}
