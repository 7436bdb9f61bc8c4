"""Klipper's measurement files: resonance spectra, calibration data, raw accelerometer CSVs.

The formats, as Klipper writes them (``klippy/extras/shaper_calibrate.py``
``save_calibration_data``, ``resonance_tester.py``, the accelerometer drivers; GPLv3, facts
taken from its code, not its code):

- ``resonances_<axis>_*.csv`` (``TEST_RESONANCES``): ``freq,psd_x,psd_y,psd_z,psd_xyz``, one row
  per Welch bin below 200 Hz, the raw (not normalized) densities;
- ``calibration_data_<axis>_*.csv`` (``SHAPER_CALIBRATE``): the same columns, then
  ``shapers:,zv(59.0),mzv(61.0),...`` with an **empty** value under ``shapers:`` on every row
  and each shaper's response after it; the densities are already normalized. Before Klipper
  2aff840f6 (2025-10) the header had no ``shapers:`` column (``...,psd_xyz,zv(59.0),...``);
- since 2aff840f6, several data sets (accelerometer chips, bed points, files) in one file:
  ``freq,<name>,<name>,...[,shapers:,...]``, each column one data set's summed density on a
  common 0.2 Hz grid (names CSV-quoted when they hold a comma; no per-axis densities);
- ``raw_data_<axis>_*.csv`` and ``ACCELEROMETER_MEASURE`` files: ``#time,accel_x,accel_y,accel_z``,
  time in s, accelerations in mm/s², ``%.6f`` each.

Klipper's spectrum:

- PSD by Welch: Kaiser window with beta 6; segment length the smallest power of two at least
  0.5 s of samples (``1 << int(fs * 0.5 - 1).bit_length()``); 50 % overlap; each segment's mean
  removed; density scaling ``|FFT|² / (fs * sum(w²))``, doubled except at 0 Hz and Nyquist; the
  segments averaged. The sampling rate is Klipper's ``n / (t[-1] - t[0])``.
- Before fitting shapers, a spectrum read from a file *without* shaper columns and a spectrum
  computed from raw data are normalized by :func:`klipper_normalize`: ``psd / (f + 0.1)``, then
  bins below 10 Hz (twice Klipper's ``MIN_FREQ`` of 5 Hz) multiplied by
  ``exp(1 - (10 / (f + 0.1))**2)``. This is the rule of the Klipper revision whose output is in
  ``tests/data/klipper-voron`` (84104bb); older revisions zeroed the bins below 5 Hz instead.

Plausibility (one line each, before anything is fitted): a spectrum reaching above
:data:`MAX_SPECTRUM_HZ` (Klipper's stop at 200 Hz; rad/s reach 1257) or stopping below
:data:`MIN_SPECTRUM_HZ`; raw data sampled outside :data:`SAMPLING_RANGE` (time in ms gives
3.2 Hz); accelerations beyond :data:`MAX_ACCEL`.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from inputshaping import _csv
from inputshaping import _validation as check
from inputshaping._csv import parse_rows, read_bytes, split_header
from inputshaping._validation import ParameterError

RESONANCE_HEADER = ("freq", "psd_x", "psd_y", "psd_z", "psd_xyz")
RAW_HEADER = ("time", "accel_x", "accel_y", "accel_z")
KLIPPER_WINDOW_SECONDS = 0.5
KLIPPER_KAISER_BETA = 6.0
KLIPPER_MIN_FREQ = 5.0
SHAPERS_COLUMN = "shapers:"

#: Highest frequency a Klipper spectrum file may reach (Klipper writes bins below 200 Hz,
#: ``SHAPER_CALIBRATE`` below 1.5 x its test's top frequency, which is at most 300 Hz).
MAX_SPECTRUM_HZ = 450.0
#: Lowest top frequency of a spectrum file: Klipper's test sweeps 5 -> 135 Hz.
MIN_SPECTRUM_HZ = 20.0
#: Sampling rates of the accelerometers Klipper reads (Hz): ADXL345 up to 3200, LIS2DW 1600,
#: MPU-9250 4000, ...
SAMPLING_RANGE = (100.0, 10_000.0)
#: Largest acceleration a raw file may hold, mm/s² (1000 g; the usual sensors saturate at 16 g).
MAX_ACCEL = 1e7
#: Largest magnitude :func:`welch` takes: its densities (squares summed over a segment) stay finite.
MAX_WELCH_VALUE = 1e140
#: Fewest samples per Welch segment (Klipper's 0.5 s segments at 128 Hz).
MIN_SEGMENT = 64
#: Samples per axis :func:`welch` transforms at once (segments x segment length, 256 kB).
WELCH_CHUNK = 2**15

_SHAPER_NAME = re.compile(r"^[a-z0-9_]+\([0-9.]+\)$")


@dataclass(frozen=True)
class ResonanceData:
    """A Klipper resonance CSV: Welch PSDs of the acceleration per axis.

    Attributes
    ----------
    path : pathlib.Path
        The file read.
    frequency : ndarray
        Bin frequencies in Hz.
    psd_x, psd_y, psd_z, psd_xyz : ndarray
        Power spectral densities as written, (mm/s²)²/Hz; ``psd_xyz`` is their sum.
    spectrum : ndarray
        ``psd_xyz`` after Klipper's normalization (:func:`klipper_normalize`), the spectrum
        Klipper's ``calibrate_shaper.py`` scores shapers on; ``psd_xyz`` unchanged when the
        file has shaper columns (already normalized by Klipper).
    normalized : bool
        Whether `spectrum` was normalized here (False when the file has shaper columns).
    """

    path: Path
    frequency: NDArray[np.float64]
    psd_x: NDArray[np.float64]
    psd_y: NDArray[np.float64]
    psd_z: NDArray[np.float64]
    psd_xyz: NDArray[np.float64]
    spectrum: NDArray[np.float64]
    normalized: bool


@dataclass(frozen=True)
class WelchPSD:
    """A Welch PSD of three axes, with every segment's spectrum kept for resampling.

    Attributes
    ----------
    frequency : ndarray
        Bin frequencies in Hz, ``nperseg // 2 + 1`` of them.
    segments : ndarray
        Per-segment one-sided densities, shape ``(n_segments, 3, n_bins)``, (mm/s²)²/Hz.
    fs : float
        Sampling rate in Hz.
    nperseg : int
        Segment length in samples (50 % overlap).
    """

    frequency: NDArray[np.float64]
    segments: NDArray[np.float64]
    fs: float
    nperseg: int

    @property
    def psd(self) -> NDArray[np.float64]:
        """Mean density per axis, shape ``(3, n_bins)``."""
        return self.segments.mean(axis=0)

    @property
    def psd_xyz(self) -> NDArray[np.float64]:
        """Sum of the three axes' mean densities, shape ``(n_bins,)``."""
        return self.psd.sum(axis=0)

    @property
    def spectrum(self) -> NDArray[np.float64]:
        """``psd_xyz`` after Klipper's normalization (:func:`klipper_normalize`)."""
        return klipper_normalize(self.frequency, self.psd_xyz)


