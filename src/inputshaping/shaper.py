"""Impulse shapers and their digital (sample-grid) form.

A :class:`Shaper` is a sequence of non-negative impulses ``amplitudes`` at ``times`` (seconds),
normalized so the amplitudes sum to one and the first impulse is at t = 0. A
:class:`DigitalShaper` is what firmware runs: integer sample delays and gains at a rate ``fs``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.protocol import check_rate

__all__ = ["DigitalShaper", "Shaper", "convolve", "discretize"]

# Impulses closer than this (relative to the duration, and at least 1e-15 s) are one impulse.
_MERGE_RTOL = 1e-12
# Longest delay a digital shaper may have, in samples (the C library's ring buffer is indexed
# with 32-bit integers and caps delays at ISHAPE_MAX_DELAY = 2**31 - 2: one limit for both).
_MAX_DELAY = 2**31 - 2
# Most impulses a convolution may produce (after merging coincident times), and a shaper file
# may hold (schema.py).
MAX_IMPULSES = 100_000


def frozen(a: NDArray[Any]) -> NDArray[Any]:
    """A read-only copy of `a` (the arrays of an immutable shaper)."""
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


def merge_impulses(group: NDArray[np.int64], amplitudes: NDArray[np.float64],
                   times: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Merge impulses with the same group label into one: (summed amplitude, mean time).

    The merged impulse keeps the group's total amplitude and its first moment, so the low
    frequency response is unchanged (for impulses of mixed signs, the time is the mean weighted
    by the magnitudes, which the times of a group, all within rounding, make equivalent).
    """
    merged_a = np.bincount(group, weights=amplitudes)
    size = np.abs(amplitudes)
    return merged_a, np.bincount(group, weights=size * times) / np.bincount(group, weights=size)


def design_mapping(design: Mapping[str, Any] | None) -> Mapping[str, Any]:
    """A read-only copy of a shaper's design details."""
    return MappingProxyType(dict(design or {}))


