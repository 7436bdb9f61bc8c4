"""The calls a scipy or python-control user makes with our filters work as they expect."""

import control
import numpy as np
import pytest
from scipy import signal

import inputshaping as ish


@pytest.fixture(scope="module")
def cheb():
    return ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0)


@pytest.fixture(scope="module")
def command():
    return ish.trapezoidal_velocity(1.2, 0.4, 0.5, 100.0)


def test_sosfilt_takes_the_sections_as_they_are(cheb, command):
    y = signal.sosfilt(cheb.sos, command)
    np.testing.assert_allclose(y, cheb.shape(command)[:command.size], rtol=0, atol=1e-12)
    zi = signal.sosfilt_zi(cheb.sos)
    y0, _ = signal.sosfilt(cheb.sos, np.ones(10), zi=zi)
    np.testing.assert_allclose(y0, 1.0, atol=1e-9)  # the at-rest state of a unit step


def test_the_sections_are_a_copy_and_the_shaper_stays_immutable(cheb):
    before = cheb.sos
    assert before.flags.writeable
    stored = cheb.__dict__["_sos"]
    assert not stored.flags.writeable
    copy = cheb.sos
    copy[0, 0] = 123.0
    np.testing.assert_array_equal(cheb.sos, before)
    assert cheb.sos is not cheb.sos
    with pytest.raises(AttributeError):
        cheb.sos = copy


def test_sosfreqz_matches_our_frequency_response(cheb):
    f = np.geomspace(0.05, 40.0, 200)
    w, h = signal.sosfreqz(cheb.sos, worN=f, fs=cheb.fs)
    np.testing.assert_allclose(w, f)
    np.testing.assert_allclose(np.abs(h), cheb.frequency_response(f).magnitude, rtol=1e-9)


def test_lfilter_with_ba(cheb, command):
    b, a = cheb.ba()
    y = signal.lfilter(b, a, command)
    # the expanded polynomial of a filter with poles near z = 1 loses digits (see eq. 14)
    np.testing.assert_allclose(y, signal.sosfilt(cheb.sos, command), atol=1e-6)


def test_python_control_transfer_function_from_ba(cheb):
    b, a = cheb.ba()
    g = control.tf(b, a, 1 / cheb.fs)
    assert g.dt == pytest.approx(0.01)
    assert complex(g(1.0)).real == pytest.approx(cheb.dc_gain, rel=1e-6)
    f = np.array([0.2, 0.5573, 3.0])
    z = np.exp(2j * np.pi * f / cheb.fs)
    np.testing.assert_allclose(np.abs(g(z)), cheb.frequency_response(f).magnitude,
                               rtol=1e-5)
    np.testing.assert_allclose(np.sort_complex(control.poles(g)), np.sort_complex(cheb.poles),
                               atol=1e-5)


def test_an_impulse_shaper_as_an_fir_filter():
    s = ish.zvd(2.0, 0.05)
    d = ish.discretize(s, 1000.0)
    x = np.ones(2000)
    h = np.zeros(d.max_delay + 1)
    np.add.at(h, d.delays, d.gains)
    np.testing.assert_allclose(signal.lfilter(h, [1.0], x), d.shape(x)[:x.size], atol=1e-12)
