"""reproduce printer: the demo folder, on few seeds (the full counts run in make demo)."""

import json

import pytest


@pytest.mark.reproduction("printer")
def test_demo_writes_its_files_and_claims(reproduction):
    folder = reproduction.folder  # the session's one run, on 3 seeds (tests/reproductions.py)
    for name in ("variation.json", "table.json", "variation.png", "firmware_prusa.txt",
                 "firmware_marlin.txt", "firmware_klipper.txt", "shaped_z.gcode",
                 "gcode_summary.txt", "belts.json", "belts.png", "belts_same.png",
                 "claims.json", "report.md", "studies.txt"):
        assert (folder / name).is_file(), name
    assert len(list((folder / "points").glob("*.csv"))) == 5
    assert (folder / "firmware_prusa.txt").read_text().startswith("M593 Y T1 F")
    assert "M493 D2" in (folder / "firmware_marlin.txt").read_text()
    assert (folder / "shaped_z.gcode").read_text().count("SET_INPUT_SHAPER") == 4
    table = json.loads((folder / "table.json").read_text())
    assert table["variable"] == "bed_mass_g"
    claims = json.loads((folder / "claims.json").read_text())
    assert len(claims) == 6
    assert all(c["status"] in {"met", "MISSED", "holds", "reported"} for c in claims)


def test_studies_do_not_depend_on_the_executor_and_intervals_are_clopper_pearson():
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np
    from scipy import stats

    from inputshaping.reproduce import printer_claims as study

    alone = study.fit_study(3)
    with ThreadPoolExecutor(2) as pool:
        pooled = study.fit_study(3, pool)
        assert study.cells_study(2, pool) == study.cells_study(2)
    assert np.array_equal(alone.model, pooled.model)
    assert np.array_equal(alone.covered, pooled.covered)
    assert len(alone.lines()) == 3 + len(study.POINTS) + 1
    for hits, n in ((0, 20), (7, 200), (190, 200), (20, 20)):
        ci = stats.binomtest(hits, n).proportion_ci(0.95, method="exact")
        assert np.allclose(study.rate_interval(hits, n), (ci.low, ci.high))
