"""The ``inputshaping`` command.

Verbs: ``design`` (zv, zvd, zvdd, ei, cv, robust, cheby2), ``sensitivity``, ``crane``,
``export``, ``serve``, ``reproduce``. Exit status 0 on success, 2 for a user error (one line on
stderr, no traceback, no partial file), 1 for an internal failure.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from inputshaping import _validation as check
from inputshaping import schema


class UsageError(Exception):
    """A bad command line; printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def _print_impulses(shaper: Any) -> None:
    print(f"{shaper.name or 'shaper'}: {shaper.n_impulses} impulses, "
          f"duration {shaper.duration:.6g} s")
    print(f"{'i':>3}  {'time [s]':>14}  {'amplitude':>12}")
    for i, (t, a) in enumerate(zip(shaper.times, shaper.amplitudes, strict=True)):
        print(f"{i:>3}  {t:>14.8f}  {a:>12.8f}")


def _print_sos(shaper: Any) -> None:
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


def emit_shaper(shaper: Any, args: argparse.Namespace,
                show: Callable[[Any], None] | None = None) -> None:
    """Print a designed shaper (table, or JSON with --json) and write it with -o."""
    if args.out:
        schema.save(shaper, args.out)
    if args.json:
        print(schema.to_json(shaper))
    else:
        (show or (_print_sos if hasattr(shaper, "sos") else _print_impulses))(shaper)
        if args.out:
            print(f"wrote {args.out}")


# design verbs: name -> (add_arguments, build_shaper)
DesignVerb = tuple[Callable[[argparse.ArgumentParser], None],
                   Callable[[argparse.Namespace], Any]]


def _mode_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frequency", type=float, required=True, help="natural frequency [Hz]")
    p.add_argument("--damping", type=float, default=0.0, help="damping ratio (default 0)")


def _ei_arguments(p: argparse.ArgumentParser) -> None:
    _mode_arguments(p)
    p.add_argument("--vtol", type=float, default=0.05, help="hump height (default 0.05)")
    p.add_argument("--humps", type=int, default=1, help="1, 2 or 3 (default 1)")


def _zv_family(n: int) -> DesignVerb:
    def build(a: argparse.Namespace) -> Any:
        from inputshaping.impulse import zv_n

        return zv_n(a.frequency, a.damping, n)

    return _mode_arguments, build


def _build_ei(a: argparse.Namespace) -> Any:
    from inputshaping.impulse import ei

    return ei(a.frequency, a.damping, a.vtol, a.humps)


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


def _cv_arguments(p: argparse.ArgumentParser) -> None:
    _mode_arguments(p)
    p.add_argument("--vtol", type=float, default=0.05, help="hump height (default 0.05)")
    p.add_argument("--humps", type=int, default=1, help="1 to 4 (default 1)")
    p.add_argument("--along", choices=("diagonal", "frequency"), default="diagonal",
                   help="measure the humps along the diagonal (default) or along frequency")


def _build_cv(a: argparse.Namespace) -> Any:
    from inputshaping.robust import cv

    return cv(a.frequency, a.damping, a.humps, a.vtol, a.along)


def _robust_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frequency-range", type=float, nargs=2, action="append", required=True,
                   metavar=("LO", "HI"), help="frequency box [Hz]; repeat for several modes")
    p.add_argument("--damping-range", type=float, nargs=2, action="append",
                   metavar=("LO", "HI"), help="damping box (default 0 0); once, or once per "
                   "--frequency-range")
    p.add_argument("--vtol", type=float, default=0.05, help="tolerance, eq. (1) (default 0.05)")
    p.set_defaults(show=_print_robust)


def _print_robust(shaper: Any) -> None:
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


DESIGN_VERBS: dict[str, DesignVerb] = {
    "zv": _zv_family(1),
    "zvd": _zv_family(2),
    "zvdd": _zv_family(3),
    "ei": (_ei_arguments, _build_ei),
    "cv": (_cv_arguments, _build_cv),
    "robust": (_robust_arguments, _build_robust),
    "cheby2": (_cheby2_arguments, _build_cheby2),
}


