"""How much max_accel a shaper can gain over Klipper's pick and still hold on the next file.

Issue 19's goal: on its own file a median 1.10 x Klipper's max_accel (and >= 1.05 x on 80 % of
files), with the remaining vibration judged on the OTHER measurements of the axis no worse than
Klipper's pick + 0.1 pp. This study bounds what any shaper of a family can reach:

Oracle
    For a pair (A the file a shaper is fitted to, B another file of the same axis: the same
    session or days apart), the shaper of greatest Klipper max_accel whose Klipper remaining
    vibration is at most Klipper's printed pick's (for A) + 0.1 pp on A and on B. It sees the
    judge file B, so no policy choosing from the same family does better on that pair. Two
    families: (a) Klipper's five auto-tuned types at any frequency (damping_ratio 0.1, a
    geometric grid of 15 to 200 Hz, plus the pick itself), exact up to the grid's step;
    (b) the LP shaper calibrate designs for A alone (its ``LP`` candidate: A's allowance,
    where it happens to hold on B), and (c) the LP shaper of
    :func:`inputshaping.calibrate.spectral.spectrum_shaper` fitted to A and B together,
    started from (a)'s shaper (a lower bound of that family: the program holds
    ONE target on both, the smaller allowance, and is a local search from the start's duration;
    every result is checked with the exact metrics against both allowances; ratio 0 where the
    program finds none). The ratio is the shaper's max_accel over the pick's.
Realistic policies (no judge file seen), chosen by leave-one-session-out
    ``drift``: Klipper's types at any frequency, the largest max_accel vibrating at most the
    pick's + 0.1 pp on every copy of A stretched in frequency by up to ``s`` (the pick's own
    vibration on the same copy as the reference); ``raise``: the pick's type at its frequency
    raised by up to ``k``, the largest raise still within the pick + 0.1 pp on A;
    ``drift+LP``: ``drift``, or calibrate's own LP for A (b) where it has more max_accel and
    holds the same condition. For each
    session left out, the parameter is the one of the largest median own-file ratio among those
    that kept the other sessions' pairs within Klipper's pick + 0.1 pp (median and p90, same
    session and days apart) and every other file clean; it is judged only on pairs whose fitted
    file is in the session left out.

On a geometric grid ``f_i = f_0 r^i``, stretching a shaper's times by ``r^j`` is the shaper at
``f_{i-j}`` (eq. (1) depends on frequency and time through their product), so every stretch of
every grid shaper is read off one evaluation per file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from inputshaping.calibrate import klipper
from inputshaping.reproduce.calibrate import pairs, sessions

SLACK = 0.001
#: relative step of the frequency grid (full study, quick mode)
STEP, QUICK_STEP = 0.001, 0.005
LOW, HIGH = 15.0, 200.0
#: drifts (relative) and frequency raises the realistic policies choose from
DRIFTS = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.075, 0.10, 0.15)
RAISES = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.10)
#: every how many-th days-apart pair the LP oracle is run on (all same-session pairs are)
LP_DAYS_EVERY = 24

#: the oracle rows of the claims: every pair, and the pairs with the LP program for both files
TYPES_OWN = "Klipper's types, or A's own LP where it holds on B"
EITHER = "any of the three (pairs with the LP run)"

Spectrum = tuple[NDArray[np.float64], NDArray[np.float64]]


class Family:
    """Klipper's auto-tuned types on a geometric frequency grid.

    Parameters
    ----------
    step : float
        Relative step of the grid (``f_{i+1} = (1 + step) f_i``), > 0.
    low, high : float
        Grid limits (Hz).
    """

    def __init__(self, step: float = STEP, low: float = LOW, high: float = HIGH):
        self.step = float(step)
        n = math.floor(math.log(high / low) / math.log1p(step)) + 1
        self.frequency = low * (1.0 + step) ** np.arange(n)
        self.types = klipper.AUTOTUNE_SHAPERS
        self.unit = {}
        accel = []
        for name in self.types:
            s = klipper.klipper_shaper(name, 1.0)
            self.unit[name] = (np.asarray(s.amplitudes), np.asarray(s.times))
            accel.append([klipper.max_accel((s.amplitudes, s.times / f)) for f in self.frequency])
        #: max_accel (mm/s²) of each type (rows, in ``types`` order) at each grid frequency
        self.accel = np.asarray(accel)
        self.memo: dict[str, NDArray[np.float64]] = {}

    def vibration(self, spectrum: Spectrum) -> NDArray[np.float64]:
        """Klipper's remaining vibration of every type at every grid frequency: (types, n)."""
        out = []
        for name in self.types:
            a, t = self.unit[name]
            out.append(klipper.worst_remaining(a, t[None, :] / self.frequency[:, None],
                                               [spectrum], klipper.TEST_DAMPINGS))
        return np.asarray(out)

    def of(self, spectra: Mapping[str, Spectrum]) -> dict[str, NDArray[np.float64]]:
        """:meth:`vibration` of every named spectrum, each computed once per name."""
        for n, sp in spectra.items():
            if n not in self.memo:
                self.memo[n] = self.vibration(sp)
        return {n: self.memo[n] for n in spectra}

    def steps(self, drift: float) -> int:
        """Grid steps covering a relative drift (the stretch ``1 + drift`` rounded)."""
        return round(math.log1p(drift) / math.log1p(self.step))


