"""Noh and Park 1999: Chebyshev II band-stop input shaping of a 2-axis overhead crane.

Reproduces Fig. 4 (the trapezoidal velocity command and the shaped one) and Figs. 5-8 (payload
swing in X and Y for the 1.2 m move, unshaped and shaped, rope lengths 0.8, 1.0, 0.6, 0.4 m, the
nonlinear model with the trolley following the command), adds ZV, ZVD, EI and CV shapers designed
for the nominal 0.8 m rope, a sweep of residual swing over rope length, a move with hoisting
(0.8 -> 0.4 m), and a claims table. The filter's own figures and eq. (14) come from
:mod:`inputshaping.reproduce.noh1999_filter`, whose claims are merged in.

The paper does not print the velocity and acceleration limits: the defaults here are 0.4 m/s
and 0.5 m/s^2 (a lab crane; the unshaped move then swings about 10 degrees), options of
:func:`run`. The move is 1.2 m along X and 1.2 m along Y at the same time.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from inputshaping import impulse, plot
from inputshaping import sensitivity as sens
from inputshaping._files import write_text
from inputshaping.commands import shape_velocity, trapezoidal_velocity
from inputshaping.crane import Crane2D, Hoist, simulate_crane, simulate_crane_batch
from inputshaping.cv import cv
from inputshaping.iir import cheby2_bandstop
from inputshaping.reproduce import _claims, noh1999_filter
from inputshaping.reproduce._claims import Claim
from inputshaping.schema import jsonable

FS = 100.0
DISTANCE = 1.2
ROPE_LENGTHS = (0.8, 1.0, 0.6, 0.4)          # Figs. 5, 6, 7, 8
BAND = (0.38, 4.2)                           # Hz, stop band of the paper's filter
ATTENUATION_DB = 20.0
VTOL = 0.05
DURATION = 20.0                              # s simulated: every command ends by ~12 s
HOIST_TO = 0.4                               # m: rope shortened during the move
SMALL_DEG = 0.5                              # "little residual swing" (our threshold)
LARGE_DEG = 2.0                              # "large swing" unshaped (our threshold)


def shapers(crane: Crane2D, fs: float = FS) -> dict[str, Any]:
    """The shapers compared: the paper's filter and impulse shapers for the nominal rope."""
    f = crane.natural_frequency
    return {
        "Cheby2": cheby2_bandstop(4, ATTENUATION_DB, BAND, fs),
        "ZV": impulse.zv(f),
        "ZVD": impulse.zvd(f),
        "EI": impulse.ei(f, 0.0, VTOL),
        "CV": cv(f, 0.0, 1, VTOL),
    }


def _filter_claims(out: Path) -> list[Claim]:
    folder = out / "filter"
    folder.mkdir(exist_ok=True)
    return list(noh1999_filter.run(folder))


