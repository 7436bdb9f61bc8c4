"""Matplotlib figures; imported only when something is drawn.

Every function takes ``ax=`` (a new figure when None) and returns what it drew. One rule for
every figure: each line, shaded band, dashed tolerance and marker drawn has a legend entry (a
reference line once per axes, however many curves share it), and :func:`save_figure` puts the
legend beside the axes, where it hides no data.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from inputshaping import _validation as check
from inputshaping._files import output_path, write_with
from inputshaping.protocol import ImpulseLike

__all__ = ["axes", "crane_response", "describe", "frequency_response", "impulses",
           "judgement", "robust_design", "save_figure", "sensitivity_curve", "sensitivity_report",
           "sensitivity_surface", "shaped_move", "step_costs"]

_VTOL_STYLE = {"color": "0.4", "lw": 0.8, "ls": "--"}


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


def describe(shaper: Any) -> str:
    """The shaper's full name for a title: its kind spelled out, with its design point.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        Any shaper; its ``design`` mapping supplies the details it has.

    Returns
    -------
    str
        E.g. ``"ZVD (zero vibration and derivative) at 4 Hz, damping 0.03"``.

    Examples
    --------
    >>> import inputshaping as ish
    >>> from inputshaping.plot import describe
    >>> describe(ish.ei(4.0, 0.03, 0.05, 2))
    'EI2 (2-hump extra-insensitive, Vtol 5 %) at 4 Hz, damping 0.03'
    """
    from inputshaping.designs import DESIGNS, IIR_FAMILIES

    d = dict(getattr(shaper, "design", {}) or {})
    name = str(getattr(shaper, "name", "") or d.get("type", "shaper"))
    kind = d.get("type")
    registered = DESIGNS.get(str(kind).lower())
    if registered is not None and registered.long_name:
        what = registered.long_name
    elif kind in ("EI", "CV"):
        family = "extra-insensitive" if kind == "EI" else "robust convolution"
        what = f"{d.get('humps', 1)}-hump {family}, Vtol {100 * d.get('vtol', 0.05):g} %"
    elif kind == "robust":
        what = "the shortest shaper for the box"
    elif d.get("family") in IIR_FAMILIES:
        what = f"{IIR_FAMILIES[d['family']]} band-stop"
        if "order" in d:
            what += f", order {d['order']}"
        if "attenuation_db" in d:
            what += f", {d['attenuation_db']:g} dB"
        return f"{name} ({what}), fs = {shaper.fs:g} Hz"
    else:
        return name
    return f"{name} ({what}) at {d['frequency']:.4g} Hz, damping {d.get('damping', 0.0):g}"


def _once(ax: Any, label: str) -> str:
    """`label`, or matplotlib's "no legend" label if the axes already shows it."""
    shown = {a.get_label() for a in [*ax.get_lines(), *ax.collections, *ax.patches]}
    return "_nolegend_" if label in shown else label


def _vtol_line(ax: Any, vtol: float) -> None:
    label = f"Vtol = {100 * vtol:g} %"
    if _once(ax, label) == label:  # several curves share one tolerance line
        ax.axhline(100 * vtol, **_VTOL_STYLE, label=label)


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
        Draws the tolerance line (with a legend entry, once per axes).
    **kwargs
        Passed to ``ax.plot``.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = axes(ax)
    if curve.along == "diagonal":
        x = curve.scales
        ax.set_xlabel(r"scale $s$ [-]  ($\omega = s\,\omega_n$, $\zeta = s\,\zeta_n$)")
    else:
        x = curve.frequencies
        ax.set_xlabel("frequency [Hz]")
    kwargs.setdefault("label", curve.label or None)
    (line,) = ax.plot(x, 100 * curve.vibration, **kwargs)
    if vtol is not None:
        _vtol_line(ax, vtol)
    ax.set_ylabel("residual vibration [%]")
    ax.grid(True, alpha=0.3)
    return line


