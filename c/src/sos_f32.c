/* SOS cascade in direct form II transposed, single precision. sos_f64.c is the same in double. */
#include <float.h>
#include <math.h>
#include <string.h>

#include "ishape.h"
#include "multi_simd.h"

/* Poles of z^2 + a1 z + a2 strictly inside the unit circle (the Jury test). */
static int stable(const float *c)
{
    return c[5] < 1.0f && c[5] > -1.0f && c[4] < 1.0f + c[5] && -c[4] < 1.0f + c[5];
}

/* A section state (z0, z1) that is not zero but has both entries below FLT_MIN in magnitude
 * becomes (+0, +0) (see "Subnormal flush" in ishape.h). Both at once: zeroing one entry alone
 * injects an error of the threshold's size, which sustains a limit cycle just above it. */
#define FLUSH(z0, z1) \
    do { \
        if ((z0) < FLT_MIN && (z0) > -FLT_MIN && (z1) < FLT_MIN && (z1) > -FLT_MIN && \
            ((z0) != 0.0f || (z1) != 0.0f)) { \
            (z0) = 0.0f; \
            (z1) = 0.0f; \
        } \
    } while (0)

/* The flush check point, every ISHAPE_FLUSH_INTERVAL samples: off the per-sample recurrence
 * (multi_*.c calls it for its lanes too). */
void ishape_internal_sos_flush_f32(ishape_sos_f32 *s)
{
    uint32_t i;
    for (i = 0u; i < s->n_sections; ++i) {
        FLUSH(s->state[2u * i], s->state[2u * i + 1u]);
    }
    s->count = 0u;
}

static ishape_status init(ishape_sos_f32 *s, const float *sos, uint32_t n_sections,
                          float *state, int check_stable)
{
    uint32_t i;
    if (s == NULL) {
        return ISHAPE_ERR_NULL;
    }
    s->sos = NULL;
    s->state = NULL;
    s->n_sections = 0u;
    s->count = 0u;
    if (sos == NULL || state == NULL) {
        return ISHAPE_ERR_NULL;
    }
    if (n_sections == 0u || n_sections > ISHAPE_MAX_SECTIONS) {
        return ISHAPE_ERR_COUNT;
    }
    for (i = 0u; i < 6u * n_sections; ++i) {
        if (!isfinite(sos[i])) {
            return ISHAPE_ERR_NONFINITE;
        }
    }
    for (i = 0u; i < n_sections; ++i) {
        if (sos[6u * i + 3u] != 1.0f) {
            return ISHAPE_ERR_A0;
        }
        if (check_stable && !stable(sos + 6u * i)) {
            return ISHAPE_ERR_UNSTABLE;
        }
    }
    s->sos = sos;
    s->state = state;
    s->n_sections = n_sections;
    return ishape_sos_reset_f32(s, 0.0f);
}

ishape_status ishape_sos_init_f32(ishape_sos_f32 *s, const float *sos, uint32_t n_sections,
                                  float *state)
{
    return init(s, sos, n_sections, state, 1);
}

ishape_status ishape_sos_init_unstable_f32(ishape_sos_f32 *s, const float *sos,
                                           uint32_t n_sections, float *state)
{
    return init(s, sos, n_sections, state, 0);
}

ishape_status ishape_sos_reset_f32(ishape_sos_f32 *s, float x0)
{
    uint32_t i;
    float u = x0;
    ishape_status status = ISHAPE_OK;
    if (s == NULL) {
        return ISHAPE_ERR_NULL;
    }
    if (!isfinite(x0)) {
        return ISHAPE_ERR_NONFINITE;
    }
    s->count = 0u;
    for (i = 0u; i < 2u * s->n_sections; ++i) {
        s->state[i] = 0.0f;
    }
    if (x0 == 0.0f) {
        return ISHAPE_OK;
    }
    for (i = 0u; i < s->n_sections && status == ISHAPE_OK; ++i) {
        const float *c = s->sos + 6u * i;
        float *z = s->state + 2u * i;
        const float den = 1.0f + c[4] + c[5];
        float y;
        if (den == 0.0f) {
            status = ISHAPE_ERR_STEADY;
            break;
        }
        y = u * ((c[0] + c[1] + c[2]) / den);
        z[1] = c[2] * u - c[5] * y;
        z[0] = c[1] * u - c[4] * y + z[1];
        if (!isfinite(y) || !isfinite(z[0]) || !isfinite(z[1])) {
            status = ISHAPE_ERR_NONFINITE;
        }
        u = y;
    }
    if (status != ISHAPE_OK) {
        for (i = 0u; i < 2u * s->n_sections; ++i) {
            s->state[i] = 0.0f;
        }
    }
    return status;
}

float ishape_sos_step_f32(ishape_sos_f32 *s, float x)
{
    uint32_t i;
    if (s == NULL) {
        return x;
    }
    for (i = 0u; i < s->n_sections; ++i) {
        const float *c = s->sos + 6u * i;
        float *z = s->state + 2u * i;
        const float y = c[0] * x + z[0];
        z[0] = c[1] * x - c[4] * y + z[1];
        z[1] = c[2] * x - c[5] * y;
        x = y;
    }
    if (++s->count >= ISHAPE_FLUSH_INTERVAL) {
        ishape_internal_sos_flush_f32(s);
    }
    return x;
}

