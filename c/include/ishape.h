/*
 * ishape.h - input shapers for real-time motion control, portable C99.
 *
 * Two filters, each in double (_f64) and single (_f32) precision:
 *
 *   ishape_digital_*  a digital impulse shaper: y[n] = sum_k gains[k] * x[n - delays[k]],
 *                     summed in tap order starting from zero, with a ring buffer of past inputs;
 *   ishape_sos_*      a cascade of second-order sections in direct form II transposed, with
 *                     scipy's coefficient layout and signs (rows b0 b1 b2 a0 a1 a2, a0 = 1,
 *                     y = b0 x + z0; z0 = b1 x - a1 y + z1; z1 = b2 x - a2 y) and the state laid
 *                     out like scipy.signal.sosfilt's zi ([section][2]).
 *
 * The library allocates nothing, prints nothing and has no globals: every function works only on
 * the memory it is given, so instances are reentrant and independent. Coefficient arrays are
 * read-only and may be shared by any number of instances (one per axis, say) and placed in ROM.
 *
 * Verbs, the same for both filters:
 *   init     check the parameters, store the pointers, clear the state; returns ISHAPE_OK or a
 *            negative ishape_status. After a failed init the instance passes its input through
 *            unchanged (step returns x, process copies x to y), so a firmware that ignores the
 *            status never reads through a bad pointer.
 *   reset    bumpless start at a command x0: the state becomes the steady state for a constant
 *            input x0 (the output starts at dc_gain * x0 instead of jumping from 0).
 *   step     one sample in, one sample out. With s == NULL it returns x.
 *   process  n samples; x and y may be the same array (in place); the result is identical,
 *            bit for bit, to calling step n times. With s, x or y NULL it does nothing.
 *   process_checked  process that reports non-finite values through a status (below).
 *
 * Non-finite input (NaN or infinity). step and process do not look at their input: a NaN that
 * enters a digital shaper's history, or an SOS state, makes every output that depends on it NaN
 * (for an SOS cascade: every later output) until reset. Firmware that cannot rule such input
 * out calls process_checked, which refuses a block holding a non-finite sample before it touches
 * the state (ISHAPE_ERR_NONFINITE: state and y unchanged, so the firmware can hold its last
 * output or reset), and returns ISHAPE_ERR_OVERFLOW when finite input made an output or the
 * state overflow to infinity or NaN (then reset before going on).
 *
 * Subnormal flush. With zero input an SOS state decays towards zero, but rounding in the
 * subnormal range (below DBL_MIN = 2.2e-308, FLT_MIN = 1.2e-38) can hold it at a few units of
 * the smallest subnormal forever, and subnormal arithmetic is 15-75x slower on many CPUs. So
 * after every ISHAPE_FLUSH_INTERVAL-th sample (1024; counted from init or reset and carried
 * across calls in the instance's `count`, so process stays equal to n calls of step), a section
 * whose state (z0, z1) is not zero but has |z0| < DBL_MIN and |z1| < DBL_MIN (FLT_MIN in _f32:
 * the smallest normal numbers) gets the state (+0, +0). Both entries at once: zeroing one alone
 * would inject an error of the threshold's size at every crossing and sustain a limit cycle just
 * above it. The check runs once per 1024 samples, outside the per-sample recurrence, so normal
 * input pays nothing for it; a state that decays into the subnormal range runs there for at most
 * ISHAPE_FLUSH_INTERVAL samples per section (well under a millisecond of work at any rate) and
 * is then exactly zero, so silence runs at the normal rate. Results equal
 * scipy.signal.sosfilt until a section's state falls that low (never on the shared test
 * vectors), and the Python reference (inputshaping.StreamShaper, backend "python") flushes the
 * same, bit for bit.
 *
 * Stability. init refuses a section whose poles are not strictly inside the unit circle
 * (ISHAPE_ERR_UNSTABLE; the test is |a2| < 1 and |a1| < 1 + a2 on the coefficients as stored);
 * ishape_sos_init_unstable_* accepts them, for a caller that wants an integrator or an
 * oscillator on purpose.
 *
 * Bit-exactness. The arithmetic follows the Python reference (inputshaping.DigitalShaper.shape
 * and scipy.signal.sosfilt) operation by operation. Compile with floating-point contraction off
 * (-ffp-contract=off, as the CMake build does) and without -ffast-math, on a target that
 * evaluates float and double in their own precision (FLT_EVAL_METHOD == 0), and the _f64 results
 * equal the reference bit for bit.
 *
 * Beyond these two, at the end of this header: several channels in one call (_process_multi),
 * tables of digital shapers and of SOS cascades switched by a scheduling input (ishape_sched_*),
 * and an impulse shaper with time-varying fractional delays (ishape_tv_*).
 *
 * Sizes and ranges are given in each comment as [size: n] and as inequalities.
 */
