"""Batch RK4 crane integrator vs a loop of solve_ivp calls, at matched accuracy.

1000 nonlinear crane moves of 20 s (random rope lengths 0.3-1.2 m, random X and Y distances,
trolley following the command), twice: plain trapezoidal commands (solve_ivp integrates a
few smooth pieces) and the same commands shaped by the paper's Chebyshev II filter (the
acceleration changes at every sample, so solve_ivp restarts at every sample).

The batch integrator's error is measured against a very tight solve_ivp reference on a
subset; solve_ivp is then run at the loosest tolerance (1-2-5 steps) whose error is no
larger, and the loop over the scenarios is timed (on a subset, extrapolated, if the whole loop
would take too long). The batch is timed after a full-size warm-up call (whose time is printed
too). The machine's load is printed: on a shared 2-core machine both timings move with it.
"""

import os
import sys
import time

import numpy as np

from inputshaping.commands import shape_velocity, trapezoidal_velocity
from inputshaping.crane import Crane2D, simulate_crane, simulate_crane_batch
from inputshaping.iir import cheby2_bandstop

N = 1000
DURATION = 20.0
FS = 100.0
CHECK = 6            # scenarios used to measure accuracy
LOOP_BUDGET = 20.0   # s: time the full loop if it should take less than this


def scenarios(n, rng):
    lengths = rng.uniform(0.3, 1.2, n)
    dx, dy = rng.uniform(0.3, 2.0, n), rng.uniform(0.3, 2.0, n)
    vx = [trapezoidal_velocity(d, 0.4, 0.5, FS) for d in dx]
    vy = [trapezoidal_velocity(d, 0.4, 0.5, FS) for d in dy]
    return [Crane2D(rope_length=x) for x in lengths], vx, vy


def matched_loop(scen, idx, refs, err_batch):
    """The loosest solve_ivp tolerance as accurate as the batch, and the loop's time."""
    cranes, vx, vy = scen
    rtol, err = 1e-11, None
    for tol in [m * 10.0**e for e in range(-5, -12, -1) for m in (5, 2, 1)]:
        err = max(np.abs(simulate_crane(cranes[i], vx[i], vy[i], FS, duration=DURATION,
                                        rtol=tol, atol=tol * 1e-2).angles - refs[i]).max()
                  for i in idx)
        if err <= err_batch:
            rtol = tol
            break

    def loop(indices):
        for i in indices:
            simulate_crane(cranes[i], vx[i], vy[i], FS, duration=DURATION, rtol=rtol,
                           atol=rtol * 1e-2)

    t0 = time.perf_counter()
    loop(range(10))
    per_move = (time.perf_counter() - t0) / 10
    if per_move * N <= LOOP_BUDGET:
        t0 = time.perf_counter()
        loop(range(N))
        return rtol, err, time.perf_counter() - t0, f"all {N} moves"
    m = max(20, int(LOOP_BUDGET / per_move))
    t0 = time.perf_counter()
    loop(range(m))
    return rtol, err, (time.perf_counter() - t0) * N / m, f"{m} moves timed, extrapolated to {N}"


def run_family(label, scen, *, rng, substeps_list):
    cranes, vx, vy = scen
    idx = rng.choice(N, CHECK, replace=False)
    refs = {i: simulate_crane(cranes[i], vx[i], vy[i], FS, duration=DURATION, rtol=1e-13,
                              atol=1e-14).angles for i in idx}
    print(f"{label}:")
    for substeps in substeps_list:
        # warm-up at full size: the first call also pays for fresh memory pages (the states
        # of 1000 moves are 128 MB; on this VM first-touch faults cost up to ~1 s), printed
        t0 = time.perf_counter()
        simulate_crane_batch(cranes, vx, vy, FS, duration=DURATION, substeps=substeps)
        t_cold = time.perf_counter() - t0
        runs = []
        for _ in range(3):  # the batch takes under a second: median of 3 against noise
            t0 = time.perf_counter()
            batch = simulate_crane_batch(cranes, vx, vy, FS, duration=DURATION,
                                         substeps=substeps)
            runs.append(time.perf_counter() - t0)
        t_batch = float(np.median(runs))
        err_batch = max(np.abs(batch.angles[i] - refs[i]).max() for i in idx)
        rtol, err_loop, t_loop, how = matched_loop((cranes, vx, vy), idx, refs, err_batch)
        kind = "default" if substeps is None else "forced"
        print(f"  batch RK4, {batch.substeps} step(s)/sample ({kind}): {t_batch:7.2f} s "
              f"(median of 3), max angle error {err_batch:.2e} rad (vs solve_ivp rtol 1e-13 "
              f"on {CHECK} moves); first (cold) call {t_cold:.2f} s")
        print(f"  solve_ivp loop at matched accuracy (DOP853, rtol {rtol:g}): {t_loop:7.2f} s "
              f"({how}), max angle error {err_loop:.2e} rad")
        print(f"  ratio loop / batch: {t_loop / t_batch:.1f}x (target >= 30x; against the cold "
              f"first call {t_loop / t_cold:.1f}x); load average "
              f"now {os.getloadavg()[0]:.2f}")


def main():
    rng = np.random.default_rng(2026)
    cranes, vx, vy = scenarios(N, rng)
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    print(f"crane: {N} nonlinear moves of {DURATION:g} s at {FS:g} Hz, rope 0.3-1.2 m, "
          f"trolley following X and Y commands")
    run_family("trapezoidal commands", (cranes, vx, vy), rng=rng, substeps_list=(None, 2))
    cheby = cheby2_bandstop(4, 20.0, (0.38, 4.2), FS)
    sx = [shape_velocity(v, cheby, FS).velocity for v in vx]
    sy = [shape_velocity(v, cheby, FS).velocity for v in vy]
    run_family("the same, shaped by the Chebyshev II band-stop (0.38-4.2 Hz, 20 dB)",
               (cranes, sx, sy), rng=rng, substeps_list=(None,))
    return 0


if __name__ == "__main__":
    sys.exit(main())
