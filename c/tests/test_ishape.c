/*
 * Tests of the ishape library: parameter checks, reset, step/process equivalence, and the shared
 * test vectors written by tests/vectors/generate.py (pass their paths as arguments).
 * Prints one line per failure and a last line "N passed, N failed"; exit status 1 on a failure.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ishape.h"

static int n_passed;
static int n_failed;

static void check(int ok, const char *what, const char *where)
{
    if (ok) {
        ++n_passed;
    } else {
        ++n_failed;
        printf("FAIL %s: %s\n", where, what);
    }
}

static int same_bits64(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

static int same_bits32(float a, float b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

/* ------------------------------------------------------------------ unit tests */

static void test_digital_checks(void)
{
    static const uint32_t d[3] = {0u, 5u, 9u};
    static const uint32_t d_bad[3] = {0u, 5u, 5u};
    static const double g[3] = {0.25, 0.5, 0.25};
    double g_nan[3] = {0.25, 0.5, 0.25};
    double buf[10];
    ishape_digital_f64 s;
    g_nan[1] = NAN;
    check(ishape_digital_init_f64(NULL, d, g, 3u, buf, 10u) == ISHAPE_ERR_NULL, "NULL s",
          "digital init");
    check(ishape_digital_init_f64(&s, NULL, g, 3u, buf, 10u) == ISHAPE_ERR_NULL, "NULL delays",
          "digital init");
    check(ishape_digital_init_f64(&s, d, g, 0u, buf, 10u) == ISHAPE_ERR_COUNT, "0 taps",
          "digital init");
    check(ishape_digital_init_f64(&s, d, g, ISHAPE_MAX_TAPS + 1u, buf, 10u) == ISHAPE_ERR_COUNT,
          "too many taps", "digital init");
    check(ishape_digital_init_f64(&s, d_bad, g, 3u, buf, 10u) == ISHAPE_ERR_DELAYS,
          "repeated delay", "digital init");
    check(ishape_digital_init_f64(&s, d, g_nan, 3u, buf, 10u) == ISHAPE_ERR_NONFINITE,
          "NaN gain", "digital init");
    check(ishape_digital_init_f64(&s, d, g, 3u, buf, 9u) == ISHAPE_ERR_BUFFER,
          "buffer_len == max delay", "digital init");
    check(ishape_digital_step_f64(&s, 3.5) == 3.5, "failed init passes input through",
          "digital init");
    {
        const double x[3] = {1.0, -2.0, 0.5};
        double y[3] = {0.0, 0.0, 0.0};
        ishape_digital_process_f64(&s, x, y, 3u);
        check(y[0] == 1.0 && y[1] == -2.0 && y[2] == 0.5, "failed init: process copies",
              "digital init");
        ishape_digital_process_f64(&s, NULL, y, 3u);
        ishape_digital_process_f64(&s, x, NULL, 3u);
        ishape_digital_process_f64(&s, x, y, 0u);
        check(y[1] == -2.0, "NULL arrays and n = 0 are no-ops", "digital process");
    }
    check(ishape_digital_init_f64(&s, d, g, 3u, buf, 10u) == ISHAPE_OK, "valid", "digital init");
    check(ishape_digital_reset_f64(&s, INFINITY) == ISHAPE_ERR_NONFINITE, "infinite x0",
          "digital reset");
    check(ishape_digital_reset_f64(&s, 2.0) == ISHAPE_OK, "x0 = 2", "digital reset");
    check(ishape_digital_step_f64(&s, 2.0) == 2.0, "bumpless start at x0", "digital reset");
}

