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
``POST /api/measurement``, ``POST /api/measurement/shaped``
    A Klipper CSV uploaded: its modes, box and spectrum; the spectrum after each shaper
    (:mod:`inputshaping.web.measurement`, whose upload has its own cap).

Requests are the models of :mod:`inputshaping.web.models`: a shaper is
``{"design": <name>, "params": {...}}`` (``"kind"`` for the name is deprecated, still accepted).
Bad input is answered with HTTP 422 and ``{"detail": [{"field": ..., "message": ...}]}``, and so
is a request that would exceed its memory or time budget (:mod:`inputshaping.web.compute`);
any other failure with 500 and a fixed message (the traceback goes to the server's log only).
Closed-form impulse designs (:data:`CHEAP_KINDS`) are computed beside the event loop; the rest in
worker processes behind a bounded queue: when it is full the answer is 503 with ``Retry-After``,
and a request whose client disconnects is cancelled (its worker killed). A body over
``guard.MAX_BODY`` bytes (counted as read) gets 413, one that comes too slowly 408, a Host header
that is not this server's 400 (:mod:`inputshaping.web.guard`); a client that goes away is one
short line in the log. The OpenAPI schema states the enums and ranges the models
enforce; numbers are strict (``"2001"`` is not a number, ``2001.0`` not an integer). Nothing from
a request is written to disk.
"""

from __future__ import annotations

import asyncio
import html
import json
import logging
import re
from collections.abc import AsyncIterator, Awaitable, Callable, Iterable
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from inputshaping import _validation as check
from inputshaping import schema
from inputshaping.designs import cheap_names
from inputshaping.web import analysis, compute, guard
from inputshaping.web.catalog import KINDS
from inputshaping.web.models import (
    ERRORS,
    AnalyzeIn,
    BoxIn,
    DesignIn,
    ExportIn,
    GoneError,
    GridIn,
    MoveIn,
    ShaperIn,
    SystemIn,
    design_name,
    errors,
    specs,
    system,
    unless_gone,
)

__all__ = ["CHEAP_KINDS", "CHEAP_SLOTS", "MAX_SETTLE", "AnalyzeIn", "BoxIn", "DesignIn",
           "ExportIn", "GridIn", "MoveIn", "ShaperIn", "SystemIn", "analyze_job", "create_app",
           "design_job", "export_job"]

STATIC = Path(__file__).parent / "static"
log = logging.getLogger("inputshaping.web")


# export format -> (file suffix, media type)
_FILES = {"json": (".json", "application/json"), "c-header": (".h", "text/x-c"),
          "rrf": ("-m593.g", "text/plain"), "klipper": ("-printer.cfg", "text/plain")}


_EXPORTED = {200: {"description": "the file, in the media type of its format",
                   "content": {"application/json": {"schema": {"type": "object"}},
                               "text/x-c": {"schema": {"type": "string"}},
                               "text/plain": {"schema": {"type": "string"}}}}}


# closed-form impulse designs (milliseconds): computed beside the event loop, not queued
CHEAP_KINDS = cheap_names()
# cheap computations at once; one more is answered 503
CHEAP_SLOTS = 8
# an IIR shaper's step must settle (to 1e-9) within this many samples for the page's costs
MAX_SETTLE = 2_000_000


def design_job(data: dict[str, Any]) -> dict[str, Any]:
    """``POST /api/design``'s computation (run in a worker or beside the event loop)."""
    body = DesignIn.model_validate(data)
    shapers = analysis.design(system(body)[0], specs(body.shapers))
    return {"shapers": [schema.to_dict(s) for s in shapers]}


def _affordable(shapers: list[Any]) -> None:
    """Refuse, before any of it runs, a filter whose settled step would be too long to make."""
    for i, s in enumerate(shapers):
        if not s.fir:  # its step only settles: it could run for long
            with analysis.field(f"shapers[{i}]"):
                n = s.settle_window(1e-9)
            if n > MAX_SETTLE:
                raise analysis.FieldError(
                    f"shapers[{i}]", f"its step needs {n:.3g} samples to settle to 1e-9 (cap "
                                     f"{MAX_SETTLE:.0e}): widen the band or lower the order")


def analyze_job(data: dict[str, Any]) -> dict[str, Any]:
    """``POST /api/analyze``'s computation (run in a worker)."""
    body = AnalyzeIn.model_validate(data)
    ctx, move = system(body, body.move)
    g = body.grid
    grids = analysis.Grids.checked(g.curve, g.surface_frequencies, g.surface_dampings,
                                   g.response_samples)
    wanted = specs(body.shapers)
    shapers = analysis.design(ctx, wanted)
    _affordable(shapers)
    return analysis.analyze(ctx, wanted, shapers, grids, selected=body.selected, move=move,
                            definition=body.definition)


# the page's designs Klipper runs by name (its shaper_type), with the humps of an EI
_KLIPPER_TYPES = {("zv", 1): "zv", ("mzv", 1): "mzv", ("zvd", 1): "zvd", ("ei", 1): "ei",
                  ("ei", 2): "2hump_ei", ("ei", 3): "3hump_ei"}


def klipper_text(body: ExportIn, ctx: Any) -> str:
    """A printer.cfg ``[input_shaper]`` section: Klipper's named shaper for the system's mode.

    Klipper builds its own shaper from the type, frequency and damping (its EIs are fitted at
    vtol 5 %), so the page's design must be one of its types, and an EI at vtol 0.05.
    """
    from inputshaping.calibrate.klipper import klipper_shaper

    params = body.shaper.params.model_dump()
    name = design_name(body.shaper)
    kind = _KLIPPER_TYPES.get((name, params.get("humps", 1)))
    if kind is None or (name == "ei" and params.get("vtol") != 0.05):
        raise analysis.FieldError("format", f"Klipper runs zv, mzv, zvd and the 1-3 hump EI at "
                                            f"vtol 0.05 by name, not {name} with {params}: "
                                            "export a C header or the shaper JSON instead")
    with analysis.field("system.damping"):  # Klipper's own range of damping for the type
        klipper_shaper(kind, ctx.frequency, ctx.damping)
    lines = [f"# {name} at {ctx.frequency:.6g} Hz, damping {ctx.damping:.4g}; Klipper builds "
             "its own (written by the inputshaping designer)", "[input_shaper]"]
    for axis in ("x", "y"):
        lines += [f"shaper_type_{axis}: {kind}", f"shaper_freq_{axis}: {ctx.frequency:.3f}",
                  f"damping_ratio_{axis}: {ctx.damping:.4f}"]
    return "\n".join(lines) + "\n"


def export_job(data: dict[str, Any]) -> tuple[str, str]:
    """``POST /api/export``'s computation: the text and the file's stem."""
    from inputshaping import export as exporter

    body = ExportIn.model_validate(data)
    if body.format == "klipper":
        ctx = system(body)[0]
        if body.system.kind != "mode":
            raise analysis.FieldError("system.kind", "a Klipper section is for a printer's "
                                                     "mode (system.kind 'mode')")
        return klipper_text(body, ctx), design_name(body.shaper) or "shaper"

    shaper = analysis.design_one(system(body)[0], specs([body.shaper])[0], "shaper")
    # a shaper with a rate of its own runs at it: the rate sent along is for those without
    fs = body.fs if shaper.fs is None else None
    try:
        text = exporter.export(shaper, body.format, fs, body.name)
    except check.ParameterError as exc:
        message = str(exc)
        where = next((f for f in ("fs", "name") if message.startswith(f"{f} ")), "shaper")
        raise analysis.FieldError(where, message) from None
    return text, re.sub(r"[^A-Za-z0-9_-]", "_", shaper.name or design_name(body.shaper))


class _Cheap:
    """Cheap jobs run in threads beside the event loop, at most CHEAP_SLOTS at once."""

    def __init__(self) -> None:
        self.running = 0

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        if self.running >= CHEAP_SLOTS:
            raise compute.BusyError(1)
        self.running += 1
        try:
            return await asyncio.to_thread(fn, *args)
        finally:
            self.running -= 1


def _unprocessable(errors: list[dict[str, str]]) -> JSONResponse:
    return JSONResponse({"detail": errors}, status_code=422)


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


def _handlers(app: FastAPI) -> None:
    """Answer every failure in the API's error shape (never a traceback to the client)."""

    @app.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        return _unprocessable(errors(list(exc.errors())))

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        # a body that is not JSON (400), an unknown path (404): errors keep their one shape
        return JSONResponse({"detail": [{"field": "body" if exc.status_code == 400 else "",
                                         "message": str(exc.detail)}]},
                            status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(analysis.FieldError)
    async def _bad_field(_: Request, exc: analysis.FieldError) -> JSONResponse:
        return _unprocessable([{"field": exc.field, "message": exc.message}])

    @app.exception_handler(compute.RefusedError)
    async def _refused(_: Request, exc: compute.RefusedError) -> JSONResponse:
        return _unprocessable([{"field": exc.field, "message": exc.message}])

    @app.exception_handler(check.ParameterError)
    @app.exception_handler(check.DesignError)
    async def _library(_: Request, exc: ValueError) -> JSONResponse:
        return _unprocessable([{"field": "", "message": str(exc)}])

    @app.exception_handler(compute.OverBudgetError)
    async def _over(_: Request, exc: compute.OverBudgetError) -> JSONResponse:
        return _unprocessable([{"field": "", "message": exc.message}])

    @app.exception_handler(compute.BusyError)
    async def _busy(_: Request, exc: compute.BusyError) -> JSONResponse:
        return JSONResponse({"detail": [{"field": "", "message": "busy: try again"}]},
                            status_code=503, headers={"Retry-After": str(exc.retry_after)})

    @app.exception_handler(guard.SlowBodyError)
    async def _slow(_: Request, exc: guard.SlowBodyError) -> JSONResponse:
        return guard.refusal(408, str(exc))

    @app.exception_handler(GoneError)
    async def _gone(request: Request, __: GoneError) -> Response:
        guard.gone(request.method, request.url.path)
        return Response(status_code=499)  # nobody reads it: the client has gone

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        log.error("internal error on %s", request.url.path, exc_info=exc)
        return JSONResponse({"detail": [{"field": "", "message": "internal error"}]},
                            status_code=500)


def _pages(app: FastAPI) -> None:
    """The page, its static files, the plain API page and the catalog."""
    index = (STATIC / "index.html").read_bytes()  # served from memory: no file read per hit

    @app.get("/", include_in_schema=False)
    async def page() -> HTMLResponse:
        return HTMLResponse(index)

    @app.get("/static/plotly.min.js", include_in_schema=False)
    async def plotly_js() -> FileResponse:
        path = resources.files("plotly") / "package_data" / "plotly.min.js"
        return FileResponse(str(path), media_type="text/javascript",
                            headers={"Cache-Control": "max-age=86400"})

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/api", include_in_schema=False)
    async def api_docs() -> HTMLResponse:
        return HTMLResponse(_docs_page(app.openapi()))

    @app.get("/api/catalog")
    async def catalog() -> dict[str, Any]:
        """The shapers on offer (``design``: the name a request gives), their parameters, caps."""
        return {"shapers": [{**k.describe(), "design": k.name} for k in KINDS.values()],
                "limits": {k: list(v) for k, v in analysis.LIMITS.items()}}


def _designs(app: FastAPI, workers: compute.Pool) -> None:
    """The JSON endpoints that design, compare and export shapers."""
    cheap = _Cheap()

    def runner(names: list[str]) -> Callable[..., Awaitable[Any]]:
        return cheap.run if set(names) <= CHEAP_KINDS else workers.run

    @app.post("/api/design", responses=ERRORS)
    async def design(body: DesignIn, request: Request) -> dict[str, Any]:
        """Design the shapers; each as the library's shaper JSON."""
        run = runner([design_name(s) for s in body.shapers])
        job = run(design_job, body.model_dump())
        return await unless_gone(request, job)  # type: ignore[no-any-return]

    @app.post("/api/analyze", responses=ERRORS)
    async def analyze(body: AnalyzeIn, request: Request) -> dict[str, Any]:
        """Design and compare the shapers: curves, surface, responses and metrics."""
        job = workers.run(analyze_job, body.model_dump())
        return await unless_gone(request, job)  # type: ignore[no-any-return]

    @app.post("/api/export", responses={**ERRORS, **_EXPORTED}, response_class=Response)
    async def export(body: ExportIn, request: Request) -> Response:
        """One shaper as a file to download: shaper JSON, C header or RepRapFirmware command."""
        text, stem = await unless_gone(request, runner([design_name(body.shaper)])(export_job,
                                                                            body.model_dump()))
        suffix, media = _FILES[body.format]
        return Response(text, media_type=media,
                        headers={"Content-Disposition": f'attachment; filename="{stem}{suffix}"'})


def create_app(hosts: Iterable[str] | None = None, pool: compute.Pool | None = None) -> FastAPI:
    """Build the app (a new instance each call).

    Parameters
    ----------
    hosts : iterable of str, optional
        Host names the app answers to (default: the loopback names; see
        :func:`inputshaping.web.guard.allowed_hosts`).
    pool : Pool, optional
        The worker processes that compute (default: a new :class:`~compute.Pool`, started on
        the first request that needs it, stopped when the app shuts down).

    Returns
    -------
    FastAPI
        The app.
    """
    from inputshaping.web import measurement

    workers = compute.Pool() if pool is None else pool

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        workers.close()

    app = FastAPI(title="inputshaping designer", version="1", lifespan=lifespan,
                  description="Design and compare input shapers; every number comes from "
                              "the inputshaping library. A shaper is named by 'design' "
                              "('kind' is its deprecated spelling, still accepted).")
    app.state.pool = workers
    app.add_middleware(guard.Guard, hosts=guard.allowed_hosts() if hosts is None else hosts,
                       streamed={measurement.UPLOAD_PATH})
    _handlers(app)
    _pages(app)
    _designs(app, workers)
    measurement.register(app, workers)
    return app
