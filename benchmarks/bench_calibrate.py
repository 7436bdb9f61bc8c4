"""calibrate() per Klipper resonance file, CPU time, against Klipper's own grid loop.

Baseline, timed in the same run on the same files: a straightforward per-frequency loop of
Klipper's own fit (each of its six types on the 0.2 Hz grid, one shaper and one test damping
at a time, as its script walks the grid), i.e. what a user runs today. Timed: ``calibrate``
with its defaults (every candidate: Klipper's fits, our designs, robust(), LP, LP-drift) and
with ``robust=False``, each warm, best of N CPU times (``time.process_time``: on a shared
2-core machine wall time moves with the load, CPU time much less). Also the cost of the first
call in a fresh process (imports included) over a warm call. Targets (issue 21 item 4):
<= 1 s per file, <= 0.5 s for the first call's extra cost.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from inputshaping.calibrate import calibrate, klipper
from inputshaping.measurements import read_resonances

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "klipper-voron"
# clean single peaks (2022-09..11) and the broad, multi-peaked December 2021 ones
FILES = ["resonances_x_20220919_172212.csv", "resonances_y_20220922_202420.csv",
         "resonances_x_20221029_162131.csv", "resonances_y_20220430_191733.csv",
         "resonances_x_20220501_135759.csv", "resonances_x_20211217_070942.csv"]
TARGET, FIRST_TARGET = 1.0, 0.5
REPEAT = 3


def klipper_loop(f, p):
    """Klipper's walk over its grid, one shaper and one test damping at a time."""
    keep = f <= klipper.MAX_FREQUENCY
    f, p = f[keep], p[keep]
    threshold = p.max() / klipper.VIBRATION_REDUCTION
    total = np.maximum(p - threshold, 0).sum()
    best = {}
    for name in klipper.FAMILIES:
        for freq in np.arange(klipper.FAMILIES[name].min_freq, klipper.MAX_SHAPER_FREQUENCY, 0.2):
            s = klipper.klipper_shaper(name, freq)
            worst = 0.0
            for z in klipper.TEST_DAMPINGS:
                w = 2 * np.pi * f
                tau = s.times[-1] - s.times
                e = s.amplitudes * np.exp(-z * np.outer(w, tau))
                ph = np.outer(w * np.sqrt(1 - z * z), s.times)
                v = np.hypot((e * np.cos(ph)).sum(1), (e * np.sin(ph)).sum(1))
                worst = max(worst, np.maximum(v * p - threshold, 0).sum() / total)
            if name not in best or worst < best[name][1]:
                best[name] = (freq, worst)
    return best


def cpu(fn, *args, repeat=REPEAT, **kwargs):
    """Best CPU time of `repeat` calls (the first call is a warm-up, not timed)."""
    fn(*args, **kwargs)
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn(*args, **kwargs)
        times.append(time.process_time() - t0)
    return min(times)


_FIRST = """import sys, time
t0 = time.process_time()
from inputshaping.calibrate import calibrate
calibrate(sys.argv[1])
t1 = time.process_time()
calibrate(sys.argv[1])
print(t1 - t0, time.process_time() - t1)
"""


def first_call(path):
    """(first call with imports, warm call) CPU seconds in a fresh interpreter, best of 3."""
    runs = []
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", _FIRST, str(path)], capture_output=True,
                             text=True, check=True).stdout.split()
        runs.append((float(out[0]), float(out[1])))
    return min(runs, key=lambda r: r[0] - r[1])


def main():
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; CPU seconds, "
          f"best of {REPEAT}")
    print("| file | Klipper-style loop | calibrate | ratio | robust=False | ratio | "
          "recommended |")
    print("|---|---|---|---|---|---|---|")
    worst = 0.0
    for name in FILES:
        data = read_resonances(DATA / name)
        t_base = cpu(klipper_loop, data.frequency, data.spectrum, repeat=1)
        t_cal = cpu(calibrate, DATA / name)
        t_fast = cpu(calibrate, DATA / name, robust=False)
        worst = max(worst, t_cal)
        rec = calibrate(DATA / name).recommended
        print(f"| {name} | {t_base:.3f} | {t_cal:.3f} | {t_cal / t_base:.2f} x | "
              f"{t_fast:.3f} | {t_fast / t_base:.2f} x | {rec.name} |")
    print(f"slowest calibrate {worst:.3f} s per file; target <= {TARGET:g} s: "
          f"{'met' if worst <= TARGET else 'NOT met'}")
    first, warm = first_call(DATA / FILES[0])
    extra = first - warm
    print(f"first call in a fresh process (imports included) {first:.3f} s, warm {warm:.3f} s:"
          f" extra {extra:.3f} s; target <= {FIRST_TARGET:g} s: "
          f"{'met' if extra <= FIRST_TARGET else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
