"""Vibration modes with their uncertainty, identified from measurements.

Two methods, chosen by the data:

- **spectrum** (Klipper resonance CSV, raw accelerometer CSV, a :class:`WelchPSD`): damped
  second-order peaks plus a noise floor fitted to the log PSD (the model is stated in
  ``inputshaping._peaks``: the acceleration response of a base-excited structure to a power-law
  excitation, seen through the Welch window). The number of peaks is chosen by the Bayesian
  information criterion (a peak must at least double the PSD somewhere). Uncertainty: with raw data,
  a bootstrap over the Welch segments, resampled within blocks of 4 consecutive segments (a swept
  test excites one frequency at a time, so resampling over the whole record would move
  excitation between frequencies); with only a PSD file, the fit covariance ``s² (J^T J)^-1``
  inflated by the window's equivalent noise bandwidth in bins (neighbouring bins are correlated).
  Cross-check: the half-power width at max/2.
- **timeseries** (a free decay): damped sinusoids, started by the matrix pencil, fitted by least
  squares with their covariance; the log decrement is the cross-check.

Several inputs are repeats of one axis: each is identified, then pooled (inverse-variance
weights); when they disagree more than their intervals allow (chi-squared test at 5 %), the
pooled standard errors are widened by the Birge ratio and the result says so.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from inputshaping import _decay, _peaks
from inputshaping import _validation as check
from inputshaping._validation import ParameterError
from inputshaping.measurements import (
    RESONANCE_HEADER,
    AccelerometerData,
    ResonanceData,
    TimeSeries,
    WelchPSD,
    read_accelerometer,
    read_resonances,
    read_timeseries,
)
from inputshaping.robust import Box

QUALITIES = ("clean peak", "overlapping peaks", "damping not resolved")
STRATUM = 4
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class Mode:
    """One identified vibration mode.

    Attributes
    ----------
    frequency : float
        Natural frequency in Hz.
    damping : float
        Damping ratio; nan when the data cannot resolve it (then `damping_interval` is the bound).
    frequency_se, damping_se : float
        Standard errors (Hz, ratio).
    frequency_interval, damping_interval : (float, float)
        Intervals at the confidence of the identification (95 % by default);
        ``(0, bound)`` for an unresolved damping.
    amplitude : float
        Spectrum: the peak's gain ``b`` (1 for a single base-excited mode); time series: the
        initial amplitude of the decay, in the signal's units.
    residual : float
        Rms residual of the whole fit (log PSD, or the signal's units).
    method : str
        ``"spectrum"``, ``"timeseries"`` or ``"pooled"``.
    quality : str
        One of ``"clean peak"``, ``"overlapping peaks"``, ``"damping not resolved"``.
    cross_check : float
        Damping by an independent method: the half-power width at max/2 (spectrum) or the log
        decrement (time series); nan where it cannot be taken (overlapping peaks).
    samples : ndarray or None
        Bootstrap draws of (frequency, damping), shape ``(B, 2)``, when the intervals come from
        a bootstrap (used to give boxes at other confidences); None otherwise.
    """

    frequency: float
    damping: float
    frequency_se: float
    damping_se: float
    frequency_interval: tuple[float, float]
    damping_interval: tuple[float, float]
    amplitude: float
    residual: float
    method: str
    quality: str
    cross_check: float
    samples: NDArray[np.float64] | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able fields (nan becomes None).

        Returns
        -------
        dict
            frequency, damping, their standard errors and intervals, amplitude, residual,
            method, quality, cross_check.
        """

        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        return {"frequency": num(self.frequency), "damping": num(self.damping),
                "frequency_se": num(self.frequency_se), "damping_se": num(self.damping_se),
                "frequency_interval": [num(v) for v in self.frequency_interval],
                "damping_interval": [num(v) for v in self.damping_interval],
                "amplitude": num(self.amplitude), "residual": num(self.residual),
                "method": self.method, "quality": self.quality,
                "cross_check": num(self.cross_check)}


@dataclass(frozen=True)
class Modes:
    """The modes identified from one measurement or pooled from repeats.

    Attributes
    ----------
    modes : tuple of Mode
        Sorted by frequency.
    method : str
        ``"spectrum"``, ``"timeseries"`` or ``"pooled"``.
    uncertainty : str
        How the standard errors and intervals were obtained, in words.
    confidence : float
        Confidence of the intervals.
    criterion : dict
        Number of modes -> information criterion (BIC) of each order tried.
    x, y, fitted : ndarray
        What was fitted, for plots: frequency (Hz), PSD and model PSD (spectrum), or time (s),
        signal and model (time series); empty for pooled results.
    sources : tuple of str
        The files (or ``"<array>"``) identified.
    repeats : tuple of Modes
        Per-file results behind a pooled one (empty otherwise).
    widened : bool
        Whether pooled intervals were widened because the repeats disagree.
    note : str
        Run-to-run spread and any widening, in words (empty when not pooled).
    """

    modes: tuple[Mode, ...]
    method: str
    uncertainty: str
    confidence: float
    criterion: dict[int, float]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    fitted: NDArray[np.float64]
    sources: tuple[str, ...]
    repeats: tuple[Modes, ...] = ()
    widened: bool = False
    note: str = ""

    @property
    def main(self) -> Mode:
        """The dominant mode: the highest spectral peak (gain / damping) or largest decay."""
        def size(m: Mode) -> float:
            if self.method == "timeseries":
                return abs(m.amplitude)
            z = m.damping if math.isfinite(m.damping) else m.damping_interval[1]
            return abs(m.amplitude) / max(z, 1e-6)

        return max(self.modes, key=size)

    def box(self, confidence: float = 0.95) -> list[Box]:
        """Frequency x damping boxes, one per mode, for :func:`~inputshaping.robust`.

        Parameters
        ----------
        confidence : float
            Confidence of each box's ranges, in (0, 1).

        Returns
        -------
        list of Box
            The intervals as ranges (an unresolved damping spans 0 to its bound).
        """
        c = check.fraction("confidence", confidence)
        return [Box((max(lo, 0.0), hi), (max(zl, 0.0), min(zh, 0.99)))
                for (lo, hi), (zl, zh) in (_intervals(m, c, self.confidence) for m in self.modes)]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary: the modes and the box of the CLI's ``identify --json``.

        Returns
        -------
        dict
            ``{"modes": [...], "box": {"frequency": [lo, hi], "damping": [lo, hi]}, "method",
            "uncertainty", "widened", "note", "sources"}``; the box spans all modes.
        """
        boxes = self.box(self.confidence)
        box = {"frequency": [min(b.frequency_range[0] for b in boxes),
                             max(b.frequency_range[1] for b in boxes)],
               "damping": [min(b.damping_range[0] for b in boxes),
                           max(b.damping_range[1] for b in boxes)]} if boxes else None
        return {"modes": [m.to_dict() for m in self.modes], "box": box, "method": self.method,
                "uncertainty": self.uncertainty, "widened": self.widened, "note": self.note,
                "sources": list(self.sources)}

    def plot(self, ax: Any = None) -> Any:
        """Plot the data with the fitted model and each mode's interval.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (a new figure if None).

        Returns
        -------
        matplotlib Axes
            The axes drawn on.
        """
        from inputshaping.plot_measurements import modes_plot

        return modes_plot(self, ax=ax)


def _intervals(m: Mode, confidence: float, native: float
               ) -> tuple[tuple[float, float], tuple[float, float]]:
    if m.samples is not None and confidence != native:
        q = 100 * np.array([(1 - confidence) / 2, (1 + confidence) / 2])
        f_lo, f_hi = np.percentile(m.samples[:, 0], q)
        z_lo, z_hi = np.percentile(m.samples[:, 1], q)
    elif confidence != native:
        k = stats.norm.ppf((1 + confidence) / 2) / stats.norm.ppf((1 + native) / 2)
        f_lo = m.frequency - k * (m.frequency - m.frequency_interval[0])
        f_hi = m.frequency + k * (m.frequency_interval[1] - m.frequency)
        z_lo = m.damping - k * (m.damping - m.damping_interval[0])
        z_hi = m.damping + k * (m.damping_interval[1] - m.damping)
    else:
        (f_lo, f_hi), (z_lo, z_hi) = m.frequency_interval, m.damping_interval
    if m.quality == "damping not resolved":
        z_lo, z_hi = 0.0, m.damping_interval[1]
    return (float(f_lo), float(f_hi)), (float(z_lo), float(z_hi))


def _load(item: Any) -> Any:
    if isinstance(item, ResonanceData | AccelerometerData | WelchPSD | TimeSeries):
        return item
    if not isinstance(item, str | os.PathLike):
        raise ParameterError(f"data must be a path, a list of paths or a measurement, got "
                             f"{type(item).__name__}")
    p = Path(item)
    if p.suffix.lower() == ".npy":
        return read_timeseries(p)
    try:
        with p.open("rb") as fh:
            head = fh.readline(4096).decode("utf-8", "replace").strip()
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read ({exc.strerror})") from None
    if head.startswith(",".join(RESONANCE_HEADER)):
        return read_resonances(p)
    if head.startswith("#time,accel"):
        return read_accelerometer(p)
    return read_timeseries(p)


def identify(data: Any, *, modes: int | None = None, max_modes: int = 3, axis: str = "all",
             band: tuple[float, float] = (10.0, 130.0), confidence: float = 0.95,
             bootstrap: int = 200, seed: int = 0, signal: int = 0) -> Modes:
    """Identify vibration modes with standard errors and intervals.

    Parameters
    ----------
    data : path, measurement, or list of them
        A Klipper resonance CSV, a Klipper raw accelerometer CSV, a time-series CSV or .npy (free
        decay), or what :mod:`inputshaping.measurements` returns for them; a list is a set of
        repeats of one axis, identified one by one and pooled.
    modes : int, optional
        Number of modes to fit (1..6); None chooses 1..`max_modes` by BIC.
    max_modes : int
        Largest number of modes tried when `modes` is None (1..6).
    axis : {"all", "x", "y", "z"}
        Which PSD of a Klipper measurement to fit ("all": the sum, what Klipper fits).
    band : (float, float)
        Frequency band of the spectrum fit in Hz (default: inside Klipper's 5-135 Hz sweep).
    confidence : float
        Confidence of the intervals, in (0, 1).
    bootstrap : int
        Bootstrap resamples for raw accelerometer data (20..5000).
    seed : int
        Seed of the bootstrap.
    signal : int
        Column of a time series to fit (0 = the first signal).

    Returns
    -------
    Modes
        The modes, how their uncertainty was obtained, the fitted curves.

    Raises
    ------
    ParameterError
        For a bad file (see the readers) or option, or data with no mode in the band.

    Examples
    --------
    >>> import numpy as np, inputshaping as ish
    >>> from inputshaping.measurements import TimeSeries
    >>> t = np.arange(2000) / 500.0
    >>> y = np.exp(-0.05 * 2 * np.pi * 3 * t) * np.cos(2 * np.pi * 3 * np.sqrt(1 - 0.05**2) * t)
    >>> m = ish.identify(TimeSeries(None, t, y[:, None], ("angle",), 500.0)).modes[0]
    >>> round(m.frequency, 3), round(m.damping, 4)
    (3.0, 0.05)
    """
    if modes is not None:
        modes = check.integer("modes", modes, 1, 6)
    max_modes = check.integer("max_modes", max_modes, 1, 6)
    axis = check.choice("axis", axis, ("all", "x", "y", "z"))
    band = check.interval("band", band)
    confidence = check.fraction("confidence", confidence)
    bootstrap = check.integer("bootstrap", bootstrap, 20, 5000)
    seed = check.integer("seed", seed, 0)
    signal = check.integer("signal", signal, 0)
    items = list(data) if isinstance(data, list | tuple) else [data]
    if not items:
        raise ParameterError("data must name at least one measurement")
    orders = [modes] if modes is not None else list(range(1, max_modes + 1))
    results = []
    for item in items:
        m = _load(item)
        if isinstance(m, TimeSeries):
            results.append(_identify_decay(m, orders, confidence, signal))
        else:
            results.append(_identify_spectrum(m, orders, axis, band, confidence=confidence,
                                              bootstrap=bootstrap, seed=seed))
    return results[0] if len(results) == 1 else pool(results)


def _quality(f: NDArray, z: NDArray, resolved: NDArray) -> list[str]:
    out = []
    for k in range(f.size):
        if not resolved[k]:
            out.append("damping not resolved")
            continue
        near = [j for j in range(f.size) if j != k
                and abs(f[j] - f[k]) < z[j] * f[j] + z[k] * f[k]]
        out.append("overlapping peaks" if near else "clean peak")
    return out


def _identify_spectrum(m: Any, orders: list[int], axis: str, band: tuple[float, float], *,
                       confidence: float, bootstrap: int, seed: int) -> Modes:
    segments = None
    if isinstance(m, AccelerometerData):
        m = m.welch()
    if isinstance(m, WelchPSD):
        f = m.frequency
        per = m.segments.sum(axis=1) if axis == "all" else m.segments[:, _AXES[axis]]
        psd = per.mean(axis=0)
        segments, nperseg, source = per, m.nperseg, "<array>"
    else:
        f = m.frequency
        psd = {"all": m.psd_xyz, "x": m.psd_x, "y": m.psd_y, "z": m.psd_z}[axis]
        nperseg, source = 1024, str(m.path)
    sel = (f >= band[0]) & (f <= band[1]) & (psd > 0)
    if np.count_nonzero(sel) < 12:
        raise ParameterError(f"{source}: fewer than 12 positive PSD bins in band {band} Hz")
    fb, logp = f[sel], np.log(psd[sel])
    df = float(np.median(np.diff(f)))
    smear = _peaks.kernel(df, nperseg)
    fits = _peaks.fit_orders(fb, logp, max(orders), band, smear=smear, prune=len(orders) > 1)
    fits = [(th, bic) for th, bic in fits if (th.size - _peaks.N_GLOBAL) // 3 in orders]
    if not fits:
        raise ParameterError(f"{source}: no mode could be fitted in band {band} Hz")
    criterion = {(th.size - _peaks.N_GLOBAL) // 3: float(bic) for th, bic in fits}
    theta = min(fits, key=lambda tb: tb[1])[0]
    n = (theta.size - _peaks.N_GLOBAL) // 3
    resid = _peaks.log_model(theta, fb, smear) - logp
    rms = float(np.sqrt(np.mean(resid**2)))
    alpha = (1 - confidence) / 2
    samples = None
    if segments is not None:
        rng = np.random.default_rng(seed)
        k = segments.shape[0] // STRATUM * STRATUM
        starts = np.arange(0, k, STRATUM)
        idx = (starts[None, :, None] + rng.integers(0, STRATUM, (bootstrap, starts.size,
                                                                 STRATUM))).reshape(bootstrap, -1)
        boot = np.log(np.maximum(segments[:, sel][idx].mean(axis=1), 1e-300))
        th_b = _peaks.refit_batch(theta, fb, boot, band, smear=smear)
        samples = np.exp(th_b[:, _peaks.N_GLOBAL:].reshape(bootstrap, n, 3)[..., :2])
        uncertainty = (f"bootstrap over {segments.shape[0]} Welch segments ({bootstrap} "
                       f"resamples within blocks of {STRATUM} consecutive segments)")
        se_log = np.log(samples).std(axis=0, ddof=1)
        lo_q, hi_q = np.percentile(samples, [100 * alpha, 100 * (1 - alpha)], axis=0)
    else:
        J = _peaks.jacobian(theta, fb, smear)
        w = np.kaiser(nperseg, 6.0)
        enbw = nperseg * np.sum(w**2) / np.sum(w) ** 2
        s2 = float(resid @ resid) / max(resid.size - theta.size, 1) * enbw
        cov = s2 * np.linalg.pinv(J.T @ J)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))[_peaks.N_GLOBAL:].reshape(n, 3)[:, :2]
        se_log = se
        zq = stats.norm.ppf(1 - alpha)
        est = theta[_peaks.N_GLOBAL:].reshape(n, 3)[:, :2]
        lo_q, hi_q = np.exp(est - zq * se), np.exp(est + zq * se)
        uncertainty = (f"fit covariance of the log-PSD residuals (no raw data: no bootstrap), "
                       f"inflated by the window's noise bandwidth ({enbw:.2f} bins)")
    pars = theta[_peaks.N_GLOBAL:].reshape(n, 3)
    fk, zk, bk = np.exp(pars[:, 0]), np.exp(pars[:, 1]), pars[:, 2]
    resolved = 2 * zk * fk >= df
    quality = _quality(fk, zk, resolved)
    out = []
    for k in range(n):
        hp = _peaks.half_power_damping(f, psd, fk[k]) if quality[k] == "clean peak" else np.nan
        z_int = (float(lo_q[k, 1]), float(hi_q[k, 1]))
        damping = float(zk[k])
        if not resolved[k]:
            z_int, damping = (0.0, max(z_int[1], df / fk[k])), float("nan")
        out.append(Mode(frequency=float(fk[k]), damping=damping,
                        frequency_se=float(fk[k] * se_log[k, 0]),
                        damping_se=float(zk[k] * se_log[k, 1]),
                        frequency_interval=(float(lo_q[k, 0]), float(hi_q[k, 0])),
                        damping_interval=z_int, amplitude=float(bk[k]), residual=rms,
                        method="spectrum", quality=quality[k], cross_check=float(hp),
                        samples=None if samples is None else samples[:, k]))
    return Modes(modes=tuple(out), method="spectrum", uncertainty=uncertainty,
                 confidence=confidence, criterion=criterion, x=fb, y=np.exp(logp),
                 fitted=np.exp(_peaks.log_model(theta, fb, smear)), sources=(source,))


def _identify_decay(ts: TimeSeries, orders: list[int], confidence: float, signal: int
                    ) -> Modes:
    source = str(ts.path) if ts.path is not None else "<array>"
    if signal >= ts.signals.shape[1]:
        raise ParameterError(f"signal must be in 0..{ts.signals.shape[1] - 1}, got {signal}")
    t = ts.time - ts.time[0]
    y = ts.signals[:, signal]
    fits, criterion = [], {}
    basis = _decay.pencil_basis(y - y.mean())
    for n in orders:
        if 4 * n + 1 >= y.size // 2:
            break
        try:
            theta, cov, rms = _decay.fit(t, y, ts.fs, n, basis)
        except (ValueError, np.linalg.LinAlgError):
            continue
        bic = y.size * np.log(rms**2) + theta.size * np.log(y.size)
        criterion[n] = float(bic)
        fits.append((bic, theta, cov, rms))
    if not fits:
        raise ParameterError(f"{source}: no damped oscillation found in signal {signal}")
    _, theta, cov, rms = min(fits, key=lambda x: x[0])
    n = (theta.size - 1) // 4
    zq = stats.t.ppf((1 + confidence) / 2, max(y.size - theta.size, 1))
    pars = theta[1:].reshape(n, 4)
    se = np.sqrt(np.maximum(np.diag(cov), 0))[1:].reshape(n, 4)
    fk, zk = pars[:, 0], pars[:, 1]
    amp = np.hypot(pars[:, 2], pars[:, 3])
    # a decay that loses under 20 % of its amplitude over the record does not fix the damping
    resolved = np.exp(-zk * 2 * np.pi * fk * t[-1]) < 0.8
    quality = _quality(fk, zk, resolved)
    dominant = int(np.argmax(amp))
    out = []
    for k in range(n):
        z_int = (float(zk[k] - zq * se[k, 1]), float(zk[k] + zq * se[k, 1]))
        damping = float(zk[k])
        if not resolved[k]:
            z_int, damping = (0.0, max(z_int[1], 0.2 / (2 * np.pi * fk[k] * t[-1]))), np.nan
        single = k == dominant and n == 1
        ld = _decay.log_decrement(t, y, fk[k], rms, theta[0]) if single else np.nan
        out.append(Mode(frequency=float(fk[k]), damping=damping, frequency_se=float(se[k, 0]),
                        damping_se=float(se[k, 1]),
                        frequency_interval=(float(fk[k] - zq * se[k, 0]),
                                            float(fk[k] + zq * se[k, 0])),
                        damping_interval=z_int, amplitude=float(amp[k]), residual=rms,
                        method="timeseries", quality=quality[k], cross_check=float(ld)))
    order = np.argsort(fk)
    return Modes(modes=tuple(out[i] for i in order), method="timeseries",
                 uncertainty="least-squares covariance s² (J^T J)^-1 of the damped-sinusoid fit "
                             "(white noise assumed), t intervals",
                 confidence=confidence, criterion=criterion, x=t, y=y,
                 fitted=_decay.model(theta, t), sources=(source,))


def pool(results: list[Modes]) -> Modes:
    """Pool repeats of one axis into one estimate per mode, with the run-to-run spread.

    Parameters
    ----------
    results : list of Modes
        Identifications of repeated measurements; modes are matched to the first result's by
        nearest frequency, as many as the result with the fewest modes has.

    Returns
    -------
    Modes
        Inverse-variance weighted means; when the repeats disagree beyond their standard errors
        (chi-squared test at 5 %), standard errors multiplied by the Birge ratio
        ``sqrt(chi² / (n - 1))`` and ``widened`` set. ``note`` gives the spread.
    """
    if len(results) < 2:
        raise ParameterError("pool needs at least two results")
    confidence = results[0].confidence
    n_modes = min(len(r.modes) for r in results)
    main = results[0].main
    others = sorted((m for m in results[0].modes if m is not main), key=lambda m: -abs(m.amplitude))
    ref = [main, *others[:n_modes - 1]]
    pooled, notes, widened = [], [], False
    nrep = len(results)
    for mode in sorted(ref, key=lambda m: m.frequency):
        match = [min(r.modes, key=lambda m, f0=mode.frequency: abs(m.frequency - f0))
                 for r in results]
        vals = {}
        for name in ("frequency", "damping"):
            x = np.array([getattr(m, name) for m in match])
            se = np.array([getattr(m, name + "_se") for m in match])
            ok = np.isfinite(x) & (se > 0)
            if ok.sum() < 2:
                vals[name] = (float("nan"), float("nan"), (0.0, float("nan")), float("nan"))
                continue
            x, se = x[ok], se[ok]
            w = 1 / se**2
            mean = float(np.sum(w * x) / np.sum(w))
            sem = float(np.sqrt(1 / np.sum(w)))
            chi2 = float(np.sum(w * (x - mean) ** 2))
            dof = x.size - 1
            q = stats.norm.ppf((1 + confidence) / 2)
            if chi2 > stats.chi2.ppf(0.95, dof):
                sem *= math.sqrt(chi2 / dof)
                q = stats.t.ppf((1 + confidence) / 2, dof)
                widened = True
                notes.append(f"{name} near {mode.frequency:.1f} Hz: repeats disagree "
                             f"(chi2 {chi2:.1f} on {dof} dof), standard error widened "
                             f"x{math.sqrt(chi2 / dof):.2f}")
            spread = float(np.std(x, ddof=1))
            # a damping ratio and a frequency are positive: the interval stops at 0
            vals[name] = (mean, sem, (max(mean - q * sem, 0.0), mean + q * sem), spread)
        notes.append(f"mode near {mode.frequency:.1f} Hz: run-to-run sd {vals['frequency'][3]:.3g}"
                     f" Hz in frequency, {vals['damping'][3]:.3g} in damping over {nrep} files")
        qual = ("damping not resolved" if not math.isfinite(vals["damping"][0])
                else "overlapping peaks" if any(m.quality == "overlapping peaks" for m in match)
                else "clean peak")
        pooled.append(Mode(frequency=vals["frequency"][0], damping=vals["damping"][0],
                           frequency_se=vals["frequency"][1], damping_se=vals["damping"][1],
                           frequency_interval=vals["frequency"][2],
                           damping_interval=vals["damping"][2],
                           amplitude=float(np.mean([m.amplitude for m in match])),
                           residual=float(np.mean([m.residual for m in match])),
                           method="pooled", quality=qual,
                           cross_check=float(np.nanmean([m.cross_check for m in match]))
                           if any(np.isfinite(m.cross_check) for m in match) else float("nan")))
    empty = np.empty(0)
    return Modes(modes=tuple(pooled), method="pooled",
                 uncertainty=f"inverse-variance pooling of {nrep} repeats "
                             f"({results[0].uncertainty} each)", confidence=confidence,
                 criterion={}, x=empty, y=empty,
                 fitted=empty, sources=tuple(s for r in results for s in r.sources),
                 repeats=tuple(results), widened=widened, note="; ".join(notes))
