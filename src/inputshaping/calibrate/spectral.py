"""A shaper designed for a measured spectrum: linear programs on Klipper's remaining vibration.

For impulses on a time grid of duration T, Klipper's remaining vibration
``R(z) = sum_k max(V_k psd_k - c, 0) / sum_k max(psd_k - c, 0)`` is convex in the amplitudes;
with ``V_k <= r_k`` written as the polygon constraints ``Re(exp(-j theta_m) H_k) <= r_k
cos(pi / M)`` (a regular M-gon inside the circle, so the bound is conservative) and one slack
``u_k >= psd_k r_k - c`` per bin and test damping, ``R(z) <= target`` for every test damping is
a set of linear constraints. Among the shapers meeting it, the program minimizes Klipper's
smoothing: with the amplitude-weighted mean time held at ``t_c`` (a linear constraint), both
turn offsets of Klipper's smoothing at an acceleration ``a0`` are linear in the amplitudes, so
their maximum is an epigraph variable to minimize; ``t_c`` and ``a0`` are then moved to the
result's mean time and max_accel and the program solved again (a first pass minimizing the
second moment about the grid's middle finds the durations when no starting shaper is given).
Every result is scored with the exact metrics; the caller keeps the best.

Few of the polygon rows bind at the optimum (about 35 of 3600 in a drift program), so each
program is solved on an active set (:func:`inputshaping._lp.polygon`, HiGHS through its own
binding, presolve off): one direction per bin and damping first, then each bin's most
violated direction added and the program re-solved from the last basis, until no row of the
whole program is violated (by more than 1e-9) - the whole program's optimum, at a tenth of
its rows. The first direction of each bin is the one its residual took in the last program
of the same shape (or, for LP-drift's first, the starting shaper's): half the simplex
iterations of starting every bin at direction 0, the same optimum (to 1e-7).

The last impulse carries at least 5 %: eq. (1) measures the vibration against an impulse at
the shaper's LAST time, so a negligible trailing impulse lowers Klipper's remaining vibration
by ``exp(-z w dt)`` without changing the motion (a 0.1 % impulse 5 ms late takes 15 % off at
46 Hz); an earlier version (last impulse >= 0.1 %) drew part of its max_accel gain from this.

For drift, the constraints are repeated on copies of each spectrum stretched in frequency by
factors ``l`` (the peak moved from f to l f): since eq. (1) depends on frequency and time only
through their product, that is the shaper's V at ``l f_k`` on the measured bins; the target
may differ per stretch (e.g. a reference shaper's own remaining vibration there). Several
measurements add their own constraints (each with its own threshold and total), so the
program holds the target on the worst of them, as Klipper judges several data sets.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from inputshaping import _lp as highs
from inputshaping.calibrate import klipper
from inputshaping.calibrate.drift import stretched_remaining
from inputshaping.shaper import Shaper

# polygon sides of the |H| bound, grid points per duration, smallest last impulse (module
# docstring: the last grid time is a real end of the shaper), amplitudes below this dropped
_POLYGON = 12
_N_TIMES = 48
_LAST = 0.05
_DROP = 1e-7
# the stretch factors a result is checked on; durations tried from a starting shaper,
# relative to its own
_CHECK_STEP = 0.0025
_AROUND = (1.0, 1.15)

#: an allowance on remaining vibration: one fraction, or one per stretch factor
Target = float | Callable[[NDArray[np.float64]], NDArray[np.float64]]


def _targets(target: Target, stretches: Sequence[float]) -> tuple[float, ...]:
    if callable(target):
        return tuple(float(x) for x in target(np.asarray(stretches, dtype=float)))
    return (float(target),) * len(stretches)


def _rows(f: NDArray[np.float64], p: NDArray[np.float64],
          dampings: Sequence[float], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows psd_k Re(exp(-j theta_m) H_k) / cos(pi/M) for every damping, bin and direction."""
    theta = 2.0 * math.pi * np.arange(_POLYGON) / _POLYGON
    out = []
    w = 2.0 * math.pi * f[:, None]
    for z in dampings:
        h = np.exp(-z * w * (t[-1] - t)) * np.exp(1j * w * math.sqrt(1 - z * z) * t)
        r = (np.cos(theta)[:, None, None] * h.real + np.sin(theta)[:, None, None] * h.imag)
        out.append(r * (p[:, None] / math.cos(math.pi / _POLYGON)))
    return np.stack(out)                                   # (D, M, K, N)


