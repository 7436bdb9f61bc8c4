"""The printer workbench on synthetic truth: a mass variation, its table and lines, G-code, belts.

Synthetic Klipper CSVs (:func:`inputshaping.synthetic_resonances`) from a known bed-slinger Y
axis, ``f = 30 Hz sqrt(905 g / (905 g + m))`` (30 Hz empty, 26 Hz with 300 g on the bed: the
report of Marlin issue 26655), damping 0.05, measured at 0, 200, 400, 600 and 800 g. Written:

- ``points/``: the five CSVs; ``variation.json``, ``table.json``, ``variation.png``: the fit,
  its ZVD table, the figure; ``firmware_{prusa,marlin,klipper}.txt``: the lines;
- ``shaped_z.gcode``: a generated 40-layer print post-processed by height with a ``z_mm``
  table fitted the same way (40 Hz at 0 mm to 37 Hz at 8 mm, linear), for Klipper;
  ``gcode_summary.txt`` the post-processor's summaries (by z, and by mass on the same print);
- ``belts.png`` / ``belts_same.png`` and ``belts.json``: two belts 2 Hz apart at 50 Hz, and two
  repeats of one belt;
- ``claims.json`` / ``report.md``: the issue's criteria measured over seeded synthetic cases
  (coverage over 200 seeds, cells held over the true model, belt flag rates). The synthetic
  truth has no run-to-run drift, so the fits and tests weigh the spectral noise only
  (``run_to_run=False``: identify's 2.5 % repeatability term taken out).
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from inputshaping import plot
from inputshaping._files import write_text
from inputshaping.identify import identify
from inputshaping.printer.belts import compare_belts
from inputshaping.printer.firmware import variation_lines
from inputshaping.printer.gcode import schedule_gcode
from inputshaping.printer.synthetic import synthetic_resonances
from inputshaping.printer.variation import calibrate_variation
from inputshaping.reproduce._claims import REPORTED, Claim, write
from inputshaping.schema import jsonable
from inputshaping.sensitivity import residual_vibration

F0, MOVING_MASS, DAMPING = 30.0, 905.0, 0.05
MASSES = (0.0, 200.0, 400.0, 600.0, 800.0)
# small spectra for the many seeded cases (the mode sits well inside)
_FAST = {"max_frequency": 70.0}
_OPTIONS = {"modes": 1, "band": (10.0, 60.0)}
SEEDS = 200
TABLE_SEEDS = 12
BELT_SEEDS = 60


def truth(m: np.ndarray | float) -> np.ndarray:
    """The bed-slinger's Y frequency (Hz) with `m` grams on the bed."""
    return F0 * np.sqrt(MOVING_MASS / (MOVING_MASS + np.asarray(m, dtype=float)))


def _demo_print(layers: int, height: float = 0.2) -> str:
    """A PrusaSlicer-style print: relative E, a retraction, lift and prime per layer."""
    out = ["; a generated print (PrusaSlicer conventions)", "G90", "M83", "G28", "G92 E0"]
    side, per_mm = 30.0, 0.04
    for k in range(layers):
        z = height * (k + 1)
        out += [";LAYER_CHANGE", f";Z:{z:.2f}", "G1 E-.8 F2100", f"G1 Z{z + 0.4:.2f} F720",
                "G1 X85 Y85 F9000", f"G1 Z{z:.2f} F720", "G1 E.8 F2100"]
        for x, y in ((115, 85), (115, 115), (85, 115), (85, 85)):
            out.append(f"G1 X{x} Y{y} E{side * per_mm:.4f} F1800")
    out += ["G1 E-.8 F2100", "G1 Z20 F720", "M84"]
    return "\n".join(out) + "\n"


def _coverage() -> tuple[float, float, float, int]:
    """Worst and 99th-percentile fitted error, pointwise coverage, over SEEDS x 3 points."""
    values = np.array((0.0, 400.0, 800.0))
    errors, inside = [], []
    for seed in range(SEEDS):
        pts = {float(m): identify(synthetic_resonances([(float(truth(m)), DAMPING)],
                                                       seed=3 * seed + k, **_FAST), **_OPTIONS)
               for k, m in enumerate(values)}
        var = calibrate_variation(pts, "bed_mass_g", form="mass", run_to_run=False)
        f = var.frequency(values)
        errors.extend(np.abs(f / truth(values) - 1))
        lo, hi = var.band(values)
        inside.extend((lo <= truth(values)) & (truth(values) <= hi))
    return (float(np.max(errors)), float(np.percentile(errors, 99)), float(np.mean(inside)),
            len(inside))


