"""Robust shapers: the convolution (CV) shaper and the shortest shaper for an uncertainty box.

:func:`cv` is the multi-hump convolution shaper of Park, Lee and Lim (KSME 2002): ZV shapers
designed at ``(1 -/+ k)`` times the nominal frequency AND damping, convolved (Table 1 of the
paper), with k (or k1, k2) solved so the humps equal the tolerance.

:func:`robust` goes beyond the paper: given the box (or boxes, one per mode) of frequencies and
dampings a machine may have, it finds the shortest shaper of non-negative impulses whose residual
vibration stays <= vtol over the whole box, by linear programming on a time grid, and compares it
with every named shaper placed as well as it can be.

Both hold shapers to eq. (1) of the CV paper (``definition="eq1"`` of
:func:`~inputshaping.residual_vibration`): the residual over that of an unshaped impulse at the
shaper's last impulse time.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize

from inputshaping import _validation as check
from inputshaping.sensitivity import residual_vibration
from inputshaping.shaper import Shaper, convolve

__all__ = ["Box", "Candidate", "RobustDesign", "cv", "robust"]

_DEFINITION = "eq1"
_ALONG = ("diagonal", "frequency")
# points per interval between neighbouring zeros in the coarse hump scan
_HUMP_SCAN = 40
# largest k: the lowest component ZV stays above 5 % of the nominal frequency
_K_MAX = 0.95
# Smallest k of the one- and two-hump CV root bracket.
_K_MIN = 1e-6
_HUMP_XATOL = 1e-9


@dataclass(frozen=True)
class _Impulses:
    """Bare impulses for residual_vibration while solving (no normalization or merging)."""

    amplitudes: NDArray[np.float64]
    times: NDArray[np.float64]


def _zv_impulses(frequency: float, damping: float) -> tuple[NDArray[np.float64], ...]:
    root = math.sqrt(1.0 - damping**2)
    k = math.exp(-damping * math.pi / root)
    return np.array([1.0, k]) / (1.0 + k), np.array([0.0, 0.5 / (frequency * root)])


def _convolved(points: Sequence[tuple[float, float]]) -> _Impulses:
    a, t = np.ones(1), np.zeros(1)
    for f, z in points:
        za, zt = _zv_impulses(f, z)
        a = np.multiply.outer(a, za).ravel()
        t = np.add.outer(t, zt).ravel()
    order = np.argsort(t, kind="stable")
    return _Impulses(a[order], t[order])


def _component_scales(humps: int, k: Sequence[float]) -> tuple[float, ...]:
    """Scales of Table 1's ZV design points, increasing (k1 > k2 for 3 and 4 humps)."""
    if humps == 1:
        return (1 - k[0], 1 + k[0])
    if humps == 2:
        return (1 - k[0], 1.0, 1 + k[0])
    k1, k2 = k
    middle = (1.0,) if humps == 4 else ()
    return (1 - k1, 1 - k2, *middle, 1 + k2, 1 + k1)


# the humps a design sets equal to vtol (counted from the low-frequency side)
_TARGETS = {1: (0,), 2: (0,), 3: (0, 1), 4: (0, 1)}


@dataclass(frozen=True)
class _Line:
    """The line the humps are measured on: scale s -> (s f_n, s z_n) or (s f_n, z_n)."""

    frequency: float
    damping: float
    along: str

    def vibration(self, impulses: Any, s: ArrayLike) -> NDArray[np.float64]:
        s = np.asarray(s, dtype=float)
        z = s * self.damping if self.along == "diagonal" else np.full(s.shape, self.damping)
        return residual_vibration(impulses, s * self.frequency, z, definition=_DEFINITION)

    def zeros(self, impulses: Any, scales: Sequence[float]) -> NDArray[np.float64]:
        """The zeros of V next to each component's design scale.

        On the diagonal (and for an undamped mode) every design point lies on the line, so the
        zeros are the design scales.
        Along frequency they are the minima of V near each design frequency (V there is small
        but not zero when the component's damping differs from the nominal).
        """
        c = np.array(sorted(set(scales)))
        if self.along == "diagonal" or self.damping == 0:
            return c
        edges = np.concatenate([[c[0] * 0.5], 0.5 * (c[1:] + c[:-1]), [c[-1] * 1.5]])
        out = []
        for lo, hi in itertools.pairwise(edges):
            res = optimize.minimize_scalar(
                lambda s: float(self.vibration(impulses, s)), bounds=(lo, hi),
                method="bounded", options={"xatol": _HUMP_XATOL})
            out.append(res.x)
        return np.array(out)

    def humps(self, impulses: Any, zeros: NDArray[np.float64],
              which: Sequence[int] | None = None) -> tuple[NDArray[np.float64], ...]:
        """Locations and heights of the maxima of V between neighbouring zeros.

        A coarse scan of each interval brackets the maximum; a bounded scalar optimizer refines
        it. ``which`` limits the refinement to some humps (the others keep the scan value).
        """
        u = np.linspace(0.0, 1.0, _HUMP_SCAN + 2)
        grid = zeros[:-1, None] + np.diff(zeros)[:, None] * u
        v = self.vibration(impulses, grid)
        j = np.clip(np.argmax(v, axis=1), 1, _HUMP_SCAN)
        rows = np.arange(grid.shape[0])
        loc, height = grid[rows, j], v[rows, j]
        for i in range(grid.shape[0]) if which is None else which:
            res = optimize.minimize_scalar(
                lambda s: -float(self.vibration(impulses, s)),
                bounds=(grid[i, j[i] - 1], grid[i, j[i] + 1]), method="bounded",
                options={"xatol": _HUMP_XATOL})
            if -res.fun >= height[i]:
                loc[i], height[i] = res.x, -res.fun
        return loc, height


