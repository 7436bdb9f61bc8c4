"""StreamShaper: block/step equivalence, backends, reset, fallback, errors."""

from __future__ import annotations

import itertools
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

import inputshaping as ish
from inputshaping.iir import SosShaper, cheby2_bandstop
from inputshaping.stream import (
    FLUSH_INTERVAL,
    BackendWarning,
    CStatus,
    StreamShaper,
    binding,
    describe,
    reference,
)
from inputshaping.stream import shaper as stream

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
    s = StreamShaper(integrator, backend=backend, allow_unstable=True)
    s.reset(0.0)
    with pytest.raises(ish.ParameterError, match="pole at z = 1"):
        s.reset(1.0)


def test_auto_prefers_c_when_built():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert StreamShaper(ish.zv(4.0), FS).backend == "c"
    assert stream.c_backend_available()


def test_auto_falls_back_once_with_a_warning(monkeypatch):
    monkeypatch.setattr(binding, "load", lambda: (None, "not built"))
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



@pytest.mark.parametrize("backend", ["python", "c"])
def test_any_kind_streams_what_sampled_gives(backend):
    """The stream runs ``shaper.sampled(fs)``: a smoother streams as its FIR, bit for bit."""
    sm = ish.smoother("smooth_zv", 40.0)
    x = np.sin(np.linspace(0.0, 20.0, 700))
    s = StreamShaper(sm, FS, backend=backend)
    assert s.kind == "digital"
    fir = sm.sampled(FS)
    np.testing.assert_array_equal(s.filter.gains, fir.gains)
    np.testing.assert_array_equal(s.process(x), StreamShaper(fir, backend=backend).process(x))
    with pytest.raises(ish.ParameterError, match="fs is required to stream Smoother"):
        StreamShaper(sm)
    # a rounding placement is the impulse kind's; a digital shaper has its taps already
    with pytest.raises(TypeError, match="method"):
        StreamShaper(ish.discretize(ish.zv(4.0), FS), method="round")
    with pytest.raises(ish.ParameterError, match="method must be one of"):
        StreamShaper(ish.zv(4.0), FS, method="nearest")


# ---------------------------------------------------------------- hardening (issue 14, 12-15)

def _resonator(radius, angle=0.3):
    return SosShaper([1.0, 0.0, 0.0, 1.0, -2.0 * radius * np.cos(angle), radius**2], FS)


@pytest.mark.parametrize("backend", ["python", "c"])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_unstable_sections_are_refused_unless_asked(backend, dtype):
    for sos in ([1.0, 0.0, 0.0, 1.0, 0.0, 1.5], [1.0, 0.0, 0.0, 1.0, 0.0, 1.0],
                [1.0, 0.0, 0.0, 1.0, -1.95, 0.95], [1.0, 0.0, 0.0, 1.0, 1.0, 0.0]):
        shaper = SosShaper(sos, FS)
        with pytest.raises(ish.ParameterError, match="pole on or outside the unit circle"):
            StreamShaper(shaper, backend=backend, dtype=dtype)
        s = StreamShaper(shaper, backend=backend, dtype=dtype, allow_unstable=True)
        assert s.process(np.array([1.0, 0.0, 0.0], dtype=dtype))[0] == 1.0
    StreamShaper(_resonator(0.99995), backend=backend, dtype=dtype)


