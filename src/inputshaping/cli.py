"""The ``inputshaping`` command.

Verbs: ``design`` (one per design of :mod:`inputshaping.designs`: zv, zvd, zvdd, mzv, ei, cv,
robust, cheby2, iir, iir_box), ``sensitivity``, ``crane``, ``export``, ``schedule``, ``study``,
``identify``, ``calibrate``, ``calibrate-variation``, ``gcode-schedule``, ``compare-belts``,
``c-path``, ``serve``, ``reproduce``. Every verb takes ``--json``
(machine-readable output on stdout; notes such as "wrote FILE" then go to stderr). One rule
for outputs (:mod:`inputshaping._files`): a verb writes only where ``-o/--out`` says, creates
missing folders, replaces an existing file atomically (and says "replaced"), refuses a
read-only file, an input as output and a suffix that does not name the format it writes; a
folder of outputs appears only when complete.

One error path: exit status 0 on success; 2 for a user error -- a bad argument, a malformed
input file, any ``OSError`` on input or output (read-only folder, full disk) -- printed as one
line on stderr with nothing written; 1 for an internal failure (a bug: a traceback).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

from inputshaping import _validation as check
from inputshaping._cli import output as cli_out
from inputshaping._cli.crane import crane_arguments
from inputshaping._cli.measure import (
    CALIBRATE_EXAMPLE,
    IDENTIFY_EXAMPLE,
    calibrate_arguments,
    identify_arguments,
)
from inputshaping._cli.printer import printer_verbs
from inputshaping._cli.sensitivity import cmd_sensitivity
from inputshaping._cli.study import EXAMPLE as STUDY_EXAMPLE
from inputshaping._cli.study import study_arguments

if TYPE_CHECKING:  # the modules behind a verb are imported when it runs: --help starts fast
    from inputshaping.designs import Design
    from inputshaping.protocol import AnyShaper, FilterLike, ImpulseLike


class UsageError(Exception):
    """A bad command line; printed as one line, exit status 2."""


_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")


class _Parser(argparse.ArgumentParser):
    """Errors as one line, naming a misspelled option (or choice) and its likely spelling."""

    _argv: Sequence[str] = ()

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        self._argv = list(sys.argv[1:] if args is None else args)
        ns, extras = super().parse_known_args(args, namespace)
        if self._typo() is not None:  # before a verb's "required" or "unrecognized" message
            self.error("")
        return ns, extras

    def _typo(self) -> str | None:
        """The first option this parser does not know, with the closest it does."""
        options = [o for o in self._option_string_actions if o.startswith("--")]
        has_verbs = self._subparsers is not None
        for arg in self._argv:
            if arg == "--" or (has_verbs and not arg.startswith("-")):
                return None  # the rest belongs to a verb (or is positional)
            name = arg.split("=", 1)[0]
            if not name.startswith("--") or any(o.startswith(name) for o in options):
                continue  # known, or an abbreviation argparse resolves
            import difflib

            close = difflib.get_close_matches(name, options, n=1, cutoff=0.6)
            return (f"unrecognized option {name!r}"
                    + (f"; did you mean {close[0]!r}?" if close else
                       f" (see {self.prog} --help)"))
        return None

    def error(self, message: str) -> NoReturn:
        typo = self._typo()
        match = _INVALID_CHOICE.search(message)
        if typo is not None:
            message = typo
        elif match:
            import difflib

            choices = [c.strip(" '") for c in match.group(2).split(",")]
            close = difflib.get_close_matches(match.group(1), choices, n=1, cutoff=0.5)
            if close:
                message += f"; did you mean {close[0]!r}?"
        raise UsageError(f"{self.prog}: {message}")


class _Version(argparse.Action):
    """``--version``: read from the package metadata only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS,
                 help: str | None = None) -> None:
        super().__init__(option_strings, dest, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, *_: Any) -> NoReturn:
        from inputshaping import __version__

        print(f"inputshaping {__version__}")
        parser.exit()


def _print_impulses(shaper: ImpulseLike) -> None:
    print(f"{shaper.name or 'shaper'}: {shaper.n_impulses} impulses, "
          f"duration {shaper.duration:.6g} s")
    print(f"{'i':>3}  {'time [s]':>14}  {'amplitude':>12}")
    for i, (t, a) in enumerate(zip(shaper.times, shaper.amplitudes, strict=True)):
        print(f"{i:>3}  {t:>14.8f}  {a:>12.8f}")


