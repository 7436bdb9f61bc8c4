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

#include <math.h>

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

/* The double pendulum (hook and payload) under the kinematic drive: the compiled twin of
 * full_rk4 of inputshaping.crane.batch with DoublePendulumDynamics (nonlinear model), the same
 * operations in the same order except the 4 x 4 solve (Gaussian elimination with partial
 * pivoting here, LAPACK's LU there: they differ in the last bits).
 *
 * Layout (C order, nb scenarios): out (n, 12, nb) the time-major states (x, y, a1, b1, a2, b2,
 * x', y', a1', b1', a2', b2'): row 0 and the trolley rows (the command) are set by the caller,
 * the kernel writes the eight swing rows of samples 1..n-1; acc (n - 1, 2, nb) the trolley
 * acceleration of each sample interval; par (4, nb) rows hook mass, payload mass, rigging
 * length, gravity; rope (4, nb) the hoists as for crane_rk4_kinematic (only l0 read without
 * hoisting). */

typedef struct {
    double l0, l1, t0, dur;
    int hoisting;
} hoist_lane;

typedef struct {
    double m1, m2, l2, g;
} double_lane;

/* One lane's hoist from the (4, nb) rows of rope (only l0 read without hoisting). */
static hoist_lane hoist_of(const double *rope, size_t nb, size_t b, int hoisting)
{
    hoist_lane p;
    p.hoisting = hoisting;
    p.l0 = rope[b];
    p.l1 = hoisting ? rope[nb + b] : p.l0;
    p.t0 = hoisting ? rope[2 * nb + b] : 0.0;
    p.dur = hoisting ? rope[3 * nb + b] : 1.0;
    return p;
}

/* (l, l', l'') of the rope at time t: ropes.quintic's operations. */
static void rope_at(const hoist_lane *p, double t, double r[3])
{
    double s, d, s2;
    if (!p->hoisting) {
        r[0] = p->l0;
        r[1] = 0.0;
        r[2] = 0.0;
        return;
    }
    s = (t - p->t0) / p->dur;
    s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
    d = p->l1 - p->l0;
    s2 = s * s;
    r[0] = p->l0 + d * s2 * s * (10.0 - 15.0 * s + 6.0 * s2);
    r[1] = d * 30.0 * s2 * ((1.0 - s) * (1.0 - s)) / p->dur;
    r[2] = d * 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (p->dur * p->dur);
}

/* dst = y + a * k over 8 states (an RK4 stage's argument). */
static void stage8(double dst[8], const double y[8], double a, const double k[8])
{
    int r;
    for (r = 0; r < 8; ++r) {
        dst[r] = y[r] + a * k[r];
    }
}

/* y = y + sixth * (k1 + 2 k2 + 2 k3 + k4) over 8 states (full_rk4's order). */
static void combine8(double y[8], double sixth, const double k1[8], const double k2[8],
                     const double k3[8], const double k4[8])
{
    int r;
    for (r = 0; r < 8; ++r) {
        y[r] = y[r] + sixth * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r]);
    }
}

/* Solve the 4 x 4 system m x = b in place (x in b); partial pivoting. */
static void solve4(double m[4][4], double b[4])
{
    int c, r, q, best;
    for (c = 0; c < 4; ++c) {
        best = c;
        for (r = c + 1; r < 4; ++r) {
            if (fabs(m[r][c]) > fabs(m[best][c])) {
                best = r;
            }
        }
        if (best != c) {
            double t;
            for (q = 0; q < 4; ++q) {
                t = m[c][q];
                m[c][q] = m[best][q];
                m[best][q] = t;
            }
            t = b[c];
            b[c] = b[best];
            b[best] = t;
        }
        for (r = c + 1; r < 4; ++r) {
            const double f = m[r][c] / m[c][c];
            for (q = c + 1; q < 4; ++q) {
                m[r][q] = m[r][q] - f * m[c][q];
            }
            b[r] = b[r] - f * b[c];
        }
    }
    for (c = 3; c >= 0; --c) {
        double acc = b[c];
        for (q = c + 1; q < 4; ++q) {
            acc = acc - m[c][q] * b[q];
        }
        b[c] = acc / m[c][c];
    }
}

