/* Digital impulse shaper, single precision. digital_f64.c is the same code in double. */
#include <math.h>
#include <string.h>

#include "ishape.h"

/* Below this many samples per pass, process() runs step() sample by sample. */
#define BLOCK_MIN 16u
/* Samples per pass at most, so the output block stays in the L1 cache. */
#define BLOCK_MAX 512u

static void make_inert(ishape_digital_f32 *s)
{
    s->delays = NULL;
    s->gains = NULL;
    s->buffer = NULL;
    s->n_taps = 0u;
    s->buffer_len = 0u;
    s->pos = 0u;
}

ishape_status ishape_digital_init_f32(ishape_digital_f32 *s, const uint32_t *delays,
                                      const float *gains, uint32_t n_taps, float *buffer,
                                      uint32_t buffer_len)
{
    uint32_t k;
    if (s == NULL) {
        return ISHAPE_ERR_NULL;
    }
    make_inert(s);
    if (delays == NULL || gains == NULL || buffer == NULL) {
        return ISHAPE_ERR_NULL;
    }
    if (n_taps == 0u || n_taps > ISHAPE_MAX_TAPS) {
        return ISHAPE_ERR_COUNT;
    }
    for (k = 0u; k < n_taps; ++k) {
        if (!isfinite(gains[k])) {
            return ISHAPE_ERR_NONFINITE;
        }
        if (delays[k] > ISHAPE_MAX_DELAY || (k > 0u && delays[k] <= delays[k - 1u])) {
            return ISHAPE_ERR_DELAYS;
        }
    }
    if (buffer_len <= delays[n_taps - 1u]) {
        return ISHAPE_ERR_BUFFER;
    }
    s->delays = delays;
    s->gains = gains;
    s->buffer = buffer;
    s->n_taps = n_taps;
    s->buffer_len = buffer_len;
    return ishape_digital_reset_f32(s, 0.0f);
}

ishape_status ishape_digital_reset_f32(ishape_digital_f32 *s, float x0)
{
    uint32_t i;
    if (s == NULL) {
        return ISHAPE_ERR_NULL;
    }
    if (!isfinite(x0)) {
        return ISHAPE_ERR_NONFINITE;
    }
    for (i = 0u; i < s->buffer_len; ++i) {
        s->buffer[i] = x0;
    }
    s->pos = 0u;
    return ISHAPE_OK;
}

float ishape_digital_step_f32(ishape_digital_f32 *s, float x)
{
    uint32_t pos, len, k;
    const uint32_t *d;
    const float *g;
    const float *b;
    float acc = 0.0f;
    if (s == NULL || s->n_taps == 0u) {
        return x;
    }
    pos = s->pos;
    len = s->buffer_len;
    d = s->delays;
    g = s->gains;
    b = s->buffer;
    s->buffer[pos] = x;
    for (k = 0u; k < s->n_taps; ++k) {
        const uint32_t i = pos >= d[k] ? pos - d[k] : pos + (len - d[k]);
        acc += g[k] * b[i];
    }
    s->pos = pos + 1u == len ? 0u : pos + 1u;
    return acc;
}

/* Taps per pass over the output block: each pass loads and stores y once for up to four taps,
 * adding them in tap order, so every sample's sum is still ((0 + t0) + t1) + ... as in step(). */
#define GROUP 4u

static void add4(float *restrict y, const float *b0, const float *b1, const float *b2,
                 const float *b3, const float *g, size_t m)
{
    const float g0 = g[0], g1 = g[1], g2 = g[2], g3 = g[3];
    size_t j;
    for (j = 0u; j < m; ++j) {
        y[j] = y[j] + g0 * b0[j] + g1 * b1[j] + g2 * b2[j] + g3 * b3[j];
    }
}

static void add3(float *restrict y, const float *b0, const float *b1, const float *b2,
                 const float *g, size_t m)
{
    const float g0 = g[0], g1 = g[1], g2 = g[2];
    size_t j;
    for (j = 0u; j < m; ++j) {
        y[j] = y[j] + g0 * b0[j] + g1 * b1[j] + g2 * b2[j];
    }
}

static void add2(float *restrict y, const float *b0, const float *b1, const float *g,
                 size_t m)
{
    const float g0 = g[0], g1 = g[1];
    size_t j;
    for (j = 0u; j < m; ++j) {
        y[j] = y[j] + g0 * b0[j] + g1 * b1[j];
    }
}

