"""What the designer page shows, computed by the library: designs, curves, surface, responses.

Every function here validates its inputs with the library's checks and reports a bad value as a
:class:`FieldError` naming the request field; grid sizes and shaper counts are capped
(:data:`LIMITS`) so one request cannot tie up the machine.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping import schema, sensitivity
from inputshaping.judge import GRID, Box
from inputshaping.protocol import AnyShaper, is_impulse
from inputshaping.response import settling_time, step_costs, time_to_settle
from inputshaping.systems import SecondOrder
from inputshaping.web.catalog import KINDS, Context, Kind, params

# caps on what one request may ask for: (lowest, highest)
LIMITS: dict[str, tuple[int, int]] = {
    "shapers": (1, 6),
    "curve_points": (16, 2001),
    "surface_frequencies": (8, 301),
    "surface_dampings": (8, 151),
    "response_samples": (100, 20000),
}
# points per side of the box grid for the robust area (the judge's; its worst V is refined)
BOX_POINTS = GRID
# the band search stops at this multiple of the nominal frequency
BAND_MAX_SCALE = 4.0
# a step response has settled once it stays within this fraction of its final value
SETTLE_BAND = 0.01
# a crane move is sampled at least this many times per swing period
SAMPLES_PER_SWING = 20
# points of a smoother's kernel w(t) drawn in place of stems
KERNEL_POINTS = 201
# designs kept in memory (the robust and IIR-for-a-box designs take a second or more)
DESIGN_CACHE = 128


class FieldError(ValueError):
    """A request value is out of range; ``field`` names it (``"shapers[1].params.vtol"``)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@contextmanager
def field(name: str, subfields: Sequence[str] = ()) -> Iterator[None]:
    """Report the library's ParameterError/DesignError as a FieldError on `name`.

    When the message starts with one of `subfields` (the library names its parameter first),
    the error is put on ``name.params.<that parameter>``.
    """
    try:
        yield
    except (check.ParameterError, check.DesignError) as exc:
        text = str(exc)
        sub = next((s for s in subfields if text.startswith(f"{s} ")), None)
        raise FieldError(f"{name}.params.{sub}" if sub else name, text) from None


def limited(name: str, value: Any, limit: str) -> int:
    """Check an integer against its cap in :data:`LIMITS`."""
    low, high = LIMITS[limit]
    with field(name):
        return check.integer(name.rsplit(".", 1)[-1], value, low, high)


def context(frequency: Any, damping: Any, frequency_range: Any, damping_range: Any,
            vtol: Any) -> Context:
    """Check the nominal mode, the box (default: +-20 % in frequency) and the tolerance."""
    with field("system.frequency"):
        f = check.frequency(frequency)
    with field("system.damping"):
        z = check.damping(damping)
    with field("vtol"):
        v = check.fraction("vtol", vtol)
    with field("box.frequency"):
        fr = (0.8 * f, 1.2 * f) if frequency_range is None else check.interval(
            "box.frequency", frequency_range)
    with field("box.damping"):
        zr = (max(0.0, z - 0.02), min(0.99, z + 0.02)) if damping_range is None else (
            check.interval("box.damping", damping_range, high=1.0, closed_low=True))
    return Context(f, z, fr, zr, v)


@dataclass(frozen=True)
class Move:
    """A crane and the point-to-point move its time response shows."""

    crane: Any
    distance: float
    max_velocity: float
    max_acceleration: float
    fs: float


def crane(rope_length: Any, rope_range: Any, vtol: Any, *, distance: Any, max_velocity: Any,
          max_acceleration: Any, fs: Any) -> tuple[Context, Move]:
    """Check a crane system: the mode is its pendulum, the box comes from the rope lengths.

    The rope-length range (default nominal +-25 %) sets the frequency box, undamped.
    """
    from inputshaping.crane import Crane2D

    with field("system.rope_length"):
        c = Crane2D(rope_length=rope_length)
    with field("box.rope_length"):
        lo, hi = ((0.75 * c.rope_length, 1.25 * c.rope_length) if rope_range is None else
                  check.interval("box.rope_length", rope_range))
    with field("vtol"):
        v = check.fraction("vtol", vtol)
    values = {}
    for name, value in (("distance", distance), ("max_velocity", max_velocity),
                        ("max_acceleration", max_acceleration), ("fs", fs)):
        with field(f"move.{name}"):
            values[name] = check.positive(name, value)
    f_range = (c.with_rope_length(hi).natural_frequency, c.with_rope_length(lo).natural_frequency)
    return Context(c.natural_frequency, 0.0, f_range, (0.0, 0.0), v), Move(c, **values)


