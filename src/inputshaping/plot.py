"""Matplotlib figures; imported only when something is drawn.

Every function takes ``ax=`` (a new figure when None) and returns what it drew.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from inputshaping import _validation as check
from inputshaping._files import output_path, write_with
from inputshaping.protocol import ImpulseLike

__all__ = ["axes", "crane_response", "frequency_response", "impulses", "robust_design",
           "save_figure", "sensitivity_curve", "sensitivity_surface", "shaped_move", "step_costs"]


def _pyplot() -> Any:
    import matplotlib

    if matplotlib.get_backend().lower() not in {"agg", "module://matplotlib_inline.backend_inline"}:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def axes(ax: Any, projection: str | None = None) -> Any:
    """`ax` itself, or the axes of a new figure when None (with `projection`)."""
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
    ax = axes(ax)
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
    ax = axes(ax, "3d" if kind == "surface" else None)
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


def impulses(shaper: ImpulseLike, ax: Any = None, **kwargs: Any) -> Any:
    """Stem plot of a shaper's impulses; returns the stem container."""
    ax = axes(ax)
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
    ax = axes(ax)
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


def shaped_move(move: Any, ax: Any = None, **kwargs: Any) -> Any:
    """Plot a move's command and shaped velocity profiles against time.

    Parameters
    ----------
    move : ShapedMove
        From :func:`~inputshaping.shape_velocity`.
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    **kwargs
        Passed to ``ax.plot`` for the shaped profile.

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    ax = axes(ax)
    lines = ax.plot(np.arange(move.original.size) / move.fs, move.original, color="0.4",
                    ls="--", label="command")
    kwargs.setdefault("label", f"shaped ({move.shaper_name})" if move.shaper_name
                      else "shaped")
    lines += ax.plot(np.arange(move.velocity.size) / move.fs, move.velocity, **kwargs)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("velocity [m/s]")
    ax.grid(True, alpha=0.3)
    return lines


def step_costs(costs: Any, ax: Any = None, **kwargs: Any) -> Any:
    """Draw a shaped unit step (a staircase) with its 1 % band; returns the line.

    Parameters
    ----------
    costs : StepCosts
        From :func:`~inputshaping.step_costs`.
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    **kwargs
        Passed to ``ax.step``.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = axes(ax)
    t = np.concatenate([[min(0.0, costs.times[0]) - 1e-9], costs.times,
                        [costs.times[-1] + max(costs.settling_01pct, 1e-3) * 0.1]])
    v = np.concatenate([[0.0], costs.values, [costs.values[-1]]])
    kwargs.setdefault("label", costs.label or None)
    (line,) = ax.step(t, v, where="post", **kwargs)
    for s in (-1, 1):
        ax.axhline(costs.final * (1 + s * 0.01), color="0.5", lw=0.6, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("shaped unit step")
    ax.grid(True, alpha=0.3)
    return line


def frequency_response(response: Any, ax: Any = None, *,
                       band: tuple[float, float] | None = None,
                       marks: Mapping[str, float] | None = None, floor_db: float = -80.0,
                       **kwargs: Any) -> Any:
    """Draw a filter's magnitude in dB against frequency in Hz; returns the line.

    Parameters
    ----------
    response : FrequencyResponse
        From :meth:`~inputshaping.SosShaper.frequency_response`.
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    band : (float, float), optional
        A stop band to shade (Hz).
    marks : mapping of str to float, optional
        Labelled vertical lines (e.g. pendulum frequencies).
    floor_db : float, optional
        The lowest dB drawn (exact zeros are -inf).
    **kwargs
        Passed to ``ax.plot``.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = axes(ax)
    kwargs.setdefault("label", response.label or None)
    (line,) = ax.plot(response.frequencies, np.maximum(response.db, floor_db), **kwargs)
    if band is not None:
        ax.axvspan(*band, color="0.85", alpha=0.5, lw=0)
    for text, f in (marks or {}).items():
        ax.axvline(f, color="tab:red", lw=0.8, ls=":")
        ax.annotate(text, (f, 0.97), xycoords=("data", "axes fraction"), rotation=90,
                    fontsize=7, va="top", ha="right", color="tab:red")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|H| [dB]")
    ax.grid(True, alpha=0.3, which="both")
    return line


def robust_design(design: Any, ax: Any = None, **kwargs: Any) -> Any:
    """Heat map of a robust design's V over (and around) its boxes, the boxes outlined.

    Parameters
    ----------
    design : RobustDesign
        From :func:`~inputshaping.robust`.
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    **kwargs
        Passed to :func:`sensitivity_surface`.

    Returns
    -------
    The mesh drawn.
    """
    from inputshaping.sensitivity import sensitivity_surface as surface_of

    f_hi = max(b.frequency_range[1] for b in design.boxes)
    z_hi = max(b.damping_range[1] for b in design.boxes)
    surf = surface_of(design.shaper, np.linspace(0, 1.3 * f_hi, 261),
                      np.linspace(0, min(0.99, 1.3 * z_hi + 0.01), 61))
    kwargs.setdefault("vmax", 100 * min(1.0, 4 * design.vtol))
    mesh = sensitivity_surface(surf, ax=ax, kind="heatmap", **kwargs)
    drawn = mesh.axes
    for b in design.boxes:
        (f0, f1), (z0, z1) = b.frequency_range, b.damping_range
        drawn.plot([f0, f1, f1, f0, f0], [z0, z0, z1, z1, z0], color="w", lw=1.2)
    drawn.set_title(f"{design.shaper.name}: V <= {100 * design.vtol:g} % "
                    f"{'met' if design.meets else 'NOT met'}, {design.duration:.4g} s")
    return mesh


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
