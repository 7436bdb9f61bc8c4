/*
 * x86 kernels of ishape_digital_process_*: y[j] += the sum over the pass's taps, in tap order,
 * of g[k] * b[k][j], for j < m. Each sample's sum is a chain of dependent adds in tap order (the
 * order of step()), so many samples run side by side: strips of up to eight SIMD accumulators,
 * two or four float64 lanes (SSE2, AVX2) or four or eight float32 lanes each, then narrower
 * strips for the rest of the piece. The AVX2 kernels are built with a target attribute and
 * chosen at run time; no fused multiply-add, so every path gives the portable loop's bits.
 */
#include "multi_simd.h"

#if ISHAPE_HAVE_SSE2
#include <emmintrin.h>

#if defined(__GNUC__)
#define INLINE static inline __attribute__((always_inline))
#else
#define INLINE static
#endif

/* Prefetch elements j .. j + strip of ax and ay (size bytes each) that are below an. */
INLINE void ahead(const void *ax, void *ay, size_t j, size_t an, size_t strip, size_t size)
{
    if (j < an) {
        const size_t c = an - j < strip ? an - j : strip;
        ishape_internal_prefetch((const char *)ax + j * size, (char *)ay + j * size, c * size);
    }
}

/* the samples after the last strip, one by one */
static void tail_f64(double *y, const double *const *b, const double *g, uint32_t nt, size_t j,
                     size_t m, int add)
{
    uint32_t k;
    for (; j < m; ++j) {
        double acc = add ? y[j] : 0.0;
        for (k = 0u; k < nt; ++k) {
            acc = acc + g[k] * b[k][j];
        }
        y[j] = acc;
    }
}

static void tail_f32(float *y, const float *const *b, const float *g, uint32_t nt, size_t j,
                     size_t m, int add)
{
    uint32_t k;
    for (; j < m; ++j) {
        float acc = add ? y[j] : 0.0f;
        for (k = 0u; k < nt; ++k) {
            acc = acc + g[k] * b[k][j];
        }
        y[j] = acc;
    }
}

/* One strip of nq (a constant after inlining) accumulators from sample j on. */
INLINE void strip_pd(double *y, const double *const *b, const double *g, uint32_t nt, size_t j,
                     uint32_t nq, int add)
{
    __m128d a[8];
    uint32_t k, q;
    for (q = 0u; q < nq; ++q) {
        a[q] = add ? _mm_loadu_pd(y + j + 2u * q) : _mm_setzero_pd();
    }
    for (k = 0u; k < nt; ++k) {
        const __m128d gk = _mm_set1_pd(g[k]);
        const double *p = b[k] + j;
        for (q = 0u; q < nq; ++q) {
            a[q] = _mm_add_pd(a[q], _mm_mul_pd(gk, _mm_loadu_pd(p + 2u * q)));
        }
    }
    for (q = 0u; q < nq; ++q) {
        _mm_storeu_pd(y + j + 2u * q, a[q]);
    }
}

INLINE void strip_ps(float *y, const float *const *b, const float *g, uint32_t nt, size_t j,
                     uint32_t nq, int add)
{
    __m128 a[8];
    uint32_t k, q;
    for (q = 0u; q < nq; ++q) {
        a[q] = add ? _mm_loadu_ps(y + j + 4u * q) : _mm_setzero_ps();
    }
    for (k = 0u; k < nt; ++k) {
        const __m128 gk = _mm_set1_ps(g[k]);
        const float *p = b[k] + j;
        for (q = 0u; q < nq; ++q) {
            a[q] = _mm_add_ps(a[q], _mm_mul_ps(gk, _mm_loadu_ps(p + 4u * q)));
        }
    }
    for (q = 0u; q < nq; ++q) {
        _mm_storeu_ps(y + j + 4u * q, a[q]);
    }
}

void ishape_internal_sse2_strips_f64(double *y, const double *const *b, const double *g,
                                     uint32_t nt, size_t m, int add, const double *ax, double *ay,
                                     size_t an)
{
    size_t j = 0u;
    for (; j + 16u <= m; j += 16u) {
        ahead(ax, ay, j, an, 16u, sizeof *y);
        strip_pd(y, b, g, nt, j, 8u, add);
    }
    if (j + 8u <= m) {
        strip_pd(y, b, g, nt, j, 4u, add);
        j += 8u;
    }
    if (j + 4u <= m) {
        strip_pd(y, b, g, nt, j, 2u, add);
        j += 4u;
    }
    if (j + 2u <= m) {
        strip_pd(y, b, g, nt, j, 1u, add);
        j += 2u;
    }
    tail_f64(y, b, g, nt, j, m, add);
}

