"""How far a resonance may move, and how far a shaper holds when it does.

``shift_tolerance`` of a candidate: the largest ``s`` such that its remaining vibration
stays within the allowance (Klipper's pick's remaining vibration + 0.1 percentage point)
on every copy of the spectra stretched in frequency by a factor in ``[1 - s, 1 + s]``
(the resonance moved by up to ``s``), over the test dampings; searched up to 20 % on
0.25 % steps. The expected drift ``shift`` is the identified main mode's frequency
interval (half width, relative) floored by :data:`REPEATABILITY`, the run-to-run spread
measured on the shared repeats; ``drift_vibration`` is the worst remaining vibration over
``[1 - shift, 1 + shift]``.

Eq. (1) depends on frequency and time through their product only, so a spectrum stretched by a
factor ``l`` is judged by stretching the shaper's times by ``l`` instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping.calibrate import firmwares, klipper
from inputshaping.shaper import Shaper

__all__ = ["DRIFT", "REPEATABILITY", "shift_tolerance"]

#: Run-to-run repeatability of a resonance frequency (relative), the floor of the expected drift.
#: Measured on the shared Voron repeats (``reproduce calibrate``, "repeatability"): over the 38
#: repeats of sessions of one axis (files < 1 h apart), |f / session median - 1| of Klipper's
#: fitted MZV frequency has median 0.6 %, 75th percentile 3.0 %, 90th 8.6 % (the multi-peaked
#: December 2021 sessions; without them 0.4 / 0.9 / 3.4 %). 1.5 %: above the typical spread
#: and the clean sessions' 75th percentile; the identified interval widens it where the data
#: say so.
REPEATABILITY = 0.015
#: The drift (relative) over which the recommendation must vibrate no more than Klipper's pick,
#: and LP-drift's design drift floor. Measured on the shared files: between two measurements of
#: one axis, Klipper's fitted MZV frequency moves by 6 % at the median and 11 % at the 75th
#: percentile days apart (median 6 %, p75 10 % within a session, December 2021 included).
#: Of the drifts 0, 3, 6 and 10 % only 10 % kept LP-drift within Klipper's pick's + 0.1 pp on
#: every cross-validated column (``reproduce calibrate``); leaving each session out in turn,
#: the other sessions chose 10 % in 6 of 18 folds and no drift design at all in 12.
DRIFT = 0.10
_SHIFT_MAX = 0.2
_SHIFT_STEP = 0.0025
# the largest drift LP-drift is designed for
SHIFT_LP = 0.15


def stretched(shaper: Shaper, spectra: Sequence[Any], dampings: Sequence[float],
               factors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Worst remaining vibration over the spectra moved by each factor.

    Eq. (1) depends on frequency and time through their product only, so the shaper's times
    are stretched instead of the spectra (:func:`stretched_remaining`).
    """
    a, t = firmwares.parts(shaper)
    return stretched_remaining(a, t, spectra, dampings, factors)


def stretched_remaining(a: NDArray[np.float64], t: NDArray[np.float64], spectra: Sequence[Any],
                        dampings: Sequence[float], factors: ArrayLike) -> NDArray[np.float64]:
    """Klipper's worst remaining vibration of impulses a, t with their times stretched.

    The numbers of ``klipper.worst_remaining(a, factors[:, None] * t, spectra, dampings)`` (to
    rounding). Factors on an even grid ``l0 + k h`` (all but a few, as the drift checks have
    them) are summed by blocks: with ``q = w (-z (t_n - t) + j sqrt(1 - z²) t)`` and
    ``k = m J + r``, ``exp((l0 + k h) q) = exp(l0 q) exp(J h q)^m exp(h q)^r`` (powers by
    repeated products, at most ``sqrt(k_max)`` of them): three exponentials per bin and
    impulse serve every factor, and the sums over the impulses are one complex matrix product
    per bin; other factors directly.

    Parameters
    ----------
    a, t : ndarray
        Amplitudes and times (s) of the impulses, 1-D.
    spectra : sequence of (ndarray, ndarray)
        Klipper-normalized spectra (bins up to 200 Hz).
    dampings : sequence of float
        Test dampings.
    factors : array_like
        The stretch factors (> 0), 1-D.

    Returns
    -------
    ndarray
        The worst remaining vibration at each factor.
    """
    factors = np.asarray(factors, dtype=float)
    out = np.empty(factors.size)
    on, k, low, step = _grid(factors)
    if not on.all():
        out[~on] = klipper.worst_remaining(a, factors[~on, None] * t[None, :], spectra, dampings)
    if not on.any():
        return out
    k = k[on]
    n_block = max(1, math.isqrt(int(k.max())) + 1)                     # J
    n_start = int(k.max()) // n_block + 1                               # M
    tau = t[-1] - t
    worst = np.zeros(k.size)
    for f, p in spectra:
        threshold = p.max() / klipper.VIBRATION_REDUCTION
        # bins at or below the threshold add nothing when V <= 1 (non-negative impulses)
        above = p > threshold if np.all(a >= 0) else np.ones(p.shape, dtype=bool)
        total = np.maximum(p - threshold, 0.0).sum()
        w = 2.0 * math.pi * f[above]
        for z in dampings:
            q = w[:, None] * (-z * tau + 1j * math.sqrt(1.0 - z * z) * t)        # (K, n)
            first = _powers(np.exp(low * q) * a, np.exp(n_block * step * q), n_start)
            then = _powers(np.ones_like(q), np.exp(step * q), n_block)
            v = np.abs(first @ then.transpose(0, 2, 1)).reshape(w.size, -1)[:, k] / a.sum()
            worst = np.maximum(worst, np.maximum(v * p[above][:, None] - threshold, 0.0)
                               .sum(axis=0) / total)
    out[on] = worst
    return out


