import json
import subprocess
import sys

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_design_table_and_json(capsys, tmp_path):
    code, out, _ = run(capsys, "design", "ei", "--frequency", "4", "--damping", "0.03",
                       "--humps", "2")
    assert code == 0
    assert "EI2: 4 impulses" in out
    path = tmp_path / "s.json"
    code, out, _ = run(capsys, "design", "zvd", "--frequency", "4", "--json", "-o", str(path))
    assert code == 0
    data = json.loads(out)
    assert data["type"] == "impulse"
    assert data["name"] == "ZVD"
    s = ish.load(path)
    np.testing.assert_allclose(s.amplitudes, ish.zvd(4).amplitudes)


def test_json_roundtrip_keeps_design(tmp_path):
    s = ish.ei(3.0, 0.05, 0.05, 3)
    ish.save(s, tmp_path / "e.json")
    back = ish.load(tmp_path / "e.json")
    np.testing.assert_array_equal(back.times, s.times)
    assert back.design["humps"] == 3
    assert back.design["residual"] == s.design["residual"]
    d = ish.discretize(s, 500.0)
    ish.save(d, tmp_path / "d.json")
    back = ish.load(tmp_path / "d.json")
    np.testing.assert_array_equal(back.delays, d.delays)
    assert back.fs == 500.0


@pytest.mark.parametrize("flag", [[], ["--diagonal"], ["--surface"]])
def test_sensitivity_plot_and_metrics(capsys, tmp_path, flag):
    shaper = tmp_path / "ei.json"
    ish.save(ish.ei(4, 0.03), shaper)
    png = tmp_path / "plot.png"
    code, out, _ = run(capsys, "sensitivity", str(shaper), *flag, "-o", str(png))
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "robust area" in out
    code, out, _ = run(capsys, "sensitivity", str(shaper), "--json")
    metrics = json.loads(out)
    assert metrics["band_frequency"]["low"] < 4 < metrics["band_frequency"]["high"]


@pytest.mark.parametrize(("argv", "match"), [
    (["design", "zz", "--frequency", "4"], "invalid choice"),
    (["design", "zv", "--frequency", "-4"], "frequency must be > 0"),
    (["design", "zv", "--frequency", "four"], "invalid float"),
    (["design", "ei", "--frequency", "4", "--damping", "1"], "damping must be in"),
    (["design", "ei", "--frequency", "4", "--humps", "7"], "humps must be in 1..3"),
    (["design", "zv"], "required"),
    (["design", "zv", "--frequency", "4", "-o", "/nonexistent/dir/s.json"],
     "output folder does not exist"),
    (["sensitivity", "/nonexistent.json"], "cannot read"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_one_line_exit_2(capsys, argv, match):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert match in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


@pytest.mark.parametrize(("content", "match"), [
    ("{not json", "not valid JSON"),
    ('{"type": "impulse", "amplitudes": [1]}', "missing field 'times'"),
    ('{"type": "wavelet"}', "type must be"),
    ('{"type": "impulse", "amplitudes": [1, -1], "times": [0, 1]}', "amplitudes must be >= 0"),
    ("[1, 2]", "expected an object"),
])
def test_malformed_shaper_file(capsys, tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    png = tmp_path / "p.png"
    code, _, err = run(capsys, "sensitivity", str(path), "-o", str(png))
    assert code == 2
    assert match in err
    assert not png.exists()


def test_no_partial_file_on_error(capsys, tmp_path):
    out = tmp_path / "x.json"
    code, _, _ = run(capsys, "design", "ei", "--frequency", "1", "--damping", "0.3",
                     "--vtol", "0.2", "--humps", "2", "-o", str(out))
    assert code == 2
    assert list(tmp_path.iterdir()) == []


def test_console_script_exit_status(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "inputshaping.cli", "design", "zv",
                           "--frequency", "0"], capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "inputshaping: error: frequency must be > 0, got 0"


def test_examples_run():
    from pathlib import Path

    for script in sorted((Path(__file__).parents[1] / "examples").glob("*.py")):
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              check=False, timeout=120)
        assert proc.returncode == 0, f"{script.name}: {proc.stderr}"
        assert proc.stdout.strip()


def test_written_files_have_normal_permissions(tmp_path):
    import os
    import stat

    ish.save(ish.zv(1.0), tmp_path / "a.json")
    mode = stat.S_IMODE(os.stat(tmp_path / "a.json").st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


@pytest.mark.parametrize("bad", [["--rope-length", "-1"], ["--shaper", "missing.json"]])
def test_refused_crane_run_leaves_no_output_folder(capsys, tmp_path, bad):
    out = tmp_path / "run"
    code, _, err = run(capsys, "crane", "--rope-length", "0.8", "--distance", "1", "-o",
                       str(out), *[b if b != "missing.json" else str(tmp_path / b) for b in bad])
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_crane_output_onto_a_file_is_refused(capsys, tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    code, _, err = run(capsys, "crane", "--rope-length", "0.8", "--distance", "1", "-o",
                       str(target))
    assert code == 2
    assert "output folder is a file" in err
    assert target.read_text() == "x"


def test_sensitivity_of_an_unstable_filter_is_one_line_exit_2(capsys, tmp_path):
    path = tmp_path / "unstable.json"
    path.write_text(json.dumps({"schema": "inputshaping.shaper", "version": 1, "type": "iir",
                                "sos": [[1, 0, 0, 1, -2.5, 1.2]], "fs": 100,
                                "design": {"frequency": 4}}))
    code, _, err = run(capsys, "sensitivity", str(path))
    assert code == 2
    assert "the filter is unstable" in err
    assert len(err.strip().splitlines()) == 1


def test_sensitivity_frequency_zero_is_refused_not_replaced(capsys, tmp_path):
    path = tmp_path / "zvd.json"
    ish.save(ish.zvd(4.0), path)
    code, _, err = run(capsys, "sensitivity", str(path), "--frequency", "0")
    assert code == 2
    assert "frequency must be > 0, got 0" in err


@pytest.mark.parametrize("extra", [["--rope-length", "1e300"], ["--hoist", "0.8", "1e300"]])
def test_crane_run_too_long_is_one_line_exit_2(capsys, extra):
    code, _, err = run(capsys, "crane", "--rope-length", "0.8", "--distance", "1", *extra)
    assert code == 2
    assert "samples" in err
    assert "at most 5e+07" in err
    assert len(err.strip().splitlines()) == 1
