import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

import inputshaping as ish
from inputshaping import iir, schema
from inputshaping.systems import SecondOrder, residual_amplitude

PRINTED_B = [0.7, -2.8, 4.1, -2.8, 0.7]
PRINTED_A = [1.0, -3.3, 4.0, -2.3, 0.5]


def _sorted(x):
    x = np.asarray(x, dtype=complex)
    return x[np.lexsort((np.round(x.imag, 9), np.round(x.real, 9)))]


@pytest.fixture(scope="module")
def eq14():
    return ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)


# --- the paper's recipe equals scipy -----------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8])
@pytest.mark.parametrize("a_db", [10.0, 20.0, 45.0])
def test_prototype_matches_scipy(n, a_db):
    z, p, k = iir.cheby2_prototype(n, a_db)
    zs, ps, ks = signal.cheb2ap(n, a_db)
    np.testing.assert_allclose(_sorted(z), _sorted(zs), rtol=0, atol=1e-12)
    np.testing.assert_allclose(_sorted(p), _sorted(ps), rtol=0, atol=1e-12)
    assert k == pytest.approx(ks, rel=1e-12)


CASES = [(order, a_db, band, fs)
         for order in (2, 4, 6, 8, 10, 12)
         for a_db, band, fs in ((20.0, (0.38, 4.2), 100.0), (40.0, (3.0, 5.0), 50.0),
                                (15.0, (10.0, 200.0), 1000.0), (30.0, (0.2, 0.3), 20.0))]


