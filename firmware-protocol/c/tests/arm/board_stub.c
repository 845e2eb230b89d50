/* board_stub.c -- just enough "board" to link examples/firmware_example.c for
 * Cortex-M4 in `make size` (never run): the linker then keeps exactly the
 * library functions a real sample-streaming firmware uses. */
#include "firmware_example.h"

static volatile uint32_t fake_reg;

void uart_write(const uint8_t *bytes, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        fake_reg = bytes[i];
    }
}

size_t uart_read(uint8_t *bytes, size_t cap)
{
    size_t n = fake_reg % (cap + 1u);
    size_t i;
    for (i = 0; i < n; i++) {
        bytes[i] = (uint8_t)fake_reg;
    }
    return n;
}

int imu_read(unsigned sensor, float quat[4], float free_acc[3])
{
    unsigned k;
    for (k = 0; k < 4; k++) {
        uint32_t u = fake_reg + sensor;
        memcpy(&quat[k], &u, sizeof u);
    }
    for (k = 0; k < 3; k++) {
        uint32_t u = fake_reg;
        memcpy(&free_acc[k], &u, sizeof u);
    }
    return 0;
}

uint64_t micros(void)
{
    return fake_reg;
}

int set_output_rate(uint16_t hz)
{
    fake_reg = hz;
    return 0;
}

void _start(void);
void _start(void)
{
    example_init();
    for (;;) {
        example_tick();
        example_poll();
    }
}
