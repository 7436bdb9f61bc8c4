"""calibrate's picks on the shared Voron files, against those of an earlier revision.

The speed work on :func:`inputshaping.calibrate` (issue 21 item 4) must not change what it
recommends. ``calibrate_picks.json`` holds, for each of the 44 resonance files of
``tests/data/klipper-voron``, the recommendation (``firmware="any"``), the fastest shaper
within the allowance, the recommendation for Klipper and Klipper's pick as commit 5ee5443
(before the speed work) computed them. This script calibrates every file again and compares:
the same candidate, a Klipper type at the same frequency within 0.05 Hz, max_accel within
0.5 %. It prints one row per file that differs, a summary, and the CPU time per file (median,
max). ``--save`` writes the current picks instead (how the JSON was made).
"""

import json
import statistics
import sys
import time
from pathlib import Path

from inputshaping.calibrate import calibrate

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "klipper-voron"
STORED = Path(__file__).with_name("calibrate_picks.json")
FREQUENCY_TOL, ACCEL_TOL = 0.05, 0.005
ROLES = ("recommended", "fastest", "klipper", "reference")


def _row(r):
    k = r.klipper
    return {"name": r.name, "frequency": None if k is None else k["frequency"],
            "max_accel": r.max_accel, "vibration": r.vibration,
            "shift_tolerance": r.shift_tolerance}


def picks(path):
    """(CPU seconds, {role: row}) of one file."""
    t0 = time.process_time()
    cal = calibrate(path)
    cpu = time.process_time() - t0
    return cpu, {"recommended": _row(cal.recommended), "fastest": _row(cal.fastest),
                 "klipper": _row(cal.for_firmware("klipper").recommended),
                 "reference": _row(cal.reference)}


def differs(old, new):
    """Why two picks differ ('' when they are the same within the tolerances)."""
    if old["name"] != new["name"]:
        return f"{old['name']} -> {new['name']}"
    if old["frequency"] is not None and abs(old["frequency"] - new["frequency"]) > FREQUENCY_TOL:
        return f"frequency {old['frequency']:.2f} -> {new['frequency']:.2f} Hz"
    if abs(new["max_accel"] / old["max_accel"] - 1) > ACCEL_TOL:
        return f"max_accel {old['max_accel']:.0f} -> {new['max_accel']:.0f}"
    return ""


def main(argv):
    files = sorted(DATA.glob("resonances_*.csv"))
    calibrate(files[0])  # imports and caches: the times below are warm calls
    now, cpus = {}, []
    for path in files:
        cpu, now[path.name] = picks(path)
        print(f"{path.name} {cpu:.2f} s", flush=True)
        cpus.append(cpu)
    if "--save" in argv:
        STORED.write_text(json.dumps(now, indent=1) + "\n")
        print(f"wrote {STORED.name}: {len(now)} files")
        return 0
    old = json.loads(STORED.read_text())
    bad = 0
    accel = []
    for name, rows in now.items():
        for role in ROLES:
            why = differs(old[name][role], rows[role])
            accel.append(abs(rows[role]["max_accel"] / old[name][role]["max_accel"] - 1))
            if why:
                bad += 1
                print(f"{name} {role}: {why}")
    same = len(now) * len(ROLES) - bad
    print(f"{same} of {len(now) * len(ROLES)} picks ({len(now)} files x {', '.join(ROLES)}) as "
          f"before; largest max_accel change {100 * max(accel):.3f} %")
    print(f"calibrate CPU per file (warm): median {statistics.median(cpus):.3f} s, "
          f"max {max(cpus):.3f} s")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
