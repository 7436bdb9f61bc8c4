"""The streaming G-code post-processor: byte-for-byte copies, cells entered, bounded memory."""

import functools
import io
import json
import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.cli import main
from inputshaping.printer import _gcode_scan
from inputshaping.printer.firmware import prusa_weight
from inputshaping.printer.gcode import load_table, schedule_gcode
from inputshaping.printer.sample_print import write_print

DATA = Path(__file__).parent / "data" / "gcode"
SAMPLES = ("prusaslicer", "orcaslicer", "cura")
MARK = b"; inputshaping:"
G_PER_MM = 1.24 * math.pi * 1.75**2 / 4000


@functools.cache
def z_table():
    return ish.schedule((0.0, 1.3), lambda v: 45 - 5 * v, (0.0, 0.1), design="zvd", cells=4)


@functools.cache
def mass_table():
    return ish.schedule((0.0, 0.12), lambda m: 45 - 50 * m, (0.0, 0.1), design="zvd", cells=3)


def run(name, by, firmware="klipper", **kwargs):
    src = (DATA / f"{name}.gcode").read_bytes()
    table, variable = (z_table(), "z_mm") if by == "z" else (mass_table(), "bed_mass_g")
    out = io.BytesIO()
    summary = schedule_gcode(io.BytesIO(src), out, table, by, firmware, variable=variable,
                             **kwargs)
    return src, out.getvalue(), summary, table


def reference(src, by, table):
    """A line-by-line reading of the same rules (module docstring), written independently."""
    text = src.decode()
    lines = text.split("\n")
    rel = m83 = False
    e = z = pushed = laid = 0.0
    cell, out = None, []
    inner = table.boundaries[1:-1]
    lo, hi = table.variable_range
    for number, raw in enumerate(lines, start=1):
        code = raw.split(";", 1)[0].upper().split()
        if not code:
            continue
        cmd, words = code[0], {}
        for t in code[1:]:
            if t[0] in "EZXY" and t[0] not in words:
                words[t[0]] = float(t[1:]) if t[0] in "EZ" else 1.0
        if cmd == "G92" and not words:
            words = {"E": 0.0, "Z": 0.0}
        if cmd in {"G90", "G91"}:
            rel = cmd == "G91"
        elif cmd in {"M82", "M83"}:
            m83 = cmd == "M83"
        elif cmd == "G92":
            e = words.get("E", e)
            z = words.get("Z", z)
        elif cmd in {"G0", "G1", "G2", "G3"}:
            if "Z" in words:
                z = z + words["Z"] if rel else words["Z"]
            before = laid
            if "E" in words:
                new = e + words["E"] if (rel or m83) else words["E"]
                pushed += new - e
                e = new
                laid = max(laid, pushed)
            if laid > before and (by == "mass" or "X" in words or "Y" in words):
                value = z if by == "z" else before * G_PER_MM
                k = int(np.searchsorted(inner, min(max(value, lo), hi), side="right"))
                if k != cell:
                    out.append((number, value, k))
                    cell = k
    return out


@pytest.mark.parametrize("name", SAMPLES)
@pytest.mark.parametrize("by", ["z", "mass"])
def test_output_minus_inserted_lines_is_the_input_byte_for_byte(name, by):
    for firmware in ("klipper", "kalico", "rrf", "marlin", "prusa"):
        src, out, summary, _ = run(name, by, firmware)
        assert MARK not in src
        kept = b"".join(s for s in out.splitlines(keepends=True) if MARK not in s)
        assert kept == src
        assert out.count(MARK) == len(summary.inserted) >= 2
        assert summary.bytes == len(src)


@pytest.mark.parametrize("name", SAMPLES)
@pytest.mark.parametrize("by", ["z", "mass"])
def test_same_cells_and_lines_as_a_line_by_line_reading(name, by):
    src, out, summary, table = run(name, by)
    got = [(i.line, i.value, i.cell) for i in summary.inserted]
    want = reference(src, by, table)
    assert [(a, c) for a, _, c in got] == [(a, c) for a, _, c in want]
    assert np.allclose([v for _, v, _ in got], [v for _, v, _ in want], rtol=1e-12, atol=1e-12)
    lines = out.split(b"\n")
    for k, ins in enumerate(summary.inserted):
        # the inserted line comes just before the input line it names
        assert lines[ins.line - 1 + k].startswith(ins.text.encode())
        assert table.cells[ins.cell].low <= min(max(ins.value, 0), table.variable_range[1])


def test_z_hops_never_change_the_layer():
    src, _, summary, _ = run("prusaslicer", "z")
    layers = sorted({float(s[3:]) for s in src.decode().splitlines() if s.startswith(";Z:")})
    assert all(any(abs(i.value - z) < 1e-9 for z in layers) for i in summary.inserted)
    # the lifts go 0.4 mm above each layer, into the next cells: never an insertion there
    text = src.decode().splitlines()
    for ins in summary.inserted:
        target = text[ins.line - 1]
        assert "E" in target.split(";")[0]
        assert "X" in target or "Y" in target


