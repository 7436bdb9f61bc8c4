"""IIR shapers: digital command filters in second-order sections.

An IIR shaper is a digital filter ``H(z)`` held as second-order sections in scipy's layout
(``(n, 6)`` rows ``[b0, b1, b2, 1, a1, a2]``). It answers the questions every shaper answers: its
residual vibration on a mode of pole ``p`` is ``|H(exp(p / fs))| / |H(1)|`` (the ``"ratio"``
definition of :mod:`inputshaping.sensitivity`, through :meth:`SosShaper.transfer`), it shapes a
sampled command, and its step costs are in :mod:`inputshaping.response`.

:func:`cheby2_bandstop` is the Chebyshev II band-stop of the crane paper (Noh & Park 1999,
eq. 10-13) written out step by step; :func:`iir_bandstop` gives other families through scipy;
:func:`quantize` rounds coefficients as a paper prints them or firmware stores them and reports
what that does; :func:`iir_for_range` picks the fastest-settling band-stop for a frequency range.

An unstable filter is never simulated silently: :meth:`SosShaper.shape` raises
:class:`UnstableFilterError` unless asked explicitly, and :meth:`SosShaper.transfer` (hence
``residual_vibration``) warns with :class:`UnstableFilterWarning`, because the ratio assumes the
filter's own transient dies out.

The package holds one idea per file: :mod:`~inputshaping.iir.filter` (the filter object),
:mod:`~inputshaping.iir.bandstop` (the band-stop designs), :mod:`~inputshaping.iir.quantization`
and :mod:`~inputshaping.iir.for_range` (the design for a frequency range).
"""

from inputshaping.iir.bandstop import FAMILIES as FAMILIES
from inputshaping.iir.bandstop import cheby2_bandstop, iir_bandstop
from inputshaping.iir.bandstop import cheby2_prototype as cheby2_prototype
from inputshaping.iir.filter import (
    FrequencyResponse,
    SosShaper,
    UnstableFilterError,
    UnstableFilterWarning,
)
from inputshaping.iir.for_range import iir_for_range
from inputshaping.iir.quantization import Quantization, quantize

__all__ = [
    "FrequencyResponse",
    "Quantization",
    "SosShaper",
    "UnstableFilterError",
    "UnstableFilterWarning",
    "cheby2_bandstop",
    "iir_bandstop",
    "iir_for_range",
    "quantize",
]
