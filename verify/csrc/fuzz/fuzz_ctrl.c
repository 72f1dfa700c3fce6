/* libFuzzer target with a contract oracle over init, reset, law and step of one build of the
 * generated controller (the double build, or the float build with -DEHS_FW_F32), built by
 * verify/fuzz.py with clang -fsanitize=fuzzer,address,undefined -ffp-contract=off.
 *
 * The build's generated source is #included (-DFUZZ_RUNTIME_SOURCE='"<its source>.c"'), not
 * linked, so that the oracle can call the build's own static kernel <prefix>kernel_law.
 * Sizes, networks, the params_t rules and the barrier check's margins m come from
 * ehs_binding.h (EHS_N, EHS_NYD, EHS_FOR_NETWORKS, EHS_PARAM_RULES, ROLE_*_BARRIER_MARGIN):
 * one source for any chain. -DFUZZ_DOMAIN_SOURCE='"<file>"' names the oracle's domain
 * condition, written by verify/fuzz.py (domain_oracle) from the config's chain, not from the
 * generated source: FUZZ_DOMAIN_FAULT (ERR_<F>; the EHS: ERR_PRESSURE, code -4),
 * FUZZ_DOMAIN_CONDITION (its text) and domain_holds(p, x), the condition over the states and
 * the kernel constants it reads, each recomputed from p by the formula init uses, in the
 * build's real type (the EHS: fabs(x[2]) * (p->J / p->Dm) < p->Ps, the check the header
 * documents, bit for bit). Without it the build has no domain check and must never return -4.
 *
 * Input: a header byte, then operations until the bytes run out (reads past the end give
 * zeros; at most MAX_CALLS law and step calls per input).
 *   header h: both instances are filled with the byte h (garbage, never initialised); bit 0
 *     clear -> instance 0 is then initialised with the defaults, bit 1 clear -> instance 1.
 *   op byte b: instance i = b & 1, kind (b >> 1) & 15, variant v = b >> 5:
 *     STEP (kinds 0, 1, 15)  step(c_i, &in, &out)
 *     RUN                    1 + u8 steps of c_i, the sample's time advancing by Ts 4^v each
 *                            (its offsets from the nominal sample kept)
 *     INIT                   init(c_i, &pw): v & 1 first resets pw to the defaults, then
 *                            v >> 1 perturbations of pw
 *     PERTURB                v + 1 perturbations of pw: a u8 entry index, then a value
 *     RESET                  reset(c_i); v = 7: reset(NULL)
 *     LAW                    law at c_i's own arrays c_i->W*
 *     LAW_W                  law at given weights: the shadow's weights with v + 1 entries
 *                            replaced (raw bits, special, scaled, shifted, huge, 0); v = 7 on
 *                            a ready instance: one weight moved (secant steps, then ulps)
 *                            until the kernel's |u| is exactly u_max
 *     NULLS                  v = 0..5: step with NULL c, in, out, law with NULL c, in, out;
 *                            6, 7: law with a NULL W_j, a NULL dW_j (j from a u8)
 *     INIT_NULL              params_default(NULL), then init(NULL, &pw) (v odd) or
 *                            init(c_i, NULL)
 *     SAMPLE                 time t = 10 s u16 / 65535: the nominal sample at t
 *     SET_X (kinds 11, 12)   a u8 s: x[s % n] = a sample value; if (s / n) % 8 = 7, x_j set
 *                            so that the kernel's z_j is exactly +-kb_j or +-its barrier
 *                            threshold, or a real next to it, optionally after moving
 *                            z_1..z_{j-1} to +-(0..0.99) of their barriers (exact_z)
 *     SET_YD                 yd[u8 % nyd] = a sample value
 *     COPY                   c_(1-i) = c_i by memcpy (a copy is an independent controller)
 *   The nominal sample is the config's reference y_d(t) (ehs_plant.c's ehs_reference) and
 *   x = (y_d, y_d', 0, ...) on it. A sample value (sample_value) is a mode byte and its
 *   payload: the nominal (for x_1, x_2 the sample's y_d, y_d') plus up to +-4 kb_j, or plus
 *   kb_j times [-1, 1) 2^-30..2^9; exactly +-kb_j, +-kc_j or a neighbouring real; the nominal
 *   +-kb_j moved by a few ulps, or so that x - nominal = +-kb_j exactly; the current value
 *   moved by up to 16 ulps; kc_j times [-2, 2) (past the bounds and, for the EHS, the
 *   pressure check); raw bits; a special value (NaN, +-Inf, +-0, huge, denormal). A
 *   parameter value (param_value) is its default times [0, 2), 1 +- [0, 1) or 2^-14..2^14,
 *   negated, moved by a few ulps, another entry's value, 0, raw bits or a special value.
 *
 * The oracle keeps a shadow of each instance: ready (its last init succeeded), the
 * parameters of that init, and the weights it must hold. After every call it checks the
 * documented contract (the build's header) and aborts, after one line on stderr naming the
 * call, the rule broken, the status and the oracle's, on any difference:
 *   init(c, p): ERR_PARAM if a member breaks its rule (EHS_PARAM_RULES: POSITIVE finite and
 *     > 0, NONNEGATIVE finite and >= 0, FINITE) or some kb_i > kc_i, a predicate of the
 *     target's own; OK if every rule holds and every entry is "tame": 0, or within a factor
 *     2^10 of its default's magnitude (|v| <= 2^10 where the default is 0), so that no kernel
 *     constant (a product or quotient of a few members) can overflow or underflow; otherwise
 *     OK or ERR_PARAM. On OK: c->p is p bit for bit, every c->k finite and > 0, the weights
 *     p.W*_0 exactly, the shadow ready with p. On ERR_PARAM (and from init(c, NULL)) the
 *     shadow is not ready: until an init succeeds, step and law of that instance must return
 *     ERR_PARAM and reset must change nothing. init(NULL, p) returns ERR_PARAM and changes
 *     nothing. init never changes the other instance.
 *   reset(c): a ready instance's weights become p.W*_0 exactly and nothing else changes; for
 *     NULL or an instance that is not ready nothing changes.
 *   law and step: the expected status is the first of, in this order:
 *     ERR_PARAM      a NULL c, in or out (law: or a NULL W_j or dW_j), or c not ready;
 *     ERR_NONFINITE  an entry of x or yd (law: or of the given W) NaN or infinite;
 *     the domain fault  !domain_holds(p, x), p the shadow's parameters (builds with a
 *                    domain condition; FUZZ_DOMAIN_SOURCE);
 *     ERR_STATE      some |x_i| >= ORACLE_BOUND(c, i) = kc_i (CONSTRAINED builds);
 *     then the kernel <prefix>kernel_law(x, yd, W, c->k) gives u_raw, z, dW:
 *     ERR_BARRIER    some non-NaN z_i with !(|z_i| < ORACLE_BARRIER(c, i)) (CONSTRAINED):
 *                    the threshold the header documents, kb_i - m_i G_i, G_i =
 *                    prod_{j<i} (1 - z_j^2 / kb_j^2)^-2, NaN after a NaN z_j (barrier_limit);
 *     ERR_NUMERIC    some z_i, u_raw or dW entry not finite;
 *     SATURATED      u_max > 0 and |u_raw| > u_max: u = +u_max if u_raw > 0, else -u_max;
 *     OK             u = u_raw;
 *     step only, after OK or SATURATED: ERR_NUMERIC, u = 0, if some W + Ts dW is not finite.
 *   The call must return exactly that status; out (unless NULL) and law's dW (each one not
 *   NULL) must hold exactly the expected values: u = 0 on any error; z = the kernel's z
 *   where finite and 0 elsewhere once the kernel ran, 0 before it; dW = the kernel's on OK
 *   and SATURATED, 0 on any error (ERR_PARAM included). Checked first, whatever the oracle
 *   expects: the status is one of the build's documented codes; u is finite, 0 on any
 *   error, |u| <= u_max when u_max > 0; of OK and SATURATED, SATURATED if and only if the
 *   kernel's u is clipped, and then u is +-u_max exactly with the sign of u_raw; the z are
 *   finite; law's dW are 0 on any error. Outputs start as NaN sentinels, so an output left unwritten is caught.
 *   law changes neither instance (nor its W); step on any error leaves both instances bit
 *   for bit as they were, and on OK and SATURATED changes only its own weights, to W + Ts dW
 *   bit for bit (W the shadow's, dW the kernel's at W), computed in the build's real type.
 *   Outputs compare bit for bit, +0 and -0 as the same zero; weights and instances bit for bit.
 *
 * Only the kernel, c->k and the manifest's s are trusted: the rules around the kernel are
 * re-implemented here, with the runtime's operations where the contract prescribes arithmetic
 * (W + Ts dW, the barrier threshold), so that results agree bit for bit (hence
 * -ffp-contract=off). A defect inside the kernel is out of this oracle's reach (the tests
 * against CasADi and the reference find those). With FUZZ_STATS=1 in the environment the
 * target prints at exit the inputs run, their law and step calls, and how often each status
 * came back. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctrl_build.h"
#include "ehs_plant.h"

#ifndef FUZZ_RUNTIME_SOURCE
#error "define FUZZ_RUNTIME_SOURCE as the build's generated source file name, quoted"
#endif
#include FUZZ_RUNTIME_SOURCE

#if defined(EHS_FW_F32)
#define CTRL_UP(name) ROLE_F32_UPPER(name)
#define NEXT_REAL nextafterf
#if defined(ROLE_F32_BARRIER_MARGIN)
#define CTRL_BARRIER_MARGIN ROLE_F32_BARRIER_MARGIN
#endif
#else
#define CTRL_UP(name) ROLE_LOG_UPPER(name)
#define NEXT_REAL nextafter
#if defined(ROLE_LOG_BARRIER_MARGIN)
#define CTRL_BARRIER_MARGIN ROLE_LOG_BARRIER_MARGIN
#endif
#endif
#if !defined(CTRL_BARRIER_MARGIN)
#define CTRL_BARRIER_MARGIN {0} /* a build without barrier checks (not CONSTRAINED) */
#endif

