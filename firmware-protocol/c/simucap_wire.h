/*
 * simucap_wire.h -- C99 reference encoder and streaming decoder for the simucap
 * wire protocol, version 1.0 (see ../SPEC.md; section names below refer to it).
 *
 * Written for microcontrollers:
 *   - no heap, no global state: every buffer is provided by the caller;
 *   - no libc beyond <stdint.h>, <stddef.h> and <string.h> (memcpy/memset only);
 *   - no floating-point arithmetic inside the library: quantisation and
 *     dequantisation work on the IEEE-754 binary32 bit patterns with integer
 *     operations, so a soft-float Cortex-M0/M4 build links no float helpers;
 *   - encoder and decoder live in separate translation units
 *     (simucap_enc.c, simucap_dec.c, both using simucap_common.c), so a device
 *     that only sends pays only for the encoder. Build with
 *     -ffunction-sections and link with --gc-sections to drop unused message
 *     types as well.
 *
 * Byte order on the wire is little-endian throughout; the structs below hold
 * the decoded integer values exactly as they appear on the wire (quantised
 * i16 values for Sample, raw codes for enums) so that decode -> encode
 * reproduces a canonical frame byte for byte.
 */
#ifndef SIMUCAP_WIRE_H
#define SIMUCAP_WIRE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- Constants (SPEC §4, §5) ------------------------------------------------------- */

#define SIMUCAP_PROTO_MAJOR 1u
#define SIMUCAP_PROTO_MINOR 0u
#define SIMUCAP_HEADER_LEN 4u          /* version u8 | type u8 | seq u16 */
#define SIMUCAP_CRC_LEN 4u             /* CRC-32C, little-endian */
#define SIMUCAP_MAX_FRAME_LEN 512u     /* header + payload + crc */
#define SIMUCAP_MAX_PAYLOAD 504u
#define SIMUCAP_MAX_ENCODED_LEN 516u   /* COBS(512) = 515, plus the 0x00 delimiter */
#define SIMUCAP_MAX_SENSORS 16u
#define SIMUCAP_MAX_NAME_LEN 32u
#define SIMUCAP_HID_REPORT_LEN 64u
#define SIMUCAP_HID_MAX_DATA 63u       /* stream bytes per HID report */
#define SIMUCAP_MAX_EXP 15u            /* Sample *_exp fields */
#define SIMUCAP_ORIENTATION_EXP 14u    /* quaternions are Q14 */

/* Message types: 0x00-0x7F device -> host, 0x80-0xFF host -> device. */
enum {
    SIMUCAP_T_HELLO = 0x01,
    SIMUCAP_T_SAMPLE = 0x02,
    SIMUCAP_T_STATUS = 0x03,
    SIMUCAP_T_ACK = 0x04,
    SIMUCAP_T_PONG = 0x05,
    SIMUCAP_T_START = 0x80,
    SIMUCAP_T_STOP = 0x81,
    SIMUCAP_T_SET_RATE = 0x82,
    SIMUCAP_T_HEADING_RESET = 0x83,
    SIMUCAP_T_PING = 0x84,
    SIMUCAP_T_GET_INFO = 0x85
};

/* Sample `fields` bits and sensor-block `valid` bits (same bit per field). */
enum {
    SIMUCAP_F_ORIENTATION = 0x01,
    SIMUCAP_F_FREE_ACC = 0x02,
    SIMUCAP_F_RAW_ACC = 0x04,
    SIMUCAP_F_GYRO = 0x08,
    SIMUCAP_F_MAG = 0x10,
    SIMUCAP_F_ALL = 0x1F,
    SIMUCAP_VALID_SENSOR_ERROR = 0x80 /* valid bit7: the sensor reports an error */
};

