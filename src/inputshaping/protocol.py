"""The shaper protocol: what every kind of shaper answers, so callers never ask which kind.

Three structural kinds (:class:`typing.Protocol`) cover every shaper of the package:

- :class:`ImpulseLike`: impulses ``amplitudes`` at ``times`` (an impulse :class:`~inputshaping.
  Shaper` and a :class:`~inputshaping.DigitalShaper` on its sample grid);
- :class:`FilterLike`: a digital filter in second-order sections at its rate ``fs`` (an
  :class:`~inputshaping.SosShaper`), answering through its transfer function;
- :class:`SmootherLike`: a continuous kernel (a :class:`~inputshaping.Smoother`), answering
  through its own ``vibration`` and run as the FIR ``sampled(fs)``.

:data:`AnyShaper` is either. Every kind answers the same questions by its own methods, and the
free functions call them (``residual_vibration`` calls ``vibration``, ``step_staircase`` calls
``staircase``, ``c_header`` writes what ``sampled(fs)`` gives):

- ``fs``: its own rate in Hz, None for an impulse :class:`~inputshaping.Shaper` (times in s);
- ``sampled(fs)``: a :class:`~inputshaping.DigitalShaper` or :class:`~inputshaping.SosShaper` at
  that rate (an impulse shaper is discretized; a sampled one checks the rate and is itself);
- ``vibration(frequency, damping, definition=...)``: the residual vibration ratio V, with
  ``definitions`` the conventions it has (the first is what ``"auto"`` means);
- ``vibration_grid(frequencies, dampings, definition=...)``: V on the outer grid, shape
  ``(frequencies, dampings)`` (the sensitivity surface asks each kind: the impulse kinds sum a
  uniform frequency grid by blocks);
- ``fir``: whether its response is finite (the shaped command reaches its final value
  exactly, ``duration`` after the command's end); False for an IIR filter, whose output only
  settles to a tolerance;
- ``duration``: its last impulse (an IIR filter: the last sample before its step settles to
  1e-9), in s;
- ``staircase()``: the shaped unit step (times, held values, final value);
- ``points(reach=0.0)``: (weights, times) for sums over impulses such as Klipper's smoothing
  (impulses as they are; a smoother's kernel as quadrature points, its integral form, exact
  for exponentials up to ``|a| = reach`` in units of 1 / T; an IIR filter's sampled impulse
  response);
- ``n_impulses``: how many impulses (None for a filter or a kernel, which have none), and
  ``sampling``: how ``sampled(fs)`` puts it on a grid, in words ("" when it is on one);
- a sampled kind (what ``sampled`` returns) also builds what runs it: ``c_parts(macro,
  max_delay)`` for :func:`~inputshaping.export.c_header` and ``stream_engine(dtype, backend,
  ...)`` for :class:`~inputshaping.StreamShaper`;
- ``shape(command, fs=None)``: a sampled command shaped; a shaper with its own rate checks `fs`
  against it (:func:`check_rate`).

Every kind pickles and comes back bit for bit (its arrays and design read-only again).
"""

from __future__ import annotations

from typing import Protocol, TypeAlias, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check

__all__ = ["AnyShaper", "FilterLike", "ImpulseLike", "SmootherLike", "check_rate", "is_filter",
           "is_impulse", "is_smoother", "require_shaper"]


@runtime_checkable
class ImpulseLike(Protocol):
    """Impulses at times: what the sensitivity engine and the step staircase read."""

    #: ``"impulse"`` (times in seconds) or ``"digital"`` (taps on the grid of a rate ``fs``)
    kind: str

    @property
    def amplitudes(self) -> NDArray[np.float64]:
        """Impulse amplitudes (gains)."""

    @property
    def times(self) -> NDArray[np.float64]:
        """Impulse times in seconds, increasing."""

    #: the residual definitions it has (``("eq1", "ratio")``)
    definitions: tuple[str, ...]
    #: True: its response ends
    fir: bool

    def vibration(self, frequency: ArrayLike, damping: ArrayLike = 0.0, *,
                  definition: str = "auto") -> NDArray[np.float64]:
        """Residual vibration ratio V on 2nd-order modes."""

    def vibration_grid(self, frequencies: ArrayLike, dampings: ArrayLike, *,
                       definition: str = "auto") -> NDArray[np.float64]:
        """V on the grid frequencies x dampings."""

    def sampled(self, fs: float) -> ImpulseLike:
        """The taps at rate `fs`."""

    def staircase(self) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """The shaped unit step: (times, held values, final value)."""

    def shape(self, command: ArrayLike, fs: float | None = None) -> NDArray[np.float64]:
        """Shape a sampled command (fs in Hz)."""


