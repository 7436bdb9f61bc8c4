/*
 * Tests of the scheduled tables, the time-varying shaper and the multi-channel calls: parameter
 * checks, and the shared vectors of tests/vectors/sched/ (written by tests/vectors/generate.py;
 * pass their paths as arguments), run sample by sample, in blocks and in place, in float64 and
 * float32, each compared with the Python reference bit for bit.
 *
 * Vector format: whitespace-separated tokens, '#' starts a comment line; "name NAME",
 * "kind sched|sched_sos|tv", scalars "KEY VALUE" (policy, sections, buffer), and arrays
 * "KEY COUNT VALUES..." (bounds, offsets, delays, gains, sos, amplitudes, tol, input, variable,
 * tv_delays, output64, output32), every number a C99 hex float or a decimal integer.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ishape.h"
/* the multi-channel paths (portable, SSE2, AVX2), to run each one */
#include "../src/multi_simd.h"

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

/* ------------------------------------------------------------------ parameter checks */

static void test_sched_checks(void)
{
    const uint32_t off[3] = {0u, 2u, 3u}, del[3] = {0u, 4u, 2u};
    const double gains[3] = {0.5, 0.5, 1.0}, bounds[3] = {0.0, 1.0, 2.0};
    const double bad_bounds[3] = {0.0, 1.0, 1.0};
    const uint32_t bad_off[3] = {0u, 2u, 2u}, bad_del[3] = {4u, 0u, 2u};
    double buf[8], x[6] = {1, 2, 3, 4, 5, 6}, v[6] = {0.5, 0.5, 1.5, 1.5, 3.0, 0.5}, y[6];
    ishape_sched_f64 s;
    check(ishape_sched_init_f64(&s, off, del, gains, bounds, 2u, ISHAPE_SCHED_IMMEDIATE, 0.0,
                                buf, 5u) == ISHAPE_OK, "a valid table", "sched init");
    check(ishape_sched_init_f64(&s, off, del, gains, bad_bounds, 2u, ISHAPE_SCHED_STEADY, 0.0,
                                buf, 5u) == ISHAPE_ERR_BOUNDS, "equal edges", "sched init");
    check(ishape_sched_init_f64(&s, off, del, gains, bounds, 2u, ISHAPE_SCHED_STEADY, -1.0,
                                buf, 5u) == ISHAPE_ERR_BOUNDS, "tol < 0", "sched init");
    check(ishape_sched_init_f64(&s, bad_off, del, gains, bounds, 2u, ISHAPE_SCHED_STEADY, 0.0,
                                buf, 5u) == ISHAPE_ERR_COUNT, "an empty cell", "sched init");
    check(ishape_sched_init_f64(&s, off, bad_del, gains, bounds, 2u, ISHAPE_SCHED_STEADY, 0.0,
                                buf, 5u) == ISHAPE_ERR_DELAYS, "decreasing delays", "sched init");
    check(ishape_sched_init_f64(&s, off, del, gains, bounds, 2u, ISHAPE_SCHED_STEADY, 0.0,
                                buf, 4u) == ISHAPE_ERR_BUFFER, "buffer <= delay", "sched init");
    check(ishape_sched_init_f64(&s, off, del, gains, bounds, 0u, ISHAPE_SCHED_STEADY, 0.0,
                                buf, 5u) == ISHAPE_ERR_COUNT, "no cells", "sched init");
    check(ishape_sched_init_f64(&s, NULL, del, gains, bounds, 2u, ISHAPE_SCHED_STEADY, 0.0,
                                buf, 5u) == ISHAPE_ERR_NULL, "NULL offsets", "sched init");
    /* after a failed init the table passes its input through */
    check(ishape_sched_process_f64(&s, x, v, y, 6u) == ISHAPE_ERR_COUNT && y[5] == 6.0,
          "a failed init copies x to y", "sched process");
    check(ishape_sched_step_f64(&s, 2.5, 0.5) == 2.5, "step returns x", "sched step");
    ishape_sched_init_f64(&s, off, del, gains, bounds, 2u, ISHAPE_SCHED_IMMEDIATE, 0.0, buf,
                          5u);
    check(ishape_sched_process_f64(&s, x, v, y, 6u) == ISHAPE_ERR_RANGE,
          "v = 3 above the last edge is flagged", "sched process");
    /* cell 0 (taps 0, 4: 0.5 x[n] + 0.5 x[n - 4]) then cell 1 (x[n - 2]), then clamped */
    check(y[0] == 0.5 && y[1] == 1.0 && y[2] == 1.0 && y[3] == 2.0 && y[4] == 3.0 &&
          y[5] == 0.5 * 6.0 + 0.5 * 2.0, "the cells' taps on one history", "sched process");
}