#ifndef ISHAPE_H
#define ISHAPE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ISHAPE_VERSION_MAJOR 0
#define ISHAPE_VERSION_MINOR 1

/* Samples between two subnormal flush check points of an SOS cascade (see above). */
#define ISHAPE_FLUSH_INTERVAL 1024u

/* Largest accepted tap count and section count (keeps every size product within 32 bits). */
#define ISHAPE_MAX_TAPS 65535u
#define ISHAPE_MAX_SECTIONS 65535u
/* Largest accepted delay in samples (inputshaping.DigitalShaper has the same limit). */
#define ISHAPE_MAX_DELAY 0x7FFFFFFEu

/*
 * Number of entries of a digital shaper's ring buffer for a longest delay max_delay and a block
 * of `block` samples per pass of process() (block >= 1). block = 1 is the minimum memory;
 * process() vectorizes across samples in passes of min(block, 512) samples when block >= 16,
 * and runs step() sample by sample below that. Example:
 *     static double buf[ISHAPE_DIGITAL_BUFFER_LEN(63u, 256u)];
 * The sizing macros compute in 64 bits (uint64_t), so they never wrap for arguments up to
 * 2^32 - 1 (an array too large for the target is then a compile-time error, not a tiny array);
 * a length above UINT32_MAX cannot be passed to init, which takes a uint32_t.
 */
#define ISHAPE_DIGITAL_BUFFER_LEN(max_delay, block) ((uint64_t)(max_delay) + (uint64_t)(block))
/* Number of state entries of an SOS cascade of n_sections sections. */
#define ISHAPE_SOS_STATE_LEN(n_sections) (2u * (uint64_t)(n_sections))
/* Number of coefficients of an SOS cascade of n_sections sections. */
#define ISHAPE_SOS_COEFF_LEN(n_sections) (6u * (uint64_t)(n_sections))

typedef enum ishape_status {
    ISHAPE_OK = 0,
    ISHAPE_ERR_NULL = -1,      /* a required pointer is NULL */
    ISHAPE_ERR_COUNT = -2,     /* n_taps or n_sections is 0 or above its ISHAPE_MAX_ limit */
    ISHAPE_ERR_DELAYS = -3,    /* delays not strictly increasing, or above ISHAPE_MAX_DELAY */
    ISHAPE_ERR_NONFINITE = -4, /* a gain, coefficient, x0 or steady state is NaN or infinite */
    ISHAPE_ERR_BUFFER = -5,    /* buffer_len <= the longest delay */
    ISHAPE_ERR_A0 = -6,        /* a section's a0 is not exactly 1 */
    ISHAPE_ERR_STEADY = -7,    /* reset(x0 != 0) with a section that has a pole at z = 1 */
    ISHAPE_ERR_UNSTABLE = -8,  /* a section has a pole on or outside the unit circle */
    ISHAPE_ERR_OVERFLOW = -9,  /* process_checked: an output or the state is not finite */
    ISHAPE_ERR_BOUNDS = -10,   /* table edges not finite and strictly increasing, or tol < 0 */
    ISHAPE_ERR_RANGE = -11     /* done, but a scheduling input or a delay was outside its range
                                  or NaN: clamped (see the scheduled and time-varying shapers) */
} ishape_status;

/* ---------------------------------------------------------------- digital impulse shaper */

/*
 * Digital shaper instance. Fill it with ishape_digital_init_*, or statically with
 * ISHAPE_DIGITAL_STATIC_INIT and a zeroed buffer (that is the state init leaves), in which case
 * the parameters are trusted as they are.
 */
typedef struct ishape_digital_f64 {
    const uint32_t *delays; /* [size: n_taps] strictly increasing, delays[n_taps-1] < buffer_len */
    const double *gains;    /* [size: n_taps] finite */
    double *buffer;         /* [size: buffer_len] past inputs, owned by the caller */
    uint32_t n_taps;        /* 0 < n_taps <= ISHAPE_MAX_TAPS; 0 after a failed init */
    uint32_t buffer_len;    /* buffer_len > delays[n_taps - 1] */
    uint32_t pos;           /* where the next input is written, 0 <= pos < buffer_len */
} ishape_digital_f64;

