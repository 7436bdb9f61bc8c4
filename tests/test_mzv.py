"""MZV: its closed form against Klipper's documented definition, a simulation and its shape."""

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

import inputshaping as ish
from inputshaping.cli import main


def klipper_mzv(f, z):
    """Klipper's documented MZV, written from its formula (K over 3/4 of a half period)."""
    df = math.sqrt(1 - z * z)
    k = math.exp(-0.75 * z * math.pi / df)
    t_d = 1 / (f * df)
    a1 = 1 - 1 / math.sqrt(2)
    a = np.array([a1, (math.sqrt(2) - 1) * k, a1 * k * k])
    return a / a.sum(), np.array([0.0, 0.375 * t_d, 0.75 * t_d])


@given(st.floats(0.1, 200), st.floats(0, 0.9))
def test_mzv_zero_vibration_at_design(f, z):
    s = ish.mzv(f, z)
    assert s.amplitudes.sum() == pytest.approx(1.0)
    assert s.n_impulses == 3
    assert float(ish.residual_vibration(s, f, z)) < 1e-10


@pytest.mark.parametrize(("f", "z"), [(50.0, 0.1), (37.3, 0.0), (80.0, 0.3)])
def test_mzv_matches_klipper_definition(f, z):
    a, t = klipper_mzv(f, z)
    s = ish.mzv(f, z)
    np.testing.assert_allclose(s.amplitudes, a, rtol=1e-13)
    np.testing.assert_allclose(s.times, t, rtol=1e-13)
    # 3/4 of a damped period: shorter than ZVD's full period
    assert s.duration == pytest.approx(0.75 * ish.zvd(f, z).duration)


def test_mzv_simulated_mode_stops_after_last_impulse():
    f, z = 5.0, 0.08
    s = ish.mzv(f, z)
    w = 2 * math.pi * f
    plant = signal.lti([w * w], [1, 2 * z * w, w * w])
    t = np.linspace(0, 3, 30001)
    u = sum(a * (t >= ti) for a, ti in zip(s.amplitudes, s.times, strict=True))
    _, y, _ = signal.lsim(plant, u, t)
    after = t > s.duration + 1e-3
    assert np.max(np.abs(y[after] - 1.0)) < 1e-3
    _, y0, _ = signal.lsim(plant, (t >= 0).astype(float), t)
    assert np.max(np.abs(y0[after] - 1.0)) > 0.2  # the unshaped step keeps ringing


def test_mzv_robustness_between_zv_and_zvd():
    f, z = 50.0, 0.1
    h = 1e-4 * f
    v = ish.residual_vibration(ish.mzv(f, z), [f - h, f + h], z)
    assert np.all(v > 1e-6)  # a single zero (V ~ h), not ZVD's double zero
    widths = [ish.robust_band(s, f, z, 0.05).relative_width
              for s in (ish.zv(f, z), ish.mzv(f, z), ish.zvd(f, z))]
    assert widths[0] < widths[1] < widths[2]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"frequency": 0.0}, "frequency"), ({"frequency": 1.0, "damping": 1.0}, "damping"),
    ({"frequency": float("nan")}, "frequency")])
def test_mzv_bad_input(kwargs, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.mzv(**kwargs)


def test_design_mzv_on_the_command_line(capsys, tmp_path):
    path = tmp_path / "mzv.json"
    assert main(["design", "mzv", "--frequency", "50", "--damping", "0.1", "--json",
                 "-o", str(path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["name"] == "MZV"
    np.testing.assert_allclose(ish.load(path).times, ish.mzv(50, 0.1).times)
    assert main(["design", "mzv", "--frequency", "-1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_mzv_in_the_designer_catalog():
    from inputshaping.web.catalog import KINDS, Context

    c = Context(40.0, 0.05, (35.0, 45.0), (0.0, 0.1), 0.05)
    s = KINDS["mzv"].build(c, {})
    np.testing.assert_allclose(s.amplitudes, ish.mzv(40.0, 0.05).amplitudes)
