"""calibrate_variation: the frequency over bed mass or height, its intervals, table and lines."""

import math
import re

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.identify import Mode, Modes
from inputshaping.printer import firmware
from inputshaping.sensitivity import residual_vibration

F0, M0 = 50.0, 600.0
MASSES = (0.0, 200.0, 400.0, 600.0, 800.0)


def truth(m):
    return F0 * np.sqrt(M0 / (M0 + np.asarray(m, dtype=float)))


def modes(f, se, damping=0.05):
    """An identification of one mode, as identify() returns it (for many fast seeds)."""
    q = 1.959963984540054
    m = Mode(frequency=f, damping=damping, frequency_se=se, damping_se=0.005,
             frequency_interval=(f - q * se, f + q * se), damping_interval=(0.04, 0.06),
             amplitude=1.0, residual=0.2, method="spectrum", quality="clean peak",
             cross_check=damping)
    e = np.empty(0)
    return Modes((m,), "spectrum", "given", 0.95, {}, e, e, e, ("<given>",))


def draws(seed, values=MASSES, rel_se=0.005, model=truth):
    rng = np.random.default_rng(seed)
    f = model(values)
    se = rel_se * f
    return {v: modes(float(fi + s * rng.standard_normal()), float(s))
            for v, fi, s in zip(values, f, se, strict=True)}


def test_mass_fit_within_2_percent_and_intervals_cover_over_300_seeds():
    v = np.array(MASSES)
    inside, whole = [], []
    grid = np.linspace(0, 800, 81)
    for seed in range(300):
        # the draws' errors are the spectral noise only (no run-to-run drift)
        var = ish.calibrate_variation(draws(seed), "bed_mass_g", form="mass", run_to_run=False)
        f = var.frequency(v)
        assert np.all(np.abs(f / truth(v) - 1) < 0.02)
        lo, hi = var.band(v)
        inside.append((lo <= truth(v)) & (truth(v) <= hi))
        s_lo, s_hi = var.band(grid, simultaneous=True)
        whole.append(np.all((s_lo <= truth(grid)) & (truth(grid) <= s_hi)))
    rate = np.mean(inside)
    # 1500 intervals: 95 % +- 1.1 % (2 sd); the simultaneous band holds the whole curve
    assert 0.928 <= rate <= 0.972, rate
    assert np.mean(whole) >= 0.93, np.mean(whole)


def test_auto_prefers_the_true_form_and_says_why():
    picks = [ish.calibrate_variation(draws(s, rel_se=0.002), "bed_mass_g").form
             for s in range(60)]
    assert picks.count("mass") >= 0.8 * len(picks), picks
    var = ish.calibrate_variation(draws(1), "bed_mass_g")
    assert "AIC" in var.reason
    assert set(var.criterion) == {"mass", "linear", "interp"}
    # a height variable never gets the mass model; a straight truth is linear
    z = (0.0, 50.0, 100.0, 150.0, 200.0)
    fits = [ish.calibrate_variation(draws(s, z, model=lambda h: 40.0 + 0.02 * np.asarray(h)),
                                    "z_mm") for s in range(40)]
    assert all("mass not tried" in v.reason for v in fits)
    linear = [v for v in fits if v.form == "linear"]
    # AIC takes interp (3 more parameters) when chi² of the line exceeds 6: 11 % for 3 dof
    assert len(linear) >= 0.75 * len(fits)
    assert all(abs(v.parameters["slope"] - 0.02) < 0.01 for v in linear)


def test_interp_passes_through_the_points_and_refuses_extrapolation():
    var = ish.calibrate_variation(draws(3), "bed_mass_g", form="interp")
    pts = np.array([p.frequency for p in var.points])
    assert np.allclose(var.frequency(var.values), pts)
    with pytest.raises(ish.ParameterError, match="no extrapolation"):
        var.frequency(900.0)