def _k_limit(damping: float) -> float:
    """Largest k with every component damping (1 + k) z_n below 1."""
    if damping == 0:
        return _K_MAX
    return min(_K_MAX, (1.0 - 1e-9) / damping - 1.0)


def _seed(humps: int, vtol: float, k_max: float) -> NDArray[np.float64]:
    """A starting point for the (k1, k2) solve, from the undamped solutions' trend with vtol."""
    r = vtol / 0.05
    k = (0.47 * r**0.28, 0.21 * r**0.4) if humps == 3 else (0.58 * r**0.23, 0.36 * r**0.3)
    k1 = min(k[0], 0.98 * k_max)
    return np.array([k1, min(k[1], 0.8 * k1)])


def cv(frequency: float, damping: float = 0.0, humps: int = 1, vtol: float = 0.05,
       along: str = "diagonal") -> Shaper:
    """Design the robust convolution (CV) shaper with 1 to 4 humps.

    The shaper convolves ZV shapers designed at scaled copies of the nominal mode (Table 1 of
    Park, Lee and Lim 2002): ``(1 -/+ k)(f_n, z_n)`` for one hump, plus the nominal ZV for two;
    ``(1 -/+ k1)`` and ``(1 -/+ k2)`` for three, plus the nominal ZV for four. Its residual
    vibration is the product of the factors' (eq. 4), zero at every design point.

    Parameters
    ----------
    frequency : float
        Nominal natural frequency in Hz, > 0.
    damping : float, optional
        Nominal damping ratio, 0 <= damping < 1 (0 is the undamped case).
    humps : int, optional
        1, 2, 3 or 4.
    vtol : float, optional
        Hump height, the tolerated residual vibration (eq. 1), 0 < vtol < 1.
    along : {"diagonal", "frequency"}
        The line the humps are measured on: ``"diagonal"`` (the paper's reading, frequency and
        damping scaled together, ``f = s f_n, z = s z_n``) or ``"frequency"`` (fixed damping
        ``z_n``; the component ZVs stay those of Table 1).

    Returns
    -------
    Shaper
        ``2**(number of ZVs)`` impulses (fewer where times coincide). ``design`` holds ``k``
        (a tuple, ``(k,)`` or ``(k1, k2)``), ``components`` (each ZV's frequency and damping),
        ``zeros`` and ``zero_dampings`` (the zeros of V on the line), ``hump_frequencies``,
        ``hump_dampings`` and ``hump_heights``, ``residual`` (largest error of the humps the
        design sets equal to vtol) and the inputs.

    Raises
    ------
    DesignError
        If no k in the allowed range (0 < k < 0.95 and (1 + k) damping < 1) reaches vtol.

    Notes
    -----
    A hump is the maximum of V between two neighbouring zeros on the line, located by a coarse
    scan and refined by a bounded scalar optimizer. One hump (and two) fix k by a bracketing
    root finder on ``hump(k) = vtol`` (for two humps the low-frequency hump, the larger one);
    three humps set the low-side outer hump and the middle hump to vtol, four humps the two
    low-side humps, by a 2-D root solve in (k1, k2). On the diagonal, k depends only on the
    damping, vtol and the hump count, not on the frequency.

    Examples
    --------
    >>> import inputshaping as ish
    >>> s = ish.cv(4.0, 0.03, humps=1, vtol=0.05)
    >>> s.n_impulses, round(s.design["hump_heights"][0], 6)
    (4, 0.05)
    """
    fn = check.frequency(frequency)
    zn = check.damping(damping)
    h = check.integer("humps", humps, 1, 4)
    v = check.fraction("vtol", vtol)
    along = check.choice("along", along, _ALONG)
    line = _Line(fn, zn, along)
    k_max = _k_limit(zn)
    if not k_max > 0.01:
        raise check.DesignError(
            f"damping={zn:g} leaves no room for the CV design points (need (1 + k) damping < 1)")

    def features(k: Sequence[float], which: Sequence[int] | None
                 ) -> tuple[NDArray[np.float64], ...]:
        scales = _component_scales(h, k)
        imp = _convolved([(c * fn, c * zn) for c in scales])
        zeros = line.zeros(imp, scales)
        return (zeros, *line.humps(imp, zeros, which))

    targets = _TARGETS[h]
    if h <= 2:
        def gap(k: float) -> float:
            return float(features((k,), targets)[2][0]) - v

        top = gap(k_max)
        if top < 0:
            raise check.DesignError(
                f"vtol={v:g} is not reached by any k <= {k_max:.3g} for a {h}-hump CV shaper "
                f"(largest hump {top + v:.3g}); use a smaller vtol")
        bottom = gap(_K_MIN)
        if bottom > 0:
            raise check.DesignError(
                f"vtol={v:g} is below the smallest hump {bottom + v:.3g} a {h}-hump CV shaper "
                f"reaches (at k = {_K_MIN:g}); use a larger vtol")
        k: tuple[float, ...] = (optimize.brentq(gap, _K_MIN, k_max, xtol=1e-15, rtol=1e-15),)
    else:
        k = _solve_two(features, targets, v, seed=_seed(h, v, k_max), k_max=k_max, humps=h)
    scales = _component_scales(h, k)
    points = [(c * fn, c * zn) for c in scales]
    zeros, loc, height = features(k, None)
    residual = float(np.max(np.abs(height[list(targets)] - v)))
    if residual > 1e-7:
        raise check.DesignError(
            f"the {h}-hump CV solve did not converge (hump error {residual:.2g})")
    shaper = convolve(*(Shaper(*_zv_impulses(f, z), name="ZV") for f, z in points))
    z_line = (lambda s: s * zn) if along == "diagonal" else (lambda s: np.full_like(s, zn))
    name = "CV" if h == 1 else f"CV{h}"
    return Shaper(shaper.amplitudes, shaper.times, name=name, design={
        "type": "CV", "frequency": fn, "damping": zn, "vtol": v, "humps": h, "along": along,
        "definition": _DEFINITION, "k": tuple(float(x) for x in k),
        "components": tuple({"frequency": float(f), "damping": float(z)} for f, z in points),
        "zeros": tuple(float(x) for x in zeros * fn),
        "zero_dampings": tuple(float(x) for x in z_line(zeros)),
        "hump_frequencies": tuple(float(x) for x in loc * fn),
        "hump_dampings": tuple(float(x) for x in z_line(loc)),
        "hump_heights": tuple(float(x) for x in height),
        "residual": residual,
    })


