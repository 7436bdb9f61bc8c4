"""The policy that picks one calibration candidate for a firmware.

The reference is Klipper's own pick (its rule replayed, or ``reference=`` when the user
has Klipper's printed choice). The next measurement is predicted by stretching the spectra:
``drift_excess`` is how much more than Klipper's pick a candidate vibrates on any copy
stretched by up to ``drift`` (:data:`.drift.DRIFT`, or ``shift`` or Klipper's pick's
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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from inputshaping import _validation as check
from inputshaping.calibrate import firmwares

if TYPE_CHECKING:
    from inputshaping.calibrate.result import Rated

__all__ = ["VIBRATION_SLACK", "choose"]

FIRMWARE = firmwares.FIRMWARES
# the policy's tolerance on remaining vibration above Klipper's pick (0.1 percentage point)
VIBRATION_SLACK = 0.001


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
