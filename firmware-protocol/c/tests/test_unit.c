/*
 * test_unit.c -- host unit tests for the C reference implementation, written
 * from ../SPEC.md (independent of the shared vectors, see test_vectors.c).
 */
#include <math.h>
#include <stdlib.h>

#include "simucap_internal.h"
#include "simucap_wire.h"
#include "test_util.h"

/* ---- helpers ------------------------------------------------------------------------- */

#define MAX_EVENTS 256

typedef struct {
    size_t n;
    simucap_result res[MAX_EVENTS];
    simucap_msg msg[MAX_EVENTS];
} events;

static events g_ev;

/* Field-wise message equality (struct padding is not compared). */
static int msg_equal(const simucap_msg *a, const simucap_msg *b)
{
    return a->type == b->type && a->seq == b->seq && a->payload_len == b->payload_len &&
           memcmp(&a->u, &b->u, sizeof a->u) == 0;
}

/* Feed `len` bytes in chunks of `chunk` bytes (0: random sizes 1..70). */
static void feed(simucap_dec *d, const uint8_t *p, size_t len, size_t chunk, events *ev)
{
    simucap_msg m;
    while (len > 0) {
        size_t c = chunk ? chunk : 1 + rng_below(70);
        if (c > len) {
            c = len;
        }
        while (c > 0) {
            simucap_result r;
            size_t used = simucap_dec_feed(d, p, c, &m, &r);
            CHECK(used >= 1 && used <= c);
            p += used;
            len -= used;
            c -= used;
            if (r != SIMUCAP_NEED_MORE && ev->n < MAX_EVENTS) {
                ev->res[ev->n] = r;
                memcpy(&ev->msg[ev->n], &m, sizeof m);
                ev->n++;
            }
        }
    }
}

/* Decode one stream chunk with a fresh decoder; expect exactly one event. */
static simucap_result decode_one(const uint8_t *p, size_t len, simucap_msg *out)
{
    simucap_dec d;
    simucap_dec_init(&d);
    g_ev.n = 0;
    feed(&d, p, len, len, &g_ev);
    CHECK_EQ_U(g_ev.n, 1);
    if (g_ev.n == 0) {
        return SIMUCAP_NEED_MORE;
    }
    if (out) {
        memcpy(out, &g_ev.msg[0], sizeof *out);
    }
    return g_ev.res[0];
}

/* Stream-encode a frame built by the reference helpers. */
static size_t ref_stream(uint8_t version, uint8_t type, uint16_t seq, const uint8_t *payload,
                         size_t plen, uint8_t *out)
{
    uint8_t frame[1024];
    size_t n = ref_frame(version, type, seq, payload, plen, frame);
    return ref_cobs_frame(frame, n, out);
}

static float ldexp_f(float x, int e)
{
    return (float)ldexp((double)x, e); /* exact for the ranges used */
}

/* ---- CRC ------------------------------------------------------------------------------- */

static void test_crc(void)
{
    const uint8_t check[] = "123456789";
    uint8_t buf[600];
    size_t i;
    uint32_t c;

    CHECK_EQ_U(simucap_crc32c(check, 9), 0xE3069283u);
    CHECK_EQ_U(simucap_crc32c(check, 0), 0u);
    /* incremental == one shot */
    c = simucap_crc32c_update(0, check, 4);
    c = simucap_crc32c_update(c, check + 4, 5);
    CHECK_EQ_U(c, 0xE3069283u);
    for (i = 0; i < sizeof buf; i++) {
        buf[i] = (uint8_t)rng_next();
    }
    for (i = 0; i <= sizeof buf; i += 37) {
        CHECK_EQ_U(simucap_crc32c(buf, i), ref_crc32c(buf, i));
    }
}

/* ---- COBS ------------------------------------------------------------------------------ */

/* Encode `in` with the library's in-place COBS and compare with `expect`. */
static void cobs_case(const uint8_t *in, size_t n, const uint8_t *expect, size_t elen)
{
    uint8_t buf[SIMUCAP_MAX_ENCODED_LEN + 8];
    size_t got;
    memcpy(buf + SIMUCAP_COBS_SLACK, in, n);
    got = simucap_cobs_encode_in_place(buf, n);
    CHECK_EQ_U(got, elen);
    CHECK(got == elen && memcmp(buf, expect, elen) == 0);
}

static void test_cobs(void)
{
    /* Examples from Cheshire & Baker / Wikipedia "Consistent Overhead Byte Stuffing". */
    static const uint8_t e1_in[] = {0x00}, e1_out[] = {0x01, 0x01};
    static const uint8_t e2_in[] = {0x00, 0x00}, e2_out[] = {0x01, 0x01, 0x01};
    static const uint8_t e3_in[] = {0x00, 0x11, 0x00}, e3_out[] = {0x01, 0x02, 0x11, 0x01};
    static const uint8_t e4_in[] = {0x11, 0x22, 0x00, 0x33},
                         e4_out[] = {0x03, 0x11, 0x22, 0x02, 0x33};
    static const uint8_t e5_in[] = {0x11, 0x22, 0x33, 0x44},
                         e5_out[] = {0x05, 0x11, 0x22, 0x33, 0x44};
    static const uint8_t e6_in[] = {0x11, 0x00, 0x00, 0x00},
                         e6_out[] = {0x02, 0x11, 0x01, 0x01, 0x01};
    uint8_t in[600], exp_out[700], frame_out[700];
    size_t i, n, len;

    cobs_case(e1_in, 1, e1_out, 2);
    cobs_case(e2_in, 2, e2_out, 3);
    cobs_case(e3_in, 3, e3_out, 4);
    cobs_case(e4_in, 4, e4_out, 5);
    cobs_case(e5_in, 4, e5_out, 5);
    cobs_case(e6_in, 4, e6_out, 5);

    /* 254 non-zero bytes: FF + data, no trailing 01 block (canonical form) */
    for (i = 0; i < 254; i++) {
        in[i] = (uint8_t)(i + 1);
    }
    exp_out[0] = 0xFF;
    memcpy(exp_out + 1, in, 254);
    cobs_case(in, 254, exp_out, 255);
    /* 00 01 .. FD FE (255 bytes): 01 FF 01..FE */
    in[0] = 0;
    for (i = 1; i < 255; i++) {
        in[i] = (uint8_t)i;
    }
    exp_out[0] = 0x01;
    exp_out[1] = 0xFF;
    memcpy(exp_out + 2, in + 1, 254);
    cobs_case(in, 255, exp_out, 256);
    /* 01 .. FF (255 bytes): FF 01..FE 02 FF */
    for (i = 0; i < 255; i++) {
        in[i] = (uint8_t)(i + 1);
    }
    exp_out[0] = 0xFF;
    memcpy(exp_out + 1, in, 254);
    exp_out[255] = 0x02;
    exp_out[256] = 0xFF;
    cobs_case(in, 255, exp_out, 257);

    /* In-place encoding == reference out-of-place encoding, random data of every
     * length 0..512, with zero density from none to dense, including the
     * 512-byte all-non-zero worst case (515 bytes). */
    for (n = 0; n <= SIMUCAP_MAX_FRAME_LEN; n++) {
        unsigned density = (unsigned)(n % 4); /* 0: no zeros */
        for (i = 0; i < n; i++) {
            uint8_t b = (uint8_t)rng_next();
            if (density == 0 && b == 0) {
                b = 1;
            }
            if (density == 3 && rng_below(4) == 0) {
                b = 0;
            }
            in[i] = b;
        }
        len = ref_cobs_frame(in, n, exp_out) - 1; /* without delimiter */
        cobs_case(in, n, exp_out, len);
        CHECK(len <= SIMUCAP_MAX_ENCODED_LEN - 1);
        (void)frame_out;
    }
    for (i = 0; i < 512; i++) {
        in[i] = 0x5A;
    }
    len = ref_cobs_frame(in, 512, exp_out) - 1;
    CHECK_EQ_U(len, 515);
    cobs_case(in, 512, exp_out, 515);
}

