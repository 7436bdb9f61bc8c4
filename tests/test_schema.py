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
