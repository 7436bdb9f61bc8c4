"""Sample-by-sample shaping, as a motion controller runs it: one API, two backends.

:class:`StreamShaper` runs a digital impulse shaper (integer delays and gains) or a cascade of
second-order sections on a command that arrives sample by sample or block by block. Its state
carries over between calls, so a command split into pieces gives the same output as in one go.

Backends:

* ``"python"``: the reference, in numpy. A digital shaper accumulates ``gains[k] * x[n -
  delays[k]]`` in tap order starting from zero (as :meth:`DigitalShaper.shape` does); an SOS
  cascade is ``scipy.signal.sosfilt`` (direct form II transposed).
* ``"c"``: the C99 library of ``c/`` through its cffi binding ``inputshaping._ishape_c``, built
  by the package's own build. In float64 it gives the reference's results bit for bit.
* ``"auto"``: the C backend when the extension is importable, else the Python reference, with
  one :class:`BackendWarning` per process saying so.

``dtype="float32"`` runs the single-precision variants (coefficients and samples rounded to
float32, arithmetic in float32), the precision of many motion controllers.

Both backends share these rules of the C library (``c/include/ishape.h``):

* **Subnormal flush.** Counted from the start or :meth:`StreamShaper.reset` and carried across
  calls, after every 1024th sample (:data:`~inputshaping.stream.FLUSH_INTERVAL`) a section
  whose state ``(z0, z1)`` is not zero but has both entries below the smallest normal number of
  the dtype in magnitude (2.2e-308 in float64, 1.2e-38 in float32) gets the state ``(+0, +0)``.
  Without it, silence after any input leaves the state cycling near the smallest subnormal
  forever, 15-75x slower; with it a state spends at most 1024 samples there. Results equal
  ``scipy.signal.sosfilt`` until a state falls that low.
* **Stability.** A section with a pole on or outside the unit circle (``|a2| >= 1`` or
  ``|a1| >= 1 + a2``, on the coefficients in the dtype) is refused unless
  ``allow_unstable=True``.
* **Channels.** ``channels=N`` shapes N axes at once: arrays of shape ``(samples, N)``, one
  state per channel, every channel equal bit for bit to a one-channel stream of its column
  (the C backend runs them in one call, ``ishape_*_process_multi``, four channels in lockstep).
* **Non-finite values.** :meth:`StreamShaper.process` refuses non-finite input with a
  :class:`ParameterError` before touching the state. Once the state has overflowed (finite input
  into an unstable filter), every later output is non-finite until :meth:`StreamShaper.reset`.
  :meth:`StreamShaper.process_checked` reports both through a :class:`StreamStatus`, as the C
  library's ``process_checked`` does for firmware.
"""

from __future__ import annotations

import enum
import functools
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.protocol import AnyShaper, require_shaper
from inputshaping.stream import binding, reference

__all__ = ["BackendWarning", "StreamShaper", "StreamStatus", "c_backend_available",
           "sections_engine", "taps_engine"]

BACKENDS = ("auto", "python", "c")
_F32_MAX = float(np.finfo(np.float32).max)


class StreamStatus(enum.IntEnum):
    """What :meth:`StreamShaper.process_checked` found: the C library's status codes.

    ``OK`` (0): every input, output and state value is finite. ``NONFINITE`` (-4): the block
    holds a NaN or infinite sample (or one beyond float32's range with ``dtype="float32"``);
    nothing was done, state and output unchanged. ``OVERFLOW`` (-9): the block was shaped, but an
    output or the state overflowed; call :meth:`StreamShaper.reset` before going on.

    Parameters
    ----------
    value : int
        A status code, as the C library returns it: ``StreamStatus(-4)`` is ``NONFINITE``.
    names, module, qualname, type, start, boundary
        :class:`enum.Enum`'s functional API, not used here.

    Examples
    --------
    >>> import numpy as np
    >>> import inputshaping as ish
    >>> s = ish.StreamShaper(ish.zv(4.0), fs=1000.0, backend="python")
    >>> out = np.empty(3)
    >>> s.process_checked(np.array([1.0, np.nan, 1.0]), out) is ish.StreamStatus.NONFINITE
    True
    """

    OK = 0
    NONFINITE = -4
    OVERFLOW = -9


