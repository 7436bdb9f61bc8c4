"""The judge: a box's refined worst V, its area, and the report card of judge()."""

import importlib
import json
import math

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.calibrate import klipper
from inputshaping.judge import GRID, Box


def _brute(shaper, box, nf=2001, nz=201, definition="auto"):
    f, z = box.grid(nf, nz)
    return float(ish.residual_vibration(shaper, f, z, definition=definition).max())


SHAPERS = {
    "zvd": lambda: ish.zvd(4.0, 0.05),
    "ei3": lambda: ish.ei(4.0, 0.0, 0.05, humps=3),
    "cv2": lambda: ish.cv(4.0, 0.05, humps=2),
    "digital": lambda: ish.discretize(ish.zvd(4.0, 0.05), 200.0),
    "iir": lambda: ish.cheby2_bandstop(4, 20.0, (3.0, 5.3), 200.0),
}


@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_worst_is_never_below_a_dense_grid(name):
    shaper = SHAPERS[name]()
    box = Box((3.0, 5.5), (0.0, 0.12))
    w = box.worst(shaper)
    f, z = box.grid(*box.grid_for(shaper))
    assert w.vibration >= ish.residual_vibration(shaper, f, z).max()
    # a 30 x denser grid finds nothing the refinement missed (to 1e-9 of V)
    assert w.vibration >= _brute(shaper, box) - 1e-9
    lo, hi = box.frequency_range
    assert lo <= w.frequency <= hi
    assert 0.0 <= w.damping <= 0.12
    assert float(ish.residual_vibration(shaper, w.frequency, w.damping)) == pytest.approx(
        w.vibration, rel=1e-12)


def test_worst_finds_a_peak_between_grid_points():
    # a long shaper ripples fast in frequency: the refined maximum beats its own grid's
    shaper = ish.convolve(*[ish.zv(4.0 + 0.1 * k) for k in range(6)])
    box = Box((3.0, 6.0))
    f, z = box.grid(GRID, 1)
    grid_max = ish.residual_vibration(shaper, f, z).max()
    w = box.worst(shaper)
    assert w.vibration > grid_max
    assert w.vibration >= _brute(shaper, box, nf=200_001, nz=1) - 1e-12


def test_worst_of_a_point_box_is_v_there():
    s = ish.ei(4.0, 0.02)
    w = Box((4.3, 4.3), (0.02, 0.02)).worst(s)
    assert w.vibration == float(ish.residual_vibration(s, 4.3, 0.02))


@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_area_is_robust_area_on_the_documented_grid(name):
    shaper = SHAPERS[name]()
    box = Box((3.0, 5.5), (0.0, 0.12))
    assert box.area(shaper, 0.05) == ish.robust_area(shaper, (3.0, 5.5), (0.0, 0.12), 0.05,
                                                     n=GRID)


def test_box_checks_its_ranges():
    with pytest.raises(ish.ParameterError, match="damping_range"):
        Box((1.0, 2.0), (0.0, 1.0))
    with pytest.raises(ish.ParameterError, match="frequency_range"):
        Box((2.0, 1.0))
    assert Box((1, 2)).damping_range == (0.0, 0.0)


def test_robust_box_is_the_judges():
    assert importlib.import_module("inputshaping.robust").Box is ish.Box is Box


@pytest.mark.parametrize("name", sorted(SHAPERS))
def test_judge_agrees_with_the_engine(name):
    shaper = SHAPERS[name]()
    mode = (4.0, 0.05)
    j = ish.judge(shaper, mode)
    assert j.vibration == float(ish.residual_vibration(shaper, *mode))
    for along, band in (("frequency", j.frequency_band), ("diagonal", j.diagonal_band)):
        ref = ish.robust_band(shaper, *mode, 0.05, along=along, max_scale=4.0)
        assert (band.low, band.high) == pytest.approx((ref.low, ref.high), nan_ok=True)
    assert j.box.frequency_range == pytest.approx((3.2, 4.8))
    assert j.box.damping_range == pytest.approx((0.03, 0.07))
    assert j.worst == j.box.worst(shaper)
    assert j.area == j.box.area(shaper, 0.05)
    assert j.higher_modes == tuple(
        float(v) for v in ish.residual_vibration(shaper, [8.0, 12.0], 0.05))
    assert j.costs.settling_1pct == ish.step_costs(shaper).settling_1pct
    json.dumps(j.to_dict(), allow_nan=False)