static void test_sched_sos_checks(void)
{
    const double sos[12] = {1, 0, 0, 1, 0, 0, 0.5, 0.5, 0, 1, 0, 0};
    const double unstable[12] = {1, 0, 0, 1, 0, 0, 1, 0, 0, 1, -2.0, 1.0};
    const double bounds[3] = {0.0, 1.0, 2.0};
    double st[6], x[4] = {1, 1, 2, 2}, v[4] = {0.5, 1.5, NAN, 1.5}, y[4];
    ishape_sched_sos_f64 s;
    check(ishape_sched_sos_init_f64(&s, unstable, 1u, bounds, 2u, st) == ISHAPE_ERR_UNSTABLE,
          "an unstable cell", "sched_sos init");
    check(ishape_sched_sos_init_f64(&s, sos, 0u, bounds, 2u, st) == ISHAPE_ERR_COUNT,
          "no sections", "sched_sos init");
    check(ishape_sched_sos_init_f64(&s, sos, 1u, bounds, 2u, st) == ISHAPE_OK, "valid",
          "sched_sos init");
    check(ishape_sched_sos_process_f64(&s, x, v, y, 4u) == ISHAPE_ERR_RANGE, "NaN flagged",
          "sched_sos process");
    /* identity, then (x[n] + x[n-1]) / 2 with the history of inputs: 1, 1, then NaN keeps */
    check(y[0] == 1.0 && y[1] == 1.0 && y[2] == 1.5 && y[3] == 2.0,
          "history hand-over and NaN keeps the cell", "sched_sos process");
}

static void test_tv_checks(void)
{
    const double amps[2] = {0.5, 0.5};
    double buf[4], x[3] = {1, 1, 1}, d[6] = {0, 1.5, 0, 1.5, 0, 1.5}, y[3];
    ishape_tv_f64 s;
    check(ishape_tv_init_f64(&s, amps, 2u, buf, 1u) == ISHAPE_ERR_BUFFER, "buffer 1",
          "tv init");
    check(ishape_tv_init_f64(&s, amps, 0u, buf, 4u) == ISHAPE_ERR_COUNT, "no taps", "tv init");
    check(ishape_tv_init_f64(&s, amps, 2u, buf, 4u) == ISHAPE_OK, "valid", "tv init");
    check(ishape_tv_process_f64(&s, x, d, y, 3u) == ISHAPE_OK, "in range", "tv process");
    check(y[0] == 0.5 && y[1] == 0.75 && y[2] == 1.0, "linear interpolation", "tv process");
    d[1] = 9.0;
    check(ishape_tv_process_f64(&s, x, d, y, 1u) == ISHAPE_ERR_RANGE && y[0] == 1.0,
          "a delay above buffer - 2 is clamped and flagged", "tv process");
}

static void test_multi(void)
{
    const double sos[6] = {0.2, 0.3, 0.1, 1.0, -0.6, 0.2};
    const uint32_t delays[2] = {0u, 3u};
    const double gains[2] = {0.5, 0.5};
    enum { N = 300, C = 5 };
    static double x[N * C], y[N * C], one[N], st[C + 1][2], buf[C + 1][8];
    ishape_sos_f64 s[C], r;
    ishape_digital_f64 d[C], e;
    int c, j, same = 1, same_d = 1;
    for (j = 0; j < N * C; ++j) {
        x[j] = sin(0.01 * j) + (j % 7) * 0.1;
    }
    for (c = 0; c < C; ++c) {
        ishape_sos_init_f64(&s[c], sos, 1u, st[c]);
        ishape_digital_init_f64(&d[c], delays, gains, 2u, buf[c], 8u);
    }
    ishape_sos_process_multi_f64(s, C, x, y, N);
    for (c = 0; c < C; ++c) {
        ishape_sos_init_f64(&r, sos, 1u, st[C]);
        for (j = 0; j < N; ++j) {
            one[j] = ishape_sos_step_f64(&r, x[j * C + c]);
            same = same && one[j] == y[j * C + c];
        }
    }
    check(same, "every SOS channel equals its own stream", "multi");
    ishape_digital_process_multi_f64(d, C, x, x, N);  /* in place */
    for (c = 0; c < C; ++c) {
        ishape_digital_init_f64(&e, delays, gains, 2u, buf[C], 8u);
        for (j = 0; j < N; ++j) {
            const double xj = sin(0.01 * (j * C + c)) + ((j * C + c) % 7) * 0.1;
            same_d = same_d && ishape_digital_step_f64(&e, xj) == x[j * C + c];
        }
    }
    check(same_d, "every digital channel equals its own stream, in place", "multi");
}