def design_one(ctx: Context, spec: Mapping[str, Any], name: str) -> Any:
    """Design one shaper (``{"kind": ..., "params": {...}}``); errors name field `name`."""
    with field(f"{name}.kind"):
        kind = KINDS[check.choice("kind", spec.get("kind"), tuple(KINDS))]
    with field(name, [p.name for p in kind.params]):
        given = dict(spec.get("params") or {})
        # the page's band sliders are multiples of the mode frequency; the registry takes Hz
        for p in kind.params:
            if p.per_frequency and isinstance(given.get(p.name), int | float):
                given[p.name] = given[p.name] * ctx.frequency
        given = params(kind, given, ctx.frequency)
        return _build(kind, tuple(sorted(given.items())), ctx)


@functools.lru_cache(maxsize=DESIGN_CACHE)
def _build(kind: Kind, given: tuple[tuple[str, Any], ...], ctx: Context) -> Any:
    """Designs are pure and their results immutable: a slider move redesigns one shaper."""
    return kind.build(ctx, dict(given))


def design(ctx: Context, specs: Sequence[Mapping[str, Any]]) -> list[Any]:
    """Design each requested shaper for the context (at most the cap of :data:`LIMITS`)."""
    limited("shapers", len(specs), "shapers")
    return [design_one(ctx, spec, f"shapers[{i}]") for i, spec in enumerate(specs)]


def kind_of(spec: Mapping[str, Any]) -> Kind:
    """The catalog entry of a (checked) spec."""
    return KINDS[spec["kind"]]


def floats(values: ArrayLike) -> list[Any]:
    """An array as a JSON list, non-finite values as null."""
    a = np.asarray(values, dtype=float)
    if a.ndim > 1:
        return [floats(row) for row in a]
    return [x if math.isfinite(x) else None for x in np.atleast_1d(a).tolist()]


def _band(shaper: AnyShaper, ctx: Context, along: str, definition: str) -> dict[str, Any]:
    band = sensitivity.robust_band(shaper, ctx.frequency, ctx.damping, ctx.vtol, along=along,
                                   definition=definition, max_scale=BAND_MAX_SCALE)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in asdict(band).items()}


@dataclass(frozen=True)
class Grids:
    """Sizes of the curves and of the surface (checked against :data:`LIMITS`)."""

    curve: int
    surface_frequencies: int
    surface_dampings: int
    response_samples: int

    @classmethod
    def checked(cls, curve: Any, surface_frequencies: Any, surface_dampings: Any,
                response_samples: Any) -> Grids:
        """Check each size against its cap; the field names are the request's."""
        return cls(limited("grid.curve", curve, "curve_points"),
                   limited("grid.surface_frequencies", surface_frequencies,
                           "surface_frequencies"),
                   limited("grid.surface_dampings", surface_dampings, "surface_dampings"),
                   limited("grid.response_samples", response_samples, "response_samples"))


def _frequency_axis(ctx: Context, n: int) -> NDArray[np.float64]:
    return np.linspace(0.0, max(2.0 * ctx.frequency, 1.25 * ctx.frequency_range[1]), n)


def _damping_axis(ctx: Context, n: int) -> NDArray[np.float64]:
    top = min(0.95, max(2.0 * ctx.damping, 1.25 * ctx.damping_range[1], 0.1))
    return np.linspace(0.0, top, n)


def _scale_axis(ctx: Context, n: int) -> NDArray[np.float64]:
    top = 2.0 if ctx.damping == 0 else min(2.0, 0.999 / ctx.damping)
    return np.linspace(0.0, top, n)


def _response_window(ctx: Context, shapers: Sequence[AnyShaper]) -> float:
    """Long enough to show every shaped step end (to 1 %) and a few periods after it."""
    longest = max(settling_time(s, SETTLE_BAND) for s in shapers)
    return 1.25 * longest + 3.0 / ctx.frequency


def _shaped_step(shaper: AnyShaper, n: int, fs: float) -> NDArray[np.float64]:
    out = shaper.shape(np.ones(n), fs)
    out = np.asarray(out, dtype=float)[:n]
    return np.concatenate([out, np.full(n - out.size, out[-1])]) if out.size < n else out


def step_metrics(t: NDArray[np.float64], y: NDArray[np.float64]) -> dict[str, Any]:
    """Settling time (within :data:`SETTLE_BAND` of 1 for good) and overshoot of a step."""
    settle = time_to_settle(t, np.abs(y - 1.0), SETTLE_BAND)
    return {"settling_time": settle if math.isfinite(settle) else None,
            "overshoot": float(max(0.0, y.max() - 1.0))}