static void test_sos_checks(void)
{
    static const double sos[12] = {0.5, 0.2, 0.5, 1.0, -0.3, 0.2, 1.0, 0.0, 0.0, 1.0, 0.1, 0.0};
    static const double bad_a0[6] = {1.0, 0.0, 0.0, 2.0, 0.0, 0.0};
    static const double integrator[6] = {1.0, 0.0, 0.0, 1.0, -1.0, 0.0};
    double nan_sos[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 0.0};
    double zi[4];
    ishape_sos_f64 s;
    double y = 0.0;
    int k;
    nan_sos[2] = NAN;
    check(ishape_sos_init_f64(&s, NULL, 2u, zi) == ISHAPE_ERR_NULL, "NULL sos", "sos init");
    check(ishape_sos_init_f64(&s, sos, 0u, zi) == ISHAPE_ERR_COUNT, "0 sections", "sos init");
    check(ishape_sos_init_f64(&s, bad_a0, 1u, zi) == ISHAPE_ERR_A0, "a0 = 2", "sos init");
    check(ishape_sos_init_f64(&s, nan_sos, 1u, zi) == ISHAPE_ERR_NONFINITE, "NaN", "sos init");
    check(ishape_sos_step_f64(&s, -1.25) == -1.25, "failed init passes input through",
          "sos init");
    {
        const double x[2] = {4.0, -0.5};
        double y[2] = {0.0, 0.0};
        ishape_sos_process_f64(&s, x, y, 2u);
        check(y[0] == 4.0 && y[1] == -0.5, "failed init: process copies", "sos init");
        ishape_sos_process_f64(&s, NULL, y, 2u);
        check(y[0] == 4.0, "NULL input is a no-op", "sos process");
    }
    check(ishape_sos_init_f64(&s, integrator, 1u, zi) == ISHAPE_ERR_UNSTABLE,
          "an integrator is refused by init", "sos init");
    check(ishape_sos_init_unstable_f64(&s, integrator, 1u, zi) == ISHAPE_OK,
          "integrator accepted on request", "sos init");
    check(ishape_sos_reset_f64(&s, 1.0) == ISHAPE_ERR_STEADY, "no steady state", "sos reset");
    check(ishape_sos_reset_f64(&s, 0.0) == ISHAPE_OK, "x0 = 0 always works", "sos reset");
    check(ishape_sos_init_f64(&s, sos, 2u, zi) == ISHAPE_OK, "valid", "sos init");
    check(ishape_sos_reset_f64(&s, 3.0) == ISHAPE_OK, "x0 = 3", "sos reset");
    for (k = 0; k < 50; ++k) {
        y = ishape_sos_step_f64(&s, 3.0);
    }
    /* dc gain: (1.2 / 0.9) * (1 / 1.1) */
    check(fabs(y - 3.0 * (1.2 / 0.9) / 1.1) < 1e-12, "steady output after reset", "sos reset");
}

/* step and process of every variant take a NULL instance (and NULL arrays) without reading it. */
static void test_null(void)
{
    double x64[3] = {1.0, 2.0, 3.0}, y64[3] = {7.0, 7.0, 7.0};
    float x32[3] = {1.0f, 2.0f, 3.0f}, y32[3] = {7.0f, 7.0f, 7.0f};
    const char *w = "NULL instance";
    check(ishape_digital_step_f64(NULL, 1.5) == 1.5, "digital step f64 returns x", w);
    check(ishape_digital_step_f32(NULL, 1.5f) == 1.5f, "digital step f32 returns x", w);
    check(ishape_sos_step_f64(NULL, 1.5) == 1.5, "sos step f64 returns x", w);
    check(ishape_sos_step_f32(NULL, 1.5f) == 1.5f, "sos step f32 returns x", w);
    ishape_digital_process_f64(NULL, x64, y64, 3u);
    ishape_sos_process_f64(NULL, x64, y64, 3u);
    ishape_digital_process_f32(NULL, x32, y32, 3u);
    ishape_sos_process_f32(NULL, x32, y32, 3u);
    check(y64[0] == 7.0 && y32[2] == 7.0f, "process with NULL s leaves y", w);
    check(ishape_digital_process_checked_f64(NULL, x64, y64, 3u) == ISHAPE_ERR_NULL &&
              ishape_digital_process_checked_f32(NULL, x32, y32, 3u) == ISHAPE_ERR_NULL &&
              ishape_sos_process_checked_f64(NULL, x64, y64, 3u) == ISHAPE_ERR_NULL &&
              ishape_sos_process_checked_f32(NULL, x32, y32, 3u) == ISHAPE_ERR_NULL,
          "process_checked with NULL s is ISHAPE_ERR_NULL", w);
    {
        static const uint32_t d[1] = {0u};
        static const double g[1] = {1.0};
        static const double sos[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 0.0};
        double buf[2], zi[2];
        ishape_digital_f64 a;
        ishape_sos_f64 b;
        check(ishape_digital_init_f64(&a, d, g, 1u, buf, 2u) == ISHAPE_OK &&
                  ishape_sos_init_f64(&b, sos, 1u, zi) == ISHAPE_OK, "init", w);
        ishape_digital_process_f64(&a, x64, NULL, 3u);
        ishape_digital_process_f64(&a, NULL, y64, 3u);
        ishape_sos_process_f64(&b, x64, NULL, 3u);
        check(y64[0] == 7.0, "process with a NULL array is a no-op", w);
        check(ishape_digital_process_checked_f64(&a, NULL, y64, 3u) == ISHAPE_ERR_NULL &&
                  ishape_sos_process_checked_f64(&b, x64, NULL, 3u) == ISHAPE_ERR_NULL,
              "process_checked with a NULL array is ISHAPE_ERR_NULL", w);
        check(ishape_digital_process_checked_f64(&a, NULL, NULL, 0u) == ISHAPE_OK &&
                  ishape_sos_process_checked_f64(&b, NULL, NULL, 0u) == ISHAPE_OK,
              "n = 0 needs no arrays", w);
    }
}

/* The sizing macros never wrap: 64-bit results, also as constant expressions. */
typedef char buffer_len_does_not_wrap[ISHAPE_DIGITAL_BUFFER_LEN(0xFFFFFFFFu, 1u) > 0xFFFFFFFFu
                                          ? 1 : -1];
