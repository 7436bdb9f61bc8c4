"""Two belts compared (a CoreXY's A and B): paired peaks, differences with intervals, a verdict.

Both measurements are identified (:func:`inputshaping.identify`); their modes are paired by the
assignment that minimizes the total relative frequency gap, a pair allowed only within
`pair_tolerance` (relative). For each pair:

- frequency difference ``f_b - f_a`` with standard error ``sqrt(se_a² + se_b²)`` (the two
  measurements are independent) and its interval with the t quantile on the Welch-Satterthwaite
  dof of the two standard errors (each mode's dof is the one of identify's own interval: a
  spectrum fit's residual scale rests on about 25 effective dof, a difference on about 50, where
  the normal quantile's nominal 5 % is 5.6 %; on 1000 seeded pairs of repeats at 40 averages it
  flagged 5.8 %, the t quantile 5.0 % [3.7, 6.5]); the run-to-run term, when kept, is a known
  variance (infinite dof);
- amplitude ratio of the peaks in dB, ``10 log10(level_b / level_a)``, each level the mean
  measured PSD over the bins within the peak's half-power width (at least the nearest bin),
  with a standard error of each level's log equal to its fit's log-PSD residual ``s`` (one
  bin's scatter: the few bins across a peak are correlated through the window, and where the
  window falls moves with the identified frequency, so averaging them gains little; on
  synthetic repeats the spread of the log level is ``s`` within 5 %). An approximation whose
  coverage is measured in the tests, not assumed.

The 5 % (``1 - confidence``) is per comparison, not per pair: with ``k`` pairs, each pair's
intervals are Bonferroni-simultaneous (at ``1 - (1 - confidence) / k``), a pair is *significant*
when its frequency interval excludes 0, and two repeats of the same belt are flagged (any pair
significant: :attr:`BeltComparison.differ`) at most at ``1 - confidence``. With one pair the
interval is the plain one. Modes without a partner are listed as unpaired. The verdict says in
words whether any pair's frequency differs significantly (Shake&Tune's similarity percentage has
no uncertainty: this is the test it lacks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize, special

from inputshaping import _validation as check

__all__ = ["BeltComparison", "BeltPair", "compare_belts"]

@dataclass(frozen=True)
class BeltPair:
    """One pair of peaks, belt A's and belt B's.

    Attributes
    ----------
    a, b : Mode
        The two modes.
    frequency_difference : float
        ``b.frequency - a.frequency`` in Hz.
    frequency_difference_se : float
        Its standard error.
    frequency_difference_interval : (float, float)
        Its interval: t quantile on :attr:`frequency_difference_dof`, at the comparison's
        confidence made simultaneous over its ``k`` pairs (``1 - (1 - confidence) / k``).
    amplitude_ratio_db, amplitude_ratio_db_se : float
        Peak height of B over A in dB, and its (approximate) standard error.
    amplitude_ratio_db_interval : (float, float)
        Its interval (normal quantile, same simultaneous level).
    significant : bool
        Whether the frequency interval excludes 0 (the comparison's false-flag rate, over all
        its pairs, is at most ``1 - confidence``).
    frequency_difference_dof : float
        Welch-Satterthwaite degrees of freedom of the standard error (inf: known variance).
    p_value : float
        Two-sided p-value of the frequency difference for this pair alone (not adjusted: the
        pair is significant when ``k * p_value < 1 - confidence``).
    """

    a: Any
    b: Any
    frequency_difference: float
    frequency_difference_se: float
    frequency_difference_interval: tuple[float, float]
    amplitude_ratio_db: float
    amplitude_ratio_db_se: float
    amplitude_ratio_db_interval: tuple[float, float]
    significant: bool
    frequency_difference_dof: float = math.inf
    p_value: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready pair.

        Returns
        -------
        dict
            ``{"a", "b", "frequency_difference", "frequency_difference_se",
            "frequency_difference_dof", "frequency_difference_interval", "p_value",
            "significant", "amplitude_ratio_db", "amplitude_ratio_db_interval"}`` (an
            infinite dof as None).
        """
        return {"a": self.a.to_dict(), "b": self.b.to_dict(),
                "frequency_difference": self.frequency_difference,
                "frequency_difference_se": self.frequency_difference_se,
                "frequency_difference_dof": (self.frequency_difference_dof
                                             if math.isfinite(self.frequency_difference_dof)
                                             else None),
                "p_value": self.p_value,
                "frequency_difference_interval": list(self.frequency_difference_interval),
                "significant": self.significant,
                "amplitude_ratio_db": self.amplitude_ratio_db,
                "amplitude_ratio_db_interval": list(self.amplitude_ratio_db_interval)}


