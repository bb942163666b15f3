"""``sim:`` — simulated strokes, deterministic from a seed.

- :mod:`capture.sim.device` — the ``sim:`` device: built-in shapes or a path traced at a rate, with
  noise, dropouts, pen lifts, a simulated device clock, or the human performer model of
  :mod:`capture.performer`.

Importing this package imports no window, camera or HID code.
"""
