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

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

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
    are stretched instead of the spectra.
    """
    a, t = firmwares.parts(shaper)
    return klipper.worst_remaining(a, factors[:, None] * t[None, :], spectra, dampings)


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
