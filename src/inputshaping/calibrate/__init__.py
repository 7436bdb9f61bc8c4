"""Calibrate a shaper on a measured spectrum: candidates rated by Klipper's metrics, one choice.

:func:`calibrate` reads a measurement (a Klipper resonance CSV, or frequency and PSD arrays),
identifies its modes (:func:`inputshaping.identify`), builds the candidates, rates each by
Klipper's own formulas (:mod:`.klipper`) and picks one for the target firmware.

Candidates
    Klipper's six families fitted by Klipper's rule on its 0.2 Hz grid at damping 0.1
    (``klipper:mzv`` ...), the same fitted at the identified damping (``klipper:mzv@z``), our
    exact designs at the identified main mode (MZV, EI and CV with one and two humps), the
    shortest robust shaper for the identified box(es) (:func:`inputshaping.robust`, vtol
    5 %), and the LP shaper designed for the spectrum itself (:mod:`.spectral`), held to
    Klipper's reference remaining vibration.

Policy (``firmware=``)
    The reference is Klipper's own pick (its rule reproduced, or ``reference=`` when the user
    has Klipper's printed choice). Among the candidates the firmware accepts whose remaining
    vibration is at most the reference's plus 0.1 percentage point: ``"klipper"`` takes the
    least Klipper score, every other target the largest max_accel. The reference itself is
    such a candidate when the firmware accepts it, so the recommendation is never worse than
    Klipper's pick on both remaining vibration and max_accel. When no accepted candidate is
    that clean (Marlin's ZV only), the cleanest accepted one is recommended and the summary
    says so.

Firmware
    ``"klipper"``: its named types with any frequency and damping_ratio; ``"rrf"``: custom
    shapers of 2 to 5 impulses (M593 P"custom"), which include its named types;
    ``"marlin"``: ZV (M593 F D); ``"c"`` and ``"any"``: every shaper (the C library takes any).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.calibrate import klipper
from inputshaping.calibrate.spectral import spectrum_shaper
from inputshaping.shaper import Shaper

__all__ = ["Calibration", "Rated", "calibrate", "choose"]

FIRMWARE = ("any", "c", "klipper", "rrf", "marlin")
# the policy's tolerance on remaining vibration above Klipper's pick (0.1 percentage point)
VIBRATION_SLACK = 0.001
_RRF_MAX_IMPULSES = 5
_VTOL = 0.05
_ROBUST_MAX_DAMPING = 0.3


@dataclass(frozen=True, eq=False)
class Rated:
    """One candidate with Klipper's metrics and ours.

    Attributes
    ----------
    name : str
        ``klipper:<type>`` (damping 0.1), ``klipper:<type>@z`` (identified damping), ``MZV``,
        ``EI``, ``EI2``, ``CV``, ``CV2``, ``ROBUST``, ``LP``.
    shaper : Shaper
        The shaper.
    vibration : float
        Klipper's remaining vibration (fraction, worst over the test dampings).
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
        to the main frequency: our robustness metric.
    box_worst : float
        Worst V (eq. 1) over the identified box(es) of the modes (nan without a box).
    klipper : dict or None
        ``shaper_type``, ``frequency``, ``damping`` when Klipper can run it.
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

    def to_dict(self) -> dict[str, Any]:
        """The candidate in the CLI's JSON (the shaper in the shaper JSON schema)."""
        from inputshaping import schema

        return {"name": self.name, "shaper": schema.to_dict(self.shaper),
                "vibration": self.vibration, "smoothing": self.smoothing,
                "max_accel": self.max_accel, "duration": self.duration,
                "score": self.score, "n_impulses": self.n_impulses,
                "firmware": list(self.firmware), "band_width": self.band_width,
                "box_worst": self.box_worst, "klipper": self.klipper}


