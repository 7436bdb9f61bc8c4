"""Every shaper family a firmware runs, at one measured printer mode.

Identifies the first mode of one real Klipper resonance measurement (the Voron file of the
calibrate demo), puts a box around it (frequency +-10 %, damping from half to 1.5 times the
identified one: the drift of a printer between calibrations), and designs every family for it:
impulse shapers (ZV, MZV, ZVD, EI, 2-hump EI), negative ones (UM-ZV, UM-ZVD), the robust LP
with and without negative impulses, Kalico's six smoothers placed on the box and our
``smoother_for_box``. For each: duration, Klipper's max_accel (impulse or integral form), V at
the mode, the worst V over the box, and V at 2x and 3x the mode frequency and at the measured
second mode (the unmodelled-mode risk). Then the fit of the robust shaper to every firmware.
Writes ``families.md``/``families.json``, ``firmware.md``, ``kernels.png``, ``smoother_v.png``,
``claims.json`` and ``report.md``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from inputshaping._files import write_text
from inputshaping.reproduce._claims import Claim, write
from inputshaping.schema import jsonable

_FILE = "resonances_x_20220919_172212.csv"
_PAIRS = (("smooth_zv", "zv"), ("smooth_mzv", "mzv"), ("smooth_ei", "ei"),
          ("smooth_2hump_ei", "2hump_ei"))


def _mode() -> tuple[float, float, float | None, str]:
    """(frequency, damping, second mode's frequency or None, source) of the measured mode."""
    import inputshaping as ish
    from inputshaping.reproduce.calibrate import data_folder

    folder = data_folder()
    if folder is None or not (folder / _FILE).is_file():
        return 67.17, 0.0647, 106.2, "fallback values (the measurement file was not found)"
    modes = ish.identify(folder / _FILE).modes
    second = modes[1].frequency if len(modes) > 1 else None
    return modes[0].frequency, modes[0].damping, second, f"{folder / _FILE}"


def _row(family: str, shaper: Any, f0: float, z0: float, box: tuple[Any, Any], *,
         second: float | None) -> dict[str, Any]:
    import inputshaping as ish
    from inputshaping.firmware import max_accel_of
    from inputshaping.smoother_box import worst_vibration

    v = ish.residual_vibration
    return {"family": family, "name": shaper.name, "duration_ms": 1e3 * shaper.duration,
            "max_accel": max_accel_of(shaper), "v_mode": float(v(shaper, f0, z0)),
            "v_box": worst_vibration(shaper, *box)[0],
            "v_2x": float(v(shaper, 2 * f0, z0)), "v_3x": float(v(shaper, 3 * f0, z0)),
            "v_second": math.nan if second is None else float(v(shaper, second, z0))}


def _designs(f0: float, z0: float, box: tuple[Any, Any]) -> list[tuple[str, Any]]:
    import inputshaping as ish
    from inputshaping.smoother import KALICO_SMOOTHERS
    from inputshaping.smoother_box import place_smoother

    out: list[tuple[str, Any]] = [
        ("impulse", ish.zv(f0, z0)), ("impulse", ish.mzv(f0, z0)), ("impulse", ish.zvd(f0, z0)),
        ("impulse", ish.ei(f0, z0)), ("impulse", ish.ei(f0, z0, humps=2)),
        ("negative", ish.um_zv(f0, z0)), ("negative", ish.um_zvd(f0, z0)),
        ("robust LP", ish.robust(*box, 0.05, candidates=False).shaper),
        ("robust LP", _named(ish.robust(*box, 0.05, candidates=False, negative=True).shaper,
                             "ROBUST-NEG")),
    ]
    out += [("Kalico smoother", s) for s in (place_smoother(k, *box) for k in KALICO_SMOOTHERS)
            if s is not None]
    out.append(("our smoother", ish.smoother_for_box(*box)))
    return out


def _named(shaper: Any, name: str) -> Any:
    from inputshaping.shaper import Shaper

    return Shaper(shaper.amplitudes, shaper.times, name=name, design=shaper.design)


def _figures(out: Path, rows: list[tuple[str, Any]], f0: float, z0: float) -> None:
    import inputshaping as ish
    from inputshaping import plot
    from inputshaping.calibrate.klipper import klipper_shaper

    smoothers = [s for fam, s in rows if fam in ("Kalico smoother", "our smoother")]

    def kernels(ax: Any) -> None:
        for s in smoothers:
            t = np.linspace(0.0, s.duration, 401)
            ax.plot(1e3 * t, s.kernel(t) * s.duration, label=f"{s.name} ({1e3 * s.duration:.1f}"
                    " ms)")
        ax.set_xlabel("time [ms]")
        ax.set_ylabel("w(t) T (unit area over T)")
        ax.set_title(f"smoother kernels placed on the box around {f0:.1f} Hz")
        ax.grid(True, alpha=0.3)

    plot.save_figure(kernels, out / "kernels.png", legend=True, figsize=(7.5, 4.2))
    f = np.linspace(0.0, 4.0 * f0, 800)

    def curves(axs: Any) -> None:
        for ax, (smooth, name) in zip(axs, _PAIRS, strict=True):
            s = ish.smoother(smooth, f0)
            k = klipper_shaper(name, f0, 0.1)
            ax.plot(f / f0, s.vibration(f, z0), label=f"{smooth} at {f0:.1f} Hz")
            ax.plot(f / f0, ish.residual_vibration(k, f, z0), "--",
                    label=f"Klipper {name} at {f0:.1f} Hz")
            ax.axhline(0.05, color="0.5", lw=0.8)
            ax.set_ylabel("V")
            ax.set_ylim(0, 1.05)
            ax.grid(True, alpha=0.3)
        axs[-1].set_xlabel(f"mode frequency / {f0:.1f} Hz (damping {z0:.3f})")

    plot.save_figure(curves, out / "smoother_v.png", legend=True, figsize=(7.5, 9.0),
                     nrows=len(_PAIRS))


def _firmware(robust: Any, box: tuple[Any, Any]) -> list[dict[str, Any]]:
    from inputshaping.firmware import FIRMWARES, fit_firmware

    out = []
    for fw in FIRMWARES:
        fit = fit_firmware(robust, fw, box=box)
        n = getattr(fit.shaper, "n_impulses", None)
        out.append({"firmware": fw, "shaper": getattr(fit.shaper, "name", ""),
                    "impulses": n, "lines": " / ".join(fit.lines), **dict(fit.cost),
                    "note": fit.note})
    return out


def family_claims(by: Mapping[str, Mapping[str, Any]], kalico: Sequence[Mapping[str, Any]],
                  rrf: Mapping[str, Any]) -> list[Claim]:
    """The claims of the reproduction from its table rows (by shaper name) and the RRF fit.

    Parameters
    ----------
    by : mapping
        Rows of :func:`_row` by shaper name: ``"SMOOTH-BOX"``, ``"ZV"``, ``"UM-ZV"``,
        ``"ROBUST"`` and ``"ROBUST-NEG"`` are read.
    kalico : sequence of mapping
        The rows of Kalico's smoothers placed on the box (those that meet it).
    rrf : mapping
        The fit of the robust shaper to RepRapFirmware (``impulses``).

    Returns
    -------
    list of Claim
    """
    ours = by["SMOOTH-BOX"]
    shortest_kalico = min((r["duration_ms"] for r in kalico), default=math.nan)
    zv, um_zv = by["ZV"], by["UM-ZV"]
    robust, negative = by["ROBUST"], by["ROBUST-NEG"]
    return [
        Claim("our smoother meets the box", "<= 0.05", ours["v_box"], "<= 0.05",
              ours["v_box"] <= 0.05, kind="target"),
        Claim("our smoother is no longer than any Kalico smoother meeting the box",
              shortest_kalico, ours["duration_ms"], "<=",
              not ours["duration_ms"] > shortest_kalico, f"{len(kalico)} of 6 placed on the box",
              kind="target", unit="ms"),
        Claim("UM-ZV is shorter than ZV (2/3 undamped)", zv["duration_ms"],
              um_zv["duration_ms"], "<", um_zv["duration_ms"] < zv["duration_ms"],
              kind="finding", unit="ms"),
        Claim("the robust LP with negative impulses is shorter", robust["duration_ms"],
              negative["duration_ms"], "<", negative["duration_ms"] < robust["duration_ms"],
              kind="target", unit="ms"),
        Claim("negative shapers amplify a mode at 3 f more than ZV", zv["v_3x"], um_zv["v_3x"],
              ">", um_zv["v_3x"] > zv["v_3x"], "V(3f) of UM-ZV against ZV's", kind="finding"),
        Claim("the RRF fit has at most 5 impulses", 5, rrf["impulses"], "<= 5",
              (rrf["impulses"] or 99) <= 5, kind="target"),
    ]


def run(out: Path) -> None:
    """Design every family at the measured mode into ``out`` (tables, figures, claims)."""
    f0, z0, second, source = _mode()
    box = ((0.9 * f0, 1.1 * f0), (0.5 * z0, 1.5 * z0))
    designs = _designs(f0, z0, box)
    rows = [_row(fam, s, f0, z0, box, second=second) for fam, s in designs]
    write_text(out / "families.json", json.dumps(jsonable(rows), indent=2) + "\n")
    table = ["| family | shaper | duration [ms] | max_accel [mm/s²] | V at mode | worst V box | "
             "V at 2f | V at 3f | V at 2nd mode |", "|" + "---|" * 9]
    table += [f"| {r['family']} | {r['name']} | {r['duration_ms']:.2f} | {r['max_accel']:.0f} | "
              f"{r['v_mode']:.3g} | {r['v_box']:.3g} | {r['v_2x']:.3g} | {r['v_3x']:.3g} | "
              f"{r['v_second']:.3g} |" for r in rows]
    write_text(out / "families.md", "\n".join(table) + "\n")
    _figures(out, designs, f0, z0)
    by = {r["name"]: r for r in rows}
    robust = next(s for fam, s in designs if s.name == "ROBUST")
    fits = _firmware(robust, box)
    fw_table = ["| firmware | runs | impulses | V box before -> after | duration [ms] | "
                "max_accel | lines |", "|" + "---|" * 7]
    fw_table += [f"| {r['firmware']} | {r['shaper']} | {r['impulses'] or '-'} | "
                 f"{r['before']:.3g} -> {r['after']:.3g} | {1e3 * r['duration_before']:.2f} -> "
                 f"{1e3 * r['duration_after']:.2f} | {r['max_accel_before']:.0f} -> "
                 f"{r['max_accel_after']:.0f} | `{r['lines']}` |" for r in fits]
    write_text(out / "firmware.md", "\n".join(fw_table) + "\n")
    rrf = next(r for r in fits if r["firmware"] == "rrf")
    claims = family_claims(by, [r for r in rows if r["family"] == "Kalico smoother"], rrf)
    write(out, "Every shaper family at one measured mode", claims, [
        f"Mode identified from {source}: {f0:.2f} Hz, damping {z0:.4f}"
        + ("" if second is None else f"; second mode {second:.1f} Hz") + ". Box: "
        f"{box[0][0]:.2f}..{box[0][1]:.2f} Hz, damping {box[1][0]:.4f}..{box[1][1]:.4f}. "
        "V is eq. (1) (its integral form for a smoother); max_accel is Klipper's (smoothing "
        "0.12 mm at scv 5; its integral form for a kernel). Kalico's smoothers are designed "
        "at damping 0.1 and placed here at the shortest smoothing time meeting the box.",
        "", *table, "", "Fits of the robust shaper to each firmware:", "", *fw_table, "",
        "Figures: kernels.png (the smoother kernels), smoother_v.png (each Kalico smoother's V "
        "beside Klipper's impulse shaper of the same name at the same frequency)."])
