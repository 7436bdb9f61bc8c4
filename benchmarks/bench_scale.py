"""A crane Monte Carlo from one process to a Dask cluster: throughput, scaling, overhead.

The study: a ZV-shaped 1 m move of a Crane2D, rope length uniform in 0.4-1.0 m and an initial
swing drawn from a truncated normal, ``n`` scenarios (``--n 1000000`` for the issue's 10^6;
the default is sized to finish in a minute or two on this shared 2-core machine).

Printed, all timed in this run:

- scenarios/s in this process (the baseline: the same chunks, no scheduler);
- scenarios/s on a Dask ``LocalCluster`` of 1 and of 2 single-thread worker processes, and
  the CPU time per scenario of a worker (all its threads) against this process's (what the
  load does not change), and the 1 -> 2 scaling (target >= 1.7x: two workers can use at most
  the two cores, which the other developers on this machine share);
- the scheduling overhead per chunk on one worker: the run's wall time minus the compute time
  the worker reports for its tasks (Dask's task stream, the same run, so the same load), per
  chunk and as a fraction of a chunk's compute (target < 5 %), for several chunk sizes;
- the peak memory of a worker process and of one chunk's states;
- ``sensitivity_surface`` on a frequency x damping grid (uniform: the blocked fast path, and
  geometric: the direct path) in process and on a process pool of 1 and of 2 workers handed in
  as ``executor=`` (started and warmed up before the timing), and the 1 -> 2 scaling.

Every run is checked to give the in-process numbers bit for bit. ``--part surface`` runs the
surface rows alone.
"""

import argparse
import concurrent.futures as cf
import os
import resource
import time

import numpy as np
from distributed import Client, LocalCluster, get_task_stream

import inputshaping as ish

FS = 100.0
PLANT = {"rope_length": ("uniform", 0.4, 1.0),
         "initial_swing_x": ("normal", 0.0, 0.01, -0.03, 0.03)}


def study(n, chunk, executor=None, seed=1):
    move = ish.shape_velocity(ish.trapezoidal_velocity(1.0, 0.4, 0.5, FS), ish.zv(0.6), FS)
    t0 = time.perf_counter()
    mc = ish.monte_carlo(move, crane=ish.Crane2D(), plant=PLANT, n=n, seed=seed, chunk=chunk,
                         executor=executor)
    return time.perf_counter() - t0, mc


def best(runs, *args):
    """The fastest of `runs` runs (the machine is shared: the others only add load)."""
    results = [study(*args) for _ in range(runs)]
    return min(r[0] for r in results), results[0][1]


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def on_cluster(workers, n, chunk, ref, runs):
    """Wall time, the workers' summed compute time (task stream) and peak worker memory."""
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as lc, Client(lc) as client:
        # pure=False: Dask would otherwise hand back the results of a previous identical run
        ex = client.get_executor(pure=False)
        study(min(n, 4 * chunk), chunk, ex, 2)  # warm-up: imports in every worker
        timed = []
        for _ in range(runs):
            cpu0 = sum(client.run(time.process_time).values())
            with get_task_stream(client) as ts:
                dt, mc = study(n, chunk, ex)
            cpu = sum(client.run(time.process_time).values()) - cpu0
            compute = sum(s["stop"] - s["start"] for task in ts.data
                          for s in task["startstops"] if s["action"] == "compute")
            timed.append((dt, compute, cpu))
            assert all(np.array_equal(mc.table[k], ref.table[k]) for k in ref.table)
        rss = max(client.run(peak_rss_mb).values())
    dt, compute, cpu = min(timed)
    WORKER_CPU[workers] = min(t[2] for t in timed) / n
    return dt, compute, rss


# CPU seconds per scenario of the workers (all their threads), by worker count
WORKER_CPU = {}