/* The thresholds the oracle applies: |z_i| >= ORACLE_BARRIER is a barrier fault (and so is
 * a NaN threshold), |x_i| >= ORACLE_BOUND a state fault. c is the instance; z, the kernel's
 * z, is in scope wherever ORACLE_BARRIER is used. The runtime's barrier check is conservative
 * by the build's rounding (the header's Checks): kb_i - m_i G_i, see barrier_limit. */
#define ORACLE_BARRIER(c, i) barrier_limit((c), z, (i))
#define ORACLE_BOUND(c, i) ((c)->p.kc[i])

#define MAX_CALLS 20000 /* per input: bounds the time of one input */
#define TAME 1024.0     /* init must accept a valid p whose entries are within this factor */

typedef CTRL(t) inst_t;
typedef CTRL(params_t) params_t;
typedef CTRL(input_t) input_t;
typedef CTRL(output_t) output_t;

#if defined(FUZZ_DOMAIN_SOURCE)
#include FUZZ_DOMAIN_SOURCE
#endif

enum {
    ST_OK = CTRL_UP(OK),
    ST_SATURATED = CTRL_UP(SATURATED),
    ST_PARAM = CTRL_UP(ERR_PARAM),
    ST_NONFINITE = CTRL_UP(ERR_NONFINITE),
    ST_BARRIER = CTRL_UP(ERR_BARRIER),
    ST_NUMERIC = CTRL_UP(ERR_NUMERIC),
    ST_STATE = CTRL_UP(ERR_STATE)
};
#if defined(FUZZ_DOMAIN_FAULT)
#define HAS_DOMAIN 1
#define ST_DOMAIN CTRL_UP(FUZZ_DOMAIN_FAULT)
#else
#define HAS_DOMAIN 0
#define ST_DOMAIN (-1000) /* no such code: this chain has no domain condition */
#endif
#define CONSTRAINED CTRL_UP(CONSTRAINED)

/* ---- weights: one array per network, as the instance holds them ---- */
#define DECLARE_W(j) ctrl_real W##j[EHS_N##j];
typedef struct {
    EHS_FOR_NETWORKS(DECLARE_W)
} wset;
#define SUM_N(j) +EHS_N##j
enum { NW = 0 EHS_FOR_NETWORKS(SUM_N) };

static ctrl_real *w_at(wset *w, int k)
{
#define W_AT(j) \
    if (k < EHS_N##j) return &w->W##j[k]; \
    k -= EHS_N##j;
    EHS_FOR_NETWORKS(W_AT)
    return NULL;
}

static void w_of_instance(wset *w, const inst_t *c)
{
#define W_GET(j) memcpy(w->W##j, c->W##j, sizeof w->W##j);
    EHS_FOR_NETWORKS(W_GET)
}

static void w_to_instance(inst_t *c, const wset *w)
{
#define W_PUT(j) memcpy(c->W##j, w->W##j, sizeof w->W##j);
    EHS_FOR_NETWORKS(W_PUT)
}

static void w_initial(wset *w, const params_t *p)
{
#define W_INITIAL(j) memcpy(w->W##j, p->W##j##_0, sizeof w->W##j);
    EHS_FOR_NETWORKS(W_INITIAL)
}

static int all_finite_n(const ctrl_real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) return 0;
    }
    return 1;
}