@dataclass(frozen=True, eq=False)
class Calibration:
    """Candidates for a measured spectrum, Klipper's pick and the recommendation.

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
        The spectrum rated on (Hz; Klipper-normalized PSD, bins up to 200 Hz).
    modes : Modes or None
        The identified modes (None if identification failed; see `note`).
    boxes : tuple
        The frequency x damping boxes used (robust and box_worst).
    axis : str
        ``"x"``, ``"y"`` or ``"z"`` for the firmware snippets.
    source : str
        What was read.
    note : str
        How the recommendation compares with Klipper's pick, and any fallback, in words.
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

    def for_firmware(self, firmware: str) -> Calibration:
        """The same candidates with the recommendation for another firmware.

        Parameters
        ----------
        firmware : {"any", "c", "klipper", "rrf", "marlin"}
            The target.

        Returns
        -------
        Calibration
        """
        fw = check.choice("firmware", firmware, FIRMWARE)
        pick, note = choose(self.candidates, self.reference, fw)
        return replace(self, recommended=pick, firmware=fw, note=note)

    def to_dict(self) -> dict[str, Any]:
        """The CLI's ``calibrate --json``: ``recommended``, ``candidates`` and context."""
        return {"recommended": self.recommended.to_dict(),
                "candidates": [c.to_dict() for c in self.candidates],
                "reference": self.reference.to_dict(), "firmware": self.firmware,
                "axis": self.axis, "source": self.source, "note": self.note}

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


def choose(candidates: Sequence[Rated], reference: Rated, firmware: str) -> tuple[Rated, str]:
    """Apply the documented policy (module docstring): returns (choice, summary).

    Parameters
    ----------
    candidates : sequence of Rated
        The rated candidates.
    reference : Rated
        Klipper's pick.
    firmware : {"any", "c", "klipper", "rrf", "marlin"}
        The target.

    Returns
    -------
    (Rated, str)
    """
    fw = check.choice("firmware", firmware, FIRMWARE)
    accepted = [c for c in candidates if fw in c.firmware]
    if not accepted:
        raise check.DesignError(f"no candidate can run on firmware {fw!r}")
    clean = [c for c in accepted if c.vibration <= reference.vibration + VIBRATION_SLACK]
    if not clean:
        pick = min(accepted, key=lambda c: c.vibration)
        return pick, (f"no {fw} shaper is as clean as Klipper's pick {reference.name}; the "
                      f"cleanest, {pick.name}, leaves {100 * pick.vibration:.2f} % against "
                      f"{100 * reference.vibration:.2f} %")
    if fw == "klipper":
        pick = min(clean, key=lambda c: c.score)
    else:
        pick = max(clean, key=lambda c: c.max_accel)
    return pick, (f"{pick.name}: vibration {100 * pick.vibration:.2f} % (Klipper's pick "
                  f"{reference.name}: {100 * reference.vibration:.2f} %), max_accel "
                  f"{pick.max_accel:.0f} mm/s² ({pick.max_accel / reference.max_accel:.2f} x)")


def _firmware(shaper: Shaper, is_klipper: bool) -> tuple[str, ...]:
    out = ["any", "c"]
    if is_klipper:
        out.append("klipper")
    if 2 <= shaper.n_impulses <= _RRF_MAX_IMPULSES:
        out.append("rrf")
    if shaper.name in {"ZV", "klipper:zv"} or shaper.name.startswith("klipper:zv@"):
        out.append("marlin")
    return tuple(out)


class _Rater:
    """Rates shapers on one spectrum with Klipper's metrics and our robustness metrics."""

    def __init__(self, f: NDArray[np.float64], p: NDArray[np.float64],
                 dampings: Sequence[float], main: tuple[float, float], boxes: Sequence[Any]):
        self.f, self.p, self.dampings = f, p, tuple(dampings)
        self.main, self.boxes = main, tuple(boxes)

    def __call__(self, name: str, shaper: Shaper, kl: dict[str, Any] | None = None) -> Rated:
        from inputshaping.sensitivity import residual_vibration

        vib = klipper.remaining_vibration(shaper, self.f, self.p, self.dampings)
        smooth = klipper.smoothing(shaper)
        f0, z0 = self.main
        width = _band_width(shaper, f0, z0)
        worst = math.nan
        if self.boxes:
            worst = max(float(np.max(residual_vibration(shaper, *b.grid(41, 5),
                                                        definition="eq1")))
                        for b in self.boxes)
        named = Shaper(shaper.amplitudes, shaper.times, name=name, design=shaper.design)
        return Rated(name, named, vib, smooth, klipper.max_accel(shaper),
                     klipper.score(vib, smooth), shaper.duration, shaper.n_impulses,
                     _firmware(named, kl is not None), width, worst, kl)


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


