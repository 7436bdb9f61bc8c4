/*
 * SSE2 kernels of ishape_sos_process_multi_*: four channels of one section in lockstep, two
 * float64 or four float32 lanes per instruction. SSE2 multiplies, adds and subtracts round
 * exactly as the scalar operations do, and the order is ishape_sos_step's, so every lane gives
 * the scalar code's bits. The flush test runs on all lanes at once; when a lane's state falls
 * below the smallest normal number (rare) its lanes are fixed up one by one as in sos_*.c.
 */
#include <float.h>

#include "multi_simd.h"

#if ISHAPE_HAVE_SSE2
#include <emmintrin.h>

static double mag64(double v)
{
    return v < 0.0 ? -v : v;
}

static float mag32(float v)
{
    return v < 0.0f ? -v : v;
}

/* Nonzero when some lane has both |z0| and |z1| below lim (then the exact test decides). */
static int tiny_pd(__m128d z0, __m128d z1, __m128d lim, __m128d abs_mask)
{
    return _mm_movemask_pd(_mm_and_pd(_mm_cmplt_pd(_mm_and_pd(z0, abs_mask), lim),
                                      _mm_cmplt_pd(_mm_and_pd(z1, abs_mask), lim)));
}

static void flush_pd(__m128d *z0, __m128d *z1)
{
    double a[2], b[2];
    unsigned l;
    _mm_storeu_pd(a, *z0);
    _mm_storeu_pd(b, *z1);
    for (l = 0u; l < 2u; ++l) {
        if (mag64(a[l]) < DBL_MIN && mag64(b[l]) < DBL_MIN && (a[l] != 0.0 || b[l] != 0.0)) {
            a[l] = 0.0;
            b[l] = 0.0;
        }
    }
    *z0 = _mm_loadu_pd(a);
    *z1 = _mm_loadu_pd(b);
}

/* lanes h, h + 1 of coefficient q of section i */
static __m128d coef_pd(const ishape_sos_f64 *s, uint32_t h, uint32_t i, uint32_t q)
{
    return _mm_set_pd(s[h + 1u].sos[6u * i + q], s[h].sos[6u * i + q]);
}

void ishape_internal_sse2_section_f64(ishape_sos_f64 *s, uint32_t i, const double *in,
                                      double *out, size_t c)
{
    const __m128d b0a = coef_pd(s, 0u, i, 0u), b0b = coef_pd(s, 2u, i, 0u);
    const __m128d b1a = coef_pd(s, 0u, i, 1u), b1b = coef_pd(s, 2u, i, 1u);
    const __m128d b2a = coef_pd(s, 0u, i, 2u), b2b = coef_pd(s, 2u, i, 2u);
    const __m128d a1a = coef_pd(s, 0u, i, 4u), a1b = coef_pd(s, 2u, i, 4u);
    const __m128d a2a = coef_pd(s, 0u, i, 5u), a2b = coef_pd(s, 2u, i, 5u);
    const __m128d lim = _mm_set1_pd(DBL_MIN);
    const __m128d abs_mask = _mm_castsi128_pd(_mm_set_epi32(0x7FFFFFFF, -1, 0x7FFFFFFF, -1));
    __m128d z0a = _mm_set_pd(s[1].state[2u * i], s[0].state[2u * i]);
    __m128d z1a = _mm_set_pd(s[1].state[2u * i + 1u], s[0].state[2u * i + 1u]);
    __m128d z0b = _mm_set_pd(s[3].state[2u * i], s[2].state[2u * i]);
    __m128d z1b = _mm_set_pd(s[3].state[2u * i + 1u], s[2].state[2u * i + 1u]);
    double z[2];
    size_t j;
    for (j = 0u; j < c; ++j) {
        const __m128d xa = _mm_loadu_pd(in + 4u * j), xb = _mm_loadu_pd(in + 4u * j + 2u);
        const __m128d ta = _mm_add_pd(_mm_mul_pd(b0a, xa), z0a);
        const __m128d tb = _mm_add_pd(_mm_mul_pd(b0b, xb), z0b);
        z0a = _mm_add_pd(_mm_sub_pd(_mm_mul_pd(b1a, xa), _mm_mul_pd(a1a, ta)), z1a);
        z0b = _mm_add_pd(_mm_sub_pd(_mm_mul_pd(b1b, xb), _mm_mul_pd(a1b, tb)), z1b);
        z1a = _mm_sub_pd(_mm_mul_pd(b2a, xa), _mm_mul_pd(a2a, ta));
        z1b = _mm_sub_pd(_mm_mul_pd(b2b, xb), _mm_mul_pd(a2b, tb));
        if (tiny_pd(z0a, z1a, lim, abs_mask)) {
            flush_pd(&z0a, &z1a);
        }
        if (tiny_pd(z0b, z1b, lim, abs_mask)) {
            flush_pd(&z0b, &z1b);
        }
        _mm_storeu_pd(out + 4u * j, ta);
        _mm_storeu_pd(out + 4u * j + 2u, tb);
    }
    _mm_storeu_pd(z, z0a);
    s[0].state[2u * i] = z[0];
    s[1].state[2u * i] = z[1];
    _mm_storeu_pd(z, z1a);
    s[0].state[2u * i + 1u] = z[0];
    s[1].state[2u * i + 1u] = z[1];
    _mm_storeu_pd(z, z0b);
    s[2].state[2u * i] = z[0];
    s[3].state[2u * i] = z[1];
    _mm_storeu_pd(z, z1b);
    s[2].state[2u * i + 1u] = z[0];
    s[3].state[2u * i + 1u] = z[1];
}

