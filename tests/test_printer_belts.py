"""compare_belts: paired peaks, differences with intervals, a verdict that holds its rate."""

import itertools
import json
import math
import re

import numpy as np
import pytest
from scipy import special

import inputshaping as ish
from inputshaping.cli import main
from inputshaping.identify import Mode, Modes, run_to_run_se
from inputshaping.reproduce.printer_claims import rate_interval

# small spectra (20-85 Hz) keep the many identifications fast
SPECTRUM = {"max_frequency": 90.0, "averages": 16}
OPTIONS = {"modes": 1, "frequency_range": (20.0, 85.0)}
N_SEEDS = 60


@pytest.fixture(scope="module")
def same_belt():
    """One belt (50 Hz, damping 0.05) measured N_SEEDS times, identified."""
    return [ish.identify(ish.synthetic_resonances([(50.0, 0.05)], seed=s, **SPECTRUM),
                         **OPTIONS) for s in range(N_SEEDS)]


def test_two_hertz_at_fifty_is_flagged(same_belt):
    for s in range(8):
        b = ish.synthetic_resonances([(52.0, 0.05)], seed=1000 + s, **SPECTRUM)
        cmp = ish.compare_belts(same_belt[s], b, options=OPTIONS, run_to_run=False)
        (pair,) = cmp.pairs
        lo = pair.frequency_difference_interval[0]
        assert pair.significant
        assert cmp.differ
        assert lo > 0
        assert "real difference" in cmp.verdict
        assert abs(pair.frequency_difference - 2.0) < 1.0


def test_repeats_of_one_belt_are_flagged_at_most_at_the_rate_claimed(same_belt):
    pairs = list(itertools.combinations(range(N_SEEDS), 2))
    flags = [ish.compare_belts(same_belt[i], same_belt[j], run_to_run=False).differ
             for i, j in pairs]
    rate = float(np.mean(flags))
    # 1770 comparisons of 60 repeats: the 5 % claimed, within the estimate's spread
    assert rate <= 0.075, rate
    covered = [abs(ish.compare_belts(same_belt[i], same_belt[j]).pairs[0].amplitude_ratio_db)
               <= 1.96 * ish.compare_belts(same_belt[i], same_belt[j]).pairs[0]
               .amplitude_ratio_db_se for i, j in pairs[:300]]
    assert np.mean(covered) >= 0.92


def test_the_quantile_is_t_on_the_dof_of_identify_s_two_fits(same_belt):
    # identify's intervals use t on the fit's effective dof (about 25 here): the difference's
    # interval must use t on their Welch-Satterthwaite dof, not the normal quantile
    a, b = same_belt[0], same_belt[1]
    nu = [m.modes[0].frequency_dof for m in (a, b)]
    # the dof identify states in words is the one it hands over
    assert [round(v) for v in nu] == [int(re.search(r"t quantile on (\d+) dof", m.uncertainty)
                                          .group(1)) for m in (a, b)]
    (pair,) = ish.compare_belts(a, b, run_to_run=False).pairs
    sa, sb = a.modes[0].frequency_se, b.modes[0].frequency_se
    ws = (sa**2 + sb**2) ** 2 / (sa**4 / nu[0] + sb**4 / nu[1])
    assert 20 < ws < 80
    assert pair.frequency_difference_dof == pytest.approx(ws, rel=0.05)
    lo, hi = pair.frequency_difference_interval
    half = (hi - lo) / 2
    assert half / pair.frequency_difference_se == pytest.approx(
        special.stdtrit(pair.frequency_difference_dof, 0.975), rel=1e-9)
    t = abs(pair.frequency_difference) / pair.frequency_difference_se
    assert pair.p_value == pytest.approx(2 * special.stdtr(pair.frequency_difference_dof, -t))
    # the run-to-run term is a known variance: more dof, the same statistical part
    (wide,) = ish.compare_belts(a, b).pairs
    assert wide.frequency_difference_dof > 10 * pair.frequency_difference_dof


X = np.linspace(20.0, 85.0, 131)


