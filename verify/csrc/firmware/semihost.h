/* ARM semihosting (bkpt 0xAB): the few calls a test image needs to read its input from a host
 * file, write its results to one and stop the emulator with a status. No libc stdio, so the
 * image holds no malloc. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stddef.h>

/* Open a host file ("rb" or "wb"); returns a handle >= 0, or -1. */
int sh_open(const char *path, int write);
/* Read or write exactly n bytes; returns 0 on success, -1 otherwise. */
int sh_read(int handle, void *buf, size_t n);
int sh_write(int handle, const void *buf, size_t n);
void sh_close(int handle);
/* Print a NUL-terminated message on the emulator's console. */
void sh_puts(const char *s);
/* Stop the emulator: status 0 -> exit code 0, anything else -> exit code 1. */
void sh_exit(int status) __attribute__((noreturn));

#endif
