"""A streaming G-code post-processor: each cell's shaper inserted where the print enters it.

The input is copied byte for byte; the only change is whole lines inserted before some of its
lines (with the file's own line ending), so the output minus the inserted lines is the input.
The file is read in blocks of lines (memory bounded by the block size, whatever the file's
size) and each block scanned by numpy (:mod:`._gcode_scan`), never line by line in Python.

What is read (Marlin's conventions, which PrusaSlicer, OrcaSlicer and Cura write):

- a command is the first word of a line (leading blanks allowed); text after ``;`` is a
  comment. Moves are ``G0``-``G3``; words are a letter and a number (``E-.8``, ``Z.2``; the
  first word of a letter on a line counts). Letters are read in either case (``g1 x10 e.5``):
  Klipper upper-cases every line, Marlin does with ``GCODE_CASE_INSENSITIVE``. Not read: line
  numbers and checksums (``N12 G1 ... *71``), ``( )`` comments, macros and expressions
  (Klipper's ``{...}``, RRF's meta commands), inches (G20);
- ``G90``/``G91`` set absolute/relative coordinates, ``M82``/``M83`` absolute/relative E; E is
  relative under ``G91`` or ``M83`` (Marlin's rule); ``G92`` sets the position of the axes it
  names (``G92 E0`` resets E), and ``G92`` naming no axis sets every axis to 0 (Klipper's
  rule; no slicer writes it);
- the filament pushed is the sum of E's changes (retractions subtract, their primes add back);
  the filament *laid* is its running maximum (a retraction takes no plastic off the bed). An
  extruding move is a move that lays new filament;
- ``--by mass``: the variable is the mass laid before each extruding move, ``laid mm x density
  x pi d² / 4`` (grams; density in g/cm³, d in mm);
- ``--by z``: the variable is the height of each extruding move with X or Y (the layer being
  printed). A Z-hop (a travel raised without extruding) never changes the layer; a layer change
  counts at its first extruding move, and the cell's command is inserted before that move.

The cell of the first extruding move gets its command before that move; afterwards a command is
inserted before each extruding move whose value lies in another cell than the last one. A value
outside the table's range is held to the nearest end (the summary says from which line).

Prusa by mass (axis Y) uses the firmware's own mechanism rather than a command per cell: its
weight adjustment ``M593 Y T1 F D A M`` once, before the first cell's line
(:func:`~inputshaping.printer.firmware.prusa_weight`: the line through the cells' ZVD
frequencies), then ``M74 W<grams laid>`` where each cell is entered; each cell's V under the
frequency the firmware then runs is checked over the cell's box and said in the summary.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.printer import _gcode_scan as gs
from inputshaping.printer.firmware import (
    FIRMWARE,
    VARIABLES,
    cell_commands,
    prusa_weight,
    zvd_parameters,
)

__all__ = ["BY", "GcodeSummary", "Insertion", "load_table", "schedule_gcode"]

BY = ("z", "mass")
_VARIABLE = {what: name for name, what in VARIABLES.items()}
_BLOCK = 1 << 18
# a longer line is refused (the memory bound holds for any input)
_LONGEST_LINE = 1 << 24
_PAD = b"\n" * gs.PAD
# bytes of a layer's first move read for its X or Y (a longer one is looked up in the block)
_HEAD_WINDOW = 64


@dataclass(frozen=True)
class Insertion:
    """One inserted line.

    Attributes
    ----------
    line : int
        The input line (1-based) it was inserted before.
    value : float
        The variable's value there (mm or g).
    cell : int
        The cell entered.
    text : str
        The line inserted (without its line ending).
    """

    line: int
    value: float
    cell: int
    text: str


@dataclass(frozen=True)
class GcodeSummary:
    """What the post-processor did.

    Attributes
    ----------
    by : str
        ``"z"`` or ``"mass"``.
    firmware : str
        The commands' firmware.
    lines, bytes : int
        Size of the input.
    inserted : tuple of Insertion
        The lines inserted, in order.
    final : float
        The variable at the last extruding move (nan if none).
    held : str
        Where values left the table's range and were held at its end ("" if never).
    variable_range : (float, float)
        The table's range.
    firmware_note : str
        What the inserted commands hold when the firmware's own mechanism is used (Prusa's
        weight adjustment: the worst V over the cells' boxes), else "".
    """

    by: str
    firmware: str
    lines: int
    bytes: int
    inserted: tuple[Insertion, ...]
    final: float
    held: str = ""
    variable_range: tuple[float, float] = field(default=(math.nan, math.nan))
    firmware_note: str = ""

    def describe(self) -> str:
        """The summary in words: how many lines were inserted, and where.

        Returns
        -------
        str
            One paragraph.
        """
        where = ", ".join(f"line {i.line} ({self.by} {i.value:.4g} -> cell {i.cell})"
                          for i in self.inserted[:12])
        more = f", and {len(self.inserted) - 12} more" if len(self.inserted) > 12 else ""
        unit = "g" if self.by == "mass" else "mm"
        text = (f"inserted {len(self.inserted)} {self.firmware} lines into {self.lines} lines "
                f"({self.bytes} bytes): {where or 'none (no extruding move)'}{more}")
        if not math.isnan(self.final):
            text += f"; final {self.by} {self.final:.4g} {unit}"
        text += f"; {self.firmware_note}" if self.firmware_note else ""
        return text + (f"; {self.held}" if self.held else "")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
            ``{"by", "firmware", "lines", "bytes", "inserted": [{"line", "value", "cell",
            "text"}], "final", "held", "firmware_note"}``.
        """
        return {"by": self.by, "firmware": self.firmware, "lines": self.lines,
                "bytes": self.bytes, "final": None if math.isnan(self.final) else self.final,
                "inserted": [{"line": i.line, "value": i.value, "cell": i.cell, "text": i.text}
                             for i in self.inserted], "held": self.held,
                "firmware_note": self.firmware_note}