def _print_sos(shaper: FilterLike) -> None:
    from inputshaping.response import step_costs

    print(f"{shaper.name or 'filter'}: {shaper.n_sections} second-order sections at "
          f"fs = {shaper.fs:g} Hz")
    print(f"  {'stable' if shaper.is_stable else 'UNSTABLE'}, largest pole radius "
          f"{shaper.max_pole_radius:.8g}, DC gain {shaper.dc_gain:.10g}")
    if shaper.is_stable:
        c = step_costs(shaper)
        print(f"  shaped step: within 1 % after {c.settling_1pct:.4g} s, 0.1 % after "
              f"{c.settling_01pct:.4g} s, overshoot {100 * c.overshoot:.3g} %, "
              f"undershoot {100 * c.undershoot:.3g} %, mean delay {c.mean_delay:.4g} s")
    print(f"{'section':>7}  " + "  ".join(f"{n:>12}" for n in ("b0", "b1", "b2", "a0", "a1",
                                                                "a2")))
    for i, row in enumerate(shaper.sos):
        print(f"{i:>7}  " + "  ".join(f"{c:>12.9f}" for c in row))


def _print_smoother(shaper: Any) -> None:
    print(f"{shaper.name or 'smoother'}: polynomial kernel of degree {shaper.degree}, "
          f"smoothing time {shaper.smooth_time:.6g} s, centroid {shaper.centroid:.6g} s")
    worst = shaper.design.get("max_residual")
    if worst is not None:
        print(f"  worst V over the box {worst:.4g} (vtol {shaper.design['vtol']:g})")
    print("coefficients of P(u), u = t / T - 1/2, highest degree first (Kalico's coeffs):")
    for c in shaper.coefficients:
        print(f"  {c:.12g}")


def emit_shaper(shaper: AnyShaper, args: argparse.Namespace,
                show: Callable[[Any], None] | None = None) -> None:
    """Print a designed shaper (table, or JSON with --json) and write it with -o."""
    from inputshaping import schema

    text = schema.to_json(shaper)
    if args.json:
        print(text)
    else:
        (show or _PRINTERS[shaper.kind])(shaper)
    if args.out:
        cli_out.write_text(args, text + "\n")


# how the design verbs print each kind of shaper (its protocol kind tag)
_PRINTERS: dict[str, Callable[[Any], None]] = {"impulse": _print_impulses,
                                               "digital": _print_impulses, "iir": _print_sos,
                                               "smoother": _print_smoother}


# design verbs: name -> (add_arguments, build_shaper)
DesignVerb = tuple[Callable[[argparse.ArgumentParser], None],
                   Callable[[argparse.Namespace], Any]]


# what a command line gives for each context field a design reads
_CONTEXT_ARGUMENTS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "frequency": (("--frequency",), {"type": float, "required": True,
                                     "help": "natural frequency [Hz]"}),
    "damping": (("--damping",), {"type": float, "default": 0.0,
                                 "help": "damping ratio (default 0)"}),
    "frequency_range": (("--frequency-range",), {
        "type": float, "nargs": 2, "required": True, "metavar": ("LO", "HI"),
        "help": "frequency box [Hz]"}),
    "damping_range": (("--damping-range",), {
        "type": float, "nargs": 2, "default": (0.0, 0.0), "metavar": ("LO", "HI"),
        "help": "damping box (default 0 0)"}),
    "vtol": (("--vtol",), {"type": float, "default": 0.05,
                           "help": "tolerated residual vibration (default 0.05)"}),
}