# the status of each C code, looked up without the enum's call (1 us, a short block's cost)
_STATUS = {int(status): status for status in StreamStatus}


class BackendWarning(UserWarning):
    """``backend="auto"`` could not load the C extension and runs the Python reference."""


@functools.cache
def _warn_fallback(reason: str) -> None:
    """Warn once per process (per reason) that ``backend="auto"`` fell back to Python."""
    warnings.warn(f"inputshaping: the C extension is not available ({reason}); "
                  "StreamShaper runs the Python reference", BackendWarning, stacklevel=4)


def c_backend_available() -> bool:
    """Whether the C extension ``inputshaping._ishape_c`` can be imported."""
    return binding.available()


def _check_shape(a: NDArray[Any], channels: int | None) -> None:
    """1-D samples, or ``(samples, channels)`` for a multi-channel stream."""
    if channels is None and a.ndim != 1:
        raise check.ParameterError(f"x must be 1-dimensional, got shape {a.shape}")
    if channels is not None and (a.ndim != 2 or a.shape[1] != channels):
        raise check.ParameterError(f"x must have shape (samples, {channels}), got {a.shape}")


def _samples(x: ArrayLike, dtype: np.dtype[Any], channels: int | None = None) -> NDArray[Any]:
    """`x` as a contiguous array in `dtype` (no copy when it already is one).

    A conversion from another dtype checks that every sample is finite (and within float32's
    range for float32); an array already in `dtype` is checked by :func:`_require_finite` or
    by the C library's ``process_checked``.
    """
    a = np.asarray(x)
    _check_shape(a, channels)
    if a.dtype == dtype:
        return np.ascontiguousarray(a)
    a = check.finite_array("x", a)
    if dtype == np.float32 and a.size and np.max(np.abs(a)) > _F32_MAX:
        raise check.ParameterError(f"x must be within +-{_F32_MAX:.6g} in float32")
    return np.ascontiguousarray(a, dtype=dtype)


def _require_finite(a: NDArray[Any]) -> None:
    """Raise unless every sample of `a` is finite."""
    # a finite sum proves every sample finite (NaN and inf propagate); only an overflowing
    # sum needs the element-wise check
    with np.errstate(over="ignore", invalid="ignore"):
        total = a.sum()
    if not np.isfinite(total) and not np.all(np.isfinite(a)):
        raise check.ParameterError("x must contain only finite numbers")


class _PythonDigital:
    def __init__(self, delays: NDArray[np.int64], gains: NDArray[Any]) -> None:
        self._delays = delays
        self._gains = gains
        self._history = np.zeros(int(delays[-1]), dtype=gains.dtype)

    def reset(self, x0: Any) -> None:
        self._history[:] = x0

    def process(self, x: NDArray[Any]) -> NDArray[Any]:
        m, n = self._history.size, x.size
        buf = np.concatenate([self._history, x])
        y = np.zeros(n, dtype=x.dtype)
        with np.errstate(over="ignore", invalid="ignore"):   # IEEE results, as the C library
            for g, d in zip(self._gains, self._delays, strict=True):
                y += g * buf[m - d:m - d + n]
        self._history = buf[n:].copy()
        return y

    def state_finite(self) -> bool:
        # the history holds only inputs, which process_checked has found finite
        return True


class _PythonSos:
    def __init__(self, sos: NDArray[Any]) -> None:
        self._sos = sos
        self._zi = np.zeros((sos.shape[0], 2), dtype=sos.dtype)
        self._phase = 0         # samples since the last flush check point

    def reset(self, x0: Any) -> None:
        self._zi = reference.steady_state(self._sos, x0)
        self._phase = 0

    def process(self, x: NDArray[Any]) -> NDArray[Any]:
        zi = self._zi.copy()
        y = x
        for c, z in zip(self._sos, zi, strict=True):
            y = reference.section_flushed(c, y, z, self._phase)
        self._zi = zi
        self._phase = (self._phase + x.size) % reference.FLUSH_INTERVAL
        return y

    def state_finite(self) -> bool:
        return bool(np.all(np.isfinite(self._zi)))


