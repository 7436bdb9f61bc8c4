"""The designer's measurement kind: uploads of Klipper CSVs, their modes, box and shaped spectra."""

import asyncio
import io
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

import inputshaping as ish
from inputshaping import _pulse_test as pt
from inputshaping.calibrate import klipper
from inputshaping.judge import klipper_metrics
from inputshaping.measurements import read_resonances
from inputshaping.web import create_app, measurement

DATA = Path(__file__).parent / "data" / "klipper-voron"
# a clean single peak: Klipper fits ZV at 66.8 Hz (klipper_calibrate_shaper.tsv)
GOOD = DATA / "resonances_x_20220919_172212.csv"
KLIPPER_ZV_HZ = 66.8


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(), base_url="http://localhost") as c:
        yield c


def upload(client, data, name="resonances_x.csv"):
    return client.post(f"/api/measurement?name={name}", content=data,
                       headers={"Content-Type": "text/csv"})


@pytest.fixture(scope="module")
def good(client):
    r = upload(client, GOOD.read_bytes(), GOOD.name)
    assert r.status_code == 200, r.text
    return r.json()


def refused(response):
    assert response.status_code == 422, response.text
    assert "Traceback" not in response.text
    (detail,) = response.json()["detail"]
    assert detail["field"] == "file"
    assert "\n" not in detail["message"]  # one line
    return detail["message"]


def test_upload_gives_the_library_identification(good):
    ref = ish.identify(str(GOOD))  # the file reader, from disk
    assert len(good["modes"]) == len(ref.modes)
    for got, want in zip(good["modes"], ref.modes, strict=True):
        assert got["frequency"] == pytest.approx(want.frequency, rel=1e-12)
        assert got["frequency_interval"] == pytest.approx(list(want.frequency_interval))
        assert got["damping_interval"] == pytest.approx(list(want.damping_interval))
    boxes = ref.box()
    assert good["boxes"] == [{"frequency": pytest.approx(list(b.frequency_range)),
                              "damping": pytest.approx(list(b.damping_range))} for b in boxes]
    assert good["box"]["frequency"][0] == pytest.approx(min(b.frequency_range[0] for b in boxes))
    assert good["kind"] == "resonances"
    assert "fit covariance" in good["uncertainty"]  # a PSD file: no bootstrap, and it says so
    assert good["main"]["frequency"] == pytest.approx(KLIPPER_ZV_HZ, rel=0.03)
    box = next(b for b in good["boxes"]
               if b["frequency"][0] <= good["main"]["frequency"] <= b["frequency"][1])
    assert 0 <= box["damping"][0] < box["damping"][1] < 1


def test_upload_spectrum_is_the_files(good):
    r = read_resonances(GOOD)
    s = good["spectrum"]
    keep = r.frequency <= measurement.SHOWN_MAX_FREQUENCY
    assert s["frequency"] == pytest.approx(r.frequency[keep].tolist())
    assert s["psd"] == pytest.approx(r.psd_xyz[keep].tolist())
    assert s["normalized"] == pytest.approx(r.spectrum[keep].tolist())
    lo, hi = min(s["fit_frequency"]), max(s["fit_frequency"])
    assert 5 <= lo < hi <= 135
    assert len(s["fit"]) == len(s["fit_frequency"])


def shaped_body(good, shapers, **system):
    main = good["main"]
    box = next(b for b in good["boxes"]
               if b["frequency"][0] <= main["frequency"] <= b["frequency"][1])
    return {"system": {"kind": "mode", "frequency": main["frequency"],
                       "damping": main["damping"], **system},
            "box": box, "vtol": 0.05, "shapers": shapers,
            "spectrum": {k: good["spectrum"][k] for k in ("frequency", "psd", "normalized")}}


