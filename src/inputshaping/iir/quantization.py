"""Quantized IIR coefficients: round as a paper prints them or firmware stores them.

:func:`quantize` rounds a filter's coefficients and reports what that does to its stability, DC
gain and attenuation (:class:`Quantization`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.iir.filter import SosShaper

__all__ = ["Quantization", "quantize"]


@dataclass(frozen=True, eq=False)
class Quantization:
    """A filter with rounded coefficients and what the rounding did.

    Attributes
    ----------
    shaper : SosShaper
        The rounded filter.
    original : SosShaper
        The filter before rounding.
    form : str
        ``"ba"`` (the transfer-function coefficients were rounded, as a paper prints them) or
        ``"sos"`` (each section's coefficients).
    step : float
        The rounding step, ``10^-decimals`` or ``2^-bits``.
    stable : bool
        Whether the rounded filter is stable.
    max_pole_radius : float
        Its largest pole modulus.
    dc_gain : float
        Its DC gain ``sum(b) / sum(a)`` of the rounded coefficients (inf or nan when they put
        a pole, or a pole and a zero, at z = 1).
    dc_gain_error : float
        ``dc_gain - original.dc_gain``.
    max_coefficient_error : float
        Largest change of a rounded coefficient.
    frequencies : numpy.ndarray
        Where the attenuation is reported (Hz).
    attenuation_db : numpy.ndarray
        ``-20 log10 |H(f)|`` of the rounded filter (formal when it is unstable).
    original_attenuation_db : numpy.ndarray
        The same for the original.
    """

    shaper: SosShaper
    original: SosShaper
    form: str
    step: float
    stable: bool
    max_pole_radius: float
    dc_gain: float
    dc_gain_error: float
    max_coefficient_error: float
    frequencies: NDArray[np.float64]
    attenuation_db: NDArray[np.float64]
    original_attenuation_db: NDArray[np.float64]

    def summary(self) -> str:
        """A few lines a user reads before deploying the rounded filter."""
        lines = [f"quantized ({self.form}, step {self.step:g}): "
                 f"{'stable' if self.stable else 'UNSTABLE'}, largest pole radius "
                 f"{self.max_pole_radius:.6g}",
                 f"DC gain {self.dc_gain:.6g} (error {self.dc_gain_error:+.3g})"]
        for f, a, a0 in zip(self.frequencies, self.attenuation_db,
                            self.original_attenuation_db, strict=True):
            lines.append(f"attenuation at {f:g} Hz: {a:.2f} dB (exact {a0:.2f} dB)")
        if not self.stable:
            lines.append("the rounded filter diverges: do not run it")
        return "\n".join(lines)


def _round(c: NDArray[np.float64], decimals: int | None, bits: int | None) -> NDArray[np.float64]:
    if decimals is not None:
        return np.round(c, decimals)
    scale = 2.0 ** bits
    return np.round(c * scale) / scale


def quantize(shaper: SosShaper, *, decimals: int | None = None, bits: int | None = None,
             form: str = "ba", frequencies: ArrayLike | None = None) -> Quantization:
    """Round a filter's coefficients and report stability, DC gain and attenuation.

    Parameters
    ----------
    shaper : SosShaper
        The filter.
    decimals : int, optional
        Round to this many decimal places (0..15), as a paper prints coefficients.
    bits : int, optional
        Instead, round to this many fractional bits (1..52), as fixed-point firmware stores
        them. Give exactly one of `decimals` and `bits`.
    form : {"ba", "sos"}
        Round the transfer-function coefficients (``a[0] = 1`` kept) or each section's.
    frequencies : array_like, optional
        Where to report the attenuation (Hz); default the design's nominal frequency and band
        edges when known.

    Returns
    -------
    Quantization

    Examples
    --------
    >>> import inputshaping as ish
    >>> cheb = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    >>> q = ish.quantize(cheb, decimals=4)  # the crane paper prints 4 decimals
    >>> q.stable, round(q.max_pole_radius, 4)
    (False, 1.0154)
    """
    if not isinstance(shaper, SosShaper):
        raise TypeError(f"quantize takes a SosShaper, got {type(shaper).__name__}")
    if (decimals is None) == (bits is None):
        raise check.ParameterError("give exactly one of decimals and bits")
    if decimals is not None:
        decimals = check.integer("decimals", decimals, 0, 15)
        step = 10.0 ** -decimals
    else:
        bits = check.integer("bits", bits, 1, 52)
        step = 2.0 ** -bits
    form = check.choice("form", form, ("ba", "sos"))
    if frequencies is None:
        d = shaper.design
        frequencies = [d["frequency"], *d.get("band", [])] if "frequency" in d else []
    f = check.finite_array("frequencies", frequencies, ndim=1)
    label = f"{shaper.name} ({form}, step {step:g})"
    design = {**shaper.design, "quantized": {"form": form, "step": step}}
    if form == "ba":
        b, a = shaper.ba()
        bq, aq = _round(b, decimals, bits), _round(a, decimals, bits)
        aq[0] = 1.0
        error = float(max(np.max(np.abs(bq - b)), np.max(np.abs(aq - a))))
        rounded = SosShaper.from_ba(bq, aq, shaper.fs, name=label, design=design)
        # from the rounded coefficients themselves: factoring them moves a root at z = 1
        with np.errstate(divide="ignore", invalid="ignore"):
            dc = float(bq.sum() / aq.sum())
        radius = float(np.max(np.abs(np.roots(aq)))) if aq.size > 1 else 0.0
    else:
        sq = _round(shaper.sos, decimals, bits)
        sq[:, 3] = 1.0
        error = float(np.max(np.abs(sq - shaper.sos)))
        rounded = SosShaper(sq, shaper.fs, name=label, design=design)
        dc, radius = rounded.dc_gain, rounded.max_pole_radius

    def attenuation(s: SosShaper) -> NDArray[np.float64]:
        with np.errstate(divide="ignore"):
            return -20.0 * np.log10(np.abs(s.frequency_response(f).response))

    return Quantization(rounded, shaper, form, step, radius < 1.0, radius, dc,
                        dc - shaper.dc_gain, error, f, attenuation(rounded),
                        attenuation(shaper))
