"""What a crane run is given: checked options, sampled commands, servo gains, its length.

Shared by the single run (:mod:`.simulate`) and the batch (:mod:`.batch`), so both read their
arguments the same way. The commands are velocities sampled at ``fs`` and read linearly
between samples: the acceleration is constant over each sample interval and the position is the
running trapezoidal integral of :func:`inputshaping.commands.move_position`.

Drives. ``drive="kinematic"`` (what input shaping of a velocity command assumes): the trolley
follows the sampled velocity command exactly, the velocity linear between samples (so the
acceleration is constant over each sample interval and the position is the trapezoidal integral).
``drive="force"``: a PD servo per axis, ``f = kp (x_cmd - x) + kd (v_cmd - x')``, pushes the
trolley masses through eq. (1)-(2) of :mod:`.model`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.commands import move_position
from inputshaping.crane.model import MODELS

__all__ = [
    "DRIVES",
    "SampledCommand",
    "check_options",
    "initial_angles",
    "sample_command",
    "servo_gains",
    "servo_root",
    "simulation_samples",
    "swing_tail",
    "tail_for",
    "velocity_array",
]

# how the trolley moves: it follows the command exactly, or a PD servo pushes it with forces
DRIVES = ("kinematic", "force")
# simulated after the command: this many small-swing periods of the longest rope ...
TAIL_PERIODS = 3
# ... and at least this long (s), so a short rope's residual swing is seen for a while too
TAIL_MIN = 5.0


def swing_tail(rope_length: float, gravity: float = 9.81) -> float:
    """How long to simulate after a command ends: 3 swing periods, at least 5 s.

    The default duration of every crane run (the simulations, the ``crane`` CLI verb, the
    designer's crane response): three small-swing periods ``2 pi sqrt(l / g)`` of the longest
    rope, so the residual swing and the settling are seen, and never less than 5 s.

    Parameters
    ----------
    rope_length : float
        The longest rope length of the run in m, > 0.
    gravity : float, optional
        Gravitational acceleration in m/s^2, > 0.

    Returns
    -------
    float
        Seconds.

    Examples
    --------
    >>> round(swing_tail(0.8), 4), swing_tail(0.1)
    (5.3828, 5.0)
    """
    length = check.positive("rope_length", rope_length)
    g = check.positive("gravity", gravity)
    return tail_for(2 * math.pi * math.sqrt(length / g))


def tail_for(period: float) -> float:
    """How long to simulate after a command whose slowest swing has `period` s (>= 5 s).

    :func:`swing_tail` for any model: three periods of its slowest mode
    (``crane.swing_period(longest)``), at least 5 s.

    Parameters
    ----------
    period : float
        The slowest swing period of the run in s, > 0.

    Returns
    -------
    float
        Seconds.
    """
    return max(TAIL_PERIODS * check.positive("period", period), TAIL_MIN)


def simulation_samples(duration: float | None, n_command: int, fs: float,
                       period: float) -> int:
    """Samples of a run: `duration` given, or the command plus :func:`tail_for`.

    Parameters
    ----------
    duration : float or None
        Simulated time in s, > 0, or None for the default.
    n_command : int
        Samples of the longest command (with the zero that stops the trolley).
    fs : float
        Sampling rate in Hz.
    period : float
        The slowest swing period of the run in s (``crane.swing_period(longest)``).

    Returns
    -------
    int
        At least 2; refused (ParameterError) past the sample cap, before anything is allocated.
    """
    if duration is None:
        samples = n_command + math.ceil(tail_for(period) * fs)
    else:
        samples = max(math.floor(check.positive("duration", duration) * fs + 1e-9) + 1, 2)
    # refuse before allocating: each sample holds 8 or 12 states per scenario
    check.sample_count(samples, "the simulation")
    return samples


def check_options(model: str, drive: str, fs: float, settle_tolerance: float
                  ) -> tuple[str, str, float, float]:
    """The checked `model`, `drive`, `fs` and `settle_tolerance` of a run.

    Parameters
    ----------
    model : {"nonlinear", "linear"}
        The equations.
    drive : {"kinematic", "force"}
        How the trolley moves.
    fs : float
        Sampling rate in Hz, > 0.
    settle_tolerance : float
        Settling radius in m, > 0.

    Returns
    -------
    tuple
        The four values, checked.
    """
    return (check.choice("model", model, MODELS), check.choice("drive", drive, DRIVES),
            check.positive("fs", fs), check.positive("settle_tolerance", settle_tolerance))


@dataclass(frozen=True)
class SampledCommand:
    """Sampled velocity commands of both axes, velocity linear between samples.

    Attributes
    ----------
    fs : float
        Sampling rate in Hz.
    velocity : numpy.ndarray
        ``(2, n)`` in m/s, the last sample 0.
    acceleration : numpy.ndarray
        ``(2, n - 1)`` in m/s^2, constant over each sample interval.
    position : numpy.ndarray
        ``(2, n)`` in m, the running trapezoidal integral of `velocity`.
    """

    fs: float
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    position: NDArray[np.float64]


def sample_command(velocity_x: ArrayLike, velocity_y: ArrayLike | None, fs: float,
                   n_total: int) -> SampledCommand:
    """Both axes' commands on `n_total` samples (zero-padded; the trolley stops at the end).

    Parameters
    ----------
    velocity_x : array_like
        1-D X velocity samples in m/s.
    velocity_y : array_like or None
        1-D Y velocity samples (None: no Y motion).
    fs : float
        Sampling rate in Hz.
    n_total : int
        Samples of the run (see :func:`simulation_samples`); longer commands are cut.

    Returns
    -------
    SampledCommand
    """
    vx = velocity_array("velocity_x", velocity_x, batch=False)
    vy = np.zeros_like(vx) if velocity_y is None else velocity_array("velocity_y", velocity_y,
                                                                      batch=False)
    n = max(vx.size, vy.size, n_total - 1) + 1  # one zero appended: the trolley stops
    v = np.zeros((2, n))
    v[0, :vx.size] = vx
    v[1, :vy.size] = vy
    v = v[:, :n_total]
    return SampledCommand(fs, v, np.diff(v, axis=-1) * fs, move_position(v, fs))


def velocity_array(name: str, value: Any, batch: bool) -> NDArray[np.float64]:
    """A checked velocity command: 1-D, or with `batch` ``(B, n)`` or a list of 1-D rows.

    Parameters
    ----------
    name : str
        The parameter's name in error messages.
    value : array_like or list of array_like
        The samples; a list of rows of different lengths is zero-padded to the longest.
    batch : bool
        Whether one row per scenario is allowed.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` or ``(B, n)``, at least 2 samples.
    """
    if batch and not isinstance(value, np.ndarray) and isinstance(value, Sequence) and value \
            and np.ndim(value[0]) == 1:
        rows = [check.finite_array(f"{name}[{i}]", r, ndim=1) for i, r in enumerate(value)]
        out = np.zeros((len(rows), max(r.size for r in rows)))
        for i, r in enumerate(rows):
            out[i, :r.size] = r
        v = out
    else:
        v = check.finite_array(name, value)
        if v.ndim != (2 if batch and v.ndim == 2 else 1):
            raise check.ParameterError(f"{name} must be a 1-D array of velocity samples"
                                       + (" (or 2-D: one row per scenario)" if batch else "")
                                       + f", got shape {v.shape}")
    if v.shape[-1] < 2:
        raise check.ParameterError(f"{name} must hold at least 2 samples")
    return v


def initial_angles(value: ArrayLike, n_angles: int) -> NDArray[np.float64]:
    """The checked initial swing of a run: ``(n_angles,)`` or ``(B, n_angles)`` in rad.

    Parameters
    ----------
    value : array_like
        ``(thx, thy)``, or with 4 angles (the double pendulum) also ``(a1, b1, a2, b2)``; a
        pair swings every link alike. A leading axis holds one row per scenario.
    n_angles : int
        Angles of the model (2 or 4).

    Returns
    -------
    numpy.ndarray
        The angles, the pair repeated to `n_angles`.
    """
    th0 = check.finite_array("initial_swing", value)
    if th0.ndim not in (1, 2) or th0.shape[-1] not in {2, n_angles}:
        allowed = "(thx, thy)" + ("" if n_angles == 2 else " or (a1, b1, a2, b2)")
        raise check.ParameterError(f"initial_swing must be {allowed} (or one row of them per "
                                   f"scenario), got shape {th0.shape}")
    reps = n_angles // th0.shape[-1]
    return np.tile(th0, reps) if th0.ndim == 1 else np.tile(th0, (1, reps))


def servo_gains(masses: NDArray[np.float64], kp: Any, kd: Any, frequency: float,
                damping: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """PD gains per axis; default: a servo of `frequency` Hz, `damping`, on `masses`.

    Parameters
    ----------
    masses : numpy.ndarray
        ``(2, ...)`` mass each drive moves in kg (trolley + payload).
    kp, kd : float, pair of float or None
        Given gains (>= 0), or None for the default.
    frequency : float
        Default servo bandwidth in Hz, > 0.
    damping : float
        Default servo damping ratio, > 0.

    Returns
    -------
    kp, kd : numpy.ndarray
        The shape of `masses`.
    """
    w = 2 * math.pi * check.positive("servo_frequency", frequency)
    z = check.positive("servo_damping", damping)
    out = []
    for name, given, default in (("kp", kp, masses * w * w), ("kd", kd, 2 * z * masses * w)):
        if given is None:
            out.append(default)
            continue
        g = check.finite_array(name, given)
        if g.size not in (1, 2) or np.any(g < 0):
            raise check.ParameterError(f"{name} must be a gain >= 0 or a pair (x, y) of them")
        out.append(np.broadcast_to(g.reshape(-1, *([1] * (default.ndim - 1))),
                                   default.shape).astype(float))
    return out[0], out[1]



def servo_root(masses: Any, kp: Any, kd: Any) -> float:
    """Fastest root in rad/s of the servo loops ``s^2 + (kd / M) s + kp / M``.

    The trolley alone under its PD servo: what bounds the RK4 step of ``drive="force"`` (see
    :func:`~inputshaping.crane.rk4_substeps`).

    Parameters
    ----------
    masses : array_like
        Each drive's mass in kg (any shape, e.g. ``(2, B)``).
    kp, kd : array_like
        The gains, as :func:`servo_gains` gives them (broadcast against `masses`).

    Returns
    -------
    float
        The largest root magnitude over every drive and scenario.

    Examples
    --------
    >>> import numpy as np
    >>> m = np.array([2.0, 3.0])
    >>> round(servo_root(m, *servo_gains(m, None, None, 5.0, 1.0)) / (2 * np.pi), 6)
    5.0
    """
    b, c = np.divide(kd, masses), np.divide(kp, masses)
    return float(np.abs(0.5 * (b + np.sqrt((b * b - 4 * c).astype(complex)))).max())
