/* Private to the library: the SIMD kernels of the multi-channel SOS call (multi_sse2.c,
 * multi_avx2.c) and of the digital shaper (digital_simd.c), and the paths that choose them. */
#ifndef ISHAPE_MULTI_SIMD_H
#define ISHAPE_MULTI_SIMD_H

#include "ishape.h"

/* How the lanes are run. Every path gives the same bits (the lanes are independent channels,
 * each in step()'s order, without fused multiply-add); c/tests/test_sched.c checks that. */
typedef enum ishape_internal_path {
    ISHAPE_PATH_PORTABLE = 0, /* plain C, four lanes at a time */
    ISHAPE_PATH_SSE2 = 1,     /* four lanes per kernel, two sections per pass */
    ISHAPE_PATH_AVX2 = 2      /* eight lanes per kernel where there are eight, else four */
} ishape_internal_path;

/* ishape_sos_process_multi_* on the given path, or the best one below it this CPU runs. */
void ishape_internal_sos_multi_f64(ishape_sos_f64 *s, uint32_t channels, const double *x,
                                   double *y, size_t n, ishape_internal_path path);
void ishape_internal_sos_multi_f32(ishape_sos_f32 *s, uint32_t channels, const float *x,
                                   float *y, size_t n, ishape_internal_path path);
/* ishape_digital_process_* and ishape_digital_process_checked_* with the kernel of the given
 * path, or of the best one below it this CPU runs (the same bits on every path). */
void ishape_internal_digital_process_f64(ishape_digital_f64 *s, const double *x, double *y,
                                         size_t n, ishape_internal_path path);
void ishape_internal_digital_process_f32(ishape_digital_f32 *s, const float *x, float *y,
                                         size_t n, ishape_internal_path path);
ishape_status ishape_internal_digital_checked_f64(ishape_digital_f64 *s, const double *x,
                                                  double *y, size_t n, ishape_internal_path path);
ishape_status ishape_internal_digital_checked_f32(ishape_digital_f32 *s, const float *x,
                                                  float *y, size_t n, ishape_internal_path path);
/* The best path of this CPU (AVX2 found by cpuid at run time). */
ishape_internal_path ishape_internal_best_path(void);
/* The flush check point of an SOS cascade (sos_*.c): flush every section, count = 0. */
void ishape_internal_sos_flush_f64(ishape_sos_f64 *s);
void ishape_internal_sos_flush_f32(ishape_sos_f32 *s);
/* 1 when x [size: n] holds a NaN or an infinity (sos_*.c). */
int ishape_internal_nonfinite_f64(const double *x, size_t n);
int ishape_internal_nonfinite_f32(const float *x, size_t n);

/* SSE2 is part of every x86-64 target; elsewhere the portable lane code runs alone. */
#if defined(__SSE2__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 2)
#define ISHAPE_HAVE_SSE2 1
#else
#define ISHAPE_HAVE_SSE2 0
#endif
/* AVX2 kernels are compiled with a target attribute (GCC, clang) and chosen at run time. */
#if ISHAPE_HAVE_SSE2 && defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define ISHAPE_HAVE_AVX2 1
#else
#define ISHAPE_HAVE_AVX2 0
#endif

/*
 * Kernels: sections i and i + 1 (ns == 2) or section i alone (ns == 1) of the lanes s[0..W)
 * over c samples of a lane block, in[j * W + l] -> out[j * W + l] (in place allowed), with the
 * arithmetic of ishape_sos_step in the same order, lane by lane; W = 4 (sections4) or 8
 * (sections8). `ahead` rows of in and out follow the c (the caller's next pass; 0 when none):
 * the kernel prefetches them on the way. The lanes' flush check points are the caller's
 * (multi_f64.c).
 */
/* Rows a kernel prefetches ahead of the one it computes (4 KiB of float64 at eight lanes): a
 * long call streams x and y through memory, and the hardware prefetcher alone leaves the
 * recurrences waiting on misses. */