typedef char state_len_does_not_wrap[ISHAPE_SOS_STATE_LEN(0x80000000u) == 0x100000000u ? 1 : -1];

static void test_macros(void)
{
    /* volatile: evaluated at run time, where UBSan watches the arithmetic */
    volatile uint32_t big = 0xFFFFFFFFu, delay = ISHAPE_MAX_DELAY;
    volatile size_t wide = (size_t)0xFFFFFFFFu;
    const char *w = "sizing macros";
    check(ISHAPE_DIGITAL_BUFFER_LEN(big, big) == 0x1FFFFFFFEull, "buffer len of 2 x (2^32-1)", w);
    check(ISHAPE_DIGITAL_BUFFER_LEN(delay, 512u) == 0x7FFFFFFEull + 512u, "max delay + 512", w);
    check(ISHAPE_DIGITAL_BUFFER_LEN(wide, 1u) == 0x100000000ull, "size_t argument", w);
    check(ISHAPE_SOS_STATE_LEN(big) == 2ull * 0xFFFFFFFFull, "state len", w);
    check(ISHAPE_SOS_COEFF_LEN(big) == 6ull * 0xFFFFFFFFull, "coefficient len", w);
    check(ISHAPE_DIGITAL_BUFFER_LEN(63u, 256u) == 319u && ISHAPE_SOS_STATE_LEN(3u) == 6u &&
              ISHAPE_SOS_COEFF_LEN(3u) == 18u, "small values", w);
}

/* init refuses poles on or outside the unit circle; init_unstable takes them. */
static void test_unstable(void)
{
    static const double outside[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 1.5};
    static const double on_circle[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 1.0};
    static const double real_out[6] = {1.0, 0.0, 0.0, 1.0, -1.95, 0.95};
    static const double inside[6] = {1.0, 0.0, 0.0, 1.0, -1.9, 0.9999};
    static const float outside32[6] = {1.0f, 0.0f, 0.0f, 1.0f, 1.0f, 0.0f};
    double zi[2];
    float zi32[2];
    ishape_sos_f64 s;
    ishape_sos_f32 s32;
    const char *w = "sos stability";
    check(ishape_sos_init_f64(&s, outside, 1u, zi) == ISHAPE_ERR_UNSTABLE, "|a2| > 1", w);
    check(ishape_sos_step_f64(&s, 2.0) == 2.0, "refused: passes input through", w);
    check(ishape_sos_init_f64(&s, on_circle, 1u, zi) == ISHAPE_ERR_UNSTABLE, "poles +-j", w);
    check(ishape_sos_init_f64(&s, real_out, 1u, zi) == ISHAPE_ERR_UNSTABLE, "pole at 1.0", w);
    check(ishape_sos_init_f64(&s, inside, 1u, zi) == ISHAPE_OK, "radius 0.99995 accepted", w);
    check(ishape_sos_init_f32(&s32, outside32, 1u, zi32) == ISHAPE_ERR_UNSTABLE, "f32: z = -1",
          w);
    check(ishape_sos_init_unstable_f64(&s, outside, 1u, zi) == ISHAPE_OK &&
              ishape_sos_init_unstable_f32(&s32, outside32, 1u, zi32) == ISHAPE_OK,
          "init_unstable accepts", w);
    check(ishape_sos_step_f64(&s, 1.0) == 1.0 && ishape_sos_step_f64(&s, 0.0) == 0.0 &&
              ishape_sos_step_f64(&s, 0.0) == -1.5, "and runs it", w);
}

/* After an impulse, a lightly damped section decays to an exact zero state at the first flush
 * check point after the decay crosses DBL_MIN (FLT_MIN), instead of cycling in the subnormal
 * range; the state is subnormal for at most ISHAPE_FLUSH_INTERVAL samples; process() agrees
 * with step() through the flush. */