static int w_finite(wset *w)
{
    int k;
    for (k = 0; k < NW; ++k) {
        if (!isfinite(*w_at(w, k))) return 0;
    }
    return 1;
}

/* ---- params_t as a table of entries, each with its member's rule ---- */
#define COUNT_P(m, n, rule) +(n)
enum { NP = 0 EHS_PARAM_RULES(COUNT_P) };
/* EHS_PARAM_RULES names every member: params_t holds exactly NP reals */
typedef char params_rules_cover_params_t[(NP * sizeof(ctrl_real) == sizeof(params_t)) ? 1 : -1];

typedef struct {
    size_t offset;
    int rule;
    const char *member;
    int index;
} field_t;
static field_t fields[NP];

static void fields_init(void)
{
    int j, k = 0;
#define ADD_FIELD(m, n, r) \
    for (j = 0; j < (n); ++j, ++k) { \
        fields[k].offset = offsetof(params_t, m) + (size_t)j * sizeof(ctrl_real); \
        fields[k].rule = EHS_RULE_##r; \
        fields[k].member = #m; \
        fields[k].index = j; \
    }
    EHS_PARAM_RULES(ADD_FIELD)
}

static ctrl_real *field(params_t *p, int k)
{
    return (ctrl_real *)(void *)((char *)p + fields[k].offset);
}

static int rule_holds(double v, int rule)
{
    switch (rule) {
    case EHS_RULE_POSITIVE:
        return isfinite(v) && v > 0;
    case EHS_RULE_NONNEGATIVE:
        return isfinite(v) && v >= 0;
    default:
        return isfinite(v);
    }
}

/* The independent predicate of init: every member's rule, and kb_i <= kc_i. Returns NULL
 * if p passes, else the first rule it breaks (text valid until the next call). */
static const char *params_broken(params_t *p)
{
    static const char *rule[] = {"> 0", ">= 0", "finite"};
    static char text[96];
    int k, i;
    for (k = 0; k < NP; ++k) {
        if (!rule_holds((double)*field(p, k), fields[k].rule)) {
            snprintf(text, sizeof text, "%s[%d] = %g breaks its rule (%s)", fields[k].member,
                     fields[k].index, (double)*field(p, k), rule[fields[k].rule]);
            return text;
        }
    }
    for (i = 0; i < EHS_N; ++i) {
        if (!(p->kb[i] <= p->kc[i])) {
            snprintf(text, sizeof text, "kb[%d] = %g > kc[%d] = %g", i, (double)p->kb[i], i,
                     (double)p->kc[i]);
            return text;
        }
    }
    return NULL;
}

static int tame(double v, double d)
{
    double a = fabs(v), b = fabs(d);
    if (v == 0) return 1;
    if (b == 0) return a <= TAME;
    return a >= b / TAME && a <= b * TAME;
}

static int params_tame(params_t *p, params_t *defaults)
{
    int k;
    for (k = 0; k < NP; ++k) {
        if (!tame((double)*field(p, k), (double)*field(defaults, k))) return 0;
    }
    return 1;
}

/* the build's kernel: (x, yd, W, c->k) -> (u unsaturated, z, dW) */
static void kernel(const inst_t *c, const input_t *in, wset *W, ctrl_real *u, ctrl_real *z,
                   wset *dW)
{
#define ARG_W(j) W->W##j
#define ARG_DW(j) dW->W##j
    CTRL(kernel_law)(in->x, in->yd, EHS_LIST_NETWORKS(ARG_W), c->k, u, z,
                     EHS_LIST_NETWORKS(ARG_DW));
}

/* The documented barrier threshold of z_i (the header's Checks): kb_i - m_i G_i, G_i =
 * prod_{j<i} (1 - z_j^2 / kb_j^2)^-2, m the build's (the manifest's, via ehs_binding.h); in
 * the build's real type, in the runtime's order of operations (so bit for bit the same
 * limit). NaN after a NaN z_j: every later z then counts as past its barrier. */
static ctrl_real barrier_limit(const inst_t *c, const ctrl_real *z, int i)
{
    static const ctrl_real margin[EHS_N] = CTRL_BARRIER_MARGIN;
    ctrl_real growth = 1, ratio, gain;
    int j;
    for (j = 0; j < i; ++j) {
        ratio = z[j] / c->p.kb[j];
        gain = (ctrl_real)1 / ((ctrl_real)1 - (ratio * ratio));
        growth = growth * (gain * gain);
    }
    return c->p.kb[i] - (margin[i] * growth);
}

/* ---- the fuzzer's state ---- */
typedef struct {
    int ready;  /* the last init of this instance succeeded */
    params_t p; /* ... with these parameters */
    wset W;     /* the weights the instance must hold (when ready) */
} shadow_t;

typedef struct {
    const uint8_t *data;
    size_t size;
    inst_t c[2];
    shadow_t s[2];
    params_t pd; /* the build's defaults */
    params_t pw; /* what the next INIT passes */
    input_t in;  /* the current sample */
    double t;    /* its time on the reference */
    long calls;
    const char *call; /* the call under test, for the message */
    int inst;
    int got, expected;
    const char *why;
} fuzz_t;

static void fail(const fuzz_t *fz, const char *rule)
{
    fprintf(stderr,
            "fuzz_ctrl: contract broken by call %ld, %s on instance %d: %s (status %d; the "
            "oracle expects %d: %s)\n",
            fz->calls, fz->call, fz->inst, rule, fz->got, fz->expected,
            fz->why ? fz->why : "-");
    abort();
}

#define REQUIRE(fz, cond, rule) \
    do { \
        if (!(cond)) fail((fz), (rule)); \
    } while (0)

/* ---- statistics (FUZZ_STATS=1): how often each status came back ---- */
static long stats[2][16]; /* [law 0 / step 1][status + 8] */
static long stats_inputs, stats_calls;
static int stats_on;

static void stats_print(void)
{
    static const char *name[] = {"law", "step"};
    int k, s;
    fprintf(stderr, "fuzz_ctrl stats: %ld inputs, %ld law and step calls\n", stats_inputs,
            stats_calls);
    for (k = 0; k < 2; ++k) {
        fprintf(stderr, "fuzz_ctrl stats %s:", name[k]);
        for (s = 0; s < 16; ++s) {
            if (stats[k][s]) fprintf(stderr, " %d:%ld", s - 8, stats[k][s]);
        }
        fprintf(stderr, "\n");
    }
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    const char *env = getenv("FUZZ_STATS");
    (void)argc;
    (void)argv;
    fields_init();
    stats_on = env != NULL && env[0] == '1';
    if (stats_on) atexit(stats_print);
    return 0;
}