@dataclass(frozen=True)
class AccelerometerData:
    """A Klipper raw accelerometer CSV (``#time,accel_x,accel_y,accel_z``).

    Attributes
    ----------
    path : pathlib.Path
        The file read.
    time : ndarray
        Sample times in seconds, strictly increasing and uniformly sampled.
    accel : ndarray
        Accelerations in mm/s², shape ``(n, 3)`` (x, y, z).
    fs : float
        Sampling rate in Hz, Klipper's ``n / (t[-1] - t[0])``.
    """

    path: Path
    time: NDArray[np.float64]
    accel: NDArray[np.float64]
    fs: float

    def welch(self) -> WelchPSD:
        """Welch PSD of the three axes with Klipper's parameters.

        Returns
        -------
        WelchPSD
            The spectra, each segment kept.
        """
        return welch(self.accel.T, self.fs)


@dataclass(frozen=True)
class SpectrumFile:
    """What a Klipper spectrum file holds: one or several data sets on common bins (Hz).

    ``names`` are the data sets' names (``("",)`` for the per-axis format), ``psd_xyz`` their
    summed densities ``(n_sets, n_bins)``, ``psd_axes`` the x, y, z densities ``(3, n_bins)`` of
    the per-axis format (None for several data sets); ``normalized_in_file`` says that the file
    holds shaper columns, so Klipper normalized the densities already.
    """

    path: Path
    frequency: NDArray[np.float64]
    names: tuple[str, ...]
    psd_xyz: NDArray[np.float64]
    psd_axes: NDArray[np.float64] | None
    normalized_in_file: bool

    def spectra(self) -> NDArray[np.float64]:
        """The summed densities as Klipper fits them (normalized here unless already)."""
        if self.normalized_in_file:
            return self.psd_xyz.copy()
        return klipper_normalize(self.frequency, self.psd_xyz)


