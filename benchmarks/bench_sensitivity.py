"""Sensitivity surface on 1000 x 1000 points for a 16-impulse shaper.

Prints the time per (point x impulse) of ``sensitivity_surface`` and of a plain numpy broadcast
of eq. (1) (cos/sin/exp over an outer product, as firmware tools do it), measured in the same
run, their ratio, and the peak memory of each (target: ours >= 10x faster, < 300 MB).
"""

import time
import tracemalloc

import numpy as np

import inputshaping as ish

N = 1000


def baseline(shaper, f, z):
    w = 2 * np.pi * f[:, None, None]
    zz = z[None, :, None]
    a, t = shaper.amplitudes, shaper.times
    wd = w * np.sqrt(1 - zz**2)
    e = np.exp(zz * w * t)
    c = (a * e * np.cos(wd * t)).sum(-1)
    s = (a * e * np.sin(wd * t)).sum(-1)
    return np.exp(-zz[..., 0] * w[..., 0] * t[-1]) * np.sqrt(c**2 + s**2)


def measure(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return best, peak, out


def main():
    shaper = ish.convolve(*(ish.zv(f, 0.03) for f in (3.0, 3.5, 4.5, 5.0)))
    assert shaper.n_impulses == 16
    f = np.linspace(0, 8, N)
    z = np.linspace(0, 0.5, N)
    ours_t, ours_mem, ours = measure(lambda: ish.sensitivity_surface(shaper, f, z).vibration)
    base_t, base_mem, base = measure(lambda: baseline(shaper, f, z), repeat=2)
    work = N * N * shaper.n_impulses
    print(f"grid {N} x {N}, {shaper.n_impulses} impulses, max |difference| "
          f"{np.max(np.abs(ours - base)):.1e}")
    print(f"ours:     {ours_t * 1e9 / work:7.3f} ns per point x impulse, "
          f"{ours_t * 1e3:8.1f} ms, peak {ours_mem / 2**20:6.0f} MB")
    print(f"baseline: {base_t * 1e9 / work:7.3f} ns per point x impulse, "
          f"{base_t * 1e3:8.1f} ms, peak {base_mem / 2**20:6.0f} MB")
    print(f"speed-up: {base_t / ours_t:.1f}x (target >= 10x)")


if __name__ == "__main__":
    main()
