"""Rates a candidate on measured spectra: Klipper's metrics, drift, band and box.

:class:`Rater` holds the spectra, the test dampings, the identified main mode and boxes, and
(once Klipper's pick is known) the allowance and the drift the policy compares against; calling
it makes a :class:`~.result.Rated`. The worst V in the boxes (only reported) is filled in for
all candidates at once (:meth:`Rater.with_box_worst`, one stacked evaluation).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from inputshaping.calibrate import firmwares, klipper
from inputshaping.calibrate.drift import shift_tolerance, stretched
from inputshaping.calibrate.policy import VIBRATION_SLACK
from inputshaping.calibrate.result import Rated
from inputshaping.judge import worst_each
from inputshaping.shaper import Shaper

_VTOL = 0.05


class Rater:
    """Rates shapers on the spectra with Klipper's metrics and our robustness metrics."""

    def __init__(self, spectra: Sequence[Any], dampings: Sequence[float],
                 main: tuple[float, float], boxes: Sequence[Any], shift: float):
        self.spectra, self.dampings = list(spectra), tuple(dampings)
        self.main, self.boxes, self.shift = main, tuple(boxes), shift
        self.allowance = math.nan
        self.factors = self.reference_drift = np.zeros(0)

    def __call__(self, name: str, shaper: Shaper, kl: dict[str, Any] | None = None) -> Rated:
        """`shaper` rated as the candidate `name` (`kl`: its Klipper type, frequency, damping)."""
        a, t = firmwares.parts(shaper)
        each = tuple(float(klipper.worst_remaining(a, t, [sp], self.dampings))
                     for sp in self.spectra)
        vib = max(each)
        smooth = firmwares.smoothing(shaper)
        f0, z0 = self.main
        width = _band_width(shaper, f0, z0)
        drift = float(stretched(shaper, self.spectra, self.dampings,
                                 1.0 + self.shift * np.linspace(-1.0, 1.0, 9)).max())
        tol = excess = math.nan
        if math.isfinite(self.allowance):
            tol = shift_tolerance(shaper, self.spectra, self.allowance, self.dampings)
            excess = self.excess(shaper)
        named = firmwares.renamed(shaper, name)
        return Rated(name, named, vib, smooth, firmwares.max_accel(shaper),
                     klipper.score(vib, smooth), shaper.duration,
                     getattr(shaper, "n_impulses", 0),
                     firmwares.accepted(named, kl is not None), width, math.nan, kl, tol, drift,
                     each, excess)

    def with_tolerance(self, r: Rated) -> Rated:
        """`r` with its shift_tolerance and drift_excess now that the reference is known."""
        return replace(r, shift_tolerance=shift_tolerance(r.shaper, self.spectra,
                                                          self.allowance, self.dampings),
                       drift_excess=self.excess(r.shaper))

    def with_box_worst(self, rated: Sequence[Rated]) -> list[Rated]:
        """`rated` with their box_worst: every candidate in every box in one evaluation."""
        if not self.boxes:
            return list(rated)
        worst = worst_each([r.shaper for r in rated], self.boxes, definition="eq1").max(axis=1)
        return [replace(r, box_worst=float(w)) for r, w in zip(rated, worst, strict=True)]

    def excess(self, shaper: Shaper) -> float:
        """Largest excess of the remaining vibration over the reference's within the drift."""
        ours = stretched(shaper, self.spectra, self.dampings, self.factors)
        return float((ours - self.reference_drift).max())

    def reference_set(self, ref: Rated, drift: float) -> None:
        """Fix the reference: the allowance, the drift and its vibration over the drift."""
        self.allowance = ref.vibration + VIBRATION_SLACK
        self.factors = 1.0 + drift * np.linspace(-1.0, 1.0, 17)
        self.reference_drift = stretched(ref.shaper, self.spectra, self.dampings,
                                          self.factors)


def _band_width(shaper: Shaper, frequency: float, damping: float) -> float:
    """Relative width of the contiguous band around `frequency` where V <= 5 % (eq. 1)."""
    from inputshaping.sensitivity import residual_vibration

    r = np.linspace(0.2, 3.0, 1401)
    ok = residual_vibration(shaper, r * frequency, damping, definition="eq1") <= _VTOL
    i = int(np.argmin(np.abs(r - 1.0)))
    if not ok[i]:
        return 0.0
    bad = np.flatnonzero(~ok)
    lo = bad[bad < i]
    hi = bad[bad > i]
    r_lo = r[lo[-1] + 1] if lo.size else r[0]
    r_hi = r[hi[0] - 1] if hi.size else r[-1]
    return float(r_hi - r_lo)
