"""simulate_crane_batch over an executor: the batch cut into chunks of scenarios.

:func:`simulate_crane_batch` hands its work here when it is given ``executor=``, ``chunk=`` or
``workers=``. The run's length and its RK4 substeps are fixed from the whole batch (the
longest command, the longest and the shortest rope, the fastest servo root) before the batch
is cut, so every chunk steps exactly as the whole batch would, and the chunks' responses are
joined by :meth:`CraneBatchResponse.concatenate`: the result is bit-identical to the serial
call, whatever the chunk size and wherever the chunks run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.crane.inputs import (
    servo_gains,
    servo_root,
    simulation_samples,
    velocity_array,
)
from inputshaping.crane.model import Crane2D
from inputshaping.crane.results import CraneBatchResponse
from inputshaping.crane.ropes import Hoist
from inputshaping.study.executor import map_chunks, portable, unwrap

__all__ = ["simulate_chunked"]

# scenarios per chunk by default: at most this many, and at least 16 chunks when the batch
# allows (the states of a chunk are (chunk, 8, samples) float64)
_DEFAULT_CHUNK = 512
_DEFAULT_TASKS = 16


def _rows(a: NDArray[np.float64] | None) -> int:
    return 1 if a is None or a.ndim == 1 else a.shape[0]


def _fixed_length_and_substeps(cranes: tuple[Crane2D, ...], hoists: tuple[Hoist | None, ...],
                               n_cmd: int, fs: float, options: dict[str, Any]
                               ) -> tuple[float, int | None]:
    """The duration and substeps simulate_crane_batch would choose for the whole batch."""
    from inputshaping.crane.batch import rk4_substeps

    ropes = np.array([c.rope_length for c in cranes])
    start = np.array([math.nan if h is None else h.start_length for h in hoists])
    end = np.array([math.nan if h is None else h.end_length for h in hoists])
    l0, l1 = np.where(np.isnan(start), ropes, start), np.where(np.isnan(end), ropes, end)
    # the model's own periods and fastest swing, as simulate_crane_batch takes them
    dyn = type(cranes[0].dynamics()).stack(list(cranes))
    duration = options["duration"]
    if duration is not None:
        duration = check.positive("duration", duration)
    else:
        period = float(np.max(dyn.swing_period(np.maximum(l0, l1))))
        n = simulation_samples(None, n_cmd, fs, period)
        duration = (n - 1) / fs  # simulation_samples gives n back for this duration
    substeps = options["substeps"]
    if substeps is None:
        w_fast = float(np.max(dyn.fastest_swing(np.minimum(l0, l1))))
        if options["drive"] == "force":
            masses = np.stack([c.drive_masses for c in cranes], axis=-1)
            kpa, kda = servo_gains(masses, options["kp"], options["kd"],
                                   options["servo_frequency"], options["servo_damping"])
            w_fast = max(w_fast, servo_root(masses, kpa, kda))
        substeps = rk4_substeps(w_fast, fs)
    return duration, substeps


def simulate_chunked(cranes: Crane2D | Sequence[Crane2D], velocity_x: Any, velocity_y: Any,
                     fs: float, options: dict[str, Any], *, executor: Any = None,
                     chunk: int | None = None, workers: int | None = None
                     ) -> CraneBatchResponse:
    """:func:`simulate_crane_batch` by chunks of scenarios, over an executor.

    Parameters
    ----------
    cranes, velocity_x, velocity_y, fs
        As in :func:`simulate_crane_batch`.
    options : dict
        Its keyword options by name (``model``, ``drive``, ``rope``, ``duration``,
        ``substeps``, ``initial_swing``, ``kp``, ``kd``, ``servo_frequency``,
        ``servo_damping``, ``settle_tolerance``).
    executor : Executor or distributed.Client, optional
        Where the chunks run (see :func:`~inputshaping.study.map_chunks`).
    chunk : int, optional
        Scenarios per chunk, >= 1; default ``min(512, ceil(B / 16))``.
    workers : int, optional
        A local process pool of this many processes (not with `executor`).

    Returns
    -------
    CraneBatchResponse
        The same, bit for bit, as the serial call.
    """
    fs = check.positive("fs", fs)
    crane_list = (cranes,) if isinstance(cranes, Crane2D) else tuple(cranes)
    if not crane_list or not all(isinstance(c, Crane2D) for c in crane_list):
        raise check.ParameterError("cranes must be a Crane2D or a non-empty sequence of them")
    vx = velocity_array("velocity_x", velocity_x, batch=True)
    vy = None if velocity_y is None else velocity_array("velocity_y", velocity_y, batch=True)
    rope = options["rope"]
    single_rope = rope is None or isinstance(rope, Hoist) or not isinstance(rope, Sequence)
    hoists = (rope,) if single_rope else tuple(rope)
    if not all(h is None or isinstance(h, Hoist) for h in hoists):
        raise check.ParameterError("rope must be a Hoist or a sequence of Hoist objects or "
                                   "None (the batch integrates hoists only)")
    th0 = check.finite_array("initial_swing", options["initial_swing"])
    sizes = {len(crane_list), len(hoists), _rows(vx), _rows(vy),
             th0.shape[0] if th0.ndim == 2 else 1}
    if len(sizes - {1}) > 1:
        raise check.ParameterError(f"cranes, rope, commands and initial_swing disagree on the "
                                   f"number of scenarios: {sorted(sizes - {1})}")
    bsz = max(sizes)
    n_cmd = max(vx.shape[-1], 0 if vy is None else vy.shape[-1]) + 1
    duration, substeps = _fixed_length_and_substeps(crane_list, hoists, n_cmd, fs, options)
    per = (min(_DEFAULT_CHUNK, -(-bsz // _DEFAULT_TASKS)) if chunk is None
           else check.integer("chunk", chunk, 1))
    samples = math.floor(duration * fs + 1e-9) + 1
    # one chunk holds (chunk, 8, samples) float64 states: bound it before any worker runs
    check.sample_count(min(per, bsz) * 8 * samples, f"one chunk ({per} scenarios)")
    fixed = {**options, "duration": duration, "substeps": substeps}

    def cut(a: Any, n: int, lo: int, hi: int) -> Any:
        return a[lo:hi] if n == bsz > 1 else a

    def args(lo: int, hi: int) -> tuple[Any, ...]:
        part = {**fixed, "rope": cut(hoists, len(hoists), lo, hi) if not single_rope else rope,
                "initial_swing": cut(th0, th0.shape[0] if th0.ndim == 2 else 1, lo, hi)}
        return ((portable(cut(crane_list, len(crane_list), lo, hi)), cut(vx, _rows(vx), lo, hi),
                 None if vy is None else cut(vy, _rows(vy), lo, hi)), fs, part)

    parts = map_chunks(_chunk, bsz, chunk=min(per, bsz), args=args, executor=executor,
                       workers=workers)
    return CraneBatchResponse.concatenate([unwrap(p) for p in parts])


def _chunk(start: int, stop: int, inputs: tuple[Any, Any, Any], fs: float,
           options: dict[str, Any]) -> Any:
    """The scenarios ``start .. stop - 1``: one task.

    `inputs`, the cranes and the X and Y commands, hold just these scenarios.
    """
    from inputshaping.crane.batch import simulate_crane_batch

    cranes, vx, vy = inputs
    return portable(simulate_crane_batch(unwrap(cranes), vx, vy, fs, **options))