def load_table(data: Any) -> tuple[Any, str]:
    """Read a table with its variable: a path, or the parsed JSON.

    Parameters
    ----------
    data : path or dict
        ``calibrate-variation`` output (``{"model", "table", ...}``) or a schedule table with a
        ``"variable"`` key.

    Returns
    -------
    (Schedule, str)
        The table and its variable's name.
    """
    from inputshaping.schedule import Schedule

    if isinstance(data, str | os.PathLike):
        from inputshaping.schema import read_json

        data = read_json(data)
    if isinstance(data, dict) and isinstance(data.get("table"), dict):
        variable = (data.get("model") or {}).get("variable", data["table"].get("variable"))
        data = {**data["table"], "variable": variable}
    if not isinstance(data, dict):
        raise check.ParameterError("table must be a schedule JSON object")
    variable = data.get("variable")
    if not isinstance(variable, str):
        raise check.ParameterError(
            "table has no variable: write it with calibrate-variation, or add \"variable\": "
            f"one of {', '.join(repr(v) for v in VARIABLES)}")
    return Schedule.from_dict(data), variable


def _track(anchor: NDArray[np.bool_], value: NDArray[np.float64], start: float
           ) -> NDArray[np.float64]:
    """Positions after each event: an anchor sets `value`, any other event adds it."""
    csum = np.cumsum(np.where(anchor, 0.0, value))
    last = np.maximum.accumulate(np.where(anchor, np.arange(anchor.size), -1))
    # after the last anchor: its value plus what was added since
    offset = np.append(value - csum, start)
    return csum + offset[last]


@dataclass
class _State:
    relative: bool = False     # G91
    e_relative: bool = False   # M83
    e: float = 0.0             # E position (mm)
    z: float = 0.0             # Z position (mm)
    pushed: float = 0.0        # filament pushed since the start (mm)
    laid: float = 0.0          # its running maximum
    cell: int = -1
    last_value: float = math.nan
    held: str = ""


