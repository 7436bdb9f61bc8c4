r"""The 2-axis overhead crane model: its equations of motion, nonlinear and linearized.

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

Angles are in radians everywhere (degrees only in plots).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check

__all__ = ["MODELS", "Crane2D", "CraneDynamics", "generalized_accelerations", "sin_cos"]

# the equations a simulation can use: eq. (1)-(4) or the linearized eq. (5)-(8)
MODELS = ("nonlinear", "linear")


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

    # pairs of swing angles after the trolley's (x, y) in a simulation's state
    n_angles = 2

    def __post_init__(self) -> None:
        for name in ("trolley_mass_x", "trolley_mass_y", "payload_mass", "rope_length",
                     "gravity"):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))
        # a pendulum outside the frequencies the designs accept cannot be shaped or simulated
        # (a 1e-310 m rope swings at 1e154 Hz: the integrator's angles overflow)
        f = self.natural_frequency
        if not check.MIN_FREQUENCY <= f <= check.MAX_FREQUENCY:
            shortest, longest = (self.gravity / (2 * math.pi * x) ** 2
                                 for x in (check.MAX_FREQUENCY, check.MIN_FREQUENCY))
            raise check.ParameterError(
                f"rope_length must be in [{shortest:.3g}, {longest:.3g}] m (a pendulum of "
                f"{check.MIN_FREQUENCY:g} to {check.MAX_FREQUENCY:g} Hz), got "
                f"{self.rope_length:g} m ({f:.3g} Hz)")

    @property
    def natural_frequency(self) -> float:
        """Small-swing pendulum frequency ``sqrt(g / l) / (2 pi)`` in Hz."""
        return math.sqrt(self.gravity / self.rope_length) / (2 * math.pi)

    def swing_period(self, rope_length: ArrayLike | None = None) -> Any:
        """Small-swing period in s with a rope of `rope_length` m (default the crane's)."""
        return self.dynamics().swing_period(self.rope_length if rope_length is None
                                            else rope_length)

    @property
    def drive_masses(self) -> NDArray[np.float64]:
        """Mass each drive's servo moves, ``(Mx + m, My + m)`` in kg."""
        return np.array([self.trolley_mass_x, self.trolley_mass_y]) + self.payload_mass

    def with_rope_length(self, rope_length: float) -> Crane2D:
        """The same crane with another rope length in m."""
        return Crane2D(self.trolley_mass_x, self.trolley_mass_y, self.payload_mass,
                       rope_length, self.gravity)

    def dynamics(self) -> CraneDynamics:
        """The equations of motion with this crane's parameters (what a simulation calls)."""
        return CraneDynamics(self.trolley_mass_x, self.trolley_mass_y, self.payload_mass,
                             self.gravity)

    @staticmethod
    def payload_position(trolley: NDArray[np.float64], angles: NDArray[np.float64],
                         rope: NDArray[np.float64]) -> NDArray[np.float64]:
        """Payload position ``(px, py, pz)`` in m from trolley, swing and rope length.

        Parameters
        ----------
        trolley : numpy.ndarray
            ``(..., 2, n)`` trolley positions in m.
        angles : numpy.ndarray
            ``(..., 2, n)`` swing angles ``(thx, thy)`` in rad.
        rope : numpy.ndarray
            Rope lengths in m, broadcast against ``(..., n)``.

        Returns
        -------
        numpy.ndarray
            ``(..., 3, n)``.
        """
        px, py = Crane2D.payload_horizontal(trolley, angles, rope)
        thx, thy = angles[..., 0, :], angles[..., 1, :]
        return np.stack([px, py, -rope * np.cos(thx) * np.cos(thy)], axis=-2)

    @staticmethod
    def payload_horizontal(trolley: NDArray[np.float64], angles: NDArray[np.float64],
                           rope: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """Payload position ``(px, py)`` seen from above, in m (the settling metrics' need).

        Parameters
        ----------
        trolley, angles, rope : numpy.ndarray
            As in :meth:`payload_position`.

        Returns
        -------
        tuple of numpy.ndarray
            ``(px, py)``, each ``(..., n)``.
        """
        thx, thy = angles[..., 0, :], angles[..., 1, :]
        return (trolley[..., 0, :] + rope * np.sin(thx) * np.cos(thy),
                trolley[..., 1, :] + rope * np.sin(thy))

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
        return generalized_accelerations(self, state, force, model, rope)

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
class CraneDynamics:
    """The equations of motion of :class:`Crane2D`, on floats or on arrays.

    The interface a simulation uses (:func:`~inputshaping.crane.simulate_crane` and the force
    drive of :func:`~inputshaping.crane.simulate_crane_batch`): the swing accelerations under
    a trolley acceleration, and the trolley accelerations under drive forces. The parameters
    are floats (one crane) or ``(B,)`` arrays (one per scenario, see :meth:`stack`).

    Parameters
    ----------
    trolley_mass_x, trolley_mass_y, payload_mass : float or numpy.ndarray
        Masses in kg (as :class:`Crane2D`).
    gravity : float or numpy.ndarray
        Gravitational acceleration in m/s^2.
    """

    trolley_mass_x: Any
    trolley_mass_y: Any
    payload_mass: Any
    gravity: Any

    @classmethod
    def stack(cls, cranes: Sequence[Crane2D]) -> CraneDynamics:
        """The dynamics of many cranes at once, each parameter a ``(B,)`` array.

        Parameters
        ----------
        cranes : sequence of Crane2D
            One per scenario.

        Returns
        -------
        CraneDynamics
        """
        col = np.array([[c.trolley_mass_x, c.trolley_mass_y, c.payload_mass, c.gravity]
                        for c in cranes]).T
        return cls(col[0], col[1], col[2], col[3])

    def swing_period(self, length: Any) -> Any:
        """Small-swing period in s with ropes of `length` m (one per scenario)."""
        return 2 * np.pi * np.sqrt(np.asarray(length) / self.gravity)

    def fastest_swing(self, length: Any) -> Any:
        """Small-swing angular frequency in rad/s with ropes of `length` m."""
        return np.sqrt(self.gravity / np.asarray(length))

    def swing_acceleration(self, model: str, swing: tuple[Any, ...],
                           trolley_acc: tuple[Any, Any], rope: tuple[Any, ...]
                           ) -> tuple[Any, Any]:
        """Swing accelerations ``(thx'', thy'')`` from eq. (3)-(4) (or (6), (8)).

        Parameters
        ----------
        model : {"nonlinear", "linear"}
            The equations (not checked: a simulation checks it once).
        swing : tuple
            ``(thx, thy, thx', thy')``.
        trolley_acc : tuple
            ``(x'', y'')``.
        rope : tuple
            ``(l, l', l'')``.

        Returns
        -------
        tuple
            ``(thx'', thy'')``, floats or arrays like the inputs.
        """
        thx, thy, wx, wy = swing
        ax, ay = trolley_acc
        l, dl = rope[0], rope[1]  # noqa: E741
        g = self.gravity
        if model == "linear":
            return (-(ax + g * thx + 2 * dl * wx) / l, -(ay + g * thy + 2 * dl * wy) / l)
        sx, cx, sy, cy = sin_cos(thx, thy)
        tx = -(cx * ax + g * sx - 2 * l * sy * wx * wy + 2 * dl * cy * wx) / (l * cy)
        ty = -(cy * ay - sx * sy * ax + g * cx * sy + l * sy * cy * wx * wx + 2 * dl * wy) / l
        return tx, ty

    def trolley_acceleration(self, model: str, swing: tuple[Any, ...], force: tuple[Any, Any],
                             rope: tuple[Any, ...]) -> tuple[Any, Any]:
        """Trolley accelerations ``(x'', y'')`` under drive forces (the module's 2 x 2 system).

        Parameters
        ----------
        model : {"nonlinear", "linear"}
            The equations (not checked).
        swing : tuple
            ``(thx, thy, thx', thy')``.
        force : tuple
            ``(fx, fy)`` in N.
        rope : tuple
            ``(l, l', l'')``.

        Returns
        -------
        tuple
            ``(x'', y'')``.
        """
        thx, thy, wx, wy = swing
        fx, fy = force
        l, ddl = rope[0], rope[2]  # noqa: E741
        mx, my, m, g = self.trolley_mass_x, self.trolley_mass_y, self.payload_mass, self.gravity
        if model == "linear":
            return fx / (mx + m), fy / (my + m)
        sx, cx, sy, cy = sin_cos(thx, thy)
        ex, ey = sx * cy, sy
        c = ddl - l * (cy * cy * wx * wx + wy * wy) - g * cx * cy
        bx, by = fx - m * ex * c, fy - m * ey * c
        a11, a22, a12 = mx + m * ex * ex, my + m * ey * ey, m * ex * ey
        det = a11 * a22 - a12 * a12
        return (a22 * bx - a12 * by) / det, (a11 * by - a12 * bx) / det

    def drive_accelerations(self, model: str, swing: tuple[Any, ...], force: tuple[Any, Any],
                            rope: tuple[Any, ...]) -> tuple[Any, ...]:
        """Trolley then swing accelerations under drive forces: ``(x'', y'', thx'', thy'')``.

        :meth:`trolley_acceleration`, then :meth:`swing_acceleration` at those trolley
        accelerations (the interface the double pendulum shares, which builds its system once).

        The arguments are those of :meth:`trolley_acceleration`; returns
        ``(x'', y'', thx'', thy'')``.
        """
        trolley = self.trolley_acceleration(model, swing, force, rope)
        return (*trolley, *self.swing_acceleration(model, swing, trolley, rope))


def generalized_accelerations(crane: Any, state: ArrayLike, force: ArrayLike, model: str,
                              rope: ArrayLike | None) -> NDArray[np.float64]:
    """Trolley then swing accelerations of any crane model (its ``accelerations``).

    Parameters
    ----------
    crane : Crane2D or DoublePendulumCrane
        The model (its ``dynamics()``, ``n_angles`` and ``rope_length``).
    state : array_like
        ``(x, y, angles..., x', y', rates...)``, shape ``(4 + 2 n_angles, ...)``.
    force : array_like
        ``(fx, fy)`` in N.
    model : {"nonlinear", "linear"}
        The equations.
    rope : array_like or None
        ``(l, l', l'')`` of the hoisted rope, or None for the constant ``rope_length``.

    Returns
    -------
    numpy.ndarray
        ``(2 + n_angles, ...)``.
    """
    model = check.choice("model", model, MODELS)
    s = np.asarray(state, dtype=float)
    fx, fy = np.asarray(force, dtype=float)
    r = (crane.rope_length, 0.0, 0.0) if rope is None else tuple(rope)
    dyn = crane.dynamics()
    k = crane.n_angles
    swing = (*s[2:2 + k], *s[4 + k:])
    return np.array(dyn.drive_accelerations(model, swing, (fx, fy), r))


def sin_cos(thx: Any, thy: Any) -> tuple[Any, Any, Any, Any]:
    """``(sin thx, cos thx, sin thy, cos thy)`` of two angles, floats or arrays.

    Shared by the single and the double pendulum's equations. On floats (the right-hand side
    solve_ivp calls) it uses :mod:`math`, whose scalar calls cost less than numpy's.

    Parameters
    ----------
    thx, thy : float or numpy.ndarray
        Angles in rad.

    Returns
    -------
    tuple
        ``(sx, cx, sy, cy)``.

    Examples
    --------
    >>> sin_cos(0.0, 0.0)
    (0.0, 1.0, 0.0, 1.0)
    """
    if isinstance(thx, float):
        return math.sin(thx), math.cos(thx), math.sin(thy), math.cos(thy)
    return np.sin(thx), np.cos(thx), np.sin(thy), np.cos(thy)