/* ---- reading the input ---- */
static void take(fuzz_t *fz, void *out, size_t n)
{
    size_t m = n < fz->size ? n : fz->size;
    memset(out, 0, n);
    if (m > 0) memcpy(out, fz->data, m);
    fz->data += m;
    fz->size -= m;
}

static unsigned u8(fuzz_t *fz)
{
    uint8_t v;
    take(fz, &v, 1);
    return v;
}

static int s8(fuzz_t *fz)
{
    int8_t v;
    take(fz, &v, 1);
    return v;
}

static int s16(fuzz_t *fz)
{
    int16_t v;
    take(fz, &v, 2);
    return v;
}

static ctrl_real raw_real(fuzz_t *fz)
{
    ctrl_real v;
    take(fz, &v, sizeof v);
    return v;
}

static ctrl_real special(fuzz_t *fz)
{
    static const double value[] = {0.0,    -0.0,    NAN,   INFINITY, -INFINITY, 1e308,
                                   -1e308, 1e-310,  1e-45, 3.4e38,   -3.4e38,   1.0,
                                   -1.0,   1.5e-38, 1e300, -NAN};
    return (ctrl_real)value[u8(fz) % (sizeof value / sizeof value[0])];
}

static ctrl_real ulps(ctrl_real v, int k)
{
    int n = abs(k) % 17;
    while (n-- > 0) v = NEXT_REAL(v, k > 0 ? (ctrl_real)INFINITY : (ctrl_real)-INFINITY);
    return v;
}

/* A barrier width or bound for the sample's scales: pw's when valid, else the default. */
static double scale_of(const ctrl_real *pw, const ctrl_real *pd, int i)
{
    double v = (double)pw[i < EHS_N ? i : EHS_N - 1];
    return isfinite(v) && v > 0 ? v : (double)pd[i < EHS_N ? i : EHS_N - 1];
}

/* One entry of the sample: nominal value, its barrier width kb and bound kc, current value. */
static ctrl_real sample_value(fuzz_t *fz, double nominal, double kb, double kc, ctrl_real now)
{
    unsigned mode = u8(fz), k;
    int j;
    ctrl_real v;
    switch (mode % 10) {
    case 0:
        return raw_real(fz);
    case 1: /* nominal + up to 4 kb either way */
        return (ctrl_real)(nominal + kb * s16(fz) / 8192.0);
    case 2: /* nominal + kb * [-1, 1) * 2^-30..2^9 */
        k = u8(fz);
        return (ctrl_real)(nominal + kb * (s8(fz) / 128.0) * ldexp(1.0, (int)(k % 40) - 30));
    case 3:
        return special(fz);
    case 4: /* exactly +-kb or +-kc, or a neighbouring real */
        k = u8(fz);
        v = (ctrl_real)((k & 1) ? kc : kb);
        v = (k & 2) ? -v : v;
        return ulps(v, (int)((k >> 2) % 3) - 1);
    case 5: /* nominal +- kb, moved by a few ulps, or the real nearest it with v - nominal
             * = +-kb exactly (z_1 = x_1 - y_d exactly at its barrier) */
        k = u8(fz);
        v = (ctrl_real)(nominal + ((k & 1) ? -kb : kb));
        if (k & 2) return ulps(v, (int)(k >> 2) % 7 - 3);
        for (j = 0; j <= 16; ++j) {
            ctrl_real w = ulps(v, (j & 1) ? (j + 1) / 2 : -(j / 2));
            if (w - (ctrl_real)nominal == ((k & 1) ? -(ctrl_real)kb : (ctrl_real)kb)) return w;
        }
        return v;
    case 6: /* the current value, moved by up to 16 ulps */
        return ulps(now, s8(fz));
    case 7: /* kc times a factor in [-2, 2): past the bounds, and the domain check */
        return (ctrl_real)(kc * s8(fz) / 64.0);
    default:
        return (ctrl_real)nominal;
    }
}

/* One entry of params_t: default d, current value v. */
static ctrl_real param_value(fuzz_t *fz, ctrl_real d, ctrl_real v)
{
    unsigned mode = u8(fz);
    switch (mode % 9) {
    case 0:
        return raw_real(fz);
    case 1: /* d times [0, 2) */
        return (ctrl_real)((double)d * (u8(fz) / 128.0));
    case 2: /* d times 2^-14..2^14: across the tame limit 2^10 */
        return (ctrl_real)ldexp((double)d, (int)(u8(fz) % 29) - 14);
    case 3:
        return -d;
    case 4:
        return special(fz);
    case 5: /* a few ulps from the current value (kb_i = kc_i + 1 ulp) */
        return ulps(v, s8(fz) % 5);
    case 6: /* d times 1 +- 2^-15..1 */
        return (ctrl_real)((double)d * (1.0 + s16(fz) / 32768.0));
    case 7:
        return 0;
    default: /* another entry's value (kb_i = kc_i, ...) */
        return *field(&fz->pw, (int)(u8(fz) % NP));
    }
}

static void perturb(fuzz_t *fz, int count)
{
    while (count-- > 0) {
        int k = (int)(u8(fz) % NP);
        ctrl_real *v = field(&fz->pw, k);
        *v = param_value(fz, *field(&fz->pd, k), *v);
    }
}

static void nominal_sample(double t, double x[EHS_N], double yd[EHS_NYD])
{
    int i;
    ehs_reference(t, yd);
    for (i = 0; i < EHS_N; ++i) x[i] = i < 2 ? yd[i] : 0.0; /* (y_d, y_d', 0, ...) */
}

static void set_sample(fuzz_t *fz, double t)
{
    double x[EHS_N], yd[EHS_NYD];
    int i;
    fz->t = t;
    nominal_sample(t, x, yd);
    for (i = 0; i < EHS_N; ++i) fz->in.x[i] = (ctrl_real)x[i];
    for (i = 0; i < EHS_NYD; ++i) fz->in.yd[i] = (ctrl_real)yd[i];
}

/* The index of a ready instance (its kernel constants and weights), or -1. */
static int ready_instance(const fuzz_t *fz)
{
    return fz->s[0].ready ? 0 : fz->s[1].ready ? 1 : -1;
}

