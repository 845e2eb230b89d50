/*
 * test_example.c -- runs examples/firmware_example.c (the README's firmware
 * example) against a simulated board and a simulated host that uses the same
 * library to send commands and decode what the device answers.
 */
#include <math.h>

#include "firmware_example.h"
#include "simucap_wire.h"
#include "test_util.h"

/* ---- simulated board ---------------------------------------------------------------- */

static uint8_t g_tx[16384]; /* device -> host bytes */
static size_t g_tx_len;
static uint8_t g_rx[4096]; /* host -> device bytes not yet read by the device */
static size_t g_rx_len, g_rx_off;
static uint64_t g_now = 1000000;

void uart_write(const uint8_t *bytes, size_t n)
{
    if (g_tx_len + n <= sizeof g_tx) {
        memcpy(g_tx + g_tx_len, bytes, n);
        g_tx_len += n;
    }
}

size_t uart_read(uint8_t *bytes, size_t cap)
{
    size_t n = g_rx_len - g_rx_off;
    size_t lim = 1 + rng_below(20); /* the UART delivers odd-sized pieces */
    if (n > cap) {
        n = cap;
    }
    if (n > lim) {
        n = lim;
    }
    memcpy(bytes, g_rx + g_rx_off, n);
    g_rx_off += n;
    return n;
}

int imu_read(unsigned sensor, float quat[4], float free_acc[3])
{
    if (sensor == 2) {
        return -1; /* sensor 2 is unplugged */
    }
    quat[0] = 1.0f;
    quat[1] = 0.0f;
    quat[2] = 0.0f;
    quat[3] = 0.0f;
    free_acc[0] = 0.25f * (float)sensor;
    free_acc[1] = -1.0f;
    free_acc[2] = sensor == 3 ? (float)NAN : 2.0f; /* sensor 3's filter diverged */
    return 0;
}

uint64_t micros(void)
{
    return g_now += 10000;
}

int set_output_rate(uint16_t hz)
{
    return hz >= 1 && hz <= 1000 ? 0 : -1;
}

/* ---- simulated host ------------------------------------------------------------------ */

static uint16_t g_host_seq;
static simucap_dec g_host;

/* Host sends a command; the device's main loop runs until it has read it all. */
static void host_send(size_t n, const uint8_t *frame)
{
    memcpy(g_rx, frame, n);
    g_rx_len = n;
    g_rx_off = 0;
    while (g_rx_off < g_rx_len) {
        example_poll();
    }
    g_host_seq++;
}

static void host_cmd(uint8_t type, uint64_t arg)
{
    uint8_t f[SIMUCAP_MAX_ENCODED_LEN];
    host_send(simucap_encode_command(g_host_seq, type, arg, f), f);
}

/* Decode everything the device sent since the last call. */
static size_t host_receive(simucap_msg *out, simucap_result *res, size_t max)
{
    size_t k = 0, off = 0;
    while (off < g_tx_len) {
        simucap_msg m;
        simucap_result r;
        off += simucap_dec_feed(&g_host, g_tx + off, g_tx_len - off, &m, &r);
        if (r != SIMUCAP_NEED_MORE && k < max) {
            memcpy(&out[k], &m, sizeof m);
            res[k++] = r;
        }
    }
    g_tx_len = 0;
    return k;
}

static simucap_msg g_m[16];
static simucap_result g_r[16];

static void expect_ack(uint8_t cmd_type, uint8_t result)
{
    size_t n = host_receive(g_m, g_r, 16);
    CHECK_EQ_U(n, 1);
    CHECK(n == 1 && g_r[0] == SIMUCAP_OK && g_m[0].type == SIMUCAP_T_ACK);
    CHECK_EQ_U(g_m[0].u.ack.cmd_type, cmd_type);
    CHECK_EQ_U(g_m[0].u.ack.cmd_seq, (uint16_t)(g_host_seq - 1u));
    CHECK_EQ_U(g_m[0].u.ack.result, result);
}