/* The streaming decoder's COBS stage alone: feed encoded bytes without the
 * delimiter and look at the decoder's buffer. */
static void test_cobs_decode_stage(void)
{
    uint8_t in[600], enc[700];
    size_t n, len, i;
    simucap_dec d;
    simucap_msg m;
    simucap_result r;

    for (n = 1; n <= SIMUCAP_MAX_FRAME_LEN; n += (n < 300 ? 1 : 7)) {
        for (i = 0; i < n; i++) {
            in[i] = (uint8_t)((n & 1) ? rng_next() : (rng_next() | 1));
        }
        len = ref_cobs_frame(in, n, enc);
        simucap_dec_init(&d);
        CHECK_EQ_U(simucap_dec_feed(&d, enc, len - 1, &m, &r), len - 1);
        CHECK(r == SIMUCAP_NEED_MORE);
        CHECK_EQ_U(d.len, n);
        CHECK(memcmp(d.buf, in, n) == 0);
        CHECK_EQ_U(d.remaining, 0);
    }
    /* The non-canonical trailing 01 block after a final full block decodes to the
     * same bytes (decoders accept both forms). */
    for (i = 0; i < 254; i++) {
        in[i] = (uint8_t)(i + 1);
    }
    enc[0] = 0xFF;
    memcpy(enc + 1, in, 254);
    enc[255] = 0x01;
    simucap_dec_init(&d);
    simucap_dec_feed(&d, enc, 256, &m, &r);
    CHECK_EQ_U(d.len, 254);
    CHECK(memcmp(d.buf, in, 254) == 0);
}

/* ---- quantisation ---------------------------------------------------------------------- */

/* The SPEC rule computed literally with binary32 arithmetic and C99 roundf
 * (round half away from zero). */
static int16_t ref_quantize(float x, unsigned e, int *finite)
{
    volatile float y;
    float r;
    if (isnan(x) || isinf(x)) {
        *finite = 0;
        return 0;
    }
    *finite = 1;
    y = x * ldexp_f(1.0f, (int)e);
    r = roundf(y);
    if (r > 32767.0f) {
        return 32767;
    }
    if (r < -32768.0f) {
        return -32768;
    }
    return (int16_t)r;
}

static void quant_check(float x, unsigned e)
{
    int fin_ref;
    uint8_t fin = 1;
    int16_t want = ref_quantize(x, e, &fin_ref);
    int16_t got = simucap_quantize(x, e, &fin);
    if (got != want || fin != fin_ref) {
        fprintf(stderr, "quantize(%a, %u) = %d/%d, want %d/%d\n", (double)x, e, got, fin, want,
                fin_ref);
    }
    CHECK(got == want && fin == (uint8_t)fin_ref);
}

static float bits_to_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static void test_quantize(void)
{
    static const float edge[] = {0.0f,       -0.0f,      0.5f,      -0.5f,     1.5f,
                                 -1.5f,      2.5f,       -2.5f,     0.49999997f, -0.49999997f,
                                 32766.5f,   32767.0f,   32767.4f,  32767.5f,  32768.0f,
                                 -32767.5f,  -32768.0f,  -32768.4f, -32768.5f, -32769.0f,
                                 1e-45f,     -1e-45f,    1e-38f,    3.0e38f,   -3.0e38f,
                                 1.0f,       -1.0f,      0.70710677f, 9.80665f, -9.80665f};
    unsigned e;
    size_t i;
    uint8_t fin;

    for (e = 0; e <= SIMUCAP_MAX_EXP; e++) {
        for (i = 0; i < sizeof edge / sizeof edge[0]; i++) {
            quant_check(edge[i], e);
            quant_check(ldexp_f(edge[i], -(int)e), e); /* the same points after scaling */
        }
        /* every half-integer k + 0.5 in range, both signs, scaled by 2^-e */
        for (i = 0; i < 65538; i += 1) {
            float k = (float)((long)i - 32769) + 0.5f;
            quant_check(ldexp_f(k, -(int)e), e);
        }
        /* random bit patterns (all exponents, NaNs, infs, subnormals) */
        for (i = 0; i < 20000; i++) {
            quant_check(bits_to_float((uint32_t)rng_next()), e);
        }
        /* random values in and around the representable range */
        for (i = 0; i < 20000; i++) {
            float v = ((float)(int32_t)(uint32_t)rng_next() / 2147483648.0f) * 40000.0f;
            quant_check(ldexp_f(v, -(int)e), e);
        }
    }
    fin = 1;
    CHECK_EQ_U((uint16_t)simucap_quantize(bits_to_float(0x7FC00000u), 9, &fin), 0);
    CHECK_EQ_U(fin, 0);
    fin = 1;
    CHECK_EQ_U((uint16_t)simucap_quantize(bits_to_float(0xFF800000u), 9, &fin), 0);
    CHECK_EQ_U(fin, 0);
    fin = 1;
    CHECK_EQ_U(simucap_quantize(1.0f, 14, &fin), 16384);
    CHECK_EQ_U(fin, 1);
    CHECK_EQ_U(simucap_quantize(2.0f, 14, NULL), 32767);    /* clamp */
    CHECK(simucap_quantize(-2.0f, 14, NULL) == -32768);     /* clamp */
    CHECK(simucap_quantize(-9.80665f, 9, NULL) == -5021);   /* -5020.8 */
}

static void test_dequantize(void)
{
    unsigned e;
    long q;
    unsigned long bad = 0;
    for (e = 0; e <= SIMUCAP_MAX_EXP; e++) {
        for (q = -32768; q <= 32767; q++) {
            float want = (float)q * ldexp_f(1.0f, -(int)e);
            float got = simucap_dequantize((int16_t)q, e);
            uint8_t fin = 1;
            if (memcmp(&want, &got, sizeof got) != 0) {
                bad++;
            }
            /* round trip: quantize(dequantize(q)) == q */
            if (simucap_quantize(got, e, &fin) != (int16_t)q || !fin) {
                bad++;
            }
        }
    }
    CHECK_EQ_U(bad, 0);
}

/* ---- known-answer frames ---------------------------------------------------------------- */

