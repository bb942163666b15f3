"""A pen held still at a key's point: the key at the middle of its visit there (retime.follow_raw.rest_middles).

People drawing with a mouse stop at a stroke's corners, often for a quarter of a second or more
(Omniglot's strokes, benchmarks/real_strokes.py).  A corner that the animation's curve rounds is
a pass, read where the pen crosses the key's line: with the mouse still on the point the whole
time, that crossing was the rest's first or last moment, and the key came up to half the rest
(11 frames on one stroke) early or late.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import real_strokes as rs  # noqa: E402
from benchmarks.fidelity_scenes import FPS  # noqa: E402
from retime.follow_raw import rest_middles  # noqa: E402
from retime.performance import STILL_GAP, fill_still_gaps  # noqa: E402


def _mouse_take(points: list[tuple[float, float]], holds: dict[int, float], dt: float = 0.008):
    """A mouse's reports along ``points`` (one per ``dt`` s), held ``holds[i]`` s at point ``i``; gaps filled."""
    t, xy, now = [], [], 0.0
    for i, p in enumerate(points):
        t.append(now)
        xy.append(p)
        now += holds.get(i, 0.0) + dt
    return fill_still_gaps(np.array(t), np.array(xy, dtype=float))[:2]


def _one_key(t, xy, P, T0, turn=False, d=(0.0, 0.0)):
    T, dist = np.array([T0]), np.array([0.0])
    rest_middles(T, dist, xy, t, np.array([0]), np.array([t.shape[0] - 1]), np.array([P], dtype=float),
                 np.array([turn]), np.array([d], dtype=float))
    return float(T[0]), float(dist[0])


def test_a_pass_read_at_the_end_of_a_rest_on_its_point_moves_to_the_rest_s_middle() -> None:
    # along y = 0 a pixel per report, 0.5 s still at x = 10
    t, xy = _mouse_take([(x, 0.0) for x in range(21)], {10: 0.5})
    i = np.nonzero(xy[:, 0] == 10)[0]
    arrive, last = float(t[i[0]]), float(t[i[-1]])
    assert last - arrive > 0.45
    T, dist = _one_key(t, xy, (10.0, 0.0), last + 0.004)  # (a crossing read as the pen left)
    assert T == pytest.approx(0.5 * (arrive + last), abs=1e-12) and dist == 0.0
    T, _ = _one_key(t, xy, (10.0, 0.0), arrive)  # (or as it arrived)
    assert T == pytest.approx(0.5 * (arrive + last), abs=1e-12)


def test_a_rest_a_pixel_from_the_point_counts_and_one_further_does_not() -> None:
    t, xy = _mouse_take([(x, 0.0) for x in range(21)], {10: 0.5})
    i = np.nonzero(xy[:, 0] == 10)[0]
    # (the point is the pixel after the rest: the visit runs from the rest to the pixel after the point)
    middle = 0.5 * (t[i[0]] + t[np.nonzero(xy[:, 0] == 12)[0][0]])
    T, dist = _one_key(t, xy, (11.0, 0.0), float(t[i[-1]] + 0.008))
    assert T == pytest.approx(middle, abs=1e-12) and dist == 0.0
    T0 = float(t[np.nonzero(xy[:, 0] == 12)[0][0]])
    assert _one_key(t, xy, (12.0, 0.0), T0)[0] == T0  # (two pixels on: the pen passed it, after the rest)


def test_a_rest_beside_the_point_then_a_slow_way_on_past_it_is_timed_at_the_visit_s_middle() -> None:
    # a pixel short of the point for 0.11 s, on the point for one report, a pixel past it for 0.08 s (Omniglot's
    # Early_Aramaic/character10/0260_07 key 3): the pen crept through the point; the rest's own middle was early
    t, xy = _mouse_take([(x, 0.0) for x in range(21)], {9: 0.11, 10: 0.01, 11: 0.08})
    first9, last11 = float(t[np.nonzero(xy[:, 0] == 9)[0][0]]), float(t[np.nonzero(xy[:, 0] == 11)[0][-1]])
    T, _ = _one_key(t, xy, (10.0, 0.0), float(t[np.nonzero(xy[:, 0] == 10)[0][0]]))
    assert T == pytest.approx(0.5 * (first9 + last11), abs=1e-12)


def test_a_slow_pass_and_a_short_pause_are_not_rests() -> None:
    # a mouse creeping a pixel at a time reports each when it reaches it: its held positions last a few
    # reports, under the STILL_GAP a rest needs, and the crossing's reading stays
    hold = 0.5 * STILL_GAP
    t, xy = _mouse_take([(x, 0.0) for x in range(21)], {i: hold for i in range(8, 13)})
    i = np.nonzero(xy[:, 0] == 10)[0]
    assert i.size > 2  # (filled: the position repeats)
    T0 = float(t[i[-1]])
    assert _one_key(t, xy, (10.0, 0.0), T0)[0] == T0


def test_a_mouse_creeping_a_pixel_at_a_time_does_not_rest_however_long_it_holds_each() -> None:
    # a pixel every 0.128 s (longer than STILL_GAP), over twenty pixels: each held as long as the last
    t, xy = _mouse_take([(x, 0.0) for x in range(61)], {i: 0.12 for i in range(20, 41)})
    i = np.nonzero(xy[:, 0] == 30)[0]
    assert t[i[-1]] - t[i[0]] >= STILL_GAP
    T0 = float(t[i[0]] + 0.01)
    assert _one_key(t, xy, (30.0, 0.0), T0)[0] == T0
    # and one held three times as long as its neighbours is a rest
    t, xy = _mouse_take([(x, 0.0) for x in range(61)], {**{i: 0.12 for i in range(20, 41)}, 30: 0.4})
    i = np.nonzero(xy[:, 0] == 30)[0]
    assert _one_key(t, xy, (30.0, 0.0), float(t[i[0]] + 0.01))[0] == pytest.approx(0.5 * (t[i[0]] + t[i[-1]]))