def _scan(scan: bytes, size: int, st: _State, g_per_mm: float, by: str
          ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], int]:
    """Lines (0-based) and byte starts of a block's extruding moves, the variable at each.

    `scan` is the block (`size` bytes) with one newline before it and PAD after it; the
    block's line count comes last.
    """
    a = np.frombuffer(scan, dtype=np.uint8)
    starts, ends, first = gs.lines(a, size)
    kind = gs.commands(a, first)
    ev = np.flatnonzero(kind >= 0)
    none = np.empty(0, dtype=np.int64)
    if ev.size == 0:
        return none, none, np.empty(0), starts.size
    kind, begin = kind[ev], first[ev] + 2
    stop = gs.code_ends(a, begin - 2, ends[ev])
    lower = a | np.uint8(32)
    hits = [gs.letters(lower, "e")] + ([gs.letters(lower, "z")] if by == "z" else [])
    e_word, *z = gs.first_numbers(a, hits, begin, stop)
    z_word = z[0] if z else np.full(ev.size, np.nan)
    g92 = kind == gs.G92
    bare = g92 & np.isnan(e_word) & np.isnan(z_word)
    if bare.any():
        bare[bare] = gs.first_hit(gs.letters(lower, "xyz"), begin[bare], stop[bare]) < 0
    # G92 with no axis sets every axis to 0 (Klipper's rule)
    e_word[bare] = 0.0
    z_word[bare] = 0.0
    has_e, has_z = np.isfinite(e_word), np.isfinite(z_word)
    # a move with neither E nor Z changes nothing followed here: only the others are kept
    keep = has_e | has_z | (kind != gs.MOVE)
    if not keep.all():
        ev, kind, begin, stop, g92, e_word, z_word, has_e, has_z = (
            x[keep] for x in (ev, kind, begin, stop, g92, e_word, z_word, has_e, has_z))
        if ev.size == 0:
            return none, none, np.empty(0), starts.size
    move, n = kind == gs.MOVE, ev.size

    def mode(on: int, off: int, start: bool) -> NDArray[np.bool_]:
        if not switches:
            return np.full(n, start)
        set_at = np.where(kind == on, 1, np.where(kind == off, 0, -1))
        idx = np.maximum.accumulate(np.where(set_at >= 0, np.arange(n), -1))
        return np.where(idx >= 0, set_at[np.maximum(idx, 0)] == 1, start)

    switches = bool(np.any(~move & ~g92))
    rel = mode(gs.G91, gs.G90, st.relative)
    m83 = mode(gs.M83, gs.M82, st.e_relative)
    e_pos = _positions(has_e, e_word, move & ~(rel | m83), g92, st.e)
    prev = np.concatenate([[st.e], e_pos[:-1]])
    step = np.where(move & has_e, e_pos - prev, 0.0)
    pushed = st.pushed + np.cumsum(step)
    laid = np.maximum.accumulate(np.maximum(pushed, st.laid))
    laid_before = np.concatenate([[st.laid], laid[:-1]])
    extruding = move & (laid > laid_before)
    # Z is followed over the events that name it only, and read where it is wanted
    zi = np.flatnonzero(has_z)
    z_pos = np.append(_positions(has_z[zi], z_word[zi], (move & ~rel)[zi], g92[zi], st.z),
                      st.z)
    if by == "z":
        k = np.flatnonzero(extruding)
        z_at = z_pos[np.searchsorted(zi, k, side="right") - 1]
        layer = _layer_moves(a, z_at, begin[k], stop[k])
        extruding[k[~layer]] = False
        values = z_at[layer]
    else:
        values = laid_before[extruding] * g_per_mm
    st.relative, st.e_relative = bool(rel[-1]), bool(m83[-1])
    st.e, st.z = float(e_pos[-1]), float(z_pos[-2 if zi.size else -1])
    st.pushed, st.laid = float(pushed[-1]), float(laid[-1])
    line = ev[extruding]
    return line, starts[line] - 1, values, starts.size


