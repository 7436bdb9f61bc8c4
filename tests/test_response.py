import math

import numpy as np
import pytest

import inputshaping as ish


def test_zv_by_hand():
    # ZV at 1 Hz undamped: half at 0, half at 0.5 s -> the step is 0.5 until 0.5 s, then 1
    c = ish.step_costs(ish.zv(1.0))
    assert c.settling_1pct == 0.5
    assert c.settling_01pct == 0.5
    assert c.overshoot == 0.0
    assert c.undershoot == 0.0
    assert c.final == pytest.approx(1.0)
    assert c.mean_delay == pytest.approx(0.25)


def test_impulse_settling_with_small_last_impulse():
    # cumulative 0.2, 0.995, 1.0: within 1 % from the second impulse, within 0.1 % at the third
    s = ish.Shaper([0.2, 0.795, 0.005], [0.0, 1.0, 3.0])
    c = ish.step_costs(s)
    assert c.settling_1pct == 1.0
    assert c.settling_01pct == 3.0
    assert c.mean_delay == pytest.approx(0.795 + 3 * 0.005)


def test_first_order_iir_by_hand():
    # y[n] = 0.5 y[n-1] + 0.5 x[n]: the step is 1 - 0.5^(n+1); y[5] = 0.984 (> 1 % away),
    # y[6] = 0.992 -> settled to 1 % from sample 6; to 0.1 % from sample 9 (1 - 2^-10)
    s = ish.SosShaper([[0.5, 0.0, 0.0, 1.0, -0.5, 0.0]], fs=10.0)
    c = ish.step_costs(s)
    assert c.settling_1pct == pytest.approx(0.6)
    assert c.settling_01pct == pytest.approx(0.9)
    assert c.overshoot == 0.0
    assert c.undershoot == 0.0
    # mean delay: sum over n of 0.5^(n+1) samples = 1 sample
    assert c.mean_delay == pytest.approx(0.1, abs=1e-8)


def test_fir_overshoot_and_undershoot_by_hand():
    over = ish.SosShaper([[0.6, 0.6, -0.2, 1.0, 0.0, 0.0]], fs=100.0)   # steps 0.6, 1.2, 1.0
    c = ish.step_costs(over)
    assert c.overshoot == pytest.approx(0.2)
    assert c.undershoot == 0.0
    assert c.settling_1pct == pytest.approx(0.02)
    under = ish.SosShaper([[-0.2, 0.6, 0.6, 1.0, 0.0, 0.0]], fs=100.0)  # -0.2, 0.4, 1.0
    c = ish.step_costs(under)
    assert c.undershoot == pytest.approx(0.2)
    assert c.overshoot == 0.0
    assert c.settling_01pct == pytest.approx(0.02)


def test_digital_shaper_with_negative_gain():
    d = ish.DigitalShaper([0, 2, 5], [1.5, -0.7, 0.2], fs=10.0)   # 1.5, 0.8, 1.0
    c = ish.step_costs(d)
    assert c.overshoot == pytest.approx(0.5)
    assert c.settling_1pct == pytest.approx(0.5)
    assert ish.settling_time(d, 0.25) == pytest.approx(0.2)


def test_iir_mean_delay_is_dc_group_delay():
    f = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    c = ish.step_costs(f)
    assert c.mean_delay == pytest.approx(float(f.group_delay([0.0])[0]), rel=1e-6)
    # a band-stop's step first undershoots and overshoots: the user must be told
    assert c.undershoot > 0.05
    assert c.overshoot > 0.01
    assert 0 < c.settling_1pct < c.settling_01pct
    y = f.shape(np.ones(1))
    k = round(c.settling_1pct * f.fs)
    assert abs(y[k - 1] - 1) > 0.01
    assert np.all(np.abs(y[k:] - 1) <= 0.01)


def test_tolerance_order_and_validation():
    s = ish.zvd(2.0, 0.05)
    assert ish.settling_time(s, 0.01) <= ish.settling_time(s, 0.001)
    assert ish.settling_time(s, 0.5) < s.duration
    with pytest.raises(ish.ParameterError, match="tolerance"):
        ish.settling_time(s, 0.0)
    with pytest.raises(TypeError):
        ish.step_costs(object())


def test_plot(tmp_path):
    from inputshaping import plot

    c = ish.step_costs(ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0))
    plot.save_figure(lambda ax: c.plot(ax=ax), tmp_path / "step.png")
    assert (tmp_path / "step.png").stat().st_size > 1000
    assert math.isfinite(c.mean_delay)


def test_settling_tolerance_finer_than_the_iir_step_is_refused():
    iir = ish.cheby2_bandstop(4, 20.0, (3.0, 5.0), 100.0)
    assert ish.settling_time(iir, 1e-8) > 0
    with pytest.raises(ish.ParameterError, match="tolerance=1e-10 is finer"):
        ish.settling_time(iir, 1e-10)
    with pytest.raises(ish.ParameterError, match=r"tolerance must be in \[1e-12, 1\)"):
        ish.settling_time(iir, 1e-300)


def _settle_by_scan(t, dev, tol, hold):
    """The settling rule written as a backward walk over the samples (the reference)."""
    k = len(dev)
    while k > 0 and dev[k - 1] <= tol:
        k -= 1
    if k == 0:
        return t[0]
    return t[k] if len(dev) - k >= hold else math.inf


def test_time_to_settle_equals_a_backward_scan():
    from inputshaping.response import time_to_settle

    rng = np.random.default_rng(5)
    outcomes = set()
    for _ in range(300):
        n = int(rng.integers(1, 40))
        t = np.cumsum(rng.uniform(0.1, 1.0, n))
        dev = rng.uniform(0, 1, n) * np.exp(-rng.uniform(0, 0.6) * np.arange(n))
        tol, hold = rng.uniform(0.05, 0.9), int(rng.integers(1, 6))
        want = _settle_by_scan(t, dev, tol, hold)
        assert time_to_settle(t, dev, tol, hold=hold) == want
        outcomes.add("start" if want == t[0] else "never" if want == math.inf else "middle")
    assert outcomes == {"start", "never", "middle"}  # every branch of the rule was exercised
    # time along axis 0 with one tolerance and hold per column, as the crane metrics call it
    t = np.arange(30) / 10.0
    dev = rng.uniform(0, 1, (30, 7)) * np.exp(-np.arange(30) / 5.0)[:, None]
    tol, hold = rng.uniform(0.01, 0.3, 7), rng.integers(1, 8, 7)
    got = time_to_settle(t, dev, tol, hold=hold, axis=0)
    assert got.tolist() == [_settle_by_scan(t, dev[:, j], tol[j], hold[j]) for j in range(7)]


@pytest.mark.parametrize(("kwargs", "match"), [({"hold": 0}, "hold"),
                                              ({"times": np.arange(3.0)}, "times")])
def test_time_to_settle_bad_input(kwargs, match):
    from inputshaping.response import time_to_settle

    args = {"times": np.arange(5.0), "deviation": np.zeros(5), "settle_tolerance": 0.1} | kwargs
    with pytest.raises(ish.ParameterError, match=match):
        time_to_settle(**args)


@pytest.mark.parametrize(("first", "match"), [(6, "first_inside"), (-1, "first_inside"),
                                              ([0, 7], "first_inside")])
def test_settled_from_bad_index(first, match):
    from inputshaping.response import settled_from

    assert settled_from(np.arange(5.0), 5) == math.inf  # outside at the end: not settled
    with pytest.raises(ish.ParameterError, match=match):
        settled_from(np.arange(5.0), first)