def _registry_verb(design: Design) -> DesignVerb:
    """The command line of a registry design: its context fields, then its parameters."""
    from inputshaping.designs import CONTEXT_FIELDS, Context, params

    def add_arguments(p: argparse.ArgumentParser) -> None:
        for name in CONTEXT_FIELDS:
            if name in design.uses:
                flags, kwargs = _CONTEXT_ARGUMENTS[name]
                p.add_argument(*flags, dest=name, **kwargs)
        for q in design.params:
            flag = "--" + q.name.replace("_", "-")
            if q.type == "choice":
                p.add_argument(flag, dest=q.name, choices=q.options, default=q.default,
                               help=f"{q.label} (default {q.default})")
            elif q.per_frequency:
                p.add_argument(flag, dest=q.name, type=float, default=None,
                               help=f"{q.label} (default {q.default:g} x --frequency; in Hz, "
                               "where earlier releases took multiples of --frequency: values "
                               "that read as those warn)")
            else:
                p.add_argument(flag, dest=q.name, type=int if q.type == "int" else float,
                               default=q.default, help=f"{q.label} (default {q.default:g}; "
                               f"range {q.low:g} to {q.high:g})")

    def build(a: argparse.Namespace) -> AnyShaper:
        ctx = Context(**{name: tuple(getattr(a, name)) if name.endswith("_range")
                         else getattr(a, name) for name in design.uses})
        given = {q.name: getattr(a, q.name) for q in design.params}
        note = relative_band_note(given, ctx.frequency)
        try:
            shaper = design.build(ctx, params(design, given, ctx.frequency))
        except check.ParameterError as exc:  # one line still: the note joins the error
            if not note:
                raise
            raise check.ParameterError(f"{exc} (note: {note})") from None
        if note:  # one line, as the crane verb's unit notes
            print(f"inputshaping: warning: {note}", file=sys.stderr)
        return shaper

    return add_arguments, build


# the old "x f" reading of --band-low/--band-high: the page's sliders' ranges, as multiples
_OLD_BAND_MULTIPLES = {"band_low": (0.2, 1.0), "band_high": (1.0, 3.0)}


def relative_band_note(given: dict[str, Any], frequency: float) -> str:
    """A warning when --band-low/--band-high look like the old multiples of --frequency.

    They are in Hz. A band whose given edges lie within the old multiples' ranges (low 0.2 to
    1, high 1 to 3, the page's sliders) but which, read in Hz, misses the mode, was most
    likely meant as multiples: the note says the unit and what the multiples would give.
    "" otherwise (or when neither edge is given).
    """
    edges = {k: given.get(k) for k in _OLD_BAND_MULTIPLES}
    if all(v is None for v in edges.values()) or not frequency > 0:
        return ""
    if not all(v is None or lo <= v <= hi
               for v, (lo, hi) in zip(edges.values(), _OLD_BAND_MULTIPLES.values(),
                                      strict=True)):
        return ""
    low = edges["band_low"] if edges["band_low"] is not None else 0.8 * frequency
    high = edges["band_high"] if edges["band_high"] is not None else 1.25 * frequency
    if low <= frequency <= high:
        return ""
    shown = " ".join(f"--{k.replace('_', '-')} {v * frequency:g}"
                     for k, v in edges.items() if v is not None)
    return (f"--band-low/--band-high are in Hz (earlier releases took multiples of "
            f"--frequency): {low:g}..{high:g} Hz misses the mode at {frequency:g} Hz; for "
            f"multiples give {shown}")


def _cheby2_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--band", type=float, nargs=2, required=True, metavar=("LO", "HI"),
                   help="stop-band edges [Hz]")
    # --attenuation-db as in `design iir` and cheby2_bandstop(attenuation_db=); --attenuation is
    # the older spelling, still accepted
    p.add_argument("--attenuation-db", "--attenuation", dest="attenuation_db", type=float,
                   required=True, help="stop-band attenuation [dB] (alias --attenuation)")
    p.add_argument("--order", type=int, required=True, help="band-stop order (even)")
    p.add_argument("--fs", type=float, required=True, help="sampling rate [Hz]")
    p.add_argument("--no-prewarp", action="store_true", help="do not prewarp the band edges")


def _build_cheby2(a: argparse.Namespace) -> Any:
    from inputshaping.iir import cheby2_bandstop

    return cheby2_bandstop(a.order, a.attenuation_db, tuple(a.band), a.fs,
                           prewarp=not a.no_prewarp)


def _robust_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frequency-range", type=float, nargs=2, action="append", required=True,
                   metavar=("LO", "HI"), help="frequency box [Hz]; repeat for several modes")
    p.add_argument("--damping-range", type=float, nargs=2, action="append",
                   metavar=("LO", "HI"), help="damping box (default 0 0); once, or once per "
                   "--frequency-range")
    p.add_argument("--vtol", type=float, default=0.05, help="tolerance, eq. (1) (default 0.05)")
    p.set_defaults(show=_print_robust)


