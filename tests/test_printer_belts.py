"""compare_belts: paired peaks, differences with intervals, a verdict that holds its rate."""

import itertools
import json

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.cli import main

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
                                     "frequency_difference_interval", "significant"}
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
