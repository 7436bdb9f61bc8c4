"""The designer server under abuse (issue 14): budgets, no 500, body cap, Host, schema, load.

Each reproducer of the issue is a test here, and each class of fault has a neighbour test that
tries the same fault with other values.
"""

import asyncio
import contextlib
import json
import socket
import statistics
import threading
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from threadpoolctl import threadpool_info

import inputshaping as ish
from inputshaping import _validation as check
from inputshaping.iir import iir_bandstop
from inputshaping.web import app as web_app
from inputshaping.web import catalog, compute, create_app, guard, models, running
from sizes import FULL

LOCAL = "http://localhost"
# a pure-Python computation (signals are handled between its bytecodes) of many CPU seconds
SLOW = (statistics.mean, range(10**10))


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(), base_url=LOCAL) as c:  # `with`: the workers stop at the end
        yield c


def peak_bytes(fn):
    """The largest memory `fn` held at once (numpy reports its arrays to tracemalloc)."""
    tracemalloc.start()
    try:
        with contextlib.suppress(check.DesignError):
            fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# --- 1. allocations sized by user input are bounded before they are made (library) -------
def test_iir_for_range_with_a_tiny_vtol_stays_small():
    # the issue's reproducer asked for 17 GiB (a settle window of 2e9 samples)
    def run():
        s = ish.iir_for_range((0.8, 1.2), 6e-8, 100.0, family="cheby2")
        assert s.design["max_vibration"] <= 6e-8 * (1 + 1e-9)

    assert peak_bytes(run) < 200e6


@pytest.mark.parametrize(("family", "order", "fs", "band"), [
    ("ellip", 20, 10.0, (0.2, 1.0)),       # the issue's 500 after 3.5 GB
    ("cheby2", 20, 2000.0, (0.2, 0.201)),  # neighbours: narrow bands far below fs
    ("butter", 12, 2000.0, (0.05, 0.0505)),
    ("cheby1", 16, 1000.0, (0.1, 0.1005)),
    ("notch", 2, 2000.0, (0.01, 0.0101)),
])
def test_a_filter_that_settles_too_slowly_is_refused_before_allocating(family, order, fs, band):
    s = iir_bandstop(order, band, fs, family=family, attenuation_db=3.0, ripple_db=0.1)
    assert s.settle_window(1e-9) > 50_000_000  # a case of the class: past the cap
    with pytest.raises(check.DesignError, match="cannot settle"):
        s.shape(np.ones(1))
    assert peak_bytes(lambda: s.shape(np.ones(1))) < 10e6


def test_a_huge_tail_is_refused_before_allocating():
    s = iir_bandstop(4, (1.0, 2.0), 100.0)
    for tail in (10**12, 50_000_000):
        with pytest.raises(check.ParameterError, match="samples"):
            s.shape(np.ones(1), tail=tail)
    assert s.shape(np.ones(1), tail=10).size == 11


# --- 3. cv at subnormal frequencies: fixed at the source ----------------------------------
@pytest.mark.parametrize("f", [5e-324, 1e-310, 1e-309])
@pytest.mark.parametrize("humps", [1, 2, 3, 4])
def test_cv_at_a_frequency_whose_times_overflow_is_a_parameter_error(f, humps):
    with pytest.raises(check.ParameterError, match="frequency"):
        ish.cv(f, 0.0, humps=humps)


@pytest.mark.parametrize("f", [1e-6, 1e-3, 1e3, 1e9])  # the range check.frequency allows
@pytest.mark.parametrize(("damping", "along"), [(0.0, "diagonal"), (0.05, "frequency")])
def test_cv_scales_with_frequency(f, damping, along):
    unit = ish.cv(1.0, damping, humps=2, along=along)
    s = ish.cv(f, damping, humps=2, along=along)
    assert np.all(np.isfinite(s.times))
    np.testing.assert_allclose(s.times * f, unit.times, rtol=1e-12)
    np.testing.assert_allclose(s.amplitudes, unit.amplitudes, rtol=1e-12)


# --- 1./2./3. no input answers 500 ---------------------------------------------------------
def no_500(r):
    assert r.status_code != 500, r.text
    assert "Traceback" not in r.text
    return r


