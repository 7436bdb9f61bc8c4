"""Synthetic Klipper resonance CSVs from known modes: the truth the printer tools are tested on.

The spectrum is the model :mod:`inputshaping.identify` fits (``inputshaping._peaks``), so a fit
can be checked against the parameters that made the data:

    E(F) = level (F / 50 Hz)^slope |1 + sum_k g_k r_k² / (1 - r_k² + 2j z_k r_k)|² + floor,

with ``r_k = F / f_k`` (frequency ``f_k`` in Hz, damping ratio ``z_k``, gain ``g_k``; one mode of
gain 1 is the textbook base-excited oscillator), seen through the Welch window (the density
convolved with the Kaiser kernel |W|², as Klipper's estimate sees it).

Noise: what Welch's average of `averages` segments gives for a Gaussian signal of that density.
Each segment is white Gaussian noise of length 1024 through a Kaiser window (beta 6, Klipper's);
its periodogram, normalized to mean 1, has the window's correlation between neighbouring bins
and the chi-squared scatter of one segment; the mean over `averages` segments multiplies E.
A swept test excites each frequency in a few segments only, so `averages` is the *effective*
number of segments per bin (Klipper's test sweeps 5 to 135 Hz at 1 Hz/s; its Welch segments
are 0.5 s of samples rounded up to a power of two, 2048 at about 3200 Hz, so 1.56 Hz bins,
half-overlapping: some 400 segments, of which a bin's window, +-3.4 Hz wide, sees the sweep
in about 20). Its default, 40, is what real Klipper files show: around the main
peak (within 30 % of its frequency) the standard deviation of log(PSD / identify's fit) is
0.115 in the median of the 44 shared Voron files (``tests/data/klipper-voron``; quartiles
0.091 and 0.142; a model misfit counts in it too, so the real noise is if anything smaller),
and the generator gives the same statistic, measured the same way (:func:`log_scatter`,
identify with its default options), at 40 to 48 averages (0.120 at 40, 0.112 at 48, 0.135 at
32, 0.192 at 16: medians of 60 seeded spectra of one mode, at 46 Hz with damping 0.1 and at
65 Hz with 0.07). The median absolute deviation says 36. The axes differ: the Y files (peaks
near 46 Hz) scatter 0.135, about 30 averages at 46 Hz; the X files (near 65 Hz) 0.092, more
than 64 (0.107 at 64).
The axis tested carries the modes; the two others carry ``cross`` times the response plus the
floor (their own noise). Values are written as Klipper writes them (frequency to 0.1 Hz, the
densities with 4 significant digits) at frequencies ``k * bin_width`` rounded to 0.1 Hz, and
the model is evaluated at the written frequencies (no rounding bias).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _peaks
from inputshaping import _validation as check
from inputshaping.measurements import RESONANCE_HEADER, ResonanceData, parse_klipper

__all__ = ["AVERAGES", "log_scatter", "synthetic_resonances"]

_NPERSEG = 1024
_KAISER_BETA = 6.0
_AXES = ("x", "y", "z")
# most modes and averages a generator call accepts (bounds every allocation)
_MAX_MODES = 6
_MAX_AVERAGES = 4096
#: Welch averages of a real Klipper file's bins around its peak (module docstring)
AVERAGES = 40


def _modes(modes: Any) -> NDArray[np.float64]:
    """Rows (frequency, damping, gain) from tuples or mappings."""
    if isinstance(modes, dict) or (isinstance(modes, Sequence) and modes
                                   and isinstance(modes[0], int | float)):
        modes = [modes]
    rows: list[tuple[float, float, float]] = []
    try:
        for m in modes:
            if len(rows) == _MAX_MODES:
                raise check.ParameterError(f"modes must hold 1..{_MAX_MODES} modes")
            if isinstance(m, dict):
                unknown = set(m) - {"frequency", "damping", "gain"}
                if unknown:
                    raise TypeError(f"unrecognized mode key(s): {', '.join(sorted(unknown))}")
                row = (m["frequency"], m["damping"], m.get("gain", 1.0))
            else:
                row = m
            f, z, *g = row
            rows.append((check.frequency(f, "modes frequency"), check.damping(z, "modes damping"),
                         check.finite("modes gain", g[0] if g else 1.0)))
    except (KeyError, ValueError, TypeError) as exc:
        if isinstance(exc, check.ParameterError) or str(exc).startswith("unrecognized"):
            raise
        raise check.ParameterError("modes must be (frequency, damping[, gain]) tuples or "
                                   "{'frequency', 'damping', 'gain'} mappings") from None
    if not 1 <= len(rows) <= _MAX_MODES:
        raise check.ParameterError(f"modes must hold 1..{_MAX_MODES} modes, got {len(rows)}")
    for _, z, g in rows:
        if not 0.0 < z <= _peaks.DAMPING_LIMITS[1] or not 0.0 <= g <= _peaks.GAIN_MAX:
            raise check.ParameterError(
                f"modes: damping must be in (0, {_peaks.DAMPING_LIMITS[1]:g}] and gain in "
                f"[0, {_peaks.GAIN_MAX:g}], got damping {z:g}, gain {g:g}")
    return np.array(rows)


def _welch_noise(rng: np.random.Generator, averages: int, n_bins: int) -> NDArray[np.float64]:
    """Mean of `averages` windowed periodograms of unit white noise (mean 1 per bin)."""
    w = np.kaiser(_NPERSEG, _KAISER_BETA)
    x = rng.standard_normal((averages, _NPERSEG)) * w
    p = np.abs(np.fft.rfft(x, axis=1)[:, :n_bins]) ** 2 / np.sum(w**2)
    return p.mean(axis=0)


def synthetic_resonances(modes: Any, *, axis: str = "x", level: float = 1e4,
                         slope: float = 2.0, floor: float = 50.0, averages: int = AVERAGES,
                         cross: float = 0.05, bin_width: float = 1.5625,
                         max_frequency: float = 200.0, seed: int = 0,
                         path: str | os.PathLike[str] | None = None) -> ResonanceData:
    """A Klipper resonance CSV made from known modes, noise and a floor.

    Parameters
    ----------
    modes : sequence
        The modes: ``(frequency, damping[, gain])`` tuples or mappings with those keys (Hz,
        damping ratio in (0, 0.7], gain in [0, 3], default 1); 1 to 6 of them.
    axis : {"x", "y", "z"}
        The axis the test excites (its PSD column carries the modes).
    level : float
        Excitation density at 50 Hz, (mm/s²)²/Hz, > 0.
    slope : float
        Power-law exponent of the excitation over frequency (2 for Klipper's sweep).
    floor : float
        White sensor floor added to every axis, (mm/s²)²/Hz, > 0.
    averages : int
        Effective number of Welch segments averaged per bin (1..4096): the noise (default
        :data:`AVERAGES`, a real Klipper file's).
    cross : float
        Fraction of the response seen on the two other axes, in [0, 1].
    bin_width : float
        Spacing of the bins in Hz (Klipper: its rate / the segment length; 1.5625 by default).
    max_frequency : float
        Highest bin written, Hz (Klipper writes up to 200 Hz).
    seed : int
        Seed of the noise.
    path : path-like, optional
        Also write the CSV there (the file is read back: the result is what the reader gives).

    Returns
    -------
    ResonanceData
        The spectrum as :func:`~inputshaping.read_resonances` reads it (``path`` is the file
        written, or ``<synthetic seed N>``).

    Examples
    --------
    >>> import inputshaping as ish
    >>> r = ish.synthetic_resonances([(50.0, 0.05)], averages=400, seed=1)
    >>> m = ish.identify(r, modes=1).modes[0]
    >>> abs(m.frequency - 50.0) < 0.5
    True
    """
    rows = _modes(modes)
    axis = check.choice("axis", axis, _AXES)
    level = check.positive("level", level)
    slope = check.finite("slope", slope)
    floor = check.positive("floor", floor)
    averages = check.integer("averages", averages, 1, _MAX_AVERAGES)
    cross = check.finite("cross", cross)
    if not 0.0 <= cross <= 1.0:
        raise check.ParameterError(f"cross must be in [0, 1], got {cross:g}")
    df = check.positive("bin_width", bin_width)
    top = check.positive("max_frequency", max_frequency)
    n_bins = int(top / df) + 1
    if not 12 <= n_bins <= _NPERSEG // 2 + 1:
        raise check.ParameterError(f"max_frequency / bin_width must give 12..{_NPERSEG // 2 + 1} "
                                   f"bins, got {n_bins}")
    seed = check.integer("seed", seed, 0)
    f = np.round(np.arange(n_bins) * df, 1)
    if np.any(np.diff(f) <= 0):
        raise check.ParameterError(f"bin_width must be >= 0.1 Hz (the CSV's resolution), got "
                                   f"{df:g}")
    theta = np.concatenate([[math.log(level), slope, math.log(floor)],
                            np.column_stack([np.log(rows[:, 0]), np.log(rows[:, 1]),
                                             rows[:, 2]]).ravel()])
    # the window's kernel reaches 3 bins either side: below that, the unsmeared density (the
    # power law is not defined at negative frequencies); at 0 Hz the floor
    expected = np.full(n_bins, floor)
    smeared = f > 3.5 * df
    low = ~smeared & (f > 0)
    expected[smeared] = np.exp(_peaks.log_model(theta, f[smeared], _peaks.kernel(df, _NPERSEG)))
    expected[low] = np.exp(_peaks.log_model(theta, f[low]))
    rng = np.random.default_rng(seed)
    response = expected - floor
    psd = np.empty((3, n_bins))
    for k, name in enumerate(_AXES):
        signal = response if name == axis else cross * response
        psd[k] = (signal + floor) * _welch_noise(rng, averages, n_bins)
    text = _csv(f, psd)
    name = os.fspath(path) if path is not None else f"<synthetic seed {seed}>"
    if path is not None:
        from inputshaping._files import write_text

        write_text(path, text)
    data = parse_klipper(text.encode("ascii"), name)
    assert isinstance(data, ResonanceData)
    return data


def _csv(f: NDArray[np.float64], psd: NDArray[np.float64]) -> str:
    """Klipper's CSV layout: frequency to 0.1 Hz, densities with 4 significant digits."""
    cols = np.vstack([psd, psd.sum(axis=0)])
    lines = [",".join(RESONANCE_HEADER)]
    lines += [f"{fi:.1f}," + ",".join(f"{v:.3e}" for v in row) for fi, row in zip(f, cols.T,
                                                                                strict=True)]
    return "\n".join(lines) + "\n"


def log_scatter(modes: Any, around: float = 0.3) -> float:
    """Scatter of a spectrum about its fit near the main peak: std of log(PSD / fit).

    The statistic :data:`AVERAGES` is set by (module docstring).

    Parameters
    ----------
    modes : Modes
        What :func:`~inputshaping.identify` fitted to a spectrum.
    around : float
        The bins within ``around`` times the main mode's frequency of it are used, in (0, 1).

    Returns
    -------
    float
        The standard deviation of the bins' log ratio to the fitted density.
    """
    around = check.finite("around", around)
    if not 0.0 < around < 1.0:
        raise check.ParameterError(f"around must be in (0, 1), got {around:g}")
    if modes.method != "spectrum" or not modes.modes:
        raise check.ParameterError("log_scatter needs a spectrum identification with a mode")
    f0 = modes.main.frequency
    near = np.abs(modes.x - f0) <= around * f0
    if np.count_nonzero(near) < 3:
        raise check.ParameterError(f"fewer than 3 bins within {around:g} x {f0:.4g} Hz")
    return float(np.std(np.log(modes.y[near] / modes.fitted[near])))