def test_an_empty_band_says_why():
    j = ish.judge(ish.zv(4.0), (6.0, 0.0))
    assert math.isnan(j.frequency_band.low)
    assert "no band" in j.frequency_band_reason
    assert j.to_dict()["frequency_band"]["low"] is None
    assert ish.judge(ish.zv(4.0), (4.0, 0.0)).frequency_band_reason == ""


def _spectrum():
    f = np.arange(5.0, 200.0, 0.5)
    psd = 1e3 * np.exp(-0.5 * ((f - 40.0) / 3.0) ** 2) + 10.0
    return f, psd


def test_klipper_metrics_are_klippers():
    f, psd = _spectrum()
    s = klipper.klipper_shaper("mzv", 40.0)
    k = ish.judge(s, (40.0, 0.1), spectrum=(f, psd)).klipper
    assert k.remaining_vibration == pytest.approx(klipper.remaining_vibration(s, f, psd),
                                                  rel=1e-9, abs=1e-15)
    assert k.smoothing == pytest.approx(klipper.smoothing(s), rel=1e-12)
    assert k.max_accel == pytest.approx(klipper.max_accel(s), rel=1e-12)
    # the one convention: R is the shaped PSD above the threshold over the PSD above it
    c = psd.max() / 20.0
    assert k.remaining_vibration == pytest.approx(
        np.maximum(k.shaped_psd - c, 0).sum() / np.maximum(psd - c, 0).sum(), rel=1e-12)
    assert k.damping in klipper.TEST_DAMPINGS
    assert np.all(k.shaped_psd <= psd * (1 + 1e-12))


def test_klipper_metrics_on_an_iir_read_its_impulse_response():
    f, psd = _spectrum()
    iir = ish.cheby2_bandstop(4, 20.0, (32.0, 50.0), 1000.0)
    k = ish.judge(iir, (40.0, 0.05), spectrum=(f, psd)).klipper
    assert 0.0 <= k.remaining_vibration < 1.0
    assert k.smoothing > 0
    assert k.max_accel > 0


def test_judge_rejects_bad_inputs():
    s = ish.zvd(4.0)
    with pytest.raises(ish.ParameterError, match="mode"):
        ish.judge(s, 4.0)
    with pytest.raises(ish.ParameterError, match="vtol"):
        ish.judge(s, (4.0, 0.0), vtol=1.5)
    with pytest.raises(TypeError, match="Box"):
        ish.judge(s, (4.0, 0.0), box=((3, 5), (0, 0)))
    with pytest.raises(ish.ParameterError, match="spectrum"):
        ish.judge(s, (4.0, 0.0), spectrum=([1.0, 2.0], [-1.0, 1.0]))
    with pytest.raises(TypeError):
        ish.judge(s, (4.0, 0.0), colour="red")


def test_judgement_plot(tmp_path):
    pytest.importorskip("matplotlib")
    j = ish.judge(ish.ei(4.0, 0.02), (4.0, 0.02))
    ax = j.plot()
    labels = [line.get_label() for line in ax.get_lines()]
    assert any(label.startswith("worst in box") for label in labels)
    ax.figure.savefig(tmp_path / "judge.png")


