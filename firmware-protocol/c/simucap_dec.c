/*
 * simucap_dec.c -- decoder: streaming COBS de-framing, frame checks, sequence
 * accounting, message payloads, dequantisation, HID unwrapping. See ../SPEC.md.
 *
 * (inputs) => (outputs): byte chunks of any size => one simucap_result per
 * frame (+ the decoded message for SIMUCAP_OK), counters in simucap_stats.
 *
 * Frame checks, in this order (SPEC §4.5 and §10, as the Rust crate, so both
 * implementations classify a frame with several faults the same way):
 *   0. more than 515 encoded bytes without a delimiter         -> ERR_OVERSIZE,
 *      reported at once; the rest of the frame up to its delimiter is dropped
 *   1. COBS: the delimiter arrived inside a block              -> ERR_COBS
 *   2. decoded length < 8 (header + crc)                       -> ERR_SHORT
 *   3. decoded length > 512                                    -> ERR_OVERSIZE
 *   4. CRC-32C over header + payload != trailing CRC           -> ERR_CRC
 *   5. version byte != 1                                       -> ERR_VERSION
 *   -- the header is now trusted: sequence accounting, duplicates dropped --
 *   6. unknown type                                            -> UNKNOWN (skipped)
 *   7. per type, in field order: payload shorter than the part
 *      needed so far -> ERR_TRUNCATED, field out of range -> ERR_INVALID.
 * Trailing bytes after the fields of a known type are ignored (forward
 * compatibility).
 */
#include "simucap_wire.h"

#include <string.h>

#include "simucap_internal.h"

/* ---- Dequantisation ------------------------------------------------------------------- */

/* q * 2^-exp as binary32, built from bits (exact: |q| <= 2^15 needs 16 of the
 * 24 significand bits, and 2^-30 <= |x| < 2^15 is well inside the normal range). */
float simucap_dequantize(int16_t q, unsigned exp)
{
    uint32_t a;
    uint32_t u;
    unsigned msb = 15;
    float x;

    if (q == 0) {
        return 0.0f;
    }
    a = q < 0 ? (uint32_t)(-(int32_t)q) : (uint32_t)q;
    while ((a & (1u << msb)) == 0u) {
        msb--;
    }
    u = ((uint32_t)(msb + 127u - exp) << 23) | ((a << (23u - msb)) & 0x7FFFFFu);
    if (q < 0) {
        u |= 0x80000000u;
    }
    memcpy(&x, &u, sizeof x);
    return x;
}

/* ---- Payloads (SPEC §6.1-6.6) ------------------------------------------------------- */

static simucap_result decode_hello(const uint8_t *p, size_t len, simucap_hello *h)
{
    size_t n;
    size_t i;

    if (len < 20u) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    if (p[18] > SIMUCAP_WORLD_NED || p[19] == 0u || p[19] > SIMUCAP_MAX_SENSORS) {
        return SIMUCAP_ERR_INVALID;
    }
    n = p[19];
    if (len < 21u + n) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    if (p[20 + n] > SIMUCAP_MAX_NAME_LEN) {
        return SIMUCAP_ERR_INVALID;
    }
    if (len < 21u + n + p[20 + n]) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    h->proto_major = p[0];
    h->proto_minor = p[1];
    h->fw_major = p[2];
    h->fw_minor = p[3];
    h->fw_patch = simucap_rd16(p + 4);
    h->device_id = simucap_rd64(p + 6);
    h->sample_rate_hz = simucap_rd16(p + 14);
    h->capabilities = simucap_rd16(p + 16);
    h->world_frame = p[18];
    h->sensor_count = (uint8_t)n;
    for (i = 0; i < n; i++) {
        uint8_t site = p[20 + i];
        h->sites[i] = site > SIMUCAP_SITE_RIGHT_LOWER_LEG ? (uint8_t)SIMUCAP_SITE_OTHER : site;
    }
    h->name_len = p[20 + n];
    memcpy(h->name, p + 21 + n, h->name_len);
    return SIMUCAP_OK;
}

static const uint8_t *get_i16s(const uint8_t *p, int16_t *v, unsigned n)
{
    unsigned k;
    for (k = 0; k < n; k++) {
        v[k] = (int16_t)simucap_rd16(p);
        p += 2;
    }
    return p;
}