typedef struct ishape_digital_f32 {
    const uint32_t *delays; /* [size: n_taps] strictly increasing, delays[n_taps-1] < buffer_len */
    const float *gains;     /* [size: n_taps] finite */
    float *buffer;          /* [size: buffer_len] past inputs, owned by the caller */
    uint32_t n_taps;        /* 0 < n_taps <= ISHAPE_MAX_TAPS; 0 after a failed init */
    uint32_t buffer_len;    /* buffer_len > delays[n_taps - 1] */
    uint32_t pos;           /* where the next input is written, 0 <= pos < buffer_len */
} ishape_digital_f32;

/* Static initializer: ishape_digital_f64 s = ISHAPE_DIGITAL_STATIC_INIT(d, g, 16u, buf, len); */
#define ISHAPE_DIGITAL_STATIC_INIT(delays, gains, n_taps, buffer, buffer_len) \
    { (delays), (gains), (buffer), (n_taps), (buffer_len), 0u }

/*
 * Check the parameters, store them in *s and clear the history (reset to 0).
 *   s          instance, not NULL
 *   delays     [size: n_taps] strictly increasing, delays[n_taps - 1] <= ISHAPE_MAX_DELAY
 *   gains      [size: n_taps] finite
 *   n_taps     0 < n_taps <= ISHAPE_MAX_TAPS
 *   buffer     [size: buffer_len] caller-owned history
 *   buffer_len buffer_len > delays[n_taps - 1]; see ISHAPE_DIGITAL_BUFFER_LEN
 * Returns ISHAPE_OK, or ISHAPE_ERR_NULL, _COUNT, _DELAYS, _NONFINITE, _BUFFER.
 */
ishape_status ishape_digital_init_f64(ishape_digital_f64 *s, const uint32_t *delays,
                                      const double *gains, uint32_t n_taps, double *buffer,
                                      uint32_t buffer_len);
ishape_status ishape_digital_init_f32(ishape_digital_f32 *s, const uint32_t *delays,
                                      const float *gains, uint32_t n_taps, float *buffer,
                                      uint32_t buffer_len);

/*
 * Fill the history with x0 (finite), so the output starts at sum(gains) * x0.
 * Returns ISHAPE_OK, ISHAPE_ERR_NULL, or ISHAPE_ERR_NONFINITE (state left unchanged).
 */
ishape_status ishape_digital_reset_f64(ishape_digital_f64 *s, double x0);
ishape_status ishape_digital_reset_f32(ishape_digital_f32 *s, float x0);

/* One sample: store x, return sum_k gains[k] * x[n - delays[k]] (x itself when s is NULL). */
double ishape_digital_step_f64(ishape_digital_f64 *s, double x);
float ishape_digital_step_f32(ishape_digital_f32 *s, float x);

/*
 * n samples: x [size: n] in, y [size: n] out; y == x is allowed (other overlaps are not).
 * Equal, bit for bit, to n calls of step. Works in blocks of buffer_len - delays[n_taps - 1]
 * samples (see ISHAPE_DIGITAL_BUFFER_LEN): it moves the last delays[n_taps - 1] inputs to the
 * start of the buffer when a block would not fit after them (one memmove; a rotation of the
 * buffer when they wrap around its end, as after init, reset or step), so that every tap
 * reads contiguous memory. Only those inputs are ever read, so the buffer's other entries
 * (and pos) may differ from n calls of step; the outputs do not. Many outputs are summed side
 * by side, each in tap order: SSE2 on x86-64, AVX2 where cpuid finds it at run time (the
 * multi-channel SOS call's choice), portable C elsewhere, every path with the same bits; a
 * call of several passes prefetches each next pass's x and y while the current one computes.
 */
void ishape_digital_process_f64(ishape_digital_f64 *s, const double *x, double *y, size_t n);
void ishape_digital_process_f32(ishape_digital_f32 *s, const float *x, float *y, size_t n);