def run(out: Path, *, max_velocity: float = 0.4, max_acceleration: float = 0.5,
        distance: float = DISTANCE, fs: float = FS) -> list[Claim]:
    """Write the crane figures, tables, ``claims.json`` and ``report.md`` into `out`.

    Parameters
    ----------
    out : pathlib.Path
        Output folder (exists).
    max_velocity : float, optional
        Velocity limit of the trapezoidal command in m/s.
    max_acceleration : float, optional
        Acceleration limit in m/s^2.
    distance : float, optional
        Move length in m along X and along Y.
    fs : float, optional
        Sampling rate in Hz (the paper's filter coefficients correspond to 100 Hz).

    Returns
    -------
    list of Claim
        The claims written (this module's and the filter's).
    """
    started = time.perf_counter()
    out = Path(out)
    nominal = Crane2D()
    command = trapezoidal_velocity(distance, max_velocity, max_acceleration, fs)
    print(f"noh1999: trapezoidal command {distance:g} m, v_max {max_velocity:g} m/s, "
          f"a_max {max_acceleration:g} m/s^2, fs {fs:g} Hz, move in X and Y together")
    designed = shapers(nominal, fs)
    moves = {"unshaped": None} | {name: shape_velocity(command, s, fs)
                                  for name, s in designed.items()}
    velocities = {name: command if m is None else m.velocity for name, m in moves.items()}

    # Figs. 5-8 and the table: every rope length x every command in one batch
    names = list(velocities)
    cranes = [nominal.with_rope_length(length) for length in ROPE_LENGTHS for _ in names]
    vel = [velocities[name] for _ in ROPE_LENGTHS for name in names]
    batch = simulate_crane_batch(cranes, vel, vel, fs, duration=DURATION,
                                 settle_tolerance=0.01)
    index = {(length, name): i * len(names) + j for i, length in enumerate(ROPE_LENGTHS)
             for j, name in enumerate(names)}

    # cross-check of the batch integrator against solve_ivp on two of the moves
    check_err = 0.0
    for name in ("unshaped", "Cheby2"):
        ref = simulate_crane(nominal, velocities[name], velocities[name], fs,
                             duration=DURATION, settle_tolerance=0.01)
        check_err = max(check_err, float(np.abs(
            ref.angles - batch.angles[index[(nominal.rope_length, name)]]).max()))

    # hoisting during the move (beyond the paper: the reason for the asymmetric band)
    hoist = Hoist(nominal.rope_length, HOIST_TO, 0.0, (command.size - 1) / fs)
    hoisted = simulate_crane_batch(nominal, [velocities[n] for n in names],
                                   [velocities[n] for n in names], fs, rope=hoist,
                                   duration=DURATION, settle_tolerance=0.01)
    hoist_res = {n: math.degrees(max(hoisted.metrics["residual_swing_x"][j],
                                     hoisted.metrics["residual_swing_y"][j]))
                 for j, n in enumerate(names)}

    def draw_hoist(ax: Any) -> None:
        for j, name in enumerate(names):
            if name in ("unshaped", "Cheby2", "ZV", "CV"):
                ax.plot(hoisted.time, np.degrees(hoisted.angles[j, 0]), label=name)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("swing θx [deg]")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"Hoisting {nominal.rope_length:g} -> {HOIST_TO:g} m during the move")

    plot.save_figure(draw_hoist, out / "hoist_swing.png", legend=True)

    # residual swing over rope length (beyond the paper): a plot sweep and the paper's range
    sweep_lengths = np.geomspace(0.3, 2.0, 21)
    range_lengths = np.linspace(ROPE_LENGTHS[-1], ROPE_LENGTHS[1], 13)
    all_lengths = np.concatenate([sweep_lengths, range_lengths])
    sweep_vel = [velocities[n] for _ in all_lengths for n in names]
    sweep = simulate_crane_batch(
        [nominal.with_rope_length(float(length)) for length in all_lengths for _ in names],
        sweep_vel, sweep_vel, fs, duration=DURATION)
    res = np.maximum(sweep.metrics["residual_swing_x"],
                     sweep.metrics["residual_swing_y"]).reshape(len(all_lengths), -1)
    sweep_res, worst = res[:sweep_lengths.size], res[sweep_lengths.size:].max(axis=0)

    _figures(out, moves, batch, index=index, names=names, sweep_lengths=sweep_lengths,
             sweep_res=sweep_res)
    rows = _table_rows(batch, index, names)
    write_text(out / "table.json", json.dumps(jsonable(rows), indent=2) + "\n")
    table_md = _table_markdown(rows)
    write_text(out / "table.md", table_md)

    claims = _crane_claims(rows, designed["Cheby2"], nominal,
                           worst=dict(zip(names, worst, strict=True)), check_err=check_err,
                           moves=moves, hoist_res=hoist_res)
    filter_claims = _filter_claims(out)
    distances = "\n".join(
        f"| {n} | {m.shaped_distance:.9f} | {m.relative_error:.2e} | {m.added_time:.2f} |"
        for n, m in moves.items() if m is not None)
    sections = [
        "## Setup", "",
        f"Crane of Table 1 (Mx = {nominal.trolley_mass_x:g} kg, My = "
        f"{nominal.trolley_mass_y:g} kg, m = {nominal.payload_mass:g} kg, l = "
        f"{nominal.rope_length:g} m, f_n = {nominal.natural_frequency:.4f} Hz), nonlinear model "
        f"(eq. 1-4), trolley following the velocity command exactly. Command: trapezoidal, "
        f"{distance:g} m in X and in Y at once, v_max = {max_velocity:g} m/s, a_max = "
        f"{max_acceleration:g} m/s^2 (not printed in the paper: our choice), fs = {fs:g} Hz. "
        f"Filter: Chebyshev II band-stop, order 4, {ATTENUATION_DB:g} dB, {BAND[0]:g}-"
        f"{BAND[1]:g} Hz, as designed (eq. 14 as printed, rounded to one decimal, is unstable: "
        f"see the filter rows). ZV, ZVD, EI ({VTOL:g}) and one-hump CV ({VTOL:g}) designed for "
        f"{nominal.rope_length:g} m. Batch RK4 ({batch.substeps} step(s) per sample) checked "
        f"against solve_ivp: max angle difference {check_err:.2e} rad.", "",
        "## Distance moved by each shaped command", "",
        "| shaper | distance [m] | relative error | added time [s] |", "|---|---|---|---|",
        distances, "",
        "## Swing per rope length (degrees; times in s)", "",
        "Max swing: during the command; residual: largest after the command ended (speed "
        "below 0.1 % of its peak). Finish: trolley within 1 cm of the target for good; settle: "
        "payload within 1 cm of it for good.", "", table_md,
        "Filter figures and tables (eq. 14, Fig. 3): see `filter/`; their claims are the "
        "rows after ours above.", "",
    ]
    all_claims = claims + filter_claims
    _claims.write(out, "Noh & Park 1999: IIR input shaping of a 2-axis overhead crane",
                  all_claims, sections)
    print(table_md)
    print(f"noh1999: {sum(c.holds for c in all_claims)}/{len(all_claims)} claims hold; wrote "
          f"{out} in {time.perf_counter() - started:.1f} s")
    return all_claims


