"""The schedule table: cells, lookup, per-sample switching, and its JSON form.

See :mod:`inputshaping.schedule` for the guarantee and the switching policies.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check

__all__ = ["Cell", "Schedule"]

# schedule(design="cheby2") meant the IIR band-stop for the box before the registry named it
LEGACY_DESIGNS = {"cheby2": "iir_box"}


def design_name(value: Any, *, warn: bool) -> str:
    """A registry design name for a schedule; the legacy ``"cheby2"`` is ``"iir_box"``.

    Parameters
    ----------
    value : str
        A name of :data:`inputshaping.designs.DESIGNS` (or a legacy one).
    warn : bool
        Warn (DeprecationWarning) on a legacy name.

    Returns
    -------
    str
    """
    from inputshaping.designs import lookup

    if value in LEGACY_DESIGNS:
        if warn:
            warnings.warn(f"schedule(design={value!r}) builds {LEGACY_DESIGNS[value]!r} (the IIR "
                          f"band-stop for the box): say design={LEGACY_DESIGNS[value]!r}; "
                          f"{value!r} is the registry's band design everywhere else",
                          DeprecationWarning, stacklevel=3)
        return LEGACY_DESIGNS[value]
    return lookup(value).name


def filtered(design: str) -> bool:
    """Whether a schedule of `design` holds IIR filters (switched with a hand-over)."""
    from inputshaping.designs import DESIGNS

    return DESIGNS[design].family == "iir"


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
        x = check.finite_array("command", command, ndim=1)
        if x.size == 0:
            raise check.ParameterError("command must hold at least one sample")
        fs = check.positive("fs", fs)
        var = check.finite_array("variable", variable, ndim=1)
        if var.size == 0:
            raise check.ParameterError("variable must hold at least one sample")
        shapers = [c.shaper for c in self.cells]
        iir = filtered(self.design)
        if iir:
            tail = max(s.settle_window(1e-9) for s in shapers)
            n_out = x.size + tail
        else:
            digital = [s.sampled(fs) for s in shapers]  # a smoother's cells: its FIR
            n_out = x.size + max(d.max_delay for d in digital)
        check.sample_count(n_out, "the shaped command")
        held = np.concatenate([var, np.full(max(0, n_out - var.size), var[-1])])[:n_out]
        index = self.cell_index(held)
        policy = check.choice("policy", policy, ("steady", "immediate"))
        if not iir and policy == "steady":
            index = _steady_index(index, x, max(d.max_delay for d in digital))
        if iir:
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
                         design_name(data["design"], warn=False),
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
            Passed to :func:`~inputshaping.schedule.plot_schedule`.

        Returns
        -------
        The mesh drawn.
        """
        from inputshaping.schedule.figure import plot_schedule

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
