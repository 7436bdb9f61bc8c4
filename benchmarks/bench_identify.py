"""Read + Welch + identify of a 20 MB Klipper raw accelerometer CSV, against numpy + scipy.

A synthetic Klipper pulse test (5 -> 135 Hz at 1 Hz/s, 3 axes, 3200 Hz, 6 decimals: about 20 MB)
through two damped modes is written once; then, in the same run and best of a few repeats:

- baseline: ``numpy.loadtxt`` of the file, ``scipy.signal.welch`` of the three axes;
- ours: ``read_accelerometer`` (strict: header, finite values, uniform time checked; Klipper's
  fixed ``%.6f`` rows through the vectorized fixed-format path), Klipper's Welch keeping every
  segment, and ``identify`` (its intervals from the segments' noise).

CPU time, best of a few warm runs on both sides; the first call in a fresh process (imports
included) beside a process that only imports numpy and scipy.optimize. Then the peak memory
(tracemalloc: numpy's arrays included) of ``identify`` of the file, against the file's size and
loadtxt's peak.

Targets (issues 11, 21): reading no slower than loadtxt (ratio <= 1); ``identify`` of the file,
reading included, no slower than loadtxt + welch of the same file (ratio <= 1); ``identify`` of a
Klipper resonance CSV (one of the shared files) under 0.3 s, as calibrate needs it.
"""

import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import scipy.signal

import inputshaping as ish
from inputshaping import _pulse_test as pt

FS = 3200.0
REPEATS = 5


def best(fn):
    """Best of REPEATS CPU times (the machine is shared: wall time measures the neighbours)."""
    times = []
    for _ in range(REPEATS):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return min(times), out


def child_cpu(code):
    """CPU seconds of `code` in a fresh interpreter, best of 3 (its start not counted)."""
    script = f"import time\nt0 = time.process_time()\n{code}\nprint(time.process_time() - t0)"
    return min(float(subprocess.run([sys.executable, "-c", script], capture_output=True,
                                    text=True, check=True).stdout) for _ in range(3))


def peak(fn):
    """Peak traced memory of a call, bytes."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def main():
    rng = np.random.default_rng(0)
    a = pt.base_excited(pt.pulse_command(FS), FS, [(48.0, 0.05, 1.0), (72.0, 0.04, 0.3)])
    accel = np.column_stack([a, 0.2 * a, 0.1 * a]) + rng.normal(0, 0.05 * a.std(), (a.size, 3))
    t = 1000.0 + np.arange(a.size) / FS
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "raw_data_x.csv"
        with path.open("w") as fh:
            fh.write("#time,accel_x,accel_y,accel_z\n")
            np.savetxt(fh, np.column_stack([t, accel]), fmt="%.6f", delimiter=",")
        size = path.stat().st_size / 1e6

        def baseline_read():
            return np.loadtxt(path, delimiter=",", comments="#")

        def baseline_welch(rows):
            return scipy.signal.welch(rows[:, 1:].T, FS, window=np.kaiser(2048, 6.0),
                                      nperseg=2048, noverlap=1024)

        t_lt, rows = best(baseline_read)
        t_sw, _ = best(lambda: baseline_welch(rows))
        t_read, data = best(lambda: ish.read_accelerometer(path))
        t_welch, psd = best(data.welch)
        t_id, modes = best(lambda: ish.identify(psd, frequency_range=(10.0, 130.0)))
        t_all, _ = best(lambda: ish.identify(path, frequency_range=(10.0, 130.0)))
        resonance = Path(__file__).parent.parent / "tests" / "data" / "klipper-voron" / (
            "resonances_x_20220919_172212.csv")
        t_res, _ = best(lambda: ish.identify(resonance))
        t_cold = child_cpu(f"import inputshaping as ish\nish.identify({str(resonance)!r})")
        t_floor = child_cpu("import numpy, scipy.optimize")
        peak_id = peak(lambda: ish.identify(path, frequency_range=(10.0, 130.0)))
        peak_lt = peak(baseline_read)
    print(f"file: {size:.1f} MB, {a.size} rows x 4 columns")
    print(f"numpy.loadtxt           {t_lt:7.3f} s")
    print(f"scipy.signal.welch      {t_sw:7.3f} s")
    print(f"read_accelerometer      {t_read:7.3f} s   ratio to loadtxt {t_read / t_lt:5.2f}"
          "  (target <= 1)")
    print(f"Klipper Welch (segments){t_welch:7.3f} s   ratio to scipy   {t_welch / t_sw:5.2f}")
    print(f"identify (a WelchPSD)   {t_id:7.3f} s")
    ratio = t_all / (t_lt + t_sw)
    print(f"whole path from file    {t_all:7.3f} s   ratio to loadtxt+welch {ratio:5.2f}  "
          f"(target <= 1: {'met' if ratio <= 1 else 'NOT met'})")
    print(f"identify of a Klipper resonance CSV {t_res:7.3f} s  (target < 0.3 s: "
          f"{'met' if t_res < 0.3 else 'NOT met'})")
    print(f"first identify of it in a fresh process {t_cold:6.3f} s  (importing numpy and "
          f"scipy.optimize alone {t_floor:.3f} s)")
    print(f"peak memory of identify  {peak_id / 1e6:5.1f} MB  ({peak_id / 1e6 / size:.1f} x the "
          f"file; numpy.loadtxt alone {peak_lt / 1e6:.1f} MB)")
    for m in modes.modes:
        print(f"  mode {m.frequency:7.3f} Hz [{m.frequency_interval[0]:.3f}, "
              f"{m.frequency_interval[1]:.3f}]  damping {m.damping:.4f} "
              f"[{m.damping_interval[0]:.4f}, {m.damping_interval[1]:.4f}]  {m.quality}")


if __name__ == "__main__":
    main()
