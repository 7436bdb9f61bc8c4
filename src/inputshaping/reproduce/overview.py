"""The classic shapers on the CV paper's example system (4 Hz, damping 0.03).

Writes the impulses, sensitivity curves (along frequency and along the diagonal) and surfaces of
ZV, ZVD, ZVDD and the 1-3 hump EI shapers, and a metrics table (``metrics.md``,
``metrics.json``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from inputshaping import impulse, plot
from inputshaping import sensitivity as sens
from inputshaping._files import write_text
from inputshaping.schema import jsonable

FREQUENCY, DAMPING, VTOL = 4.0, 0.03, 0.05


def shapers() -> list:
    """ZV, ZVD, ZVDD, EI, EI2, EI3 designed at the example system."""
    return [impulse.zv(FREQUENCY, DAMPING), impulse.zvd(FREQUENCY, DAMPING),
            impulse.zvdd(FREQUENCY, DAMPING),
            *(impulse.ei(FREQUENCY, DAMPING, VTOL, h) for h in (1, 2, 3))]


def metrics(shaper) -> dict:
    """Duration and the robustness metrics every comparison uses."""
    band_f = sens.robust_band(shaper, FREQUENCY, DAMPING, VTOL)
    band_d = sens.robust_band(shaper, FREQUENCY, DAMPING, VTOL, along="diagonal")
    return {
        "shaper": shaper.name, "impulses": shaper.n_impulses, "duration_s": shaper.duration,
        "band_frequency": band_f.relative_width, "band_diagonal": band_d.relative_width,
        "robust_area": sens.robust_area(shaper, (0, 2 * FREQUENCY), (0, 2 * DAMPING), VTOL),
    }


def run(out: Path) -> None:
    """Write the overview figures and metrics into `out`."""
    designed = shapers()
    f = np.linspace(0, 2 * FREQUENCY, 801)
    s = np.linspace(0, 2, 801)

    def curves(ax, along):
        for sh in designed:
            c = (sens.sensitivity_curve(sh, f, DAMPING) if along == "frequency"
                 else sens.diagonal_curve(sh, FREQUENCY, DAMPING, s))
            c.plot(ax=ax, vtol=VTOL)
        ax.set_ylim(0, 100)
        ax.set_title(f"sensitivity along {along}, f_n = {FREQUENCY:g} Hz, z_n = {DAMPING:g}")

    plot.save_figure(lambda ax: curves(ax, "frequency"), out / "sensitivity_frequency.png",
                     legend=True)
    plot.save_figure(lambda ax: curves(ax, "diagonal"), out / "sensitivity_diagonal.png",
                     legend=True)
    for sh in designed:
        surf = sens.sensitivity_surface(sh, np.linspace(0, 2 * FREQUENCY, 161),
                                        np.linspace(0, 2 * DAMPING, 81))

        def draw(ax, surf=surf, sh=sh):
            surf.plot(ax=ax, vtol=VTOL)
            ax.set_title(plot.describe(sh), fontsize=9)
            ax.set_zlim(0, 100)

        plot.save_figure(draw, out / f"surface_{sh.name}.png", projection="3d", legend=True,
                         figsize=(7.0, 4.8))
    rows = [metrics(sh) for sh in designed]
    write_text(out / "metrics.json", json.dumps(jsonable(rows), indent=2) + "\n")
    lines = ["| shaper | impulses [-] | duration [s] | band along f [-] | "
             "band along diagonal [-] | robust area [-] |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['shaper']} | {r['impulses']} | {r['duration_s']:.4f} | "
              f"{r['band_frequency']:.3f} | {r['band_diagonal']:.3f} | {r['robust_area']:.3f} |"
              for r in rows]
    write_text(out / "metrics.md",
               f"# Classic shapers at {FREQUENCY:g} Hz, damping {DAMPING:g}, vtol {VTOL:g}\n\n"
               "Band widths are relative to the nominal frequency; the robust area is the "
               "fraction of [0, 2 f_n] x [0, 2 z_n] with V <= vtol.\n\n" + "\n".join(lines) + "\n")
    print(f"overview: wrote {len(designed)} shapers' plots and metrics to {out}")