def sensitivity_surface(surface: Any, ax: Any = None, *, kind: str = "surface",
                        vtol: float | None = None, **kwargs: Any) -> Any:
    """Plot V in % over frequency x damping, as a 3-D surface or a heat map, with a colorbar.

    Parameters
    ----------
    surface : SensitivitySurface
        From :func:`~inputshaping.sensitivity_surface`.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a 3-D axes for ``kind="surface"``).
    kind : {"surface", "heatmap"}
        The picture.
    vtol : float, optional
        Draws the contour V = vtol, the edge of the robust valley (on a 3-D surface at its
        height and projected onto the floor), with a legend entry.
    **kwargs
        Passed to ``plot_surface`` or ``pcolormesh``.

    Returns
    -------
    The artist drawn.
    """
    kind = check.choice("kind", kind, ("surface", "heatmap"))
    ax = axes(ax, "3d" if kind == "surface" else None)
    f, z = np.meshgrid(surface.frequencies, surface.dampings, indexing="ij")
    v = 100 * surface.vibration
    kwargs.setdefault("cmap", "viridis")
    if kind == "surface":
        kwargs.setdefault("alpha", 0.85)  # the contour at vtol shows through the surface
        artist = ax.plot_surface(f, z, v, rstride=max(1, f.shape[0] // 60),
                                 cstride=max(1, f.shape[1] // 60), linewidth=0, **kwargs)
        ax.set_zlabel("V [%]")
        ax.figure.colorbar(artist, ax=ax, label="V [%]", shrink=0.6, pad=0.12)
    else:
        artist = ax.pcolormesh(f, z, v, shading="auto", **kwargs)
        ax.figure.colorbar(artist, ax=ax, label="V [%]")
    if vtol is not None and v.min() <= 100 * vtol <= v.max():
        level = [100 * vtol]
        label = f"V = Vtol = {100 * vtol:g} %"
        if kind == "surface":
            # lifted a little above the surface, which would hide the line at its own height
            lift = 0.02 * float(np.ptp(v) or 1.0)
            ax.contour(f, z, v + lift, levels=[level[0] + lift], colors="tab:red",
                       linewidths=2.5)
            ax.contour(f, z, v, levels=level, colors="tab:red", linewidths=0.8,
                       linestyles="--", zdir="z", offset=0.0)
            ax.set_zlim(0.0, None)
            label += " (solid; dashed: on the floor)"
        else:
            ax.contour(f, z, v, levels=level, colors="tab:red", linewidths=1.2)
        # a contour set has no legend entry of its own: a proxy line stands for it
        ax.plot([], [], color="tab:red", lw=1.2, label=label)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("damping ratio [-]")
    if surface.label:
        ax.set_title(surface.label)
    return artist


def sensitivity_report(result: Any, shaper: Any, metrics: Mapping[str, Any], ax: Any = None,
                       *, vtol: float) -> Any:
    """A sensitivity curve or surface titled with the shaper, its metrics written on it.

    What ``inputshaping sensitivity -o file.png`` draws: the curve (or surface) with the
    tolerance, a title naming the shaper in full, a legend, and a box with the duration, the
    robust bands and the robust area.

    Parameters
    ----------
    result : SensitivityCurve or SensitivitySurface
        The curve along frequency or the diagonal, or the surface.
    shaper : Shaper, DigitalShaper or SosShaper
        The shaper it belongs to (named in the title).
    metrics : mapping
        ``duration`` (s or None), ``band_frequency`` and ``band_diagonal`` (mappings with
        ``low``, ``high``, ``relative_width``), ``robust_area`` (fraction), ``frequency`` (Hz),
        ``damping``: the CLI's metrics.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a 3-D axes for a surface).
    vtol : float
        The tolerance drawn and that the metrics refer to.

    Returns
    -------
    The line or surface drawn.
    """
    surface = np.ndim(result.vibration) == 2
    ax = axes(ax, "3d" if surface else None)
    drawn = (sensitivity_surface(result, ax, vtol=vtol) if surface
             else sensitivity_curve(result, ax, vtol=vtol, label=result.label or shaper.name))
    if not surface:
        ax.axvline(metrics["frequency"] if result.along != "diagonal" else 1.0,
                   color="0.6", lw=0.8, ls=":", label="nominal mode")
    ax.set_title(describe(shaper), fontsize=10)

    def band(b: Mapping[str, Any]) -> str:
        if not np.isfinite(b["low"]):
            return "none"
        return f"{b['low']:.4g}-{b['high']:.4g} Hz ({100 * b['relative_width']:.3g} % of f_n)"

    duration = metrics.get("duration")
    lines = [f"mode {metrics['frequency']:.4g} Hz, damping {metrics['damping']:g}",
             f"duration {duration:.4g} s" if duration is not None else "IIR filter",
             f"V <= {100 * vtol:g} % along f: {band(metrics['band_frequency'])}",
             f"along the diagonal: {band(metrics['band_diagonal'])}",
             f"robust area {100 * metrics['robust_area']:.3g} % of [0, 2 f_n] x [0, 2 z_n]"]
    text = "\n".join(lines)
    box = {"boxstyle": "round", "fc": "w", "ec": "0.7", "alpha": 0.9}
    if surface:
        ax.text2D(0.0, -0.1, text, transform=ax.transAxes, fontsize=7, va="top", bbox=box)
    else:
        ax.text(1.02, 0.0, text, transform=ax.transAxes, fontsize=7, va="bottom", bbox=box)
    return drawn


def judgement(judged: Any, ax: Any = None, **kwargs: Any) -> Any:
    """V in % against frequency at the mode's damping, as a judgement sees it.

    Draws the curve up to 3.5 x the mode frequency, the tolerance, the band along frequency
    (shaded), the box's frequency range, its worst V and the higher modes (2 and 3 x f).

    Parameters
    ----------
    judged : Judgement
        From :func:`~inputshaping.judge`.
    ax : matplotlib.axes.Axes, optional
        Where to draw.
    **kwargs
        Passed to ``ax.plot`` for the curve.

    Returns
    -------
    matplotlib.axes.Axes
    """
    from inputshaping.sensitivity import residual_vibration

    ax = axes(ax)
    f0, z0 = judged.frequency, judged.damping
    f = np.linspace(0.0, 3.5 * f0, 1401)
    v = residual_vibration(judged.shaper, f, z0, definition=judged.definition)
    kwargs.setdefault("label", getattr(judged.shaper, "name", "") or "shaper")
    ax.plot(f, 100 * v, **kwargs)
    _vtol_line(ax, judged.vtol)
    band = judged.frequency_band
    if np.isfinite(band.low):
        ax.axvspan(band.low, band.high, color="tab:green", alpha=0.12,
                   label=f"V <= Vtol: {band.low:.4g}-{band.high:.4g} Hz")
    lo, hi = judged.box.frequency_range
    ax.axvspan(lo, hi, color="0.5", alpha=0.12, label=f"box {lo:.4g}-{hi:.4g} Hz")
    w = judged.worst
    ax.plot([w.frequency], [100 * w.vibration], "v", color="tab:red",
            label=f"worst in box {100 * w.vibration:.3g} % (z = {w.damping:.3g})")
    ax.plot([f0], [100 * judged.vibration], "o", color="k", label=f"mode {f0:.4g} Hz")
    ax.plot(2.0 * f0 * np.array([1.0, 1.5]), 100 * np.asarray(judged.higher_modes), "s",
            color="tab:orange", label="2 f and 3 f (higher modes)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"residual vibration [%] (damping {z0:g})")
    ax.set_title(describe(judged.shaper), fontsize=10)
    ax.grid(True, alpha=0.3)
    return ax


def impulses(shaper: ImpulseLike, ax: Any = None, **kwargs: Any) -> Any:
    """Stem plot of a shaper's impulses; returns the stem container."""
    ax = axes(ax)
    stems = ax.stem(shaper.times, shaper.amplitudes, basefmt=" ", **kwargs)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("amplitude [-]")
    ax.grid(True, alpha=0.3)
    return stems


def kernel(smoother: Any, ax: Any = None, **kwargs: Any) -> Any:
    """Line plot of a smoother's kernel w(t) over its smoothing time; returns the line."""
    import numpy as np

    ax = axes(ax)
    t = np.linspace(0.0, smoother.duration, 401)
    kwargs.setdefault("label", smoother.name or None)
    (line,) = ax.plot(t, smoother.kernel(t), **kwargs)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("kernel w(t) [1/s]")
    ax.grid(True, alpha=0.3)
    return line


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
    if not ax.get_title():  # a caller's own title stays
        ax.set_title({"swing": "Payload swing", "position": "Trolley and payload position",
                      "path": "Payload path seen from above"}[kind])
    label = kwargs.pop("label", "")
    prefix = f"{label} " if label else ""
    if kind == "swing":
        angles = np.degrees(r.angles)
        lines = _xy_pair(ax, r.time, angles[:2], prefix, "θ{}", kwargs=kwargs)
        if angles.shape[0] == 4:  # the double pendulum: the payload's swing below the hook
            lines += _xy_pair(ax, r.time, angles[2:], f"{prefix}payload ", "θ{}",
                              kwargs={**kwargs, "alpha": 0.7})
        ax.set_ylabel("swing angle [deg]")
    elif kind == "position":
        lines = [*_xy_pair(ax, r.time, r.trolley, prefix, "trolley {}", kwargs=kwargs),
                 *_xy_pair(ax, r.time, r.payload[:2], prefix, "payload {}",
                           kwargs={**kwargs, "ls": ":"})]
        ax.set_ylabel("position [m]")
    else:
        p = r.payload
        lines = ax.plot(p[0], p[1], label=f"{prefix}payload" if label else "payload", **kwargs)
        ax.plot(*r.target, "k+", ms=12, label=_once(ax, "target"))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        return lines
    ax.axvline(r.command_end, color=lines[0].get_color(), lw=0.8, ls=":",
               label=f"{prefix}command end")
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    return lines


def _xy_pair(ax: Any, t: Any, xy: Any, prefix: str, what: str, *,
             kwargs: dict[str, Any]) -> list[Any]:
    """Draw an x and a y series; one line named for both when they coincide.

    A y line drawn exactly over its x line would hide it silently, so coinciding series
    (within 0.1 % of their peak) are drawn once, labelled "x = y (coincide)".
    """
    if np.max(np.abs(xy[0] - xy[1])) <= 1e-3 * max(float(np.max(np.abs(xy))), 1e-12):
        return ax.plot(t, xy[0], label=f"{prefix}{what.format('x')} = {what.format('y')} "
                       "(coincide)", **kwargs)
    y_style = {**kwargs, "ls": "--" if kwargs.get("ls", "-") != "--" else "-."}
    return [*ax.plot(t, xy[0], label=prefix + what.format("x"), **kwargs),
            *ax.plot(t, xy[1], label=prefix + what.format("y"), **y_style)]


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
    if not ax.get_title():
        ax.set_title("Velocity command and shaped profile")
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
        ax.axhline(costs.final * (1 + s * 0.01), color="0.5", lw=0.6, ls="--",
                   label=_once(ax, "±1 % of the final value"))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("shaped unit step [-]")
    ax.grid(True, alpha=0.3)
    return line


def frequency_response(response: Any, ax: Any = None, *,
                       band: tuple[float, float] | None = None,
                       marks: Mapping[str, float] | None = None, floor_db: float = -80.0,
                       marks_label: str = "marked frequencies", **kwargs: Any) -> Any:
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
        Labelled vertical lines (e.g. pendulum frequencies); the labels are written at
        staggered heights so that close lines stay legible, and the lines share one legend
        entry, ``marks_label``.
    floor_db : float, optional
        The lowest dB drawn (exact zeros are -inf).
    marks_label : str, optional
        The legend entry of the `marks`.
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
        ax.axvspan(*band, color="0.85", alpha=0.5, lw=0,
                   label=_once(ax, f"stop band {band[0]:g}-{band[1]:g} Hz"))
    ordered = sorted((marks or {}).items(), key=lambda m: m[1])
    for k, (text, f) in enumerate(ordered):
        ax.axvline(f, color="tab:red", lw=0.8, ls=":", label=marks_label if k == 0 else None)
        # labels fanned out 30 pt apart above the lines, each tied to its line by a leader:
        # lines closer than a label's width stay legible on any scale
        ax.annotate(text, (f, 0.88), xycoords=("data", "axes fraction"),
                    xytext=(30 * (k - (len(ordered) - 1) / 2), 10), textcoords="offset points",
                    fontsize=7, va="bottom", ha="center", color="tab:red",
                    arrowprops={"arrowstyle": "-", "color": "tab:red", "lw": 0.6})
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
    kwargs.setdefault("vtol", design.vtol)
    mesh = sensitivity_surface(surf, ax=ax, kind="heatmap", **kwargs)
    drawn = mesh.axes
    for b in design.boxes:
        (f0, f1), (z0, z1) = b.frequency_range, b.damping_range
        drawn.plot([f0, f1, f1, f0, f0], [z0, z0, z1, z1, z0], color="tab:orange", lw=1.5,
                   label=_once(drawn, "uncertainty box"))
    drawn.set_title(f"{design.shaper.name}: V <= {100 * design.vtol:g} % "
                    f"{'met' if design.meets else 'NOT met'}, {design.duration:.4g} s")
    return mesh


def _outside_legend(ax: Any, *, colorbar: bool) -> None:
    """The legend of `ax` where it hides no data: right of it, or below when a colorbar is there.

    A 3-D axes leaves its upper-left corner empty (the view is inside the box), so its legend
    goes there.
    """
    n = len(ax.get_legend_handles_labels()[1])
    if n == 0:
        return
    if hasattr(ax, "get_zlim"):
        ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    elif colorbar:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=min(n, 3), fontsize=8)
    else:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)


def save_figure(draw: Callable[[Any], Any], path: str | os.PathLike[str], *,
                projection: str | None = None, figsize: tuple[float, float] = (6.4, 4.2),
                legend: bool = False, nrows: int = 1) -> None:
    """Create a figure, call ``draw(ax)``, and save it atomically to `path`.

    With ``legend=True`` every axes with labelled artists gets its legend beside it, outside
    the data (the figure grows to hold it), so no legend hides a curve. ``nrows > 1`` stacks
    that many axes sharing x and passes ``draw`` the list; only the bottom one numbers x.
    """
    output_path(path)
    plt = _pyplot()
    fig = plt.figure(figsize=figsize)
    try:
        if nrows > 1:
            first = fig.add_subplot(nrows, 1, 1)
            all_axes = [first, *(fig.add_subplot(nrows, 1, k + 1, sharex=first)
                                 for k in range(1, nrows))]
            draw(all_axes)
            for ax in all_axes[:-1]:
                ax.tick_params(labelbottom=False)
                ax.set_xlabel("")
        else:
            all_axes = [fig.add_subplot(projection=projection)]
            draw(all_axes[0])
        if legend:
            for ax in all_axes:
                _outside_legend(ax, colorbar=len(fig.axes) > len(all_axes))
        fig.tight_layout()
        write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png",
                                                 bbox_inches="tight"))
    finally:
        plt.close(fig)