def _solve_two(features: Any, targets: Sequence[int], vtol: float, *, seed: NDArray[np.float64],
               k_max: float, humps: int) -> tuple[float, float]:
    """Solve the two target humps = vtol for (k1, k2) with 0 < k2 < k1 < k_max.

    Newton's method with a forward-difference Jacobian refreshed by Broyden's update (each
    hump evaluation is a scan plus bounded optimizations, so evaluations are what costs),
    steps halved to stay inside the admissible triangle; scipy's bounded least squares takes
    over if that stalls.
    """

    def admissible(x: NDArray[np.float64]) -> bool:
        return bool(0 < x[1] < x[0] < k_max)

    def equations(x: NDArray[np.float64]) -> NDArray[np.float64]:
        if not admissible(x):
            # outside the admissible triangle: a large residual pushes the solver back
            return np.array([1.0 + abs(x[0]), 1.0 + abs(x[1])])
        return features((x[0], x[1]), targets)[2][list(targets)] - vtol

    x = np.array(seed, dtype=float)
    f = equations(x)
    h = 1e-7
    jac = np.column_stack([(equations(x + h * e) - f) / h for e in np.eye(2)])
    for _ in range(40):
        if np.max(np.abs(f)) < 1e-12:
            break
        try:
            dx = -np.linalg.solve(jac, f)
        except np.linalg.LinAlgError:
            break
        step = 1.0
        while not admissible(x + step * dx) and step > 1e-4:
            step /= 2
        x_new = x + step * dx
        f_new = equations(x_new)
        d = x_new - x
        if not d @ d > 0:
            break
        jac += np.outer(f_new - f - jac @ d, d) / (d @ d)
        x, f = x_new, f_new
    if not (admissible(x) and np.max(np.abs(f)) < 1e-9):
        lsq = optimize.least_squares(equations, seed, bounds=([1e-6, 1e-6], [k_max, k_max]),
                                     xtol=1e-15, ftol=1e-15, gtol=1e-15)
        x = lsq.x
        if not (admissible(x) and np.max(np.abs(equations(x))) < 1e-9):
            raise check.DesignError(
                f"no {humps}-hump CV shaper with humps of vtol={vtol:g} found for k1, k2 < "
                f"{k_max:.3g}; use a smaller vtol")
    return float(x[0]), float(x[1])


# ---------------------------------------------------------------------------------------------
# the shortest shaper for an uncertainty box

# directions of the polygon inscribed in the circle |H| = vtol (linear constraints of the LP)
_POLYGON = 8
# the last grid impulse is kept >= this, so the LP's duration is the shaper's last time (eq. 1)
_LAST_IMPULSE = 1e-4
# the local polish aims this far inside vtol, so the dense check passes with a margin
_POLISH_MARGIN = 1e-5
# most frequency points per box of the optimization grid
_MAX_GRID = 400
# robust(): largest ratio of the highest to the lowest nonzero box frequency, and the smallest
# vtol (the LP solver's feasibility tolerance is 1e-7)
_MAX_SPAN = 25.0
_MIN_ROBUST_VTOL = 1e-6


@dataclass(frozen=True)
class Box:
    """A range of frequencies and dampings one vibration mode may take.

    Attributes
    ----------
    frequency_range : (float, float)
        Lowest and highest frequency in Hz, 0 <= low <= high.
    damping_range : (float, float)
        Lowest and highest damping ratio, 0 <= low <= high < 1.
    """

    frequency_range: tuple[float, float]
    damping_range: tuple[float, float]

    def grid(self, n_frequency: int, n_damping: int) -> tuple[NDArray[np.float64], ...]:
        """Flat (frequencies, dampings) of an ``n_frequency x n_damping`` grid over the box."""
        (f_lo, f_hi), (z_lo, z_hi) = self.frequency_range, self.damping_range
        nf = n_frequency if f_hi > f_lo else 1
        nz = n_damping if z_hi > z_lo else 1
        f, z = np.meshgrid(np.linspace(f_lo, f_hi, nf), np.linspace(z_lo, z_hi, nz),
                           indexing="ij")
        return f.ravel(), z.ravel()


