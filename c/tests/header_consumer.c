/*
 * Uses two headers written by `inputshaping export --format c-header` (DG: a digital shaper,
 * SO: an SOS cascade), in float64 and float32. Compiled as C99 (gcc -std=c99 -pedantic) and as
 * C++11 (g++ -std=c++11 -pedantic) by `make test-c-header`: the exported literals must be valid
 * in both. Exit 0 when both shapers pass a constant command through at their DC gain.
 */
#include <stdio.h>

#include "ishape.h"
#include "dg.h"
#include "so.h"

int main(void)
{
    static const uint32_t delays[DG_N_TAPS] = DG_DELAYS;
    static const double g64[DG_N_TAPS] = DG_GAINS_F64;
    static const float g32[DG_N_TAPS] = DG_GAINS_F32;
    static double b64[DG_BUFFER_LEN];
    static float b32[DG_BUFFER_LEN];
    static const double c64[6 * SO_N_SECTIONS] = SO_SOS_F64;
    static const float c32[6 * SO_N_SECTIONS] = SO_SOS_F32;
    static double z64[SO_STATE_LEN];
    static float z32[SO_STATE_LEN];
    ishape_digital_f64 d64;
    ishape_digital_f32 d32;
    ishape_sos_f64 s64;
    ishape_sos_f32 s32;
    double y64 = 0.0, w64 = 0.0;
    float y32 = 0.0f, w32 = 0.0f;
    unsigned i;
    if (ishape_digital_init_f64(&d64, delays, g64, DG_N_TAPS, b64, DG_BUFFER_LEN) != ISHAPE_OK ||
        ishape_digital_init_f32(&d32, delays, g32, DG_N_TAPS, b32, DG_BUFFER_LEN) != ISHAPE_OK ||
        ishape_sos_init_f64(&s64, c64, SO_N_SECTIONS, z64) != ISHAPE_OK ||
        ishape_sos_init_f32(&s32, c32, SO_N_SECTIONS, z32) != ISHAPE_OK) {
        puts("init refused an exported shaper");
        return 1;
    }
    for (i = 0u; i < 20000u; ++i) {
        y64 = ishape_digital_step_f64(&d64, 1.0);
        y32 = ishape_digital_step_f32(&d32, 1.0f);
        w64 = ishape_sos_step_f64(&s64, 1.0);
        w32 = ishape_sos_step_f32(&s32, 1.0f);
    }
    if (!(y64 > 0.999999 && y64 < 1.000001 && y32 > 0.999f && y32 < 1.001f &&
          w64 > 0.99 && w64 < 1.01 && w32 > 0.99f && w32 < 1.01f)) {
        printf("unexpected DC gains %g %g %g %g\n", y64, (double)y32, w64, (double)w32);
        return 1;
    }
    puts("exported headers work");
    return 0;
}