/* k = f(y) of the swing states y = (a1, b1, a2, b2, a1', b1', a2', b2') at trolley
 * accelerations (ax, ay) and rope r: DoublePendulumDynamics._system, then its 4 x 4 solve. */
static void double_rhs(double k[8], const double y[8], const double_lane *p, double ax,
                       double ay, const double r[3])
{
    const double sa1 = sin(y[0]), ca1 = cos(y[0]), sb1 = sin(y[1]), cb1 = cos(y[1]);
    const double sa2 = sin(y[2]), ca2 = cos(y[2]), sb2 = sin(y[3]), cb2 = cos(y[3]);
    const double wa1 = y[4], wb1 = y[5], wa2 = y[6], wb2 = y[7];
    const double l1 = r[0], dl1 = r[1], ddl1 = r[2];
    const double m1 = p->m1, m2 = p->m2, l2 = p->l2, mt = m1 + m2;
    const double e1[3] = {sa1 * cb1, sb1, -ca1 * cb1};
    const double ea1[3] = {ca1 * cb1, 0.0, sa1 * cb1}, eb1[3] = {-sa1 * sb1, cb1, ca1 * sb1};
    const double ea2[3] = {ca2 * cb2, 0.0, sa2 * cb2}, eb2[3] = {-sa2 * sb2, cb2, ca2 * sb2};
    const double w21 = wa1 * wa1 + wb1 * wb1, x1 = 2.0 * wa1 * wb1;
    const double w22 = wa2 * wa2 + wb2 * wb2, x2 = 2.0 * wa2 * wb2;
    const double h1[3] = {-sa1 * cb1 * w21 - ca1 * sb1 * x1, -sb1 * wb1 * wb1,
                          ca1 * cb1 * w21 - sa1 * sb1 * x1};
    const double h2[3] = {-sa2 * cb2 * w22 - ca2 * sb2 * x2, -sb2 * wb2 * wb2,
                          ca2 * cb2 * w22 - sa2 * sb2 * x2};
    const double c12 = m2 * l1 * l2;
    double d1[3], d2[3], f[3], rhs[4], m[4][4], col0[4], col1[4];
    int q;
    for (q = 0; q < 3; ++q) {
        d1[q] = ddl1 * e1[q] + 2.0 * dl1 * (ea1[q] * wa1 + eb1[q] * wb1) + l1 * h1[q];
    }
    d1[2] = d1[2] + p->g;
    for (q = 0; q < 3; ++q) {
        d2[q] = d1[q] + l2 * h2[q];
        f[q] = m1 * d1[q] + m2 * d2[q];
    }
    rhs[0] = -l1 * (ea1[0] * f[0] + ea1[2] * f[2]);
    rhs[1] = -l1 * (eb1[0] * f[0] + eb1[1] * f[1] + eb1[2] * f[2]);
    rhs[2] = -m2 * l2 * (ea2[0] * d2[0] + ea2[2] * d2[2]);
    rhs[3] = -m2 * l2 * (eb2[0] * d2[0] + eb2[1] * d2[1] + eb2[2] * d2[2]);
    col0[0] = mt * l1 * ea1[0];
    col0[1] = mt * l1 * eb1[0];
    col0[2] = m2 * l2 * ea2[0];
    col0[3] = m2 * l2 * eb2[0];
    col1[0] = 0.0;
    col1[1] = mt * l1 * eb1[1];
    col1[2] = 0.0;
    col1[3] = m2 * l2 * eb2[1];
    m[0][0] = mt * l1 * l1 * (ea1[0] * ea1[0] + ea1[2] * ea1[2]);
    m[1][1] = mt * l1 * l1;
    m[2][2] = m2 * l2 * l2 * (ea2[0] * ea2[0] + ea2[2] * ea2[2]);
    m[3][3] = m2 * l2 * l2;
    m[0][1] = m[1][0] = 0.0;
    m[2][3] = m[3][2] = 0.0;
    m[0][2] = m[2][0] = c12 * (ea1[0] * ea2[0] + ea1[2] * ea2[2]);
    m[0][3] = m[3][0] = c12 * (ea1[0] * eb2[0] + ea1[2] * eb2[2]);
    m[1][2] = m[2][1] = c12 * (eb1[0] * ea2[0] + eb1[2] * ea2[2]);
    m[1][3] = m[3][1] = c12 * (eb1[0] * eb2[0] + eb1[1] * eb2[1] + eb1[2] * eb2[2]);
    for (q = 0; q < 4; ++q) {
        rhs[q] = rhs[q] - col0[q] * ax - col1[q] * ay;
    }
    solve4(m, rhs);
    k[0] = wa1;
    k[1] = wb1;
    k[2] = wa2;
    k[3] = wb2;
    for (q = 0; q < 4; ++q) {
        k[4 + q] = rhs[q];
    }
}