@dataclass(frozen=True, eq=False)
class BeltComparison:
    """The comparison of two belts' resonances.

    Attributes
    ----------
    a, b : Modes
        The two identifications.
    pairs : tuple of BeltPair
        Paired peaks, by frequency.
    unpaired : tuple of (str, Mode)
        Modes without a partner, with their belt (``"a"`` or ``"b"``).
    confidence : float
        Confidence of the comparison: its false-flag rate (:attr:`differ` on two repeats of
        one belt) is at most ``1 - confidence``, over all its pairs.
    verdict : str
        The result in words.
    """

    a: Any
    b: Any
    pairs: tuple[BeltPair, ...]
    unpaired: tuple[tuple[str, Any], ...]
    confidence: float
    verdict: str

    @property
    def differ(self) -> bool:
        """Whether any pair's frequencies differ significantly (family-wise at the confidence)."""
        return any(p.significant for p in self.pairs)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready comparison.

        Returns
        -------
        dict
            ``{"pairs": [...], "unpaired": [{"belt", "mode"}], "confidence", "differ",
            "verdict"}``.
        """
        return {"pairs": [p.to_dict() for p in self.pairs],
                "unpaired": [{"belt": belt, "mode": m.to_dict()} for belt, m in self.unpaired],
                "confidence": self.confidence, "differ": self.differ, "verdict": self.verdict}

    def plot(self, ax: Any = None) -> Any:
        """Both spectra with their fits, the paired peaks and the differences' intervals.

        Parameters
        ----------
        ax : sequence of two matplotlib Axes, optional
            Where to draw (spectra, differences); a new figure if None.

        Returns
        -------
        list of matplotlib Axes
            The two axes drawn on.
        """
        from inputshaping.printer.figures import belts_plot

        return belts_plot(self, axes=ax)


def _peak(modes: Any, mode: Any) -> tuple[float, float]:
    """Mean measured PSD over the peak's half-power width, and the standard error of its log."""
    x, y = modes.x, modes.y
    df = float(np.median(np.diff(x)))
    z = mode.damping if math.isfinite(mode.damping) else mode.damping_interval[1]
    near = np.abs(x - mode.frequency) <= max(z * mode.frequency, df)
    if not near.any():
        near = np.abs(x - mode.frequency) == np.min(np.abs(x - mode.frequency))
    return float(np.mean(y[near])), mode.residual


def _se_parts(mode: Any, run_to_run: bool) -> tuple[float, float, float]:
    """A mode's statistical frequency SE, the dof of its t quantile, and its run-to-run SE (or 0).

    The dof is identify's own (``Mode.frequency_dof``: the spectrum fit's effective dof, inf for
    a normal quantile); the run-to-run term is a known variance (no dof).
    """
    from inputshaping.printer.variation import fit_se

    se = float(mode.frequency_se)
    drift = math.sqrt(max(fit_se(mode, run_to_run)**2 - se * se, 0.0))
    return se, float(mode.frequency_dof), drift


