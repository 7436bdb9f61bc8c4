"""Cross-validate calibrate on 44 real printer measurements against Klipper's printed picks.

Reads the Voron resonance files (``../shared/data/klipper-voron`` next to the repository, else
the copy in ``tests/data/klipper-voron``) and Klipper's printed picks
(``klipper_calibrate_shaper.tsv``, Klipper revision 84104bb). A gain measured on the file a
shaper was fitted to is not a gain, so every shaper is **chosen on one file and judged by
Klipper's remaining vibration on the other files of the same axis**: those of the same session
(repeats less than an hour apart) and those measured on other days. Klipper's printed pick for
the file is judged on the same pairs. Also: Klipper's pick replayed (:mod:`..calibrate.klipper`),
the run-to-run repeatability behind :data:`~inputshaping.calibrate.pipeline.REPEATABILITY`,
each session's repeats calibrated together, the own-file max_accel ratio, and how far +10 %
max_accel is reachable at all (:mod:`.calibrate_oracle`: an oracle that sees the judge file,
and policies chosen leave-one-session-out). Writes ``table.md`` / ``table.json``,
``oracle.md``, ``claims.json``, ``report.md`` and one file's full calibration output in
``example/``.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from inputshaping._files import write_text
from inputshaping.reproduce._claims import REPORTED, Claim, write
from inputshaping.schema import jsonable

_REPO = Path(__file__).resolve().parents[3]
_FOLDERS = (_REPO.parent / "shared" / "data" / "klipper-voron",
            _REPO / "tests" / "data" / "klipper-voron")
_EXAMPLE = "resonances_x_20220919_172212.csv"
_SLACK = 0.001
#: the families judged: our recommendation, its aggressive twin, every candidate name
RECOMMENDED, FASTEST, FOR_KLIPPER, PRINTED = ("recommended", "fastest (--aggressive)",
                                              "recommended (--firmware klipper)",
                                              "Klipper's printed pick")


def data_folder() -> Path | None:
    """The first folder holding the measurements and Klipper's table, or None."""
    return next((f for f in _FOLDERS if (f / "klipper_calibrate_shaper.tsv").is_file()), None)


def stamp(name: str) -> tuple[str, datetime]:
    """(axis, time) of a ``resonances_<axis>_YYYYMMDD_HHMMSS.csv`` name."""
    parts = Path(name).stem.split("_")
    return parts[1], datetime.strptime(parts[2] + parts[3], "%Y%m%d%H%M%S")


def sessions(names: Sequence[str]) -> list[list[str]]:
    """Files of one axis whose consecutive measurements are less than an hour apart."""
    out: list[list[str]] = []
    for n in sorted(names, key=lambda n: (stamp(n)[0], stamp(n)[1])):
        axis, t = stamp(n)
        last = out[-1][-1] if out else None
        if last and stamp(last)[0] == axis and (t - stamp(last)[1]).total_seconds() < 3600:
            out[-1].append(n)
        else:
            out.append([n])
    return out


def pairs(names: Sequence[str]) -> dict[str, list[tuple[str, str]]]:
    """(chosen on, judged on) pairs of files of one axis: ``"session"`` and ``"days"``."""
    group = {n: i for i, s in enumerate(sessions(names)) for n in s}
    out: dict[str, list[tuple[str, str]]] = {"session": [], "days": []}
    for a in names:
        for b in names:
            if a == b or stamp(a)[0] != stamp(b)[0]:
                continue
            if group[a] == group[b]:
                out["session"].append((a, b))
            elif stamp(a)[1].date() != stamp(b)[1].date():
                out["days"].append((a, b))
    return out


def chosen(cal: Any, printed: tuple[str, float]) -> dict[str, Any]:
    """The shaper of each family chosen on one file's calibration."""
    from inputshaping.calibrate import klipper

    out = {c.name: c.shaper for c in cal.candidates}
    out[RECOMMENDED] = cal.recommended.shaper
    out[FASTEST] = cal.fastest.shaper
    out[FOR_KLIPPER] = cal.for_firmware("klipper").recommended.shaper
    out[PRINTED] = klipper.klipper_shaper(*printed)
    return out


