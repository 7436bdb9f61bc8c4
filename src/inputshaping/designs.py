"""The one registry of named designs: every list of designs in the package reads it.

Each :class:`Design` names a shaper, says which fields of the request's :class:`Context` (the
nominal mode, the uncertainty box, the tolerance) it reads, lists its own parameters
(:class:`Param`: physical units, Hz for frequencies, with the range of the designer's slider and
a help text) and builds the shaper with the library's design function. A design that is one
shape scaled to the frequency gives its 1 Hz ``form(damping, vtol)``; ``cheap`` marks a closed
form the designer serves at once; ``needs_fs`` a digital filter. ``candidates`` are the 1 Hz
designs :func:`~inputshaping.robust` places on a box (the named impulse shapers it compares with
its own). ``family`` is ``"impulse"``, ``"iir"`` or ``"smoother"`` (Kalico's six at their
``smoother_freq``, and the shortest smoother for a box).

The command line's design verbs, the designer's catalog and cheap set, study files,
``schedule(design=)``, ``time_varying(form=)``, robust()'s candidates and the figures' names
all read :data:`DESIGNS`.

>>> from inputshaping.designs import DESIGNS, Context
>>> d = DESIGNS["ei"]
>>> d.uses, [p.name for p in d.params]
(('frequency', 'damping'), ['vtol', 'humps'])
>>> d.build(Context(frequency=4.0, damping=0.03), params(d, {"humps": 2})).name
'EI2'
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from inputshaping import _validation as check
from inputshaping._deprecation import warn_renamed

if TYPE_CHECKING:  # the command line builds its parser from this registry without numpy
    from inputshaping.protocol import AnyShaper
    from inputshaping.shaper import Shaper

__all__ = ["CONTEXT_FIELDS", "DESIGNS", "IIR_FAMILIES", "KALICO_SMOOTHER_NAMES",
           "ROBUST_MAX_DAMPING", "ROBUST_MAX_RATIO", "ROBUST_MIN_VTOL", "Context", "Design",
           "Param", "cheap_names", "lookup", "names", "params", "robust_candidates"]

_NAN_PAIR = (math.nan, math.nan)


@dataclass(frozen=True)
class Context:
    """What every design may use: the nominal mode, the uncertainty box and the tolerance.

    A field a design does not read (see :attr:`Design.uses`) may be left at its NaN default.
    """

    frequency: float = math.nan
    damping: float = math.nan
    frequency_range: tuple[float, float] = _NAN_PAIR
    damping_range: tuple[float, float] = _NAN_PAIR
    vtol: float = math.nan


#: the fields of :class:`Context`, in the order a command line lists them
CONTEXT_FIELDS = ("frequency", "damping", "frequency_range", "damping_range", "vtol")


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
    # the range the design function enforces (the slider's is narrower), as JSON-schema
    # keywords for the API's schema: (("exclusiveMinimum", 0), ("exclusiveMaximum", 1))
    bounds: tuple[tuple[str, float], ...] = ()
    # a frequency in Hz whose default, low, high and step are multiples of the mode's
    # frequency (the designer's "x f" slider; :func:`params` turns the default into Hz)
    per_frequency: bool = False


Builder = Callable[[Context, Mapping[str, Any]], "AnyShaper"]
# a 1 Hz design from (damping, vtol): the form a design scales to any frequency
Form = Callable[[float, float], "Shaper"]
# a named 1 Hz design for robust() from the box's mid damping and vtol (the placed shaper it
# becomes is robust.Candidate)
NamedForm = tuple[str, Form]


@dataclass(frozen=True)
class Design:
    """A named shaper design: its parameters, what it reads of the context, its builder."""

    name: str
    label: str
    family: str
    params: tuple[Param, ...]
    build: Builder
    uses: tuple[str, ...] = ("frequency", "damping")
    candidates: tuple[NamedForm, ...] = ()
    #: the 1 Hz form ``(damping, vtol) -> Shaper`` (impulses at 1 Hz, scaled by 1 / f), where
    #: the design is one shape scaled to the frequency; None otherwise
    form: Form | None = None
    #: a closed form (or a tiny solve): the designer serves it at once, beside its event loop
    cheap: bool = False
    #: what the name stands for, in a figure's title ("" when the label says it)
    long_name: str = ""

    @property
    def needs_fs(self) -> bool:
        """Whether the design takes a sampling rate (a digital filter)."""
        return any(p.name == "fs" for p in self.params)

    def describe(self) -> dict[str, Any]:
        """The design as JSON for the page (without the builder).

        Its name is under ``"kind"``, the word a design request uses for it.
        """
        return {"kind": self.name, "label": self.label, "family": self.family,
                "params": [_slider(p) for p in self.params], "cheap": self.cheap,
                "needs_fs": self.needs_fs}


def _slider(p: Param) -> dict[str, Any]:
    """A parameter as the page's slider shows it (a per-frequency one in multiples of f)."""
    out = asdict(p)
    if p.per_frequency:
        out["label"] = p.label.replace("[Hz]", "[x f_n]")
    return out


