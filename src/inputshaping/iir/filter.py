"""The IIR shaper object: a digital command filter in second-order sections.

:class:`SosShaper` answers the questions every shaper answers (transfer function at a mode's pole,
frequency response, group delay) and shapes a sampled command, refusing to simulate an unstable
filter silently (:class:`UnstableFilterError`, :class:`UnstableFilterWarning`).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from inputshaping import _validation as check
from inputshaping._deprecation import renamed_keywords
from inputshaping.protocol import check_rate
from inputshaping.shaper import Kind, design_mapping, frozen

__all__ = ["FrequencyResponse", "SosShaper", "UnstableFilterError", "UnstableFilterWarning"]



class UnstableFilterError(check.DesignError):
    """An unstable filter was asked to shape a command (its output grows without bound)."""


class UnstableFilterWarning(RuntimeWarning):
    """A result computed for an unstable filter describes no steady state."""


class _CopyOnRead:
    """A field stored read-only and handed out as a writable copy on every read.

    The shaper stays immutable, and the array users pass straight to scipy
    (``signal.sosfilt(f.sos, x)``, whose compiled loops refuse read-only buffers) works.
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = f"_{name}"

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            # a class access: the dataclass field has no default
            raise AttributeError(self.slot[1:])
        return np.array(obj.__dict__[self.slot])

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.slot] = value