void crane_rk4_double(double *out, const double *acc, size_t n, size_t nb, double fs,
                      unsigned substeps, int hoisting, const double *par, const double *rope)
{
    const double h = 1.0 / (fs * (double)substeps), half = 0.5 * h, sixth = h / 6.0;
    static const size_t rows[8] = {2, 3, 4, 5, 8, 9, 10, 11};
    size_t b, k, r;
    for (b = 0; b < nb; ++b) {
        double y[8], s[8], k1[8], k2[8], k3[8], k4[8], r0[3], rm[3], r1[3];
        const hoist_lane hoist = hoist_of(rope, nb, b, hoisting);
        double_lane p;
        unsigned j;
        p.m1 = par[b];
        p.m2 = par[nb + b];
        p.l2 = par[2 * nb + b];
        p.g = par[3 * nb + b];
        for (r = 0; r < 8; ++r) {
            y[r] = out[rows[r] * nb + b];
        }
        for (k = 0; k + 1 < n; ++k) {
            const double ax = acc[(2 * k) * nb + b], ay = acc[(2 * k + 1) * nb + b];
            const double t0 = (double)k / fs;
            for (j = 0; j < substeps; ++j) {
                const double tt = t0 + (double)j * h;
                rope_at(&hoist, tt, r0);
                rope_at(&hoist, tt + half, rm);
                rope_at(&hoist, tt + h, r1);
                double_rhs(k1, y, &p, ax, ay, r0);
                stage8(s, y, half, k1);
                double_rhs(k2, s, &p, ax, ay, rm);
                stage8(s, y, half, k2);
                double_rhs(k3, s, &p, ax, ay, rm);
                stage8(s, y, h, k3);
                double_rhs(k4, s, &p, ax, ay, r1);
                combine8(y, sixth, k1, k2, k3, k4);
            }
            for (r = 0; r < 8; ++r) {
                out[((k + 1) * 12 + rows[r]) * nb + b] = y[r];
            }
        }
    }
}

/* The single pendulum under the servo (force) drive: the compiled twin of full_rk4 with
 * CraneDynamics (nonlinear model), the same operations in the same order.
 *
 * Layout (C order, nb scenarios): out (n, 8, nb) the time-major states (x, y, thx, thy, x', y',
 * thx', thy'), row 0 set by the caller, the kernel writes samples 1..n-1; pos, vel (n, 2, nb)
 * and acc (n - 1, 2, nb) the commanded trolley position, velocity and acceleration; par (4, nb)
 * rows trolley masses X and Y, payload mass, gravity; gains (4, nb) rows kp X, kp Y, kd X, kd Y;
 * rope (4, nb) the hoists as above. */

typedef struct {
    double mx, my, m, g, kpx, kpy, kdx, kdy;
} force_lane;