# caps on the designer's robust design's box and tolerance (a design then takes seconds)
ROBUST_MAX_RATIO = 4.0
ROBUST_MAX_DAMPING = 0.3
ROBUST_MIN_VTOL = 0.02

_OPEN_UNIT = (("exclusiveMinimum", 0.0), ("exclusiveMaximum", 1.0))
_POSITIVE = (("exclusiveMinimum", 0.0),)
_DB = (("minimum", 1e-3), ("maximum", 300.0))  # iir's range for attenuation and ripple
_VTOL = Param("vtol", "hump height V_tol", "float", 0.05, 0.01, 0.2, 0.005, bounds=_OPEN_UNIT)
_FS = Param("fs", "sampling rate [Hz]", "float", 100.0, 10.0, 2000.0, 10.0, bounds=_POSITIVE)
_ORDER = Param("order", "band-stop order", "int", 4, 2, 20, 2)
_ATTENUATION = Param("attenuation_db", "attenuation [dB]", "float", 20.0, 3.0, 60.0, 1.0,
                     bounds=_DB)
_BAND = (Param("band_low", "band low [Hz]", "float", 0.8, 0.2, 1.0, 0.01, bounds=_POSITIVE,
               per_frequency=True),
         Param("band_high", "band high [Hz]", "float", 1.25, 1.0, 3.0, 0.01, bounds=_POSITIVE,
               per_frequency=True))


def _zv_family(n: int) -> Builder:
    def build(c: Context, _: Mapping[str, Any]) -> AnyShaper:
        from inputshaping.impulse import zv_n

        return zv_n(c.frequency, c.damping, n)

    return build


