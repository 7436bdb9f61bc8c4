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
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from inputshaping import _validation as check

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

FAMILIES = ("cheby2", "butter", "cheby1", "ellip", "notch")
# the longest tail shape() simulates while waiting for the filter to settle
_MAX_TAIL = 50_000_000
# Highest band-stop order (degree of H(z)), and the highest order iir_for_range searches up to.
_MAX_ORDER = 200
_MAX_SEARCH_ORDER = 60
# Largest attenuation or ripple in dB (10^(-A/20) far below float64 precision past it).
_MAX_DB = 300.0
# Smallest: below it 10^(A/10) - 1 loses its digits (and underflows to 0 near 1e-16 dB).
_MIN_DB = 1e-3
# Lowest band edge as a fraction of fs: below it the bilinear poles crowd z = 1 and the
# sections lose their precision (DC gain off by 1e-5 at 3e-7, by 20 % at 3e-9).
_MIN_EDGE_RATIO = 1e-6


class UnstableFilterError(check.DesignError):
    """An unstable filter was asked to shape a command (its output grows without bound)."""


class UnstableFilterWarning(RuntimeWarning):
    """A result computed for an unstable filter describes no steady state."""


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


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

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw.
        band : (float, float), optional
            A stop band to shade (Hz).
        marks : mapping of str to float, optional
            Labelled vertical lines (e.g. pendulum frequencies).
        floor_db : float, optional
            The lowest dB drawn (exact zeros are -inf).
        **kwargs
            Passed to ``ax.plot``.
        """
        from inputshaping import plot

        ax = plot._axes(ax)
        kwargs.setdefault("label", self.label or None)
        (line,) = ax.plot(self.frequencies, np.maximum(self.db, floor_db), **kwargs)
        if band is not None:
            ax.axvspan(*band, color="0.85", alpha=0.5, lw=0)
        for text, f in (marks or {}).items():
            ax.axvline(f, color="tab:red", lw=0.8, ls=":")
            ax.annotate(text, (f, 0.97), xycoords=("data", "axes fraction"), rotation=90,
                        fontsize=7, va="top", ha="right", color="tab:red")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("|H| [dB]")
        ax.grid(True, alpha=0.3, which="both")
        return line


@dataclass(frozen=True, eq=False, repr=False)
class SosShaper:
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
    ``sos`` is a read-only array, as the shaper is immutable. ``scipy.signal.sosfilt`` refuses
    read-only coefficients, so hand it a copy: ``sosfilt(np.array(f.sos), x)``; or use
    :meth:`shape` or :class:`~inputshaping.StreamShaper`.

    Examples
    --------
    >>> import inputshaping as ish
    >>> f = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    >>> f.is_stable, round(f.dc_gain, 9)
    (True, 1.0)
    >>> bool(ish.residual_vibration(f, 0.5573) <= 0.1)
    True
    """

    sos: NDArray[np.float64]
    fs: float
    name: str = ""
    design: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        s = check.finite_array("sos", self.sos)
        if s.ndim == 1 and s.size == 6:
            s = s.reshape(1, 6)
        if s.ndim != 2 or s.shape[1] != 6 or s.shape[0] == 0:
            raise check.ParameterError(f"sos must have shape (n, 6) with n >= 1, got {s.shape}")
        if np.any(s[:, 3] == 0):
            raise check.ParameterError("sos[:, 3] (a0 of each section) must be non-zero")
        s = s / s[:, 3:4]
        object.__setattr__(self, "sos", _frozen(s))
        object.__setattr__(self, "fs", check.positive("fs", self.fs))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "design", MappingProxyType(dict(self.design or {})))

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

    @property
    def max_pole_radius(self) -> float:
        """The largest pole modulus: < 1 for a stable filter."""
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

    def settle_window(self, tolerance: float) -> int:
        """Samples for the slowest pole's envelope to shrink by `tolerance`, in (0, 1)."""
        tol = check.fraction("tolerance", tolerance)
        r = self.max_pole_radius
        if r >= 1.0:
            raise UnstableFilterError(f"{self._label()} is unstable (largest pole radius "
                                      f"{r:.6g}): it never settles")
        n_fir = 2 * self.n_sections + 1
        if r == 0.0:
            return n_fir
        return max(n_fir, math.ceil(math.log(tol) / math.log(r)))

    def shape(self, command: ArrayLike, *, settle_tol: float = 1e-9, tail: int | None = None,
              allow_unstable: bool = False) -> NDArray[np.float64]:
        """Filter a sampled command, running on until the output has settled.

        The filter starts at rest; after its end the command is held at its last value. With
        ``tail=None`` the output ends with the first sample from which on every sample is
        within ``settle_tol * max(|command|)`` of the settled value ``dc_gain * command[-1]``
        (up to rounding); that is checked over a quiet window at least as long as the slowest
        pole takes to decay by `settle_tol`. Holding the last output sample therefore keeps the
        whole shaped move, to that tolerance.

        Parameters
        ----------
        command : array_like
            1-D sampled command at this filter's rate.
        settle_tol : float, optional
            Relative settling tolerance, in (0, 1); default 1e-9.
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
        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        tol = check.fraction("settle_tol", settle_tol)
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
                return signal.sosfilt(np.array(self.sos), np.concatenate([x, np.full(tail, x[-1])]))
        return self._shape_settled(x, tol)

    def _shape_settled(self, x: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
        y, zi = signal.sosfilt(np.array(self.sos), x, zi=np.zeros((self.n_sections, 2)))
        final = self.dc_gain * x[-1]
        scale = float(np.max(np.abs(x)))
        if scale == 0.0:
            return y
        limit = tol * scale
        window = self.settle_window(tol)
        # the cost is known before anything is allocated: a pole this close to z = 1 needs a
        # quiet window longer than the whole tail allowed
        if window > _MAX_TAIL:
            raise check.DesignError(
                f"{self._label()} cannot settle to {tol:g} within {_MAX_TAIL} samples (its "
                f"slowest pole, radius {self.max_pole_radius:.12g}, needs {window:.3g})")
        blocks = [y]
        held = np.full(window, x[-1])
        total = 0
        while True:
            if total + window > _MAX_TAIL:  # checked before the block is made
                raise check.DesignError(
                    f"{self._label()} did not settle to {tol:g} within {_MAX_TAIL} samples")
            block, zi = signal.sosfilt(np.array(self.sos), held, zi=zi)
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


# --- design ------------------------------------------------------------------------------
def _order(order: Any, name: str = "order", high: int | None = None) -> int:
    n = check.integer(name, order, 2)
    if n % 2:
        raise check.ParameterError(
            f"{name} must be even (a band-stop has two poles per prototype pole), got {n}")
    top = _MAX_ORDER if high is None else high
    if n > top:
        raise check.ParameterError(f"{name} must be even, in 2..{top}, got {n}")
    return n


def _band(band: Any, fs: float, name: str = "band") -> tuple[float, float]:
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


def _attenuation(value: Any, name: str = "attenuation_db") -> float:
    a = check.finite(name, value)
    if not a > 0:
        raise check.ParameterError(f"{name} must be > 0 dB, got {a:g}")
    if a < _MIN_DB:
        raise check.ParameterError(f"{name} must be >= {_MIN_DB:g} dB, got {a:g}")
    if a > _MAX_DB:
        raise check.ParameterError(f"{name} must be in (0, {_MAX_DB:g}] dB, got {a:g}")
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
    a_db = _attenuation(attenuation_db)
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
    n = _order(order)
    a_db = _attenuation(attenuation_db)
    lo, hi = _band(band, fs)
    k = 2.0 * fs if bilinear_k is None else check.positive("bilinear_k", bilinear_k)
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
    sos = signal.zpk2sos(z_d, p_d, k_d)
    design = {"family": "cheby2", "order": n, "attenuation_db": a_db, "band": [lo, hi],
              "prewarp": bool(prewarp), "bilinear_k": k, "frequency": math.sqrt(lo * hi),
              "damping": 0.0}
    return SosShaper(sos, fs, name=f"Cheby2-BS{n}", design=design)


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
    n = _order(order)
    lo, hi = _band(band, fs)
    a_db = _attenuation(attenuation_db)
    r_db = _attenuation(ripple_db, "ripple_db")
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


# --- quantization ------------------------------------------------------------------------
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


# --- design for a frequency range --------------------------------------------------------
def _prototype_edge(family: str, n: int, a_db: float, vtol: float) -> float:
    """Prototype frequency Omega_v where the low-pass magnitude falls to vtol (closed form)."""
    if family == "butter":
        return (1.0 / vtol**2 - 1.0) ** (1.0 / (2 * n))
    eps = 1.0 / math.sqrt(10.0 ** (a_db / 10.0) - 1.0)
    t = vtol / (eps * math.sqrt(1.0 - vtol**2))
    return 1.0 / math.cosh(math.acosh(max(t, 1.0)) / n)


def _edges_for(range_hz: tuple[float, float], omega_v: float, fs: float) -> tuple[float, float]:
    """Band edges whose V <= vtol region is exactly the range (undamped, prewarped)."""
    k = 2.0 * fs
    w_lo, w_hi = (k * math.tan(math.pi * f / fs) for f in range_hz)
    w0_sq, dw = w_lo * w_hi, omega_v * (w_hi - w_lo)
    w1 = (-dw + math.sqrt(dw * dw + 4.0 * w0_sq)) / 2.0
    w2 = w1 + dw
    return (fs / math.pi * math.atan(w1 / k), fs / math.pi * math.atan(w2 / k))


def iir_for_range(frequency_range: tuple[float, float], vtol: float, fs: float,
                  family: str = "cheby2", *, damping: float = 0.0, max_order: int = 10,
                  attenuations_db: ArrayLike = (0.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0)
                  ) -> SosShaper:
    """The fastest-settling band-stop that keeps V <= vtol over a frequency range.

    For each even order up to `max_order` (and for Chebyshev II each extra attenuation above
    the least that meets `vtol`), the band edges are placed in closed form so that the region
    where ``|H| <= vtol`` is exactly `frequency_range` (prewarped, undamped modes); a damped
    target is met by tightening the tolerance by bisection until V <= vtol holds on a dense
    grid over the range at `damping`. The candidate whose shaped step settles to 1 % soonest
    wins (ties to the lower order).

    Parameters
    ----------
    frequency_range : (float, float)
        Mode frequencies to suppress, Hz, ``0 < low < high < fs / 2``.
    vtol : float
        Residual vibration tolerance, in (0, 1).
    fs : float
        Sampling rate in Hz, > 0.
    family : {"cheby2", "butter"}
        The family searched.
    damping : float, optional
        Damping ratio of the modes, in [0, 1).
    max_order : int, optional
        Largest band-stop order tried (even, >= 2).
    attenuations_db : array_like, optional
        Extra attenuation (dB above the least) tried for Chebyshev II.

    Returns
    -------
    SosShaper
        ``design`` holds the range, vtol, the chosen order and edges, the 1 % settling time,
        the overshoot and undershoot of the shaped step, the largest V over the range and the
        number of candidates tried.

    Raises
    ------
    DesignError
        When no candidate meets the tolerance.
    """
    from inputshaping.response import step_costs
    from inputshaping.sensitivity import residual_vibration

    fs = check.positive("fs", fs)
    f_lo, f_hi = _band(frequency_range, fs, "frequency_range")
    vt = check.fraction("vtol", vtol)
    z = check.damping(damping)
    family = check.choice("family", family, ("cheby2", "butter"))
    top = _order(max_order, "max_order", _MAX_SEARCH_ORDER)
    extras = check.finite_array("attenuations_db", attenuations_db, ndim=1)
    if extras.size == 0 or np.any(extras < 0):
        raise check.ParameterError("attenuations_db must be a non-empty list of values >= 0")
    grid = np.geomspace(f_lo, f_hi, 2001)

    def build(n: int, extra: float, v_eff: float) -> SosShaper:
        a_db = -20.0 * math.log10(v_eff) + extra
        if a_db > _MAX_DB:
            raise check.DesignError(f"attenuation {a_db:g} dB is beyond {_MAX_DB:g} dB")
        edges = _edges_for((f_lo, f_hi), _prototype_edge(family, n // 2, a_db, v_eff), fs)
        if not 0 < edges[0] < edges[1] < fs / 2:
            raise check.DesignError("band edges fell outside (0, fs/2)")
        return iir_bandstop(n, edges, fs, family=family, attenuation_db=a_db)

    def worst(s: SosShaper) -> float:
        if not s.is_stable:  # rounding at extreme attenuations; V means nothing then
            raise check.DesignError(f"{s.name} is unstable")
        return float(np.max(residual_vibration(s, grid, z)))

    best: tuple[float, Any, SosShaper, float] | None = None
    tried = 0
    for n in range(2, top + 1, 2):
        for extra in (extras if family == "cheby2" else np.zeros(1)):
            try:
                s = build(n, float(extra), vt)
                v = worst(s)
                if v > vt * (1 + 1e-9):
                    lo_v, hi_v = 1e-3 * vt, vt
                    for _ in range(40):
                        mid = math.sqrt(lo_v * hi_v)
                        if worst(build(n, float(extra), mid)) > vt:
                            hi_v = mid
                        else:
                            lo_v = mid
                    s = build(n, float(extra), lo_v)
                    v = worst(s)
            except check.DesignError:
                continue
            tried += 1
            if v > vt * (1 + 1e-9) or not s.is_stable:
                continue
            try:
                costs = step_costs(s)
            except check.DesignError:  # a step that never settles (rounding near z = 1)
                continue
            if best is None or costs.settling_1pct < best[0] - 1e-12:
                best = (costs.settling_1pct, costs, s, v)
    if best is None:
        raise check.DesignError(
            f"no {family} band-stop up to order {top} keeps V <= {vt:g} over "
            f"{f_lo:g}..{f_hi:g} Hz at damping {z:g}")
    t1, costs, s, v = best
    design = {**s.design, "frequency_range": [f_lo, f_hi], "vtol": vt, "damping": z,
              "frequency": math.sqrt(f_lo * f_hi), "settling_1pct": t1,
              "overshoot": costs.overshoot, "undershoot": costs.undershoot,
              "max_vibration": v, "candidates": tried}
    return SosShaper(s.sos, fs, name=f"{s.name} for {f_lo:g}-{f_hi:g} Hz", design=design)
