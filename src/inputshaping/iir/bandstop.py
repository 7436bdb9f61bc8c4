"""Band-stop IIR designs: the crane paper's Chebyshev II and scipy's families.

:func:`cheby2_bandstop` is the Chebyshev II band-stop of Noh & Park 1999 (eq. 10-13) written out
step by step; :func:`iir_bandstop` gives the other families through scipy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from inputshaping import _validation as check
from inputshaping.iir.filter import SosShaper

__all__ = [
    "FAMILIES",
    "MAX_DB",
    "cheby2_bandstop",
    "cheby2_prototype",
    "check_attenuation",
    "check_band",
    "check_order",
    "iir_bandstop",
]

FAMILIES = ("cheby2", "butter", "cheby1", "ellip", "notch")
# Highest band-stop order (degree of H(z)).
_MAX_ORDER = 200
# Largest attenuation or ripple in dB (10^(-A/20) far below float64 precision past it), and
# the smallest (below it 10^(A/10) - 1 loses its digits; at 1e-310 dB it is 0 and the
# prototype divides by it).
MAX_DB = 300.0
# Smallest: below it 10^(A/10) - 1 loses its digits (and underflows to 0 near 1e-16 dB).
MIN_DB = 1e-3
# Lowest band edge as a fraction of fs: below it the bilinear poles crowd z = 1 and the
# sections lose their precision (DC gain off by 1e-5 at 3e-7, by 20 % at 3e-9).
_MIN_EDGE_RATIO = 1e-6


def check_order(order: Any, name: str = "order", high: int | None = None) -> int:
    """Validate a band-stop order: even, in 2..`high` (default the highest design order)."""
    n = check.integer(name, order, 2)
    if n % 2:
        raise check.ParameterError(
            f"{name} must be even (a band-stop has two poles per prototype pole), got {n}")
    top = _MAX_ORDER if high is None else high
    if n > top:
        raise check.ParameterError(f"{name} must be even, in 2..{top}, got {n}")
    return n


def check_band(band: Any, fs: float, name: str = "band") -> tuple[float, float]:
    """Validate band edges ``(low, high)`` in Hz: 0 < low < high < fs / 2, low not too small."""
    try:
        lo, hi = (check.finite(f"{name}[{i}]", v) for i, v in enumerate(band))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, check.ParameterError):
            raise
        raise check.ParameterError(f"{name} must be a pair (low, high) in Hz, got {band!r}"
                                   ) from None
    if not lo > 0:
        raise check.ParameterError(f"{name}[0] must be > 0 Hz, got {lo:g}")
    if not lo < hi:
        raise check.ParameterError(f"{name}[0] must be < {name}[1], got ({lo:g}, {hi:g})")
    if not hi < fs / 2:
        raise check.ParameterError(
            f"{name}[1] must be below the Nyquist frequency fs/2 = {fs / 2:g} Hz, got {hi:g}")
    if lo < _MIN_EDGE_RATIO * fs:
        raise check.ParameterError(
            f"{name}[0] must be >= fs * {_MIN_EDGE_RATIO:g} = {_MIN_EDGE_RATIO * fs:g} Hz "
            f"(below it the sections lose their precision; lower fs), got {lo:g}")
    return lo, hi


def check_attenuation(value: Any, name: str = "attenuation_db") -> float:
    """Validate an attenuation or ripple in dB, in [MIN_DB, MAX_DB]."""
    a = check.finite(name, value)
    if not a > 0:
        raise check.ParameterError(f"{name} must be > 0 dB, got {a:g}")
    if not MIN_DB <= a <= MAX_DB:
        raise check.ParameterError(f"{name} must be in [{MIN_DB:g}, {MAX_DB:g}] dB, got {a:g}")
    return a


def cheby2_prototype(n: int, attenuation_db: float
                     ) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
    """Analog Chebyshev II low-pass prototype (stop-band edge at 1 rad/s) by eq. (10)-(11).

    The Chebyshev I poles of eq. (10), ``s_k = -sinh(mu) sin(t_k) + j cosh(mu) cos(t_k)`` with
    ``t_k = (2k - 1) pi / (2n)``, ``mu = asinh(1 / eps) / n`` and
    ``eps = 1 / sqrt(10^(A / 10) - 1)`` (left half plane, k = 1..n), are inverted to give the
    Chebyshev II poles. Eq. (11) of the paper shows only poles; a Chebyshev II filter also has
    zeros, at ``+-j / cos(t_k)`` (the one at infinity dropped when n is odd).

    Parameters
    ----------
    n : int
        Prototype order, >= 1.
    attenuation_db : float
        Stop-band attenuation A in dB, > 0.

    Returns
    -------
    zeros, poles : numpy.ndarray
        In rad/s.
    gain : float
        Set so that ``H(0) = 1``.
    """
    n = check.integer("n", n, 1)
    a_db = check_attenuation(attenuation_db)
    eps = 1.0 / math.sqrt(10.0 ** (a_db / 10.0) - 1.0)
    mu = math.asinh(1.0 / eps) / n
    k = np.arange(1, n + 1)
    t = (2 * k - 1) * math.pi / (2 * n)
    finite_zero = 2 * k - 1 != n
    # sin and cos of t and pi - t differ in the last bit: mirror the upper half so the poles
    # come in exact conjugate pairs, and keep the middle pole of an odd order exactly real
    i = np.arange(n)
    mirror = np.minimum(i, n - 1 - i)
    sin_t = np.sin(t[mirror])
    cos_t = np.sign(n - 1 - 2 * i) * np.cos(t[mirror])
    cheb1 = -math.sinh(mu) * sin_t + 1j * math.cosh(mu) * cos_t
    poles = 1.0 / cheb1
    zeros = 1j / cos_t[finite_zero]
    gain = float(np.real(np.prod(-poles) / np.prod(-zeros)))
    return zeros, poles, gain


def _to_bandstop(roots: NDArray[np.complex128], w0: float, dw: float) -> NDArray[np.complex128]:
    """Roots of ``s^2 - (dw / r) s + w0^2`` for each low-pass root r (substitution eq. 12).

    The root of larger modulus is ``h + d`` with the sign of d chosen to avoid cancellation;
    the other is ``w0^2`` divided by it (their product), so both keep full precision even when
    ``|h| >> w0`` (a high attenuation, whose low-pass poles lie near the origin).
    """
    h = (dw / 2.0) / roots
    d = np.sqrt(h * h - w0 * w0)
    d = np.where((h.real * d.real + h.imag * d.imag) < 0, -d, d)
    big = h + d
    return np.concatenate([big, (w0 * w0) / big])


def cheby2_bandstop(order: int, attenuation_db: float, band: tuple[float, float], fs: float,
                    prewarp: bool = True, *, bilinear_k: float | None = None) -> SosShaper:
    """Chebyshev II digital band-stop by the crane paper's recipe (eq. 10-13).

    Steps: the Chebyshev II low-pass prototype of order ``order / 2``
    (:func:`cheby2_prototype`); the low-pass to band-stop substitution
    ``s -> dw s / (s^2 + w0^2)`` with ``w0^2 = w1 w2`` and ``dw = w2 - w1`` (eq. 12); the
    bilinear transform ``s = k (z - 1) / (z + 1)`` (eq. 13). With `prewarp` the analog edges are
    ``w_i = k tan(pi f_i / fs)``, so the digital stop band is exactly `band` and the result does
    not depend on k; without it ``w_i = 2 pi f_i`` and ``k = 2 fs`` (k = 2 / T).

    Equal to ``scipy.signal.cheby2(order // 2, attenuation_db, band, "bandstop", fs=fs)`` (to
    rounding) when `prewarp` is True.

    Parameters
    ----------
    order : int
        Band-stop order as the paper counts it (the degree of ``H(z)``): even, >= 2.
    attenuation_db : float
        Minimum stop-band attenuation in dB, > 0; the stop band is where ``|H| <= 10^(-A/20)``.
    band : (float, float)
        Stop-band edges in Hz, ``0 < band[0] < band[1] < fs / 2``.
    fs : float
        Sampling rate in Hz, > 0.
    prewarp : bool, optional
        Prewarp the band edges (default True).
    bilinear_k : float, optional
        The constant k of eq. (13), > 0; default ``2 fs``. Only matters without prewarping.

    Returns
    -------
    SosShaper
        With ``design`` holding the family, order, attenuation, band, prewarp, k and the
        nominal ``frequency`` (the band's geometric centre).

    Examples
    --------
    >>> import inputshaping as ish
    >>> f = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    >>> [round(float(c), 4) for c in f.ba()[1]]
    [1.0, -3.2825, 4.0637, -2.2769, 0.4956]
    """
    fs = check.positive("fs", fs)
    n = check_order(order)
    a_db = check_attenuation(attenuation_db)
    lo, hi = check_band(band, fs)
    k = 2.0 * fs if bilinear_k is None else check.positive("bilinear_k", bilinear_k)
    sos = signal.zpk2sos(*digital_zpk(n, a_db, (lo, hi), fs, prewarp=prewarp, k=k))
    design = {"family": "cheby2", "order": n, "attenuation_db": a_db, "band": [lo, hi],
              "prewarp": bool(prewarp), "bilinear_k": k, "frequency": math.sqrt(lo * hi),
              "damping": 0.0}
    return SosShaper(sos, fs, name=f"Cheby2-BS{n}", design=design)


def digital_zpk(n: int, a_db: float, band: tuple[float, float], fs: float, *, prewarp: bool,
                k: float) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
    """Zeros, poles (in z) and gain of :func:`cheby2_bandstop`, its inputs already checked.

    Without the second-order sections: a search over many designs (the crane paper's sampling
    rate) reads the polynomials from the roots at a tenth of the cost.
    """
    lo, hi = band
    z_lp, p_lp, k_lp = cheby2_prototype(n // 2, a_db)
    if prewarp:
        w1, w2 = k * math.tan(math.pi * lo / fs), k * math.tan(math.pi * hi / fs)
    else:
        w1, w2 = 2 * math.pi * lo, 2 * math.pi * hi
    w0, dw = math.sqrt(w1 * w2), w2 - w1
    z_bs = _to_bandstop(z_lp, w0, dw)
    missing = p_lp.size - z_lp.size          # zeros at infinity go to +-j w0
    z_bs = np.concatenate([z_bs, np.full(missing, 1j * w0), np.full(missing, -1j * w0)])
    p_bs = _to_bandstop(p_lp, w0, dw)
    k_bs = k_lp * float(np.real(np.prod(-z_lp) / np.prod(-p_lp)))
    z_d = (k + z_bs) / (k - z_bs)
    p_d = (k + p_bs) / (k - p_bs)
    # a product of ratios, which does not overflow at high orders or rates
    k_d = k_bs * float(np.real(np.prod((k - z_bs) / (k - p_bs))))
    return z_d, p_d, k_d


def iir_bandstop(order: int, band: tuple[float, float], fs: float, *, family: str = "cheby2",
                 attenuation_db: float = 20.0, ripple_db: float = 1.0) -> SosShaper:
    """A digital band-stop of one of the classic families, designed by scipy.

    Parameters
    ----------
    order : int
        Band-stop order (degree of ``H(z)``): even, >= 2; a notch has order 2.
    band : (float, float)
        Band edges in Hz, ``0 < band[0] < band[1] < fs / 2``. Their meaning follows scipy:
        stop-band edges for ``"cheby2"``, passband edges for ``"cheby1"`` and ``"ellip"``,
        -3 dB points for ``"butter"`` and ``"notch"`` (a notch at the geometric centre with
        ``Q = centre / (band[1] - band[0])``).
    fs : float
        Sampling rate in Hz, > 0.
    family : {"cheby2", "butter", "cheby1", "ellip", "notch"}
        The family.
    attenuation_db : float, optional
        Stop-band attenuation for ``"cheby2"`` and ``"ellip"`` (dB, > 0).
    ripple_db : float, optional
        Passband ripple for ``"cheby1"`` and ``"ellip"`` (dB, > 0).

    Returns
    -------
    SosShaper
    """
    fs = check.positive("fs", fs)
    family = check.choice("family", family, FAMILIES)
    n = check_order(order)
    lo, hi = check_band(band, fs)
    a_db = check_attenuation(attenuation_db)
    r_db = check_attenuation(ripple_db, "ripple_db")
    design: dict[str, Any] = {"family": family, "order": n, "band": [lo, hi],
                              "frequency": math.sqrt(lo * hi), "damping": 0.0}
    if family == "notch":
        if n != 2:
            raise check.ParameterError(f"order must be 2 for a notch, got {n}")
        q = math.sqrt(lo * hi) / (hi - lo)
        b, a = signal.iirnotch(math.sqrt(lo * hi), q, fs=fs)
        design["quality"] = q
        return SosShaper(signal.tf2sos(b, a), fs, name="Notch", design=design)
    if family == "cheby2":
        sos = signal.cheby2(n // 2, a_db, [lo, hi], "bandstop", fs=fs, output="sos")
        design["attenuation_db"] = a_db
    elif family == "butter":
        sos = signal.butter(n // 2, [lo, hi], "bandstop", fs=fs, output="sos")
    elif family == "cheby1":
        sos = signal.cheby1(n // 2, r_db, [lo, hi], "bandstop", fs=fs, output="sos")
        design["ripple_db"] = r_db
    else:
        if not r_db < a_db:
            raise check.ParameterError(
                f"ripple_db must be < attenuation_db for 'ellip', got {r_db:g} >= {a_db:g}")
        sos = signal.ellip(n // 2, r_db, a_db, [lo, hi], "bandstop", fs=fs, output="sos")
        design.update(attenuation_db=a_db, ripple_db=r_db)
    return SosShaper(sos, fs, name=f"{family.capitalize()}-BS{n}", design=design)
