"""Frequency response and residual-vibration surface of the eq. (14) filter on 1000 x 1000.

Prints the time per point of ``SosShaper.frequency_response`` on 10^6 frequencies against
``scipy.signal.sosfreqz`` (baseline), and of ``sensitivity_surface`` on 1000 frequencies x 1000
dampings against a plain numpy evaluation of the expanded transfer function ``B(z)/A(z)`` with
``np.polyval`` at ``z = exp(p T)`` (baseline), both measured in the same run, with their ratio and
the largest difference.
"""

import time

import numpy as np
from scipy import signal

import inputshaping as ish

N = 1000


def best_of(fn, repeat=3):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def polyval_surface(shaper, f, z):
    b, a = shaper.ba()
    w = 2 * np.pi * f[:, None]
    p = w * (-z[None, :] + 1j * np.sqrt(1 - z[None, :] ** 2))
    zi = np.exp(-p / shaper.fs)
    h = np.polyval(b[::-1], zi) / np.polyval(a[::-1], zi)
    return np.abs(h) / (b.sum() / a.sum())


def main():
    shaper = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    f = np.linspace(0.0, 50.0, N * N)
    ours_t, ours = best_of(lambda: shaper.frequency_response(f).response)
    base_t, (_, base) = best_of(lambda: signal.sosfreqz(np.array(shaper.sos), worN=f,
                                                        fs=shaper.fs))
    print(f"frequency response, {N * N} frequencies, max |difference| "
          f"{np.max(np.abs(ours - base)):.1e}")
    print(f"  ours:     {ours_t * 1e9 / f.size:7.2f} ns per point ({ours_t * 1e3:.1f} ms)")
    print(f"  sosfreqz: {base_t * 1e9 / f.size:7.2f} ns per point ({base_t * 1e3:.1f} ms)")
    print(f"  ratio baseline / ours: {base_t / ours_t:.2f}x")

    fr = np.linspace(0.0, 10.0, N)
    z = np.linspace(0.0, 0.5, N)
    ours_t, ours = best_of(lambda: ish.sensitivity_surface(shaper, fr, z).vibration)
    base_t, base = best_of(lambda: polyval_surface(shaper, fr, z))
    print(f"residual-vibration surface, {N} x {N}, max |difference| "
          f"{np.max(np.abs(ours - base)):.1e} (the expanded polynomial loses digits)")
    print(f"  ours:     {ours_t * 1e9 / N**2:7.2f} ns per point ({ours_t * 1e3:.1f} ms)")
    print(f"  polyval:  {base_t * 1e9 / N**2:7.2f} ns per point ({base_t * 1e3:.1f} ms)")
    print(f"  ratio baseline / ours: {base_t / ours_t:.2f}x")


if __name__ == "__main__":
    main()