/* Hello capabilities bits. */
enum {
    SIMUCAP_CAP_FUSED_ORIENTATION = 1u << 0,
    SIMUCAP_CAP_FREE_ACC = 1u << 1,
    SIMUCAP_CAP_RAW_ACC = 1u << 2,
    SIMUCAP_CAP_GYRO = 1u << 3,
    SIMUCAP_CAP_MAG = 1u << 4,
    SIMUCAP_CAP_STATUS = 1u << 5,
    SIMUCAP_CAP_HEADING_RESET = 1u << 6,
    SIMUCAP_CAP_SET_RATE = 1u << 7
};

/* Hello world_frame and sites codes. */
enum { SIMUCAP_WORLD_SIMUCAP = 0, SIMUCAP_WORLD_ENU = 1, SIMUCAP_WORLD_NED = 2 };
enum {
    SIMUCAP_SITE_OTHER = 0,
    SIMUCAP_SITE_PELVIS = 1,
    SIMUCAP_SITE_HEAD = 2,
    SIMUCAP_SITE_LEFT_FOREARM = 3,
    SIMUCAP_SITE_RIGHT_FOREARM = 4,
    SIMUCAP_SITE_LEFT_LOWER_LEG = 5,
    SIMUCAP_SITE_RIGHT_LOWER_LEG = 6
};

/* Ack result codes. */
enum {
    SIMUCAP_ACK_OK = 0,
    SIMUCAP_ACK_UNSUPPORTED = 1,
    SIMUCAP_ACK_INVALID_ARGUMENT = 2,
    SIMUCAP_ACK_BUSY = 3,
    SIMUCAP_ACK_FAILED = 4
};

/* Status sensor_errors bits. */
enum {
    SIMUCAP_SENSOR_ERR_NOT_RESPONDING = 0x01,
    SIMUCAP_SENSOR_ERR_SATURATED = 0x02,
    SIMUCAP_SENSOR_ERR_NOT_CONVERGED = 0x04,
    SIMUCAP_SENSOR_ERR_MAG_DISTURBANCE = 0x08
};

/* ---- Messages ---------------------------------------------------------------------- */

typedef struct {
    uint8_t proto_major;    /* 1 */
    uint8_t proto_minor;    /* 0 */
    uint8_t fw_major;
    uint8_t fw_minor;
    uint16_t fw_patch;
    uint64_t device_id;
    uint16_t sample_rate_hz;
    uint16_t capabilities;  /* SIMUCAP_CAP_* */
    uint8_t world_frame;    /* SIMUCAP_WORLD_* */
    uint8_t sensor_count;   /* 1..=16 */
    uint8_t sites[SIMUCAP_MAX_SENSORS]; /* SIMUCAP_SITE_*; reserved codes decode as OTHER */
    uint8_t name_len;       /* 0..=32 */
    uint8_t name[SIMUCAP_MAX_NAME_LEN]; /* UTF-8 bytes as sent, not NUL-terminated */
} simucap_hello;

/* One sensor block of a Sample, as quantised integers. Only the arrays whose
 * bit is set in simucap_sample.fields are sent; the others are ignored by the
 * encoder and zeroed by the decoder. */
typedef struct {
    uint8_t valid;          /* SIMUCAP_F_* bits valid this sample | SIMUCAP_VALID_SENSOR_ERROR */
    int16_t orientation[4]; /* w, x, y, z, Q14 (LSB 2^-14), sensor -> world */
    int16_t free_acc[3];    /* world frame, LSB 2^-acc_exp m/s^2 */
    int16_t raw_acc[3];     /* sensor frame, LSB 2^-raw_acc_exp m/s^2 */
    int16_t gyro[3];        /* sensor frame, LSB 2^-gyro_exp rad/s */
    int16_t mag[3];         /* sensor frame, LSB 2^-mag_exp uT */
} simucap_sensor;

typedef struct {
    uint64_t timestamp_us;
    uint8_t sensor_count;   /* 1..=16 (and the payload must fit in 504 bytes) */
    uint8_t fields;         /* SIMUCAP_F_* present in every block */
    uint8_t acc_exp;        /* default 9 */
    uint8_t raw_acc_exp;    /* default 8 */
    uint8_t gyro_exp;       /* default 10 */
    uint8_t mag_exp;        /* default 4 */
    simucap_sensor sensors[SIMUCAP_MAX_SENSORS];
} simucap_sample;