int main(void)
{
    size_t n, i;
    uint8_t f[SIMUCAP_MAX_ENCODED_LEN];

    simucap_dec_init(&g_host);
    example_init();
    n = host_receive(g_m, g_r, 16);
    CHECK(n == 1 && g_r[0] == SIMUCAP_OK && g_m[0].type == SIMUCAP_T_HELLO);
    CHECK(memcmp(g_m[0].u.hello.name, "demo", 4) == 0 && g_m[0].u.hello.sensor_count == 6);
    CHECK_EQ_U(g_m[0].u.hello.sites[0], SIMUCAP_SITE_PELVIS);

    example_tick(); /* not streaming yet */
    CHECK_EQ_U(host_receive(g_m, g_r, 16), 0);

    host_cmd(SIMUCAP_T_START, 0);
    expect_ack(SIMUCAP_T_START, SIMUCAP_ACK_OK);

    for (i = 0; i < 3; i++) {
        example_tick();
    }
    n = host_receive(g_m, g_r, 16);
    CHECK_EQ_U(n, 3);
    for (i = 0; i < n; i++) {
        const simucap_sample *s = &g_m[i].u.sample;
        CHECK(g_r[i] == SIMUCAP_OK && g_m[i].type == SIMUCAP_T_SAMPLE);
        CHECK_EQ_U(s->sensor_count, 6);
        CHECK_EQ_U(s->sensors[0].valid, SIMUCAP_F_ORIENTATION | SIMUCAP_F_FREE_ACC);
        CHECK_EQ_U((uint16_t)s->sensors[0].orientation[0], 16384);
        CHECK(simucap_dequantize(s->sensors[1].free_acc[0], s->acc_exp) == 0.25f);
        CHECK(simucap_dequantize(s->sensors[1].free_acc[1], s->acc_exp) == -1.0f);
        CHECK_EQ_U(s->sensors[2].valid, SIMUCAP_VALID_SENSOR_ERROR);
        CHECK_EQ_U(s->sensors[3].valid, SIMUCAP_F_ORIENTATION); /* NaN: free acc invalid */
        CHECK_EQ_U((uint16_t)s->sensors[3].free_acc[2], 0);
    }
    CHECK(n == 3 && g_m[1].u.sample.timestamp_us > g_m[0].u.sample.timestamp_us);

    host_cmd(SIMUCAP_T_SET_RATE, 200); /* Ack, then a Hello with the new rate */
    n = host_receive(g_m, g_r, 16);
    CHECK_EQ_U(n, 2);
    CHECK(n == 2 && g_m[0].type == SIMUCAP_T_ACK && g_m[0].u.ack.result == SIMUCAP_ACK_OK);
    CHECK(n == 2 && g_m[1].type == SIMUCAP_T_HELLO && g_m[1].u.hello.sample_rate_hz == 200);
    host_cmd(SIMUCAP_T_SET_RATE, 5000);
    expect_ack(SIMUCAP_T_SET_RATE, SIMUCAP_ACK_INVALID_ARGUMENT);
    /* rate 0 is out of range on the wire (the encoder refuses it, so build it by
     * hand): the frame fails its checks and is not answered (SPEC §9.1) */
    {
        static const uint8_t zero[2] = {0, 0};
        host_send(simucap_encode_raw(g_host_seq, SIMUCAP_T_SET_RATE, zero, 2, f), f);
        CHECK_EQ_U(host_receive(g_m, g_r, 16), 0);
    }
    host_cmd(SIMUCAP_T_HEADING_RESET, 0xFFFF);
    expect_ack(SIMUCAP_T_HEADING_RESET, SIMUCAP_ACK_UNSUPPORTED);
    host_send(simucap_encode_raw(g_host_seq, 0x90, NULL, 0, f), f); /* future command */
    expect_ack(0x90, SIMUCAP_ACK_UNSUPPORTED);

    host_cmd(SIMUCAP_T_PING, 123456789);
    n = host_receive(g_m, g_r, 16);
    CHECK(n == 1 && g_m[0].type == SIMUCAP_T_PONG && g_m[0].u.pong.host_time_us == 123456789u);

    host_cmd(SIMUCAP_T_GET_INFO, 0);
    n = host_receive(g_m, g_r, 16);
    CHECK(n == 1 && g_m[0].type == SIMUCAP_T_HELLO && g_m[0].u.hello.sample_rate_hz == 200);

    /* a corrupted command is ignored */
    n = simucap_encode_command(g_host_seq, SIMUCAP_T_STOP, 0, f);
    f[2] ^= 0x10;
    host_send(n, f);
    CHECK_EQ_U(host_receive(g_m, g_r, 16), 0);

    host_cmd(SIMUCAP_T_STOP, 0);
    expect_ack(SIMUCAP_T_STOP, SIMUCAP_ACK_OK);
    example_tick();
    CHECK_EQ_U(host_receive(g_m, g_r, 16), 0);

    /* the device numbered its frames without gaps (Hellos restart the count) */
    CHECK_EQ_U(g_host.stats.lost + g_host.stats.duplicates + g_host.stats.reordered, 0);
    CHECK_EQ_U(g_host.stats.crc + g_host.stats.cobs + g_host.stats.invalid, 0);
    return test_summary("firmware example");
}