static void test_known_answers(void)
{
    /* Computed independently (Python: bitwise CRC-32C + canonical COBS). */
    static const uint8_t start0[] = {0x03, 0x01, 0x80, 0x01, 0x05, 0x3c, 0x96, 0x05, 0x1e, 0x00};
    static const uint8_t ping[] = {0x11, 0x01, 0x84, 0x34, 0x12, 0x08, 0x07, 0x06, 0x05,
                                   0x04, 0x03, 0x02, 0x01, 0x5b, 0xd5, 0x47, 0x29, 0x00};
    static const uint8_t ack[] = {0x04, 0x01, 0x04, 0x07, 0x04, 0x82, 0x34,
                                  0x12, 0x05, 0x84, 0xff, 0xc2, 0x1c, 0x00};
    uint8_t out[SIMUCAP_MAX_ENCODED_LEN];
    simucap_ack a;
    simucap_msg m;
    size_t n;

    n = simucap_encode_command(0, SIMUCAP_T_START, 0, out);
    CHECK(n == sizeof start0 && memcmp(out, start0, n) == 0);
    n = simucap_encode_command(0x1234, SIMUCAP_T_PING, 0x0102030405060708ull, out);
    CHECK(n == sizeof ping && memcmp(out, ping, n) == 0);
    a.cmd_type = SIMUCAP_T_SET_RATE;
    a.cmd_seq = 0x1234;
    a.result = SIMUCAP_ACK_OK;
    n = simucap_encode_ack(7, &a, out);
    CHECK(n == sizeof ack && memcmp(out, ack, n) == 0);

    CHECK(decode_one(ping, sizeof ping, &m) == SIMUCAP_OK);
    CHECK_EQ_U(m.type, SIMUCAP_T_PING);
    CHECK_EQ_U(m.seq, 0x1234);
    CHECK_EQ_U(m.payload_len, 8);
    CHECK_EQ_U(m.u.host_time_us, 0x0102030405060708ull);
    CHECK(decode_one(ack, sizeof ack, &m) == SIMUCAP_OK);
    CHECK_EQ_U(m.u.ack.cmd_type, 0x82);
    CHECK_EQ_U(m.u.ack.cmd_seq, 0x1234);
    CHECK_EQ_U(m.seq, 7);
}

/* ---- message round trips ---------------------------------------------------------------- */

static void fill_random(void *p, size_t n)
{
    uint8_t *b = (uint8_t *)p;
    size_t i;
    for (i = 0; i < n; i++) {
        b[i] = (uint8_t)rng_next();
    }
}

/* Make a random but valid message of `type`, with unused struct parts zeroed
 * (as the decoder leaves them) so that structs compare with memcmp. */
static void random_msg(uint8_t type, simucap_msg *m)
{
    unsigned i, n;
    memset(m, 0, sizeof *m);
    m->type = type;
    m->seq = (uint16_t)rng_next();
    switch (type) {
    case SIMUCAP_T_HELLO: {
        simucap_hello *h = &m->u.hello;
        h->proto_major = 1;
        h->proto_minor = 0;
        h->fw_major = (uint8_t)rng_next();
        h->fw_minor = (uint8_t)rng_next();
        h->fw_patch = (uint16_t)rng_next();
        h->device_id = rng_next();
        h->sample_rate_hz = (uint16_t)rng_next();
        h->capabilities = (uint16_t)rng_next();
        h->world_frame = (uint8_t)rng_below(3);
        n = 1 + rng_below(16);
        h->sensor_count = (uint8_t)n;
        for (i = 0; i < n; i++) {
            h->sites[i] = (uint8_t)rng_below(7);
        }
        h->name_len = (uint8_t)rng_below(33);
        fill_random(h->name, h->name_len);
        break;
    }
    case SIMUCAP_T_SAMPLE: {
        simucap_sample *s = &m->u.sample;
        size_t bl;
        do {
            s->fields = (uint8_t)rng_below(32);
            n = 1 + rng_below(16);
            bl = simucap_sample_block_len(s->fields);
        } while (14 + n * bl > SIMUCAP_MAX_PAYLOAD);
        s->timestamp_us = rng_next();
        s->sensor_count = (uint8_t)n;
        s->acc_exp = (uint8_t)rng_below(16);
        s->raw_acc_exp = (uint8_t)rng_below(16);
        s->gyro_exp = (uint8_t)rng_below(16);
        s->mag_exp = (uint8_t)rng_below(16);
        for (i = 0; i < n; i++) {
            simucap_sensor *b = &s->sensors[i];
            b->valid = (uint8_t)(rng_next() & (s->fields | 0x80u));
            if (s->fields & SIMUCAP_F_ORIENTATION) {
                fill_random(b->orientation, sizeof b->orientation);
            }
            if (s->fields & SIMUCAP_F_FREE_ACC) {
                fill_random(b->free_acc, sizeof b->free_acc);
            }
            if (s->fields & SIMUCAP_F_RAW_ACC) {
                fill_random(b->raw_acc, sizeof b->raw_acc);
            }
            if (s->fields & SIMUCAP_F_GYRO) {
                fill_random(b->gyro, sizeof b->gyro);
            }
            if (s->fields & SIMUCAP_F_MAG) {
                fill_random(b->mag, sizeof b->mag);
            }
        }
        break;
    }
    case SIMUCAP_T_STATUS: {
        simucap_status *s = &m->u.status;
        s->timestamp_us = rng_next();
        s->battery_pct = rng_below(5) == 0 ? 255 : (uint8_t)rng_below(101);
        s->battery_mv = (uint16_t)rng_next();
        s->temperature_cdeg = (int16_t)rng_next();
        s->dropped_samples = (uint32_t)rng_next();
        n = rng_below(17);
        s->sensor_count = (uint8_t)n;
        fill_random(s->sensor_errors, n);
        break;
    }
    case SIMUCAP_T_ACK:
        m->u.ack.cmd_type = (uint8_t)rng_next();
        m->u.ack.cmd_seq = (uint16_t)rng_next();
        m->u.ack.result = (uint8_t)rng_below(5);
        break;
    case SIMUCAP_T_PONG:
        m->u.pong.host_time_us = rng_next();
        m->u.pong.device_time_us = rng_next();
        break;
    case SIMUCAP_T_SET_RATE:
        m->u.rate_hz = (uint16_t)(1 + rng_below(65535));
        break;
    case SIMUCAP_T_HEADING_RESET:
        m->u.sensor_mask = (uint16_t)rng_next();
        break;
    case SIMUCAP_T_PING:
        m->u.host_time_us = rng_next();
        break;
    default:
        break;
    }
}

static const uint8_t k_types[] = {SIMUCAP_T_HELLO,   SIMUCAP_T_SAMPLE,        SIMUCAP_T_STATUS,
                                  SIMUCAP_T_ACK,     SIMUCAP_T_PONG,          SIMUCAP_T_START,
                                  SIMUCAP_T_STOP,    SIMUCAP_T_SET_RATE,      SIMUCAP_T_HEADING_RESET,
                                  SIMUCAP_T_PING,    SIMUCAP_T_GET_INFO};

static void test_roundtrip(void)
{
    uint8_t out[SIMUCAP_MAX_ENCODED_LEN];
    uint8_t out2[SIMUCAP_MAX_ENCODED_LEN];
    simucap_msg m, d;
    size_t t, iter, n, n2;
    unsigned long mismatches = 0, decoded = 0;

    for (t = 0; t < sizeof k_types; t++) {
        for (iter = 0; iter < 300; iter++) {
            random_msg(k_types[t], &m);
            n = simucap_encode(&m, out);
            CHECK(n > 0 && n <= SIMUCAP_MAX_ENCODED_LEN);
            CHECK(out[n - 1] == 0 && memchr(out, 0, n - 1) == NULL);
            if (decode_one(out, n, &d) != SIMUCAP_OK) {
                mismatches++;
                continue;
            }
            decoded++;
            m.payload_len = d.payload_len; /* decoder output only */
            if (!msg_equal(&m, &d)) {
                mismatches++;
            }
            /* decode -> encode is byte-identical */
            n2 = simucap_encode(&d, out2);
            if (n2 != n || memcmp(out, out2, n) != 0) {
                mismatches++;
            }
        }
    }
    CHECK_EQ_U(mismatches, 0);
    CHECK_EQ_U(decoded, 300 * sizeof k_types);
}

