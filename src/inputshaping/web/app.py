"""The designer's ASGI app: the page, its static files and the JSON endpoints.

Endpoints (documented with their schemas at ``/api`` (plain HTML, works offline), ``/docs``
(FastAPI's Swagger page, whose assets come from a CDN) and ``/openapi.json``):

``GET /``
    The page (``static/index.html``); ``/static/app.js`` its script; ``/static/plotly.min.js``
    plotly.js as shipped inside the installed ``plotly`` package (no internet needed).
``GET /api/catalog``
    The shapers on offer with their parameters, and the caps on a request.
``POST /api/design``
    Design shapers for a system; answers the shaper JSON of each (the library's schema).
``POST /api/analyze``
    Everything the page shows: impulses or frequency responses, sensitivity along frequency and
    along the diagonal, the frequency x damping surface of one shaper, step responses and a
    table of metrics.
``POST /api/export``
    One shaper as a download, by the library's exporters: the shaper JSON, a C header for the
    ishape C library, or a RepRapFirmware ``M593`` command.

Bad input is answered with HTTP 422 and ``{"detail": [{"field": ..., "message": ...}]}``; any
other failure with 500 and a fixed message (the traceback goes to the server's log only). At
most ``COMPUTE_SLOTS`` requests compute at once; one that waits longer than ``BUSY_WAIT`` s
gets 503; a body over ``MAX_BODY`` bytes gets 413 (411 without a
Content-Length). Nothing from a request is written to disk.
"""

from __future__ import annotations

import html
import json
import logging
import re
import threading
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from inputshaping import _validation as check
from inputshaping import schema
from inputshaping.protocol import is_filter
from inputshaping.web import analysis
from inputshaping.web.catalog import KINDS

STATIC = Path(__file__).parent / "static"
log = logging.getLogger("inputshaping.web")


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SystemIn(_Body):
    """The machine: one vibration mode, or an overhead crane (its pendulum mode)."""

    kind: str = Field("mode", description="'mode' or 'crane'")
    frequency: float = Field(1.0, description="natural frequency [Hz], > 0 (mode)")
    damping: float = Field(0.0, description="damping ratio, in [0, 1) (mode)")
    rope_length: float = Field(0.8, description="rope length [m], > 0 (crane)")


class BoxIn(_Body):
    """The uncertainty box the shapers are judged (and the robust shaper designed) on."""

    frequency: tuple[float, float] | None = Field(
        None, description="frequency range [Hz]; default nominal +-20 %")
    damping: tuple[float, float] | None = Field(
        None, description="damping range; default nominal +-0.02")
    rope_length: tuple[float, float] | None = Field(
        None, description="rope lengths [m] (crane; sets the frequency box); default +-25 %")


class MoveIn(_Body):
    """The crane's point-to-point move (X axis), a trapezoidal velocity profile."""

    distance: float = Field(1.2, description="[m], > 0")
    max_velocity: float = Field(0.4, description="[m/s], > 0")
    max_acceleration: float = Field(0.8, description="[m/s^2], > 0")
    fs: float = Field(100.0, description="command rate [Hz] for impulse shapers, > 0")


class ShaperIn(_Body):
    """One shaper: a kind of ``/api/catalog`` and its parameters (defaults from the catalog)."""

    kind: str = Field(description="a name from /api/catalog, e.g. 'zvd'")
    params: dict[str, float | int | str] = Field(default_factory=dict)


class GridIn(_Body):
    """Sizes of the computed curves (capped, see /api/catalog)."""

    curve: int = 801
    surface_frequencies: int = 121
    surface_dampings: int = 61
    response_samples: int = 1500


class DesignIn(_Body):
    """Shapers to design for a system."""

    system: SystemIn = SystemIn()
    box: BoxIn = BoxIn()
    vtol: float = Field(0.05, description="tolerated residual vibration, in (0, 1)")
    shapers: list[ShaperIn]


class AnalyzeIn(DesignIn):
    """Shapers to design and compare."""

    selected: int = Field(0, description="index of the shaper whose surface is drawn")
    definition: str = Field("auto", description="residual vibration: 'auto' (eq. 1 for "
                                                "impulse shapers, |H| for IIR), 'eq1', 'ratio'")
    grid: GridIn = GridIn()
    move: MoveIn = MoveIn()


class ExportIn(_Body):
    """One shaper to download, in one of the library's export formats."""

    system: SystemIn = SystemIn()
    box: BoxIn = BoxIn()
    vtol: float = 0.05
    shaper: ShaperIn
    format: str = Field("json", description="'json', 'c-header' or 'rrf' (RepRapFirmware)")
    fs: float | None = Field(
        None, description="sampling rate [Hz]: discretizes an impulse shaper (required for "
                          "'c-header'); an IIR shaper keeps its own")
    name: str | None = Field(None, description="C macro prefix for 'c-header'")


# export format -> (file suffix, media type)
_FILES = {"json": (".json", "application/json"), "c-header": (".h", "text/x-c"),
          "rrf": ("-m593.g", "text/plain")}


