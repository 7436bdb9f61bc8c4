"""The printer workbench's figures: a variation with its band and cells, a belt comparison."""

from __future__ import annotations

from typing import Any

import numpy as np

# a variable named like "bed_mass_g" or "z_mm" carries its unit in its last part
_UNIT_SUFFIXES = {"g": "g", "kg": "kg", "mm": "mm", "cm": "cm", "m": "m", "s": "s", "c": "°C",
                  "degc": "°C", "pct": "%"}


def _variable_label(name: str) -> str:
    """An axis label for a variable: ``"bed_mass_g"`` -> ``"bed mass [g]"``."""
    stem, _, suffix = name.rpartition("_")
    if stem and suffix.lower() in _UNIT_SUFFIXES:
        return f"{stem.replace('_', ' ')} [{_UNIT_SUFFIXES[suffix.lower()]}]"
    return f"{name} [input unit]"


def variation_plot(variation: Any, ax: Any = None, table: Any = None) -> Any:
    """Frequency over the variable: points with intervals, model, band, cells' boxes.

    Parameters
    ----------
    variation : Variation
        The fitted model.
    ax : matplotlib Axes, optional
        Where to draw.
    table : Schedule, optional
        Its cells' frequency boxes are outlined.

    Returns
    -------
    matplotlib Axes
        The axes drawn on.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    lo, hi = variation.variable_range if table is None else table.variable_range
    v = np.linspace(lo, hi, 301)
    b_lo, b_hi = variation.band(v)
    s_lo, s_hi = variation.band(v, simultaneous=True)
    level = f"{100 * variation.confidence:g} %"
    ax.fill_between(v, s_lo, s_hi, color="C0", alpha=0.15, lw=0,
                    label=f"simultaneous {level} band")
    ax.fill_between(v, b_lo, b_hi, color="C0", alpha=0.3, lw=0, label=f"pointwise {level}")
    ax.plot(v, variation.frequency(v), color="C0", label=f"model: {variation.form}")
    x = variation.values
    f = np.array([p.frequency for p in variation.points])
    err = np.array([[p.frequency - p.frequency_interval[0], p.frequency_interval[1] - p.frequency]
                    for p in variation.points]).T
    ax.errorbar(x, f, yerr=err, fmt="o", color="k", capsize=3, label="identified points")
    if table is not None:
        for k, c in enumerate(table.cells):
            (a, b), (f0, f1) = (c.low, c.high), c.frequency_range
            ax.plot([a, b, b, a, a], [f0, f0, f1, f1, f0], color="C3" if not c.meets else "C2",
                    lw=1, ls="--", label="cells (box held to vtol)" if k == 0 else None)
    ax.set_xlabel(_variable_label(variation.variable))
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"{variation.form} model of the resonance over {variation.variable}")
    ax.legend(fontsize=8)
    return ax


def belts_plot(comparison: Any, axes: Any = None) -> list[Any]:
    """Both belts' PSDs and fits, the paired peaks, and each pair's difference interval.

    Parameters
    ----------
    comparison : BeltComparison
        The comparison.
    axes : sequence of two matplotlib Axes, optional
        Spectra axes and differences axes.

    Returns
    -------
    list of matplotlib Axes
        The two axes.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(7, 6.5), height_ratios=(2, 1))
    top, bottom = axes
    for name, modes, color in (("A", comparison.a, "C0"), ("B", comparison.b, "C1")):
        top.semilogy(modes.x, modes.y, ".", color=color, ms=3, label=f"belt {name}")
        top.semilogy(modes.x, modes.fitted, "-", color=color, lw=1, label=f"belt {name} fit")
    for p in comparison.pairs:
        for m, color in ((p.a, "C0"), (p.b, "C1")):
            top.axvspan(*m.frequency_interval, color=color, alpha=0.25, lw=0)
            top.axvline(m.frequency, color=color, lw=0.8, ls="--")
    top.set_xlabel("frequency [Hz]")
    top.set_ylabel("PSD [(mm/s²)²/Hz]")
    top.legend(fontsize=8)
    top.set_title(("belts differ" if comparison.differ else "belts match") + " at "
                  f"{100 * comparison.confidence:g} %")
    if comparison.pairs:
        at = np.array([p.a.frequency for p in comparison.pairs])
        d = np.array([p.frequency_difference for p in comparison.pairs])
        lo = np.array([p.frequency_difference_interval[0] for p in comparison.pairs])
        hi = np.array([p.frequency_difference_interval[1] for p in comparison.pairs])
        colors = ["C3" if p.significant else "C2" for p in comparison.pairs]
        for x, y, a, b, c in zip(at, d, lo, hi, colors, strict=True):
            bottom.errorbar([x], [y], yerr=[[y - a], [b - y]], fmt="o", color=c, capsize=4)
    bottom.axhline(0.0, color="0.5", lw=0.8)
    bottom.set_xlabel("belt A's peak [Hz]")
    bottom.set_ylabel("f_B - f_A [Hz]")
    return [top, bottom]