/* A stable random section: poles at radius r < 1, any zeros. */
static void random_section(double *c, unsigned *seed)
{
    double u[4];
    int k;
    for (k = 0; k < 4; ++k) {
        *seed = *seed * 1103515245u + 12345u;
        u[k] = (double)((*seed >> 8) & 0xFFFFu) / 65536.0;
    }
    c[0] = u[0] + 0.1;
    c[1] = u[1] - 0.5;
    c[2] = 0.5 * u[2];
    c[3] = 1.0;
    c[4] = -2.0 * (0.5 + 0.49 * u[3]) * cos(3.0 * u[1]);
    c[5] = (0.5 + 0.49 * u[3]) * (0.5 + 0.49 * u[3]);
}

/* Every path of ishape_sos_process_multi (portable, SSE2, AVX2 where the CPU has them) gives
 * each channel the bits of its own stream run by ishape_sos_step, for 1 to 17 channels with
 * their own coefficients, 1 to 3 sections, flush check points crossed (2500 samples, in two
 * calls), and channels whose flush counts differ (the lockstep falls back). The float32 copy the
 * same. */
static void test_multi_paths(void)
{
    enum { N = 2500, CMAX = 17, SMAX = 3 };
    static double x[N * CMAX], y[N * CMAX], c64[CMAX][6 * SMAX], z64[CMAX + 1][2 * SMAX];
    static float x32[N * CMAX], y32[N * CMAX], c32[CMAX][6 * SMAX], z32[CMAX + 1][2 * SMAX];
    ishape_sos_f64 s[CMAX], r;
    ishape_sos_f32 s32[CMAX], r32;
    unsigned seed = 7u, path, ch, ns, skew;
    int differ = 0, runs = 0;
    unsigned long j;
    for (j = 0u; j < (unsigned long)N * CMAX; ++j) {
        x[j] = sin(0.003 * (double)j) + (double)(j % 11u) * 0.05 - 0.2;
        x32[j] = (float)x[j];
    }
    for (ch = 0u; ch < CMAX; ++ch) {
        for (ns = 0u; ns < SMAX; ++ns) {
            random_section(c64[ch] + 6u * ns, &seed);
        }
        for (j = 0u; j < 6u * SMAX; ++j) {
            c32[ch][j] = (float)c64[ch][j];
        }
    }
    for (path = ISHAPE_PATH_PORTABLE; path <= ISHAPE_PATH_AVX2; ++path) {
        for (ch = 1u; ch <= CMAX; ++ch) {
            for (ns = 1u; ns <= SMAX; ++ns) {
                for (skew = 0u; skew < 2u; ++skew) {
                    unsigned c;
                    for (c = 0u; c < ch; ++c) {
                        ishape_sos_init_f64(&s[c], c64[c], ns, z64[c]);
                        ishape_sos_init_f32(&s32[c], c32[c], ns, z32[c]);
                    }
                    if (skew) { /* channel 0 one sample ahead: flush counts differ */
                        (void)ishape_sos_step_f64(&s[0], 0.5);
                        (void)ishape_sos_step_f32(&s32[0], 0.5f);
                    }
                    ishape_internal_sos_multi_f64(s, ch, x, y, 1000u, (ishape_internal_path)path);
                    ishape_internal_sos_multi_f64(s, ch, x + 1000u * ch, y + 1000u * ch,
                                                  N - 1000u, (ishape_internal_path)path);
                    ishape_internal_sos_multi_f32(s32, ch, x32, y32, 1000u,
                                                  (ishape_internal_path)path);
                    ishape_internal_sos_multi_f32(s32, ch, x32 + 1000u * ch, y32 + 1000u * ch,
                                                  N - 1000u, (ishape_internal_path)path);
                    for (c = 0u; c < ch; ++c) {
                        ishape_sos_init_f64(&r, c64[c], ns, z64[CMAX]);
                        ishape_sos_init_f32(&r32, c32[c], ns, z32[CMAX]);
                        if (skew && c == 0u) {
                            (void)ishape_sos_step_f64(&r, 0.5);
                            (void)ishape_sos_step_f32(&r32, 0.5f);
                        }
                        for (j = 0u; j < N; ++j) {
                            const double a = ishape_sos_step_f64(&r, x[j * ch + c]);
                            const float b = ishape_sos_step_f32(&r32, x32[j * ch + c]);
                            differ += memcmp(&a, &y[j * ch + c], sizeof a) != 0;
                            differ += memcmp(&b, &y32[j * ch + c], sizeof b) != 0;
                        }
                        differ += memcmp(z64[c], z64[CMAX], 2u * ns * sizeof(double)) != 0 ||
                                  s[c].count != r.count;
                        differ += memcmp(z32[c], z32[CMAX], 2u * ns * sizeof(float)) != 0 ||
                                  s32[c].count != r32.count;
                    }
                    ++runs;
                }
            }
        }
    }
    check(differ == 0 && runs == 3 * CMAX * SMAX * 2,
          "every path: each channel, its state and flush count equal its own stream's bits",
          "multi paths");
    printf("multi paths: best on this CPU %d (0 portable, 1 SSE2, 2 AVX2)\n",
           (int)ishape_internal_best_path());
}

