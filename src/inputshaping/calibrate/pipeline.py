"""Calibrate a shaper on measured spectra: candidates rated by Klipper's metrics, one choice.

:func:`calibrate` reads one or several measurements of one axis (Klipper resonance CSVs, raw
accelerometer CSVs, or frequency and PSD arrays), identifies their modes
(:func:`inputshaping.identify`, repeats pooled), builds the candidates, rates each by Klipper's
own formulas (:mod:`.klipper`) on the worst of the measurements and picks one for the target
firmware. A shaper that is better only on the measurement it was fitted to is worse on the
printer's next one, so every candidate is also rated on drift.

Drift
    ``shift_tolerance`` of a candidate: the largest ``s`` such that its remaining vibration
    stays within the allowance (Klipper's pick's remaining vibration + 0.1 percentage point)
    on every copy of the spectra stretched in frequency by a factor in ``[1 - s, 1 + s]``
    (the resonance moved by up to ``s``), over the test dampings; searched up to 20 % on
    0.25 % steps. The expected drift ``shift`` is the identified main mode's frequency
    interval (half width, relative) floored by :data:`REPEATABILITY`, the run-to-run spread
    measured on the shared repeats; ``drift_vibration`` is the worst remaining vibration over
    ``[1 - shift, 1 + shift]``.

Candidates
    Klipper's types fitted by Klipper's rule (revision ``klipper_rule``) at damping 0.1
    (``klipper:mzv`` ...), the same fitted at the identified damping (``klipper:mzv@z``), our
    exact designs at the identified main mode (MZV, EI and CV with one and two humps), the
    shortest robust shaper for the identified box (:func:`inputshaping.robust`, vtol 5 %),
    ``LP``: the least-smoothing linear program on this spectrum alone (:mod:`.spectral`), and
    ``LP-drift``: the least-smoothing program, started from Klipper's pick, that is at least
    as clean as Klipper's pick (+ the slack) on every copy of the spectra stretched by a
    factor in ``[1 - s, 1 + s]``, and within the allowance wherever Klipper's pick is (so
    its ``shift_tolerance`` is Klipper's pick's or more), with ``s`` the largest of ``shift``,
    Klipper's pick's own ``shift_tolerance`` and :data:`DRIFT` (at most 15 %): where the
    resonance may move, it vibrates no more than Klipper's pick would.

Policy (``firmware=``)
    The reference is Klipper's own pick (its rule replayed, or ``reference=`` when the user
    has Klipper's printed choice). The next measurement is predicted by stretching the spectra:
    ``drift_excess`` is how much more than Klipper's pick a candidate vibrates on any copy
    stretched by up to ``drift`` (:data:`DRIFT`, or ``shift`` or Klipper's pick's
    ``shift_tolerance`` when larger; at most 15 %). Among the candidates the firmware accepts
    whose remaining vibration is at most the allowance, whose ``shift_tolerance`` is at least
    the reference's and whose ``drift_excess`` is at most 0.1 pp: ``"klipper"`` takes the least
    Klipper score, every other target the largest max_accel. The reference itself qualifies
    when the firmware accepts it, so the recommendation is never worse than Klipper's pick on
    remaining vibration, drift and max_accel at once. ``aggressive=True`` drops both drift
    conditions: the shaper is then fitted
    to these measurements only (``fastest`` is that choice in every calibration). When no
    accepted candidate is clean enough (Marlin's ZV only), the cleanest is recommended and the
    note says so.

Firmware
    ``"klipper"``: its named types with any frequency and damping_ratio; ``"rrf"``: custom
    shapers of 2 to 5 non-negative impulses (M593 P"custom"), which include its named types;
    ``"marlin"``: ZV (M593 F D); ``"kalico"``: Klipper's types, smoothers and custom shapers of
    at most 5 pulses; ``"prusa"``: Klipper's types (M593 T); ``"c"`` and ``"any"``: every
    shaper (the C library takes any). With ``firmware="kalico" | "rrf" | "marlin" | "prusa"``
    the shapers that firmware runs are candidates too (:mod:`.firmwares`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.calibrate import firmwares, klipper
from inputshaping.calibrate.spectral import spectrum_shaper
from inputshaping.shaper import Shaper

__all__ = ["REPEATABILITY", "Calibration", "Rated", "calibrate", "choose", "fallback_box",
           "shift_tolerance"]

FIRMWARE = firmwares.FIRMWARES
# the policy's tolerance on remaining vibration above Klipper's pick (0.1 percentage point)
VIBRATION_SLACK = 0.001
#: Run-to-run repeatability of a resonance frequency (relative), the floor of the expected drift.
#: Measured on the shared Voron repeats (``reproduce calibrate``, "repeatability"): over the 38
#: repeats of sessions of one axis (files < 1 h apart), |f / session median - 1| of Klipper's
#: fitted MZV frequency has median 0.6 %, 75th percentile 3.0 %, 90th 8.6 % (the multi-peaked
#: December 2021 sessions; without them 0.4 / 0.9 / 3.4 %). 1.5 %: above the typical spread
#: and the clean sessions' 75th percentile; the identified interval widens it where the data
#: say so.
REPEATABILITY = 0.015
#: The drift (relative) over which the recommendation must vibrate no more than Klipper's pick,
#: and LP-drift's design drift floor. Measured on the shared files: between two measurements of
#: one axis, Klipper's fitted MZV frequency moves by 6 % at the median and 11 % at the 75th
#: percentile days apart (median 6 %, p75 10 % within a session, December 2021 included).
#: Of the drifts 0, 3, 6 and 10 % only 10 % kept LP-drift within Klipper's pick's + 0.1 pp on
#: every cross-validated column (``reproduce calibrate``); leaving each session out in turn,
#: the other sessions chose 10 % in 6 of 18 folds and no drift design at all in 12.
DRIFT = 0.10
_SHIFT_MAX = 0.2
_SHIFT_STEP = 0.0025
# the largest drift LP-drift is designed for
_SHIFT_LP = 0.15
_VTOL = 0.05


@dataclass(frozen=True, eq=False)
class Rated:
    """One candidate with Klipper's metrics and ours.

    Attributes
    ----------
    name : str
        ``klipper:<type>`` (damping 0.1), ``klipper:<type>@z`` (identified damping), ``MZV``,
        ``EI``, ``EI2``, ``CV``, ``CV2``, ``ROBUST``, ``LP``, ``LP-drift``.
    shaper : Shaper
        The shaper.
    vibration : float
        Klipper's remaining vibration (fraction, worst over the test dampings and the
        measurements).
    smoothing : float
        Klipper's smoothing at 5000 mm/s² and scv 5 (mm).
    max_accel : float
        Klipper's suggested max_accel (mm/s², smoothing 0.12 mm).
    score : float
        Klipper's score (lower is better).
    duration : float
        Shaper duration (s).
    n_impulses : int
        Number of impulses.
    firmware : tuple of str
        The targets that accept it.
    band_width : float
        Width of the band around the main mode where V <= 5 % (eq. 1, fixed damping), relative
        to the main frequency.
    box_worst : float
        Worst V (eq. 1) over the identified box(es) of the modes (nan without a box).
    klipper : dict or None
        ``shaper_type``, ``frequency``, ``damping`` when Klipper can run it.
    shift_tolerance : float
        Largest relative drift of the spectra it holds the allowance over (module docstring).
    drift_vibration : float
        Worst remaining vibration (fraction) over the expected drift ``Calibration.shift``.
    per_measurement : tuple of float
        Remaining vibration (fraction) on each measurement, in the order of
        ``Calibration.sources``.
    drift_excess : float
        Largest excess of its remaining vibration over Klipper's pick's (fraction) on the
        spectra stretched by a factor in ``[1 - d, 1 + d]``, ``d = Calibration.drift``: the
        policy's prediction of the next measurement (module docstring).
    """

    name: str
    shaper: Shaper
    vibration: float
    smoothing: float
    max_accel: float
    score: float
    duration: float
    n_impulses: int
    firmware: tuple[str, ...]
    band_width: float
    box_worst: float
    klipper: dict[str, Any] | None = None
    shift_tolerance: float = math.nan
    drift_vibration: float = math.nan
    per_measurement: tuple[float, ...] = ()
    drift_excess: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """The candidate in the CLI's JSON (the shaper in the shaper JSON schema)."""
        from inputshaping import schema

        return {"name": self.name, "shaper": schema.to_dict(self.shaper),
                "vibration": self.vibration, "smoothing": self.smoothing,
                "max_accel": self.max_accel, "duration": self.duration,
                "score": self.score, "n_impulses": self.n_impulses,
                "firmware": list(self.firmware), "band_width": self.band_width,
                "box_worst": self.box_worst, "klipper": self.klipper,
                "shift_tolerance": self.shift_tolerance,
                "drift_vibration": self.drift_vibration, "drift_excess": self.drift_excess}


