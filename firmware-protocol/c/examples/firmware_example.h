/* firmware_example.h -- the board-support functions firmware_example.c needs
 * (the firmware provides them) and the three entry points it offers. */
#ifndef SIMUCAP_FIRMWARE_EXAMPLE_H
#define SIMUCAP_FIRMWARE_EXAMPLE_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* board support, provided by the firmware */
void uart_write(const uint8_t *bytes, size_t n);   /* queue bytes for transmission */
size_t uart_read(uint8_t *bytes, size_t cap);      /* non-blocking: bytes received so far */
int imu_read(unsigned sensor, float quat[4], float free_acc[3]); /* 0 on success */
uint64_t micros(void);                             /* device clock, microseconds */
int set_output_rate(uint16_t hz);                  /* 0 if accepted */

/* the example's entry points */
void example_init(void);  /* once at start-up: sends a Hello */
void example_tick(void);  /* at the output rate: sends a Sample while streaming */
void example_poll(void);  /* from the main loop: handles received commands */

#endif
