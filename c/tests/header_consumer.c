/*
 * Uses four headers written by `inputshaping export --format c-header` (DG: a digital shaper,
 * SO: an SOS cascade, TB: a schedule table of ZVD cells, TI: one of Chebyshev II cells), in
 * float64 and float32. Compiled as C99 (gcc -std=c99 -pedantic) and as
 * C++11 (g++ -std=c++11 -pedantic) by `make test-c-header`: the exported literals must be valid
 * in both. Exit 0 when every shaper and table passes a constant command through at its DC
 * gain, the tables while their scheduling input sweeps every cell and beyond.
 */
#include <stdio.h>

#include "ishape.h"
#include "dg.h"
#include "so.h"
#include "tb.h"
#include "ti.h"

static int tables(void)
{
    static const uint32_t offsets[TB_N_CELLS + 1] = TB_OFFSETS;
    static const uint32_t delays[TB_N_TAPS] = TB_DELAYS;
    static const double g64[TB_N_TAPS] = TB_GAINS_F64;
    static const float g32[TB_N_TAPS] = TB_GAINS_F32;
    static const double e64[TB_N_CELLS + 1] = TB_BOUNDS_F64;
    static const float e32[TB_N_CELLS + 1] = TB_BOUNDS_F32;
    static double b64[TB_BUFFER_LEN];
    static float b32[TB_BUFFER_LEN];
    static const double s64[6 * TI_N_SECTIONS * TI_N_CELLS] = TI_SOS_F64;
    static const float s32[6 * TI_N_SECTIONS * TI_N_CELLS] = TI_SOS_F32;
    static const double f64[TI_N_CELLS + 1] = TI_BOUNDS_F64;
    static const float f32[TI_N_CELLS + 1] = TI_BOUNDS_F32;
    static double z64[TI_STATE_LEN];
    static float z32[TI_STATE_LEN];
    ishape_sched_f64 t64;
    ishape_sched_f32 t32;
    ishape_sched_sos_f64 i64;
    ishape_sched_sos_f32 i32;
    unsigned i;
    double y = 0.0, w = 0.0;
    float y2 = 0.0f, w2 = 0.0f;
    if (ishape_sched_init_f64(&t64, offsets, delays, g64, e64, TB_N_CELLS, ISHAPE_SCHED_STEADY,
                              1e-9, b64, TB_BUFFER_LEN) != ISHAPE_OK ||
        ishape_sched_init_f32(&t32, offsets, delays, g32, e32, TB_N_CELLS,
                              ISHAPE_SCHED_IMMEDIATE, 0.0f, b32, TB_BUFFER_LEN) != ISHAPE_OK ||
        ishape_sched_sos_init_f64(&i64, s64, TI_N_SECTIONS, f64, TI_N_CELLS, z64) != ISHAPE_OK ||
        ishape_sched_sos_init_f32(&i32, s32, TI_N_SECTIONS, f32, TI_N_CELLS, z32) != ISHAPE_OK) {
        puts("init refused an exported table");
        return 1;
    }
    for (i = 0u; i < 20000u; ++i) {
        /* the variable sweeps from below the range to above it */
        const double v = 0.3 + 0.8 * (double)i / 20000.0;
        y = ishape_sched_step_f64(&t64, 1.0, v);
        y2 = ishape_sched_step_f32(&t32, 1.0f, (float)v);
        w = ishape_sched_sos_step_f64(&i64, 1.0, v);
        w2 = ishape_sched_sos_step_f32(&i32, 1.0f, (float)v);
    }
    if (!(y > 0.999999 && y < 1.000001 && y2 > 0.999f && y2 < 1.001f && w > 0.99 &&
          w < 1.01 && w2 > 0.99f && w2 < 1.01f)) {
        printf("unexpected table DC gains %g %g %g %g\n", y, (double)y2, w, (double)w2);
        return 1;
    }
    return 0;
}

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
    if (tables() != 0) {
        return 1;
    }
    puts("exported headers work");
    return 0;
}
