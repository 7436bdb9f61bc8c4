"""Second-order (and multi-mode) plants and their exact sampled simulation.

A mode ``y'' + 2 z w y' + w^2 y = w^2 u`` driven by a sampled command held between samples
(zero-order hold) is simulated exactly: the ZOH discretization is exact for a piecewise-constant
input, so the samples equal the continuous response.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg, signal

from inputshaping import _validation as check

__all__ = ["MultiMode", "SecondOrder", "residual_amplitude"]

# most periods of the mode per sample the ZOH discretization accepts (expm stays finite)
_MAX_PERIODS_PER_SAMPLE = 1e6


@dataclass(frozen=True)
class SecondOrder:
    """A unit-DC-gain 2nd-order mode.

    Parameters
    ----------
    frequency : float
        Natural frequency in Hz, in [1e-6, 1e9] (``_validation.MIN_FREQUENCY``,
        ``MAX_FREQUENCY``).
    damping : float
        Damping ratio, 0 <= damping < 1.
    """

    frequency: float
    damping: float = 0.0

    def __post_init__(self) -> None:
        f = check.frequency(self.frequency)
        object.__setattr__(self, "frequency", f)
        object.__setattr__(self, "damping", check.damping(self.damping))

    @property
    def omega(self) -> float:
        """Natural angular frequency in rad/s."""
        return 2 * math.pi * self.frequency

    def state_space(self) -> tuple[NDArray[np.float64], ...]:
        """Continuous (A, B, C, D) with state (y, y')."""
        w, z = self.omega, self.damping
        a = np.array([[0.0, 1.0], [-(w**2), -2 * z * w]])
        return a, np.array([[0.0], [w**2]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))

    def discretize(self, fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Exact ZOH transfer function (b, a) at rate `fs`, >= frequency / 1e6."""
        fs = check.positive("fs", fs)
        if self.frequency / fs > _MAX_PERIODS_PER_SAMPLE:
            raise check.ParameterError(
                f"fs must be >= frequency / {_MAX_PERIODS_PER_SAMPLE:g} = "
                f"{self.frequency / _MAX_PERIODS_PER_SAMPLE:.3g} Hz, got {fs:g}")
        a, b, c, d = self.state_space()
        m = linalg.expm(np.block([[a, b], [np.zeros((1, 3))]]) / fs)
        num, den = signal.ss2tf(m[:2, :2], m[:2, 2:], c, d)
        return np.asarray(num[0], dtype=float), np.asarray(den, dtype=float)

    def simulate(self, command: ArrayLike, fs: float) -> NDArray[np.float64]:
        """Response y at the samples of a command held between samples (system at rest).

        Parameters
        ----------
        command : array_like
            1-D sampled command u.
        fs : float
            Sampling rate in Hz, > 0.

        Returns
        -------
        numpy.ndarray
            y, same length as `command`.
        """
        u = check.finite_array("command", command, ndim=1)
        b, a = self.discretize(fs)
        return signal.lfilter(b, a, u)


@dataclass(frozen=True)
class MultiMode:
    """A weighted sum of unit-DC-gain modes: a machine with several resonances.

    Parameters
    ----------
    modes : tuple of SecondOrder
        The modes.
    weights : tuple of float
        Participation of each mode; the output is ``sum(w_i y_i) / sum(w_i)``.
    """

    modes: tuple[SecondOrder, ...]
    weights: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.modes or len(self.modes) != len(self.weights):
            raise check.ParameterError("modes and weights must be non-empty and equally long")
        w = check.finite_array("weights", self.weights, ndim=1)
        if not abs(w.sum()) > 0:
            raise check.ParameterError("weights must not sum to zero")
        for m in self.modes:
            if not isinstance(m, SecondOrder):
                raise TypeError(f"modes must be SecondOrder objects, got {type(m).__name__}")

    def simulate(self, command: ArrayLike, fs: float) -> NDArray[np.float64]:
        """Weighted response of all modes to a sampled command (see SecondOrder.simulate)."""
        w = np.asarray(self.weights, dtype=float)
        ys = [m.simulate(command, fs) for m in self.modes]
        return np.tensordot(w, np.array(ys), axes=1) / w.sum()


def residual_amplitude(response: ArrayLike, fs: float, start: float, mode: SecondOrder,
                       final: float = 1.0) -> float:
    """Amplitude of the free vibration left after `start`.

    The vibration is ``exp(-z w t) R cos(w_d t + phi)``.

    Fits ``y - final`` on the samples at t >= `start` by least squares; the ratio of R for a
    shaped and an unshaped command is the shaper's residual vibration (``definition="ratio"``).

    Parameters
    ----------
    response : array_like
        Sampled response, starting at t = 0.
    fs : float
        Sampling rate in Hz.
    start : float
        Time (s) after which the input is constant.
    mode : SecondOrder
        The mode that vibrates.
    final : float, optional
        The final value of the response.

    Returns
    -------
    float
        R, the amplitude referred to t = 0.
    """
    if not isinstance(mode, SecondOrder):
        raise TypeError(f"mode must be a SecondOrder, got {type(mode).__name__}")
    y = check.finite_array("response", response, ndim=1)
    fs = check.positive("fs", fs)
    final = check.finite("final", final)
    start = check.finite("start", start)
    t = np.arange(y.size) / fs
    keep = t >= start - 1e-12
    if keep.sum() < 4:
        raise check.ParameterError("response must have at least 4 samples after start")
    w, z = mode.omega, mode.damping
    wd = w * math.sqrt(1 - z**2)
    tk = t[keep]
    env = np.exp(-z * w * tk)
    basis = np.column_stack([env * np.cos(wd * tk), env * np.sin(wd * tk)])
    coef, *_ = np.linalg.lstsq(basis, y[keep] - final, rcond=None)
    return float(np.hypot(*coef))
