/*
 * simucap_enc.c -- encoder: quantisation, message payloads, frame sealing
 * (header, CRC-32C, COBS, delimiter) and HID wrapping. See ../SPEC.md.
 *
 * (inputs) => (outputs): message struct + seq => one stream frame in `out`
 * (<= SIMUCAP_MAX_ENCODED_LEN bytes, ending in 0x00).
 *
 * The payload is written straight into the caller's output buffer at offset
 * SIMUCAP_COBS_SLACK + 4, the header in front of it, the CRC behind it, and
 * the whole frame is then COBS-encoded in place towards the start of the
 * buffer. One 516-byte buffer is all the RAM an encoder needs.
 */
#include "simucap_wire.h"

#include <string.h>

#include "simucap_internal.h"

/* ---- Quantisation (SPEC §7.1) ---------------------------------------------------- */

/*
 * q = clamp(round_half_away_from_zero(x * 2^e), -32768, 32767), NaN/inf -> 0.
 *
 * Computed exactly on the binary32 bit pattern instead of with float
 * arithmetic. This gives the same result as the binary32 computation because
 * x * 2^e is exact in binary32 for 0 <= e <= 15 (only the exponent changes;
 * overflow to inf clamps the same way as the exact value does, and e >= 0
 * cannot underflow), and round-half-away-from-zero of an exact value is
 * exactly what the integer shift below computes. A finite x is
 * (-1)^s * m * 2^(E - 150) with m the 24-bit significand (E = biased exponent;
 * for subnormals m has no hidden bit and E = 1), so x * 2^e = m * 2^(E - 150 + e).
 */
int16_t simucap_quantize(float x, unsigned exp, uint8_t *finite)
{
    uint32_t u;
    uint32_t bexp;
    uint32_t m;
    int32_t shift;
    uint32_t mag;

    memcpy(&u, &x, sizeof u);
    bexp = (u >> 23) & 0xFFu;
    m = u & 0x7FFFFFu;
    if (bexp == 0xFFu) { /* NaN or +-inf */
        if (finite != NULL) {
            *finite = 0;
        }
        return 0;
    }
    if (bexp == 0u) {
        bexp = 1u; /* subnormal (or zero): no hidden bit */
    } else {
        m |= 0x800000u;
    }
    shift = (int32_t)bexp - 150 + (int32_t)exp;
    if (m == 0u) {
        mag = 0u;
    } else if (shift >= 0) {
        mag = 0x10000u; /* only normals get here: |x * 2^e| >= 2^23, clamps */
    } else if (shift < -24) {
        mag = 0u; /* m * 2^shift < 2^24 * 2^-25 = 0.5 */
    } else {
        uint32_t sh = (uint32_t)(-shift);
        mag = (m + (1u << (sh - 1u))) >> sh; /* round half up on the magnitude */
    }
    if (u >> 31) {
        return mag >= 32768u ? (int16_t)-32768 : (int16_t)(-(int32_t)mag);
    }
    return mag >= 32767u ? (int16_t)32767 : (int16_t)mag;
}

void simucap_sample_init(simucap_sample *s, uint64_t timestamp_us, uint8_t sensor_count,
                         uint8_t fields)
{
    memset(s, 0, sizeof *s);
    s->timestamp_us = timestamp_us;
    s->sensor_count = sensor_count;
    s->fields = fields;
    s->acc_exp = 9;
    s->raw_acc_exp = 8;
    s->gyro_exp = 10;
    s->mag_exp = 4;
}