def _print_robust(shaper: AnyShaper) -> None:
    _print_impulses(shaper)
    design = shaper.design
    print(design["message"])
    print(f"named shapers placed for the box (V by eq. 1, vtol {design['vtol']:g}):")
    for c in design["candidates"]:
        verdict = "meets" if c["meets"] else "fails"
        print(f"  {c['name']:<5} {verdict}  duration {c['duration']:.6g} s  "
              f"worst V {c['max_residual']:.4g}")


def _build_robust(a: argparse.Namespace) -> Any:
    from inputshaping.robust import robust

    boxes = [tuple(r) for r in a.frequency_range]
    damping = [tuple(r) for r in a.damping_range or [(0.0, 0.0)]]
    if len(damping) not in {1, len(boxes)}:
        raise check.ParameterError(
            f"give --damping-range once or once per --frequency-range ({len(boxes)}), "
            f"got {len(damping)}")
    result = robust(boxes if len(boxes) > 1 else boxes[0],
                    damping if len(damping) > 1 else damping[0], a.vtol)
    if not result.meets:
        raise check.DesignError(result.message)
    return result.shaper


# designs whose command line is not the registry's: cheby2 takes absolute band edges as the
# crane paper prints them, robust several boxes and a report of the named candidates
_OWN_COMMAND_LINE: dict[str, DesignVerb] = {
    "cheby2": (_cheby2_arguments, _build_cheby2),
    "robust": (_robust_arguments, _build_robust),
}


def design_verbs() -> dict[str, DesignVerb]:
    """The ``design`` verbs: one per registry design (:data:`inputshaping.designs.DESIGNS`)."""
    from inputshaping.designs import DESIGNS

    return {name: _OWN_COMMAND_LINE.get(name) or _registry_verb(d)
            for name, d in DESIGNS.items()}


def _cmd_design(args: argparse.Namespace) -> int:
    shaper = design_verbs()[args.shaper][1](args)
    extra = {"show": args.show} if getattr(args, "show", None) else {}
    emit_shaper(shaper, args, **extra)
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import contextlib
    import io
    import json
    from pathlib import Path

    from inputshaping import reproduce
    from inputshaping._files import output_folder

    out = Path(args.out)
    done = []
    for name in reproduce.selected(args.paper):
        existed = (out / name).exists()
        # each reproduction is built aside and appears in out/<name> only when complete
        with output_folder(out) as staging:
            log = io.StringIO()
            with contextlib.redirect_stdout(log):
                reproduce.run(name, staging)
            files = sorted(str(f.relative_to(staging)) for f in staging.rglob("*")
                           if f.is_file())
        # what the reproduction said, about the folder where its files now are
        cli_out.note(args, log.getvalue().replace(str(staging), str(out)).rstrip("\n") or name)
        done.append({"name": name, "folder": str(out / name), "files": files})
        if not args.json:
            print(f"{'replaced' if existed else 'wrote'} {out / name}: {len(files)} files")
    if args.json:
        print(json.dumps(done, indent=2))
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    import contextlib
    import json

    from inputshaping import web

    if not args.json:
        web.serve(args.host, args.port)
        return 0
    print(json.dumps({"url": f"http://{args.host}:{args.port}/", "host": args.host,
                      "port": args.port}), flush=True)
    with contextlib.redirect_stdout(sys.stderr):  # stdout carries the JSON line only
        web.serve(args.host, args.port)
    return 0


# export: the suffixes -o may have for each --format
_EXPORT_SUFFIXES: dict[str | None, tuple[str, ...]] = {
    "c-header": (".h",), "rrf": (".g", ".gcode", ".txt"), "json": (".json",),
    "klipper": (".cfg", ".txt"), "kalico": (".cfg", ".txt"), "marlin": (".g", ".gcode", ".txt"),
    "prusa": (".g", ".gcode", ".txt")}