def _response(ctx: Context, shapers: Sequence[AnyShaper], samples: int) -> dict[str, Any]:
    """Shaped (and unshaped) step responses of the nominal mode, simulated by the library."""
    plant = SecondOrder(ctx.frequency, ctx.damping)
    window = _response_window(ctx, shapers)
    traces = []
    for i, s in enumerate([None, *shapers]):
        if s is None or s.fs is None:  # no rate of its own: sample the window
            fs, n = (samples - 1) / window, samples
        else:
            fs = float(s.fs)
            n = math.ceil(window * fs) + 1
        if n > LIMITS["response_samples"][1]:
            raise FieldError(f"shapers[{i - 1}]",
                             f"its step response needs {n} samples at fs={fs:g} Hz (cap "
                             f"{LIMITS['response_samples'][1]}): lower fs")
        command = np.ones(n) if s is None else _shaped_step(s, n, fs)
        t = np.arange(n) / fs
        y = plant.simulate(command, fs)
        traces.append({"name": "unshaped" if s is None else s.name, "time": floats(t),
                       "command": floats(command), "output": floats(y),
                       **step_metrics(t, y)})
    return {"kind": "step", "window": window, "traces": traces}


def _crane_response(shapers: Sequence[AnyShaper], move: Move) -> dict[str, Any]:
    """Trapezoidal moves, unshaped and shaped, on the nonlinear crane (the library's model)."""
    from inputshaping.commands import shape_velocity, trapezoidal_velocity
    from inputshaping.crane import simulate_crane, swing_tail

    runs = []
    f_swing = move.crane.natural_frequency
    for i, s in enumerate([None, *shapers]):
        own = s is not None and s.fs is not None
        fs = float(s.fs) if own else move.fs
        if fs < SAMPLES_PER_SWING * f_swing:
            raise FieldError(f"shapers[{i - 1}]" if own else "move.fs",
                             f"fs must be >= {SAMPLES_PER_SWING} x the pendulum frequency "
                             f"{f_swing:.4g} Hz, got {fs:g} Hz")
        with field("move" if s is None else f"shapers[{i - 1}]"):
            v = trapezoidal_velocity(move.distance, move.max_velocity, move.max_acceleration, fs)
            shaped = None if s is None else shape_velocity(v, s, fs)
        runs.append((s, fs, v if shaped is None else shaped.velocity, shaped))
    c = move.crane
    window = max(cmd.size / fs for _, fs, cmd, _ in runs) + swing_tail(c.rope_length, c.gravity)
    traces, tolerance = [], 0.0
    for i, (s, fs, cmd, shaped) in enumerate(runs):
        n = math.floor(window * fs) + 1
        if n > LIMITS["response_samples"][1]:
            raise FieldError("move.fs" if s is None else f"shapers[{i - 1}]",
                             f"the move needs {n} samples at fs={fs:g} Hz (cap "
                             f"{LIMITS['response_samples'][1]}): lower fs")
        r = simulate_crane(c, cmd, fs=fs, duration=window)
        tolerance = r.settle_tolerance
        traces.append({
            "name": "unshaped" if s is None else s.name, "time": floats(r.time),
            "command": floats(r.command[0]), "output": floats(r.angles[0]),
            "settling_time": r.settle_time if math.isfinite(r.settle_time) else None,
            "max_swing": r.max_swing_x, "residual_swing": r.residual_swing_x,
            "payload_overshoot": r.payload_overshoot,
            "distance_error": 0.0 if shaped is None else shaped.distance_error})
    return {"kind": "crane", "window": window, "settle_tolerance": tolerance,
            "traces": traces}


def _summary(shaper: AnyShaper, ctx: Context, response: Mapping[str, Any],
             definition: str) -> dict[str, Any]:
    box = Box(ctx.frequency_range, ctx.damping_range)
    costs = step_costs(shaper)
    return {
        "name": shaper.name,
        "n_impulses": shaper.n_impulses,  # None for a filter or a kernel
        "duration": shaper.duration,  # an IIR filter's: its step settled to 1e-9
        "kernel_degree": getattr(shaper, "degree", None),  # a smoother's polynomial
        "residual_nominal": float(sensitivity.residual_vibration(
            shaper, ctx.frequency, ctx.damping, definition=definition)),
        "band_frequency": _band(shaper, ctx, "frequency", definition),
        "band_diagonal": _band(shaper, ctx, "diagonal", definition),
        "robust_area_box": box.area(shaper, ctx.vtol, definition=definition),
        "worst_in_box": box.worst(shaper, definition=definition).vibration,
        "shaped_step": {"settling_1pct": costs.settling_1pct,
                        "settling_01pct": costs.settling_01pct, "overshoot": costs.overshoot,
                        "undershoot": costs.undershoot, "mean_delay": costs.mean_delay},
        "note": _note(shaper, costs.final),
        "response": {k: v for k, v in response.items()
                     if k not in {"name", "time", "command", "output"}},
    }


