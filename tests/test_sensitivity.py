import concurrent.futures as cf
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import inputshaping as ish
from inputshaping import sensitivity as sens


def eq1(shaper, f, z):
    """Eq. (1) of the CV paper written out with cos/sin, the literature's form."""
    w = 2 * np.pi * np.asarray(f, float)[..., None]
    z = np.asarray(z, float)[..., None]
    a, t = shaper.amplitudes, shaper.times
    wd = w * np.sqrt(1 - z**2)
    e = np.exp(z * w * t)
    c = (a * e * np.cos(wd * t)).sum(-1)
    s = (a * e * np.sin(wd * t)).sum(-1)
    return np.exp(-z[..., 0] * w[..., 0] * t[-1]) * np.hypot(c, s)


SHAPERS = [ish.zv(4, 0.03), ish.zvd(4, 0.03), ish.ei(4, 0.03, humps=3),
           ish.convolve(*(ish.zv(f, 0.03) for f in (3, 3.5, 4, 4.5)))]


@pytest.mark.parametrize("shaper", SHAPERS, ids=lambda s: s.name)
def test_residual_vibration_equals_eq1(shaper):
    f = np.linspace(0, 12, 97)[:, None]
    z = np.linspace(0, 0.5, 11)[None, :]
    np.testing.assert_allclose(ish.residual_vibration(shaper, f, z), eq1(shaper, f, z),
                               atol=1e-13)


def test_broadcasting_and_scalars():
    s = ish.zvd(4, 0.03)
    assert ish.residual_vibration(s, 4.0, 0.03).shape == ()
    assert ish.residual_vibration(s, np.ones((2, 3, 4)), 0.0).shape == (2, 3, 4)
    assert ish.residual_vibration(s, 0.0) == pytest.approx(1.0)


def test_ratio_definition():
    s = ish.zvd(4, 0.1)
    f, z = np.linspace(1, 8, 20), 0.1
    v1 = ish.residual_vibration(s, f, z)
    vr = ish.residual_vibration(s, f, z, definition="ratio")
    np.testing.assert_allclose(vr, v1 * np.exp(z * 2 * np.pi * f * s.duration))
    np.testing.assert_allclose(ish.residual_vibration(s, f, 0.0, definition="ratio"),
                               ish.residual_vibration(s, f, 0.0))


@pytest.mark.parametrize("definition", ["eq1", "ratio"])
@pytest.mark.parametrize("shaper", SHAPERS, ids=lambda s: s.name)
def test_fast_surface_equals_direct(shaper, definition):
    f = np.linspace(0.0, 9.0, 300)
    z = np.linspace(0.0, 0.4, 37)
    surf = ish.sensitivity_surface(shaper, f, z, definition=definition)
    assert surf.vibration.shape == (300, 37)
    direct = ish.residual_vibration(shaper, f[:, None], z[None, :], definition=definition)
    np.testing.assert_allclose(surf.vibration, direct, rtol=1e-10, atol=1e-13)


def test_surface_nonuniform_grid():
    s = SHAPERS[2]
    f = np.geomspace(0.5, 9, 100)
    z = np.array([0.0, 0.05])
    np.testing.assert_allclose(ish.sensitivity_surface(s, f, z).vibration,
                               eq1(s, f[:, None], z[None, :]), atol=1e-13)


def test_chunking_bounds_memory(monkeypatch):
    monkeypatch.setattr(sens, "_CHUNK", 64)
    s = SHAPERS[3]
    f = np.linspace(0, 8, 100)
    z = np.linspace(0, 0.1, 7)
    np.testing.assert_allclose(ish.sensitivity_surface(s, f, z).vibration,
                               eq1(s, f[:, None], z[None, :]), atol=1e-13)
    np.testing.assert_allclose(ish.residual_vibration(s, f[:, None], z),
                               eq1(s, f[:, None], z[None, :]), atol=1e-13)