/* x_i near the real at which the kernel's z_i = x_i - alpha_{i-1} (alpha_{i-1} a function of
 * x_1..x_{i-1}, y_d and W only, as are z_1..z_{i-1}) is exactly the target that pick gives
 * for the z_1..z_{i-1} (with the kernel of instance r), searched over 33 neighbouring reals;
 * the current x_i if alpha_{i-1} is not finite. */
static ctrl_real x_for_z(fuzz_t *fz, int r, int i,
                         ctrl_real (*pick)(const inst_t *, const ctrl_real *, int, unsigned),
                         unsigned k)
{
    const inst_t *c = &fz->c[r];
    input_t in = fz->in;
    ctrl_real u, z[EHS_N], v, target;
    wset dW;
    int j;
    in.x[i] = 0;
    kernel(c, &in, &fz->s[r].W, &u, z, &dW);
    if (!isfinite(z[i])) return fz->in.x[i];
    target = pick(c, z, i, k);
    v = target - z[i]; /* alpha + target: z_i = 0 - alpha at x_i = 0 */
    for (j = 0; j <= 32; ++j) {
        in.x[i] = ulps(v, (j & 1) ? (j + 1) / 2 : -(j / 2));
        kernel(c, &in, &fz->s[r].W, &u, z, &dW);
        if (z[i] == target) return in.x[i];
    }
    return v;
}

/* +-kb_i (k & 8) or +-the oracle's barrier threshold (which depends on z_1..z_{i-1}), or a
 * real next to it: k & 1 the sign, (k >> 1) % 3 the neighbour */
static ctrl_real pick_barrier(const inst_t *c, const ctrl_real *z, int i, unsigned k)
{
    ctrl_real target = (k & 8) ? c->p.kb[i] : ORACLE_BARRIER(c, i);
    return ulps((k & 1) ? -target : target, (int)((k >> 1) % 3) - 1);
}

/* kb_i times +-0..0.99: near the barrier the threshold of the later z_j shrinks (G_j) */
static ctrl_real pick_near(const inst_t *c, const ctrl_real *z, int i, unsigned k)
{
    static const double fraction[8] = {0.0, 0.25, 0.5, 0.75, 0.9, 0.95, 0.97, 0.99};
    (void)z;
    return c->p.kb[i] * (ctrl_real)(((k & 1) ? -1.0 : 1.0) * fraction[(k >> 1) & 7]);
}

/* SET_X's exact mode for x_i: with k & 16, first z_1..z_{i-1} near their barriers, then z_i
 * at its threshold (pick_barrier). */
static void exact_z(fuzz_t *fz, int i, unsigned k)
{
    int r = ready_instance(fz), j;
    if (r < 0) return;
    if (k & 16) { /* a u16 more: the sign and size of each, 4 bits each (pick_near) */
        unsigned near = u8(fz);
        near |= u8(fz) << 8;
        for (j = 0; j < i; ++j) fz->in.x[j] = x_for_z(fz, r, j, pick_near, near >> (4 * j));
    }
    fz->in.x[i] = x_for_z(fz, r, i, pick_barrier, k);
}

static void set_entry(fuzz_t *fz, int is_x)
{
    double x[EHS_N], yd[EHS_NYD];
    int i;
    unsigned b = u8(fz);
    nominal_sample(fz->t, x, yd);
    if (is_x) {
        i = (int)(b % EHS_N);
        if ((b / EHS_N) % 8 == 7) { /* z_i exactly at a threshold, or a neighbouring real */
            exact_z(fz, i, u8(fz));
            return;
        }
        /* x_1, x_2 from the sample's y_d, y_d' (its z_1 is x_1 - y_d) when they are finite */
        if (i < 2 && isfinite(fz->in.yd[i])) x[i] = (double)fz->in.yd[i];
        fz->in.x[i] = sample_value(fz, x[i], scale_of(fz->pw.kb, fz->pd.kb, i),
                                   scale_of(fz->pw.kc, fz->pd.kc, i), fz->in.x[i]);
    } else {
        i = (int)(b % EHS_NYD);
        fz->in.yd[i] = sample_value(fz, yd[i], scale_of(fz->pw.kb, fz->pd.kb, i),
                                    scale_of(fz->pw.kc, fz->pd.kc, i), fz->in.yd[i]);
    }
}

/* The kernel's u at W with weight *w set to v. */
static double u_at(const inst_t *c, const input_t *in, wset *W, ctrl_real *w, double v)
{
    ctrl_real u, z[EHS_N];
    wset dW;
    *w = (ctrl_real)v;
    kernel(c, in, W, &u, z, &dW);
    return (double)u;
}

/* Move weight k of W so that the kernel's u is exactly +-u_max of instance r (if it can):
 * up to 8 secant steps on the weight, then a walk over up to 64 neighbouring reals. */
static void saturate_exactly(fuzz_t *fz, int r, wset *W, int k, int negative)
{
    const inst_t *c = &fz->c[r];
    ctrl_real *w = w_at(W, k);
    double target = negative ? -(double)c->p.u_max : (double)c->p.u_max;
    double a = (double)*w, b = a + 1.0, fa = u_at(c, &fz->in, W, w, a);
    double fb = u_at(c, &fz->in, W, w, b);
    int n, rising;
    for (n = 0; n < 8 && fb != target; ++n) {
        double next = b + (target - fb) * (b - a) / (fb - fa);
        if (!isfinite(fa) || !isfinite(fb) || fa == fb || !isfinite(next)) break;
        a = b;
        fa = fb;
        b = next;
        fb = u_at(c, &fz->in, W, w, b);
    }
    rising = (fb > fa) == (b > a);
    for (n = 0; n < 64 && isfinite(fb) && fb != target; ++n) {
        int up = (fb < target) == rising;
        ctrl_real toward = up ? (ctrl_real)INFINITY : (ctrl_real)-INFINITY;
        fb = u_at(c, &fz->in, W, w, (double)NEXT_REAL(*w, toward));
    }
}

/* ---- the oracle ---- */
typedef struct {
    int status;
    const char *why; /* the rule that decided the status */
    int kernel;      /* the kernel ran: u_raw is its u */
    ctrl_real u_raw;
    output_t out; /* the expected out */
    wset dW;      /* the expected dW of law */
    wset W_next;  /* step on OK and SATURATED: the advanced weights */
} expect_t;

static void expect_refused(expect_t *e, const char *why)
{
    memset(e, 0, sizeof *e); /* u, z, dW: +0 */
    e->status = ST_PARAM;
    e->why = why;
}

