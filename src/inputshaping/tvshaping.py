r"""Time-varying shaping: shapers that follow a rope length l(t) while the crane hoists.

Impulse shapers. With a hoisting rope the payload's horizontal offset from the trolley,
``q = l theta``, obeys ``q'' + w(t)^2 q = -x''`` exactly in the linearized model (expand
``(l theta)''`` in ``l theta'' + 2 l' theta' + g theta = -x''``), with

    w(t) = sqrt((g - l''(t)) / l(t))

(``sqrt(g / l)`` for a steady rope; ``l''`` is taken from a profile that gives it, such as
:class:`~inputshaping.Hoist`). Its phase is ``Phi(t) = integral_0^t w(s) ds``. A shaper form
(ZV, ZVD, EI, CV) designed at 1 Hz puts its impulses at phases ``phi_i = 2 pi t_i``; the
time-varying shaper keeps those phases: at output time t the i-th impulse reads the command at
the time ``s_i(t)`` with

    Phi(t) - Phi(s_i(t)) = phi_i,     delay tau_i(t) = t - s_i(t),

so for a constant rope it is the fixed shaper exactly. Two weightings of the velocity command v:

``"scaled"`` (default)
    ``c sum_i A_i v(s_i(t))``: the convolution in the phase domain, scaled by the constant c
    that keeps the move's distance (c differs from 1 by the relative change of the mean delay,
    about 10 % for a 1 -> 0.4 m hoist in 2 s, so the peak speed changes by as much);
``"jacobian"``
    ``sum_i A_i v(s_i(t)) w(t) / w(s_i(t))``: the derivative of the shaped position
    ``sum_i A_i x(s_i(t))``, which keeps the distance with the peak speed, but weights the
    impulses so that fast hoists leave several times more swing (measured in the hoisting
    reproduction and the tests).

Before t = 0 and after the profile ends the rope is held at its end length.

IIR band-stops. :func:`switch_sos` runs a sequence of SOS filters, one chosen per sample, with
a stated hand-over of the state at each switch:

``"keep"``
    the direct-form-II-transposed state is carried over unchanged (naive: its meaning depends on
    the coefficients, so a switch leaves a transient);
``"history"``
    each section's state is rebuilt under the new coefficients from that section's last two
    inputs and outputs (direct form I memory, which does not depend on the coefficients; the
    sections are first scaled to unit DC gain each, so a command at rest or at constant speed
    switches without any transient);
``"reset"``
    the new filter starts at its steady state for the current input (``sosfilt_zi``): bumpless
    only if the command is at rest;
``"bank"``
    every filter runs on the whole command from the start and the output switches between
    their outputs (no transient after the switch, a jump at it);
``"crossfade"``
    the bank, with a linear fade of `fade` samples from the old output to the new one.

:func:`handover_transient` measures what a switch leaves. :class:`TimeVaryingIIR` is a lattice
of Chebyshev II band-stops of one shape at geometrically spaced centres, the one nearest the
instantaneous frequency selected at each sample.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate, signal

from inputshaping import _validation as check
from inputshaping.shaper import Shaper

__all__ = ["TimeVaryingIIR", "TimeVaryingShaper", "Transient", "accumulated_phase",
           "handover_transient", "same_distance", "switch_sos", "time_varying",
           "time_varying_iir"]

_FORMS = ("zv", "zvd", "ei", "cv")
_HANDOVERS = ("keep", "history", "reset", "bank", "crossfade")
# the phase table is this many times finer than the sample grid (Simpson error ~ 1/oversample^4)
_OVERSAMPLE = 16
_IDENTITY = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0])
# most filters a lattice may hold
_MAX_LATTICE = 2000


def _rope(rope: Any, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(l, l'')`` at times `t` from a Hoist, a SampledRope, a callable or a constant."""
    if callable(rope):
        out = rope(t)
        length, accel = (out[0], out[2]) if isinstance(out, tuple) else (out, 0.0)
        length = np.broadcast_to(np.asarray(length, dtype=float), t.shape)
        accel = np.broadcast_to(np.asarray(accel, dtype=float), t.shape)
    else:
        length, accel = np.full(t.shape, check.positive("rope", rope)), np.zeros(t.shape)
    if not np.all(np.isfinite(length)) or np.any(length <= 0) or not np.all(np.isfinite(accel)):
        raise check.ParameterError("rope lengths must be finite and > 0 m")
    return length, accel


