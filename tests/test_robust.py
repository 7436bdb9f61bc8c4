import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import inputshaping as ish

F, Z = 4.0, 0.03


@pytest.fixture(scope="module")
def box_result():
    return ish.robust((3.0, 7.0), (0.01, 0.06), 0.05)


def _dense_humps(shaper, along):
    """Hump heights by brute force: V on a very fine grid between the design zeros."""
    d = shaper.design
    fn, zn = d["frequency"], d["damping"]
    zeros = np.array(d["zeros"]) / fn
    heights = []
    for lo, hi in itertools.pairwise(zeros):
        s = np.linspace(lo, hi, 40001)
        z = s * zn if along == "diagonal" else np.full_like(s, zn)
        heights.append(ish.residual_vibration(shaper, s * fn, z).max())
    return np.array(heights)


@pytest.mark.parametrize("damping", [0.0, 0.03, 0.1])
@pytest.mark.parametrize("humps", [1, 2, 3, 4])
def test_cv_zero_at_every_component(humps, damping):
    s = ish.cv(F, damping, humps, 0.05)
    comps = s.design["components"]
    assert len(comps) == {1: 2, 2: 3, 3: 4, 4: 5}[humps]
    for c in comps:
        assert float(ish.residual_vibration(s, c["frequency"], c["damping"])) < 1e-12
    # the component design points are the scaled copies of Table 1, symmetric around nominal
    scales = np.array([c["frequency"] for c in comps]) / F
    np.testing.assert_allclose(scales + scales[::-1], 2.0)
    np.testing.assert_allclose([c["damping"] for c in comps], scales * damping, atol=1e-15)
    k = s.design["k"]
    assert isinstance(k, tuple)
    assert len(k) == (1 if humps <= 2 else 2)
    assert s.amplitudes.sum() == pytest.approx(1.0)
    assert np.all(s.amplitudes > 0)


@pytest.mark.parametrize("along", ["diagonal", "frequency"])
@pytest.mark.parametrize("humps", [1, 2, 3, 4])
def test_cv_humps_equal_vtol(humps, along):
    vtol = 0.05
    s = ish.cv(F, Z, humps, vtol, along=along)
    reported = np.array(s.design["hump_heights"])
    dense = _dense_humps(s, along)
    np.testing.assert_allclose(dense, reported, atol=1e-6)
    targets = [0] if humps <= 2 else [0, 1]
    np.testing.assert_allclose(reported[targets], vtol, atol=1e-6)
    assert s.design["residual"] < 1e-6
    # the other humps (all on the high-frequency side) stay below the tolerance
    rest = np.delete(reported, targets)
    assert np.all(rest < vtol)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.2, 80.0), st.one_of(st.just(0.0), st.floats(0.0, 0.25)),
       st.floats(0.01, 0.15), st.integers(1, 4))
def test_cv_property_diagonal(f, z, vtol, humps):
    s = ish.cv(f, z, humps, vtol)
    for c in s.design["components"]:
        assert float(ish.residual_vibration(s, c["frequency"], c["damping"])) < 1e-10
    heights = np.array(s.design["hump_heights"])
    targets = [0] if humps <= 2 else [0, 1]
    np.testing.assert_allclose(heights[targets], vtol, atol=1e-9)
    zeros = np.array(s.design["zeros"]) / f
    assert np.all(np.diff(zeros) > 0)
    # every reported hump lies between its zeros and is the maximum there (coarse check)
    loc = np.array(s.design["hump_frequencies"]) / f
    assert np.all((zeros[:-1] < loc) & (loc < zeros[1:]))
    for lo, hi, h in zip(zeros[:-1], zeros[1:], heights, strict=True):
        grid = np.linspace(lo, hi, 2001)
        assert ish.residual_vibration(s, grid * f, grid * z).max() <= h + 1e-9


def test_cv_sensitivity_is_product_of_factors():
    s = ish.cv(F, Z, 3, 0.05)
    rng = np.random.default_rng(1)
    f = rng.uniform(0, 2 * F, 300)
    z = rng.uniform(0, 2 * Z, 300)
    product = np.ones_like(f)
    for c in s.design["components"]:
        product *= ish.residual_vibration(ish.zv(c["frequency"], c["damping"]), f, z)
    np.testing.assert_allclose(ish.residual_vibration(s, f, z), product, rtol=1e-9, atol=1e-14)


