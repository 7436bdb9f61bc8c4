"""The ``inputshaping`` command.

Verbs: ``design`` (one per design of :mod:`inputshaping.designs`: zv, zvd, zvdd, mzv, ei,
cv, robust, cheby2, iir, iir_box), ``sensitivity``, ``crane``, ``schedule``, ``study``,
``identify``, ``calibrate``, ``export``, ``c-path``, ``serve``, ``reproduce``. Exit status 0
on success, 2 for a user error (one line on stderr, no traceback, no partial file), 1 for
an internal failure.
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
from inputshaping.designs import CONTEXT_FIELDS, DESIGNS, Context, Design, params
from inputshaping.protocol import AnyShaper, FilterLike, ImpulseLike, is_filter, is_impulse


class UsageError(Exception):
    """A bad command line; printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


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
    if args.out:
        schema.save(shaper, args.out)
    if args.json:
        print(schema.to_json(shaper))
    else:
        (show or (_print_sos if is_filter(shaper) else _print_impulses))(shaper)
        if args.out:
            print(f"wrote {args.out}")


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
        "duration": shaper.duration if is_impulse(shaper) else None,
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
        plot.save_figure(lambda ax: plot.sensitivity_report(result, shaper, metrics, ax,
                                                            vtol=vtol),
                         args.out, projection="3d" if kind == "surface" else None,
                         legend=True, figsize=(7.6, 4.6))
    if args.json:
        print(json.dumps(schema.jsonable(metrics), indent=2))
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
        write_text(out / "metrics.json", json.dumps(schema.jsonable(report), indent=2) + "\n")
        for kind in ("swing", "position", "path"):
            def draw(ax: Any, kind: str = kind) -> None:
                for name, r in runs.items():
                    r.plot(ax=ax, kind=kind, label=name)

            plot.save_figure(draw, out / f"{kind}.png", legend=True)
        plot.save_figure(lambda ax: move.plot(ax=ax) if move else ax.plot(
            np.arange(v.size) / fs, v, label="command"), out / "command.png", legend=True)
    if args.json:
        print(json.dumps(schema.jsonable(report), indent=2))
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


def _study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="study file (JSON: plant ranges, shapers, moves, n)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on this Dask scheduler (tcp://host:8786)")
    where.add_argument("--workers", type=int, metavar="N",
                       help="run on a local pool of N processes (default: this process)")
    p.add_argument("-o", "--out", required=True, help="output folder")
    p.set_defaults(func=_cmd_study)


