"""The shapers the designer offers: the registry of :mod:`inputshaping.designs`.

Each kind designs its shaper for the system of the request (:class:`Context`) with the library's
own design function; the parameter ranges only size the page's sliders, the design functions
check the values. The page, the CLI and robust() read the one registry.
"""

from __future__ import annotations

from inputshaping.designs import (
    DESIGNS,
    ROBUST_MAX_DAMPING,
    ROBUST_MAX_RATIO,
    ROBUST_MIN_VTOL,
    Context,
    Design,
    Param,
    params,
)

__all__ = ["KINDS", "ROBUST_MAX_DAMPING", "ROBUST_MAX_RATIO", "ROBUST_MIN_VTOL", "Context",
           "Kind", "Param", "params"]

#: a shaper the page can design (a registry row)
Kind = Design
#: the page's kinds: the registry itself, so the page lists exactly the library's designs
KINDS = DESIGNS
