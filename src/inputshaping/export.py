"""Export a shaper for firmware: a C header for the ishape library, a RepRapFirmware command, JSON.

* ``"c-header"``: the digital shaper (an impulse shaper is discretized at `fs`) or the SOS
  coefficients as initializer macros, in float64 and float32 decimal literals with 17
  significant digits (round-trip exact, and valid C89/C99/C++98 and later), with the sizes the
  ishape C library needs (see ``c/include/ishape.h``). An impulse shaper discretized with the
  split method has up to two taps per impulse (each impulse between two samples is split onto
  both), so a 16-impulse shaper with its first impulse at t = 0 becomes 31 taps.
* ``"rrf"``: ``M593 P"custom" H... T...`` for RepRapFirmware 3.4+, whose custom shaper takes
  at most five impulses: H lists the cumulative amplitudes of every impulse but the last, T the
  intervals between successive impulses in seconds.
* ``"json"``: the shaper file of :mod:`inputshaping.schema`; with `fs`, an impulse shaper is
  written as the digital shaper that runs at that rate.
* ``"klipper"``, ``"kalico"``, ``"marlin"``, ``"prusa"`` (and ``"rrf"`` for a shaper it cannot
  run as it is): the configuration lines or G-code of the closest shaper the firmware runs,
  chosen by :func:`inputshaping.fit_firmware` over a box of modes (the shaper's own design box,
  or the one given), with the cost before and after (:func:`firmware_export`); a firmware
  that cannot reach the box's tolerance is refused with one line saying how close it gets.
  A smoother exports as ``"c-header"`` through its sampled FIR at `fs`.

A :class:`~inputshaping.Schedule` (the table JSON of ``inputshaping schedule -o``, read by
:func:`load`) exports as ``"c-header"`` for the C runtime's ``ishape_sched_*`` (impulse cells,
discretized at `fs`, every cell's taps after one another with their offsets) or
``ishape_sched_sos_*`` (IIR cells, scaled to unit DC gain per section and padded with identity
sections to one count, as :func:`inputshaping.tvshaping.switch_sos` runs them), with the cell
edges in both precisions; see :func:`schedule_header`.
"""

from __future__ import annotations

import json
import os
import re
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping import schema
from inputshaping.protocol import AnyShaper, check_rate, require_shaper
from inputshaping.schedule.table import filtered
from inputshaping.shaper import DigitalShaper, Shaper

__all__ = ["DEFAULT_MAX_DELAY", "FORMATS", "RRF_MAX_IMPULSES", "c_header", "export",
           "firmware_export", "load", "rrf_command", "schedule_header"]

FORMATS = ("c-header", "rrf", "json", "klipper", "kalico", "marlin", "prusa")
# the formats that take the lines of a fit to the firmware
_FIRMWARE_FORMATS = ("rrf", "klipper", "kalico", "marlin", "prusa")
# Longest delay (samples) exported by default: a 64k-entry history buffer per axis.
DEFAULT_MAX_DELAY = 65536
# RepRapFirmware's custom shaper: 4 "extra" impulses after the first (MaxExtraImpulses).
RRF_MAX_IMPULSES = 5
_BLOCK = 64
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _digital(shaper: AnyShaper, fs: float | None, max_delay: int) -> DigitalShaper:
    return _bounded(_sampled(shaper, fs), max_delay)


def _sampled(shaper: AnyShaper, fs: float | None) -> Any:
    """The shaper at the export's rate: `fs`, or its own (an impulse shaper has none)."""
    if shaper.fs is None and fs is None:
        raise check.ParameterError("fs is required to export an impulse shaper as samples")
    return shaper.sampled(shaper.fs if fs is None else fs)


def _bounded(shaper: DigitalShaper, max_delay: int) -> DigitalShaper:
    if shaper.max_delay > max_delay:
        raise check.ParameterError(
            f"the shaper needs a delay of {shaper.max_delay} samples "
            f"({shaper.duration:.6g} s at {shaper.fs:g} Hz), above the buffer limit "
            f"max_delay = {max_delay}")
    return shaper


