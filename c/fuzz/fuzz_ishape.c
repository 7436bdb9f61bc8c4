/*
 * libFuzzer harness: arbitrary parameters (counts, delays, gains, coefficients, buffer sizes,
 * x0) and arbitrary inputs for init (with and without the stability check), reset, step,
 * process and process_checked of all four filters. Invalid parameters must give a status code;
 * a valid instance must give the same bits from process (in place, in blocks) as from step, and
 * process_checked a documented status (a digital shaper's: a refused block left as it was, the
 * accepted ones the bits of step; on the kernel path the block length picks). The scheduled
 * tables (digital and SOS) and the time-varying shaper get arbitrary tables, edges and
 * tolerances, arbitrary scheduling inputs and delays (NaN, infinities, out of range): a status
 * for bad parameters, process in place in blocks equal to step, a documented status from
 * process. The multi-channel SOS call must give every channel the bits of its own stream.
 * Anything else aborts.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ishape.h"
#include "../src/multi_simd.h"

#define MAX_TAPS 40u
#define MAX_LEN 2048u
#define MAX_SECTIONS 8u
#define MAX_N 512u

typedef struct {
    const uint8_t *p;
    size_t left;
} bytes;

static uint32_t take_u32(bytes *b, unsigned width)
{
    uint32_t v = 0u;
    unsigned i;
    for (i = 0u; i < width && b->left > 0u; ++i, ++b->p, --b->left) {
        v = (v << 8) | *b->p;
    }
    return v;
}

static double take_f64(bytes *b)
{
    double v = 0.0;
    uint8_t raw[sizeof v] = {0};
    size_t k = b->left < sizeof raw ? b->left : sizeof raw;
    memcpy(raw, b->p, k);
    b->p += k;
    b->left -= k;
    memcpy(&v, raw, sizeof v);
    return v;
}

/* Either a raw bit pattern (NaN, inf, huge) or a tame value, so both paths get exercised. */
static double take_value(bytes *b)
{
    return (take_u32(b, 1u) & 1u) ? take_f64(b) : (double)(int8_t)take_u32(b, 1u) / 16.0;
}

/* Same bits, or both NaN (a compiler may commute an addition, which changes a NaN's payload). */
static int same64(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0 || (a != a && b != b);
}

static int same32(float a, float b)
{
    return memcmp(&a, &b, sizeof a) == 0 || (a != a && b != b);
}

/* process_checked in blocks, in place, against step() on a twin: a block holding a non-finite
 * input is refused and left as it was (y and the history), an accepted one equals step() over
 * the accepted blocks, and OK means every output is finite. */
static void checked_f64(ishape_digital_f64 *s, ishape_digital_f64 *ref, const double *x,
                        double *y, uint32_t n, uint32_t block, ishape_internal_path path)
{
    uint32_t k, j;
    memcpy(y, x, n * sizeof *y);
    for (k = 0u; k < n; k += block) {
        const uint32_t m = n - k < block ? n - k : block;
        int finite = 1, outputs = 1;
        ishape_status st;
        for (j = k; j < k + m; ++j) {
            finite &= x[j] - x[j] == 0.0;
        }
        st = ishape_internal_digital_checked_f64(s, y + k, y + k, m, path);
        for (j = k; j < k + m; ++j) {
            if (!finite ? memcmp(&y[j], &x[j], sizeof y[j]) != 0
                        : !same64(ishape_digital_step_f64(ref, x[j]), y[j])) {
                abort();
            }
            outputs &= y[j] - y[j] == 0.0;
        }
        if (finite ? (st != ISHAPE_OK && st != ISHAPE_ERR_OVERFLOW) ||
                         (st == ISHAPE_OK) != outputs
                   : st != ISHAPE_ERR_NONFINITE) {
            abort();
        }
    }
}

