"""inputshaping: design, check, simulate and deploy input shapers.

>>> import inputshaping as ish
>>> s = ish.zvd(4.0, 0.03)
>>> float(ish.residual_vibration(s, 4.0, 0.03)) < 1e-12
True
"""

from inputshaping._validation import DesignError, ParameterError
from inputshaping.calibrate import Calibration, Rated, calibrate
from inputshaping.clib import c_include, c_sources
from inputshaping.commands import (
    ShapedMove,
    move_distance,
    s_curve_velocity,
    shape_velocity,
    step,
    trapezoidal_velocity,
    triangular_velocity,
)
from inputshaping.crane import (
    Crane2D,
    CraneBatchResponse,
    CraneResponse,
    DoublePendulumCrane,
    Hoist,
    SampledRope,
    simulate_crane,
    simulate_crane_batch,
)
from inputshaping.cv import cv
from inputshaping.identify import Mode, Modes, identify
from inputshaping.iir import (
    FrequencyResponse,
    Quantization,
    SosShaper,
    UnstableFilterError,
    UnstableFilterWarning,
    cheby2_bandstop,
    iir_bandstop,
    iir_for_range,
    quantize,
)
from inputshaping.impulse import ei, mzv, zv, zv_n, zvd, zvdd
from inputshaping.measurements import (
    AccelerometerData,
    ResonanceData,
    TimeSeries,
    WelchPSD,
    klipper_normalize,
    read_accelerometer,
    read_resonances,
    read_timeseries,
)
from inputshaping.protocol import AnyShaper, FilterLike, ImpulseLike
from inputshaping.response import StepCosts, settling_time, step_costs
from inputshaping.robust import Box, Candidate, RobustDesign, robust
from inputshaping.schedule import Cell, Schedule, schedule
from inputshaping.schema import load, save
from inputshaping.sensitivity import (
    Band,
    SensitivityCurve,
    SensitivitySurface,
    diagonal_curve,
    residual_vibration,
    robust_area,
    robust_band,
    sensitivity_curve,
    sensitivity_surface,
)
from inputshaping.shaper import DigitalShaper, Shaper, convolve, discretize
from inputshaping.stream import StreamShaper, StreamStatus
from inputshaping.study import MonteCarlo, map_chunks, monte_carlo
from inputshaping.systems import MultiMode, SecondOrder, residual_amplitude
from inputshaping.tvshaping import (
    TimeVaryingIIR,
    TimeVaryingShaper,
    Transient,
    handover_transient,
    switch_sos,
    time_varying,
    time_varying_iir,
)

__all__ = [
    "AccelerometerData",
    "AnyShaper",
    "Band",
    "Box",
    "Calibration",
    "Candidate",
    "Cell",
    "Crane2D",
    "CraneBatchResponse",
    "CraneResponse",
    "DesignError",
    "DigitalShaper",
    "DoublePendulumCrane",
    "FilterLike",
    "FrequencyResponse",
    "Hoist",
    "ImpulseLike",
    "Mode",
    "Modes",
    "MonteCarlo",
    "MultiMode",
    "ParameterError",
    "Quantization",
    "Rated",
    "ResonanceData",
    "RobustDesign",
    "SampledRope",
    "Schedule",
    "SecondOrder",
    "SensitivityCurve",
    "SensitivitySurface",
    "ShapedMove",
    "Shaper",
    "SosShaper",
    "StepCosts",
    "StreamShaper",
    "StreamStatus",
    "TimeSeries",
    "TimeVaryingIIR",
    "TimeVaryingShaper",
    "Transient",
    "UnstableFilterError",
    "UnstableFilterWarning",
    "WelchPSD",
    "c_include",
    "c_sources",
    "calibrate",
    "cheby2_bandstop",
    "convolve",
    "cv",
    "diagonal_curve",
    "discretize",
    "ei",
    "handover_transient",
    "identify",
    "iir_bandstop",
    "iir_for_range",
    "klipper_normalize",
    "load",
    "map_chunks",
    "monte_carlo",
    "move_distance",
    "mzv",
    "quantize",
    "read_accelerometer",
    "read_resonances",
    "read_timeseries",
    "residual_amplitude",
    "residual_vibration",
    "robust",
    "robust_area",
    "robust_band",
    "s_curve_velocity",
    "save",
    "schedule",
    "sensitivity_curve",
    "sensitivity_surface",
    "settling_time",
    "shape_velocity",
    "simulate_crane",
    "simulate_crane_batch",
    "step",
    "step_costs",
    "switch_sos",
    "time_varying",
    "time_varying_iir",
    "trapezoidal_velocity",
    "triangular_velocity",
    "zv",
    "zv_n",
    "zvd",
    "zvdd",
]
