"""Results of crane simulations: one move, or many on one time grid.

Frozen data objects; their pictures are drawn by :mod:`inputshaping.plot`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.crane.double import DoublePendulumCrane
from inputshaping.crane.model import Crane2D

__all__ = ["CraneBatchResponse", "CraneResponse"]


@dataclass(frozen=True, eq=False, repr=False)
class CraneResponse:
    """One simulated crane move: time series and swing metrics (SI units, rad).

    Attributes
    ----------
    time : numpy.ndarray
        Sample times in s, ``(n,)``.
    command : numpy.ndarray
        Commanded trolley velocity ``(vx, vy)`` in m/s, ``(2, n)``.
    trolley : numpy.ndarray
        Trolley position ``(x, y)`` in m, ``(2, n)``.
    trolley_velocity : numpy.ndarray
        ``(x', y')`` in m/s, ``(2, n)``.
    angles : numpy.ndarray
        Swing ``(thx, thy)`` in rad, ``(2, n)``; for a :class:`DoublePendulumCrane`
        ``(a1, b1, a2, b2)``, ``(4, n)``: the cable's, then the rigging's (see
        :attr:`hook_swing`, :attr:`payload_swing`).
    angle_rates : numpy.ndarray
        Their rates in rad/s, the shape of `angles`.
    rope_length : numpy.ndarray
        ``l(t)`` in m, ``(n,)``.
    rope_rate : numpy.ndarray
        ``l'(t)`` in m/s, ``(n,)``.
    force : numpy.ndarray or None
        Servo forces ``(fx, fy)`` in N for ``drive="force"``, else None.
    crane : Crane2D or DoublePendulumCrane
        The crane simulated.
    model, drive : str
        As passed to :func:`simulate_crane`.
    target : tuple of float
        Commanded final trolley position ``(x, y)`` in m.
    settle_tolerance : float
        Radius in m used by `finish_time` and `settle_time`.
    command_end : float
        Time in s after which the command speed stays below 0.1 % of its peak.
    max_swing_x, max_swing_y : float
        Largest ``|thx|``, ``|thy|`` (rad) up to `command_end` (the double pendulum: of the
        cable, the hook's swing).
    residual_swing_x, residual_swing_y : float
        Largest ``|thx|``, ``|thy|`` (rad) after `command_end` (the cable's); includes the
        swing a filter's tail still excites while the trolley creeps (see
        :mod:`inputshaping.crane.metrics`).
    payload_overshoot : float
        How far (m) the payload passes the target along the move direction (0 if never).
    finish_time : float
        Time (s) from which the trolley stays within `settle_tolerance` of the target.
    settle_time : float
        Time (s) from which the payload (horizontally) stays within `settle_tolerance` of the
        target; ``inf`` if it does not, for at least one swing period, within the simulated
        time.
    max_payload_swing_x, max_payload_swing_y : float or None
        The double pendulum: largest rigging angles (rad, the payload's swing below the hook)
        up to `command_end`; None for :class:`Crane2D`.
    residual_payload_swing_x, residual_payload_swing_y : float or None
        The same after `command_end`.
    free_swing_x, free_swing_y : float
        Largest ``|thx|``, ``|thy|`` (rad) over the last swing period simulated: the free swing
        once the trolley has stopped, if the run lasts past the command's tail (nan when the
        model that built the response does not compute it).
    """

    time: NDArray[np.float64]
    command: NDArray[np.float64]
    trolley: NDArray[np.float64]
    trolley_velocity: NDArray[np.float64]
    angles: NDArray[np.float64]
    angle_rates: NDArray[np.float64]
    rope_length: NDArray[np.float64]
    rope_rate: NDArray[np.float64]
    force: NDArray[np.float64] | None
    crane: Crane2D | DoublePendulumCrane
    model: str
    drive: str
    target: tuple[float, float]
    settle_tolerance: float
    command_end: float
    max_swing_x: float
    max_swing_y: float
    residual_swing_x: float
    residual_swing_y: float
    payload_overshoot: float
    finish_time: float
    settle_time: float
    max_payload_swing_x: float | None = None
    max_payload_swing_y: float | None = None
    residual_payload_swing_x: float | None = None
    residual_payload_swing_y: float | None = None
    free_swing_x: float = math.nan
    free_swing_y: float = math.nan

    def __repr__(self) -> str:
        return (f"CraneResponse(model={self.model!r}, drive={self.drive!r}, "
                f"max_swing=({self.max_swing_x:.4g}, {self.max_swing_y:.4g}) rad, "
                f"residual_swing=({self.residual_swing_x:.4g}, {self.residual_swing_y:.4g}) rad,"
                f" settle_time={self.settle_time:.4g} s)")

    @property
    def fs(self) -> float:
        """Sampling rate of the time series in Hz."""
        return float(1.0 / (self.time[1] - self.time[0]))

    @property
    def hook_swing(self) -> NDArray[np.float64]:
        """Swing of the hoisted rope ``(thx, thy)`` in rad, ``(2, n)``.

        The hook's swing below the trolley (for :class:`Crane2D` the payload is the hook).
        """
        return self.angles[0:2]

    @property
    def payload_swing(self) -> NDArray[np.float64]:
        """Swing of the payload's own link ``(thx, thy)`` in rad, ``(2, n)``.

        The rigging below the hook for the double pendulum, the rope for :class:`Crane2D`.
        """
        return self.angles[-2:]

    @property
    def payload(self) -> NDArray[np.float64]:
        """Payload position ``(px, py, pz)`` in m, ``(3, n)``."""
        return self.crane.payload_position(self.trolley, self.angles, self.rope_length)

    @property
    def energy(self) -> NDArray[np.float64]:
        """Mechanical energy ``T + V`` in J at each sample (see :meth:`Crane2D.energy`)."""
        state = np.concatenate([self.trolley, self.angles, self.trolley_velocity,
                                self.angle_rates])
        return self.crane.energy(state, (self.rope_length, self.rope_rate))

    def metrics(self) -> dict[str, Any]:
        """The scalar metrics as a dict (JSON-ready)."""
        names = ("command_end", "max_swing_x", "max_swing_y", "residual_swing_x",
                 "residual_swing_y", "free_swing_x", "free_swing_y", "payload_overshoot",
                 "finish_time", "settle_time", "settle_tolerance")
        out: dict[str, Any] = {k: float(getattr(self, k)) for k in names}
        for k in ("max_payload_swing_x", "max_payload_swing_y", "residual_payload_swing_x",
                  "residual_payload_swing_y"):
            if getattr(self, k) is not None:
                out[k] = float(getattr(self, k))
        out.update(model=self.model, drive=self.drive, target=list(self.target))
        return out

    def plot(self, ax: Any = None, *, kind: str = "swing", **kwargs: Any) -> Any:
        """Plot the swing angles (degrees), the positions, or the payload's path.

        Delegates to :func:`inputshaping.plot.crane_response`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw.
        kind : {"swing", "position", "path"}
            Swing angles against time; trolley and payload position against time; the payload's
            path seen from above.
        **kwargs
            Passed to ``ax.plot``.

        Returns
        -------
        list of matplotlib.lines.Line2D
        """
        from inputshaping import plot

        return plot.crane_response(self, ax, kind=kind, **kwargs)


@dataclass(frozen=True, eq=False, repr=False)
class CraneBatchResponse:
    """Many simulated crane moves on one time grid (see :func:`simulate_crane_batch`).

    Attributes
    ----------
    time : numpy.ndarray
        ``(n,)`` sample times in s.
    states : numpy.ndarray
        ``(B, 8, n)``: ``x, y, thx, thy, x', y', thx', thy'`` (the double pendulum:
        ``(B, 12, n)``, the four angles and their rates).
    command : numpy.ndarray
        ``(B, 2, n)`` commanded velocities in m/s.
    rope_length, rope_rate : numpy.ndarray
        ``(B, n)``.
    force : numpy.ndarray or None
        ``(B, 2, n)`` servo forces for ``drive="force"``.
    cranes : tuple of Crane2D or tuple of DoublePendulumCrane
        One per scenario.
    model, drive : str
        As passed.
    substeps : int
        RK4 steps per sample interval.
    target : numpy.ndarray
        ``(B, 2)`` commanded final trolley positions in m.
    settle_tolerance : float
        Radius in m for the settling times.
    metrics : dict of numpy.ndarray
        ``(B,)`` arrays, the scalar metrics of :class:`CraneResponse`.
    """

    time: NDArray[np.float64]
    states: NDArray[np.float64]
    command: NDArray[np.float64]
    rope_length: NDArray[np.float64]
    rope_rate: NDArray[np.float64]
    force: NDArray[np.float64] | None
    cranes: tuple[Crane2D, ...] | tuple[DoublePendulumCrane, ...]
    model: str
    drive: str
    substeps: int
    target: NDArray[np.float64]
    settle_tolerance: float
    metrics: dict[str, NDArray[np.float64]]

    def __len__(self) -> int:
        return int(self.states.shape[0])

    @classmethod
    def concatenate(cls, parts: Sequence[CraneBatchResponse]) -> CraneBatchResponse:
        """One batch from batches of the same run (chunks of one batch), in order.

        Parameters
        ----------
        parts : sequence of CraneBatchResponse
            At least one, all on the same time grid with the same model, drive, substeps
            and settling tolerance.

        Returns
        -------
        CraneBatchResponse
            The scenarios of every part, in order.

        Raises
        ------
        ParameterError
            For no parts, or parts of different runs.
        """
        parts = tuple(parts)
        if not parts or not all(isinstance(p, CraneBatchResponse) for p in parts):
            raise check.ParameterError("parts must be a non-empty sequence of "
                                       "CraneBatchResponse")
        first = parts[0]
        for p in parts[1:]:
            if not (np.array_equal(p.time, first.time) and p.model == first.model
                    and p.drive == first.drive and p.substeps == first.substeps
                    and p.settle_tolerance == first.settle_tolerance
                    and (p.force is None) == (first.force is None)
                    and p.metrics.keys() == first.metrics.keys()):
                raise check.ParameterError(
                    "parts must come from one run: the same time grid, model, drive, "
                    "substeps, settle_tolerance and metrics")

        def joined(name: str) -> Any:
            return np.concatenate([getattr(p, name) for p in parts])

        return cls(first.time, joined("states"), joined("command"), joined("rope_length"),
                   joined("rope_rate"), None if first.force is None else joined("force"),
                   tuple(c for p in parts for c in p.cranes), first.model, first.drive,
                   first.substeps, joined("target"), first.settle_tolerance,
                   {k: np.concatenate([p.metrics[k] for p in parts]) for k in first.metrics})

    def __repr__(self) -> str:
        return (f"CraneBatchResponse({len(self)} moves, {self.time.size} samples, "
                f"model={self.model!r}, drive={self.drive!r}, substeps={self.substeps})")

    @property
    def _n_angles(self) -> int:
        return self.states.shape[1] // 2 - 2

    @property
    def angles(self) -> NDArray[np.float64]:
        """``(B, 2, n)`` swing angles in rad (the double pendulum: ``(B, 4, n)``)."""
        return self.states[:, 2:2 + self._n_angles]

    @property
    def payload(self) -> NDArray[np.float64]:
        """``(B, 3, n)`` payload positions in m."""
        first = self.cranes[0]
        args = (self.states[:, 0:2], self.angles, self.rope_length)
        if isinstance(first, DoublePendulumCrane):
            rigging = np.array([c.rigging_length for c in self.cranes])[:, None]
            return first.payload_position(*args, rigging)
        return first.payload_position(*args)

    def response(self, index: int) -> CraneResponse:
        """The move `index` as a :class:`CraneResponse`."""
        i = check.integer("index", index, -len(self), len(self) - 1)
        s, k = self.states[i], self._n_angles
        return CraneResponse(
            self.time, self.command[i], s[0:2], s[2 + k:4 + k], s[2:2 + k], s[4 + k:],
            self.rope_length[i],
            self.rope_rate[i], None if self.force is None else self.force[i], self.cranes[i],
            self.model, self.drive, (float(self.target[i, 0]), float(self.target[i, 1])),
            self.settle_tolerance,
            **{name: float(v[i]) for name, v in self.metrics.items()})