/*
 * process with checks. Returns ISHAPE_ERR_NULL (s, or x or y with n > 0, NULL; nothing done),
 * ISHAPE_ERR_COUNT (an instance whose init failed; x copied to y), ISHAPE_ERR_NONFINITE (a NaN
 * or infinite x[j]: nothing done, history and y unchanged), ISHAPE_ERR_OVERFLOW (done, but an
 * output overflowed to infinity; the history holds only finite inputs) or ISHAPE_OK.
 * A block of n <= buffer_len - delays[n_taps - 1] samples (the block the buffer was sized for)
 * is read once: the inputs are checked while they are copied into the buffer, and the outputs
 * computed after. A longer block is checked whole first, then processed (x read twice).
 */
ishape_status ishape_digital_process_checked_f64(ishape_digital_f64 *s, const double *x,
                                                 double *y, size_t n);
ishape_status ishape_digital_process_checked_f32(ishape_digital_f32 *s, const float *x,
                                                 float *y, size_t n);

/* ---------------------------------------------------------------- SOS cascade (DF2T) */

typedef struct ishape_sos_f64 {
    const double *sos; /* [size: 6 * n_sections] rows b0 b1 b2 a0 a1 a2, finite, a0 == 1 */
    double *state;     /* [size: 2 * n_sections] like scipy's zi: state[2 i], state[2 i + 1] */
    uint32_t n_sections; /* 0 < n_sections <= ISHAPE_MAX_SECTIONS; 0 after a failed init */
    uint32_t count;    /* samples since the last flush check, 0 <= count < ISHAPE_FLUSH_INTERVAL */
} ishape_sos_f64;

typedef struct ishape_sos_f32 {
    const float *sos;  /* [size: 6 * n_sections] rows b0 b1 b2 a0 a1 a2, finite, a0 == 1 */
    float *state;      /* [size: 2 * n_sections] like scipy's zi: state[2 i], state[2 i + 1] */
    uint32_t n_sections; /* 0 < n_sections <= ISHAPE_MAX_SECTIONS; 0 after a failed init */
    uint32_t count;    /* samples since the last flush check, 0 <= count < ISHAPE_FLUSH_INTERVAL */
} ishape_sos_f32;

/* Static initializer (zeroed state): ishape_sos_f64 s = ISHAPE_SOS_STATIC_INIT(sos, zi, 2u); */
#define ISHAPE_SOS_STATIC_INIT(sos, state, n_sections) { (sos), (state), (n_sections), 0u }

/*
 * Check the coefficients, store them in *s and zero the state.
 *   sos        [size: 6 * n_sections] finite, a0 == 1 in every row, stable in every row
 *              (|a2| < 1 and |a1| < 1 + a2)
 *   n_sections 0 < n_sections <= ISHAPE_MAX_SECTIONS
 *   state      [size: 2 * n_sections] caller-owned
 * Returns ISHAPE_OK, or ISHAPE_ERR_NULL, _COUNT, _NONFINITE, _A0, _UNSTABLE.
 */
ishape_status ishape_sos_init_f64(ishape_sos_f64 *s, const double *sos, uint32_t n_sections,
                                  double *state);
ishape_status ishape_sos_init_f32(ishape_sos_f32 *s, const float *sos, uint32_t n_sections,
                                  float *state);
/* init without the stability check: for a filter that is meant to be unstable or marginal. */
ishape_status ishape_sos_init_unstable_f64(ishape_sos_f64 *s, const double *sos,
                                           uint32_t n_sections, double *state);
ishape_status ishape_sos_init_unstable_f32(ishape_sos_f32 *s, const float *sos,
                                           uint32_t n_sections, float *state);

/*
 * Set the state to the steady state for a constant input x0 (finite). Section by section, with
 * u the section's input (x0 for the first):
 *     y  = u * ((b0 + b1 + b2) / (1 + a1 + a2));  z1 = b2 u - a2 y;  z0 = b1 u - a1 y + z1;
 * and y is the next section's input. x0 == 0 always works and zeroes the state.
 * Returns ISHAPE_OK, ISHAPE_ERR_NULL, ISHAPE_ERR_NONFINITE or ISHAPE_ERR_STEADY; on an error the
 * state is zeroed.
 */
ishape_status ishape_sos_reset_f64(ishape_sos_f64 *s, double x0);
ishape_status ishape_sos_reset_f32(ishape_sos_f32 *s, float x0);

/* One sample through every section (x itself when s is NULL). */
double ishape_sos_step_f64(ishape_sos_f64 *s, double x);
float ishape_sos_step_f32(ishape_sos_f32 *s, float x);

