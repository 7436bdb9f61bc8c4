"""Park, Lee and Lim 2002: the robust convolution (CV) input shaper, reproduced.

Every number comes from this library's own designs (:func:`~inputshaping.cv`,
:func:`~inputshaping.ei`) and, for Figs. 11-12, from a simulation of the damped mode
(:class:`~inputshaping.SecondOrder`, exact zero-order hold) whose residual is fitted with
:func:`~inputshaping.residual_amplitude` and shown next to
:func:`~inputshaping.residual_vibration`. The residual definition is eq. (1) of the paper
(``"eq1"``: shaped residual over that of an unshaped step applied at the shaper's last impulse);
the same-instant ratio ``|H(p)|`` is shown beside it.

Writes Figs. 1, 2, 4-12 as PNG, ``claims.json``, ``report.md`` (claims table, comparison of the
1-3 hump CV and EI shapers, simulated residuals, the shortest shaper for the whole +0..75 % box
with ``box_robust.png``) and ``comparison.json``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from inputshaping import impulse, plot
from inputshaping import sensitivity as sens
from inputshaping._files import write_text
from inputshaping.cv import cv
from inputshaping.protocol import AnyShaper
from inputshaping.reproduce import _claims
from inputshaping.reproduce._claims import Claim
from inputshaping.robust import robust as robust_design
from inputshaping.schema import jsonable
from inputshaping.shaper import discretize
from inputshaping.systems import SecondOrder, residual_amplitude

FREQUENCY, DAMPING, VTOL = 4.0, 0.03, 0.05
RISE = 1.75                       # Fig. 12: frequency and damping both 75 % higher
FS = 2000.0                       # simulation rate, Hz
SIM_TIME = 3.0                    # s simulated
SCALES = np.linspace(0.0, 2.0, 1601)


def _surface(shaper: AnyShaper) -> sens.SensitivitySurface:
    return sens.sensitivity_surface(shaper, np.linspace(0, 2 * FREQUENCY, 161),
                                    np.linspace(0, 2 * DAMPING, 81))


def _save_surface(shaper: AnyShaper, path: Path, title: str) -> None:
    surf = _surface(shaper)

    def draw(ax: Any) -> None:
        surf.plot(ax=ax, vtol=VTOL)
        ax.set_title(f"{title}: {plot.describe(shaper)}", fontsize=9)  # one title, one line
        ax.set_zlim(0, 100)

    plot.save_figure(draw, path, projection="3d", legend=True, figsize=(7.0, 4.8))


def _diagonal(shaper: AnyShaper) -> sens.SensitivityCurve:
    return sens.diagonal_curve(shaper, FREQUENCY, DAMPING, SCALES)


def simulate(shaper: AnyShaper, mode: SecondOrder) -> dict[str, Any]:
    """Step response of `mode` to the shaped (and unshaped) unit step, and the fitted residuals.

    The shaper is put on the simulation grid by :func:`~inputshaping.discretize` (split). The
    residual is fitted after the last tap; ``ratio`` divides it by the unshaped step's residual
    (same instant), ``eq1`` by that of an unshaped step delayed to the last impulse time (by the
    same split rule), which is eq. (1).
    """
    n = int(SIM_TIME * FS)
    step = np.ones(n)
    digital = discretize(shaper, FS)
    shaped = digital.shape(step)[:n]
    y = mode.simulate(shaped, FS)
    y0 = mode.simulate(step, FS)
    pos = shaper.duration * FS
    m = math.floor(pos)
    frac = pos - m
    delayed = np.zeros(n)
    delayed[m:] += 1.0 - frac
    delayed[m + 1:] += frac
    yd = mode.simulate(delayed, FS)
    start = (digital.max_delay + 1) / FS
    r_shaped = residual_amplitude(y, FS, start, mode)
    r_step = residual_amplitude(y0, FS, start, mode)
    r_delayed = residual_amplitude(yd, FS, start, mode)
    f, z = mode.frequency, mode.damping
    return {
        "t": np.arange(n) / FS, "y": y, "y_unshaped": y0,
        "simulated_eq1": r_shaped / r_delayed, "simulated_ratio": r_shaped / r_step,
        "residual_vibration_eq1": float(sens.residual_vibration(shaper, f, z)),
        "residual_vibration_ratio": float(sens.residual_vibration(shaper, f, z,
                                                                  definition="ratio")),
        "digital_eq1": float(sens.residual_vibration(digital, f, z)),
    }


def _metrics(shaper: AnyShaper) -> dict[str, Any]:
    band = sens.robust_band(shaper, FREQUENCY, DAMPING, VTOL, along="diagonal")
    return {
        "shaper": shaper.name, "impulses": shaper.n_impulses, "duration_s": shaper.duration,
        "V_nominal": float(sens.residual_vibration(shaper, FREQUENCY, DAMPING)),
        "V_plus75": float(sens.residual_vibration(shaper, RISE * FREQUENCY, RISE * DAMPING)),
        "band_diagonal_low": band.low_scale, "band_diagonal_high": band.high_scale,
        "band_diagonal": band.relative_width,
        "robust_area": sens.robust_area(shaper, (0, 2 * FREQUENCY), (0, 2 * DAMPING), VTOL),
    }


def _local_minima(shaper: AnyShaper, f0: float, z0: float) -> list[tuple[float, float]]:
    """Local minima of V along frequency at damping z0 up to 8 f0: (f / f0, V)."""
    from scipy.optimize import minimize_scalar

    f = np.linspace(0.2 * f0, 8 * f0, 4001)
    v = sens.residual_vibration(shaper, f, z0)
    i = np.flatnonzero((v[1:-1] < v[:-2]) & (v[1:-1] <= v[2:])) + 1
    out = []
    for j in i:
        res = minimize_scalar(lambda x: float(sens.residual_vibration(shaper, x, z0)),
                              bounds=(f[j - 1], f[j + 1]), method="bounded",
                              options={"xatol": 1e-9})
        out.append((float(res.x / f0), float(res.fun)))
    return out


def _step_design(out: Path, state: dict[str, Any]) -> None:
    """The shapers of the paper: ZV, ZVD, EI 1-3, CV 1-4 and the ZVs of the 1-hump CV."""
    state["zv"] = impulse.zv(FREQUENCY, DAMPING)
    state["zvd"] = impulse.zvd(FREQUENCY, DAMPING)
    state["ei"] = {h: impulse.ei(FREQUENCY, DAMPING, VTOL, h) for h in (1, 2, 3)}
    state["cv"] = {h: cv(FREQUENCY, DAMPING, h, VTOL) for h in (1, 2, 3, 4)}
    c1 = state["cv"][1].design["components"]
    state["zv_lo"] = impulse.zv(c1[0]["frequency"], c1[0]["damping"])
    state["zv_hi"] = impulse.zv(c1[1]["frequency"], c1[1]["damping"])


def _step_figs_1_2(out: Path, state: dict[str, Any]) -> None:
    """Figs. 1-2: the sensitivity curves and surfaces of ZV, ZVD and EI."""
    existing = [state["zv"], state["zvd"], state["ei"][1]]
    f = np.linspace(0, 2 * FREQUENCY, 801)

    def draw(ax: Any) -> None:
        for s in existing:
            sens.sensitivity_curve(s, f, DAMPING).plot(ax=ax, vtol=VTOL)
        ax.set_ylim(0, 100)
        ax.set_title(f"Fig. 1: sensitivity at damping {DAMPING:g}, f_n = {FREQUENCY:g} Hz")

    plot.save_figure(draw, out / "fig01_sensitivity_existing.png", legend=True)
    for s in existing:
        _save_surface(s, out / f"fig02_surface_{s.name}.png", f"Fig. 2: {s.name}")


def _step_fig_4(out: Path, state: dict[str, Any]) -> None:
    """Fig. 4: the product of the two ZV sensitivities is the 1-hump CV's."""
    lo, hi, c1 = state["zv_lo"], state["zv_hi"], state["cv"][1]

    def draw(ax: Any) -> None:
        for s, label in ((lo, "H' (ZV at low point)"), (hi, "H'' (ZV at high point)"),
                         (c1, "H' H'' (1-hump CV)")):
            _diagonal(s).plot(ax=ax, label=label, vtol=VTOL)
        ax.set_ylim(0, 100)
        ax.set_title("Fig. 4: the product of two ZV sensitivities (diagonal)")

    plot.save_figure(draw, out / "fig04_product.png", legend=True)


