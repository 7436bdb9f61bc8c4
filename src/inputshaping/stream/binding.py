"""The one loader of the C library's cffi binding, with its dtype tables and status codes.

Every Python module that calls compiled code (the streams of this package, the batch crane
integrator) gets the extension ``inputshaping._ishape_c`` from :func:`load`, so there is one
import, one cached failure reason and one way to hand numpy arrays to C.

:class:`CStatus` names every ``ishape_status`` of ``c/include/ishape.h`` (a test reads the
header and checks that the two lists agree), and :func:`raise_for` turns a failing one into a
:class:`~inputshaping.ParameterError` whose message says what the code means.
"""

from __future__ import annotations

import enum
import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check

__all__ = ["CTYPE", "DTYPES", "SUFFIX", "CStatus", "available", "describe", "load", "pointer",
           "raise_for"]

DTYPES = ("float64", "float32")
# the C library's type suffix and C type of each precision
SUFFIX = {"float64": "f64", "float32": "f32"}
CTYPE = {"float64": "double", "float32": "float"}


class CStatus(enum.IntEnum):
    """The C library's ``ishape_status`` codes (0 = ok, negative = error), by their header names.

    Parameters
    ----------
    value : int
        A code as a C function returns it: ``CStatus(-4)`` is ``ERR_NONFINITE``.
    names, module, qualname, type, start, boundary
        :class:`enum.Enum`'s functional API, not used here.

    Examples
    --------
    >>> from inputshaping.stream import CStatus, describe
    >>> CStatus(-11).name, describe(-11)[:25]
    ('ERR_RANGE', 'done, but a scheduling in')
    """

    OK = 0
    ERR_NULL = -1
    ERR_COUNT = -2
    ERR_DELAYS = -3
    ERR_NONFINITE = -4
    ERR_BUFFER = -5
    ERR_A0 = -6
    ERR_STEADY = -7
    ERR_UNSTABLE = -8
    ERR_OVERFLOW = -9
    ERR_BOUNDS = -10
    ERR_RANGE = -11


_MEANING = {
    CStatus.OK: "ok",
    CStatus.ERR_NULL: "a NULL pointer",
    CStatus.ERR_COUNT: "a tap, section or cell count out of range",
    CStatus.ERR_DELAYS: "delays not strictly increasing or too long",
    CStatus.ERR_NONFINITE: "a non-finite value",
    CStatus.ERR_BUFFER: "a buffer too small",
    CStatus.ERR_A0: "a section with a0 != 1",
    CStatus.ERR_STEADY: "a section with a pole at z = 1 (no steady state for x0 != 0)",
    CStatus.ERR_UNSTABLE: "a section with a pole on or outside the unit circle "
                          "(pass allow_unstable=True)",
    CStatus.ERR_OVERFLOW: "an output or the state overflowed",
    CStatus.ERR_BOUNDS: "table edges not finite and strictly increasing, or tol < 0",
    CStatus.ERR_RANGE: "done, but a scheduling input or a delay was outside its range or NaN "
                       "(clamped)",
}


def describe(status: int) -> str:
    """What a C status code means, in words (the code itself for an unknown one)."""
    try:
        return _MEANING[CStatus(status)]
    except ValueError:
        return f"unknown status {status}"


def raise_for(status: int, what: str, ok: tuple[int, ...] = (CStatus.OK,)) -> None:
    """Raise :class:`~inputshaping.ParameterError` ``"<what>: <meaning>"`` unless status is ok."""
    if status not in ok:
        raise check.ParameterError(f"{what}: {describe(status)}")


@functools.cache
def load() -> tuple[Any, str]:
    """The cffi extension module and ``""``, or None and the reason it cannot be imported."""
    try:
        from inputshaping import _ishape_c
    except ImportError as exc:
        return None, str(exc)
    return _ishape_c, ""


def available() -> bool:
    """Whether the C extension ``inputshaping._ishape_c`` can be imported."""
    return load()[0] is not None


# the cffi array type of each dtype; looked up by the dtype itself: str(dtype) costs ~4 us,
# more than the C call of a short block
_ARRAY = {np.dtype(np.uint32): "uint32_t[]", **{np.dtype(d): f"{c}[]" for d, c in CTYPE.items()}}


def pointer(ffi: Any, a: NDArray[Any]) -> Any:
    """A C pointer to the contiguous array `a` (uint32, float64 or float32), without a copy."""
    return ffi.from_buffer(_ARRAY[a.dtype], a)