class _PythonChannels:
    """One reference filter per channel, each shaping its column of ``(samples, channels)``."""

    def __init__(self, filters: list[Any]) -> None:
        self._filters = filters

    def reset(self, x0: Any) -> None:
        for f in self._filters:
            f.reset(x0)

    def process(self, x: NDArray[Any]) -> NDArray[Any]:
        return np.stack([f.process(np.ascontiguousarray(x[:, c]))
                         for c, f in enumerate(self._filters)], axis=1)

    def state_finite(self) -> bool:
        return all(f.state_finite() for f in self._filters)


def _python_impl(channels: int | None, make: Any) -> Any:
    """One reference filter, or one per channel."""
    return make() if channels is None else _PythonChannels([make() for _ in range(channels)])


class _CFilter:
    """Instances of the C library, one per channel sharing the coefficients; owns the memory."""

    def __init__(self, kind: str, dtype: str, coefficients: tuple[NDArray[Any], ...],
                 state_len: int, trailing: tuple[int, ...] = (), *,
                 allow_unstable: bool = False, channels: int = 1) -> None:
        module = binding.load()[0]
        self._ffi, lib = module.ffi, module.lib
        suffix = binding.SUFFIX[dtype]
        self._array = f"{binding.CTYPE[dtype]}[]"
        self._keep = coefficients
        self._channels = channels
        self._state = np.zeros((channels, state_len), dtype=dtype)
        self._s = self._ffi.new(f"ishape_{kind}_{suffix}[]", channels)
        self._step = getattr(lib, f"ishape_{kind}_step_{suffix}")
        self._process = getattr(lib, f"ishape_{kind}_process_{suffix}")
        self._multi = getattr(lib, f"ishape_{kind}_process_multi_{suffix}")
        self._reset = getattr(lib, f"ishape_{kind}_reset_{suffix}")
        self._checked = getattr(lib, f"ishape_{kind}_process_checked_{suffix}")
        unstable = "_unstable" if allow_unstable else ""
        init = getattr(lib, f"ishape_{kind}_init{unstable}_{suffix}")
        buffers = [binding.pointer(self._ffi, c) for c in coefficients]
        # init(instance, coefficient buffers..., their length, state, trailing sizes...)
        for c in range(channels):
            state = binding.pointer(self._ffi, self._state[c])
            status = init(self._s + c, *buffers, coefficients[0].shape[0], state, *trailing)
            binding.raise_for(status, "the C library rejected the shaper")

    def reset(self, x0: Any) -> None:
        for c in range(self._channels):
            binding.raise_for(self._reset(self._s + c, x0), f"cannot reset to x0 = {float(x0):g}")

    def step(self, x: float) -> float:
        return float(self._step(self._s, x))

    def process(self, x: NDArray[Any], out: NDArray[Any]) -> None:
        """Shape `x` (contiguous, finite, in the dtype) into `out` (checked by the caller)."""
        xs, ys = self._ffi.from_buffer(self._array, x), self._ffi.from_buffer(self._array, out)
        if x.ndim == 2:
            self._multi(self._s, self._channels, xs, ys, x.shape[0])
        else:
            self._process(self._s, xs, ys, x.size)

    def state_finite(self) -> bool:
        return bool(np.all(np.isfinite(self._state)))

    def process_checked(self, x: NDArray[Any], out: NDArray[Any]) -> int:
        """The C library's ``process_checked`` of one channel: its status code."""
        return int(self._checked(self._s, self._ffi.from_buffer(self._array, x),
                                 self._ffi.from_buffer(self._array, out), x.size))


def _as_filter(shaper: AnyShaper, fs: float | None, method: str) -> Any:
    """The sampled shaper that runs: ``sampled`` at `fs` (or the shaper's own rate)."""
    shaper = require_shaper(shaper, "StreamShaper")
    method = check.choice("method", method, ("split", "round"))
    rate = shaper.fs if fs is None else fs
    if rate is None:
        raise check.ParameterError(
            f"fs is required to stream {type(shaper).__name__} (it has no rate of its own)")
    # the impulse kind's own placement; the sampled kinds are already on their grid
    return shaper.sampled(rate) if method == "split" else shaper.sampled(rate, method=method)