def _export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("shaper", help="shaper JSON file")
    p.add_argument("--format", dest="fmt", required=True, choices=tuple(_EXPORT_SUFFIXES),
                   help="c-header (for the C library in c/; needs --fs for an impulse shaper), "
                   "rrf (RepRapFirmware M593 P\"custom\": its H values are the CUMULATIVE "
                   "amplitudes a1, a1+a2, ..., and T the intervals between impulses [s]), json "
                   "(the digital shaper at --fs), or klipper, kalico, marlin, prusa: the lines "
                   "of the closest shaper that firmware runs over the box, with the cost before "
                   "and after on stderr (refused when it cannot reach the box)")
    p.add_argument("--frequency-range", type=float, nargs=2, metavar=("LO", "HI"),
                   help="box of the firmware fit [Hz] (default: the shaper's design box)")
    p.add_argument("--damping-range", type=float, nargs=2, metavar=("LO", "HI"),
                   default=None, help="damping ratios of the box (default: 0.1 to 0.1)")
    p.add_argument("--fs", type=float, help="sampling rate [Hz], to sample an impulse shaper")
    p.add_argument("--name", help="C macro prefix (c-header; default: the shaper's name)")
    p.add_argument("--max-delay", type=int, default=65536,
                   help="longest delay accepted, in samples (default 65536)")
    cli_out.add_json(p, '{"format", "text"} (the exported text in a JSON string)')
    cli_out.add_output(p, cli_out.Output("file", _EXPORT_SUFFIXES, by="fmt", inputs=("shaper",)),
                "write the export here (default: standard output)")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    import json

    from inputshaping import export
    from inputshaping.schema import jsonable as schema_jsonable

    shaper = export.load(args.shaper)  # a shaper file, or a schedule table for c-header
    # a shaper without a rate of its own (an impulse Shaper; a table has no fs at all)
    if args.fmt == "c-header" and args.fs is None and getattr(shaper, "fs", 0) is None:
        raise check.ParameterError(
            "--fs is required to export an impulse shaper as a C header (its times are in "
            "seconds; the header holds sample delays): give --fs RATE in Hz")
    box = None if args.frequency_range is None else (
        tuple(args.frequency_range), tuple(args.damping_range or (0.1, 0.1)))
    fit = None
    if args.fmt in ("klipper", "kalico", "marlin", "prusa") or (
            args.fmt == "rrf" and (box is not None or not export.rrf_as_is(shaper))):
        text, fit = export.firmware_export(shaper, args.fmt, box)
        c = fit.cost
        if not args.json:
            print(f"{args.fmt}: {fit.note}; {c['metric']} {c['before']:.4g} -> {c['after']:.4g}, "
                  f"duration {c['duration_before']:.6g} -> {c['duration_after']:.6g} s, "
                  f"max_accel {c['max_accel_before']:.0f} -> {c['max_accel_after']:.0f} mm/s^2",
                  file=sys.stderr)
    else:
        text = export.export(shaper, args.fmt, args.fs, args.name, max_delay=args.max_delay)
    if args.json:
        extra = {} if fit is None else {"cost": schema_jsonable(dict(fit.cost)),
                                        "note": fit.note}
        print(json.dumps({"format": args.fmt, "text": text, **extra}, indent=2))
    elif not args.out:
        sys.stdout.write(text)
    if args.out:
        cli_out.write_text(args, text)
    return 0


def _schedule_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variable-range", type=float, nargs=2, required=True, metavar=("LO", "HI"),
                   help="range of the scheduling variable")
    curve = p.add_mutually_exclusive_group(required=True)
    curve.add_argument("--pendulum", action="store_true",
                       help="the variable is a rope length [m]: f = sqrt(g / l) / (2 pi)")
    curve.add_argument("--identity", action="store_true", help="the variable is the frequency [Hz]")
    curve.add_argument("--points", help="measured points 'v:f,v:f,...' (f in Hz), interpolated")
    p.add_argument("--gravity", type=float, default=9.81, help="[m/s^2] for --pendulum")
    p.add_argument("--damping-range", type=float, nargs=2, default=(0.0, 0.0),
                   metavar=("LO", "HI"), help="damping ratios (default 0 0)")
    p.add_argument("--vtol", type=float, default=0.05, help="tolerance (default 0.05)")
    p.add_argument("--design", default="robust", help="a registry design: robust, zvd, ei, cv, "
                   "iir_box, ... (cheby2, the old name of iir_box, is deprecated)")
    p.add_argument("--cells", type=int, help="number of cells (or the most allowed)")
    p.add_argument("--max-duration", type=float, help="longest shaper per cell [s]")
    p.add_argument("--frequency-tolerance", type=float, default=0.0,
                   help="relative widening of each cell's frequency box (default 0)")
    p.add_argument("--fs", type=float, help="sampling rate [Hz] (needed for cheby2)")
    cli_out.add_json(p, "the table")
    cli_out.add_output(p, cli_out.Output("file", {None: (".json",)}),
                       "write the table JSON to this file")
    p.set_defaults(func=_cmd_schedule)