def klipper_normalize(frequency: NDArray[np.float64], psd: NDArray[np.float64]
                      ) -> NDArray[np.float64]:
    """Apply Klipper's normalization of a PSD before shaper fitting.

    Parameters
    ----------
    frequency : array_like
        Bin frequencies in Hz (>= 0).
    psd : array_like
        Densities on those bins (any trailing shape matching `frequency`).

    Returns
    -------
    ndarray
        ``psd / (f + 0.1)``, with bins below 10 Hz further multiplied by
        ``exp(1 - (10 / (f + 0.1))**2)`` (see the module notes).

    Examples
    --------
    >>> import numpy as np
    >>> klipper_normalize(np.array([0.0, 9.9, 20.0]), np.ones(3)).round(4).tolist()
    [0.0, 0.1, 0.0498]
    """
    f = check.finite_array("frequency", frequency, ndim=1)
    p = check.finite_array("psd", psd)
    if np.any(f < 0):
        raise ParameterError("frequency must be >= 0")
    out = p / (f + 0.1)
    low = f < 2.0 * KLIPPER_MIN_FREQ
    out[..., low] *= np.exp(1.0 - (2.0 * KLIPPER_MIN_FREQ / (f[low] + 0.1)) ** 2)
    return out


def _layout(p: Path, names: list[str]) -> tuple[int, bool]:
    """(number of density columns, whether shaper columns follow) of a spectrum header."""
    if not names or names[0] != "freq":
        raise ParameterError(f"{p}, line 1: header must start with freq, got "
                             f"{','.join(names)[:80]!r}")
    rest = names[1:]
    if SHAPERS_COLUMN in rest:
        n = rest.index(SHAPERS_COLUMN)
        shapers = True
    elif tuple(names[:5]) == RESONANCE_HEADER:  # before 2aff840f6: shaper columns follow
        n, shapers = 4, len(rest) > 4
        stray = [c for c in rest[4:] if not _SHAPER_NAME.match(c)]
        if stray:
            raise ParameterError(f"{p}, line 1: after {','.join(RESONANCE_HEADER)} only shaper "
                                 f"columns such as zv(59.0) may follow, got {stray[0]!r}")
    else:
        n, shapers = len(rest), False
    sets = rest[:n]
    if set(sets) & set(RESONANCE_HEADER[1:]) and tuple(sets) != RESONANCE_HEADER[1:]:
        raise ParameterError(f"{p}, line 1: header must be {','.join(RESONANCE_HEADER)}, got "
                             f"{','.join(names[:n + 1])!r}")
    if n < 1 or any(not s for s in sets):
        raise ParameterError(f"{p}, line 1: header must name a density column after freq "
                             f"(psd_x,psd_y,psd_z,psd_xyz or data set names), got "
                             f"{','.join(names)[:80]!r}")
    return n, shapers


