"""Scheduled shapers: a table of shapers over a scheduling variable, with a guarantee per cell.

A machine whose mode frequency moves with a variable it knows (rope length, payload mass, head
position, or the frequency itself) runs the shaper of the cell the variable is in. The table is
built so that the guarantee holds *between* table points, not only at them: each cell
``[low, high]`` of the variable gets a shaper that keeps ``V <= vtol`` over the whole box
``[f_min, f_max] x damping_range``, where ``f_min, f_max`` are the extremes of the frequency over
the cell, widened by ``frequency_tolerance``.

Guarantee. For every variable value ``v`` in a cell, every mode frequency within
``frequency_tolerance`` of ``frequency_of(v)`` and every damping in `damping_range`, the cell's
shaper has ``V <= vtol``, as checked on a grid of ``241 x 9`` points over the cell's box (plus
the design method's own check, which for ``"robust"`` refines local maxima between grid points).
``frequency_of`` is sampled at 2049 points over the variable range (plus every measured point):
a callable with features narrower than that spacing is outside the guarantee. For measured points
the curve is their piecewise-linear interpolant; the guarantee covers the truth only where it
lies within ``frequency_tolerance`` of that interpolant. ``Schedule.interpolation_error`` reports
how far a monotone cubic (PCHIP) through the same points strays from the linear one, a hint of
the size the tolerance should have.

Lookup and switching. ``shaper_at(v)`` returns the shaper of the cell with ``low <= v < high``
(the last cell also takes ``v == high``); a value outside the variable range is an error, never
extrapolated. Adjacent boxes share their boundary frequency, so at a boundary both shapers are
covered and switching there is safe; widen the boxes with ``frequency_tolerance`` to allow
hysteresis or a late switch. :meth:`Schedule.shape` runs a table on a command while the
variable moves. Impulse cells share one command history (each output sample is the current
cell's taps on the same past samples, as the C runtime will do) and switch by one of two policies:
``"steady"`` (default) lets the cell change only where the command has been constant for the
longest cell's duration, so every cell gives the same output there and the switch makes no jump
(a transient already started finishes on its cell; a velocity command switched while cruising
at v moves ``v`` times the change of mean delay further, which ``keep_distance`` scales away);
``"immediate"`` switches at the sample the variable enters a new cell, which mixes the taps of
two shapers over the switch (a bump and a small distance error while the command changes). IIR
cells switch immediately and hand their state over by :func:`inputshaping.tvshaping.switch_sos`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import interpolate, optimize

from inputshaping import _validation as check

__all__ = ["Cell", "Schedule", "plot_schedule", "schedule"]

_DESIGNS = ("robust", "zvd", "ei", "cv", "cheby2")
# points at which frequency_of is sampled over the variable range
_CURVE_POINTS = 2049
# candidate cell boundaries (the variable range cut into this many steps)
_BOUNDARY_STEPS = 128
# most cells a table may have
_MAX_CELLS = 64
# the verification grid over each cell's box (frequency x damping)
_CHECK_F, _CHECK_Z = 241, 9
# relative slack of the V <= vtol comparison (rounding of the verification)
_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class Cell:
    """One row of a schedule: a variable interval and the shaper that covers it.

    Attributes
    ----------
    low, high : float
        The interval of the scheduling variable.
    frequency_range : (float, float)
        The frequency box (Hz) the shaper is held to: the frequency's extremes over the
        interval, widened by the schedule's ``frequency_tolerance``.
    shaper : Shaper or SosShaper
        The cell's shaper.
    max_residual : float
        Its worst V on the verification grid over the box.
    cost : float
        Its duration in s (impulse shapers) or the 1 % settling time of its step (IIR).
    meets : bool
        Whether ``max_residual <= vtol``.
    """

    low: float
    high: float
    frequency_range: tuple[float, float]
    shaper: Any
    max_residual: float
    cost: float
    meets: bool


@dataclass(frozen=True, eq=False)
class Schedule:
    """A table of shapers over a scheduling variable (see :func:`schedule`).

    Attributes
    ----------
    cells : tuple of Cell
        The cells, in increasing order of the variable, contiguous.
    variable_range : (float, float)
        The range of the variable the table covers.
    damping_range : (float, float)
        The damping ratios every cell is held to.
    vtol : float
        The tolerance.
    design : str
        The design method of the cells.
    frequency_tolerance : float
        The relative widening of every cell's frequency box.
    curve : (numpy.ndarray, numpy.ndarray)
        The sampled (variable, frequency) curve the cells were built on.
    interpolation_error : float
        For measured points, the largest relative gap between the linear interpolant and a
        PCHIP one (nan for a callable).
    meets : bool
        Whether every cell meets vtol over its box.
    guarantee : str
        What the table guarantees, in one paragraph.
    """

    cells: tuple[Cell, ...]
    variable_range: tuple[float, float]
    damping_range: tuple[float, float]
    vtol: float
    design: str
    frequency_tolerance: float
    curve: tuple[NDArray[np.float64], NDArray[np.float64]]
    interpolation_error: float
    meets: bool
    guarantee: str

    @property
    def boundaries(self) -> NDArray[np.float64]:
        """The cell edges, ``len(cells) + 1`` values."""
        return np.array([c.low for c in self.cells] + [self.cells[-1].high])

    @property
    def max_cost(self) -> float:
        """The largest cell cost (duration or settling time) in s."""
        return max(c.cost for c in self.cells)

    def cell_index(self, value: ArrayLike) -> NDArray[np.int64]:
        """Index of the cell each value falls in (``low <= v < high``; the top edge to the last).

        Parameters
        ----------
        value : array_like
            Values of the scheduling variable, inside `variable_range`.

        Returns
        -------
        numpy.ndarray
            Integer indices with the shape of `value`.
        """
        v = check.finite_array("value", value)
        lo, hi = self.variable_range
        if np.any((v < lo) | (v > hi)):
            bad = v[(v < lo) | (v > hi)].ravel()[0]
            raise check.ParameterError(
                f"value must lie in [{lo:g}, {hi:g}] (the schedule's variable range), got "
                f"{bad:g}")
        inner = self.boundaries[1:-1]
        return np.searchsorted(inner, v, side="right").astype(np.int64)

    def shaper_at(self, value: float) -> Any:
        """The shaper of the cell `value` is in.

        Parameters
        ----------
        value : float
            A value of the scheduling variable, inside `variable_range`.

        Returns
        -------
        Shaper or SosShaper
            The cell's shaper.
        """
        return self.cells[int(self.cell_index(check.finite("value", value)))].shaper

    def shape(self, command: ArrayLike, fs: float, variable: ArrayLike, *,
              policy: str = "steady", handover: str = "history", fade: int = 8,
              keep_distance: bool = False) -> NDArray[np.float64]:
        """Shape a command while the variable moves, switching cells sample by sample.

        Parameters
        ----------
        command : array_like
            1-D sampled command.
        fs : float
            Sampling rate in Hz, > 0 (for IIR cells, their rate).
        variable : array_like
            The scheduling variable at each sample, 1-D; held at its last value after its end,
            samples past the output's end ignored.
        policy : {"steady", "immediate"}
            Impulse cells only: when the cell may change (module docstring).
        handover : str, optional
            IIR cells only: the state hand-over of :func:`inputshaping.tvshaping.switch_sos`.
        fade : int, optional
            IIR cells only: the crossfade length in samples for ``handover="crossfade"``.
        keep_distance : bool, optional
            For a velocity command: scale the output by the constant that makes its
            trapezoidal sum the command's. A switch while the shaped velocity changes moves
            the trolley a little more or less (several % on a hoisting crane); without it,
            that error is left in the output.

        Returns
        -------
        numpy.ndarray
            The shaped command. Impulse cells: ``len(command)`` plus the longest cell's delay;
            IIR cells: ``len(command)`` plus the longest 1e-9 settling window (the command held
            at its last value).
        """
        from inputshaping import tvshaping
        from inputshaping.shaper import discretize

        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        fs = check.positive("fs", fs)
        var = check.finite_array("variable", variable, ndim=1)
        if var.size == 0:
            raise check.ParameterError("variable must hold at least one sample")
        shapers = [c.shaper for c in self.cells]
        if self.design == "cheby2":
            tail = max(s.settle_window(1e-9) for s in shapers)
            n_out = x.size + tail
        else:
            digital = [discretize(s, fs) for s in shapers]
            n_out = x.size + max(d.max_delay for d in digital)
        check.sample_count(n_out, "the shaped command")
        held = np.concatenate([var, np.full(max(0, n_out - var.size), var[-1])])[:n_out]
        index = self.cell_index(held)
        policy = check.choice("policy", policy, ("steady", "immediate"))
        if self.design != "cheby2" and policy == "steady":
            index = _steady_index(index, x, max(d.max_delay for d in digital))
        if self.design == "cheby2":
            padded = np.concatenate([x, np.full(n_out - x.size, x[-1])])
            y = tvshaping.switch_sos(padded, shapers, index, handover=handover, fade=fade)
        else:
            outputs = np.empty((len(digital), n_out))
            for k, d in enumerate(digital):
                out = d.shape(x)
                outputs[k] = np.concatenate([out, np.full(n_out - out.size, out[-1])])
            y = outputs[index, np.arange(n_out)]
        return tvshaping.same_distance(y, x) if keep_distance else y

    def to_dict(self) -> dict[str, Any]:
        """The table as JSON-ready values (each shaper in the shaper schema).

        Returns
        -------
        dict
            ``{"schema": "inputshaping.schedule", "version": 1, ...}``.
        """
        from inputshaping import schema

        return {"schema": SCHEMA, "version": 1, "design": self.design,
                "variable_range": list(self.variable_range),
                "damping_range": list(self.damping_range), "vtol": self.vtol,
                "frequency_tolerance": self.frequency_tolerance,
                "interpolation_error": _json_float(self.interpolation_error),
                "meets": self.meets, "guarantee": self.guarantee,
                "curve": {"variable": self.curve[0].tolist(),
                          "frequency": self.curve[1].tolist()},
                "cells": [{"low": c.low, "high": c.high,
                           "frequency_range": list(c.frequency_range),
                           "max_residual": c.max_residual, "cost": c.cost, "meets": c.meets,
                           "shaper": schema.to_dict(c.shaper)} for c in self.cells]}

    @classmethod
    def from_dict(cls, data: Any) -> Schedule:
        """Rebuild a schedule from :meth:`to_dict` output.

        Parameters
        ----------
        data : dict
            As written by :meth:`to_dict`.

        Returns
        -------
        Schedule
            The table; the cells' shapers are read back by the shaper schema.
        """
        from inputshaping import schema

        if not isinstance(data, dict) or data.get("schema") != SCHEMA:
            raise check.ParameterError(f"data must be a dict with schema {SCHEMA!r}")
        if data.get("version") != 1:
            raise check.ParameterError(f"schedule version must be 1, got "
                                       f"{data.get('version')!r}")
        try:
            cells = tuple(Cell(float(c["low"]), float(c["high"]),
                               check.interval("frequency_range", c["frequency_range"]),
                               schema.from_dict(c["shaper"]), float(c["max_residual"]),
                               float(c["cost"]), bool(c["meets"])) for c in data["cells"])
            curve = (check.finite_array("curve.variable", data["curve"]["variable"], ndim=1),
                     check.finite_array("curve.frequency", data["curve"]["frequency"], ndim=1))
            result = cls(cells, check.interval("variable_range", data["variable_range"],
                                               low=-math.inf),
                         check.interval("damping_range", data["damping_range"], high=1.0,
                                        closed_low=True),
                         check.fraction("vtol", data["vtol"]),
                         check.choice("design", data["design"], _DESIGNS),
                         float(data["frequency_tolerance"]), curve,
                         float(data.get("interpolation_error") or math.nan),
                         bool(data["meets"]), str(data["guarantee"]))
        except (KeyError, TypeError) as exc:
            raise check.ParameterError(f"schedule data is missing or mistypes {exc}") from None
        if not cells or any(a.high != b.low for a, b in itertools.pairwise(cells)):
            raise check.ParameterError("schedule cells must be non-empty and contiguous")
        return result

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Heat map of V over the variable x frequency (see :func:`plot_schedule`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw.
        **kwargs
            Passed to :func:`plot_schedule`.

        Returns
        -------
        The mesh drawn.
        """
        return plot_schedule(self, ax=ax, **kwargs)