def _cells_hold(seed: int) -> bool:
    pts = {float(m): synthetic_resonances([(float(truth(m)), DAMPING)], seed=7000 + 3 * seed + k,
                                          **_FAST) for k, m in enumerate((0.0, 400.0, 800.0))}
    var = calibrate_variation(pts, "bed_mass_g", options=_OPTIONS, run_to_run=False)
    table = var.schedule(0.05)
    for c in table.cells:
        m = np.linspace(c.low, c.high, 101)
        f = np.linspace(truth(m).min(), truth(m).max(), 61)
        for z in np.linspace(*var.damping_range, 5):
            if residual_vibration(c.shaper, f, z).max() > 0.05 * (1 + 1e-9):
                return False
    return True


def _belt_rates() -> tuple[float, float]:
    one = {"max_frequency": 90.0, "averages": 16}
    opts = {"modes": 1, "band": (20.0, 85.0)}
    flagged_2hz, flagged_same = [], []
    for s in range(BELT_SEEDS):
        a = identify(synthetic_resonances([(50.0, DAMPING)], seed=10_000 + s, **one), **opts)
        b = identify(synthetic_resonances([(52.0, DAMPING)], seed=20_000 + s, **one), **opts)
        c = identify(synthetic_resonances([(50.0, DAMPING)], seed=30_000 + s, **one), **opts)
        flagged_2hz.append(compare_belts(a, b, run_to_run=False).differ)
        flagged_same.append(compare_belts(a, c, run_to_run=False).differ)
    return float(np.mean(flagged_2hz)), float(np.mean(flagged_same))