#define ISHAPE_AHEAD 64u
/* The `bytes` bytes at x for reading and at y for writing: the digital shaper's next pass. */
static inline void ishape_internal_prefetch(const void *x, void *y, size_t bytes)
{
#if defined(__GNUC__)
    size_t j;
    for (j = 0u; j < bytes; j += 64u) {
        __builtin_prefetch((const char *)x + j, 0, 3);
        __builtin_prefetch((char *)y + j, 1, 3);
    }
#else
    (void)x;
    (void)y;
    (void)bytes;
#endif
}
/* Rows row + ISHAPE_AHEAD of in and out (row_bytes each), when below rows. */
static inline void ishape_internal_ahead(const void *in, void *out, size_t row_bytes, size_t row,
                                         size_t rows)
{
#if defined(__GNUC__)
    if (row + ISHAPE_AHEAD < rows) {
        __builtin_prefetch((const char *)in + row_bytes * (row + ISHAPE_AHEAD), 0, 3);
        __builtin_prefetch((char *)out + row_bytes * (row + ISHAPE_AHEAD), 1, 3);
    }
#else
    (void)in;
    (void)out;
    (void)row_bytes;
    (void)row;
    (void)rows;
#endif
}
/*
 * Digital shaper kernels (digital_simd.c): y[j] = (add ? y[j] : 0) + the sum over k < nt, in
 * tap order, of g[k] * b[k][j], for j < m (y not overlapping any b[k]). On the way they
 * prefetch ax[0..an) for reading and ay[0..an) for writing, strip by strip (the next pass's
 * inputs and outputs; an = 0: none).
 */
typedef void (*ishape_internal_strips_f64)(double *y, const double *const *b, const double *g,
                                           uint32_t nt, size_t m, int add, const double *ax,
                                           double *ay, size_t an);
typedef void (*ishape_internal_strips_f32)(float *y, const float *const *b, const float *g,
                                           uint32_t nt, size_t m, int add, const float *ax,
                                           float *ay, size_t an);
#if ISHAPE_HAVE_SSE2
void ishape_internal_sse2_strips_f64(double *y, const double *const *b, const double *g,
                                     uint32_t nt, size_t m, int add, const double *ax, double *ay,
                                     size_t an);
void ishape_internal_sse2_strips_f32(float *y, const float *const *b, const float *g,
                                     uint32_t nt, size_t m, int add, const float *ax, float *ay,
                                     size_t an);
#endif
#if ISHAPE_HAVE_AVX2
void ishape_internal_avx2_strips_f64(double *y, const double *const *b, const double *g,
                                     uint32_t nt, size_t m, int add, const double *ax, double *ay,
                                     size_t an);
void ishape_internal_avx2_strips_f32(float *y, const float *const *b, const float *g,
                                     uint32_t nt, size_t m, int add, const float *ax, float *ay,
                                     size_t an);
#endif

#if ISHAPE_HAVE_SSE2
void ishape_internal_sse2_sections4_f64(ishape_sos_f64 *s, uint32_t i, uint32_t ns,
                                        const double *in, double *out, size_t c, size_t ahead);
void ishape_internal_sse2_sections4_f32(ishape_sos_f32 *s, uint32_t i, uint32_t ns,
                                        const float *in, float *out, size_t c, size_t ahead);
#endif
#if ISHAPE_HAVE_AVX2
int ishape_internal_has_avx2(void);
void ishape_internal_avx2_sections4_f64(ishape_sos_f64 *s, uint32_t i, uint32_t ns,
                                        const double *in, double *out, size_t c, size_t ahead);
void ishape_internal_avx2_sections4_f32(ishape_sos_f32 *s, uint32_t i, uint32_t ns,
                                        const float *in, float *out, size_t c, size_t ahead);
void ishape_internal_avx2_sections8_f64(ishape_sos_f64 *s, uint32_t i, uint32_t ns,
                                        const double *in, double *out, size_t c, size_t ahead);
void ishape_internal_avx2_sections8_f32(ishape_sos_f32 *s, uint32_t i, uint32_t ns,
                                        const float *in, float *out, size_t c, size_t ahead);
#endif

#endif /* ISHAPE_MULTI_SIMD_H */
