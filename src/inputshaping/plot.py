"""Matplotlib figures; imported only when something is drawn.

Every function takes ``ax=`` (a new figure when None) and returns what it drew.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np

from inputshaping import _validation as check
from inputshaping._files import output_path, write_with

__all__ = ["crane_response", "impulses", "save_figure", "sensitivity_curve", "sensitivity_surface"]


def _pyplot() -> Any:
    import matplotlib

    if matplotlib.get_backend().lower() not in {"agg", "module://matplotlib_inline.backend_inline"}:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _axes(ax: Any, projection: str | None = None) -> Any:
    if ax is not None:
        return ax
    plt = _pyplot()
    fig = plt.figure(figsize=(6.4, 4.2))
    return fig.add_subplot(projection=projection)


def sensitivity_curve(curve: Any, ax: Any = None, *, vtol: float | None = None,
                      **kwargs: Any) -> Any:
    """Plot V in % against frequency (or the scale factor along the diagonal).

    Parameters
    ----------
    curve : SensitivityCurve
        From :func:`~inputshaping.sensitivity_curve` or :func:`~inputshaping.diagonal_curve`.
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    vtol : float, optional
        Draws the tolerance line.
    **kwargs
        Passed to ``ax.plot``.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = _axes(ax)
    if curve.along == "diagonal":
        x = curve.scales
        ax.set_xlabel(r"scale $s$  ($\omega = s\,\omega_n$, $\zeta = s\,\zeta_n$)")
    else:
        x = curve.frequencies
        ax.set_xlabel("frequency [Hz]")
    kwargs.setdefault("label", curve.label or None)
    (line,) = ax.plot(x, 100 * curve.vibration, **kwargs)
    if vtol is not None:
        ax.axhline(100 * vtol, color="0.4", lw=0.8, ls="--")
    ax.set_ylabel("residual vibration [%]")
    ax.grid(True, alpha=0.3)
    return line


def sensitivity_surface(surface: Any, ax: Any = None, *, kind: str = "surface",
                        **kwargs: Any) -> Any:
    """Plot V in % over frequency x damping, as a 3-D surface or a heat map.

    Parameters
    ----------
    surface : SensitivitySurface
        From :func:`~inputshaping.sensitivity_surface`.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a 3-D axes for ``kind="surface"``).
    kind : {"surface", "heatmap"}
        The picture.
    **kwargs
        Passed to ``plot_surface`` or ``pcolormesh``.

    Returns
    -------
    The artist drawn.
    """
    ax = _axes(ax, "3d" if kind == "surface" else None)
    f, z = np.meshgrid(surface.frequencies, surface.dampings, indexing="ij")
    v = 100 * surface.vibration
    if kind == "surface":
        kwargs.setdefault("cmap", "viridis")
        artist = ax.plot_surface(f, z, v, rstride=max(1, f.shape[0] // 60),
                                 cstride=max(1, f.shape[1] // 60), linewidth=0, **kwargs)
        ax.set_zlabel("V [%]")
    elif kind == "heatmap":
        kwargs.setdefault("cmap", "viridis")
        artist = ax.pcolormesh(f, z, v, shading="auto", **kwargs)
        ax.figure.colorbar(artist, ax=ax, label="V [%]")
    else:
        raise ValueError(f"kind must be 'surface' or 'heatmap', got {kind!r}")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("damping ratio")
    if surface.label:
        ax.set_title(surface.label)
    return artist


def impulses(shaper: Any, ax: Any = None, **kwargs: Any) -> Any:
    """Stem plot of a shaper's impulses; returns the stem container."""
    ax = _axes(ax)
    stems = ax.stem(shaper.times, shaper.amplitudes, basefmt=" ", **kwargs)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("amplitude")
    ax.grid(True, alpha=0.3)
    return stems


def crane_response(response: Any, ax: Any = None, *, kind: str = "swing",
                   **kwargs: Any) -> Any:
    """Plot a crane move: swing angles (degrees), positions, or the payload's path.

    Parameters
    ----------
    response : CraneResponse
        From :func:`~inputshaping.simulate_crane` (or ``CraneBatchResponse.response``).
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    kind : {"swing", "position", "path"}
        Swing angles against time (the double pendulum: the cable's, then dashed the
        payload's below the hook); trolley and payload position against time; the payload's
        path seen from above.
    **kwargs
        Passed to ``ax.plot`` (``label`` prefixes each line's name).

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    kind = check.choice("kind", kind, ("swing", "position", "path"))
    r = response
    ax = _axes(ax)
    label = kwargs.pop("label", "")
    prefix = f"{label} " if label else ""
    if kind == "swing":
        lines = [*ax.plot(r.time, np.degrees(r.angles[0]), label=f"{prefix}θx", **kwargs),
                 *ax.plot(r.time, np.degrees(r.angles[1]), label=f"{prefix}θy", **kwargs)]
        if r.angles.shape[0] == 4:  # the double pendulum: the payload's swing below the hook
            lines += [*ax.plot(r.time, np.degrees(r.angles[2]), ls="--",
                               label=f"{prefix}payload θx", **kwargs),
                      *ax.plot(r.time, np.degrees(r.angles[3]), ls="--",
                               label=f"{prefix}payload θy", **kwargs)]
        ax.set_ylabel("swing angle [deg]")
    elif kind == "position":
        p = r.payload
        lines = []
        for k, axis in enumerate("xy"):
            lines += ax.plot(r.time, r.trolley[k], label=f"{prefix}trolley {axis}", **kwargs)
            lines += ax.plot(r.time, p[k], ls="--", label=f"{prefix}payload {axis}", **kwargs)
        ax.set_ylabel("position [m]")
    else:
        p = r.payload
        lines = ax.plot(p[0], p[1], label=f"{prefix}payload" if label else "payload", **kwargs)
        ax.plot(*r.target, "k+", ms=12)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        return lines
    ax.axvline(r.command_end, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    return lines


def save_figure(draw: Callable[[Any], Any], path: str | os.PathLike[str], *,
                projection: str | None = None, figsize: tuple[float, float] = (6.4, 4.2),
                legend: bool = False) -> None:
    """Create a figure, call ``draw(ax)``, and save it atomically to `path`."""
    output_path(path)
    plt = _pyplot()
    fig = plt.figure(figsize=figsize)
    try:
        ax = fig.add_subplot(projection=projection)
        draw(ax)
        if legend:
            ax.legend()
        fig.tight_layout()
        write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)
