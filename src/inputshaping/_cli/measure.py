"""The ``identify`` and ``calibrate`` verbs: measurement files in, modes or shapers out."""

from __future__ import annotations

import argparse
from typing import Any

from inputshaping._cli.output import Output, add_json, add_output, dumps, written

IDENTIFY_EXAMPLE = "inputshaping identify resonances.csv --modes 1 -o modes"
CALIBRATE_EXAMPLE = ("inputshaping calibrate resonances.csv --axis y --firmware klipper "
                     "-o calibration")


def _files(args: argparse.Namespace) -> Any:
    return args.files if len(args.files) > 1 else args.files[0]


def identify_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="Klipper resonance, calibration or raw CSVs, or a time series (repeats "
                        "of an axis pooled; each axis apart)")
    p.add_argument("--axis", choices=("x", "y", "z"),
                   help="the axis the files measure, when their names do not say it "
                        "(Klipper's resonances_<axis>_... do)")
    p.add_argument("--psd", choices=("x", "y", "z", "all"), default="all",
                   help="which PSD of a Klipper file to fit (default all: their sum)")
    p.add_argument("--modes", type=int, help="number of modes (default: by BIC, 1-3)")
    add_json(p, "the modes and the box")
    add_output(p, Output("folder", {}),
               "write identify.json and modes.png into this folder (one pair per axis)")
    p.set_defaults(func=_cmd_identify)


def _print_modes(modes: Any) -> None:
    for m in modes.modes:
        print(f"{m.frequency:8.3f} Hz [{m.frequency_interval[0]:.3f}, "
              f"{m.frequency_interval[1]:.3f}]  damping {m.damping:.4f} "
              f"[{m.damping_interval[0]:.4f}, {m.damping_interval[1]:.4f}]  {m.quality}")
    print(f"uncertainty: {modes.uncertainty}")


def _cmd_identify(args: argparse.Namespace) -> int:
    import sys

    from inputshaping.identify import identify_axes

    axes = identify_axes(args.files, modes=args.modes, axis=args.axis, psd=args.psd)
    several = len(axes) > 1
    payload = ({"axes": {a: m.to_dict() for a, m in axes.items()}} if several
               else next(iter(axes.values())).to_dict())
    text = dumps(payload)
    if args.json:
        print(text)
    for a, modes in axes.items():
        if not args.json:
            if several:
                print(f"axis {a}:")
            _print_modes(modes)
        where = f"axis {a}: " if several else ""
        if modes.widened:  # said on the terminal in every output mode
            print(f"warning: {where}repeats disagree: {modes.note}", file=sys.stderr)
        if not modes.resolved:
            print(f"warning: {where}no resolvable peak: the spectrum is as well explained "
                  f"without one; no box", file=sys.stderr)
    if args.out is None:
        return 0

    def write_folder() -> None:
        from inputshaping import plot
        from inputshaping._files import output_folder, write_text

        with output_folder(args.out) as folder:
            for a, modes in axes.items():
                tail = f"_{a}" if several else ""
                write_text(folder / f"identify{tail}.json", dumps(modes.to_dict()) + "\n")
                plot.save_figure(lambda ax, m=modes: m.plot(ax=ax), folder / f"modes{tail}.png")

    written(args, write_folder)
    return 0


# calibrate's targets (inputshaping.calibrate.firmwares.FIRMWARES; named here without numpy)
CALIBRATE_FIRMWARES = ("any", "c", "klipper", "kalico", "rrf", "marlin", "prusa")