def shift_tolerance(shaper: Shaper, spectra: Sequence[Any], allowance: float,
                    dampings: Sequence[float] = klipper.TEST_DAMPINGS) -> float:
    """The largest drift ``s`` over which a shaper holds a remaining-vibration allowance.

    Parameters
    ----------
    shaper : Shaper
        An impulse shaper.
    spectra : sequence of (ndarray, ndarray)
        Klipper-normalized spectra (bins up to 200 Hz).
    allowance : float
        Remaining vibration allowed (fraction).
    dampings : sequence of float, optional
        Test dampings.

    Returns
    -------
    float
        ``s`` in [0, 0.2] on 0.25 % steps: the remaining vibration stays <= `allowance` for
        every stretch factor in ``[1 - s, 1 + s]`` (0 if it fails on the spectra as measured).
    """
    s = np.arange(0.0, _SHIFT_MAX + _SHIFT_STEP / 2, _SHIFT_STEP)
    factors = np.concatenate([1.0 - s, 1.0 + s[1:]])
    r = stretched(shaper, spectra, dampings, factors)
    worst = np.maximum(r[:s.size], np.concatenate([r[:1], r[s.size:]]))
    bad = np.flatnonzero(worst > allowance)
    if not bad.size:
        return float(s[-1])
    return float(s[bad[0] - 1]) if bad[0] > 0 else 0.0


def _powers(first: NDArray[np.complex128], ratio: NDArray[np.complex128], n: int
            ) -> NDArray[np.complex128]:
    """``first ratio^m`` for m < n, shape (K, n, impulses): at most a dozen products each."""
    out = np.empty((first.shape[0], n, first.shape[1]), dtype=complex)
    out[:, 0] = first
    for m in range(1, n):
        out[:, m] = out[:, m - 1] * ratio
    return out


def _grid(factors: NDArray[np.float64]
          ) -> tuple[NDArray[np.bool_], NDArray[np.intp], float, float]:
    """(on the grid, index k, l0, h) of factors ``l0 + k h`` (within 1e-9 h).

    The grid's step is the median gap and it passes through the median factor, so a few
    factors off it (the ends of a drift) do not move it. Fewer than 5 distinct factors are
    left to the direct sum (no grid), and so is a grid whose span holds more than four times
    as many steps as it has factors (memory and time grow with the span).
    """
    u = np.unique(factors)
    if u.size < 5:
        return np.zeros(factors.size, dtype=bool), np.zeros(factors.size, dtype=np.intp), 0.0, 0.0
    step, middle = float(np.median(np.diff(u))), float(u[u.size // 2])
    x = (factors - middle) / step
    k = np.rint(x)
    on = np.abs(x - k) <= 1e-9
    low, high = k[on].min(), k[on].max()
    if high - low + 1 > 4 * np.count_nonzero(on) + 16:
        # a sparse grid (a few factors far apart on a fine step) gains nothing
        return np.zeros(factors.size, dtype=bool), np.zeros(factors.size, dtype=np.intp), 0.0, 0.0
    return on, (k - low).astype(np.intp), middle + low * step, step