def test_line_endings_and_a_last_line_without_one_are_kept():
    src, out, summary, _ = run("cura", "z")
    assert b"\r\n" in src
    assert not src.endswith(b"\n")
    assert out.endswith(src.rsplit(b"\r\n", 1)[1])
    for line in out.split(b"\r\n"):
        assert b"\n" not in line  # every inserted line ends in \r\n as the file does
    assert summary.lines == src.count(b"\n") + 1


def test_values_past_the_table_are_held_and_said():
    _src, _out, summary, _ = run("prusaslicer", "mass")
    assert summary.final > 0.12
    assert "held" in summary.held
    assert "line" in summary.held
    assert summary.inserted[-1].cell == 2


def peak_memory(src, table, block):
    tracemalloc.start()
    try:
        schedule_gcode(src, src.with_suffix(".out.gcode"), table, "z", "klipper",
                       variable="z_mm", block_size=block)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_streams_in_bounded_memory_and_blocks_do_not_change_the_output(tmp_path):
    small_file, big_file = tmp_path / "small.gcode", tmp_path / "big.gcode"
    write_print(small_file, 1)
    top = write_print(big_file, 4)
    table = ish.schedule((0.0, top), lambda v: 45 - 10 * v / top, (0.0, 0.1), design="zvd",
                         cells=6)
    peaks = [peak_memory(f, table, 1 << 16) for f in (small_file, big_file)]
    # the memory does not grow with the file: 4 times the print, the same peak
    assert peaks[1] < 1.1 * peaks[0] + (1 << 16), peaks
    assert peaks[1] < 0.5 * big_file.stat().st_size, peaks
    a, b = tmp_path / "a.gcode", tmp_path / "b.gcode"
    s1 = schedule_gcode(big_file, a, table, "z", "klipper", variable="z_mm", block_size=1 << 16)
    s2 = schedule_gcode(big_file, b, table, "z", "klipper", variable="z_mm", block_size=1 << 22)
    assert a.read_bytes() == b.read_bytes()
    assert s1.inserted == s2.inserted
    assert len(s1.inserted) == 6


def test_tables_are_checked_before_any_output(tmp_path):
    z = z_table()
    with pytest.raises(ish.ParameterError, match="needs a 'bed_mass_g' table"):
        schedule_gcode(DATA / "cura.gcode", io.BytesIO(), z, "mass", "klipper", variable="z_mm")
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps(z.to_dict()))
    with pytest.raises(ish.ParameterError, match="no variable"):
        load_table(plain)
    with pytest.raises(ish.ParameterError, match="filament_diameter"):
        schedule_gcode(DATA / "cura.gcode", io.BytesIO(), z, "z", "rrf", variable="z_mm",
                       filament_diameter=-1)


