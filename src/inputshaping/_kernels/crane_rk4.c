/* RK4 of the crane swing under a piecewise-constant trolley acceleration (kinematic drive).
 *
 * The compiled twin of simulate_crane_batch's kinematic path in inputshaping.crane.batch (trolley
 * rows, then kinematic_rk4: the numpy reference, the fallback without this extension): the same
 * equations divided by the rope length l, the same operations in the same order (built with
 * -ffp-contract=off), the sines and cosines integrated as states for the nonlinear model:
 *
 *   thx'' = (2 sy thx' thy' - cx x''/l - (g/l) sx) / cy - 2 (l'/l) thx'
 *   thy'' = sy (sx x''/l - (g/l) cx - cy thx'^2) - cy y''/l - 2 (l'/l) thy'
 *   (sin th)' = cos(th) th',  (cos th)' = -sin(th) th'
 *
 * Layout (C order, nb scenarios): vel (2, nb, n) the X and Y trolley velocity commands sampled
 * at fs, linear in between; out (n, 8, nb) the time-major states (x, y, thx, thy, x', y', thx',
 * thy'), all written: the trolley position is the trapezoidal integral of vel (a running sum,
 * as numpy's cumsum), its velocity vel, the swing from RK4 under the acceleration
 * (v[k+1] - v[k]) fs of sample interval k; y0 (ns, nb) the initial swing state, ns = 4
 * (linear: thx, thy, thx', thy') or 8 (nonlinear: then sx, sy, cx, cy); g (nb) gravity; rope
 * (4, nb) rows l0, l1, start time and duration of the quintic hoist l0 + (l1 - l0) (10 s^3 -
 * 15 s^4 + 6 s^5), s = (t - start) / duration clipped to [0, 1]; without hoisting only l0 (the
 * constant length) is read.
 *
 * The scenarios are integrated in blocks of BLOCK lanes, scenario-major (each block runs the
 * whole time span): the state stays in a small local array, the lanes vectorize, and every
 * cache line of out is written once.
 *
 * Named crane_rk4_*, not ishape_*: that prefix belongs to the firmware library in c/.
 */
#include "crane_rk4.h"

#define BLOCK 8
#define NS 8

typedef struct {
    double ax[BLOCK], ay[BLOCK], gl[BLOCK], dl[BLOCK];
} coefficients;

typedef struct {
    double l0[BLOCK], l1[BLOCK], t0[BLOCK], dur[BLOCK], g[BLOCK];
    double inv[BLOCK];
    int hoisting;
} lanes;

/* Trolley accelerations ax, ay, gravity and l' divided by l at time t. */
static void scale(coefficients *c, const lanes *p, const double *ax, const double *ay,
                  size_t w, double t)
{
    size_t i;
    if (!p->hoisting) {
        for (i = 0; i < w; ++i) {
            c->ax[i] = ax[i] * p->inv[i];
            c->ay[i] = ay[i] * p->inv[i];
            c->gl[i] = p->g[i] * p->inv[i];
        }
        return;
    }
    for (i = 0; i < w; ++i) {
        double s = (t - p->t0[i]) / p->dur[i], d = p->l1[i] - p->l0[i], s2, rope, dl, inv;
        s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
        s2 = s * s;
        rope = p->l0[i] + d * s2 * s * (10.0 - 15.0 * s + 6.0 * s2);
        dl = d * 30.0 * s2 * ((1.0 - s) * (1.0 - s)) / p->dur[i];
        inv = 1.0 / rope;
        c->ax[i] = ax[i] * inv;
        c->ay[i] = ay[i] * inv;
        c->gl[i] = p->g[i] * inv;
        c->dl[i] = dl * inv;
    }
}

/* k = f(y) for BLOCK lanes (the padded lanes carry harmless values). */
static void rhs(double k[NS][BLOCK], double y[NS][BLOCK], const coefficients *c, int linear,
                int hoisting)
{
    size_t i;
    if (linear) {
        for (i = 0; i < BLOCK; ++i) {
            k[0][i] = y[2][i];
            k[1][i] = y[3][i];
            k[2][i] = -(c->ax[i] + c->gl[i] * y[0][i]);
            k[3][i] = -(c->ay[i] + c->gl[i] * y[1][i]);
        }
    } else {
        for (i = 0; i < BLOCK; ++i) {
            double wx = y[2][i], wy = y[3][i];
            double sx = y[4][i], sy = y[5][i], cx = y[6][i], cy = y[7][i];
            double a = sy * wx;
            k[0][i] = wx;
            k[1][i] = wy;
            k[2][i] = (2.0 * a * wy - cx * c->ax[i] - c->gl[i] * sx) / cy;
            k[3][i] = sy * (sx * c->ax[i] - c->gl[i] * cx - cy * wx * wx) - cy * c->ay[i];
            k[4][i] = cx * wx;
            k[5][i] = cy * wy;
            k[6][i] = -(sx * wx);
            k[7][i] = -(sy * wy);
        }
    }
    if (hoisting) {
        for (i = 0; i < BLOCK; ++i) {
            k[2][i] = k[2][i] - 2.0 * c->dl[i] * y[2][i];
            k[3][i] = k[3][i] - 2.0 * c->dl[i] * y[3][i];
        }
    }
}

