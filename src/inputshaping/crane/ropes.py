"""Rope-length profiles of the crane's hoist: a quintic hoisting move, or sampled lengths.

A profile is called with times and returns ``(l, l', l'')``; it also says its shortest and
longest length (the simulation's step size and duration follow from them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import interpolate

from inputshaping import _validation as check

__all__ = ["Hoist", "SampledRope", "quintic", "rope_profile"]


@dataclass(frozen=True)
class Hoist:
    """A hoisting move: the rope goes smoothly from one length to another.

    The length follows the quintic ``l0 + (l1 - l0) (10 s^3 - 15 s^4 + 6 s^5)``,
    ``s = (t - start_time) / duration`` clipped to [0, 1], so speed and acceleration are zero at
    both ends and continuous.

    Parameters
    ----------
    start_length : float
        Rope length before the hoist in m, > 0.
    end_length : float
        Rope length after it in m, > 0.
    start_time : float, optional
        When hoisting starts in s, >= 0.
    duration : float, optional
        How long it takes in s, > 0.

    Examples
    --------
    >>> h = Hoist(0.8, 0.4, 1.0, 2.0)
    >>> [round(float(v), 3) for v in h(2.0)][:2]
    [0.6, -0.375]
    """

    start_length: float
    end_length: float
    start_time: float = 0.0
    duration: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_length", check.positive("start_length",
                                                                self.start_length))
        object.__setattr__(self, "end_length", check.positive("end_length", self.end_length))
        t0 = check.finite("start_time", self.start_time)
        if t0 < 0:
            raise check.ParameterError(f"start_time must be >= 0, got {t0:g}")
        object.__setattr__(self, "start_time", t0)
        object.__setattr__(self, "duration", check.positive("duration", self.duration))

    def __call__(self, t: ArrayLike) -> tuple[Any, Any, Any]:
        """Return ``(l, l', l'')`` at times `t` (s)."""
        return quintic(np.asarray(t, dtype=float), self.start_length, self.end_length,
                        self.start_time, self.duration)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times where the profile's third derivative jumps."""
        return (self.start_time, self.start_time + self.duration)

    @property
    def shortest(self) -> float:
        """Shortest rope length in m."""
        return min(self.start_length, self.end_length)

    @property
    def longest(self) -> float:
        """Longest rope length in m."""
        return max(self.start_length, self.end_length)


def quintic(t: Any, l0: Any, l1: Any, t0: Any, dur: Any) -> tuple[Any, Any, Any]:
    """``(l, l', l'')`` of the quintic hoist of :class:`Hoist` (floats or arrays, broadcast).

    Parameters
    ----------
    t : float or numpy.ndarray
        Times in s.
    l0, l1 : float or numpy.ndarray
        Rope lengths before and after in m.
    t0, dur : float or numpy.ndarray
        Start time and duration in s.

    Returns
    -------
    tuple
        ``(l, l', l'')``.
    """
    s = np.clip((t - t0) / dur, 0.0, 1.0)
    d = l1 - l0
    s2 = s * s
    return (l0 + d * s2 * s * (10 - 15 * s + 6 * s2),
            d * 30 * s2 * (1 - s) ** 2 / dur,
            d * 60 * s * (1 - s) * (1 - 2 * s) / dur**2)


@dataclass(frozen=True, eq=False)
class SampledRope:
    """A rope-length profile given as samples, interpolated by a cubic spline.

    Parameters
    ----------
    lengths : array_like
        Rope lengths in m (each > 0) at ``k / fs``; held after the last sample.
    fs : float
        Sampling rate in Hz, > 0.
    """

    lengths: NDArray[np.float64]
    fs: float
    _spline: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lengths = check.finite_array("lengths", self.lengths, ndim=1)
        if lengths.size < 2 or np.any(lengths <= 0):
            raise check.ParameterError("lengths must hold at least 2 samples, each > 0")
        fs = check.positive("fs", self.fs)
        lengths = lengths.copy()
        lengths.setflags(write=False)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "fs", fs)
        t = np.arange(lengths.size) / fs
        object.__setattr__(self, "_spline", interpolate.CubicSpline(t, lengths,
                                                                    bc_type="clamped"))

    def __call__(self, t: ArrayLike) -> tuple[Any, Any, Any]:
        """Return ``(l, l', l'')`` at times `t` (s); constant after the last sample."""
        t = np.asarray(t, dtype=float)
        end = (self.lengths.size - 1) / self.fs
        tc = np.clip(t, 0.0, end)
        inside = (t >= 0) & (t <= end)
        sp = self._spline
        return sp(tc), np.where(inside, sp(tc, 1), 0.0), np.where(inside, sp(tc, 2), 0.0)

    @property
    def shortest(self) -> float:
        """Shortest sampled rope length in m."""
        return float(self.lengths.min())

    @property
    def longest(self) -> float:
        """Longest sampled rope length in m."""
        return float(self.lengths.max())


def rope_profile(rope: Any, fs: float) -> Hoist | SampledRope | None:
    """The profile `rope` names: a Hoist, a SampledRope, lengths sampled at `fs`, or None.

    Parameters
    ----------
    rope : Hoist, SampledRope, array_like or None
        The profile (None: the crane's constant rope).
    fs : float
        Sampling rate of an array of lengths in Hz.

    Returns
    -------
    Hoist, SampledRope or None
    """
    if rope is None:
        return None
    if isinstance(rope, Hoist | SampledRope):
        return rope
    if np.ndim(rope) == 0:
        raise check.ParameterError("rope must be a Hoist, a SampledRope or an array of "
                                   "lengths sampled at fs (use Crane2D(rope_length=...) for "
                                   "a constant rope)")
    return SampledRope(np.asarray(rope, dtype=float), fs)

