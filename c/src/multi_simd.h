/* Private to the library: the SSE2 kernels of the multi-channel SOS call (multi_sse2.c). */
#ifndef ISHAPE_MULTI_SIMD_H
#define ISHAPE_MULTI_SIMD_H

#include "ishape.h"

/* SSE2 is part of every x86-64 target; elsewhere the portable lane code runs alone. */
#if defined(__SSE2__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 2)
#define ISHAPE_HAVE_SSE2 1
/* Section i of the four lanes s[0..4) over c samples of a lane block, in[j * 4 + l] -> out
 * (in place allowed): the arithmetic of ishape_sos_step in the same order, lane by lane, with
 * its subnormal flush, two (double) or four (float) lanes per instruction. */
void ishape_internal_sse2_section_f64(ishape_sos_f64 *s, uint32_t i, const double *in,
                                      double *out, size_t c);
void ishape_internal_sse2_section_f32(ishape_sos_f32 *s, uint32_t i, const float *in,
                                      float *out, size_t c);
#else
#define ISHAPE_HAVE_SSE2 0
#endif

#endif /* ISHAPE_MULTI_SIMD_H */
