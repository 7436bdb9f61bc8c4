"""Input checks shared by every public function.

Each check names the parameter and the allowed range, so a user (and the command line, which
prints the message as it is) sees at once what to change.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # numpy is imported where an array is checked: the command line starts without
    import numpy as np
    from numpy.typing import ArrayLike, NDArray


class ParameterError(ValueError):
    """A public parameter is outside its allowed range."""


class DesignError(ValueError):
    """No shaper exists (or none was found) that meets the requested design."""


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a float after checking that it is finite and > 0."""
    x = finite(name, value)
    if not x > 0:
        raise ParameterError(f"{name} must be > 0, got {x:g}")
    return x


def finite(name: str, value: Any) -> float:
    """Return ``value`` as a finite float."""
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParameterError(f"{name} must be a finite number, got {x!r}")
    return x


# Natural frequencies a design or an analysis accepts, in Hz. Below, 1 / w overflows the times
# of a shaper (5e-324 Hz gives infinite times); above, a ZV shaper's half period falls under the
# 1e-15 s at which impulses are merged, so it collapses to one impulse (1e300 Hz did).
MIN_FREQUENCY = 1e-6
MAX_FREQUENCY = 1e9


def frequency(value: Any, name: str = "frequency") -> float:
    """Check a natural frequency in Hz: finite and in [MIN_FREQUENCY, MAX_FREQUENCY]."""
    f = positive(name, value)
    if not MIN_FREQUENCY <= f <= MAX_FREQUENCY:
        raise ParameterError(
            f"{name} must be in [{MIN_FREQUENCY:g}, {MAX_FREQUENCY:g}] Hz, got {f:g}")
    return f


def damping(value: Any, name: str = "damping") -> float:
    """Check a damping ratio: finite and 0 <= damping < 1."""
    z = finite(name, value)
    if not 0.0 <= z < 1.0:
        raise ParameterError(f"{name} must be in [0, 1), got {z:g}")
    return z


# Smallest tolerance accepted: residual vibrations are computed to ~1e-16, so a tolerance
# below this is rounding noise (1e-310 made a band edge search see no sign change).
MIN_FRACTION = 1e-12


def fraction(name: str, value: Any) -> float:
    """Check a tolerance such as ``vtol``: finite and in [MIN_FRACTION, 1)."""
    v = finite(name, value)
    if not 0.0 < v < 1.0:
        raise ParameterError(f"{name} must be in (0, 1), got {v:g}")
    if v < MIN_FRACTION:
        raise ParameterError(f"{name} must be in [{MIN_FRACTION:g}, 1), got {v:g}")
    return v


def integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """Check an integer in ``[low, high]`` (``high=None``: no upper bound)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{name} must be an integer, got {value!r}")
    n = int(value)
    if n < low or (high is not None and n > high):
        allowed = f">= {low}" if high is None else f"in {low}..{high}"
        raise ParameterError(f"{name} must be {allowed}, got {n}")
    return n


def choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    """Check that ``value`` is one of the strings in ``allowed``."""
    if value not in allowed:
        options = ", ".join(repr(a) for a in allowed)
        raise ParameterError(f"{name} must be one of {options}, got {value!r}")
    return str(value)


def finite_array(name: str, value: ArrayLike, *, ndim: int | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a float array after checking every entry is finite."""
    import numpy as np

    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(f"{name} must be an array of finite numbers") from None
    if ndim is not None and a.ndim != ndim:
        raise ParameterError(f"{name} must be {ndim}-dimensional, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must contain only finite numbers")
    return a


def interval(name: str, value: Any, *, low: float = 0.0, high: float = math.inf,
             closed_low: bool = False) -> tuple[float, float]:
    """Check a range ``(lo, hi)`` with ``low < lo <= hi < high`` (``low <= lo`` if closed)."""
    try:
        lo, hi = (finite(f"{name}[{i}]", v) for i, v in enumerate(value))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"{name} must be a pair (low, high), got {value!r}") from None
    if lo > hi:
        raise ParameterError(f"{name}[0] must be <= {name}[1], got ({lo:g}, {hi:g})")
    low_ok = lo >= low if closed_low else lo > low
    if not low_ok or not hi < high:
        bracket = "[" if closed_low else "("
        raise ParameterError(
            f"{name} must lie in {bracket}{low:g}, {high:g}), got ({lo:g}, {hi:g})"
        )
    return lo, hi


# longest sampled signal a public function makes (400 MB of float64)
MAX_SAMPLES = 50_000_000


def sample_count(samples: float, what: str) -> None:
    """Refuse a signal of more than ``MAX_SAMPLES`` samples before allocating it."""
    if not samples <= MAX_SAMPLES:
        raise ParameterError(
            f"{what} would have {samples:.3g} samples; at most {MAX_SAMPLES:.0e} are allowed "
            "(lower fs, or shorten the move)")
