"""The shapers the designer offers: their parameters (for the page's controls) and builders.

Each kind designs its shaper for the system of the request (:class:`Context`) with the library's
own design function; the parameter ranges here only size the page's sliders, the design
functions check the values.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

from inputshaping import _validation as check


@dataclass(frozen=True)
class Context:
    """What every design may use: the nominal mode, the uncertainty box and the tolerance."""

    frequency: float
    damping: float
    frequency_range: tuple[float, float]
    damping_range: tuple[float, float]
    vtol: float


@dataclass(frozen=True)
class Param:
    """One design parameter and the range of its slider."""

    name: str
    label: str
    type: str
    default: float | int
    low: float
    high: float
    step: float


@dataclass(frozen=True)
class Kind:
    """A shaper the page can design."""

    name: str
    label: str
    family: str
    params: tuple[Param, ...]
    build: Callable[[Context, Mapping[str, Any]], Any]

    def describe(self) -> dict[str, Any]:
        """The kind as JSON for the page (without the builder)."""
        return {"name": self.name, "label": self.label, "family": self.family,
                "params": [asdict(p) for p in self.params]}


_VTOL = Param("vtol", "hump height V_tol", "float", 0.05, 0.01, 0.2, 0.005)


def _zv_family(n: int) -> Callable[[Context, Mapping[str, Any]], Any]:
    def build(c: Context, _: Mapping[str, Any]) -> Any:
        from inputshaping.impulse import zv_n

        return zv_n(c.frequency, c.damping, n)

    return build


def _ei(c: Context, p: Mapping[str, Any]) -> Any:
    from inputshaping.impulse import ei

    return ei(c.frequency, c.damping, vtol=p["vtol"], humps=p["humps"])


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("zv", "ZV", "impulse", (), _zv_family(1)),
    Kind("zvd", "ZVD", "impulse", (), _zv_family(2)),
    Kind("zvdd", "ZVDD", "impulse", (), _zv_family(3)),
    Kind("ei", "EI (1-3 humps)", "impulse",
         (_VTOL, Param("humps", "humps", "int", 1, 1, 3, 1)), _ei),
)}


def params(kind: Kind, given: Mapping[str, Any]) -> dict[str, Any]:
    """The kind's parameters: defaults overridden by `given`; unknown names are an error."""
    names = [p.name for p in kind.params]
    unknown = sorted(set(given) - set(names))
    if unknown:
        allowed = ", ".join(names) or "none"
        raise check.ParameterError(
            f"unknown parameter(s) {', '.join(map(repr, unknown))} for {kind.name!r} "
            f"(allowed: {allowed})")
    return {p.name: given.get(p.name, p.default) for p in kind.params}
