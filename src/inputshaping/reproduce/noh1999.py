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

Residual swing in the claims is the free swing once the trolley has stopped (``free_swing_*``
of :mod:`inputshaping.crane.metrics`: the largest swing over the last swing period of the
20 s run); the swing after the command's "end" (speed below 0.1 % of its peak, when the
filter's tail still moves the trolley) is in the tables beside it.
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
    names = list(velocities)
    batch, index, check_err = _rope_lengths(nominal, velocities, fs)
    hoist_res, hoist_after_end = _hoisting(out, nominal, command, velocities, fs)
    sweep_lengths, sweep_res, worst = _sweep(nominal, velocities, fs)

    _figures(out, moves, batch, index=index, names=names, sweep_lengths=sweep_lengths,
             sweep_res=sweep_res)
    rows = _table_rows(batch, index, names)
    write_text(out / "table.json", json.dumps(jsonable(rows), indent=2) + "\n")
    table_md = _table_markdown(rows)
    write_text(out / "table.md", table_md)

    claims = _crane_claims(rows, designed["Cheby2"], nominal,
                           worst=dict(zip(names, worst, strict=True)), check_err=check_err,
                           moves=moves, hoist_res=hoist_res, hoist_after_end=hoist_after_end)
    all_claims = claims + _filter_claims(out)
    sections = _sections(nominal, moves, rows, table_md, substeps=batch.substeps,
                         check_err=check_err, distance=distance, max_velocity=max_velocity,
                         max_acceleration=max_acceleration, fs=fs)
    _claims.write(out, "Noh & Park 1999: IIR input shaping of a 2-axis overhead crane",
                  all_claims, sections)
    print(table_md)
    print(f"noh1999: {_claims.summary(all_claims)}; wrote "
          f"{out} in {time.perf_counter() - started:.1f} s")
    return all_claims


def _rope_lengths(nominal: Crane2D, velocities: dict[str, Any], fs: float
                  ) -> tuple[Any, dict[tuple[float, str], int], float]:
    """Figs. 5-8 and the table: every rope length x every command in one batch.

    Returns the batch, its index by ``(rope length, shaper)`` and the largest angle difference
    from solve_ivp on two of the moves (the batch integrator's cross-check).
    """
    names = list(velocities)
    cranes = [nominal.with_rope_length(length) for length in ROPE_LENGTHS for _ in names]
    vel = [velocities[name] for _ in ROPE_LENGTHS for name in names]
    batch = simulate_crane_batch(cranes, vel, vel, fs, duration=DURATION,
                                 settle_tolerance=0.01)
    index = {(length, name): i * len(names) + j for i, length in enumerate(ROPE_LENGTHS)
             for j, name in enumerate(names)}
    check_err = 0.0
    for name in ("unshaped", "Cheby2"):
        ref = simulate_crane(nominal, velocities[name], velocities[name], fs,
                             duration=DURATION, settle_tolerance=0.01)
        check_err = max(check_err, float(np.abs(
            ref.angles - batch.angles[index[(nominal.rope_length, name)]]).max()))
    return batch, index, check_err


def _hoisting(out: Path, nominal: Crane2D, command: Any, velocities: dict[str, Any],
              fs: float) -> tuple[dict[str, float], dict[str, float]]:
    """Hoisting during the move (beyond the paper: the reason for the asymmetric band).

    Draws ``hoist_swing.png``; returns the free swing and the swing after the command's end
    per shaper, in degrees.
    """
    names = list(velocities)
    hoist = Hoist(nominal.rope_length, HOIST_TO, 0.0, (command.size - 1) / fs)
    hoisted = simulate_crane_batch(nominal, [velocities[n] for n in names],
                                   [velocities[n] for n in names], fs, rope=hoist,
                                   duration=DURATION, settle_tolerance=0.01)
    hoist_res = {n: math.degrees(_swing(hoisted.metrics, "free", j)) for j, n in enumerate(names)}
    hoist_after_end = {n: math.degrees(_swing(hoisted.metrics, "residual", j))
                       for j, n in enumerate(names)}

    def draw_hoist(axes: list[Any]) -> None:
        for k, axis in enumerate("xy"):
            for j, name in enumerate(names):
                # EI and CV swing almost as ZVD does: their own line styles keep them visible
                axes[k].plot(hoisted.time, np.degrees(hoisted.angles[j, k]), color=f"C{j}",
                             lw=1, ls=("-", "-", "-", "-", "--", ":")[j], label=name)
            axes[k].set_ylabel(f"swing θ{axis} [deg]")
            axes[k].grid(True, alpha=0.3)
        axes[1].set_xlabel("time [s]")
        axes[0].set_title(f"Hoisting {nominal.rope_length:g} -> {HOIST_TO:g} m during the move "
                          "(X and Y moved together)")

    plot.save_figure(draw_hoist, out / "hoist_swing.png", legend=True, nrows=2,
                     figsize=(7.2, 6.0))
    return hoist_res, hoist_after_end