def test_the_issues_requests_are_422_or_200(client):
    box = {"format": "json", "shaper": {"kind": "iir_box", "params": {}}, "vtol": 6e-8}
    assert no_500(client.post("/api/export", json=box)).status_code in {200, 422}
    ellip = {"kind": "iir", "params": {"family": "ellip", "order": 20, "fs": 10,
                                       "attenuation_db": 3, "ripple_db": 0.1,
                                       "band_low": 0.2, "band_high": 1.0}}
    r = client.post("/api/analyze", json={"shapers": [ellip]})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "shapers[0]"
    assert "settle" in r.json()["detail"][0]["message"]
    r = client.post("/api/analyze", json={"system": {"frequency": 1.0000000000000002e100},
                                          "shapers": [{"kind": "zv"}]})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "system.frequency"
    for f in (5e-324, 1e-310, 2.2e-308):
        system = {"frequency": f}
        no_500(client.post("/api/design", json={"system": system, "shapers": [{"kind": "cv"}]}))
        no_500(client.post("/api/export", json={"system": system, "shaper": {"kind": "cv"},
                                                "format": "rrf"}))


EXTREMES = [{"frequency": f} for f in (5e-324, 1e-310, 2.2e-308, 1e-300, 1e100)] + [
    {"frequency": 2.0, "damping": z} for z in (0.9, 0.999999)]


@pytest.mark.parametrize("system", EXTREMES, ids=[json.dumps(s) for s in EXTREMES])
def test_every_kind_at_extreme_systems_is_never_500(client, system):
    # make test: each kind through one of design and export, in turn from one system to the
    # next (every kind meets both endpoints over the systems; each endpoint designs it anew);
    # make test-full: both for every kind at every system
    turn = EXTREMES.index(system)
    for i, kind in enumerate(catalog.KINDS):
        if FULL or (i + turn) % 2 == 0:
            no_500(client.post("/api/design", json={"system": system,
                                                    "shapers": [{"kind": kind}]}))
        if FULL or (i + turn) % 2 == 1:
            no_500(client.post("/api/export", json={"system": system, "shaper": {"kind": kind},
                                                    "format": "rrf"}))
    no_500(client.post("/api/analyze", json={"system": system, "shapers": [{"kind": "zvd"}]}))


@pytest.mark.parametrize("vtol", [1e-300, 1e-12, 0.99])
def test_extreme_tolerances_are_never_500(client, vtol):
    for kind in ("ei", "cv", "robust", "iir_box"):
        no_500(client.post("/api/design", json={"vtol": vtol, "shapers": [
            {"kind": kind, **({"params": {"vtol": vtol}} if kind in {"ei", "cv"} else {})}]}))


# --- 1. the per-request budget: a job past it is refused, never run to the end -------------
def run(coro):
    return asyncio.run(coro)


def test_a_worker_that_died_while_idle_is_busy_then_replaced():
    # killed from outside (the OOM killer, an operator): sending it the job fails; that is a
    # 503 to retry, never a 500, and a fresh worker takes its place
    pool = compute.Pool(workers=1)
    try:
        assert run(pool.run(np.ones, 2)).tolist() == [1.0, 1.0]
        (idle,) = pool._idle
        idle.process.kill()
        idle.process.join(5)
        with pytest.raises(compute.BusyError):
            run(pool.run(np.ones, 2))
        assert run(pool.run(np.ones, 3)).tolist() == [1.0, 1.0, 1.0]
    finally:
        pool.close()


def test_a_job_over_its_memory_budget_is_refused():
    pool = compute.Pool(workers=1, memory=256 << 20)
    try:
        with pytest.raises(compute.OverBudgetError, match="MiB"):
            run(pool.run(np.ones, (2**31,)))  # 16 GiB
        assert run(pool.run(np.ones, 3)).tolist() == [1.0, 1.0, 1.0]  # a fresh worker
    finally:
        pool.close()


def test_a_job_over_its_cpu_budget_is_refused():
    pool = compute.Pool(workers=1, cpu=1.0)
    try:
        with pytest.raises(compute.OverBudgetError, match="s of computing"):
            run(pool.run(*SLOW))
        assert run(pool.run(sum, [1, 2])) == 3
    finally:
        pool.close()


