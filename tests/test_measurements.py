"""Readers of measurements: Klipper resonance and raw CSVs, time series, Klipper's Welch PSD."""

from pathlib import Path

import numpy as np
import pytest
import scipy.signal

import inputshaping as ish
from inputshaping import _csv, _klipper_files
from inputshaping import measurements as m
from inputshaping._csv import strict_rows

DATA = Path(__file__).parent / "data" / "klipper-voron"
CLEAN = DATA / "resonances_x_20220919_172212.csv"


def test_read_resonances_matches_loadtxt_and_klipper_rule():
    r = ish.read_resonances(CLEAN)
    ref = np.loadtxt(CLEAN, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(r.frequency, ref[:, 0])
    np.testing.assert_array_equal(r.psd_xyz, ref[:, 4])
    np.testing.assert_array_equal(r.psd_y, ref[:, 2])
    assert r.normalized
    # Klipper's rule, written out independently: divide by f + 0.1, damp below 10 Hz
    f = ref[:, 0]
    expect = ref[:, 4] / (f + 0.1)
    expect[f < 10] *= np.exp(1 - (10 / (f[f < 10] + 0.1)) ** 2)
    np.testing.assert_allclose(r.spectrum, expect, rtol=1e-15)
    assert r.spectrum[0] < 1e-100 * ref[0, 4]  # the 0 Hz bin is suppressed
    # the main peak of this clean file sits near Klipper's fitted ZV frequency (66.8 Hz)
    assert 60 < f[np.argmax(r.spectrum)] < 72


def klipper_save(path, freq, psds, names=None, shapers=()):
    """Write a file the way Klipper's save_calibration_data does (formats as in its source)."""
    with open(path, "w") as fh:
        fh.write("freq,")
        fh.write(",".join(names) if names else "psd_x,psd_y,psd_z,psd_xyz")
        if shapers:
            fh.write(",shapers:")
            for name, f0, _ in shapers:
                fh.write(f",{name}({f0:.1f})")
        fh.write("\n")
        for i in range(freq.size):
            if freq[i] >= 200.0:
                break
            fh.write(f"{freq[i]:.1f}")
            for psd in psds:
                fh.write(f",{psd[i]:.3e}")
            if shapers:
                fh.write(",")
                for _, _, vals in shapers:
                    fh.write(f",{vals[i]:.3f}")
            fh.write("\n")


def test_calibration_data_as_klipper_writes_it(tmp_path):
    r = ish.read_resonances(CLEAN)
    vals = np.linspace(1.0, 0.0, r.frequency.size)
    shapers = [("zv", 59.0, vals), ("mzv", 61.0, vals**2)]
    # SHAPER_CALIBRATE: the normalized densities, an empty value under shapers: on every row
    p = tmp_path / "calibration_data_y_20250101_120000.csv"
    spec = [r.psd_x, r.psd_y, r.psd_z, r.spectrum]
    klipper_save(p, r.frequency, spec, shapers=shapers)
    assert ",shapers:,zv(59.0),mzv(61.0)" in p.read_text().splitlines()[0]
    assert ",," in p.read_text().splitlines()[1]
    (got,) = m.load(p)
    assert (got.axis, got.kind, got.normalized) == ("y", "calibration_data", False)
    np.testing.assert_allclose(got.spectrum, r.spectrum, rtol=1e-3)  # %.3e as written
    np.testing.assert_allclose(got.psd("x"), r.psd_x, rtol=1e-3)
    np.testing.assert_array_equal(ish.read_resonances(p).spectrum, got.spectrum)
    # before Klipper 2aff840f6: shaper columns straight after psd_xyz, no shapers: column
    old = tmp_path / "old.csv"
    old.write_text("freq,psd_x,psd_y,psd_z,psd_xyz,zv(60.0),mzv(55.2)\n"
                   "5.0,1,2,3,6,0.5,0.4\n150.0,1,1,1,3,0.2,0.1\n")
    (o,) = m.load(old, axis="x")
    assert not o.normalized
    assert o.spectrum.tolist() == [6.0, 3.0]
    assert o.axis == "x"
    # since 2aff840f6: several data sets, names CSV-quoted when they hold a comma
    names = ['"/tmp/resonances_x_a,b.csv"', "/tmp/resonances_x_chip2_20250101.csv"]
    multi = tmp_path / "calibration_data_x_multi.csv"
    klipper_save(multi, r.frequency, [r.spectrum, 2 * r.spectrum], names=names, shapers=shapers)
    sets = m.load(multi)
    assert [s.kind for s in sets] == ["data set", "data set"]
    assert sets[0].source.endswith("[/tmp/resonances_x_a,b.csv]")
    assert all(s.axis == "x" and s.psd_x is None for s in sets)
    np.testing.assert_allclose(sets[1].spectrum, 2 * r.spectrum, rtol=1e-3)
    with pytest.raises(ish.ParameterError, match="only the summed density"):
        sets[0].psd("x")
    with pytest.raises(ish.ParameterError, match="2 data sets"):
        ish.read_resonances(multi)
    # a multi-set resonances file (TEST_RESONANCES with two chips): normalized here
    raw = tmp_path / "resonances_x_two_chips.csv"
    klipper_save(raw, r.frequency, [r.psd_xyz, r.psd_xyz], names=["a", "b"])
    got = m.load(raw)
    assert got[0].normalized
    np.testing.assert_allclose(got[0].spectrum, r.spectrum, rtol=1e-3)
    # a broken row is still named by its line, the shapers: column kept aside
    text = p.read_text().splitlines()
    text[3] = text[3].replace(",", ",x", 1)
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(ish.ParameterError, match="line 4: non-numeric"):
        m.load(p)
    text[3] = text[3].replace(",,", ",")
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(ish.ParameterError, match="line 4: expected 8"):
        m.load(p)


def test_axis_comes_from_klipper_names_or_is_given(tmp_path):
    body = CLEAN.read_bytes()
    for name, axis in (("resonances_y_20250101.csv", "y"), ("raw_data_x_adxl_1.csv", None),
                       ("calibration_data_z_1.csv", "z"), ("my_printer.csv", None),
                       ("resonances_axis=1.000,1.000,0.000_1.csv", None)):
        (tmp_path / name).write_bytes(body)
        if name.startswith("raw"):
            continue
        assert m.load(tmp_path / name)[0].axis == axis
    assert m.axis_from_name("raw_data_x_adxl_1.csv") == "x"
    renamed = tmp_path / "my_printer.csv"
    assert m.load(renamed, axis="y")[0].axis == "y"
    with pytest.raises(ish.ParameterError, match="cannot tell which axis"):
        m.by_axis(m.load([renamed, tmp_path / "resonances_y_20250101.csv"]))
    groups = m.by_axis(m.load([tmp_path / "resonances_y_20250101.csv", CLEAN]))
    assert list(groups) == ["y", "x"]
    with pytest.raises(ish.ParameterError, match="the file name says axis y"):
        m.load(tmp_path / "resonances_y_20250101.csv", axis="x")
    with pytest.raises(ish.ParameterError, match="axis"):
        m.load(CLEAN, axis="w")
    # Excel's byte order mark before the header
    bom = tmp_path / "resonances_x_bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + body)
    np.testing.assert_array_equal(m.load(bom)[0].spectrum, ish.read_resonances(CLEAN).spectrum)
    assert ish.read_resonances(bom).frequency.size == ish.read_resonances(CLEAN).frequency.size


def test_implausible_units_are_said_in_one_line(tmp_path):
    r = ish.read_resonances(CLEAN)
    rad = tmp_path / "resonances_x_rad.csv"
    klipper_save(rad, r.frequency * 2 * np.pi / 10, [r.psd_x, r.psd_y, r.psd_z, r.psd_xyz])
    text = rad.read_text().splitlines()
    rows = [line.split(",") for line in text[1:]]
    for row, f in zip(rows, r.frequency * 2 * np.pi, strict=True):
        row[0] = f"{f:.1f}"
    rad.write_text("\n".join([text[0], *(",".join(row) for row in rows)]) + "\n")
    with pytest.raises(ish.ParameterError, match="rad/s, divide it by 2 pi") as info:
        m.load(rad)
    assert "\n" not in str(info.value)
    fs = 3200.0
    t = np.arange(4000) / fs
    accel = np.random.default_rng(0).normal(0, 100, (t.size, 3))
    ms = tmp_path / "raw_data_x_ms.csv"
    write_raw(ms, t * 1000, accel)
    with pytest.raises(ish.ParameterError, match=r"time looks like milliseconds .320. Hz"):
        m.load(ms)
    huge = tmp_path / "raw_data_x_huge.csv"
    write_raw(huge, t, accel)
    text = huge.read_text().splitlines()
    text[2] = "0.000313,1e300,1,1"
    huge.write_text("\n".join(text) + "\n")
    with pytest.raises(ish.ParameterError, match=r"accelerations reach 1e.300 mm/s"):
        m.load(huge)
    with pytest.raises(ish.ParameterError, match="fs must be at least 66 Hz"):
        m.welch(accel.T, 3.2)


BAD_RESONANCES = [
    ("", "empty file"),
    ("freq,psd_x,psd_y\n1,2,3\n", "line 1: header"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n", "no data rows"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n2,1,nan,1,3\n", "line 3: NaN"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n2,1,abc,1,3\n", "line 3: non-numeric"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n2,1,1,1\n", "line 3: expected 5"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n\n2,1,1,1,3\n", "line 3: expected 5"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n1,1,1,1,3\n", "line 3: freq does not"),
    ("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n2,1,-1,1,3\n", "line 3: a PSD is negative"),
]


def test_missing_folder_and_oversized(tmp_path, monkeypatch):
    with pytest.raises(ish.ParameterError, match="cannot read"):
        ish.read_resonances(tmp_path / "nope.csv")
    with pytest.raises(ish.ParameterError, match="folder"):
        ish.read_resonances(tmp_path)
    p = tmp_path / "big.csv"
    p.write_text("freq,psd_x,psd_y,psd_z,psd_xyz\n1,1,1,1,3\n")
    monkeypatch.setattr(_csv, "MAX_FILE_BYTES", 10)
    with pytest.raises(ish.ParameterError, match="larger than"):
        ish.read_resonances(p)


def write_raw(path, t, accel):
    rows = np.column_stack([t, accel])
    with open(path, "w") as f:
        f.write("#time,accel_x,accel_y,accel_z\n")
        np.savetxt(f, rows, fmt="%.6f", delimiter=",")


def test_read_accelerometer_and_welch_equal_scipy(tmp_path):
    rng = np.random.default_rng(1)
    fs = 3200.0
    t = 100.0 + np.arange(8000) / fs
    accel = rng.normal(0, 500, (t.size, 3)) + np.array([0.0, 0.0, 9810.0])
    p = tmp_path / "raw.csv"
    write_raw(p, t, accel)
    d = ish.read_accelerometer(p)
    np.testing.assert_allclose(d.accel, accel, atol=5e-7)
    assert d.fs == pytest.approx(t.size / (t[-1] - t[0]))
    w = d.welch()
    assert w.nperseg == 2048  # smallest power of two >= 0.5 s at 3200 Hz
    assert w.segments.shape == (6, 3, 1025)  # (8000 - 1024) // 1024 segments, 50 % overlap
    # scipy's welch on the same samples: Klipper drops the tail that does not fill a segment and
    # uses numpy's symmetric Kaiser window (scipy's named window is periodic)
    used = 1024 * 7
    f_ref, p_ref = scipy.signal.welch(d.accel[:used].T, d.fs, window=np.kaiser(2048, 6.0),
                                      nperseg=2048, noverlap=1024)
    np.testing.assert_allclose(w.frequency, f_ref)
    np.testing.assert_allclose(w.psd, p_ref, rtol=1e-10)
    np.testing.assert_allclose(w.spectrum, ish.klipper_normalize(w.frequency, p_ref.sum(0)),
                               rtol=1e-10)


def test_welch_in_chunks_equals_one_chunk_and_scipy(monkeypatch):
    rng = np.random.default_rng(2)
    fs = 200.0  # 128-sample segments: 30 of them in 2000 samples
    x = rng.normal(0, 50, (3, 2000)) + np.array([[0.0], [5.0], [9810.0]])
    whole = m.welch(x, fs)
    monkeypatch.setattr(_klipper_files, "WELCH_CHUNK", 3 * 128 + 5)  # 3 segments a chunk
    chunked = m.welch(x, fs)
    np.testing.assert_array_equal(chunked.segments, whole.segments)
    used = 64 * 31
    _, ref = scipy.signal.welch(x[:, :used], fs, window=np.kaiser(128, 6.0), nperseg=128,
                                noverlap=64)
    assert whole.segments.shape == (30, 3, 65)
    np.testing.assert_allclose(chunked.psd, ref, rtol=1e-10)


BAD_RAW = [
    ("#time,accel_x,accel_y\n", "line 1: header"),
    ("#time,accel_x,accel_y,accel_z\n0.0,1,2,3\n0.1,1,2,3\n0.1,1,2,3\n", "line 4: time does not"),
    ("#time,accel_x,accel_y,accel_z\n0.0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n0.5,1,2,3\n",
     "line 5: sampling is not uniform"),
    ("#time,accel_x,accel_y,accel_z\n0.0,1,2,3\n0.1,1,x2,3\n", "line 3: non-numeric"),
    ("#time,accel_x,accel_y,accel_z\n0.0,1,2,3\n0.1,1,inf,3\n", "line 3: NaN or infinite"),
    ("#time,accel_x,accel_y,accel_z\n0.0,1,2,3\n", "at least 2 samples"),
]


@pytest.mark.parametrize(("reader", "text", "message"),
                         [(ish.read_resonances, *c) for c in BAD_RESONANCES]
                         + [(ish.read_accelerometer, *c) for c in BAD_RAW])
def test_reader_errors_name_file_and_line(tmp_path, reader, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ish.ParameterError, match=message) as info:
        reader(p)
    assert str(p) in str(info.value)
    assert "\n" not in str(info.value)


def test_read_timeseries_csv_and_npy(tmp_path):
    t = np.arange(500) * 0.01
    y = np.column_stack([np.sin(t), np.cos(t)])
    p = tmp_path / "decay.csv"
    p.write_text("time,angle,rate\n" + "\n".join(",".join(repr(float(v)) for v in row)
                                                  for row in np.column_stack([t, y])) + "\n")
    s = ish.read_timeseries(p)
    assert s.names == ("angle", "rate")
    np.testing.assert_array_equal(s.signals, y)
    assert s.fs == pytest.approx(100.0)
    q = tmp_path / "decay.npy"
    np.save(q, np.column_stack([t, y]))
    s2 = ish.read_timeseries(q)
    np.testing.assert_array_equal(s2.signals, y)
    assert s2.names == ("signal0", "signal1")
    np.save(q, np.column_stack([t[::-1], y]))
    with pytest.raises(ish.ParameterError, match="row 1: time does not increase"):
        ish.read_timeseries(q)
    np.save(q, t)
    with pytest.raises(ish.ParameterError, match="shape"):
        ish.read_timeseries(q)
    p.write_text("angle,time\n1,2\n")
    with pytest.raises(ish.ParameterError, match="line 1: header must name time"):
        ish.read_timeseries(p)


def test_strict_parser_equals_loadtxt_and_names_lines():
    rng = np.random.default_rng(3)
    x = rng.normal(0, 1e3, (300, 3)) * 10.0 ** rng.integers(-8, 8, (300, 3))
    text = "\n".join(",".join(f"{v:.15g}" for v in row) for row in x).encode()
    np.testing.assert_array_equal(strict_rows(text, 3, "f", 1), np.loadtxt(
        text.decode().splitlines(), delimiter=","))
    np.testing.assert_array_equal(strict_rows(b"0,0.000,-0\n007,1.50,2e+2\n", 3, "f", 1),
                                  [[0, 0, 0], [7, 1.5, 200]])
    for bad, line in ((b"1,2,3\n4,5,6 7\n", 2), (b"1,2,3\n4,5,--6\n", 2),
                      (b"1,2,3\n4,5,6\n7,8.8.8,9\n", 3), (b"1,2e,3\n", 1)):
        with pytest.raises(ish.ParameterError, match=f"f, line {line}:"):
            strict_rows(bad, 3, "f", 1)


def test_fixed_format_rows_equal_loadtxt_bit_for_bit():
    import io

    rng = np.random.default_rng(5)
    x = rng.normal(0, 3e3, (4000, 4)) * 10.0 ** rng.integers(-4, 5, (4000, 4))
    x[:, 0] = 1e4 + np.arange(4000) / 3200.0
    x[3, 1], x[4, 2] = -1e-9, 123456789.0  # "-0.000000" and nine integer digits
    for decimals in (6, 3, 1):
        buf = io.StringIO()
        np.savetxt(buf, x, fmt=f"%.{decimals}f", delimiter=",")
        body = buf.getvalue().encode()
        ref = np.loadtxt(io.BytesIO(body), delimiter=",")
        got = _csv.fixed_rows(body, 4)
        np.testing.assert_array_equal(got, ref)
        assert np.array_equal(np.signbit(got), np.signbit(ref))
    # anything else is left to the general reader (which names the line)
    for other in (b"1.0,2.0\n3.00,4.0\n", b"1.0,2.0\n3.0\n", b"1.0,-2.0-\n", b"1.0,2.0",
                  b"1.0,,\n", b"1e3,2.0\n", b"1.0,2.0\r\n", b"1.0,1234567890.0\n", b".5,1.0\n",
                  b"1.0,2.0,3.0\n"):
        assert _csv.fixed_rows(other, 2) is None, other


def test_fixed_format_rows_read_in_blocks_equal_one_block(monkeypatch):
    import io

    rng = np.random.default_rng(6)
    x = rng.normal(0, 3e3, (500, 4))
    buf = io.StringIO()
    np.savetxt(buf, x, fmt="%.6f", delimiter=",")
    body = buf.getvalue().encode()
    whole = _csv.fixed_rows(body, 4)
    monkeypatch.setattr(_csv, "_BLOCK", 100)  # about two lines a block: 250 blocks
    np.testing.assert_array_equal(_csv.fixed_rows(body, 4), whole)
    np.testing.assert_array_equal(_csv.fixed_rows(b"#header\n" + body, 4, start=8), whole)
    lines = body.splitlines(keepends=True)
    # a fault in a late block, or another number of decimals there, is not read as fixed format
    for bad in (b"1.000000,2.000000,3.000000,4.00000x\n", b"1.000,2.000,3.000,4.000\n"):
        assert _csv.fixed_rows(b"".join([*lines[:-3], bad, *lines[-2:]]), 4) is None, bad
