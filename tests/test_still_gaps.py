"""A mouse reports only when it moves: pauses without samples are read as a still pen (retime.performance)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from capture.performer import MOUSE, perform
from retime.performance import Performance, fill_still_gaps, timing_path
from retime.paths import MotionPath, arc_length


def _mouse_stream():
    """Reports every 8 ms along x, a 0.5 s pause with none, then on again (whole pixels)."""
    t = np.concatenate([np.arange(10) * 0.008, 0.072 + 0.5 + np.arange(10) * 0.008])
    x = np.concatenate([np.arange(10.0), 10.0 + np.arange(10.0)])
    return t, np.column_stack([x, np.zeros_like(x)])


def test_a_pause_without_reports_becomes_a_still_pen_then_a_step():
    t, xy = _mouse_stream()
    tf, xf, n = fill_still_gaps(t, xy)
    assert n == 1
    assert np.all(np.diff(tf) > 0)
    # the pen stays where it was last reported until one interval before the next report
    inside = (tf > t[9]) & (tf < t[10])
    assert inside.sum() >= 55
    assert np.all(xf[inside] == xy[9])
    assert tf[inside].max() == pytest.approx(t[10] - 0.008)
    # every reported sample is still there, unchanged
    keep = np.isin(tf, t)
    assert np.array_equal(tf[keep], t) and np.array_equal(xf[keep], xy)


def test_a_jump_across_a_gap_and_a_continuous_stream_are_left_alone():
    t, xy = _mouse_stream()
    far = xy.copy()
    far[10:, 0] += 80.0  # a tablet's pen lifted out of range and brought back elsewhere
    tf, xf, n = fill_still_gaps(t, far)
    assert n == 0 and tf is not None and np.array_equal(tf, t) and np.array_equal(xf, far)
    tc = np.arange(200) * 0.005  # a device that streams while still
    xc = np.column_stack([np.where(tc < 0.5, 0.0, tc - 0.5), np.zeros_like(tc)])
    tf, xf, n = fill_still_gaps(tc, xc)
    assert n == 0 and np.array_equal(tf, tc)


def test_a_pause_that_ends_in_one_long_quick_step_is_a_still_pen_too():
    # the mousedown, nothing for 0.22 s, then a quick stroke whose first report is already five steps on (a browser
    # coalesces its events: Omniglot's Korean/character11/0653_18 stroke 4 starts so)
    t = np.concatenate([[0.0], 0.229 + np.arange(20) * 0.008])
    x = np.concatenate([[0.0], 100.0 + 20.0 * np.arange(20)])
    xy = np.column_stack([x, np.zeros_like(x)])
    tf, xf, n = fill_still_gaps(t, xy)
    assert n == 1 and np.all(xf[tf < t[1]] == xy[0]) and tf[tf < t[1]].max() == pytest.approx(t[1] - 0.008)
    # a report dropped while the pen moved at that pace: its step is as long as the pace makes it
    t = np.concatenate([np.arange(10) * 0.008, 0.072 + 0.12 + np.arange(10) * 0.008])
    x = 20.0 * t / 0.008
    tf, xf, n = fill_still_gaps(t, np.column_stack([x, np.zeros_like(x)]))
    assert n == 0 and np.array_equal(tf, t)


def test_a_slow_mouse_holds_each_pixel_then_steps():
    # fast reports every 8 ms, then a slow stretch: a pixel every 40 ms (a mouse reports each pixel when it gets
    # there), then fast again
    t = np.concatenate([np.arange(20) * 0.008, 0.152 + np.arange(1, 6) * 0.04, 0.352 + np.arange(1, 20) * 0.008])
    x = np.concatenate([np.arange(20) * 3.0, 57.0 + np.arange(1, 6), 62.0 + 3.0 * np.arange(1, 20)])
    xy = np.column_stack([x, np.zeros_like(x)])
    tf, xf, pauses = fill_still_gaps(t, xy)
    assert pauses == 0  # (no pause of 0.1 s: nothing to tell the user)
    for k in range(19, 24):  # each slow pixel is held until one interval before the next report
        inside = (tf > t[k]) & (tf < t[k + 1])
        assert inside.any() and np.all(xf[inside] == xy[k])
        assert tf[inside].max() == pytest.approx(t[k + 1] - 0.008)
    # a tablet that dropped a report while the pen moved (two steps in twice the interval) is left alone
    tt = np.delete(np.arange(40) * 0.008, 20)
    xx = np.column_stack([np.delete(np.arange(40) * 3.0, 20), np.zeros(39)])
    assert fill_still_gaps(tt, xx)[0].shape[0] == 39


def test_the_timing_path_says_what_it_filled():
    t, xy = _mouse_stream()
    xy = xy * 20.0  # (pixels on a 1280 px screen)
    sc = np.column_stack([np.linspace(0, 380, 50), np.zeros(50)])
    motion = MotionPath(np.linspace(0, 1, 50), np.column_stack([sc, np.zeros(50)]), sc, arc_length(sc), None)
    tp = timing_path(Performance(t, xy), motion)
    assert tp.timing.t.shape[0] > t.shape[0]
    assert any("held still" in n for n in tp.notes)
    tp2 = timing_path(Performance(np.arange(20) * 0.008, xy), motion)
    assert tp2.timing.t.shape[0] == 20 and not any("held still" in n for n in tp2.notes)


def test_the_mouse_performer_reports_only_changes_of_whole_pixels():
    pts = np.column_stack([np.linspace(0, 400, 2000), 50 * np.sin(np.linspace(0, 3, 2000))])
    idx, times = np.array([0, 999, 1999]), np.array([0.0, 0.8, 1.6])
    ev = perform(pts, idx, times, MOUSE, seed=3, rate=125.0)
    polled = perform(pts, idx, times, replace(MOUSE, event_driven=False), seed=3, rate=125.0)
    assert np.array_equal(ev.truth, polled.truth)  # the same hand, the same truth
    assert np.all(ev.xy == np.round(ev.xy))
    assert np.all(np.any(ev.xy[1:-1] != ev.xy[:-2], axis=1))  # a report only where the pixel changed
    assert ev.t[0] == polled.t[0] and ev.t[-1] == polled.t[-1]  # the press and the release
    assert np.all(np.isin(ev.t, polled.t)) and ev.t.shape[0] < 0.8 * polled.t.shape[0]
    # the rest at the start (the reaction lag) leaves no reports after the press
    assert ev.t[1] - ev.t[0] > 0.5 * ev.lag


@pytest.mark.parametrize("name,before", [("Korean/character11/0653_18.txt#4", -5.21),
                                         ("Sanskrit/character07/0857_14.txt#0", -5.16)])
def test_a_real_mouse_that_rests_then_starts_quickly_starts_when_it_moved(name, before):
    """Omniglot strokes whose first move report comes 0.22 s after the mousedown, several steps on."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks import real_strokes as rs
    from benchmarks.fidelity_scenes import FPS

    c = rs.make_case(rs.clean(next(s for s in rs.load_omniglot() if s.name == name)))
    err = (c.retimed("auto")[0] - c.truth[0]) * FPS
    assert abs(err) <= 1.5, (name, before, err)  # (read at the first sample before: the take crept across the pause)
