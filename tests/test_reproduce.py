"""Every figure and table ``make demo`` writes, checked.

Each reproduction runs whole, on small inputs (fewer seeds, shorter simulations, coarser
surfaces, a few of the measurement files), so the figures and tables are the demo's own code
drawn from less data. Every figure goes through ``Figure.savefig``, where the figure checker
(:mod:`inputshaping._figcheck`) looks at it; every numeric table column must name its unit in
``[...]`` (``[-]``: dimensionless); no file holds a path of the machine it ran on.
"""

import csv
import functools
import re
import shutil
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
from matplotlib.figure import Figure

from inputshaping import _figcheck, reproduce
from inputshaping import sensitivity as sens

DATA = Path(__file__).parent / "data" / "klipper-voron"
# the calibrate demo's example file, a repeat of it in the same session and one from another day
FILES = ("resonances_x_20220919_172212.csv", "resonances_x_20220919_173141.csv",
         "resonances_x_20211217_070942.csv")


def _coarse_surfaces(monkeypatch, tmp_path=None):
    real = sens.sensitivity_surface
    monkeypatch.setattr(sens, "sensitivity_surface",
                        lambda shaper, f, z, *a, **k: real(shaper, f[::4], z[::4], *a, **k))


def _short_batches(module, monkeypatch, seconds):
    real = module.simulate_crane_batch
    monkeypatch.setattr(module, "simulate_crane_batch",
                        functools.partial(real, duration=seconds))


def _fast_park2002(monkeypatch, tmp_path):
    from inputshaping.reproduce import park2002

    _coarse_surfaces(monkeypatch, tmp_path)
    monkeypatch.setattr(park2002, "FS", 500.0)
    monkeypatch.setattr(park2002, "SCALES", park2002.SCALES[::8])


def _fast_noh1999(monkeypatch, tmp_path):
    from inputshaping.reproduce import noh1999, noh1999_filter

    monkeypatch.setattr(noh1999, "DURATION", 14.0)
    monkeypatch.setattr(noh1999_filter, "consistent_rates",
                        functools.partial(noh1999_filter.consistent_rates, n=200))


def _fast_hoisting(monkeypatch, tmp_path):
    from inputshaping.reproduce import hoisting

    monkeypatch.setattr(hoisting, "SPEEDS", (0.6,))


def _few_files(monkeypatch, tmp_path):
    from inputshaping.reproduce import calibrate

    folder = tmp_path / "klipper-voron"
    folder.mkdir()
    with (DATA / "klipper_calibrate_shaper.tsv").open() as fh:
        rows = list(csv.reader(fh, delimiter="\t"))
    with (folder / "klipper_calibrate_shaper.tsv").open("w", newline="") as fh:
        csv.writer(fh, delimiter="\t").writerows([rows[0], *(r for r in rows if r[0] in FILES)])
    for name in FILES:
        shutil.copy(DATA / name, folder / name)
    monkeypatch.setattr(calibrate, "data_folder", lambda: folder)


def _fast_calibrate(monkeypatch, tmp_path):
    from inputshaping.reproduce import calibrate

    _few_files(monkeypatch, tmp_path)
    monkeypatch.setattr(calibrate, "_workers", lambda: None)  # in this process


def _fast_families(monkeypatch, tmp_path):
    from inputshaping import smoother_box

    _few_files(monkeypatch, tmp_path)
    real = smoother_box.place_smoother
    monkeypatch.setattr(smoother_box, "place_smoother", lambda name, *a, **k: real(
        name, *a, **k) if name in ("smooth_zv", "smooth_ei") else None)  # 2 of Kalico's 6


def _fast_double_pendulum(monkeypatch, tmp_path):
    from inputshaping.reproduce import double_pendulum

    _short_batches(double_pendulum.ish, monkeypatch, 12.0)


def _fast_printer(monkeypatch, tmp_path):
    from inputshaping.reproduce import printer

    monkeypatch.setattr(printer, "SEEDS", 3)
    monkeypatch.setattr(printer, "TABLE_SEEDS", 1)
    monkeypatch.setattr(printer, "BELT_SEEDS", 2)
    monkeypatch.setattr(printer, "WORKERS", 1)


FAST = {"overview": _coarse_surfaces, "park2002": _fast_park2002, "noh1999": _fast_noh1999,
        "hoisting": _fast_hoisting, "calibrate": _fast_calibrate,
        "double_pendulum": _fast_double_pendulum, "families": _fast_families,
        "printer": _fast_printer}