@dataclass(frozen=True, eq=False)
class Calibration:
    """Candidates for measured spectra, Klipper's pick and the recommendation.

    Attributes
    ----------
    recommended : Rated
        The choice of the policy for `firmware` (module docstring).
    candidates : tuple of Rated
        Every candidate, by decreasing max_accel.
    reference : Rated
        Klipper's pick, rated the same way.
    firmware : str
        The target.
    frequency, psd : ndarray
        The first measurement's spectrum (Hz; Klipper-normalized PSD, bins up to 200 Hz).
    modes : Modes or None
        The identified modes (None if identification failed; see `note`).
    boxes : tuple
        The frequency x damping boxes used (robust and box_worst).
    axis : str
        ``"x"``, ``"y"`` or ``"z"`` for the firmware snippets.
    source : str
        What was read (the first file).
    note : str
        How the recommendation compares with Klipper's pick, and any fallback, in words.
    fastest : Rated or None
        The largest max_accel within the allowance on these measurements, drift ignored
        (what ``aggressive=True`` recommends).
    sources : tuple of str
        Every measurement read.
    spectra : tuple of (ndarray, ndarray)
        Every measurement's spectrum.
    shift : float
        Expected drift of the resonance (relative, module docstring).
    klipper_rule : str
        The revision of Klipper's rule replayed for the reference.
    aggressive : bool
        Whether the drift condition was dropped.
    drift : float
        The drift (relative) the recommendation is held to Klipper's pick over
        (``drift_excess``; module docstring).
    """

    recommended: Rated
    candidates: tuple[Rated, ...]
    reference: Rated
    firmware: str
    frequency: NDArray[np.float64]
    psd: NDArray[np.float64]
    modes: Any
    boxes: tuple[Any, ...]
    axis: str
    source: str
    note: str = field(default="")
    fastest: Rated | None = None
    sources: tuple[str, ...] = ()
    spectra: tuple[Any, ...] = ()
    shift: float = REPEATABILITY
    klipper_rule: str = "2025"
    aggressive: bool = False
    drift: float = DRIFT

    @property
    def allowance(self) -> float:
        """Remaining vibration allowed: Klipper's pick's + 0.1 percentage point (fraction)."""
        return self.reference.vibration + VIBRATION_SLACK

    @property
    def per_measurement(self) -> list[dict[str, Any]]:
        """The recommendation on each measurement: ``[{source, vibration, max_accel}]``."""
        r = self.recommended
        return [{"source": s, "vibration": v, "max_accel": r.max_accel}
                for s, v in zip(self.sources, r.per_measurement, strict=True)]

    def for_firmware(self, firmware: str, *, aggressive: bool | None = None) -> Calibration:
        """The same candidates with the recommendation for another firmware.

        Parameters
        ----------
        firmware : {"any", "c", "klipper", "kalico", "rrf", "marlin", "prusa"}
            The target.
        aggressive : bool, optional
            Drop the drift condition (default: as this calibration).

        Returns
        -------
        Calibration
        """
        fw = check.choice("firmware", firmware, FIRMWARE)
        agg = self.aggressive if aggressive is None else bool(aggressive)
        pick, note = choose(self.candidates, self.reference, fw, aggressive=agg)
        fast, _ = choose(self.candidates, self.reference, fw, aggressive=True)
        return replace(self, recommended=pick, firmware=fw, note=note, fastest=fast,
                       aggressive=agg)

    def to_dict(self) -> dict[str, Any]:
        """The CLI's ``calibrate --json``: ``recommended``, ``candidates`` and context."""
        rec = self.recommended.to_dict()
        rec["per_measurement"] = self.per_measurement
        return {"recommended": rec,
                "fastest": None if self.fastest is None else self.fastest.to_dict(),
                "candidates": [c.to_dict() for c in self.candidates],
                "reference": self.reference.to_dict(), "firmware": self.firmware,
                "klipper_rule": self.klipper_rule, "aggressive": self.aggressive,
                "shift": self.shift, "drift": self.drift, "allowance": self.allowance,
                "axis": self.axis, "source": self.source, "sources": list(self.sources),
                "note": self.note, "paste": self.paste()}

    def paste(self) -> str:
        """The exact lines to put into the firmware's configuration (see :mod:`.report`)."""
        from inputshaping.calibrate.report import paste

        return paste(self)

    def save(self, folder: str | os.PathLike[str], *, fs: float = 1000.0) -> list[Path]:
        """Write figures, ``report.md``, the shaper JSON and firmware snippets into `folder`.

        Parameters
        ----------
        folder : path
            An existing folder.
        fs : float, optional
            Sampling rate of the C header (Hz), > 0.

        Returns
        -------
        list of Path
            The files written.
        """
        from inputshaping.calibrate.report import save

        return save(self, folder, fs=fs)