def _cmd_design(args: argparse.Namespace) -> int:
    shaper = DESIGN_VERBS[args.shaper][1](args)
    extra = {"show": args.show} if getattr(args, "show", None) else {}
    emit_shaper(shaper, args, **extra)
    return 0


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    import numpy as np

    from inputshaping import sensitivity as sens

    if args.out:
        from inputshaping._files import output_path

        output_path(args.out)
    shaper = schema.load(args.shaper)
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
        "duration": shaper.duration if hasattr(shaper, "times") else None,
        "band_frequency": sens.robust_band(shaper, fn, zn, vtol).__dict__,
        "band_diagonal": sens.robust_band(shaper, fn, zn, vtol, along="diagonal").__dict__,
        "robust_area": sens.robust_area(shaper, (0.0, 2 * fn), (0.0, min(2 * zn, 0.99)), vtol),
    }
    if args.out:
        from inputshaping import plot

        if kind == "surface":
            result = sens.sensitivity_surface(shaper, np.linspace(0, 2 * fn, 201),
                                              np.linspace(0, max(2 * zn, 0.1), 101))
        elif kind == "diagonal":
            result = sens.diagonal_curve(shaper, fn, zn, np.linspace(0, 2, 801))
        else:
            result = sens.sensitivity_curve(shaper, np.linspace(0, 2 * fn, 801), zn)
        plot.save_figure(lambda ax: result.plot(ax=ax, **({} if kind == "surface"
                                                          else {"vtol": vtol})),
                         args.out, projection="3d" if kind == "surface" else None)
    if args.json:
        print(json.dumps(schema._jsonable(metrics), indent=2))
    else:
        bf, bd = metrics["band_frequency"], metrics["band_diagonal"]
        print(f"{shaper.name}: V <= {vtol:g}")
        print(f"  along frequency: {bf['low']:.4g} .. {bf['high']:.4g} Hz "
              f"(width {bf['relative_width']:.4g} of f_n)")
        print(f"  along diagonal:  {bd['low']:.4g} .. {bd['high']:.4g} Hz "
              f"(width {bd['relative_width']:.4g} of f_n)")
        print(f"  robust area over [0, 2 f_n] x [0, 2 z_n]: {metrics['robust_area']:.4f}")
        if args.out:
            print(f"wrote {args.out}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from inputshaping import reproduce

    out = Path(args.out)
    if not out.parent.is_dir():
        raise check.ParameterError(f"output folder does not exist: {out.parent}")
    out.mkdir(exist_ok=True)
    for name in reproduce.selected(args.paper):
        reproduce.run(name, out)
    return 0


def _crane_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rope-length", type=float, required=True,
                   help="rope length [m] (with --rigging-length: the cable to the hook)")
    p.add_argument("--rigging-length", type=float,
                   help="hook-to-payload rigging [m]: the hook-and-payload double pendulum")
    p.add_argument("--hook-mass", type=float,
                   help="hook mass [kg] (double pendulum only; default 0.5)")
    p.add_argument("--payload-mass", type=float, help="payload mass [kg] (default 1.5)")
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
    p.add_argument("--model", choices=("nonlinear", "linear"), default="nonlinear")
    p.add_argument("--drive", choices=("kinematic", "force"), default="kinematic")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("-o", "--out", help="output folder for plots and metrics.json")
    p.set_defaults(func=_cmd_crane)


