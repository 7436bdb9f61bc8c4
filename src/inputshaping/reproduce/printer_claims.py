"""The printer workbench's statistical claims, measured over seeded synthetic cases.

Run alone: ``python -m inputshaping.reproduce.printer_claims [--seeds 200] [--belts 1000]
[--cells 12] [--workers 2] [--averages 40] [--belt-averages 40 16]`` prints every rate with its
95 % Clopper-Pearson interval; :mod:`.printer` writes the same numbers into
out/printer/claims.json.

- Fit: the bed-slinger truth of :mod:`.printer` measured at 0, 400 and 800 g (one synthetic
  CSV each, identify with one mode), the mass form fitted. Per point: identify's error and
  its z-score (error / standard error: mean 0 and spread 1 when identify is unbiased and its
  standard error right), the model's error and whether its 95 % interval covers the truth.
  The three intervals of one fit are correlated, so each point's coverage (one per seed,
  independent) carries its own binomial interval.
- Belts: independent pairs (50 vs 52 Hz, and 50 vs 50 Hz), each belt its own seed, one mode
  fitted (one pair per comparison: the false-flag rate per comparison is the per-pair rate).
  The 5 % claimed is :func:`~inputshaping.compare_belts`' rate per comparison.
- Cells: seeds whose every cell holds vtol over the true model's frequencies.

The synthetic truth has no run-to-run drift: the fits and tests weigh the spectral noise only
(``run_to_run=False``).
"""

from __future__ import annotations

import argparse
import functools
import math
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from inputshaping.identify import identify
from inputshaping.printer.belts import compare_belts
from inputshaping.printer.synthetic import AVERAGES, synthetic_resonances
from inputshaping.printer.variation import calibrate_variation, fit_se
from inputshaping.sensitivity import residual_vibration

F0, MOVING_MASS, DAMPING = 30.0, 905.0, 0.05
POINTS = (0.0, 400.0, 800.0)
# small spectra for the many seeded cases (the mode sits well inside)
FAST = {"max_frequency": 70.0}
OPTIONS = {"modes": 1, "frequency_range": (10.0, 60.0)}
BELT_SPECTRUM = {"max_frequency": 90.0}
BELT_OPTIONS = {"modes": 1, "frequency_range": (20.0, 85.0)}
# seeds per task of an executor
_CHUNK = 10


