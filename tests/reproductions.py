"""One run of each reproduction per test session, shared by every test that looks at it.

A test marked ``@pytest.mark.reproduction(name)`` takes the ``reproduction`` fixture
(tests/conftest.py): the paper ``name`` run once by :func:`run`, every figure passed through the
figure checker on its way to disk. The tests of one paper share an xdist group, so the run
happens on one pytest worker only.

Settings: papers whose own tests check the claims of the full run (park2002, noh1999,
double_pendulum) run as ``make demo`` runs them; the others on small inputs (fewer seeds,
coarser surfaces, a few of the measurement files, one hoist speed), the demo's own code drawn
from less data.
"""

import csv
import functools
import importlib
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
from matplotlib.figure import Figure
from PIL import Image

from inputshaping import _figcheck, reproduce
from inputshaping import sensitivity as sens
from inputshaping.cli import main

DATA = Path(__file__).parent / "data" / "klipper-voron"
# the calibrate demo's example file, a repeat of it in the same session and one from another day
FILES = ("resonances_x_20220919_172212.csv", "resonances_x_20220919_173141.csv",
         "resonances_x_20211217_070942.csv")


def _coarse_surfaces(monkeypatch, tmp_path):
    real = sens.sensitivity_surface
    monkeypatch.setattr(sens, "sensitivity_surface",
                        lambda shaper, f, z, *a, **k: real(shaper, f[::4], z[::4], *a, **k))


def _as_demo(monkeypatch, tmp_path):
    """The full run (its claims are checked by the paper's own tests)."""


def _fast_hoisting(monkeypatch, tmp_path):
    from inputshaping.reproduce import hoisting

    monkeypatch.setattr(hoisting, "SPEEDS", (0.6,))


def _few_files(monkeypatch, tmp_path):
    from inputshaping.reproduce import calibrate

    folder = tmp_path / "klipper-voron"
    folder.mkdir()
    with (DATA / "klipper_calibrate_shaper.tsv").open() as fh:
        rows = list(csv.reader(fh, delimiter="\t"))
    with (folder / "klipper_calibrate_shaper.tsv").open("w", newline="") as fh:
        csv.writer(fh, delimiter="\t").writerows([rows[0], *(r for r in rows if r[0] in FILES)])
    for name in FILES:
        shutil.copy(DATA / name, folder / name)
    monkeypatch.setattr(calibrate, "data_folder", lambda: folder)


def _fast_calibrate(monkeypatch, tmp_path):
    from inputshaping.reproduce import calibrate

    _few_files(monkeypatch, tmp_path)
    monkeypatch.setattr(calibrate, "_workers", lambda: None)  # in this process
    # the oracle study on its coarse grid and one LP pair (its parts: test_reproduce_calibrate.py)
    monkeypatch.setattr(calibrate, "run", functools.partial(calibrate.run, quick=True))


def _fast_families(monkeypatch, tmp_path):
    from inputshaping import smoother_box

    _few_files(monkeypatch, tmp_path)
    real = smoother_box.place_smoother
    monkeypatch.setattr(smoother_box, "place_smoother", lambda name, *a, **k: real(
        name, *a, **k) if name in ("smooth_zv", "smooth_ei") else None)  # 2 of Kalico's 6


def _fast_printer(monkeypatch, tmp_path):
    from inputshaping.reproduce import printer

    monkeypatch.setattr(printer, "SEEDS", 3)
    monkeypatch.setattr(printer, "TABLE_SEEDS", 1)
    monkeypatch.setattr(printer, "BELT_SEEDS", 2)
    monkeypatch.setattr(printer, "WORKERS", 1)


SETTINGS = {"overview": _coarse_surfaces, "park2002": _as_demo, "noh1999": _as_demo,
            "hoisting": _fast_hoisting, "calibrate": _fast_calibrate,
            "double_pendulum": _as_demo, "families": _fast_families, "printer": _fast_printer}


@dataclass(frozen=True)
class Reproduction:
    """One reproduction's run: where it wrote, what it returned, what the figure check found."""

    root: Path          # the run's own temporary folder (no written file may name it)
    folder: Path        # root / "out" / name: what the command wrote
    claims: object      # what the paper's module run() returned (its claims, or None)
    figures: dict       # resolved path of each saved figure -> the checker's problems


def _checking_savefig(monkeypatch, found):
    """Figure.savefig through the checker (``write_with`` saves to ``.<name>.<random>.<sfx>``)."""
    real = Figure.savefig

    def savefig(fig, fname, *args, **kwargs):
        path = Path(fname)
        name = re.sub(r"^\.(.+)\.[^.]+(\.[^.]+)$", r"\1", path.name)
        found[(path.parent / name).resolve()] = _figcheck.problems(fig)
        if kwargs.get("format", path.suffix[1:]) != "png":
            return real(fig, fname, *args, **{**kwargs, "dpi": 20, "bbox_inches": None})
        # the check has drawn the figure: the file is that drawing, not drawn again
        Image.fromarray(np.asarray(fig.canvas.buffer_rgba())).save(
            fname, format="png", compress_level=1)
        return None

    monkeypatch.setattr(Figure, "savefig", savefig)


def run(name, root):
    """Run reproduction ``name`` into ``root / "out"`` as ``inputshaping reproduce`` does."""
    module = importlib.import_module(reproduce.PAPERS[name], reproduce.__name__)
    returned, found = [], {}
    with pytest.MonkeyPatch.context() as mp:
        SETTINGS[name](mp, root)
        _checking_savefig(mp, found)
        mp.setattr(module, "run", functools.partial(_keep, module.run, returned))
        assert main(["reproduce", name, "--out", str(root / "out")]) == 0
    # the command builds the folder in a hidden sibling (.out.<random>.partial), then moves it
    moved = {root.resolve() / "out" / Path(*p.relative_to(root.resolve()).parts[1:]): v
             for p, v in found.items()}
    return Reproduction(root, root / "out" / name, returned[0], moved)


def _keep(real, returned, folder):
    returned.append(real(folder))
    return returned[-1]
