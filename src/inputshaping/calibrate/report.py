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


_GLOSSARY = [
    ("vibration", "Klipper's remaining vibration: the share of the measured resonance (above "
     "max/20 of the spectrum) left after shaping, worst over the test dampings 0.075, 0.1, "
     "0.15 and over the files"),
    ("allowance", "Klipper's pick's vibration + 0.1 percentage point: no candidate above it "
     "is recommended"),
    ("drift ±%", "shift_tolerance: how far the resonance may move (the spectrum stretched in "
     "frequency by up to this fraction either way) with the vibration still within the "
     "allowance; the recommendation never holds less than Klipper's pick"),
    ("vib. if drifted", "the worst vibration when the resonance moves by the expected drift "
     "(below)"),
    ("max_accel", "Klipper's suggested max_accel (mm/s²): the largest acceleration smoothing "
     "at most 0.12 mm at square corner velocity 5 mm/s"),
    ("score", "Klipper's score smoothing x (vib^1.5 + 0.2 vib + 0.01): lower is better; Klipper "
     "chooses by it"),
    ("klipper:<type>", "one of Klipper's shaper types fitted by Klipper's rule at damping 0.1; "
     "@z: fitted at the identified damping instead"),
    ("MZV, EI, EI2, CV, CV2", "exact designs at the identified main mode"),
    ("ROBUST", "the shortest shaper keeping V <= 5 % over the identified frequency x damping "
     "box"),
    ("LP", "a shaper designed by linear programming for this spectrum only (fastest, fitted "
     "to this measurement)"),
    ("LP-drift", "the least-smoothing LP that vibrates no more than Klipper's pick (+ 0.1 pp) "
     "wherever the resonance may move within ±drift (below), and within the allowance "
     "wherever Klipper's pick is"),
    ("vs Klipper if moved pp", "drift_excess: the most the candidate vibrates above Klipper's "
     "pick on the spectrum stretched by up to ±drift (percentage points); the recommendation "
     "is at most 0.1"),
    ("band %", "width of the band around the main mode where V <= 5 % at its damping, in % of "
     "its frequency"),
    ("box worst %", "the worst V (eq. 1) over the identified box of each mode"),
]


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.2f}"


def _curve(shaper: Any, f: Any) -> Any:
    from inputshaping.calibrate import klipper

    return np.max([klipper.batch_vibration(shaper.amplitudes, shaper.times, f, z)
                   for z in klipper.TEST_DAMPINGS], axis=0)


_PSD_LABEL = "Klipper-normalized PSD [(mm/s²)²/Hz²]"


