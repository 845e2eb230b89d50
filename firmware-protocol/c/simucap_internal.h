/*
 * simucap_internal.h -- little-endian load/store helpers shared by the
 * library's translation units. Not part of the public API.
 */
#ifndef SIMUCAP_INTERNAL_H
#define SIMUCAP_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

/* Offset of the raw frame inside an encoder output buffer: the frame is built
 * at out + SIMUCAP_COBS_SLACK and COBS-encoded forward into out[0..]. The
 * encoded write position never passes the read position because COBS adds at
 * most 1 + floor(511 / 254) = 3 bytes before any input byte of a 512-byte frame
 * (see simucap_cobs_encode_in_place in simucap_enc.c). */
#define SIMUCAP_COBS_SLACK 3u

/* COBS-encode the n <= 512 bytes at buf + SIMUCAP_COBS_SLACK into buf[0..],
 * in place; returns the encoded length (no delimiter). Internal, exposed
 * for the unit tests. */
size_t simucap_cobs_encode_in_place(uint8_t *buf, size_t n);

static inline uint16_t simucap_rd16(const uint8_t *p)
{
    return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

static inline uint32_t simucap_rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static inline uint64_t simucap_rd64(const uint8_t *p)
{
    return (uint64_t)simucap_rd32(p) | ((uint64_t)simucap_rd32(p + 4) << 32);
}

static inline uint8_t *simucap_wr16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}

static inline uint8_t *simucap_wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
    return p + 4;
}

static inline uint8_t *simucap_wr64(uint8_t *p, uint64_t v)
{
    simucap_wr32(p, (uint32_t)v);
    return simucap_wr32(p + 4, (uint32_t)(v >> 32));
}

#endif /* SIMUCAP_INTERNAL_H */