def choose(candidates: Sequence[Rated], reference: Rated, firmware: str, *,
           aggressive: bool = False) -> tuple[Rated, str]:
    """Apply the documented policy (module docstring): returns (choice, summary).

    Parameters
    ----------
    candidates : sequence of Rated
        The rated candidates.
    reference : Rated
        Klipper's pick.
    firmware : {"any", "c", "klipper", "kalico", "rrf", "marlin", "prusa"}
        The target.
    aggressive : bool, optional
        Drop the conditions ``shift_tolerance >= reference.shift_tolerance`` and
        ``drift_excess <= 0.1 pp``.

    Returns
    -------
    (Rated, str)
    """
    fw = check.choice("firmware", firmware, FIRMWARE)
    accepted = [c for c in candidates if fw in c.firmware]
    if not accepted:
        raise check.DesignError(f"no candidate can run on firmware {fw!r}")
    clean = [c for c in accepted if c.vibration <= reference.vibration + VIBRATION_SLACK]
    if not aggressive and math.isfinite(reference.shift_tolerance):
        clean = [c for c in clean if c.shift_tolerance >= reference.shift_tolerance
                 and not c.drift_excess > VIBRATION_SLACK]
    if not clean:
        pick = min(accepted, key=lambda c: c.vibration)
        return pick, (f"no {fw} shaper is as clean as Klipper's pick {reference.name}; the "
                      f"cleanest, {pick.name}, leaves {100 * pick.vibration:.2f} % against "
                      f"{100 * reference.vibration:.2f} %")
    if fw == "klipper":
        pick = min(clean, key=lambda c: c.score)
    else:
        pick = max(clean, key=lambda c: c.max_accel)
    drift = "" if aggressive else (
        f", holds over a drift of ±{100 * pick.shift_tolerance:.1f} % (Klipper's pick "
        f"±{100 * reference.shift_tolerance:.1f} %) and vibrates at most "
        f"{100 * max(pick.drift_excess, 0.0):.2f} pp more than Klipper's pick if the "
        "resonance moves")
    return pick, (f"{pick.name}: vibration {100 * pick.vibration:.2f} % (Klipper's pick "
                  f"{reference.name}: {100 * reference.vibration:.2f} %), max_accel "
                  f"{pick.max_accel:.0f} mm/s² ({pick.max_accel / reference.max_accel:.2f} x)"
                  + drift + ("; aggressive: fitted to these measurements only, drift ignored"
                             if aggressive else ""))