def truth(m: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """The bed-slinger's Y frequency (Hz) with `m` grams on the bed."""
    return F0 * np.sqrt(MOVING_MASS / (MOVING_MASS + np.asarray(m, dtype=float)))


def rate_interval(hits: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Clopper-Pearson interval of a binomial rate."""
    a = (1 - confidence) / 2
    lo = stats.beta.ppf(a, hits, n - hits + 1) if hits > 0 else 0.0
    hi = stats.beta.ppf(1 - a, hits + 1, n - hits) if hits < n else 1.0
    return float(lo), float(hi)


@dataclass(frozen=True)
class FitStudy:
    """Per seed (rows) and point (columns): identify's and the model's results.

    Attributes
    ----------
    true, identified, se, model, low, high : numpy.ndarray
        (seeds, points): the truth, identify's frequency and its standard error as the fit
        weighs it, the model's frequency and its 95 % interval.
    """

    true: NDArray[np.float64]
    identified: NDArray[np.float64]
    se: NDArray[np.float64]
    model: NDArray[np.float64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]

    @property
    def model_error(self) -> NDArray[np.float64]:
        """|model / truth - 1|."""
        return np.abs(self.model / self.true - 1)

    @property
    def identify_error(self) -> NDArray[np.float64]:
        """|identified / truth - 1|."""
        return np.abs(self.identified / self.true - 1)

    @property
    def z(self) -> NDArray[np.float64]:
        """The z-scores of identify, (identified - truth) / se."""
        return (self.identified - self.true) / self.se

    @property
    def covered(self) -> NDArray[np.bool_]:
        """Whether the model's interval covers the truth."""
        return (self.low <= self.true) & (self.true <= self.high)

    def lines(self) -> list[str]:
        """The study in words: errors, bias, z spread, coverage per point with intervals."""
        n = self.true.shape[0]
        z = self.z
        worst = np.unravel_index(np.argmax(self.model_error), self.model_error.shape)
        out = [f"fit: {n} seeds x {self.true.shape[1]} points (mass form through identify)",
               f"  model error: worst {100 * self.model_error.max():.2f} %, 99th percentile "
               f"{100 * np.percentile(self.model_error, 99):.2f} % (at the worst: identify "
               f"{100 * self.identify_error[worst]:.2f} %, z {z[worst]:+.2f})",
               f"  identify error: worst {100 * self.identify_error.max():.2f} %, relative "
               f"bias {100 * np.mean(self.identified / self.true - 1):+.3f} % (+- "
               f"{100 * np.std(self.identified / self.true - 1) / math.sqrt(z.size):.3f}); "
               f"z mean {z.mean():+.3f}, z spread {z.std(ddof=1):.3f} (1 if the se is right)"]
        for k, v in enumerate(POINTS):
            hits = int(self.covered[:, k].sum())
            lo, hi = rate_interval(hits, n)
            out.append(f"  coverage at {v:g} g: {100 * hits / n:.1f} % [{100 * lo:.1f}, "
                       f"{100 * hi:.1f}] (95 % claimed)")
        hits = int(self.covered.sum())
        out.append(f"  coverage, all points: {100 * hits / self.covered.size:.1f} %")
        return out


def _fit_rows(seeds: range, averages: int = AVERAGES) -> NDArray[np.float64]:
    """(seeds, 5, points): identified, se, model, low, high."""
    values = np.array(POINTS)
    f_true = truth(values)
    rows = []
    for seed in seeds:
        modes = {float(m): identify(synthetic_resonances(
            [(float(f), DAMPING)], seed=3 * seed + k, averages=averages, **FAST), **OPTIONS)
                 for k, (m, f) in enumerate(zip(values, f_true, strict=True))}
        var = calibrate_variation(modes, "bed_mass_g", form="mass", run_to_run=False)
        lo, hi = var.band(values)
        rows.append(np.stack([[m.main.frequency for m in modes.values()],
                              [fit_se(m.main, run_to_run=False) for m in modes.values()],
                              var.frequency(values), lo, hi]))
    return np.array(rows).reshape(len(seeds), 5, len(POINTS))


def _chunks(n: int) -> list[range]:
    return [range(i, min(i + _CHUNK, n)) for i in range(0, n, _CHUNK)]


def _mapped(fn: Any, n: int, executor: Executor | None) -> list[Any]:
    """`fn` over chunks of seeds 0..n-1, in order (the same results in any executor)."""
    chunks = _chunks(n)
    return list(map(fn, chunks) if executor is None else executor.map(fn, chunks))


def fit_study(seeds: int = 200, executor: Executor | None = None, *, averages: int = AVERAGES
              ) -> FitStudy:
    """Identify and fit `seeds` seeded synthetic variations (module docstring).

    Parameters
    ----------
    seeds : int
        Number of seeded cases.
    executor : concurrent.futures.Executor, optional
        Runs chunks of seeds (default in process); the results do not depend on it.
    averages : int, optional
        Welch averages of the synthetic CSVs (the noise; default a real Klipper file's,
        :data:`~inputshaping.printer.synthetic.AVERAGES`).

    Returns
    -------
    FitStudy
    """
    r = np.concatenate(_mapped(functools.partial(_fit_rows, averages=averages), seeds,
                               executor))
    return FitStudy(np.broadcast_to(truth(np.array(POINTS)), r[:, 0].shape),
                    *(r[:, i] for i in range(5)))


def _belt_flags(seeds: range, averages: int = AVERAGES) -> NDArray[np.bool_]:
    out = []
    for s in seeds:
        a, b, c = (identify(synthetic_resonances([(f, DAMPING)], seed=base + s,
                                                 averages=averages, **BELT_SPECTRUM),
                            **BELT_OPTIONS)
                   for f, base in ((50.0, 10_000), (52.0, 20_000), (50.0, 30_000)))
        out.append((compare_belts(a, b, run_to_run=False).differ,
                    compare_belts(a, c, run_to_run=False).differ))
    return np.array(out, dtype=bool).reshape(len(seeds), 2)


def belt_study(seeds: int = 1000, executor: Executor | None = None, averages: int = AVERAGES
               ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Flags of `seeds` independent pairs: 50 vs 52 Hz, and 50 vs 50 Hz.

    `executor` as in :func:`fit_study`; `averages` the Welch averages of every synthetic CSV.
    """
    flags = np.concatenate(_mapped(functools.partial(_belt_flags, averages=averages), seeds,
                                   executor))
    return flags[:, 0], flags[:, 1]


def _cells(seeds: range) -> list[bool]:
    return [cells_hold(s) for s in seeds]


def cells_study(seeds: int = 12, executor: Executor | None = None) -> list[bool]:
    """:func:`cells_hold` for seeds 0..seeds-1 (`executor` as in :func:`fit_study`)."""
    return [h for chunk in _mapped(_cells, seeds, executor) for h in chunk]


def cells_hold(seed: int, vtol: float = 0.05) -> bool:
    """Whether every cell of one seed's table holds vtol over the true model's frequencies."""
    pts = {float(m): synthetic_resonances([(float(truth(m)), DAMPING)], seed=7000 + 3 * seed + k,
                                          **FAST) for k, m in enumerate(POINTS)}
    var = calibrate_variation(pts, "bed_mass_g", options=OPTIONS, run_to_run=False)
    table = var.schedule(vtol)
    for c in table.cells:
        m = np.linspace(c.low, c.high, 101)
        f = np.linspace(truth(m).min(), truth(m).max(), 61)
        for z in np.linspace(*var.damping_range, 5):
            if residual_vibration(c.shaper, f, z).max() > vtol * (1 + 1e-9):
                return False
    return True


def belt_lines(apart: NDArray[np.bool_], same: NDArray[np.bool_], averages: int = AVERAGES
               ) -> list[str]:
    """The belt study in words, with intervals (per comparison, at `averages`)."""
    out = []
    for name, flags in (("2 Hz at 50 Hz flagged", apart), ("same belt flagged (false)", same)):
        lo, hi = rate_interval(int(flags.sum()), flags.size)
        out.append(f"belts: {name}: {100 * flags.mean():.1f} % [{100 * lo:.1f}, "
                   f"{100 * hi:.1f}] over {flags.size} independent pairs at {averages} "
                   "averages")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the studies (``--seeds`` fits, ``--belts`` pairs, ``--cells`` tables)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=200)
    p.add_argument("--belts", type=int, default=1000)
    p.add_argument("--belt-averages", type=int, nargs="+", default=[AVERAGES],
                   help=f"Welch averages of the belt study's CSVs, one study each (default "
                   f"{AVERAGES})")
    p.add_argument("--cells", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="processes (default 1: in process)")
    p.add_argument("--averages", type=int, default=AVERAGES,
                   help=f"Welch averages of the fit study's CSVs (default {AVERAGES}: a real "
                   "Klipper file's noise)")
    args = p.parse_args(argv)
    with pool(args.workers) as executor:
        if args.seeds:
            fits = fit_study(args.seeds, executor, averages=args.averages)
            print("\n".join(fits.lines()), flush=True)
        for averages in args.belt_averages if args.belts else ():
            flags = belt_study(args.belts, executor, averages=averages)
            print("\n".join(belt_lines(*flags, averages=averages)), flush=True)
        if args.cells:
            held = sum(cells_study(args.cells, executor))
            print(f"cells: {held}/{args.cells} seeds hold vtol over the true model")
    return 0


def pool(workers: int) -> Any:
    """A process pool of `workers`, spawned (a context giving None for 1: in process)."""
    import contextlib
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    if workers <= 1:
        return contextlib.nullcontext()
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))


if __name__ == "__main__":
    raise SystemExit(main())
