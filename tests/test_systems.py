import math

import numpy as np
import pytest

import inputshaping as ish

FS = 1000.0


def _residual_ratio(shaper, mode):
    """Simulated residual amplitude, shaped step over unshaped step."""
    d = ish.discretize(shaper, FS)
    n = d.max_delay + int(3 * FS / mode.frequency) + 50
    step = np.ones(n)
    shaped = d.shape(step)[:n]
    r_shaped = ish.residual_amplitude(mode.simulate(shaped, FS), FS, d.duration + 1 / FS, mode)
    r_plain = ish.residual_amplitude(mode.simulate(step, FS), FS, 1 / FS, mode)
    return r_shaped / r_plain, d


SHAPERS = [ish.zv(4, 0.03), ish.zvd(4, 0.03), ish.ei(4, 0.03), ish.ei(4, 0.03, 0.05, 3)]
MODES = [ish.SecondOrder(4, 0.03), ish.SecondOrder(3.1, 0.01), ish.SecondOrder(5.5, 0.08),
         ish.SecondOrder(7.0, 0.0525)]


@pytest.mark.parametrize("shaper", SHAPERS, ids=lambda s: s.name)
@pytest.mark.parametrize("mode", MODES, ids=lambda m: f"{m.frequency}Hz")
def test_simulated_residual_equals_residual_vibration(shaper, mode):
    ratio, d = _residual_ratio(shaper, mode)
    # The digital shaper is what was simulated: exact agreement.
    v_digital = float(ish.residual_vibration(d, mode.frequency, mode.damping, definition="ratio"))
    assert ratio == pytest.approx(v_digital, abs=1e-6)
    # The continuous shaper differs only by the split's O((w/fs)^2) error.
    v = float(ish.residual_vibration(shaper, mode.frequency, mode.damping, definition="ratio"))
    assert ratio == pytest.approx(v, abs=2e-3)
    # eq. (1) is the same ratio referred to the last impulse
    v1 = float(ish.residual_vibration(d, mode.frequency, mode.damping))
    w = 2 * np.pi * mode.frequency
    assert v1 == pytest.approx(ratio * np.exp(-mode.damping * w * d.duration), abs=1e-6)


def test_matches_python_control():
    control = pytest.importorskip("control")
    mode = ish.SecondOrder(2.5, 0.07)
    u = ish.zvd(2.5, 0.07).shape(np.r_[np.linspace(0, 1, 200), np.ones(300)], FS)
    ours = mode.simulate(u, FS)
    a, b, c, d = mode.state_space()
    sysd = control.c2d(control.ss(a, b, c, d), 1 / FS, "zoh")
    ref = control.forced_response(sysd, T=np.arange(u.size) / FS, U=u).outputs
    np.testing.assert_allclose(ours, ref, atol=1e-10)
    # continuous-time reference (linear interpolation of u): agrees to O(1/fs)
    refc = control.forced_response(control.ss(a, b, c, d), T=np.arange(u.size) / FS, U=u).outputs
    assert np.max(np.abs(ours - refc)) < 5e-3


def test_step_response_exact():
    mode = ish.SecondOrder(1.0, 0.2)
    t = np.arange(2000) / FS
    y = mode.simulate(np.ones(t.size), FS)
    w, z = mode.omega, mode.damping
    wd = w * np.sqrt(1 - z * z)
    exact = 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    # the ZOH sample at t_k sees the step from t = 0 on, so y(t_k) = step response at t_k
    np.testing.assert_allclose(y, exact, atol=1e-12)


def test_multimode():
    mm = ish.MultiMode((ish.SecondOrder(2), ish.SecondOrder(6, 0.1)), (1.0, 3.0))
    u = np.ones(500)
    y = mm.simulate(u, FS)
    y1, y2 = ish.SecondOrder(2).simulate(u, FS), ish.SecondOrder(6, 0.1).simulate(u, FS)
    np.testing.assert_allclose(y, (y1 + 3 * y2) / 4)
    with pytest.raises(ish.ParameterError):
        ish.MultiMode((), ())


def test_bad_input():
    with pytest.raises(ish.ParameterError, match="frequency"):
        ish.SecondOrder(0)
    with pytest.raises(ish.ParameterError, match="damping"):
        ish.SecondOrder(1, 1.5)
    with pytest.raises(ish.ParameterError, match="fs"):
        ish.SecondOrder(1).simulate([1, 1], 0)


def test_sampling_rate_far_below_the_mode_is_refused():
    mode = ish.SecondOrder(4.0, 0.05)
    with pytest.raises(ish.ParameterError, match=r"fs must be >= frequency / 1e\+06"):
        mode.simulate(np.ones(5), 1e-300)
    np.testing.assert_allclose(mode.simulate(np.ones(3), 4e-6), [0.0, 1.0, 1.0], atol=1e-9)


def test_huge_natural_frequency_is_refused():
    with pytest.raises(ish.ParameterError, match=r"frequency must be in \[1e-06, 1e\+09\] Hz"):
        ish.SecondOrder(1e300, 0.5)


def test_wrong_mode_objects_are_type_errors():
    with pytest.raises(TypeError, match="modes must be SecondOrder"):
        ish.MultiMode(("a",), (1.0,))
    y = ish.SecondOrder(4.0).simulate(np.ones(50), 100.0)
    with pytest.raises(TypeError, match="mode must be a SecondOrder"):
        ish.residual_amplitude(y, 100.0, 0.0, None)
    with pytest.raises(ish.ParameterError, match="final must be a finite number"):
        ish.residual_amplitude(y, 100.0, 0.0, ish.SecondOrder(4.0), math.nan)
