import numpy as np
import pytest

import inputshaping as ish
from inputshaping import schema


def test_load_binary_file_is_a_parameter_error(tmp_path):
    p = tmp_path / "bad.json"
    p.write_bytes(b"\x00\xff\xfe")
    with pytest.raises(ish.ParameterError, match="is not UTF-8 text"):
        schema.load(p)


def test_save_something_that_is_no_shaper_is_a_type_error(tmp_path):
    with pytest.raises(TypeError, match="cannot describe NoneType"):
        schema.save(None, tmp_path / "x.json")
    assert list(tmp_path.iterdir()) == []


def test_save_onto_a_folder_is_a_parameter_error(tmp_path):
    with pytest.raises(ish.ParameterError, match="output file is a folder"):
        schema.save(ish.zv(4.0), tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_round_trip(tmp_path):
    s = ish.zvd(4.0, 0.03)
    schema.save(s, tmp_path / "s.json")
    back = schema.load(tmp_path / "s.json")
    assert back.times.tolist() == s.times.tolist()


@pytest.mark.parametrize(("text", "match"), [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"type": "impulse", "amplitudes": [' + "1" * 5000 + '], "times": [0]}', "too many digits"),
    ('{"type": "digital", "delays": [' + ",".join(map(str, range(100_001)))
     + '], "gains": [1], "fs": 1}', "holds 100001 entries; at most 100000"),
    ('{"type": "iir", "sos": [' + ",".join(["[1,0,0,1,0,0]"] * 100_001) + '], "fs": 1}',
     "holds 100001 entries"),
])
def test_load_refuses_hostile_files(tmp_path, text, match):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ish.ParameterError, match=match):
        schema.load(p)


def test_load_refuses_an_oversized_file_without_reading_it(tmp_path):
    p = tmp_path / "huge.json"
    with p.open("wb") as f:  # sparse: nothing is written but the size
        f.truncate(schema.MAX_FILE_BYTES + 1)
    with pytest.raises(ish.ParameterError, match="a shaper file may have at most"):
        schema.load(p)


def test_the_largest_allowed_file_loads(tmp_path):
    n = schema.MAX_ENTRIES
    s = ish.Shaper(np.ones(n), np.arange(n) / 1000.0)
    schema.save(s, tmp_path / "big.json")
    assert schema.load(tmp_path / "big.json").n_impulses == n


def test_save_creates_folders_and_refuses_a_read_only_file(tmp_path):
    target = tmp_path / "a" / "b" / "s.json"
    schema.save(ish.zv(4.0), target)
    assert schema.load(target).n_impulses == 2
    target.chmod(0o444)
    with pytest.raises(ish.ParameterError, match="read-only"):
        schema.save(ish.zvd(4.0), target)
    assert schema.load(target).n_impulses == 2
