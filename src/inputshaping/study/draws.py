"""Plant parameters drawn from stated distributions, the same for any chunking of the draws.

Scenario ``i`` of a parameter is computed from ``(seed, i // BLOCK, name)`` alone: each block of
``BLOCK`` consecutive scenarios has its own random stream, a :class:`numpy.random.SeedSequence`
with ``spawn_key=(block, crc32(name))`` (what ``SeedSequence(seed).spawn`` would give the
block's child, one level further for the parameter). A chunk draws the blocks it overlaps and
keeps its slice, so the numbers never depend on the chunk size or on where a chunk runs, and
adding a parameter does not change the draws of the others. Every distribution turns one
uniform number per scenario into its value (the inverse CDF), so a truncated normal costs no
rejection loop.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check

BLOCK = 4096  # scenarios per random stream


@dataclass(frozen=True)
class Distribution:
    """How one plant parameter varies over the scenarios.

    Attributes
    ----------
    kind : {"uniform", "normal", "samples", "constant"}
        The family.
    low, high : float
        The support: the box of a uniform, the bounds of a normal (may be infinite), the
        smallest and largest given sample, or the constant twice.
    mean, std : float
        Of a normal (NaN otherwise).
    samples : numpy.ndarray or None
        The given values, one per scenario (kind ``"samples"``).
    """

    kind: str
    low: float
    high: float
    mean: float = math.nan
    std: float = math.nan
    samples: NDArray[np.float64] | None = None

    def describe(self) -> Any:
        """The distribution as JSON-ready data (samples summarized by their count)."""
        if self.kind == "uniform":
            return ["uniform", self.low, self.high]
        if self.kind == "normal":
            return ["normal", self.mean, self.std, self.low, self.high]
        if self.kind == "constant":
            return self.low
        return ["samples", int(self.samples.size) if self.samples is not None else 0]

    def restrict(self, start: int, stop: int) -> Distribution:
        """The same distribution with given samples cut to scenarios ``start .. stop - 1``."""
        if self.samples is None:
            return self
        return Distribution(self.kind, self.low, self.high, samples=self.samples[start:stop])


def parse(name: str, spec: Any, n: int, allowed: tuple[float, float, bool]) -> Distribution:
    """Read one parameter's distribution and check that its support is allowed.

    `spec` is ``("uniform", low, high)``, ``("normal", mean, std)``, ``("normal", mean, std,
    low, high)``, a number (constant) or `n` given samples; `allowed` is ``(low, high,
    closed_low)``, the parameter's open (or half-open) range.
    """
    lo_ok, hi_ok, closed = allowed
    if isinstance(spec, int | float | np.integer | np.floating) and not isinstance(spec, bool):
        v = check.finite(name, spec)
        d = Distribution("constant", v, v)
    elif (isinstance(spec, list | tuple) and spec and isinstance(spec[0], str)):
        kind = spec[0]
        if kind == "uniform" and len(spec) == 3:
            lo, hi = check.interval(name, spec[1:], low=-math.inf)
            d = Distribution("uniform", lo, hi)
        elif kind == "normal" and len(spec) in (3, 5):
            mean = check.finite(f"{name} mean", spec[1])
            std = check.positive(f"{name} std", spec[2])
            lo, hi = (-math.inf, math.inf) if len(spec) == 3 else _bounds(name, spec[3:])
            if not lo <= mean <= hi:
                raise check.ParameterError(f"{name}: the mean {mean:g} must lie within the "
                                           f"bounds ({lo:g}, {hi:g})")
            d = Distribution("normal", lo, hi, mean, std)
        else:
            raise check.ParameterError(
                f"{name} must be ('uniform', low, high), ('normal', mean, std[, low, high]), a "
                f"number or {n} samples, got {list(spec)!r}")
    else:
        values = check.finite_array(name, spec, ndim=1)
        if values.size != n:
            raise check.ParameterError(f"{name}: {values.size} samples given for n = {n}")
        d = Distribution("samples", float(values.min()), float(values.max()), samples=values)
    low_in = d.low >= lo_ok if closed else d.low > lo_ok
    if not (low_in and d.high < hi_ok):
        bracket = "[" if closed else "("
        hint = " (give the normal bounds)" if d.kind == "normal" else ""
        raise check.ParameterError(f"{name} must lie in {bracket}{lo_ok:g}, {hi_ok:g}), its "
                                   f"distribution spans ({d.low:g}, {d.high:g}){hint}")
    return d


def _bounds(name: str, pair: Any) -> tuple[float, float]:
    lo, hi = (float(v) for v in pair)
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise check.ParameterError(f"{name}: the normal bounds must satisfy low < high, got "
                                   f"({lo:g}, {hi:g})")
    return lo, hi


def uniforms(seed: int, name: str, start: int, stop: int) -> NDArray[np.float64]:
    """Uniform numbers in (0, 1) of scenarios ``start .. stop - 1`` (module docstring)."""
    key = zlib.crc32(name.encode())
    first, last = start // BLOCK, (stop - 1) // BLOCK
    u = np.empty((last + 1 - first) * BLOCK)
    for i, b in enumerate(range(first, last + 1)):
        np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(b, key)))
                            ).random(out=u[i * BLOCK:(i + 1) * BLOCK])
    # random() gives k / 2**53 with k in [0, 2**53): the half step keeps 0 out, for the normal
    u += 2.0 ** -54
    return u[start - first * BLOCK:stop - first * BLOCK]


def draw(d: Distribution, seed: int, name: str, start: int, stop: int) -> NDArray[np.float64]:
    """Values of scenarios ``start .. stop - 1`` (for given samples: ``restrict`` first)."""
    if d.kind == "constant":
        return np.full(stop - start, d.low)
    if d.kind == "samples":
        assert d.samples is not None
        return d.samples.copy()
    u = uniforms(seed, name, start, stop)
    if d.kind == "uniform":
        u *= d.high - d.low    # in place: d.low + (d.high - d.low) * u, the same roundings
        u += d.low
        return u
    from scipy.special import ndtr, ndtri

    a, b = ndtr((d.low - d.mean) / d.std), ndtr((d.high - d.mean) / d.std)
    x = d.mean + d.std * ndtri(a + (b - a) * u)
    return np.clip(x, d.low, d.high)  # the inverse CDF may round a hair past a bound
