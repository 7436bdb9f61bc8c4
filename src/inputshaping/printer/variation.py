"""A printer's resonance as a function of a variable (bed mass, height), fitted from measurements.

Each point (a value of the variable and one or more measurements of the axis there) is
identified by :func:`inputshaping.identify` (repeats pooled); the point's frequency is the
dominant mode's, with its standard error. A frequency model is fitted to the points by
weighted least squares (weights ``1 / se²``):

- ``"mass"``: ``f = f0 sqrt(M / (M + m))``, a spring carrying the moving mass M (g, fitted)
  plus the added mass m (the variable, >= 0); the frequencies must fall with the mass;
- ``"linear"``: ``f = a + b v``;
- ``"interp"``: the piecewise-linear curve through the points (one parameter per point).

Uncertainty: the parameters' covariance ``(J^T W J)^-1``; when the points scatter about the
model more than their standard errors allow (chi-squared test at 5 %), it is multiplied by
``chi² / dof`` and the intervals use Student's t (the rule :func:`inputshaping.identify.pool`
follows). The interval of the model at a value is ``f(v) ± q sqrt(g^T C g)`` (g the model's
gradient); ``q`` is the normal quantile (pointwise) or Scheffé's ``sqrt(chi2_p(conf))``
(simultaneous: the band holds the whole true curve at the confidence, for a model linear in
its parameters, approximately for ``"mass"``).

Choice (``form="auto"``): the forms the points support (at least as many points as
parameters; ``"mass"`` for a variable named like a mass, masses >= 0 and frequencies that do
not rise significantly with the mass) ranked by AIC = chi² + 2 p (the standard errors are
known, so chi² is -2 log L up to a constant); the lowest wins and the result says why.

The table (:meth:`Variation.schedule`) is :func:`inputshaping.schedule` over the variable's
range with the fitted curve, every cell's frequency box widened by the largest relative
half-width of the simultaneous band (so each cell holds ``vtol`` over the band, not only on the
curve); for ``"interp"`` also by the gap between the linear and a PCHIP interpolant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import interpolate, optimize, stats

from inputshaping import _validation as check

__all__ = ["FORMS", "Variation", "VariationPoint", "calibrate_variation", "fit_se"]

FORMS = ("mass", "linear", "interp")
_PARAMETERS = {"mass": 2, "linear": 2}
# most points a variation accepts, and most repeats per point (bounds the work)
_MAX_POINTS = 64
_MAX_REPEATS = 32
# the fewest-cells search of schedule() tries up to this many cells
_MAX_AUTO_CELLS = 16
_GRID = 401
# largest magnitude of a variable's value (grams, millimetres: far beyond any printer)
_MAX_VALUE = 1e6


@dataclass(frozen=True)
class VariationPoint:
    """One measured point: a value and the dominant mode identified there.

    Attributes
    ----------
    value : float
        The variable's value.
    frequency, frequency_se : float
        The dominant mode's frequency (Hz) and its standard error.
    frequency_interval : (float, float)
        Its interval at the identification's confidence.
    damping_interval : (float, float)
        The mode's damping interval.
    sources : tuple of str
        The measurements identified (repeats pooled).
    """

    value: float
    frequency: float
    frequency_se: float
    frequency_interval: tuple[float, float]
    damping_interval: tuple[float, float]
    sources: tuple[str, ...]


def fit_se(mode: Any, run_to_run: bool = True) -> float:
    """A mode's frequency standard error, with or without the run-to-run term.

    :func:`~inputshaping.identify` gives a spectrum mode's statistical standard error and
    widens only its interval by the measured run-to-run repeatability
    (:func:`inputshaping.identify.run_to_run_se`, in quadrature), so that the interval covers
    a repeat measurement. ``run_to_run=True`` adds the same term to the standard error;
    ``False`` keeps the spectral estimate's noise only (for synthetic data, which have no
    run-to-run drift, or back-to-back measurements with nothing changed). Modes not fitted on
    a spectrum (free decays) are returned as they are.

    Parameters
    ----------
    mode : Mode
        An identified mode.
    run_to_run : bool, optional
        Add the run-to-run term (default) or not.

    Returns
    -------
    float
        The standard error in Hz.
    """
    from inputshaping.identify import run_to_run_se

    drift = run_to_run_se(mode.frequency)
    if not run_to_run or mode.method != "spectrum":
        return float(mode.frequency_se)
    return math.hypot(float(mode.frequency_se), drift)


def _is_mass(variable: str) -> bool:
    return "mass" in variable.lower()


def _model(form: str, theta: NDArray[np.float64], v: NDArray[np.float64],
           knots: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Model frequencies at `v` and their gradient (len(v), p) with respect to theta."""
    if form == "linear":
        return theta[0] + theta[1] * v, np.column_stack([np.ones_like(v), v])
    if form == "mass":
        f0, big_m = theta[0], math.exp(theta[1])
        root = np.sqrt(big_m / (big_m + v))
        # d f / d log M = M * f0 * v / (2 sqrt(M) (M + v)^1.5)
        return f0 * root, np.column_stack([root, 0.5 * f0 * root * v / (big_m + v)])
    basis = np.eye(knots.size)
    grad = np.column_stack([np.interp(v, knots, basis[k]) for k in range(knots.size)])
    return grad @ theta, grad


