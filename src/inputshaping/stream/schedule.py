"""Streaming a schedule table and time-varying delays, as the C runtime runs them.

:class:`ScheduleStream` runs a :class:`~inputshaping.Schedule` sample by sample from a
scheduling input (the C library's ``ishape_sched_*`` and ``ishape_sched_sos_*``);
:class:`TimeVaryingStream` runs an impulse shaper whose delays change every sample, with linear
fractional-delay interpolation (``ishape_tv_*``). Each has the backends of
:class:`~inputshaping.StreamShaper`: ``"python"`` (the numpy reference) and ``"c"``; in float64
they agree bit for bit.

Rules (the C header ``c/include/ishape.h`` states them for firmware):

* **Lookup.** The cell of a value v is that of :meth:`Schedule.cell_index` (``low <= v <
  high``, the top edge to the last cell). Unlike it, a value outside the variable range is no
  error in a stream: it takes the first or last cell, a NaN keeps the current one, and
  :attr:`ScheduleStream.out_of_range` says so for the last block.
* **Impulse tables** share one history of past inputs (sized for the longest cell) and switch
  by :meth:`Schedule.shape`'s policies: ``"steady"`` looks the cell up only where the command
  has changed by at most `tol` per sample over the longest cell's delay (the command counting
  as 0 before the start), ``"immediate"`` at every sample. The first sample after a reset
  always looks its cell up. With ``tol = 1e-12 * max|command|`` and the command held at its
  end for the longest delay, the output is :meth:`Schedule.shape`'s, bit for bit; a stream
  cannot know the whole command's peak, hence the explicit tolerance.
* **IIR tables** switch at every sample, with the ``"history"`` state hand-over of
  :func:`inputshaping.tvshaping.switch_sos` (each section's state rebuilt from its last two
  inputs and outputs), the cascades first scaled to unit DC gain per section and padded to one
  section count as switch_sos does; between switches each cell runs as
  :class:`StreamShaper` (with its subnormal flush).
* **Time-varying delays.** With delay D = m + f samples (m integer, 0 <= f < 1) a tap reads
  ``x[n - m] + f (x[n - m - 1] - x[n - m])``; delays are clamped to ``[0, buffer - 2]`` (a NaN
  to 0), flagged by :attr:`TimeVaryingStream.out_of_range`. The distance-keeping scale of
  :meth:`TimeVaryingShaper.shape` needs the whole move and is not applied.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.schedule.table import filtered
from inputshaping.stream import binding, reference

__all__ = ["ScheduleStream", "TimeVaryingStream"]

POLICIES = ("steady", "immediate")
_MAX_BUFFER = 1 << 26           # samples of history a stream may allocate (512 MiB in float64)


def _backend(backend: str) -> str:
    backend = check.choice("backend", backend, ("python", "c"))
    if backend == "c" and not binding.available():
        raise check.ParameterError(
            f"backend 'c' needs the C extension, which cannot be loaded: {binding.load()[1]}")
    return backend


def _raise_for(status: int, what: str) -> None:
    binding.raise_for(status, what, ok=(binding.CStatus.OK, binding.CStatus.ERR_RANGE))


def _lookup(bounds: NDArray[Any], v: NDArray[Any]) -> tuple[NDArray[np.int64], bool]:
    """Cells of v (-1 for NaN, clamped outside the range) and whether any was outside."""
    with np.errstate(invalid="ignore"):
        outside = ~((v >= bounds[0]) & (v <= bounds[-1]))
        cells = np.searchsorted(bounds[1:-1], v, side="right").astype(np.int64)
    cells[np.isnan(v)] = -1
    return cells, bool(outside.any())


def _hold(cells: NDArray[np.int64], current: int) -> NDArray[np.int64]:
    """Forward-fill: each -1 takes the cell before it (`current` before the block)."""
    at = np.maximum.accumulate(np.where(cells >= 0, np.arange(cells.size), -1))
    return np.where(at >= 0, cells[np.maximum(at, 0)], current)


class _PythonTable:
    """The reference of ``ishape_sched_*``: digital cells on one shared history."""

    def __init__(self, cells: list[Any], bounds: NDArray[Any], window: int, tol: Any, *,
                 dtype: np.dtype[Any], buffer_len: int) -> None:
        self._cells = [(np.asarray(d.delays), np.asarray(d.gains, dtype=dtype)) for d in cells]
        self._bounds, self._window, self._tol = bounds, window, tol
        self._history = np.zeros(buffer_len - 1, dtype=dtype)
        self.reset(dtype.type(0))

    def reset(self, x0: Any) -> None:
        # as a fresh table: cell 0, so a NaN scheduling input first keeps cell 0
        self._history[:] = x0
        self._last, self._run, self._started, self._cell = x0, self._window, False, 0

    def process(self, x: NDArray[Any], v: NDArray[Any]) -> tuple[NDArray[Any], bool]:
        n = x.size
        change = np.abs(x - np.concatenate([[self._last], x[:-1]])) > self._tol
        k = np.arange(n)
        at = np.maximum.accumulate(np.where(change, k, -1))
        run = np.where(at >= 0, np.minimum(k - at, self._window),
                       np.minimum(self._run + k + 1, self._window))
        look = run >= self._window
        look[0] |= not self._started
        looked, outside = _lookup(self._bounds, v[look])
        cells = np.full(n, -1, dtype=np.int64)
        cells[look] = looked
        cell = _hold(cells, self._cell)
        m = self._history.size
        buf = np.concatenate([self._history, x])
        y = np.empty_like(x)
        with np.errstate(over="ignore", invalid="ignore"):   # IEEE results, as the C library
            for c in np.unique(cell):
                delays, gains = self._cells[c]
                out = np.zeros(n, dtype=x.dtype)
                for g, d in zip(gains, delays, strict=True):
                    out += g * buf[m - d:m - d + n]
                y[cell == c] = out[cell == c]
        self._history = buf[n:].copy()
        self._last, self._run, self._started = x[-1], int(run[-1]), True
        self._cell = int(cell[-1])
        return y, outside


class _PythonSosTable:
    """The reference of ``ishape_sched_sos_*``: the "history" hand-over between cells."""

    def __init__(self, sos: NDArray[Any], bounds: NDArray[Any]) -> None:
        self._sos, self._bounds = sos, bounds
        self._cell, self._started = 0, False
        self._phase = 0         # samples since the last flush check point
        # per section: z0 z1 u1 u2 y1 y2, the C library's layout
        self._state = np.zeros((sos.shape[1], 6), dtype=sos.dtype)

    def reset(self, x0: Any, v0: Any) -> None:
        cells, _ = _lookup(self._bounds, np.array([v0], dtype=self._sos.dtype))
        self._cell, self._started, self._phase = max(int(cells[0]), 0), True, 0
        coefs = self._sos[self._cell]
        zi = reference.steady_state(coefs, x0)
        u = np.empty(coefs.shape[0] + 1, dtype=coefs.dtype)
        u[0] = x0
        with np.errstate(over="ignore", invalid="ignore"):
            for i, c in enumerate(coefs):
                u[i + 1] = (u[i] * ((c[0] + c[1] + c[2]) / (c.dtype.type(1) + c[4] + c[5]))
                            if x0 != 0 else 0)
        self._state[:, :2] = zi
        self._state[:, 2] = self._state[:, 3] = u[:-1]
        self._state[:, 4] = self._state[:, 5] = u[1:]

    def process(self, x: NDArray[Any], v: NDArray[Any]) -> tuple[NDArray[Any], bool]:
        looked, outside = _lookup(self._bounds, v)
        cell = _hold(looked, self._cell)
        starts = np.flatnonzero(np.diff(np.concatenate([[self._cell], cell])))
        edges = np.concatenate([[0], starts[starts > 0], [x.size]])
        y = np.empty_like(x)
        st = self._state
        with np.errstate(over="ignore", invalid="ignore"):
            for a, b in itertools.pairwise(edges):
                coefs = self._sos[cell[a]]
                if self._started and cell[a] != self._cell:
                    b1, b2, a1, a2 = coefs[:, 1], coefs[:, 2], coefs[:, 4], coefs[:, 5]
                    u1, u2, y1, y2 = st[:, 2].copy(), st[:, 3].copy(), st[:, 4], st[:, 5]
                    st[:, 0] = b1 * u1 - a1 * y1 + b2 * u2 - a2 * y2
                    st[:, 1] = b2 * u1 - a2 * y1
                self._cell, self._started = int(cell[a]), True
                u = x[a:b]
                for i, c in enumerate(coefs):
                    z = st[i, :2].copy()
                    out = reference.section_flushed(
                        c, u, z, (self._phase + int(a)) % reference.FLUSH_INTERVAL)
                    st[i, :2] = z
                    st[i, 2:4] = np.concatenate([u[::-1], st[i, 2:4]])[:2]
                    st[i, 4:6] = np.concatenate([out[::-1], st[i, 4:6]])[:2]
                    u = out
                y[a:b] = u
        self._phase = (self._phase + x.size) % reference.FLUSH_INTERVAL
        return y, outside


class _CRuntime:
    """One C instance (table or time-varying shaper) and the memory it points to."""

    def __init__(self, kind: str, dtype: np.dtype[Any], state_len: int, *args: Any) -> None:
        module = binding.load()[0]
        self._ffi, lib = module.ffi, module.lib
        suffix = binding.SUFFIX[str(dtype)]
        self._state = np.zeros(state_len, dtype=dtype)
        # the init arguments in order: arrays become pointers, "state" the state memory
        self._keep = [a for a in args if isinstance(a, np.ndarray)]
        self._s = self._ffi.new(f"ishape_{kind}_{suffix} *")
        self._reset = getattr(lib, f"ishape_{kind}_reset_{suffix}")
        self._process = getattr(lib, f"ishape_{kind}_process_{suffix}")
        init = getattr(lib, f"ishape_{kind}_init_{suffix}")
        values = [self._buf(self._state) if isinstance(a, str) else
                  self._buf(a) if isinstance(a, np.ndarray) else a for a in args]
        _raise_for(init(self._s, *values), "the C library rejected the table")

    def _buf(self, a: NDArray[Any]) -> Any:
        return binding.pointer(self._ffi, a)

    def reset(self, *values: Any) -> None:
        _raise_for(self._reset(self._s, *values), "cannot reset")

    def process(self, x: NDArray[Any], v: NDArray[Any]) -> tuple[NDArray[Any], bool]:
        y = np.empty_like(x)
        status = self._process(self._s, self._buf(x), self._buf(v), self._buf(y), x.size)
        return y, status == binding.CStatus.ERR_RANGE


def _samples(name: str, x: ArrayLike, dtype: np.dtype[Any], *, finite: bool = True
             ) -> NDArray[Any]:
    a = np.asarray(x, dtype=float)
    if finite:
        a = check.finite_array(name, a)
    return np.ascontiguousarray(a, dtype=dtype)


class ScheduleStream:
    """Stream a command through a schedule table, switching cells sample by sample.

    Parameters
    ----------
    table : Schedule
        The table (:func:`inputshaping.schedule`); impulse cells are discretized at `fs`
        (``method="split"``), IIR cells must have the rate `fs`.
    fs : float
        Sampling rate in Hz, > 0.
    backend : {"python", "c"}
        The numpy reference or the C library (``ishape_sched_*``).
    dtype : {"float64", "float32"}
        Precision of the coefficients, the state and the arithmetic.
    policy : {"steady", "immediate"}
        Impulse tables: when the cell may change (module docstring); IIR tables switch at
        every sample.
    tol : float, optional
        Impulse tables, policy ``"steady"``: the largest change per sample counted as a
        constant command, >= 0.

    Attributes
    ----------
    out_of_range : bool
        Whether the last block's scheduling input left the table or was NaN (clamped).

    Examples
    --------
    >>> import numpy as np
    >>> import inputshaping as ish
    >>> from inputshaping.stream import ScheduleStream
    >>> table = ish.schedule((2.0, 4.0), lambda v: v, design="zvd", cells=2)
    >>> s = ScheduleStream(table, 200.0, backend="python")
    >>> y = s.process(np.ones(400), np.full(400, 3.5))
    >>> float(y[-1])
    1.0
    """

    def __init__(self, table: Any, fs: float, backend: str = "python", *,
                 dtype: str = "float64", policy: str = "steady", tol: float = 0.0) -> None:
        from inputshaping.protocol import check_rate
        from inputshaping.schedule import Schedule
        from inputshaping.tvshaping.handover import padded_sections

        if not isinstance(table, Schedule):
            raise TypeError(f"table must be a Schedule, got {type(table).__name__}")
        fs = check.positive("fs", fs)
        self._backend = _backend(backend)
        self._dtype = np.dtype(check.choice("dtype", str(np.dtype(dtype)), binding.DTYPES))
        policy = check.choice("policy", policy, POLICIES)
        tol = check.finite("tol", tol)
        if tol < 0:
            raise check.ParameterError(f"tol must be >= 0, got {tol:g}")
        bounds = np.ascontiguousarray(table.boundaries, dtype=self._dtype)
        if np.any(np.diff(bounds) <= 0):
            raise check.ParameterError(f"the table's edges must be strictly increasing in "
                                       f"{self._dtype}")
        self._iir = filtered(table.design)
        self.out_of_range = False
        if self._iir:
            for c in table.cells:
                check_rate(c.shaper.fs, fs)
            sos = np.ascontiguousarray(padded_sections([c.shaper for c in table.cells]),
                                       dtype=self._dtype)
            if self._backend == "c":
                self._impl: Any = _CRuntime("sched_sos", self._dtype, 6 * sos.shape[1], sos,
                                            sos.shape[1], bounds, len(table.cells), "state")
            else:
                self._impl = _PythonSosTable(sos, bounds)
            return
        cells = [c.shaper.sampled(fs) for c in table.cells]  # a smoother: its FIR
        longest = max(d.max_delay for d in cells)
        buffer_len = longest + 1
        check.sample_count(buffer_len, "the table's history")
        if buffer_len > _MAX_BUFFER:
            raise check.ParameterError(f"the longest cell delay must be below {_MAX_BUFFER} "
                                       f"samples, got {longest}")
        window = longest if policy == "steady" else 0
        typed_tol = self._dtype.type(tol)
        if self._backend == "c":
            offsets = np.cumsum([0] + [d.n_impulses for d in cells]).astype(np.uint32)
            delays = np.concatenate([d.delays for d in cells]).astype(np.uint32)
            gains = np.ascontiguousarray(np.concatenate([d.gains for d in cells]),
                                         dtype=self._dtype)
            self._impl = _CRuntime("sched", self._dtype, buffer_len, offsets, delays, gains,
                                   bounds, len(cells), POLICIES.index(policy), typed_tol,
                                   "state", buffer_len)
        else:
            self._impl = _PythonTable(cells, bounds, window, typed_tol, dtype=self._dtype,
                                      buffer_len=buffer_len)

    @property
    def backend(self) -> str:
        """The backend in use: ``"python"`` or ``"c"``."""
        return self._backend

    def reset(self, x0: float = 0.0, v0: float | None = None) -> None:
        """Start at rest at the command `x0`.

        Parameters
        ----------
        x0 : float
            The held command, finite.
        v0 : float, optional
            IIR tables: the scheduling input whose cell's steady state is taken (required
            there; impulse tables look the cell up at the next sample).
        """
        x = self._dtype.type(check.finite("x0", x0))
        if self._iir:
            if v0 is None:
                raise check.ParameterError("v0 is required to reset an IIR table")
            self._impl.reset(x, self._dtype.type(check.finite("v0", v0)))
        else:
            self._impl.reset(x)

    def process(self, x: ArrayLike, variable: ArrayLike) -> NDArray[Any]:
        """Shape a block of samples with the scheduling input at each sample.

        Parameters
        ----------
        x : array_like
            1-D block of finite samples.
        variable : array_like
            The scheduling input at each sample, same length (NaN or out of range allowed:
            module docstring; :attr:`out_of_range` reports it).

        Returns
        -------
        numpy.ndarray
            The shaped block in the stream's dtype.
        """
        xs = _samples("x", x, self._dtype)
        v = _samples("variable", variable, self._dtype, finite=False)
        if xs.ndim != 1 or v.shape != xs.shape:
            raise check.ParameterError(f"x and variable must be 1-D of one length, got "
                                       f"{xs.shape} and {v.shape}")
        if xs.size == 0:
            self.out_of_range = False
            return xs
        y, self.out_of_range = self._impl.process(xs, v)
        return y


class TimeVaryingStream:
    """Stream a command through an impulse shaper whose delays change every sample.

    Parameters
    ----------
    amplitudes : array_like
        The impulse amplitudes (finite), 1 to 65535 of them.
    buffer : int
        History length in samples, 2 <= buffer <= 2^26: delays are clamped to
        ``[0, buffer - 2]``.
    backend : {"python", "c"}
        The numpy reference or the C library (``ishape_tv_*``).
    dtype : {"float64", "float32"}
        Precision.

    Attributes
    ----------
    out_of_range : bool
        Whether a delay of the last block was clamped (outside ``[0, buffer - 2]`` or NaN).

    Examples
    --------
    >>> import numpy as np
    >>> from inputshaping.stream import TimeVaryingStream
    >>> s = TimeVaryingStream([0.5, 0.5], 16)
    >>> s.process(np.ones(3), np.array([[0.0, 1.5]] * 3)).tolist()
    [0.5, 0.75, 1.0]
    """

    def __init__(self, amplitudes: ArrayLike, buffer: int, backend: str = "python", *,
                 dtype: str = "float64") -> None:
        self._backend = _backend(backend)
        self._dtype = np.dtype(check.choice("dtype", str(np.dtype(dtype)), binding.DTYPES))
        amps = check.finite_array("amplitudes", amplitudes, ndim=1)
        if not 1 <= amps.size <= 65535:
            raise check.ParameterError(f"amplitudes must hold 1 to 65535 values, got "
                                       f"{amps.size}")
        self._amps = np.ascontiguousarray(amps, dtype=self._dtype)
        self._len = check.integer("buffer", buffer, 2, _MAX_BUFFER)
        if self._backend == "c":
            self._impl = _CRuntime("tv", self._dtype, self._len, self._amps, amps.size, "state",
                                   self._len)
        else:
            self._history = np.zeros(self._len - 1, dtype=self._dtype)
        self.out_of_range = False

    def reset(self, x0: float = 0.0) -> None:
        """Fill the history with the command `x0` (finite)."""
        x = self._dtype.type(check.finite("x0", x0))
        if self._backend == "c":
            self._impl.reset(x)
        else:
            self._history[:] = x

    def process(self, x: ArrayLike, delays: ArrayLike) -> NDArray[Any]:
        """Shape a block with each tap's delay in samples at each sample.

        Parameters
        ----------
        x : array_like
            1-D block of finite samples.
        delays : array_like
            ``(len(x), n_taps)`` delays in samples (fractional; clamped, module docstring).

        Returns
        -------
        numpy.ndarray
            The shaped block.
        """
        xs = _samples("x", x, self._dtype)
        d = _samples("delays", delays, self._dtype, finite=False)
        if xs.ndim != 1 or d.shape != (xs.size, self._amps.size):
            raise check.ParameterError(f"delays must have shape ({xs.size}, "
                                       f"{self._amps.size}), got {d.shape}")
        if self._backend == "c":
            y, self.out_of_range = self._impl.process(xs, d)
            return y
        # the clamp in integers, as the C library: float32 cannot hold every whole delay
        # above 2^24, and buffer - 2 rounded to it could point past the oldest sample
        top = self._len - 2
        with np.errstate(invalid="ignore"):
            bad = ~((d >= 0) & (d.astype(np.float64) <= top))
            d = np.where(np.isnan(d) | (d < 0), self._dtype.type(0), d)
            m = np.minimum(np.floor(np.minimum(d.astype(np.float64), top)), top).astype(np.int64)
        self.out_of_range = bool(bad.any())
        f = np.where(m >= top, self._dtype.type(0), d - m.astype(self._dtype))
        buf = np.concatenate([self._history, xs])
        at = self._history.size + np.arange(xs.size)
        y = np.zeros(xs.size, dtype=self._dtype)
        with np.errstate(over="ignore", invalid="ignore"):
            for k, amp in enumerate(self._amps):
                a = buf[at - m[:, k]]
                y += amp * (a + f[:, k] * (buf[at - m[:, k] - 1] - a))
        self._history = buf[xs.size:].copy()
        return y