/* Encoder output == reference frame (reference CRC + reference COBS) over a payload
 * laid out by hand from the SPEC tables. */
static void test_layout(void)
{
    uint8_t out[SIMUCAP_MAX_ENCODED_LEN], ref[SIMUCAP_MAX_ENCODED_LEN + 16];
    uint8_t pl[SIMUCAP_MAX_PAYLOAD];
    simucap_hello h;
    simucap_sample s;
    simucap_status st;
    simucap_pong pg;
    size_t n, rn;
    static const float quat[4] = {0.70710677f, 0.0f, -0.70710677f, 0.0f};
    static const float acc[3] = {0.1f, -9.80665f, 100.0f};
    float nanv[3];

    /* Hello: 2 sensors, name "ab" */
    memset(&h, 0, sizeof h);
    h.proto_major = 1;
    h.fw_major = 2;
    h.fw_minor = 3;
    h.fw_patch = 0x0405;
    h.device_id = 0x1122334455667788ull;
    h.sample_rate_hz = 100;
    h.capabilities = 0x00FF;
    h.world_frame = SIMUCAP_WORLD_ENU;
    h.sensor_count = 2;
    h.sites[0] = SIMUCAP_SITE_PELVIS;
    h.sites[1] = SIMUCAP_SITE_HEAD;
    h.name_len = 2;
    h.name[0] = 'a';
    h.name[1] = 'b';
    {
        static const uint8_t p[] = {1, 0, 2, 3, 0x05, 0x04, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33,
                                    0x22, 0x11, 100, 0, 0xFF, 0x00, 1, 2, 1, 2, 2, 'a', 'b'};
        n = simucap_encode_hello(9, &h, out);
        rn = ref_stream(1, SIMUCAP_T_HELLO, 9, p, sizeof p, ref);
        CHECK(n == rn && memcmp(out, ref, n) == 0);
    }

    /* Sample: 1 sensor, orientation + free acc, default exps, one NaN gyro */
    simucap_sample_init(&s, 0x0102030405060708ull, 1, SIMUCAP_F_ORIENTATION | SIMUCAP_F_FREE_ACC |
                                                       SIMUCAP_F_GYRO);
    CHECK(simucap_sample_set(&s, 0, SIMUCAP_F_ORIENTATION, quat) == 0);
    CHECK(simucap_sample_set(&s, 0, SIMUCAP_F_FREE_ACC, acc) == 0);
    nanv[0] = 1.0f;
    nanv[1] = bits_to_float(0x7FC00000u);
    nanv[2] = -1.0f;
    CHECK(simucap_sample_set(&s, 0, SIMUCAP_F_GYRO, nanv) == 0);
    CHECK(simucap_sample_set(&s, 0, 0x20, nanv) == -1);
    CHECK(simucap_sample_set(&s, 16, SIMUCAP_F_GYRO, nanv) == -1);
    s.sensors[0].valid |= SIMUCAP_VALID_SENSOR_ERROR;
    CHECK_EQ_U(s.sensors[0].valid, 0x83); /* orientation, free acc valid; gyro cleared; error */
    CHECK_EQ_U((uint16_t)s.sensors[0].orientation[0], 11585); /* 0.70710677 * 16384 = 11585.24 */
    CHECK(s.sensors[0].orientation[2] == -11585);
    CHECK_EQ_U((uint16_t)s.sensors[0].free_acc[0], 51);      /* 0.1 * 512 = 51.2 */
    CHECK(s.sensors[0].free_acc[1] == -5021);                /* -5020.8 */
    CHECK_EQ_U((uint16_t)s.sensors[0].free_acc[2], 32767);   /* 51200 clamps */
    CHECK_EQ_U((uint16_t)s.sensors[0].gyro[0], 1024);
    CHECK_EQ_U((uint16_t)s.sensors[0].gyro[1], 0);           /* NaN -> 0 */
    CHECK(s.sensors[0].gyro[2] == -1024);
    {
        static const uint8_t p[] = {0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, /* ts */
                                    1, 0x0B, 9, 8, 10, 4,                            /* hdr */
                                    0x83,                                            /* valid */
                                    0x41, 0x2D, 0, 0, 0xBF, 0xD2, 0, 0,              /* quat */
                                    0x33, 0, 0x63, 0xEC, 0xFF, 0x7F,                 /* acc */
                                    0x00, 0x04, 0, 0, 0x00, 0xFC};                   /* gyro */
        n = simucap_encode_sample(0xFFFF, &s, out);
        rn = ref_stream(1, SIMUCAP_T_SAMPLE, 0xFFFF, p, sizeof p, ref);
        CHECK(n == rn && memcmp(out, ref, n) == 0);
    }

    /* Status: 3 sensors */
    memset(&st, 0, sizeof st);
    st.timestamp_us = 1;
    st.battery_pct = 255;
    st.battery_mv = 3700;
    st.temperature_cdeg = -32768;
    st.dropped_samples = 0xDEADBEEFu;
    st.sensor_count = 3;
    st.sensor_errors[0] = 1;
    st.sensor_errors[2] = 0x0F;
    {
        static const uint8_t p[] = {1, 0, 0, 0, 0, 0, 0, 0, 255, 0x74, 0x0E, 0x00, 0x80,
                                    0xEF, 0xBE, 0xAD, 0xDE, 3, 1, 0, 0x0F};
        n = simucap_encode_status(3, &st, out);
        rn = ref_stream(1, SIMUCAP_T_STATUS, 3, p, sizeof p, ref);
        CHECK(n == rn && memcmp(out, ref, n) == 0);
    }
    pg.host_time_us = 0xAABBCCDDEEFF0011ull;
    pg.device_time_us = 5;
    {
        static const uint8_t p[] = {0x11, 0x00, 0xFF, 0xEE, 0xDD, 0xCC, 0xBB, 0xAA,
                                    5,    0,    0,    0,    0,    0,    0,    0};
        n = simucap_encode_pong(0, &pg, out);
        rn = ref_stream(1, SIMUCAP_T_PONG, 0, p, sizeof p, ref);
        CHECK(n == rn && memcmp(out, ref, n) == 0);
    }
    {
        static const uint8_t p[] = {0x3F, 0x00};
        n = simucap_encode_command(1, SIMUCAP_T_HEADING_RESET, 0x3F, out);
        rn = ref_stream(1, SIMUCAP_T_HEADING_RESET, 1, p, 2, ref);
        CHECK(n == rn && memcmp(out, ref, n) == 0);
        n = simucap_encode_command(1, SIMUCAP_T_SET_RATE, 63, out);
        rn = ref_stream(1, SIMUCAP_T_SET_RATE, 1, p, 2, ref);
        CHECK(n == rn && memcmp(out, ref, n) == 0);
    }
    /* Largest frame: 504-byte payload, all non-zero -> 516 bytes on the wire. */
    memset(pl, 0xA5, sizeof pl);
    n = simucap_encode_raw(0x0101, 0x7E, pl, SIMUCAP_MAX_PAYLOAD, out);
    rn = ref_stream(1, 0x7E, 0x0101, pl, SIMUCAP_MAX_PAYLOAD, ref);
    CHECK(n == rn && memcmp(out, ref, n) == 0);
    CHECK_EQ_U(n, SIMUCAP_MAX_ENCODED_LEN);
    memset(pl, 0, sizeof pl);
    n = simucap_encode_raw(0, 0x7E, pl, SIMUCAP_MAX_PAYLOAD, out);
    rn = ref_stream(1, 0x7E, 0, pl, SIMUCAP_MAX_PAYLOAD, ref);
    CHECK(n == rn && memcmp(out, ref, n) == 0);
}

