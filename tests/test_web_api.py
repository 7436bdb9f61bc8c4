"""The designer's JSON API, through FastAPI's test client: every endpoint, good and bad input."""

import json
import math
import urllib.request

import numpy as np
import pytest
from fastapi.testclient import TestClient
from threadpoolctl import threadpool_limits

import inputshaping as ish
from inputshaping import schema
from inputshaping.cli import main
from inputshaping.web import analysis, catalog, create_app, running


@pytest.fixture(scope="module")
def client():
    return TestClient(create_app(), base_url="http://localhost")


def analyze(client, **body):
    body.setdefault("shapers", [{"kind": "zv"}])
    return client.post("/api/analyze", json=body)


def fields(response):
    assert response.status_code == 422, response.text
    assert "Traceback" not in response.text
    return [d["field"] for d in response.json()["detail"]]


def test_page_and_static_files(client):
    page = client.get("/")
    assert page.status_code == 200
    assert '<script type="module" src="/static/app.js">' in page.text
    assert '<script src="/static/plotly.min.js">' in page.text
    js = client.get("/static/app.js")
    assert js.status_code == 200
    assert "/api/analyze" in js.text
    plotly = client.get("/static/plotly.min.js")
    assert plotly.status_code == 200
    assert "javascript" in plotly.headers["content-type"]
    assert len(plotly.content) > 1_000_000  # the real bundle, served from the plotly package
    assert client.get("/static/nothing.js").status_code == 404