def test_shaped_spectra_and_klipper_metrics(client, good):
    body = shaped_body(good, [{"kind": "zv"}, {"kind": "ei"},
                                   {"kind": "iir", "params": {"fs": 1000.0}}])
    r = client.post("/api/measurement/shaped", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    f = np.array(out["frequency"])
    psd = np.array(good["spectrum"]["psd"])
    fn, zn = good["main"]["frequency"], good["main"]["damping"]
    zv = ish.zv(fn, zn)
    for row, shaper in zip(out["shapers"][:2], (zv, ish.ei(fn, zn, 0.05)), strict=True):
        shaped = np.array(row["psd"])
        assert np.all(shaped <= psd * (1 + 1e-12))  # non-negative impulses only remove energy
        # independent check: PSD times V at the answered test damping by an explicit sum over
        # the impulses (eq. 1), and the judge's shaped_psd in the same convention
        zs = row["damping"]
        assert zs in klipper.TEST_DAMPINGS
        w = 2 * np.pi * f[:, None]
        t, a = shaper.times, shaper.amplitudes
        h = (a * np.exp(-zs * w * (t[-1] - t)) * np.exp(1j * w * np.sqrt(1 - zs**2) * t)).sum(1)
        assert shaped == pytest.approx(psd * np.abs(h), rel=1e-9, abs=1e-9 * psd.max())
        k = klipper_metrics(shaper, _spectrum(good))
        assert k.damping == zs
        norm = _spectrum(good)[1]
        ok = norm > 1e-9 * norm.max()
        np.testing.assert_allclose(shaped[ok] / psd[ok], k.shaped_psd[ok] / norm[ok], rtol=1e-9)
        want = klipper.remaining_vibration(shaper, *_spectrum(good))
        assert row["vibration"] == pytest.approx(want, rel=1e-9)
        assert row["max_accel"] == pytest.approx(klipper.max_accel(shaper), rel=1e-9)
    # ZV removes most of its own mode: at the peak bin what is left is V(fn, z*), z* the test
    # damping of the largest remaining vibration (not the mode's damping)
    i = int(np.argmin(np.abs(f - fn)))
    first = out["shapers"][0]
    left = first["psd"][i] / psd[i]
    assert left == pytest.approx(float(ish.residual_vibration(zv, f[i], first["damping"])))
    assert left < 0.2
    iir = out["shapers"][2]
    assert iir["vibration"] is None
    assert len(iir["psd"]) == f.size


def _spectrum(good):
    return np.array(good["spectrum"]["frequency"]), np.array(good["spectrum"]["normalized"])


def test_shaped_refuses_a_bad_spectrum(client, good):
    body = shaped_body(good, [{"kind": "zv"}])
    body["spectrum"]["psd"] = body["spectrum"]["psd"][:-1]
    r = client.post("/api/measurement/shaped", json=body)
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "spectrum.psd"
    body = shaped_body(good, [{"kind": "zv"}])
    body["spectrum"]["frequency"] = body["spectrum"]["frequency"][::-1]
    r = client.post("/api/measurement/shaped", json=body)
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "spectrum.frequency"
    body = shaped_body(good, [{"kind": "zv"}])
    body["spectrum"]["normalized"][3] = -1.0
    r = client.post("/api/measurement/shaped", json=body)
    assert r.json()["detail"][0]["field"] == "spectrum.normalized"
    body = shaped_body(good, [{"kind": "zv"}])
    body["spectrum"]["extra"] = 1
    assert client.post("/api/measurement/shaped", json=body).status_code == 422


def raw_csv(fs=800.0, truth=((50.0, 0.06, 1.0),), seed=3):
    """Klipper's full pulse sweep (5-135 Hz) through the modes, as a raw accelerometer CSV."""
    rng = np.random.default_rng(seed)
    a = pt.base_excited(pt.pulse_command(fs), fs, list(truth))
    accel = np.column_stack([a, np.zeros_like(a), np.zeros_like(a)])
    accel += rng.normal(0, 0.05 * a.std(), accel.shape)
    t = 3.0 + np.arange(a.size) / fs
    out = io.StringIO()
    out.write("#time,accel_x,accel_y,accel_z\n")
    np.savetxt(out, np.column_stack([t, accel]), fmt="%.6f", delimiter=",")
    return out.getvalue().encode()


def test_raw_accelerometer_upload_beyond_the_json_cap(client):
    data = raw_csv()
    assert len(data) > 64 * 1024  # the JSON endpoints' cap does not apply to uploads
    r = upload(client, data, "raw_x.csv")
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["kind"] == "raw"
    assert "Welch segments" in out["uncertainty"]
    main = out["main"]
    assert main["frequency"] == pytest.approx(50.0, rel=0.005)
    assert main["damping"] == pytest.approx(0.06, rel=0.15)
    assert max(out["spectrum"]["frequency"]) <= measurement.SHOWN_MAX_FREQUENCY


GOOD_TEXT = GOOD.read_bytes()
HEADER = b"freq,psd_x,psd_y,psd_z,psd_xyz\n"
MALFORMED = {
    "empty": (b"", "empty file"),
    "blank": (b"\n \n", "empty file"),
    "binary": (bytes(range(256)) * 4, "line 1"),
    "other header": (b"time,angle\n0,1\n0.1,2\n", "not a Klipper CSV"),
    "header only": (HEADER, "no data rows"),
    "NaN": (HEADER + b"0,1,1,1,3\n1.5,nan,1,1,3\n3,1,1,1,3\n", "line 3"),
    "letters": (HEADER + b"0,1,1,1,3\n1.5,1,x,1,3\n", "line 3"),
    "short row": (HEADER + b"0,1,1,1,3\n1.5,1,1,3\n", "line 3"),
    "freq decreasing": (HEADER + b"0,1,1,1,3\n3,1,1,1,3\n1.5,1,1,1,3\n", "line 4"),
    "negative psd": (HEADER + b"0,1,1,1,3\n1.5,-1,1,1,3\n", "line 3"),
    "too few bins": (HEADER + b"0,1,1,1,3\n150,1,1,1,3\n", "no mode identified"),
    "flat": (HEADER + b"".join(b"%g,0,0,0,0\n" % (1.5 * k) for k in range(130)),
             "no mode identified"),
    "raw non-uniform": (b"#time,accel_x,accel_y,accel_z\n" + b"".join(
        b"%g,1,2,3\n" % (k / 800 if k != 50 else 50.6 / 800) for k in range(2000)), "line 52"),
    "too many bins": (HEADER + b"".join(b"%g,1,1,1,3\n" % (0.3 * k) for k in range(700)),
                      "bins up to 200 Hz"),
    "raw too short": (b"#time,accel_x,accel_y,accel_z\n0,1,2,3\n0.01,1,2,3\n", "segments"),
}


@pytest.mark.parametrize("case", MALFORMED)
def test_malformed_files_get_422_naming_the_problem(client, case):
    data, words = MALFORMED[case]
    message = refused(upload(client, data, "bad.csv"))
    assert words in message, message
    assert "bad.csv" in message or case in ("raw too short",)


def test_mutated_files_never_give_500(client):
    rng = np.random.default_rng(0)
    base = bytearray(GOOD_TEXT)
    for _ in range(12):
        data = bytearray(base)
        for pos in rng.integers(0, len(data), 4):
            data[pos] = int(rng.integers(0, 256))
        r = upload(client, bytes(data), "mutated.csv")
        assert r.status_code in (200, 422), r.text


def test_extreme_values_never_give_500(client):
    # densities spread over 600 decades: fits overflow, and the answer must still be JSON
    rng = np.random.default_rng(1)
    lines = GOOD_TEXT.decode().splitlines()
    for _ in range(8):
        rows = [lines[0]]
        for line in lines[1:]:
            f, *psd = line.split(",")
            rows.append(",".join([f, *(f"{float(p) * 10 ** rng.uniform(-300, 300):.3e}"
                                       for p in psd)]))
        r = upload(client, ("\n".join(rows) + "\n").encode(), "extreme.csv")
        assert r.status_code in (200, 422), r.text


def test_oversized_upload_gets_413(client):
    big = HEADER + b"0,1,1,1,3\n" * (measurement.UPLOAD_MAX // 10 + 1)
    r = upload(client, big, "big.csv")
    assert r.status_code == 413
    assert r.json()["detail"][0]["field"] == "file"
    # the other endpoints keep their own, small cap
    assert client.post("/api/measurement/shaped", content=big[:100_000],
                       headers={"Content-Type": "application/json"}).status_code == 413


def test_openapi_lists_the_measurement_endpoints(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert "text/csv" in paths["/api/measurement"]["post"]["requestBody"]["content"]
    assert "413" in paths["/api/measurement"]["post"]["responses"]
    assert "/api/measurement/shaped" in paths


async def _post(app, chunks, gone=False):
    """POST the upload `chunks` (an async iterator) to `app` over raw ASGI: (status, headers).

    With `gone`, the client disconnects after its last chunk instead of ending the body.
    """
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
             "method": "POST", "scheme": "http", "path": "/api/measurement",
             "raw_path": b"/api/measurement", "query_string": b"name=slow.csv", "root_path": "",
             "headers": [(b"host", b"localhost"), (b"content-type", b"text/csv")],
             "client": ("127.0.0.1", 1), "server": ("localhost", 80)}
    sent, answer, forever = False, {}, asyncio.Event()

    async def receive():
        nonlocal sent
        if not sent:
            try:
                return {"type": "http.request", "body": await anext(chunks), "more_body": True}
            except StopAsyncIteration:
                sent = True
                if gone:
                    return {"type": "http.disconnect"}
                return {"type": "http.request", "body": b"", "more_body": False}
        await forever.wait()  # the client stays connected
        return {"type": "http.disconnect"}

    async def send(message):
        if message["type"] == "http.response.start":
            answer.update(status=message["status"], headers=dict(message["headers"]))

    await app(scope, receive, send)
    return answer.get("status"), answer.get("headers", {})


async def _whole():
    yield GOOD_TEXT


def test_uploads_wait_in_a_bounded_line_first_come_first_served(monkeypatch):
    monkeypatch.setattr(measurement, "UPLOAD_QUEUE", 2)
    # one slot: the queued uploads are served one after the other, so they finish in the order
    # they were let in (with two slots both start together and either may finish first)
    monkeypatch.setattr(measurement, "UPLOAD_SLOTS", 1)
    app = create_app()
    served = []

    async def scenario():
        gate = asyncio.Event()

        async def slow():  # a client still sending its file
            yield HEADER
            await gate.wait()
            yield b"0,1,1,1,3\n"

        async def queued(i):
            status = (await _post(app, _whole()))[0]
            served.append(i)
            return status

        held = [asyncio.create_task(_post(app, slow())) for _ in range(measurement.UPLOAD_SLOTS)]
        await asyncio.sleep(0.3)
        line = []
        for i in range(measurement.UPLOAD_QUEUE):
            line.append(asyncio.create_task(queued(i)))
            await asyncio.sleep(0.05)  # in this order
        busy = await _post(app, _whole())  # the line is full: at once
        gate.set()
        return busy, [await h for h in held], [await q for q in line]

    try:
        (status, headers), held, line = asyncio.run(scenario())
    finally:
        app.state.pool.close()
    assert status == 503
    assert int(headers[b"retry-after"]) >= 1
    assert [h[0] for h in held] == [422] * measurement.UPLOAD_SLOTS  # one bin: no mode
    assert line == [200] * measurement.UPLOAD_QUEUE  # waited their turn, then served
    assert served == sorted(served)


def test_an_upload_that_waited_too_long_is_told_to_retry(monkeypatch):
    monkeypatch.setattr(measurement, "UPLOAD_WAIT", 0.3)
    app = create_app()

    async def scenario():
        gate = asyncio.Event()

        async def slow():
            yield HEADER
            await gate.wait()
            yield b"0,1,1,1,3\n"

        held = [asyncio.create_task(_post(app, slow())) for _ in range(measurement.UPLOAD_SLOTS)]
        await asyncio.sleep(0.2)
        late = await _post(app, _whole())
        gate.set()
        await asyncio.gather(*held)
        return late, await _post(app, _whole())  # the slots are free again

    try:
        (late, _), (after, _) = asyncio.run(scenario())
    finally:
        app.state.pool.close()
    assert (late, after) == (503, 200)


def test_a_client_gone_mid_upload_is_one_short_log_line(caplog):
    app = create_app()

    async def half():
        yield HEADER

    async def scenario():
        return [await _post(app, half(), gone=True) for _ in range(5)]

    try:
        with caplog.at_level("INFO", logger="inputshaping.web"):
            asyncio.run(scenario())
            after = asyncio.run(_post(app, _whole()))[0]
    finally:
        app.state.pool.close()
    records = [r for r in caplog.records if r.name.startswith("inputshaping")]
    assert len(records) == 5
    assert all(r.exc_info is None and "went away" in r.getMessage() for r in records)
    assert all("\n" not in r.getMessage() for r in records)
    assert after == 200  # their slots were freed


def test_parse_klipper_reads_as_the_file_readers_do():
    from inputshaping.measurements import parse_klipper

    r = parse_klipper(GOOD_TEXT, GOOD.name)
    want = read_resonances(GOOD)
    np.testing.assert_array_equal(r.frequency, want.frequency)
    np.testing.assert_array_equal(r.spectrum, want.spectrum)
    assert r.normalized
    assert str(r.path) == GOOD.name
    with pytest.raises(ish.ParameterError, match=r"^upload\.csv, line 1: not a Klipper CSV"):
        parse_klipper(b"#time,angle\n0,1\n")
    with pytest.raises(ish.ParameterError, match="must be bytes"):
        parse_klipper(GOOD_TEXT.decode())


def test_parse_klipper_matches_the_raw_file_reader(tmp_path):
    from inputshaping.measurements import parse_klipper, read_accelerometer

    data = raw_csv()
    (tmp_path / "raw.csv").write_bytes(data)
    want = read_accelerometer(tmp_path / "raw.csv")
    got = parse_klipper(data, "raw.csv")
    np.testing.assert_array_equal(got.time, want.time)
    np.testing.assert_array_equal(got.accel, want.accel)
    assert got.fs == want.fs


def test_a_form_upload_is_read_as_its_file(client, good):
    # curl -F file=@resonances.csv: the first file part is the file, named by its filename
    r = client.post("/api/measurement", files={"file": (GOOD.name, GOOD_TEXT, "text/csv")},
                    data={"note": "x"})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["name"] == GOOD.name
    assert got["modes"] == good["modes"]
    r = client.post("/api/measurement", data={"note": "no file"},
                    headers={"Content-Type": "multipart/form-data; boundary=xyz"},
                    content=b"--xyz\r\nContent-Disposition: form-data; name=\"note\"\r\n\r\n"
                            b"x\r\n--xyz--\r\n")
    assert "no file part" in refused(r)
    assert "--data-binary" in refused(r)


def test_a_carriage_return_inside_the_header_is_refused(client):
    # found by schemathesis: csv.reader raised on a bare \r in the first line (a 500)
    body = "\x84a;f\r\xfe?*\xc7A".encode()
    message = refused(upload(client, body, "cr.csv"))
    assert "line 1" in message
    r = upload(client, b"freq,psd_x\r0,1\r1,2\r", "mac.csv")
    assert r.status_code == 422, r.text
