"""Run a 3-hump CV shaper sample by sample, as a motion controller does, and export it for C."""

import numpy as np

import inputshaping as ish
from inputshaping.export import c_header

fs = 1000.0
shaper = ish.cv(4.0, 0.03, humps=3)
axis = ish.StreamShaper(shaper, fs)                      # the C library when built, else numpy
command = np.ones(4000)                                  # a step to 1 (the worst case)
first = [axis.step(x) for x in command[:100]]            # one sample per control tick...
shaped = np.concatenate([first, axis.process(command[100:])])  # ...or a block at a time

# shaped over unshaped residual: V with definition="ratio" (eq. 1 of the CV paper refers it to
# the last impulse instead, which gives the 5 % hump of the design at the nominal mode)
for scale in (1.0, 1.5):                                 # nominal mode, and both 50 % higher
    mode = ish.SecondOrder(4.0 * scale, 0.03 * scale)
    r = [ish.residual_amplitude(mode.simulate(u, fs), fs, 1.0, mode) for u in (command, shaped)]
    print(f"mode x{scale:g}: residual vibration {r[0]:.4f} unshaped, {r[1]:.4f} shaped "
          f"({100 * r[1] / r[0]:.1f} %)")
header = c_header(shaper, fs, "cv3")
print(f"backend {axis.backend}; a {len(header.splitlines())}-line C header for the firmware")
