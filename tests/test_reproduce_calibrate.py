"""reproduce calibrate's oracle study: the bound computed as described, on known cases."""

import math
from pathlib import Path

import numpy as np
import pytest

from inputshaping.calibrate import klipper
from inputshaping.reproduce import calibrate_oracle as co

DATA = Path(__file__).parent / "data" / "klipper-voron"
# two repeats of one session and a file of another day (as tests/test_reproduce.py)
FILES = ("resonances_x_20220919_172212.csv", "resonances_x_20220919_173141.csv",
         "resonances_x_20211217_070942.csv")
A, B = "resonances_x_20220101_100000.csv", "resonances_x_20220101_100500.csv"


def _mode(f0, z=0.05, top=180.0):
    f = np.arange(0.0, top, 0.8)
    return f, 1.0 / ((1 - (f / f0) ** 2) ** 2 + (2 * z * f / f0) ** 2)


def _largest_clean(name, allowances):
    """Independent of the grid: the highest frequency of a type within every allowance.

    A scan on 1 Hz steps, then bisection to 1e-3 Hz above the highest clean point.
    """
    def clean(f):
        s = klipper.klipper_shaper(name, f)
        return all(klipper.remaining_vibration(s, *sp) <= a for sp, a in allowances)

    grid = np.arange(co.LOW, co.HIGH, 1.0)
    ok = [f for f in grid if clean(f)]
    if not ok:
        return None
    lo, hi = ok[-1], min(ok[-1] + 1.0, co.HIGH)
    if clean(hi):
        return hi
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if clean(mid) else (lo, mid)
    return lo


def test_oracle_on_a_single_mode_that_drifts_by_a_known_amount():
    """A at 50 Hz, B the same mode moved 2 % up: the oracle is the largest max_accel of
    Klipper's types within the pick's vibration + 0.1 pp on A and on B, found here by an
    independent scan and bisection of each type's frequency."""
    spectra = {A: _mode(50.0), B: _mode(51.0)}
    printed = {n: (p.name, p.frequency) for n in spectra
               for p in [klipper.klipper_pick(spectra[n]).pick]}
    family = co.Family(0.002)
    result = co.oracle([A, B], printed, spectra, family=family, lp_pairs=0)
    assert [(r["a"], r["b"]) for r in result["session"]] == [(A, B), (B, A)]
    assert result["days"] == []
    for row in result["session"]:
        pick = klipper.klipper_shaper(*printed[row["a"]])
        allowances = [(spectra[n], klipper.remaining_vibration(pick, *spectra[n]) + co.SLACK)
                      for n in (row["a"], row["b"])]
        best = klipper.max_accel(pick)
        for name in klipper.AUTOTUNE_SHAPERS:
            f = _largest_clean(name, allowances)
            if f is not None:
                best = max(best, klipper.max_accel(klipper.klipper_shaper(name, f)))
        expected = best / klipper.max_accel(pick)
        # the grid's points lie in the clean set, and miss the edge by at most one step
        assert row["klipper"] <= expected * (1 + 1e-9)
        assert row["klipper"] >= expected / (1 + family.step) ** 3
        assert math.isnan(row["lp"])
        assert row["both"] == row["klipper"]
    own = {r["a"]: r for r in result["files"]}
    for n in (A, B):
        # more files to be clean on: a smaller bound
        assert 1.0 <= own[n]["all_files"] <= own[n]["own_file"]


def test_the_grid_reads_a_stretched_spectrum_off_its_own_shift():
    """Stretching the spectrum's frequencies by (1 + step)^j moves every grid shaper's
    vibration by j grid points (eq. (1) depends on f t only): what held() relies on."""
    family = co.Family(0.005)
    f, p = _mode(60.0, top=170.0)
    j = 7
    moved = family.vibration((f * (1 + family.step) ** j, p))
    here = family.vibration((f, p))
    np.testing.assert_allclose(moved[:, j:], here[:, :-j], rtol=1e-9, atol=1e-12)


def test_held_is_the_worst_stretch_against_the_reference():
    rng = np.random.default_rng(3)
    vib = rng.uniform(0.0, 0.02, (5, 40))
    ref = rng.uniform(0.0, 0.02, 7)                        # stretches j = -3..3
    ok = co.held(vib, ref)
    for k in range(5):
        for i in range(40):
            want = all(0 <= i - j < 40 and vib[k, i - j] <= ref[j + 3] + co.SLACK
                       for j in range(-3, 4))
            assert ok[k, i] == want
    assert np.array_equal(co.held(vib, ref[3:4]), vib <= ref[3] + co.SLACK)


