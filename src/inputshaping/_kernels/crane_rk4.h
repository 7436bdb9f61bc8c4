/* The batch crane swing integrators of inputshaping.crane.batch (kinematic drive), compiled into
 * the Python extension inputshaping._ishape_c; not part of the firmware library in c/ (hence
 * the crane_rk4_ prefix, not ishape_). */
#ifndef INPUTSHAPING_CRANE_RK4_H
#define INPUTSHAPING_CRANE_RK4_H

#include <stddef.h>

void crane_rk4_kinematic(double *out, const double *vel, const double *y0, size_t n,
                            size_t nb, double fs, unsigned substeps, int linear, int hoisting,
                            const double *g, const double *rope);
void crane_rk4_double(double *out, const double *acc, size_t n, size_t nb, double fs,
                      unsigned substeps, int hoisting, const double *par, const double *rope);
void crane_rk4_force(double *out, const double *pos, const double *vel, const double *acc,
                     size_t n, size_t nb, double fs, unsigned substeps, int hoisting,
                     const double *par, const double *gains, const double *rope);

#endif
