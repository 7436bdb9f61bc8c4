"""Step-response costs of any shaper: settling times, overshoot, undershoot, mean delay.

A shaper delays and reshapes the command; what that costs the user is read off the shaped unit
step, the same way for every kind of shaper:

- an impulse shaper gives a staircase ``sum A_i u(t - t_i)``, exact in continuous time;
- a digital shaper gives the staircase of its taps on the sample grid;
- an IIR shaper gives its sampled step response (held between samples, as firmware outputs it),
  run until it has settled to 1e-9.

Settling time to a tolerance ``tol`` is the time from which the shaped step stays within
``tol * |final|`` of its final value (the DC gain). Overshoot and undershoot are the excursions
beyond the final value and below zero, as fractions of the final value: on a crane a band-stop's
overshoot is position overshoot of the trolley.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.protocol import AnyShaper, is_filter, is_impulse

__all__ = ["StepCosts", "settling_time", "step_costs", "step_staircase"]


def step_staircase(shaper: AnyShaper) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """The shaped unit step as a staircase.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        Any shaper.

    Returns
    -------
    times : numpy.ndarray
        Start of each step (s), increasing, the first >= 0; the output is 0 before it.
    values : numpy.ndarray
        The value held from each time to the next (the last one for ever after).
    final : float
        The settled value (the DC gain).
    """
    if is_filter(shaper):
        y = shaper.shape(np.ones(1), settle_tol=1e-9)
        return np.arange(y.size) / shaper.fs, y, float(shaper.dc_gain)
    if is_impulse(shaper):
        a = np.asarray(shaper.amplitudes, dtype=float)
        c = np.cumsum(a)
        return np.asarray(shaper.times, dtype=float), c, float(c[-1])
    raise TypeError(f"expected a shaper, got {type(shaper).__name__}")


def _settling(times: NDArray[np.float64], values: NDArray[np.float64], final: float,
              tol: float) -> float:
    bad = np.flatnonzero(np.abs(values - final) > tol * abs(final))
    if bad.size == 0:
        return float(times[0])
    if bad[-1] + 1 == times.size:
        raise check.ParameterError(
            f"tolerance={tol:g} is finer than the computed step response resolves (an IIR "
            "step is run until it settles to 1e-9); use a tolerance >= 1e-8")
    return float(times[bad[-1] + 1])


def settling_time(shaper: AnyShaper, tolerance: float = 0.01) -> float:
    """Time from which the shaped unit step stays within `tolerance` of its end.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        Any shaper.
    tolerance : float, optional
        Relative band, in (0, 1); default 0.01 (1 %).

    Returns
    -------
    float
        Seconds.
    """
    tol = check.fraction("tolerance", tolerance)
    t, v, final = step_staircase(shaper)
    if final == 0.0:
        raise check.ParameterError("the shaper's DC gain is zero: its step never moves")
    return _settling(t, v, final, tol)


@dataclass(frozen=True, eq=False)
class StepCosts:
    """What a shaper costs, read off its shaped unit step.

    Attributes
    ----------
    settling_1pct, settling_01pct : float
        Time (s) from which the step stays within 1 % and 0.1 % of its final value.
    overshoot : float
        ``max(0, max(y) - final) / |final|``.
    undershoot : float
        ``max(0, -min(y)) / |final|`` (the step first moving the wrong way).
    final : float
        The final value (the DC gain; 1 for a normalized shaper).
    mean_delay : float
        ``integral of (final - y) dt / final`` in s: the centroid delay (``sum A_i t_i`` for an
        impulse shaper, the DC group delay for an IIR shaper).
    times, values : numpy.ndarray
        The staircase (see :func:`step_staircase`).
    label : str
        The shaper's name.
    """

    settling_1pct: float
    settling_01pct: float
    overshoot: float
    undershoot: float
    final: float
    mean_delay: float
    times: NDArray[np.float64]
    values: NDArray[np.float64]
    label: str = ""

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Draw the shaped step with the 1 % band; returns the line."""
        from inputshaping import plot

        return plot.step_costs(self, ax, **kwargs)


def step_costs(shaper: AnyShaper) -> StepCosts:
    """Settling times (1 %, 0.1 %), overshoot, undershoot and mean delay.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        Any shaper (an unstable IIR shaper raises
        :class:`~inputshaping.iir.UnstableFilterError`).

    Returns
    -------
    StepCosts

    Examples
    --------
    >>> import inputshaping as ish
    >>> c = ish.step_costs(ish.zv(1.0))
    >>> c.settling_1pct, c.overshoot, c.mean_delay
    (0.5, 0.0, 0.25)
    """
    t, v, final = step_staircase(shaper)
    if final == 0.0:
        raise check.ParameterError("the shaper's DC gain is zero: its step never moves")
    sign = np.sign(final)
    over = max(0.0, float(np.max(sign * (v - final)))) / abs(final)
    under = max(0.0, float(np.max(-sign * v))) / abs(final)
    widths = np.diff(t)
    delay = float(t[0] + np.sum((final - v[:-1]) * widths) / final)
    return StepCosts(_settling(t, v, final, 0.01), _settling(t, v, final, 0.001), over, under,
                     final, delay, t, v, getattr(shaper, "name", ""))