def _step_figs_5_6(out: Path, state: dict[str, Any]) -> None:
    """Figs. 5-6: the surfaces of the two ZVs and of the 1- and 2-hump CV."""
    for s, tag in ((state["zv_lo"], "low"), (state["zv_hi"], "high")):
        _save_surface(s, out / f"fig05_surface_ZV_{tag}.png", "Fig. 5")
    for h in (1, 2):
        _save_surface(state["cv"][h], out / f"fig06_surface_CV{h}.png", "Fig. 6")


def _step_fig_7(out: Path, state: dict[str, Any]) -> None:
    """Fig. 7: the 1-hump CV along the diagonal, its hump and its zeros."""
    c1 = state["cv"][1]

    def draw(ax: Any) -> None:
        _diagonal(c1).plot(ax=ax, vtol=VTOL)
        d = c1.design
        ax.plot(np.array(d["hump_frequencies"]) / FREQUENCY,
                100 * np.array(d["hump_heights"]), "o", label="hump")
        ax.plot(np.array(d["zeros"]) / FREQUENCY, [0] * len(d["zeros"]), "x",
                label="zeros (ZV design points)")
        ax.set_ylim(0, 40)
        ax.set_title(f"Fig. 7: 1-hump CV along the diagonal, k = {d['k'][0]:.4f}")

    plot.save_figure(draw, out / "fig07_cv1_diagonal.png", legend=True)