def _cmd_crane(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from inputshaping import commands, plot
    from inputshaping.crane import Crane2D, DoublePendulumCrane, Hoist, simulate_crane
    from inputshaping.crane.inputs import tail_for

    out = Path(args.out) if args.out else None
    if out is not None and not out.is_dir():
        if out.exists():
            raise check.ParameterError(f"output folder is a file: {out}")
        if not out.parent.is_dir():
            raise check.ParameterError(f"output folder does not exist: {out.parent}")
    masses = {} if args.payload_mass is None else {"payload_mass": args.payload_mass}
    double = args.rigging_length is not None
    if double:
        if args.hook_mass is not None:
            masses["hook_mass"] = args.hook_mass
        crane: Any = DoublePendulumCrane(cable_length=args.rope_length,
                                         rigging_length=args.rigging_length, **masses)
    elif args.hook_mass is not None:
        raise check.ParameterError("--hook-mass needs --rigging-length (the hook-and-payload "
                                   "double pendulum)")
    else:
        crane = Crane2D(rope_length=args.rope_length, **masses)
    shaper = schema.load(args.shaper) if args.shaper else None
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
    duration = max(c.size for c in by_run.values()) / fs + tail_for(crane.swing_period(longest))
    runs: dict[str, Any] = {
        name: simulate_crane(crane, cmd if "x" in args.axis else np.zeros_like(cmd),
                             cmd if "y" in args.axis else None, fs, model=args.model,
                             drive=args.drive, rope=rope, duration=duration)
        for name, cmd in by_run.items()}
    report = {name: r.metrics() for name, r in runs.items()}
    if move is not None:
        report["move"] = {"shaper": move.shaper_name, "distance": move.distance,
                          "shaped_distance": move.shaped_distance, "dc_gain": move.dc_gain,
                          "relative_error": move.relative_error,
                          "distance_ok": move.distance_ok, "added_time": move.added_time}
    if out is not None:
        from inputshaping._files import write_text

        out.mkdir(exist_ok=True)  # only now: a refused command leaves no folder behind
        write_text(out / "metrics.json", json.dumps(schema._jsonable(report), indent=2) + "\n")
        for kind in ("swing", "position", "path"):
            def draw(ax: Any, kind: str = kind) -> None:
                for name, r in runs.items():
                    r.plot(ax=ax, kind=kind, label=name)

            plot.save_figure(draw, out / f"{kind}.png", legend=True)
        plot.save_figure(lambda ax: move.plot(ax=ax) if move else ax.plot(
            np.arange(v.size) / fs, v, label="command"), out / "command.png", legend=True)
    if args.json:
        print(json.dumps(schema._jsonable(report), indent=2))
        return 0
    model = (f"cable {args.rope_length:g} m + rigging {args.rigging_length:g} m, hook "
             f"{crane.hook_mass:g} kg, payload {crane.payload_mass:g} kg (f = "
             + ", ".join(f"{f:.4g}" for f in crane.natural_frequencies) + " Hz)") if double \
        else f"rope {args.rope_length:g} m (f = {crane.natural_frequency:.4g} Hz)"
    print(f"crane: {model}, "
          f"{args.distance:g} m along {args.axis}, {args.model} model, {args.drive} drive, "
          f"v_max {args.max_velocity:g} m/s, a_max {args.max_acceleration:g} m/s^2")
    if move is not None:
        print(f"  shaped with {move.shaper_name or args.shaper}: moves {move.shaped_distance:.9g}"
              f" m (relative error {move.relative_error:.2e}"
              f"{'' if move.distance_ok else ', DISTANCE NOT KEPT'})")
    for name, r in runs.items():
        print(f"  {name:>8}: max swing {math.degrees(r.max_swing_x):.3f} / "
              f"{math.degrees(r.max_swing_y):.3f} deg, residual swing "
              f"{math.degrees(r.residual_swing_x):.3f} / {math.degrees(r.residual_swing_y):.3f} "
              f"deg (x / y), command ends {r.command_end:.2f} s, payload settles "
              f"{r.settle_time:.2f} s")
        if double:
            print(f"  {'':>8}  payload below the hook: max swing "
                  f"{math.degrees(r.max_payload_swing_x):.3f} / "
                  f"{math.degrees(r.max_payload_swing_y):.3f} deg, residual swing "
                  f"{math.degrees(r.residual_payload_swing_x):.3f} / "
                  f"{math.degrees(r.residual_payload_swing_y):.3f} deg (x / y)")
    if out is not None:
        print(f"wrote {out}")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from inputshaping import web

    web.serve(args.host, args.port)
    return 0


def _export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("shaper", help="shaper JSON file")
    p.add_argument("--format", dest="fmt", required=True, metavar="FORMAT",
                   help="c-header, rrf (RepRapFirmware M593) or json")
    p.add_argument("--fs", type=float, help="sampling rate [Hz], to sample an impulse shaper")
    p.add_argument("--name", help="C macro prefix (c-header; default: the shaper's name)")
    p.add_argument("--max-delay", type=int, default=65536,
                   help="longest delay accepted, in samples (default 65536)")
    p.add_argument("-o", "--out", help="write here (default: standard output)")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from inputshaping import export
    from inputshaping._files import output_path, write_text

    if args.out:
        output_path(args.out)
    text = export.export(schema.load(args.shaper), args.fmt, args.fs, args.name,
                         max_delay=args.max_delay)
    if args.out:
        write_text(args.out, text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``inputshaping`` command."""
    parser = _Parser(prog="inputshaping", description="Design, check and deploy input shapers.")
    verbs = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser)

    design = verbs.add_parser("design", help="design a shaper")
    kinds = design.add_subparsers(dest="shaper", required=True, parser_class=_Parser)
    for name, (add_arguments, _) in DESIGN_VERBS.items():
        p = kinds.add_parser(name, help=f"design a {name.upper()} shaper")
        add_arguments(p)
        p.add_argument("--json", action="store_true", help="print the shaper JSON")
        p.add_argument("-o", "--out", help="write the shaper JSON to this file")
    design.set_defaults(func=_cmd_design)

    sens = verbs.add_parser("sensitivity", help="sensitivity plot and robustness metrics")
    sens.add_argument("shaper", help="shaper JSON file")
    sens.add_argument("--frequency", type=float, help="nominal frequency [Hz] (default: design)")
    sens.add_argument("--damping", type=float, help="nominal damping (default: design)")
    sens.add_argument("--vtol", type=float, default=0.05, help="tolerance (default 0.05)")
    group = sens.add_mutually_exclusive_group()
    group.add_argument("--diagonal", action="store_true", help="frequency and damping together")
    group.add_argument("--surface", action="store_true", help="frequency x damping surface")
    sens.add_argument("--json", action="store_true", help="print the metrics as JSON")
    sens.add_argument("-o", "--out", help="write the plot (PNG) here")
    sens.set_defaults(func=_cmd_sensitivity)

    srv = verbs.add_parser("serve", help="start the shaper designer in the browser")
    srv.add_argument("--port", type=int, default=8765, help="TCP port (default 8765)")
    srv.add_argument("--host", default="127.0.0.1",
                     help="interface to bind (default 127.0.0.1: this machine only)")
    srv.set_defaults(func=_cmd_serve)

    _export_arguments(verbs.add_parser("export", help="export a shaper for firmware"))

    _crane_arguments(verbs.add_parser("crane", help="simulate one crane move"))

    from inputshaping import reproduce

    rep = verbs.add_parser("reproduce", help="reproduce a paper's figures and claims")
    rep.add_argument("paper", choices=[*reproduce.PAPERS, "all"])
    rep.add_argument("--out", default="out", help="output folder (default out)")
    rep.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except (UsageError, check.ParameterError, check.DesignError) as exc:
        print(f"inputshaping: error: {exc}" if not isinstance(exc, UsageError) else str(exc),
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
