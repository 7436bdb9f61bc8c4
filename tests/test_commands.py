"""Velocity profiles, steps, and shaping a move without losing distance."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import inputshaping as ish
from inputshaping.commands import (
    move_distance,
    s_curve_velocity,
    shape_velocity,
    step,
    trapezoidal_velocity,
    triangular_velocity,
)
from inputshaping.iir import cheby2_bandstop

FS = 100.0


@given(d=st.floats(0.01, 10), v=st.floats(0.05, 2), a=st.floats(0.05, 5),
       fs=st.sampled_from([50.0, 100.0, 333.0]))
@settings(max_examples=60, deadline=None)
def test_trapezoid_moves_distance_within_limits(d, v, a, fs):
    p = trapezoidal_velocity(d, v, a, fs)
    assert p[0] == 0.0
    assert p[-1] == 0.0
    assert move_distance(p, fs) == pytest.approx(d, rel=1e-12)
    assert p.max() <= v * (1 + 1e-12)
    assert np.abs(np.diff(p)).max() * fs <= a * (1 + 1e-9)
    # time-optimal up to rounding to whole samples (one sample per ramp and one of cruise)
    t_opt = d / v + v / a if d >= v * v / a else 2 * math.sqrt(d / a)
    assert (p.size - 1) / fs <= t_opt + 3.0 / fs + 1e-9


def test_trapezoid_becomes_triangular_when_short():
    p = trapezoidal_velocity(0.1, 1.0, 1.0, FS)
    q = triangular_velocity(0.1, 1.0, FS)
    assert np.array_equal(p, q)
    assert q.max() <= math.sqrt(0.1) + 1e-12
    assert np.argmax(q) == (q.size - 1) // 2


@given(d=st.floats(0.05, 5), j=st.floats(0.2, 20))
@settings(max_examples=40, deadline=None)
def test_s_curve_limits_jerk_and_keeps_distance(d, j):
    v, a = 0.5, 1.0
    p = s_curve_velocity(d, v, a, j, FS)
    assert move_distance(p, FS) == pytest.approx(d, rel=1e-12)
    assert p.max() <= v * (1 + 1e-12)
    acc = np.diff(p) * FS
    assert np.abs(acc).max() <= a * (1 + 1e-9)
    assert np.abs(np.diff(acc)).max() * FS <= j * (1 + 1e-9)


def test_s_curve_duration_is_the_seven_segment_one():
    d, v, a, j = 2.0, 0.5, 1.0, 2.0
    p = s_curve_velocity(d, v, a, j, FS)
    assert (p.size - 1) / FS == pytest.approx(d / v + v / a + a / j, abs=2.0 / FS)


def test_step():
    s = step(1.0, 10.0, 3.0, 0.25)
    assert s.size == 11
    assert s[:3].tolist() == [0, 0, 0]
    assert s[3:].tolist() == [3.0] * 8


@pytest.mark.parametrize(("call", "match"), [
    (lambda: trapezoidal_velocity(0.0, 1, 1, FS), "distance"),
    (lambda: trapezoidal_velocity(-1.0, 1, 1, FS), "distance"),
    (lambda: trapezoidal_velocity(1.0, 0, 1, FS), "max_velocity"),
    (lambda: trapezoidal_velocity(1.0, 1, -2, FS), "max_acceleration"),
    (lambda: trapezoidal_velocity(1.0, 1, 1, 0), "fs"),
    (lambda: trapezoidal_velocity(1.0, 0.4, 0.5, 1e-300), "fewer than 2 times"),
    (lambda: trapezoidal_velocity(1e-3, 1, 1, 10.0), r"fs >= 31\.6 Hz"),
    (lambda: triangular_velocity(1.0, math.nan, FS), "max_acceleration"),
    (lambda: s_curve_velocity(1.0, 1, 1, 0, FS), "max_jerk"),
    (lambda: step(1.0, FS, delay=2.0), "delay"),
    (lambda: step(0.0, FS), "duration"),
    (lambda: move_distance([[1.0]], FS), "velocity"),
    (lambda: shape_velocity([0.0, 1.0, 1.0], ish.zv(1.0), FS), "end at 0"),
    (lambda: shape_velocity([0.0, 0.0], ish.zv(1.0), FS), "all zero"),
    (lambda: shape_velocity([0, 1, 0], ish.discretize(ish.zv(1.0), 50.0), FS), "50 Hz"),
])
def test_bad_input(call, match):
    with pytest.raises(ish.ParameterError, match=match):
        call()


def test_shape_velocity_rejects_non_shapers():
    with pytest.raises(TypeError, match="shaper"):
        shape_velocity([0, 1, 0], [0.5, 0.5], FS)


@given(f=st.floats(0.2, 5), z=st.floats(0, 0.3), d=st.floats(0.1, 3),
       kind=st.sampled_from(["zv", "zvd", "ei"]))
@settings(max_examples=40, deadline=None)
def test_impulse_shapers_keep_the_distance(f, z, d, kind):
    shaper = getattr(ish, kind)(f, z)
    v = trapezoidal_velocity(d, 0.4, 0.5, FS)
    m = shape_velocity(v, shaper, FS)
    assert m.distance == pytest.approx(d, rel=1e-12)
    assert abs(m.relative_error) < 1e-12
    assert m.distance_ok
    assert m.dc_gain == pytest.approx(1.0, abs=1e-12)
    assert m.added_time == pytest.approx(math.ceil(shaper.duration * FS - 1e-9) / FS)


def test_iir_shaper_keeps_the_distance():
    f = cheby2_bandstop(4, 20.0, (0.38, 4.2), FS)
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    m = shape_velocity(v, f, FS)
    assert abs(m.relative_error) < 1e-6
    assert m.distance_ok
    assert abs(m.truncated_distance) < 1e-8
    assert m.velocity[-1] == 0.0
    assert m.added_time > 1.0



def test_a_smoother_delivers_the_whole_move_exactly():
    """A smoother's response is finite (``fir``): shaped through its FIR, nothing truncated."""
    sm = ish.smoother("smooth_mzv", 2.0)
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    m = shape_velocity(v, sm, FS)
    assert sm.fir
    assert not cheby2_bandstop(4, 20.0, (0.38, 4.2), FS).fir
    assert m.truncated_distance == 0.0
    np.testing.assert_array_equal(m.velocity, sm.sampled(FS).shape(v))
    assert m.distance == pytest.approx(1.2, rel=1e-12)