def _cmd_schedule(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from inputshaping.schedule import schedule

    if args.pendulum:
        from inputshaping.crane import Crane2D

        g = check.positive("gravity", args.gravity)
        lo = check.positive("variable-range[0] (a rope length)", args.variable_range[0])
        for length in args.variable_range:  # the pendulum's frequency range, as the crane's
            Crane2D(rope_length=length, gravity=g)

        def curve(v: Any) -> Any:
            return np.sqrt(g / np.maximum(v, lo)) / (2 * math.pi)
    elif args.identity:
        def curve(v: Any) -> Any:
            return np.asarray(v, dtype=float)
    else:
        try:
            pairs = [tuple(float(x) for x in item.split(":")) for item in args.points.split(",")]
            curve = np.array(pairs, dtype=float).T
        except ValueError:
            raise check.ParameterError(
                f"--points must be 'v:f,v:f,...' (numbers), got {args.points!r}") from None
        if curve.ndim != 2 or curve.shape[0] != 2:
            raise check.ParameterError("--points must be pairs 'v:f' separated by commas")
    table = schedule(args.variable_range, curve, args.damping_range, args.vtol,
                     design=args.design, cells=args.cells, max_duration=args.max_duration,
                     frequency_tolerance=args.frequency_tolerance, fs=args.fs)
    text = cli_out.dumps(table.to_dict()) + "\n"
    if args.json:
        sys.stdout.write(text)
    else:
        print(table.guarantee)
        print(f"{'cell':>4}  {'low':>10}  {'high':>10}  {'f_lo [Hz]':>10}  {'f_hi [Hz]':>10}  "
              f"{'cost [s]':>9}  {'worst V':>8}")
        for i, c in enumerate(table.cells):
            print(f"{i:>4}  {c.low:>10.5g}  {c.high:>10.5g}  {c.frequency_range[0]:>10.5g}  "
                  f"{c.frequency_range[1]:>10.5g}  {c.cost:>9.4g}  {c.max_residual:>8.4g}")
    if args.out:
        cli_out.write_text(args, text)
    return 0


def _c_path_arguments(p: argparse.ArgumentParser) -> None:
    what = p.add_mutually_exclusive_group()
    what.add_argument("--include", action="store_true",
                      help="the folder of ishape.h, for -I (the default)")
    what.add_argument("--sources", action="store_true",
                      help="the C sources, space-separated, to compile with a program")
    p.add_argument("--json", action="store_true", help="print both as JSON")
    p.set_defaults(func=_cmd_c_path)


def _cmd_c_path(args: argparse.Namespace) -> int:
    import json

    from inputshaping.clib import c_include, c_sources

    if args.json:
        print(json.dumps({"include": c_include(), "sources": c_sources()}))
    elif args.sources:
        print(" ".join(c_sources()))
    else:
        print(c_include())
    return 0


# an example command line per verb, shown in its help; tests/test_cli.py runs each (with the
# shaper files zvd.json and cheb.json at hand) to check the -o rule and --json on every verb
_EXAMPLE_VALUES = {"frequency": "--frequency 4", "damping": "--damping 0.03",
                   "frequency_range": "--frequency-range 3 5",
                   "damping_range": "--damping-range 0 0.05", "vtol": "--vtol 0.1"}
EXAMPLES = {
    "sensitivity": "inputshaping sensitivity zvd.json --diagonal --vtol 0.05 -o zvd.png",
    "export": "inputshaping export zvd.json --format c-header --fs 1000 --name zvd -o zvd.h",
    "crane": "inputshaping crane --rope-length 0.8 --distance 1.2 --shaper zvd.json -o crane",
    "schedule": ("inputshaping schedule --variable-range 0.5 1.5 --pendulum --design zvd "
                 "--cells 2 -o table.json"),
    "serve": "inputshaping serve --port 8765",
    "reproduce": "inputshaping reproduce overview --out out",
    "c-path": "inputshaping c-path --sources",
    "study": STUDY_EXAMPLE,
    "identify": IDENTIFY_EXAMPLE,
    "calibrate": CALIBRATE_EXAMPLE,
}


def design_example(name: str) -> str:
    """The example command line of ``design <name>``."""
    from inputshaping.designs import DESIGNS

    if name == "cheby2":
        args = "--band 0.38 4.2 --attenuation-db 20 --order 4 --fs 100"
    elif name == "robust":
        args = "--frequency-range 3 5"
    elif name == "iir_box":  # undamped: 0.1 s, where a damped box bisects each candidate (0.8 s)
        args = "--frequency-range 3 5 --vtol 0.1"
    elif name == "smoother_for_box":  # a narrow box: the published six are placed on it too
        args = "--frequency-range 4 4.4 --damping-range 0.05 0.05"
    else:
        args = " ".join(v for k, v in _EXAMPLE_VALUES.items() if k in DESIGNS[name].uses)
    return f"inputshaping design {name} {args} -o {name}.json"


def _verb(verbs: Any, name: str, text: str, example: str,
          arguments: Callable[[argparse.ArgumentParser], None], *, chosen: str | None) -> None:
    """Add the verb `name`; its arguments only when it is `chosen` (or `chosen` is None: all).

    The other verbs get a bare parser, enough for the list in ``--help`` and for "invalid
    choice; did you mean": building every verb's arguments costs more than the rest of a
    ``--help`` (issue 21).
    """
    if chosen is not None and chosen != name:
        verbs.add_parser(name, help=text)
        return
    arguments(verbs.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".",
                               epilog=f"example: {example}"))