/* law's result at weights W, for an instance that is ready and non-NULL arguments */
static void expect_law(const inst_t *c, const shadow_t *s, const input_t *in, wset *W,
                       expect_t *e)
{
    ctrl_real u, z[EHS_N];
    wset dW;
    int i, numeric, barrier = 0;
    memset(e, 0, sizeof *e);
    if (!all_finite_n(in->x, EHS_N) || !all_finite_n(in->yd, EHS_NYD) || !w_finite(W)) {
        e->status = ST_NONFINITE;
        e->why = "a non-finite x, yd or W";
        return;
    }
#if HAS_DOMAIN
    if (!domain_holds(&s->p, in->x)) {
        e->status = ST_DOMAIN;
        e->why = "the domain condition " FUZZ_DOMAIN_CONDITION " does not hold";
        return;
    }
#endif
#if CONSTRAINED
    for (i = 0; i < EHS_N; ++i) {
        if (fabs((double)in->x[i]) >= (double)ORACLE_BOUND(c, i)) {
            e->status = ST_STATE;
            e->why = "some |x_i| >= kc_i";
            return;
        }
    }
#endif
    kernel(c, in, W, &u, z, &dW);
    e->kernel = 1;
    e->u_raw = u;
    for (i = 0; i < EHS_N; ++i) e->out.z[i] = isfinite(z[i]) ? z[i] : (ctrl_real)0;
    numeric = !isfinite(u) || !all_finite_n(z, EHS_N) || !w_finite(&dW);
#if CONSTRAINED
    for (i = 0; i < EHS_N; ++i) {
        if (!isnan(z[i]) && !(fabs((double)z[i]) < (double)ORACLE_BARRIER(c, i))) barrier = 1;
    }
#endif
    if (barrier) {
        e->status = ST_BARRIER;
        e->why = "some non-NaN |z_i| at or past its barrier threshold";
    } else if (numeric) {
        e->status = ST_NUMERIC;
        e->why = "a non-finite z, u or dW";
    } else if (s->p.u_max > 0 && fabs((double)u) > (double)s->p.u_max) {
        e->status = ST_SATURATED;
        e->why = "|u| > u_max > 0";
        e->out.u = u > 0 ? s->p.u_max : -s->p.u_max;
        e->dW = dW;
    } else {
        e->status = ST_OK;
        e->why = "every check passes";
        e->out.u = u;
        e->dW = dW;
    }
}

/* step = law at the shadow's weights, then W + Ts dW */
static void expect_step(const inst_t *c, shadow_t *s, const input_t *in, expect_t *e)
{
    int k;
    expect_law(c, s, in, &s->W, e);
    if (e->status < 0) return;
    for (k = 0; k < NW; ++k) {
        *w_at(&e->W_next, k) = *w_at(&s->W, k) + (s->p.Ts * *w_at(&e->dW, k));
    }
    if (!w_finite(&e->W_next)) {
        e->status = ST_NUMERIC;
        e->why = "an advanced weight W + Ts dW not finite";
        e->out.u = 0;
    }
}

static int same_output(ctrl_real a, ctrl_real b)
{
    return memcmp(&a, &b, sizeof a) == 0 || (a == 0 && b == 0);
}

static int documented(int st)
{
    return st == ST_OK || st == ST_SATURATED || st == ST_PARAM || st == ST_NONFINITE
           || st == ST_NUMERIC || (HAS_DOMAIN && st == ST_DOMAIN)
           || (CONSTRAINED && (st == ST_STATE || st == ST_BARRIER));
}

/* The checks after a law or step: the contract's properties, then the oracle's values.
 * out NULL: not passed; dW NULL: not law; null_dw: law's dW_j passed as NULL (0: none). */
static void check_result(fuzz_t *fz, int st, const expect_t *e, const output_t *out,
                         wset *dW, int null_dw, const shadow_t *s)
{
    int i, k;
    fz->got = st;
    fz->expected = e->status;
    fz->why = e->why;
    if (stats_on) stats[dW == NULL][(st + 8) & 15]++;
    REQUIRE(fz, documented(st), "a status outside the documented set");
    if (out != NULL) {
        REQUIRE(fz, isfinite(out->u), "u not finite");
        REQUIRE(fz, st >= 0 || out->u == 0, "u not 0 on an error");
        REQUIRE(fz, !(s->ready && s->p.u_max > 0) || fabs((double)out->u) <= (double)s->p.u_max,
                "|u| > u_max");
        REQUIRE(fz, all_finite_n(out->z, EHS_N), "z not finite");
        if (st == ST_SATURATED) {
            REQUIRE(fz, fabs((double)out->u) == (double)s->p.u_max, "SATURATED but |u| != u_max");
            REQUIRE(fz, !e->kernel || (out->u > 0) == (e->u_raw > 0),
                    "SATURATED with the sign of u flipped");
        }
    }
    if (e->kernel && (st == ST_OK || st == ST_SATURATED)) {
        int clipped = s->p.u_max > 0 && fabs((double)e->u_raw) > (double)s->p.u_max;
        REQUIRE(fz, (st == ST_SATURATED) == clipped, "SATURATED is not the same as clipped");
    }
    if (dW != NULL && st < 0) {
        for (k = 0; k < NW; ++k) {
            int net = 1, kk = k;
#define NET_OF(j) \
    if (kk >= EHS_N##j) { \
        kk -= EHS_N##j; \
        net = (j) + 1; \
    }
            EHS_FOR_NETWORKS(NET_OF)
            REQUIRE(fz, net == null_dw || *w_at(dW, k) == 0, "dW not zero on an error");
        }
    }
    REQUIRE(fz, st == e->status, "not the status the contract prescribes");
    if (out != NULL) {
        REQUIRE(fz, same_output(out->u, e->out.u), "u differs from the oracle's");
        for (i = 0; i < EHS_N; ++i) {
            REQUIRE(fz, same_output(out->z[i], e->out.z[i]), "z differs from the oracle's");
        }
    }
    if (dW != NULL) {
        for (k = 0; k < NW; ++k) {
            int net = 1, kk = k;
            EHS_FOR_NETWORKS(NET_OF)
            if (net == null_dw) continue;
            REQUIRE(fz, same_output(*w_at(dW, k), *w_at((wset *)&e->dW, k)),
                    "dW differs from the oracle's");
        }
    }
}