static simucap_result decode_sample(const uint8_t *p, size_t len, simucap_sample *s)
{
    unsigned n;
    unsigned i;
    uint8_t f;

    if (len < 14u) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    n = p[8];
    f = p[9];
    if (n == 0u || n > SIMUCAP_MAX_SENSORS || (f & (uint8_t)~SIMUCAP_F_ALL) != 0u ||
        p[10] > SIMUCAP_MAX_EXP || p[11] > SIMUCAP_MAX_EXP || p[12] > SIMUCAP_MAX_EXP ||
        p[13] > SIMUCAP_MAX_EXP) {
        return SIMUCAP_ERR_INVALID;
    }
    if (len < 14u + n * simucap_sample_block_len(f)) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    s->timestamp_us = simucap_rd64(p);
    s->sensor_count = (uint8_t)n;
    s->fields = f;
    s->acc_exp = p[10];
    s->raw_acc_exp = p[11];
    s->gyro_exp = p[12];
    s->mag_exp = p[13];
    p += 14;
    for (i = 0; i < n; i++) {
        simucap_sensor *b = &s->sensors[i];
        /* valid bits of absent fields and reserved bits 5-6 are dropped */
        b->valid = (uint8_t)(*p++ & (f | SIMUCAP_VALID_SENSOR_ERROR));
        if (f & SIMUCAP_F_ORIENTATION) {
            p = get_i16s(p, b->orientation, 4);
        }
        if (f & SIMUCAP_F_FREE_ACC) {
            p = get_i16s(p, b->free_acc, 3);
        }
        if (f & SIMUCAP_F_RAW_ACC) {
            p = get_i16s(p, b->raw_acc, 3);
        }
        if (f & SIMUCAP_F_GYRO) {
            p = get_i16s(p, b->gyro, 3);
        }
        if (f & SIMUCAP_F_MAG) {
            p = get_i16s(p, b->mag, 3);
        }
    }
    return SIMUCAP_OK;
}

static simucap_result decode_status(const uint8_t *p, size_t len, simucap_status *s)
{
    size_t n;

    if (len < 18u) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    if ((p[8] > 100u && p[8] != 255u) || p[17] > SIMUCAP_MAX_SENSORS) {
        return SIMUCAP_ERR_INVALID;
    }
    n = p[17];
    if (len < 18u + n) {
        return SIMUCAP_ERR_TRUNCATED;
    }
    s->timestamp_us = simucap_rd64(p);
    s->battery_pct = p[8];
    s->battery_mv = simucap_rd16(p + 9);
    s->temperature_cdeg = (int16_t)simucap_rd16(p + 11);
    s->dropped_samples = simucap_rd32(p + 13);
    s->sensor_count = (uint8_t)n;
    memcpy(s->sensor_errors, p + 18, n);
    return SIMUCAP_OK;
}

simucap_result simucap_decode_payload(uint8_t type, const uint8_t *p, size_t len,
                                      simucap_msg *msg)
{
    memset(&msg->u, 0, sizeof msg->u);
    switch (type) {
    case SIMUCAP_T_HELLO:
        return decode_hello(p, len, &msg->u.hello);
    case SIMUCAP_T_SAMPLE:
        return decode_sample(p, len, &msg->u.sample);
    case SIMUCAP_T_STATUS:
        return decode_status(p, len, &msg->u.status);
    case SIMUCAP_T_ACK:
        if (len < 4u) {
            return SIMUCAP_ERR_TRUNCATED;
        }
        if (p[3] > SIMUCAP_ACK_FAILED) {
            return SIMUCAP_ERR_INVALID;
        }
        msg->u.ack.cmd_type = p[0];
        msg->u.ack.cmd_seq = simucap_rd16(p + 1);
        msg->u.ack.result = p[3];
        return SIMUCAP_OK;
    case SIMUCAP_T_PONG:
        if (len < 16u) {
            return SIMUCAP_ERR_TRUNCATED;
        }
        msg->u.pong.host_time_us = simucap_rd64(p);
        msg->u.pong.device_time_us = simucap_rd64(p + 8);
        return SIMUCAP_OK;
    case SIMUCAP_T_START:
    case SIMUCAP_T_STOP:
    case SIMUCAP_T_GET_INFO:
        return SIMUCAP_OK;
    case SIMUCAP_T_SET_RATE:
        if (len < 2u) {
            return SIMUCAP_ERR_TRUNCATED;
        }
        msg->u.rate_hz = simucap_rd16(p);
        return msg->u.rate_hz == 0u ? SIMUCAP_ERR_INVALID : SIMUCAP_OK;
    case SIMUCAP_T_HEADING_RESET:
        if (len < 2u) {
            return SIMUCAP_ERR_TRUNCATED;
        }
        msg->u.sensor_mask = simucap_rd16(p);
        return SIMUCAP_OK;
    case SIMUCAP_T_PING:
        if (len < 8u) {
            return SIMUCAP_ERR_TRUNCATED;
        }
        msg->u.host_time_us = simucap_rd64(p);
        return SIMUCAP_OK;
    default:
        return SIMUCAP_UNKNOWN;
    }
}

