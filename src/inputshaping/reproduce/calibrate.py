"""Calibrate 44 real printer measurements and compare with what Klipper recommended for each.

Reads the Voron resonance files (``../shared/data/klipper-voron`` next to the repository, else
the copy in ``tests/data/klipper-voron``) and Klipper's printed picks
(``klipper_calibrate_shaper.tsv``). For every file: our recommendation for ``firmware="any"``
and for ``"klipper"`` next to Klipper's pick, all rated by Klipper's own formulas (the files
on two processes where there are two cores: :func:`inputshaping.calibrate_each`). Writes
``table.md`` / ``table.json``, ``claims.json`` and ``report.md`` with the issue's criteria,
and one file's full calibration output (figures, report, shaper, snippets) in ``example/``.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

from inputshaping._files import write_text
from inputshaping.fleet import calibrate_each
from inputshaping.reproduce._claims import Claim, write
from inputshaping.schema import jsonable

_REPO = Path(__file__).resolve().parents[3]
_FOLDERS = (_REPO.parent / "shared" / "data" / "klipper-voron",
            _REPO / "tests" / "data" / "klipper-voron")
_EXAMPLE = "resonances_x_20220919_172212.csv"


def data_folder() -> Path | None:
    """The first folder holding the measurements and Klipper's table, or None."""
    return next((f for f in _FOLDERS if (f / "klipper_calibrate_shaper.tsv").is_file()), None)


def _row(name: str, cal: object, kcal: object) -> dict:
    r, k, q = cal.recommended, cal.reference, kcal.recommended
    return {"file": name, "klipper": k.name, "klipper_hz": k.klipper["frequency"],
            "klipper_vibration": k.vibration, "klipper_max_accel": k.max_accel,
            "ours": r.name, "ours_vibration": r.vibration, "ours_max_accel": r.max_accel,
            "ratio": r.max_accel / k.max_accel,
            "meets": bool(r.vibration <= k.vibration + 0.001
                          and r.max_accel >= 1.1 * k.max_accel),
            "worse_on_both": bool(r.vibration > k.vibration and r.max_accel < k.max_accel),
            "klipper_fw": f"{q.klipper['shaper_type']} {q.klipper['frequency']:.1f} Hz "
                          f"z {q.klipper['damping']:.3f}",
            "klipper_fw_score_ratio": q.score / k.score}


def _workers() -> int | None:
    """Two processes where the machine has two cores (the results are the same either way)."""
    return 2 if (os.cpu_count() or 1) >= 2 else None


def run(out: Path) -> None:
    """Calibrate every file into ``out`` (table, claims, report, one example)."""
    folder = data_folder()
    if folder is None:
        write(out, "Calibration of real measurements against Klipper", [
            Claim("measurements found", "44 files", "none", "-", False,
                  "no klipper-voron folder next to the repository or in tests/data",
                  kind="target")], [])
        return
    with (folder / "klipper_calibrate_shaper.tsv").open() as fh:
        picks = list(csv.DictReader(fh, delimiter="\t"))
    cals = calibrate_each([folder / p["file"] for p in picks], firmware="any",
                          errors="raise", workers=_workers(),
                          per_file=[{"reference": (p["recommended"], float(p["rec_hz"]))}
                                    for p in picks])
    rows = []
    for p, cal in zip(picks, cals, strict=True):
        rows.append(_row(p["file"], cal, cal.for_firmware("klipper")))
        if p["file"] == _EXAMPLE:
            (out / "example").mkdir(exist_ok=True)
            cal.save(out / "example")
    write_text(out / "table.json", json.dumps(jsonable(rows), indent=2) + "\n")
    lines = ["| file | Klipper's pick | vib % | max_accel | ours (any) | vib % | max_accel | "
             "ratio | meets | ours (klipper) | score / Klipper's |", "|" + "---|" * 11]
    lines += [f"| {r['file']} | {r['klipper']} {r['klipper_hz']:.1f} | "
              f"{100 * r['klipper_vibration']:.2f} | {r['klipper_max_accel']:.0f} | "
              f"{r['ours']} | {100 * r['ours_vibration']:.2f} | {r['ours_max_accel']:.0f} | "
              f"{r['ratio']:.2f} | {'yes' if r['meets'] else '**no**'} | {r['klipper_fw']} | "
              f"{r['klipper_fw_score_ratio']:.3f} |" for r in rows]
    write_text(out / "table.md", "\n".join(lines) + "\n")
    n = len(rows)
    met = sum(r["meets"] for r in rows)
    worst = sorted(rows, key=lambda r: r["ratio"])[:3]
    claims = [
        Claim("any: vibration <= Klipper's + 0.1 pp and max_accel >= 1.1 x", ">= 80 % of files",
              f"{met}/{n} = {100 * met / n:.0f} %", ">= 80 %", met >= 0.8 * n,
              "worst: " + ", ".join(f"{r['file']} {r['ratio']:.2f} x" for r in worst),
              kind="target"),
        Claim("any: never worse than Klipper's pick on both", "0 files",
              sum(r["worse_on_both"] for r in rows), "0",
              not any(r["worse_on_both"] for r in rows), kind="target"),
        Claim("klipper: Klipper score <= Klipper's pick", "every file",
              f"max ratio {max(r['klipper_fw_score_ratio'] for r in rows):.3f}", "<= 1",
              all(r["klipper_fw_score_ratio"] <= 1 + 1e-12 for r in rows), kind="target"),
    ]
    write(out, "Calibration of real measurements against Klipper", claims,
          ["Metrics are Klipper's formulas (remaining vibration over the normalized PSD above "
           "max/20, worst over dampings 0.075/0.1/0.15; smoothing at 5000 mm/s², scv 5; "
           "max_accel for smoothing 0.12). Klipper's pick is the one its script printed "
           f"(klipper_calibrate_shaper.tsv), read from {folder}.", "", *lines])
