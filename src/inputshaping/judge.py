"""One report card for any shaper: the uncertainty box, its worst V, and :func:`judge`.

Every front end (the CLI's ``sensitivity`` verb, the designer, calibrate, schedules) asks this
module, so the same shaper and box get the same numbers everywhere.

:class:`Box` is the range of frequencies and dampings a mode may take. It has one documented
grid (:data:`GRID` points per side, denser along frequency for a long shaper, see
:meth:`Box.grid_for`), its robust :meth:`~Box.area` (fraction of that grid with V <= vtol) and
its :meth:`~Box.worst` V: the grid's largest local maxima refined by a bounded local search, so
the top of a peak between grid points is found (the result is never below any grid value).

:func:`judge` answers, for a shaper and its nominal mode: V at the mode, both robust bands,
the box's worst V and area, the step costs, V at 2 and 3 times the mode frequency (an unmodelled
higher mode), and on a measured spectrum Klipper's metrics with the shaped PSD.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.protocol import AnyShaper
from inputshaping.response import StepCosts, step_costs
from inputshaping.sensitivity import (
    Band,
    residual_vibration,
    resolve_definition,
    robust_band,
    stacked_grid,
    stacked_vibration,
)

__all__ = ["GRID", "Box", "Judgement", "KlipperMetrics", "Worst", "judge", "klipper_metrics",
           "worst_each"]

#: points per side of a box's grid (frequency x damping); a side of zero width has one
GRID = 61
# along frequency at least this many points per 1 / duration Hz (V of an impulse shaper of
# duration T ripples with period ~1 / T in frequency), at most _MAX_FREQUENCY_POINTS
_PER_RIPPLE = 8
_MAX_FREQUENCY_POINTS = 1001
# local maxima of the grid above this fraction of the largest are refined (at most
# _REFINED_MAXIMA of them) by a bounded pattern search of _REFINE_ROUNDS rounds
_REFINE_ABOVE = 0.8
_REFINED_MAXIMA = 48
_REFINE_ROUNDS = 14
#: bands are searched up to this multiple of the mode frequency
BAND_MAX_SCALE = 4.0
#: the higher modes judged: V at these multiples of the mode frequency (same damping)
HIGHER_MODES = (2.0, 3.0)

Vibration = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class Worst:
    """The largest V over a box and where it is.

    Attributes
    ----------
    vibration : float
        The worst V.
    frequency, damping : float
        Where it is (Hz, ratio).
    """

    vibration: float
    frequency: float
    damping: float


@dataclass(frozen=True)
class Box:
    """A range of frequencies and dampings one vibration mode may take.

    Attributes
    ----------
    frequency_range : (float, float)
        Lowest and highest frequency in Hz, 0 <= low <= high.
    damping_range : (float, float)
        Lowest and highest damping ratio, 0 <= low <= high < 1; default (0, 0).

    Examples
    --------
    >>> import inputshaping as ish
    >>> box = ish.Box((3.0, 5.0), (0.0, 0.1))
    >>> round(box.worst(ish.zvd(4.0, 0.05)).vibration, 4)
    0.1534
    """

    frequency_range: tuple[float, float]
    damping_range: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency_range",
                           check.interval("frequency_range", self.frequency_range,
                                          closed_low=True))
        object.__setattr__(self, "damping_range",
                           check.interval("damping_range", self.damping_range, high=1.0,
                                          closed_low=True))

    def grid(self, n_frequency: int = GRID, n_damping: int = GRID
             ) -> tuple[NDArray[np.float64], ...]:
        """Flat (frequencies, dampings) of an ``n_frequency x n_damping`` grid over the box.

        Frequency is the slow index. A side of zero width has one point.
        """
        (f_lo, f_hi), (z_lo, z_hi) = self.frequency_range, self.damping_range
        f, z = np.meshgrid(np.linspace(f_lo, f_hi, self._count(n_frequency, 0)),
                           np.linspace(z_lo, z_hi, self._count(n_damping, 1)), indexing="ij")
        return f.ravel(), z.ravel()

    def _count(self, n: int, axis: int) -> int:
        lo, hi = (self.frequency_range, self.damping_range)[axis]
        return n if hi > lo else 1

    def grid_for(self, shaper: AnyShaper) -> tuple[int, int]:
        """The grid size worst() uses for `shaper`: (frequency points, damping points).

        :data:`GRID` per side, and along frequency at least 8 points per ``1 / duration`` Hz
        (the ripple of V of an impulse shaper), at most 1001.
        """
        f_lo, f_hi = self.frequency_range
        ripple = math.ceil(_PER_RIPPLE * (f_hi - f_lo) * float(shaper.duration)) + 1
        return max(GRID, min(ripple, _MAX_FREQUENCY_POINTS)), GRID

    def worst(self, shaper: AnyShaper, *, definition: str = "auto") -> Worst:
        """The largest V over the box (refined past the grid).

        Parameters
        ----------
        shaper : Shaper, DigitalShaper or SosShaper
            Any shaper.
        definition : {"auto", "eq1", "ratio"}
            See :func:`~inputshaping.residual_vibration`.

        Returns
        -------
        Worst
            Never below V at any point of the grid of :meth:`grid_for`.
        """
        size = self.grid_for(shaper)
        f, z = self.grid(*size)

        def vib(ff: NDArray[np.float64], zz: NDArray[np.float64]) -> NDArray[np.float64]:
            return residual_vibration(shaper, ff, zz, definition=definition)

        pts = refined_maxima(vib, self, size, (f, z, vib(f, z)))
        i = int(np.argmax(pts[:, 2]))
        return Worst(float(pts[i, 2]), float(pts[i, 0]), float(pts[i, 1]))

    def area(self, shaper: AnyShaper, vtol: float = 0.05, *, definition: str = "auto") -> float:
        """Fraction of the box's :data:`GRID` x :data:`GRID` grid where V <= vtol.

        The same number as ``robust_area(shaper, frequency_range, damping_range, vtol,
        n=GRID)``.

        Parameters
        ----------
        shaper : Shaper, DigitalShaper or SosShaper
            Any shaper.
        vtol : float, optional
            The tolerance, in (0, 1).
        definition : {"auto", "eq1", "ratio"}
            See :func:`~inputshaping.residual_vibration`.

        Returns
        -------
        float
            In [0, 1].
        """
        vt = check.fraction("vtol", vtol)
        f, z = self.grid()
        return float(np.mean(residual_vibration(shaper, f, z, definition=definition) <= vt))


def refined_maxima(vibration: Vibration, box: Box, size: tuple[int, int],
                   grid: tuple[NDArray[np.float64], ...]) -> NDArray[np.float64]:
    """The grid's largest local maxima and their refinements: rows of (f, z, V).

    Parameters
    ----------
    vibration : callable
        ``V(frequencies, dampings)`` elementwise.
    box : Box
        The box the grid covers (the search stays inside).
    size : (int, int)
        The grid's points per side, as passed to :meth:`Box.grid`.
    grid : (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        The flat grid (f, z) of :meth:`Box.grid` and V on it.

    Returns
    -------
    numpy.ndarray
        ``(2 m, 3)``: the m grid maxima (those above 0.8 of the largest, at most 48), then each
        refined by :func:`_refine`.
    """
    f, z, v = grid
    idx = _grid_maxima(box, size, v)
    return np.vstack([np.column_stack([f[idx], z[idx], v[idx]]),
                      _refine(vibration, _cell(box, size), f[idx], z[idx])])


def worst_each(shapers: Sequence[AnyShaper], boxes: Sequence[Box], *,
               definition: str = "auto") -> NDArray[np.float64]:
    """The worst V of every shaper in every box, impulse shapers in one stacked evaluation.

    The numbers of :meth:`Box.worst` (to rounding): the same grids, maxima and refinement,
    with every impulse shaper's grids evaluated together by blocks
    (:func:`~inputshaping.sensitivity.stacked_grid`) and each round of the refinement in one
    call of :func:`~inputshaping.sensitivity.stacked_vibration`; any other kind by
    :meth:`Box.worst`.

    Parameters
    ----------
    shapers : sequence of Shaper, DigitalShaper, SosShaper or Smoother
        Any shapers.
    boxes : sequence of Box
        The boxes.
    definition : {"auto", "eq1", "ratio"}
        See :func:`~inputshaping.residual_vibration`.

    Returns
    -------
    numpy.ndarray
        ``(len(shapers), len(boxes))``.
    """
    from inputshaping.shaper import Impulses

    out = np.empty((len(shapers), len(boxes)))
    stack = [i for i, s in enumerate(shapers) if isinstance(s, Impulses)]
    for i, s in enumerate(shapers):
        if i not in stack:
            out[i] = [b.worst(s, definition=definition).vibration for b in boxes]
    if not stack or not boxes:
        return out
    imp = [shapers[i] for i in stack]
    pairs = [(c, box) for c in range(len(imp)) for box in boxes]
    sizes = [box.grid_for(imp[c]) for c, box in pairs]
    grids = [box.grid(*size) for (_, box), size in zip(pairs, sizes, strict=True)]
    sides = [(np.linspace(*box.frequency_range, box._count(size[0], 0)),
              np.linspace(*box.damping_range, box._count(size[1], 1)))
             for (_, box), size in zip(pairs, sizes, strict=True)]
    v = [vk.ravel() for vk in stacked_grid(imp, [c for c, _ in pairs], [f for f, _ in sides],
                                           [z for _, z in sides], definition)]
    idx = [_grid_maxima(box, size, vk)
           for (_, box), size, vk in zip(pairs, sizes, v, strict=True)]
    pair = np.repeat(np.arange(len(pairs)), [i.size for i in idx])
    cells = np.array([np.concatenate(_cell(box, size))
                      for (_, box), size in zip(pairs, sizes, strict=True)])[pair]
    f0 = np.concatenate([g[0][i] for g, i in zip(grids, idx, strict=True)])
    z0 = np.concatenate([g[1][i] for g, i in zip(grids, idx, strict=True)])
    at = np.array([c for c, _ in pairs])[pair]

    def vib(ff: NDArray[np.float64], zz: NDArray[np.float64]) -> NDArray[np.float64]:
        return stacked_vibration(imp, at.reshape(at.shape + (1,) * (ff.ndim - 1)), ff, zz,
                                 definition)

    refined = _refine(vib, (cells[:, 0:2], cells[:, 2:4], cells[:, 4:6]), f0, z0)[:, 2]
    worst = np.full(len(pairs), -np.inf)
    np.maximum.at(worst, pair, np.maximum(refined, np.concatenate(
        [vk[i] for vk, i in zip(v, idx, strict=True)])))
    out[stack] = worst.reshape(len(imp), len(boxes))
    return out


def _grid_maxima(box: Box, size: tuple[int, int], v: NDArray[np.float64]) -> NDArray[np.intp]:
    """Flat indices of the grid's largest local maxima: above 0.8 of the largest, at most 48."""
    grid = v.reshape(box._count(size[0], 0), box._count(size[1], 1))
    padded = np.pad(grid, 1, constant_values=-np.inf)
    peak = np.ones(grid.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                shifted = padded[1 + di:1 + di + grid.shape[0], 1 + dj:1 + dj + grid.shape[1]]
                peak &= grid >= shifted
    idx = np.flatnonzero(peak.ravel() & (v >= _REFINE_ABOVE * v.max()))
    return idx[np.argsort(v[idx])[::-1][:_REFINED_MAXIMA]]


def _cell(box: Box, size: tuple[int, int]) -> tuple[NDArray[np.float64], ...]:
    """(lowest, highest, grid step) of a box's (frequency, damping) for a grid of `size`."""
    (f_lo, f_hi), (z_lo, z_hi) = box.frequency_range, box.damping_range
    step = np.array([(f_hi - f_lo) / max(size[0] - 1, 1),
                     (z_hi - z_lo) / max(size[1] - 1, 1)])
    return np.array([f_lo, z_lo]), np.array([f_hi, z_hi]), step


def _refine(vibration: Vibration, cell: tuple[NDArray[np.float64], ...],
            f0: NDArray[np.float64], z0: NDArray[np.float64]) -> NDArray[np.float64]:
    """Maximize V near each grid point, all at once: a bounded pattern search.

    A 7 x 7 stencil spanning one grid cell each way is evaluated around every point in one
    call; the best stencil point becomes the centre and the stencil shrinks threefold, so the
    maximum stays inside it. 14 rounds reach 2e-7 of a cell. `cell` is (lowest, highest,
    grid step) of (frequency, damping), as :func:`_cell` gives: (2,) each for every point, or
    (points, 2) each.
    """
    lo, hi, step = (np.reshape(x, (-1, 1, 2)) for x in cell)
    u = np.linspace(-1.0, 1.0, 7)
    stencil = np.stack(np.meshgrid(u, u, indexing="ij"), axis=-1).reshape(-1, 2)
    centre = np.column_stack([f0, z0])
    best = vibration(centre[:, 0], centre[:, 1])
    rows = np.arange(centre.shape[0])
    for _ in range(_REFINE_ROUNDS):
        pts = np.clip(centre[:, None, :] + stencil[None, :, :] * step, lo, hi)
        v = vibration(pts[..., 0], pts[..., 1])
        j = np.argmax(v, axis=1)
        better = v[rows, j] > best
        centre[better] = pts[rows[better], j[better]]
        best = np.where(better, v[rows, j], best)
        step = step / 3.0
    return np.column_stack([centre, best])


@dataclass(frozen=True, eq=False)
class KlipperMetrics:
    """Klipper's metrics of a shaper on a measured spectrum (see :mod:`~.calibrate.klipper`).

    Attributes
    ----------
    remaining_vibration : float
        Klipper's R (fraction), the worst over its test dampings 0.075, 0.1, 0.15.
    smoothing : float
        mm at 5000 mm/s² and square corner velocity 5 mm/s.
    max_accel : float
        mm/s², the largest acceleration with smoothing <= 0.12 mm.
    frequency, psd : numpy.ndarray
        The spectrum judged (bins up to 200 Hz, as Klipper reads it).
    shaped_psd : numpy.ndarray
        ``V(f, z*) psd`` with z* the test damping of the largest R: Klipper's convention (V, not
        V², times the PSD), so ``R = sum(max(shaped_psd - c, 0)) / sum(max(psd - c, 0))`` with
        ``c = max(psd) / 20``.
    damping : float
        z*.
    """

    remaining_vibration: float
    smoothing: float
    max_accel: float
    frequency: NDArray[np.float64]
    psd: NDArray[np.float64]
    shaped_psd: NDArray[np.float64]
    damping: float


def klipper_metrics(shaper: AnyShaper, spectrum: Any, definition: str = "auto"
                    ) -> KlipperMetrics:
    """Klipper's metrics of any shaper on a measured spectrum (what :func:`judge` reports).

    Parameters
    ----------
    shaper : any shaper
        Its V (``definition``) weights the spectrum; smoothing and max_accel are taken of the
        increments of its shaped unit step (its impulse response).
    spectrum : (array_like, array_like)
        ``(frequency, psd)``: frequencies >= 0 in Hz, psd >= 0 and not all 0, one length >= 2.
    definition : {"auto", "eq1", "ratio"}
        See :func:`~inputshaping.residual_vibration`.

    Returns
    -------
    KlipperMetrics
    """
    from inputshaping.calibrate import klipper

    try:
        frequency, psd = spectrum
    except (TypeError, ValueError):
        raise check.ParameterError("spectrum must be a pair (frequency, psd)") from None
    f = check.finite_array("spectrum frequency", frequency, ndim=1)
    p = check.finite_array("spectrum psd", psd, ndim=1)
    if f.shape != p.shape or f.size < 2:
        raise check.ParameterError(
            f"spectrum frequency and psd must be 1-D of one length >= 2, got {f.size} and "
            f"{p.size}")
    if np.any(f < 0) or np.any(p < 0) or not np.any(p > 0):
        raise check.ParameterError("spectrum frequency must be >= 0, and psd >= 0 and not all 0")
    keep = f <= klipper.MAX_FREQUENCY
    f, p = f[keep], p[keep]
    threshold = p.max() / klipper.VIBRATION_REDUCTION
    total = np.maximum(p - threshold, 0.0).sum()
    best = (-1.0, math.nan, p)
    for z in klipper.TEST_DAMPINGS:
        shaped = residual_vibration(shaper, f, z, definition=definition) * p
        r = float(np.maximum(shaped - threshold, 0.0).sum() / total)
        if r > best[0]:
            best = (r, z, shaped)
    impulses = shaper.points()  # a smoother's: the integral form (its kernel's points)
    return KlipperMetrics(best[0], klipper.smoothing(impulses), klipper.max_accel(impulses),
                          f, p, best[2], best[1])



def _reason(band: Band, vibration: float, vtol: float) -> str:
    if math.isfinite(band.low):
        return ""
    return f"V at the mode is {vibration:.4g} > vtol {vtol:g}: no band around it"


@dataclass(frozen=True, eq=False)
class Judgement:
    """How a shaper does on its mode, its box and (optionally) a measured spectrum.

    Attributes
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        The shaper judged.
    frequency, damping : float
        The nominal mode.
    vtol : float
        The tolerance.
    definition : str
        The residual definition every V here uses (``"eq1"`` or ``"ratio"``).
    vibration : float
        V at the mode.
    frequency_band, diagonal_band : Band
        Where V <= vtol around the mode at fixed damping, and with frequency and damping
        scaled together (searched up to 4 x the mode frequency).
    frequency_band_reason, diagonal_band_reason : str
        Why a band is empty ("" when it is not).
    box : Box
        The uncertainty box (default +-20 % in frequency, damping +-0.02).
    worst : Worst
        The box's worst V (:meth:`Box.worst`).
    area : float
        The box's robust area (:meth:`Box.area`).
    costs : StepCosts
        The shaped step's costs.
    higher_modes : tuple of float
        V at 2 and 3 x the mode frequency, same damping: the risk from an unmodelled higher
        mode.
    klipper : KlipperMetrics or None
        With a spectrum: Klipper's metrics and the shaped PSD.
    """

    shaper: AnyShaper
    frequency: float
    damping: float
    vtol: float
    definition: str
    vibration: float
    frequency_band: Band
    diagonal_band: Band
    frequency_band_reason: str
    diagonal_band_reason: str
    box: Box
    worst: Worst
    area: float
    costs: StepCosts
    higher_modes: tuple[float, ...]
    klipper: KlipperMetrics | None = None

    def to_dict(self) -> dict[str, Any]:
        """The judgement as plain JSON values (non-finite numbers as None, arrays as lists)."""
        c = self.costs
        out = {
            "name": getattr(self.shaper, "name", ""), "frequency": self.frequency,
            "damping": self.damping, "vtol": self.vtol, "definition": self.definition,
            "vibration": self.vibration,
            "frequency_band": {**asdict(self.frequency_band),
                               "reason": self.frequency_band_reason},
            "diagonal_band": {**asdict(self.diagonal_band), "reason": self.diagonal_band_reason},
            "box": {"frequency_range": list(self.box.frequency_range),
                    "damping_range": list(self.box.damping_range)},
            "worst": asdict(self.worst), "area": self.area,
            "costs": {"settling_1pct": c.settling_1pct, "settling_01pct": c.settling_01pct,
                      "overshoot": c.overshoot, "undershoot": c.undershoot,
                      "mean_delay": c.mean_delay, "final": c.final},
            "higher_modes": {f"{m:g}x": v for m, v in zip(HIGHER_MODES, self.higher_modes,
                                                           strict=True)},
            "klipper": None,
        }
        if self.klipper is not None:
            k = self.klipper
            out["klipper"] = {"remaining_vibration": k.remaining_vibration,
                              "smoothing": k.smoothing, "max_accel": k.max_accel,
                              "damping": k.damping, "frequency": k.frequency.tolist(),
                              "psd": k.psd.tolist(), "shaped_psd": k.shaped_psd.tolist()}
        return _plain(out)

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Draw V against frequency with the band, the box and the higher modes; returns ax."""
        from inputshaping import plot

        return plot.judgement(self, ax=ax, **kwargs)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def judge(shaper: AnyShaper, mode: tuple[float, float], box: Box | None = None,
          vtol: float = 0.05, spectrum: Any = None, *, definition: str = "auto") -> Judgement:
    """Judge a shaper on its mode, an uncertainty box and optionally a spectrum.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        Any shaper.
    mode : (float, float)
        The nominal (frequency in Hz > 0, damping ratio in [0, 1)).
    box : Box, optional
        The uncertainty box; default +-20 % in frequency and damping +-0.02 (within [0, 0.99]).
    vtol : float, optional
        The tolerance of the bands and the area, in (0, 1).
    spectrum : (array_like, array_like), optional
        A measured (frequency in Hz, PSD) for Klipper's metrics (bins above 200 Hz ignored).
        The shaped PSD is ``V psd`` at the test damping of the largest remaining vibration
        (Klipper's convention, see :class:`KlipperMetrics`); Klipper's smoothing reads the
        increments of the shaped step (an IIR shaper's impulse response).
    definition : {"auto", "eq1", "ratio"}
        The residual definition of every V (see :func:`~inputshaping.residual_vibration`).

    Returns
    -------
    Judgement

    Examples
    --------
    >>> import inputshaping as ish
    >>> j = ish.judge(ish.zvd(4.0, 0.03), (4.0, 0.03))
    >>> j.vibration < 1e-12, round(j.worst.vibration, 4), j.box.frequency_range
    (True, 0.0938, (3.2, 4.8))
    """
    try:
        f0, z0 = mode
    except (TypeError, ValueError):
        raise check.ParameterError(f"mode must be a pair (frequency, damping), got {mode!r}"
                                   ) from None
    f0 = check.frequency(f0, "mode frequency")
    z0 = check.damping(z0, "mode damping")
    vt = check.fraction("vtol", vtol)
    if box is None:
        box = Box((0.8 * f0, 1.2 * f0), (max(0.0, z0 - 0.02), min(0.99, z0 + 0.02)))
    elif not isinstance(box, Box):
        raise TypeError(f"box must be a Box, got {type(box).__name__}")
    v0 = float(residual_vibration(shaper, f0, z0, definition=definition))
    resolved = resolve_definition(shaper, definition)
    bands = [robust_band(shaper, f0, z0, vt, along=along, definition=definition,
                         max_scale=BAND_MAX_SCALE) for along in ("frequency", "diagonal")]
    higher = residual_vibration(shaper, np.asarray(HIGHER_MODES) * f0, z0, definition=definition)
    return Judgement(
        shaper, f0, z0, vt, resolved, v0, bands[0], bands[1], _reason(bands[0], v0, vt),
        _reason(bands[1], v0, vt), box, box.worst(shaper, definition=definition),
        box.area(shaper, vt, definition=definition), step_costs(shaper),
        tuple(float(v) for v in higher),
        None if spectrum is None else klipper_metrics(shaper, spectrum, definition))



