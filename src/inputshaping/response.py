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
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping._deprecation import renamed_keywords
from inputshaping.protocol import AnyShaper

__all__ = [
    "StepCosts",
    "settled_from",
    "settling_time",
    "step_costs",
    "step_staircase",
    "time_to_settle",
]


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
    staircase = getattr(shaper, "staircase", None)
    if not callable(staircase):
        raise TypeError(f"expected a shaper, got {type(shaper).__name__}")
    return staircase()


@renamed_keywords(tolerance="settle_tolerance")
def time_to_settle(times: ArrayLike, deviation: ArrayLike, settle_tolerance: Any, *,
                   hold: Any = 1, axis: int = -1) -> Any:
    """Time from which a deviation stays within a tolerance to the end, for good.

    The one settling rule of the package (shaped steps, the designer's responses, the crane's
    trolley and payload): settled from the sample after the last one with
    ``deviation > settle_tolerance``; at ``times[0]`` if there is none; never (``inf``) if
    fewer than `hold` samples at the end are inside, so a signal passing through the band at
    the end of the record does not count. :func:`settled_from` applies the rule to the index of that
    sample when a caller finds it itself (the crane metrics, block by block).

    Parameters
    ----------
    times : array_like
        ``(n,)`` sample times in s, increasing.
    deviation : array_like
        Distances from the final value (``>= 0``: an absolute error, a norm, or its square
        with `settle_tolerance` squared), ``n`` samples along `axis`.
    settle_tolerance : float or array_like
        The band, broadcast against the other axes of `deviation` (``tolerance``: the
        deprecated spelling).
    hold : int or array_like, optional
        Samples the end must stay inside, >= 1 (per row, broadcast); default 1.
    axis : int, optional
        The time axis of `deviation`.

    Returns
    -------
    float or numpy.ndarray
        Seconds (``inf`` when not settled), a float for a 1-D `deviation`.

    Examples
    --------
    >>> time_to_settle([0.0, 1.0, 2.0, 3.0], [1.0, 0.5, 0.01, 0.0], 0.1)
    2.0
    >>> time_to_settle([0.0, 1.0, 2.0, 3.0], [1.0, 0.5, 0.01, 0.0], 0.1, hold=3)
    inf
    """
    outside = np.asarray(deviation, dtype=float) > settle_tolerance
    n = outside.shape[axis]
    if np.shape(times) != (n,):
        raise check.ParameterError(f"times must hold the {n} sample times of deviation, got "
                                   f"shape {np.shape(times)}")
    # index after the last sample outside (0 when there is none)
    first_in = np.where(outside.any(axis=axis),
                        n - np.argmax(np.flip(outside, axis=axis), axis=axis), 0)
    return settled_from(times, first_in, hold=hold)


def settled_from(times: ArrayLike, first_inside: Any, *, hold: Any = 1) -> Any:
    """The settling time of :func:`time_to_settle`, given where the final in-band run starts.

    Parameters
    ----------
    times : array_like
        ``(n,)`` sample times in s, increasing.
    first_inside : int or array_like
        Index of the sample after the last one outside the band, in ``[0, n]`` (0: never
        outside; ``n``: outside at the end).
    hold : int or array_like, optional
        Samples the end must stay inside, >= 1 (broadcast against `first_inside`).

    Returns
    -------
    float or numpy.ndarray
        ``times[0]`` when never outside, ``times[first_inside]`` when at least `hold`
        samples follow inside, else ``inf``; a float for a scalar `first_inside`.

    Examples
    --------
    >>> settled_from([0.0, 1.0, 2.0, 3.0], [0, 2, 4])
    array([ 0.,  2., inf])
    """
    t = np.asarray(times, dtype=float)
    first = np.asarray(first_inside)
    n = t.size
    if t.ndim != 1 or n == 0:
        raise check.ParameterError(f"times must be a 1-D array of sample times, got shape "
                                   f"{t.shape}")
    if np.any(np.asarray(hold) < 1):
        raise check.ParameterError(f"hold must be >= 1 sample, got {hold}")
    if np.any((first < 0) | (first > n)):
        raise check.ParameterError(f"first_inside must be in [0, {n}] (the {n} samples of "
                                   "times)")
    ok = (first == 0) | (n - first >= np.asarray(hold))
    settled = np.where(ok, t[np.minimum(first, n - 1)], np.inf)
    return float(settled) if settled.ndim == 0 else settled


def _settling(times: NDArray[np.float64], values: NDArray[np.float64], final: float,
              tol: float) -> float:
    settled = time_to_settle(times, np.abs(values - final), tol * abs(final))
    if settled == np.inf:
        raise check.ParameterError(
            f"settle_tolerance={tol:g} is finer than the computed step response resolves (an "
            "IIR step is run until it settles to 1e-9); use a settle_tolerance >= 1e-8")
    return settled


@renamed_keywords(tolerance="settle_tolerance")
def settling_time(shaper: AnyShaper, settle_tolerance: float = 0.01) -> float:
    """Time from which the shaped unit step stays within a band of its end.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        Any shaper.
    settle_tolerance : float, optional
        Relative band, in (0, 1); default 0.01 (1 %) (``tolerance=``: the deprecated
        spelling).

    Returns
    -------
    float
        Seconds.
    """
    tol = check.fraction("settle_tolerance", settle_tolerance)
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
