/* sizes.c -- `make size` reads the struct sizes for the target from the sizes
 * of these arrays (arm-none-eabi-nm -S); never linked. */
#include "simucap_wire.h"

const char sizeof_simucap_dec[sizeof(simucap_dec)] = {0};
const char sizeof_simucap_msg[sizeof(simucap_msg)] = {0};
const char sizeof_simucap_sample[sizeof(simucap_sample)] = {0};
const char sizeof_encoder_buffer[SIMUCAP_MAX_ENCODED_LEN] = {0};
