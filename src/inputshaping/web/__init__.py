"""The shaper designer in the browser: a small ASGI app (FastAPI + uvicorn) over the library.

``inputshaping serve [--port 8765] [--host 127.0.0.1]`` starts it; the endpoints are listed in
:mod:`inputshaping.web.app` and at ``/docs``. The page adds no numerics of its own: every number
it shows comes from the library's functions.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from inputshaping import _validation as check

__all__ = ["create_app", "running", "serve"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


def create_app(hosts: Any = None) -> Any:
    """Build the designer's ASGI app (see :mod:`inputshaping.web.app`).

    Parameters
    ----------
    hosts : iterable of str, optional
        Host header names it answers to; default the loopback names.

    Returns
    -------
    FastAPI
        The app.
    """
    from inputshaping.web.app import create_app as build

    return build(hosts)


def _config(host: str, port: int) -> Any:
    import uvicorn

    from inputshaping.web.guard import allowed_hosts

    port = check.integer("port", port, 0, 65535)
    return uvicorn.Config(create_app(allowed_hosts(host)), host=host, port=port,
                          log_level="warning", access_log=False)


def _listen(host: str, port: int) -> socket.socket:
    """A socket bound to (host, port); a taken port or unknown host is a ParameterError."""
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0]
        sock = socket.socket(family, kind, proto)
    except OSError as exc:
        raise check.ParameterError(f"host {host!r} cannot be used: {exc}") from None
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(2048)  # connectable from the moment its address is printed
    except OSError as exc:
        sock.close()
        raise check.ParameterError(
            f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    return sock


def serve(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
    """Serve the designer until interrupted; prints its address first.

    Parameters
    ----------
    host : str, optional
        Interface to bind; the default, ``127.0.0.1``, is reachable from this machine only.
        The server answers only requests whose Host header is a loopback name or `host` (for
        ``0.0.0.0``, also this machine's names): to reach it by another name, bind that name.
    port : int, optional
        TCP port, 0..65535 (0: any free port).

    Raises
    ------
    ParameterError
        If the port is taken (or not allowed) or the host unknown.
    """
    import uvicorn

    server = uvicorn.Server(_config(host, port))
    sock = _listen(host, server.config.port)
    bound = sock.getsockname()
    print(f"inputshaping designer on http://{host}:{bound[1]}/  (Ctrl-C stops it)", flush=True)
    server.run(sockets=[sock])


@contextmanager
def running(host: str = DEFAULT_HOST, port: int = 0) -> Iterator[str]:
    """Run the designer in a background thread; yields its base URL, stops it on exit.

    For tests and the screenshot script; ``port=0`` takes any free port.
    """
    import uvicorn

    server = uvicorn.Server(_config(host, port))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        while not server.started:
            if not thread.is_alive():
                raise RuntimeError("the designer's server did not start")
            thread.join(0.02)
        bound = server.servers[0].sockets[0].getsockname()
        yield f"http://{bound[0]}:{bound[1]}"
    finally:
        server.should_exit = True
        thread.join(10)