/* The digital shaper's kernels (SSE2, and AVX2 where the CPU has it) give the bits of the
 * portable loop: each sample's taps summed in tap order, for 1 to 40 taps and 0 to 150 samples
 * (every strip width and tail). */
static void test_strips_paths(void)
{
#if ISHAPE_HAVE_SSE2
    static double buf[512], y[3][160], g[40];
    static float buf32[512], y32[3][160], g32[40];
    const double *b[40];
    const float *b32[40];
    unsigned seed = 3u, nt, m, k, j;
    int differ = 0, add;
    for (j = 0u; j < 512u; ++j) {
        seed = seed * 1103515245u + 12345u;
        /* exact zeros, so that a negative gain makes -0.0: the sum from +0.0 gives +0.0 */
        buf[j] = j % 37u == 0u ? 0.0 : (double)((seed >> 8) & 0xFFFFu) / 4096.0 - 8.0;
        buf32[j] = (float)buf[j];
    }
    for (nt = 1u; nt <= 40u; ++nt) {
        for (k = 0u; k < nt; ++k) {
            b[k] = buf + 7u * k + (k % 3u);
            b32[k] = buf32 + 7u * k + (k % 3u);
            g[k] = (k % 2u == 0u ? -1.0 : 1.0) / (double)(k + 3u);
            g32[k] = (float)g[k];
        }
        for (m = 0u; m <= 150u; m += (m < 70u ? 1u : 13u)) {
            for (add = 0; add <= 1; ++add) {
                for (j = 0u; j < m; ++j) {
                    double acc = add ? 0.25 * (double)j : 0.0;
                    float acc32 = (float)acc;
                    for (k = 0u; k < nt; ++k) {
                        acc = acc + g[k] * b[k][j];
                        acc32 = acc32 + g32[k] * b32[k][j];
                    }
                    y[0][j] = acc;
                    y32[0][j] = acc32;
                    y[1][j] = y[2][j] = 0.25 * (double)j;
                    y32[1][j] = y32[2][j] = (float)(0.25 * (double)j);
                }
                ishape_internal_sse2_strips_f64(y[1], b, g, nt, m, add, NULL, NULL, 0u);
                ishape_internal_sse2_strips_f32(y32[1], b32, g32, nt, m, add, NULL, NULL, 0u);
#if ISHAPE_HAVE_AVX2
                if (ishape_internal_has_avx2()) {
                    ishape_internal_avx2_strips_f64(y[2], b, g, nt, m, add, NULL, NULL, 0u);
                    ishape_internal_avx2_strips_f32(y32[2], b32, g32, nt, m, add, NULL, NULL, 0u);
                } else {
                    memcpy(y[2], y[1], sizeof y[1]);
                    memcpy(y32[2], y32[1], sizeof y32[1]);
                }
#else
                memcpy(y[2], y[1], sizeof y[1]);
                memcpy(y32[2], y32[1], sizeof y32[1]);
#endif
                differ += memcmp(y[0], y[1], m * sizeof(double)) != 0;
                differ += memcmp(y[0], y[2], m * sizeof(double)) != 0;
                differ += memcmp(y32[0], y32[1], m * sizeof(float)) != 0;
                differ += memcmp(y32[0], y32[2], m * sizeof(float)) != 0;
            }
        }
    }
    check(differ == 0, "SSE2 and AVX2 kernels give the portable loop's bits", "digital paths");
#endif
}

/* A reset equals a fresh instance: after reset, a NaN scheduling input on the first step keeps
 * cell 0 (issue 23: it kept the cell from before the reset). */
static void test_sched_reset(void)
{
    const uint32_t offsets[3] = {0u, 1u, 2u};
    const uint32_t delays[2] = {0u, 1u};
    const double gains[2] = {1.0, 1.0};
    const double bounds[3] = {0.0, 1.0, 2.0};
    const double nan = strtod("nan", NULL);
    double buf[4], fresh_buf[4];
    ishape_sched_f64 s, fresh;
    double a, b;
    check(ishape_sched_init_f64(&s, offsets, delays, gains, bounds, 2u, ISHAPE_SCHED_IMMEDIATE,
                                0.0, buf, 4u) == ISHAPE_OK &&
              ishape_sched_init_f64(&fresh, offsets, delays, gains, bounds, 2u,
                                    ISHAPE_SCHED_IMMEDIATE, 0.0, fresh_buf, 4u) == ISHAPE_OK,
          "init", "sched reset");
    (void)ishape_sched_step_f64(&s, 3.0, 1.5); /* now in cell 1 */
    check(ishape_sched_reset_f64(&s, 0.0) == ISHAPE_OK, "reset", "sched reset");
    a = ishape_sched_step_f64(&s, 2.0, nan);
    b = ishape_sched_step_f64(&fresh, 2.0, nan);
    check(a == b && s.cell == 0u && fresh.cell == 0u, "NaN first: cell 0, as a fresh instance",
          "sched reset");
}

