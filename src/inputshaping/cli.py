"""The ``inputshaping`` command.

Verbs: ``design`` (one per design of :mod:`inputshaping.designs`: zv, zvd, zvdd, ei, cv,
robust, cheby2, iir, iir_box), ``sensitivity``, ``crane``, ``export``, ``schedule``, ``serve``,
``reproduce``. Every verb takes ``--json`` (machine-readable output on stdout; notes such as
"wrote FILE" then go to stderr). One rule for outputs (:mod:`inputshaping._files`): a verb
writes only where ``-o/--out`` says, creates missing folders, replaces an existing file
atomically (and says "replaced"), refuses a read-only file, an input as output and a suffix
that does not name the format it writes; a folder of outputs appears only when complete.

One error path: exit status 0 on success; 2 for a user error -- a bad argument, a malformed
input file, any ``OSError`` on input or output (read-only folder, full disk) -- printed as one
line on stderr with nothing written; 1 for an internal failure (a bug: a traceback).
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from inputshaping import _validation as check
from inputshaping.designs import CONTEXT_FIELDS, DESIGNS, Context, Design, params

if TYPE_CHECKING:  # the modules behind a verb are imported when it runs: --help starts fast
    from inputshaping.protocol import AnyShaper, FilterLike, ImpulseLike


class UsageError(Exception):
    """A bad command line; printed as one line, exit status 2."""


_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        match = _INVALID_CHOICE.search(message)
        if match:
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


@dataclass(frozen=True)
class Output:
    """What a verb's ``-o/--out`` names: a file of the given suffixes, or a folder.

    ``suffixes`` maps the value of the argument ``by`` (``export --format``) to the suffixes of
    that format, or holds one tuple under ``None`` for every run of the verb. ``inputs`` names
    the arguments holding files the verb reads (an output may not replace them).
    """

    kind: str
    suffixes: dict[str | None, tuple[str, ...]]
    by: str | None = None
    inputs: tuple[str, ...] = ()

    def allowed(self, args: argparse.Namespace) -> tuple[str, ...]:
        """The suffixes -o may have in this run."""
        return self.suffixes.get(getattr(args, self.by) if self.by else None, ())

    def check(self, args: argparse.Namespace) -> None:
        """Refuse a bad -o before any work is done (the rule of ``inputshaping._files``)."""
        from inputshaping import _files

        if self.kind == "folder":
            _files.output_folder_path(args.out)
            return
        sources = [getattr(args, a) for a in self.inputs if getattr(args, a, None)]
        _files.output_path(args.out, suffixes=self.allowed(args), inputs=sources)


def _add_output(p: argparse.ArgumentParser, output: Output, what: str) -> None:
    if output.kind == "folder":
        rule = ("missing folders are created; files of the same names in an existing folder are "
                "replaced; the folder's content appears only when complete")
    else:
        formats = sorted({x for v in output.suffixes.values() for x in v})
        rule = (f"suffix {', '.join(formats)}; missing folders are created, an existing file is "
                "replaced, never an input")
    p.add_argument("-o", "--out", help=f"{what} ({rule})")
    p.set_defaults(output=output)


def _add_json(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--json", action="store_true", help=f"print {what} as JSON on stdout")


def _note(args: argparse.Namespace, text: str) -> None:
    """A note for a person ("wrote x"): stdout, or stderr when stdout carries JSON."""
    print(text, file=sys.stderr if getattr(args, "json", False) else sys.stdout)


def _written(args: argparse.Namespace, write: Callable[[], Any]) -> None:
    """Call ``write()`` (which writes -o's file or folder) and say what was done."""
    existed = Path(args.out).exists()
    write()
    _note(args, f"{'replaced' if existed else 'wrote'} {args.out}")


def _write(args: argparse.Namespace, writer: Callable[[Path], None]) -> None:
    """Write -o's file by the output rule (``writer(tmp)`` writes it all), and say so."""
    from inputshaping._files import write_with

    _written(args, lambda: write_with(
        args.out, writer, suffixes=args.output.allowed(args),
        inputs=[getattr(args, a) for a in args.output.inputs if getattr(args, a, None)]))


def _write_text(args: argparse.Namespace, text: str) -> None:
    _write(args, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _load(path: str) -> Any:
    from inputshaping import schema

    return schema.load(path)


def _dumps(value: Any) -> str:
    from inputshaping import schema

    return json.dumps(schema.jsonable(value), indent=2, allow_nan=False)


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


def emit_shaper(shaper: AnyShaper, args: argparse.Namespace,
                show: Callable[[Any], None] | None = None) -> None:
    """Print a designed shaper (table, or JSON with --json) and write it with -o."""
    from inputshaping import schema
    from inputshaping.protocol import is_filter

    text = schema.to_json(shaper)
    if args.json:
        print(text)
    else:
        (show or (_print_sos if is_filter(shaper) else _print_impulses))(shaper)
    if args.out:
        _write_text(args, text + "\n")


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
            else:
                p.add_argument(flag, dest=q.name, type=int if q.type == "int" else float,
                               default=q.default, help=f"{q.label} (default {q.default:g}; "
                               f"range {q.low:g} to {q.high:g})")

    def build(a: argparse.Namespace) -> AnyShaper:
        ctx = Context(**{name: tuple(getattr(a, name)) if name.endswith("_range")
                         else getattr(a, name) for name in design.uses})
        return design.build(ctx, params(design, {q.name: getattr(a, q.name)
                                                 for q in design.params}))

    return add_arguments, build


def _cheby2_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--band", type=float, nargs=2, required=True, metavar=("LO", "HI"),
                   help="stop-band edges [Hz]")
    p.add_argument("--attenuation", type=float, required=True, help="stop-band attenuation [dB]")
    p.add_argument("--order", type=int, required=True, help="band-stop order (even)")
    p.add_argument("--fs", type=float, required=True, help="sampling rate [Hz]")
    p.add_argument("--no-prewarp", action="store_true", help="do not prewarp the band edges")


def _build_cheby2(a: argparse.Namespace) -> Any:
    from inputshaping.iir import cheby2_bandstop

    return cheby2_bandstop(a.order, a.attenuation, tuple(a.band), a.fs,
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
    return {name: _OWN_COMMAND_LINE.get(name) or _registry_verb(d)
            for name, d in DESIGNS.items()}


def _cmd_design(args: argparse.Namespace) -> int:
    shaper = design_verbs()[args.shaper][1](args)
    extra = {"show": args.show} if getattr(args, "show", None) else {}
    emit_shaper(shaper, args, **extra)
    return 0


def _band_text(band: dict[str, Any], along: str, vtol: float) -> str:
    if band["empty"]:
        return (f"  along {along + ':':<10} no band: V at the nominal point is "
                f"{band['floor']:.4g} > vtol {vtol:g} (the shaper's floor there); a vtol of "
                f"{band['vtol_for_band']:.4g} or more gives one")
    return (f"  along {along + ':':<10} {band['low']:.4g} .. {band['high']:.4g} Hz "
            f"(width {band['relative_width']:.4g} of f_n)")


def _band(shaper: AnyShaper, fn: float, zn: float, vtol: float, along: str) -> dict[str, Any]:
    """robust_band as JSON, with why there is none and what vtol would give one."""
    import math

    from inputshaping import sensitivity as sens

    band = dict(sens.robust_band(shaper, fn, zn, vtol, along=along).__dict__)
    band["empty"] = math.isnan(band["low"])
    if band["empty"]:
        floor = float(sens.residual_vibration(shaper, fn, zn))
        band.update(floor=floor, vtol_for_band=floor * (1 + 1e-6))
    return band


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    import numpy as np

    from inputshaping import sensitivity as sens
    from inputshaping.protocol import is_impulse

    shaper = _load(args.shaper)
    if not getattr(shaper, "is_stable", True):
        raise check.DesignError(
            f"{args.shaper}: the filter is unstable (largest pole radius "
            f"{shaper.max_pole_radius:.6g}), so it has no residual vibration to plot")
    design = dict(shaper.design)
    fn = design.get("frequency") if args.frequency is None else args.frequency
    if fn is None:
        raise check.ParameterError("the shaper file has no design frequency: give --frequency")
    fn = check.frequency(fn)
    zn = check.damping(design.get("damping", 0.0) if args.damping is None else args.damping)
    vtol = check.fraction("vtol", args.vtol)
    kind = "surface" if args.surface else "diagonal" if args.diagonal else "frequency"
    metrics = {
        "shaper": shaper.name, "frequency": fn, "damping": zn, "vtol": vtol,
        "duration": shaper.duration if is_impulse(shaper) else None,
        "band_frequency": _band(shaper, fn, zn, vtol, "frequency"),
        "band_diagonal": _band(shaper, fn, zn, vtol, "diagonal"),
        "robust_area": sens.robust_area(shaper, (0.0, 2 * fn), (0.0, min(2 * zn, 0.99)), vtol),
    }
    if args.json:
        print(_dumps(metrics))
    else:
        print(f"{shaper.name}: V <= {vtol:g}")
        print(_band_text(metrics["band_frequency"], "frequency", vtol))
        print(_band_text(metrics["band_diagonal"], "diagonal", vtol))
        print(f"  robust area over [0, 2 f_n] x [0, 2 z_n]: {metrics['robust_area']:.4f}")
    if args.out:
        from inputshaping import plot

        if kind == "surface":
            result = sens.sensitivity_surface(shaper, np.linspace(0, 2 * fn, 201),
                                              np.linspace(0, max(2 * zn, 0.1), 101))
        elif kind == "diagonal":
            result = sens.diagonal_curve(shaper, fn, zn, np.linspace(0, 2, 801))
        else:
            result = sens.sensitivity_curve(shaper, np.linspace(0, 2 * fn, 801), zn)
        _written(args, lambda: plot.save_figure(
            lambda ax: result.plot(ax=ax, **({} if kind == "surface" else {"vtol": vtol})),
            args.out, projection="3d" if kind == "surface" else None))
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import contextlib
    import io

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
        _note(args, log.getvalue().replace(str(staging), str(out)).rstrip("\n") or name)
        done.append({"name": name, "folder": str(out / name), "files": files})
        if not args.json:
            print(f"{'replaced' if existed else 'wrote'} {out / name}: {len(files)} files")
    if args.json:
        print(json.dumps(done, indent=2))
    return 0


def _crane_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rope-length", type=float, required=True, help="rope length [m]")
    p.add_argument("--distance", type=float, required=True, help="move length [m]")
    p.add_argument("--axis", choices=("x", "y", "xy"), default="x",
                   help="move along X, Y or both at once (default x)")
    p.add_argument("--shaper", help="shaper JSON file to shape the command with")
    p.add_argument("--hoist", type=float, nargs=2, metavar=("L0", "L1"),
                   help="the rope goes from L0 to L1 [m] during the move")
    p.add_argument("--max-velocity", type=float, default=0.4, help="[m/s] (default 0.4)")
    p.add_argument("--max-acceleration", type=float, default=0.5,
                   help="[m/s^2] (default 0.5)")
    p.add_argument("--fs", type=float, help="sampling rate [Hz] (default: the shaper's, or 100)")
    p.add_argument("--model", choices=("nonlinear", "linear"), default="nonlinear",
                   help="the pendulum's equations: nonlinear (large swings) or linearized "
                   "(default nonlinear)")
    p.add_argument("--drive", choices=("kinematic", "force"), default="kinematic",
                   help="kinematic: the trolley follows the commanded velocity exactly; force: "
                   "a motor force drives the trolley, which the payload pulls back "
                   "(default kinematic)")
    _add_json(p, "the metrics (the keys name their units)")
    _add_output(p, Output("folder", {}), "output folder for the plots and metrics.json")
    p.set_defaults(func=_cmd_crane)


# the crane's metrics as the command line reports them: (key with its unit, attribute, scale);
# swings in degrees in the text and the JSON alike
_CRANE_METRICS = (
    ("max_swing_x_deg", "max_swing_x", "deg"), ("max_swing_y_deg", "max_swing_y", "deg"),
    ("residual_swing_x_deg", "residual_swing_x", "deg"),
    ("residual_swing_y_deg", "residual_swing_y", "deg"),
    ("payload_overshoot_m", "payload_overshoot", ""), ("command_end_s", "command_end", ""),
    ("finish_time_s", "finish_time", ""), ("settle_time_s", "settle_time", ""),
    ("settle_tolerance_m", "settle_tolerance", ""),
)


def _crane_metrics(r: Any) -> dict[str, Any]:
    """A crane run's metrics with units in the keys (``settle_time_s`` None: never settled)."""
    import math

    out: dict[str, Any] = {}
    for key, attr, scale in _CRANE_METRICS:
        x = float(getattr(r, attr))
        x = math.degrees(x) if scale == "deg" else x
        out[key] = x if math.isfinite(x) else None
    out.update(model=r.model, drive=r.drive, target_m=list(r.target))
    return out


def _crane_line(name: str, m: dict[str, Any]) -> str:
    settles = ("never settles within the simulated time" if m["settle_time_s"] is None
               else f"payload settles {m['settle_time_s']:.2f} s")
    return (f"  {name:>8}: max swing {m['max_swing_x_deg']:.3f} / {m['max_swing_y_deg']:.3f} "
            f"deg, residual swing {m['residual_swing_x_deg']:.3f} / "
            f"{m['residual_swing_y_deg']:.3f} deg (x / y), command ends "
            f"{m['command_end_s']:.2f} s, {settles}")


def _cmd_crane(args: argparse.Namespace) -> int:
    import numpy as np

    from inputshaping import commands, plot
    from inputshaping.crane import Crane2D, Hoist, simulate_crane, swing_tail

    crane = Crane2D(rope_length=args.rope_length)
    shaper = _load(args.shaper) if args.shaper else None
    fs = check.positive("fs", args.fs or getattr(shaper, "fs", None) or 100.0)
    v = commands.trapezoidal_velocity(args.distance, args.max_velocity,
                                      args.max_acceleration, fs)
    rope = Hoist(*args.hoist, 0.0, (v.size - 1) / fs) if args.hoist else None
    move = None
    by_run = {"unshaped": v}
    if shaper is not None:
        move = commands.shape_velocity(v, shaper, fs)
        by_run["shaped"] = move.velocity
    longest = max(args.hoist) if args.hoist else crane.rope_length
    duration = max(c.size for c in by_run.values()) / fs + swing_tail(longest, crane.gravity)
    runs: dict[str, Any] = {
        name: simulate_crane(crane, cmd if "x" in args.axis else np.zeros_like(cmd),
                             cmd if "y" in args.axis else None, fs, model=args.model,
                             drive=args.drive, rope=rope, duration=duration)
        for name, cmd in by_run.items()}
    report: dict[str, Any] = {name: _crane_metrics(r) for name, r in runs.items()}
    if move is not None:
        report["move"] = {"shaper": move.shaper_name, "distance_m": move.distance,
                          "shaped_distance_m": move.shaped_distance, "dc_gain": move.dc_gain,
                          "relative_error": move.relative_error,
                          "distance_ok": move.distance_ok, "added_time_s": move.added_time}
    text = _dumps(report)
    if args.json:
        print(text)
    else:
        print(f"crane: rope {args.rope_length:g} m (f = {crane.natural_frequency:.4g} Hz), "
              f"{args.distance:g} m along {args.axis}, {args.model} model, {args.drive} drive, "
              f"v_max {args.max_velocity:g} m/s, a_max {args.max_acceleration:g} m/s^2")
        if move is not None:
            print(f"  shaped with {move.shaper_name or args.shaper}: moves "
                  f"{move.shaped_distance:.9g} m (relative error {move.relative_error:.2e}"
                  f"{'' if move.distance_ok else ', DISTANCE NOT KEPT'})")
        for name in runs:
            print(_crane_line(name, report[name]))
    if args.out is None:
        return 0

    def write_folder() -> None:
        from inputshaping._files import output_folder, write_text

        with output_folder(args.out) as folder:
            write_text(folder / "metrics.json", text + "\n")
            for kind in ("swing", "position", "path"):
                def draw(ax: Any, kind: str = kind) -> None:
                    for name, r in runs.items():
                        r.plot(ax=ax, kind=kind, label=name)

                plot.save_figure(draw, folder / f"{kind}.png", legend=True)
            plot.save_figure(lambda ax: move.plot(ax=ax) if move else ax.plot(
                np.arange(v.size) / fs, v, label="command"), folder / "command.png",
                legend=True)

    _written(args, write_folder)
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    import contextlib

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
    "c-header": (".h",), "rrf": (".g", ".gcode", ".txt"), "json": (".json",)}


def _export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("shaper", help="shaper JSON file")
    p.add_argument("--format", dest="fmt", required=True, choices=tuple(_EXPORT_SUFFIXES),
                   help="c-header (for the C library in c/; needs --fs for an impulse shaper), "
                   "rrf (RepRapFirmware M593 P\"custom\": its H values are the CUMULATIVE "
                   "amplitudes a1, a1+a2, ..., and T the intervals between impulses [s]) or json "
                   "(the digital shaper at --fs)")
    p.add_argument("--fs", type=float, help="sampling rate [Hz], to sample an impulse shaper")
    p.add_argument("--name", help="C macro prefix (c-header; default: the shaper's name)")
    p.add_argument("--max-delay", type=int, default=65536,
                   help="longest delay accepted, in samples (default 65536)")
    _add_json(p, '{"format", "text"} (the exported text in a JSON string)')
    _add_output(p, Output("file", _EXPORT_SUFFIXES, by="fmt", inputs=("shaper",)),
                "write the export here (default: standard output)")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from inputshaping import export
    from inputshaping.protocol import is_impulse

    shaper = _load(args.shaper)
    if args.fmt == "c-header" and args.fs is None and is_impulse(shaper) \
            and shaper.kind == "impulse":
        raise check.ParameterError(
            "--fs is required to export an impulse shaper as a C header (its times are in "
            "seconds; the header holds sample delays): give --fs RATE in Hz")
    text = export.export(shaper, args.fmt, args.fs, args.name, max_delay=args.max_delay)
    if args.json:
        print(json.dumps({"format": args.fmt, "text": text}, indent=2))
    elif not args.out:
        sys.stdout.write(text)
    if args.out:
        _write_text(args, text)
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
    p.add_argument("--design", default="robust", help="robust, zvd, ei, cv or cheby2")
    p.add_argument("--cells", type=int, help="number of cells (or the most allowed)")
    p.add_argument("--max-duration", type=float, help="longest shaper per cell [s]")
    p.add_argument("--frequency-tolerance", type=float, default=0.0,
                   help="relative widening of each cell's frequency box (default 0)")
    p.add_argument("--fs", type=float, help="sampling rate [Hz] (needed for cheby2)")
    _add_json(p, "the table")
    _add_output(p, Output("file", {None: (".json",)}), "write the table JSON to this file")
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
    text = _dumps(table.to_dict()) + "\n"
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
        _write_text(args, text)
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
}