def _macro_name(name: str | None, shaper: AnyShaper) -> str:
    if name is not None:
        if not _IDENTIFIER.fullmatch(name):
            raise check.ParameterError(
                f"name must be a C identifier ([A-Za-z_][A-Za-z0-9_]*), got {name!r}")
        return name.upper()
    base = re.sub(r"[^A-Za-z0-9_]", "_", shaper.name or "shaper").strip("_") or "shaper"
    return ("S_" + base if base[0].isdigit() else base).upper()


def _initializer(values: list[str], per_line: int = 4) -> str:
    rows = [", ".join(values[i:i + per_line]) for i in range(0, len(values), per_line)]
    return "{ \\\n    " + ", \\\n    ".join(rows) + " \\\n}"


def _decimal(value: float) -> str:
    """A C decimal floating literal with 17 significant digits: round-trip exact in float64.

    Decimal, not hexadecimal: C++ before C++17 has no hex float literals.
    """
    text = f"{float(value):.17g}"
    return text if any(ch in text for ch in ".e") else text + ".0"


def _literals64(values: Any) -> list[str]:
    return [_decimal(v) for v in np.asarray(values, dtype=np.float64)]


def _literals32(values: Any) -> list[str]:
    single = np.asarray(values, dtype=np.float64)
    if np.any(np.abs(single) > np.finfo(np.float32).max):
        raise check.ParameterError("a coefficient does not fit in float32")
    # 17 digits of the float32 value itself: the compiler's rounding to float gives it back
    return [_decimal(v) + "f" for v in single.astype(np.float32)]


def c_header(shaper: AnyShaper, fs: float | None = None, name: str | None = None, *,
             max_delay: int = DEFAULT_MAX_DELAY) -> str:
    """A C header with the shaper as static data for the ishape C library.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper or SosShaper
        The shaper; an impulse shaper is discretized at `fs` (split method).
    fs : float, optional
        Sampling rate in Hz, > 0: required for an impulse shaper, must match otherwise.
    name : str, optional
        Prefix of the macros, a C identifier (upper-cased); default from the shaper's name.
    max_delay : int, optional
        Longest delay accepted in samples, >= 0 (the history buffer limit).

    Returns
    -------
    str
        The header text: sizes and initializer macros (``NAME_DELAYS``, ``NAME_GAINS_F64``,
        ``NAME_GAINS_F32`` or ``NAME_SOS_F64``, ``NAME_SOS_F32``) and a usage example.
    """
    max_delay = check.integer("max_delay", max_delay, 0)
    if fs is not None:
        fs = check.positive("fs", fs)
    require_shaper(shaper, "c_header")
    macro = _macro_name(name, shaper)
    guard = f"{macro}_ISHAPE_H"
    sampled = _sampled(shaper, fs)
    about, usage, body = sampled.c_parts(macro, max_delay)
    if shaper.sampling:  # how the kind went onto the grid
        about += "\n" + textwrap.fill(shaper.sampling, 95, initial_indent=" * ",
                                      subsequent_indent=" * ")
    label = shaper.name or "shaper"
    head = (f"/*\n * {label} for the ishape C library, written by `inputshaping export`.\n"
            f"{about}\n * The float literals are decimal with 17 significant digits: exact in "
            "their precision.\n *\n"
            f" * Usage, in float64 (float32: the same with float, the _F32 macros and the\n"
            f" * _f32 types and functions):\n"
            f" *   #include \"ishape.h\"\n{usage}\n */")
    return "\n".join([head, f"#ifndef {guard}", f"#define {guard}", "", *body, "",
                      f"#endif /* {guard} */", ""])


def sections_c_parts(shaper: Any, macro: str, max_delay: int = 0) -> tuple[str, str, list[str]]:
    """The about text, usage and macros of an SOS cascade (`max_delay` does not apply).

    What :meth:`~inputshaping.SosShaper.c_parts` answers for :func:`c_header`.
    """
    sos = np.asarray(shaper.sos, dtype=np.float64)
    n = sos.shape[0]
    about = (f" * SOS cascade (direct form II transposed, scipy's layout b0 b1 b2 a0 a1 a2):\n"
             f" * {n} sections at fs = {shaper.fs:g} Hz.")
    usage = (f" *   static const double sos[6 * {macro}_N_SECTIONS] = {macro}_SOS_F64;\n"
             f" *   static double state[{macro}_STATE_LEN];\n"
             f" *   ishape_sos_f64 axis;\n"
             f" *   ishape_sos_init_f64(&axis, sos, {macro}_N_SECTIONS, state);")
    body = [f"#define {macro}_FS_HZ {float(shaper.fs)!r}",
            f"#define {macro}_N_SECTIONS {n}u",
            f"#define {macro}_STATE_LEN {2 * n}u",
            f"#define {macro}_SOS_F64 {_initializer(_literals64(sos.ravel()), 6)}",
            f"#define {macro}_SOS_F32 {_initializer(_literals32(sos.ravel()), 6)}"]
    return about, usage, body