def test_a_job_past_its_wall_budget_is_killed():
    pool = compute.Pool(workers=1, wall=0.5)
    try:
        with pytest.raises(compute.BusyError):
            run(pool.run(*SLOW))
    finally:
        pool.close()


def test_job_errors_come_back_as_refusals_or_internal_errors():
    pool = compute.Pool(workers=1)
    try:
        with pytest.raises(compute.RefusedError, match="frequency"):
            run(pool.run(ish.zv, -1.0))
        with pytest.raises(RuntimeError, match="ZeroDivisionError"):
            run(pool.run(divmod, 1, 0))
    finally:
        pool.close()


# --- 5. a bounded queue, 503 with Retry-After, cancellation --------------------------------
def test_a_full_queue_answers_503_with_retry_after():
    pool = compute.Pool(workers=1, queue=0)

    async def scenario():
        slow = asyncio.ensure_future(pool.run(*SLOW))
        await asyncio.sleep(0.5)  # the one worker is busy
        with pytest.raises(compute.BusyError) as busy:
            await pool.run(sum, [1])
        slow.cancel()
        return busy.value.retry_after

    try:
        assert run(scenario()) >= 1
        _wait_until(lambda: pool.idle == 1)  # the cancelled job's worker was replaced
        app = web_app.create_app(pool=pool)
        blocker = threading.Thread(target=lambda: run(_hold(pool, 3.0)))
        blocker.start()
        try:
            _wait_until(lambda: pool.idle == 0)
            r = TestClient(app, base_url=LOCAL).post("/api/analyze",
                                                     json={"shapers": [{"kind": "zv"}]})
            assert r.status_code == 503
            assert int(r.headers["Retry-After"]) >= 1
            # the cheap lane does not wait for the workers
            r = TestClient(app, base_url=LOCAL).post("/api/design",
                                                     json={"shapers": [{"kind": "zv"}]})
            assert r.status_code == 200
        finally:
            blocker.join()
    finally:
        pool.close()


async def _hold(pool, seconds):
    job = asyncio.ensure_future(pool.run(*SLOW))
    await asyncio.sleep(seconds)
    job.cancel()
    with pytest.raises(asyncio.CancelledError):
        await job


def _wait_until(condition, timeout=20.0):
    import time

    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "condition not reached"
        time.sleep(0.02)


def test_cancelling_a_job_kills_its_worker():
    pool = compute.Pool(workers=1)

    async def scenario():
        job = asyncio.ensure_future(pool.run(*SLOW))
        await asyncio.sleep(0.5)
        busy = pool.idle == 0
        job.cancel()
        with pytest.raises(asyncio.CancelledError):
            await job
        return busy

    try:
        import os

        pids = {os.getpid()}
        pid = run(pool.run(os.getpid))
        pids.add(pid)
        assert run(scenario())
        _wait_until(lambda: pool.idle == 1)
        new = run(pool.run(os.getpid))
        assert new not in pids  # the cancelled job's worker was replaced
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    finally:
        pool.close()


def test_a_client_that_disconnects_cancels_its_request():
    pool = compute.Pool(workers=1)

    class Gone:
        async def is_disconnected(self):
            return True

    async def scenario():
        with pytest.raises(models.GoneError):
            await models.unless_gone(Gone(), pool.run(*SLOW))

    try:
        run(scenario())
        _wait_until(lambda: pool.idle == 1)  # its worker was killed and replaced
    finally:
        pool.close()


def test_workers_hold_blas_to_one_thread():
    pool = compute.Pool(workers=1)
    try:
        info = run(pool.run(threadpool_info))
        assert info, "no thread pool found to check"
        assert all(lib["num_threads"] == 1 for lib in info)
    finally:
        pool.close()


# --- 4. the body cap counts the bytes read -------------------------------------------------
def raw_http(url, request: bytes) -> bytes:
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=20) as sock:
        data = b""
        try:
            sock.sendall(request)
            while chunk := sock.recv(65536):
                data += chunk
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server answered (or refused) and closed before reading it all
        return data


def chunked(body: bytes, extra_headers: bytes = b"") -> bytes:
    head = (b"POST /api/design HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json"
            b"\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n" + extra_headers + b"\r\n")
    chunks = b"".join(b"%x\r\n%s\r\n" % (len(body[i:i + 4096]), body[i:i + 4096])
                      for i in range(0, len(body), 4096))
    return head + chunks + b"0\r\n\r\n"