def _step_figs_8_9_10(out: Path, state: dict[str, Any]) -> None:
    """Figs. 8-10: the 3-hump CV, ZV's local minima, CV3 against EI3."""
    _save_surface(state["cv"][3], out / "fig08_surface_CV3.png",
                  f"Fig. 8: 3-hump CV at {FREQUENCY:g} Hz / {DAMPING:g}")
    zv = state["zv"]
    f = np.linspace(0, 8 * FREQUENCY, 2001)
    state["zv_minima"] = _local_minima(zv, FREQUENCY, DAMPING)

    def draw9(ax: Any) -> None:
        sens.sensitivity_curve(zv, f, DAMPING).plot(ax=ax)
        minima = np.array(state["zv_minima"])
        ax.plot(minima[:, 0] * FREQUENCY, 100 * minima[:, 1], "v", color="C3",
                label="local minima")
        ax.set_title(f"Fig. 9: ZV ({FREQUENCY:g} Hz, {DAMPING:g}) and its local minima")

    plot.save_figure(draw9, out / "fig09_zv_minima.png", legend=True)

    def draw10(ax: Any) -> None:
        for s in (state["cv"][3], state["ei"][3]):
            _diagonal(s).plot(ax=ax, vtol=VTOL)
        ax.axvline(RISE, color="0.6", lw=0.8, ls=":", label="+75 % (Fig. 12)")
        ax.set_ylim(0, 60)
        ax.set_title("Fig. 10: 3-hump CV vs 3-hump EI along the diagonal")

    plot.save_figure(draw10, out / "fig10_cv3_vs_ei3.png", legend=True)


def _step_figs_11_12(out: Path, state: dict[str, Any]) -> None:
    """Figs. 11-12: step responses at the nominal mode and at +75 %."""
    state["sim"] = {}
    for tag, scale in (("nominal", 1.0), ("plus75", RISE)):
        mode = SecondOrder(scale * FREQUENCY, scale * DAMPING)
        sims = {s.name: simulate(s, mode) for s in (state["cv"][3], state["ei"][3])}
        state["sim"][tag] = {"mode": (mode.frequency, mode.damping), **sims}
        fig = "11" if tag == "nominal" else "12"

        def draw(ax: Any, sims=sims, mode=mode, fig=fig) -> None:
            first = next(iter(sims.values()))
            ax.plot(first["t"], first["y_unshaped"], color="0.7", lw=0.8, label="unshaped")
            for name, r in sims.items():
                ax.plot(r["t"], r["y"], label=f"{name}: residual "
                        f"{100 * r['simulated_eq1']:.1f} % (eq. 1)")
            ax.set_xlabel("time [s]")
            ax.set_ylabel("response to a unit step [-]")
            ax.grid(True, alpha=0.3)
            ax.set_title(f"Fig. {fig}: step response, {mode.frequency:g} Hz, "
                         f"damping {mode.damping:g}")

        plot.save_figure(draw, out / f"fig{fig}_response_{tag}.png", legend=True)