/* n samples: x [size: n] in, y [size: n] out; y == x allowed; equal to n calls of step. */
void ishape_sos_process_f64(ishape_sos_f64 *s, const double *x, double *y, size_t n);
void ishape_sos_process_f32(ishape_sos_f32 *s, const float *x, float *y, size_t n);

/*
 * process with checks. Returns ISHAPE_ERR_NULL (s, or x or y with n > 0, NULL; nothing done),
 * ISHAPE_ERR_COUNT (an instance whose init failed; x copied to y), ISHAPE_ERR_NONFINITE (a NaN
 * or infinite x[j]: nothing done, state and y unchanged), ISHAPE_ERR_OVERFLOW (done, but an
 * output or the state is not finite: reset before going on) or ISHAPE_OK.
 */
ishape_status ishape_sos_process_checked_f64(ishape_sos_f64 *s, const double *x, double *y,
                                             size_t n);
ishape_status ishape_sos_process_checked_f32(ishape_sos_f32 *s, const float *x, float *y,
                                             size_t n);

/* ---------------------------------------------------------------- several channels at once */

/*
 * Shape `channels` interleaved channels (X, Y, Z, ...) in one call: x[j * channels + c] is sample
 * j of channel c, run by the instance s[c] (each initialized on its own; they may share their
 * coefficients). x, y [size: n * channels]; y == x allowed. Every channel's output equals, bit
 * for bit, that of ishape_*_process on the channel alone. SOS instances are run in lockstep,
 * four channels at a time (eight on x86 CPUs with AVX2, found at run time; SSE2 on other
 * x86-64, portable C elsewhere), two sections per pass: independent recurrences fill the
 * pipeline and the SIMD lanes. A group runs in lockstep when its channels have the same section
 * count and the same flush count (true after they were initialized or reset together);
 * otherwise channel by channel. Does nothing when s, x or y is NULL or channels is 0.
 */
void ishape_sos_process_multi_f64(ishape_sos_f64 *s, uint32_t channels, const double *x,
                                  double *y, size_t n);
void ishape_sos_process_multi_f32(ishape_sos_f32 *s, uint32_t channels, const float *x,
                                  float *y, size_t n);
void ishape_digital_process_multi_f64(ishape_digital_f64 *s, uint32_t channels,
                                      const double *x, double *y, size_t n);
void ishape_digital_process_multi_f32(ishape_digital_f32 *s, uint32_t channels,
                                      const float *x, float *y, size_t n);

/* ---------------------------------------------------------------- scheduled tables */

/*
 * Cell lookup, shared by both tables. A table of n_cells cells has edges
 * bounds[0] < bounds[1] < ... < bounds[n_cells] (finite); a scheduling input v selects the cell k
 * with bounds[k] <= v < bounds[k + 1], the last cell also taking v == bounds[n_cells]
 * (inputshaping.Schedule.cell_index). A v below bounds[0] or above bounds[n_cells] takes the
 * first or the last cell (clamped) and a NaN v keeps the current cell; process then returns
 * ISHAPE_ERR_RANGE. There is no hysteresis (as in the Python reference): widen the cells'
 * design boxes instead. Lookup is a binary search, O(log n_cells).
 */
#define ISHAPE_MAX_CELLS 65535u

/* Switching policy of a digital table (inputshaping.Schedule.shape, policy=...). */
typedef enum ishape_sched_policy {
    ISHAPE_SCHED_STEADY = 0,   /* change cell only where the input has been constant */
    ISHAPE_SCHED_IMMEDIATE = 1 /* change cell at the sample the scheduling input enters it */
} ishape_sched_policy;

/*
 * Table of digital shapers sharing one history buffer, sized for the longest delay of all
 * cells. Cell k has the taps offsets[k] .. offsets[k + 1] - 1 of delays and gains. At each step
 * the output is the current cell's taps on the shared history, summed in tap order from zero
 * (bit for bit ishape_digital_step of that cell's shaper on the same inputs), O(taps of the cell).
 * Policy STEADY: with window the longest delay of all cells, the cell is looked up only at
 * a sample where the input has changed by at most tol from one sample to the next over the last
 * window samples (the input counts as 0 before init), so all cells give the same output there
 * and the switch makes no jump; otherwise the cell is held. IMMEDIATE: looked up every sample.
 * The first step after init or reset always looks the cell up.
 */