def _layer_moves(a: NDArray[np.uint8], z: NDArray[np.float64], begin: NDArray[np.int64],
                 stop: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which of the extruding moves (at heights `z`) have X or Y: the moves of a layer.

    Only where the height changes between extruding moves (and at the block's first) can
    a move without X or Y change what is inserted: within a run of one height the cells are
    the same, so its first move decides. Those are looked up; if all have X or Y, so may the
    rest without changing the output, else every extruding move is looked up.
    """
    heads = np.ones(z.size, dtype=bool)
    heads[1:] = z[1:] != z[:-1]
    b, span = begin[heads], stop[heads] - begin[heads]
    if span.size and span.max() <= _HEAD_WINDOW:  # the few heads: their bytes read directly
        window = a[np.minimum(b[:, None] + np.arange(_HEAD_WINDOW), a.size - 1)]
        inside = np.arange(_HEAD_WINDOW) < span[:, None]
        if np.all((gs.is_xy(window) & inside).any(axis=1)):
            return np.ones(z.size, dtype=bool)
    xy = gs.letters(a, "xy")
    if np.all(gs.first_hit(xy, b, b + span) >= 0):
        return np.ones(z.size, dtype=bool)
    return gs.first_hit(xy, begin, stop) >= 0


def _positions(has: NDArray[np.bool_], word: NDArray[np.float64], absolute_move: NDArray,
               g92: NDArray[np.bool_], start: float) -> NDArray[np.float64]:
    """An axis's position after each event: set by absolute moves and G92, else moved by it."""
    anchor = has & (absolute_move | g92)
    return _track(anchor, np.where(has, word, 0.0), start)


def schedule_gcode(source: Any, target: Any, table: Any, by: str, firmware: str, *,
                   variable: str | None = None, axis: str = "y", filament_diameter: float = 1.75,
                   density: float = 1.24, block_size: int = _BLOCK) -> GcodeSummary:
    r"""Copy G-code, inserting each cell's shaper where the print enters it.

    Parameters
    ----------
    source : path or binary file
        The G-code read (module docstring: what is interpreted).
    target : path or binary file
        Where the output goes (a path is written as it is: callers wanting an atomic file
        write to a temporary one).
    table : Schedule, dict or path
        The table, with its variable (:func:`load_table`); a :class:`~inputshaping.Schedule`
        needs `variable`.
    by : {"z", "mass"}
        What to follow: the layer height (needs a ``z_mm`` table) or the mass laid (needs
        ``bed_mass_g``).
    firmware : {"klipper", "kalico", "rrf", "marlin", "prusa"}
        The commands inserted (:func:`~inputshaping.printer.firmware.cell_command`).
    variable : str, optional
        The variable of a :class:`~inputshaping.Schedule` given directly.
    axis : {"x", "y"}
        The axis shaped.
    filament_diameter : float
        Filament diameter in mm (``by="mass"``), in (0, 10].
    density : float
        Filament density in g/cm³ (``by="mass"``), in (0, 25].
    block_size : int
        Bytes read at a time (64 KiB .. 256 MiB): the memory bound.

    Returns
    -------
    GcodeSummary
        The lines inserted and where.

    Examples
    --------
    >>> import io, inputshaping as ish
    >>> table = ish.schedule((0.0, 1.0), lambda z: 40 - 4 * z, design="zvd", cells=2)
    >>> g = b"G90\nM83\nG1 Z0.2\nG1 X10 E1\nG1 Z0.8\nG1 X0 E1\n"
    >>> out = io.BytesIO()
    >>> s = ish.schedule_gcode(io.BytesIO(g), out, table, "z", "klipper", variable="z_mm")
    >>> [(i.line, i.cell) for i in s.inserted]
    [(4, 0), (6, 1)]
    """
    from inputshaping.schedule import Schedule

    by = check.choice("by", by, BY)
    fw = check.choice("firmware", firmware, FIRMWARE)
    d = check.positive("filament_diameter", filament_diameter)
    rho = check.positive("density", density)
    if d > 10 or rho > 25:
        raise check.ParameterError(f"filament_diameter must be in (0, 10] mm and density in "
                                   f"(0, 25] g/cm3, got {d:g}, {rho:g}")
    block = check.integer("block_size", block_size, 1 << 16, 1 << 28)
    if isinstance(table, Schedule):
        if variable is None:
            raise check.ParameterError("variable is required with a Schedule table")
        name = variable
    else:
        table, name = load_table(table)
    if name != _VARIABLE[by]:
        raise check.ParameterError(f"the table's variable is {name!r}; --by {by} needs a "
                                   f"{_VARIABLE[by]!r} table")
    enter = _Enter(table, fw, axis, by)
    g_per_mm = rho * math.pi * d * d / 4000.0
    with _Opened(source, "rb") as src, _Opened(target, "wb") as dst:
        return _run(src, dst, table, enter, by=by, fw=fw, g_per_mm=g_per_mm, block=block)


class _Enter:
    """The lines inserted where the print enters a cell, and what they hold (`note`).

    Each cell's command (:func:`~inputshaping.printer.firmware.cell_commands`); for Prusa by
    mass on Y with ZVD cells, the firmware's own mechanism instead: its weight adjustment set
    up once (:func:`~inputshaping.printer.firmware.prusa_weight`) and ``M74 W<grams laid>``
    at each cell, every cell's V checked over its box.
    """

    def __init__(self, table: Any, fw: str, axis: str, by: str) -> None:
        self.table, self.by = table, by
        self.weight = None
        self.worst: list[float] = []
        why = ""
        if fw == "prusa" and by == "mass" and axis == "y" and _all_zvd(table):
            try:
                self.weight = prusa_weight(table)
            except check.ParameterError as exc:
                why = f"{exc}: a command per cell instead"
        self.commands, fitted = cell_commands(table, fw, axis)
        worst = [v for v in fitted if v is not None]
        self.note = why if not worst else (
            f"{len(worst)} cells fitted to {fw}'s shapers: worst V {100 * max(worst):.2f} % over "
            f"their boxes (vtol {100 * table.vtol:g} %: "
            f"{'holds' if max(worst) <= table.vtol * (1 + 1e-9) else 'MISSED'})")

    def __call__(self, k: int, value: float) -> list[str]:
        c = self.table.cells[k]
        where = f"; inputshaping: {self.by} {value:.4g} enters cell {k} [{c.low:g}, {c.high:g}]"
        if self.weight is None:
            return [f"{self.commands[k]} {where}"]
        grams = round(max(value, 0.0), 1)
        worst = self.weight.worst(grams, c.frequency_range)
        self.worst.append(worst)
        verdict = "holds" if worst <= self.weight.vtol else "MISSES"
        self.note = (f"Prusa's weight adjustment {self.weight.line}, then M74 W<grams> at each "
                     f"cell: worst V {100 * max(self.worst):.2f} % over the cells' boxes "
                     f"(vtol {100 * self.weight.vtol:g} %: "
                     f"{'holds' if max(self.worst) <= self.weight.vtol else 'MISSED'})")
        out = [] if len(self.worst) > 1 else [
            f"{self.weight.line} ; inputshaping: Prusa's weight adjustment fitted to the "
            "table's cells"]
        return [*out, f"M74 W{grams:.1f} {where}: Y at {self.weight.frequency_at(grams):.3f} "
                f"Hz, V <= {100 * worst:.2f} % over the cell's box ({verdict})"]


def _all_zvd(table: Any) -> bool:
    try:
        for c in table.cells:
            zvd_parameters(c.shaper)
    except check.ParameterError:
        return False
    return True


class _Opened:
    """A path opened (and closed) here, or a file object used as it is."""

    def __init__(self, where: Any, mode: str) -> None:
        self.where, self.mode, self.fh = where, mode, None

    def __enter__(self) -> IO[bytes]:
        if isinstance(self.where, str | os.PathLike):
            self.fh = open(self.where, self.mode)
            return self.fh
        if not hasattr(self.where, "read" if "r" in self.mode else "write"):
            raise check.ParameterError("source and target must be paths or binary files")
        return self.where

    def __exit__(self, *exc: object) -> None:
        if self.fh is not None:
            self.fh.close()


def _run(src: IO[bytes], dst: IO[bytes], table: Any, enter: _Enter, *, by: str, fw: str,
         g_per_mm: float, block: int) -> GcodeSummary:
    st = _State()
    lo, hi = table.variable_range
    inner = table.boundaries[1:-1]
    newline = None
    inserted: list[Insertion] = []
    lines = size = 0
    rest = b""
    while True:
        data = src.read(block)
        eof = not data
        buf = rest + data if rest else data
        cut = len(buf) if eof else buf.rfind(b"\n") + 1
        if cut == 0 and not eof:  # no line end yet: read more
            if len(buf) > _LONGEST_LINE:
                raise check.ParameterError(
                    f"G-code: line {lines + 1} is longer than {_LONGEST_LINE >> 20} MiB (not "
                    "G-code?)")
            rest = buf
            continue
        view = memoryview(buf)
        part, rest = view[:cut], bytes(view[cut:])
        first_nl = buf.find(b"\n", 0, cut) if newline is None else -1
        if first_nl >= 0:
            newline = b"\r\n" if first_nl and buf[first_nl - 1] == 13 else b"\n"
        line_idx, offsets, values, count = _scan(b"".join((b"\n", part, _PAD)), cut, st,
                                                 g_per_mm, by)
        cells = np.searchsorted(inner, np.clip(values, lo, hi), side="right")
        prev = np.concatenate([[st.cell], cells[:-1]])
        change = np.flatnonzero(cells != prev)
        out = (values < lo) | (values > hi)
        if out.any() and not st.held:
            k = int(np.argmax(out))
            st.held = (f"{by} {values[k]:.4g} left the table's range [{lo:g}, {hi:g}] at line "
                       f"{lines + int(line_idx[k]) + 1}; held at the nearest cell from there")
        if values.size:
            st.last_value = float(values[-1])
            st.cell = int(cells[-1])
        at = 0
        for j in change:
            pos, k, value = int(offsets[j]), int(cells[j]), float(values[j])
            dst.write(part[at:pos])
            for text in enter(k, value):
                inserted.append(Insertion(lines + int(line_idx[j]) + 1, value, k, text))
                dst.write(text.encode("utf-8") + (newline or b"\n"))
            at = pos
        dst.write(part[at:])
        lines += count
        size += cut
        if eof:
            break
    return GcodeSummary(by, fw, lines, size, tuple(inserted), st.last_value, st.held,
                        (lo, hi), enter.note)