def test_designer_sensitivity_verb_and_judge_agree_on_the_worst_v(tmp_path, capsys):
    from inputshaping.cli import main
    from inputshaping.web import analysis

    box = Box((3.0, 5.2), (0.0, 0.1))
    ctx = analysis.context(4.0, 0.05, box.frequency_range, box.damping_range, 0.05)
    specs = [{"kind": "ei", "params": {"humps": 2}}, {"kind": "iir_box", "params": {}}]
    shapers = analysis.design(ctx, specs)
    page = analysis.analyze(ctx, specs, shapers, analysis.Grids.checked(64, 16, 8, 200),
                            selected=0)
    for shaper, item in zip(shapers, page["shapers"], strict=True):
        judged = ish.judge(shaper, (4.0, 0.05), box)
        assert item["metrics"]["worst_in_box"] == judged.worst.vibration
        assert item["metrics"]["robust_area_box"] == judged.area
        path = tmp_path / "shaper.json"
        ish.save(shaper, path)
        assert main(["sensitivity", str(path), "--frequency", "4", "--damping", "0.05",
                     "--frequency-range", "3", "5.2", "--damping-range", "0", "0.1",
                     "--json"]) == 0
        verb = json.loads(capsys.readouterr().out)
        assert verb["worst_in_box"]["vibration"] == judged.worst.vibration
        assert verb["robust_area_box"] == judged.area


@pytest.mark.parametrize("definition", ["auto", "ratio"])
def test_worst_each_is_box_worst_for_every_kind(definition):
    # the stacked evaluation gives every shaper's Box.worst, a filter and a smoother included
    shapers = [make() for make in SHAPERS.values()] + [ish.zv(5.0), ish.smoother("smooth_zv", 5.0)]
    boxes = [Box((3.0, 5.0), (0.0, 0.1)), Box((4.5, 4.5), (0.02, 0.2)), Box((2.0, 9.0))]
    if definition == "ratio":
        shapers = shapers[:-1]
    got = importlib.import_module("inputshaping.judge").worst_each(shapers, boxes,
                                                                   definition=definition)
    want = [[b.worst(s, definition=definition).vibration for b in boxes] for s in shapers]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def test_stacked_vibration_is_each_shapers_own():
    from inputshaping.sensitivity import stacked_vibration

    shapers = [ish.zvd(4.0, 0.05), ish.ei(6.0, 0.1, 0.05, humps=2), ish.zv(3.0)]
    rng = np.random.default_rng(3)
    owner = rng.integers(0, 3, (40, 5))
    f, z = rng.uniform(0.0, 20.0, (40, 5)), rng.uniform(0.0, 0.5, (40, 1))
    for definition in ("eq1", "ratio"):
        got = stacked_vibration(shapers, owner, f, z, definition)
        want = np.choose(owner, [ish.residual_vibration(s, f, z, definition=definition)
                                 for s in shapers])
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    with pytest.raises(ish.ParameterError, match="owner"):
        stacked_vibration(shapers, 3, 4.0, 0.0)
    with pytest.raises(TypeError, match="impulse shapers"):
        stacked_vibration([SHAPERS["iir"]()], 0, 4.0, 0.0)


def test_stacked_grid_is_each_shapers_own_grid():
    from inputshaping.sensitivity import stacked_grid

    shapers = [ish.zvd(4.0, 0.05), ish.ei(6.0, 0.1, 0.05, humps=2), ish.zv(3.0)]
    owner = [0, 1, 2, 1, 0]
    freqs = [np.linspace(2.0, 6.0, 61), np.linspace(5.0, 7.0, 61), np.linspace(1.0, 9.0, 7),
             np.array([4.0]), np.array([1.0, 2.5, 6.0])]       # the last one uneven
    damps = [np.linspace(0.0, 0.1, 61), np.linspace(0.05, 0.2, 5), np.array([0.3]),
             np.linspace(0.0, 0.5, 4), np.array([0.0, 0.1])]
    for definition in ("eq1", "ratio"):
        got = stacked_grid(shapers, owner, freqs, damps, definition)
        for j, o in enumerate(owner):
            want = ish.residual_vibration(shapers[o], freqs[j][:, None], damps[j][None, :],
                                          definition=definition)
            np.testing.assert_allclose(got[j], want, rtol=1e-12, atol=1e-15)
    with pytest.raises(ish.ParameterError, match="one entry per grid"):
        stacked_grid(shapers, [0], freqs, damps)
