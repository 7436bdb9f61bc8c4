"""The G-code post-processor's speed (MB/s) beside a cat-like copy of the same file.

A print of about 100 MB is made by repeating the PrusaSlicer sample's layers (relative E, a
lift and a retraction per layer, a wipe) with Z rising; it is post-processed by Z and by mass
into a file on the same disk, and copied block by block (read 4 MiB, write it: what ``cat``
does), and scanned once by numpy for its line ends (one of the array passes the
post-processor makes per block). Best of 3, warm, each timed by the process's CPU time (the
development machine is shared: its load slows the wall clock, printed beside) and by the wall
clock. The issue's target: at least 50 MB/s, in bounded memory, judged on CPU time.
"""

import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import inputshaping as ish
from inputshaping.printer.gcode import schedule_gcode

SAMPLE = Path(__file__).resolve().parents[1] / "tests" / "data" / "gcode" / "prusaslicer.gcode"
TARGET_MB_S = 50.0
SIZE_MB = float(os.environ.get("BENCH_GCODE_MB", "100"))


def make_print(path):
    lines = SAMPLE.read_text().splitlines(keepends=True)
    start = next(i for i, s in enumerate(lines) if s.startswith(";LAYER_CHANGE"))
    end = next(i for i, s in enumerate(lines) if s.startswith("M73 P0 R0")) + 1
    body = "".join(lines[start:end])
    z = 0.2
    size = 0
    with open(path, "w") as fh:
        fh.write("".join(lines[:start]))
        while size < SIZE_MB * 1e6:
            layer = body.replace("Z.6 ", f"Z{z + 0.4:.2f} ").replace("Z.2 F", f"Z{z:.2f} F")
            fh.write(layer)
            size += len(layer)
            z += 0.2
        fh.write("".join(lines[end:]))
    return z


def best(fn, repeat=3):
    """Best CPU time and best wall time of `repeat` runs (s)."""
    cpu, wall = [], []
    for _ in range(repeat):
        c, t = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - t)
    return min(cpu), min(wall)


def copy(src, dst):
    with open(src, "rb") as a, open(dst, "wb") as b:
        shutil.copyfileobj(a, b, 1 << 22)


def newline_scan(src):
    """One numpy pass per block (the lines' ends): the floor of any numpy-scanning reader."""
    import numpy as np

    with open(src, "rb") as fh:
        while block := fh.read(1 << 22):
            np.flatnonzero(np.frombuffer(block, dtype=np.uint8) == 10)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "print.gcode", Path(tmp) / "out.gcode"
        top = make_print(src)
        mb = src.stat().st_size / 1e6
        tz = ish.schedule((0.0, top + 1), lambda v: 50 - 20 * v / (top + 1), (0.0, 0.1),
                          design="zvd", cells=8)
        tm = ish.schedule((0.0, 20000.0), lambda v: 50 - 0.001 * v, (0.0, 0.1), design="zvd",
                          cells=8)
        t_cat = best(lambda: copy(src, dst))
        t_scan = best(lambda: newline_scan(src))
        t_z = best(lambda: schedule_gcode(src, dst, tz, "z", "klipper", variable="z_mm"))
        t_m = best(lambda: schedule_gcode(src, dst, tm, "mass", "klipper",
                                          variable="bed_mass_g"))
        print(f"load average {os.getloadavg()[0]:.2f}; file {mb:.1f} MB; MB/s by CPU time "
              "(by the wall clock)")
        print(f"cat-like copy      {mb / t_cat[0]:8.1f} ({mb / t_cat[1]:.1f}) MB/s")
        print(f"one numpy pass     {mb / t_scan[0]:8.1f} ({mb / t_scan[1]:.1f}) MB/s  (finding "
              "the line ends only)")
        ok = True
        for name, (cpu, wall) in (("gcode-schedule z", t_z), ("gcode-schedule mass", t_m)):
            rate = mb / cpu
            ok &= rate >= TARGET_MB_S
            print(f"{name:<19}{rate:8.1f} ({mb / wall:.1f}) MB/s  ({cpu / t_cat[0]:.1f} x the "
                  f"copy's CPU time; target >= {TARGET_MB_S:g} MB/s "
                  f"{'met' if rate >= TARGET_MB_S else 'MISSED'})")
    if not ok:
        print("the target is MISSED on this run (the machine's load is printed above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