def test_chunked_bodies_are_capped_by_the_bytes_read():
    small = b'{"shapers": [{"kind": "zv"}]}'
    big = b'{"shapers": [{"kind": "zv"}], "vtol": 0.05' + b" " * (2 * guard.MAX_BODY) + b"}"
    with running() as url:
        assert raw_http(url, chunked(small)).startswith(b"HTTP/1.1 200")
        # the issue's bypass, chunked with a small Content-Length: refused (or cut) unread
        answer = raw_http(url, chunked(big, b"Content-Length: 10\r\n"))
        assert answer == b"" or answer.startswith(b"HTTP/1.1 4")
        assert raw_http(url, chunked(big)).startswith(b"HTTP/1.1 413")
        assert raw_http(url, chunked(big * 16)).startswith(b"HTTP/1.1 413")


# --- 6. the Host header must name this server ----------------------------------------------
@pytest.mark.parametrize("host", ["localhost", "localhost:8765", "127.0.0.1:1", "[::1]:80",
                                  "LOCALHOST"])
def test_loopback_hosts_are_answered(host):
    c = TestClient(create_app(), base_url=LOCAL)
    assert c.get("/api/catalog", headers={"Host": host}).status_code == 200


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8765", "localhost.evil.example",
                                  "127.0.0.1.nip.io", "", "testserver", "[::2]"])
def test_other_hosts_are_refused(host):
    c = TestClient(create_app(), base_url=LOCAL)
    for r in (c.get("/", headers={"Host": host}),
              c.post("/api/design", json={"shapers": [{"kind": "zv"}]}, headers={"Host": host})):
        assert r.status_code == 400
        assert r.json()["detail"][0]["field"] == "host"
        assert "--host" in r.json()["detail"][0]["message"]


def test_the_started_host_is_allowed():
    assert "designer.lan" in guard.allowed_hosts("designer.lan")
    assert "[fe80::1]" in guard.allowed_hosts("fe80::1")
    assert guard.allowed_hosts() == frozenset(guard.LOOPBACK)
    wildcard = guard.allowed_hosts("0.0.0.0")
    assert socket.gethostname().lower() in wildcard
    c = TestClient(create_app(guard.allowed_hosts("designer.lan")), base_url=LOCAL)
    assert c.get("/api/catalog", headers={"Host": "designer.lan:8765"}).status_code == 200
    assert c.get("/api/catalog", headers={"Host": "other.lan"}).status_code == 400


def test_a_running_server_refuses_a_foreign_host():
    with running() as url:
        answer = raw_http(url, b"GET /api/catalog HTTP/1.1\r\nHost: evil.example\r\n"
                               b"Connection: close\r\n\r\n")
        assert answer.startswith(b"HTTP/1.1 400")


# --- 7. the schema says what the server enforces -------------------------------------------
def schema_of(client, name):
    return client.get("/openapi.json").json()["components"]["schemas"][name]


def test_schema_has_enums_and_ranges(client):
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    stems = ["".join(w.capitalize() for w in k.split("_")) for k in catalog.KINDS]
    names = [schemas[f"{s}Shaper"]["properties"]["design"] for s in stems]
    assert [k.get("const", k.get("enum", [None])[0]) for k in names] == list(catalog.KINDS)
    old = [schemas[f"{s}ShaperByKind"]["properties"]["kind"] for s in stems]  # deprecated
    assert all(k["deprecated"] for k in old)
    assert all(schemas[f"{s}Shaper"]["additionalProperties"] is False for s in stems)
    cv = schemas["CvParams"]
    assert cv["additionalProperties"] is False
    assert (cv["properties"]["humps"]["minimum"], cv["properties"]["humps"]["maximum"]) == (1, 4)
    assert set(cv["properties"]["along"]["enum"]) == {"diagonal", "frequency"}
    assert cv["properties"]["vtol"]["exclusiveMinimum"] == 0
    assert schemas["IirParams"]["properties"]["attenuation_db"]["minimum"] == 1e-3
    export = schema_of(client, "ExportIn")["properties"]
    assert set(export["format"]["enum"]) == {"json", "c-header", "rrf", "klipper"}
    assert set(schema_of(client, "AnalyzeIn")["properties"]["definition"]["enum"]) == {
        "auto", "eq1", "ratio"}
    grid = schema_of(client, "GridIn")["properties"]
    assert grid["curve"]["type"] == "integer"
    assert (grid["curve"]["minimum"], grid["curve"]["maximum"]) == (16, 2001)
    system = schema_of(client, "SystemIn")["properties"]
    assert system["frequency"]["minimum"] == check.MIN_FREQUENCY
    assert system["frequency"]["maximum"] == check.MAX_FREQUENCY
    assert system["damping"]["minimum"] == 0
    assert system["damping"]["exclusiveMaximum"] == 1
    assert schema_of(client, "DesignIn")["properties"]["shapers"]["maxItems"] == 6


