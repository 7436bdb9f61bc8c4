"""monte_carlo from 1 to 2 worker processes, and the cost of a chunk (issue 21, item 7).

Two studies: a ZVD shaper's residual vibration over a drawn mode (frequency, damping), and a
ZV-shaped crane move over a drawn rope length. Each runs in this process (the baseline) and on
process pools of 1 and 2 workers handed in as ``executor=`` (started and warmed by one run
first); the rows take turns, best of ROUNDS, and every run must give the in-process numbers
bit for bit.

The machine is shared, so each run is timed twice: on the wall clock, and in CPU seconds, this
process's and each worker's (``psutil``, read before and after the run). Printed:

- the wall-clock 1 -> 2 scaling (what this run saw: the other processes' load is in it);
- the CPU-time scaling: the worker CPU of the 1-worker run over the busiest worker's CPU in the
  2-worker run, i.e. the wall-clock scaling two otherwise idle cores give (load balance and
  any per-worker extra work are in it; the other processes' turns are not) - the goal >= 1.7x
  is read on it, and on the wall clock when the load average is below 1;
- the per-chunk overhead: CPU time of the study cut into chunks (256 scenarios and more)
  against one chunk of all of them, in process and through a 2-worker pool (this process and
  the workers), in % and in ms per chunk; goal <= 5 % from 256 scenarios on. A task runs
  several whole chunks (``montecarlo.task_size``: about four tasks per worker, a mode's
  32 to 256 blocks), drawing them at once, so a small chunk no longer pays a task: the pool's
  floor (the CPU time of tasks that compute nothing, as many as the smallest chunks' run
  makes) is printed per task and against a task's compute. A mode study runs whole
  4096-scenario blocks (its V is evaluated block by block), so its chunk is rounded up to
  them: the row says so, and how many tasks ran. A worker's CPU time is counted in clock
  ticks of 10 ms (psutil), so a pool row of a 0.3 s run reads +-4 %; rows that run the same
  tasks differ only by noise. One chunk of everything is not always the fastest (a crane chunk of
  4096 scenarios holds 160 MB of states): a negative overhead says so.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import psutil

import inputshaping as ish
from inputshaping.study.montecarlo import chunk_size, task_size

FS = 100.0
ROUNDS = 5


def studies(scale: float) -> dict[str, tuple[Callable[..., Any], int, tuple[int, ...]]]:
    """Name -> (run, scenarios, the chunk sizes of the overhead rows)."""
    shaper = ish.zvd(4.0, 0.03)
    mode = {"frequency": ("uniform", 3.0, 5.0), "damping": ("uniform", 0.0, 0.1)}
    move = ish.shape_velocity(ish.trapezoidal_velocity(1.0, 0.5, 1.0, FS), ish.zv(0.8, 0.0),
                              FS)
    crane = ish.Crane2D(rope_length=0.7)
    rope = {"rope_length": ("uniform", 0.4, 1.0)}
    return {
        "shaper (ZVD, V over a drawn mode)":
            (lambda **kw: ish.monte_carlo(shaper, plant=mode, seed=1, **kw),
             int(2_097_152 * scale), (256, 4096, 16384, 65536)),
        "crane (ZV move, drawn rope length)":
            (lambda **kw: ish.monte_carlo(move, plant=rope, crane=crane, fs=FS, seed=1, **kw),
             int(4_096 * scale), (256, 1024)),
    }


def cpu_of(pids: list[int]) -> list[float]:
    return [sum(psutil.Process(p).cpu_times()[:2]) for p in pids]


def timed(fn: Callable[[], Any], pool: cf.ProcessPoolExecutor | None = None
          ) -> tuple[float, float, list[float], Any]:
    """Wall time, this process's CPU time and each worker's CPU time of one call."""
    pids = sorted(pool._processes) if pool is not None else []
    w0, c0, k0 = time.perf_counter(), time.process_time(), cpu_of(pids)
    out = fn()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return wall, cpu, [b - a for a, b in zip(k0, cpu_of(pids), strict=True)], out


def cpu_cost(fn: Callable[[], Any], pool: cf.ProcessPoolExecutor) -> float:
    """CPU seconds of one call, this process's and the workers'."""
    _, cpu, workers, _ = timed(fn, pool)
    return cpu + sum(workers)


def start(pool: cf.ProcessPoolExecutor, workers: int, warm: Callable[[], Any]) -> None:
    """Start every worker of `pool` (tasks that wait for each other) and warm them up."""
    list(pool.map(time.sleep, [0.2] * workers))
    assert len(pool._processes) == workers
    warm()


def same(a: Any, b: Any) -> bool:
    return a.table.keys() == b.table.keys() and all(
        np.array_equal(np.asarray(a.table[k]), np.asarray(b.table[k])) for k in a.table)


def race(rows: dict[str, tuple[Callable[[], Any], Any]], ref: Any
         ) -> dict[str, tuple[float, float, list[float]]]:
    """Best (by CPU) of ROUNDS timings per row, rows taking turns; every result checked."""
    best: dict[str, tuple[float, float, list[float]]] = {}
    for _ in range(ROUNDS):
        for name, (fn, pool) in rows.items():
            wall, cpu, workers, out = timed(fn, pool)
            assert same(out, ref), f"{name} changed the numbers"
            total = cpu + sum(workers)
            if name not in best or total < best[name][1] + sum(best[name][2]):
                best[name] = (wall, cpu, workers)
    return best


def scaling(name: str, run: Callable[..., Any], n: int) -> None:
    ref = run(n=n)
    pools = {k: cf.ProcessPoolExecutor(k) for k in (1, 2)}
    try:
        for k, pool in pools.items():
            start(pool, k, lambda p=pool: run(n=max(n // 64, 64), executor=p))
        rows = {"in process": (lambda: run(n=n), None)}
        rows |= {f"{k} worker{'s' * (k > 1)}": (lambda p=p: run(n=n, executor=p), p)
                 for k, p in pools.items()}
        best = race(rows, ref)
    finally:
        for pool in pools.values():
            pool.shutdown()
    print(f"\n{name}, {n} scenarios, chunk {ref.chunk} ({-(-n // ref.chunk)} chunks); "
          f"best of {ROUNDS}")
    for label, (wall, cpu, workers) in best.items():
        per = " + ".join(f"{w:.3f}" for w in workers)
        print(f"  {label:<11} wall {wall:7.3f} s  CPU here {cpu:7.3f} s"
              + (f", workers {per} s" if workers else "")
              + f"  {n / wall:10.0f} scenarios/s (wall)")
    wall_x = best["1 worker"][0] / best["2 workers"][0]
    cpu_x = sum(best["1 worker"][2]) / max(best["2 workers"][2])
    print(f"  1 -> 2 workers: wall {wall_x:.2f}x (load average {os.getloadavg()[0]:.1f}); "
          f"CPU-time scaling {cpu_x:.2f}x (goal >= 1.7x: {'met' if cpu_x >= 1.7 else 'MISSED'})")


def overhead(run: Callable[..., Any], n: int, asked: tuple[int, ...]) -> None:
    ref = run(n=n, chunk=n)
    sizes = {c: chunk_size(ref.system, c, n) for c in asked if c < n}
    runs = sorted({n, *sizes.values()}, reverse=True)
    smallest = min(sizes.values())
    with cf.ProcessPoolExecutor(2) as pool:
        start(pool, 2, lambda: run(n=max(n // 64, 64), executor=pool))
        rows: dict[str, tuple[Callable[[], Any], Any]] = {}
        for c in runs:
            rows[f"chunk {c} here"] = (lambda c=c: run(n=n, chunk=c), None)
            rows[f"chunk {c} pool"] = (lambda c=c: run(n=n, chunk=c, executor=pool), pool)
        best = race(rows, ref)
        # the pool's own cost of a task: as many tasks as the smallest chunks' run sends,
        # computing nothing (divmod(start, stop))
        task = task_size(ref.system, smallest, n, pool)
        floor = min(cpu_cost(lambda: ish.map_chunks(divmod, n, chunk=task, executor=pool),
                             pool) for _ in range(3))
    for where in ("here", "pool"):
        one = best[f"chunk {n} {where}"]
        base = one[1] + sum(one[2])
        for c, runs_as in sizes.items():
            row = best[f"chunk {runs_as} {where}"]
            extra = row[1] + sum(row[2]) - base
            note = "" if runs_as == c else f" (runs as chunks of {runs_as}: whole blocks)"
            tasks = -(-n // task_size(ref.system, runs_as, n, pool if where == "pool" else None))
            note += f", {tasks} task{'s' * (tasks > 1)}"
            print(f"  chunks of {c:>5} {'in process' if where == 'here' else 'on 2 workers':<12}"
                  f" {extra / base * 100:+6.1f} % CPU time against one chunk, "
                  f"{extra / (-(-n // runs_as) - 1) * 1e3:+.2f} ms per chunk{note} "
                  f"(goal <= 5 %: {'met' if extra <= 0.05 * base else 'MISSED'})")
    tasks = -(-n // task)
    per_task = floor / tasks
    compute = (best[f"chunk {n} here"][1]) / n
    print(f"  the pool's floor: a task computing nothing costs {per_task * 1e3:.2f} ms CPU "
          f"(parent + workers); chunks of {smallest} run as {tasks} tasks of {task} "
          f"scenarios, the floor {per_task / (compute * task) * 100:.1f} % of a task's compute "
          f"(a task per chunk: {per_task / (compute * smallest) * 100:.0f} %)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=1.0,
                    help="scenario counts times this (default 1: ~1 s per run here)")
    a = ap.parse_args()
    print(f"load average: {' '.join(f'{v:.1f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} CPUs)")
    for name, (run, n, chunks) in studies(a.scale).items():
        scaling(name, run, n)
        overhead(run, n, chunks)


if __name__ == "__main__":
    main()