@pytest.mark.parametrize(("order", "a_db", "band", "fs"), CASES)
def test_cheby2_bandstop_equals_scipy(order, a_db, band, fs):
    ours = ish.cheby2_bandstop(order, a_db, band, fs)
    ref = signal.cheby2(order // 2, a_db, band, "bandstop", fs=fs, output="sos")
    np.testing.assert_allclose(ours.sos, ref, rtol=0, atol=1e-12)
    f = np.linspace(0, fs / 2, 257)
    _, h_ref = signal.sosfreqz(ref, worN=f, fs=fs)
    np.testing.assert_allclose(ours.frequency_response(f).response, h_ref, rtol=0, atol=1e-12)
    if order <= 6:
        b, a = signal.cheby2(order // 2, a_db, band, "bandstop", fs=fs)
        ob, oa = ours.ba()
        np.testing.assert_allclose(ob, b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(oa, a, rtol=0, atol=1e-12)


def test_stop_band_meets_attenuation(eq14):
    f = np.linspace(0.38, 4.2, 2001)
    assert np.max(eq14.frequency_response(f).magnitude) <= 10 ** (-20 / 20) * (1 + 1e-9)
    # outside the band the attenuation is less: the edges are exactly where it reaches 20 dB
    assert eq14.frequency_response([0.37, 4.3]).magnitude.min() > 0.1


def test_prewarped_design_does_not_depend_on_k():
    a = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0, bilinear_k=1.0)
    b = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0)
    np.testing.assert_allclose(a.sos, b.sos, rtol=0, atol=1e-12)


def test_unwarped_design_is_analog_design_then_bilinear():
    fs = 100.0
    ours = ish.cheby2_bandstop(6, 25.0, (0.5, 8.0), fs, prewarp=False)
    z, p, k = signal.cheby2(3, 25.0, [2 * math.pi * 0.5, 2 * math.pi * 8.0], "bandstop",
                            analog=True, output="zpk")
    ref = signal.zpk2sos(*signal.bilinear_zpk(z, p, k, fs))
    np.testing.assert_allclose(ours.sos, ref, rtol=0, atol=1e-12)
    # without prewarping the digital stop band edges move down: 8 Hz is no longer at -25 dB
    assert ours.frequency_response([8.0]).db[0] > -25.0 + 0.1


# --- the SosShaper object ----------------------------------------------------------------
def test_from_ba_round_trip_and_structure():
    b, a = signal.cheby1(3, 1.0, [2.0, 6.0], "bandstop", fs=40.0)
    s = ish.SosShaper.from_ba(b, a, 40.0, name="c1")
    ob, oa = s.ba()
    np.testing.assert_allclose(ob, b, atol=1e-12)
    np.testing.assert_allclose(oa, a, atol=1e-12)
    _z, p, _k = s.zpk()
    np.testing.assert_allclose(_sorted(p), _sorted(np.roots(a)), atol=1e-9)
    np.testing.assert_allclose(_sorted(s.poles), _sorted(np.roots(a)),
                               atol=1e-9)
    assert s.dc_gain == pytest.approx(np.sum(b) / np.sum(a), rel=1e-10)
    assert s.is_stable
    # a writable copy per read (scipy's compiled loops need one); the stored one is frozen
    assert s.sos.flags.writeable is True
    assert s.__dict__["_sos"].flags.writeable is False


def test_sections_are_normalized():
    s = ish.SosShaper([[2.0, 0.0, 0.0, 2.0, -1.0, 0.0]], 10.0)
    np.testing.assert_array_equal(s.sos, [[1.0, 0.0, 0.0, 1.0, -0.5, 0.0]])


def test_group_delay_matches_scipy(eq14):
    sos = signal.butter(4, 3.0, fs=50.0, output="sos")
    s = ish.SosShaper(sos, 50.0)
    f = np.linspace(0.1, 20.0, 50)
    _, gd = signal.group_delay(signal.sos2tf(sos), w=f, fs=50.0)
    np.testing.assert_allclose(s.group_delay(f), gd / 50.0, rtol=1e-7, atol=1e-9)
    # the Chebyshev II has zeros on the unit circle and poles near z = 1 (scipy's polynomial
    # form loses digits there): check against the phase slope of the sections
    f = np.array([0.05, 0.2, 2.0, 10.0, 30.0])
    d = 1e-5
    _, h = signal.sosfreqz(np.array(eq14.sos), worN=np.concatenate([f - d, f + d]), fs=100.0)
    slope = -np.angle(h[f.size:] / h[:f.size]) / (2 * math.pi * 2 * d)
    np.testing.assert_allclose(eq14.group_delay(f), slope, rtol=1e-7)


def test_transfer_is_dc_normalized(eq14):
    assert abs(eq14.transfer(np.zeros(3)) - 1.0).max() < 1e-12
    p = np.array([-0.1 + 3.0j, 2j * math.pi * 0.5573])
    # H(z) from the transfer-function coefficients, z^-1 = exp(-p / fs)
    b, a = eq14.ba()
    zi = np.exp(-p / 100.0)
    h = np.polyval(b[::-1], zi) / np.polyval(a[::-1], zi)
    np.testing.assert_allclose(eq14.transfer(p), h / eq14.dc_gain)


SYSTEMS = [(0.5573, 0.0), (0.8, 0.01), (2.0, 0.02), (0.3, 0.005), (6.0, 0.0), (1.3, 0.05)]


@pytest.mark.parametrize(("frequency", "damping"), SYSTEMS)
def test_residual_vibration_equals_simulation(eq14, frequency, damping):
    fs = eq14.fs
    mode = SecondOrder(frequency, damping)
    shaped = eq14.shape(np.ones(1), settle_tolerance=1e-11)
    # measure once the filter's own transient is far below the mode's residual
    start = (shaped.size + 200) / fs
    n = shaped.size + 1200
    command = np.concatenate([shaped, np.full(n - shaped.size, shaped[-1])])
    r_shaped = residual_amplitude(mode.simulate(command, fs), fs, start, mode,
                                  final=eq14.dc_gain)
    r_plain = residual_amplitude(mode.simulate(np.ones(n), fs), fs, start, mode)
    v = float(ish.residual_vibration(eq14, frequency, damping))
    assert r_shaped / r_plain / eq14.dc_gain == pytest.approx(v, rel=1e-4)


def test_residual_vibration_of_other_families_equals_simulation():
    fs = 200.0
    for family in ("butter", "ellip", "notch"):
        order = 2 if family == "notch" else 4
        f = ish.iir_bandstop(order, (1.0, 3.0), fs, family=family)
        mode = SecondOrder(1.7, 0.01)
        shaped = f.shape(np.ones(1), settle_tolerance=1e-11)
        start = (shaped.size + 100) / fs
        n = shaped.size + 2000
        command = np.concatenate([shaped, np.full(n - shaped.size, shaped[-1])])
        r = residual_amplitude(mode.simulate(command, fs), fs, start, mode, final=f.dc_gain)
        r0 = residual_amplitude(mode.simulate(np.ones(n), fs), fs, start, mode)
        v = float(ish.residual_vibration(f, 1.7, 0.01))
        assert r / r0 / f.dc_gain == pytest.approx(v, rel=1e-4), family


def test_sensitivity_tools_accept_iir(eq14):
    curve = ish.sensitivity_curve(eq14, np.linspace(0.0, 10.0, 101))
    assert curve.nominal[0] == pytest.approx(math.sqrt(0.38 * 4.2))
    surf = ish.sensitivity_surface(eq14, np.linspace(0.1, 5, 20), np.linspace(0, 0.2, 5))
    assert surf.vibration.shape == (20, 5)
    band = ish.robust_band(eq14, 1.0, 0.0, vtol=0.105)
    assert band.low <= 0.38
    assert band.high >= 4.2


def test_shape_settles_and_delivers_the_whole_move(eq14):
    x = np.concatenate([np.linspace(0, 1, 50), np.ones(10)])
    y = eq14.shape(x, settle_tolerance=1e-6)
    assert y.size > x.size
    assert abs(y[-1] - eq14.dc_gain) <= 1e-6
    ref = signal.sosfilt(np.array(eq14.sos), np.concatenate([x, np.ones(y.size - x.size + 500)]))
    np.testing.assert_allclose(y, ref[:y.size], atol=1e-14)
    # it ends with the first settled sample: the one before is still outside the tolerance
    assert abs(ref[y.size - 2] - eq14.dc_gain) > 1e-6
    assert np.all(np.abs(ref[y.size - 1:] - eq14.dc_gain) <= 1e-6)


def test_shape_with_tail_and_zero_command(eq14):
    assert eq14.shape(np.ones(3), tail=7).size == 10
    np.testing.assert_array_equal(eq14.shape(np.zeros(4)), np.zeros(4))


def test_unstable_filter_is_never_simulated_silently():
    printed = ish.SosShaper.from_ba(PRINTED_B, PRINTED_A, 100.0, name="printed")
    assert not printed.is_stable
    assert printed.max_pole_radius == pytest.approx(1.52517, abs=1e-5)
    with pytest.raises(ish.UnstableFilterError, match="unstable"):
        printed.shape(np.ones(10))
    with pytest.raises(ish.ParameterError, match="tail"):
        printed.shape(np.ones(10), allow_unstable=True)
    with pytest.warns(ish.UnstableFilterWarning, match="pole radius"):
        y = printed.shape(np.ones(10), allow_unstable=True, tail=200)
    assert abs(y[-1]) > 1e30
    with pytest.warns(ish.UnstableFilterWarning):
        ish.residual_vibration(printed, 0.5573)
    with pytest.raises(ish.UnstableFilterError):
        ish.step_costs(printed)


# --- quantization ------------------------------------------------------------------------
def test_quantize_reports_instability_of_one_decimal(eq14):
    q = ish.quantize(eq14, decimals=1)
    assert q.form == "ba"
    assert q.step == pytest.approx(0.1)
    assert not q.stable
    assert q.max_pole_radius >= 1.0 - 1e-9
    assert "UNSTABLE" in q.summary()
    _b, a = q.shaper.ba()
    np.testing.assert_allclose(a, np.round(eq14.ba()[1], 1), atol=1e-9)
    assert q.max_coefficient_error <= 0.05 + 1e-12


def test_quantize_fine_rounding_keeps_the_filter(eq14):
    q = ish.quantize(eq14, decimals=12)
    assert q.stable
    assert abs(q.dc_gain_error) < 1e-6
    np.testing.assert_allclose(q.attenuation_db, q.original_attenuation_db, atol=1e-3)
    np.testing.assert_allclose(q.frequencies, [math.sqrt(0.38 * 4.2), 0.38, 4.2])
    assert q.original_attenuation_db[1] == pytest.approx(20.0, abs=1e-9)
    qs = ish.quantize(eq14, bits=30, form="sos", frequencies=[0.5573])
    assert qs.stable
    assert abs(qs.dc_gain_error) < 1e-5
    np.testing.assert_allclose(qs.shaper.sos * 2**30, np.round(qs.shaper.sos * 2**30))


def test_sections_need_fewer_digits_than_ba(eq14):
    # the cascade is far less sensitive to rounding than the expanded polynomial
    def first_stable(form):
        return next(d for d in range(1, 16) if ish.quantize(eq14, decimals=d, form=form).stable
                    and all(ish.quantize(eq14, decimals=e, form=form).stable
                            for e in range(d, 16)))
    assert first_stable("sos") < first_stable("ba")


def test_quantize_bad_input(eq14):
    with pytest.raises(ish.ParameterError, match="exactly one"):
        ish.quantize(eq14)
    with pytest.raises(ish.ParameterError, match="exactly one"):
        ish.quantize(eq14, decimals=2, bits=8)
    with pytest.raises(ish.ParameterError, match="bits"):
        ish.quantize(eq14, bits=0)
    with pytest.raises(ish.ParameterError, match="form"):
        ish.quantize(eq14, decimals=2, form="zpk")


# --- other families, range design --------------------------------------------------------
@pytest.mark.parametrize("family", ["cheby2", "butter", "cheby1", "ellip"])
def test_iir_bandstop_families_match_scipy(family):
    s = ish.iir_bandstop(6, (2.0, 5.0), 60.0, family=family, attenuation_db=30.0,
                         ripple_db=0.5)
    design = getattr(signal, family)
    args = {"cheby2": (3, 30.0), "butter": (3,), "cheby1": (3, 0.5),
            "ellip": (3, 0.5, 30.0)}[family]
    ref = design(*args, [2.0, 5.0], "bandstop", fs=60.0, output="sos")
    np.testing.assert_allclose(s.sos, ref, atol=1e-12)
    assert s.design["family"] == family
    assert s.is_stable


def test_notch():
    s = ish.iir_bandstop(2, (1.0, 4.0), 50.0, family="notch")
    assert s.frequency_response([2.0]).magnitude[0] < 1e-12
    assert s.dc_gain == pytest.approx(1.0)


def test_iir_for_range_meets_tolerance_and_beats_the_naive_design():
    rng, vtol, fs = (0.498, 0.788), 0.05, 100.0
    s = ish.iir_for_range(rng, vtol, fs)
    f = np.linspace(*rng, 5001)
    assert np.max(ish.residual_vibration(s, f)) <= vtol * (1 + 1e-6)
    naive = ish.cheby2_bandstop(2, -20 * math.log10(vtol), rng, fs)
    assert np.max(ish.residual_vibration(naive, f)) <= vtol * (1 + 1e-6)
    assert s.design["settling_1pct"] <= ish.step_costs(naive).settling_1pct + 1e-12
    assert s.design["settling_1pct"] == pytest.approx(ish.step_costs(s).settling_1pct)


def test_iir_for_range_damped():
    s = ish.iir_for_range((1.0, 2.0), 0.05, 100.0, damping=0.1, max_order=4)
    f = np.linspace(1.0, 2.0, 3001)
    assert np.max(ish.residual_vibration(s, f, 0.1)) <= 0.05 * (1 + 1e-6)


@pytest.mark.parametrize(("family", "a_db", "z"), [
    ("cheby2", 30.0, 0.1), ("cheby2", 80.0, 0.0), ("butter", 0.0, 0.2)])
@pytest.mark.parametrize("order", [2, 6, 12])
def test_iir_for_range_reads_v_from_the_roots_as_the_sections_give_it(family, a_db, z, order):
    # the damped search bisects on V from the design's roots (no sections): it must be the V
    # that residual_vibration gives for the sections built from the same edges
    from inputshaping.iir.for_range import _zpk, _zpk_worst
    from inputshaping.sensitivity import poles

    fs, band = 100.0, (0.9, 2.3)
    f = np.geomspace(0.8, 2.5, 701)
    s = ish.iir_bandstop(order, band, fs, family=family, attenuation_db=max(a_db, 1.0))
    zeros, ps = _zpk(family, order, max(a_db, 1.0), band, fs)
    at = np.exp(poles(2 * math.pi * f, np.full(f.shape, z)) / fs)
    want = np.max(ish.residual_vibration(s, f, z))
    assert _zpk_worst(zeros, ps, at) == pytest.approx(want, rel=1e-9)


# --- bad input ---------------------------------------------------------------------------
@pytest.mark.parametrize(("kwargs", "name"), [
    ({"band": (4.2, 0.38)}, r"band\[0\]"),
    ({"band": (0.38, 50.0)}, r"band\[1\]"),
    ({"band": (0.38, 60.0)}, r"band\[1\]"),
    ({"band": (0.0, 4.2)}, r"band\[0\]"),
    ({"band": (1.0, 1.0)}, r"band\[0\]"),
    ({"order": 3}, "order"),
    ({"order": 0}, "order"),
    ({"attenuation_db": 0.0}, "attenuation_db"),
    ({"attenuation_db": -3.0}, "attenuation_db"),
    ({"fs": 0.0}, "fs"),
])
def test_cheby2_bad_input(kwargs, name):
    args = {"order": 4, "attenuation_db": 20.0, "band": (0.38, 4.2), "fs": 100.0, **kwargs}
    with pytest.raises(ish.ParameterError, match=name):
        ish.cheby2_bandstop(**args)


def test_bad_sos_and_family():
    with pytest.raises(ish.ParameterError, match="shape"):
        ish.SosShaper(np.ones((2, 5)), 10.0)
    with pytest.raises(ish.ParameterError, match="a0"):
        ish.SosShaper([[1, 0, 0, 0, 0, 0]], 10.0)
    with pytest.raises(ish.ParameterError, match="family"):
        ish.iir_bandstop(4, (1.0, 2.0), 10.0, family="bessel")
    with pytest.raises(ish.ParameterError, match="order"):
        ish.iir_bandstop(4, (1.0, 2.0), 10.0, family="notch")
    with pytest.raises(ish.ParameterError, match=r"a\[0\]"):
        ish.SosShaper.from_ba([1, 2], [0, 1], 10.0)


# --- schema and command line -------------------------------------------------------------
def test_schema_round_trip(eq14, tmp_path):
    back = schema.from_dict(json.loads(schema.to_json(eq14)))
    np.testing.assert_array_equal(back.sos, eq14.sos)
    assert back.fs == eq14.fs
    assert back.design["band"] == [0.38, 4.2]


def test_eq14_search_pieces():
    from inputshaping.reproduce import noh1999_filter as m

    assert m._matches(98.5, True, "cheby2")
    assert m._matches(98.0, False, "cheby2")
    assert not m._matches(100.0, True, "cheby2")
    np.testing.assert_allclose(np.round(m.coefficients(98.9, True), 1), m.PRINTED)
    for fs, prewarp in itertools.product((9.0, 98.5, 100.0, 1000.0), (True, False)):
        # the search's polynomials from the roots are the design's, to the last few places
        want = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs, prewarp=prewarp).ba()
        np.testing.assert_allclose(np.concatenate(m._design(fs, prewarp)),
                                   np.concatenate(want), rtol=0, atol=1e-13)
    printed = m.analyse_printed()
    assert not printed["stable"]
    assert printed["dc_gain"] == pytest.approx(1.0)
    assert np.all(printed["attenuation_db_at_pendulum"] < 1.0)
    assert m.pendulum_frequency(0.8) * 2 * math.pi == pytest.approx(3.5018, abs=1e-4)


