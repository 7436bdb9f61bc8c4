import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import inputshaping as ish

amps = st.lists(st.floats(0.01, 10), min_size=1, max_size=8)


def test_normalized_sorted_merged():
    s = ish.Shaper([2, 1, 1], [0.3, 0.1, 0.1], name="x")
    np.testing.assert_allclose(s.times, [0.0, 0.2])
    np.testing.assert_allclose(s.amplitudes, [0.5, 0.5])
    assert s.n_impulses == 2
    assert s.duration == pytest.approx(0.2)
    with pytest.raises(ValueError, match="read-only"):
        s.amplitudes[0] = 1
    with pytest.raises(TypeError):
        s.design["a"] = 1


@pytest.mark.parametrize(("a", "t", "match"), [
    ([], [], "at least one"),
    ([1, 2], [0], "same length"),
    ([-1, 2], [0, 1], "amplitudes must be >= 0"),
    ([1, 2], [0, -1], "times must be >= 0"),
    ([0, 0], [0, 1], "not all be zero"),
    ([1, np.nan], [0, 1], "finite"),
    ([1, 1], [0, np.inf], "finite"),
])
def test_invalid(a, t, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.Shaper(a, t)


@given(amps, st.data())
def test_sum_is_one_and_times_from_zero(a, data):
    t = data.draw(st.lists(st.floats(0, 5), min_size=len(a), max_size=len(a)))
    s = ish.Shaper(a, t)
    assert s.amplitudes.sum() == pytest.approx(1.0, abs=1e-12)
    assert s.times[0] == 0.0
    assert np.all(np.diff(s.times) > 0)


@settings(deadline=None)  # a property, not a timing: 8 developers share the 2 cores
@given(st.floats(0.5, 20), st.floats(0, 0.5), st.floats(0.5, 20), st.floats(0, 0.5))
def test_convolution_is_product_of_sensitivities(f1, z1, f2, z2):
    a, b = ish.zv(f1, z1), ish.zvd(f2, z2)
    c = a @ b
    f = np.linspace(0, 30, 57)
    z = np.linspace(0, 0.6, 13)[:, None]
    np.testing.assert_allclose(
        ish.residual_vibration(c, f, z),
        ish.residual_vibration(a, f, z) * ish.residual_vibration(b, f, z), atol=1e-12)
    assert c.n_impulses <= 6
    assert c.name == "ZV*ZVD"


def test_convolve_errors():
    with pytest.raises(ish.ParameterError):
        ish.convolve()
    with pytest.raises(TypeError):
        ish.convolve(ish.zv(1), [1, 2])


@pytest.mark.parametrize("method", ["split", "round"])
def test_discretize_keeps_gain(method):
    s = ish.ei(3.3, 0.05)
    d = ish.discretize(s, 1000.0, method)
    assert d.dc_gain == pytest.approx(1.0, abs=1e-14)
    assert np.all(np.diff(d.delays) > 0)
    assert d.max_delay == int(np.ceil(s.duration * 1000)) or method == "round"


def test_split_keeps_mean_time_and_converges_quadratically():
    s = ish.ei(4.0, 0.03, humps=2)
    errs = []
    for fs in (800.0, 1600.0):
        d = ish.discretize(s, fs)
        assert np.dot(d.gains, d.times) == pytest.approx(np.dot(s.amplitudes, s.times))
        f = np.linspace(1, 8, 50)
        errs.append(np.max(np.abs(ish.residual_vibration(d, f, 0.03, definition="ratio")
                                  - ish.residual_vibration(s, f, 0.03, definition="ratio"))))
    # O(1/fs^2) for |H(p)|; eq. (1) also moves with the last tap, which is O(1/fs)
    assert errs[1] < errs[0] / 3


def test_on_grid_impulses_stay_single_taps():
    d = ish.discretize(ish.zv(5.0), 1000.0)  # 0.1 s is on the grid
    np.testing.assert_array_equal(d.delays, [0, 100])


def test_shape_delivers_whole_move():
    fs = 1000.0
    s = ish.zvd(2.0, 0.1)
    step = np.ones(50)
    y = s.shape(step, fs)
    assert y.size == 50 + ish.discretize(s, fs).max_delay
    assert y[-1] == pytest.approx(1.0)
    v = np.concatenate([np.ones(300), np.zeros(10)])
    assert s.shape(v, fs).sum() == pytest.approx(v.sum())


def test_digital_shaper_validation():
    with pytest.raises(ish.ParameterError, match="strictly increasing"):
        ish.DigitalShaper([0, 0], [0.5, 0.5], 100)
    with pytest.raises(ish.ParameterError, match="integers"):
        ish.DigitalShaper([0, 1.5], [0.5, 0.5], 100)
    with pytest.raises(ish.ParameterError, match="fs must be > 0"):
        ish.DigitalShaper([0, 1], [0.5, 0.5], 0)
    # a rate so small the last tap's time overflows is refused, not computed as inf
    with pytest.raises(ish.ParameterError, match=r"fs must be >= .* finite time"):
        ish.DigitalShaper([0, 5], [0.5, 0.5], 1e-308)
    assert ish.DigitalShaper([0, 5], [0.5, 0.5], 1e-300).duration == pytest.approx(5e300)
    with pytest.raises(ish.ParameterError, match="fs"):
        ish.discretize(ish.zv(1), -5)
    with pytest.raises(ish.ParameterError, match="method"):
        ish.discretize(ish.zv(1), 100, "nearest")


def test_convolve_many_factors_merges_coincident_impulses():
    s = ish.convolve(*[ish.zvd(4.0)] * 30)
    assert s.n_impulses == 61
    np.testing.assert_allclose(s.amplitudes.sum(), 1.0)
    np.testing.assert_allclose(s.duration, 30 * ish.zvd(4.0).duration)


def test_convolve_refuses_too_many_impulses():
    factors = [ish.zv(f) for f in np.linspace(1.0, 2.0, 20)]
    with pytest.raises(ish.ParameterError, match="at most 100000"):
        ish.convolve(*factors)


@pytest.mark.parametrize("fs", [1e300, 1e12])
def test_discretize_refuses_too_long_a_delay(fs):
    with pytest.raises(ish.ParameterError, match=r"fs \* duration must be < 2\*\*31"):
        ish.discretize(ish.zvd(4.0), fs)
    with pytest.raises(ish.ParameterError, match=r"fs \* duration"):
        ish.Shaper([1, 1], [0, 1e300]).shape(np.ones(3), 100.0)


@pytest.mark.parametrize("delay", [1e12, 1e300, -1e300])
def test_digital_shaper_refuses_huge_delays(delay):
    with pytest.raises(ish.ParameterError, match=r"delays must be in 0\.\.2147483646"):
        ish.DigitalShaper([0, delay], [0.5, 0.5], 100.0)


@pytest.mark.parametrize(("amplitudes", "times", "match"), [
    ([1e308, 1e308], [0, 1], "finite sum"),
    ([1.7e308] * 3, [0, 1, 2], "finite sum"),
    ([np.inf, 1], [0, 1], "finite numbers"),
    ([1, 1], [0, np.nan], "finite numbers"),
    ([0, 0], [0, 1], "not all be zero"),
])
def test_non_finite_or_non_summable_shapers_are_refused(amplitudes, times, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.Shaper(amplitudes, times)


def test_tiny_but_summable_amplitudes_are_normalized():
    s = ish.Shaper([5e-324, 5e-324], [0, 1])
    assert s.amplitudes.tolist() == [0.5, 0.5]


@pytest.mark.parametrize(("amplitudes", "times"), [
    ([4.78e114, 1.18e-209], [0, 1]),  # the issue's: the second amplitude underflows to 0
    ([1e300, 1e-30, 1e-30], [0, 1, 2]),
    ([1e-30, 1e300], [0, 1]),
])
def test_amplitudes_that_underflow_when_normalized_are_dropped_never_nan(amplitudes, times):
    s = ish.Shaper(amplitudes, times)
    assert np.all(np.isfinite(s.times))
    assert np.all(np.isfinite(s.amplitudes))
    assert np.all(s.amplitudes > 0)
    assert s.amplitudes.sum() == pytest.approx(1.0)
    assert s.n_impulses == 1  # every other impulse is below 1e-300 of the total


@pytest.mark.parametrize(("fs", "method"), [(1e-300, "split"), (1e-9, "split"), (1.0, "round")])
def test_a_rate_that_puts_every_impulse_on_one_sample_is_refused(fs, method):
    with pytest.raises(ish.ParameterError, match=r"fs = .* puts every impulse on one sample"):
        ish.discretize(ish.zvd(4.0), fs, method)
    assert ish.discretize(ish.zvd(4.0), 8.0).n_impulses > 1  # coarse but still shaping
