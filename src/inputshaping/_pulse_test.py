"""Synthetic measurements for tests and benchmarks: Klipper's pulse test through damped modes.

Klipper's ``TEST_RESONANCES`` (documented in its ``Measuring_Resonances.md``) commands, at each
frequency f of a sweep (5 -> 135 Hz at 1 Hz/s by default), back-and-forth moves whose acceleration
is a square wave of frequency f and amplitude ``accel_per_hz * f`` (60 mm/s² per Hz by default).
The accelerometer on the toolhead then sees that command through the base-excited modes of the
model in :mod:`inputshaping._peaks`, plus white sensor noise.
"""

from __future__ import annotations

import numpy as np
import scipy.signal
from numpy.typing import NDArray


def pulse_command(fs: float, f_start: float = 5.0, f_end: float = 135.0, rate: float = 1.0,
                  accel_per_hz: float = 60.0) -> NDArray[np.float64]:
    """Commanded acceleration (mm/s²) of Klipper's pulse sweep, sampled at `fs`."""
    t = np.arange(int((f_end - f_start) / rate * fs)) / fs
    freq = f_start + rate * t
    phase = 2 * np.pi * (f_start * t + 0.5 * rate * t**2)
    return accel_per_hz * freq * np.sign(np.sin(phase))


def base_excited(a_cmd: NDArray[np.float64], fs: float,
                 modes: list[tuple[float, float, float]]) -> NDArray[np.float64]:
    """Absolute acceleration of a structure with modes ``(frequency, damping, b)`` under `a_cmd`.

    Each mode adds ``-b s² / (s² + 2 zeta w s + w²)`` times the command (exactly discretized,
    zero-order hold), so one mode with b = 1 is the base-excited oscillator.
    """
    out = a_cmd.copy()
    for f, z, b in modes:
        w = 2 * np.pi * f
        num, den, _ = scipy.signal.cont2discrete(([-b, 0.0, 0.0], [1.0, 2 * z * w, w * w]),
                                                 1.0 / fs, method="zoh")
        out += scipy.signal.sosfilt(scipy.signal.tf2sos(np.ravel(num), den), a_cmd)
    return out


def free_decay(fs: float, n: int, modes: list[tuple[float, float, float, float]],
               offset: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Time and signal of free decays ``A exp(-zeta w t) cos(w_d t + phase)`` summed."""
    t = np.arange(n) / fs
    y = np.full(n, offset)
    for f, z, a, ph in modes:
        w = 2 * np.pi * f
        y += a * np.exp(-z * w * t) * np.cos(w * np.sqrt(1 - z * z) * t + ph)
    return t, y