def spectrum_file(p: Path, data: bytes, in_memory: bool = False) -> SpectrumFile:
    """Read any of Klipper's spectrum formats (see the module notes) from `data`."""
    names = split_header(p, data)
    n, shapers = _layout(p, names)
    usecols = None if len(names) == n + 1 else range(n + 1)
    rows = parse_rows(p, data, len(names), 2, in_memory=in_memory, usecols=usecols)
    f = rows[:, 0]
    bad = np.flatnonzero(np.diff(f) <= 0)
    if bad.size:
        raise ParameterError(f"{p}, line {int(bad[0]) + 3}: freq does not increase")
    if f[0] < 0:
        raise ParameterError(f"{p}, line 2: freq must be >= 0")
    neg = np.flatnonzero((rows[:, 1:] < 0).any(axis=1))
    if neg.size:
        raise ParameterError(f"{p}, line {int(neg[0]) + 2}: a PSD is negative")
    if f[-1] > MAX_SPECTRUM_HZ:
        raise ParameterError(f"{p}: frequencies reach {f[-1]:.6g} Hz, Klipper's spectra stop at "
                             f"200 Hz (at most {MAX_SPECTRUM_HZ:.0f}): if freq is in rad/s, "
                             f"divide it by 2 pi ({f[-1] / (2 * math.pi):.4g} Hz)")
    if f[-1] < MIN_SPECTRUM_HZ:
        raise ParameterError(f"{p}: frequencies stop at {f[-1]:.6g} Hz, below Klipper's test "
                             f"sweep (5 to 135 Hz): freq must be in Hz")
    per_axis = tuple(names[1:5]) == RESONANCE_HEADER[1:]
    psd = rows[:, 1:].T.copy()
    return SpectrumFile(path=p, frequency=f.copy(),
                        names=("",) if per_axis else tuple(names[1:n + 1]),
                        psd_xyz=psd[3:4] if per_axis else psd,
                        psd_axes=psd[:3] if per_axis else None, normalized_in_file=shapers)


def read_resonances(path: str | os.PathLike[str]) -> ResonanceData:
    """Read a Klipper resonance or calibration CSV (``freq,psd_x,...,psd_xyz``).

    Parameters
    ----------
    path : str or path-like
        The file, as written by Klipper's ``TEST_RESONANCES`` (``resonances_*.csv``),
        ``SHAPER_CALIBRATE`` (``calibration_data_*.csv``, with ``shapers:`` columns) or
        ``calibrate_shaper.py``. A file of several data sets is read by
        :func:`inputshaping.measurements.load`.

    Returns
    -------
    ResonanceData
        The densities as written and Klipper's normalized spectrum.

    Raises
    ------
    ParameterError
        One line naming the file and line: missing file, empty, larger than
        :data:`~inputshaping.measurements.MAX_FILE_BYTES`, wrong header, non-numeric or NaN
        value, frequencies not increasing or implausible, a negative density, several data sets.
    """
    p, data = read_bytes(path)
    return _resonances(p, data)


def _resonances(p: Path, data: bytes, in_memory: bool = False) -> ResonanceData:
    s = spectrum_file(p, data, in_memory)
    if s.psd_axes is None:
        raise ParameterError(f"{p}: holds {len(s.names)} data sets ({', '.join(s.names)[:60]}) "
                             f"and no per-axis densities: read it with measurements.load")
    return ResonanceData(path=p, frequency=s.frequency, psd_x=s.psd_axes[0],
                         psd_y=s.psd_axes[1], psd_z=s.psd_axes[2], psd_xyz=s.psd_xyz[0],
                         spectrum=s.spectra()[0], normalized=not s.normalized_in_file)