static void test_flush(void)
{
    /* poles at radius 0.995, angle 0.3 rad */
    static const double sos[6] = {1.0, 0.0, 0.0, 1.0, -2.0 * 0.995 * 0.955336489125606,
                                  0.995 * 0.995};
    static float sos32[6];
    static double x[200000];
    static double y[200000];
    double zi[2], zi_b[2];
    float zi32[2];
    ishape_sos_f64 s, b;
    ishape_sos_f32 s32;
    unsigned long j, subnormal = 0u, longest = 0u, zero_at = 0u, zero_at32 = 0u, differ = 0u;
    const char *w = "subnormal flush";
    for (j = 0u; j < 6u; ++j) {
        sos32[j] = (float)sos[j];
    }
    check(ishape_sos_init_f64(&s, sos, 1u, zi) == ISHAPE_OK &&
              ishape_sos_init_f64(&b, sos, 1u, zi_b) == ISHAPE_OK &&
              ishape_sos_init_f32(&s32, sos32, 1u, zi32) == ISHAPE_OK, "init", w);
    x[0] = 1.0;
    for (j = 0u; j < 200000u; ++j) {
        const double out = ishape_sos_step_f64(&s, x[j]);
        (void)ishape_sos_step_f32(&s32, (float)x[j]);
        y[j] = out;
        if ((zi[0] != 0.0 || zi[1] != 0.0) && fabs(zi[0]) < DBL_MIN && fabs(zi[1]) < DBL_MIN) {
            longest = ++subnormal > longest ? subnormal : longest;
        } else {
            subnormal = 0u;
        }
        if (zero_at == 0u && zi[0] == 0.0 && zi[1] == 0.0) {
            zero_at = j;
        }
        if (zero_at32 == 0u && zi32[0] == 0.0f && zi32[1] == 0.0f) {
            zero_at32 = j;
        }
    }
    check(longest > 0u && longest < ISHAPE_FLUSH_INTERVAL,
          "both entries subnormal for fewer than ISHAPE_FLUSH_INTERVAL samples", w);
    check(zero_at > 0u && zi[0] == 0.0 && zi[1] == 0.0, "float64 state reaches exact zero", w);
    check(zero_at32 > 0u && zi32[0] == 0.0f && zi32[1] == 0.0f, "float32 state reaches zero", w);
    /* |z| ~ 0.995^n: below DBL_MIN after about 141,700 samples, FLT_MIN after 17,500 */
    check(zero_at > 130000u && zero_at < 150000u, "float64 zero where the decay says", w);
    check(zero_at32 > 15000u && zero_at32 < 20000u, "float32 zero where the decay says", w);
    ishape_sos_process_f64(&b, x, x, 200000u);
    for (j = 0u; j < 200000u; ++j) {
        differ += !same_bits64(x[j], y[j]);
    }
    check(differ == 0u, "process equals step bit for bit through the flush", w);
}

/* process_checked: non-finite input is refused before it reaches the state; overflow reported. */
static void test_checked(void)
{
    static const uint32_t d[2] = {0u, 2u};
    static const double g[2] = {0.75, 0.75};
    static const float g32[2] = {0.75f, 0.75f};
    static const double sos[6] = {0.5, 0.5, 0.0, 1.0, -0.5, 0.0};
    static const float sos32[6] = {0.5f, 0.5f, 0.0f, 1.0f, -0.5f, 0.0f};
    double buf[3], zi[2], ref_zi[2];
    float buf32[3], zi32[2];
    ishape_digital_f64 dg;
    ishape_digital_f32 dg32;
    ishape_sos_f64 sf, ref;
    ishape_sos_f32 sf32;
    double x[3] = {1.0, NAN, 2.0}, y[3] = {9.0, 9.0, 9.0};
    float x32[3] = {1.0f, INFINITY, 2.0f}, y32[3] = {9.0f, 9.0f, 9.0f};
    const double ok[2] = {1.0, 2.0};
    const double huge[2] = {DBL_MAX, DBL_MAX};
    double out[2];
    const char *w = "process_checked";
    check(ishape_digital_init_f64(&dg, d, g, 2u, buf, 3u) == ISHAPE_OK &&
              ishape_digital_init_f32(&dg32, d, g32, 2u, buf32, 3u) == ISHAPE_OK &&
              ishape_sos_init_f64(&sf, sos, 1u, zi) == ISHAPE_OK &&
              ishape_sos_init_f64(&ref, sos, 1u, ref_zi) == ISHAPE_OK &&
              ishape_sos_init_f32(&sf32, sos32, 1u, zi32) == ISHAPE_OK, "init", w);
    check(ishape_sos_process_checked_f64(&sf, ok, out, 2u) == ISHAPE_OK, "finite block", w);
    ishape_sos_process_f64(&ref, ok, out, 2u);
    check(ishape_sos_process_checked_f64(&sf, x, y, 3u) == ISHAPE_ERR_NONFINITE &&
              y[0] == 9.0 && same_bits64(zi[0], ref_zi[0]) && same_bits64(zi[1], ref_zi[1]),
          "sos f64: NaN refused, state and y unchanged", w);
    check(ishape_digital_process_checked_f64(&dg, x, y, 3u) == ISHAPE_ERR_NONFINITE &&
              y[2] == 9.0 && buf[0] == 0.0 && buf[1] == 0.0, "digital f64: NaN refused", w);
    check(ishape_sos_process_checked_f32(&sf32, x32, y32, 3u) == ISHAPE_ERR_NONFINITE &&
              ishape_digital_process_checked_f32(&dg32, x32, y32, 3u) == ISHAPE_ERR_NONFINITE &&
              y32[0] == 9.0f, "f32: infinity refused", w);
    check(ishape_digital_process_checked_f64(&dg, huge, out, 2u) == ISHAPE_OK,
          "0.75 DBL_MAX is finite", w);
    check(ishape_digital_process_checked_f64(&dg, huge, out, 2u) == ISHAPE_ERR_OVERFLOW &&
              isinf(out[0]), "digital: overflow reported", w);
    check(ishape_sos_process_checked_f64(&sf, huge, out, 2u) == ISHAPE_ERR_OVERFLOW,
          "sos: overflow reported", w);
    /* the documented policy: unchecked, one NaN poisons every later SOS output until reset */
    ishape_sos_process_f64(&ref, x, y, 3u);
    check(isnan(y[1]) && isnan(y[2]) && isnan(ishape_sos_step_f64(&ref, 0.0)),
          "unchecked: NaN propagates", w);
    check(ishape_sos_reset_f64(&ref, 0.0) == ISHAPE_OK && ishape_sos_step_f64(&ref, 1.0) == 0.5,
          "reset clears it", w);
    check(ishape_sos_init_f64(&sf, sos, 0u, zi) == ISHAPE_ERR_COUNT &&
              ishape_sos_process_checked_f64(&sf, ok, out, 2u) == ISHAPE_ERR_COUNT &&
              out[1] == 2.0, "failed init: copies and says so", w);
    check(ishape_digital_init_f64(&dg, d, g, 0u, buf, 3u) == ISHAPE_ERR_COUNT &&
              ishape_digital_process_checked_f64(&dg, ok, out, 2u) == ISHAPE_ERR_COUNT,
          "failed digital init: says so", w);
}