def _omega(rope: Any, t: NDArray[np.float64], gravity: float) -> NDArray[np.float64]:
    """``sqrt((g - l'') / l)`` in rad/s (module docstring)."""
    length, accel = _rope(rope, t)
    if np.any(accel >= gravity):
        raise check.ParameterError(f"the rope's acceleration l'' must stay below gravity "
                                   f"({gravity:g} m/s^2), got {float(np.max(accel)):g}")
    return np.sqrt((gravity - accel) / length)


def accumulated_phase(rope: Any, t: ArrayLike, *, gravity: float = 9.81) -> NDArray[np.float64]:
    """Phase ``Phi(t) = integral_0^t w(s) ds`` of a pendulum of varying length (rad).

    Parameters
    ----------
    rope : Hoist, SampledRope, callable or float
        The rope length in m: a profile returning ``(l, l', l'')`` or ``l`` at an array of
        times, or a constant. ``w = sqrt((g - l'') / l)`` (``l'' = 0`` without a profile).
    t : array_like
        Times in s, increasing (negative times allowed: the rope is then at its start length).
    gravity : float, optional
        m/s^2, > 0.

    Returns
    -------
    numpy.ndarray
        Phi at `t` (0 at t = 0), by Simpson's rule on a grid 16 times finer than `t`.
    """
    g = check.positive("gravity", gravity)
    tt = check.finite_array("t", t, ndim=1)
    if tt.size == 0 or np.any(np.diff(tt) <= 0):
        raise check.ParameterError("t must be non-empty and strictly increasing")
    check.sample_count(tt.size * _OVERSAMPLE, "the phase table")
    pts = np.unique(np.append(tt, 0.0))
    fine = np.append(_refine(pts), pts[-1])
    w = _omega(rope, fine, g)
    phi = integrate.cumulative_simpson(w, x=fine, initial=0.0)
    phi -= np.interp(0.0, fine, phi)
    return np.interp(tt, fine, phi)


def _refine(grid: NDArray[np.float64]) -> NDArray[np.float64]:
    steps = np.linspace(0.0, 1.0, _OVERSAMPLE + 1)[:-1]
    return (grid[:-1, None] + np.diff(grid)[:, None] * steps[None, :]).ravel()


def _form(form: str, damping: float, vtol: float) -> Shaper:
    from inputshaping.impulse import ei, zv, zvd
    from inputshaping.robust import cv

    form = check.choice("form", form, _FORMS)
    z = check.damping(damping)
    v = check.fraction("vtol", vtol)
    return {"zv": lambda: zv(1.0, z), "zvd": lambda: zvd(1.0, z),
            "ei": lambda: ei(1.0, z, v), "cv": lambda: cv(1.0, z, 1, v)}[form]()


