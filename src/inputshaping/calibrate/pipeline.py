"""Calibrate a shaper on measured spectra: candidates rated by Klipper's metrics, one choice.

:func:`calibrate` reads one or several measurements of one axis (Klipper resonance CSVs, raw
accelerometer CSVs, or frequency and PSD arrays), identifies their modes
(:func:`inputshaping.identify`, repeats pooled), builds the candidates, rates each by Klipper's
own formulas (:mod:`.klipper`) on the worst of the measurements and picks one for the target
firmware. A shaper that is better only on the measurement it was fitted to is worse on the
printer's next one, so every candidate is also rated on drift.

Drift
    :mod:`.drift`: ``shift_tolerance``, the expected drift ``shift`` and ``drift_vibration``.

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
    :mod:`.policy`: the reference is Klipper's own pick; among the candidates the firmware
    accepts that are as clean and hold as much drift, the largest max_accel (for Klipper the
    least score).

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
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping.calibrate import firmwares, klipper
from inputshaping.calibrate.drift import (
    DRIFT,
    REPEATABILITY,
    SHIFT_LP,
    shift_tolerance,
    stretched,
)
from inputshaping.calibrate.policy import FIRMWARE, VIBRATION_SLACK, choose
from inputshaping.calibrate.rating import Rater
from inputshaping.calibrate.result import Calibration, Rated
from inputshaping.calibrate.spectral import spectrum_shaper

__all__ = ["DRIFT", "REPEATABILITY", "VIBRATION_SLACK", "Calibration", "Rated", "calibrate",
           "choose", "fallback_box", "shift_tolerance"]

_VTOL = 0.05


def _as_clean_as(ref: Rated, rate: Rater, target: float
                 ) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """LP-drift's allowance at each stretch factor of the spectra.

    The reference's remaining vibration on the stretched spectra plus the slack, and at most
    `target` within the reference's own shift_tolerance.
    """
    def allowed(factors: NDArray[np.float64]) -> NDArray[np.float64]:
        own = stretched(ref.shaper, rate.spectra, rate.dampings, factors) + (
            target - ref.vibration)
        near = np.abs(factors - 1.0) <= ref.shift_tolerance + 1e-12
        return np.where(near, np.minimum(own, target), own)
    return allowed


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
        Include :func:`inputshaping.robust` for the box (about 0.06 s CPU on the shared
        files' boxes, median).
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
    rate = Rater(spectra, zs, main, boxes, shift)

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
    drift = min(max(shift, ref_tol, DRIFT), SHIFT_LP)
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
    rated = rate.with_box_worst(rated)
    ref = next(r for r in rated if r.name == ref.name)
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


def _ours(rate: Rater, main: tuple[float, float], boxes: Sequence[Any],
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