int simucap_sample_set(simucap_sample *s, unsigned i, uint8_t field, const float *values)
{
    simucap_sensor *b;
    int16_t *dst;
    unsigned n = 3;
    unsigned e;
    unsigned k;
    uint8_t ok = 1;

    if (i >= SIMUCAP_MAX_SENSORS) {
        return -1;
    }
    b = &s->sensors[i];
    switch (field) {
    case SIMUCAP_F_ORIENTATION:
        dst = b->orientation;
        n = 4;
        e = SIMUCAP_ORIENTATION_EXP;
        break;
    case SIMUCAP_F_FREE_ACC:
        dst = b->free_acc;
        e = s->acc_exp;
        break;
    case SIMUCAP_F_RAW_ACC:
        dst = b->raw_acc;
        e = s->raw_acc_exp;
        break;
    case SIMUCAP_F_GYRO:
        dst = b->gyro;
        e = s->gyro_exp;
        break;
    case SIMUCAP_F_MAG:
        dst = b->mag;
        e = s->mag_exp;
        break;
    default:
        return -1;
    }
    for (k = 0; k < n; k++) {
        dst[k] = simucap_quantize(values[k], e, &ok);
    }
    if (ok) {
        b->valid |= field;
    } else {
        b->valid &= (uint8_t)~field;
    }
    return 0;
}

/* ---- COBS and frame sealing (SPEC §4, §5.1) ---------------------------------------- */

/*
 * Canonical COBS (S. Cheshire, M. Baker, "Consistent Overhead Byte Stuffing",
 * IEEE/ACM Trans. Networking 7(2), 1999): a full 254-byte block is followed by
 * a new block only if more input follows (no empty trailing block), the form
 * the SPEC and the Rust crate fix.
 *
 * In place: the n input bytes sit at buf[SLACK .. SLACK + n), the output is
 * written from buf[0]. When input byte i is read, the output position is
 * i + 1 + (number of 254-byte splits so far) <= i + 3 for n <= 512, i.e. never
 * past the byte being read, so no unread input is overwritten. Returns the
 * encoded length (without delimiter).
 */
size_t simucap_cobs_encode_in_place(uint8_t *buf, size_t n)
{
    const uint8_t *in = buf + SIMUCAP_COBS_SLACK;
    size_t code_pos = 0;
    size_t o = 1;
    size_t i;
    uint8_t code = 1;

    for (i = 0; i < n; i++) {
        uint8_t b = in[i];
        if (b == 0u) {
            buf[code_pos] = code;
            code_pos = o++;
            code = 1;
        } else {
            buf[o++] = b;
            if (++code == 0xFFu && i + 1u < n) {
                buf[code_pos] = code;
                code_pos = o++;
                code = 1;
            }
        }
    }
    buf[code_pos] = code;
    return o;
}

/* The payload of every encoder starts here. */
#define PAYLOAD(out) ((out) + SIMUCAP_COBS_SLACK + SIMUCAP_HEADER_LEN)

/* Header + CRC around a payload of `plen` bytes already at PAYLOAD(out), then
 * COBS and the delimiter. */
static size_t seal(uint8_t *out, uint8_t type, uint16_t seq, size_t plen)
{
    uint8_t *frame = out + SIMUCAP_COBS_SLACK;
    size_t flen = SIMUCAP_HEADER_LEN + plen;
    size_t n;

    if (plen > SIMUCAP_MAX_PAYLOAD) {
        return 0;
    }
    frame[0] = SIMUCAP_PROTO_MAJOR;
    frame[1] = type;
    simucap_wr16(frame + 2, seq);
    simucap_wr32(frame + flen, simucap_crc32c(frame, flen));
    n = simucap_cobs_encode_in_place(out, flen + SIMUCAP_CRC_LEN);
    out[n] = 0;
    return n + 1u;
}

size_t simucap_encode_raw(uint16_t seq, uint8_t type, const uint8_t *payload, size_t len,
                          uint8_t *out)
{
    if (len > SIMUCAP_MAX_PAYLOAD) {
        return 0;
    }
    if (len > 0u) {
        memmove(PAYLOAD(out), payload, len);
    }
    return seal(out, type, seq, len);
}

/* ---- Messages (SPEC §6) ---------------------------------------------------------- */