def _section_roots(coefs: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Roots in z of each row ``c0 + c1 z^-1 + c2 z^-2`` (fewer when c0 = 0)."""
    return np.concatenate([np.roots(row).astype(complex) for row in coefs])


def _factor_delay(roots: NDArray[np.complex128], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Group delay in samples of ``prod(1 - r z^-1)`` at normalized angular frequencies w."""
    out = np.zeros(w.shape)
    for r in roots:
        rho, theta = abs(r), np.angle(r)
        if rho == 0.0:
            continue
        if abs(rho - 1.0) < 1e-12:
            # a root on the unit circle: 1/2 sample everywhere but at the root (a phase jump)
            out += 0.5
            continue
        c = np.cos(w - theta)
        out += (rho * rho - rho * c) / (1.0 - 2.0 * rho * c + rho * rho)
    return out


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A filter's complex response at real frequencies.

    Attributes
    ----------
    frequencies : numpy.ndarray
        Hz.
    response : numpy.ndarray
        Complex ``H(exp(j 2 pi f / fs))`` (not DC-normalized).
    fs : float
        The filter's sampling rate.
    label : str
        The filter's name.
    stable : bool
        False when the filter is unstable: then the response is a formal evaluation on the
        unit circle that no steady state follows.
    """

    frequencies: NDArray[np.float64]
    response: NDArray[np.complex128]
    fs: float
    label: str = ""
    stable: bool = True

    @property
    def magnitude(self) -> NDArray[np.float64]:
        """``|H|``."""
        return np.abs(self.response)

    @property
    def db(self) -> NDArray[np.float64]:
        """``20 log10 |H|`` (-inf at an exact zero)."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase(self) -> NDArray[np.float64]:
        """Unwrapped phase in radians."""
        return np.unwrap(np.angle(self.response))

    def plot(self, ax: Any = None, *, band: tuple[float, float] | None = None,
             marks: Mapping[str, float] | None = None, floor_db: float = -80.0,
             **kwargs: Any) -> Any:
        """Draw the magnitude in dB against frequency in Hz; returns the line.

        Parameters and return value as :func:`inputshaping.plot.frequency_response`.
        """
        from inputshaping import plot

        return plot.frequency_response(self, ax, band=band, marks=marks, floor_db=floor_db,
                                       **kwargs)


@dataclass(frozen=True, eq=False, repr=False)
class SosShaper(Kind):
    """An IIR command filter in second-order sections.

    Parameters
    ----------
    sos : array_like
        Shape ``(n, 6)``, rows ``[b0, b1, b2, a0, a1, a2]`` (scipy's layout and signs). Each row
        is divided by its ``a0``, which must be non-zero.
    fs : float
        Sampling rate in Hz, > 0.
    name : str, optional
        A label.
    design : mapping, optional
        Design details (family, order, band, ...), kept read-only. ``design["frequency"]`` is
        the nominal frequency that sensitivity plots use.

    Notes
    -----
    The shaper is immutable: ``f.sos`` returns a fresh writable copy of the stored (read-only)
    sections on every read, so scipy takes it as is (``signal.sosfilt(f.sos, x)``,
    ``signal.sosfreqz(f.sos, fs=f.fs)``, ``signal.lfilter(*f.ba(), x)``) and writing into the
    copy leaves the shaper unchanged.

    Examples
    --------
    >>> import inputshaping as ish
    >>> f = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    >>> f.is_stable, round(f.dc_gain, 9)
    (True, 1.0)
    >>> bool(ish.residual_vibration(f, 0.5573) <= 0.1)
    True
    """

    sos: NDArray[np.float64] = _CopyOnRead()  # type: ignore[assignment]
    fs: float
    name: str = ""
    design: Mapping[str, Any] = field(default_factory=dict)
    #: the protocol's kind tag (the shaper JSON format's ``type``)
    kind: ClassVar[str] = "iir"

    def __post_init__(self) -> None:
        s = check.finite_array("sos", self.sos)
        if s.ndim == 1 and s.size == 6:
            s = s.reshape(1, 6)
        if s.ndim != 2 or s.shape[1] != 6 or s.shape[0] == 0:
            raise check.ParameterError(f"sos must have shape (n, 6) with n >= 1, got {s.shape}")
        if np.any(s[:, 3] == 0):
            raise check.ParameterError("sos[:, 3] (a0 of each section) must be non-zero")
        s = s / s[:, 3:4]
        object.__setattr__(self, "sos", frozen(s))
        object.__setattr__(self, "fs", check.positive("fs", self.fs))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "design", design_mapping(self.design))

    @classmethod
    def from_ba(cls, b: ArrayLike, a: ArrayLike, fs: float, name: str = "",
                design: Mapping[str, Any] | None = None) -> SosShaper:
        """Build from transfer-function coefficients in powers of ``z^-1``, as papers print them.

        Parameters
        ----------
        b, a : array_like
            Numerator and denominator coefficients, ``a[0] != 0``.
        fs : float
            Sampling rate in Hz.
        name : str, optional
            A label.
        design : mapping, optional
            Design details.

        Returns
        -------
        SosShaper
            The same ``H(z)`` factored into sections (scipy's ``tf2sos``).
        """
        bb = check.finite_array("b", b, ndim=1)
        aa = check.finite_array("a", a, ndim=1)
        if bb.size == 0 or not np.any(bb != 0):
            raise check.ParameterError("b must hold at least one non-zero coefficient")
        if aa.size == 0 or aa[0] == 0:
            raise check.ParameterError("a[0] must be non-zero")
        n = max(bb.size, aa.size)
        bb = np.pad(bb, (0, n - bb.size))
        aa = np.pad(aa, (0, n - aa.size))
        return cls(signal.tf2sos(bb, aa), fs, name=name, design=design)

    # --- structure -----------------------------------------------------------------------
    @property
    def n_sections(self) -> int:
        """Number of second-order sections."""
        return int(self.sos.shape[0])

    def ba(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Transfer-function coefficients ``(b, a)`` in powers of ``z^-1``, ``a[0] = 1``."""
        b, a = signal.sos2tf(self.sos)
        return np.asarray(b, dtype=float), np.asarray(a, dtype=float)

    def zpk(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
        """Zeros, poles (in z) and gain."""
        z, p, k = signal.sos2zpk(self.sos)
        return np.asarray(z, dtype=complex), np.asarray(p, dtype=complex), float(k)

    @property
    def poles(self) -> NDArray[np.complex128]:
        """All poles in the z-plane (two per section)."""
        return _section_roots(self.sos[:, 3:])

    @functools.cached_property
    def max_pole_radius(self) -> float:
        """The largest pole modulus: < 1 for a stable filter (computed once, asked often)."""
        return float(np.max(np.abs(self.poles)))

    @property
    def is_stable(self) -> bool:
        """True when every pole is strictly inside the unit circle."""
        return self.max_pole_radius < 1.0

    # --- frequency domain ----------------------------------------------------------------
    def _evaluate(self, z: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self._evaluate_inverse(1.0 / z)

    def _evaluate_inverse(self, zi: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """``H`` at points given by ``z^-1``, evaluated in place.

        The sections' numerators and denominators are multiplied separately and divided once
        (one complex division per point).
        """
        num = den = None
        for b0, b1, b2, _, a1, a2 in self.sos:
            n = zi * b2
            n += b1
            n *= zi
            n += b0
            d = zi * a2
            d += a1
            d *= zi
            d += 1.0
            if num is None:
                num, den = n, d
            else:
                num *= n
                den *= d
        num /= den
        return num

    @property
    def dc_gain(self) -> float:
        """``H(1)``: the ratio of the settled output to a constant input (inf for a pole at 1)."""
        num = self.sos[:, :3].sum(axis=1)
        den = self.sos[:, 3:].sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.prod(num / den))

    #: the residual definitions this kind has: |H(p)| only (a filter has no last impulse)
    definitions: ClassVar[tuple[str, ...]] = ("ratio",)
    #: not a finite impulse response: the shaped command only settles (to a tolerance)
    fir: ClassVar[bool] = False

    def vibration(self, frequency: ArrayLike, damping: ArrayLike = 0.0, *,
                  definition: str = "auto") -> NDArray[np.float64]:
        """Residual vibration ratio V = ``|H(exp(p / fs))| / H(1)`` on 2nd-order modes.

        See :func:`~inputshaping.residual_vibration` (``"ratio"`` is the only definition).
        """
        from inputshaping.sensitivity import mode_grid, poles, resolve_definition

        resolve_definition(self, definition)
        f, z = mode_grid(frequency, damping)
        p = poles(2.0 * math.pi * f, z)
        return np.abs(self.transfer(p)).reshape(p.shape)

    def sampled(self, fs: float) -> SosShaper:
        """The filter at rate `fs`: itself, whose rate it must be (sections do not resample)."""
        check_rate(self.fs, fs)
        return self

    def c_parts(self, macro: str, max_delay: int = 0) -> tuple[str, str, list[str]]:
        """The sections' C header parts: :func:`~inputshaping.export.sections_c_parts`."""
        from inputshaping.export import sections_c_parts

        return sections_c_parts(self, macro, max_delay)

    def stream_engine(self, dtype: Any, backend: str, **options: Any) -> tuple[str, Any]:
        """The sections' streaming engine for :class:`~inputshaping.StreamShaper`.

        See :func:`~inputshaping.stream.shaper.sections_engine` (`dtype`, `backend` and the
        stream's `options`).
        """
        from inputshaping.stream.shaper import sections_engine

        return sections_engine(self, dtype, backend, **options)

    def staircase(self) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """The shaped unit step sampled and held, run until it settles to 1e-9.

        Returns (sample times in s, value held from each, final value = the DC gain).
        """
        y = np.array(self._step)
        return np.arange(y.size) / self.fs, y, float(self.dc_gain)

    def points(self, reach: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(gains, times): the sampled impulse response, the increments of :meth:`staircase`.

        What sums over impulses read (Klipper's smoothing); `reach` is ignored here.
        """
        t, y, _ = self.staircase()
        return np.diff(y, prepend=0.0), t

    @functools.cached_property
    def _step(self) -> NDArray[np.float64]:
        # the shaped unit step settled to 1e-9, computed once (the shaper is immutable)
        return frozen(self.shape(np.ones(1), settle_tolerance=1e-9))

    @property
    def duration(self) -> float:
        """Time of the shaped unit step's last sample before it settles to 1e-9, in s."""
        return (self._step.size - 1) / self.fs

    def frequency_response(self, frequencies: ArrayLike) -> FrequencyResponse:
        """The complex response ``H(exp(j 2 pi f / fs))`` at frequencies in Hz.

        Parameters
        ----------
        frequencies : array_like
            Frequencies in Hz, >= 0.

        Returns
        -------
        FrequencyResponse
            Not DC-normalized, so a DC gain error stays visible. For an unstable filter
            ``stable`` is False and the result is formal (no steady state follows it).
        """
        f = check.finite_array("frequencies", frequencies)
        if np.any(f < 0):
            raise check.ParameterError("frequencies must be >= 0")
        h = self._evaluate_inverse(np.exp(-2j * math.pi * f / self.fs))
        return FrequencyResponse(f, h, self.fs, self.name, self.is_stable)

    def transfer(self, p: ArrayLike) -> NDArray[np.complex128]:
        """``H(exp(p / fs)) / H(1)`` at continuous-time poles p (rad/s).

        This is what :func:`~inputshaping.residual_vibration` evaluates for an IIR shaper.

        Parameters
        ----------
        p : array_like
            Complex poles in rad/s.

        Returns
        -------
        numpy.ndarray
            Complex, same shape as `p`.

        Warns
        -----
        UnstableFilterWarning
            When the filter is unstable: the ratio then describes no residual vibration, since
            the filter's own output diverges.
        """
        pp = np.asarray(p, dtype=complex)
        if not np.all(np.isfinite(pp)):
            raise check.ParameterError("p must contain only finite numbers")
        if not self.is_stable:
            warnings.warn(
                f"{self._label()} is unstable (largest pole radius {self.max_pole_radius:.6g}): "
                "its output diverges, so H(p)/H(1) is no residual vibration ratio",
                UnstableFilterWarning, stacklevel=2)
        dc = self.dc_gain
        if not math.isfinite(dc) or dc == 0.0:
            raise check.ParameterError(
                f"{self._label()} has DC gain {dc:g}: the residual vibration ratio needs a "
                "finite, non-zero DC gain")
        h = self._evaluate_inverse(np.exp(pp * (-1.0 / self.fs)))
        h /= dc
        return h

    def group_delay(self, frequencies: ArrayLike) -> NDArray[np.float64]:
        """Group delay in seconds at frequencies in Hz.

        Computed root by root, so it is exact near zeros on the unit circle (a Chebyshev II
        stop band), where a root on the circle contributes half a sample; at the root itself
        the phase jumps by pi and the value given is that of its neighbourhood.

        Parameters
        ----------
        frequencies : array_like
            Frequencies in Hz, >= 0.

        Returns
        -------
        numpy.ndarray
            Seconds, same shape as `frequencies`.
        """
        f = check.finite_array("frequencies", frequencies)
        if np.any(f < 0):
            raise check.ParameterError("frequencies must be >= 0")
        w = 2 * math.pi * f / self.fs
        total = np.zeros(f.shape)
        for row in self.sos:
            b = row[:3]
            lead = int(np.argmax(b != 0))
            total += lead + _factor_delay(np.roots(b[lead:]).astype(complex), w)
            total -= _factor_delay(np.roots(row[3:]).astype(complex), w)
        return total / self.fs

    # --- time domain ---------------------------------------------------------------------
    def _label(self) -> str:
        return f"filter {self.name!r}" if self.name else "the filter"

    @renamed_keywords(tolerance="settle_tolerance")
    def settle_window(self, settle_tolerance: float) -> int:
        """Samples for the slowest pole's envelope to shrink by `settle_tolerance`, in (0, 1).

        (``tolerance``: the deprecated spelling.)
        """
        tol = check.fraction("settle_tolerance", settle_tolerance)
        r = self.max_pole_radius
        if r >= 1.0:
            raise UnstableFilterError(f"{self._label()} is unstable (largest pole radius "
                                      f"{r:.6g}): it never settles")
        n_fir = 2 * self.n_sections + 1
        if r == 0.0:
            return n_fir
        return max(n_fir, math.ceil(math.log(tol) / math.log(r)))

    @renamed_keywords(settle_tol="settle_tolerance")
    def shape(self, command: ArrayLike, fs: float | None = None, *,
              settle_tolerance: float = 1e-9, tail: int | None = None,
              allow_unstable: bool = False) -> NDArray[np.float64]:
        """Filter a sampled command, running on until the output has settled.

        The filter starts at rest; after its end the command is held at its last value. With
        ``tail=None`` the output ends with the first sample from which on every sample is
        within ``settle_tolerance * max(|command|)`` of the settled value
        ``dc_gain * command[-1]`` (up to rounding); that is checked over a quiet window at
        least as long as the slowest pole takes to decay by `settle_tolerance`. Holding the
        last output sample therefore keeps the whole shaped move, to that tolerance.

        Parameters
        ----------
        command : array_like
            1-D sampled command at this filter's rate.
        fs : float, optional
            The command's rate in Hz; if given it must equal the filter's own `fs`.
        settle_tolerance : float, optional
            Relative settling tolerance, in (0, 1); default 1e-9 (``settle_tol``: the
            deprecated spelling).
        tail : int, optional
            Instead, run exactly this many samples past the command (>= 0).
        allow_unstable : bool, optional
            Simulate an unstable filter anyway (with a warning); `tail` is then required.

        Returns
        -------
        numpy.ndarray
            The shaped command, at least as long as `command`.

        Raises
        ------
        UnstableFilterError
            For an unstable filter unless `allow_unstable` is True.
        """
        check_rate(self.fs, fs)
        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        tol = check.fraction("settle_tolerance", settle_tolerance)
        if tail is not None:
            tail = check.integer("tail", tail, 0)
            check.sample_count(x.size + tail, "the shaped command (command + tail)")
        if not self.is_stable:
            why = (f"{self._label()} is unstable (largest pole radius "
                   f"{self.max_pole_radius:.6g} >= 1): its output grows without bound")
            if not allow_unstable:
                raise UnstableFilterError(f"{why}; pass allow_unstable=True and a tail to "
                                          "simulate it anyway")
            if tail is None:
                raise check.ParameterError(f"{why} and never settles: give tail")
            warnings.warn(why, UnstableFilterWarning, stacklevel=2)
        if tail is not None:
            with np.errstate(over="ignore", invalid="ignore"):
                return signal.sosfilt(self.sos, np.concatenate([x, np.full(tail, x[-1])]))
        return self._shape_settled(x, tol)

    def _shape_settled(self, x: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
        y, zi = signal.sosfilt(self.sos, x, zi=np.zeros((self.n_sections, 2)))
        final = self.dc_gain * x[-1]
        scale = float(np.max(np.abs(x)))
        if scale == 0.0:
            return y
        limit = tol * scale
        window = self.settle_window(tol)
        # the cost is known before anything is allocated: a pole this close to z = 1 needs a
        # quiet window longer than the whole run allowed
        if x.size + window > check.MAX_SAMPLES:
            raise check.DesignError(
                f"{self._label()} cannot settle to {tol:g} within {check.MAX_SAMPLES:.0e} "
                f"samples (its slowest pole, radius {self.max_pole_radius:.12g}, needs "
                f"{window:.3g})")
        blocks = [y]
        held = np.full(window, x[-1])
        total = 0
        while True:
            if x.size + total + window > check.MAX_SAMPLES:  # checked before the block is made
                raise check.DesignError(f"{self._label()} did not settle to {tol:g} within "
                                        f"{check.MAX_SAMPLES:.0e} samples")
            block, zi = signal.sosfilt(self.sos, held, zi=zi)
            blocks.append(block)
            total += window
            if np.all(np.abs(block - final) <= limit):
                break
            # flat over a window in which the slowest pole decays by tol: settled, at the
            # steady state of the floating-point recursion (which may differ from the exact
            # dc_gain * x[-1] by rounding amplified by poles near z = 1)
            if np.ptp(block) <= limit:
                final = float(block[-1])
                break
        out = np.concatenate(blocks)
        bad = np.flatnonzero(np.abs(out - final) > limit)
        end = max(x.size, int(bad[-1]) + 2 if bad.size else 0)
        return out[:end]

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return (f"SosShaper({label}n_sections={self.n_sections}, fs={self.fs:g}, "
                f"stable={self.is_stable})")