def test_the_stability_test_agrees_with_the_poles():
    rng = np.random.default_rng(7)
    sos = np.tile([1.0, 0.0, 0.0, 1.0, 0.0, 0.0], (4000, 1))
    sos[:, 4] = rng.uniform(-2.5, 2.5, 4000)
    sos[:, 5] = rng.uniform(-1.5, 1.5, 4000)
    radius = np.array([np.max(np.abs(np.roots([1.0, a1, a2]))) for a1, a2 in sos[:, 4:]])
    clear = np.abs(radius - 1.0) > 1e-9
    unstable = np.zeros(4000, dtype=bool)
    unstable[reference.unstable_sections(sos)] = True
    assert np.array_equal(unstable[clear], radius[clear] >= 1.0)
    assert 1000 < unstable.sum() < 3000          # both kinds are well represented


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_silence_flushes_the_state_to_zero_in_both_backends(dtype):
    shaper = _resonator(0.995)
    n = 150_000 if dtype == "float64" else 20_000
    x = np.zeros(n, dtype=dtype)
    x[0] = 1.0
    outs = {}
    for backend in ("python", "c"):
        s = StreamShaper(shaper, backend=backend, dtype=dtype)
        outs[backend] = np.concatenate([s.process(x[:777]), s.process(x[777:])])
        state = s._impl._zi if backend == "python" else s._impl._state
        assert not np.any(state)
    assert np.array_equal(outs["python"].view(np.uint8), outs["c"].view(np.uint8))
    # without the flush the state cycles among subnormals: sosfilt never reaches zero
    sos = np.array(shaper.sos, dtype=dtype)
    _, zf = signal.sosfilt(sos, x, zi=np.zeros((1, 2), dtype=dtype))
    _, zf = signal.sosfilt(sos, np.zeros(n, dtype=dtype), zi=zf)
    assert np.any(zf != 0)
    assert np.all(np.abs(zf) < np.finfo(dtype).tiny * 4)
    first = int(np.argmax(outs["c"][1:] == 0)) + 1
    assert np.all(outs["c"][first:] == 0)
    assert np.array_equal(outs["c"][:first], signal.sosfilt(sos, x)[:first])


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_flushes_many_times_agree_between_backends(dtype):
    tiny = float(np.finfo(dtype).tiny)
    rng = np.random.default_rng(11)
    x = (rng.integers(-3, 4, 6000) * tiny * 0.25).astype(dtype)   # input at the threshold
    x[::1500] = 1.0
    shaper = SosShaper([[0.5, 0.2, 0.1, 1.0, -1.2, 0.5], [1.0, -0.3, 0.2, 1.0, 0.1, 0.3]], FS)
    y_py = StreamShaper(shaper, backend="python", dtype=dtype).process(x)
    c = StreamShaper(shaper, backend="c", dtype=dtype)
    y_c = np.concatenate([c.process(x[:1234]), [c.step(v) for v in x[1234:1300]],
                          c.process(x[1300:])]).astype(dtype)
    assert np.array_equal(y_py.view(np.uint8), y_c.view(np.uint8))


@pytest.mark.parametrize("backend", ["python", "c"])
@pytest.mark.parametrize("name", ["zv", "cheby2"])
def test_process_checked_reports_nonfinite_input_and_keeps_the_state(backend, name):
    checked = StreamShaper(shapers()[name], FS, backend=backend)
    twin = StreamShaper(shapers()[name], FS, backend=backend)
    y = np.full(COMMAND.size, 7.0)
    assert checked.process_checked(COMMAND, y) == ish.StreamStatus.OK
    assert np.array_equal(y, twin.process(COMMAND))
    bad = COMMAND.copy()
    bad[100] = np.nan
    y[:] = 7.0
    assert checked.process_checked(bad, y) is ish.StreamStatus.NONFINITE
    assert np.all(y == 7.0)
    bad[100] = -np.inf
    assert checked.process_checked(bad, bad) is ish.StreamStatus.NONFINITE
    assert np.array_equal(checked.process(COMMAND), twin.process(COMMAND))


@pytest.mark.parametrize("channels", [None, 3])
@pytest.mark.parametrize("backend", ["python", "c"])
@pytest.mark.parametrize("name", ["zv", "cheby2"])
def test_process_refuses_nonfinite_input_before_touching_anything(backend, name, channels):
    x = COMMAND if channels is None else np.repeat(COMMAND[:, None], channels, axis=1)
    s = StreamShaper(shapers()[name], FS, backend=backend, channels=channels)
    twin = StreamShaper(shapers()[name], FS, backend=backend, channels=channels)
    assert np.array_equal(s.process(x[:500]), twin.process(x[:500]))
    bad = x[500:].copy()
    bad[-1] = np.inf
    y = np.full_like(bad, 7.0)
    for out in (y, bad, None):
        with pytest.raises(ish.ParameterError, match="x must contain only finite numbers"):
            s.process(bad, out=out)
    assert np.all(y == 7.0)
    assert np.all(np.isinf(bad[-1]))
    assert np.array_equal(s.process(x[500:]), twin.process(x[500:]))


