"""Klipper's calibration metrics and its own shaper choice, replayed by revision.

Klipper (``klippy/extras/shaper_calibrate.py`` and ``shaper_defs.py``, GPLv3; formulas and
facts re-derived from its source and history, no code taken) scores a shaper on a measured
power spectral density ``psd`` over frequency bins ``f`` (bins up to 200 Hz):

* **remaining vibration**: with ``V(f, z)`` the residual vibration of eq. (1) of the CV paper
  and the threshold ``c = max(psd) / 20`` (a shaper cannot remove more than 1/20 of the
  vibration, so what lies below is ignored),
  ``R(z) = sum(max(V psd - c, 0)) / sum(max(psd - c, 0))``, reported as the worst over the
  test dampings 0.075, 0.1 and 0.15 and, for several measurements, over all of them;
* **smoothing** at acceleration ``a`` = 5000 mm/s² and square corner velocity ``scv`` = 5 mm/s:
  with ``t_s`` the amplitude-weighted mean impulse time,
  ``max(sqrt(2) sum_{t_i >= t_s} A_i (scv + a/2 (t_i - t_s)) (t_i - t_s),
  a/2 sum A_i (t_i - t_s)²)`` (mm), the offsets of a 90° and a 180° turn;
* **max_accel**: the largest acceleration whose smoothing is at most 0.12 mm. Smoothing is
  linear in ``a`` here, so it is solved in closed form (Klipper bisects to 1e-8 mm/s²; it
  rounds the printed value to 100 mm/s²);
* its **score** ``smoothing (R^1.5 + 0.2 R + 0.01)``.

Shapers (``shaper_defs.py`` since 2024-02, unchanged at revision 84104bb for these types):
ZV, MZV and ZVD are the undamped weights times ``K^j`` for impulse ``j``, ``K = exp(-z pi s /
sqrt(1 - z²))`` over the spacing ``s`` half damped periods (3/4 for MZV, else 1); EI is
Singhose's damped fit (amplitudes and middle time as quadratics in the damping, vtol 1/20);
the 2- and 3-hump EI are cubic expansions in the damping of every amplitude and time (times in
periods of the undamped frequency).

The choice (:func:`klipper_pick`), by revision of ``find_best_shaper``:

``"2025"`` (commits c339bb0cd, ef8edf3ae; Klipper since 2025-10, revision 84104bb)
    Per type, on the grid ``numpy.arange(min_freq, 150, 0.2)`` scanned from the top down,
    ``best`` is the least remaining vibration (the highest frequency among ties); walking the
    results from the lowest frequency up, a result replaces the selection when its vibration is
    below ``1.1 best + 0.0005`` and its score is lower than the selection's (or, with
    ``max_vibrations``, when best's vibration exceeds it). A ``max_smoothing`` stops the scan at
    the first frequency smoothing more and returns the least-vibration result so far. Across
    the types zv, mzv, ei, 2hump_ei, 3hump_ei (no zvd), a type wins when its score x 1.2 is below
    the best's, or its score x 1.05 and its smoothing x 1.1 are (or, with ``max_vibrations``,
    the best exceeds it and this type vibrates less); then, from the lowest frequency up, any
    result of this type with both less vibration and less smoothing than the best replaces it
    (and is what is printed for the type). If ZV wins, the first other type whose vibration
    x 1.1 is below ZV's is chosen instead.
``"2021"`` (commit 57494458f; Klipper from 2021-03 until 2025-10)
    The same without the 0.0005 slack, the dominance step and the ZV avoidance.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.shaper import Shaper

__all__ = ["AUTOTUNE_SHAPERS", "FAMILIES", "KLIPPER_RULES", "KlipperFit", "KlipperPick",
           "KlipperType", "fit_family", "kernel_max_accel", "kernel_smoothing", "klipper_choice",
           "klipper_pick", "klipper_shaper", "max_accel", "remaining_vibration", "score",
           "smoothing"]

TEST_DAMPINGS = (0.075, 0.1, 0.15)
DAMPING = 0.1
ACCEL = 5000.0
SCV = 5.0
TARGET_SMOOTHING = 0.12
MAX_FREQUENCY = 200.0
MAX_SHAPER_FREQUENCY = 150.0
STEP = 0.2
VIBRATION_REDUCTION = 20.0
_VTOL = 1.0 / VIBRATION_REDUCTION
#: the revisions of Klipper's choice rule (module docstring); the first is the default
KLIPPER_RULES = ("2025", "2021")
#: the types Klipper's auto-tuning tries, in its order
AUTOTUNE_SHAPERS = ("zv", "mzv", "ei", "2hump_ei", "3hump_ei")
# the selection's slack on remaining vibration (2025 rule)
_SLACK = {"2025": 0.0005, "2021": 0.0}


@dataclass(frozen=True)
class KlipperType:
    """One of Klipper's named shaper types.

    Attributes
    ----------
    name : str
        ``shaper_type``.
    min_freq : float
        Lowest frequency its auto-tuning tries (Hz).
    max_damping : float
        Largest ``damping_ratio`` Klipper accepts for it.
    """

    name: str
    min_freq: float
    max_damping: float


#: Klipper's named types (``shaper_defs.INPUT_SHAPERS``), name -> KlipperType
FAMILIES: dict[str, KlipperType] = {t.name: t for t in (
    KlipperType("zv", 21.0, 0.99), KlipperType("mzv", 23.0, 0.99),
    KlipperType("zvd", 29.0, 0.99), KlipperType("ei", 29.0, 0.4),
    KlipperType("2hump_ei", 39.0, 0.3), KlipperType("3hump_ei", 48.0, 0.2))}

_R2 = math.sqrt(2.0)
# undamped weights and positions (half damped periods) of the K^j families
_GEOMETRIC = {"zv": ((1.0, 1.0), 1.0), "zvd": ((1.0, 2.0, 1.0), 1.0),
              "mzv": ((1.0 - 1.0 / _R2, _R2 - 1.0, 1.0 - 1.0 / _R2), 0.75)}
# multi-hump EI: per impulse, the coefficients of z^0..z^3 of its time (undamped periods) and
# of its amplitude (Singhose's expansions as Klipper tabulates them)
_HUMPS = {
    "2hump_ei": (((0.0, 0.0, 0.0, 0.0), (0.49890, 0.16270, -0.54262, 6.16180),
                  (0.99748, 0.18382, -1.58270, 8.17120), (1.49920, -0.09297, -0.28338, 1.85710)),
                 ((0.16054, 0.76699, 2.26560, -1.22750), (0.33911, 0.45081, -2.58080, 1.73650),
                  (0.34089, -0.61533, -0.68765, 0.42261),
                  (0.15997, -0.60246, 1.00280, -0.93145))),
    "3hump_ei": (((0.0, 0.0, 0.0, 0.0), (0.49974, 0.23834, 0.44559, 12.4720),
                  (0.99849, 0.29808, -2.36460, 23.3990), (1.49870, 0.10306, -2.01390, 17.0320),
                  (1.99960, -0.28231, 0.61536, 5.40450)),
                 ((0.11275, 0.76632, 3.29160, -1.44380), (0.23698, 0.61164, -2.57850, 4.85220),
                  (0.30008, -0.19062, -2.14560, 0.13744),
                  (0.23775, -0.73297, 0.46885, -2.08650),
                  (0.11244, -0.45439, 0.96382, -1.46000))),
}


def _ei_damped(z: float, v: float) -> tuple[list[float], list[float]]:
    """Singhose's EI fit in the damping: amplitudes and times in damped periods."""
    a1 = 0.24968 + 0.24961 * v + (0.80008 + 1.23328 * v + (0.49599 + 3.17316 * v) * z) * z
    a3 = 0.25149 + 0.21474 * v + (-0.83249 + 1.41498 * v + (0.85181 - 4.90094 * v) * z) * z
    t2 = 0.4999 + ((0.46159 + 8.57843 * v) * v + ((4.26169 - 108.644 * v) * v
                                                  + (1.75601 + 336.989 * v) * v * z) * z) * z
    return [a1, 1.0 - a1 - a3, a3], [0.0, t2, 1.0]