def run(out: Path) -> None:
    """Write the demo and the claims into ``out``."""
    out = Path(out)
    (out / "points").mkdir(exist_ok=True)
    files = {m: out / "points" / f"resonances_y_{m:.0f}g.csv" for m in MASSES}
    for k, (m, path) in enumerate(files.items()):
        synthetic_resonances([(float(truth(m)), DAMPING)], axis="y", seed=k, path=path)
    var = calibrate_variation(files, "bed_mass_g", options={"modes": 1})
    table = var.schedule(0.05)
    table_json = {**table.to_dict(), "variable": var.variable}
    model = var.to_dict()
    for point in model["points"]:  # the sources relative to the folder, not where it was built
        point["sources"] = [Path(s).relative_to(out).as_posix() for s in point["sources"]]
    write_text(out / "variation.json", json.dumps(jsonable(
        {"model": model, "table": table_json}), indent=2) + "\n")
    write_text(out / "table.json", json.dumps(jsonable(table_json), indent=2) + "\n")
    plot.save_figure(lambda ax: var.plot(ax=ax, table=table), out / "variation.png",
                     figsize=(7, 4.5))
    for fw in ("prusa", "marlin", "klipper"):
        write_text(out / f"firmware_{fw}.txt",
                   "\n".join(variation_lines(var, fw, table=table)) + "\n")

    # height: a linear truth, a z_mm table, a 40-layer print scheduled by z (and by mass)
    heights = (0.0, 2.0, 4.0, 6.0, 8.0)
    z_pts = {z: synthetic_resonances([(40.0 - 0.375 * z, DAMPING)], seed=50 + k)
             for k, z in enumerate(heights)}
    z_var = calibrate_variation(z_pts, "z_mm", options={"modes": 1})
    z_table = z_var.schedule(0.05, cells=4)
    gcode = _demo_print(40).encode()
    shaped = io.BytesIO()
    by_z = schedule_gcode(io.BytesIO(gcode), shaped, z_table, "z", "klipper", variable="z_mm")
    write_text(out / "shaped_z.gcode", shaped.getvalue().decode())
    by_mass = schedule_gcode(io.BytesIO(gcode), io.BytesIO(), table, "mass", "klipper",
                             variable="bed_mass_g")
    write_text(out / "gcode_summary.txt", f"by z ({z_var.form} model of z_mm, "
               f"{len(z_table.cells)} cells): {by_z.describe()}\nby mass (the bed_mass_g table, "
               f"{len(table.cells)} cells): {by_mass.describe()}\n")

    a = synthetic_resonances([(50.0, DAMPING)], seed=101)
    b = synthetic_resonances([(52.0, DAMPING)], seed=102)
    a2 = synthetic_resonances([(50.0, DAMPING)], seed=103)
    differ = compare_belts(a, b, options={"modes": 1}, run_to_run=False)
    same = compare_belts(a, a2, options={"modes": 1}, run_to_run=False)
    write_text(out / "belts.json", json.dumps(jsonable(
        {"2 Hz apart": differ.to_dict(), "same belt": same.to_dict()}), indent=2) + "\n")
    plot.save_figure(lambda axes: differ.plot(ax=axes), out / "belts.png", nrows=2,
                     figsize=(7, 6.5))
    plot.save_figure(lambda axes: same.plot(ax=axes), out / "belts_same.png", nrows=2,
                     figsize=(7, 6.5))

    worst, p99, rate, n = _coverage()
    half = 2 * math.sqrt(0.95 * 0.05 / n)
    held = [_cells_hold(s) for s in range(TABLE_SEEDS)]
    flag_2hz, flag_same = _belt_rates()
    claims = [
        Claim("fitted frequencies at the points within 2 % of the truth", "< 2 %",
              100 * worst, "< 2", worst < 0.02,
              f"worst over {SEEDS} seeds x 3 points; 99 % of them within {100 * p99:.2f} %",
              kind="target", unit="%"),
        Claim("95 % intervals of the fitted model cover the truth", "95 %", 100 * rate,
              f"95 +- {100 * half:.1f}", abs(rate - 0.95) <= half,
              f"{n} intervals (identify on synthetic CSVs, mass form); identify's PSD-file "
              "standard errors inflate the fit covariance by the window's noise bandwidth (1.47 "
              "bins) where the Welch bins' correlations sum to 1.96 bins: its se are ~14 % "
              "small, which alone gives ~91 % coverage", kind="target", unit="%"),
        Claim("every cell of the table holds vtol over its band of the true model",
              "every seed", f"{sum(held)}/{TABLE_SEEDS}", ">= 95 % of seeds",
              sum(held) >= 0.95 * TABLE_SEEDS,
              "the band is the simultaneous 95 % band: a seed whose truth leaves it may fail",
              kind="target"),
        Claim("belt comparison flags 2 Hz at 50 Hz", "every seed", 100 * flag_2hz, "100",
              flag_2hz == 1.0, f"{BELT_SEEDS} seeded pairs", kind="target", unit="%"),
        Claim("belt comparison false-flag rate on repeats of one belt", "<= 5 %",
              100 * flag_same, "<= 5 (+ its binomial spread)",
              flag_same <= 0.05 + 2 * math.sqrt(0.05 * 0.95 / BELT_SEEDS),
              f"{BELT_SEEDS} independent pairs", kind="target", unit="%"),
        Claim("prusa and marlin lines: worst V of the straight line over the model's band",
              "-", _worst_line(out), REPORTED, True, "from firmware_prusa.txt", kind="finding",
              unit="%"),
    ]
    write(out, "Printer workbench on synthetic truth", claims,
          [f"Truth: f = {F0:g} Hz sqrt({MOVING_MASS:g} / ({MOVING_MASS:g} + m)), damping "
           f"{DAMPING:g}. Fitted: {var.form} ({var.reason}).", "", table.guarantee, "",
           "G-code: " + by_z.describe(), "", "Belts: " + differ.verdict, "",
           "Same belt: " + same.verdict])


def _worst_line(out: Path) -> str:
    text = (out / "firmware_prusa.txt").read_text()
    return next((s.split("V <= ")[1].split(" ")[0] for s in text.splitlines() if "V <= " in s),
                "-")