def _spectrum(measurement: Any) -> tuple[NDArray[np.float64], NDArray[np.float64], str, Any]:
    """(frequency, normalized PSD, source, data for identify) of a measurement."""
    from inputshaping.measurements import read_resonances

    if isinstance(measurement, str | os.PathLike):
        data = read_resonances(measurement)
        return data.frequency, data.spectrum, str(measurement), data
    if (isinstance(measurement, list | tuple) and measurement
            and all(isinstance(m, str | os.PathLike) for m in measurement)):
        # repeats of one axis: the mean spectrum on the first file's bins; modes pooled
        runs = [read_resonances(m) for m in measurement]
        f = runs[0].frequency
        p = np.mean([np.interp(f, r.frequency, r.spectrum) for r in runs], axis=0)
        return f, p, str(measurement[0]), list(measurement)
    if hasattr(measurement, "spectrum") and hasattr(measurement, "frequency"):
        return (measurement.frequency, measurement.spectrum,
                str(getattr(measurement, "path", "<data>")), measurement)
    try:
        f, p = measurement
    except (TypeError, ValueError):
        raise check.ParameterError(
            "measurement must be a Klipper resonance CSV path, what read_resonances returns, "
            "or a pair (frequency, psd) of arrays") from None
    f = check.finite_array("frequency", f, ndim=1)
    p = check.finite_array("psd", p, ndim=1)
    return f, p, "<array>", None


def _axis(source: str, axis: str | None) -> str:
    if axis is not None:
        return check.choice("axis", axis, ("x", "y", "z"))
    m = re.search(r"resonances_([xyz])_", Path(source).name)
    return m.group(1) if m else "x"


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


def _modes(data: Any, f: NDArray[np.float64], p: NDArray[np.float64]
           ) -> tuple[Any, tuple[float, float], list[Any], str]:
    from inputshaping.identify import identify

    try:
        modes = identify(data if data is not None else (f, p))
        main = modes.main
        z = main.damping if math.isfinite(main.damping) else main.damping_interval[1]
        return modes, (main.frequency, z), modes.box(), ""
    except (check.ParameterError, check.DesignError, ValueError, TypeError) as exc:
        main, boxes = fallback_box(f, p)
        return None, main, boxes, f"identification failed ({exc}); box from the peak alone"