SCHEMA = "inputshaping.schedule"


def _steady_index(index: NDArray[np.int64], x: NDArray[np.float64],
                  window: int) -> NDArray[np.int64]:
    """Hold each cell from the last sample where the command was constant over `window`."""
    n = index.size
    held = np.concatenate([x, np.full(n - x.size, x[-1])])
    # steady at k: the samples k - window .. k are equal to rounding (the command is 0 before
    # it starts)
    padded = np.concatenate([np.zeros(window), held])
    tol = 1e-12 * max(float(np.max(np.abs(held))), 1e-300)
    changes = np.concatenate([[0], np.cumsum(np.abs(np.diff(padded)) > tol)])
    steady = changes[window:] == changes[:n]
    last = np.maximum.accumulate(np.where(steady, np.arange(n), 0))
    return index[last]


def _json_float(x: float) -> float | None:
    return None if math.isnan(x) else x


def _curve(frequency_of: Any, lo: float, hi: float
           ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """The (variable, frequency) samples of the curve, and the interpolation-error estimate."""
    v = np.linspace(lo, hi, _CURVE_POINTS)
    if callable(frequency_of):
        f = np.asarray(frequency_of(v), dtype=float)
        if f.shape != v.shape:
            raise check.ParameterError(
                f"frequency_of must map an array of {v.size} values to as many frequencies, "
                f"got shape {f.shape}")
        gap = math.nan
    else:
        pts = check.finite_array("frequency_of", frequency_of)
        if pts.ndim == 2 and pts.shape[1] == 2 and pts.shape[0] != 2:
            pts = pts.T
        if pts.ndim != 2 or pts.shape[0] != 2 or pts.shape[1] < 2:
            raise check.ParameterError("frequency_of must be a callable or measured points "
                                       "(variables, frequencies) with at least 2 points")
        xs, fs_ = pts
        if np.any(np.diff(xs) <= 0):
            raise check.ParameterError("frequency_of: the measured variables must be strictly "
                                       "increasing")
        if xs[0] > lo or xs[-1] < hi:
            raise check.ParameterError(
                f"frequency_of: the measured points span [{xs[0]:g}, {xs[-1]:g}], which must "
                f"cover variable_range [{lo:g}, {hi:g}] (no extrapolation)")
        v = np.union1d(v, xs[(xs > lo) & (xs < hi)])
        f = np.interp(v, xs, fs_)
        gap = (float(np.max(np.abs(interpolate.PchipInterpolator(xs, fs_)(v) - f) / f))
               if xs.size >= 3 else math.nan)
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise check.ParameterError("frequency_of must give finite frequencies > 0 Hz over "
                                   "variable_range")
    return v, f, gap


@dataclass(frozen=True)
class _Designer:
    """Designs and verifies the shaper of one frequency box."""

    method: str
    damping_range: tuple[float, float]
    vtol: float
    fs: float | None
    max_duration: float | None

    def box_grid(self, f_range: tuple[float, float]) -> tuple[NDArray[np.float64], ...]:
        (f_lo, f_hi), (z_lo, z_hi) = f_range, self.damping_range
        f = np.linspace(f_lo, f_hi, _CHECK_F if f_hi > f_lo else 1)
        z = np.linspace(z_lo, z_hi, _CHECK_Z if z_hi > z_lo else 1)
        ff, zz = np.meshgrid(f, z, indexing="ij")
        return ff.ravel(), zz.ravel()

    def worst(self, shaper: Any, f_range: tuple[float, float]) -> float:
        from inputshaping.sensitivity import residual_vibration

        f, z = self.box_grid(f_range)
        return float(np.max(residual_vibration(shaper, f, z)))

    def design(self, f_range: tuple[float, float]) -> tuple[Any, float] | None:
        """(shaper, cost), or None when no shaper of the method meets the box."""
        try:
            shaper, cost = self._build(f_range)
        except check.DesignError:
            return None
        if self.worst(shaper, f_range) > self.vtol * (1 + _SLACK):
            return None
        return shaper, cost

    def _build(self, f_range: tuple[float, float]) -> tuple[Any, float]:
        from inputshaping import iir, impulse
        from inputshaping.robust import cv, robust

        z_lo, z_hi = self.damping_range
        if self.method == "robust":
            r = robust(f_range, self.damping_range, self.vtol, candidates=False,
                       max_duration=None if self.max_duration is None
                       else 1.05 * self.max_duration)
            if not r.meets:
                raise check.DesignError(r.message)
            return r.shaper, r.duration
        if self.method == "cheby2":
            assert self.fs is not None
            s = iir.iir_for_range(f_range if f_range[1] > f_range[0] else
                                  (f_range[0] * (1 - 1e-6), f_range[1] * (1 + 1e-6)),
                                  self.vtol, self.fs, damping=z_hi)
            return s, float(s.design["settling_1pct"])
        z_mid = 0.5 * (z_lo + z_hi)
        base = {"zvd": lambda: impulse.zvd(1.0, z_mid),
                "ei": lambda: impulse.ei(1.0, z_mid, self.vtol),
                "cv": lambda: cv(1.0, z_mid, 1, self.vtol)}[self.method]()
        fd = self._place(base, f_range)
        s = _scaled(base, fd)
        return s, s.duration

    def _place(self, base: Any, f_range: tuple[float, float]) -> float:
        """The design frequency of a 1 Hz form minimizing its worst V over the box.

        The minimax placement makes the widest cells (fewest cells); V of the form at design
        frequency fd is V of the 1 Hz form at f / fd, so every trial is one vectorized call.
        """
        from inputshaping.sensitivity import residual_vibration

        f, z = self.box_grid(f_range)
        f, z = f[::4], z[::4]
        trial = np.geomspace(f_range[0] / 1.6, f_range[1] * 1.6, 160)

        def worst(fd: NDArray[np.float64]) -> NDArray[np.float64]:
            return residual_vibration(base, f[None, :] / fd[:, None],
                                      np.broadcast_to(z, (fd.size, z.size))).max(axis=1)

        i = int(np.argmin(worst(trial)))
        res = optimize.minimize_scalar(lambda x: float(worst(np.array([x]))[0]),
                                       bounds=(trial[max(i - 1, 0)], trial[min(i + 1, 159)]),
                                       method="bounded")
        return float(res.x)


def _scaled(base: Any, frequency: float) -> Any:
    from inputshaping.shaper import Shaper

    return Shaper(base.amplitudes, base.times / frequency, name=base.name,
                  design={**base.design, "frequency": frequency})


def _box(v: NDArray[np.float64], f: NDArray[np.float64], a: float, b: float,
         tol: float) -> tuple[float, float]:
    inside = f[(v >= a) & (v <= b)]
    both = np.concatenate([inside, np.interp([a, b], v, f)])
    return float(both.min() * (1 - tol)), float(both.max() * (1 + tol))


def _equal_span_cuts(v: NDArray[np.float64], f: NDArray[np.float64], edges: NDArray[np.float64],
                     n_cells: int, tol: float) -> list[float]:
    """Boundaries of `n_cells` cells whose boxes have (nearly) equal log-frequency spans.

    V of every form is a function of f / f_design (and damping), so equal spans equalize the
    worst V of the cells; found by bisection on the span with a greedy cut.
    """
    def cuts_for(span: float) -> list[float]:
        out, i = [float(edges[0])], 0
        while i < edges.size - 1:
            j = i + 1
            while j + 1 < edges.size and _log_span(v, f, edges[i], edges[j + 1], tol) <= span:
                j += 1
            out.append(float(edges[j]))
            i = j
        return out

    lo, hi = 0.0, _log_span(v, f, edges[0], edges[-1], tol)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if len(cuts_for(mid)) - 1 <= n_cells:
            hi = mid
        else:
            lo = mid
    return cuts_for(hi)


def _log_span(v: NDArray[np.float64], f: NDArray[np.float64], a: float, b: float,
              tol: float) -> float:
    f_lo, f_hi = _box(v, f, a, b, tol)
    return math.log(f_hi / f_lo)


def schedule(variable_range: Any, frequency_of: Any, damping_range: Any = (0.0, 0.0),
             vtol: float = 0.05, *, design: str = "robust", cells: int | None = None,
             max_duration: float | None = None, frequency_tolerance: float = 0.0,
             fs: float | None = None) -> Schedule:
    """Build a table of shapers over a scheduling variable, each cell guaranteed.

    Parameters
    ----------
    variable_range : (float, float)
        The range of the scheduling variable, ``low < high``, finite (any unit).
    frequency_of : callable or array_like
        The mode frequency in Hz as a function of the variable: a callable taking a numpy
        array of values, or measured points ``(variables, frequencies)`` (two rows, or an
        ``(n, 2)`` array; variables increasing and covering `variable_range`), interpolated
        linearly (module docstring: how the guarantee treats that).
    damping_range : (float, float), optional
        Damping ratios of the mode, ``0 <= low <= high < 1``.
    vtol : float, optional
        Residual vibration tolerance, in (0, 1).
    design : {"robust", "zvd", "ei", "cv", "cheby2"}
        How each cell's shaper is made: :func:`~inputshaping.robust` for the box, a ZVD, EI
        or CV placed to minimize its worst V over the box, or
        :func:`~inputshaping.iir_for_range` (needs `fs`).
    cells : int, optional
        Number of cells, 1 to 64. Without `max_duration`: the boundaries give the cells equal
        log-frequency spans, which minimizes the worst V of the forms (and, for ``"robust"``,
        evens out the durations up to the factor of the frequency across a cell). With it: the
        most cells allowed.
    max_duration : float, optional
        Longest duration (s; for ``"cheby2"`` the 1 % settling time) a cell's shaper may have:
        the fewest cells that meet it are found greedily from the low end of the variable (each
        cell as wide as the duration allows, found by bisection on 128 candidate boundaries).
    frequency_tolerance : float, optional
        Relative widening of each cell's frequency box, in [0, 0.5): the error allowed between
        ``frequency_of`` and the true frequency (measurement, interpolation, hysteresis).
    fs : float, optional
        Sampling rate in Hz, needed for ``"cheby2"``.

    Returns
    -------
    Schedule
        The cells, whether they all meet vtol, and the guarantee in words.

    Raises
    ------
    DesignError
        When no shaper of the method meets even the narrowest cell within `max_duration`, or
        more than `cells` cells are needed.

    Examples
    --------
    >>> import numpy as np, inputshaping as ish
    >>> table = ish.schedule((0.4, 1.0), lambda l: np.sqrt(9.81 / l) / (2 * np.pi),
    ...                      design="zvd", cells=3)
    >>> len(table.cells), table.meets
    (3, True)
    """
    lo, hi = check.interval("variable_range", variable_range, low=-math.inf)
    if not hi > lo:
        raise check.ParameterError(f"variable_range must have low < high, got ({lo:g}, {hi:g})")
    zr = check.interval("damping_range", damping_range, high=1.0, closed_low=True)
    vt = check.fraction("vtol", vtol)
    method = check.choice("design", design, _DESIGNS)
    n_cells = None if cells is None else check.integer("cells", cells, 1, _MAX_CELLS)
    t_max = None if max_duration is None else check.positive("max_duration", max_duration)
    tol = check.finite("frequency_tolerance", frequency_tolerance)
    if not 0.0 <= tol < 0.5:
        raise check.ParameterError(f"frequency_tolerance must be in [0, 0.5), got {tol:g}")
    rate = None if fs is None else check.positive("fs", fs)
    if method == "cheby2" and rate is None:
        raise check.ParameterError("fs is required for design='cheby2'")
    if n_cells is None and t_max is None:
        raise check.ParameterError("give cells, max_duration or both")
    v, f, gap = _curve(frequency_of, lo, hi)
    if rate is not None and method == "cheby2" and f.max() * (1 + tol) >= rate / 2:
        raise check.ParameterError(f"the frequencies reach {f.max() * (1 + tol):g} Hz, beyond "
                                   f"fs / 2 = {rate / 2:g} Hz")
    designer = _Designer(method, zr, vt, rate, t_max)
    edges = np.linspace(lo, hi, _BOUNDARY_STEPS + 1)
    designs: dict[tuple[float, float], tuple[Any, float] | None] = {}

    def fits(a: float, b: float) -> tuple[Any, float] | None:
        key = (a, b)
        if key not in designs:
            d = designer.design(_box(v, f, a, b, tol))
            designs[key] = d if d is not None and (t_max is None or d[1] <= t_max) else None
        return designs[key]

    if t_max is None:
        cuts = _equal_span_cuts(v, f, edges, n_cells or 1, tol)
    else:
        cuts, i = [lo], 0
        while i < edges.size - 1:
            if fits(edges[i], edges[-1]) is not None:
                j = edges.size - 1
            else:
                good, bad = i, edges.size - 1
                while bad - good > 1:
                    mid = (good + bad) // 2
                    good, bad = (mid, bad) if fits(edges[i], edges[mid]) else (good, mid)
                if good == i:
                    raise check.DesignError(
                        f"no {method} shaper meets V <= {vt:g} within max_duration = "
                        f"{t_max:g} s even on a cell of 1/{_BOUNDARY_STEPS} of the range at "
                        f"{edges[i]:g}; raise max_duration or vtol")
                j = good
            cuts.append(float(edges[j]))
            i = j
        if n_cells is not None and len(cuts) - 1 > n_cells:
            raise check.DesignError(f"max_duration = {t_max:g} s needs {len(cuts) - 1} cells, "
                                    f"more than cells = {n_cells}")
    out = []
    for a, b in itertools.pairwise(cuts):
        box = _box(v, f, a, b, tol)
        made = fits(a, b) if t_max is not None else designer.design(box)
        if made is None:  # equal spans too wide for the method: report the best try
            shaper, cost = designer._build(box)
        else:
            shaper, cost = made
        worst = designer.worst(shaper, box)
        out.append(Cell(float(a), float(b), box, shaper, worst, float(cost),
                        worst <= vt * (1 + _SLACK)))
    meets = all(c.meets for c in out)
    return Schedule(tuple(out), (lo, hi), zr, vt, method, tol, (v, f), gap, meets,
                    _guarantee(out, method, vt, zr=zr, tol=tol, gap=gap,
                               is_callable=callable(frequency_of)))


def _guarantee(cells: list[Cell], method: str, vtol: float, *, zr: tuple[float, float],
               tol: float, gap: float, is_callable: bool) -> str:
    failing = [i for i, c in enumerate(cells) if not c.meets]
    what = ("V <= {:g} (eq. 1 of the CV paper)" if method != "cheby2" else
            "|H(p)| <= {:g}").format(vtol)
    head = (f"{len(cells)} {method} cells; each keeps {what} over its whole box (the "
            f"frequency's extremes over the cell, widened by {100 * tol:g} %, x damping "
            f"{zr[0]:g}..{zr[1]:g}), checked on a {_CHECK_F} x {_CHECK_Z} grid")
    if failing:
        head = (f"NOT MET in cells {failing} (worst V "
                f"{max(cells[i].max_residual for i in failing):.4g} > {vtol:g}); " + head)
    if is_callable:
        src = f"frequency_of sampled at {_CURVE_POINTS} points over the range"
    else:
        src = ("measured points, linearly interpolated; the guarantee holds where the truth is "
               f"within {100 * tol:g} % of that interpolant")
        if not math.isnan(gap):
            src += f" (a PCHIP interpolant differs by up to {100 * gap:.3g} %)"
    return f"{head}; {src}."


def plot_schedule(table: Schedule, ax: Any = None, *, n_variable: int = 200,
                  n_frequency: int = 200, vmax: float | None = None, damping: float | None = None,
                  **kwargs: Any) -> Any:
    """Heat map of V (percent) over variable x frequency for the shaper the table picks.

    The frequency curve is drawn over it, with each cell's box outlined.

    Parameters
    ----------
    table : Schedule
        The table.
    ax : matplotlib.axes.Axes, optional
        Where to draw (default a new figure).
    n_variable, n_frequency : int, optional
        Grid size (each 2 to 2000).
    vmax : float, optional
        Top of the colour scale in percent (default 4 vtol).
    damping : float, optional
        The damping V is evaluated at (default the top of the damping range).
    **kwargs
        Passed to ``pcolormesh``.

    Returns
    -------
    The mesh drawn.
    """
    import matplotlib.pyplot as plt

    from inputshaping.sensitivity import residual_vibration

    nv = check.integer("n_variable", n_variable, 2, 2000)
    nf = check.integer("n_frequency", n_frequency, 2, 2000)
    z = table.damping_range[1] if damping is None else check.damping(damping)
    v_curve, f_curve = table.curve
    lo, hi = table.variable_range
    f_lo = min(c.frequency_range[0] for c in table.cells)
    f_hi = max(c.frequency_range[1] for c in table.cells)
    var = np.linspace(lo, hi, nv)
    freq = np.linspace(0.7 * f_lo, 1.3 * f_hi, nf)
    idx = table.cell_index(var)
    rows = np.stack([residual_vibration(c.shaper, freq, z) for c in table.cells])
    grid = 100 * rows[idx].T
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    kwargs.setdefault("cmap", "viridis")
    mesh = ax.pcolormesh(var, freq, grid, shading="auto",
                         vmin=0, vmax=vmax if vmax is not None else 400 * table.vtol, **kwargs)
    ax.plot(v_curve, f_curve, color="w", lw=1.5, label="frequency_of")
    for c in table.cells:
        (a, b), (f0, f1) = (c.low, c.high), c.frequency_range
        ax.plot([a, b, b, a, a], [f0, f0, f1, f1, f0], color="r" if not c.meets else "w",
                lw=0.8, ls="--")
    ax.figure.colorbar(mesh, ax=ax, label="V [%]")
    ax.set_xlabel("scheduling variable")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"{table.design} schedule, {len(table.cells)} cells, V <= "
                 f"{100 * table.vtol:g} % {'met' if table.meets else 'NOT met'}")
    return mesh