static void test_encoder_rejects(void)
{
    uint8_t out[SIMUCAP_MAX_ENCODED_LEN];
    uint8_t pl[SIMUCAP_MAX_PAYLOAD + 1];
    simucap_msg m;

    memset(pl, 1, sizeof pl);
    CHECK_EQ_U(simucap_encode_raw(0, 0x10, pl, SIMUCAP_MAX_PAYLOAD + 1, out), 0);
    CHECK(simucap_encode_raw(0, 0x10, pl, SIMUCAP_MAX_PAYLOAD, out) > 0);
    CHECK(simucap_encode_raw(0, 0x10, NULL, 0, out) > 0);

    random_msg(SIMUCAP_T_SAMPLE, &m);
    m.u.sample.sensor_count = 0;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.sample.sensor_count = 17;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.sample.sensor_count = 1;
    m.u.sample.fields = 0x21;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.sample.fields = 0x01;
    m.u.sample.gyro_exp = 16;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.sample.gyro_exp = 15;
    CHECK(simucap_encode(&m, out) > 0);
    /* all five fields: 14 sensors fit (476 bytes), 15 do not (509 > 504) */
    m.u.sample.fields = SIMUCAP_F_ALL;
    m.u.sample.sensor_count = 14;
    CHECK(simucap_encode(&m, out) > 0);
    m.u.sample.sensor_count = 15;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.sample.sensor_count = 16;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    /* 16 sensors, orientation + free acc: 14 + 16 * 15 = 254 bytes */
    m.u.sample.fields = SIMUCAP_F_ORIENTATION | SIMUCAP_F_FREE_ACC;
    CHECK(simucap_encode(&m, out) > 0);

    random_msg(SIMUCAP_T_HELLO, &m);
    m.u.hello.name_len = 33;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.hello.name_len = 32;
    m.u.hello.sensor_count = 0;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.hello.sensor_count = 16;
    m.u.hello.world_frame = 3;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.hello.world_frame = 2;
    CHECK(simucap_encode(&m, out) > 0);

    random_msg(SIMUCAP_T_STATUS, &m);
    m.u.status.sensor_count = 17;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
    m.u.status.sensor_count = 0;
    CHECK(simucap_encode(&m, out) > 0);
    m.u.status.battery_pct = 101;
    CHECK_EQ_U(simucap_encode(&m, out), 0);

    random_msg(SIMUCAP_T_ACK, &m);
    m.u.ack.result = 5;
    CHECK_EQ_U(simucap_encode(&m, out), 0);

    CHECK_EQ_U(simucap_encode_command(0, SIMUCAP_T_SET_RATE, 0, out), 0);
    CHECK_EQ_U(simucap_encode_command(0, SIMUCAP_T_SET_RATE, 0x10000, out), 0); /* (u16) 0 */
    CHECK_EQ_U(simucap_encode_command(0, SIMUCAP_T_HELLO, 0, out), 0);
    CHECK_EQ_U(simucap_encode_command(0, 0x86, 0, out), 0);
    m.type = 0x42;
    CHECK_EQ_U(simucap_encode(&m, out), 0);
}

/* ---- decoder classification ------------------------------------------------------------ */

static simucap_result classify(uint8_t version, uint8_t type, const uint8_t *p, size_t plen)
{
    uint8_t s[1100];
    size_t n = ref_stream(version, type, 42, p, plen, s);
    return decode_one(s, n, NULL);
}