def _belt(freqs, rng, se=0.3, dof=25.0):
    """A simulated identification: each frequency N(f, se²), its SE from chi² on `dof`, the
    interval built as identify builds it (t on the log scale, run-to-run term in quadrature)."""
    p = 0.975
    tq, zq = special.stdtrit(dof, p), special.ndtri(p)
    modes = []
    for f0 in freqs:
        f = f0 + se * rng.standard_normal()
        s = se * math.sqrt(rng.chisquare(dof) / dof)
        lo, hi = f * math.exp(-tq * s / f), f * math.exp(tq * s / f)
        drift = zq * run_to_run_se(f)
        modes.append(Mode(frequency=f, damping=0.05, frequency_se=s, damping_se=0.005,
                          frequency_interval=(f - math.hypot(f - lo, drift),
                                              f + math.hypot(hi - f, drift)),
                          damping_interval=(0.04, 0.06), amplitude=1.0, residual=0.2,
                          method="spectrum", quality="clean peak", cross_check=0.05,
                          frequency_dof=dof))
    return Modes(modes=tuple(modes), method="spectrum", uncertainty="simulated",
                 confidence=0.95, criterion={}, x=X, y=np.ones_like(X), fitted=np.ones_like(X),
                 sources=("simulated",))


def test_the_five_percent_is_per_comparison_over_its_pairs():
    # two pairs per comparison: without a family-wise correction repeats would be flagged at
    # 1 - 0.95² = 9.75 %; Bonferroni keeps the comparison's rate at most 5 %
    rng = np.random.default_rng(22)
    n = 2000
    cmps = [ish.compare_belts(_belt((50.0, 70.0), rng), _belt((50.0, 70.0), rng),
                              run_to_run=False) for _ in range(n)]
    assert all(len(c.pairs) == 2 for c in cmps)
    hits = sum(c.differ for c in cmps)
    lo, hi = rate_interval(hits, n)
    assert lo <= 0.05, (hits, lo, hi)
    assert hi < 0.0975, (hits, lo, hi)
    half = np.diff(cmps[0].pairs[0].frequency_difference_interval)[0] / 2
    p = cmps[0].pairs[0]
    assert half / p.frequency_difference_se == pytest.approx(
        special.stdtrit(p.frequency_difference_dof, 1 - 0.05 / 4))
    assert "over its 2 pairs" in cmps[0].verdict
    # one pair: the plain test, 5 % within its Clopper-Pearson interval
    hits = sum(ish.compare_belts(_belt((50.0,), rng), _belt((50.0,), rng),
                                 run_to_run=False).differ for _ in range(n))
    lo, hi = rate_interval(hits, n)
    assert lo <= 0.05 <= hi, (hits, lo, hi)


def test_run_to_run_repeatability_needs_a_larger_difference(same_belt):
    # identify's 2.5 % run-to-run term: 2 Hz at 50 Hz is within what repeats show, 5 Hz is not
    near = ish.synthetic_resonances([(52.0, 0.05)], seed=2000, **SPECTRUM)
    far = ish.synthetic_resonances([(55.0, 0.05)], seed=2001, **SPECTRUM)
    assert not ish.compare_belts(same_belt[0], near, options=OPTIONS).differ
    assert ish.compare_belts(same_belt[0], far, options=OPTIONS).differ
    assert ish.compare_belts(same_belt[0], near, options=OPTIONS, run_to_run=False).differ


def test_unpaired_modes_and_the_verdict_say_so():
    a = ish.synthetic_resonances([(50.0, 0.05), (90.0, 0.04, 0.5)], seed=1)
    b = ish.synthetic_resonances([(50.0, 0.05)], seed=2)
    cmp = ish.compare_belts(a, b, options={"max_modes": 2})
    assert [belt for belt, _ in cmp.unpaired] == ["a"]
    assert "without a partner" in cmp.verdict
    data = cmp.to_dict()
    assert set(data["pairs"][0]) >= {"a", "b", "frequency_difference",
                                     "frequency_difference_interval", "significant",
                                     "frequency_difference_dof", "p_value"}
    json.dumps(data)


@pytest.mark.parametrize(("kwargs", "match"), [({"confidence": 1.5}, "confidence"),
                                               ({"pair_tolerance": 0.0}, "pair_tolerance")])
def test_bad_options_are_named(same_belt, kwargs, match):
    with pytest.raises(ish.ParameterError, match=match):
        ish.compare_belts(same_belt[0], same_belt[1], **kwargs)


def test_cli_json_and_figure(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    ish.synthetic_resonances([(50.0, 0.05)], seed=1, path=a)
    ish.synthetic_resonances([(52.0, 0.05)], seed=2, path=b)
    code = main(["compare-belts", str(a), str(b), "--modes", "1", "--spectral-only", "--json",
                 "-o", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads(captured.out)
    assert data["differ"] is True
    assert data["pairs"][0]["significant"] is True
    assert (tmp_path / "out" / "belts.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "out" / "belts.json").read_text()) == data