def _unit(name: str, z: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Amplitudes and impulse times at 1 Hz of a Klipper type at damping ratio `z`."""
    root = math.sqrt(1.0 - z * z)
    if name in _GEOMETRIC:
        w, spacing = _GEOMETRIC[name]
        j = np.arange(len(w), dtype=float)
        k = math.exp(-z * math.pi * spacing / root)
        return np.asarray(w) * k**j, 0.5 * spacing * j / root
    if name == "ei":
        a, t = _ei_damped(z, _VTOL)
        return np.asarray(a), np.asarray(t) / root
    t_coef, a_coef = _HUMPS[name]
    powers = z ** np.arange(4)
    return np.asarray(a_coef) @ powers, np.asarray(t_coef) @ powers


def _impulses(name: str, frequency: ArrayLike, damping: float
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Amplitudes (n,) and times (..., n) of a Klipper type at the given frequencies."""
    a, t = _unit(name, damping)
    return a, np.multiply.outer(1.0 / np.asarray(frequency, dtype=float), t)


def _type_damping(name: str, damping: Any) -> float:
    z = check.damping(damping)
    if z > FAMILIES[name].max_damping:
        raise check.ParameterError(f"damping for Klipper's {name} must be <= "
                                   f"{FAMILIES[name].max_damping:g}, got {z:g}")
    return z


def klipper_shaper(name: str, frequency: float, damping: float = DAMPING) -> Shaper:
    """Build one of Klipper's named shapers as it defines them.

    Parameters
    ----------
    name : {"zv", "mzv", "zvd", "ei", "2hump_ei", "3hump_ei"}
        Klipper's ``shaper_type``.
    frequency : float
        ``shaper_freq`` in Hz, > 0.
    damping : float, optional
        ``damping_ratio``, 0 <= damping <= the type's ``max_damping`` (Klipper's default 0.1).

    Returns
    -------
    Shaper
        Named ``klipper:<name>``; ``design`` holds type, frequency and damping.
    """
    name = check.choice("name", name, tuple(FAMILIES))
    f = check.frequency(frequency)
    z = _type_damping(name, damping)
    a, t = _impulses(name, f, z)
    return Shaper(a, t, name=f"klipper:{name}",
                  design={"type": "klipper", "shaper_type": name, "frequency": f, "damping": z})


def batch_vibration(a: NDArray[np.float64], t: NDArray[np.float64], f: NDArray[np.float64],
               z: float) -> NDArray[np.float64]:
    """V of eq. (1) for impulses a, t of shape (..., n) at bin frequencies f: (..., bins).

    ``|sum_i a_i exp(p (t_n - t_i))|`` with p the mode's pole: the same modulus as that of the
    residual measured from the first impulse, and the last impulse's term is ``a_n`` itself, so
    only n - 1 terms need transcendentals.
    """
    return next(_vibrations(a, t, f, (z,)))


def _vibrations(a: NDArray[np.float64], t: NDArray[np.float64], f: NDArray[np.float64],
                dampings: Sequence[float]) -> Iterator[NDArray[np.float64]]:
    """:func:`batch_vibration` at each damping in turn, the phases computed once for all.

    The impulses' axis is put first: the sum over a few impulses is then a few additions of
    whole (..., bins) arrays, not a reduction along a short last axis (3x slower in numpy).
    Evenly spaced impulses (Klipper's ZV, MZV, ZVD) see powers of one complex factor
    ``exp(p dt)``: one exponential, cosine and sine per bin, the other terms by products.
    """
    a, t = np.broadcast_arrays(a, t)
    x = np.moveaxis(t[..., -1:] - t, -1, 0)[:-1, ..., None] * (2.0 * math.pi * f)  # w (t_n - t_i)
    first = np.moveaxis(a, -1, 0)[..., None]
    last, first = first[-1], first[:-1]
    total = a.sum(axis=-1)[..., None]
    n = x.shape[0]
    steps = np.arange(n, 0, -1).reshape((n,) + (1,) * (x.ndim - 1))
    even = n > 1 and np.array_equal(x, steps * x[-1])
    for z in dampings:
        root = math.sqrt(1.0 - z * z)
        if even:
            e = np.exp(-z * x[-1])
            q_re, q_im = e * np.cos(root * x[-1]), e * np.sin(root * x[-1])
            c, s = last + first[-1] * q_re, first[-1] * q_im
            p_re, p_im = q_re, q_im
            for i in range(n - 2, -1, -1):
                p_re, p_im = p_re * q_re - p_im * q_im, p_re * q_im + p_im * q_re
                c += first[i] * p_re
                s += first[i] * p_im
        else:
            weighted = first * np.exp(-z * x)
            phase = root * x
            c = last + (weighted * np.cos(phase)).sum(axis=0)
            s = (weighted * np.sin(phase)).sum(axis=0)
        # |V| <= sum |a_i| / sum a_i: no overflow for hypot to guard against (it costs 8x)
        yield np.sqrt(c * c + s * s) / total


def _parts(shaper: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if isinstance(shaper, tuple):
        return np.asarray(shaper[0], dtype=float), np.asarray(shaper[1], dtype=float)
    return np.asarray(shaper.amplitudes, dtype=float), np.asarray(shaper.times, dtype=float)


def checked_spectrum(frequency: ArrayLike, psd: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    """A spectrum checked (1-D, one length >= 2, psd >= 0 and not all 0), bins <= 200 Hz."""
    f = check.finite_array("frequency", frequency, ndim=1)
    p = check.finite_array("psd", psd, ndim=1)
    if f.shape != p.shape or f.size < 2:
        raise check.ParameterError(
            f"frequency and psd must be 1-D of one length >= 2, got {f.size} and {p.size}")
    if np.any(p < 0) or not np.any(p > 0):
        raise check.ParameterError("psd must be >= 0 and not all zero")
    keep = f <= MAX_FREQUENCY
    return f[keep], p[keep]


def _spectra(measurements: Any) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """A (frequency, psd) pair, or a list of them, checked; bins up to 200 Hz."""
    pairs = measurements if isinstance(measurements, list) else [measurements]
    if not pairs:
        raise check.ParameterError("measurements must hold at least one (frequency, psd) pair")
    out = []
    for pair in pairs:
        try:
            f, p = pair
        except (TypeError, ValueError):
            raise check.ParameterError("measurements must be a (frequency, psd) pair or a "
                                       "list of them") from None
        out.append(checked_spectrum(f, p))
    return out


def worst_remaining(a: NDArray[np.float64], t: NDArray[np.float64],
               measured: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
               dampings: Sequence[float]) -> NDArray[np.float64]:
    """Worst R over the dampings and spectra for impulses a, t of shape (..., n): (...)."""
    a = np.broadcast_to(a, t.shape)
    worst = np.zeros(t.shape[:-1])
    for f, p in measured:
        threshold = p.max() / VIBRATION_REDUCTION
        # bins at or below the threshold add nothing when V <= 1 (non-negative impulses)
        above = p > threshold if np.all(a >= 0) else np.ones(p.shape, dtype=bool)
        total = np.maximum(p - threshold, 0.0).sum()
        for v in _vibrations(a, t, f[above], dampings):
            worst = np.maximum(
                worst, np.maximum(v * p[above] - threshold, 0.0).sum(axis=-1) / total)
    return worst


def _dampings(dampings: Sequence[float]) -> list[float]:
    zs = [check.damping(z, "dampings") for z in dampings]
    if not zs:
        raise check.ParameterError("dampings must hold at least one damping ratio")
    return zs


def remaining_vibration(shaper: Any, frequency: ArrayLike, psd: ArrayLike,
                        dampings: Sequence[float] = TEST_DAMPINGS) -> float:
    """Klipper's remaining vibration of a shaper on a spectrum, as a fraction.

    Parameters
    ----------
    shaper : Shaper
        An impulse shaper.
    frequency, psd : array_like
        The spectrum: bin frequencies (Hz) and PSD (>= 0); bins above 200 Hz are ignored, as
        Klipper does.
    dampings : sequence of float, optional
        Test dampings; the worst is reported (default Klipper's 0.075, 0.1, 0.15).

    Returns
    -------
    float
        The PSD-weighted vibration left above the max/20 threshold over that before shaping.
    """
    measured = [checked_spectrum(frequency, psd)]
    a, t = _parts(shaper)
    return float(worst_remaining(a, t, measured, _dampings(dampings)))


def _scv(scv: float) -> float:
    v = check.finite("scv", scv)
    if v < 0:
        raise check.ParameterError(f"scv must be >= 0, got {v:g}")
    return v


def _offsets(a: NDArray[np.float64], t: NDArray[np.float64], scv: float
             ) -> tuple[NDArray[np.float64], ...]:
    """Smoothing = max(c90 + k90 * accel, k180 * accel): returns (c90, k90, k180)."""
    a = np.broadcast_to(a, t.shape)
    d = a.sum(axis=-1)
    ts = (a * t).sum(axis=-1) / d
    dt = t - ts[..., None]
    late = dt >= 0
    c90 = math.sqrt(2.0) * (a * late * scv * dt).sum(axis=-1) / d
    k90 = math.sqrt(2.0) * (a * late * 0.5 * dt**2).sum(axis=-1) / d
    k180 = (a * 0.5 * dt**2).sum(axis=-1) / d
    return c90, k90, k180


def smoothing(shaper: Any, accel: float = ACCEL, scv: float = SCV) -> float:
    """Klipper's smoothing of a shaper (mm) at an acceleration and square corner velocity.

    Parameters
    ----------
    shaper : Shaper
        An impulse shaper.
    accel : float, optional
        Acceleration in mm/s², > 0 (default 5000).
    scv : float, optional
        Square corner velocity in mm/s, >= 0 (default 5).

    Returns
    -------
    float
        The larger of the 90° and 180° turn offsets.
    """
    acc = check.positive("accel", accel)
    c90, k90, k180 = _offsets(*_parts(shaper), _scv(scv))
    return float(max(c90 + k90 * acc, k180 * acc))


def _max_accel(c90, k90, k180, target):
    with np.errstate(divide="ignore"):
        limit90 = np.where(k90 > 0, (target - c90) / np.where(k90 > 0, k90, 1.0), np.inf)
        limit180 = np.where(k180 > 0, target / np.where(k180 > 0, k180, 1.0), np.inf)
    return np.maximum(np.minimum(limit90, limit180), 0.0)


def max_accel(shaper: Any, target: float = TARGET_SMOOTHING, scv: float = SCV) -> float:
    """Klipper's suggested max_accel: the largest acceleration with smoothing <= target.

    Parameters
    ----------
    shaper : Shaper
        An impulse shaper.
    target : float, optional
        Smoothing allowed in mm, > 0 (Klipper's 0.12).
    scv : float, optional
        Square corner velocity in mm/s, >= 0.

    Returns
    -------
    float
        mm/s² (0 if even a tiny acceleration smooths more than `target`; inf for one impulse).
    """
    tgt = check.positive("target", target)
    return float(_max_accel(*_offsets(*_parts(shaper), _scv(scv)), tgt))


def _kernel_parts(smoother: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A smoother's kernel as weighted points, split at its centroid (the turn's instant)."""
    return smoother.quadrature(split=smoother.centroid)


def kernel_smoothing(smoother: Any, accel: float = ACCEL, scv: float = SCV) -> float:
    """Klipper's smoothing (mm) of a continuous kernel: the integral form of :func:`smoothing`.

    Every sum over impulses ``sum A_i g(t_i)`` of the impulse definition becomes
    ``integral w(t) g(t) dt`` (``t_s`` the kernel's centroid), evaluated by Gauss-Legendre
    quadrature split at ``t_s``, exact to rounding for the polynomial integrands.

    Parameters
    ----------
    smoother : Smoother
        The kernel.
    accel : float, optional
        Acceleration in mm/s², > 0.
    scv : float, optional
        Square corner velocity in mm/s, >= 0.

    Returns
    -------
    float
        The larger of the 90° and 180° turn offsets (mm).

    Examples
    --------
    >>> import inputshaping as ish
    >>> from inputshaping.calibrate.klipper import kernel_smoothing
    >>> round(kernel_smoothing(ish.smoother("smooth_mzv", 40.0)), 3) > 0
    True
    """
    acc = check.positive("accel", accel)
    c90, k90, k180 = _offsets(*_kernel_parts(smoother), _scv(scv))
    return float(max(c90 + k90 * acc, k180 * acc))


def kernel_max_accel(smoother: Any, target: float = TARGET_SMOOTHING, scv: float = SCV
                     ) -> float:
    """Klipper's max_accel of a continuous kernel (the integral form of :func:`max_accel`).

    Parameters
    ----------
    smoother : Smoother
        The kernel.
    target : float, optional
        Smoothing allowed in mm, > 0.
    scv : float, optional
        Square corner velocity in mm/s, >= 0.

    Returns
    -------
    float
        mm/s².
    """
    tgt = check.positive("target", target)
    return float(_max_accel(*_offsets(*_kernel_parts(smoother), _scv(scv)), tgt))


def score(vibration: float, smoothing_mm: float) -> float:
    """Klipper's score ``smoothing (R^1.5 + 0.2 R + 0.01)``: lower is better.

    Parameters
    ----------
    vibration : float
        Remaining vibration R as a fraction.
    smoothing_mm : float
        Smoothing in mm.

    Returns
    -------
    float
    """
    return smoothing_mm * (vibration**1.5 + 0.2 * vibration + 0.01)


@dataclass(frozen=True)
class KlipperFit:
    """One Klipper type fitted to a spectrum the way Klipper fits it.

    Attributes
    ----------
    name : str
        Klipper's shaper_type.
    frequency : float
        The chosen shaper_freq (Hz).
    damping : float
        The damping_ratio it is designed with.
    vibration : float
        Remaining vibration (fraction, worst over the test dampings and measurements).
    smoothing : float
        Smoothing at 5000 mm/s² (mm).
    max_accel : float
        Suggested max_accel (mm/s², not rounded).
    score : float
        Klipper's score.
    """

    name: str
    frequency: float
    damping: float
    vibration: float
    smoothing: float
    max_accel: float
    score: float

    @property
    def shaper(self) -> Shaper:
        """The fitted shaper."""
        return klipper_shaper(self.name, self.frequency, self.damping)


@dataclass(frozen=True)
class _Scan:
    """One type's results on its grid (ascending), cut where a max_smoothing stopped it."""

    name: str
    damping: float
    grid: NDArray[np.float64]
    vib: NDArray[np.float64]
    smooth: NDArray[np.float64]
    accel: NDArray[np.float64]
    chosen: int

    def fit(self, i: int) -> KlipperFit:
        v, s = float(self.vib[i]), float(self.smooth[i])
        return KlipperFit(self.name, float(self.grid[i]), self.damping, v, s,
                          float(self.accel[i]), score(v, s))


class _Options(NamedTuple):
    rule: str
    damping: float
    dampings: list[float]
    scv: float
    max_smoothing: float | None
    max_vibrations: float | None


def _scan(name: str, measured: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
          opt: _Options, damping: float) -> _Scan:
    max_smoothing, max_vibrations = opt.max_smoothing, opt.max_vibrations
    grid = np.arange(FAMILIES[name].min_freq, MAX_SHAPER_FREQUENCY, STEP)
    a, t = _impulses(name, grid, damping)
    c90, k90, k180 = _offsets(a, t, opt.scv)
    smooth = np.maximum(c90 + k90 * ACCEL, k180 * ACCEL)
    start = 0
    if max_smoothing is not None:
        # the scan runs from the top down and stops at the first frequency (after the first
        # result) that smooths more; what was scanned before is all there is
        over = np.flatnonzero(smooth[:-1] > max_smoothing)
        start = int(over[-1]) + 1 if over.size else 0
    grid, smooth, t = grid[start:], smooth[start:], t[start:]
    accel = _max_accel(c90[start:], k90[start:], k180[start:], TARGET_SMOOTHING)
    vib = worst_remaining(a, t, measured, opt.dampings)
    # least vibration, the highest frequency among ties (the first one the scan meets)
    best = vib.size - 1 - int(np.argmin(vib[::-1]))
    chosen = best
    if start == 0:
        scores = smooth * (vib**1.5 + 0.2 * vib + 0.01)
        eligible = vib < vib[best] * 1.1 + _SLACK[opt.rule]
        if max_vibrations is not None and vib[best] > max_vibrations:
            # every eligible result replaces the selection: the last one walked
            if np.any(eligible):
                chosen = int(np.flatnonzero(eligible)[-1])
        elif np.any(eligible) and scores[eligible].min() < scores[best]:
            low = scores[eligible].min()
            chosen = int(np.flatnonzero(eligible & (scores == low))[0])
    return _Scan(name, damping, grid, vib, smooth, accel, chosen)


def _options(rule: str, damping: float, dampings: Sequence[float], scv: float, *,
             max_smoothing: float | None, max_vibrations: float | None) -> _Options:
    rule = check.choice("klipper_rule", str(rule), KLIPPER_RULES)
    ms = None if max_smoothing is None else check.positive("max_smoothing", max_smoothing)
    mv = None
    if max_vibrations is not None:
        if rule == "2021":
            raise check.ParameterError("max_vibrations needs klipper_rule '2025' (Klipper "
                                       "added it in 2026)")
        mv = check.fraction("max_vibrations", max_vibrations)
    return _Options(rule, check.damping(damping), _dampings(dampings), _scv(scv), ms, mv)


def fit_family(name: str, frequency: ArrayLike, psd: ArrayLike, *, damping: float = DAMPING,
               dampings: Sequence[float] = TEST_DAMPINGS, scv: float = SCV,
               rule: str = "2025", max_smoothing: float | None = None,
               max_vibrations: float | None = None) -> KlipperFit:
    """Fit one Klipper type to a spectrum by Klipper's per-type rule (module docstring).

    Parameters
    ----------
    name : str
        Klipper's shaper_type.
    frequency, psd : array_like
        The spectrum (Hz, Klipper-normalized PSD).
    damping : float, optional
        damping_ratio of the designs (Klipper's 0.1), at most the type's ``max_damping``.
    dampings : sequence of float, optional
        Test dampings.
    scv : float, optional
        Square corner velocity (mm/s).
    rule : {"2025", "2021"}, optional
        The revision of Klipper's rule.
    max_smoothing : float, optional
        Klipper's ``--max_smoothing`` (mm).
    max_vibrations : float, optional
        Klipper's ``--max_vibrs_pcnt`` as a fraction (rule "2025" only).

    Returns
    -------
    KlipperFit
        The type's selection before the cross-type dominance step of :func:`klipper_pick`.
    """
    name = check.choice("name", name, tuple(FAMILIES))
    opt = _options(rule, damping, dampings, scv, max_smoothing=max_smoothing,
                   max_vibrations=max_vibrations)
    scan = _scan(name, [checked_spectrum(frequency, psd)], opt, _type_damping(name, opt.damping))
    return scan.fit(scan.chosen)


def klipper_choice(fits: Sequence[KlipperFit]) -> KlipperFit:
    """The cross-type step of Klipper's 2021 rule on already fitted types (in its order).

    Parameters
    ----------
    fits : sequence of KlipperFit
        One per type, in the order of :data:`AUTOTUNE_SHAPERS`.

    Returns
    -------
    KlipperFit

    See Also
    --------
    klipper_pick : the whole rule, by revision, from the spectra.
    """
    best = None
    for fit in fits:
        if best is None or _wins(fit, best, None):
            best = fit
    if best is None:
        raise check.ParameterError("fits must hold at least one fitted type")
    return best


def _wins(fit: KlipperFit, best: KlipperFit, max_vibrations: float | None) -> bool:
    return (fit.score * 1.2 < best.score
            or (fit.score * 1.05 < best.score and fit.smoothing * 1.1 < best.smoothing)
            or (max_vibrations is not None and best.vibration > max_vibrations
                and fit.vibration < best.vibration))


@dataclass(frozen=True)
class KlipperPick:
    """Klipper's choice on one or several spectra, replayed.

    Attributes
    ----------
    pick : KlipperFit
        The recommended shaper.
    fits : tuple of KlipperFit
        Each type's fit as Klipper prints it (after the dominance step), in its order.
    rule : str
        The revision replayed (:data:`KLIPPER_RULES`).
    """

    pick: KlipperFit
    fits: tuple[KlipperFit, ...]
    rule: str

    def fit(self, name: str) -> KlipperFit:
        """The fit of one type (``KeyError`` if it was not tried)."""
        for f in self.fits:
            if f.name == name:
                return f
        raise KeyError(name)


def klipper_pick(measurements: Any, *, rule: str = "2025", damping: float = DAMPING,
                 dampings: Sequence[float] = TEST_DAMPINGS, scv: float = SCV,
                 shapers: Sequence[str] = AUTOTUNE_SHAPERS,
                 max_smoothing: float | None = None,
                 max_vibrations: float | None = None) -> KlipperPick:
    """Replay Klipper's ``find_best_shaper`` on one or several spectra (module docstring).

    Parameters
    ----------
    measurements : (frequency, psd) or list of (frequency, psd)
        A Klipper-normalized spectrum (bin frequencies in Hz, PSD), or a list of them judged
        together by the worst, as Klipper judges several data sets.
    rule : {"2025", "2021"}, optional
        The revision of Klipper's rule.
    damping : float, optional
        damping_ratio of the designs (Klipper's 0.1); types whose ``max_damping`` is lower
        are left out, as Klipper refuses them.
    dampings : sequence of float, optional
        Test dampings.
    scv : float, optional
        Square corner velocity (mm/s), >= 0.
    shapers : sequence of str, optional
        The types to try, in this order (Klipper's ``--shapers``).
    max_smoothing : float, optional
        Klipper's ``--max_smoothing`` (mm), > 0.
    max_vibrations : float, optional
        Klipper's ``--max_vibrs_pcnt`` as a fraction (rule "2025" only).

    Returns
    -------
    KlipperPick

    Examples
    --------
    >>> import numpy as np
    >>> f = np.arange(0, 200, 1.5)
    >>> psd = 1 / ((1 - (f / 50) ** 2) ** 2 + (0.2 * f / 50) ** 2)
    >>> klipper_pick((f, psd)).pick.name
    'mzv'
    """
    opt = _options(rule, damping, dampings, scv, max_smoothing=max_smoothing,
                   max_vibrations=max_vibrations)
    z = opt.damping
    names = [check.choice("shapers", n, tuple(FAMILIES)) for n in shapers]
    names = [n for n in names if z <= FAMILIES[n].max_damping]
    if not names:
        raise check.ParameterError(f"no shaper type in shapers accepts damping {z:g}")
    measured = _spectra(measurements)
    best: KlipperFit | None = None
    printed = []
    for name in names:
        scan = _scan(name, measured, opt, z)
        fit = scan.fit(scan.chosen)
        if best is None or _wins(fit, best, opt.max_vibrations):
            best = fit
        if opt.rule == "2025":
            # from the lowest frequency up: a result with less vibration and less smoothing
            # than the best so far replaces it
            for i in np.flatnonzero((scan.vib < best.vibration)
                                    & (scan.smooth < best.smoothing)):
                if scan.vib[i] < best.vibration and scan.smooth[i] < best.smoothing:
                    best = fit = scan.fit(int(i))
        printed.append(fit)
    if opt.rule == "2025" and best.name == "zv":
        best = next((f for f in printed if f.name != "zv" and f.vibration * 1.1 < best.vibration),
                    best)
    return KlipperPick(best, tuple(printed), opt.rule)