def compare_belts(a: Any, b: Any, *, confidence: float = 0.95, pair_tolerance: float = 0.1,
                  options: Mapping[str, Any] | None = None,
                  run_to_run: bool = True) -> BeltComparison:
    """Compare two belts' resonances: paired peaks with intervals and a verdict.

    Parameters
    ----------
    a, b : path, measurement or Modes
        Belt A's and belt B's measurements (Klipper resonance CSVs, what
        :mod:`inputshaping.measurements` returns, a list of repeats, or identified
        :class:`~inputshaping.Modes`).
    confidence : float, optional
        Confidence of the comparison, in (0, 1): two repeats of one belt are flagged at most at
        ``1 - confidence`` per comparison (each of ``k`` pairs tested at
        ``(1 - confidence) / k``).
    pair_tolerance : float, optional
        Largest relative frequency gap of a pair, in (0, 1).
    options : mapping, optional
        Keyword arguments of :func:`~inputshaping.identify` for both.
    run_to_run : bool, optional
        Keep identify's run-to-run repeatability (2.5 % of the frequency, measured on real
        repeats) in each frequency's standard error (default: a difference must exceed what
        repeats of one belt show; at 50 Hz about 3.5 Hz); False tests against the spectral
        noise only (:func:`~inputshaping.printer.variation.fit_se`: synthetic belts, or
        measurements back to back with nothing changed).

    Returns
    -------
    BeltComparison
        Pairs, unpaired modes and the verdict.

    Examples
    --------
    >>> import inputshaping as ish
    >>> a = ish.synthetic_resonances([(50.0, 0.05)], averages=64, seed=1)
    >>> b = ish.synthetic_resonances([(52.0, 0.05)], averages=64, seed=2)
    >>> ish.compare_belts(a, b, options={"modes": 1}, run_to_run=False).differ
    True
    """
    from inputshaping.identify import Modes, identify

    c = check.fraction("confidence", confidence)
    tol = check.fraction("pair_tolerance", pair_tolerance)
    opts = dict(options or {})
    ma, mb = (x if isinstance(x, Modes) else identify(x, **opts) for x in (a, b))
    fa = np.array([m.frequency for m in ma.modes])
    fb = np.array([m.frequency for m in mb.modes])
    gap = np.abs(fa[:, None] - fb[None, :]) / (0.5 * (fa[:, None] + fb[None, :]))
    cost = np.where(gap <= tol, gap, 1e6)
    rows, cols = optimize.linear_sum_assignment(cost)
    keep = cost[rows, cols] < 1e6
    rows, cols = rows[keep], cols[keep]
    level = 1 - (1 - c) / max(rows.size, 1)
    zq = float(special.ndtri((1 + level) / 2))
    pairs = []
    for i, j in sorted(zip(rows, cols, strict=True), key=lambda ij: fa[ij[0]]):
        m_a, m_b = ma.modes[i], mb.modes[j]
        d = m_b.frequency - m_a.frequency
        parts = [_se_parts(m, run_to_run) for m in (m_a, m_b)]
        se = math.sqrt(sum(s * s + r * r for s, _, r in parts))
        ws = sum(s**4 / nu for s, nu, _ in parts if math.isfinite(nu))
        dof = se**4 / ws if ws > 0 else math.inf
        tq = float(special.stdtrit(dof, (1 + level) / 2)) if math.isfinite(dof) else zq
        p = float(2 * special.stdtr(dof, -abs(d) / se)) if math.isfinite(dof) and se > 0 \
            else float(2 * special.ndtr(-abs(d) / se)) if se > 0 else 0.0
        (ha, sa), (hb, sb) = _peak(ma, m_a), _peak(mb, m_b)
        db = 10 * math.log10(hb / ha)
        se_db = 10 / math.log(10) * math.hypot(sa, sb)
        pairs.append(BeltPair(m_a, m_b, d, se, (d - tq * se, d + tq * se), db, se_db,
                              (db - zq * se_db, db + zq * se_db), abs(d) > tq * se, dof, p))
    unpaired = tuple([("a", ma.modes[i]) for i in range(fa.size) if i not in set(rows)]
                     + [("b", mb.modes[j]) for j in range(fb.size) if j not in set(cols)])
    return BeltComparison(ma, mb, tuple(pairs), unpaired, c, _verdict(pairs, unpaired, c))


def _verdict(pairs: list[BeltPair], unpaired: tuple, confidence: float) -> str:
    level = f"{100 * confidence:g} %" + (f" over its {len(pairs)} pairs (Bonferroni)"
                                         if len(pairs) > 1 else "")
    if not pairs:
        return "no peak of one belt has a partner on the other: the belts' spectra differ"
    flagged = [p for p in pairs if p.significant]
    lines = []
    for p in flagged:
        lo, hi = p.frequency_difference_interval
        which = "B above A" if p.frequency_difference > 0 else "B below A"
        lines.append(f"the peak near {p.a.frequency:.1f} Hz differs by "
                     f"{p.frequency_difference:+.2f} Hz [{lo:+.2f}, {hi:+.2f}] ({which}): a "
                     f"real difference at {level}, so the tensions differ")
    if not flagged:
        big = max(pairs, key=lambda p: abs(p.frequency_difference))
        lo, hi = big.frequency_difference_interval
        lines.append(f"the belts match within the measurement's resolution: the largest "
                     f"frequency difference, {big.frequency_difference:+.2f} Hz [{lo:+.2f}, "
                     f"{hi:+.2f}], is not significant at {level}")
    if unpaired:
        lines.append(f"{len(unpaired)} peak(s) without a partner: "
                     + ", ".join(f"{belt.upper()} {m.frequency:.1f} Hz" for belt, m in unpaired))
    return "; ".join(lines)
