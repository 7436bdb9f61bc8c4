/* Digital impulse shaper, single precision. digital_f64.c is the same code in double. */
#include <math.h>
#include <string.h>

#include "ishape.h"
#include "multi_simd.h"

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

/* Taps per pass over a piece of the output block: their source pointers live on the stack. */
#define GROUP 32u

/* y[j] += the pass's taps in tap order, sample by sample, so each sample's sum is
 * ((0 + t0) + t1) + ... as in step(); the x86 kernels of digital_simd.c do the same. */
static void strips(float *y, const float *const *b, const float *g, uint32_t nt, size_t m,
                   int add, const float *ax, float *ay, size_t an)
{
    size_t j;
    uint32_t k;
    ishape_internal_prefetch(ax, ay, an * sizeof *y);
    for (j = 0u; j < m; ++j) {
        float acc = add ? y[j] : 0.0f;
        for (k = 0u; k < nt; ++k) {
            acc = acc + g[k] * b[k][j];
        }
        y[j] = acc;
    }
}

/* The kernel of a path, or of the best one below it that this CPU runs (the dispatch of the
 * multi-channel SOS call: ishape_internal_best_path). */
static ishape_internal_strips_f32 pick(ishape_internal_path path)
{
    const ishape_internal_path best = ishape_internal_best_path();
    if (path > best) {
        path = best;
    }
#if ISHAPE_HAVE_AVX2
    if (path == ISHAPE_PATH_AVX2) {
        return ishape_internal_avx2_strips_f32;
    }
#endif
#if ISHAPE_HAVE_SSE2
    if (path == ISHAPE_PATH_SSE2) {
        return ishape_internal_sse2_strips_f32;
    }
#endif
    return strips;
}

/* Reverse b[0..n). */
static void reverse(float *b, uint32_t n)
{
    uint32_t i;
    for (i = 0u; i < n / 2u; ++i) {
        const float t = b[i];
        b[i] = b[n - 1u - i];
        b[n - 1u - i] = t;
    }
}

/* Move the history (the h = delays[n_taps - 1] inputs before pos) to buffer[0..h) and set
 * pos = h, so that the taps of the next samples read contiguous memory and the inputs are
 * written after it. Only those h entries are ever read, so no output changes. A contiguous
 * history is one memmove of h entries; one that wraps around the end (after init, reset or
 * step()) is rotated in place, O(buffer_len). */
static void rebase(ishape_digital_f32 *s)
{
    const uint32_t len = s->buffer_len, h = s->delays[s->n_taps - 1u], pos = s->pos;
    const uint32_t from = pos >= h ? pos - h : pos + (len - h);
    if (from <= len - h) {
        memmove(s->buffer, s->buffer + from, h * sizeof *s->buffer);
    } else {
        /* rotate left by `from`: the oldest entry goes to 0 */
        reverse(s->buffer, from);
        reverse(s->buffer + from, len - from);
        reverse(s->buffer, len);
    }
    s->pos = h;
}

/* y[0..c) from the inputs buffer[pos - h .. pos + c), already in place, tap group by group;
 * the first group prefetches ax, ay [size: an] on the way. */
static void outputs(const ishape_digital_f32 *s, ishape_internal_strips_f32 run, uint32_t pos,
                    float *y, size_t c, const float *ax, float *ay, size_t an)
{
    uint32_t k;
    for (k = 0u; k < s->n_taps; k += GROUP) {
        const uint32_t nt = s->n_taps - k < GROUP ? s->n_taps - k : GROUP;
        const float *b[GROUP];
        uint32_t i;
        for (i = 0u; i < nt; ++i) {
            b[i] = s->buffer + (pos - s->delays[k + i]);
        }
        run(y, b, s->gains + k, nt, c, k > 0u, ax, ay, k > 0u ? 0u : an);
    }
}

/* process() with at least BLOCK_MIN entries of room after the history: the inputs pass by
 * pass through the buffer; with `check`, 1 when an output is not finite (0 without). */
static int passes(ishape_digital_f32 *s, ishape_internal_strips_f32 run, const float *x,
                  float *y, size_t n, int check)
{
    const uint32_t len = s->buffer_len, h = s->delays[s->n_taps - 1u];
    int over = 0;
    while (n > 0u) {
        size_t c = n < BLOCK_MAX ? n : BLOCK_MAX;
        uint32_t pos;
        /* the pass reads buffer[pos - h .. pos + c): contiguous once rebased */
        if (s->pos < h || c > (size_t)(len - s->pos)) {
            rebase(s);
        }
        pos = s->pos;
        if (c > (size_t)(len - pos)) {
            c = len - pos;
        }
        /* copy the inputs first: with y == x they are overwritten below */
        memcpy(s->buffer + pos, x, c * sizeof *x);
        /* with the next pass's inputs and outputs prefetched */
        outputs(s, run, pos, y, c, x + c, y + c, n - c < BLOCK_MAX ? n - c : BLOCK_MAX);
        if (check) {
            over |= ishape_internal_nonfinite_f32(y, c);
        }
        s->pos = pos + (uint32_t)c == len ? 0u : pos + (uint32_t)c;
        x += c;
        y += c;
        n -= c;
    }
    return over;
}

