/* The semihost.h calls on a host, through stdio: the same test images run natively, under
 * valgrind (instructions per step) and under the sanitizers. */
#include <stdio.h>
#include <stdlib.h>

#include "semihost.h"

enum { MAX_FILES = 8 };
static FILE *files[MAX_FILES];

int sh_open(const char *path, int write)
{
    int h;
    for (h = 0; h < MAX_FILES; ++h) {
        if (files[h] == NULL) {
            files[h] = fopen(path, write ? "wb" : "rb");
            return files[h] == NULL ? -1 : h;
        }
    }
    return -1;
}

int sh_read(int h, void *buf, size_t n) { return fread(buf, 1, n, files[h]) == n ? 0 : -1; }

int sh_write(int h, const void *buf, size_t n) { return fwrite(buf, 1, n, files[h]) == n ? 0 : -1; }

void sh_close(int h)
{
    fclose(files[h]);
    files[h] = NULL;
}

void sh_puts(const char *s) { fputs(s, stderr); }

void sh_exit(int status) { exit(status == 0 ? 0 : 1); }
