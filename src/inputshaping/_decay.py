"""Damped sinusoids fitted to a free decay (the time-series method).

Model: ``y(t) = c + sum_k exp(-zeta_k w_k t) (A_k cos(w_dk t) + B_k sin(w_dk t))`` with
``w_k = 2 pi f_k`` and ``w_dk = w_k sqrt(1 - zeta_k²)``, white measurement noise. The matrix pencil
method gives the starting poles; a least-squares fit of all parameters follows, and its covariance
``s² (J^T J)^-1`` (``s²`` the residual variance) gives the standard errors. The log decrement of
successive peaks is the cross-check for the dominant mode.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

MAX_PENCIL = 400


def pencil_basis(y: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
    """Right singular vectors of the Hankel matrix of `y` (decimated) and the decimation step.

    Computed once per record: every model order reads its leading vectors.
    """
    step = max(1, y.size // MAX_PENCIL)
    x = y[::step][:MAX_PENCIL]
    H = np.lib.stride_tricks.sliding_window_view(x, x.size // 3 + 1)
    return np.linalg.svd(H, full_matrices=False)[2], step


def pencil_poles(basis: tuple[NDArray[np.float64], int], fs: float, n_modes: int
                 ) -> NDArray[np.complex128]:
    """Continuous poles (1/s) of `n_modes` damped modes plus a constant, by the matrix pencil."""
    vh, step = basis
    v = vh[: 2 * n_modes + 1].T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    s = np.log(z.astype(complex)) * fs / step
    # noise can push a lightly damped pole just outside the unit circle: keep it, as damped
    s = s[s.imag > 0]
    return np.where(s.real < 0, s, -1e-6 * s.imag + 1j * s.imag)


def model(theta: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``theta = [c, (f, zeta, A, B) per mode]`` evaluated at times `t`."""
    y = np.full(t.shape, theta[0])
    for k in range((theta.size - 1) // 4):
        f, z, a, b = theta[1 + 4 * k: 5 + 4 * k]
        f, z = abs(f), min(abs(z), 0.99)  # the unbounded solver may step through zero
        w = 2 * np.pi * f
        wd = w * np.sqrt(max(1 - z * z, 1e-12))
        with np.errstate(over="ignore"):
            env = np.exp(-z * w * t)
        y += env * (a * np.cos(wd * t) + b * np.sin(wd * t))
    return y


def jacobian(theta: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Derivatives of :func:`model` by each parameter, shape ``(t.size, theta.size)``.

    Exact for the model as written, including its folding of f and zeta to ``|f|`` and
    ``min(|zeta|, 0.99)`` (zero derivative where zeta is clipped).
    """
    jac = np.empty((t.size, theta.size))
    jac[:, 0] = 1.0
    for k in range((theta.size - 1) // 4):
        f_raw, z_raw, a, b = theta[1 + 4 * k: 5 + 4 * k]
        f, z = abs(f_raw), min(abs(z_raw), 0.99)
        w = 2 * np.pi * f
        q = np.sqrt(max(1 - z * z, 1e-12))
        phase = w * q * t
        with np.errstate(over="ignore"):
            env = np.exp(-z * w * t)
        ec, es = env * np.cos(phase), env * np.sin(phase)
        g = a * ec + b * es  # the mode's contribution
        dg = b * ec - a * es  # its derivative by the phase
        # d/df: the envelope's rate -z w t and the phase w q t both scale with f
        jac[:, 1 + 4 * k] = np.sign(f_raw) * 2 * np.pi * t * (q * dg - z * g)
        # d/dzeta: envelope rate -w t, phase w t dq/dzeta = -w t zeta / q
        dz = -w * t * (g + z / q * dg) if abs(z_raw) < 0.99 else np.zeros_like(t)
        jac[:, 2 + 4 * k] = np.sign(z_raw) * dz
        jac[:, 3 + 4 * k], jac[:, 4 + 4 * k] = ec, es
    return jac


def fit(t: NDArray[np.float64], y: NDArray[np.float64], fs: float, n_modes: int,
        basis: tuple[NDArray[np.float64], int]
        ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Fit `n_modes` damped sinusoids; returns (theta, covariance, residual rms).

    `basis` is :func:`pencil_basis` of ``y - mean(y)``.
    """
    poles = pencil_poles(basis, fs, n_modes)
    if poles.size < n_modes:
        raise ValueError("matrix pencil found too few oscillating poles")
    wn = np.abs(poles)
    f0, z0 = wn / (2 * np.pi), np.clip(-poles.real / wn, 1e-5, 0.9)

    def amplitudes(fz: NDArray, zz: NDArray) -> NDArray:
        cols = [np.ones_like(t)]
        for f, z in zip(fz, zz, strict=True):
            w = 2 * np.pi * f
            env = np.exp(-z * w * t)
            cols += [env * np.cos(w * np.sqrt(1 - z * z) * t),
                     env * np.sin(w * np.sqrt(1 - z * z) * t)]
        return np.linalg.lstsq(np.column_stack(cols), y, rcond=None)[0]

    # the n strongest of the pencil's oscillating poles (by their least-squares amplitude)
    lin = amplitudes(f0, z0)
    keep = np.sort(np.argsort(-np.hypot(lin[1::2], lin[2::2]))[:n_modes])
    f0, z0 = f0[keep], z0[keep]
    lin = amplitudes(f0, z0)
    theta0 = [lin[0]]
    for k in range(n_modes):
        theta0 += [f0[k], z0[k], lin[1 + 2 * k], lin[2 + 2 * k]]
    # MINPACK's Levenberg-Marquardt: unbounded (the pencil start is close), and free of the
    # dense SVD per step that makes the bounded solver slow on long records; the exact Jacobian
    # costs about two model evaluations where finite differences cost one per parameter
    # imported here: a spectrum's identify (and calibrate) need not import scipy.optimize
    from scipy.optimize import least_squares

    res = least_squares(lambda th: model(th, t) - y, theta0, jac=lambda th: jacobian(th, t),
                        method="lm", x_scale="jac")
    res.x[1::4], res.x[2::4] = np.abs(res.x[1::4]), np.abs(res.x[2::4])
    r = res.fun
    dof = max(y.size - res.x.size, 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(res.jac.T @ res.jac)
    return res.x, cov, float(np.sqrt(s2))


def log_decrement(t: NDArray[np.float64], y: NDArray[np.float64], frequency: float,
                  noise: float, offset: float) -> float:
    """Damping of the dominant mode from the decay of its peaks (nan if too few peaks).

    Local maxima of ``y - offset`` higher than 10 noise rms (lower ones are bent by the noise);
    the slope of log(peak) over time is ``-zeta w``, so zeta = -slope / (2 pi f) (exact for one
    mode, a check for several).
    """
    x = y - offset
    mid = x[1:-1]
    peaks = np.flatnonzero((mid > x[:-2]) & (mid >= x[2:]) & (mid > 10 * noise)) + 1
    if peaks.size < 3:
        return float("nan")
    slope = np.polyfit(t[peaks], np.log(x[peaks]), 1)[0]
    return float(-slope / (2 * np.pi * frequency))