static void checked_f32(ishape_digital_f32 *s, ishape_digital_f32 *ref, const float *x,
                        float *y, uint32_t n, uint32_t block, ishape_internal_path path)
{
    uint32_t k, j;
    memcpy(y, x, n * sizeof *y);
    for (k = 0u; k < n; k += block) {
        const uint32_t m = n - k < block ? n - k : block;
        int finite = 1, outputs = 1;
        ishape_status st;
        for (j = k; j < k + m; ++j) {
            finite &= x[j] - x[j] == 0.0f;
        }
        st = ishape_internal_digital_checked_f32(s, y + k, y + k, m, path);
        for (j = k; j < k + m; ++j) {
            if (!finite ? memcmp(&y[j], &x[j], sizeof y[j]) != 0
                        : !same32(ishape_digital_step_f32(ref, x[j]), y[j])) {
                abort();
            }
            outputs &= y[j] - y[j] == 0.0f;
        }
        if (finite ? (st != ISHAPE_OK && st != ISHAPE_ERR_OVERFLOW) ||
                         (st == ISHAPE_OK) != outputs
                   : st != ISHAPE_ERR_NONFINITE) {
            abort();
        }
    }
}

static void fuzz_digital(bytes *b, int single)
{
    uint32_t delays[MAX_TAPS];
    double g64[MAX_TAPS];
    float g32[MAX_TAPS];
    static double buf64[2][MAX_LEN];
    static float buf32[2][MAX_LEN];
    static double chk64[2][MAX_LEN];
    static float chk32[2][MAX_LEN];
    double x64[MAX_N], y64[MAX_N];
    float x32[MAX_N], y32[MAX_N];
    ishape_digital_f64 a, c, d, r;
    ishape_digital_f32 a32, c32, d32, r32;
    const uint32_t n_taps = take_u32(b, 1u) % (MAX_TAPS + 1u);
    const uint32_t stride = take_u32(b, 1u) & 1u;
    uint32_t len, n, k, block;
    ishape_internal_path path;
    double x0;
    ishape_status st1, st2;
    for (k = 0u; k < n_taps; ++k) {
        /* increasing in most cases, arbitrary when stride == 0 */
        delays[k] = stride ? (k ? delays[k - 1u] : 0u) + take_u32(b, 1u) % 64u : take_u32(b, 2u);
        g64[k] = take_value(b);
        g32[k] = (float)g64[k];
    }
    len = take_u32(b, 2u) % (MAX_LEN + 1u);
    x0 = take_value(b);
    n = take_u32(b, 2u) % (MAX_N + 1u);
    block = 1u + take_u32(b, 1u) % 64u;
    path = (ishape_internal_path)(block % 3u); /* portable, SSE2, AVX2 (or the best below) */
    for (k = 0u; k < n; ++k) {
        x64[k] = take_value(b);
        x32[k] = (float)x64[k];
    }
    if (!single) {
        st1 = ishape_digital_init_f64(&a, delays, g64, n_taps, buf64[0], len);
        st2 = ishape_digital_init_f64(&c, delays, g64, n_taps, buf64[1], len);
        if (st1 != st2 || st1 > 0 || st1 < ISHAPE_ERR_STEADY) {
            abort();
        }
        if (ishape_digital_reset_f64(&a, x0) != ishape_digital_reset_f64(&c, x0)) {
            abort();
        }
        memcpy(y64, x64, sizeof y64);
        for (k = 0u; k < n; k += block) {
            ishape_internal_digital_process_f64(&c, y64 + k, y64 + k,
                                                n - k < block ? n - k : block, path);
        }
        for (k = 0u; k < n; ++k) {
            if (!same64(ishape_digital_step_f64(&a, x64[k]), y64[k])) {
                abort();
            }
        }
        if (st1 == ISHAPE_OK &&
            ishape_digital_init_f64(&d, delays, g64, n_taps, chk64[0], len) == ISHAPE_OK &&
            ishape_digital_init_f64(&r, delays, g64, n_taps, chk64[1], len) == ISHAPE_OK &&
            ishape_digital_reset_f64(&d, x0) == ISHAPE_OK &&
            ishape_digital_reset_f64(&r, x0) == ISHAPE_OK) {
            checked_f64(&d, &r, x64, y64, n, block, path);
        }
    } else {
        st1 = ishape_digital_init_f32(&a32, delays, g32, n_taps, buf32[0], len);
        st2 = ishape_digital_init_f32(&c32, delays, g32, n_taps, buf32[1], len);
        if (st1 != st2 || st1 > 0 || st1 < ISHAPE_ERR_STEADY) {
            abort();
        }
        if (ishape_digital_reset_f32(&a32, (float)x0) != ishape_digital_reset_f32(&c32, (float)x0)) {
            abort();
        }
        memcpy(y32, x32, sizeof y32);
        for (k = 0u; k < n; k += block) {
            ishape_internal_digital_process_f32(&c32, y32 + k, y32 + k,
                                                n - k < block ? n - k : block, path);
        }
        for (k = 0u; k < n; ++k) {
            if (!same32(ishape_digital_step_f32(&a32, x32[k]), y32[k])) {
                abort();
            }
        }
        if (st1 == ISHAPE_OK &&
            ishape_digital_init_f32(&d32, delays, g32, n_taps, chk32[0], len) == ISHAPE_OK &&
            ishape_digital_init_f32(&r32, delays, g32, n_taps, chk32[1], len) == ISHAPE_OK &&
            ishape_digital_reset_f32(&d32, (float)x0) == ISHAPE_OK &&
            ishape_digital_reset_f32(&r32, (float)x0) == ISHAPE_OK) {
            checked_f32(&d32, &r32, x32, y32, n, block, path);
        }
    }
}