def test_cv_k_independent_of_frequency_and_matches_undamped_closed_form():
    # undamped 1-hump: V(s) = |cos(pi s / (2 (1 - k)))| |cos(pi s / (2 (1 + k)))|
    k = ish.cv(1.0, 0.0, 1, 0.05).design["k"][0]
    s = np.linspace(1 - k, 1 + k, 200001)
    v = np.abs(np.cos(np.pi * s / (2 * (1 - k))) * np.cos(np.pi * s / (2 * (1 + k))))
    assert v.max() == pytest.approx(0.05, abs=1e-8)
    assert ish.cv(37.0, 0.0, 1, 0.05).design["k"][0] == pytest.approx(k, rel=1e-9)
    assert ish.cv(2.0, Z, 3).design["k"] == pytest.approx(ish.cv(9.0, Z, 3).design["k"],
                                                          rel=1e-8)


def test_cv_larger_vtol_wider_spacing():
    ks = [ish.cv(F, Z, 1, v).design["k"][0] for v in (0.01, 0.05, 0.2)]
    assert ks[0] < ks[1] < ks[2]


def test_cv_frequency_option_differs_when_damped():
    diag = ish.cv(F, 0.1, 1, 0.05)
    freq = ish.cv(F, 0.1, 1, 0.05, along="frequency")
    assert freq.design["along"] == "frequency"
    assert diag.design["k"][0] != pytest.approx(freq.design["k"][0], rel=1e-6)
    assert set(freq.design["zero_dampings"]) == {0.1}


def test_cv_json_roundtrip(tmp_path):
    s = ish.cv(F, Z, 4)
    ish.save(s, tmp_path / "cv.json")
    back = ish.load(tmp_path / "cv.json")
    np.testing.assert_array_equal(back.times, s.times)
    assert back.design["k"] == list(s.design["k"])


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"humps": 0}, ish.ParameterError, "humps must be in 1..4"),
    ({"humps": 5}, ish.ParameterError, "humps must be in 1..4"),
    ({"humps": 1.5}, ish.ParameterError, "humps must be an integer"),
    ({"vtol": 0.0}, ish.ParameterError, "vtol must be in"),
    ({"vtol": 0.99}, ish.DesignError, "not reached"),
    ({"humps": 3, "vtol": 0.9}, ish.DesignError, "no 3-hump CV"),
    ({"damping": 1.0}, ish.ParameterError, "damping must be in"),
    ({"frequency": -1.0}, ish.ParameterError, "frequency must be > 0"),
    ({"along": "damping"}, ish.ParameterError, "along must be one of"),
])
def test_cv_bad_input(kwargs, error, match):
    args = {"frequency": F, "damping": Z, "humps": 1, "vtol": 0.05, **kwargs}
    with pytest.raises(error, match=match):
        ish.cv(**args)


def test_cv_unknown_keyword():
    with pytest.raises(TypeError):
        ish.cv(F, Z, hump=2)


def test_robust_meets_box_on_independent_dense_grid(box_result):
    r = box_result
    assert r.meets
    assert r.definition == "eq1"
    f, z = np.meshgrid(np.linspace(3, 7, 1201), np.linspace(0.01, 0.06, 41), indexing="ij")
    v = ish.residual_vibration(r.shaper, f, z, definition="eq1")
    assert v.max() <= 0.05 * (1 + 1e-6)
    assert r.max_residual <= 0.05
    assert r.duration <= r.lp_duration * (1 + 1e-9)  # the polish never lengthens the LP's
    assert np.all(r.shaper.amplitudes >= 0)
    assert r.shaper.amplitudes.sum() == pytest.approx(1.0)
    assert r.shaper.design["meets"] is True
    assert "shortest shaper found" in r.message


def test_robust_shorter_than_every_named_shaper_that_meets(box_result):
    r = box_result
    names = {c.name for c in r.candidates}
    assert names == {"MZV", "ZVD", "ZVDD", "EI", "EI2", "EI3", "CV", "CV2", "CV3", "CV4"}
    meeting = [c for c in r.candidates if c.meets]
    assert meeting, "CV4 placed at its best spans 3-7 Hz"
    for c in meeting:
        assert r.duration < c.duration
        assert float(ish.residual_vibration(c.shaper, 5.0, 0.03)) <= 0.05
    for c in r.candidates:
        assert c.meets == (c.max_residual <= 0.05)
    # a ZVD cannot cover a 2.3:1 frequency range at 5 %
    assert not next(c for c in r.candidates if c.name == "ZVD").meets


