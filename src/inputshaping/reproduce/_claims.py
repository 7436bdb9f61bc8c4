"""Claims tables: each row a statement, its value, ours, whether it holds, its kind and status.

Every row says what kind of statement it is, so a reader can tell a paper that is wrong from a
threshold of ours that is missed:

- ``"paper"``: a claim of the paper (printed, or shown in its figures);
- ``"finding"``: our finding about the paper or beyond it (the paper does not state it);
- ``"target"``: our target, a threshold we chose to make a qualitative statement testable, or a
  consistency check of our own computation.

The status follows from the kind and the verdict (``holds``): a paper's claim is "confirmed" or
"NOT confirmed", a finding "holds" or "does NOT hold", a target is "met" or "MISSED"; a row whose
tolerance is ``"reported"`` tests nothing and is "reported". Numbers carry their unit in the
report (``unit``: one for all, or one per element of a sequence; ``""`` for a pure number).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from inputshaping._files import write_text
from inputshaping.schema import jsonable

KINDS = {"paper": "claim of the paper", "finding": "our finding", "target": "our target"}
_STATUS = {("paper", True): "confirmed", ("paper", False): "NOT confirmed",
           ("finding", True): "holds", ("finding", False): "does NOT hold",
           ("target", True): "met", ("target", False): "MISSED"}
# a row with this tolerance only reports a value (its verdict is True by construction)
REPORTED = "reported"


@dataclass(frozen=True)
class Claim:
    """One quantitative statement, checked against our computation.

    Attributes
    ----------
    claim : str
        The statement.
    paper : Any
        What the paper says (a number, a sequence of them, or words).
    ours : Any
        What we computed.
    tolerance : str
        The test applied (``"reported"``: none).
    holds : bool
        The verdict.
    note : str
        Details shown after the statement.
    kind : {"paper", "finding", "target"}
        A claim of the paper, our finding, or our target (module docstring).
    unit : str or tuple of str
        Unit of the numbers in `paper` and `ours` (one per element of a sequence if a tuple);
        ``""`` for pure numbers.
    """

    claim: str
    paper: Any
    ours: Any
    tolerance: str
    holds: bool
    note: str = ""
    kind: str = field(kw_only=True)
    unit: str | tuple[str, ...] = field(default="", kw_only=True)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}")

    @property
    def status(self) -> str:
        """``"confirmed"``, ``"met"``, ``"holds"``, ``"reported"`` or a negative of them."""
        if self.tolerance == REPORTED:
            return REPORTED
        return _STATUS[(self.kind, bool(self.holds))]


def summary(claims: list[Claim]) -> str:
    """One line: how many rows hold, and what kind of statement each miss is.

    A paper's claim that we do not confirm is a finding about the paper (its report says why),
    not a failure of the reproduction; a missed target of ours is named as such.

    >>> summary([Claim("a", 1, 1, "", True, kind="paper"),
    ...          Claim("b", 1, 2, "", False, kind="paper")])
    '1/2 claims hold (1 paper claim NOT confirmed: a finding about the paper, see report.md)'
    """
    held = sum(bool(c.holds) for c in claims)
    misses = {}
    for c in claims:
        if not c.holds:
            misses[c.kind] = misses.get(c.kind, 0) + 1
    # (one, several) of each kind
    words = {"paper": (("paper claim", "paper claims"),
                       ("NOT confirmed: a finding about the paper",) * 2),
             "finding": (("finding of ours", "findings of ours"),
                         ("does NOT hold", "do NOT hold")),
             "target": (("target of ours", "targets of ours"), ("MISSED",) * 2)}
    parts = [f"{n} {words[k][0][n > 1]} {words[k][1][n > 1]}" for k, n in misses.items()]
    tail = f" ({'; '.join(parts)}, see report.md)" if parts else ""
    return f"{held}/{len(claims)} claims hold{tail}"


def write(folder: Path, title: str, claims: list[Claim], sections: list[str]) -> None:
    """Write ``claims.json`` and ``report.md`` (claims table first, then `sections`)."""
    write_text(folder / "claims.json", json.dumps(
        jsonable([asdict(c) | {"status": c.status} for c in claims]), indent=2) + "\n")
    counts = {s: sum(c.status == s for c in claims) for s in dict.fromkeys(
        c.status for c in claims)}
    lines = [f"# {title}", "",
             "Kind: claim of the paper, our finding (not stated by the paper), or our target (a "
             "threshold we chose, or a check of our own computation). Status: "
             + ", ".join(f"{n} {s}" for s, n in counts.items()) + ". A number shown without a "
             "unit is dimensionless.", "",
             "| kind | claim | paper | ours | tolerance | status |",
             "|---|---|---|---|---|---|"]
    for c in claims:
        note = f" ({c.note})" if c.note else ""
        status = c.status if c.holds else f"**{c.status}**"
        cells = [KINDS[c.kind], f"{c.claim}{note}", _fmt(c.paper, c.unit),
                 _fmt(c.ours, c.unit), str(c.tolerance), status]
        lines.append("| " + " | ".join(cell.replace("|", r"\|") for cell in cells) + " |")
    write_text(folder / "report.md", "\n".join([*lines, "", *sections]) + "\n")


def _fmt(value: Any, unit: str | tuple[str, ...] = "") -> str:
    if isinstance(value, list | tuple):
        units = unit if isinstance(unit, tuple) else (unit,) * len(value)
        return ", ".join(_fmt(v, u) for v, u in zip(value, units, strict=True))
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit and not isinstance(unit, tuple) else text
