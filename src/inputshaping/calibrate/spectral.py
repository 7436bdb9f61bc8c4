"""A shaper designed for a measured spectrum: linear programs on Klipper's remaining vibration.

For impulses on a time grid of duration T, Klipper's remaining vibration
``R(z) = sum_k max(V_k psd_k - c, 0) / sum_k max(psd_k - c, 0)`` is convex in the amplitudes;
with ``V_k <= r_k`` written as the polygon constraints ``Re(exp(-j theta_m) H_k) <= r_k
cos(pi / M)`` (a regular M-gon inside the circle, so the bound is conservative) and one slack
``u_k >= psd_k r_k - c`` per bin and test damping, ``R(z) <= target`` for every test damping is
a set of linear constraints. Among the shapers meeting it, the program minimizes the second
moment of the impulse times about a centre ``t_c``, which bounds Klipper's 180° smoothing
(``accel / 2`` times the variance); ``t_c`` is then moved to the amplitude-weighted mean and
the program solved again. Several durations are tried and each result is scored with the exact
metrics; the caller keeps the best.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, sparse

from inputshaping.calibrate import klipper
from inputshaping.shaper import Shaper

# polygon sides of the |H| bound, grid points per duration, smallest last impulse (so the last
# grid time is the shaper's end, as eq. (1) needs), amplitudes below this are dropped
_POLYGON = 12
_N_TIMES = 48
_LAST = 1e-3
_DROP = 1e-7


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


def _solve(rows: NDArray[np.float64], threshold: float, total: float, target: float, *,
           t: NDArray[np.float64], centre: float, accel: float | None = None
           ) -> NDArray[np.float64] | None:
    """Solve one program: amplitudes meeting R <= target, or None if infeasible.

    Without `accel` the cost is the second moment about `centre`; with it, Klipper's smoothing
    at that acceleration with the mean time held at `centre`.
    """
    n_d, n_m, n_k, n_t = rows.shape
    n_u = n_d * n_k
    # psd Re(.) - u <= c   for each (damping, direction, bin)
    u_index = np.repeat(np.arange(n_u).reshape(n_d, 1, n_k), n_m, axis=1).ravel()
    a_pos = sparse.csr_matrix(rows.reshape(-1, n_t))
    a_u = sparse.csr_matrix((-np.ones(u_index.size), (np.arange(u_index.size), u_index)),
                            shape=(u_index.size, n_u))
    blocks = [sparse.hstack([a_pos, a_u, sparse.csr_matrix((u_index.size, 1))])]
    # sum_k u_dk <= target * total   for each damping
    blocks.append(sparse.hstack([sparse.csr_matrix((n_d, n_t)),
                                 sparse.kron(sparse.eye(n_d), np.ones((1, n_k))),
                                 sparse.csr_matrix((n_d, 1))]))
    b_ub = [np.full(u_index.size, threshold), np.full(n_d, target * total)]
    eq_rows = [np.concatenate([np.ones(n_t), np.zeros(n_u + 1)])]
    eq_b = [1.0]
    cost = np.zeros(n_t + n_u + 1)
    if accel is None:
        cost[:n_t] = (t - centre) ** 2 / t[-1] ** 2
    else:
        # with the mean time fixed, both turn offsets are linear in the amplitudes:
        # offset_90 + offset_180 bounded by the variable s, which is minimized
        dt = t - centre
        late = dt >= 0
        off90 = math.sqrt(2.0) * late * (klipper.SCV + 0.5 * accel * dt) * dt
        off180 = 0.5 * accel * dt**2
        blocks.append(sparse.csr_matrix(np.vstack([
            np.concatenate([off90, np.zeros(n_u), [-1.0]]),
            np.concatenate([off180, np.zeros(n_u), [-1.0]])])))
        b_ub.append(np.zeros(2))
        eq_rows.append(np.concatenate([t, np.zeros(n_u + 1)]))
        eq_b.append(centre)
        cost[-1] = 1.0
    bounds = ([(0.0, None)] * (n_t - 1) + [(_LAST, None)] + [(0.0, None)] * n_u
              + [(0.0, None)])
    res = optimize.linprog(cost, A_ub=sparse.vstack(blocks).tocsr(), b_ub=np.concatenate(b_ub),
                           A_eq=np.vstack(eq_rows), b_eq=eq_b, bounds=bounds, method="highs")
    if res.status != 0:
        return None
    return np.clip(res.x[:n_t], 0.0, None)


def _shaper(a: NDArray[np.float64], t: NDArray[np.float64], target: float,
            dampings: Sequence[float]) -> Shaper:
    keep = a > _DROP
    return Shaper(a[keep], t[keep], name="LP", design={
        "type": "spectrum-lp", "target": target, "duration": float(t[-1]),
        "dampings": tuple(dampings)})


def spectrum_shaper(frequency: NDArray[np.float64], psd: NDArray[np.float64], target: float,
                    period: float, dampings: Sequence[float] = klipper.TEST_DAMPINGS
                    ) -> Shaper | None:
    """The LP shaper of least smoothing found with ``R <= target`` (None if none is found).

    Parameters
    ----------
    frequency, psd : ndarray
        The spectrum (Hz, PSD), bins above 200 Hz removed.
    target : float
        Remaining vibration allowed (fraction), >= 0.
    period : float
        Period of the main resonance (s): durations of 0.6 to 1.6 periods are tried.
    dampings : sequence of float, optional
        Test dampings; R is held below the target at each.

    Returns
    -------
    Shaper or None
        Named ``LP``, ``design`` holding the target and duration; the largest Klipper
        max_accel among the programs solved.

    Notes
    -----
    First the least-second-moment program at five durations; then, at the best of them and
    half a step either side, the least-smoothing program at that shaper's own max_accel and
    mean time. Each result is scored by the exact metrics (the polygon bound is conservative).
    """
    threshold = float(psd.max()) / klipper.VIBRATION_REDUCTION
    above = psd > threshold
    f, p = frequency[above], psd[above]
    total = float((p - threshold).sum())
    scale = np.linspace(0.6, 1.6, 5)
    found: list[tuple[float, float, NDArray[np.float64], NDArray[np.float64]]] = []

    def attempt(duration: float, refine: tuple[float, float] | None) -> None:
        t = np.linspace(0.0, duration, _N_TIMES + 1)
        rows = _rows(f, p, dampings, t)
        if refine is None:
            a = _solve(rows, threshold, total, target, t=t, centre=0.5 * duration)
        else:
            a = _solve(rows, threshold, total, target, t=t, centre=refine[0],
                       accel=refine[1])
        if a is None:
            return
        accel = klipper.max_accel((a, t))
        if klipper.remaining_vibration((a, t), frequency, psd, dampings) <= target * (1 + 1e-6):
            found.append((accel, duration, a, t))

    for s in scale:
        attempt(s * period, None)
    if not found:
        return None
    _, best_d, a, t = max(found, key=lambda x: x[0])
    centre = float((a * t).sum() / a.sum())
    accel = klipper.max_accel((a, t))
    step = 0.5 * (scale[1] - scale[0]) * period
    for d in (best_d - step, best_d, best_d + step):
        if math.isfinite(accel) and accel > 0 and d > centre:
            attempt(d, (centre, accel))
    _, _, a, t = max(found, key=lambda x: x[0])
    return _shaper(a, t, target, dampings)
