"""calibrate: Klipper's metrics against its own numbers, the LP shaper, the policy, the CLI."""

import csv
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.calibrate import klipper
from inputshaping.calibrate.spectral import spectrum_shaper
from inputshaping.cli import main
from inputshaping.measurements import read_resonances

DATA = Path(__file__).parent / "data" / "klipper-voron"
with (DATA / "klipper_calibrate_shaper.tsv").open() as _fh:
    ROWS = list(csv.DictReader(_fh, delimiter="\t"))


def bisect_max_accel(shaper, target=0.12):
    """Klipper's documented search for max_accel: halve / double, then bisect to 1e-8."""
    def ok(a):
        return klipper.smoothing(shaper, a) <= target

    left = right = 1.0
    while not ok(left):
        right, left = left, left * 0.5
    if right == left:
        while ok(right):
            right *= 2.0
    while right - left > 1e-8:
        mid = 0.5 * (left + right)
        left, right = (mid, right) if ok(mid) else (left, mid)
    return left


@pytest.mark.parametrize("name", list(klipper.FAMILIES))
@pytest.mark.parametrize("freq", [23.0, 47.3, 88.8])
def test_max_accel_closed_form_matches_bisection(name, freq):
    s = klipper.klipper_shaper(name, freq)
    assert klipper.max_accel(s) == pytest.approx(bisect_max_accel(s), rel=1e-7)


def test_smoothing_of_zv_by_hand():
    s = ish.zv(50.0)  # impulses 1/2 at 0 and 0.01 s: t_s = 0.005
    half = 0.5 * 5000.0
    off90 = math.sqrt(2) * 0.5 * (5.0 + half * 0.005) * 0.005
    off180 = half * 0.005**2
    assert klipper.smoothing(s) == pytest.approx(max(off90, off180), rel=1e-12)


def test_klipper_families_zero_vibration_and_vibration_matches_eq1():
    f = np.linspace(0.0, 200.0, 401)
    for name in klipper.FAMILIES:
        s = klipper.klipper_shaper(name, 40.0, 0.1)
        a, t = s.amplitudes, s.times
        for z in (0.0, 0.1, 0.15):
            np.testing.assert_allclose(klipper._vibration(a, t, f, z),
                                       ish.residual_vibration(s, f, z, definition="eq1"),
                                       atol=1e-12)
    assert float(ish.residual_vibration(klipper.klipper_shaper("mzv", 40.0, 0.1), 40.0,
                                        0.1)) < 1e-12


def test_remaining_vibration_without_shaping_is_one():
    data = read_resonances(DATA / ROWS[10]["file"])
    one = ish.Shaper([1.0], [0.0])
    assert klipper.remaining_vibration(one, data.frequency, data.spectrum) == pytest.approx(1.0)


def _fits(row):
    data = read_resonances(DATA / row["file"])
    return {n: klipper.fit_family(n, data.frequency, data.spectrum) for n in klipper.FAMILIES}


@pytest.fixture(scope="module")
def reproduced():
    return [(row, _fits(row)) for row in ROWS]


def test_reproduces_klippers_zv_fit(reproduced):
    """Klipper's printed ZV fit: frequency within one 0.2 Hz grid step on every file (exact on
    most), remaining vibration within 0.15 percentage point, max_accel within 100 mm/s²."""
    exact = 0
    for row, fits in reproduced:
        zv = fits["zv"]
        assert abs(zv.frequency - float(row["zv_hz"])) <= 0.2 + 1e-9, row["file"]
        assert abs(100 * zv.vibration - float(row["zv_vib%"])) <= 0.15, row["file"]
        assert abs(round(zv.max_accel / 100) * 100 - float(row["zv_maxaccel"])) <= 100
        exact += abs(zv.frequency - float(row["zv_hz"])) < 0.05
    assert exact >= 0.85 * len(reproduced)


def test_reproduces_klippers_mzv_vibration(reproduced):
    """MZV's remaining vibration matches within 0.15 pp at our fitted frequency; the fitted
    frequency itself can differ by up to 3 Hz (the selection rule of Klipper's revision is
    not reproduced exactly: see the module docs of calibrate.klipper)."""
    for row, fits in reproduced:
        assert abs(100 * fits["mzv"].vibration - float(row["mzv_vib%"])) <= 0.15, row["file"]
        assert abs(fits["mzv"].frequency - float(row["mzv_hz"])) <= 3.0 + 1e-9, row["file"]


def test_lp_shaper_meets_its_target_on_a_real_spectrum():
    data = read_resonances(DATA / ROWS[30]["file"])
    f, p = klipper._spectrum(data.frequency, data.spectrum)
    peak = f[np.argmax(np.where(f > 10, p, 0))]
    for target in (0.002, 0.02):
        s = spectrum_shaper(f, p, target, 1.0 / peak)
        assert s is not None
        assert np.all(s.amplitudes >= 0)
        assert klipper.remaining_vibration(s, f, p) <= target * (1 + 1e-6)
    # an impossible target (no shaper of at most 1.6 periods removes everything) is None
    assert spectrum_shaper(f, p, 0.0, 0.05 / peak) is None


