"""A lattice of band-stops scheduled on the rope length (see the package)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.tvshaping.handover import switch_sos
from inputshaping.tvshaping.impulse import same_distance
from inputshaping.tvshaping.phase import omega

__all__ = ["TimeVaryingIIR", "time_varying_iir"]

# most filters a lattice may hold
_MAX_LATTICE = 2000


@dataclass(frozen=True, eq=False)
class TimeVaryingIIR:
    """Band-stops at many centres; the one nearest the swing runs each sample.

    Attributes
    ----------
    filters : tuple of SosShaper
        Band-stops centred at `centres`, each the base design with its band scaled.
    centres : numpy.ndarray
        Their centre frequencies in Hz, geometric steps.
    rope : Any
        The rope-length profile.
    gravity : float
        m/s^2.
    """

    filters: tuple[Any, ...]
    centres: NDArray[np.float64]
    rope: Any
    gravity: float

    def __post_init__(self) -> None:
        if not self.filters or len(self.filters) != len(self.centres):
            raise check.ParameterError("filters and centres must be non-empty and as many")
        object.__setattr__(self, "gravity", check.positive("gravity", self.gravity))

    @property
    def fs(self) -> float:
        """Sampling rate in Hz."""
        return float(self.filters[0].fs)

    def index(self, t: ArrayLike) -> NDArray[np.int64]:
        """The lattice filter run at each time `t` (nearest centre in log frequency)."""
        tt = check.finite_array("t", t)
        f = omega(self.rope, tt, self.gravity) / (2 * math.pi)
        pos = np.interp(np.log(f), np.log(self.centres), np.arange(self.centres.size))
        return np.rint(pos).astype(np.int64)

    def shape(self, command: ArrayLike, *, handover: str = "history", fade: int = 8,
              keep_distance: bool = False) -> NDArray[np.float64]:
        """Shape a command while the rope moves.

        Parameters
        ----------
        command : array_like
            1-D command at `fs`, held at its last value after its end.
        handover : str, optional
            The state hand-over at each switch (see :func:`switch_sos`).
        fade : int, optional
            Crossfade length in samples.
        keep_distance : bool, optional
            For a velocity command: scale the output to move as far as the command (see
            :func:`same_distance`); switches while the filters ring change the distance.

        Returns
        -------
        numpy.ndarray
            The shaped command, longer than the command by the slowest filter's 1e-9 settling
            window.
        """
        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        tail = max(f.settle_window(1e-9) for f in self.filters)
        check.sample_count(x.size + tail, "the shaped command")
        padded = np.concatenate([x, np.full(tail, x[-1])])
        idx = self.index(np.arange(padded.size) / self.fs)
        y = switch_sos(padded, self.filters, idx, handover=handover, fade=fade)
        return same_distance(y, x) if keep_distance else y


def time_varying_iir(rope: Any, fs: float, frequency_range: tuple[float, float], *,
                     vtol: float = 0.05, width: float = 1.1, step: float = 1.01,
                     gravity: float = 9.81) -> TimeVaryingIIR:
    """Design a lattice of Chebyshev II band-stops scheduled on the rope length.

    The base filter is :func:`~inputshaping.iir_for_range` for ``(f0 / sqrt(width),
    f0 sqrt(width))`` around the lowest centre f0; the others are the same order and attenuation
    with the band edges scaled to each centre.

    Parameters
    ----------
    rope : Hoist, SampledRope, callable or float
        The rope length in m over time.
    fs : float
        Sampling rate in Hz, > 0.
    frequency_range : (float, float)
        Lowest and highest swing frequency in Hz the lattice must cover.
    vtol : float, optional
        Tolerance of the base design over its band, in (0, 1).
    width : float, optional
        Ratio of the top to the bottom of each filter's guaranteed band, > `step`: it must
        cover the lattice step plus any error of the frequency model.
    step : float, optional
        Ratio between neighbouring centres, in (1, 2).
    gravity : float, optional
        m/s^2, > 0.

    Returns
    -------
    TimeVaryingIIR
        The lattice.
    """
    from inputshaping.iir import cheby2_bandstop, iir_for_range

    rate = check.positive("fs", fs)
    f_lo, f_hi = check.interval("frequency_range", frequency_range)
    r = check.finite("step", step)
    if not 1.0 < r < 2.0:
        raise check.ParameterError(f"step must be in (1, 2), got {r:g}")
    wd = check.finite("width", width)
    if not r < wd < 4.0:
        raise check.ParameterError(f"width must be in (step, 4), got {wd:g}")
    count = math.ceil(math.log(f_hi / f_lo) / math.log(r)) + 1
    if count > _MAX_LATTICE:
        raise check.ParameterError(f"the lattice would hold {count} filters; at most "
                                   f"{_MAX_LATTICE} (raise step)")
    centres = f_lo * r ** np.arange(count)
    half = math.sqrt(wd)
    base = iir_for_range((f_lo / half, f_lo * half), vtol, rate)
    lo, hi = base.design["band"]
    filters = tuple(cheby2_bandstop(int(base.design["order"]),
                                    float(base.design["attenuation_db"]),
                                    (lo * c / f_lo, hi * c / f_lo), rate) for c in centres)
    return TimeVaryingIIR(filters, centres, rope, check.positive("gravity", gravity))