typedef struct {
    uint64_t timestamp_us;
    uint8_t battery_pct;        /* 0..=100, 255 unknown */
    uint16_t battery_mv;        /* 0 unknown */
    int16_t temperature_cdeg;   /* 0.01 degC, -32768 unknown */
    uint32_t dropped_samples;
    uint8_t sensor_count;
    uint8_t sensor_errors[SIMUCAP_MAX_SENSORS]; /* SIMUCAP_SENSOR_ERR_* */
} simucap_status;

typedef struct {
    uint8_t cmd_type;
    uint16_t cmd_seq;
    uint8_t result;         /* SIMUCAP_ACK_* */
} simucap_ack;

typedef struct {
    uint64_t host_time_us;
    uint64_t device_time_us;
} simucap_pong;

/* A decoded (or to-be-encoded) message. `type` selects the union member:
 * HELLO hello, SAMPLE sample, STATUS status, ACK ack, PONG pong,
 * SET_RATE rate_hz, HEADING_RESET sensor_mask, PING host_time_us;
 * START, STOP, GET_INFO carry nothing. */
typedef struct {
    uint8_t type;
    uint16_t seq;
    uint16_t payload_len;   /* set by the decoder (bytes on the wire); ignored by the encoder */
    union {
        simucap_hello hello;
        simucap_sample sample;
        simucap_status status;
        simucap_ack ack;
        simucap_pong pong;
        uint16_t rate_hz;
        uint16_t sensor_mask;
        uint64_t host_time_us;
    } u;
} simucap_msg;

/* ---- Common ------------------------------------------------------------------------ */

/* CRC-32C (Castagnoli), reflected, init 0xFFFFFFFF, xorout 0xFFFFFFFF.
 * Incremental use: crc = simucap_crc32c_update(0, a, n); crc = ...update(crc, b, m). */
uint32_t simucap_crc32c_update(uint32_t crc, const uint8_t *data, size_t len);
uint32_t simucap_crc32c(const uint8_t *data, size_t len);

/* Sample block size for a `fields` byte: 1 + 8*[bit0] + 6*popcount(bits 1-4). */
size_t simucap_sample_block_len(uint8_t fields);

/* ---- Encoder (simucap_enc.c) ------------------------------------------------------- */

/* Quantise one value: clamp(round_half_away_from_zero(x * 2^exp), -32768, 32767),
 * bit-exact with the same computation in binary32 (exp <= 15). NaN or +-inf
 * return 0 and clear *finite (leave it untouched otherwise); finite may be NULL. */
int16_t simucap_quantize(float x, unsigned exp, uint8_t *finite);

/* Quantise `field` (one SIMUCAP_F_* bit) of sensor `i` from SI floats (4 values
 * for orientation w,x,y,z, else 3) using the sample's exponent for that field,
 * and set that field's valid bit, or clear it if any value is NaN/inf.
 * Returns 0 on success, -1 for a bad sensor index or field. Does not change
 * sample->fields. */
int simucap_sample_set(simucap_sample *s, unsigned i, uint8_t field, const float *values);

/* Initialise a Sample: zeroes everything, sets the count, fields and the
 * default exponents (acc 9, raw acc 8, gyro 10, mag 4). */
void simucap_sample_init(simucap_sample *s, uint64_t timestamp_us, uint8_t sensor_count,
                         uint8_t fields);