def _chosen(argv: Sequence[str] | None, depth: int) -> str | None:
    """The `depth`-th word of the command line that is not an option ("" when there is none).

    The top level and ``design`` take no option with a value, so the first word is the verb and
    the second the design. None (build everything) when there is no command line.
    """
    if argv is None:
        return None
    words = [a for a in argv if not a.startswith("-")]
    return words[depth] if len(words) > depth else ""


def _design_arguments(design: argparse.ArgumentParser, chosen: str | None) -> None:
    from inputshaping.designs import DESIGNS

    kinds = design.add_subparsers(dest="shaper", required=True, parser_class=_Parser,
                                  metavar="DESIGN")
    for name, (add_arguments, _) in design_verbs().items():
        def arguments(p: argparse.ArgumentParser, add: Any = add_arguments) -> None:
            add(p)
            cli_out.add_json(p, "the shaper (the shaper file's schema)")
            cli_out.add_output(p, cli_out.Output("file", {None: (".json",)}),
                               "write the shaper JSON to this file")

        _verb(kinds, name, f"design the {DESIGNS[name].label} shaper", design_example(name),
              arguments, chosen=chosen)
    design.set_defaults(func=_cmd_design)


def _sensitivity_arguments(sens: argparse.ArgumentParser) -> None:
    sens.add_argument("shaper", help="shaper JSON file")
    sens.add_argument("--frequency", type=float, help="nominal frequency [Hz] (default: design)")
    sens.add_argument("--damping", type=float, help="nominal damping (default: design)")
    sens.add_argument("--vtol", type=float, default=0.05,
                      help="tolerance (default 0.05); when V exceeds it at the nominal point "
                      "there is no band: the output says so and which vtol gives one (exit 0)")
    sens.add_argument("--frequency-range", type=float, nargs=2, metavar=("LO", "HI"),
                      help="the box's frequencies [Hz] for its worst V (default f_n +-20 %%)")
    sens.add_argument("--damping-range", type=float, nargs=2, metavar=("LO", "HI"),
                      help="the box's dampings (default z_n +-0.02)")
    group = sens.add_mutually_exclusive_group()
    group.add_argument("--diagonal", action="store_true", help="frequency and damping together")
    group.add_argument("--surface", action="store_true", help="frequency x damping surface")
    cli_out.add_json(p=sens, what="the metrics")
    cli_out.add_output(sens, cli_out.Output("file", {None: (".png",)}, inputs=("shaper",)),
                "write the plot here")
    sens.set_defaults(func=cmd_sensitivity)


def _serve_arguments(srv: argparse.ArgumentParser) -> None:
    srv.add_argument("--port", type=int, default=8765, help="TCP port (default 8765)")
    srv.add_argument("--host", default="127.0.0.1",
                     help="interface to bind (default 127.0.0.1: this machine only)")
    cli_out.add_json(srv, "the address (one line; the server's log goes to stderr)")
    srv.set_defaults(func=_cmd_serve)