def test_dc_gain_error_is_reported_not_hidden():
    bad = ish.DigitalShaper([0, 10], [0.5, 0.45], FS, name="lossy")
    v = trapezoidal_velocity(1.0, 0.4, 0.5, FS)
    m = shape_velocity(v, bad, FS)
    assert m.dc_gain == pytest.approx(0.95, rel=1e-12)
    assert m.distance_error == pytest.approx(-0.05, rel=1e-9)
    assert not m.distance_ok
    with pytest.raises(ish.DesignError, match=r"lossy.*0\.95"):
        shape_velocity(v, bad, FS, strict=True)


def test_any_object_with_shape_method():
    class Halving:
        name = "half"

        def shape(self, command):
            return 0.5 * np.asarray(command)

    m = shape_velocity(trapezoidal_velocity(1.0, 0.4, 0.5, FS), Halving(), FS, tail=0.5)
    assert m.dc_gain == pytest.approx(0.5)
    assert not m.distance_ok


def test_plot(tmp_path):
    from inputshaping import plot

    m = shape_velocity(trapezoidal_velocity(1.0, 0.4, 0.5, FS), ish.zvd(0.5), FS)
    plot.save_figure(lambda ax: m.plot(ax=ax), tmp_path / "m.png", legend=True)
    assert (tmp_path / "m.png").stat().st_size > 1000


@pytest.mark.parametrize("make", [
    lambda: ish.trapezoidal_velocity(1e300, 1.0, 1.0, 100.0),
    lambda: ish.trapezoidal_velocity(1.0, 1e-300, 1.0, 100.0),
    lambda: ish.trapezoidal_velocity(1e6, 1.0, 1.0, 1000.0),
    lambda: ish.triangular_velocity(1.0, 1.0, 1e9),
    lambda: ish.s_curve_velocity(1.0, 1.0, 1.0, 1e-300, 100.0),
    lambda: ish.s_curve_velocity(1e300, 1e-300, 1e-300, 5.0, 1e300),
    lambda: ish.step(1.0, 1e300),
    lambda: ish.shape_velocity(ish.trapezoidal_velocity(1, 1, 1, 100.0),
                               ish.cheby2_bandstop(4, 20.0, (3.0, 5.0), 100.0), 100.0,
                               tail=1e300),
])
def test_commands_refuse_absurd_sample_counts(make):
    with pytest.raises(ish.ParameterError, match=r"samples; at most 5e\+07 are allowed"):
        make()


def test_move_position_is_the_running_trapezoid():
    from scipy.integrate import cumulative_trapezoid

    from inputshaping.commands import move_position

    fs = 100.0
    rows = np.stack([trapezoidal_velocity(1.2, 0.4, 0.8, fs)[:300],
                     s_curve_velocity(0.9, 0.3, 0.5, 3.0, fs)[:300]])
    x = move_position(rows, fs)
    assert x.shape == rows.shape
    assert np.allclose(x, cumulative_trapezoid(rows, dx=1 / fs, initial=0.0), rtol=0, atol=1e-13)
    assert np.array_equal(x[1], move_position(rows[1], fs))  # rows are independent
    v = trapezoidal_velocity(1.2, 0.4, 0.8, fs)
    assert move_position(v, fs)[-1] == pytest.approx(move_distance(v, fs), abs=1e-13)
    for bad, match in (((v, 0.0), "fs"), (([0.0, np.nan], fs), "velocity"),
                       ((1.0, fs), "velocity")):
        with pytest.raises(ish.ParameterError, match=match):
            move_position(*bad)