/* All encoders write one complete stream frame (header, payload, CRC-32C,
 * COBS, trailing 0x00) into `out`, which must hold SIMUCAP_MAX_ENCODED_LEN
 * bytes (the payload is built inside `out` and COBS-encoded in place, so no
 * second buffer is needed). They return the number of bytes written, or 0 if
 * the message is out of range, using the decoder's `invalid` rules (SPEC §6:
 * sensor_count, exponents, reserved `fields` bits, world_frame, name_len,
 * battery_pct, Ack result, rate 0) plus a type that is not a known one for
 * that function, or a payload over 504 bytes (SPEC §4.4: e.g. a Sample with
 * more than 14 sensors and all five fields); `out` is then unspecified. */
size_t simucap_encode(const simucap_msg *msg, uint8_t *out);
size_t simucap_encode_hello(uint16_t seq, const simucap_hello *m, uint8_t *out);
size_t simucap_encode_sample(uint16_t seq, const simucap_sample *m, uint8_t *out);
size_t simucap_encode_status(uint16_t seq, const simucap_status *m, uint8_t *out);
size_t simucap_encode_ack(uint16_t seq, const simucap_ack *m, uint8_t *out);
size_t simucap_encode_pong(uint16_t seq, const simucap_pong *m, uint8_t *out);
/* Host -> device commands. `arg` is rate_hz (SET_RATE, 1..=65535), sensor_mask
 * (HEADING_RESET), host_time_us (PING) and ignored for START, STOP, GET_INFO. */
size_t simucap_encode_command(uint16_t seq, uint8_t type, uint64_t arg, uint8_t *out);
/* Any type with an opaque payload (len <= 504); used by the above, and for
 * extension types. `payload` may be NULL when len == 0. */
size_t simucap_encode_raw(uint16_t seq, uint8_t type, const uint8_t *payload, size_t len,
                          uint8_t *out);

/* HID transport: put the next up-to-63 stream bytes into one 64-byte report
 * (n, bytes, zero padding). Returns the number of stream bytes consumed (0
 * only when len == 0, in which case no report is produced). */
size_t simucap_hid_wrap(const uint8_t *stream, size_t len, uint8_t report[SIMUCAP_HID_REPORT_LEN]);

/* ---- Decoder (simucap_dec.c) ------------------------------------------------------- */

/* Outcome of one frame. Every value except SIMUCAP_NEED_MORE ends a frame. */
typedef enum {
    SIMUCAP_NEED_MORE = 0,   /* all input consumed, no frame completed */
    SIMUCAP_OK,              /* a frame decoded; msg filled */
    SIMUCAP_UNKNOWN,         /* valid frame of an unknown type: skipped, not an error */
    SIMUCAP_DUPLICATE,       /* valid frame repeating the last seq: dropped */
    SIMUCAP_ERR_CRC,         /* CRC-32C mismatch */
    SIMUCAP_ERR_COBS,        /* malformed COBS (delimiter inside a block) */
    SIMUCAP_ERR_SHORT,       /* decoded frame shorter than header + crc (8 bytes) */
    SIMUCAP_ERR_OVERSIZE,    /* decoded frame longer than 512 bytes */
    SIMUCAP_ERR_VERSION,     /* version byte != 1 */
    SIMUCAP_ERR_TRUNCATED,   /* known type, payload shorter than its fixed part */
    SIMUCAP_ERR_INVALID,     /* a field out of range or reserved bits set */
    SIMUCAP_ERR_HID          /* HID report with n == 0, n > 63 or n > report length - 1 */
} simucap_result;

/* Short lower-case name of a result ("ok", "crc", "cobs", "short", ...),
 * the tokens of vectors/index.tsv. */
const char *simucap_result_name(simucap_result r);

/* Decode one un-COBSed frame (header + payload + crc, len <= 512). On any
 * result where the header could be read (len >= 8), msg->type, msg->seq and
 * msg->payload_len are set; the union is filled only for SIMUCAP_OK. */
simucap_result simucap_decode_frame(const uint8_t *frame, size_t len, simucap_msg *msg);

/* Decode the payload of a known type into msg->u (msg->type must be set).
 * Returns SIMUCAP_OK, SIMUCAP_UNKNOWN, SIMUCAP_ERR_TRUNCATED or SIMUCAP_ERR_INVALID. */
