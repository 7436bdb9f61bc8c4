r"""The hook-and-payload crane: a double pendulum under a 2-axis trolley, nonlinear and linear.

Model. Trolleys of masses ``Mx``, ``My`` as in :class:`~inputshaping.crane.model.Crane2D`; a
hook of mass ``m1`` hangs on the cable of length ``l1`` (constant, or a hoisting profile
``l1(t)``), and the payload of mass ``m2`` on rigging of constant length ``l2`` below the hook.
Generalized coordinates ``q = (x, y, a1, b1, a2, b2)``: each link's direction is
``e(a, b) = (sin a cos b, sin b, -cos a cos b)`` (the parametrization of ``Crane2D``, so ``a``
swings in the X-Z plane and ``b`` toward Y), and

    p1 = (x, y, 0) + l1 e(a1, b1)          (the hook)
    p2 = p1 + l2 e(a2, b2)                 (the payload).

With ``T = Mx x'^2 / 2 + My y'^2 / 2 + m1 |p1'|^2 / 2 + m2 |p2'|^2 / 2`` and
``V = g (m1 p1_z + m2 p2_z)``, Lagrange's equations are, with ``J_i = dp_i / dq`` and ``c_i``
the acceleration of mass ``i`` at ``q'' = 0``,

    M(q) q'' = (fx, fy, 0, 0, 0, 0) - sum_i m_i J_i^T (c_i - (0, 0, -g)),
    M(q) = diag(Mx, My, 0, 0, 0, 0) + sum_i m_i J_i^T J_i,

    c1 = l1'' e1 + 2 l1' (e1_a a1' + e1_b b1') + l1 h(e1, a1', b1'),   c2 = c1 + l2 h(e2, a2', b2'),

where ``h(e, a', b') = e_aa a'^2 + 2 e_ab a' b' + e_bb b'^2`` (second derivatives of ``e``).
For the kinematic drive (``x'', y''`` given) the 4 x 4 angle block of ``M`` is solved. Without
forces and with a constant cable the energy ``T + V`` is conserved.

Linearized (small angles and rates; ``l1, l1', l1''`` need not be small), each axis on its own,
with ``u`` the trolley acceleration, ``th1``, ``th2`` the cable and rigging angles of that axis
and ``M = m1 + m2``::

    M l1 th1'' + m2 l2 th2'' = -M (u + 2 l1' th1' + g th1)                      = r1
    l1 th1'' + l2 th2'' = -(u + l1'' th1 + 2 l1' th1' + (g - l1'') th2)          = r2

so ``th1'' = (r1 - m2 r2) / (m1 l1)`` and ``th2'' = (M r2 - r1) / (m1 l2)``. Under forces the
linear trolley sees ``(Mx + m1 + m2) x'' = fx`` (the swing's reaction neglected, as in the
linear ``Crane2D``). The two pendulum modes of the constant-length linear model solve
``m1 l1 l2 w^4 - M g (l1 + l2) w^2 + M g^2 = 0``: with ``R = m2 / m1``,

    w^2 = (g / 2) (1 + R) [(1/l1 + 1/l2) -+ sqrt((1/l1 + 1/l2)^2 - 4 / ((1 + R) l1 l2))].

States of a simulation: ``(x, y, a1, b1, a2, b2, x', y', a1', b1', a2', b2')``.
Angles are in radians everywhere (degrees only in plots).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import InitVar, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping._deprecation import renamed_keywords, warn_renamed
from inputshaping.crane.model import generalized_accelerations, sin_cos

__all__ = ["DoublePendulumCrane", "DoublePendulumDynamics", "double_pendulum_frequencies"]


@renamed_keywords(cable_length="rope_length")
def double_pendulum_frequencies(rope_length: Any, rigging_length: Any, mass_ratio: Any,
                                gravity: Any = 9.81) -> NDArray[np.float64]:
    """The two small-swing frequencies (Hz, ascending) of the hook-and-payload pendulum.

    Parameters
    ----------
    rope_length : float or array_like
        Trolley-to-hook cable length ``l1`` in m, > 0 (``cable_length=``: the deprecated
        spelling).
    rigging_length : float or array_like
        Hook-to-payload rigging length ``l2`` in m, > 0.
    mass_ratio : float or array_like
        Payload mass over hook mass ``R = m2 / m1``, > 0.
    gravity : float, optional
        Gravitational acceleration in m/s^2, > 0.

    Returns
    -------
    numpy.ndarray
        ``(2, ...)``: the low and the high mode frequency, broadcast over the inputs.

    Examples
    --------
    >>> [round(float(f), 4) for f in double_pendulum_frequencies(1.0, 1.0, 1.0)]
    [0.3815, 0.9211]
    """
    arrays = [check.finite_array(name, v) for name, v in (
        ("rope_length", rope_length), ("rigging_length", rigging_length),
        ("mass_ratio", mass_ratio), ("gravity", gravity))]
    for name, a in zip(("rope_length", "rigging_length", "mass_ratio", "gravity"), arrays,
                       strict=True):
        if np.any(a <= 0):
            raise check.ParameterError(f"{name} must be > 0")
    l1, l2, r, g = arrays
    s = 1 / l1 + 1 / l2
    root = np.sqrt(s * s - 4 / ((1 + r) * l1 * l2))
    w2 = 0.5 * g * (1 + r) * np.stack([s - root, s + root])
    return np.sqrt(w2) / (2 * math.pi)


@dataclass(frozen=True)
class DoublePendulumCrane:
    """A 2-axis overhead crane whose payload hangs on rigging below a hook.

    Parameters
    ----------
    trolley_mass_x : float
        Mass moved by the X drive in kg, > 0.
    trolley_mass_y : float
        Mass moved by the Y drive in kg, > 0.
    hook_mass : float
        Hook (block) mass in kg, > 0.
    payload_mass : float
        Payload mass in kg, > 0.
    rope_length : float
        Trolley-to-hook cable length in m, > 0 (the nominal length; a hoisting profile may
        override it): the rope a hoist moves, named as on :class:`Crane2D`.
    rigging_length : float
        Hook-to-payload rigging length in m, > 0 (constant).
    gravity : float
        Gravitational acceleration in m/s^2, > 0.
    cable_length : float, optional
        Deprecated spelling of `rope_length` (a DeprecationWarning); also readable as an
        attribute, with the same warning.

    Examples
    --------
    >>> c = DoublePendulumCrane(hook_mass=0.5, payload_mass=1.5, rope_length=0.8,
    ...                         rigging_length=0.3)
    >>> [round(float(f), 4) for f in c.natural_frequencies]
    [0.4882, 2.0778]
    """

    trolley_mass_x: float = 2.0
    trolley_mass_y: float = 1.0
    hook_mass: float = 0.5
    payload_mass: float = 1.5
    rope_length: float = 0.8
    rigging_length: float = 0.3
    gravity: float = 9.81
    cable_length: InitVar[float | None] = None

    # pairs of angles after the trolley's (x, y): the cable's, then the rigging's
    n_angles = 4

    def __post_init__(self, cable_length: float | None) -> None:
        if cable_length is not None:
            warn_renamed("cable_length", "rope_length", where="DoublePendulumCrane")
            object.__setattr__(self, "rope_length", cable_length)
        for name in ("trolley_mass_x", "trolley_mass_y", "hook_mass", "payload_mass",
                     "rope_length", "rigging_length", "gravity"):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))

    @property
    def mass_ratio(self) -> float:
        """Payload mass over hook mass."""
        return self.payload_mass / self.hook_mass

    @property
    def natural_frequencies(self) -> NDArray[np.float64]:
        """The two small-swing mode frequencies in Hz, ascending (the module's closed form)."""
        return self.frequencies_at(self.rope_length)

    def frequencies_at(self, rope_length: Any) -> NDArray[np.float64]:
        """Mode frequencies in Hz, ``(2, ...)``, with the cable at `rope_length` m."""
        return double_pendulum_frequencies(rope_length, self.rigging_length, self.mass_ratio,
                                           self.gravity)

    def swing_period(self, rope_length: ArrayLike | None = None) -> Any:
        """Period in s of the slow mode (the longest swing), at `rope_length` (m)."""
        return self.dynamics().swing_period(self.rope_length if rope_length is None
                                            else rope_length)

    @property
    def drive_masses(self) -> NDArray[np.float64]:
        """Mass each drive's servo moves, ``(Mx + m1 + m2, My + m1 + m2)`` in kg."""
        return np.array([self.trolley_mass_x, self.trolley_mass_y]) + (self.hook_mass
                                                                        + self.payload_mass)

    def with_rope_length(self, rope_length: float) -> DoublePendulumCrane:
        """The same crane with another cable length in m."""
        return DoublePendulumCrane(self.trolley_mass_x, self.trolley_mass_y, self.hook_mass,
                                   self.payload_mass, rope_length, self.rigging_length,
                                   self.gravity)

    def dynamics(self) -> DoublePendulumDynamics:
        """The equations of motion with this crane's parameters (what a simulation calls)."""
        return DoublePendulumDynamics.stack([self])

    def payload_position(self, trolley: NDArray[np.float64], angles: NDArray[np.float64],
                         rope: NDArray[np.float64], rigging: Any = None) -> NDArray[np.float64]:
        """Payload position ``(px, py, pz)`` in m from trolley, angles and cable length.

        Parameters
        ----------
        trolley : numpy.ndarray
            ``(..., 2, n)`` trolley positions in m.
        angles : numpy.ndarray
            ``(..., 4, n)``: ``(a1, b1, a2, b2)`` in rad.
        rope : numpy.ndarray
            Cable lengths in m, broadcast against ``(..., n)``.
        rigging : float or numpy.ndarray, optional
            Rigging lengths broadcast like `rope` (a batch of cranes); default this crane's.

        Returns
        -------
        numpy.ndarray
            ``(..., 3, n)``.
        """
        return np.stack(self._payload(trolley, angles, rope, rigging), axis=-2)

    def payload_horizontal(self, trolley: NDArray[np.float64], angles: NDArray[np.float64],
                           rope: NDArray[np.float64], rigging: Any = None
                           ) -> tuple[NDArray[np.float64], ...]:
        """Payload position ``(px, py)`` seen from above, in m (the settling metrics' need).

        Parameters
        ----------
        trolley, angles, rope, rigging : numpy.ndarray
            As in :meth:`payload_position`.

        Returns
        -------
        tuple of numpy.ndarray
            ``(px, py)``, each ``(..., n)``.
        """
        return self._payload(trolley, angles, rope, rigging)[:2]

    def _payload(self, trolley: Any, angles: Any, rope: Any, rigging: Any
                 ) -> tuple[Any, Any, Any]:
        l2 = self.rigging_length if rigging is None else rigging
        a1, b1, a2, b2 = (angles[..., k, :] for k in range(4))
        cb1, cb2 = np.cos(b1), np.cos(b2)
        return (trolley[..., 0, :] + rope * np.sin(a1) * cb1 + l2 * np.sin(a2) * cb2,
                trolley[..., 1, :] + rope * np.sin(b1) + l2 * np.sin(b2),
                -rope * np.cos(a1) * cb1 - l2 * np.cos(a2) * cb2)

    def accelerations(self, state: ArrayLike, force: ArrayLike = (0.0, 0.0), *,
                      model: str = "nonlinear", rope: ArrayLike | None = None
                      ) -> NDArray[np.float64]:
        """Generalized accelerations ``(x'', y'', a1'', b1'', a2'', b2'')`` under forces.

        Parameters
        ----------
        state : array_like
            ``(x, y, a1, b1, a2, b2, x', y', a1', b1', a2', b2')``, shape ``(12, ...)``.
        force : array_like, optional
            ``(fx, fy)`` in N, broadcast against ``state[0]``.
        model : {"nonlinear", "linear"}
            The Lagrange equations or their linearization.
        rope : array_like, optional
            ``(l1, l1', l1'')``; default the constant ``rope_length``.

        Returns
        -------
        numpy.ndarray
            Shape ``(6, ...)``.
        """
        return generalized_accelerations(self, state, force, model, rope)

    def energy(self, state: ArrayLike, rope: ArrayLike | None = None) -> NDArray[np.float64]:
        """Mechanical energy ``T + V`` in J (``V = 0`` at the trolley's height).

        Parameters
        ----------
        state : array_like
            ``(x, y, a1, b1, a2, b2, x', y', a1', b1', a2', b2')``, shape ``(12, ...)``.
        rope : array_like, optional
            ``(l1, l1')``; default the constant ``rope_length``.

        Returns
        -------
        numpy.ndarray
            Energy with the shape of ``state[0]``.
        """
        s = np.asarray(state, dtype=float)
        l1, dl1 = (self.rope_length, 0.0) if rope is None else rope[:2]
        e1, ea1, eb1 = _directions(s[2], s[3])[:3]
        e2, ea2, eb2 = _directions(s[4], s[5])[:3]
        v1 = [(s[6], s[7], 0.0)[k] + dl1 * e1[k] + l1 * (ea1[k] * s[8] + eb1[k] * s[9])
              for k in range(3)]
        v2 = [v1[k] + self.rigging_length * (ea2[k] * s[10] + eb2[k] * s[11]) for k in range(3)]
        z1 = l1 * e1[2]
        z2 = z1 + self.rigging_length * e2[2]
        m1, m2 = self.hook_mass, self.payload_mass
        return (0.5 * self.trolley_mass_x * s[6] ** 2 + 0.5 * self.trolley_mass_y * s[7] ** 2
                + 0.5 * m1 * sum(v * v for v in v1) + 0.5 * m2 * sum(v * v for v in v2)
                + self.gravity * (m1 * z1 + m2 * z2))


def _cable_length(self: DoublePendulumCrane) -> float:
    warn_renamed("cable_length", "rope_length", where="DoublePendulumCrane")
    return self.rope_length


# set after the class is made: in the class body it would be the InitVar's default
DoublePendulumCrane.cable_length = property(  # type: ignore[assignment]
    _cable_length, doc="Deprecated spelling of ``rope_length`` (m).")


def _directions(a: Any, b: Any) -> tuple[tuple[Any, Any, Any], ...]:
    """A link's direction ``e`` and its derivatives ``e_a``, ``e_b`` at angles ``(a, b)``."""
    sa, ca, sb, cb = sin_cos(a, b)
    return (sa * cb, sb, -ca * cb), (ca * cb, 0.0, sa * cb), (-sa * sb, cb, ca * sb)


def _curvature(a: Any, b: Any, wa: Any, wb: Any) -> tuple[Any, Any, Any]:
    """``e_aa wa^2 + 2 e_ab wa wb + e_bb wb^2``: the link's acceleration at zero ``q''``."""
    sa, ca, sb, cb = sin_cos(a, b)
    w2, cross = wa * wa + wb * wb, 2 * wa * wb
    return (-sa * cb * w2 - ca * sb * cross, -sb * wb * wb, ca * cb * w2 - sa * sb * cross)


@dataclass(frozen=True)
class DoublePendulumDynamics:
    """The equations of motion of :class:`DoublePendulumCrane`, on floats or on arrays.

    The interface of :class:`~inputshaping.crane.model.CraneDynamics`: a swing state is the
    tuple ``(a1, b1, a2, b2, a1', b1', a2', b2')``, the swing accelerations come back as a tuple
    of four. Parameters are ``(B,)`` arrays (one per scenario, see :meth:`stack`); the
    equations broadcast them against the states.

    Parameters
    ----------
    trolley_mass_x, trolley_mass_y, hook_mass, payload_mass : numpy.ndarray
        Masses in kg (as :class:`DoublePendulumCrane`).
    rigging_length : numpy.ndarray
        Rigging lengths in m.
    gravity : numpy.ndarray
        Gravitational acceleration in m/s^2.
    """

    trolley_mass_x: Any
    trolley_mass_y: Any
    hook_mass: Any
    payload_mass: Any
    rigging_length: Any
    gravity: Any

    @classmethod
    def stack(cls, cranes: Sequence[DoublePendulumCrane]) -> DoublePendulumDynamics:
        """The dynamics of many cranes at once, each parameter a ``(B,)`` array.

        Parameters
        ----------
        cranes : sequence of DoublePendulumCrane
            One per scenario.

        Returns
        -------
        DoublePendulumDynamics
        """
        col = np.array([[c.trolley_mass_x, c.trolley_mass_y, c.hook_mass, c.payload_mass,
                         c.rigging_length, c.gravity] for c in cranes]).T
        if col.shape[1] == 1:  # one crane: floats (the single run's right-hand side)
            return cls(*(float(v[0]) for v in col))
        return cls(*col)

    def swing_period(self, length: Any) -> Any:
        """Period in s of the slow mode with cables of `length` m (one per scenario)."""
        return 1.0 / self._frequencies(length)[0]

    def fastest_swing(self, length: Any) -> Any:
        """Angular frequency in rad/s of the fast mode with cables of `length` m."""
        return 2 * np.pi * self._frequencies(length)[1]

    def _frequencies(self, length: Any) -> NDArray[np.float64]:
        return double_pendulum_frequencies(length, self.rigging_length,
                                           np.divide(self.payload_mass, self.hook_mass),
                                           self.gravity)

    def _system(self, swing: tuple[Any, ...], rope: tuple[Any, ...]) -> tuple[Any, Any]:
        """Mass matrix ``(..., 6, 6)`` and right-hand side ``(..., 6)`` without forces.

        The module's ``J_i^T J_i`` and ``J_i^T (c_i - G)`` written out component by component
        (``e_a . e_a = cos(b)^2``, ``e_b . e_b = 1``, ``e_a . e_b = 0``): a few dozen array
        operations instead of matrix products of ``(..., 3, 6)`` stacks, the batch's cost.
        """
        a1, b1, a2, b2, wa1, wb1, wa2, wb2 = swing
        l1, dl1, ddl1 = rope
        m1, m2, l2, g = self.hook_mass, self.payload_mass, self.rigging_length, self.gravity
        mt = m1 + m2
        (e1, ea1, eb1), (_, ea2, eb2) = _directions(a1, b1), _directions(a2, b2)
        h1, h2 = _curvature(a1, b1, wa1, wb1), _curvature(a2, b2, wa2, wb2)
        # accelerations at q'' = 0 minus gravity's, of the hook (d1) and of the payload (d2)
        d1 = [ddl1 * e1[k] + 2 * dl1 * (ea1[k] * wa1 + eb1[k] * wb1) + l1 * h1[k]
              for k in range(3)]
        d1[2] = d1[2] + g
        d2 = [d1[k] + l2 * h2[k] for k in range(3)]
        f = [m1 * d1[k] + m2 * d2[k] for k in range(3)]
        shape = np.broadcast(a1, b1, a2, b2, wa1, wb1, wa2, wb2, l1, m1).shape
        mass = np.zeros((*shape, 6, 6))
        rhs = np.empty((*shape, 6))
        rhs[..., 0], rhs[..., 1] = -f[0], -f[1]
        rhs[..., 2] = -l1 * (ea1[0] * f[0] + ea1[2] * f[2])
        rhs[..., 3] = -l1 * (eb1[0] * f[0] + eb1[1] * f[1] + eb1[2] * f[2])
        rhs[..., 4] = -m2 * l2 * (ea2[0] * d2[0] + ea2[2] * d2[2])
        rhs[..., 5] = -m2 * l2 * (eb2[0] * d2[0] + eb2[1] * d2[1] + eb2[2] * d2[2])
        c12 = m2 * l1 * l2
        entries = {
            (0, 0): self.trolley_mass_x + mt, (1, 1): self.trolley_mass_y + mt,
            (0, 2): mt * l1 * ea1[0], (0, 3): mt * l1 * eb1[0], (1, 3): mt * l1 * eb1[1],
            (0, 4): m2 * l2 * ea2[0], (0, 5): m2 * l2 * eb2[0], (1, 5): m2 * l2 * eb2[1],
            (2, 2): mt * l1 * l1 * (ea1[0] ** 2 + ea1[2] ** 2),
            (3, 3): mt * l1 * l1, (4, 4): m2 * l2 * l2 * (ea2[0] ** 2 + ea2[2] ** 2),
            (5, 5): m2 * l2 * l2,
            (2, 4): c12 * (ea1[0] * ea2[0] + ea1[2] * ea2[2]),
            (2, 5): c12 * (ea1[0] * eb2[0] + ea1[2] * eb2[2]),
            (3, 4): c12 * (eb1[0] * ea2[0] + eb1[2] * ea2[2]),
            (3, 5): c12 * (eb1[0] * eb2[0] + eb1[1] * eb2[1] + eb1[2] * eb2[2]),
        }
        for (i, j), v in entries.items():
            mass[..., i, j] = v
            mass[..., j, i] = v
        return mass, rhs

    def _linear(self, swing: tuple[Any, ...], u: tuple[Any, Any], rope: tuple[Any, ...]
                ) -> tuple[Any, Any, Any, Any]:
        """The linearized angle accelerations ``(a1'', b1'', a2'', b2'')`` (module docstring)."""
        l1, dl1, ddl1 = rope
        m1, m2, l2, g = self.hook_mass, self.payload_mass, self.rigging_length, self.gravity
        mt = m1 + m2
        out = []
        for th1, th2, w1, acc in ((swing[0], swing[2], swing[4], u[0]),
                                  (swing[1], swing[3], swing[5], u[1])):
            r1 = -mt * (acc + 2 * dl1 * w1 + g * th1)
            r2 = -(acc + ddl1 * th1 + 2 * dl1 * w1 + (g - ddl1) * th2)
            out.append(((r1 - m2 * r2) / (m1 * l1), (mt * r2 - r1) / (m1 * l2)))
        (tx1, tx2), (ty1, ty2) = out
        return tx1, ty1, tx2, ty2

    def swing_acceleration(self, model: str, swing: tuple[Any, ...],
                           trolley_acc: tuple[Any, Any], rope: tuple[Any, ...]
                           ) -> tuple[Any, ...]:
        """Angle accelerations ``(a1'', b1'', a2'', b2'')`` under trolley accelerations.

        Parameters
        ----------
        model : {"nonlinear", "linear"}
            The equations (not checked: a simulation checks it once).
        swing : tuple
            ``(a1, b1, a2, b2, a1', b1', a2', b2')``.
        trolley_acc : tuple
            ``(x'', y'')``.
        rope : tuple
            ``(l1, l1', l1'')``.

        Returns
        -------
        tuple
            Four floats or arrays like the inputs.
        """
        if model == "linear":
            return self._linear(swing, trolley_acc, rope)
        return _swing_solve(self._system(swing, rope), trolley_acc, swing[0])

    def trolley_acceleration(self, model: str, swing: tuple[Any, ...], force: tuple[Any, Any],
                             rope: tuple[Any, ...]) -> tuple[Any, Any]:
        """Trolley accelerations ``(x'', y'')`` under drive forces.

        Parameters
        ----------
        model : {"nonlinear", "linear"}
            The equations (not checked).
        swing : tuple
            ``(a1, b1, a2, b2, a1', b1', a2', b2')``.
        force : tuple
            ``(fx, fy)`` in N.
        rope : tuple
            ``(l1, l1', l1'')``.

        Returns
        -------
        tuple
            ``(x'', y'')``.
        """
        fx, fy = force
        if model == "linear":
            mt = self.hook_mass + self.payload_mass
            return fx / (self.trolley_mass_x + mt), fy / (self.trolley_mass_y + mt)
        return _trolley_solve(self._system(swing, rope), force, swing[0])

    def drive_accelerations(self, model: str, swing: tuple[Any, ...], force: tuple[Any, Any],
                            rope: tuple[Any, ...]) -> tuple[Any, ...]:
        """Trolley then angle accelerations under drive forces, from one mass matrix.

        :meth:`trolley_acceleration`, then :meth:`swing_acceleration` at those trolley
        accelerations (the same numbers), building the system once.

        The arguments are those of :meth:`trolley_acceleration`; returns
        ``(x'', y'', a1'', b1'', a2'', b2'')``.
        """
        if model == "linear":
            trolley = self.trolley_acceleration(model, swing, force, rope)
            return (*trolley, *self._linear(swing, trolley, rope))
        system = self._system(swing, rope)
        trolley = _trolley_solve(system, force, swing[0])
        return (*trolley, *_swing_solve(system, trolley, swing[0]))


def _trolley_solve(system: tuple[Any, Any], force: tuple[Any, Any], like: Any
                   ) -> tuple[Any, Any]:
    """``(x'', y'')`` of the full 6 x 6 system ``(mass, rhs)`` under drive forces."""
    mass, rhs = system
    rhs = rhs.copy()
    rhs[..., 0] += force[0]
    rhs[..., 1] += force[1]
    acc = np.linalg.solve(mass, rhs[..., None])[..., 0]
    return _like(acc[..., 0], like), _like(acc[..., 1], like)


def _swing_solve(system: tuple[Any, Any], trolley_acc: tuple[Any, Any], like: Any
                 ) -> tuple[Any, ...]:
    """The four angle accelerations of the system ``(mass, rhs)`` at given trolley ones."""
    mass, rhs = system
    ax, ay = (np.asarray(v, dtype=float) for v in trolley_acc)
    b = rhs[..., 2:] - mass[..., 2:, 0] * ax[..., None] - mass[..., 2:, 1] * ay[..., None]
    acc = np.linalg.solve(mass[..., 2:, 2:], b[..., None])[..., 0]
    return tuple(_like(acc[..., k], like) for k in range(4))


def _like(value: NDArray[np.float64], template: Any) -> Any:
    # a float for solve_ivp's float right-hand side, arrays for the batch
    return float(value) if isinstance(template, float) else value
