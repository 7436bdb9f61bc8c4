/*
 * AVX2 kernels of ishape_sos_process_multi_*, compiled for AVX2 by a target attribute and
 * chosen at run time (cpuid), so the library still runs on any x86-64: four float64 lanes or
 * eight float32 lanes per instruction, one or two sections per pass. The instructions are the
 * SSE2 kernels' (multiply, add, subtract; no fused multiply-add, which the avx2 target does
 * not enable), so every lane gives the scalar code's bits.
 */
#include "multi_simd.h"

#if ISHAPE_HAVE_AVX2
#include <immintrin.h>

#define AVX2 __attribute__((target("avx2")))

int ishape_internal_has_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
}

/* One section on four float64 lanes: coefficients and state in registers. */
typedef struct {
    __m256d b0, b1, b2, a1, a2, z0, z1;
} sec_pd;

/* lanes h .. h + 3 of coefficient q of section i */
AVX2 static __m256d lanes_pd(const ishape_sos_f64 *s, uint32_t h, uint32_t i, uint32_t q)
{
    return _mm256_set_pd(s[h + 3u].sos[6u * i + q], s[h + 2u].sos[6u * i + q],
                         s[h + 1u].sos[6u * i + q], s[h].sos[6u * i + q]);
}

AVX2 static void load_pd(sec_pd *q, const ishape_sos_f64 *s, uint32_t h, uint32_t i)
{
    q->b0 = lanes_pd(s, h, i, 0u);
    q->b1 = lanes_pd(s, h, i, 1u);
    q->b2 = lanes_pd(s, h, i, 2u);
    q->a1 = lanes_pd(s, h, i, 4u);
    q->a2 = lanes_pd(s, h, i, 5u);
    q->z0 = _mm256_set_pd(s[h + 3u].state[2u * i], s[h + 2u].state[2u * i],
                          s[h + 1u].state[2u * i], s[h].state[2u * i]);
    q->z1 = _mm256_set_pd(s[h + 3u].state[2u * i + 1u], s[h + 2u].state[2u * i + 1u],
                          s[h + 1u].state[2u * i + 1u], s[h].state[2u * i + 1u]);
}

AVX2 static void store_pd(const sec_pd *q, ishape_sos_f64 *s, uint32_t h, uint32_t i)
{
    double a[4], b[4];
    unsigned l;
    _mm256_storeu_pd(a, q->z0);
    _mm256_storeu_pd(b, q->z1);
    for (l = 0u; l < 4u; ++l) {
        s[h + l].state[2u * i] = a[l];
        s[h + l].state[2u * i + 1u] = b[l];
    }
}

/* y = b0 x + z0; z0 = b1 x - a1 y + z1; z1 = b2 x - a2 y (ishape_sos_step's order) */
AVX2 static __m256d run_pd(sec_pd *q, __m256d x)
{
    const __m256d t = _mm256_add_pd(_mm256_mul_pd(q->b0, x), q->z0);
    q->z0 = _mm256_add_pd(_mm256_sub_pd(_mm256_mul_pd(q->b1, x), _mm256_mul_pd(q->a1, t)),
                          q->z1);
    q->z1 = _mm256_sub_pd(_mm256_mul_pd(q->b2, x), _mm256_mul_pd(q->a2, t));
    return t;
}

AVX2 void ishape_internal_avx2_sections4_f64(ishape_sos_f64 *s, uint32_t i, uint32_t ns,
                                             const double *in, double *out, size_t c, size_t ahead)
{
    sec_pd p, q;
    size_t j;
    load_pd(&p, s, 0u, i);
    if (ns == 2u) {
        load_pd(&q, s, 0u, i + 1u);
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 4u * sizeof *in, j, c + ahead);
            _mm256_storeu_pd(out + 4u * j, run_pd(&q, run_pd(&p, _mm256_loadu_pd(in + 4u * j))));
        }
        store_pd(&q, s, 0u, i + 1u);
    } else {
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 4u * sizeof *in, j, c + ahead);
            _mm256_storeu_pd(out + 4u * j, run_pd(&p, _mm256_loadu_pd(in + 4u * j)));
        }
    }
    store_pd(&p, s, 0u, i);
}

