"""The printer verbs: ``calibrate-variation``, ``gcode-schedule``, ``compare-belts``."""

from __future__ import annotations

import argparse
from typing import Any

from inputshaping._cli.output import Output, add_json, add_output, dumps, note, written

# the examples run in tests/test_cli.py's folder (resonances.csv, print.gcode, table.json)
VARIATION_EXAMPLE = ("inputshaping calibrate-variation --variable bed_mass_g --point 0 "
                     "resonances.csv --point 800 resonances.csv --modes 1 -o variation")
GCODE_EXAMPLE = ("inputshaping gcode-schedule print.gcode --table table.json --by mass "
                 "--filament-diameter 1.75 --firmware klipper -o shaped.gcode")
BELTS_EXAMPLE = ("inputshaping compare-belts resonances.csv resonances_b.csv --confidence 0.95 "
                 "-o belts")
_FIRMWARE = ("klipper", "kalico", "rrf", "marlin", "prusa")


def variation_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variable", default="bed_mass_g",
                   help="the variable's name (default bed_mass_g: grams added on the bed; z_mm "
                   "for the height); the G-code post-processor follows these two")
    p.add_argument("--point", nargs=2, action="append", required=True, metavar=("VALUE", "FILE"),
                   help="a value of the variable and a Klipper resonance CSV measured there; "
                   "repeat (the same value twice: repeats, pooled)")
    p.add_argument("--form", choices=("auto", "mass", "linear", "interp"), default="auto",
                   help="frequency model (default auto: the lowest AIC)")
    p.add_argument("--firmware", choices=_FIRMWARE, default="klipper",
                   help="the firmware lines written (default klipper: the table's commands)")
    p.add_argument("--vtol", type=float, default=0.05, help="tolerance of the table (0.05)")
    p.add_argument("--cells", type=int, help="cells of the table (default the fewest that meet)")
    p.add_argument("--axis", choices=("x", "y"), default="y", help="the axis shaped (y)")
    p.add_argument("--modes", type=int, help="modes fitted per point (default by BIC, 1-3)")
    p.add_argument("--spectral-only", action="store_true",
                   help="weigh the points by their spectral noise only, without identify's "
                   "run-to-run repeatability (synthetic points)")
    p.add_argument("--filament-diameter", type=float, default=1.75,
                   help="[mm] for Marlin's mass proxy (1.75)")
    p.add_argument("--density", type=float, default=1.24,
                   help="[g/cm3] for Marlin's mass proxy (1.24, PLA)")
    add_json(p, '{"model", "table", "firmware"}')
    add_output(p, Output("folder", {}), "write variation.json, table.json (for gcode-schedule), "
               "firmware.txt and variation.png into this folder")
    p.set_defaults(func=_cmd_variation)


def _value(text: str) -> float:
    from inputshaping import _validation as check

    try:
        return float(text)
    except ValueError:
        raise check.ParameterError(f"--point VALUE must be a number, got {text!r}") from None


def _cmd_variation(args: argparse.Namespace) -> int:
    from inputshaping.printer.firmware import variation_lines
    from inputshaping.printer.variation import calibrate_variation

    points = [(_value(v), path) for v, path in args.point]
    options = {} if args.modes is None else {"modes": args.modes}
    var = calibrate_variation(points, args.variable, args.form, options=options,
                              run_to_run=not args.spectral_only)
    table = var.schedule(args.vtol, cells=args.cells)
    lines = variation_lines(var, args.firmware, table=table, axis=args.axis,
                            filament_diameter=args.filament_diameter, density=args.density)
    table_dict = {**table.to_dict(), "variable": var.variable}
    result = {"model": var.to_dict(), "table": table_dict, "firmware": lines}
    text = dumps(result)
    if args.json:
        print(text)
    else:
        print(f"{var.form} model of {var.variable}: {var.reason}")
        for p, row in zip(var.points, result["model"]["points"], strict=True):
            lo, hi = p.frequency_interval
            print(f"  {p.value:>10g}: {p.frequency:8.3f} Hz [{lo:.3f}, {hi:.3f}]  model "
                  f"{row['model_frequency']:.3f} Hz")
        print(table.guarantee)
        print("\n".join(lines))
    if args.out is None:
        return 0

    def write_folder() -> None:
        from inputshaping import plot
        from inputshaping._files import output_folder, write_text

        with output_folder(args.out) as folder:
            write_text(folder / "variation.json", text + "\n")
            write_text(folder / "table.json", dumps(table_dict) + "\n")
            write_text(folder / "firmware.txt", "\n".join(lines) + "\n")
            plot.save_figure(lambda ax: var.plot(ax=ax, table=table), folder / "variation.png",
                             figsize=(7, 4.5))

    written(args, write_folder)
    return 0