/* Delays of +inf, NaN and just above the clamp on float32 buffers beyond 2^24 samples read
 * inside the buffer, the oldest sample in range (issue 23: (float)(len - 2) rounded up, read the
 * newest sample from 2^24 + 5 on and buffer[0xFFFFFFFF] from 2^26 + 7 on). */
static void test_tv_large(void)
{
    static const uint32_t lens[3] = {16777221u, 67108871u, 67108872u}; /* 2^24+5, 2^26+7, +8 */
    const float amp[1] = {1.0f};
    float delay[1], *buf;
    unsigned k;
    for (k = 0u; k < 3u; ++k) {
        const uint32_t len = lens[k];
        ishape_tv_f32 s;
        float y = 0.0f;
        int ok;
        buf = malloc((size_t)len * sizeof *buf);
        if (buf == NULL) {
            check(0, "cannot allocate the buffer", "tv large");
            return;
        }
        ok = ishape_tv_init_f32(&s, amp, 1u, buf, len) == ISHAPE_OK &&
             ishape_tv_reset_f32(&s, 1.0f) == ISHAPE_OK;
        buf[2] = 7.0f; /* the sample len - 2 back from the next write at pos 0 */
        delay[0] = HUGE_VALF;
        ok = ok && ishape_tv_process_f32(&s, (const float[]){5.0f}, delay, &y, 1u) ==
                       ISHAPE_ERR_RANGE && y == 7.0f;
        delay[0] = (float)(len - 2u) + 64.0f;
        ok = ok && ishape_tv_process_f32(&s, (const float[]){5.0f}, delay, &y, 1u) ==
                       ISHAPE_ERR_RANGE && y == 1.0f;
        delay[0] = strtof("nan", NULL);
        ok = ok && ishape_tv_process_f32(&s, (const float[]){6.0f}, delay, &y, 1u) ==
                       ISHAPE_ERR_RANGE && y == 6.0f;
        check(ok, "a delay past the clamp reads the oldest sample in range", "tv large");
        free(buf);
    }
}

/* ------------------------------------------------------------------ shared vectors */

#define MAX_KEYS 16

typedef struct {
    char kind[16];
    char name[64];
    unsigned long policy, sections, buffer;
    int n_keys;
    char keys[MAX_KEYS][16];
    double *values[MAX_KEYS];
    unsigned long counts[MAX_KEYS];
} vector;

static const double *get(const vector *v, const char *key, unsigned long *count)
{
    int i;
    for (i = 0; i < v->n_keys; ++i) {
        if (strcmp(v->keys[i], key) == 0) {
            *count = v->counts[i];
            return v->values[i];
        }
    }
    *count = 0u;
    return NULL;
}

static void free_vector(vector *v)
{
    int i;
    for (i = 0; i < v->n_keys; ++i) {
        free(v->values[i]);
    }
    v->n_keys = 0;
}

static int load_vector(const char *path, vector *v)
{
    FILE *f = fopen(path, "r");
    char key[64], tok[64];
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
        } else if (strcmp(key, "policy") == 0) {
            ok = fscanf(f, "%lu", &v->policy) == 1;
        } else if (strcmp(key, "sections") == 0) {
            ok = fscanf(f, "%lu", &v->sections) == 1;
        } else if (strcmp(key, "buffer") == 0) {
            ok = fscanf(f, "%lu", &v->buffer) == 1;
        } else if (v->n_keys < MAX_KEYS && strlen(key) < 16u) {
            unsigned long n, i;
            double *a;
            ok = fscanf(f, "%lu", &n) == 1 && n < 100000000u;
            a = ok ? malloc((n ? n : 1u) * sizeof *a) : NULL;
            ok = a != NULL;
            for (i = 0u; ok && i < n; ++i) {
                char *end;
                ok = fscanf(f, "%63s", tok) == 1;
                a[i] = ok ? strtod(tok, &end) : 0.0;
                ok = ok && *end == '\0';
            }
            if (a != NULL) {
                strcpy(v->keys[v->n_keys], key);
                v->values[v->n_keys] = a;
                v->counts[v->n_keys++] = n;
            }
        } else {
            ok = 0;
        }
    }
    fclose(f);
    return ok;
}