def taps_c_parts(shaper: DigitalShaper, macro: str, max_delay: int
                 ) -> tuple[str, str, list[str]]:
    """The about text, usage and macros of a digital shaper's taps (delays <= `max_delay`).

    What :meth:`~inputshaping.DigitalShaper.c_parts` answers for :func:`c_header`.
    """
    d = _bounded(shaper, max_delay)
    about = (f" * Digital impulse shaper: {d.n_impulses} taps at fs = {d.fs:g} Hz, longest "
             f"delay {d.max_delay} samples\n * ({d.duration:.6g} s), gains summing to "
             f"{d.dc_gain:.17g}.")
    usage = (f" *   static const uint32_t delays[{macro}_N_TAPS] = {macro}_DELAYS;\n"
             f" *   static const double gains[{macro}_N_TAPS] = {macro}_GAINS_F64;\n"
             f" *   static double buffer[{macro}_BUFFER_LEN];\n"
             f" *   ishape_digital_f64 axis;\n"
             f" *   ishape_digital_init_f64(&axis, delays, gains, {macro}_N_TAPS, buffer,\n"
             f" *                           {macro}_BUFFER_LEN);")
    body = [f"#define {macro}_FS_HZ {float(d.fs)!r}",
            f"#define {macro}_N_TAPS {d.n_impulses}u",
            f"#define {macro}_MAX_DELAY {d.max_delay}u",
            f"/* history for process() blocks of {_BLOCK} samples; "
            f"{macro}_MAX_DELAY + 1u is the minimum */",
            f"#define {macro}_BUFFER_LEN ({macro}_MAX_DELAY + {_BLOCK}u)",
            f"#define {macro}_DELAYS {_initializer([f'{int(v)}u' for v in d.delays], 8)}",
            f"#define {macro}_GAINS_F64 {_initializer(_literals64(d.gains))}",
            f"#define {macro}_GAINS_F32 {_initializer(_literals32(d.gains))}"]
    return about, usage, body


def _edges(table: Any) -> tuple[list[str], list[str]]:
    """The cell edges as float64 and float32 literals, strictly increasing in both."""
    edges = np.asarray(table.boundaries, dtype=np.float64)
    if np.any(np.diff(edges.astype(np.float32)) <= 0):
        raise check.ParameterError("the table's cell edges must stay strictly increasing in "
                                   "float32 (cells too narrow for the C runtime's _f32 table)")
    return _literals64(edges), _literals32(edges)


