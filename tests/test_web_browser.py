"""The designer page in headless Chromium (Debian's package), driven by Playwright.

Skipped, with the reason, when Chromium or Playwright is missing; ``make test`` in CI installs
Chromium first, so there these tests run.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import inputshaping as ish

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason=f"Chromium not found at {CHROMIUM} (Debian: apt-get install chromium)")
sync_api = pytest.importorskip("playwright.sync_api",
                               reason="playwright is not installed (pip install playwright)")

from inputshaping.web import running  # noqa: E402

TIMEOUT = 20_000  # ms
# a page's first answer: Chromium, plotly.js and the server's compute worker (which imports the
# library) all start cold; at load 10 this took over 20 s
FIRST_ANSWER = 60_000  # ms


@pytest.fixture(scope="module")
def url():
    with running() as base:
        yield base


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True)
        yield b
        b.close()


@pytest.fixture(scope="module")
def context(browser):
    # one context for all tests: its HTTP cache keeps plotly.js between page loads
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
    yield ctx
    ctx.close()


@pytest.fixture
def page(context, url):
    pg = context.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(url)
    pg.wait_for_function("Number(document.body.dataset.updates) >= 1", timeout=FIRST_ANSWER)
    yield pg
    pg.close()
    assert errors == []


def updates(page):
    return int(page.evaluate("document.body.dataset.updates"))


def changed(page, action):
    """Do `action` and wait until the page has drawn a new answer."""
    before = updates(page)
    action()
    page.wait_for_function(
        f"Number(document.body.dataset.updates) > {before} || document.body.dataset.error",
        timeout=TIMEOUT)
    assert page.evaluate("document.body.dataset.error") == ""


def traces(page, plot, references=False):
    """The plot's traces: the shapers' (or, with `references`, the tolerance/box/nominal)."""
    return page.evaluate(f"""() => document.getElementById({plot!r}).data
        .filter(t => (t.meta === "reference") === {str(references).lower()})
        .map(t => ({{name: t.name, type: t.type || "scatter", x: t.x, y: t.y,
                    customdata: t.customdata}}))""")


def zero_of(trace):
    x, y = np.array(trace["x"], dtype=float), np.array(trace["y"], dtype=float)
    return x[np.argmin(y)], x[1] - x[0]


def test_frequency_change_moves_the_zero(page):
    zv = traces(page, "plot-frequency")[0]
    assert zv["name"] == "ZV"
    f0, step = zero_of(zv)
    assert abs(f0 - 2.0) <= step
    changed(page, lambda: page.fill("#frequency", "3.3"))
    zv = traces(page, "plot-frequency")[0]
    f1, step = zero_of(zv)
    assert abs(f1 - 3.3) <= step
    assert abs(f1 - f0) > 1.0
    # the box keeps its relative width; the diagonal's zero stays at scale 1
    assert float(page.input_value("#box-f-lo")) == pytest.approx(1.6 * 3.3 / 2, rel=1e-3)
    s1, step = zero_of(traces(page, "plot-diagonal")[0])
    assert abs(s1 - 1.0) <= step
    # bad input is shown, not drawn: the plots keep the last good answer
    before = updates(page)
    page.fill("#frequency", "-1")
    page.wait_for_function("document.body.dataset.error", timeout=TIMEOUT)
    status = page.inner_text("#status")
    assert "system.frequency" in status
    assert "must be >= 1e-06" in status  # the range check.frequency enforces
    assert updates(page) == before
    f2, step = zero_of(traces(page, "plot-frequency")[0])
    assert abs(f2 - 3.3) <= step


def test_switching_shapers(page):
    changed(page, lambda: page.select_option(".shaper-row:nth-child(1) select.kind", "zvd"))
    impulses = [t for t in traces(page, "plot-shape") if t["name"] == "ZVD"]
    assert len(impulses[-1]["x"]) == 3
    assert page.inner_text("#metrics tbody tr:nth-child(1) td:nth-child(2)") == "ZVD"
    changed(page, lambda: page.click("#add-shaper"))
    assert len(traces(page, "plot-frequency")) == 4
    changed(page, lambda: page.click(".shaper-row:nth-child(1) .remove"))
    names = [t["name"] for t in traces(page, "plot-frequency")]
    assert names == ["ZVD", "EI", "ZV"]
    # a hump count for EI: the 2-hump EI has 4 impulses
    changed(page, lambda: page.fill(".shaper-row:nth-child(2) input[data-param=humps]", "2"))
    assert page.inner_text("#metrics tbody tr:nth-child(2) td:nth-child(3)") == "4"
    assert traces(page, "plot-surface")[0]["type"] == "heatmap"
    page.select_option("#surface-kind", "surface")  # redrawn from the last answer
    assert traces(page, "plot-surface")[0]["type"] == "surface"


def test_download_round_trips_through_the_cli(page, tmp_path):
    changed(page, lambda: page.check("#metrics tbody tr:nth-child(2) input[type=radio]"))
    assert page.inner_text("#surface-name") == "ZVD"
    with page.expect_download(timeout=TIMEOUT) as info:
        page.click("#download-json")
    download = info.value
    assert download.suggested_filename == "ZVD.json"
    path = tmp_path / download.suggested_filename
    download.save_as(path)
    exe = Path(sys.executable).with_name("inputshaping")
    out = subprocess.run([str(exe), "sensitivity", str(path), "--json"], capture_output=True,
                         text=True, check=True, timeout=120).stdout
    metrics = json.loads(out)
    assert metrics["shaper"] == "ZVD"
    assert metrics["frequency"] == pytest.approx(2.0)
    assert metrics["damping"] == pytest.approx(0.02)
    shown = page.inner_text("#metrics tbody tr:nth-child(2) td:nth-child(6)")
    assert float(shown) == pytest.approx(100 * metrics["band_frequency"]["relative_width"],
                                         rel=5e-3)
    page.fill("#export-fs", "500")
    with page.expect_download(timeout=TIMEOUT) as info:
        page.click("#download-c")
    header = tmp_path / info.value.suggested_filename
    info.value.save_as(header)
    assert header.name == "ZVD.h"
    text = header.read_text()
    assert "#define ZVD_DELAYS" in text
    assert "fs = 500 Hz" in text


def test_crane_system(page):
    changed(page, lambda: page.select_option("#system-kind", "crane"))
    assert page.is_visible("#rope")
    assert not page.is_visible("#frequency")
    f, step = zero_of(traces(page, "plot-frequency")[0])
    pendulum = np.sqrt(9.81 / 0.8) / (2 * np.pi)
    assert abs(f - pendulum) <= step
    assert "swing" in page.inner_text("#response-title")
    swing = traces(page, "plot-response")
    assert [t["name"] for t in swing] == ["unshaped", "ZV", "ZVD", "EI"]
    # unshaped, the payload swings by degrees; the ZV-shaped move leaves it nearly still
    unshaped, zv = (np.abs(np.array(t["y"], dtype=float)) for t in swing[:2])
    assert unshaped[-200:].max() > 1.0
    assert zv[-200:].max() < 0.05 * unshaped[-200:].max()
    changed(page, lambda: page.fill("#rope", "0.4"))
    f, step = zero_of(traces(page, "plot-frequency")[0])
    assert abs(f - np.sqrt(9.81 / 0.4) / (2 * np.pi)) <= step


def test_iir_and_robust_shapers(page):
    assert not page.is_visible("#plot-frf")
    changed(page, lambda: page.select_option(".shaper-row:nth-child(3) select.kind", "iir"))
    assert page.is_visible("#plot-frf")
    changed(page, lambda: page.fill(".shaper-row:nth-child(3) input[data-param=order]", "2"))
    changed(page, lambda: page.select_option(
        ".shaper-row:nth-child(3) select[data-param=family]", "notch"))
    frf = traces(page, "plot-frf")
    assert [t["name"] for t in frf] == ["Notch"]
    f, step = zero_of(frf[0])  # the notch sits at the band's geometric centre
    assert abs(f - 2.0 * np.sqrt(0.8 * 1.25)) <= step
    assert page.inner_text("#metrics tbody tr:nth-child(3) td:nth-child(3)") == "IIR"
    changed(page, lambda: page.select_option(".shaper-row:nth-child(1) select.kind", "robust"))
    assert "shortest shaper found" in page.inner_text("#notes")


def test_a_smoother_is_drawn_as_its_kernel_on_its_own_axis(page):
    changed(page, lambda: page.select_option(".shaper-row:nth-child(3) select.kind",
                                             "smooth_mzv"))
    drawn = page.evaluate("""() => document.getElementById("plot-shape").data
        .filter(t => t.yaxis === "y2").map(t => ({name: t.name, x: t.x, y: t.y}))""")
    assert [t["name"] for t in drawn] == ["smooth_mzv kernel"]
    s = ish.smoother("smooth_mzv", 2.0)  # the page's default mode is 2 Hz
    np.testing.assert_allclose(drawn[0]["y"], s.kernel(np.array(drawn[0]["x"])), rtol=1e-9)
    assert drawn[0]["x"][-1] == pytest.approx(s.duration, rel=1e-12)
    assert page.evaluate("document.getElementById('plot-shape').layout.yaxis2.title.text") == (
        "kernel w(t) [1/s]")
    assert page.inner_text("#metrics tbody tr:nth-child(3) td:nth-child(3)") == (
        "kernel (degree 6)")


def test_table_and_exports_are_in_view_and_nothing_covers_the_plots(page):
    """At 1400 x 1000 the metrics table and the export buttons need no scrolling."""
    for sel in ("#metrics", "#download-json", "#download-c", "#download-rrf", "#export-fs"):
        box = page.locator(sel).bounding_box()
        assert box["y"] + box["height"] <= 1000, sel
    page.hover("#plot-surface")  # plotly shows its toolbar on hover, if it has one
    assert page.locator(".modebar").count() == 0


def test_reference_lines_have_legend_entries(page):
    for plot in ("plot-frequency", "plot-diagonal"):
        names = [t["name"] for t in traces(page, plot, references=True)]
        assert names == ["V_tol 5.0 %", "box", "nominal"]
    tol = traces(page, "plot-frequency", references=True)[0]
    assert tol["y"] == [5.0, 5.0]
    assert [t["name"] for t in traces(page, "plot-surface", references=True)] == [
        "V = V_tol", "box"]


def test_coinciding_impulses_are_drawn_side_by_side(page):
    # ZV, ZVD and EI all have an impulse at t = 0 (and ZVD and EI at one half period)
    markers = [t for t in traces(page, "plot-shape") if t["customdata"] is not None]
    assert [t["name"] for t in markers] == ["ZV", "ZVD", "EI"]
    drawn = [x for t in markers for x in t["x"]]
    assert len(set(np.round(drawn, 9))) == len(drawn)  # no stem on top of another
    for t in markers:  # each shifted by less than 2 % of the span; hover has the true time
        assert np.max(np.abs(np.array(t["x"]) - np.array(t["customdata"]))) <= 0.02 * 0.5
    zero = [t["customdata"][0] for t in markers]
    assert zero == [0.0, 0.0, 0.0]


def test_table_numbers_have_one_format(page):
    import re

    heads = [h.strip() for h in page.locator("#metrics thead th").all_inner_texts()]
    rows = [r.locator("td").all_inner_texts() for r in page.locator("#metrics tbody tr").all()]
    decimals = {"[s]": 3, "[%]": 1}
    for j, head in enumerate(heads):
        unit = next((u for u in decimals if head.endswith(u)), None)
        if unit is None:
            continue
        for row in rows:
            cell = row[j].removeprefix("> ")
            # fixed point with the unit's decimals: no exponent, no varying precision
            assert re.fullmatch(rf"-?\d+\.\d{{{decimals[unit]}}}|—", cell), (head, cell)


def test_measurement_upload_draws_the_psd_and_fills_the_box(page):
    csv = Path(__file__).parent / "data" / "klipper-voron" / "resonances_x_20220919_172212.csv"
    page.select_option("#system-kind", "measurement")
    assert page.is_visible("#measurement-file")
    assert not page.is_visible("#plot-psd")  # nothing to draw before a file
    page.set_input_files("#measurement-file", str(csv))
    page.wait_for_function("document.body.dataset.measurement && "
                           "Number(document.body.dataset.shaped) >= 1", timeout=TIMEOUT)
    assert page.evaluate("document.body.dataset.measurement") == "loaded"
    assert page.is_visible("#plot-psd")
    modes = ish.identify(str(csv))  # what the page shows must be the library's identification
    box = next(b for b in modes.box() if b.frequency_range[0] <= modes.main.frequency
               <= b.frequency_range[1])
    for id_, want in (("box-f-lo", box.frequency_range[0]), ("box-f-hi", box.frequency_range[1]),
                      ("box-z-lo", box.damping_range[0]), ("box-z-hi", box.damping_range[1]),
                      ("frequency", modes.main.frequency), ("damping", modes.main.damping)):
        assert float(page.input_value(f"#{id_}")) == pytest.approx(want, rel=1e-3), id_
    psd = traces(page, "plot-psd")
    assert [t["name"].split(":")[0] for t in psd] == [f"measured ({csv.name})", "fitted modes",
                                                      "ZV", "ZVD", "EI"]
    measured, zv = np.array(psd[0]["y"]), np.array(psd[2]["y"])
    assert zv.max() < 0.5 * measured.max()  # the PSD after ZV: its peak is gone
    shapes = page.evaluate("document.getElementById('plot-psd').layout.shapes.length")
    assert shapes == 2 * len(modes.modes)  # each mode's interval and its frequency
    assert "95 % interval" in page.inner_text("#measured-modes")
    # a malformed file dropped on the page: the reader's one line, shown there
    page.evaluate("""() => {
        const dt = new DataTransfer();
        dt.items.add(new File(["freq,psd_x,psd_y,psd_z,psd_xyz\\n0,1,1,1,3\\n1.5,nan,1,1,3\\n"],
                              "broken.csv", { type: "text/csv" }));
        document.getElementById("measurement-drop").dispatchEvent(
            new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true }));
    }""")
    page.wait_for_function("document.body.dataset.measurement === 'error'", timeout=TIMEOUT)
    assert "broken.csv, line 3" in page.inner_text("#measurement-info")
    assert not page.is_visible("#plot-psd")
