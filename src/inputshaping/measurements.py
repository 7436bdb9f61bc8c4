"""Readers of measurements, and one :func:`load` that identify and calibrate both read through.

Every reader returns a frozen dataclass of plain numpy arrays with units named (Hz, mm/s², s) and
never guesses: a wrong header, an empty file, a NaN or non-numeric row, time that does not
increase or is not uniformly sampled, a file whose numbers look like another unit (frequencies in
rad/s, time in ms), is a :class:`~inputshaping.ParameterError` whose one line names the file and
the line. Files larger than :data:`MAX_FILE_BYTES` are refused before reading. Klipper's formats,
its Welch PSD and its normalization are described in ``inputshaping._klipper_files``.

:func:`load` reads each file once, whatever Klipper wrote (a resonance CSV, ``SHAPER_CALIBRATE``'s
calibration data, a file of several data sets, a raw accelerometer CSV, whose Welch PSD it
computes as Klipper does), and returns one :class:`Measurement` per data set. The axis a file
measures comes from Klipper's file names (``resonances_<axis>_``, ``calibration_data_<axis>_``,
``raw_data_<axis>_``, see :data:`AXIS_NAME`) or from ``axis=``; otherwise it is None, and
:func:`by_axis` refuses to guess where the axis matters.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check
from inputshaping._csv import MAX_FILE_BYTES, SAMPLING_TOLERANCE, read_bytes, split_header
from inputshaping._klipper_files import (
    KLIPPER_KAISER_BETA,
    KLIPPER_MIN_FREQ,
    KLIPPER_WINDOW_SECONDS,
    MAX_ACCEL,
    MAX_SPECTRUM_HZ,
    MIN_SEGMENT,
    MIN_SPECTRUM_HZ,
    RAW_HEADER,
    RESONANCE_HEADER,
    SAMPLING_RANGE,
    AccelerometerData,
    ResonanceData,
    WelchPSD,
    klipper_normalize,
    parse_klipper,
    raw_file,
    read_accelerometer,
    read_resonances,
    spectrum_file,
    welch,
)
from inputshaping._timeseries import TimeSeries, read_timeseries
from inputshaping._validation import ParameterError

__all__ = [
    "AXIS_NAME", "KLIPPER_KAISER_BETA", "KLIPPER_MIN_FREQ", "KLIPPER_WINDOW_SECONDS", "MAX_ACCEL",
    "MAX_FILE_BYTES", "MAX_SPECTRUM_HZ", "MIN_SEGMENT", "MIN_SPECTRUM_HZ", "RAW_HEADER",
    "RESONANCE_HEADER", "SAMPLING_RANGE", "SAMPLING_TOLERANCE", "AccelerometerData",
    "Measurement", "ResonanceData", "TimeSeries", "WelchPSD", "axis_from_name", "by_axis",
    "klipper_normalize", "load", "parse_klipper", "read_accelerometer", "read_resonances",
    "read_timeseries", "welch",
]

AXES = ("x", "y", "z")
#: Klipper's output file names that say the axis: ``resonances_x_...``, ``calibration_data_y_...``,
#: ``raw_data_x_...`` (any chip name, point or date after the axis).
AXIS_NAME = re.compile(r"^(?:resonances|calibration_data|raw_data)_([xyz])_", re.IGNORECASE)
KINDS = ("resonances", "calibration_data", "data set", "raw", "array")


@dataclass(frozen=True)
class Measurement:
    """One measured spectrum of one axis, as identify and calibrate take it.

    Attributes
    ----------
    source : str
        The file as given (``"file.csv [name]"`` for one data set of a multi-set file), or
        ``"<array>"``.
    path : pathlib.Path or None
        The file read (None for arrays).
    axis : str or None
        The axis excited, ``"x"``, ``"y"`` or ``"z"``; None when neither the file's name nor
        ``axis=`` says it.
    kind : str
        ``"resonances"`` (densities as measured), ``"calibration_data"`` (Klipper's shaper
        columns: already normalized), ``"data set"`` (one column of a multi-set file),
        ``"raw"`` (Welch of an accelerometer record) or ``"array"``.
    frequency : ndarray
        Bin frequencies in Hz.
    psd_x, psd_y, psd_z : ndarray or None
        Densities per axis, (mm/s²)²/Hz; None where the file stores only their sum.
    psd_xyz : ndarray
        The summed density (normalized already for ``"calibration_data"``).
    spectrum : ndarray
        ``psd_xyz`` with Klipper's normalization (:func:`klipper_normalize`): what Klipper fits
        shapers to.
    normalized : bool
        Whether `spectrum` was normalized here (False when Klipper had done it in the file).
    welch : WelchPSD or None
        For raw data, the Welch PSD with every segment kept (identify's bootstrap uses them).
    """

    source: str
    path: Path | None
    axis: str | None
    kind: str
    frequency: NDArray[np.float64]
    psd_x: NDArray[np.float64] | None
    psd_y: NDArray[np.float64] | None
    psd_z: NDArray[np.float64] | None
    psd_xyz: NDArray[np.float64]
    spectrum: NDArray[np.float64]
    normalized: bool
    welch: WelchPSD | None = None

    def psd(self, column: str = "all") -> NDArray[np.float64]:
        """The density of one accelerometer axis, or their sum.

        Parameters
        ----------
        column : {"all", "x", "y", "z"}
            Which density ("all": the sum).

        Returns
        -------
        ndarray
            The density on :attr:`frequency`.

        Raises
        ------
        ParameterError
            When the file stores only the sum.
        """
        column = check.choice("psd", column, ("all", *AXES))
        if column == "all":
            return self.psd_xyz
        out = {"x": self.psd_x, "y": self.psd_y, "z": self.psd_z}[column]
        if out is None:
            raise ParameterError(f"{self.source}: holds only the summed density (a data set of "
                                 f"a multi-set file), not psd_{column}")
        return out


def axis_from_name(source: str | os.PathLike[str]) -> str | None:
    """The axis Klipper's file name says (``resonances_y_...`` -> ``"y"``), else None.

    Parameters
    ----------
    source : str or path-like
        A file name or path.

    Returns
    -------
    str or None
        ``"x"``, ``"y"``, ``"z"``, or None for a name Klipper did not give.

    Examples
    --------
    >>> axis_from_name("/tmp/calibration_data_y_20250101_120000.csv")
    'y'
    >>> axis_from_name("my_printer.csv") is None
    True
    """
    m = AXIS_NAME.match(Path(source).name)
    return m.group(1).lower() if m else None


def _axis(source: str, named: str | None, given: str | None) -> str | None:
    if given is not None and named is not None and given != named:
        raise ParameterError(f"{source}: the file name says axis {named}, axis={given!r} given "
                             f"(rename the file if the name is wrong)")
    return given if given is not None else named


def _from_raw(source: str, path: Path | None, w: WelchPSD, axis: str | None) -> Measurement:
    psd = w.psd
    total = psd.sum(axis=0)
    return Measurement(source=source, path=path, axis=axis, kind="raw", frequency=w.frequency,
                       psd_x=psd[0], psd_y=psd[1], psd_z=psd[2], psd_xyz=total,
                       spectrum=klipper_normalize(w.frequency, total), normalized=True, welch=w)


def _from_file(p: Path, source: str, axis: str | None) -> list[Measurement]:
    _, data = read_bytes(p)
    head = split_header(p, data)
    named = _axis(source, axis_from_name(p), axis)
    if tuple(head) == RAW_HEADER:
        raw = raw_file(p, data)
        del data  # the file's bytes are not needed by the Welch: a large file's peak memory
        return [_from_raw(source, p, raw.welch(), named)]
    if head[:1] != ["freq"]:
        raise ParameterError(f"{p}, line 1: not a Klipper CSV: the header must start with freq "
                             f"(a spectrum) or be #{','.join(RAW_HEADER)} (raw accelerometer), "
                             f"got {','.join(head)[:80]!r}")
    s = spectrum_file(p, data)
    spectra = s.spectra()
    if s.psd_axes is not None:
        kind = "calibration_data" if s.normalized_in_file else "resonances"
        x, y, z = s.psd_axes
        return [Measurement(source=source, path=p, axis=named, kind=kind,
                            frequency=s.frequency, psd_x=x, psd_y=y, psd_z=z,
                            psd_xyz=s.psd_xyz[0], spectrum=spectra[0],
                            normalized=not s.normalized_in_file)]
    return [Measurement(source=f"{source} [{name}]", path=p,
                        axis=_axis(name, axis_from_name(name), named),
                        kind="data set", frequency=s.frequency, psd_x=None, psd_y=None,
                        psd_z=None, psd_xyz=s.psd_xyz[i], spectrum=spectra[i],
                        normalized=not s.normalized_in_file) for i, name in enumerate(s.names)]


def _one(item: Any, axis: str | None) -> list[Measurement]:
    if isinstance(item, Measurement):
        return [item if axis is None else replace(item, axis=_axis(item.source, item.axis, axis))]
    if isinstance(item, str | os.PathLike):
        return _from_file(Path(item), str(item), axis)
    if isinstance(item, AccelerometerData):
        src = str(item.path)
        return [_from_raw(src, item.path, item.welch(), _axis(src, axis_from_name(src), axis))]
    if isinstance(item, WelchPSD):
        return [_from_raw("<array>", None, item, axis)]
    if isinstance(item, ResonanceData):
        src = str(item.path)
        return [Measurement(source=src, path=item.path,
                            axis=_axis(src, axis_from_name(src), axis),
                            kind="resonances" if item.normalized else "calibration_data",
                            frequency=item.frequency, psd_x=item.psd_x, psd_y=item.psd_y,
                            psd_z=item.psd_z, psd_xyz=item.psd_xyz, spectrum=item.spectrum,
                            normalized=item.normalized)]
    raise ParameterError(f"sources must be Klipper CSV paths or what the readers return, got "
                         f"{type(item).__name__}")


def load(sources: Any, *, axis: str | None = None) -> list[Measurement]:
    r"""Read Klipper measurement files once each: one :class:`Measurement` per data set.

    Parameters
    ----------
    sources : path, measurement, or a list of them
        Klipper's ``resonances_*.csv``, ``calibration_data_*.csv`` (with its ``shapers:``
        columns; several data sets per file since Klipper 2aff840f6), ``raw_data_*.csv`` or
        ``ACCELEROMETER_MEASURE`` CSVs (Welch PSD as Klipper computes it), or what
        :func:`read_resonances`, :func:`read_accelerometer`, :func:`welch` or :func:`load`
        returned.
    axis : {None, "x", "y", "z"}
        The axis the measurements excited, for files whose name does not say it (a file whose
        Klipper name says another axis is refused). None: from the names only.

    Returns
    -------
    list of Measurement
        In the order given; a multi-set file gives one per data set.

    Raises
    ------
    ParameterError
        One line naming the file (and line): every error of the readers, a file that is no
        Klipper CSV, an implausible file (frequencies in rad/s, time in ms, ...), an axis that
        contradicts the file's name.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = d / "calibration_data_y_20250101_120000.csv"
    >>> _ = p.write_text("freq,psd_x,psd_y,psd_z,psd_xyz,shapers:,zv(40.0)\n"
    ...                  "5.0,1,2,3,6,,0.9\n150.0,1,1,1,3,,0.2\n")
    >>> [(m.axis, m.kind, m.spectrum.tolist()) for m in load(p)]
    [('y', 'calibration_data', [6.0, 3.0])]
    """
    if axis is not None:
        axis = check.choice("axis", axis, AXES)
    items = list(sources) if isinstance(sources, list | tuple) else [sources]
    if not items:
        raise ParameterError("sources must name at least one measurement")
    return [m for item in items for m in _one(item, axis)]


def by_axis(measurements: Sequence[Measurement]) -> dict[str, list[Measurement]]:
    """Group measurements by the axis they excited, refusing any whose axis is unknown.

    Parameters
    ----------
    measurements : list of Measurement
        What :func:`load` returned.

    Returns
    -------
    dict
        Axis -> its measurements, axes in the order first seen.

    Raises
    ------
    ParameterError
        For a measurement whose axis neither its file name nor ``axis=`` said.
    """
    out: dict[str, list[Measurement]] = {}
    for m in measurements:
        if m.axis is None:
            raise ParameterError(f"{m.source}: cannot tell which axis this measures (Klipper "
                                 f"names its files resonances_<axis>_..., "
                                 f"calibration_data_<axis>_..., raw_data_<axis>_...): give the "
                                 f"axis (axis= or --axis)")
        out.setdefault(m.axis, []).append(m)
    return out