size_t simucap_encode_hello(uint16_t seq, const simucap_hello *m, uint8_t *out)
{
    uint8_t *p = PAYLOAD(out);
    unsigned n = m->sensor_count;

    if (n == 0u || n > SIMUCAP_MAX_SENSORS || m->name_len > SIMUCAP_MAX_NAME_LEN ||
        m->world_frame > SIMUCAP_WORLD_NED) {
        return 0;
    }
    p[0] = m->proto_major;
    p[1] = m->proto_minor;
    p[2] = m->fw_major;
    p[3] = m->fw_minor;
    simucap_wr16(p + 4, m->fw_patch);
    simucap_wr64(p + 6, m->device_id);
    simucap_wr16(p + 14, m->sample_rate_hz);
    simucap_wr16(p + 16, m->capabilities);
    p[18] = m->world_frame;
    p[19] = (uint8_t)n;
    memcpy(p + 20, m->sites, n);
    p[20 + n] = m->name_len;
    memcpy(p + 21 + n, m->name, m->name_len);
    return seal(out, SIMUCAP_T_HELLO, seq, 21u + n + m->name_len);
}

static uint8_t *put_i16s(uint8_t *p, const int16_t *v, unsigned n)
{
    unsigned k;
    for (k = 0; k < n; k++) {
        p = simucap_wr16(p, (uint16_t)v[k]);
    }
    return p;
}

size_t simucap_encode_sample(uint16_t seq, const simucap_sample *m, uint8_t *out)
{
    uint8_t *p = PAYLOAD(out);
    unsigned n = m->sensor_count;
    uint8_t f = m->fields;
    size_t plen;
    unsigned i;

    if (n == 0u || n > SIMUCAP_MAX_SENSORS || (f & (uint8_t)~SIMUCAP_F_ALL) != 0u ||
        m->acc_exp > SIMUCAP_MAX_EXP || m->raw_acc_exp > SIMUCAP_MAX_EXP ||
        m->gyro_exp > SIMUCAP_MAX_EXP || m->mag_exp > SIMUCAP_MAX_EXP) {
        return 0;
    }
    plen = 14u + n * simucap_sample_block_len(f);
    if (plen > SIMUCAP_MAX_PAYLOAD) {
        return 0; /* e.g. 16 sensors with all five fields: 14 + 16 * 33 = 542 bytes */
    }
    p = simucap_wr64(p, m->timestamp_us);
    *p++ = (uint8_t)n;
    *p++ = f;
    *p++ = m->acc_exp;
    *p++ = m->raw_acc_exp;
    *p++ = m->gyro_exp;
    *p++ = m->mag_exp;
    for (i = 0; i < n; i++) {
        const simucap_sensor *s = &m->sensors[i];
        /* valid bits only for fields present, plus the error flag */
        *p++ = (uint8_t)(s->valid & (f | SIMUCAP_VALID_SENSOR_ERROR));
        if (f & SIMUCAP_F_ORIENTATION) {
            p = put_i16s(p, s->orientation, 4);
        }
        if (f & SIMUCAP_F_FREE_ACC) {
            p = put_i16s(p, s->free_acc, 3);
        }
        if (f & SIMUCAP_F_RAW_ACC) {
            p = put_i16s(p, s->raw_acc, 3);
        }
        if (f & SIMUCAP_F_GYRO) {
            p = put_i16s(p, s->gyro, 3);
        }
        if (f & SIMUCAP_F_MAG) {
            p = put_i16s(p, s->mag, 3);
        }
    }
    return seal(out, SIMUCAP_T_SAMPLE, seq, plen);
}

size_t simucap_encode_status(uint16_t seq, const simucap_status *m, uint8_t *out)
{
    uint8_t *p = PAYLOAD(out);
    unsigned n = m->sensor_count;

    if (n > SIMUCAP_MAX_SENSORS || (m->battery_pct > 100u && m->battery_pct != 255u)) {
        return 0;
    }
    simucap_wr64(p, m->timestamp_us);
    p[8] = m->battery_pct;
    simucap_wr16(p + 9, m->battery_mv);
    simucap_wr16(p + 11, (uint16_t)m->temperature_cdeg);
    simucap_wr32(p + 13, m->dropped_samples);
    p[17] = (uint8_t)n;
    memcpy(p + 18, m->sensor_errors, n);
    return seal(out, SIMUCAP_T_STATUS, seq, 18u + n);
}

