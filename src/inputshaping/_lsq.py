"""Bound-constrained nonlinear least squares for small dense fits with an exact Jacobian.

The trust-region reflective method (Branch, Coleman and Li, SIAM J. Sci. Comput. 21, 1999) as
``scipy.optimize.least_squares(method="trf", x_scale="jac", tr_solver="exact")`` runs it:
variables scaled by the Jacobian's largest column norms so far and by the Coleman-Li distances
to the bounds; each step the trust-region subproblem solved exactly from one singular value
decomposition (Moré's iteration on the Levenberg-Marquardt parameter); a step that leaves the
box is cut at the bound and either reflected or replaced by the scaled gradient step, whichever
the quadratic model prefers. Written here for the peak fits of ``inputshaping._peaks``
(3 to 12 parameters, a few hundred residuals): the same iterates and stopping rules as scipy,
so identify gives the same modes, without importing ``scipy.optimize`` (0.2 s of a cold start
beyond the scipy.special identify needs) and without its per-step wrappers (identify 1.17-1.38x
on the 44 shared files). scipy stays the reference in the tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
_EPS = float(np.finfo(float).eps)


def least_squares(fun: Callable[[Vector], Vector], jac: Callable[[Vector], NDArray],
                  x0: Vector, lower: Vector, upper: Vector, *, max_nfev: int = 100,
                  ftol: float = 1e-8, xtol: float = 1e-8, gtol: float = 1e-8) -> Vector:
    """Minimize ``sum(fun(x)**2)`` over ``lower < x < upper`` (strictly inside); returns x.

    `fun` maps x (P,) to residuals (n,), `jac` to their Jacobian (n, P). At most `max_nfev`
    evaluations of `fun`, the start's included; a trial point whose residuals are not finite
    shrinks the trust region. Stops as scipy does: ``ftol`` (the cost fell by less than that
    fraction in a step the model predicted well), ``xtol`` (a step below that fraction of
    ``|x|``), ``gtol`` (the scaled gradient's largest component).
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    x = _strictly_inside(np.asarray(x0, dtype=float), lower, upper, 1e-10)
    f = fun(x)
    J = jac(x)
    nfev = 1
    m, n = J.shape
    cost = 0.5 * float(f.dot(f))
    g = J.T.dot(f)
    scale_inv = np.sqrt(np.sum(J * J, axis=0))
    scale_inv[scale_inv == 0] = 1.0
    v, dv = _coleman_li(x, g, lower, upper)
    v[dv != 0] *= scale_inv[dv != 0]
    delta = _norm(x * scale_inv / np.sqrt(v)) or 1.0
    alpha = 0.0
    augmented = np.empty((m + n, n))
    f_aug = np.zeros(m + n)
    while True:
        v, dv = _coleman_li(x, g, lower, upper)
        g_norm = float(np.max(np.abs(g * v)))
        if g_norm < gtol or nfev == max_nfev:
            return x
        v[dv != 0] *= scale_inv[dv != 0]
        scale = 1.0 / scale_inv
        d = np.sqrt(v) * scale
        diag_h = g * dv * scale
        g_h = d * g
        f_aug[:m] = f
        augmented[:m] = J * d
        J_h = augmented[:m]
        augmented[m:] = np.diag(np.sqrt(diag_h))
        U, s, Vt = np.linalg.svd(augmented, full_matrices=False)
        # in LAPACK's (Fortran) layout, as scipy.linalg.svd returns them: the products below
        # then sum in scipy's order, and the iterates are scipy's to the last bit
        U, Vt = np.asfortranarray(U), np.asfortranarray(Vt)
        uf = U.T.dot(f_aug)
        theta = max(0.995, 1.0 - g_norm)
        reduction = -1.0
        done = False
        while reduction <= 0 and nfev < max_nfev:
            p_h, alpha = _trust_region_step(uf, s, Vt, delta=delta, alpha=alpha, rows=m)
            step, step_h, predicted = _select_step(x, p_h, J_h=J_h, diag_h=diag_h, g_h=g_h,
                                                   d=d, delta=delta, lower=lower, upper=upper,
                                                   theta=theta)
            x_new = _strictly_inside(x + step, lower, upper, 0.0)
            f_new = fun(x_new)
            nfev += 1
            step_h_norm = _norm(step_h)
            if not np.all(np.isfinite(f_new)):
                delta = 0.25 * step_h_norm
                continue
            cost_new = 0.5 * float(f_new.dot(f_new))
            reduction = cost - cost_new
            ratio = (reduction / predicted if predicted > 0
                     else 1.0 if predicted == reduction == 0 else 0.0)
            new_delta = delta
            if ratio < 0.25:
                new_delta = 0.25 * step_h_norm
            elif ratio > 0.75 and step_h_norm > 0.95 * delta:
                new_delta = 2.0 * delta
            if ((reduction < ftol * cost and ratio > 0.25)
                    or _norm(step) < xtol * (xtol + _norm(x))):
                done = True
                break
            alpha *= delta / new_delta
            delta = new_delta
        if reduction > 0:
            x, f, cost = x_new, f_new, cost_new
            if done:
                return x
            J = jac(x)
            g = J.T.dot(f)
            scale_inv = np.maximum(np.sqrt(np.sum(J * J, axis=0)), scale_inv)
        elif done:
            return x


def _norm(x: Vector) -> float:
    """The Euclidean norm as ``numpy.linalg.norm`` computes it, without its dispatch."""
    return math.sqrt(float(x.dot(x)))


def _strictly_inside(x: Vector, lower: Vector, upper: Vector, rstep: float) -> Vector:
    """`x` moved off the bounds it is within `rstep` (relative) of, into the open box."""
    out = x.copy()
    if rstep == 0:
        at_upper = x >= upper
        at_lower = (x <= lower) & ~at_upper
        out[at_lower] = np.nextafter(lower[at_lower], upper[at_lower])
        out[at_upper] = np.nextafter(upper[at_upper], lower[at_upper])
    else:
        lo_dist, hi_dist = x - lower, upper - x
        lo_tol = rstep * np.maximum(1.0, np.abs(lower))
        hi_tol = rstep * np.maximum(1.0, np.abs(upper))
        at_upper = hi_dist <= np.minimum(lo_dist, hi_tol)
        at_lower = (lo_dist <= np.minimum(hi_dist, lo_tol)) & ~at_upper
        out[at_lower] = lower[at_lower] + lo_tol[at_lower]
        out[at_upper] = upper[at_upper] - hi_tol[at_upper]
    tight = (out < lower) | (out > upper)
    out[tight] = 0.5 * (lower[tight] + upper[tight])
    return out


def _coleman_li(x: Vector, g: Vector, lower: Vector, upper: Vector) -> tuple[Vector, Vector]:
    """Coleman-Li scaling: the distance to the bound the gradient points to, its derivative."""
    v = np.ones_like(x)
    dv = np.zeros_like(x)
    up = g < 0
    v[up], dv[up] = upper[up] - x[up], -1.0
    down = g > 0
    v[down], dv[down] = x[down] - lower[down], 1.0
    return v, dv


def _trust_region_step(uf: Vector, s: Vector, Vt: NDArray, *, delta: float, alpha: float,
                       rows: int) -> tuple[Vector, float]:
    """Minimizer of the linearized cost within radius `delta` (More 1983), and its alpha.

    `uf`, `s`, `Vt`: the residuals in the left singular basis, the singular values and right
    singular vectors of the scaled Jacobian (`rows` residuals); `alpha` the previous step's
    Levenberg-Marquardt parameter, where the iteration (to 1 % of the radius, at most ten
    steps) starts.
    """
    suf = s * uf
    full_rank = rows >= s.size and s[-1] > _EPS * rows * s[0]
    if full_rank:
        p = -Vt.T.dot(uf / s)
        if _norm(p) <= delta:
            return p, 0.0

    def phi(a: float) -> tuple[float, float]:
        denom = s * s + a
        norm = _norm(suf / denom)
        return norm - delta, -float(np.sum(suf**2 / denom**3)) / norm

    upper = _norm(suf) / delta
    lower = 0.0
    if full_rank:
        value, slope = phi(0.0)
        lower = -value / slope
    if not full_rank and alpha == 0:
        alpha = max(0.001 * upper, (lower * upper) ** 0.5)
    for _ in range(10):
        if alpha < lower or alpha > upper:
            alpha = max(0.001 * upper, (lower * upper) ** 0.5)
        value, slope = phi(alpha)
        if value < 0:
            upper = alpha
        ratio = value / slope
        lower = max(lower, alpha - ratio)
        alpha -= (value + delta) * ratio / delta
        if abs(value) < 0.01 * delta:
            break
    p = -Vt.T.dot(suf / (s * s + alpha))
    return p * (delta / _norm(p)), alpha


def _to_bound(x: Vector, s: Vector, lower: Vector, upper: Vector) -> tuple[float, Vector]:
    """Largest t with ``x + t s`` in the box, and the signs of the bounds it hits first."""
    steps = np.full_like(x, np.inf)
    nz = s != 0
    with np.errstate(over="ignore"):
        steps[nz] = np.maximum((lower - x)[nz] / s[nz], (upper - x)[nz] / s[nz])
    t = float(np.min(steps))
    return t, (steps == t) * np.sign(s)


def _quadratic(J_h: NDArray, g_h: Vector, diag_h: Vector, s: Vector) -> float:
    """The quadratic model's change for the scaled step `s`."""
    Js = J_h.dot(s)
    return 0.5 * (float(Js.dot(Js)) + float((s * diag_h).dot(s))) + float(s.dot(g_h))


def _line_minimum(a: float, b: float, lo: float, hi: float, c: float = 0.0
                  ) -> tuple[float, float]:
    """Minimum of ``a t² + b t + c`` over [lo, hi]: (t, value)."""
    ts = [lo, hi]
    if a != 0 and lo < -0.5 * b / a < hi:
        ts.append(-0.5 * b / a)
    values = [t * (a * t + b) + c for t in ts]
    i = int(np.argmin(values))
    return ts[i], values[i]


def _select_step(x: Vector, p_h: Vector, *, J_h: NDArray, diag_h: Vector, g_h: Vector,
                 d: Vector, delta: float, lower: Vector, upper: Vector, theta: float
                 ) -> tuple[Vector, Vector, float]:
    """The trust-region step, its reflection off the bound, or the gradient step: the best.

    `p_h` is the trust-region step in the scaled variables (``d * p_h`` unscaled), `J_h`,
    `g_h`, `diag_h` the scaled Jacobian, gradient and Coleman-Li diagonal of the quadratic
    model, `theta` how close to a bound a step may go. Returns the step, the scaled step and
    the model's predicted reduction.
    """
    p = d * p_h
    if np.all((x + p >= lower) & (x + p <= upper)):
        return p, p_h, -_quadratic(J_h, g_h, diag_h, p_h)
    stride, hits = _to_bound(x, p, lower, upper)
    r_h = p_h.copy()
    r_h[hits != 0] *= -1
    r = d * r_h
    p, p_h = p * stride, p_h * stride
    # where the reflected direction leaves the trust region (the larger root) or the box
    a, b = float(r_h.dot(r_h)), float(p_h.dot(r_h))
    c = float(p_h.dot(p_h)) - delta**2
    q = -(b + math.copysign(math.sqrt(b * b - a * c), b))
    to_tr = max(q / a, c / q)
    to_bound = _to_bound(x + p, r, lower, upper)[0]
    r_stride = min(to_bound, to_tr)
    if r_stride > 0:
        r_lo = (1 - theta) * stride / r_stride
        r_hi = theta * to_bound if r_stride == to_bound else to_tr
    else:
        r_lo, r_hi = 0.0, -1.0
    r_value = math.inf
    if r_lo <= r_hi:
        Jr, Jp = J_h.dot(r_h), J_h.dot(p_h)
        qa = 0.5 * (float(Jr.dot(Jr)) + float((r_h * diag_h).dot(r_h)))
        qb = float(g_h.dot(r_h)) + float(Jp.dot(Jr)) + float((p_h * diag_h).dot(r_h))
        qc = 0.5 * float(Jp.dot(Jp)) + float(g_h.dot(p_h)) + 0.5 * float((p_h * diag_h).dot(p_h))
        t, r_value = _line_minimum(qa, qb, r_lo, r_hi, qc)
        r_h = p_h + t * r_h
        r = r_h * d
    p, p_h = p * theta, p_h * theta
    p_value = _quadratic(J_h, g_h, diag_h, p_h)
    ag_h = -g_h
    ag = d * ag_h
    to_tr = delta / _norm(ag_h)
    to_bound = _to_bound(x, ag, lower, upper)[0]
    Jg = J_h.dot(ag_h)
    t, ag_value = _line_minimum(0.5 * (float(Jg.dot(Jg)) + float((ag_h * diag_h).dot(ag_h))),
                                float(g_h.dot(ag_h)), 0.0,
                                theta * to_bound if to_bound < to_tr else to_tr)
    if p_value < r_value and p_value < ag_value:
        return p, p_h, -p_value
    if r_value < p_value and r_value < ag_value:
        return r, r_h, -r_value
    return ag * t, ag_h * t, -ag_value
