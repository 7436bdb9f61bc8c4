"""inputshaping: design, check, simulate and deploy input shapers.

>>> import inputshaping as ish
>>> s = ish.zvd(4.0, 0.03)
>>> float(ish.residual_vibration(s, 4.0, 0.03)) < 1e-12
True
"""

from inputshaping._validation import DesignError, ParameterError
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
from inputshaping.impulse import ei, zv, zv_n, zvd, zvdd
from inputshaping.response import StepCosts, settling_time, step_costs
from inputshaping.robust import Box, Candidate, RobustDesign, cv, robust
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
from inputshaping.stream import StreamShaper
from inputshaping.systems import MultiMode, SecondOrder, residual_amplitude

__all__ = [
    "Band",
    "Box",
    "Candidate",
    "Crane2D",
    "CraneBatchResponse",
    "CraneResponse",
    "DesignError",
    "DigitalShaper",
    "DoublePendulumCrane",
    "FrequencyResponse",
    "Hoist",
    "MultiMode",
    "ParameterError",
    "Quantization",
    "RobustDesign",
    "SampledRope",
    "SecondOrder",
    "SensitivityCurve",
    "SensitivitySurface",
    "ShapedMove",
    "Shaper",
    "SosShaper",
    "StepCosts",
    "StreamShaper",
    "UnstableFilterError",
    "UnstableFilterWarning",
    "cheby2_bandstop",
    "convolve",
    "cv",
    "diagonal_curve",
    "discretize",
    "ei",
    "iir_bandstop",
    "iir_for_range",
    "load",
    "move_distance",
    "quantize",
    "residual_amplitude",
    "residual_vibration",
    "robust",
    "robust_area",
    "robust_band",
    "s_curve_velocity",
    "save",
    "sensitivity_curve",
    "sensitivity_surface",
    "settling_time",
    "shape_velocity",
    "simulate_crane",
    "simulate_crane_batch",
    "step",
    "step_costs",
    "trapezoidal_velocity",
    "triangular_velocity",
    "zv",
    "zv_n",
    "zvd",
    "zvdd",
]
