"""Renamed names keep working with a DeprecationWarning (inputshaping._deprecation)."""

import inspect

import numpy as np
import pytest

import inputshaping as ish
from inputshaping._deprecation import renamed_keywords
from inputshaping.crane.double import double_pendulum_frequencies
from inputshaping.response import time_to_settle


def test_renamed_keyword_warns_and_forwards():
    @renamed_keywords(tol="settle_tolerance")
    def f(x, *, settle_tolerance=0.01):
        return x, settle_tolerance

    assert f(1, settle_tolerance=0.2) == (1, 0.2)
    with pytest.warns(DeprecationWarning, match="'tol' is deprecated, use 'settle_tolerance'"):
        assert f(1, tol=0.3) == (1, 0.3)
    with pytest.raises(TypeError, match="both"):
        f(1, tol=0.3, settle_tolerance=0.2)
    with pytest.raises(TypeError):
        f(1, nonsense=2)
    assert list(inspect.signature(f).parameters) == ["x", "settle_tolerance"]


def test_double_pendulum_cable_length_is_rope_length():
    new = ish.DoublePendulumCrane(rope_length=0.7)
    with pytest.warns(DeprecationWarning, match="cable_length"):
        old = ish.DoublePendulumCrane(cable_length=0.7)
    assert old == new
    with pytest.warns(DeprecationWarning, match="rope_length"):
        assert new.cable_length == 0.7
    assert new.with_rope_length(0.9).rope_length == 0.9
    with pytest.raises(ish.ParameterError, match="rope_length"):
        ish.DoublePendulumCrane(rope_length=-1.0)
    with pytest.warns(DeprecationWarning, match="cable_length"):
        f_old = double_pendulum_frequencies(cable_length=0.8, rigging_length=0.3, mass_ratio=3.0)
    np.testing.assert_array_equal(f_old, double_pendulum_frequencies(0.8, 0.3, 3.0))


def test_settle_tolerance_spellings():
    iir = ish.cheby2_bandstop(4, 20.0, (3.0, 5.0), 100.0)
    step = np.ones(1)
    with pytest.warns(DeprecationWarning, match="settle_tol"):
        old = iir.shape(step, settle_tol=1e-6)
    np.testing.assert_array_equal(old, iir.shape(step, settle_tolerance=1e-6))
    s = ish.zvd(2.0, 0.05)
    with pytest.warns(DeprecationWarning, match="tolerance"):
        assert ish.settling_time(s, tolerance=0.05) == ish.settling_time(s, settle_tolerance=0.05)


def test_designs_candidate_is_named_form():
    from inputshaping import designs

    with pytest.warns(DeprecationWarning, match="NamedForm"):
        assert designs.Candidate is designs.NamedForm
    name, form = designs.robust_candidates()[0]
    assert isinstance(name, str)
    assert form(0.05, 0.05).times[0] == 0.0
    with pytest.raises(AttributeError):
        designs.no_such_name  # noqa: B018


def test_identify_band_is_frequency_range():
    from pathlib import Path

    data = sorted((Path(__file__).parent / "data" / "klipper-voron").glob("resonances_x_*.csv"))[0]
    new = ish.identify(data, frequency_range=(20.0, 120.0), modes=1).modes[0]
    with pytest.warns(DeprecationWarning, match="'band' is deprecated, use 'frequency_range'"):
        old = ish.identify(data, band=(20.0, 120.0), modes=1).modes[0]
    assert old.frequency == new.frequency
    with pytest.raises(ish.ParameterError, match="frequency_range"):
        ish.identify(data, frequency_range=(120.0, 20.0))


def test_time_to_settle_and_settle_window_take_settle_tolerance():
    t, dev = [0.0, 1.0, 2.0, 3.0], [1.0, 0.5, 0.01, 0.0]
    assert time_to_settle(t, dev, settle_tolerance=0.1) == 2.0
    with pytest.warns(DeprecationWarning, match="'tolerance' is deprecated"):
        assert time_to_settle(t, dev, tolerance=0.1) == 2.0
    iir = ish.cheby2_bandstop(4, 20.0, (3.0, 5.0), 100.0)
    with pytest.warns(DeprecationWarning, match="'tolerance' is deprecated"):
        old = iir.settle_window(tolerance=1e-6)
    assert old == iir.settle_window(settle_tolerance=1e-6) == iir.settle_window(1e-6)
    with pytest.raises(ish.ParameterError, match="settle_tolerance"):
        iir.settle_window(2.0)