def _note(shaper: AnyShaper, final: float) -> str:
    """What a user must be told: a robust design's verdict, a DC gain that is not 1."""
    message = (getattr(shaper, "design", None) or {}).get("message")
    notes = [message] if isinstance(message, str) else []
    if abs(final - 1.0) > 1e-6:
        notes.append(f"DC gain {final:.6g}: the shaped command ends at {100 * final:.4g} % of "
                     "the commanded value (a crane move ends short or long)")
    return "; ".join(notes)


def _shape_picture(shaper: AnyShaper, frequencies: NDArray[np.float64]) -> dict[str, Any]:
    kernel = getattr(shaper, "kernel", None)  # a smoother's w(t) [1/s], in place of stems
    if kernel is not None:
        t = np.linspace(0.0, shaper.duration, KERNEL_POINTS)
        return {"kernel": {"times": floats(t), "values": floats(kernel(t))}}
    if is_impulse(shaper):
        return {"impulses": {"times": floats(shaper.times),
                             "amplitudes": floats(shaper.amplitudes)}}
    return {"frequency_response": {
        "frequency": floats(frequencies),
        "magnitude": floats(shaper.frequency_response(frequencies).magnitude)}}


def analyze(ctx: Context, specs: Sequence[Mapping[str, Any]], shapers: Sequence[AnyShaper],
            grids: Grids, *, selected: Any, move: Move | None = None,
            definition: Any = "auto") -> dict[str, Any]:
    """Everything the page plots and tabulates for the designed `shapers`.

    The time response is the step response of the nominal mode, or with `move` the crane's
    swing during a shaped trapezoidal move. `definition` is the residual vibration's (see
    :mod:`inputshaping.sensitivity`): "auto" is eq. (1) for impulse shapers, |H| for IIR ones.
    """
    with field("selected"):
        sel = check.integer("selected", selected, 0, len(shapers) - 1)
    with field("definition"):
        definition = check.choice("definition", definition, ("auto", "eq1", "ratio"))
    iir = [i for i, s in enumerate(shapers) if "eq1" not in s.definitions]
    if definition == "eq1" and iir:
        raise FieldError("definition", f"'eq1' is referred to the last impulse and "
                         f"shapers[{iir[0]}] is an IIR filter: use 'ratio' or 'auto'")
    f = _frequency_axis(ctx, grids.curve)
    s = _scale_axis(ctx, grids.curve)
    response = (_response(ctx, shapers, grids.response_samples) if move is None
                else _crane_response(shapers, move))
    surf_f = _frequency_axis(ctx, grids.surface_frequencies)
    surf_z = _damping_axis(ctx, grids.surface_dampings)
    surface = sensitivity.sensitivity_surface(shapers[sel], surf_f, surf_z,
                                              definition=definition)
    items = []
    for spec, shaper, trace in zip(specs, shapers, response["traces"][1:], strict=True):
        kind = kind_of(spec)
        items.append({
            "kind": kind.name, "family": kind.family, "label": kind.label,
            "shaper": schema.to_dict(shaper),
            "metrics": _summary(shaper, ctx, trace, definition),
            "frequency_curve": floats(sensitivity.sensitivity_curve(
                shaper, f, ctx.damping, definition=definition).vibration),
            "diagonal_curve": floats(sensitivity.diagonal_curve(
                shaper, ctx.frequency, ctx.damping, s, definition=definition).vibration),
            **_shape_picture(shaper, f),
        })
    return {
        "nominal": {"frequency": ctx.frequency, "damping": ctx.damping},
        "box": {"frequency": list(ctx.frequency_range), "damping": list(ctx.damping_range)},
        "vtol": ctx.vtol,
        "definition": definition,
        "frequency": floats(f),
        "scale": floats(s),
        "shapers": items,
        "surface": {"shaper": sel, "name": shapers[sel].name, "frequency": floats(surf_f),
                    "damping": floats(surf_z), "vibration": floats(surface.vibration.T)},
        "response": response,
    }