typedef struct ishape_sched_f64 {
    const uint32_t *offsets; /* [size: n_cells + 1] offsets[0] == 0, strictly increasing */
    const uint32_t *delays;  /* [size: offsets[n_cells]] strictly increasing within a cell */
    const double *gains;     /* [size: offsets[n_cells]] finite */
    const double *bounds;    /* [size: n_cells + 1] finite, strictly increasing */
    double *buffer;          /* [size: buffer_len] past inputs, owned by the caller */
    double tol;              /* tol >= 0: largest sample-to-sample change counted as constant */
    double last;             /* the previous input */
    uint32_t n_cells;        /* 0 < n_cells <= ISHAPE_MAX_CELLS; 0 after a failed init */
    uint32_t buffer_len;     /* buffer_len > every delay */
    uint32_t pos;            /* where the next input is written */
    uint32_t cell;           /* the current cell */
    uint32_t window;         /* STEADY: the longest delay; IMMEDIATE: 0 */
    uint32_t run;            /* samples the input has been constant, at most window */
    uint32_t started;        /* 0 until the first step after init or reset */
} ishape_sched_f64;

typedef struct ishape_sched_f32 {
    const uint32_t *offsets; /* [size: n_cells + 1] offsets[0] == 0, strictly increasing */
    const uint32_t *delays;  /* [size: offsets[n_cells]] strictly increasing within a cell */
    const float *gains;      /* [size: offsets[n_cells]] finite */
    const float *bounds;     /* [size: n_cells + 1] finite, strictly increasing */
    float *buffer;           /* [size: buffer_len] past inputs, owned by the caller */
    float tol;               /* tol >= 0: largest sample-to-sample change counted as constant */
    float last;              /* the previous input */
    uint32_t n_cells;        /* 0 < n_cells <= ISHAPE_MAX_CELLS; 0 after a failed init */
    uint32_t buffer_len;     /* buffer_len > every delay */
    uint32_t pos;            /* where the next input is written */
    uint32_t cell;           /* the current cell */
    uint32_t window;         /* STEADY: the longest delay; IMMEDIATE: 0 */
    uint32_t run;            /* samples the input has been constant, at most window */
    uint32_t started;        /* 0 until the first step after init or reset */
} ishape_sched_f32;

/*
 * Check the table, store it and clear the history. Every cell has at least one and at most
 * ISHAPE_MAX_TAPS taps. Returns ISHAPE_OK, or ISHAPE_ERR_NULL, _COUNT (n_cells, or a cell's tap
 * count), _DELAYS, _NONFINITE, _BUFFER, _BOUNDS (bounds or tol; a policy out of the enum too).
 */
ishape_status ishape_sched_init_f64(ishape_sched_f64 *s, const uint32_t *offsets,
                                    const uint32_t *delays, const double *gains,
                                    const double *bounds, uint32_t n_cells,
                                    ishape_sched_policy policy, double tol, double *buffer,
                                    uint32_t buffer_len);
ishape_status ishape_sched_init_f32(ishape_sched_f32 *s, const uint32_t *offsets,
                                    const uint32_t *delays, const float *gains,
                                    const float *bounds, uint32_t n_cells,
                                    ishape_sched_policy policy, float tol, float *buffer,
                                    uint32_t buffer_len);
/* Fill the history with x0 (finite): the instance is then as after init with the history at x0
 * (cell 0, the next step looks its cell up; a NaN there keeps cell 0). */
ishape_status ishape_sched_reset_f64(ishape_sched_f64 *s, double x0);
ishape_status ishape_sched_reset_f32(ishape_sched_f32 *s, float x0);
/* One sample x with the scheduling input v (x itself when s is NULL or init failed). */
double ishape_sched_step_f64(ishape_sched_f64 *s, double x, double v);
float ishape_sched_step_f32(ishape_sched_f32 *s, float x, float v);
/*
 * n samples x [size: n] with scheduling inputs v [size: n] into y [size: n] (y == x allowed):
 * n calls of step. Returns ISHAPE_ERR_NULL, ISHAPE_ERR_COUNT (failed init: x copied to y),
 * ISHAPE_ERR_RANGE (done; a v was clamped or NaN) or ISHAPE_OK.
 */
ishape_status ishape_sched_process_f64(ishape_sched_f64 *s, const double *x, const double *v,
                                       double *y, size_t n);
ishape_status ishape_sched_process_f32(ishape_sched_f32 *s, const float *x, const float *v,
                                       float *y, size_t n);

