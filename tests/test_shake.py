"""retime.shake.jitter_level: the shake of a take, not the bend of its stroke."""

from __future__ import annotations

import numpy as np

from retime.shake import jitter_level


def _loops(t: np.ndarray) -> np.ndarray:
    # a stroke that never rests: loops of 60 px radius drawn 1.5 times a second while moving on at 400 px/s
    a = 2.0 * np.pi * 1.5 * t
    return np.column_stack([400.0 * t + 60.0 * np.sin(a), 60.0 * np.cos(a)])


def test_a_stroke_traced_exactly_shows_no_shake_where_it_bends():
    # sampled at 1 kHz without noise: the 40 ms smoothing's own bias where the loops bend is not a shake (it read
    # 1.7 px, the way two shakes of such a level take to leave a rest)
    t = np.arange(0.0, 2.0, 1e-3)
    X = _loops(t)
    size = float(np.linalg.norm(np.ptp(X, axis=0)))
    assert jitter_level(t, X, size) <= 2e-4 * size  # (the floor is 1e-4 of the size)


def test_a_shaky_stroke_keeps_its_shake():
    # the same stroke with 0.5 px of sensor noise and a 1.5 px tremor at 9 Hz: about three robust sigmas of both
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 2.0, 1e-3)
    X = _loops(t) + rng.normal(0.0, 0.5, (t.shape[0], 2))
    X += 1.5 * np.column_stack([np.sin(2 * np.pi * 9.0 * t), np.cos(2 * np.pi * 9.0 * t + 0.7)])
    size = float(np.linalg.norm(np.ptp(X, axis=0)))
    level = jitter_level(t, X, size)
    assert 2.0 <= level <= 5.0, level