static uint32_t *as_u32(const double *a, unsigned long n)
{
    uint32_t *u = malloc((n ? n : 1u) * sizeof *u);
    unsigned long i;
    for (i = 0u; u != NULL && i < n; ++i) {
        u[i] = (uint32_t)a[i];
    }
    return u;
}

static float *as_f32(const double *a, unsigned long n)
{
    float *u = malloc((n ? n : 1u) * sizeof *u);
    unsigned long i;
    for (i = 0u; u != NULL && i < n; ++i) {
        u[i] = (float)a[i];
    }
    return u;
}

/* how: 0 step by step, 1 process in blocks of 97, 2 process in place in one call */
#define N_RUNS 3
static const char *const run_names[N_RUNS] = {"step", "blocks of 97", "in place"};

#define RUN_ONE(T, S, STEP, PROCESS, ...) \
    do { \
        unsigned long j_; \
        if (how == 0) { \
            for (j_ = 0u; j_ < n; ++j_) { \
                y[j_] = STEP(S, x[j_], __VA_ARGS__); \
            } \
        } else if (how == 1) { \
            for (j_ = 0u; j_ < n; j_ += 97u) { \
                const unsigned long m_ = n - j_ < 97u ? n - j_ : 97u; \
                PROCESS(S, x + j_, v_at(j_), y + j_, m_); \
            } \
        } else { \
            memcpy(y, x, n * sizeof(T)); \
            PROCESS(S, y, v_at(0u), y, n); \
        } \
    } while (0)

static void compare(const vector *v, const double *y64, const float *y32, const char *where)
{
    unsigned long n64, n32, j, bad64 = 0u, bad32 = 0u;
    const double *o64 = get(v, "output64", &n64), *o32 = get(v, "output32", &n32);
    for (j = 0u; j < n64; ++j) {
        bad64 += memcmp(&y64[j], &o64[j], sizeof(double)) != 0;
    }
    for (j = 0u; j < n32; ++j) {
        const float r = (float)o32[j];
        bad32 += memcmp(&y32[j], &r, sizeof(float)) != 0;
    }
    check(o64 != NULL && bad64 == 0u, "float64 output equals the reference bit for bit", where);
#if FLT_EVAL_METHOD == 0
    check(o32 != NULL && bad32 == 0u, "float32 output equals the float32 reference", where);
#endif
}