def test_scattered_points_widen_the_covariance():
    pts = draws(4)
    pts[400.0] = modes(truth(400.0) * 1.05, 0.05)  # far off its error
    var = ish.calibrate_variation(pts, "bed_mass_g", form="mass", run_to_run=False)
    assert var.widened
    assert "scatter" in var.reason


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"variable": "z_mm", "form": "mass"}, "mass variable"),
    ({"form": "cubic"}, "form"),
    ({"variable": ""}, "variable"),
])
def test_refusals_are_one_line(kwargs, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.calibrate_variation(draws(5), **kwargs)


def test_rising_frequencies_refuse_the_mass_form_and_one_point_refuses_all():
    rising = draws(6, model=lambda m: 40.0 + 0.01 * np.asarray(m))
    with pytest.raises(ish.ParameterError, match="non-monotone"):
        ish.calibrate_variation(rising, "bed_mass_g", form="mass")
    with pytest.raises(ish.ParameterError, match="points must hold 2"):
        ish.calibrate_variation({0.0: modes(50.0, 0.2)})
    with pytest.raises(ish.ParameterError, match="within"):
        ish.calibrate_variation({0.0: modes(50.0, 0.2), 1e300: modes(40.0, 0.2)})


def test_from_synthetic_csvs_every_cell_holds_vtol_over_the_true_band():
    """End to end: CSVs from a known f(m), identify, fit, table; truth checked per cell."""
    for seed in range(2):
        pts = {m: ish.synthetic_resonances([(float(truth(m)), 0.05)], averages=32,
                                           seed=10 * seed + k)
               for k, m in enumerate((0.0, 400.0, 800.0))}
        var = ish.calibrate_variation(pts, "bed_mass_g", options={"modes": 1})
        assert np.all(np.abs(var.frequency(var.values) / truth(var.values) - 1) < 0.02)
        table = var.schedule(0.05)
        assert table.meets
        for c in table.cells:
            m = np.linspace(c.low, c.high, 101)
            f = np.linspace(truth(m).min(), truth(m).max(), 61)
            for z in np.linspace(*var.damping_range, 5):
                assert residual_vibration(c.shaper, f, z).max() <= 0.05 + 1e-9


def test_firmware_lines_follow_the_model():
    var = ish.calibrate_variation(draws(7), "bed_mass_g", form="mass")
    table = var.schedule(0.05)
    prusa = firmware.variation_lines(var, "prusa", table=table)
    f, _d, a, m = (float(x) for x in re.search(
        r"M593 Y T1 F([\d.]+) D([\d.]+) A(-[\d.]+) M(\d+)", prusa[0]).groups())
    grid = np.linspace(0, 800, 41)
    assert m == 800
    assert a < 0
    assert np.max(np.abs(f + a * grid / m - var.frequency(grid)) / var.frequency(grid)) < 0.05
    assert "M74 W" in prusa[1]
    marlin = firmware.variation_lines(var, "marlin", filament_diameter=1.75, density=1.24)
    base, k = (float(x) for x in re.search(r"A([\d.]+) I[\d.]+ F(-?[\d.e-]+)",
                                            marlin[0]).groups())
    assert marlin[1] == "M493 D2"
    # Marlin follows E in mm: the grams of the model map through the filament's cross-section
    g_per_mm = 1.24 * math.pi * 1.75**2 / 4000
    fine = np.linspace(0, 800, 201)  # the least-squares line over the range
    slope, intercept = np.polyfit(fine, var.frequency(fine), 1)
    assert k == pytest.approx(slope * g_per_mm, rel=1e-4)
    assert base == pytest.approx(intercept, abs=1e-3)
    lines = firmware.variation_lines(var, "klipper", table=table)
    assert len(lines) == len(table.cells) + 1
    for line, cell in zip(lines[1:], table.cells, strict=True):
        fz = re.search(r"SHAPER_FREQ_Y=([\d.]+) DAMPING_RATIO_Y=([\d.]+)", line).groups()
        same = ish.zvd(float(fz[0]), float(fz[1]))
        assert np.allclose(same.times, cell.shaper.times, rtol=1e-3)
        assert np.allclose(same.amplitudes, cell.shaper.amplitudes, atol=1e-3)


def test_zvd_parameters_round_trip_and_refuse_other_shapers():
    assert firmware.zvd_parameters(ish.zvd(43.2, 0.07)) == pytest.approx((43.2, 0.07))
    with pytest.raises(ish.ParameterError, match="ZVD"):
        firmware.zvd_parameters(ish.ei(40.0, 0.05))
    assert firmware.cell_command(ish.zvd(40.0, 0.1), "rrf") == 'M593 P"zvd" F40.000 S0.1000'
    assert firmware.cell_command(ish.zvd(40.0, 0.1), "marlin", "x") == \
        "M493 S1 X C2 A40.000 I0.1000"


def test_prusa_and_marlin_refuse_what_they_cannot_follow():
    rising = ish.calibrate_variation(draws(8, model=lambda m: 40.0 + 0.002 * np.asarray(m)),
                                     "bed_mass_g", form="linear")
    with pytest.raises(ish.ParameterError, match="A < 0"):
        firmware.variation_lines(rising, "prusa")
    other = ish.calibrate_variation(draws(9), "x_mm", form="linear")
    with pytest.raises(ish.ParameterError, match="follows only"):
        firmware.variation_lines(other, "marlin")


def test_plot_draws_points_band_and_cells():
    import matplotlib

    matplotlib.use("Agg")
    var = ish.calibrate_variation(draws(10), "bed_mass_g", form="mass")
    ax = var.plot(table=var.schedule(0.05, cells=2))
    assert ax.get_xlabel() == "bed mass [g]"
    assert len(ax.lines) >= 3


def test_cli_writes_a_table_the_post_processor_reads(tmp_path, capsys):
    import json
    from pathlib import Path

    from inputshaping.cli import main

    args = []
    for k, m in enumerate((0.0, 400.0, 800.0)):
        path = tmp_path / f"r{k}.csv"
        ish.synthetic_resonances([(float(truth(m)), 0.05)], seed=k, path=path)
        args += ["--point", f"{m:g}", str(path)]
    code = main(["calibrate-variation", *args, "--modes", "1", "--firmware", "marlin",
                 "--json", "-o", str(tmp_path / "var")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads(captured.out)
    assert data["model"]["form"] in {"mass", "linear", "interp"}
    assert [p["value"] for p in data["model"]["points"]] == [0.0, 400.0, 800.0]
    assert all(len(p["frequency_interval"]) == 2 for p in data["model"]["points"])
    assert data["table"]["variable"] == "bed_mass_g"
    assert data["firmware"][1] == "M493 D2"
    for name in ("variation.json", "table.json", "firmware.txt", "variation.png"):
        assert (tmp_path / "var" / name).is_file()
    gcode = Path(__file__).parent / "data" / "gcode" / "cura.gcode"
    code = main(["gcode-schedule", str(gcode), "--table", str(tmp_path / "var" / "table.json"),
                 "--by", "mass", "--firmware", "klipper", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert json.loads(captured.out)["inserted"][0]["cell"] == 0
    code = main(["calibrate-variation", *args[:3], "--point", "x", args[2]])
    assert code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_fit_se_adds_identifys_run_to_run_term_only_when_asked():
    import importlib

    from inputshaping.printer.variation import fit_se

    mode = ish.identify(ish.synthetic_resonances([(50.0, 0.05)], seed=1), modes=1).modes[0]
    drift = importlib.import_module("inputshaping.identify").REPEATABILITY * mode.frequency
    assert fit_se(mode, run_to_run=False) == mode.frequency_se
    assert fit_se(mode) == pytest.approx(math.hypot(mode.frequency_se, drift))
    # the run-to-run interval identify reports is the same widening
    lo, hi = mode.frequency_interval
    assert hi - lo == pytest.approx(2 * 1.959964 * fit_se(mode), rel=0.05)


def test_the_two_prusa_lines_are_one_fit_and_meet_as_the_cells_shrink():
    """calibrate-variation's line follows the model, gcode-schedule's the cells' entries."""
    def line(text):
        f, a, m = (float(x) for x in re.search(
            r"M593 Y T1 F([\d.]+) D[\d.]+ A(-[\d.]+) M([\d.]+)", text).groups())
        return lambda v: f + a * np.asarray(v) / m

    straight = ish.calibrate_variation(draws(3, model=lambda m: 45.0 - 0.02 * np.asarray(m)),
                                       "bed_mass_g", form="linear")
    grid = np.linspace(0.0, 800.0, 81)
    model_line = line(firmware.variation_lines(straight, "prusa")[0])
    w = firmware.prusa_line(grid, straight.frequency(grid), 800.0, damping=0.05,
                            damping_range=(0.04, 0.06))
    assert line(w.line)(grid) == pytest.approx(model_line(grid), abs=1e-9)
    assert np.max(np.abs(model_line(grid) / straight.frequency(grid) - 1)) < 1e-4
    gaps = []
    for cells in (4, 8, 16):
        table = straight.schedule(0.05, cells=cells)
        cell_line = line(firmware.prusa_weight(table).line)
        # it runs each cell's own frequency where the cell is entered (the M74 there)
        for c in table.cells:
            assert cell_line(c.low) == pytest.approx(firmware.zvd_parameters(c.shaper)[0],
                                                     abs=0.1)
        gaps.append(np.max(np.abs(cell_line(grid) / model_line(grid) - 1)))
    # below the model by about half a cell: the two meet as the cells shrink
    assert gaps[0] > 1.6 * gaps[1] > 2.56 * gaps[2]
    assert gaps[2] < 0.02