/*
 * Table of SOS cascades, every cell with n_sections sections (pad a shorter cascade with
 * identity rows 1 0 0 1 0 0), cell k's rows at sos[6 * n_sections * k]. The cell is looked up
 * every sample. State hand-over at a switch ("history", the default of
 * inputshaping.tvshaping.switch_sos): each section keeps its last two inputs u1, u2 and outputs
 * y1, y2 (direct form I memory, which does not depend on the coefficients), and at a switch its
 * DF2T state is rebuilt under the new coefficients as
 *     z0 = b1 u1 - a1 y1 + b2 u2 - a2 y2,   z1 = b2 u1 - a2 y1,
 * which makes the next output exactly that of the new filter's direct form I on the same
 * history. With every section scaled to unit DC gain (the first carrying the product, as
 * switch_sos and `inputshaping export` do), a command at rest or cruising switches without
 * any transient. Between switches a cell runs as ishape_sos_step (same arithmetic and subnormal
 * flush every ISHAPE_FLUSH_INTERVAL samples, counted from init or reset). state [size: ISHAPE_SCHED_SOS_STATE_LEN(n_sections)]: z0 z1 u1 u2 y1 y2 per section.
 */
#define ISHAPE_SCHED_SOS_STATE_LEN(n_sections) (6u * (uint64_t)(n_sections))

typedef struct ishape_sched_sos_f64 {
    const double *sos;    /* [size: 6 * n_sections * n_cells] finite, a0 == 1, stable */
    const double *bounds; /* [size: n_cells + 1] finite, strictly increasing */
    double *state;        /* [size: 6 * n_sections] */
    uint32_t n_cells;     /* 0 < n_cells <= ISHAPE_MAX_CELLS; 0 after a failed init */
    uint32_t n_sections;  /* 0 < n_sections, n_sections * n_cells <= ISHAPE_MAX_SECTIONS */
    uint32_t cell;        /* the current cell */
    uint32_t started;     /* 0 until the first step after init; reset sets it */
    uint32_t count;       /* samples since the last flush check (as in ishape_sos_f64) */
} ishape_sched_sos_f64;

typedef struct ishape_sched_sos_f32 {
    const float *sos;     /* [size: 6 * n_sections * n_cells] finite, a0 == 1, stable */
    const float *bounds;  /* [size: n_cells + 1] finite, strictly increasing */
    float *state;         /* [size: 6 * n_sections] */
    uint32_t n_cells;     /* 0 < n_cells <= ISHAPE_MAX_CELLS; 0 after a failed init */
    uint32_t n_sections;  /* 0 < n_sections, n_sections * n_cells <= ISHAPE_MAX_SECTIONS */
    uint32_t cell;        /* the current cell */
    uint32_t started;     /* 0 until the first step after init; reset sets it */
    uint32_t count;       /* samples since the last flush check (as in ishape_sos_f64) */
} ishape_sched_sos_f32;

/* Returns ISHAPE_OK, or ISHAPE_ERR_NULL, _COUNT, _NONFINITE, _A0, _UNSTABLE, _BOUNDS. */
ishape_status ishape_sched_sos_init_f64(ishape_sched_sos_f64 *s, const double *sos,
                                        uint32_t n_sections, const double *bounds,
                                        uint32_t n_cells, double *state);
ishape_status ishape_sched_sos_init_f32(ishape_sched_sos_f32 *s, const float *sos,
                                        uint32_t n_sections, const float *bounds,
                                        uint32_t n_cells, float *state);
/*
 * Start at rest at the command x0 in the cell of v0 (v0 clamped; NaN: cell 0): the steady
 * state of ishape_sos_reset, and u1 = u2 = each section's input, y1 = y2 = its output.
 * Returns ISHAPE_OK, ISHAPE_ERR_NULL, _NONFINITE or _STEADY (then the state is zeroed).
 */
ishape_status ishape_sched_sos_reset_f64(ishape_sched_sos_f64 *s, double x0, double v0);
ishape_status ishape_sched_sos_reset_f32(ishape_sched_sos_f32 *s, float x0, float v0);
double ishape_sched_sos_step_f64(ishape_sched_sos_f64 *s, double x, double v);
float ishape_sched_sos_step_f32(ishape_sched_sos_f32 *s, float x, float v);
/* As ishape_sched_process_*. */
ishape_status ishape_sched_sos_process_f64(ishape_sched_sos_f64 *s, const double *x,
                                           const double *v, double *y, size_t n);