@dataclass(frozen=True, eq=False)
class Candidate:
    """A named shaper placed as well as it can be for the box(es).

    Attributes
    ----------
    name : str
        ``"MZV"``, ``"ZVD"``, ``"ZVDD"``, ``"EI"``, ``"EI2"``, ``"EI3"``, ``"CV"``, ..., ``"CV4"``.
    meets : bool
        Whether V <= vtol on the whole check grid of every box.
    duration : float
        Its duration in s (the shortest placement that meets the box, else the placement
        with the smallest worst-case V); nan if it could not be designed.
    max_residual : float
        Its worst V over the check grids.
    frequencies : tuple of float
        The design frequency chosen for each box (Hz).
    damping : tuple of float
        The design damping used for each box (the middle of its damping range).
    shaper : Shaper or None
        The placed shaper (the convolution of one per box), None if it could not be designed.
    note : str
        Why it could not be designed, if so.
    """

    name: str
    meets: bool
    duration: float
    max_residual: float
    frequencies: tuple[float, ...]
    damping: tuple[float, ...]
    shaper: Shaper | None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The candidate as plain values (the shaper by its impulses)."""
        return {"name": self.name, "meets": self.meets, "duration": self.duration,
                "max_residual": self.max_residual, "frequencies": self.frequencies,
                "damping": self.damping, "note": self.note}


@dataclass(frozen=True, eq=False)
class RobustDesign:
    """The shortest shaper found for a box, and how the named shapers compare.

    Attributes
    ----------
    shaper : Shaper
        The shortest shaper found. If ``meets`` is False it does NOT keep V <= vtol over the
        box: it is the best found, reported so the user sees how close it gets.
    meets : bool
        Whether ``shaper`` keeps V <= vtol on the dense check grid of every box.
    max_residual : float
        Its worst V over the check grids.
    worst_point : (float, float)
        The (frequency, damping) of that worst V.
    boxes : tuple of Box
        The boxes, one per mode.
    vtol : float
        The tolerance.
    definition : str
        The residual definition the box is held to: ``"eq1"`` (eq. 1 of the CV paper).
    lp_duration : float
        The shortest duration the linear programs found feasible (s), nan if none.
    candidates : tuple of Candidate
        Every named shaper, shortest first among those that meet the box.
    message : str
        A one-line summary, saying plainly when nothing meets the box.
    """

    shaper: Shaper
    meets: bool
    max_residual: float
    worst_point: tuple[float, float]
    boxes: tuple[Box, ...]
    vtol: float
    definition: str
    lp_duration: float
    candidates: tuple[Candidate, ...]
    message: str

    @property
    def duration(self) -> float:
        """Duration of the shaper found (s)."""
        return self.shaper.duration

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Heat map of the shaper's V over (and around) the boxes, the boxes outlined.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw.
        **kwargs
            Passed to :func:`inputshaping.plot.sensitivity_surface`.

        Returns
        -------
        The mesh drawn.
        """
        from inputshaping import plot
        from inputshaping.sensitivity import sensitivity_surface

        f_hi = max(b.frequency_range[1] for b in self.boxes)
        z_hi = max(b.damping_range[1] for b in self.boxes)
        surf = sensitivity_surface(self.shaper, np.linspace(0, 1.3 * f_hi, 261),
                                   np.linspace(0, min(0.99, 1.3 * z_hi + 0.01), 61))
        kwargs.setdefault("vmax", 100 * min(1.0, 4 * self.vtol))
        mesh = plot.sensitivity_surface(surf, ax=ax, kind="heatmap", **kwargs)
        axes = mesh.axes
        for b in self.boxes:
            (f0, f1), (z0, z1) = b.frequency_range, b.damping_range
            axes.plot([f0, f1, f1, f0, f0], [z0, z0, z1, z1, z0], color="w", lw=1.2)
        axes.set_title(f"{self.shaper.name}: V <= {100 * self.vtol:g} % "
                       f"{'met' if self.meets else 'NOT met'}, {self.duration:.4g} s")
        return mesh


def _boxes(frequency_range: Any, damping_range: Any) -> tuple[Box, ...]:
    f = np.asarray(frequency_range, dtype=object)
    multi = f.ndim == 2
    f_pairs = list(frequency_range) if multi else [frequency_range]
    z = np.asarray(damping_range, dtype=object)
    z_pairs = list(damping_range) if z.ndim == 2 else [damping_range] * len(f_pairs)
    if len(z_pairs) != len(f_pairs):
        raise check.ParameterError(
            f"damping_range must be one pair or one pair per box ({len(f_pairs)}), "
            f"got {len(z_pairs)}")
    if not f_pairs:
        raise check.ParameterError("frequency_range must hold at least one box")
    boxes = []
    for i, (fp, zp) in enumerate(zip(f_pairs, z_pairs, strict=True)):
        tag = f"[{i}]" if multi else ""
        fr = check.interval(f"frequency_range{tag}", fp, closed_low=True)
        zr = check.interval(f"damping_range{tag}", zp, high=1.0, closed_low=True)
        if fr[1] == 0:
            raise check.ParameterError(f"frequency_range{tag} must reach above 0 Hz")
        boxes.append(Box(fr, zr))
    return tuple(boxes)


def _poles(f: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.complex128]:
    w = 2 * math.pi * f
    return w * (-z + 1j * np.sqrt(1.0 - z**2))


