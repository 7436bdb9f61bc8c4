"""The swing's accumulated phase for a rope-length profile (see :mod:`inputshaping.tvshaping`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

from inputshaping import _validation as check

__all__ = ["accumulated_phase"]

# the phase table is this many times finer than the sample grid (Simpson error ~ 1/oversample^4)
OVERSAMPLE = 16


def rope_profile(rope: Any, t: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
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


def omega(rope: Any, t: NDArray[np.float64], gravity: float) -> NDArray[np.float64]:
    """``sqrt((g - l'') / l)`` in rad/s (module docstring)."""
    length, accel = rope_profile(rope, t)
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
    check.sample_count(tt.size * OVERSAMPLE, "the phase table")
    pts = np.unique(np.append(tt, 0.0))
    fine = np.append(_refine(pts), pts[-1])
    w = omega(rope, fine, g)
    phi = integrate.cumulative_simpson(w, x=fine, initial=0.0)
    phi -= np.interp(0.0, fine, phi)
    return np.interp(tt, fine, phi)


def _refine(grid: NDArray[np.float64]) -> NDArray[np.float64]:
    steps = np.linspace(0.0, 1.0, OVERSAMPLE + 1)[:-1]
    return (grid[:-1, None] + np.diff(grid)[:, None] * steps[None, :]).ravel()