def _sweep(nominal: Crane2D, velocities: dict[str, Any], fs: float
           ) -> tuple[Any, Any, Any]:
    """Residual swing over rope length (beyond the paper): a plot sweep and the paper's range.

    Returns the sweep's lengths, its free swing ``(lengths, shapers)`` in rad and the worst
    free swing of each shaper over the paper's range of ropes.
    """
    names = list(velocities)
    sweep_lengths = np.geomspace(0.3, 2.0, 21)
    range_lengths = np.linspace(ROPE_LENGTHS[-1], ROPE_LENGTHS[1], 13)
    all_lengths = np.concatenate([sweep_lengths, range_lengths])
    sweep_vel = [velocities[n] for _ in all_lengths for n in names]
    sweep = simulate_crane_batch(
        [nominal.with_rope_length(float(length)) for length in all_lengths for _ in names],
        sweep_vel, sweep_vel, fs, duration=DURATION)
    res = np.maximum(sweep.metrics["free_swing_x"],
                     sweep.metrics["free_swing_y"]).reshape(len(all_lengths), -1)
    return sweep_lengths, res[:sweep_lengths.size], res[sweep_lengths.size:].max(axis=0)


def _sections(nominal: Crane2D, moves: dict[str, Any], rows: list[dict[str, Any]],
              table_md: str, *, substeps: int, check_err: float, distance: float,
              max_velocity: float, max_acceleration: float, fs: float) -> list[str]:
    """The report's sections: the setup, the distances and ends of the commands, the swings."""
    ends = {r["shaper"]: r["command_end"] for r in rows if r["rope_length"] == ROPE_LENGTHS[0]}
    distances = "\n".join(
        f"| {n} | {m.shaped_distance:.9f} | {m.relative_error:.2e} | {ends[n]:.2f} | "
        f"{ends[n] - ends['unshaped']:.2f} | {m.velocity.size / fs:.2f} | {m.added_time:.2f} |"
        for n, m in moves.items() if m is not None)
    return [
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
        f"{nominal.rope_length:g} m. Batch RK4 ({substeps} step(s) per sample) checked "
        f"against solve_ivp: max angle difference {check_err:.2e} rad.", "",
        "## Distance moved by each shaped command, and when it ends", "",
        "Two ends of a command, both measured from t = 0. *Command end*: the last sample whose "
        "speed exceeds 0.1 % of the command's peak (the instant the swing tables call the end "
        f"of the move; the unshaped trapezoid ends at {ends['unshaped']:.2f} s). *Profile "
        "length*: the shaped velocity profile as computed, up to the last sample above 1e-9 "
        "of its peak (where `shape_velocity` drops the rest of an IIR tail, moving less than "
        "1e-9 of the distance); *added time* is the profile's length less the trapezoid's. "
        "An impulse shaper's profile ends exactly, so both agree with its duration; the "
        "Chebyshev II filter's tail decays for many seconds after its speed is below 0.1 %: "
        f"its command ends at {ends['Cheby2']:.2f} s while its profile is "
        f"{moves['Cheby2'].added_time:.2f} s longer than the trapezoid.", "",
        "| shaper | distance [m] | relative error [-] | command end [s] | command end added [s] | "
        "profile length [s] | added time [s] |", "|---|---|---|---|---|---|---|",
        distances, "",
        "## Swing per rope length (degrees; times in s)", "",
        "Max swing: during the command; after end: largest after the command end (speed "
        "below 0.1 % of its peak: an IIR tail still moves the trolley then); free: largest over "
        "the last swing period of the 20 s run, the free swing once the trolley has stopped "
        "(the residual swing of the claims). Finish: trolley within 1 cm of the target for "
        "good; settle: payload within 1 cm of it for good.", "", table_md,
        "Filter figures and tables (eq. 14, Fig. 3): see `filter/`; their claims are the "
        "rows after ours above.", "",
    ]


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
                  "| shaper | max X [deg] | max Y [deg] | after end X [deg] | after end Y [deg] | "
                  "free X [deg] | free Y [deg] | command end [s] | finish [s] | settle [s] |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            if r["rope_length"] != length:
                continue
            lines.append(
                f"| {r['shaper']} | {math.degrees(r['max_swing_x']):.3f} | "
                f"{math.degrees(r['max_swing_y']):.3f} | "
                f"{math.degrees(r['residual_swing_x']):.3f} | "
                f"{math.degrees(r['residual_swing_y']):.3f} | "
                f"{math.degrees(r['free_swing_x']):.3f} | "
                f"{math.degrees(r['free_swing_y']):.3f} | {r['command_end']:.2f} | "
                f"{r['finish_time']:.2f} | {r['settle_time']:.2f} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def _swing(metrics: dict[str, Any], which: str, i: int) -> float:
    """The larger of the X and Y swings (rad) of run `i`: "free" or "residual" (after end)."""
    return float(max(metrics[f"{which}_swing_x"][i], metrics[f"{which}_swing_y"][i]))


def _crane_claims(rows: list[dict[str, Any]], cheby: Any, nominal: Crane2D, *,
                  worst: dict[str, float], check_err: float, moves: dict[str, Any],
                  hoist_res: dict[str, float], hoist_after_end: dict[str, float]
                  ) -> list[Claim]:
    def residual(name: str, which: str = "free") -> list[float]:
        return [math.degrees(max(r[f"{which}_swing_x"], r[f"{which}_swing_y"]))
                for r in rows if r["shaper"] == name]

    unshaped, shaped = residual("unshaped"), residual("Cheby2")
    after_end = residual("Cheby2", "residual")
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
    free = "free swing once the trolley has stopped"
    return [
        Claim(f"Shaped with the Chebyshev II filter, little residual swing for every rope "
              f"length ({lengths_txt} m): largest {free}", "almost none (Figs. 5-8)",
              max(shaped), f"<= {SMALL_DEG:g} deg (our reading of 'almost none')",
              max(shaped) <= SMALL_DEG,
              "per length: " + ", ".join(f"{s:.3f}" for s in shaped) + " deg; after the "
              "command end instead: " + ", ".join(f"{s:.3f}" for s in after_end) + " deg",
              kind="target", unit="deg"),
        Claim("... and at most 10 % (the 20 dB stop band) of the unshaped residual swing: "
              "largest ratio of the free swings", "-", ratio, "<= 0.1", ratio <= 0.1,
              kind="target"),
        Claim(f"Unshaped, the swing is large for every rope length: smallest {free}",
              "large (Figs. 5-8)", min(unshaped), f">= {LARGE_DEG:g} deg (our reading of "
              "'large')", min(unshaped) >= LARGE_DEG,
              "per length: " + ", ".join(f"{u:.3f}" for u in unshaped) + " deg",
              kind="target", unit="deg"),
        Claim("Asymmetric stop band: more margin above the nominal frequency (shorter rope, "
              "hoisting) than below: f_high / f_n vs f_n / f_low", "0.38-4.2 Hz around 0.557 Hz",
              [up, down], "first > second", up > down,
              f"stop band covers rope lengths {lengths[0]:.3f}-{lengths[1]:.2f} m; "
              f"filter gain at the edges {v_edges[0]:.3f}, {v_edges[1]:.3f}", kind="paper"),
        Claim(f"Robust to rope length: worst {free} over {ROPE_LENGTHS[-1]:g}-"
              f"{ROPE_LENGTHS[1]:g} m, Cheby2 smaller than every impulse shaper "
              f"designed for {nominal.rope_length:g} m", "robust (Figs. 6-8)", cheby_worst,
              "< each of the others", cheby_worst < min(others.values()),
              ", ".join(f"{n} {w:.3f}" for n, w in others.items()) + " deg", kind="paper",
              unit="deg"),
        Claim("Price of the wide stop band: command end (speed below 0.1 % of its peak) of "
              "Cheby2 vs ZVD", "-", [cheby_end, zvd_end], _claims.REPORTED, True,
              "the filter's tail is long; the impulse shapers end after their duration",
              kind="finding", unit="s"),
        Claim("Free swing ratio Cheby2 / unshaped in the nonlinear crane equals the "
              "filter gain abs(H) at each pendulum frequency (linear theory)", "-",
              [round(r, 5) for r in ratios], "within 0.01 of abs(H)",
              bool(np.all(np.abs(np.array(ratios) - h_pend) <= 0.01)),
              "abs(H) = " + ", ".join(f"{x:.5f}" for x in h_pend), kind="finding"),
        Claim("The shaped command still moves the stated distance: Cheby2 relative error",
              "-", cheby_move.relative_error, "<= 1e-6", cheby_move.distance_ok,
              kind="target"),
        Claim(f"Hoisting {nominal.rope_length:g} -> {HOIST_TO:g} m during the move (beyond "
              f"the paper): {free}, Cheby2 smaller than every impulse shaper",
              "hoisting motivates the band", hoist_res["Cheby2"], "< each of the others",
              hoist_res["Cheby2"] < min(v for n, v in hoist_res.items()
                                        if n not in ("Cheby2", "unshaped")),
              ", ".join(f"{n} {v:.3f}" for n, v in hoist_res.items() if n != "Cheby2")
              + f" deg; after the command end: Cheby2 {hoist_after_end['Cheby2']:.3f} deg",
              kind="finding", unit="deg"),
        Claim("Batch RK4 integrator agrees with solve_ivp (max angle difference)", "-",
              check_err, "<= 1e-6 rad", check_err <= 1e-6, kind="target", unit="rad"),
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
        ax.axhline(SMALL_DEG, color="0.4", lw=0.8, ls="--",
                   label=f"{SMALL_DEG:g} deg (our target)")
        ax.axvline(0.8, color="0.6", lw=0.8, ls=":", label="design rope 0.8 m")
        ax.set_xlabel("rope length [m]")
        ax.set_ylabel("free swing after the move [deg]")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title("Residual swing vs rope length (shapers designed for 0.8 m)")

    plot.save_figure(draw_sweep, out / "sweep_rope_length.png", legend=True)
