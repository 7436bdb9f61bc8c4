"""The designer's measurement kind: a Klipper CSV uploaded, its modes, box and shaped spectra.

``POST /api/measurement?name=<file name>``
    The body is the file itself (any media type but ``multipart/form-data``: ``curl
    --data-binary @resonances.csv``), or a form upload whose first file part is the file
    (``curl -F file=@resonances.csv``, named by its filename): a Klipper resonance CSV
    (``freq,psd_x,psd_y,psd_z,psd_xyz[,shapers...]``) or a raw accelerometer CSV
    (``#time,accel_x,accel_y,accel_z``), at most :data:`UPLOAD_MAX` bytes (counted as read;
    more is answered 413), read by the library's readers
    (:func:`inputshaping.measurements.parse_klipper`) and identified
    (:func:`inputshaping.identify`) in a worker of the compute pool. The answer: the modes with
    their intervals, the box of :meth:`Modes.box` around each mode and around all, the main
    mode, how the uncertainty was obtained, and the spectrum (bins up to
    :data:`SHOWN_MAX_FREQUENCY`: the PSD as written or computed, Klipper's normalized spectrum,
    and the fitted model on the fitted band). A file the readers refuse, or one in which no
    mode can be identified, or one with more than :data:`MAX_BINS` bins up to 200 Hz, is
    answered 422 with one line (the file name, and the line for a reader's error).
    At most :data:`UPLOAD_SLOTS` uploads are held at once, read or being identified, so the
    server holds at most ``UPLOAD_SLOTS * UPLOAD_MAX`` bytes of them; up to
    :data:`UPLOAD_QUEUE` more wait their turn, first come first served, their bodies unread
    (each holds a socket, no memory), for at most :data:`UPLOAD_WAIT` seconds; one more, or one
    that waited that long, is answered 503 with ``Retry-After``. A body is read under the
    guard's deadline (:func:`inputshaping.web.guard.read_body`: 408 when it comes too slowly),
    so a client that sends headers and no body frees its slot within ``guard.READ_GRACE`` s.
``POST /api/measurement/shaped``
    JSON: the shapers as for ``/api/design`` plus the ``spectrum`` the first call answered.
    For each shaper: the PSD after shaping in the judge's one convention
    (:class:`inputshaping.judge.KlipperMetrics` ``shaped_psd``): ``V(f, z*) * psd``, V the
    residual vibration (:func:`inputshaping.residual_vibration`, definition ``"auto"``: eq. (1)
    for a finite response, as Klipper's estimate; |H| for IIR, which has no damping) at z*, the
    test damping of the largest remaining vibration (answered as ``damping``; the system's
    damping for IIR), and for a finite response Klipper's metrics on the normalized spectrum
    (remaining vibration, smoothing, max_accel: :func:`inputshaping.judge.klipper_metrics`).

The upload cap is 32 MiB: a Klipper resonance CSV is about 6 kB, a raw accelerometer record of
``TEST_RESONANCES`` (3 axes at 3200 Hz, about 130 s) 10 to 20 MB. Nothing is written to disk.
"""

from __future__ import annotations

import asyncio
import math
import re
from collections import deque
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import numpy as np
from fastapi import FastAPI, Query, Request
from pydantic import Field

from inputshaping import _validation as check
from inputshaping import schema
from inputshaping.web import analysis, compute
from inputshaping.web.guard import read_body, refusal
from inputshaping.web.models import ERRORS, Body, DesignIn, specs, system, unless_gone

# largest upload (a raw accelerometer record of a resonance test is 10-20 MB)
UPLOAD_MAX = 32 * 2**20
# uploads held at once (read or being identified); more wait in line (UPLOAD_QUEUE)
UPLOAD_SLOTS = 2
# uploads waiting for a slot, first come first served (bodies unread); one more is answered 503
UPLOAD_QUEUE = 32
# the longest an upload waits for a slot before it is answered 503, seconds
UPLOAD_WAIT = 30.0
# bins shown and sent back (Klipper rates shapers up to 200 Hz)
SHOWN_MAX_FREQUENCY = 200.0
# most bins up to SHOWN_MAX_FREQUENCY (Klipper's 1.56 Hz bins: 129), so that the spectrum
# sent back to /shaped stays well inside the 64 KiB body cap
MAX_BINS = 512
UPLOAD_PATH = "/api/measurement"
# the name of an upload that gives none
DEFAULT_NAME = "upload.csv"


