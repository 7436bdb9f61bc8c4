"""Noh and Park 1999, eq. (14) and Fig. 3: the Chebyshev II band-stop filter reproduced.

The paper designs a 4th-order Chebyshev II band-stop (20 dB, stop band 0.38-4.2 Hz) and prints
its coefficients rounded to one decimal (eq. 14), without the sampling period. This module

- searches, by computation, the sampling rates and the prewarping choice whose exact design
  rounds to the printed coefficients (and tests the literal all-pole reading of eq. 11);
- prints our exact coefficients next to the printed ones, rounded the same way;
- analyses the printed coefficients as a user of the paper would: poles, stability, DC gain,
  attenuation, and what their step response does when implemented as printed;
- finds how many decimals (transfer-function form vs second-order sections) keep the filter;
- draws Fig. 3 (FRF in dB vs Hz, stop band, pendulum frequencies for 0.4-1.0 m ropes).

:func:`run` writes the figures and ``eq14.md``/``eq14.json`` and returns the claims; the crane
reproduction (``noh1999``) merges them into its claims table.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from inputshaping import plot
from inputshaping._files import write_text
from inputshaping.iir import SosShaper, cheby2_bandstop, quantize
from inputshaping.iir.bandstop import digital_zpk
from inputshaping.reproduce._claims import REPORTED, Claim
from inputshaping.response import step_costs
from inputshaping.schema import jsonable
from inputshaping.sensitivity import residual_vibration

PAPER = "Noh & Park 1999"
PRINTED_B = (0.7, -2.8, 4.1, -2.8, 0.7)
PRINTED_A = (1.0, -3.3, 4.0, -2.3, 0.5)
ORDER, ATTENUATION_DB, BAND = 4, 20.0, (0.38, 4.2)
G = 9.81                                  # m/s^2: gives Table 1's 3.5018 rad/s at 0.8 m
ROPE_LENGTHS = (0.4, 0.6, 0.8, 1.0)
NOMINAL_FS = 100.0                        # T = 10 ms: the round period nearest the fit
FS_RANGE = (9.0, 1000.0)                  # sampling rates searched (Hz)


def pendulum_frequency(rope_length: float) -> float:
    """Small-swing pendulum frequency ``sqrt(g / l) / (2 pi)`` in Hz (eq. 9)."""
    return math.sqrt(G / rope_length) / (2 * math.pi)


def _all_pole(fs: float, prewarp: bool) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eq. (11) read literally: the Chebyshev II poles and no prototype zeros.

    The band-stop substitution then puts all four zeros at the band centre ``+-j w0``.
    """
    a = _design(fs, prewarp)[1]
    k = 2 * fs
    w = [k * math.tan(math.pi * f / fs) if prewarp else 2 * math.pi * f for f in BAND]
    w0 = math.sqrt(w[0] * w[1])
    zc = (k + 1j * w0) / (k - 1j * w0)
    num = np.real(np.poly([zc, zc, np.conj(zc), np.conj(zc)]))
    num *= np.sum(a) / np.sum(num)            # unit DC gain, as the paper's K
    return num, a