/* Input j of block i of test_checked_blocks: integers, so float32 holds them exactly. */
static double block_sample(size_t i, size_t j, size_t n)
{
    return j + 1u == n ? 1.5 : (double)((i * 31u + j * 7u) % 23u) - 11.0;
}

/* process_checked in calls shorter and longer than the room after the history (one pass over x,
 * or two), in place or not: equal to step() bit for bit; a NaN or an infinity anywhere, even in
 * the last sample, leaves y and the history as they were. Both precisions. */
static void test_checked_blocks(void)
{
    static const uint32_t d[3] = {0u, 3u, 7u};
    static const double g[3] = {0.3, 0.5, 0.2};
    static const float g32[3] = {0.3f, 0.5f, 0.2f};
    static const size_t cuts[] = {5u, 64u, 1u, 65u, 63u, 200u, 17u, 64u, 300u, 0u, 40u};
    double buf[7 + 64], ref_buf[8], x[300], y[300];
    float buf32[7 + 64], ref32[8], x32[300], y32[300];
    ishape_digital_f64 s, ref;
    ishape_digital_f32 s32, r32;
    size_t i, j;
    unsigned differ = 0u, touched = 0u, refused = 0u;
    const char *w = "process_checked blocks";
    check(ishape_digital_init_f64(&s, d, g, 3u, buf, 7u + 64u) == ISHAPE_OK &&
              ishape_digital_init_f64(&ref, d, g, 3u, ref_buf, 8u) == ISHAPE_OK &&
              ishape_digital_init_f32(&s32, d, g32, 3u, buf32, 7u + 64u) == ISHAPE_OK &&
              ishape_digital_init_f32(&r32, d, g32, 3u, ref32, 8u) == ISHAPE_OK, "init", w);
    for (i = 0u; i < sizeof cuts / sizeof cuts[0]; ++i) {
        const size_t n = cuts[i];
        double *out = i % 2u ? x : y; /* odd blocks in place */
        float *out32 = i % 2u ? x32 : y32;
        for (j = 0u; j < n; ++j) {
            x[j] = block_sample(i, j, n);
            x32[j] = (float)x[j];
            y[j] = 9.0;
            y32[j] = 9.0f;
        }
        if (n > 0u) { /* refused with the bad sample last, then the same block, finite */
            x[n - 1u] = NAN;
            x32[n - 1u] = INFINITY;
            refused += ishape_digital_process_checked_f64(&s, x, out, n) ==
                           ISHAPE_ERR_NONFINITE &&
                       ishape_digital_process_checked_f32(&s32, x32, out32, n) ==
                           ISHAPE_ERR_NONFINITE;
            for (j = 0u; j + 1u < n; ++j) {
                touched += out[j] != (out == x ? block_sample(i, j, n) : 9.0);
                touched += out32[j] != (out32 == x32 ? (float)block_sample(i, j, n) : 9.0f);
            }
            x[n - 1u] = 1.5;
            x32[n - 1u] = 1.5f;
        } else {
            ++refused;
        }
        differ += ishape_digital_process_checked_f64(&s, x, out, n) != ISHAPE_OK;
        differ += ishape_digital_process_checked_f32(&s32, x32, out32, n) != ISHAPE_OK;
        for (j = 0u; j < n; ++j) {
            const double v = block_sample(i, j, n);
            differ += !same_bits64(out[j], ishape_digital_step_f64(&ref, v));
            differ += !same_bits32(out32[j], ishape_digital_step_f32(&r32, (float)v));
        }
    }
    check(refused == sizeof cuts / sizeof cuts[0], "every block with a bad sample refused", w);
    check(touched == 0u, "a refused block leaves y (and x, in place) unchanged", w);
    check(differ == 0u, "checked calls equal step() bit for bit, before and after refusals", w);
}

