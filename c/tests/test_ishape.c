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
    check(ishape_sos_init_f64(&s, integrator, 1u, zi) == ISHAPE_OK, "integrator", "sos init");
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

/* process() in any split, in place or not, equals step() bit for bit. */
static void test_digital_blocks(void)
{
    static const uint32_t d[4] = {1u, 17u, 40u, 63u};
    static const double g[4] = {0.1, 0.4, 0.3, 0.2};
    enum { N = 3000 };
    static double x[N], ref[N], y[N], buf_a[64], buf_b[64 + 700];
    const uint32_t lens[3] = {64u, 64u + 20u, 64u + 700u};
    const size_t splits[4] = {1u, 7u, 333u, N};
    ishape_digital_f64 a, b;
    int li, si, ok;
    size_t j;
    for (j = 0u; j < N; ++j) {
        x[j] = sin(0.01 * (double)j) + (double)(j % 13u) * 0.125;
    }
    ishape_digital_init_f64(&a, d, g, 4u, buf_a, 64u);
    for (j = 0u; j < N; ++j) {
        ref[j] = ishape_digital_step_f64(&a, x[j]);
    }
    for (li = 0; li < 3; ++li) {
        for (si = 0; si < 4; ++si) {
            size_t done = 0u;
            ishape_digital_init_f64(&b, d, g, 4u, buf_b, lens[li]);
            memcpy(y, x, sizeof y);
            while (done < N) {
                size_t c = N - done < splits[si] ? N - done : splits[si];
                ishape_digital_process_f64(&b, y + done, y + done, c);
                done += c;
            }
            ok = 1;
            for (j = 0u; j < N; ++j) {
                ok = ok && same_bits64(y[j], ref[j]);
            }
            check(ok, "in-place process in blocks equals step", "digital blocks");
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
    for (i = 1; i < argc; ++i) {
        test_vector(argv[i]);
    }
    printf("%d passed, %d failed\n", n_passed, n_failed);
    return n_failed == 0 ? 0 : 1;
}