static void test_vector(const char *path)
{
    vector v;
    unsigned long n, nb, no, nd, ng, ns, na, nt, nv, k;
    const double *x64, *v64, *bounds, *offs, *dels, *gains, *sos, *amps, *tol, *tvd;
    double *y64, *xx, *work;
    float *y32, *x32, *v32, *b32, *g32, *s32, *a32, *d32, *w32, *t32;
    uint32_t *o_u, *d_u;
    int how;
    char where[160];
    if (!load_vector(path, &v)) {
        check(0, "cannot read the vector file", path);
        free_vector(&v);
        return;
    }
    x64 = get(&v, "input", &n);
    v64 = get(&v, "variable", &nv);
    tvd = get(&v, "tv_delays", &nt);
    bounds = get(&v, "bounds", &nb);
    offs = get(&v, "offsets", &no);
    dels = get(&v, "delays", &nd);
    gains = get(&v, "gains", &ng);
    sos = get(&v, "sos", &ns);
    amps = get(&v, "amplitudes", &na);
    tol = get(&v, "tol", &k);
    y64 = malloc((n ? n : 1u) * sizeof *y64);
    y32 = malloc((n ? n : 1u) * sizeof *y32);
    work = malloc((v.buffer + ns + 8u) * sizeof *work);
    w32 = malloc((v.buffer + ns + 8u) * sizeof *w32);
    xx = malloc((n ? n : 1u) * sizeof *xx);
    x32 = as_f32(x64, n);
    v32 = as_f32(v64, nv);
    b32 = as_f32(bounds, nb);
    g32 = as_f32(gains, ng);
    s32 = as_f32(sos, ns);
    a32 = as_f32(amps, na);
    d32 = as_f32(tvd, nt);
    t32 = as_f32(tol, k);
    o_u = as_u32(offs, no);
    d_u = as_u32(dels, nd);
    for (how = 0; how < N_RUNS && x64 != NULL && y64 && y32 && work && w32 && xx; ++how) {
        snprintf(where, sizeof where, "%s %s", v.name, run_names[how]);
        memcpy(xx, x64, n * sizeof *xx);
        if (strcmp(v.kind, "sched") == 0 && offs && dels && gains && bounds && tol && v64) {
            ishape_sched_f64 s;
            ishape_sched_f32 s2;
            const ishape_sched_policy p = v.policy ? ISHAPE_SCHED_IMMEDIATE : ISHAPE_SCHED_STEADY;
            const uint32_t cells = (uint32_t)(nb - 1u), len = (uint32_t)v.buffer;
            check(ishape_sched_init_f64(&s, o_u, d_u, gains, bounds, cells, p, tol[0], work,
                                        len) == ISHAPE_OK &&
                  ishape_sched_init_f32(&s2, o_u, d_u, g32, b32, cells, p, t32[0], w32,
                                        len) == ISHAPE_OK, "init", where);
            {
                const double *x = xx;
                double *y = y64;
#define v_at(j) (v64 + (j))
                RUN_ONE(double, &s, ishape_sched_step_f64, ishape_sched_process_f64, v64[j_]);
#undef v_at
            }
            {
                const float *x = x32;
                float *y = y32;
#define v_at(j) (v32 + (j))
                RUN_ONE(float, &s2, ishape_sched_step_f32, ishape_sched_process_f32, v32[j_]);
#undef v_at
            }
        } else if (strcmp(v.kind, "sched_sos") == 0 && sos && bounds && v64) {
            ishape_sched_sos_f64 s;
            ishape_sched_sos_f32 s2;
            const uint32_t cells = (uint32_t)(nb - 1u), sec = (uint32_t)v.sections;
            check(ishape_sched_sos_init_f64(&s, sos, sec, bounds, cells, work) == ISHAPE_OK &&
                  ishape_sched_sos_init_f32(&s2, s32, sec, b32, cells, w32) == ISHAPE_OK,
                  "init", where);
            {
                const double *x = xx;
                double *y = y64;
#define v_at(j) (v64 + (j))
                RUN_ONE(double, &s, ishape_sched_sos_step_f64, ishape_sched_sos_process_f64,
                        v64[j_]);
#undef v_at
            }
            {
                const float *x = x32;
                float *y = y32;
#define v_at(j) (v32 + (j))
                RUN_ONE(float, &s2, ishape_sched_sos_step_f32, ishape_sched_sos_process_f32,
                        v32[j_]);
#undef v_at
            }
        } else if (strcmp(v.kind, "tv") == 0 && amps && tvd && nt == n * na) {
            ishape_tv_f64 s;
            ishape_tv_f32 s2;
            check(ishape_tv_init_f64(&s, amps, (uint32_t)na, work, (uint32_t)v.buffer) ==
                  ISHAPE_OK && ishape_tv_init_f32(&s2, a32, (uint32_t)na, w32,
                                                  (uint32_t)v.buffer) == ISHAPE_OK,
                  "init", where);
            {
                const double *x = xx;
                double *y = y64;
#define v_at(j) (tvd + (j) * na)
                RUN_ONE(double, &s, ishape_tv_step_f64, ishape_tv_process_f64, v_at(j_));
#undef v_at
            }
            {
                const float *x = x32;
                float *y = y32;
#define v_at(j) (d32 + (j) * na)
                RUN_ONE(float, &s2, ishape_tv_step_f32, ishape_tv_process_f32, v_at(j_));
#undef v_at
            }
        } else {
            check(0, "an unknown kind or a missing array", where);
            break;
        }
        compare(&v, y64, y32, where);
    }
    free(y64);
    free(y32);
    free(work);
    free(w32);
    free(xx);
    free(x32);
    free(v32);
    free(b32);
    free(g32);
    free(s32);
    free(a32);
    free(d32);
    free(t32);
    free(o_u);
    free(d_u);
    free_vector(&v);
}

/* The digital shaper's process and process_checked on every path (portable, SSE2, AVX2 where
 * the CPU has them) give step()'s bits in both precisions: 1, 31 and 40 taps (two groups of
 * taps per pass), buffers from step() alone to longer than a pass, calls shorter and longer
 * than the room (the checked long path reads x twice), in place and mixed with step(); a
 * checked call refused by a NaN at its end (a long one too) leaves y and the state unchanged. */
