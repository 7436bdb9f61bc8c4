"""Damped second-order peaks fitted to a measured acceleration PSD (the spectrum method).

Model (the acceleration response of a base-excited structure to a swept excitation): the
accelerometer sees the commanded acceleration filtered by the modes,

    a(F) = a_cmd(F) * (1 + sum_k b_k r_k² / (1 - r_k² + 2j zeta_k r_k)),   r_k = F / f_k,

(one mode with b = 1 is the textbook base-excited oscillator (1 + 2j zeta r) / (1 - r² + 2j
zeta r)), the excitation's density is a power law c (F / 50 Hz)^p (Klipper's pulse test, whose
amplitude grows as accel_per_hz * F at 1 Hz/s, gives p = 2), and the sensor adds a white floor N:

    PSD(F) = c (F / 50)^p |1 + sum_k ...|² + N.

Welch's estimate is this density seen through the window: its expectation is the density convolved
with the window's spectral kernel |W|² (for a sweep too: each segment sees one excitation frequency,
smeared by the kernel). Bins about 1.5 Hz wide smear a 5 Hz wide peak enough to bias the damping
by 5 %, so the model is convolved with the Kaiser kernel before it is compared with the data.

The fit minimizes the squared difference of log PSD and log model over the band (the log makes
Welch's chi-squared scatter roughly the same on every bin). Parameters: log c, p, log N, then
(log f_k, log zeta_k, b_k) per mode.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from inputshaping._lsq import least_squares

F_REF = 50.0
N_GLOBAL = 3
PER_MODE = 3
DAMPING_LIMITS = (1e-4, 0.7)
# Modal gains b_k are >= 0 (modes in phase with the command, as in a base-excited chain, whose gains
# sum to 1) and bounded: a large b with a tilted baseline is another way to draw the same curve.
GAIN_MAX = 3.0


def kernel(bin_width: float, nperseg: int = 1024, beta: float = 6.0, per_bin: int = 4,
           half_bins: int = 3) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Offsets (Hz) and weights (summing to 1) of a Kaiser window's spectral kernel |W|²."""
    x, weight = _kernel_in_bins(int(nperseg), float(beta), int(per_bin), int(half_bins))
    return x * bin_width, weight.copy()


