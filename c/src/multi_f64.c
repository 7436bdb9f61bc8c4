/* Several interleaved channels in one call, double precision. multi_f32.c is the same in float. */
#include <float.h>
#include <stddef.h>

#include "ishape.h"
#include "multi_simd.h"

/* Channels run in lockstep: four independent recurrences per section fill the pipeline and,
 * with -O3, the SIMD lanes. */
#define LANES 4u
/* Samples per pass, so a lane block stays small on a microcontroller's stack (2 KiB). */
#define MBLOCK 64u
#define DBLOCK 1024u

static double mag(double v)
{
    return v < 0.0 ? -v : v;
}

/* Section i of the lanes s[0..m) over a lane block in[j * LANES + l], j < c, into out (which
 * may be in), as
 * ishape_sos_step does it, with the subnormal flush of sos_f64.c; lanes at or above m are
 * padding (zero input and state). The flush test starts with |z0| < DBL_MIN, false for almost
 * every sample, so its branch is predicted and stays off the recurrences' critical path. */
static void lane_section(ishape_sos_f64 *s, uint32_t m, uint32_t i, const double *in,
                         double *out, size_t c)
{
    double b0[LANES], b1[LANES], b2[LANES], a1[LANES], a2[LANES], z0[LANES], z1[LANES];
    uint32_t l;
    size_t j;
#if ISHAPE_HAVE_SSE2
    if (m == LANES) {
        ishape_internal_sse2_section_f64(s, i, in, out, c);
        return;
    }
#endif
    for (l = 0u; l < LANES; ++l) {
        const double *k = s[l < m ? l : 0u].sos + 6u * i;
        b0[l] = k[0];
        b1[l] = k[1];
        b2[l] = k[2];
        a1[l] = k[4];
        a2[l] = k[5];
        z0[l] = l < m ? s[l].state[2u * i] : 0.0;
        z1[l] = l < m ? s[l].state[2u * i + 1u] : 0.0;
    }
    for (j = 0u; j < c; ++j) {
        const double *u = in + j * LANES;
        double *w = out + j * LANES;
        for (l = 0u; l < LANES; ++l) {
            const double x = u[l];
            const double t = b0[l] * x + z0[l];
            z0[l] = b1[l] * x - a1[l] * t + z1[l];
            z1[l] = b2[l] * x - a2[l] * t;
            if (mag(z0[l]) < DBL_MIN && mag(z1[l]) < DBL_MIN && (z0[l] != 0.0 || z1[l] != 0.0)) {
                z0[l] = 0.0;
                z1[l] = 0.0;
            }
            w[l] = t;
        }
    }
    for (l = 0u; l < m; ++l) {
        s[l].state[2u * i] = z0[l];
        s[l].state[2u * i + 1u] = z1[l];
    }
}

static void lanes(ishape_sos_f64 *s, uint32_t m, uint32_t stride, const double *x, double *y,
                  size_t n)
{
    double buf[MBLOCK * LANES];
    const uint32_t n_sections = s[0].n_sections;
    uint32_t i;
    if (m == LANES && stride == LANES) {
        /* exactly four channels: the interleaved arrays are lane blocks already, run in
         * passes of DBLOCK samples (32 KiB in float64) that stay in the cache from section to section */
        while (n > 0u) {
            const size_t c = n < DBLOCK ? n : DBLOCK;
            lane_section(s, m, 0u, x, y, c);
            for (i = 1u; i < n_sections; ++i) {
                lane_section(s, m, i, y, y, c);
            }
            x += c * LANES;
            y += c * LANES;
            n -= c;
        }
        return;
    }
    while (n > 0u) {
        const size_t c = n < MBLOCK ? n : MBLOCK;
        size_t j;
        uint32_t l;
        for (j = 0u; j < c; ++j) {
            for (l = 0u; l < LANES; ++l) {
                buf[j * LANES + l] = l < m ? x[j * stride + l] : 0.0;
            }
        }
        for (i = 0u; i < n_sections; ++i) {
            lane_section(s, m, i, buf, buf, c);
        }
        for (j = 0u; j < c; ++j) {
            for (l = 0u; l < m; ++l) {
                y[j * stride + l] = buf[j * LANES + l];
            }
        }
        x += c * stride;
        y += c * stride;
        n -= c;
    }
}

void ishape_sos_process_multi_f64(ishape_sos_f64 *s, uint32_t channels, const double *x,
                                  double *y, size_t n)
{
    uint32_t first;
    if (s == NULL || x == NULL || y == NULL || channels == 0u) {
        return;
    }
    for (first = 0u; first < channels; first += LANES) {
        const uint32_t m = channels - first < LANES ? channels - first : LANES;
        uint32_t l, same = s[first].n_sections > 0u;
        for (l = 1u; l < m; ++l) {
            same = same && s[first + l].n_sections == s[first].n_sections;
        }
        if (same) {
            lanes(s + first, m, channels, x + first, y + first, n);
            continue;
        }
        for (l = 0u; l < m; ++l) {
            size_t j;
            for (j = 0u; j < n; ++j) {
                const size_t at = j * channels + first + l;
                y[at] = ishape_sos_step_f64(s + first + l, x[at]);
            }
        }
    }
}

void ishape_digital_process_multi_f64(ishape_digital_f64 *s, uint32_t channels,
                                      const double *x, double *y, size_t n)
{
    uint32_t c;
    if (s == NULL || x == NULL || y == NULL) {
        return;
    }
    for (c = 0u; c < channels; ++c) {
        size_t j;
        for (j = 0u; j < n; ++j) {
            y[j * channels + c] = ishape_digital_step_f64(s + c, x[j * channels + c]);
        }
    }
}