ishape_status ishape_sched_sos_process_f32(ishape_sched_sos_f32 *s, const float *x,
                                           const float *v, float *y, size_t n);

/* ---------------------------------------------------------------- time-varying delays */

/*
 * Impulse shaper with fixed amplitudes and delays that change every sample (hoisting: the
 * delays follow the swing's accumulated phase, inputshaping.TimeVaryingShaper). With D_k >= 0
 * tap k's delay in samples (fractional), m = floor(D_k) and f = D_k - m, the output is
 *     y[n] = sum_k amplitudes[k] * (x[n - m] + f * (x[n - m - 1] - x[n - m]))
 * summed in tap order from zero: linear interpolation between samples, as the Python
 * reference's np.interp of the command. A delay below 0 or above buffer_len - 2 is clamped to
 * that range, a NaN delay is taken as 0 (process then returns ISHAPE_ERR_RANGE); the clamp is
 * done in integers, so no delay (+inf included) reads outside the buffer. In float32 a delay
 * is a float, which holds every whole number of samples only up to 2^24 and a fraction only
 * below 2^23: ISHAPE_TV_F32_EXACT_LEN (2^24 + 2) is the longest float32 buffer whose every
 * whole delay up to the clamp is exact; a longer one works, but its long delays are rounded to
 * the float grid (steps of 2 samples above 2^24, 4 above 2^25, ...). The inputs
 * before init count as 0. The distance-keeping scale of TimeVaryingShaper.shape
 * (weighting="scaled") needs the whole move and is left to the caller.
 */
#define ISHAPE_TV_F32_EXACT_LEN 16777218u

typedef struct ishape_tv_f64 {
    const double *amplitudes; /* [size: n_taps] finite */
    double *buffer;           /* [size: buffer_len] past inputs, owned by the caller */
    uint32_t n_taps;          /* 0 < n_taps <= ISHAPE_MAX_TAPS; 0 after a failed init */
    uint32_t buffer_len;      /* 2 <= buffer_len <= ISHAPE_MAX_DELAY */
    uint32_t pos;             /* where the next input is written */
} ishape_tv_f64;

typedef struct ishape_tv_f32 {
    const float *amplitudes;  /* [size: n_taps] finite */
    float *buffer;            /* [size: buffer_len] past inputs, owned by the caller */
    uint32_t n_taps;          /* 0 < n_taps <= ISHAPE_MAX_TAPS; 0 after a failed init */
    uint32_t buffer_len;      /* 2 <= buffer_len <= ISHAPE_MAX_DELAY */
    uint32_t pos;             /* where the next input is written */
} ishape_tv_f32;

/* Returns ISHAPE_OK, or ISHAPE_ERR_NULL, _COUNT, _NONFINITE, _BUFFER (buffer_len out of range). */
ishape_status ishape_tv_init_f64(ishape_tv_f64 *s, const double *amplitudes, uint32_t n_taps,
                                 double *buffer, uint32_t buffer_len);
ishape_status ishape_tv_init_f32(ishape_tv_f32 *s, const float *amplitudes, uint32_t n_taps,
                                 float *buffer, uint32_t buffer_len);
/* Fill the history with x0 (finite). */
ishape_status ishape_tv_reset_f64(ishape_tv_f64 *s, double x0);
ishape_status ishape_tv_reset_f32(ishape_tv_f32 *s, float x0);
/* One sample with the taps' delays [size: n_taps] in samples (x itself when s is NULL). */
double ishape_tv_step_f64(ishape_tv_f64 *s, double x, const double *delays);
float ishape_tv_step_f32(ishape_tv_f32 *s, float x, const float *delays);
/*
 * n samples: delays [size: n * n_taps], sample j's at delays[j * n_taps]. Returns
 * ISHAPE_ERR_NULL, ISHAPE_ERR_COUNT (failed init: x copied to y), ISHAPE_ERR_RANGE (done, a
 * delay was clamped) or ISHAPE_OK. y == x allowed.
 */
ishape_status ishape_tv_process_f64(ishape_tv_f64 *s, const double *x, const double *delays,
                                    double *y, size_t n);
ishape_status ishape_tv_process_f32(ishape_tv_f32 *s, const float *x, const float *delays,
                                    float *y, size_t n);

#ifdef __cplusplus
}
#endif

#endif /* ISHAPE_H */