AVX2 void ishape_internal_avx2_sections8_f64(ishape_sos_f64 *s, uint32_t i, uint32_t ns,
                                             const double *in, double *out, size_t c, size_t ahead)
{
    sec_pd p0, p1, q0, q1; /* section i: lanes 0-3, 4-7; section i + 1: lanes 0-3, 4-7 */
    size_t j;
    load_pd(&p0, s, 0u, i);
    load_pd(&p1, s, 4u, i);
    if (ns == 2u) {
        load_pd(&q0, s, 0u, i + 1u);
        load_pd(&q1, s, 4u, i + 1u);
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 8u * sizeof *in, j, c + ahead);
            const __m256d ta = run_pd(&p0, _mm256_loadu_pd(in + 8u * j));
            const __m256d tb = run_pd(&p1, _mm256_loadu_pd(in + 8u * j + 4u));
            _mm256_storeu_pd(out + 8u * j, run_pd(&q0, ta));
            _mm256_storeu_pd(out + 8u * j + 4u, run_pd(&q1, tb));
        }
        store_pd(&q0, s, 0u, i + 1u);
        store_pd(&q1, s, 4u, i + 1u);
    } else {
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 8u * sizeof *in, j, c + ahead);
            const __m256d ta = run_pd(&p0, _mm256_loadu_pd(in + 8u * j));
            const __m256d tb = run_pd(&p1, _mm256_loadu_pd(in + 8u * j + 4u));
            _mm256_storeu_pd(out + 8u * j, ta);
            _mm256_storeu_pd(out + 8u * j + 4u, tb);
        }
    }
    store_pd(&p0, s, 0u, i);
    store_pd(&p1, s, 4u, i);
}

/* One section on eight float32 lanes. */
typedef struct {
    __m256 b0, b1, b2, a1, a2, z0, z1;
} sec_ps;

AVX2 static __m256 lanes_ps(const ishape_sos_f32 *s, uint32_t i, uint32_t q)
{
    return _mm256_set_ps(s[7].sos[6u * i + q], s[6].sos[6u * i + q], s[5].sos[6u * i + q],
                         s[4].sos[6u * i + q], s[3].sos[6u * i + q], s[2].sos[6u * i + q],
                         s[1].sos[6u * i + q], s[0].sos[6u * i + q]);
}

AVX2 static void load_ps(sec_ps *q, const ishape_sos_f32 *s, uint32_t i)
{
    float a[8], b[8];
    unsigned l;
    for (l = 0u; l < 8u; ++l) {
        a[l] = s[l].state[2u * i];
        b[l] = s[l].state[2u * i + 1u];
    }
    q->b0 = lanes_ps(s, i, 0u);
    q->b1 = lanes_ps(s, i, 1u);
    q->b2 = lanes_ps(s, i, 2u);
    q->a1 = lanes_ps(s, i, 4u);
    q->a2 = lanes_ps(s, i, 5u);
    q->z0 = _mm256_loadu_ps(a);
    q->z1 = _mm256_loadu_ps(b);
}

AVX2 static void store_ps(const sec_ps *q, ishape_sos_f32 *s, uint32_t i)
{
    float a[8], b[8];
    unsigned l;
    _mm256_storeu_ps(a, q->z0);
    _mm256_storeu_ps(b, q->z1);
    for (l = 0u; l < 8u; ++l) {
        s[l].state[2u * i] = a[l];
        s[l].state[2u * i + 1u] = b[l];
    }
}

AVX2 static __m256 run_ps(sec_ps *q, __m256 x)
{
    const __m256 t = _mm256_add_ps(_mm256_mul_ps(q->b0, x), q->z0);
    q->z0 = _mm256_add_ps(_mm256_sub_ps(_mm256_mul_ps(q->b1, x), _mm256_mul_ps(q->a1, t)),
                          q->z1);
    q->z1 = _mm256_sub_ps(_mm256_mul_ps(q->b2, x), _mm256_mul_ps(q->a2, t));
    return t;
}

AVX2 void ishape_internal_avx2_sections8_f32(ishape_sos_f32 *s, uint32_t i, uint32_t ns,
                                             const float *in, float *out, size_t c, size_t ahead)
{
    sec_ps p, q;
    size_t j;
    load_ps(&p, s, i);
    if (ns == 2u) {
        load_ps(&q, s, i + 1u);
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 8u * sizeof *in, j, c + ahead);
            _mm256_storeu_ps(out + 8u * j, run_ps(&q, run_ps(&p, _mm256_loadu_ps(in + 8u * j))));
        }
        store_ps(&q, s, i + 1u);
    } else {
        for (j = 0u; j < c; ++j) {
            ishape_internal_ahead(in, out, 8u * sizeof *in, j, c + ahead);
            _mm256_storeu_ps(out + 8u * j, run_ps(&p, _mm256_loadu_ps(in + 8u * j)));
        }
    }
    store_ps(&p, s, i);
}

/* Four float32 lanes fill one SSE register: the SSE2 kernel is the AVX2 path's too. */
void ishape_internal_avx2_sections4_f32(ishape_sos_f32 *s, uint32_t i, uint32_t ns,
                                        const float *in, float *out, size_t c, size_t ahead)
{
    ishape_internal_sse2_sections4_f32(s, i, ns, in, out, c, ahead);
}
#endif

ishape_internal_path ishape_internal_best_path(void)
{
#if ISHAPE_HAVE_AVX2
    if (ishape_internal_has_avx2()) {
        return ISHAPE_PATH_AVX2;
    }
#endif
    return ISHAPE_HAVE_SSE2 ? ISHAPE_PATH_SSE2 : ISHAPE_PATH_PORTABLE;
}