@pytest.fixture(scope="module")
def real():
    from inputshaping.measurements import read_resonances

    rows = {}
    with (DATA / "klipper_calibrate_shaper.tsv").open() as fh:
        head = fh.readline().rstrip("\n").split("\t")
        for line in fh:
            r = dict(zip(head, line.rstrip("\n").split("\t"), strict=True))
            rows[r["file"]] = r
    printed = {n: (rows[n]["recommended"], float(rows[n]["rec_hz"])) for n in FILES}
    spectra = {}
    for n in FILES:
        d = read_resonances(DATA / n)
        spectra[n] = klipper.checked_spectrum(d.frequency, d.spectrum)
    return printed, spectra


def test_quick_study_on_three_real_files(real):
    from inputshaping.reproduce.calibrate import _oracle_claims, pairs

    printed, spectra = real
    out = co.study(list(FILES), printed, spectra, quick=True)
    orc = out["oracle"]
    ps = pairs(list(FILES))
    assert len(orc["session"]) == len(ps["session"]) == 2
    assert len(orc["days"]) == len(ps["days"]) == 4
    ran = [r for r in orc["session"] + orc["days"] if not math.isnan(r["lp"])]
    assert len(ran) == 1                                   # quick: one LP pair
    for r in orc["session"] + orc["days"]:
        assert r["klipper"] >= 1.0
        assert r["both"] >= r["klipper"]
    for row in out["loso"]:
        assert 0.0 <= row["own_clean"] <= 1.0
        assert row["ratio_median"] >= 1.0 - 1e-12
    agg = out["oracle_rows"][-1]
    assert agg["pairs"] == "files"
    assert agg["taken"] <= 1                               # quick: one file has its LP
    assert agg["median"] >= 1.0
    claims = _oracle_claims(out)
    assert any("+10 % max_accel reachable" in c.claim for c in claims)
    assert {c.kind for c in claims} == {"finding"}
    assert "| policy |" in "\n".join(co.lines(out))


def test_the_policies_start_from_klippers_pick(real):
    from inputshaping.reproduce.calibrate import pairs

    printed, spectra = real
    family = co.Family(co.QUICK_STEP)
    vib = family.of(spectra)
    names = list(FILES)
    raised = co._policy_choices("raise", names, printed, spectra, family=family, vib=vib,
                                own_lp={})
    assert raised[0.0] == {n: printed[n] for n in names}
    drift = co._policy_choices("drift", names, printed, spectra, family=family, vib=vib,
                               own_lp={})
    for s, chosen in drift.items():
        for n in names:
            # the choice holds the pick's vibration + 0.1 pp on A's own spectrum
            assert klipper.remaining_vibration(klipper.klipper_shaper(*chosen[n]),
                                               *spectra[n]) <= klipper.remaining_vibration(
                klipper.klipper_shaper(*printed[n]), *spectra[n]) + co.SLACK + 1e-12, s
    n = FILES[0]
    pick = klipper.klipper_shaper(*printed[n])
    lp = co._own_lp((spectra[n], klipper.remaining_vibration(pick, *spectra[n]) + 0.99 * co.SLACK,
                     1.0 / klipper.fit_family("mzv", *spectra[n]).frequency))
    with_lp = co._policy_choices("drift+LP", names, printed, spectra, family=family, vib=vib,
                                 own_lp={n: lp})
    for s, chosen in with_lp.items():
        if chosen[n] == ("LP", n):
            # taken only where it holds the drift condition: the pick's + 0.1 pp over +-s
            m = family.steps(s)
            assert np.all(co.pick_stretched(lp, spectra[n], family, m)
                          <= co.pick_stretched(pick, spectra[n], family, m) + co.SLACK)
            assert klipper.max_accel(lp) > klipper.max_accel(pick)
        else:
            assert chosen[n] == drift[s][n]
    result = co.loso(names, printed, spectra, family=family, own_lp={n: lp})
    assert set(result) == {"drift", "raise", "drift+LP"}
    ps = {k: len(v) for k, v in pairs(names).items()}
    for d in result.values():
        assert len(d["session"]) == ps["session"]
        assert len(d["days"]) == ps["days"]
        assert len(d["ratio"]) == len(names)