@pytest.fixture(scope="module")
def table():
    """Every shared file: our recommendation next to Klipper's printed pick, both rated by
    Klipper's formulas. robust() is left out for speed: the policy takes the largest
    max_accel among candidates as clean as Klipper's pick, so more candidates can only raise
    it; the criteria below hold a fortiori with it. The files run on two processes where the
    machine has two cores (the results do not depend on it: tests/test_fleet.py)."""
    cals = ish.calibrate_each([DATA / row["file"] for row in ROWS], firmware="any",
                              robust=False, errors="raise",
                              workers=2 if (os.cpu_count() or 1) >= 2 else None,
                              per_file=[{"reference": (row["recommended"], float(row["rec_hz"]))}
                                        for row in ROWS])
    return [(row["file"], cal, cal.for_firmware("klipper")) for row, cal in zip(ROWS, cals,
                                                                                 strict=True)]


def _table_text(table):
    lines = ["file | Klipper pick | vib % | max_accel | ours | vib % | max_accel | ratio"]
    for name, cal, _ in table:
        r, k = cal.recommended, cal.reference
        lines.append(f"{name} | {k.name} | {100 * k.vibration:.2f} | {k.max_accel:.0f} | "
                     f"{r.name} | {100 * r.vibration:.2f} | {r.max_accel:.0f} | "
                     f"{r.max_accel / k.max_accel:.2f}")
    return "\n".join(lines)


def test_against_klipper_any_firmware(table):
    """The issue's criterion: vibration <= Klipper's + 0.1 pp AND max_accel >= 1.1 x on at
    least 80 % of the files, never worse on both."""
    good = 0
    for name, cal, _ in table:
        r, k = cal.recommended, cal.reference
        assert not (r.vibration > k.vibration and r.max_accel < k.max_accel), name
        good += r.vibration <= k.vibration + 0.001 and r.max_accel >= 1.1 * k.max_accel
    assert good >= 0.8 * len(table), _table_text(table)


def test_against_klipper_klipper_firmware(table):
    for name, _, cal in table:
        r, k = cal.recommended, cal.reference
        assert r.klipper is not None, name
        assert r.score <= k.score * (1 + 1e-12), name
        assert not (r.vibration > k.vibration and r.max_accel < k.max_accel), name


def test_firmware_restrictions(table):
    _, cal, _ = table[12]
    rrf = cal.for_firmware("rrf").recommended
    assert 2 <= rrf.n_impulses <= 5
    marlin = cal.for_firmware("marlin").recommended
    assert marlin.n_impulses == 2
    assert "marlin" in marlin.firmware
    with pytest.raises(ish.ParameterError, match="firmware"):
        cal.for_firmware("prusa")


def test_save_writes_report_json_and_snippets(table, tmp_path):
    _, cal, _ = table[20]
    paths = cal.save(tmp_path)
    names = {p.name for p in paths}
    assert {"report.md", "shaper.json", "shaper.h", "input_shaper.cfg", "spectrum.png",
            "after.png", "tradeoff.png"} <= names
    s = ish.load(tmp_path / "shaper.json")
    np.testing.assert_allclose(s.amplitudes, cal.recommended.shaper.amplitudes)
    assert "shaper_type_x:" in (tmp_path / "input_shaper.cfg").read_text()
    assert "ISHAPE_CALIBRATED_DELAYS" in (tmp_path / "shaper.h").read_text()


def test_calibrate_cli_json_keys(capsys, tmp_path):
    out = tmp_path / "cal"
    assert main(["calibrate", str(DATA / ROWS[40]["file"]), "--json", "-o", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    for entry in [data["recommended"], *data["candidates"]]:
        assert {"name", "shaper", "vibration", "smoothing", "max_accel", "duration"} <= set(entry)
        assert 0 <= entry["vibration"] <= 1
    assert data["recommended"]["shaper"]["type"] == "impulse"
    assert (out / "report.md").is_file()


def test_identify_cli_json_keys(capsys):
    assert main(["identify", str(DATA / ROWS[40]["file"]), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for m in data["modes"]:
        assert {"frequency", "damping", "frequency_interval", "damping_interval",
                "quality"} <= set(m)
    assert set(data["box"]) >= {"frequency", "damping"}


@pytest.mark.parametrize("argv", [
    ["calibrate", "missing.csv"],
    ["calibrate", "{bad}"],
    ["calibrate", "{good}", "--firmware", "prusa"],
    ["calibrate", "{good}", "-o", "{bad}"],  # a file where the output folder goes
    ["identify", "{bad}"],
    ["identify", "{good}", "--axis", "w"],
    ["identify", "{good}", "--modes", "x"],
    ["identify", "{good}", "-o", "{bad}"],
])
def test_cli_errors_one_line_exit_2_nothing_written(capsys, tmp_path, argv):
    bad = tmp_path / "bad.csv"
    bad.write_text("freq,psd_x,psd_y,psd_z,psd_xyz\n1.0,2.0,nan,1,1\n")
    before = set(tmp_path.rglob("*"))
    args = [a.format(bad=bad, good=DATA / ROWS[0]["file"], tmp=tmp_path) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "Traceback" not in err
    assert set(tmp_path.rglob("*")) == before
