"""Every figure and table ``make demo`` writes, checked.

Each reproduction runs whole, once per session (tests/reproductions.py: as in the demo, or on
small inputs), shared with the paper's own tests. Every figure goes through ``Figure.savefig``,
where the figure checker (:mod:`inputshaping._figcheck`) looks at it; every numeric table column
must name its unit in ``[...]`` (``[-]``: dimensionless); no file holds a path of the machine it
ran on.
"""

import re
from pathlib import Path

import pytest

import reproductions
from inputshaping import reproduce


def test_every_reproduction_has_its_test_settings():
    assert set(reproductions.SETTINGS) == set(reproduce.PAPERS)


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


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.reproduction(name))
                                  for name in reproduce.PAPERS])
def test_demo_figures_and_tables(name, reproduction):
    folder = reproduction.folder
    checked = reproduction.figures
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
        for where in (str(reproduction.root), str(Path.home()), str(Path(__file__).parents[1])):
            if where in text:
                problems.append(f"{rel}: holds the machine's path {where}")
        if path.suffix in (".md", ".tsv"):
            problems += [f"{rel}: {p}" for p in table_problems(text, "\t" if path.suffix ==
                                                               ".tsv" else "|")]
    assert problems == [], "\n".join(problems)
