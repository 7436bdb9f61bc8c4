r"""The 2-axis overhead crane: nonlinear and linearized dynamics, simulation, swing metrics.

Model (Noh and Park 1999, Table 1 and eq. 1-8). A trolley of mass ``Mx`` moves along X, one of
mass ``My`` along Y (each the mass the drive of that axis accelerates), and a point payload of
mass ``m`` hangs on a massless rope of length ``l`` (constant, or a hoisting profile ``l(t)``
prescribed by the winch). Generalized coordinates ``x, y, thx, thy``; the payload is at

    p = (x + l sin(thx) cos(thy),  y + l sin(thy),  -l cos(thx) cos(thy)),

so ``thx`` is the swing in the X-Z plane and ``thy`` the out-of-plane swing toward Y; the rope
direction ``e = (sx cy, sy, -cx cy)`` (``sx = sin thx``, ``cy = cos thy`` ...) is a unit vector.
With ``T = Mx x'^2 / 2 + My y'^2 / 2 + m |p'|^2 / 2`` and ``V = m g p_z``, Lagrange's equations
are (this is the repaired form of the paper's eq. 1-4; the paper's OCR dropped the second
derivatives and every ``l'`` term is ours, for hoisting)::

    (Mx + m) x'' + m l (cx cy thx'' - sx sy thy'' - sx cy (thx'^2 + thy'^2) - 2 cx sy thx' thy')
        + m l'' sx cy + 2 m l' (cx cy thx' - sx sy thy') = fx                           (1)
    (My + m) y'' + m l (cy thy'' - sy thy'^2) + m l'' sy + 2 m l' cy thy' = fy           (2)
    l cy thx'' - 2 l sy thx' thy' + 2 l' cy thx' + cx x'' + g sx = 0                     (3)
    l thy'' + l sy cy thx'^2 + 2 l' thy' - sx sy x'' + cy y'' + g cx sy = 0              (4)

Equation (3) is the Lagrange equation of ``thx`` divided by ``m l cy``, (4) that of ``thy``
divided by ``m l``. Solved for the accelerations: (3) and (4) give the swing accelerations from
the trolley's, and (1), (2) reduce to the trolley seeing the rope tension,
``Mx x'' + m lam ex = fx``, ``My y'' + m lam ey = fy`` with
``lam = x'' ex + y'' ey + l'' - l (cy^2 thx'^2 + thy'^2) - g cx cy``, a symmetric 2 x 2 system::

    [Mx + m ex^2    m ex ey  ] [x'']   [fx - m ex c]
    [m ex ey     My + m ey^2 ] [y''] = [fy - m ey c],   c = l'' - l (cy^2 thx'^2 + thy'^2) - g cx cy

(``ex = sx cy``, ``ey = sy``). Without forces and with a constant rope the energy
``T + V`` is conserved. The linearized model is the paper's eq. (5)-(8), each axis on its own::

    (Mx + m) x'' = fx,   l thx'' + 2 l' thx' + x'' + g thx = 0
    (My + m) y'' = fy,   l thy'' + 2 l' thy' + y'' + g thy = 0

(the ``2 l'`` terms vanish for a constant rope, as in the paper). Eq. (5), (7) as printed neglect
the payload's reaction ``m l thx''`` on the trolley; with ``drive="kinematic"`` that does not
matter and eq. (6), (8) are exactly the linearization of (3), (4).

Drives. ``drive="kinematic"`` (what input shaping of a velocity command assumes): the trolley
follows the sampled velocity command exactly, the velocity linear between samples (so the
acceleration is constant over each sample interval and the position is the trapezoidal integral).
``drive="force"``: a PD servo per axis, ``f = kp (x_cmd - x) + kd (v_cmd - x')``, pushes the
trolley masses through eq. (1)-(2).

Angles are in radians everywhere (degrees only in plots).
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate, interpolate

from inputshaping import _validation as check

__all__ = [
    "Crane2D",
    "CraneBatchResponse",
    "CraneResponse",
    "Hoist",
    "SampledRope",
    "simulate_crane",
    "simulate_crane_batch",
]

_MODELS = ("nonlinear", "linear")
_DRIVES = ("kinematic", "force")
# the command has ended once its speed stays below this fraction of its peak
_END_FRACTION = 1e-3
# largest phase advance w * h per step of the batch RK4 (error ~ (w h)^4 per radian of swing)
_RK4_PHASE = 0.06


@dataclass(frozen=True)
class Crane2D:
    """A 2-axis overhead crane (defaults: Table 1 of Noh and Park 1999).

    Parameters
    ----------
    trolley_mass_x : float
        Mass moved by the X drive in kg, > 0.
    trolley_mass_y : float
        Mass moved by the Y drive in kg, > 0.
    payload_mass : float
        Payload mass in kg, > 0.
    rope_length : float
        Rope length in m, > 0 (the nominal length; a hoisting profile may override it).
    gravity : float
        Gravitational acceleration in m/s^2, > 0.

    Examples
    --------
    >>> round(Crane2D().natural_frequency, 4)
    0.5573
    """

    trolley_mass_x: float = 2.0
    trolley_mass_y: float = 1.0
    payload_mass: float = 1.5
    rope_length: float = 0.8
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for name in ("trolley_mass_x", "trolley_mass_y", "payload_mass", "rope_length",
                     "gravity"):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))

    @property
    def natural_frequency(self) -> float:
        """Small-swing pendulum frequency ``sqrt(g / l) / (2 pi)`` in Hz."""
        return math.sqrt(self.gravity / self.rope_length) / (2 * math.pi)

    def with_rope_length(self, rope_length: float) -> Crane2D:
        """The same crane with another rope length in m."""
        return Crane2D(self.trolley_mass_x, self.trolley_mass_y, self.payload_mass,
                       rope_length, self.gravity)

    def accelerations(self, state: ArrayLike, force: ArrayLike = (0.0, 0.0), *,
                      model: str = "nonlinear", rope: ArrayLike | None = None
                      ) -> NDArray[np.float64]:
        """Generalized accelerations ``(x'', y'', thx'', thy'')`` under trolley forces.

        Parameters
        ----------
        state : array_like
            ``(x, y, thx, thy, x', y', thx', thy')``, shape ``(8, ...)``.
        force : array_like, optional
            ``(fx, fy)`` in N, broadcast against ``state[0]``.
        model : {"nonlinear", "linear"}
            Eq. (1)-(4) or eq. (5)-(8).
        rope : array_like, optional
            ``(l, l', l'')``; default the constant ``rope_length``.

        Returns
        -------
        numpy.ndarray
            Shape ``(4, ...)``.
        """
        model = check.choice("model", model, _MODELS)
        s = np.asarray(state, dtype=float)
        fx, fy = np.asarray(force, dtype=float)
        r = (self.rope_length, 0.0, 0.0) if rope is None else tuple(rope)
        p = _params(self)
        swing = (s[2], s[3], s[6], s[7])
        ax, ay = _trolley_from_force(p, model, swing, (fx, fy), r)
        tx, ty = _swing(p, model, swing, (ax, ay), r)
        return np.array([ax, ay, tx, ty])

    def energy(self, state: ArrayLike, rope: ArrayLike | None = None) -> NDArray[np.float64]:
        """Mechanical energy ``T + V`` in J (``V = 0`` with the payload at the trolley's height).

        Parameters
        ----------
        state : array_like
            ``(x, y, thx, thy, x', y', thx', thy')``, shape ``(8, ...)``.
        rope : array_like, optional
            ``(l, l')``; default the constant ``rope_length``.

        Returns
        -------
        numpy.ndarray
            Energy with the shape of ``state[0]``.
        """
        s = np.asarray(state, dtype=float)
        length, dl = (self.rope_length, 0.0) if rope is None else rope[:2]
        sx, cx, sy, cy = np.sin(s[2]), np.cos(s[2]), np.sin(s[3]), np.cos(s[3])
        wx, wy = s[6], s[7]
        px = s[4] + length * (cx * cy * wx - sx * sy * wy) + dl * sx * cy
        py = s[5] + length * cy * wy + dl * sy
        pz = length * (sx * cy * wx + cx * sy * wy) - dl * cx * cy
        m = self.payload_mass
        return (0.5 * self.trolley_mass_x * s[4] ** 2 + 0.5 * self.trolley_mass_y * s[5] ** 2
                + 0.5 * m * (px**2 + py**2 + pz**2) - m * self.gravity * length * cx * cy)


@dataclass(frozen=True)
class _Params:
    mx: Any
    my: Any
    m: Any
    g: Any


def _params(crane: Crane2D) -> _Params:
    return _Params(crane.trolley_mass_x, crane.trolley_mass_y, crane.payload_mass, crane.gravity)


def _swing(p: _Params, model: str, swing: tuple[Any, ...], trolley_acc: tuple[Any, Any],
           rope: tuple[Any, ...]) -> tuple[Any, Any]:
    """Swing accelerations from eq. (3)-(4) (or (6), (8)); works on floats and arrays alike.

    `swing` is ``(thx, thy, thx', thy')``, `trolley_acc` ``(x'', y'')``, `rope` ``(l, l', l'')``.
    """
    thx, thy, wx, wy = swing
    ax, ay = trolley_acc
    l, dl = rope[0], rope[1]  # noqa: E741
    g = p.g
    if model == "linear":
        return (-(ax + g * thx + 2 * dl * wx) / l, -(ay + g * thy + 2 * dl * wy) / l)
    sx, cx, sy, cy = _trig(thx, thy)
    tx = -(cx * ax + g * sx - 2 * l * sy * wx * wy + 2 * dl * cy * wx) / (l * cy)
    ty = -(cy * ay - sx * sy * ax + g * cx * sy + l * sy * cy * wx * wx + 2 * dl * wy) / l
    return tx, ty


def _trig(thx: Any, thy: Any) -> tuple[Any, Any, Any, Any]:
    if isinstance(thx, float):
        return math.sin(thx), math.cos(thx), math.sin(thy), math.cos(thy)
    return np.sin(thx), np.cos(thx), np.sin(thy), np.cos(thy)


def _trolley_from_force(p: _Params, model: str, swing: tuple[Any, ...], force: tuple[Any, Any],
                        rope: tuple[Any, ...]) -> tuple[Any, Any]:
    """Trolley accelerations under forces (the 2 x 2 system of the module docstring)."""
    thx, thy, wx, wy = swing
    fx, fy = force
    l, ddl = rope[0], rope[2]  # noqa: E741
    mx, my, m, g = p.mx, p.my, p.m, p.g
    if model == "linear":
        return fx / (mx + m), fy / (my + m)
    sx, cx, sy, cy = _trig(thx, thy)
    ex, ey = sx * cy, sy
    c = ddl - l * (cy * cy * wx * wx + wy * wy) - g * cx * cy
    bx, by = fx - m * ex * c, fy - m * ey * c
    a11, a22, a12 = mx + m * ex * ex, my + m * ey * ey, m * ex * ey
    det = a11 * a22 - a12 * a12
    return (a22 * bx - a12 * by) / det, (a11 * by - a12 * bx) / det


# ---------------------------------------------------------------------------------------------
# rope-length profiles (hoisting)


@dataclass(frozen=True)
class Hoist:
    """A hoisting move: the rope goes smoothly from one length to another.

    The length follows the quintic ``l0 + (l1 - l0) (10 s^3 - 15 s^4 + 6 s^5)``,
    ``s = (t - start_time) / duration`` clipped to [0, 1], so speed and acceleration are zero at
    both ends and continuous.

    Parameters
    ----------
    start_length : float
        Rope length before the hoist in m, > 0.
    end_length : float
        Rope length after it in m, > 0.
    start_time : float, optional
        When hoisting starts in s, >= 0.
    duration : float, optional
        How long it takes in s, > 0.

    Examples
    --------
    >>> h = Hoist(0.8, 0.4, 1.0, 2.0)
    >>> [round(float(v), 3) for v in h(2.0)][:2]
    [0.6, -0.375]
    """

    start_length: float
    end_length: float
    start_time: float = 0.0
    duration: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_length", check.positive("start_length",
                                                                self.start_length))
        object.__setattr__(self, "end_length", check.positive("end_length", self.end_length))
        t0 = check.finite("start_time", self.start_time)
        if t0 < 0:
            raise check.ParameterError(f"start_time must be >= 0, got {t0:g}")
        object.__setattr__(self, "start_time", t0)
        object.__setattr__(self, "duration", check.positive("duration", self.duration))

    def __call__(self, t: ArrayLike) -> tuple[Any, Any, Any]:
        """Return ``(l, l', l'')`` at times `t` (s)."""
        return _quintic(np.asarray(t, dtype=float), self.start_length, self.end_length,
                        self.start_time, self.duration)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times where the profile's third derivative jumps."""
        return (self.start_time, self.start_time + self.duration)

    @property
    def shortest(self) -> float:
        """Shortest rope length in m."""
        return min(self.start_length, self.end_length)

    @property
    def longest(self) -> float:
        """Longest rope length in m."""
        return max(self.start_length, self.end_length)


def _quintic(t: Any, l0: Any, l1: Any, t0: Any, dur: Any) -> tuple[Any, Any, Any]:
    s = np.clip((t - t0) / dur, 0.0, 1.0)
    d = l1 - l0
    s2 = s * s
    return (l0 + d * s2 * s * (10 - 15 * s + 6 * s2),
            d * 30 * s2 * (1 - s) ** 2 / dur,
            d * 60 * s * (1 - s) * (1 - 2 * s) / dur**2)


@dataclass(frozen=True, eq=False)
class SampledRope:
    """A rope-length profile given as samples, interpolated by a cubic spline.

    Parameters
    ----------
    lengths : array_like
        Rope lengths in m (each > 0) at ``k / fs``; held after the last sample.
    fs : float
        Sampling rate in Hz, > 0.
    """

    lengths: NDArray[np.float64]
    fs: float
    _spline: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lengths = check.finite_array("lengths", self.lengths, ndim=1)
        if lengths.size < 2 or np.any(lengths <= 0):
            raise check.ParameterError("lengths must hold at least 2 samples, each > 0")
        fs = check.positive("fs", self.fs)
        lengths = lengths.copy()
        lengths.setflags(write=False)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "fs", fs)
        t = np.arange(lengths.size) / fs
        object.__setattr__(self, "_spline", interpolate.CubicSpline(t, lengths,
                                                                    bc_type="clamped"))

    def __call__(self, t: ArrayLike) -> tuple[Any, Any, Any]:
        """Return ``(l, l', l'')`` at times `t` (s); constant after the last sample."""
        t = np.asarray(t, dtype=float)
        end = (self.lengths.size - 1) / self.fs
        tc = np.clip(t, 0.0, end)
        inside = (t >= 0) & (t <= end)
        sp = self._spline
        return sp(tc), np.where(inside, sp(tc, 1), 0.0), np.where(inside, sp(tc, 2), 0.0)

    @property
    def shortest(self) -> float:
        """Shortest sampled rope length in m."""
        return float(self.lengths.min())

    @property
    def longest(self) -> float:
        """Longest sampled rope length in m."""
        return float(self.lengths.max())


def _rope_profile(rope: Any, fs: float) -> Hoist | SampledRope | None:
    if rope is None:
        return None
    if isinstance(rope, Hoist | SampledRope):
        return rope
    if np.ndim(rope) == 0:
        raise check.ParameterError("rope must be a Hoist, a SampledRope or an array of "
                                   "lengths sampled at fs (use Crane2D(rope_length=...) for "
                                   "a constant rope)")
    return SampledRope(np.asarray(rope, dtype=float), fs)


# ---------------------------------------------------------------------------------------------
# commands


@dataclass(frozen=True)
class _Command:
    """Sampled velocity commands of both axes, velocity linear between samples."""

    fs: float
    velocity: NDArray[np.float64]      # (2, n): the last sample 0
    acceleration: NDArray[np.float64]  # (2, n - 1): constant over each interval
    position: NDArray[np.float64]      # (2, n): trapezoidal integral


def _commands(velocity_x: ArrayLike, velocity_y: ArrayLike | None, fs: float,
              n_total: int) -> _Command:
    vx = _velocity_array("velocity_x", velocity_x, batch=False)
    vy = np.zeros_like(vx) if velocity_y is None else _velocity_array("velocity_y", velocity_y,
                                                                       batch=False)
    n = max(vx.size, vy.size, n_total - 1) + 1  # one zero appended: the trolley stops
    v = np.zeros((2, n))
    v[0, :vx.size] = vx
    v[1, :vy.size] = vy
    acc = np.diff(v, axis=-1) * fs
    pos = np.concatenate([np.zeros((2, 1)),
                          np.cumsum(0.5 * (v[:, 1:] + v[:, :-1]), axis=-1) / fs], axis=-1)
    return _Command(fs, v, acc, pos)


def _velocity_array(name: str, value: Any, batch: bool) -> NDArray[np.float64]:
    if batch and not isinstance(value, np.ndarray) and isinstance(value, Sequence) and value \
            and np.ndim(value[0]) == 1:
        rows = [check.finite_array(f"{name}[{i}]", r, ndim=1) for i, r in enumerate(value)]
        out = np.zeros((len(rows), max(r.size for r in rows)))
        for i, r in enumerate(rows):
            out[i, :r.size] = r
        v = out
    else:
        v = check.finite_array(name, value)
        if v.ndim != (2 if batch and v.ndim == 2 else 1):
            raise check.ParameterError(f"{name} must be a 1-D array of velocity samples"
                                       + (" (or 2-D: one row per scenario)" if batch else "")
                                       + f", got shape {v.shape}")
    if v.shape[-1] < 2:
        raise check.ParameterError(f"{name} must hold at least 2 samples")
    return v


def _servo_gains(crane_m: NDArray[np.float64], kp: Any, kd: Any, frequency: float,
                 damping: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """PD gains per axis; default: a servo of `frequency` Hz, `damping`, on trolley + payload."""
    w = 2 * math.pi * check.positive("servo_frequency", frequency)
    z = check.positive("servo_damping", damping)
    out = []
    for name, given, default in (("kp", kp, crane_m * w * w), ("kd", kd, 2 * z * crane_m * w)):
        if given is None:
            out.append(default)
            continue
        g = check.finite_array(name, given)
        if g.size not in (1, 2) or np.any(g < 0):
            raise check.ParameterError(f"{name} must be a gain >= 0 or a pair (x, y) of them")
        out.append(np.broadcast_to(g.reshape(-1, *([1] * (default.ndim - 1))),
                                   default.shape).astype(float))
    return out[0], out[1]


# ---------------------------------------------------------------------------------------------
# results


def _last_moving(speed: NDArray[np.float64]) -> NDArray[np.int64]:
    """Index of the last sample of each row ``(B, n)`` above 0.1 % of the row's peak (or 0)."""
    moving = speed > _END_FRACTION * speed.max(axis=-1, keepdims=True)
    return np.maximum((np.arange(1, speed.shape[-1] + 1) * moving).max(axis=-1) - 1, 0)


_CHUNK = 128  # samples per block of the metrics pass (the blocks stay in cache)


def _metrics(t: NDArray[np.float64], last: NDArray[np.int64], states: NDArray[np.float64], *,
             rope: NDArray[np.float64], target: NDArray[np.float64], tol: float,
             hold: NDArray[np.int64]) -> dict[str, NDArray[np.float64]]:
    """Swing and settling metrics of time-major states ``(n, 8, B)`` and rope ``(n, B)``.

    `last` (B,) is the last sample of the move. Settled means inside `tol` of `target` (B, 2)
    from some sample to the end, and for at least `hold` (B,) samples (a swing period), so a
    payload passing the target at the end does not count. One pass over blocks of samples.
    """
    n, _, bsz = states.shape
    max_during, residual = np.zeros((2, bsz)), np.zeros((2, bsz))
    overshoot = np.zeros(bsz)
    out_trolley, out_payload = np.zeros(bsz, dtype=np.int64), np.zeros(bsz, dtype=np.int64)
    dist = np.hypot(target[:, 0], target[:, 1])
    ux, uy = target[:, 0] / np.where(dist > 0, dist, 1.0), target[:, 1] / np.where(dist > 0,
                                                                                 dist, 1.0)
    tol2 = tol * tol
    for c0 in range(0, n, _CHUNK):
        blk = states[c0:c0 + _CHUNK]
        index = np.arange(c0 + 1, c0 + blk.shape[0] + 1)[:, None]
        during = (index <= last + 1)[:, None, :]
        abs_th = np.abs(blk[:, 2:4])
        # |angle| >= 0, so masking by multiplication leaves the maxima unchanged (and is fast)
        np.maximum(max_during, (abs_th * during).max(axis=0), out=max_during)
        np.maximum(residual, (abs_th * ~during).max(axis=0), out=residual)
        sy, rl = np.sin(blk[:, 3]), rope[c0:c0 + _CHUNK]
        dx = blk[:, 0] + rl * np.sin(blk[:, 2]) * np.cos(blk[:, 3]) - target[:, 0]
        dy = blk[:, 1] + rl * sy - target[:, 1]
        np.maximum(overshoot, (dx * ux + dy * uy).max(axis=0), out=overshoot)
        np.maximum(out_payload, (index * (dx * dx + dy * dy > tol2)).max(axis=0), out=out_payload)
        ex, ey = blk[:, 0] - target[:, 0], blk[:, 1] - target[:, 1]
        np.maximum(out_trolley, (index * (ex * ex + ey * ey > tol2)).max(axis=0), out=out_trolley)

    def settled(first_in: NDArray[np.int64]) -> NDArray[np.float64]:
        ok = (first_in == 0) | (n - first_in >= hold)
        return np.where(ok, t[np.minimum(first_in, n - 1)], np.inf)

    return {"command_end": t[last], "max_swing_x": max_during[0], "max_swing_y": max_during[1],
            "residual_swing_x": residual[0], "residual_swing_y": residual[1],
            "payload_overshoot": overshoot, "finish_time": settled(out_trolley),
            "settle_time": settled(out_payload)}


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
        Swing ``(thx, thy)`` in rad, ``(2, n)``.
    angle_rates : numpy.ndarray
        ``(thx', thy')`` in rad/s, ``(2, n)``.
    rope_length : numpy.ndarray
        ``l(t)`` in m, ``(n,)``.
    rope_rate : numpy.ndarray
        ``l'(t)`` in m/s, ``(n,)``.
    force : numpy.ndarray or None
        Servo forces ``(fx, fy)`` in N for ``drive="force"``, else None.
    crane : Crane2D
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
        Largest ``|thx|``, ``|thy|`` (rad) up to `command_end`.
    residual_swing_x, residual_swing_y : float
        Largest ``|thx|``, ``|thy|`` (rad) after `command_end`.
    payload_overshoot : float
        How far (m) the payload passes the target along the move direction (0 if never).
    finish_time : float
        Time (s) from which the trolley stays within `settle_tolerance` of the target.
    settle_time : float
        Time (s) from which the payload (horizontally) stays within `settle_tolerance` of the
        target; ``inf`` if it does not, for at least one swing period, within the simulated
        time.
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
    crane: Crane2D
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
    def payload(self) -> NDArray[np.float64]:
        """Payload position ``(px, py, pz)`` in m, ``(3, n)``."""
        return _payload(self.trolley, self.angles, self.rope_length)

    @property
    def energy(self) -> NDArray[np.float64]:
        """Mechanical energy ``T + V`` in J at each sample (see :meth:`Crane2D.energy`)."""
        state = np.concatenate([self.trolley, self.angles, self.trolley_velocity,
                                self.angle_rates])
        return self.crane.energy(state, (self.rope_length, self.rope_rate))

    def metrics(self) -> dict[str, Any]:
        """The scalar metrics as a dict (JSON-ready)."""
        names = ("command_end", "max_swing_x", "max_swing_y", "residual_swing_x",
                 "residual_swing_y", "payload_overshoot", "finish_time", "settle_time",
                 "settle_tolerance")
        out: dict[str, Any] = {k: float(getattr(self, k)) for k in names}
        out.update(model=self.model, drive=self.drive, target=list(self.target))
        return out

    def plot(self, ax: Any = None, *, kind: str = "swing", **kwargs: Any) -> Any:
        """Plot the swing angles (degrees), the positions, or the payload's path.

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
        from inputshaping.plot import axes as _axes

        kind = check.choice("kind", kind, ("swing", "position", "path"))
        ax = _axes(ax)
        label = kwargs.pop("label", "")
        prefix = f"{label} " if label else ""
        if kind == "swing":
            lines = [*ax.plot(self.time, np.degrees(self.angles[0]), label=f"{prefix}θx",
                              **kwargs),
                     *ax.plot(self.time, np.degrees(self.angles[1]), label=f"{prefix}θy",
                              **kwargs)]
            ax.set_ylabel("swing angle [deg]")
        elif kind == "position":
            p = self.payload
            lines = []
            for k, axis in enumerate("xy"):
                lines += ax.plot(self.time, self.trolley[k], label=f"{prefix}trolley {axis}",
                                 **kwargs)
                lines += ax.plot(self.time, p[k], ls="--", label=f"{prefix}payload {axis}",
                                 **kwargs)
            ax.set_ylabel("position [m]")
        else:
            p = self.payload
            lines = ax.plot(p[0], p[1], label=f"{prefix}payload" if label else "payload",
                            **kwargs)
            ax.plot(*self.target, "k+", ms=12)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(True, alpha=0.3)
            return lines
        ax.axvline(self.command_end, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        return lines


def _payload(trolley: NDArray[np.float64], angles: NDArray[np.float64],
             rope: NDArray[np.float64]) -> NDArray[np.float64]:
    thx, thy = angles[..., 0, :], angles[..., 1, :]
    cy = np.cos(thy)
    return np.stack([trolley[..., 0, :] + rope * np.sin(thx) * cy,
                     trolley[..., 1, :] + rope * np.sin(thy),
                     -rope * np.cos(thx) * cy], axis=-2)


@dataclass(frozen=True, eq=False, repr=False)
class CraneBatchResponse:
    """Many simulated crane moves on one time grid (see :func:`simulate_crane_batch`).

    Attributes
    ----------
    time : numpy.ndarray
        ``(n,)`` sample times in s.
    states : numpy.ndarray
        ``(B, 8, n)``: ``x, y, thx, thy, x', y', thx', thy'``.
    command : numpy.ndarray
        ``(B, 2, n)`` commanded velocities in m/s.
    rope_length, rope_rate : numpy.ndarray
        ``(B, n)``.
    force : numpy.ndarray or None
        ``(B, 2, n)`` servo forces for ``drive="force"``.
    cranes : tuple of Crane2D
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
    cranes: tuple[Crane2D, ...]
    model: str
    drive: str
    substeps: int
    target: NDArray[np.float64]
    settle_tolerance: float
    metrics: dict[str, NDArray[np.float64]]

    def __len__(self) -> int:
        return int(self.states.shape[0])

    def __repr__(self) -> str:
        return (f"CraneBatchResponse({len(self)} moves, {self.time.size} samples, "
                f"model={self.model!r}, drive={self.drive!r}, substeps={self.substeps})")

    @property
    def angles(self) -> NDArray[np.float64]:
        """``(B, 2, n)`` swing angles in rad."""
        return self.states[:, 2:4]

    @property
    def payload(self) -> NDArray[np.float64]:
        """``(B, 3, n)`` payload positions in m."""
        return _payload(self.states[:, 0:2], self.states[:, 2:4], self.rope_length)

    def response(self, index: int) -> CraneResponse:
        """The move `index` as a :class:`CraneResponse`."""
        i = check.integer("index", index, -len(self), len(self) - 1)
        s = self.states[i]
        return CraneResponse(
            self.time, self.command[i], s[0:2], s[4:6], s[2:4], s[6:8], self.rope_length[i],
            self.rope_rate[i], None if self.force is None else self.force[i], self.cranes[i],
            self.model, self.drive, (float(self.target[i, 0]), float(self.target[i, 1])),
            self.settle_tolerance, **{k: float(v[i]) for k, v in self.metrics.items()})


# ---------------------------------------------------------------------------------------------
# simulation


def _check_common(model: str, drive: str, fs: float, settle_tolerance: float
                  ) -> tuple[str, str, float, float]:
    return (check.choice("model", model, _MODELS), check.choice("drive", drive, _DRIVES),
            check.positive("fs", fs), check.positive("settle_tolerance", settle_tolerance))


def _period_samples(length: Any, gravity: Any, fs: float) -> Any:
    """Samples in one small-swing period of a rope of `length` (rounded up)."""
    return np.ceil(2 * np.pi * np.sqrt(np.asarray(length) / gravity) * fs).astype(np.int64)


def _n_total(duration: float | None, n_command: int, fs: float, longest_rope: float,
             gravity: float) -> int:
    if duration is None:
        period = 2 * math.pi * math.sqrt(longest_rope / gravity)
        samples = n_command + math.ceil(max(3 * period, 5.0) * fs)
    else:
        samples = max(math.floor(check.positive("duration", duration) * fs + 1e-9) + 1, 2)
    # refuse before allocating: each sample holds 8 states per scenario
    check.sample_count(samples, "the simulation")
    return samples


def simulate_crane(crane: Crane2D, velocity_x: ArrayLike, velocity_y: ArrayLike | None = None,
                   fs: float = 100.0, *, model: str = "nonlinear", drive: str = "kinematic",
                   rope: Any = None, duration: float | None = None,
                   initial_swing: tuple[float, float] = (0.0, 0.0),
                   kp: Any = None, kd: Any = None, servo_frequency: float = 5.0,
                   servo_damping: float = 1.0, settle_tolerance: float = 0.01,
                   rtol: float = 1e-10, atol: float = 1e-12) -> CraneResponse:
    """Simulate one crane move with ``scipy.integrate.solve_ivp`` (tight tolerances).

    The command is integrated piece by piece between the samples where its acceleration
    changes (the right-hand side is smooth on each piece), so the adaptive steps never straddle
    a jump.

    Parameters
    ----------
    crane : Crane2D
        The crane.
    velocity_x : array_like
        Commanded X trolley velocity in m/s, sampled at `fs`, linear between samples; the
        trolley stops after the last sample.
    velocity_y : array_like, optional
        Commanded Y velocity (default: no Y motion).
    fs : float, optional
        Sampling rate of the commands and of the result in Hz, > 0.
    model : {"nonlinear", "linear"}
        Eq. (1)-(4) or the linearized eq. (5)-(8) (module docstring).
    drive : {"kinematic", "force"}
        The trolley follows the command exactly, or a PD servo drives it with forces.
    rope : Hoist, SampledRope or array_like, optional
        A rope-length profile (an array is sampled at `fs`); default the crane's constant length.
    duration : float, optional
        Simulated time in s; default the command plus max(3 swing periods, 5 s).
    initial_swing : tuple of float, optional
        ``(thx, thy)`` at t = 0 in rad (at rest).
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
    model, drive, fs, tol = _check_common(model, drive, fs, settle_tolerance)
    profile = _rope_profile(rope, fs)
    longest = crane.rope_length if profile is None else profile.longest
    n_cmd = max(np.size(velocity_x), 0 if velocity_y is None else np.size(velocity_y)) + 1
    n = _n_total(duration, n_cmd, fs, longest, crane.gravity)
    cmd = _commands(velocity_x, velocity_y, fs, n)
    cmd = _Command(fs, cmd.velocity[:, :n], cmd.acceleration[:, :n - 1],
                   cmd.position[:, :n])
    th0 = check.finite_array("initial_swing", initial_swing, ndim=1)
    if th0.size != 2:
        raise check.ParameterError("initial_swing must be a pair (thx, thy)")
    masses = np.array([crane.trolley_mass_x, crane.trolley_mass_y]) + crane.payload_mass
    kpa, kda = _servo_gains(masses, kp, kd, servo_frequency, servo_damping)
    rtol, atol = check.positive("rtol", rtol), check.positive("atol", atol)
    p = _params(crane)
    t = np.arange(n) / fs
    rope_fn = (lambda _t: (crane.rope_length, 0.0, 0.0)) if profile is None else \
        (lambda tt: tuple(float(v) for v in profile(tt)))
    force_drive = drive == "force"

    def rhs_piece(k0: int) -> Any:
        t0 = k0 / fs
        v0x, v0y = float(cmd.velocity[0, k0]), float(cmd.velocity[1, k0])
        ax_c, ay_c = float(cmd.acceleration[0, k0]), float(cmd.acceleration[1, k0])
        x0, y0 = float(cmd.position[0, k0]), float(cmd.position[1, k0])
        kpx, kpy, kdx, kdy = float(kpa[0]), float(kpa[1]), float(kda[0]), float(kda[1])

        def rhs(tt: float, s: NDArray[np.float64]) -> list[float]:
            x, y, thx, thy, vx, vy, wx, wy = s.tolist()
            r = rope_fn(tt)
            swing = (thx, thy, wx, wy)
            if force_drive:
                tau = tt - t0
                fx = kpx * (x0 + v0x * tau + 0.5 * ax_c * tau * tau - x) + kdx * (
                    v0x + ax_c * tau - vx)
                fy = kpy * (y0 + v0y * tau + 0.5 * ay_c * tau * tau - y) + kdy * (
                    v0y + ay_c * tau - vy)
                ax, ay = _trolley_from_force(p, model, swing, (fx, fy), r)
            else:
                ax, ay = ax_c, ay_c
            tx, ty = _swing(p, model, swing, (ax, ay), r)
            return [vx, vy, wx, wy, ax, ay, tx, ty]

        return rhs

    acc = cmd.acceleration
    scale = max(float(np.abs(acc).max()), 1e-300)
    jumps = np.flatnonzero(np.any(np.abs(np.diff(acc, axis=-1)) > 1e-12 * scale, axis=0)) + 1
    cuts = set(jumps.tolist()) | {0, n - 1}
    if isinstance(profile, Hoist):
        cuts |= {min(round(b * fs), n - 1) for b in profile.breakpoints}
    edges = sorted(cuts)
    y = np.zeros((8, n))
    state = np.array([0.0, 0.0, th0[0], th0[1], 0, 0, 0, 0])
    y[:, 0] = state
    for a, b in itertools.pairwise(edges):
        sol = integrate.solve_ivp(rhs_piece(a), (t[a], t[b]), state, method="DOP853",
                                  t_eval=t[a:b + 1], rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{t[a]:g}, {t[b]:g}] s: {sol.message}")
        y[:, a:b + 1] = sol.y
        state = sol.y[:, -1]
    rl, rd, _ = (np.full(n, crane.rope_length), np.zeros(n), None) if profile is None else \
        profile(t)
    rl, rd = np.broadcast_to(rl, (n,)).astype(float), np.broadcast_to(rd, (n,)).astype(float)
    force = None
    if force_drive:
        force = (kpa[:, None] * (cmd.position - y[0:2]) + kda[:, None] * (cmd.velocity - y[4:6]))
    target = cmd.position[:, -1]
    m = _metrics(t, _last_moving(np.abs(cmd.velocity).max(axis=0)[None]), y.T[:, :, None],
                 rope=rl[:, None], target=target[None], tol=tol,
                 hold=np.array([_period_samples(longest, crane.gravity, fs)]))
    return CraneResponse(t, cmd.velocity, y[0:2], y[4:6], y[2:4], y[6:8], rl, rd, force, crane,
                         model, drive, (float(target[0]), float(target[1])), tol,
                         **{k: float(v[0]) for k, v in m.items()})


def _lean_rhs(y: NDArray[np.float64], acc_over_l: tuple[Any, Any], g_over_l: Any,
              dl_over_l: Any, *, linear: bool) -> NDArray[np.float64]:
    """Derivative of the batch swing state (see :func:`_kinematic_rk4`).

    `y` is ``(thx, thy, thx', thy')`` (linear) or ``(thx, thy, thx', thy', sx, sy, cx, cy)``
    (nonlinear), each row ``(B,)``; accelerations and gravity come divided by ``l``, `dl_over_l`
    is ``l' / l`` or None for a constant rope.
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
def _compiled() -> Any:
    """The extension holding the compiled crane kernel, or None (then numpy runs it)."""
    try:
        from inputshaping import _ishape_c
    except ImportError:
        return None
    return _ishape_c if hasattr(_ishape_c.lib, "ishape_crane_kinematic") else None


def _kinematic_rk4(out: NDArray[np.float64], acc: NDArray[np.float64], fs: float, *,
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
    :func:`_kinematic_compiled`; here the array operations are the cost.
    """
    n = acc.shape[0] + 1
    h = 1.0 / (fs * substeps)
    half, sixth = 0.5 * h, h / 6.0
    linear = model == "linear"
    th0 = out[0, 2:4]
    y = np.concatenate([th0, out[0, 6:8]] if linear else
                       [th0, out[0, 6:8], np.sin(th0), np.cos(th0)])

    def f(y: NDArray[np.float64], axs: Any, ays: Any, gl: Any, dlr: Any) -> Any:
        return _lean_rhs(y, (axs, ays), gl, dlr, linear=linear)

    def scaled(t: float, k: int) -> tuple[Any, Any, Any, Any]:
        rope, dl, _ = _quintic(t, *hoist)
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


def _kinematic_compiled(ext: Any, out: NDArray[np.float64], vrows: NDArray[np.float64],
                        th0: NDArray[np.float64], fs: float, *, substeps: int, g: Any,
                        rope: NDArray[np.float64], hoisting: bool, model: str) -> None:
    """Fill the time-major states ``(n, 8, B)`` of the kinematic drive in C.

    `vrows` ``(2, B, n)`` are the velocity commands, `th0` ``(2, B)`` the initial angles,
    `rope` ``(4, B)`` the rows l0, l1, start time and duration of the hoists. The kernel
    (``_kernels/crane_rk4.c``) does what the numpy path of :func:`simulate_crane_batch` does
    (trapezoidal trolley position, then :func:`_kinematic_rk4`) with the same operations in
    the same order, scenario by scenario in blocks: the same numbers without the array
    overhead and the large temporaries.
    """
    n, _, bsz = out.shape
    linear = model == "linear"
    y0 = np.concatenate([th0, np.zeros((2, bsz))] if linear else
                        [th0, np.zeros((2, bsz)), np.sin(th0), np.cos(th0)])
    buf = functools.partial(ext.ffi.from_buffer, "double[]")
    arrays = [np.ascontiguousarray(a, dtype=np.float64)
              for a in (vrows, y0, np.broadcast_to(g, (bsz,)), rope)]
    ext.lib.ishape_crane_kinematic(buf(out, require_writable=True), buf(arrays[0]),
                                   buf(arrays[1]), n, bsz, fs, substeps, int(linear),
                                   int(hoisting), buf(arrays[2]), buf(arrays[3]))


def simulate_crane_batch(cranes: Crane2D | Sequence[Crane2D], velocity_x: Any,
                         velocity_y: Any = None, fs: float = 100.0, *,
                         model: str = "nonlinear", drive: str = "kinematic",
                         hoists: Sequence[Hoist | None] | Hoist | None = None,
                         duration: float | None = None, substeps: int | None = None,
                         initial_swing: ArrayLike = (0.0, 0.0), kp: Any = None,
                         kd: Any = None, servo_frequency: float = 5.0,
                         servo_damping: float = 1.0,
                         settle_tolerance: float = 0.01) -> CraneBatchResponse:
    """Simulate many crane moves at once with a vectorized fixed-step RK4 integrator.

    All scenarios share one time grid; RK4 takes `substeps` steps per sample interval, aligned
    with the samples, so the piecewise-constant command acceleration never changes inside a
    step. The default `substeps` keeps the phase advance per step of the fastest dynamics
    (shortest rope, or the servo for ``drive="force"``) below 0.06 rad; on 20 s moves with
    swings of about 10 degrees that agrees with :func:`simulate_crane` to better than 1e-6 rad
    (measured 2.5e-7 to 6e-7 rad for ropes of 0.3-1.2 m at 100 Hz: one step per sample);
    ``substeps=2`` takes twice as long and gives about 2e-8 rad. The kinematic drive runs in a
    compiled kernel of the C extension when it is built (the same arithmetic as the numpy
    loop, which is the fallback without it).

    Parameters
    ----------
    cranes : Crane2D or sequence of Crane2D
        One crane for every scenario, or one per scenario.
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
    hoists : Hoist or sequence of (Hoist or None), optional
        Rope-length profiles (one shared, or one per scenario; None: constant rope).
    duration : float, optional
        Simulated time in s; default the longest command plus max(3 swing periods, 5 s).
    substeps : int, optional
        RK4 steps per sample interval, >= 1.
    initial_swing : array_like, optional
        ``(thx, thy)`` at t = 0 in rad, or ``(B, 2)``.
    kp, kd : float or pair of float, optional
        Servo gains (see :func:`simulate_crane`).
    servo_frequency : float, optional
        Default servo bandwidth in Hz.
    servo_damping : float, optional
        Default servo damping ratio.
    settle_tolerance : float, optional
        Radius in m for the settling times.

    Returns
    -------
    CraneBatchResponse
        States of every scenario and their metrics.
    """
    model, drive, fs, tol = _check_common(model, drive, fs, settle_tolerance)
    vx = _velocity_array("velocity_x", velocity_x, batch=True)
    vy = None if velocity_y is None else _velocity_array("velocity_y", velocity_y, batch=True)
    rows_x = vx.shape[0] if vx.ndim == 2 else 1
    rows_y = vy.shape[0] if vy is not None and vy.ndim == 2 else 1
    if 1 not in (rows_x, rows_y) and rows_x != rows_y:
        raise check.ParameterError(f"velocity_x and velocity_y must hold the same number of "
                                   f"scenarios, got {rows_x} and {rows_y}")
    b_cmd = max(rows_x, rows_y)
    if isinstance(cranes, Crane2D):
        crane_list = (cranes,)
    else:
        crane_list = tuple(cranes)
        if not crane_list or not all(isinstance(c, Crane2D) for c in crane_list):
            raise check.ParameterError("cranes must be a Crane2D or a non-empty sequence of them")
    hoist_list: tuple[Hoist | None, ...]
    if hoists is None or isinstance(hoists, Hoist):
        hoist_list = (hoists,)
    else:
        hoist_list = tuple(hoists)
        if not all(h is None or isinstance(h, Hoist) for h in hoist_list):
            raise check.ParameterError("hoists must be Hoist objects or None")
    sizes = {len(crane_list), len(hoist_list), b_cmd} - {1}
    if len(sizes) > 1:
        raise check.ParameterError(f"cranes, hoists and commands disagree on the number of "
                                   f"scenarios: {sorted(sizes)}")
    bsz = sizes.pop() if sizes else 1
    crane_list = crane_list * bsz if len(crane_list) == 1 else crane_list
    hoist_list = hoist_list * bsz if len(hoist_list) == 1 else hoist_list

    col = np.array([[c.trolley_mass_x, c.trolley_mass_y, c.payload_mass, c.rope_length,
                     c.gravity] for c in crane_list]).T
    p = _Params(col[0], col[1], col[2], col[4])
    l0 = np.array([c.rope_length if h is None else h.start_length
                   for c, h in zip(crane_list, hoist_list, strict=True)])
    l1 = np.array([c.rope_length if h is None else h.end_length
                   for c, h in zip(crane_list, hoist_list, strict=True)])
    h0 = np.array([0.0 if h is None else h.start_time for h in hoist_list])
    hd = np.array([1.0 if h is None else h.duration for h in hoist_list])
    hoisting = bool(np.any(l0 != l1))

    n_cmd = max(vx.shape[-1], 0 if vy is None else vy.shape[-1]) + 1
    longest = float(np.maximum(l0, l1).max())
    n = _n_total(duration, n_cmd, fs, longest, float(col[4].max()))
    # commands in rows (axis, scenario, time): the sums over time run on contiguous memory
    vrows = np.zeros((2, bsz, n))
    for axis, cmd_rows in enumerate((vx, vy)):
        if cmd_rows is not None:
            rows = np.atleast_2d(cmd_rows)[:, :n]
            vrows[axis, :, :rows.shape[1]] = rows
    moving = vrows[..., :min(n, n_cmd)]  # zeros after the commands: the same last index
    last = _last_moving(np.maximum(np.abs(moving[0]), np.abs(moving[1])))
    masses = col[0:2] + col[2]
    kpa, kda = _servo_gains(masses, kp, kd, servo_frequency, servo_damping)
    th0 = check.finite_array("initial_swing", initial_swing)
    if th0.shape not in ((2,), (bsz, 2)):
        raise check.ParameterError(f"initial_swing must be (thx, thy) or ({bsz}, 2)")

    shortest = float(np.minimum(l0, l1).min())
    w_fast = math.sqrt(float(col[4].max()) / shortest)
    if drive == "force":
        # fastest root of the servo loop s^2 + (kd / M) s + kp / M on the trolley alone
        b, c = kda / masses, kpa / masses
        roots = np.abs(0.5 * (b + np.sqrt((b * b - 4 * c).astype(complex))))
        w_fast = max(w_fast, float(roots.max()))
    if substeps is None:
        substeps = max(1, math.ceil(w_fast / (fs * _RK4_PHASE)))
    substeps = check.integer("substeps", substeps, 1)
    h = 1.0 / (fs * substeps)

    def rope_at(tt: float) -> tuple[Any, Any, Any]:
        if not hoisting:
            return l0, 0.0, 0.0
        return _quintic(tt, l0, l1, h0, hd)

    def deriv(tt: float, s: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        """Right-hand side under the servo forces (``drive="force"``)."""
        r = rope_at(tt)
        swing = (s[2], s[3], s[6], s[7])
        tau = tt - k / fs
        xc = pos[k] + v[k] * tau + 0.5 * acc[k] * tau * tau
        vc = v[k] + acc[k] * tau
        fx = kpa[0] * (xc[0] - s[0]) + kda[0] * (vc[0] - s[4])
        fy = kpa[1] * (xc[1] - s[1]) + kda[1] * (vc[1] - s[5])
        ax, ay = _trolley_from_force(p, model, swing, (fx, fy), r)
        tx, ty = _swing(p, model, swing, (ax, ay), r)
        return np.stack([s[4], s[5], s[6], s[7], ax, ay, tx, ty])

    command = vrows.transpose(1, 0, 2)
    th0_rows = np.broadcast_to(th0.T if th0.ndim == 2 else th0[:, None], (2, bsz))
    g = p.g if np.ptp(p.g) > 0 else float(p.g[0])
    # the states are time-major (n, 8, B): each RK4 step reads and writes contiguous rows
    out = np.empty((n, 8, bsz))
    ext = _compiled() if drive == "kinematic" else None
    if ext is not None:
        # the same computation as the numpy path below, in C
        _kinematic_compiled(ext, out, vrows, th0_rows, fs, substeps=substeps, g=g,
                            rope=np.stack([l0, l1, h0, hd]), hoisting=hoisting, model=model)
        target = out[-1, 0:2].T.copy()
    else:
        prows = np.empty_like(vrows)
        prows[..., 0] = 0.0
        np.cumsum(0.5 * (vrows[..., 1:] + vrows[..., :-1]), axis=-1, out=prows[..., 1:])
        prows[..., 1:] /= fs
        target = prows[:, :, -1].T.copy()
        out[:, 0:2] = prows.transpose(2, 0, 1)
        out[:, 4:6] = vrows.transpose(2, 0, 1)
        pos, v = out[:, 0:2], out[:, 4:6]
        acc = np.ascontiguousarray((np.diff(vrows, axis=-1) * fs).transpose(2, 0, 1))
        out[0, 2:4] = th0_rows
        out[0, 6:8] = 0.0
    if drive == "kinematic" and ext is None:
        # the trolley is known exactly; only the swing is integrated (a lean loop: speed)
        _kinematic_rk4(out, acc, fs, substeps=substeps, g=g, length=l0,
                       hoist=(l0, l1, h0, hd) if hoisting else None, model=model)
    elif drive == "force":
        pos, v = pos.copy(), v.copy()  # the commands; out[:, 0:2] and [:, 4:6] get the states
        out[0, 0:2], out[0, 4:6] = 0.0, 0.0
        s = out[0].copy()
        for k in range(n - 1):
            t0 = k / fs
            for j in range(substeps):
                tt = t0 + j * h
                k1 = deriv(tt, s, k)
                k2 = deriv(tt + 0.5 * h, s + 0.5 * h * k1, k)
                k3 = deriv(tt + 0.5 * h, s + 0.5 * h * k2, k)
                k4 = deriv(tt + h, s + h * k3, k)
                s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            out[k + 1] = s
    t = np.arange(n) / fs
    if hoisting:
        rl, rd, _ = _quintic(t[:, None], l0, l1, h0, hd)
    else:
        rl, rd = np.broadcast_to(l0, (n, bsz)), np.broadcast_to(0.0, (n, bsz))
    force = None
    if drive == "force":
        force = (kpa[None] * (pos - out[:, 0:2]) + kda[None] * (v - out[:, 4:6])).transpose(2, 1,
                                                                                            0)
    m = _metrics(t, last, out, rope=rl,
                 target=target, tol=tol,
                 hold=_period_samples(np.maximum(l0, l1), col[4], fs))
    return CraneBatchResponse(t, out.transpose(2, 1, 0), command, rl.T, rd.T,
                              force, crane_list, model, drive, substeps, target, tol, m)
