"""Many crane moves at once: a vectorized fixed-step RK4, compiled for the kinematic drive.

All scenarios share one time grid. The kinematic drive (the trolley follows its command)
integrates only the swing, in a lean form of the equations (divided by the rope length, the
sines and cosines carried as states) that runs in C when the extension is built
(``_kernels/crane_rk4.c``) and in numpy otherwise, with the same arithmetic. The force drive
integrates the model's :class:`~inputshaping.crane.model.CraneDynamics` on ``(B,)`` arrays; the
nonlinear model of the force drive and of the double pendulum (kinematic drive) runs in C too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.commands import move_position
from inputshaping.crane.double import DoublePendulumCrane, DoublePendulumDynamics
from inputshaping.crane.inputs import (
    check_options,
    initial_angles,
    servo_gains,
    servo_root,
    simulation_samples,
    velocity_array,
)
from inputshaping.crane.metrics import last_moving, period_samples, swing_metrics
from inputshaping.crane.model import Crane2D, CraneDynamics
from inputshaping.crane.results import CraneBatchResponse
from inputshaping.crane.ropes import Hoist, quintic

__all__ = ["BatchInputs", "batch_inputs", "compiled_kernel", "full_rhs", "full_rk4",
           "kinematic_compiled", "kinematic_rk4", "rk4_substeps", "simulate_crane_batch",
           "swing_rhs"]

# largest phase advance w * h per step of the batch RK4 (error ~ (w h)^4 per radian of swing)
_RK4_PHASE = 0.06


def rk4_substeps(fastest: float, fs: float) -> int:
    """RK4 steps per sample so the fastest motion advances < 0.06 rad of phase per step.

    The default of :func:`simulate_crane_batch` (within ~1e-6 rad of solve_ivp); studies that
    split one run into chunks use it over the whole plant range so every chunk steps alike.

    Parameters
    ----------
    fastest : float
        Fastest angular frequency of the run in rad/s (shortest rope, or the servo's root).
    fs : float
        Sampling rate in Hz.

    Returns
    -------
    int
        At least 1.

    Examples
    --------
    >>> rk4_substeps(2 * math.pi * 0.56, 100.0)
    1
    """
    return max(1, math.ceil(check.positive("fastest", fastest)
                            / (check.positive("fs", fs) * _RK4_PHASE)))


def swing_rhs(y: NDArray[np.float64], acc_over_l: tuple[Any, Any], g_over_l: Any,
              dl_over_l: Any, *, linear: bool) -> NDArray[np.float64]:
    """Derivative of the batch swing state (see :func:`kinematic_rk4`).

    Parameters
    ----------
    y : numpy.ndarray
        ``(thx, thy, thx', thy')`` (linear) or ``(thx, thy, thx', thy', sx, sy, cx, cy)``
        (nonlinear), each row ``(B,)``.
    acc_over_l : tuple
        Trolley accelerations ``(x'', y'')`` divided by ``l``.
    g_over_l : float or numpy.ndarray
        Gravity divided by ``l``.
    dl_over_l : numpy.ndarray or None
        ``l' / l``, or None for a constant rope.
    linear : bool
        The linearized equations.

    Returns
    -------
    numpy.ndarray
        The derivative, the shape of `y`.
    """
    axs, ays = acc_over_l
    gl = g_over_l
    k = np.empty_like(y)
    k[0:2] = y[2:4]
    if linear:
        k[2] = -(axs + gl * y[0])
        k[3] = -(ays + gl * y[1])
    else:
        sx, sy, cx, cy = y[4], y[5], y[6], y[7]
        wx = y[2]
        a = sy * wx
        k[2] = (2.0 * a * y[3] - cx * axs - gl * sx) / cy
        k[3] = sy * (sx * axs - gl * cx - cy * wx * wx) - cy * ays
        np.multiply(y[6:8], y[2:4], out=k[4:6])
        np.multiply(y[4:6], y[2:4], out=k[6:8])
        np.negative(k[6:8], out=k[6:8])
    if dl_over_l is not None:
        k[2:4] -= 2.0 * dl_over_l * y[2:4]
    return k


@functools.cache
def compiled_kernel() -> Any:
    """The extension holding the compiled crane kernel, or None (then numpy runs it).

    Returns
    -------
    module or None
        ``inputshaping._ishape_c`` when it is built with ``crane_rk4_kinematic``.
    """
    from inputshaping.stream import binding

    module = binding.load()[0]
    return module if module is not None and hasattr(module.lib, "crane_rk4_kinematic") else None


def kinematic_rk4(out: NDArray[np.float64], acc: NDArray[np.float64], fs: float, *,
                   substeps: int, g: Any, length: NDArray[np.float64],
                   hoist: tuple[NDArray[np.float64], ...] | None, model: str) -> None:
    """RK4 of the swing under a piecewise-constant trolley acceleration, in place.

    `out` is the time-major state ``(n, 8, B)`` with the swing of row 0 set; `acc` is
    ``(n - 1, 2, B)``. The equations of :func:`_swing` divided through by ``l``::

        thx'' = (2 sy thx' thy' - cx x''/l - (g/l) sx) / cy - 2 (l'/l) thx'
        thy'' = sy (sx x''/l - (g/l) cx - cy thx'^2) - cy y''/l - 2 (l'/l) thy'

    For the nonlinear model the sines and cosines are integrated with the angles
    (``(sin th)' = cos(th) th'``, ``(cos th)' = -sin(th) th'``) instead of evaluated at every
    stage: the same solution, without the trigonometric functions that would dominate the
    cost. This is the numpy reference (and the fallback without the C extension) of
    :func:`kinematic_compiled`; here the array operations are the cost.

    Parameters
    ----------
    out : numpy.ndarray
        ``(n, 8, B)`` states, filled in place.
    acc : numpy.ndarray
        ``(n - 1, 2, B)`` trolley accelerations per sample interval.
    fs : float
        Sampling rate in Hz.
    substeps : int
        RK4 steps per sample interval.
    g : float or numpy.ndarray
        Gravity per scenario.
    length : numpy.ndarray
        ``(B,)`` constant rope lengths (without hoisting).
    hoist : tuple of numpy.ndarray or None
        ``(l0, l1, start, duration)`` rows of the quintic hoists, or None.
    model : {"nonlinear", "linear"}
        The equations.
    """
    n = acc.shape[0] + 1
    h = 1.0 / (fs * substeps)
    half, sixth = 0.5 * h, h / 6.0
    linear = model == "linear"
    th0 = out[0, 2:4]
    y = np.concatenate([th0, out[0, 6:8]] if linear else
                       [th0, out[0, 6:8], np.sin(th0), np.cos(th0)])

    def f(y: NDArray[np.float64], axs: Any, ays: Any, gl: Any, dlr: Any) -> Any:
        return swing_rhs(y, (axs, ays), gl, dlr, linear=linear)

    def scaled(t: float, k: int) -> tuple[Any, Any, Any, Any]:
        rope, dl, _ = quintic(t, *hoist)
        inv = 1.0 / rope
        return acc[k, 0] * inv, acc[k, 1] * inv, g * inv, dl * inv

    if hoist is None:
        inv_l = 1.0 / length
        acc_s, gl = acc * inv_l, g * inv_l
    for k in range(n - 1):
        for j in range(substeps):
            if hoist is None:
                ax, ay = acc_s[k]
                k1 = f(y, ax, ay, gl, None)
                k2 = f(y + half * k1, ax, ay, gl, None)
                k3 = f(y + half * k2, ax, ay, gl, None)
                k4 = f(y + h * k3, ax, ay, gl, None)
            else:
                t = (k + j / substeps) / fs
                k1 = f(y, *scaled(t, k))
                mid = scaled(t + half, k)
                k2 = f(y + half * k1, *mid)
                k3 = f(y + half * k2, *mid)
                k4 = f(y + h * k3, *scaled(t + h, k))
            y = y + sixth * (k1 + 2.0 * (k2 + k3) + k4)
        out[k + 1, 2:4] = y[0:2]
        out[k + 1, 6:8] = y[2:4]


def kinematic_compiled(ext: Any, out: NDArray[np.float64], vrows: NDArray[np.float64],
                        th0: NDArray[np.float64], fs: float, *, substeps: int, g: Any,
                        rope: NDArray[np.float64], hoisting: bool, model: str) -> None:
    """Fill the time-major states ``(n, 8, B)`` of the kinematic drive in C.

    `vrows` ``(2, B, n)`` are the velocity commands, `th0` ``(2, B)`` the initial angles,
    `rope` ``(4, B)`` the rows l0, l1, start time and duration of the hoists. The kernel
    (``_kernels/crane_rk4.c``) does what the numpy path of :func:`simulate_crane_batch` does
    (trapezoidal trolley position, then :func:`kinematic_rk4`) with the same operations in
    the same order, scenario by scenario in blocks: the same numbers without the array
    overhead and the large temporaries.

    Parameters
    ----------
    ext : module
        The extension (:func:`compiled_kernel`).
    out : numpy.ndarray
        ``(n, 8, B)`` states, filled.
    vrows, th0 : numpy.ndarray
        Commands and initial angles (above).
    fs : float
        Sampling rate in Hz.
    substeps : int
        RK4 steps per sample interval.
    g : float or numpy.ndarray
        Gravity per scenario.
    rope : numpy.ndarray
        ``(4, B)`` hoist rows (above).
    hoisting : bool
        Whether any rope length changes.
    model : {"nonlinear", "linear"}
        The equations.
    """
    n, _, bsz = out.shape
    linear = model == "linear"
    y0 = np.concatenate([th0, np.zeros((2, bsz))] if linear else
                        [th0, np.zeros((2, bsz)), np.sin(th0), np.cos(th0)])
    buf = functools.partial(ext.ffi.from_buffer, "double[]")
    arrays = [np.ascontiguousarray(a, dtype=np.float64)
              for a in (vrows, y0, np.broadcast_to(g, (bsz,)), rope)]
    ext.lib.crane_rk4_kinematic(buf(out, require_writable=True), buf(arrays[0]),
                                buf(arrays[1]), n, bsz, fs, substeps, int(linear),
                                int(hoisting), buf(arrays[2]), buf(arrays[3]))


def double_compiled(ext: Any, out: NDArray[np.float64], acc: NDArray[np.float64], fs: float,
                    *, substeps: int, dyn: Any, rope: NDArray[np.float64],
                    hoisting: bool) -> None:
    """Fill the swing rows of the double pendulum's states ``(n, 12, B)`` in C.

    What :func:`full_rk4` does for :class:`~inputshaping.crane.double.DoublePendulumDynamics`
    under the kinematic drive and the nonlinear model, with the same operations in the same
    order except the 4 x 4 solve (``_kernels/crane_rk4.c``: elimination with partial pivoting,
    numpy's is LAPACK's LU); the states agree to rounding (tests/test_crane_double.py).

    Parameters
    ----------
    ext : module
        The extension (:func:`compiled_kernel`).
    out : numpy.ndarray
        ``(n, 12, B)`` states: row 0 and the trolley rows set, the swing rows filled.
    acc : numpy.ndarray
        ``(n - 1, 2, B)`` trolley accelerations of the sample intervals.
    fs : float
        Sampling rate in Hz.
    substeps : int
        RK4 steps per sample interval.
    dyn : DoublePendulumDynamics
        The cranes' equations (their masses, rigging lengths and gravity).
    rope : numpy.ndarray
        ``(4, B)`` hoist rows l0, l1, start time and duration.
    hoisting : bool
        Whether any rope length changes.
    """
    n, _, bsz = out.shape
    par = np.array([np.broadcast_to(v, (bsz,)) for v in (dyn.hook_mass, dyn.payload_mass,
                                                          dyn.rigging_length, dyn.gravity)])
    buf = functools.partial(ext.ffi.from_buffer, "double[]")
    arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (acc, par, rope)]
    ext.lib.crane_rk4_double(buf(out, require_writable=True), buf(arrays[0]), n, bsz, fs,
                             substeps, int(hoisting), buf(arrays[1]), buf(arrays[2]))


def force_compiled(ext: Any, out: NDArray[np.float64], command: tuple[Any, ...], fs: float,
                   *, substeps: int, dyn: Any, gains: tuple[Any, Any],
                   rope: NDArray[np.float64], hoisting: bool) -> None:
    """Fill the states ``(n, 8, B)`` of the single pendulum under the servo drive in C.

    What :func:`full_rk4` does for :class:`~inputshaping.crane.model.CraneDynamics` under the
    force drive and the nonlinear model, with the same operations in the same order
    (``_kernels/crane_rk4.c``; tests/test_crane.py compares the two).

    Parameters
    ----------
    ext : module
        The extension (:func:`compiled_kernel`).
    out : numpy.ndarray
        ``(n, 8, B)`` states, row 0 set.
    command : tuple of numpy.ndarray
        ``(position, velocity, acceleration)``, ``(n, 2, B)`` each (acceleration
        ``(n - 1, 2, B)``).
    fs : float
        Sampling rate in Hz.
    substeps : int
        RK4 steps per sample interval.
    dyn : CraneDynamics
        The cranes' equations (their masses and gravity).
    gains : tuple
        ``(kp, kd)`` rows of the servo, per axis.
    rope : numpy.ndarray
        ``(4, B)`` hoist rows l0, l1, start time and duration.
    hoisting : bool
        Whether any rope length changes.
    """
    n, _, bsz = out.shape
    kpa, kda = gains
    rows = [np.broadcast_to(v, (bsz,)) for v in (
        dyn.trolley_mass_x, dyn.trolley_mass_y, dyn.payload_mass, dyn.gravity,
        kpa[0], kpa[1], kda[0], kda[1])]
    buf = functools.partial(ext.ffi.from_buffer, "double[]")
    arrays = [np.ascontiguousarray(a, dtype=np.float64)
              for a in (*command, np.array(rows[:4]), np.array(rows[4:]), rope)]
    ext.lib.crane_rk4_force(buf(out, require_writable=True), *(buf(a) for a in arrays[:3]), n,
                            bsz, fs, substeps, int(hoisting), *(buf(a) for a in arrays[3:]))


@dataclass(frozen=True)
class BatchInputs:
    """The checked scenarios of a batch: one crane, hoist and swing per scenario.

    Made by :func:`batch_inputs`; :func:`simulate_crane_batch` and the chunked batches of
    :mod:`inputshaping.crane.chunked` size their runs from it alike.

    Attributes
    ----------
    cranes : tuple
        ``size`` cranes, all :class:`Crane2D` or all :class:`DoublePendulumCrane`.
    hoists : tuple
        ``size`` hoists (:class:`Hoist`) or None (the crane's constant rope).
    velocity_x, velocity_y : numpy.ndarray
        The commands: ``(n,)`` (shared) or ``(size, n)``; `velocity_y` may be None.
    initial_swing : numpy.ndarray
        ``(n_angles,)`` or ``(size, n_angles)`` in rad.
    size : int
        Scenarios.
    """

    cranes: tuple[Crane2D, ...] | tuple[DoublePendulumCrane, ...]
    hoists: tuple[Hoist | None, ...]
    velocity_x: NDArray[np.float64]
    velocity_y: NDArray[np.float64] | None
    initial_swing: NDArray[np.float64]
    size: int

    @property
    def lean(self) -> bool:
        """Whether the single pendulum's lean swing integrator (and C kernel) applies."""
        return isinstance(self.cranes[0], Crane2D)

    @property
    def n_angles(self) -> int:
        """Swing angles of the model: 2, or 4 for the double pendulum."""
        return self.cranes[0].n_angles

    @property
    def n_command(self) -> int:
        """Samples of the longest command, with the zero that stops the trolley."""
        vy = self.velocity_y
        return max(self.velocity_x.shape[-1], 0 if vy is None else vy.shape[-1]) + 1

    def dynamics(self) -> CraneDynamics | DoublePendulumDynamics:
        """The cranes' equations on ``(size,)`` arrays."""
        kind = CraneDynamics if self.lean else DoublePendulumDynamics
        return kind.stack(self.cranes)

    def ropes(self) -> tuple[NDArray[np.float64], ...]:
        """Rows ``(l0, l1, start, duration)`` of the hoists (a constant rope: l0 = l1)."""
        pairs = tuple(zip(self.cranes, self.hoists, strict=True))
        return (np.array([c.rope_length if h is None else h.start_length for c, h in pairs]),
                np.array([c.rope_length if h is None else h.end_length for c, h in pairs]),
                np.array([0.0 if h is None else h.start_time for h in self.hoists]),
                np.array([1.0 if h is None else h.duration for h in self.hoists]))

    def drive_masses(self) -> NDArray[np.float64]:
        """``(2, size)`` masses the servo drives in X and Y."""
        return np.stack([c.drive_masses for c in self.cranes], axis=-1)

    def periods(self, dyn: Any, ropes: tuple[NDArray[np.float64], ...]) -> NDArray[np.float64]:
        """``(size,)`` slowest swing periods (the longest rope of each scenario) in s."""
        return np.broadcast_to(dyn.swing_period(np.maximum(ropes[0], ropes[1])), (self.size,))

    def substeps(self, dyn: Any, ropes: tuple[NDArray[np.float64], ...], fs: float,
                 servo: tuple[Any, Any, Any] | None) -> int:
        """:func:`rk4_substeps` for the fastest motion of the batch.

        `servo` is ``(masses, kp, kd)`` for the force drive (its fastest root counts too),
        None for the kinematic drive.
        """
        w_fast = float(np.max(dyn.fastest_swing(np.minimum(ropes[0], ropes[1]))))
        if servo is not None:
            w_fast = max(w_fast, servo_root(*servo))
        return rk4_substeps(w_fast, fs)


def batch_inputs(cranes: Any, velocity_x: Any, velocity_y: Any, rope: Any,
                 initial_swing: ArrayLike) -> BatchInputs:
    """The scenarios of a batch checked and broadcast (see :func:`simulate_crane_batch`).

    Parameters
    ----------
    cranes, velocity_x, velocity_y, rope, initial_swing
        As in :func:`simulate_crane_batch`.

    Returns
    -------
    BatchInputs
        One crane, hoist and command row (or a shared command) per scenario.

    Raises
    ------
    ParameterError
        For a bad value, or inputs that disagree on the number of scenarios.
    """
    vx = velocity_array("velocity_x", velocity_x, batch=True)
    vy = None if velocity_y is None else velocity_array("velocity_y", velocity_y, batch=True)
    rows_x = vx.shape[0] if vx.ndim == 2 else 1
    rows_y = vy.shape[0] if vy is not None and vy.ndim == 2 else 1
    if 1 not in (rows_x, rows_y) and rows_x != rows_y:
        raise check.ParameterError(f"velocity_x and velocity_y must hold the same number of "
                                   f"scenarios, got {rows_x} and {rows_y}")
    if isinstance(cranes, Crane2D | DoublePendulumCrane):
        crane_list = (cranes,)
    else:
        crane_list = tuple(cranes) if isinstance(cranes, Sequence) else ()
        if not crane_list or not (all(isinstance(c, Crane2D) for c in crane_list) or all(
                isinstance(c, DoublePendulumCrane) for c in crane_list)):
            raise check.ParameterError("cranes must be a Crane2D, a DoublePendulumCrane or a "
                                       "non-empty sequence of one of them")
    hoist_list: tuple[Hoist | None, ...]
    if rope is None or isinstance(rope, Hoist):
        hoist_list = (rope,)
    else:
        hoist_list = tuple(rope) if isinstance(rope, Sequence) else (rope,)
        if not all(h is None or isinstance(h, Hoist) for h in hoist_list):
            raise check.ParameterError("rope must be a Hoist or a sequence of Hoist objects or "
                                       "None (the batch integrates hoists only)")
    sizes = {len(crane_list), len(hoist_list), max(rows_x, rows_y)} - {1}
    if len(sizes) > 1:
        raise check.ParameterError(f"cranes, rope and commands disagree on the number of "
                                   f"scenarios: {sorted(sizes)}")
    bsz = sizes.pop() if sizes else 1
    th0 = initial_angles(initial_swing, crane_list[0].n_angles)
    if th0.ndim == 2 and th0.shape[0] != bsz:
        raise check.ParameterError(f"initial_swing must hold one row per scenario ({bsz}), "
                                   f"got {th0.shape[0]}")
    return BatchInputs(crane_list * bsz if len(crane_list) == 1 else crane_list,
                       hoist_list * bsz if len(hoist_list) == 1 else hoist_list,
                       vx, vy, th0, bsz)


def full_rhs(tt: float, s: NDArray[np.float64], k: int, *, fs: float,
             command: tuple[Any, ...], dyn: Any, rope: tuple[Any, ...], model: str, drive: str,
             gains: tuple[Any, Any], n_angles: int) -> NDArray[np.float64]:
    """Right-hand side of the model's full equations on the batch state (see full_rk4).

    Parameters
    ----------
    tt : float
        Time in s, inside sample interval `k`.
    s : numpy.ndarray
        ``(4 + 2 n_angles, B)`` state ``(x, y, angles..., x', y', rates...)``.
    k : int
        Sample interval.
    fs : float
        Sampling rate in Hz.
    command : tuple of numpy.ndarray
        ``(position, velocity, acceleration)`` commands, ``(n, 2, B)`` each (acceleration
        ``(n - 1, 2, B)``).
    dyn : CraneDynamics or DoublePendulumDynamics
        The equations.
    rope : tuple of numpy.ndarray
        ``(l0, l1, start, duration)`` rows of the quintic hoists, or ``(l0,)`` for constant
        ropes.
    model : {"nonlinear", "linear"}
        The equations.
    drive : {"kinematic", "force"}
        The trolley follows its command, or a servo force drives it.
    gains : tuple
        ``(kp, kd)`` rows of the servo (force drive).
    n_angles : int
        Swing angles (2 or 4).

    Returns
    -------
    numpy.ndarray
        The derivative, the shape of `s`.
    """
    na = n_angles
    r = (rope[0], 0.0, 0.0) if len(rope) == 1 else quintic(tt, *rope)
    swing = (*s[2:2 + na], *s[4 + na:])
    pos, v, acc = command
    if drive == "force":
        kpa, kda = gains
        tau = tt - k / fs
        xc = pos[k] + v[k] * tau + 0.5 * acc[k] * tau * tau
        vc = v[k] + acc[k] * tau
        fx = kpa[0] * (xc[0] - s[0]) + kda[0] * (vc[0] - s[2 + na])
        fy = kpa[1] * (xc[1] - s[1]) + kda[1] * (vc[1] - s[3 + na])
        ax, ay = dyn.trolley_acceleration(model, swing, (fx, fy), r)
    else:
        ax, ay = acc[k]
    return np.stack([*s[2 + na:], ax, ay, *dyn.swing_acceleration(model, swing, (ax, ay), r)])


def full_rk4(out: NDArray[np.float64], command: tuple[Any, ...], fs: float, *, substeps: int,
             dyn: Any, rope: tuple[Any, ...], model: str, drive: str,
             gains: tuple[Any, Any], n_angles: int) -> None:
    """RK4 of the full equations (the servo drive, or the double pendulum), in place.

    `out` is the time-major state ``(n, 4 + 2 n_angles, B)`` with row 0 set; with the
    kinematic drive the trolley follows its command exactly after every sample. The other
    arguments are those of :func:`full_rhs`.

    Parameters
    ----------
    out : numpy.ndarray
        ``(n, 4 + 2 n_angles, B)`` states, filled in place.
    command : tuple of numpy.ndarray
        ``(position, velocity, acceleration)`` (copies: `out` gets the states).
    fs : float
        Sampling rate in Hz.
    substeps : int
        RK4 steps per sample interval.
    dyn, rope, model, drive, gains, n_angles
        As in :func:`full_rhs`.
    """
    na, n = n_angles, out.shape[0]
    h = 1.0 / (fs * substeps)
    pos, v = command[0], command[1]

    def f(tt: float, s: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        return full_rhs(tt, s, k, fs=fs, command=command, dyn=dyn, rope=rope, model=model,
                        drive=drive, gains=gains, n_angles=na)

    s = out[0].copy()
    for k in range(n - 1):
        t0 = k / fs
        for j in range(substeps):
            tt = t0 + j * h
            k1 = f(tt, s, k)
            k2 = f(tt + 0.5 * h, s + 0.5 * h * k1, k)
            k3 = f(tt + 0.5 * h, s + 0.5 * h * k2, k)
            k4 = f(tt + h, s + h * k3, k)
            s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        if drive == "kinematic":  # the trolley follows its command exactly
            s[0:2], s[2 + na:4 + na] = pos[k + 1], v[k + 1]
        out[k + 1] = s


def _command_rows(inp: BatchInputs, n: int) -> NDArray[np.float64]:
    """The commands in rows ``(axis, scenario, time)``, ``n`` samples (zero-padded)."""
    # the sums over time run on contiguous memory
    vrows = np.zeros((2, inp.size, n))
    for axis, cmd_rows in enumerate((inp.velocity_x, inp.velocity_y)):
        if cmd_rows is not None:
            rows = np.atleast_2d(cmd_rows)[:, :n]
            vrows[axis, :, :rows.shape[1]] = rows
    return vrows


def _integrate(inp: BatchInputs, vrows: NDArray[np.float64], fs: float, *, substeps: int,
               dyn: Any, ropes: tuple[NDArray[np.float64], ...], model: str, drive: str,
               gains: tuple[Any, Any]) -> tuple[NDArray[np.float64], ...]:
    """The states ``(n, 4 + 2 n_angles, B)``, the target positions and the commands.

    The path: the C kernel (kinematic drive of the single pendulum, when built), its numpy
    twin :func:`kinematic_rk4`, the double pendulum's C kernel (:func:`double_compiled`:
    kinematic drive, nonlinear model), the force drive's (:func:`force_compiled`: single
    pendulum, nonlinear model), or :func:`full_rk4` (the others). Returns
    ``(out, target, position, velocity)``; the commands are None on the C path.
    """
    na, bsz, n = inp.n_angles, inp.size, vrows.shape[-1]
    l0, l1 = ropes[0], ropes[1]
    hoisting = bool(np.any(l0 != l1))
    th0 = inp.initial_swing
    th0_rows = np.broadcast_to(th0.T if th0.ndim == 2 else th0[:, None], (na, bsz))
    gravity = np.broadcast_to(dyn.gravity, (bsz,))
    g = gravity if np.ptp(gravity) > 0 else float(gravity[0])
    # the states are time-major (n, 8 or 12, B): each RK4 step reads and writes contiguous rows
    out = np.empty((n, 4 + 2 * na, bsz))
    ext = compiled_kernel() if drive == "kinematic" and inp.lean else None
    if ext is not None:
        # the same computation as the numpy path below, in C
        kinematic_compiled(ext, out, vrows, th0_rows, fs, substeps=substeps, g=g,
                           rope=np.stack(ropes), hoisting=hoisting, model=model)
        return out, out[-1, 0:2].T.copy(), None, None
    prows = move_position(vrows, fs)
    target = prows[:, :, -1].T.copy()
    out[:, 0:2] = prows.transpose(2, 0, 1)
    out[:, 2 + na:4 + na] = vrows.transpose(2, 0, 1)
    pos, v = out[:, 0:2], out[:, 2 + na:4 + na]
    acc = np.ascontiguousarray((np.diff(vrows, axis=-1) * fs).transpose(2, 0, 1))
    out[0, 2:2 + na] = th0_rows
    out[0, 4 + na:] = 0.0
    if drive == "kinematic" and inp.lean:
        # the trolley is known exactly; only the swing is integrated (a lean loop: speed)
        kinematic_rk4(out, acc, fs, substeps=substeps, g=g, length=l0,
                      hoist=ropes if hoisting else None, model=model)
        return out, target, pos, v
    ext = compiled_kernel() if drive == "kinematic" and model == "nonlinear" else None
    if ext is not None and hasattr(ext.lib, "crane_rk4_double"):
        # full_rk4 of the double pendulum in C (the trolley rows are the command already)
        double_compiled(ext, out, acc, fs, substeps=substeps, dyn=dyn, rope=np.stack(ropes),
                        hoisting=hoisting)
        return out, target, pos, v
    pos, v = pos.copy(), v.copy()  # the commands; out gets the states
    if drive == "force":
        out[0, 0:2], out[0, 2 + na:4 + na] = 0.0, 0.0
        ext = compiled_kernel() if inp.lean and model == "nonlinear" else None
        if ext is not None and hasattr(ext.lib, "crane_rk4_force"):
            force_compiled(ext, out, (pos, v, acc), fs, substeps=substeps, dyn=dyn,
                           gains=gains, rope=np.stack(ropes), hoisting=hoisting)
            return out, target, pos, v
    full_rk4(out, (pos, v, acc), fs, substeps=substeps, dyn=dyn,
             rope=ropes if hoisting else (l0,), model=model, drive=drive, gains=gains,
             n_angles=na)
    return out, target, pos, v


def simulate_crane_batch(cranes: Any, velocity_x: Any,
                         velocity_y: Any = None, fs: float = 100.0, *,
                         model: str = "nonlinear", drive: str = "kinematic",
                         rope: Sequence[Hoist | None] | Hoist | None = None,
                         duration: float | None = None, substeps: int | None = None,
                         initial_swing: ArrayLike = (0.0, 0.0), kp: Any = None,
                         kd: Any = None, servo_frequency: float = 5.0,
                         servo_damping: float = 1.0,
                         settle_tolerance: float = 0.01, executor: Any = None,
                         chunk: int | None = None,
                         workers: int | None = None) -> CraneBatchResponse:
    """Simulate many crane moves at once with a vectorized fixed-step RK4 integrator.

    All scenarios share one time grid; RK4 takes `substeps` steps per sample interval, aligned
    with the samples, so the piecewise-constant command acceleration never changes inside a
    step. The default `substeps` keeps the phase advance per step of the fastest dynamics
    (shortest rope, or the servo for ``drive="force"``) below 0.06 rad; on 20 s moves with
    swings of about 10 degrees that agrees with :func:`simulate_crane` to better than 1e-6 rad
    (measured 2.5e-7 to 6e-7 rad for ropes of 0.3-1.2 m at 100 Hz: one step per sample);
    ``substeps=2`` takes twice as long and gives about 2e-8 rad. The kinematic drive runs in a
    compiled kernel of the C extension when it is built (the same arithmetic as the numpy
    loop, which is the fallback without it). The double pendulum
    (:class:`DoublePendulumCrane`) runs the full equations in numpy for both drives.

    Parameters
    ----------
    cranes : Crane2D, DoublePendulumCrane or a sequence of one of them
        One crane for every scenario, or one per scenario (all of one model).
    velocity_x : array_like
        ``(B, n)`` or ``(n,)`` (shared) X velocity commands sampled at `fs`, or a list of 1-D
        arrays (zero-padded to the longest).
    velocity_y : array_like, optional
        The same for Y (default: no Y motion).
    fs : float, optional
        Sampling rate in Hz.
    model : {"nonlinear", "linear"}
        As in :func:`simulate_crane`.
    drive : {"kinematic", "force"}
        As in :func:`simulate_crane`.
    rope : Hoist or sequence of (Hoist or None), optional
        Rope-length profiles as in :func:`simulate_crane`, one shared or one per scenario
        (None: the crane's constant rope); the batch integrates the quintic :class:`Hoist`
        only (a :class:`SampledRope` is refused: use :func:`simulate_crane`).
    duration : float, optional
        Simulated time in s; default the longest command plus :func:`swing_tail` (3 swing
        periods of the longest rope, at least 5 s).
    substeps : int, optional
        RK4 steps per sample interval, >= 1.
    initial_swing : array_like, optional
        ``(thx, thy)`` at t = 0 in rad, or ``(B, 2)``; the double pendulum also takes
        ``(a1, b1, a2, b2)`` or ``(B, 4)`` (a pair swings both links alike).
    kp, kd : float or pair of float, optional
        Servo gains (see :func:`simulate_crane`).
    servo_frequency : float, optional
        Default servo bandwidth in Hz.
    servo_damping : float, optional
        Default servo damping ratio.
    settle_tolerance : float, optional
        Radius in m for the settling times.
    executor : Executor or distributed.Client, optional
        Run the batch by chunks of scenarios there (see :func:`~inputshaping.parallel.map_chunks`
        and :mod:`inputshaping.crane.chunked`): bit-identical to the serial call.
    chunk : int, optional
        Scenarios per chunk, >= 1 (with `executor`, `workers` or alone: chunks in process).
    workers : int, optional
        Run the chunks on a local process pool of this many processes (not with `executor`).

    Returns
    -------
    CraneBatchResponse
        States of every scenario and their metrics.

    Examples
    --------
    >>> import inputshaping as ish
    >>> crane = ish.Crane2D()
    >>> v = ish.trapezoidal_velocity(1.0, 0.4, 0.5, 100.0)
    >>> r = ish.simulate_crane_batch([crane.with_rope_length(l) for l in (0.5, 1.0)], v, None,
    ...                              100.0)
    >>> r.rope_length.shape[0]
    2
    """
    if executor is not None or chunk is not None or workers is not None:
        from inputshaping.crane.chunked import simulate_chunked

        options = {"model": model, "drive": drive, "rope": rope, "duration": duration,
                   "substeps": substeps, "initial_swing": initial_swing, "kp": kp, "kd": kd,
                   "servo_frequency": servo_frequency, "servo_damping": servo_damping,
                   "settle_tolerance": settle_tolerance}
        return simulate_chunked(cranes, velocity_x, velocity_y, fs, options,
                                executor=executor, chunk=chunk, workers=workers)
    model, drive, fs, tol = check_options(model, drive, fs, settle_tolerance)
    inp = batch_inputs(cranes, velocity_x, velocity_y, rope, initial_swing)
    dyn = inp.dynamics()
    ropes = inp.ropes()
    periods = inp.periods(dyn, ropes)
    n = simulation_samples(duration, inp.n_command, fs, float(periods.max()))
    vrows = _command_rows(inp, n)
    moving = vrows[..., :min(n, inp.n_command)]  # zeros after the commands: the same last index
    last = last_moving(np.maximum(np.abs(moving[0]), np.abs(moving[1])))
    masses = inp.drive_masses()
    gains = servo_gains(masses, kp, kd, servo_frequency, servo_damping)
    if substeps is None:
        substeps = inp.substeps(dyn, ropes, fs, (masses, *gains) if drive == "force" else None)
    substeps = check.integer("substeps", substeps, 1)
    out, target, pos, v = _integrate(inp, vrows, fs, substeps=substeps, dyn=dyn, ropes=ropes,
                                     model=model, drive=drive, gains=gains)
    return _response(inp, out, vrows, fs, dyn=dyn, ropes=ropes, periods=periods, last=last,
                     target=target, tol=tol, model=model, drive=drive, substeps=substeps,
                     force=None if drive == "kinematic" else (pos, v, gains))


def _response(inp: BatchInputs, out: NDArray[np.float64], vrows: NDArray[np.float64],
              fs: float, *, dyn: Any, ropes: tuple[NDArray[np.float64], ...],
              periods: NDArray[np.float64], last: NDArray[np.int64],
              target: NDArray[np.float64], tol: float, model: str, drive: str, substeps: int,
              force: tuple[Any, ...] | None) -> CraneBatchResponse:
    """The batch's response: ropes over time, the servo force, the swing metrics.

    `force` is ``(position, velocity, (kp, kd))`` for the force drive, None otherwise.
    """
    na, n, bsz = inp.n_angles, out.shape[0], inp.size
    l0, l1, h0, hd = ropes
    t = np.arange(n) / fs
    if bool(np.any(l0 != l1)):
        rl, rd, _ = quintic(t[:, None], l0, l1, h0, hd)
    else:
        rl, rd = np.broadcast_to(l0, (n, bsz)), np.broadcast_to(0.0, (n, bsz))
    servo_force = None
    if force is not None:
        pos, v, (kpa, kda) = force
        servo_force = (kpa[None] * (pos - out[:, 0:2])
                       + kda[None] * (v - out[:, 2 + na:4 + na])).transpose(2, 1, 0)
    payload = inp.cranes[0].payload_horizontal
    if not inp.lean:
        payload = functools.partial(payload, rigging=dyn.rigging_length)
    m = swing_metrics(t, last, out, rope=rl, target=target, tol=tol,
                      hold=period_samples(periods, fs), payload=payload, n_angles=na)
    return CraneBatchResponse(t, out.transpose(2, 1, 0), vrows.transpose(1, 0, 2), rl.T, rd.T,
                              servo_force, inp.cranes, model, drive, substeps, target, tol, m)
