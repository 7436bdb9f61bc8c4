r"""Time-varying shaping: shapers that follow a rope length l(t) while the crane hoists.

Impulse shapers. With a hoisting rope the payload's horizontal offset from the trolley,
``q = l theta``, obeys ``q'' + w(t)^2 q = -x''`` exactly in the linearized model (expand
``(l theta)''`` in ``l theta'' + 2 l' theta' + g theta = -x''``), with

    w(t) = sqrt((g - l''(t)) / l(t))

(``sqrt(g / l)`` for a steady rope; ``l''`` is taken from a profile that gives it, such as
:class:`~inputshaping.Hoist`). Its phase is ``Phi(t) = integral_0^t w(s) ds``. A shaper form
(ZV, ZVD, EI, CV) designed at 1 Hz puts its impulses at phases ``phi_i = 2 pi t_i``; the
time-varying shaper keeps those phases: at output time t the i-th impulse reads the command at
the time ``s_i(t)`` with

    Phi(t) - Phi(s_i(t)) = phi_i,     delay tau_i(t) = t - s_i(t),

so for a constant rope it is the fixed shaper exactly. Two weightings of the velocity command v:

``"scaled"`` (default)
    ``c sum_i A_i v(s_i(t))``: the convolution in the phase domain, scaled by the constant c
    that keeps the move's distance (c differs from 1 by the relative change of the mean delay,
    about 10 % for a 1 -> 0.4 m hoist in 2 s, so the peak speed changes by as much);
``"jacobian"``
    ``sum_i A_i v(s_i(t)) w(t) / w(s_i(t))``: the derivative of the shaped position
    ``sum_i A_i x(s_i(t))``, which keeps the distance with the peak speed, but weights the
    impulses so that fast hoists leave several times more swing (measured in the hoisting
    reproduction and the tests).

Before t = 0 and after the profile ends the rope is held at its end length.

IIR band-stops. :func:`switch_sos` runs a sequence of SOS filters, one chosen per sample, with
a stated hand-over of the state at each switch:

``"keep"``
    the direct-form-II-transposed state is carried over unchanged (naive: its meaning depends on
    the coefficients, so a switch leaves a transient);
``"history"``
    each section's state is rebuilt under the new coefficients from that section's last two
    inputs and outputs (direct form I memory, which does not depend on the coefficients; the
    sections are first scaled to unit DC gain each, so a command at rest or at constant speed
    switches without any transient);
``"reset"``
    the new filter starts at its steady state for the current input (``sosfilt_zi``): bumpless
    only if the command is at rest;
``"bank"``
    every filter runs on the whole command from the start and the output switches between
    their outputs (no transient after the switch, a jump at it);
``"crossfade"``
    the bank, with a linear fade of `fade` samples from the old output to the new one.

:func:`handover_transient` measures what a switch leaves. :class:`TimeVaryingIIR` is a lattice
of Chebyshev II band-stops of one shape at geometrically spaced centres, the one nearest the
instantaneous frequency selected at each sample.
"""

from inputshaping.tvshaping.handover import Transient, handover_transient, switch_sos
from inputshaping.tvshaping.impulse import TimeVaryingShaper, same_distance, time_varying
from inputshaping.tvshaping.lattice import TimeVaryingIIR, time_varying_iir
from inputshaping.tvshaping.phase import accumulated_phase

__all__ = ["TimeVaryingIIR", "TimeVaryingShaper", "Transient", "accumulated_phase",
           "handover_transient", "same_distance", "switch_sos", "time_varying",
           "time_varying_iir"]