def gcode_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("gcode", metavar="IN.gcode", help="the sliced print")
    p.add_argument("--table", required=True, metavar="TABLE.json",
                   help="calibrate-variation's table.json (or variation.json)")
    p.add_argument("--by", choices=("z", "mass"), required=True,
                   help="follow the layer height (a z_mm table) or the mass laid (bed_mass_g)")
    p.add_argument("--firmware", choices=_FIRMWARE, required=True, help="the commands inserted")
    p.add_argument("--axis", choices=("x", "y"), default="y", help="the axis shaped (y)")
    p.add_argument("--filament-diameter", type=float, default=1.75, help="[mm] (1.75)")
    p.add_argument("--density", type=float, default=1.24, help="[g/cm3] (1.24, PLA)")
    add_json(p, "the summary (lines inserted and where)")
    add_output(p, Output("file", {None: (".gcode", ".g", ".gco")}, inputs=("gcode", "table")),
               "write the post-processed G-code here (default: only the summary)")
    p.set_defaults(func=_cmd_gcode)


def _cmd_gcode(args: argparse.Namespace) -> int:
    import os

    from inputshaping.printer.gcode import load_table, schedule_gcode

    table, variable = load_table(args.table)
    kwargs: dict[str, Any] = {"variable": variable, "axis": args.axis,
                              "filament_diameter": args.filament_diameter,
                              "density": args.density}
    box: dict[str, Any] = {}

    def run(target: Any) -> None:
        box["summary"] = schedule_gcode(args.gcode, target, table, args.by, args.firmware,
                                        **kwargs)

    if args.out:
        from inputshaping._cli.output import write

        write(args, run)
    else:
        with open(os.devnull, "wb") as sink:
            run(sink)
    summary = box["summary"]
    if args.json:
        import json

        print(json.dumps(summary.to_dict(), indent=2))
    else:
        note(args, summary.describe())
    return 0


def belts_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", metavar="A.csv", help="belt A's Klipper resonance CSV")
    p.add_argument("b", metavar="B.csv", help="belt B's Klipper resonance CSV")
    p.add_argument("--modes", type=int, help="modes fitted per belt (default by BIC, 1-3)")
    p.add_argument("--confidence", type=float, default=0.95,
                   help="of each comparison (0.95): one belt measured twice is flagged at most "
                   "at 1 - confidence, Bonferroni over the paired peaks")
    p.add_argument("--spectral-only", action="store_true",
                   help="test against the spectral noise only, without identify's run-to-run "
                   "repeatability (synthetic data, or back-to-back runs with nothing changed)")
    add_json(p, '{"pairs", "unpaired", "verdict"}')
    add_output(p, Output("folder", {}), "write belts.json and belts.png into this folder")
    p.set_defaults(func=_cmd_belts)


def _cmd_belts(args: argparse.Namespace) -> int:
    from inputshaping.printer.belts import compare_belts

    options = {} if args.modes is None else {"modes": args.modes}
    cmp = compare_belts(args.a, args.b, confidence=args.confidence, options=options,
                        run_to_run=not args.spectral_only)
    text = dumps(cmp.to_dict())
    if args.json:
        print(text)
    else:
        for p in cmp.pairs:
            lo, hi = p.frequency_difference_interval
            print(f"A {p.a.frequency:8.3f} Hz  B {p.b.frequency:8.3f} Hz  difference "
                  f"{p.frequency_difference:+.3f} Hz [{lo:+.3f}, {hi:+.3f}]  "
                  f"{'SIGNIFICANT' if p.significant else 'not significant'}; amplitude "
                  f"{p.amplitude_ratio_db:+.1f} dB")
        for belt, m in cmp.unpaired:
            print(f"unpaired: belt {belt.upper()} {m.frequency:.3f} Hz")
        print(cmp.verdict)
    if args.out is None:
        return 0

    def write_folder() -> None:
        from inputshaping import plot
        from inputshaping._files import output_folder, write_text

        with output_folder(args.out) as folder:
            write_text(folder / "belts.json", text + "\n")
            plot.save_figure(lambda axes: cmp.plot(ax=axes), folder / "belts.png", nrows=2,
                             figsize=(7, 6.5))

    written(args, write_folder)
    return 0


def printer_verbs() -> dict[str, tuple[str, str, Any]]:
    """The three printer verbs: name -> (help, example, the function adding its arguments)."""
    return {
        "calibrate-variation": ("the resonance over bed mass or height, its table and firmware "
                                "lines", VARIATION_EXAMPLE, variation_arguments),
        "gcode-schedule": ("insert each cell's shaper into G-code", GCODE_EXAMPLE,
                           gcode_arguments),
        "compare-belts": ("compare two belts' resonances with intervals", BELTS_EXAMPLE,
                          belts_arguments),
    }

