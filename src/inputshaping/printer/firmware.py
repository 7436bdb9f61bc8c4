"""Printer firmware lines for a shaper table or a fitted variation.

Every firmware below runs named shapers. A ZVD cell (``design="zvd"``, the type all five
have) is run as it is: its frequency and damping are read back from its impulses (amplitudes
``1 : 2K : K²``, spacing half a damped period), so a table edited by hand is read as it is.
Any other cell is fitted to the firmware's shapers over the cell's box
(:func:`cell_commands`, through :func:`inputshaping.fit_firmware`), its V there stated.
Facts from each firmware's documentation and G-code handlers:

- Klipper and Kalico: ``SET_INPUT_SHAPER SHAPER_TYPE_Y=zvd SHAPER_FREQ_Y=<Hz>
  DAMPING_RATIO_Y=<z>``; no variation knob, so the post-processor inserts one per cell.
- RepRapFirmware 3.4+: ``M593 P"zvd" F<Hz> S<z>`` (one shaper for every axis).
- Marlin's Fixed-Time Motion: ``M493 S1 Y C2 A<Hz> I<z>`` (C2 = ZVD, A the base frequency, I
  zeta); dynamic frequency ``M493 D1`` (Z-based: ``f = A + F z``, z in mm) or ``D2``
  (mass-based: ``f = A + F e``, e the E axis position in mm of filament, the extruded length
  its proxy for the mass). A gram of filament is ``1000 / (density pi d² / 4)`` mm of it
  (density in g/cm³, d in mm), so ``F [Hz/mm] = slope [Hz/g] * density pi d² / 4000``. The
  proxy holds only with absolute E (M82) and no ``G92 E`` reset during the print.
- Prusa (Buddy firmware): ``M593 Y T1 F<Hz> D<z>`` (T1 = ZVD) and the weight adjustment
  ``M593 Y A<delta Hz> M<mass limit g>`` (A < 0): with ``M74 W<grams on the bed>`` the Y
  frequency is ``lerp(F, F + A, W / M)``, held at ``F + A`` beyond M. The print must send M74
  as its mass grows (Prusa's default is A = -20 Hz at M = 800 g).

Marlin's and Prusa's knobs are straight lines: the lines below are the least-squares line of the
model over the range, and they report the worst residual vibration of a ZVD following that line
over the model's band (not guaranteed: a curved model is only approximated).

Prusa's line comes two ways, from one fit (:func:`prusa_line`) on different points, because the
firmware follows the mass only as often as the print sends ``M74``: ``calibrate-variation``
(:func:`variation_lines`) assumes a print that sends its mass continually, so its line is the
model's least-squares line; ``gcode-schedule --firmware prusa --by mass``
(:func:`prusa_weight`) sends ``M74`` only where a cell is entered, the frequency then held for
the whole cell, so its line goes through each cell's entry mass and the cell's own ZVD
frequency (a cell's frequency covers the cell's band: it sits below the model at the entry,
so that line runs below the model's by up to about half a cell).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from inputshaping import _validation as check

__all__ = ["FIRMWARE", "VARIABLES", "PrusaWeight", "cell_command", "cell_commands",
           "prusa_line", "prusa_weight", "table_lines", "variation_lines", "zvd_parameters"]

FIRMWARE = ("klipper", "kalico", "rrf", "marlin", "prusa")
#: the variables the firmware knobs and the G-code post-processor follow: name -> what
VARIABLES = {"bed_mass_g": "mass", "z_mm": "z"}
_AXES = ("x", "y")


def zvd_parameters(shaper: Any) -> tuple[float, float]:
    """Frequency (Hz) and damping ratio of a ZVD shaper, read from its impulses.

    Parameters
    ----------
    shaper : Shaper
        A three-impulse ZVD.

    Returns
    -------
    (float, float)
        The frequency and damping the firmware's ZVD needs to run this shaper.

    Raises
    ------
    ParameterError
        When `shaper` is not a ZVD.
    """
    a = np.asarray(getattr(shaper, "amplitudes", ()), dtype=float)
    t = np.asarray(getattr(shaper, "times", ()), dtype=float)
    ok = a.size == 3 and t[2] > 0 and abs(t[1] - t[2] / 2) <= 1e-9 * t[2]
    k = a[1] / (2 * a[0]) if ok else math.nan
    if not ok or not 0 < k <= 1 or abs(a[2] / a[0] - k * k) > 1e-9:
        raise check.ParameterError(
            "firmware commands need ZVD cells (build the table with design='zvd'), got "
            f"{getattr(shaper, 'name', '') or 'a shaper'} of {a.size} impulses")
    log_k = -math.log(k)
    z = log_k / math.hypot(math.pi, log_k)
    return 1.0 / (t[2] * math.sqrt(1.0 - z * z)), z


def cell_command(shaper: Any, firmware: str, axis: str = "y") -> str:
    """The G-code line that makes a firmware run one cell's ZVD on an axis.

    Parameters
    ----------
    shaper : Shaper
        The cell's ZVD.
    firmware : {"klipper", "kalico", "rrf", "marlin", "prusa"}
        The target.
    axis : {"x", "y"}
        The axis shaped (RRF shapes every axis with one shaper).

    Returns
    -------
    str
        One line, no line ending.
    """
    fw = check.choice("firmware", firmware, FIRMWARE)
    ax = check.choice("axis", axis, _AXES).upper()
    f, z = zvd_parameters(shaper)
    if fw in {"klipper", "kalico"}:
        return (f"SET_INPUT_SHAPER SHAPER_TYPE_{ax}=zvd SHAPER_FREQ_{ax}={f:.3f} "
                f"DAMPING_RATIO_{ax}={z:.4f}")
    if fw == "rrf":
        return f'M593 P"zvd" F{f:.3f} S{z:.4f}'
    if fw == "marlin":
        return f"M493 S1 {ax} C2 A{f:.3f} I{z:.4f}"
    return f"M593 {ax} T1 F{f:.3f} D{z:.4f}"


def _as_gcode(lines: tuple[str, ...], firmware: str, axis: str) -> str:
    """The one G-code line of a firmware fit (Klipper's config keys as SET_INPUT_SHAPER)."""
    if firmware not in {"klipper", "kalico"}:
        return lines[0]
    keys = dict(line.split(": ", 1) for line in lines)
    ax = axis.upper()
    kind = keys.get(f"shaper_type_{axis}", "")
    if set(keys) != {f"shaper_type_{axis}", f"shaper_freq_{axis}", f"damping_ratio_{axis}"} \
            or not kind.replace("_", "").isalnum():
        raise check.ParameterError(
            f"{firmware}: the closest shaper it runs ({kind or 'custom'}) cannot be set by "
            "SET_INPUT_SHAPER in G-code; build the table with design='zvd'")
    return (f"SET_INPUT_SHAPER SHAPER_TYPE_{ax}={kind} SHAPER_FREQ_{ax}="
            f"{keys[f'shaper_freq_{axis}']} DAMPING_RATIO_{ax}={keys[f'damping_ratio_{axis}']}")


def cell_commands(table: Any, firmware: str, axis: str = "y"
                  ) -> tuple[list[str], list[float | None]]:
    """Every cell's command, and the worst V of what a fitted cell runs.

    A ZVD cell is run as it is (:func:`cell_command`; None). Any other cell (a robust, EI or
    CV table) is fitted to the firmware's shapers over its box, the cell's frequency range by
    the table's damping range (:func:`inputshaping.fit_firmware`: the shortest the firmware
    runs within max(the cell's V, vtol)); its worst V there is returned beside the command.

    Parameters
    ----------
    table : Schedule
        The table.
    firmware : {"klipper", "kalico", "rrf", "marlin", "prusa"}
        The target (Kalico is fitted with Klipper's named shapers, which it runs too).
    axis : {"x", "y"}
        The axis shaped.

    Returns
    -------
    (list of str, list of float or None)
        One G-code line per cell; the fitted cells' worst V (None for ZVD cells).

    Raises
    ------
    ParameterError
        When the closest shaper cannot be set by G-code (a custom shaper in Klipper/Kalico).
    """
    from inputshaping.firmware import fit_firmware

    fw = check.choice("firmware", firmware, FIRMWARE)
    ax = check.choice("axis", axis, _AXES)
    lines: list[str] = []
    worst: list[float | None] = []
    for c in table.cells:
        try:
            lines.append(cell_command(c.shaper, fw, ax))
            worst.append(None)
            continue
        except check.ParameterError:
            pass
        target = "klipper" if fw == "kalico" else fw
        fit = fit_firmware(c.shaper, target, box=(c.frequency_range, table.damping_range),
                           vtol=table.vtol, axis=ax)
        lines.append(_as_gcode(fit.lines, fw, ax))
        worst.append(float(fit.cost["after"]))
    return lines, worst


def table_lines(table: Any, variable: str, firmware: str, axis: str = "y") -> list[str]:
    """One comment-and-command line per cell: what the post-processor inserts, and where.

    Parameters
    ----------
    table : Schedule
        A table of ZVD cells.
    variable : str
        The table's variable (for the comments).
    firmware : str
        One of :data:`FIRMWARE`.
    axis : {"x", "y"}
        The axis shaped.

    Returns
    -------
    list of str
        ``"; <variable> <low>..<high>: <command>"`` per cell.
    """
    lines, worst = cell_commands(table, firmware, axis)
    return [f"; {variable} {c.low:g}..{c.high:g}: {line}" + (
        "" if v is None else f" (fitted: V <= {100 * v:.2f} % over the cell's box)")
        for c, line, v in zip(table.cells, lines, worst, strict=True)]


@dataclass(frozen=True)
class PrusaWeight:
    """Prusa's weight adjustment fitted to a mass table: ``M593 Y ... A M`` and ``M74 W``.

    Attributes
    ----------
    frequency : float
        F, the Y frequency (Hz) with nothing on the bed.
    delta : float
        A (Hz, < 0): the change at the mass limit.
    mass_limit : float
        M (g): the table's upper end; beyond it the frequency stays at F + A.
    damping : float
        D, the ZVD's damping ratio (the cells' mean).
    damping_range : (float, float)
        The table's damping ratios (the check's).
    vtol : float
        The table's tolerance (nan when the line follows a model, not a table).
    """

    frequency: float
    delta: float
    mass_limit: float
    damping: float
    damping_range: tuple[float, float]
    vtol: float

    @property
    def line(self) -> str:
        """The ``M593 Y T1 F D A M`` line that sets it up."""
        return (f"M593 Y T1 F{self.frequency:.3f} D{self.damping:.4f} A{self.delta:.3f} "
                f"M{self.mass_limit:.1f}")

    def frequency_at(self, grams: float) -> float:
        """The Y frequency Prusa's firmware runs after ``M74 W<grams>``."""
        t = min(max(grams, 0.0), self.mass_limit) / self.mass_limit
        return self.frequency + t * self.delta

    def worst(self, grams: float, frequency_range: tuple[float, float]) -> float:
        """Worst V of the ZVD run after ``M74 W<grams>`` over a frequency box."""
        from inputshaping.impulse import zvd
        from inputshaping.sensitivity import residual_vibration

        shaper = zvd(self.frequency_at(grams), self.damping)
        f = np.linspace(*frequency_range, 41)
        return max(float(np.max(residual_vibration(shaper, f, z)))
                   for z in np.linspace(*self.damping_range, 5))


def prusa_line(masses: Any, frequencies: Any, mass_limit: float, *, damping: float,
               damping_range: tuple[float, float], vtol: float = math.nan) -> PrusaWeight:
    """Prusa's weight adjustment through target (mass, frequency) points.

    The one fit both Prusa outputs use: F and A are the least-squares line F + A W / M through
    the points, M the mass limit; what the points are says when the print sends ``M74``
    (:func:`prusa_weight`: at each cell's entry; :func:`variation_lines`: continually).

    Parameters
    ----------
    masses, frequencies : array_like
        The points (g, Hz), at least one.
    mass_limit : float
        M (g), > 0.
    damping : float
        The ZVD's damping ratio D.
    damping_range : (float, float)
        The damping ratios the result's checks cover.
    vtol : float
        The tolerance the checks are judged by (nan: none).

    Returns
    -------
    PrusaWeight
        Rounded as its line prints it (the checks are of what the firmware is sent).

    Raises
    ------
    ParameterError
        When M is not > 0, the points start below 0 g, or the frequency does not fall with
        the mass (Prusa's A must be < 0).
    """
    v = np.asarray(masses, dtype=float)
    f = np.asarray(frequencies, dtype=float)
    if not mass_limit > 0 or v.min() < 0:
        raise check.ParameterError(f"Prusa's weight adjustment needs grams >= 0 up to a mass "
                                   f"limit > 0, got [{v.min():g}, {mass_limit:g}]")
    slope, f0 = np.polyfit(v, f, 1) if v.size > 1 else (0.0, f[0])
    if not slope < 0:
        raise check.ParameterError(
            "Prusa's weight adjustment needs a frequency falling with the mass (A < 0); got "
            f"{slope:.3g} Hz/g")
    return PrusaWeight(round(float(f0), 3), round(float(slope * mass_limit), 3),
                       round(float(mass_limit), 1), round(float(damping), 4),
                       (float(damping_range[0]), float(damping_range[1])), float(vtol))


def prusa_weight(table: Any) -> PrusaWeight:
    """Prusa's weight adjustment that follows a table of ZVD cells over ``bed_mass_g``.

    ``M74 W`` is sent as each cell is entered, with the grams laid, and the firmware's
    frequency then stays until the next cell: so the line (:func:`prusa_line`) goes through
    (each cell's lower mass, its ZVD's frequency), and the firmware runs each cell's own
    frequency where the cell starts (exactly when those points are on a line). What each cell
    then gets is checked by :meth:`PrusaWeight.worst` over its box.

    Parameters
    ----------
    table : Schedule
        ZVD cells over grams on the bed, starting at >= 0 g.

    Returns
    -------
    PrusaWeight

    Raises
    ------
    ParameterError
        When the cells are not ZVD, the table starts below 0 g, or the frequency does not
        fall with the mass (Prusa's A must be < 0).
    """
    fz = np.array([zvd_parameters(c.shaper) for c in table.cells])
    return prusa_line([c.low for c in table.cells], fz[:, 0], table.variable_range[1],
                      damping=float(np.mean(fz[:, 1])), damping_range=table.damping_range,
                      vtol=table.vtol)


def _line_fit(variation: Any, lo: float, hi: float) -> tuple[float, float]:
    """Intercept at 0 and slope of the least-squares line of the model over [lo, hi]."""
    v = np.linspace(lo, hi, 201)
    slope, intercept = np.polyfit(v, variation.frequency(v), 1)
    return float(intercept), float(slope)


def _line_worst(variation: Any, intercept: float, slope: float, lo: float, hi: float, *,
                damping: float) -> float:
    """Worst V of a ZVD at ``intercept + slope v`` over the model's simultaneous band."""
    from inputshaping.impulse import zvd
    from inputshaping.sensitivity import residual_vibration

    v = np.linspace(lo, hi, 41)
    b_lo, b_hi = variation.band(v, simultaneous=True)
    frac = np.linspace(0.0, 1.0, 21)
    f = b_lo[:, None] + frac[None, :] * (b_hi - b_lo)[:, None]
    ratio = f / (intercept + slope * v)[:, None]
    z_lo, z_hi = variation.damping_range
    worst = 0.0
    base = zvd(1.0, damping)
    for z in np.linspace(z_lo, z_hi, 5):
        worst = max(worst, float(np.max(residual_vibration(base, ratio.ravel(), z))))
    return worst


def variation_lines(variation: Any, firmware: str, *, table: Any = None, axis: str = "y",
                    filament_diameter: float = 1.75, density: float = 1.24) -> list[str]:
    """Firmware lines for a fitted variation.

    Parameters
    ----------
    variation : Variation
        The fitted model (:func:`~inputshaping.calibrate_variation`).
    firmware : {"klipper", "kalico", "rrf", "marlin", "prusa"}
        The target: Klipper, Kalico and RRF get the table's commands (for the post-processor),
        Marlin its dynamic-frequency line (``M493 D1`` for z_mm, ``D2`` for bed_mass_g), Prusa
        ``M593 ... A M`` with the M74 a print must send (bed_mass_g only).
    table : Schedule, optional
        The ZVD table (needed for Klipper, Kalico and RRF; default ``variation.schedule()``).
    axis : {"x", "y"}
        The axis shaped (Prusa's weight adjustment is Y only).
    filament_diameter : float
        Filament diameter in mm (Marlin's mass proxy).
    density : float
        Filament density in g/cm³ (Marlin's mass proxy; PLA about 1.24).

    Returns
    -------
    list of str
        G-code lines; lines starting with ``;`` are comments saying what the numbers mean.
    """
    fw = check.choice("firmware", firmware, FIRMWARE)
    ax = check.choice("axis", axis, _AXES)
    d = check.positive("filament_diameter", filament_diameter)
    rho = check.positive("density", density)
    what = VARIABLES.get(variation.variable)
    lo, hi = variation.variable_range
    z_lo, z_hi = variation.damping_range
    z = 0.5 * (z_lo + z_hi)
    if fw in {"klipper", "kalico", "rrf"}:
        t = variation.schedule() if table is None else table
        return [f"; {len(t.cells)} cells of {variation.variable}; insert them with "
                f"inputshaping gcode-schedule --table TABLE.json --firmware {fw}",
                *table_lines(t, variation.variable, fw, ax)]
    if what is None:
        raise check.ParameterError(
            f"{fw} follows only {' or '.join(VARIABLES)}, not {variation.variable!r}")
    if fw == "prusa":
        if what != "mass" or ax != "y":
            raise check.ParameterError("Prusa's weight adjustment follows bed_mass_g on Y only")
        # the print sends its mass continually: the line follows the model itself
        v = np.linspace(lo, hi, 201)
        w = prusa_line(v, variation.frequency(v), hi, damping=z,
                       damping_range=variation.damping_range)
        worst = _line_worst(variation, w.frequency, w.delta / w.mass_limit, lo, hi, damping=z)
        return [w.line,
                "; then the print sends M74 W<grams now on the bed> as it grows: the Y "
                f"frequency is F + A W / M, {w.frequency:.2f} Hz at 0 g to "
                f"{w.frequency + w.delta:.2f} Hz at {hi:g} g",
                f"; this line's ZVD leaves V <= {100 * worst:.2f} % over the model's "
                f"{100 * variation.confidence:g} % band ({lo:g}..{hi:g} g)"]
    base, slope = _line_fit(variation, lo, hi)
    worst = _line_worst(variation, base, slope, lo, hi, damping=z)
    if what == "z":
        mode, k, unit = 1, slope, "Hz per mm of Z"
        proxy = "; D1: f = A + F z, z the height in mm"
    else:
        g_per_mm = rho * math.pi * d * d / 4000.0
        mode, k, unit = 2, slope * g_per_mm, "Hz per mm of filament"
        proxy = (f"; D2: f = A + F e, e the E axis position (mm of filament): 1 g = "
                 f"{1 / g_per_mm:.1f} mm of {d:g} mm filament at {rho:g} g/cm3; absolute E "
                 "(M82) without G92 E resets, or the proxy restarts")
    return [f"M493 S1 {ax.upper()} C2 A{base:.3f} I{z:.4f} F{k:.6g}", f"M493 D{mode}",
            f"; F = {k:.6g} {unit}", proxy,
            f"; this line's ZVD leaves V <= {100 * worst:.2f} % over the model's "
            f"{100 * variation.confidence:g} % band ({lo:g}..{hi:g})"]
