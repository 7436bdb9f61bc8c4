"""Figures of identified modes: the measured PSD or decay with the fit and each mode's interval."""

from __future__ import annotations

from typing import Any

import numpy as np


def modes_plot(modes: Any, ax: Any = None) -> Any:
    """Plot what :func:`~inputshaping.identify` fitted, with each mode's frequency interval.

    Parameters
    ----------
    modes : Modes
        An identification (a pooled one draws each repeat's data).
    ax : matplotlib Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib Axes
        The axes drawn on.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    parts = modes.repeats or (modes,)
    for i, part in enumerate(parts):
        label = "measured" if len(parts) == 1 else f"repeat {i + 1}"
        if part.method == "spectrum":
            ax.semilogy(part.x, part.y, lw=1, label=label)
            ax.semilogy(part.x, part.fitted, "--", lw=1, color="k",
                        label="fit" if i == 0 else None)
        else:
            ax.plot(part.x, part.y, lw=1, label=label)
            ax.plot(part.x, part.fitted, "--", lw=1, color="k", label="fit" if i == 0 else None)
    if parts[0].method == "spectrum":
        for m in modes.modes:
            z = "unresolved" if not np.isfinite(m.damping) else f"{m.damping:.3f}"
            ax.axvspan(*m.frequency_interval, color="C3", alpha=0.25)
            ax.axvline(m.frequency, color="C3", lw=0.8,
                       label=f"{m.frequency:.2f} Hz, damping {z} ({m.quality})")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD [(mm/s²)²/Hz]")
    else:
        ax.set_xlabel("time [s]")
        ax.set_ylabel("signal [input units]")
    ax.set_title("identified: " + (", ".join(f"{m.frequency:.3f} Hz / {m.damping:.4f}"
                                             for m in modes.modes) or "no resolvable peak"))
    ax.legend(fontsize="small")
    return ax