def test_cli_summary_and_refusal(tmp_path, capsys):
    table = tmp_path / "table.json"
    table.write_text(json.dumps({**mass_table().to_dict(), "variable": "bed_mass_g"}))
    out = tmp_path / "shaped.gcode"
    code = main(["gcode-schedule", str(DATA / "orcaslicer.gcode"), "--table", str(table),
                 "--by", "mass", "--firmware", "rrf", "-o", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary["inserted"]
    assert out.read_bytes().count(b'M593 P"zvd"') == len(
        summary["inserted"])
    code = main(["gcode-schedule", str(DATA / "orcaslicer.gcode"), "--table", str(table),
                 "--by", "z", "--firmware", "rrf", "-o", str(tmp_path / "x.gcode")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1
    assert "z_mm" in err
    assert not (tmp_path / "x.gcode").exists()


def test_numbers_are_read_as_float_reads_them():
    rng = np.random.default_rng(5)
    texts = ["1", "-2", "+3.", ".5", "1.2.3", "-.", "", "0", "-0", "123456789012.5", "7e3",
             "00012.500", "-.8", "9" * 15, "1" * 18, "0.1", "2.675", "1e", "."]
    texts += [f"{v:.{k}f}".replace("0.", ".", 1) for v, k in zip(
        rng.uniform(-300, 300, 400), rng.integers(0, 7, 400), strict=True)]

    def by_float(t):
        m = __import__("re").match(r"[-+]?\d*\.?\d*", t).group()
        return float(m) if any(ch.isdigit() for ch in m) else math.nan

    want = np.array([by_float(t) for t in texts])
    raw = ("".join(f"E{t} F1\n" for t in texts) + "\n" * _gcode_scan.PAD).encode()
    a = np.frombuffer(raw, dtype=np.uint8)
    begin = np.flatnonzero(a == ord("E")) + 1
    assert np.array_equal(_gcode_scan.numbers(a, begin), want, equal_nan=True)
    with pytest.raises(ish.ParameterError, match="longer than"):
        _gcode_scan.numbers(np.frombuffer(b"1" * 40 + b"\n" * 30, dtype=np.uint8),
                            np.zeros(3, dtype=np.int64))


def test_lowercase_words_and_a_bare_g92_are_read():
    g = (b"g90\nm82\ng92 e0\ng1 z.8 f600\ng1 x10 y10 e5\ng92\ng1 x20 e2\nG1 Z0.8\n"
         b"  g1 X0 e4 ; indented, lowercase\ng1 x5 e9\n")
    table, variable = z_table(), "z_mm"
    out = io.BytesIO()
    s = schedule_gcode(io.BytesIO(g), out, table, "z", "klipper", variable=variable)
    want = reference(g, "z", table)
    assert [(i.line, i.cell) for i in s.inserted] == [(a, c) for a, _, c in want]
    # the bare G92 set Z to 0 (cell 0) until Z0.8, and E to 0 (absolute E: E2 lays 2 mm)
    assert [(i.line, i.value) for i in s.inserted] == [(5, 0.8), (7, 0.0), (9, 0.8)]
    m = io.BytesIO()
    s = schedule_gcode(io.BytesIO(g), m, mass_table(), "mass", "klipper", variable="bed_mass_g")
    assert s.final == pytest.approx((5 + 2 + 2) * G_PER_MM)


def test_extruding_moves_without_x_or_y_never_start_a_layer():
    # a purge (E only) and a Z move that extrudes, each first at a new height, then moves
    # without X or Y inside a layer: only the moves with X or Y count (module docstring)
    g = (b"G90\nM83\nG1 Z0.2\nG1 X1 E1\nG1 E1\nG1 Z0.8 E1\nG1 E1\nG1 X2 E1\nG1 E1\n"
         b"G1 Z1.2\nG1 E2\nG1 Y3 E1\nG1 Z1.25\nG1" + b" " * 80 + b"X4 E1 ; a long line\n")
    for block in (1 << 16, 1 << 20):
        out = io.BytesIO()
        s = schedule_gcode(io.BytesIO(g), out, z_table(), "z", "klipper", variable="z_mm",
                           block_size=block)
        want = reference(g, "z", z_table())
        assert [(i.line, i.cell) for i in s.inserted] == [(a, c) for a, _, c in want]
        assert [i.line for i in s.inserted] == [4, 8, 12]
        assert s.final == pytest.approx(1.25)


def test_prusa_by_mass_sets_its_weight_adjustment_once_and_sends_m74():
    _src, _out, summary, table = run("prusaslicer", "mass", "prusa")
    texts = [i.text for i in summary.inserted]
    weight = prusa_weight(table)
    assert texts[0].startswith(weight.line + " ;")
    assert texts[0].startswith("M593 Y T1 F")
    assert sum(t.startswith("M593") for t in texts) == 1
    m74 = [i for i in summary.inserted if i.text.startswith("M74 W")]
    assert [i.cell for i in m74] == sorted({i.cell for i in m74})
    assert len(m74) >= 2
    for i in m74:
        grams = float(i.text.split()[1][1:])
        assert grams == pytest.approx(i.value, abs=0.05)
        # Prusa's lerp, written out: F + A * W / M, held at F + A beyond M
        f = weight.frequency + weight.delta * min(grams, weight.mass_limit) / weight.mass_limit
        assert f"Y at {f:.3f} Hz" in i.text
    assert "worst V" in summary.firmware_note
    assert summary.firmware_note in summary.describe()
    # by z, and on X, Prusa gets a command per cell (no Z knob; the weight adjustment is Y's)
    _, _, by_x, _ = run("prusaslicer", "mass", "prusa", axis="x")
    assert all(i.text.startswith("M593 X T1 F") for i in by_x.inserted)
    assert by_x.firmware_note == ""
    # a frequency rising with the mass has no Prusa weight adjustment (A < 0): per cell, said
    rising = ish.schedule((0.0, 0.12), lambda m: 40 + 50 * m, (0.0, 0.1), design="zvd", cells=3)
    s = schedule_gcode(DATA / "prusaslicer.gcode", io.BytesIO(), rising, "mass", "prusa",
                       variable="bed_mass_g")
    assert all(i.text.startswith("M593 Y T1 F") for i in s.inserted)
    assert "falling with the mass" in s.firmware_note


def test_cells_that_are_not_zvd_are_fitted_to_the_firmware_and_checked():
    from inputshaping.calibrate.klipper import klipper_shaper
    from inputshaping.sensitivity import residual_vibration

    robust = ish.schedule((0.0, 1.3), lambda v: 45 - 5 * v, (0.0, 0.1), design="robust",
                          cells=2)
    s = schedule_gcode(DATA / "cura.gcode", io.BytesIO(), robust, "z", "klipper",
                       variable="z_mm")
    assert "cells fitted to klipper's shapers" in s.firmware_note
    for ins in s.inserted:
        words = dict(w.split("=") for w in ins.text.split(";")[0].split()[1:])
        shaper = klipper_shaper(words["SHAPER_TYPE_Y"], float(words["SHAPER_FREQ_Y"]),
                                float(words["DAMPING_RATIO_Y"]))
        cell = robust.cells[ins.cell]
        f = np.linspace(*cell.frequency_range, 81)
        worst = max(residual_vibration(shaper, f, z).max()
                    for z in np.linspace(*robust.damping_range, 6))
        # the firmware's shaper, rebuilt here, holds the cell's box within the fit's tolerance
        assert worst <= 0.05 * 1.02, (ins.text, worst)
