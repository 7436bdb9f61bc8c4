"""Claims tables: each row a paper's statement, its value, ours, and whether it holds."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from inputshaping._files import write_text
from inputshaping.schema import jsonable


@dataclass(frozen=True)
class Claim:
    """One quantitative statement of a paper, checked against our computation."""

    claim: str
    paper: Any
    ours: Any
    tolerance: str
    holds: bool
    note: str = ""


def write(folder: Path, title: str, claims: list[Claim], sections: list[str]) -> None:
    """Write ``claims.json`` and ``report.md`` (claims table first, then `sections`)."""
    write_text(folder / "claims.json",
               json.dumps(jsonable([asdict(c) for c in claims]), indent=2) + "\n")
    lines = [f"# {title}", "", "| claim | paper | ours | tolerance | holds |",
             "|---|---|---|---|---|"]
    for c in claims:
        note = f" ({c.note})" if c.note else ""
        cells = [f"{c.claim}{note}", _fmt(c.paper), _fmt(c.ours), str(c.tolerance),
                 "yes" if c.holds else "**no**"]
        lines.append("| " + " | ".join(cell.replace("|", r"\|") for cell in cells) + " |")
    write_text(folder / "report.md", "\n".join([*lines, "", *sections]) + "\n")


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list | tuple):
        return ", ".join(_fmt(v) for v in value)
    return str(value)
