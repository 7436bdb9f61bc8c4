"""Generate the C source of the cffi binding of the ishape C library (API mode).

Run by the CMake build (``python _cffi_build.py OUT.c``); the declarations below are a subset of
``c/include/ishape.h``, and the generated source includes that header, so the C compiler checks
every declaration against the real one. The structs are opaque to Python (``...;``): their
layout comes from the header. The extension also carries the Python-only compiled kernels of
``_kernels/`` (the batch crane integrator, ``_kernels/crane_rk4.h``), which are not part of the
C library.
"""

from __future__ import annotations

import sys

import cffi

CDEF = """
typedef enum {
    ISHAPE_OK = 0, ISHAPE_ERR_NULL = -1, ISHAPE_ERR_COUNT = -2, ISHAPE_ERR_DELAYS = -3,
    ISHAPE_ERR_NONFINITE = -4, ISHAPE_ERR_BUFFER = -5, ISHAPE_ERR_A0 = -6, ISHAPE_ERR_STEADY = -7,
    ISHAPE_ERR_UNSTABLE = -8, ISHAPE_ERR_OVERFLOW = -9, ISHAPE_ERR_BOUNDS = -10,
    ISHAPE_ERR_RANGE = -11
} ishape_status;
typedef enum { ISHAPE_SCHED_STEADY = 0, ISHAPE_SCHED_IMMEDIATE = 1 } ishape_sched_policy;
#define ISHAPE_MAX_TAPS ...
#define ISHAPE_MAX_SECTIONS ...
#define ISHAPE_MAX_DELAY ...
#define ISHAPE_MAX_CELLS ...

typedef struct { ...; } ishape_digital_f64;
typedef struct { ...; } ishape_digital_f32;
typedef struct { ...; } ishape_sos_f64;
typedef struct { ...; } ishape_sos_f32;
typedef struct { ...; } ishape_sched_f64;
typedef struct { ...; } ishape_sched_f32;
typedef struct { ...; } ishape_sched_sos_f64;
typedef struct { ...; } ishape_sched_sos_f32;
typedef struct { ...; } ishape_tv_f64;
typedef struct { ...; } ishape_tv_f32;

ishape_status ishape_digital_init_f64(ishape_digital_f64 *s, const uint32_t *delays,
    const double *gains, uint32_t n_taps, double *buffer, uint32_t buffer_len);
ishape_status ishape_digital_init_f32(ishape_digital_f32 *s, const uint32_t *delays,
    const float *gains, uint32_t n_taps, float *buffer, uint32_t buffer_len);
ishape_status ishape_digital_reset_f64(ishape_digital_f64 *s, double x0);
ishape_status ishape_digital_reset_f32(ishape_digital_f32 *s, float x0);
double ishape_digital_step_f64(ishape_digital_f64 *s, double x);
float ishape_digital_step_f32(ishape_digital_f32 *s, float x);
void ishape_digital_process_f64(ishape_digital_f64 *s, const double *x, double *y, size_t n);
void ishape_digital_process_f32(ishape_digital_f32 *s, const float *x, float *y, size_t n);
ishape_status ishape_digital_process_checked_f64(ishape_digital_f64 *s, const double *x,
    double *y, size_t n);
ishape_status ishape_digital_process_checked_f32(ishape_digital_f32 *s, const float *x,
    float *y, size_t n);

ishape_status ishape_sos_init_f64(ishape_sos_f64 *s, const double *sos, uint32_t n_sections,
    double *state);
ishape_status ishape_sos_init_f32(ishape_sos_f32 *s, const float *sos, uint32_t n_sections,
    float *state);
ishape_status ishape_sos_init_unstable_f64(ishape_sos_f64 *s, const double *sos,
    uint32_t n_sections, double *state);
ishape_status ishape_sos_init_unstable_f32(ishape_sos_f32 *s, const float *sos,
    uint32_t n_sections, float *state);
ishape_status ishape_sos_reset_f64(ishape_sos_f64 *s, double x0);
ishape_status ishape_sos_reset_f32(ishape_sos_f32 *s, float x0);
double ishape_sos_step_f64(ishape_sos_f64 *s, double x);
float ishape_sos_step_f32(ishape_sos_f32 *s, float x);
void ishape_sos_process_f64(ishape_sos_f64 *s, const double *x, double *y, size_t n);
void ishape_sos_process_f32(ishape_sos_f32 *s, const float *x, float *y, size_t n);
ishape_status ishape_sos_process_checked_f64(ishape_sos_f64 *s, const double *x, double *y,
    size_t n);
ishape_status ishape_sos_process_checked_f32(ishape_sos_f32 *s, const float *x, float *y,
    size_t n);

void ishape_sos_process_multi_f64(ishape_sos_f64 *s, uint32_t channels, const double *x,
    double *y, size_t n);
void ishape_digital_process_multi_f64(ishape_digital_f64 *s, uint32_t channels,
    const double *x, double *y, size_t n);
ishape_status ishape_sched_init_f64(ishape_sched_f64 *s, const uint32_t *offsets,
    const uint32_t *delays, const double *gains, const double *bounds, uint32_t n_cells,
    ishape_sched_policy policy, double tol, double *buffer, uint32_t buffer_len);
ishape_status ishape_sched_reset_f64(ishape_sched_f64 *s, double x0);
double ishape_sched_step_f64(ishape_sched_f64 *s, double x, double v);
ishape_status ishape_sched_process_f64(ishape_sched_f64 *s, const double *x, const double *v,
    double *y, size_t n);
ishape_status ishape_sched_sos_init_f64(ishape_sched_sos_f64 *s, const double *sos,
    uint32_t n_sections, const double *bounds, uint32_t n_cells, double *state);
ishape_status ishape_sched_sos_reset_f64(ishape_sched_sos_f64 *s, double x0, double v0);
double ishape_sched_sos_step_f64(ishape_sched_sos_f64 *s, double x, double v);
ishape_status ishape_sched_sos_process_f64(ishape_sched_sos_f64 *s, const double *x,
    const double *v, double *y, size_t n);
ishape_status ishape_tv_init_f64(ishape_tv_f64 *s, const double *amplitudes, uint32_t n_taps,
    double *buffer, uint32_t buffer_len);
ishape_status ishape_tv_reset_f64(ishape_tv_f64 *s, double x0);
double ishape_tv_step_f64(ishape_tv_f64 *s, double x, const double *delays);
ishape_status ishape_tv_process_f64(ishape_tv_f64 *s, const double *x, const double *delays,
    double *y, size_t n);
void ishape_sos_process_multi_f32(ishape_sos_f32 *s, uint32_t channels, const float *x,
    float *y, size_t n);
void ishape_digital_process_multi_f32(ishape_digital_f32 *s, uint32_t channels,
    const float *x, float *y, size_t n);
ishape_status ishape_sched_init_f32(ishape_sched_f32 *s, const uint32_t *offsets,
    const uint32_t *delays, const float *gains, const float *bounds, uint32_t n_cells,
    ishape_sched_policy policy, float tol, float *buffer, uint32_t buffer_len);
ishape_status ishape_sched_reset_f32(ishape_sched_f32 *s, float x0);
float ishape_sched_step_f32(ishape_sched_f32 *s, float x, float v);
ishape_status ishape_sched_process_f32(ishape_sched_f32 *s, const float *x, const float *v,
    float *y, size_t n);
ishape_status ishape_sched_sos_init_f32(ishape_sched_sos_f32 *s, const float *sos,
    uint32_t n_sections, const float *bounds, uint32_t n_cells, float *state);
ishape_status ishape_sched_sos_reset_f32(ishape_sched_sos_f32 *s, float x0, float v0);
float ishape_sched_sos_step_f32(ishape_sched_sos_f32 *s, float x, float v);
ishape_status ishape_sched_sos_process_f32(ishape_sched_sos_f32 *s, const float *x,
    const float *v, float *y, size_t n);
ishape_status ishape_tv_init_f32(ishape_tv_f32 *s, const float *amplitudes, uint32_t n_taps,
    float *buffer, uint32_t buffer_len);
ishape_status ishape_tv_reset_f32(ishape_tv_f32 *s, float x0);
float ishape_tv_step_f32(ishape_tv_f32 *s, float x, const float *delays);
ishape_status ishape_tv_process_f32(ishape_tv_f32 *s, const float *x, const float *delays,
    float *y, size_t n);

void crane_rk4_kinematic(double *out, const double *vel, const double *y0, size_t n,
    size_t nb, double fs, unsigned substeps, int linear, int hoisting, const double *g,
    const double *rope);
void crane_rk4_double(double *out, const double *acc, size_t n, size_t nb, double fs,
    unsigned substeps, int hoisting, const double *par, const double *rope);
void crane_rk4_force(double *out, const double *pos, const double *vel, const double *acc,
    size_t n, size_t nb, double fs, unsigned substeps, int hoisting, const double *par,
    const double *gains, const double *rope);
"""

MODULE = "inputshaping._ishape_c"


def builder() -> cffi.FFI:
    """The cffi builder of ``inputshaping._ishape_c``."""
    ffi = cffi.FFI()
    ffi.cdef(CDEF)
    ffi.set_source(MODULE, '#include "ishape.h"\n#include "crane_rk4.h"')
    return ffi


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: _cffi_build.py OUTPUT.c")
    builder().emit_c_code(sys.argv[1])