def taps_engine(shaper: Any, dtype: np.dtype[Any], backend: str, *, channels: int | None,
                block: int, allow_unstable: bool = False) -> tuple[str, Any]:
    """The engine that streams a digital shaper's taps: ``("digital", engine)``.

    What :meth:`~inputshaping.DigitalShaper.stream_engine` answers (`allow_unstable` does not
    apply to taps). The C ring buffer holds ``max_delay + block`` samples.
    """
    name = str(dtype)
    gains = np.asarray(shaper.gains, dtype=dtype)
    if not np.all(np.isfinite(gains)):
        raise check.ParameterError(f"gains must be finite in {name}")
    if backend == "c":
        delays = np.asarray(shaper.delays, dtype=np.uint32)
        state_len = shaper.max_delay + block
        return "digital", _CFilter("digital", name, (delays, gains), state_len, (state_len,),
                                   channels=channels or 1)
    delays = np.asarray(shaper.delays)
    return "digital", _python_impl(channels, lambda: _PythonDigital(delays, gains))


def sections_engine(shaper: Any, dtype: np.dtype[Any], backend: str, *,
                    channels: int | None, block: int = 256,
                    allow_unstable: bool = False) -> tuple[str, Any]:
    """The engine that streams second-order sections: ``("sos", engine)``.

    What :meth:`~inputshaping.SosShaper.stream_engine` answers (`block` does not apply to
    sections). A section with a pole on or outside the unit circle is refused unless
    `allow_unstable`.
    """
    name = str(dtype)
    sos = np.array(shaper.sos, dtype=dtype, order="C")
    if not np.all(np.isfinite(sos)):
        raise check.ParameterError(f"sos must be finite in {name}")
    bad = reference.unstable_sections(sos)
    if bad.size and not allow_unstable:
        raise check.ParameterError(
            f"sos section {bad[0]} has a pole on or outside the unit circle in {name} "
            "(|a2| < 1 and |a1| < 1 + a2 are needed); pass allow_unstable=True to run "
            "it anyway")
    if backend == "c":
        return "sos", _CFilter("sos", name, (sos,), 2 * sos.shape[0],
                               allow_unstable=bool(allow_unstable), channels=channels or 1)
    return "sos", _python_impl(channels, lambda: _PythonSos(sos))