def _table_rows(batch: Any, index: dict[tuple[float, str], int],
                names: list[str]) -> list[dict[str, Any]]:
    rows = []
    for length in ROPE_LENGTHS:
        for name in names:
            m = {k: float(v[index[(length, name)]]) for k, v in batch.metrics.items()}
            rows.append({"rope_length": length, "shaper": name, **m})
    return rows


def _table_markdown(rows: list[dict[str, Any]]) -> str:
    lines = []
    for length in ROPE_LENGTHS:
        f = math.sqrt(9.81 / length) / (2 * math.pi)
        lines += [f"### l = {length:g} m (f = {f:.4f} Hz)", "",
                  "| shaper | max X | max Y | residual X | residual Y | command end | finish | "
                  "settle |", "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["rope_length"] != length:
                continue
            lines.append(
                f"| {r['shaper']} | {math.degrees(r['max_swing_x']):.3f} | "
                f"{math.degrees(r['max_swing_y']):.3f} | "
                f"{math.degrees(r['residual_swing_x']):.3f} | "
                f"{math.degrees(r['residual_swing_y']):.3f} | {r['command_end']:.2f} | "
                f"{r['finish_time']:.2f} | {r['settle_time']:.2f} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _crane_claims(rows: list[dict[str, Any]], cheby: Any, nominal: Crane2D, *,
                  worst: dict[str, float], check_err: float,
                  moves: dict[str, Any], hoist_res: dict[str, float]) -> list[Claim]:
    def residual(name: str) -> list[float]:
        return [math.degrees(max(r["residual_swing_x"], r["residual_swing_y"]))
                for r in rows if r["shaper"] == name]

    unshaped, shaped = residual("unshaped"), residual("Cheby2")
    ratios = [s / u for s, u in zip(shaped, unshaped, strict=True)]
    ratio = max(ratios)
    h_pend = sens.residual_vibration(cheby, np.array([
        math.sqrt(nominal.gravity / length) / (2 * math.pi) for length in ROPE_LENGTHS]))
    f_n = nominal.natural_frequency
    up, down = BAND[1] / f_n, f_n / BAND[0]
    lengths = [nominal.gravity / (2 * math.pi * f) ** 2 for f in BAND[::-1]]
    v_edges = sens.residual_vibration(cheby, np.array(BAND))
    others = {n: math.degrees(w) for n, w in worst.items() if n not in ("Cheby2", "unshaped")}
    cheby_worst = math.degrees(worst["Cheby2"])
    lengths_txt = ", ".join(f"{length:g}" for length in ROPE_LENGTHS)
    cheby_move = moves["Cheby2"]
    ends = {r["shaper"]: r["command_end"] for r in rows}
    cheby_end, zvd_end = ends["Cheby2"], ends["ZVD"]
    return [
        Claim(f"Shaped with the Chebyshev II filter, little residual swing for every rope "
              f"length ({lengths_txt} m): largest residual [deg]", "almost none (Figs. 5-8)",
              max(shaped), f"<= {SMALL_DEG:g} deg", max(shaped) <= SMALL_DEG,
              "per length: " + ", ".join(f"{s:.3f}" for s in shaped)),
        Claim("... and at most 10 % (the 20 dB stop band) of the unshaped residual swing: "
              "largest ratio", "-", ratio, "<= 0.1", ratio <= 0.1),
        Claim("Unshaped, the swing is large for every rope length: smallest residual [deg]",
              "large (Figs. 5-8)", min(unshaped), f">= {LARGE_DEG:g} deg",
              min(unshaped) >= LARGE_DEG,
              "per length: " + ", ".join(f"{u:.3f}" for u in unshaped)),
        Claim("Asymmetric stop band: more margin above the nominal frequency (shorter rope, "
              "hoisting) than below: f_high / f_n vs f_n / f_low", "0.38-4.2 Hz around 0.557 Hz",
              [up, down], "first > second", up > down,
              f"stop band covers rope lengths {lengths[0]:.3f}-{lengths[1]:.2f} m; "
              f"filter gain at the edges {v_edges[0]:.3f}, {v_edges[1]:.3f}"),
        Claim(f"Robust to rope length: worst residual swing over {ROPE_LENGTHS[-1]:g}-"
              f"{ROPE_LENGTHS[1]:g} m [deg], Cheby2 smaller than every impulse shaper "
              f"designed for {nominal.rope_length:g} m", "robust (Figs. 6-8)", cheby_worst,
              "< each of the others", cheby_worst < min(others.values()),
              ", ".join(f"{n} {w:.3f}" for n, w in others.items())),
        Claim("Price of the wide stop band: time for the Cheby2 command to end vs ZVD [s]",
              "-", [cheby_end, zvd_end], "reported", True,
              "the filter's tail is long; the impulse shapers end after their duration"),
        Claim("Residual swing ratio Cheby2 / unshaped in the nonlinear crane equals the "
              "filter gain abs(H) at each pendulum frequency (linear theory)", "-",
              [round(r, 5) for r in ratios], "within 0.01 of abs(H)",
              bool(np.all(np.abs(np.array(ratios) - h_pend) <= 0.01)),
              "abs(H) = " + ", ".join(f"{x:.5f}" for x in h_pend)),
        Claim("The shaped command still moves the stated distance: Cheby2 relative error",
              "-", cheby_move.relative_error, "<= 1e-6", cheby_move.distance_ok),
        Claim(f"Hoisting {nominal.rope_length:g} -> {HOIST_TO:g} m during the move (beyond "
              f"the paper): residual swing [deg], Cheby2 smaller than every impulse shaper",
              "hoisting motivates the band", hoist_res["Cheby2"], "< each of the others",
              hoist_res["Cheby2"] < min(v for n, v in hoist_res.items()
                                        if n not in ("Cheby2", "unshaped")),
              ", ".join(f"{n} {v:.3f}" for n, v in hoist_res.items() if n != "Cheby2")),
        Claim("Batch RK4 integrator agrees with solve_ivp (max angle difference, rad)", "-",
              check_err, "<= 1e-6", check_err <= 1e-6),
    ]


def _figures(out: Path, moves: dict[str, Any], batch: Any, *,
             index: dict[tuple[float, str], int], names: list[str], sweep_lengths: Any,
             sweep_res: Any) -> None:
    plot.save_figure(lambda ax: (moves["Cheby2"].plot(ax=ax),
                                 ax.set_title("Fig. 4: trapezoidal command and shaped command"),
                                 ax.set_xlim(0, 15)), out / "fig4_command.png", legend=True)
    for number, length in zip((5, 6, 7, 8), ROPE_LENGTHS, strict=True):
        for k, axis in enumerate("XY"):
            def draw(ax: Any, length: float = length, k: int = k, axis: str = axis,
                     number: int = number) -> None:
                for name, style in (("unshaped", {"color": "C3"}),
                                    ("Cheby2", {"color": "C0"})):
                    i = index[(length, name)]
                    ax.plot(batch.time, np.degrees(batch.angles[i, k]), label=name, **style)
                ax.set_xlabel("time [s]")
                ax.set_ylabel(f"swing θ{axis.lower()} [deg]")
                ax.grid(True, alpha=0.3)
                ax.set_title(f"Fig. {number}({'ab'[k]}): {axis} axis, l = {length:g} m")

            plot.save_figure(draw, out / f"fig{number}{'ab'[k]}_{axis.lower()}.png",
                             legend=True)

    def draw_sweep(ax: Any) -> None:
        for j, name in enumerate(names):
            ax.semilogy(sweep_lengths, np.degrees(sweep_res[:, j]) + 1e-6, marker="o", ms=3,
                        label=name)
        ax.axhline(SMALL_DEG, color="0.4", lw=0.8, ls="--")
        ax.axvline(0.8, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("rope length [m]")
        ax.set_ylabel("residual swing [deg]")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title("Residual swing vs rope length (shapers designed for 0.8 m)")

    plot.save_figure(draw_sweep, out / "sweep_rope_length.png", legend=True)
