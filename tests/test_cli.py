import argparse
import errno
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import inputshaping as ish
from inputshaping import _files
from inputshaping.cli import build_parser, main

DATA = Path(__file__).parent / "data" / "klipper-voron"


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


def test_examples_run(capsys, monkeypatch):
    # each as `python examples/<name>.py` runs it: as __main__, in a fresh namespace, with its
    # own argv; in this process (an interpreter per example repeated only the imports, ~2 s each)
    import runpy

    for script in sorted((Path(__file__).parents[1] / "examples").glob("*.py")):
        monkeypatch.setattr(sys, "argv", [str(script)])
        runpy.run_path(str(script), run_name="__main__")
        assert capsys.readouterr().out.strip(), f"{script.name} prints nothing"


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


def test_crane_rope_whose_pendulum_is_outside_the_frequency_range_is_refused(run):
    code, _, err = run("crane", "--rope-length", "1e300", "--distance", "1")
    assert code == 2
    assert "rope_length must be in [2.48e-19, 2.48e+11] m" in err


@pytest.mark.parametrize("extra", [["--rope-length", "1e11"], ["--hoist", "0.8", "1e300"]])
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
    code = main(["design", "cheby2", "--band", "0.38", "4.2", "--attenuation-db", "20",
                     "--order", "4", "--fs", "100", "-o", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "stable" in text
    assert "section" in text
    s = ish.load(out)
    np.testing.assert_allclose(s.sos, ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0).sos)
    # --attenuation: the older spelling of --attenuation-db, the same design
    assert main(["design", "cheby2", "--band", "0.38", "4.2", "--attenuation", "20",
                     "--order", "4", "--fs", "100", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["type"] == "iir"
    assert printed == json.loads(out.read_text())
    assert main(["sensitivity", str(out), "--vtol", "0.11", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["duration"] == ish.load(out).duration  # its step settled to 1e-9
    assert metrics["duration"] > 1.0
    assert metrics["band_frequency"]["low"] <= 0.38
    assert metrics["band_frequency"]["high"] >= 4.2


@pytest.mark.parametrize("argv", [
    ["--band", "4.2", "0.38", "--attenuation-db", "20", "--order", "4", "--fs", "100"],
    ["--band", "0.38", "50", "--attenuation-db", "20", "--order", "4", "--fs", "100"],
    ["--band", "0.38", "4.2", "--attenuation", "20", "--order", "3", "--fs", "100"],
    ["--band", "0.38", "4.2", "--attenuation", "20", "--order", "0", "--fs", "100"],
    ["--band", "0.38", "4.2", "--attenuation", "0", "--order", "4", "--fs", "100"],
])
def test_cheby2_bad_input_is_one_line_exit_2(argv, capsys):
    assert main(["design", "cheby2", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "error" in err



def test_band_edges_that_read_as_old_multiples_warn_with_the_unit(capsys):
    """--band-low/--band-high are Hz; the old x f values (0.2-1, 1-3) missing the mode warn."""
    argv = ["design", "iir", "--frequency", "10", "--fs", "200", "--json"]
    assert main([*argv, "--band-low", "0.8", "--band-high", "1.25"]) == 0
    out = capsys.readouterr()
    err = out.err.strip().splitlines()
    assert len(err) == 1
    assert "are in Hz" in err[0]
    assert "--band-low 8 --band-high 12.5" in err[0]
    # read in Hz as documented, not silently rescaled
    assert np.array_equal(np.array(json.loads(out.out)["sos"]),
                          ish.iir_bandstop(4, (0.8, 1.25), 200.0, family="butter",
                                           attenuation_db=20.0, ripple_db=1.0).sos)
    for edges in (["--band-low", "8", "--band-high", "12.5"],    # Hz around the mode
                  ["--band-low", "0.5", "--band-high", "20"]):  # 20 is no old multiple
        assert main([*argv, *edges]) == 0
        assert capsys.readouterr().err == ""
    # a refused band is still one line, the note joined to the error
    assert main([*argv, "--band-high", "1.5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "band[0] must be < band[1]" in err
    assert "--band-high 15" in err


# --- eq. (14) of the crane paper ---------------------------------------------------------


def test_cli_design_iir_is_the_library_design(capsys):
    assert main(["design", "iir", "--frequency", "4", "--family", "ellip", "--order", "6",
                     "--band-low", "2.8", "--band-high", "5.6", "--fs", "200",
                     "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    want = ish.iir_bandstop(6, (2.8, 5.6), 200.0, family="ellip", attenuation_db=20.0,
                            ripple_db=1.0)
    assert data["type"] == "iir"
    assert np.array_equal(np.array(data["sos"]), want.sos)
    # the band edges are in Hz; without them the band is 0.8 .. 1.25 x the frequency
    assert main(["design", "iir", "--frequency", "4", "--fs", "200", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert np.array_equal(np.array(data["sos"]),
                          ish.iir_bandstop(4, (0.8 * 4, 1.25 * 4), 200.0, family="butter",
                                           attenuation_db=20.0, ripple_db=1.0).sos)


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


# --- one rule for every verb: -o/--out, --json, help, errors -----------------------------


# verbs that write no file: a new verb that writes one must take -o/--out and follow the rule
WRITES_NOTHING = {"serve", "c-path"}
# verbs whose example is not run here (it blocks, serving until interrupted)
NOT_RUN = {"serve"}


def _subparsers(parser):
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def all_verbs():
    """Every verb of the parser, ``design`` expanded into its designs: (name, parser)."""
    for name, p in _subparsers(build_parser()).choices.items():
        if name == "design":
            for kind, q in _subparsers(p).choices.items():
                yield f"design {kind}", q
        else:
            yield name, p


VERBS = dict(all_verbs())


def example(verb):
    parser = VERBS[verb]
    assert (parser.epilog or "").startswith("example: inputshaping "), (
        f"{verb}: its help needs an 'example: inputshaping ...' epilog (the tests run it)")
    return shlex.split(parser.epilog.removeprefix("example: "))[1:]


def out_index(argv):
    return next(i + 1 for i, a in enumerate(argv) if a in {"-o", "--out"})


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A fresh working folder holding the shaper files the examples read."""
    monkeypatch.chdir(tmp_path)
    ish.save(ish.zvd(4.0, 0.03), tmp_path / "zvd.json")
    ish.save(ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0), tmp_path / "cheb.json")
    # a real measurement for identify and calibrate, a small study for study
    shutil.copy(DATA / "resonances_y_20221127_190804.csv", tmp_path / "resonances.csv")
    # the printer verbs': a second belt, a sliced print and a table with its variable
    shutil.copy(DATA / "resonances_y_20211217_071158.csv", tmp_path / "resonances_b.csv")
    shutil.copy(DATA.parent / "gcode" / "prusaslicer.gcode", tmp_path / "print.gcode")
    shutil.copy(DATA.parent / "gcode" / "table_mass.json", tmp_path / "table.json")
    (tmp_path / "study.json").write_text(json.dumps({
        "n": 2000, "seed": 1, "plant": {"frequency": ["uniform", 3.0, 5.0],
                                        "damping": ["uniform", 0.0, 0.05]},
        "shapers": [{"name": "zvd", "file": "zvd.json"}, {"name": "none", "design": "none"}]}),
        encoding="utf-8")
    return tmp_path


@pytest.fixture
def quick_reproduce(monkeypatch):
    """reproduce.run replaced by a quick one writing two files (the papers are tested apart)."""
    from inputshaping import reproduce

    def run(name, out):
        target = Path(out) / name
        _files.write_text(target / "claims.json", "{}\n")
        _files.write_text(target / "report.md", f"# {name}\n")

    monkeypatch.setattr(reproduce, "run", run)


def snapshot(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_every_verb_is_listed_and_documented():
    assert {"design zv", "design cheby2", "sensitivity", "export", "crane", "schedule",
            "reproduce", "serve"} <= set(VERBS)
    for verb, parser in VERBS.items():
        example(verb)
        options = {s for a in parser._actions for s in a.option_strings}
        assert "--json" in options, f"{verb} has no --json"
        if verb.split()[0] not in WRITES_NOTHING:
            assert {"-o", "--out"} <= options, f"{verb} writes files but has no -o/--out"
            assert parser.get_default("output") is not None, f"{verb}: -o without its Output"
        for action in parser._actions:
            assert action.help, f"{verb}: {action.option_strings or action.dest} has no help"
    assert "a EI" not in build_parser().format_help()


@pytest.mark.parametrize("verb", sorted(v for v in VERBS if v not in NOT_RUN))
def test_json_on_every_verb(run, folder, quick_reproduce, verb):
    argv = example(verb)
    if "-o" in argv or "--out" in argv:
        i = out_index(argv)
        del argv[i - 1:i + 1]
    code, out, err = run(*argv, "--json")
    assert code == 0, err
    json.loads(out)


@pytest.mark.parametrize("verb", sorted(v for v in VERBS if v.split()[0] not in WRITES_NOTHING))
def test_output_rule_on_every_verb(run, folder, quick_reproduce, monkeypatch, verb):
    argv = example(verb)
    i = out_index(argv)
    kind = VERBS[verb].get_default("output").kind
    name = Path(argv[i])
    # missing parent folders are created
    argv[i] = str(Path("new", "deeper", name))
    code, out, err = run(*argv)
    assert code == 0, err
    target = folder / argv[i]
    assert target.is_dir() if kind == "folder" else target.is_file()
    assert f"wrote {argv[i]}" in out
    # an existing output is replaced, and the command says so
    code, out, err = run(*argv)
    assert code == 0, err
    assert f"replaced {argv[i]}" in out
    before = snapshot(folder)
    # a full disk or a read-only folder: one line, exit 2, nothing written, no temporary left
    for err_no in (errno.ENOSPC, errno.EROFS):
        def fail(*_, err_no=err_no):
            raise OSError(err_no, os.strerror(err_no))

        with monkeypatch.context() as m:
            m.setattr(_files.os, "replace", fail)
            m.setattr(_files.os, "rename", fail)
            code, out, err = run(*argv[:i], str(Path("other", name)), *argv[i + 1:])
        assert code == 2, (err_no, err)
        assert err.count("\n") == 1
        assert os.strerror(err_no) in err
        assert snapshot(folder) == before
        assert not (folder / "other").exists()
    if kind == "folder":
        argv[i] = "zvd.json"  # an existing file as the output folder
        code, _, err = run(*argv)
        assert code == 2
        assert "output folder is a file" in err
        assert snapshot(folder) == before
        return
    # a suffix that does not name the format written is refused
    argv[i] = str(name.with_suffix(".pdf"))
    code, _, err = run(*argv)
    assert code == 2
    assert "the suffix names the format" in err
    assert not Path(argv[i]).exists()
    # a read-only file is not replaced
    argv[i] = str(Path("new", "deeper", name))
    os.chmod(argv[i], 0o444)
    code, _, err = run(*argv)
    assert code == 2
    assert "read-only" in err
    assert snapshot(folder) == before
    # an input is never an output
    inputs = VERBS[verb].get_default("output").inputs
    for arg in inputs:
        source = next(a for a in argv if a.endswith(".json") and a != argv[i])
        code, _, err = run(*argv[:i], source, *argv[i + 1:])
        assert code == 2, arg
        assert "refusing to overwrite the input" in err
        assert snapshot(folder) == before


def test_version_is_the_package_metadata(run):
    from importlib.metadata import version

    code, out, _ = run("--version")
    assert code == 0
    assert out.strip() == f"inputshaping {version('inputshaping')}"
    assert ish.__version__ == version("inputshaping")


@pytest.mark.parametrize(("typo", "suggestion"), [(["desgin"], "design"),
                                                  (["design", "ie"], "ei"),
                                                  (["sensitivty"], "sensitivity")])
def test_mistyped_verb_suggests_the_nearest(run, typo, suggestion):
    code, _, err = run(*typo)
    assert code == 2
    assert f"did you mean '{suggestion}'?" in err
    assert err.count("\n") == 1


def test_c_header_without_fs_names_the_option(run, folder):
    code, _, err = run("export", "zvd.json", "--format", "c-header")
    assert code == 2
    assert "--fs" in err


def test_export_help_explains_the_cumulative_rrf_values():
    text = VERBS["export"].format_help()
    assert "CUMULATIVE" in text


def _nested(depth):
    return "[" * depth + "]" * depth


@pytest.mark.parametrize(("content", "match"), [
    ('{"type": "impulse", "amplitudes": [' + "9" * 5000 + '], "times": [0]}', "too many digits"),
    (_nested(100_000), "nested too deeply"),
    ('{"type": "impulse", "design": ' + _nested(100_000) + "}", "nested too deeply"),
    ('{"type": "impulse", "amplitudes": [' + "9" * 400 + ', 1], "times": [0, 1]}',
     "finite numbers"),
    ('{"type": "impulse", "amplitudes": [1e400, 1], "times": [0, 1]}', "finite numbers"),
    ('{"type": "impulse", "amplitudes": [1e308, 1e308], "times": [0, 1]}', "finite sum"),
    ('{"type": "impulse", "amplitudes": [NaN, 1], "times": [0, 1]}', "finite numbers"),
    ('{"type": "digital", "delays": [' + "9" * 400 + '], "gains": [1], "fs": 1}',
     "finite numbers"),
    ('{"type": "iir", "sos": [[1, 0, 0, 1, 0, 0]], "fs": ' + "9" * 400 + "}", "fs must be"),
])
def test_malformed_shaper_files_are_user_errors(run, tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    for argv in (["sensitivity", str(path), "-o", str(tmp_path / "p.png")],
                 ["export", str(path), "--format", "rrf", "-o", str(tmp_path / "x.g")],
                 ["crane", "--rope-length", "1", "--distance", "1", "--shaper", str(path),
                  "-o", str(tmp_path / "c")]):
        code, _, err = run(*argv)
        assert code == 2, err
        assert match in err
        assert err.count("\n") == 1
        assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_non_utf8_and_huge_files_are_refused(run, tmp_path):
    bad = tmp_path / "latin1.json"
    bad.write_bytes('{"name": "caf\xe9"}'.encode("latin-1"))
    code, _, err = run("sensitivity", str(bad))
    assert code == 2
    assert "not UTF-8" in err
    n = 2_000_000
    big = tmp_path / "big.json"
    big.write_text(json.dumps({"type": "impulse", "amplitudes": [1] * n, "times": list(range(n))}))
    code, _, err = run("sensitivity", str(big))
    assert code == 2
    assert "at most" in err
    assert err.count("\n") == 1
    compact = tmp_path / "compact.json"  # under the byte cap, over the impulse cap
    compact.write_text('{"type": "impulse", "amplitudes": [' + ",".join(["1"] * 200_001)
                       + '], "times": [0]}')
    code, _, err = run("sensitivity", str(compact))
    assert code == 2
    assert "holds 200001 entries; at most 100000" in err


@pytest.mark.parametrize("design", ["zv", "zvd", "zvdd", "ei", "cv"])
@pytest.mark.parametrize("frequency", ["1e-310", "5e-324", "2.2e-308", "1e-7", "1e300",
                                       "1.0000000000000002e100", "1e10"])
def test_design_at_absurd_frequencies_is_a_user_error(run, tmp_path, design, frequency):
    code, out, err = run("design", design, "--frequency", frequency, "-o",
                         str(tmp_path / "s.json"))
    assert code == 2, out
    assert "frequency must be in [1e-06, 1e+09] Hz" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("design", ["zv", "zvd", "zvdd", "ei", "cv"])
@pytest.mark.parametrize("frequency", [1e-6, 1e9])
def test_designs_at_the_frequency_limits_keep_their_impulses(design, frequency):
    nominal = getattr(ish, design)(1.0)
    s = getattr(ish, design)(frequency)
    assert s.n_impulses == nominal.n_impulses
    np.testing.assert_allclose(s.times * frequency, nominal.times, rtol=1e-9, atol=1e-12)
    assert float(ish.residual_vibration(s, frequency)) == pytest.approx(
        float(ish.residual_vibration(nominal, 1.0)), abs=1e-6)


def test_reproduce_writes_each_folder_only_when_complete(run, tmp_path, monkeypatch):
    from inputshaping import reproduce

    def interrupted(name, out):
        _files.write_text(Path(out) / name / "fig.png", "partial")
        if name == "park2002":
            raise KeyboardInterrupt

    monkeypatch.setattr(reproduce, "run", interrupted)
    out = tmp_path / "out"
    code, _, _ = run("reproduce", "all", "--out", str(out))
    assert code == 130
    done = list(reproduce.PAPERS)[:list(reproduce.PAPERS).index("park2002")]
    assert sorted(p.name for p in out.iterdir()) == sorted(done)  # no park2002, no staging
    file = tmp_path / "file"
    file.write_text("x")
    code, _, err = run("reproduce", "all", "--out", str(file))
    assert code == 2
    assert err == f"inputshaping: error: output folder is a file: {file}\n"


def test_an_internal_failure_exits_1_with_a_traceback():
    proc = subprocess.run([sys.executable, "-c", "import inputshaping.cli as c; "
                           "c._cmd_design = lambda args: 1 / 0; "
                           "raise SystemExit(c.main(['design', 'zv', '--frequency', '4']))"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert "ZeroDivisionError" in proc.stderr


def test_sensitivity_without_a_band_says_why_and_which_vtol_gives_one(run, folder):
    code, out, _ = run("sensitivity", "cheb.json")
    assert code == 0
    assert "nan" not in out
    assert "no band: V at the nominal point is" in out
    code, out, _ = run("sensitivity", "cheb.json", "--json")
    band = json.loads(out)["band_frequency"]
    assert band["empty"] is True
    assert band["floor"] > 0.05
    cheb = ish.load(folder / "cheb.json")
    fn = cheb.design["frequency"]
    assert ish.robust_band(cheb, fn, 0.0, band["vtol_for_band"]).width > 0
    assert np.isnan(ish.robust_band(cheb, fn, 0.0, 0.999 * band["floor"]).low)
    code, out, _ = run("sensitivity", "zvd.json", "--json")
    assert json.loads(out)["band_frequency"]["empty"] is False


def test_crane_text_and_json_agree_in_units(run, folder):
    argv = ["crane", "--rope-length", "0.8", "--distance", "1.2", "--shaper", "zvd.json"]
    code, text, _ = run(*argv)
    assert code == 0
    code, out, _ = run(*argv, "--json")
    report = json.loads(out)
    for name in ("unshaped", "shaped"):
        m = report[name]
        assert set(m) >= {"max_swing_x_deg", "residual_swing_x_deg", "settle_time_s",
                          "command_end_s", "target_m"}
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(f"{name}:"))
        assert f"max swing {m['max_swing_x_deg']:.3f} / {m['max_swing_y_deg']:.3f} deg" in line
        settles = m["settle_time_s"]
        assert ("never settles" in line) if settles is None else (f"{settles:.2f} s" in line)
    assert "inf" not in text
    assert report["move"]["distance_m"] == pytest.approx(1.2)


DISK_ARGV = [["sensitivity", "{shaper}", "-o", "{disk}/deep/p.png"],
             ["crane", "--rope-length", "0.8", "--distance", "1", "-o", "{disk}/deep/crane"],
             ["design", "zvd", "--frequency", "4", "-o", "{disk}/z.json"]]
# one interpreter runs the three command lines of a disk (an interpreter each repeated ~2 s of
# imports): each line's exit status and stderr as JSON on stdout (its own stdout dropped)
_DISK_DRIVER = """
import contextlib, io, json, sys
from inputshaping.cli import main
out = []
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        out.append((main(argv), err.getvalue()))
print(json.dumps(out))
"""


@pytest.mark.parametrize("disk", ["full", "read-only"])
def test_a_real_full_or_read_only_disk_is_one_line_exit_2(tmp_path, disk):
    """A 16 KiB tmpfs per command line (full after the first PNG) or a read-only one, mounted
    in a private mount namespace; each line: exit 2, one line naming the reason, nothing left."""
    import shutil

    if shutil.which("unshare") is None:
        pytest.skip("needs unshare(1) to mount a private tmpfs")
    shaper = tmp_path / "zvd.json"
    ish.save(ish.zvd(4.0), shaper)
    mounts = [tmp_path / f"disk{k}" for k in range(len(DISK_ARGV))]
    script, argvs = "", []
    for mount, argv in zip(mounts, DISK_ARGV, strict=True):
        mount.mkdir()
        script += f"mount -t tmpfs -o size=16k tmpfs {mount} || exit 77; "
        if disk == "read-only":
            script += f"mount -o remount,ro {mount} || exit 77; "
        elif argv[0] == "design":  # no room at all
            script += f"head -c 16384 /dev/zero > {mount}/filler 2>/dev/null; "
        argvs.append([a.format(shaper=shaper, disk=mount) for a in argv])
    cli = shlex.join([sys.executable, "-c", _DISK_DRIVER, json.dumps(argvs)])
    # then what is left on each disk, a line each ("k:" and the names)
    listing = "; ".join(f"echo {k}: $(ls -A {m} | grep -v '^filler$')"
                        for k, m in enumerate(mounts))
    proc = subprocess.run(["unshare", "-m", "sh", "-c", f"{script}{cli} || exit $?; {listing}"],
                          capture_output=True, text=True, check=False, timeout=180)
    if proc.returncode == 77:
        pytest.skip("cannot mount a tmpfs here (not root, or no mount namespace)")
    assert (proc.returncode, proc.stderr) == (0, ""), proc.stderr
    reason = "No space left on device" if disk == "full" else "Read-only file system"
    results, *left = proc.stdout.strip().splitlines()
    for k, (argv, (code, err)) in enumerate(zip(DISK_ARGV, json.loads(results), strict=True)):
        assert code == 2, (argv, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (argv, err)
        assert reason in lines[0], (argv, err)
        assert left[k] == f"{k}:", (argv, left)  # nothing left on its disk


HOSTILE_NUMBERS = ["1e-310", "5e-324", "1e300", "nan", "inf", "-1", "0", "1e10"]


# verbs whose command line holds no number (their numbers come in files, tested apart)
NO_NUMBERS = {"reproduce", "c-path", "calibrate", "study"}


@pytest.mark.parametrize("verb", sorted(set(VERBS) - NOT_RUN - NO_NUMBERS))
def test_hostile_numbers_in_every_verb_are_answered_never_a_traceback(run, folder, verb):
    """Each number of a verb's example, replaced by a hostile one: exit 0 or 2, one line."""
    argv = example(verb)
    if "-o" in argv or "--out" in argv:
        i = out_index(argv)
        del argv[i - 1:i + 1]
    numbers = [i for i, a in enumerate(argv) if re.fullmatch(r"[-+.\deE]+", a)]
    assert numbers, f"{verb}: its example has no number to try"
    for i in numbers:
        for value in HOSTILE_NUMBERS:
            code, _, err = run(*argv[:i], value, *argv[i + 1:])
            assert code in {0, 2}, (argv[i - 1], value)
            if code == 2:
                assert err.count("\n") == 1, (argv[i - 1], value, err)


# --- issue 23: misspelled options, unit slips, folder suffixes, unbounded reads -------------
@pytest.mark.parametrize(("argv", "typo", "suggestion"), [
    (["design", "ei", "--frequncy", "4"], "--frequncy", "--frequency"),
    (["crane", "--rope-lenght", "0.8", "--distance", "1"], "--rope-lenght", "--rope-length"),
    (["crane", "--rope-length", "0.8", "--distance", "1", "--max-velocty", "1"],
     "--max-velocty", "--max-velocity"),
    (["sensitivity", "x.json", "--diagnoal"], "--diagnoal", "--diagonal"),
])
def test_a_misspelled_option_is_named_with_its_spelling(run, argv, typo, suggestion):
    code, _, err = run(*argv)
    assert code == 2
    assert err.count("\n") == 1
    assert f"unrecognized option '{typo}'; did you mean '{suggestion}'?" in err
    assert "required" not in err


def test_an_abbreviated_option_still_works(run):
    code, out, _ = run("design", "zv", "--freq", "4")
    assert code == 0
    assert "ZV: 2 impulses" in out


@pytest.mark.parametrize(("argv", "warned"), [
    (["--rope-length", "800", "--distance", "1"], ["--rope-length 800", "0.8 m"]),
    (["--rope-length", "0.8", "--distance", "1200", "--max-velocity", "40",
      "--max-acceleration", "20"], ["--distance 1200", "1.2 m"]),
])
def test_crane_lengths_past_plausible_say_their_unit(run, argv, warned):
    code, out, err = run("crane", *argv, "--json")
    assert code == 0
    json.loads(out)  # the warning goes to stderr only
    (line,) = err.strip().splitlines()
    assert line.startswith("inputshaping: warning:")
    assert "read in metres" in line
    assert all(w in line for w in warned)
    code, _, err = run("crane", "--rope-length", "0.8", "--distance", "1.2", "--json")
    assert (code, err) == (0, "")


@pytest.mark.parametrize("verb", [["calibrate", str(DATA / "resonances_x_20220919_172212.csv")],
                                  ["identify", str(DATA / "resonances_x_20220919_172212.csv")],
                                  ["crane", "--rope-length", "0.8", "--distance", "1"]])
@pytest.mark.parametrize("name", ["cal.md", "id.png"])
def test_a_folder_output_named_like_a_file_is_refused(run, tmp_path, verb, name):
    code, _, err = run(*verb, "-o", str(tmp_path / "out" / name))
    assert code == 2
    assert err.count("\n") == 1
    assert "folder of several files" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [["export", "/dev/zero", "--format", "json"],
                                  ["sensitivity", "/dev/zero"],
                                  ["crane", "--rope-length", "0.8", "--distance", "1",
                                   "--shaper", "/dev/zero"]])
def test_a_shaper_file_that_never_ends_is_read_to_the_cap_only(run, argv):
    code, _, err = run(*argv)
    assert code == 2
    assert "/dev/zero has more than" in err
    assert err.count("\n") == 1


def test_an_underflowing_impulse_never_exports_nan(run, tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"type": "impulse", "amplitudes": [4.78e114, 1.18e-209],
                                "times": [0, 1]}))
    code, out, err = run("export", str(path), "--format", "rrf")
    assert code == 2
    assert "nan" not in out + err
    assert "takes 2 to 5 impulses; this shaper has 1" in err


def test_export_at_a_rate_that_erases_the_shaper_is_refused(run, tmp_path):
    path = tmp_path / "zv.json"
    ish.save(ish.zv(4.0), path)
    code, _, err = run("export", str(path), "--format", "c-header", "--fs", "1e-300")
    assert code == 2
    assert "puts every impulse on one sample" in err


def test_numerical_warnings_are_one_line(run, monkeypatch):
    import warnings

    from inputshaping import cli

    def noisy(args):
        for text in ("overflow encountered in multiply", "invalid value encountered in divide",
                     "overflow encountered in multiply"):
            warnings.warn(text, RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(cli, "_cmd_design", noisy)
    code, _, err = run("design", "zv", "--frequency", "4")
    assert code == 0
    assert err == ("inputshaping: warning: numerical: overflow encountered in multiply "
                   "(and 1 other kind)\n")


def test_help_imports_no_numpy_and_lists_every_verb():
    heavy = "('numpy', 'scipy', 'inputshaping.designs')"
    proc = subprocess.run([sys.executable, "-c", "import sys, inputshaping.cli as c; "
                           "code = c.main(['--help']); "
                           f"print(sorted(m for m in {heavy} if m in sys.modules), code)"],
                          capture_output=True, text=True, check=True)
    assert proc.stdout.rstrip().endswith("[] 0")
    for verb in ("design", "crane", "calibrate-variation", "reproduce"):
        assert f"    {verb}" in proc.stdout


@pytest.mark.parametrize("words", [
    ["design", "zv", "--frequency", "4", "--json"],
    ["design", "cheby2", "--band", "1", "2", "--attenuation-db", "20", "--order", "4",
     "--fs", "100"],
    ["crane", "--rope-length", "0.8", "--distance", "1.2"],
    ["gcode-schedule", "p.gcode", "--table", "t.json", "--by", "z", "--firmware", "rrf"],
    ["reproduce", "all", "-o", "x"],
])
def test_the_parser_built_for_a_command_line_reads_it_like_the_full_parser(words):
    # main builds only the verb (and design) the command line names
    lazy = build_parser(words)
    assert vars(lazy.parse_args(words)) == vars(build_parser().parse_args(words))
    others = [p for name, p in _subparsers(lazy).choices.items() if name != words[0]]
    assert all(len(p._actions) == 1 for p in others)  # -h alone


def test_a_misspelled_verb_still_gets_its_suggestion(run):
    code, _, err = run("desing", "zv")
    assert code == 2
    assert "did you mean 'design'?" in err