static void fuzz_sos(bytes *b, int single)
{
    double sos64[6u * MAX_SECTIONS];
    float sos32[6u * MAX_SECTIONS];
    double z64[2][2u * MAX_SECTIONS];
    float z32[2][2u * MAX_SECTIONS];
    double x64[MAX_N], y64[MAX_N];
    float x32[MAX_N], y32[MAX_N];
    ishape_sos_f64 a, c;
    ishape_sos_f32 a32, c32;
    const uint32_t n_sections = take_u32(b, 1u) % (MAX_SECTIONS + 1u);
    const uint32_t force_a0 = take_u32(b, 1u) & 1u;
    const uint32_t unstable = take_u32(b, 1u) & 1u;
    uint32_t k, n, block;
    double x0;
    for (k = 0u; k < 6u * n_sections; ++k) {
        sos64[k] = (force_a0 && k % 6u == 3u) ? 1.0 : take_value(b);
        sos32[k] = (float)sos64[k];
    }
    x0 = take_value(b);
    n = take_u32(b, 2u) % (MAX_N + 1u);
    block = 1u + take_u32(b, 1u) % 64u;
    for (k = 0u; k < n; ++k) {
        x64[k] = take_value(b);
        x32[k] = (float)x64[k];
    }
    if (!single) {
        ishape_status (*init)(ishape_sos_f64 *, const double *, uint32_t, double *) =
            unstable ? ishape_sos_init_unstable_f64 : ishape_sos_init_f64;
        ishape_status st = init(&a, sos64, n_sections, z64[0]);
        if (st != init(&c, sos64, n_sections, z64[1]) || st > 0 || st < ISHAPE_ERR_UNSTABLE
            || (unstable && st == ISHAPE_ERR_UNSTABLE)) {
            abort();
        }
        if (ishape_sos_reset_f64(&a, x0) != ishape_sos_reset_f64(&c, x0)) {
            abort();
        }
        memcpy(y64, x64, sizeof y64);
        for (k = 0u; k < n; k += block) {
            ishape_sos_process_f64(&c, y64 + k, y64 + k, n - k < block ? n - k : block);
        }
        for (k = 0u; k < n; ++k) {
            if (!same64(ishape_sos_step_f64(&a, x64[k]), y64[k])) {
                abort();
            }
        }
        st = ishape_sos_process_checked_f64(&a, x64, y64, n);
        if (st != ISHAPE_OK && st != ISHAPE_ERR_NONFINITE && st != ISHAPE_ERR_OVERFLOW
            && st != ISHAPE_ERR_COUNT) {
            abort();
        }
    } else {
        ishape_status (*init)(ishape_sos_f32 *, const float *, uint32_t, float *) =
            unstable ? ishape_sos_init_unstable_f32 : ishape_sos_init_f32;
        ishape_status st = init(&a32, sos32, n_sections, z32[0]);
        if (st != init(&c32, sos32, n_sections, z32[1]) || st > 0 || st < ISHAPE_ERR_UNSTABLE
            || (unstable && st == ISHAPE_ERR_UNSTABLE)) {
            abort();
        }
        if (ishape_sos_reset_f32(&a32, (float)x0) != ishape_sos_reset_f32(&c32, (float)x0)) {
            abort();
        }
        memcpy(y32, x32, sizeof y32);
        for (k = 0u; k < n; k += block) {
            ishape_sos_process_f32(&c32, y32 + k, y32 + k, n - k < block ? n - k : block);
        }
        for (k = 0u; k < n; ++k) {
            if (!same32(ishape_sos_step_f32(&a32, x32[k]), y32[k])) {
                abort();
            }
        }
        st = ishape_sos_process_checked_f32(&a32, x32, y32, n);
        if (st != ISHAPE_OK && st != ISHAPE_ERR_NONFINITE && st != ISHAPE_ERR_OVERFLOW
            && st != ISHAPE_ERR_COUNT) {
            abort();
        }
    }
}

