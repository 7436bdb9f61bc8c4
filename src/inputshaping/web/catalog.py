"""The shapers the designer offers: their parameters (for the page's controls) and builders.

Each kind designs its shaper for the system of the request (:class:`Context`) with the library's
own design function; the parameter ranges here only size the page's sliders, the design
functions check the values.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

from inputshaping import _validation as check


@dataclass(frozen=True)
class Context:
    """What every design may use: the nominal mode, the uncertainty box and the tolerance."""

    frequency: float
    damping: float
    frequency_range: tuple[float, float]
    damping_range: tuple[float, float]
    vtol: float


@dataclass(frozen=True)
class Param:
    """One design parameter: a number with the range of its slider, or a choice."""

    name: str
    label: str
    type: str
    default: float | int | str
    low: float = 0.0
    high: float = 0.0
    step: float = 0.0
    options: tuple[str, ...] = ()


@dataclass(frozen=True)
class Kind:
    """A shaper the page can design."""

    name: str
    label: str
    family: str
    params: tuple[Param, ...]
    build: Callable[[Context, Mapping[str, Any]], Any]

    def describe(self) -> dict[str, Any]:
        """The kind as JSON for the page (without the builder)."""
        return {"name": self.name, "label": self.label, "family": self.family,
                "params": [asdict(p) for p in self.params]}


# caps on the robust design's box and tolerance (a design then takes seconds, not minutes)
ROBUST_MAX_RATIO = 4.0
ROBUST_MAX_DAMPING = 0.3
ROBUST_MIN_VTOL = 0.02

_VTOL = Param("vtol", "hump height V_tol", "float", 0.05, 0.01, 0.2, 0.005)
_FS = Param("fs", "sampling rate [Hz]", "float", 100.0, 10.0, 2000.0, 10.0)
_ORDER = Param("order", "band-stop order", "int", 4, 2, 20, 2)
_ATTENUATION = Param("attenuation_db", "attenuation [dB]", "float", 20.0, 3.0, 60.0, 1.0)
_BAND = (Param("band_low", "band low [x f_n]", "float", 0.8, 0.2, 1.0, 0.01),
         Param("band_high", "band high [x f_n]", "float", 1.25, 1.0, 3.0, 0.01))


def _zv_family(n: int) -> Callable[[Context, Mapping[str, Any]], Any]:
    def build(c: Context, _: Mapping[str, Any]) -> Any:
        from inputshaping.impulse import zv_n

        return zv_n(c.frequency, c.damping, n)

    return build


def _mzv(c: Context, _: Mapping[str, Any]) -> Any:
    from inputshaping.impulse import mzv

    return mzv(c.frequency, c.damping)


def _ei(c: Context, p: Mapping[str, Any]) -> Any:
    from inputshaping.impulse import ei

    return ei(c.frequency, c.damping, vtol=p["vtol"], humps=p["humps"])


def _cv(c: Context, p: Mapping[str, Any]) -> Any:
    from inputshaping.robust import cv

    return cv(c.frequency, c.damping, humps=p["humps"], vtol=p["vtol"], along=p["along"])


def _robust(c: Context, _: Mapping[str, Any]) -> Any:
    from inputshaping.robust import robust

    # the linear programs grow with the box and with 1 / vtol: caps keep a design to seconds
    (f_lo, f_hi), z_hi = c.frequency_range, c.damping_range[1]
    if f_hi > ROBUST_MAX_RATIO * f_lo:
        raise check.ParameterError(
            f"box.frequency: for the robust shaper the box may span at most a factor "
            f"{ROBUST_MAX_RATIO:g}, got {f_lo:g}..{f_hi:g} Hz")
    if z_hi > ROBUST_MAX_DAMPING:
        raise check.ParameterError(f"box.damping: for the robust shaper at most "
                                   f"{ROBUST_MAX_DAMPING:g}, got {z_hi:g}")
    if c.vtol < ROBUST_MIN_VTOL:
        raise check.ParameterError(f"vtol: for the robust shaper at least {ROBUST_MIN_VTOL:g}, "
                                   f"got {c.vtol:g}")
    # the named candidates take as long again; the table compares the shapers the user picks
    return robust(c.frequency_range, c.damping_range, c.vtol, candidates=False).shaper


def _band(c: Context, p: Mapping[str, Any]) -> tuple[float, float]:
    return (check.positive("band_low", p["band_low"]) * c.frequency,
            check.positive("band_high", p["band_high"]) * c.frequency)


def _cheby2(c: Context, p: Mapping[str, Any]) -> Any:
    from inputshaping.iir import cheby2_bandstop

    return cheby2_bandstop(p["order"], p["attenuation_db"], _band(c, p), p["fs"])


def _iir(c: Context, p: Mapping[str, Any]) -> Any:
    from inputshaping.iir import iir_bandstop

    return iir_bandstop(p["order"], _band(c, p), p["fs"], family=p["family"],
                        attenuation_db=p["attenuation_db"], ripple_db=p["ripple_db"])


def _iir_box(c: Context, p: Mapping[str, Any]) -> Any:
    from inputshaping.iir import iir_for_range

    return iir_for_range(c.frequency_range, c.vtol, p["fs"], family=p["family"],
                         damping=c.damping)


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("zv", "ZV", "impulse", (), _zv_family(1)),
    Kind("zvd", "ZVD", "impulse", (), _zv_family(2)),
    Kind("zvdd", "ZVDD", "impulse", (), _zv_family(3)),
    Kind("mzv", "MZV", "impulse", (), _mzv),
    Kind("ei", "EI (1-3 humps)", "impulse",
         (_VTOL, Param("humps", "humps", "int", 1, 1, 3, 1)), _ei),
    Kind("cv", "CV (1-4 humps)", "impulse",
         (_VTOL, Param("humps", "humps", "int", 1, 1, 4, 1),
          Param("along", "humps along", "choice", "diagonal",
                options=("diagonal", "frequency"))), _cv),
    Kind("robust", "shortest robust for the box", "impulse", (), _robust),
    Kind("cheby2", "Chebyshev II band-stop (paper)", "iir",
         (_ORDER, _ATTENUATION, *_BAND, _FS), _cheby2),
    Kind("iir", "IIR band-stop (scipy families)", "iir",
         (Param("family", "family", "choice", "butter",
                options=("butter", "cheby1", "cheby2", "ellip", "notch")),
          _ORDER, *_BAND, _ATTENUATION,
          Param("ripple_db", "ripple [dB]", "float", 1.0, 0.1, 6.0, 0.1), _FS), _iir),
    Kind("iir_box", "IIR band-stop for the box", "iir",
         (Param("family", "family", "choice", "cheby2", options=("cheby2", "butter")), _FS),
         _iir_box),
)}


def params(kind: Kind, given: Mapping[str, Any]) -> dict[str, Any]:
    """The kind's parameters: defaults overridden by `given`; unknown names are an error."""
    names = [p.name for p in kind.params]
    unknown = sorted(set(given) - set(names))
    if unknown:
        allowed = ", ".join(names) or "none"
        raise check.ParameterError(
            f"unknown parameter(s) {', '.join(map(repr, unknown))} for {kind.name!r} "
            f"(allowed: {allowed})")
    out = {}
    for p in kind.params:
        value = given.get(p.name, p.default)
        if p.type == "int":  # orders and hump counts are capped at the slider's range
            value = check.integer(p.name, value, int(p.low), int(p.high))
        elif p.type == "choice":
            value = check.choice(p.name, value, p.options)
        out[p.name] = value
    return out