def timed_surface(runs, shaper, f, z, executor=None):
    """Best wall time of `runs` surfaces, and the surface."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        v = ish.sensitivity_surface(shaper, f, z, executor=executor).vibration
        times.append(time.perf_counter() - t0)
    return min(times), v


def surface_rows(nf, nz, runs):
    """sensitivity_surface in process and on 1 and 2 pool workers, per grid kind."""
    shaper = ish.ei(4.0, 0.03, humps=3)
    z = np.linspace(0.0, 0.3, nz)
    print(f"sensitivity_surface of a 3-hump EI, {nf} x {nz} points, best of {runs}:")
    for kind, f in (("uniform", np.linspace(0.0, 12.0, nf)),
                    ("geometric", np.geomspace(0.1, 12.0, nf))):
        t_here, ref = timed_surface(runs, shaper, f, z)
        row = [f"{kind:>9}: in process {t_here:6.2f} s"]
        per = {}
        for k in (1, 2):
            with cf.ProcessPoolExecutor(max_workers=k) as pool:
                timed_surface(1, shaper, f[:64], z, pool)  # warm-up: imports in the workers
                per[k], v = timed_surface(runs, shaper, f, z, pool)
            assert np.array_equal(v, ref)
            row.append(f"{k} worker{'s' if k > 1 else ''} {per[k]:6.2f} s")
        print(", ".join(row) + f"; 1 -> 2 workers: {per[1] / per[2]:.2f}x, "
              f"in process -> 2 workers: {t_here / per[2]:.2f}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20_000, help="scenarios (default 20000)")
    ap.add_argument("--chunk", type=int, default=512, help="scenarios per chunk (default 512)")
    ap.add_argument("--sweep", type=int, nargs="*", default=[64, 256, 1024],
                    help="chunk sizes for the overhead table (on n / 4 scenarios)")
    ap.add_argument("--runs", type=int, default=1, help="best of this many runs (default 1)")
    ap.add_argument("--part", choices=("all", "crane", "surface"), default="all",
                    help="which rows to run (default all)")
    ap.add_argument("--grid", type=int, nargs=2, default=[2000, 2000], metavar=("NF", "NZ"),
                    help="the surface's grid (default 2000 x 2000)")
    a = ap.parse_args()
    if a.part != "crane":
        print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        surface_rows(*a.grid, a.runs)
        if a.part == "surface":
            return
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; n = {a.n}, "
          f"chunk = {a.chunk} ({-(-a.n // a.chunk)} chunks)")
    study(4 * a.chunk, a.chunk)  # warm-up
    c0 = time.process_time()
    t_here, ref = best(a.runs, a.n, a.chunk)
    cpu_here = (time.process_time() - c0) / a.runs / a.n
    t1, _, rss1 = on_cluster(1, a.n, a.chunk, ref, a.runs)
    t2, _, rss2 = on_cluster(2, a.n, a.chunk, ref, a.runs)
    print(f"in process      {a.n / t_here:9.0f} scenarios/s ({t_here:.1f} s)")
    print(f"Dask, 1 worker  {a.n / t1:9.0f} scenarios/s per worker ({t1:.1f} s)")
    print(f"Dask, 2 workers {a.n / t2 / 2:9.0f} scenarios/s per worker ({t2:.1f} s); "
          f"1 -> 2 workers: {t1 / t2:.2f}x (target >= 1.7x)")
    print(f"CPU per scenario (load-independent): in process {cpu_here * 1e3:.3f} ms, on a Dask "
          f"worker {WORKER_CPU[1] * 1e3:.3f} ms ({WORKER_CPU[1] / cpu_here:.2f}x, its event "
          "loop included; a worker runs with Dask's MALLOC_TRIM_THRESHOLD_=65536, so every "
          "temporary above 128 KB is fresh pages: crane/metrics.py keeps its own below)")
    samples = round(ref._setup.options["duration"] * FS) + 1
    print(f"peak memory of a worker process: {rss1:.0f} MB (1 worker), {rss2:.0f} MB (2); "
          f"one chunk's states: {a.chunk * 8 * samples * 8 / 1e6:.0f} MB; the table in the "
          f"client: {sum(v.nbytes for v in ref.table.values()) / 1e6:.0f} MB")
    if not a.sweep:
        return
    m = max(a.n // 4, *a.sweep)
    print(f"scheduling overhead per chunk on 1 worker, {m} scenarios: wall time minus the "
          f"worker's compute time (Dask's task stream, same run), target < 5 %:")
    print(f"{'chunk':>7} {'chunks':>7} {'compute/chunk':>14} {'overhead/chunk':>15} "
          f"{'fraction':>9}")
    for c in a.sweep:
        _, ref_c = study(m, c)
        t_d, compute, _ = on_cluster(1, m, c, ref_c, a.runs)
        k = -(-m // c)
        print(f"{c:>7} {k:>7} {1e3 * compute / k:>11.1f} ms {1e3 * (t_d - compute) / k:>12.2f} "
              f"ms {100 * (t_d - compute) / compute:>8.1f} %")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