/* k = f(s) at time tau into sample interval k: full_rhs with CraneDynamics's two methods. */
static void force_rhs(double k[8], const double s[8], const force_lane *p, const double c[6],
                      double tau, const double r[3])
{
    const double thx = s[2], thy = s[3], wx = s[6], wy = s[7];
    const double l = r[0], dl = r[1], ddl = r[2], g = p->g, m = p->m;
    const double sx = sin(thx), cx = cos(thx), sy = sin(thy), cy = cos(thy);
    /* c: commanded position, velocity and acceleration of X and Y at the interval's start */
    const double xc = c[0] + c[2] * tau + 0.5 * c[4] * tau * tau;
    const double yc = c[1] + c[3] * tau + 0.5 * c[5] * tau * tau;
    const double vxc = c[2] + c[4] * tau, vyc = c[3] + c[5] * tau;
    const double fx = p->kpx * (xc - s[0]) + p->kdx * (vxc - s[4]);
    const double fy = p->kpy * (yc - s[1]) + p->kdy * (vyc - s[5]);
    const double ex = sx * cy, ey = sy;
    const double cc = ddl - l * (cy * cy * wx * wx + wy * wy) - g * cx * cy;
    const double bx = fx - m * ex * cc, by = fy - m * ey * cc;
    const double a11 = p->mx + m * ex * ex, a22 = p->my + m * ey * ey, a12 = m * ex * ey;
    const double det = a11 * a22 - a12 * a12;
    const double ax = (a22 * bx - a12 * by) / det, ay = (a11 * by - a12 * bx) / det;
    k[0] = s[4];
    k[1] = s[5];
    k[2] = wx;
    k[3] = wy;
    k[4] = ax;
    k[5] = ay;
    k[6] = -(cx * ax + g * sx - 2.0 * l * sy * wx * wy + 2.0 * dl * cy * wx) / (l * cy);
    k[7] = -(cy * ay - sx * sy * ax + g * cx * sy + l * sy * cy * wx * wx + 2.0 * dl * wy) / l;
}

void crane_rk4_force(double *out, const double *pos, const double *vel, const double *acc,
                     size_t n, size_t nb, double fs, unsigned substeps, int hoisting,
                     const double *par, const double *gains, const double *rope)
{
    const double h = 1.0 / (fs * (double)substeps), half = 0.5 * h, sixth = h / 6.0;
    size_t b, k, r;
    for (b = 0; b < nb; ++b) {
        double y[8], s[8], k1[8], k2[8], k3[8], k4[8], r0[3], rm[3], r1[3], c[6];
        const hoist_lane hoist = hoist_of(rope, nb, b, hoisting);
        force_lane p;
        unsigned j;
        p.mx = par[b];
        p.my = par[nb + b];
        p.m = par[2 * nb + b];
        p.g = par[3 * nb + b];
        p.kpx = gains[b];
        p.kpy = gains[nb + b];
        p.kdx = gains[2 * nb + b];
        p.kdy = gains[3 * nb + b];
        for (r = 0; r < 8; ++r) {
            y[r] = out[r * nb + b];
        }
        for (k = 0; k + 1 < n; ++k) {
            const double t0 = (double)k / fs;
            for (r = 0; r < 2; ++r) {
                c[r] = pos[(2 * k + r) * nb + b];
                c[2 + r] = vel[(2 * k + r) * nb + b];
                c[4 + r] = acc[(2 * k + r) * nb + b];
            }
            for (j = 0; j < substeps; ++j) {
                const double tt = t0 + (double)j * h;
                rope_at(&hoist, tt, r0);
                rope_at(&hoist, tt + half, rm);
                rope_at(&hoist, tt + h, r1);
                force_rhs(k1, y, &p, c, tt - t0, r0);
                stage8(s, y, half, k1);
                force_rhs(k2, s, &p, c, tt + half - t0, rm);
                stage8(s, y, half, k2);
                force_rhs(k3, s, &p, c, tt + half - t0, rm);
                stage8(s, y, h, k3);
                force_rhs(k4, s, &p, c, tt + h - t0, r1);
                combine8(y, sixth, k1, k2, k3, k4);
            }
            for (r = 0; r < 8; ++r) {
                out[((k + 1) * 8 + r) * nb + b] = y[r];
            }
        }
    }
}