def _mzv(c: Context, _: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.impulse import mzv

    return mzv(c.frequency, c.damping)


def _mzv_form(z: float, _: float) -> Shaper:
    from inputshaping.impulse import mzv

    return mzv(1.0, z)


def _negative(c: Context, _: Mapping[str, Any], derivative: bool = False) -> AnyShaper:
    from inputshaping.negative import um_zv, um_zvd

    return (um_zvd if derivative else um_zv)(c.frequency, c.damping)


def _ei(c: Context, p: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.impulse import ei

    return ei(c.frequency, c.damping, vtol=p["vtol"], humps=p["humps"])


def _cv(c: Context, p: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.cv import cv

    return cv(c.frequency, c.damping, humps=p["humps"], vtol=p["vtol"], along=p["along"])


def _robust(c: Context, _: Mapping[str, Any]) -> AnyShaper:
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


def _kalico(name: str) -> Builder:
    def build(c: Context, _: Mapping[str, Any]) -> AnyShaper:
        from inputshaping.smoother import smoother

        return smoother(name, c.frequency)

    return build


def _smoother_box(c: Context, p: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.smoother_box import smoother_for_box

    return smoother_for_box(c.frequency_range, c.damping_range, c.vtol, p["degree"])


def _band(_: Context, p: Mapping[str, Any]) -> tuple[float, float]:
    return check.positive("band_low", p["band_low"]), check.positive("band_high", p["band_high"])


def _cheby2(c: Context, p: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.iir import cheby2_bandstop

    return cheby2_bandstop(p["order"], p["attenuation_db"], _band(c, p), p["fs"])


def _iir(c: Context, p: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.iir import iir_bandstop

    return iir_bandstop(p["order"], _band(c, p), p["fs"], family=p["family"],
                        attenuation_db=p["attenuation_db"], ripple_db=p["ripple_db"])


def _iir_box(c: Context, p: Mapping[str, Any]) -> AnyShaper:
    from inputshaping.iir import iir_for_range

    return iir_for_range(c.frequency_range, c.vtol, p["fs"], family=p["family"],
                         damping=c.damping)


def _zv_form(n: int) -> Form:
    def build(z: float, _: float) -> Shaper:
        from inputshaping.impulse import zv_n

        return zv_n(1.0, z, n)

    return build


def _ei_form(humps: int) -> Form:
    def build(z: float, vtol: float) -> Shaper:
        from inputshaping.impulse import ei

        return ei(1.0, z, vtol, humps)

    return build


def _cv_form(humps: int) -> Form:
    def build(z: float, vtol: float) -> Shaper:
        from inputshaping.cv import cv

        return cv(1.0, z, humps, vtol)

    return build


def _humped(name: str, form: Callable[[int], Form], humps: int) -> NamedForm:
    return (name if humps == 1 else f"{name}{humps}", form(humps))


#: Kalico's six smoothers (:data:`inputshaping.smoother.KALICO_SMOOTHERS`; named here so the
#: command line builds its verbs without importing numpy)
KALICO_SMOOTHER_NAMES = ("smooth_zv", "smooth_mzv", "smooth_ei", "smooth_2hump_ei", "smooth_si",
                         "smooth_zvd_ei")
#: the IIR families a band-stop design may take, with their names in words
IIR_FAMILIES = {"butter": "Butterworth", "cheby1": "Chebyshev I", "cheby2": "Chebyshev II",
                "ellip": "elliptic", "notch": "notch"}
_HUMPS_EI = Param("humps", "humps", "int", 1, 1, 3, 1)
_HUMPS_CV = Param("humps", "humps", "int", 1, 1, 4, 1)
_ALONG = Param("along", "humps along", "choice", "diagonal", options=("diagonal", "frequency"))
_BOX = ("frequency_range", "damping_range", "vtol")

#: every named design, in the order the page lists them and robust() compares candidates
DESIGNS: dict[str, Design] = {d.name: d for d in (
    Design("zv", "ZV", "impulse", (), _zv_family(1), form=_zv_form(1), cheap=True,
           long_name="zero vibration"),
    Design("mzv", "MZV (Klipper's modified ZV)", "impulse", (), _mzv,
           candidates=(("MZV", _mzv_form),), form=_mzv_form, cheap=True),
    Design("zvd", "ZVD", "impulse", (), _zv_family(2),
           candidates=(("ZVD", _zv_form(2)),), form=_zv_form(2), cheap=True,
           long_name="zero vibration and derivative"),
    Design("zvdd", "ZVDD", "impulse", (), _zv_family(3),
           candidates=(("ZVDD", _zv_form(3)),), form=_zv_form(3), cheap=True,
           long_name="zero vibration, derivative and second derivative"),
    Design("ei", "EI (1-3 humps)", "impulse", (_VTOL, _HUMPS_EI), _ei,
           candidates=tuple(_humped("EI", _ei_form, h) for h in (1, 2, 3)), form=_ei_form(1),
           cheap=True),
    Design("cv", "CV (1-4 humps)", "impulse", (_VTOL, _HUMPS_CV, _ALONG), _cv,
           candidates=tuple(_humped("CV", _cv_form, h) for h in (1, 2, 3, 4)),
           form=_cv_form(1), cheap=True),
    Design("robust", "shortest robust for the box", "impulse", (), _robust, uses=_BOX),
    Design("um_zv", "UM-ZV (negative impulses)", "impulse", (), _negative),
    Design("um_zvd", "UM-ZVD (negative impulses)", "impulse", (),
           lambda c, p: _negative(c, p, derivative=True)),
    *(Design(name, f"Kalico {name} (smoother)", "smoother", (), _kalico(name),
             uses=("frequency",), cheap=True,
             long_name="Kalico's smooth shaper; the frequency is its smoother_freq")
      for name in KALICO_SMOOTHER_NAMES),
    Design("smoother_for_box", "shortest smoother for the box", "smoother",
           (Param("degree", "kernel degree", "int", 11, 4, 11, 1),), _smoother_box, uses=_BOX),
    Design("cheby2", "Chebyshev II band-stop (paper)", "iir",
           (_ORDER, _ATTENUATION, *_BAND, _FS), _cheby2, uses=("frequency",)),
    Design("iir", "IIR band-stop (scipy families)", "iir",
           (Param("family", "family", "choice", "butter",
                  options=tuple(IIR_FAMILIES)),
            _ORDER, *_BAND, _ATTENUATION,
            Param("ripple_db", "ripple [dB]", "float", 1.0, 0.1, 6.0, 0.1, bounds=_DB), _FS),
           _iir,
           uses=("frequency",)),
    Design("iir_box", "IIR band-stop for the box", "iir",
           (Param("family", "family", "choice", "cheby2", options=("cheby2", "butter")), _FS),
           _iir_box, uses=("frequency_range", "damping", "vtol")),
)}


def names() -> tuple[str, ...]:
    """Every registry design's name, in registry order.

    Returns
    -------
    tuple of str
    """
    return tuple(DESIGNS)


def cheap_names() -> frozenset[str]:
    """The designs the designer computes at once (closed forms, :attr:`Design.cheap`).

    Returns
    -------
    frozenset of str
    """
    return frozenset(name for name, d in DESIGNS.items() if d.cheap)


def lookup(name: Any, what: str = "design") -> Design:
    """The registry design called `name`.

    Parameters
    ----------
    name : str
        A registry name (:func:`names`).
    what : str, optional
        The parameter name for the message.

    Returns
    -------
    Design

    Raises
    ------
    ParameterError
        For a name not in the registry (the message lists them).
    """
    return DESIGNS[check.choice(what, name, names())]


def robust_candidates() -> list[NamedForm]:
    """The named 1 Hz designs robust() places on a box, in registry order.

    Returns
    -------
    list of (str, callable)
        Each name (``"ZVD"``, ``"EI2"``, ``"CV4"``, ...) with its builder ``(damping, vtol) ->
        Shaper`` at 1 Hz.
    """
    return [c for d in DESIGNS.values() for c in d.candidates]


def params(design: Design, given: Mapping[str, Any], frequency: float = math.nan
           ) -> dict[str, Any]:
    """The design's parameters: defaults overridden by `given`; unknown names are an error.

    Parameters
    ----------
    design : Design
        The design.
    given : mapping
        Parameter values by name (the rest take their defaults); frequencies in Hz.
    frequency : float, optional
        The mode's frequency in Hz: the default of a :attr:`Param.per_frequency` parameter is
        that multiple of it (required when such a parameter is not given).

    Returns
    -------
    dict
        Every parameter of the design; integers checked against their slider's range (orders
        and hump counts are capped there) and choices against their options.

    Raises
    ------
    ParameterError
        For an unknown name, an integer out of range or an unknown choice.
    """
    names = [p.name for p in design.params]
    unknown = sorted(set(given) - set(names))
    if unknown:
        allowed = ", ".join(names) or "none"
        raise check.ParameterError(
            f"unknown parameter(s) {', '.join(map(repr, unknown))} for {design.name!r} "
            f"(allowed: {allowed})")
    out = {}
    for p in design.params:
        value = given.get(p.name)
        if value is None and p.per_frequency:
            if not frequency > 0:
                raise check.ParameterError(
                    f"{p.name}: give it in Hz (its default, {p.default:g} x frequency, needs "
                    "the frequency)")
            value = p.default * frequency
        elif value is None:
            value = p.default
        if p.type == "int":
            value = check.integer(p.name, value, int(p.low), int(p.high))
        elif p.type == "choice":
            value = check.choice(p.name, value, p.options)
        out[p.name] = value
    return out


def __getattr__(name: str) -> Any:
    # designs.Candidate was this module's name for NamedForm, beside robust.Candidate
    if name == "Candidate":
        warn_renamed("Candidate", "NamedForm", where="inputshaping.designs", stacklevel=2)
        return NamedForm
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
