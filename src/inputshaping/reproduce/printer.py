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
- ``claims.json`` / ``report.md`` / ``studies.txt``: the issue's criteria measured over seeded
  synthetic cases (:mod:`.printer_claims`: coverage over 200 seeds with each point's
  Clopper-Pearson interval, identify's bias and z spread, cells held over the true model, belt
  flag rates over 400 independent pairs). The synthetic
  truth has no run-to-run drift, so the fits and tests weigh the spectral noise only
  (``run_to_run=False``: identify's 2.5 % repeatability term taken out).
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
from scipy import stats

from inputshaping import plot
from inputshaping._files import write_text
from inputshaping.printer.belts import compare_belts
from inputshaping.printer.firmware import variation_lines
from inputshaping.printer.gcode import schedule_gcode
from inputshaping.printer.synthetic import synthetic_resonances
from inputshaping.printer.variation import calibrate_variation
from inputshaping.reproduce import printer_claims as study
from inputshaping.reproduce._claims import REPORTED, Claim, write
from inputshaping.schema import jsonable

F0, MOVING_MASS, DAMPING, truth = study.F0, study.MOVING_MASS, study.DAMPING, study.truth
MASSES = (0.0, 200.0, 400.0, 600.0, 800.0)
SEEDS = 200
TABLE_SEEDS = 12
BELT_SEEDS = 400
# processes for the seeded studies
WORKERS = min(4, os.cpu_count() or 1)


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
    write_text(out / "variation.json", json.dumps(jsonable(
        {"model": var.to_dict(), "table": table_json}), indent=2) + "\n")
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

    # the seeded studies in worker processes (the same numbers in any executor)
    with study.pool(WORKERS) as pool:
        fits = study.fit_study(SEEDS, pool)
        held = study.cells_study(TABLE_SEEDS, pool)
        apart_flags, same_flags = study.belt_study(BELT_SEEDS, pool)
    lines = [*fits.lines(), *study.belt_lines(apart_flags, same_flags),
             f"cells: {sum(held)}/{TABLE_SEEDS} seeds hold vtol over the true model"]
    write_text(out / "studies.txt", "\n".join(lines) + "\n")
    err, z = fits.model_error, fits.z
    bias = 100 * float(np.mean(fits.identified / fits.true - 1))
    at = np.unravel_index(np.argmax(err), err.shape)
    n = fits.true.shape[0]
    cover = [float(fits.covered[:, k].mean()) for k in range(err.shape[1])]
    bounds = [study.rate_interval(int(fits.covered[:, k].sum()), n)
              for k in range(err.shape[1])]
    worst_point = int(np.argmin(cover))
    flag_2hz, flag_same = float(apart_flags.mean()), float(same_flags.mean())
    same_lo, same_hi = study.rate_interval(int(same_flags.sum()), same_flags.size)
    apart_lo, apart_hi = study.rate_interval(int(apart_flags.sum()), apart_flags.size)
    claims = [
        Claim("fitted frequencies at the points within 2 % of the truth", "< 2 %",
              100 * float(err.max()), "< 2", float(err.max()) < 0.02,
              f"worst over {n} seeds x {err.shape[1]} points, 99 % within "
              f"{100 * np.percentile(err, 99):.2f} %; at the worst point identify itself was "
              f"{100 * fits.identify_error[at]:.2f} % off (z {z[at]:+.2f}): the fit follows "
              f"identify's noise; identify's bias {bias:+.3f} %, its z spread "
              f"{z.std(ddof=1):.3f}", kind="target", unit="%"),
        Claim("95 % intervals of the fitted model cover the truth", "95 %",
              100 * float(fits.covered.mean()),
              "95 inside each point's 95 % interval",
              all(lo <= 0.95 <= hi for lo, hi in bounds),
              "per point (one per seed): " + ", ".join(
                  f"{v:g} g {100 * c:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
                  for v, c, (lo, hi) in zip(study.POINTS, cover, bounds, strict=True))
              + f"; identify's z spread {z.std(ddof=1):.3f} (1 when its standard errors are "
              f"right; the lowest point {study.POINTS[worst_point]:g} g)",
              kind="target", unit="%"),
        Claim("every cell of the table holds vtol over its band of the true model",
              "every seed", f"{sum(held)}/{TABLE_SEEDS}", ">= 95 % of seeds",
              sum(held) >= 0.95 * TABLE_SEEDS,
              "the band is the simultaneous 95 % band: a seed whose truth leaves it may fail",
              kind="target"),
        Claim("belt comparison flags 2 Hz at 50 Hz", ">= 95 % of pairs", 100 * flag_2hz,
              ">= 95", apart_lo >= 0.95,
              f"{apart_flags.size} independent pairs: [{100 * apart_lo:.1f}, "
              f"{100 * apart_hi:.1f}] %",
              kind="target", unit="%"),
        Claim("belt comparison false-flag rate on repeats of one belt", "<= 5 %",
              100 * flag_same, "<= 5 (its 95 % interval reaching 5)", same_lo <= 0.05,
              f"{same_flags.size} independent pairs: [{100 * same_lo:.1f}, {100 * same_hi:.1f}] %; "
              f"a test on standard errors too small by identify's z spread "
              f"{z.std(ddof=1):.3f} flags {100 * 2 * stats.norm.sf(1.96 / z.std(ddof=1)):.1f} %",
              kind="target", unit="%"),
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