def test_curves():
    s = ish.ei(4, 0.03)
    c = ish.sensitivity_curve(s, np.linspace(0, 8, 81), 0.03)
    assert c.along == "frequency"
    assert c.nominal == (4.0, 0.03)
    np.testing.assert_allclose(c.scales, c.frequencies / 4)
    d = ish.diagonal_curve(s, 4, 0.03, np.linspace(0, 2, 21))
    np.testing.assert_allclose(d.dampings, 0.03 * d.scales)
    np.testing.assert_allclose(d.vibration, eq1(s, d.frequencies, d.dampings), atol=1e-13)
    with pytest.raises(ish.ParameterError, match="scales"):
        ish.diagonal_curve(s, 4, 0.5, [0, 2.5])


def test_band_of_zv_closed_form():
    # undamped ZV: V = |cos(pi f / (2 f_n))|, so V <= vtol for |f/f_n - 1| <= 1 - 2 acos(v)/pi
    vtol = 0.05
    b = ish.robust_band(ish.zv(2.0), 2.0, 0.0, vtol, rtol=0.0)
    half = 1 - 2 * math.acos(vtol) / math.pi
    assert b.low_scale == pytest.approx(1 - half, abs=1e-9)
    assert b.high_scale == pytest.approx(1 + half, abs=1e-9)
    assert b.width == pytest.approx(2 * half * 2.0, abs=1e-8)


def test_band_of_ei_reaches_outer_zeros():
    s = ish.ei(4, 0.03, 0.05, 2)
    b = ish.robust_band(s, 4, 0.03, 0.05)
    assert b.low < s.design["zeros"][0] < s.design["zeros"][-1] < b.high
    assert float(ish.residual_vibration(s, b.low, 0.03)) == pytest.approx(0.05 * (1 + 1e-6))
    bd = ish.robust_band(s, 4, 0.03, 0.05, along="diagonal")
    assert bd.along == "diagonal"
    assert 0 < bd.relative_width < b.relative_width


def test_empty_band_when_nominal_exceeds():
    b = ish.robust_band(ish.zv(2.0), 3.0, 0.0, 0.05)
    assert math.isnan(b.low)
    assert b.width == 0.0


def test_robust_area():
    s = ish.zvd(4, 0.03)
    a = ish.robust_area(s, (0, 8), (0, 0.06), 0.05, n=101)
    surf = ish.sensitivity_surface(s, np.linspace(0, 8, 101), np.linspace(0, 0.06, 101))
    assert a == pytest.approx(np.mean(surf.vibration <= 0.05))
    assert 0.1 < a < 0.2
    assert ish.robust_area(s, (3.99, 4.01), (0.03, 0.03), 0.05, n=5) == 1.0


SURFACE_CASES = {
    # uniform grid (the blocked path) with several blocks of damping columns
    "uniform": (ish.ei(4, 0.03, humps=3), np.linspace(0.0, 9.0, 3000), np.linspace(0, 0.4, 70)),
    "nonuniform": (ish.convolve(ish.zv(3, 0.03), ish.zvd(4.5, 0.03)),
                   np.geomspace(0.5, 9.0, 1500), np.linspace(0, 0.3, 90)),
    "iir": (ish.cheby2_bandstop(4, 40.0, (3.0, 5.0), 100.0), np.linspace(0.1, 9.0, 2500),
            np.linspace(0, 0.2, 61)),
}


@pytest.mark.parametrize("case", SURFACE_CASES)
def test_surface_is_bit_identical_whatever_the_executor(case, cluster):
    shaper, f, z = SURFACE_CASES[case]
    ref = ish.sensitivity_surface(shaper, f, z).vibration
    assert -(-z.size // max(1, sens._BLOCK_POINTS // f.size)) >= 3  # several blocks
    np.testing.assert_allclose(ref, ish.residual_vibration(shaper, f[:, None], z[None, :]),
                               rtol=1e-10, atol=1e-13)
    with cf.ThreadPoolExecutor(3) as threads:  # chunks at once in one process
        for kw in ({"chunk": 1}, {"chunk": 50}, {"chunk": 10**6}, {"workers": 2, "chunk": 7},
                   {"executor": cluster[1]}, {"executor": cluster[1].get_executor(), "chunk": 30},
                   {"executor": threads, "chunk": 1}):
            got = ish.sensitivity_surface(shaper, f, z, **kw).vibration
            assert np.array_equal(got, ref), kw


def test_surface_executor_inputs_are_checked():
    s, f, z = ish.zv(4.0), np.linspace(0, 8, 100), np.linspace(0, 0.1, 5)
    with pytest.raises(ish.ParameterError, match="chunk"):
        ish.sensitivity_surface(s, f, z, chunk=0)
    with pytest.raises(ish.ParameterError, match="workers"):
        ish.sensitivity_surface(s, f, z, workers=0)
    with pytest.raises(ish.ParameterError, match="executor"):
        ish.sensitivity_surface(s, f, z, executor="local")
    with pytest.raises(ish.ParameterError, match="dampings"):
        ish.sensitivity_surface(s, f, [])


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.1, 1), min_size=2, max_size=6), st.floats(0.5, 10),
       st.floats(0, 0.3))
