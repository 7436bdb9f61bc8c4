/*
 * SSE2 kernels of ishape_sos_process_multi_*: four channels of one or two sections in lockstep,
 * two float64 or four float32 lanes per instruction. SSE2 multiplies, adds and subtracts round
 * exactly as the scalar operations do, and the order is ishape_sos_step's, so every lane gives
 * the scalar code's bits. Two sections per pass keep two (float32) or four (float64) independent
 * recurrences in flight: the DF2T recurrence is latency-bound, not throughput-bound.
 */
#include "multi_simd.h"

#if ISHAPE_HAVE_SSE2
#include <emmintrin.h>

/* One section on two float64 lanes: coefficients and state in registers. */
typedef struct {
    __m128d b0, b1, b2, a1, a2, z0, z1;
} sec_pd;

/* lanes h, h + 1 of section i */
static void load_pd(sec_pd *q, const ishape_sos_f64 *s, uint32_t h, uint32_t i)
{
    const double *c0 = s[h].sos + 6u * i, *c1 = s[h + 1u].sos + 6u * i;
    q->b0 = _mm_set_pd(c1[0], c0[0]);
    q->b1 = _mm_set_pd(c1[1], c0[1]);
    q->b2 = _mm_set_pd(c1[2], c0[2]);
    q->a1 = _mm_set_pd(c1[4], c0[4]);
    q->a2 = _mm_set_pd(c1[5], c0[5]);
    q->z0 = _mm_set_pd(s[h + 1u].state[2u * i], s[h].state[2u * i]);
    q->z1 = _mm_set_pd(s[h + 1u].state[2u * i + 1u], s[h].state[2u * i + 1u]);
}

static void store_pd(const sec_pd *q, ishape_sos_f64 *s, uint32_t h, uint32_t i)
{
    double z[2];
    _mm_storeu_pd(z, q->z0);
    s[h].state[2u * i] = z[0];
    s[h + 1u].state[2u * i] = z[1];
    _mm_storeu_pd(z, q->z1);
    s[h].state[2u * i + 1u] = z[0];
    s[h + 1u].state[2u * i + 1u] = z[1];
}

/* y = b0 x + z0; z0 = b1 x - a1 y + z1; z1 = b2 x - a2 y (ishape_sos_step's order) */
static __m128d run_pd(sec_pd *q, __m128d x)
{
    const __m128d t = _mm_add_pd(_mm_mul_pd(q->b0, x), q->z0);
    q->z0 = _mm_add_pd(_mm_sub_pd(_mm_mul_pd(q->b1, x), _mm_mul_pd(q->a1, t)), q->z1);
    q->z1 = _mm_sub_pd(_mm_mul_pd(q->b2, x), _mm_mul_pd(q->a2, t));
    return t;
}

void ishape_internal_sse2_sections4_f64(ishape_sos_f64 *s, uint32_t i, uint32_t ns,
                                        const double *in, double *out, size_t c, size_t ahead)
{
    sec_pd p0, p1, q0, q1; /* section i: lanes 0-1, 2-3; section i + 1: lanes 0-1, 2-3 */
    size_t j;
    load_pd(&p0, s, 0u, i);
    load_pd(&p1, s, 2u, i);
    if (ns == 2u) {
        load_pd(&q0, s, 0u, i + 1u);
        load_pd(&q1, s, 2u, i + 1u);
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 4u * sizeof *in, j, c + ahead);
            const __m128d ta = run_pd(&p0, _mm_loadu_pd(in + 4u * j));
            const __m128d tb = run_pd(&p1, _mm_loadu_pd(in + 4u * j + 2u));
            _mm_storeu_pd(out + 4u * j, run_pd(&q0, ta));
            _mm_storeu_pd(out + 4u * j + 2u, run_pd(&q1, tb));
        }
        store_pd(&q0, s, 0u, i + 1u);
        store_pd(&q1, s, 2u, i + 1u);
    } else {
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 4u * sizeof *in, j, c + ahead);
            const __m128d ta = run_pd(&p0, _mm_loadu_pd(in + 4u * j));
            const __m128d tb = run_pd(&p1, _mm_loadu_pd(in + 4u * j + 2u));
            _mm_storeu_pd(out + 4u * j, ta);
            _mm_storeu_pd(out + 4u * j + 2u, tb);
        }
    }
    store_pd(&p0, s, 0u, i);
    store_pd(&p1, s, 2u, i);
}

/* One section on four float32 lanes. */
typedef struct {
    __m128 b0, b1, b2, a1, a2, z0, z1;
} sec_ps;

static __m128 lanes_ps(const ishape_sos_f32 *s, uint32_t i, uint32_t q)
{
    return _mm_set_ps(s[3].sos[6u * i + q], s[2].sos[6u * i + q], s[1].sos[6u * i + q],
                      s[0].sos[6u * i + q]);
}

static void load_ps(sec_ps *q, const ishape_sos_f32 *s, uint32_t i)
{
    q->b0 = lanes_ps(s, i, 0u);
    q->b1 = lanes_ps(s, i, 1u);
    q->b2 = lanes_ps(s, i, 2u);
    q->a1 = lanes_ps(s, i, 4u);
    q->a2 = lanes_ps(s, i, 5u);
    q->z0 = _mm_set_ps(s[3].state[2u * i], s[2].state[2u * i], s[1].state[2u * i],
                       s[0].state[2u * i]);
    q->z1 = _mm_set_ps(s[3].state[2u * i + 1u], s[2].state[2u * i + 1u],
                       s[1].state[2u * i + 1u], s[0].state[2u * i + 1u]);
}

static void store_ps(const sec_ps *q, ishape_sos_f32 *s, uint32_t i)
{
    float a[4], b[4];
    unsigned l;
    _mm_storeu_ps(a, q->z0);
    _mm_storeu_ps(b, q->z1);
    for (l = 0u; l < 4u; ++l) {
        s[l].state[2u * i] = a[l];
        s[l].state[2u * i + 1u] = b[l];
    }
}

static __m128 run_ps(sec_ps *q, __m128 x)
{
    const __m128 t = _mm_add_ps(_mm_mul_ps(q->b0, x), q->z0);
    q->z0 = _mm_add_ps(_mm_sub_ps(_mm_mul_ps(q->b1, x), _mm_mul_ps(q->a1, t)), q->z1);
    q->z1 = _mm_sub_ps(_mm_mul_ps(q->b2, x), _mm_mul_ps(q->a2, t));
    return t;
}

void ishape_internal_sse2_sections4_f32(ishape_sos_f32 *s, uint32_t i, uint32_t ns,
                                        const float *in, float *out, size_t c, size_t ahead)
{
    sec_ps p, q;
    size_t j;
    load_ps(&p, s, i);
    if (ns == 2u) {
        load_ps(&q, s, i + 1u);
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 4u * sizeof *in, j, c + ahead);
            _mm_storeu_ps(out + 4u * j, run_ps(&q, run_ps(&p, _mm_loadu_ps(in + 4u * j))));
        }
        store_ps(&q, s, i + 1u);
    } else {
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 4u * sizeof *in, j, c + ahead);
            _mm_storeu_ps(out + 4u * j, run_ps(&p, _mm_loadu_ps(in + 4u * j)));
        }
    }
    store_ps(&p, s, i);
}
#else
/* ISO C needs a declaration in every translation unit. */
typedef int ishape_no_sse2;
#endif
