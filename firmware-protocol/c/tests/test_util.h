/*
 * test_util.h -- tiny host-side test harness (stdio allowed here, not in the
 * library): CHECK counters, a seeded PRNG, and independent reference
 * implementations of CRC-32C and canonical COBS written from the SPEC text,
 * used to cross-check the library.
 */
#ifndef SIMUCAP_TEST_UTIL_H
#define SIMUCAP_TEST_UTIL_H

#include <stdint.h>
#include <stdio.h>
#include <string.h>

static unsigned long g_checks;
static unsigned long g_failures;

#define CHECK(cond)                                                                   \
    do {                                                                              \
        g_checks++;                                                                   \
        if (!(cond)) {                                                                \
            g_failures++;                                                             \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                             \
    } while (0)

#define CHECK_EQ_U(a, b)                                                             \
    do {                                                                             \
        unsigned long long va_ = (unsigned long long)(a);                            \
        unsigned long long vb_ = (unsigned long long)(b);                            \
        g_checks++;                                                                  \
        if (va_ != vb_) {                                                            \
            g_failures++;                                                            \
            fprintf(stderr, "%s:%d: CHECK failed: %s == %s (%llu vs %llu)\n",        \
                    __FILE__, __LINE__, #a, #b, va_, vb_);                           \
        }                                                                            \
    } while (0)

/* xorshift64*, fixed seed per test: deterministic runs. */
static uint64_t g_rng = 0x9E3779B97F4A7C15ull;

static inline uint64_t rng_next(void)
{
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    return g_rng * 0x2545F4914F6CDD1Dull;
}

static inline uint32_t rng_below(uint32_t n)
{
    return (uint32_t)(rng_next() % n);
}

/* Bit-at-a-time CRC-32C straight from the definition (reflected 0x82F63B78). */
static inline uint32_t ref_crc32c(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        for (k = 0; k < 8; k++) {
            c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
        }
    }
    return c ^ 0xFFFFFFFFu;
}

/* Canonical COBS (no empty block after a final 254-byte run) + 0x00 delimiter,
 * out-of-place. Returns the length written. */
static inline size_t ref_cobs_frame(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t cp = 0;
    size_t o = 1;
    size_t i;
    uint8_t code = 1;
    for (i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[cp] = code;
            cp = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            code++;
            if (code == 0xFF && i + 1 < n) {
                out[cp] = code;
                cp = o++;
                code = 1;
            }
        }
    }
    out[cp] = code;
    out[o++] = 0;
    return o;
}

/* Build header + payload + CRC (reference CRC) into frame; returns its length. */
static inline size_t ref_frame(uint8_t version, uint8_t type, uint16_t seq, const uint8_t *payload,
                        size_t plen, uint8_t *frame)
{
    uint32_t c;
    frame[0] = version;
    frame[1] = type;
    frame[2] = (uint8_t)seq;
    frame[3] = (uint8_t)(seq >> 8);
    if (plen > 0) {
        memcpy(frame + 4, payload, plen);
    }
    c = ref_crc32c(frame, 4 + plen);
    frame[4 + plen] = (uint8_t)c;
    frame[5 + plen] = (uint8_t)(c >> 8);
    frame[6 + plen] = (uint8_t)(c >> 16);
    frame[7 + plen] = (uint8_t)(c >> 24);
    return 8 + plen;
}

static inline int test_summary(const char *name)
{
    printf("%s: %lu checks, %lu failed -- %s\n", name, g_checks, g_failures,
           g_failures == 0 ? "PASS" : "FAIL");
    return g_failures == 0 ? 0 : 1;
}

#endif /* SIMUCAP_TEST_UTIL_H */