def _step_comparison(out: Path, state: dict[str, Any]) -> None:
    """The comparison table (``comparison.json``) of CV and EI, 1-3 humps."""
    rows = [_metrics(state[kind][h]) for h in (1, 2, 3) for kind in ("cv", "ei")]
    state["rows"] = rows
    write_text(out / "comparison.json", json.dumps(jsonable(rows), indent=2) + "\n")


def _step_beyond(out: Path, state: dict[str, Any]) -> None:
    """Beyond the paper: the shortest shaper for the box nominal .. +75 %."""
    # the paper's scenario as a box: the mode anywhere from nominal to +75 % together
    state["box"] = robust_design((FREQUENCY, RISE * FREQUENCY), (DAMPING, RISE * DAMPING),
                                 VTOL)
    plot.save_figure(lambda ax: state["box"].plot(ax=ax), out / "box_robust.png",
                     legend=True)


def run(out: Path) -> None:
    """Write the figures, ``claims.json``, ``report.md`` and ``comparison.json`` into `out`."""
    out = Path(out)
    state: dict[str, Any] = {}
    steps: list[tuple[str, Callable[[Path, dict[str, Any]], None]]] = [
        ("designs", _step_design), ("Figs. 1-2", _step_figs_1_2), ("Fig. 4", _step_fig_4),
        ("Figs. 5-6", _step_figs_5_6), ("Fig. 7", _step_fig_7),
        ("Figs. 8-10", _step_figs_8_9_10), ("Figs. 11-12 (simulation)", _step_figs_11_12),
        ("comparison table", _step_comparison), ("box design", _step_beyond)]
    with tqdm(steps, desc="park2002", unit="step", leave=False) as bar:
        for label, step in bar:
            bar.set_postfix_str(label)
            step(out, state)
    claims = _claims_table(state)
    _claims.write(out, "Park, Lee and Lim 2002: robust convolution (CV) input shaper", claims,
                  _sections(state))
    print(f"park2002: {_claims.summary(claims)}; wrote figures and report to {out}")