static void check_instances(fuzz_t *fz, const inst_t expected[2], int changed_w)
{
    int i;
    for (i = 0; i < 2; ++i) {
        if (memcmp(&fz->c[i], &expected[i], sizeof fz->c[i]) == 0) continue;
        if (i != fz->inst) fail(fz, "the other instance changed");
        if (memcmp(&fz->c[i].p, &expected[i].p, sizeof fz->c[i].p) != 0
            || memcmp(fz->c[i].k, expected[i].k, sizeof fz->c[i].k) != 0
            || fz->c[i].ready != expected[i].ready) {
            fail(fz, "the instance changed outside its weights");
        }
        fail(fz, changed_w ? "the weights are not the oracle's (W0, or W + Ts dW)"
                           : "the weights changed where they must not");
    }
}

/* ---- operations ---- */
static void op_init(fuzz_t *fz, int i, int null_c, int null_p)
{
    inst_t before[2];
    shadow_t *s = &fz->s[i];
    const char *broken = params_broken(&fz->pw);
    int st, valid = broken == NULL, tamed = params_tame(&fz->pw, &fz->pd), k;
    memcpy(before, fz->c, sizeof before);
    fz->call = null_c ? "init(NULL, p)" : null_p ? "init(c, NULL)" : "init(c, p)";
    fz->inst = i;
    st = CTRL(init)(null_c ? NULL : &fz->c[i], null_p ? NULL : &fz->pw);
    fz->got = st;
    fz->why = NULL;
    REQUIRE(fz, st == ST_OK || st == ST_PARAM, "init returned neither OK nor ERR_PARAM");
    if (null_c || null_p) {
        fz->expected = ST_PARAM;
        REQUIRE(fz, st == ST_PARAM, "init accepted a NULL");
        if (null_c) {
            fz->inst = -1;
            REQUIRE(fz, memcmp(before, fz->c, sizeof before) == 0,
                    "init(NULL) changed an instance");
        } else {
            REQUIRE(fz, memcmp(&before[1 - i], &fz->c[1 - i], sizeof before[0]) == 0,
                    "init changed the other instance");
            s->ready = 0;
        }
        return;
    }
    fz->expected = valid ? ST_OK : ST_PARAM;
    fz->why = !valid ? broken
              : tamed ? "every rule holds, every entry is tame"
                      : "every rule holds, not every entry is tame: OK or ERR_PARAM";
    REQUIRE(fz, valid || st == ST_PARAM, "init accepted parameters that break a rule");
    REQUIRE(fz, !valid || !tamed || st == ST_OK, "init refused valid, tame parameters");
    REQUIRE(fz, memcmp(&before[1 - i], &fz->c[1 - i], sizeof before[0]) == 0,
            "init changed the other instance");
    if (st != ST_OK) {
        s->ready = 0;
        return;
    }
    s->ready = 1;
    s->p = fz->pw;
    w_initial(&s->W, &s->p);
    REQUIRE(fz, memcmp(&fz->c[i].p, &fz->pw, sizeof fz->pw) == 0, "init: c->p is not p");
    REQUIRE(fz, all_finite_n(fz->c[i].k, CTRL_UP(NK)), "init accepted a non-finite c->k");
    for (k = 0; k < CTRL_UP(NK); ++k) {
        REQUIRE(fz, fz->c[i].k[k] > 0, "init accepted a c->k that is not > 0");
    }
    {
        wset w;
        w_of_instance(&w, &fz->c[i]);
        REQUIRE(fz, memcmp(&w, &s->W, sizeof w) == 0, "init: the weights are not W0");
    }
}

static void op_reset(fuzz_t *fz, int i, int null_c)
{
    inst_t expected[2];
    memcpy(expected, fz->c, sizeof expected);
    fz->call = null_c ? "reset(NULL)" : "reset(c)";
    fz->inst = null_c ? -1 : i;
    fz->got = fz->expected = 0;
    fz->why = fz->s[i].ready ? "ready: the weights become W0" : "not ready: nothing happens";
    CTRL(reset)(null_c ? NULL : &fz->c[i]);
    if (!null_c && fz->s[i].ready) {
        w_initial(&fz->s[i].W, &fz->s[i].p);
        w_to_instance(&expected[i], &fz->s[i].W);
    }
    check_instances(fz, expected, 1);
}

static void sentinel(void *p, size_t n)
{
    memset(p, 0xFF, n); /* NaN in float and double */
}

/* step; what: 0 all arguments, 1 NULL c, 2 NULL in, 3 NULL out */
static void op_step(fuzz_t *fz, int i, int what)
{
    inst_t expected[2];
    output_t out;
    expect_t e;
    shadow_t *s = &fz->s[i];
    int st;
    if (++fz->calls > MAX_CALLS) return;
    memcpy(expected, fz->c, sizeof expected);
    sentinel(&out, sizeof out);
    fz->call = what == 1 ? "step(NULL, in, out)" : what == 2 ? "step(c, NULL, out)"
               : what == 3 ? "step(c, in, NULL)" : "step(c, in, out)";
    fz->inst = what == 1 ? -1 : i;
    st = CTRL(step)(what == 1 ? NULL : &fz->c[i], what == 2 ? NULL : &fz->in,
                    what == 3 ? NULL : &out);
    if (what != 0) {
        expect_refused(&e, "a NULL argument");
    } else if (!s->ready) {
        expect_refused(&e, "the instance is not initialised");
    } else {
        expect_step(&fz->c[i], s, &fz->in, &e);
    }
    check_result(fz, st, &e, what == 3 ? NULL : &out, NULL, 0, s);
    if (st >= 0) {
        s->W = e.W_next;
        w_to_instance(&expected[i], &s->W);
    }
    check_instances(fz, expected, st >= 0);
}

/* law; W NULL: at the instance's own arrays; what: 0 all, 1 NULL c, 2 NULL in, 3 NULL out,
 * 4 NULL W_j, 5 NULL dW_j */