@runtime_checkable
class FilterLike(Protocol):
    """A digital filter in second-order sections, answering by its transfer."""

    #: ``"iir"``
    kind: str

    @property
    def sos(self) -> NDArray[np.float64]:
        """Sections in scipy's ``(n, 6)`` layout."""

    @property
    def fs(self) -> float:
        """The filter's sampling rate in Hz."""

    @property
    def dc_gain(self) -> float:
        """``H(z = 1)``."""

    def transfer(self, p: ArrayLike) -> NDArray[np.complex128]:
        """``H(exp(p / fs)) / H(1)`` at continuous-time poles p (rad/s)."""

    def settle_window(self, settle_tolerance: float) -> int:
        """Samples for the slowest pole's envelope to shrink by `settle_tolerance`."""

    #: the residual definitions it has (``("ratio",)``)
    definitions: tuple[str, ...]
    #: False: its response only settles
    fir: bool

    def vibration(self, frequency: ArrayLike, damping: ArrayLike = 0.0, *,
                  definition: str = "auto") -> NDArray[np.float64]:
        """Residual vibration ratio ``|H(p)|`` on 2nd-order modes."""

    def vibration_grid(self, frequencies: ArrayLike, dampings: ArrayLike, *,
                       definition: str = "auto") -> NDArray[np.float64]:
        """V on the grid frequencies x dampings."""

    def sampled(self, fs: float) -> FilterLike:
        """Itself, at its own rate `fs`."""

    def staircase(self) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """The sampled shaped unit step: (times, held values, final value)."""

    def shape(self, command: ArrayLike, fs: float | None = None) -> NDArray[np.float64]:
        """Shape a sampled command at the filter's rate."""


@runtime_checkable
class SmootherLike(Protocol):
    """A continuous kernel w(t) >= 0 of unit area (a :class:`~inputshaping.Smoother`)."""

    #: ``"smoother"``
    kind: str
    #: True: the kernel ends
    fir: bool

    @property
    def duration(self) -> float:
        """The smoothing time in s."""

    def kernel(self, t: ArrayLike) -> NDArray[np.float64]:
        """w(t) in 1/s."""

    def vibration(self, frequency: ArrayLike, damping: ArrayLike = 0.0, *,
                  definition: str = "auto") -> NDArray[np.float64]:
        """Residual vibration, the integral analogue of eq. (1)."""

    def vibration_grid(self, frequencies: ArrayLike, dampings: ArrayLike, *,
                       definition: str = "auto") -> NDArray[np.float64]:
        """V on the grid frequencies x dampings."""

    def sampled(self, fs: float) -> ImpulseLike:
        """The FIR that runs it at rate fs."""

    def shape(self, command: ArrayLike, fs: float | None = None) -> NDArray[np.float64]:
        """Shape a sampled command (fs in Hz)."""


AnyShaper: TypeAlias = ImpulseLike | FilterLike | SmootherLike


def is_smoother(shaper: object) -> bool:
    """Whether `shaper` (anything) is a continuous kernel: has ``kernel`` and ``sampled``."""
    return callable(getattr(shaper, "kernel", None)) and callable(getattr(shaper, "sampled",
                                                                          None))


def is_filter(shaper: object) -> bool:
    """Whether `shaper` is filter-like (second-order sections at a rate).

    The structural test of :class:`FilterLike` on the members that tell the kinds apart:
    ``isinstance`` against the protocol would evaluate every property (``dc_gain`` included),
    which costs more than a residual vibration the engine asks it for.

    Parameters
    ----------
    shaper : object
        Anything.

    Returns
    -------
    bool
    """
    return (hasattr(shaper, "sos") and hasattr(shaper, "fs")
            and callable(getattr(shaper, "transfer", None)))


def is_impulse(shaper: object) -> bool:
    """Whether `shaper` holds impulses: ``amplitudes`` at ``times``.

    Only the two arrays are required (the sensitivity engine reads nothing else), so bare
    impulses a solver builds qualify too.

    Parameters
    ----------
    shaper : object
        Anything.

    Returns
    -------
    bool
    """
    return hasattr(shaper, "amplitudes") and hasattr(shaper, "times")


def require_shaper(shaper: object, who: str) -> AnyShaper:
    """Return `shaper` if it is of either kind, else raise a TypeError naming `who`.

    Parameters
    ----------
    shaper : object
        The candidate.
    who : str
        The function asking, for the message.

    Returns
    -------
    AnyShaper
        `shaper` itself.

    Raises
    ------
    TypeError
        If `shaper` is neither impulse-like nor filter-like.
    """
    if isinstance(shaper, ImpulseLike | FilterLike) or is_smoother(shaper):
        return shaper
    raise TypeError(f"{who} takes a Shaper, a DigitalShaper, an SosShaper or a Smoother, "
                    f"got {type(shaper).__name__}")


def check_rate(own: float, fs: float | None) -> float:
    """Check a caller's `fs` against a shaper's own rate; return the rate.

    Parameters
    ----------
    own : float
        The shaper's rate in Hz.
    fs : float or None
        The caller's rate in Hz (None: take the shaper's).

    Returns
    -------
    float
        `own`.

    Raises
    ------
    ParameterError
        If `fs` is given and differs from `own` (relative 1e-12).
    """
    if fs is None:
        return own
    fs = check.positive("fs", fs)
    if abs(fs - own) > 1e-12 * own:
        raise check.ParameterError(
            f"fs must equal the shaper's rate {own:g} Hz (or be omitted), got {fs:g}")
    return own