class ErrorItem(BaseModel):
    """One problem with a request."""

    field: str = Field(description="the request field, e.g. 'shapers[1].params.vtol' "
                                   "('' when none)")
    message: str = Field(description="what is wrong and the allowed range")


class ErrorOut(BaseModel):
    """The body of every error answer."""

    detail: list[ErrorItem]


_ERRORS: dict[int | str, dict[str, Any]] = {
    422: {"model": ErrorOut, "description": "bad input: the field and the allowed range"},
    413: {"model": ErrorOut, "description": "request body too large (411: no Content-Length)"},
    503: {"model": ErrorOut, "description": "busy: every compute slot stayed taken"},
    500: {"model": ErrorOut, "description": "internal error (details in the server log only)"},
}


def _system(body: DesignIn | ExportIn, move: MoveIn | None = None) -> tuple[Any, Any]:
    """The design context and, for a crane, the move."""
    s, b = body.system, body.box
    with analysis.field("system.kind"):
        kind = check.choice("kind", s.kind, ("mode", "crane"))
    if kind == "mode":
        if b.rope_length is not None:
            raise analysis.FieldError("box.rope_length", "only for system.kind 'crane'")
        return analysis.context(s.frequency, s.damping, b.frequency, b.damping,
                                body.vtol), None
    for name in ("frequency", "damping"):
        if getattr(b, name) is not None:
            raise analysis.FieldError(f"box.{name}", "a crane's box is given by box.rope_length")
    m = move or MoveIn()
    return analysis.crane(s.rope_length, b.rope_length, body.vtol, distance=m.distance,
                          max_velocity=m.max_velocity, max_acceleration=m.max_acceleration,
                          fs=m.fs)


def _context(body: DesignIn | ExportIn) -> Any:
    return _system(body)[0]


def _specs(shapers: list[ShaperIn]) -> list[dict[str, Any]]:
    return [s.model_dump() for s in shapers]


# requests computing at once; the others wait their turn (up to BUSY_WAIT s, then 503)
COMPUTE_SLOTS = 2
BUSY_WAIT = 30.0


class BusyError(Exception):
    """Every compute slot stayed taken for BUSY_WAIT seconds."""


def _slots(gate: threading.BoundedSemaphore) -> Callable[[], AbstractContextManager[None]]:
    @contextmanager
    def slot() -> Iterator[None]:
        if not gate.acquire(timeout=BUSY_WAIT):
            raise BusyError
        try:
            yield
        finally:
            gate.release()

    return slot


# largest request body accepted (a full request of the page is about 1 kB)
MAX_BODY = 64 * 1024


def _refuse(status: int, message: str) -> JSONResponse:
    return JSONResponse({"detail": [{"field": "body", "message": message}]}, status_code=status)


class _BodyLimit:
    """ASGI middleware: refuse a body over MAX_BODY before it is read into memory.

    A request with a body must state its length (browsers always do), so nothing is read to
    find out; the server (uvicorn) holds the client to the length it stated.
    """

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http" and scope["method"] not in {"GET", "HEAD", "OPTIONS"}:
            length = dict(scope["headers"]).get(b"content-length")
            refusal = (_refuse(411, "a request body must state its Content-Length")
                       if length is None or not length.isdigit() else
                       _refuse(413, f"request body larger than {MAX_BODY} bytes")
                       if int(length) > MAX_BODY else None)
            if refusal is not None:
                await refusal(scope, receive, send)
                return
        await self.app(scope, receive, send)


def _unprocessable(errors: list[dict[str, str]]) -> JSONResponse:
    return JSONResponse({"detail": errors}, status_code=422)


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc[1:] if loc and loc[0] == "body" else loc:
        out += f"[{part}]" if isinstance(part, int) else f".{part}" if out else str(part)
    return out or "body"


def _type(prop: dict[str, Any]) -> str:
    if "$ref" in prop:
        return prop["$ref"].rsplit("/", 1)[-1]
    if "anyOf" in prop:
        return " | ".join(_type(p) for p in prop["anyOf"])
    if prop.get("type") == "array":
        return f"list[{_type(prop.get('items', {}))}]"
    return str(prop.get("type", "any"))