static __m128 coef_ps(const ishape_sos_f32 *s, uint32_t i, uint32_t q)
{
    return _mm_set_ps(s[3].sos[6u * i + q], s[2].sos[6u * i + q], s[1].sos[6u * i + q],
                      s[0].sos[6u * i + q]);
}

void ishape_internal_sse2_section_f32(ishape_sos_f32 *s, uint32_t i, const float *in,
                                      float *out, size_t c)
{
    const __m128 b0 = coef_ps(s, i, 0u), b1 = coef_ps(s, i, 1u), b2 = coef_ps(s, i, 2u);
    const __m128 a1 = coef_ps(s, i, 4u), a2 = coef_ps(s, i, 5u);
    const __m128 lim = _mm_set1_ps(FLT_MIN);
    const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7FFFFFFF));
    __m128 z0 = _mm_set_ps(s[3].state[2u * i], s[2].state[2u * i], s[1].state[2u * i],
                           s[0].state[2u * i]);
    __m128 z1 = _mm_set_ps(s[3].state[2u * i + 1u], s[2].state[2u * i + 1u],
                           s[1].state[2u * i + 1u], s[0].state[2u * i + 1u]);
    float a[4], b[4];
    size_t j;
    unsigned l;
    for (j = 0u; j < c; ++j) {
        const __m128 x = _mm_loadu_ps(in + 4u * j);
        const __m128 t = _mm_add_ps(_mm_mul_ps(b0, x), z0);
        z0 = _mm_add_ps(_mm_sub_ps(_mm_mul_ps(b1, x), _mm_mul_ps(a1, t)), z1);
        z1 = _mm_sub_ps(_mm_mul_ps(b2, x), _mm_mul_ps(a2, t));
        if (_mm_movemask_ps(_mm_and_ps(_mm_cmplt_ps(_mm_and_ps(z0, abs_mask), lim),
                                       _mm_cmplt_ps(_mm_and_ps(z1, abs_mask), lim)))) {
            _mm_storeu_ps(a, z0);
            _mm_storeu_ps(b, z1);
            for (l = 0u; l < 4u; ++l) {
                if (mag32(a[l]) < FLT_MIN && mag32(b[l]) < FLT_MIN &&
                    (a[l] != 0.0f || b[l] != 0.0f)) {
                    a[l] = 0.0f;
                    b[l] = 0.0f;
                }
            }
            z0 = _mm_loadu_ps(a);
            z1 = _mm_loadu_ps(b);
        }
        _mm_storeu_ps(out + 4u * j, t);
    }
    _mm_storeu_ps(a, z0);
    _mm_storeu_ps(b, z1);
    for (l = 0u; l < 4u; ++l) {
        s[l].state[2u * i] = a[l];
        s[l].state[2u * i + 1u] = b[l];
    }
}
#else
/* ISO C needs a declaration in every translation unit. */
typedef int ishape_no_sse2;
#endif
