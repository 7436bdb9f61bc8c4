"""The hoisting reproduction: runs, writes its report, and its numbers mean what they say."""

import json

import pytest

from inputshaping.cli import main
from inputshaping.reproduce import PAPERS, hoisting


@pytest.fixture
def report(reproduction):
    """The session's one run, at one speed (tests/reproductions.py): folder and claims."""
    return reproduction.folder, reproduction.claims


def test_registered():
    assert PAPERS["hoisting"] == ".hoisting"


@pytest.mark.reproduction("hoisting")
def test_files_and_claims(report):
    out, claims = report
    for name in ("claims.json", "report.md", "table.md", "table.json", "residual_impulse.png",
                 "residual_iir.png", "peak_impulse.png", "peak_iir.png", "swing_fastest_up.png",
                 "schedule_zvd.png"):
        assert (out / name).stat().st_size > 0, name
    stored = json.loads((out / "claims.json").read_text())
    assert [c["holds"] for c in stored] == [c.holds for c in claims]
    report_md = (out / "report.md").read_text()
    # every row says its kind and its status; a row that does not hold is shown in bold
    assert all(f"**{c.status}**" in report_md for c in claims if not c.holds)
    assert [c["status"] for c in stored] == [c.status for c in claims]


@pytest.mark.reproduction("hoisting")
def test_rows_are_consistent(report):
    out, _ = report
    rows = json.loads((out / "table.json").read_text())
    assert {r["direction"] for r in rows} == {"up", "down"}
    for r in rows:
        assert abs(r["distance_m"] - hoisting.DISTANCE) < 5e-3, r["shaper"]
        assert r["residual_deg"] >= 0
    by = {(r["direction"], r["shaper"]): r for r in rows}
    for d in ("up", "down"):
        # the time-varying ZVD leaves less swing than every fixed impulse shaper here
        fixed = min(by[(d, n)]["residual_deg"] for n in hoisting.FIXED["impulse"])
        assert by[(d, "time-varying")]["residual_deg"] < fixed
        assert by[(d, "unshaped")]["delay_s"] == 0.0


def test_cli_refuses_an_output_folder_under_a_file(tmp_path, capsys):
    (tmp_path / "no").write_text("a file")  # a missing folder is created (the -o rule)
    assert main(["reproduce", "hoisting", "--out", str(tmp_path / "no" / "such")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