@dataclass(frozen=True, eq=False)
class Variation:
    """A frequency model over a variable, fitted from measured points.

    Attributes
    ----------
    variable : str
        The variable's name (``"bed_mass_g"``, ``"z_mm"``, ...).
    form : str
        The model: ``"mass"``, ``"linear"`` or ``"interp"``.
    parameters : dict
        ``{"f0", "moving_mass"}`` (Hz, g), ``{"intercept", "slope"}`` (Hz, Hz per unit) or
        ``{"f@<value>": ...}`` per point.
    covariance : ndarray
        Covariance of the fitted parameters (``"mass"``: of f0 and log M).
    points : tuple of VariationPoint
        The points, by increasing value.
    criterion : dict
        AIC of every form tried.
    reason : str
        Why `form` was chosen, in words.
    widened : bool
        Whether the covariance was scaled because the points scatter beyond their errors.
    confidence : float
        Confidence of the intervals.
    theta : ndarray
        The fitted parameter vector (``"mass"``: f0 and log M).
    dof : int
        Points minus parameters.
    """

    variable: str
    form: str
    parameters: dict[str, float]
    covariance: NDArray[np.float64] = field(repr=False)
    points: tuple[VariationPoint, ...]
    criterion: dict[str, float]
    reason: str
    widened: bool
    confidence: float
    theta: NDArray[np.float64] = field(repr=False)
    dof: int = field(repr=False)

    @property
    def values(self) -> NDArray[np.float64]:
        """The points' values of the variable."""
        return np.array([p.value for p in self.points])

    @property
    def variable_range(self) -> tuple[float, float]:
        """The span of the measured values."""
        return float(self.points[0].value), float(self.points[-1].value)

    @property
    def damping_range(self) -> tuple[float, float]:
        """The damping ratios the points allow (union of their intervals, within [0, 0.99))."""
        lo = min(p.damping_interval[0] for p in self.points)
        hi = max(p.damping_interval[1] for p in self.points)
        lo = max(lo, 0.0) if math.isfinite(lo) else 0.0
        hi = min(hi, 0.99) if math.isfinite(hi) else 0.3
        return lo, max(hi, lo)

    def _quantile(self, confidence: float, simultaneous: bool) -> float:
        p = self.theta.size
        if self.widened:
            return (math.sqrt(p * stats.f.ppf(confidence, p, self.dof)) if simultaneous
                    else float(stats.t.ppf((1 + confidence) / 2, self.dof)))
        return (math.sqrt(stats.chi2.ppf(confidence, p)) if simultaneous
                else float(stats.norm.ppf((1 + confidence) / 2)))

    def frequency(self, value: ArrayLike) -> NDArray[np.float64]:
        """The model's frequency (Hz) at values of the variable.

        Parameters
        ----------
        value : array_like
            Values of the variable (``"interp"``: inside the measured span).

        Returns
        -------
        numpy.ndarray
            Frequencies, the shape of `value`.
        """
        v = self._check(value)
        return _model(self.form, self.theta, v.ravel(), self.values)[0].reshape(v.shape)

    def band(self, value: ArrayLike, confidence: float | None = None, *,
             simultaneous: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The model's interval at values of the variable.

        Parameters
        ----------
        value : array_like
            Values of the variable.
        confidence : float, optional
            Confidence in (0, 1) (default the result's).
        simultaneous : bool, optional
            Scheffé's band (holds the whole curve at once) instead of a pointwise interval.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Lower and upper frequencies (Hz).
        """
        v = self._check(value)
        c = self.confidence if confidence is None else check.fraction("confidence", confidence)
        f, g = _model(self.form, self.theta, v.ravel(), self.values)
        se = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", g, self.covariance, g), 0.0))
        q = self._quantile(c, simultaneous)
        return (f - q * se).reshape(v.shape), (f + q * se).reshape(v.shape)

    def _check(self, value: ArrayLike) -> NDArray[np.float64]:
        v = check.finite_array("value", value)
        if self.form == "interp":
            lo, hi = self.variable_range
            if np.any((v < lo) | (v > hi)):
                raise check.ParameterError(f"value must lie in [{lo:g}, {hi:g}] for the "
                                           "'interp' form (no extrapolation)")
        if self.form == "mass" and np.any(v < 0):
            raise check.ParameterError("value must be >= 0 (an added mass) for the 'mass' form")
        return v

    def tolerance(self, variable_range: tuple[float, float] | None = None) -> float:
        """Relative half-width of the simultaneous band, its largest over the range.

        Parameters
        ----------
        variable_range : (float, float), optional
            The range (default the measured span).

        Returns
        -------
        float
            ``max |band - f| / f`` (plus, for ``"interp"``, the PCHIP-linear gap).
        """
        lo, hi = self.variable_range if variable_range is None else variable_range
        v = np.linspace(lo, hi, _GRID)
        f = self.frequency(v)
        b_lo, b_hi = self.band(v, simultaneous=True)
        tol = float(np.max(np.maximum(f - b_lo, b_hi - f) / f))
        if self.form == "interp" and len(self.points) >= 3:
            tol += float(np.max(np.abs(interpolate.PchipInterpolator(
                self.values, self.theta)(v) - f) / f))
        return tol

    def schedule(self, vtol: float = 0.05, *, cells: int | None = None, design: str = "zvd",
                 variable_range: tuple[float, float] | None = None,
                 damping_range: tuple[float, float] | None = None,
                 extra_tolerance: float = 0.0, max_duration: float | None = None) -> Any:
        """A shaper table over the variable, each cell held to vtol over the model's band.

        Parameters
        ----------
        vtol : float, optional
            Residual vibration tolerance, in (0, 1).
        cells : int, optional
            Number of cells (1..64); default the fewest (up to 16) that all meet `vtol`.
        design : str, optional
            The cells' design (:func:`inputshaping.schedule`); ``"zvd"``, the type every
            printer firmware runs, by default.
        variable_range : (float, float), optional
            The range of the table (default the measured span).
        damping_range : (float, float), optional
            Damping ratios (default :attr:`damping_range`).
        extra_tolerance : float, optional
            Further relative widening of every cell's box, >= 0.
        max_duration : float, optional
            Longest shaper per cell (s), as :func:`inputshaping.schedule` takes it.

        Returns
        -------
        Schedule
            The table; its ``frequency_tolerance`` is the band's half-width plus
            `extra_tolerance`.
        """
        from inputshaping.schedule import schedule

        rng = self.variable_range if variable_range is None else check.interval(
            "variable_range", variable_range, low=-math.inf)
        extra = check.finite("extra_tolerance", extra_tolerance)
        if extra < 0:
            raise check.ParameterError(f"extra_tolerance must be >= 0, got {extra:g}")
        tol = self.tolerance(rng) + extra
        if not tol < 0.5:
            raise check.ParameterError(
                f"the model's band is {100 * tol:.3g} % wide, beyond the 50 % a table can "
                "cover: measure more or closer points")
        zr = self.damping_range if damping_range is None else damping_range
        kwargs = {"design": design, "frequency_tolerance": tol, "max_duration": max_duration}
        if cells is not None or max_duration is not None:
            return schedule(rng, self.frequency, zr, vtol, cells=cells, **kwargs)
        table = None
        for n in range(1, _MAX_AUTO_CELLS + 1):
            table = schedule(rng, self.frequency, zr, vtol, cells=n, **kwargs)
            if table.meets:
                break
        return table

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready model: form, parameters, points with intervals, criterion, reason.

        Returns
        -------
        dict
            ``{"variable", "form", "parameters", "points": [{"value", "frequency",
            "frequency_interval", "model_frequency", "model_interval"}], "criterion",
            "reason", "widened", "confidence"}``.
        """
        v = self.values
        f = self.frequency(v)
        lo, hi = self.band(v)
        return {"variable": self.variable, "form": self.form, "parameters": self.parameters,
                "points": [{"value": p.value, "frequency": p.frequency,
                            "frequency_interval": list(p.frequency_interval),
                            "model_frequency": float(fi), "model_interval": [float(a), float(b)],
                            "sources": list(p.sources)}
                           for p, fi, a, b in zip(self.points, f, lo, hi, strict=True)],
                "criterion": self.criterion, "reason": self.reason, "widened": self.widened,
                "confidence": self.confidence}

    def plot(self, ax: Any = None, table: Any = None) -> Any:
        """Frequency over the variable: points with intervals, the model's band, the cells.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (a new figure if None).
        table : Schedule, optional
            Draw its cells' boxes.

        Returns
        -------
        matplotlib Axes
            The axes drawn on.
        """
        from inputshaping.printer.figures import variation_plot

        return variation_plot(self, ax=ax, table=table)


def _points(points: Any) -> list[tuple[float, list[Any]]]:
    items = list(points.items()) if isinstance(points, Mapping) else list(points)
    merged: dict[float, list[Any]] = {}
    for item in items:
        try:
            value, data = item
        except (TypeError, ValueError):
            raise check.ParameterError("points must be a mapping or a list of (value, "
                                       "measurement(s)) pairs") from None
        v = check.finite("points value", value)
        if abs(v) > _MAX_VALUE:
            raise check.ParameterError(f"points value must be within ±{_MAX_VALUE:g}, got {v:g}")
        merged.setdefault(v, []).extend(data if isinstance(data, list | tuple) else [data])
    if not 2 <= len(merged) <= _MAX_POINTS:
        raise check.ParameterError(f"points must hold 2..{_MAX_POINTS} distinct values, got "
                                   f"{len(merged)}")
    if any(len(d) > _MAX_REPEATS for d in merged.values()):
        raise check.ParameterError(f"points: at most {_MAX_REPEATS} measurements per value")
    return sorted(merged.items())


def _identify_point(value: float, data: list[Any], options: Mapping[str, Any],
                    run_to_run: bool) -> VariationPoint:
    from inputshaping.identify import Modes, identify, pool

    found = [d if isinstance(d, Modes) else identify(d, **options) for d in data]
    modes = found[0] if len(found) == 1 else pool(found)
    m = modes.main
    se = fit_se(m, run_to_run)
    if not (math.isfinite(se) and se > 0):
        raise check.ParameterError(f"point {value:g}: the mode's frequency has no standard "
                                   "error (pool at least two repeats with one)")
    return VariationPoint(value, m.frequency, se,
                          (float(m.frequency_interval[0]), float(m.frequency_interval[1])),
                          (float(m.damping_interval[0]), float(m.damping_interval[1])),
                          modes.sources)


def _refusal(form: str, variable: str, v: NDArray, f: NDArray, se: NDArray) -> str | None:
    """Why `form` cannot be fitted to these points (None when it can)."""
    p = _PARAMETERS.get(form, v.size)
    if v.size < p:
        return f"form {form!r} has {p} parameters, more than the {v.size} points"
    if form == "mass":
        if not _is_mass(variable):
            return f"form 'mass' needs a mass variable (named '...mass...'), got {variable!r}"
        if np.any(v < 0):
            return "form 'mass' needs added masses >= 0"
        rise = np.diff(f) / np.hypot(se[1:], se[:-1])
        if np.any(rise > 2.0) or f[-1] >= f[0]:
            return ("form 'mass' needs frequencies that fall with the mass; these rise "
                    "(non-monotone mass data)")
    return None


def _fit(form: str, v: NDArray, f: NDArray, se: NDArray) -> tuple[NDArray, NDArray, float]:
    """(theta, J^T W J inverse, chi²) of one form."""
    w = 1.0 / se
    if form == "interp":
        theta = f.copy()
    elif form == "linear":
        a = np.column_stack([np.ones_like(v), v]) * w[:, None]
        theta = np.linalg.lstsq(a, f * w, rcond=None)[0]
    else:
        r2 = (f[-1] / f[0]) ** 2
        big_m = max((r2 * v[-1] - v[0]) / max(1.0 - r2, 1e-9), 1e-3)
        start = np.array([f[0] * math.sqrt((big_m + v[0]) / big_m), math.log(big_m)])
        res = optimize.least_squares(
            lambda th: (_model(form, th, v, v)[0] - f) * w, start,
            jac=lambda th: _model(form, th, v, v)[1] * w[:, None], method="lm")
        theta = res.x
    model, grad = _model(form, theta, v, v)
    jw = grad * w[:, None]
    cov = np.linalg.pinv(jw.T @ jw)
    return theta, cov, float(np.sum(((model - f) * w) ** 2))


def calibrate_variation(points: Any, variable: str = "bed_mass_g", form: str = "auto", *,
                        options: Mapping[str, Any] | None = None,
                        run_to_run: bool = True) -> Variation:
    """Fit the resonance frequency as a function of a variable from measured points.

    Parameters
    ----------
    points : mapping or sequence
        ``{value: measurement(s)}`` or ``[(value, measurement(s)), ...]``: at each value of the
        variable a Klipper resonance CSV (path or :class:`~inputshaping.ResonanceData`), an
        identified :class:`~inputshaping.Modes`, or a list of them (repeats, pooled); 2 to 64
        distinct values.
    variable : str, optional
        The variable's name; ``"bed_mass_g"`` (grams added on the bed) and ``"z_mm"`` are the
        ones the G-code post-processor follows.
    form : {"auto", "mass", "linear", "interp"}
        The frequency model (module docstring); ``"auto"`` picks by AIC.
    options : mapping, optional
        Keyword arguments of :func:`~inputshaping.identify` for every point (``modes``,
        ``frequency_range``, ``axis``, ...).
    run_to_run : bool, optional
        Keep identify's run-to-run repeatability in each point's standard error (default: the
        points are separate measurements); False weighs the spectral noise only
        (:func:`fit_se`; synthetic points have no run-to-run drift).

    Returns
    -------
    Variation
        The model with its covariance, the points, the criterion and the reason of the choice.

    Raises
    ------
    ParameterError
        A bad point or option, or a form the points cannot support (fewer points than
        parameters; non-monotone frequencies, a variable that is not a mass, or a negative
        mass for ``"mass"``).

    Examples
    --------
    >>> import inputshaping as ish
    >>> pts = {m: ish.synthetic_resonances([(30 * (500 / (500 + m)) ** 0.5, 0.05)],
    ...                                    averages=64, seed=i)
    ...        for i, m in enumerate((0, 400, 800))}
    >>> var = ish.calibrate_variation(pts, "bed_mass_g", form="mass", options={"modes": 1})
    >>> var.form, round(float(var.frequency(400)), 0)
    ('mass', 22.0)
    """
    if not isinstance(variable, str) or not variable.strip():
        raise check.ParameterError(f"variable must be a non-empty name, got {variable!r}")
    form = check.choice("form", form, ("auto", *FORMS))
    opts = dict(options or {})
    pts = [_identify_point(v, data, opts, bool(run_to_run)) for v, data in _points(points)]
    v = np.array([p.value for p in pts])
    f = np.array([p.frequency for p in pts])
    se = np.array([p.frequency_se for p in pts])
    candidates = FORMS if form == "auto" else (form,)
    refusals = {c: _refusal(c, variable, v, f, se) for c in candidates}
    usable = [c for c in candidates if refusals[c] is None]
    if not usable:
        raise check.ParameterError(refusals[candidates[0]] if form != "auto" else
                                   "; ".join(r for r in refusals.values() if r))
    fits = {c: _fit(c, v, f, se) for c in usable}
    criterion = {c: chi2 + 2 * th.size for c, (th, _, chi2) in fits.items()}
    best = min(usable, key=lambda c: criterion[c])
    theta, cov, chi2 = fits[best]
    dof = v.size - theta.size
    widened = dof > 0 and chi2 > stats.chi2.ppf(0.95, dof)
    if widened:
        cov = cov * chi2 / dof
    if form == "auto":
        ranked = ", ".join(f"{c} {criterion[c]:.1f}" for c in sorted(usable,
                                                                       key=criterion.get))
        skipped = "".join(f"; {c} not tried: {r}" for c, r in refusals.items() if r)
        reason = f"lowest AIC (chi² + 2 p) of {ranked}{skipped}"
    else:
        reason = f"asked for (AIC {criterion[best]:.1f})"
    if widened:
        reason += (f"; the points scatter beyond their errors (chi² {chi2:.1f} on {dof} dof): "
                   f"covariance scaled x{chi2 / dof:.2f}")
    if best == "mass":
        params = {"f0": float(theta[0]), "moving_mass": float(math.exp(theta[1]))}
    elif best == "linear":
        params = {"intercept": float(theta[0]), "slope": float(theta[1])}
    else:
        params = {f"f@{p.value:g}": float(t) for p, t in zip(pts, theta, strict=True)}
    confidence = float(opts.get("confidence", 0.95))
    return Variation(variable=variable, form=best, parameters=params, covariance=cov,
                     points=tuple(pts), criterion=criterion, reason=reason, widened=widened,
                     confidence=confidence, theta=theta, dof=dof)
