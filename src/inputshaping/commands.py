"""Move commands: velocity profiles for point-to-point moves, steps, and shaping them.

Velocity profiles are sampled at ``fs`` and meant to be read linearly between samples (as the
crane simulation does), so the distance moved is the trapezoidal integral of the samples
(:func:`move_distance`). The trapezoidal and triangular profiles put their corners on samples:
the ramp and cruise times are rounded up to whole samples and the peak velocity lowered to
match, so the sampled profile moves exactly the requested distance and never exceeds a limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.protocol import AnyShaper, check_rate

__all__ = [
    "ShapedMove",
    "move_distance",
    "move_position",
    "s_curve_velocity",
    "shape_velocity",
    "step",
    "trapezoidal_velocity",
    "triangular_velocity",
]

# a time within this many samples of a whole number of samples is that number
_GRID_SLACK = 1e-9
def _ramp_profile(distance: float, ramp: int, cruise: int, fs: float) -> NDArray[np.float64]:
    """Samples of a trapezoid with `ramp`-sample ramps and a `cruise`-sample top."""
    peak = distance * fs / (ramp + cruise)
    total = 2 * ramp + cruise
    i = np.arange(total + 1)
    return peak * np.minimum(np.minimum(i / ramp, 1.0), (total - i) / ramp)


def trapezoidal_velocity(distance: float, max_velocity: float, max_acceleration: float,
                         fs: float) -> NDArray[np.float64]:
    """Sample a trapezoidal velocity profile for a point-to-point move.

    Accelerate at up to `max_acceleration`, cruise at up to `max_velocity`, decelerate. If the
    distance is too short to reach `max_velocity` the profile is triangular.

    Parameters
    ----------
    distance : float
        Distance to move in m, > 0.
    max_velocity : float
        Velocity limit in m/s, > 0.
    max_acceleration : float
        Acceleration limit in m/s^2, > 0.
    fs : float
        Sampling rate in Hz, > 0.

    Returns
    -------
    numpy.ndarray
        Velocity samples at ``k / fs``, starting and ending at 0.

    Examples
    --------
    >>> v = trapezoidal_velocity(1.2, 0.4, 0.8, 100.0)
    >>> v.size, float(v.max()), round(move_distance(v, 100.0), 12)
    (351, 0.4, 1.2)
    """
    ramp, cruise = _trapezoid_counts(distance, max_velocity, max_acceleration, fs)
    return _ramp_profile(float(distance), ramp, cruise, float(fs))


def _trapezoid_counts(distance: float, max_velocity: float, max_acceleration: float,
                      fs: float) -> tuple[int, int]:
    """Ramp and cruise lengths in samples of the sampled trapezoid."""
    d = check.positive("distance", distance)
    vmax = check.positive("max_velocity", max_velocity)
    amax = check.positive("max_acceleration", max_acceleration)
    fs = check.positive("fs", fs)
    ramp_time = vmax / amax
    duration = 2 * math.sqrt(d / amax) if d < vmax * ramp_time else d / vmax + ramp_time
    check.sample_count(duration * fs, "the profile")
    if duration * fs < 2:  # on fewer samples the grid, not the limits, sets the move
        raise check.ParameterError(
            f"fs = {fs:g} Hz samples the {duration:.4g} s move fewer than 2 times: give fs >= "
            f"{2 / duration:.3g} Hz")
    if d < vmax * vmax / amax:
        return max(1, math.ceil(math.sqrt(d / amax) * fs - _GRID_SLACK)), 0
    ramp = max(1, math.ceil(vmax / amax * fs - _GRID_SLACK))
    return ramp, max(0, math.ceil(d * fs / vmax - ramp - _GRID_SLACK))


def triangular_velocity(distance: float, max_acceleration: float,
                        fs: float) -> NDArray[np.float64]:
    """Sample a triangular (bang-bang acceleration) velocity profile.

    Parameters
    ----------
    distance : float
        Distance to move in m, > 0.
    max_acceleration : float
        Acceleration limit in m/s^2, > 0.
    fs : float
        Sampling rate in Hz, > 0.

    Returns
    -------
    numpy.ndarray
        Velocity samples, peak ``<= sqrt(distance * max_acceleration)``.

    Examples
    --------
    >>> v = triangular_velocity(1.0, 1.0, 10.0)
    >>> v.size, float(v.max())
    (21, 1.0)
    """
    d = check.positive("distance", distance)
    amax = check.positive("max_acceleration", max_acceleration)
    fs = check.positive("fs", fs)
    check.sample_count(2 * math.sqrt(d / amax) * fs, "the profile")
    ramp = max(1, math.ceil(math.sqrt(d / amax) * fs - _GRID_SLACK))
    return _ramp_profile(d, ramp, 0, fs)


def s_curve_velocity(distance: float, max_velocity: float, max_acceleration: float,
                     max_jerk: float, fs: float) -> NDArray[np.float64]:
    """Sample a jerk-limited (S-curve) velocity profile.

    The trapezoidal profile averaged over a moving window of ``a / max_jerk`` seconds (``a``
    its acceleration): the acceleration then ramps at no more than `max_jerk`, velocity and
    acceleration stay within their limits, and the distance is unchanged. When both limits are
    reached this is the classic 7-segment profile, of duration ``D / v + v / a + a / j``. If the
    cruise is shorter than the window, the window is doubled (the acceleration would otherwise
    swing by ``2 a`` within it): a slower profile, still within every limit.

    Parameters
    ----------
    distance : float
        Distance to move in m, > 0.
    max_velocity : float
        Velocity limit in m/s, > 0.
    max_acceleration : float
        Acceleration limit in m/s^2, > 0.
    max_jerk : float
        Jerk limit in m/s^3, > 0.
    fs : float
        Sampling rate in Hz, > 0.

    Returns
    -------
    numpy.ndarray
        Velocity samples, starting and ending at 0.

    Examples
    --------
    >>> v = s_curve_velocity(1.2, 0.4, 0.8, 4.0, 100.0)
    >>> jerk = np.diff(v, 2) * 100.0**2
    >>> round(move_distance(v, 100.0), 12), float(np.abs(jerk).max()) <= 4.0 + 1e-9
    (1.2, True)
    """
    jmax = check.positive("max_jerk", max_jerk)
    ramp, cruise = _trapezoid_counts(distance, max_velocity, max_acceleration, fs)
    v = _ramp_profile(float(distance), ramp, cruise, float(fs))
    accel = float(v.max()) * fs / ramp
    check.sample_count(v.size + 2 * accel * fs / jmax, "the profile")
    window = max(1, math.ceil(accel * fs / jmax - _GRID_SLACK))
    if window > cruise:
        # the window would span the end of the acceleration and the start of the deceleration,
        # where the acceleration changes by 2 a: widen it to keep the jerk within the limit
        window = max(1, math.ceil(2 * accel * fs / jmax - _GRID_SLACK))
    return np.convolve(v, np.full(window, 1.0 / window))


def step(duration: float, fs: float, amplitude: float = 1.0,
         delay: float = 0.0) -> NDArray[np.float64]:
    """Sample a step command.

    Parameters
    ----------
    duration : float
        Length of the command in s, > 0.
    fs : float
        Sampling rate in Hz, > 0.
    amplitude : float, optional
        Final value.
    delay : float, optional
        Time of the step in s, in ``[0, duration]``.

    Returns
    -------
    numpy.ndarray
        ``floor(duration * fs) + 1`` samples: 0 before `delay`, `amplitude` from it on.

    Examples
    --------
    >>> step(0.3, 10.0, 2.0, 0.1).tolist()
    [0.0, 2.0, 2.0, 2.0]
    """
    dur = check.positive("duration", duration)
    fs = check.positive("fs", fs)
    amp = check.finite("amplitude", amplitude)
    t0 = check.finite("delay", delay)
    if not 0 <= t0 <= dur:
        raise check.ParameterError(f"delay must be in [0, {dur:g}], got {t0:g}")
    check.sample_count(dur * fs + 1, "the step")
    n = math.floor(dur * fs + _GRID_SLACK) + 1
    return np.where(np.arange(n) >= t0 * fs - _GRID_SLACK, amp, 0.0)


def move_distance(velocity: ArrayLike, fs: float) -> float:
    """Distance moved by a sampled velocity profile (trapezoidal integral) in m.

    Parameters
    ----------
    velocity : array_like
        1-D velocity samples.
    fs : float
        Sampling rate in Hz, > 0.

    Returns
    -------
    float
        The distance.
    """
    v = check.finite_array("velocity", velocity, ndim=1)
    fs = check.positive("fs", fs)
    return float(np.trapezoid(v, dx=1.0 / fs))


def move_position(velocity: ArrayLike, fs: float) -> NDArray[np.float64]:
    """Position along a sampled velocity profile (running trapezoidal integral) in m.

    The position at every sample of a velocity read linearly between samples, as the crane
    simulation's trolley moves: ``x[0] = 0``, ``x[k] = sum_{i<k} (v[i] + v[i+1]) / (2 fs)``;
    its last value is :func:`move_distance` (summed in order, so up to rounding).

    Parameters
    ----------
    velocity : array_like
        Velocity samples along the last axis (any leading axes: one profile per row).
    fs : float
        Sampling rate in Hz, > 0.

    Returns
    -------
    numpy.ndarray
        Positions, the shape of `velocity`.

    Examples
    --------
    >>> move_position([0.0, 1.0, 1.0, 0.0], 2.0).tolist()
    [0.0, 0.25, 0.75, 1.0]
    """
    v = check.finite_array("velocity", velocity)
    fs = check.positive("fs", fs)
    if v.ndim == 0:
        raise check.ParameterError("velocity must be an array of samples, got a scalar")
    out = np.zeros(v.shape)
    np.cumsum(0.5 * (v[..., 1:] + v[..., :-1]), axis=-1, out=out[..., 1:])
    out[..., 1:] /= fs
    return out


@dataclass(frozen=True, eq=False, repr=False)
class ShapedMove:
    """A velocity profile before and after shaping, with the distance check.

    Attributes
    ----------
    original : numpy.ndarray
        The command velocity samples.
    velocity : numpy.ndarray
        The shaped velocity samples (longer: the shaper's delay, or an IIR filter's tail).
    fs : float
        Sampling rate in Hz.
    shaper_name : str
        The shaper's name.
    distance : float
        Distance of the original profile in m (the stated move).
    shaped_distance : float
        Distance of the shaped profile in m.
    dc_gain : float
        ``shaped_distance / distance``: 1 for a shaper that keeps the distance.
    truncated_distance : float
        Distance in the IIR tail dropped after it fell below 1e-9 of the peak (m).
    rtol : float
        Tolerance of `distance_ok`.
    """

    original: NDArray[np.float64]
    velocity: NDArray[np.float64]
    fs: float
    shaper_name: str
    distance: float
    shaped_distance: float
    dc_gain: float
    truncated_distance: float
    rtol: float

    def __repr__(self) -> str:
        return (f"ShapedMove({self.shaper_name!r}, distance={self.distance:.6g} m, "
                f"shaped_distance={self.shaped_distance:.6g} m, "
                f"relative_error={self.relative_error:.3g})")

    @property
    def distance_error(self) -> float:
        """``shaped_distance - distance`` in m."""
        return self.shaped_distance - self.distance

    @property
    def relative_error(self) -> float:
        """``distance_error / distance``."""
        return self.distance_error / self.distance

    @property
    def distance_ok(self) -> bool:
        """Whether the shaped move covers the stated distance within `rtol`."""
        return abs(self.relative_error) <= self.rtol

    @property
    def added_time(self) -> float:
        """How much longer the shaped profile is than the original, in s."""
        return (self.velocity.size - self.original.size) / self.fs

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Plot both velocity profiles against time (the paper's Fig. 4).

        Parameters and return value as :func:`inputshaping.plot.shaped_move`.
        """
        from inputshaping import plot

        return plot.shaped_move(self, ax, **kwargs)