#define MAX_CELLS 6u

static void fuzz_sched(bytes *b)
{
    uint32_t offsets[MAX_CELLS + 1u], delays[MAX_CELLS * 8u];
    double gains[MAX_CELLS * 8u], bounds[MAX_CELLS + 1u];
    static double buf[2][MAX_LEN];
    double x[MAX_N], v[MAX_N], y[MAX_N];
    ishape_sched_f64 a, c;
    const uint32_t n_cells = take_u32(b, 1u) % (MAX_CELLS + 1u);
    const ishape_sched_policy policy = (ishape_sched_policy)(take_u32(b, 1u) % 3u);
    const double tol = take_value(b);
    uint32_t k, t, n, block, len;
    ishape_status st;
    offsets[0] = 0u;
    for (k = 0u; k < n_cells; ++k) {
        const uint32_t taps = take_u32(b, 1u) % 9u;  /* 0 taps: an invalid cell */
        offsets[k + 1u] = offsets[k] + taps;
        for (t = offsets[k]; t < offsets[k + 1u]; ++t) {
            delays[t] = (t > offsets[k] ? delays[t - 1u] : 0u) + take_u32(b, 1u) % 40u;
            gains[t] = take_value(b);
        }
    }
    for (k = 0u; k <= n_cells; ++k) {
        bounds[k] = (k ? bounds[k - 1u] : 0.0) + take_value(b);
    }
    len = take_u32(b, 2u) % (MAX_LEN + 1u);
    n = take_u32(b, 2u) % (MAX_N + 1u);
    block = 1u + take_u32(b, 1u) % 64u;
    for (k = 0u; k < n; ++k) {
        x[k] = take_value(b);
        v[k] = take_value(b);
    }
    st = ishape_sched_init_f64(&a, offsets, delays, gains, bounds, n_cells, policy, tol, buf[0],
                               len);
    if (st != ishape_sched_init_f64(&c, offsets, delays, gains, bounds, n_cells, policy, tol,
                                    buf[1], len) || st > 0 || st < ISHAPE_ERR_BOUNDS) {
        abort();
    }
    memcpy(y, x, sizeof y);
    for (k = 0u; k < n; k += block) {
        st = ishape_sched_process_f64(&c, y + k, v + k, y + k, n - k < block ? n - k : block);
        if (st != ISHAPE_OK && st != ISHAPE_ERR_RANGE && st != ISHAPE_ERR_COUNT) {
            abort();
        }
    }
    for (k = 0u; k < n; ++k) {
        if (!same64(ishape_sched_step_f64(&a, x[k], v[k]), y[k]) ||
            (a.n_cells > 0u && a.cell >= a.n_cells)) {
            abort();
        }
    }
}