static void test_classification(void)
{
    uint8_t s[1100], frame[1100];
    uint8_t pl[600];
    simucap_msg m;
    size_t n, i;

    /* crc: flip one payload bit, keep COBS valid */
    n = ref_frame(1, SIMUCAP_T_PING, 5, (const uint8_t *)"\x01\x02\x03\x04\x05\x06\x07\x08", 8,
                  frame);
    frame[6] ^= 0x40;
    n = ref_cobs_frame(frame, n, s);
    CHECK(decode_one(s, n, &m) == SIMUCAP_ERR_CRC);
    /* crc: wrong CRC byte */
    n = ref_frame(1, SIMUCAP_T_START, 5, NULL, 0, frame);
    frame[7] ^= 0x01;
    n = ref_cobs_frame(frame, n, s);
    CHECK(decode_one(s, n, NULL) == SIMUCAP_ERR_CRC);

    /* cobs: code byte pointing past the delimiter */
    {
        static const uint8_t bad[] = {0x05, 0x01, 0x02, 0x00};
        static const uint8_t bad2[] = {0x09, 0x01, 0x80, 0x01, 0x00};
        CHECK(decode_one(bad, sizeof bad, NULL) == SIMUCAP_ERR_COBS);
        CHECK(decode_one(bad2, sizeof bad2, NULL) == SIMUCAP_ERR_COBS);
    }
    /* cobs: a valid frame whose last byte was lost */
    n = ref_stream(1, SIMUCAP_T_START, 0, NULL, 0, s);
    s[n - 2] = 0;
    CHECK(decode_one(s, n - 1, NULL) == SIMUCAP_ERR_COBS);

    /* short: 0..7 bytes */
    for (i = 0; i < 8; i++) {
        memset(frame, 0x11, i);
        n = ref_cobs_frame(frame, i, s);
        CHECK(decode_one(s, n, NULL) == SIMUCAP_ERR_SHORT);
    }
    /* 8 bytes is the shortest frame */
    CHECK(classify(1, SIMUCAP_T_START, NULL, 0) == SIMUCAP_OK);

    /* oversize: 513 decoded bytes (COBS-valid), and a long run of garbage */
    memset(frame, 0x22, 513);
    n = ref_cobs_frame(frame, 513, s);
    CHECK(decode_one(s, n, NULL) == SIMUCAP_ERR_OVERSIZE);
    memset(s, 0x33, 1000);
    s[1000] = 0;
    CHECK(decode_one(s, 1001, NULL) == SIMUCAP_ERR_OVERSIZE);
    /* oversize is reported before the delimiter arrives, once per frame */
    {
        simucap_dec d;
        simucap_msg mm;
        simucap_result r;
        size_t used;
        simucap_dec_init(&d);
        used = simucap_dec_feed(&d, s, 1000, &mm, &r);
        CHECK(r == SIMUCAP_ERR_OVERSIZE && used < 1000);
        used += simucap_dec_feed(&d, s + used, 1001 - used, &mm, &r);
        CHECK(r == SIMUCAP_NEED_MORE && used == 1001);
        CHECK_EQ_U(d.stats.oversize, 1);
        n = simucap_encode_command(1, SIMUCAP_T_STOP, 0, s);
        CHECK_EQ_U(simucap_dec_feed(&d, s, n, &mm, &r), n);
        CHECK(r == SIMUCAP_OK);
    }
    /* The oversize rule is on the encoding (> 515 bytes before the 0x00, as the
     * Rust decoder); a shorter encoding that decodes to > 512 bytes is oversize
     * only if its COBS is valid, else a COBS error. 257 blocks "02 xx" = 514
     * encoded bytes decode to 257 * 2 - 1 = 513 bytes. */
    for (i = 0; i < 257; i++) {
        s[2 * i] = 0x02;
        s[2 * i + 1] = 0x66;
    }
    s[514] = 0;
    CHECK(decode_one(s, 515, NULL) == SIMUCAP_ERR_OVERSIZE);
    s[514] = 0x05; /* a block that never completes: 515 encoded bytes */
    s[515] = 0;
    CHECK(decode_one(s, 516, NULL) == SIMUCAP_ERR_COBS);
    s[515] = 0x01; /* 516 encoded bytes */
    s[516] = 0;
    CHECK(decode_one(s, 517, NULL) == SIMUCAP_ERR_OVERSIZE);
    /* exactly 512 decoded bytes is fine (unknown type 0x7F: skipped) */
    memset(pl, 0x44, 504);
    CHECK(classify(1, 0x7F, pl, 504) == SIMUCAP_UNKNOWN);

    /* version */
    CHECK(classify(0, SIMUCAP_T_START, NULL, 0) == SIMUCAP_ERR_VERSION);
    CHECK(classify(2, SIMUCAP_T_START, NULL, 0) == SIMUCAP_ERR_VERSION);
    CHECK(classify(255, 0x42, NULL, 0) == SIMUCAP_ERR_VERSION);

    /* unknown types, including ones with payloads */
    CHECK(classify(1, 0x00, NULL, 0) == SIMUCAP_UNKNOWN);
    CHECK(classify(1, 0x06, pl, 3) == SIMUCAP_UNKNOWN);
    CHECK(classify(1, 0x7F, NULL, 0) == SIMUCAP_UNKNOWN);
    CHECK(classify(1, 0x86, NULL, 0) == SIMUCAP_UNKNOWN);
    CHECK(classify(1, 0xFF, pl, 10) == SIMUCAP_UNKNOWN);

    /* truncated: each fixed-size type one byte short */
    memset(pl, 0, sizeof pl);
    CHECK(classify(1, SIMUCAP_T_ACK, pl, 3) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_PONG, pl, 15) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_SET_RATE, pl, 1) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_HEADING_RESET, pl, 0) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_PING, pl, 7) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 19) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 13) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 17) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 18) == SIMUCAP_OK); /* 0 sensors */

    /* Hello: world_frame, sensor_count, name_len; truncation of sites and name */
    memset(pl, 0, sizeof pl);
    pl[19] = 2;           /* 2 sensors */
    pl[22] = 3;           /* name_len 3 */
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 26) == SIMUCAP_OK);            /* 21 + 2 + 3 */
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 31) == SIMUCAP_OK);            /* trailing bytes */
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 25) == SIMUCAP_ERR_TRUNCATED); /* name cut */
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 22) == SIMUCAP_ERR_TRUNCATED); /* no name_len */
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 21) == SIMUCAP_ERR_TRUNCATED); /* sites cut */
    pl[18] = 3;
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 26) == SIMUCAP_ERR_INVALID);
    pl[18] = 2;
    pl[19] = 0;
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 26) == SIMUCAP_ERR_INVALID);
    pl[19] = 17;
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 60) == SIMUCAP_ERR_INVALID);
    pl[19] = 17;
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 20) == SIMUCAP_ERR_INVALID); /* count before length */
    pl[19] = 2;
    pl[22] = 33;
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 60) == SIMUCAP_ERR_INVALID);
    pl[22] = 32;
    CHECK(classify(1, SIMUCAP_T_HELLO, pl, 55) == SIMUCAP_OK);
    /* reserved site codes decode as other */
    pl[20] = 7;
    pl[21] = 255;
    n = ref_stream(1, SIMUCAP_T_HELLO, 1, pl, 55, s);
    CHECK(decode_one(s, n, &m) == SIMUCAP_OK);
    CHECK(m.u.hello.sites[0] == SIMUCAP_SITE_OTHER && m.u.hello.sites[1] == SIMUCAP_SITE_OTHER);
    CHECK_EQ_U(m.u.hello.name_len, 32);

    /* Sample */
    memset(pl, 0, sizeof pl);
    pl[8] = 2;            /* 2 sensors */
    pl[9] = 0x03;         /* orientation + free acc: block 15 */
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 44) == SIMUCAP_OK);
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 43) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 50) == SIMUCAP_OK);  /* trailing bytes */
    pl[9] = 0x00;         /* no fields: 1-byte blocks */
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 16) == SIMUCAP_OK);
    pl[9] = 0x20;
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 44) == SIMUCAP_ERR_INVALID);
    pl[9] = 0x80;
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 44) == SIMUCAP_ERR_INVALID);
    pl[9] = 0x03;
    for (i = 10; i < 14; i++) {
        pl[i] = 16;
        CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 44) == SIMUCAP_ERR_INVALID);
        pl[i] = 15;
        CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 44) == SIMUCAP_OK);
    }
    pl[8] = 0;
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 44) == SIMUCAP_ERR_INVALID);
    pl[8] = 17;
    CHECK(classify(1, SIMUCAP_T_SAMPLE, pl, 14) == SIMUCAP_ERR_INVALID);
    /* valid bits of absent fields and bits 5-6 are dropped, bit 7 kept */
    pl[8] = 1;
    pl[14] = 0xFF;
    n = ref_stream(1, SIMUCAP_T_SAMPLE, 1, pl, 29, s);
    CHECK(decode_one(s, n, &m) == SIMUCAP_OK);
    CHECK_EQ_U(m.u.sample.sensors[0].valid, 0x83);

    /* Status and Ack ranges */
    memset(pl, 0, sizeof pl);
    pl[8] = 101;
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 18) == SIMUCAP_ERR_INVALID);
    pl[8] = 254;
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 18) == SIMUCAP_ERR_INVALID);
    pl[8] = 255;
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 18) == SIMUCAP_OK);
    pl[8] = 100;
    pl[17] = 16;
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 34) == SIMUCAP_OK);
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 33) == SIMUCAP_ERR_TRUNCATED);
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 35) == SIMUCAP_OK);
    pl[17] = 17;
    CHECK(classify(1, SIMUCAP_T_STATUS, pl, 40) == SIMUCAP_ERR_INVALID);
    memset(pl, 0, sizeof pl);
    pl[3] = 4;
    CHECK(classify(1, SIMUCAP_T_ACK, pl, 4) == SIMUCAP_OK);
    pl[3] = 5;
    CHECK(classify(1, SIMUCAP_T_ACK, pl, 4) == SIMUCAP_ERR_INVALID);
    /* Set rate: 0 Hz is out of range */
    CHECK(classify(1, SIMUCAP_T_SET_RATE, pl, 2) == SIMUCAP_ERR_INVALID);
    pl[0] = 1;
    CHECK(classify(1, SIMUCAP_T_SET_RATE, pl, 2) == SIMUCAP_OK);
    pl[0] = 0;
    /* empty-payload commands accept (and ignore) extension bytes */
    CHECK(classify(1, SIMUCAP_T_GET_INFO, pl, 7) == SIMUCAP_OK);

    /* header fields are reported for errors too */
    n = ref_stream(1, SIMUCAP_T_PONG, 0xBEEF, pl, 3, s);
    CHECK(decode_one(s, n, &m) == SIMUCAP_ERR_TRUNCATED);
    CHECK_EQ_U(m.type, SIMUCAP_T_PONG);
    CHECK_EQ_U(m.seq, 0xBEEF);
    CHECK_EQ_U(m.payload_len, 3);

    /* simucap_decode_frame on an un-COBSed frame */
    n = ref_frame(1, SIMUCAP_T_SET_RATE, 77, (const uint8_t *)"\xC8\x00", 2, frame);
    CHECK(simucap_decode_frame(frame, n, &m) == SIMUCAP_OK);
    CHECK_EQ_U(m.u.rate_hz, 200);
    CHECK(simucap_decode_frame(frame, 7, &m) == SIMUCAP_ERR_SHORT);
    CHECK(simucap_decode_frame(frame, 513, &m) == SIMUCAP_ERR_OVERSIZE);

    CHECK(strcmp(simucap_result_name(SIMUCAP_ERR_TRUNCATED), "truncated") == 0);
    CHECK(strcmp(simucap_result_name((simucap_result)99), "?") == 0);
}