def _lp(poles: NDArray[np.complex128], duration: float, n_times: int
        ) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Smallest polygon bound gamma >= |H| (eq. 1) over the poles, impulses on a time grid.

    Variables: the grid amplitudes and gamma; minimize gamma subject to
    ``Re(exp(-j theta_m) H(p_k)) <= gamma cos(pi / M)`` for M directions (a regular M-gon
    inside the circle |H| = gamma), the amplitudes summing to one.
    """
    t = np.linspace(0.0, duration, n_times + 1)
    e = np.exp(np.multiply.outer(poles, duration - t))                       # (K, N + 1)
    theta = 2 * math.pi * np.arange(_POLYGON) / _POLYGON
    rows = (np.cos(theta)[:, None, None] * e.real + np.sin(theta)[:, None, None] * e.imag)
    rows = rows.reshape(-1, t.size)
    a_ub = np.hstack([rows, np.full((rows.shape[0], 1), -math.cos(math.pi / _POLYGON))])
    a_eq = np.concatenate([np.ones(t.size), [0.0]])[None, :]
    c = np.zeros(t.size + 1)
    c[-1] = 1.0
    bounds = [(0.0, None)] * (t.size - 1) + [(_LAST_IMPULSE, None), (0.0, None)]
    res = optimize.linprog(c, A_ub=a_ub, b_ub=np.zeros(a_ub.shape[0]), A_eq=a_eq, b_eq=[1.0],
                           bounds=bounds, method="highs")
    if res.status != 0:
        return math.inf, t, np.zeros(t.size)
    return float(res.x[-1]), t, np.clip(res.x[:-1], 0.0, None)


def _merge(t: NDArray[np.float64], a: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Merge runs of neighbouring nonzero grid impulses into one (sum, mean time)."""
    nz = np.flatnonzero(a > 1e-9)
    group = np.concatenate([[0], np.cumsum(np.diff(nz) > 1)])
    amp = np.bincount(group, weights=a[nz])
    time = np.bincount(group, weights=a[nz] * t[nz]) / amp
    return amp / amp.sum(), time - time[0]


def _polish(amp: NDArray[np.float64], time: NDArray[np.float64],
            poles: NDArray[np.complex128], vtol: float) -> tuple[NDArray[np.float64], ...]:
    """Shorten the shaper by SLSQP on amplitudes and times with |H|^2 <= vtol^2 at the poles.

    Times are scaled by the starting duration and the constraints by vtol^2, so every
    quantity the solver sees is of order one.
    """
    n = amp.size
    scale = time[-1]
    p = poles * scale
    bound = (1 - _POLISH_MARGIN) ** 2
    inv = 1.0 / vtol**2

    def split(x):
        return x[:n], np.concatenate([[0.0], x[n:]])

    def response(x):
        a, t = split(x)
        e = np.exp(np.multiply.outer(p, t[-1] - t))                      # (K, n)
        return a, e, e @ a

    def g(x):
        return bound - inv * np.abs(response(x)[2]) ** 2

    def g_jac(x):
        a, e, h = response(x)
        dh_dt = -p[:, None] * a[None, 1:] * e[:, 1:]
        dh_dt[:, -1] = p * (h - a[-1])
        return -2 * inv * (np.conj(h)[:, None] * np.hstack([e, dh_dt])).real

    order = np.zeros((max(n - 2, 0), 2 * n - 1))
    idx = np.arange(n - 2)
    order[idx, n + idx], order[idx, n + idx + 1] = -1.0, 1.0
    objective = np.zeros(2 * n - 1)
    objective[-1] = 1.0
    sum_jac = np.concatenate([np.ones(n), np.zeros(n - 1)])[None, :]
    constraints = [
        {"type": "eq", "fun": lambda x: np.array([x[:n].sum() - 1.0]), "jac": lambda x: sum_jac},
        {"type": "ineq", "fun": g, "jac": g_jac},
    ]
    if n > 2:
        constraints.append({"type": "ineq", "fun": lambda x: order @ x, "jac": lambda x: order})
    x0 = np.concatenate([amp, time[1:] / scale])
    bounds = [(0.0, 1.0)] * n + [(0.0, 2.0)] * (n - 1)
    res = optimize.minimize(lambda x: x[-1], x0, jac=lambda x: objective, method="SLSQP",
                            bounds=bounds, constraints=constraints,
                            options={"maxiter": 200, "ftol": 1e-12})
    a, t = split(np.clip(res.x, 0.0, None))
    return a, t * scale


def _vibration(shaper: Any, f: ArrayLike, z: ArrayLike) -> NDArray[np.float64]:
    """V (eq. 1) of a shaper, or of the convolution of a tuple of shapers.

    For a convolution V is the product of the factors' V (eq. 4 of the CV paper), far cheaper
    than V of the convolved impulses (their count is the product of the factors').
    """
    factors = shaper if isinstance(shaper, tuple) else (shaper,)
    v = residual_vibration(factors[0], f, z, definition=_DEFINITION)
    for s in factors[1:]:
        v = v * residual_vibration(s, f, z, definition=_DEFINITION)
    return v


# local maxima of the check grid above this fraction of the largest are refined (at most
# _REFINED_MAXIMA per box) by a continuous local search
_REFINE_ABOVE = 0.8
_REFINED_MAXIMA = 48