def _docs_page(spec: dict[str, Any]) -> str:
    """The endpoints and their request fields as plain HTML (``/docs`` needs a CDN)."""
    out = ["<!doctype html><meta charset=utf-8><title>inputshaping designer API</title>",
           "<style>body{font:14px system-ui;margin:2em;max-width:60em}td,th{padding:2px 8px;"
           "text-align:left;vertical-align:top}code{background:#f3f3f3}</style>",
           f"<h1>{html.escape(spec['info']['title'])} API</h1>",
           "<p>JSON in, JSON out; errors are <code>{\"detail\": [{\"field\": ..., "
           "\"message\": ...}]}</code>. Machine-readable: <a href=/openapi.json>"
           "/openapi.json</a>.</p>"]
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            out.append(f"<h2><code>{method.upper()} {html.escape(path)}</code></h2>"
                       f"<p>{html.escape(op.get('description', op.get('summary', '')))}</p>")
            ref = (op.get("requestBody", {}).get("content", {}).get("application/json", {})
                   .get("schema", {}).get("$ref"))
            if ref:
                body = ref.rsplit("/", 1)[-1]
                out.append(f"<p>Body: <a href=#{body}>{body}</a></p>")
            codes = ", ".join(f"{c}: {html.escape(r['description'])}"
                              for c, r in op.get("responses", {}).items())
            out.append(f"<p>Answers: {codes}</p>")
    out.append("<h2>Objects</h2>")
    for name, schema_ in spec.get("components", {}).get("schemas", {}).items():
        if "properties" not in schema_ or name.endswith("ValidationError"):
            continue
        out.append(f"<h3 id={name}>{name}</h3><p>{html.escape(schema_.get('description', ''))}"
                   "</p><table><tr><th>field</th><th>type</th><th>default</th><th></th></tr>")
        for field_name, prop in schema_["properties"].items():
            default = html.escape(json.dumps(prop["default"])) if "default" in prop else (
                "required" if field_name in schema_.get("required", ()) else "")
            out.append(f"<tr><td><code>{field_name}</code></td><td>{html.escape(_type(prop))}"
                       f"</td><td>{default}</td>"
                       f"<td>{html.escape(prop.get('description', ''))}</td></tr>")
        out.append("</table>")
    return "\n".join(out)


def create_app() -> FastAPI:
    """Build the app (a new instance each call; it holds no state)."""
    app = FastAPI(title="inputshaping designer", version="1",
                  description="Design and compare input shapers; every number comes from "
                              "the inputshaping library.")

    app.state.compute = threading.BoundedSemaphore(COMPUTE_SLOTS)
    slot = _slots(app.state.compute)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        return _unprocessable([{"field": _loc(tuple(e.get("loc", ()))), "message": e["msg"]}
                               for e in exc.errors()])

    @app.exception_handler(analysis.FieldError)
    async def _bad_field(_: Request, exc: analysis.FieldError) -> JSONResponse:
        return _unprocessable([{"field": exc.field, "message": exc.message}])

    app.add_middleware(_BodyLimit)

    @app.exception_handler(BusyError)
    async def _busy(_: Request, __: BusyError) -> JSONResponse:
        return JSONResponse({"detail": [{"field": "", "message": "busy: try again"}]},
                            status_code=503)

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        log.error("internal error on %s", request.url.path, exc_info=exc)
        return JSONResponse({"detail": [{"field": "", "message": "internal error"}]},
                            status_code=500)

    @app.get("/", include_in_schema=False)
    def page() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    @app.get("/static/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        path = resources.files("plotly") / "package_data" / "plotly.min.js"
        return FileResponse(str(path), media_type="text/javascript",
                            headers={"Cache-Control": "max-age=86400"})

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/api", include_in_schema=False)
    def api_docs() -> HTMLResponse:
        return HTMLResponse(_docs_page(app.openapi()))

    @app.get("/api/catalog")
    def catalog() -> dict[str, Any]:
        """The shapers on offer, their parameters and the caps on a request."""
        return {"shapers": [k.describe() for k in KINDS.values()],
                "limits": {k: list(v) for k, v in analysis.LIMITS.items()}}

    @app.post("/api/design", responses=_ERRORS)
    def design(body: DesignIn) -> dict[str, Any]:
        """Design the shapers; each as the library's shaper JSON."""
        with slot():
            shapers = analysis.design(_context(body), _specs(body.shapers))
        return {"shapers": [schema.to_dict(s) for s in shapers]}

    @app.post("/api/analyze", responses=_ERRORS)
    def analyze(body: AnalyzeIn) -> dict[str, Any]:
        """Design and compare the shapers: curves, surface, responses and metrics."""
        ctx, move = _system(body, body.move)
        g = body.grid
        grids = analysis.Grids.checked(g.curve, g.surface_frequencies, g.surface_dampings,
                                       g.response_samples)
        specs = _specs(body.shapers)
        with slot():
            shapers = analysis.design(ctx, specs)
            return analysis.analyze(ctx, specs, shapers, grids, selected=body.selected,
                                    move=move, definition=body.definition)

    @app.post("/api/export", responses=_ERRORS)
    def export(body: ExportIn) -> Response:
        """One shaper as a file to download: shaper JSON, C header or RepRapFirmware command."""
        from inputshaping import export as exporter

        with analysis.field("format"):
            fmt = check.choice("format", body.format, exporter.FORMATS)
        with slot():
            shaper = analysis.design_one(_context(body), body.shaper.model_dump(), "shaper")
        # an IIR shaper runs at its own rate: a rate sent along for impulse shapers is dropped
        fs = None if is_filter(shaper) else body.fs
        try:
            text = exporter.export(shaper, fmt, fs, body.name)
        except check.ParameterError as exc:
            message = str(exc)
            where = next((f for f in ("fs", "name") if message.startswith(f"{f} ")), "shaper")
            raise analysis.FieldError(where, message) from None
        suffix, media = _FILES[fmt]
        stem = re.sub(r"[^A-Za-z0-9_-]", "_", shaper.name or body.shaper.kind)
        return Response(text, media_type=media,
                        headers={"Content-Disposition": f'attachment; filename="{stem}{suffix}"'})

    return app
