/* Stack high-water mark on the target: paint the free stack below the caller with a pattern,
 * run the code under test, then find the deepest word it overwrote. Measures what static
 * analysis cannot see (the libm and libgcc routines the controller calls). On the host both
 * calls do nothing and report 0. */
#ifndef STACK_PROBE_H
#define STACK_PROBE_H

#include <stdint.h>

#if defined(__arm__)
extern uint32_t __stack_limit;
static uintptr_t stack_probe_top;  /* the caller's stack pointer when it painted */
#define STACK_PROBE_PATTERN 0xA5C3A5C3u

/* Inline, so the painting starts just below the caller's own frame. */
static inline __attribute__((always_inline)) void stack_probe_paint(void)
{
    uintptr_t sp;
    volatile uint32_t *w;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    stack_probe_top = sp;
    for (w = &__stack_limit; (uintptr_t)w < sp - 8u; ++w) *w = STACK_PROBE_PATTERN;
}

/* Bytes of stack below the painting caller's stack pointer that something has written. */
static inline uint32_t stack_probe_used(void)
{
    const volatile uint32_t *w = &__stack_limit;
    while ((uintptr_t)w < stack_probe_top && *w == STACK_PROBE_PATTERN) ++w;
    return (uint32_t)(stack_probe_top - (uintptr_t)w);
}
#else
static inline void stack_probe_paint(void) {}
static inline uint32_t stack_probe_used(void) { return 0; }
#endif

#endif
