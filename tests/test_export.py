"""Firmware export: the C header compiles and runs like StreamShaper; rrf; json; errors."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import inputshaping as ish
from inputshaping import export, schema
from inputshaping.cli import main
from inputshaping.iir import cheby2_bandstop
from inputshaping.stream import StreamShaper

ROOT = Path(__file__).resolve().parents[1]
FS = 1000.0
X = np.concatenate([np.linspace(0.0, 1.0, 300), np.full(200, 1.0), np.linspace(1.0, -0.5, 250)])

PROGRAM = r"""
#include <stdio.h>
#include "ishape.h"
#include "exported.h"

int main(void)
{
    double x;
%(declare)s
    while (scanf("%%lf", &x) == 1) {
        printf("%%a %%a\n", %(step64)s, (double)%(step32)s);
    }
    return 0;
}
"""

DIGITAL = """
    static const uint32_t d[AX_N_TAPS] = AX_DELAYS;
    static const double g64[AX_N_TAPS] = AX_GAINS_F64;
    static const float g32[AX_N_TAPS] = AX_GAINS_F32;
    static double b64[AX_BUFFER_LEN];
    static float b32[AX_BUFFER_LEN];
    ishape_digital_f64 s64;
    ishape_digital_f32 s32;
    if (ishape_digital_init_f64(&s64, d, g64, AX_N_TAPS, b64, AX_BUFFER_LEN) != ISHAPE_OK ||
        ishape_digital_init_f32(&s32, d, g32, AX_N_TAPS, b32, AX_BUFFER_LEN) != ISHAPE_OK) {
        return 1;
    }
"""

SOS = """
    static const double c64[6 * AX_N_SECTIONS] = AX_SOS_F64;
    static const float c32[6 * AX_N_SECTIONS] = AX_SOS_F32;
    static double z64[AX_STATE_LEN];
    static float z32[AX_STATE_LEN];
    ishape_sos_f64 s64;
    ishape_sos_f32 s32;
    if (ishape_sos_init_f64(&s64, c64, AX_N_SECTIONS, z64) != ISHAPE_OK ||
        ishape_sos_init_f32(&s32, c32, AX_N_SECTIONS, z32) != ISHAPE_OK) {
        return 1;
    }