def test_every_reproduction_has_a_fast_mode():
    assert set(FAST) == set(reproduce.PAPERS)


@pytest.fixture
def checked(monkeypatch):
    """Figure problems by saved file (``write_with`` saves to ``.<name>.<random>.<suffix>``)."""
    found = {}
    real = Figure.savefig

    def savefig(fig, fname, *args, **kwargs):
        path = Path(fname)
        name = re.sub(r"^\.(.+)\.[^.]+(\.[^.]+)$", r"\1", path.name)
        found[(path.parent / name).resolve()] = _figcheck.problems(fig)
        # the check has drawn the figure: the file itself at low resolution, drawn once
        return real(fig, fname, *args, **{**kwargs, "dpi": 20, "bbox_inches": None})

    monkeypatch.setattr(Figure, "savefig", savefig)
    return found


def _cells(line):
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def _bare_number(cell):
    """A cell holding numbers only (1.5, -2e-3, 0.8-1.0, 3, 4, inf), no unit or word."""
    text = re.sub(r"\b(inf|nan)\b", "0", cell.replace("**", "").replace("`", ""))
    return bool(re.fullmatch(r"[-+−]?[\d.][\d.eE+\-−, ;/()>x]*", text)) and any(
        ch.isdigit() for ch in text)


def tables(text, sep="|"):
    """Each table of a markdown (``|``) or tab-separated text: (header cells, data rows)."""
    out, lines = [], text.splitlines()
    if sep == "\t":
        rows = [line.split("\t") for line in lines if line.strip()]
        return [(rows[0], rows[1:])] if rows else []
    i = 0
    while i < len(lines) - 1:
        if lines[i].lstrip().startswith("|") and re.fullmatch(r"\s*\|[-:| ]+\|\s*",
                                                              lines[i + 1]):
            j = i + 2
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                j += 1
            out.append((_cells(lines[i]), [_cells(line) for line in lines[i + 2:j]]))
            i = j
        else:
            i += 1
    return out


def table_problems(text, sep="|"):
    """Numeric columns whose header names no unit in ``[...]``."""
    found = []
    for header, rows in tables(text, sep):
        for k, name in enumerate(header):
            cells = [r[k] for r in rows if k < len(r) and r[k] not in ("", "-", "–")]
            if cells and all(_bare_number(c) for c in cells) and not re.search(
                    r"\[[^\[\]]+\]", name):
                found.append(f"column '{name}' of the table headed {' | '.join(header)!r} "
                             f"is numeric ({cells[0]}, ...) and names no unit")
    return found


def test_table_check_flags_a_numeric_column_without_unit():
    text = ("| shaper | duration [s] | impulses | V |\n|---|---|---|---|\n"
            "| ZV | 0.125 | 2 | 4.5 % |\n| ZVD | 0.25 | 3 | 1.2 % |\n")
    found = table_problems(text)
    assert len(found) == 1
    assert "'impulses'" in found[0]
    assert table_problems(text.replace("impulses", "impulses [-]")) == []
    assert table_problems("a\tb [Hz]\nx\t1.0\n", sep="\t") == []
    assert table_problems("a\tb\nx\t1.0\n", sep="\t") != []


@pytest.mark.parametrize("name", list(reproduce.PAPERS))
def test_demo_figures_and_tables(name, tmp_path, monkeypatch, checked):
    FAST[name](monkeypatch, tmp_path)
    out = tmp_path / "out"
    reproduce.run(name, out)
    folder = out / name
    figures = {p.resolve() for p in folder.rglob("*.png")}
    assert figures, "no figure written"
    assert figures == set(checked), "a figure was written without going through savefig"
    bad = {str(p.relative_to(folder.resolve())): v for p, v in checked.items() if v}
    assert bad == {}, "\n".join(f"{k}: {p}" for k, v in bad.items() for p in v)
    problems = []
    for path in sorted(folder.rglob("*")):
        if path.suffix not in (".md", ".tsv", ".txt", ".json", ".cfg", ".g", ".h", ".gcode"):
            continue
        text = path.read_text()
        rel = path.relative_to(folder)
        for where in (str(tmp_path), str(Path.home()), str(Path(__file__).parents[1])):
            if where in text:
                problems.append(f"{rel}: holds the machine's path {where}")
        if path.suffix in (".md", ".tsv"):
            problems += [f"{rel}: {p}" for p in table_problems(text, "\t" if path.suffix ==
                                                               ".tsv" else "|")]
    assert problems == [], "\n".join(problems)