/* Two sections over the block with the state in registers, so the CPU overlaps their
 * recurrences; the arithmetic is step()'s, in the same order. A block is at most
 * ISHAPE_FLUSH_INTERVAL samples (8 KiB in float64), so it stays in the L1 cache. */
static void pair(const float *c, float *z, const float *x_in, float *y, size_t n)
{
    const float b0 = c[0], b1 = c[1], b2 = c[2], a1 = c[4], a2 = c[5];
    const float d0 = c[6], d1 = c[7], d2 = c[8], e1 = c[10], e2 = c[11];
    float z0 = z[0], z1 = z[1], w0 = z[2], w1 = z[3];
    size_t j;
    for (j = 0u; j < n; ++j) {
        const float x = x_in[j];
        const float t = b0 * x + z0;
        float u;
        z0 = b1 * x - a1 * t + z1;
        z1 = b2 * x - a2 * t;
        u = d0 * t + w0;
        w0 = d1 * t - e1 * u + w1;
        w1 = d2 * t - e2 * u;
        y[j] = u;
    }
    z[0] = z0;
    z[1] = z1;
    z[2] = w0;
    z[3] = w1;
}

static void single(const float *c, float *z, const float *x_in, float *y, size_t n)
{
    const float b0 = c[0], b1 = c[1], b2 = c[2], a1 = c[4], a2 = c[5];
    float z0 = z[0], z1 = z[1];
    size_t j;
    for (j = 0u; j < n; ++j) {
        const float x = x_in[j];
        const float t = b0 * x + z0;
        z0 = b1 * x - a1 * t + z1;
        z1 = b2 * x - a2 * t;
        y[j] = t;
    }
    z[0] = z0;
    z[1] = z1;
}

void ishape_sos_process_f32(ishape_sos_f32 *s, const float *x, float *y, size_t n)
{
    uint32_t i;
    if (s == NULL || x == NULL || y == NULL || n == 0u) {
        return;
    }
    if (s->n_sections == 0u) {
        if (x != y) {
            memmove(y, x, n * sizeof *y);
        }
        return;
    }
    while (n > 0u) {
        /* a pass ends at the next flush check point at the latest */
        const size_t left =
            s->count < ISHAPE_FLUSH_INTERVAL ? ISHAPE_FLUSH_INTERVAL - s->count : 1u;
        const size_t c = n < left ? n : left;
        /* the first stage reads x, the later ones work in place on y */
        const float *in = x;
        for (i = 0u; i + 1u < s->n_sections; i += 2u) {
            pair(s->sos + 6u * i, s->state + 2u * i, in, y, c);
            in = y;
        }
        if (i < s->n_sections) {
            single(s->sos + 6u * i, s->state + 2u * i, in, y, c);
        }
        s->count += (uint32_t)c;
        if (s->count >= ISHAPE_FLUSH_INTERVAL) {
            ishape_internal_sos_flush_f32(s);
        }
        x += c;
        y += c;
        n -= c;
    }
}

/* 1 when x[0..n) holds a NaN or an infinity: x * 0 is NaN exactly for those, and eight
 * independent sums vectorize (digital_f32.c uses it too). */
int ishape_internal_nonfinite_f32(const float *x, size_t n)
{
    float acc[8] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    size_t j = 0u;
    uint32_t l;
    for (; j + 8u <= n; j += 8u) {
        for (l = 0u; l < 8u; ++l) {
            acc[l] = acc[l] + x[j + l] * 0.0f;
        }
    }
    for (; j < n; ++j) {
        acc[0] = acc[0] + x[j] * 0.0f;
    }
    for (l = 1u; l < 8u; ++l) {
        acc[0] = acc[0] + acc[l];
    }
    return acc[0] != acc[0];
}

ishape_status ishape_sos_process_checked_f32(ishape_sos_f32 *s, const float *x, float *y,
                                             size_t n)
{
    int over = 0;
    if (s == NULL || (n > 0u && (x == NULL || y == NULL))) {
        return ISHAPE_ERR_NULL;
    }
    if (ishape_internal_nonfinite_f32(x, n)) {
        return ISHAPE_ERR_NONFINITE;
    }
    if (s->n_sections == 0u) {
        ishape_sos_process_f32(s, x, y, n);
        return ISHAPE_ERR_COUNT;
    }
    /* the outputs are checked block by block, while they are in the cache */
    while (n > 0u) {
        const size_t c = n < ISHAPE_FLUSH_INTERVAL ? n : ISHAPE_FLUSH_INTERVAL;
        ishape_sos_process_f32(s, x, y, c);
        over |= ishape_internal_nonfinite_f32(y, c);
        x += c;
        y += c;
        n -= c;
    }
    over |= ishape_internal_nonfinite_f32(s->state, 2u * (size_t)s->n_sections);
    return over ? ISHAPE_ERR_OVERFLOW : ISHAPE_OK;
}