static void add1(float *restrict y, const float *b0, const float *g, size_t m)
{
    const float g0 = g[0];
    size_t j;
    for (j = 0u; j < m; ++j) {
        y[j] = y[j] + g0 * b0[j];
    }
}

/* Add taps [first, first + nt) to y[0..c) for the inputs written at pos..pos+c-1. The tap's
 * source run starts at (pos - delay) mod len and wraps at most once; the block is cut where any
 * of the group's runs wraps, so every piece reads contiguous memory. */
static void add_group(const ishape_digital_f32 *s, uint32_t pos, uint32_t first, uint32_t nt,
                      float *y, size_t c)
{
    const uint32_t len = s->buffer_len;
    uint32_t start[GROUP];
    size_t cut[GROUP + 1u];
    uint32_t n_cut = 0u, i, k;
    size_t a = 0u;
    for (k = 0u; k < nt; ++k) {
        const uint32_t d = s->delays[first + k];
        size_t wrap;
        start[k] = pos >= d ? pos - d : pos + (len - d);
        wrap = (size_t)(len - start[k]);
        if (wrap < c) {
            for (i = n_cut++; i > 0u && cut[i - 1u] > wrap; --i) {
                cut[i] = cut[i - 1u];
            }
            cut[i] = wrap;
        }
    }
    cut[n_cut++] = c;
    for (i = 0u; i < n_cut; a = cut[i++]) {
        const float *b[GROUP];
        const float *g = s->gains + first;
        const size_t m = cut[i] - a;
        if (m == 0u) {
            continue;
        }
        for (k = 0u; k < nt; ++k) {
            const size_t at = (size_t)start[k] + a;
            b[k] = s->buffer + (at >= len ? at - len : at);
        }
        switch (nt) {
        case 4u:
            add4(y + a, b[0], b[1], b[2], b[3], g, m);
            break;
        case 3u:
            add3(y + a, b[0], b[1], b[2], g, m);
            break;
        case 2u:
            add2(y + a, b[0], b[1], g, m);
            break;
        default:
            add1(y + a, b[0], g, m);
            break;
        }
    }
}

void ishape_digital_process_f32(ishape_digital_f32 *s, const float *x, float *y, size_t n)
{
    uint32_t len, block;
    if (s == NULL || x == NULL || y == NULL) {
        return;
    }
    len = s->buffer_len;
    if (s->n_taps == 0u) {
        if (x != y && n > 0u) {
            memmove(y, x, n * sizeof *y);
        }
        return;
    }
    /* Writing a block of c inputs overwrites the c oldest entries; the oldest the block's first
     * output reads is delays[n_taps - 1] back, so c <= len - delays[n_taps - 1]. */
    block = len - s->delays[s->n_taps - 1u];
    if (block < BLOCK_MIN) {
        size_t j;
        for (j = 0u; j < n; ++j) {
            y[j] = ishape_digital_step_f32(s, x[j]);
        }
        return;
    }
    if (block > BLOCK_MAX) {
        block = BLOCK_MAX;
    }
    while (n > 0u) {
        const uint32_t pos = s->pos;
        size_t c = n < block ? n : block;
        size_t j;
        uint32_t k;
        if (c > (size_t)(len - pos)) {
            c = len - pos;
        }
        /* copy the inputs first: with y == x they are overwritten below */
        memcpy(s->buffer + pos, x, c * sizeof *x);
        for (j = 0u; j < c; ++j) {
            y[j] = 0.0f;
        }
        for (k = 0u; k < s->n_taps; k += GROUP) {
            const uint32_t nt = s->n_taps - k < GROUP ? s->n_taps - k : GROUP;
            add_group(s, pos, k, nt, y, c);
        }
        s->pos = pos + (uint32_t)c == len ? 0u : pos + (uint32_t)c;
        x += c;
        y += c;
        n -= c;
    }
}

ishape_status ishape_digital_process_checked_f32(ishape_digital_f32 *s, const float *x,
                                                 float *y, size_t n)
{
    size_t j;
    if (s == NULL || (n > 0u && (x == NULL || y == NULL))) {
        return ISHAPE_ERR_NULL;
    }
    for (j = 0u; j < n; ++j) {
        if (!isfinite(x[j])) {
            return ISHAPE_ERR_NONFINITE;
        }
    }
    ishape_digital_process_f32(s, x, y, n);
    if (s->n_taps == 0u) {
        return ISHAPE_ERR_COUNT;
    }
    for (j = 0u; j < n; ++j) {
        if (!isfinite(y[j])) {
            return ISHAPE_ERR_OVERFLOW;
        }
    }
    return ISHAPE_OK;
}