def calibrate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="Klipper resonance or raw accelerometer CSV(s): several of one axis "
                        "get ONE shaper for the worst of them; files of several axes get one "
                        "section per axis (the axis from Klipper's file names, or --axis)")
    p.add_argument("--firmware", choices=CALIBRATE_FIRMWARES,
                   default="any", help="what the shaper must run on (default any); kalico, "
                   "rrf, marlin and prusa add the shapers that firmware runs as candidates")
    p.add_argument("--klipper-rule", choices=("2025", "2021"), default="2025",
                   help="revision of Klipper's choice rule replayed as the reference "
                        "(default 2025: Klipper since 2025-10; 2021: before)")
    p.add_argument("--aggressive", action="store_true",
                   help="recommend the fastest shaper within the vibration allowance on these "
                        "files, however little drift of the resonance it tolerates (fitted to "
                        "this measurement only)")
    p.add_argument("--axis", choices=("x", "y", "z"),
                   help="the axis of every file (default: from Klipper's file names)")
    add_json(p, "the ranking and the recommendation")
    add_output(p, Output("folder", {}),
               "write figures, report.md, the shaper JSON and firmware snippets into this folder "
               "(one subfolder per axis for several axes)")
    p.set_defaults(func=_cmd_calibrate)


def _by_axis(files: list[str], axis: str | None) -> dict[str, list[Any]]:
    """Every file read once, grouped by the axis it measures (refused when unknown)."""
    from inputshaping.measurements import by_axis, load

    return dict(sorted(by_axis(load(files, axis=axis)).items()))


def _print_calibration(cal: Any) -> None:
    print(f"{'candidate':<20} {'vibration %':>11} {'max_accel':>9} {'drift ±%':>8} "
          f"{'smoothing':>9} {'duration ms':>11}")
    for c in cal.candidates:
        mark = " *" if c is cal.recommended else (" K" if c is cal.reference else "")
        print(f"{c.name + mark:<20} {100 * c.vibration:>11.2f} {c.max_accel:>9.0f} "
              f"{100 * c.shift_tolerance:>8.2f} {c.smoothing:>9.4f} {1000 * c.duration:>11.2f}")
    print("* recommended, K Klipper's pick; vibration: Klipper's remaining vibration (worst "
          "over the files and test dampings); drift: how far the resonance may move and the "
          "shaper still stays within Klipper's pick + 0.1 pp")
    if cal.modes is not None and cal.modes.note:
        print(f"repeats: {cal.modes.note}")
    if len(cal.sources) > 1:
        for m in cal.per_measurement:
            print(f"  {m['source']}: vibration {100 * m['vibration']:.2f} %")
    print(f"recommended for {cal.firmware} (Klipper rule {cal.klipper_rule}): {cal.note}")
    fast = cal.fastest
    if fast is not None and fast is not cal.recommended:
        print(f"fastest on these files only: {fast.name}, max_accel {fast.max_accel:.0f} mm/s², "
              f"holds a drift of ±{100 * fast.shift_tolerance:.2f} %, vibration "
              f"{100 * fast.drift_vibration:.2f} % if the resonance moves by ±"
              f"{100 * cal.shift:.1f} % (--aggressive recommends it)")
    print(cal.paste(), end="")


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from inputshaping.calibrate import calibrate

    groups = _by_axis(list(args.files), args.axis)
    cals = {a: calibrate(measured, firmware=args.firmware, axis=a,
                         klipper_rule=args.klipper_rule, aggressive=args.aggressive)
            for a, measured in groups.items()}
    one = len(cals) == 1
    text = dumps(next(iter(cals.values())).to_dict() if one
                 else {"axes": {a: c.to_dict() for a, c in cals.items()}})
    if args.json:
        print(text)
    else:
        for a, cal in cals.items():
            if not one:
                print(f"== axis {a} ({len(cal.sources)} file(s)) ==")
            _print_calibration(cal)
    if args.out is None:
        return 0

    def write_folder() -> None:
        from inputshaping._files import output_folder, write_text

        with output_folder(args.out) as folder:
            for a, cal in cals.items():
                sub = folder if one else folder / a
                sub.mkdir(exist_ok=True)
                cal.save(sub)
            write_text(folder / "calibration.json", text + "\n")

    written(args, write_folder)
    return 0