def _design(fs: float, prewarp: bool) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(b, a)`` of :func:`cheby2_bandstop` at rate `fs`, multiplied out from its roots.

    The search designs thousands of filters: from the roots, without the second-order sections
    and back, each costs a tenth; the coefficients agree with ``cheby2_bandstop(...).ba()`` to
    a few units of the last place (tests/test_iir.py).
    """
    z, p, k = digital_zpk(ORDER, ATTENUATION_DB, BAND, fs, prewarp=prewarp, k=2.0 * fs)
    return k * np.real(np.poly(z)), np.real(np.poly(p))


def coefficients(fs: float, prewarp: bool, reading: str = "cheby2") -> NDArray[np.float64]:
    """The nine non-trivial coefficients ``b0..b4, a1..a4`` of the design at rate `fs`."""
    b, a = _all_pole(fs, prewarp) if reading == "all-pole" else _design(fs, prewarp)
    return np.concatenate([b, a[1:]])


PRINTED = np.array([*PRINTED_B, *PRINTED_A[1:]])


def _matches(fs: float, prewarp: bool, reading: str) -> bool:
    return bool(np.all(np.round(coefficients(fs, prewarp, reading), 1) == PRINTED))


def consistent_rates(prewarp: bool, reading: str = "cheby2",
                     n: int = 2000) -> list[tuple[float, float]]:
    """Intervals of sampling rate (Hz) whose design rounds to eq. (14), edges to 1e-6 Hz."""
    fs = np.geomspace(*FS_RANGE, n)
    ok = np.array([_matches(f, prewarp, reading) for f in fs])
    out = []
    i = 0
    while i < n:
        if not ok[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and ok[j + 1]:
            j += 1

        def edge(good: float, bad: float) -> float:
            for _ in range(60):
                mid = 0.5 * (good + bad)
                good, bad = (mid, bad) if _matches(mid, prewarp, reading) else (good, mid)
                if abs(good - bad) < 1e-6:
                    break
            return good

        lo = edge(fs[i], fs[i - 1]) if i > 0 else fs[i]
        hi = edge(fs[j], fs[j + 1]) if j + 1 < n else fs[j]
        out.append((float(lo), float(hi)))
        i = j + 1
    return out


def best_fit(prewarp: bool, reading: str = "cheby2") -> tuple[float, float]:
    """Sampling rate minimizing the squared distance to the printed coefficients; (fs, rms)."""
    fs = np.geomspace(*FS_RANGE, 200)
    err = [float(np.sum((coefficients(f, prewarp, reading) - PRINTED) ** 2)) for f in fs]
    i = int(np.argmin(err))
    lo, hi = fs[max(i - 1, 0)], fs[min(i + 1, fs.size - 1)]
    res = optimize.minimize_scalar(
        lambda f: float(np.sum((coefficients(f, prewarp, reading) - PRINTED) ** 2)),
        bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return float(res.x), math.sqrt(float(res.fun) / PRINTED.size)


def search() -> dict[str, Any]:
    """Which sampling rates and prewarping choice (and reading of eq. 11) give eq. (14)."""
    rows = {}
    for reading in ("cheby2", "all-pole"):
        for prewarp in (True, False):
            fs_fit, rms = best_fit(prewarp, reading)
            at_nominal = np.round(coefficients(NOMINAL_FS, prewarp, reading), 1)
            rows[f"{reading}, prewarp={prewarp}"] = {
                "reading": reading, "prewarp": prewarp,
                "intervals_hz": consistent_rates(prewarp, reading),
                "best_fit_fs": fs_fit, "best_fit_rms": rms,
                "mismatches_at_100hz": int(np.sum(at_nominal != PRINTED)),
            }
    # eq. (13) with k = 1 and no prewarping: the design no longer depends on T at all
    k1 = cheby2_bandstop(ORDER, ATTENUATION_DB, BAND, NOMINAL_FS, prewarp=False,
                         bilinear_k=1.0)
    b, a = k1.ba()
    rows["k=1 without prewarp"] = {"coefficients": np.round(np.concatenate([b, a[1:]]), 1),
                                   "mismatches": int(np.sum(np.round(
                                       np.concatenate([b, a[1:]]), 1) != PRINTED))}
    return rows


def analyse_printed() -> dict[str, Any]:
    """Poles, stability, DC gain, attenuation and step response of eq. (14) as printed."""
    b, a = np.array(PRINTED_B), np.array(PRINTED_A)
    poles, zeros = np.roots(a), np.roots(b)
    printed = SosShaper.from_ba(b, a, NOMINAL_FS, name="eq. (14) as printed")
    freqs = [pendulum_frequency(r) for r in ROPE_LENGTHS]
    atten = -printed.frequency_response(freqs).db
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y = printed.shape(np.ones(1), tail=int(2 * NOMINAL_FS), allow_unstable=True)
    over = np.flatnonzero(np.abs(y) > 10.0)
    return {
        "poles": poles, "pole_radii": np.abs(poles), "zeros": zeros, "zero_radii": np.abs(zeros),
        "stable": bool(np.max(np.abs(poles)) < 1), "sum_b": float(b.sum()),
        "sum_a": float(a.sum()), "dc_gain": float(b.sum() / a.sum()),
        "attenuation_db_at_pendulum": atten, "pendulum_hz": freqs,
        "step_after_1s": float(y[int(NOMINAL_FS)]),
        "time_step_exceeds_10x": float(over[0] / NOMINAL_FS) if over.size else math.inf,
        "step": y,
    }


def digits_needed(exact: SosShaper) -> dict[str, Any]:
    """Fewest decimals that keep the filter stable, and within 1 dB / 1e-3 DC of the design."""
    freqs = [pendulum_frequency(r) for r in ROPE_LENGTHS]
    out: dict[str, Any] = {}
    for form in ("ba", "sos"):
        reports = [quantize(exact, decimals=d, form=form, frequencies=freqs)
                   for d in range(1, 16)]
        stable = [r.stable for r in reports]
        good = [r.stable and abs(r.dc_gain_error) < 1e-3
                and float(np.max(np.abs(r.attenuation_db - r.original_attenuation_db))) < 1.0
                for r in reports]

        def first_from(flags: list[bool]) -> int | None:
            for i in range(len(flags)):
                if all(flags[i:]):
                    return i + 1
            return None

        out[form] = {"stable_from": first_from(stable), "faithful_from": first_from(good),
                     "radius": [r.max_pole_radius for r in reports]}
    return out


def _fig3(out: Path, exact: SosShaper, printed: SosShaper) -> None:
    f = np.geomspace(0.02, exact.fs / 2, 4000)
    marks = {f"{r:g} m": pendulum_frequency(r) for r in ROPE_LENGTHS}

    def draw(ax: Any) -> None:
        exact.frequency_response(f).plot(ax=ax, band=BAND, marks=marks,
                                         marks_label="pendulum frequency (rope length)",
                                         label=f"designed, fs = {exact.fs:g} Hz")
        printed.frequency_response(f).plot(ax=ax, ls="--", color="0.3",
                                           label="eq. (14) as printed (unstable: formal)")
        ax.axhline(-ATTENUATION_DB, color="0.5", lw=0.6, ls=":",
                   label=f"-{ATTENUATION_DB:g} dB")
        ax.set_xscale("log")
        ax.set_ylim(-80, 10)
        ax.set_title("Fig. 3: FRF of the Chebyshev II band-stop (stop band shaded)")

    plot.save_figure(draw, out / "fig3_frf.png", legend=True, figsize=(8.0, 4.4))


def _fig_step(out: Path, exact: SosShaper, printed_step: NDArray[np.float64]) -> None:
    y = exact.shape(np.ones(1))

    def draw(ax: Any) -> None:
        ax.semilogy(np.arange(printed_step.size) / NOMINAL_FS, np.abs(printed_step),
                    label="eq. (14) as printed: |y|")
        ax.semilogy(np.arange(y.size) / exact.fs, np.abs(y), label="designed: |y|")
        ax.set_xlim(0, 2)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("|unit-step response| [-]")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title("Implemented as printed, eq. (14) diverges")

    plot.save_figure(draw, out / "printed_step.png", legend=True)


def _fig_poles(out: Path, exact: SosShaper, printed: dict[str, Any]) -> None:
    z, p, _ = exact.zpk()

    def draw(ax: Any) -> None:
        t = np.linspace(0, 2 * math.pi, 400)
        ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.8, label="|z| = 1")
        ax.plot(p.real, p.imag, "x", color="tab:blue", label="designed poles")
        ax.plot(z.real, z.imag, "o", mfc="none", color="tab:blue", label="designed zeros")
        ax.plot(printed["poles"].real, printed["poles"].imag, "x", color="tab:red",
                label="printed poles")
        ax.plot(printed["zeros"].real, printed["zeros"].imag, "o", mfc="none",
                color="tab:red", label="printed zeros")
        ax.set_aspect("equal")
        ax.set_xlabel("Re z [-]")
        ax.set_ylabel("Im z [-]")
        ax.grid(True, alpha=0.3)
        ax.set_title("Poles and zeros: designed filter and eq. (14) as printed")

    plot.save_figure(draw, out / "poles_zeros.png", legend=True)


def _fig_digits(out: Path, digits: dict[str, Any], printed_radius: float) -> None:
    def draw(ax: Any) -> None:
        d = np.arange(1, 16)
        curves = [np.array(digits[form]["radius"]) - 1 for form in ("ba", "sos")]
        for y, label in zip(curves, ("ours as b, a, rounded", "ours as SOS, rounded"),
                            strict=True):
            ax.plot(d, y, "o-", label=label)
        # the printed coefficients are not our design rounded to 1 decimal (2 digits differ)
        ax.plot([1], [printed_radius - 1], "s", color="tab:red", ms=7,
                label="eq. (14) as printed")
        ax.axhline(0.0, color="tab:red", lw=0.8, label="|z| = 1 (stability limit)")
        ax.set_yscale("symlog", linthresh=1e-4)
        low = min(float(np.min(c)) for c in curves)
        high = max(printed_radius - 1, *(float(np.max(c)) for c in curves))
        ax.set_ylim(3 * low, 3 * high)  # margins beyond the extreme points, never on the edge
        ax.set_xlabel("decimals kept [-]")
        ax.set_ylabel("largest pole radius - 1 [-] (> 0: unstable)\n"
                      "symlog: linear within +-1e-4")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title("Rounding the coefficients: the slowest pole against |z| = 1")
        ax.legend(fontsize=8, loc="upper right")  # inside: short labels, the plot keeps its width

    plot.save_figure(draw, out / "quantization.png", figsize=(7.6, 4.2))


def _fmt(values: Any) -> str:
    return ", ".join(f"{v:g}" for v in values)


def run(out: Path) -> list[Claim]:
    """Write the eq. (14) and Fig. 3 figures and tables into `out`; return the claims."""
    out = Path(out)
    found = search()
    fs_fit, _ = best_fit(True)
    exact = cheby2_bandstop(ORDER, ATTENUATION_DB, BAND, NOMINAL_FS)
    fitted = cheby2_bandstop(ORDER, ATTENUATION_DB, BAND, fs_fit)
    printed = analyse_printed()
    printed_filter = SosShaper.from_ba(PRINTED_B, PRINTED_A, NOMINAL_FS,
                                       name="eq. (14) as printed")
    digits = digits_needed(exact)
    costs = step_costs(exact)
    k_one = cheby2_bandstop(ORDER, ATTENUATION_DB, BAND, NOMINAL_FS, bilinear_k=1.0)
    band_f = np.linspace(*BAND, 4001)
    worst_band = float(np.max(exact.frequency_response(band_f).magnitude))
    v_pend = residual_vibration(exact, printed["pendulum_hz"])

    _fig3(out, exact, printed_filter)
    _fig_step(out, exact, printed["step"])
    _fig_poles(out, exact, printed)
    _fig_digits(out, digits, float(np.max(printed["pole_radii"])))

    claims = _eq14_claims(found, printed, exact=exact, fs_fit=fs_fit, digits=digits,
                          costs=costs, k_one=k_one, worst_band=worst_band, v_pend=v_pend)
    _write_eq14(out, found, printed, exact=exact, fitted=fitted, fs_fit=fs_fit, digits=digits,
                costs=costs)
    return claims


def _eq14_claims(found: dict[str, Any], printed: dict[str, Any], *, exact: SosShaper,
                 fs_fit: float, digits: dict[str, Any], costs: Any, k_one: SosShaper,
                 worst_band: float, v_pend: Any) -> list[Claim]:
    """The filter's claims: eq. (14) read back, its stability, the designed filter's numbers."""
    cheby = {k: v for k, v in found.items() if v.get("reading") == "cheby2"}
    freqs = printed["pendulum_hz"]
    intervals = cheby["cheby2, prewarp=True"]["intervals_hz"]
    intervals_nw = cheby["cheby2, prewarp=False"]["intervals_hz"]
    allpole = [v for k, v in found.items() if v.get("reading") == "all-pole"]
    names = [f"b{i}" for i in range(5)] + [f"a{i}" for i in range(1, 5)]
    at_100 = coefficients(NOMINAL_FS, True)
    off = [f"{n} = {c:.4f} -> {round(c, 1):g} (printed {p:g})"
           for n, c, p in zip(names, at_100, PRINTED, strict=True) if round(c, 1) != p]
    return [
        Claim("eq. (14) = 4th-order Chebyshev II band-stop, 20 dB, 0.38-4.2 Hz, rounded to "
              "1 decimal", f"b = [{_fmt(PRINTED_B)}], a = [{_fmt(PRINTED_A)}]",
              "all 9 coefficients match for fs in " + "; ".join(
                  f"{lo:.3f}-{hi:.3f} Hz" for lo, hi in intervals) + " (prewarped)",
              "every coefficient rounds to the printed digit", bool(intervals), PAPER,
              kind="paper"),
        Claim("sampling period (not printed), from the coefficients", "-",
              f"T = {1e3 / fs_fit:.3f} ms (least-squares fit, prewarped); T = 10 ms gives "
              f"{len(off)} of 9 off by one in the last digit: " + "; ".join(off),
              "consistent interval above", bool(intervals), PAPER, kind="finding"),
        Claim("prewarping choice, from the coefficients", "-",
              "not identifiable: unprewarped designs match too, for fs in " + "; ".join(
                  f"{lo:.3f}-{hi:.3f} Hz" for lo, hi in intervals_nw),
              REPORTED, True, PAPER, kind="finding"),
        Claim("eq. (13): k = 1 or 2/T", "either",
              f"same filter when prewarped (max sos difference "
              f"{float(np.max(np.abs(k_one.sos - exact.sos))):.1e}); without prewarping k = 1 "
              f"gives a T-independent filter with {found['k=1 without prewarp']['mismatches']} "
              "of 9 coefficients off", "sections within 1e-12",
              bool(np.allclose(k_one.sos, exact.sos, atol=1e-12)), PAPER, kind="paper"),
        Claim("eq. (11) read literally (all poles, no zeros) gives eq. (14)", "eq. (11)",
              "matches for fs in " + ("; ".join(f"{lo:.3f}-{hi:.3f} Hz" for r in allpole
                                                for lo, hi in r["intervals_hz"]) or "none"),
              "every coefficient rounds to the printed digit",
              any(r["intervals_hz"] for r in allpole),
              "a Chebyshev II also has zeros at +-j/cos((2k-1)pi/2N); rounding to one "
              "decimal hides the difference" if any(r["intervals_hz"] for r in allpole)
              else "the zeros of the Chebyshev II are needed", kind="finding"),
        Claim("eq. (14) as printed is a usable (stable) filter", "used in Figs. 4-8",
              f"UNSTABLE: real pole at z = {float(np.max(printed['pole_radii'])):.4f}; "
              f"unit step reaches {printed['step_after_1s']:.3g} after 1 s",
              "all |poles| < 1", printed["stable"], PAPER, kind="finding"),
        Claim("DC gain of eq. (14) as printed (a shaper must keep the distance: 1)", "-",
              printed["dc_gain"],
              "within 1e-9 of 1", abs(printed["dc_gain"] - 1) < 1e-9,
              f"by accident: sum b = {printed['sum_b']:.1f}, sum a = {printed['sum_a']:.1f}; "
              f"the exact sums are {float(np.sum(exact.ba()[1])):.1e}", kind="finding"),
        Claim("eq. (14) as printed attenuates the pendulum frequencies", "Fig. 3",
              [float(x) for x in printed["attenuation_db_at_pendulum"]],
              ">= 20 dB", bool(np.all(printed["attenuation_db_at_pendulum"] >= 20 - 1e-6)),
              "attenuation -20 log10 |H| of the formal |H| on the unit circle, at the pendulum "
              "frequencies of 0.4, 0.6, 0.8, 1.0 m", kind="paper", unit="dB"),
        Claim("designed filter: >= 20 dB over 0.38-4.2 Hz", "20 dB",
              -20 * math.log10(worst_band), ">= 20 dB - 1e-9",
              worst_band <= 0.1 * (1 + 1e-9), f"fs = {NOMINAL_FS:g} Hz; smallest attenuation "
              "in the band", kind="target", unit="dB"),
        Claim("pendulum frequencies for 0.4-1.0 m lie in the stop band", "Fig. 3",
              [round(f, 4) for f in freqs], "0.38 <= f <= 4.2 Hz",
              all(BAND[0] <= f <= BAND[1] for f in freqs), f"g = {G} m/s^2", kind="paper",
              unit="Hz"),
        Claim("residual vibration at those frequencies (designed filter)", "little swing",
              [float(v) for v in v_pend], "<= 0.1 (20 dB)", bool(np.all(v_pend <= 0.1)),
              "ratio definition |H(p)| (a fraction of the unshaped swing), undamped pendulum, "
              "0.4, 0.6, 0.8, 1.0 m", kind="target"),
        Claim("decimals needed for a stable filter: transfer function vs sections", "1 (ba)",
              [digits["ba"]["stable_from"], digits["sos"]["stable_from"]],
              "stable for every finer rounding", digits["ba"]["stable_from"] == 1,
              f"within 1 dB and 1e-3 DC from {digits['ba']['faithful_from']} (ba) / "
              f"{digits['sos']['faithful_from']} (sos) decimals", kind="finding",
              unit="decimals"),
        Claim("shaped unit step of the designed filter", "not discussed",
              f"undershoot {100 * costs.undershoot:.1f} %, overshoot "
              f"{100 * costs.overshoot:.1f} %, within 1 % after {costs.settling_1pct:.2f} s, "
              f"0.1 % after {costs.settling_01pct:.2f} s, mean delay {costs.mean_delay:.2f} s",
              REPORTED, True, "on a velocity command the shaped velocity briefly reverses",
              kind="finding"),
    ]



def _write_eq14(out: Path, found: dict[str, Any], printed: dict[str, Any], *,
                exact: SosShaper, fitted: SosShaper, fs_fit: float, digits: dict[str, Any],
                costs: Any) -> None:
    """``eq14.md`` and ``eq14.json``: the coefficients, the search, the printed filter."""
    def fmt(c: Any) -> str:
        return ", ".join(f"{x:.4f}" for x in c)

    rows = [("printed", PRINTED),
            (f"exact, fs = {NOMINAL_FS:g} Hz, prewarped", coefficients(NOMINAL_FS, True)),
            (f"exact, fs = {NOMINAL_FS:g} Hz, not prewarped", coefficients(NOMINAL_FS, False)),
            (f"exact, fs = {fs_fit:.3f} Hz (fit), prewarped", coefficients(fs_fit, True))]
    lines = ["# Eq. (14): the printed filter and ours", "",
             "Coefficients b0..b4, a1..a4 (a0 = 1): exact, and rounded to one decimal as "
             "printed.", "", "| design | exact [-] | rounded to 1 decimal [-] |", "|---|---|---|"]
    lines += [f"| {name} | {fmt(c)} | {_fmt(np.round(c, 1) + 0.0)} |" for name, c in rows]
    lines += ["", "## Search over the sampling rate", "",
              "| reading | prewarp | fs intervals reproducing eq. (14) [Hz] | best fit fs [Hz] "
              "| rms [-] | mismatches at 100 Hz [-] |", "|---|---|---|---|---|---|"]
    for v in found.values():
        if "reading" in v:
            iv = "; ".join(f"{lo:.4f}-{hi:.4f}" for lo, hi in v["intervals_hz"]) or "none"
            lines.append(f"| {v['reading']} | {v['prewarp']} | {iv} | {v['best_fit_fs']:.4f} | "
                         f"{v['best_fit_rms']:.2e} | {v['mismatches_at_100hz']} |")
    lines += ["", "## Eq. (14) as printed", "",
              f"- poles: {', '.join(f'{p:.4f}' for p in printed['poles'])} "
              f"(radii {_fmt(np.round(printed['pole_radii'], 4))}): "
              f"{'stable' if printed['stable'] else 'UNSTABLE'}",
              f"- zeros: {', '.join(f'{z:.4f}' for z in printed['zeros'])}",
              f"- DC gain {printed['dc_gain']:.6f} (sum b = {printed['sum_b']:.2f}, "
              f"sum a = {printed['sum_a']:.2f})",
              f"- unit step: {printed['step_after_1s']:.3g} after 1 s; |y| > 10 after "
              f"{printed['time_step_exceeds_10x']:.2f} s",
              f"- designed filter: largest pole radius {exact.max_pole_radius:.6f}, "
              f"sum of a = {float(np.sum(exact.ba()[1])):.3e}: poles this close to z = 1 make "
              "the expanded polynomial hypersensitive to rounding",
              f"- decimals for stability from then on: ba {digits['ba']['stable_from']}, "
              f"sos {digits['sos']['stable_from']}; faithful (1 dB, 1e-3 DC): ba "
              f"{digits['ba']['faithful_from']}, sos {digits['sos']['faithful_from']}",
              f"- fitted design (fs = {fitted.fs:.3f} Hz): stable {fitted.is_stable}"]
    write_text(out / "eq14.md", "\n".join(lines) + "\n")
    printed_json = {k: v for k, v in printed.items() if k != "step"}
    write_text(out / "eq14.json", json.dumps(jsonable(
        {"search": found, "printed": printed_json, "digits": digits,
         "step_costs": {"settling_1pct": costs.settling_1pct,
                        "settling_01pct": costs.settling_01pct,
                        "overshoot": costs.overshoot, "undershoot": costs.undershoot,
                        "mean_delay": costs.mean_delay}}), indent=2) + "\n")
