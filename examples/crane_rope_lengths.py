"""Shape a crane move for a 0.8 m rope and check it on other rope lengths (hoisting)."""

import numpy as np

import inputshaping as ish

crane = ish.Crane2D()                                  # Table 1 of Noh & Park 1999
fs = 100.0
move = ish.trapezoidal_velocity(1.2, 0.4, 0.5, fs)     # 1.2 m, 0.4 m/s, 0.5 m/s^2
shapers = {"ZV": ish.zv(crane.natural_frequency),
           "Cheby2": ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs)}
commands = {"unshaped": move} | {n: ish.shape_velocity(move, s, fs).velocity
                                 for n, s in shapers.items()}
lengths = [0.4, 0.6, 0.8, 1.0, 1.2]
cranes = [crane.with_rope_length(length) for length in lengths for _ in commands]
velocities = [v for _ in lengths for v in commands.values()]
batch = ish.simulate_crane_batch(cranes, velocities, velocities, fs, duration=20.0)
residual = np.degrees(batch.metrics["residual_swing_x"]).reshape(len(lengths), -1)
print("rope [m]  " + "  ".join(f"{name:>9}" for name in commands) + "   residual swing [deg]")
for length, row in zip(lengths, residual, strict=True):
    print(f"{length:8.2f}  " + "  ".join(f"{r:9.3f}" for r in row))
