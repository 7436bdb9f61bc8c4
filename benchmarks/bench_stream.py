"""Throughput of the C backend of StreamShaper against scipy on the same samples (issue 21).

Every comparison is a race: its rows take turns for several rounds and each row keeps its best
round (CPU time of this thread, the wall time printed beside it), so a change of the (shared)
machine's load hits every row alike; every row is warm (run once before timing). "out=" rows
write into a preallocated array, as a firmware loop does.

* Digital shaper: the 3-hump CV shaper at (4 Hz, 0.03) discretized at 1 kHz (split: 31 taps),
  10 M samples. Goals: >= 300 M samples/s in float64, >= 500 M samples/s in float32. Each tap
  of each output is one multiply and one add in tap order (bit-exactness), fed by an unaligned
  4-lane (f64) or 8-lane (f32) load from the history; the last rows print the cycles per sample
  measured and the bound of those loads (two 32-byte loads per cycle, a load at a random
  element offset crossing a 64-byte line (32 - element size) / 64 of the time: twice the cost).
* SOS: the crane paper's Chebyshev II band-stop (2 sections, 100 Hz), 10 M samples, against
  scipy.signal.sosfilt. Goals: one channel >= 1.2x sosfilt; process_checked within 10 % of
  process.
* Silence: the band-stop on zeros after an impulse has decayed into the subnormal range. The
  flush (every 1024 samples, ishape.h) zeroes the state, so silence runs at the normal rate;
  sosfilt has no flush and computes in subnormals.
* Channels: 4 and 8 interleaved channels of the band-stop (StreamShaper(channels=N), one call of
  ishape_sos_process_multi_f64; AVX2 where the CPU has it), N/4 or N/8 samples each, against N
  warm sosfilt calls, one per channel on its own contiguous samples. Goals: 4 channels >= 4x,
  8 channels >= 7x. Each lane's DF2T recurrence is a chain of dependent operations (add,
  multiply, subtract, add per sample, in sosfilt's order, which bit-exactness keeps), so the
  rate per channel is bounded by that chain's latency: the last row prints the cycles per
  section per sample this machine needs on one channel, measured on cache-resident samples;
  each channel count prints its C call's cycles per section per sample, that call against
  the latency bound (rows x one channel's time per sample), the ratio the bound allows, and
  the share of the finite check StreamShaper.process makes before the call.
* Where a 10 M FIR call's time goes: bare C on cache-resident samples, one 10 M call
  streaming x and y, and process_checked (what StreamShaper.process runs: the whole call
  checked first when it is longer than the buffer, so x is read twice).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np
from scipy import signal

import inputshaping as ish
from inputshaping.stream import StreamShaper, binding

N = 10_000_000
ROUNDS = 5
CACHED = 16384    # samples per call of the rows on cache-resident data (x and y fit in L2)


def race(runs: dict[str, Callable[[], object]], rounds: int = ROUNDS) -> dict[str, float]:
    """Best CPU time of each row (this thread's), the rows taking turns; each run once first.

    CPU time, not wall time: on a shared machine the wall clock counts the other processes'
    turns too; every row here runs on one thread, so its CPU time is its cost. The wall-clock
    best of the row is kept in WALL for the report.
    """
    for fn in runs.values():
        fn()
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(rounds):
        for name, fn in runs.items():
            t0, w0 = time.thread_time(), time.perf_counter()
            fn()
            best[name] = min(best[name], time.thread_time() - t0)
            WALL[name] = min(WALL.get(name, float("inf")), time.perf_counter() - w0)
    return best


WALL: dict[str, float] = {}


def report(times: dict[str, float], reference: str, samples: int = N) -> None:
    base = times[reference]
    for name, t in times.items():
        wall = WALL.get(name, t)
        print(f"  {name:<40} {t * 1e3:8.1f} ms CPU ({wall * 1e3:7.1f} wall) "
              f"{samples / t / 1e6:7.1f} M samples/s  {base / t:6.2f}x {reference}")


def goal(what: str, value: float, target: float, unit: str = "x") -> None:
    print(f"  goal {what} >= {target:g}{unit}: {value:.2f}{unit}, "
          f"{'met' if value >= target else 'MISSED'}")


def band_stop() -> tuple[ish.iir.SosShaper, np.ndarray]:
    iir = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    return iir, np.array(iir.sos)


def digital(x: np.ndarray) -> None:
    cv = ish.discretize(ish.cv(4.0, 0.03, humps=3), 1000.0)
    c64 = StreamShaper(cv, backend="c", block=4096)
    c32 = StreamShaper(cv, backend="c", dtype="float32", block=4096)
    assert np.array_equal(c64.process(x[:100_000]),
                          StreamShaper(cv, backend="python").process(x[:100_000]))
    x32 = x.astype(np.float32)
    y, y32 = np.empty_like(x), np.empty_like(x32)
    print(f"digital CV shaper: {cv.n_impulses} taps, longest delay {cv.max_delay} samples, "
          f"{N / 1e6:g} M samples")
    times = race({"C backend, out= (float64)": lambda: c64.process(x, out=y),
                  "C backend, out= (float32)": lambda: c32.process(x32, out=y32),
                  "C backend, process_checked (float64)": lambda: c64.process_checked(x, y)})
    fir = np.zeros(cv.max_delay + 1)
    fir[cv.delays] = cv.gains
    m = 200_000       # lfilter of the FIR is slow: timed on a slice, scaled
    t = race({"lfilter": lambda: signal.lfilter(fir, [1.0], x[:m])}, rounds=2)["lfilter"]
    times["scipy.signal.lfilter (FIR taps, scaled)"] = t * N / m
    WALL["scipy.signal.lfilter (FIR taps, scaled)"] = WALL["lfilter"] * N / m
    report(times, "scipy.signal.lfilter (FIR taps, scaled)")
    goal("float64 rate", N / times["C backend, out= (float64)"] / 1e6, 300, " M/s")
    goal("float32 rate", N / times["C backend, out= (float32)"] / 1e6, 500, " M/s")
    blocks = x[:1 << 20].reshape(-1, 256)
    yb = np.empty(256)

    def stream() -> None:
        for b in blocks:
            c64.process(b, out=yb)

    t = race({"blocks": stream}, rounds=3)["blocks"] / len(blocks)
    c = times["C backend, out= (float64)"] / N * 256
    print(f"  a stream of 256-sample blocks (float64, out=): {t * 1e6:.1f} us per call, of which "
          f"{c * 1e6:.2f} us is the shaping at the one-call rate")
    per_call(cv, x)
    hz = _cpu_hz()
    where_time_goes(cv, x, hz)
    if hz:
        for dtype, size in (("float64", 8), ("float32", 4)):
            cycles = times[f"C backend, out= ({dtype})"] * hz / N
            bound = cv.n_impulses * (1 + (32 - size) / 64) / (32 // size) / 2
            print(f"  {dtype}: {cycles:.2f} cycles per sample at the nominal {hz / 1e9:.2f} GHz, "
                  f"{cycles / cv.n_impulses:.3f} per tap; the loads' bound {bound:.2f} cycles "
                  "per sample")


def bare_digital(cv: ish.DigitalShaper, dtype: str, block: int,
                 checked: bool = False) -> Callable[..., None]:
    """ishape_digital_process_* (or _checked_) through cffi on pointers made once, as C calls it."""
    module = binding.load()[0]
    ffi, lib, suffix = module.ffi, module.lib, binding.SUFFIX[dtype]
    delays = np.asarray(cv.delays, dtype=np.uint32)
    gains = np.asarray(cv.gains, dtype=dtype)
    buffer = np.zeros(cv.max_delay + block, dtype=dtype)
    s = ffi.new(f"ishape_digital_{suffix} *")
    status = getattr(lib, f"ishape_digital_init_{suffix}")(
        s, binding.pointer(ffi, delays), binding.pointer(ffi, gains), delays.size,
        binding.pointer(ffi, buffer), buffer.size)
    assert status == 0
    process = getattr(lib, f"ishape_digital_process_{'checked_' if checked else ''}{suffix}")

    def run(xp: object, yp: object, n: int, _keep: object = (delays, gains, buffer)) -> None:
        process(s, xp, yp, n)
    return run


def per_call(cv: ish.DigitalShaper, x: np.ndarray) -> None:
    """What StreamShaper.process(x, out=y) costs over the bare C call, by block size.

    The Python path validates each call (type, dtype, shape, contiguity, out) and checks every
    sample finite (the C library's process_checked: while it copies the inputs into its
    buffer for a block of up to the buffer's 4096, in a pass of its own before a longer
    one, so the 65536 and 1 M rows read x twice); fitted as
    a + b n over the bare call, it reaches the goal rate R only for n >= a / (1/R - 1/C - b),
    C the bare rate, and never if b >= 1/R - 1/C.
    """
    print("\n  StreamShaper.process(x, out=y) against the bare C call (best per call, CPU time):")
    for dtype, target in (("float64", 300e6), ("float32", 500e6)):
        fit = {}
        for n in (256, 4096, 65536, 1 << 20):
            xs = np.ascontiguousarray(x[:n], dtype=dtype)
            ys = np.empty_like(xs)
            s = StreamShaper(cv, backend="c", dtype=dtype, block=4096)
            bare, ffi = bare_digital(cv, dtype, 4096), binding.load()[0].ffi
            xp, yp = binding.pointer(ffi, xs), binding.pointer(ffi, ys)
            calls = max(1, (1 << 21) // n)

            def py(s: StreamShaper = s, xs: np.ndarray = xs, ys: np.ndarray = ys,
                   calls: int = calls) -> None:
                for _ in range(calls):
                    s.process(xs, out=ys)

            def c(bare: Callable[..., None] = bare, xp: object = xp, yp: object = yp,
                  n: int = n, calls: int = calls) -> None:
                for _ in range(calls):
                    bare(xp, yp, n)

            t = race({"python": py, "c": c}, rounds=7)
            tp, tc = t["python"] / calls, t["c"] / calls
            fit[n] = (tp, tc)
            print(f"    {dtype} {n:8d} samples: {tp * 1e6:9.2f} us ({n / tp / 1e6:6.1f} M/s), "
                  f"bare C {tc * 1e6:9.2f} us ({n / tc / 1e6:6.1f} M/s): +{(tp - tc) * 1e6:.2f} us "
                  f"per call, {'meets' if n / tp >= target else 'below'} {target / 1e6:g} M/s")
        (p0, c0), (p1, c1) = fit[256], fit[1 << 20]
        b = ((p1 - c1) - (p0 - c0)) / ((1 << 20) - 256)
        a = (p0 - c0) - b * 256
        room = 1 / target - c1 / (1 << 20) - b
        where = f"n >= {a / room:.0f} samples" if room > 0 else "no block size at this load"
        print(f"    {dtype} bound: +{a * 1e6:.2f} us per call + {b * 1e9:.3f} ns per sample "
              f"(the finite check) over bare C at {(1 << 20) / c1 / 1e6:.0f} M/s: "
              f"{target / 1e6:g} M/s needs {where}")


def where_time_goes(cv: ish.DigitalShaper, x: np.ndarray, hz: float | None) -> None:
    """The 10 M call against the same work on cache-resident data, bare C (no Python).

    "in cache": N / 16384 calls on the same 16384 samples (x and y stay in L2: the kernels
    and the copy into the buffer alone); "one call": the 10 M samples streamed from and to
    memory (the kernels prefetch the next pass); "process_checked": what StreamShaper.process
    runs, which checks the whole call first when it is longer than the buffer (x read twice:
    a refused call leaves y and the state untouched).
    """
    module = binding.load()[0]
    ffi = module.ffi
    print("\n  where the time of a 10 M call goes (bare C, best CPU time):")
    for dtype in ("float64", "float32"):
        xs = np.ascontiguousarray(x, dtype=dtype)
        ys = np.empty_like(xs)
        xp, yp = binding.pointer(ffi, xs), binding.pointer(ffi, ys)
        process = bare_digital(cv, dtype, 4096)
        checked = bare_digital(cv, dtype, 4096, checked=True)
        calls = N // CACHED

        def cached(process: Callable[..., None] = process, xp: object = xp, yp: object = yp,
                   calls: int = calls) -> None:
            for _ in range(calls):
                process(xp, yp, CACHED)

        t = race({"in cache": cached, "one call": lambda p=process, a=xp, b=yp: p(a, b, N),
                  "process_checked": lambda p=checked, a=xp, b=yp: p(a, b, N)}, rounds=5)
        rows = [("in cache", t["in cache"], calls * CACHED), ("one call", t["one call"], N),
                ("process_checked", t["process_checked"], N)]
        print("    " + dtype + ": " + ", ".join(
            f"{name} {samples / dt / 1e6:.0f} M/s"
            + (f" ({dt * hz / samples:.2f} cycles/sample)" if hz else "")
            for name, dt, samples in rows))
        stream = t["one call"] / N / (t["in cache"] / (calls * CACHED)) - 1
        check = t["process_checked"] / t["one call"] - 1
        print(f"      streaming x and y from memory: {stream * 100:+.0f} % over cache-resident; "
              f"the whole-call finite check first (x read twice): {check * 100:+.0f} %")


def sos(x: np.ndarray) -> None:
    iir, coeffs = band_stop()
    c = StreamShaper(iir, backend="c")
    checked = StreamShaper(iir, backend="c")
    assert np.array_equal(c.process(x[:100_000]), signal.sosfilt(coeffs, x[:100_000]))
    y = np.empty_like(x)
    print(f"\nChebyshev II band-stop (crane paper): {coeffs.shape[0]} sections, "
          f"{N / 1e6:g} M samples")
    times = race({"C backend, out= (float64)": lambda: c.process(x, out=y),
                  "C backend, process_checked": lambda: checked.process_checked(x, y),
                  "scipy.signal.sosfilt": lambda: signal.sosfilt(coeffs, x)})
    report(times, "scipy.signal.sosfilt")
    goal("one channel vs sosfilt", times["scipy.signal.sosfilt"]
         / times["C backend, out= (float64)"], 1.2)
    cost = times["C backend, process_checked"] / times["C backend, out= (float64)"] - 1
    print(f"  goal process_checked within 10 % of process: {cost * 100:+.1f} %, "
          f"{'met' if cost <= 0.10 else 'MISSED'}")


def silence() -> None:
    iir, coeffs = band_stop()
    warm = np.zeros(1_000_000)
    warm[0] = 1.0
    zeros = np.zeros(N)
    _, zi = signal.sosfilt(coeffs, warm, zi=np.zeros((coeffs.shape[0], 2)))
    z_max = float(np.max(np.abs(zi)))
    kind = "subnormal" if z_max < np.finfo(np.float64).tiny else "normal"
    print(f"\nsilence after an impulse, {N / 1e6:g} M zeros; sosfilt's state after 1 M samples: "
          f"max |z| = {z_max:.3g} ({kind})")
    quiet = StreamShaper(iir, backend="c")
    quiet.process(warm)
    normal = StreamShaper(iir, backend="c")
    x = np.cumsum(np.random.default_rng(0).standard_normal(N)) * 1e-3
    y = np.empty_like(zeros)
    times = race({"C backend on silence, out=": lambda: quiet.process(zeros, out=y),
                  "C backend on normal input, out=": lambda: normal.process(x, out=y),
                  "scipy.signal.sosfilt (no flush)":
                      lambda: signal.sosfilt(coeffs, zeros, zi=zi)}, rounds=3)
    report(times, "scipy.signal.sosfilt (no flush)")
    ratio = times["C backend on normal input, out="] / times["C backend on silence, out="]
    print(f"  C on silence runs {ratio:.2f}x its rate on normal input "
          f"({'no subnormal slowdown' if ratio >= 0.9 else 'SLOWER'})")


def channels(x: np.ndarray) -> None:
    iir, coeffs = band_stop()
    single = StreamShaper(iir, backend="c")
    y = np.empty_like(x)
    one = race({"one": lambda: single.process(x, out=y)})["one"]
    xc, yc = x[:CACHED].copy(), np.empty(CACHED)

    def cached() -> None:
        for _ in range(N // CACHED):
            single._impl.process(xc, yc)

    # one channel's recurrence on cache-resident samples: its latency, per sample
    latency = race({"cached": cached})["cached"] / (N // CACHED * CACHED)
    for count, target in ((4, 4.0), (8, 7.0)):
        xs = x.reshape(-1, count)
        cols = [np.ascontiguousarray(xs[:, c]) for c in range(count)]
        multi = StreamShaper(iir, backend="c", channels=count)
        check = StreamShaper(iir, backend="c", channels=count).process(xs[:50_000])
        for c in range(count):
            assert np.array_equal(check[:, c], signal.sosfilt(coeffs, cols[c][:50_000]))
        ys = np.empty_like(xs)
        print(f"\n{count} channels of the band-stop, {xs.shape[0] / 1e6:g} M samples each "
              f"({N / 1e6:g} M in all)")
        call, check = f"C call alone ({count} channels)", "the finite check of x (numpy sum)"
        base = f"scipy.signal.sosfilt x {count} channels"
        times = race({f"C backend, {count} channels, out=": lambda m=multi, a=xs, b=ys:
                      m.process(a, out=b),
                      call: lambda m=multi, a=xs, b=ys: m._impl.process(a, b),
                      check: lambda a=xs: np.isfinite(a.sum()),
                      base: lambda a=cols: [signal.sosfilt(coeffs, col) for col in a]})
        report(times, base)
        goal(f"{count} channels vs sosfilt", times[base]
             / times[f"C backend, {count} channels, out="], target)
        sections = coeffs.shape[0]
        # the lanes' recurrences are independent: at the latency bound a call of `rows` rows
        # costs rows x one channel's time per sample (its sections overlap as the lanes do)
        bound = xs.shape[0] * latency
        hz = _cpu_hz()
        per = (f"{times[call] * hz / (xs.shape[0] * sections * count):.2f} cycles per section "
               f"per sample per channel (nominal {hz / 1e9:.2f} GHz), " if hz else "")
        print(f"  the C call: {per}{times[call] / bound:.2f}x its latency bound "
              f"({bound * 1e3:.1f} ms: one channel's time per sample in cache x {xs.shape[0]} "
              "rows); "
              f"the bound allows {times[base] / bound:.1f}x sosfilt, "
              f"{'so it does not forbid' if times[base] / bound >= target else 'below'} the "
              f"{target:g}x goal; the check of x costs "
              f"{times[check] / times[f'C backend, {count} channels, out='] * 100:.0f} % of "
              "the call (a refused block must leave y and the state untouched)")
    hz = _cpu_hz()
    if hz:
        cycles = latency * hz / coeffs.shape[0]
        print(f"\n  latency bound: one channel needs {cycles:.1f} cycles per section per sample "
              f"on cache-resident samples ({one * hz / N / coeffs.shape[0]:.1f} on the 10 M "
              f"call; CPU time at the nominal {hz / 1e9:.2f} GHz of /proc/cpuinfo); the chain "
              "add, multiply, subtract, add is 4 latencies of 3-4 cycles")


def _cpu_hz() -> float | None:
    """The CPU's nominal clock (Linux), or None."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("cpu MHz"):
                    return float(line.split(":")[1]) * 1e6
    except OSError:
        return None
    return None


if __name__ == "__main__":
    print(f"load average: {' '.join(f'{v:.1f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} CPUs); re-measure on a quiet machine\n")
    samples = np.cumsum(np.random.default_rng(0).standard_normal(N)) * 1e-3
    digital(samples)
    sos(samples)
    silence()
    channels(samples)
