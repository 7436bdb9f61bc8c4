"""The shaper protocol: every kind answers shape(command, fs=None) and is told apart by it."""

import numpy as np
import pytest
from scipy import signal

import inputshaping as ish
from inputshaping import protocol

FS = 200.0


@pytest.fixture(scope="module")
def kinds():
    impulse = ish.zvd(4.0, 0.03)
    return {"impulse": impulse, "digital": ish.discretize(impulse, FS),
            "iir": ish.cheby2_bandstop(4, 20.0, (3.0, 5.0), FS)}


def test_each_kind_is_one_protocol_kind(kinds):
    for tag, s in kinds.items():
        assert s.kind == tag
        assert isinstance(s, protocol.ImpulseLike) == (tag != "iir")
        assert isinstance(s, protocol.FilterLike) == (tag == "iir")
        assert protocol.is_filter(s) == (tag == "iir")
        assert protocol.is_impulse(s) == (tag != "iir")
        assert protocol.require_shaper(s, "test") is s


def test_one_shape_signature(kinds):
    x = np.r_[np.zeros(5), np.ones(300)]
    digital = kinds["digital"]
    # the impulse shaper is the digital one at the same rate, and a digital shaper accepts
    # its own rate or none
    assert np.array_equal(kinds["impulse"].shape(x, FS), digital.shape(x))
    assert np.array_equal(digital.shape(x, FS), digital.shape(x))
    # the filter against scipy, the oracle, over the command's own samples
    iir = kinds["iir"]
    y = iir.shape(x, FS)
    assert np.array_equal(y, iir.shape(x))
    assert np.allclose(y[:x.size], signal.sosfilt(np.array(iir.sos), x), rtol=0, atol=1e-12)


@pytest.mark.parametrize("tag", ["digital", "iir"])
def test_a_rate_of_its_own_is_checked(kinds, tag):
    with pytest.raises(ish.ParameterError, match="fs must equal the shaper's rate 200 Hz"):
        kinds[tag].shape(np.ones(10), 100.0)


def test_an_impulse_shaper_needs_fs(kinds):
    with pytest.raises(ish.ParameterError, match="fs is required"):
        kinds["impulse"].shape(np.ones(10))


def test_not_a_shaper_is_a_type_error():
    with pytest.raises(TypeError, match="who takes a Shaper"):
        protocol.require_shaper(np.ones(3), "who")
    with pytest.raises(TypeError):
        ish.residual_vibration(object(), 4.0)
