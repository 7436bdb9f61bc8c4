"""The schedule's figure: V over the scheduling variable x frequency."""

from __future__ import annotations

from typing import Any

import numpy as np

from inputshaping import _validation as check
from inputshaping.schedule.table import Schedule

__all__ = ["plot_schedule"]


def plot_schedule(table: Schedule, ax: Any = None, *, n_variable: int = 200,
                  n_frequency: int = 200, vmax: float | None = None, damping: float | None = None,
                  **kwargs: Any) -> Any:
    """Heat map of V (percent) over variable x frequency for the shaper the table picks.

    The frequency curve is drawn over it, with each cell's box outlined.

    Parameters
    ----------
    table : Schedule
        The table.
    ax : matplotlib.axes.Axes, optional
        Where to draw (default a new figure).
    n_variable, n_frequency : int, optional
        Grid size (each 2 to 2000).
    vmax : float, optional
        Top of the colour scale in percent (default 4 vtol).
    damping : float, optional
        The damping V is evaluated at (default the top of the damping range).
    **kwargs
        Passed to ``pcolormesh``.

    Returns
    -------
    The mesh drawn.
    """
    import matplotlib.pyplot as plt

    from inputshaping.sensitivity import residual_vibration

    nv = check.integer("n_variable", n_variable, 2, 2000)
    nf = check.integer("n_frequency", n_frequency, 2, 2000)
    z = table.damping_range[1] if damping is None else check.damping(damping)
    v_curve, f_curve = table.curve
    lo, hi = table.variable_range
    f_lo = min(c.frequency_range[0] for c in table.cells)
    f_hi = max(c.frequency_range[1] for c in table.cells)
    var = np.linspace(lo, hi, nv)
    freq = np.linspace(0.7 * f_lo, 1.3 * f_hi, nf)
    idx = table.cell_index(var)
    rows = np.stack([residual_vibration(c.shaper, freq, z) for c in table.cells])
    grid = 100 * rows[idx].T
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    kwargs.setdefault("cmap", "viridis")
    mesh = ax.pcolormesh(var, freq, grid, shading="auto",
                         vmin=0, vmax=vmax if vmax is not None else 400 * table.vtol, **kwargs)
    ax.plot(v_curve, f_curve, color="w", lw=1.5, label="frequency_of")
    for c in table.cells:
        (a, b), (f0, f1) = (c.low, c.high), c.frequency_range
        ax.plot([a, b, b, a, a], [f0, f0, f1, f1, f0], color="r" if not c.meets else "w",
                lw=0.8, ls="--")
    ax.figure.colorbar(mesh, ax=ax, label="V [%]")
    ax.set_xlabel("scheduling variable")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"{table.design} schedule, {len(table.cells)} cells, V <= "
                 f"{100 * table.vtol:g} % {'met' if table.meets else 'NOT met'}")
    return mesh
