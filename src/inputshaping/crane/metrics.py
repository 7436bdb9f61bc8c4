"""Swing and settling metrics of simulated crane moves (one run or a batch, one pass).

Per move: when the command ends, the largest swing during and after it, the free swing left
once the trolley has stopped, how far the payload passes the target, and when the trolley and the
payload settle within a radius of the target (the rule of
:func:`inputshaping.response.time_to_settle`, held for a swing period).

Two residual swings, because "after the command" is not "after the trolley stops" for a filter
with a long tail. ``residual_swing_*`` is the largest swing after `command_end` (the command's
speed below 0.1 % of its peak): an IIR-shaped command still moves the trolley then, so it
includes the swing that tail excites (Noh & Park's Chebyshev II, 1.2 m move at 0.4 m/s and
0.5 m/s^2, 1.0 m rope: 1.0e-4 rad after the command's end, 4.3e-5 rad of free swing).
``free_swing_*`` is the largest swing over the last swing period simulated: the free pendulum
swing once the trolley is at rest, provided the run goes on long enough after the
command for its tail to die out (the default duration adds a swing tail; pass a longer
``duration=`` for slow filters and compare).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping.response import settled_from

__all__ = ["last_moving", "period_samples", "swing_metrics"]

# the command has ended once its speed stays below this fraction of its peak
END_FRACTION = 1e-3
_CHUNK = 128  # samples per block of the metrics pass at most (the blocks stay in cache)
# glibc adapts its mmap threshold to the program unless one of these is set; then every
# temporary of 128 KiB or more is fresh pages and freed memory goes back at once. Dask's nanny
# sets MALLOC_TRIM_THRESHOLD_ for its workers: there, 128-sample blocks of a 256-scenario
# batch faulted ~50 MB per call (2.5x the CPU time of the whole simulation), so the blocks keep
# every temporary small. Elsewhere the longer blocks are 7-10 % faster.
_FIXED_MALLOC = any(os.environ.get(f"MALLOC_{name}_") for name in (
    "TRIM_THRESHOLD", "TOP_PAD", "MMAP_THRESHOLD", "MMAP_MAX")) or any(
    name in os.environ.get("GLIBC_TUNABLES", "")
    for name in ("trim_threshold", "top_pad", "mmap_threshold", "mmap_max"))
# bytes of one (samples, angles, batch) temporary at most, with _FIXED_MALLOC: under Dask's
# trim threshold too (120 KiB blocks: 30 % more faults)
_BLOCK_BYTES = 65_536


def last_moving(speed: NDArray[np.float64]) -> NDArray[np.int64]:
    """Index of the last sample of each row ``(B, n)`` above 0.1 % of the row's peak (or 0).

    Parameters
    ----------
    speed : numpy.ndarray
        ``(B, n)`` command speeds.

    Returns
    -------
    numpy.ndarray
        ``(B,)`` indices.
    """
    moving = speed > END_FRACTION * speed.max(axis=-1, keepdims=True)
    return np.maximum((np.arange(1, speed.shape[-1] + 1) * moving).max(axis=-1) - 1, 0)


def period_samples(period: Any, fs: float) -> Any:
    """Samples in one swing `period` (s; ``crane.swing_period(length)``), rounded up.

    Parameters
    ----------
    period : float or numpy.ndarray
        Swing periods in s.
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    numpy.ndarray
        Integer sample counts.
    """
    return np.ceil(np.asarray(period) * fs).astype(np.int64)


def swing_metrics(t: NDArray[np.float64], last: NDArray[np.int64],
                  states: NDArray[np.float64], *, rope: NDArray[np.float64],
                  target: NDArray[np.float64], tol: float, hold: NDArray[np.int64],
                  payload: Callable[..., NDArray[np.float64]], n_angles: int = 2
                  ) -> dict[str, NDArray[np.float64]]:
    """Swing and settling metrics of time-major states ``(n, S, B)`` and rope ``(n, B)``.

    Parameters
    ----------
    t : numpy.ndarray
        ``(n,)`` sample times in s.
    last : numpy.ndarray
        ``(B,)`` last sample of each move (see :func:`last_moving`).
    states : numpy.ndarray
        ``(n, 4 + 2 n_angles, B)``: ``x, y``, the angles, ``x', y'``, their rates.
    rope : numpy.ndarray
        ``(n, B)`` rope lengths in m.
    target : numpy.ndarray
        ``(B, 2)`` commanded final trolley positions in m.
    tol : float
        Settling radius in m.
    hold : numpy.ndarray
        ``(B,)`` samples a settled move must stay inside (a swing period), so a payload
        passing the target at the end does not count.
    payload : callable
        ``payload(trolley, angles, rope) -> (px, py)``: the model's payload seen from above
        (:meth:`Crane2D.payload_horizontal`).
    n_angles : int, optional
        Angles in the state: 2 (:class:`Crane2D`) or 4 (the double pendulum: cable, then
        rigging).

    Returns
    -------
    dict of numpy.ndarray
        ``(B,)`` arrays: ``command_end``, ``max_swing_x``, ``max_swing_y``,
        ``residual_swing_x``, ``residual_swing_y``, ``free_swing_x``, ``free_swing_y`` (the
        first pair of angles: the rope, or the cable of the double pendulum),
        ``payload_overshoot``, ``finish_time``, ``settle_time``; with 4 angles also
        ``max_payload_swing_x``, ``max_payload_swing_y``,
        ``residual_payload_swing_x``, ``residual_payload_swing_y`` (the rigging's).
    """
    n, _, bsz = states.shape
    k = n_angles
    max_during, residual, free = np.zeros((k, bsz)), np.zeros((k, bsz)), np.zeros((k, bsz))
    overshoot = np.zeros(bsz)
    # index after the last sample outside the radius (0: never outside), found block by block
    out_trolley, out_payload = np.zeros(bsz, dtype=np.int64), np.zeros(bsz, dtype=np.int64)
    dist = np.hypot(target[:, 0], target[:, 1])
    ux, uy = target[:, 0] / np.where(dist > 0, dist, 1.0), target[:, 1] / np.where(dist > 0,
                                                                                 dist, 1.0)
    tol2 = tol * tol  # squared distances against tol^2: no square root per sample
    block = max(8, min(_CHUNK, _BLOCK_BYTES // (8 * k * bsz))) if _FIXED_MALLOC else _CHUNK
    for c0 in range(0, n, block):
        blk = states[c0:c0 + block]
        index = np.arange(c0 + 1, c0 + blk.shape[0] + 1)[:, None]
        during = (index <= last + 1)[:, None, :]
        abs_th = np.abs(blk[:, 2:2 + k])
        # |angle| >= 0, so masking by multiplication leaves the maxima unchanged (and is fast)
        np.maximum(max_during, (abs_th * during).max(axis=0), out=max_during)
        np.maximum(residual, (abs_th * ~during).max(axis=0), out=residual)
        np.maximum(free, (abs_th * (index > n - hold)[:, None, :]).max(axis=0), out=free)
        px, py = payload(blk[:, 0:2], blk[:, 2:2 + k], rope[c0:c0 + block])
        dx, dy = px - target[:, 0], py - target[:, 1]
        np.maximum(overshoot, (dx * ux + dy * uy).max(axis=0), out=overshoot)
        np.maximum(out_payload, (index * (dx * dx + dy * dy > tol2)).max(axis=0), out=out_payload)
        ex, ey = blk[:, 0] - target[:, 0], blk[:, 1] - target[:, 1]
        np.maximum(out_trolley, (index * (ex * ex + ey * ey > tol2)).max(axis=0), out=out_trolley)
    out = {"command_end": t[last], "max_swing_x": max_during[0], "max_swing_y": max_during[1],
           "residual_swing_x": residual[0], "residual_swing_y": residual[1],
           "free_swing_x": free[0], "free_swing_y": free[1],
           "payload_overshoot": overshoot,
           "finish_time": settled_from(t, out_trolley, hold=hold),
           "settle_time": settled_from(t, out_payload, hold=hold)}
    if k == 4:
        out.update(max_payload_swing_x=max_during[2], max_payload_swing_y=max_during[3],
                   residual_payload_swing_x=residual[2], residual_payload_swing_y=residual[3])
    return out
