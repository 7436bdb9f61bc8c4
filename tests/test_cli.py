import json
import subprocess
import sys

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.cli import main


def test_design_table_and_json(run, tmp_path):
    code, out, _ = run("design", "ei", "--frequency", "4", "--damping", "0.03",
                       "--humps", "2")
    assert code == 0
    assert "EI2: 4 impulses" in out
    path = tmp_path / "s.json"
    code, out, _ = run("design", "zvd", "--frequency", "4", "--json", "-o", str(path))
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
def test_sensitivity_plot_and_metrics(run, tmp_path, flag):
    shaper = tmp_path / "ei.json"
    ish.save(ish.ei(4, 0.03), shaper)
    png = tmp_path / "plot.png"
    code, out, _ = run("sensitivity", str(shaper), *flag, "-o", str(png))
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "robust area" in out
    code, out, _ = run("sensitivity", str(shaper), "--json")
    metrics = json.loads(out)
    assert metrics["band_frequency"]["low"] < 4 < metrics["band_frequency"]["high"]


@pytest.mark.parametrize(("argv", "match"), [
    (["design", "zz", "--frequency", "4"], "invalid choice"),
    (["design", "zv", "--frequency", "-4"], "frequency must be > 0"),
    (["design", "zv", "--frequency", "four"], "invalid float"),
    (["design", "ei", "--frequency", "4", "--damping", "1"], "damping must be in"),
    (["design", "ei", "--frequency", "4", "--humps", "7"], "humps must be in 1..3"),
    (["design", "zv"], "required"),
    (["design", "zv", "--frequency", "4", "-o", "/dev/null/dir/s.json"],
     "output folder is a file: /dev/null"),
    (["sensitivity", "/nonexistent.json"], "cannot read"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_one_line_exit_2(run, argv, match):
    code, _, err = run(*argv)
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
def test_malformed_shaper_file(run, tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    png = tmp_path / "p.png"
    code, _, err = run("sensitivity", str(path), "-o", str(png))
    assert code == 2
    assert match in err
    assert not png.exists()


def test_no_partial_file_on_error(run, tmp_path):
    out = tmp_path / "x.json"
    code, _, _ = run("design", "ei", "--frequency", "1", "--damping", "0.3",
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
def test_refused_crane_run_leaves_no_output_folder(run, tmp_path, bad):
    out = tmp_path / "run"
    code, _, err = run("crane", "--rope-length", "0.8", "--distance", "1", "-o",
                       str(out), *[b if b != "missing.json" else str(tmp_path / b) for b in bad])
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_crane_output_onto_a_file_is_refused(run, tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    code, _, err = run("crane", "--rope-length", "0.8", "--distance", "1", "-o",
                       str(target))
    assert code == 2
    assert "output folder is a file" in err
    assert target.read_text() == "x"


def test_sensitivity_of_an_unstable_filter_is_one_line_exit_2(run, tmp_path):
    path = tmp_path / "unstable.json"
    path.write_text(json.dumps({"schema": "inputshaping.shaper", "version": 1, "type": "iir",
                                "sos": [[1, 0, 0, 1, -2.5, 1.2]], "fs": 100,
                                "design": {"frequency": 4}}))
    code, _, err = run("sensitivity", str(path))
    assert code == 2
    assert "the filter is unstable" in err
    assert len(err.strip().splitlines()) == 1


def test_sensitivity_frequency_zero_is_refused_not_replaced(run, tmp_path):
    path = tmp_path / "zvd.json"
    ish.save(ish.zvd(4.0), path)
    code, _, err = run("sensitivity", str(path), "--frequency", "0")
    assert code == 2
    assert "frequency must be > 0, got 0" in err


@pytest.mark.parametrize("extra", [["--rope-length", "1e300"], ["--hoist", "0.8", "1e300"]])
def test_crane_run_too_long_is_one_line_exit_2(run, extra):
    code, _, err = run("crane", "--rope-length", "0.8", "--distance", "1", *extra)
    assert code == 2
    assert "samples" in err
    assert "at most 5e+07" in err
    assert len(err.strip().splitlines()) == 1


def test_cli_design_cv(run, tmp_path):
    code, out, _ = run("design", "cv", "--frequency", "4", "--damping", "0.03",
                       "--humps", "3", "--json", "-o", str(tmp_path / "cv.json"))
    assert code == 0
    data = json.loads(out)
    assert data["name"] == "CV3"
    assert len(data["design"]["k"]) == 2
    s = ish.load(tmp_path / "cv.json")
    np.testing.assert_allclose(s.amplitudes, ish.cv(4, 0.03, 3).amplitudes)
    code, out, _ = run("design", "cv", "--frequency", "4", "--along", "frequency")
    assert code == 0
    assert out.startswith("CV: 4 impulses")


def test_cli_design_robust(run):
    code, out, _ = run("design", "robust", "--frequency-range", "3", "7",
                       "--damping-range", "0.01", "0.06", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["design"]["meets"] is True
    assert data["design"]["definition"] == "eq1"
    s = ish.schema.from_dict(data)
    assert ish.residual_vibration(s, np.linspace(3, 7, 401), 0.01).max() <= 0.05 * (1 + 1e-6)
    assert {c["name"] for c in data["design"]["candidates"]} >= {"ZVD", "EI3", "CV4"}


@pytest.mark.parametrize("argv", [
    ["design", "cv", "--frequency", "4", "--humps", "7"],
    ["design", "cv", "--frequency", "4", "--vtol", "0.995"],
    ["design", "cv", "--frequency", "0"],
    ["design", "cv", "--frequency", "4", "--along", "up"],
    ["design", "robust", "--frequency-range", "7", "3"],
    ["design", "robust", "--frequency-range", "3"],
    ["design", "robust", "--frequency-range", "0", "5"],
    ["design", "robust", "--frequency-range", "3", "4", "--frequency-range", "8", "9",
     "--damping-range", "0", "0.1", "--damping-range", "0", "0.1", "--damping-range", "0", "1"],
])
def test_cli_bad_input_exit_2(run, argv):
    code, out, err = run(*argv)
    assert code == 2
    assert out == ""
    assert err.startswith("inputshaping")
    assert err.count("\n") == 1


def test_cli_design_robust_two_boxes_table(run):
    code, out, _ = run("design", "robust", "--frequency-range", "2", "3",
                       "--frequency-range", "9", "12", "--damping-range", "0", "0.02",
                       "--damping-range", "0.02", "0.05")
    assert code == 0
    assert out.startswith("ROBUST:")
    assert "shortest shaper found" in out
    assert "named shapers placed for the box" in out
    for name in ("ZVD", "EI3", "CV4"):
        assert f"  {name} " in out


def test_cli_design_and_sensitivity(tmp_path, capsys):
    out = tmp_path / "bs.json"
    code = main(["design", "cheby2", "--band", "0.38", "4.2", "--attenuation", "20",
                     "--order", "4", "--fs", "100", "-o", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "stable" in text
    assert "section" in text
    s = ish.load(out)
    np.testing.assert_allclose(s.sos, ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0).sos)
    assert main(["design", "cheby2", "--band", "0.38", "4.2", "--attenuation", "20",
                     "--order", "4", "--fs", "100", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["type"] == "iir"
    assert main(["sensitivity", str(out), "--vtol", "0.11", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["duration"] is None
    assert metrics["band_frequency"]["low"] <= 0.38
    assert metrics["band_frequency"]["high"] >= 4.2


@pytest.mark.parametrize("argv", [
    ["--band", "4.2", "0.38", "--attenuation", "20", "--order", "4", "--fs", "100"],
    ["--band", "0.38", "50", "--attenuation", "20", "--order", "4", "--fs", "100"],
    ["--band", "0.38", "4.2", "--attenuation", "20", "--order", "3", "--fs", "100"],
    ["--band", "0.38", "4.2", "--attenuation", "20", "--order", "0", "--fs", "100"],
    ["--band", "0.38", "4.2", "--attenuation", "0", "--order", "4", "--fs", "100"],
])
def test_cheby2_bad_input_is_one_line_exit_2(argv, capsys):
    assert main(["design", "cheby2", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "error" in err


# --- eq. (14) of the crane paper ---------------------------------------------------------


def test_cli_design_iir_is_the_library_design(capsys):
    assert main(["design", "iir", "--frequency", "4", "--family", "ellip", "--order", "6",
                     "--band-low", "0.7", "--band-high", "1.4", "--fs", "200",
                     "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    want = ish.iir_bandstop(6, (0.7 * 4, 1.4 * 4), 200.0, family="ellip", attenuation_db=20.0,
                            ripple_db=1.0)
    assert data["type"] == "iir"
    assert np.array_equal(np.array(data["sos"]), want.sos)


def test_cli_design_iir_box_is_the_library_design(capsys):
    assert main(["design", "iir_box", "--frequency-range", "3", "5", "--vtol", "0.1",
                     "--fs", "200", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    want = ish.iir_for_range((3.0, 5.0), 0.1, 200.0)
    assert np.array_equal(np.array(data["sos"]), want.sos)
    worst = ish.residual_vibration(ish.SosShaper(np.array(data["sos"]), 200.0),
                                   np.linspace(3.0, 5.0, 201))
    assert worst.max() <= 0.1 + 1e-9


@pytest.mark.parametrize(("argv", "match"), [
    (["iir", "--frequency", "4", "--order", "3"], "order must be"),
    (["iir", "--frequency", "4", "--family", "bessel"], "invalid choice"),
    (["iir_box", "--frequency-range", "5", "3", "--fs", "200"], "frequency_range"),
    (["iir_box", "--fs", "200"], "required"),
])
def test_cli_new_verbs_refuse_bad_input_in_one_line(capsys, argv, match):
    assert main(["design", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err
    assert err.count("\n") == 1