/* ---- streaming behaviour ---------------------------------------------------------------- */

static void test_streaming(void)
{
    static uint8_t stream[64 * SIMUCAP_MAX_ENCODED_LEN];
    static simucap_msg sent[64];
    simucap_dec d;
    size_t len = 0, i, chunk;
    uint8_t tmp[SIMUCAP_MAX_ENCODED_LEN];

    /* 40 random messages, with junk delimiters in between, seq 0..39 */
    for (i = 0; i < 40; i++) {
        size_t n;
        random_msg(k_types[rng_below(sizeof k_types)], &sent[i]);
        sent[i].seq = (uint16_t)i;
        n = simucap_encode(&sent[i], tmp);
        CHECK(n > 0);
        memcpy(stream + len, tmp, n);
        len += n;
        if (i % 5 == 0) {
            stream[len++] = 0; /* empty frames are ignored */
            stream[len++] = 0;
        }
    }
    for (chunk = 0; chunk <= 3; chunk++) {
        /* chunk 0: random chunking; 1: byte by byte; 2: 64-byte chunks; 3: all at once */
        size_t c = chunk == 0 ? 0 : chunk == 1 ? 1 : chunk == 2 ? 64 : len;
        unsigned long bad = 0;
        simucap_dec_init(&d);
        g_ev.n = 0;
        feed(&d, stream, len, c, &g_ev);
        CHECK_EQ_U(g_ev.n, 40);
        for (i = 0; i < g_ev.n && i < 40; i++) {
            sent[i].payload_len = g_ev.msg[i].payload_len;
            if (g_ev.res[i] != SIMUCAP_OK || !msg_equal(&g_ev.msg[i], &sent[i])) {
                bad++;
            }
        }
        CHECK_EQ_U(bad, 0);
        CHECK_EQ_U(d.stats.frames, 40);
        CHECK_EQ_U(d.stats.bytes, len);
        CHECK_EQ_U(d.stats.lost + d.stats.duplicates + d.stats.reordered, 0);
    }

    /* resynchronisation: garbage before a frame costs one error, then frames decode */
    {
        size_t n;
        uint8_t s2[600];
        memset(s2, 0x77, 20);
        n = simucap_encode_command(3, SIMUCAP_T_STOP, 0, s2 + 20);
        simucap_dec_init(&d);
        g_ev.n = 0;
        feed(&d, s2, 20 + n, 0, &g_ev);
        CHECK_EQ_U(g_ev.n, 1); /* garbage merges into the frame: one bad frame */
        /* after a delimiter, the next frame is clean */
        simucap_dec_init(&d);
        g_ev.n = 0;
        memset(s2, 0x77, 19);
        s2[19] = 0;
        feed(&d, s2, 20 + n, 0, &g_ev);
        CHECK_EQ_U(g_ev.n, 2);
        CHECK(g_ev.n == 2 && g_ev.res[1] == SIMUCAP_OK);
        CHECK(g_ev.n == 2 && g_ev.res[0] != SIMUCAP_OK);
    }

    /* UDP: a datagram that ends mid-frame drops the partial frame */
    {
        size_t n = simucap_encode_command(9, SIMUCAP_T_PING, 1234, tmp);
        simucap_msg m;
        simucap_result r;
        simucap_dec_init(&d);
        simucap_dec_feed(&d, tmp, n - 3, &m, &r);
        CHECK(r == SIMUCAP_NEED_MORE);
        CHECK(simucap_dec_end_datagram(&d) == SIMUCAP_ERR_COBS);
        CHECK(simucap_dec_end_datagram(&d) == SIMUCAP_NEED_MORE);
        CHECK_EQ_U(d.stats.cobs, 1);
        /* an oversize frame already reported is not counted again */
        {
            uint8_t big[600];
            memset(big, 0x42, sizeof big);
            simucap_dec_feed(&d, big, sizeof big, &m, &r);
            CHECK(r == SIMUCAP_ERR_OVERSIZE);
            simucap_dec_feed(&d, big, sizeof big, &m, &r);
            CHECK(r == SIMUCAP_NEED_MORE);
            CHECK(simucap_dec_end_datagram(&d) == SIMUCAP_NEED_MORE);
            CHECK_EQ_U(d.stats.cobs, 1);
            CHECK_EQ_U(d.stats.oversize, 1);
        }
        CHECK_EQ_U(simucap_dec_feed(&d, tmp, n, &m, &r), n);
        CHECK(r == SIMUCAP_OK && m.u.host_time_us == 1234);
    }
}