static void op_law(fuzz_t *fz, int i, wset *W, int what, int j)
{
    inst_t expected[2];
    output_t out;
    expect_t e;
    wset dW, Wi, given;
    shadow_t *s = &fz->s[i];
    int st, own = W == NULL, null_w = what == 4 ? j : 0, null_dw = what == 5 ? j : 0;
    if (++fz->calls > MAX_CALLS) return;
    memcpy(expected, fz->c, sizeof expected);
    sentinel(&out, sizeof out);
    sentinel(&dW, sizeof dW);
    if (own) w_of_instance(&Wi, &fz->c[i]);
    given = own ? Wi : *W;
    fz->call = own ? "law(c, in, c->W, out, dW)" : "law(c, in, W, out, dW)";
    if (what) {
        static const char *name[] = {"", "law(NULL, ...)", "law(c, NULL, ...)",
                                     "law(c, in, W, NULL, dW)", "law with a NULL W_j",
                                     "law with a NULL dW_j"};
        fz->call = name[what];
    }
    fz->inst = what == 1 ? -1 : i;
#define LAW_W(j) (null_w == (j) ? NULL : own ? fz->c[i].W##j : W->W##j)
#define LAW_DW(j) (null_dw == (j) ? NULL : dW.W##j)
    st = CTRL(law)(what == 1 ? NULL : &fz->c[i], what == 2 ? NULL : &fz->in,
                   EHS_LIST_NETWORKS(LAW_W), what == 3 ? NULL : &out, EHS_LIST_NETWORKS(LAW_DW));
    if (what != 0) {
        expect_refused(&e, "a NULL argument");
    } else if (!s->ready) {
        expect_refused(&e, "the instance is not initialised");
    } else {
        expect_law(&fz->c[i], s, &fz->in, &given, &e);
    }
    check_result(fz, st, &e, what == 3 ? NULL : &out, &dW, null_dw, s);
    REQUIRE(fz, own || memcmp(W, &given, sizeof given) == 0, "law changed its W");
    check_instances(fz, expected, 0);
}

static ctrl_real weight_value(fuzz_t *fz, ctrl_real w)
{
    unsigned mode = u8(fz);
    switch (mode % 6) {
    case 0:
        return raw_real(fz);
    case 1:
        return special(fz);
    case 2:
        return (ctrl_real)(w * (s8(fz) / 16.0));
    case 3:
        return (ctrl_real)(w + s16(fz) / 64.0);
    case 4: /* huge, +-max / 2^0..7: sums in the kernel, u, dW or W + Ts dW overflow */
        mode = u8(fz);
        return (ctrl_real)((mode & 1 ? -1.0 : 1.0) * (sizeof(ctrl_real) == 4 ? FLT_MAX : DBL_MAX)
                           / (double)(1u << ((mode >> 1) & 7)));
    default:
        return 0;
    }
}

static void op_run(fuzz_t *fz, int i, int v)
{
    double x[EHS_N], yd[EHS_NYD], ox[EHS_N], oyd[EHS_NYD];
    double dt = (double)fz->pd.Ts * ldexp(1.0, 2 * v);
    int n = 1 + (int)u8(fz), k, j;
    nominal_sample(fz->t, x, yd);
    for (j = 0; j < EHS_N; ++j) ox[j] = (double)fz->in.x[j] - x[j];
    for (j = 0; j < EHS_NYD; ++j) oyd[j] = (double)fz->in.yd[j] - yd[j];
    for (k = 0; k < n && fz->calls < MAX_CALLS; ++k) {
        fz->t += dt;
        nominal_sample(fz->t, x, yd);
        for (j = 0; j < EHS_N; ++j) fz->in.x[j] = (ctrl_real)(x[j] + ox[j]);
        for (j = 0; j < EHS_NYD; ++j) fz->in.yd[j] = (ctrl_real)(yd[j] + oyd[j]);
        op_step(fz, i, 0);
    }
}

enum {
    K_STEP = 0, K_STEP2 = 1, K_RUN = 2, K_INIT = 3, K_PERTURB = 4, K_RESET = 5, K_LAW = 6,
    K_LAW_W = 7, K_NULLS = 8, K_INIT_NULL = 9, K_SAMPLE = 10, K_SET_X = 11, K_SET_X2 = 12,
    K_SET_YD = 13, K_COPY = 14, K_STEP3 = 15
};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_t fz;
    unsigned h;
    memset(&fz, 0, sizeof fz);
    fz.data = data;
    fz.size = size;
    CTRL(params_default)(&fz.pd);
    fz.pw = fz.pd;
    set_sample(&fz, 0.0);
    h = u8(&fz);
    memset(fz.c, (int)h, sizeof fz.c); /* garbage: instances init has never seen */
    if (!(h & 1u)) op_init(&fz, 0, 0, 0);
    if (!(h & 2u)) op_init(&fz, 1, 0, 0);
    while (fz.size > 0 && fz.calls < MAX_CALLS) {
        unsigned b = u8(&fz);
        int i = (int)(b & 1u), v = (int)(b >> 5);
        switch ((b >> 1) & 15u) {
        case K_RUN:
            op_run(&fz, i, v);
            break;
        case K_INIT:
            if (v & 1) fz.pw = fz.pd;
            perturb(&fz, v >> 1);
            op_init(&fz, i, 0, 0);
            break;
        case K_PERTURB:
            perturb(&fz, v + 1);
            break;
        case K_RESET:
            op_reset(&fz, i, v == 7);
            break;
        case K_LAW:
            op_law(&fz, i, NULL, 0, 0);
            break;
        case K_LAW_W: {
            wset W;
            int n;
            if (fz.s[i].ready) {
                W = fz.s[i].W;
            } else {
                w_initial(&W, &fz.pw);
            }
            if (v == 7 && fz.s[i].ready && fz.s[i].p.u_max > 0) { /* |u| = u_max exactly */
                unsigned k = u8(&fz);
                saturate_exactly(&fz, i, &W, (int)(k % NW), (int)((k / NW) & 1));
            } else {
                for (n = 0; n <= v; ++n) {
                    ctrl_real *w = w_at(&W, (int)(u8(&fz) % NW));
                    *w = weight_value(&fz, *w);
                }
            }
            op_law(&fz, i, &W, 0, 0);
            break;
        }
        case K_NULLS:
            if (v < 3) {
                op_step(&fz, i, v + 1);
            } else if (v < 6) {
                op_law(&fz, i, NULL, v - 2, 0);
            } else {
                op_law(&fz, i, NULL, v == 6 ? 4 : 5, 1 + (int)(u8(&fz) % EHS_NETWORKS));
            }
            break;
        case K_INIT_NULL:
            CTRL(params_default)(NULL); /* does nothing */
            op_init(&fz, i, v & 1, !(v & 1));
            break;
        case K_SAMPLE: {
            uint16_t k;
            take(&fz, &k, sizeof k);
            set_sample(&fz, 10.0 * k / 65535.0);
            break;
        }
        case K_SET_X:
        case K_SET_X2:
            set_entry(&fz, 1);
            break;
        case K_SET_YD:
            set_entry(&fz, 0);
            break;
        case K_COPY:
            memcpy(&fz.c[1 - i], &fz.c[i], sizeof fz.c[i]);
            fz.s[1 - i] = fz.s[i];
            break;
        default:
            op_step(&fz, i, 0);
            break;
        }
    }
    stats_inputs += 1;
    stats_calls += fz.calls < MAX_CALLS ? fz.calls : MAX_CALLS;
    return 0;
}
