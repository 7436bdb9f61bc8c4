"""Scheduled shapers: a table of shapers over a scheduling variable, with a guarantee per cell.

A machine whose mode frequency moves with a variable it knows (rope length, payload mass, head
position, or the frequency itself) runs the shaper of the cell the variable is in. The table is
built so that the guarantee holds *between* table points, not only at them: each cell
``[low, high]`` of the variable gets a shaper that keeps ``V <= vtol`` over the whole box
``[f_min, f_max] x damping_range``, where ``f_min, f_max`` are the extremes of the frequency over
the cell, widened by ``frequency_tolerance``.

Guarantee. For every variable value ``v`` in a cell, every mode frequency within
``frequency_tolerance`` of ``frequency_of(v)`` and every damping in `damping_range`, the cell's
shaper has ``V <= vtol``, as checked on a grid of ``241 x 9`` points over the cell's box (plus
the design method's own check, which for ``"robust"`` refines local maxima between grid points).
``frequency_of`` is sampled at 2049 points over the variable range (plus every measured point):
a callable with features narrower than that spacing is outside the guarantee. For measured points
the curve is their piecewise-linear interpolant; the guarantee covers the truth only where it
lies within ``frequency_tolerance`` of that interpolant. ``Schedule.interpolation_error`` reports
how far a monotone cubic (PCHIP) through the same points strays from the linear one, a hint of
the size the tolerance should have.

Lookup and switching. ``shaper_at(v)`` returns the shaper of the cell with ``low <= v < high``
(the last cell also takes ``v == high``); a value outside the variable range is an error, never
extrapolated. Adjacent boxes share their boundary frequency, so at a boundary both shapers are
covered and switching there is safe; widen the boxes with ``frequency_tolerance`` to allow
hysteresis or a late switch. :meth:`Schedule.shape` runs a table on a command while the
variable moves. Impulse cells share one command history (each output sample is the current
cell's taps on the same past samples, as the C runtime will do) and switch by one of two policies:
``"steady"`` (default) lets the cell change only where the command has been constant for the
longest cell's duration, so every cell gives the same output there and the switch makes no jump
(a transient already started finishes on its cell; a velocity command switched while cruising
at v moves ``v`` times the change of mean delay further, which ``keep_distance`` scales away);
``"immediate"`` switches at the sample the variable enters a new cell, which mixes the taps of
two shapers over the switch (a bump and a small distance error while the command changes). IIR
cells switch immediately and hand their state over by :func:`inputshaping.tvshaping.switch_sos`.
"""

from inputshaping.schedule.design import schedule
from inputshaping.schedule.figure import plot_schedule
from inputshaping.schedule.table import Cell, Schedule

__all__ = ["Cell", "Schedule", "plot_schedule", "schedule"]