def read_accelerometer(path: str | os.PathLike[str]) -> AccelerometerData:
    """Read a Klipper raw accelerometer CSV (``#time,accel_x,accel_y,accel_z``).

    Parameters
    ----------
    path : str or path-like
        The file, as written by Klipper's ``ACCELEROMETER_MEASURE`` or ``TEST_RESONANCES
        ... OUTPUT=raw_data``: time in s, accelerations in mm/s².

    Returns
    -------
    AccelerometerData
        Time, the three accelerations and the sampling rate.

    Raises
    ------
    ParameterError
        One line naming the file and line: missing, empty or oversized file, wrong header,
        non-numeric or NaN value, time not increasing, sampling not uniform (a step off the
        median by more than :data:`~inputshaping.measurements.SAMPLING_TOLERANCE`), sampling
        outside :data:`SAMPLING_RANGE`, an acceleration beyond :data:`MAX_ACCEL`.
    """
    p, data = read_bytes(path)
    return raw_file(p, data)


def _unit_hint(fs: float) -> str:
    lo, hi = SAMPLING_RANGE
    for factor, unit in ((1e3, "milliseconds"), (1e6, "microseconds")):
        if lo <= fs * factor <= hi:
            return f": time looks like {unit} ({fs * factor:.0f} Hz if so); it must be in s"
    return ""


def raw_file(p: Path, data: bytes, in_memory: bool = False) -> AccelerometerData:
    names = split_header(p, data)
    if tuple(names) != RAW_HEADER:
        raise ParameterError(f"{p}, line 1: header must be #{','.join(RAW_HEADER)}, got "
                             f"{','.join(names)!r}")
    rows = parse_rows(p, data, 4, 2, in_memory=in_memory)
    time = rows[:, 0]
    _csv.check_time(p, time, 2)
    fs = float(time.size / (time[-1] - time[0]))
    lo, hi = SAMPLING_RANGE
    if not lo <= fs <= hi:
        raise ParameterError(f"{p}: sampled at {fs:.4g} Hz, outside the {lo:.0f} Hz to "
                             f"{hi / 1000:.0f} kHz of the accelerometers Klipper reads"
                             f"{_unit_hint(fs)}")
    peak = max(-float(rows[:, 1:].min()), float(rows[:, 1:].max()))  # no |rows| temporary
    if peak > MAX_ACCEL:
        raise ParameterError(f"{p}: accelerations reach {peak:.3g} mm/s², beyond the "
                             f"{MAX_ACCEL:.0e} mm/s² (1000 g) an accelerometer reads")
    return AccelerometerData(path=p, time=time, accel=rows[:, 1:], fs=fs)


def parse_klipper(data: bytes, name: str = "upload.csv"
                  ) -> ResonanceData | AccelerometerData:
    r"""Read a Klipper resonance or raw accelerometer CSV held in memory (an upload).

    The same checks as :func:`read_resonances` and :func:`read_accelerometer`, chosen by the
    header; errors name `name` (the file's name as the user gave it) and the line.

    Parameters
    ----------
    data : bytes
        The file's content, at most :data:`~inputshaping.measurements.MAX_FILE_BYTES`.
    name : str, optional
        The file's name, for messages and ``path``.

    Returns
    -------
    ResonanceData or AccelerometerData
        As the file readers return them (``path`` is `name`; nothing is opened).

    Raises
    ------
    ParameterError
        One line naming `name` and the line: empty or oversized, neither header, and every
        error of the two readers.

    Examples
    --------
    >>> r = parse_klipper(b"freq,psd_x,psd_y,psd_z,psd_xyz\n0,1,1,1,3\n150,2,1,1,4\n")
    >>> r.frequency.tolist(), r.psd_xyz.tolist()
    ([0.0, 150.0], [3.0, 4.0])
    """
    if not isinstance(data, bytes | bytearray):
        raise ParameterError(f"data must be bytes, got {type(data).__name__}")
    p = Path(str(name))
    if len(data) > _csv.MAX_FILE_BYTES:
        raise ParameterError(f"{p}: {len(data) / 2**20:.0f} MB is larger than the "
                             f"{_csv.MAX_FILE_BYTES // 2**20} MB a reader opens")
    data = bytes(data).removeprefix(_csv.BOM)
    if not data.strip():
        raise ParameterError(f"{p}: empty file")
    head = split_header(p, data)
    if tuple(head[:1]) == RESONANCE_HEADER[:1]:
        return _resonances(p, data, in_memory=True)
    if tuple(head[:2]) == RAW_HEADER[:2]:
        return raw_file(p, data, in_memory=True)
    raise ParameterError(f"{p}, line 1: not a Klipper CSV: the header must start with "
                         f"{','.join(RESONANCE_HEADER)} (resonances) or #{','.join(RAW_HEADER)} "
                         f"(raw accelerometer), got {','.join(head)[:80]!r}")


