"""StreamShaper: block/step equivalence, backends, reset, fallback, errors."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import inputshaping as ish
from inputshaping import stream
from inputshaping.iir import SosShaper, cheby2_bandstop
from inputshaping.stream import BackendWarning, StreamShaper

FS = 1000.0
RNG = np.random.default_rng(3)
COMMAND = np.cumsum(RNG.standard_normal(3000)) * 0.01


def shapers():
    return {
        "zv": ish.zv(4.0, 0.03),
        "ei": ish.ei(4.0, 0.03, 0.05),
        "zvd_round": ish.discretize(ish.zvd(7.0, 0.1), FS, method="round"),
        "cheby2": cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=FS),
        "random_sos": SosShaper([[0.3, -0.2, 0.1, 1.0, -0.5, 0.2],
                                 [1.0, 0.4, 0.2, 1.0, 0.3, 0.4]], FS),
    }


@pytest.mark.parametrize("name", sorted(shapers()))
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_c_equals_python_bit_for_bit(name, dtype):
    shaper = shapers()[name]
    py = StreamShaper(shaper, FS, backend="python", dtype=dtype)
    c = StreamShaper(shaper, FS, backend="c", dtype=dtype)
    assert (py.backend, c.backend) == ("python", "c")
    yp, yc = py.process(COMMAND), c.process(COMMAND)
    assert yp.dtype == yc.dtype == np.dtype(dtype)
    assert np.array_equal(yp.view(np.uint8), yc.view(np.uint8))


@pytest.mark.parametrize("backend", ["python", "c"])
@settings(max_examples=25, deadline=None)
@given(cuts=st.lists(st.integers(0, 3000), max_size=8), block=st.integers(1, 300))
def test_blocks_and_steps_equal_one_call(backend, cuts, block):
    shaper = ish.ei(4.0, 0.03, 0.05)
    whole = StreamShaper(shaper, FS, backend=backend).process(COMMAND)
    pieces = StreamShaper(shaper, FS, backend=backend, block=block)
    edges = [0, *sorted(cuts), COMMAND.size]
    y = np.concatenate([pieces.process(COMMAND[a:b]) for a, b in itertools.pairwise(edges)])
    assert np.array_equal(y, whole)
    stepper = StreamShaper(shaper, FS, backend=backend, block=block)
    assert np.array_equal([stepper.step(v) for v in COMMAND[:200]], whole[:200])


@pytest.mark.parametrize("name", ["ei", "cheby2"])
@pytest.mark.parametrize("backend", ["python", "c"])
def test_out_in_place_and_preallocated(backend, name):
    shaper = shapers()[name]
    expected = StreamShaper(shaper, FS, backend=backend).process(COMMAND)
    s = StreamShaper(shaper, FS, backend=backend)
    buf = COMMAND.copy()
    assert s.process(buf, out=buf) is buf
    assert np.array_equal(buf, expected)
    s = StreamShaper(shaper, FS, backend=backend)
    out = np.empty_like(COMMAND)
    assert s.process(COMMAND, out=out) is out
    assert np.array_equal(out, expected)
    with pytest.raises(ish.ParameterError, match="out must be a writable contiguous float64"):
        s.process(COMMAND, out=np.empty(COMMAND.size, dtype=np.float32))
    with pytest.raises(ish.ParameterError, match="not overlap"):
        s.process(buf[:-1], out=buf[1:])


@pytest.mark.parametrize("backend", ["python", "c"])
def test_sos_state_carries_over_like_sosfilt(backend):
    f = shapers()["cheby2"]
    s = StreamShaper(f, backend=backend)
    y = np.concatenate([s.process(COMMAND[:1234]), s.process(COMMAND[1234:])])
    from scipy import signal

    assert np.array_equal(y, signal.sosfilt(np.array(f.sos), COMMAND))


@pytest.mark.parametrize("name", sorted(shapers()))
@pytest.mark.parametrize("backend", ["python", "c"])
def test_reset_is_bumpless(name, backend):
    s = StreamShaper(shapers()[name], FS, backend=backend)
    s.process(COMMAND)
    s.reset(2.5)
    y = s.process(np.full(500, 2.5))
    # the start is exact to rounding; a filter with poles near z = 1 (the band-stop's lowest
    # pole at 1000 Hz) lets the rounding of the steady state drift slowly, ~1e-12 here
    assert np.max(np.abs(y - 2.5 * s.filter.dc_gain)) <= 1e-10 * 2.5
    assert abs(y[0] - 2.5 * s.filter.dc_gain) <= 1e-14 * 2.5


@pytest.mark.parametrize("name", ["zv", "ei"])
def test_digital_output_matches_the_continuous_shaper(name):
    # split discretization = linear interpolation of the command at each impulse time, so the
    # error is at most (T^2 / 8) max|x''| (the impulses' amplitudes sum to one)
    shaper = shapers()[name]
    w = 2 * np.pi * 1.3
    n = np.arange(2000)
    s = StreamShaper(shaper, FS, backend="c")
    s.reset(0.0)
    y = s.process(np.sin(w * n / FS))
    t = n[:, None] / FS - shaper.times[None, :]
    exact = np.where(t >= 0, np.sin(w * t), 0.0) @ shaper.amplitudes
    settled = n >= shaper.duration * FS + 1
    bound = w**2 / (8 * FS**2)
    err = np.max(np.abs(y - exact)[settled])
    assert err <= bound
    assert err > bound / 100      # the bound is not vacuous: the error is near it


@pytest.mark.parametrize("backend", ["python", "c"])
def test_overflow_gives_inf_like_ieee_arithmetic(backend):
    gain_two = ish.DigitalShaper([0, 1], [2.0, 1.0], FS)
    s = StreamShaper(gain_two, backend=backend, dtype="float32")
    assert s.process(np.full(3, 3e38, dtype=np.float32)).tolist() == [np.inf] * 3


@pytest.mark.parametrize("backend", ["python", "c"])
def test_a_steady_state_that_overflows_is_refused(backend):
    near_dc_pole = SosShaper([1.0, 0.0, 0.0, 1.0, -1.0 + 2.0**-20, 0.0], FS)
    s = StreamShaper(near_dc_pole, backend=backend, dtype="float32")
    with pytest.raises(ish.ParameterError, match="non-finite"):
        s.reset(3e38)


@pytest.mark.parametrize("backend", ["python", "c"])
def test_a_pole_at_dc_has_no_steady_state(backend):
    integrator = SosShaper([1.0, 0.0, 0.0, 1.0, -1.0, 0.0], FS)
    s = StreamShaper(integrator, backend=backend)
    s.reset(0.0)
    with pytest.raises(ish.ParameterError, match="pole at z = 1"):
        s.reset(1.0)


def test_auto_prefers_c_when_built():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert StreamShaper(ish.zv(4.0), FS).backend == "c"
    assert stream.c_backend_available()


def test_auto_falls_back_once_with_a_warning(monkeypatch):
    monkeypatch.setattr(stream, "_c_module", lambda: (None, "not built"))
    stream._warn_fallback.cache_clear()
    try:
        with pytest.warns(BackendWarning, match="not built"):
            s = StreamShaper(ish.zv(4.0), FS)
        assert s.backend == "python"
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert StreamShaper(ish.zv(4.0), FS).backend == "python"
        with pytest.raises(ish.ParameterError, match="backend 'c' needs the C extension"):
            StreamShaper(ish.zv(4.0), FS, backend="c")
    finally:
        stream._warn_fallback.cache_clear()


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"backend": "fortran"}, ish.ParameterError, "backend must be one of"),
    ({"dtype": "float16"}, ish.ParameterError, "dtype must be one of"),
    ({"block": 0}, ish.ParameterError, "block must be in 1..65536"),
    ({"fs": None}, ish.ParameterError, "fs is required"),
    ({"fs": -1.0}, ish.ParameterError, "fs must be > 0"),
])
def test_bad_arguments(kwargs, error, match):
    args = {"fs": FS} | kwargs
    with pytest.raises(error, match=match):
        StreamShaper(ish.zv(4.0), **args)


def test_bad_shapers_and_inputs():
    d = ish.discretize(ish.zv(4.0), FS)
    with pytest.raises(ish.ParameterError, match="fs must equal the shaper's rate"):
        StreamShaper(d, 500.0)
    with pytest.raises(TypeError, match="StreamShaper takes"):
        StreamShaper([0.5, 0.5], FS)
    s = StreamShaper(d, backend="c", dtype="float32")
    with pytest.raises(ish.ParameterError, match="finite"):
        s.process([1.0, np.nan])
    with pytest.raises(ish.ParameterError, match="within"):
        s.process([1e300])
    with pytest.raises(ish.ParameterError, match="within"):
        s.reset(-1e300)
    with pytest.raises(ish.ParameterError, match="finite"):
        s.step(np.inf)
    with pytest.raises(ish.ParameterError, match="finite"):
        s.process(np.array([1.0, np.inf, -np.inf], dtype=np.float32))
    with pytest.raises(ish.ParameterError, match="1-dimensional"):
        s.process(np.zeros((2, 2), dtype=np.float32))
    huge = np.full(4, 3e38, dtype=np.float32)     # the sum overflows, the samples are finite
    assert np.all(np.isfinite(s.process(huge)))
    assert s.process([]).size == 0
    assert s.kind == "digital"
    assert s.dtype == np.float32