def _reproduce_arguments(rep: argparse.ArgumentParser) -> None:
    from inputshaping import reproduce

    rep.add_argument("paper", choices=[*reproduce.PAPERS, "all"], metavar="PAPER",
                     help=f"which reproduction: {', '.join(reproduce.PAPERS)}, or all")
    cli_out.add_json(rep, "the folders and files written")
    rep.add_argument("-o", "--out", default="out",
                     help="output folder (default out); each reproduction appears in "
                     "OUT/<name> only when complete, replacing files of the same names")
    rep.set_defaults(func=_cmd_reproduce, output=cli_out.Output("folder", {}))


# the verbs after `design`: name -> (help, example, the function adding its arguments)
_VERBS: dict[str, tuple[str, str, Callable[[argparse.ArgumentParser], None]]] = {
    "sensitivity": ("sensitivity plot and robustness metrics of a shaper",
                    EXAMPLES["sensitivity"], _sensitivity_arguments),
    "serve": ("start the shaper designer in the browser", EXAMPLES["serve"], _serve_arguments),
    "export": ("export a shaper for firmware", EXAMPLES["export"], _export_arguments),
    "crane": ("simulate one crane move", EXAMPLES["crane"], crane_arguments),
    "schedule": ("a table of shapers over a variable", EXAMPLES["schedule"],
                 _schedule_arguments),
    "study": ("a Monte Carlo study from a JSON file", EXAMPLES["study"], study_arguments),
    "identify": ("modes with intervals from measurements", EXAMPLES["identify"],
                 identify_arguments),
    "calibrate": ("rank shapers for a measured spectrum", EXAMPLES["calibrate"],
                  calibrate_arguments),
    **printer_verbs(),
    "c-path": ("where the ishape C library's header and sources are installed",
               EXAMPLES["c-path"], _c_path_arguments),
    "reproduce": ("reproduce a paper's figures and claims", EXAMPLES["reproduce"],
                  _reproduce_arguments),
}


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``inputshaping`` command.

    With `argv`, only the verb (and design) it names gets its arguments, so ``--help`` and
    ``design zv`` start fast; without, every verb has them.
    """
    parser = _Parser(prog="inputshaping", description="Design, check and deploy input shapers.",
                     epilog="Exit status: 0 ok, 2 user error (one line on stderr, nothing "
                     "written), 1 internal failure.")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    verbs = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser,
                                  metavar="VERB")
    chosen = _chosen(argv, 0)
    if chosen is None or chosen == "design":
        design = verbs.add_parser("design", help="design a shaper",
                                  epilog=f"example: {design_example('ei')}")
        _design_arguments(design, _chosen(argv, 1))
    else:
        verbs.add_parser("design", help="design a shaper")
    for name, (text, example, arguments) in _VERBS.items():
        _verb(verbs, name, text, example, arguments, chosen=chosen)
    return parser




def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 2 user error, 1 internal).

    Numerical warnings (numpy's overflow, invalid value, ...) are one line on stderr in all.
    """
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            return _main(argv)
        finally:
            _print_warnings(caught)


def _print_warnings(caught: list[Any]) -> None:
    numerical = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    if numerical:
        more = len(set(numerical)) - 1
        print(f"inputshaping: warning: numerical: {numerical[0]}"
              + (f" (and {more} other kind{'s' * (more > 1)})" if more else ""), file=sys.stderr)
    for w in caught:
        if not issubclass(w.category, RuntimeWarning):
            print(f"inputshaping: warning: {w.category.__name__}: {w.message}", file=sys.stderr)


def _main(argv: Sequence[str] | None) -> int:
    try:
        words = sys.argv[1:] if argv is None else argv
        args = build_parser(words).parse_args(words)
        if getattr(args, "out", None) and getattr(args, "output", None):
            args.output.check(args)
        return int(args.func(args))
    except (UsageError, check.ParameterError, check.DesignError) as exc:
        print(f"inputshaping: error: {exc}" if not isinstance(exc, UsageError) else str(exc),
              file=sys.stderr)
    except BrokenPipeError:  # `inputshaping ... | head`: the reader left; nothing to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the interpreter's final flush stays quiet
        return 0
    except OSError as exc:  # reading or writing: a missing file, a full or read-only disk
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"inputshaping: error: {where}{exc.strerror or exc}", file=sys.stderr)
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except KeyboardInterrupt:
        return 130
    return 2


if __name__ == "__main__":
    sys.exit(main())
