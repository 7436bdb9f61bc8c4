"""Design times of the robust shapers: CV 1-4 humps, EI 1-3 humps (damped), robust() on a box.

Each design is timed as the best of several runs (robust(): of two) and printed in
milliseconds, with its ratio to the closed-form ZVD design timed in the same process as the
baseline. Targets of issue 3: each cv and ei design under 20 ms, robust() for one box under 5 s.
"""

import time

from inputshaping import impulse
from inputshaping.robust import cv, robust

F, Z, VTOL = 4.0, 0.03, 0.05
BOX = ((3.0, 7.0), (0.01, 0.06))


def best_ms(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times)


def main():
    cv(F, Z, 1, VTOL)  # warm up imports and caches
    base = best_ms(lambda: impulse.zvd(F, Z), 200)
    print(f"baseline zvd({F:g}, {Z:g}): {base:.4f} ms")
    rows = []
    for h in (1, 2, 3, 4):
        rows.append((f"cv humps={h}", best_ms(lambda h=h: cv(F, Z, h, VTOL), 10), 20.0))
    for h in (1, 2, 3, 4):
        rows.append((f"cv humps={h} along=frequency",
                     best_ms(lambda h=h: cv(F, Z, h, VTOL, along="frequency"), 5), None))
    for h in (1, 2, 3):
        rows.append((f"ei humps={h} damping={Z:g}",
                     best_ms(lambda h=h: impulse.ei(F, Z, VTOL, h), 10), 20.0))
    rows.append(("robust() 3-7 Hz x 0.01-0.06, no candidates",
                 best_ms(lambda: robust(*BOX, VTOL, candidates=False), 2), 5000.0))
    rows.append(("robust() 3-7 Hz x 0.01-0.06, with 9 candidates",
                 best_ms(lambda: robust(*BOX, VTOL), 2), 5000.0))
    rows.append(("robust() two boxes 3-7 Hz and 12-15 Hz",
                 best_ms(lambda: robust([(3.0, 7.0), (12.0, 15.0)], (0.01, 0.06), VTOL), 1),
                 None))
    for name, ms, target in rows:
        verdict = "" if target is None else (
            f"  (target < {target:g} ms: {'ok' if ms < target else 'MISSED'})")
        print(f"{name:<48} {ms:10.2f} ms  {ms / base:10.0f} x zvd{verdict}")


if __name__ == "__main__":
    main()