/* process() in any split, in place or not, mixed with step() or not, equals step() bit for
 * bit: 4 taps, and 40 (two groups of taps per pass), in buffers from the smallest (step() alone)
 * to longer than a pass, shorter and longer than the history. */
static void test_digital_blocks(void)
{
    enum { N = 3000, TAPS = 40 };
    static const uint32_t d4[4] = {1u, 17u, 40u, 63u};
    static const double g4[4] = {0.1, 0.4, 0.3, -0.2};
    static uint32_t d40[TAPS];
    static double g40[TAPS], x[N], ref[N], y[N], buf_a[200], buf_b[200 + 700];
    const uint32_t rooms[5] = {1u, 16u, 20u, 100u, 700u};
    const size_t splits[5] = {1u, 7u, 333u, N, 0u}; /* 0: 97 by process, then 23 by step */
    const uint32_t *d;
    const double *g;
    ishape_digital_f64 a, b;
    uint32_t nt, k;
    int ti, li, si, ok;
    size_t j;
    for (k = 0u; k < TAPS; ++k) {
        d40[k] = 3u * k + k % 2u;
        g40[k] = (k % 3u == 0u ? -1.0 : 1.0) / (double)(k + 2u);
    }
    for (j = 0u; j < N; ++j) {
        x[j] = sin(0.01 * (double)j) + (double)(j % 13u) * 0.125;
    }
    for (ti = 0; ti < 2; ++ti) {
        d = ti == 0 ? d4 : d40;
        g = ti == 0 ? g4 : g40;
        nt = ti == 0 ? 4u : TAPS;
        ishape_digital_init_f64(&a, d, g, nt, buf_a, d[nt - 1u] + 1u);
        for (j = 0u; j < N; ++j) {
            ref[j] = ishape_digital_step_f64(&a, x[j]);
        }
        for (li = 0; li < 5; ++li) {
            for (si = 0; si < 5; ++si) {
                size_t done = 0u;
                ishape_digital_init_f64(&b, d, g, nt, buf_b, d[nt - 1u] + rooms[li]);
                memcpy(y, x, sizeof y);
                while (done < N) {
                    const size_t want = splits[si] == 0u ? 97u : splits[si];
                    const size_t c = N - done < want ? N - done : want;
                    ishape_digital_process_f64(&b, y + done, y + done, c);
                    for (done += c; splits[si] == 0u && done < N && done % 120u != 0u; ++done) {
                        y[done] = ishape_digital_step_f64(&b, y[done]);
                    }
                }
                ok = 1;
                for (j = 0u; j < N; ++j) {
                    ok = ok && same_bits64(y[j], ref[j]);
                }
                check(ok, "in-place process in blocks equals step", "digital blocks");
            }
        }
    }
}

static void test_static_init(void)
{
    static const uint32_t d[2] = {0u, 3u};
    static const float g[2] = {0.5f, 0.5f};
    static float buf[ISHAPE_DIGITAL_BUFFER_LEN(3u, 1u)];
    static float zi[ISHAPE_SOS_STATE_LEN(1u)];
    static const float sos[ISHAPE_SOS_COEFF_LEN(1u)] = {0.5f, 0.5f, 0.0f, 1.0f, 0.0f, 0.0f};
    ishape_digital_f32 s = ISHAPE_DIGITAL_STATIC_INIT(d, g, 2u, buf, 4u);
    ishape_sos_f32 f = ISHAPE_SOS_STATIC_INIT(sos, zi, 1u);
    float y[5];
    const float x[5] = {1.0f, 1.0f, 1.0f, 1.0f, 1.0f};
    int j;
    for (j = 0; j < 5; ++j) {
        y[j] = ishape_digital_step_f32(&s, x[j]);
    }
    check(y[0] == 0.5f && y[2] == 0.5f && y[3] == 1.0f && y[4] == 1.0f, "static digital",
          "static init");
    ishape_sos_process_f32(&f, x, y, 5u);
    check(y[0] == 0.5f && y[1] == 1.0f && y[4] == 1.0f, "static sos", "static init");
}

/* ------------------------------------------------------------------ shared vectors */

typedef struct {
    char kind[16];
    char name[64];
    double x0;
    double tol32;
    unsigned long n_coef; /* taps, or sections */
    uint32_t *delays;
    double *coef;         /* gains, or 6 * sections */
    unsigned long n;
    double *input, *out64, *out32;
} vector;

static int read_doubles(FILE *f, double *v, unsigned long n)
{
    char tok[64];
    unsigned long i;
    for (i = 0u; i < n; ++i) {
        char *end;
        if (fscanf(f, "%63s", tok) != 1) {
            return 0;
        }
        v[i] = strtod(tok, &end);
        if (*end != '\0') {
            return 0;
        }
    }
    return 1;
}

