"""Shaping while hoisting: fixed, robust, scheduled and time-varying shapers on the crane.

The crane of Noh and Park 1999 (Table 1), nonlinear model, trolley following the velocity
command, moves 1.5 m along X (trapezoidal: 0.5 m/s, 1 m/s^2) while the rope is hoisted between
0.4 and 1.0 m (up: 1.0 -> 0.4 m, down: 0.4 -> 1.0 m), starting with the move, at several mean
hoist speeds (the quintic profile of :class:`~inputshaping.Hoist`). Compared, for the impulse
family (ZVD form where a form is fixed) and the IIR family (Chebyshev II band-stops):

* fixed at the start length, fixed at the end length (impulse: ZVD; IIR: the fastest-settling
  band-stop for +-5 % around the frequency);
* robust over the whole range (impulse: :func:`~inputshaping.robust`; IIR:
  :func:`~inputshaping.iir_for_range` over 0.50-0.79 Hz), vtol 5 %;
* scheduled on the rope length (:func:`~inputshaping.schedule`, 3 cells of robust shapers or
  band-stops; impulse cells switch by the "steady" policy, "immediate" as an extra row; IIR
  cells switch at once with the "history" hand-over; the switched velocity is scaled to keep
  the distance);
* time-varying (:func:`~inputshaping.time_varying` ZVD, and ZV as an extra row;
  :func:`~inputshaping.time_varying_iir`, a 1 % lattice of +-5 % band-stops, "history"
  hand-over, scaled to keep the distance).

Residual swing: the largest |thx| after the command ends; peak swing: during the command;
delay: when the trolley has stopped for good (within 1 cm), less that of the unshaped move. All
runs go through :func:`~inputshaping.simulate_crane_batch` (RK4); one run is checked against
:func:`~inputshaping.simulate_crane` (solve_ivp).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from inputshaping import plot
from inputshaping._files import write_text
from inputshaping.commands import shape_velocity, trapezoidal_velocity
from inputshaping.crane import Crane2D, Hoist, simulate_crane, simulate_crane_batch
from inputshaping.iir import iir_for_range
from inputshaping.impulse import zvd
from inputshaping.reproduce import _claims
from inputshaping.reproduce._claims import Claim
from inputshaping.robust import robust
from inputshaping.schedule import plot_schedule, schedule
from inputshaping.schema import jsonable
from inputshaping.tvshaping import time_varying, time_varying_iir

FS = 100.0
SHORT, LONG = 0.4, 1.0                  # m
SPEEDS = (0.15, 0.3, 0.6)               # mean hoist speed, m/s
DISTANCE, V_MAX, A_MAX = 1.5, 0.5, 1.0  # the trolley move
VTOL = 0.05
WIDTH = 1.1                             # band ratio of the fixed and time-varying band-stops
CELLS = 3
HANDOVERS = ("keep", "history", "bank", "crossfade")
FADE = 20                               # samples of the crossfade
IMPULSE = ("ZVD start", "ZVD end", "robust", "scheduled", "time-varying", "time-varying ZV")
IIR = ("Cheby2 start", "Cheby2 end", "Cheby2 robust", "Cheby2 scheduled",
       "Cheby2 time-varying")
FIXED = {"impulse": IMPULSE[:3], "IIR": IIR[:3]}
ADAPTIVE = {"impulse": IMPULSE[3:], "IIR": IIR[3:]}


def _frequency(crane: Crane2D, length: float) -> float:
    return crane.with_rope_length(length).natural_frequency


def _trim(y: np.ndarray) -> np.ndarray:
    """Cut an IIR output after its last sample above 1e-9 of the peak (as shape_velocity)."""
    keep = np.flatnonzero(np.abs(y) > 1e-9 * np.abs(y).max())
    return y[:keep[-1] + 2] if keep.size else y


def _designs(crane: Crane2D) -> dict[str, Any]:
    f_lo, f_hi = _frequency(crane, LONG), _frequency(crane, SHORT)
    half = math.sqrt(WIDTH)

    def pendulum(length: Any) -> Any:
        return np.sqrt(crane.gravity / np.asarray(length)) / (2 * math.pi)

    return {
        "robust": robust((f_lo, f_hi), (0.0, 0.0), VTOL, candidates=False).shaper,
        "Cheby2 robust": iir_for_range((f_lo, f_hi), VTOL, FS),
        "table": schedule((SHORT, LONG), pendulum, (0.0, 0.0), VTOL, design="robust",
                          cells=CELLS),
        "iir table": schedule((SHORT, LONG), pendulum, (0.0, 0.0), VTOL, design="iir_box",
                              cells=CELLS, fs=FS),
        "bandstop": lambda f: iir_for_range((f / half, f * half), VTOL, FS),
    }


def _commands(crane: Crane2D, hoist: Hoist, designs: dict[str, Any]
              ) -> dict[str, np.ndarray]:
    """Every shaped velocity command of one hoist."""
    v = trapezoidal_velocity(DISTANCE, V_MAX, A_MAX, FS)
    l0, l1 = hoist.start_length, hoist.end_length
    band = designs["bandstop"]
    n_var = v.size + 20 * int(FS)
    lengths = hoist(np.arange(n_var) / FS)[0]
    lattice = time_varying_iir(hoist, FS, (_frequency(crane, LONG), _frequency(crane, SHORT)),
                               width=WIDTH, step=1.01)
    out = {
        "unshaped": v,
        "ZVD start": shape_velocity(v, zvd(_frequency(crane, l0)), FS).velocity,
        "ZVD end": shape_velocity(v, zvd(_frequency(crane, l1)), FS).velocity,
        "robust": shape_velocity(v, designs["robust"], FS).velocity,
        "scheduled": designs["table"].shape(v, FS, lengths, keep_distance=True),
        "scheduled (immediate)": designs["table"].shape(v, FS, lengths, policy="immediate",
                                                        keep_distance=True),
        "time-varying": time_varying("zvd", hoist, FS).shape(v),
        "time-varying ZV": time_varying("zv", hoist, FS).shape(v),
        "time-varying (jacobian)": time_varying("zvd", hoist, FS,
                                                weighting="jacobian").shape(v),
        "Cheby2 start": shape_velocity(v, band(_frequency(crane, l0)), FS).velocity,
        "Cheby2 end": shape_velocity(v, band(_frequency(crane, l1)), FS).velocity,
        "Cheby2 robust": shape_velocity(v, designs["Cheby2 robust"], FS).velocity,
    }
    for h in HANDOVERS:
        tag = "" if h == "history" else f" ({h})"
        out[f"Cheby2 scheduled{tag}"] = _trim(designs["iir table"].shape(
            v, FS, lengths, handover=h, fade=FADE, keep_distance=True))
        out[f"Cheby2 time-varying{tag}"] = _trim(lattice.shape(v, handover=h, fade=FADE,
                                                              keep_distance=True))
    return out


def _scenarios(crane: Crane2D) -> list[tuple[str, float, Hoist]]:
    out = []
    for direction, (l0, l1) in (("up", (LONG, SHORT)), ("down", (SHORT, LONG))):
        for speed in SPEEDS:
            out.append((direction, speed, Hoist(l0, l1, 0.0, abs(l1 - l0) / speed)))
    return out


def run(out: Path) -> list[Claim]:
    """Simulate every shaper at every hoist speed and direction; write the report into `out`."""
    started = time.perf_counter()
    crane = Crane2D(rope_length=LONG)
    designs = _designs(crane)
    runs: list[tuple[str, float, str]] = []
    commands, hoists = [], []
    for direction, speed, hoist in _scenarios(crane):
        for name, cmd in _commands(crane, hoist, designs).items():
            runs.append((direction, speed, name))
            commands.append(cmd)
            hoists.append(hoist)
    duration = max(c.size for c in commands) / FS + 8.0
    batch = simulate_crane_batch(crane, commands, fs=FS, rope=hoists, duration=duration)
    m = batch.metrics
    rows = []
    for k, (direction, speed, name) in enumerate(runs):
        rows.append({"direction": direction, "speed": speed, "shaper": name,
                     "residual_deg": math.degrees(float(m["residual_swing_x"][k])),
                     "peak_deg": math.degrees(float(m["max_swing_x"][k])),
                     "finish_s": float(m["finish_time"][k]),
                     "distance_m": float(batch.states[k, 0, -1])})
    for r in rows:
        base = next(x for x in rows if x["direction"] == r["direction"]
                    and x["speed"] == r["speed"] and x["shaper"] == "unshaped")
        r["delay_s"] = r["finish_s"] - base["finish_s"]
    check_err = _check_solver(crane, commands, hoists, batch, runs)
    claims = _claims_of(rows)
    write_text(out / "table.json", json.dumps(jsonable(rows), indent=2) + "\n")
    table_md = _table(rows, [*IMPULSE, "scheduled (immediate)", "time-varying (jacobian)",
                             *IIR])
    summary_md = _summary(rows)
    write_text(out / "table.md", table_md)
    handover_md = _summary(rows, tuple(f"Cheby2 {kind}{'' if h == 'history' else f' ({h})'}"
                                       for kind in ("scheduled", "time-varying")
                                       for h in HANDOVERS))
    transient_md = _transients(crane, designs)
    _figures(out, rows, designs, batch, runs)
    sections = [
        "## Setup", "",
        f"Crane of Noh & Park 1999 Table 1, nonlinear model, kinematic drive; X move "
        f"{DISTANCE:g} m at {V_MAX:g} m/s, {A_MAX:g} m/s^2, fs = {FS:g} Hz; the rope moves "
        f"between {SHORT:g} and {LONG:g} m ({_frequency(crane, LONG):.3f}-"
        f"{_frequency(crane, SHORT):.3f} Hz) from t = 0 at mean speeds {SPEEDS} m/s. Robust "
        f"impulse shaper {designs['robust'].duration:.3f} s; scheduled robust cells "
        + ", ".join(f"{c.low:.3f}-{c.high:.3f} m ({c.cost:.3f} s)"
                    for c in designs["table"].cells)
        + f". Batch RK4 against solve_ivp on one run: max angle difference {check_err:.2e} "
        "rad.", "",
        "## Residual swing [deg] per hoist direction and mean speed [m/s]", "", summary_md,
        "## Swing and delay per hoist (degrees, s)", "",
        "Residual: largest |thx| after the command ends; peak: during it; delay: trolley "
        "finish time less the unshaped move's; distance: where the trolley stops (1.5 m asked).",
        "", table_md,
        "## Hand-over strategies of the IIR shapers: residual swing [deg] (same runs)", "",
        handover_md,
        "## One switch between the band-stops of 1.0 m and 0.4 m (no hoist)", "",
        "The unhoisted move, switched from the 1.0 m band-stop to the 0.4 m one at one sample. "
        "Deviation: largest |y - y_new| after the switch over the peak speed (y_new: the new "
        "filter run from the start); jump: the step at the switch over the largest step of "
        "y_new; V: residual vibration ratio of the switched output at 0.4 m's frequency.", "",
        transient_md,
        "## Switching policy of the scheduled impulse shaper", "",
        "'scheduled' changes cell only where the command has been constant for the longest "
        "cell (the 'steady' policy: no jump); 'scheduled (immediate)' switches at the sample the "
        "rope enters a new cell. Residual swing [deg]:", "",
        _summary(rows, ("scheduled", "scheduled (immediate)")),
        "## Weighting of the time-varying impulse shaper", "",
        "'time-varying' shapes the velocity by the phase-domain convolution scaled to keep the "
        "distance (the default); 'time-varying (jacobian)' is the derivative of the shaped "
        "position (module docstring of inputshaping.tvshaping). Residual swing [deg]:", "",
        _summary(rows, ("time-varying", "time-varying (jacobian)")),
    ]
    _claims.write(out, "Shaping while hoisting (issue 12)", claims, sections)
    print(summary_md)
    print(f"hoisting: {_claims.summary(claims)}; wrote {out} in "
          f"{time.perf_counter() - started:.1f} s")
    return claims


def _check_solver(crane: Crane2D, commands: list, hoists: list, batch: Any,
                  runs: list) -> float:
    k = next(i for i, r in enumerate(runs) if r[2] == "time-varying" and r[0] == "up"
             and r[1] == max(SPEEDS))
    ref = simulate_crane(crane, commands[k], fs=FS, rope=hoists[k],
                         duration=(batch.time.size - 1) / FS + 1e-9)
    n = min(ref.time.size, batch.time.size)
    return float(np.max(np.abs(ref.angles[0, :n] - batch.states[k, 2, :n])))


def _claims_of(rows: list[dict[str, Any]]) -> list[Claim]:
    claims = []
    by = {(r["direction"], r["speed"], r["shaper"]): r for r in rows}
    scen = sorted({(r["direction"], r["speed"]) for r in rows})
    for family in ("impulse", "IIR"):
        robust_name = FIXED[family][2]
        for name in ADAPTIVE[family]:
            margins = [min(by[(*s, f)]["residual_deg"] for f in FIXED[family])
                       - by[(*s, name)]["residual_deg"] for s in scen]
            fails = [f"{d} {v:g} m/s" for (d, v), mg in zip(scen, margins, strict=True)
                     if mg <= 0]
            claims.append(Claim(
                f"{name} ({family}) leaves less residual swing than every fixed {family} "
                f"shaper at every hoist speed and direction: smallest margin [deg]",
                "expected > 0", min(margins), "> 0 in all 6 runs", min(margins) > 0,
                note="fails at " + ", ".join(fails) if fails else "", kind="target",
                unit="deg"))
            delays = [by[(*s, robust_name)]["delay_s"] - by[(*s, name)]["delay_s"]
                      for s in scen]
            claims.append(Claim(
                f"{name} ({family}) stops sooner than the robust {family} shaper: smallest "
                f"time saved [s]", "expected > 0", min(delays), "> 0 in all 6 runs",
                min(delays) > 0, kind="target", unit="s"))
    dist = max(abs(r["distance_m"] - DISTANCE) for r in rows)
    claims.append(Claim("every shaped move stops at the commanded distance: largest error [m]",
                        0.0, dist, "< 5 mm", dist < 5e-3, kind="target", unit="m"))
    return claims


def _transients(crane: Crane2D, designs: dict[str, Any]) -> str:
    from inputshaping.tvshaping import handover_transient

    old = designs["bandstop"](_frequency(crane, LONG))
    new = designs["bandstop"](_frequency(crane, SHORT))
    v = trapezoidal_velocity(DISTANCE, V_MAX, A_MAX, FS)
    x = np.concatenate([v, np.zeros(max(old.settle_window(1e-9), new.settle_window(1e-9)))])
    lines = ["| switch at | hand-over | deviation [-] | jump [-] | V [-] |",
             "|---|---|---|---|---|"]
    for at, what in ((0.3, "0.3 s (accelerating)"), (2.0, "2.0 s (cruising)")):
        for h in ("keep", "history", "reset", "bank", "crossfade"):
            t = handover_transient(old, new, x, round(at * FS), handover=h, fade=FADE,
                                   frequency=_frequency(crane, SHORT))
            lines.append(f"| {what} | {h} | {t.max_deviation:.4f} | {t.jump:.3f} | "
                         f"{t.residual:.4f} |")
    return "\n".join(lines) + "\n"


def _summary(rows: list[dict[str, Any]], names: tuple[str, ...] = (*IMPULSE, *IIR)) -> str:
    scen = [(d, v) for d in ("up", "down") for v in SPEEDS]
    by = {(r["direction"], r["speed"], r["shaper"]): r for r in rows}
    lines = ["| shaper | " + " | ".join(f"residual [deg], {d} at {v:g} m/s" for d, v in scen)
             + " | delay [s] |",
             "|---|" + "---|" * (len(scen) + 1)]
    for name in ("unshaped", *names):
        res = [by[(*s, name)]["residual_deg"] for s in scen]
        delays = [by[(*s, name)]["delay_s"] for s in scen]
        lines.append(f"| {name} | " + " | ".join(f"{x:.3f}" for x in res)
                     + f" | {min(delays):.2f}-{max(delays):.2f} |")
    return "\n".join(lines) + "\n"


def _table(rows: list[dict[str, Any]], names: list[str]) -> str:
    lines = ["| hoist | speed [m/s] | shaper | residual [deg] | peak [deg] | delay [s] | "
             "distance [m] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["shaper"] in names or r["shaper"] == "unshaped":
            lines.append(f"| {r['direction']} | {r['speed']:g} | {r['shaper']} | "
                         f"{r['residual_deg']:.3f} | {r['peak_deg']:.2f} | {r['delay_s']:.2f} | "
                         f"{r['distance_m']:.4f} |")
    return "\n".join(lines) + "\n"


def _plain_log_ticks(ax: Any) -> None:
    """Log y axis labelled 1, 2, 5, 10, ... (not 2x10^1, 6x10^0 on a short range)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:.3g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def _figures(out: Path, rows: list[dict[str, Any]], designs: dict[str, Any], batch: Any,
             runs: list) -> None:
    for key, label in (("residual_deg", "residual swing"), ("peak_deg", "peak swing")):
        for family, names in (("impulse", IMPULSE), ("iir", IIR)):
            def draw(ax: Any, names: tuple = names, key: str = key, label: str = label,
                     family: str = family) -> None:
                for i, name in enumerate(("unshaped", *names)):
                    for direction, style in (("up", "-"), ("down", "--")):
                        pts = [(r["speed"], r[key]) for r in rows
                               if r["shaper"] == name and r["direction"] == direction]
                        ax.plot(*zip(*pts, strict=True), style, marker="o", color=f"C{i}",
                                label=name if direction == "up" else None)
                # the line styles, named in the legend rather than in the axis label
                ax.plot([], [], "-", color="k", label="hoisting up, 1.0 -> 0.4 m")
                ax.plot([], [], "--", color="k", label="hoisting down, 0.4 -> 1.0 m")
                ax.set_xlabel("mean hoist speed [m/s]")
                ax.set_ylabel(f"{label} [deg]")
                ax.set_title(f"{label.capitalize()} of a 1 m move while hoisting, "
                             f"{'impulse' if family == 'impulse' else 'IIR (Chebyshev II)'} "
                             "shapers")
                _plain_log_ticks(ax)
            plot.save_figure(draw, out / f"{key.split('_')[0]}_{family}.png",
                             figsize=(9, 5), legend=True)
    k_of = {r: i for i, r in enumerate(runs)}

    def swing(axs: Any) -> None:
        # unshaped on top (tens of degrees), then the fixed and the adaptive shapers, each
        # panel on its own scale so that no more than three traces share one
        groups = (("unshaped",), FIXED["impulse"], ADAPTIVE["impulse"])
        colors = {name: f"C{i}" for i, name in enumerate(("unshaped", *IMPULSE))}
        for ax, names in zip(axs, groups, strict=True):
            for j, name in enumerate(names):
                k = k_of[("up", max(SPEEDS), name)]
                ax.plot(batch.time, np.degrees(batch.states[k, 2]), label=name, lw=1,
                        color=colors[name], ls=("-", "--", ":")[j])
            ax.set_ylabel("swing θx [deg]")
        axs[-1].set_xlabel("time [s]")
        axs[0].set_title(f"Swing while hoisting up at {max(SPEEDS):g} m/s (the move is along "
                         "X): unshaped, fixed, adaptive")
    plot.save_figure(swing, out / "swing_fastest_up.png", figsize=(8, 7.5), legend=True,
                     nrows=3)
    def schedule_map(ax: Any) -> None:
        plot_schedule(designs["table"], ax=ax)
        ax.set_xlabel("rope length [m] (the scheduling variable)")

    plot.save_figure(schedule_map, out / "schedule_zvd.png", figsize=(7, 4.5))