void ishape_internal_digital_process_f32(ishape_digital_f32 *s, const float *x, float *y,
                                         size_t n, ishape_internal_path path)
{
    if (s == NULL || x == NULL || y == NULL) {
        return;
    }
    if (s->n_taps == 0u) {
        if (x != y && n > 0u) {
            memmove(y, x, n * sizeof *y);
        }
        return;
    }
    /* room for fewer than BLOCK_MIN inputs after the history: sample by sample in the ring */
    if (s->buffer_len - s->delays[s->n_taps - 1u] < BLOCK_MIN) {
        size_t j;
        for (j = 0u; j < n; ++j) {
            y[j] = ishape_digital_step_f32(s, x[j]);
        }
        return;
    }
    (void)passes(s, pick(path), x, y, n, 0);
}

void ishape_digital_process_f32(ishape_digital_f32 *s, const float *x, float *y, size_t n)
{
    ishape_internal_digital_process_f32(s, x, y, n, ishape_internal_best_path());
}

/* dst[0..n) = src[0..n); 1 when src holds a NaN or an infinity (x * 0 is NaN exactly for
 * those; eight independent sums vectorize), so the copy checks the inputs in the same pass. */
static int copy_nonfinite(float *dst, const float *src, size_t n)
{
    float acc[8] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    size_t j = 0u;
    uint32_t l;
    for (; j + 8u <= n; j += 8u) {
        for (l = 0u; l < 8u; ++l) {
            dst[j + l] = src[j + l];
            acc[l] = acc[l] + src[j + l] * 0.0f;
        }
    }
    for (; j < n; ++j) {
        dst[j] = src[j];
        acc[0] = acc[0] + src[j] * 0.0f;
    }
    for (l = 1u; l < 8u; ++l) {
        acc[0] = acc[0] + acc[l];
    }
    return acc[0] != acc[0];
}

ishape_status ishape_internal_digital_checked_f32(ishape_digital_f32 *s, const float *x,
                                                  float *y, size_t n, ishape_internal_path path)
{
    int over = 0;
    uint32_t h, pos;
    ishape_internal_strips_f32 run;
    if (s == NULL || (n > 0u && (x == NULL || y == NULL))) {
        return ISHAPE_ERR_NULL;
    }
    if (s->n_taps == 0u) {
        if (ishape_internal_nonfinite_f32(x, n)) {
            return ISHAPE_ERR_NONFINITE;
        }
        ishape_digital_process_f32(s, x, y, n);
        return ISHAPE_ERR_COUNT;
    }
    h = s->delays[s->n_taps - 1u];
    if (n == 0u) {
        return ISHAPE_OK;
    }
    if (n > (size_t)(s->buffer_len - h) || s->buffer_len - h < BLOCK_MIN) {
        /* more inputs than the room after the history: all are checked before the first is
         * used (x is read twice), then the outputs pass by pass, while in the cache */
        if (ishape_internal_nonfinite_f32(x, n)) {
            return ISHAPE_ERR_NONFINITE;
        }
        if (s->buffer_len - h >= BLOCK_MIN) {
            over = passes(s, pick(path), x, y, n, 1);
        } else {
            ishape_internal_digital_process_f32(s, x, y, n, path);
            over = ishape_internal_nonfinite_f32(y, n);
        }
        return over ? ISHAPE_ERR_OVERFLOW : ISHAPE_OK;
    }
    /* one pass over x: every input is copied after the history and checked on the way; a
     * refused block leaves pos, hence the history, as it was (rebase moves it, same inputs) */
    if (s->pos < h || n > (size_t)(s->buffer_len - s->pos)) {
        rebase(s);
    }
    pos = s->pos;
    if (copy_nonfinite(s->buffer + pos, x, n)) {
        return ISHAPE_ERR_NONFINITE;
    }
    run = pick(path);
    s->pos = pos + (uint32_t)n == s->buffer_len ? 0u : pos + (uint32_t)n;
    while (n > 0u) {
        const size_t c = n < BLOCK_MAX ? n : BLOCK_MAX;
        outputs(s, run, pos, y, c, NULL, NULL, 0u);
        over |= ishape_internal_nonfinite_f32(y, c);
        pos += (uint32_t)c;
        y += c;
        n -= c;
    }
    return over ? ISHAPE_ERR_OVERFLOW : ISHAPE_OK;
}

ishape_status ishape_digital_process_checked_f32(ishape_digital_f32 *s, const float *x,
                                                 float *y, size_t n)
{
    return ishape_internal_digital_checked_f32(s, x, y, n, ishape_internal_best_path());
}