class StreamShaper:
    """Stream a command through a shaper, sample by sample or block by block.

    Parameters
    ----------
    shaper : Shaper, DigitalShaper, SosShaper or Smoother
        Any shaper: what runs is its ``sampled(fs)`` (an impulse shaper discretized with
        `method`, a smoother's FIR), whose ``stream_engine`` builds the backend's filter.
    fs : float, optional
        Sampling rate in Hz, > 0. Required for a shaper without a rate of its own (a
        :class:`Shaper`, a :class:`Smoother`); for the others it must equal the shaper's own
        rate if given.
    backend : {"auto", "python", "c"}
        ``"python"`` the numpy/scipy reference, ``"c"`` the C library (a
        :class:`ParameterError` if its extension is not built), ``"auto"`` the C library when
        available, else the reference with one :class:`BackendWarning` per process.
    dtype : {"float64", "float32"}
        Precision of the coefficients, the state and the arithmetic.
    method : {"split", "round"}
        How an impulse shaper is put on the sample grid (see :func:`discretize`); another kind
        takes only the default (``"round"`` is a TypeError from its ``sampled``).
    block : int, optional
        C backend, digital shaper: samples per pass of ``process`` (the ring buffer holds
        ``max_delay + block`` samples), 1 <= block <= 65536.
    allow_unstable : bool, optional
        Run an SOS cascade with a section whose poles are on or outside the unit circle
        (refused by default, as by the C library's init; see the module notes).
    channels : int, optional
        Shape this many channels (axes) at once, 1 <= channels <= 1024: :meth:`process`
        then takes and returns arrays of shape ``(samples, channels)`` and :meth:`step` a
        vector of `channels` samples; each channel has its own state and equals, bit for bit,
        a one-channel stream of its column. Default: one channel, 1-D arrays.

    Examples
    --------
    >>> import numpy as np
    >>> import inputshaping as ish
    >>> s = ish.StreamShaper(ish.zv(4.0), fs=1000.0, backend="python")
    >>> y = s.process(np.ones(200))
    >>> float(y[0]), float(y[199])
    (0.5, 1.0)
    """

    def __init__(self, shaper: AnyShaper, fs: float | None = None, backend: str = "auto", *,
                 dtype: str = "float64", method: str = "split", block: int = 256,
                 allow_unstable: bool = False, channels: int | None = None) -> None:
        backend = check.choice("backend", backend, BACKENDS)
        self._channels = None if channels is None else check.integer("channels", channels, 1,
                                                                     1024)
        self._dtype = np.dtype(check.choice("dtype", str(np.dtype(dtype)), binding.DTYPES))
        block = check.integer("block", block, 1, 65536)
        self._filter = _as_filter(shaper, fs, method)
        if backend == "c" and not c_backend_available():
            raise check.ParameterError(
                f"backend 'c' needs the C extension, which cannot be loaded: {binding.load()[1]}")
        if backend == "auto":
            backend = "c" if c_backend_available() else "python"
            if backend == "python":
                _warn_fallback(binding.load()[1])
        self._backend = backend
        self._kind, self._impl = self._filter.stream_engine(
            self._dtype, backend, channels=self._channels, block=block,
            allow_unstable=allow_unstable)
        # what process() compares a block with, once per call: the trailing shape of x, and
        # whether the C library checks the samples (one channel: its process_checked)
        self._shape = () if self._channels is None else (self._channels,)
        self._c_checks = backend == "c" and self._channels is None

    @property
    def backend(self) -> str:
        """The backend in use: ``"python"`` or ``"c"``."""
        return self._backend

    @property
    def dtype(self) -> np.dtype[Any]:
        """The precision of the samples and the arithmetic."""
        return self._dtype

    @property
    def channels(self) -> int | None:
        """The channel count, or None for a one-channel stream of 1-D arrays."""
        return self._channels

    @property
    def kind(self) -> str:
        """``"digital"`` (impulse taps) or ``"sos"`` (second-order sections)."""
        return self._kind

    @property
    def filter(self) -> Any:
        """What runs: the :class:`DigitalShaper` or the SOS shaper."""
        return self._filter

    def reset(self, x0: float = 0.0) -> None:
        """Start at rest at the command `x0` (finite): the state becomes its steady state.

        The next outputs are then ``dc_gain * x0`` while the input stays at `x0`, so a shaper
        switched on in the middle of a held command does not jump.
        """
        value = check.finite("x0", x0)
        if self._dtype == np.float32 and abs(value) > _F32_MAX:
            raise check.ParameterError(f"x0 must be within +-{_F32_MAX:.6g} in float32")
        self._impl.reset(self._dtype.type(value))

    def step(self, x: Any) -> Any:
        """Shape one sample; returns the output sample (a vector of them with `channels`)."""
        if self._channels is not None:
            return self.process(np.asarray(x, dtype=float)[None, :])[0]
        value = check.finite("x", x)
        if self._dtype == np.float32 and abs(value) > _F32_MAX:
            raise check.ParameterError(f"x must be within +-{_F32_MAX:.6g} in float32")
        value = self._dtype.type(value)
        if self._backend == "c":
            return self._impl.step(value)
        return float(self._impl.process(np.array([value], dtype=self._dtype))[0])

    def _ready(self, x: Any) -> bool:
        """Whether `x` is already a contiguous array of the dtype and shape (used as it is)."""
        return (type(x) is np.ndarray and x.dtype == self._dtype and x.shape[1:] == self._shape
                and x.ndim == len(self._shape) + 1 and x.flags.c_contiguous)

    def _check_out(self, out: Any, samples: NDArray[Any]) -> None:
        if not (isinstance(out, np.ndarray) and out.dtype == self._dtype
                and out.shape == samples.shape and out.flags.c_contiguous
                and out.flags.writeable):
            raise check.ParameterError(
                f"out must be a writable contiguous {self._dtype} array of shape "
                f"{samples.shape}")
        # two arrays that each own their memory cannot overlap: np.may_share_memory (~0.7 us)
        # is asked only about views
        if (out is not samples and not (out.flags.owndata and samples.flags.owndata)
                and np.may_share_memory(out, samples) and samples.size
                and out.ctypes.data != samples.ctypes.data):
            raise check.ParameterError("out must be x itself or not overlap it")

    def process(self, x: ArrayLike, out: NDArray[Any] | None = None) -> NDArray[Any]:
        """Shape a block of samples; returns an array of the same length in :attr:`dtype`.

        The result equals calling :meth:`step` on each sample in turn.

        Parameters
        ----------
        x : array_like
            1-D block of finite samples; ``(samples, channels)`` with `channels`.
        out : numpy.ndarray, optional
            Where to write the result: a writable C-contiguous array of :attr:`dtype` and
            the shape of `x`; it may be `x` itself (in place), not a shifted view of it.
            Saves allocating the output when streaming block after block.

        Returns
        -------
        numpy.ndarray
            The shaped block (`out` when given).
        """
        samples = x if self._ready(x) else _samples(x, self._dtype, self._channels)
        if out is not None:
            self._check_out(out, samples)
        if samples.size == 0:
            return samples if out is None else out
        if self._c_checks:
            y = np.empty(samples.shape, self._dtype) if out is None else out
            # NONFINITE leaves state and y untouched; OVERFLOW is IEEE arithmetic, as process
            if _STATUS[self._impl.process_checked(samples, y)] is StreamStatus.NONFINITE:
                raise check.ParameterError("x must contain only finite numbers")
            return y
        _require_finite(samples)
        if self._backend == "c":
            y = np.empty(samples.shape, self._dtype) if out is None else out
            self._impl.process(samples, y)
            return y
        y = self._impl.process(samples)
        if out is None:
            return y
        out[...] = y
        return out

    def process_checked(self, x: ArrayLike, out: NDArray[Any]) -> StreamStatus:
        """Shape a block into `out` and report non-finite values, as firmware would.

        Unlike :meth:`process`, a NaN or infinite sample is no error: the block is refused as a
        whole (state and `out` unchanged) and the status says so, so the caller can hold its
        last output or reset. The C backend calls the library's ``process_checked``.

        Parameters
        ----------
        x : array_like
            1-D block of samples; ``(samples, channels)`` with `channels`.
        out : numpy.ndarray
            A writable C-contiguous array of :attr:`dtype` and the shape of `x`; it may be
            `x` itself (in place).

        Returns
        -------
        StreamStatus
            ``OK``, ``NONFINITE`` (nothing done) or ``OVERFLOW`` (done; an output or the state
            is not finite: :meth:`reset` before going on).

        Examples
        --------
        >>> import numpy as np
        >>> import inputshaping as ish
        >>> s = ish.StreamShaper(ish.zv(4.0), fs=1000.0, backend="python")
        >>> y = np.zeros(3)
        >>> s.process_checked(np.array([1.0, np.nan, 1.0]), y).name
        'NONFINITE'
        """
        if self._ready(x):
            samples = x
        else:
            a = np.asarray(x)
            _check_shape(a, self._channels)
            with np.errstate(over="ignore", invalid="ignore"):   # out of float32 range: inf
                samples = np.ascontiguousarray(a, dtype=self._dtype)
        self._check_out(out, samples)
        if self._c_checks:
            return _STATUS[self._impl.process_checked(samples, out)]
        if not np.all(np.isfinite(samples)):
            return StreamStatus.NONFINITE
        if samples.size and self._backend == "c":
            self._impl.process(samples, out)
        elif samples.size:
            out[...] = self._impl.process(samples)
        if not (np.all(np.isfinite(out)) and self._impl.state_finite()):
            return StreamStatus.OVERFLOW
        return StreamStatus.OK