def _stretched(shaper: Shaper, spectra: Sequence[Any], dampings: Sequence[float],
               factors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Worst remaining vibration over the spectra moved by each factor.

    Eq. (1) depends on frequency and time through their product only, so the shaper's times
    are stretched instead of the spectra.
    """
    a, t = firmwares.parts(shaper)
    return klipper.worst_remaining(a, factors[:, None] * t[None, :], spectra, dampings)


def shift_tolerance(shaper: Shaper, spectra: Sequence[Any], allowance: float,
                    dampings: Sequence[float] = klipper.TEST_DAMPINGS) -> float:
    """The largest drift ``s`` over which a shaper holds a remaining-vibration allowance.

    Parameters
    ----------
    shaper : Shaper
        An impulse shaper.
    spectra : sequence of (ndarray, ndarray)
        Klipper-normalized spectra (bins up to 200 Hz).
    allowance : float
        Remaining vibration allowed (fraction).
    dampings : sequence of float, optional
        Test dampings.

    Returns
    -------
    float
        ``s`` in [0, 0.2] on 0.25 % steps: the remaining vibration stays <= `allowance` for
        every stretch factor in ``[1 - s, 1 + s]`` (0 if it fails on the spectra as measured).
    """
    s = np.arange(0.0, _SHIFT_MAX + _SHIFT_STEP / 2, _SHIFT_STEP)
    factors = np.concatenate([1.0 - s, 1.0 + s[1:]])
    r = _stretched(shaper, spectra, dampings, factors)
    worst = np.maximum(r[:s.size], np.concatenate([r[:1], r[s.size:]]))
    bad = np.flatnonzero(worst > allowance)
    if not bad.size:
        return float(s[-1])
    return float(s[bad[0] - 1]) if bad[0] > 0 else 0.0


class _Rater:
    """Rates shapers on the spectra with Klipper's metrics and our robustness metrics."""

    def __init__(self, spectra: Sequence[Any], dampings: Sequence[float],
                 main: tuple[float, float], boxes: Sequence[Any], shift: float):
        self.spectra, self.dampings = list(spectra), tuple(dampings)
        self.main, self.boxes, self.shift = main, tuple(boxes), shift
        self.allowance = math.nan
        self.factors = self.reference_drift = np.zeros(0)

    def __call__(self, name: str, shaper: Shaper, kl: dict[str, Any] | None = None) -> Rated:
        a, t = firmwares.parts(shaper)
        each = tuple(float(klipper.worst_remaining(a, t, [sp], self.dampings))
                     for sp in self.spectra)
        vib = max(each)
        smooth = firmwares.smoothing(shaper)
        f0, z0 = self.main
        width = _band_width(shaper, f0, z0)
        worst = math.nan
        if self.boxes:
            worst = max(b.worst(shaper, definition="eq1").vibration for b in self.boxes)
        drift = float(_stretched(shaper, self.spectra, self.dampings,
                                 1.0 + self.shift * np.linspace(-1.0, 1.0, 9)).max())
        tol = excess = math.nan
        if math.isfinite(self.allowance):
            tol = shift_tolerance(shaper, self.spectra, self.allowance, self.dampings)
            excess = self.excess(shaper)
        named = firmwares.renamed(shaper, name)
        return Rated(name, named, vib, smooth, firmwares.max_accel(shaper),
                     klipper.score(vib, smooth), shaper.duration,
                     getattr(shaper, "n_impulses", 0),
                     firmwares.accepted(named, kl is not None), width, worst, kl, tol, drift, each,
                     excess)

    def with_tolerance(self, r: Rated) -> Rated:
        """`r` with its shift_tolerance and drift_excess now that the reference is known."""
        return replace(r, shift_tolerance=shift_tolerance(r.shaper, self.spectra,
                                                          self.allowance, self.dampings),
                       drift_excess=self.excess(r.shaper))

    def excess(self, shaper: Shaper) -> float:
        """Largest excess of the remaining vibration over the reference's within the drift."""
        ours = _stretched(shaper, self.spectra, self.dampings, self.factors)
        return float((ours - self.reference_drift).max())

    def reference_set(self, ref: Rated, drift: float) -> None:
        """Fix the reference: the allowance, the drift and its vibration over the drift."""
        self.allowance = ref.vibration + VIBRATION_SLACK
        self.factors = 1.0 + drift * np.linspace(-1.0, 1.0, 17)
        self.reference_drift = _stretched(ref.shaper, self.spectra, self.dampings,
                                          self.factors)


def _as_clean_as(ref: Rated, rate: _Rater, target: float
                 ) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """LP-drift's allowance at each stretch factor of the spectra.

    The reference's remaining vibration on the stretched spectra plus the slack, and at most
    `target` within the reference's own shift_tolerance.
    """
    def allowed(factors: NDArray[np.float64]) -> NDArray[np.float64]:
        own = _stretched(ref.shaper, rate.spectra, rate.dampings, factors) + (
            target - ref.vibration)
        near = np.abs(factors - 1.0) <= ref.shift_tolerance + 1e-12
        return np.where(near, np.minimum(own, target), own)
    return allowed


def _band_width(shaper: Shaper, frequency: float, damping: float) -> float:
    """Relative width of the contiguous band around `frequency` where V <= 5 % (eq. 1)."""
    from inputshaping.sensitivity import residual_vibration

    r = np.linspace(0.2, 3.0, 1401)
    ok = residual_vibration(shaper, r * frequency, damping, definition="eq1") <= _VTOL
    i = int(np.argmin(np.abs(r - 1.0)))
    if not ok[i]:
        return 0.0
    bad = np.flatnonzero(~ok)
    lo = bad[bad < i]
    hi = bad[bad > i]
    r_lo = r[lo[-1] + 1] if lo.size else r[0]
    r_hi = r[hi[0] - 1] if hi.size else r[-1]
    return float(r_hi - r_lo)


def axis_of(source: Any) -> str | None:
    """Deprecated: use :func:`inputshaping.measurements.axis_from_name`.

    Parameters
    ----------
    source : path or str
        A file name.

    Returns
    -------
    str or None
    """
    import warnings

    from inputshaping.measurements import axis_from_name

    warnings.warn("calibrate.pipeline.axis_of is deprecated: use "
                  "inputshaping.measurements.axis_from_name", DeprecationWarning, stacklevel=2)
    return axis_from_name(source)


def _measurements(measurement: Any, axis: str | None
                  ) -> tuple[list[Any], list[str], list[Any], str]:
    """(spectra, sources, data for identify, axis) of one or several measurements of one axis.

    Files are read once (:func:`inputshaping.measurements.load`); arrays are one spectrum of
    an unnamed axis (x unless `axis` says otherwise).
    """
    from inputshaping.measurements import load

    several = isinstance(measurement, list) or (
        isinstance(measurement, tuple) and measurement
        and all(isinstance(m, str | os.PathLike) for m in measurement))
    items = list(measurement) if several else [measurement]
    if not items:
        raise check.ParameterError("measurement must name at least one file")
    loaded: list[Any] = []
    for item in items:
        if isinstance(item, tuple) and len(item) == 2 and not isinstance(item[0], str):
            f = check.finite_array("frequency", item[0], ndim=1)
            p = check.finite_array("psd", item[1], ndim=1)
            loaded.append((f, p))
        else:
            loaded += load(item, axis=axis)
    files = [m for m in loaded if not isinstance(m, tuple)]
    axes = sorted({m.axis for m in files if m.axis is not None})
    unknown = [m.source for m in files if m.axis is None]
    if unknown:
        raise check.ParameterError(
            f"cannot tell the axis of {Path(unknown[0]).name} from its name (Klipper writes "
            "resonances_<axis>_*.csv or calibration_data_<axis>_*.csv): pass axis")
    if len(axes) > 1:
        raise check.ParameterError(
            f"the files measure axes {' and '.join(axes)}: calibrate one axis at a time "
            "(the CLI writes one section per axis)")
    spectra = [klipper.checked_spectrum(*(m if isinstance(m, tuple) else (m.frequency, m.spectrum)))
               for m in loaded]
    sources = ["<array>" if isinstance(m, tuple) else m.source for m in loaded]
    ax = axes[0] if axes else (check.choice("axis", axis, ("x", "y", "z")) if axis else "x")
    return spectra, sources, loaded, ax


def fallback_box(frequency: NDArray[np.float64], psd: NDArray[np.float64]
                 ) -> tuple[tuple[float, float], list[Any]]:
    """A box from the highest peak alone, used only when identification fails.

    Parameters
    ----------
    frequency, psd : ndarray
        The spectrum.

    Returns
    -------
    ((float, float), list of Box)
        The peak (frequency, damping by the half-power width at max/2) and a box of +/-5 %
        in frequency and 0.5 to 1.5 times that damping.
    """
    from inputshaping.robust import Box

    band = frequency > 10.0
    i = int(np.argmax(np.where(band, psd, -np.inf)))
    f0, half = float(frequency[i]), psd[i] / 2
    lo, hi = i, i
    while lo > 0 and psd[lo] > half:
        lo -= 1
    while hi < psd.size - 1 and psd[hi] > half:
        hi += 1
    z = float(np.clip((frequency[hi] - frequency[lo]) / (2 * f0), 0.02, 0.3))
    return (f0, z), [Box((0.95 * f0, 1.05 * f0), (0.5 * z, min(1.5 * z, 0.5)))]


def _modes(data: list[Any], spectra: list[Any]
           ) -> tuple[Any, tuple[float, float], list[Any], float, str]:
    """Modes, main (frequency, damping), boxes, the main frequency's relative half width."""
    from inputshaping.identify import identify

    try:
        modes = identify(data if len(data) > 1 else data[0])
        main = modes.main
        z = main.damping if math.isfinite(main.damping) else main.damping_interval[1]
        lo, hi = main.frequency_interval
        return (modes, (main.frequency, z), modes.box(), 0.5 * (hi - lo) / main.frequency,
                modes.note)
    except (check.ParameterError, check.DesignError, ValueError, TypeError) as exc:
        main, boxes = fallback_box(*spectra[0])
        return None, main, boxes, 0.05, f"identification failed ({exc}); box from the peak alone"


def calibrate(measurement: Any, firmware: str = "any", *,
              reference: tuple[str, float] | None = None,
              dampings: Sequence[float] = klipper.TEST_DAMPINGS, axis: str | None = None,
              robust: bool = True, klipper_rule: str = "2025",
              aggressive: bool = False) -> Calibration:
    """Rank shapers for measured spectra of one axis and recommend one for a firmware.

    Parameters
    ----------
    measurement : path, Measurement, (frequency, psd), or a list of them
        A Klipper resonance, calibration_data or raw accelerometer CSV (read by
        :func:`inputshaping.measurements.load`: normalized as Klipper does), what the readers
        return, or arrays of bin frequencies (Hz) and an already normalized PSD. A list is
        several measurements of one axis (repeats, positions on the bed): ONE shaper is
        designed and rated for the worst of them, as Klipper does; their modes are pooled.
    firmware : {"any", "c", "klipper", "kalico", "rrf", "marlin", "prusa"}
        What the shaper must run on (module docstring).
    reference : (str, float), optional
        Klipper's own pick ``(shaper_type, shaper_freq)`` as its script printed it; default:
        its rule replayed here (:func:`.klipper.klipper_pick`).
    dampings : sequence of float, optional
        Test dampings of the remaining vibration (Klipper's 0.075, 0.1, 0.15).
    axis : {"x", "y", "z"}, optional
        Axis of the firmware snippets; default from Klipper's file names
        (``resonances_<axis>_``, ``calibration_data_<axis>_``). Files whose names do not say
        it need `axis`; files of different axes are refused. Arrays default to x.
    robust : bool, optional
        Include :func:`inputshaping.robust` for the box (about a second).
    klipper_rule : {"2025", "2021"}, optional
        Revision of Klipper's choice rule replayed for the reference (:mod:`.klipper`).
    aggressive : bool, optional
        Recommend the fastest shaper within the allowance on these measurements, however
        little drift it holds (module docstring): fitted to this measurement only.

    Returns
    -------
    Calibration
        The candidates, Klipper's pick and the recommendation.

    Examples
    --------
    >>> import numpy as np, inputshaping as ish
    >>> f = np.arange(0, 200, 1.5)
    >>> psd = 1 / ((1 - (f / 50) ** 2) ** 2 + (0.2 * f / 50) ** 2)
    >>> c = ish.calibrate((f, psd), robust=False)
    >>> c.recommended.vibration <= c.reference.vibration + 0.001
    True
    >>> c.recommended.shift_tolerance >= c.reference.shift_tolerance
    True
    """
    fw = check.choice("firmware", firmware, FIRMWARE)
    rule = check.choice("klipper_rule", str(klipper_rule), klipper.KLIPPER_RULES)
    zs = tuple(check.damping(z, "dampings") for z in dampings)
    if not zs:
        raise check.ParameterError("dampings must hold at least one damping ratio")
    spectra, sources, data, ax = _measurements(measurement, axis)
    modes, main, boxes, width, note = _modes(data, spectra)
    shift = max(width, REPEATABILITY)
    rate = _Rater(spectra, zs, main, boxes, shift)

    pick = klipper.klipper_pick(spectra, rule=rule, dampings=zs)
    fits = [*pick.fits, *klipper.klipper_pick(spectra, rule=rule, dampings=zs,
                                               shapers=("zvd",)).fits]
    rated = [rate(f"klipper:{k.name}", k.shaper, {"shaper_type": k.name,
                                                   "frequency": k.frequency, "damping": 0.1})
             for k in fits]
    z_id = round(float(np.clip(main[1], 0.01, 0.5)), 3)
    if abs(z_id - klipper.DAMPING) > 0.005:
        for k in klipper.klipper_pick(spectra, rule=rule, damping=z_id, dampings=zs).fits:
            rated.append(rate(f"klipper:{k.name}@z", k.shaper, {
                "shaper_type": k.name, "frequency": k.frequency, "damping": z_id}))
    if reference is None:
        ref = next(r for r in rated if r.name == f"klipper:{pick.pick.name}")
    else:
        name, freq = reference
        ref = rate(f"klipper:{name}", klipper.klipper_shaper(name, freq), {
            "shaper_type": name, "frequency": float(freq), "damping": 0.1})
        rated = [r for r in rated if r.name != ref.name] + [ref]
    ours, refused = _ours(rate, main, boxes, robust)
    rated += ours
    # the reference's own shift_tolerance sets the drift; then every candidate is rated on it
    rate.allowance = ref.vibration + VIBRATION_SLACK
    ref_tol = shift_tolerance(ref.shaper, spectra, rate.allowance, zs)
    drift = min(max(shift, ref_tol, DRIFT), _SHIFT_LP)
    rate.reference_set(ref, drift)
    rated = [rate.with_tolerance(r) for r in rated]
    ref = next(r for r in rated if r.name == ref.name)
    own, not_made = firmwares.candidates(fw, rate, main, boxes, reference=ref, shift=shift,
                                         axis=ax)
    rated += own
    refused += not_made
    target = ref.vibration + 0.99 * VIBRATION_SLACK
    lp = spectrum_shaper(None, None, target, 1.0 / main[0], zs, spectra=spectra, name="LP")
    if lp is not None:
        rated.append(rate("LP", lp))
    lp = spectrum_shaper(None, None, _as_clean_as(ref, rate, target), 1.0, zs, shift=drift,
                         spectra=spectra, name="LP-drift", start=ref.shaper)
    if lp is not None:
        rated.append(rate("LP-drift", lp))
    rated.sort(key=lambda c: -c.max_accel)
    pick_r, summary = choose(rated, ref, fw, aggressive=aggressive)
    fast, _ = choose(rated, ref, fw, aggressive=True)
    first_f, first_p = spectra[0]
    return Calibration(pick_r, tuple(rated), ref, fw, first_f, first_p, modes, tuple(boxes),
                       ax, sources[0], "; ".join(x for x in (summary, note, *refused) if x),
                       fast, tuple(sources), tuple(spectra), shift, rule, bool(aggressive),
                       drift)


# our designs at the identified mode: (candidate name, registry design, its parameters)
_OURS = (("MZV", "mzv", {}), ("EI", "ei", {"humps": 1}), ("EI2", "ei", {"humps": 2}),
         ("CV", "cv", {"humps": 1}), ("CV2", "cv", {"humps": 2}))


def _ours(rate: _Rater, main: tuple[float, float], boxes: Sequence[Any],
          use_robust: bool) -> tuple[list[Rated], list[str]]:
    """Our registry designs for the main mode and its box; the reasons of those refused."""
    from inputshaping.designs import DESIGNS, Context, params

    f0, z0 = main
    jobs = [(name, design, Context(frequency=f0, damping=z0, vtol=_VTOL), given)
            for name, design, given in _OURS]
    main_box = [b for b in boxes if b.frequency_range[0] <= f0 <= b.frequency_range[1]]
    if use_robust and main_box:
        jobs.append(("ROBUST", "robust", Context(
            frequency_range=main_box[0].frequency_range,
            damping_range=main_box[0].damping_range, vtol=_VTOL), {}))
    out, refused = [], []
    for name, design, context, given in jobs:
        d = DESIGNS[design]
        try:
            out.append(rate(name, d.build(context, params(d, given | (
                {"vtol": _VTOL} if any(p.name == "vtol" for p in d.params) else {})))))
        except (check.ParameterError, check.DesignError) as exc:
            refused.append(f"{name} not designed ({exc})")
    return out, refused
