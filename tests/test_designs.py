"""The one registry of designs feeds the CLI, the designer's catalog, robust(), study files,
schedule(design=), time_varying(form=) and the figures' names."""

import dataclasses
import json
import re
import warnings

import numpy as np
import pytest

import inputshaping as ish
from inputshaping import cli, designs, protocol
from inputshaping.smoother import KALICO_SMOOTHERS
from inputshaping.stream import ScheduleStream
from inputshaping.study import spec as study_spec
from inputshaping.web import catalog

CONTEXT = designs.Context(4.0, 0.03, (3.5, 4.5), (0.0, 0.05), 0.05)


def test_catalog_cli_and_robust_list_the_same_designs(capsys):
    names = list(designs.DESIGNS)
    assert list(catalog.KINDS) == names
    assert list(cli.design_verbs()) == names
    # the parser offers exactly those verbs (read back from its own error message)
    assert cli.main(["design", "no-such-design"]) == 2
    offered = re.findall(r"'([a-z0-9_]+)'", capsys.readouterr().err.split("choose from")[1])
    assert offered == names
    # robust() compares exactly the registry's candidates, each of a registered design
    r = ish.robust((3.0, 7.0), (0.01, 0.06), 0.05)
    registry = [name for name, _ in designs.robust_candidates()]
    assert sorted(c.name for c in r.candidates) == sorted(registry)
    owners = {name: d.name for d in designs.DESIGNS.values() for name, _ in d.candidates}
    assert set(owners) == set(registry)
    for name, owner in owners.items():
        assert re.sub(r"\d+$", "", name).lower() == owner
    assert {"iir", "iir_box"} <= set(names)


@pytest.mark.parametrize("name", list(designs.DESIGNS))
def test_every_design_builds_a_shaper_of_its_family(name):
    d = designs.DESIGNS[name]
    assert set(d.uses) <= set(designs.CONTEXT_FIELDS)
    assert not set(d.uses) & {p.name for p in d.params}
    shaper = d.build(CONTEXT, designs.params(d, {}, CONTEXT.frequency))
    assert protocol.is_filter(shaper) == (d.family == "iir")
    assert protocol.is_impulse(shaper) == (d.family == "impulse")
    assert protocol.is_smoother(shaper) == (d.family == "smoother")


def test_candidates_are_one_hertz_designs():
    for name, build in designs.robust_candidates():
        s = build(0.02, 0.05)
        assert s.name == name
        # a 1 Hz design cancels (or bounds) its mode at 1 Hz
        assert float(ish.residual_vibration(s, 1.0, 0.02)) <= 0.05 + 1e-9


def test_params_checks_names_and_ranges():
    with pytest.raises(ish.ParameterError, match=r"unknown parameter\(s\) 'x' for 'ei'"):
        designs.params(designs.DESIGNS["ei"], {"x": 1})
    with pytest.raises(ish.ParameterError, match=r"humps must be in 1\.\.3"):
        designs.params(designs.DESIGNS["ei"], {"humps": 4})
    with pytest.raises(ish.ParameterError, match="family"):
        designs.params(designs.DESIGNS["iir"], {"family": "bessel"})



def _study_entry(d):
    """A study file's shaper entry for design `d`: the context fields it reads, its fs."""
    context = {"frequency": 4.0, "damping": 0.03, "frequency_range": [3.5, 4.5],
               "damping_range": [0.0, 0.05], "vtol": 0.1}
    entry = {"name": d.name, "design": d.name, **{k: context[k] for k in d.uses}}
    return {**entry, "fs": 50.0} if d.needs_fs else entry


def test_every_front_end_accepts_the_registry_names(tmp_path, monkeypatch):
    names = designs.names()
    assert list(catalog.KINDS) == list(cli.design_verbs()) == list(names)
    # a study file names any registry design, and builds what the registry builds: its
    # subject is what the registry's builder returned, for the entry's context and parameters
    built = {}

    def recording(d):
        def build(context, params):
            built[d.name] = (context, params, d.build(context, params))
            return built[d.name][2]
        return dataclasses.replace(d, build=build)

    monkeypatch.setattr(designs, "DESIGNS", {k: recording(d) for k, d in designs.DESIGNS.items()})
    study = tmp_path / "study.json"
    entries = [_study_entry(d) for d in designs.DESIGNS.values()]
    study.write_text(json.dumps({"n": 4, "plant": {"frequency": 4.0, "damping": 0.03},
                                 "shapers": entries}))
    cases = study_spec.read(study).cases
    assert [c.shaper for c in cases] == list(names)
    full = designs.Context(4.0, 0.03, (3.5, 4.5), (0.0, 0.05), 0.1)
    for case, d in zip(cases, designs.DESIGNS.values(), strict=True):
        context, params, shaper = built[d.name]
        assert case.subject is shaper
        assert all(getattr(context, u) == getattr(full, u) for u in d.uses), d.name
        assert params == designs.params(d, {"fs": 50.0} if d.needs_fs else {}, 4.0), d.name
    monkeypatch.undo()
    study.write_text(json.dumps({"n": 4, "plant": {}, "shapers": [
        {"name": "x", "design": "nonsense", "frequency": 4.0}]}))
    with pytest.raises(ish.ParameterError, match="iir_box"):
        study_spec.read(study)
    # schedule(design=) takes every registry name: checked before the cells are asked for
    # (its old "cheby2", the band-stop for the box, with a warning); two tables really built
    for d in designs.DESIGNS.values():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with pytest.raises(ish.ParameterError, match="give cells"):
                ish.schedule((0.9, 1.0), lambda x: 4.0 * x, design=d.name, fs=50.0)
        legacy = d.name == "cheby2"
        assert [w.category for w in caught] == ([DeprecationWarning] if legacy else [])
    for name in ("mzv", "iir"):
        table = ish.schedule((0.9, 1.0), lambda x: 4.0 * x, (0.0, 0.02), 0.1, design=name,
                             cells=1, fs=50.0)
        assert table.design == name
        assert table.cells[0].max_residual == ish.Box(
            table.cells[0].frequency_range, (0.0, 0.02)).worst(table.cells[0].shaper).vibration
    with pytest.raises(ish.ParameterError, match="iir_box"):
        ish.schedule((0.9, 1.0), lambda x: 4.0 * x, design="nonsense", cells=1)