def _plots(cal: Any, folder: Path) -> list[Path]:
    from inputshaping import plot
    from inputshaping.calibrate import klipper

    spectra = cal.spectra or ((cal.frequency, cal.psd),)
    top = 1.05 * max(float(p.max()) for _, p in spectra)
    paths = []

    def measured(ax: Any) -> None:
        for i, (f, p) in enumerate(spectra):
            label = "measured" if len(spectra) == 1 else Path(cal.sources[i]).name
            ax.plot(f, p, color="k" if len(spectra) == 1 else f"C{i}", lw=1.5, label=label)
        ax.axhline(max(float(p.max()) for _, p in spectra) / klipper.VIBRATION_REDUCTION,
                   color="0.5", ls=":", label="max / 20 (Klipper ignores what lies below)")
        ax.set_xlim(0, klipper.MAX_FREQUENCY)
        ax.set_ylim(0, top)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(_PSD_LABEL)

    def spectrum(ax: Any) -> None:
        measured(ax)
        if cal.modes is not None:
            for m in cal.modes.modes:
                ax.axvspan(*m.frequency_interval, color="C3", alpha=0.25)
                ax.axvline(m.frequency, color="C3", lw=0.8,
                           label=f"mode {m.frequency:.1f} Hz (interval shaded)")
        ax.set_title("spectrum and identified modes")

    def after(ax: Any) -> None:
        measured(ax)
        shown = [(cal.reference, "C1", f"after Klipper's pick {cal.reference.name}")]
        shown.append((cal.recommended, "C3", f"after the recommendation {cal.recommended.name}"))
        if cal.fastest is not None and cal.fastest is not cal.recommended:
            shown.append((cal.fastest, "C2", f"after the fastest {cal.fastest.name}"))
        seen = set()
        for c, color, label in shown:
            if c.name in seen:
                continue
            seen.add(c.name)
            worst = np.max([np.interp(spectra[0][0], f, _curve(c.shaper, f) * p)
                            for f, p in spectra], axis=0)
            ax.plot(spectra[0][0], worst, color=color, lw=1.2,
                    label=f"{label} ({100 * c.vibration:.2f} %)")
        ax.set_title("PSD x worst V over the test dampings (what the shaper leaves)")

    floor = 1e-3  # % : the log axis shows a vibration of 0 at this floor

    def tradeoff(ax: Any) -> None:
        def pct(c: Any) -> float:
            return max(100 * c.vibration, floor)

        named = {cal.reference.name, cal.recommended.name}
        if cal.fastest is not None:
            named.add(cal.fastest.name)
        for c in cal.candidates:
            ax.plot(c.max_accel, pct(c), "o", ms=4, color="C0" if c.klipper else "0.5")
        # numbers at the points, names in the legend: labels never pile up
        labelled = sorted((c for c in cal.candidates if c.name in named
                           or (c.klipper and "@" not in c.name)), key=lambda c: -c.max_accel)
        for j, c in enumerate(labelled, 1):
            ax.annotate(str(j), (c.max_accel, pct(c)), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
            ax.plot([], [], " ", label=f"{j}: {c.name}, drift ±{100 * c.shift_tolerance:.1f} %")
        r, k = cal.recommended, cal.reference
        ax.plot(k.max_accel, pct(k), "s", color="C1", ms=10, mfc="none",
                label=f"Klipper's pick {k.name}")
        ax.plot(r.max_accel, pct(r), "*", color="C3", ms=14,
                label=f"recommended ({cal.firmware}) {r.name}")
        ax.axhline(100 * cal.allowance, color="C3", ls="--", lw=0.8,
                   label="allowance: Klipper's pick + 0.1 pp")
        ax.set_yscale("log")
        ax.set_xlabel("Klipper's max_accel [mm/s²]")
        ax.set_ylabel(f"remaining vibration [%] (0 drawn at {floor:g} %)")
        ax.set_title("each candidate (blue: Klipper's types); drift: shift_tolerance")
        ax.grid(True, which="both", alpha=0.3)

    for name, draw in (("spectrum.png", spectrum), ("after.png", after),
                       ("tradeoff.png", tradeoff)):
        plot.save_figure(draw, folder / name, legend=True, figsize=(10.0, 4.8))
        paths.append(folder / name)
    return paths


def _moved(cal: Any) -> str:
    """How far the main frequency moved between the given files, in words."""
    modes = cal.modes
    if modes is None or not modes.repeats:
        return ""
    fs = np.array([r.main.frequency for r in modes.repeats])
    spread = (fs.max() - fs.min()) / np.median(fs)
    return (f"Between the {fs.size} files the main mode's frequency moved "
            f"{fs.min():.1f}-{fs.max():.1f} Hz ({100 * spread:.1f} % of its median). ")


def _report(cal: Any) -> str:
    r, k, fast = cal.recommended, cal.reference, cal.fastest
    files = ", ".join(Path(s).name for s in cal.sources) or Path(cal.source).name
    lines = [f"# Calibration of axis {cal.axis}: {files}", "",
             f"Firmware: {cal.firmware}. Klipper rule {cal.klipper_rule} replayed for Klipper's "
             f"pick ({k.name} at {k.klipper['frequency']:.1f} Hz)."
             if k.klipper else f"Firmware: {cal.firmware}. Klipper rule {cal.klipper_rule}.", "",
             f"**Recommended: {r.name}**, because: {cal.note}.", ""]
    if fast is not None and fast is not r:
        lines += [f"The fastest shaper within the allowance on these files only is {fast.name} "
                  f"(max_accel {fast.max_accel:.0f} mm/s²), but it holds a drift of only "
                  f"±{100 * fast.shift_tolerance:.2f} % and leaves {_pct(fast.drift_vibration)} % "
                  f"if the resonance moves by ±{100 * cal.shift:.1f} % (the recommendation: "
                  f"{_pct(r.drift_vibration)} %). `--aggressive` recommends it.", ""]
    main = cal.modes.main if cal.modes is not None else None
    drift = _moved(cal)
    if main is not None:
        lo, hi = main.frequency_interval
        drift += (f"The identified main mode is {main.frequency:.2f} Hz (interval "
                  f"{lo:.2f}-{hi:.2f} Hz). ")
    lines += [drift + f"Expected drift of the resonance: ±{100 * cal.shift:.1f} % (the larger of "
              "the interval's half width and the run-to-run repeatability measured on "
              "repeats minutes apart). The recommendation holds the allowance over "
              f"±{100 * r.shift_tolerance:.2f} % (shift_tolerance), Klipper's pick over "
              f"±{100 * k.shift_tolerance:.2f} %. Drift the recommendation is held to "
              f"Klipper's pick over: ±{100 * cal.drift:.1f} % (at least DRIFT, 10 %: how far "
              "the resonance moved between measurements of one axis on the shared data).", ""]
    if len(cal.sources) > 1:
        lines += ["One shaper for all files (the worst of them counts):", "",
                  "| file | vibration % (recommended) | vibration % (Klipper's pick) |",
                  "|---|---|---|"]
        lines += [f"| {Path(s).name} | {_pct(v)} | {_pct(kv)} |" for s, v, kv in
                  zip(cal.sources, r.per_measurement, k.per_measurement, strict=True)]
        lines.append("")
    lines += [f"Allowance: {_pct(cal.allowance)} %.", "",
              "| candidate | vibration % | vib. if drifted % | drift ±% | vs Klipper if moved "
              "pp | max_accel | smoothing mm | score | duration ms | impulses | band % | "
              "box worst % | firmware |", "|" + "---|" * 13]
    for c in cal.candidates:
        mark = " (recommended)" if c is r else ""
        mark += " (Klipper's pick)" if c is k else ""
        lines.append(f"| {c.name}{mark} | {_pct(c.vibration)} | {_pct(c.drift_vibration)} | "
                     f"{_pct(c.shift_tolerance)} | {_pct(c.drift_excess)} | "
                     f"{c.max_accel:.0f} | {c.smoothing:.4f} | "
                     f"{c.score:.3g} | {1000 * c.duration:.2f} | {c.n_impulses} | "
                     f"{_pct(c.band_width)} | {_pct(c.box_worst)} | {', '.join(c.firmware)} |")
    lines += ["", "What the columns and names mean:", ""]
    lines += [f"- **{name}**: {text}." for name, text in _GLOSSARY]
    if cal.modes is not None:
        lines += ["", "Modes:", ""]
        lines += [f"- {m.frequency:.2f} Hz ({m.frequency_interval[0]:.2f}-"
                  f"{m.frequency_interval[1]:.2f}), damping {m.damping:.3f} "
                  f"({m.damping_interval[0]:.3f}-{m.damping_interval[1]:.3f}), {m.quality}"
                  for m in cal.modes.modes]
        lines += ["", f"Uncertainty: {cal.modes.uncertainty}"]
    lines += ["", "Files: spectrum.png, after.png, tradeoff.png, shaper.json, "
              "input_shaper.cfg, rrf.g (if 2-5 impulses), shaper.h.", "",
              "## What to paste", "", "```", paste(cal).rstrip(), "```", ""]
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
    for_klipper = rec if rec.klipper else cal.for_firmware("klipper").recommended
    texts["input_shaper.cfg"] = klipper_section(for_klipper, cal.axis)
    if "rrf" in rec.firmware:
        texts["rrf.g"] = export.rrf_command(rec.shaper) + "\n"
    paths = _plots(cal, out)
    for name, text in texts.items():
        write_text(out / name, text)
        paths.append(out / name)
    return paths


def paste(cal: Any) -> str:
    """The exact lines to put into the firmware's configuration, and where.

    Parameters
    ----------
    cal : Calibration
        The calibration.

    Returns
    -------
    str
        Comment lines (``#``) saying where, then the lines: for Klipper the ``[input_shaper]``
        section and ``max_accel`` of ``[printer]`` (Klipper's suggestion rounded down to
        100 mm/s²); for RepRapFirmware its ``M593`` and ``M201`` commands; for Kalico, Marlin
        and Prusa their own lines (:func:`.firmwares.paste_lines`).
        A shaper only the C library runs is named, with Klipper's lines as the alternative.
    """
    from inputshaping.calibrate.firmwares import paste_lines

    own = paste_lines(cal)  # Kalico, Marlin and Prusa: the firmware's own lines
    if own is not None:
        return own
    rec = cal.recommended
    if cal.firmware == "marlin" and rec.klipper is not None:
        k = rec.klipper
        return (f"# Marlin (configuration or start G-code):\nM593 F{k['frequency']:.1f} "
                f"D{k['damping']:.3f}\n")
    if cal.firmware == "rrf":
        from inputshaping import export

        return (f"# RepRapFirmware config.g:\n{export.rrf_command(rec.shaper)}\n"
                f"M201 {cal.axis.upper()}{_accel(rec)}  ; max acceleration mm/s²\n")
    if rec.klipper is not None:
        return _klipper_lines(rec, cal.axis)
    k = cal.for_firmware("klipper").recommended
    return (f"# {rec.name} runs on the C library (shaper.h and shaper.json, written with -o),\n"
            f"# not on Klipper. For Klipper, put into printer.cfg instead ({k.name}):\n"
            + _klipper_lines(k, cal.axis))


def _accel(rated: Any) -> int:
    return int(rated.max_accel // 100 * 100)


def _klipper_lines(rated: Any, axis: str) -> str:
    return ("# printer.cfg (replace the shaper lines of this axis):\n"
            + klipper_section(rated, axis)
            + f"[printer]\nmax_accel: {_accel(rated)}\n")
