"""The 2-axis overhead crane: model, rope profiles, simulation of one move or many, metrics.

One file per idea:

- :mod:`.model`: :class:`Crane2D` and its equations of motion (:class:`CraneDynamics`);
- :mod:`.double`: the hook-and-payload double pendulum, :class:`DoublePendulumCrane` (with
  :class:`DoublePendulumDynamics`), its two mode frequencies in closed form;
- :mod:`.ropes`: rope-length profiles, :class:`Hoist` and :class:`SampledRope`;
- :mod:`.inputs`: what a run is given (checked options, sampled commands, servo gains, its
  length: :func:`swing_tail`);
- :mod:`.simulate`: one move with ``solve_ivp`` (:func:`simulate_crane`);
- :mod:`.batch`: many moves with a vectorized RK4, compiled for the kinematic drive
  (:func:`simulate_crane_batch`);
- :mod:`.metrics`: swing and settling metrics;
- :mod:`.results`: :class:`CraneResponse`, :class:`CraneBatchResponse` (drawn by
  :func:`inputshaping.plot.crane_response`).

A model is what the simulations ask of :class:`Crane2D`: ``dynamics()`` (swing accelerations
under a trolley acceleration, trolley accelerations under forces), ``drive_masses``,
``payload_position``, ``rope_length``, ``gravity``, ``n_angles`` (angles in the state),
``swing_period``; the double pendulum is one more file providing the same.

Angles are in radians everywhere (degrees only in plots).
"""

from inputshaping.crane.batch import rk4_substeps, simulate_crane_batch
from inputshaping.crane.double import DoublePendulumCrane, DoublePendulumDynamics
from inputshaping.crane.inputs import swing_tail
from inputshaping.crane.model import Crane2D, CraneDynamics
from inputshaping.crane.results import CraneBatchResponse, CraneResponse
from inputshaping.crane.ropes import Hoist, SampledRope
from inputshaping.crane.simulate import simulate_crane

__all__ = [
    "Crane2D",
    "CraneBatchResponse",
    "CraneDynamics",
    "CraneResponse",
    "DoublePendulumCrane",
    "DoublePendulumDynamics",
    "Hoist",
    "SampledRope",
    "rk4_substeps",
    "simulate_crane",
    "simulate_crane_batch",
    "swing_tail",
]