def _cmd_study(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from inputshaping.study import spec

    study = spec.read(args.spec)
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise check.ParameterError(
                "--scheduler needs Dask: pip install 'inputshaping[dask]'") from None
        try:
            client = Client(args.scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise check.ParameterError(
                f"--scheduler {args.scheduler}: cannot connect ({exc})") from None
    bars: list[Any] = []  # made at the first completed chunk: a refused study prints no bar

    def progress(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, unit="chunk", desc="study", file=sys.stderr,
                             mininterval=0.5))
        bars[0].update(done - bars[0].n)

    try:
        summary = spec.run(study, args.out, executor=client, workers=args.workers,
                           progress=progress)
    finally:
        for bar in bars:
            bar.close()
        if client is not None:
            client.close()
    q = study.main_quantity
    for case, table in summary.items():
        p = table[q]
        print(f"{case}: {q} median {p['50.0']:.4g}, 95 % {p['95.0']:.4g}, max {p['100.0']:.4g}")
    print(f"wrote {args.out}")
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
    text = export.export(export.load(args.shaper), args.fmt, args.fs, args.name,
                         max_delay=args.max_delay)
    if args.out:
        write_text(args.out, text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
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
    p.add_argument("--json", action="store_true", help="print the table JSON")
    p.add_argument("-o", "--out", help="write the table JSON to this file")
    p.set_defaults(func=_cmd_schedule)


def _cmd_schedule(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from inputshaping._files import output_path, write_text
    from inputshaping.schedule import schedule

    if args.out:
        output_path(args.out)
    if args.pendulum:
        g = check.positive("gravity", args.gravity)
        lo = check.positive("variable-range[0] (a rope length)", args.variable_range[0])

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
    text = json.dumps(schema.jsonable(table.to_dict()), indent=2) + "\n"
    if args.out:
        write_text(args.out, text)
    if args.json:
        sys.stdout.write(text)
        return 0
    print(table.guarantee)
    print(f"{'cell':>4}  {'low':>10}  {'high':>10}  {'f_lo [Hz]':>10}  {'f_hi [Hz]':>10}  "
          f"{'cost [s]':>9}  {'worst V':>8}")
    for i, c in enumerate(table.cells):
        print(f"{i:>4}  {c.low:>10.5g}  {c.high:>10.5g}  {c.frequency_range[0]:>10.5g}  "
              f"{c.frequency_range[1]:>10.5g}  {c.cost:>9.4g}  {c.max_residual:>8.4g}")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _c_path_arguments(p: argparse.ArgumentParser) -> None:
    what = p.add_mutually_exclusive_group()
    what.add_argument("--include", action="store_true",
                      help="the folder of ishape.h, for -I (the default)")
    what.add_argument("--sources", action="store_true",
                      help="the C sources, space-separated, to compile with a program")
    what.add_argument("--json", action="store_true", help="both, as JSON")
    p.set_defaults(func=_cmd_c_path)


def _cmd_c_path(args: argparse.Namespace) -> int:
    from inputshaping.clib import c_include, c_sources

    if args.json:
        print(json.dumps({"include": c_include(), "sources": c_sources()}))
    elif args.sources:
        print(" ".join(c_sources()))
    else:
        print(c_include())
    return 0


def add_measurement_verbs(verbs: Any) -> None:
    """Register ``identify`` and ``calibrate``: measurement files in, modes or shapers out."""

    def out_folder(path: str | None) -> Path | None:
        if path is None:
            return None
        out = Path(path)
        if out.exists() and not out.is_dir():
            raise check.ParameterError(f"output is not a folder: {out}")
        if not out.parent.is_dir():
            raise check.ParameterError(f"output folder's parent does not exist: {out.parent}")
        return out

    def identify_cmd(args: argparse.Namespace) -> int:
        from inputshaping.identify import identify

        out = out_folder(args.out)
        modes = identify(args.files if len(args.files) > 1 else args.files[0],
                         modes=args.modes, axis=args.axis)
        data = modes.to_dict()
        if out is not None:
            from inputshaping import plot
            from inputshaping._files import write_text

            out.mkdir(exist_ok=True)
            write_text(out / "identify.json", json.dumps(schema.jsonable(data), indent=2))
            plot.save_figure(lambda ax: modes.plot(ax=ax), out / "modes.png")
        if args.json:
            print(json.dumps(schema.jsonable(data), indent=2))
        else:
            for m in modes.modes:
                print(f"{m.frequency:8.3f} Hz [{m.frequency_interval[0]:.3f}, "
                      f"{m.frequency_interval[1]:.3f}]  damping {m.damping:.4f} "
                      f"[{m.damping_interval[0]:.4f}, {m.damping_interval[1]:.4f}]  "
                      f"{m.quality}")
            print(f"uncertainty: {modes.uncertainty}")
            if out is not None:
                print(f"wrote {out}")
        return 0

    def calibrate_cmd(args: argparse.Namespace) -> int:
        from inputshaping.calibrate import calibrate

        out = out_folder(args.out)
        cal = calibrate(args.files if len(args.files) > 1 else args.files[0],
                        firmware=args.firmware)
        data = cal.to_dict()
        if out is not None:
            from inputshaping._files import write_text

            out.mkdir(exist_ok=True)
            cal.save(out)
            write_text(out / "calibration.json", json.dumps(schema.jsonable(data), indent=2))
        if args.json:
            print(json.dumps(schema.jsonable(data), indent=2))
        else:
            print(f"{'candidate':<20} {'vibration %':>11} {'max_accel':>9} {'smoothing':>9} "
                  f"{'duration ms':>11}")
            for c in cal.candidates:
                print(f"{c.name:<20} {100 * c.vibration:>11.2f} {c.max_accel:>9.0f} "
                      f"{c.smoothing:>9.4f} {1000 * c.duration:>11.2f}")
            print(f"recommended for {cal.firmware}: {cal.note}")
            if out is not None:
                print(f"wrote {out}")
        return 0

    ident = verbs.add_parser("identify", help="modes with intervals from measurements")
    ident.add_argument("files", nargs="+", metavar="FILE",
                       help="Klipper resonance or raw CSV, or a time series (repeats pooled)")
    ident.add_argument("--axis", choices=("x", "y", "z", "all"), default="all",
                       help="which PSD of a Klipper file (default all: their sum)")
    ident.add_argument("--modes", type=int, help="number of modes (default: by BIC, 1-3)")
    ident.add_argument("--json", action="store_true", help="print the modes and box as JSON")
    ident.add_argument("-o", "--out", help="write identify.json and modes.png into this folder")
    ident.set_defaults(func=identify_cmd)

    cal = verbs.add_parser("calibrate", help="rank shapers for a measured spectrum")
    cal.add_argument("files", nargs="+", metavar="FILE",
                     help="Klipper resonance CSV(s) of one axis (several are averaged)")
    cal.add_argument("--firmware", choices=("any", "c", "klipper", "rrf", "marlin"),
                     default="any", help="what the shaper must run on (default any)")
    cal.add_argument("--json", action="store_true", help="print the ranking as JSON")
    cal.add_argument("-o", "--out", help="write figures, report.md, shaper JSON and firmware "
                     "snippets into this folder")
    cal.set_defaults(func=calibrate_cmd)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``inputshaping`` command."""
    parser = _Parser(prog="inputshaping", description="Design, check and deploy input shapers.")
    verbs = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser)

    design = verbs.add_parser("design", help="design a shaper")
    kinds = design.add_subparsers(dest="shaper", required=True, parser_class=_Parser)
    for name, (add_arguments, _) in design_verbs().items():
        p = kinds.add_parser(name, help=f"design: {DESIGNS[name].label}")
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
                     help="interface to bind (default 127.0.0.1: this machine only); the "
                          "server answers only to this name and the loopback names")
    srv.set_defaults(func=_cmd_serve)

    _export_arguments(verbs.add_parser("export", help="export a shaper for firmware"))

    _crane_arguments(verbs.add_parser("crane", help="simulate one crane move"))

    _schedule_arguments(verbs.add_parser("schedule", help="a table of shapers over a variable"))
    _c_path_arguments(verbs.add_parser(
        "c-path", help="where the ishape C library's header and sources are installed"))
    _study_arguments(verbs.add_parser("study", help="Monte Carlo study from a JSON file"))
    add_measurement_verbs(verbs)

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