def calibrate(measurement: Any, firmware: str = "any", *,
              reference: tuple[str, float] | None = None,
              dampings: Sequence[float] = klipper.TEST_DAMPINGS, axis: str | None = None,
              robust: bool = True) -> Calibration:
    """Rank shapers for a measured spectrum and recommend one for a firmware.

    Parameters
    ----------
    measurement : path, list of paths, ResonanceData or (frequency, psd)
        A Klipper resonance CSV (normalized as Klipper does; several files of one axis are
        averaged on the first one's bins and their modes pooled), what
        :func:`inputshaping.measurements.read_resonances` returns, or arrays of bin
        frequencies (Hz) and an already normalized PSD.
    firmware : {"any", "c", "klipper", "rrf", "marlin"}
        What the shaper must run on (module docstring).
    reference : (str, float), optional
        Klipper's own pick ``(shaper_type, shaper_freq)`` as its script printed it; default:
        its rule reproduced here (:func:`.klipper.klipper_choice`).
    dampings : sequence of float, optional
        Test dampings of the remaining vibration (Klipper's 0.075, 0.1, 0.15); the identified
        interval may be given instead.
    axis : {"x", "y", "z"}, optional
        Axis of the firmware snippets; default from a ``resonances_<axis>_`` file name, else x.
    robust : bool, optional
        Include :func:`inputshaping.robust` for the box (about a second).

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
    """
    fw = check.choice("firmware", firmware, FIRMWARE)
    zs = tuple(check.damping(z, "dampings") for z in dampings)
    if not zs:
        raise check.ParameterError("dampings must hold at least one damping ratio")
    f_all, p_all, source, data = _spectrum(measurement)
    f, p = klipper._spectrum(f_all, p_all)
    modes, main, boxes, note = _modes(data, f_all, p_all)
    rate = _Rater(f, p, zs, main, boxes)

    fits = [klipper.fit_family(n, f, p, dampings=zs) for n in klipper.FAMILIES]
    rated = [rate(f"klipper:{k.name}", k.shaper, {"shaper_type": k.name,
                                                   "frequency": k.frequency, "damping": 0.1})
             for k in fits]
    z_id = round(float(np.clip(main[1], 0.01, 0.5)), 3)
    if abs(z_id - klipper.DAMPING) > 0.005:
        for name in klipper.FAMILIES:
            k = klipper.fit_family(name, f, p, damping=z_id, dampings=zs)
            rated.append(rate(f"klipper:{name}@z", k.shaper, {
                "shaper_type": name, "frequency": k.frequency, "damping": z_id}))
    if reference is None:
        pick = klipper.klipper_choice(fits)
        ref = next(r for r in rated if r.name == f"klipper:{pick.name}")
    else:
        name, freq = reference
        ref_shaper = klipper.klipper_shaper(name, freq)
        ref = rate(f"klipper:{name}", ref_shaper, {"shaper_type": name,
                                                   "frequency": float(freq), "damping": 0.1})
        rated = [r for r in rated if r.name != ref.name] + [ref]
    rated += _ours(rate, main, boxes, robust)
    lp = spectrum_shaper(f, p, ref.vibration + 0.99 * VIBRATION_SLACK, 1.0 / main[0], zs)
    if lp is not None:
        rated.append(rate("LP", lp))
    rated.sort(key=lambda c: -c.max_accel)
    pick_r, summary = choose(rated, ref, fw)
    return Calibration(pick_r, tuple(rated), ref, fw, f, p, modes, tuple(boxes),
                       _axis(source, axis), source, "; ".join(x for x in (summary, note) if x))


def _ours(rate: _Rater, main: tuple[float, float], boxes: Sequence[Any],
          use_robust: bool) -> list[Rated]:
    from inputshaping.cv import cv
    from inputshaping.impulse import ei, mzv
    from inputshaping.robust import robust

    f0, z0 = main
    z0 = min(z0, 0.2)
    out = []
    builders = [("MZV", lambda: mzv(f0, z0)), ("EI", lambda: ei(f0, z0, _VTOL, 1)),
                ("EI2", lambda: ei(f0, z0, _VTOL, 2)), ("CV", lambda: cv(f0, z0, 1, _VTOL)),
                ("CV2", lambda: cv(f0, z0, 2, _VTOL))]
    # the main mode's box, its damping capped as the designer caps it (a wider box takes
    # minutes and no shaper meets it)
    main_box = [b for b in boxes if b.frequency_range[0] <= f0 <= b.frequency_range[1]]
    if use_robust and main_box:
        (f_lo, f_hi), (z_lo, z_hi) = main_box[0].frequency_range, main_box[0].damping_range

        def box_design() -> Shaper:
            return robust((f_lo, f_hi), (min(z_lo, _ROBUST_MAX_DAMPING),
                                         min(z_hi, _ROBUST_MAX_DAMPING)), _VTOL,
                          candidates=False).shaper

        builders.append(("ROBUST", box_design))
    for name, build in builders:
        try:
            out.append(rate(name, build()))
        except (check.ParameterError, check.DesignError):
            continue
    return out