@pytest.mark.parametrize("value", ["2001", 2001.0, True, "801"])
def test_integer_fields_refuse_strings_floats_and_booleans(client, value):
    r = client.post("/api/analyze", json={"shapers": [{"kind": "zv"}], "grid": {"curve": value}})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "grid.curve"
    r = client.post("/api/analyze", json={"shapers": [{"kind": "zv"}], "selected": value})
    assert r.status_code == 422


@pytest.mark.parametrize(("field", "value"), [("frequency", "2.0"), ("damping", "0")])
def test_number_fields_refuse_strings(client, field, value):
    r = client.post("/api/design", json={"system": {field: value},
                                         "shapers": [{"kind": "zv"}]})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == f"system.{field}"


def test_export_answers_have_their_documented_media_types(client):
    spec = client.get("/openapi.json").json()
    documented = set(spec["paths"]["/api/export"]["post"]["responses"]["200"]["content"])
    for fmt, media in (("json", "application/json"), ("c-header", "text/x-c"),
                       ("rrf", "text/plain")):
        r = client.post("/api/export", json={"shaper": {"kind": "zv"}, "format": fmt,
                                             "fs": 1000.0})
        assert r.status_code == 200, r.text
        assert r.headers["content-type"].split(";")[0] == media
        assert media in documented
    assert json.loads(client.post("/api/export", json={"shaper": {"kind": "zv"}}).text)


def test_errors_keep_their_shape_for_unparsable_bodies_and_unknown_paths(client):
    r = client.post("/api/design", content=b"\xff", headers={"Content-Type": "application/json"})
    assert r.status_code in {400, 422}
    assert isinstance(r.json()["detail"], list)
    r = client.get("/api/nothing")
    assert r.status_code == 404
    assert r.json()["detail"][0]["message"]


@pytest.mark.parametrize("db", [5e-324, 1e-300, 1e-4])
def test_a_vanishing_attenuation_is_refused_not_divided_by(client, db):
    # schemathesis found it: 10^(A/10) - 1 == 0 divided by (a 500 before)
    with pytest.raises(check.ParameterError, match="attenuation_db"):
        ish.cheby2_bandstop(4, db, (0.8, 1.25), 100.0)
    with pytest.raises(check.ParameterError, match="ripple_db"):
        ish.iir_bandstop(4, (0.8, 1.25), 100.0, family="cheby1", ripple_db=db)
    r = client.post("/api/export", json={"shaper": {"kind": "cheby2",
                                                    "params": {"attenuation_db": db}}})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "shaper.params.attenuation_db"