def _box(b: Any) -> dict[str, list[float]]:
    return {"frequency": list(b.frequency_range), "damping": list(b.damping_range)}


def multipart_file(data: bytes, content_type: str) -> tuple[bytes, str | None]:
    """The first file of a ``multipart/form-data`` body and its filename.

    Parameters
    ----------
    data : bytes
        The body.
    content_type : str
        Its Content-Type header (with the ``boundary``).

    Returns
    -------
    tuple
        The file's bytes, and its filename (None when the part names none).

    Raises
    ------
    FieldError
        On field ``file`` when the body holds no file part.
    """
    hint = "send the file as the body (curl --data-binary @FILE) or as a form's file part"
    match = re.search(r'boundary="?([^";]+)"?', content_type)
    if match is None:
        raise analysis.FieldError("file", f"a multipart upload without a boundary: {hint}")
    sep = b"--" + match.group(1).strip().encode("latin-1")
    start = data.find(sep)
    while start >= 0 and not data.startswith(b"--", start + len(sep)):
        head = start + len(sep)
        body = data.find(b"\r\n\r\n", head)
        end = data.find(b"\r\n" + sep, body)
        if body < 0 or end < 0:
            break
        headers = data[head:body].decode("latin-1")
        filename = re.search(r'filename="([^"]*)"', headers)
        if filename is not None or re.search(r'\bname="file"', headers):
            return data[body + 4:end], filename.group(1) if filename else None
        start = end + 2
    raise analysis.FieldError("file", f"a multipart upload with no file part: {hint}")


def identify_job(data: bytes, name: str, content_type: str = "") -> dict[str, Any]:
    """``POST /api/measurement``'s computation (run in a worker).

    Parameters
    ----------
    data : bytes
        The uploaded file (or a form holding it, see `content_type`).
    name : str
        Its name, for messages.
    content_type : str, optional
        The request's Content-Type: for ``multipart/form-data`` the file is the form's first
        file part, named by its filename when `name` is the default.

    Returns
    -------
    dict
        ``modes``, ``box`` (all modes), ``boxes`` (one per mode), ``main``, ``method``,
        ``uncertainty``, ``kind`` (``"resonances"`` or ``"raw"``), ``name`` and ``spectrum``
        (``frequency``, ``psd``, ``normalized``, ``fit_frequency``, ``fit``).

    Raises
    ------
    FieldError
        On field ``file``: what the reader refused, or why no mode could be identified.
    """
    from inputshaping.identify import identify
    from inputshaping.measurements import AccelerometerData, parse_klipper

    if content_type.lower().startswith("multipart/form-data"):
        data, filename = multipart_file(data, content_type)
        if name == DEFAULT_NAME and filename:
            name = filename
    try:
        m = parse_klipper(data, name)
    except check.ParameterError as exc:
        raise analysis.FieldError("file", str(exc)) from None
    kind = "resonances"
    if isinstance(m, AccelerometerData):
        kind = "raw"
        try:
            m = m.welch()
        except check.ParameterError as exc:
            raise analysis.FieldError("file", f"{name}: {exc}") from None
    f, psd, spectrum = m.frequency, m.psd_xyz, m.spectrum
    keep = f <= SHOWN_MAX_FREQUENCY
    if np.count_nonzero(keep) > MAX_BINS:
        raise analysis.FieldError("file", f"{name}: {np.count_nonzero(keep)} bins up to "
                                          f"{SHOWN_MAX_FREQUENCY:g} Hz, the designer takes at "
                                          f"most {MAX_BINS} (Klipper writes 129)")
    try:
        modes = identify(m)
    except (check.ParameterError, check.DesignError) as exc:
        raise analysis.FieldError("file", f"{name}: no mode identified ({exc})") from None
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # the fit failed on a file the readers accept: the file's fault, not the server's
        raise analysis.FieldError("file", f"{name}: the modes could not be fitted "
                                          f"({type(exc).__name__}: {exc})") from None
    out = modes.to_dict()
    main = modes.main
    out.update(
        name=name, kind=kind, main={"frequency": main.frequency, "damping": main.damping,
                                    "damping_interval": main.damping_interval},
        boxes=[_box(b) for b in modes.box()],
        spectrum={"frequency": f[keep].tolist(), "psd": psd[keep].tolist(),
                  "normalized": spectrum[keep].tolist(), "fit_frequency": modes.x.tolist(),
                  "fit": modes.fitted.tolist()})
    return schema.jsonable(out)  # type: ignore[no-any-return]


