"""What a calibration returns: every candidate rated (:class:`Rated`) and the choice.

The numbers are defined in :mod:`.klipper` (Klipper's metrics), :mod:`.drift` (drift) and
:mod:`.policy` (the choice); :func:`inputshaping.calibrate` makes them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.calibrate.drift import DRIFT, REPEATABILITY
from inputshaping.calibrate.policy import FIRMWARE, VIBRATION_SLACK, choose
from inputshaping.shaper import Shaper

__all__ = ["Calibration", "Rated"]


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

