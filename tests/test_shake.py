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


def _tight(t: np.ndarray) -> np.ndarray:
    # a stroke whose slowest fifth still bends fast under the smoothing: loops tightening into cusps, 5 per second
    a = 2.0 * np.pi * 5.0 * t
    return np.column_stack([300.0 * t + 40.0 * np.sin(a), 40.0 * np.cos(a) + 15.0 * np.sin(2.0 * a)])


def _pen_frame_level(X: np.ndarray, t: np.ndarray) -> tuple[float, float, float]:
    from retime.anchors import pen_frame
    from retime.correspondence import correspond
    from retime.paths import MotionPath, TimingPath, arc_length

    tm = np.linspace(0.0, 2.0, 4000)
    scr = _tight(tm)
    motion = MotionPath(tm, np.column_stack([scr, np.zeros(len(tm))]), scr, arc_length(scr), None)
    timing = TimingPath.from_arrays(t, X, 0.0, "synthetic")
    _, level = pen_frame(motion, timing, correspond("auto", motion, timing))
    return level, jitter_level(t, X, motion.size), motion.size


def test_a_take_lying_on_the_path_shakes_no_more_than_it_strays_from_it():
    # the path traced exactly (Hypothesis, test_performed_timing_is_recovered seed=1, bezier2d, hierarchy: 8.4 px
    # of shake read, the 1 % cap, and its end 38 ms early); the bend correction leaves a third of the residual
    # there (the bias is not second order), but a pen within a hundredth of a pixel of the path everywhere cannot
    # shake by pixels
    t = np.arange(0.0, 2.0, 1e-3)
    X = _tight(2.0 * (t / 2.0) ** 1.3)  # (the same path at its own pace)
    level, alone, size = _pen_frame_level(X, t)
    assert alone >= 1.0 and level <= 2e-4 * size, (level, alone)  # (the floor is 1e-4 of the size, 0.06 px)
    # a shaky pen on the same path (1 px of noise: three robust sigmas are 3 px) is as far from it as it shakes,
    # so the bound (4.5 px here) stays above its shake, and below the bend's 6.1 px
    rng = np.random.default_rng(3)
    level, alone, _ = _pen_frame_level(X + rng.normal(0.0, 1.0, X.shape), t)
    assert 3.0 <= level <= 5.5 and level <= alone, (level, alone)