def test_a_device_that_reports_fractions_rests_only_where_it_repeats_itself() -> None:
    rng = np.random.default_rng(4)
    t = np.arange(400) * 0.005
    xy = np.column_stack([np.linspace(0, 40, 400), np.zeros(400)]) + rng.normal(0, 0.05, (400, 2))
    T0 = float(t[200])
    assert _one_key(t, xy, tuple(xy[200]), T0)[0] == T0  # (no two samples alike: nothing to read)


def test_a_turn_moves_only_for_a_rest_at_the_pen_s_furthest_reach() -> None:
    # out along x to 10 and back; the tip key at x = 10, the turn's direction +x
    out = [(float(x), 0.0) for x in range(11)]
    back = [(float(x), 0.0) for x in range(9, -1, -1)]
    # still at the tip: the middle of the rest
    t, xy = _mouse_take(out + back, {10: 0.4})
    i = np.nonzero(xy[:, 0] == 10)[0]
    T, _ = _one_key(t, xy, (10.0, 0.0), float(t[i[-1]]), turn=True, d=(1.0, 0.0))
    assert T == pytest.approx(0.5 * (t[i[0]] + t[i[-1]]), abs=1e-12)
    # resting a pixel short of the tip, then a quick step to it and back: the tip times the turn
    t, xy = _mouse_take(out + back, {9: 0.4, 11: 0.4})
    j = int(np.nonzero(xy[:, 0] == 10)[0][0])
    assert _one_key(t, xy, (10.0, 0.0), float(t[j]), turn=True, d=(1.0, 0.0))[0] == float(t[j])


def test_a_turn_s_tip_is_timed_by_every_sample_at_the_pen_s_furthest_reach() -> None:
    # up to y = 10, where the mouse wobbles a pixel sideways before resting; the rest is the last part of the tip
    up = [(0.0, float(y)) for y in range(11)]
    down = [(0.0, float(y)) for y in range(9, -1, -1)]
    t, xy = _mouse_take(up + [(1.0, 10.0), (0.0, 10.0)] + down, {10: 0.03, 11: 0.03, 12: 0.15})
    tip = np.nonzero(xy[:, 1] == 10)[0]
    T, _ = _one_key(t, xy, (0.0, 10.0), float(t[tip[-1]]), turn=True, d=(0.0, 1.0))
    assert T == pytest.approx(0.5 * (t[tip[0]] + t[tip[-1]]), abs=1e-12)


def test_a_rest_nearer_the_next_key_s_point_is_left_to_that_key() -> None:
    # keys a pixel apart (a baked curve), the pen resting on the second
    t, xy = _mouse_take([(x, 0.0) for x in range(21)], {10: 0.5})
    i = np.nonzero(xy[:, 0] == 10)[0]
    before, first = float(t[np.nonzero(xy[:, 0] == 9)[0][0]]), float(t[i[0]])
    T, dist = np.array([before, first]), np.zeros(2)
    rest_middles(T, dist, xy, t, np.array([0, 0]), np.array([t.shape[0] - 1] * 2), np.array([[9.0, 0.0], [10.0, 0.0]]),
                 np.array([False, False]), np.zeros((2, 2)))
    assert T[0] == before and T[1] == pytest.approx(0.5 * (t[i[0]] + t[i[-1]]), abs=1e-12)


# --------------------------------------------------------------------------- real strokes
#: Omniglot strokes (mouse, browser events) whose pen rests at a corner key for 0.5-1.2 s, the key, and its
#: error in frames before rest_middles (read at the rest's first or last moment); the last two rest a unit short
#: of the point and creep on past it, read -1.43 and +1.16 frames at the middle of the rest alone
RESTING = [
    ("Greek/character13/0406_06.txt#0", 4, +8.47),
    ("Tagalog/character09/0901_08.txt#1", 6, +8.78),
    ("Balinese/character02/0109_08.txt#0", 16, +9.07),
    ("Balinese/character02/0109_08.txt#0", 18, +11.08),
    ("Balinese/character12/0119_07.txt#0", 2, -8.32),
    ("Korean/character30/0672_04.txt#3", 6, -7.64),
    ("Early_Aramaic/character10/0260_07.txt#0", 3, +0.25),
    ("Korean/character33/0675_19.txt#0", 1, +0.54),
]


@pytest.fixture(scope="module")
def resting_cases() -> dict[str, rs.RealCase]:
    names = {n for n, _, _ in RESTING}
    return {s.name: rs.make_case(rs.clean(s)) for s in rs.load_omniglot() if s.name in names}


@pytest.mark.parametrize("name,key,before", RESTING)
def test_a_real_mouse_at_rest_on_a_corner_times_it_at_the_rest(resting_cases, name, key, before) -> None:
    c = resting_cases[name]
    err = (c.retimed("auto")[key] - c.truth[key]) * FPS
    # truth: the middle of the pen's visit to the point (benchmarks/real_strokes.py, step 5); the rest's middle,
    # which times the key now, is within a frame of it
    assert abs(err) <= 1.0, (name, key, before, err)