def cross_validation(cals: Mapping[str, Any], printed: Mapping[str, tuple[str, float]],
                     spectra: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Remaining vibration of every family chosen on one file and judged on the others.

    Parameters
    ----------
    cals : mapping of file name -> Calibration
        Each file calibrated alone.
    printed : mapping of file name -> (shaper_type, frequency)
        Klipper's printed pick of each file.
    spectra : mapping of file name -> (frequency, psd)
        Every file's normalized spectrum.

    Returns
    -------
    dict
        ``{family: {"session": [...], "days": [...], "session_klipper": [...],
        "days_klipper": [...], "own_ratio": [...], "own_vibration_ok": [...]}}``, vibrations
        as fractions, Klipper's printed pick judged on the same pairs beside each family.
    """
    from inputshaping.calibrate import klipper

    picks = {n: chosen(cals[n], printed[n]) for n in cals}
    families = sorted(set.intersection(*(set(p) for p in picks.values())))
    out: dict[str, dict[str, Any]] = {f: {"session": [], "days": [], "session_klipper": [],
                                          "days_klipper": [], "own_ratio": [],
                                          "own_vibration_ok": []} for f in families}
    for kind, ps in pairs(list(cals)).items():
        for a, b in ps:
            ref = klipper.remaining_vibration(picks[a][PRINTED], *spectra[b])
            for fam in families:
                out[fam][kind].append(klipper.remaining_vibration(picks[a][fam], *spectra[b]))
                out[fam][f"{kind}_klipper"].append(ref)
    for n in cals:
        ref_s = picks[n][PRINTED]
        ref_v = klipper.remaining_vibration(ref_s, *spectra[n])
        for fam in families:
            s = picks[n][fam]
            out[fam]["own_ratio"].append(klipper.max_accel(s) / klipper.max_accel(ref_s))
            out[fam]["own_vibration_ok"].append(
                klipper.remaining_vibration(s, *spectra[n]) <= ref_v + _SLACK)
    return out


def repeatability(names: Sequence[str], rows: Mapping[str, Mapping[str, str]],
                  main: Mapping[str, float]) -> dict[str, Any]:
    """Run-to-run spread of the resonance: |f / session median - 1| over every repeat.

    Parameters
    ----------
    names : sequence of str
        The files.
    rows : mapping
        Klipper's printed row of each file (its MZV fit ``mzv_hz``).
    main : mapping
        Our identified main-mode frequency of each file (Hz).

    Returns
    -------
    dict
        For ``"klipper_mzv"`` and ``"identified"``: the deviations, their median, 90th
        percentile, 75th and maximum (fractions), over sessions of at least two repeats.
    """
    out: dict[str, Any] = {}
    for key, freq in (("klipper_mzv", {n: float(rows[n]["mzv_hz"]) for n in names}),
                      ("identified", dict(main))):
        dev = []
        for s in sessions(names):
            if len(s) > 1:
                f = np.array([freq[n] for n in s])
                dev += list(np.abs(f / np.median(f) - 1.0))
        d = np.array(dev)
        out[key] = {**_spread(d), "max": float(d.max())}
    return out


def pair_drift(names: Sequence[str], rows: Mapping[str, Mapping[str, str]]
               ) -> dict[str, dict[str, float]]:
    """How far the resonance moves between two measurements of one axis (behind ``DRIFT``).

    Parameters
    ----------
    names : sequence of str
        The files.
    rows : mapping
        Klipper's printed row of each file (its MZV fit ``mzv_hz``).

    Returns
    -------
    dict
        For ``"session"`` and ``"days"`` pairs (:func:`pairs`): ``n`` and the median, 75th and
        90th percentile of ``|f_judged / f_chosen - 1|`` of Klipper's fitted MZV frequency.
    """
    out = {}
    for kind, ps in pairs(names).items():
        d = np.array([abs(float(rows[b]["mzv_hz"]) / float(rows[a]["mzv_hz"]) - 1.0)
                      for a, b in ps])
        out[kind] = _spread(d)
    return out


def _spread(d: np.ndarray) -> dict[str, Any]:
    """``n`` and the median, 75th and 90th percentile of the deviations `d`."""
    return {"n": int(d.size), "median": float(np.median(d)),
            "p75": float(np.percentile(d, 75)), "p90": float(np.percentile(d, 90))}


def _workers() -> int | None:
    """Two processes where the machine has two cores (the results are the same either way)."""
    return 2 if (os.cpu_count() or 1) >= 2 else None


def _stats(v: Sequence[float]) -> tuple[float, float]:
    a = np.asarray(v, dtype=float)
    return (float(np.median(a)), float(np.percentile(a, 90))) if a.size else (np.nan, np.nan)


def _table(cv: Mapping[str, Mapping[str, Any]]) -> tuple[list[dict[str, Any]], list[str]]:
    rows = []
    for fam, d in cv.items():
        sm, sp = _stats(d["session"])
        km, kp = _stats(d["session_klipper"])
        dm, dp = _stats(d["days"])
        kdm, kdp = _stats(d["days_klipper"])
        dirtier = float(np.mean(np.asarray(d["session"]) > np.asarray(d["session_klipper"])
                                + _SLACK)) if d["session"] else np.nan
        rows.append({"family": fam, "session_median": sm, "session_p90": sp,
                     "klipper_session_median": km, "klipper_session_p90": kp,
                     "session_dirtier": dirtier, "days_median": dm, "days_p90": dp,
                     "klipper_days_median": kdm, "klipper_days_p90": kdp,
                     "own_ratio_median": float(np.median(d["own_ratio"])),
                     "own_ratio_105": float(np.mean(np.asarray(d["own_ratio"]) >= 1.05)),
                     "own_clean": float(np.mean(d["own_vibration_ok"]))})
    order = {RECOMMENDED: 0, FOR_KLIPPER: 1, FASTEST: 2, PRINTED: 3}
    rows.sort(key=lambda r: (order.get(r["family"], 4), -r["own_ratio_median"]))

    def pct(x: float) -> str:
        return f"{100 * x:.2f}"

    lines = ["| chosen on one file: | same session: median [%] | p90 [%] | Klipper's pick: "
             "median [%] | p90 [%] | pairs dirtier than Klipper's + 0.1 pp | days apart: median "
             "[%] | p90 [%] | Klipper's pick: median [%] | p90 [%] | own file: max_accel / "
             "Klipper's (median) [-] | >= 1.05 x | vibration <= Klipper's + 0.1 pp |",
             "|" + "---|" * 14]
    lines += [f"| {r['family']} | {pct(r['session_median'])} | {pct(r['session_p90'])} | "
              f"{pct(r['klipper_session_median'])} | {pct(r['klipper_session_p90'])} | "
              f"{100 * r['session_dirtier']:.0f} % | {pct(r['days_median'])} | "
              f"{pct(r['days_p90'])} | {pct(r['klipper_days_median'])} | "
              f"{pct(r['klipper_days_p90'])} | {r['own_ratio_median']:.2f} | "
              f"{100 * r['own_ratio_105']:.0f} % | {100 * r['own_clean']:.0f} % |"
              for r in rows]
    return rows, lines


def _together(names: Sequence[str], folder: Path, printed: Mapping[str, tuple[str, float]],
              spectra: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each session of >= 3 repeats calibrated together, against Klipper on the same files."""
    from inputshaping.calibrate import calibrate, klipper

    out = []
    for s in sessions(names):
        if len(s) < 3:
            continue
        cal = calibrate([folder / n for n in s], robust=False)
        worst_each = [max(klipper.remaining_vibration(klipper.klipper_shaper(*printed[n]),
                                                      *spectra[o]) for o in s) for n in s]
        joint = klipper.klipper_pick([spectra[n] for n in s]).pick
        out.append({"files": list(s), "ours": cal.recommended.name,
                    "ours_worst": cal.recommended.vibration,
                    "ours_max_accel": cal.recommended.max_accel,
                    "klipper_picks_worst": max(worst_each),
                    "klipper_picks_best": min(worst_each),
                    "klipper_together": f"{joint.name} {joint.frequency:.1f}",
                    "klipper_together_worst": joint.vibration,
                    "klipper_together_max_accel": joint.max_accel})
    return out


def _oracle_claims(study: Mapping[str, Any]) -> list[Claim]:
    """The oracle bound of :mod:`.calibrate_oracle` against the +10 % goal, and the policies."""
    from inputshaping.reproduce import calibrate_oracle

    rows = {(r["pairs"], r["family"]): r for r in study["oracle_rows"]}
    out = []
    for kind, words in (("session", "same session"), ("days", "days apart")):
        r = rows[(kind, calibrate_oracle.EITHER)]
        k = rows[(kind, calibrate_oracle.TYPES_OWN)]
        out.append(Claim(
            f"+10 % max_accel reachable at all ({words}): the oracle (sees the judge file; "
            "Klipper's types at any frequency, A's own LP or the LP fitted to both files, "
            "vibration <= Klipper's pick + 0.1 pp on the fitted and the judged file) reaches "
            "a median >= 1.10 x Klipper's pick and >= 1.05 x on >= 80 % of pairs",
            [1.10, "80 %"], [round(r["median"], 3), f"{100 * r['share_105']:.0f} %"], ">=",
            r["median"] >= 1.10 and r["share_105"] >= 0.8,
            f"{r['n']} pairs with the LP for both files run; Klipper's types or A's own LP on "
            f"all {k['n']} pairs: median {k['median']:.3f}, {100 * k['share_105']:.0f} % >= "
            "1.05 x", kind="finding"))
    for r in study["loso"]:
        if "leave-one-session-out" in r["policy"]:
            out.append(Claim(
                f"policy '{r['policy']}': own-file max_accel median / >= 1.05 x, judged on "
                "held-out sessions", "-", [round(r["ratio_median"], 3),
                                           f"{100 * r['ratio_105']:.0f} %"], REPORTED, True,
                f"within Klipper's pick + 0.1 pp (median, p90, both pair kinds): "
                f"{'yes' if r['clean'] else 'no'}; folds chose {r['chosen']}", kind="finding"))
    return out


def _together_lines(together: list[dict]) -> list[str]:
    """The markdown table of the sessions calibrated together (one shaper for all repeats)."""
    tl = ["| session | ours | worst [%] | max_accel [mm/s²] | worst [%] of Klipper's picks "
          "(worst, best) | Klipper on them together | worst [%] | max_accel [mm/s²] |",
          "|" + "---|" * 8]
    tl += [f"| {t['files'][0][:-11]}… ({len(t['files'])}) | {t['ours']} | "
           f"{100 * t['ours_worst']:.2f} | {t['ours_max_accel']:.0f} | "
           f"{100 * t['klipper_picks_worst']:.2f}, {100 * t['klipper_picks_best']:.2f} | "
           f"{t['klipper_together']} | {100 * t['klipper_together_worst']:.2f} | "
           f"{t['klipper_together_max_accel']:.0f} |" for t in together]
    return tl


def run(out: Path, *, quick: bool = False) -> None:
    """Cross-validate every file into ``out`` (table, claims, report, one example).

    ``quick``: the oracle study on a coarse grid and one LP pair (:mod:`.calibrate_oracle`).
    """
    from inputshaping.calibrate import klipper
    from inputshaping.fleet import calibrate_each
    from inputshaping.measurements import read_resonances
    from inputshaping.reproduce import calibrate_oracle

    folder = data_folder()
    if folder is None:
        write(out, "Calibration of real measurements against Klipper", [
            Claim("measurements found", "44 files", "none", "-", False,
                  "no klipper-voron folder next to the repository or in tests/data",
                  kind="target")], [])
        return
    with (folder / "klipper_calibrate_shaper.tsv").open() as fh:
        rows = {r["file"]: r for r in csv.DictReader(fh, delimiter="\t")}
    names = list(rows)
    printed = {n: (r["recommended"], float(r["rec_hz"])) for n, r in rows.items()}
    # robust() is left out for time (it targets V <= 5 % over the identified box, not
    # Klipper's remaining vibration, and leaves several % on these files: never recommended)
    cals = dict(zip(names, calibrate_each([folder / n for n in names], errors="raise",
                                          workers=_workers(), robust=False), strict=True))
    spectra = {}
    for n in names:
        d = read_resonances(folder / n)
        spectra[n] = klipper.checked_spectrum(d.frequency, d.spectrum)
    replayed = sum(
        cals[n].reference.klipper["shaper_type"] == printed[n][0]
        and abs(cals[n].reference.klipper["frequency"] - printed[n][1]) <= 0.2 + 1e-9
        for n in names)
    old = {n: klipper.klipper_pick(spectra[n], rule="2021").pick for n in names}
    replayed_2021 = sum(old[n].name == printed[n][0]
                        and abs(old[n].frequency - printed[n][1]) <= 0.2 + 1e-9 for n in names)
    cv = cross_validation(cals, printed, spectra)
    table, lines = _table(cv)
    main = {n: cals[n].modes.main.frequency for n in names if cals[n].modes is not None}
    rep = repeatability([n for n in names if n in main], rows, main)
    moved = pair_drift(names, rows)
    write_text(out / "table.md", "\n".join(lines) + "\n")
    together = _together(names, folder, printed, spectra)
    study = calibrate_oracle.study(names, printed, spectra, quick=quick, workers=_workers())
    oracle_lines = calibrate_oracle.lines(study)
    write_text(out / "oracle.md", "\n".join(oracle_lines) + "\n")
    write_text(out / "table.json", json.dumps(jsonable(
        {"cross_validation": table, "repeatability": rep, "pair_drift": moved,
         "together": together, "oracle": {k: study[k] for k in (
             "step", "oracle_rows", "loso")}}), indent=2)
        + "\n")
    (out / "example").mkdir(exist_ok=True)
    cals[_EXAMPLE].save(out / "example")
    rec = next(r for r in table if r["family"] == RECOMMENDED)
    n = len(names)
    ok_together = [t["ours_worst"] <= t["klipper_picks_worst"] + _SLACK for t in together]
    claims = [
        Claim("Klipper's printed pick replayed (type, frequency within 0.2 Hz), rule 2025",
              ">= 90 % of files", f"{replayed}/{n}", ">= 90 %", replayed >= 0.9 * n,
              f"rule 2021 replays {replayed_2021}/{n}", kind="target"),
        Claim("same session: median remaining vibration <= Klipper's pick's + 0.1 pp",
              100 * (rec["klipper_session_median"] + _SLACK), 100 * rec["session_median"],
              "<=", rec["session_median"] <= rec["klipper_session_median"] + _SLACK,
              f"{len(cv[RECOMMENDED]['session'])} pairs", kind="target", unit="%"),
        Claim("same session: p90 remaining vibration <= Klipper's pick's + 0.1 pp",
              100 * (rec["klipper_session_p90"] + _SLACK), 100 * rec["session_p90"], "<=",
              rec["session_p90"] <= rec["klipper_session_p90"] + _SLACK, kind="target",
              unit="%"),
        Claim("days apart: median remaining vibration <= Klipper's pick's + 0.1 pp",
              100 * (rec["klipper_days_median"] + _SLACK), 100 * rec["days_median"], "<=",
              rec["days_median"] <= rec["klipper_days_median"] + _SLACK,
              f"{len(cv[RECOMMENDED]['days'])} pairs", kind="target", unit="%"),
        Claim("days apart: p90 remaining vibration <= Klipper's pick's + 0.1 pp",
              100 * (rec["klipper_days_p90"] + _SLACK), 100 * rec["days_p90"], "<=",
              rec["days_p90"] <= rec["klipper_days_p90"] + _SLACK, kind="target", unit="%"),
        Claim("own file: vibration <= Klipper's pick's + 0.1 pp", "every file",
              f"{100 * rec['own_clean']:.0f} % of files", "100 %", rec["own_clean"] == 1.0,
              kind="target"),
        Claim("own file: max_accel median >= 1.10 x Klipper's pick", 1.10,
              round(rec["own_ratio_median"], 3), ">=", rec["own_ratio_median"] >= 1.10,
              kind="target"),
        Claim("own file: max_accel >= 1.05 x Klipper's pick on >= 80 % of files", "80 %",
              f"{100 * rec['own_ratio_105']:.0f} %", ">=", rec["own_ratio_105"] >= 0.8,
              kind="target"),
        Claim("sessions of 3+ repeats calibrated together: worst vibration over them <= the "
              "worst of Klipper's picks judged on them + 0.1 pp", "every session",
              f"{sum(ok_together)}/{len(ok_together)}", "all", all(ok_together),
              kind="target"),
        Claim("run-to-run repeatability of the main frequency (p90 of |f / session median - 1|"
              ", Klipper's MZV fit; ours)", "-",
              [round(100 * rep["klipper_mzv"]["p90"], 2), round(100 * rep["identified"]["p90"],
                                                                 2)],
              REPORTED, True, f"over {rep['klipper_mzv']['n']} repeats in sessions of 2+",
              kind="finding", unit="%"),
        Claim("the resonance's move between two files of one axis (median, p75 of |f_b / f_a"
              " - 1|, Klipper's MZV fit; days apart), behind DRIFT", "-",
              [round(100 * moved["days"]["median"], 1), round(100 * moved["days"]["p75"], 1)],
              REPORTED, True, f"{moved['days']['n']} pairs days apart; same session "
              f"{100 * moved['session']['median']:.1f} / {100 * moved['session']['p75']:.1f}",
              kind="finding", unit="%"),
        *_oracle_claims(study),
    ]
    tl = _together_lines(together)
    write(out, "Calibration cross-validated on real measurements against Klipper", claims,
          ["Chosen on one file, judged by Klipper's metrics (remaining vibration over the "
           "normalized PSD above max/20, worst over dampings 0.075/0.1/0.15; max_accel for "
           "smoothing 0.12 mm at 5000 mm/s², scv 5) on the other files of the same axis: the "
           "same session (repeats < 1 h apart) and other days; Klipper's printed pick "
           f"(klipper_calibrate_shaper.tsv, revision 84104bb) on the same pairs. Data: "
           f"{folder.name}/ ({n} files).",
           "", *lines, "", "Sessions calibrated together (one shaper for all repeats):", "",
           *tl, "", "How far +10 % max_accel is reachable (oracle.md; "
           "inputshaping.reproduce.calibrate_oracle): the oracle sees the judge file; the "
           "policies below it chose their parameter on the other sessions (grid step "
           f"{100 * study['step']:.1f} %).", "", *oracle_lines])