@dataclass(frozen=True, eq=False)
class TimeVaryingShaper:
    """An impulse shaper whose delays follow the pendulum's accumulated phase.

    Attributes
    ----------
    base : Shaper
        The form at 1 Hz (natural frequency); its impulse phases are ``2 pi base.times``.
    rope : Any
        The rope-length profile (see :func:`accumulated_phase`).
    fs : float
        Sampling rate of the commands in Hz.
    gravity : float
        m/s^2.
    weighting : {"scaled", "jacobian"}
        How the velocity is shaped (module docstring).
    """

    base: Shaper
    rope: Any
    fs: float
    gravity: float = 9.81
    weighting: str = "scaled"

    def __post_init__(self) -> None:
        if not isinstance(self.base, Shaper):
            raise TypeError(f"base must be a Shaper, got {type(self.base).__name__}")
        object.__setattr__(self, "fs", check.positive("fs", self.fs))
        object.__setattr__(self, "gravity", check.positive("gravity", self.gravity))
        check.choice("weighting", self.weighting, ("scaled", "jacobian"))

    @property
    def phases(self) -> NDArray[np.float64]:
        """The impulse phases in rad (``2 pi`` times the 1 Hz form's times)."""
        return 2 * math.pi * self.base.times

    @property
    def amplitudes(self) -> NDArray[np.float64]:
        """The impulse amplitudes (those of the form, summing to one)."""
        return self.base.amplitudes

    def frequency(self, t: ArrayLike) -> NDArray[np.float64]:
        """Instantaneous swing frequency ``w(t) / (2 pi)`` in Hz at times `t`."""
        tt = check.finite_array("t", t)
        return _omega(self.rope, tt, self.gravity) / (2 * math.pi)

    def _sources(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """``s_i(t)``, shape ``(n_impulses, len(t))``, `t` increasing."""
        f_min = float(np.min(self.frequency(t)))
        # the earliest source: the longest delay at the lowest frequency seen, with margin
        lead = 1.5 * self.phases[-1] / (2 * math.pi * min(f_min, float(self.frequency(
            np.array([0.0]))[0]))) + 1.0 / self.fs
        # Phi on a grid 4 times finer than the samples: its linear inversion errs by
        # ~ h^2 |w'| / 8, under 1e-5 rad for ropes of 0.4-1 m hoisted at 1 m/s at 100 Hz
        h = 0.25 / self.fs
        check.sample_count((t[-1] + lead) / h * _OVERSAMPLE, "the phase table")
        grid = np.arange(math.floor(-lead / h), math.ceil(t[-1] / h) + 1) * h
        phi = accumulated_phase(self.rope, grid, gravity=self.gravity)
        target = np.interp(t, grid, phi)[None, :] - self.phases[:, None]
        return np.interp(target, phi, grid)

    def delays(self, t: ArrayLike) -> NDArray[np.float64]:
        """Delays ``tau_i(t)`` in s of each impulse at output times `t`.

        Parameters
        ----------
        t : array_like
            Output times in s, 1-D, strictly increasing.

        Returns
        -------
        numpy.ndarray
            ``(n_impulses, len(t))``; row 0 is zero.
        """
        tt = check.finite_array("t", t, ndim=1)
        if tt.size == 0 or np.any(np.diff(tt) <= 0):
            raise check.ParameterError("t must be non-empty and strictly increasing")
        return tt[None, :] - self._sources(tt)

    def shape(self, command: ArrayLike) -> NDArray[np.float64]:
        """Shape a sampled velocity command, keeping its distance.

        Parameters
        ----------
        command : array_like
            1-D velocity command at `fs`, linear between samples, held at its last value after
            its end.

        Returns
        -------
        numpy.ndarray
            The shaped velocity at the samples (module docstring: the weightings), longer
            than the command by the longest delay met; its trapezoidal integral equals the
            command's.
        """
        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        t_cmd = np.arange(x.size) / self.fs
        longest = float(np.max(self.delays(t_cmd)[-1])) if x.size > 1 else 0.0
        f_end = self.frequency(np.array([t_cmd[-1], t_cmd[-1] + 10 * longest + 1.0]))
        extra = math.ceil(self.fs * max(longest, self.phases[-1] / (2 * math.pi * f_end.min())))
        n_out = x.size + extra + 1
        check.sample_count(n_out * len(self.phases), "the time-varying shaper")
        t = np.arange(n_out) / self.fs
        src = self._sources(t)
        v = np.interp(src, t_cmd, x, left=0.0, right=x[-1])
        if self.weighting == "jacobian":
            gain = self.frequency(t)[None, :] / self.frequency(src)
            return np.sum(self.amplitudes[:, None] * v * gain, axis=0)
        return same_distance(np.sum(self.amplitudes[:, None] * v, axis=0), x)


def time_varying(form: str, rope: Any, fs: float, *, damping: float = 0.0, vtol: float = 0.05,
                 gravity: float = 9.81, weighting: str = "scaled") -> TimeVaryingShaper:
    """Design a time-varying impulse shaper for a rope-length profile.

    Parameters
    ----------
    form : {"zv", "zvd", "ei", "cv"}
        The shaper form whose impulse phases are kept.
    rope : Hoist, SampledRope, callable or float
        The rope length in m over time (see :func:`accumulated_phase`).
    fs : float
        Sampling rate of the commands in Hz, > 0.
    damping : float, optional
        Damping ratio of the swing, in [0, 1) (the form is designed for it).
    vtol : float, optional
        Tolerance of the EI and CV forms, in (0, 1).
    gravity : float, optional
        m/s^2, > 0.
    weighting : {"scaled", "jacobian"}
        How the velocity is shaped (module docstring).

    Returns
    -------
    TimeVaryingShaper
        Call :meth:`~TimeVaryingShaper.shape` on a velocity command.

    Examples
    --------
    >>> import inputshaping as ish
    >>> s = ish.time_varying("zv", 0.8, 100.0)
    >>> d = s.delays([1.0])[1, 0]
    >>> bool(abs(d - 0.5 / ish.Crane2D().natural_frequency) < 1e-9)
    True
    """
    base = _form(form, damping, vtol)
    return TimeVaryingShaper(base, rope, check.positive("fs", fs),
                             check.positive("gravity", gravity),
                             check.choice("weighting", weighting, ("scaled", "jacobian")))


def same_distance(shaped: ArrayLike, command: ArrayLike) -> NDArray[np.float64]:
    """Scale a shaped velocity so it moves as far as the command (trapezoidal sums).

    Parameters
    ----------
    shaped : array_like
        The shaped velocity samples.
    command : array_like
        The velocity command it came from, same rate.

    Returns
    -------
    numpy.ndarray
        ``shaped`` times the ratio of the distances (unchanged if it does not move).
    """
    y = check.finite_array("shaped", shaped, ndim=1)
    x = check.finite_array("command", command, ndim=1)

    def distance(a: NDArray[np.float64]) -> float:
        return float(np.sum(a) - 0.5 * (a[0] + a[-1])) if a.size else 0.0

    moved = distance(y)
    return y * (distance(x) / moved) if moved != 0 else y


def _padded(filters: Sequence[Any]) -> NDArray[np.float64]:
    """All filters as one ``(n_filters, n_sections, 6)`` array, padded with identity sections."""
    mats = [np.asarray(getattr(f, "sos", f), dtype=float) for f in filters]
    if not mats or any(m.ndim != 2 or m.shape[1] != 6 for m in mats):
        raise check.ParameterError("filters must be a non-empty sequence of SOS arrays (n, 6)")
    n = max(m.shape[0] for m in mats)
    out = np.tile(_IDENTITY, (len(mats), n, 1))
    for k, raw in enumerate(mats):
        m = raw / raw[:, 3:4]
        # unit DC gain per section (the rest in the first), so that in steady state every
        # section's input and output are the same whatever the filter: the "history"
        # hand-over is then bumpless on a command at rest or cruising
        dc = m[:, :3].sum(axis=1) / m[:, 3:].sum(axis=1)
        if np.all(np.isfinite(dc)) and np.all(dc != 0):
            m[:, :3] /= dc[:, None]
            m[0, :3] *= np.prod(dc)
        out[k, :m.shape[0]] = m
    return out


def _history_state(sos: NDArray[np.float64], u: NDArray[np.float64],
                   y: NDArray[np.float64]) -> NDArray[np.float64]:
    """DF2T state of each section from its last two inputs `u` and outputs `y`, ``(n, 2)``.

    ``u[:, -1], y[:, -1]`` are the latest; with ``z1 = b1 u1 - a1 y1 + b2 u2 - a2 y2`` and
    ``z2 = b2 u1 - a2 y1`` the next output is exactly that of direct form I.
    """
    b1, b2, a1, a2 = sos[:, 1], sos[:, 2], sos[:, 4], sos[:, 5]
    u1, u2, y1, y2 = u[:, -1], u[:, -2], y[:, -1], y[:, -2]
    return np.stack([b1 * u1 - a1 * y1 + b2 * u2 - a2 * y2, b2 * u1 - a2 * y1], axis=1)


def switch_sos(command: ArrayLike, filters: Sequence[Any], index: ArrayLike, *,
               handover: str = "history", fade: int = 0) -> NDArray[np.float64]:
    """Filter a command with the SOS filter ``filters[index[n]]`` at each sample n.

    Parameters
    ----------
    command : array_like
        1-D command (the filters start at rest).
    filters : sequence of SosShaper or array_like
        The filters (``(n, 6)`` sections each; fewer sections are padded with identities).
    index : array_like of int
        Which filter runs at each sample, same length as `command`.
    handover : {"keep", "history", "reset", "bank", "crossfade"}
        What happens to the state at a switch (module docstring).
    fade : int, optional
        Crossfade length in samples for ``"crossfade"``, >= 1 (ignored otherwise).

    Returns
    -------
    numpy.ndarray
        The output, as long as `command`.
    """
    x = check.finite_array("command", command, ndim=1)
    sos = _padded(filters)
    idx = np.asarray(index)
    if idx.shape != x.shape or not np.issubdtype(idx.dtype, np.integer):
        raise check.ParameterError(f"index must be {x.size} integers, got shape {idx.shape}")
    if idx.size and (idx.min() < 0 or idx.max() >= sos.shape[0]):
        raise check.ParameterError(f"index must be in 0..{sos.shape[0] - 1}")
    handover = check.choice("handover", handover, _HANDOVERS)
    if x.size == 0:
        return x.copy()
    if handover in ("bank", "crossfade"):
        used = np.unique(idx)
        outputs = np.zeros((sos.shape[0], x.size))
        for k in used:
            outputs[k] = signal.sosfilt(sos[k], x)
        y = outputs[idx, np.arange(x.size)]
        if handover == "crossfade":
            n_fade = check.integer("fade", fade, 1)
            starts = np.flatnonzero(np.diff(idx)) + 1
            for s in starts:
                end = min(s + n_fade, x.size)
                w = (np.arange(s, end) - s + 1) / (n_fade + 1)
                y[s:end] = (1 - w) * outputs[idx[s - 1], s:end] + w * y[s:end]
        return y
    starts = np.concatenate([[0], np.flatnonzero(np.diff(idx)) + 1, [x.size]])
    n_sec = sos.shape[1]
    state = np.zeros((n_sec, 2))
    hist_u, hist_y = np.zeros((n_sec, 2)), np.zeros((n_sec, 2))
    y = np.empty_like(x)
    for a, b in itertools.pairwise(starts):
        coefs = sos[idx[a]]
        if a > 0:
            # a padding (identity) section holds no state
            state[np.all(coefs == _IDENTITY, axis=1)] = 0.0
            if handover == "history":
                state = _history_state(coefs, hist_u, hist_y)
            elif handover == "reset":
                state = signal.sosfilt_zi(coefs) * x[a]
        u = x[a:b]
        for k in range(n_sec):
            out, zf = signal.sosfilt(coefs[k:k + 1], u, zi=state[k:k + 1])
            state[k] = zf[0]
            hist_u[k] = np.concatenate([hist_u[k], u])[-2:]
            hist_y[k] = np.concatenate([hist_y[k], out])[-2:]
            u = out
        y[a:b] = u
    return y


@dataclass(frozen=True)
class Transient:
    """What one filter switch leaves (see :func:`handover_transient`).

    Attributes
    ----------
    handover : str
        The strategy measured.
    max_deviation : float
        Largest ``|y - y_new|`` after the switch, over the command's peak: the distance from
        the output the new filter gives when it has always run.
    deviation_energy : float
        ``sum (y - y_new)^2`` after the switch over ``sum y_new^2`` there.
    jump : float
        ``|y[s] - y[s-1]|`` at the switch over the largest such step of ``y_new``.
    residual : float
        Residual vibration ratio of the whole switched output in an undamped mode at the new
        filter's frequency (its residual amplitude over the unshaped command's). The output
        before the switch is the same for every strategy, so compare strategies on one
        command and switch time.
    """

    handover: str
    max_deviation: float
    deviation_energy: float
    jump: float
    residual: float


def handover_transient(old: Any, new: Any, command: ArrayLike, switch_at: int, *,
                       handover: str = "history", fade: int = 8,
                       frequency: float | None = None) -> Transient:
    """Measure the transient a switch from `old` to `new` leaves on a command.

    Parameters
    ----------
    old, new : SosShaper
        The filters before and after the switch (same rate).
    command : array_like
        1-D command (e.g. a step or a velocity profile), ending at rest.
    switch_at : int
        The first sample run by `new`, 1 <= switch_at < len(command).
    handover : str, optional
        The strategy (see :func:`switch_sos`).
    fade : int, optional
        Crossfade length in samples.
    frequency : float, optional
        Mode frequency in Hz for `residual`; default ``new.design["frequency"]``.

    Returns
    -------
    Transient
        The measures.
    """
    x = check.finite_array("command", command, ndim=1)
    s = check.integer("switch_at", switch_at, 1, max(1, x.size - 1))
    idx = np.zeros(x.size, dtype=np.int64)
    idx[s:] = 1
    y = switch_sos(x, [old, new], idx, handover=handover, fade=fade)
    ref = signal.sosfilt(np.array(new.sos), x)
    peak = max(float(np.max(np.abs(x))), 1e-300)
    dev = y[s:] - ref[s:]
    steps = np.abs(np.diff(ref))
    f = (check.frequency(frequency) if frequency is not None
         else float(new.design["frequency"]))
    rot = np.exp(-2j * math.pi * f * np.arange(x.size) / new.fs)
    unshaped = abs(np.sum(np.diff(x, prepend=0.0) * rot))
    shaped = abs(np.sum(np.diff(y, prepend=0.0) * rot))
    return Transient(handover, float(np.max(np.abs(dev))) / peak,
                     float(np.sum(dev**2) / max(np.sum(ref[s:] ** 2), 1e-300)),
                     float(abs(y[s] - y[s - 1]) / max(float(steps.max()), 1e-300)),
                     float(shaped / max(unshaped, 1e-300)))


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
        f = _omega(self.rope, tt, self.gravity) / (2 * math.pi)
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
