"""Throughput of the C backend of StreamShaper against scipy on the same 10 M samples.

Two filters: the 3-hump CV shaper at (4 Hz, 0.03) as a 16-tap digital shaper (round method,
1 kHz), and the crane paper's Chebyshev II band-stop in SOS form (100 Hz). Baselines run in this
process on the same input: scipy.signal.lfilter (FIR taps, or b/a), scipy.signal.sosfilt, and
the numpy reference backend. "out= given" writes into a preallocated array (what a firmware
loop gets); without it each call allocates its output (page faults). Each time is the best of
five runs (the machine may be shared).
Targets from issue 6: SOS in C at least 3x sosfilt, the 16-tap shaper at least 100 M samples/s
on one core.

Silence (issue 14): the same band-stop on zeros after an impulse has decayed. Without a flush
the state cycles among subnormals forever (sosfilt, and both backends before the flush); with
it (both backends now) the state is exactly zero and silence runs at the normal rate or faster.
The baseline is sosfilt from the same subnormal state; "normal input" is the C backend on x.

Channels (issue 12): the same band-stop on 4 interleaved channels of N / 4 samples each
(StreamShaper(channels=4), one call of ishape_sos_process_multi_f64), against sosfilt on the
same (N / 4, 4) array (axis 0) and the one-channel C backend on the N samples in one row.
Target: aggregate throughput at least 4x sosfilt, every channel bit for bit its own stream.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy import signal

import inputshaping as ish
from inputshaping.stream import StreamShaper

N = 10_000_000


def best(fn: Callable[[], object], repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def report(rows: list[tuple[str, float]], reference: str) -> dict[str, float]:
    base = dict(rows)[reference]
    for name, t in rows:
        print(f"  {name:<34} {t * 1e3:9.1f} ms  {N / t / 1e6:8.1f} M samples/s  "
              f"{base / t:7.2f}x {reference}")
    return dict(rows)


def main() -> None:
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.standard_normal(N)) * 1e-3

    cv = ish.discretize(ish.cv(4.0, 0.03, humps=3), 1000.0, method="round")
    fir = np.zeros(cv.max_delay + 1)
    fir[cv.delays] = cv.gains
    c_dig = StreamShaper(cv, backend="c", block=4096)
    c_dig32 = StreamShaper(cv, backend="c", dtype="float32", block=4096)
    x32 = x.astype(np.float32)
    py_dig = StreamShaper(cv, backend="python")
    assert np.array_equal(c_dig.process(x[:100_000]), py_dig.process(x[:100_000]))
    print(f"digital CV shaper: {cv.n_impulses} taps, longest delay {cv.max_delay} samples, "
          f"{N / 1e6:g} M samples")
    y = np.empty_like(x)
    rows = [("C backend, out= given (float64)", best(lambda: c_dig.process(x, out=y))),
            ("C backend (float64)", best(lambda: c_dig.process(x))),
            ("C backend (float32)", best(lambda: c_dig32.process(x32))),
            ("python backend (numpy)", best(lambda: py_dig.process(x))),
            ("scipy.signal.lfilter (FIR taps)", best(lambda: signal.lfilter(fir, [1.0], x),
                                                     repeat=1))]
    times = report(rows, "scipy.signal.lfilter (FIR taps)")
    rate = N / times["C backend, out= given (float64)"] / 1e6
    print(f"  target >= 100 M samples/s (into out=): {rate:.0f} M samples/s, "
          f"{'met' if rate >= 100 else 'MISSED'}")

    iir = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    sos = np.array(iir.sos)
    b, a = iir.ba()
    c_sos = StreamShaper(iir, backend="c")
    c_sos32 = StreamShaper(iir, backend="c", dtype="float32")
    assert np.array_equal(StreamShaper(iir, backend="c").process(x[:100_000]),
                          signal.sosfilt(sos, x[:100_000]))
    print(f"\nChebyshev II band-stop (crane paper): {sos.shape[0]} sections, "
          f"{N / 1e6:g} M samples")
    rows = [("C backend, out= given (float64)", best(lambda: c_sos.process(x, out=y))),
            ("C backend (float64)", best(lambda: c_sos.process(x))),
            ("C backend (float32)", best(lambda: c_sos32.process(x32))),
            ("scipy.signal.sosfilt", best(lambda: signal.sosfilt(sos, x))),
            ("scipy.signal.lfilter (b, a)", best(lambda: signal.lfilter(b, a, x)))]
    times = report(rows, "scipy.signal.sosfilt")
    ratio = times["scipy.signal.sosfilt"] / times["C backend, out= given (float64)"]
    one = StreamShaper(ish.iir.SosShaper(sos[:1], 100.0), backend="c")
    t_one = best(lambda: one.process(x, out=y))
    print(f"  target >= 3x sosfilt: {ratio:.2f}x, {'met' if ratio >= 3 else 'MISSED'}")
    print(f"  one section alone (out= given) takes {t_one * 1e3:.1f} ms: the DF2T recurrence "
          "(add, multiply, "
          "subtract, add per sample, in sosfilt's order, which bit-exactness keeps) bounds the "
          "rate, not the section count")


def silence() -> None:
    iir = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    sos = np.array(iir.sos)
    warm = np.zeros(1_000_000)
    warm[0] = 1.0
    zeros = np.zeros(N)
    zeros32 = zeros.astype(np.float32)
    _, zi = signal.sosfilt(sos, warm, zi=np.zeros((sos.shape[0], 2)))
    z_max = float(np.max(np.abs(zi)))
    kind = "subnormal" if z_max < np.finfo(np.float64).tiny else "normal"
    print(f"\nsilence after an impulse, {N / 1e6:g} M zeros; sosfilt's state after 1 M samples: "
          f"max |z| = {z_max:.3g} ({kind})")
    streams = {}
    for backend, dtype in (("c", "float64"), ("c", "float32"), ("python", "float64")):
        s = StreamShaper(iir, backend=backend, dtype=dtype)
        s.process(warm.astype(dtype))
        streams[backend, dtype] = s
    y = np.empty_like(zeros)
    x = np.cumsum(np.random.default_rng(0).standard_normal(N)) * 1e-3
    normal = StreamShaper(iir, backend="c")
    rows = [("C backend, out= given (float64)",
             best(lambda: streams["c", "float64"].process(zeros, out=y))),
            ("C backend (float32)", best(lambda: streams["c", "float32"].process(zeros32))),
            ("python backend (float64)",
             best(lambda: streams["python", "float64"].process(zeros), repeat=1)),
            ("scipy.signal.sosfilt (no flush)",
             best(lambda: signal.sosfilt(sos, zeros, zi=zi), repeat=1)),
            ("C backend on normal input, out=", best(lambda: normal.process(x, out=y)))]
    times = report(rows, "scipy.signal.sosfilt (no flush)")
    ratio = times["C backend on normal input, out="] / times["C backend, out= given (float64)"]
    print(f"  C on silence runs {ratio:.2f}x its rate on normal input "
          f"({'no subnormal slowdown' if ratio >= 0.9 else 'SLOWER'})")


def channels() -> None:
    iir = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    sos = np.array(iir.sos)
    x = np.cumsum(np.random.default_rng(1).standard_normal(N)) * 1e-3
    x4 = x.reshape(-1, 4)
    multi = StreamShaper(iir, backend="c", channels=4)
    check = StreamShaper(iir, backend="c", channels=4).process(x4[:100_000])
    for c in range(4):
        one = StreamShaper(iir, backend="c").process(np.ascontiguousarray(x4[:100_000, c]))
        assert np.array_equal(check[:, c], one)
    print(f"\n4 channels of the band-stop, {x4.shape[0] / 1e6:g} M samples each "
          f"({N / 1e6:g} M in all)")
    y4 = np.empty_like(x4)
    y = np.empty_like(x)
    single = StreamShaper(iir, backend="c")
    runs = {"C backend, 4 channels, out=": lambda: multi.process(x4, out=y4),
            "C backend, 1 channel x N, out=": lambda: single.process(x, out=y),
            "scipy.signal.sosfilt (N/4, 4) ax 0": lambda: signal.sosfilt(sos, x4, axis=0)}
    # the rows take turns, seven rounds, best of each: a change of the machine's load during
    # the run then hits every row alike
    rounds = [{name: best(fn, repeat=1) for name, fn in runs.items()} for _ in range(7)]
    times = report([(name, min(r[name] for r in rounds)) for name in runs],
                   "scipy.signal.sosfilt (N/4, 4) ax 0")
    ratio = times["scipy.signal.sosfilt (N/4, 4) ax 0"] / times["C backend, 4 channels, out="]
    print(f"  target >= 4x sosfilt with 4 channels: {ratio:.2f}x, "
          f"{'met' if ratio >= 4 else 'MISSED'}")


if __name__ == "__main__":
    main()
    silence()
    channels()
