/*
 * firmware_example.c -- how a device uses the library: emit a Sample every
 * tick over a UART, and feed received UART bytes to the decoder to handle the
 * host's commands. The README shows this file; tests/test_example.c runs it
 * against a simulated host (`make test`).
 *
 * The board support functions below (uart_write, uart_read, imu_read,
 * micros, set_output_rate) are the firmware's own; they are declared in
 * firmware_example.h.
 */
#include "firmware_example.h"

#include "simucap_wire.h"

#define SENSORS 6

static uint8_t tx[SIMUCAP_MAX_ENCODED_LEN]; /* one output frame */
static simucap_sample sample;                /* reused every tick */
static simucap_dec dec;                      /* command decoder state */
static simucap_msg cmd;                      /* last decoded command */
static uint16_t tx_seq;                      /* +1 per frame sent */
static uint16_t rate_hz = 100;
static int streaming;

static void send(size_t n)
{
    if (n > 0) { /* 0 = message out of range: nothing to send */
        uart_write(tx, n);
        tx_seq++;
    }
}

static void send_hello(void)
{
    static const uint8_t sites[SENSORS] = {
        SIMUCAP_SITE_PELVIS,       SIMUCAP_SITE_LEFT_LOWER_LEG, SIMUCAP_SITE_RIGHT_LOWER_LEG,
        SIMUCAP_SITE_HEAD,         SIMUCAP_SITE_LEFT_FOREARM,   SIMUCAP_SITE_RIGHT_FOREARM};
    simucap_hello h = {0};
    h.proto_major = SIMUCAP_PROTO_MAJOR;
    h.proto_minor = SIMUCAP_PROTO_MINOR;
    h.fw_major = 1;
    h.device_id = 0x5349u;
    h.sample_rate_hz = rate_hz;
    h.capabilities = SIMUCAP_CAP_FUSED_ORIENTATION | SIMUCAP_CAP_FREE_ACC | SIMUCAP_CAP_SET_RATE;
    h.world_frame = SIMUCAP_WORLD_SIMUCAP;
    h.sensor_count = SENSORS;
    memcpy(h.sites, sites, SENSORS);
    h.name_len = 4;
    memcpy(h.name, "demo", 4);
    send(simucap_encode_hello(tx_seq, &h, tx));
}

void example_init(void)
{
    static const uint8_t delimiter = 0;
    simucap_dec_init(&dec);
    uart_write(&delimiter, 1); /* SPEC §10: lets the host resynchronise at once */
    send_hello();              /* SPEC §6.1: announce ourselves after boot */
}

/* Call at the output rate (e.g. from a timer). */
void example_tick(void)
{
    unsigned i;
    if (!streaming) {
        return;
    }
    simucap_sample_init(&sample, micros(), SENSORS, SIMUCAP_F_ORIENTATION | SIMUCAP_F_FREE_ACC);
    for (i = 0; i < SENSORS; i++) {
        float quat[4], acc[3]; /* w, x, y, z; m/s^2 in the world frame */
        if (imu_read(i, quat, acc) != 0) {
            sample.sensors[i].valid = SIMUCAP_VALID_SENSOR_ERROR; /* no valid fields */
            continue;
        }
        /* quantises (Q14, 2^-9 m/s^2) and sets each field's valid bit; NaN/inf -> invalid */
        simucap_sample_set(&sample, i, SIMUCAP_F_ORIENTATION, quat);
        simucap_sample_set(&sample, i, SIMUCAP_F_FREE_ACC, acc);
    }
    send(simucap_encode_sample(tx_seq, &sample, tx));
}

static void handle(simucap_result r, const simucap_msg *m)
{
    simucap_ack ack;
    ack.cmd_type = m->type;
    ack.cmd_seq = m->seq;
    ack.result = SIMUCAP_ACK_OK;

    if (r == SIMUCAP_UNKNOWN) { /* SPEC §9.1: a command type we do not know */
        if (m->type >= 0x80u) {
            ack.result = SIMUCAP_ACK_UNSUPPORTED;
            send(simucap_encode_ack(tx_seq, &ack, tx));
        }
        return;
    }
    if (r != SIMUCAP_OK) {
        return; /* SPEC §9.1: a frame that fails its checks (or a duplicate) is not answered */
    }
    switch (m->type) {
    case SIMUCAP_T_START:
        streaming = 1;
        break;
    case SIMUCAP_T_STOP:
        streaming = 0;
        break;
    case SIMUCAP_T_SET_RATE:
        if (set_output_rate(m->u.rate_hz) != 0) {
            ack.result = SIMUCAP_ACK_INVALID_ARGUMENT;
            break;
        }
        rate_hz = m->u.rate_hz;
        send(simucap_encode_ack(tx_seq, &ack, tx));
        send_hello(); /* SPEC §9.3: a Hello with the new sample_rate_hz */
        return;
    case SIMUCAP_T_PING: { /* answered by a Pong, no Ack */
        simucap_pong pong;
        pong.host_time_us = m->u.host_time_us;
        pong.device_time_us = micros();
        send(simucap_encode_pong(tx_seq, &pong, tx));
        return;
    }
    case SIMUCAP_T_GET_INFO: /* answered by a Hello, no Ack */
        send_hello();
        return;
    default: /* heading reset not implemented here; device->host types are ignored */
        if (m->type < 0x80u) {
            return;
        }
        ack.result = SIMUCAP_ACK_UNSUPPORTED;
        break;
    }
    send(simucap_encode_ack(tx_seq, &ack, tx));
}

/* Call from the main loop: drains the UART receive buffer into the decoder. */
void example_poll(void)
{
    uint8_t rx[64];
    size_t len = uart_read(rx, sizeof rx);
    const uint8_t *p = rx;
    while (len > 0) {
        simucap_result r;
        size_t used = simucap_dec_feed(&dec, p, len, &cmd, &r);
        p += used;
        len -= used;
        if (r != SIMUCAP_NEED_MORE) {
            handle(r, &cmd);
        }
    }
}