void ishape_internal_sse2_strips_f32(float *y, const float *const *b, const float *g,
                                     uint32_t nt, size_t m, int add, const float *ax, float *ay,
                                     size_t an)
{
    size_t j = 0u;
    for (; j + 32u <= m; j += 32u) {
        ahead(ax, ay, j, an, 32u, sizeof *y);
        strip_ps(y, b, g, nt, j, 8u, add);
    }
    if (j + 16u <= m) {
        strip_ps(y, b, g, nt, j, 4u, add);
        j += 16u;
    }
    if (j + 8u <= m) {
        strip_ps(y, b, g, nt, j, 2u, add);
        j += 8u;
    }
    if (j + 4u <= m) {
        strip_ps(y, b, g, nt, j, 1u, add);
        j += 4u;
    }
    tail_f32(y, b, g, nt, j, m, add);
}

#if ISHAPE_HAVE_AVX2
#include <immintrin.h>

#define AVX2 __attribute__((target("avx2")))

INLINE AVX2 void strip_pd4(double *y, const double *const *b, const double *g, uint32_t nt,
                           size_t j, uint32_t nq, int add)
{
    __m256d a[8];
    uint32_t k, q;
    for (q = 0u; q < nq; ++q) {
        a[q] = add ? _mm256_loadu_pd(y + j + 4u * q) : _mm256_setzero_pd();
    }
    for (k = 0u; k < nt; ++k) {
        const __m256d gk = _mm256_set1_pd(g[k]);
        const double *p = b[k] + j;
        for (q = 0u; q < nq; ++q) {
            a[q] = _mm256_add_pd(a[q], _mm256_mul_pd(gk, _mm256_loadu_pd(p + 4u * q)));
        }
    }
    for (q = 0u; q < nq; ++q) {
        _mm256_storeu_pd(y + j + 4u * q, a[q]);
    }
}

INLINE AVX2 void strip_ps8(float *y, const float *const *b, const float *g, uint32_t nt,
                           size_t j, uint32_t nq, int add)
{
    __m256 a[8];
    uint32_t k, q;
    for (q = 0u; q < nq; ++q) {
        a[q] = add ? _mm256_loadu_ps(y + j + 8u * q) : _mm256_setzero_ps();
    }
    for (k = 0u; k < nt; ++k) {
        const __m256 gk = _mm256_set1_ps(g[k]);
        const float *p = b[k] + j;
        for (q = 0u; q < nq; ++q) {
            a[q] = _mm256_add_ps(a[q], _mm256_mul_ps(gk, _mm256_loadu_ps(p + 8u * q)));
        }
    }
    for (q = 0u; q < nq; ++q) {
        _mm256_storeu_ps(y + j + 8u * q, a[q]);
    }
}

AVX2 void ishape_internal_avx2_strips_f64(double *y, const double *const *b, const double *g,
                                          uint32_t nt, size_t m, int add,
                                          const double *ax, double *ay, size_t an)
{
    size_t j = 0u;
    for (; j + 32u <= m; j += 32u) {
        ahead(ax, ay, j, an, 32u, sizeof *y);
        strip_pd4(y, b, g, nt, j, 8u, add);
    }
    if (j + 16u <= m) {
        strip_pd4(y, b, g, nt, j, 4u, add);
        j += 16u;
    }
    if (j + 8u <= m) {
        strip_pd4(y, b, g, nt, j, 2u, add);
        j += 8u;
    }
    if (j + 4u <= m) {
        strip_pd4(y, b, g, nt, j, 1u, add);
        j += 4u;
    }
    tail_f64(y, b, g, nt, j, m, add);
}

AVX2 void ishape_internal_avx2_strips_f32(float *y, const float *const *b, const float *g,
                                          uint32_t nt, size_t m, int add,
                                          const float *ax, float *ay, size_t an)
{
    size_t j = 0u;
    for (; j + 64u <= m; j += 64u) {
        ahead(ax, ay, j, an, 64u, sizeof *y);
        strip_ps8(y, b, g, nt, j, 8u, add);
    }
    if (j + 32u <= m) {
        strip_ps8(y, b, g, nt, j, 4u, add);
        j += 32u;
    }
    if (j + 16u <= m) {
        strip_ps8(y, b, g, nt, j, 2u, add);
        j += 16u;
    }
    if (j + 8u <= m) {
        strip_ps8(y, b, g, nt, j, 1u, add);
        j += 8u;
    }
    if (j + 4u <= m) {
        strip_ps(y, b, g, nt, j, 1u, add);
        j += 4u;
    }
    tail_f32(y, b, g, nt, j, m, add);
}
#endif
#else
/* ISO C needs a declaration in every translation unit. */
typedef int ishape_no_simd_strips;
#endif
