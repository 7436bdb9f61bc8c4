"""The ``sensitivity`` verb: robustness metrics of a shaper file, and its plot."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from inputshaping import _validation as check
from inputshaping._cli.output import dumps, load, written

if TYPE_CHECKING:
    from inputshaping.protocol import AnyShaper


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


def _box(shaper: AnyShaper, fn: float, zn: float, vtol: float,
         args: argparse.Namespace) -> dict[str, Any]:
    """The judge's worst V and robust area over the box (default: the judge's around the mode)."""
    from dataclasses import asdict

    from inputshaping.judge import Box

    fr = getattr(args, "frequency_range", None) or (0.8 * fn, 1.2 * fn)
    zr = getattr(args, "damping_range", None) or (max(0.0, zn - 0.02), min(0.99, zn + 0.02))
    box = Box(tuple(fr), tuple(zr))
    return {"box": {"frequency_range": list(box.frequency_range),
                    "damping_range": list(box.damping_range)},
            "worst_in_box": asdict(box.worst(shaper)), "robust_area_box": box.area(shaper, vtol)}


def cmd_sensitivity(args: argparse.Namespace) -> int:
    import numpy as np

    from inputshaping import sensitivity as sens

    shaper = load(args.shaper)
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
        "duration": shaper.duration,  # an IIR filter's: its step settled to 1e-9
        "band_frequency": _band(shaper, fn, zn, vtol, "frequency"),
        "band_diagonal": _band(shaper, fn, zn, vtol, "diagonal"),
        "robust_area": sens.robust_area(shaper, (0.0, 2 * fn), (0.0, min(2 * zn, 0.99)), vtol),
        **_box(shaper, fn, zn, vtol, args),
    }
    if args.json:
        print(dumps(metrics))
    else:
        print(f"{shaper.name}: V <= {vtol:g}")
        print(_band_text(metrics["band_frequency"], "frequency", vtol))
        print(_band_text(metrics["band_diagonal"], "diagonal", vtol))
        print(f"  robust area over [0, 2 f_n] x [0, 2 z_n]: {metrics['robust_area']:.4f}")
        (f_lo, f_hi), (z_lo, z_hi) = metrics["box"]["frequency_range"], metrics["box"][
            "damping_range"]
        worst = metrics["worst_in_box"]
        print(f"  box {f_lo:.4g} .. {f_hi:.4g} Hz x damping {z_lo:g} .. {z_hi:g}: worst V "
              f"{worst['vibration']:.4g} at {worst['frequency']:.4g} Hz, damping "
              f"{worst['damping']:.3g}; robust area {metrics['robust_area_box']:.4f}")
    if args.out:
        from inputshaping import plot

        if kind == "surface":
            result = sens.sensitivity_surface(shaper, np.linspace(0, 2 * fn, 201),
                                              np.linspace(0, max(2 * zn, 0.1), 101))
        elif kind == "diagonal":
            result = sens.diagonal_curve(shaper, fn, zn, np.linspace(0, 2, 801))
        else:
            result = sens.sensitivity_curve(shaper, np.linspace(0, 2 * fn, 801), zn)
        written(args, lambda: plot.save_figure(
            lambda ax: plot.sensitivity_report(result, shaper, metrics, ax, vtol=vtol),
            args.out, projection="3d" if kind == "surface" else None, legend=True,
            figsize=(7.6, 4.6)))
    return 0