static void fuzz_sched_sos(bytes *b)
{
    double sos[6u * MAX_SECTIONS * MAX_CELLS], bounds[MAX_CELLS + 1u];
    double z[2][6u * MAX_SECTIONS];
    double x[MAX_N], v[MAX_N], y[MAX_N];
    ishape_sched_sos_f64 a, c;
    const uint32_t n_cells = take_u32(b, 1u) % (MAX_CELLS + 1u);
    const uint32_t n_sections = take_u32(b, 1u) % (MAX_SECTIONS + 1u);
    const uint32_t force_a0 = take_u32(b, 1u) & 1u;
    uint32_t k, n, block;
    double x0, v0;
    ishape_status st;
    for (k = 0u; k < 6u * n_sections * n_cells; ++k) {
        sos[k] = (force_a0 && k % 6u == 3u) ? 1.0 : take_value(b);
    }
    for (k = 0u; k <= n_cells; ++k) {
        bounds[k] = (k ? bounds[k - 1u] : 0.0) + take_value(b);
    }
    x0 = take_value(b);
    v0 = take_value(b);
    n = take_u32(b, 2u) % (MAX_N + 1u);
    block = 1u + take_u32(b, 1u) % 64u;
    for (k = 0u; k < n; ++k) {
        x[k] = take_value(b);
        v[k] = take_value(b);
    }
    st = ishape_sched_sos_init_f64(&a, sos, n_sections, bounds, n_cells, z[0]);
    if (st != ishape_sched_sos_init_f64(&c, sos, n_sections, bounds, n_cells, z[1]) || st > 0 ||
        st < ISHAPE_ERR_BOUNDS) {
        abort();
    }
    if (ishape_sched_sos_reset_f64(&a, x0, v0) != ishape_sched_sos_reset_f64(&c, x0, v0)) {
        abort();
    }
    memcpy(y, x, sizeof y);
    for (k = 0u; k < n; k += block) {
        st = ishape_sched_sos_process_f64(&c, y + k, v + k, y + k,
                                          n - k < block ? n - k : block);
        if (st != ISHAPE_OK && st != ISHAPE_ERR_RANGE && st != ISHAPE_ERR_COUNT) {
            abort();
        }
    }
    for (k = 0u; k < n; ++k) {
        if (!same64(ishape_sched_sos_step_f64(&a, x[k], v[k]), y[k])) {
            abort();
        }
    }
}

static void fuzz_tv_multi(bytes *b)
{
    double amps[MAX_TAPS], d[MAX_N * 4u];
    static double buf[2][MAX_LEN];
    double x[MAX_N], y[MAX_N], sos[6u * MAX_SECTIONS], z[5][2u * MAX_SECTIONS];
    ishape_tv_f64 a, c;
    ishape_sos_f64 m[4], one;
    const uint32_t n_taps = take_u32(b, 1u) % 5u;
    const uint32_t n_sections = 1u + take_u32(b, 1u) % MAX_SECTIONS;
    uint32_t k, n, len, block, ch, j;
    ishape_status st;
    for (k = 0u; k < n_taps; ++k) {
        amps[k] = take_value(b);
    }
    len = take_u32(b, 2u) % (MAX_LEN + 1u);
    n = take_u32(b, 2u) % (MAX_N + 1u);
    block = 1u + take_u32(b, 1u) % 64u;
    for (k = 0u; k < n; ++k) {
        x[k] = take_value(b);
    }
    for (k = 0u; k < n * n_taps; ++k) {
        d[k] = take_value(b) * 8.0;
    }
    st = ishape_tv_init_f64(&a, amps, n_taps, buf[0], len);
    if (st != ishape_tv_init_f64(&c, amps, n_taps, buf[1], len) || st > 0 ||
        st < ISHAPE_ERR_BUFFER) {
        abort();
    }
    memcpy(y, x, sizeof y);
    for (k = 0u; k < n; k += block) {
        st = ishape_tv_process_f64(&c, y + k, d + k * n_taps, y + k,
                                   n - k < block ? n - k : block);
        if (st != ISHAPE_OK && st != ISHAPE_ERR_RANGE && st != ISHAPE_ERR_COUNT) {
            abort();
        }
    }
    for (k = 0u; k < n; ++k) {
        if (!same64(ishape_tv_step_f64(&a, x[k], d + k * n_taps), y[k])) {
            abort();
        }
    }
    /* four channels of a stable cascade (a0 = 1, |a2| < 1, |a1| < 1 + a2 by construction) */
    for (k = 0u; k < n_sections; ++k) {
        double *row = sos + 6u * k;
        row[0] = take_value(b);
        row[1] = take_value(b);
        row[2] = take_value(b);
        row[3] = 1.0;
        row[5] = (double)((int8_t)take_u32(b, 1u)) / 130.0;
        row[4] = (1.0 + row[5]) * (double)((int8_t)take_u32(b, 1u)) / 130.0;
    }
    ch = 4u;
    for (k = 0u; k < ch; ++k) {
        if (ishape_sos_init_f64(&m[k], sos, n_sections, z[k]) != ISHAPE_OK) {
            return;  /* a non-finite coefficient */
        }
    }
    memcpy(y, x, sizeof y);
    ishape_sos_process_multi_f64(m, ch, y, y, n / ch);
    for (k = 0u; k < ch; ++k) {
        ishape_sos_init_f64(&one, sos, n_sections, z[4]);
        for (j = 0u; j < n / ch; ++j) {
            if (!same64(ishape_sos_step_f64(&one, x[j * ch + k]), y[j * ch + k])) {
                abort();
            }
        }
    }
}