size_t simucap_encode_ack(uint16_t seq, const simucap_ack *m, uint8_t *out)
{
    uint8_t *p = PAYLOAD(out);
    if (m->result > SIMUCAP_ACK_FAILED) {
        return 0;
    }
    p[0] = m->cmd_type;
    simucap_wr16(p + 1, m->cmd_seq);
    p[3] = m->result;
    return seal(out, SIMUCAP_T_ACK, seq, 4);
}

size_t simucap_encode_pong(uint16_t seq, const simucap_pong *m, uint8_t *out)
{
    uint8_t *p = PAYLOAD(out);
    simucap_wr64(p, m->host_time_us);
    simucap_wr64(p + 8, m->device_time_us);
    return seal(out, SIMUCAP_T_PONG, seq, 16);
}

size_t simucap_encode_command(uint16_t seq, uint8_t type, uint64_t arg, uint8_t *out)
{
    uint8_t *p = PAYLOAD(out);
    size_t plen;

    switch (type) {
    case SIMUCAP_T_START:
    case SIMUCAP_T_STOP:
    case SIMUCAP_T_GET_INFO:
        plen = 0;
        break;
    case SIMUCAP_T_SET_RATE:
        if ((uint16_t)arg == 0u) {
            return 0; /* rate 0 is out of range */
        }
        simucap_wr16(p, (uint16_t)arg);
        plen = 2;
        break;
    case SIMUCAP_T_HEADING_RESET:
        simucap_wr16(p, (uint16_t)arg);
        plen = 2;
        break;
    case SIMUCAP_T_PING:
        simucap_wr64(p, arg);
        plen = 8;
        break;
    default:
        return 0;
    }
    return seal(out, type, seq, plen);
}

size_t simucap_encode(const simucap_msg *msg, uint8_t *out)
{
    switch (msg->type) {
    case SIMUCAP_T_HELLO:
        return simucap_encode_hello(msg->seq, &msg->u.hello, out);
    case SIMUCAP_T_SAMPLE:
        return simucap_encode_sample(msg->seq, &msg->u.sample, out);
    case SIMUCAP_T_STATUS:
        return simucap_encode_status(msg->seq, &msg->u.status, out);
    case SIMUCAP_T_ACK:
        return simucap_encode_ack(msg->seq, &msg->u.ack, out);
    case SIMUCAP_T_PONG:
        return simucap_encode_pong(msg->seq, &msg->u.pong, out);
    case SIMUCAP_T_SET_RATE:
        return simucap_encode_command(msg->seq, msg->type, msg->u.rate_hz, out);
    case SIMUCAP_T_HEADING_RESET:
        return simucap_encode_command(msg->seq, msg->type, msg->u.sensor_mask, out);
    case SIMUCAP_T_PING:
        return simucap_encode_command(msg->seq, msg->type, msg->u.host_time_us, out);
    default:
        return simucap_encode_command(msg->seq, msg->type, 0, out);
    }
}

/* ---- HID (SPEC §5.3) --------------------------------------------------------------- */

size_t simucap_hid_wrap(const uint8_t *stream, size_t len, uint8_t report[SIMUCAP_HID_REPORT_LEN])
{
    size_t n = len < SIMUCAP_HID_MAX_DATA ? len : SIMUCAP_HID_MAX_DATA;
    if (n == 0u) {
        return 0;
    }
    report[0] = (uint8_t)n;
    memcpy(report + 1, stream, n);
    memset(report + 1 + n, 0, SIMUCAP_HID_MAX_DATA - n);
    return n;
}