def test_openapi_documents_every_endpoint(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/api/catalog", "/api/design", "/api/analyze", "/api/export"} <= set(paths)
    assert set(paths["/api/analyze"]["post"]["responses"]) == {"200", "400", "408", "413",
                                                               "422", "500", "503"}
    page = client.get("/api")  # the same, as plain HTML that needs no CDN
    assert page.status_code == 200
    for path in ("/api/catalog", "/api/design", "/api/analyze", "/api/export"):
        assert path in page.text
    assert "<h3 id=AnalyzeIn>AnalyzeIn</h3>" in page.text
    assert "residual vibration: &#x27;auto&#x27;" in page.text


def test_catalog_lists_kinds_and_caps(client):
    data = client.get("/api/catalog").json()
    names = [k["kind"] for k in data["shapers"]]
    assert all("name" not in k for k in data["shapers"])  # one word: requests say "kind"
    assert names == list(catalog.KINDS)
    assert {"zv", "zvd", "zvdd", "ei"} <= set(names)
    ei = next(k for k in data["shapers"] if k["kind"] == "ei")
    assert [p["name"] for p in ei["params"]] == ["vtol", "humps"]
    assert data["limits"]["shapers"] == list(analysis.LIMITS["shapers"])


def test_design_returns_the_library_shapers(client):
    r = client.post("/api/design", json={
        "system": {"frequency": 3.0, "damping": 0.04},
        "shapers": [{"kind": "zvd"}, {"kind": "ei", "params": {"humps": 2, "vtol": 0.03}}]})
    assert r.status_code == 200
    zvd, ei2 = (schema.from_dict(d) for d in r.json()["shapers"])
    np.testing.assert_allclose(zvd.times, ish.zvd(3.0, 0.04).times, rtol=1e-15)
    np.testing.assert_allclose(ei2.amplitudes, ish.ei(3.0, 0.04, 0.03, 2).amplitudes,
                               rtol=1e-12)


def test_analyze_matches_the_library(client):
    f, z = 2.5, 0.03
    r = analyze(client, system={"frequency": f, "damping": z},
                box={"frequency": [2.0, 3.0], "damping": [0.0, 0.06]}, vtol=0.05,
                shapers=[{"kind": "zv"}, {"kind": "ei"}], selected=1,
                grid={"curve": 401, "surface_frequencies": 41, "surface_dampings": 21,
                      "response_samples": 500})
    assert r.status_code == 200
    data = r.json()
    freq = np.array(data["frequency"])
    assert freq.size == 401
    zv = data["shapers"][0]
    curve = np.array(zv["frequency_curve"])
    # the ZV curve's zero is at the nominal frequency
    assert abs(freq[np.argmin(curve)] - f) <= freq[1]
    np.testing.assert_allclose(curve, ish.residual_vibration(ish.zv(f, z), freq, z),
                               atol=1e-15)
    assert zv["metrics"]["duration"] == pytest.approx(ish.zv(f, z).duration, rel=1e-15)
    band = ish.robust_band(ish.zv(f, z), f, z, 0.05)
    assert zv["metrics"]["band_frequency"]["relative_width"] == pytest.approx(
        band.relative_width, rel=1e-9)
    area = ish.robust_area(ish.ei(f, z), (2.0, 3.0), (0.0, 0.06), 0.05, n=analysis.BOX_POINTS)
    assert data["shapers"][1]["metrics"]["robust_area_box"] == pytest.approx(area)
    surface = data["surface"]
    assert surface["shaper"] == 1
    assert surface["name"] == "EI"
    assert np.array(surface["vibration"]).shape == (21, 41)
    assert zv["impulses"]["amplitudes"] == pytest.approx(ish.zv(f, z).amplitudes.tolist())
    traces = data["response"]["traces"]
    assert [t["name"] for t in traces] == ["unshaped", "ZV", "EI"]
    assert all(len(t["time"]) == 500 for t in traces)
    # the shaped step ends (within 1 %) no later than the ZV's last impulse; unshaped never
    assert traces[1]["settling_time"] <= ish.zv(f, z).duration + 1e-9
    assert traces[0]["settling_time"] is None or traces[0]["settling_time"] > 1.0


@pytest.mark.parametrize("definition", ["eq1", "ratio"])
def test_definition_is_passed_to_the_library(client, definition):
    f, z = 2.0, 0.1
    data = analyze(client, system={"frequency": f, "damping": z}, definition=definition,
                   shapers=[{"kind": "zvd"}], grid={"curve": 101}).json()
    assert data["definition"] == definition
    freq = np.array(data["frequency"])
    expected = ish.residual_vibration(ish.zvd(f, z), freq, z, definition=definition)
    np.testing.assert_allclose(data["shapers"][0]["frequency_curve"], expected, atol=1e-15)


def test_response_is_the_library_simulation(client):
    data = analyze(client, system={"frequency": 1.0, "damping": 0.1},
                   shapers=[{"kind": "zvd"}], grid={"response_samples": 300}).json()
    trace = data["response"]["traces"][1]
    t = np.array(trace["time"])
    fs = 1.0 / (t[1] - t[0])
    shaped = ish.zvd(1.0, 0.1).shape(np.ones(t.size), fs)[:t.size]
    np.testing.assert_allclose(trace["command"], shaped, atol=1e-12)
    y = ish.SecondOrder(1.0, 0.1).simulate(shaped, fs)
    np.testing.assert_allclose(trace["output"], y, atol=1e-12)
    assert trace["overshoot"] == pytest.approx(max(0.0, y.max() - 1.0))


def test_crane_move_is_the_library_simulation(client):
    from inputshaping.commands import shape_velocity, trapezoidal_velocity
    from inputshaping.crane import Crane2D, simulate_crane

    r = analyze(client, system={"kind": "crane", "rope_length": 0.6},
                box={"rope_length": [0.4, 1.0]}, shapers=[{"kind": "zv"}, {"kind": "zvd"}],
                move={"distance": 1.0, "max_velocity": 0.5, "max_acceleration": 1.0,
                      "fs": 100.0})
    assert r.status_code == 200
    data = r.json()
    crane = Crane2D(rope_length=0.6)
    assert data["nominal"] == {"frequency": pytest.approx(crane.natural_frequency),
                               "damping": 0.0}
    assert data["box"]["frequency"] == pytest.approx(
        [crane.with_rope_length(1.0).natural_frequency,
         crane.with_rope_length(0.4).natural_frequency])
    response = data["response"]
    assert response["kind"] == "crane"
    unshaped, zv, _ = response["traces"]
    v = trapezoidal_velocity(1.0, 0.5, 1.0, 100.0)
    shaped = shape_velocity(v, ish.zv(crane.natural_frequency), 100.0).velocity
    sim = simulate_crane(crane, shaped, fs=100.0, duration=response["window"])
    np.testing.assert_allclose(zv["output"], sim.angles[0], atol=1e-12)
    assert zv["residual_swing"] == pytest.approx(sim.residual_swing_x)
    assert zv["residual_swing"] < 0.01 * unshaped["residual_swing"]
    assert data["shapers"][0]["metrics"]["response"]["residual_swing"] == zv["residual_swing"]


def test_robust_cv_and_iir_kinds_are_the_library_designs(client):
    from inputshaping.iir import cheby2_bandstop, iir_bandstop, iir_for_range
    from inputshaping.robust import cv, robust

    f, z, box_f, box_z = 2.0, 0.02, (1.6, 2.4), (0.0, 0.05)
    r = client.post("/api/analyze", json={
        "system": {"frequency": f, "damping": z},
        "box": {"frequency": list(box_f), "damping": list(box_z)}, "vtol": 0.05,
        "shapers": [{"kind": "cv", "params": {"humps": 3}}, {"kind": "robust"},
                    {"kind": "cheby2", "params": {"order": 6, "fs": 200}},
                    {"kind": "iir", "params": {"family": "ellip"}},
                    {"kind": "iir_box"}],
        "grid": {"curve": 101, "surface_frequencies": 16, "surface_dampings": 8}})
    assert r.status_code == 200, r.text
    items = r.json()["shapers"]
    shapers = [schema.from_dict(i["shaper"]) for i in items]
    np.testing.assert_allclose(shapers[0].times, cv(f, z, 3, 0.05).times, rtol=1e-12)
    # the server's workers hold BLAS to one thread; the LP's answer moves by 2e-7 with more
    with threadpool_limits(1):
        design = robust(box_f, box_z, 0.05, candidates=False)
    np.testing.assert_allclose(shapers[1].times, design.shaper.times, rtol=1e-12)
    assert items[1]["metrics"]["note"] == design.message
    assert items[1]["metrics"]["worst_in_box"] <= 0.05 * (1 + 1e-6)
    np.testing.assert_allclose(shapers[2].sos, cheby2_bandstop(6, 20.0, (0.8 * f, 1.25 * f),
                                                               200.0).sos, rtol=1e-12)
    ellip = iir_bandstop(4, (0.8 * f, 1.25 * f), 100.0, family="ellip")
    np.testing.assert_allclose(shapers[3].sos, ellip.sos, rtol=1e-12)
    assert "DC gain" in items[3]["metrics"]["note"]  # even-order elliptic: gain 1 - ripple
    box_iir = iir_for_range(box_f, 0.05, 100.0, damping=z)
    np.testing.assert_allclose(shapers[4].sos, box_iir.sos, rtol=1e-12)
    for item in items[2:]:
        assert item["family"] == "iir"
        assert "impulses" not in item
        magnitude = np.array(item["frequency_response"]["magnitude"])
        assert magnitude.min() < 0.2  # the stop band is in the picture
        assert item["metrics"]["n_impulses"] is None
        assert item["metrics"]["shaped_step"]["overshoot"] > 0  # band-stops overshoot


def test_default_box_is_around_the_nominal(client):
    data = analyze(client, system={"frequency": 5.0, "damping": 0.05}).json()
    assert data["box"]["frequency"] == pytest.approx([4.0, 6.0])
    assert data["box"]["damping"] == pytest.approx([0.03, 0.07])


BAD = [
    ({"system": {"frequency": -1.0}}, "system.frequency"),
    ({"system": {"frequency": 0}}, "system.frequency"),
    ({"system": {"frequency": "fast"}}, "system.frequency"),
    ({"system": {"damping": 1.0}}, "system.damping"),
    ({"system": {"damping": -0.1}}, "system.damping"),
    ({"system": {"mass": 3}}, "system.mass"),
    ({"vtol": 0.0}, "vtol"),
    ({"vtol": 1.5}, "vtol"),
    ({"box": {"frequency": [3.0, 2.0]}}, "box.frequency"),
    ({"box": {"frequency": [0.0, 2.0]}}, "box.frequency"),
    ({"box": {"damping": [0.0, 1.2]}}, "box.damping"),
    ({"box": {"damping": [0.1]}}, "box.damping[1]"),
    ({"shapers": []}, "shapers"),
    ({"shapers": [{"kind": "zv"}] * 7}, "shapers"),
    ({"shapers": [{"kind": "nope"}]}, "shapers[0].kind"),
    ({"shapers": [{"design": "nope"}]}, "shapers[0].design"),
    ({"shapers": [{"design": "zv", "kind": "zvd"}]}, "shapers[0].kind"),  # one name only
    ({"shapers": [{"params": {}}]}, "shapers[0].design"),
    ({"shapers": [{"kind": "zv"}, {"kind": "ei", "params": {"vtol": 2}}]},
     "shapers[1].params.vtol"),
    ({"shapers": [{"kind": "ei", "params": {"humps": 4}}]}, "shapers[0].params.humps"),
    ({"shapers": [{"kind": "ei", "params": {"humps": 1.5}}]}, "shapers[0].params.humps"),
    ({"shapers": [{"kind": "ei", "params": {"vtol": ""}}]}, "shapers[0].params.vtol"),
    ({"shapers": [{"kind": "zv", "params": {"vtol": 0.1}}]}, "shapers[0].params.vtol"),
    ({"grid": {"curve": 10**6}}, "grid.curve"),
    ({"grid": {"curve": 3}}, "grid.curve"),
    ({"grid": {"surface_frequencies": 5000}}, "grid.surface_frequencies"),
    ({"grid": {"surface_dampings": 5000}}, "grid.surface_dampings"),
    ({"grid": {"response_samples": 10**7}}, "grid.response_samples"),
    ({"grid": {"curve": 1.5}}, "grid.curve"),
    ({"selected": 3}, "selected"),
    ({"shapers": [{"kind": "cv", "params": {"humps": 5}}]}, "shapers[0].params.humps"),
    ({"shapers": [{"kind": "cv", "params": {"along": "up"}}]}, "shapers[0].params.along"),
    ({"shapers": [{"kind": "cheby2", "params": {"order": 3}}]}, "shapers[0].params.order"),
    ({"shapers": [{"kind": "cheby2", "params": {"attenuation_db": -3}}]},
     "shapers[0].params.attenuation_db"),
    ({"shapers": [{"kind": "cheby2", "params": {"band_low": -1}}]}, "shapers[0].params.band_low"),
    ({"shapers": [{"kind": "cheby2", "params": {"fs": 4}}]}, "shapers[0]"),
    ({"shapers": [{"kind": "iir", "params": {"family": "bessel"}}]},
     "shapers[0].params.family"),
    ({"system": {"frequency": 0.05}, "shapers": [{"kind": "cheby2", "params": {"fs": 2000}}]},
     "shapers[0]"),
    ({"shapers": [{"kind": "cheby2", "params": {"order": 22}}]}, "shapers[0].params.order"),
    ({"box": {"frequency": [0.5, 2.5]}, "shapers": [{"kind": "robust"}]}, "shapers[0]"),
    ({"vtol": 0.01, "shapers": [{"kind": "robust"}]}, "shapers[0]"),
    ({"system": {"kind": "crane", "rope_length": 1e-4}}, "move.fs"),
    ({"system": {"kind": "crane", "rope_length": 0.01},
      "shapers": [{"kind": "cheby2", "params": {"fs": 50}}]}, "shapers[0]"),
    ({"system": {"kind": "boat"}}, "system.kind"),
    ({"definition": "peak"}, "definition"),
    ({"definition": "eq1", "shapers": [{"kind": "zv"}, {"kind": "cheby2"}]}, "definition"),
    ({"box": {"rope_length": [0.5, 1.0]}}, "box.rope_length"),
    ({"system": {"kind": "crane", "rope_length": -1}}, "system.rope_length"),
    ({"system": {"kind": "crane"}, "box": {"rope_length": [1.0, 0.5]}}, "box.rope_length"),
    ({"system": {"kind": "crane"}, "box": {"frequency": [1.0, 2.0]}}, "box.frequency"),
    ({"system": {"kind": "crane"}, "move": {"distance": 0}}, "move.distance"),
    ({"system": {"kind": "crane"}, "move": {"max_velocity": -1}}, "move.max_velocity"),
    ({"system": {"kind": "crane"}, "move": {"fs": 1e6}}, "move.fs"),
]


@pytest.mark.parametrize(("change", "field"), BAD, ids=[b[1] + str(i) for i, b in enumerate(BAD)])
def test_bad_input_is_422_naming_the_field(client, change, field):
    body = {"system": {"frequency": 2.0}, "shapers": [{"kind": "zv"}], **change}
    r = client.post("/api/analyze", json=body)
    assert field in fields(r)
    message = r.json()["detail"][0]["message"]
    assert message
    assert "Traceback" not in message


def test_caps_hold_at_their_edges(client):
    high = analysis.LIMITS["shapers"][1]
    assert analyze(client, shapers=[{"kind": "zv"}] * high).status_code == 200
    grid = {"curve": analysis.LIMITS["curve_points"][1],
            "surface_frequencies": analysis.LIMITS["surface_frequencies"][1],
            "surface_dampings": analysis.LIMITS["surface_dampings"][1]}
    r = analyze(client, grid=grid)
    assert r.status_code == 200
    assert len(r.json()["frequency"]) == grid["curve"]


def test_non_finite_and_malformed_json_are_422(client):
    raw = '{"system": {"frequency": NaN}, "shapers": [{"kind": "zv"}]}'
    r = client.post("/api/analyze", content=raw, headers={"Content-Type": "application/json"})
    assert "system.frequency" in fields(r)
    r = client.post("/api/analyze", content="{not json",
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 422
    assert "Traceback" not in r.text
    assert "shapers" in fields(client.post("/api/analyze", json={}))


def test_design_bad_input(client):
    r = client.post("/api/design", json={"system": {"damping": 2},
                                         "shapers": [{"kind": "zv"}]})
    assert fields(r) == ["system.damping"]
    r = client.post("/api/design", json={"shapers": [{"kind": "zv"}], "grid": {}})
    assert fields(r) == ["grid"]


def test_export_json_round_trips(client):
    r = client.post("/api/export", json={"system": {"frequency": 4.0, "damping": 0.03},
                                         "shaper": {"kind": "ei", "params": {"humps": 3}}})
    assert r.status_code == 200
    assert r.headers["content-disposition"] == 'attachment; filename="EI3.json"'
    back = schema.from_dict(json.loads(r.text))
    np.testing.assert_allclose(back.times, ish.ei(4.0, 0.03, 0.05, 3).times, rtol=1e-12)


def test_export_c_header_and_rrf_are_the_library_exports(client):
    from inputshaping import export
    from inputshaping.iir import cheby2_bandstop

    r = client.post("/api/export", json={"system": {"frequency": 4.0}, "format": "c-header",
                                         "fs": 1000, "name": "axis_x",
                                         "shaper": {"kind": "zvd"}})
    assert r.status_code == 200, r.text
    assert r.headers["content-disposition"] == 'attachment; filename="ZVD.h"'
    assert r.text == export.c_header(ish.zvd(4.0), 1000.0, "axis_x")
    assert "#define AXIS_X_DELAYS" in r.text
    # an IIR shaper keeps its own rate, whatever fs the page sends for impulse shapers
    r = client.post("/api/export", json={"system": {"frequency": 2.0}, "format": "c-header",
                                         "fs": 1000, "shaper": {"kind": "cheby2"}})
    assert r.status_code == 200, r.text
    assert r.text == export.c_header(cheby2_bandstop(4, 20.0, (1.6, 2.5), 100.0))
    r = client.post("/api/export", json={"system": {"frequency": 4.0}, "format": "rrf",
                                         "shaper": {"kind": "ei"}})
    assert r.status_code == 200, r.text
    assert r.text == export.rrf_command(ish.ei(4.0)) + "\n"
    assert r.headers["content-disposition"].endswith('filename="EI-m593.g"')


@pytest.mark.parametrize(("body", "field"), [
    ({"shaper": {"kind": "ei", "params": {"humps": 0}}}, "shaper.params.humps"),
    ({"shaper": {"kind": "x"}}, "shaper.kind"),
    ({"shaper": {"kind": "zv"}, "format": "pdf"}, "format"),
    ({"shaper": {"kind": "zv"}, "format": "c-header"}, "fs"),
    ({"shaper": {"kind": "zv"}, "format": "c-header", "fs": -5}, "fs"),
    ({"shaper": {"kind": "zv"}, "format": "c-header", "fs": 100, "name": "1x"}, "name"),
    ({"shaper": {"kind": "zv"}, "format": "c-header", "fs": 1e9}, "shaper"),
    ({"shaper": {"kind": "cheby2"}, "format": "rrf"}, "shaper"),
    ({}, "shaper"),
])
def test_export_bad_input(client, body, field):
    assert field in fields(client.post("/api/export", json=body))


def test_export_fits_a_long_shaper_into_rrfs_five_impulses(client):
    # a 2-hump CV has more impulses than RepRapFirmware runs: the export fits it (issue 20)
    r = client.post("/api/export", json={"shaper": {"kind": "cv", "params": {"humps": 2}},
                                         "system": {"frequency": 4.0}, "format": "rrf"})
    assert r.status_code == 200, r.text
    line = r.text.strip().splitlines()[-1]
    assert line.startswith('M593 P"custom"')
    words = {w[0]: w[1:] for w in line.split()[2:]}
    assert 1 <= len(words["H"].split(":")) <= 5
    assert len(words["H"].split(":")) == len(words["T"].split(":"))


def test_internal_errors_do_not_leak(monkeypatch):
    def broken(ctx, params):
        raise RuntimeError("secret detail /etc/passwd")

    kind = catalog.KINDS["zv"]
    monkeypatch.setitem(catalog.KINDS, "zv", catalog.Kind(kind.name, kind.label, kind.family,
                                                          kind.params, broken))
    # a ZV design is computed in the server's process (the cheap lane), where the patch holds
    r = TestClient(create_app(), raise_server_exceptions=False, base_url="http://localhost").post(
        "/api/design", json={"shapers": [{"kind": "zv"}]})
    assert r.status_code == 500
    assert r.json() == {"detail": [{"field": "", "message": "internal error"}]}
    assert "secret" not in r.text


def test_large_bodies_are_refused(client):
    from inputshaping.web.guard import MAX_BODY

    big = json.dumps({"shapers": [{"kind": "zv", "params": {"x" * MAX_BODY: 1}}]})
    r = client.post("/api/analyze", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert r.json()["detail"][0]["field"] == "body"

    def chunks(n):  # chunked, no Content-Length: the bytes read are counted
        yield b'{"shapers": [{"kind": "zv"}], "vtol": 0.05' + b" " * n
        yield b"}"

    r = client.post("/api/design", content=chunks(10), headers={"Content-Type": "application/json"})
    assert r.status_code == 200
    r = client.post("/api/design", content=chunks(MAX_BODY),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 413


def test_requests_write_nothing(client, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert analyze(client, shapers=[{"kind": "zvd"}]).status_code == 200
    assert client.post("/api/export", json={"shaper": {"kind": "zv"}}).status_code == 200
    assert list(tmp_path.iterdir()) == []


def test_running_server_binds_localhost():
    with running() as url:
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(f"{url}/api/catalog", timeout=10) as r:
            assert json.loads(r.read())["shapers"]


def test_serve_rejects_a_bad_port(capsys):
    assert main(["serve", "--port", "70000"]) == 2
    assert "port must be in 0..65535" in capsys.readouterr().err
    with running() as url:
        taken = url.rsplit(":", 1)[1]
        assert main(["serve", "--port", taken]) == 2
    err = capsys.readouterr().err
    assert f"cannot listen on 127.0.0.1:{taken}" in err
    assert len(err.strip().splitlines()) == 1


def test_floats_map_non_finite_to_null():
    assert analysis.floats([1.0, math.nan, math.inf]) == [1.0, None, None]
    assert analysis.floats([[1.0], [math.nan]]) == [[1.0], [None]]


def test_a_design_is_named_by_design_and_kind_is_still_accepted(client):
    body = {"system": {"frequency": 4.0, "damping": 0.03}}
    new = client.post("/api/design", json={**body, "shapers": [
        {"design": "ei", "params": {"humps": 2}}]})
    old = client.post("/api/design", json={**body, "shapers": [
        {"kind": "ei", "params": {"humps": 2}}]})
    assert new.status_code == old.status_code == 200
    assert new.json() == old.json()
    assert all(k["design"] == k["kind"] for k in client.get("/api/catalog").json()["shapers"])
    assert "deprecated" in client.get("/openapi.json").json()["info"]["description"]


def test_export_klipper_section_names_klippers_own_shaper(client):
    from inputshaping.calibrate.klipper import klipper_shaper

    body = {"system": {"frequency": 42.0, "damping": 0.1}, "format": "klipper"}
    r = client.post("/api/export", json={**body, "shaper": {"design": "ei",
                                                            "params": {"humps": 2}}})
    assert r.status_code == 200, r.text
    assert r.headers["content-disposition"].endswith('-printer.cfg"')
    lines = dict(ln.split(": ") for ln in r.text.splitlines() if ": " in ln and "#" not in ln)
    assert lines == {"shaper_type_x": "2hump_ei", "shaper_freq_x": "42.000",
                     "damping_ratio_x": "0.1000", "shaper_type_y": "2hump_ei",
                     "shaper_freq_y": "42.000", "damping_ratio_y": "0.1000"}
    assert klipper_shaper("2hump_ei", 42.0, 0.1).n_impulses == 4  # what Klipper will run
    for shaper in ({"design": "cv"}, {"design": "ei", "params": {"vtol": 0.03}},
                   {"design": "cheby2"}):
        r = client.post("/api/export", json={**body, "shaper": shaper})
        assert r.status_code == 422
        assert fields(r) == ["format"]
    r = client.post("/api/export", json={**body, "system": {"frequency": 42.0, "damping": 0.5},
                                         "shaper": {"design": "ei"}})  # Klipper's EI: <= 0.4
    assert fields(r) == ["system.damping"]


def test_smoothers_are_drawn_as_their_kernel_and_rated_like_the_others(client):
    # Kalico's smoother at the mode and the shortest smoother for the box (issue 20)
    f, z, box_f, box_z = 40.0, 0.05, (36.0, 44.0), (0.02, 0.08)
    r = client.post("/api/analyze", json={
        "system": {"frequency": f, "damping": z},
        "box": {"frequency": list(box_f), "damping": list(box_z)}, "vtol": 0.05,
        "shapers": [{"kind": "smooth_mzv"}, {"kind": "smoother_for_box",
                                             "params": {"degree": 8}}, {"kind": "zv"}],
        "grid": {"curve": 101, "surface_frequencies": 16, "surface_dampings": 8}})
    assert r.status_code == 200, r.text
    items = r.json()["shapers"]
    library = [ish.smoother("smooth_mzv", f), ish.smoother_for_box(box_f, box_z, 0.05, 8)]
    for item, s in zip(items[:2], library, strict=True):
        assert item["family"] == "smoother"
        assert "impulses" not in item
        assert "frequency_response" not in item
        got = schema.from_dict(item["shaper"])
        np.testing.assert_allclose(got.coefficients, s.coefficients, rtol=1e-9)
        t = np.array(item["kernel"]["times"])
        assert t[0] == 0.0
        assert t[-1] == pytest.approx(s.duration, rel=1e-12)
        np.testing.assert_allclose(item["kernel"]["values"], s.kernel(t), rtol=1e-12)
        m = item["metrics"]
        assert m["n_impulses"] is None
        assert m["kernel_degree"] == s.degree
        assert m["duration"] == pytest.approx(s.duration, rel=1e-12)
        assert m["worst_in_box"] == pytest.approx(
            ish.Box(box_f, box_z).worst(s).vibration, rel=1e-9)
    assert items[1]["metrics"]["worst_in_box"] <= 0.05 * (1 + 1e-6)
    assert items[0]["metrics"]["worst_in_box"] > 0.05  # Kalico's, at smoother_freq = f
    assert "kernel" not in items[2]
    assert items[2]["metrics"]["kernel_degree"] is None