def test_v_bounded_by_one(a, f, z):
    t = np.cumsum(np.full(len(a), 0.05))
    s = ish.Shaper(a, t)
    assert np.all(ish.residual_vibration(s, np.linspace(0, 3 * f, 31), z) <= 1 + 1e-12)


@pytest.mark.parametrize(("call", "match"), [
    (lambda s: ish.residual_vibration(s, -1.0), "frequency must be >= 0"),
    (lambda s: ish.residual_vibration(s, 1.0, 1.0), "damping must be in"),
    (lambda s: ish.residual_vibration(s, np.nan), "finite"),
    (lambda s: ish.residual_vibration(s, 1.0, definition="x"), "definition"),
    (lambda s: ish.robust_band(s, 1.0, vtol=2), "vtol"),
    (lambda s: ish.robust_band(s, 1.0, along="up"), "along"),
    (lambda s: ish.robust_area(s, (2, 1), (0, 0.1)), "frequency_range"),
    (lambda s: ish.robust_area(s, (1, 2), (0, 1.0)), "damping_range"),
])
def test_bad_input(call, match):
    with pytest.raises(ish.ParameterError, match=match):
        call(ish.zv(1.0))


def test_not_a_shaper():
    with pytest.raises(TypeError):
        ish.residual_vibration(object(), 1.0)


def test_plots_return_artists():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = ish.zvd(4, 0.03)
    line = ish.sensitivity_curve(s, np.linspace(0, 8, 50), 0.03).plot(vtol=0.05)
    assert line.get_xdata().size == 50
    art = ish.sensitivity_surface(s, np.linspace(0, 8, 20), np.linspace(0, .1, 5)).plot(
        kind="heatmap")
    assert art is not None
    plt.close("all")


def test_frequency_and_damping_that_do_not_broadcast():
    with pytest.raises(ish.ParameterError, match="must broadcast together"):
        ish.residual_vibration(ish.zvd(4.0), [1.0, 2.0, 3.0], [0.0, 0.1])


def test_zero_dc_gain_digital_shaper_is_refused():
    d = ish.DigitalShaper([0, 1], [1.0, -1.0], 100.0)
    with pytest.raises(ish.ParameterError, match="DC gain 0"):
        ish.residual_vibration(d, 4.0)
    with pytest.raises(ish.ParameterError, match="DC gain 0"):
        ish.sensitivity_surface(d, np.linspace(0, 5, 11), [0.0, 0.1])


def test_empty_sensitivity_curve_is_refused():
    with pytest.raises(ish.ParameterError, match="frequencies must hold at least one"):
        ish.sensitivity_curve(ish.zv(4.0), [])


def test_grid_size_limits():
    s = ish.zv(4.0)
    with pytest.raises(ish.ParameterError, match=r"n must be in 2\.\.7071"):
        ish.robust_area(s, (1, 5), (0, 0.1), n=100_000)
    with pytest.raises(ish.ParameterError, match="at most 5e"):
        ish.sensitivity_surface(s, np.zeros(10**5), np.zeros(10**3))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"max_scale": 1e300}, r"max_scale must be in \(0, 1000\]"),
    ({"rtol": -2.0}, r"rtol must be in \[0, 1\)"),
    ({"rtol": 1.0}, r"rtol must be in \[0, 1\)"),
])
def test_robust_band_search_limits(kwargs, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.robust_band(ish.zvd(4.0), 4.0, **kwargs)