simucap_result simucap_decode_payload(uint8_t type, const uint8_t *payload, size_t len,
                                      simucap_msg *msg);

/* Back to SI units: q * 2^-exp as binary32 (exact; exp <= 15). */
float simucap_dequantize(int16_t q, unsigned exp);

/* Counters kept by the streaming decoder. */
typedef struct {
    uint32_t bytes;          /* bytes fed */
    uint32_t frames;         /* SIMUCAP_OK frames delivered */
    uint32_t unknown;        /* unknown types skipped */
    uint32_t crc;
    uint32_t cobs;
    uint32_t short_frames;
    uint32_t oversize;
    uint32_t version;
    uint32_t truncated;
    uint32_t invalid;
    /* sequence accounting (SPEC §8), over every frame that
     * passed CRC and version checks, whatever its type; a Hello restarts it */
    uint32_t lost;           /* frames missing, summed over gaps */
    uint32_t gaps;           /* gap events */
    uint32_t duplicates;
    uint32_t reordered;
} simucap_stats;

/* Streaming decoder: feed it byte chunks of any size. About 580 bytes of RAM. */
typedef struct {
    uint8_t buf[SIMUCAP_MAX_FRAME_LEN]; /* decoded (un-COBSed) frame so far */
    uint16_t len;            /* bytes in buf */
    uint16_t enc_len;        /* encoded bytes since the last delimiter */
    uint8_t code;            /* current COBS code byte, 0 before the first */
    uint8_t remaining;       /* data bytes still expected in the current COBS block */
    uint8_t too_long;        /* more than 512 decoded bytes (reported at the delimiter) */
    uint8_t discarding;      /* more than 515 encoded bytes: reported, dropping to the delimiter */
    uint8_t have_seq;        /* last_seq is set */
    uint16_t last_seq;
    simucap_stats stats;
} simucap_dec;

void simucap_dec_init(simucap_dec *d);
/* Forget the sequence history (e.g. after the device rebooted); the next frame
 * only sets last_seq. Counters are kept. */
void simucap_dec_reset_seq(simucap_dec *d);

/* Feed up to `len` bytes. Stops right after the first byte that completes a
 * result and returns the number of bytes consumed; *res tells what it was
 * (msg filled as for simucap_decode_frame). That byte is a frame's 0x00
 * delimiter, except when a frame's encoding passes 515 bytes: that is
 * reported as SIMUCAP_ERR_OVERSIZE at once, and the rest of the frame, up to
 * its delimiter, is dropped silently. If nothing completes, consumes everything and sets
 * *res = SIMUCAP_NEED_MORE. Empty frames (0x00 back to back) are skipped
 * silently. Call again with the rest:
 *
 *     while (len > 0) {
 *         size_t used = simucap_dec_feed(&dec, p, len, &msg, &res);
 *         p += used; len -= used;
 *         if (res == SIMUCAP_OK) handle(&msg);
 *     }
 */
size_t simucap_dec_feed(simucap_dec *d, const uint8_t *data, size_t len, simucap_msg *msg,
                        simucap_result *res);

/* A UDP datagram ended: its bytes never continue in the next one, so a partial
 * frame is discarded. Returns SIMUCAP_ERR_COBS (and counts it) if there was
 * one (the frame lacked its delimiter), else SIMUCAP_NEED_MORE. */
simucap_result simucap_dec_end_datagram(simucap_dec *d);

/* HID transport: the stream bytes carried by one report of `report_len`
 * bytes (normally 64): report[0] = n (1..=63), then n bytes. Returns
 * SIMUCAP_OK and sets *bytes and *n, or SIMUCAP_ERR_HID. Padding is not checked. */
simucap_result simucap_hid_unwrap(const uint8_t *report, size_t report_len,
                                  const uint8_t **bytes, size_t *n);

#ifdef __cplusplus
}
#endif

#endif /* SIMUCAP_WIRE_H */