@dataclass(frozen=True, eq=False)
class _Verifier:
    """Worst V of a shaper over the boxes: a dense grid, its largest local maxima refined.

    The grid alone can miss the top of a narrow peak between its points, so the largest local
    maxima of the grid are refined by a bounded local search in (frequency, damping).
    """

    boxes: tuple[Box, ...]
    sizes: tuple[tuple[int, int], ...]

    def grids(self) -> list[tuple[NDArray[np.float64], ...]]:
        return [b.grid(*size) for b, size in zip(self.boxes, self.sizes, strict=True)]

    def worst(self, shaper: Any) -> tuple[float, tuple[float, float], NDArray[np.float64]]:
        """Worst V, where it is, and every refined local maximum (rows of f, z, V)."""
        found = []
        for box, size, (f, z) in zip(self.boxes, self.sizes, self.grids(), strict=True):
            v = _vibration(shaper, f, z)
            (f_lo, f_hi), (z_lo, z_hi) = box.frequency_range, box.damping_range
            grid = v.reshape(size[0] if f_hi > f_lo else 1, size[1] if z_hi > z_lo else 1)
            padded = np.pad(grid, 1, constant_values=-np.inf)
            peak = np.ones(grid.shape, dtype=bool)
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    if di or dj:
                        shifted = padded[1 + di:1 + di + grid.shape[0],
                                         1 + dj:1 + dj + grid.shape[1]]
                        peak &= grid >= shifted
            idx = np.flatnonzero(peak.ravel() & (v >= _REFINE_ABOVE * v.max()))
            idx = idx[np.argsort(v[idx])[::-1][:_REFINED_MAXIMA]]
            found.append(np.column_stack([f[idx], z[idx], v[idx]]))
            found.append(self._refine(shaper, box, size, f[idx], z[idx]))
        pts = np.vstack(found)
        i = int(np.argmax(pts[:, 2]))
        return float(pts[i, 2]), (float(pts[i, 0]), float(pts[i, 1])), pts

    @staticmethod
    def _refine(shaper: Any, box: Box, size: tuple[int, int], f0: NDArray[np.float64],
                z0: NDArray[np.float64]) -> NDArray[np.float64]:
        """Maximize V near each grid point, all at once: a bounded pattern search.

        A 7 x 7 stencil spanning one grid cell each way is evaluated around every point in one
        call; the best stencil point becomes the centre and the stencil shrinks threefold, so
        the maximum stays inside it. 14 rounds reach 2e-7 of a cell.
        """
        (f_lo, f_hi), (z_lo, z_hi) = box.frequency_range, box.damping_range
        step = np.array([(f_hi - f_lo) / max(size[0] - 1, 1),
                         (z_hi - z_lo) / max(size[1] - 1, 1)])
        lo, hi = np.array([f_lo, z_lo]), np.array([f_hi, z_hi])
        u = np.linspace(-1.0, 1.0, 7)
        stencil = np.stack(np.meshgrid(u, u, indexing="ij"), axis=-1).reshape(-1, 2)
        centre = np.column_stack([f0, z0])
        best = _vibration(shaper, centre[:, 0], centre[:, 1])
        rows = np.arange(centre.shape[0])
        for _ in range(14):
            pts = np.clip(centre[:, None, :] + stencil[None, :, :] * step, lo, hi)
            v = _vibration(shaper, pts[..., 0], pts[..., 1])
            j = np.argmax(v, axis=1)
            better = v[rows, j] > best
            centre[better] = pts[rows[better], j[better]]
            best = np.where(better, v[rows, j], best)
            step = step / 3.0
        return np.column_stack([centre, best])


def _named_families(vtol: float) -> list[tuple[str, Any]]:
    from inputshaping import impulse

    families: list[tuple[str, Any]] = [
        ("MZV", lambda z: impulse.mzv(1.0, z)),
        ("ZVD", lambda z: impulse.zvd(1.0, z)), ("ZVDD", lambda z: impulse.zvdd(1.0, z))]
    families += [("EI" if h == 1 else f"EI{h}", lambda z, h=h: impulse.ei(1.0, z, vtol, h))
                 for h in (1, 2, 3)]
    families += [("CV" if h == 1 else f"CV{h}", lambda z, h=h: cv(1.0, z, h, vtol))
                 for h in (1, 2, 3, 4)]
    return families


def _scaled(base: Shaper, frequency: float, name: str) -> Shaper:
    return Shaper(base.amplitudes, base.times / frequency, name=name)


def _place(base: Shaper, verifier: _Verifier, scan_grid: tuple[NDArray[np.float64], ...],
           vtol: float) -> tuple[float, float]:
    """Place a 1 Hz design on one box: returns (design frequency, worst V in the box).

    The placement is the shortest one (highest design frequency) that meets the box, found on
    the coarse grid, then on the check grid, then confirmed with the refined worst V; if none
    meets, the one with the smallest worst V.
    """
    (box,) = verifier.boxes
    (check_grid,) = verifier.grids()
    f_lo, f_hi = box.frequency_range
    f_d = np.geomspace(0.5 * max(f_lo, 0.05 * f_hi), 1.5 * f_hi, 64)

    def worst(grid, fd):
        fd = np.atleast_1d(fd)
        v = residual_vibration(base, grid[0][None, :] / fd[:, None],
                               np.broadcast_to(grid[1], (fd.size, grid[1].size)),
                               definition=_DEFINITION)
        return v.max(axis=1)

    def coarse(x: float) -> float:
        return float(worst(scan_grid, x)[0])

    def fine(x: float) -> float:
        return float(worst(check_grid, x)[0])

    def exact(x: float) -> float:
        return verifier.worst(_scaled(base, x, ""))[0]

    scan = worst(scan_grid, f_d)
    i = int(np.argmin(scan))
    res = optimize.minimize_scalar(coarse, bounds=(f_d[max(i - 1, 0)], f_d[min(i + 1, 63)]),
                                   method="bounded", options={"xatol": 1e-7 * f_d[i]})
    best = float(res.x)
    best_v = exact(best)
    above = np.flatnonzero((f_d > best) & (scan > vtol))
    if best_v > vtol or above.size == 0:
        return best, best_v
    hi = float(f_d[above[0]])
    edge = optimize.brentq(lambda x: coarse(x) - vtol, best, hi, xtol=1e-10 * hi)
    if fine(edge) > vtol:
        edge = optimize.brentq(lambda x: fine(x) - vtol, best, edge, xtol=1e-10 * hi)
    # the refined worst can exceed the grid's: step back toward the best placement
    for _ in range(12):
        edge_v = exact(edge)
        if edge_v <= vtol:
            return edge, edge_v
        edge = 0.5 * (best + edge)
    return best, best_v