@pytest.mark.parametrize("backend", ["python", "c"])
def test_process_checked_reports_overflow(backend):
    growing = StreamShaper(SosShaper([1.0, 0.0, 0.0, 1.0, -2.0, 0.0], FS), backend=backend,
                           allow_unstable=True)
    y = np.empty(2000)
    assert growing.process_checked(np.r_[1.0, np.zeros(1999)], y) is ish.StreamStatus.OVERFLOW
    assert not np.isfinite(y[-1])
    growing.reset(0.0)
    assert not np.isfinite(growing.process(np.r_[1.0, np.zeros(1999)])[-1])    # no error
    growing.reset(0.0)
    assert growing.process_checked(np.ones(4), y[:4]) is ish.StreamStatus.OK
    f32 = StreamShaper(ish.DigitalShaper([0, 1], [0.75, 0.75], FS), backend=backend,
                       dtype="float32")
    y32 = np.empty(2, dtype=np.float32)
    assert f32.process_checked([3e38, 3e38], y32) is ish.StreamStatus.OVERFLOW
    assert f32.process_checked([1e39, 0.0], y32) is ish.StreamStatus.NONFINITE  # no float32
    with pytest.raises(ish.ParameterError, match="out must be"):
        f32.process_checked([1.0, 2.0], np.empty(2))


def test_python_and_c_refuse_the_same_delays():
    limit = binding.load()[0].lib.ISHAPE_MAX_DELAY
    assert limit == 2**31 - 2
    assert ish.DigitalShaper([0, limit], [0.5, 0.5], FS).max_delay == limit
    with pytest.raises(ish.ParameterError, match=f"0..{limit} samples"):
        ish.DigitalShaper([0, limit + 1], [0.5, 0.5], FS)


# ---------------------------------------------------------------- several channels


@pytest.mark.parametrize("name", sorted(shapers()))
@pytest.mark.parametrize("backend", ["python", "c"])
@pytest.mark.parametrize("channels", [1, 3, 4, 6])
def test_each_channel_equals_its_own_stream_bit_for_bit(name, backend, channels):
    shaper = shapers()[name]
    x = np.stack([COMMAND * (c + 1) - 0.1 * c for c in range(channels)], axis=1)
    s = StreamShaper(shaper, FS, backend=backend, channels=channels)
    s.reset(0.25)
    y = np.concatenate([s.process(x[:1000]), s.process(x[1000:])])
    assert y.shape == x.shape
    for c in range(channels):
        one = StreamShaper(shaper, FS, backend=backend)
        one.reset(0.25)
        np.testing.assert_array_equal(y[:, c], one.process(np.ascontiguousarray(x[:, c])))


@pytest.mark.parametrize("channels", [5, 8])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_channels_c_equals_python_and_sosfilt(dtype, channels):
    # 5: a group of four lanes and one alone; 8: eight lanes in lockstep on AVX2, 3000 rows,
    # so the kernels prefetch the next pass (a direct group's first pass)
    shaper = shapers()["cheby2"]
    cols = [COMMAND, -COMMAND, 2 * COMMAND, COMMAND[::-1], COMMAND + 1, COMMAND * 0.5,
            np.sin(COMMAND), COMMAND - 2]
    x = np.stack(cols[:channels], axis=1)
    py = StreamShaper(shaper, backend="python", dtype=dtype, channels=channels).process(x)
    c = StreamShaper(shaper, backend="c", dtype=dtype, channels=channels).process(x)
    np.testing.assert_array_equal(py, c)
    if dtype == "float64":
        np.testing.assert_array_equal(c, signal.sosfilt(np.array(shaper.sos), x, axis=0))


@pytest.mark.parametrize("block", [16, 256, 4096])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_c_fir_long_calls_equal_the_reference_and_lfilter(dtype, block):
    # calls longer than the buffer's room (block) take the checked path that reads x twice
    # and prefetches the next pass; two taps sum in lfilter's order (b0 x[n] + b1 x[n - d])
    x = np.concatenate([COMMAND, COMMAND[::-1], -COMMAND]).astype(dtype)
    cv = ish.discretize(ish.cv(4.0, 0.03, humps=3), FS)
    two = ish.DigitalShaper([0, 37], [0.375, 0.625], FS)
    for shaper in (cv, two):
        c = StreamShaper(shaper, backend="c", dtype=dtype, block=block)
        py = StreamShaper(shaper, backend="python", dtype=dtype)
        y = np.concatenate([c.process(x[:5000]), c.process(x[5000:])])
        assert np.array_equal(y.view(np.uint8), py.process(x).view(np.uint8))
        taps = np.zeros(shaper.max_delay + 1)
        taps[shaper.delays] = shaper.gains
        ref = signal.lfilter(taps, [1.0], x.astype(np.float64))
        if dtype == "float64" and shaper is two:
            assert np.array_equal(y, ref)
        else:
            np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12 if dtype == "float64"
                                       else 1e-5)


