"""The synthetic Klipper resonance generator: the truth the printer tools are tested on."""

from pathlib import Path

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.printer.synthetic import AVERAGES, log_scatter, synthetic_resonances

VORON = Path(__file__).parent / "data" / "klipper-voron"


def test_file_and_memory_agree_and_read_as_klipper(tmp_path):
    path = tmp_path / "r.csv"
    r = synthetic_resonances([(50.0, 0.05)], seed=3, path=path)
    again = ish.read_resonances(path)
    mem = synthetic_resonances([(50.0, 0.05)], seed=3)
    assert path.read_text().splitlines()[0] == "freq,psd_x,psd_y,psd_z,psd_xyz"
    for name in ("frequency", "psd_x", "psd_y", "psd_z", "psd_xyz", "spectrum"):
        assert np.array_equal(getattr(r, name), getattr(again, name))
        assert np.array_equal(getattr(r, name), getattr(mem, name))
    assert r.frequency[-1] <= 200.0
    assert np.allclose(np.diff(r.frequency), 1.5625, atol=0.07)


def test_seeded_and_noise_has_mean_one():
    a = synthetic_resonances([(50.0, 0.05)], seed=1)
    b = synthetic_resonances([(50.0, 0.05)], seed=1)
    c = synthetic_resonances([(50.0, 0.05)], seed=2)
    assert np.array_equal(a.psd_x, b.psd_x)
    assert not np.array_equal(a.psd_x, c.psd_x)
    # the expectation: many averages give the smooth density; the default's scatter around it
    # has mean 1
    smooth = synthetic_resonances([(50.0, 0.05)], averages=4096, seed=0).psd_x
    ratio = np.array([synthetic_resonances([(50.0, 0.05)], seed=s).psd_x for s in range(40)])
    ratio = ratio[:, 5:] / smooth[5:]
    assert abs(ratio.mean() - 1.0) < 0.02
    # the scatter of a mean of AVERAGES chi-squared(2) / 2 periodograms: sd 1 / sqrt(AVERAGES)
    assert ratio.std() == pytest.approx(AVERAGES ** -0.5, rel=0.15)


def test_peak_where_the_mode_is_and_on_the_axis_tested():
    r = synthetic_resonances([(42.0, 0.03)], axis="y", averages=256, seed=0)
    band = r.frequency > 10
    assert abs(r.frequency[band][np.argmax(r.psd_y[band])] - 42.0) < 1.6
    assert r.psd_y.max() > 10 * r.psd_x.max()


def test_identify_recovers_the_truth_within_its_interval():
    m = ish.identify(synthetic_resonances([(55.0, 0.04)], averages=64, seed=5), modes=1).modes[0]
    assert m.frequency_interval[0] <= 55.0 <= m.frequency_interval[1]
    assert abs(m.frequency / 55.0 - 1) < 0.02


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"modes": []}, "modes must hold"),
    ({"modes": [(50.0, 0.0)]}, "damping"),
    ({"modes": [(50.0, 0.05, 5.0)]}, "gain"),
    ({"modes": [(-5.0, 0.05)]}, "frequency"),
    ({"modes": [(50.0, 0.05)] * 7}, "modes must hold"),
    ({"modes": ["x"]}, "modes must be"),
    ({"modes": [(50.0, 0.05)], "axis": "w"}, "axis"),
    ({"modes": [(50.0, 0.05)], "averages": 0}, "averages"),
    ({"modes": [(50.0, 0.05)], "bin_width": 0.01}, "bins"),
    ({"modes": [(50.0, 0.05)], "floor": float("nan")}, "floor"),
])
def test_bad_inputs_are_named(kwargs, match):
    with pytest.raises(ish.ParameterError, match=match):
        synthetic_resonances(**kwargs)


def test_unknown_mode_key_is_a_type_error():
    with pytest.raises(TypeError, match="unrecognized"):
        synthetic_resonances([{"frequency": 50.0, "damping": 0.05, "mass": 1}])


def test_the_default_noise_is_a_real_klipper_files():
    """Around the peak, the default scatters about identify's fit as the shared files do."""
    files = sorted(VORON.glob("resonances_*.csv"))[::11]
    real = np.median([log_scatter(ish.identify(p)) for p in files])

    def made(averages):
        return np.median([log_scatter(ish.identify(synthetic_resonances(
            [(f, z)], averages=averages, seed=s))) for s in range(3)
            for f, z in ((46.0, 0.1), (65.0, 0.07))])

    assert 0.8 < made(AVERAGES) / real < 1.25
    # the former default (16) scatters half as much again as a real file
    assert made(16) > 1.4 * real