def _iir_tail(shaper: AnyShaper, fs: float, tail: float | None) -> float:
    """Seconds of zeros to append so an IIR filter's response decays below 1e-9."""
    if tail is not None:
        return check.positive("tail", tail)
    settle_window = getattr(shaper, "settle_window", None)
    if settle_window is None:
        return 30.0
    # one sample more than the slowest pole needs, so the last sample is inside the tolerance
    return (settle_window(1e-9) + 1) / fs


def shape_velocity(velocity: ArrayLike, shaper: AnyShaper, fs: float, *, rtol: float = 1e-6,
                   strict: bool = False, tail: float | None = None) -> ShapedMove:
    """Shape a velocity profile with any shaper and check the distance it moves.

    Works with a :class:`~inputshaping.Shaper` (discretized by splitting, see
    :func:`~inputshaping.discretize`), a :class:`~inputshaping.DigitalShaper` at the same `fs`,
    or any object with a ``.shape(command)`` method (an IIR ``SosShaper``). An IIR filter's
    output never ends exactly: the profile is padded with zeros until the filter's slowest pole
    has decayed by 1e-9 (or for `tail` seconds), and the shaped profile is cut after its last
    sample above 1e-9 of the peak; the distance cut off is reported, not hidden.

    Parameters
    ----------
    velocity : array_like
        1-D velocity samples of a move (the last sample must be 0: the move ends).
    shaper : Shaper, DigitalShaper or object with ``.shape(command)``
        The shaper.
    fs : float
        Sampling rate in Hz, > 0.
    rtol : float, optional
        Relative distance tolerance of `ShapedMove.distance_ok`.
    strict : bool, optional
        Raise :class:`~inputshaping.DesignError` when the distance is off by more than `rtol`.
    tail : float, optional
        Seconds of zeros appended for an IIR filter (default from its poles).

    Returns
    -------
    ShapedMove
        The shaped profile and the distance check.

    Examples
    --------
    >>> import inputshaping as ish
    >>> m = shape_velocity(trapezoidal_velocity(1.2, 0.4, 0.8, 100.0), ish.zv(0.5573), 100.0)
    >>> round(m.shaped_distance, 12), m.distance_ok
    (1.2, True)
    """
    v = check.finite_array("velocity", velocity, ndim=1)
    fs = check.positive("fs", fs)
    rtol = check.positive("rtol", rtol)
    if v.size < 2:
        raise check.ParameterError("velocity must hold at least 2 samples")
    peak = float(np.abs(v).max())
    if not peak > 0:
        raise check.ParameterError("velocity must not be all zero")
    if abs(v[-1]) > 1e-12 * peak:
        raise check.ParameterError("velocity must end at 0 (the last sample is "
                                   f"{v[-1]:g}): a move comes to rest")
    truncated = 0.0
    if getattr(shaper, "fir", False):  # its output ends: the whole move, exactly
        shaped = shaper.shape(v, fs)
    elif callable(getattr(shaper, "shape", None)):
        # a filter (its output never ends exactly) or any object with .shape(command)
        shaper_fs = getattr(shaper, "fs", None)
        if shaper_fs is not None:
            check_rate(float(shaper_fs), fs)
        tail_s = _iir_tail(shaper, fs, tail)
        check.sample_count(v.size + tail_s * fs, "the shaped profile with its tail")
        pad = math.ceil(tail_s * fs)
        full = np.asarray(shaper.shape(np.concatenate([v, np.zeros(pad)])), dtype=float)
        if full.ndim != 1 or not np.all(np.isfinite(full)):
            raise check.DesignError("the shaper returned a non-finite or non-1-D output")
        big = np.flatnonzero(np.abs(full) > 1e-9 * max(float(np.abs(full).max()), 1e-300))
        end = int(big[-1]) + 2 if big.size else 1
        shaped = np.concatenate([full[:end], [0.0]]) if end > full.size else full[:end].copy()
        shaped[-1] = 0.0
        truncated = move_distance(full, fs) - move_distance(shaped, fs)
    else:
        raise TypeError(f"shaper must be a Shaper, a DigitalShaper or have .shape(command), "
                        f"got {type(shaper).__name__}")
    distance = move_distance(v, fs)
    if distance == 0:  # the DC gain is measured against the distance; 5e-324 m rounds to 0
        raise check.ParameterError(
            "the velocity command moves no distance (0 m), so the distance kept by shaping "
            "cannot be checked")
    shaped_distance = move_distance(shaped, fs)
    move = ShapedMove(v, shaped, fs, str(getattr(shaper, "name", "") or ""), distance,
                      shaped_distance, shaped_distance / distance, truncated, rtol)
    if strict and not move.distance_ok:
        raise check.DesignError(
            f"shaping with {move.shaper_name or 'the shaper'} moves {shaped_distance:.9g} m "
            f"instead of {distance:.9g} m (relative error {move.relative_error:.3g}, DC gain "
            f"{move.dc_gain:.9g}, tolerance {rtol:g})")
    return move