"""


def compiler() -> str:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    assert cc, "a C compiler is needed to build the package and for this test"
    return cc


def run_exported(header: str, kind: str, tmp_path: Path) -> tuple[np.ndarray, np.ndarray]:
    (tmp_path / "exported.h").write_text(header)
    verb = "digital" if kind == "digital" else "sos"
    source = PROGRAM % {"declare": DIGITAL if kind == "digital" else SOS,
                        "step64": f"ishape_{verb}_step_f64(&s64, x)",
                        "step32": f"ishape_{verb}_step_f32(&s32, (float)x)"}
    (tmp_path / "main.c").write_text(source)
    exe = tmp_path / "main"
    sources = sorted(str(p) for p in (ROOT / "c" / "src").glob("*.c"))
    subprocess.run([compiler(), "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    "-ffp-contract=off", "-O2", "-I", str(ROOT / "c" / "include"), "-I",
                    str(tmp_path), str(tmp_path / "main.c"), *sources, "-o", str(exe)],
                   check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], input="\n".join(v.hex() for v in X), check=True,
                         capture_output=True, text=True).stdout.split()
    values = np.array([float.fromhex(v) for v in out]).reshape(-1, 2)
    return values[:, 0], values[:, 1]


@pytest.mark.parametrize("which", ["ei", "cheby2"])
def test_c_header_compiles_and_runs_like_streamshaper(which, tmp_path):
    shaper = ish.ei(4.0, 0.03) if which == "ei" else cheby2_bandstop(4, 20.0, (0.38, 4.2), FS)
    header = export.c_header(shaper, FS, "ax")
    y64, y32 = run_exported(header, "digital" if which == "ei" else "sos", tmp_path)
    ref64 = StreamShaper(shaper, FS, backend="python").process(X)
    ref32 = StreamShaper(shaper, FS, backend="python", dtype="float32").process(X)
    assert np.array_equal(y64, ref64)
    assert np.array_equal(y32, ref32.astype(np.float64))


LITERAL = r"-?\d[\d.]*(?:e[+-]\d+)?"


def _literals(header: str, macro: str) -> list[str]:
    block = header.split(f"#define {macro}")[1].split("}", maxsplit=1)[0]
    return re.findall(LITERAL + r"f?(?=[,\s])", block.split("{", 1)[1] + " ")


def test_c_header_literals_are_decimal_and_exact():
    d = ish.discretize(ish.cv(4.0, 0.03, humps=3), FS)
    header = export.c_header(d, name="cv")
    assert "0x" not in header                    # no hex floats: C++ before 17 rejects them
    gains64 = _literals(header, "CV_GAINS_F64")
    gains32 = _literals(header, "CV_GAINS_F32")
    assert [float(v) for v in gains64] == d.gains.tolist()
    assert all(v.endswith("f") for v in gains32)
    assert np.array_equal(np.array([v[:-1] for v in gains32], dtype=np.float32),
                          d.gains.astype(np.float32))
    digits = [len(re.sub(r"e.*|[-.]", "", v).lstrip("0")) for v in gains64]
    assert max(digits) == 17                      # 17 significant digits where needed
    assert f"#define CV_N_TAPS {d.n_impulses}u" in header
    assert f"#define CV_MAX_DELAY {d.max_delay}u" in header
    sos = export.c_header(cheby2_bandstop(4, 20.0, (0.38, 4.2), FS), name="ax")
    values = [float(v) for v in _literals(sos, "AX_SOS_F64")]
    assert values == np.asarray(cheby2_bandstop(4, 20.0, (0.38, 4.2), FS).sos).ravel().tolist()


def test_c_header_says_why_impulses_become_more_taps():
    cv = ish.cv(4.0, 0.03, humps=3)
    header = export.c_header(cv, FS, "cv")
    taps = ish.discretize(cv, FS).n_impulses
    assert cv.n_impulses == 16
    assert taps == 31
    assert f"{taps} taps" in header
    assert "From 16 impulses, discretized with the split method" in header


def test_rrf_command_is_cumulative_amplitudes_and_intervals():
    zvd = ish.zvd(40.0, 0.1)
    cmd = export.rrf_command(zvd)
    match = re.fullmatch(r'M593 P"custom" H([\d.e:-]+) T([\d.e:-]+)', cmd)
    assert match
    h = np.array([float(v) for v in match[1].split(":")])
    t = np.array([float(v) for v in match[2].split(":")])
    a = np.diff(np.concatenate([[0.0], h, [1.0]]))
    assert np.allclose(a, zvd.amplitudes, rtol=1e-6)
    assert np.allclose(np.cumsum(np.concatenate([[0.0], t])), zvd.times, rtol=1e-6)


def test_rrf_refuses_what_firmware_cannot_run():
    with pytest.raises(ish.ParameterError, match=r"takes 2 to 5 impulses.* has 16"):
        export.rrf_command(ish.cv(4.0, 0.03, humps=3))
    with pytest.raises(ish.ParameterError, match="impulse shapers only"):
        export.rrf_command(cheby2_bandstop(4, 20.0, (0.38, 4.2), FS))
    with pytest.raises(ish.ParameterError, match="has 1"):
        export.rrf_command(ish.Shaper([1.0], [0.0]))
    with pytest.raises(ish.ParameterError, match="Smoother smooth_zv has no impulses"):
        export.rrf_command(ish.smoother("smooth_zv", 40.0))
    # a negative impulse: the cumulative H would fall, which RRF's custom shaper cannot mean
    with pytest.raises(ish.ParameterError, match="non-negative impulses"):
        export.rrf_command(ish.Shaper([1.0, -0.5, 1.0], [0.0, 0.01, 0.02]))
    lossy = ish.DigitalShaper([0, 10], [0.5, 0.45], FS)
    with pytest.raises(ish.ParameterError, match="summing to 1"):
        export.rrf_command(lossy)


def test_rrf_of_a_digital_shaper_is_that_of_its_impulses():
    zv = ish.zv(40.0, 0.1)
    d = ish.discretize(zv, 1000.0, method="round")
    assert export.rrf_command(d) == export.rrf_command(ish.Shaper(d.gains, d.times))


def test_json_with_fs_is_the_digital_shaper():
    text = export.export(ish.zv(4.0), "json", fs=FS)
    back = schema.from_dict(json.loads(text))
    d = ish.discretize(ish.zv(4.0), FS)
    assert isinstance(back, ish.DigitalShaper)
    assert back.delays.tolist() == d.delays.tolist()
    assert back.gains.tolist() == d.gains.tolist()
    same = schema.from_dict(json.loads(export.export(ish.zv(4.0), "json")))
    assert same.times.tolist() == ish.zv(4.0).times.tolist()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"fs": -5.0}, "fs must be > 0"),
    ({"fs": None}, "fs is required"),
    ({"fs": 1e7, "max_delay": 1000}, "above the buffer limit"),
    ({"fs": FS, "name": "1bad"}, "name must be a C identifier"),
])
def test_c_header_errors(kwargs, match):
    with pytest.raises(ish.ParameterError, match=match):
        export.c_header(ish.zv(4.0), **kwargs)


def test_cli_export_writes_the_file(tmp_path, capsys):
    src = tmp_path / "zvd.json"
    schema.save(ish.zvd(4.0, 0.03), src)
    out = tmp_path / "zvd.h"
    assert main(["export", str(src), "--format", "c-header", "--fs", "1000", "--name", "zvd",
                 "-o", str(out)]) == 0
    assert "#define ZVD_N_TAPS" in out.read_text()
    assert main(["export", str(src), "--format", "rrf"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith('M593 P"custom" H')


@pytest.mark.parametrize(("extra", "match"), [
    (["--format", "c-header", "--fs", "0"], "fs must be > 0"),
    (["--format", "c-header", "--fs", "1e7", "--max-delay", "100"], "above the buffer limit"),
    (["--format", "pdf"], "argument --format: invalid choice: 'pdf'"),
])
def test_cli_export_bad_input_is_one_line_exit_2(tmp_path, capsys, extra, match):
    src = tmp_path / "zv.json"
    schema.save(ish.zv(4.0), src)
    out = tmp_path / "never.h"
    assert main(["export", str(src), *extra, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert re.search(match, err)
    assert not out.exists()


def test_cli_export_iir_as_rrf_is_refused(tmp_path, capsys):
    src = tmp_path / "iir.json"
    schema.save(cheby2_bandstop(4, 20.0, (0.38, 4.2), 100.0), src)
    assert main(["export", str(src), "--format", "rrf"]) == 2
    assert "impulse shapers only" in capsys.readouterr().err
