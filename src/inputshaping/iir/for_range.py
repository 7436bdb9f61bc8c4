"""The fastest-settling band-stop for a frequency range.

:func:`iir_for_range` places band edges so the undamped V <= vtol region is the range, then
searches orders and attenuations for the shortest settling.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.iir.bandstop import MAX_DB, check_band, check_order, digital_zpk, iir_bandstop
from inputshaping.iir.filter import SosShaper

__all__ = ["iir_for_range"]

# the highest order iir_for_range searches up to
_MAX_SEARCH_ORDER = 60


def _prototype_edge(family: str, n: int, a_db: float, vtol: float) -> float:
    """Prototype frequency Omega_v where the low-pass magnitude falls to vtol (closed form)."""
    if family == "butter":
        return (1.0 / vtol**2 - 1.0) ** (1.0 / (2 * n))
    eps = 1.0 / math.sqrt(10.0 ** (a_db / 10.0) - 1.0)
    t = vtol / (eps * math.sqrt(1.0 - vtol**2))
    return 1.0 / math.cosh(math.acosh(max(t, 1.0)) / n)


def _edges_for(range_hz: tuple[float, float], omega_v: float, fs: float) -> tuple[float, float]:
    """Band edges whose V <= vtol region is exactly the range (undamped, prewarped)."""
    k = 2.0 * fs
    w_lo, w_hi = (k * math.tan(math.pi * f / fs) for f in range_hz)
    w0_sq, dw = w_lo * w_hi, omega_v * (w_hi - w_lo)
    w1 = (-dw + math.sqrt(dw * dw + 4.0 * w0_sq)) / 2.0
    w2 = w1 + dw
    return (fs / math.pi * math.atan(w1 / k), fs / math.pi * math.atan(w2 / k))


def _zpk(family: str, n: int, a_db: float, edges: tuple[float, float], fs: float
         ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Zeros and poles in z of the band-stop :func:`iir_bandstop` builds (to rounding)."""
    if family == "cheby2":
        z, p, _ = digital_zpk(n, a_db, edges, fs, prewarp=True, k=2.0 * fs)
        return z, p
    from scipy import signal

    z, p, _ = signal.butter(n // 2, edges, "bandstop", fs=fs, output="zpk")
    return np.asarray(z, dtype=complex), np.asarray(p, dtype=complex)


def _zpk_worst(zeros: NDArray[np.complex128], poles: NDArray[np.complex128],
               at: NDArray[np.complex128]) -> float:
    """Largest ``|H(e)| / H(1)`` over the points e of the z-plane, from the roots alone."""
    num, den = np.ones_like(at), np.ones_like(at)
    for root in zeros:  # a loop over the few roots, each step over every point
        num *= at - root
    for root in poles:
        den *= at - root
    dc = abs(np.prod(1.0 - zeros) / np.prod(1.0 - poles))
    return float(np.max(np.abs(num) / np.abs(den))) / dc


def iir_for_range(frequency_range: tuple[float, float], vtol: float, fs: float,
                  family: str = "cheby2", *, damping: float = 0.0, max_order: int = 10,
                  attenuations_db: ArrayLike = (0.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0)
                  ) -> SosShaper:
    """The fastest-settling band-stop that keeps V <= vtol over a frequency range.

    For each even order up to `max_order` (and for Chebyshev II each extra attenuation above
    the least that meets `vtol`), the band edges are placed in closed form so that the region
    where ``|H| <= vtol`` is exactly `frequency_range` (prewarped, undamped modes); a damped
    target is met by tightening the tolerance by bisection until V <= vtol holds on a dense
    grid over the range at `damping`. The candidate whose shaped step settles to 1 % soonest
    wins (ties to the lower order).

    Parameters
    ----------
    frequency_range : (float, float)
        Mode frequencies to suppress, Hz, ``0 < low < high < fs / 2``.
    vtol : float
        Residual vibration tolerance, in (0, 1).
    fs : float
        Sampling rate in Hz, > 0.
    family : {"cheby2", "butter"}
        The family searched.
    damping : float, optional
        Damping ratio of the modes, in [0, 1).
    max_order : int, optional
        Largest band-stop order tried (even, >= 2).
    attenuations_db : array_like, optional
        Extra attenuation (dB above the least) tried for Chebyshev II.

    Returns
    -------
    SosShaper
        ``design`` holds the range, vtol, the chosen order and edges, the 1 % settling time,
        the overshoot and undershoot of the shaped step, the largest V over the range and the
        number of candidates tried.

    Raises
    ------
    DesignError
        When no candidate meets the tolerance.
    """
    from inputshaping.response import step_costs
    from inputshaping.sensitivity import poles, residual_vibration

    fs = check.positive("fs", fs)
    f_lo, f_hi = check_band(frequency_range, fs, "frequency_range")
    vt = check.fraction("vtol", vtol)
    z = check.damping(damping)
    family = check.choice("family", family, ("cheby2", "butter"))
    top = check_order(max_order, "max_order", _MAX_SEARCH_ORDER)
    extras = check.finite_array("attenuations_db", attenuations_db, ndim=1)
    if extras.size == 0 or np.any(extras < 0):
        raise check.ParameterError("attenuations_db must be a non-empty list of values >= 0")
    grid = np.geomspace(f_lo, f_hi, 2001)
    # the modes' poles mapped to the z-plane: where the search reads V from the roots alone
    at = np.exp(poles(2.0 * math.pi * grid, np.full(grid.shape, z)) / fs)

    def design_point(n: int, extra: float, v_eff: float) -> tuple[float, tuple[float, float]]:
        """The attenuation and band edges of a candidate at tolerance v_eff."""
        a_db = -20.0 * math.log10(v_eff) + extra
        if a_db > MAX_DB:
            raise check.DesignError(f"attenuation {a_db:g} dB is beyond {MAX_DB:g} dB")
        edges = _edges_for((f_lo, f_hi), _prototype_edge(family, n // 2, a_db, v_eff), fs)
        if not 0 < edges[0] < edges[1] < fs / 2:
            raise check.DesignError("band edges fell outside (0, fs/2)")
        return a_db, edges

    def build(n: int, extra: float, v_eff: float) -> SosShaper:
        a_db, edges = design_point(n, extra, v_eff)
        return iir_bandstop(n, edges, fs, family=family, attenuation_db=a_db)

    def worst(s: SosShaper) -> float:
        if not s.is_stable:  # rounding at extreme attenuations; V means nothing then
            raise check.DesignError(f"{s.name} is unstable")
        return float(np.max(residual_vibration(s, grid, z)))

    def worst_of_roots(n: int, extra: float, v_eff: float) -> float:
        """V over the range of the design `build` gives, from its roots (no sections)."""
        zeros, ps = _zpk(family, n, *design_point(n, extra, v_eff), fs)
        if not np.max(np.abs(ps)) < 1.0:
            raise check.DesignError("unstable")
        return _zpk_worst(zeros, ps, at)

    best: tuple[float, Any, SosShaper, float] | None = None
    tried = 0
    for n in range(2, top + 1, 2):
        for extra in (extras if family == "cheby2" else np.zeros(1)):
            try:
                s = build(n, float(extra), vt)
                v = worst(s)
                if v > vt * (1 + 1e-9):
                    lo_v, hi_v = 1e-3 * vt, vt
                    for _ in range(40):
                        mid = math.sqrt(lo_v * hi_v)
                        if worst_of_roots(n, float(extra), mid) > vt:
                            hi_v = mid
                        else:
                            lo_v = mid
                    s = build(n, float(extra), lo_v)
                    v = worst(s)
            except check.DesignError:
                continue
            tried += 1
            if v > vt * (1 + 1e-9) or not s.is_stable:
                continue
            try:
                costs = step_costs(s)
            except check.DesignError:  # a step that never settles (rounding near z = 1)
                continue
            if best is None or costs.settling_1pct < best[0] - 1e-12:
                best = (costs.settling_1pct, costs, s, v)
    if best is None:
        raise check.DesignError(
            f"no {family} band-stop up to order {top} keeps V <= {vt:g} over "
            f"{f_lo:g}..{f_hi:g} Hz at damping {z:g}")
    t1, costs, s, v = best
    design = {**s.design, "frequency_range": [f_lo, f_hi], "vtol": vt, "damping": z,
              "frequency": math.sqrt(f_lo * f_hi), "settling_1pct": t1,
              "overshoot": costs.overshoot, "undershoot": costs.undershoot,
              "max_vibration": v, "candidates": tried}
    return SosShaper(s.sos, fs, name=f"{s.name} for {f_lo:g}-{f_hi:g} Hz", design=design)