def test_a_client_that_closes_its_connection_stops_its_computation():
    import os

    import uvicorn

    pool = compute.Pool(workers=1)
    server = uvicorn.Server(uvicorn.Config(web_app.create_app(pool=pool), host="127.0.0.1",
                                           port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        _wait_until(lambda: server.started)
        port = server.servers[0].sockets[0].getsockname()[1]
        first = run(pool.run(os.getpid))
        body = json.dumps({"system": {"frequency": 2.0}, "box": {"frequency": [1.0, 4.0],
                           "damping": [0.0, 0.3]}, "vtol": 0.02,
                           # ~3 s of work in a warm worker (1.5 s + 2 s measured, idle machine)
                           "shapers": [{"kind": "robust"}, {"kind": "iir_box"}]}).encode()
        with socket.create_connection(("127.0.0.1", port), timeout=20) as sock:
            sock.sendall(b"POST /api/analyze HTTP/1.1\r\nHost: localhost\r\nContent-Type: "
                         b"application/json\r\nContent-Length: %d\r\n\r\n%s" % (len(body), body))
            _wait_until(lambda: pool.idle == 0, timeout=5.0)  # computing
        _wait_until(lambda: pool.idle == 1)  # well before the design's seconds have passed
        assert run(pool.run(os.getpid)) != first  # its worker was killed and replaced
    finally:
        server.should_exit = True
        thread.join(10)
        pool.close()


# --- a body that does not come (issue 23, attack 2) --------------------------------------
def _idle(port, path, trickle=None):
    """A socket that sends a POST's headers (Content-Length 100) and no body (or a trickle)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=20)
    sock.sendall(b"POST %s HTTP/1.1\r\nHost: localhost\r\nContent-Type: text/csv\r\n"
                 b"Content-Length: 100\r\n\r\n" % path.encode())
    if trickle:
        def drip():
            with contextlib.suppress(OSError):
                for _ in range(100):
                    sock.sendall(b"x")
                    threading.Event().wait(trickle)
        threading.Thread(target=drip, daemon=True).start()
    return sock


def _answer(sock):
    data = b""
    with contextlib.suppress(OSError):
        while b"\r\n\r\n" not in data and (chunk := sock.recv(65536)):
            data += chunk
    sock.close()
    return data


def test_idle_uploads_are_cut_at_the_body_deadline_and_free_their_slots(monkeypatch):
    from inputshaping.web import measurement

    monkeypatch.setattr(guard, "READ_GRACE", 1.0)
    good = (Path(__file__).parent / "data" / "klipper-voron"
            / "resonances_x_20220919_172212.csv").read_bytes()
    request = (b"POST /api/measurement?name=x.csv HTTP/1.1\r\nHost: localhost\r\nContent-Type: "
               b"text/csv\r\nConnection: close\r\nContent-Length: %d\r\n\r\n%s"
               % (len(good), good))
    with running() as url:
        port = int(url.rsplit(":", 1)[1])
        assert raw_http(url, request).startswith(b"HTTP/1.1 200")  # the workers are warm
        # one holds its slot in silence, the other trickles a byte every 0.3 s
        socks = [_idle(port, "/api/measurement"),
                 _idle(port, "/api/measurement", trickle=0.3)][:measurement.UPLOAD_SLOTS]
        json_idle = _idle(port, "/api/design")  # the guard's bodies have the same deadline
        time.sleep(0.3)
        began = time.monotonic()
        answer = raw_http(url, request)
        waited = time.monotonic() - began
        answers = [_answer(s) for s in [*socks, json_idle]]
    # served although both idle sockets are still open: their slots came free at the deadline
    # (without it, the upload would wait its UPLOAD_WAIT and get 503)
    assert answer.startswith(b"HTTP/1.1 200"), answer[:200]
    assert waited < measurement.UPLOAD_WAIT / 2
    assert all(a.startswith(b"HTTP/1.1 408") for a in answers), answers
    assert all(b"too slow" in a or b"408" in a for a in answers)


def test_read_body_deadline_counts_the_average_rate(monkeypatch):
    monkeypatch.setattr(guard, "READ_GRACE", 0.2)
    monkeypatch.setattr(guard, "MIN_RATE", 1000)

    def receiver(chunks, pause):
        async def receive():
            await asyncio.sleep(pause)
            chunk = next(chunks, None)
            return {"type": "http.request", "body": chunk or b"", "more_body": chunk is not None}
        return receive

    fast = receiver(iter([b"x" * 100] * 5), 0.01)
    assert run(guard.read_body(fast, 10_000)) == b"x" * 500
    assert run(guard.read_body(receiver(iter([b"x" * 100] * 5), 0.0), 250)) is None  # cap
    with pytest.raises(guard.SlowBodyError, match="too slow"):  # 1 byte per 0.1 s < 1000 B/s
        run(guard.read_body(receiver(iter([b"x"] * 50), 0.1), 10_000))

    async def gone():
        return {"type": "http.disconnect"}

    with pytest.raises(guard.GoneError):
        run(guard.read_body(gone, 10))
