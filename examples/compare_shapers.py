"""Compare the classic shapers on a 4 Hz mode whose frequency and damping are uncertain."""

import numpy as np

import inputshaping as ish

f, z, vtol = 4.0, 0.03, 0.05
for shaper in (ish.zv(f, z), ish.zvd(f, z), ish.ei(f, z, vtol), ish.ei(f, z, vtol, humps=3)):
    band = ish.robust_band(shaper, f, z, vtol)
    diag = ish.robust_band(shaper, f, z, vtol, along="diagonal")
    worst = ish.residual_vibration(shaper, np.linspace(3.5, 4.5, 11), z).max()
    print(f"{shaper.name:5s} {shaper.duration * 1e3:6.1f} ms  "
          f"band {band.low:.2f}-{band.high:.2f} Hz  diagonal {diag.relative_width:.2f}  "
          f"worst V on 3.5-4.5 Hz {100 * worst:.1f} %")