@functools.lru_cache(maxsize=16)
def _kernel_in_bins(nperseg: int, beta: float, per_bin: int, half_bins: int
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`kernel` with offsets in bins: built once per window (12 ms for 2048 samples)."""
    w = np.kaiser(nperseg, beta)
    x = np.arange(-half_bins * per_bin, half_bins * per_bin + 1) / per_bin  # in bins
    resp = np.exp(-2j * np.pi * np.outer(x, np.arange(nperseg)) / nperseg) @ w
    weight = np.abs(resp) ** 2
    return x, weight / weight.sum()


def bin_correlation(nperseg: int = 1024, beta: float = 6.0, lags: int = 4) -> NDArray[np.float64]:
    """Correlation of a Welch PSD's bins at lags ``0..lags`` (Kaiser window, 50 % overlap).

    For noise of locally flat density, segment periodograms at bins k apart and segments ``d``
    hops apart covary as ``|sum_n w_n w_(n + d D) exp(-2 pi i k n / N)|²`` (D = N/2); averaged
    over many segments, the correlation at lag k is that sum over d = -1, 0, 1 normalized at
    k = 0. For Kaiser beta 6 the lags sum (both sides) to 2.0 bins: fit residuals on
    neighbouring bins are not independent, and the window's noise bandwidth (1.47 bins) is not
    what a standard error must be inflated by.
    """
    power = _window_terms(nperseg, beta, lags)[1]
    return power / power[0]


def fit_covariance(J: NDArray[np.float64], resid: NDArray[np.float64],
                   rho: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Covariance of least-squares estimates from residuals correlated between bins, and its dof.

    The residuals have correlation ``rho[|i - j|]`` (Toeplitz, :func:`bin_correlation`) and a
    common variance estimated from the residuals themselves: the sandwich ``s² A R A^T`` (``A``
    the least-squares solve), with ``s²`` the residual sum of squares over its expectation
    ``tr((I - H) R)`` per unit variance. Returns the covariance and the effective degrees of
    freedom of ``s²`` (Satterthwaite: ``tr(M)² / tr(M²)``, ``M = (I - H) R``), for the t
    quantile of an interval.
    """
    n = resid.size
    lag = np.abs(np.subtract.outer(np.arange(n), np.arange(n)))
    R = np.where(lag < rho.size, rho[np.minimum(lag, rho.size - 1)], 0.0)
    A = np.linalg.pinv(J)
    M = R - J @ (A @ R)
    tr = float(np.trace(M))
    s2 = float(resid @ resid) / max(tr, 1e-300)
    dof = tr * tr / max(float(np.sum(M * M.T)), 1e-300)
    return s2 * (A @ R @ A.T), dof


def _window_terms(nperseg: int, beta: float, lags: int
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """|gamma_k| and |gamma_k|² + 2 |gamma_(D,k)|² of a Kaiser window at bin lags 0..lags."""
    w = np.kaiser(nperseg, beta)
    half = nperseg // 2
    lag_w = np.zeros(nperseg)
    lag_w[:nperseg - half] = w[:nperseg - half] * w[half:]
    norm = np.sum(w * w)
    amp = np.abs(np.fft.fft(w * w))[:lags + 1] / norm
    over = np.abs(np.fft.fft(lag_w))[:lags + 1] / norm
    return amp, amp**2 + 2 * over**2


def noise_floor(seg: NDArray[np.float64], cut: float = 4.0, iterations: int = 4
                ) -> NDArray[np.float64]:
    """Mean noise power per bin of segment periodograms (K, n) where a sweep excites few segments.

    Noise alone makes a bin's periodogram exponential (two degrees of freedom); the segments a
    sweep excites at that bin lie far above it. Started at median / ln 2, the estimate is the
    mean of the values below `cut` times itself, corrected for the truncation.
    """
    sigma2 = np.median(seg, axis=0) / np.log(2.0)
    keep = 1.0 - cut * np.exp(-cut) / (1.0 - np.exp(-cut))
    for _ in range(iterations):
        below = seg < cut * sigma2
        sigma2 = np.maximum(np.sum(seg * below, axis=0), 1e-300) / (
            np.maximum(np.count_nonzero(below, axis=0), 1) * keep)
    return sigma2


def welch_log_covariance(segments: NDArray[np.float64], nperseg: int, beta: float = 6.0,
                         lags: int = 3) -> NDArray[np.float64]:
    """Covariance of the log of a Welch mean over bins from its segments (K, axes, n).

    Each segment's periodogram at a bin is ``|A + N|²``: a deterministic part A (the swept
    excitation, different in every segment) and complex Gaussian noise N of power sigma² (from
    :func:`noise_floor`). Repeating the test with new noise, ``Var |A + N|² = 2 |A|² sigma² +
    sigma⁴``; bins k apart covary through the window (``|gamma_k|`` for the first term,
    ``|gamma_k|²`` plus the overlapping neighbours' share for the second). The axes' noises are
    independent; the log of the summed mean covaries as the sum over the mean squared.
    """
    K, n_ax, n = segments.shape
    amp, power = _window_terms(nperseg, beta, lags)
    total = segments.mean(axis=0).sum(axis=0)
    cov = np.zeros((n, n))
    for a in range(n_ax):
        seg = segments[:, a, :]
        if not np.any(seg):
            continue
        sigma2 = noise_floor(seg)
        sigma = np.sqrt(sigma2)
        det = np.sqrt(np.maximum(seg - sigma2, 0.0))
        for k in range(min(lags, n - 1) + 1):
            i = np.arange(n - k)
            cross = np.einsum("si,si->i", det[:, :n - k], det[:, k:]) / K
            c = (2 * cross * sigma[:n - k] * sigma[k:] * amp[k]
                 + sigma2[:n - k] * sigma2[k:] * power[k]) / K
            cov[i, i + k] += c
            if k:
                cov[i + k, i] += c
    return cov / np.outer(total, total)


def model_covariance(J: NDArray[np.float64], resid: NDArray[np.float64],
                     noise: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Covariance of least-squares estimates under a known residual covariance `noise`.

    ``A C A^T`` (``A`` the least-squares solve), multiplied by the misfit factor ``rss /
    tr((I - H) C)`` when the residuals exceed what the noise explains (a model that does not
    fit the data is not as sure as its noise says). Returns the covariance and that factor.
    """
    A = np.linalg.pinv(J)
    expected = float(np.trace(noise) - np.sum((J @ A) * noise.T))
    inflate = float(resid @ resid) / max(expected, 1e-300)
    return max(inflate, 1.0) * (A @ noise @ A.T), inflate


def _peaks_part(theta: NDArray[np.float64], pts: _Points) -> NDArray[np.float64]:
    """The density without its floor, ``c (F / 50)^p |1 + sum_k ...|²``: rows (..., P) -> (..., n).

    In real arithmetic (``b r² / D = b r² conj(D) / |D|²``), which numpy runs several times
    faster than complex division. A density is even in F, so the kernel's offsets below 0 Hz
    read it at |F|.
    """
    f = pts.at
    n_modes = (theta.shape[-1] - N_GLOBAL) // PER_MODE
    modes = theta[..., N_GLOBAL:N_GLOBAL + PER_MODE * n_modes].reshape(
        (*theta.shape[:-1], n_modes, PER_MODE))[..., None]  # (..., M, 3, 1)
    r = f * np.exp(-modes[..., 0, :])  # (..., M, n)
    r2 = r * r
    a = 1.0 - r2
    c = 2.0 * np.exp(modes[..., 1, :]) * r
    g = modes[..., 2, :] * r2 / (a * a + c * c)
    re = 1.0 + np.einsum("...mn,...mn->...n", g, a)
    im = np.einsum("...mn,...mn->...n", g, c)
    with np.errstate(over="ignore"):
        return np.exp(theta[..., :1] + theta[..., 1:2] * pts.log_f) * (re * re + im * im)


class _Points(NamedTuple):
    """Where a density is evaluated to be smeared onto the bins, and how (see :func:`_points`)."""

    at: NDArray[np.float64]
    log_f: NDArray[np.float64]  # log(|at| / F_REF)
    bins: int
    hop: int  # points between the windows of consecutive bins
    weights: NDArray[np.float64] | None  # None: no smearing, the points are the bins

    def smear(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Densities on the points (..., n_points) -> smeared onto the bins (..., n)."""
        if self.weights is None:
            return d
        d = np.ascontiguousarray(d)
        step = d.strides[-1]
        # the windows as a strided view (the ndarray constructor: as_strided costs 30 us a call)
        win = np.ndarray((*d.shape[:-1], self.bins, self.weights.size), dtype=d.dtype,
                         buffer=d, strides=(*d.strides[:-1], self.hop * step, step))
        return win @ self.weights


def _points(f: NDArray[np.float64], smear: tuple[NDArray, NDArray] | None) -> _Points:
    """The evaluation points of a density on bins `f` smeared by `smear` (a :func:`kernel`).

    Bins equally spaced by a whole number of the kernel's steps (a Welch PSD) share their
    points: one grid of ``per_bin * (n - 1) + offsets`` points, each bin a strided window of
    it; otherwise (bins rounded to 0.1 Hz, as Klipper writes them) every bin has its own points.
    A fit evaluates the model hundreds of times on the same bins: the points are built once.
    """
    f = np.ascontiguousarray(f, dtype=float)
    if smear is None:
        return _cached_points(f.tobytes(), None, None)
    offsets, weights = (np.ascontiguousarray(v, dtype=float) for v in smear)
    return _cached_points(f.tobytes(), offsets.tobytes(), weights.tobytes())


@functools.lru_cache(maxsize=8)
def _cached_points(f_bytes: bytes, offsets_bytes: bytes | None, weights_bytes: bytes | None
                   ) -> _Points:
    f = np.frombuffer(f_bytes)
    if offsets_bytes is None or weights_bytes is None:
        at, hop, weights = f, 1, None
    else:
        offsets, weights = np.frombuffer(offsets_bytes), np.frombuffer(weights_bytes)
        step = offsets[1] - offsets[0]
        gaps = np.diff(f)
        per = round(float(gaps[0] / step)) if f.size > 1 else 0
        if per >= 1 and np.allclose(gaps, per * step, rtol=1e-12, atol=0.0):
            at = f[0] + offsets[0] + step * np.arange(per * (f.size - 1) + offsets.size)
            hop = per
        else:
            at, hop = (f[:, None] + offsets).ravel(), offsets.size
    log_f = np.log(np.maximum(np.abs(at), 1e-9) / F_REF)
    for a in (at, log_f):
        a.flags.writeable = False
    return _Points(at, log_f, f.size, hop, weights)


def log_model(theta: NDArray[np.float64], f: NDArray[np.float64],
              smear: tuple[NDArray, NDArray] | None = None) -> NDArray[np.float64]:
    """Log model PSD for parameter rows ``theta`` (..., P) on frequencies `f`, shape (..., n).

    With `smear` = :func:`kernel` output, the density is convolved with the window kernel.
    """
    theta = np.asarray(theta, dtype=float)
    floor = np.exp(theta[..., 2:3])
    pts = _points(f, smear)
    dens = pts.smear(_peaks_part(theta, pts))
    with np.errstate(over="ignore"):
        return np.log(dens + floor)


def _bounds(n_modes: int, band: tuple[float, float]) -> tuple[NDArray, NDArray]:
    lo = [-200.0, -4.0, -200.0] + [np.log(band[0]), np.log(DAMPING_LIMITS[0]), 0.0] * n_modes
    hi = [200.0, 8.0, 200.0] + [np.log(band[1]), np.log(DAMPING_LIMITS[1]), GAIN_MAX] * n_modes
    return np.array(lo), np.array(hi)


def half_power_damping(f: NDArray[np.float64], psd: NDArray[np.float64], f0: float) -> float:
    """Damping from the half-power width at max/2 of a power spectrum around `f0` (nan if none).

    The peak is the local maximum nearest `f0`; the crossings of half its height on each side
    are interpolated linearly; zeta = (f2 - f1) / (2 f_peak). Exact for a lightly damped mode's
    |H|² (a power, hence max/2 -- not max/sqrt(2), which gives about 0.65 of the damping).
    """
    i = int(np.argmin(np.abs(f - f0)))
    while 0 < i < f.size - 1 and (psd[i - 1] > psd[i] or psd[i + 1] > psd[i]):
        i += 1 if psd[i + 1] > psd[i] else -1
    half = psd[i] / 2.0
    left = np.flatnonzero(psd[:i] < half)
    right = np.flatnonzero(psd[i:] < half)
    if not left.size or not right.size:
        return float("nan")
    a, b = left[-1], i + right[0]
    f1 = np.interp(half, [psd[a], psd[a + 1]], [f[a], f[a + 1]])
    f2 = np.interp(half, [psd[b], psd[b - 1]], [f[b], f[b - 1]])
    return float((f2 - f1) / (2.0 * f[i]))


def _start(f: NDArray, logp: NDArray, theta: NDArray | None, smear) -> NDArray:
    """Start for one more mode than `theta` has: at the largest positive residual."""
    if theta is None:
        floor = np.log(np.percentile(np.exp(logp), 5)) - 1.0
        base = np.median(logp - 2.0 * np.log(f / F_REF)) - 1.0
        resid = logp - base - 2.0 * np.log(f / F_REF)
        head = np.array([base, 2.0, floor])
        b0 = 1.0
    else:
        resid = logp - log_model(theta, f, smear)
        head = theta
        b0 = 0.3
    i = int(np.argmax(resid))
    psd = np.exp(resid)
    z0 = half_power_damping(f, psd, f[i])
    z0 = float(np.clip(z0 if np.isfinite(z0) else 0.05, 0.01, 0.3))
    return np.concatenate([head, [np.log(f[i]), np.log(z0), b0]])


def fit(f: NDArray[np.float64], logp: NDArray[np.float64], n_modes: int,
        band: tuple[float, float], theta0: NDArray, *, smear=None) -> NDArray[np.float64]:
    """Least-squares fit of `n_modes` peaks to the log PSD; returns the parameter vector."""
    lo, hi = _bounds(n_modes, band)
    x0 = np.clip(theta0, lo + 1e-9, hi - 1e-9)
    # tolerances 1e-6: the parameters move by ~1 % of their standard errors after that; a fit
    # that has not converged in 60 steps is a poor start (the other start of its order wins)
    return least_squares(lambda th: log_model(th, f, smear) - logp,
                         lambda th: jacobian(th, f, smear), x0, lo, hi, max_nfev=60,
                         ftol=1e-6, xtol=1e-6)


def mode_effect(theta: NDArray[np.float64], f: NDArray[np.float64], smear=None
                ) -> NDArray[np.float64]:
    """Largest change of the log model over `f` when each mode is removed (b_k = 0)."""
    full = log_model(theta, f, smear)
    out = []
    for k in range((theta.size - N_GLOBAL) // PER_MODE):
        th = theta.copy()
        th[N_GLOBAL + PER_MODE * k + 2] = 0.0
        out.append(np.max(np.abs(full - log_model(th, f, smear))))
    return np.array(out)


def _rss(theta: NDArray, f: NDArray, logp: NDArray, smear) -> float:
    return float(np.sum((log_model(theta, f, smear) - logp) ** 2))


def _bic(rss: float, n: int, p: int) -> float:
    # a model that fits exactly (a flat spectrum) has rss 0: floor it, as the data's precision does
    return n * np.log(max(rss / n, 1e-24)) + p * np.log(n)


def fit_null(f: NDArray[np.float64], logp: NDArray[np.float64], band: tuple[float, float], *,
             smear=None) -> tuple[NDArray, float]:
    """The model without any peak (power-law excitation and floor): (theta, BIC)."""
    start = _start(f, logp, None, smear)[:N_GLOBAL]
    theta = fit(f, logp, 0, band, start, smear=smear)
    rss = float(np.sum((log_model(theta, f, smear) - logp) ** 2))
    return theta, _bic(rss, f.size, theta.size)


def fit_orders(f: NDArray[np.float64], logp: NDArray[np.float64], max_modes: int,
               band: tuple[float, float], *, smear=None, prune: bool = True
               ) -> list[tuple[NDArray, float]]:
    """Fits with 1..max_modes peaks, each started from the previous; (theta, BIC) each.

    With `prune`, an order stops the search when one of its modes changes the model by less than
    a factor 2
    anywhere or sits at a damping limit: such a "mode" fits a ripple of the excitation, not a
    resonance (the BIC alone keeps adding them when the misfit is systematic).
    """
    out = []
    theta = None
    n = f.size
    for m in range(1, max_modes + 1):
        if N_GLOBAL + PER_MODE * m >= n - 2:
            break
        start = _start(f, logp, theta, smear)
        theta = fit(f, logp, m, band, start, smear=smear)
        if m > 1:  # the previous order's tilt and level can hold the fit in a local minimum
            start[:N_GLOBAL] = _start(f, logp, None, smear)[:N_GLOBAL]
            fresh = fit(f, logp, m, band, start, smear=smear)
            if _rss(fresh, f, logp, smear) < _rss(theta, f, logp, smear):
                theta = fresh
        # sort by frequency so mode k means the same thing in every refit
        order = np.argsort(theta[N_GLOBAL::PER_MODE])
        modes = theta[N_GLOBAL:].reshape(m, PER_MODE)[order]
        theta = np.concatenate([theta[:N_GLOBAL], modes.ravel()])
        z = np.exp(modes[:, 1])
        at_limit = np.any(z < 1.01 * DAMPING_LIMITS[0]) or np.any(z > 0.99 * DAMPING_LIMITS[1])
        if prune and m > 1 and (np.any(mode_effect(theta, f, smear) < np.log(2.0)) or at_limit):
            break
        out.append((theta, _bic(_rss(theta, f, logp, smear), n, theta.size)))
    return out


def jacobian(theta: NDArray[np.float64], f: NDArray[np.float64], smear=None
             ) -> NDArray[np.float64]:
    """Jacobian of :func:`log_model` for one parameter vector, shape (n, P), in closed form.

    With ``g_k = b_k r² / (1 - r² + 2j zeta_k r)`` and ``Z = 1 + sum_k g_k``, the density is
    ``E |Z|²``, ``E = c (F / 50)^p``; ``d|Z|² = 2 Re(conj(Z) dZ)`` with ``dg/dlog f_k = -2 b r²
    (1 + j zeta r) / den²``, ``dg/dlog zeta_k = -2j zeta b r³ / den²``, ``dg/db = r² / den``;
    each derivative is smeared by the kernel like the density, then divided by the model.
    """
    theta = np.asarray(theta, dtype=float)
    pts = _points(f, smear)
    grid, log_f = pts.at, pts.log_f
    modes = theta[N_GLOBAL:].reshape(-1, PER_MODE)
    zeta = np.exp(modes[:, 1:2])
    b = modes[:, 2:3]
    r = grid * np.exp(-modes[:, :1])  # (M, n)
    r2 = r * r
    inv = 1.0 / ((1.0 - r2) + 2j * zeta * r)
    g = r2 * inv
    z = 1.0 + (b * g).sum(axis=0)
    bgi = b * g * inv
    with np.errstate(over="ignore"):
        e = np.exp(theta[0] + theta[1] * log_f)
    d = np.empty((theta.size, grid.size))
    d[0] = e * (z.real**2 + z.imag**2)
    d[1] = d[0] * log_f
    d[2] = 0.0
    cz, two_e = np.conj(z), 2.0 * e
    per_mode = d[N_GLOBAL:].reshape(-1, PER_MODE, grid.size)  # rows written in place
    per_mode[:, 0] = two_e * (cz * (-2.0 * bgi * (1.0 + 1j * zeta * r))).real
    per_mode[:, 1] = two_e * (cz * (-2j * zeta * r * bgi)).real
    per_mode[:, 2] = two_e * (cz * g).real
    d = pts.smear(d)
    floor = math.exp(theta[2])
    total = d[0] + floor
    d[2] = floor
    return (d / total).T


def refit_batch(theta: NDArray[np.float64], f: NDArray[np.float64], logp: NDArray[np.float64],
                band: tuple[float, float], *, smear=None, iterations: int = 4,
                halvings: int = 6) -> NDArray[np.float64]:
    """Refit `theta` to every row of `logp` (B, n) at once by chord Gauss-Newton -> (B, P).

    Resampled spectra lie close to the measured one, so Newton steps with the Jacobian of the
    full fit (the chord method) converge to the refits: only residuals are evaluated per step,
    all resamples together in numpy. A step that raises a row's squared residual is halved (up
    to `halvings` times, then not taken): the chord step can overshoot on a resample far from
    the measured spectrum, and an overshoot must not pass for a refit.
    """
    n_modes = (theta.size - N_GLOBAL) // PER_MODE
    lo, hi = _bounds(n_modes, band)
    J = jacobian(theta, f, smear)
    solve = np.linalg.pinv(J)  # (P, n): least-squares step for any residual
    th = np.repeat(theta[None, :], logp.shape[0], axis=0)
    r = log_model(th, f, smear) - logp
    cost = np.einsum("ij,ij->i", r, r)
    for _ in range(iterations):
        step = r @ solve.T
        todo = np.arange(th.shape[0])
        t = 1.0
        for _ in range(halvings + 1):
            cand = np.clip(th[todo] - t * step[todo], lo, hi)
            rc = log_model(cand, f, smear) - logp[todo]
            cc = np.einsum("ij,ij->i", rc, rc)
            ok = cc <= cost[todo]
            done = todo[ok]
            th[done], r[done], cost[done] = cand[ok], rc[ok], cc[ok]
            todo = todo[~ok]
            if not todo.size:
                break
            t /= 2
    return th
