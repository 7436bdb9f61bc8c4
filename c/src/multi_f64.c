/* Several interleaved channels in one call, double precision. multi_f32.c is the same in float. */
#include <stddef.h>

#include "ishape.h"
#include "multi_simd.h"

/* Channels run in lockstep in groups of four lanes (eight on the AVX2 path where there are
 * eight): their independent recurrences fill the pipeline and the SIMD lanes. */
#define LANES 4u
#if ISHAPE_HAVE_AVX2
#define WMAX 8u
#else
#define WMAX 4u
#endif
/* Samples per pass of a copied lane block, so it stays small on a microcontroller's stack
 * (1 KiB of float32 at four lanes); a group whose arrays are lane blocks already (exactly four
 * or eight channels) runs on them in passes of DBLOCK samples, which stay in the cache. */
#define MBLOCK 64u
#define DBLOCK 512u

typedef void (*kernel_fn)(ishape_sos_f64 *s, uint32_t i, uint32_t ns, const double *in,
                          double *out, size_t c, size_t ahead);

/* Section i of the lanes s[0..m) over a lane block in[j * LANES + l], j < c, into out (which
 * may be in), as ishape_sos_step does it; lanes at or above m are padding (zero input and
 * state). The portable path, and the one for a group of fewer than four channels. */
static void lane_section(ishape_sos_f64 *s, uint32_t m, uint32_t i, const double *in,
                         double *out, size_t c)
{
    double b0[LANES], b1[LANES], b2[LANES], a1[LANES], a2[LANES], z0[LANES], z1[LANES];
    uint32_t l;
    size_t j;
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
            w[l] = t;
        }
    }
    for (l = 0u; l < m; ++l) {
        s[l].state[2u * i] = z0[l];
        s[l].state[2u * i + 1u] = z1[l];
    }
}

/* The lanes run in lockstep only with the same section count and flush count. */
static int same(const ishape_sos_f64 *s, uint32_t m)
{
    uint32_t l;
    if (s[0].n_sections == 0u || s[0].count >= ISHAPE_FLUSH_INTERVAL) {
        return 0;
    }
    for (l = 1u; l < m; ++l) {
        if (s[l].n_sections != s[0].n_sections || s[l].count != s[0].count) {
            return 0;
        }
    }
    return 1;
}

/* Lanes s[0..m) of one group, w lanes per kernel call (kernel NULL: the portable code); each
 * pass ends at the lanes' next flush check point at the latest. */
static void lanes(ishape_sos_f64 *s, uint32_t m, uint32_t w, kernel_fn kernel, uint32_t stride,
                  const double *x, double *y, size_t n)
{
    double buf[MBLOCK * WMAX];
    const uint32_t n_sections = s[0].n_sections;
    const int direct = m == w && stride == w;
    while (n > 0u) {
        const uint32_t count = s[0].count;
        size_t c = ISHAPE_FLUSH_INTERVAL - count, j;
        const double *in = direct ? x : buf;
        double *out = direct ? y : buf;
        uint32_t i, l;
        c = c < (direct ? DBLOCK : MBLOCK) ? c : (direct ? DBLOCK : MBLOCK);
        c = c < n ? c : n;
        for (j = 0u; !direct && j < c; ++j) {
            for (l = 0u; l < w; ++l) {
                buf[j * w + l] = l < m ? x[j * stride + l] : 0.0;
            }
        }
        for (i = 0u; i < n_sections; i += 2u) {
            const uint32_t ns = n_sections - i < 2u ? 1u : 2u;
            if (kernel != NULL) {
                /* a direct group's first pass reads x: the next pass's rows follow */
                kernel(s, i, ns, in, out, c, direct && i == 0u ? n - c : 0u);
            } else {
                lane_section(s, m, i, in, out, c);
                if (ns == 2u) {
                    lane_section(s, m, i + 1u, out, out, c);
                }
            }
            in = out;
        }
        for (j = 0u; !direct && j < c; ++j) {
            for (l = 0u; l < m; ++l) {
                y[j * stride + l] = buf[j * w + l];
            }
        }
        for (l = 0u; l < m; ++l) {
            s[l].count = count + (uint32_t)c;
            if (s[l].count == ISHAPE_FLUSH_INTERVAL) {
                ishape_internal_sos_flush_f64(s + l);
            }
        }
        x += c * stride;
        y += c * stride;
        n -= c;
    }
}

/* The kernel for the group starting at s with `rest` channels left, and its width *w. */
static kernel_fn pick(const ishape_sos_f64 *s, uint32_t rest, ishape_internal_path path,
                      uint32_t *w)
{
    *w = LANES;
#if ISHAPE_HAVE_AVX2
    if (path == ISHAPE_PATH_AVX2) {
        if (rest >= 8u && same(s, 8u)) {
            *w = 8u;
            return ishape_internal_avx2_sections8_f64;
        }
        if (rest >= LANES) {
            return ishape_internal_avx2_sections4_f64;
        }
    }
#endif
#if ISHAPE_HAVE_SSE2
    if (path != ISHAPE_PATH_PORTABLE && rest >= LANES) {
        return ishape_internal_sse2_sections4_f64;
    }
#endif
    (void)s;
    (void)rest;
    (void)path;
    return NULL;
}

void ishape_internal_sos_multi_f64(ishape_sos_f64 *s, uint32_t channels, const double *x,
                                   double *y, size_t n, ishape_internal_path path)
{
    uint32_t first, m;
    if (s == NULL || x == NULL || y == NULL || channels == 0u) {
        return;
    }
    if (path > ishape_internal_best_path()) {
        path = ishape_internal_best_path();
    }
    for (first = 0u; first < channels; first += m) {
        uint32_t w, l;
        const kernel_fn kernel = pick(s + first, channels - first, path, &w);
        m = channels - first < w ? channels - first : w;
        if (same(s + first, m)) {
            lanes(s + first, m, w, kernel, channels, x + first, y + first, n);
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

void ishape_sos_process_multi_f64(ishape_sos_f64 *s, uint32_t channels, const double *x,
                                  double *y, size_t n)
{
    ishape_internal_sos_multi_f64(s, channels, x, y, n, ishape_internal_best_path());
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
