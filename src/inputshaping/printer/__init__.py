"""The printer workbench: resonance over a variable, G-code scheduling, belt comparison.

- :mod:`.synthetic`: Klipper resonance CSVs made from known modes (the truth tests use);
- :mod:`.sample_print`: generated prints of any size for the post-processor's tests and bench;
- :mod:`.variation`: :func:`calibrate_variation`, the frequency over bed mass or height,
  with intervals and a table held to vtol over the model's band;
- :mod:`.firmware`: Klipper, Kalico, RRF, Marlin and Prusa lines for a table or a model;
- :mod:`.gcode`: the streaming post-processor inserting each cell's shaper into G-code;
- :mod:`.belts`: :func:`compare_belts`, two belts' peaks paired with intervals.
"""