def test_channels_flush_per_channel_like_one_channel():
    # one channel goes silent (its state decays into the subnormal range and is flushed), the
    # others keep moving: the flush of one lane must not touch the others
    shaper = shapers()["random_sos"]
    x = np.zeros((40000, 4))
    x[:50] = 1.0
    x[:, 1:] += np.sin(np.arange(40000) / 50.0)[:, None]
    out = {b: StreamShaper(shaper, backend=b, channels=4).process(x) for b in ("python", "c")}
    np.testing.assert_array_equal(out["python"], out["c"])
    assert np.all(out["c"][-100:, 0] == 0.0)
    for c in range(4):
        one = StreamShaper(shaper, backend="c").process(np.ascontiguousarray(x[:, c]))
        np.testing.assert_array_equal(out["c"][:, c], one)


@pytest.mark.parametrize("backend", ["python", "c"])
def test_channels_step_in_place_and_checked(backend):
    shaper = shapers()["zv"]
    s = StreamShaper(shaper, FS, backend=backend, channels=2)
    ref = StreamShaper(shaper, FS, backend=backend, channels=2)
    x = np.stack([COMMAND[:300], -COMMAND[:300]], axis=1)
    expected = ref.process(x)
    np.testing.assert_array_equal(np.array([s.step(row) for row in x]), expected)
    t = StreamShaper(shaper, FS, backend=backend, channels=2)
    buf = x.copy()
    assert t.process(buf, out=buf) is buf
    np.testing.assert_array_equal(buf, expected)
    u = StreamShaper(shaper, FS, backend=backend, channels=2)
    out = np.zeros_like(x)
    bad = x.copy()
    bad[10, 1] = np.nan
    assert u.process_checked(bad, out) is stream.StreamStatus.NONFINITE
    assert not out.any()
    assert u.process_checked(x, out) is stream.StreamStatus.OK
    np.testing.assert_array_equal(out, expected)


@pytest.mark.parametrize(("kwargs", "x", "match"), [
    ({"channels": 0}, np.zeros((3, 1)), "channels"),
    ({"channels": 2}, np.zeros(3), r"shape \(samples, 2\)"),
    ({"channels": 2}, np.zeros((3, 3)), r"shape \(samples, 2\)"),
    ({}, np.zeros((3, 2)), "1-dimensional"),
])
def test_channel_shapes_are_checked(kwargs, x, match):
    with pytest.raises(ish.ParameterError, match=match):
        StreamShaper(ish.zv(4.0), FS, backend="python", **kwargs).process(x)


def test_status_names_match_the_header():
    header = (Path(__file__).parents[1] / "c/include/ishape.h").read_text()
    declared = {m[0]: int(m[1]) for m in
                re.findall(r"ISHAPE_(OK|ERR_[A-Z0-9_]+)\s*=\s*(-?\d+)", header)}
    assert declared == {s.name: s.value for s in CStatus}
    assert len(declared) == 12
    lib = binding.load()[0].lib
    for s in CStatus:
        assert getattr(lib, f"ISHAPE_{s.name}") == s
        assert "unknown" not in describe(s)
    assert describe(-99) == "unknown status -99"
    with pytest.raises(ish.ParameterError, match="rejected: a buffer too small"):
        binding.raise_for(-5, "rejected")


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_the_flush_waits_for_its_check_point_and_reset_restarts_the_count(dtype):
    # a state in the subnormal range stays (rounding holds a resonator's state in a limit
    # cycle there) until the FLUSH_INTERVAL-th sample after the reset, then it is zero
    tiny = np.finfo(dtype).tiny
    shaper = _resonator(0.995)
    sos = np.array(shaper.sos, dtype=dtype)
    x = np.zeros(2 * FLUSH_INTERVAL, dtype=dtype)
    x[0] = 8 * tiny
    free = signal.sosfilt(sos, x)
    assert np.count_nonzero(free[-FLUSH_INTERVAL:]) > 100        # sosfilt: cycling forever
    for backend in ("python", "c"):
        s = StreamShaper(shaper, backend=backend, dtype=dtype)
        s.process(np.ones(10, dtype=dtype))
        s.reset(0.0)                                             # the count starts again
        y = np.concatenate([s.process(x[:5]), [s.step(v) for v in x[5:9]], s.process(x[9:])])
        assert np.array_equal(y[:FLUSH_INTERVAL], free[:FLUSH_INTERVAL]), backend
        assert np.count_nonzero(y[FLUSH_INTERVAL - 100:FLUSH_INTERVAL]) > 0
        assert not np.any(y[FLUSH_INTERVAL:]), backend
