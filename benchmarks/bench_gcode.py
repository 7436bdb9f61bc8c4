"""The G-code post-processor's speed (MB/s) beside a cat-like copy of the same file.

A print of about 500 MB (``BENCH_GCODE_MB`` to change it) is written by
:func:`inputshaping.printer.sample_print.write_print` (PrusaSlicer's conventions: relative E,
a retraction, lift and prime per layer, perimeters, zigzag infill, a wipe); it is
post-processed by Z and by mass into a file on the same disk, and copied block by block
(read 4 MiB, write it: what ``cat`` does), and scanned once by numpy for its line ends (one
of the array passes the post-processor makes per block). Best of 3, warm, each timed by the
process's CPU time (the development machine is shared: its load slows the wall clock, printed
beside) and by the wall clock. The peak memory of one more run of each (Python's allocations,
tracemalloc, untimed) is printed beside. The issue's target: at least 50 MB/s, in bounded
memory, judged on CPU time.
"""

import os
import shutil
import sys
import tempfile
import time
import tracemalloc
from functools import partial
from pathlib import Path

import inputshaping as ish
from inputshaping.printer.gcode import schedule_gcode
from inputshaping.printer.sample_print import write_print

TARGET_MB_S = 50.0
SIZE_MB = float(os.environ.get("BENCH_GCODE_MB", "500"))


def best(fn, repeat=3):
    """Best CPU time and best wall time of `repeat` runs (s)."""
    cpu, wall = [], []
    for _ in range(repeat):
        c, t = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - t)
    return min(cpu), min(wall)


def peak_mb(fn):
    """Peak of Python's allocations during one run (MB)."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()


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
        top = write_print(src, SIZE_MB)
        mb = src.stat().st_size / 1e6
        tz = ish.schedule((0.0, top + 1), lambda v: 50 - 20 * v / (top + 1), (0.0, 0.1),
                          design="zvd", cells=8)
        tm = ish.schedule((0.0, 20000.0), lambda v: 50 - 0.001 * v, (0.0, 0.1), design="zvd",
                          cells=8)
        t_cat = best(lambda: copy(src, dst))
        t_scan = best(lambda: newline_scan(src))
        by_z = partial(schedule_gcode, src, dst, tz, "z", "klipper", variable="z_mm")
        by_mass = partial(schedule_gcode, src, dst, tm, "mass", "klipper", variable="bed_mass_g")
        t_z, t_m = best(by_z), best(by_mass)
        peaks = peak_mb(by_z), peak_mb(by_mass)
        print(f"load average {os.getloadavg()[0]:.2f}; file {mb:.1f} MB; MB/s by CPU time "
              "(by the wall clock)")
        print(f"cat-like copy      {mb / t_cat[0]:8.1f} ({mb / t_cat[1]:.1f}) MB/s")
        print(f"one numpy pass     {mb / t_scan[0]:8.1f} ({mb / t_scan[1]:.1f}) MB/s  (finding "
              "the line ends only)")
        ok = True
        for name, (cpu, wall), peak in (("gcode-schedule z", t_z, peaks[0]),
                                        ("gcode-schedule mass", t_m, peaks[1])):
            rate = mb / cpu
            ok &= rate >= TARGET_MB_S
            print(f"{name:<19}{rate:8.1f} ({mb / wall:.1f}) MB/s  ({cpu / t_cat[0]:.1f} x the "
                  f"copy's CPU time; target >= {TARGET_MB_S:g} MB/s "
                  f"{'met' if rate >= TARGET_MB_S else 'MISSED'}; peak memory {peak:.1f} MB)")
    if not ok:
        print("the target is MISSED on this run (the machine's load is printed above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
