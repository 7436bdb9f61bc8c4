"""What the designer's server checks before a request reaches the app: its Host and its body.

The Host header must name this server (a page on another site that resolves its own name to
127.0.0.1, DNS rebinding, gets 400): by default the loopback names, plus the name the server was
started with (``inputshaping serve --host NAME``; for a wildcard address, the machine's names).
A body is read here, to at most :data:`MAX_BODY` bytes counted as they arrive (whatever
Content-Length or Transfer-Encoding claim), and handed on whole; a larger one gets 413. The
bodies of the paths named ``streamed`` (file uploads) are not read here: their endpoint reads
them under its own, larger cap (:mod:`inputshaping.web.measurement`).
"""

from __future__ import annotations

import socket
from collections.abc import Iterable
from typing import Any

from fastapi.responses import JSONResponse

# largest request body accepted (a full request of the page is about 1 kB)
MAX_BODY = 64 * 1024
LOOPBACK = ("localhost", "127.0.0.1", "[::1]")
_WILDCARDS = ("", "0.0.0.0", "::")


def _bracketed(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def allowed_hosts(host: str | None = None) -> frozenset[str]:
    """The Host names a server bound to `host` answers to (lower case, without the port).

    Parameters
    ----------
    host : str, optional
        The name or address the server listens on; ``None``: loopback only.

    Returns
    -------
    frozenset of str
        The loopback names, `host`, and for a wildcard address this machine's name, its fully
        qualified name and their addresses.
    """
    names = set(LOOPBACK)
    if host is not None and host.strip().lower() not in _WILDCARDS:
        names.add(_bracketed(host.strip().lower()))
    elif host is not None:
        machine = {socket.gethostname(), socket.getfqdn()}
        names |= {n.lower() for n in machine if n}
        for name in machine:
            try:
                infos = socket.getaddrinfo(name, None)
            except OSError:
                continue
            names |= {_bracketed(str(info[4][0])) for info in infos}
    return frozenset(names)


def _host_name(value: bytes) -> str:
    text = value.decode("latin-1").strip().lower()
    if text.startswith("["):  # [::1]:8765
        return text[:text.index("]") + 1] if "]" in text else text
    return text.rsplit(":", 1)[0] if text.count(":") == 1 else text


def refusal(status: int, message: str, field: str = "body") -> JSONResponse:
    """An error answer in the API's shape."""
    return JSONResponse({"detail": [{"field": field, "message": message}]}, status_code=status)


class Guard:
    """ASGI middleware: refuse a foreign Host (400) and a body over MAX_BODY (413).

    Parameters
    ----------
    app : ASGI app
        The app behind the guard.
    hosts : iterable of str
        The Host names accepted (see :func:`allowed_hosts`).
    streamed : iterable of str, optional
        Paths whose endpoint reads and caps its body itself.
    """

    def __init__(self, app: Any, hosts: Iterable[str], streamed: Iterable[str] = ()) -> None:
        self.app = app
        self.hosts = frozenset(hosts)
        self.streamed = frozenset(streamed)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        """Check one request, then pass it on (with its body read) or answer it."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        host = dict(scope["headers"]).get(b"host")
        name = "" if host is None else _host_name(host)
        if name not in self.hosts:
            await refusal(400, f"Host {name!r} is not a name of this server (start it with "
                               "--host NAME to answer to NAME)", "host")(scope, receive, send)
            return
        if scope["method"] in {"GET", "HEAD", "OPTIONS"} or scope["path"] in self.streamed:
            await self.app(scope, receive, send)
            return
        body, more = b"", True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            body += message.get("body", b"")
            more = message.get("more_body", False)
            if len(body) > MAX_BODY:
                await refusal(413, f"request body larger than {MAX_BODY} bytes")(
                    scope, receive, send)
                return
        replayed = False

        async def replay() -> Any:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()  # after the body: the disconnect, if the client goes

        await self.app(scope, replay, send)