class Frozen:
    """Pickling for the immutable shapers: read-only arrays and design mapping restored.

    A mapping proxy does not pickle, and an unpickled array is writable: the state goes out
    with plain dicts and comes back read-only, every value bit for bit.
    """

    def __getstate__(self) -> dict[str, Any]:
        return {k: dict(v) if isinstance(v, MappingProxyType) else v
                for k, v in self.__dict__.items()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
            self.__dict__[k] = design_mapping(v) if k == "design" else v


class Kind(Frozen):
    """The base of every kind: pickling (:class:`Frozen`) and the answers built on its own.

    A kind with a faster way overrides them (the impulse kinds' uniform-grid surface).
    """

    @property
    def n_impulses(self) -> int | None:
        """Number of impulses; None for a kind that has none (a filter, a kernel)."""
        return None

    @property
    def sampling(self) -> str:
        """How ``sampled(fs)`` puts it on a sample grid, in words ("" if it is on one)."""
        return ""

    def vibration_grid(self, frequencies: ArrayLike, dampings: ArrayLike, *,
                       definition: str = "auto") -> NDArray[np.float64]:
        """V on the grid `frequencies` x `dampings` (1-D each, Hz and damping ratios).

        Returns an array of shape ``(frequencies, dampings)``, what ``vibration`` gives on the
        outer grid.
        """
        f = check.finite_array("frequencies", frequencies, ndim=1)
        z = check.finite_array("dampings", dampings, ndim=1)
        return self.vibration(f[:, None], z[None, :], definition=definition)  # type: ignore[attr-defined, no-any-return]


class Impulses(Kind):
    """What both impulse kinds answer from their ``amplitudes`` at ``times``."""

    #: the residual definitions this kind has (:func:`~inputshaping.residual_vibration`); the
    #: first is what ``"auto"`` means
    definitions: ClassVar[tuple[str, ...]] = ("eq1", "ratio")
    #: a finite impulse response: the shaped command reaches its final value exactly
    fir: ClassVar[bool] = True

    def vibration(self, frequency: ArrayLike, damping: ArrayLike = 0.0, *,
                  definition: str = "auto") -> NDArray[np.float64]:
        """Residual vibration ratio V on 2nd-order modes (Hz, damping ratio).

        See :func:`~inputshaping.residual_vibration`; ``"auto"`` is eq. (1) here.
        """
        from inputshaping.sensitivity import impulse_vibration

        return impulse_vibration(self, frequency, damping, definition)

    def vibration_grid(self, frequencies: ArrayLike, dampings: ArrayLike, *,
                       definition: str = "auto") -> NDArray[np.float64]:
        """V on the grid `frequencies` x `dampings`: shape ``(frequencies, dampings)``.

        On a uniform frequency grid of 64 points or more by the block recurrence of
        :func:`~inputshaping.sensitivity.impulse_grid` (a multiply-add per point and impulse).
        """
        from inputshaping.sensitivity import impulse_grid

        return impulse_grid(self, frequencies, dampings, definition)

    def points(self, reach: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(amplitudes, times): the weighted points sums over impulses read (Klipper's formulas).

        A smoother answers with its kernel's quadrature points; `reach` is ignored here.
        """
        return self.amplitudes, self.times

    def staircase(self) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """The shaped unit step: (step times in s, value held from each, final value)."""
        c = np.cumsum(self.amplitudes)
        return np.asarray(self.times, dtype=float), c, float(c[-1])


@dataclass(frozen=True, eq=False, repr=False)
class Shaper(Impulses):
    """A normalized sequence of impulses (negative ones only within the range).

    Parameters
    ----------
    amplitudes : array_like
        Impulse amplitudes: finite, with a positive finite sum; each >= 0, or negative ones
        with every partial sum in time order within [0, sum] (a negative-impulse shaper: the
        shaped command stays within the range of the unshaped one). They are scaled to sum
        to one.
    times : array_like
        Impulse times in seconds, each >= 0, same length as `amplitudes`. They are sorted and
        shifted so the first is 0; coincident times are merged.
    name : str, optional
        A label such as ``"ZVD"``.
    design : mapping, optional
        Design details (solver residual, k values, ...), kept as a read-only mapping.

    Examples
    --------
    >>> import inputshaping as ish
    >>> s = ish.Shaper([1, 1], [0.0, 0.125], name="ZV")
    >>> s.amplitudes.tolist(), s.duration
    ([0.5, 0.5], 0.125)
    """

    amplitudes: NDArray[np.float64]
    times: NDArray[np.float64]
    name: str = ""
    design: Mapping[str, Any] = field(default_factory=dict)
    #: the protocol's kind tag (the shaper JSON format's ``type``)
    kind: ClassVar[str] = "impulse"

    def __post_init__(self) -> None:
        a = check.finite_array("amplitudes", self.amplitudes, ndim=1)
        t = check.finite_array("times", self.times, ndim=1)
        if a.size == 0:
            raise check.ParameterError("amplitudes must hold at least one impulse")
        if a.shape != t.shape:
            raise check.ParameterError(
                f"amplitudes and times must have the same length, got {a.size} and {t.size}"
            )
        if np.any(t < 0):
            raise check.ParameterError("times must be >= 0")
        if np.any(a < 0):
            # a negative impulse is allowed when the shaped command stays within the range of
            # the unshaped one: every partial sum in time order within [0, total]
            partial = np.cumsum(a[np.argsort(t, kind="stable")])
            if np.any(partial < -1e-12 * np.abs(a).sum()) or np.any(partial > partial[-1] * (
                    1 + 1e-12)):
                raise check.ParameterError(
                    "amplitudes must be >= 0, or negative with every partial sum (in time "
                    "order) within [0, sum of amplitudes]")
        with np.errstate(over="ignore"):  # an overflowing sum is refused just below
            total = a.sum()
        if not total > 0:
            raise check.ParameterError("amplitudes must not all be zero")
        if not np.isfinite(total):
            raise check.ParameterError(
                f"amplitudes must have a finite sum, got {total:g} (scale them down: they are "
                "normalized to sum to 1)")
        a = a / total
        keep = a != 0  # after normalizing: an amplitude that underflows to 0 is no impulse
        a, t = a[keep], t[keep]
        order = np.argsort(t, kind="stable")
        a, t = a[order], t[order] - t[order[0]]
        tol = max(_MERGE_RTOL * t[-1], 1e-15)
        group = np.concatenate([[0], np.cumsum(np.diff(t) > tol)])
        merged_a, merged_t = merge_impulses(group, a, t)
        merged_t -= merged_t[0]
        object.__setattr__(self, "amplitudes", frozen(merged_a / merged_a.sum()))
        object.__setattr__(self, "times", frozen(merged_t))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "design", design_mapping(self.design))

    @property
    def duration(self) -> float:
        """Time of the last impulse in seconds (the delay the shaper adds)."""
        return float(self.times[-1])

    @property
    def fs(self) -> None:
        """None: an impulse shaper has no rate of its own (its times are in seconds)."""
        return None

    def sampled(self, fs: float, method: str = "split") -> DigitalShaper:
        """The shaper on the sample grid of rate `fs` (:func:`discretize`)."""
        return discretize(self, fs, method)

    def time_scaled(self, factor: float) -> Shaper:
        """The same shape with every time multiplied by `factor` (> 0): 1 / factor in frequency."""
        return Shaper(self.amplitudes, self.times * check.positive("factor", factor),
                      name=self.name)

    @property
    def sampling(self) -> str:
        """How ``sampled(fs)`` puts it on a sample grid, in words."""
        return (f"From {self.n_impulses} impulses, discretized with the split method: an "
                "impulse between two samples becomes two taps (one on each), one on a sample "
                "(the first, at t = 0) stays one, so n impulses give up to 2n - 1 taps.")

    @property
    def n_impulses(self) -> int:
        """Number of impulses."""
        return int(self.amplitudes.size)

    def __matmul__(self, other: Shaper) -> Shaper:
        if not isinstance(other, Shaper):
            return NotImplemented
        return convolve(self, other)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Shaper({label}n_impulses={self.n_impulses}, duration={self.duration:.6g} s)"

    def shape(self, command: ArrayLike, fs: float | None = None) -> NDArray[np.float64]:
        """Apply the shaper to a command sampled at `fs`.

        Impulses between samples are split between the two neighbouring samples (see
        :func:`discretize`). The command is held at its last value after its end, and the output
        is longer than the input by the shaper's duration, so the whole move is delivered.

        Parameters
        ----------
        command : array_like
            1-D sampled command.
        fs : float
            Sampling rate in Hz, > 0. Required: an impulse shaper has no rate of its own (the
            default None is the protocol's signature, shared with the digital kinds).

        Returns
        -------
        numpy.ndarray
            The shaped command, ``len(command) + max_delay`` samples.
        """
        if fs is None:
            raise check.ParameterError(
                "fs is required to shape a command with an impulse Shaper (its times are in s)")
        return discretize(self, fs).shape(command)


@dataclass(frozen=True, eq=False, repr=False)
class DigitalShaper(Impulses):
    """An impulse shaper on a sample grid: integer delays and gains.

    This is what firmware runs.

    Parameters
    ----------
    delays : array_like of int
        Strictly increasing sample delays, the first >= 0.
    gains : array_like
        Finite gains, one per delay.
    fs : float
        Sampling rate in Hz, > 0.
    name : str, optional
        A label.
    design : mapping, optional
        Design details, kept read-only.
    """

    delays: NDArray[np.int64]
    gains: NDArray[np.float64]
    fs: float
    name: str = ""
    design: Mapping[str, Any] = field(default_factory=dict)
    #: the protocol's kind tag (the shaper JSON format's ``type``)
    kind: ClassVar[str] = "digital"

    def __post_init__(self) -> None:
        fs = check.positive("fs", self.fs)
        g = check.finite_array("gains", self.gains, ndim=1)
        d_raw = check.finite_array("delays", self.delays, ndim=1)
        if g.size == 0:
            raise check.ParameterError("gains must hold at least one tap")
        if d_raw.shape != g.shape:
            raise check.ParameterError(
                f"delays and gains must have the same length, got {d_raw.size} and {g.size}"
            )
        if np.any(np.abs(d_raw) > _MAX_DELAY):
            raise check.ParameterError(
                f"delays must be in 0..{_MAX_DELAY} samples, got {np.max(np.abs(d_raw)):.3g}")
        d = d_raw.astype(np.int64)
        if np.any(d != d_raw):
            raise check.ParameterError("delays must be integers")
        if d[0] < 0 or np.any(np.diff(d) <= 0):
            raise check.ParameterError("delays must be >= 0 and strictly increasing")
        if not math.isfinite(float(d[-1]) / fs):
            raise check.ParameterError(
                f"fs must be >= {float(d[-1]) / sys.float_info.max:.3g} Hz so that the last "
                f"delay ({d[-1]} samples) is a finite time, got {fs:g}")
        object.__setattr__(self, "fs", fs)
        object.__setattr__(self, "gains", frozen(g))
        object.__setattr__(self, "delays", frozen(d))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "design", design_mapping(self.design))

    @property
    def amplitudes(self) -> NDArray[np.float64]:
        """The gains (so a digital shaper answers the questions an impulse shaper does)."""
        return self.gains

    @property
    def times(self) -> NDArray[np.float64]:
        """Tap times in seconds, ``delays / fs``."""
        return self.delays / self.fs

    @property
    def duration(self) -> float:
        """Time of the last tap in seconds."""
        return float(self.delays[-1] / self.fs)

    def sampled(self, fs: float) -> DigitalShaper:
        """The shaper at rate `fs`: itself, whose rate it must be (taps do not resample)."""
        check_rate(self.fs, fs)
        return self

    def c_parts(self, macro: str, max_delay: int) -> tuple[str, str, list[str]]:
        """The taps' C header parts: :func:`~inputshaping.export.taps_c_parts`."""
        from inputshaping.export import taps_c_parts

        return taps_c_parts(self, macro, max_delay)

    def stream_engine(self, dtype: Any, backend: str, **options: Any) -> tuple[str, Any]:
        """The taps' streaming engine for :class:`~inputshaping.StreamShaper`.

        See :func:`~inputshaping.stream.shaper.taps_engine` (`dtype`, `backend` and the
        stream's `options`).
        """
        from inputshaping.stream.shaper import taps_engine

        return taps_engine(self, dtype, backend, **options)

    @property
    def max_delay(self) -> int:
        """The longest delay in samples (the ring buffer needs ``max_delay + 1`` entries)."""
        return int(self.delays[-1])

    @property
    def n_impulses(self) -> int:
        """Number of taps."""
        return int(self.gains.size)

    @property
    def dc_gain(self) -> float:
        """Sum of the gains: 1 for a shaper that preserves the commanded distance."""
        return float(self.gains.sum())

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return (f"DigitalShaper({label}n_impulses={self.n_impulses}, "
                f"max_delay={self.max_delay}, fs={self.fs:g})")

    def shape(self, command: ArrayLike, fs: float | None = None) -> NDArray[np.float64]:
        """Apply the taps to a sampled command.

        The command is held at its last value after its end; the output is ``max_delay``
        samples longer than the input. Each output sample is the sum of ``gains[k] *
        x[n - delays[k]]`` accumulated in tap order, the order the C library uses.

        Parameters
        ----------
        command : array_like
            1-D sampled command, at this shaper's rate.
        fs : float, optional
            The command's rate in Hz; if given it must equal the shaper's own `fs`.

        Returns
        -------
        numpy.ndarray
            The shaped command.
        """
        check_rate(self.fs, fs)
        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        n_out = x.size + self.max_delay
        padded = np.concatenate([np.zeros(self.max_delay), x,
                                 np.full(self.max_delay, x[-1])])
        start = self.max_delay - self.delays
        y = np.zeros(n_out)
        for g, s in zip(self.gains, start, strict=True):
            y += g * padded[s:s + n_out]
        return y


def convolve(*shapers: Shaper) -> Shaper:
    """Convolve impulse shapers into one.

    The residual vibration of the result is the product of the factors' (eq. 4 of the CV paper).

    Parameters
    ----------
    *shapers : Shaper
        One or more shapers.

    Returns
    -------
    Shaper
        The convolution, named ``"A*B"`` from the factors' names.
    """
    if not shapers:
        raise check.ParameterError("convolve needs at least one shaper")
    for s in shapers:
        if not isinstance(s, Shaper):
            raise TypeError(f"convolve takes Shaper objects, got {type(s).__name__}")
    a, t = shapers[0].amplitudes, shapers[0].times
    for s in shapers[1:]:
        if a.size * s.n_impulses > MAX_IMPULSES:
            raise check.ParameterError(
                f"convolve would make {a.size * s.n_impulses} impulses; at most "
                f"{MAX_IMPULSES} are allowed")
        # merge coincident impulses at each step, so n copies of a shaper stay small
        step = Shaper(np.multiply.outer(a, s.amplitudes).ravel(), np.add.outer(t, s.times).ravel())
        a, t = step.amplitudes, step.times
    name = "*".join(s.name or "?" for s in shapers)
    return Shaper(a, t, name=name, design={"factors": tuple(shapers)})


def discretize(shaper: Shaper, fs: float, method: str = "split") -> DigitalShaper:
    """Put an impulse shaper on the sample grid of rate `fs`.

    Parameters
    ----------
    shaper : Shaper
        The continuous-time shaper.
    fs : float
        Sampling rate in Hz, > 0.
    method : {"split", "round"}
        ``"split"`` (default) gives an impulse at ``t = (m + f) / fs`` gain ``A (1 - f)`` at
        sample m and ``A f`` at m + 1, which keeps the sum and the mean time of the impulses
        (error of the residual vibration O((w / fs)^2)); ``"round"`` moves it to the nearest
        sample (error O(w / fs)).

    Returns
    -------
    DigitalShaper
        Taps with gains summing to one.
    """
    if not isinstance(shaper, Shaper):
        raise TypeError(f"discretize takes a Shaper, got {type(shaper).__name__}")
    fs = check.positive("fs", fs)
    method = check.choice("method", method, ("split", "round"))
    if shaper.duration * fs > _MAX_DELAY:
        raise check.ParameterError(
            f"fs * duration must be < 2**31 samples, got {shaper.duration * fs:.3g}")
    pos = shaper.times * fs
    if method == "round":
        idx = np.rint(pos).astype(np.int64)
        gains = shaper.amplitudes
    else:
        base = np.floor(pos)
        frac = pos - base
        # a position within rounding of a sample is on it, so no tap of gain ~1e-16 appears
        on_grid = np.abs(frac) < 1e-9
        frac = np.where(on_grid, 0.0, frac)
        near_next = np.abs(1.0 - frac) < 1e-9
        base, frac = np.where(near_next, base + 1, base), np.where(near_next, 0.0, frac)
        idx = np.concatenate([base, base + 1]).astype(np.int64)
        gains = np.concatenate([shaper.amplitudes * (1 - frac), shaper.amplitudes * frac])
    if idx.max() > _MAX_DELAY:
        raise check.ParameterError(
            f"fs * duration must be < 2**31 samples, got {shaper.duration * fs:.3g}")
    delays, inverse = np.unique(idx, return_inverse=True)
    summed = np.bincount(inverse, weights=gains)
    keep = summed != 0
    if shaper.n_impulses > 1 and np.count_nonzero(keep) == 1:
        raise check.ParameterError(
            f"fs = {fs:g} Hz puts every impulse on one sample (the shaper lasts "
            f"{shaper.duration * fs:.3g} samples): the result would not shape at all; give a "
            f"rate of at least {2 / shaper.duration:.3g} Hz")
    design = {"source": shaper.name, "method": method,
              "max_time_error": float(np.max(np.abs(np.rint(pos) - pos)) / fs)
              if method == "round" else 0.0}
    return DigitalShaper(delays[keep], summed[keep], fs, name=shaper.name, design=design)