# --- against a 50-digit evaluation of the same recipe ------------------------------------
def _mp_bandstop(order, a_db, band, fs):
    """Eq. (10)-(13) in 50-digit arithmetic: (b, a) in powers of z^-1."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 50
    n = order // 2
    eps = 1 / mp.sqrt(mp.mpf(10) ** (mp.mpf(a_db) / 10) - 1)
    mu = mp.asinh(1 / eps) / n
    poles, zeros = [], []
    for k in range(1, n + 1):
        t = (2 * k - 1) * mp.pi / (2 * n)
        poles.append(1 / (-mp.sinh(mu) * mp.sin(t) + 1j * mp.cosh(mu) * mp.cos(t)))
        if 2 * k - 1 != n:
            zeros.append(1j / mp.cos(t))
    kk = 2 * mp.mpf(fs)
    w1, w2 = (kk * mp.tan(mp.pi * mp.mpf(f) / fs) for f in band)
    w0, dw = mp.sqrt(w1 * w2), w2 - w1

    def bs(r):
        h = dw / 2 / r
        d = mp.sqrt(h * h - w0 * w0)
        return [h + d, h - d]

    extra = n - len(zeros)
    zb = [r for z in zeros for r in bs(z)] + [1j * w0] * extra + [-1j * w0] * extra
    pb = [r for p in poles for r in bs(p)]
    gain = mp.re(mp.fprod([kk - z for z in zb]) / mp.fprod([kk - p for p in pb]))

    def poly(roots):
        c = [mp.mpc(1)]
        for x in roots:
            c = [u - x * v for u, v in zip([*c, 0], [0, *c], strict=True)]
        return c

    b = [gain * c for c in poly([(kk + z) / (kk - z) for z in zb])]
    a = poly([(kk + p) / (kk - p) for p in pb])
    return (np.array([float(mp.re(c)) for c in b]), np.array([float(mp.re(c)) for c in a]))


@settings(max_examples=40, deadline=None)
@given(order=st.sampled_from([2, 4, 6]), a_db=st.floats(3.0, 80.0),
       lo=st.floats(0.002, 0.45), width=st.floats(0.01, 0.99), fs=st.floats(1.0, 5000.0))
def test_cheby2_bandstop_is_accurate(order, a_db, lo, width, fs):
    hi = lo + width * (0.4995 - lo)
    b, a = _mp_bandstop(order, a_db, (lo * fs, hi * fs), fs)
    ob, oa = ish.cheby2_bandstop(order, a_db, (lo * fs, hi * fs), fs).ba()
    np.testing.assert_allclose(ob, b, rtol=0, atol=1e-13)
    np.testing.assert_allclose(oa, a, rtol=0, atol=1e-13)


def test_high_attenuation_near_nyquist_keeps_full_precision():
    # scipy 1.17 loses ~4e-11 here (cancellation in the band-stop roots); the recipe does not
    band, fs = (0.1389420126 * 5312.533, 0.4978076664 * 5312.533), 5312.533
    b, a = _mp_bandstop(2, 72.37, band, fs)
    ob, oa = ish.cheby2_bandstop(2, 72.37, band, fs).ba()
    np.testing.assert_allclose(np.r_[ob, oa], np.r_[b, a], rtol=0, atol=1e-14)


def test_plots_work_for_iir(eq14, tmp_path):
    from inputshaping import plot

    curve = ish.sensitivity_curve(eq14, np.linspace(0.0, 10.0, 201))
    plot.save_figure(lambda ax: curve.plot(ax=ax, vtol=0.1), tmp_path / "curve.png")
    frf = eq14.frequency_response(np.geomspace(0.01, 50.0, 300))
    plot.save_figure(lambda ax: frf.plot(ax=ax, band=(0.38, 4.2), marks={"0.8 m": 0.5573}),
                     tmp_path / "frf.png")
    assert (tmp_path / "curve.png").stat().st_size > 1000
    assert (tmp_path / "frf.png").stat().st_size > 1000
    assert np.all(np.isfinite(frf.phase))


def test_iir_for_range_bad_input():
    with pytest.raises(ish.ParameterError, match=r"frequency_range\[0\]"):
        ish.iir_for_range((2.0, 1.0), 0.05, 100.0)
    with pytest.raises(ish.ParameterError, match="vtol"):
        ish.iir_for_range((1.0, 2.0), 1.5, 100.0)
    with pytest.raises(ish.ParameterError, match="family"):
        ish.iir_for_range((1.0, 2.0), 0.05, 100.0, family="ellip")
    with pytest.raises(ish.ParameterError, match="max_order"):
        ish.iir_for_range((1.0, 2.0), 0.05, 100.0, max_order=5)


@pytest.mark.parametrize(("call", "match"), [
    (lambda: ish.cheby2_bandstop(400, 20.0, (3.0, 5.0), 100.0),
     r"order must be even, in 2\.\.200"),
    (lambda: ish.cheby2_bandstop(10**6, 20.0, (3.0, 5.0), 100.0),
     r"order must be even, in 2\.\.200"),
    (lambda: ish.cheby2_bandstop(4, 1e300, (3.0, 5.0), 100.0),
     r"attenuation_db must be in \[0.001, 300\] dB"),
    (lambda: ish.cheby2_bandstop(4, 1e-310, (3.0, 5.0), 100.0),
     r"attenuation_db must be in \[0.001, 300\] dB"),
    (lambda: ish.iir_bandstop(4, (3.0, 5.0), 100.0, family="ellip", ripple_db=1e300),
     r"ripple_db must be in \[0.001, 300\] dB"),
    (lambda: ish.cheby2_bandstop(4, 20.0, (3.0, 5.0), 1e12), r"band\[0\] must be >= fs \* 1e-06"),
    (lambda: ish.iir_for_range((3.0, 5.0), 0.05, 100.0, max_order=200),
     r"max_order must be even, in 2\.\.60"),
])
def test_iir_design_limits(call, match):
    with pytest.raises(ish.ParameterError, match=match):
        call()


def test_high_order_band_stop_keeps_unit_dc_gain():
    f = ish.cheby2_bandstop(200, 20.0, (3.0, 5.0), 100.0)
    assert f.is_stable
    assert f.dc_gain == pytest.approx(1.0, abs=1e-9)
