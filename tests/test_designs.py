"""The one registry of designs feeds the CLI, the designer's catalog and robust()."""

import re

import pytest

import inputshaping as ish
from inputshaping import cli, designs, protocol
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
    shaper = d.build(CONTEXT, designs.params(d, {}))
    assert protocol.is_filter(shaper) == (d.family == "iir")
    assert protocol.is_impulse(shaper) == (d.family == "impulse")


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

