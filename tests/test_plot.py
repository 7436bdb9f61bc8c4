"""Figure rules: legends beside the data, labels that do not collide, everything drawn named."""

import itertools

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import inputshaping as ish
from inputshaping import plot
from inputshaping.commands import trapezoidal_velocity
from inputshaping.crane import Crane2D, simulate_crane


def _overlap(a, b):
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_close_marks_get_labels_that_do_not_overlap():
    cheb = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0)
    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    # the four pendulum frequencies of 0.4-1.0 m ropes: 0.05 decade apart on a log axis
    marks = {f"{r:g} m": np.sqrt(9.81 / r) / (2 * np.pi) for r in (0.4, 0.6, 0.8, 1.0)}
    cheb.frequency_response(np.geomspace(0.02, 50, 500)).plot(ax=ax, band=(0.38, 4.2),
                                                              marks=marks)
    ax.set_xscale("log")
    fig.canvas.draw()
    texts = [t for t in ax.texts if t.get_text() in marks]
    assert len(texts) == 4
    # the text alone (an annotation's own extent includes its leader line)
    boxes = [matplotlib.text.Text.get_window_extent(t) for t in texts]
    for a, b in itertools.combinations(boxes, 2):
        assert not _overlap(a, b)
    labels = ax.get_legend_handles_labels()[1]
    assert "marked frequencies" in labels
    assert "stop band 0.38-4.2 Hz" in labels
    plt.close(fig)


def test_saved_legends_sit_beside_the_axes(tmp_path, monkeypatch):
    seen = {}
    real = plot._outside_legend

    def spy(ax, *, colorbar):
        real(ax, colorbar=colorbar)
        ax.figure.canvas.draw()
        seen["legend"] = ax.get_legend().get_window_extent()
        seen["axes"] = ax.get_window_extent()

    monkeypatch.setattr(plot, "_outside_legend", spy)
    curve = ish.sensitivity_curve(ish.zvd(4.0), np.linspace(0, 8, 200))
    plot.save_figure(lambda ax: curve.plot(ax=ax, vtol=0.05), tmp_path / "c.png", legend=True)
    assert not _overlap(seen["legend"], seen["axes"])
    assert (tmp_path / "c.png").stat().st_size > 1000


def test_tolerance_line_is_drawn_and_named_once():
    fig, ax = plt.subplots()
    for s in (ish.zv(4.0), ish.zvd(4.0), ish.ei(4.0, 0.0, 0.05)):
        ish.sensitivity_curve(s, np.linspace(0, 8, 100)).plot(ax=ax, vtol=0.05)
    labels = ax.get_legend_handles_labels()[1]
    assert labels.count("Vtol = 5 %") == 1
    assert len(ax.get_lines()) == 4
    plt.close(fig)


def test_crane_swing_says_when_x_and_y_coincide():
    v = trapezoidal_velocity(1.2, 0.4, 0.5, 100.0)
    fig, ax = plt.subplots()
    same = simulate_crane(Crane2D(), v, v, 100.0, model="linear")
    lines = same.plot(ax=ax, label="unshaped")
    assert [ln.get_label() for ln in lines] == ["unshaped θx = θy (coincide)"]
    lines = same.plot(ax=ax, kind="position", label="p")
    assert lines[0].get_label() == "p trolley x = trolley y (coincide)"
    apart = simulate_crane(Crane2D(), v, 0.5 * v, 100.0, model="linear")
    lines = apart.plot(ax=ax, label="half y")
    assert [ln.get_label() for ln in lines] == ["half y θx", "half y θy"]
    labels = ax.get_legend_handles_labels()[1]
    assert "unshaped command end" in labels
    plt.close(fig)


@pytest.mark.parametrize(("shaper", "text"), [
    (ish.zvd(4.0, 0.03), "ZVD (zero vibration and derivative) at 4 Hz, damping 0.03"),
    (ish.ei(4.0, 0.03, 0.05, 3), "EI3 (3-hump extra-insensitive, Vtol 5 %) at 4 Hz"),
    (ish.cv(4.0, 0.03, 2, 0.05), "CV2 (2-hump robust convolution, Vtol 5 %) at 4 Hz"),
    (ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0),
     "(Chebyshev II band-stop, order 4, 20 dB), fs = 100 Hz"),
])
def test_describe_names_the_shaper_in_full(shaper, text):
    assert text in plot.describe(shaper)


@pytest.mark.parametrize("kind", ["frequency", "diagonal", "surface"])
def test_sensitivity_report_has_title_legend_and_metrics(kind, tmp_path):
    from inputshaping import sensitivity as sens

    s = ish.ei(2.0, 0.02, 0.05)
    metrics = {"frequency": 2.0, "damping": 0.02, "duration": s.duration,
               "band_frequency": sens.robust_band(s, 2.0, 0.02, 0.05).__dict__,
               "band_diagonal": sens.robust_band(s, 2.0, 0.02, 0.05, along="diagonal").__dict__,
               "robust_area": sens.robust_area(s, (0, 4), (0, 0.04), 0.05)}
    result = {"frequency": lambda: sens.sensitivity_curve(s, np.linspace(0, 4, 200), 0.02),
              "diagonal": lambda: sens.diagonal_curve(s, 2.0, 0.02, np.linspace(0, 2, 200)),
              "surface": lambda: sens.sensitivity_surface(s, np.linspace(0, 4, 41),
                                                          np.linspace(0, 0.1, 11))}[kind]()
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d" if kind == "surface" else None)
    plot.sensitivity_report(result, s, metrics, ax, vtol=0.05)
    assert ax.get_title().startswith("EI (1-hump extra-insensitive")
    text = "\n".join(t.get_text() for t in ax.texts)
    assert f"duration {s.duration:.4g} s" in text
    assert "robust area" in text
    assert "along the diagonal" in text
    assert any("5 %" in label for label in ax.get_legend_handles_labels()[1])
    plt.close(fig)
