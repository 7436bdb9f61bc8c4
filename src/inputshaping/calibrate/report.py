"""What a calibration writes: figures, report.md, the shaper JSON and firmware snippets."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from inputshaping import _validation as check


def klipper_section(rated: Any, axis: str) -> str:
    """A Klipper ``[input_shaper]`` section for a Klipper-expressible candidate.

    Parameters
    ----------
    rated : Rated
        A candidate with ``klipper`` set.
    axis : {"x", "y", "z"}
        The axis.

    Returns
    -------
    str
    """
    k = rated.klipper
    if k is None:
        raise check.ParameterError(f"{rated.name} is not one of Klipper's shaper types")
    return (f"[input_shaper]\nshaper_type_{axis}: {k['shaper_type']}\n"
            f"shaper_freq_{axis}: {k['frequency']:.1f}\n"
            f"damping_ratio_{axis}: {k['damping']:.3f}\n")


def _plots(cal: Any, folder: Path) -> list[Path]:
    from inputshaping import plot
    from inputshaping.calibrate import klipper

    f, p = cal.frequency, cal.psd
    paths = []

    def spectrum(ax: Any) -> None:
        if cal.modes is not None:
            cal.modes.plot(ax=ax)
        else:
            ax.plot(f, p, color="k", label="PSD (Klipper-normalized)")
            ax.set_xlabel("frequency [Hz]")
            ax.set_ylabel("PSD")
        ax.set_title(f"{Path(cal.source).name}: spectrum and fitted modes")

    def after(ax: Any) -> None:
        ax.plot(f, p, color="k", lw=2, label="measured")
        for c in [cal.reference, cal.recommended, *cal.candidates[:6]]:
            v = np.max([klipper._vibration(c.shaper.amplitudes, c.shaper.times, f, z)
                        for z in klipper.TEST_DAMPINGS], axis=0)
            ax.plot(f, v * p, lw=1, label=f"{c.name} ({100 * c.vibration:.1f} %)")
        ax.axhline(p.max() / klipper.VIBRATION_REDUCTION, color="0.5", ls=":",
                   label="max / 20")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD x worst V over the test dampings")
        ax.legend(fontsize=7)

    floor = 1e-3  # % : the log axis shows a vibration of 0 at this floor

    def tradeoff(ax: Any) -> None:
        def pct(c: Any) -> float:
            return max(100 * c.vibration, floor)

        for j, c in enumerate(sorted(cal.candidates, key=lambda c: (pct(c), c.max_accel))):
            ax.plot(c.max_accel, pct(c), "o", color="C0", ms=4)
            # neighbours in the sorted order alternate above and below their point
            ax.annotate(c.name, (c.max_accel, pct(c)), fontsize=6, xytext=(3, 4 if j % 2 else -8),
                        textcoords="offset points")
        r, k = cal.recommended, cal.reference
        ax.plot(k.max_accel, pct(k), "s", color="C1", ms=9, mfc="none",
                label=f"Klipper's pick {k.name}")
        ax.plot(r.max_accel, pct(r), "*", color="C3", ms=14,
                label=f"recommended ({cal.firmware}) {r.name}")
        ax.set_yscale("log")
        ax.set_xlabel("Klipper's max_accel [mm/s²]")
        ax.set_ylabel(f"remaining vibration [%] (0 drawn at {floor:g} %)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)

    for name, draw in (("spectrum.png", spectrum), ("after.png", after),
                       ("tradeoff.png", tradeoff)):
        plot.save_figure(draw, folder / name)
        paths.append(folder / name)
    return paths


def _report(cal: Any) -> str:
    lines = [f"# Calibration of {Path(cal.source).name}", "",
             f"Firmware: {cal.firmware}. Recommended: **{cal.recommended.name}**. {cal.note}.",
             "", "Metrics are Klipper's formulas: remaining vibration (worst over the test "
             "dampings), smoothing at 5000 mm/s² and scv 5, max_accel for smoothing 0.12 mm. "
             "Band: width of V <= 5 % around the main mode (relative); box: worst V over the "
             "identified box.", "",
             "| candidate | vibration % | smoothing mm | max_accel | score | duration ms | "
             "impulses | band | box worst | firmware |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in cal.candidates:
        mark = " (rec.)" if c is cal.recommended else ""
        mark += " (Klipper)" if c is cal.reference else ""
        lines.append(f"| {c.name}{mark} | {100 * c.vibration:.2f} | {c.smoothing:.4f} | "
                     f"{c.max_accel:.0f} | {c.score:.3g} | {1000 * c.duration:.2f} | "
                     f"{c.n_impulses} | {c.band_width:.3f} | {c.box_worst:.3f} | "
                     f"{', '.join(c.firmware)} |")
    if cal.modes is not None:
        lines += ["", "Modes:", ""]
        lines += [f"- {m.frequency:.2f} Hz ({m.frequency_interval[0]:.2f}-"
                  f"{m.frequency_interval[1]:.2f}), damping {m.damping:.3f} "
                  f"({m.damping_interval[0]:.3f}-{m.damping_interval[1]:.3f}), {m.quality}"
                  for m in cal.modes.modes]
        lines += ["", f"Uncertainty: {cal.modes.uncertainty}"]
    lines += ["", "Files: spectrum.png, after.png, tradeoff.png, shaper.json, "
              "input_shaper.cfg, rrf.g (if 2-5 impulses), shaper.h.", ""]
    return "\n".join(lines)


def save(cal: Any, folder: str | os.PathLike[str], *, fs: float = 1000.0) -> list[Path]:
    """Write a calibration's files into an existing folder (see Calibration.save).

    Parameters
    ----------
    cal : Calibration
        The calibration.
    folder : path
        An existing folder.
    fs : float, optional
        Sampling rate of the C header (Hz).

    Returns
    -------
    list of Path
    """
    from inputshaping import export, schema
    from inputshaping._files import write_text

    out = Path(folder)
    if not out.is_dir():
        raise check.ParameterError(f"output folder does not exist: {out}")
    rate = check.positive("fs", fs)
    rec = cal.recommended
    texts = {"report.md": _report(cal), "shaper.json": schema.to_json(rec.shaper) + "\n",
             "shaper.h": export.c_header(rec.shaper, rate, "ISHAPE_CALIBRATED")}
    klipper_pick = rec if rec.klipper else min(
        (c for c in cal.candidates if c.klipper and c.vibration <= cal.reference.vibration
         + 0.001), key=lambda c: c.score, default=cal.reference)
    texts["input_shaper.cfg"] = klipper_section(klipper_pick, cal.axis)
    if "rrf" in rec.firmware:
        texts["rrf.g"] = export.rrf_command(rec.shaper) + "\n"
    paths = _plots(cal, out)
    for name, text in texts.items():
        write_text(out / name, text)
        paths.append(out / name)
    return paths