def test_schedule_cheby2_is_the_old_iir_box_with_a_warning():
    with pytest.warns(DeprecationWarning, match="iir_box"):
        old = ish.schedule((0.9, 1.0), lambda x: 4.0 * x, design="cheby2", cells=1, fs=50.0)
    new = ish.schedule((0.9, 1.0), lambda x: 4.0 * x, design="iir_box", cells=1, fs=50.0)
    assert old.design == "iir_box"
    assert np.array_equal(old.cells[0].shaper.sos, new.cells[0].shaper.sos)
    # an old table file saying "cheby2" reads as iir_box, without a warning
    data = new.to_dict()
    data["design"] = "cheby2"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ish.Schedule.from_dict(data).design == "iir_box"


def test_forms_cheap_flags_and_physical_units():
    formed = [n for n, d in designs.DESIGNS.items() if d.form is not None]
    assert formed == ["zv", "mzv", "zvd", "zvdd", "ei", "cv"]
    # the cheap ones: the 1 Hz forms and Kalico's six smoothers (published kernels, scaled)
    smoothers = [n for n, d in designs.DESIGNS.items() if d.family == "smoother"]
    assert smoothers == [*designs.KALICO_SMOOTHER_NAMES, "smoother_for_box"]
    assert tuple(KALICO_SMOOTHERS) == designs.KALICO_SMOOTHER_NAMES
    assert designs.cheap_names() == frozenset(formed) | set(designs.KALICO_SMOOTHER_NAMES)
    for name in formed:
        s = designs.DESIGNS[name].form(0.02, 0.05)
        # a 1 Hz form: what the design builds at 1 Hz
        built = designs.DESIGNS[name].build(designs.Context(1.0, 0.02), designs.params(
            designs.DESIGNS[name], {}))
        assert np.array_equal(s.times, built.times)
        # time_varying(form=) takes exactly these
        assert ish.time_varying(name, 0.8, 100.0).amplitudes.size == s.n_impulses
    with pytest.raises(ish.ParameterError, match="form"):
        ish.time_varying("iir", 0.8, 100.0)
    assert {n for n, d in designs.DESIGNS.items() if d.needs_fs} == {"cheby2", "iir", "iir_box"}
    # band edges are Hz; the default is a multiple of the frequency
    d = designs.DESIGNS["cheby2"]
    assert designs.params(d, {}, 4.0)["band_low"] == 0.8 * 4.0
    assert designs.params(d, {"band_low": 3.0}, 4.0)["band_low"] == 3.0
    with pytest.raises(ish.ParameterError, match="band_low"):
        designs.params(d, {})
    assert designs.lookup("zvd").label == "ZVD"


def test_a_schedule_of_smoothers_meets_its_cells_and_shapes_through_their_fir():
    # the box's smoother per cell; the table shapes (and streams) through each kernel's FIR
    table = ish.schedule((0.9, 1.0), lambda x: 4.0 * x, (0.0, 0.02), 0.1,
                         design="smoother_for_box", cells=2)
    assert table.meets
    assert all(protocol.is_smoother(c.shaper) for c in table.cells)
    for c in table.cells:
        worst = ish.Box(c.frequency_range, (0.0, 0.02)).worst(c.shaper).vibration
        assert c.max_residual == worst <= 0.1
    variable = np.full(300, 0.95)
    y = table.shape(np.ones(300), 100.0, variable)
    cell = table.shaper_at(0.95)
    assert np.allclose(y[:300], cell.shape(np.ones(300), 100.0)[:300], atol=1e-12)
    for backend in ("python", "c"):
        stream = ScheduleStream(table, 100.0, backend=backend)
        assert np.allclose(stream.process(np.ones(300), variable), y[:300], atol=1e-12)
    # Kalico's kernels placed at the cell's middle frequency (their smoother_freq) do not
    # hold a 10 % box at damping 0-0.02: the table says so instead of claiming it
    kalico = ish.schedule((0.9, 1.0), lambda x: 4.0 * x, (0.0, 0.02), 0.1,
                          design="smooth_mzv", cells=1)
    assert not kalico.meets
    assert kalico.cells[0].max_residual > 0.1


def test_a_study_of_a_smoother_is_its_own_vibration_at_the_drawn_modes():
    s = ish.smoother("smooth_mzv", 4.0)
    study = ish.monte_carlo(s, plant={"frequency": ["uniform", 3.0, 5.0],
                                      "damping": ["uniform", 0.0, 0.05]}, n=64, seed=2)
    t = study.table
    np.testing.assert_allclose(t["residual_vibration"],
                               s.vibration(t["frequency"], t["damping"]), rtol=1e-12)
    assert t["residual_vibration"].max() > 0.05  # Kalico's kernel misses part of 3-5 Hz