static void test_digital_paths(void)
{
    enum { N = 2500, TAPS = 40, ROOM = 700 };
    static uint32_t d[TAPS];
    static double g[TAPS], x[N], ref[N], y[N], keep[N], buf[TAPS * 4u + ROOM], rbuf[TAPS * 4u];
    static float g32[TAPS], x32[N], ref32[N], y32[N], keep32[N], buf32[TAPS * 4u + ROOM],
        rbuf32[TAPS * 4u];
    const uint32_t taps[3] = {1u, 31u, TAPS}, rooms[3] = {1u, 20u, ROOM};
    const size_t splits[4] = {7u, 333u, N, 0u}; /* 0: 97 by a call, then 23 by step */
    unsigned path, ti, li, si, k, checked;
    unsigned differ = 0u, touched = 0u, refused = 0u, tries = 0u, runs = 0u;
    size_t j;
    for (k = 0u; k < TAPS; ++k) {
        d[k] = 3u * k + k % 2u + (k > 20u ? 11u : 0u);
        g[k] = (k % 3u == 0u ? -1.0 : 1.0) / (double)(k + 2u);
        g32[k] = (float)g[k];
    }
    for (j = 0u; j < N; ++j) {
        x[j] = j % 29u == 0u ? 0.0 : sin(0.01 * (double)j) + (double)(j % 13u) * 0.125;
        x32[j] = (float)x[j];
    }
    for (path = ISHAPE_PATH_PORTABLE; path <= ISHAPE_PATH_AVX2; ++path) {
        const ishape_internal_path p = (ishape_internal_path)path;
        for (ti = 0u; ti < 3u; ++ti) {
            const uint32_t nt = taps[ti], h = d[nt - 1u];
            ishape_digital_f64 a, b;
            ishape_digital_f32 a32, b32;
            ishape_digital_init_f64(&a, d, g, nt, rbuf, h + 1u);
            ishape_digital_init_f32(&a32, d, g32, nt, rbuf32, h + 1u);
            for (j = 0u; j < N; ++j) {
                ref[j] = ishape_digital_step_f64(&a, x[j]);
                ref32[j] = ishape_digital_step_f32(&a32, x32[j]);
            }
            for (li = 0u; li < 3u; ++li) {
                for (si = 0u; si < 4u; ++si) {
                    for (checked = 0u; checked < 2u; ++checked) {
                        size_t done = 0u;
                        ishape_digital_init_f64(&b, d, g, nt, buf, h + rooms[li]);
                        ishape_digital_init_f32(&b32, d, g32, nt, buf32, h + rooms[li]);
                        memcpy(y, x, sizeof y);
                        memcpy(y32, x32, sizeof y32);
                        while (done < N) {
                            const size_t want = splits[si] == 0u ? 97u : splits[si];
                            const size_t c = N - done < want ? N - done : want;
                            if (checked) {
                                /* refused first: the last sample NaN, the block in place */
                                const double v = y[done + c - 1u];
                                const float v32 = y32[done + c - 1u];
                                memcpy(keep, y + done, c * sizeof *y);
                                memcpy(keep32, y32 + done, c * sizeof *y32);
                                y[done + c - 1u] = NAN;
                                y32[done + c - 1u] = NAN;
                                refused += ishape_internal_digital_checked_f64(
                                               &b, y + done, y + done, c, p) ==
                                           ISHAPE_ERR_NONFINITE;
                                refused += ishape_internal_digital_checked_f32(
                                               &b32, y32 + done, y32 + done, c, p) ==
                                           ISHAPE_ERR_NONFINITE;
                                y[done + c - 1u] = v;
                                y32[done + c - 1u] = v32;
                                touched += memcmp(keep, y + done, c * sizeof *y) != 0;
                                touched += memcmp(keep32, y32 + done, c * sizeof *y32) != 0;
                                differ += ishape_internal_digital_checked_f64(
                                              &b, y + done, y + done, c, p) != ISHAPE_OK;
                                differ += ishape_internal_digital_checked_f32(
                                              &b32, y32 + done, y32 + done, c, p) != ISHAPE_OK;
                                tries += 2u;
                            } else {
                                ishape_internal_digital_process_f64(&b, y + done, y + done, c,
                                                                    p);
                                ishape_internal_digital_process_f32(&b32, y32 + done,
                                                                    y32 + done, c, p);
                            }
                            for (done += c; splits[si] == 0u && done < N && done % 120u != 0u;
                                 ++done) {
                                y[done] = ishape_digital_step_f64(&b, y[done]);
                                y32[done] = ishape_digital_step_f32(&b32, y32[done]);
                            }
                        }
                        differ += memcmp(y, ref, sizeof y) != 0;
                        differ += memcmp(y32, ref32, sizeof y32) != 0;
                        ++runs;
                    }
                }
            }
        }
    }
    check(runs == 3u * 3u * 3u * 4u * 2u && differ == 0u,
          "every path, process and process_checked: step()'s bits in both precisions",
          "digital paths");
    check(touched == 0u, "a refused checked call leaves y (x, in place) unchanged",
          "digital paths");
    check(tries > 0u && refused == tries, "every checked call with a NaN refused",
          "digital paths");
}

int main(int argc, char **argv)
{
    int i;
    test_sched_checks();
    test_sched_sos_checks();
    test_tv_checks();
    test_multi();
    test_multi_paths();
    test_strips_paths();
    test_digital_paths();
    test_sched_reset();
    test_tv_large();
    for (i = 1; i < argc; ++i) {
        test_vector(argv[i]);
    }
    printf("%d passed, %d failed\n", n_passed, n_failed);
    return n_failed == 0 ? 0 : 1;
}
