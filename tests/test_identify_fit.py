"""identify's peak fit (inputshaping._lsq) against scipy.optimize.least_squares, the reference.

Both are the trust-region reflective method with exact subproblems and the Jacobian's column
scaling, with the same products in the same memory layout: with numpy and scipy on one OpenBLAS
they take the same iterates to the last bit (checked on the 44 shared files and the synthetic
cases here). The tests ask less, what any BLAS must give: every fit lands on the same
parameters to a small fraction of their standard errors (the precision the fit stops at) and
identify reports the same modes.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize

import inputshaping as ish
from inputshaping import _lsq, _peaks
from sizes import FULL

DATA = Path(__file__).parent / "data" / "klipper-voron"
# the fit stops at ftol = xtol = 1e-6: its parameters are then within ~1 % of their standard
# errors of the optimum; two solvers stopping there agree to a few times that
SE_TOL = 0.05


def scipy_least_squares(fun, jac, x0, lower, upper, *, max_nfev, ftol, xtol):
    return optimize.least_squares(fun, x0, bounds=(lower, upper), jac=jac, x_scale="jac",
                                  method="trf", max_nfev=max_nfev, ftol=ftol, xtol=xtol).x


def standard_errors(theta, f, logp, smear):
    J = _peaks.jacobian(theta, f, smear)
    r = _peaks.log_model(theta, f, smear) - logp
    s2 = r @ r / max(f.size - theta.size, 1)
    return np.sqrt(np.maximum(np.diag(np.linalg.pinv(J.T @ J)), 0.0) * s2)


def synthetic(seed):
    """A Klipper-like log PSD (0.2 Hz bins, Welch-smeared) of 1-3 modes with log-normal noise."""
    rng = np.random.default_rng(seed)
    n_modes = int(rng.integers(1, 4))
    f = np.arange(10.0, 130.0, 0.2)
    modes = np.sort(rng.uniform(25.0, 110.0, n_modes))
    theta = [rng.uniform(-1, 1), rng.uniform(1.5, 2.5), rng.uniform(-6, -3)]
    for fk in modes:
        theta += [math.log(fk), math.log(rng.uniform(0.03, 0.15)), rng.uniform(0.3, 1.5)]
    smear = _peaks.kernel(0.2, 1024)
    logp = _peaks.log_model(np.array(theta), f, smear) + rng.normal(0, rng.uniform(0.05, 0.3),
                                                                    f.size)
    return f, logp, smear


# make test: 16 spectra (1 to 3 modes, about 80 fits: steps cut at the bounds and reflected
# off them, gradient steps included); make test-full: 64
@pytest.mark.parametrize("seed", range(64 if FULL else 16))
def test_each_order_fits_the_same_parameters_as_scipy(seed, monkeypatch):
    f, logp, smear = synthetic(seed)
    ours = _peaks.fit_orders(f, logp, 3, (10.0, 130.0), smear=smear)
    monkeypatch.setattr(_peaks, "least_squares", scipy_least_squares)
    ref = _peaks.fit_orders(f, logp, 3, (10.0, 130.0), smear=smear)
    assert len(ours) == len(ref)
    for (th, bic), (th_ref, bic_ref) in zip(ours, ref, strict=True):
        se = standard_errors(th_ref, f, logp, smear)
        modes = slice(_peaks.N_GLOBAL, None)
        assert np.all(np.abs(th - th_ref)[modes] <= SE_TOL * se[modes]), (th, th_ref, se)
        assert bic == pytest.approx(bic_ref, abs=1e-3)


def test_bounds_hold_and_an_active_bound_is_found():
    # a line through three points fitted with its slope bounded below the true slope: the
    # solution sits on the bound, inside the box, as scipy's does
    x = np.linspace(0.0, 1.0, 20)
    y = 3.0 * x + 1.0

    def fun(p):
        return p[0] * x + p[1] - y

    def jac(p):
        return np.column_stack([x, np.ones_like(x)])

    lo, hi = np.array([-5.0, -5.0]), np.array([2.0, 5.0])
    p = _lsq.least_squares(fun, jac, np.array([0.0, 0.0]), lo, hi)
    ref = scipy_least_squares(fun, jac, np.array([0.0, 0.0]), lo, hi, max_nfev=100,
                              ftol=1e-8, xtol=1e-8)
    assert np.all((p > lo) & (p < hi))
    assert p == pytest.approx(ref, abs=1e-7)
    assert p[0] == pytest.approx(2.0, abs=1e-7)


@pytest.mark.parametrize("x0", [-8.0, -3.0, 0.0, 0.5])
def test_a_non_finite_trial_point_shrinks_the_step(x0):
    # log(1 - p) is nan beyond p = 1, inside the box: the first long steps land there, the
    # solver must back off and converge as scipy's does
    def fun(p):
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.array([np.log(1.0 - p[0]) - math.log(0.01)])

    def jac(p):
        return np.array([[-1.0 / (1.0 - p[0])]])

    lo, hi = np.array([-10.0]), np.array([10.0])
    p = _lsq.least_squares(fun, jac, np.array([x0]), lo, hi)
    ref = scipy_least_squares(fun, jac, np.array([x0]), lo, hi, max_nfev=100, ftol=1e-8,
                              xtol=1e-8)
    assert p[0] == pytest.approx(0.99, abs=1e-9)
    assert p == pytest.approx(ref, abs=1e-12)


def test_identify_gives_the_same_modes_as_with_scipy_on_the_shared_files(monkeypatch):
    # make test: every 4th of the 44 files (both axes, all sessions, the multi-peaked December
    # 2021 ones included: 3 s); make test-full: all 44 (14 s)
    files = sorted(DATA.glob("resonances_*.csv"))
    assert len(files) == 44
    files = files if FULL else files[::4]
    ours = [ish.identify(p) for p in files]
    monkeypatch.setattr(_peaks, "least_squares", scipy_least_squares)
    for path, got in zip(files, ours, strict=True):
        ref = ish.identify(path)
        assert [m.quality for m in got.modes] == [m.quality for m in ref.modes], path.name
        for m, r in zip(got.modes, ref.modes, strict=True):
            assert abs(m.frequency - r.frequency) <= SE_TOL * r.frequency_se, path.name
            assert m.frequency_interval == pytest.approx(r.frequency_interval, rel=1e-4)
            if math.isfinite(r.damping):
                assert abs(m.damping - r.damping) <= SE_TOL * r.damping_se, path.name
            assert m.damping_interval == pytest.approx(r.damping_interval, rel=1e-2, abs=1e-6)
            assert m.amplitude == pytest.approx(r.amplitude, rel=1e-2)