static void test_sequence(void)
{
    static const uint16_t seqs[] = {10,    11,     13, 13, 12, 14, 14, 20000, 40000,
                                    65535, 0,      1,  3,  2,  2,  4,  1000};
    /* 10 first; 11 ok; 13 gap(1); 13 dup; 12 reordered; 14 ok; 14 dup;
     * 20000 gap(19985); 40000 gap(19999); 65535 gap(25534); 0 ok (wrap); 1 ok;
     * 3 gap(1); 2 reordered; 2 reordered (a late copy of an older frame is not
     * "seq == last_seq"); 4 ok; 1000 gap(995) */
    uint8_t s[64 * 20];
    size_t len = 0, i;
    simucap_dec d;
    unsigned long dups = 0, oks = 0;

    for (i = 0; i < sizeof seqs / sizeof seqs[0]; i++) {
        len += simucap_encode_command(seqs[i], SIMUCAP_T_START, 0, s + len);
    }
    simucap_dec_init(&d);
    g_ev.n = 0;
    feed(&d, s, len, 0, &g_ev);
    CHECK_EQ_U(g_ev.n, sizeof seqs / sizeof seqs[0]);
    for (i = 0; i < g_ev.n; i++) {
        dups += g_ev.res[i] == SIMUCAP_DUPLICATE;
        oks += g_ev.res[i] == SIMUCAP_OK;
    }
    CHECK_EQ_U(dups, 2);
    CHECK_EQ_U(oks, 15);
    CHECK(g_ev.res[3] == SIMUCAP_DUPLICATE && g_ev.res[6] == SIMUCAP_DUPLICATE);
    CHECK_EQ_U(d.stats.duplicates, 2);
    CHECK_EQ_U(d.stats.gaps, 6);
    CHECK_EQ_U(d.stats.lost, 1 + 19985 + 19999 + 25534 + 1 + 995);
    CHECK_EQ_U(d.stats.reordered, 3);
    CHECK_EQ_U(d.stats.frames, 15);
    CHECK_EQ_U(d.last_seq, 1000);

    /* reset_seq: the next frame only sets last_seq */
    simucap_dec_reset_seq(&d);
    len = simucap_encode_command(30000, SIMUCAP_T_START, 0, s);
    g_ev.n = 0;
    feed(&d, s, len, 0, &g_ev);
    CHECK_EQ_U(d.stats.gaps, 6);
    CHECK_EQ_U(d.last_seq, 30000);

    /* a Hello restarts the accounting: no gap, no duplicate */
    {
        simucap_msg h;
        random_msg(SIMUCAP_T_HELLO, &h);
        simucap_dec_init(&d);
        len = simucap_encode_command(100, SIMUCAP_T_START, 0, s);
        h.seq = 7;
        len += simucap_encode(&h, s + len);
        len += simucap_encode(&h, s + len); /* same seq again: still not a duplicate */
        len += simucap_encode_command(8, SIMUCAP_T_STOP, 0, s + len);
        g_ev.n = 0;
        feed(&d, s, len, 0, &g_ev);
        CHECK_EQ_U(g_ev.n, 4);
        CHECK_EQ_U(d.stats.frames, 4);
        CHECK_EQ_U(d.stats.gaps + d.stats.duplicates + d.stats.reordered, 0);
    }

    /* frames rejected before the header is trusted do not touch the sequence */
    simucap_dec_init(&d);
    len = simucap_encode_command(5, SIMUCAP_T_START, 0, s);
    s[2] ^= 0x01; /* corrupt: CRC (or COBS) error */
    g_ev.n = 0;
    feed(&d, s, len, 0, &g_ev);
    CHECK(g_ev.n == 1 && g_ev.res[0] != SIMUCAP_OK);
    CHECK_EQ_U(d.have_seq, 0);
}

/* ---- HID -------------------------------------------------------------------------------- */

static void test_hid(void)
{
    uint8_t stream[3 * SIMUCAP_MAX_ENCODED_LEN];
    uint8_t reports[40][SIMUCAP_HID_REPORT_LEN];
    size_t len = 0, off = 0, nr = 0, i, k;
    simucap_msg m;
    simucap_dec d;
    const uint8_t *bytes;
    size_t n;
    unsigned long bad = 0;

    for (i = 0; i < 3; i++) {
        random_msg(SIMUCAP_T_SAMPLE, &m);
        len += simucap_encode(&m, stream + len);
    }
    while (off < len) {
        size_t used = simucap_hid_wrap(stream + off, len - off, reports[nr]);
        CHECK(used >= 1 && used <= 63);
        for (k = 1 + used; k < SIMUCAP_HID_REPORT_LEN; k++) {
            bad += reports[nr][k] != 0; /* zero padding */
        }
        off += used;
        nr++;
    }
    CHECK_EQ_U(bad, 0);
    CHECK_EQ_U(nr, (len + 62) / 63);
    CHECK_EQ_U(simucap_hid_wrap(stream, 0, reports[nr]), 0);
    simucap_dec_init(&d);
    g_ev.n = 0;
    for (i = 0; i < nr; i++) {
        CHECK(simucap_hid_unwrap(reports[i], SIMUCAP_HID_REPORT_LEN, &bytes, &n) == SIMUCAP_OK);
        feed(&d, bytes, n, n, &g_ev);
    }
    CHECK_EQ_U(g_ev.n, 3);
    CHECK(g_ev.res[0] == SIMUCAP_OK && g_ev.res[1] == SIMUCAP_OK && g_ev.res[2] == SIMUCAP_OK);

    reports[0][0] = 0;
    CHECK(simucap_hid_unwrap(reports[0], 64, &bytes, &n) == SIMUCAP_ERR_HID);
    reports[0][0] = 64;
    CHECK(simucap_hid_unwrap(reports[0], 64, &bytes, &n) == SIMUCAP_ERR_HID);
    reports[0][0] = 63;
    CHECK(simucap_hid_unwrap(reports[0], 64, &bytes, &n) == SIMUCAP_OK);
    CHECK(simucap_hid_unwrap(reports[0], 40, &bytes, &n) == SIMUCAP_ERR_HID);
    CHECK(simucap_hid_unwrap(reports[0], 1, &bytes, &n) == SIMUCAP_ERR_HID);
}

/* ---- robustness: mutated streams (runs under ASan/UBSan in `make test`) ----------------- */

static void test_mutations(void)
{
    uint8_t base[8 * SIMUCAP_MAX_ENCODED_LEN];
    uint8_t mut[8 * SIMUCAP_MAX_ENCODED_LEN + 64];
    size_t blen = 0, i, iter;
    simucap_msg m;
    simucap_dec d;
    unsigned long bad = 0;

    for (i = 0; i < 8; i++) {
        random_msg(k_types[rng_below(sizeof k_types)], &m);
        blen += simucap_encode(&m, base + blen);
    }
    for (iter = 0; iter < 3000; iter++) {
        size_t mlen = blen, k, nmut = 1 + rng_below(8);
        unsigned long results;
        memcpy(mut, base, blen);
        for (k = 0; k < nmut; k++) {
            size_t at = rng_below((uint32_t)mlen);
            switch (rng_below(4)) {
            case 0: mut[at] ^= (uint8_t)(1u << rng_below(8)); break; /* bit flip */
            case 1: mut[at] = (uint8_t)rng_next(); break;            /* byte */
            case 2: /* drop a byte */
                memmove(mut + at, mut + at + 1, mlen - at - 1);
                mlen--;
                break;
            default: /* insert a byte */
                memmove(mut + at + 1, mut + at, mlen - at);
                mut[at] = (uint8_t)rng_next();
                mlen++;
                break;
            }
        }
        simucap_dec_init(&d);
        g_ev.n = 0;
        feed(&d, mut, mlen, 0, &g_ev);
        results = d.stats.frames + d.stats.unknown + d.stats.crc + d.stats.cobs +
                  d.stats.short_frames + d.stats.oversize + d.stats.version + d.stats.truncated +
                  d.stats.invalid + d.stats.duplicates;
        if (results != g_ev.n || d.stats.bytes != mlen) {
            bad++;
        }
        /* every OK message re-encodes (it is in range) */
        for (k = 0; k < g_ev.n; k++) {
            uint8_t out[SIMUCAP_MAX_ENCODED_LEN];
            if (g_ev.res[k] == SIMUCAP_OK && simucap_encode(&g_ev.msg[k], out) == 0) {
                bad++;
            }
        }
    }
    CHECK_EQ_U(bad, 0);
}

int main(void)
{
    test_crc();
    test_cobs();
    test_cobs_decode_stage();
    test_quantize();
    test_dequantize();
    test_known_answers();
    test_roundtrip();
    test_layout();
    test_encoder_rejects();
    test_classification();
    test_streaming();
    test_sequence();
    test_hid();
    test_mutations();
#ifdef SIMUCAP_CRC_BITWISE
    return test_summary("unit (bitwise CRC)");
#else
    return test_summary("unit");
#endif
}
