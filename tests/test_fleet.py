"""identify_each / calibrate_each: one result per file, the same bit for bit on every executor,
a failing file kept in its place, bad input refused."""

import concurrent.futures as cf
import math
from pathlib import Path

import pytest

import inputshaping as ish
from bits import identical

DATA = Path(__file__).parent / "data" / "klipper-voron"
FILES = sorted(DATA.glob("resonances_*.csv"))[:3]


@pytest.fixture(scope="module")
def identified():
    return ish.identify_each(FILES)


def test_identify_each_is_identify_per_file(identified):
    for path, got in zip(FILES, identified, strict=True):
        identical(got, ish.identify(path))


def test_identify_each_same_bits_on_every_executor(identified, cluster):
    identical(identified, ish.identify_each(FILES, workers=2))
    with cf.ProcessPoolExecutor(2) as pool:
        identical(identified, ish.identify_each(FILES, executor=pool, chunk=2))
    identical(identified, ish.identify_each(FILES, executor=cluster[1]))


def test_identify_each_options_and_repeats():
    got = ish.identify_each([FILES[0], FILES[:2]], modes=1, per_file=[{}, {"axis": "x"}])
    identical(got[0], ish.identify(FILES[0], modes=1))
    identical(got[1], ish.identify(list(FILES[:2]), modes=1, axis="x"))
    assert got[1].method == "pooled"


def test_calibrate_each_same_bits_serial_pool_cluster(cluster):
    # one test damping (Klipper's 0.1) instead of three: the same code on every executor at a
    # third of the cost (8 calibrations: 2.6 s of CPU each instead of 7.8 at load 19)
    kw = {"robust": False, "dampings": (0.1,), "per_file": [{"reference": ("mzv", 50.0)}, {}]}
    ref = ish.calibrate_each(FILES[:2], **kw)
    identical(ref[0], ish.calibrate(FILES[0], reference=("mzv", 50.0), robust=False,
                                    dampings=(0.1,)))
    identical(ref[1], ish.calibrate(FILES[1], robust=False, dampings=(0.1,)))
    identical(ref, ish.calibrate_each(FILES[:2], workers=2, **kw))
    identical(ref, ish.calibrate_each(FILES[:2], executor=cluster[1], chunk=2, **kw))


def test_a_failing_file_keeps_its_place(tmp_path):
    bad = tmp_path / "resonances_x_bad.csv"
    bad.write_text("freq,psd_x,psd_y,psd_z,psd_xyz\n1,nan,1,1,1\n")
    paths = [FILES[0], tmp_path / "missing.csv", bad, FILES[1]]
    got = ish.identify_each(paths, workers=2)
    assert [type(r).__name__ for r in got] == ["Modes", "Failed", "Failed", "Modes"]
    identical(got[3], ish.identify(FILES[1]))
    assert got[1].source == str(tmp_path / "missing.csv")
    assert got[1].error.startswith("ParameterError: ")
    assert "cannot read" in got[1].error
    assert "\n" not in got[2].error
    assert str(bad) in got[2].error
    assert got[2].to_dict() == {"source": str(bad), "error": got[2].error}
    with pytest.raises(ish.ParameterError, match="cannot read"):
        ish.identify_each(paths, errors="raise")
    # a per-file option the file's own call refuses fails that file alone (one test damping:
    # the other file only has to calibrate)
    cal = ish.calibrate_each(FILES[:2], robust=False, dampings=(0.1,),
                             per_file=[{"reference": ("bogus", 50.0)}, {}])
    assert isinstance(cal[0], ish.Failed)
    assert "name must be one of" in cal[0].error
    assert isinstance(cal[1], ish.Calibration)


def test_a_bad_option_value_fails_every_file_at_once():
    calls = []
    got = ish.identify_each(FILES[:2], modes=9, progress=lambda d, t: calls.append((d, t)))
    assert [r.error for r in got] == ["ParameterError: modes must be in 1..6, got 9"] * 2
    assert calls == [(1, 2), (2, 2)]
    with pytest.raises(ish.ParameterError, match="firmware must be"):
        ish.calibrate_each(FILES[:2], firmware="cura", errors="raise")


@pytest.mark.parametrize(("kw", "error", "match"), [
    ({"paths": "a.csv"}, ish.ParameterError, "paths must be a list"),
    ({"paths": []}, ish.ParameterError, "at least one file"),
    ({"paths": [3]}, ish.ParameterError, r"paths\[0\] must be a path"),
    ({"paths": [[]]}, ish.ParameterError, r"paths\[0\] must be a path"),
    ({"errors": "ignore"}, ish.ParameterError, "errors must be one of"),
    ({"chunk": 0}, ish.ParameterError, "chunk must be"),
    ({"workers": 0}, ish.ParameterError, "workers must be in 1"),
    ({"executor": object()}, ish.ParameterError, "executor must be"),
    ({"per_file": [{}, {}]}, ish.ParameterError, "per_file must be a list of 1"),
    ({"per_file": {"modes": 1}}, ish.ParameterError, "per_file must be a list"),
    ({"per_file": [3]}, ish.ParameterError, r"per_file\[0\] must be a dict"),
    ({"per_file": [{"mode": 1}]}, TypeError, "unrecognized keyword.*mode"),
    ({"bands": (1, 2)}, TypeError, "unrecognized keyword.*bands"),
])
def test_bad_input(kw, error, match):
    kw = {"paths": [FILES[0]], **kw}
    with pytest.raises(error, match=match):
        ish.identify_each(kw.pop("paths"), **kw)


def test_calibrate_each_refuses_identify_options():
    with pytest.raises(TypeError, match=r"unrecognized keyword.*bootstrap"):
        ish.calibrate_each(FILES[:1], bootstrap=50)
    assert math.isfinite(ish.identify_each(FILES[:1], bootstrap=50)[0].main.frequency)
