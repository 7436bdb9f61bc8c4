"""`reproduce families`: its rows and claims, on the pieces it calls at a cheap mode."""

import copy

import pytest

import inputshaping as ish
from inputshaping.calibrate.firmwares import max_accel
from inputshaping.firmware import fit_firmware
from inputshaping.reproduce import families

F0, Z0 = 40.0, 0.05
BOX = ((0.95 * F0, 1.05 * F0), (0.5 * Z0, 1.5 * Z0))


@pytest.fixture(scope="module")
def pieces():
    robust = ish.robust(*BOX, 0.05, candidates=False).shaper
    negative = families._named(ish.robust(*BOX, 0.05, candidates=False, negative=True).shaper,
                               "ROBUST-NEG")
    ours = ish.smoother_for_box(*BOX)
    designs = [("impulse", ish.zv(F0, Z0)), ("negative", ish.um_zv(F0, Z0)),
               ("robust LP", robust), ("robust LP", negative), ("our smoother", ours)]
    rows = [families._row(fam, s, F0, Z0, BOX, second=2.6 * F0) for fam, s in designs]
    by = {r["name"]: r for r in rows}
    # Kalico's smoothers at their shortest smoothing time meeting the box (smoother_for_box
    # placed each): the rows the reproduction makes of them, by duration
    kalico = [{"duration_ms": 1e3 * t} for t in ours.design["published"].values()
              if t is not None]
    fit = fit_firmware(robust, "rrf", box=BOX)
    return by, kalico, {"impulses": fit.shaper.n_impulses}


def test_the_rows_are_the_library_numbers(pieces):
    by, _, _ = pieces
    zv = by["ZV"]
    assert zv["duration_ms"] == pytest.approx(1e3 * ish.zv(F0, Z0).duration)
    assert zv["v_mode"] < 1e-9
    assert zv["v_3x"] == pytest.approx(float(ish.residual_vibration(ish.zv(F0, Z0), 3 * F0,
                                                                    Z0)))
    ours = by["SMOOTH-BOX"]
    assert ours["v_box"] == pytest.approx(ish.Box(*BOX).worst(
        ish.smoother_for_box(*BOX)).vibration, rel=1e-9)
    # Klipper's max_accel of a kernel: its integral form, as calibrate rates a smoother
    assert ours["max_accel"] == pytest.approx(max_accel(ish.smoother_for_box(*BOX)), rel=1e-12)


def test_every_claim_holds_on_the_pieces_and_each_can_fail(pieces):
    by, kalico, rrf = pieces
    claims = families.family_claims(by, kalico, rrf)
    assert [c.holds for c in claims] == [True] * 6, [(c.claim, c.ours) for c in claims]
    # each claim turns false when the number it checks is made false
    broken = []
    for i, (name, key, value) in enumerate([
            ("SMOOTH-BOX", "v_box", 0.06),
            ("SMOOTH-BOX", "duration_ms", 2 * max(k["duration_ms"] for k in kalico)),
            ("UM-ZV", "duration_ms", 2 * by["ZV"]["duration_ms"]),
            ("ROBUST-NEG", "duration_ms", 2 * by["ROBUST"]["duration_ms"]),
            ("UM-ZV", "v_3x", 0.0)]):
        tampered = copy.deepcopy(by)
        tampered[name][key] = value
        broken.append(families.family_claims(tampered, kalico, rrf)[i].holds)
    broken.append(families.family_claims(by, kalico, {"impulses": 6})[5].holds)
    assert broken == [False] * 6