/* ---- Frames (SPEC §4.5) ------------------------------------------------------------- */

/* Steps 2-5 above; fills the header fields of msg when len >= 8. */
static simucap_result check_frame(const uint8_t *f, size_t len, simucap_msg *msg)
{
    if (len < SIMUCAP_HEADER_LEN + SIMUCAP_CRC_LEN) {
        return SIMUCAP_ERR_SHORT;
    }
    if (len > SIMUCAP_MAX_FRAME_LEN) {
        return SIMUCAP_ERR_OVERSIZE;
    }
    msg->type = f[1];
    msg->seq = simucap_rd16(f + 2);
    msg->payload_len = (uint16_t)(len - SIMUCAP_HEADER_LEN - SIMUCAP_CRC_LEN);
    if (simucap_crc32c(f, len - SIMUCAP_CRC_LEN) != simucap_rd32(f + len - SIMUCAP_CRC_LEN)) {
        return SIMUCAP_ERR_CRC;
    }
    if (f[0] != SIMUCAP_PROTO_MAJOR) {
        return SIMUCAP_ERR_VERSION;
    }
    return SIMUCAP_OK;
}

simucap_result simucap_decode_frame(const uint8_t *frame, size_t len, simucap_msg *msg)
{
    simucap_result r = check_frame(frame, len, msg);
    if (r != SIMUCAP_OK) {
        return r;
    }
    return simucap_decode_payload(msg->type, frame + SIMUCAP_HEADER_LEN, msg->payload_len, msg);
}

const char *simucap_result_name(simucap_result r)
{
    static const char *const names[] = {"need_more", "ok",      "unknown",  "duplicate",
                                        "crc",       "cobs",    "short",    "oversize",
                                        "version",   "truncated", "invalid", "hid"};
    return (unsigned)r < sizeof names / sizeof names[0] ? names[r] : "?";
}

/* ---- Streaming decoder (SPEC §5.1, §8, §10) ------------------------------------------ */

static void reset_framing(simucap_dec *d)
{
    d->len = 0;
    d->enc_len = 0;
    d->code = 0;
    d->remaining = 0;
    d->too_long = 0;
    d->discarding = 0;
}

void simucap_dec_init(simucap_dec *d)
{
    memset(d, 0, sizeof *d);
}

void simucap_dec_reset_seq(simucap_dec *d)
{
    d->have_seq = 0;
}

/* Append one decoded byte (beyond 512 only the fact is kept). */
static void push(simucap_dec *d, uint8_t b)
{
    if (d->len >= SIMUCAP_MAX_FRAME_LEN) {
        d->too_long = 1;
    } else {
        d->buf[d->len++] = b;
    }
}

/*
 * SPEC §8.2: expected = last + 1, d = seq - expected (mod 2^16);
 * d == 0 in order; 0 < d < 32768: d frames lost; seq == last: duplicate;
 * otherwise reordered (late). last_seq only moves forward (in order or after
 * a gap), so a late frame neither moves it back nor opens a false gap.
 * A Hello restarts the accounting (the device may have rebooted), as in the
 * Rust crate. Returns nonzero for a duplicate.
 */
