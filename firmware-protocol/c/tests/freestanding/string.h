/* Stand-in <string.h> for `make freestanding`: declares only the three
 * functions the library may call. Any other libc use fails to compile. */
#ifndef SIMUCAP_FREESTANDING_STRING_H
#define SIMUCAP_FREESTANDING_STRING_H
#include <stddef.h>
void *memcpy(void *dst, const void *src, size_t n);
void *memmove(void *dst, const void *src, size_t n);
void *memset(void *dst, int c, size_t n);
#endif