/* dst = y + a * k over the first ns rows. */
static void axpy(double dst[NS][BLOCK], double y[NS][BLOCK], double a, double k[NS][BLOCK],
                 size_t ns)
{
    size_t r, i;
    for (r = 0; r < ns; ++r) {
        for (i = 0; i < BLOCK; ++i) {
            dst[r][i] = y[r][i] + a * k[r][i];
        }
    }
}

void crane_rk4_kinematic(double *out, const double *vel, const double *y0, size_t n,
                            size_t nb, double fs, unsigned substeps, int linear, int hoisting,
                            const double *g, const double *rope)
{
    const size_t ns = linear ? 4 : NS;
    const double h = 1.0 / (fs * (double)substeps), half = 0.5 * h, sixth = h / 6.0;
    size_t b0;
    for (b0 = 0; b0 < nb; b0 += BLOCK) {
        const size_t w = nb - b0 < BLOCK ? nb - b0 : BLOCK;
        double y[NS][BLOCK], s[NS][BLOCK], k1[NS][BLOCK], k2[NS][BLOCK], k3[NS][BLOCK],
            k4[NS][BLOCK];
        double pos[2][BLOCK], sum[2][BLOCK], acc[2][BLOCK];
        const double *v[2][BLOCK];
        coefficients c0, cm, c1;
        lanes p;
        size_t i, r, k;
        unsigned j;
        p.hoisting = hoisting;
        /* padded lanes: a resting pendulum of unit length (no division by zero) */
        for (i = 0; i < BLOCK; ++i) {
            const int real = i < w;
            p.g[i] = real ? g[b0 + i] : 1.0;
            p.l0[i] = real ? rope[b0 + i] : 1.0;
            p.l1[i] = real && hoisting ? rope[nb + b0 + i] : p.l0[i];
            p.t0[i] = real && hoisting ? rope[2 * nb + b0 + i] : 0.0;
            p.dur[i] = real && hoisting ? rope[3 * nb + b0 + i] : 1.0;
            p.inv[i] = 1.0 / p.l0[i];
            c0.ax[i] = c0.ay[i] = c0.gl[i] = c0.dl[i] = 0.0;
            for (r = 0; r < NS; ++r) {
                y[r][i] = real && r < ns ? y0[r * nb + b0 + i] : (r >= 6 ? 1.0 : 0.0);
            }
        }
        cm = c1 = c0;
        for (i = 0; i < w; ++i) {
            double *row = out + b0 + i;
            for (r = 0; r < 2; ++r) {
                v[r][i] = vel + (r * nb + b0 + i) * n;
                sum[r][i] = pos[r][i] = 0.0;
                row[r * nb] = 0.0;
                row[(4 + r) * nb] = v[r][i][0];
            }
            row[2 * nb] = y[0][i];
            row[3 * nb] = y[1][i];
            row[6 * nb] = y[2][i];
            row[7 * nb] = y[3][i];
        }
        for (k = 0; k + 1 < n; ++k) {
            for (r = 0; r < 2; ++r) {
                for (i = 0; i < w; ++i) {
                    const double v0 = v[r][i][k], v1 = v[r][i][k + 1];
                    acc[r][i] = (v1 - v0) * fs;
                    sum[r][i] = sum[r][i] + 0.5 * (v1 + v0);
                    pos[r][i] = sum[r][i] / fs;
                }
            }
            if (!hoisting) {
                scale(&c0, &p, acc[0], acc[1], w, 0.0);
            }
            for (j = 0; j < substeps; ++j) {
                double t = ((double)k + (double)j / (double)substeps) / fs;
                const coefficients *a = &c0, *m = &c0, *e = &c0;
                if (hoisting) {
                    scale(&c0, &p, acc[0], acc[1], w, t);
                    scale(&cm, &p, acc[0], acc[1], w, t + half);
                    scale(&c1, &p, acc[0], acc[1], w, t + h);
                    m = &cm;
                    e = &c1;
                }
                rhs(k1, y, a, linear, p.hoisting);
                axpy(s, y, half, k1, ns);
                rhs(k2, s, m, linear, p.hoisting);
                axpy(s, y, half, k2, ns);
                rhs(k3, s, m, linear, p.hoisting);
                axpy(s, y, h, k3, ns);
                rhs(k4, s, e, linear, p.hoisting);
                for (r = 0; r < ns; ++r) {
                    for (i = 0; i < BLOCK; ++i) {
                        y[r][i] = y[r][i]
                            + sixth * (k1[r][i] + 2.0 * (k2[r][i] + k3[r][i]) + k4[r][i]);
                    }
                }
            }
            for (i = 0; i < w; ++i) {
                double *row = out + (k + 1) * 8 * nb + b0 + i;
                row[0] = pos[0][i];
                row[nb] = pos[1][i];
                row[4 * nb] = v[0][i][k + 1];
                row[5 * nb] = v[1][i][k + 1];
                row[2 * nb] = y[0][i];
                row[3 * nb] = y[1][i];
                row[6 * nb] = y[2][i];
                row[7 * nb] = y[3][i];
            }
        }
    }
}