def design_example(name: str) -> str:
    """The example command line of ``design <name>``."""
    if name == "cheby2":
        args = "--band 0.38 4.2 --attenuation 20 --order 4 --fs 100"
    elif name == "robust":
        args = "--frequency-range 3 5"
    else:
        args = " ".join(v for k, v in _EXAMPLE_VALUES.items() if k in DESIGNS[name].uses)
    return f"inputshaping design {name} {args} -o {name}.json"


def _verb(verbs: Any, name: str, text: str, example: str) -> argparse.ArgumentParser:
    return verbs.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".",
                            epilog=f"example: {example}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``inputshaping`` command."""
    parser = _Parser(prog="inputshaping", description="Design, check and deploy input shapers.",
                     epilog="Exit status: 0 ok, 2 user error (one line on stderr, nothing "
                     "written), 1 internal failure.")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    verbs = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser,
                                  metavar="VERB")

    design = verbs.add_parser("design", help="design a shaper",
                              epilog=f"example: {design_example('ei')}")
    kinds = design.add_subparsers(dest="shaper", required=True, parser_class=_Parser,
                                  metavar="DESIGN")
    for name, (add_arguments, _) in design_verbs().items():
        p = _verb(kinds, name, f"design the {DESIGNS[name].label} shaper",
                  design_example(name))
        add_arguments(p)
        _add_json(p, "the shaper (the shaper file's schema)")
        _add_output(p, Output("file", {None: (".json",)}), "write the shaper JSON to this file")
    design.set_defaults(func=_cmd_design)

    sens = _verb(verbs, "sensitivity", "sensitivity plot and robustness metrics of a shaper",
                 EXAMPLES["sensitivity"])
    sens.add_argument("shaper", help="shaper JSON file")
    sens.add_argument("--frequency", type=float, help="nominal frequency [Hz] (default: design)")
    sens.add_argument("--damping", type=float, help="nominal damping (default: design)")
    sens.add_argument("--vtol", type=float, default=0.05,
                      help="tolerance (default 0.05); when V exceeds it at the nominal point "
                      "there is no band: the output says so and which vtol gives one (exit 0)")
    group = sens.add_mutually_exclusive_group()
    group.add_argument("--diagonal", action="store_true", help="frequency and damping together")
    group.add_argument("--surface", action="store_true", help="frequency x damping surface")
    _add_json(p=sens, what="the metrics")
    _add_output(sens, Output("file", {None: (".png",)}, inputs=("shaper",)),
                "write the plot here")
    sens.set_defaults(func=_cmd_sensitivity)

    srv = _verb(verbs, "serve", "start the shaper designer in the browser", EXAMPLES["serve"])
    srv.add_argument("--port", type=int, default=8765, help="TCP port (default 8765)")
    srv.add_argument("--host", default="127.0.0.1",
                     help="interface to bind (default 127.0.0.1: this machine only)")
    _add_json(srv, "the address (one line; the server's log goes to stderr)")
    srv.set_defaults(func=_cmd_serve)

    _export_arguments(_verb(verbs, "export", "export a shaper for firmware", EXAMPLES["export"]))
    _crane_arguments(_verb(verbs, "crane", "simulate one crane move", EXAMPLES["crane"]))
    _schedule_arguments(_verb(verbs, "schedule", "a table of shapers over a variable",
                              EXAMPLES["schedule"]))

    from inputshaping import reproduce

    rep = _verb(verbs, "reproduce", "reproduce a paper's figures and claims",
                EXAMPLES["reproduce"])
    rep.add_argument("paper", choices=[*reproduce.PAPERS, "all"], metavar="PAPER",
                     help=f"which reproduction: {', '.join(reproduce.PAPERS)}, or all")
    _add_json(rep, "the folders and files written")
    rep.add_argument("-o", "--out", default="out",
                     help="output folder (default out); each reproduction appears in "
                     "OUT/<name> only when complete, replacing files of the same names")
    rep.set_defaults(func=_cmd_reproduce, output=Output("folder", {}))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 2 user error, 1 internal)."""
    try:
        args = build_parser().parse_args(argv)
        if getattr(args, "out", None) and getattr(args, "output", None):
            args.output.check(args)
        return int(args.func(args))
    except (UsageError, check.ParameterError, check.DesignError) as exc:
        print(f"inputshaping: error: {exc}" if not isinstance(exc, UsageError) else str(exc),
              file=sys.stderr)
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
