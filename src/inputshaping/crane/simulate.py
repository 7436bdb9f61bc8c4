"""One crane move simulated by ``scipy.integrate.solve_ivp`` (the accurate reference).

The right-hand side comes from the model's :meth:`~Crane2D.dynamics`; the command is integrated
piece by piece between the samples where its acceleration changes.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

from inputshaping import _validation as check
from inputshaping.crane.double import DoublePendulumCrane
from inputshaping.crane.inputs import (
    check_options,
    initial_angles,
    sample_command,
    servo_gains,
    simulation_samples,
)
from inputshaping.crane.metrics import last_moving, period_samples, swing_metrics
from inputshaping.crane.model import Crane2D
from inputshaping.crane.results import CraneResponse
from inputshaping.crane.ropes import Hoist, rope_profile

__all__ = ["simulate_crane"]


def simulate_crane(crane: Crane2D | DoublePendulumCrane, velocity_x: ArrayLike,
                   velocity_y: ArrayLike | None = None, fs: float = 100.0, *,
                   model: str = "nonlinear", drive: str = "kinematic",
                   rope: Any = None, duration: float | None = None,
                   initial_swing: ArrayLike = (0.0, 0.0),
                   kp: Any = None, kd: Any = None, servo_frequency: float = 5.0,
                   servo_damping: float = 1.0, settle_tolerance: float = 0.01,
                   rtol: float = 1e-10, atol: float = 1e-12) -> CraneResponse:
    """Simulate one crane move with ``scipy.integrate.solve_ivp`` (tight tolerances).

    The command is integrated piece by piece between the samples where its acceleration
    changes (the right-hand side is smooth on each piece), so the adaptive steps never straddle
    a jump.

    Parameters
    ----------
    crane : Crane2D or DoublePendulumCrane
        The crane: one pendulum, or the hook-and-payload double pendulum (its cable is the
        rope a hoisting profile moves).
    velocity_x : array_like
        Commanded X trolley velocity in m/s, sampled at `fs`, linear between samples; the
        trolley stops after the last sample.
    velocity_y : array_like, optional
        Commanded Y velocity (default: no Y motion).
    fs : float, optional
        Sampling rate of the commands and of the result in Hz, > 0.
    model : {"nonlinear", "linear"}
        Eq. (1)-(4) or the linearized eq. (5)-(8) (see :mod:`inputshaping.crane.model`;
        :mod:`inputshaping.crane.double` for the double pendulum).
    drive : {"kinematic", "force"}
        The trolley follows the command exactly, or a PD servo drives it with forces.
    rope : Hoist, SampledRope or array_like, optional
        A rope-length profile (an array is sampled at `fs`); default the crane's constant length.
    duration : float, optional
        Simulated time in s; default the command plus :func:`swing_tail` (3 swing periods,
        at least 5 s).
    initial_swing : tuple of float, optional
        ``(thx, thy)`` at t = 0 in rad (at rest); the double pendulum also takes
        ``(a1, b1, a2, b2)`` (a pair swings both links alike).
    kp, kd : float or pair of float, optional
        Servo gains in N/m and N s/m (per axis); default from `servo_frequency`, `servo_damping`
        on the mass ``M + m`` of each axis.
    servo_frequency : float, optional
        Default servo bandwidth in Hz.
    servo_damping : float, optional
        Default servo damping ratio.
    settle_tolerance : float, optional
        Radius in m for `finish_time` and `settle_time`.
    rtol, atol : float, optional
        solve_ivp tolerances (DOP853).

    Returns
    -------
    CraneResponse
        Time series and metrics.

    Examples
    --------
    >>> from inputshaping.commands import trapezoidal_velocity
    >>> v = trapezoidal_velocity(1.2, 0.4, 0.8, 100.0)
    >>> r = simulate_crane(Crane2D(), v, v)
    >>> round(float(r.trolley[0, -1]), 9), r.residual_swing_x > 0.01
    (1.2, True)
    """
    model, drive, fs, tol = check_options(model, drive, fs, settle_tolerance)
    profile = rope_profile(rope, fs)
    longest = crane.rope_length if profile is None else profile.longest
    n_cmd = max(np.size(velocity_x), 0 if velocity_y is None else np.size(velocity_y)) + 1
    period = crane.swing_period(longest)
    n = simulation_samples(duration, n_cmd, fs, period)
    cmd = sample_command(velocity_x, velocity_y, fs, n)
    k = crane.n_angles
    th0 = initial_angles(initial_swing, k)
    if th0.ndim != 1:
        raise check.ParameterError("initial_swing must be one set of angles for one run")
    kpa, kda = servo_gains(crane.drive_masses, kp, kd, servo_frequency, servo_damping)
    rtol, atol = check.positive("rtol", rtol), check.positive("atol", atol)
    rope_fn = (lambda _t: (crane.rope_length, 0.0, 0.0)) if profile is None else \
        (lambda tt: tuple(float(v) for v in profile(tt)))
    dyn = crane.dynamics()
    t = np.arange(n) / fs
    y = np.zeros((4 + 2 * k, n))
    state = np.concatenate([[0.0, 0.0], th0, np.zeros(2 + k)])
    y[:, 0] = state
    for a, b in itertools.pairwise(_pieces(cmd.acceleration, profile, fs, n)):
        rhs = _piece_rhs(a, fs, cmd, gains=(kpa, kda), rope_fn=rope_fn, dyn=dyn, model=model,
                         drive=drive, n_angles=k)
        sol = integrate.solve_ivp(rhs, (t[a], t[b]), state, method="DOP853",
                                  t_eval=t[a:b + 1], rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{t[a]:g}, {t[b]:g}] s: {sol.message}")
        y[:, a:b + 1] = sol.y
        state = sol.y[:, -1]
    rl, rd, _ = (np.full(n, crane.rope_length), np.zeros(n), None) if profile is None else \
        profile(t)
    rl, rd = np.broadcast_to(rl, (n,)).astype(float), np.broadcast_to(rd, (n,)).astype(float)
    force = None
    if drive == "force":
        force = (kpa[:, None] * (cmd.position - y[0:2])
                 + kda[:, None] * (cmd.velocity - y[2 + k:4 + k]))
    target = cmd.position[:, -1]
    m = swing_metrics(t, last_moving(np.abs(cmd.velocity).max(axis=0)[None]), y.T[:, :, None],
                      rope=rl[:, None], target=target[None], tol=tol,
                      hold=np.array([period_samples(period, fs)]),
                      payload=crane.payload_horizontal, n_angles=k)
    return CraneResponse(t, cmd.velocity, y[0:2], y[2 + k:4 + k], y[2:2 + k], y[4 + k:], rl,
                         rd, force, crane,
                         model, drive, (float(target[0]), float(target[1])), tol,
                         **{k: float(v[0]) for k, v in m.items()})


def _pieces(acc: NDArray[np.float64], profile: Any, fs: float, n: int) -> list[int]:
    """Sample indices where the command's acceleration or the hoist's piece changes."""
    scale = max(float(np.abs(acc).max()), 1e-300)
    jumps = np.flatnonzero(np.any(np.abs(np.diff(acc, axis=-1)) > 1e-12 * scale, axis=0)) + 1
    cuts = set(jumps.tolist()) | {0, n - 1}
    if isinstance(profile, Hoist):
        cuts |= {min(round(b * fs), n - 1) for b in profile.breakpoints}
    return sorted(cuts)


def _piece_rhs(k0: int, fs: float, cmd: Any, *, gains: tuple[Any, Any], rope_fn: Any,
               dyn: Any, model: str, drive: str, n_angles: int) -> Any:
    """solve_ivp's right-hand side on the piece starting at sample `k0` (floats: speed)."""
    k = n_angles
    swing_acc, drive_acc = dyn.swing_acceleration, dyn.drive_accelerations
    force_drive = drive == "force"
    t0 = k0 / fs
    v0x, v0y = float(cmd.velocity[0, k0]), float(cmd.velocity[1, k0])
    ax_c, ay_c = float(cmd.acceleration[0, k0]), float(cmd.acceleration[1, k0])
    x0, y0 = float(cmd.position[0, k0]), float(cmd.position[1, k0])
    kpa, kda = gains
    kpx, kpy, kdx, kdy = float(kpa[0]), float(kpa[1]), float(kda[0]), float(kda[1])

    def rhs(tt: float, s: NDArray[np.float64]) -> list[float]:
        q = s.tolist()
        x, y, vx, vy = q[0], q[1], q[2 + k], q[3 + k]
        r = rope_fn(tt)
        swing = (*q[2:2 + k], *q[4 + k:])
        if force_drive:
            tau = tt - t0
            fx = kpx * (x0 + v0x * tau + 0.5 * ax_c * tau * tau - x) + kdx * (
                v0x + ax_c * tau - vx)
            fy = kpy * (y0 + v0y * tau + 0.5 * ay_c * tau * tau - y) + kdy * (
                v0y + ay_c * tau - vy)
            return [vx, vy, *q[4 + k:], *drive_acc(model, swing, (fx, fy), r)]
        return [vx, vy, *q[4 + k:], ax_c, ay_c, *swing_acc(model, swing, (ax_c, ay_c), r)]

    return rhs