def _candidates(verifiers: Sequence[_Verifier], joint: _Verifier,
                scans: Sequence[tuple[NDArray[np.float64], ...]], vtol: float
                ) -> list[Candidate]:
    out = []
    boxes = joint.boxes
    z_design = [0.5 * (b.damping_range[0] + b.damping_range[1]) for b in boxes]
    for name, family in _named_families(vtol):
        try:
            bases = {z: family(z) for z in set(z_design)}
        except check.DesignError as exc:
            out.append(Candidate(name, False, math.nan, math.nan, (), tuple(z_design), None,
                                 note=str(exc)))
            continue
        placed = [_place(bases[z], ver, scan, vtol)
                  for z, ver, scan in zip(z_design, verifiers, scans, strict=True)]
        parts = [_scaled(bases[z], fd, name) for z, (fd, _) in zip(z_design, placed, strict=True)]
        shaper = convolve(*parts) if len(parts) > 1 else parts[0]
        shaper = Shaper(shaper.amplitudes, shaper.times, name=name, design={
            "type": "placed", "family": name, "frequencies": tuple(p[0] for p in placed),
            "dampings": tuple(z_design)})
        v = joint.worst(tuple(parts))[0]
        out.append(Candidate(name, v <= vtol, shaper.duration, v,
                             tuple(p[0] for p in placed), tuple(z_design), shaper))
    return out