def _claims_table(state: dict[str, Any]) -> list[Claim]:
    c1, c3 = state["cv"][1], state["cv"][3]
    comps = c1.design["components"]
    claims = []
    for comp, (f_p, z_p), side in ((comps[0], (3.4, 0.025), "low"),
                                   (comps[1], (4.6, 0.035), "high")):
        ours = (round(comp["frequency"], 4), round(comp["damping"], 5))
        claims.append(Claim(
            f"1-hump CV (5 % hump): {side} ZV design point (Hz, damping)", (f_p, z_p), ours,
            "paper rounds: +-0.05 Hz, +-0.0025",
            abs(ours[0] - f_p) <= 0.05 and abs(ours[1] - z_p) <= 0.0025,
            f"k = {c1.design['k'][0]:.5f}", kind="paper", unit=("Hz", "")))
    paper_pair = impulse.zv(3.4, 0.025) @ impulse.zv(4.6, 0.035)
    s = np.linspace(0.85, 1.15, 30001)
    hump = float(sens.residual_vibration(paper_pair, s * FREQUENCY, s * DAMPING).max())
    claims.append(Claim(
        "the paper's rounded ZV pair (3.4 Hz/0.025, 4.6 Hz/0.035) has a 5 % hump (diagonal)",
        0.05, round(hump, 5), "+-0.005", abs(hump - 0.05) <= 0.005,
        f"V as a fraction; our solved design has {c1.design['hump_heights'][0]:.6f}",
        kind="paper"))
    sim = state["sim"]
    for name, paper in (("CV3", 0.05), ("EI3", 0.05)):
        r = sim["nominal"][name]
        claims.append(Claim(
            f"{name} leaves 5 % residual at the nominal system (simulated, eq. 1)", paper,
            round(r["simulated_eq1"], 5), "+-0.005", abs(r["simulated_eq1"] - paper) <= 0.005,
            f"V as a fraction; residual_vibration {r['residual_vibration_eq1']:.5f}",
            kind="paper"))
    for name, paper, tol in (("EI3", 0.34, 0.02), ("CV3", 0.05, 0.005)):
        r = sim["plus75"][name]
        claims.append(Claim(
            f"{name} residual when frequency and damping rise 75 % (7 Hz, 0.0525; simulated, "
            "eq. 1)", paper, round(r["simulated_eq1"], 5), f"+-{tol:g}",
            abs(r["simulated_eq1"] - paper) <= tol,
            f"V as a fraction; residual_vibration {r['residual_vibration_eq1']:.5f}; "
            f"same-instant ratio {r['simulated_ratio']:.4f}", kind="paper"))
    heights = c3.design["hump_heights"]
    claims.append(Claim(
        "3-hump CV: the high-frequency outer hump is smaller than the low-frequency one",
        "smaller", f"{heights[2]:.5f} vs {heights[0]:.5f}", "high < low",
        heights[2] < heights[0], "hump heights V as fractions", kind="paper"))
    band = sens.robust_band(c3, FREQUENCY, DAMPING, VTOL, along="diagonal")
    low_width, high_width = 1 - band.low_scale, band.high_scale - 1
    claims.append(Claim(
        "3-hump CV: the stop band (V <= 5 %, diagonal) is wider on the high-frequency side",
        "wider", f"{high_width:.4f} vs {low_width:.4f} of f_n", "high > low",
        high_width > low_width, kind="paper"))
    minima = [x for x, _ in state["zv_minima"]]
    odd = [m for m in minima if m > 1.5][:2]
    claims.append(Claim(
        "ZV sensitivity has local minima at odd multiples (3, 5) of its design frequency",
        (3.0, 5.0), tuple(round(m, 4) for m in odd), "+-2 %",
        len(odd) == 2 and abs(odd[0] / 3 - 1) <= 0.02 and abs(odd[1] / 5 - 1) <= 0.02,
        "along frequency at the design damping; minima, not zeros, when damped",
        kind="paper", unit="x f_n"))
    rows = {r["shaper"]: r for r in state["rows"]}
    claims.append(Claim(
        "3-hump EI has a narrower stop band than 3-hump CV along the diagonal (Fig. 10)",
        "narrower", f"{rows['EI3']['band_diagonal']:.4f} vs {rows['CV3']['band_diagonal']:.4f}",
        "EI < CV", rows["EI3"]["band_diagonal"] < rows["CV3"]["band_diagonal"],
        "band widths as fractions of f_n", kind="paper"))
    zvd, ei1 = state["zvd"], state["ei"][1]
    band_zvd = sens.robust_band(zvd, FREQUENCY, DAMPING, VTOL).relative_width
    band_ei = sens.robust_band(ei1, FREQUENCY, DAMPING, VTOL).relative_width
    claims.append(Claim(
        "ZVD and 1-hump EI have the same length; EI's stop band (along frequency) is wider",
        "same, wider", f"{zvd.duration:.5f} vs {ei1.duration:.5f} s; {band_ei:.4f} vs "
        f"{band_zvd:.4f} of f_n", "durations within 1 %, EI band wider",
        abs(zvd.duration / ei1.duration - 1) <= 0.01 and band_ei > band_zvd, kind="paper"))
    for tag in ("nominal", "plus75"):
        for name in ("CV3", "EI3"):
            r = sim[tag][name]
            gap = abs(r["simulated_eq1"] - r["residual_vibration_eq1"])
            claims.append(Claim(
                f"simulation agrees with residual_vibration ({name}, {tag})", "(consistency)",
                f"{r['simulated_eq1']:.6f} vs {r['residual_vibration_eq1']:.6f}", "+-1e-3",
                gap <= 1e-3, f"V as fractions; digital shaper at {FS:g} Hz: "
                f"{r['digital_eq1']:.6f}", kind="target"))
    return claims