class SpectrumIn(Body):
    """A measured spectrum, as ``POST /api/measurement`` answered it."""

    frequency: list[float] = Field(min_length=2, max_length=MAX_BINS,
                                   description="bin frequencies [Hz], >= 0, increasing")
    psd: list[float] = Field(min_length=2, max_length=MAX_BINS,
                             description="PSD on those bins [(mm/s²)²/Hz], >= 0")
    normalized: list[float] = Field(min_length=2, max_length=MAX_BINS,
                                    description="Klipper's normalized PSD on those bins, >= 0")


class ShapedIn(DesignIn):
    """Shapers to design, and the measured spectrum to shape with each."""

    spectrum: SpectrumIn


def _checked(s: SpectrumIn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = np.asarray(s.frequency, dtype=float)
    arrays = [f]
    for name in ("psd", "normalized"):
        a = np.asarray(getattr(s, name), dtype=float)
        if a.shape != f.shape:
            raise analysis.FieldError(f"spectrum.{name}", f"must have as many values as "
                                                         f"spectrum.frequency ({f.size}), "
                                                         f"got {a.size}")
        if not np.all(np.isfinite(a)) or np.any(a < 0):
            raise analysis.FieldError(f"spectrum.{name}", "values must be finite and >= 0")
        arrays.append(a)
    if not np.all(np.isfinite(f)) or f[0] < 0 or np.any(np.diff(f) <= 0):
        raise analysis.FieldError("spectrum.frequency", "must be finite, >= 0 and increasing")
    if not np.any(arrays[2] > 0):
        raise analysis.FieldError("spectrum.normalized", "must not be all zero")
    return arrays[0], arrays[1], arrays[2]


def shaped_job(data: dict[str, Any]) -> dict[str, Any]:
    """``POST /api/measurement/shaped``'s computation (run in a worker).

    Parameters
    ----------
    data : dict
        A :class:`ShapedIn` body.

    Returns
    -------
    dict
        ``frequency`` and, per shaper, ``name``, ``psd`` (after shaping, V·PSD at ``damping``),
        ``damping``, ``vibration``, ``smoothing``, ``max_accel``
        (:func:`~inputshaping.judge.klipper_metrics` on the normalized spectrum; None for an
        IIR shaper, which Klipper does not run).
    """
    from inputshaping.judge import klipper_metrics
    from inputshaping.sensitivity import residual_vibration

    body = ShapedIn.model_validate(data)
    f, psd, normalized = _checked(body.spectrum)
    ctx = system(body)[0]
    if body.system.kind != "mode":
        raise analysis.FieldError("system.kind", "a measurement is shaped as a 'mode'")
    shapers = analysis.design(ctx, specs(body.shapers))
    out = []
    for s in shapers:
        row: dict[str, Any] = {"name": s.name, "damping": body.system.damping,
                               "vibration": None, "smoothing": None, "max_accel": None}
        if s.fir:  # Klipper rates finite impulse responses (the judge's numbers)
            k = klipper_metrics(s, (f, normalized))
            row.update(damping=k.damping, vibration=k.remaining_vibration,
                       smoothing=k.smoothing, max_accel=k.max_accel)
        row["psd"] = (psd * residual_vibration(s, f, row["damping"])).tolist()
        out.append(row)
    # an overflowing fit or metric is null, never NaN (which JSON cannot carry: a 500)
    return schema.jsonable({"frequency": f.tolist(), "shapers": out})  # type: ignore[no-any-return]


class _Slots:
    """Uploads held at once (at most UPLOAD_SLOTS), and those waiting their turn (UPLOAD_QUEUE)."""

    def __init__(self) -> None:
        self.used = 0
        self.waiting: deque[asyncio.Future[None]] = deque()
        self.mean = 1.0  # running mean of the seconds an upload holds its slot

    def retry_after(self) -> int:
        return max(1, math.ceil(self.mean * (len(self.waiting) + 1) / UPLOAD_SLOTS))

    async def _take(self) -> None:
        if self.used < UPLOAD_SLOTS and not self.waiting:
            self.used += 1
            return
        if len(self.waiting) >= UPLOAD_QUEUE:
            raise compute.BusyError(self.retry_after())
        turn: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self.waiting.append(turn)
        try:
            async with asyncio.timeout(UPLOAD_WAIT):
                await turn  # the slot is handed over by _give: `used` is unchanged
        except BaseException as exc:
            if turn.done() and not turn.cancelled():  # handed over as the wait ended
                self._give()
            else:
                self.waiting.remove(turn)
            if isinstance(exc, TimeoutError):
                raise compute.BusyError(self.retry_after()) from None
            raise

    def _give(self) -> None:
        while self.waiting:
            turn = self.waiting.popleft()
            if not turn.done():
                turn.set_result(None)
                return
        self.used -= 1

    @asynccontextmanager
    async def held(self) -> AsyncIterator[None]:
        """Hold a slot (waiting in line for it) for the body of the ``with``."""
        await self._take()
        began = asyncio.get_running_loop().time()
        try:
            yield
        finally:
            self.mean = 0.8 * self.mean + 0.2 * (asyncio.get_running_loop().time() - began)
            self._give()


def register(app: FastAPI, workers: compute.Pool) -> None:
    """Add the measurement endpoints to the designer's app.

    Parameters
    ----------
    app : FastAPI
        The app of :func:`inputshaping.web.app.create_app`.
    workers : Pool
        Its compute pool.
    """
    slots = _Slots()
    upload_errors = {**ERRORS, 413: {**ERRORS[413],
                                      "description": f"file larger than {UPLOAD_MAX} bytes"}}

    @app.post(UPLOAD_PATH, responses=upload_errors, openapi_extra={"requestBody": {
        "required": True, "content": {
            "text/csv": {"schema": {"type": "string"}},
            "multipart/form-data": {"schema": {"type": "object", "properties": {
                "file": {"type": "string", "format": "binary"}}}}}}})
    async def measurement(request: Request,
                          name: str = Query(DEFAULT_NAME, max_length=200,
                                            description="the file's name, for messages")
                          ) -> Any:
        """Identify the modes of an uploaded Klipper CSV: modes, box, spectrum.

        The body is the file itself (``curl --data-binary @raw.csv``), or a form whose first
        file part is the file (``curl -F file=@raw.csv``).
        """
        async with slots.held():  # until the file is let go: at most UPLOAD_SLOTS in memory
            data = await read_body(request.receive, UPLOAD_MAX)
            if data is None:
                return refusal(413, f"file larger than {UPLOAD_MAX} bytes "
                                    f"({UPLOAD_MAX >> 20} MiB)", "file")
            return await unless_gone(request, workers.run(
                identify_job, data, name, request.headers.get("content-type", "")))

    @app.post(f"{UPLOAD_PATH}/shaped", responses=ERRORS)
    async def shaped(body: ShapedIn, request: Request) -> dict[str, Any]:
        """The measured PSD after each shaper, with Klipper's metrics."""
        return await unless_gone(request,  # type: ignore[no-any-return]
                                  workers.run(shaped_job, body.model_dump()))