def schedule_header(table: Any, fs: float | None = None, name: str | None = None, *,
                    max_delay: int = DEFAULT_MAX_DELAY) -> str:
    """A C header with a schedule table as static data for the C runtime.

    Parameters
    ----------
    table : Schedule
        The table (:func:`inputshaping.schedule`).
    fs : float, optional
        Sampling rate in Hz, > 0: required for impulse cells, must match IIR cells.
    name : str, optional
        Prefix of the macros, a C identifier (upper-cased); default ``SCHEDULE``.
    max_delay : int, optional
        Longest delay accepted in samples over all cells, >= 0.

    Returns
    -------
    str
        The header: ``NAME_N_CELLS``, ``NAME_BOUNDS_F64``/``_F32`` (``n_cells + 1`` edges),
        and for impulse cells ``NAME_OFFSETS``, ``NAME_DELAYS``, ``NAME_GAINS_F64``/``_F32``,
        ``NAME_BUFFER_LEN``; for IIR cells ``NAME_N_SECTIONS``, ``NAME_SOS_F64``/``_F32``,
        ``NAME_STATE_LEN``; and a usage example.
    """
    from inputshaping.schedule import Schedule
    from inputshaping.tvshaping.handover import padded_sections

    if not isinstance(table, Schedule):
        raise TypeError(f"table must be a Schedule, got {type(table).__name__}")
    max_delay = check.integer("max_delay", max_delay, 0)
    if fs is not None:
        fs = check.positive("fs", fs)
    macro = _macro_name(name, Shaper([1.0], [0.0], name="schedule"))
    guard = f"{macro}_ISHAPE_H"
    e64, e32 = _edges(table)
    n = len(table.cells)
    lo, hi = table.variable_range
    common = [f"#define {macro}_N_CELLS {n}u",
              f"#define {macro}_BOUNDS_F64 {_initializer(e64)}",
              f"#define {macro}_BOUNDS_F32 {_initializer(e32)}"]
    if filtered(table.design):
        for c in table.cells:
            check_rate(c.shaper.fs, fs)
        sos = padded_sections([c.shaper for c in table.cells])
        k = sos.shape[1]
        about = (f" * {n} Chebyshev II cells of {k} sections at fs = {table.cells[0].shaper.fs:g}"
                 " Hz, each section scaled to\n * unit DC gain (the first carries the rest), "
                 "padded with identity sections; cell c's\n * rows start at "
                 f"{macro}_SOS_F64[6 * {macro}_N_SECTIONS * c].")
        usage = (f" *   static const double sos[6 * {macro}_N_SECTIONS * {macro}_N_CELLS] = "
                 f"{macro}_SOS_F64;\n"
                 f" *   static const double bounds[{macro}_N_CELLS + 1] = {macro}_BOUNDS_F64;\n"
                 f" *   static double state[{macro}_STATE_LEN];\n"
                 f" *   ishape_sched_sos_f64 axis;\n"
                 f" *   ishape_sched_sos_init_f64(&axis, sos, {macro}_N_SECTIONS, bounds, "
                 f"{macro}_N_CELLS, state);\n"
                 f" *   y = ishape_sched_sos_step_f64(&axis, x, variable);")
        body = [f"#define {macro}_FS_HZ {float(table.cells[0].shaper.fs)!r}", *common,
                f"#define {macro}_N_SECTIONS {k}u",
                f"#define {macro}_STATE_LEN {6 * k}u",
                f"#define {macro}_SOS_F64 {_initializer(_literals64(sos.ravel()), 6)}",
                f"#define {macro}_SOS_F32 {_initializer(_literals32(sos.ravel()), 6)}"]
    else:
        cells = [_digital(c.shaper, fs, max_delay) for c in table.cells]
        offsets = np.cumsum([0] + [d.n_impulses for d in cells])
        longest = max(d.max_delay for d in cells)
        about = (f" * {n} digital cells ({table.design}) at fs = {cells[0].fs:g} Hz, "
                 f"{int(offsets[-1])} taps in all, longest delay {longest} samples;\n"
                 f" * cell c's taps are {macro}_OFFSETS[c] .. {macro}_OFFSETS[c + 1] - 1.")
        usage = (f" *   static const uint32_t offsets[{macro}_N_CELLS + 1] = {macro}_OFFSETS;\n"
                 f" *   static const uint32_t delays[{macro}_N_TAPS] = {macro}_DELAYS;\n"
                 f" *   static const double gains[{macro}_N_TAPS] = {macro}_GAINS_F64;\n"
                 f" *   static const double bounds[{macro}_N_CELLS + 1] = {macro}_BOUNDS_F64;\n"
                 f" *   static double buffer[{macro}_BUFFER_LEN];\n"
                 f" *   ishape_sched_f64 axis;\n"
                 f" *   ishape_sched_init_f64(&axis, offsets, delays, gains, bounds, "
                 f"{macro}_N_CELLS,\n"
                 f" *                         ISHAPE_SCHED_STEADY, 1e-9, buffer, "
                 f"{macro}_BUFFER_LEN);\n"
                 f" *   y = ishape_sched_step_f64(&axis, x, variable);")
        body = [f"#define {macro}_FS_HZ {float(cells[0].fs)!r}", *common,
                f"#define {macro}_N_TAPS {int(offsets[-1])}u",
                f"#define {macro}_MAX_DELAY {longest}u",
                f"#define {macro}_BUFFER_LEN ({macro}_MAX_DELAY + 1u)",
                f"#define {macro}_OFFSETS {_initializer([f'{int(v)}u' for v in offsets], 8)}",
                f"#define {macro}_DELAYS "
                f"{_initializer([f'{int(v)}u' for d in cells for v in d.delays], 8)}",
                f"#define {macro}_GAINS_F64 "
                f"{_initializer(_literals64(np.concatenate([d.gains for d in cells])))}",
                f"#define {macro}_GAINS_F32 "
                f"{_initializer(_literals32(np.concatenate([d.gains for d in cells])))}"]
    head = (f"/*\n * Schedule table for the ishape C runtime, written by `inputshaping export`:"
            f"\n * variable range [{lo:.17g}, {hi:.17g}], meets vtol "
            f"{table.vtol:g}: {'yes' if table.meets else 'no'}.\n{about}\n"
            " * A variable below the first edge or above the last takes the first or last "
            "cell (clamped).\n *\n"
            f" * Usage, in float64 (float32: the same with float, the _F32 macros and the\n"
            f" * _f32 types and functions):\n"
            f" *   #include \"ishape.h\"\n{usage}\n */")
    return "\n".join([head, f"#ifndef {guard}", f"#define {guard}", "", *body, "",
                      f"#endif /* {guard} */", ""])