static double *read_array(FILE *f, unsigned long n)
{
    double *v = malloc((n ? n : 1u) * sizeof *v);
    if (v != NULL && !read_doubles(f, v, n)) {
        free(v);
        v = NULL;
    }
    return v;
}

static int load_vector(const char *path, vector *v)
{
    FILE *f = fopen(path, "r");
    char key[64];
    int ok = 1;
    memset(v, 0, sizeof *v);
    if (f == NULL) {
        return 0;
    }
    while (ok && fscanf(f, "%63s", key) == 1) {
        if (key[0] == '#') {
            int ch;
            while ((ch = fgetc(f)) != EOF && ch != '\n') {
            }
        } else if (strcmp(key, "kind") == 0) {
            ok = fscanf(f, "%15s", v->kind) == 1;
        } else if (strcmp(key, "name") == 0) {
            ok = fscanf(f, "%63s", v->name) == 1;
        } else if (strcmp(key, "x0") == 0) {
            ok = read_doubles(f, &v->x0, 1u);
        } else if (strcmp(key, "tol32") == 0) {
            ok = read_doubles(f, &v->tol32, 1u);
        } else if (strcmp(key, "taps") == 0 || strcmp(key, "sections") == 0) {
            ok = fscanf(f, "%lu", &v->n_coef) == 1 && v->n_coef > 0u && v->n_coef < 100000u;
        } else if (strcmp(key, "n") == 0) {
            ok = fscanf(f, "%lu", &v->n) == 1 && v->n < 100000000u;
        } else if (strcmp(key, "delays") == 0) {
            unsigned long i;
            v->delays = malloc(v->n_coef * sizeof *v->delays);
            ok = v->delays != NULL;
            for (i = 0u; ok && i < v->n_coef; ++i) {
                unsigned long d;
                ok = fscanf(f, "%lu", &d) == 1;
                v->delays[i] = (uint32_t)d;
            }
        } else if (strcmp(key, "gains") == 0) {
            ok = (v->coef = read_array(f, v->n_coef)) != NULL;
        } else if (strcmp(key, "sos") == 0) {
            ok = (v->coef = read_array(f, 6u * v->n_coef)) != NULL;
        } else if (strcmp(key, "input") == 0) {
            ok = (v->input = read_array(f, v->n)) != NULL;
        } else if (strcmp(key, "output64") == 0) {
            ok = (v->out64 = read_array(f, v->n)) != NULL;
        } else if (strcmp(key, "output32") == 0) {
            ok = (v->out32 = read_array(f, v->n)) != NULL;
        } else {
            ok = 0;
        }
    }
    fclose(f);
    return ok && v->coef != NULL && v->input != NULL && v->out64 != NULL && v->out32 != NULL
           && (strcmp(v->kind, "sos") == 0 || (strcmp(v->kind, "digital") == 0 && v->delays));
}

static void free_vector(vector *v)
{
    free(v->delays);
    free(v->coef);
    free(v->input);
    free(v->out64);
    free(v->out32);
}

/* The three ways of running a filter: step, one process call, in-place process in blocks. */
enum { RUN_STEP, RUN_PROCESS, RUN_BLOCKS, N_RUNS };
static const char *run_names[N_RUNS] = {"step", "process", "in-place blocks of 97"};

static int run64(const vector *v, int how, double *y)
{
    ishape_digital_f64 d;
    ishape_sos_f64 s;
    const int is_sos = strcmp(v->kind, "sos") == 0;
    uint32_t max_delay = is_sos ? 0u : v->delays[v->n_coef - 1u];
    uint32_t len = max_delay + 1u + (how == RUN_STEP ? 0u : 300u);
    double *mem = malloc((is_sos ? 2u * v->n_coef : len) * sizeof *mem);
    unsigned long j;
    int ok = mem != NULL;
    if (ok && is_sos) {
        ok = ishape_sos_init_f64(&s, v->coef, (uint32_t)v->n_coef, mem) == ISHAPE_OK
             && ishape_sos_reset_f64(&s, v->x0) == ISHAPE_OK;
    } else if (ok) {
        ok = ishape_digital_init_f64(&d, v->delays, v->coef, (uint32_t)v->n_coef, mem, len)
                 == ISHAPE_OK
             && ishape_digital_reset_f64(&d, v->x0) == ISHAPE_OK;
    }
    for (j = 0u; ok && how == RUN_STEP && j < v->n; ++j) {
        y[j] = is_sos ? ishape_sos_step_f64(&s, v->input[j])
                      : ishape_digital_step_f64(&d, v->input[j]);
    }
    if (ok && how == RUN_PROCESS) {
        if (is_sos) {
            ishape_sos_process_f64(&s, v->input, y, v->n);
        } else {
            ishape_digital_process_f64(&d, v->input, y, v->n);
        }
    }
    for (j = 0u; ok && how == RUN_BLOCKS && j < v->n; j += 97u) {
        size_t c = v->n - j < 97u ? v->n - j : 97u;
        memcpy(y + j, v->input + j, c * sizeof *y);
        if (is_sos) {
            ishape_sos_process_f64(&s, y + j, y + j, c);
        } else {
            ishape_digital_process_f64(&d, y + j, y + j, c);
        }
    }
    free(mem);
    return ok;
}