def test_robust_two_boxes():
    r = ish.robust([(2.0, 3.0), (9.0, 12.0)], [(0.0, 0.02), (0.02, 0.05)], 0.05,
                   candidates=False)
    assert r.meets
    assert len(r.boxes) == 2
    for (f0, f1), (z0, z1) in [((2, 3), (0, 0.02)), ((9, 12), (0.02, 0.05))]:
        f, z = np.meshgrid(np.linspace(f0, f1, 501), np.linspace(z0, z1, 21), indexing="ij")
        assert ish.residual_vibration(r.shaper, f, z).max() <= 0.05 * (1 + 1e-6)


def test_robust_single_point_is_short():
    r = ish.robust((4.0, 4.0), (0.03, 0.03), 0.05, candidates=False)
    assert r.meets
    # a point needs at most the ZV's half period; allowing 5 % makes it shorter
    assert r.duration <= ish.zv(4.0, 0.03).duration


def test_robust_reports_when_nothing_meets():
    r = ish.robust((0.0, 5.0), (0.0, 0.05), 0.05, candidates=False)
    assert not r.meets
    assert r.max_residual == pytest.approx(1.0)
    assert "NO shaper meets the box" in r.message
    assert "0 Hz" in r.message
    assert r.shaper.design["meets"] is False
    assert math.isnan(r.lp_duration)