def welch(x: NDArray[np.float64], fs: float) -> WelchPSD:
    """Welch PSD of signals with Klipper's parameters, every segment kept.

    Parameters
    ----------
    x : array_like
        Signals, shape ``(3, n)`` (x, y, z) or ``(n,)`` for one axis (stored as x; y, z zero).
    fs : float
        Sampling rate in Hz; Klipper's 0.5 s segments must hold at least :data:`MIN_SEGMENT`
        samples (fs above 64 Hz).

    Returns
    -------
    WelchPSD
        Per-segment densities; the mean equals ``scipy.signal.welch(x, fs, ("kaiser", 6),
        nperseg, nperseg // 2)``.

    Raises
    ------
    ParameterError
        For a non-finite signal, too low a sampling rate, or a signal shorter than two segments.
    """
    fs = check.positive("fs", fs)
    a = check.finite_array("x", x)
    if a.ndim == 1:
        a = np.vstack([a, np.zeros_like(a), np.zeros_like(a)])
    if a.ndim != 2 or a.shape[0] != 3:
        raise ParameterError(f"x must have shape (3, n) or (n,), got {a.shape}")
    a = np.ascontiguousarray(a)  # each axis contiguous: the segments' passes run 3x faster
    if a.size and float(np.max(np.abs(a))) > MAX_WELCH_VALUE:
        raise ParameterError(f"x must stay within +-{MAX_WELCH_VALUE:.0e} (its squared spectrum "
                             f"overflows), got {float(np.max(np.abs(a))):.3g}")
    nperseg = 1 << int(fs * KLIPPER_WINDOW_SECONDS - 1).bit_length()
    if nperseg < MIN_SEGMENT:
        raise ParameterError(f"fs must be at least {2 * (MIN_SEGMENT // 2 + 1)} Hz (Klipper's "
                             f"0.5 s Welch segments need at least {MIN_SEGMENT} samples), got "
                             f"{fs:.6g}")
    step = nperseg // 2
    n_seg = (a.shape[1] - step) // step
    if n_seg < 2:
        raise ParameterError(f"x has {a.shape[1]} samples; Welch with {nperseg}-sample "
                             f"segments needs at least {3 * step}")
    window = np.kaiser(nperseg, KLIPPER_KAISER_BETA)
    scale = fs * np.sum(window**2)
    # segments as strided views of the signal, transformed a few at a time: the temporaries stay
    # a few MB (in cache) whatever the file's length, and nothing is copied before the window
    views = np.lib.stride_tricks.sliding_window_view(a, nperseg, axis=-1)[:, ::step][:, :n_seg]
    spec = np.empty((n_seg, 3, nperseg // 2 + 1))
    chunk = max(1, WELCH_CHUNK // nperseg)
    for s0 in range(0, n_seg, chunk):
        seg = views[:, s0:s0 + chunk]
        # each segment's mean as a running sum in sample order (cumsum), the order of the
        # earlier releases: the same densities to the last bit
        segs = seg - np.cumsum(seg, axis=-1)[..., -1:] / nperseg
        segs *= window
        power = np.abs(np.fft.rfft(segs, axis=-1)) ** 2 / scale
        power[..., 1:-1] *= 2.0
        spec[s0:s0 + chunk] = power.transpose(1, 0, 2)
    return WelchPSD(frequency=np.fft.rfftfreq(nperseg, 1.0 / fs), segments=spec, fs=fs,
                    nperseg=nperseg)