def robust(frequency_range: Any, damping_range: Any = (0.0, 0.0), vtol: float = 0.05, *,
           n_frequency: int = 25, n_damping: int = 3, n_times: int = 120,
           check_factor: int = 8, max_duration: float | None = None,
           candidates: bool = True) -> RobustDesign:
    """Design the shortest shaper keeping V <= vtol over a box of modes.

    Parameters
    ----------
    frequency_range : (float, float) or sequence of (float, float)
        The frequencies (Hz) the mode may have, ``0 <= low <= high``; a sequence of pairs gives
        one box per mode (a machine with several resonances). The highest frequency may be
        at most 25 times the lowest nonzero one (the time taken grows fast with the ratio: about
        1 s at 10, 7 s at 20, over a minute at 40).
    damping_range : (float, float) or sequence of (float, float), optional
        Its damping ratios, ``0 <= low <= high < 1``; one pair for all boxes or one per box.
    vtol : float, optional
        The tolerated residual vibration, 1e-6 <= vtol < 1, held to eq. (1) of the CV paper
        (``definition="eq1"`` of :func:`~inputshaping.residual_vibration`).
    n_frequency, n_damping : int, optional
        Grid points per box side the linear programs are written on (>= 2); along frequency
        at least 4 per 1/T for a duration T (V varies on that scale), up to 400.
    n_times : int, optional
        Impulse-time grid intervals of each linear program (>= 20).
    check_factor : int, optional
        The check grid is this many times denser along frequency (and half as many times along
        damping, at least 2) than the optimization grid (>= 2).
    max_duration : float, optional
        Longest duration searched (s); default 12 periods of the lowest nonzero frequency.
    candidates : bool, optional
        Also place and report the named shapers (MZV, ZVD, ZVDD, EI 1-3, CV 1-4).

    Returns
    -------
    RobustDesign
        The shaper, whether it meets the box on the check grid, its worst V, the named
        candidates and a message. When nothing meets the box, ``meets`` is False and the
        message says how close the best one gets.

    Notes
    -----
    With impulse times on a grid of ``n_times + 1`` points over a duration T, ``|H| <= vtol``
    at every point of the box grid is a set of linear constraints on the amplitudes (|H|
    inside a regular polygon inscribed in the circle |H| = vtol), so each T is a linear program
    (HiGHS); bisection on T finds the shortest feasible one. The solution is polished (runs of
    neighbouring impulses merged, amplitudes and times refined by SLSQP with the exact
    ``|H|^2 <= vtol^2``), then checked on the denser grid, whose largest local maxima are
    refined by a bounded local search (so a peak between grid points is not missed); points
    where the check fails join the constraints and the polish repeats.

    Examples
    --------
    >>> import inputshaping as ish
    >>> r = ish.robust((3.0, 7.0), (0.01, 0.06), 0.05, candidates=False)
    >>> r.meets, r.max_residual <= 0.05
    (True, True)
    """
    boxes = _boxes(frequency_range, damping_range)
    v = check.fraction("vtol", vtol)
    if v < _MIN_ROBUST_VTOL:
        raise check.ParameterError(
            f"vtol must be in [{_MIN_ROBUST_VTOL:g}, 1) for robust (the linear programs are "
            f"solved to about 1e-7), got {v:g}")
    nf = check.integer("n_frequency", n_frequency, 2)
    nzd = check.integer("n_damping", n_damping, 2)
    nt = check.integer("n_times", n_times, 20)
    cf = check.integer("check_factor", check_factor, 2)
    f_max = max(b.frequency_range[1] for b in boxes)
    f_min = min(b.frequency_range[0] for b in boxes)
    slowest = f_min if f_min > 0 else min(b.frequency_range[1] for b in boxes)
    if f_max > _MAX_SPAN * slowest:
        raise check.ParameterError(
            f"the boxes span {slowest:g} to {f_max:g} Hz, a ratio of {f_max / slowest:.3g}; "
            f"robust handles at most {_MAX_SPAN:g} (the linear programs grow with the ratio "
            "and would take minutes)")
    t_max = 12.0 / slowest if max_duration is None else check.positive(
        "max_duration", max_duration)
    if f_min == 0:
        # H(0) = 1 for every shaper with amplitudes summing to one: no duration helps
        t_max = min(t_max, 0.5 / f_max)

    def sizes(duration: float) -> tuple[tuple[int, int], ...]:
        # V of a shaper of duration T varies on a frequency scale ~1/T: >= 4 points per 1/T
        return tuple((min(_MAX_GRID, max(nf, math.ceil(4 * duration * (b.frequency_range[1] -
                                                                         b.frequency_range[0]))
                                         + 1)), nzd) for b in boxes)

    def poles_for(duration: float) -> NDArray[np.complex128]:
        grids = [b.grid(*size) for b, size in zip(boxes, sizes(duration), strict=True)]
        return _poles(np.concatenate([g[0] for g in grids]),
                      np.concatenate([g[1] for g in grids]))

    def lp(duration: float) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        n = int(min(2000, max(nt, math.ceil(12 * duration * f_max))))
        return _lp(poles_for(duration), duration, n)

    # double the duration until feasible, then bisect
    t_lo, t_hi = 0.0, min(0.5 / f_max, t_max)
    gamma, grid_t, amp = lp(t_hi)
    best = (gamma, t_hi, grid_t, amp)
    while gamma > v and t_hi < t_max:
        t_lo, t_hi = t_hi, min(2.0 * t_hi, t_max)
        gamma, grid_t, amp = lp(t_hi)
        if gamma < best[0]:
            best = (gamma, t_hi, grid_t, amp)
    feasible = gamma <= v
    if feasible:
        best = (gamma, t_hi, grid_t, amp)
        while t_hi - t_lo > 1e-2 * t_hi:
            mid = 0.5 * (t_lo + t_hi)
            g_mid, t_mid, a_mid = lp(mid)
            if g_mid <= v:
                t_hi, best = mid, (g_mid, mid, t_mid, a_mid)
            else:
                t_lo = mid
    _, lp_t, grid_t, amp = best
    opt_sizes = sizes(lp_t)
    poles = poles_for(lp_t)
    dense = tuple((cf * (n_f - 1) + 1, max(2, cf // 2) * (n_z - 1) + 1)
                  for n_f, n_z in opt_sizes)
    verifier = _Verifier(boxes, dense)
    lp_shaper = Shaper(amp, grid_t, name="ROBUST-LP")
    found = [lp_shaper]
    if feasible:
        a, t = _merge(grid_t, amp)
        extra = np.zeros(0, dtype=complex)
        for _ in range(8):
            a, t = _polish(a, t, np.concatenate([poles, extra]), v)
            try:
                polished = Shaper(a, t, name="ROBUST")
            except check.ParameterError:
                break
            found.append(polished)
            worst_v, _, pts = verifier.worst(polished)
            if worst_v <= v:
                break
            bad = pts[pts[:, 2] > v * (1 - _POLISH_MARGIN)]
            extra = np.concatenate([extra, _poles(bad[:, 0], bad[:, 1])])
    scored = [(s, *verifier.worst(s)[:2]) for s in found]
    meeting = [x for x in scored if x[1] <= v]
    shaper, worst_v, worst_at = (min(meeting, key=lambda x: x[0].duration) if meeting
                                 else min(scored, key=lambda x: x[1]))
    meets = worst_v <= v
    grids = [b.grid(*size) for b, size in zip(boxes, opt_sizes, strict=True)]
    named = (_candidates([_Verifier((b,), (d,)) for b, d in zip(boxes, dense, strict=True)],
                         verifier, grids, v) if candidates else [])
    named.sort(key=lambda c: (not c.meets, c.duration if c.meets else c.max_residual))
    if meets:
        message = (f"shortest shaper found: {shaper.duration:.6g} s, {shaper.n_impulses} "
                   f"impulses, worst V {worst_v:.4g} <= {v:g} over the box")
        ok = [c for c in named if c.meets]
        if ok:
            message += f"; shortest named shaper meeting the box: {ok[0].name} " \
                       f"{ok[0].duration:.6g} s"
        elif candidates:
            message += "; no named shaper meets the box"
    else:
        where = (f"V = {worst_v:.4g} > vtol = {v:g} at {worst_at[0]:.4g} Hz, damping "
                 f"{worst_at[1]:.4g}")
        message = ("NO shaper meets the box: it reaches 0 Hz, where every shaper (amplitudes "
                   f"summing to one) has V = 1; the best found reaches {where}" if f_min == 0
                   else f"NO shaper meets the box: within {t_max:.4g} s the best found reaches "
                   f"{where}")
    design = {
        "type": "robust", "definition": _DEFINITION, "vtol": v, "meets": meets,
        "max_residual": worst_v, "worst_point": worst_at,
        "boxes": [{"frequency_range": b.frequency_range, "damping_range": b.damping_range}
                  for b in boxes],
        "lp_duration": lp_t if feasible else math.nan,
        "candidates": [c.to_dict() for c in named], "message": message,
    }
    final = Shaper(shaper.amplitudes, shaper.times, name="ROBUST", design=design)
    return RobustDesign(final, meets, worst_v, worst_at, boxes, v, _DEFINITION,
                        lp_t if feasible else math.nan, tuple(named), message)