def load(path: str | os.PathLike[str]) -> Any:
    """Read what ``inputshaping export`` takes: a shaper file or a schedule table file.

    Parameters
    ----------
    path : str or os.PathLike
        A JSON file of :mod:`inputshaping.schema`, or of :meth:`Schedule.to_dict`.

    Returns
    -------
    Shaper, DigitalShaper, SosShaper or Schedule
        What the file holds.
    """
    from inputshaping.schedule import Schedule
    from inputshaping.schedule.table import SCHEMA

    data = schema.read_json(path)  # bounded and checked, one-line errors naming the file
    if isinstance(data, dict) and data.get("schema") == SCHEMA:
        try:
            return Schedule.from_dict(data)
        except (check.ParameterError, TypeError, KeyError, ValueError) as exc:
            raise check.ParameterError(f"{Path(path)}: {exc}") from None
    try:
        return schema.from_dict(data)
    except (check.ParameterError, TypeError) as exc:
        raise check.ParameterError(f"{Path(path)}: {exc}") from None


def _rrf_impulses(shaper: AnyShaper) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(cumulative amplitudes, times) of the impulses RRF would run, or a one-line refusal."""
    if not callable(getattr(shaper, "staircase", None)):
        raise TypeError(f"rrf_command takes a shaper, got {type(shaper).__name__}")
    n = shaper.n_impulses
    if n is None:
        raise check.ParameterError(
            f"the rrf format takes impulse shapers only; {type(shaper).__name__} "
            f"{shaper.name or ''} has no impulses (an IIR (SOS) shaper or a kernel)")
    t, held, final = shaper.staircase()
    if np.any(np.diff(held, prepend=0.0) < 0) or not abs(final - 1.0) <= 1e-9:
        raise check.ParameterError("the rrf format needs non-negative impulses (gains) "
                                   "summing to 1")
    if not 2 <= n <= RRF_MAX_IMPULSES:
        raise check.ParameterError(
            f"RepRapFirmware's custom shaper takes 2 to {RRF_MAX_IMPULSES} impulses; "
            f"{shaper.name or 'this shaper'} has {n} (use --format c-header or json)")
    return held / final, t


def rrf_as_is(shaper: AnyShaper) -> bool:
    """Whether RRF runs the shaper as it is (else it is fitted over its design box).

    As it is when RRF can run it, or when it names no box to fit over (:func:`rrf_command`
    then says why it cannot).
    """
    from inputshaping.firmware import design_box

    try:
        _rrf_impulses(shaper)
    except check.ParameterError:
        return design_box(shaper) is None
    return True


def rrf_command(shaper: AnyShaper) -> str:
    """The RepRapFirmware ``M593 P"custom"`` command of an impulse shaper (2 to 5 impulses).

    Parameters
    ----------
    shaper : Shaper or DigitalShaper
        An impulse shaper of 2 to 5 non-negative impulses summing to one (its staircase);
        a kind without impulses (an IIR filter, a smoother) is refused.

    Returns
    -------
    str
        ``M593 P"custom" H<h1>:...:<hn-1> T<dt1>:...:<dtn-1>`` with ``h_i`` the cumulative
        amplitudes and ``dt_i`` the intervals between impulses in seconds.
    """
    held, times = _rrf_impulses(shaper)
    return ('M593 P"custom" H' + ":".join(f"{v:.7g}" for v in held[:-1])
            + " T" + ":".join(f"{v:.7g}" for v in np.diff(times)))


def firmware_export(shaper: AnyShaper, firmware: str, box: Any = None, *,
                    vtol: float = 0.05) -> tuple[str, Any]:
    """The lines a firmware needs for the closest shaper it runs, and the fit.

    Parameters
    ----------
    shaper : any shaper
        The shaper wanted.
    firmware : {"rrf", "klipper", "kalico", "marlin", "prusa"}
        The firmware.
    box : ((float, float), (float, float)), optional
        ``(frequency_range, damping_range)`` the cost is measured over (default: the shaper's
        design box, see :func:`inputshaping.fit_firmware`).
    vtol : float, optional
        The worst V the fit may reach when the shaper's own is lower.

    Returns
    -------
    (str, FirmwareFit)
        The text (ending with a newline) and the fit with its cost.

    Raises
    ------
    ParameterError
        If nothing the firmware runs reaches ``max(cost of the shaper, vtol)``: one line
        saying how close the closest gets.
    """
    from inputshaping.firmware import fit_firmware

    fmt = check.choice("format", firmware, _FIRMWARE_FORMATS)
    if fmt == "rrf" and not shaper.fir:
        rrf_command(shaper)  # a response that never ends is refused, not fitted (a kernel is)
    fit = fit_firmware(shaper, fmt, box=box, vtol=vtol)
    c = fit.cost
    allowed = max(c["before"], vtol) * (1 + 1e-9)
    if not c["after"] <= allowed:
        raise check.ParameterError(
            f"{fmt} runs no shaper with {c['metric']} <= {allowed:.4g}: the closest "
            f"({getattr(fit.shaper, 'name', '')}) reaches {c['after']:.4g} (use --format "
            "c-header or json)")
    return "\n".join(fit.lines) + "\n", fit


def export(shaper: AnyShaper, fmt: str, fs: float | None = None, name: str | None = None, *,
           max_delay: int = DEFAULT_MAX_DELAY, box: Any = None) -> str:
    """Export a shaper in one of :data:`FORMATS`; returns the text to write.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper, SosShaper or Schedule
        The shaper, or a schedule table (``"c-header"`` or ``"json"``).
    fmt : {"c-header", "rrf", "json", "klipper", "kalico", "marlin", "prusa"}
        The format (module docstring).
    fs : float, optional
        Sampling rate in Hz, > 0 (see :func:`c_header`; with ``"json"`` it discretizes an
        impulse shaper; ``"rrf"`` ignores it).
    name : str, optional
        C macro prefix for ``"c-header"``.
    max_delay : int, optional
        Longest delay accepted in samples, for the sampled formats.
    box : ((float, float), (float, float)), optional
        The box a firmware format's fit is measured over (:func:`firmware_export`).

    Returns
    -------
    str
        The exported text, ending with a newline.
    """
    from inputshaping.schedule import Schedule

    fmt = check.choice("format", fmt, FORMATS)
    if fs is not None:
        fs = check.positive("fs", fs)
    if isinstance(shaper, Schedule):
        if fmt == "rrf":
            raise check.ParameterError("the rrf format takes one shaper, not a schedule table "
                                       "(use --format c-header or json)")
        if fmt == "json":
            return json.dumps(shaper.to_dict(), indent=2) + "\n"
        return schedule_header(shaper, fs, name, max_delay=max_delay)
    if fmt == "c-header":
        return c_header(shaper, fs, name, max_delay=max_delay)
    if fmt == "rrf" and box is None and rrf_as_is(shaper):
        return rrf_command(shaper) + "\n"
    if fmt in _FIRMWARE_FORMATS:
        return firmware_export(shaper, fmt, box)[0]
    max_delay = check.integer("max_delay", max_delay, 0)
    if fs is not None:  # what runs at that rate: taps (bounded) or the filter itself
        shaper = shaper.sampled(fs)
        if shaper.fir:
            _bounded(shaper, max_delay)
    return schema.to_json(shaper) + "\n"