def _sections(state: dict[str, Any]) -> list[str]:
    c = state["cv"]
    lines = ["## Residual definition", "",
             "V is eq. (1) of the paper: the residual of the shaped response over that of an "
             "unshaped step applied at the shaper's last impulse time (`definition=\"eq1\"`). "
             "The same-instant ratio |H(p)| (`\"ratio\"`) is larger by exp(z w t_n) for a "
             "damped mode; both are shown for the simulation.", "",
             "## CV designs (k solved by root finding; humps measured along the diagonal)", "",
             "| shaper | k [-] | ZV design points [Hz / -] | hump heights [-] | "
             "solver residual [-] |",
             "|---|---|---|---|---|"]
    for s in c.values():
        d = s.design
        pts = ", ".join(f"{p['frequency']:.4f} / {p['damping']:.5f}" for p in d["components"])
        lines.append(f"| {s.name} | {', '.join(f'{k:.6f}' for k in d['k'])} | {pts} | "
                     f"{', '.join(f'{x:.6f}' for x in d['hump_heights'])} | "
                     f"{d['residual']:.1e} |")
    lines += ["", "## CV vs EI (1-3 humps)", "",
              f"V at the nominal ({FREQUENCY:g} Hz, {DAMPING:g}) and at +75 % "
              f"({RISE * FREQUENCY:g} Hz, {RISE * DAMPING:g}); band = contiguous range of the "
              "scale s with V <= 5 % along the diagonal (width as a fraction of f_n); robust "
              "area = fraction of [0, 2 f_n] x [0, 2 z_n] with V <= 5 %.", "",
              "| shaper | impulses [-] | duration [s] | V nominal [-] | V +75 % [-] | "
              "band, scale s [-] | band width [-] | robust area [-] |",
              "|---|---|---|---|---|---|---|---|"]
    for r in state["rows"]:
        lines.append(f"| {r['shaper']} | {r['impulses']} | {r['duration_s']:.4f} | "
                     f"{r['V_nominal']:.4f} | {r['V_plus75']:.4f} | "
                     f"{r['band_diagonal_low']:.3f}-{r['band_diagonal_high']:.3f} | "
                     f"{r['band_diagonal']:.3f} | {r['robust_area']:.3f} |")
    lines += ["", "## Simulation (Figs. 11-12)", "",
              f"Unit step shaped by the shaper put on a {FS:g} Hz grid (split), exact ZOH "
              "simulation of the mode, residual fitted after the last tap by "
              "`residual_amplitude`.", "",
              "| system | shaper | simulated (eq. 1) [-] | residual_vibration (eq. 1) [-] | "
              "digital shaper (eq. 1) [-] | simulated ratio [-] | residual_vibration ratio [-] |",
              "|---|---|---|---|---|---|---|"]
    for tag, sims in state["sim"].items():
        f, z = sims["mode"]
        for name in ("CV3", "EI3"):
            r = sims[name]
            lines.append(f"| {tag} ({f:g} Hz, {z:g}) | {name} | {r['simulated_eq1']:.6f} | "
                         f"{r['residual_vibration_eq1']:.6f} | {r['digital_eq1']:.6f} | "
                         f"{r['simulated_ratio']:.6f} | {r['residual_vibration_ratio']:.6f} |")
    box = state["box"]
    lines += ["", "## Beyond the paper: the shortest shaper for the whole +0..75 % box", "",
              f"Box: {FREQUENCY:g}-{RISE * FREQUENCY:g} Hz x damping {DAMPING:g}-"
              f"{RISE * DAMPING:g}, V <= {VTOL:g} (eq. 1). {box.message}.", "",
              "| shaper | meets | duration [s] | worst V in box [-] |", "|---|---|---|---|",
              f"| robust() | {'yes' if box.meets else 'no'} | {box.duration:.4f} | "
              f"{box.max_residual:.4f} |"]
    lines += [f"| {cand.name} (best placement) | {'yes' if cand.meets else 'no'} | "
              f"{cand.duration:.4f} | {cand.max_residual:.4f} |" for cand in box.candidates]
    return lines