static int run32(const vector *v, int how, float *y)
{
    ishape_digital_f32 d;
    ishape_sos_f32 s;
    const int is_sos = strcmp(v->kind, "sos") == 0;
    const unsigned long n_coef = is_sos ? 6u * v->n_coef : v->n_coef;
    uint32_t max_delay = is_sos ? 0u : v->delays[v->n_coef - 1u];
    uint32_t len = max_delay + 1u + (how == RUN_STEP ? 0u : 300u);
    float *mem = malloc((is_sos ? 2u * v->n_coef : len) * sizeof *mem);
    float *coef = malloc(n_coef * sizeof *coef);
    float *x = malloc((v->n ? v->n : 1u) * sizeof *x);
    unsigned long j;
    int ok = mem != NULL && coef != NULL && x != NULL;
    for (j = 0u; ok && j < n_coef; ++j) {
        coef[j] = (float)v->coef[j];
    }
    for (j = 0u; ok && j < v->n; ++j) {
        x[j] = (float)v->input[j];
    }
    if (ok && is_sos) {
        ok = ishape_sos_init_f32(&s, coef, (uint32_t)v->n_coef, mem) == ISHAPE_OK
             && ishape_sos_reset_f32(&s, (float)v->x0) == ISHAPE_OK;
    } else if (ok) {
        ok = ishape_digital_init_f32(&d, v->delays, coef, (uint32_t)v->n_coef, mem, len)
                 == ISHAPE_OK
             && ishape_digital_reset_f32(&d, (float)v->x0) == ISHAPE_OK;
    }
    for (j = 0u; ok && how == RUN_STEP && j < v->n; ++j) {
        y[j] = is_sos ? ishape_sos_step_f32(&s, x[j]) : ishape_digital_step_f32(&d, x[j]);
    }
    if (ok && how == RUN_PROCESS) {
        if (is_sos) {
            ishape_sos_process_f32(&s, x, y, v->n);
        } else {
            ishape_digital_process_f32(&d, x, y, v->n);
        }
    }
    for (j = 0u; ok && how == RUN_BLOCKS && j < v->n; j += 97u) {
        size_t c = v->n - j < 97u ? v->n - j : 97u;
        memcpy(y + j, x + j, c * sizeof *y);
        if (is_sos) {
            ishape_sos_process_f32(&s, y + j, y + j, c);
        } else {
            ishape_digital_process_f32(&d, y + j, y + j, c);
        }
    }
    free(mem);
    free(coef);
    free(x);
    return ok;
}

static void test_vector(const char *path)
{
    vector v;
    double *y64;
    float *y32;
    int how;
    char where[128];
    if (!load_vector(path, &v)) {
        check(0, "cannot read the vector file", path);
        free_vector(&v);
        return;
    }
    y64 = malloc((v.n ? v.n : 1u) * sizeof *y64);
    y32 = malloc((v.n ? v.n : 1u) * sizeof *y32);
    for (how = 0; how < N_RUNS && y64 != NULL && y32 != NULL; ++how) {
        unsigned long j, bad64 = 0u, bad32 = 0u, far32 = 0u;
        snprintf(where, sizeof where, "%s %s", v.name, run_names[how]);
        check(run64(&v, how, y64) && run32(&v, how, y32), "init and reset", where);
        for (j = 0u; j < v.n; ++j) {
            bad64 += !same_bits64(y64[j], v.out64[j]);
            bad32 += !same_bits32(y32[j], (float)v.out32[j]);
            far32 += !(fabs((double)y32[j] - v.out64[j]) <= v.tol32);
        }
        check(bad64 == 0u, "float64 output equals the reference bit for bit", where);
        check(far32 == 0u, "float32 output within tol32 of the float64 reference", where);
#if FLT_EVAL_METHOD == 0
        check(bad32 == 0u, "float32 output equals the float32 reference bit for bit", where);
#endif
    }
    free(y64);
    free(y32);
    free_vector(&v);
}

int main(int argc, char **argv)
{
    int i;
    test_digital_checks();
    test_sos_checks();
    test_digital_blocks();
    test_static_init();
    test_null();
    test_macros();
    test_unstable();
    test_flush();
    test_checked();
    test_checked_blocks();
    for (i = 1; i < argc; ++i) {
        test_vector(argv[i]);
    }
    printf("%d passed, %d failed\n", n_passed, n_failed);
    return n_failed == 0 ? 0 : 1;
}