@pytest.mark.parametrize(("args", "match"), [
    (((5.0, 3.0), (0.0, 0.1)), "frequency_range"),
    (((3.0, 5.0), (0.1, 1.0)), "damping_range"),
    (([(3.0, 5.0), (8, 9)], [(0, 0.1)] * 3), "one pair per box"),
    (((0.0, 0.0), (0.0, 0.1)), "reach above 0 Hz"),
    (((3.0, 5.0), (0.0, 0.1), 1.5), "vtol"),
])
def test_robust_bad_input(args, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.robust(*args)


def test_robust_too_short_is_reported():
    r = ish.robust((3.0, 7.0), (0.01, 0.06), 0.05, max_duration=0.2, candidates=False)
    assert not r.meets
    assert r.max_residual > 0.05
    assert "NO shaper meets the box: within 0.2 s" in r.message
    # the best effort it returns really has the worst V it reports
    f, z = np.meshgrid(np.linspace(3, 7, 801), np.linspace(0.01, 0.06, 11), indexing="ij")
    assert ish.residual_vibration(r.shaper, f, z).max() <= r.max_residual * (1 + 1e-6)


def test_robust_plot(box_result, tmp_path):
    from inputshaping import plot

    path = tmp_path / "box.png"
    plot.save_figure(lambda ax: box_result.plot(ax=ax), path)
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_cv_vtol_below_the_smallest_hump_is_a_design_error():
    with pytest.raises(ish.DesignError, match=r"vtol=1e-12 is below the smallest hump"):
        ish.cv(4.0, 0.0, 1, 1e-12)


@pytest.mark.parametrize(("args", "match"), [
    (((0.5, 50.0), (0.0, 0.0), 0.05), "a ratio of 100; robust handles at most 25"),
    (([(1.0, 2.0), (100.0, 200.0)], (0.0, 0.0), 0.05), "a ratio of 200"),
    (((3.0, 5.0), (0.0, 0.0), 1e-12), r"vtol must be in \[1e-06, 1\) for robust"),
])
def test_robust_refuses_problems_that_would_take_minutes(args, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.robust(*args, candidates=False)


@pytest.fixture(scope="module")
def ratio_result():
    return ish.robust((3.0, 7.0), (0.01, 0.06), 0.05, definition="ratio")


def test_robust_ratio_definition_holds_on_an_independent_grid(ratio_result, box_result):
    r = ratio_result
    assert r.meets
    assert r.definition == "ratio"
    assert r.shaper.design["definition"] == "ratio"
    assert "(ratio)" in r.message
    f, z = np.meshgrid(np.linspace(3, 7, 1201), np.linspace(0.01, 0.06, 41), indexing="ij")
    v = ish.residual_vibration(r.shaper, f, z, definition="ratio")
    assert v.max() <= 0.05 * (1 + 1e-6)
    assert r.max_residual == pytest.approx(v.max(), rel=1e-3)
    # |H(p)| = exp(z w t_n) V_eq1 > V_eq1 on a damped box: holding it needs a longer shaper,
    # and the eq. (1) design does not keep the ratio inside the tolerance
    assert r.duration > box_result.duration
    assert ish.residual_vibration(box_result.shaper, f, z, definition="ratio").max() > 0.05


def test_robust_candidates_say_their_definition(ratio_result):
    assert {c.definition for c in ratio_result.candidates} == {"ratio"}
    f, z = np.meshgrid(np.linspace(3, 7, 401), np.linspace(0.01, 0.06, 11), indexing="ij")
    for c in ratio_result.candidates:
        assert c.to_dict()["definition"] == "ratio"
        if c.shaper is not None:
            v = ish.residual_vibration(c.shaper, f, z, definition="ratio").max()
            # the candidate's worst V is the ratio's (the dense check can only find more)
            assert v <= c.max_residual * (1 + 1e-6)
            assert c.meets == (c.max_residual <= 0.05)


def test_robust_definitions_agree_undamped():
    a = ish.robust((3.0, 7.0), (0.0, 0.0), 0.05, candidates=False)
    b = ish.robust((3.0, 7.0), (0.0, 0.0), 0.05, candidates=False, definition="ratio")
    assert b.duration == pytest.approx(a.duration, rel=1e-6)


def test_robust_bad_definition():
    with pytest.raises(ish.ParameterError, match="definition"):
        ish.robust((3.0, 7.0), definition="auto")


@pytest.mark.parametrize("negative", [False, True])
def test_robust_lp_matches_scipy_linprog(negative):
    # robust's programs go through highspy with presolve off: the same optimum as linprog's
    import importlib

    from scipy.optimize import linprog

    robust = importlib.import_module("inputshaping.robust")
    f, z = np.meshgrid(np.linspace(3.0, 7.0, 9), [0.01, 0.06], indexing="ij")
    poles = robust._poles(f.ravel(), z.ravel())
    duration, n = 0.3, 40
    gamma, t, a = robust._lp(poles, duration, n, "eq1", negative)
    e = robust._terms(poles, t, duration, "eq1")
    theta = 2 * math.pi * np.arange(robust._POLYGON) / robust._POLYGON
    rows = (np.cos(theta)[:, None, None] * e.real
            + np.sin(theta)[:, None, None] * e.imag).reshape(-1, t.size)
    a_ub = np.hstack([rows, np.full((rows.shape[0], 1), -math.cos(math.pi / robust._POLYGON))])
    b_ub = np.zeros(rows.shape[0])
    bounds = [(None if negative else 0.0, None)] * (t.size - 1) + [(robust._LAST_IMPULSE, None),
                                                                  (0.0, None)]
    if negative:
        partial = np.hstack([np.tril(np.ones((t.size, t.size))), np.zeros((t.size, 1))])
        a_ub = np.vstack([a_ub, partial, -partial])
        b_ub = np.concatenate([b_ub, np.ones(t.size), np.zeros(t.size)])
    ref = linprog(np.r_[np.zeros(t.size), 1.0], A_ub=a_ub, b_ub=b_ub,
                  A_eq=np.r_[np.ones(t.size), 0.0][None, :], b_eq=[1.0], bounds=bounds,
                  method="highs")
    assert ref.status == 0
    assert gamma == pytest.approx(ref.fun, rel=1e-6, abs=1e-9)
    # the polygon rows join as they bind; started from a longer program's directions, the
    # same optimum
    seed = {}
    robust._lp(poles, 1.2 * duration, n, "eq1", negative, seed=seed)
    assert seed
    seeded, _, _ = robust._lp(poles, duration, n, "eq1", negative, seed=seed)
    assert seeded == pytest.approx(ref.fun, rel=1e-6, abs=1e-9)
    assert a.sum() == pytest.approx(1.0)
    # the amplitudes found meet every row of the program with the bound found
    bound = gamma * math.cos(math.pi / robust._POLYGON)
    assert (a_ub[:rows.shape[0], :-1] @ a).max() <= bound + 1e-7
    if negative:
        assert np.all(np.cumsum(a) >= -1e-12)
        assert np.all(np.cumsum(a) <= 1 + 1e-12)