static int account_seq(simucap_dec *d, uint8_t type, uint16_t seq)
{
    uint16_t delta;

    if (!d->have_seq || type == SIMUCAP_T_HELLO) {
        d->have_seq = 1;
        d->last_seq = seq;
        return 0;
    }
    if (seq == d->last_seq) {
        d->stats.duplicates++;
        return 1;
    }
    delta = (uint16_t)(seq - (uint16_t)(d->last_seq + 1u));
    if (delta < 32768u) {
        if (delta != 0u) {
            d->stats.gaps++;
            d->stats.lost += delta;
        }
        d->last_seq = seq;
    } else {
        d->stats.reordered++;
    }
    return 0;
}

static simucap_result end_frame(simucap_dec *d, simucap_msg *msg)
{
    simucap_result r;
    simucap_stats *st = &d->stats;

    if (d->remaining != 0u) {
        r = SIMUCAP_ERR_COBS;
    } else if (d->too_long) {
        r = SIMUCAP_ERR_OVERSIZE;
    } else {
        r = check_frame(d->buf, d->len, msg);
        if (r == SIMUCAP_OK) {
            if (account_seq(d, msg->type, msg->seq)) {
                return SIMUCAP_DUPLICATE;
            }
            r = simucap_decode_payload(msg->type, d->buf + SIMUCAP_HEADER_LEN, msg->payload_len,
                                       msg);
        }
    }
    switch (r) {
    case SIMUCAP_OK: st->frames++; break;
    case SIMUCAP_UNKNOWN: st->unknown++; break;
    case SIMUCAP_ERR_CRC: st->crc++; break;
    case SIMUCAP_ERR_COBS: st->cobs++; break;
    case SIMUCAP_ERR_SHORT: st->short_frames++; break;
    case SIMUCAP_ERR_OVERSIZE: st->oversize++; break;
    case SIMUCAP_ERR_VERSION: st->version++; break;
    case SIMUCAP_ERR_TRUNCATED: st->truncated++; break;
    default: st->invalid++; break;
    }
    return r;
}

size_t simucap_dec_feed(simucap_dec *d, const uint8_t *data, size_t len, simucap_msg *msg,
                        simucap_result *res)
{
    size_t i;

    *res = SIMUCAP_NEED_MORE;
    for (i = 0; i < len; i++) {
        uint8_t b = data[i];
        if (b == 0u) {
            if (d->enc_len != 0u && !d->discarding) {
                *res = end_frame(d, msg);
                reset_framing(d);
                d->stats.bytes += (uint32_t)(i + 1u);
                return i + 1u;
            }
            /* an empty frame (back-to-back delimiters), or the end of an
             * oversize frame already reported */
            reset_framing(d);
            continue;
        }
        if (d->discarding) {
            continue;
        }
        if (++d->enc_len > SIMUCAP_MAX_ENCODED_LEN - 1u) {
            /* Reported now, without waiting for the delimiter (as the Rust
             * decoder does); the rest of the frame is dropped silently. */
            d->discarding = 1;
            d->stats.oversize++;
            *res = SIMUCAP_ERR_OVERSIZE;
            d->stats.bytes += (uint32_t)(i + 1u);
            return i + 1u;
        }
        if (d->remaining == 0u) {
            /* a code byte: the previous block (if any, and not a full one) ended in a zero */
            if (d->code != 0u && d->code != 0xFFu) {
                push(d, 0);
            }
            d->code = b;
            d->remaining = (uint8_t)(b - 1u);
        } else {
            push(d, b);
            d->remaining--;
        }
    }
    d->stats.bytes += (uint32_t)len;
    return len;
}

simucap_result simucap_dec_end_datagram(simucap_dec *d)
{
    if (d->enc_len == 0u || d->discarding) {
        reset_framing(d);
        return SIMUCAP_NEED_MORE;
    }
    reset_framing(d);
    d->stats.cobs++;
    return SIMUCAP_ERR_COBS;
}

/* ---- HID (SPEC §5.3) ----------------------------------------------------------------- */

simucap_result simucap_hid_unwrap(const uint8_t *report, size_t report_len,
                                  const uint8_t **bytes, size_t *n)
{
    size_t k;
    if (report_len < 2u) {
        return SIMUCAP_ERR_HID;
    }
    k = report[0];
    if (k == 0u || k > SIMUCAP_HID_MAX_DATA || k > report_len - 1u) {
        return SIMUCAP_ERR_HID;
    }
    *bytes = report + 1;
    *n = k;
    return SIMUCAP_OK;
}
