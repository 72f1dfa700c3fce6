#include "semihost.h"

#include <string.h>

enum {
    SYS_OPEN = 0x01, SYS_CLOSE = 0x02, SYS_WRITE0 = 0x04, SYS_WRITE = 0x05, SYS_READ = 0x06,
    SYS_EXIT = 0x18
};
enum { ADP_STOPPED_APPLICATION_EXIT = 0x20026, ADP_STOPPED_RUNTIME_ERROR = 0x20023 };

static int call(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

int sh_open(const char *path, int write)
{
    const unsigned long block[3] = {
        (unsigned long)path, write ? 5UL : 1UL /* "wb" : "rb" */, (unsigned long)strlen(path)
    };
    return call(SYS_OPEN, block);
}

int sh_read(int handle, void *buf, size_t n)
{
    const unsigned long block[3] = {(unsigned long)handle, (unsigned long)buf, (unsigned long)n};
    return call(SYS_READ, block) == 0 ? 0 : -1;  /* returns the number of bytes NOT read */
}

int sh_write(int handle, const void *buf, size_t n)
{
    const unsigned long block[3] = {(unsigned long)handle, (unsigned long)buf, (unsigned long)n};
    return call(SYS_WRITE, block) == 0 ? 0 : -1;
}

void sh_close(int handle)
{
    const unsigned long block[1] = {(unsigned long)handle};
    (void)call(SYS_CLOSE, block);
}

void sh_puts(const char *s) { (void)call(SYS_WRITE0, s); }

void sh_exit(int status)
{
    (void)call(SYS_EXIT, (const void *)(unsigned long)(status == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                                   : ADP_STOPPED_RUNTIME_ERROR));
    for (;;) {
    }
}
