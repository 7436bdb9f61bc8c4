"""Calibrate a shaper on measured spectra: candidates rated by Klipper's metrics, one choice.

The pipeline lives in :mod:`.pipeline`; Klipper's metrics and choice rule in :mod:`.klipper`,
the shaper designed for a spectrum in :mod:`.spectral`, what a firmware runs in
:mod:`.firmwares`, drift in :mod:`.drift`, the rating of a candidate in :mod:`.rating`, the
policy that picks one in :mod:`.policy`, the results in :mod:`.result`, the written report in
:mod:`.report`.
"""

from inputshaping.calibrate.pipeline import Calibration, Rated, calibrate, choose, fallback_box

__all__ = ["Calibration", "Rated", "calibrate", "choose", "fallback_box"]