class _Problem:
    """The bins above threshold of each spectrum, and the stretches the target holds over."""

    def __init__(self, spectra: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
                 dampings: Sequence[float], stretches: Sequence[float], target: Target):
        self.parts = []
        for f, psd in spectra:
            # R does not change with the PSD's scale; a unit peak keeps the program well scaled
            p = psd / psd.max()
            threshold = 1.0 / klipper.VIBRATION_REDUCTION
            above = p > threshold
            self.parts.append((f[above], p[above], threshold, float((p[above] - threshold).sum())))
        self.spectra, self.dampings = list(spectra), tuple(dampings)
        self.stretches, self.target = tuple(stretches), target
        self.targets = _targets(target, self.stretches)

    def blocks(self, t: NDArray[np.float64]
               ) -> list[tuple[NDArray[np.float64], float, float, float]]:
        """(rows, threshold, total, target) per spectrum and stretch."""
        return [(_rows(lam * f, p, self.dampings, t), c, total, r)
                for f, p, c, total in self.parts
                for lam, r in zip(self.stretches, self.targets, strict=True)]

    def each(self, a: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Exact worst remaining vibration over the spectra and dampings, per stretch."""
        return stretched_remaining(a, t, self.spectra, self.dampings, self.stretches)


def _grouped(blocks: Sequence[tuple[NDArray[np.float64], float, float, float]]
             ) -> NDArray[np.float64]:
    """The polygon rows grouped per (block, damping, bin): (groups, directions, times)."""
    return np.concatenate([rows.transpose(0, 2, 1, 3).reshape(-1, rows.shape[1], rows.shape[3])
                           for rows, _, _, _ in blocks])


def _solve(blocks: Sequence[tuple[NDArray[np.float64], float, float, float]], *,
           t: NDArray[np.float64], centre: float, accel: float | None = None,
           seed: dict[tuple[int, ...], NDArray[np.intp]] | None = None,
           guess: NDArray[np.float64] | None = None) -> NDArray[np.float64] | None:
    """Solve one program: amplitudes meeting each block's R <= target, or None if infeasible.

    Without `accel` the cost is the second moment about `centre`; with it, Klipper's smoothing
    at that acceleration with the mean time held at `centre`. The polygon rows are generated
    as needed (:func:`inputshaping._lp.polygon`): the optimum of the whole program. `seed`
    holds, per program shape, each bin's direction at the last optimum: the next program of
    that shape starts from them; `guess` (amplitudes on the same grid, e.g. the optimum before
    a stretch was added) starts each bin at its residual's direction there instead.
    """
    n_t = t.size
    # polygon rows grouped per (block, damping, bin): psd Re(.) - u <= c
    poly = _grouped(blocks)                                              # (G, M, N)
    threshold = np.concatenate([np.full(rows.shape[0] * rows.shape[2], c)
                                for rows, c, _, _ in blocks])
    n_u = poly.shape[0]
    n_var = n_t + n_u + 1
    dense = [np.concatenate([np.ones(n_t), np.zeros(n_u + 1)])]    # amplitudes sum to 1
    lower, upper = [1.0], [1.0]
    cost = np.zeros(n_var)
    if accel is None:
        cost[:n_t] = (t - centre) ** 2 / t[-1] ** 2
    else:
        # with the mean time fixed, both turn offsets are linear in the amplitudes:
        # offset_90 + offset_180 bounded by the variable s, which is minimized
        dt = t - centre
        late = dt >= 0
        dense += [np.concatenate([t, np.zeros(n_u + 1)]),
                  np.concatenate([math.sqrt(2.0) * late * (klipper.SCV + 0.5 * accel * dt) * dt,
                                  np.zeros(n_u), [-1.0]]),
                  np.concatenate([0.5 * accel * dt**2, np.zeros(n_u), [-1.0]])]
        lower += [centre, -np.inf, -np.inf]
        upper += [centre, 0.0, 0.0]
        cost[-1] = 1.0
    # one row per (block, damping): the sum of its bins' slack variables <= target x total
    n_d = [rows.shape[0] for rows, _, _, _ in blocks]
    n_k = np.repeat([rows.shape[2] for rows, _, _, _ in blocks], n_d)
    sums = np.zeros((n_k.size, n_var))
    sums[np.repeat(np.arange(n_k.size), n_k), n_t + np.arange(n_u)] = 1.0
    fixed = np.vstack([*dense, sums])
    lower += [-np.inf] * n_k.size
    upper += list(np.repeat([target * total for _, _, total, target in blocks], n_d))
    col_lower = np.zeros(n_var)
    col_lower[n_t - 1] = _LAST
    program = highs.program(cost, (col_lower, np.full(n_var, np.inf)), highs.sparse_rows(fixed),
                            (np.asarray(lower), np.asarray(upper)))
    first = None if seed is None else seed.get(poly.shape[:2])
    if guess is not None:
        first = np.argmax(poly @ guess, axis=1)
    solved = highs.polygon(program, poly, (n_t + np.arange(n_u), -1.0), upper=threshold,
                           first=first)
    if solved is None:
        return None
    x, directions = solved
    if seed is not None:
        seed[poly.shape[:2]] = directions
    return np.clip(x[:n_t], 0.0, None)


def _point(a: NDArray[np.float64], t: NDArray[np.float64]) -> tuple[float, float]:
    """(mean time, max_accel) of impulses: where the least-smoothing program linearizes."""
    return float((a * t).sum() / a.sum()), klipper.max_accel((a, t))


def _shaper(a: NDArray[np.float64], t: NDArray[np.float64], problem: _Problem, *,
            name: str, shortest: float) -> Shaper:
    keep = a > _DROP
    target = problem.targets if callable(problem.target) else problem.targets[0]
    return Shaper(a[keep], t[keep], name=name, design={
        "type": "spectrum-lp", "target": target, "duration": float(t[-1]),
        "dampings": problem.dampings, "stretches": problem.stretches,
        "shortest": shortest})


def spectrum_shaper(frequency: NDArray[np.float64] | None, psd: NDArray[np.float64] | None,
                    target: Target, period: float,
                    dampings: Sequence[float] = klipper.TEST_DAMPINGS, *,
                    shift: float = 0.0,
                    spectra: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]]
                    | None = None, name: str = "LP", shortest: float = 0.0,
                    start: Shaper | None = None) -> Shaper | None:
    """The LP shaper of least smoothing found with ``R <= target`` (None if none is found).

    Parameters
    ----------
    frequency, psd : ndarray or None
        The spectrum (Hz, PSD), bins above 200 Hz removed; None when `spectra` is given.
    target : float or callable
        Remaining vibration allowed (fraction), >= 0; or a function of the stretch factors
        (ndarray) returning the allowance at each (e.g. a reference shaper's remaining
        vibration on the stretched spectra, plus a slack).
    period : float
        Period of the main resonance (s): durations of 0.6 to 1.6 periods are tried.
    dampings : sequence of float, optional
        Test dampings; R is held below the target at each.
    shift : float, optional
        Relative drift of the spectrum in frequency the target must hold over (0.015: every
        copy stretched by 0.985 to 1.015, checked on 0.25 % steps), in [0, 0.5).
    spectra : sequence of (ndarray, ndarray), optional
        Several measurements, all held to the target (instead of `frequency`, `psd`).
    name : str, optional
        The shaper's name.
    shortest : float, optional
        Durations below this (s) are known to be infeasible and not tried (the ``shortest``
        of a design with less drift or fewer measurements).
    start : Shaper, optional
        A shaper meeting the target (a reference): the duration search is skipped and the
        least-smoothing program solved on grids of 1 and 1.15 times its duration at its
        mean time and max_accel (`period` and `shortest` unused).

    Returns
    -------
    Shaper or None
        ``design`` holding the target, duration, stretches and ``shortest`` (the shortest
        duration found feasible); the largest Klipper max_accel among the programs solved.

    Notes
    -----
    First the least-second-moment program at durations of 0.6 to 1.6 periods in five steps,
    from the shortest up, until two are feasible; then, at the best of them and half a step
    either side, the least-smoothing program at that shaper's own max_accel and mean time.
    Each result is scored by the exact metrics (the polygon bound is conservative).
    """
    measured = list(spectra) if spectra is not None else [(frequency, psd)]
    # the program holds the ends and the middle of the drift; a result is checked on 0.25 %
    # steps and the worst violated one added to the program (cutting planes, at most twice)
    steps = np.arange(0.0, shift + _CHECK_STEP / 2, _CHECK_STEP)
    check_at = tuple(np.unique(np.concatenate([1.0 - steps, 1.0 + steps, [1 - shift, 1 + shift]])))
    ends = (1.0 - shift, 1.0, 1.0 + shift) if shift > 0 else (1.0,)
    problem = _Problem(measured, dampings, ends, target)
    verify = _Problem(measured, dampings, check_at, target)
    allowed = np.asarray(verify.targets) * (1 + 1e-6)
    scale = np.linspace(0.6, 1.6 * (1.0 + shift), 5)
    found: list[tuple[float, float, NDArray[np.float64], NDArray[np.float64]]] = []

    seed: dict[tuple[int, ...], NDArray[np.intp]] = {}

    def attempt(duration: float, refine: tuple[float, float] | None) -> None:
        t = np.linspace(0.0, duration, _N_TIMES + 1)
        held, a = problem, None
        for _ in range(3):
            blocks = held.blocks(t)
            if refine is None:
                a = _solve(blocks, t=t, centre=0.5 * duration, seed=seed, guess=a)
            else:
                a = _solve(blocks, t=t, centre=refine[0], accel=refine[1], seed=seed, guess=a)
            if a is None:
                return
            excess = verify.each(a, t) - allowed
            if excess.max() <= 0:
                found.append((klipper.max_accel((a, t)), duration, a, t))
                return
            held = _Problem(measured, dampings,
                            (*held.stretches, check_at[int(np.argmax(excess))]), target)

    if start is not None:
        point = _point(start.amplitudes, start.times)
        # the first program starts from the directions of the starting shaper's residuals
        poly = _grouped(problem.blocks(start.times))
        seed[poly.shape[:2]] = np.argmax(poly @ start.amplitudes, axis=1)
        # no second pass at the best result's own point: on the 44 shared files it found the
        # same optimum again (max_accel within 5e-10), at a third of LP-drift's programs
        for d in _AROUND:
            attempt(d * start.duration, point)
        if not found:
            return None
        _, _, a, t = max(found, key=lambda x: x[0])
        return _shaper(a, t, problem, name=name, shortest=min(x[1] for x in found))
    for s in scale:
        if s * period >= shortest:
            attempt(s * period, None)
        if len(found) == 2:
            break
    if not found:
        return None
    first = min(x[1] for x in found)
    _, best_d, a, t = max(found, key=lambda x: x[0])
    centre, accel = _point(a, t)
    step = 0.5 * (scale[1] - scale[0]) * period
    for d in (best_d - step, best_d, best_d + step):
        if math.isfinite(accel) and accel > 0 and d > centre:
            attempt(d, (centre, accel))
    _, _, a, t = max(found, key=lambda x: x[0])
    return _shaper(a, t, problem, name=name, shortest=first)
