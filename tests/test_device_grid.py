"""A mouse in the studio: its window's whole pixels, scaled into the viewport (retime.follow_raw.grid_step).

The studio fits the 1280 x 720 viewport into its canvas, at a scale under 1 for any window smaller
than about 1600 x 900: a take drawn with the mouse lies on a grid of 1 / scale viewport pixels, not
on whole pixels.  The readings meant for a device that rounds its positions (a rest entered by a
pixel's step, the moments its reports changed) were switched on only for whole pixels, so every
studio mouse take went without them.
"""

from __future__ import annotations

import numpy as np
import pytest

import benchmarks.fidelity_scenes as FS
from retime.follow_raw import COARSE_GRID, device_step, grid_step


def _walk(n: int = 400, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return 400.0 + np.cumsum(rng.integers(-3, 4, (n, 2)), axis=0).astype(np.float64)


def test_whole_pixels_and_any_scaled_and_shifted_copy_lie_on_a_grid() -> None:
    win = _walk()
    assert grid_step(win) == 1.0
    for scale, (ox, oy) in ((0.7, (0.0, 30.0)), (0.8125, (117.5, 44.0)), (1.37, (-3.3, 0.25))):
        view = np.column_stack([(win[:, 0] - ox) / scale, (win[:, 1] - oy) / scale])  # (Layout.to_view)
        assert grid_step(view) == pytest.approx(1.0 / scale, rel=1e-9)
        assert device_step(view, 2.0 * view) == pytest.approx(2.0 / scale, rel=1e-9)  # (on X's scale)
    assert grid_step(np.column_stack([win[:, 0], np.full(win.shape[0], 7.5)])) == 1.0  # (one axis moving)


def test_fractions_a_fine_grid_and_unequal_axes_are_no_rounding_device() -> None:
    win = _walk()
    rng = np.random.default_rng(1)
    assert grid_step(win + rng.normal(0.0, 0.01, win.shape)) == 0.0  # (a device that reports fractions)
    counts = 0.05 * win  # (a pen tablet's counts, a twentieth of a pixel each)
    assert grid_step(counts) == pytest.approx(0.05) and device_step(counts, counts) == 0.0 < COARSE_GRID
    assert grid_step(np.column_stack([win[:, 0], 1.5 * win[:, 1]])) == 0.0  # (pixels that are not square)
    assert grid_step(np.zeros((5, 2))) == 0.0 and device_step(win[:2], win[:2]) == 0.0


@pytest.mark.parametrize("seed,before", [(8, -2.58), (3, -2.30), (5, -1.96)])
def test_a_studio_mouse_arrives_at_a_hold_when_it_stops(seed, before) -> None:
    """mid-hold, the performer model's mouse on the grid of a studio canvas at scale 0.7 (1.43 px)."""
    fs = next(s for s in FS.all_scenes() if s.name == "mid-hold")
    c = FS.make_take(fs, "mouse-studio", seed)
    assert grid_step(c.take.xy[:, :2]) == pytest.approx(1.0 / 0.7)
    err = (c.retimed("auto") - c.truth) * FS.FPS
    # key 2 is where the pen arrives at the hold: read without the grid it was `before` frames early
    assert abs(err[2]) <= 0.5, (seed, before, err[2])
    assert np.max(np.abs(err)) <= 1.0, err


@pytest.mark.parametrize("seed,before", [(0, -4.59), (3, -4.62), (6, -4.62)])
def test_a_studio_mouse_easing_into_the_final_hold_arrives_when_it_stops(seed, before) -> None:
    """ease-final-hold on the studio's grid: the mouse's last report into the hold comes ~0.19 s before the pen
    stops (it eases on inside its last cell), past the 0.12 s the movement fit looked beyond the closest report."""
    fs = next(s for s in FS.all_scenes() if s.name == "ease-final-hold")
    c = FS.make_take(fs, "mouse-studio", seed)
    assert c.take.key_kind[5] == "arrive"
    err = (c.retimed("auto") - c.truth) * FS.FPS
    assert abs(err[5]) <= 1.0, (seed, before, err[5])


def test_a_studio_mouse_unseen_for_0_2_s_in_its_last_cell_still_arrives_when_it_stops() -> None:
    """ease-final-hold mouse-studio seed 39: the last report into the hold comes 0.21 s before the pen stops, so
    the fit on every sample shows no rest beyond the stop; its fit again on the moments the reports changed looked
    the same 0.1 s further (stops.QUANTUM_TAIL), showed none either, and the arrival was read where the reports
    end: 5.23 frames early.  Looking 0.15 s further there (stops.REPORTS_TAIL) it shows the stop."""
    from retime.stops import QUANTUM_TAIL, REPORTS_TAIL

    assert REPORTS_TAIL > QUANTUM_TAIL
    fs = next(s for s in FS.all_scenes() if s.name == "ease-final-hold")
    c = FS.make_take(fs, "mouse-studio", 39)
    assert c.take.key_kind[5] == "arrive" and grid_step(c.take.xy[:, :2]) == pytest.approx(1.0 / FS.STUDIO_SCALE)
    t = c.take.t - c.take.t[0]
    moved = np.r_[True, np.any(np.diff(c.take.xy[:, :2], axis=0) != 0, axis=1)]
    last = float(t[moved & (t < c.truth[6] - 0.05)][-1])
    assert c.truth[5] - last > 0.2  # (the pen unseen in its last cell for 0.2 s and more)
    err = (c.retimed("auto") - c.truth) * FS.FPS
    assert abs(err[5]) <= 1.0, err[5]


@pytest.mark.parametrize("name,key", [("Greek/character18/0411_07.txt#0", 10), ("Korean/character29/0671_17.txt#1", 10)])
def test_a_browser_mouse_on_a_coarse_grid_ends_at_its_last_report(name, key) -> None:
    """Omniglot strokes on a grid of 1-2 % of the path (a 105-unit canvas, a browser's sparse events): the movement
    fit does not look past the closest report for a stop there (it put these ends 2.9 and 4.5 frames off)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks import real_strokes as rs

    c = rs.make_case(rs.clean(next(s for s in rs.load_omniglot() if s.name == name)))
    assert c.kinds[key] == "end" and grid_step(c.take.xy) > 0.005 * c.motion.size
    assert abs((c.retimed("auto")[key] - c.truth[key]) * FS.FPS) <= 0.5
