import json

import numpy as np
import pytest

import inputshaping as ish
from inputshaping.reproduce import PAPERS, park2002

FIGURES = ["fig01_sensitivity_existing.png", "fig02_surface_ZV.png", "fig02_surface_ZVD.png",
           "fig02_surface_EI.png", "fig04_product.png", "fig05_surface_ZV_low.png",
           "fig05_surface_ZV_high.png", "fig06_surface_CV1.png", "fig06_surface_CV2.png",
           "fig07_cv1_diagonal.png", "fig08_surface_CV3.png", "fig09_zv_minima.png",
           "fig10_cv3_vs_ei3.png", "fig11_response_nominal.png", "fig12_response_plus75.png",
           "box_robust.png"]


@pytest.fixture
def folder(reproduction):
    """What ``inputshaping reproduce park2002`` wrote (the session's one run)."""
    return reproduction.folder


@pytest.fixture
def claims(folder):
    return json.loads((folder / "claims.json").read_text())


def test_registered():
    assert PAPERS["park2002"] == ".park2002"


@pytest.mark.reproduction("park2002")
def test_figures_written(folder):
    for name in FIGURES:
        assert (folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


@pytest.mark.reproduction("park2002")
def test_claims_table_complete(folder, claims):
    assert len(claims) >= 10
    for c in claims:
        assert set(c) == {"claim", "paper", "ours", "tolerance", "holds", "note", "kind",
                          "unit", "status"}
        assert isinstance(c["holds"], bool)
        assert c["kind"] in ("paper", "finding", "target")
    report = (folder / "report.md").read_text()
    assert "| kind | claim | paper | ours | tolerance | status |" in report
    assert "| claim of the paper | 1-hump CV (5 % hump): low ZV design point" in report
    assert "| 3.4 Hz, 0.025 |" in report  # a unit per element of a (Hz, damping) pair
    for shaper in ("CV", "EI", "CV2", "EI2", "CV3", "EI3"):
        assert f"| {shaper} |" in report
    rows = json.loads((folder / "comparison.json").read_text())
    assert [r["shaper"] for r in rows] == ["CV", "EI", "CV2", "EI2", "CV3", "EI3"]


def _find(claims, text):
    return next(c for c in claims if text in c["claim"])


@pytest.mark.reproduction("park2002")
def test_claim_values_come_from_the_designs(claims):
    low = _find(claims, "low ZV design point")
    comp = ish.cv(4.0, 0.03, 1, 0.05).design["components"][0]
    assert low["ours"][0] == pytest.approx(comp["frequency"], abs=1e-4)
    assert low["ours"][1] == pytest.approx(comp["damping"], abs=1e-5)
    ei_rise = _find(claims, "EI3 residual when frequency and damping rise")
    v = float(ish.residual_vibration(ish.ei(4.0, 0.03, 0.05, 3), 7.0, 0.0525))
    assert ei_rise["ours"] == pytest.approx(v, abs=1e-3)
    cv_rise = _find(claims, "CV3 residual when frequency and damping rise")
    v = float(ish.residual_vibration(ish.cv(4.0, 0.03, 3, 0.05), 7.0, 0.0525))
    assert cv_rise["ours"] == pytest.approx(v, abs=1e-3)
    # a claim holds exactly when ours is within its tolerance of the paper's value
    for c in (ei_rise, cv_rise):
        tol = float(c["tolerance"].lstrip("+-"))
        assert c["holds"] == (abs(c["ours"] - c["paper"]) <= tol)


@pytest.mark.parametrize(("frequency", "damping"), [(4.0, 0.03), (7.0, 0.0525), (2.5, 0.0)])
def test_simulation_matches_residual_vibration(frequency, damping):
    shaper = ish.cv(4.0, 0.03, 3, 0.05)
    r = park2002.simulate(shaper, ish.SecondOrder(frequency, damping))
    assert r["simulated_eq1"] == pytest.approx(r["residual_vibration_eq1"], abs=2e-4)
    assert r["simulated_ratio"] == pytest.approx(r["residual_vibration_ratio"], abs=2e-4)
    assert np.all(np.isfinite(r["y"]))
    assert r["y"][-2000:].mean() == pytest.approx(1.0, abs=0.01)  # settles around the step


def test_every_row_has_a_kind_and_a_status_from_its_verdict():
    from inputshaping.reproduce._claims import Claim

    status = {(kind, holds): Claim("c", 1.0, 1.0, "<= 1", holds, kind=kind).status
              for kind in ("paper", "finding", "target") for holds in (True, False)}
    assert status == {("paper", True): "confirmed", ("paper", False): "NOT confirmed",
                      ("finding", True): "holds", ("finding", False): "does NOT hold",
                      ("target", True): "met", ("target", False): "MISSED"}
    assert Claim("c", "-", 2.0, "reported", True, kind="finding").status == "reported"
    with pytest.raises(TypeError):
        Claim("c", 1.0, 1.0, "<= 1", True)  # no kind: every row must say which it is
    with pytest.raises(ValueError, match="kind"):
        Claim("c", 1.0, 1.0, "<= 1", True, kind="claim")


def test_report_writes_units_and_kinds(tmp_path):
    from inputshaping.reproduce import _claims
    from inputshaping.reproduce._claims import Claim

    rows = [Claim("attenuation", "Fig. 3", [0.04247, 0.02834], ">= 20 dB", False,
                  kind="paper", unit="dB"),
            Claim("threshold", "almost none", 0.7715, "<= 0.5 deg", False, kind="target",
                  unit="deg"),
            Claim("pair", (3.4, 0.025), (3.403, 0.02553), "+-0.05 Hz", True, kind="paper",
                  unit=("Hz", ""))]
    _claims.write(tmp_path, "t", rows, ["## more"])
    report = (tmp_path / "report.md").read_text()
    assert ("| claim of the paper | attenuation | Fig. 3 | 0.04247 dB, 0.02834 dB | >= 20 dB | "
            "**NOT confirmed** |") in report
    assert "| our target | threshold | almost none | 0.7715 deg | <= 0.5 deg | **MISSED** |" \
        in report
    assert "| 3.4 Hz, 0.025 | 3.403 Hz, 0.02553 |" in report
    assert "Status: 2 NOT confirmed" not in report  # counted per status, in order of rows
    assert "Status: 1 NOT confirmed, 1 MISSED, 1 confirmed." in report
    saved = json.loads((tmp_path / "claims.json").read_text())
    assert [c["status"] for c in saved] == ["NOT confirmed", "MISSED", "confirmed"]
    assert saved[0]["unit"] == "dB"
    assert saved[0]["ours"] == [0.04247, 0.02834]  # values stay plain numbers in JSON


def test_surfaces_have_a_colorbar_and_the_vtol_contour():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    surf = ish.sensitivity_surface(ish.cv(4.0, 0.03, 3, 0.05), np.linspace(0, 8, 81),
                                   np.linspace(0, 0.06, 21))
    for kind in ("surface", "heatmap"):
        fig = plt.figure()
        ax = fig.add_subplot(projection="3d" if kind == "surface" else None)
        surf.plot(ax=ax, kind=kind, vtol=0.05)
        assert len(fig.axes) == 2  # the colorbar's axes
        assert fig.axes[1].get_ylabel() == "V [%]"
        levels = [c.levels for c in ax.collections if hasattr(c, "levels")]
        assert levels
        # at V = 5 %; on a 3-D surface a second copy rides just above the surface (level lifted
        # by 2 % of V's range) so that the surface does not hide it
        lift = 0.02 * float(np.ptp(100 * surf.vibration))
        assert [5.0] in [list(lv) for lv in levels]
        assert all(len(lv) == 1 and lv[0] in (5.0, 5.0 + lift) for lv in levels)
        assert "V = Vtol = 5 %" in ax.get_legend_handles_labels()[1][0]
        plt.close(fig)


def test_claims_summary_says_what_each_miss_is():
    from inputshaping.reproduce._claims import Claim, summary

    rows = [Claim("a", 1, 1, "", True, kind="paper"),
            Claim("b", 1, 2, "", False, kind="paper"),
            Claim("c", 1, 2, "", False, kind="paper"),
            Claim("d", 1, 2, "", False, kind="target")]
    line = summary(rows)
    assert line.startswith("1/4 claims hold (")
    assert "2 paper claims NOT confirmed: a finding about the paper" in line
    assert "1 target of ours MISSED" in line
    more = [*rows, Claim("e", 1, 2, "", False, kind="target"),
            *(Claim(x, 1, 2, "", False, kind="finding") for x in "fg")]
    assert "2 targets of ours MISSED; 2 findings of ours do NOT hold" in summary(more)
    assert summary(rows[:1]) == "1/1 claims hold"