def pick_stretched(pick: Any, spectrum: Spectrum, family: Family, m: int
                   ) -> NDArray[np.float64]:
    """The pick's remaining vibration with its times stretched by ``(1 + step)^j``, j = -m..m."""
    lam = (1.0 + family.step) ** np.arange(-m, m + 1)
    a, t = np.asarray(pick.amplitudes), np.asarray(pick.times)
    return klipper.worst_remaining(a, lam[:, None] * t[None, :], [spectrum],
                                   klipper.TEST_DAMPINGS)


def held(vib: NDArray[np.float64], reference: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Grid shapers within the reference + 0.1 pp on every stretch (types, n).

    ``vib`` is (types, n) on one spectrum; ``reference`` (2m + 1,) the pick's vibration with its
    times stretched by ``r^j``, j = -m..m. Stretching grid shaper i by ``r^j`` is shaper
    ``i - j``; stretches off the grid fail.
    """
    m = (reference.size - 1) // 2
    padded = np.pad(vib, ((0, 0), (m, m)), constant_values=np.inf)
    ok = np.ones(vib.shape, dtype=bool)
    n = vib.shape[1]
    for j in range(-m, m + 1):
        ok &= padded[:, m - j:m - j + n] <= reference[j + m] + SLACK
    return ok


def best(family: Family, ok: NDArray[np.bool_]) -> tuple[float, str, float]:
    """(max_accel, type, frequency) of the grid shaper of greatest max_accel where `ok`."""
    accel = np.where(ok, family.accel, -np.inf)
    k, i = np.unravel_index(int(np.argmax(accel)), accel.shape)
    return float(accel[k, i]), family.types[k], float(family.frequency[i])


def _lp(job: tuple[Spectrum, Spectrum, float, float, Any]) -> float:
    """max_accel of the LP found for one pair within both allowances (0 if none)."""
    from inputshaping.calibrate.spectral import spectrum_shaper

    spec_a, spec_b, allow_a, allow_b, start = job
    lp = spectrum_shaper(None, None, min(allow_a, allow_b), 1.0, spectra=[spec_a, spec_b],
                         start=start)
    if lp is None or klipper.remaining_vibration(lp, *spec_a) > allow_a + 1e-12 or (
            klipper.remaining_vibration(lp, *spec_b) > allow_b + 1e-12):
        return 0.0
    return klipper.max_accel(lp)


def _own_lp(job: tuple[Spectrum, float, float]) -> Any:
    """The LP calibrate designs for one file alone (its ``LP`` candidate), or None."""
    from inputshaping.calibrate.spectral import spectrum_shaper

    spectrum, target, period = job
    return spectrum_shaper(None, None, target, period, spectra=[spectrum])


def _map(fn: Any, jobs: list[Any], workers: int | None) -> list[Any]:
    if workers and workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(workers) as pool:
            return list(pool.map(fn, jobs))
    return [fn(j) for j in jobs]


def oracle(names: Sequence[str], printed: Mapping[str, tuple[str, float]],
           spectra: Mapping[str, Spectrum], *, family: Family, lp_pairs: int | None = None,
           workers: int | None = None) -> dict[str, Any]:
    """The oracle bound on every pair (module docstring).

    Parameters
    ----------
    names : sequence of str
        Files (``resonances_<axis>_<date>_<time>.csv``).
    printed : mapping
        Klipper's printed pick (type, frequency) of each file.
    spectra : mapping
        Each file's Klipper-normalized spectrum.
    family : Family
        The grid of Klipper's types.
    lp_pairs : int, optional
        At most this many pairs get the LP oracle (default: every same-session pair and every
        :data:`LP_DAYS_EVERY`-th days-apart pair).
    workers : int, optional
        Processes for the LP programs.

    Returns
    -------
    dict
        ``{"session": [...], "days": [...]}``, one row per pair: ``a``, ``b``, ``klipper``
        (the type oracle's ratio), ``type``, ``frequency``, ``lp`` (the LP fitted to both
        files, nan where not run), ``lp_own`` (A's own LP where it holds on B, else 0),
        ``types_own`` (the larger of ``klipper`` and ``lp_own``) and ``both`` (the largest);
        ``"files"``: per file, A's own LP's ratio on A (``lp_own_file``) and the type oracle
        holding on A alone (``own_file``), on A and every other file of its axis at once
        (``all_files``), and on A's session (``session_files``).
    """
    picks = {n: klipper.klipper_shaper(*printed[n]) for n in names}
    accel = {n: klipper.max_accel(picks[n]) for n in names}
    vib = family.of({n: spectra[n] for n in names})
    allow = {(a, b): klipper.remaining_vibration(picks[a], *spectra[b]) + SLACK
             for a in names for b in names if a == b or a.split("_")[1] == b.split("_")[1]}
    out: dict[str, Any] = {}
    jobs, where = [], []
    for kind, ps in pairs(list(names)).items():
        rows = []
        for i, (a, b) in enumerate(ps):
            ok = (vib[a] <= allow[(a, a)]) & (vib[b] <= allow[(a, b)])
            acc, name, freq = best(family, ok)
            # the pick itself always qualifies (the grid may step over its frequency)
            acc = max(acc, accel[a])
            rows.append({"a": a, "b": b, "klipper": acc / accel[a], "type": name,
                         "frequency": freq, "lp": math.nan, "lp_own": math.nan})
            if kind == "session" or i % LP_DAYS_EVERY == 0:
                start = klipper.klipper_shaper(name, freq) if acc > accel[a] else picks[a]
                jobs.append((spectra[a], spectra[b], allow[(a, a)], allow[(a, b)], start))
                where.append((kind, len(rows) - 1))
        out[kind] = rows
    own_files = list(names)
    if lp_pairs is not None:
        jobs, where, own_files = jobs[:lp_pairs], where[:lp_pairs], own_files[:lp_pairs]
    for (kind, i), acc in zip(where, _map(_lp, jobs, workers), strict=True):
        out[kind][i]["lp"] = acc / accel[out[kind][i]["a"]]
    # calibrate's own LP for A (target as calibrate sets it, durations from Klipper's MZV fit)
    own = dict(zip(own_files, _map(_own_lp, [(
        spectra[n], allow[(n, n)] - 0.01 * SLACK,
        1.0 / klipper.fit_family("mzv", *spectra[n]).frequency) for n in own_files], workers),
        strict=True))
    for rows in (out["session"], out["days"]):
        for r in rows:
            lp = own.get(r["a"], False)
            if lp is not False:
                holds = lp is not None and klipper.remaining_vibration(
                    lp, *spectra[r["b"]]) <= allow[(r["a"], r["b"])] + 1e-12
                r["lp_own"] = klipper.max_accel(lp) / accel[r["a"]] if holds else 0.0
            r["types_own"] = max(r["klipper"], np.nan_to_num(r["lp_own"]))
            r["both"] = max(r["types_own"], np.nan_to_num(r["lp"]))
    group = {n: k for k, s in enumerate(sessions(names)) for n in s}
    files = []
    for a in names:
        axis = a.split("_")[1]
        others = [b for b in names if b != a and b.split("_")[1] == axis]
        same = [b for b in others if group[b] == group[a]]
        row = {"a": a}
        for key, judged in (("own_file", [a]), ("all_files", others), ("session_files", same)):
            ok = vib[a] <= allow[(a, a)]
            for b in judged:
                ok &= vib[b] <= allow[(a, b)]
            row[key] = max(best(family, ok)[0], accel[a]) / accel[a] if judged else math.nan
        lp = own.get(a)
        row["lp_own_file"] = math.nan if lp is None else klipper.max_accel(lp) / accel[a]
        files.append(row)
    out["files"] = files
    out["own_lp"] = own
    return out


def _median_share(x: Sequence[float]) -> tuple[float, float, int]:
    a = np.asarray([v for v in x if not math.isnan(v)], dtype=float)
    if not a.size:
        return math.nan, math.nan, 0
    return float(np.median(a)), float(np.mean(a >= 1.05 - 1e-12)), int(a.size)


def oracle_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Median ratio and share >= 1.05 x of each oracle column, by pair kind."""
    rows = []
    for kind in ("session", "days"):
        ps = result[kind]
        lp_run = [r for r in ps if not math.isnan(r["lp"])]
        for label, values in (
                ("Klipper's types, any frequency", [r["klipper"] for r in ps]),
                (TYPES_OWN, [r["types_own"] for r in ps]),
                ("Klipper's types (pairs with the LP run)", [r["klipper"] for r in lp_run]),
                ("LP fitted to A and B", [r["lp"] for r in lp_run]),
                (EITHER, [r["both"] for r in lp_run])):
            med, share, n = _median_share(values)
            rows.append({"pairs": kind, "family": label, "n": n, "median": med,
                         "share_105": share})
    for key, label in (("own_file", "Klipper's types, clean on A only (fitted file: not a "
                                    "gain)"),
                       ("lp_own_file", "A's own LP on A (fitted file: not a gain)"),
                       ("session_files", "Klipper's types, clean on A's whole session"),
                       ("all_files", "Klipper's types, clean on every other file of A's axis")):
        med, share, n = _median_share([r[key] for r in result["files"]])
        rows.append({"pairs": "files", "family": label, "n": n, "median": med,
                     "share_105": share})
    return rows


def _policy_choices(kind: str, names: Sequence[str], printed: Mapping[str, tuple[str, float]],
                    spectra: Mapping[str, Spectrum], *, family: Family,
                    vib: Mapping[str, NDArray[np.float64]], own_lp: Mapping[str, Any]
                    ) -> dict[float, dict[str, Any]]:
    """{parameter: {file: (type, frequency) or ("LP", file)}} of a realistic policy."""
    out: dict[float, dict[str, Any]] = {}
    picks = {n: klipper.klipper_shaper(*printed[n]) for n in names}
    if kind in ("drift", "drift+LP"):
        for s in DRIFTS:
            m = family.steps(s)
            chosen = {}
            for n in names:
                ref = pick_stretched(picks[n], spectra[n], family, m)
                acc, name, freq = best(family, held(vib[n], ref))
                chosen[n] = (name, freq) if acc > klipper.max_accel(picks[n]) else printed[n]
                lp = own_lp.get(n)
                if kind == "drift+LP" and lp is not None and klipper.max_accel(lp) > max(
                        acc, klipper.max_accel(picks[n])) and np.all(
                        pick_stretched(lp, spectra[n], family, m) <= ref + SLACK):
                    chosen[n] = ("LP", n)
            out[s] = chosen
        return out
    raised = {}
    for n in names:
        name, f = printed[n]
        own = klipper.remaining_vibration(picks[n], *spectra[n]) + SLACK
        raised[n] = [r for r in RAISES if r == 0 or klipper.remaining_vibration(
            klipper.klipper_shaper(name, f * (1.0 + r)), *spectra[n]) <= own]
    for k in RAISES:
        out[k] = {n: (printed[n][0], printed[n][1] * (1.0 + max(r for r in raised[n] if r <= k)))
                  for n in names}
    return out


class _Judge:
    """Klipper's remaining vibration of (type, frequency) shapers on files, memoized."""

    def __init__(self, spectra: Mapping[str, Spectrum], own_lp: Mapping[str, Any]):
        self.spectra, self.own_lp, self.memo = spectra, own_lp, {}

    def shaper(self, key: tuple[str, Any]) -> Any:
        """The shaper of a key: ``(type, frequency)`` or ``("LP", file)`` (that file's LP)."""
        return self.own_lp[key[1]] if key[0] == "LP" else klipper.klipper_shaper(*key)

    def __call__(self, shaper: tuple[str, Any], file: str) -> float:
        key = (shaper, file)
        if key not in self.memo:
            self.memo[key] = klipper.remaining_vibration(self.shaper(shaper),
                                                         *self.spectra[file])
        return self.memo[key]

    def judged(self, chosen: Mapping[str, tuple[str, float]], files: Sequence[str],
               ps: Mapping[str, list], printed: Mapping[str, tuple[str, float]]
               ) -> dict[str, Any]:
        """Vibrations on `ps` (pairs whose fitted file is in `files`), own-file ratios."""
        out: dict[str, Any] = {}
        for kind, pp in ps.items():
            sel = [(a, b) for a, b in pp if a in files]
            out[kind] = [self(chosen[a], b) for a, b in sel]
            out[f"{kind}_klipper"] = [self(printed[a], b) for a, b in sel]
        out["ratio"] = [klipper.max_accel(self.shaper(chosen[n]))
                        / klipper.max_accel(klipper.klipper_shaper(*printed[n])) for n in files]
        out["own_ok"] = [self(chosen[n], n) <= self(printed[n], n) + SLACK for n in files]
        return out


def _clean(j: Mapping[str, Any]) -> bool:
    """Median and p90 within Klipper's + 0.1 pp on both pair kinds, every own file clean."""
    for kind in ("session", "days"):
        if not j[kind]:
            continue
        for q in (50, 90):
            if np.percentile(j[kind], q) > np.percentile(j[f"{kind}_klipper"], q) + SLACK:
                return False
    return all(j["own_ok"])


def loso(names: Sequence[str], printed: Mapping[str, tuple[str, float]],
         spectra: Mapping[str, Spectrum], *, family: Family,
         own_lp: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The realistic policies, each parameter chosen leaving the judged session out.

    ``own_lp``: calibrate's LP of each file (:func:`oracle`'s ``own_lp``); with it, the
    ``drift+LP`` policy also takes that LP where it holds the drift condition and is faster.

    Returns
    -------
    dict
        Per policy: ``chosen`` (the parameter of each fold), the held-out judgement
        (``session``, ``days`` vibrations and Klipper's on the same pairs, ``ratio``,
        ``own_ok``) and ``fitted``: the same for the parameter chosen on all files (judged on
        its own fit, for comparison only).
    """
    vib = family.of({n: spectra[n] for n in names})
    ps = pairs(list(names))
    own = dict(own_lp or {})
    judge = _Judge(spectra, own)
    out = {}
    for kind in ("drift", "raise", *(("drift+LP",) if own else ())):
        choices = _policy_choices(kind, names, printed, spectra, family=family, vib=vib,
                                  own_lp=own)

        def fit(train: Sequence[str], choices: Mapping[float, Any] = choices) -> float:
            tp = {k: [(a, b) for a, b in v if b in train] for k, v in ps.items()}
            score = {}
            for p, chosen in choices.items():
                j = judge.judged(chosen, train, tp, printed)
                if _clean(j):
                    r = np.asarray(j["ratio"])
                    score[p] = (float(np.median(r)), float(np.mean(r >= 1.05)))
            return max(score, key=lambda p: (score[p], -p)) if score else 0.0

        folds, held_out = [], {"session": [], "days": [], "session_klipper": [],
                               "days_klipper": [], "ratio": [], "own_ok": []}
        for g in sessions(names):
            p = fit([n for n in names if n not in g])
            folds.append(p)
            j = judge.judged(choices[p], g, ps, printed)
            for key in held_out:
                held_out[key] += j[key]
        p_all = fit(list(names))
        out[kind] = {"chosen": folds, **held_out, "all_files_choice": p_all,
                     "fitted": judge.judged(choices[p_all], names, ps, printed)}
    return out


def loso_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The held-out table: vibrations against Klipper's and the own-file ratio, per policy."""
    rows = []
    for kind, d in result.items():
        for label, j in ((f"{kind} (leave-one-session-out)", d),
                         (f"{kind} {d['all_files_choice']:g} (fitted on all files, "
                          "judged on them)", d["fitted"])):
            row = {"policy": label, "ratio_median": float(np.median(j["ratio"])),
                   "ratio_105": float(np.mean(np.asarray(j["ratio"]) >= 1.05 - 1e-12)),
                   "own_clean": float(np.mean(j["own_ok"])), "clean": _clean(j)}
            for k in ("session", "days"):
                for q in (50, 90):
                    row[f"{k}_p{q}"] = float(np.percentile(j[k], q)) if j[k] else math.nan
                    row[f"{k}_klipper_p{q}"] = (float(np.percentile(j[f"{k}_klipper"], q))
                                                if j[k] else math.nan)
            rows.append(row)
        rows[-2]["chosen"] = list(d["chosen"])
    return rows


def study(names: Sequence[str], printed: Mapping[str, tuple[str, float]],
          spectra: Mapping[str, Spectrum], *, quick: bool = False,
          workers: int | None = None) -> dict[str, Any]:
    """The oracle bound and the realistic policies on the files (module docstring).

    Parameters
    ----------
    names, printed, spectra
        As :func:`oracle`.
    quick : bool, optional
        A coarse grid (0.5 %) and the LP oracle on one pair: seconds, for the tests.
    workers : int, optional
        Processes for the LP programs.

    Returns
    -------
    dict
        ``oracle`` (:func:`oracle`), ``oracle_rows``, ``loso`` rows (:func:`loso_rows`) and
        the grid ``step``.
    """
    family = Family(QUICK_STEP if quick else STEP)
    orc = oracle(names, printed, spectra, family=family, lp_pairs=1 if quick else None,
                 workers=workers)
    own = orc.pop("own_lp")
    rows = oracle_rows(orc)
    rows.append(aggregate(names, printed, spectra, own))
    return {"step": family.step, "oracle": orc, "oracle_rows": rows,
            "loso": loso_rows(loso(names, printed, spectra, family=family, own_lp=own))}


def aggregate(names: Sequence[str], printed: Mapping[str, tuple[str, float]],
              spectra: Mapping[str, Spectrum], own_lp: Mapping[str, Any]) -> dict[str, Any]:
    """The goal's own rule, seen by an oracle: which files may take their own LP.

    Files take calibrate's LP for them (the others Klipper's pick), greedily by decreasing
    max_accel ratio (then, again, by increasing harm: what the LP adds to the pick's vibration
    on the files judged), while the median and p90 over the same-session and the days-apart
    pairs stay within Klipper's pick's + 0.1 pp (the issue's rule, looser than pair by pair);
    the better of the two. A feasible choice seen with every judge file: a lower bound of that
    oracle (a row of :func:`oracle_rows`, pair kind ``"files"``).
    """
    judge = _Judge(spectra, own_lp)
    ps = pairs(list(names))
    lp = {n: own_lp[n] for n in names if own_lp.get(n) is not None}
    gain = {n: klipper.max_accel(lp[n]) / klipper.max_accel(klipper.klipper_shaper(*printed[n]))
            for n in lp}
    # what a file's LP adds to the pick's vibration on the files judged against it
    harm = {n: sum(max(judge(("LP", n), b) - judge(printed[n], b), 0.0)
                   for kind in ps.values() for a, b in kind if a == n) for n in lp}

    def chosen(files: set[str]) -> dict[str, Any]:
        return {n: ("LP", n) if n in files else printed[n] for n in names}

    found = []
    for key in (lambda n: -gain[n], lambda n: harm[n]):
        taken: set[str] = set()
        for n in sorted((n for n in lp if gain[n] > 1.0), key=key):
            if _clean(judge.judged(chosen(taken | {n}), names, ps, printed)):
                taken.add(n)
        found.append((*_median_share([gain[n] if n in taken else 1.0 for n in names]),
                      len(taken)))
    med, share, count, taken_n = max(found)
    return {"pairs": "files", "family": "A's own LP on the files an oracle lets take it, median "
            "and p90 rule (greedy)", "n": count, "median": med, "share_105": share,
            "taken": taken_n}


def lines(result: Mapping[str, Any]) -> list[str]:
    """The two markdown tables of the study."""
    out = ["| judged on | family | n [-] | oracle max_accel / Klipper's pick on A: median [-] "
           "| >= 1.05 x [%] |", "|" + "---|" * 5]
    out += [f"| {r['pairs']} | {r['family']} | {r['n']} | {r['median']:.3f} | "
            f"{100 * r['share_105']:.0f} |" for r in result["oracle_rows"]]
    out += ["", "| policy | own max_accel / Klipper's: median [-] | >= 1.05 x [%] | own file "
            "clean [%] | same session: median [%] | p90 [%] | Klipper's: median [%] | p90 [%] "
            "| days apart: median [%] | p90 [%] | Klipper's: median [%] | p90 [%] | within "
            "Klipper's + 0.1 pp |", "|" + "---|" * 13]
    for r in result["loso"]:
        cells = [f"{100 * r[k]:.2f}" for k in (
            "session_p50", "session_p90", "session_klipper_p50", "session_klipper_p90",
            "days_p50", "days_p90", "days_klipper_p50", "days_klipper_p90")]
        out.append(f"| {r['policy']} | {r['ratio_median']:.3f} | {100 * r['ratio_105']:.0f} | "
                   f"{100 * r['own_clean']:.0f} | " + " | ".join(cells)
                   + f" | {'yes' if r['clean'] else 'no'} |")
    return out