/* float32 time-varying delays on buffers just past 2^24 and 2^26 samples, with raw delays (NaN,
 * infinities, huge): every read stays inside the buffer (ASan), process equals step, and a
 * delay at or past the clamp reads the sample buffer_len - 2 back (issue 23). */
static void fuzz_tv_large(bytes *b)
{
    static float buf[(1u << 26) + 16u];
    float amps[3], d[8u * 3u], x[8], y[8];
    ishape_tv_f32 s;
    const uint32_t n_taps = 1u + take_u32(b, 1u) % 3u;
    const uint32_t len = ((take_u32(b, 1u) & 1u) ? (1u << 26) : (1u << 24)) +
                         take_u32(b, 1u) % 16u;
    const uint32_t n = 1u + take_u32(b, 1u) % 8u;
    uint32_t k;
    ishape_status st;
    for (k = 0u; k < n_taps; ++k) {
        amps[k] = 1.0f;
    }
    for (k = 0u; k < n; ++k) {
        x[k] = (float)(int8_t)take_u32(b, 1u);
    }
    for (k = 0u; k < n * n_taps; ++k) {
        const double v = take_value(b);
        d[k] = (take_u32(b, 1u) & 1u) ? (float)v : (float)(len - 2u) + (float)(v * 4.0);
    }
    if (ishape_tv_init_f32(&s, amps, n_taps, buf, len) != ISHAPE_OK) {
        abort();
    }
    st = ishape_tv_process_f32(&s, x, d, y, n);
    if (st != ISHAPE_OK && st != ISHAPE_ERR_RANGE) {
        abort();
    }
    if (ishape_tv_reset_f32(&s, 0.0f) != ISHAPE_OK) {
        abort();
    }
    for (k = 0u; k < n; ++k) {
        const float one = ishape_tv_step_f32(&s, x[k], d + k * n_taps);
        if (memcmp(&one, &y[k], sizeof one) != 0 && !(one != one && y[k] != y[k])) {
            abort();
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#ifdef ISHAPE_FUZZ_LARGE
/* The large buffers are their own target (fuzz_ishape_large): an input fills 2^24 or 2^26 floats
 * twice, about 3 s of instrumented CPU, so among the others (1 in 64 inputs) they took the whole
 * time budget, and replaying the corpus's large inputs at start took all of it (68 runs in 45 s). */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    bytes b;
    b.p = data;
    b.left = size;
    fuzz_tv_large(&b);
    return 0;
}
#else
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    bytes b;
    uint32_t which;
    b.p = data;
    b.left = size;
    which = take_u32(&b, 1u) % 7u;
    if (which < 2u) {
        fuzz_digital(&b, (int)which);
    } else if (which < 4u) {
        fuzz_sos(&b, (int)(which - 2u));
    } else if (which == 4u) {
        fuzz_sched(&b);
    } else if (which == 5u) {
        fuzz_sched_sos(&b);
    } else {
        fuzz_tv_multi(&b);
    }
    return 0;
}
#endif
